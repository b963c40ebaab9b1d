//! Studies: `repose sweep` (a grid of parameter values with repeats, statistics per point and
//! t-tests against the experiment) and `repose calibrate` (a design, a fit, its inversion with
//! Fieller's interval, a confirmation run at the estimate and an optional validation).
//!
//! - [`file`]: the study file (`docs/studies.md`);
//! - [`patch`]: key paths into a case and setting values at them;
//! - [`plan`]: points, seeds and patched cases, checked through the case schema;
//! - [`runner`]: several runs at once into atomic folders, resuming what was finished;
//! - [`lock`]: one study process per output folder;
//! - [`response`]: the response key path checked against what `summary.json` holds;
//! - [`slurm`]: a batch as one Slurm job array, followed, collected, retried, re-attached;
//! - [`analysis`]: statistics per point and the plots;
//! - [`report`]: `runs.csv`, `points.csv`, `study.json` and the HTML report.
//!
//! The statistics, the calibration and the plots are repose-lab's; this module plans, runs and
//! writes.

pub mod analysis;
pub mod batch;
pub mod bayes;
pub mod file;
pub mod format;
pub mod patch;
pub mod plan;
pub mod progress;
pub mod report;
pub mod response;
pub mod runner;
pub mod scheduler;
pub mod slurm;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use repose_lab::calibration::{
    self as lab, CalibrationOptions, Confirmation, ModelChoice, Target, Weighting,
};
use repose_lab::plots::{PlotSpec, plot_svg, write_plot};
use repose_lab::stats::Summary;

pub use file::{Study, StudyError, StudyErrors, load};

use analysis::{Axis, PlotGroup, PointStats, axis_for, choose_axis, point_stats};
use batch::run_batch;
use file::{Experiment, Grid, ModelSpec, display_value};
use format::{mean_sd, sig, sig_or};
use plan::{BaseCase, Point, Run, check_points, duration_words, grid_points, runs_of};
use report::{Html, points_csv, points_table, runs_csv, runs_table, utc_now, write_text};
use runner::{BatchOptions, RunResult, RunStatus, json_number};

/// Why a study stopped: bad input (exit code 2) or anything else (exit code 1).
#[derive(Debug)]
pub enum StudyFailure {
    /// The study file, its base case, a patched case or the output folder is unusable.
    BadInput(StudyErrors),
    /// An I/O or other error.
    Other(anyhow::Error),
}

impl From<StudyErrors> for StudyFailure {
    fn from(e: StudyErrors) -> Self {
        StudyFailure::BadInput(e)
    }
}

impl From<anyhow::Error> for StudyFailure {
    fn from(e: anyhow::Error) -> Self {
        match e.downcast::<StudyErrors>() {
            Ok(s) => StudyFailure::BadInput(s),
            Err(e) => StudyFailure::Other(e),
        }
    }
}

/// How to run a study.
#[derive(Debug, Clone, Default)]
pub struct StudyOptions {
    /// Output folder [default: beside the study file, `NAME.study/` or `NAME.calibration/`].
    pub out_dir: Option<PathBuf>,
    /// Runs at once [default: the study file's `jobs`, else the number of cores].
    pub jobs: Option<usize>,
    /// Progress bar (terminal) or a line per run (otherwise), on standard error.
    pub progress: bool,
    /// Where the runs run [default: the study file's `scheduler`, else on this machine].
    pub scheduler: Option<slurm::Scheduler>,
    /// Set to a signal's number by SIGINT, SIGTERM or SIGHUP ([`crate::run::watch_signals`]): the runs in
    /// flight stop with a checkpoint, no new run starts, and the study ends with
    /// [`runner::Interrupted`]; the same command continues from the checkpoints.
    pub interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicUsize>>,
}

/// Which command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// `repose sweep`
    Sweep,
    /// `repose calibrate`
    Calibrate,
}

/// The default output folder of `study_path` for `mode`.
pub fn default_out_dir(study_path: &Path, mode: Mode) -> PathBuf {
    let stem = study_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "study".into());
    let suffix = match mode {
        Mode::Sweep => "study",
        Mode::Calibrate => "calibration",
    };
    study_path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(format!("{stem}.{suffix}"))
}

/// Where the study's runs run: `--scheduler` (with the options given beside it), else the study
/// file's `scheduler` and `[slurm]`.
pub fn scheduler_of(study: &Study, opts: &StudyOptions) -> slurm::Scheduler {
    opts.scheduler
        .clone()
        .unwrap_or_else(|| study.scheduler.clone())
}

fn jobs_of(study: &Study, opts: &StudyOptions) -> usize {
    opts.jobs.or(study.jobs).unwrap_or_else(crate::cores).max(1)
}

fn out_of(study: &Study, opts: &StudyOptions, mode: Mode) -> PathBuf {
    opts.out_dir
        .clone()
        .unwrap_or_else(|| default_out_dir(&study.path, mode))
}

/// The points of the sweep.
fn sweep_points(study: &Study) -> Vec<Point> {
    grid_points(&study.sweep, "sweep", 0, &[])
}

/// The calibration's points before the estimate is known: the design, then the confirmation
/// and validation points at `estimate`.
struct CalibrationPlan {
    design: Vec<Point>,
    confirmation: Option<Point>,
    validation: Vec<Point>,
}

