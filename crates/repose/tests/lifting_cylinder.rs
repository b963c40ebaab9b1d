//! End to end: the lifting-cylinder test (issue 12 §2) on the small sphere case of
//! `cases/examples/lifting-cylinder-spheres.toml`: the binary exits 0, the three phases end on
//! their events, the heap's angle is reported and plausible, the picture is written; and a run
//! stopped in the fill and in the lift and resumed finishes with the bits of an uninterrupted one.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use repose::run::{RunOptions, execute};

mod support;
use serde_json::Value;

const CASE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../cases/examples/lifting-cylinder-spheres.toml"
);

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("repose-lift-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_lifted_cylinder_leaves_a_heap_whose_angle_is_measured() {
    let out = temp("run");
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["run", CASE, "--out", out.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(o.status.code(), Some(0), "{text}");
    let s = json(&out.join("summary.json"));
    let e = &s["experiment"];
    assert_eq!(e["kind"], "lifting_cylinder", "{s:#}");
    assert_eq!(s["status"], "completed", "{s:#}");
    let ends: Vec<&str> = e["phases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["ended_by"].as_str().unwrap())
        .collect();
    assert_eq!(
        ends,
        ["at rest", "clear of the particles", "at rest"],
        "{s:#}"
    );
    // The angle, top level and under `experiment`, by the primary (height/base) method.
    let angle = s["angle_of_repose_deg"].as_f64().unwrap();
    assert_eq!(e["angle_of_repose_deg"].as_f64(), Some(angle));
    // Plausible: frictional spheres with rolling resistance 0.1 heap at a few tens of degrees
    // (glass beads with rolling resistance: 20-35°, e.g. Zhou et al. 2002, Powder Technol.
    // 125:45); the bounds only exclude a heap that did not form (near 0°) or stayed a column
    // (near 90°), as the case is too small for a sharper statement.
    assert!((10.0..60.0).contains(&angle), "angle {angle}: {s:#}");
    for method in ["height_base", "surface_fit", "silhouette"] {
        let a = e["methods"][method]["angle_deg"].as_f64();
        assert!(
            a.is_some_and(|a| (5.0..70.0).contains(&a)),
            "{method}: {a:?}"
        );
    }
    // The cylinder was lifted at least as high as the fill before it was taken away.
    let walls = s["walls"].as_array().unwrap();
    let cylinder = walls.iter().find(|w| w["name"] == "cylinder").unwrap();
    assert!(cylinder["removed_at"].as_f64().is_some(), "{s:#}");
    assert!(e["lifted_by"].as_f64().unwrap() > 0.0);
    // The spheres the picture counts, the heap measured and those left out, are the heap's.
    let pile = &e["pile"];
    assert_eq!(
        pile["spheres"].as_u64().unwrap() + pile["spheres_left_out"].as_u64().unwrap(),
        e["particles"]["in_heap"].as_u64().unwrap(),
        "{s:#}"
    );
    for f in ["pile.svg", "pile.png"] {
        assert!(fs::metadata(out.join(f)).unwrap().len() > 0, "{f}");
        assert!(s["outputs"].as_array().unwrap().iter().any(|o| o == f));
    }
    let _ = fs::remove_dir_all(&out);
}

/// Stopped in its fill, its lift and its settling (a checkpoint each time) and resumed on 1 and
/// 3 threads, the test ends with the bits of an uninterrupted run.
#[test]
fn a_lifting_cylinder_stopped_in_each_phase_resumes_bit_for_bit() {
    let dir = temp("ckpt");
    support::assert_resumes_bit_for_bit(Path::new(CASE), &dir, "0.02 s", &["pile.svg", "pile.png"]);
    let _ = fs::remove_dir_all(&dir);
}

/// Issue 12 §4: the lifting cylinder against the funnel on the paper's pellets, metal base, both
/// angles side by side (reported in docs/validation.md, not asserted beyond both being
/// measured: the two tests need not give the same angle, a lifted heap is not a poured one).
///   cargo test --release -p repose --test lifting_cylinder -- --ignored --nocapture
#[test]
#[ignore = "minutes: the paper's pellets in two tests"]
fn lifting_cylinder_against_the_funnel_on_the_papers_pellets() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases");
    let mut rows = Vec::new();
    for case in ["tests/lifting-cylinder.toml", "paper/metal-H105.toml"] {
        let path = Path::new(root).join(case);
        let out = temp(&case.replace(['/', '.'], "-"));
        let load = repose_case::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let outcome = execute(
            load,
            &RunOptions {
                out_dir: out.clone(),
                threads,
                ..RunOptions::default()
            },
        )
        .unwrap_or_else(|e| panic!("{e:#}"));
        let s = json(&out.join("summary.json"));
        let m = &s["experiment"]["methods"];
        let angle = |k: &str| m[k]["angle_deg"].as_f64().unwrap_or(f64::NAN);
        rows.push(format!(
            "| {case} | {:.2}° | {:.2}° | {:.2}° | {} | {:.1} s |",
            angle("height_base"),
            angle("surface_fit"),
            angle("silhouette"),
            s["status"],
            outcome.summary.wall_time
        ));
        assert!(s["angle_of_repose_deg"].as_f64().is_some(), "{s:#}");
    }
    println!("| case | height/base | surface fit | silhouette | status | wall time |");
    println!("|---|---|---|---|---|---|");
    for r in rows {
        println!("{r}");
    }
}

/// The lifting cylinder whose settling the run's duration cuts short: the heap, still moving,
/// was measured and reported as "completed (the settle phase ended on its time limit)"; now it
/// gives no angle and names the phase. Cut in its fill, it names the fill and never lifts.
#[test]
fn a_lifting_cylinder_the_duration_cuts_short_reports_no_angle() {
    let dir = temp("cut");
    let base = fs::read_to_string(CASE).unwrap();
    for (duration, phase) in [("0.7 s", "settle"), ("0.05 s", "fill")] {
        let case = dir.join(format!("{phase}.toml"));
        let text = support::replaced(
            &base,
            "duration = \"4 s\"",
            &format!("duration = \"{duration}\""),
        );
        fs::write(&case, text).unwrap();
        let s = support::assert_unfinished(&case, &dir.join(phase), "angle_of_repose_deg", phase);
        let names = support::phase_names(&s["experiment"]);
        assert_eq!(names.last().map(String::as_str), Some(phase), "{s:#}");
    }
    let _ = fs::remove_dir_all(&dir);
}

/// The example made into a cylinder of `diameter` × `height` filled with `count` beads, placed
/// at once (no `rate`), run for `duration`; its path in `dir`.
fn filled(
    dir: &Path,
    name: &str,
    diameter: &str,
    height: &str,
    count: usize,
    duration: &str,
) -> PathBuf {
    let mut text = fs::read_to_string(CASE).unwrap();
    for (from, to) in [
        (
            "cylinder_diameter = \"30 mm\"",
            format!("cylinder_diameter = \"{diameter}\""),
        ),
        (
            "cylinder_height = \"30 mm\"",
            format!("cylinder_height = \"{height}\""),
        ),
        ("count = 600", format!("count = {count}")),
        ("rate = \"4000 /s\"\n", String::new()),
        ("duration = \"4 s\"", format!("duration = \"{duration}\"")),
    ] {
        text = support::replaced(&text, from, &to);
    }
    let case = dir.join(format!("{name}.toml"));
    fs::write(&case, text).unwrap();
    case
}

/// The reproduction: 6000 beads of 3 mm in a 50 × 80 mm cylinder (a solid fraction of 0.54
/// when full, as a lab fills one) exited 2 with the factory's hint about keys the preset does not
/// have ("make the region larger", "rate in place of at"). Random placement stops near a solid
/// fraction of 0.3, so the preset pours them in at a rate it chooses; `check` says which.
#[test]
fn a_cylinder_filled_to_a_loose_packing_is_poured_in_at_a_rate_it_chooses() {
    let dir = temp("full");
    let case = filled(&dir, "full", "50 mm", "80 mm", 6000, "4 s");
    let o = support::repose(&["check", case.to_str().unwrap()]);
    let printed = support::text(&o);
    assert_eq!(o.status.code(), Some(0), "{printed}");
    assert!(
        printed.contains("fill: 6000 particles made inside the cylinder at ")
            && !printed.contains("in place of at"),
        "{printed}"
    );
    // More than the cylinder holds at a loose packing: refused in the preset's own words.
    let case = filled(&dir, "over", "50 mm", "80 mm", 12000, "4 s");
    let o = support::repose(&["check", case.to_str().unwrap()]);
    let printed = support::text(&o);
    assert_eq!(o.status.code(), Some(2), "{printed}");
    assert!(
        printed.contains("experiment.lifting_cylinder.count")
            && printed.contains("do not fit in the cylinder")
            && printed.contains("cylinder_diameter or cylinder_height")
            && !printed.contains("region"),
        "{printed}"
    );
    let _ = fs::remove_dir_all(&dir);
}

/// The pour the preset chooses places every bead: 300 beads of 3 mm in a 20 × 30 mm cylinder
/// (a solid fraction of 0.45, more than random placement reaches) are all inside, at rest, by
/// the end of the fill. (The run's duration ends it in the lift.)
#[test]
fn the_pour_a_cylinder_chooses_places_every_bead() {
    let dir = temp("pour");
    let case = filled(&dir, "pour", "20 mm", "30 mm", 300, "0.4 s");
    let out = dir.join("out");
    let o = support::repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", support::text(&o));
    let s = json(&out.join("summary.json"));
    let e = &s["experiment"];
    assert_eq!(e["phases"][0]["ended_by"], "at rest", "{s:#}");
    assert_eq!(e["particles"]["inserted"], 300, "{s:#}");
    assert_eq!(s["factories"][0]["pending"], 0, "{s:#}");
    let _ = fs::remove_dir_all(&dir);
}

/// The 6000 beads of the reproduction, run through their fill: every one is placed.
///   cargo test --release -p repose --test lifting_cylinder -- --ignored --nocapture
#[test]
#[ignore = "a minute or more: 6000 beads poured"]
fn the_six_thousand_beads_of_the_reproduction_are_all_placed() {
    let dir = temp("six-thousand");
    let case = filled(&dir, "full", "50 mm", "80 mm", 6000, "1.5 s");
    let out = dir.join("out");
    let o = support::repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", support::text(&o));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["experiment"]["particles"]["inserted"], 6000, "{s:#}");
    assert_eq!(s["factories"][0]["pending"], 0, "{s:#}");
    let _ = fs::remove_dir_all(&dir);
}

/// The reproduction: `lift_speed = "1e9 m/s"` ran and ended "lift unfinished … 0 spheres above
/// the rim". A lift faster than a bead falls the cylinder's height, √(2gH), is refused, naming
/// the key and the bound (0.767 m/s for the example's 30 mm).
#[test]
fn a_lift_faster_than_free_fall_is_refused() {
    let dir = temp("lift-speed");
    let text = support::replaced(
        &fs::read_to_string(CASE).unwrap(),
        "lift_speed = \"50 mm/s\"",
        "lift_speed = \"1e9 m/s\"",
    );
    let case = dir.join("fast.toml");
    fs::write(&case, text).unwrap();
    let o = support::repose(&["check", case.to_str().unwrap()]);
    let printed = support::text(&o);
    assert_eq!(o.status.code(), Some(2), "{printed}");
    assert!(
        printed.contains("experiment.lifting_cylinder.lift_speed")
            && printed.contains("√(2gH) = 0.7672 m/s")
            && printed.contains("at most 0.7672 m/s"),
        "{printed}"
    );
    let _ = fs::remove_dir_all(&dir);
}
