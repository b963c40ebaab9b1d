//! Checking a study's `response` key path before anything runs: the path must lead to a number
//! that a run of the base case writes into `summary.json` (`crate::summary::Summary`; the
//! experiment's part and its top-level responses as its file in `repose_lab::experiment`
//! outlines them, `LabTest::outline`; the case's own `[[measurements]]` by name). A typo is
//! then found at once, not after every run has been made. The test
//! `tests/study.rs::every_number_of_a_real_summary_is_a_known_response` runs the ball case and every experiment's example case and checks that every number they
//! write is accepted here, so a key added to the summary and not to its outline fails a test.

use repose_lab::experiment::outline::{ANY_NUMBER, EACH, any_number, each, number, text};
use repose_lab::experiment::{LabTest, experiments_writing};
use serde_json::{Value, json};

/// What `summary.json` of a run of `case` holds, in the convention of
/// `repose_lab::experiment::outline`: the run's part here, the experiment's from its outline.
fn outline(case: &repose_case::Case) -> Value {
    let n = number();
    let wall = json!({ "name": text(), "removed_at": n, "force": [n, n, n] });
    // The funnel test adds its own walls as it runs, so their number is known only without it.
    let walls = if case.experiment.is_some() {
        each(wall)
    } else {
        Value::Array(vec![wall; case.world.walls.len()])
    };
    let factory = json!({
        "requested": n, "inserted": n, "pending": n, "late": n, "note": text(),
    });
    let sink = json!({ "deleted": n, "deleted_mass": n });
    let mut root = json!({
        "case": text(), "status": text(), "simulated_time": n, "steps": n, "time_step": n,
        "rayleigh_time": n, "time_step_rayleigh_fraction": n, "particles": n, "spheres": n,
        "wall_time": n, "sphere_steps_per_second": n, "threads": n, "seed": n, "version": text(),
        "model": {
            "normal": text(), "tangential": text(), "rolling": text(), "rolling_omega": text(),
            "rolling_lever": text(), "rolling_normal_force": text(),
            "attractive_damping": text(),
        },
        "memory_per_sphere": n, "neighbor_builds": n, "max_overlap_fraction": n,
        "kinetic_energy": n, "walls": walls, "stage_times": any_number(),
        "outputs": each(text()), "warnings": each(text()),
        "factories": Value::Array(vec![factory; case.factories.len()]),
        "sinks": Value::Array(vec![sink; case.sinks.len()]),
        // Always written (null without an experiment that measures a heap).
        "angle_of_repose_deg": n,
        "experiment": Value::Null,
        // User-defined measurements (`[[measurements]]`), by name.
        "measurements": Value::Object(
            case.resolved
                .measurements
                .iter()
                .map(|m| (m.name.clone(), n.clone()))
                .collect(),
        ),
        // A resumed or interrupted run's record.
        "interrupted_by": text(),
        "resumed_at": each(number()),
    });
    if let Some(e) = &case.experiment {
        let lab = e.outline();
        root["experiment"] = lab.experiment;
        for (key, v) in lab.responses {
            root[key.as_str()] = v;
        }
    }
    root
}