fn calibration_plan(study: &Study, estimate: f64) -> Result<CalibrationPlan, StudyErrors> {
    let c = study.calibration.as_ref().ok_or_else(|| {
        StudyError::new(&study.label, "calibration", "the study file has no [calibration]")
            .with_hint(
                "add [calibration] with path, range, points and target (docs/studies.md), or use repose sweep",
            )
    })?;
    let design = lab::propose_design(c.range.0..=c.range.1, c.points, c.repeats)
        .map_err(|e| StudyError::new(&study.label, "calibration", e.to_string()))?;
    let at =
        |index: usize, stage: &str, x: f64, repeats: usize, experiment: Option<Experiment>| Point {
            index,
            stage: stage.to_string(),
            values: vec![(c.name.clone(), toml::Value::Float(x))],
            patches: study
                .sweep
                .set
                .iter()
                .cloned()
                .chain(c.paths.iter().map(|p| (p.clone(), toml::Value::Float(x))))
                .collect(),
            repeats,
            experiment,
        };
    let points: Vec<Point> = design
        .points
        .iter()
        .enumerate()
        .map(|(i, d)| at(i, "design", d.x, d.repeats, None))
        .collect();
    let m = points.len();
    let target = Experiment {
        point: Vec::new(),
        mean: c.target.mean,
        sd: c.target.sd,
        n: c.target.n,
        tolerance: None,
        source: Some("calibration target".into()),
    };
    let confirmation = (c.confirm_repeats > 0)
        .then(|| at(m, "confirmation", estimate, c.confirm_repeats, Some(target)));
    let mut validation = Vec::new();
    let mut next = m + 1;
    for g in &study.validation {
        let extra: Vec<file::Setting> = study
            .sweep
            .set
            .iter()
            .cloned()
            .chain(
                c.paths
                    .iter()
                    .map(|p| (p.clone(), toml::Value::Float(estimate))),
            )
            .collect();
        let mut pts = grid_points(g, &g.name, next, &extra);
        for p in &mut pts {
            p.values
                .push((c.name.clone(), toml::Value::Float(estimate)));
        }
        next += pts.len();
        validation.extend(pts);
    }
    Ok(CalibrationPlan {
        design: points,
        confirmation,
        validation,
    })
}

/// The base case, loaded and checked, with the study's response checked against what its
/// `summary.json` will hold: a typo in `response` is found before any run.
fn load_base(study: &Study) -> Result<BaseCase, StudyErrors> {
    let base = BaseCase::load(&study.base_case, &study.label)?;
    response::check_study_response(&study.response, &base.case, &study.label, "study.response")?;
    Ok(base)
}

/// Refuses a study whose output folder `out` (which exists) would overwrite one of `inputs` (the
/// study file, its base cases, their meshes and particle files, each with what it is in words):
/// none may lie in `out/runs` or `out/slurm`, nor in `out` itself with a name of the kinds a
/// study writes there (`.csv`, `.html`, `.json`, `.svg`, `.png`).
pub(crate) fn refuse_overwriting_inputs(
    label: &str,
    out: &Path,
    inputs: &[(String, PathBuf)],
) -> Result<(), StudyErrors> {
    let Ok(root) = out.canonicalize() else {
        return Ok(());
    };
    for (what, path) in inputs {
        let Ok(input) = path.canonicalize() else {
            continue;
        };
        let written = input.starts_with(root.join("runs"))
            || input.starts_with(root.join("slurm"))
            || (input.parent() == Some(root.as_path())
                && input
                    .extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| ["csv", "html", "json", "svg", "png"].contains(&e)));
        if written {
            return Err(StudyError::new(
                label,
                "",
                format!(
                    "the output folder {} would hold the study's outputs where {what} is ({}): \
                     an output may not be an input",
                    out.display(),
                    input.display()
                ),
            )
            .with_hint("give the study another --out folder")
            .into());
        }
    }
    Ok(())
}

/// Creates the output folder and takes its lock (one study process per folder).
fn lock_out(
    study: &Study,
    base: &BaseCase,
    opts: &StudyOptions,
    out: &Path,
    command: &str,
) -> Result<crate::lock::FolderLock, StudyFailure> {
    let progress = opts.progress;
    let opts_local = scheduler_of(study, opts) == slurm::Scheduler::Local;
    std::fs::create_dir_all(out).map_err(|e| anyhow::anyhow!("creating {}: {e}", out.display()))?;
    let held =
        crate::lock::FolderLock::acquire(out, command).map_err(|e| e.into_study(&study.label))?;
    let mut inputs = vec![
        ("the study file".to_string(), study.path.clone()),
        ("the base case".to_string(), study.base_case.clone()),
    ];
    inputs.extend(crate::run::case_inputs(&base.case));
    refuse_overwriting_inputs(&study.label, out, &inputs)?;
    // A local study removes the runs' temporary folders, in which Slurm tasks of this study may
    // still be writing.
    if opts_local && !slurm::state_dirs(out).is_empty() {
        match slurm::active_tasks(out) {
            Ok(active) if !active.is_empty() => {
                return Err(StudyErrors::from(
                    StudyError::new(
                        &study.label,
                        "",
                        format!(
                            "{} has Slurm tasks of this study queued or running ({}): a local \
                             study would delete the folders they write into",
                            out.display(),
                            active.join(", ")
                        ),
                    )
                    .with_hint("follow them with --scheduler slurm, or cancel them with --cancel"),
                )
                .into());
            }
            Ok(_) => {}
            Err(e) if progress => eprintln!(
                "warning: {} records Slurm jobs of this study, and whether they still run cannot \
                 be checked ({e:#})",
                out.display()
            ),
            Err(_) => {}
        }
    }
    // A `--cancel` of an earlier study process stopped that one; this start goes on.
    let _ = repose_case::confined::remove_file(out.join("slurm").join("cancelled"));
    if let (true, Some(note)) = (progress, &held.taken_over) {
        eprintln!("note: {note}");
    }
    Ok(held)
}

fn checked(
    study: &Study,
    base: &BaseCase,
    points: &[Point],
    key: &str,
) -> Result<Vec<repose_case::Case>, StudyErrors> {
    check_points(base, points, study.seed, &study.label, |p| {
        match p.stage.as_str() {
            "sweep" | "design" | "confirmation" => key.to_string(),
            group => format!("validation '{group}'"),
        }
    })
}

