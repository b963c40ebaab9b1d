//! Checkpoint and restart (issue 11): a run stopped at any point and resumed, however often and
//! on however many threads, finishes with the outputs of a run that was never stopped, byte for
//! byte (`summary.json`: every value but the wall-clock times and the thread count). Also the
//! refusals (no checkpoint, another case), the fallback from a damaged checkpoint, a `kill -9` of
//! the binary, SIGTERM, and a rerun into a folder of a finished run (defect 2).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use repose::run::{Interruption, RunOptions, execute};
use serde_json::Value;

mod support;
use support::{json, repose, temp, text};

/// Multisphere pellets rained in at a rate into a box over a plate, with a sink below it: a
/// factory with pending bodies and retries, contacts with history, a sink that deletes. 0.15 s.
const RAIN: &str = r#"
[simulation]
duration = 0.15
time_step = "auto"
time_step_fraction = 0.2
seed = 7
sort_every = 300
[contact]
tangential = "mindlin-no-slip"
rolling = "epsd"
[materials.pellet]
density = "1227 kg/m^3"
youngs_modulus = "5 MPa"
poisson_ratio = 0.3
[materials.steel]
density = "7900 kg/m^3"
youngs_modulus = "193 GPa"
poisson_ratio = 0.3
[[interactions]]
materials = ["pellet", "pellet"]
restitution = 0.6
sliding_friction = 0.5
rolling_friction = 0.02
[[interactions]]
materials = ["pellet", "steel"]
restitution = 0.5
sliding_friction = 0.3
rolling_friction = 0.02
[shapes.p2]
pellet = { spheres = 2, sphere_diameter = "6 mm", length = "10 mm" }
[shapes.p3]
pellet = { spheres = 3, sphere_diameter = "6 mm", length = "14 mm" }
[[factories]]
name = "rain"
region = { box = { min = ["-20 mm", "-20 mm", "20 mm"], max = ["20 mm", "20 mm", "40 mm"] } }
count = 60
rate = "600 /s"
velocity = [0.0, 0.0, -0.5]
mix = [
    { shape = "p2", material = "pellet", fraction = 0.5 },
    { shape = "p3", material = "pellet", fraction = 0.5 },
]
[[sinks]]
name = "edge"
outside = { box = { min = ["-30 mm", "-30 mm", "-10 mm"], max = ["30 mm", "30 mm", "60 mm"] } }
[[walls]]
name = "plate"
material = "steel"
disk = { centre = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0], radius = "25 mm" }
[output]
states = { every = 0.01 }
vtk = { every = 0.03 }
"#;

fn write_case(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    fs::write(&path, body).unwrap();
    path
}

fn load(path: &Path) -> repose_case::Case {
    repose_case::load(path).unwrap_or_else(|e| panic!("{e}"))
}

fn options(out: &Path, threads: usize) -> RunOptions {
    RunOptions {
        out_dir: out.to_path_buf(),
        threads,
        ..RunOptions::default()
    }
}

/// Runs `case` into `out` stopping at each of `stops` in turn (resuming after each), then to the
/// end; threads cycle through `threads`.
fn run_in_stretches(case: &Path, out: &Path, stops: &[f64], threads: &[usize]) {
    for (k, stop) in stops.iter().map(Some).chain([None]).enumerate() {
        let opts = RunOptions {
            resume: k > 0,
            stop_at: stop.copied(),
            ..options(out, threads[k % threads.len()])
        };
        let outcome = execute(load(case), &opts).unwrap_or_else(|e| panic!("{e:#}"));
        let summary = json(&out.join("summary.json"));
        match stop {
            Some(t) => {
                assert_eq!(outcome.interrupted, Some(Interruption::StopAt));
                assert_eq!(summary["status"], "interrupted");
                assert_eq!(summary["interrupted_by"], "stop_at");
                assert!(summary["simulated_time"].as_f64().unwrap() >= *t);
            }
            None => assert_eq!(outcome.interrupted, None),
        }
    }
}

