//! The study file: what to run (a base case, a grid of parameter values, repeats), what to compare
//! it with (experimental means ± SD) and, for `repose calibrate`, which parameter to calibrate
//! against which target. TOML read through serde with `deny_unknown_fields`, so a typo is an
//! error; the format is documented in `docs/studies.md`.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::patch::KeyPath;

/// Largest number of repeats per point: seeds are `seed + 1000·point + repeat`.
pub const MAX_REPEATS: usize = 999;

/// One problem in a study file.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyError {
    /// The study file (or the case file) the problem is in.
    pub file: String,
    /// The key in the study file, such as `study.parameters[1].values`; empty for the whole file.
    pub key: String,
    /// What is wrong.
    pub message: String,
    /// How to fix it.
    pub hint: Option<String>,
}

impl StudyError {
    /// A problem at `key` of `file`.
    pub fn new(file: &str, key: impl Into<String>, message: impl Into<String>) -> StudyError {
        StudyError {
            file: file.to_string(),
            key: key.into(),
            message: message.into(),
            hint: None,
        }
    }

    /// With a hint.
    pub fn with_hint(mut self, hint: impl Into<String>) -> StudyError {
        self.hint = Some(hint.into());
        self
    }
}

impl fmt::Display for StudyError {
    /// `file: key: message; hint: hint`, each part shortened as a case file's problems are
    /// ([`repose_case::errors::shorten`]): a long value quoted in it is shown as an excerpt.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use repose_case::errors::shorten;
        if !self.file.is_empty() {
            write!(f, "{}: ", shorten(&self.file))?;
        }
        if !self.key.is_empty() {
            write!(f, "{}: ", shorten(&self.key))?;
        }
        f.write_str(&shorten(&self.message))?;
        if let Some(h) = &self.hint {
            write!(f, "; hint: {}", shorten(h))?;
        }
        Ok(())
    }
}

/// A TOML error of the study file `label` (text `text`) as a problem at its line and column
/// (`file:line:column`), in the parser's words without the source line it would quote (a
/// line of the file can be 100 kB long).
pub fn toml_error(label: &str, text: &str, e: &toml::de::Error) -> StudyError {
    let file = match e.span() {
        Some(span) => format!(
            "{label}:{}",
            repose_case::Location::of_offset(text, span.start)
        ),
        None => label.to_string(),
    };
    StudyError::new(&file, "", e.message().trim().to_string())
}

/// Every problem found in a study; never empty when returned as an error. The binary exits with
/// code 2 on them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StudyErrors {
    /// The problems, in the order found.
    pub errors: Vec<StudyError>,
}

impl From<StudyError> for StudyErrors {
    fn from(e: StudyError) -> Self {
        StudyErrors { errors: vec![e] }
    }
}

impl fmt::Display for StudyErrors {
    /// One problem per line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for StudyErrors {}

/// One key path or several set to the same value (`path = "a.b"` or `path = ["a.b", "c.d"]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Paths {
    /// One path
    One(String),
    /// Several paths, all set to the value
    Many(Vec<String>),
}

impl Paths {
    /// The paths as written.
    pub fn list(&self) -> Vec<String> {
        match self {
            Paths::One(p) => vec![p.clone()],
            Paths::Many(ps) => ps.clone(),
        }
    }
}

/// `[[study.parameters]]`: one axis of the grid.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    /// The case key(s) the values go to.
    pub path: Paths,
    /// A short name for tables and plots (default: the first path).
    #[serde(default)]
    pub name: Option<String>,
    /// The values, as a case file writes them (numbers, strings with units, names).
    pub values: Vec<toml::Value>,
}

/// `[[study.experiment]]`: a measured mean ± SD to compare a point with.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    /// The point it belongs to: `{ path = value, ... }` (only the paths given must match).
    #[serde(default)]
    pub point: Option<toml::Table>,
    /// The point by the value of the only swept parameter.
    #[serde(default)]
    pub x: Option<toml::Value>,
    /// Mean [unit of the response]
    pub mean: f64,
    /// Sample standard deviation [unit of the response]
    #[serde(default)]
    pub sd: Option<f64>,
    /// Number of measurements
    #[serde(default)]
    pub n: Option<usize>,
    /// Half-width of an "about" value (no SD: shown, not tested) [unit of the response]
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Where the value comes from.
    #[serde(default)]
    pub source: Option<String>,
}

/// `[study]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// Name, used in titles.
    pub name: String,
    /// The case every run starts from, relative to the study file.
    pub base_case: PathBuf,
    /// Runs per point.
    #[serde(default = "one")]
    pub repeats: usize,
    /// Base seed: run r of point p gets `seed + 1000·p + r`.
    #[serde(default = "one_u64")]
    pub seed: u64,
    /// Runs at once (default: the number of cores; `--jobs` overrides).
    #[serde(default)]
    pub jobs: Option<usize>,
    /// Key path of the response in each run's summary.json.
    #[serde(default = "default_response")]
    pub response: String,
    /// Axis label of the response (default: from the key).
    #[serde(default)]
    pub response_label: Option<String>,
    /// Significance level of the t-tests.
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// Expected wall time of one run on one core, for `--dry-run` (seconds or `"8 min"`).
    #[serde(default)]
    pub run_time: Option<toml::Value>,
    /// Case keys set in every run: `{ "path" = value }` or nested tables.
    #[serde(default)]
    pub set: toml::Table,
    /// The grid (product of the axes); none: one point.
    #[serde(default)]
    pub parameters: Vec<ParameterSpec>,
    /// Experimental values to compare with.
    #[serde(default)]
    pub experiment: Vec<ExperimentSpec>,
    /// Where the runs run: `"local"` (the default) or `"slurm"` (`--scheduler` overrides).
    #[serde(default)]
    pub scheduler: Option<String>,
}

