//! The command line on what it writes to and what it is sent: a standard output whose reader
//! closed (a quiet end, the command's own exit code) or that is full (exit 1), SIGHUP (a closed
//! terminal: a checkpoint, as SIGTERM), and progress lines where standard error is no terminal.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

mod support;
use support::{json, repose, root, temp, text};

/// A case of the tests' own folder.
fn case(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/cases")
        .join(name)
        .display()
        .to_string()
}

/// A sweep and a one-parameter calibration of the tiny ball case (a few runs each).
fn study(dir: &Path, calibration: bool) -> PathBuf {
    let path = dir.join(if calibration {
        "cal.toml"
    } else {
        "sweep.toml"
    });
    let body = if calibration {
        "[calibration]\nname = \"e_pw\"\npath = \"interactions[glass,steel].restitution\"\n\
         range = [0.4, 0.9]\npoints = 3\nrepeats = 1\ntarget = { mean = 2e-5 }\n\
         confirm_repeats = 2\nmodel = \"linear\"\n"
    } else {
        "repeats = 1\n[[study.parameters]]\nname = \"e_pw\"\n\
         path = \"interactions[steel,glass].restitution\"\nvalues = [0.5, 0.9]\n"
    };
    std::fs::write(
        &path,
        format!(
            "[study]\nname = \"pipe\"\nbase_case = '{}'\nresponse = \"kinetic_energy\"\nseed = 3\n{body}",
            case("study-ball.toml")
        ),
    )
    .unwrap();
    path
}

