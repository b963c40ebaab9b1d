//! What every experiment's phases share: how a phase ends, the record of a phase, where a test
//! stands (to checkpoint and continue it), the observer that the run's driver is, and the loop
//! that steps one phase until its event, its time limit or the run's duration.

use repose_case::RestCriterion;
use repose_dem::health::Instability;
use repose_dem::stepper::Simulation;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// What ended a phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseEnd {
    /// The particles came to rest (a fill, a settle).
    AtRest,
    /// No pellet is left above the outlet (the funnel's discharge).
    FunnelEmpty,
    /// Pellets are left above the outlet but nothing moves: a pile at the outlet or an arch.
    FlowStopped,
    /// A lifted wall is clear of every particle (the lifting cylinder's lift).
    Cleared,
    /// Every particle was made (the rotating drum's fill).
    Filled,
    /// The phase's set time passed (the rotating drum's warm-up and measuring window).
    Elapsed,
    /// No particle is left above the orifice (the hopper's discharge).
    HopperEmpty,
    /// The fall of a dropped container ended on the board (a shock of the bulk-density test).
    Impact,
    /// The phase's own time limit.
    TimeLimit,
    /// The run's `simulation.duration`.
    DurationReached,
    /// The run went unstable.
    Instability,
}

/// Every way a phase can end, for reading a checkpoint back.
const PHASE_ENDS: [PhaseEnd; 11] = [
    PhaseEnd::AtRest,
    PhaseEnd::FunnelEmpty,
    PhaseEnd::FlowStopped,
    PhaseEnd::Cleared,
    PhaseEnd::Filled,
    PhaseEnd::Elapsed,
    PhaseEnd::HopperEmpty,
    PhaseEnd::Impact,
    PhaseEnd::TimeLimit,
    PhaseEnd::DurationReached,
    PhaseEnd::Instability,
];

impl PhaseEnd {
    /// The words `summary.json` writes (`phases[].ended_by`).
    pub fn as_str(self) -> &'static str {
        match self {
            PhaseEnd::AtRest => "at rest",
            PhaseEnd::FunnelEmpty => "funnel empty",
            PhaseEnd::FlowStopped => "flow stopped",
            PhaseEnd::Cleared => "clear of the particles",
            PhaseEnd::Filled => "filled",
            PhaseEnd::Elapsed => "time elapsed",
            PhaseEnd::HopperEmpty => "hopper empty",
            PhaseEnd::Impact => "impact",
            PhaseEnd::TimeLimit => "time limit",
            PhaseEnd::DurationReached => "duration reached",
            PhaseEnd::Instability => "instability",
        }
    }
}

/// One phase as it happened.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseRecord {
    /// The phase's name (`fill`, `discharge`, `settle`, `lift`, ...).
    pub name: &'static str,
    /// Simulated start and end [s].
    pub start: f64,
    pub end: f64,
    /// How it ended.
    pub ended_by: PhaseEnd,
    /// Wall-clock time spent [s].
    pub wall_time: f64,
    /// Steps taken.
    pub steps: u64,
}

/// Where a test stands: the phases finished and the one under way. Enough, with the
/// simulation's own state, to continue an interrupted test.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Progress {
    /// The phases finished so far, in order.
    pub records: Vec<PhaseRecord>,
    /// The phase under way, once its first step is due.
    pub current: Option<CurrentPhase>,
    /// What the experiment has measured so far, in its own form (`Value::Null` for the tests
    /// that measure only at their end).
    pub extra: Value,
    /// Numbers an experiment keeps across a checkpoint besides its phases (the hopper: the bulk
    /// density and particle diameter measured at the opening).
    pub values: Vec<f64>,
    /// Samples an experiment records during a phase, as (time [s], value) (the hopper: the mass
    /// above its orifice).
    pub series: Vec<[f64; 2]>,
}

/// The phase under way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurrentPhase {
    /// Simulated time at its start [s].
    pub start: f64,
    /// Step at its start.
    pub first_step: u64,
    /// Wall-clock time spent in it before the present stretch of the run [s].
    pub wall_time: f64,
}