/// `[slurm]`: how runs are submitted with `scheduler = "slurm"` (docs/cluster.md).
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SlurmSpec {
    /// `--partition`.
    #[serde(default)]
    pub partition: Option<String>,
    /// Time limit of each run: minutes, a time with a unit (`"2 h"`), or Slurm's `D-HH:MM:SS`.
    #[serde(default)]
    pub time_limit: Option<toml::Value>,
    /// CPUs of each run (its threads).
    #[serde(default)]
    pub cpus_per_run: Option<usize>,
    /// Memory of each run, as Slurm writes it (`"4G"`).
    #[serde(default)]
    pub memory: Option<String>,
    /// Further sbatch arguments, one per entry.
    #[serde(default)]
    pub sbatch_args: Vec<String>,
    /// The most runs of one batch running at once.
    #[serde(default)]
    pub max_running: Option<usize>,
    /// Times a failed run is submitted again.
    #[serde(default)]
    pub retries: Option<usize>,
}

/// `target = { mean, sd?, n? }`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// The response to reach [unit of the response]
    pub mean: f64,
    /// Its SD, when it is itself a measured mean [unit of the response]
    #[serde(default)]
    pub sd: Option<f64>,
    /// Its number of measurements
    #[serde(default)]
    pub n: Option<usize>,
}

/// How the calibration's fit is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelSpec {
    /// A quadratic when its x² term is significant at `alpha`, else a line
    #[default]
    Automatic,
    /// A line
    Linear,
    /// A quadratic
    Quadratic,
}

/// `[calibration]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSpec {
    /// The case key(s) of the calibrated parameter.
    pub path: Paths,
    /// Its short name.
    #[serde(default)]
    pub name: Option<String>,
    /// The design range [a, b], in SI (two numbers: checked, not cut to two).
    pub range: Vec<f64>,
    /// Evenly spaced design points, ends included.
    pub points: usize,
    /// Runs per design point (default: the study's repeats).
    #[serde(default)]
    pub repeats: Option<usize>,
    /// The mean response to reach.
    pub target: TargetSpec,
    /// Runs at the estimate to confirm it (0: none).
    #[serde(default = "five")]
    pub confirm_repeats: usize,
    /// The fit.
    #[serde(default)]
    pub model: ModelSpec,
    /// Confidence level of the estimate's interval.
    #[serde(default = "default_confidence")]
    pub confidence: f64,
}

/// `[[validation]]`: a grid run with the calibrated value and tested against the experiment.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationSpec {
    /// Name of the group (a series in the plot).
    pub name: String,
    /// Runs per point (default: the study's repeats).
    #[serde(default)]
    pub repeats: Option<usize>,
    /// Case keys set in every run of the group.
    #[serde(default)]
    pub set: toml::Table,
    /// The grid.
    #[serde(default)]
    pub parameters: Vec<ParameterSpec>,
    /// Experimental values.
    #[serde(default)]
    pub experiment: Vec<ExperimentSpec>,
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFileSpec {
    /// `[study]`
    pub study: StudySpec,
    /// `[calibration]`
    #[serde(default)]
    pub calibration: Option<CalibrationSpec>,
    /// `[[validation]]`
    #[serde(default)]
    pub validation: Vec<ValidationSpec>,
    /// `[slurm]`
    #[serde(default)]
    pub slurm: Option<SlurmSpec>,
}

fn one() -> usize {
    1
}
fn one_u64() -> u64 {
    1
}
fn five() -> usize {
    5
}
fn default_response() -> String {
    "angle_of_repose_deg".into()
}
fn default_alpha() -> f64 {
    0.05
}
fn default_confidence() -> f64 {
    0.95
}

/// A grid axis, checked: its paths parsed.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Name for tables and plots.
    pub name: String,
    /// The key paths set to each value.
    pub paths: Vec<KeyPath>,
    /// The values.
    pub values: Vec<toml::Value>,
}

/// A fixed setting: a path and its value.
pub type Setting = (KeyPath, toml::Value);

/// An experiment entry, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The paths and values the point must have (empty: every point).
    pub point: Vec<(String, toml::Value)>,
    /// Mean, SD, n, tolerance.
    pub mean: f64,
    /// SD
    pub sd: Option<f64>,
    /// n
    pub n: Option<usize>,
    /// "about" half-width
    pub tolerance: Option<f64>,
    /// Source
    pub source: Option<String>,
}

/// A checked grid with its settings and experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Name of the group ("sweep", or a validation group's name).
    pub name: String,
    /// Settings of every run of the grid.
    pub set: Vec<Setting>,
    /// The axes.
    pub parameters: Vec<Parameter>,
    /// Runs per point.
    pub repeats: usize,
    /// Experiment.
    pub experiment: Vec<Experiment>,
}

/// The calibration, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Name of the parameter.
    pub name: String,
    /// Its paths.
    pub paths: Vec<KeyPath>,
    /// Design range.
    pub range: (f64, f64),
    /// Design points.
    pub points: usize,
    /// Runs per point.
    pub repeats: usize,
    /// Target.
    pub target: TargetSpec,
    /// Confirmation runs.
    pub confirm_repeats: usize,
    /// Fit.
    pub model: ModelSpec,
    /// Confidence level.
    pub confidence: f64,
}

