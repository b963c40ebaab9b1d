//! `run::execute`: one loop for a plain run and for an experiment's phases.

use std::fs;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use indicatif::ProgressBar;
use repose_case::Case;
use repose_dem::health::Instability;
use repose_lab::experiment::{LabTest, Outcome, Progress};

use super::driver::{Driver, ProgressLines, progress_bar, spinner};
use super::outputs::{
    Outputs, check_resumable, listed_outputs, planned_files, refuse_links,
    refuse_overwriting_inputs, remove_leftover_temporaries, remove_previous_outputs,
    write_geometry,
};
use super::schedule::Schedule;
use super::state::checkpoint_to_resume;
use super::{ResumeRefused, RunOptions, RunOutcome};
use crate::frames::{plane_extent, wall_meshes};
use crate::output::write_json_atomic;
use crate::summary::Summary;

/// Runs `case` to its duration (or, for an experiment, through its phases), writing outputs into
/// `opts.out_dir`; with `opts.resume`, continues from the newest checkpoint there.
///
/// The run holds the lock of its output folder (`OUT/.lock`, [`crate::lock`]) from before it
/// reads or writes anything there to its end: a second run or a study on the same folder is
/// refused. `summary.json` says `"running"` from the start (written atomically, before anything
/// else of a previous run's outputs is removed), `"interrupted"` when the run stopped with a
/// checkpoint, `"failed"` with the `error` when an error stopped it, and how it ended otherwise.
///
/// # Errors
/// I/O errors; [`ResumeRefused`] (exit code 2) when a resume cannot go ahead; a
/// [`crate::lock::LockError`] when another process holds the folder; a symbolic link at a name
/// the run writes ([`repose_case::confined`]).
pub fn execute(case: Case, opts: &RunOptions) -> Result<RunOutcome> {
    let out_dir = &opts.out_dir;
    // Nothing is written before a link at a name the run writes, or an output that would
    // overwrite an input, is refused.
    if out_dir.is_dir() {
        refuse_links(out_dir, &case, opts.export_geometry)?;
        refuse_overwriting_inputs(out_dir, &case, opts.export_geometry, &opts.inputs)?;
    }
    // A resume needs a folder with a checkpoint in it: none is made for it.
    let _lock = if opts.resume && !out_dir.is_dir() {
        None
    } else {
        fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
        Some(crate::lock::FolderLock::acquire(out_dir, "run")?)
    };
    let mut running = false;
    let result = run_locked(case, opts, &mut running);
    if let (Err(e), true) = (&result, running) {
        record_failure(out_dir, e);
    }
    result
}

/// Says in `summary.json` that the run stopped on `error` (best effort: the error may be that it
/// cannot be written): `"status": "failed"` and the `error`, the rest as it was.
fn record_failure(out_dir: &std::path::Path, error: &anyhow::Error) {
    let path = out_dir.join("summary.json");
    let mut summary = fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .filter(serde_json::Value::is_object)
        .unwrap_or_else(|| serde_json::json!({}));
    summary["status"] = "failed".into();
    summary["error"] = format!("{error:#}").into();
    let _ = write_json_atomic(&path, &summary);
}

