//! The property-based campaign of issue 27 over output folders: symbolic links planted at random
//! subsets of the names a run writes (into an empty folder, or over a finished run's outputs),
//! leading to files, folders or nowhere, are always refused (exit 2) and what they lead to is
//! never written; and runs started together on one folder never mix it: while one holds the
//! folder every other run, resume and study is refused naming it, and of runs started at once
//! the folder ends with the outputs of one of them, whole. The default suite tries a few cases
//! (seconds); the `#[ignore]`d `_long` tests many more (docs/validation.md, "Reliability").

use std::os::unix::fs::symlink;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

mod support;
use support::{json, temp, text};

/// One glass ball dropped on a steel plate (232 steps): states into `sub/s.csv`, VTK frames,
/// checkpoints. `SEED`, `DURATION` and the outputs' interval `EVERY` are replaced.
const BALL: &str = r#"[simulation]
duration = DURATION
time_step = "auto"
seed = SEED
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
materials = ["glass", "steel"]
restitution = 0.6
sliding_friction = 0.3
[[interactions]]
materials = ["glass", "glass"]
restitution = 0.6
sliding_friction = 0.3
[shapes.ball]
spheres = [[0.0, 0.0, 0.0, "5 mm"]]
[[particles]]
shape = "ball"
material = "glass"
position = ["0 mm", "0 mm", "10 mm"]
velocity = [SEED, 0, 0]
[[walls]]
name = "plate"
material = "steel"
disk = { centre = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0], radius = "100 mm" }
[output]
states = { every = EVERY, file = "sub/s.csv" }
vtk = { every = EVERY }
checkpoint = { every = EVERY }
"#;

/// The names a run of `BALL` writes (with `--export-geometry`), and whether each is a folder.
/// A name inside a folder of the list is planted only when that folder is not a link itself.
const NAMES: [(&str, bool); 13] = [
    ("summary.json", false),
    ("summary.json.tmp", false),
    ("case.resolved.toml", false),
    (".lock", false),
    ("checkpoints", true),
    ("geometry", true),
    ("geometry/plate.stl", false),
    ("sub", true),
    ("sub/s.csv", false),
    ("vtk", true),
    ("vtk/particles.pvd", false),
    ("vtk/walls.pvd", false),
    ("vtk/particles_000000.vtu", false),
];

