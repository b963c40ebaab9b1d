//! The time loop's companion: outputs, progress display, accumulators, checkpoints, stops, and
//! the summary.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use repose_case::Case;
use repose_dem::contact::{
    ContactModel, Rolling, RollingLever, RollingNormalForce, RollingOmega, Tangential,
};
use repose_dem::health::Instability;
use repose_dem::stepper::Simulation;
use repose_lab::experiment::{LabTest, PhaseObserver, Progress};
use repose_lab::measurements::Measurements;

use super::outputs::Outputs;
use super::schedule::Schedule;
use super::state::RunState;
use super::{Interruption, RunOptions};
use crate::checkpoint;
use crate::summary::{ModelSummary, Summary, WallSummary};

/// The time loop's companion: outputs, progress display, accumulators, checkpoints and stops.
pub(super) struct Driver<'a> {
    pub(super) case: &'a Case,
    pub(super) opts: &'a RunOptions,
    pub(super) outputs: Outputs,
    pub(super) bar: ProgressBar,
    /// Progress lines, where there is no bar ([`RunOptions::progress_lines`]).
    pub(super) lines: Option<ProgressLines>,
    pub(super) total_steps: u64,
    pub(super) sphere_steps: f64,
    pub(super) loop_time: Duration,
    /// Wall-clock time of earlier stretches of the run [s].
    pub(super) earlier_wall_time: f64,
    pub(super) wall_clock: Instant,
    pub(super) last: Instant,
    pub(super) checkpoints: Option<Schedule>,
    pub(super) resumed_at: Vec<f64>,
    /// The step this stretch of the run started at (no checkpoint or stop there).
    pub(super) first_step: u64,
    pub(super) stopped: Option<Interruption>,
    /// The case's `[[measurements]]`, sampled after every step.
    pub(super) measurements: Measurements,
}

impl Driver<'_> {
    pub(super) fn after_step(
        &mut self,
        sim: &Simulation,
        phase: &str,
        spheres: f64,
        step_time: Duration,
    ) -> Result<()> {
        self.loop_time += step_time;
        self.sphere_steps += spheres;
        self.measurements.observe(&sim.world, &sim.wall_forces);
        self.outputs.write(sim, false)?;
        if sim.world.step.is_multiple_of(256) {
            self.bar.set_position(sim.world.step.min(self.total_steps));
            let rate = self.sphere_steps / self.loop_time.as_secs_f64().max(1e-9);
            let sep = if phase.is_empty() { "" } else { ": " };
            self.bar.set_message(format!(
                "{phase}{sep}t = {:.4} s (at most {:.4} s), {} particles, {:.2e} sphere-steps/s",
                sim.world.time,
                self.case.duration,
                sim.world.bodies.len(),
                rate
            ));
        }
        if let Some(lines) = &mut self.lines {
            lines.after_step(self.case, sim, phase, self.sphere_steps, self.loop_time);
        }
        Ok(())
    }

    /// Before a step: stops with a checkpoint on a signal or at `stop_at`, and writes the
    /// checkpoints that are due.
    pub(super) fn before_step(
        &mut self,
        sim: &mut Simulation,
        progress: Option<&Progress>,
    ) -> Result<ControlFlow<()>> {
        if sim.world.step == self.first_step {
            return Ok(ControlFlow::Continue(()));
        }
        let signal = self
            .opts
            .interrupt
            .as_ref()
            .map_or(0, |f| f.load(Ordering::Relaxed));
        let stop = if signal != 0 {
            Some(Interruption::Signal(signal as i32))
        } else if self.opts.stop_at.is_some_and(|t| sim.world.time >= t) {
            Some(Interruption::StopAt)
        } else {
            None
        };
        if let Some(why) = stop {
            self.write_checkpoint(sim, progress)?;
            self.stopped = Some(why);
            return Ok(ControlFlow::Break(()));
        }
        let half = 0.5 * sim.settings.time_step;
        if let Some(mut schedule) = self.checkpoints
            && schedule.due(sim.world.time, half)
        {
            self.checkpoints = Some(schedule);
            self.write_checkpoint(sim, progress)?;
        }
        Ok(ControlFlow::Continue(()))
    }

    pub(super) fn write_checkpoint(
        &mut self,
        sim: &mut Simulation,
        progress: Option<&Progress>,
    ) -> Result<PathBuf> {
        let run = RunState {
            outputs: self.outputs.state()?,
            sphere_steps: self.sphere_steps,
            loop_time: self.loop_time.as_secs_f64(),
            wall_time: self.earlier_wall_time + self.wall_clock.elapsed().as_secs_f64(),
            checkpoints: self.checkpoints,
            resumed_at: self.resumed_at.clone(),
            experiment: self
                .case
                .experiment
                .as_ref()
                .zip(progress)
                .map(|(e, p)| e.save_progress(p)),
            measurements: self.measurements.states.clone(),
        };
        let header = checkpoint::Header {
            build: crate::VERSION.into(),
            case: self.case.resolved_toml.clone(),
            inputs: crate::stepping::input_fingerprints(self.case),
            time: sim.world.time,
            step: sim.world.step,
            run: serde_json::to_value(&run).context("encoding the run's state")?,
        };
        checkpoint::write(&self.opts.out_dir, &header, sim).with_context(|| {
            format!(
                "writing a checkpoint into {}",
                self.opts.out_dir.join(checkpoint::FOLDER).display()
            )
        })
    }

    pub(super) fn summary(&self, sim: &Simulation, status: String) -> Summary {
        let mut s = summarize(
            self.case,
            sim,
            status,
            self.earlier_wall_time + self.wall_clock.elapsed().as_secs_f64(),
            self.sphere_steps / self.loop_time.as_secs_f64().max(1e-12),
            self.opts.threads,
            self.outputs.files.clone(),
        );
        s.resumed_at = self.resumed_at.clone();
        let (values, warnings) =
            crate::measurements::summary(&self.measurements.results(sim.world.time));
        s.measurements = values;
        s.warnings.extend(dropped_touches_warning(sim));
        s.warnings.extend(warnings);
        s
    }
}

