//! What `repose check` reports, as values rather than text ([`check_facts`]), and the step count
//! of a stretch of simulated time ([`steps_for`]): for programs that embed repose (the Python
//! package) and read the numbers instead of the report's lines.

use serde::Serialize;

use repose_case::Case;

/// The time steps a run takes to reach `duration` with steps of `time_step`: enough to reach
/// it (a step is not split to land on it exactly), at least one. As `repose run` counts them.
pub fn steps_for(duration: f64, time_step: f64) -> u64 {
    (duration / time_step - 1e-9).ceil().max(1.0) as u64
}

/// The Rayleigh time of one particle material's smallest sphere.
#[derive(Clone, Debug, Serialize)]
pub struct RayleighFact {
    /// Material name.
    pub material: String,
    /// Radius of its smallest sphere [m].
    pub radius: f64,
    /// Rayleigh time of that sphere [s].
    pub time: f64,
}

/// One factory: its name, count and the bodies it can insert within the duration.
#[derive(Clone, Debug, Serialize)]
pub struct FactoryFact {
    /// Factory name.
    pub name: String,
    /// Bodies it is asked to insert.
    pub count: usize,
    /// Bodies it can insert within the duration (at most `count`).
    pub insertable: usize,
}

/// The numbers of the report `repose check` prints ([`crate::check::report`]), in SI units.
#[derive(Debug, Serialize)]
pub struct CheckFacts {
    /// Case name.
    pub case: String,
    /// Particles (bodies) at the start.
    pub particles: usize,
    /// Component spheres at the start.
    pub spheres: usize,
    /// Shapes.
    pub shapes: usize,
    /// Materials.
    pub materials: usize,
    /// Walls, an experiment's included.
    pub walls: usize,
    /// Simulated time to run [s].
    pub duration: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Time step [s].
    pub time_step: f64,
    /// Whether the time step was chosen automatically.
    pub time_step_auto: bool,
    /// The `time_step_fraction` of the case (used when the step is automatic) [-].
    pub time_step_fraction: f64,
    /// The time step as a fraction of the smallest Rayleigh time [-].
    pub time_step_rayleigh_fraction: f64,
    /// The smallest Rayleigh time [s].
    pub rayleigh_time: f64,
    /// The Rayleigh time of each particle material.
    pub rayleigh_times: Vec<RayleighFact>,
    /// Time steps of the run ([`steps_for`]).
    pub steps: u64,
    /// Neighbour skin [m].
    pub skin: f64,
    /// An overlap above this fraction of a radius stops the run as unstable [-].
    pub max_overlap_fraction: f64,
    /// Steps between spatial sorts (0: none).
    pub sort_every: u64,
    /// The contact model.
    pub model: crate::summary::ModelSummary,
    /// The factories.
    pub factories: Vec<FactoryFact>,
    /// The sinks' names.
    pub sinks: Vec<String>,
    /// The experiment's kind, when the case has one.
    pub experiment: Option<String>,
    /// Estimated memory of the run, with every body the factories can insert [bytes].
    pub memory_bytes: u64,
    /// The memory available to this process, where it can be read [bytes].
    pub memory_available_bytes: Option<u64>,
    /// Spheres the factories can insert within the duration (the mean of their mixes).
    pub spheres_inserted: f64,
    /// Warnings: things that run, but probably not as meant.
    pub warnings: Vec<String>,
    /// The report as `repose check` prints it, line by line.
    pub report: String,
}

/// The numbers of `repose check`'s report on `case`, and the report itself.
pub fn check_facts(case: &Case) -> CheckFacts {
    let w = &case.world;
    CheckFacts {
        case: case.name.clone(),
        particles: w.bodies.len(),
        spheres: w.spheres.len(),
        shapes: w.shapes.len(),
        materials: w.materials.len(),
        walls: w.walls.len(),
        duration: case.duration,
        seed: case.seed,
        time_step: case.settings.time_step,
        time_step_auto: case.time_step_auto,
        time_step_fraction: case.time_step_fraction,
        time_step_rayleigh_fraction: case.time_step_rayleigh_fraction,
        rayleigh_time: case.min_rayleigh_time,
        rayleigh_times: case
            .rayleigh_times
            .iter()
            .map(|r| RayleighFact {
                material: r.material.clone(),
                radius: r.radius,
                time: r.time,
            })
            .collect(),
        steps: steps_for(case.duration, case.settings.time_step),
        skin: case.settings.skin,
        max_overlap_fraction: case.settings.max_overlap_fraction,
        sort_every: case.settings.sort_every,
        model: crate::run::model_summary(&w.model),
        factories: case
            .factories
            .iter()
            .zip(&case.factory_names)
            .zip(&case.factory_insertable)
            .map(|((f, name), &insertable)| FactoryFact {
                name: name.clone(),
                count: f.spec().count,
                insertable,
            })
            .collect(),
        sinks: case.sink_names.clone(),
        experiment: case.experiment.as_ref().map(|e| e.key().to_string()),
        memory_bytes: case.memory.bytes,
        memory_available_bytes: repose_case::memory::available().map(|a| a.bytes),
        spheres_inserted: case.memory.spheres_inserted,
        warnings: case.warnings.clone(),
        report: crate::check::report(case),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_reach_the_duration_as_a_run_counts_them() {
        assert_eq!(steps_for(1.0, 0.1), 10);
        assert_eq!(steps_for(1.05, 0.1), 11);
        assert_eq!(steps_for(0.0, 0.1), 1);
    }
}
