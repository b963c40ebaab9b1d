//! The exceptions of the `repose` module, and the conversion of the library's errors to them.

use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

create_exception!(
    repose,
    CaseError,
    PyValueError,
    "A case that cannot run. `problems` lists every problem found (each a `Problem` with `file`, \
     `line`, `column`, `key`, `message`, `hint` and `kind`); `str()` gives them one per line, in \
     the words `repose check` and `repose run` print."
);
create_exception!(
    repose,
    StudyError,
    PyValueError,
    "A study file (or a case it patches) that cannot run; `problems` lists each problem as a line \
     of `repose sweep`'s message."
);
create_exception!(
    repose,
    ResumeError,
    PyValueError,
    "A resume that cannot go ahead: no checkpoint, or one of another case or build."
);
create_exception!(
    repose,
    UnstableRunError,
    PyRuntimeError,
    "A run that went unstable (`repose run` exits with 3). `result` is the run's `Result`: what \
     was written up to then is in its output folder."
);

/// One problem of a case, as `repose check` reports it.
#[pyclass(module = "repose", frozen, get_all)]
pub struct Problem {
    /// The file the problem is in: the case file, or a particle or mesh file it names; empty
    /// when the case was given as text and the problem is in it.
    pub file: String,
    /// The line, from 1, where it is known.
    pub line: Option<usize>,
    /// The column in characters, from 1, where it is known.
    pub column: Option<usize>,
    /// The key path in the case (`materials.glass.density`); empty for the whole document.
    pub key: String,
    /// What is wrong.
    pub message: String,
    /// How to fix it, where there is something useful to say.
    pub hint: Option<String>,
    /// The kind of problem (`UnknownKey`, `OutOfRange`, ...).
    pub kind: String,
    /// The problem as one line, as the command line prints it (also `str(problem)`).
    pub text: String,
}

#[pymethods]
impl Problem {
    fn __str__(&self) -> String {
        self.text.clone()
    }

    fn __repr__(&self) -> String {
        format!("<repose.Problem {:?}>", self.text)
    }
}

impl Problem {
    fn of(e: &repose_case::CaseError) -> Self {
        Problem {
            file: e.file.clone(),
            line: e.location.map(|l| l.line),
            column: e.location.and_then(|l| l.column),
            key: e.key.clone(),
            message: e.message.clone(),
            hint: e.hint.clone(),
            kind: format!("{:?}", e.kind),
            text: e.to_string(),
        }
    }
}

/// `errors` as a [`CaseError`] whose `problems` are each of them.
pub fn case_error(py: Python<'_>, errors: &repose_case::CaseErrors) -> PyErr {
    let err = CaseError::new_err(errors.to_string());
    let problems: PyResult<Bound<'_, PyList>> = (|| {
        let list = PyList::empty(py);
        for e in errors {
            list.append(Bound::new(py, Problem::of(e))?)?;
        }
        Ok(list)
    })();
    match problems.and_then(|list| err.value(py).setattr("problems", list)) {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// A [`StudyError`] with each problem as a line.
pub fn study_error(py: Python<'_>, lines: Vec<String>) -> PyErr {
    let err = StudyError::new_err(lines.join("\n"));
    match err.value(py).setattr("problems", lines) {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// An error of a run, as the command line tells them apart: a refused resume, an output path
/// that leads out of the output folder (bad input), or an I/O error.
pub fn run_error(e: &anyhow::Error) -> PyErr {
    if e.downcast_ref::<repose::run::ResumeRefused>().is_some() {
        ResumeError::new_err(format!("cannot resume: {e}"))
    } else if e
        .downcast_ref::<repose_case::output_path::OutputPathError>()
        .is_some()
    {
        PyValueError::new_err(format!("{e:#}"))
    } else {
        PyOSError::new_err(format!("{e:#}"))
    }
}