/// What a dry run prints: every run with its seed and values, what is already finished, and an
/// estimate of the cost.
pub fn dry_run(study: &Study, opts: &StudyOptions, mode: Mode) -> Result<String, StudyFailure> {
    let base = load_base(study)?;
    let jobs = jobs_of(study, opts);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "study '{}' ({}): base case {}, response {}, {} job(s) at a time (the cores left over \
         go to threads within each run)",
        study.name,
        study.label,
        study.base_case.display(),
        study.response,
        jobs
    );
    let _ = writeln!(
        out,
        "seeds: run r of point p has seed {} + 1000·p + r",
        study.seed
    );
    let scheduler = scheduler_of(study, opts);
    if let slurm::Scheduler::Slurm(s) = &scheduler {
        let _ = writeln!(
            out,
            "scheduler: Slurm, one job array per batch, {} CPU(s) per run{}{}{}{}{}, {} retr{} per failed task",
            s.cpus_per_run,
            s.partition
                .as_ref()
                .map_or(String::new(), |p| format!(", partition {p}")),
            s.time_limit
                .as_ref()
                .map_or(String::new(), |t| format!(", time limit {t}")),
            s.memory
                .as_ref()
                .map_or(String::new(), |m| format!(", memory {m}")),
            s.max_running
                .map_or(String::new(), |m| format!(", at most {m} running at once")),
            if s.sbatch_args.is_empty() {
                String::new()
            } else {
                format!(", sbatch arguments {}", s.sbatch_args.join(" "))
            },
            s.retries,
            if s.retries == 1 { "y" } else { "ies" }
        );
    }
    let mut sections: Vec<(String, Vec<Point>, PathBuf, bool)> = Vec::new();
    let sweep_dir = out_of(study, opts, Mode::Sweep);
    let calibration_dir = out_of(study, opts, Mode::Calibrate);
    let sweep_section = (
        "repose sweep".to_string(),
        sweep_points(study),
        sweep_dir,
        false,
    );
    let calibration_section = match &study.calibration {
        Some(c) => {
            let plan = calibration_plan(study, 0.5 * (c.range.0 + c.range.1))?;
            let mut pts = plan.design;
            pts.extend(plan.confirmation);
            pts.extend(plan.validation);
            Some(("repose calibrate".to_string(), pts, calibration_dir, true))
        }
        None => None,
    };
    match mode {
        Mode::Sweep => {
            sections.push(sweep_section);
            sections.extend(calibration_section);
        }
        Mode::Calibrate => {
            let Some(c) = calibration_section else {
                return Err(calibration_plan(study, 0.0)
                    .err()
                    .unwrap_or_default()
                    .into());
            };
            sections.push(c);
            if !study.sweep.parameters.is_empty() {
                sections.push(sweep_section);
            }
        }
    }
    let mut total_runs = 0;
    let mut total_cost = 0.0;
    let mut inputs = runner::InputsNow::new(&base);
    for (k, (command, points, dir, calibration)) in sections.iter().enumerate() {
        let key = if *calibration { "calibration" } else { "study" };
        let cases = checked(study, &base, points, key)?;
        let runs = runs_of(points, study.seed);
        let runs_dir = dir.join("runs");
        let mut finished_times = Vec::new();
        let mut changed = 0usize;
        // Runs of Slurm jobs: queued, running or ended (not collected yet).
        let located = slurm::locate(dir);
        let where_is = |id: &str| {
            let checkpoint = crate::checkpoint::newest_valid(&runs_dir.join(format!(".tmp-{id}")));
            match (located.get(id), checkpoint) {
                (Some(w), _) => w.clone(),
                (None, Some(c)) => format!(
                    "interrupted: resumes from its checkpoint {}",
                    c.file_name()
                        .map_or(String::new(), |n| n.to_string_lossy().into_owned())
                ),
                (None, None) => "to run".to_string(),
            }
        };
        let _ = writeln!(
            out,
            "\n{}{command} → {}: {} point(s), {} run(s)",
            if k > 0 { "also in this file: " } else { "" },
            dir.display(),
            points.len(),
            runs.len()
        );
        let estimate_name = study.calibration.as_ref().map(|c| c.name.clone());
        for run in &runs {
            let point = &points[run.point];
            let folder = runs_dir.join(&run.id);
            // Runs at the estimate are planned at a value known only after the design: any
            // finished one is shown as finished (it is run again if the estimate moved).
            let at_estimate = !matches!(point.stage.as_str(), "design" | "sweep");
            let planned = runner::point_json(point, run, &base.hash);
            let found = match runner::inspect(&folder, &planned, &mut inputs) {
                runner::Found::Changed(_) if at_estimate => {
                    match runner::read_json(&folder.join("summary.json")) {
                        Some(s) => runner::Found::Finished(s),
                        None => runner::Found::Incomplete,
                    }
                }
                other => other,
            };
            let state = match &found {
                runner::Found::Finished(s) => {
                    finished_times.push(s["wall_time"].as_f64().unwrap_or(0.0));
                    format!(
                        "finished ({})",
                        sig_or(json_number(s, &study.response), "no response")
                    )
                }
                runner::Found::Changed(d) => {
                    changed += 1;
                    format!("changed: {}", d.join(", "))
                }
                runner::Found::Incomplete => "incomplete: to run again".to_string(),
                runner::Found::Missing => where_is(&run.id),
            };
            let values = if matches!(point.stage.as_str(), "design" | "sweep") {
                point.describe()
            } else {
                // The calibrated value is known only after the design.
                point
                    .values
                    .iter()
                    .map(|(n, v)| {
                        if Some(n) == estimate_name.as_ref() {
                            format!("{n} = (the estimate)")
                        } else {
                            format!("{n} = {}", file::short_value(v))
                        }
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let _ = writeln!(
                out,
                "  {}  {:13} seed {:<8} {values}  [{state}]",
                run.id, point.stage, run.seed
            );
        }
        let to_run = runs.len() - finished_times.len();
        let (per_run, source) = if !finished_times.is_empty() {
            (
                finished_times.iter().sum::<f64>() / finished_times.len() as f64,
                format!("the mean of the {} finished run(s)", finished_times.len()),
            )
        } else if let Some(t) = study.run_time {
            (t, "run_time in the study file".to_string())
        } else {
            let bound = cases.iter().map(plan::cost_upper_bound).fold(0.0, f64::max);
            (
                bound,
                format!(
                    "an upper bound: every step to the duration (or the phase limits) with every sphere, at {:.1e} sphere-steps/s on one thread; set run_time in [study] for a better estimate",
                    plan::SPHERE_STEPS_PER_SECOND
                ),
            )
        };
        let wall = per_run * to_run as f64 / jobs.min(to_run.max(1)) as f64;
        let threads = runner::threads_per_run(jobs, to_run);
        // The time per run is the finished runs' own (on however many threads they had) or the
        // study file's; with threads to spare the runs may take less.
        let threads = if threads > 1 {
            format!(" of {threads} threads each")
        } else {
            String::new()
        };
        match &scheduler {
            slurm::Scheduler::Local => {
                let _ = writeln!(
                    out,
                    "  {} finished, {to_run} to run; about {} per run ({source}); about {} of wall time on {} job(s){threads}, {} of run time summed",
                    finished_times.len(),
                    duration_words(per_run),
                    duration_words(wall),
                    jobs.min(to_run.max(1)),
                    duration_words(per_run * to_run as f64)
                );
            }
            slurm::Scheduler::Slurm(s) => {
                // How many tasks run at once is the cluster's business: the wall time is that
                // of one run per wave of tasks.
                let _ = writeln!(
                    out,
                    "  {} finished, {to_run} to run; about {} per run ({source}); {} of run time summed; on Slurm, as one array job{}, about {} of wall time when every task runs at once",
                    finished_times.len(),
                    duration_words(per_run),
                    duration_words(per_run * to_run as f64),
                    s.max_running.map_or(String::new(), |m| format!(
                        " of at most {m} tasks at a time"
                    )),
                    duration_words(
                        per_run
                            * (to_run as f64 / s.max_running.unwrap_or(to_run.max(1)) as f64)
                                .ceil()
                    )
                );
            }
        }
        if changed > 0 {
            let _ = writeln!(
                out,
                "  {changed} finished run(s) in {} were made for a study planned otherwise: \
                 the study will refuse to run there (exit 2); use another --out, or delete {}",
                runs_dir.display(),
                dir.display()
            );
        }
        total_runs += to_run;
        total_cost += wall;
    }
    if sections.len() > 1 {
        let _ = writeln!(
            out,
            "\nwhole file: {total_runs} run(s) to do, about {} of wall time",
            duration_words(total_cost)
        );
    }
    let _ = writeln!(out, "(dry run: nothing was run)");
    Ok(out)
}

/// `--cancel`: cancels the study's Slurm jobs that are queued or running (the study process
/// that follows them, if any, then stops); says what it did.
pub fn cancel(study: &Study, opts: &StudyOptions, mode: Mode) -> Result<String, StudyFailure> {
    let out = out_of(study, opts, mode);
    let mut text = slurm::cancel(&out)?;
    if let Some(h) = crate::lock::holder(&out) {
        text += &format!(
            "\nthe study process {} on {} that follows them stops once it sees the jobs end",
            h.pid, h.host
        );
    }
    Ok(text)
}

/// What a sweep produced.
pub struct SweepOutcome {
    /// The output folder.
    pub out_dir: PathBuf,
    /// Statistics per point.
    pub stats: Vec<PointStats>,
    /// Every run's result.
    pub results: Vec<RunResult>,
    /// Wall time of this invocation [s].
    pub wall_time: f64,
}

impl SweepOutcome {
    /// Runs run by this invocation (not found finished).
    pub fn executed(&self) -> usize {
        self.results.iter().filter(|r| !r.reused).count()
    }
}

fn batch_options<'a>(
    study: &'a Study,
    opts: &StudyOptions,
    out: &Path,
    replace: bool,
) -> BatchOptions<'a> {
    BatchOptions {
        runs_dir: out.join("runs"),
        jobs: jobs_of(study, opts),
        progress: opts.progress,
        response: &study.response,
        replace_stale: replace,
        label: &study.label,
        scheduler: scheduler_of(study, opts),
        interrupt: opts.interrupt.clone(),
    }
}