/// Whether `path` (dotted keys, `[i]` for array entries, as [`super::runner::json_number`]
/// reads it) leads to a number in the `summary.json` of a run of `case`; if not, why, and
/// what is there instead.
pub fn check_response(path: &str, case: &repose_case::Case) -> Result<(), String> {
    let root = outline(case);
    let mut v = &root;
    let mut at = String::new();
    for part in path.split('.') {
        let (key, indices) = super::runner::key_and_indices(part)?;
        if !key.is_empty() {
            v = match v {
                Value::Object(m) if m.contains_key(EACH) => {
                    return Err(format!("'{at}' is an array, so it has no '{key}': {at}[0]"));
                }
                Value::Object(m) => match m.get(key) {
                    Some(Value::Null) => {
                        return Err(format!(
                            "'{}' is in summary.json only for a case with an experiment, and \
                             the base case has none",
                            join(&at, key)
                        ));
                    }
                    Some(child) => child,
                    None if at.is_empty() && !experiments_writing(key).is_empty() => {
                        return Err(written_elsewhere(key, case));
                    }
                    None if at == "measurements" && m.is_empty() => {
                        return Err(format!(
                            "summary.json has no 'measurements.{key}': the base case has no \
                             [[measurements]]"
                        ));
                    }
                    None => {
                        let keys: Vec<&str> = m.keys().map(String::as_str).collect();
                        return Err(format!(
                            "summary.json has no '{}'{}; {} holds {}",
                            join(&at, key),
                            nearest(key, &keys)
                                .map_or(String::new(), |k| format!(" (did you mean '{k}'?)")),
                            if at.is_empty() { "its top level" } else { &at },
                            keys.join(", ")
                        ));
                    }
                },
                Value::String(s) if s == ANY_NUMBER => return Ok(()),
                _ => return Err(format!("'{at}' is not a table, so it has no '{key}'")),
            };
            at = join(&at, key);
        }
        for ix in indices {
            let Ok(i) = ix.trim().parse::<usize>() else {
                return Err(format!("'{ix}' in '{part}' is not an index (0, 1, ...)"));
            };
            v = match v {
                Value::Object(m) if m.contains_key(EACH) => &m[EACH],
                Value::Array(a) => match a.get(i) {
                    Some(child) => child,
                    None => {
                        return Err(format!(
                            "'{at}' has {} entr{} in a run of the base case, so no [{i}]",
                            a.len(),
                            if a.len() == 1 { "y" } else { "ies" }
                        ));
                    }
                },
                _ => return Err(format!("'{at}' is not an array, so it has no [{i}]")),
            };
            at = format!("{at}[{i}]");
        }
    }
    match v {
        Value::Number(_) => Ok(()),
        Value::String(s) if s == ANY_NUMBER => Err(format!(
            "'{at}' is a table of numbers: name one of them ({at}.NAME)"
        )),
        Value::String(_) => Err(format!("'{at}' is text, not a number")),
        Value::Array(_) => Err(format!("'{at}' is an array: add an index, {at}[0]")),
        Value::Object(m) if m.contains_key(EACH) => {
            Err(format!("'{at}' is an array: add an index, {at}[0]"))
        }
        Value::Object(m) => Err(format!(
            "'{at}' is a table: name one of its keys ({})",
            m.keys().map(String::as_str).collect::<Vec<_>>().join(", ")
        )),
        _ => Err(format!("'{at}' is not a number")),
    }
}

/// [`check_response`] as a study's error at `key` of file `label`, with the hint on how a key
/// path is written (a sweep's `study.response`, a Bayesian target's `response`).
pub fn check_study_response(
    path: &str,
    case: &repose_case::Case,
    label: &str,
    key: &str,
) -> Result<(), super::StudyError> {
    check_response(path, case).map_err(|why| {
        super::StudyError::new(label, key, why).with_hint(
            "a key path into the base case's summary.json: dotted keys, [i] for array entries (docs/studies.md)",
        )
    })
}

/// Why `key`, a top-level response of other experiments, is not in a run of `case`.
fn written_elsewhere(key: &str, case: &repose_case::Case) -> String {
    let writers: Vec<String> = experiments_writing(key)
        .iter()
        .map(|k| format!("[experiment.{k}]"))
        .collect();
    format!(
        "summary.json has no '{key}' for this base case: only a case with {} writes it, and \
         the base case has {}",
        writers.join(" or "),
        case.experiment
            .as_ref()
            .map_or("no experiment".to_string(), |e| format!(
                "[experiment.{}]",
                e.key()
            ))
    )
}

fn join(at: &str, key: &str) -> String {
    if at.is_empty() {
        key.to_string()
    } else {
        format!("{at}.{key}")
    }
}

