//! `repose.Case`: a case file read, validated and built, with values set at study key paths.

use std::path::{Path, PathBuf};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};
use repose::study::patch::KeyPath;

use crate::convert::{to_py, to_toml};
use crate::errors::case_error;
use crate::sim::PySimulation;

/// A case ready to run: read, validated and built as `repose check` and `repose run` read it.
///
/// Make one with `Case.from_file(path)` or `Case.from_toml(text, base_dir=...)`; change it with
/// `case.set(key_path, value)`; run it with `repose.run(case)` or step it with `case.build()`.
#[pyclass(module = "repose", name = "Case")]
#[derive(Clone)]
pub struct PyCase {
    /// The case as built.
    pub(crate) case: repose_case::Case,
    /// The case file's TOML, with the values set so far.
    table: toml::Table,
    /// The case file, when the case was read from one.
    pub(crate) path: Option<PathBuf>,
}

impl PyCase {
    /// Builds the case of `table` again, after a change: its problems without the lines of the
    /// rewritten text, which are not those of the file.
    fn rebuild(&self, py: Python<'_>, table: toml::Table) -> PyResult<PyCase> {
        let text = toml::to_string(&table)
            .map_err(|e| PyValueError::new_err(format!("writing the changed case: {e}")))?;
        let name = self.case.name.clone();
        let base_dir = self.case.base_dir.clone();
        let case = py
            .detach(|| repose_case::parse(&text, &base_dir, &name))
            .map_err(|mut errors| {
                let file = self.label();
                for e in &mut errors.errors {
                    if e.file == name {
                        e.location = None;
                        e.file.clone_from(&file);
                    }
                }
                case_error(py, &errors)
            })?;
        Ok(PyCase {
            case,
            table,
            path: self.path.clone(),
        })
    }

    /// The file label of problems: the case file, or the case name.
    fn label(&self) -> String {
        self.path
            .as_ref()
            .map_or_else(|| self.case.name.clone(), |p| p.display().to_string())
    }

    /// `table` with `value` set at `key_path`.
    fn patched(
        &self,
        py: Python<'_>,
        mut table: toml::Table,
        key_path: &str,
        value: &Bound<'_, PyAny>,
    ) -> PyResult<toml::Table> {
        let one = |message: String| {
            let mut e = repose_case::CaseError::new(
                repose_case::ErrorKind::InvalidValue,
                key_path.trim(),
                message,
            );
            e.file = self.label();
            case_error(py, &e.into())
        };
        let path = KeyPath::parse(key_path).map_err(one)?;
        path.set(&mut table, to_toml(value)?).map_err(one)?;
        Ok(table)
    }
}

#[pymethods]
impl PyCase {
    /// Reads the case file at `path` as `repose run` does; relative paths inside it (particle
    /// and mesh files) are read from `base_dir` when given, else from the file's folder.
    ///
    /// Raises `CaseError` with every problem found.
    #[classmethod]
    #[pyo3(signature = (path, base_dir = None))]
    fn from_file(
        _cls: &Bound<'_, PyType>,
        py: Python<'_>,
        path: PathBuf,
        base_dir: Option<PathBuf>,
    ) -> PyResult<PyCase> {
        let case = py
            .detach(|| repose_case::load_in(&path, base_dir.as_deref()))
            .map_err(|errors| case_error(py, &errors))?;
        // It read, so it is UTF-8 TOML.
        let text = std::fs::read_to_string(&path)?;
        let table: toml::Table = toml::from_str(&text)
            .map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
        Ok(PyCase {
            case,
            table,
            path: Some(path),
        })
    }

    /// Reads a case from its TOML `text`; relative paths inside it are read from `base_dir`
    /// (default: the current folder), and `name` names the case (its outputs and messages).
    ///
    /// Raises `CaseError` with every problem found.
    #[classmethod]
    #[pyo3(signature = (text, base_dir = None, name = "case"))]
    fn from_toml(
        _cls: &Bound<'_, PyType>,
        py: Python<'_>,
        text: &str,
        base_dir: Option<PathBuf>,
        name: &str,
    ) -> PyResult<PyCase> {
        let base_dir = base_dir.unwrap_or_else(|| PathBuf::from("."));
        let case = py
            .detach(|| repose_case::parse(text, &base_dir, name))
            .map_err(|errors| case_error(py, &errors))?;
        let table: toml::Table =
            toml::from_str(text).map_err(|e| PyValueError::new_err(format!("{name}: {e}")))?;
        Ok(PyCase {
            case,
            table,
            path: None,
        })
    }

