//! `repose.Simulation`: a case's world stepped from Python, its state read as numpy arrays.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use repose_dem::stepper::Simulation;

use crate::case::PyCase;
use crate::errors::{ResumeError, UnstableRunError};
use crate::run::{panic_text, thread_count};

/// How often a stepping loop looks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// A case's world, stepped by the engine alone (`case.build()`): no outputs are written, and
/// the state is read with `positions()`, `velocities()` and the like, each a fresh numpy array.
///
/// Stepping gives the bits of `repose run`: `sim.run_until(case.duration)` ends where the run
/// ends, however the steps are split between calls, on any number of threads.
#[pyclass(module = "repose", name = "Simulation")]
pub struct PySimulation {
    sim: Simulation,
    pool: rayon::ThreadPool,
    /// The case's name.
    name: String,
    /// The case's `case.resolved.toml`, which its checkpoints carry.
    resolved_case: String,
    /// What the case's meshes and particle files held, recorded in its checkpoints.
    inputs: std::collections::BTreeMap<String, repose_case::files::Fingerprint>,
}

/// Rows of three of `values`, as an `(n, 3)` float64 array.
fn rows3<'py>(py: Python<'py>, values: &[glam::DVec3]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = values.iter().flat_map(|v| v.to_array()).collect();
    Array2::from_shape_vec((values.len(), 3), flat)
        .expect("three values per row")
        .into_pyarray(py)
}

/// The worker threads to step `case` on; a `ValueError` for a case with an experiment, whose
/// phases only `repose.run` runs.
fn stepping_pool(
    py: Python<'_>,
    case: &PyCase,
    threads: Option<usize>,
) -> PyResult<rayon::ThreadPool> {
    if let Some(e) = &case.case.experiment {
        return Err(PyValueError::new_err(format!(
            "the case has an experiment ({}), whose phases only repose.run runs; step a case \
             without [experiment]",
            e.key()
        )));
    }
    let threads = thread_count(py, threads)?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("starting the worker threads: {e}")))
}

impl PySimulation {
    /// Builds the simulation of `case` with `threads` workers.
    pub fn of(py: Python<'_>, case: &PyCase, threads: Option<usize>) -> PyResult<Self> {
        let pool = stepping_pool(py, case, threads)?;
        let mut built = case.case.clone();
        let sim = built
            .take_simulation()
            .map_err(|e| PyValueError::new_err(format!("a factory could not be prepared: {e}")))?;
        Ok(Self::with(sim, pool, &case.case))
    }

    /// Builds the simulation of `case` at the state of the checkpoint at `path` (a file, or a
    /// folder whose newest valid checkpoint is taken), with `threads` workers.
    pub fn resume(
        py: Python<'_>,
        case: &PyCase,
        path: &Path,
        threads: Option<usize>,
        allow_other_build: bool,
    ) -> PyResult<Self> {
        let pool = stepping_pool(py, case, threads)?;
        let sim = py
            .detach(|| repose::stepping::resume_stepped(&case.case, path, allow_other_build))
            .map_err(|e| ResumeError::new_err(format!("cannot resume: {e}")))?;
        Ok(Self::with(sim, pool, &case.case))
    }

    /// The simulation `sim` of `case`, stepped on `pool`.
    pub fn with(sim: Simulation, pool: rayon::ThreadPool, case: &repose_case::Case) -> Self {
        Self {
            sim,
            pool,
            name: case.name.clone(),
            resolved_case: case.resolved_toml.clone(),
            inputs: repose::stepping::input_fingerprints(case),
        }
    }

    /// Steps until the step count is `target` (or the run goes unstable), without the GIL, in
    /// stretches of about [`SIGNAL_POLL`]; between two, this thread (the main one, where
    /// Python sees Ctrl-C) looks for signals, and Ctrl-C stops it with `KeyboardInterrupt`.
    fn step_to(&mut self, py: Python<'_>, target: u64) -> PyResult<()> {
        while self.sim.world.step < target {
            let sim = &mut self.sim;
            let pool = &self.pool;
            let stretch = py.detach(|| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    pool.install(|| {
                        let started = Instant::now();
                        while sim.world.step < target && started.elapsed() < SIGNAL_POLL {
                            sim.step()?;
                        }
                        Ok(())
                    })
                }))
            });
            stretch
                .map_err(|panic| {
                    PyRuntimeError::new_err(format!("repose panicked: {}", panic_text(&panic)))
                })?
                .map_err(|e: repose_dem::health::Instability| {
                    UnstableRunError::new_err(e.to_string())
                })?;
            py.check_signals()?;
        }
        Ok(())
    }
}

