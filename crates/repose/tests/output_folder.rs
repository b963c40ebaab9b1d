//! The output folder of a run: one process at a time (a lock naming its holder), nothing written,
//! replaced or deleted through a symbolic link planted in it, no output over an input, parent
//! folders made for the states file, and a run stopped by an error says why in `summary.json`.
//! Each test runs the real binary on a tiny case (one ball dropped on a plate).

mod support;

use std::os::unix::fs::symlink;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use support::{json, repose, temp, text};

/// One glass ball dropped on a steel plate: 232 steps, states every 5 ms, checkpoints every 5 ms.
const BALL: &str = r#"[simulation]
duration = 0.02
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
[[interactions]]
materials = ["glass", "steel"]
restitution = 0.6
sliding_friction = 0.3
rolling_friction = 0.01
[shapes.ball]
spheres = [[0.0, 0.0, 0.0, "5 mm"]]
[[particles]]
shape = "ball"
material = "glass"
position = ["0 mm", "0 mm", "10 mm"]
[[walls]]
name = "plate"
material = "steel"
disk = { centre = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0], radius = "100 mm" }
[output]
states = { every = 0.005 }
vtk = { every = 0.005 }
checkpoint = { every = 0.005 }
"#;

/// `BALL` with `from` replaced by `to`.
fn ball_with(from: &str, to: &str) -> String {
    assert!(BALL.contains(from), "no {from:?}");
    BALL.replacen(from, to, 1)
}