/// A study file, read and checked (its cases are checked when the runs are planned).
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The study file.
    pub path: PathBuf,
    /// Its label in messages.
    pub label: String,
    /// `[study] name`.
    pub name: String,
    /// The base case, resolved against the study file's folder.
    pub base_case: PathBuf,
    /// Base seed.
    pub seed: u64,
    /// Runs at once, if the file says.
    pub jobs: Option<usize>,
    /// Response key path in summary.json.
    pub response: String,
    /// Response axis label.
    pub response_label: String,
    /// Significance level.
    pub alpha: f64,
    /// Expected wall time of one run [s], if the file says.
    pub run_time: Option<f64>,
    /// The sweep grid (`[study]` settings, parameters, repeats, experiment).
    pub sweep: Grid,
    /// `[calibration]`.
    pub calibration: Option<Calibration>,
    /// `[[validation]]` groups.
    pub validation: Vec<Grid>,
    /// The file's text (for the report).
    pub text: String,
    /// Where the runs run (`scheduler` and `[slurm]`).
    pub scheduler: super::scheduler::Scheduler,
    /// The `[slurm]` options, whatever `scheduler` says: `--scheduler slurm` on the command
    /// line starts from them.
    pub slurm: super::scheduler::SlurmOptions,
}

/// A time limit as Slurm's `--time` takes it: minutes (an integer), a time with a unit
/// (`"90 min"`, `"2 h"`: rounded up to whole seconds) or Slurm's own `[D-]HH:MM:SS`, `MM:SS`,
/// `MM`, `D-HH`, `D-HH:MM`.
pub fn slurm_time(v: &toml::Value) -> Result<String, String> {
    let slurm_form = |s: &str| {
        let (days, rest) = match s.split_once('-') {
            Some((d, r)) => (Some(d), r),
            None => (None, s),
        };
        days.is_none_or(|d| !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()))
            && rest.split(':').count() <= 3
            && rest
                .split(':')
                .all(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_digit()))
    };
    match v {
        toml::Value::Integer(m) if *m > 0 => Ok(m.to_string()),
        toml::Value::String(s) if slurm_form(s.trim()) => Ok(s.trim().to_string()),
        toml::Value::String(s) => match seconds(v) {
            Some(t) if t > 0.0 && t < 1e9 => {
                let t = t.ceil() as u64;
                Ok(format!(
                    "{}-{:02}:{:02}:{:02}",
                    t / 86400,
                    t / 3600 % 24,
                    t / 60 % 60,
                    t % 60
                ))
            }
            _ => Err(format!("'{s}' is not a time limit")),
        },
        other => Err(format!("{other} is not a time limit")),
    }
}

/// Whether `m` is a memory size as Slurm's `--mem` takes it (`4000`, `500M`, `4G`).
pub fn slurm_memory_ok(m: &str) -> bool {
    let m = m.trim();
    let digits = m.trim_end_matches(|c: char| "KMGTkmgt".contains(c));
    !digits.is_empty() && m.len() - digits.len() <= 1 && digits.chars().all(|c| c.is_ascii_digit())
}

/// The scheduler a study file asks for, and its `[slurm]` options (also those of
/// `--scheduler slurm` on the command line, which overrides only the options it gives), checked.
fn scheduler_of(
    name: Option<&str>,
    spec: Option<&SlurmSpec>,
    err: &mut ErrFn<'_>,
) -> (super::scheduler::Scheduler, super::scheduler::SlurmOptions) {
    use super::scheduler::{Scheduler, SlurmOptions, control_words};
    let mut o = SlurmOptions::default();
    if let Some(sp) = spec {
        // Each value goes into a job script's line: a line break in one would start a command.
        let texts = [
            ("slurm.partition", &sp.partition),
            ("slurm.memory", &sp.memory),
        ];
        for (key, value) in texts {
            if let Some(words) = value.as_deref().and_then(control_words) {
                err(
                    key.into(),
                    words,
                    Some("one line of printable text, as sbatch takes the option"),
                );
            }
        }
        if let Some(words) = sp
            .time_limit
            .as_ref()
            .and_then(|t| t.as_str())
            .and_then(control_words)
        {
            err("slurm.time_limit".into(), words, None);
        }
        o.partition = sp.partition.clone();
        if let Some(t) = &sp.time_limit {
            match slurm_time(t) {
                Ok(t) => o.time_limit = Some(t),
                Err(e) => err(
                    "slurm.time_limit".into(),
                    e,
                    Some("minutes, a time with a unit (\"2 h\") or Slurm's D-HH:MM:SS"),
                ),
            }
        }
        if let Some(c) = sp.cpus_per_run {
            if c == 0 {
                err(
                    "slurm.cpus_per_run".into(),
                    "must be at least 1".into(),
                    None,
                );
            }
            o.cpus_per_run = c.max(1);
        }
        if let Some(m) = &sp.memory {
            if !slurm_memory_ok(m) {
                err(
                    "slurm.memory".into(),
                    format!("'{m}' is not a memory size as Slurm writes it"),
                    Some("megabytes, or a number with K, M, G or T: memory = \"4G\""),
                );
            }
            o.memory = Some(m.trim().to_string());
        }
        for (i, a) in sp.sbatch_args.iter().enumerate() {
            let hint = "one option per entry: sbatch_args = [\"--account=lab\", \"--qos=short\"]";
            if let Some(words) = control_words(a) {
                err(format!("slurm.sbatch_args[{i}]"), words, Some(hint));
            } else if !a.starts_with('-') {
                err(
                    format!("slurm.sbatch_args[{i}]"),
                    format!("'{a}' is not an sbatch option"),
                    Some(hint),
                );
            }
        }
        o.sbatch_args = sp.sbatch_args.clone();
        if sp.max_running == Some(0) {
            err(
                "slurm.max_running".into(),
                "must be at least 1".into(),
                None,
            );
        }
        o.max_running = sp.max_running;
        if let Some(r) = sp.retries {
            if r > 100 {
                err(
                    "slurm.retries".into(),
                    format!("{r} retries; at most 100"),
                    None,
                );
            }
            o.retries = r;
        }
    }
    let scheduler = match name {
        None | Some("local") => Scheduler::Local,
        Some("slurm") => Scheduler::Slurm(o.clone()),
        Some(other) => {
            err(
                "study.scheduler".into(),
                format!("'{other}' is not a scheduler"),
                Some("scheduler = \"local\" (the default) or \"slurm\""),
            );
            Scheduler::Local
        }
    };
    (scheduler, o)
}

