//! The rotating-drum test (dynamic angle of repose, as the GranuDrum measures it): the drum turns
//! at a constant speed from t = 0 while its factory fills it; after a warm-up the free surface of
//! the bed is fitted in every frame of a measuring window, and the dynamic angle of repose is the
//! mean of the frames' angles, with their standard deviation.
//!
//! - [`surface`]: one frame's surface points and fitted line.
//! - [`regime`]: the Froude number and Mellmann's (2001) flow regimes.
//! - [`picture`]: the cross-section with the bed and the fitted surface, as SVG and PNG.
//!
//! Phases, each ending on its event or its time limit, and the record says which:
//! 1. `fill`: until every particle is inserted (`fill_time_limit`);
//! 2. `warmup`: `warmup` seconds of turning, so that the bed forgets how it was poured;
//! 3. `measure`: `measure_for` seconds, one frame every `sample_every`.

pub mod picture;
pub mod regime;
pub mod surface;

use repose_dem::health::Instability;
use repose_dem::stepper::Simulation;
use serde::{Deserialize, Serialize};

use crate::experiment::phases::{PhaseEnd, PhaseObserver, PhaseRecord, Progress};
use crate::fit::{mean, sample_sd};
pub use regime::{FlowRegime, froude_number, regimes};
pub use surface::{DrumFrame, SurfaceError, SurfaceFit, SurfaceOptions, fit_surface};

/// What the phase runner needs to know about the apparatus and the test.
#[derive(Clone, Debug, PartialEq)]
pub struct DrumPhases {
    /// The drum's cross-section.
    pub frame: DrumFrame,
    /// How the surface is fitted.
    pub surface: SurfaceOptions,
    /// Longest time for the factory to insert every particle, from t = 0 [s].
    pub fill_time_limit: f64,
    /// Turning time between the end of the fill and the first frame [s].
    pub warmup: f64,
    /// Length of the measuring window [s].
    pub measure_for: f64,
    /// Time between two frames [s].
    pub sample_every: f64,
    /// Upper bound on the simulated time of the whole test (`simulation.duration`) [s].
    pub duration: f64,
}

/// The surface of one frame of the measuring window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameAngle {
    /// Simulated time of the frame [s].
    pub time: f64,
    /// Inclination of the fitted surface [deg].
    pub angle_deg: f64,
    /// Surface points fitted [-].
    pub points: usize,
    /// RMS residual of the fit [m].
    pub residual_rms: f64,
}

/// The mean angle over the frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AngleSummary {
    /// Mean of the frames' angles: the dynamic angle of repose [deg].
    pub mean_deg: f64,
    /// Sample standard deviation over the frames (divisor n − 1) [deg].
    pub sd_deg: f64,
    /// Smallest and largest frame angle [deg].
    pub min_deg: f64,
    pub max_deg: f64,
    /// Frames averaged [-].
    pub frames: usize,
}

/// Summarises the frames' angles; `None` without frames.
pub fn summarize(frames: &[FrameAngle]) -> Option<AngleSummary> {
    if frames.is_empty() {
        return None;
    }
    let a: Vec<f64> = frames.iter().map(|f| f.angle_deg).collect();
    Some(AngleSummary {
        mean_deg: mean(&a),
        sd_deg: sample_sd(&a),
        min_deg: a.iter().copied().fold(f64::INFINITY, f64::min),
        max_deg: a.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        frames: a.len(),
    })
}

