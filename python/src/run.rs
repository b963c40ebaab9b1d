//! `repose.run`: a case run as `repose run` runs it, without the GIL, answering Ctrl-C with a
//! checkpoint and `KeyboardInterrupt`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use pyo3::exceptions::{PyRuntimeError, PyUserWarning, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::case::{PyCase, default_out_dir};
use crate::convert::to_py;
use crate::errors::run_error;

/// How often the waiting thread looks for Ctrl-C while a run goes on.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// SIGINT's number, which the run writes into `summary.json` (`interrupted_by`).
const SIGINT: usize = 2;

/// The worker threads for `threads`: all cores when `None`, at most
/// `repose::THREADS_PER_CORE` per core (with a warning), as `repose run --threads` counts them.
pub fn thread_count(py: Python<'_>, threads: Option<usize>) -> PyResult<usize> {
    match threads {
        None => Ok(repose::cores()),
        Some(0) => Err(PyValueError::new_err("threads must be at least 1")),
        Some(asked) => {
            let (threads, capped) = repose::capped_threads(asked);
            if capped {
                let message = format!(
                    "threads={asked} is more than {} x the {} core(s) of this machine; using \
                     {threads} (the results are the same for any count)",
                    repose::THREADS_PER_CORE,
                    repose::cores()
                );
                let category = py.get_type::<PyUserWarning>();
                PyErr::warn(py, &category, &std::ffi::CString::new(message)?, 1)?;
            }
            Ok(threads)
        }
    }
}

/// Runs `work` on a thread of its own while this one waits without the GIL, looking for Ctrl-C
/// (which only the main thread sees): on Ctrl-C, sets `interrupt` to SIGINT, so that the work
/// stops with a checkpoint as `repose run` does on SIGINT, waits for it, and returns the
/// `KeyboardInterrupt` after the work's result.
pub fn with_interrupt<T: Send>(
    py: Python<'_>,
    interrupt: &Arc<AtomicUsize>,
    work: impl FnOnce() -> T + Send,
) -> (T, Option<PyErr>) {
    let mut keyboard = None;
    // Set when the work is over (Condvar and Mutex, unlike a channel's receiver, can be waited
    // on from the thread that holds no GIL).
    let done = (Mutex::new(false), Condvar::new());
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            // Marks the work over however it ends, a panic included.
            struct Over<'a>(&'a (Mutex<bool>, Condvar));
            impl Drop for Over<'_> {
                fn drop(&mut self) {
                    let (lock, cvar) = self.0;
                    *lock.lock().unwrap_or_else(|e| e.into_inner()) = true;
                    cvar.notify_all();
                }
            }
            let _over = Over(&done);
            work()
        });
        loop {
            let over = py.detach(|| {
                let (lock, cvar) = &done;
                let guard = lock.lock().unwrap_or_else(|e| e.into_inner());
                let (guard, _) = cvar
                    .wait_timeout_while(guard, SIGNAL_POLL, |over| !*over)
                    .unwrap_or_else(|e| e.into_inner());
                *guard
            });
            if over {
                break;
            }
            if let Err(e) = py.check_signals() {
                interrupt.store(SIGINT, Ordering::Relaxed);
                keyboard.get_or_insert(e);
            }
        }
        py.detach(|| worker.join())
    });
    match result {
        Ok(r) => (r, keyboard),
        Err(panic) => std::panic::resume_unwind(panic),
    }
}

/// Runs `case` as `repose run` does: returns a dict of `summary` (the dict of `summary.json`),
/// `out_dir`, `interrupted` (`None`, or why the run stopped with a checkpoint) and
/// `instability` (`None`, or why it went unstable).
#[pyfunction]
#[pyo3(signature = (case, out = None, threads = None, progress = false, resume = false,
    stop_at = None, export_geometry = false, allow_other_build = false))]
#[allow(clippy::too_many_arguments)]
pub fn run_case<'py>(
    py: Python<'py>,
    case: &PyCase,
    out: Option<PathBuf>,
    threads: Option<usize>,
    progress: bool,
    resume: bool,
    stop_at: Option<f64>,
    export_geometry: bool,
    allow_other_build: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let threads = thread_count(py, threads)?;
    if let Some(t) = stop_at
        && !(t.is_finite() && t >= 0.0)
    {
        return Err(PyValueError::new_err(format!(
            "stop_at must be a simulated time ≥ 0 in seconds, got {t}"
        )));
    }
    let interrupt = Arc::new(AtomicUsize::new(0));
    let opts = repose::run::RunOptions {
        out_dir: out.unwrap_or_else(|| default_out_dir(case)),
        threads,
        progress: progress && std::io::IsTerminal::is_terminal(&std::io::stderr()),
        export_geometry,
        resume,
        allow_other_build,
        stop_at,
        interrupt: Some(Arc::clone(&interrupt)),
        // The case file, when the case was read from one: no output may overwrite it.
        inputs: case
            .path
            .iter()
            .map(|p| ("the case file".to_string(), p.clone()))
            .collect(),
        ..repose::run::RunOptions::default()
    };
    let built = case.case.clone();
    let (outcome, keyboard) = with_interrupt(py, &interrupt, || {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            repose::run::execute(built, &opts)
        }))
    });
    let outcome = outcome
        .map_err(|panic| {
            PyRuntimeError::new_err(format!("repose panicked: {}", panic_text(&panic)))
        })?
        .map_err(|e| run_error(&e))?;
    if let Some(e) = keyboard {
        return Err(e);
    }
    let dict = PyDict::new(py);
    dict.set_item("summary", to_py(py, &outcome.summary)?)?;
    dict.set_item("out_dir", outcome.out_dir)?;
    dict.set_item("interrupted", outcome.interrupted.map(|i| i.describe()))?;
    dict.set_item("instability", outcome.instability.map(|e| e.to_string()))?;
    Ok(dict)
}

/// The message of a caught panic.
pub fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// Panics with `message` inside the guard of a run (`guarded`: on the worker thread a run uses,
/// caught as a run catches it) or outside it (where pyo3 catches it): for the package's tests,
/// which show that a panic becomes a Python exception and does not end the interpreter.
#[pyfunction]
#[pyo3(signature = (message, guarded = true))]
pub fn _panic(py: Python<'_>, message: &str, guarded: bool) -> PyResult<()> {
    if !guarded {
        panic!("{message}");
    }
    let interrupt = Arc::new(AtomicUsize::new(0));
    let (outcome, _) = with_interrupt(py, &interrupt, || {
        std::panic::catch_unwind(|| -> () { panic!("{message}") })
    });
    outcome.map_err(|panic| {
        PyRuntimeError::new_err(format!("repose panicked: {}", panic_text(&panic)))
    })
}