/// Flattens a table of settings into (dotted path, value): a non-empty table is descended into,
/// anything else (including an empty table) is a value. So `"a.b" = 1` and `a = { b = 1 }` both
/// give `a.b = 1`.
pub fn flatten(table: &toml::Table) -> Vec<(String, toml::Value)> {
    fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
        for (k, v) in t {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(inner) if !inner.is_empty() => walk(&path, inner, out),
                _ => out.push((path, v.clone())),
            }
        }
    }
    let mut out = Vec::new();
    walk("", table, &mut out);
    out
}

/// Largest study file read [bytes]: a case file's cap. A study file is a few kB of TOML.
pub const MAX_STUDY_FILE_BYTES: u64 = repose_case::files::MAX_CASE_FILE_BYTES;

/// The text of the study file at `path`: a regular file (a FIFO would block the read, a device
/// such as `/dev/zero` never end it) of at most [`MAX_STUDY_FILE_BYTES`], in UTF-8.
pub fn read_text(path: &Path) -> Result<String, StudyError> {
    use repose_case::files::read_capped;
    let label = path.display().to_string();
    let refuse = |message: String| {
        StudyError::new(&label, "", message)
            .with_hint("a study file is a few kB of TOML text in a regular file")
    };
    let meta =
        std::fs::metadata(path).map_err(|e| refuse(format!("cannot read the study file: {e}")))?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a folder"
        } else {
            "not a regular file (a pipe, a device or a socket)"
        };
        return Err(refuse(format!("cannot read the study file: it is {kind}")));
    }
    let bytes = read_capped(path, MAX_STUDY_FILE_BYTES, "a study file")
        .map_err(|e| refuse(format!("cannot read the study file: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        refuse(format!(
            "the study file is not UTF-8 text (byte {} is not)",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Reads and checks the study file at `path`.
pub fn load(path: &Path) -> Result<Study, StudyErrors> {
    let text = read_text(path)?;
    parse(&text, path)
}

/// Reads and checks the text of a study file; `path` locates its base case and names it.
pub fn parse(text: &str, path: &Path) -> Result<Study, StudyErrors> {
    let label = path.display().to_string();
    let spec: StudyFileSpec = toml::from_str(text).map_err(|e| {
        toml_error(&label, text, &e).with_hint(
            "the keys of a study file are listed in docs/studies.md; [study] needs name and base_case",
        )
    })?;
    let mut errors = Vec::new();
    let mut err = |key: String, message: String, hint: Option<&str>| {
        let mut e = StudyError::new(&label, key, message);
        if let Some(h) = hint {
            e = e.with_hint(h);
        }
        errors.push(e);
    };
    let s = &spec.study;
    if s.name.trim().is_empty() {
        err(
            "study.name".into(),
            "is empty".into(),
            Some("name the study"),
        );
    }
    let check_repeats = |key: &str, r: usize, err: &mut dyn FnMut(String, String, Option<&str>)| {
        if !(1..=MAX_REPEATS).contains(&r) {
            err(
                key.into(),
                format!("{r} repeats; between 1 and {MAX_REPEATS} are allowed"),
                Some("seeds are seed + 1000·point + repeat, so a point has fewer than 1000 runs"),
            );
        }
    };
    check_repeats("study.repeats", s.repeats, &mut err);
    if s.jobs == Some(0) {
        err("study.jobs".into(), "must be at least 1".into(), None);
    }
    if !(s.alpha > 0.0 && s.alpha < 1.0) {
        err(
            "study.alpha".into(),
            format!("{} is not strictly between 0 and 1", s.alpha),
            Some("the usual level is alpha = 0.05"),
        );
    }
    if s.response.trim().is_empty() {
        err("study.response".into(), "is empty".into(), None);
    }
    let run_time = match &s.run_time {
        None => None,
        Some(v) => match seconds(v) {
            Some(t) if t > 0.0 => Some(t),
            _ => {
                err(
                    "study.run_time".into(),
                    format!("{v} is not a positive time"),
                    Some("seconds, or a string with a unit: run_time = \"8 min\""),
                );
                None
            }
        },
    };

    let sweep = grid(
        "study",
        "sweep",
        &s.set,
        &s.parameters,
        s.repeats,
        &s.experiment,
        &mut err,
    );
    let mut validation = Vec::new();
    let mut names = std::collections::BTreeSet::new();
    for (i, v) in spec.validation.iter().enumerate() {
        let key = format!("validation[{i}]");
        if v.name.trim().is_empty() || !names.insert(v.name.clone()) {
            err(
                format!("{key}.name"),
                format!("'{}' is empty or used twice", v.name),
                Some("give each validation group its own name"),
            );
        }
        let repeats = v.repeats.unwrap_or(s.repeats);
        check_repeats(&format!("{key}.repeats"), repeats, &mut err);
        validation.push(grid(
            &key,
            &v.name,
            &v.set,
            &v.parameters,
            repeats,
            &v.experiment,
            &mut err,
        ));
    }
    if !spec.validation.is_empty() && spec.calibration.is_none() {
        err(
            "validation".into(),
            "validation groups without a [calibration]".into(),
            Some("validation runs use the calibrated value: add [calibration]"),
        );
    }
    let calibration = spec.calibration.as_ref().map(|c| {
        let paths = parse_paths("calibration.path", &c.path, &mut err);
        let range = range_of("calibration.range", &c.range, &mut err);
        let (a, b) = range.unwrap_or((0.0, 1.0));
        if range.is_some() && !(a.is_finite() && b.is_finite() && a < b) {
            err(
                "calibration.range".into(),
                format!("[{a}, {b}] must be finite with a < b"),
                Some("range = [0.0, 0.05]"),
            );
        }
        if c.points < 2 {
            err(
                "calibration.points".into(),
                format!("{} point(s); at least 2 are needed for a line", c.points),
                Some("4–6 points with 5–10 repeats suit the scatter of a piling test"),
            );
        }
        let repeats = c.repeats.unwrap_or(s.repeats);
        check_repeats("calibration.repeats", repeats, &mut err);
        if c.confirm_repeats == 1 || c.confirm_repeats > MAX_REPEATS {
            err(
                "calibration.confirm_repeats".into(),
                format!(
                    "{} confirmation runs: 0 (none) or 2 to {MAX_REPEATS} (a t-test needs two)",
                    c.confirm_repeats
                ),
                None,
            );
        }
        check_measured(
            "calibration.target",
            c.target.mean,
            c.target.sd,
            c.target.n,
            &mut err,
        );
        if !(c.confidence > 0.0 && c.confidence < 1.0) {
            err(
                "calibration.confidence".into(),
                format!("{} is not strictly between 0 and 1", c.confidence),
                Some("confidence = 0.95"),
            );
        }
        Calibration {
            name: c
                .name
                .clone()
                .unwrap_or_else(|| c.path.list().first().cloned().unwrap_or_default()),
            paths,
            range: (a, b),
            points: c.points,
            repeats,
            target: c.target.clone(),
            confirm_repeats: c.confirm_repeats,
            model: c.model,
            confidence: c.confidence,
        }
    });
    let largest_point = sweep_points(&sweep)
        + calibration.as_ref().map_or(0, |c| c.points + 1)
        + validation.iter().map(sweep_points).sum::<usize>();
    if s.seed
        .checked_add(1000 * largest_point as u64 + MAX_REPEATS as u64)
        .is_none_or(|v| v > i64::MAX as u64)
    {
        err(
            "study.seed".into(),
            format!("{} is too large for {largest_point} points", s.seed),
            Some("seeds are seed + 1000·point + repeat and must fit a case file's integer"),
        );
    }
    // Two entries that write one case key: one value would be dropped unseen.
    let set_writers = |g: &Grid, key: &str| -> Vec<(String, KeyPath)> {
        g.set
            .iter()
            .map(|(p, _)| (format!("{key}.set.{p}"), p.clone()))
            .collect()
    };
    let study_set = set_writers(&sweep, "study");
    if let Some(c) = &calibration {
        let calibrated: Vec<Writer<'_>> = c
            .paths
            .iter()
            .map(|p| ("calibration.path".to_string(), p))
            .collect();
        let set: Vec<Writer<'_>> = study_set.iter().map(|(k, p)| (k.clone(), p)).collect();
        report_overlaps(&calibrated, None, &mut err);
        report_overlaps(&calibrated, Some(&set), &mut err);
        let mut outer = set;
        outer.extend(calibrated);
        for (i, g) in validation.iter().enumerate() {
            let key = format!("validation[{i}]");
            let own = set_writers(g, &key);
            let mut inner: Vec<Writer<'_>> = own.iter().map(|(k, p)| (k.clone(), p)).collect();
            inner.extend(grid_writers(g, &key));
            report_overlaps(&inner, Some(&outer), &mut err);
        }
    }
    let (scheduler, slurm) = scheduler_of(s.scheduler.as_deref(), spec.slurm.as_ref(), &mut err);
    if !errors.is_empty() {
        return Err(StudyErrors { errors });
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let response_label = s
        .response_label
        .clone()
        .unwrap_or_else(|| default_response_label(&s.response));
    Ok(Study {
        path: path.to_path_buf(),
        label,
        name: s.name.clone(),
        base_case: normalise(&dir.join(&s.base_case)),
        seed: s.seed,
        jobs: s.jobs,
        response: s.response.clone(),
        response_label,
        alpha: s.alpha,
        run_time,
        sweep,
        calibration,
        validation,
        text: text.to_string(),
        scheduler,
        slurm,
    })
}

/// `a/b/../c` as `a/c`, lexically (for messages; the file system is not asked).
fn normalise(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            Component::CurDir if !out.as_os_str().is_empty() => {}
            other => out.push(other),
        }
    }
    out
}

/// The axis label of a response key.
fn default_response_label(response: &str) -> String {
    match response {
        "kinetic_energy" => "kinetic energy at the end [J]".into(),
        // An experiment's response, as its file in repose-lab names it.
        other => {
            repose_lab::experiment::response_label(other).map_or(other.to_string(), Into::into)
        }
    }
}

/// Number of points of a grid (the product of its axes' lengths; 1 with none).
pub fn sweep_points(g: &Grid) -> usize {
    g.parameters.iter().map(|p| p.values.len()).product()
}

type ErrFn<'a> = dyn FnMut(String, String, Option<&str>) + 'a;

/// A range `[lower, upper]` as written at `key`: exactly two numbers (a third would otherwise be
/// dropped unseen). Whether they make an interval is the caller's check.
pub(super) fn range_of(key: &str, range: &[f64], err: &mut ErrFn<'_>) -> Option<(f64, f64)> {
    match range {
        [a, b] => Some((*a, *b)),
        other => {
            err(
                key.into(),
                format!(
                    "{} number(s); a range is two numbers, [lower, upper]",
                    other.len()
                ),
                Some("range = [0.3, 0.9]"),
            );
            None
        }
    }
}

/// A case key written by a study: where in the study file (`study.parameters[1].path`) and
/// the key path.
pub(super) type Writer<'a> = (String, &'a KeyPath);

/// Each pair of `writers` (with `others` given: each pair of one of `writers` and one of
/// `others`, none when `others` is empty) that write the same place of the case, as (study key,
/// message): a run would take one of the two values and drop the other unseen, so that the
/// study varies or calibrates something other than it says.
pub(super) fn overlapping(
    writers: &[Writer<'_>],
    others: Option<&[Writer<'_>]>,
) -> Vec<(String, String)> {
    let mut pairs = Vec::new();
    match others {
        None => {
            for (i, a) in writers.iter().enumerate() {
                for b in &writers[i + 1..] {
                    pairs.push((a, b));
                }
            }
        }
        Some(others) => {
            for a in others {
                for b in writers {
                    pairs.push((a, b));
                }
            }
        }
    }
    pairs
        .into_iter()
        .filter(|(a, b)| a.1.overlaps(b.1))
        .map(|((ka, pa), (kb, pb))| {
            let what = if pa.text() == pb.text() {
                format!("'{pa}'")
            } else {
                format!("'{pa}' and '{pb}'")
            };
            (
                kb.clone(),
                format!(
                    "{what} of {ka} and {kb} write the same case key: a run would take one \
                     value and drop the other"
                ),
            )
        })
        .collect()
}

/// The parameters' key paths of grid `g` at `key`, as writers.
fn grid_writers<'a>(g: &'a Grid, key: &str) -> Vec<Writer<'a>> {
    g.parameters
        .iter()
        .enumerate()
        .flat_map(|(i, p)| {
            p.paths
                .iter()
                .map(move |k| (format!("{key}.parameters[{i}].path"), k))
        })
        .collect()
}

/// [`overlapping`] reported through `err`, with the hint.
fn report_overlaps(writers: &[Writer<'_>], others: Option<&[Writer<'_>]>, err: &mut ErrFn<'_>) {
    for (key, message) in overlapping(writers, others) {
        err(
            key,
            message,
            Some("let each case key be set by one entry of the study file"),
        );
    }
}

fn parse_paths(key: &str, paths: &Paths, err: &mut ErrFn<'_>) -> Vec<KeyPath> {
    let list = paths.list();
    if list.is_empty() {
        err(key.into(), "no path".into(), Some("path = \"a.b\""));
    }
    list.iter()
        .filter_map(|p| match KeyPath::parse(p) {
            Ok(k) => Some(k),
            Err(e) => {
                err(
                    key.into(),
                    e,
                    Some(
                        "a path is dotted keys with [i] or [a,b] selectors, e.g. interactions[pellet,steel].sliding_friction",
                    ),
                );
                None
            }
        })
        .collect()
}

fn check_measured(key: &str, mean: f64, sd: Option<f64>, n: Option<usize>, err: &mut ErrFn<'_>) {
    if !mean.is_finite() {
        err(format!("{key}.mean"), format!("{mean} is not finite"), None);
    }
    match (sd, n) {
        (Some(sd), Some(n)) => {
            if !(sd.is_finite() && sd >= 0.0) {
                err(
                    format!("{key}.sd"),
                    format!("{sd} is not a non-negative number"),
                    None,
                );
            }
            if n < 2 {
                err(
                    format!("{key}.n"),
                    format!("n = {n}; a standard deviation needs at least 2 values"),
                    None,
                );
            }
        }
        (None, None) => {}
        _ => err(
            key.into(),
            "sd and n go together".into(),
            Some("give both (a measured mean ± SD of n values) or neither (an exact value)"),
        ),
    }
}

#[allow(clippy::too_many_arguments)]
fn grid(
    key: &str,
    name: &str,
    set: &toml::Table,
    parameters: &[ParameterSpec],
    repeats: usize,
    experiment: &[ExperimentSpec],
    err: &mut ErrFn<'_>,
) -> Grid {
    let set: Vec<Setting> = flatten(set)
        .into_iter()
        .filter_map(|(p, v)| match KeyPath::parse(&p) {
            Ok(k) => Some((k, v)),
            Err(e) => {
                err(format!("{key}.set"), e, None);
                None
            }
        })
        .collect();
    let mut params = Vec::new();
    for (i, p) in parameters.iter().enumerate() {
        let pkey = format!("{key}.parameters[{i}]");
        let paths = parse_paths(&format!("{pkey}.path"), &p.path, err);
        if p.values.is_empty() {
            err(
                format!("{pkey}.values"),
                "is empty".into(),
                Some("values = [0.1, 0.2, 0.3]"),
            );
        }
        params.push(Parameter {
            name: p
                .name
                .clone()
                .unwrap_or_else(|| p.path.list().first().cloned().unwrap_or_default()),
            paths,
            values: p.values.clone(),
        });
    }
    let grid_set: Vec<(String, KeyPath)> = set
        .iter()
        .map(|(p, _)| (format!("{key}.set.{p}"), p.clone()))
        .collect();
    let mut writers: Vec<Writer<'_>> = grid_set.iter().map(|(k, p)| (k.clone(), p)).collect();
    for (i, p) in params.iter().enumerate() {
        writers.extend(
            p.paths
                .iter()
                .map(|k| (format!("{key}.parameters[{i}].path"), k)),
        );
    }
    report_overlaps(&writers, None, err);
    let mut exps = Vec::new();
    for (i, e) in experiment.iter().enumerate() {
        let ekey = format!("{key}.experiment[{i}]");
        check_measured(&ekey, e.mean, e.sd, e.n, err);
        if let Some(t) = e.tolerance
            && !(t.is_finite() && t > 0.0)
        {
            err(
                format!("{ekey}.tolerance"),
                format!("{t} is not a positive number"),
                None,
            );
        }
        let point = match (&e.point, &e.x) {
            (Some(_), Some(_)) => {
                err(
                    ekey.clone(),
                    "both point and x".into(),
                    Some("x names the point by the only swept parameter; point by any paths"),
                );
                Vec::new()
            }
            (Some(table), None) => {
                let flat = flatten(table);
                for (p, _) in &flat {
                    if !params
                        .iter()
                        .any(|q| q.paths.iter().any(|k| k.text() == p) || q.name == *p)
                    {
                        err(
                            format!("{ekey}.point"),
                            format!("'{p}' is not a swept parameter of {key}"),
                            Some("use the path (or name) of a [[...parameters]] entry"),
                        );
                    }
                }
                flat
            }
            (None, Some(x)) => {
                if params.len() != 1 {
                    err(
                        format!("{ekey}.x"),
                        format!(
                            "x needs exactly one swept parameter, {key} has {}",
                            params.len()
                        ),
                        Some("name the point with point = { path = value, ... }"),
                    );
                    Vec::new()
                } else {
                    vec![(params[0].name.clone(), x.clone())]
                }
            }
            (None, None) => Vec::new(),
        };
        exps.push(Experiment {
            point,
            mean: e.mean,
            sd: e.sd,
            n: e.n,
            tolerance: e.tolerance,
            source: e.source.clone(),
        });
    }
    Grid {
        name: name.to_string(),
        set,
        parameters: params,
        repeats,
        experiment: exps,
    }
}

/// A time as seconds: a number, or a string with a unit of time.
fn seconds(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        toml::Value::String(s) => match repose_case::units::parse_quantity(s, "\"8 min\"") {
            Ok((t, d)) if d == repose_case::units::Dimension::TIME => Some(t),
            _ => None,
        },
        _ => None,
    }
}

