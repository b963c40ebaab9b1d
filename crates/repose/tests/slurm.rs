//! Studies on a real Slurm cluster (`--scheduler slurm`): a sweep whose points.csv equals the
//! local sweep's byte for byte; a study process killed while its tasks run and started again
//! (nothing submitted twice, nothing lost); a task that fails (reported with its Slurm state,
//! exit code and log, then retried); a calibration round trip; the shared-folder check of the
//! job script. Mocking sbatch proves nothing, so these need a cluster: they are ignored by a
//! plain `cargo test`, and `.ci/run` starts a one-node one with `scripts/slurm-test-cluster.sh
//! start` and runs them with `cargo test -p repose --test slurm -- --ignored`. Run so without a
//! cluster (`sinfo` fails, or no node is up), each fails saying so.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod support;
use support::{json, physics, read_csv, repose, spawn, temp, text};

/// Whether a Slurm cluster answers; if not, why.
fn cluster() -> Result<(), String> {
    let o = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .map_err(|e| format!("sinfo cannot run: {e}"))?;
    let states = String::from_utf8_lossy(&o.stdout).trim().to_string();
    if !o.status.success() {
        return Err(format!(
            "sinfo failed: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    if !states
        .lines()
        .any(|s| s.starts_with("idle") || s.starts_with("mixed") || s.starts_with("alloc"))
    {
        return Err(format!("no node is up (sinfo: '{states}')"));
    }
    Ok(())
}

/// Fails the test when no Slurm cluster answers.
fn need_cluster() {
    if let Err(why) = cluster() {
        panic!(
            "no Slurm cluster to test against ({why}); start one with \
             scripts/slurm-test-cluster.sh start (as root), as .ci/run does"
        );
    }
}

/// Starts `repose sweep STUDY --out OUT --scheduler slurm EXTRA...` (output captured).
fn spawn_slurm_sweep(study: &Path, out: &Path, extra: &[&str]) -> std::process::Child {
    let mut args = vec![
        "sweep",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--scheduler",
        "slurm",
    ];
    args.extend_from_slice(extra);
    spawn(&args)
}

fn study_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cases/study-ball.toml");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "[study]\nname = \"{name}\"\nbase_case = '{}'\nresponse = \"kinetic_energy\"\n{body}",
            case.display()
        ),
    )
    .unwrap();
    path
}

fn sweep(study: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "sweep",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    repose(&args)
}

fn submissions(out: &Path) -> Vec<serde_json::Value> {
    json(&out.join("slurm/jobs.json"))["submissions"]
        .as_array()
        .unwrap()
        .clone()
}

const SWEEP: &str = r#"repeats = 2
seed = 10
[[study.parameters]]
name = "e_pw"
path = "interactions[steel,glass].restitution"
values = [0.5, 0.9]
[[study.experiment]]
x = 0.9
mean = 1e-4
sd = 2e-5
n = 6
"#;

