//! End to end: a reduced funnel piling test (300 paper pellets onto a 50 mm plate) through the
//! `repose` binary — generation, filling, the gate, discharge, settling, measurement, pictures.

use std::process::Command;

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
    let phases: Vec<&str> = e["phases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["phase"].as_str().unwrap())
        .collect();
    assert_eq!(phases, ["fill", "discharge", "settle"]);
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