/// `BALL` with `seed` and `duration` (outputs every 5 ms, or every 10⁵ s for a long run that
/// holds a folder), written into `dir`.
fn case(dir: &Path, seed: u32, duration: &str) -> String {
    let path = dir.join(format!("ball-{seed}.toml"));
    let every = if duration == "1e6" { "1e5" } else { "0.005" };
    let text = BALL
        .replace("SEED", &seed.to_string())
        .replace("DURATION", duration)
        .replace("EVERY", every);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn start(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn run(case: &str, out: &Path) -> Output {
    let out = out.display().to_string();
    start(&["run", case, "--out", &out, "-q", "--export-geometry"])
        .wait_with_output()
        .unwrap()
}

/// What a link leads to: 0 a file, 1 a folder with a file in it, 2 nothing.
fn plant_target(dir: &Path, k: usize, kind: u8) -> PathBuf {
    let v = dir.join(format!("target-{k}"));
    match kind % 3 {
        0 => std::fs::write(&v, format!("target {k}")).unwrap(),
        1 => {
            std::fs::create_dir_all(&v).unwrap();
            std::fs::write(v.join("inside"), format!("target {k}")).unwrap();
        }
        _ => {}
    }
    v
}

/// Everything under `v` (or its absence), to compare before and after.
fn snapshot(v: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut all = Vec::new();
    if v.is_dir() {
        for e in std::fs::read_dir(v).unwrap() {
            let p = e.unwrap().path();
            all.extend(snapshot(&p));
        }
        all.push((v.to_path_buf(), b"folder".to_vec()));
    } else if let Ok(bytes) = std::fs::read(v) {
        all.push((v.to_path_buf(), bytes));
    }
    all.sort();
    all
}

/// Links at the names `chosen` picks out of [`NAMES`] (over a finished run when `previous`),
/// leading to targets of `kinds`: the run is refused naming a link, and no target changes; with
/// none chosen, the run completes.
fn links_case(dir: &Path, chosen: u16, kinds: &[u8], previous: bool) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let c = case(dir, 1, "0.012");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    if previous {
        let o = run(&c, &out);
        assert!(o.status.success(), "{}", text(&o));
    }
    let mut planted: Vec<&str> = Vec::new();
    let mut targets = Vec::new();
    for (k, (name, _)) in NAMES.iter().enumerate() {
        if chosen & (1 << k) == 0 {
            continue;
        }
        // Inside a folder that is itself a link: already refused there.
        if planted.iter().any(|p| name.starts_with(&format!("{p}/"))) {
            continue;
        }
        let at = out.join(name);
        if let Some(parent) = at.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        if at.is_dir() {
            std::fs::remove_dir_all(&at).unwrap();
        } else if std::fs::symlink_metadata(&at).is_ok() {
            std::fs::remove_file(&at).unwrap();
        }
        let v = plant_target(dir, k, kinds[k % kinds.len()]);
        symlink(&v, &at).unwrap();
        targets.push((v.clone(), snapshot(&v)));
        planted.push(name);
    }
    let o = run(&c, &out);
    if planted.is_empty() {
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(json(&out.join("summary.json"))["status"], "completed");
    } else {
        assert_eq!(o.status.code(), Some(2), "{planted:?}: {}", text(&o));
        assert!(
            text(&o).contains("is a symbolic link"),
            "{planted:?}: {}",
            text(&o)
        );
    }
    for (v, before) in &targets {
        assert_eq!(&snapshot(v), before, "{planted:?}: {} changed", v.display());
    }
}

/// Waits until `dir/.lock` names its holder.
fn wait_for_lock(dir: &Path) {
    let lock = dir.join(".lock");
    let started = Instant::now();
    while !std::fs::read_to_string(&lock).is_ok_and(|t| !t.is_empty()) {
        assert!(started.elapsed() < Duration::from_secs(60), "no lock taken");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// `contenders` (a run of another case, a resume, a sweep; by `kinds`) started together on a
/// folder another run holds are all refused naming it, and the holder's outputs are its own;
/// then `contenders` runs of different cases started together on a free folder: each completes
/// or is refused as the folder is in use, and the folder ends with one case's outputs, whole.
fn concurrent_case(dir: &Path, kinds: &[u8], durations: &[u8]) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let out = dir.join("out");
    let out_s = out.display().to_string();
    let holder_case = case(dir, 9, "1e6");
    let mut holder = start(&["run", &holder_case, "--out", &out_s, "-q"]);
    wait_for_lock(&out);
    let study = dir.join("s.toml");
    let other = case(dir, 2, "0.01");
    std::fs::write(
        &study,
        format!(
            "[study]\nname = \"s\"\nbase_case = {other:?}\nresponse = \"simulated_time\"\n\
             [[study.parameters]]\npath = \"interactions[glass,steel].restitution\"\n\
             values = [0.5]\n"
        ),
    )
    .unwrap();
    let study = study.display().to_string();
    let children: Vec<Child> = kinds
        .iter()
        .map(|k| match k % 3 {
            0 => start(&["run", &other, "--out", &out_s, "-q"]),
            1 => start(&["run", &holder_case, "--out", &out_s, "-q", "--resume"]),
            _ => start(&["sweep", &study, "--out", &out_s, "-q"]),
        })
        .collect();
    let holder_words = format!("in use by process {}", holder.id());
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(&holder_words), "{}", text(&o));
    }
    let resolved = std::fs::read_to_string(out.join("case.resolved.toml")).unwrap();
    assert!(
        resolved.contains("seed = 9"),
        "the holder's case was replaced"
    );
    holder.kill().unwrap();
    holder.wait().unwrap();

    // Runs of different cases at once on the free folder.
    let cases: Vec<(u32, String)> = durations
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let seed = 10 + i as u32;
            (seed, case(dir, seed, &format!("0.0{}", 1 + d % 5)))
        })
        .collect();
    let children: Vec<Child> = cases
        .iter()
        .map(|(_, c)| start(&["run", c, "--out", &out_s, "-q"]))
        .collect();
    let mut completed = 0;
    for c in children {
        let o = c.wait_with_output().unwrap();
        match o.status.code() {
            Some(0) => completed += 1,
            Some(2) => assert!(text(&o).contains("is in use by"), "{}", text(&o)),
            _ => panic!("{}", text(&o)),
        }
    }
    assert!(completed >= 1);
    // The folder holds one case's outputs, whole: its summary, resolved case and states agree
    // with a run of that case alone.
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["status"], "completed", "{summary:#}");
    let name = summary["case"].as_str().unwrap().to_string();
    let (seed, path) = cases
        .iter()
        .find(|(_, c)| Path::new(c).file_stem().unwrap().to_string_lossy() == name)
        .expect("the summary names one of the cases");
    let alone = dir.join(format!("alone-{seed}"));
    let o = start(&["run", path, "--out", &alone.display().to_string(), "-q"])
        .wait_with_output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    for f in ["case.resolved.toml", "sub/s.csv", "vtk/particles.pvd"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(alone.join(f)).unwrap(),
            "{f} of the folder is not case {seed}'s alone"
        );
    }
}

fn campaign(link_cases: u32, concurrent_cases: u32) {
    let dir = temp("campaign");
    let mut runner = TestRunner::new(Config {
        cases: link_cases,
        ..Config::default()
    });
    runner
        .run(
            &(
                any::<u16>(),
                prop::collection::vec(any::<u8>(), 1..4),
                any::<bool>(),
            ),
            |(chosen, kinds, previous)| {
                // Mostly one to three links, sometimes none.
                let chosen = chosen & (chosen >> 3) & ((1 << NAMES.len()) - 1);
                links_case(&dir.join("links"), chosen, &kinds, previous);
                Ok(())
            },
        )
        .unwrap();
    let mut runner = TestRunner::new(Config {
        cases: concurrent_cases,
        ..Config::default()
    });
    runner
        .run(
            &(
                prop::collection::vec(any::<u8>(), 1..4),
                prop::collection::vec(any::<u8>(), 2..4),
            ),
            |(kinds, durations)| {
                concurrent_case(&dir.join("concurrent"), &kinds, &durations);
                Ok(())
            },
        )
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn links_in_an_output_folder_are_never_followed_and_concurrent_runs_never_mix_it() {
    campaign(12, 2);
}

#[test]
#[ignore = "long: the campaign of docs/validation.md"]
fn links_in_an_output_folder_are_never_followed_and_concurrent_runs_never_mix_it_long() {
    campaign(400, 40);
}
