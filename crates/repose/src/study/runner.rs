//! Running a batch of runs: several at once, each into its own folder, written atomically, so
//! that an interrupted study resumes where it stopped. The cores are shared out: `jobs` runs at
//! a time, and the cores left over (fewer runs to do than cores, or `--jobs` below the number of
//! cores) go to threads within each run. A run gives the same bits on any number of threads, so
//! this changes only how soon a study ends.
//!
//! A run executes into `runs/.tmp-ID/`; once its `summary.json` is written the study adds
//! `point.json` (the point's parameter values and the seed) and renames the folder to `runs/ID/`.
//! A folder named `ID` is therefore always complete. On a new start, leftover `.tmp-*` folders
//! are removed, and a final folder whose `summary.json` reads and whose `point.json` matches the
//! plan is taken as done and not run again.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::ProgressBar;
use repose_case::confined;
use repose_case::files::{Fingerprint, MAX_INPUT_FILE_BYTES};

use super::file::{StudyError, StudyErrors};
use super::format::toml_to_json;
use super::plan::{BaseCase, Point, Run};
use super::progress::{BatchProgress, counts};
use crate::output::write_json_atomic;
use crate::run::{RunOptions, execute};

/// What became of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Completed with a response
    Ok,
    /// Completed, but its summary has no response (e.g. the pile could not be measured)
    NoResponse,
    /// Went unstable
    Unstable,
    /// Could not run (an error, not a result)
    Failed,
}

impl RunStatus {
    /// The word in runs.csv.
    pub fn word(self) -> &'static str {
        match self {
            RunStatus::Ok => "ok",
            RunStatus::NoResponse => "no response",
            RunStatus::Unstable => "unstable",
            RunStatus::Failed => "failed",
        }
    }
}

/// One run's result.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The run.
    pub run: Run,
    /// What became of it.
    pub status: RunStatus,
    /// The summary's status, or the error.
    pub detail: String,
    /// The response, for an `Ok` run.
    pub response: Option<f64>,
    /// Wall time of the run [s].
    pub wall_time: f64,
    /// repose version that ran it.
    pub version: String,
    /// Whether it was found done and not run again.
    pub reused: bool,
}

/// How to run a batch.
pub struct BatchOptions<'a> {
    /// The `runs/` folder.
    pub runs_dir: PathBuf,
    /// Runs at once.
    pub jobs: usize,
    /// Show a progress bar (on a terminal) or a line per run (otherwise).
    pub progress: bool,
    /// Key path of the response in summary.json.
    pub response: &'a str,
    /// Replace (instead of refusing) a finished run whose point.json no longer matches the plan:
    /// for runs at a value computed from other runs (the calibrated estimate).
    pub replace_stale: bool,
    /// The study's label, for messages.
    pub label: &'a str,
    /// Where the runs run: on this machine (`jobs` at a time) or as Slurm job arrays.
    pub scheduler: super::scheduler::Scheduler,
    /// SIGINT/SIGTERM/SIGHUP's flag (see [`super::StudyOptions::interrupt`]); runs on this machine only
    /// (a Slurm array's runs are the scheduler's to stop).
    pub interrupt: Option<Arc<AtomicUsize>>,
}

impl BatchOptions<'_> {
    /// The number of the signal that asked the batch to stop, if one did.
    pub fn signal(&self) -> Option<i32> {
        let n = self
            .interrupt
            .as_ref()
            .map_or(0, |f| f.load(Ordering::SeqCst));
        (n != 0).then(|| i32::try_from(n).unwrap_or(0))
    }
}

/// A batch stopped by SIGINT, SIGTERM or SIGHUP: the runs that were in flight wrote a checkpoint into
/// their temporary folders and are neither results nor failures; the next start of the same
/// command resumes them (the same bits as runs never stopped) and runs the rest.
#[derive(Debug)]
pub struct Interrupted {
    /// The signal's number.
    pub signal: i32,
    /// Runs stopped with a checkpoint.
    pub in_flight: usize,
    /// Slurm tasks left queued or running on the cluster (a Slurm study stops following them).
    pub on_cluster: usize,
    /// Runs finished (in this start and earlier) when it stopped.
    pub finished: usize,
    /// Runs of the batch.
    pub of: usize,
}