/// A phase record as a checkpoint keeps it.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct PhaseState {
    /// Index of the phase in the experiment's phase names.
    phase: usize,
    start: f64,
    end: f64,
    ended_by: String,
    wall_time: f64,
    steps: u64,
}

/// [`Progress`] as a checkpoint keeps it.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct ProgressState {
    records: Vec<PhaseState>,
    /// The phase under way: start [s], first step, wall time so far [s].
    current: Option<(f64, u64, f64)>,
    /// The experiment's own measurements so far (absent: none).
    #[serde(default, skip_serializing_if = "Value::is_null")]
    extra: Value,
    #[serde(default)]
    values: Vec<f64>,
    #[serde(default)]
    series: Vec<[f64; 2]>,
}

impl Progress {
    /// The progress as a checkpoint keeps it, the phases named by their index in `names`.
    pub fn save(&self, names: &[&'static str]) -> Value {
        let state = ProgressState {
            records: self
                .records
                .iter()
                .map(|r| PhaseState {
                    phase: names.iter().position(|n| *n == r.name).unwrap_or(0),
                    start: r.start,
                    end: r.end,
                    ended_by: r.ended_by.as_str().into(),
                    wall_time: r.wall_time,
                    steps: r.steps,
                })
                .collect(),
            current: self.current.map(|c| (c.start, c.first_step, c.wall_time)),
            extra: self.extra.clone(),
            values: self.values.clone(),
            series: self.series.clone(),
        };
        serde_json::to_value(state).unwrap_or(Value::Null)
    }

    /// The progress a checkpoint kept ([`Progress::save`] with the same `names`).
    ///
    /// # Errors
    /// A state that is not one `save` writes: an unknown phase or ending, a missing field.
    pub fn restore(state: &Value, names: &[&'static str]) -> Result<Self, String> {
        let state: ProgressState =
            serde_json::from_value(state.clone()).map_err(|e| e.to_string())?;
        let records = state
            .records
            .iter()
            .map(|r| {
                let name = names
                    .get(r.phase)
                    .ok_or_else(|| format!("phase {} is not a phase of the test", r.phase))?;
                let ended_by = PHASE_ENDS
                    .iter()
                    .find(|e| e.as_str() == r.ended_by)
                    .ok_or_else(|| format!("{:?} is not how a phase ends", r.ended_by))?;
                Ok(PhaseRecord {
                    name,
                    start: r.start,
                    end: r.end,
                    ended_by: *ended_by,
                    wall_time: r.wall_time,
                    steps: r.steps,
                })
            })
            .collect::<Result<_, String>>()?;
        Ok(Progress {
            records,
            current: state
                .current
                .map(|(start, first_step, wall_time)| CurrentPhase {
                    start,
                    first_step,
                    wall_time,
                }),
            extra: state.extra,
            values: state.values,
            series: state.series,
        })
    }

    /// The phase under way: the one a checkpoint left, or one begun now, at `sim`'s time and
    /// step.
    pub fn begin_phase(&mut self, sim: &Simulation) -> CurrentPhase {
        *self.current.get_or_insert(CurrentPhase {
            start: sim.world.time,
            first_step: sim.world.step,
            wall_time: 0.0,
        })
    }

    /// Ends the phase under way, `current` as [`Progress::begin_phase`] gave it and stepped
    /// since `clock`: records it as `name`, ended by `ended` (an instability as such), up to
    /// `sim`'s time and step.
    pub fn end_phase(
        &mut self,
        sim: &Simulation,
        name: &'static str,
        current: CurrentPhase,
        clock: std::time::Instant,
        ended: &Result<PhaseEnd, Instability>,
    ) {
        self.current = None;
        self.records.push(PhaseRecord {
            name,
            start: current.start,
            end: sim.world.time,
            ended_by: match ended {
                Ok(why) => *why,
                Err(_) => PhaseEnd::Instability,
            },
            wall_time: current.wall_time + clock.elapsed().as_secs_f64(),
            steps: sim.world.step - current.first_step,
        });
    }
}

/// What the phase runner tells its caller.
pub trait PhaseObserver<E> {
    /// Before every step, with where the test stands: `Break` stops the test there (the
    /// simulation and `progress` then continue it).
    fn before_step(
        &mut self,
        sim: &mut Simulation,
        progress: &Progress,
    ) -> Result<std::ops::ControlFlow<()>, E>;
    /// After every step (outputs, progress display).
    fn after_step(&mut self, sim: &Simulation, phase: &'static str) -> Result<(), E>;
}

/// Mean kinetic energy per unit mass [J/kg] and the largest body speed [m/s].
pub fn motion(sim: &Simulation) -> (f64, f64) {
    let w = &sim.world;
    let e = w.kinetic_energy_per_mass();
    let v = w
        .bodies
        .velocity
        .iter()
        .map(|v| v.length())
        .fold(0.0, f64::max);
    (e, v)
}

/// Whether the particles are at rest by `rest`.
pub fn at_rest(sim: &Simulation, rest: &RestCriterion) -> bool {
    let (e, v) = motion(sim);
    e < rest.kinetic_energy_per_mass && v < rest.max_speed
}

/// Steps between two checks of a phase's event: `check_every` in steps, at least 1.
pub fn check_steps(sim: &Simulation, check_every: f64) -> u64 {
    ((check_every / sim.settings.time_step).round() as u64).max(1)
}

/// A sample a phase records at each check: (time [s], value).
pub type Sample = dyn Fn(&Simulation) -> [f64; 2];

/// One phase to step: its name, when its event is checked, its limits.
pub struct Phase<'a> {
    /// The phase's name.
    pub name: &'static str,
    /// Steps between two checks of `done`.
    pub check_steps: u64,
    /// The phase's own time limit [s].
    pub limit: f64,
    /// The run's duration: no phase goes past it [s].
    pub duration: f64,
    /// Whether the phase is over, and why (checked every `check_steps` steps).
    pub done: &'a dyn Fn(&Simulation) -> Option<PhaseEnd>,
    /// A sample to record at every check, before `done`, into `Progress::series` (so that a
    /// checkpoint keeps it); `None` for none.
    pub sample: Option<&'a Sample>,
}

/// Steps until the phase's event, its time limit, or the run's duration; records the phase and
/// returns how it ended (or the instability that stopped it); `None` when the observer stopped
/// the test before a step (the phase stays under way in `progress`).
pub fn step_phase<E>(
    sim: &mut Simulation,
    progress: &mut Progress,
    phase: &Phase<'_>,
    observer: &mut impl PhaseObserver<E>,
) -> Result<Option<Result<PhaseEnd, Instability>>, E> {
    let current = progress.begin_phase(sim);
    let clock = std::time::Instant::now();
    let ended = loop {
        if let Some(c) = &mut progress.current {
            c.wall_time = current.wall_time + clock.elapsed().as_secs_f64();
        }
        if observer.before_step(sim, progress)?.is_break() {
            return Ok(None);
        }
        if let Err(e) = sim.step() {
            break Err(e);
        }
        observer.after_step(sim, phase.name)?;
        if (sim.world.step - current.first_step).is_multiple_of(phase.check_steps) {
            if let Some(sample) = phase.sample {
                progress.series.push(sample(sim));
            }
            if let Some(why) = (phase.done)(sim) {
                break Ok(why);
            }
        }
        if sim.world.time - current.start >= phase.limit {
            break Ok(PhaseEnd::TimeLimit);
        }
        if sim.world.time >= phase.duration {
            break Ok(PhaseEnd::DurationReached);
        }
    };
    progress.end_phase(sim, phase.name, current, clock, &ended);
    Ok(Some(ended))
}

/// The status in words of a test whose protocol the run's duration cut short in `phase` (the
/// phase in words: `settle`, `shock 2 of 3`): the test reports no `value`.
pub fn unfinished(phase: &str, value: &str) -> String {
    format!(
        "unfinished: the run's duration came in the {phase} phase, before the end of the \
         protocol; no {value} (raise simulation.duration)"
    )
}

/// The key of an experiment's part of `summary.json` that names the phase the run's duration
/// cut short (written only then).
pub const UNFINISHED_PHASE: &str = "unfinished_phase";
