//! `repose calibrate FILE` for a file with only a `[calibration]` table and `method =
//! "bayesian"`: several parameters against several targets, each target with its own base case
//! and response (docs/studies.md, "Bayesian calibration"). The method is repose-lab's
//! [`repose_lab::bayes`]; this module reads the file, runs the points the method asks for through
//! the study runner's batch entry point ([`super::runner::run_batch`], as sweeps do: atomic run
//! folders, resumable), runs the confirmation at the posterior mean and writes the outputs.
//!
//! Runs of target k go to `OUT/runs/tK/pNNN-r00/` (NNN the point's index over the whole
//! calibration), with seed `seed + 1 000 000·k + 1000·NNN + repeat`. The calibration is a
//! deterministic function of the seed and the runs' responses, so a second invocation proposes
//! the same points, finds their runs finished and goes on where the first stopped.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Deserialize;

use repose_lab::bayes::posterior::{Identified, identifiability_words};
use repose_lab::bayes::{
    self, Calibrator, Decision, Evaluation, Parameter, Posterior, Problem, Settings, StopReason,
    Uncertainty,
};
use repose_lab::calibration::{self as lab, Confirmation};
use repose_lab::stats::Summary;

use super::file::{Paths, Setting, StudyError, StudyErrors, Writer, flatten, overlapping};
use super::patch::KeyPath;
use super::plan::{BaseCase, Point, Run, cost_upper_bound, duration_words, runs_of};
use super::report::{Html, csv_field, escape, sig, utc_now, write_text};
use super::runner::{BatchOptions, RunResult, RunStatus, run_batch};
use super::{StudyFailure, StudyOptions};

