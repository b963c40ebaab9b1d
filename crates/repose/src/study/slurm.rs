//! Running a batch of a study's runs on a Slurm cluster (`--scheduler slurm`): the batch is one
//! `sbatch --array` job whose task `i` is `repose run` on run `i`'s patched case, into the run's
//! temporary folder, with `--threads` equal to the CPUs per task. The study process follows the
//! tasks with `squeue` (and `scontrol show job` for those that ended, `sacct` where accounting
//! exists), collects each finished run as a local study does (adds `point.json`, renames
//! `runs/.tmp-ID/` to `runs/ID/`), and resubmits failed tasks (with `--resume` when the run's
//! folder has a checkpoint) up to a set number of times.
//!
//! Everything the study process knows about its jobs is in `OUT/slurm/`: `jobs.json` (every
//! submission: its job name, job id, runs, attempt), the job scripts, the patched cases
//! (`cases/`), the tasks' logs (`logs/JOBID_TASK.out`). A submission is recorded before
//! `sbatch` is called and its job id right after, so a study process that is stopped and started
//! again re-attaches to its jobs, and a job whose id was never recorded is found again by its
//! name: a run that is queued, running or finished is never submitted twice.
//!
//! The study folder must be on storage that every node sees at the same path. Each task checks
//! this first: it must find `OUT/slurm/shared-check` holding the token the study process wrote;
//! a node that does not see it fails the task loudly (exit 97, with the node's name in the log).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::fs;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use anyhow::{Context, Result, anyhow};
use repose_case::confined;

use super::file::{StudyError, StudyErrors};
use super::plan::{BaseCase, Point, Run};
use super::progress::{BatchProgress, counts};
use super::runner::{
    BatchOptions, RunResult, RunStatus, finished, point_json, read_json, result_of,
};
use crate::output::write_json_atomic;

pub use super::scheduler::{Scheduler, SlurmOptions, control_character, control_words};

/// Exit code of a task whose node does not see the study folder.
pub const EXIT_NOT_SHARED: i32 = 97;

/// The study folder `OUT` and the Slurm folder of a batch whose runs are in `runs_dir`: for
/// `OUT/runs` (sweeps, calibrations) it is `OUT/slurm`; for runs in a folder below `OUT/runs`
/// (`OUT/runs/t0`, the runs of one target of a Bayesian calibration) it is `OUT/slurm/t0`, so
/// that batches whose run ids repeat keep their records apart.
pub fn folders_of(runs_dir: &Path) -> (PathBuf, PathBuf) {
    let named_runs = runs_dir
        .ancestors()
        .find(|a| a.file_name().is_some_and(|n| n == "runs"));
    match named_runs {
        Some(runs) => {
            let root = runs
                .parent()
                .unwrap_or_else(|| Path::new("."))
                .to_path_buf();
            let below = runs_dir.strip_prefix(runs).unwrap_or(Path::new(""));
            let state = if below.as_os_str().is_empty() {
                root.join("slurm")
            } else {
                root.join("slurm").join(below)
            };
            (root, state)
        }
        None => {
            let root = runs_dir
                .parent()
                .unwrap_or_else(|| Path::new("."))
                .to_path_buf();
            let name = runs_dir
                .file_name()
                .map_or("runs".into(), |n| n.to_string_lossy().into_owned());
            (root.clone(), root.join("slurm").join(name))
        }
    }
}

/// Every Slurm folder of the study in `out_dir` that records submissions: `OUT/slurm` and the
/// folders below it.
pub fn state_dirs(out_dir: &Path) -> Vec<PathBuf> {
    let top = out_dir.join("slurm");
    let mut dirs = Vec::new();
    if top.join("jobs.json").exists() {
        dirs.push(top.clone());
    }
    if let Ok(entries) = fs::read_dir(&top) {
        let mut below: Vec<PathBuf> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.join("jobs.json").exists())
            .collect();
        below.sort();
        dirs.extend(below);
    }
    dirs
}

/// Every submission recorded for the study in `out_dir`, in all its Slurm folders.
fn all_submissions(out_dir: &Path) -> Result<Vec<Submission>> {
    let mut all = Vec::new();
    for d in state_dirs(out_dir) {
        all.extend(read_submissions(&d)?);
    }
    Ok(all)
}

/// One `sbatch` submission, as recorded in `jobs.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct Submission {
    /// The job name, unique to this submission (`repose-TOKEN-N`).
    pub name: String,
    /// The array job's id, once `sbatch` answered.
    pub job_id: Option<String>,
    /// The job script.
    pub script: String,
    /// Run ids, by array index.
    pub runs: Vec<String>,
    /// Whether each task resumes from its checkpoint.
    pub resume: Vec<bool>,
    /// When it was submitted.
    pub submitted: String,
}

impl Submission {
    fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "name": self.name,
            "job_id": self.job_id,
            "script": self.script,
            "runs": self.runs,
            "resume": self.resume,
            "submitted": self.submitted,
        })
    }

    fn from_json(v: &serde_json::Value) -> Option<Submission> {
        let strings = |v: &serde_json::Value| -> Option<Vec<String>> {
            v.as_array()?
                .iter()
                .map(|s| s.as_str().map(str::to_string))
                .collect()
        };
        let runs = strings(&v["runs"])?;
        let resume = v["resume"]
            .as_array()
            .map(|a| a.iter().map(|b| b.as_bool().unwrap_or(false)).collect())
            .unwrap_or_else(|| vec![false; runs.len()]);
        Some(Submission {
            name: v["name"].as_str()?.to_string(),
            job_id: v["job_id"].as_str().map(str::to_string),
            script: v["script"].as_str().unwrap_or("").to_string(),
            runs,
            resume,
            submitted: v["submitted"].as_str().unwrap_or("").to_string(),
        })
    }

    /// `JOBID_INDEX` of the task running `run`, if it has an id.
    fn task_of(&self, run: &str) -> Option<String> {
        let i = self.runs.iter().position(|r| r == run)?;
        Some(format!("{}_{i}", self.job_id.as_ref()?))
    }
}