/// Runs `repose ARGS` with standard output a pipe whose reader is closed before the command
/// starts: every write to it fails with EPIPE.
fn with_closed_stdout(args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

/// Runs `repose ARGS` with standard output `/dev/full`: every write fails with ENOSPC.
fn with_full_stdout(args: &[&str]) -> Output {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .stdout(full)
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

/// The commands of the reproduction, each writing a report to standard output.
fn commands(dir: &Path) -> Vec<Vec<String>> {
    let s = |p: &Path| p.display().to_string();
    let sweep = s(&study(dir, false));
    let cal = s(&study(dir, true));
    let bayes = root().join("studies/ball-bayes.toml").display().to_string();
    let out = |name: &str| s(&dir.join(name));
    [
        vec!["check".into(), case("balls.toml")],
        vec!["run".into(), case("balls.toml"), "--out".into(), out("run")],
        vec!["sweep".into(), sweep.clone(), "--dry-run".into()],
        vec![
            "sweep".into(),
            sweep,
            "-q".into(),
            "--out".into(),
            out("sweep"),
        ],
        vec!["calibrate".into(), cal.clone(), "--dry-run".into()],
        vec![
            "calibrate".into(),
            cal,
            "-q".into(),
            "--out".into(),
            out("cal"),
        ],
        vec!["calibrate".into(), bayes, "--dry-run".into()],
        vec!["--help".into()],
    ]
    .to_vec()
}

/// Reproduction: `repose check CASE | true`, and `run`, `sweep` and `calibrate` (with and
/// without `--dry-run`) into a closed pipe, panicked with exit code 101. Now the report stops
/// quietly and the command ends with its own exit code, its outputs written.
#[test]
fn a_closed_standard_output_ends_the_report_quietly() {
    let dir = temp("closed");
    for args in commands(&dir) {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = with_closed_stdout(&args);
        let said = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "repose {args:?}: {said}");
        assert!(!said.contains("panicked"), "repose {args:?}: {said}");
        assert!(!said.contains("error"), "repose {args:?}: {said}");
    }
    let s = json(&dir.join("run/summary.json"));
    assert_eq!(s["status"], "completed", "{s:#}");
    assert!(dir.join("sweep/report.html").exists());
    assert!(dir.join("cal/report.html").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reproduction: `repose run … > /dev/full` said "completed", then panicked with exit code 101.
/// A standard output that cannot be written is an I/O error: exit 1, said on standard error; the
/// run itself is complete.
#[test]
fn a_full_standard_output_exits_1_saying_so() {
    let dir = temp("full");
    for args in commands(&dir) {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = with_full_stdout(&args);
        let said = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "repose {args:?}: {said}");
        assert!(!said.contains("panicked"), "repose {args:?}: {said}");
        assert!(
            said.contains("error: cannot write to standard output") || args == ["--help"],
            "repose {args:?}: {said}"
        );
    }
    let s = json(&dir.join("run/summary.json"));
    assert_eq!(s["status"], "completed", "{s:#}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A case that runs for minutes unless stopped: the balls of `balls.toml` for 100 s.
fn long_case(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(case("balls.toml"))
        .unwrap()
        .replace("duration = 0.05", "duration = 100.0")
        .replace("states = { every = 0.01, file = \"states.csv\" }", "")
        .replace("vtk = { every = 0.01, folder = \"vtk\" }", "");
    let path = dir.join("long.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Waits (at most 120 s) until `done`.
fn wait_for(what: &str, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn hang_up(child: &Child) {
    let sent = Command::new("kill")
        .args(["-HUP", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
}

/// Reproduction: SIGHUP (the terminal closed) ended `repose run` at once with 129 and no
/// checkpoint. It stops the run as SIGTERM does: a checkpoint, `summary.json` "interrupted" by
/// "SIGHUP", exit 129 (128 + 1, as 130 and 143 are for SIGINT and SIGTERM); `--resume`
/// continues.
#[test]
fn sighup_stops_a_run_with_a_checkpoint() {
    let dir = temp("hup-run");
    let case = long_case(&dir);
    let out = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["-q", "--threads", "1"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for("the run's states", || {
        std::fs::read_to_string(out.join("summary.json")).is_ok_and(|s| s.contains("running"))
    });
    hang_up(&child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(129), "{}", text(&o));
    assert!(text(&o).contains("interrupted (SIGHUP)"), "{}", text(&o));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["status"], "interrupted", "{s:#}");
    assert_eq!(s["interrupted_by"], "SIGHUP", "{s:#}");
    assert!(!repose::checkpoint::list(&out).is_empty(), "no checkpoint");
    let reached = s["simulated_time"].as_f64().unwrap();
    // The resumed run goes on from there: stop it again at a later time.
    let later = format!("{}", reached + 0.01);
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "--stop-at",
        &later,
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["resumed_at"][0].as_f64(), Some(reached), "{s:#}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run started under `nohup` (SIGHUP ignored, to outlive the terminal) goes on ignoring it:
/// watching SIGHUP must not undo what the user asked for. SIGTERM still stops it.
#[test]
fn a_run_under_nohup_goes_on_after_sighup() {
    let dir = temp("nohup");
    let case = long_case(&dir);
    let out = dir.join("out");
    let child = Command::new("nohup")
        .arg(env!("CARGO_BIN_EXE_repose"))
        .args([
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["-q", "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for("the run's summary", || {
        std::fs::read_to_string(out.join("summary.json")).is_ok_and(|s| s.contains("running"))
    });
    hang_up(&child);
    std::thread::sleep(Duration::from_millis(500));
    let s = json(&out.join("summary.json"));
    assert_eq!(
        s["status"], "running",
        "stopped by an ignored SIGHUP: {s:#}"
    );
    let sent = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reproduction: SIGHUP ended `repose sweep` with 129 and no checkpoint of its run in flight.
/// It stops the sweep as SIGTERM does: the run in flight keeps a checkpoint in its temporary
/// folder, and the sweep exits 129 saying so.
#[test]
fn sighup_stops_a_sweep_with_a_checkpoint() {
    let dir = temp("hup-sweep");
    let path = dir.join("long-sweep.toml");
    std::fs::write(
        &path,
        format!(
            "[study]\nname = \"hup\"\nbase_case = '{}'\nresponse = \"kinetic_energy\"\n\
             repeats = 1\njobs = 1\n[study.set]\n\"simulation.duration\" = 100.0\n\
             [[study.parameters]]\nname = \"e\"\npath = \"interactions[glass,steel].restitution\"\n\
             values = [0.5, 0.9]\n",
            case("study-ball.toml")
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let runs = out.join("runs");
    let temporary = || -> Vec<PathBuf> {
        std::fs::read_dir(&runs)
            .map(|d| {
                d.filter_map(Result::ok)
                    .map(|e| e.path())
                    .filter(|p| {
                        p.file_name()
                            .unwrap()
                            .to_string_lossy()
                            .starts_with(".tmp-")
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    let child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "sweep",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for("a run in flight", || {
        temporary().iter().any(|t| t.join("summary.json").exists())
    });
    hang_up(&child);
    let o = child.wait_with_output().unwrap();
    let said = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(129), "{said}");
    assert!(said.contains("interrupted (SIGHUP)"), "{said}");
    let kept = temporary()
        .into_iter()
        .filter(|t| repose::checkpoint::newest_valid(t).is_some())
        .count();
    assert_eq!(kept, 1, "one run in flight, with a checkpoint: {said}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reproduction: `repose run` said nothing until its end when standard error was not a terminal
/// (a log file, a Slurm output file, a pipe). There it prints a line as an experiment enters
/// each phase, and a progress line every `REPOSE_PROGRESS_INTERVAL` seconds (10 by default);
/// `-q` silences both.
#[test]
fn a_run_into_a_log_prints_its_phases_and_progress() {
    let dir = temp("progress");
    let run = |quiet: bool| {
        let out = dir.join(if quiet { "quiet" } else { "out" });
        let mut c = Command::new(env!("CARGO_BIN_EXE_repose"));
        c.args([
            "run",
            &case("drop-apex.toml"),
            "--out",
            out.to_str().unwrap(),
        ])
        .env("REPOSE_PROGRESS_INTERVAL", "0.001")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
        if quiet {
            c.arg("-q");
        }
        c.output().unwrap()
    };
    let o = run(false);
    let said = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{said}");
    let progress: Vec<&str> = said.lines().filter(|l| l.contains(" s of ")).collect();
    assert!(!progress.is_empty(), "no progress line in\n{said}");
    assert!(
        progress[0].contains("sphere-steps/s") && progress[0].contains("particles"),
        "{said}"
    );
    let o = run(true);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(String::from_utf8_lossy(&o.stderr), "", "-q prints nothing");
    // An experiment's phase, in the first hundredth of a second of a lab test.
    let lab = root().join("cases/examples/bulk-density-spheres.toml");
    let out = dir.join("lab");
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["run", lab.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--stop-at", "0.01"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{said}");
    assert!(
        said.contains("bulk-density-spheres: phase pour from t = "),
        "{said}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
