//! The calibration's CSV and JSON outputs: `runs.csv`, `samples.csv` and `posterior.json`.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use repose_lab::bayes::posterior::{Identified, identifiability_words};
use repose_lab::bayes::{Calibrator, Posterior, StopReason, Uncertainty};
use repose_lab::calibration::Confirmation;

use super::file::BayesStudy;
use super::run::BayesRun;
use crate::study::StudyFailure;
use crate::study::report::csv_field;
use crate::study::runner::RunStatus;

pub(super) fn runs_csv(study: &BayesStudy, runs: &[BayesRun]) -> String {
    let mut s = String::from("target,run,stage,point,repeat,seed");
    for p in &study.parameters {
        s.push(',');
        s.push_str(&csv_field(&p.name));
    }
    s.push_str(",status,response,wall_time_s,reused,detail\n");
    for r in runs {
        let res = &r.result;
        let _ = write!(
            s,
            "{},{},{},{},{},{}",
            csv_field(&study.targets[r.target].name),
            csv_field(&res.run.id),
            csv_field(&r.stage),
            res.run.id.get(1..4).unwrap_or(""),
            res.run.repeat,
            res.run.seed
        );
        for v in &r.values {
            let _ = write!(s, ",{v}");
        }
        let _ = writeln!(
            s,
            ",{},{},{:.3},{},{}",
            res.status.word(),
            res.response.map_or(String::new(), |v| v.to_string()),
            res.wall_time,
            res.reused,
            csv_field(&res.detail)
        );
    }
    s
}

pub(super) fn samples_csv(names: &[String], samples: &[Vec<f64>]) -> String {
    let mut s = names
        .iter()
        .map(|n| csv_field(n))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    for p in samples {
        s.push_str(
            &p.iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(","),
        );
        s.push('\n');
    }
    s
}

fn pair(v: (f64, f64)) -> serde_json::Value {
    serde_json::json!([v.0, v.1])
}

fn uncertainty_json(u: &Uncertainty) -> serde_json::Value {
    match *u {
        Uncertainty::Measured { sd, n } => serde_json::json!({ "sd": sd, "n": n }),
        Uncertainty::Tolerance(t) => serde_json::json!({ "tolerance": t }),
    }
}

/// `posterior.json` (and, while rounds go on, the same with `"final": false`).
#[allow(clippy::too_many_arguments)]
pub(super) fn write_posterior_json(
    study: &BayesStudy,
    calibrator: &Calibrator,
    posterior: &Posterior,
    reason: Option<StopReason>,
    confirmations: &[Option<Result<Confirmation, String>>],
    runs: &[BayesRun],
    out: &Path,
    date: &str,
    started: Instant,
    words: Option<&[String]>,
) -> Result<(), StudyFailure> {
    let s = &posterior.summary;
    let identified = posterior.identified();
    let mut parameters = serde_json::Map::new();
    for ((p, m), id) in study.parameters.iter().zip(&s.marginals).zip(&identified) {
        parameters.insert(
            p.name.clone(),
            serde_json::json!({
                "mean": m.mean,
                "median": m.median,
                "sd": m.sd,
                "interval_95": pair(m.interval_95),
                "range": pair(p.range),
                "interval_width_over_range": m.width_ratio,
                "identified": match id {
                    Identified::Yes => "yes",
                    Identified::Weakly => "weakly",
                    Identified::No => "no",
                },
                "paths": p.paths.iter().map(|k| k.text().to_string()).collect::<Vec<_>>(),
            }),
        );
    }
    let mut targets = serde_json::Map::new();
    for (k, (t, pr)) in study.targets.iter().zip(&posterior.predictions).enumerate() {
        let confirmation = match confirmations.get(k) {
            Some(Some(Ok(c))) => serde_json::json!({
                "n": c.sample.n, "mean": c.sample.mean, "sd": c.sample.sd,
                "test": format!("{:?}", c.test.kind), "t": c.test.t, "df": c.test.df,
                "p": c.test.p_two_sided, "consistent": c.consistent,
            }),
            Some(Some(Err(e))) => serde_json::json!({ "error": e }),
            _ => serde_json::Value::Null,
        };
        let gp = &posterior.surrogates[k];
        targets.insert(
            t.name.clone(),
            serde_json::json!({
                "predicted": pr.mean,
                "band_95": pair(pr.band_95),
                "measured": t.target.mean,
                "uncertainty": uncertainty_json(&t.target.uncertainty),
                "response": t.response,
                "base_case": t.base.path.display().to_string(),
                "runs_with_a_response": pr.responses,
                "failed_runs": pr.failures,
                "scatter_sd": pr.scatter_sd,
                "surrogate_length_scales": gp.length_scales,
                "confirmation": confirmation,
                "source": t.source,
            }),
        );
    }
    let count = |st: RunStatus| runs.iter().filter(|r| r.result.status == st).count();
    let json = serde_json::json!({
        "calibration": study.name,
        "method": "bayesian",
        "file": study.label,
        "final": reason.is_some(),
        "stopped": reason.map(|r| r.words()),
        "parameters": parameters,
        "correlation": s.correlation,
        "principal_axes": s.axes.iter().map(|a| serde_json::json!({
            "direction": a.direction, "sd_over_range": a.sd,
        })).collect::<Vec<_>>(),
        "identifiability": words.map(|w| w.to_vec()).unwrap_or_else(|| {
            identifiability_words(
                &study.parameters.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
                s,
            )
        }),
        "simulations": runs.len(),
        "budget": study.settings.budget,
        "runs": {
            "ok": count(RunStatus::Ok),
            "no_response": count(RunStatus::NoResponse),
            "unstable": count(RunStatus::Unstable),
            "failed": count(RunStatus::Failed),
            "reused": runs.iter().filter(|r| r.result.reused).count(),
        },
        "targets": targets,
        "rounds": calibrator.rounds().iter().map(|r| serde_json::json!({
            "points": r.points, "simulations": r.simulations, "means": r.means,
            "intervals_95": r.intervals.iter().map(|i| pair(*i)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "seed": study.settings.seed,
        "seed_rule": "seed + 1000000·target + 1000·point + repeat",
        "settings": {
            "batch": study.settings.batch,
            "first_design": calibrator.first_design_size(),
            "confirm_repeats": study.settings.confirm_repeats,
            "particles": study.settings.particles,
            "change": study.settings.change,
        },
        "samples": "samples.csv",
        "repose_version": crate::VERSION,
        "started": date,
        "wall_time": started.elapsed().as_secs_f64(),
    });
    crate::output::write_json_atomic(out.join("posterior.json"), &json)
        .map_err(|e| anyhow::anyhow!("writing posterior.json: {e}"))?;
    Ok(())
}