/// Every submission recorded in `OUT/slurm/jobs.json` (none when there is no file).
pub fn read_submissions(state: &Path) -> Result<Vec<Submission>> {
    let path = state.join("jobs.json");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let v = read_json(&path).ok_or_else(|| anyhow!("{} cannot be read", path.display()))?;
    v["submissions"]
        .as_array()
        .ok_or_else(|| anyhow!("{} has no submissions list", path.display()))?
        .iter()
        .map(|s| {
            Submission::from_json(s)
                .ok_or_else(|| anyhow!("{} has a malformed submission: {s}", path.display()))
        })
        .collect()
}

fn write_submissions(state: &Path, subs: &[Submission]) -> Result<()> {
    let v = serde_json::json!({
        "note": "the Slurm jobs of this study, written by repose; do not edit",
        "submissions": subs.iter().map(Submission::to_json).collect::<Vec<_>>(),
    });
    write_json_atomic(state.join("jobs.json"), &v)
        .with_context(|| format!("writing {}", state.join("jobs.json").display()))
}

/// [`control_words`] as a study's error at `key` of file `label`.
pub fn check_script_value(label: &str, key: &str, value: &str) -> Result<(), StudyError> {
    match control_words(value) {
        None => Ok(()),
        Some(words) => Err(StudyError::new(label, key, words).with_hint(
            "remove the line break or control character: it would end the job script's line and \
             run what follows it as a command",
        )),
    }
}

/// A word of a shell command, quoted for bash.
fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+%@".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// Runs a Slurm client command; its standard output, or what went wrong.
fn slurm_command(program: &str, args: &[String]) -> Result<String> {
    let out = Command::new(program).args(args).output().map_err(|e| {
        anyhow!(
            "cannot run {program}: {e}; --scheduler slurm needs Slurm's client commands \
             (sbatch, squeue, scontrol, scancel) on this machine's PATH, on a node that can submit"
        )
    })?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    } else {
        Err(anyhow!(
            "{program} {} failed ({}): {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// A task's state as Slurm reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskState {
    /// `PENDING`, `RUNNING`, `COMPLETED`, `FAILED`, `TIMEOUT`, ...
    pub state: String,
    /// `EXIT:SIGNAL`, for an ended task.
    pub exit_code: Option<String>,
    /// Its log, when Slurm says.
    pub log: Option<String>,
    /// Its node, when Slurm says.
    pub node: Option<String>,
    /// Why it waits, for a pending task (`Resources`, `Priority`, `JobArrayTaskLimit`, ...).
    pub reason: Option<String>,
}

impl TaskState {
    fn active(&self) -> bool {
        matches!(
            self.state.as_str(),
            "PENDING"
                | "RUNNING"
                | "CONFIGURING"
                | "COMPLETING"
                | "REQUEUED"
                | "REQUEUE_HOLD"
                | "REQUEUE_FED"
                | "RESIZING"
                | "SUSPENDED"
                | "STOPPED"
                | "SIGNALING"
                | "STAGE_OUT"
        )
    }
}

/// The states of the tasks of `job_ids` still in the queue, by `JOBID_INDEX` (one `squeue`).
fn queue_states(job_ids: &[String]) -> Result<BTreeMap<String, TaskState>> {
    let mut out = BTreeMap::new();
    if job_ids.is_empty() {
        return Ok(out);
    }
    let text = slurm_command(
        "squeue",
        &[
            "-h".into(),
            "-r".into(),
            "-j".into(),
            job_ids.join(","),
            "-o".into(),
            "%i|%T|%N|%r".into(),
        ],
    )
    .or_else(|e| {
        // squeue refuses a list in which every job has left the queue.
        if e.to_string().contains("Invalid job id") {
            Ok(String::new())
        } else {
            Err(e)
        }
    })?;
    for line in text.lines() {
        let mut f = line.split('|');
        if let (Some(id), Some(state)) = (f.next(), f.next()) {
            let node = f.next().map(str::trim).filter(|n| !n.is_empty());
            let reason = f
                .next()
                .map(str::trim)
                .filter(|r| !r.is_empty() && *r != "None");
            out.insert(
                id.trim().to_string(),
                TaskState {
                    state: state.trim().to_string(),
                    exit_code: None,
                    log: None,
                    node: node.map(str::to_string),
                    reason: reason.map(str::to_string),
                },
            );
        }
    }
    Ok(out)
}

/// The states of every task of `job_id` that Slurm still knows (`scontrol show job`), and,
/// where accounting exists, of those it no longer shows (`sacct`).
fn ended_states(job_id: &str) -> BTreeMap<String, TaskState> {
    let mut out = BTreeMap::new();
    if let Ok(text) = slurm_command(
        "scontrol",
        &["show".into(), "job".into(), "-o".into(), job_id.into()],
    ) {
        for line in text.lines() {
            let field = |key: &str| {
                line.split_whitespace()
                    .find_map(|w| w.strip_prefix(&format!("{key}=")))
                    .map(str::to_string)
            };
            let (Some(array), Some(task), Some(state)) =
                (field("ArrayJobId"), field("ArrayTaskId"), field("JobState"))
            else {
                continue;
            };
            if task.parse::<usize>().is_err() {
                continue; // a pending remainder such as 5-7%2
            }
            out.insert(
                format!("{array}_{task}"),
                TaskState {
                    state,
                    exit_code: field("ExitCode"),
                    log: field("StdOut"),
                    node: field("NodeList").filter(|n| n != "(null)"),
                    reason: field("Reason").filter(|r| r != "None"),
                },
            );
        }
    }
    if out.is_empty()
        && let Ok(text) = slurm_command(
            "sacct",
            &[
                "-n".into(),
                "-P".into(),
                "-X".into(),
                "-j".into(),
                job_id.into(),
                "--format=JobID,State,ExitCode,NodeList".into(),
            ],
        )
    {
        for line in text.lines() {
            let f: Vec<&str> = line.split('|').collect();
            if f.len() >= 3 && f[0].contains('_') && !f[0].contains('[') {
                out.insert(
                    f[0].to_string(),
                    TaskState {
                        state: f[1].split_whitespace().next().unwrap_or("").to_string(),
                        exit_code: Some(f[2].to_string()),
                        log: None,
                        node: f.get(3).map(|s| s.to_string()),
                        reason: None,
                    },
                );
            }
        }
    }
    out
}

/// The most tasks one array job may have: Slurm's `MaxArraySize` (the largest index is one
/// less), 1001 by default.
fn max_array_size() -> usize {
    slurm_command("scontrol", &["show".into(), "config".into()])
        .ok()
        .and_then(|text| {
            text.lines().find_map(|l| {
                let (k, v) = l.split_once('=')?;
                (k.trim() == "MaxArraySize").then(|| v.trim().parse::<usize>().ok())?
            })
        })
        .filter(|&n| n > 0)
        .unwrap_or(1001)
}

/// Whether a run's summary says it ran to an end (not a run still going or interrupted).
fn summary_is_final(summary: &serde_json::Value) -> bool {
    let status = summary["status"].as_str().unwrap_or("");
    !status.is_empty() && !status.starts_with("running") && !status.starts_with("interrupted")
}

/// Whether a run's folder holds a complete checkpoint to resume from.
fn has_checkpoint(folder: &Path) -> bool {
    crate::checkpoint::newest_valid(folder).is_some()
}

/// A token for the shared-folder check and the job names: unique enough per study process.
fn token() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    format!("{:x}{:x}", std::process::id(), nanos & 0xffff_ffff_ffff)
}

/// What a batch needs to write job scripts.
struct Batch<'a> {
    base: &'a BaseCase,
    points: &'a [Point],
    runs: &'a [Run],
    opts: &'a BatchOptions<'a>,
    slurm: &'a SlurmOptions,
    /// The study folder (absolute).
    root: PathBuf,
    /// The runs' folder (absolute).
    runs_dir: PathBuf,
    /// The batch's Slurm folder (absolute).
    state: PathBuf,
    /// The base case's folder (absolute): relative paths in the cases are read from there.
    base_dir: PathBuf,
    /// The repose binary the tasks run.
    exe: PathBuf,
    token: String,
}