/// A value as a number in SI, when it is one (a number, or a string with a unit), with its
/// dimension.
pub fn numeric(v: &toml::Value) -> Option<(f64, repose_case::units::Dimension)> {
    use repose_case::units::Dimension;
    match v {
        toml::Value::Integer(i) => Some((*i as f64, Dimension::NONE)),
        toml::Value::Float(f) => Some((*f, Dimension::NONE)),
        toml::Value::String(s) => repose_case::units::parse_quantity(s, "\"105 mm\"").ok(),
        _ => None,
    }
}

/// Whether two values are the same setting: equal numbers in SI (to 1e-9 relative), or equal
/// otherwise.
pub fn same_value(a: &toml::Value, b: &toml::Value) -> bool {
    match (numeric(a), numeric(b)) {
        (Some((x, _)), Some((y, _))) => (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-300),
        _ => a == b,
    }
}

/// A value as people read it: floats to six significant digits (`0.566667`), strings without
/// quotes.
pub fn short_value(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) if f.is_finite() && *f != 0.0 => {
            let digits = (5 - f.abs().log10().floor() as i32).clamp(0, 17) as usize;
            let text = format!("{f:.digits$}");
            let text = if text.contains('.') {
                text.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                text
            };
            if text.parse::<f64>().is_ok_and(|x| x != 0.0) {
                text
            } else {
                format!("{f:.5e}")
            }
        }
        other => display_value(other),
    }
}

