//! Issue 11, the input and engine edges (defects 1, 3, 4, 6 and 8), each from its reproduction
//! on the issue's case "M" (one glass ball dropped on a steel plate): confined outputs, no hang
//! on non-finite state, no abort or hang on huge counts, capped input files, time-step edges and
//! a capped thread count. Every test runs the real binary; none may hang (a deadline kills it).

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The issue's case "M".
const M: &str = r#"[simulation]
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
"#;

/// A scratch folder for one test, emptied first.
fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("repose-inputs-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// M with `from` replaced by `to` (each must be in it).
fn m_with(edits: &[(&str, &str)]) -> String {
    let mut text = M.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "M has no {from:?}");
        text = text.replacen(from, to, 1);
    }
    text
}

struct Ran {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    seconds: f64,
}

impl Ran {
    fn text(&self) -> String {
        format!("{}{}", self.stdout, self.stderr)
    }
}

/// Runs the binary with `args`, killing it after `limit` (then the test fails: a hang).
fn repose(args: &[&str], limit: Duration) -> Ran {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the repose binary starts");
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let reader_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("repose {args:?} did not end within {limit:?} (a hang)");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Ran {
        code: status.code(),
        stdout: reader.join().unwrap(),
        stderr: reader_err.join().unwrap(),
        seconds: start.elapsed().as_secs_f64(),
    }
}

const SHORT: Duration = Duration::from_secs(60);

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

// Defect 1: outputs confined to the output folder.