/// Seeds of target k start at `seed + TARGET_SEED_STRIDE·k`.
pub const TARGET_SEED_STRIDE: u64 = 1_000_000;
/// Significance level of the confirmation t-tests.
pub const ALPHA: f64 = 0.05;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    calibration: CalibrationSpec,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationSpec {
    name: String,
    method: String,
    budget: usize,
    #[serde(default = "one")]
    seed: u64,
    #[serde(default)]
    jobs: Option<usize>,
    #[serde(default)]
    batch: Option<usize>,
    #[serde(default)]
    first_design: Option<usize>,
    #[serde(default = "three")]
    confirm_repeats: usize,
    #[serde(default = "thousand")]
    particles: usize,
    #[serde(default = "tenth")]
    change: f64,
    #[serde(default)]
    run_time: Option<toml::Value>,
    #[serde(default)]
    set: toml::Table,
    parameters: Vec<ParameterSpec>,
    targets: Vec<TargetSpec>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParameterSpec {
    #[serde(default)]
    name: Option<String>,
    path: Paths,
    range: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetSpec {
    name: String,
    base_case: PathBuf,
    #[serde(default = "default_response")]
    response: String,
    #[serde(default)]
    response_label: Option<String>,
    mean: f64,
    #[serde(default)]
    sd: Option<f64>,
    #[serde(default)]
    n: Option<usize>,
    #[serde(default)]
    tolerance: Option<f64>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    source: Option<String>,
}

fn one() -> u64 {
    1
}
fn three() -> usize {
    3
}
fn thousand() -> usize {
    1000
}
fn tenth() -> f64 {
    0.1
}
fn default_response() -> String {
    "angle_of_repose_deg".into()
}

/// A calibrated parameter, checked.
#[derive(Debug, Clone)]
pub struct BayesParameter {
    /// Name
    pub name: String,
    /// Key paths set to its value
    pub paths: Vec<KeyPath>,
    /// Range [unit of the parameter, SI]
    pub range: (f64, f64),
}

/// A target, checked, with its base case.
#[derive(Debug, Clone)]
pub struct BayesTarget {
    /// Name
    pub name: String,
    /// The base case
    pub base: BaseCase,
    /// Key path of the response in summary.json
    pub response: String,
    /// Axis label
    pub response_label: String,
    /// What was measured
    pub target: bayes::Target,
    /// Settings of every run of the target
    pub set: Vec<Setting>,
    /// Where the value comes from
    pub source: Option<String>,
}

/// A Bayesian calibration file, read and checked.
#[derive(Debug, Clone)]
pub struct BayesStudy {
    /// The file
    pub path: PathBuf,
    /// Its label in messages
    pub label: String,
    /// `name`
    pub name: String,
    /// Its text (for the report)
    pub text: String,
    /// Parameters
    pub parameters: Vec<BayesParameter>,
    /// Targets
    pub targets: Vec<BayesTarget>,
    /// Settings of every run
    pub set: Vec<Setting>,
    /// The method's settings (budget, seed, batch, …)
    pub settings: Settings,
    /// Runs at once, if the file says
    pub jobs: Option<usize>,
    /// Expected wall time of one run [s], if the file says
    pub run_time: Option<f64>,
}

/// The keys of `[calibration]` that only the Bayesian form has.
const BAYESIAN_KEYS: [&str; 8] = [
    "budget",
    "batch",
    "first_design",
    "particles",
    "change",
    "jobs",
    "parameters",
    "targets",
];

/// Which form a calibration file has, read leniently (no value is read, so a value this form
/// would refuse does not hide the form).
#[derive(Deserialize)]
struct FormProbe {
    #[serde(default)]
    study: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    calibration: Option<CalibrationProbe>,
}

#[derive(Deserialize)]
struct CalibrationProbe {
    #[serde(default)]
    method: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    budget: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    batch: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    first_design: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    particles: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    change: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    jobs: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    parameters: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    targets: Option<serde::de::IgnoredAny>,
}

impl CalibrationProbe {
    /// The Bayesian-only keys it has.
    fn bayesian_keys(&self) -> Vec<&'static str> {
        let present = [
            self.budget.is_some(),
            self.batch.is_some(),
            self.first_design.is_some(),
            self.particles.is_some(),
            self.change.is_some(),
            self.jobs.is_some(),
            self.parameters.is_some(),
            self.targets.is_some(),
        ];
        BAYESIAN_KEYS
            .iter()
            .zip(present)
            .filter_map(|(k, p)| p.then_some(*k))
            .collect()
    }
}

/// Whether the file at `path` is a Bayesian calibration: its `[calibration]` has a `method`
/// (which [`load`] checks is `"bayesian"`), or the file has no `[study]` and its
/// `[calibration]` has keys only the Bayesian form has (and [`load`] says to add the method).
pub fn is_bayesian(path: &Path) -> bool {
    super::file::read_text(path)
        .ok()
        .and_then(|t| toml::from_str::<FormProbe>(&t).ok())
        .is_some_and(|probe| match &probe.calibration {
            Some(c) => {
                c.method.is_some() || (probe.study.is_none() && !c.bayesian_keys().is_empty())
            }
            None => false,
        })
}

/// A `[calibration]` with the Bayesian keys and no `method`: refused, saying what to add.
fn missing_method(label: &str, text: &str) -> Option<StudyError> {
    let probe = toml::from_str::<FormProbe>(text).ok()?;
    let c = probe.calibration?;
    let keys = c.bayesian_keys();
    (c.method.is_none() && !keys.is_empty()).then(|| {
        StudyError::new(
            label,
            "calibration.method",
            format!(
                "missing: {} belong{} to a Bayesian calibration, which says method = \"bayesian\"",
                keys.iter()
                    .map(|k| format!("`{k}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
                if keys.len() == 1 { "s" } else { "" }
            ),
        )
        .with_hint(
            "add method = \"bayesian\" to [calibration]; a one-parameter calibration has [study] \
             and a [calibration] with path, range, points and target instead (docs/studies.md)",
        )
    })
}

fn settings_of(table: &toml::Table, label: &str, key: &str) -> Result<Vec<Setting>, StudyError> {
    flatten(table)
        .into_iter()
        .map(|(k, v)| {
            KeyPath::parse(&k)
                .map(|p| (p, v))
                .map_err(|e| StudyError::new(label, format!("{key}.{k}"), e))
        })
        .collect()
}

/// Reads and checks the file at `path`: its keys, its base cases, and that every target's case
/// builds at the centre and at both corners of the ranges.
pub fn load(path: &Path) -> Result<BayesStudy, StudyErrors> {
    let label = path.display().to_string();
    let text = super::file::read_text(path)?;
    if let Some(e) = missing_method(&label, &text) {
        return Err(e.into());
    }
    let spec: FileSpec = toml::from_str(&text).map_err(|e| {
        super::file::toml_error(&label, &text, &e).with_hint(
            "a Bayesian calibration file has only [calibration] with method = \"bayesian\", budget, [[calibration.parameters]] and [[calibration.targets]] (docs/studies.md)",
        )
    })?;
    let c = &spec.calibration;
    let mut errors: Vec<StudyError> = Vec::new();
    let mut err = |key: String, message: String, hint: Option<&str>| {
        let mut e = StudyError::new(&label, key, message);
        if let Some(h) = hint {
            e = e.with_hint(h);
        }
        errors.push(e);
    };
    if c.method != "bayesian" {
        err(
            "calibration.method".into(),
            format!("'{}' is not a method this file form has", c.method),
            Some("method = \"bayesian\"; the one-parameter calibration has [study] and no method"),
        );
    }
    if c.name.trim().is_empty() {
        err("calibration.name".into(), "is empty".into(), None);
    }
    if c.jobs == Some(0) {
        err("calibration.jobs".into(), "must be at least 1".into(), None);
    }
    if c.batch == Some(0) {
        err(
            "calibration.batch".into(),
            "0 points per round: a round needs at least one".into(),
            Some("leave batch out (it follows jobs, at least 4), or give batch = 4"),
        );
    }
    if !(bayes::MIN_PARTICLES..=bayes::MAX_PARTICLES).contains(&c.particles) {
        err(
            "calibration.particles".into(),
            format!(
                "{} particles; the sampler takes {} to {}",
                c.particles,
                bayes::MIN_PARTICLES,
                bayes::MAX_PARTICLES
            ),
            Some(
                "leave particles out (1000); the sampler's time grows as the square of their \
                 number (docs/studies.md)",
            ),
        );
    }
    // Run r of point p of target k has seed `seed + 1000000·k + 1000·p + r` (p below the
    // budget, r below 1000), a case file's integer.
    let largest_seed = (TARGET_SEED_STRIDE as u128) * (c.targets.len().max(1) as u128 - 1)
        + 1000 * (c.budget as u128)
        + super::file::MAX_REPEATS as u128;
    if u128::from(c.seed) + largest_seed > i64::MAX as u128 {
        err(
            "calibration.seed".into(),
            format!(
                "{} is too large: the runs' seeds (seed + 1000000·target + 1000·point + repeat, \
                 up to seed + {largest_seed} here) must be at most 2^63 − 1 = {}, a case file's \
                 largest integer",
                c.seed,
                i64::MAX
            ),
            Some("a seed of a few digits, such as seed = 1"),
        );
    }
    if c.confirm_repeats > super::file::MAX_REPEATS {
        err(
            "calibration.confirm_repeats".into(),
            format!(
                "{} runs; at most {} (each point's runs have seeds 1000 apart)",
                c.confirm_repeats,
                super::file::MAX_REPEATS
            ),
            None,
        );
    }
    if c.first_design.is_some_and(|f| f < 3) {
        err(
            "calibration.first_design".into(),
            format!(
                "{} points; the surrogates need at least 3",
                c.first_design.unwrap_or(0)
            ),
            Some("leave first_design out (3 × parameters + 2)"),
        );
    }
    if c.parameters.len() > bayes::MAX_PARAMETERS {
        err(
            "calibration.parameters".into(),
            format!(
                "{} parameters; at most {} can be calibrated at once",
                c.parameters.len(),
                bayes::MAX_PARAMETERS
            ),
            Some(
                "keep the parameters the targets are most sensitive to (a sweep shows which) and \
                 fix the others with calibration.set",
            ),
        );
    }
    if !(c.change > 0.0 && c.change < 1.0) {
        err(
            "calibration.change".into(),
            format!("{} is not strictly between 0 and 1", c.change),
            Some("the default 0.1 stops when the posterior moves by less than 10 % of its SD"),
        );
    }
    let run_time = match &c.run_time {
        None => None,
        Some(v) => match super::file::numeric(v) {
            Some((t, dim))
                if t > 0.0
                    && (dim == repose_case::units::Dimension::TIME
                        || dim == repose_case::units::Dimension::NONE) =>
            {
                Some(t)
            }
            _ => {
                err(
                    "calibration.run_time".into(),
                    format!("{v} is not a positive time"),
                    Some("seconds, or a string with a unit: run_time = \"8 min\""),
                );
                None
            }
        },
    };
    let set = match settings_of(&c.set, &label, "calibration.set") {
        Ok(s) => s,
        Err(e) => {
            errors.push(e);
            Vec::new()
        }
    };
    let mut parameters = Vec::new();
    let mut names = std::collections::BTreeSet::new();
    if c.parameters.is_empty() {
        errors.push(
            StudyError::new(&label, "calibration.parameters", "none given")
                .with_hint("add [[calibration.parameters]] with name, path and range"),
        );
    }
    for (i, p) in c.parameters.iter().enumerate() {
        let key = format!("calibration.parameters[{i}]");
        let list = p.path.list();
        let mut paths = Vec::new();
        if list.is_empty() {
            errors.push(
                StudyError::new(&label, format!("{key}.path"), "no path")
                    .with_hint("path = \"a.b\", or several: path = [\"a.b\", \"c.d\"]"),
            );
        }
        for t in &list {
            match KeyPath::parse(t) {
                Ok(k) => paths.push(k),
                Err(e) => errors.push(StudyError::new(&label, format!("{key}.path"), e)),
            }
        }
        let name = p
            .name
            .clone()
            .unwrap_or_else(|| list.first().cloned().unwrap_or_default());
        if !names.insert(name.clone()) {
            errors.push(
                StudyError::new(
                    &label,
                    format!("{key}.name"),
                    format!("'{name}' is used twice"),
                )
                .with_hint("give each parameter its own name"),
            );
        }
        let (lo, hi) = match p.range.as_slice() {
            [lo, hi] => (*lo, *hi),
            other => {
                errors.push(
                    StudyError::new(
                        &label,
                        format!("{key}.range"),
                        format!(
                            "{} number(s); a range is two numbers, [lower, upper]",
                            other.len()
                        ),
                    )
                    .with_hint("range = [0.3, 0.9]"),
                );
                (0.0, 1.0)
            }
        };
        if p.range.len() == 2 && !(lo.is_finite() && hi.is_finite() && lo < hi) {
            errors.push(
                StudyError::new(
                    &label,
                    format!("{key}.range"),
                    format!("[{lo}, {hi}] is not an interval"),
                )
                .with_hint("range = [lower, upper] with lower < upper, in SI"),
            );
        }
        parameters.push(BayesParameter {
            name,
            paths,
            range: (lo, hi),
        });
    }
    // Two entries that write one case key: one value would be dropped unseen, and the
    // calibration would identify something other than it says.
    let mut writers: Vec<Writer<'_>> = set
        .iter()
        .map(|(p, _)| (format!("calibration.set.{p}"), p))
        .collect();
    for (i, p) in parameters.iter().enumerate() {
        writers.extend(
            p.paths
                .iter()
                .map(|k| (format!("calibration.parameters[{i}].path"), k)),
        );
    }
    let overlap = |key: String, message: String| {
        StudyError::new(&label, key, message)
            .with_hint("let each case key be set by one entry of the file")
    };
    for (key, message) in overlapping(&writers, &[]) {
        errors.push(overlap(key, message));
    }
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    let mut targets = Vec::new();
    if c.targets.is_empty() {
        errors.push(
            StudyError::new(&label, "calibration.targets", "none given")
                .with_hint("add [[calibration.targets]] with name, base_case, response and mean"),
        );
    }
    let mut target_names = std::collections::BTreeSet::new();
    for (i, t) in c.targets.iter().enumerate() {
        let key = format!("calibration.targets[{i}]");
        if t.name.trim().is_empty() || !target_names.insert(t.name.clone()) {
            errors.push(
                StudyError::new(
                    &label,
                    format!("{key}.name"),
                    format!("'{}' is empty or used twice", t.name),
                )
                .with_hint("give each target its own name"),
            );
        }
        let uncertainty = match (t.sd, t.n, t.tolerance) {
            (Some(sd), Some(n), None) if sd > 0.0 && sd.is_finite() && n >= 2 => {
                Some(Uncertainty::Measured { sd, n })
            }
            (None, None, Some(tol)) if tol > 0.0 && tol.is_finite() => {
                Some(Uncertainty::Tolerance(tol))
            }
            _ => {
                errors.push(
                    StudyError::new(
                        &label,
                        key.clone(),
                        "needs either sd > 0 and n ≥ 2 (a measured mean) or a tolerance > 0 (an \"about\" value), not both",
                    )
                    .with_hint("e.g. mean = 24.1, sd = 0.7, n = 6; or mean = 34.1, tolerance = 2.0"),
                );
                None
            }
        };
        if !t.mean.is_finite() {
            errors.push(StudyError::new(
                &label,
                format!("{key}.mean"),
                "is not finite",
            ));
        }
        let target_set = match settings_of(&t.set, &label, &format!("{key}.set")) {
            Ok(s) => s,
            Err(e) => {
                errors.push(e);
                Vec::new()
            }
        };
        let own: Vec<Writer<'_>> = target_set
            .iter()
            .map(|(p, _)| (format!("{key}.set.{p}"), p))
            .collect();
        for (k, message) in overlapping(&own, &[])
            .into_iter()
            .chain(overlapping(&own, &writers))
        {
            errors.push(overlap(k, message));
        }
        let base = match BaseCase::load(&dir.join(&t.base_case), &label) {
            // A typo in `response` is found before any run, as in a sweep.
            Ok(b) => {
                let key = format!("{key}.response");
                match super::response::check_study_response(&t.response, &b.case, &label, &key) {
                    Ok(()) => Some(b),
                    Err(e) => {
                        errors.push(e);
                        None
                    }
                }
            }
            Err(e) => {
                errors.extend(e.errors.into_iter().map(|mut e| {
                    e.key = format!("{key}.base_case");
                    e
                }));
                None
            }
        };
        if let (Some(base), Some(uncertainty)) = (base, uncertainty) {
            targets.push(BayesTarget {
                name: t.name.clone(),
                base,
                response_label: t
                    .response_label
                    .clone()
                    .unwrap_or_else(|| t.response.clone()),
                response: t.response.clone(),
                target: bayes::Target {
                    name: t.name.clone(),
                    mean: t.mean,
                    uncertainty,
                },
                set: target_set,
                source: t.source.clone(),
            });
        }
    }
    if !errors.is_empty() {
        return Err(StudyErrors { errors });
    }
    let settings = Settings {
        budget: c.budget,
        seed: c.seed,
        first_design: c.first_design,
        batch: c.batch.unwrap_or_else(|| c.jobs.unwrap_or(4).max(4)),
        confirm_repeats: c.confirm_repeats,
        particles: c.particles,
        change: c.change,
    };
    let study = BayesStudy {
        path: path.to_path_buf(),
        label: label.clone(),
        name: c.name.clone(),
        text,
        parameters,
        targets,
        set,
        settings,
        jobs: c.jobs,
        run_time,
    };
    // The method's own checks (budget, sizes), with the file's key.
    // The budget against the first design and the confirmation (the other checks are above).
    if let Err(e) = Calibrator::new(study.problem(), study.settings.clone()) {
        return Err(StudyError::new(&label, "calibration.budget", e.to_string())
            .with_hint("raise budget, or lower first_design or confirm_repeats")
            .into());
    }
    // Every target's case builds at the centre and the two extreme corners of the ranges.
    let mut errors = Vec::new();
    let corners: [Vec<f64>; 3] = [
        study
            .parameters
            .iter()
            .map(|p| 0.5 * (p.range.0 + p.range.1))
            .collect(),
        study.parameters.iter().map(|p| p.range.0).collect(),
        study.parameters.iter().map(|p| p.range.1).collect(),
    ];
    for (k, t) in study.targets.iter().enumerate() {
        for (w, values) in [
            "the centre of the ranges",
            "the lower ends",
            "the upper ends",
        ]
        .iter()
        .zip(&corners)
        {
            let point = study.point(k, 0, "check", values, 1);
            if let Err(e) = t.base.build(
                &point,
                1,
                "check",
                &label,
                &format!("calibration.targets[{k}] at {w}"),
            ) {
                errors.extend(e.errors);
            }
        }
    }
    if errors.is_empty() {
        Ok(study)
    } else {
        Err(StudyErrors { errors })
    }
}

impl BayesStudy {
    /// The method's problem.
    pub fn problem(&self) -> Problem {
        Problem {
            parameters: self
                .parameters
                .iter()
                .map(|p| Parameter {
                    name: p.name.clone(),
                    lower: p.range.0,
                    upper: p.range.1,
                })
                .collect(),
            targets: self.targets.iter().map(|t| t.target.clone()).collect(),
        }
    }

    /// The point of target `k` with global index `index` at `values` [SI].
    pub fn point(
        &self,
        k: usize,
        index: usize,
        stage: &str,
        values: &[f64],
        repeats: usize,
    ) -> Point {
        let mut patches: Vec<Setting> = self.set.clone();
        patches.extend(self.targets[k].set.iter().cloned());
        for (p, v) in self.parameters.iter().zip(values) {
            for path in &p.paths {
                patches.push((path.clone(), toml::Value::Float(*v)));
            }
        }
        Point {
            index,
            stage: stage.to_string(),
            values: self
                .parameters
                .iter()
                .zip(values)
                .map(|(p, v)| (p.name.clone(), toml::Value::Float(*v)))
                .collect(),
            patches,
            repeats,
            experiment: None,
        }
    }

    fn seed_of_target(&self, k: usize) -> u64 {
        self.settings.seed + TARGET_SEED_STRIDE * k as u64
    }

    fn jobs(&self, opts: &StudyOptions) -> usize {
        opts.jobs.or(self.jobs).unwrap_or_else(crate::cores).max(1)
    }

    fn out(&self, opts: &StudyOptions) -> PathBuf {
        opts.out_dir
            .clone()
            .unwrap_or_else(|| super::default_out_dir(&self.path, super::Mode::Calibrate))
    }
}

/// One run of the calibration, for runs.csv and the report.
#[derive(Debug, Clone)]
pub struct BayesRun {
    /// Index of the target
    pub target: usize,
    /// `design`, `round N` or `confirmation`
    pub stage: String,
    /// Parameter values [SI]
    pub values: Vec<f64>,
    /// The runner's result
    pub result: RunResult,
}

/// What a Bayesian calibration produced.
pub struct BayesOutcome {
    /// Output folder
    pub out_dir: PathBuf,
    /// The last posterior
    pub posterior: Posterior,
    /// Why the rounds stopped
    pub reason: StopReason,
    /// Every run
    pub runs: Vec<BayesRun>,
    /// Per target, the confirmation's test (or why there is none)
    pub confirmations: Vec<Option<Result<Confirmation, String>>>,
    /// The identifiability in words
    pub words: Vec<String>,
    /// Wall time [s]
    pub wall_time: f64,
}

impl BayesOutcome {
    /// Every DEM run made, repeats and confirmations included.
    pub fn simulations(&self) -> usize {
        self.runs.len()
    }
}

/// Runs one batch of points (every target at each) and returns their evaluations.
#[allow(clippy::too_many_arguments)]
fn run_points(
    study: &BayesStudy,
    opts: &StudyOptions,
    out: &Path,
    first_index: usize,
    stage: &str,
    points: &[Vec<f64>],
    repeats: usize,
    replace_stale: bool,
    all_runs: &mut Vec<BayesRun>,
) -> Result<Vec<Vec<Vec<Option<f64>>>>, StudyFailure> {
    // responses[point][target][repeat]
    let mut responses = vec![vec![Vec::new(); study.targets.len()]; points.len()];
    for (k, t) in study.targets.iter().enumerate() {
        let pts: Vec<Point> = points
            .iter()
            .enumerate()
            .map(|(i, v)| study.point(k, first_index + i, stage, v, repeats))
            .collect();
        let runs: Vec<Run> = runs_of(&pts, study.seed_of_target(k));
        let label = format!("{} (target '{}')", study.label, t.name);
        let batch = BatchOptions {
            runs_dir: out.join("runs").join(format!("t{k}")),
            jobs: study.jobs(opts),
            progress: opts.progress,
            response: &t.response,
            replace_stale,
            label: &label,
            // `--scheduler slurm` sends each batch as one job array per target.
            scheduler: opts.scheduler.clone().unwrap_or_default(),
            interrupt: opts.interrupt.clone(),
        };
        let results = run_batch(&t.base, &pts, &runs, &batch, &|_| {})?;
        for r in results {
            let i = r.run.point;
            responses[i][k].push(if r.status == RunStatus::Ok {
                r.response
            } else {
                None
            });
            all_runs.push(BayesRun {
                target: k,
                stage: stage.to_string(),
                values: points[i].clone(),
                result: r,
            });
        }
    }
    Ok(responses)
}

/// The study's interrupted end when a signal stopped the surrogate fits or the sampler, after
/// `finished` runs: every run is in its folder, so the same command goes on from there (and
/// proposes the same points).
fn stopped(opts: &StudyOptions, finished: usize) -> StudyFailure {
    let signal = opts
        .interrupt
        .as_ref()
        .map_or(0, |f| f.load(std::sync::atomic::Ordering::Relaxed));
    StudyFailure::Other(
        super::runner::Interrupted {
            signal: i32::try_from(signal).unwrap_or(15),
            in_flight: 0,
            on_cluster: 0,
            finished,
            of: finished,
        }
        .into(),
    )
}

/// Runs the calibration: the first design, rounds until the budget or the posterior stops
/// changing, the confirmation at the posterior mean, then the outputs.
pub fn calibrate(study: &BayesStudy, opts: &StudyOptions) -> Result<BayesOutcome, StudyFailure> {
    let started = Instant::now();
    let date = utc_now();
    let out = study.out(opts);
    std::fs::create_dir_all(&out)
        .map_err(|e| anyhow::anyhow!("creating {}: {e}", out.display()))?;
    // One study process per output folder (issue 11, defect 5), held until the outputs are out.
    let _lock = crate::lock::FolderLock::acquire(&out, "calibrate")
        .map_err(|e| e.into_study(&study.label))?;
    let mut inputs = vec![("the study file".to_string(), study.path.clone())];
    for t in &study.targets {
        inputs.push((
            format!("the base case of target {}", t.name),
            t.base.path.clone(),
        ));
        inputs.extend(super::case_inputs(&t.base.case));
    }
    super::refuse_overwriting_inputs(&study.label, &out, &inputs)?;
    let mut calibrator = Calibrator::new(study.problem(), study.settings.clone()).map_err(|e| {
        StudyFailure::BadInput(StudyError::new(&study.label, "calibration", e.to_string()).into())
    })?;
    // SIGINT/SIGTERM end the surrogate fits and the sampler too, not only the runs.
    if let Some(flag) = &opts.interrupt {
        calibrator.set_stop(std::sync::Arc::clone(flag));
    }
    let mut runs: Vec<BayesRun> = Vec::new();
    let mut points = calibrator.first_design();
    let mut round = 0;
    let reason = loop {
        let stage = if round == 0 {
            "design".to_string()
        } else {
            format!("round {round}")
        };
        let first = calibrator.evaluations().len();
        let responses = run_points(
            study, opts, &out, first, &stage, &points, 1, false, &mut runs,
        )?;
        calibrator.tell(
            points
                .iter()
                .zip(responses)
                .map(|(p, r)| Evaluation {
                    point: p.clone(),
                    responses: r
                        .into_iter()
                        .map(|v| v.into_iter().next().flatten())
                        .collect(),
                })
                .collect(),
        );
        write_text(&out.join("runs.csv"), &runs_csv(study, &runs))?;
        let decision = calibrator.decide().map_err(|e| match e {
            bayes::BayesError::Stopped => stopped(opts, runs.len()),
            e => anyhow::anyhow!("{}: the calibration cannot go on: {e}", study.label).into(),
        })?;
        if let Some(p) = calibrator.posterior() {
            write_posterior_json(
                study,
                &calibrator,
                p,
                None,
                &[],
                &runs,
                &out,
                &date,
                started,
                None,
            )?;
            if opts.progress {
                eprintln!(
                    "{}: {} simulation(s); posterior means {}",
                    stage,
                    calibrator.simulations(),
                    p.summary
                        .marginals
                        .iter()
                        .zip(&study.parameters)
                        .map(|(m, q)| format!(
                            "{} = {} [{}, {}]",
                            q.name,
                            sig(m.mean),
                            sig(m.interval_95.0),
                            sig(m.interval_95.1)
                        ))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
        }
        match decision {
            Decision::Run(next) => {
                points = next;
                round += 1;
            }
            Decision::Stop(reason) => break reason,
        }
    };
    let posterior = calibrator
        .posterior()
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("no posterior"))?;
    // Confirmation at the posterior mean.
    let mean: Vec<f64> = posterior.summary.marginals.iter().map(|m| m.mean).collect();
    let repeats = study.settings.confirm_repeats;
    let mut confirmations = vec![None; study.targets.len()];
    let mut confirmation_values: Vec<Vec<f64>> = vec![Vec::new(); study.targets.len()];
    if repeats > 0 {
        let index = calibrator.evaluations().len();
        let responses = run_points(
            study,
            opts,
            &out,
            index,
            "confirmation",
            std::slice::from_ref(&mean),
            repeats,
            true,
            &mut runs,
        )?;
        for (k, t) in study.targets.iter().enumerate() {
            let values: Vec<f64> = responses[0][k].iter().flatten().copied().collect();
            let target = match t.target.uncertainty {
                Uncertainty::Measured { sd, n } => Summary::new(t.target.mean, sd, n)
                    .map(lab::Target::Measured)
                    .unwrap_or(lab::Target::Value(t.target.mean)),
                Uncertainty::Tolerance(_) => lab::Target::Value(t.target.mean),
            };
            let half = 1.96 * t.target.uncertainty.variance().sqrt();
            confirmations[k] = Some(lab::confirm(&values, &target, ALPHA).map_err(|e| {
                // One run, or runs that all agree (a deterministic case): no t-test, but whether
                // they fall within the target's 95 % band.
                let inside = values
                    .iter()
                    .filter(|v| (**v - t.target.mean).abs() <= half)
                    .count();
                if values.is_empty() {
                    format!("none of {repeats} run(s) gave a response")
                } else {
                    format!(
                        "no t-test ({e}); {inside} of {} run(s) ({}) within the target's 95 % band [{}, {}]",
                        values.len(),
                        values.iter().map(|v| sig(*v)).collect::<Vec<_>>().join(", "),
                        sig(t.target.mean - half),
                        sig(t.target.mean + half)
                    )
                }
            }));
            confirmation_values[k] = values;
        }
    }
    write_text(&out.join("runs.csv"), &runs_csv(study, &runs))?;
    let names: Vec<String> = study.parameters.iter().map(|p| p.name.clone()).collect();
    let words = identifiability_words(&names, &posterior.summary);
    write_text(
        &out.join("samples.csv"),
        &samples_csv(&names, &posterior.samples),
    )?;
    write_posterior_json(
        study,
        &calibrator,
        &posterior,
        Some(reason),
        &confirmations,
        &runs,
        &out,
        &date,
        started,
        Some(&words),
    )?;
    let plots = write_plots(
        study,
        &calibrator,
        &posterior,
        &runs,
        &mean,
        &confirmation_values,
        &out,
    )?;
    let wall_time = started.elapsed().as_secs_f64();
    write_report(
        study,
        &calibrator,
        &posterior,
        reason,
        &confirmations,
        &runs,
        &words,
        &plots,
        &out,
        &date,
        wall_time,
        opts,
    )?;
    Ok(BayesOutcome {
        out_dir: out,
        posterior,
        reason,
        runs,
        confirmations,
        words,
        wall_time,
    })
}

fn runs_csv(study: &BayesStudy, runs: &[BayesRun]) -> String {
    let mut s = String::from("target,run,stage,point,repeat,seed");
    for p in &study.parameters {
        s.push(',');
        s.push_str(&csv_field(&p.name));
    }
    s.push_str(",status,response,wall_time_s,reused,detail\n");
    for r in runs {
        let res = &r.result;
        let _ = write!(
            s,
            "{},{},{},{},{},{}",
            csv_field(&study.targets[r.target].name),
            csv_field(&res.run.id),
            csv_field(&r.stage),
            res.run.id.get(1..4).unwrap_or(""),
            res.run.repeat,
            res.run.seed
        );
        for v in &r.values {
            let _ = write!(s, ",{v}");
        }
        let _ = writeln!(
            s,
            ",{},{},{:.3},{},{}",
            res.status.word(),
            res.response.map_or(String::new(), |v| v.to_string()),
            res.wall_time,
            res.reused,
            csv_field(&res.detail)
        );
    }
    s
}

fn samples_csv(names: &[String], samples: &[Vec<f64>]) -> String {
    let mut s = names
        .iter()
        .map(|n| csv_field(n))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    for p in samples {
        s.push_str(
            &p.iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(","),
        );
        s.push('\n');
    }
    s
}

fn pair(v: (f64, f64)) -> serde_json::Value {
    serde_json::json!([v.0, v.1])
}

fn uncertainty_json(u: &Uncertainty) -> serde_json::Value {
    match *u {
        Uncertainty::Measured { sd, n } => serde_json::json!({ "sd": sd, "n": n }),
        Uncertainty::Tolerance(t) => serde_json::json!({ "tolerance": t }),
    }
}

/// `posterior.json` (and, while rounds go on, the same with `"final": false`).
#[allow(clippy::too_many_arguments)]
fn write_posterior_json(
    study: &BayesStudy,
    calibrator: &Calibrator,
    posterior: &Posterior,
    reason: Option<StopReason>,
    confirmations: &[Option<Result<Confirmation, String>>],
    runs: &[BayesRun],
    out: &Path,
    date: &str,
    started: Instant,
    words: Option<&[String]>,
) -> Result<(), StudyFailure> {
    let s = &posterior.summary;
    let identified = posterior.identified();
    let mut parameters = serde_json::Map::new();
    for ((p, m), id) in study.parameters.iter().zip(&s.marginals).zip(&identified) {
        parameters.insert(
            p.name.clone(),
            serde_json::json!({
                "mean": m.mean,
                "median": m.median,
                "sd": m.sd,
                "interval_95": pair(m.interval_95),
                "range": pair(p.range),
                "interval_width_over_range": m.width_ratio,
                "identified": match id {
                    Identified::Yes => "yes",
                    Identified::Weakly => "weakly",
                    Identified::No => "no",
                },
                "paths": p.paths.iter().map(|k| k.text().to_string()).collect::<Vec<_>>(),
            }),
        );
    }
    let mut targets = serde_json::Map::new();
    for (k, (t, pr)) in study.targets.iter().zip(&posterior.predictions).enumerate() {
        let confirmation = match confirmations.get(k) {
            Some(Some(Ok(c))) => serde_json::json!({
                "n": c.sample.n, "mean": c.sample.mean, "sd": c.sample.sd,
                "test": format!("{:?}", c.test.kind), "t": c.test.t, "df": c.test.df,
                "p": c.test.p_two_sided, "consistent": c.consistent,
            }),
            Some(Some(Err(e))) => serde_json::json!({ "error": e }),
            _ => serde_json::Value::Null,
        };
        let gp = &posterior.surrogates[k];
        targets.insert(
            t.name.clone(),
            serde_json::json!({
                "predicted": pr.mean,
                "band_95": pair(pr.band_95),
                "measured": t.target.mean,
                "uncertainty": uncertainty_json(&t.target.uncertainty),
                "response": t.response,
                "base_case": t.base.path.display().to_string(),
                "runs_with_a_response": pr.responses,
                "failed_runs": pr.failures,
                "scatter_sd": pr.scatter_sd,
                "surrogate_length_scales": gp.length_scales,
                "confirmation": confirmation,
                "source": t.source,
            }),
        );
    }
    let count = |st: RunStatus| runs.iter().filter(|r| r.result.status == st).count();
    let json = serde_json::json!({
        "calibration": study.name,
        "method": "bayesian",
        "file": study.label,
        "final": reason.is_some(),
        "stopped": reason.map(|r| r.words()),
        "parameters": parameters,
        "correlation": s.correlation,
        "principal_axes": s.axes.iter().map(|a| serde_json::json!({
            "direction": a.direction, "sd_over_range": a.sd,
        })).collect::<Vec<_>>(),
        "identifiability": words.map(|w| w.to_vec()).unwrap_or_else(|| {
            identifiability_words(
                &study.parameters.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
                s,
            )
        }),
        "simulations": runs.len(),
        "budget": study.settings.budget,
        "runs": {
            "ok": count(RunStatus::Ok),
            "no_response": count(RunStatus::NoResponse),
            "unstable": count(RunStatus::Unstable),
            "failed": count(RunStatus::Failed),
            "reused": runs.iter().filter(|r| r.result.reused).count(),
        },
        "targets": targets,
        "rounds": calibrator.rounds().iter().map(|r| serde_json::json!({
            "points": r.points, "simulations": r.simulations, "means": r.means,
            "intervals_95": r.intervals.iter().map(|i| pair(*i)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "seed": study.settings.seed,
        "seed_rule": "seed + 1000000·target + 1000·point + repeat",
        "settings": {
            "batch": study.settings.batch,
            "first_design": calibrator.first_design_size(),
            "confirm_repeats": study.settings.confirm_repeats,
            "particles": study.settings.particles,
            "change": study.settings.change,
        },
        "samples": "samples.csv",
        "repose_version": crate::VERSION,
        "started": date,
        "wall_time": started.elapsed().as_secs_f64(),
    });
    crate::output::write_json_atomic(out.join("posterior.json"), &json)
        .map_err(|e| anyhow::anyhow!("writing posterior.json: {e}"))?;
    Ok(())
}

/// The file names and SVG texts of the plots.
struct Plots {
    corner: Option<String>,
    targets: Vec<(String, Option<String>)>,
}

fn write_pair(out: &Path, name: &str, svg: &str, png: &[u8]) -> Result<(), StudyFailure> {
    write_text(&out.join(format!("{name}.svg")), svg)?;
    repose_case::confined::write(out.join(format!("{name}.png")), png)
        .map_err(|e| anyhow::Error::new(e).context(format!("writing {name}.png")))?;
    Ok(())
}

fn write_plots(
    study: &BayesStudy,
    calibrator: &Calibrator,
    posterior: &Posterior,
    runs: &[BayesRun],
    mean: &[f64],
    confirmation: &[Vec<f64>],
    out: &Path,
) -> Result<Plots, StudyFailure> {
    use repose_lab::bayes::plots;
    let names: Vec<String> = study.parameters.iter().map(|p| p.name.clone()).collect();
    let ranges: Vec<(f64, f64)> = study.parameters.iter().map(|p| p.range).collect();
    let intervals: Vec<(f64, f64)> = posterior
        .summary
        .marginals
        .iter()
        .map(|m| m.interval_95)
        .collect();
    let corner = match plots::corner(&plots::Corner {
        title: format!("{}: the posterior", study.name),
        names: &names,
        ranges: &ranges,
        samples: &posterior.samples,
        intervals: &intervals,
        means: mean,
        truth: None,
    }) {
        Ok((svg, png)) => {
            write_pair(out, "corner", &svg, &png)?;
            Some(svg)
        }
        Err(_) => None,
    };
    let mut targets = Vec::new();
    for (k, t) in study.targets.iter().enumerate() {
        let gp = &posterior.surrogates[k];
        let slices: Vec<Vec<(f64, f64, f64, f64)>> = (0..names.len())
            .map(|j| {
                (0..=40)
                    .map(|i| {
                        let mut x = mean.to_vec();
                        x[j] = ranges[j].0 + (ranges[j].1 - ranges[j].0) * f64::from(i) / 40.0;
                        let (m, v) = gp.predict(&calibrator.unit(&x));
                        let h = 1.96 * v.sqrt();
                        (x[j], m, m - h, m + h)
                    })
                    .collect()
            })
            .collect();
        let spec = plots::TargetPlot {
            title: format!("{}: target '{}'", study.name, t.name),
            response: t.response_label.clone(),
            names: &names,
            ranges: &ranges,
            runs: runs
                .iter()
                .filter(|r| r.target == k && r.stage != "confirmation")
                .map(|r| (r.values.clone(), r.result.response))
                .collect(),
            measured: (t.target.mean, 1.96 * t.target.uncertainty.variance().sqrt()),
            intervals: &intervals,
            slices,
            confirmation: (!confirmation[k].is_empty())
                .then(|| (confirmation[k].clone(), mean.to_vec())),
        };
        let file = format!("target-{}", k + 1);
        match plots::target(&spec) {
            Ok((svg, png)) => {
                write_pair(out, &file, &svg, &png)?;
                targets.push((file, Some(svg)));
            }
            Err(_) => targets.push((file, None)),
        }
    }
    Ok(Plots { corner, targets })
}

#[allow(clippy::too_many_arguments)]
fn write_report(
    study: &BayesStudy,
    calibrator: &Calibrator,
    posterior: &Posterior,
    reason: StopReason,
    confirmations: &[Option<Result<Confirmation, String>>],
    runs: &[BayesRun],
    words: &[String],
    plots: &Plots,
    out: &Path,
    date: &str,
    wall_time: f64,
    opts: &StudyOptions,
) -> Result<(), StudyFailure> {
    let mut html = Html::new(&format!("Calibration {}: Bayesian", study.name));
    let count = |st: RunStatus| runs.iter().filter(|r| r.result.status == st).count();
    html.facts(&[
        ("file", study.label.clone()),
        (
            "method",
            format!(
                "maximin Latin hypercube of {} points, a Gaussian process per target with fitted scatter, rounds of up to {} points chosen where they most reduce the surrogates' posterior-weighted variance, sequential Monte Carlo on the surrogates ({} particles); stopped because {}",
                calibrator.first_design_size(),
                study.settings.batch,
                study.settings.particles,
                reason.words()
            ),
        ),
        (
            "simulations",
            format!(
                "{} of a budget of {}: {} ok, {} without a response, {} unstable, {} failed; {} found finished from an earlier invocation",
                runs.len(),
                study.settings.budget,
                count(RunStatus::Ok),
                count(RunStatus::NoResponse),
                count(RunStatus::Unstable),
                count(RunStatus::Failed),
                runs.iter().filter(|r| r.result.reused).count()
            ),
        ),
        (
            "seeds",
            format!(
                "run r of point p of target k: {} + 1000000·k + 1000·p + r (in runs.csv)",
                study.settings.seed
            ),
        ),
        (
            "wall time",
            format!(
                "{} for this invocation ({} job(s) at a time)",
                duration_words(wall_time),
                study.jobs(opts)
            ),
        ),
        ("repose", format!("{} ({date})", crate::VERSION)),
    ]);
    html.heading("Posterior");
    let header: Vec<String> = [
        "parameter",
        "range",
        "mean",
        "median",
        "SD",
        "95 % interval",
        "interval / range",
        "identified",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows: Vec<(Vec<String>, bool)> = study
        .parameters
        .iter()
        .zip(&posterior.summary.marginals)
        .zip(posterior.identified())
        .map(|((p, m), id)| {
            (
                vec![
                    p.name.clone(),
                    format!("[{}, {}]", sig(p.range.0), sig(p.range.1)),
                    sig(m.mean),
                    sig(m.median),
                    sig(m.sd),
                    format!("[{}, {}]", sig(m.interval_95.0), sig(m.interval_95.1)),
                    format!("{:.0} %", 100.0 * m.width_ratio),
                    id.words().to_string(),
                ],
                id == Identified::No,
            )
        })
        .collect();
    html.table(&header, &rows);
    html.heading("What these tests identify");
    for w in words {
        html.paragraph(w);
    }
    if let Some(svg) = &plots.corner {
        html.figure(
            svg,
            "The posterior: each parameter's marginal (histogram, its 95 % interval and mean in orange) and each pair's samples. Also corner.svg and corner.png; the samples are in samples.csv.",
        );
    }
    html.heading("Targets");
    let header: Vec<String> = [
        "target",
        "measured",
        "predicted (95 % band)",
        "scatter SD",
        "runs",
        "confirmation at the posterior mean",
        "t-test",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows: Vec<(Vec<String>, bool)> = study
        .targets
        .iter()
        .zip(&posterior.predictions)
        .zip(confirmations)
        .map(|((t, p), c)| {
            let measured = match t.target.uncertainty {
                Uncertainty::Measured { sd, n } => {
                    format!("{} ± {} (n = {n})", sig(t.target.mean), sig(sd))
                }
                Uncertainty::Tolerance(tol) => {
                    format!("about {} ± {}", sig(t.target.mean), sig(tol))
                }
            };
            let (conf, test, bad) = match c {
                Some(Ok(c)) => (
                    format!(
                        "{} ± {} (n = {})",
                        sig(c.sample.mean),
                        sig(c.sample.sd),
                        c.sample.n
                    ),
                    format!(
                        "{:?}: t = {}, p = {}: {}",
                        c.test.kind,
                        sig(c.test.t),
                        sig(c.test.p_two_sided),
                        if c.consistent {
                            "consistent"
                        } else {
                            "significantly different"
                        }
                    ),
                    !c.consistent,
                ),
                Some(Err(e)) => (e.clone(), "–".into(), true),
                None => ("none".into(), "–".into(), false),
            };
            (
                vec![
                    format!("{} ({}, {})", t.name, t.base.name, t.response),
                    measured,
                    format!(
                        "{} [{}, {}]",
                        sig(p.mean),
                        sig(p.band_95.0),
                        sig(p.band_95.1)
                    ),
                    sig(p.scatter_sd),
                    format!("{} ok, {} failed", p.responses, p.failures),
                    conf,
                    test,
                ],
                bad,
            )
        })
        .collect();
    html.table(&header, &rows);
    for (k, (file, svg)) in plots.targets.iter().enumerate() {
        if let Some(svg) = svg {
            html.figure(
                svg,
                &format!(
                    "Target '{}': every run against each parameter, the measured value with its 95 % band, the surrogate through the posterior mean with its 95 % band, the posterior's 95 % interval and the confirmation runs. Also {file}.svg and {file}.png.",
                    study.targets[k].name
                ),
            );
        }
    }
    html.heading("Rounds");
    let mut header = vec!["after".to_string(), "points".into(), "simulations".into()];
    header.extend(
        study
            .parameters
            .iter()
            .map(|p| format!("{}: mean [95 %]", p.name)),
    );
    let rows: Vec<(Vec<String>, bool)> = calibrator
        .rounds()
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut row = vec![
                if i == 0 {
                    "first design".to_string()
                } else {
                    format!("round {i}")
                },
                r.points.to_string(),
                r.simulations.to_string(),
            ];
            row.extend(
                r.means
                    .iter()
                    .zip(&r.intervals)
                    .map(|(m, iv)| format!("{} [{}, {}]", sig(*m), sig(iv.0), sig(iv.1))),
            );
            (row, false)
        })
        .collect();
    html.table(&header, &rows);
    html.heading("Runs");
    let mut header = vec![
        "target".to_string(),
        "run".into(),
        "stage".into(),
        "seed".into(),
    ];
    header.extend(study.parameters.iter().map(|p| p.name.clone()));
    header.extend(["status".to_string(), "response".into(), "wall time".into()]);
    let rows: Vec<(Vec<String>, bool)> = runs
        .iter()
        .map(|r| {
            let mut row = vec![
                study.targets[r.target].name.clone(),
                r.result.run.id.clone(),
                r.stage.clone(),
                r.result.run.seed.to_string(),
            ];
            row.extend(r.values.iter().map(|v| sig(*v)));
            row.extend([
                r.result.status.word().to_string(),
                r.result.response.map_or("–".into(), sig),
                format!("{:.1} s", r.result.wall_time),
            ]);
            (row, r.result.status != RunStatus::Ok)
        })
        .collect();
    html.table(&header, &rows);
    html.details("The calibration file", &escape(&study.text));
    write_text(&out.join("report.html"), &html.finish())?;
    Ok(())
}

/// What `--dry-run` prints: the plan, what is finished, and the cost.
pub fn dry_run(study: &BayesStudy, opts: &StudyOptions) -> Result<String, StudyFailure> {
    let out = study.out(opts);
    let jobs = study.jobs(opts);
    let calibrator = Calibrator::new(study.problem(), study.settings.clone()).map_err(|e| {
        StudyFailure::BadInput(StudyError::new(&study.label, "calibration", e.to_string()).into())
    })?;
    let k = study.targets.len();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "calibration '{}' ({}): bayesian, {} parameter(s), {k} target(s), budget {} simulations, seed {}, rounds of up to {} point(s), {jobs} job(s) at a time → {}",
        study.name,
        study.label,
        study.parameters.len(),
        study.settings.budget,
        study.settings.seed,
        study.settings.batch,
        out.display()
    );
    for p in &study.parameters {
        let _ = writeln!(
            s,
            "  parameter {} in [{}, {}]: {}",
            p.name,
            sig(p.range.0),
            sig(p.range.1),
            p.paths
                .iter()
                .map(|k| k.text().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for t in &study.targets {
        let _ = writeln!(
            s,
            "  target '{}': base case {}, response {}, measured {}",
            t.name,
            t.base.path.display(),
            t.response,
            match t.target.uncertainty {
                Uncertainty::Measured { sd, n } =>
                    format!("{} ± {} (n = {n})", sig(t.target.mean), sig(sd)),
                Uncertainty::Tolerance(tol) =>
                    format!("about {} ± {}", sig(t.target.mean), sig(tol)),
            }
        );
    }
    let design = calibrator.first_design();
    let _ = writeln!(
        s,
        "first design: {} point(s) × {k} target(s) = {} run(s):",
        design.len(),
        design.len() * k
    );
    let mut per_run = Vec::new();
    let mut finished = 0;
    for (tk, t) in study.targets.iter().enumerate() {
        let pts: Vec<Point> = design
            .iter()
            .enumerate()
            .map(|(i, v)| study.point(tk, i, "design", v, 1))
            .collect();
        for run in runs_of(&pts, study.seed_of_target(tk)) {
            let folder = out.join("runs").join(format!("t{tk}")).join(&run.id);
            let summary = std::fs::read_to_string(folder.join("summary.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
            let state = match &summary {
                Some(v) => {
                    finished += 1;
                    per_run.push(v["wall_time"].as_f64().unwrap_or(0.0));
                    format!(
                        "finished ({})",
                        super::runner::json_number(v, &t.response)
                            .map_or("no response".into(), sig)
                    )
                }
                None => "to run".into(),
            };
            let _ = writeln!(
                s,
                "  t{tk}/{}  seed {:<9} {}  [{state}]",
                run.id,
                run.seed,
                pts[run.point].describe()
            );
        }
    }
    let later = study.settings.budget - (design.len() + study.settings.confirm_repeats) * k;
    let later = later / k * k;
    let _ = writeln!(
        s,
        "then rounds of up to {} point(s) ({} run(s)) where the posterior needs them, until the posterior stops changing (every mean within {} SD and every interval's width within {:.0} % between rounds) or the budget: at most {later} run(s); then {} run(s) per target at the posterior mean ({} run(s)) to confirm it",
        study.settings.batch,
        study.settings.batch * k,
        study.settings.change,
        100.0 * study.settings.change,
        study.settings.confirm_repeats,
        study.settings.confirm_repeats * k
    );
    let (one, source) = if !per_run.is_empty() {
        (
            per_run.iter().sum::<f64>() / per_run.len() as f64,
            format!("the mean of the {} finished run(s)", per_run.len()),
        )
    } else if let Some(t) = study.run_time {
        (t, "run_time in the file".to_string())
    } else {
        let mid: Vec<f64> = study
            .parameters
            .iter()
            .map(|p| 0.5 * (p.range.0 + p.range.1))
            .collect();
        let bound = study
            .targets
            .iter()
            .enumerate()
            .filter_map(|(tk, t)| {
                t.base
                    .build(
                        &study.point(tk, 0, "check", &mid, 1),
                        1,
                        "check",
                        &study.label,
                        "calibration",
                    )
                    .ok()
                    .map(|(c, _)| cost_upper_bound(&c))
            })
            .fold(0.0, f64::max);
        (bound, "an upper bound from the cases' durations and sizes; set run_time for a better estimate".to_string())
    };
    let total = study.settings.budget.saturating_sub(finished);
    let _ = writeln!(
        s,
        "cost: at most {} simulation(s) ({finished} finished, at most {total} to run), about {} per run ({source}): at most {} of wall time on {jobs} job(s)",
        study.settings.budget,
        duration_words(one),
        duration_words(one * total as f64 / jobs as f64)
    );
    let _ = writeln!(s, "(dry run: nothing was run)");
    Ok(s)
}

/// `repose calibrate FILE` for a Bayesian file: loads, runs (or plans), prints its report to
/// `out`; the exit code.
///
/// # Errors
/// A report that cannot be written to `out`.
pub fn command(
    path: &Path,
    opts: &StudyOptions,
    dry: bool,
    out: &mut dyn std::io::Write,
) -> std::io::Result<u8> {
    let bad = |e: &StudyErrors| {
        eprintln!("{e}");
        2
    };
    let study = match load(path) {
        Ok(s) => s,
        Err(e) => return Ok(bad(&e)),
    };
    let failed = |f: StudyFailure| match f {
        StudyFailure::BadInput(e) => bad(&e),
        StudyFailure::Other(e) => match e.downcast_ref::<super::runner::Interrupted>() {
            Some(stop) => {
                eprintln!("{}: {stop}", path.display());
                stop.exit_code()
            }
            None => {
                eprintln!("error: {e:#}");
                1
            }
        },
    };
    if dry {
        return match dry_run(&study, opts) {
            Ok(t) => write!(out, "{t}").map(|()| 0),
            Err(f) => Ok(failed(f)),
        };
    }
    match calibrate(&study, opts) {
        Ok(o) => {
            writeln!(
                out,
                "calibration {}: bayesian, {} simulation(s) of a budget of {}; stopped: {}",
                study.name,
                o.simulations(),
                study.settings.budget,
                o.reason.words()
            )?;
            for (p, m) in study.parameters.iter().zip(&o.posterior.summary.marginals) {
                writeln!(
                    out,
                    "{} = {} (median {}), 95 % interval [{}, {}]",
                    p.name,
                    sig(m.mean),
                    sig(m.median),
                    sig(m.interval_95.0),
                    sig(m.interval_95.1)
                )?;
            }
            for w in &o.words {
                writeln!(out, "{w}")?;
            }
            // Failed runs make their parameters unlikely: say why they failed, so that a test set
            // up too small (not the material) is seen and mended.
            for (k, t) in study.targets.iter().enumerate() {
                let failed: Vec<&BayesRun> = o
                    .runs
                    .iter()
                    .filter(|r| r.target == k && r.result.status != RunStatus::Ok)
                    .collect();
                if let Some(first) = failed.first() {
                    writeln!(
                        out,
                        "target '{}': {} of {} run(s) gave no value, which the posterior reads as \
                         parameters the material does not have; the first: {} ({}). If the test \
                         itself is too small or too short for them, mend the target's set and run \
                         again",
                        t.name,
                        failed.len(),
                        o.runs.iter().filter(|r| r.target == k).count(),
                        first.result.detail,
                        first.result.run.id
                    )?;
                }
            }
            for ((t, p), c) in study
                .targets
                .iter()
                .zip(&o.posterior.predictions)
                .zip(&o.confirmations)
            {
                let conf = match c {
                    Some(Ok(c)) => format!(
                        "; confirmation {} ± {} (n = {}), p = {}: {}",
                        sig(c.sample.mean),
                        sig(c.sample.sd),
                        c.sample.n,
                        sig(c.test.p_two_sided),
                        if c.consistent {
                            "consistent"
                        } else {
                            "significantly different"
                        }
                    ),
                    Some(Err(e)) => format!("; confirmation: {e}"),
                    None => String::new(),
                };
                writeln!(
                    out,
                    "target '{}': measured {}, predicted {} [{}, {}]{conf}",
                    t.name,
                    sig(t.target.mean),
                    sig(p.mean),
                    sig(p.band_95.0),
                    sig(p.band_95.1)
                )?;
            }
            writeln!(out, "simulations: {}", o.simulations())?;
            writeln!(out, "report: {}", o.out_dir.join("report.html").display())?;
            Ok(0)
        }
        Err(f) => Ok(failed(f)),
    }
}