/// A value as a case file writes it, for tables: `0.2`, `"105 mm"` without quotes.
pub fn display_value(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_experiments_response_is_labelled_with_its_unit() {
        assert_eq!(
            default_response_label("angle_of_repose_deg"),
            "angle of repose [°]"
        );
        assert_eq!(
            default_response_label("mass_flow_rate"),
            "mass flow rate [kg/s]"
        );
        assert_eq!(
            default_response_label("kinetic_energy"),
            "kinetic energy at the end [J]"
        );
        assert_eq!(
            default_response_label("measurements.apex"),
            "measurements.apex"
        );
    }

    fn parse_text(text: &str) -> Result<Study, StudyErrors> {
        parse(text, Path::new("dir/s.toml"))
    }

    const MINIMAL: &str = r#"
[study]
name = "mu"
base_case = "case.toml"
repeats = 3
[[study.parameters]]
path = "interactions[a,b].sliding_friction"
values = [0.1, 0.2]
[[study.experiment]]
x = 0.2
mean = 24.1
sd = 0.7
n = 6
"#;

    #[test]
    fn reads_a_minimal_study() {
        let s = parse_text(MINIMAL).unwrap();
        assert_eq!(s.base_case, Path::new("dir/case.toml"));
        assert_eq!(s.seed, 1);
        assert_eq!(s.response, "angle_of_repose_deg");
        assert_eq!(s.alpha, 0.05);
        assert_eq!(s.sweep.repeats, 3);
        assert_eq!(sweep_points(&s.sweep), 2);
        assert_eq!(s.sweep.experiment[0].point.len(), 1);
        assert!(s.calibration.is_none());
    }

    #[test]
    fn refuses_typos_and_bad_values() {
        let typo = MINIMAL.replace("repeats = 3", "repaets = 3");
        let e = parse_text(&typo).unwrap_err().to_string();
        assert!(e.contains("repaets"), "{e}");
        let bad = MINIMAL
            .replace("repeats = 3", "repeats = 0\nalpha = 1.5")
            .replace("n = 6", "");
        let e = parse_text(&bad).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("study.repeats"), "{text}");
        assert!(text.contains("study.alpha"), "{text}");
        assert!(text.contains("sd and n go together"), "{text}");
        let bad_path = MINIMAL.replace("interactions[a,b]", "interactions[a,b");
        let text = parse_text(&bad_path).unwrap_err().to_string();
        assert!(text.contains("study.parameters[0].path"), "{text}");
    }

    #[test]
    fn reads_the_slurm_options() {
        use crate::study::scheduler::Scheduler;
        let text = MINIMAL.replace("repeats = 3", "repeats = 3\nscheduler = \"slurm\"")
            + "[slurm]\npartition = \"short\"\ntime_limit = \"90 min\"\ncpus_per_run = 2\nmemory = \"2G\"\nmax_running = 4\nretries = 1\nsbatch_args = [\"--qos=fast\"]\n";
        let s = parse_text(&text).unwrap();
        let Scheduler::Slurm(o) = &s.scheduler else {
            panic!("{:?}", s.scheduler)
        };
        assert_eq!(o.partition.as_deref(), Some("short"));
        assert_eq!(o.time_limit.as_deref(), Some("0-01:30:00"));
        assert_eq!((o.cpus_per_run, o.max_running, o.retries), (2, Some(4), 1));
        assert_eq!(o.memory.as_deref(), Some("2G"));
        // Without scheduler = "slurm" the options are kept for --scheduler slurm.
        let local = parse_text(&text.replace("scheduler = \"slurm\"\n", "")).unwrap();
        assert_eq!(local.scheduler, Scheduler::Local);
        assert_eq!(&local.slurm, o);
        let bad = text
            .replace("\"90 min\"", "\"soon\"")
            .replace("\"2G\"", "\"2 GB\"")
            .replace("\"slurm\"", "\"pbs\"");
        let e = parse_text(&bad).unwrap_err().to_string();
        for key in ["slurm.time_limit", "slurm.memory", "study.scheduler"] {
            assert!(e.contains(key), "{key}: {e}");
        }
        assert_eq!(
            slurm_time(&toml::Value::String("1-02:03:04".into())),
            Ok("1-02:03:04".into())
        );
        assert_eq!(slurm_time(&toml::Value::Integer(30)), Ok("30".into()));
        assert!(slurm_memory_ok("500M") && slurm_memory_ok("4000") && !slurm_memory_ok("4GB"));
    }

    #[test]
    fn flattens_settings_both_ways() {
        let t: toml::Table =
            toml::from_str("\"a.b\" = 1\nc = { d = 2, e = {} }\n[f]\ng = \"x\"\n").unwrap();
        let flat: Vec<String> = flatten(&t).into_iter().map(|(p, _)| p).collect();
        assert_eq!(flat, ["a.b", "c.d", "c.e", "f.g"]);
    }

    #[test]
    fn values_compare_in_si() {
        let mm = toml::Value::String("105 mm".into());
        assert!(same_value(&mm, &toml::Value::Float(0.105)));
        assert!(!same_value(&mm, &toml::Value::Float(0.12)));
        assert!(same_value(
            &toml::Value::String("plate".into()),
            &toml::Value::String("plate".into())
        ));
        assert_eq!(display_value(&mm), "105 mm");
        assert_eq!(
            short_value(&toml::Value::Float(0.5666666666666667)),
            "0.566667"
        );
        assert_eq!(short_value(&toml::Value::Float(0.02)), "0.02");
        assert_eq!(short_value(&toml::Value::Float(1500.0)), "1500");
        assert_eq!(seconds(&toml::Value::String("8 min".into())), Some(480.0));
    }
}
