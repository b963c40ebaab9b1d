//! `summary.json`: what a run did, as the case-file contract fixes it plus what users need to
//! reproduce and judge it.

use serde::Serialize;

/// Per-wall results.
#[derive(Debug, Serialize)]
pub struct WallSummary {
    pub name: String,
    /// Simulated time at which the wall was removed, if it was [s].
    pub removed_at: Option<f64>,
    /// Total force of the particles on the wall at the end [N].
    pub force: [f64; 3],
}

/// The contact model as run (a calibrated μ_r only carries over under the same reading).
#[derive(Debug, Serialize)]
pub struct ModelSummary {
    pub normal: String,
    pub tangential: String,
    pub rolling: String,
    pub rolling_omega: String,
    pub rolling_lever: String,
    pub rolling_normal_force: String,
    pub attractive_damping: bool,
}

/// Everything `summary.json` holds.
#[derive(Debug, Serialize)]
pub struct Summary {
    /// Case name (file stem).
    pub case: String,
    /// `"running"` while it runs, `"interrupted"` when it stopped with a checkpoint to resume
    /// from (see `interrupted_by`), `"completed"`, or why the run stopped early.
    pub status: String,
    /// Simulated time reached [s].
    pub simulated_time: f64,
    /// Time steps taken.
    pub steps: u64,
    /// Time step [s].
    pub time_step: f64,
    /// Smallest Rayleigh time of the particles [s].
    pub rayleigh_time: f64,
    /// The time step as a fraction of the Rayleigh time [-].
    pub time_step_rayleigh_fraction: f64,
    /// Particles (bodies) at the end.
    pub particles: usize,
    /// Component spheres at the end.
    pub spheres: usize,
    /// Wall-clock time of the whole run [s].
    pub wall_time: f64,
    /// Sphere-steps per second of the time-stepping loop alone.
    pub sphere_steps_per_second: f64,
    /// Worker threads.
    pub threads: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// repose version.
    pub version: String,
    pub model: ModelSummary,
    /// Memory of the time loop at the end (stores and neighbour lists), per component sphere
    /// [bytes].
    pub memory_per_sphere: f64,
    /// Neighbour-list rebuilds.
    pub neighbor_builds: u64,
    /// Largest overlap seen in the last step, as a fraction of the smaller radius [-].
    pub max_overlap_fraction: f64,
    /// Kinetic energy at the end [J].
    pub kinetic_energy: f64,
    pub walls: Vec<WallSummary>,
    /// Wall-clock seconds per stage of the step.
    pub stage_times: serde_json::Map<String, serde_json::Value>,
    /// Files written, relative to the output folder.
    pub outputs: Vec<String>,
    /// Warnings from the case.
    pub warnings: Vec<String>,
    /// The files the case read besides the case file (meshes, particle files), by their paths
    /// as written in it: each file's length and SHA-256 when it was read (absent when none).
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub inputs: std::collections::BTreeMap<String, repose_case::files::Fingerprint>,
    /// What each factory inserted, and whether it fell behind its rate.
    pub factories: Vec<serde_json::Value>,
    /// What each sink deleted.
    pub sinks: Vec<serde_json::Value>,
    /// The angle of repose by the primary (the experiment's height/base) method, for an
    /// experiment whose pile could be measured [deg].
    pub angle_of_repose_deg: Option<f64>,
    /// An experiment's other responses, at the top level beside `angle_of_repose_deg` (none for
    /// the funnel test).
    #[serde(flatten)]
    pub responses: serde_json::Map<String, serde_json::Value>,
    /// The experiment's phases, per-method angles and particle counts.
    pub experiment: Option<serde_json::Value>,
    /// What interrupted the run: `"SIGINT"`, `"SIGTERM"`, `"SIGHUP"` or `"stop_at"` (only when
    /// interrupted).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interrupted_by: Option<String>,
    /// Simulated times at which the run was resumed from a checkpoint (only when it was) [s].
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub resumed_at: Vec<f64>,
    /// The case's `[[measurements]]`: each name with its value in the unit of its quantity, or
    /// null (with a line in `warnings` saying why).
    #[serde(skip_serializing_if = "serde_json::Map::is_empty")]
    pub measurements: serde_json::Map<String, serde_json::Value>,
}