#[test]
fn an_output_path_out_of_the_output_folder_is_refused_naming_the_key() {
    let dir = scratch("escape");
    // The reproduction: `file = "../self.toml"` in self.toml overwrote the case file itself.
    let text = m_with(&[(
        "states = { every = 0.005 }",
        "states = { every = 0.005, file = \"../self.toml\" }",
    )]);
    let case = write(&dir, "self.toml", &text);
    let out = dir.join("self.out").display().to_string();
    for args in [vec!["check", &case], vec!["run", &case, "--out", &out]] {
        let r = repose(&args, SHORT);
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.text());
        assert!(r.stderr.contains("output.states.file"), "{}", r.stderr);
        assert!(r.stderr.contains(".."), "{}", r.stderr);
    }
    assert_eq!(
        std::fs::read_to_string(&case).unwrap(),
        text,
        "the case was overwritten"
    );

    // Absolute paths, for states and VTK: every run of a study would share one file.
    let shared = dir.join("shared.csv").display().to_string();
    for (from, to, key) in [
        (
            "states = { every = 0.005 }",
            format!("states = {{ every = 0.005, file = {shared:?} }}"),
            "output.states.file",
        ),
        (
            "states = { every = 0.005 }",
            format!(
                "vtk = {{ every = 0.005, folder = {:?} }}",
                dir.join("frames").display().to_string()
            ),
            "output.vtk.folder",
        ),
    ] {
        let case = write(&dir, "absolute.toml", &m_with(&[(from, &to)]));
        let r = repose(&["run", &case, "--out", &out], SHORT);
        assert_eq!(r.code, Some(2), "{}", r.text());
        assert!(r.stderr.contains(key), "{}", r.stderr);
        assert!(r.stderr.contains("absolute path"), "{}", r.stderr);
    }
    assert!(!dir.join("shared.csv").exists() && !dir.join("frames").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_study_whose_base_case_writes_outside_its_run_folder_is_refused() {
    let dir = scratch("study-escape");
    let shared = dir.join("shared.csv").display().to_string();
    write(
        &dir,
        "base.toml",
        &m_with(&[(
            "states = { every = 0.005 }",
            &format!("states = {{ every = 0.005, file = {shared:?} }}"),
        )]),
    );
    let study = write(
        &dir,
        "s.toml",
        "[study]\nname = \"s\"\nbase_case = \"base.toml\"\nrepeats = 2\nresponse = \"simulated_time\"\n\
         [[study.parameters]]\npath = \"interactions[glass,steel].restitution\"\nvalues = [0.3, 0.6]\n",
    );
    let out = dir.join("s.study").display().to_string();
    let r = repose(&["sweep", &study, "--out", &out, "-q"], SHORT);
    assert_eq!(r.code, Some(2), "{}", r.text());
    assert!(r.stderr.contains("output.states.file"), "{}", r.stderr);
    assert!(
        !dir.join("shared.csv").exists(),
        "a run wrote the shared file"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn a_symbolic_link_out_of_the_output_folder_is_refused_at_run_time() {
    let dir = scratch("symlink");
    let outside = dir.join("outside");
    let out = dir.join("out");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink(&outside, out.join("link")).unwrap();
    let case = write(
        &dir,
        "c.toml",
        &m_with(&[(
            "states = { every = 0.005 }",
            "states = { every = 0.005, file = \"link/states.csv\" }",
        )]),
    );
    // The static check cannot see the folder: check passes, the run refuses.
    assert_eq!(repose(&["check", &case], SHORT).code, Some(0));
    let r = repose(&["run", &case, "--out", &out.display().to_string()], SHORT);
    assert_eq!(r.code, Some(2), "{}", r.text());
    assert!(
        r.stderr.contains("output.states.file") && r.stderr.contains("symbolic link"),
        "{}",
        r.stderr
    );
    assert!(
        !outside.join("states.csv").exists(),
        "written through the link"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// Defect 3: non-finite state never hangs.

#[test]
fn a_particle_gone_to_infinity_stops_the_run_with_exit_3() {
    let dir = scratch("infinite");
    // The reproduction: 27 balls 10.1 mm apart, no walls, no gravity, and one ball with a
    // velocity of −1.7e308 m/s, which reaches −inf after about 12 000 steps; the neighbour
    // build's cell-growing loop then never ended.
    let mut text = m_with(&[
        ("duration = 0.02", "duration = 1.1\ngravity = [0, 0, 0]"),
        (
            "[[particles]]\nshape = \"ball\"\nmaterial = \"glass\"\nposition = [\"0 mm\", \"0 mm\", \"10 mm\"]\n",
            "",
        ),
    ]);
    let walls = text.find("[[walls]]").unwrap();
    let output = text.find("[output]").unwrap();
    text.replace_range(walls..output, "");
    text = text.replace("states = { every = 0.005 }", "states = { every = 0.5 }");
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                text.push_str(&format!(
                    "[[particles]]\nshape = \"ball\"\nmaterial = \"glass\"\nposition = [\"{} mm\", \"{} mm\", \"{} mm\"]\n",
                    10.1 * i as f64,
                    10.1 * j as f64,
                    10.1 * k as f64
                ));
            }
        }
    }
    text.push_str(
        "[[particles]]\nshape = \"ball\"\nmaterial = \"glass\"\nposition = [-0.5, -0.5, -0.5]\n\
         velocity = [-1.7e308, 0, 0]\n",
    );
    let case = write(&dir, "inf.toml", &text);
    let out = dir.join("out").display().to_string();
    let r = repose(&["run", &case, "--out", &out, "-q"], SHORT);
    assert_eq!(r.code, Some(3), "{}", r.text());
    // The ball with the velocity is particle 27 (ids count from 0 in file order).
    assert!(r.stderr.contains("at particle 27"), "{}", r.stderr);
    assert!(r.stderr.contains("not finite"), "{}", r.stderr);
    assert!(r.stderr.contains("t = "), "{}", r.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}

// Defect 4: huge counts.

const FACTORY: &str = r#"[[factories]]
name = "feed"
mix = [{ shape = "ball", material = "glass" }]
region = { box = { min = [-0.05, -0.05, 0.05], max = [0.05, 0.05, 0.1] } }
"#;

#[test]
fn a_huge_factory_count_reserves_only_what_can_be_inserted() {
    let dir = scratch("huge-rate");
    // count = 10⁹ at 1000/s for 0.02 s: 21 can be inserted. check printed "ok: can run" beside
    // an estimate of 788,400 MB, and run aborted on a 24 GB allocation.
    let text = format!("{M}{FACTORY}count = 1000000000\nrate = \"1000 /s\"\n");
    let case = write(&dir, "rate.toml", &text);
    let r = repose(&["check", &case], SHORT);
    assert_eq!(r.code, Some(0), "{}", r.text());
    assert!(
        r.stdout
            .contains("1000000000 particles, of which 21 can be inserted within the duration"),
        "{}",
        r.stdout
    );
    let estimate = r
        .stdout
        .lines()
        .find(|l| l.contains("estimated memory"))
        .unwrap();
    let mb: f64 = estimate.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!(mb < 1.0, "{estimate}");
    let out = dir.join("out").display().to_string();
    let r = repose(&["run", &case, "--out", &out, "-q"], SHORT);
    assert_eq!(r.code, Some(0), "{}", r.text());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["factories"][0]["inserted"], 20, "{summary:#}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_case_beyond_the_memory_available_is_refused_naming_the_key_and_the_estimate() {
    let dir = scratch("huge-box");
    // All 10⁹ at t = 0 in a ±10 km box: check hung allocating the plan.
    let text = format!("{M}{FACTORY}count = 1000000000\nat = 0.0\n").replace(
        "region = { box = { min = [-0.05, -0.05, 0.05], max = [0.05, 0.05, 0.1] } }",
        "region = { box = { min = [-10000, -10000, 1], max = [10000, 10000, 10000] } }",
    );
    let case = write(&dir, "box.toml", &text);
    let out = dir.join("out").display().to_string();
    for args in [vec!["check", &case], vec!["run", &case, "--out", &out]] {
        let r = repose(&args, SHORT);
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.text());
        assert!(r.stderr.contains("factories[0].count"), "{}", r.stderr);
        assert!(
            r.stderr.contains("estimated") && r.stderr.contains(" MB of memory"),
            "{}",
            r.stderr
        );
        assert!(!r.text().contains("can run"), "{}", r.text());
        assert!(r.seconds < 10.0, "{} s", r.seconds);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// Defect 6: input size caps.

#[cfg(unix)]
#[test]
fn endless_input_files_are_refused_at_their_cap() {
    let dir = scratch("dev-zero");
    let r = repose(&["check", "/dev/zero"], SHORT);
    assert_eq!(r.code, Some(2), "{}", r.text());
    assert!(r.stderr.contains("16 MiB"), "{}", r.stderr);
    for (edit, cap, key) in [
        (
            (
                "disk = { centre = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0], radius = \"100 mm\" }",
                "mesh = { file = \"/dev/zero\" }",
            ),
            "256 MiB",
            "walls[0].mesh.file",
        ),
        (
            (
                "[[walls]]",
                "[[particle_files]]\nfile = \"/dev/zero\"\nmaterial = \"glass\"\n[[walls]]",
            ),
            "512 MiB",
            "particle_files[0].file",
        ),
    ] {
        let case = write(&dir, "zero.toml", &m_with(&[edit]));
        let r = repose(&["check", &case], SHORT);
        assert_eq!(r.code, Some(2), "{}", r.text());
        assert!(
            r.stderr.contains(cap) && r.stderr.contains(key),
            "{}",
            r.stderr
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_long_bad_value_is_quoted_as_a_short_excerpt() {
    let dir = scratch("long-value");
    // 10 MB values, within the 16 MiB cap: a bad choice, a bad unit, a bad material name.
    let long = "x".repeat(10_000_000);
    for edit in [
        (
            "tangential = \"mindlin-no-slip\"",
            format!("tangential = \"{long}\""),
        ),
        ("density = \"2500 kg/m^3\"", format!("density = \"{long}\"")),
        ("material = \"glass\"", format!("material = \"{long}\"")),
    ] {
        let case = write(&dir, "long.toml", &m_with(&[(edit.0, &edit.1)]));
        let r = repose(&["check", &case], SHORT);
        assert_eq!(r.code, Some(2), "{}", &r.stderr[..r.stderr.len().min(2000)]);
        assert!(
            r.stderr.len() < 4000,
            "{} bytes of messages: {}",
            r.stderr.len(),
            &r.stderr[..2000]
        );
        assert!(r.stderr.contains("characters)"), "{}", r.stderr);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// Defect 8: time-step edges and the thread count.

#[test]
fn a_time_step_longer_than_the_duration_is_refused_by_check_and_run() {
    let dir = scratch("long-step");
    let out = dir.join("out").display().to_string();
    // A fixed step within the stability limit (0.12 of the Rayleigh time) but longer than the
    // duration: run made one step and reported "completed" while check said "0 steps".
    let fixed = m_with(&[
        ("duration = 0.02", "duration = \"10 us\""),
        ("time_step = \"auto\"", "time_step = \"50 us\""),
        (
            "states = { every = 0.005 }",
            "states = { every = \"5 us\" }",
        ),
    ]);
    // Auto on a material with E = 1e-300 Pa: a Rayleigh time of ~1e150 s.
    let soft = m_with(&[("youngs_modulus = \"10 MPa\"", "youngs_modulus = 1e-300")]);
    for text in [fixed, soft] {
        let case = write(&dir, "step.toml", &text);
        for args in [vec!["check", &case], vec!["run", &case, "--out", &out]] {
            let r = repose(&args, SHORT);
            assert_eq!(r.code, Some(2), "{args:?}: {}", r.text());
            assert!(
                r.stderr.contains("simulation.time_step") && r.stderr.contains("longer than"),
                "{}",
                r.stderr
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_particle_that_starts_overlapping_a_wall_is_refused_by_check_and_run() {
    let dir = scratch("wall-overlap");
    let out = dir.join("out").display().to_string();
    // The ball (radius 5 mm) 3 mm above the plate: check passed it and the run failed at step 1.
    let case = write(
        &dir,
        "overlap.toml",
        &m_with(&[(
            "position = [\"0 mm\", \"0 mm\", \"10 mm\"]",
            "position = [\"0 mm\", \"0 mm\", \"3 mm\"]",
        )]),
    );
    for args in [vec!["check", &case], vec!["run", &case, "--out", &out]] {
        let r = repose(&args, SHORT);
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.text());
        assert!(
            r.stderr.contains("particles[0].position")
                && r.stderr.contains("overlaps wall `plate` by 0.002 m"),
            "{}",
            r.stderr
        );
    }
    // Touching is fine.
    let case = write(
        &dir,
        "touch.toml",
        &m_with(&[(
            "position = [\"0 mm\", \"0 mm\", \"10 mm\"]",
            "position = [\"0 mm\", \"0 mm\", \"5 mm\"]",
        )]),
    );
    assert_eq!(repose(&["check", &case], SHORT).code, Some(0));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reproduction: a sphere placed at its static equilibrium on a plate (an overlap of 0.1 %
/// of its radius, how a rolling or sliding test starts at rest) was refused (exit 2) while a row
/// of a particle file was allowed up to `max_overlap_fraction`. One rule for both now: what the
/// run would refuse at its first step (above max_overlap_fraction, 20 %) is refused by check and
/// run, naming the particle and the wall; above 1 % a warning; below it nothing.
#[test]
fn a_particle_at_its_resting_overlap_runs_and_one_rule_holds_for_both_placements() {
    let dir = scratch("resting-overlap");
    let out = dir.join("out").display().to_string();
    let at = |z: &str| {
        m_with(&[(
            "position = [\"0 mm\", \"0 mm\", \"10 mm\"]",
            &format!("position = [\"0 mm\", \"0 mm\", \"{z}\"]"),
        )])
    };
    // 0.1 % of the 5 mm radius: check and run pass without a word about it.
    let resting = write(&dir, "resting.toml", &at("4.995 mm"));
    let r = repose(&["check", &resting], SHORT);
    assert_eq!(r.code, Some(0), "{}", r.text());
    assert!(!r.text().contains("overlaps wall"), "{}", r.text());
    let r = repose(&["run", &resting, "--out", &out, "-q"], SHORT);
    assert_eq!(r.code, Some(0), "{}", r.text());
    // 5 %: a warning naming the particle and the wall, in check and in the run's summary.
    let pressed = write(&dir, "pressed.toml", &at("4.75 mm"));
    let r = repose(&["check", &pressed], SHORT);
    assert_eq!(r.code, Some(0), "{}", r.text());
    assert!(
        r.stdout.contains("warning:")
            && r.stdout.contains("particles[0].position")
            && r.stdout.contains("overlaps wall `plate`"),
        "{}",
        r.text()
    );
    let r = repose(&["run", &pressed, "--out", &out, "-q"], SHORT);
    assert_eq!(r.code, Some(0), "{}", r.text());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    assert!(
        summary["warnings"]
            .to_string()
            .contains("overlaps wall `plate`"),
        "{summary:#}"
    );
    // 40 %: refused, naming the limit.
    let deep = write(&dir, "deep.toml", &at("3 mm"));
    for args in [vec!["check", &deep], vec!["run", &deep, "--out", &out]] {
        let r = repose(&args, SHORT);
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.text());
        assert!(
            r.stderr.contains("particles[0].position")
                && r.stderr.contains("overlaps wall `plate`")
                && r.stderr.contains("max_overlap_fraction = 0.2"),
            "{}",
            r.stderr
        );
    }
    // The rows of a particle file by the same rule: 0.1 % and 5 % pass (the second warned
    // about, naming the file and row), 40 % is refused.
    let header = "x,y,z,vx,vy,vz,wx,wy,wz,radius\n";
    let rows =
        |z: f64| format!("{header}0,0,0.03,0,0,0,0,0,0,0.005\n0,0.02,{z},0,0,0,0,0,0,0.005\n");
    for (z, code, words) in [
        (0.004995, 0, None),
        (0.00475, 0, Some("1 row(s) overlap a wall")),
        (0.003, 2, Some("more than max_overlap_fraction = 0.2")),
    ] {
        std::fs::write(dir.join("bed.csv"), rows(z)).unwrap();
        let case = write(
            &dir,
            "file.toml",
            &m_with(&[(
                "[[walls]]",
                "[[particle_files]]\nfile = \"bed.csv\"\nmaterial = \"glass\"\n[[walls]]",
            )]),
        );
        let r = repose(&["check", &case], SHORT);
        assert_eq!(r.code, Some(code), "{z}: {}", r.text());
        match words {
            Some(w) => assert!(
                r.text().contains(w) && r.text().contains("bed.csv:3"),
                "{z}: {}",
                r.text()
            ),
            None => assert!(!r.text().contains("overlap a wall"), "{z}: {}", r.text()),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_absurd_thread_count_is_capped_with_a_warning() {
    let dir = scratch("threads");
    let case = write(&dir, "m.toml", M);
    let out = dir.join("out");
    let r = repose(
        &[
            "run",
            &case,
            "--out",
            &out.display().to_string(),
            "--threads",
            "10000",
            "-q",
        ],
        SHORT,
    );
    assert_eq!(r.code, Some(0), "{}", r.text());
    assert!(
        r.stderr
            .contains("warning: --threads 10000 is more than 4 x"),
        "{}",
        r.stderr
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
    assert_eq!(summary["threads"], 4 * cores, "{summary:#}");
    let _ = std::fs::remove_dir_all(&dir);
}