/// `summary.json` without what may differ between an interrupted and an uninterrupted run:
/// wall-clock times, the throughput, the thread count and the resume times.
fn comparable_summary(path: &Path) -> Value {
    let mut s = json(path);
    let o = s.as_object_mut().unwrap();
    for key in [
        "wall_time",
        "sphere_steps_per_second",
        "stage_times",
        "threads",
        "resumed_at",
    ] {
        o.remove(key);
    }
    if let Some(phases) = o
        .get_mut("experiment")
        .and_then(|e| e.get_mut("phases"))
        .and_then(Value::as_array_mut)
    {
        for p in phases {
            p.as_object_mut().unwrap().remove("wall_time");
        }
    }
    s
}

/// Every file under `dir` but the checkpoints, relative.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                if p.file_name().unwrap() != "checkpoints" {
                    stack.push(p);
                }
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// The two output folders hold the same files with the same bytes (summary.json as above).
fn assert_same_outputs(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(fa, fb, "the two runs wrote different files");
    for f in &fa {
        if f == Path::new("summary.json") {
            assert_eq!(
                comparable_summary(&a.join(f)),
                comparable_summary(&b.join(f)),
                "summary.json differs"
            );
        } else {
            assert!(
                fs::read(a.join(f)).unwrap() == fs::read(b.join(f)).unwrap(),
                "{} differs",
                f.display()
            );
        }
    }
    assert!(!fa.is_empty());
}

#[test]
fn a_factory_run_stopped_and_resumed_matches_the_uninterrupted_run_bit_for_bit() {
    let dir = temp("rain");
    let case = write_case(&dir, "rain", RAIN);
    let whole = dir.join("whole");
    execute(load(&case), &options(&whole, 2)).unwrap();
    let s = json(&whole.join("summary.json"));
    assert_eq!(s["status"], "completed");
    // The factory is still inserting at the first stops (60 at 600 /s: until 0.1 s), the sink
    // has deleted bodies by the end.
    assert_eq!(s["factories"][0]["inserted"], 60, "{s:#}");
    // Stops between insertions (every 1/600 s), one right after another, and late ones; thread
    // counts change at every stretch.
    let stretched = dir.join("stretched");
    run_in_stretches(
        &case,
        &stretched,
        &[0.0125, 0.0126, 0.047, 0.09, 0.13],
        &[1, 3, 2],
    );
    assert_same_outputs(&whole, &stretched);
    assert_eq!(
        json(&stretched.join("summary.json"))["resumed_at"]
            .as_array()
            .unwrap()
            .len(),
        5
    );
}

/// The funnel test, small: stops in the fill (while the generator inserts), in the discharge and
/// in the settling.
#[test]
fn a_funnel_test_stopped_in_each_phase_and_resumed_matches_the_uninterrupted_run() {
    funnel_in_stretches("funnel", "");
}

/// The same with resting particles: the rest counts, the resting flags and the wall contacts'
/// kept forces travel in the checkpoint, and the wake flags are cleared within each step. The
/// run's states differ from the run without resting, so particles did come to rest in it.
#[test]
fn a_funnel_test_with_resting_particles_resumes_bit_for_bit() {
    let resting = funnel_in_stretches("funnel-resting", "resting = {}\n");
    let dir = temp("funnel-awake");
    let case = write_case(&dir, "funnel", &small_funnel(""));
    let awake = dir.join("whole");
    execute(load(&case), &options(&awake, 2)).unwrap();
    let states = |d: &Path| fs::read(d.join("states.csv")).unwrap();
    assert!(
        states(&resting) != states(&awake),
        "resting = {{}} changed nothing: no particle came to rest"
    );
}

