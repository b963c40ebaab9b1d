//! User-defined measurements end to end: a case's `[[measurements]]` through `repose run` into
//! `summary.json`'s `measurements`.

use std::process::Command;

/// A ball dropped from h₀ = 100 mm onto a plate with restitution e = 0.5: the apex of its centre
/// after the first impact lies e²h₀ = 25 mm above its resting height (energy balance with the
/// coefficient of restitution e: the rebound speed is e·√(2gh₀)). Within 1 % (measured: −0.22 %,
/// the contact law's e squared; tests/impacts.rs of repose-dem holds e within 1 %): gravity acts
/// on the 15 µs contact for 0.01 % of the impact speed, and 0.1 ms samples miss the apex by
/// ½g(50 µs)² ≈ 12 nm. The other
/// kinds of measurement on the same run: the plate's force (at most a few hundred N at impact,
/// the weight at rest), the mass that fell through z = 50 mm (the ball's), a count in a box, the
/// largest speed (√(2gh₀) at impact), and a window after the run (null, with a warning).
#[test]
fn apex_after_the_first_impact_is_e_squared_h0() {
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/cases/drop-apex.toml");
    let out = std::env::temp_dir().join(format!("repose-measurements-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "run",
            case,
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "1",
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let m = &s["measurements"];
    let (r, h0, e, g) = (5e-3, 0.1, 0.5, 9.81);
    let apex = m["apex"].as_f64().expect("apex") - r;
    assert!(
        (apex / (e * e * h0) - 1.0).abs() < 0.01,
        "apex {apex} m against e²h₀ = {} m",
        e * e * h0
    );
    let mass = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    // The plate pushes the ball up, so the ball pushes it down: a negative z force.
    let peak = -m["impact_force"].as_f64().expect("force");
    assert!(peak > 100.0 * mass * g, "peak force {peak} N");
    assert!((m["fell_through_50mm"].as_f64().unwrap() / mass - 1.0).abs() < 1e-12);
    assert_eq!(m["low_balls"].as_f64(), Some(1.0));
    let impact_speed = (2.0 * g * h0).sqrt();
    let fastest = m["fastest"].as_f64().unwrap();
    assert!(
        (fastest / impact_speed - 1.0).abs() < 0.01,
        "fastest {fastest}"
    );
    assert!(m["after_the_end"].is_null());
    let warnings = s["warnings"].as_array().unwrap();
    assert!(
        warnings.iter().any(|w| w
            .as_str()
            .unwrap()
            .contains("measurement `after_the_end` has no value")),
        "{warnings:?}"
    );
}

/// The reproduction: a measurement window past the end of the run was averaged over its part
/// with no warning. `repose check` warns that the window ends after the duration, and the run
/// says the window was cut, in `summary.json`'s warnings and on stderr; the value is kept (over
/// the part of the window the run covered).
#[test]
fn a_window_past_the_end_of_the_run_is_said_to_be_cut() {
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/cases/drop-apex.toml");
    let dir = std::env::temp_dir().join(format!("repose-window-cut-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(case)
        .unwrap()
        .replace("duration = \"0.3 s\"", "duration = \"0.2 s\"")
        .replace(
            "window = [\"1 s\", \"2 s\"]",
            "window = [\"0.1 s\", \"1 s\"]",
        );
    let cut = dir.join("cut.toml");
    std::fs::write(&cut, text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["check", cut.to_str().unwrap()])
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{printed}");
    assert!(
        printed.contains("measurements[5].window")
            && printed.contains("the window [0.1 s, 1 s] ends after the run's duration (0.2 s)"),
        "{printed}"
    );
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["run", cut.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let said = "measurement `after_the_end`: the run ended at t = 0.2";
    assert!(
        stderr.contains(said) && stderr.contains("inside its window"),
        "{stderr}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(s["measurements"]["after_the_end"].is_number(), "{s:#}");
    assert!(
        s["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains(said)),
        "{s:#}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