impl Batch<'_> {
    fn run_index(&self, id: &str) -> Option<usize> {
        self.runs.iter().position(|r| r.id == id)
    }

    fn tmp(&self, id: &str) -> PathBuf {
        self.runs_dir.join(format!(".tmp-{id}"))
    }

    fn case_file(&self, id: &str) -> PathBuf {
        self.state
            .join("cases")
            .join(format!("{}-{id}.toml", self.base.name))
    }

    /// Every value of this batch that goes into its job scripts, with what it is (for the
    /// message that refuses it).
    fn script_values(&self) -> Vec<(String, String)> {
        let s = self.slurm;
        let mut v = vec![
            (
                "the study folder (--out)".to_string(),
                self.root.display().to_string(),
            ),
            (
                "the runs folder".to_string(),
                self.runs_dir.display().to_string(),
            ),
            (
                "the Slurm folder".to_string(),
                self.state.display().to_string(),
            ),
            (
                "the base case's folder (its path)".to_string(),
                self.base_dir.display().to_string(),
            ),
            (
                "the base case's file name (its path)".to_string(),
                self.base.name.clone(),
            ),
            (
                "the path of the repose binary".to_string(),
                self.exe.display().to_string(),
            ),
        ];
        let options = [
            ("slurm.partition (or --partition)", &s.partition),
            ("slurm.time_limit (or --time-limit)", &s.time_limit),
            ("slurm.memory (or --memory)", &s.memory),
        ];
        for (key, value) in options {
            if let Some(value) = value {
                v.push((key.to_string(), value.clone()));
            }
        }
        for (i, a) in s.sbatch_args.iter().enumerate() {
            v.push((
                format!("slurm.sbatch_args[{i}] (or --sbatch-arg)"),
                a.clone(),
            ));
        }
        v.extend(
            self.runs
                .iter()
                .map(|r| ("a run id".to_string(), r.id.clone())),
        );
        v
    }

    /// Refuses the batch when a value that goes into its job scripts holds a control character
    /// (before any file of the batch is written).
    fn check_script_values(&self) -> Result<(), StudyErrors> {
        let errors: Vec<StudyError> = self
            .script_values()
            .iter()
            .filter_map(|(key, value)| check_script_value(self.opts.label, key, value).err())
            .collect();
        if errors.is_empty() {
            Ok(())
        } else {
            Err(StudyErrors { errors })
        }
    }

    /// The job script of a submission of `ids` (task i runs `ids[i]`). Every value in it is
    /// checked to be one line ([`Self::check_script_values`]) and quoted for bash (sbatch reads
    /// the quotes of `#SBATCH` lines as bash does); no free text (a study's or a target's name)
    /// is written into it, not even into a comment.
    fn script(&self, name: &str, ids: &[String], resume: &[bool]) -> Result<String, StudyErrors> {
        self.check_script_values()?;
        for id in ids.iter().chain(std::iter::once(&name.to_string())) {
            check_script_value(self.opts.label, "a job's name or run id", id)?;
        }
        let s = self.slurm;
        let runs = self.runs_dir.display().to_string();
        let state = self.state.display().to_string();
        let mut t = String::new();
        let _ = writeln!(t, "#!/bin/bash");
        let _ = writeln!(
            t,
            "# repose {}: runs of the study in {} (written by repose; resubmitting it by hand \
             is safe only while the study process is not running)",
            crate::VERSION,
            quote(&self.root.display().to_string())
        );
        let _ = writeln!(t, "#SBATCH --job-name={}", quote(name));
        let throttle = s.max_running.map_or(String::new(), |m| format!("%{m}"));
        let _ = writeln!(t, "#SBATCH --array=0-{}{throttle}", ids.len() - 1);
        let _ = writeln!(t, "#SBATCH --ntasks=1");
        let _ = writeln!(t, "#SBATCH --cpus-per-task={}", s.cpus_per_run);
        if let Some(p) = &s.partition {
            let _ = writeln!(t, "#SBATCH --partition={}", quote(p));
        }
        if let Some(tl) = &s.time_limit {
            let _ = writeln!(t, "#SBATCH --time={}", quote(tl));
        }
        if let Some(m) = &s.memory {
            let _ = writeln!(t, "#SBATCH --mem={}", quote(m));
        }
        let _ = writeln!(
            t,
            "#SBATCH --output={}",
            quote(&format!("{}/logs/%A_%a.out", self.state.display()))
        );
        for a in &s.sbatch_args {
            let _ = writeln!(t, "#SBATCH {}", quote(a));
        }
        let _ = writeln!(t, "set -u");
        let _ = writeln!(t, "study={}", quote(&self.root.display().to_string()));
        let _ = writeln!(t, "runs={}", quote(&runs));
        let _ = writeln!(t, "slurm={}", quote(&state));
        let _ = writeln!(
            t,
            "# The study folder must be on storage this node shares with the study process."
        );
        let _ = writeln!(
            t,
            "if [ \"$(cat \"$slurm/shared-check\" 2>/dev/null)\" != {} ]; then",
            quote(&self.token)
        );
        let _ = writeln!(
            t,
            "  echo \"repose: error: node $(hostname) does not see the study folder $study \
             ($slurm/shared-check is missing or not this study's): put the study folder \
             on storage every node shares\" >&2"
        );
        let _ = writeln!(t, "  exit {EXIT_NOT_SHARED}");
        let _ = writeln!(t, "fi");
        let _ = writeln!(
            t,
            "ids=({})",
            ids.iter().map(|i| quote(i)).collect::<Vec<_>>().join(" ")
        );
        let _ = writeln!(
            t,
            "resume=({})",
            resume
                .iter()
                .map(|&r| if r { "--resume" } else { "''" })
                .collect::<Vec<_>>()
                .join(" ")
        );
        let _ = writeln!(t, "id=${{ids[$SLURM_ARRAY_TASK_ID]}}");
        let _ = writeln!(
            t,
            "echo \"repose: run $id, task ${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}} on $(hostname)\""
        );
        let _ = writeln!(
            t,
            "exec {} run \"$slurm/cases/\"{}\"-$id.toml\" --base-dir {} --out \"$runs/.tmp-$id\" --threads {} --quiet ${{resume[$SLURM_ARRAY_TASK_ID]}}",
            quote(&self.exe.display().to_string()),
            quote(&self.base.name),
            quote(&self.base_dir.display().to_string()),
            s.cpus_per_run
        );
        Ok(t)
    }

    /// Prepares `ids` (their cases, their folders) and submits them as one array job; records
    /// the submission before and after `sbatch`.
    fn submit(&self, subs: &mut Vec<Submission>, ids: &[String]) -> Result<(), StudyErrorsOr> {
        let resume: Vec<bool> = ids.iter().map(|id| has_checkpoint(&self.tmp(id))).collect();
        for (id, &r) in ids.iter().zip(&resume) {
            let i = self.run_index(id).expect("a run of this batch");
            let run = &self.runs[i];
            let point = &self.points[run.point];
            let text = self
                .base
                .patched(point, run.seed)
                .map_err(|e| anyhow!("{}: {e}", run.id))?;
            let case = self.case_file(id);
            confined::write(&case, text).with_context(|| format!("writing {}", case.display()))?;
            let tmp = self.tmp(id);
            if !r {
                let _ = confined::remove_dir_all(&tmp);
            }
            confined::create_dir(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        }
        let n = subs.len();
        let name = format!("repose-{}-{n}", self.token);
        let script_path = self.state.join(format!("job-{n:03}.sh"));
        let script = self
            .script(&name, ids, &resume)
            .map_err(StudyErrorsOr::Bad)?;
        confined::write(&script_path, script)
            .with_context(|| format!("writing {}", script_path.display()))?;
        subs.push(Submission {
            name: name.clone(),
            job_id: None,
            script: script_path.display().to_string(),
            runs: ids.to_vec(),
            resume,
            submitted: super::report::utc_now(),
        });
        write_submissions(&self.state, subs)?;
        let answer = match Command::new("sbatch")
            .arg("--parsable")
            .arg(&script_path)
            .output()
        {
            Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).into_owned(),
            refused => {
                // Never submitted: no record of it, so it does not count as an attempt.
                subs.pop();
                write_submissions(&self.state, subs)?;
                return Err(match refused {
                    Err(e) => anyhow!(
                        "cannot run sbatch: {e}; --scheduler slurm needs Slurm's client commands \
                         (sbatch, squeue, scontrol, scancel) on this machine's PATH, on a node \
                         that can submit jobs"
                    )
                    .into(),
                    Ok(o) => StudyErrorsOr::Bad(StudyErrors::from(
                        StudyError::new(
                            self.opts.label,
                            "slurm",
                            format!(
                                "Slurm refused the job ({}): {}",
                                o.status,
                                String::from_utf8_lossy(&o.stderr).trim()
                            ),
                        )
                        .with_hint(format!(
                            "check the partition, time limit, memory and sbatch arguments; the \
                             job script is {}",
                            script_path.display()
                        )),
                    )),
                });
            }
        };
        // `--parsable` answers `ID` or `ID;CLUSTER`.
        let id = answer.trim().split(';').next().unwrap_or("").to_string();
        if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
            return Err(anyhow!("sbatch answered '{}', not a job id", answer.trim()).into());
        }
        subs.last_mut().expect("just pushed").job_id = Some(id.clone());
        write_submissions(&self.state, subs)?;
        if self.opts.progress && !std::io::stderr().is_terminal() {
            eprintln!(
                "submitted Slurm job {id}: {} task(s), runs {}{}",
                ids.len(),
                ids.first().map_or("", String::as_str),
                if ids.len() > 1 {
                    format!(" to {}", ids[ids.len() - 1])
                } else {
                    String::new()
                }
            );
        }
        Ok(())
    }
}