/// How the test ended.
#[derive(Clone, Debug, PartialEq)]
pub enum DrumStatus {
    /// The three phases ran to their ends.
    Completed,
    /// The factory could not insert every particle within `fill_time_limit`; the test went on
    /// with those inserted.
    FillIncomplete { inserted: usize, requested: usize },
    /// The run's duration came in this phase, before the measuring window ended: the frames so
    /// far are kept, and no angle is reported.
    Unfinished(&'static str),
    /// The run went unstable.
    Unstable(Instability),
}

impl DrumStatus {
    /// The status in words for `summary.json`.
    pub fn describe(&self) -> String {
        match self {
            DrumStatus::Completed => "completed".into(),
            DrumStatus::FillIncomplete {
                inserted,
                requested,
            } => format!(
                "completed with {inserted} of {requested} particles: the drum did not take them \
                 all within fill_time_limit (lower fill_fraction or count, or raise \
                 experiment.rotating_drum.fill_time_limit)"
            ),
            DrumStatus::Unfinished(phase) => {
                crate::experiment::phases::unfinished(phase, "dynamic angle")
            }
            DrumStatus::Unstable(e) => format!("unstable: {e}"),
        }
    }
}

/// The spheres of a frame in the cross-section: (across, up, radius) from the drum's centre [m].
pub type Section = Vec<(f64, f64, f64)>;

/// The result of the phase runner.
#[derive(Clone, Debug, PartialEq)]
pub struct DrumOutcome {
    pub phases: Vec<PhaseRecord>,
    pub status: DrumStatus,
    /// Every frame whose surface could be fitted, in time order.
    pub frames: Vec<FrameAngle>,
    /// Frames whose surface could not be fitted, and the last reason.
    pub failed_frames: usize,
    pub last_failure: Option<String>,
    /// The last fitted frame (for the picture), with the spheres it was fitted on.
    pub last_fit: Option<(SurfaceFit, Section)>,
}

impl DrumOutcome {
    /// The mean angle over the frames; none when the run's duration cut the test short.
    pub fn summary(&self) -> Option<AngleSummary> {
        if let DrumStatus::Unfinished(_) = self.status {
            return None;
        }
        summarize(&self.frames)
    }
}

/// The names of the phases, in order.
pub const PHASES: [&str; 3] = ["fill", "warmup", "measure"];

/// What the test has measured so far: with [`Progress`], what a checkpoint keeps of it
/// (`Progress::extra`), so that a test stopped on the way continues to the same frames.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DrumState {
    /// Every frame whose surface could be fitted, in time order.
    pub frames: Vec<FrameAngle>,
    /// Frames whose surface could not be fitted, and the last reason.
    pub failed_frames: usize,
    pub last_failure: Option<String>,
    /// The last fitted frame, with the spheres it was fitted on.
    pub last_fit: Option<(SurfaceFit, Section)>,
    /// Simulated time of the next frame of the measuring window [s].
    pub next_frame: f64,
    /// The factory's inserted and requested particles when the fill ran into its time limit.
    pub fill_incomplete: Option<(usize, usize)>,
}

impl DrumState {
    /// The state a checkpoint kept (`Value::Null`: none yet).
    ///
    /// # Errors
    /// A value that is not a drum state.
    pub fn from_value(v: &serde_json::Value) -> Result<Self, String> {
        if v.is_null() {
            return Ok(Self::default());
        }
        serde_json::from_value(v.clone()).map_err(|e| format!("the drum's measurements: {e}"))
    }

    fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    fn outcome(self, phases: Vec<PhaseRecord>, status: DrumStatus) -> DrumOutcome {
        DrumOutcome {
            phases,
            status,
            frames: self.frames,
            failed_frames: self.failed_frames,
            last_failure: self.last_failure,
            last_fit: self.last_fit,
        }
    }
}