impl Interrupted {
    /// 128 + the signal's number, as a shell reports a process ended by it.
    pub fn exit_code(&self) -> u8 {
        u8::try_from(128 + self.signal).unwrap_or(1)
    }
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = crate::run::Interruption::Signal(self.signal).describe();
        write!(
            f,
            "interrupted ({name}) with {} of {} run(s) of this batch finished; ",
            self.finished, self.of
        )?;
        if self.on_cluster > 0 {
            write!(
                f,
                "{} Slurm task(s) go on running on the cluster; the same command follows them \
                 again (--cancel cancels them)",
                self.on_cluster
            )
        } else {
            write!(
                f,
                "{} run(s) in flight stopped with a checkpoint; the same command continues from \
                 there without repeating a finished run",
                self.in_flight
            )
        }
    }
}

impl std::error::Error for Interrupted {}

/// Threads for each run when `jobs` runs at a time are asked for and `to_run` are to do: the
/// cores shared among the runs that can run at once, at least one.
pub fn threads_per_run(jobs: usize, to_run: usize) -> usize {
    (crate::cores() / jobs.clamp(1, to_run.max(1))).max(1)
}

/// The number at `path` (dotted keys, `[i]` for array entries) in a JSON value.
pub fn json_number(value: &serde_json::Value, path: &str) -> Option<f64> {
    let mut v = value;
    for part in path.split('.') {
        let (key, indices) = key_and_indices(part).ok()?;
        if !key.is_empty() {
            v = v.get(key)?;
        }
        for i in indices {
            v = v.get(i.trim().parse::<usize>().ok()?)?;
        }
    }
    v.as_f64().filter(|x| x.is_finite())
}

/// One dotted part of a key path split into its key and its indices, as written: `frames[2][0]`
/// is `frames` and `["2", "0"]` (an array of arrays).
///
/// # Errors
/// A '[' without its ']', or text after a ']' that is not another '[', in words.
pub fn key_and_indices(part: &str) -> Result<(&str, Vec<&str>), String> {
    let Some(open) = part.find('[') else {
        return Ok((part, Vec::new()));
    };
    let mut indices = Vec::new();
    let mut rest = &part[open..];
    while let Some(inner) = rest.strip_prefix('[') {
        let Some(close) = inner.find(']') else {
            return Err(format!("'{part}' has a '[' without its ']'"));
        };
        indices.push(&inner[..close]);
        rest = &inner[close + 1..];
    }
    if !rest.is_empty() {
        return Err(format!(
            "'{part}' has '{rest}' after its ']': a key path goes on after a '.'"
        ));
    }
    Ok((&part[..open], indices))
}

/// `point.json` of a run: the stage, the point's values, the seed, and the fingerprint of the
/// base case's text (`base_hash`, [`super::plan::text_hash`]).
pub fn point_json(point: &Point, run: &Run, base_hash: &str) -> serde_json::Value {
    let values: serde_json::Map<String, serde_json::Value> = point
        .values
        .iter()
        .map(|(n, v)| (n.clone(), toml_to_json(v)))
        .collect();
    serde_json::json!({
        "run": run.id,
        "stage": point.stage,
        "point": point.index,
        "repeat": run.repeat,
        "seed": run.seed,
        "parameters": values,
        "settings": point.patches.iter()
            .map(|(k, v)| serde_json::json!({ "path": k.text(), "value": toml_to_json(v) }))
            .collect::<Vec<_>>(),
        "base_case_hash": base_hash,
    })
}