/// An error that is bad input (exit 2) or anything else.
enum StudyErrorsOr {
    Bad(StudyErrors),
    Other(anyhow::Error),
}

impl From<anyhow::Error> for StudyErrorsOr {
    fn from(e: anyhow::Error) -> Self {
        StudyErrorsOr::Other(e)
    }
}

impl From<StudyErrorsOr> for anyhow::Error {
    fn from(e: StudyErrorsOr) -> Self {
        match e {
            StudyErrorsOr::Bad(b) => b.into(),
            StudyErrorsOr::Other(o) => o,
        }
    }
}

/// Where each run of this study's Slurm jobs is, by run id, in words (for `--dry-run`): queued,
/// running on a node, or ended with its state.
pub fn locate(out_dir: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let Ok(subs) = all_submissions(out_dir) else {
        return out;
    };
    let ids: Vec<String> = subs.iter().filter_map(|s| s.job_id.clone()).collect();
    let queue = queue_states(&ids).unwrap_or_default();
    let mut ended: BTreeMap<String, BTreeMap<String, TaskState>> = BTreeMap::new();
    for s in &subs {
        for run in &s.runs {
            let Some(task) = s.task_of(run) else {
                out.insert(
                    run.clone(),
                    format!("submitted as {} (no job id recorded)", s.name),
                );
                continue;
            };
            let words = match queue.get(&task) {
                Some(q) if q.state == "PENDING" => format!("queued as Slurm task {task}"),
                Some(q) => format!(
                    "{} as Slurm task {task}{}",
                    q.state.to_lowercase(),
                    q.node
                        .as_ref()
                        .map_or(String::new(), |n| format!(" on {n}"))
                ),
                None => {
                    let job = s.job_id.clone().unwrap_or_default();
                    let states = ended
                        .entry(job.clone())
                        .or_insert_with(|| ended_states(&job));
                    match states.get(&task) {
                        Some(t) => format!(
                            "Slurm task {task} ended {}{}, not collected yet",
                            t.state,
                            t.exit_code
                                .as_ref()
                                .map_or(String::new(), |c| format!(" (exit {c})"))
                        ),
                        None => format!("Slurm task {task} has ended, not collected yet"),
                    }
                }
            };
            out.insert(run.clone(), words);
        }
    }
    out
}

