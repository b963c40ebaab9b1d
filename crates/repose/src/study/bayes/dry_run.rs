//! What `repose calibrate FILE --dry-run` prints for a Bayesian file.

use std::fmt::Write as _;

use repose_lab::bayes::Calibrator;

use super::file::BayesStudy;
use crate::study::file::StudyError;
use crate::study::format::{interval, measured, sig_or};
use crate::study::plan::{Point, cost_upper_bound, duration_words, runs_of};
use crate::study::{StudyFailure, StudyOptions};

/// What `--dry-run` prints: the plan, what is finished, and the cost.
pub fn dry_run(study: &BayesStudy, opts: &StudyOptions) -> Result<String, StudyFailure> {
    let out = study.out(opts);
    let jobs = study.jobs(opts);
    let calibrator = Calibrator::new(study.problem(), study.settings.clone()).map_err(|e| {
        StudyFailure::BadInput(StudyError::new(&study.label, "calibration", e.to_string()).into())
    })?;
    let k = study.targets.len();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "calibration '{}' ({}): bayesian, {} parameter(s), {k} target(s), budget {} simulations, seed {}, rounds of up to {} point(s), {jobs} job(s) at a time → {}",
        study.name,
        study.label,
        study.parameters.len(),
        study.settings.budget,
        study.settings.seed,
        study.settings.batch,
        out.display()
    );
    for p in &study.parameters {
        let _ = writeln!(
            s,
            "  parameter {} in {}: {}",
            p.name,
            interval(p.range.0, p.range.1),
            p.paths
                .iter()
                .map(|k| k.text().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for t in &study.targets {
        let _ = writeln!(
            s,
            "  target '{}': base case {}, response {}, measured {}",
            t.name,
            t.base.path.display(),
            t.response,
            measured(t.target.mean, &t.target.uncertainty)
        );
    }
    let design = calibrator.first_design();
    let _ = writeln!(
        s,
        "first design: {} point(s) × {k} target(s) = {} run(s):",
        design.len(),
        design.len() * k
    );
    let mut per_run = Vec::new();
    let mut finished = 0;
    for (tk, t) in study.targets.iter().enumerate() {
        let pts: Vec<Point> = design
            .iter()
            .enumerate()
            .map(|(i, v)| study.point(tk, i, "design", v, 1))
            .collect();
        for run in runs_of(&pts, study.seed_of_target(tk)) {
            let folder = out.join("runs").join(format!("t{tk}")).join(&run.id);
            let summary = std::fs::read_to_string(folder.join("summary.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
            let state = match &summary {
                Some(v) => {
                    finished += 1;
                    per_run.push(v["wall_time"].as_f64().unwrap_or(0.0));
                    format!(
                        "finished ({})",
                        sig_or(
                            crate::study::runner::json_number(v, &t.response),
                            "no response"
                        )
                    )
                }
                None => "to run".into(),
            };
            let _ = writeln!(
                s,
                "  t{tk}/{}  seed {:<9} {}  [{state}]",
                run.id,
                run.seed,
                pts[run.point].describe()
            );
        }
    }
    let later = study.settings.budget - (design.len() + study.settings.confirm_repeats) * k;
    let later = later / k * k;
    let _ = writeln!(
        s,
        "then rounds of up to {} point(s) ({} run(s)) where the posterior needs them, until the posterior stops changing (every mean within {} SD and every interval's width within {:.0} % between rounds) or the budget: at most {later} run(s); then {} run(s) per target at the posterior mean ({} run(s)) to confirm it",
        study.settings.batch,
        study.settings.batch * k,
        study.settings.change,
        100.0 * study.settings.change,
        study.settings.confirm_repeats,
        study.settings.confirm_repeats * k
    );
    let (one, source) = if !per_run.is_empty() {
        (
            per_run.iter().sum::<f64>() / per_run.len() as f64,
            format!("the mean of the {} finished run(s)", per_run.len()),
        )
    } else if let Some(t) = study.run_time {
        (t, "run_time in the file".to_string())
    } else {
        let mid: Vec<f64> = study
            .parameters
            .iter()
            .map(|p| 0.5 * (p.range.0 + p.range.1))
            .collect();
        let bound = study
            .targets
            .iter()
            .enumerate()
            .filter_map(|(tk, t)| {
                t.base
                    .build(
                        &study.point(tk, 0, "check", &mid, 1),
                        1,
                        "check",
                        &study.label,
                        "calibration",
                    )
                    .ok()
                    .map(|(c, _)| cost_upper_bound(&c))
            })
            .fold(0.0, f64::max);
        (bound, "an upper bound from the cases' durations and sizes; set run_time for a better estimate".to_string())
    };
    let total = study.settings.budget.saturating_sub(finished);
    let _ = writeln!(
        s,
        "cost: at most {} simulation(s) ({finished} finished, at most {total} to run), about {} per run ({source}): at most {} of wall time on {jobs} job(s)",
        study.settings.budget,
        duration_words(one),
        duration_words(one * total as f64 / jobs as f64)
    );
    let _ = writeln!(s, "(dry run: nothing was run)");
    Ok(s)
}
