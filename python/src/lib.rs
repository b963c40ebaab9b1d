//! The `repose._repose` extension module: the repose library as the command line uses it, seen
//! from Python. Nothing here computes: each function converts its arguments, calls the function
//! `repose run`, `repose check` or `repose sweep` calls, and converts what it returns. The
//! `repose` package (`python/repose/`) re-exports it.

mod case;
mod convert;
mod errors;
mod run;
mod sim;
mod study;

use pyo3::prelude::*;

#[pymodule]
fn _repose(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", repose::VERSION)?;
    m.add("CaseError", py.get_type::<errors::CaseError>())?;
    m.add("StudyError", py.get_type::<errors::StudyError>())?;
    m.add("ResumeError", py.get_type::<errors::ResumeError>())?;
    m.add(
        "UnstableRunError",
        py.get_type::<errors::UnstableRunError>(),
    )?;
    m.add_class::<errors::Problem>()?;
    m.add_class::<case::PyCase>()?;
    m.add_class::<sim::PySimulation>()?;
    m.add_function(wrap_pyfunction!(run::run_case, m)?)?;
    m.add_function(wrap_pyfunction!(study::run_study, m)?)?;
    m.add_function(wrap_pyfunction!(cores, m)?)?;
    m.add_function(wrap_pyfunction!(run::_panic, m)?)?;
    m.add_function(wrap_pyfunction!(summary_number, m)?)?;
    Ok(())
}

/// The number at `path` (dotted keys, `[i]` for array entries, as a study's `response` reads
/// it) in the JSON text `summary`, or `None` where there is none.
#[pyfunction]
fn summary_number(summary: &str, path: &str) -> PyResult<Option<f64>> {
    let value: serde_json::Value = serde_json::from_str(summary)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("the summary: {e}")))?;
    Ok(repose::study::runner::json_number(&value, path))
}

/// The cores this process may use: the default thread count of a run.
#[pyfunction]
fn cores() -> usize {
    repose::cores()
}
