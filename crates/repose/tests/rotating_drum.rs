//! End to end: the rotating-drum test on the small glass-bead example through the `repose`
//! binary — fill, warm-up, the surface fitted in every frame, the dynamic angle, the Froude number
//! and regime, the pictures; and `repose check` printing the apparatus.
//!
//! The validation runs (the angle against rolling friction, sliding friction and speed) are
//! behind `#[ignore]`; their results and commands are in docs/validation.md:
//! `cargo test --release -p repose --test rotating_drum -- --ignored --nocapture`

use std::path::{Path, PathBuf};
use std::process::Command;

mod support;

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/examples/rotating-drum-glass.toml")
}

fn run(case: &Path, out: &Path) -> serde_json::Value {
    let _ = std::fs::remove_dir_all(out);
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--threads", "2"])
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success(),
        "{printed}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(printed.contains("dynamic angle of repose"), "{printed}");
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn the_glass_bead_drum_runs_end_to_end() {
    let out = std::env::temp_dir().join(format!("repose-drum-{}", std::process::id()));
    let s = run(&example(), &out);
    assert_eq!(s["status"], "completed", "{s:#}");
    let e = &s["experiment"];
    assert_eq!(e["kind"], "rotating_drum");
    assert_eq!(support::phase_names(e), ["fill", "warmup", "measure"]);
    assert_eq!(e["phases"][0]["ended_by"], "filled");
    // 0.5 × π (20 mm)² × 10 mm × 0.6 / (4/3 π (1.5 mm)³) = 266.7 beads, all inside.
    assert_eq!(e["particles"]["requested"], 267);
    assert_eq!(e["particles"]["inserted"], 267);
    assert_eq!(e["particles"]["escaped"], 0);
    // Fr = (20 · 2π/60)² · 0.02 / 9.81 = 8.94e-3.
    let fr = e["froude_number"].as_f64().unwrap();
    assert!((fr - 8.943e-3).abs() < 1e-5, "{fr}");
    assert_eq!(e["regime"], "rolling or cascading");
    // A frame every 20 ms over 0.5 s: 26 frames (both ends), each fitted.
    let frames = e["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 26, "{e:#}");
    assert_eq!(e["failed_frames"], 0);
    // Frictional beads (μ = 0.3, μ_r = 0.05) in a turning drum stand well above flat and well
    // below the 90° of a bed carried round: a sliding, unturned or centrifuged bed would fail.
    let angle = s["dynamic_angle_of_repose_deg"].as_f64().expect("an angle");
    assert!(angle > 15.0 && angle < 45.0, "angle {angle}");
    assert_eq!(
        e["dynamic_angle_of_repose_deg"],
        s["dynamic_angle_of_repose_deg"]
    );
    let sd = e["dynamic_angle_sd_deg"].as_f64().unwrap();
    assert!(sd > 0.0 && sd < 10.0, "SD {sd}");
    assert!(out.join("drum.png").exists() && out.join("drum.svg").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn check_prints_the_drum() {
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["check", example().to_str().unwrap()])
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{printed}");
    for part in [
        "experiment rotating_drum",
        "diameter 40.0 mm, length 10.0 mm (walls drum-shell, drum-front, drum-back)",
        "20.00 rpm",
        "Froude number",
        "rolling or cascading",
        "267 particles",
    ] {
        assert!(printed.contains(part), "{part} in\n{printed}");
    }
}

/// The example drum made larger for validation (60 mm × 15 mm, about 900 beads, 12 surface
/// points a frame) with the glass–glass friction `(sliding, rolling)` and the speed changed; a
/// quarter of a revolution of warm-up after the fill and a quarter measured.
fn variant(name: &str, glass_glass: (f64, f64), speed_rpm: f64) -> PathBuf {
    let (sliding, rolling) = glass_glass;
    let quarter = 15.0 / speed_rpm; // s
    let mut text = std::fs::read_to_string(example()).unwrap();
    for (from, to) in [
        (
            "duration = \"1.2 s\"",
            format!("duration = \"{} s\"", 0.5 + 2.0 * quarter),
        ),
        ("diameter = \"40 mm\"", "diameter = \"60 mm\"".into()),
        ("length = \"10 mm\"", "length = \"15 mm\"".into()),
        ("warmup = \"0.4 s\"", "warmup = \"0.25 rev\"".into()),
        (
            "measure_for = \"0.5 s\"",
            "measure_for = \"0.25 rev\"".into(),
        ),
        (
            "rotation_speed = \"20 rpm\"",
            format!("rotation_speed = \"{speed_rpm} rpm\""),
        ),
    ] {
        text = support::replaced(&text, from, &to);
    }
    // The glass–glass pair only (the first of the two interactions).
    let glass_glass = "sliding_friction = 0.3\nrolling_friction = 0.05";
    assert!(
        text.contains(glass_glass),
        "the glass–glass friction is not in the case"
    );
    let text = text.replacen(
        glass_glass,
        &format!("sliding_friction = {sliding}\nrolling_friction = {rolling}"),
        1,
    );
    let dir = std::env::temp_dir().join(format!("repose-drum-validation-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}
/// The dynamic angle (mean, SD over frames, frames) of one variant.
fn angle_of(name: &str, glass_glass: (f64, f64), speed_rpm: f64) -> (f64, f64, usize) {
    let case = variant(name, glass_glass, speed_rpm);
    let s = run(&case, &case.with_extension("out"));
    let e = &s["experiment"];
    assert_eq!(s["status"], "completed", "{e:#}");
    let mean = s["dynamic_angle_of_repose_deg"].as_f64().unwrap();
    let sd = e["dynamic_angle_sd_deg"].as_f64().unwrap();
    let n = e["frames"].as_array().unwrap().len();
    println!(
        "{name}: mu = {}, mu_r = {}, {speed_rpm} rpm (Fr = {:.2e}, {}): {mean:.1}° ± {sd:.1}° over {n} frames",
        glass_glass.0,
        glass_glass.1,
        e["froude_number"].as_f64().unwrap(),
        e["regime"].as_str().unwrap()
    );
    (mean, sd, n)
}

/// Asserts that the lowest and highest settings of a sweep order their mean angles, by more than
/// twice the standard error of their difference (frames are correlated in time, so the frames'
/// SD over √n understates the error; the margin asked for is a check of direction, not of size).
fn rises(name: &str, low: (f64, f64, usize), high: (f64, f64, usize)) {
    let se = (low.1.powi(2) / low.2 as f64 + high.1.powi(2) / high.2 as f64).sqrt();
    assert!(
        high.0 - low.0 > 2.0 * se,
        "{name}: {:.1}° → {:.1}° (SE of the difference {se:.2}°)",
        low.0,
        high.0
    );
}

/// The dynamic angle rises with rolling friction (Wensrich & Katterfeld 2012, Powder Technol.
/// 217, 409: rolling resistance raises the angle of a sphere bed), with sliding friction, and with
/// speed in the rolling regime (Mellmann 2001; Yang et al. 2003, Powder Technol. 130, 138: the
/// dynamic angle of a drum rises with its speed). Results in docs/validation.md.
#[test]
#[ignore = "minutes: run with --ignored --nocapture"]
fn the_dynamic_angle_rises_with_friction_and_speed() {
    let rolling: Vec<_> = [0.0, 0.05, 0.1]
        .iter()
        .map(|&r| angle_of(&format!("rolling-{r}"), (0.3, r), 15.0))
        .collect();
    rises("rolling friction", rolling[0], rolling[2]);
    let sliding: Vec<_> = [0.1, 0.3, 0.6]
        .iter()
        .map(|&m| angle_of(&format!("sliding-{m}"), (m, 0.05), 15.0))
        .collect();
    rises("sliding friction", sliding[0], sliding[2]);
    // Fr = 1.9e-3, 7.5e-3, 3.0e-2: rolling, rolling or cascading, cascading.
    let speed: Vec<_> = [7.5, 15.0, 30.0]
        .iter()
        .map(|&n| angle_of(&format!("speed-{n}"), (0.3, 0.05), n))
        .collect();
    rises("speed", speed[0], speed[2]);
}

/// A drum test stopped in its fill, its warm-up and its measuring window (with a checkpoint each
/// time) and resumed on another number of threads ends with the bits of an uninterrupted one:
/// the same frames, the same angle, the same states and pictures (the frames measured before a
/// stop travel in the checkpoint).
#[test]
fn a_drum_stopped_in_each_phase_resumes_bit_for_bit() {
    let dir = support::temp("ckpt");
    support::assert_resumes_bit_for_bit(&example(), &dir, "0.05 s", &["drum.svg", "drum.png"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The drum whose measuring window the run's duration cuts short: the frames measured so far
/// were averaged into a dynamic angle and reported; now it gives none and names the phase.
#[test]
fn a_drum_the_duration_cuts_short_reports_no_angle() {
    let dir = support::temp("drum-cut");
    let base = std::fs::read_to_string(example()).unwrap();
    let case = dir.join("case.toml");
    let cut = support::replaced(&base, "duration = \"1.2 s\"", "duration = \"0.9 s\"");
    std::fs::write(&case, cut).unwrap();
    let s = support::assert_unfinished(
        &case,
        &dir.join("out"),
        "dynamic_angle_of_repose_deg",
        "measure",
    );
    assert!(
        !s["experiment"]["frames"].as_array().unwrap().is_empty(),
        "{s:#}"
    );
    assert!(!dir.join("out/drum.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reproduction: a drum at "1e300 rpm" passed `check` and "completed" with half its
/// particles escaped. A drum above ten times its critical speed ω_c = √(2g/D) (211 rpm for the
/// example's 40 mm) is refused, naming the key and the bound; one between one and ten times it
/// (centrifuging, a regime a user may mean) is warned about.
#[test]
fn a_drum_faster_than_its_critical_speed_is_warned_about_and_far_faster_refused() {
    let dir = support::temp("drum-speed");
    let base = std::fs::read_to_string(example()).unwrap();
    for (rpm, code) in [("1e300", 2), ("3000", 2), ("300", 0)] {
        let case = dir.join(format!("{rpm}.toml"));
        let text = support::replaced(
            &base,
            "rotation_speed = \"20 rpm\"",
            &format!("rotation_speed = \"{rpm} rpm\""),
        );
        std::fs::write(&case, text).unwrap();
        let o = support::repose(&["check", case.to_str().unwrap()]);
        let printed = support::text(&o);
        assert_eq!(o.status.code(), Some(code), "{rpm}: {printed}");
        assert!(
            printed.contains("experiment.rotating_drum.rotation_speed")
                && printed.contains("critical speed ω_c = √(2g/D) = 211.5 rpm"),
            "{rpm}: {printed}"
        );
        if code == 2 {
            assert!(printed.contains("at most 2115 rpm"), "{printed}");
        } else {
            assert!(
                printed.contains("warning:") && printed.contains("centrifuges"),
                "{printed}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A count of beads that the drum cannot hold at its loose packing is refused in the drum's
/// own keys (they would wait for room that never comes, and the test run on fewer).
#[test]
fn a_drum_given_more_beads_than_it_holds_is_refused() {
    let dir = support::temp("drum-count");
    let base = std::fs::read_to_string(example()).unwrap();
    let case = dir.join("case.toml");
    let text = support::replaced(&base, "fill_fraction = 0.5", "count = 1000");
    std::fs::write(&case, text).unwrap();
    let o = support::repose(&["check", case.to_str().unwrap()]);
    let printed = support::text(&o);
    assert_eq!(o.status.code(), Some(2), "{printed}");
    assert!(
        printed.contains("experiment.rotating_drum.count")
            && printed.contains("do not fit in the drum")
            && printed.contains("lower count to at most 533"),
        "{printed}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