/// The study's Slurm tasks in `out_dir` that are still queued or running (`JOBID_INDEX`), or
/// why the queue cannot be asked.
pub fn active_tasks(out_dir: &Path) -> Result<Vec<String>> {
    let subs = all_submissions(out_dir)?;
    let ids: Vec<String> = subs.iter().filter_map(|s| s.job_id.clone()).collect();
    if ids.is_empty() {
        return Ok(Vec::new());
    }
    Ok(queue_states(&ids)?
        .into_iter()
        .filter(|(_, s)| s.active())
        .map(|(t, _)| t)
        .collect())
}

/// Cancels every job of the study in `out_dir` that is still queued or running, and marks the
/// study cancelled, so that a study process following them stops instead of resubmitting.
/// Returns what it did, in words.
pub fn cancel(out_dir: &Path) -> Result<String> {
    let state = out_dir.join("slurm");
    let subs = all_submissions(out_dir)?;
    if subs.is_empty() {
        return Ok(format!(
            "no Slurm jobs are recorded in {}: nothing to cancel",
            state.display()
        ));
    }
    confined::write(state.join("cancelled"), super::report::utc_now())
        .with_context(|| format!("writing {}", state.join("cancelled").display()))?;
    let mut ids: Vec<String> = subs.iter().filter_map(|s| s.job_id.clone()).collect();
    // A submission whose id was never recorded is found by its name.
    for s in subs.iter().filter(|s| s.job_id.is_none()) {
        if let Ok(text) = slurm_command(
            "squeue",
            &[
                "-h".into(),
                "--name".into(),
                s.name.clone(),
                "-o".into(),
                "%F".into(),
            ],
        ) {
            ids.extend(
                text.lines()
                    .map(|l| l.trim().to_string())
                    .filter(|l| !l.is_empty()),
            );
        }
    }
    ids.sort();
    ids.dedup();
    let active: BTreeSet<String> = queue_states(&ids)?
        .keys()
        .filter_map(|t| t.split('_').next().map(str::to_string))
        .collect();
    if active.is_empty() {
        return Ok(format!(
            "none of the study's Slurm jobs ({}) is queued or running; marked cancelled",
            ids.join(", ")
        ));
    }
    let list: Vec<String> = active.iter().cloned().collect();
    slurm_command("scancel", &list)?;
    Ok(format!(
        "cancelled Slurm job(s) {} of the study in {}; the next start without --cancel submits \
         the runs not finished again",
        list.join(", "),
        out_dir.display()
    ))
}

