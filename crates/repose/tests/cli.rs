//! Contract tests of the command line: exit codes (0 ok, 2 bad input, 3 unstable), outputs that
//! the case-file spec fixes, and identical results for any thread count.

use std::path::{Path, PathBuf};

mod support;
use support::{json, repose, temp, text};

fn case(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/cases")
        .join(name)
        .display()
        .to_string()
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("repose-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn help_lists_the_commands() {
    let o = repose(&["--help"]);
    assert!(o.status.success());
    let t = text(&o);
    assert!(t.contains("run") && t.contains("check"), "{t}");
}

#[test]
fn check_prints_rayleigh_time_and_step() {
    let o = repose(&["check", &case("balls.toml")]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("Rayleigh time") && t.contains("time step"),
        "{t}"
    );
}

#[test]
fn check_prints_the_expanded_funnel_factories_and_sinks() {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../repose-case/tests/fixtures/good/funnel_plate.toml")
        .display()
        .to_string();
    let o = repose(&["check", &fixture]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for fragment in [
        "wall funnel (cone, radii 0.0300 m to 0.1050 m over 0.1300 m from [0.0000, 0.0000, 0.1250] m",
        "wall gate (disk, radius 0.0310 m",
        "factory funnel_repose.generator: 2000 particles (p450, p550), 4000 per second",
        "sink funnel_repose.below-base",
        "experiment funnel_repose",
        "gate: disk of radius 31.0 mm at z = 105.0 mm",
    ] {
        assert!(t.contains(fragment), "missing {fragment:?} in\n{t}");
    }
}

#[test]
fn bad_input_exits_2_naming_the_keys() {
    let o = repose(&["check", &case("typo.toml")]);
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(t.contains("desnity") && t.contains("density"), "{t}");
    assert!(t.contains("restitution"), "{t}");
    let o = repose(&["run", &case("typo.toml")]);
    assert_eq!(o.status.code(), Some(2));
    let o = repose(&["check", "no/such/case.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("no/such/case.toml"));
    let o = repose(&["run", "--bogus-flag", &case("balls.toml")]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn unstable_run_exits_3_and_keeps_its_outputs() {
    let dir = out_dir("unstable");
    let o = repose(&[
        "run",
        &case("unstable.toml"),
        "--out",
        dir.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("unstable") && t.contains("particle 0") && t.contains("step"),
        "{t}"
    );
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"unstable"), "{summary}");
    assert!(dir.join("states.csv").exists());
}

#[test]
fn run_writes_the_contract_outputs() {
    let dir = out_dir("balls");
    let o = repose(&[
        "run",
        &case("balls.toml"),
        "--out",
        dir.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for key in [
        "case",
        "simulated_time",
        "steps",
        "time_step",
        "particles",
        "spheres",
        "wall_time",
        "sphere_steps_per_second",
        "threads",
        "status",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["particles"], 3);
    // The version names the build (the commit), as `repose --version` does.
    let version = summary["version"].as_str().unwrap();
    assert!(
        version.starts_with(concat!(env!("CARGO_PKG_VERSION"), " (git "))
            || version.ends_with("(not built from git)"),
        "{version}"
    );
    let printed = text(&repose(&["--version"]));
    assert_eq!(printed.trim(), format!("repose {version}"));
    let states = std::fs::read_to_string(dir.join("states.csv")).unwrap();
    let mut lines = states.lines();
    assert_eq!(
        lines.next(),
        Some("t,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows[0][0], 0.0, "the initial state comes first");
    let t_end = summary["simulated_time"].as_f64().unwrap();
    assert_eq!(rows.last().unwrap()[0], t_end, "the final state comes last");
    assert_eq!(rows.len() % 3, 0, "three particles per output time");
    let pvd = std::fs::read_to_string(dir.join("vtk/particles.pvd")).unwrap();
    assert!(pvd.matches("<DataSet").count() >= 5, "{pvd}");
    assert!(dir.join("vtk/walls.pvd").exists());
    assert!(dir.join("case.resolved.toml").exists());
}

#[test]
fn thread_count_does_not_change_the_results() {
    let (a, b) = (out_dir("t1"), out_dir("t2"));
    for (dir, threads) in [(&a, "1"), (&b, "2")] {
        let o = repose(&[
            "run",
            &case("balls.toml"),
            "--out",
            dir.to_str().unwrap(),
            "-q",
            "--threads",
            threads,
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let sa = std::fs::read(a.join("states.csv")).unwrap();
    let sb = std::fs::read(b.join("states.csv")).unwrap();
    assert!(sa == sb, "states.csv differs between 1 and 2 threads");
}

#[test]
fn export_geometry_writes_walls() {
    let dir = out_dir("geometry");
    let o = repose(&[
        "run",
        &case("balls.toml"),
        "--out",
        dir.to_str().unwrap(),
        "-q",
        "--export-geometry",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(dir.join("geometry/plate.stl").exists() && dir.join("geometry/plate.vtp").exists());
}

/// Every case file shipped under `cases/` passes `repose check` (a case edited or added there
/// that no longer loads, or names a missing CSV or STL, fails here rather than on a user).
#[test]
fn every_shipped_case_passes_check() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases");
    let mut cases = Vec::new();
    let mut dirs = vec![root];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).expect("cases/ is readable") {
            let p = e.expect("a directory entry").path();
            if p.is_dir() {
                // Not the outputs of runs made in place (CASE.out/).
                if p.extension().is_none_or(|x| x != "out") {
                    dirs.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "toml") {
                cases.push(p);
            }
        }
    }
    assert!(cases.len() >= 10, "found only {cases:?}");
    for c in &cases {
        let o = repose(&["check", &c.display().to_string()]);
        assert!(o.status.success(), "{}: {}", c.display(), text(&o));
    }
}

/// A ball settling on `floors` coincident floor planes, run for 20 ms; its summary and output.
fn ball_on_floors(floors: usize) -> (serde_json::Value, String) {
    let dir = temp(&format!("floors-{floors}"));
    let mut toml = String::from(
        r#"[simulation]
duration = "20 ms"
time_step = "auto"
time_step_fraction = 0.2
seed = 1

[contact]
tangential = "mindlin-no-slip"
rolling = "none"

[materials.glass]
density = "2500 kg/m^3"
youngs_modulus = "48 GPa"
poisson_ratio = 0.2

[[interactions]]
materials = ["glass", "glass"]
restitution = 0.5
sliding_friction = 0.3

[shapes.ball]
spheres = [[0, 0, 0, "5 mm"]]

[[particles]]
shape = "ball"
material = "glass"
position = [0, 0, "5 mm"]
velocity = ["0.01 m/s", 0, 0]
"#,
    );
    for k in 0..floors {
        toml += &format!(
            "\n[[walls]]\nname = \"floor-{k}\"\nmaterial = \"glass\"\nplane = {{ point = [0, 0, 0], normal = [0, 0, 1] }}\n"
        );
    }
    let path = dir.join("case.toml");
    std::fs::write(&path, toml).unwrap();
    let out = dir.join("out");
    let o = repose(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    (json(&out.join("summary.json")), text(&o))
}

/// More walls touching one sphere than the wall stage tells apart (16): the touches beyond them
/// get no force, and the run says so, in summary.json and at its end. The 17th of 17 coincident
/// floors is the one left out: the other 16 carry exactly the forces of a run with 16 floors
/// (the same bits), and the 17th none.
#[test]
fn touches_beyond_those_told_apart_are_reported() {
    let (sixteen, said16) = ball_on_floors(16);
    let (seventeen, said17) = ball_on_floors(17);
    let warned = |s: &serde_json::Value| {
        s["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("got no force"))
    };
    assert!(!warned(&sixteen), "{}", sixteen["warnings"]);
    assert!(!said16.contains("got no force"), "{said16}");
    assert!(warned(&seventeen), "{}", seventeen["warnings"]);
    assert!(
        said17.contains("warning:") && said17.contains("got no force"),
        "{said17}"
    );
    let force = |s: &serde_json::Value, k: usize| s["walls"][k]["force"].clone();
    for k in 0..16 {
        assert_eq!(force(&sixteen, k), force(&seventeen, k), "floor {k}");
    }
    assert!(
        force(&sixteen, 0)[2].as_f64().unwrap() < 0.0,
        "the ball rests on the floors"
    );
    assert_eq!(force(&seventeen, 16), serde_json::json!([0.0, 0.0, 0.0]));
}