/// The key of `keys` nearest to `key` in edits, when it is near (at most a third of its length).
fn nearest<'a>(key: &str, keys: &[&'a str]) -> Option<&'a str> {
    let distance = |a: &str, b: &str| -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut prev = row[0];
            row[0] = i + 1;
            for (j, cb) in b.iter().enumerate() {
                let cur = row[j + 1];
                row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
                prev = cur;
            }
        }
        row[b.len()]
    };
    keys.iter()
        .map(|k| (distance(key, k), *k))
        .min()
        .filter(|(d, _)| *d <= key.chars().count().div_ceil(3))
        .map(|(_, k)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball() -> repose_case::Case {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cases/study-ball.toml");
        repose_case::load(&path).unwrap()
    }

    fn example(name: &str) -> repose_case::Case {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../cases/examples")
            .join(name);
        repose_case::load(&path).unwrap()
    }

    /// Each experiment's responses are those its outline declares, and no other's: a hopper
    /// case takes `mass_flow_rate` and the keys of its `experiment` object, a bulk density case
    /// does not (and names the near key it does hold); a drum's frames are indexed twice.
    #[test]
    fn an_experiment_takes_its_own_responses() {
        let hopper = example("hopper-discharge-spheres.toml");
        for ok in [
            "mass_flow_rate",
            "angle_of_repose_deg",
            "experiment.beverloo.mass_flow_rate",
            "experiment.steady_fit.residual_rms",
            "experiment.discharge.mass[3]",
            "experiment.phases[1].end",
        ] {
            assert_eq!(check_response(ok, &hopper), Ok(()), "{ok}");
        }
        let e = check_response("experiment.beverloo.note", &hopper).unwrap_err();
        assert!(e.contains("text"), "{e}");
        let bulk = example("bulk-density-spheres.toml");
        assert_eq!(check_response("bulk_density", &bulk), Ok(()));
        assert_eq!(check_response("experiment.count_inside", &bulk), Ok(()));
        let e = check_response("mass_flow_rate", &bulk).unwrap_err();
        assert!(
            e.contains("only a case with [experiment.hopper_discharge] writes it")
                && e.contains("has [experiment.bulk_density]"),
            "{e}"
        );
        let e = check_response("bulk_density", &ball()).unwrap_err();
        assert!(e.contains("has no experiment"), "{e}");
        let e = check_response("bulk_densty", &bulk).unwrap_err();
        assert!(e.contains("did you mean 'bulk_density'"), "{e}");
        let e = check_response("dynamic_angle_of_repose_deg", &hopper).unwrap_err();
        assert!(e.contains("has no"), "{e}");
        let drum = example("rotating-drum-glass.toml");
        assert_eq!(check_response("dynamic_angle_of_repose_deg", &drum), Ok(()));
        assert_eq!(check_response("experiment.frames[4][1]", &drum), Ok(()));
        let e = check_response("experiment.frames[4]", &drum).unwrap_err();
        assert!(e.contains("add an index"), "{e}");
        let e = check_response("experiment.frames[4]x", &drum).unwrap_err();
        assert!(e.contains("after its ']'"), "{e}");
    }

    #[test]
    fn known_responses_pass_and_typos_are_named() {
        let case = ball();
        for ok in [
            "kinetic_energy",
            "walls[0].force[2]",
            "angle_of_repose_deg",
            "stage_times.contacts",
        ] {
            assert_eq!(check_response(ok, &case), Ok(()), "{ok}");
        }
        let e = check_response("kinetik_energy", &case).unwrap_err();
        assert!(e.contains("did you mean 'kinetic_energy'"), "{e}");
        let e = check_response("walls[1].force[2]", &case).unwrap_err();
        assert!(e.contains("1 entry"), "{e}");
        let e = check_response("experiment.methods.surface_fit.angle_deg", &case).unwrap_err();
        assert!(e.contains("no experiment") || e.contains("has none"), "{e}");
        let e = check_response("walls[0].force", &case).unwrap_err();
        assert!(e.contains("add an index"), "{e}");
        assert!(check_response("case", &case).unwrap_err().contains("text"));
    }
}