/// Runs every run of `runs` not finished yet as Slurm array jobs; `on_result` is called after
/// each run is collected with every result so far. Returns the results in the order of `runs`.
pub fn run_batch(
    base: &BaseCase,
    points: &[Point],
    runs: &[Run],
    opts: &BatchOptions<'_>,
    slurm: &SlurmOptions,
    on_result: &(dyn Fn(&[Option<RunResult>]) + Sync),
) -> Result<Vec<RunResult>> {
    // Temporary folders may belong to tasks still queued or running: keep them.
    let mut results = finished(base, runs, points, opts, false)?;
    let runs_dir =
        std::path::absolute(&opts.runs_dir).context("the runs folder's absolute path")?;
    let (root, state) = folders_of(&runs_dir);
    let cancel_mark = root.join("slurm").join("cancelled");
    for d in [state.clone(), state.join("cases"), state.join("logs")] {
        confined::create_dir(&d).with_context(|| format!("creating {}", d.display()))?;
    }
    let mut subs = read_submissions(&state)?;
    // One token per study folder, kept across study processes, so that the tasks of an earlier
    // process still pass the shared-folder check.
    let token_path = state.join("shared-check");
    let token = match fs::read_to_string(&token_path) {
        Ok(t) if !t.trim().is_empty() => t.trim().to_string(),
        _ => {
            let t = token();
            confined::write(&token_path, &t)
                .with_context(|| format!("writing {}", token_path.display()))?;
            t
        }
    };
    let ctx = Batch {
        base,
        points,
        runs,
        opts,
        slurm,
        root: root.clone(),
        runs_dir: runs_dir.clone(),
        state: state.clone(),
        base_dir: std::path::absolute(&base.dir).context("the base case's absolute path")?,
        exe: std::env::current_exe().context("the path of the repose binary")?,
        token,
    };
    // A value that would break a line of the job scripts is refused before anything is written.
    ctx.check_script_values()?;
    let max_array = max_array_size();
    // Submissions whose job id was never recorded: find them by name.
    let mut changed = false;
    for s in subs.iter_mut().filter(|s| s.job_id.is_none()) {
        if let Ok(text) = slurm_command(
            "squeue",
            &[
                "-h".into(),
                "--name".into(),
                s.name.clone(),
                "-o".into(),
                "%F".into(),
            ],
        ) && let Some(id) = text.lines().map(str::trim).find(|l| !l.is_empty())
        {
            s.job_id = Some(id.to_string());
            changed = true;
        }
    }
    if changed {
        write_submissions(&state, &subs)?;
    }

    // Each unfinished run: its latest task, and how many times it was submitted.
    let attempts = |subs: &[Submission], id: &str| {
        subs.iter()
            .filter(|s| s.runs.iter().any(|r| r == id))
            .count()
    };
    let latest = |subs: &[Submission], id: &str| -> Option<(usize, Option<String>)> {
        subs.iter()
            .enumerate()
            .rev()
            .find(|(_, s)| s.runs.iter().any(|r| r == id))
            .map(|(k, s)| (k, s.task_of(id)))
    };
    let mut to_submit: Vec<String> = Vec::new();
    // Runs followed: run index -> task id (JOBID_INDEX).
    let mut following: BTreeMap<usize, String> = BTreeMap::new();
    for (i, run) in runs.iter().enumerate() {
        if results[i].is_some() {
            continue;
        }
        match latest(&subs, &run.id) {
            Some((_, Some(task))) => {
                following.insert(i, task);
            }
            Some((_, None)) => {
                // Submitted, but sbatch's answer was never recorded and no job of that name is
                // queued: a finished task left its summary; otherwise it never ran.
                let summary = read_json(&ctx.tmp(&run.id).join("summary.json"));
                if summary.as_ref().is_some_and(summary_is_final) {
                    results[i] = Some(collect(&ctx, i, None)?);
                } else {
                    to_submit.push(run.id.clone());
                }
            }
            None => to_submit.push(run.id.clone()),
        }
    }
    // Tasks submitted by an earlier study process run the cases written then: if the study has
    // changed since, what they make is not this study's, and is not collected.
    let mut stale = Vec::new();
    for &i in following.keys() {
        let run = &runs[i];
        let planned = base
            .patched(&points[run.point], run.seed)
            .map_err(|e| anyhow!("{}: {e}", run.id))?;
        if fs::read_to_string(ctx.case_file(&run.id)).ok().as_deref() != Some(planned.as_str()) {
            stale.push(i);
        }
    }
    if opts.replace_stale {
        // Runs at a computed value (the calibrated estimate) that has moved: their old tasks
        // are cancelled if still out, and the runs submitted anew.
        for i in stale.drain(..) {
            if let Some(task) = following.remove(&i) {
                let _ = slurm_command("scancel", std::slice::from_ref(&task));
            }
            to_submit.push(runs[i].id.clone());
        }
    }
    if !stale.is_empty() {
        let stale: Vec<String> = stale.iter().map(|&i| runs[i].id.clone()).collect();
        return Err(StudyErrors::from(
            StudyError::new(
                opts.label,
                "",
                format!(
                    "run(s) {} were submitted to Slurm for a study planned otherwise (their cases \
                     in {} differ from what the study now plans)",
                    stale.join(", "),
                    state.join("cases").display()
                ),
            )
            .with_hint(
                "nothing was deleted; let them end and use another --out folder, or --cancel \
                 them and delete the study folder to run the study afresh",
            ),
        )
        .into());
    }
    if results.iter().any(Option::is_some) {
        on_result(&results);
    }

    let total = results.iter().filter(|r| r.is_none()).count();
    let progress = BatchProgress::new(opts.progress, total, opts.response);
    let bar = &progress.bar;
    if progress.lines && total > 0 {
        eprintln!(
            "{total} run(s) to do on Slurm ({} to submit, {} already submitted), {} finished; {} CPU(s) per run",
            to_submit.len(),
            following.len(),
            runs.len() - total,
            slurm.cpus_per_run
        );
    }
    let mut failures = 0usize;
    let mut last_line = String::new();
    let mut done_now = 0usize;
    loop {
        // Checked before anything is submitted: tasks that --cancel ended are not failures
        // to retry.
        if cancel_mark.exists() {
            for (&i, task) in &following {
                results[i] = Some(failed_result(
                    &runs[i],
                    format!("cancelled (--cancel) while Slurm task {task} was queued or running"),
                ));
            }
            for id in &to_submit {
                let i = ctx.run_index(id).expect("a run of this batch");
                results[i] = Some(failed_result(
                    &runs[i],
                    "cancelled (--cancel) before it was submitted again".into(),
                ));
            }
            following.clear();
            to_submit.clear();
            on_result(&results);
            if opts.progress {
                bar.suspend(|| {
                    eprintln!("the study's Slurm jobs were cancelled (--cancel): stopping")
                });
            }
            break;
        }
        if !to_submit.is_empty() {
            let ids = std::mem::take(&mut to_submit);
            // One array job, unless the batch is larger than the cluster allows in one.
            for chunk in ids.chunks(max_array) {
                ctx.submit(&mut subs, chunk)?;
            }
            for id in &ids {
                let i = ctx.run_index(id).expect("a run of this batch");
                if let Some((_, Some(task))) = latest(&subs, id) {
                    following.insert(i, task);
                }
            }
        }
        if following.is_empty() {
            break;
        }
        let job_ids: Vec<String> = {
            let mut v: Vec<String> = following
                .values()
                .filter_map(|t| t.split('_').next().map(str::to_string))
                .collect();
            v.sort();
            v.dedup();
            v
        };
        let queue = queue_states(&job_ids)?;
        let (mut queued, mut running) = (0usize, 0usize);
        let mut reasons: BTreeSet<String> = BTreeSet::new();
        let mut ended_jobs: BTreeMap<String, BTreeMap<String, TaskState>> = BTreeMap::new();
        let mut collected = Vec::new();
        for (&i, task) in &following {
            match queue.get(task) {
                Some(q) if q.active() => {
                    if q.state == "PENDING" {
                        queued += 1;
                        reasons.extend(q.reason.clone());
                    } else {
                        running += 1;
                    }
                    continue;
                }
                _ => {}
            }
            let job = task.split('_').next().unwrap_or("").to_string();
            let states = ended_jobs
                .entry(job.clone())
                .or_insert_with(|| ended_states(&job));
            let st = states.get(task).cloned();
            collected.push((i, task.clone(), st));
        }
        for (i, task, st) in collected {
            following.remove(&i);
            let run = &runs[i];
            let summary = read_json(&ctx.tmp(&run.id).join("summary.json"));
            let state_word = st.as_ref().map_or("unknown", |s| s.state.as_str());
            let exit = st.as_ref().and_then(|s| s.exit_code.clone());
            let exit_status = exit
                .as_deref()
                .and_then(|c| c.split(':').next())
                .and_then(|c| c.parse::<i32>().ok());
            // A run that ended (completed, or unstable: exit 3) left its final summary.
            let ran_to_an_end = summary.as_ref().is_some_and(summary_is_final)
                && (state_word == "COMPLETED"
                    || (state_word == "FAILED" && exit_status == Some(3))
                    || st.is_none());
            if ran_to_an_end {
                let r = collect(&ctx, i, Some(&task))?;
                if r.status != RunStatus::Ok {
                    failures += 1;
                }
                done_now += 1;
                if progress.lines {
                    eprintln!(
                        "[{done_now}/{total}] {} {}{} in {:.1} s (Slurm task {task}); {:.0} s so far",
                        r.run.id,
                        r.status.word(),
                        progress.response_words(r.response),
                        r.wall_time,
                        progress.elapsed()
                    );
                }
                results[i] = Some(r);
                bar.inc(1);
                on_result(&results);
                continue;
            }
            // A failure: its state, exit code and log.
            let log = st.as_ref().and_then(|s| s.log.clone()).unwrap_or_else(|| {
                let (job, index) = task.split_once('_').unwrap_or((&task, "0"));
                state
                    .join("logs")
                    .join(format!("{job}_{index}.out"))
                    .display()
                    .to_string()
            });
            let log_words = if Path::new(&log).exists() {
                let tail = log_tail(Path::new(&log));
                format!("log {log}{tail}")
            } else {
                format!("log {log} is missing (does the node see the study folder?)")
            };
            let shared = if exit_status == Some(EXIT_NOT_SHARED) {
                "; the node does not see the study folder: it must be on storage every node shares"
            } else {
                ""
            };
            let n = attempts(&subs, &run.id);
            let detail = format!(
                "Slurm task {task} {state_word}{}{shared}; {log_words} (attempt {n} of {})",
                exit.as_ref()
                    .map_or(String::new(), |c| format!(", exit code {c}")),
                slurm.retries + 1
            );
            if n <= slurm.retries {
                if opts.progress {
                    bar.suspend(|| eprintln!("{}: {detail}; submitting it again", run.id));
                }
                to_submit.push(run.id.clone());
            } else {
                if opts.progress {
                    bar.suspend(|| eprintln!("{}: {detail}; no retries left", run.id));
                }
                failures += 1;
                done_now += 1;
                results[i] = Some(failed_result(run, detail));
                bar.inc(1);
                on_result(&results);
            }
        }
        let reasons: Vec<String> = reasons.into_iter().collect();
        let line = counts(queued, &reasons, running, failures);
        bar.set_message(line.clone());
        if progress.lines && line != last_line && (queued + running) > 0 {
            eprintln!("Slurm: {line}, {done_now}/{total} done");
        }
        last_line = line;
        if following.is_empty() && to_submit.is_empty() {
            break;
        }
        // SIGINT/SIGTERM stops the following, not the jobs: they go on running on the cluster
        // and the next start of the same command follows them again (`--cancel` cancels them).
        if let Some(signal) = opts.signal() {
            bar.finish_and_clear();
            return Err(super::runner::Interrupted {
                signal,
                in_flight: 0,
                on_cluster: following.len(),
                finished: results.iter().filter(|r| r.is_some()).count(),
                of: runs.len(),
            }
            .into());
        }
        if to_submit.is_empty() {
            std::thread::sleep(Duration::from_secs_f64(slurm.poll_interval.max(0.1)));
        }
    }
    bar.finish_and_clear();
    Ok(results
        .into_iter()
        .zip(runs)
        .map(|(r, run)| r.unwrap_or_else(|| failed_result(run, "not run".into())))
        .collect())
}

