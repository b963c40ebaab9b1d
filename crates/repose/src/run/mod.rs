//! `repose run`: the time loop with its outputs, progress bar and summary.
//!
//! - [`execute`]: one loop, for a plain run or through an experiment's phases
//!   (`repose_lab::experiment::LabTest`).
//! - `driver`: what happens around each step (outputs, measurements, progress, checkpoints,
//!   stops) and the summary.
//! - `outputs`: the writers and the clearing of a previous run's outputs.
//! - `schedule`: output and checkpoint times.
//! - `state`: the run's state in a checkpoint, and the checkpoint to resume from.

mod awake;
mod driver;
mod execute;
mod outputs;
mod schedule;
mod state;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;

use repose_dem::health::Instability;

pub use driver::model_summary;
pub use execute::execute;
pub(crate) use outputs::case_inputs;
pub use outputs::export_geometry;
pub(crate) use state::changed_inputs;

use crate::summary::Summary;

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out_dir: PathBuf,
    pub threads: usize,
    /// A progress bar on standard error (for a terminal).
    pub progress: bool,
    /// Progress lines on standard error instead (for a log file or a pipe): a line at each
    /// phase of an experiment and one every this much wall time.
    pub progress_lines: Option<std::time::Duration>,
    pub export_geometry: bool,
    /// Continue from the newest complete checkpoint in `out_dir` (`--resume`) instead of
    /// starting afresh.
    pub resume: bool,
    /// Resume a checkpoint written by another build, with a warning that the bits will differ
    /// from an uninterrupted run (`--allow-other-build`).
    pub allow_other_build: bool,
    /// Stop once the simulated time reaches this, writing a checkpoint first, as on SIGTERM
    /// (`--stop-at`) [s].
    pub stop_at: Option<f64>,
    /// Set (to the signal's number) by a signal handler to stop the run before its next step
    /// with a checkpoint; see [`watch_signals`].
    pub interrupt: Option<Arc<AtomicUsize>>,
    /// Files the run reads beside the ones its case names (the case file; a study's file and
    /// base case), each with what it is in words (`the case file`): no output may overwrite one
    /// of them, nor one of the case's meshes and particle files.
    pub inputs: Vec<(String, PathBuf)>,
    /// Say the run's warnings on standard error as they arise (`-q` turns this off); they are in
    /// `summary.json`'s `warnings` either way.
    pub warn: bool,
}

impl Default for RunOptions {
    /// Into `out`, on all cores, quietly, afresh.
    fn default() -> Self {
        Self {
            out_dir: PathBuf::from("out"),
            threads: crate::cores(),
            progress: false,
            progress_lines: None,
            export_geometry: false,
            resume: false,
            allow_other_build: false,
            stop_at: None,
            interrupt: None,
            inputs: Vec::new(),
            warn: true,
        }
    }
}

/// Why a run stopped before its end, to be resumed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interruption {
    /// A signal (SIGHUP 1, SIGINT 2 or SIGTERM 15).
    Signal(i32),
    /// [`RunOptions::stop_at`] was reached.
    StopAt,
}

impl Interruption {
    /// The words in `summary.json` (`interrupted_by`).
    pub fn describe(self) -> String {
        match self {
            Interruption::Signal(SIGHUP) => "SIGHUP".into(),
            Interruption::Signal(SIGINT) => "SIGINT".into(),
            Interruption::Signal(SIGTERM) => "SIGTERM".into(),
            Interruption::Signal(n) => format!("signal {n}"),
            Interruption::StopAt => "stop_at".into(),
        }
    }

    /// The process exit code: 128 + the signal (129 for SIGHUP, 130 for SIGINT, 143 for
    /// SIGTERM); 0 for a stop that was asked for.
    pub fn exit_code(self) -> u8 {
        match self {
            Interruption::Signal(n) => (128 + n.clamp(0, 127)) as u8,
            Interruption::StopAt => 0,
        }
    }
}

/// Registers SIGINT, SIGTERM and SIGHUP handlers that set the returned flag to the signal's
/// number (for [`RunOptions::interrupt`]); a second signal of any of them ends the process at
/// once with 128 + its number. SIGHUP (the terminal closed, the session ended) stops as SIGTERM
/// does, unless the process was started ignoring it (`nohup`), which it then goes on ignoring.
/// For binaries: signal handlers are process-wide.
///
/// # Errors
/// When the handlers cannot be installed.
pub fn watch_signals() -> std::io::Result<Arc<AtomicUsize>> {
    use signal_hook::flag;
    let flag = Arc::new(AtomicUsize::new(0));
    let seen = Arc::new(std::sync::atomic::AtomicBool::new(false));
    for signal in [SIGHUP, SIGINT, SIGTERM] {
        if signal == SIGHUP && ignored_at_start(SIGHUP) {
            continue;
        }
        let code = 128 + signal;
        // The first registered action runs first: exit if a signal came before, then mark this
        // one, then record which it was.
        flag::register_conditional_shutdown(signal, code, Arc::clone(&seen))?;
        flag::register(signal, Arc::clone(&seen))?;
        flag::register_usize(signal, Arc::clone(&flag), signal as usize)?;
    }
    Ok(flag)
}

/// Whether the process started with `signal` ignored (as `nohup` starts a command with SIGHUP
/// ignored): the signal mask `SigIgn` of /proc/self/status, on Linux; elsewhere `false`.
fn ignored_at_start(signal: i32) -> bool {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else {
        return false;
    };
    status
        .lines()
        .find_map(|l| l.strip_prefix("SigIgn:"))
        .and_then(|mask| u64::from_str_radix(mask.trim(), 16).ok())
        .is_some_and(|mask| (1..=64).contains(&signal) && mask & (1 << (signal - 1)) != 0)
}

const SIGHUP: i32 = signal_hook::consts::SIGHUP;
const SIGINT: i32 = signal_hook::consts::SIGINT;
const SIGTERM: i32 = signal_hook::consts::SIGTERM;

/// A resume that cannot go ahead: no checkpoint, or one of another case or build (exit code 2).
#[derive(Debug)]
pub struct ResumeRefused(pub String);

impl std::fmt::Display for ResumeRefused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ResumeRefused {}

/// Whether `e` is bad input about an output folder (exit code 2) rather than an I/O error: an
/// output path out of the folder, a symbolic link at a name repose writes, an output that would
/// overwrite an input, or the folder in use by another process.
pub fn is_bad_output(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        cause.is::<repose_case::output_path::OutputPathError>()
            || cause
                .downcast_ref::<std::io::Error>()
                .is_some_and(|io| repose_case::confined::refusal(io).is_some())
            || cause
                .downcast_ref::<crate::lock::LockError>()
                .is_some_and(crate::lock::LockError::is_bad_input)
    })
}

/// What a run produced.
pub struct RunOutcome {
    pub summary: Summary,
    pub out_dir: PathBuf,
    /// Set when the run went unstable (exit code 3).
    pub instability: Option<Instability>,
    /// Set when the run stopped early with a checkpoint, to be resumed.
    pub interrupted: Option<Interruption>,
}

/// The default output folder: beside the case file, named after it.
pub fn default_out_dir(case_path: &Path) -> PathBuf {
    let stem = case_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "case".into());
    case_path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(format!("{stem}.out"))
}
