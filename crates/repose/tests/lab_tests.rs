//! End to end through the `repose` binary: the hopper discharge and the bulk density tests on
//! the small sphere cases of cases/examples/ (fill, gate or pour, discharge or strike-off,
//! summary.json, pictures), and `repose check` printing their apparatus.

use std::path::PathBuf;
use std::process::Command;

mod support;
use support::phases;

fn example(name: &str) -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases/examples/").to_string() + name
}

/// Runs `case` into a fresh folder; its summary, the folder and what `repose run` printed.
fn run(case: &str, tag: &str) -> (serde_json::Value, PathBuf, String) {
    let out = std::env::temp_dir().join(format!("repose-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["run", case, "--out", out.to_str().unwrap()])
        .args(["--threads", "2"])
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success(),
        "{printed}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (s, out, printed)
}

/// Each of `lines` is a line of `printed`, and `printed` is not the funnel's.
fn prints(printed: &str, lines: &[String]) {
    for line in lines {
        assert!(
            printed.lines().any(|l| l == line),
            "'{line}' is not a line of\n{printed}"
        );
    }
    assert!(!printed.contains("piling test"), "{printed}");
}

/// 1000 spheres of 4 mm through a 24 mm orifice (6 d): the discharge curve rises, the steady
/// rate is positive and of the order of Beverloo's prediction. The bound is loose on purpose
/// (a factor of two either way): the orifice is only 6 d and the bed shallow, where Beverloo's
/// constants are least sure; the validation test (tests/lab_validation.rs) fits C and k.
#[test]
fn hopper_discharge_of_spheres_runs_end_to_end() {
    let (s, out, printed) = run(&example("hopper-discharge-spheres.toml"), "hopper");
    let e = &s["experiment"];
    assert_eq!(e["kind"], "hopper_discharge");
    let p = phases(e);
    assert_eq!(p[0], ("fill".into(), "at rest".into()), "{e:#}");
    assert_eq!(p[1].0, "discharge");
    assert!(
        s["status"].as_str().unwrap().starts_with("completed"),
        "{s:#}"
    );
    let rate = s["mass_flow_rate"].as_f64().expect("a rate");
    assert_eq!(e["mass_flow_rate"], s["mass_flow_rate"]);
    let predicted = e["beverloo"]["mass_flow_rate"]
        .as_f64()
        .expect("a prediction");
    assert!(
        rate > 0.0 && (0.5..2.0).contains(&(rate / predicted)),
        "{rate} {predicted}"
    );
    // The bulk density measured in the hopper is that of a random packing of glass spheres.
    let rho = e["beverloo"]["bulk_density"].as_f64().unwrap();
    assert!(rho > 0.5 * 2500.0 && rho < 0.66 * 2500.0, "{rho}");
    assert!((e["beverloo"]["particle_diameter"].as_f64().unwrap() - 0.004).abs() < 1e-9);
    // The discharged mass never decreases and ends at what left the hopper.
    let mass: Vec<f64> = e["discharge"]["mass"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_f64().unwrap())
        .collect();
    assert!(mass.windows(2).all(|w| w[1] >= w[0] - 1e-12));
    assert!(out.join("discharge.png").exists() && out.join("discharge.svg").exists());
    // `repose run` says the result in the hopper's words (not the funnel's "piling test").
    let b = &e["beverloo"];
    let fit = &e["steady_fit"];
    let n = |v: &serde_json::Value| v.as_f64().unwrap();
    prints(
        &printed,
        &[
            format!("hopper discharge: {}", s["status"].as_str().unwrap()),
            format!(
                "mass flow rate: {rate:.4} ± {:.4} kg/s (the slope and its standard error, \
                 fitted from {:.2} s to {:.2} s after the opening)",
                n(&e["mass_flow_rate_sd"]),
                n(&fit["start"]),
                n(&fit["end"])
            ),
            format!(
                "  Beverloo: {predicted:.4} kg/s (C = {}, k = {}), measured/Beverloo {:.2}",
                b["c"],
                b["k"],
                rate / predicted
            ),
            format!(
                "  bulk density ρ_b = {rho:.1} kg/m³ in the filled hopper, particle diameter \
                 d = 4.00 mm"
            ),
            format!("picture: {}", out.join("discharge.png").display()),
        ],
    );
    assert!(printed.contains("  fill      0.000 s to "), "{printed}");
    assert!(printed.contains("  discharge "), "{printed}");
}

/// 1300 spheres of 4 mm poured into a 40 mm container and struck off: the solid fraction is
/// that of a loose random packing in a narrow container. Random loose packing of frictional
/// spheres is 0.55–0.60 (Onoda & Liniger 1990); a container 10 d wide loosens it by its wall
/// layer (about 0.4 d of lower density around the rim), so 0.50–0.62 is accepted.
#[test]
fn bulk_density_of_spheres_runs_end_to_end() {
    let (s, out, printed) = run(&example("bulk-density-spheres.toml"), "bulk");
    let e = &s["experiment"];
    assert_eq!(e["kind"], "bulk_density");
    assert_eq!(phases(e), [("pour".to_string(), "at rest".to_string())]);
    let rho = s["bulk_density"].as_f64().expect("a bulk density");
    let phi = e["solid_fraction"].as_f64().unwrap();
    assert!((rho / 2500.0 - phi).abs() < 1e-9);
    assert!((0.50..0.62).contains(&phi), "solid fraction {phi}");
    let inside = e["count_inside"].as_u64().unwrap();
    let sphere = 2500.0 * std::f64::consts::PI / 6.0 * 0.004f64.powi(3);
    assert!((e["mass_inside"].as_f64().unwrap() - inside as f64 * sphere).abs() < 1e-9);
    assert!(out.join("container.png").exists() && out.join("container.svg").exists());
    // `repose run` says the result in the bulk density test's words.
    let p = &e["particles"];
    prints(
        &printed,
        &[
            format!("bulk density test: {}", s["status"].as_str().unwrap()),
            format!(
                "  particles: {} inserted, {} overflowed (deleted); 0 shock(s) from 150.0 mm, \
                 {} refilled after them",
                p["inserted"], p["overflowed_and_deleted"], e["refill_count"]
            ),
            format!("bulk density ρ_b = {rho:.1} kg/m³, solid fraction {phi:.3}"),
            format!(
                "  inside the container (0.050 L, struck off level with the rim): {inside} \
                 particles, {:.2} g; {} struck off",
                e["mass_inside"].as_f64().unwrap() * 1e3,
                e["struck_off"]
            ),
            format!("picture: {}", out.join("container.png").display()),
        ],
    );
    assert!(printed.contains("  pour      0.000 s to "), "{printed}");
}

/// Three shocks: the phases are the pour, then per shock a fall that ends on the impact after
/// the free-fall time √(2h/g) = 174.9 ms for h = 150 mm (within one step), and a settle, then the
/// refill (ISO 17828 refills the container to full after the shocks: by default a fifth of
/// `count` more, 260 here, poured from the same place) ending at rest; the shaken bed reaches the
/// rim and its bulk density stays within 5 % of the poured one. The spheres get more rolling
/// friction and less restitution than the example's, and a lower pour. Whether the shocks compact
/// the bed is not asserted: for these spheres, already near random loose packing in a container
/// 10 d wide, they did not (solid fraction 0.546 shaken, 0.551 poured, a difference within the
/// scatter of one fill of about 800 spheres); the ball's bounce in repose-lab `bulk` checks the
/// shock itself against e² h.
#[test]
fn shocks_run_as_falls_and_impacts() {
    let base = std::fs::read_to_string(example("bulk-density-spheres.toml")).unwrap();
    let mut base = base;
    for (from, to) in [
        ("rolling_friction = 0.05", "rolling_friction = 0.3"),
        ("restitution = 0.5", "restitution = 0.3"),
        ("pour_height = \"40 mm\"", "pour_height = \"10 mm\""),
    ] {
        base = support::replaced(&base, from, to);
    }
    let shaken = support::replaced(
        &base,
        "fill_time_limit = \"2 s\"\n",
        "fill_time_limit = \"2 s\"\nshocks = 3\n",
    );
    let dir = std::env::temp_dir().join(format!("repose-shocks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut summaries = Vec::new();
    for (name, text) in [("loose", &base), ("shaken", &shaken)] {
        let case = dir.join(format!("{name}.toml"));
        std::fs::write(&case, text).unwrap();
        summaries.push(run(case.to_str().unwrap(), name).0);
    }
    let p = phases(&summaries[1]["experiment"]);
    assert_eq!(p.len(), 8, "{p:?}");
    assert_eq!(p[1], ("shock".into(), "impact".into()));
    assert_eq!(p[2].0, "settle");
    assert_eq!(p[7], ("refill".into(), "at rest".into()));
    let shaken_e = &summaries[1]["experiment"];
    assert_eq!(shaken_e["refill_count"], 260);
    assert_eq!(shaken_e["particles"]["inserted"], 1300 + 260);
    assert_eq!(summaries[0]["experiment"]["particles"]["inserted"], 1300);
    // A study of the shaken case may take the refill's count and phases as responses.
    let case = repose_case::load(&dir.join("shaken.toml")).unwrap_or_else(|e| panic!("{e}"));
    for path in [
        "experiment.refill_count",
        "experiment.phases[7].end",
        "bulk_density",
    ] {
        assert_eq!(
            repose::study::response::check_response(path, &case),
            Ok(()),
            "{path}"
        );
    }
    let e = &summaries[1]["experiment"]["phases"][1];
    let fall = e["end"].as_f64().unwrap() - e["start"].as_f64().unwrap();
    let expected = (2.0f64 * 0.15 / 9.81).sqrt();
    assert!(
        (fall - expected).abs() < 1e-4,
        "fall {fall} s against {expected} s"
    );
    let density = |s: &serde_json::Value| s["bulk_density"].as_f64().expect("a bulk density");
    let (loose, shaken) = (density(&summaries[0]), density(&summaries[1]));
    assert!(
        (shaken / loose - 1.0).abs() < 0.05,
        "shaken {shaken} against loose {loose}"
    );
}

/// A pour too small for the container (700 spheres where about 800 fill it): ISO 17828 pours until
/// a cone stands over the rim, so the test tops the bed up (a fifth of `count`, 140, each time,
/// until at rest) while it is short of the rim, and then measures it; the bulk density is that
/// of the full pour of the example within 3 % (the same packing struck off at the same rim; one
/// fill's scatter is about 1 %). With `top_ups = 0` the same pour gives no value and says why.
#[test]
fn a_bed_short_of_the_rim_is_topped_up_until_it_reaches_it() {
    let dir = support::temp("top-up");
    let base = std::fs::read_to_string(example("bulk-density-spheres.toml")).unwrap();
    let short = support::replaced(&base, "count = 1300\n", "count = 700\n");
    let never = support::replaced(
        &short,
        "fill_time_limit = \"2 s\"\n",
        "fill_time_limit = \"2 s\"\ntop_ups = 0\n",
    );
    let mut summaries = Vec::new();
    for (name, text) in [("short", &short), ("never", &never)] {
        let case = dir.join(format!("{name}.toml"));
        std::fs::write(&case, text).unwrap();
        summaries.push(run(case.to_str().unwrap(), name));
    }
    let (s, _, printed) = &summaries[0];
    let e = &s["experiment"];
    let p = phases(e);
    let n = e["top_ups"].as_u64().unwrap();
    assert!((1..=3).contains(&n), "{p:?}");
    assert_eq!(p.len(), 1 + n as usize, "{p:?}");
    assert!(
        p[1..]
            .iter()
            .all(|(name, end)| name == "top-up" && end == "at rest"),
        "{p:?}"
    );
    assert_eq!(e["top_up_count"], 140);
    assert_eq!(e["particles"]["inserted"].as_u64(), Some(700 + 140 * n));
    assert!(
        printed.contains(&format!(
            "the bed was short of the rim: {n} top-up(s) of 140 particles"
        )),
        "{printed}"
    );
    let topped = s["bulk_density"]
        .as_f64()
        .expect("a bulk density after the top-ups");
    let (full, _, _) = run(&example("bulk-density-spheres.toml"), "full");
    let full = full["bulk_density"].as_f64().unwrap();
    assert!(
        (topped / full - 1.0).abs() < 0.03,
        "topped up {topped} against {full}"
    );
    let (never, _, _) = &summaries[1];
    assert!(never["bulk_density"].is_null(), "{never:#}");
    let why = never["experiment"]["measurement_error"].as_str().unwrap();
    assert!(why.contains("does not reach the rim"), "{why}");
    assert_eq!(phases(&never["experiment"]).len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Stopped in each phase, the pour and its top-ups, and resumed: the same bits (each top-up's
/// schedule is given to the pour's factory again on resume).
#[test]
fn a_topped_up_bulk_density_test_resumes_bit_for_bit() {
    bulk_density_with_resumes_bit_for_bit("top-up-ckpt", "count = 1300\n", "count = 700\n");
}

/// `repose check` prints each apparatus.
#[test]
fn check_prints_the_apparatus() {
    for (case, words) in [
        (
            "hopper-discharge-spheres.toml",
            "experiment hopper_discharge",
        ),
        ("bulk-density-spheres.toml", "experiment bulk_density"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_repose"))
            .args(["check", &example(case)])
            .output()
            .unwrap();
        let printed = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "{printed}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(printed.contains(words), "{printed}");
    }
}

/// The hopper stopped in its fill and its discharge (a checkpoint each time) and resumed on 1 and
/// 3 threads ends with the bits of an uninterrupted run: the mass samples taken before a stop
/// travel in the checkpoint, so the rate and its fit are the same.
#[test]
fn a_hopper_stopped_in_each_phase_resumes_bit_for_bit() {
    let dir = support::temp("hopper-ckpt");
    let case = PathBuf::from(example("hopper-discharge-spheres.toml"));
    support::assert_resumes_bit_for_bit(&case, &dir, "0.05 s", &["discharge.svg", "discharge.png"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The bulk-density test with one shock (pour, fall, settle, refill) stopped in each of its
/// phases and resumed ends with the same bits: within the refill the pour's factory is given its
/// new schedule again, and its random stream goes on from the checkpoint.
#[test]
fn a_bulk_density_test_stopped_in_each_phase_resumes_bit_for_bit() {
    bulk_density_with_resumes_bit_for_bit(
        "bulk-ckpt",
        "fill_time_limit = \"2 s\"\n",
        "fill_time_limit = \"2 s\"\nshocks = 1\n",
    );
}

/// The bulk-density example with `from` replaced by `to`, stopped in each of its phases and
/// resumed: the same bits as the run never stopped (`support::assert_resumes_bit_for_bit`).
fn bulk_density_with_resumes_bit_for_bit(tag: &str, from: &str, to: &str) {
    let dir = support::temp(tag);
    let base = std::fs::read_to_string(example("bulk-density-spheres.toml")).unwrap();
    let case = dir.join("case.toml");
    std::fs::write(&case, support::replaced(&base, from, to)).unwrap();
    support::assert_resumes_bit_for_bit(&case, &dir, "0.05 s", &["container.svg", "container.png"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reproduction: the example with `shocks = 3` and a duration of 1.2 s ends after one of
/// the three shocks. It reported the density of a bed shaken once (1218 kg/m³ where the whole
/// protocol gives 1410) as "completed", and a study took it as its response. Now there is no
/// density, the status names the phase the duration came in, and `repose run` says so.
#[test]
fn a_bulk_density_test_the_duration_cuts_short_reports_no_density() {
    let dir = support::temp("bulk-cut");
    let base = std::fs::read_to_string(example("bulk-density-spheres.toml")).unwrap();
    let shaken = support::replaced(
        &base,
        "fill_time_limit = \"2 s\"\n",
        "fill_time_limit = \"2 s\"\nshocks = 3\n",
    );
    let case = dir.join("case.toml");
    let cut = support::replaced(&shaken, "duration = \"3 s\"", "duration = \"1.2 s\"");
    std::fs::write(&case, cut).unwrap();
    let s = support::assert_unfinished(&case, &dir.join("out"), "bulk_density", "of 3");
    assert!(s["experiment"]["measurement_error"].is_string(), "{s:#}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The hopper whose discharge the run's duration cuts short: its rate was fitted to what had
/// flowed and reported; now it gives none, and names the phase.
#[test]
fn a_hopper_discharge_the_duration_cuts_short_reports_no_rate() {
    let dir = support::temp("hopper-cut");
    let base = std::fs::read_to_string(example("hopper-discharge-spheres.toml")).unwrap();
    let case = dir.join("case.toml");
    let cut = support::replaced(&base, "duration = \"3 s\"", "duration = \"0.6 s\"");
    std::fs::write(&case, cut).unwrap();
    let s = support::assert_unfinished(&case, &dir.join("out"), "mass_flow_rate", "discharge");
    assert_eq!(
        phases(&s["experiment"])[0],
        ("fill".into(), "at rest".into())
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A hopper given more particles than it holds at a loose packing (5000 spheres of 4 mm where
/// its 50 × 80 mm cylinder holds 2812 at a solid fraction of 0.6) is refused in its own keys:
/// they would wait for room that never comes, and the test run on fewer.
#[test]
fn a_hopper_given_more_particles_than_it_holds_is_refused() {
    let dir = support::temp("hopper-count");
    let base = std::fs::read_to_string(example("hopper-discharge-spheres.toml")).unwrap();
    let case = dir.join("case.toml");
    std::fs::write(
        &case,
        support::replaced(&base, "count = 1000", "count = 5000"),
    )
    .unwrap();
    let o = support::repose(&["check", case.to_str().unwrap()]);
    let printed = support::text(&o);
    assert_eq!(o.status.code(), Some(2), "{printed}");
    assert!(
        printed.contains("experiment.hopper_discharge.count")
            && printed.contains("do not fit in the hopper")
            && printed.contains("lower count to at most 2812")
            && printed.contains("container_diameter or container_height"),
        "{printed}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
