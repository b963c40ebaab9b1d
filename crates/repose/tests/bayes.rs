//! `repose calibrate` on a Bayesian file (docs/studies.md, "Bayesian calibration"): the shipped
//! `studies/ball-bayes.toml` — two DEM tests of a glass ball on steel, a bounce (the apex of its
//! rebound, set by the restitution) and a roll (the distance to rest, set by the rolling
//! friction), both `[[measurements]]` of the cases, with targets made from runs at e = 0.7,
//! μ_roll = 0.02 — recovers both inside their 95 % intervals within its budget of 30 simulations,
//! writes every output, resumes without running anything again, and after losing runs (as a
//! killed calibration does) runs only those; the dry run plans without running; bad files exit 2
//! naming the key.

mod support;
use support::{json, repose, root, temp, text};

fn study() -> String {
    root().join("studies/ball-bayes.toml").display().to_string()
}

#[test]
fn ball_calibration_recovers_both_parameters_within_30_simulations_and_resumes() {
    let out = temp("ball");
    let o = repose(&["calibrate", &study(), "--out", out.to_str().unwrap(), "-q"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let p = json(&out.join("posterior.json"));
    for (name, truth) in [("e", 0.7), ("μ_roll", 0.02)] {
        let m = &p["parameters"][name];
        let lo = m["interval_95"][0].as_f64().unwrap();
        let hi = m["interval_95"][1].as_f64().unwrap();
        assert!(
            lo <= truth && truth <= hi,
            "{name}: {truth} not in [{lo}, {hi}]: {p:#}"
        );
        assert!(m["mean"].is_f64() && m["median"].is_f64(), "{p:#}");
        assert_eq!(m["identified"], "yes", "{p:#}");
    }
    let simulations = p["simulations"].as_u64().unwrap();
    assert!(simulations <= 30, "{simulations} simulations");
    assert_eq!(p["final"], true);
    assert_eq!(p["correlation"].as_array().unwrap().len(), 2);
    for target in ["bounce", "roll"] {
        let tj = &p["targets"][target];
        assert!(tj["predicted"].is_f64() && tj["measured"].is_f64(), "{p:#}");
        assert_eq!(tj["band_95"].as_array().unwrap().len(), 2);
        assert!(!tj["confirmation"].is_null(), "{p:#}");
    }
    assert!(t.contains(&format!("simulations: {simulations}")), "{t}");
    // Every output; the samples' CSV has a header and a row per sample.
    for f in [
        "samples.csv",
        "runs.csv",
        "corner.svg",
        "corner.png",
        "target-1.svg",
        "target-1.png",
        "target-2.svg",
        "target-2.png",
        "report.html",
    ] {
        assert!(out.join(f).exists(), "no {f}");
    }
    let samples = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert_eq!(samples.lines().next(), Some("e,μ_roll"));
    assert!(samples.lines().count() > 100);
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(runs.lines().count() as u64, simulations + 1, "{runs}");
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains("What these tests identify") && report.contains("<svg"));

    // A second invocation runs nothing and gives the same posterior.
    let o = repose(&["calibrate", &study(), "--out", out.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let again = json(&out.join("posterior.json"));
    assert_eq!(
        again["runs"]["reused"].as_u64(),
        Some(simulations),
        "{again:#}"
    );
    assert_eq!(again["parameters"], p["parameters"]);

    // As if killed in round 2 (runs.csv's stage): two of that round's finished runs and the posterior are
    // gone. The next invocation runs those two only, and ends at the same posterior.
    for run in ["runs/t1/p010-r00", "runs/t1/p011-r00"] {
        std::fs::remove_dir_all(out.join(run)).unwrap();
    }
    std::fs::remove_file(out.join("posterior.json")).unwrap();
    let o = repose(&["calibrate", &study(), "--out", out.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let resumed = json(&out.join("posterior.json"));
    assert_eq!(
        resumed["runs"]["reused"].as_u64(),
        Some(simulations - 2),
        "{resumed:#}"
    );
    assert_eq!(resumed["simulations"].as_u64(), Some(simulations));
    assert_eq!(resumed["parameters"], p["parameters"]);
}

#[test]
fn dry_run_plans_and_runs_nothing() {
    let out = temp("dry");
    let o = repose(&[
        "calibrate",
        &study(),
        "--out",
        out.join("x").to_str().unwrap(),
        "--dry-run",
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("first design: 8 point(s) × 2 target(s) = 16 run(s)"),
        "{t}"
    );
    assert!(t.contains("t1/p007-r00  seed 1007001"), "{t}");
    assert!(t.contains("cost: at most 30 simulation(s)"), "{t}");
    assert!(t.contains("(dry run: nothing was run)"), "{t}");
    assert!(!out.join("x").exists());
}

/// Runs that give no response are recorded and the calibration goes on: the bounce's apex is
/// measured only among balls higher than 15 mm, so below e ≈ 0.58 (half the range) a run has no
/// value. The runs are in runs.csv as "no response", counted in posterior.json, and e = 0.7 is
/// still recovered inside its interval within the budget.
#[test]
fn runs_without_a_response_are_recorded_and_the_calibration_goes_on() {
    let dir = temp("no-response");
    let drop = std::fs::read_to_string(root().join("cases/calibration/ball-drop.toml")).unwrap();
    let case = format!(
        "{drop}\n[[measurements]]\nname = \"high_apex\"\nfield = \"z\"\nacross = \"max\"\ninside = {{ box = {{ min = [\"-50 mm\", \"-50 mm\", \"15 mm\"], max = [\"50 mm\", \"50 mm\", \"40 mm\"] }} }}\nwindow = [\"90 ms\", \"0.25 s\"]\nin_time = \"max\"\nevery = \"0.1 ms\"\n"
    );
    std::fs::write(dir.join("drop-high.toml"), case).unwrap();
    let study = dir.join("calibration.toml");
    std::fs::write(
        &study,
        "[calibration]\nname = \"bounce\"\nmethod = \"bayesian\"\nbudget = 16\nseed = 2\nconfirm_repeats = 1\n\n[[calibration.parameters]]\nname = \"e\"\npath = \"interactions[glass,steel].restitution\"\nrange = [0.3, 0.9]\n\n[[calibration.targets]]\nname = \"bounce\"\nbase_case = \"drop-high.toml\"\nresponse = \"measurements.high_apex\"\nmean = 0.019482145090993656\ntolerance = 0.0005\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = repose(&[
        "calibrate",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // The user is told how many runs gave no value, and why the first did.
    let said = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        said.contains("target 'bounce': ")
            && said.contains("run(s) gave no value")
            && said.contains("no number at measurements.high_apex"),
        "{said}"
    );
    let p = json(&out.join("posterior.json"));
    let failed = p["runs"]["no_response"].as_u64().unwrap();
    assert!(failed >= 1, "{p:#}");
    assert_eq!(p["targets"]["bounce"]["failed_runs"].as_u64(), Some(failed));
    assert!(p["simulations"].as_u64().unwrap() <= 16);
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(
        runs.matches(",no response,").count() as u64,
        failed,
        "{runs}"
    );
    let e = &p["parameters"]["e"]["interval_95"];
    let (lo, hi) = (e[0].as_f64().unwrap(), e[1].as_f64().unwrap());
    assert!(lo <= 0.7 && 0.7 <= hi, "0.7 not in [{lo}, {hi}]: {p:#}");
}

#[test]
fn bad_files_exit_2_naming_the_key() {
    let dir = temp("bad");
    let drop = root().join("cases/calibration/ball-drop.toml");
    let file = |body: &str| {
        let path = dir.join("bad.toml");
        std::fs::write(
            &path,
            format!(
                "[calibration]\nname = \"x\"\nmethod = \"bayesian\"\n{body}\n[[calibration.parameters]]\nname = \"e\"\npath = \"interactions[glass,steel].restitution\"\nrange = [0.3, 0.9]\n"
            )
            .replace("BASE", &drop.display().to_string()),
        )
        .unwrap();
        path
    };
    let target = "[[calibration.targets]]\nname = \"bounce\"\nbase_case = 'BASE'\nresponse = \"kinetic_energy\"\nmean = 5e-5\n";
    for (body, expect) in [
        (
            format!("budget = 30\n{target}tolerance = 1e-6\nsdd = 1"),
            "unknown field `sdd`",
        ),
        (
            format!("{target}tolerance = 1e-6"),
            "missing field `budget`",
        ),
        (
            format!("budget = 30\n{target}tolerance = 1e-6\nsd = 1e-6\nn = 3"),
            "calibration.targets[0]: needs either sd > 0 and n ≥ 2",
        ),
        (
            format!("budget = 5\n{target}tolerance = 1e-6"),
            "calibration.budget: a budget of 5 simulations",
        ),
        (
            format!(
                "budget = 30\n{target}tolerance = 1e-6\nset = {{ \"interactions[glass,wood].sliding_friction\" = 0.1 }}"
            ),
            "calibration.targets[0] at the centre of the ranges",
        ),
        (
            format!("budget = 30\n{target}tolerance = 1e-6")
                .replace("\"kinetic_energy\"", "\"kinetik_energy\""),
            "calibration.targets[0].response",
        ),
    ] {
        let path = file(&body);
        let o = repose(&["calibrate", path.to_str().unwrap(), "--dry-run"]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{body}: {t}");
        assert!(t.contains(expect), "{body}: expected '{expect}' in {t}");
    }
    // A range that the case refuses (restitution above 1) is caught before anything runs.
    let path = file(&format!("budget = 30\n{target}tolerance = 1e-6"))
        .display()
        .to_string();
    let text_of = std::fs::read_to_string(&path)
        .unwrap()
        .replace("[0.3, 0.9]", "[0.3, 1.5]");
    std::fs::write(&path, text_of).unwrap();
    let o = repose(&["calibrate", &path, "--dry-run"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("at the upper ends") && t.contains("restitution"),
        "{t}"
    );
}

/// A Bayesian file of one target (the ball drop's apex) with `parameters` and `extra` keys in
/// `[calibration]`, written into `dir`.
fn bayes_file(dir: &std::path::Path, extra: &str, parameters: &str) -> std::path::PathBuf {
    let drop = root().join("cases/calibration/ball-drop.toml");
    let path = dir.join("c.toml");
    std::fs::write(
        &path,
        format!(
            "[calibration]\nname = \"x\"\nmethod = \"bayesian\"\n{extra}\n{parameters}\n\
             [[calibration.targets]]\nname = \"bounce\"\nbase_case = '{}'\n\
             response = \"measurements.apex\"\nmean = 0.0195\ntolerance = 0.0005\n",
            drop.display()
        ),
    )
    .unwrap();
    path
}

const E: &str = "[[calibration.parameters]]\nname = \"e\"\npath = \"interactions[glass,steel].restitution\"\nrange = [0.3, 0.9]\n";

/// `repose calibrate FILE --out DIR/out -q`, and whether any run folder was made.
fn calibrate_in(dir: &std::path::Path, file: &std::path::Path) -> (std::process::Output, bool) {
    let out = dir.join("out");
    let _ = std::fs::remove_dir_all(&out);
    let o = repose(&[
        "calibrate",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    (o, out.join("runs").exists())
}

/// Issue 27: calibration files that calibrate something else are refused before any run
/// (exit 2, naming the key): two parameters that write one key (a restitution then reported as
/// "μ_roll identified"), `path = []`, `range = [0.3, 0.5, 0.9]` (read as [0.3, 0.5]), a
/// parameter that `calibration.set` or a target's `set` also writes; a misspelt measurement
/// response is refused before any run as well.
#[test]
fn files_that_calibrate_something_else_are_refused_before_any_run() {
    let dir = temp("something-else");
    let cases = [
        (
            "budget = 30".to_string(),
            format!(
                "{E}[[calibration.parameters]]\nname = \"μ_roll\"\npath = \"interactions[steel,glass].restitution\"\nrange = [0.01, 0.05]\n"
            ),
            "calibration.parameters[1].path",
        ),
        (
            "budget = 30".into(),
            E.replace(
                "path = \"interactions[glass,steel].restitution\"",
                "path = []",
            ),
            "calibration.parameters[0].path",
        ),
        (
            "budget = 30".into(),
            E.replace("[0.3, 0.9]", "[0.3, 0.5, 0.9]"),
            "calibration.parameters[0].range",
        ),
        (
            "budget = 30\nset = { \"interactions[glass,steel].restitution\" = 0.5 }".into(),
            E.to_string(),
            "calibration.parameters[0].path",
        ),
    ];
    for (extra, parameters, key) in &cases {
        let file = bayes_file(&dir, extra, parameters);
        let (o, ran) = calibrate_in(&dir, &file);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{key}: {t}");
        assert!(t.contains(&format!("{key}: ")), "{key}: {t}");
        assert!(!ran, "{key}: runs were made");
    }
    // A target's own set on a calibrated key.
    let file = bayes_file(&dir, "budget = 30", E);
    let text_of = std::fs::read_to_string(&file).unwrap().replace(
        "tolerance = 0.0005\n",
        "tolerance = 0.0005\nset = { \"interactions[glass,steel].restitution\" = 0.5 }\n",
    );
    std::fs::write(&file, text_of).unwrap();
    let (o, ran) = calibrate_in(&dir, &file);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("calibration.targets[0].set.interactions[glass,steel].restitution: "),
        "{t}"
    );
    assert!(!ran);
    // A misspelt measurement.
    let file = bayes_file(&dir, "budget = 30", E);
    let text_of = std::fs::read_to_string(&file)
        .unwrap()
        .replace("measurements.apex", "measurements.apx");
    std::fs::write(&file, text_of).unwrap();
    let (o, ran) = calibrate_in(&dir, &file);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("calibration.targets[0].response") && t.contains("did you mean 'apex'"),
        "{t}"
    );
    assert!(!ran);
}

/// Issue 27: `particles` had no upper bound (1e12 aborted after the design runs), and the hint
/// to seven parameters or `batch = 0` was "raise budget". Each is refused before any run with
/// its own key and words; a missing `method = "bayesian"` and a seed beyond 2⁶³ − 1 were
/// reported as "unknown field `batch`" and are now named.
#[test]
fn settings_out_of_range_are_named_with_their_own_hint() {
    let dir = temp("settings");
    let seven: String = (0..7)
        .map(|i| {
            format!(
                "[[calibration.parameters]]\nname = \"p{i}\"\npath = \"interactions[glass,steel].sliding_friction{}\"\nrange = [0.1, 0.5]\n",
                if i == 0 { String::new() } else { format!("_{i}") }
            )
        })
        .collect();
    let cases = [
        (
            "budget = 30\nparticles = 1000000000000",
            E.to_string(),
            "calibration.particles",
            "10000",
        ),
        (
            "budget = 30\nbatch = 0",
            E.to_string(),
            "calibration.batch",
            "at least one",
        ),
        ("budget = 300", seven, "calibration.parameters", "at most 6"),
    ];
    for (extra, parameters, key, words) in &cases {
        let file = bayes_file(&dir, extra, parameters);
        let (o, ran) = calibrate_in(&dir, &file);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{key}: {t}");
        assert!(
            t.contains(&format!("{key}: ")) && t.contains(words),
            "{key}: {t}"
        );
        assert!(!t.contains("raise budget"), "{key}: {t}");
        assert!(!ran);
    }
    // No method: the Bayesian keys are named, and the missing method.
    let file = bayes_file(&dir, "budget = 30\nbatch = 2", E);
    let text_of = std::fs::read_to_string(&file)
        .unwrap()
        .replace("method = \"bayesian\"\n", "");
    std::fs::write(&file, text_of).unwrap();
    let (o, _) = calibrate_in(&dir, &file);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("method = \"bayesian\""), "{t}");
    assert!(!t.contains("unknown field `batch`"), "{t}");
    // A seed of 2⁶⁴ − 1.
    let file = bayes_file(
        &dir,
        "budget = 30\nbatch = 2\nseed = 18446744073709551615",
        E,
    );
    let (o, _) = calibrate_in(&dir, &file);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("seed"), "{t}");
    assert!(!t.contains("unknown field `batch`"), "{t}");
}

/// Issue 27: with `particles = 1e7` the sampler ran for more than ten minutes and ignored the
/// first SIGTERM. At the cap (10 000 particles, seconds of sampling) a SIGTERM during the first
/// round's sampling ends the calibration within a couple of seconds with the study's
/// interrupted status (143), before any posterior is written; the runs made are kept, and the
/// same command goes on from them without running them again.
#[test]
fn sigterm_during_sampling_stops_the_calibration_at_once() {
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};
    let dir = temp("sigterm");
    let roll = "[[calibration.parameters]]\nname = \"μ_roll\"\npath = \"interactions[glass,steel].rolling_friction\"\nrange = [0.01, 0.05]\n";
    let file = bayes_file(
        &dir,
        "budget = 10\nfirst_design = 3\nbatch = 1\nconfirm_repeats = 1\nparticles = 10000",
        &format!("{E}{roll}"),
    );
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["calibrate", file.to_str().unwrap(), "--out"])
        .arg(&out)
        .args(["-q", "--jobs", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // runs.csv is written once the design's runs are done, just before the first round's fits
    // and sampling.
    let started = Instant::now();
    while !out.join("runs.csv").exists() {
        assert!(child.try_wait().unwrap().is_none(), "ended before sampling");
        assert!(started.elapsed() < Duration::from_secs(120), "no runs.csv");
        std::thread::sleep(Duration::from_millis(10));
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let signalled = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if signalled.elapsed() > Duration::from_secs(3) {
            let _ = child.kill();
            panic!("still sampling 3 s after SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let o = child.wait_with_output().unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(143), "{t}");
    assert!(t.contains("interrupted (SIGTERM)"), "{t}");
    assert!(!out.join("posterior.json").exists(), "the round ended: {t}");
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 4, "{runs}");
    // The same command goes on without running the design again (only its dry run here: the
    // plan says the three runs are done).
    let o = repose(&[
        "calibrate",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--dry-run",
    ]);
    assert!(o.status.success(), "{}", text(&o));
}
