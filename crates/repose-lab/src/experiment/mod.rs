//! Experiments, run: the one seam between a run and the lab tests.
//!
//! The case crate expands an experiment's section into its apparatus (walls, a factory, a sink)
//! and gives it resolved, as a [`repose_case::Experiment`]; [`LabTest`] is what a run does with
//! it: step its phases (each ending on an event, its time limit or the run's duration), keep its
//! progress in checkpoints, measure, write its part of `summary.json` and its picture, and print
//! its apparatus for `repose check`, outline what it writes into `summary.json` (for a study's
//! response, [`outline`]) and say its result in words after a run ([`terminal`]). One file per
//! experiment holds all of that for it:
//! [`funnel`] (`funnel_repose`), [`lifting_cylinder`] (`lifting_cylinder`), [`hopper_discharge`],
//! [`bulk_density`], [`rotating_drum`]. The pieces they share: [`phases`] (phase records,
//! progress, the observer, the phase loop), [`heap`] (a heap measured by the three angle
//! methods), [`outline`] (the convention of a summary's outline) and [`terminal`] (the lines
//! they share in words).
//!
//! A new experiment: a schema section and its expansion in the case crate, a file here, and an
//! arm in each `match` of this file.

pub mod bulk_density;
pub mod funnel;
pub mod heap;
pub mod hopper_discharge;
pub mod lifting_cylinder;
pub mod outline;
pub mod phases;
pub mod rotating_drum;
pub mod terminal;

use std::path::Path;

use repose_case::Experiment;
use repose_dem::health::Instability;
use repose_dem::stepper::Simulation;
use repose_dem::world::Wall;
use serde_json::{Map, Value};

pub use outline::Outline;
pub use phases::{CurrentPhase, PhaseEnd, PhaseObserver, PhaseRecord, Progress};

/// How an experiment ended: its phases and its status.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The funnel piling test.
    FunnelRepose(funnel::FunnelOutcome),
    /// The lifting-cylinder test.
    LiftingCylinder(lifting_cylinder::CylinderOutcome),
    /// The rotating-drum test.
    RotatingDrum(crate::drum::DrumOutcome),
    /// The hopper discharge.
    HopperDischarge(hopper_discharge::HopperOutcome),
    /// The bulk density test.
    BulkDensity(bulk_density::BulkOutcome),
}

impl Outcome {
    /// The status in words for `summary.json` (`status` and `experiment.status`).
    pub fn describe(&self) -> String {
        match self {
            Outcome::FunnelRepose(o) => o.status.describe(),
            Outcome::LiftingCylinder(o) => o.status.describe(),
            Outcome::RotatingDrum(o) => o.status.describe(),
            Outcome::HopperDischarge(o) => o.status.describe(),
            Outcome::BulkDensity(o) => o.status.describe(),
        }
    }

    /// The instability that ended the test, if one did (the run's exit code 3).
    pub fn instability(&self) -> Option<&Instability> {
        match self {
            Outcome::FunnelRepose(o) => match &o.status {
                funnel::FunnelStatus::Unstable(e) => Some(e),
                _ => None,
            },
            Outcome::LiftingCylinder(o) => match &o.status {
                lifting_cylinder::CylinderStatus::Unstable(e) => Some(e),
                _ => None,
            },
            Outcome::RotatingDrum(o) => match &o.status {
                crate::drum::DrumStatus::Unstable(e) => Some(e),
                _ => None,
            },
            Outcome::HopperDischarge(o) => match &o.status {
                hopper_discharge::HopperStatus::Unstable(e) => Some(e),
                _ => None,
            },
            Outcome::BulkDensity(o) => match &o.status {
                bulk_density::BulkStatus::Unstable(e) => Some(e),
                _ => None,
            },
        }
    }

    /// The phases as they happened.
    pub fn phases(&self) -> &[PhaseRecord] {
        match self {
            Outcome::FunnelRepose(o) => &o.phases,
            Outcome::LiftingCylinder(o) => &o.phases,
            Outcome::RotatingDrum(o) => &o.phases,
            Outcome::HopperDischarge(o) => &o.phases,
            Outcome::BulkDensity(o) => &o.phases,
        }
    }
}

/// Each experiment (by its key under `[experiment]`) with the responses it writes at the top
/// level of `summary.json`.
const RESPONSES: [(&str, &[outline::Response]); 5] = [
    ("funnel_repose", &funnel::RESPONSES),
    ("lifting_cylinder", &lifting_cylinder::RESPONSES),
    ("rotating_drum", &rotating_drum::RESPONSES),
    ("hopper_discharge", &hopper_discharge::RESPONSES),
    ("bulk_density", &bulk_density::RESPONSES),
];

