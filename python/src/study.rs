//! `repose.sweep` and `repose.calibrate`: the studies of `repose sweep` and `repose calibrate`,
//! run as those commands run them, into the same files.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use repose::study::{self, Mode, StudyFailure, StudyOptions};

use crate::errors::study_error;
use crate::run::{panic_text, with_interrupt};

/// A study's failure as a Python exception; `None` for an interruption (the caller raises the
/// `KeyboardInterrupt` it caught).
fn failure(py: Python<'_>, f: StudyFailure) -> Option<PyErr> {
    match f {
        StudyFailure::BadInput(errors) => Some(study_error(
            py,
            errors.errors.iter().map(|e| e.to_string()).collect(),
        )),
        StudyFailure::Other(e) => match e.downcast_ref::<study::runner::Interrupted>() {
            Some(_) => None,
            None => Some(PyOSError::new_err(format!("{e:#}"))),
        },
    }
}

/// Runs the study file at `path` as `repose sweep` (`mode = "sweep"`) or `repose calibrate`
/// (`mode = "calibrate"`) runs it, into `out` (default: beside the study file), with `jobs`
/// runs at once; returns the output folder. Runs found finished there are not run again.
#[pyfunction]
#[pyo3(signature = (path, mode, out = None, jobs = None, progress = false))]
pub fn run_study(
    py: Python<'_>,
    path: PathBuf,
    mode: &str,
    out: Option<PathBuf>,
    jobs: Option<usize>,
    progress: bool,
) -> PyResult<PathBuf> {
    let mode = match mode {
        "sweep" => Mode::Sweep,
        "calibrate" => Mode::Calibrate,
        other => {
            return Err(PyValueError::new_err(format!(
                "mode is \"sweep\" or \"calibrate\", not {other:?}"
            )));
        }
    };
    if jobs == Some(0) {
        return Err(PyValueError::new_err("jobs must be at least 1"));
    }
    let interrupt = Arc::new(AtomicUsize::new(0));
    let opts = StudyOptions {
        out_dir: out,
        jobs,
        progress,
        scheduler: None,
        interrupt: Some(Arc::clone(&interrupt)),
    };
    let bayesian = mode == Mode::Calibrate && study::bayes::is_bayesian(&path);
    let work = || -> Result<PathBuf, StudyFailure> {
        if bayesian {
            let s = study::bayes::load(&path)?;
            return Ok(study::bayes::calibrate(&s, &opts)?.out_dir);
        }
        let s = study::load(&path)?;
        Ok(match mode {
            Mode::Sweep => study::sweep(&s, &opts)?.out_dir,
            Mode::Calibrate => study::calibrate(&s, &opts)?.out_dir,
        })
    };
    let (ended, keyboard) = with_interrupt(py, &interrupt, || {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(work))
    });
    let ended = ended.map_err(|panic| {
        PyRuntimeError::new_err(format!("repose panicked: {}", panic_text(&panic)))
    })?;
    match (ended, keyboard) {
        (_, Some(k)) => Err(k),
        (Ok(out_dir), None) => Ok(out_dir),
        (Err(f), None) => Err(failure(py, f).unwrap_or_else(|| {
            PyRuntimeError::new_err("the study was interrupted; run it again to continue")
        })),
    }
}