impl Driver<'_> {
    /// Steps a run without an experiment to its duration (`total_steps`); returns the
    /// instability that stopped it, if one did.
    pub(super) fn run_plain(&mut self, sim: &mut Simulation) -> Result<Option<Instability>> {
        while sim.world.step < self.total_steps {
            if self.before_step(sim, None)?.is_break() {
                return Ok(None);
            }
            let spheres = sim.world.spheres.len() as f64;
            let t0 = Instant::now();
            let result = sim.step();
            let elapsed = t0.elapsed();
            if let Err(e) = result {
                return Ok(Some(e));
            }
            self.after_step(sim, "", spheres, elapsed)?;
        }
        Ok(None)
    }
}

impl PhaseObserver<anyhow::Error> for Driver<'_> {
    fn before_step(
        &mut self,
        sim: &mut Simulation,
        progress: &Progress,
    ) -> Result<ControlFlow<()>> {
        Driver::before_step(self, sim, Some(progress))
    }
    fn after_step(&mut self, sim: &Simulation, phase: &'static str) -> Result<()> {
        // The step's time: since the end of the previous callback, so that writing outputs does
        // not count towards the throughput (as for a plain run).
        let elapsed = self.last.elapsed();
        let r = Driver::after_step(self, sim, phase, sim.world.spheres.len() as f64, elapsed);
        self.last = Instant::now();
        r
    }
}

/// Progress as lines on standard error, for a log file or a pipe where a bar cannot be drawn:
/// one when an experiment enters a phase, and one every `every` of wall time.
pub(super) struct ProgressLines {
    every: Duration,
    next: Instant,
    phase: String,
}

impl ProgressLines {
    /// Lines every `every`, the first `every` from now.
    pub(super) fn new(every: Duration) -> Self {
        Self {
            every,
            next: Instant::now() + every,
            phase: String::new(),
        }
    }

    fn after_step(
        &mut self,
        case: &Case,
        sim: &Simulation,
        phase: &str,
        sphere_steps: f64,
        loop_time: Duration,
    ) {
        let t = sim.world.time;
        if phase != self.phase {
            phase.clone_into(&mut self.phase);
            if !phase.is_empty() {
                eprintln!("{}: phase {phase} from t = {t:.4} s", case.name);
            }
        }
        let now = Instant::now();
        if now < self.next {
            return;
        }
        self.next = now + self.every;
        let rate = sphere_steps / loop_time.as_secs_f64().max(1e-9);
        let of = if case.experiment.is_some() {
            format!("at most {:.4} s", case.duration)
        } else {
            format!(
                "{:.4} s ({:.0} %)",
                case.duration,
                100.0 * t / case.duration
            )
        };
        let sep = if phase.is_empty() { "" } else { ": " };
        eprintln!(
            "{}: {phase}{sep}t = {t:.4} s of {of}, step {}, {} particles, {rate:.2e} \
             sphere-steps/s",
            case.name,
            sim.world.step,
            sim.world.bodies.len()
        );
    }
}