#[pymethods]
impl PySimulation {
    /// Takes `n` time steps (default 1).
    ///
    /// Raises `UnstableRunError` when the run goes unstable (the state is then that of the
    /// step that failed), and `KeyboardInterrupt` on Ctrl-C, between two steps.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        let target = self.sim.world.step.saturating_add(n);
        self.step_to(py, target)
    }

    /// Steps until the simulated time reaches `t` [s], as a run of duration `t` counts its
    /// steps (a step is not split to land on `t` exactly); nothing when it is there already.
    fn run_until(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!(
                "t must be a finite time in seconds, got {t}"
            )));
        }
        if t <= 0.0 {
            return Ok(());
        }
        let target = repose::facts::steps_for(t, self.sim.settings.time_step);
        self.step_to(py, target)
    }

    /// The simulated time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.sim.world.time
    }

    /// Time steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.sim.world.step
    }

    /// The time step [s].
    #[getter]
    fn time_step(&self) -> f64 {
        self.sim.settings.time_step
    }

    /// The case name.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// Particles (bodies) now.
    #[getter]
    fn particles(&self) -> usize {
        self.sim.world.bodies.len()
    }

    /// Component spheres now.
    #[getter]
    fn spheres(&self) -> usize {
        self.sim.world.spheres.len()
    }

    /// The centre of mass of each particle [m]: float64, shape `(particles, 3)`.
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows3(py, &self.sim.world.bodies.position)
    }

    /// The velocity of each particle's centre of mass [m/s]: float64, shape `(particles, 3)`.
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows3(py, &self.sim.world.bodies.velocity)
    }

    /// The angular velocity of each particle, in the world frame [rad/s]: float64, shape
    /// `(particles, 3)`.
    fn angular_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows3(py, &self.sim.world.bodies.omega)
    }

    /// The orientation of each particle as a unit quaternion `(w, x, y, z)`, scalar first as in
    /// `states.csv` (`scipy.spatial.transform.Rotation.from_quat(q, scalar_first=True)`):
    /// float64, shape `(particles, 4)`.
    fn orientations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let q = &self.sim.world.bodies.orientation;
        let flat: Vec<f64> = q.iter().flat_map(|q| [q.w, q.x, q.y, q.z]).collect();
        Array2::from_shape_vec((q.len(), 4), flat)
            .expect("four values per row")
            .into_pyarray(py)
    }

    /// The total force on each particle in the last step (contacts, walls, gravity) [N]:
    /// float64, shape `(particles, 3)`.
    fn forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows3(py, &self.sim.world.bodies.force)
    }

    /// The total torque on each particle in the last step [N m]: float64, shape
    /// `(particles, 3)`.
    fn torques<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows3(py, &self.sim.world.bodies.torque)
    }

    /// The mass of each particle [kg]: float64, shape `(particles,)`.
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sim.world.bodies.mass.clone().into_pyarray(py)
    }

    /// The id of each particle, which stays with it while particles are inserted, deleted and
    /// reordered (the `id` column of `states.csv`): uint32, shape `(particles,)`.
    fn body_ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        self.sim.world.bodies.id.clone().into_pyarray(py)
    }

    /// The centre of each component sphere [m]: float64, shape `(spheres, 3)`.
    fn sphere_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows3(py, &self.sim.world.spheres.position)
    }

    /// The radius of each component sphere [m]: float64, shape `(spheres,)`.
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sim.world.spheres.radius.clone().into_pyarray(py)
    }

    /// The particle (row of `positions()`) each component sphere belongs to: uint32, shape
    /// `(spheres,)`.
    fn sphere_bodies<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        self.sim.world.spheres.body.clone().into_pyarray(py)
    }

    /// The pairs of component spheres (rows of `sphere_positions()`) that touch now: uint32,
    /// shape `(contacts, 2)`.
    fn contact_pairs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        let world = &self.sim.world;
        let flat: Vec<u32> = self
            .sim
            .neighbors
            .pairs
            .iter()
            .filter(|p| repose_dem::neighbors::touching(world, p))
            .flat_map(|p| [p.i, p.j])
            .collect();
        let n = flat.len() / 2;
        Array2::from_shape_vec((n, 2), flat)
            .expect("two values per row")
            .into_pyarray(py)
    }

    /// The total force of the particles on each wall in the last step [N]: float64, shape
    /// `(walls, 3)`, in the order of `wall_names`.
    fn wall_forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows3(py, &self.sim.wall_forces)
    }

    /// The walls' names, in the order of `wall_forces()`.
    #[getter]
    fn wall_names(&self) -> Vec<String> {
        self.sim
            .world
            .walls
            .iter()
            .map(|w| w.name.clone())
            .collect()
    }

    /// The kinetic energy of the particles, translational and rotational [J].
    fn kinetic_energy(&self) -> f64 {
        self.sim.world.kinetic_energy()
    }

    /// Writes a checkpoint of the state now into `out/checkpoints` (atomically; the newest two
    /// are kept), in the format of `repose run`'s, and returns its path. `case.resume(out)`
    /// builds the simulation again at this state, and stepping it on gives the bits of a
    /// simulation that was never stopped.
    ///
    /// Raises `OSError` when it cannot be written.
    fn checkpoint(&mut self, py: Python<'_>, out: PathBuf) -> PyResult<PathBuf> {
        let (sim, resolved, inputs) = (&mut self.sim, &self.resolved_case, &self.inputs);
        py.detach(|| repose::stepping::write_stepped(&out, resolved, inputs, sim))
            .map_err(|e| {
                PyOSError::new_err(format!("writing a checkpoint into {}: {e}", out.display()))
            })
    }

    fn __repr__(&self) -> String {
        format!(
            "<repose.Simulation {:?} at t = {} s, step {}, {} particles>",
            self.name,
            self.sim.world.time,
            self.sim.world.step,
            self.sim.world.bodies.len()
        )
    }
}