/// What differs between a run's recorded `point.json` and the one the study now plans, in words
/// (`seed 10 -> 11`, `e = 0.5 -> 0.6`, `the base case's text`); empty when they agree.
pub fn differences(recorded: &serde_json::Value, planned: &serde_json::Value) -> Vec<String> {
    let mut out = Vec::new();
    let show = |v: &serde_json::Value| match v {
        serde_json::Value::Null => "none".to_string(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    for key in ["stage", "point", "repeat", "seed"] {
        if recorded[key] != planned[key] {
            out.push(format!(
                "{key} {} -> {}",
                show(&recorded[key]),
                show(&planned[key])
            ));
        }
    }
    let empty = serde_json::Map::new();
    let was = recorded["parameters"].as_object().unwrap_or(&empty);
    let now = planned["parameters"].as_object().unwrap_or(&empty);
    for (name, value) in now {
        match was.get(name) {
            Some(old) if old == value => {}
            Some(old) => out.push(format!("{name} = {} -> {}", show(old), show(value))),
            None => out.push(format!("{name} (new) = {}", show(value))),
        }
    }
    for name in was.keys().filter(|k| !now.contains_key(*k)) {
        out.push(format!("{name} (no longer swept)"));
    }
    if recorded["settings"] != planned["settings"] {
        let list = |v: &serde_json::Value| -> Vec<String> {
            v.as_array()
                .map(|a| {
                    a.iter()
                        .map(|s| format!("{} = {}", show(&s["path"]), show(&s["value"])))
                        .collect()
                })
                .unwrap_or_default()
        };
        let (was, now) = (list(&recorded["settings"]), list(&planned["settings"]));
        let gone: Vec<&String> = was.iter().filter(|s| !now.contains(s)).collect();
        let new: Vec<&String> = now.iter().filter(|s| !was.contains(s)).collect();
        if !gone.is_empty() || !new.is_empty() {
            out.push(format!(
                "settings: {} -> {}",
                if gone.is_empty() {
                    "(none)".to_string()
                } else {
                    gone.iter()
                        .map(|s| s.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                },
                if new.is_empty() {
                    "(none)".to_string()
                } else {
                    new.iter()
                        .map(|s| s.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                },
            ));
        } else {
            out.push("the order of the settings".into());
        }
    }
    if recorded["base_case_hash"] != planned["base_case_hash"] {
        out.push(match recorded["base_case_hash"].as_str() {
            Some(h) => format!(
                "the base case's text ({h} -> {})",
                show(&planned["base_case_hash"])
            ),
            None => "the base case (point.json has no base_case_hash: an older repose ran it)"
                .to_string(),
        });
    }
    if out.is_empty() && recorded != planned {
        out.push("point.json differs".into());
    }
    out
}

/// What a run's folder holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Found {
    /// No folder.
    Missing,
    /// Finished, for this plan: its summary.
    Finished(serde_json::Value),
    /// Finished, but for another plan: what differs.
    Changed(Vec<String>),
    /// A folder without a readable summary.json or point.json.
    Incomplete,
}

/// What the final folder `folder` of a run holds, against the `point.json` planned for it and
/// the input files as they are now (`inputs`): a run whose mesh or particle file changed since it
/// read it is not finished for this plan.
pub fn inspect(folder: &Path, planned: &serde_json::Value, inputs: &mut InputsNow) -> Found {
    if !folder.exists() {
        return Found::Missing;
    }
    match (
        read_json(&folder.join("summary.json")),
        read_json(&folder.join("point.json")),
    ) {
        (Some(summary), Some(recorded)) if &recorded == planned => {
            let changed = inputs.changed(&summary);
            if changed.is_empty() {
                Found::Finished(summary)
            } else {
                Found::Changed(changed)
            }
        }
        (Some(_), Some(recorded)) => Found::Changed(differences(&recorded, planned)),
        _ => Found::Incomplete,
    }
}

/// What the files a study's runs read (meshes, particle files, relative to the base case's
/// folder) hold now, each read once: against it, a finished run's `summary.json` (`inputs`, what
/// each held when the run read it) tells whether the run read the files a run would read now.
#[derive(Debug)]
pub struct InputsNow {
    dir: PathBuf,
    known: BTreeMap<PathBuf, Result<Fingerprint, String>>,
}

impl InputsNow {
    /// For the runs of `base`, with the files the base case read as it read them.
    pub fn new(base: &BaseCase) -> Self {
        let known = base
            .case
            .inputs
            .values()
            .map(|f| (f.path.clone(), Ok(f.fingerprint.clone())))
            .collect();
        InputsNow {
            dir: base.dir.clone(),
            known,
        }
    }

    /// The files `summary` (a finished run's) lists under `inputs` that hold something else
    /// now, in words naming each; empty when none changed (or the summary lists none).
    pub fn changed(&mut self, summary: &serde_json::Value) -> Vec<String> {
        let Some(listed) = summary["inputs"].as_object() else {
            return Vec::new();
        };
        let short = |f: &Fingerprint| {
            format!(
                "{} bytes, SHA-256 {}",
                f.bytes,
                f.sha256.get(..16).unwrap_or(&f.sha256)
            )
        };
        let mut out = Vec::new();
        for (name, recorded) in listed {
            let path = self.dir.join(name);
            let now = self.known.entry(path.clone()).or_insert_with(|| {
                Fingerprint::of_file(&path, MAX_INPUT_FILE_BYTES).map_err(|e| e.to_string())
            });
            let recorded = serde_json::from_value::<Fingerprint>(recorded.clone()).ok();
            match (recorded, now) {
                (Some(was), Ok(is)) if was == *is => {}
                (Some(was), Ok(is)) => out.push(format!(
                    "{name} ({}) changed since the run read it: {} then, {} now",
                    path.display(),
                    short(&was),
                    short(is)
                )),
                (None, _) => out.push(format!(
                    "{name}: its summary.json records it in a form this build does not read"
                )),
                (Some(_), Err(e)) => out.push(format!(
                    "{name} ({}), which the run read, cannot be read now: {e}",
                    path.display()
                )),
            }
        }
        out
    }
}

/// The result a run's summary gives.
pub(crate) fn result_of(
    run: &Run,
    summary: &serde_json::Value,
    response: &str,
    reused: bool,
) -> RunResult {
    let status_text = summary["status"].as_str().unwrap_or("").to_string();
    let value = json_number(summary, response);
    let status = if status_text.starts_with("unstable") {
        RunStatus::Unstable
    } else if value.is_some() && status_text.starts_with("completed") {
        RunStatus::Ok
    } else {
        RunStatus::NoResponse
    };
    let detail = if status == RunStatus::NoResponse && value.is_none() {
        // The experiment's own reason, when it gives one (a pile too flat to measure, a
        // container the pour left short of the rim): a user must tell a test set up too small
        // from a property of the material.
        match summary["experiment"]["measurement_error"].as_str() {
            Some(why) => format!("{status_text}; summary.json has no number at {response}: {why}"),
            None => format!("{status_text}; summary.json has no number at {response}"),
        }
    } else {
        status_text
    };
    RunResult {
        run: run.clone(),
        status,
        detail,
        response: if status == RunStatus::Ok { value } else { None },
        wall_time: summary["wall_time"].as_f64().unwrap_or(0.0),
        version: summary["version"].as_str().unwrap_or("").to_string(),
        reused,
    }
}

pub(crate) fn read_json(path: &Path) -> Option<serde_json::Value> {
    serde_json::from_str(&fs::read_to_string(path).ok()?).ok()
}

/// The runs found finished in `runs_dir` (by index into `runs`), after removing leftovers:
/// `.tmp-*` folders (when `remove_temporary`) and incomplete final folders. A finished run
/// planned otherwise now is refused (the study changed: exit 2), naming what differs, before
/// anything is deleted; with `opts.replace_stale` it is removed and run again instead.
pub(crate) fn finished(
    base: &BaseCase,
    runs: &[Run],
    points: &[Point],
    opts: &BatchOptions<'_>,
    remove_temporary: bool,
) -> Result<Vec<Option<RunResult>>> {
    let dir = &opts.runs_dir;
    confined::create_dir(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut inputs = InputsNow::new(base);
    let found: Vec<Found> = runs
        .iter()
        .map(|run| {
            inspect(
                &dir.join(&run.id),
                &point_json(&points[run.point], run, &base.hash),
                &mut inputs,
            )
        })
        .collect();
    if !opts.replace_stale {
        let changed: Vec<String> = runs
            .iter()
            .zip(&found)
            .filter_map(|(run, f)| match f {
                Found::Changed(d) => Some(format!("{}: {}", run.id, d.join(", "))),
                _ => None,
            })
            .collect();
        if !changed.is_empty() {
            let shown = changed.len().min(5);
            let mut list = changed[..shown].join("; ");
            if changed.len() > shown {
                list += &format!("; and {} more", changed.len() - shown);
            }
            return Err(StudyErrors::from(
                StudyError::new(
                    opts.label,
                    "",
                    format!(
                        "{} holds {} finished run(s) of a study planned otherwise: {list}",
                        dir.display(),
                        changed.len()
                    ),
                )
                .with_hint(format!(
                    "nothing was deleted; use another --out folder, or delete {} to run the \
                     study afresh",
                    dir.parent().unwrap_or(dir).display()
                )),
            )
            .into());
        }
    }
    if remove_temporary {
        // Leftovers of an interrupted study: a run of this batch with a complete checkpoint is
        // kept to resume from it; anything else goes.
        for entry in
            confined::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?
        {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let Some(id) = name.strip_prefix(".tmp-") else {
                continue;
            };
            let resumable = runs
                .iter()
                .zip(&found)
                .any(|(r, f)| r.id == id && *f == Found::Missing)
                && crate::checkpoint::newest_valid(&entry.path()).is_some();
            if !resumable {
                confined::remove_dir_all(entry.path())
                    .with_context(|| format!("removing {}", entry.path().display()))?;
            }
        }
    }
    let mut done = Vec::with_capacity(runs.len());
    for (run, f) in runs.iter().zip(found) {
        match f {
            Found::Missing => done.push(None),
            Found::Finished(summary) => {
                done.push(Some(result_of(run, &summary, opts.response, true)))
            }
            Found::Changed(_) | Found::Incomplete => {
                // Incomplete, or stale where that is allowed: run it again.
                let folder = dir.join(&run.id);
                confined::remove_dir_all(&folder)
                    .with_context(|| format!("removing {}", folder.display()))?;
                done.push(None);
            }
        }
    }
    Ok(done)
}

/// Runs every run of `runs` that is not finished yet, `opts.jobs` at a time on this machine;
/// `on_result` is called (under a lock) after each run with every result so far. Returns the
/// results in the order of `runs`. (`super::batch::run_batch` sends a Slurm batch to the Slurm
/// runner instead.)
pub fn run_local(
    base: &BaseCase,
    points: &[Point],
    runs: &[Run],
    opts: &BatchOptions<'_>,
    on_result: &(dyn Fn(&[Option<RunResult>]) + Sync),
) -> Result<Vec<RunResult>> {
    let results = finished(base, runs, points, opts, true)?;
    let todo: Vec<usize> = (0..runs.len()).filter(|&i| results[i].is_none()).collect();
    let total = todo.len();
    let results = Mutex::new(results);
    let progress = BatchProgress::new(opts.progress, total, opts.response);
    let reused = runs.len() - total;
    let threads = threads_per_run(opts.jobs, total);
    if progress.lines && total > 0 {
        eprintln!(
            "{} run(s) to do, {} already finished, {} at a time, {} thread(s) each",
            total,
            reused,
            opts.jobs.min(total),
            threads
        );
    }
    let next = AtomicUsize::new(0);
    let running = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    // The same words as a Slurm study's bar: runs waiting for a free job slot are queued.
    let message = |bar: &ProgressBar| {
        let (r, d) = (running.load(Ordering::SeqCst), done.load(Ordering::SeqCst));
        bar.set_message(counts(
            total.saturating_sub(r + d),
            &[],
            r,
            failed.load(Ordering::SeqCst),
        ));
    };
    let bar = &progress.bar;
    message(bar);
    let stopped = AtomicUsize::new(0);
    let worker = || {
        loop {
            if opts.signal().is_some() {
                break;
            }
            let k = next.fetch_add(1, Ordering::SeqCst);
            let Some(&i) = todo.get(k) else { break };
            running.fetch_add(1, Ordering::SeqCst);
            message(bar);
            let result = run_one(base, &points[runs[i].point], &runs[i], opts, threads);
            running.fetch_sub(1, Ordering::SeqCst);
            let Some(result) = result else {
                // Stopped by the signal with a checkpoint: not a result, not a failure.
                stopped.fetch_add(1, Ordering::SeqCst);
                continue;
            };
            if result.status != RunStatus::Ok {
                failed.fetch_add(1, Ordering::SeqCst);
            }
            let n = done.fetch_add(1, Ordering::SeqCst) + 1;
            if progress.lines {
                let eta = progress.elapsed() / n as f64 * (total - n) as f64;
                eprintln!(
                    "[{n}/{total}] {} {}{} in {:.1} s; ETA {}",
                    result.run.id,
                    result.status.word(),
                    progress.response_words(result.response),
                    result.wall_time,
                    super::plan::duration_words(eta)
                );
            }
            let mut all = results.lock().unwrap_or_else(|e| e.into_inner());
            all[i] = Some(result);
            on_result(&all);
            drop(all);
            bar.inc(1);
            message(bar);
        }
    };
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.clamp(1, total.max(1)) {
            s.spawn(worker);
        }
    });
    bar.finish_and_clear();
    let results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    if let Some(signal) = opts.signal() {
        return Err(Interrupted {
            signal,
            in_flight: stopped.load(Ordering::SeqCst),
            on_cluster: 0,
            finished: results.iter().filter(|r| r.is_some()).count(),
            of: runs.len(),
        }
        .into());
    }
    Ok(results
        .into_iter()
        .zip(runs)
        .map(|(r, run)| {
            r.unwrap_or_else(|| RunResult {
                run: run.clone(),
                status: RunStatus::Failed,
                detail: "not run".into(),
                response: None,
                wall_time: 0.0,
                version: String::new(),
                reused: false,
            })
        })
        .collect())
}

/// Runs one run into its temporary folder and renames it once complete; `None` when a signal
/// stopped it (its checkpoint kept in the temporary folder for the next start).
fn run_one(
    base: &BaseCase,
    point: &Point,
    run: &Run,
    opts: &BatchOptions<'_>,
    threads: usize,
) -> Option<RunResult> {
    let started = Instant::now();
    let fail = |detail: String| {
        Some(RunResult {
            run: run.clone(),
            status: RunStatus::Failed,
            detail,
            response: None,
            wall_time: started.elapsed().as_secs_f64(),
            version: crate::VERSION.to_string(),
            reused: false,
        })
    };
    let case = match base.build(point, run.seed, &run.id, opts.label, "run") {
        Ok((case, _)) => case,
        Err(e) => return fail(format!("the case cannot run: {e}")),
    };
    let tmp = opts.runs_dir.join(format!(".tmp-{}", run.id));
    let final_dir = opts.runs_dir.join(&run.id);
    // An interrupted run (its temporary folder kept by `finished`) continues from its newest
    // complete checkpoint; the result is the same bits as a run from zero.
    let resume = crate::checkpoint::newest_valid(&tmp).is_some();
    if let Err(e) = confined::no_link(&tmp) {
        return fail(e.to_string());
    }
    if !resume {
        let _ = confined::remove_dir_all(&tmp);
    }
    let attempt = |case: repose_case::Case, resume: bool| {
        let run_opts = RunOptions {
            out_dir: tmp.clone(),
            threads,
            progress: false,
            export_geometry: false,
            resume,
            interrupt: opts.interrupt.clone(),
            ..RunOptions::default()
        };
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(case, &run_opts)))
    };
    let mut outcome = attempt(case.clone(), resume);
    if resume
        && let Ok(Err(e)) = &outcome
        && e.downcast_ref::<crate::run::ResumeRefused>().is_some()
    {
        // The checkpoint is of another case or build (the study changed): run from zero.
        let _ = confined::remove_dir_all(&tmp);
        outcome = attempt(case, false);
    }
    let outcome = match outcome {
        // Stopped by SIGINT/SIGTERM: its checkpoint stays in `tmp` for the next start.
        Ok(Ok(outcome)) if outcome.interrupted.is_some() => return None,
        Ok(Ok(outcome)) => outcome,
        Ok(Err(e)) => return fail(format!("{e:#}")),
        Err(_) => return fail("the run panicked (a bug: please report it)".into()),
    };
    let summary = match serde_json::to_value(&outcome.summary) {
        Ok(s) => s,
        Err(e) => return fail(format!("encoding the summary: {e}")),
    };
    if let Err(e) = write_json_atomic(tmp.join("point.json"), &point_json(point, run, &base.hash)) {
        return fail(format!("writing point.json: {e}"));
    }
    if let Err(e) = confined::rename(&tmp, &final_dir) {
        return fail(format!(
            "renaming {} to {}: {e}",
            tmp.display(),
            final_dir.display()
        ));
    }
    Some(result_of(run, &summary, opts.response, false))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A finished run is recognised by comparing its `point.json` with the plan, so every f64 in it
    /// must read back exactly: a calibration estimate such as 0.011730673367950546 read back one
    /// ulp off made every resume rerun (and delete) the confirmation and validation runs. serde_json
    /// parses exactly only with its `float_roundtrip` feature.
    #[test]
    fn floats_in_point_json_read_back_exactly() {
        let mut x = 0.011730673367950546f64;
        for _ in 0..10_000 {
            let text = serde_json::to_string(&serde_json::json!({ "v": x })).unwrap();
            let back: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(back["v"].as_f64(), Some(x), "{text}");
            x = x * 1.000_173 + 1.3e-7;
        }
    }

    #[test]
    fn finds_numbers_by_path() {
        let v = serde_json::json!({
            "angle_of_repose_deg": 23.5,
            "kinetic_energy": 1e-3,
            "walls": [{ "force": [0.0, 0.0, 2.5] }],
            "experiment": { "methods": { "surface_fit": { "angle_deg": 22.0 } } },
            "missing": null,
            "frames": [[0.5, 31.0], [1.0, 33.5]],
        });
        assert_eq!(json_number(&v, "angle_of_repose_deg"), Some(23.5));
        // An array of arrays (the drum's frames): one index after the other.
        assert_eq!(json_number(&v, "frames[1][1]"), Some(33.5));
        assert_eq!(json_number(&v, "frames[1]x"), None);
        assert_eq!(json_number(&v, "frames[1"), None);
        assert_eq!(json_number(&v, "walls[0].force[2]"), Some(2.5));
        assert_eq!(
            json_number(&v, "experiment.methods.surface_fit.angle_deg"),
            Some(22.0)
        );
        assert_eq!(json_number(&v, "missing"), None);
        assert_eq!(json_number(&v, "nothing.here"), None);
    }

    #[test]
    fn classifies_runs_by_their_summary() {
        let run = Run {
            id: "p000-r00".into(),
            point: 0,
            repeat: 0,
            seed: 1,
        };
        let ok = serde_json::json!({"status": "completed", "angle_of_repose_deg": 24.0, "wall_time": 3.0});
        let r = result_of(&run, &ok, "angle_of_repose_deg", false);
        assert_eq!((r.status, r.response), (RunStatus::Ok, Some(24.0)));
        let limit = serde_json::json!({"status": "completed (the settle phase ended on its time limit, not at rest)", "angle_of_repose_deg": 24.0});
        assert_eq!(
            result_of(&run, &limit, "angle_of_repose_deg", false).status,
            RunStatus::Ok
        );
        let none = serde_json::json!({"status": "pile reached the funnel outlet", "angle_of_repose_deg": null});
        let r = result_of(&run, &none, "angle_of_repose_deg", false);
        assert_eq!((r.status, r.response), (RunStatus::NoResponse, None));
        let unstable = serde_json::json!({"status": "unstable: NaN", "kinetic_energy": 1.0});
        assert_eq!(
            result_of(&run, &unstable, "kinetic_energy", false).status,
            RunStatus::Unstable
        );
        // The experiment's reason for giving no value reaches the run's detail.
        let short = serde_json::json!({"status": "completed", "bulk_density": null, "experiment": {
            "bulk_density": null,
            "measurement_error": "the bed does not reach the rim: pour more particles (count)"}});
        let r = result_of(&run, &short, "bulk_density", false);
        assert_eq!(r.status, RunStatus::NoResponse);
        assert!(
            r.detail.ends_with("no number at bulk_density: the bed does not reach the rim: pour more particles (count)"),
            "{}",
            r.detail
        );
    }

    /// A lab test the run's duration cut short is a run without a response, even for a number
    /// its summary still holds (a phase's end, a measurement over its window).
    #[test]
    fn a_run_whose_protocol_the_duration_cut_short_has_no_response() {
        let run = Run {
            id: "p000-r00".into(),
            point: 0,
            repeat: 0,
            seed: 1,
        };
        let status = repose_lab::experiment::phases::unfinished("shock 2 of 3", "bulk density");
        let cut = serde_json::json!({"status": status, "bulk_density": null,
            "measurements": {"top": 0.04}, "experiment": {"status": status, "bulk_density": null,
            "unfinished_phase": "shock 2 of 3", "measurement_error": status}});
        for response in ["bulk_density", "measurements.top"] {
            let r = result_of(&run, &cut, response, false);
            assert_eq!(
                (r.status, r.response),
                (RunStatus::NoResponse, None),
                "{response}"
            );
            assert!(
                r.detail
                    .starts_with("unfinished: the run's duration came in the shock 2 of 3 phase"),
                "{}",
                r.detail
            );
        }
    }
}
