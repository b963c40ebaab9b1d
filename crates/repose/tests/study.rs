//! Contract tests of `repose sweep` and `repose calibrate` on a tiny case (one ball dropped on a
//! plate, tens of milliseconds simulated): the outputs, resuming an interrupted sweep without
//! repeating or losing runs, the dry run (also of the paper's study), bad study files (exit 2),
//! a calibration end to end, and the HTML report in headless Chromium.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant, SystemTime};

mod support;
use support::{json, physics, read_csv, repose, temp, text};

/// `repose COMMAND STUDY --out OUT` and then `extra`.
fn study_command(command: &str, study: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        command,
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    repose(&args)
}

fn ball_case() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/cases/study-ball.toml")
        .display()
        .to_string()
}

/// A study of the ball case: restitution against the final kinetic energy.
fn study_file(dir: &Path, body: &str) -> PathBuf {
    let path = dir.join("tiny.toml");
    let text = format!(
        "[study]\nname = \"tiny\"\nbase_case = '{}'\nresponse = \"kinetic_energy\"\n{body}",
        ball_case()
    );
    std::fs::write(&path, text).unwrap();
    path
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
fn sweep_of_a_tiny_case_writes_every_output() {
    let dir = temp("sweep");
    let study = study_file(&dir, SWEEP);
    let out = dir.join("out");
    let o = study_command("sweep", &study, &out, &["--jobs", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("report:"), "{}", text(&o));
    let runs = read_csv(&out.join("runs.csv"));
    assert_eq!(runs.len(), 4);
    let ids: Vec<&str> = runs.iter().map(|r| r["run"].as_str()).collect();
    assert_eq!(ids, ["p000-r00", "p000-r01", "p001-r00", "p001-r01"]);
    let seeds: Vec<&str> = runs.iter().map(|r| r["seed"].as_str()).collect();
    assert_eq!(seeds, ["10", "11", "1010", "1011"]);
    for r in &runs {
        assert_eq!(r["status"], "ok", "{r:?}");
        let folder = out.join("runs").join(&r["run"]);
        for f in ["case.resolved.toml", "summary.json", "point.json"] {
            assert!(folder.join(f).exists(), "{} lacks {f}", folder.display());
        }
        let point = json(&folder.join("point.json"));
        assert_eq!(point["seed"].as_u64().unwrap().to_string(), r["seed"]);
        let resolved = std::fs::read_to_string(folder.join("case.resolved.toml")).unwrap();
        assert!(
            resolved.contains(&format!("seed = {}", r["seed"])),
            "{resolved}"
        );
        assert!(r["response"].parse::<f64>().unwrap() > 0.0);
    }
    assert_eq!(runs[0]["e_pw"], "0.5");
    // The restitution reaches the case: a livelier ball keeps more energy.
    let ke = |i: usize| runs[i]["response"].parse::<f64>().unwrap();
    assert!(ke(2) > ke(0), "{} vs {}", ke(2), ke(0));
    let points = read_csv(&out.join("points.csv"));
    assert_eq!(points.len(), 2);
    assert_eq!(points[1]["n"], "2");
    assert_eq!(points[1]["experiment_mean"], "0.0001");
    assert_eq!(points[0]["experiment_mean"], "");
    let s = json(&out.join("study.json"));
    assert_eq!(s["runs"]["ok"], 4);
    assert_eq!(s["runs"]["executed"], 4);
    assert_eq!(s["points"][1]["experiment"]["n"], 6);
    for f in ["plot.svg", "plot.png", "report.html"] {
        assert!(out.join(f).exists(), "no {f}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    for fragment in [
        "<svg",
        "<table",
        "p001-r01",
        "Student",
        "Welch",
        "seed",
        "wall time",
    ] {
        assert!(html.contains(fragment), "report lacks {fragment}");
    }
    assert!(!html.contains("src=\"http"), "the report is self-contained");
    // A second invocation runs nothing again.
    let o = study_command("sweep", &study, &out, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(json(&out.join("study.json"))["runs"]["executed"], 0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--jobs` below the number of cores gives the cores left over to threads within each run
/// (`summary.json` records them), and the results are the same bits whatever the split.
#[test]
fn cores_left_over_go_to_threads_within_each_run() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let dir = temp("threads");
    let study = study_file(&dir, SWEEP);
    let mut responses = Vec::new();
    for jobs in [1usize, 2] {
        let out = dir.join(format!("jobs-{jobs}"));
        let o = study_command("sweep", &study, &out, &["--jobs", &jobs.to_string()]);
        assert!(o.status.success(), "{}", text(&o));
        let runs = read_csv(&out.join("runs.csv"));
        assert_eq!(runs.len(), 4);
        for r in &runs {
            let summary = json(&out.join("runs").join(&r["run"]).join("summary.json"));
            assert_eq!(
                summary["threads"].as_u64().unwrap() as usize,
                (cores / jobs).max(1),
                "jobs {jobs} on {cores} cores"
            );
        }
        responses.push(
            runs.iter()
                .map(|r| r["response"].clone())
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(responses[0], responses[1]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn interrupted_sweep_resumes_without_repeating_or_losing_runs() {
    let dir = temp("resume");
    // 12 runs of a longer drop, one at a time, so that the sweep can be killed midway.
    let study = study_file(
        &dir,
        r#"repeats = 4
jobs = 1
[study.set]
"simulation.duration" = 12.0
[[study.parameters]]
path = "interactions[glass,steel].restitution"
values = [0.5, 0.7, 0.9]
name = "e"
"#,
    );
    let out = dir.join("out");
    let runs_dir = out.join("runs");
    let finals = || -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(&runs_dir)
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| !n.starts_with('.'))
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "sweep",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while finals().len() < 3 && started.elapsed() < Duration::from_secs(120) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().ok();
    child.wait().unwrap();
    let before = finals();
    assert!(!before.is_empty(), "no run finished before the kill");
    let interrupted = before.len() < 12;
    println!(
        "killed with {} of 12 runs finished{}",
        before.len(),
        if interrupted {
            ""
        } else {
            " (the sweep had already ended)"
        }
    );
    let mtime = |id: &str| -> SystemTime {
        std::fs::metadata(runs_dir.join(id).join("summary.json"))
            .unwrap()
            .modified()
            .unwrap()
    };
    let times: Vec<SystemTime> = before.iter().map(|id| mtime(id)).collect();
    // Every final folder is complete.
    for id in &before {
        assert!(runs_dir.join(id).join("point.json").exists(), "{id}");
    }

    let o = study_command("sweep", &study, &out, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let after = finals();
    assert_eq!(after.len(), 12, "{after:?}");
    for (id, t) in before.iter().zip(&times) {
        assert_eq!(mtime(id), *t, "{id} was run again");
    }
    // No temporary folders are left, and every run is in runs.csv once.
    let leftovers: Vec<String> = std::fs::read_dir(&runs_dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let rows = read_csv(&out.join("runs.csv"));
    let mut ids: Vec<&str> = rows.iter().map(|r| r["run"].as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), 12);
    assert_eq!(rows.len(), 12);
    assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
    let reused = rows.iter().filter(|r| r["reused"] == "true").count();
    assert_eq!(reused, before.len());
    let s = json(&out.join("study.json"));
    assert_eq!(s["runs"]["executed"], 12 - before.len());
    assert_eq!(s["runs"]["reused"], before.len());
    // Each point has all four of its runs in the statistics.
    for p in s["points"].as_array().unwrap() {
        assert_eq!(p["n"], 4, "{p}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// SIGTERM (as Slurm, systemd or `kill` send it) stops a sweep's run in flight with a checkpoint
/// instead of losing it: the sweep exits 143 naming what it kept, the stopped run is neither a
/// result nor a failure, and the same command resumes it to the bits of a sweep never stopped.
#[test]
fn sigterm_stops_a_sweep_with_a_checkpoint_and_the_same_command_resumes_it() {
    let dir = temp("sigterm");
    let study = study_file(
        &dir,
        r#"repeats = 2
jobs = 1
[study.set]
"simulation.duration" = 12.0
[[study.parameters]]
path = "interactions[glass,steel].restitution"
values = [0.5, 0.9]
name = "e"
"#,
    );
    let whole = dir.join("whole");
    let o = study_command("sweep", &study, &whole, &[]);
    assert!(o.status.success(), "{}", text(&o));

    let out = dir.join("out");
    let runs_dir = out.join("runs");
    let temporary = || -> Vec<PathBuf> {
        std::fs::read_dir(&runs_dir)
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .filter(|e| e.file_name().to_string_lossy().starts_with(".tmp-"))
                    .map(|e| e.path())
                    .collect()
            })
            .unwrap_or_default()
    };
    let child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "sweep",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A run in flight: its temporary folder holds a summary of a running run.
    let started = Instant::now();
    while !temporary().iter().any(|t| t.join("summary.json").exists())
        && started.elapsed() < Duration::from_secs(120)
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    let said = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(143), "{said}");
    assert!(said.contains("interrupted (SIGTERM)"), "{said}");
    let kept: Vec<PathBuf> = temporary()
        .into_iter()
        .filter(|t| repose::checkpoint::newest_valid(t).is_some())
        .collect();
    assert_eq!(
        kept.len(),
        1,
        "one run in flight, with a checkpoint: {said}"
    );
    assert!(
        said.contains("1 run(s) in flight stopped with a checkpoint"),
        "{said}"
    );
    // The stopped run is not in runs.csv as a failure (nor at all).
    let stopped = kept[0].file_name().unwrap().to_string_lossy()[5..].to_string();
    if out.join("runs.csv").exists() {
        let rows = read_csv(&out.join("runs.csv"));
        assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
        assert!(rows.iter().all(|r| r["run"] != stopped), "{rows:?}");
    }

    let o = study_command("sweep", &study, &out, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let resumed = json(&runs_dir.join(&stopped).join("summary.json"));
    assert!(
        resumed["resumed_at"]
            .as_array()
            .is_some_and(|a| a.len() == 1),
        "the stopped run was run again from zero, not resumed: {resumed:#}"
    );
    let rows = read_csv(&out.join("runs.csv"));
    let reference = read_csv(&whole.join("runs.csv"));
    assert_eq!(rows.len(), 4);
    assert_eq!(reference.len(), 4);
    for r in &rows {
        assert_eq!(r["status"], "ok", "{r:?}");
        let ours = json(&runs_dir.join(&r["run"]).join("summary.json"));
        let theirs = json(&whole.join("runs").join(&r["run"]).join("summary.json"));
        assert_eq!(
            ours["kinetic_energy"].as_f64().map(f64::to_bits),
            theirs["kinetic_energy"].as_f64().map(f64::to_bits),
            "{}",
            r["run"]
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dry_run_lists_the_runs_and_their_cost() {
    let dir = temp("dry");
    let study = study_file(&dir, &format!("run_time = \"2 s\"\n{SWEEP}"));
    let out = dir.join("out");
    let o = study_command("sweep", &study, &out, &["--dry-run", "-j", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for fragment in [
        "p000-r00",
        "p001-r01",
        "seed 1011",
        "e_pw = 0.9",
        "4 run(s)",
        "run_time in the study file",
        "about 4 s of wall time",
        "nothing was run",
    ] {
        assert!(t.contains(fragment), "missing {fragment:?} in\n{t}");
    }
    assert!(!out.exists(), "a dry run writes nothing");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dry_run_of_the_paper_study() {
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies/paper.toml");
    let out = temp("paper");
    let o = repose(&[
        "sweep",
        paper.to_str().unwrap(),
        "--dry-run",
        "--out",
        out.join("x").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for fragment in [
        "μ_pw = 0.1",
        "p003-r04",
        "repose calibrate",
        "design",
        "confirmation",
        "metal base",
        "pellet base",
        "whole file",
    ] {
        assert!(t.contains(fragment), "missing {fragment:?} in\n{t}");
    }
    let o = repose(&["calibrate", paper.to_str().unwrap(), "--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("(the estimate)"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&out);
}

/// The other shipped study files pass every check of a dry run (their cases are patched and
/// read as `repose run` would).
#[test]
fn dry_run_of_the_other_shipped_studies() {
    let studies = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies");
    let out = temp("shipped");
    for (file, mode, fragment) in [
        ("paper-quick.toml", "sweep", "μ_pw = 0.4"),
        ("paper-quick.toml", "calibrate", "(the estimate)"),
        ("time-step.toml", "sweep", "time_step_fraction = 0.1"),
        (
            "drop-height.toml",
            "sweep",
            "base = pellet-bed, drop_height = 75 mm",
        ),
    ] {
        let path = studies.join(file);
        let o = repose(&[
            mode,
            path.to_str().unwrap(),
            "--dry-run",
            "--out",
            out.join(file).to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{file}: {}", text(&o));
        assert!(
            text(&o).contains(fragment),
            "{file}: missing {fragment:?} in\n{}",
            text(&o)
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_study_files_exit_2_naming_the_key() {
    let dir = temp("bad");
    let cases: [(&str, &[&str]); 5] = [
        ("repaets = 2\n", &["repaets"]),
        (
            "[[study.parameters]]\npath = \"interactions[glass,copper].restitution\"\nvalues = [0.5]\n",
            &["{glass, copper}", "[glass,steel]", "study"],
        ),
        (
            "[[study.parameters]]\npath = \"contact.rolling_friction\"\nvalues = [0.5]\n",
            &["rolling_friction", "contact", "the patched case cannot run"],
        ),
        (
            "[[study.parameters]]\nname = \"e\"\npath = \"interactions[glass,steel].restitution\"\nvalues = [0.5, 1.5]\n",
            &["p001 (e = 1.5)", "restitution"],
        ),
        ("alpha = 2\n", &["study.alpha"]),
    ];
    for (body, fragments) in cases {
        let study = study_file(&dir, body);
        let o = repose(&["sweep", study.to_str().unwrap(), "--dry-run"]);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", text(&o));
        for f in fragments {
            assert!(
                text(&o).contains(f),
                "{body}: missing {f:?} in {}",
                text(&o)
            );
        }
    }
    let o = repose(&["sweep", "no/such/study.toml"]);
    assert_eq!(o.status.code(), Some(2));
    let study = study_file(&dir, SWEEP);
    let o = repose(&["calibrate", study.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("[calibration]"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn calibration_of_a_tiny_case_runs_end_to_end() {
    let dir = temp("calibrate");
    let study = study_file(
        &dir,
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
[[validation]]
name = "friction"
repeats = 2
[[validation.parameters]]
path = "interactions[glass,steel].sliding_friction"
values = [0.2, 0.4]
"#,
    );
    let out = dir.join("out");
    let o = study_command("calibrate", &study, &out, &[]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("estimate e_pw = "), "{t}");
    assert!(t.contains("simulations: 12"), "{t}");
    let s = json(&out.join("study.json"));
    let estimate = s["calibration"]["estimate"].as_f64().unwrap();
    assert!(estimate.is_finite(), "{s:#}");
    assert_eq!(s["simulations"], 12);
    // The estimate was on disk and on screen before the confirmation and validation ran.
    assert_eq!(json(&out.join("estimate.json")), s["calibration"]);
    assert!(
        t.contains("from 6 design run(s); confirmation and validation at the estimate next"),
        "{t}"
    );
    let runs = read_csv(&out.join("runs.csv"));
    assert_eq!(runs.len(), 12);
    let stages: Vec<&str> = runs.iter().map(|r| r["stage"].as_str()).collect();
    assert_eq!(stages.iter().filter(|s| **s == "design").count(), 6);
    assert_eq!(stages.iter().filter(|s| **s == "confirmation").count(), 2);
    assert_eq!(stages.iter().filter(|s| **s == "friction").count(), 4);
    // The confirmation runs used the estimate.
    let confirmation = runs.iter().find(|r| r["stage"] == "confirmation").unwrap();
    let point = json(
        &out.join("runs")
            .join(&confirmation["run"])
            .join("point.json"),
    );
    assert_eq!(point["parameters"]["e_pw"].as_f64(), Some(estimate));
    for f in [
        "design.csv",
        "validation.csv",
        "plot.svg",
        "plot.png",
        "report.html",
    ] {
        assert!(out.join(f).exists(), "no {f}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Fieller") && html.contains("<svg"), "report");
    // Resuming reuses every run, the estimate-dependent ones included.
    let o = repose(&[
        "calibrate",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(json(&out.join("study.json"))["runs"]["executed"], 0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Chromium's binary, if installed.
fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser", "google-chrome"] {
            let candidate = dir.join(name);
            if candidate.is_file() {
                return Some(candidate);
            }
        }
    }
    None
}

/// A study's report drawn by a browser. Ignored by a plain `cargo test`: `.ci/run` installs
/// Chromium and runs it with `-- --ignored`; run so without Chromium, it fails saying so.
#[test]
#[ignore = "needs Chromium (apt-get install chromium), as .ci/run installs it"]
fn report_renders_in_headless_chromium() {
    let browser = chromium().expect(
        "Chromium is not installed (Debian: apt-get install chromium); .ci/run installs it",
    );
    let dir = temp("chromium");
    let study = study_file(&dir, SWEEP);
    let out = dir.join("out");
    let o = study_command("sweep", &study, &out, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let report = out.join("report.html");
    let shot = dir.join("report.png");
    let profile = dir.join("profile");
    let mut child = Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            &format!("--user-data-dir={}", profile.display()),
            &format!("--screenshot={}", shot.display()),
            "--window-size=1200,1600",
            &format!("file://{}", report.display()),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(120) {
            child.kill().ok();
            panic!("Chromium did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(shot.exists(), "Chromium wrote no screenshot");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1200, 1600));
    let bytes = &buf[..info.buffer_size()];
    let channels = info.color_type.samples();
    // The page is drawn: a fair share of pixels is not white (text, tables, the plot).
    let dark = bytes
        .chunks(channels)
        .filter(|px| px.iter().take(3).any(|&c| c < 200))
        .count();
    let share = dark as f64 / (info.width * info.height) as f64;
    assert!(
        share > 0.01,
        "only {:.3} % of the screenshot is drawn",
        100.0 * share
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs headless Chromium on `page` in a window 1200 px wide, the page's scripts run, and
/// returns the DOM it ends with.
fn chromium_dom(browser: &Path, page: &Path, profile: &Path) -> String {
    let child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            &format!("--user-data-dir={}", profile.display()),
            "--window-size=1200,1600",
            "--dump-dom",
            &format!("file://{}", page.display()),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (done, wait) = std::sync::mpsc::channel();
    let pid = child.id();
    std::thread::spawn(move || done.send(child.wait_with_output()));
    match wait.recv_timeout(Duration::from_secs(120)) {
        Ok(o) => String::from_utf8_lossy(&o.unwrap().stdout).into_owned(),
        Err(_) => {
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
            panic!("Chromium did not finish within 120 s");
        }
    }
}

/// Reproduction: a Bayesian calibration's report in a window 1200 px wide showed its targets'
/// table cut at the right, the confirmation column behind a scroll bar, because no cell could
/// wrap. Drawn by Chromium, every table of a report with that table fits the page: no table
/// ends right of 1200 px and none is wider than the box that holds it.
#[test]
#[ignore = "needs Chromium (apt-get install chromium), as .ci/run installs it"]
fn report_tables_fit_1200_px_in_headless_chromium() {
    let browser = chromium().expect(
        "Chromium is not installed (Debian: apt-get install chromium); .ci/run installs it",
    );
    let dir = temp("chromium-wide");
    let mut html = repose::study::report::Html::new("calibration glass ball on steel");
    let header: Vec<String> = [
        "target",
        "measured",
        "predicted (95 % band)",
        "scatter SD",
        "runs",
        "confirmation at the posterior mean",
        "t-test",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let row = |name: &str, bad: bool| {
        (
            vec![
                format!("{name} (ball-drop-on-a-steel-plate, measurements.apex_after_impact)"),
                "0.019482 ± 4.800e-4 (n = 12)".to_string(),
                "0.019460 [0.018902, 0.020018]".to_string(),
                "2.153e-4".to_string(),
                "14 ok, 0 failed".to_string(),
                "0.019510 ± 1.204e-4 (n = 6)".to_string(),
                "Welch: t = 0.06123, p = 0.9524: consistent".to_string(),
            ],
            bad,
        )
    };
    html.table(
        &header,
        &[
            row("first rebound of the dropped glass ball", false),
            row("second rebound", true),
        ],
    );
    let page = dir.join("report.html");
    let measure = "<script>\n\
        const cut = [];\n\
        for (const t of document.querySelectorAll('table')) {\n\
          const r = t.getBoundingClientRect();\n\
          if (r.right > 1200) cut.push('a table ends at ' + r.right + ' px');\n\
          const box = t.parentElement;\n\
          if (box.scrollWidth > box.clientWidth + 1)\n\
            cut.push('a table ' + box.scrollWidth + ' px wide in a box of ' + box.clientWidth);\n\
        }\n\
        const page = document.documentElement.scrollWidth;\n\
        if (page > 1200) cut.push('the page is ' + page + ' px wide');\n\
        document.body.setAttribute('data-layout', cut.length ? cut.join('; ') : 'fits');\n\
        </script>\n</body>";
    std::fs::write(&page, html.finish().replace("</body>", measure)).unwrap();
    let dom = chromium_dom(&browser, &page, &dir.join("profile"));
    let layout = dom
        .split("data-layout=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .unwrap_or_else(|| panic!("Chromium ran no script: {dom}"));
    assert_eq!(layout, "fits", "{layout}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 11, defect 5: two study processes on one output folder, the second started once the
/// first holds the lock: the second exits 2 naming the first (which finishes every run); a lock
/// left by a killed process is recognised and taken over.
#[test]
fn one_study_process_per_output_folder() {
    let dir = temp("lock");
    let study = study_file(
        &dir,
        r#"repeats = 2
jobs = 1
[study.set]
"simulation.duration" = 30.0
[[study.parameters]]
path = "interactions[glass,steel].restitution"
values = [0.5, 0.9]
name = "e"
"#,
    );
    let out = dir.join("out");
    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_repose"))
            .args([
                "sweep",
                study.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let lock = out.join(".lock");
    let holds_lock = || std::fs::read_to_string(&lock).is_ok_and(|t| !t.is_empty());
    let first = spawn();
    let first_pid = first.id();
    // The second starts once the first holds the lock (its four runs take seconds), not after a
    // fixed pause that a fast machine outruns.
    let started = Instant::now();
    while !holds_lock() && started.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(2));
    }
    let second = spawn().wait_with_output().unwrap();
    let first = first.wait_with_output().unwrap();
    assert_eq!(second.status.code(), Some(2), "{}", text(&second));
    assert!(
        text(&second).contains(&format!("in use by process {first_pid}")),
        "{}",
        text(&second)
    );
    assert!(first.status.success(), "{}", text(&first));
    let rows = read_csv(&out.join("runs.csv"));
    assert_eq!(rows.len(), 4);
    assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");

    // Killed while it runs: the next process takes the lock over, saying so.
    let _ = std::fs::remove_dir_all(&out);
    let mut killed = spawn();
    let started = Instant::now();
    while !holds_lock() && started.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(5));
    }
    killed.kill().unwrap();
    killed.wait().unwrap();
    let o = study_command("sweep", &study, &out, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(&format!("left by process {}", killed.id()))
            && text(&o).contains("no longer running: taken over"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 11, defect 7: a finished sweep run again with another seed is refused with exit 2,
/// naming what differs (the seed), deleting nothing (an incomplete run folder included); the
/// dry run marks the changed runs; a changed base case is recognised too; a typo in the
/// response is refused before any run.
#[test]
fn a_changed_study_is_refused_naming_what_differs() {
    let dir = temp("changed");
    let study = study_file(&dir, SWEEP);
    let out = dir.join("out");
    let o = study_command("sweep", &study, &out, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    // One run made incomplete, as a crash would leave it.
    let incomplete = out.join("runs/p001-r01");
    std::fs::remove_file(incomplete.join("summary.json")).unwrap();
    let study = study_file(&dir, &SWEEP.replace("seed = 10", "seed = 11"));
    let o = study_command("sweep", &study, &out, &["-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("p000-r00: seed 10 -> 11"), "{t}");
    assert!(t.contains("nothing was deleted"), "{t}");
    assert!(
        incomplete.exists(),
        "the incomplete run was deleted before refusing"
    );
    let o = study_command("sweep", &study, &out, &["--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("[changed: seed 10 -> 11]"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("will refuse"), "{}", text(&o));
    // The base case's text changed: recognised by its fingerprint in point.json.
    let case = dir.join("ball.toml");
    let ball = std::fs::read_to_string(ball_case()).unwrap();
    std::fs::write(&case, &ball).unwrap();
    let with_case = |text: &str| {
        let path = dir.join("local.toml");
        std::fs::write(
            &path,
            format!("[study]\nname = \"tiny\"\nbase_case = 'ball.toml'\nresponse = \"kinetic_energy\"\n{text}"),
        )
        .unwrap();
        path
    };
    let local = with_case(SWEEP);
    let out2 = dir.join("out2");
    let o = study_command("sweep", &local, &out2, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(&case, ball.replace("duration = 0.04", "duration = 0.041")).unwrap();
    let o = study_command("sweep", &local, &out2, &["-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("the base case's text (fnv1a64:"),
        "{}",
        text(&o)
    );
    // A typo in the response: refused before anything runs.
    let typo = study_file(&dir, SWEEP);
    let text_of = std::fs::read_to_string(&typo).unwrap().replace(
        "response = \"kinetic_energy\"",
        "response = \"kinetik_energy\"",
    );
    std::fs::write(&typo, text_of).unwrap();
    let out3 = dir.join("out3");
    let o = study_command("sweep", &typo, &out3, &["-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("study.response") && text(&o).contains("did you mean 'kinetic_energy'"),
        "{}",
        text(&o)
    );
    assert!(
        !out3.join("runs").exists(),
        "a run was made before the typo was found"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The paths of the numbers in `v` (dotted keys, `[i]` for array entries), under `at`.
fn number_paths(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
    let join = |k: &str| {
        if at.is_empty() {
            k.to_string()
        } else {
            format!("{at}.{k}")
        }
    };
    match v {
        serde_json::Value::Number(_) => out.push(at),
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                number_paths(x, format!("{at}[{i}]"), out);
            }
        }
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                number_paths(x, join(k), out);
            }
        }
        _ => {}
    }
}

/// The cases whose real summaries are checked against the response outline: the ball (no
/// experiment), the reduced funnel test, and every case of cases/examples/ with an
/// `[experiment.*]` table (found, not listed, so that a new experiment's example is checked
/// too). Those that take more than about 10 s in the test profile on two cores are shortened
/// here (fewer particles: the summary holds the same keys), written into `dir`.
fn outline_cases(dir: &Path) -> Vec<PathBuf> {
    let shorten = |name: &str, text: String| match name {
        // 300 pellets: 12 s; 180 still leave a pile that the three methods measure.
        "funnel-small.toml" => text.replace("\ncount = 300\n", "\ncount = 180\n"),
        // 1000 spheres: 14 s; 400 still discharge with a steady part to fit.
        "hopper-discharge-spheres.toml" => text.replace("\ncount = 1000\n", "\ncount = 400\n"),
        _ => text,
    };
    let funnel = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cases/funnel-small.toml");
    let mut examples: Vec<PathBuf> = std::fs::read_dir(support::root().join("cases/examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "toml")
                && std::fs::read_to_string(p)
                    .unwrap()
                    .lines()
                    .any(|l| l.starts_with("[experiment."))
        })
        .collect();
    examples.sort();
    let mut cases = vec![PathBuf::from(ball_case())];
    for path in std::iter::once(funnel).chain(examples) {
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        let original = std::fs::read_to_string(&path).unwrap();
        let text = shorten(&name, original.clone());
        if text == original {
            cases.push(path);
        } else {
            let short = dir.join(&name);
            std::fs::write(&short, text).unwrap();
            cases.push(short);
        }
    }
    cases
}

/// Every number a real run writes into summary.json is a response the study check accepts, for
/// a run without an experiment and for a run of each experiment (the outline in
/// study/response.rs and each experiment's `LabTest::outline` follow the summary); each
/// top-level response an experiment declares is a number in its summary; a made-up key is
/// refused, at the top level and in `experiment`.
#[test]
fn every_number_of_a_real_summary_is_a_known_response() {
    use repose_lab::experiment::LabTest;
    let dir = temp("outline");
    let cases = outline_cases(&dir);
    let kinds: Vec<String> = cases
        .iter()
        .filter_map(|c| {
            repose_case::load(c)
                .unwrap()
                .experiment
                .map(|e| e.key().to_string())
        })
        .collect();
    for kind in [
        "funnel_repose",
        "lifting_cylinder",
        "rotating_drum",
        "hopper_discharge",
        "bulk_density",
    ] {
        assert!(
            kinds.iter().any(|k| k == kind),
            "no case of {kind}: {kinds:?}"
        );
    }
    for (i, case_path) in cases.iter().enumerate() {
        let out = dir.join(format!("run-{i}"));
        let o = repose(&[
            "run",
            case_path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ]);
        let label = case_path.display();
        assert!(o.status.success(), "{label}: {}", text(&o));
        let summary = json(&out.join("summary.json"));
        let mut paths = Vec::new();
        number_paths(&summary, String::new(), &mut paths);
        assert!(paths.len() > 15, "{label}: {paths:?}");
        let case = repose_case::load(case_path).unwrap();
        for p in &paths {
            assert_eq!(
                repose::study::response::check_response(p, &case),
                Ok(()),
                "{label}: {p}"
            );
        }
        if let Some(e) = &case.experiment {
            // The experiment measured what it measures, so its object holds its keys.
            assert!(
                paths.iter().any(|p| p.starts_with("experiment.")),
                "{label}"
            );
            for r in e.outline().responses.keys() {
                assert!(summary[r].is_number(), "{label}: {r} in {summary:#}");
                assert!(
                    repose_lab::experiment::experiments_writing(r).contains(&e.key()),
                    "{label}: {r}"
                );
            }
            let made_up = repose::study::response::check_response("experiment.no_such_key", &case);
            assert!(made_up.unwrap_err().contains("no_such_key"), "{label}");
        }
        let made_up = repose::study::response::check_response("no_such_response", &case);
        assert!(
            made_up.unwrap_err().contains("has no 'no_such_response'"),
            "{label}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A study on a hopper or bulk density case takes the response that case writes at the top level
/// (and one in its `experiment` object): the dry run passes the response check.
#[test]
fn a_study_of_a_hopper_or_a_bulk_density_takes_their_responses() {
    let dir = temp("lab-responses");
    for (case, response) in [
        ("hopper-discharge-spheres.toml", "mass_flow_rate"),
        (
            "hopper-discharge-spheres.toml",
            "experiment.beverloo.mass_flow_rate",
        ),
        ("bulk-density-spheres.toml", "bulk_density"),
        ("bulk-density-spheres.toml", "experiment.solid_fraction"),
    ] {
        let study = dir.join("lab.toml");
        std::fs::write(
            &study,
            format!(
                "[study]\nname = \"lab\"\nbase_case = '{}'\nresponse = \"{response}\"\n\
                 seed = 5\n[study.set]\n\"simulation.seed\" = 2\n",
                support::root().join("cases/examples").join(case).display()
            ),
        )
        .unwrap();
        let o = study_command("sweep", &study, &dir.join("out"), &["--dry-run"]);
        assert!(o.status.success(), "{case} {response}: {}", text(&o));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every study file of studies/ passes its dry run (its base cases build and its responses are
/// in their summaries' outlines): the pellet calibration's bulk-density target, whose response
/// `bulk_density` the outline did not know, was refused before any run.
#[test]
fn every_study_file_passes_its_dry_run() {
    let dir = temp("studies");
    let mut files: Vec<PathBuf> = std::fs::read_dir(support::root().join("studies"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 5, "{files:?}");
    for (i, f) in files.iter().enumerate() {
        let calibrates = std::fs::read_to_string(f)
            .unwrap()
            .lines()
            .any(|l| l.starts_with("[calibration]") || l.starts_with("[study.calibration]"));
        let command = if calibrates { "calibrate" } else { "sweep" };
        let o = study_command(command, f, &dir.join(i.to_string()), &["--dry-run"]);
        assert!(
            o.status.success(),
            "{} {command}: {}",
            f.display(),
            text(&o)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The ball case with checkpoints every 0.5 s of simulated time, written into `dir`.
fn checkpointed_ball(dir: &Path) -> PathBuf {
    let path = dir.join("ball-checkpoints.toml");
    let text = std::fs::read_to_string(ball_case()).unwrap()
        + "\n[output]\nstates = { every = 0.5 }\ncheckpoint = { every = 0.5 }\n";
    std::fs::write(&path, text).unwrap();
    path
}

/// A local study killed during a run that writes checkpoints resumes that run from its newest
/// checkpoint on the next start (the dry run says so), and the result is the same bits as an
/// uninterrupted study's.
#[test]
fn an_interrupted_run_resumes_from_its_checkpoint() {
    let dir = temp("checkpoint");
    let case = checkpointed_ball(&dir);
    let study = dir.join("ck.toml");
    let (whole, killed) = (dir.join("whole"), dir.join("killed"));
    // A run killed after its second checkpoint; on a machine fast enough to finish it first, the
    // same with a run four times as long (up to 768 s simulated), so that it always resumes.
    let mut duration = 12.0;
    loop {
        for d in [&whole, &killed] {
            let _ = std::fs::remove_dir_all(d);
        }
        std::fs::write(
            &study,
            format!(
                "[study]\nname = \"ck\"\nbase_case = '{}'\nresponse = \"kinetic_energy\"\njobs = 1\nseed = 5\n\
                 [study.set]\n\"simulation.duration\" = {duration:.1}\n",
                case.display()
            ),
        )
        .unwrap();
        let o = study_command("sweep", &study, &whole, &["-q"]);
        assert!(o.status.success(), "{}", text(&o));
        let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
            .args([
                "sweep",
                study.to_str().unwrap(),
                "--out",
                killed.to_str().unwrap(),
                "-q",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let checkpoints = killed.join("runs/.tmp-p000-r00/checkpoints");
        let started = Instant::now();
        while std::fs::read_dir(&checkpoints).map_or(0, |d| d.count()) < 2
            && started.elapsed() < Duration::from_secs(60)
            && child.try_wait().unwrap().is_none()
        {
            std::thread::sleep(Duration::from_millis(5));
        }
        child.kill().unwrap();
        child.wait().unwrap();
        if !killed.join("runs/p000-r00").exists() {
            break;
        }
        assert!(
            duration < 768.0,
            "even a run of {duration} s ended before it could be killed"
        );
        duration *= 4.0;
    }
    let o = study_command("sweep", &study, &killed, &["--dry-run"]);
    assert!(
        text(&o).contains("interrupted: resumes from its checkpoint step-"),
        "{}",
        text(&o)
    );
    let o = study_command("sweep", &study, &killed, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let a = json(&whole.join("runs/p000-r00/summary.json"));
    let b = json(&killed.join("runs/p000-r00/summary.json"));
    assert!(
        b["resumed_at"].as_array().is_some_and(|r| !r.is_empty()),
        "not resumed: {b:#}"
    );
    assert_eq!(physics(&a), physics(&b));
    assert_eq!(
        std::fs::read(whole.join("runs/p000-r00/states.csv")).unwrap(),
        std::fs::read(killed.join("runs/p000-r00/states.csv")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reproduction of a resumed sweep that averaged runs of an old and a new mesh: a sweep of
/// the ball case over a mesh floor (`floor.stl`), one of its runs not finished (its folder gone,
/// as when the sweep was stopped before it), the floor raised by 3 mm, and the sweep started
/// again. Each run's summary.json records what its mesh held; the sweep refuses (exit 2, naming
/// the file) before it runs or deletes anything, and goes on once the mesh is back.
#[test]
fn a_resumed_sweep_refuses_a_mesh_changed_since_its_runs_read_it() {
    let dir = temp("mesh-changed");
    let floor = |z: f64| {
        let v = |x: f64, y: f64| format!("      vertex {x} {y} {z}\n");
        let facet = |a: String, b: String, c: String| {
            format!("  facet normal 0 0 1\n    outer loop\n{a}{b}{c}    endloop\n  endfacet\n")
        };
        format!(
            "solid floor\n{}{}endsolid floor\n",
            facet(v(-40.0, -40.0), v(40.0, -40.0), v(40.0, 40.0)),
            facet(v(-40.0, -40.0), v(40.0, 40.0), v(-40.0, 40.0))
        )
    };
    let plate =
        r#"disk = { centre = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0], radius = "100 mm" }"#;
    let base = std::fs::read_to_string(ball_case()).unwrap();
    assert!(base.contains(plate));
    let case = dir.join("ball.toml");
    std::fs::write(
        &case,
        base.replace(plate, r#"mesh = { file = "floor.stl", scale = 0.001 }"#),
    )
    .unwrap();
    std::fs::write(dir.join("floor.stl"), floor(0.0)).unwrap();
    let study = dir.join("mesh.toml");
    std::fs::write(
        &study,
        r#"[study]
name = "mesh"
base_case = "ball.toml"
response = "kinetic_energy"
jobs = 1
[[study.parameters]]
name = "e"
path = "interactions[glass,steel].restitution"
values = [0.5, 0.9]
"#,
    )
    .unwrap();
    let out = dir.join("out");
    let o = study_command("sweep", &study, &out, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let runs = out.join("runs");
    let recorded = json(&runs.join("p000-r00/summary.json"));
    assert_eq!(
        recorded["inputs"]["floor.stl"]["bytes"],
        floor(0.0).len() as u64,
        "{recorded:#}"
    );
    std::fs::remove_dir_all(runs.join("p001-r00")).unwrap();
    std::fs::write(dir.join("floor.stl"), floor(3.0)).unwrap();
    let o = study_command("sweep", &study, &out, &["-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("p000-r00") && t.contains("floor.stl") && t.contains("changed"),
        "{t}"
    );
    assert!(
        runs.join("p000-r00/summary.json").exists(),
        "a run was deleted"
    );
    assert!(
        !runs.join("p001-r00").exists(),
        "a run was made with the new mesh"
    );
    std::fs::write(dir.join("floor.stl"), floor(0.0)).unwrap();
    let o = study_command("sweep", &study, &out, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(json(&out.join("study.json"))["runs"]["executed"], 1);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 27: study files that vary or calibrate something other than they say are refused
/// before any run (exit 2, naming the key): two parameters that write one case key (the same
/// pair of materials written in the other order), a parameter and `set` on one key, a
/// calibration whose `path = []` writes nothing, a `range` of three numbers (read as its first
/// two before), and a validation group that sets the calibrated key.
#[test]
fn study_files_that_vary_something_else_are_refused_before_any_run() {
    let dir = temp("something-else");
    let calibration = "[calibration]\npath = \"interactions[glass,steel].restitution\"\nrange = [0.4, 0.9]\npoints = 3\ntarget = { mean = 2e-5 }\n";
    let cases: [(&str, String, &str, &[&str]); 5] = [
        (
            "sweep",
            "[[study.parameters]]\npath = \"interactions[glass,steel].restitution\"\nvalues = [0.5, 0.9]\n[[study.parameters]]\npath = \"interactions[steel,glass].restitution\"\nvalues = [0.3]\n".into(),
            "study.parameters[1].path",
            &["write the same case key"],
        ),
        (
            "sweep",
            "set = { \"interactions[glass,steel].restitution\" = 0.5 }\n[[study.parameters]]\npath = \"interactions[glass,steel].restitution\"\nvalues = [0.5, 0.9]\n".into(),
            "study.parameters[0].path",
            &["study.set.interactions[glass,steel].restitution"],
        ),
        (
            "calibrate",
            calibration.replace("path = \"interactions[glass,steel].restitution\"", "path = []"),
            "calibration.path",
            &["no path"],
        ),
        (
            "calibrate",
            calibration.replace("[0.4, 0.9]", "[0.3, 0.5, 0.9]"),
            "calibration.range",
            &["3 number(s)", "[lower, upper]"],
        ),
        (
            "calibrate",
            format!(
                "{calibration}[[validation]]\nname = \"v\"\nset = {{ \"interactions[steel,glass].restitution\" = 0.5 }}\n"
            ),
            "validation[0].set.interactions[steel,glass].restitution",
            &["calibration.path"],
        ),
    ];
    for (i, (command, body, key, fragments)) in cases.iter().enumerate() {
        let study = study_file(&dir, body);
        let out = dir.join(format!("out{i}"));
        let o = study_command(command, &study, &out, &["-q"]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{body}: {t}");
        assert!(t.contains(&format!("{key}: ")), "{body}: no {key} in {t}");
        for f in fragments.iter() {
            assert!(t.contains(f), "{body}: no {f:?} in {t}");
        }
        assert!(!out.join("runs").exists(), "{body}: runs were made");
    }
    // Two calibrated paths that write one key, with no `set`: said once, not once more as if
    // compared with an empty `set`.
    let study = study_file(
        &dir,
        &calibration.replace(
            "path = \"interactions[glass,steel].restitution\"",
            "path = [\"interactions[glass,steel].restitution\", \"interactions[steel,glass].restitution\"]",
        ),
    );
    let o = study_command("calibrate", &study, &dir.join("twice"), &["-q"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert_eq!(t.matches("write the same case key").count(), 1, "{t}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The ball case with a `[[measurements]]` named `top` (the ball's highest centre), in `dir`.
fn measured_ball(dir: &Path) -> PathBuf {
    let case = dir.join("measured.toml");
    let text = std::fs::read_to_string(ball_case()).unwrap();
    std::fs::write(
        &case,
        format!("{text}\n[[measurements]]\nname = \"top\"\nfield = \"z\"\nacross = \"max\"\n"),
    )
    .unwrap();
    case
}

/// Issue 27: a `measurements.NAME` response with a typo was found only after every run (8
/// sweep runs, 28 calibration runs); it is now refused before the first, naming the key and
/// the measurement meant, in a sweep and in a calibration; the right name passes.
#[test]
fn a_misspelt_measurement_response_is_refused_before_any_run() {
    let dir = temp("measurement-typo");
    let case = measured_ball(&dir);
    let write = |response: &str| {
        let study = dir.join("m.toml");
        std::fs::write(
            &study,
            format!(
                "[study]\nname = \"m\"\nbase_case = '{}'\nresponse = \"{response}\"\n{SWEEP}\
                 [calibration]\npath = \"interactions[glass,steel].restitution\"\n\
                 range = [0.4, 0.9]\npoints = 3\ntarget = {{ mean = 0.01 }}\n",
                case.display()
            ),
        )
        .unwrap();
        study
    };
    let study = write("measurements.topp");
    for command in ["sweep", "calibrate"] {
        let out = dir.join(command);
        let o = study_command(command, &study, &out, &["-q"]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{command}: {t}");
        assert!(
            t.contains("study.response") && t.contains("did you mean 'top'"),
            "{command}: {t}"
        );
        assert!(!out.join("runs").exists(), "{command}: runs were made");
    }
    let study = write("measurements.top");
    let o = repose(&["sweep", study.to_str().unwrap(), "--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    // A base case without measurements says so.
    let plain = study_file(&dir, "").display().to_string();
    let text_of = std::fs::read_to_string(&plain).unwrap();
    std::fs::write(
        &plain,
        text_of.replace("\"kinetic_energy\"", "\"measurements.top\""),
    )
    .unwrap();
    let o = repose(&["sweep", &plain, "--dry-run"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("no [[measurements]]"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 27: `repose sweep /dev/zero` and `repose calibrate /dev/zero` read until memory ran
/// out; a study file must be a regular file of at most 16 MiB. A FIFO (which would block the
/// read) is refused the same way.
#[test]
fn a_study_file_that_is_a_device_or_a_pipe_is_refused_at_once() {
    let dir = temp("dev-zero");
    let fifo = dir.join("fifo.toml");
    let made = Command::new("mkfifo").arg(&fifo).status();
    let mut paths = vec![PathBuf::from("/dev/zero")];
    if made.is_ok_and(|s| s.success()) {
        paths.push(fifo);
    }
    for path in &paths {
        for command in ["sweep", "calibrate"] {
            let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
                .args([command, path.to_str().unwrap(), "--dry-run"])
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            let started = Instant::now();
            while child.try_wait().unwrap().is_none() {
                if started.elapsed() > Duration::from_secs(20) {
                    let _ = child.kill();
                    panic!("repose {command} {} is still reading", path.display());
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let o = child.wait_with_output().unwrap();
            let t = text(&o);
            assert_eq!(
                o.status.code(),
                Some(2),
                "{command} {}: {t}",
                path.display()
            );
            assert!(t.contains("not a regular file"), "{t}");
        }
    }
    // A study file over the cap is refused without reading it whole.
    let big = dir.join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(17 << 20).unwrap();
    let o = repose(&["sweep", big.to_str().unwrap(), "--dry-run"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("16 MiB"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 27: a parse error in a study file echoed its whole offending line (80–200 kB); it
/// now names the line and column and shows a long value as an excerpt.
#[test]
fn a_parse_error_quotes_no_long_line() {
    let dir = temp("long-line");
    let long = "x".repeat(100_000);
    for body in [
        format!("repeats = \"{long}\"\n"),
        format!("{long} = 1\n"),
        format!("name2 = [1, 2, {long}]\n"),
    ] {
        let study = study_file(&dir, &body);
        let o = repose(&["sweep", study.to_str().unwrap(), "--dry-run"]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{}", &t[..t.len().min(500)]);
        assert!(t.len() < 3000, "{} bytes: {}", t.len(), &t[..500]);
        assert!(t.contains("tiny.toml:5:"), "{t}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