/// Runs a sweep: every point of the grid, `repeats` times, then its statistics, plot and report.
pub fn sweep(study: &Study, opts: &StudyOptions) -> Result<SweepOutcome, StudyFailure> {
    let started = Instant::now();
    let date = utc_now();
    let base = load_base(study)?;
    let points = sweep_points(study);
    checked(study, &base, &points, "study")?;
    let runs = runs_of(&points, study.seed);
    let out = out_of(study, opts, Mode::Sweep);
    let _lock = lock_out(study, &base, opts, &out, "sweep")?;
    let batch = batch_options(study, opts, &out, false);
    let runs_path = out.join("runs.csv");
    let on_result = |all: &[Option<RunResult>]| {
        let _ = write_text(&runs_path, &runs_csv(&points, all, &runs));
    };
    let results = run_batch(&base, &points, &runs, &batch, &on_result)?;
    let stats = point_stats(&points, &results);
    let all: Vec<Option<RunResult>> = results.iter().cloned().map(Some).collect();
    write_text(&runs_path, &runs_csv(&points, &all, &runs))?;
    write_text(&out.join("points.csv"), &points_csv(&stats, study.alpha))?;
    let wall_time = started.elapsed().as_secs_f64();

    let parameters: Vec<(String, Vec<patch::KeyPath>)> = study
        .sweep
        .parameters
        .iter()
        .map(|p| (p.name.clone(), p.paths.clone()))
        .collect();
    let angle = study.response == "angle_of_repose_deg";
    let plot = choose_axis(&points, &parameters).and_then(|axis| {
        let labels = analysis::Labels {
            title: format!(
                "{}: {} against {}",
                study.name, study.response_label, axis.name
            ),
            subtitle: Some(subtitle(study, &base, &results)),
            response: study.response_label.clone(),
            angle,
        };
        analysis::grid_plot(
            &labels,
            &axis,
            &[PlotGroup {
                label: "simulation".into(),
                stats: &stats,
            }],
        )
    });
    let plot_svg_text = write_plot_files(&plot, &out, "plot")?;

    let json = study_json(
        study,
        opts,
        "sweep",
        &date,
        wall_time,
        serde_json::json!({
            "runs": run_counts(&results),
            "points": stats.iter().map(|s| report::point_json(s, study.alpha)).collect::<Vec<_>>(),
        }),
    );
    crate::output::write_json_atomic(out.join("study.json"), &json)
        .map_err(|e| anyhow::anyhow!("writing study.json: {e}"))?;

    let mut html = Html::new(&format!("Study {}: sweep", study.name));
    header_facts(
        &mut html,
        study,
        &base,
        &results,
        &date,
        wall_time,
        jobs_of(study, opts),
    );
    html.heading("Response against the swept parameter");
    match &plot_svg_text {
        Some(svg) => html.figure(
            svg,
            "Simulation means ± one SD (n beside each point); the experiment as given in the study file. Also plot.svg and plot.png.",
        ),
        None => html.paragraph("No plot: no swept parameter has two or more numeric values, or no run gave a response."),
    }
    html.heading("Points");
    html.paragraph(&format!(
        "n: runs with a response (of the runs made). CI: 95 % confidence interval of the mean. \
         Both t-tests are two-sided against the experiment's mean ± SD (n); Student's pools the \
         variances, as the paper did, Welch's does not. Significant: p < α = {}.",
        study.alpha
    ));
    points_table(&mut html, &stats, study.alpha);
    runs_section(&mut html, &points, &results, study);
    inputs_section(&mut html, study, &base);
    write_text(&out.join("report.html"), &html.finish())?;
    Ok(SweepOutcome {
        out_dir: out,
        stats,
        results,
        wall_time,
    })
}

