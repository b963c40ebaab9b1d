//! End to end: a reduced funnel piling test (300 paper pellets onto a 50 mm plate) through the
//! `repose` binary — generation, filling, the gate, discharge, settling, measurement, pictures.

use std::process::Command;

mod support;

#[test]
fn reduced_piling_test_runs_end_to_end() {
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/cases/funnel-small.toml");
    let out = std::env::temp_dir().join(format!("repose-funnel-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "run",
            case,
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "2",
        ])
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success(),
        "{printed}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(printed.contains("height/base"), "{printed}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "completed", "{s:#}");
    let e = &s["experiment"];
    assert_eq!(support::phase_names(e), ["fill", "discharge", "settle"]);
    assert_eq!(e["phases"][1]["ended_by"], "funnel empty");
    assert_eq!(e["particles"]["inserted"], 300);
    let on_base = e["particles"]["on_base"].as_u64().unwrap();
    let fell = e["particles"]["fell_off_the_base"].as_u64().unwrap();
    assert_eq!(
        on_base + fell,
        300,
        "every pellet is on the base or in the sink"
    );
    let angle = s["angle_of_repose_deg"].as_f64().expect("an angle");
    assert!(angle > 5.0 && angle < 45.0, "angle {angle}");
    for m in ["height_base", "surface_fit", "silhouette"] {
        assert!(e["methods"][m]["angle_deg"].is_number(), "{m}");
    }
    assert!(out.join("pile.png").exists() && out.join("pile.svg").exists());
    assert!(out.join("vtk/particles.pvd").exists());
}

/// A discharge cut short by its time limit, with pellets still flowing, is not a jam: the run
/// says so, names the key to raise and reports no angle (a jam is the flow at rest with the pile
/// below the outlet).
#[test]
fn a_discharge_cut_short_is_reported_as_unfinished_not_as_a_jam() {
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/cases/funnel-small.toml");
    let text = std::fs::read_to_string(case).unwrap().replace(
        "count = 300\n",
        "count = 300\ndischarge_time_limit = \"0.05 s\"\n",
    );
    let dir = std::env::temp_dir().join(format!("repose-funnel-cut-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cut = dir.join("funnel-cut.toml");
    std::fs::write(&cut, text).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "run",
            cut.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let status = s["status"].as_str().unwrap();
    assert!(
        status.starts_with("discharge unfinished: discharge_time_limit came with")
            && status.contains("experiment.funnel_repose.discharge_time_limit"),
        "{status}"
    );
    assert!(s["angle_of_repose_deg"].is_null(), "{s:#}");
    assert_eq!(s["experiment"]["phases"][1]["ended_by"], "time limit");
}

/// The funnel whose settling the run's duration cuts short: the pile, still moving, was measured
/// and reported as "completed (the settle phase ended on its time limit)"; now it gives no angle
/// and names the phase.
#[test]
fn a_piling_test_the_duration_cuts_short_reports_no_angle() {
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/cases/funnel-small.toml");
    let dir = support::temp("funnel-cut");
    let text = std::fs::read_to_string(case).unwrap();
    let cut = dir.join("funnel-cut.toml");
    std::fs::write(
        &cut,
        support::replaced(&text, "duration = \"20 s\"", "duration = \"1 s\""),
    )
    .unwrap();
    let s = support::assert_unfinished(&cut, &dir.join("out"), "angle_of_repose_deg", "settle");
    assert_eq!(s["experiment"]["phases"][1]["ended_by"], "funnel empty");
    let _ = std::fs::remove_dir_all(&dir);
}