/// The small funnel test with 40 pellets, states every 0.05 s and the `simulation` lines
/// `extra`.
fn small_funnel(extra: &str) -> String {
    let text = fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/cases/funnel-small.toml"
    ))
    .unwrap()
    .replace("count = 300\n", "count = 40\n")
    .replace("\nseed = 1\n", &format!("\nseed = 1\n{extra}"))
    .replace(
        "vtk = { every = \"0.1 s\" }",
        "vtk = { every = \"0.1 s\" }\nstates = { every = \"0.05 s\" }",
    );
    assert!(extra.is_empty() || text.contains(extra));
    text
}

/// [`small_funnel`] run whole and in stretches (stops in the fill, the discharge and the settle;
/// 3, then 1 thread), with the same outputs; returns the whole run's folder.
fn funnel_in_stretches(tag: &str, extra: &str) -> PathBuf {
    let dir = temp(tag);
    let case = write_case(&dir, "funnel", &small_funnel(extra));
    let whole = dir.join("whole");
    execute(load(&case), &options(&whole, 2)).unwrap();
    let s = json(&whole.join("summary.json"));
    let phases = s["experiment"]["phases"].as_array().unwrap().clone();
    assert_eq!(phases.len(), 3, "{s:#}");
    let mid = |p: &Value| 0.5 * (p["start"].as_f64().unwrap() + p["end"].as_f64().unwrap());
    let stops = [
        0.3 * phases[0]["end"].as_f64().unwrap(),
        mid(&phases[1]),
        mid(&phases[2]),
    ];
    let stretched = dir.join("stretched");
    run_in_stretches(&case, &stretched, &stops, &[3, 1]);
    assert_same_outputs(&whole, &stretched);
    whole
}

#[test]
fn a_damaged_newest_checkpoint_falls_back_to_the_previous_one() {
    let dir = temp("damaged");
    let case = write_case(
        &dir,
        "rain",
        &format!("{RAIN}checkpoint = {{ every = 0.02 }}\n"),
    );
    let whole = dir.join("whole");
    execute(load(&case), &options(&whole, 1)).unwrap();
    let out = dir.join("out");
    let opts = RunOptions {
        stop_at: Some(0.07),
        ..options(&out, 2)
    };
    execute(load(&case), &opts).unwrap();
    // The newest two are kept: the one at the stop and the scheduled one before it.
    let list = repose::checkpoint::list(&out);
    assert_eq!(list.len(), 2, "{list:?}");
    assert_eq!(
        repose::checkpoint::newest_valid(&out).as_ref(),
        Some(&list[0])
    );
    // Cut the newest short, as a kill during a copy would: it no longer verifies.
    let bytes = fs::read(&list[0]).unwrap();
    fs::write(&list[0], &bytes[..bytes.len() / 2]).unwrap();
    assert_eq!(
        repose::checkpoint::newest_valid(&out).as_ref(),
        Some(&list[1])
    );
    // One flipped bit in the previous one's engine state is caught by the checksum too.
    let mut other = fs::read(&list[1]).unwrap();
    let at = other.len() - 100;
    let good = other.clone();
    other[at] ^= 1;
    fs::write(&list[1], &other).unwrap();
    assert_eq!(repose::checkpoint::newest_valid(&out), None);
    fs::write(&list[1], &good).unwrap();
    let resumed = execute(
        load(&case),
        &RunOptions {
            resume: true,
            ..options(&out, 3)
        },
    )
    .unwrap();
    assert!(
        resumed
            .summary
            .warnings
            .iter()
            .any(|w| w.contains("damaged")),
        "{:?}",
        resumed.summary.warnings
    );
    assert_same_outputs_but_warnings(&whole, &out);
}

/// As [`assert_same_outputs`], with the warnings of summary.json left out.
fn assert_same_outputs_but_warnings(a: &Path, b: &Path) {
    for d in [a, b] {
        let path = d.join("summary.json");
        let mut s = json(&path);
        s.as_object_mut().unwrap().remove("warnings");
        fs::write(&path, serde_json::to_string_pretty(&s).unwrap()).unwrap();
    }
    assert_same_outputs(a, b);
}