pub(super) fn spinner(enabled: bool) -> ProgressBar {
    if !enabled {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    bar
}

pub(super) fn progress_bar(enabled: bool, total: u64) -> ProgressBar {
    if !enabled {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}% ETA {eta}  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// The warning of a run in which spheres touched more walls at once than the wall stage tells
/// apart (`repose_dem::stepper::MAX_WALL_TOUCHES`): those touches got no force.
pub(super) fn dropped_touches_warning(sim: &Simulation) -> Option<String> {
    let n = sim.dropped_wall_touches;
    (n > 0).then(|| {
        format!(
            "{n} sphere-wall touches (summed over the steps) got no force: a sphere touched more \
             than {} walls or mesh surfaces at once, the most the wall stage tells apart, and \
             the forces of the touches beyond them are missing; look for walls that coincide or \
             overlap, or a mesh with many faces meeting near one point",
            repose_dem::stepper::MAX_WALL_TOUCHES
        )
    })
}

pub(super) fn summarize(
    case: &Case,
    sim: &Simulation,
    status: String,
    wall_time: f64,
    rate: f64,
    threads: usize,
    outputs: Vec<String>,
) -> Summary {
    let w = &sim.world;
    Summary {
        case: case.name.clone(),
        status,
        simulated_time: w.time,
        steps: w.step,
        time_step: sim.settings.time_step,
        rayleigh_time: case.min_rayleigh_time,
        time_step_rayleigh_fraction: case.time_step_rayleigh_fraction,
        particles: w.bodies.len(),
        spheres: w.spheres.len(),
        wall_time,
        sphere_steps_per_second: rate,
        threads,
        seed: case.seed,
        version: crate::VERSION.into(),
        model: model_summary(&w.model),
        memory_per_sphere: sim.memory_bytes() as f64 / w.spheres.len().max(1) as f64,
        neighbor_builds: sim.neighbors.builds,
        max_overlap_fraction: sim.max_overlap_fraction,
        kinetic_energy: w.kinetic_energy(),
        walls: w
            .walls
            .iter()
            .zip(&sim.wall_forces)
            .map(|(wall, f)| WallSummary {
                name: wall.name.clone(),
                removed_at: wall.removed_at,
                force: f.to_array(),
            })
            .collect(),
        stage_times: sim
            .stage_times
            .entries()
            .iter()
            .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
            .collect(),
        outputs,
        warnings: case.warnings.clone(),
        inputs: crate::stepping::input_fingerprints(case),
        factories: sim
            .factories
            .iter()
            .map(|f| {
                let r = f.report();
                serde_json::json!({
                    "requested": r.requested, "inserted": r.inserted, "pending": r.pending,
                    "late": r.late, "note": r.lateness(),
                })
            })
            .collect(),
        sinks: sim
            .sinks
            .iter()
            .map(|k| {
                let r = k.report();
                serde_json::json!({ "deleted": r.deleted, "deleted_mass": r.deleted_mass })
            })
            .collect(),
        angle_of_repose_deg: None,
        responses: serde_json::Map::new(),
        experiment: None,
        interrupted_by: None,
        resumed_at: Vec::new(),
        measurements: serde_json::Map::new(),
    }
}

/// The contact model in the case file's words.
pub fn model_summary(m: &ContactModel) -> ModelSummary {
    ModelSummary {
        normal: "hertz".into(),
        tangential: match m.tangential {
            Tangential::MindlinNoSlip => "mindlin-no-slip".into(),
            Tangential::MindlinDeresiewicz { .. } => "mindlin-deresiewicz".into(),
        },
        rolling: match m.rolling {
            Rolling::None => "none".into(),
            Rolling::ConstantTorque => "constant-torque".into(),
            Rolling::Epsd { .. } => "epsd".into(),
        },
        rolling_omega: match m.rolling_omega {
            RollingOmega::Own => "own".into(),
            RollingOmega::Relative => "relative".into(),
        },
        rolling_lever: match m.rolling_lever {
            RollingLever::ContactDistance => "contact-distance".into(),
            RollingLever::SphereRadius => "sphere-radius".into(),
            RollingLever::EffectiveRadius => "effective-radius".into(),
        },
        rolling_normal_force: match m.rolling_normal_force {
            RollingNormalForce::Total => "total".into(),
            RollingNormalForce::Elastic => "elastic".into(),
        },
        attractive_damping: m.attractive_damping,
    }
}