#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm-test-cluster.sh start (as .ci/run does)"]
fn a_sweep_on_slurm_gives_the_local_sweeps_bits() {
    need_cluster();
    let dir = temp("same");
    let study = study_file(&dir, "same", SWEEP);
    let (local, cluster) = (dir.join("local"), dir.join("cluster"));
    let o = sweep(&study, &local, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = sweep(&study, &cluster, &["--scheduler", "slurm"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("submitted Slurm job"), "{}", text(&o));
    assert_eq!(
        std::fs::read(local.join("points.csv")).unwrap(),
        std::fs::read(cluster.join("points.csv")).unwrap(),
        "points.csv differs"
    );
    for r in read_csv(&cluster.join("runs.csv")) {
        assert_eq!(r["status"], "ok", "{r:?}");
        let id = &r["run"];
        let a = json(&local.join("runs").join(id).join("summary.json"));
        let b = json(&cluster.join("runs").join(id).join("summary.json"));
        assert_eq!(physics(&a), physics(&b), "{id}");
        assert_eq!(
            json(&local.join("runs").join(id).join("point.json")),
            json(&cluster.join("runs").join(id).join("point.json"))
        );
    }
    // One batch, one array job of four tasks, each with its log.
    let subs = submissions(&cluster);
    assert_eq!(subs.len(), 1, "{subs:?}");
    assert_eq!(subs[0]["runs"].as_array().unwrap().len(), 4);
    let logs = std::fs::read_dir(cluster.join("slurm/logs"))
        .unwrap()
        .count();
    assert_eq!(logs, 4);
    // Started again: nothing submitted.
    let o = sweep(&study, &cluster, &["--scheduler", "slurm", "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(submissions(&cluster).len(), 1);
    assert_eq!(json(&cluster.join("study.json"))["runs"]["executed"], 0);

    // The job script's shared-folder check: a node that does not see the study folder (here:
    // whose check file is not this study's) fails loudly, with exit 97.
    let script = subs[0]["script"].as_str().unwrap().to_string();
    std::fs::write(cluster.join("slurm/shared-check"), "another study").unwrap();
    let o = Command::new("bash")
        .arg(&script)
        .env("SLURM_ARRAY_TASK_ID", "0")
        .env("SLURM_ARRAY_JOB_ID", "0")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(97), "{}", text(&o));
    assert!(
        text(&o).contains("does not see the study folder"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The ids of the processes whose command line holds `needle` (Linux /proc).
fn processes_with(needle: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().filter_map(|e| e.ok()) {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline"))
            && String::from_utf8_lossy(&cmd).contains(needle)
        {
            out.push(pid);
        }
    }
    out
}

fn wait_for(what: &str, limit: Duration, mut done: impl FnMut() -> bool) {
    let started = Instant::now();
    while !done() {
        assert!(started.elapsed() < limit, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

const LONGER: &str = r#"repeats = 2
seed = 3
[study.set]
"simulation.duration" = 6.0
[[study.parameters]]
name = "e"
path = "interactions[glass,steel].restitution"
values = [0.5, 0.9]
"#;

#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm-test-cluster.sh start (as .ci/run does)"]
fn a_killed_study_process_reattaches_without_submitting_twice() {
    need_cluster();
    let dir = temp("reattach");
    let study = study_file(&dir, "reattach", LONGER);
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "sweep",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--scheduler",
            "slurm",
            "--max-running",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let jobs = out.join("slurm/jobs.json");
    wait_for("the job id", Duration::from_secs(60), || {
        std::fs::read_to_string(&jobs).is_ok_and(|t| t.contains("\"job_id\": \""))
    });
    // Killed while its first task runs.
    wait_for("a task to run", Duration::from_secs(60), || {
        !processes_with(&format!("{}/runs/.tmp-p000-r00", out.display())).is_empty()
    });
    child.kill().unwrap();
    child.wait().unwrap();
    // Three tasks wait behind the running one (%1): a local study on the folder would delete
    // the folders they write into, and is refused.
    let o = sweep(&study, &out, &["--scheduler", "local"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("queued or running"), "{}", text(&o));
    // The study changed while its tasks are out: what they make is not this study's.
    let original = std::fs::read_to_string(&study).unwrap();
    std::fs::write(&study, original.replace("seed = 3", "seed = 4")).unwrap();
    let o = sweep(&study, &out, &["--scheduler", "slurm"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("submitted to Slurm for a study planned otherwise"),
        "{}",
        text(&o)
    );
    std::fs::write(&study, original).unwrap();
    let o = sweep(&study, &out, &["--dry-run", "--scheduler", "slurm"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("as Slurm task"),
        "the dry run does not say where the runs are:\n{}",
        text(&o)
    );
    // As if the process had been killed between sbatch and recording its answer: the job is
    // found again by its name.
    let recorded = std::fs::read_to_string(&jobs).unwrap();
    let job_id = submissions(&out)[0]["job_id"].as_str().unwrap().to_string();
    std::fs::write(
        &jobs,
        recorded.replace(&format!("\"job_id\": \"{job_id}\""), "\"job_id\": null"),
    )
    .unwrap();
    assert!(submissions(&out)[0]["job_id"].is_null());
    let o = sweep(&study, &out, &["--scheduler", "slurm"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        submissions(&out)[0]["job_id"].as_str(),
        Some(job_id.as_str())
    );
    assert!(
        text(&o).contains("(0 to submit, ") && !text(&o).contains("submitted Slurm job"),
        "{}",
        text(&o)
    );
    let subs = submissions(&out);
    assert_eq!(subs.len(), 1, "submitted again: {subs:?}");
    let rows = read_csv(&out.join("runs.csv"));
    assert_eq!(rows.len(), 4);
    assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
    // Each run ran once: one task log each.
    let logs = std::fs::read_dir(out.join("slurm/logs")).unwrap().count();
    assert_eq!(logs, 4);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Kills the processes of run `id`'s task with SIGKILL, as a crashed node would end them, once
/// they have started.
fn kill_task(out: &Path, id: &str) {
    let mut victim = Vec::new();
    wait_for(
        &format!("the task of {id}"),
        Duration::from_secs(60),
        || {
            victim = processes_with(&format!("{}/runs/.tmp-{id}", out.display()));
            !victim.is_empty()
        },
    );
    for pid in victim {
        let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
    }
}

#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm-test-cluster.sh start (as .ci/run does)"]
fn a_failed_task_is_reported_and_retried() {
    need_cluster();
    let dir = temp("retry");
    let study = study_file(&dir, "retry", LONGER);
    let out = dir.join("out");
    let child = spawn_slurm_sweep(&study, &out, &["--retries", "1"]);
    // The task of p000-r00 dies as a crashed node's would: kill -9.
    kill_task(&out, "p000-r00");
    let o = child.wait_with_output().unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("p000-r00: Slurm task") && t.contains("FAILED") && t.contains("exit code"),
        "{t}"
    );
    assert!(t.contains("submitting it again"), "{t}");
    assert!(t.contains("/slurm/logs/"), "no log path: {t}");
    let subs = submissions(&out);
    assert_eq!(subs.len(), 2, "{subs:?}");
    assert_eq!(subs[1]["runs"], serde_json::json!(["p000-r00"]));
    let rows = read_csv(&out.join("runs.csv"));
    assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
    // The retried run gives the bits of the others at its point's seed: the same as a local run.
    let local = dir.join("local");
    let o = sweep(&study, &local, &["-q", "--scheduler", "local"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read(local.join("points.csv")).unwrap(),
        std::fs::read(out.join("points.csv")).unwrap()
    );

    // With no retries left a failure is recorded in runs.csv with its state and log.
    let out2 = dir.join("out2");
    let child = spawn_slurm_sweep(&study, &out2, &["--retries", "0", "-q"]);
    kill_task(&out2, "p001-r01");
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let rows = read_csv(&out2.join("runs.csv"));
    let failed: Vec<_> = rows.iter().filter(|r| r["status"] == "failed").collect();
    assert_eq!(failed.len(), 1, "{rows:?}");
    assert!(
        failed[0]["detail"].contains("FAILED") && failed[0]["detail"].contains("attempt 1 of 1"),
        "{:?}",
        failed[0]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A task that Slurm stops as it does at the time limit or on preemption (SIGTERM to the task's
/// processes, then SIGKILL after its KillWait) leaves a checkpoint; the study resubmits it with
/// `--resume`, and the run continues from there to the bits of an uninterrupted local run.
#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm-test-cluster.sh start (as .ci/run does)"]
fn a_task_stopped_by_slurm_resumes_from_its_checkpoint() {
    need_cluster();
    let dir = temp("resume");
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cases/study-ball.toml");
    let case = dir.join("ball-checkpoints.toml");
    std::fs::write(
        &case,
        std::fs::read_to_string(base).unwrap()
            + "\n[output]\nstates = { every = 0.5 }\ncheckpoint = { every = 0.5 }\n",
    )
    .unwrap();
    let study = dir.join("resume.toml");
    // On a machine fast enough to finish the run before the signal reaches it, the same with a
    // run four times as long (up to 192 s simulated), so that it always resumes.
    let mut duration = 12.0;
    let (out, t, resumed) = loop {
        std::fs::write(
            &study,
            format!(
                "[study]\nname = \"resume\"\nbase_case = '{}'\nresponse = \"kinetic_energy\"\n\
                 seed = 4\n[study.set]\n\"simulation.duration\" = {duration:.1}\n",
                case.display()
            ),
        )
        .unwrap();
        let out = dir.join(format!("out-{duration}"));
        let child = spawn_slurm_sweep(&study, &out, &["--retries", "1"]);
        // Once the task has written a checkpoint, the job step is signalled as Slurm signals it.
        let checkpoints = out.join("runs/.tmp-p000-r00/checkpoints");
        wait_for("a checkpoint of p000-r00", Duration::from_secs(90), || {
            std::fs::read_dir(&checkpoints).is_ok_and(|d| d.count() >= 1)
        });
        let job = submissions(&out)[0]["job_id"]
            .as_str()
            .expect("the submission's job id")
            .to_string();
        let o = Command::new("scancel")
            .args(["--signal=TERM", "--full", &job])
            .output()
            .unwrap();
        assert!(o.status.success(), "scancel: {}", text(&o));
        let o = child.wait_with_output().unwrap();
        let t = text(&o);
        assert!(o.status.success(), "{t}");
        if !out.join("runs/p000-r00/summary.json").exists() {
            panic!("the run did not finish: {t}");
        }
        let resumed = json(&out.join("runs/p000-r00/summary.json"));
        if submissions(&out).len() > 1 {
            break (out, t, resumed);
        }
        // The run ended before the signal reached it: nothing was resumed.
        assert!(
            duration < 192.0,
            "even a run of {duration} s ended before Slurm's signal reached it"
        );
        duration *= 4.0;
    };
    assert!(t.contains("submitting it again"), "{t}");
    assert!(
        resumed["resumed_at"]
            .as_array()
            .is_some_and(|r| !r.is_empty()),
        "the retry started from zero: {resumed:#}"
    );
    let script = std::fs::read_dir(out.join("slurm"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "sh"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .any(|s| s.contains("--resume"));
    assert!(script, "no job script passes --resume");
    let local = dir.join("local");
    let o = sweep(&study, &local, &["-q", "--scheduler", "local"]);
    assert!(o.status.success(), "{}", text(&o));
    let mut a = physics(&json(&local.join("runs/p000-r00/summary.json")));
    let mut b = physics(&resumed);
    for s in [&mut a, &mut b] {
        s.as_object_mut().unwrap().remove("resumed_at");
    }
    assert_eq!(a, b);
    assert_eq!(
        std::fs::read(local.join("runs/p000-r00/states.csv")).unwrap(),
        std::fs::read(out.join("runs/p000-r00/states.csv")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm-test-cluster.sh start (as .ci/run does)"]
fn a_calibration_round_trip_on_slurm() {
    need_cluster();
    let dir = temp("calibrate");
    let study = study_file(
        &dir,
        "cal",
        r#"seed = 3
[calibration]
name = "e_pw"
path = "interactions[glass,steel].restitution"
range = [0.4, 0.9]
points = 3
repeats = 2
target = { mean = 2e-5 }
confirm_repeats = 2
model = "linear"
"#,
    );
    let (local, cluster) = (dir.join("local"), dir.join("cluster"));
    let calibrate = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "calibrate",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ];
        args.extend_from_slice(extra);
        repose(&args)
    };
    let o = calibrate(&local, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let o = calibrate(&cluster, &["--scheduler", "slurm", "--cpus-per-run", "1"]);
    assert!(o.status.success(), "{}", text(&o));
    let a = json(&local.join("study.json"));
    let b = json(&cluster.join("study.json"));
    assert_eq!(a["calibration"], b["calibration"], "the estimates differ");
    assert_eq!(a["confirmation"], b["confirmation"]);
    assert_eq!(b["simulations"], 8);
    // The design, then the confirmation at the estimate: two array jobs.
    let subs = submissions(&cluster);
    assert_eq!(subs.len(), 2, "{subs:?}");
    assert_eq!(subs[0]["runs"].as_array().unwrap().len(), 6);
    assert_eq!(subs[1]["runs"].as_array().unwrap().len(), 2);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm-test-cluster.sh start (as .ci/run does)"]
fn cancel_stops_the_jobs_and_the_study_process() {
    need_cluster();
    let dir = temp("cancel");
    let study = study_file(&dir, "cancel", LONGER);
    let out = dir.join("out");
    let child = spawn_slurm_sweep(&study, &out, &["--max-running", "1", "-q"]);
    let jobs = out.join("slurm/jobs.json");
    wait_for("the job id", Duration::from_secs(60), || {
        std::fs::read_to_string(&jobs).is_ok_and(|t| t.contains("\"job_id\": \""))
    });
    let o = sweep(&study, &out, &["--cancel"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("cancelled Slurm job"), "{}", text(&o));
    let o = child.wait_with_output().unwrap();
    let rows = read_csv(&out.join("runs.csv"));
    assert!(
        rows.iter().any(|r| r["detail"].contains("cancelled")),
        "{rows:?}\n{}",
        text(&o)
    );
    assert_eq!(
        submissions(&out).len(),
        1,
        "a cancelled run was resubmitted"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm-test-cluster.sh start (as .ci/run does)"]
fn options_that_slurm_refuses_exit_2() {
    need_cluster();
    let dir = temp("refused");
    let study = study_file(&dir, "refused", SWEEP);
    let out = dir.join("out");
    let o = sweep(
        &study,
        &out,
        &["--scheduler", "slurm", "--partition", "no-such-partition"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("Slurm refused the job") && text(&o).contains("partition"),
        "{}",
        text(&o)
    );
    // A refused job is no submission.
    assert!(submissions(&out).is_empty());
    let o = sweep(&study, &out, &["--partition", "debug"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("need --scheduler slurm"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}