/// The experiments (by their key under `[experiment]`) that write `response` at the top level
/// of `summary.json`, for a study's response check to say which case would hold it.
pub fn experiments_writing(response: &str) -> Vec<&'static str> {
    RESPONSES
        .iter()
        .filter(|(_, responses)| responses.iter().any(|r| r.key == response))
        .map(|(key, _)| *key)
        .collect()
}

/// The name with its unit of a top-level response an experiment writes (`mass flow rate
/// [kg/s]`), for a study's plots.
pub fn response_label(response: &str) -> Option<&'static str> {
    RESPONSES
        .iter()
        .flat_map(|(_, responses)| responses.iter())
        .find(|r| r.key == response)
        .map(|r| r.label)
}

/// Every picture a lab test may write into its output folder, by name (what
/// [`Report::pictures`] lists), for a run to refuse a symbolic link at any of them before it
/// starts; no output of a case may take these names.
pub use repose_case::output_path::PICTURES;

/// What an experiment reports at its end.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The `experiment` object of `summary.json`.
    pub summary: Value,
    /// The responses written at the top level of `summary.json` (`angle_of_repose_deg`), null
    /// when the test could not measure them.
    pub responses: Map<String, Value>,
    /// The pictures written into the output folder, by name.
    pub pictures: Vec<String>,
}

/// What a run does with an experiment.
pub trait LabTest {
    /// The names of its phases, in order.
    fn phase_names(&self) -> &'static [&'static str];

    /// Steps its phases on `sim` from `progress` (the default: from the start), up to the run's
    /// `duration` [s]: the same steps, in the same order, whether or not the test was stopped
    /// and continued on the way. Returns `None` when the observer stopped it (`progress` then
    /// says where), else the outcome.
    ///
    /// # Errors
    /// The observer's.
    fn run_from<E>(
        &self,
        sim: &mut Simulation,
        duration: f64,
        progress: &mut Progress,
        observer: &mut impl PhaseObserver<E>,
    ) -> Result<Option<Outcome>, E>;

    /// Measures what the test measures (when its outcome allows), draws its picture into
    /// `out_dir` and writes its part of `summary.json`; `case_name` titles the picture.
    ///
    /// # Errors
    /// A picture that cannot be written, in words.
    fn report(
        &self,
        sim: &Simulation,
        outcome: &Outcome,
        out_dir: &Path,
        case_name: &str,
    ) -> Result<Report, String>;

    /// The apparatus in words, one line each, for `repose check` (`walls` are the built
    /// world's, to name the experiment's walls; `duration` the run's [s]).
    fn describe(&self, walls: &[Wall], duration: f64) -> Vec<String>;

    /// What [`LabTest::report`] writes into `summary.json`, outlined: its `experiment` object
    /// and its top-level responses, for a study's `response` to be checked against before any
    /// run.
    fn outline(&self) -> Outline;

    /// The result in words for the terminal, one line each (what `repose run` prints after a
    /// run: the status, the measurement with its uncertainty, the phases, the picture), from the
    /// `experiment` object of `summary.json` that [`LabTest::report`] wrote into `out_dir`.
    fn result_lines(&self, summary: &Value, out_dir: &Path) -> Vec<String>;

    /// The progress as a checkpoint keeps it.
    fn save_progress(&self, progress: &Progress) -> Value {
        progress.save(self.phase_names())
    }

    /// The progress a checkpoint kept.
    ///
    /// # Errors
    /// A state that this experiment does not write.
    fn restore_progress(&self, state: &Value) -> Result<Progress, String> {
        Progress::restore(state, self.phase_names())
    }
}

