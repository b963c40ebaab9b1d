//! The Bayesian calibration file: its TOML schema, its checks ([`load`]) and the checked
//! [`BayesStudy`] with the points and seeds of its runs.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use repose_lab::bayes::{self, Calibrator, Parameter, Problem, Settings, Uncertainty};

use super::TARGET_SEED_STRIDE;
use crate::study::StudyOptions;
use crate::study::file::{Paths, Setting, StudyError, StudyErrors, Writer, flatten, overlapping};
use crate::study::patch::KeyPath;
use crate::study::plan::{BaseCase, Point};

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
    crate::study::file::read_text(path)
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
    let text = crate::study::file::read_text(path)?;
    if let Some(e) = missing_method(&label, &text) {
        return Err(e.into());
    }
    let spec: FileSpec = toml::from_str(&text).map_err(|e| {
        crate::study::file::toml_error(&label, &text, &e).with_hint(
            "a Bayesian calibration file has only [calibration] with method = \"bayesian\", budget, [[calibration.parameters]] and [[calibration.targets]] (docs/studies.md)",
        )
    })?;
    let c = &spec.calibration;
    let mut errors: Vec<StudyError> = Vec::new();
    let run_time = check_scalars(c, &label, &mut errors);
    let set = match settings_of(&c.set, &label, "calibration.set") {
        Ok(s) => s,
        Err(e) => {
            errors.push(e);
            Vec::new()
        }
    };
    let parameters = parameters_of(c, &label, &mut errors);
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
    for (key, message) in overlapping(&writers, None) {
        errors.push(overlap(&label, key, message));
    }
    let targets = targets_of(c, &label, path, &writers, &mut errors);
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
    check_builds(study)
}

/// The checks of `[calibration]`'s own values, in `errors`; its `run_time` [s], if it gives one.
fn check_scalars(c: &CalibrationSpec, label: &str, errors: &mut Vec<StudyError>) -> Option<f64> {
    let mut err = |key: String, message: String, hint: Option<&str>| {
        let mut e = StudyError::new(label, key, message);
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
        + crate::study::file::MAX_REPEATS as u128;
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
    if c.confirm_repeats > crate::study::file::MAX_REPEATS {
        err(
            "calibration.confirm_repeats".into(),
            format!(
                "{} runs; at most {} (each point's runs have seeds 1000 apart)",
                c.confirm_repeats,
                crate::study::file::MAX_REPEATS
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
    match &c.run_time {
        None => None,
        Some(v) => match crate::study::file::numeric(v) {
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
    }
}

/// `[[calibration.parameters]]`, checked (the errors in `errors`).
fn parameters_of(
    c: &CalibrationSpec,
    label: &str,
    errors: &mut Vec<StudyError>,
) -> Vec<BayesParameter> {
    let mut parameters = Vec::new();
    let mut names = std::collections::BTreeSet::new();
    if c.parameters.is_empty() {
        errors.push(
            StudyError::new(label, "calibration.parameters", "none given")
                .with_hint("add [[calibration.parameters]] with name, path and range"),
        );
    }
    for (i, p) in c.parameters.iter().enumerate() {
        let key = format!("calibration.parameters[{i}]");
        let list = p.path.list();
        let mut paths = Vec::new();
        if list.is_empty() {
            errors.push(
                StudyError::new(label, format!("{key}.path"), "no path")
                    .with_hint("path = \"a.b\", or several: path = [\"a.b\", \"c.d\"]"),
            );
        }
        for t in &list {
            match KeyPath::parse(t) {
                Ok(k) => paths.push(k),
                Err(e) => errors.push(StudyError::new(label, format!("{key}.path"), e)),
            }
        }
        let name = p
            .name
            .clone()
            .unwrap_or_else(|| list.first().cloned().unwrap_or_default());
        if !names.insert(name.clone()) {
            errors.push(
                StudyError::new(
                    label,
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
                        label,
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
                    label,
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
    parameters
}

/// `[[calibration.targets]]`, checked with their base cases (the errors in `errors`); `writers`
/// are the case keys the file's set and parameters write.
fn targets_of(
    c: &CalibrationSpec,
    label: &str,
    path: &Path,
    writers: &[Writer<'_>],
    errors: &mut Vec<StudyError>,
) -> Vec<BayesTarget> {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    let mut targets = Vec::new();
    if c.targets.is_empty() {
        errors.push(
            StudyError::new(label, "calibration.targets", "none given")
                .with_hint("add [[calibration.targets]] with name, base_case, response and mean"),
        );
    }
    let mut target_names = std::collections::BTreeSet::new();
    for (i, t) in c.targets.iter().enumerate() {
        let key = format!("calibration.targets[{i}]");
        if t.name.trim().is_empty() || !target_names.insert(t.name.clone()) {
            errors.push(
                StudyError::new(
                    label,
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
                        label,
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
                label,
                format!("{key}.mean"),
                "is not finite",
            ));
        }
        let target_set = match settings_of(&t.set, label, &format!("{key}.set")) {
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
        for (k, message) in overlapping(&own, None)
            .into_iter()
            .chain(overlapping(&own, Some(writers)))
        {
            errors.push(overlap(label, k, message));
        }
        let base = match BaseCase::load(&dir.join(&t.base_case), label) {
            // A typo in `response` is found before any run, as in a sweep.
            Ok(b) => {
                let key = format!("{key}.response");
                match crate::study::response::check_study_response(
                    &t.response,
                    &b.case,
                    label,
                    &key,
                ) {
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
    targets
}

/// The study if every target's case builds at the centre and the two extreme corners of the
/// ranges; otherwise every error.
fn check_builds(study: BayesStudy) -> Result<BayesStudy, StudyErrors> {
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
                &study.label,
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

/// Two entries of the file that write one case key: one value would be dropped unseen, and the
/// calibration would identify something other than it says.
fn overlap(label: &str, key: String, message: String) -> StudyError {
    StudyError::new(label, key, message)
        .with_hint("let each case key be set by one entry of the file")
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

    pub(super) fn seed_of_target(&self, k: usize) -> u64 {
        self.settings.seed + TARGET_SEED_STRIDE * k as u64
    }

    pub(super) fn jobs(&self, opts: &StudyOptions) -> usize {
        opts.jobs.or(self.jobs).unwrap_or_else(crate::cores).max(1)
    }

    pub(super) fn out(&self, opts: &StudyOptions) -> PathBuf {
        opts.out_dir.clone().unwrap_or_else(|| {
            crate::study::default_out_dir(&self.path, crate::study::Mode::Calibrate)
        })
    }
}
