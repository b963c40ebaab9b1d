//! What the binary's integration tests share: running `repose`, reading what it wrote.
//!
//! Each test file is its own crate and uses only some of these, hence the `allow`.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the repose binary with `args` to its end.
pub fn repose(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .output()
        .expect("the repose binary runs")
}

/// What a command printed, stdout then stderr.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A fresh, empty folder for one test, under the target folder's scratch space (which a
/// one-node Slurm cluster's tasks see as well), named after the test file and `name`.
pub fn temp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "repose-{}-{}-{name}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The repository's root folder.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A JSON file.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A CSV file as rows of column → cell (the studies' cells hold no commas, but for the last
/// column, a detail, which may).
pub fn read_csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.splitn(header.len(), ',').map(str::to_string))
                .collect()
        })
        .collect()
}

/// A run's summary without what depends on the machine and the moment (wall times, threads) or
/// on how the run got there (the times it was resumed at).
pub fn physics(summary: &serde_json::Value) -> serde_json::Value {
    let mut s = summary.clone();
    let m = s.as_object_mut().unwrap();
    for k in [
        "wall_time",
        "sphere_steps_per_second",
        "stage_times",
        "threads",
        "resumed_at",
    ] {
        m.remove(k);
    }
    s
}

/// `text` with every `from` replaced by `to`; `from` must be there: a replacement that finds
/// nothing would leave a test's case silently as it was.
pub fn replaced(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "'{from}' is not in the case");
    text.replace(from, to)
}

/// The names of an experiment's phases in `summary.json` (`e` is its `experiment` object).
pub fn phase_names(e: &serde_json::Value) -> Vec<String> {
    phases(e).into_iter().map(|(name, _)| name).collect()
}

/// Each phase of an experiment's `summary.json` object `e`: its name and what ended it.
pub fn phases(e: &serde_json::Value) -> Vec<(String, String)> {
    e["phases"]
        .as_array()
        .expect("the experiment's phases")
        .iter()
        .map(|p| {
            (
                p["phase"].as_str().unwrap().to_string(),
                p["ended_by"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// Runs `case` (a lab test whose protocol the run's duration cuts short) into `out` and checks
/// what it reports: exit 0, no number at the top-level response `response` nor under
/// `experiment`, a status (the run's and the experiment's) that says the test is unfinished and
/// names the phase (`unfinished_phase`, which contains `phase`), and `repose run` printing that
/// status. Returns the summary.
pub fn assert_unfinished(
    case: &Path,
    out: &Path,
    response: &str,
    phase: &str,
) -> serde_json::Value {
    let o = repose(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let printed = text(&o);
    assert_eq!(o.status.code(), Some(0), "{printed}");
    let s = json(&out.join("summary.json"));
    let e = &s["experiment"];
    assert!(s[response].is_null() && e[response].is_null(), "{s:#}");
    let named = e["unfinished_phase"]
        .as_str()
        .unwrap_or_else(|| panic!("{s:#}"));
    assert!(named.contains(phase), "{named}: {s:#}");
    let status = s["status"].as_str().unwrap();
    assert_eq!(e["status"], s["status"]);
    assert!(
        status.starts_with(&format!(
            "unfinished: the run's duration came in the {named} phase"
        )) && status.contains("raise simulation.duration"),
        "{status}"
    );
    assert!(printed.contains(status), "{printed}");
    s
}

/// Starts the repose binary with `args`, its output captured (for `wait_with_output`).
pub fn spawn(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the repose binary starts")
}

/// Runs the experiment case `case` once through, and once stopped in the middle of each of its
/// phases (a checkpoint each time) and resumed on 1 and 3 threads in turn; asserts that both end
/// with the same `summary.json` (but for wall times, threads and the record of resuming) and the
/// same bytes in `states.csv`, `case.resolved.toml` and each of `pictures`. States are written
/// every `states_every` (a quantity, e.g. "0.05 s"); `dir` is the test's scratch folder.
pub fn assert_resumes_bit_for_bit(case: &Path, dir: &Path, states_every: &str, pictures: &[&str]) {
    use repose::run::{Interruption, RunOptions, execute};
    let text = std::fs::read_to_string(case).unwrap();
    let at = text
        .find("\n[experiment.")
        .expect("an [experiment.NAME] section")
        + 1;
    let text = format!(
        "{}[output]\nstates = {{ every = \"{states_every}\" }}\n\n{}",
        &text[..at],
        &text[at..]
    );
    let case = dir.join("case.toml");
    std::fs::write(&case, text).unwrap();
    let load = || repose_case::load(&case).unwrap_or_else(|e| panic!("{e}"));
    let opts = |out: &Path, threads: usize| RunOptions {
        out_dir: out.to_path_buf(),
        threads,
        ..RunOptions::default()
    };
    let whole = dir.join("whole");
    execute(load(), &opts(&whole, 2)).unwrap();
    let s = json(&whole.join("summary.json"));
    let phases = s["experiment"]["phases"].as_array().unwrap().clone();
    assert!(!phases.is_empty(), "{s:#}");
    let stops: Vec<f64> = phases
        .iter()
        .map(|p| 0.5 * (p["start"].as_f64().unwrap() + p["end"].as_f64().unwrap()))
        .collect();
    let stretched = dir.join("stretched");
    for (k, stop) in stops.iter().map(Some).chain([None]).enumerate() {
        let o = RunOptions {
            resume: k > 0,
            stop_at: stop.copied(),
            ..opts(&stretched, [1, 3][k % 2])
        };
        let outcome = execute(load(), &o).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(outcome.interrupted, stop.map(|_| Interruption::StopAt));
    }
    let comparable = |p: &Path| {
        let mut s = physics(&json(p));
        for p in s["experiment"]["phases"].as_array_mut().unwrap() {
            p.as_object_mut().unwrap().remove("wall_time");
        }
        s
    };
    let resumed = json(&stretched.join("summary.json"));
    assert_eq!(
        resumed["resumed_at"].as_array().map(Vec::len),
        Some(stops.len()),
        "{resumed:#}"
    );
    assert_eq!(
        comparable(&whole.join("summary.json")),
        comparable(&stretched.join("summary.json"))
    );
    for f in ["states.csv", "case.resolved.toml"].iter().chain(pictures) {
        assert!(
            std::fs::read(whole.join(f)).unwrap() == std::fs::read(stretched.join(f)).unwrap(),
            "{f} differs"
        );
    }
}