/// Runs the test on `sim` from where `progress` stands (the default: t = 0), recording the
/// phases as they end; the observer sees every step and may stop the test (`None`; `progress`,
/// its `extra` holding the frames so far, then continues it to the same steps and frames), and
/// an error from it stops the run and is returned.
pub fn run_from<E>(
    sim: &mut Simulation,
    p: &DrumPhases,
    progress: &mut Progress,
    observer: &mut impl PhaseObserver<E>,
) -> Result<Option<DrumOutcome>, E> {
    // Checked when the checkpoint was read (`LabTest::restore_progress`).
    let mut state = DrumState::from_value(&progress.extra).unwrap_or_default();
    let half_step = 0.5 * sim.settings.time_step;
    while let Some(&name) = PHASES.get(progress.records.len()) {
        let phase = progress.records.len();
        let resumed = progress.current.is_some();
        let current = progress.begin_phase(sim);
        let start = current.start;
        let clock = std::time::Instant::now();
        let end = match phase {
            0 => start + p.fill_time_limit,
            1 => start + p.warmup,
            _ => start + p.measure_for,
        };
        if !resumed {
            state.next_frame = start;
            progress.extra = state.to_value();
        }
        let ended = loop {
            if phase == 0 && sim.factories.iter().all(|f| f.is_done()) {
                break Ok(PhaseEnd::Filled);
            }
            if phase == 2 && sim.world.time + half_step >= state.next_frame {
                measure_frame(sim, p, &mut state);
                state.next_frame += p.sample_every;
                // What a checkpoint before the next step keeps: encoded when it changes, not
                // at every step.
                progress.extra = state.to_value();
            }
            if sim.world.time + half_step >= end {
                break Ok(if phase == 0 {
                    PhaseEnd::TimeLimit
                } else {
                    PhaseEnd::Elapsed
                });
            }
            if sim.world.time + half_step >= p.duration {
                break Ok(PhaseEnd::DurationReached);
            }
            if let Some(c) = &mut progress.current {
                c.wall_time = current.wall_time + clock.elapsed().as_secs_f64();
            }
            if observer.before_step(sim, progress)?.is_break() {
                return Ok(None);
            }
            if let Err(e) = sim.step() {
                break Err(e);
            }
            observer.after_step(sim, name)?;
        };
        progress.end_phase(sim, name, current, clock, &ended);
        match ended {
            Err(e) => {
                return Ok(Some(
                    state.outcome(progress.records.clone(), DrumStatus::Unstable(e)),
                ));
            }
            Ok(PhaseEnd::DurationReached) => {
                return Ok(Some(
                    state.outcome(progress.records.clone(), DrumStatus::Unfinished(name)),
                ));
            }
            Ok(PhaseEnd::TimeLimit) => {
                state.fill_incomplete = Some(sim.factories.iter().fold((0, 0), |(i, r), f| {
                    let rep = f.report();
                    (i + rep.inserted, r + rep.requested)
                }));
            }
            Ok(_) => {}
        }
        progress.extra = state.to_value();
    }
    let status = match state.fill_incomplete {
        Some((inserted, requested)) => DrumStatus::FillIncomplete {
            inserted,
            requested,
        },
        None => DrumStatus::Completed,
    };
    Ok(Some(state.outcome(progress.records.clone(), status)))
}

/// Fits the surface of the bed as it is now and records the frame (or the failure).
fn measure_frame(sim: &Simulation, p: &DrumPhases, out: &mut DrumState) {
    let s = &sim.world.spheres;
    match fit_surface(&p.frame, &s.position, &p.surface) {
        Ok(fit) => {
            out.frames.push(FrameAngle {
                time: sim.world.time,
                angle_deg: fit.angle_deg,
                points: fit.points.len(),
                residual_rms: fit.line.residual_rms,
            });
            let section = s
                .position
                .iter()
                .zip(&s.radius)
                .map(|(&c, &r)| {
                    let (_, x, z) = p.frame.coordinates(c);
                    (x, z, r)
                })
                .collect();
            out.last_fit = Some((fit, section));
        }
        Err(e) => {
            out.failed_frames += 1;
            out.last_failure = Some(e.to_string());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(time: f64, angle_deg: f64) -> FrameAngle {
        FrameAngle {
            time,
            angle_deg,
            points: 10,
            residual_rms: 0.0,
        }
    }

    #[test]
    fn the_summary_is_the_mean_and_sample_sd_of_the_frames() {
        assert_eq!(summarize(&[]), None);
        let s = summarize(&[frame(0.0, 30.0), frame(0.1, 32.0), frame(0.2, 34.0)]).unwrap();
        assert!((s.mean_deg - 32.0).abs() < 1e-12);
        assert!((s.sd_deg - 2.0).abs() < 1e-12);
        assert_eq!((s.min_deg, s.max_deg, s.frames), (30.0, 34.0, 3));
    }
}