#[test]
fn resume_is_refused_without_a_checkpoint_and_for_another_case() {
    let dir = temp("refused");
    let case = write_case(&dir, "rain", RAIN);
    let out = dir.join("out");
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("holds no complete checkpoint"),
        "{}",
        text(&o)
    );
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--stop-at",
        "0.02",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let changed = write_case(&dir, "rain", &RAIN.replace("seed = 7", "seed = 8"));
    let o = repose(&[
        "run",
        changed.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("the case differs") && t.contains("seed = 7") && t.contains("seed = 8"),
        "{t}"
    );
    // Nothing was touched: the interrupted run still resumes with its own case.
    let case = write_case(&dir, "rain", RAIN);
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(json(&out.join("summary.json"))["status"], "completed");
}

/// A case that runs for a few seconds of wall-clock time, with checkpoints.
fn long_case(dir: &Path) -> PathBuf {
    let body = RAIN
        .replace("duration = 0.15", "duration = 4.0")
        .replace("count = 60", "count = 30")
        .replace("states = { every = 0.01 }", "states = { every = 0.05 }")
        .replace(
            "vtk = { every = 0.03 }",
            "vtk = { every = 0.5 }\ncheckpoint = { every = 0.05 }",
        );
    write_case(dir, "long", &body)
}

/// Waits until `path` exists (at most 60 s).
fn wait_for(what: impl Fn() -> bool) {
    let start = Instant::now();
    while !what() {
        assert!(start.elapsed() < Duration::from_secs(60), "timed out");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_killed_binary_resumes_from_its_checkpoint_and_a_rerun_never_reads_as_finished() {
    let dir = temp("kill");
    let case = long_case(&dir);
    let whole = dir.join("whole");
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        whole.to_str().unwrap(),
        "-q",
        "-j",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // Defect 2: a finished run in the folder, then a new run into it killed early: the folder
    // must not read as finished (the old summary said "completed").
    let out = dir.join("out");
    fs::create_dir_all(&out).unwrap();
    fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(json(&out.join("summary.json"))["status"], "completed");
    let started = std::time::SystemTime::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
            "-j",
            "1",
        ])
        .spawn()
        .unwrap();
    // Two checkpoints of the new run (those of the finished run are older).
    let new = |p: &PathBuf| {
        fs::metadata(p)
            .and_then(|m| m.modified())
            .is_ok_and(|t| t >= started)
    };
    wait_for(|| {
        repose::checkpoint::list(&out)
            .iter()
            .filter(|p| new(p))
            .count()
            >= 2
    });
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let s = json(&out.join("summary.json"));
    assert_eq!(
        s["status"], "running",
        "a killed run reads as finished: {s:#}"
    );
    assert_eq!(fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "-q",
        "-j",
        "3",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    fs::remove_file(out.join("notes.txt")).unwrap();
    assert_same_outputs(&whole, &out);
}

#[test]
fn sigterm_writes_a_checkpoint_and_exits_143() {
    let dir = temp("term");
    let case = long_case(&dir);
    let whole = dir.join("whole");
    execute(load(&case), &options(&whole, 2)).unwrap();
    let out = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(|| !repose::checkpoint::list(&out).is_empty());
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "{}", text(&o));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["status"], "interrupted");
    assert_eq!(s["interrupted_by"], "SIGTERM");
    let reached = s["simulated_time"].as_f64().unwrap();
    assert!(reached > 0.0 && reached < 4.0);
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_outputs(&whole, &out);
}

/// Rewrites the build recorded in checkpoint `path` (and its checksum), as another build would
/// have written it.
fn rebuild_header(path: &Path, build: &str) {
    let bytes = fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    let mut header: Value = serde_json::from_slice(&bytes[20..20 + n]).unwrap();
    header["build"] = Value::from(build);
    let json = serde_json::to_vec(&header).unwrap();
    let mut out = bytes[..12].to_vec();
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&bytes[20 + n..bytes.len() - 4]);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    fs::write(path, out).unwrap();
}