/// [`execute`] once the folder is locked; `running` is set once `summary.json` says `"running"`.
fn run_locked(mut case: Case, opts: &RunOptions, running: &mut bool) -> Result<RunOutcome> {
    let wall_clock = Instant::now();
    let out_dir = opts.out_dir.clone();
    let mut warnings = Vec::new();
    let resumed = if opts.resume {
        Some(checkpoint_to_resume(&case, opts, &mut warnings)?)
    } else {
        None
    };
    if opts.warn {
        for w in &warnings {
            eprintln!("warning: {w}");
        }
    }
    case.warnings.extend(warnings);

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .context("starting the worker threads")?;
    let duration = case.duration;
    let dt = case.settings.time_step;
    // Enough steps to reach the duration (a step is not split to land on it exactly).
    let total_steps = crate::facts::steps_for(duration, dt);

    // What needs the case's world, before the simulation takes it.
    let extent = plane_extent(&case.world);
    let geometry = opts
        .export_geometry
        .then(|| wall_meshes(&case.world, extent));
    let mut sim = case
        .take_simulation()
        .context("a factory could not be prepared")?;
    let measurements = crate::measurements::of_case(&case, &sim.world)?;
    let mut progress = Progress::default();
    let summary_path = out_dir.join("summary.json");
    let write_summary = |summary: &Summary, running: &mut bool| -> Result<()> {
        let json = serde_json::to_value(summary).context("encoding the summary")?;
        write_json_atomic(&summary_path, &json)
            .with_context(|| format!("writing {}", summary_path.display()))?;
        *running = true;
        Ok(())
    };

    let mut driver = Driver {
        case: &case,
        opts,
        outputs: Outputs {
            states: None,
            vtk: None,
            plane_extent: 0.0,
            files: planned_files(&case),
            last_written: None,
        },
        bar: ProgressBar::hidden(),
        lines: opts.progress_lines.map(ProgressLines::new),
        total_steps,
        sphere_steps: 0.0,
        loop_time: Duration::ZERO,
        earlier_wall_time: 0.0,
        wall_clock,
        last: Instant::now(),
        checkpoints: case
            .output
            .checkpoint_every
            .map(|every| Schedule { every, next: every }),
        resumed_at: Vec::new(),
        first_step: 0,
        stopped: None,
        measurements,
    };
    driver.outputs.files.push("summary.json".into());
    match &resumed {
        Some((ck, run)) => {
            ck.restore(&mut sim).map_err(|e| {
                // A build whose engine state has other fields reads another build's state as
                // broken: say which it likely is.
                let other = if ck.header.build == crate::VERSION {
                    String::new()
                } else {
                    format!(
                        " (it was written by repose {}, whose engine state may hold other \
                         fields than this build's; resume with that build, or run without \
                         --resume to start afresh)",
                        ck.header.build
                    )
                };
                ResumeRefused(format!("the checkpoint cannot be resumed: {e}{other}"))
            })?;
            if let (Some(state), Some(exp)) = (&run.experiment, &case.experiment) {
                progress = exp.restore_progress(state).map_err(|e| {
                    ResumeRefused(format!("the checkpoint's experiment state is broken: {e}"))
                })?;
            }
            if run.measurements.len() != driver.measurements.states.len() {
                return Err(ResumeRefused(format!(
                    "the checkpoint holds {} measurement states for the case's {} measurements",
                    run.measurements.len(),
                    driver.measurements.states.len()
                ))
                .into());
            }
            driver.measurements.states.clone_from(&run.measurements);
            driver.sphere_steps = run.sphere_steps;
            driver.loop_time = Duration::from_secs_f64(run.loop_time.max(0.0));
            driver.earlier_wall_time = run.wall_time;
            driver.checkpoints = run.checkpoints;
            driver.resumed_at = run.resumed_at.clone();
            driver.resumed_at.push(sim.world.time);
            driver.first_step = sim.world.step;
            // Before anything is written: the outputs appended to are as the checkpoint left them.
            let outputs = check_resumable(&case, &out_dir, &run.outputs)?;
            write_summary(&driver.summary(&sim, "running".into()), running)?;
            remove_leftover_temporaries(&out_dir, &case);
            driver.outputs = Outputs::open(&case, extent, &out_dir, Some(outputs))?;
        }
        None => {
            // Supersede the previous run first: from here on nothing reads as finished.
            let previous = listed_outputs(&out_dir);
            write_summary(&driver.summary(&sim, "running".into()), running)?;
            remove_previous_outputs(&out_dir, &case, previous)?;
            let resolved = out_dir.join("case.resolved.toml");
            repose_case::confined::write(&resolved, &case.resolved_toml)
                .with_context(|| format!("writing {}", resolved.display()))?;
            driver.outputs = Outputs::open(&case, extent, &out_dir, None)?;
        }
    }
    driver.outputs.files.push("summary.json".into());
    driver.outputs.files.dedup();
    if let Some(meshes) = geometry {
        let mut geometry = write_geometry(meshes, &out_dir)?;
        let files = &mut driver.outputs.files;
        let at = files.len() - 1;
        for f in geometry.drain(..).rev() {
            files.insert(at, f);
        }
    }
    // An experiment ends on detected events, so its length is unknown: a spinner with the phase,
    // the simulated time and the speed instead of a bar with a misleading ETA.
    driver.bar = if case.experiment.is_some() {
        spinner(opts.progress)
    } else {
        progress_bar(opts.progress, total_steps)
    };

    let experiment = case.experiment.clone();
    // The other workers poll for work through the run instead of sleeping between stages
    // (run::awake): the same bits, faster on small runs.
    let ended = pool.install(|| -> Result<(Option<Instability>, Option<Outcome>)> {
        super::awake::with_workers_awake(|| {
            if resumed.is_none() {
                // The outputs at t = 0.
                driver.after_step(&sim, "", 0.0, Duration::ZERO)?;
            }
            match &experiment {
                None => Ok((driver.run_plain(&mut sim)?, None)),
                Some(exp) => {
                    driver.last = Instant::now();
                    let outcome = exp.run_from(&mut sim, duration, &mut progress, &mut driver)?;
                    let unstable = outcome.as_ref().and_then(|o| o.instability().cloned());
                    Ok((unstable, outcome))
                }
            }
        })
    });
    driver.bar.finish_and_clear();
    let (instability, outcome) = ended?;
    // Forces missing from the run: said at its end as well as in summary.json.
    if let Some(w) = super::driver::dropped_touches_warning(&sim)
        && opts.warn
    {
        eprintln!("warning: {w}");
    }

    if let Some(why) = driver.stopped {
        let mut summary = driver.summary(&sim, "interrupted".into());
        summary.interrupted_by = Some(why.describe());
        write_summary(&summary, running)?;
        return Ok(RunOutcome {
            summary,
            out_dir,
            instability: None,
            interrupted: Some(why),
        });
    }
    driver.outputs.write(&sim, true)?;

    let mut report = None;
    if let (Some(exp), Some(outcome)) = (&experiment, &outcome) {
        let r = exp
            .report(&sim, outcome, &out_dir, &case.name)
            .map_err(anyhow::Error::msg)?;
        let files = &mut driver.outputs.files;
        let at = files.len() - 1;
        for f in r.pictures.iter().rev() {
            files.insert(at, f.clone());
        }
        report = Some(r);
    }

    let status = match (&instability, &outcome) {
        (Some(e), _) => format!("unstable: {e}"),
        (None, Some(outcome)) => outcome.describe(),
        (None, None) => "completed".to_string(),
    };
    let mut summary = driver.summary(&sim, status);
    // The measurements without a value or with a cut window: said at the end as well as in
    // summary.json.
    let (_, measured) = crate::measurements::summary(&driver.measurements.results(sim.world.time));
    for w in measured.iter().filter(|_| opts.warn) {
        eprintln!("warning: {w}");
    }
    if let Some(mut r) = report {
        summary.angle_of_repose_deg = r
            .responses
            .remove("angle_of_repose_deg")
            .and_then(|v| v.as_f64());
        summary.responses = r.responses;
        summary.experiment = Some(r.summary);
    }
    write_summary(&summary, running)?;
    Ok(RunOutcome {
        summary,
        out_dir,
        instability,
        interrupted: None,
    })
}