/// Writes `text` as `dir/name`; returns its path as text.
fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// Starts `repose ARGS` with its output captured.
fn start(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until `dir/.lock` names a holder (the process that holds it wrote its record).
fn wait_for_lock(dir: &Path) {
    let lock = dir.join(".lock");
    let started = Instant::now();
    while !std::fs::read_to_string(&lock).is_ok_and(|t| !t.is_empty()) {
        assert!(started.elapsed() < Duration::from_secs(60), "no lock taken");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The reproduction: `repose run A --out d & repose run B --out d` both exited 0 and left a
/// folder mixing the two runs. The second run, a `--resume` and a study on the folder are
/// refused (exit 2) naming the process that holds it; the first is not disturbed.
#[test]
fn a_second_run_on_one_output_folder_is_refused_naming_the_holder() {
    let dir = temp("lock");
    // Long enough to be running while the others try (it is killed once they have).
    let long = write(
        &dir,
        "long.toml",
        &ball_with("duration = 0.02", "duration = 1e6").replace("every = 0.005", "every = 1e5"),
    );
    let short = write(&dir, "short.toml", BALL);
    let out = dir.join("d");
    let out_s = out.display().to_string();
    let mut first = start(&["run", &long, "--out", &out_s, "-q"]);
    wait_for_lock(&out);
    let holder = format!("in use by process {}", first.id());
    for args in [
        vec!["run", &short, "--out", &out_s, "-q"],
        vec!["run", &long, "--out", &out_s, "-q", "--resume"],
    ] {
        let o = repose(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(&holder), "{}", text(&o));
        assert!(text(&o).contains("repose run"), "{}", text(&o));
    }
    let study = write(
        &dir,
        "s.toml",
        "[study]\nname = \"s\"\nbase_case = \"short.toml\"\nresponse = \"simulated_time\"\n\
         [[study.parameters]]\npath = \"interactions[glass,steel].restitution\"\nvalues = [0.5]\n",
    );
    let o = repose(&["sweep", &study, "--out", &out_s, "-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains(&holder), "{}", text(&o));
    // Nothing of the refused runs was written: the holder's resolved case is its own.
    let resolved = std::fs::read_to_string(out.join("case.resolved.toml")).unwrap();
    assert!(resolved.contains("duration = 1000000"), "{resolved}");
    assert_eq!(json(&out.join("summary.json"))["status"], "running");
    first.kill().unwrap();
    first.wait().unwrap();
    // Once the holder is gone, the folder is free again.
    let o = repose(&["run", &short, "--out", &out_s, "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(json(&out.join("summary.json"))["status"], "completed");
    let _ = std::fs::remove_dir_all(&dir);
}

/// What a planted link leads to: a file with known bytes, or a folder holding one.
fn victim(dir: &Path, name: &str, folder: bool) -> PathBuf {
    let v = dir.join(format!("victim-{}", name.replace('/', "_")));
    if folder {
        std::fs::create_dir_all(&v).unwrap();
        std::fs::write(v.join("kept.txt"), "kept").unwrap();
    } else {
        std::fs::write(&v, "victim").unwrap();
    }
    v
}

/// What is in `v` now, to compare with what was planted.
fn contents(v: &Path) -> Vec<(String, Vec<u8>)> {
    if v.is_dir() {
        let mut all: Vec<_> = std::fs::read_dir(v)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (
                    e.file_name().to_string_lossy().into_owned(),
                    std::fs::read(e.path()).unwrap_or_default(),
                )
            })
            .collect();
        all.sort();
        all
    } else {
        vec![(String::new(), std::fs::read(v).unwrap())]
    }
}

/// The reproduction: `ln -s $T/v $T/d/case.resolved.toml`, then a run into `$T/d` overwrote
/// `$T/v`; the same through `summary.json.tmp`, `pile.svg`, `geometry/` and `checkpoints`. A
/// link at every name a run writes is refused (exit 2, naming it as a symbolic link) before
/// anything is written, and what it leads to is untouched.
#[test]
fn a_link_at_any_name_a_run_writes_is_refused_and_its_target_untouched() {
    let dir = temp("links");
    let case = write(
        &dir,
        "c.toml",
        &ball_with(
            "states = { every = 0.005 }",
            "states = { every = 0.005, file = \"sub/s.csv\" }",
        ),
    );
    let funnel = support::root().join("cases/examples/lifting-cylinder-spheres.toml");
    let funnel = funnel.display().to_string();
    // (the name, whether a folder is written there, the case)
    let mut names: Vec<(&str, bool, &str)> = vec![
        ("summary.json", false, &case),
        ("summary.json.tmp", false, &case),
        ("case.resolved.toml", false, &case),
        (".lock", false, &case),
        ("checkpoints", true, &case),
        ("geometry", true, &case),
        ("sub", true, &case),
        ("sub/s.csv", false, &case),
        ("vtk", true, &case),
    ];
    for p in ["pile.svg", "pile.png"] {
        names.push((p, false, &funnel));
    }
    for (name, folder, case) in names {
        let out = dir.join(format!("out-{}", name.replace('/', "_")));
        std::fs::create_dir_all(&out).unwrap();
        let v = victim(&dir, name, folder);
        let before = contents(&v);
        if let Some((parent, _)) = name.rsplit_once('/') {
            std::fs::create_dir_all(out.join(parent)).unwrap();
        }
        symlink(&v, out.join(name)).unwrap();
        let o = repose(&[
            "run",
            case,
            "--out",
            &out.display().to_string(),
            "-q",
            "--export-geometry",
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o));
        assert!(
            text(&o).contains(&format!("{name} is a symbolic link")),
            "{name}: {}",
            text(&o)
        );
        assert_eq!(contents(&v), before, "{name}: written through the link");
        // Nothing else was written (a link in `sub/` has `sub` beside it).
        let mut left: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        let top = name.split('/').next().unwrap();
        assert_eq!(left, [top], "{name}: written besides");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reproduction: on `--resume` a planted `checkpoints/.tmp-step-N.ckpt` link (the names are
/// predictable) got checkpoint bytes. The resumed run refuses to write through it (exit 2),
/// the link's target is untouched, and `summary.json` says why the run stopped.
#[test]
fn a_link_at_the_next_checkpoints_temporary_name_is_refused_on_resume() {
    let dir = temp("resume-link");
    let case = write(&dir, "c.toml", BALL);
    let run = |out: &Path, extra: &[&str]| {
        let out = out.display().to_string();
        let mut args = vec!["run", case.as_str(), "--out", out.as_str(), "-q"];
        args.extend(extra);
        repose(&args)
    };
    let names = |out: &Path| -> Vec<String> {
        let mut n: Vec<String> = std::fs::read_dir(out.join("checkpoints"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };
    // Where the resumed run writes its next checkpoint, learnt from a run the same bits.
    let probe = dir.join("probe");
    assert!(run(&probe, &["--stop-at", "0.006"]).status.success());
    let before = names(&probe);
    assert!(
        run(&probe, &["--resume", "--stop-at", "0.012"])
            .status
            .success()
    );
    let next = names(&probe)
        .into_iter()
        .find(|n| !before.contains(n))
        .expect("a new checkpoint");

    let out = dir.join("out");
    assert!(run(&out, &["--stop-at", "0.006"]).status.success());
    let v = victim(&dir, "ckpt", false);
    symlink(&v, out.join("checkpoints").join(format!(".tmp-{next}"))).unwrap();
    let o = run(&out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("is a symbolic link"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(&v).unwrap(), "victim");
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["status"], "failed", "{summary:#}");
    assert!(
        summary["error"]
            .as_str()
            .is_some_and(|e| e.contains("is a symbolic link")),
        "{summary:#}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A link planted at a name a study writes (its runs folder, its tables, its report) is refused
/// (exit 2) and what it leads to is untouched.
#[test]
fn a_link_at_any_name_a_study_writes_is_refused_and_its_target_untouched() {
    let dir = temp("study-links");
    write(
        &dir,
        "base.toml",
        &ball_with("duration = 0.02", "duration = 0.005"),
    );
    let study = write(
        &dir,
        "s.toml",
        "[study]\nname = \"s\"\nbase_case = \"base.toml\"\nresponse = \"simulated_time\"\n\
         [[study.parameters]]\npath = \"interactions[glass,steel].restitution\"\nvalues = [0.5]\n",
    );
    for (name, folder) in [
        ("runs", true),
        ("runs.csv", false),
        ("points.csv", false),
        ("report.html", false),
    ] {
        let out = dir.join(format!("out-{name}"));
        std::fs::create_dir_all(&out).unwrap();
        let v = victim(&dir, name, folder);
        let before = contents(&v);
        symlink(&v, out.join(name)).unwrap();
        let o = repose(&["sweep", &study, "--out", &out.display().to_string(), "-q"]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o));
        assert!(
            text(&o).contains(&format!("{name} is a symbolic link")),
            "{name}: {}",
            text(&o)
        );
        assert_eq!(contents(&v), before, "{name}: written through the link");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reproduction: with `--out` the case's own folder and `states.file = "self.toml"`, the
/// case file was overwritten; the same with a particle file. Each is refused (exit 2, naming
/// the key and the input) and the input is unchanged.
#[test]
fn an_output_that_would_overwrite_an_input_is_refused() {
    let dir = temp("inputs");
    let case = write(
        &dir,
        "self.toml",
        &ball_with(
            "states = { every = 0.005 }",
            "states = { every = 0.005, file = \"self.toml\" }",
        ),
    );
    let before = std::fs::read_to_string(&case).unwrap();
    let o = repose(&["run", &case, "--out", &dir.display().to_string(), "-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("output.states.file") && text(&o).contains("the case file"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read_to_string(&case).unwrap(), before);
    assert!(!dir.join("summary.json").exists());

    // A particle file in the VTK folder, and one at the states file's name.
    let rows = "x,y,z,vx,vy,vz,wx,wy,wz,radius\n0,0,0.01,0,0,0,0,0,0,0.005\n";
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    write(&dir, "frames/p.csv", rows);
    write(&dir, "p.csv", rows);
    let particles = BALL
        .replace(
            "[[particles]]\nshape = \"ball\"\nmaterial = \"glass\"\nposition = [\"0 mm\", \"0 mm\", \"10 mm\"]\n",
            "[[particle_files]]\nfile = \"PFILE\"\nmaterial = \"glass\"\n",
        );
    for (pfile, edit, key) in [
        (
            "frames/p.csv",
            "vtk = { every = 0.005, folder = \"frames\" }",
            "output.vtk.folder",
        ),
        (
            "p.csv",
            "states = { every = 0.005, file = \"p.csv\" }",
            "output.states.file",
        ),
    ] {
        let plain = if key == "output.vtk.folder" {
            "vtk = { every = 0.005 }"
        } else {
            "states = { every = 0.005 }"
        };
        let text_of = particles.replace("PFILE", pfile).replace(plain, edit);
        let c = write(&dir, "p.toml", &text_of);
        let o = repose(&["run", &c, "--out", &dir.display().to_string(), "-q"]);
        assert_eq!(o.status.code(), Some(2), "{key}: {}", text(&o));
        assert!(
            text(&o).contains(key) && text(&o).contains("particle_files[0].file"),
            "{}",
            text(&o)
        );
        assert_eq!(std::fs::read_to_string(dir.join(pfile)).unwrap(), rows);
    }

    // A study whose folder is the one of its inputs, where it writes its tables: its base
    // case's particle file `points.csv` would be overwritten.
    write(&dir, "points.csv", rows);
    write(&dir, "base.toml", &particles.replace("PFILE", "points.csv"));
    let study = write(
        &dir,
        "s.toml",
        "[study]\nname = \"s\"\nbase_case = \"base.toml\"\nresponse = \"simulated_time\"\n\
         [[study.parameters]]\npath = \"interactions[glass,steel].restitution\"\nvalues = [0.5]\n",
    );
    let o = repose(&["sweep", &study, "--out", &dir.display().to_string(), "-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("particle_files[0].file"), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(dir.join("points.csv")).unwrap(),
        rows
    );
    assert!(!dir.join("runs").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reproduction: in a study, `states.file = "point.json"` was accepted, and the study's own
/// `point.json` overwrote the states (or they it). The names a study writes into its runs are
/// reserved as `summary.json` is: refused (exit 2, naming the key) before any run.
#[test]
fn a_studys_own_names_are_reserved_in_its_runs() {
    let dir = temp("reserved");
    for name in ["point.json", ".lock"] {
        write(
            &dir,
            "base.toml",
            &ball_with(
                "states = { every = 0.005 }",
                &format!("states = {{ every = 0.005, file = {name:?} }}"),
            ),
        );
        let study = write(
            &dir,
            "s.toml",
            "[study]\nname = \"s\"\nbase_case = \"base.toml\"\nresponse = \"simulated_time\"\n\
             [[study.parameters]]\npath = \"interactions[glass,steel].restitution\"\nvalues = [0.5]\n",
        );
        let out = dir.join("s.study");
        let o = repose(&["sweep", &study, "--out", &out.display().to_string(), "-q"]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o));
        assert!(
            text(&o).contains("output.states.file") && text(&o).contains("repose writes itself"),
            "{name}: {}",
            text(&o)
        );
        assert!(!out.join("runs").exists(), "{name}: a run ran");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reproduction: `states.file = "sub/s.csv"` passed `check`, then `run` exited 1 (the
/// folder `sub` was not made, as it is for `vtk.folder`). It is made now; and a run that an
/// I/O error stops (here a file where its VTK folder is to be) exits 1 with `summary.json`
/// saying `"failed"` and the error, not `"running"`.
#[test]
fn the_states_files_folder_is_made_and_a_failed_run_says_why() {
    let dir = temp("states-folder");
    let case = write(
        &dir,
        "c.toml",
        &ball_with(
            "states = { every = 0.005 }",
            "states = { every = 0.005, file = \"sub/deeper/s.csv\" }",
        ),
    );
    assert!(repose(&["check", &case]).status.success());
    let out = dir.join("out");
    let o = repose(&["run", &case, "--out", &out.display().to_string(), "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let states = std::fs::read_to_string(out.join("sub/deeper/s.csv")).unwrap();
    assert!(states.lines().count() > 2, "{states}");

    let case = write(
        &dir,
        "f.toml",
        &ball_with(
            "vtk = { every = 0.005 }",
            "vtk = { every = 0.005, folder = \"frames\" }",
        ),
    );
    let out = dir.join("failed");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("frames"), "a file, not a folder").unwrap();
    let o = repose(&["run", &case, "--out", &out.display().to_string(), "-q"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["status"], "failed", "{summary:#}");
    let error = summary["error"].as_str().unwrap_or("");
    assert!(error.contains("frames"), "{summary:#}");
    assert!(text(&o).contains(error), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}