#[test]
fn another_build_is_refused_unless_allowed() {
    let dir = temp("build");
    let case = write_case(&dir, "rain", RAIN);
    let out = dir.join("out");
    let c = case.to_str().unwrap();
    let o = out.to_str().unwrap();
    let stop = repose(&["run", c, "--out", o, "--stop-at", "0.03", "-q"]);
    assert_eq!(stop.status.code(), Some(0), "{}", text(&stop));
    let newest = repose::checkpoint::newest_valid(&out).unwrap();
    rebuild_header(&newest, "0.0.9 (git 1234567)");
    assert!(repose::checkpoint::newest_valid(&out).is_some());
    let refused = repose(&["run", c, "--out", o, "--resume", "-q"]);
    assert_eq!(refused.status.code(), Some(2), "{}", text(&refused));
    let t = text(&refused);
    assert!(
        t.contains("the build differs") && t.contains("0.0.9 (git 1234567)"),
        "{t}"
    );
    let allowed = repose(&["run", c, "--out", o, "--resume", "--allow-other-build"]);
    assert_eq!(allowed.status.code(), Some(0), "{}", text(&allowed));
    assert!(
        text(&allowed).contains("will not be bitwise"),
        "{}",
        text(&allowed)
    );
    let s = json(&out.join("summary.json"));
    assert_eq!(s["status"], "completed");
    assert!(
        s["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("another build")),
        "{s:#}"
    );
}

/// Defect 2: a fresh run into a folder of another run removes that run's outputs (those its
/// summary.json lists and the known ones) and nothing else.
#[test]
fn a_fresh_run_removes_the_previous_runs_outputs_and_nothing_else() {
    let dir = temp("supersede");
    let first = write_case(
        &dir,
        "first",
        &RAIN
            .replace(
                "states = { every = 0.01 }",
                "states = { every = 0.01, file = \"old.csv\" }",
            )
            .replace(
                "vtk = { every = 0.03 }",
                "vtk = { every = 0.03, folder = \"frames\" }\ncheckpoint = { every = 0.05 }",
            ),
    );
    let out = dir.join("out");
    execute(load(&first), &options(&out, 1)).unwrap();
    assert!(out.join("old.csv").exists() && out.join("frames/particles_000001.vtu").exists());
    assert!(!repose::checkpoint::list(&out).is_empty());
    fs::write(out.join("frames/mine.txt"), "mine").unwrap();
    fs::write(out.join("notes.csv"), "mine").unwrap();
    let second = write_case(
        &dir,
        "second",
        &RAIN
            .replace("vtk = { every = 0.03 }\n", "")
            .replace("duration = 0.15", "duration = 0.02"),
    );
    execute(load(&second), &options(&out, 1)).unwrap();
    let mut left: Vec<String> = files(&out)
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    left.sort();
    assert_eq!(
        left,
        [
            ".lock",
            "case.resolved.toml",
            "frames/mine.txt",
            "notes.csv",
            "states.csv",
            "summary.json"
        ]
    );
    assert!(repose::checkpoint::list(&out).is_empty());
}

/// A checkpoint whose checksum matches but whose engine state was altered (a bit flipped, or a
/// byte set to 0xFF, at 40 places spread over it) is refused with a sentence or resumed — never a
/// panic, an abort or a hang (each resume takes one step).
#[test]
fn altered_engine_states_are_refused_or_resumed_never_a_panic() {
    let dir = temp("altered");
    let case = write_case(&dir, "rain", RAIN);
    let base = dir.join("base");
    let opts = RunOptions {
        stop_at: Some(0.03),
        ..options(&base, 2)
    };
    execute(load(&case), &opts).unwrap();
    let path = repose::checkpoint::newest_valid(&base).unwrap();
    let name = path.file_name().unwrap().to_owned();
    let bytes = fs::read(&path).unwrap();
    let n = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    let engine = 20 + n + 8..bytes.len() - 4;
    let (mut refused, mut resumed) = (0, 0);
    let mut state = 12345u64;
    for k in 0..40 {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let at = engine.start + (state >> 33) as usize % engine.len();
        let mut altered = bytes[..bytes.len() - 4].to_vec();
        if k % 2 == 0 {
            altered[at] ^= 1 << (k % 8);
        } else {
            altered[at] = 0xFF;
        }
        let crc = crc32fast::hash(&altered);
        altered.extend_from_slice(&crc.to_le_bytes());
        let out = dir.join(format!("try-{k}"));
        fs::create_dir_all(out.join("checkpoints")).unwrap();
        for f in ["states.csv", "summary.json", "case.resolved.toml"] {
            fs::copy(base.join(f), out.join(f)).unwrap();
        }
        fs::write(out.join("checkpoints").join(&name), &altered).unwrap();
        let opts = RunOptions {
            resume: true,
            stop_at: Some(0.0),
            ..options(&out, 1)
        };
        match execute(load(&case), &opts) {
            Ok(_) => resumed += 1,
            Err(e) => {
                assert!(
                    e.downcast_ref::<repose::run::ResumeRefused>().is_some(),
                    "{e:#}"
                );
                refused += 1;
            }
        }
        let _ = fs::remove_dir_all(&out);
    }
    eprintln!("{refused} refused, {resumed} resumed");
    assert_eq!(refused + resumed, 40);
    assert!(refused > 0, "no alteration was caught");
}

/// A glass ball from a particle file (`balls.csv`) dropped onto a mesh floor (`floor.stl`, in
/// millimetres): a case that reads two files besides itself.
const MESH_DROP: &str = r#"
[simulation]
duration = 0.05
time_step = "auto"
seed = 1
[contact]
tangential = "mindlin-no-slip"
rolling = "constant-torque"
[materials.glass]
density = "2500 kg/m^3"
youngs_modulus = "10 MPa"
poisson_ratio = 0.25
[materials.steel]
density = "7900 kg/m^3"
youngs_modulus = "193 GPa"
poisson_ratio = 0.3
[[interactions]]
materials = ["glass", "glass"]
restitution = 0.8
sliding_friction = 0.4
rolling_friction = 0.01
[[interactions]]
materials = ["glass", "steel"]
restitution = 0.6
sliding_friction = 0.3
rolling_friction = 0.01
[[particle_files]]
file = "balls.csv"
material = "glass"
[[walls]]
name = "floor"
material = "steel"
mesh = { file = "floor.stl", scale = 0.001 }
[output]
states = { every = 0.01 }
"#;

/// An ASCII STL square floor 80 mm wide at height `z` [mm], of two triangles.
fn floor_stl(z: f64) -> String {
    let facet = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        let v = |p: [f64; 2]| format!("      vertex {} {} {z}\n", p[0], p[1]);
        format!(
            "  facet normal 0 0 1\n    outer loop\n{}{}{}    endloop\n  endfacet\n",
            v(a),
            v(b),
            v(c)
        )
    };
    format!(
        "solid floor\n{}{}endsolid floor\n",
        facet([-40.0, -40.0], [40.0, -40.0], [40.0, 40.0]),
        facet([-40.0, -40.0], [40.0, 40.0], [-40.0, 40.0])
    )
}