fn run_counts(results: &[RunResult]) -> serde_json::Value {
    let count = |s: RunStatus| results.iter().filter(|r| r.status == s).count();
    serde_json::json!({
        "total": results.len(),
        "ok": count(RunStatus::Ok),
        "no_response": count(RunStatus::NoResponse),
        "unstable": count(RunStatus::Unstable),
        "failed": count(RunStatus::Failed),
        "reused": results.iter().filter(|r| r.reused).count(),
        "executed": results.iter().filter(|r| !r.reused).count(),
    })
}

fn subtitle(study: &Study, base: &BaseCase, results: &[RunResult]) -> String {
    let ok = results.iter().filter(|r| r.status == RunStatus::Ok).count();
    format!(
        "base case {}, {ok} of {} runs with a response, repose {}",
        base.name,
        results.len(),
        crate::VERSION,
    ) + &if study.sweep.set.is_empty() {
        String::new()
    } else {
        format!(
            "; set: {}",
            study
                .sweep
                .set
                .iter()
                .map(|(k, v)| format!("{k} = {}", display_value(v)))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// Writes `NAME.svg` and `NAME.png`; returns the SVG text for the report.
fn write_plot_files(
    spec: &Option<PlotSpec>,
    out: &Path,
    name: &str,
) -> Result<Option<String>, StudyFailure> {
    let Some(spec) = spec else { return Ok(None) };
    write_plot(
        spec,
        &out.join(format!("{name}.svg")),
        &out.join(format!("{name}.png")),
    )
    .map_err(|e| anyhow::anyhow!("writing the plot: {e}"))?;
    Ok(plot_svg(spec).ok())
}

#[allow(clippy::too_many_arguments)]
fn header_facts(
    html: &mut Html,
    study: &Study,
    base: &BaseCase,
    results: &[RunResult],
    date: &str,
    wall_time: f64,
    jobs: usize,
) {
    let count = |s: RunStatus| results.iter().filter(|r| r.status == s).count();
    let mut versions: Vec<String> = results
        .iter()
        .filter(|r| !r.version.is_empty())
        .map(|r| r.version.clone())
        .collect();
    versions.sort();
    versions.dedup();
    let reused = results.iter().filter(|r| r.reused).count();
    let cpu: f64 = results.iter().map(|r| r.wall_time).sum();
    html.facts(&[
        ("study file", study.label.clone()),
        ("base case", format!("{} ({})", base.path.display(), base.name)),
        ("response", format!("{} ({})", study.response, study.response_label)),
        (
            "runs",
            format!(
                "{} in all: {} ok, {} without a response, {} unstable, {} failed; {} found finished from an earlier invocation",
                results.len(),
                count(RunStatus::Ok),
                count(RunStatus::NoResponse),
                count(RunStatus::Unstable),
                count(RunStatus::Failed),
                reused
            ),
        ),
        (
            "seeds",
            format!("run r of point p: {} + 1000·p + r (each run's seed is in the runs table)", study.seed),
        ),
        ("significance level α", format!("{}", study.alpha)),
        (
            "wall time",
            format!(
                "{} for this invocation ({jobs} job(s) at a time); {} summed over the runs",
                duration_words(wall_time),
                duration_words(cpu)
            ),
        ),
        (
            "versions",
            format!(
                "report by repose {}; runs by repose {}",
                crate::VERSION,
                if versions.is_empty() { "–".to_string() } else { versions.join(", ") }
            ),
        ),
        ("written", date.to_string()),
    ]);
}

fn runs_section(html: &mut Html, points: &[Point], results: &[RunResult], study: &Study) {
    html.heading("Runs");
    html.paragraph(
        "Each run's folder runs/ID/ holds its case.resolved.toml, summary.json and point.json. Runs that are not ok are excluded from the statistics.",
    );
    runs_table(html, points, results, &study.response);
}

fn inputs_section(html: &mut Html, study: &Study, base: &BaseCase) {
    html.heading("Inputs");
    html.details("the study file", &study.text);
    html.details(
        "the base case, resolved (every default filled in, SI units)",
        &base.case.resolved_toml,
    );
}

/// What a calibration produced.
pub struct CalibrateOutcome {
    /// The output folder.
    pub out_dir: PathBuf,
    /// The fit and estimate, or why there is none.
    pub calibration: Result<lab::Calibration, String>,
    /// The confirmation runs' test, or why there is none.
    pub confirmation: Option<Result<Confirmation, String>>,
    /// Statistics of the design points.
    pub design: Vec<PointStats>,
    /// Statistics of the validation points.
    pub validation: Vec<PointStats>,
    /// Every run's result.
    pub results: Vec<RunResult>,
    /// Wall time [s].
    pub wall_time: f64,
}

impl CalibrateOutcome {
    /// Number of simulations the study used (every run, reused or not).
    pub fn simulations(&self) -> usize {
        self.results.len()
    }
}

fn target_of(c: &file::Calibration) -> Result<Target, String> {
    match (c.target.sd, c.target.n) {
        (Some(sd), Some(n)) => Summary::new(c.target.mean, sd, n)
            .map(Target::Measured)
            .map_err(|e| e.to_string()),
        _ => Ok(Target::Value(c.target.mean)),
    }
}

/// Runs a calibration: the design, the fit and its inversion, the confirmation at the estimate,
/// then the validation groups with the calibrated value.
pub fn calibrate(study: &Study, opts: &StudyOptions) -> Result<CalibrateOutcome, StudyFailure> {
    let started = Instant::now();
    let date = utc_now();
    let base = load_base(study)?;
    let c = study
        .calibration
        .clone()
        .ok_or_else(|| calibration_plan(study, 0.0).err().unwrap_or_default())?;
    let mid = 0.5 * (c.range.0 + c.range.1);
    let plan0 = calibration_plan(study, mid)?;
    let mut all_points = plan0.design.clone();
    all_points.extend(plan0.confirmation.clone());
    all_points.extend(plan0.validation.clone());
    checked(study, &base, &all_points, "calibration")?;
    let out = out_of(study, opts, Mode::Calibrate);
    let _lock = lock_out(study, &base, opts, &out, "calibrate")?;
    let runs_path = out.join("runs.csv");

    // 1. The design.
    let design_points = plan0.design;
    let design_runs = runs_of(&design_points, study.seed);
    let batch = batch_options(study, opts, &out, false);
    let on_design = |all: &[Option<RunResult>]| {
        let _ = write_text(&runs_path, &runs_csv(&design_points, all, &design_runs));
    };
    let design_results = run_batch(&base, &design_points, &design_runs, &batch, &on_design)?;
    let design = point_stats(&design_points, &design_results);
    write_text(&out.join("design.csv"), &points_csv(&design, study.alpha))?;

    // 2. The fit and its inversion.
    let trials: Vec<lab::Trial> = design_results
        .iter()
        .filter(|r| r.status == RunStatus::Ok)
        .filter_map(|r| {
            let x = file::numeric(&design_points[r.run.point].values[0].1)?.0;
            Some(lab::Trial::new(x, r.response?))
        })
        .collect();
    let options = CalibrationOptions {
        model: match c.model {
            ModelSpec::Automatic => ModelChoice::Automatic { alpha: study.alpha },
            ModelSpec::Linear => ModelChoice::Linear,
            ModelSpec::Quadratic => ModelChoice::Quadratic,
        },
        weighting: Weighting::Equal,
        confidence: c.confidence,
    };
    let target = target_of(&c)
        .map_err(|e| StudyErrors::from(StudyError::new(&study.label, "calibration.target", e)))?;
    let calibration = lab::calibrate(&trials, target, &options)
        .map_err(|e| format!("{e} ({} design run(s) with a response)", trials.len()));
    // On disk and on screen before the confirmation and validation runs, which may take hours:
    // an interrupted calibration keeps its estimate.
    crate::output::write_json_atomic(out.join("estimate.json"), &estimate_json(&c, &calibration))
        .map_err(|e| anyhow::anyhow!("writing estimate.json: {e}"))?;
    if opts.progress {
        let bound = |b: Option<f64>| sig_or(b, "unbounded");
        match &calibration {
            Ok(cal) => eprintln!(
                "{} = {} ({:.0} % interval {} to {}{}), from {} design run(s); confirmation and \
                 validation at the estimate next",
                c.name,
                sig(cal.estimate),
                100.0 * cal.confidence,
                bound(cal.interval.lower),
                bound(cal.interval.upper),
                if cal.extrapolated {
                    ", extrapolated"
                } else {
                    ""
                },
                cal.observations,
            ),
            Err(e) => eprintln!("no estimate of {}: {e}", c.name),
        }
    }

    // 3. Confirmation and validation at the estimate.
    let mut later_points: Vec<Point> = Vec::new();
    let mut notes: Vec<String> = Vec::new();
    if let Ok(cal) = &calibration {
        let plan = calibration_plan(study, cal.estimate)?;
        let mut candidates: Vec<Point> = plan.confirmation.into_iter().collect();
        candidates.extend(plan.validation);
        match checked(study, &base, &candidates, "calibration") {
            Ok(_) => later_points = candidates,
            Err(e) => notes.push(format!(
                "the estimate {} = {} cannot be run, so there is no confirmation or validation: {e}",
                c.name, cal.estimate
            )),
        }
    }
    // Indices of `later_points` continue those of the design, so runs of both batches can share
    // one table.
    let mut points = design_points.clone();
    let offset = points.len();
    points.extend(later_points.iter().cloned());
    let later_runs: Vec<Run> = runs_of(&later_points, study.seed);
    let design_rows: Vec<Option<RunResult>> = design_results.iter().cloned().map(Some).collect();
    let mut all_runs: Vec<Run> = design_runs.clone();
    all_runs.extend(later_runs.iter().map(|r| Run {
        point: r.point + offset,
        ..r.clone()
    }));
    let on_later = |all: &[Option<RunResult>]| {
        let mut rows = design_rows.clone();
        rows.extend(all.iter().map(|r| {
            r.clone().map(|mut r| {
                r.run.point += offset;
                r
            })
        }));
        let _ = write_text(&runs_path, &runs_csv(&points, &rows, &all_runs));
    };
    let later_results = if later_points.is_empty() {
        Vec::new()
    } else {
        let batch = batch_options(study, opts, &out, true);
        run_batch(&base, &later_points, &later_runs, &batch, &on_later)?
    };
    let later_stats = point_stats(&later_points, &later_results);
    let mut results = design_results.clone();
    results.extend(later_results.iter().cloned().map(|mut r| {
        r.run.point += offset;
        r
    }));
    let all_rows: Vec<Option<RunResult>> = results.iter().cloned().map(Some).collect();
    write_text(&runs_path, &runs_csv(&points, &all_rows, &all_runs))?;

    let (confirmation_stats, validation): (Vec<PointStats>, Vec<PointStats>) = later_stats
        .into_iter()
        .partition(|s| s.point.stage == "confirmation");
    let confirmation = match (&calibration, confirmation_stats.first()) {
        (Ok(_), Some(s)) => {
            Some(lab::confirm(&s.responses, &target, study.alpha).map_err(|e| e.to_string()))
        }
        _ => None,
    };
    if !validation.is_empty() {
        write_text(
            &out.join("validation.csv"),
            &points_csv(&validation, study.alpha),
        )?;
    }
    let wall_time = started.elapsed().as_secs_f64();

    // Plots.
    let angle = study.response == "angle_of_repose_deg";
    let (scale, unit) = analysis::unit_of(repose_case::units::Dimension::NONE);
    let axis: Axis = axis_for(&c.name, &c.paths, scale, unit);
    let calibration_spec = calibration.as_ref().ok().and_then(|cal| {
        let labels = analysis::Labels {
            title: format!("{}: calibration of {}", study.name, c.name),
            subtitle: Some(subtitle(study, &base, &results)),
            response: study.response_label.clone(),
            angle,
        };
        analysis::calibration_plot(&labels, &axis, &design, &confirmation_stats, cal)
    });
    let calibration_svg = write_plot_files(&calibration_spec, &out, "plot")?;
    let validation_spec = if validation.is_empty() {
        None
    } else {
        let validation_points: Vec<Point> = validation.iter().map(|s| s.point.clone()).collect();
        let params: Vec<(String, Vec<patch::KeyPath>)> = study
            .validation
            .iter()
            .flat_map(|g: &Grid| {
                g.parameters
                    .iter()
                    .map(|p| (p.name.clone(), p.paths.clone()))
            })
            .collect();
        choose_axis(&validation_points, &params).and_then(|axis| {
            let groups: Vec<(String, Vec<PointStats>)> = study
                .validation
                .iter()
                .map(|g| {
                    (
                        g.name.clone(),
                        validation
                            .iter()
                            .filter(|s| s.point.stage == g.name)
                            .cloned()
                            .collect(),
                    )
                })
                .collect();
            let plot_groups: Vec<PlotGroup<'_>> = groups
                .iter()
                .map(|(name, stats)| PlotGroup {
                    label: name.clone(),
                    stats,
                })
                .collect();
            let labels = analysis::Labels {
                title: format!(
                    "{}: validation with {} = {}",
                    study.name,
                    c.name,
                    sig(calibration.as_ref().map_or(f64::NAN, |c| c.estimate))
                ),
                subtitle: Some(subtitle(study, &base, &results)),
                response: study.response_label.clone(),
                angle,
            };
            analysis::grid_plot(&labels, &axis, &plot_groups)
        })
    };
    let validation_svg = write_plot_files(&validation_spec, &out, "validation")?;

    let json = calibration_json(
        study,
        &c,
        &calibration,
        &confirmation,
        &design,
        &confirmation_stats,
        &validation,
        &results,
        &date,
        wall_time,
        opts,
    );
    crate::output::write_json_atomic(out.join("study.json"), &json)
        .map_err(|e| anyhow::anyhow!("writing study.json: {e}"))?;

    // The report.
    let mut html = Html::new(&format!("Study {}: calibration of {}", study.name, c.name));
    header_facts(
        &mut html,
        study,
        &base,
        &results,
        &date,
        wall_time,
        jobs_of(study, opts),
    );
    html.heading("Calibration");
    for n in &notes {
        html.warning(n);
    }
    match &calibration {
        Ok(cal) => {
            let coefficients = cal
                .fit
                .coefficients
                .iter()
                .enumerate()
                .map(|(k, co)| format!("c{k} = {} ± {}", sig(co.value), sig(co.standard_error)))
                .collect::<Vec<_>>()
                .join(", ");
            let mut facts = vec![
                (
                    "estimate",
                    format!(
                        "{} = {}{}",
                        c.name,
                        sig(cal.estimate),
                        if cal.extrapolated {
                            " (outside the design range: an extrapolation)"
                        } else {
                            ""
                        }
                    ),
                ),
                (
                    "interval",
                    format!(
                        "{:.0} % (Fieller): [{}, {}], ν = {:.1}, g = {:.3}{}",
                        100.0 * cal.confidence,
                        sig_or(cal.interval.lower, "−∞"),
                        sig_or(cal.interval.upper, "+∞"),
                        cal.degrees_of_freedom,
                        cal.g,
                        if cal.interval.bounded().is_none() {
                            " — unbounded: the design does not locate the value"
                        } else {
                            ""
                        }
                    ),
                ),
                ("target", target_words(&target)),
                (
                    "fit",
                    format!(
                        "{:?} in {}: {coefficients}; residual SD {}, R² {:.3}",
                        cal.fit.model,
                        c.name,
                        sig(cal.fit.residual_sd),
                        cal.fit.r_squared
                    ),
                ),
                (
                    "simulations",
                    format!(
                        "{} in all: {} design ({} with a response at {} points), {} confirmation, {} validation",
                        results.len(),
                        design_results.len(),
                        cal.observations,
                        cal.fit.design_points,
                        confirmation_stats.first().map_or(0, |s| s.runs),
                        validation.iter().map(|s| s.runs).sum::<usize>()
                    ),
                ),
            ];
            if let Some(q) = cal.quadratic_term {
                facts.push(("x² term", format!("F = {}, p = {}", sig(q.f), sig(q.p))));
            }
            if let Some(l) = cal.lack_of_fit {
                facts.push((
                    "lack of fit",
                    format!(
                        "F = {} on ({}, {}), p = {}",
                        sig(l.f),
                        l.df_numerator,
                        l.df_denominator,
                        sig(l.p)
                    ),
                ));
            }
            match &confirmation {
                Some(Ok(conf)) => facts.push((
                    "confirmation",
                    format!(
                        "{} runs at the estimate: {} ± {}; {:?} t-test against the target t = {}, p = {}: {}",
                        conf.sample.n,
                        sig(conf.sample.mean),
                        sig(conf.sample.sd),
                        conf.test.kind,
                        sig(conf.test.t),
                        sig(conf.test.p_two_sided),
                        if conf.consistent { "consistent with the target" } else { "significantly different from the target" }
                    ),
                )),
                Some(Err(e)) => facts.push(("confirmation", format!("no test: {e}"))),
                None => facts.push(("confirmation", "none".into())),
            }
            let facts_ref: Vec<(&str, String)> =
                facts.iter().map(|(k, v)| (*k, v.clone())).collect();
            html.facts(&facts_ref);
        }
        Err(e) => html.warning(&format!("no calibration: {e}")),
    }
    match &calibration_svg {
        Some(svg) => html.figure(
            svg,
            "Design means ± one SD, the fitted mean response with its pointwise confidence band, the target and the estimate with Fieller's interval. Also plot.svg and plot.png.",
        ),
        None => html.paragraph("No calibration plot."),
    }
    html.heading("Design points");
    points_table(&mut html, &design, study.alpha);
    if !confirmation_stats.is_empty() {
        html.heading("Confirmation at the estimate");
        points_table(&mut html, &confirmation_stats, study.alpha);
    }
    if !validation.is_empty() {
        html.heading("Validation with the calibrated value");
        if let Some(svg) = &validation_svg {
            html.figure(svg, "Validation: simulation means ± one SD against the experiment given in the study file. Also validation.svg and validation.png.");
        }
        points_table(&mut html, &validation, study.alpha);
    }
    runs_section(&mut html, &points, &results, study);
    inputs_section(&mut html, study, &base);
    write_text(&out.join("report.html"), &html.finish())?;

    Ok(CalibrateOutcome {
        out_dir: out,
        calibration,
        confirmation,
        design,
        validation,
        results,
        wall_time,
    })
}

fn target_words(t: &Target) -> String {
    match t {
        Target::Value(v) => format!("{} (taken as exact)", sig(*v)),
        Target::Measured(s) => format!("{}, a measured mean", mean_sd(s.mean, s.sd, s.n)),
    }
}

/// The fit and its inversion, for `study.json` and `estimate.json`.
fn estimate_json(
    c: &file::Calibration,
    calibration: &Result<lab::Calibration, String>,
) -> serde_json::Value {
    match calibration {
        Ok(cal) => serde_json::json!({
            "parameter": c.name,
            "paths": c.paths.iter().map(|p| p.text().to_string()).collect::<Vec<_>>(),
            "estimate": cal.estimate,
            "interval": [cal.interval.lower, cal.interval.upper],
            "confidence": cal.confidence,
            "degrees_of_freedom": cal.degrees_of_freedom,
            "g": cal.g,
            "extrapolated": cal.extrapolated,
            "model": format!("{:?}", cal.fit.model).to_lowercase(),
            "coefficients": cal.fit.coefficients.iter()
                .map(|k| serde_json::json!({"value": k.value, "standard_error": k.standard_error}))
                .collect::<Vec<_>>(),
            "residual_sd": cal.fit.residual_sd,
            "r_squared": cal.fit.r_squared,
            "observations": cal.observations,
            "quadratic_term_p": cal.quadratic_term.map(|q| q.p),
            "lack_of_fit_p": cal.lack_of_fit.map(|q| q.p),
        }),
        Err(e) => serde_json::json!({ "error": e }),
    }
}

#[allow(clippy::too_many_arguments)]
fn calibration_json(
    study: &Study,
    c: &file::Calibration,
    calibration: &Result<lab::Calibration, String>,
    confirmation: &Option<Result<Confirmation, String>>,
    design: &[PointStats],
    confirmation_stats: &[PointStats],
    validation: &[PointStats],
    results: &[RunResult],
    date: &str,
    wall_time: f64,
    opts: &StudyOptions,
) -> serde_json::Value {
    let cal = estimate_json(c, calibration);
    let conf = match confirmation {
        Some(Ok(k)) => serde_json::json!({
            "n": k.sample.n, "mean": k.sample.mean, "sd": k.sample.sd,
            "test": format!("{:?}", k.test.kind), "t": k.test.t, "df": k.test.df,
            "p": k.test.p_two_sided, "consistent": k.consistent,
        }),
        Some(Err(e)) => serde_json::json!({ "error": e }),
        None => serde_json::Value::Null,
    };
    let pts = |s: &[PointStats]| {
        s.iter()
            .map(|p| report::point_json(p, study.alpha))
            .collect::<Vec<_>>()
    };
    study_json(
        study,
        opts,
        "calibrate",
        date,
        wall_time,
        serde_json::json!({
            "target": { "mean": c.target.mean, "sd": c.target.sd, "n": c.target.n },
            "calibration": cal,
            "confirmation": conf,
            "simulations": results.len(),
            "runs": run_counts(results),
            "design": pts(design),
            "confirmation_points": pts(confirmation_stats),
            "validation": pts(validation),
        }),
    )
}

/// `study.json`: the head a sweep and a calibration share (the study, the command, its file,
/// base case, response, level and seeds, where its runs ran, the version and the times), then
/// `rest`, the command's own keys, in their order.
fn study_json(
    study: &Study,
    opts: &StudyOptions,
    command: &str,
    date: &str,
    wall_time: f64,
    rest: serde_json::Value,
) -> serde_json::Value {
    let mut json = serde_json::json!({
        "study": study.name,
        "command": command,
        "study_file": study.label,
        "base_case": study.base_case.display().to_string(),
        "response": study.response,
        "alpha": study.alpha,
        "seed": study.seed,
        "seed_rule": "seed + 1000·point + repeat",
        "jobs": jobs_of(study, opts),
        "scheduler": match scheduler_of(study, opts) {
            slurm::Scheduler::Local => "local",
            slurm::Scheduler::Slurm(_) => "slurm",
        },
        "repose_version": crate::VERSION,
        "started": date,
        "wall_time": wall_time,
    });
    if let (Some(head), serde_json::Value::Object(rest)) = (json.as_object_mut(), rest) {
        head.extend(rest);
    }
    json
}