fn failed_result(run: &Run, detail: String) -> RunResult {
    RunResult {
        run: run.clone(),
        status: RunStatus::Failed,
        detail,
        response: None,
        wall_time: 0.0,
        version: String::new(),
        reused: false,
    }
}

/// The last line of a log that says something, for a failure's message.
fn log_tail(path: &Path) -> String {
    let text = fs::read(path).unwrap_or_default();
    let text = String::from_utf8_lossy(&text[text.len().saturating_sub(4096)..]).into_owned();
    text.lines()
        .rev()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.contains("PMIx"))
        .map_or(String::new(), |l| {
            let l: String = l.chars().take(300).collect();
            format!(": \"{l}\"")
        })
}

/// Collects run `i` from its temporary folder as a local study does: adds `point.json` and
/// renames the folder to its final name.
fn collect(ctx: &Batch<'_>, i: usize, task: Option<&str>) -> Result<RunResult> {
    let run = &ctx.runs[i];
    let point = &ctx.points[run.point];
    let tmp = ctx.tmp(&run.id);
    let summary = read_json(&tmp.join("summary.json"))
        .ok_or_else(|| anyhow!("{} has no readable summary.json", tmp.display()))?;
    write_json_atomic(
        tmp.join("point.json"),
        &point_json(point, run, &ctx.base.hash),
    )
    .with_context(|| format!("writing point.json into {}", tmp.display()))?;
    let final_dir = ctx.runs_dir.join(&run.id);
    confined::rename(&tmp, &final_dir).with_context(|| {
        format!(
            "renaming {} to {}{}",
            tmp.display(),
            final_dir.display(),
            task.map_or(String::new(), |t| format!(" (Slurm task {t})"))
        )
    })?;
    Ok(result_of(run, &summary, ctx.opts.response, false))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_keep_their_records_apart() {
        assert_eq!(
            folders_of(Path::new("/s/out/runs")),
            (PathBuf::from("/s/out"), PathBuf::from("/s/out/slurm"))
        );
        assert_eq!(
            folders_of(Path::new("/s/out/runs/t1")),
            (PathBuf::from("/s/out"), PathBuf::from("/s/out/slurm/t1"))
        );
        assert_eq!(
            folders_of(Path::new("/s/out/elsewhere")),
            (
                PathBuf::from("/s/out"),
                PathBuf::from("/s/out/slurm/elsewhere")
            )
        );
    }

    #[test]
    fn words_are_quoted_for_bash() {
        assert_eq!(quote("/a/b-c_d.toml"), "/a/b-c_d.toml");
        assert_eq!(quote("a b"), "'a b'");
        assert_eq!(quote("it's"), "'it'\\''s'");
        assert_eq!(quote(""), "''");
    }

    #[test]
    fn control_characters_are_found_and_named() {
        assert_eq!(control_character("--account=lab"), None);
        assert_eq!(control_character("µ-partition ü"), None);
        for (value, name) in [
            ("debug\ntouch /tmp/x\n#", "a line break (\\n)"),
            ("a\rb", "a carriage return (\\r)"),
            ("a\tb", "a tab (\\t)"),
            ("a\u{7f}", "U+007F"),
            ("a\u{1b}[2J", "U+001B"),
        ] {
            let words = control_words(value).unwrap();
            assert!(words.contains(name), "{value:?}: {words}");
            assert!(!words.contains('\n') && !words.contains('\r'), "{words}");
        }
        let e = check_script_value("s.toml", "slurm.partition", "x\ny").unwrap_err();
        assert_eq!(e.key, "slurm.partition");
        assert!(
            e.to_string()
                .starts_with("s.toml: slurm.partition: \"x\\ny\" holds a line break")
        );
    }

    #[test]
    fn submissions_round_trip_through_json() {
        let s = Submission {
            name: "repose-x-0".into(),
            job_id: Some("12".into()),
            script: "/o/slurm/job-000.sh".into(),
            runs: vec!["p000-r00".into(), "p000-r01".into()],
            resume: vec![false, true],
            submitted: "now".into(),
        };
        assert_eq!(Submission::from_json(&s.to_json()), Some(s.clone()));
        assert_eq!(s.task_of("p000-r01").as_deref(), Some("12_1"));
        assert_eq!(s.task_of("p001-r00"), None);
    }
}