/// `repose run CASE --out OUT` with `extra`, as the command line runs it.
fn run_cli(case: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ];
    args.extend_from_slice(extra);
    repose(&args)
}

/// The reproduction of a mesh changed between `--stop-at` and `--resume`: the run resumed
/// silently with the new floor (its ball ended 9.06 mm up instead of 6.02). The files a case
/// reads are fingerprinted in the checkpoint and in summary.json; a mesh or particle file that
/// changed is refused with exit 2 naming it, and the run resumes once it is back as it was.
#[test]
fn a_mesh_or_particle_file_changed_between_stop_and_resume_is_refused() {
    let dir = temp("inputs-changed");
    let case = write_case(&dir, "drop", MESH_DROP);
    let floor = floor_stl(0.0);
    fs::write(dir.join("floor.stl"), &floor).unwrap();
    let balls = "x,y,z,vx,vy,vz,wx,wy,wz,radius\n0,0,0.01,0,0,0,0,0,0,0.005\n";
    fs::write(dir.join("balls.csv"), balls).unwrap();
    let whole = dir.join("whole");
    let o = run_cli(&case, &whole, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let inputs = &json(&whole.join("summary.json"))["inputs"];
    assert_eq!(
        inputs["floor.stl"]["bytes"],
        floor.len() as u64,
        "{inputs:#}"
    );
    assert_eq!(
        inputs["balls.csv"]["bytes"],
        balls.len() as u64,
        "{inputs:#}"
    );
    for f in ["floor.stl", "balls.csv"] {
        let sha = inputs[f]["sha256"].as_str().unwrap();
        assert!(
            sha.len() == 64 && sha.bytes().all(|b| b.is_ascii_hexdigit()),
            "{sha}"
        );
    }

    let out = dir.join("out");
    let o = run_cli(&case, &out, &["--stop-at", "0.01"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // The floor raised by 3 mm: the resolved case (which holds its path) is the same.
    fs::write(dir.join("floor.stl"), floor_stl(3.0)).unwrap();
    let o = run_cli(&case, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("floor.stl") && t.contains("walls[0].mesh.file") && t.contains("changed"),
        "{t}"
    );
    assert_eq!(json(&out.join("summary.json"))["status"], "interrupted");
    fs::write(dir.join("floor.stl"), &floor).unwrap();
    // A comment added to the particle file changes no row, but the file is not the one read.
    fs::write(dir.join("balls.csv"), format!("# moved\n{balls}")).unwrap();
    let o = run_cli(&case, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("balls.csv") && text(&o).contains("changed"),
        "{}",
        text(&o)
    );
    fs::write(dir.join("balls.csv"), balls).unwrap();
    let o = run_cli(&case, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_same_outputs(&whole, &out);
}

/// The two reproductions of a resume that trusted its outputs: a states.csv replaced by a longer
/// file kept its garbage prefix, and a deleted `vtk/` resumed to "completed" with frames missing
/// from particles.pvd. Both are refused with exit 2 naming the output, before anything is
/// written; put back, the run resumes to the uninterrupted run's bytes.
#[test]
fn a_resume_refuses_outputs_changed_since_the_checkpoint() {
    let dir = temp("outputs-changed");
    let case = write_case(&dir, "rain", RAIN);
    let whole = dir.join("whole");
    execute(load(&case), &options(&whole, 2)).unwrap();
    let out = dir.join("out");
    let o = run_cli(&case, &out, &["--stop-at", "0.07"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let states = out.join("states.csv");
    let kept = fs::read(&states).unwrap();
    fs::write(&states, vec![b'#'; kept.len() + 4000]).unwrap();
    let o = run_cli(&case, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("states.csv") && t.contains("not as the checkpoint left it"),
        "{t}"
    );
    assert_eq!(json(&out.join("summary.json"))["status"], "interrupted");
    // A states.csv cut short is refused too.
    fs::write(&states, &kept[..kept.len() - 10]).unwrap();
    let o = run_cli(&case, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    fs::write(&states, &kept).unwrap();

    fs::rename(out.join("vtk"), dir.join("vtk-moved")).unwrap();
    let o = run_cli(&case, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("vtk") && t.contains("missing"), "{t}");
    assert!(
        !out.join("vtk").exists(),
        "the refused resume made a new series"
    );
    fs::rename(dir.join("vtk-moved"), out.join("vtk")).unwrap();
    // One frame gone is enough.
    let frame = out.join("vtk/particles_000001.vtu");
    let bytes = fs::read(&frame).unwrap();
    fs::remove_file(&frame).unwrap();
    let o = run_cli(&case, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("particles_000001.vtu is missing"),
        "{}",
        text(&o)
    );
    fs::write(&frame, bytes).unwrap();

    let o = run_cli(&case, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_same_outputs(&whole, &out);
}

/// `repose run` with `args`, killed (and the test failed) if it has not ended within `limit`:
/// a resume that blocks fails rather than hangs.
fn repose_within(args: &[&str], limit: Duration) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!("repose {args:?} ran past {limit:?}: {}", text(&o));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// The reproduction of a named pipe as the newest checkpoint, which blocked `--resume` (and
/// swallowed the first SIGTERM), and of a checkpoint linked to /dev/zero, read until memory ran
/// out. Only regular files are read as checkpoints, and none beyond the memory available: each
/// is skipped with a warning and the run resumes from the newest valid one, within seconds.
#[test]
fn a_pipe_a_device_or_a_huge_file_as_the_newest_checkpoint_is_skipped() {
    let dir = temp("not-regular");
    let case = write_case(
        &dir,
        "rain",
        &format!("{RAIN}checkpoint = {{ every = 0.02 }}\n"),
    );
    let whole = dir.join("whole");
    execute(load(&case), &options(&whole, 1)).unwrap();
    let out = dir.join("out");
    let o = run_cli(&case, &out, &["--stop-at", "0.07"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let folder = out.join("checkpoints");
    let pipe = folder.join("step-999999999999.ckpt");
    let made = Command::new("mkfifo").arg(&pipe).status().unwrap();
    assert!(made.success());
    std::os::unix::fs::symlink("/dev/zero", folder.join("step-999999999998.ckpt")).unwrap();
    // A sparse file beyond the cap: refused by its length, not read. The cap follows the memory
    // available, which other tests running beside this one move between this process and the
    // command's: twice the cap seen here is beyond the command's.
    let huge = fs::File::create(folder.join("step-999999999997.ckpt")).unwrap();
    huge.set_len(2 * repose::checkpoint::max_bytes()).unwrap();
    drop(huge);
    let args = [
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
    ];
    let o = repose_within(&args, Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let t = text(&o);
    for why in ["a named pipe", "a symbolic link", "larger than"] {
        assert!(t.contains(why), "no warning with '{why}': {t}");
    }
    let s = json(&out.join("summary.json"));
    assert_eq!(s["status"], "completed");
    assert_eq!(s["resumed_at"].as_array().map(Vec::len), Some(1), "{s:#}");
    assert_same_outputs_but_warnings(&whole, &out);
}

/// The reproduction of another case's checkpoint as the newest in the folder, which refused a
/// resume although a valid older checkpoint of this case was there: the resume goes on from
/// that one, with a warning naming the skipped file; only when none fits is it refused.
#[test]
fn another_cases_newest_checkpoint_is_skipped_for_this_cases_older_one() {
    let dir = temp("other-newest");
    let case = write_case(&dir, "rain", RAIN);
    let whole = dir.join("whole");
    execute(load(&case), &options(&whole, 1)).unwrap();
    let out = dir.join("out");
    let o = run_cli(&case, &out, &["--stop-at", "0.04"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let other_case = write_case(&dir, "other", &RAIN.replace("seed = 7", "seed = 8"));
    let other = dir.join("other-out");
    let o = run_cli(&other_case, &other, &["--stop-at", "0.08"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let theirs = repose::checkpoint::list(&other)[0].clone();
    let planted = out.join("checkpoints").join(theirs.file_name().unwrap());
    fs::copy(&theirs, &planted).unwrap();
    assert_eq!(repose::checkpoint::list(&out)[0], planted);
    // Without -q, which keeps the warnings to summary.json.
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains(&planted.display().to_string()) && t.contains("another case"),
        "{t}"
    );
    assert_same_outputs_but_warnings(&whole, &out);
}