    /// Sets `value` at `key_path`, a study key path (`"interactions[glass,steel].restitution"`,
    /// `"experiment.funnel_repose.drop_height"`, `"particles[0].velocity"`), and builds the case
    /// again. A value with a unit is a string (`"60 mm"`).
    ///
    /// Raises `CaseError` when the path leads nowhere or the changed case cannot run; the case
    /// is then unchanged.
    fn set(&mut self, py: Python<'_>, key_path: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let table = self.patched(py, self.table.clone(), key_path, value)?;
        *self = self.rebuild(py, table)?;
        Ok(())
    }

    /// Sets each `key_path: value` of `values`, then builds the case once (for values that
    /// only make sense together).
    ///
    /// Raises `CaseError` as `set`; the case is then unchanged.
    fn update(&mut self, py: Python<'_>, values: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut table = self.table.clone();
        for (k, v) in values.iter() {
            let key: String = k.extract()?;
            table = self.patched(py, table, &key, &v)?;
        }
        *self = self.rebuild(py, table)?;
        Ok(())
    }

    /// What `repose check` reports, as a dict: counts (`particles`, `spheres`, `walls`...),
    /// `time_step`, `steps`, `rayleigh_time`, `memory_bytes`, `warnings`, and `report`, the
    /// text `repose check` prints.
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &repose::facts::check_facts(&self.case))
    }

    /// The case's world ready to step (`Simulation`), on `threads` worker threads (default:
    /// all cores); the results are the same for any count.
    ///
    /// Raises `ValueError` for a case with an experiment, whose phases only `repose.run` runs.
    #[pyo3(signature = (threads = None))]
    fn build(&self, py: Python<'_>, threads: Option<usize>) -> PyResult<PySimulation> {
        PySimulation::of(py, self, threads)
    }

    /// The case's simulation at the state of a checkpoint (`Simulation`): `path` is a checkpoint
    /// file, or a folder (`sim.checkpoint(out)`'s `out`, or a run's output folder of a case
    /// without an experiment) whose newest valid checkpoint is taken. Stepping it on gives the
    /// bits of a simulation that was never stopped, as `repose run --resume` does.
    ///
    /// Raises `ResumeError` when there is no checkpoint, or one of another case, or of another
    /// build (unless `allow_other_build`: the bits then differ).
    #[pyo3(signature = (path, threads = None, allow_other_build = false))]
    fn resume(
        &self,
        py: Python<'_>,
        path: PathBuf,
        threads: Option<usize>,
        allow_other_build: bool,
    ) -> PyResult<PySimulation> {
        PySimulation::resume(py, self, &path, threads, allow_other_build)
    }

    /// A copy of the case, to change without changing this one.
    fn copy(&self) -> PyCase {
        self.clone()
    }

    fn __copy__(&self) -> PyCase {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> PyCase {
        self.clone()
    }

    /// The case name: the case file's stem, or the `name` given to `from_toml`.
    #[getter]
    fn name(&self) -> &str {
        &self.case.name
    }

    /// The case file, or `None` for a case given as text.
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.path.clone()
    }

    /// The folder that relative paths of the case are read from.
    #[getter]
    fn base_dir(&self) -> PathBuf {
        self.case.base_dir.clone()
    }

    /// Simulated time to run [s].
    #[getter]
    fn duration(&self) -> f64 {
        self.case.duration
    }

    /// The time step [s].
    #[getter]
    fn time_step(&self) -> f64 {
        self.case.settings.time_step
    }

    /// The seed of every random choice.
    #[getter]
    fn seed(&self) -> u64 {
        self.case.seed
    }

    /// The experiment's key (`"funnel_repose"`), or `None`.
    #[getter]
    fn experiment(&self) -> Option<&'static str> {
        self.case.experiment.as_ref().map(|e| e.key())
    }

    /// Warnings: things that run, but probably not as meant.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.case.warnings.clone()
    }

    /// The case's TOML with the values set so far.
    #[getter]
    fn toml(&self) -> PyResult<String> {
        toml::to_string(&self.table).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The case with every default filled in, all values SI (`case.resolved.toml` of a run).
    #[getter]
    fn resolved_toml(&self) -> &str {
        &self.case.resolved_toml
    }

    fn __repr__(&self) -> String {
        match &self.path {
            Some(p) => format!("<repose.Case {:?} from {}>", self.case.name, p.display()),
            None => format!("<repose.Case {:?}>", self.case.name),
        }
    }
}

/// The output folder of a run of `case` without `out`: beside the case file, named after it, as
/// `repose run` chooses it; for a case given as text, `<name>.out` in its base folder.
pub fn default_out_dir(case: &PyCase) -> PathBuf {
    match &case.path {
        Some(p) => repose::run::default_out_dir(p),
        None => repose::run::default_out_dir(
            &Path::new(&case.case.base_dir).join(format!("{}.toml", case.case.name)),
        ),
    }
}