impl LabTest for Experiment {
    fn phase_names(&self) -> &'static [&'static str] {
        match self {
            Experiment::FunnelRepose(_) => &funnel::PHASES,
            Experiment::LiftingCylinder(_) => &lifting_cylinder::PHASES,
            Experiment::RotatingDrum(_) => &rotating_drum::PHASES,
            Experiment::HopperDischarge(_) => &hopper_discharge::PHASES,
            Experiment::BulkDensity(_) => &bulk_density::PHASES,
        }
    }

    fn run_from<E>(
        &self,
        sim: &mut Simulation,
        duration: f64,
        progress: &mut Progress,
        observer: &mut impl PhaseObserver<E>,
    ) -> Result<Option<Outcome>, E> {
        match self {
            Experiment::FunnelRepose(f) => {
                let phases = funnel::phases(f, duration);
                Ok(funnel::run_from(sim, &phases, progress, observer)?.map(Outcome::FunnelRepose))
            }
            Experiment::LiftingCylinder(c) => Ok(lifting_cylinder::run_from(
                c, sim, duration, progress, observer,
            )?
            .map(Outcome::LiftingCylinder)),
            Experiment::RotatingDrum(d) => {
                // Refused when the case is read (gravity along the axis); no phases then.
                let Some(phases) = rotating_drum::phases(d, duration) else {
                    return Ok(None);
                };
                Ok(crate::drum::run_from(sim, &phases, progress, observer)?
                    .map(Outcome::RotatingDrum))
            }
            Experiment::HopperDischarge(h) => Ok(hopper_discharge::run_from(
                sim, h, duration, progress, observer,
            )?
            .map(Outcome::HopperDischarge)),
            Experiment::BulkDensity(b) => Ok(bulk_density::run_from(
                sim, b, duration, progress, observer,
            )?
            .map(Outcome::BulkDensity)),
        }
    }

    fn report(
        &self,
        sim: &Simulation,
        outcome: &Outcome,
        out_dir: &Path,
        case_name: &str,
    ) -> Result<Report, String> {
        match (self, outcome) {
            (Experiment::FunnelRepose(f), Outcome::FunnelRepose(o)) => {
                funnel::report(f, o, sim, out_dir, case_name)
            }
            (Experiment::HopperDischarge(h), Outcome::HopperDischarge(o)) => {
                hopper_discharge::report(h, o, sim, out_dir, case_name)
            }
            (Experiment::BulkDensity(b), Outcome::BulkDensity(o)) => {
                bulk_density::report(b, o, sim, out_dir, case_name)
            }
            (Experiment::LiftingCylinder(c), Outcome::LiftingCylinder(o)) => {
                lifting_cylinder::report(c, o, sim, out_dir, case_name)
            }
            (Experiment::RotatingDrum(d), Outcome::RotatingDrum(o)) => {
                rotating_drum::report(d, o, sim, out_dir, case_name)
            }
            (e, _) => Err(format!(
                "the outcome given is not of the {} experiment",
                e.key()
            )),
        }
    }

    fn describe(&self, walls: &[Wall], duration: f64) -> Vec<String> {
        match self {
            Experiment::FunnelRepose(f) => funnel::describe(f, walls, duration),
            Experiment::LiftingCylinder(c) => lifting_cylinder::describe(c, walls, duration),
            Experiment::RotatingDrum(d) => rotating_drum::describe_apparatus(d, walls, duration),
            Experiment::HopperDischarge(h) => hopper_discharge::describe(h, walls, duration),
            Experiment::BulkDensity(b) => bulk_density::describe(b, walls, duration),
        }
    }

    fn outline(&self) -> Outline {
        match self {
            Experiment::FunnelRepose(_) => funnel::outline(),
            Experiment::LiftingCylinder(c) => lifting_cylinder::outline(c),
            Experiment::RotatingDrum(_) => rotating_drum::outline(),
            Experiment::HopperDischarge(_) => hopper_discharge::outline(),
            Experiment::BulkDensity(_) => bulk_density::outline(),
        }
    }

    fn result_lines(&self, summary: &Value, out_dir: &Path) -> Vec<String> {
        match self {
            Experiment::FunnelRepose(_) => funnel::result_lines(summary, out_dir),
            Experiment::LiftingCylinder(_) => lifting_cylinder::result_lines(summary, out_dir),
            Experiment::RotatingDrum(_) => rotating_drum::result_lines(summary, out_dir),
            Experiment::HopperDischarge(_) => hopper_discharge::result_lines(summary, out_dir),
            Experiment::BulkDensity(_) => bulk_density::result_lines(summary, out_dir),
        }
    }

    fn restore_progress(&self, state: &Value) -> Result<Progress, String> {
        let progress = Progress::restore(state, self.phase_names())?;
        if let Experiment::RotatingDrum(_) = self {
            // The frames measured before the checkpoint.
            crate::drum::DrumState::from_value(&progress.extra)?;
        }
        Ok(progress)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_response_names_the_experiments_that_write_it_and_its_unit() {
        assert_eq!(
            experiments_writing("angle_of_repose_deg"),
            ["funnel_repose", "lifting_cylinder"]
        );
        assert_eq!(experiments_writing("mass_flow_rate"), ["hopper_discharge"]);
        assert!(experiments_writing("kinetic_energy").is_empty());
        assert_eq!(response_label("bulk_density"), Some("bulk density [kg/m³]"));
        assert_eq!(
            response_label("dynamic_angle_of_repose_deg"),
            Some("dynamic angle of repose [°]")
        );
        assert_eq!(response_label("kinetic_energy"), None);
    }
}
