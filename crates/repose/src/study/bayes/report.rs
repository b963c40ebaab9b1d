//! The calibration's HTML report, `report.html`.

use std::path::Path;

use repose_lab::bayes::posterior::Identified;
use repose_lab::bayes::{Calibrator, Posterior, StopReason};
use repose_lab::calibration::Confirmation;

use super::file::BayesStudy;
use super::plots::Plots;
use super::run::BayesRun;
use crate::study::format::{interval, mean_sd, measured, sig, sig_or};
use crate::study::plan::duration_words;
use crate::study::report::{Html, escape, write_text};
use crate::study::runner::RunStatus;
use crate::study::{StudyFailure, StudyOptions};

#[allow(clippy::too_many_arguments)]
pub(super) fn write_report(
    study: &BayesStudy,
    calibrator: &Calibrator,
    posterior: &Posterior,
    reason: StopReason,
    confirmations: &[Option<Result<Confirmation, String>>],
    runs: &[BayesRun],
    words: &[String],
    plots: &Plots,
    out: &Path,
    date: &str,
    wall_time: f64,
    opts: &StudyOptions,
) -> Result<(), StudyFailure> {
    let mut html = Html::new(&format!("Calibration {}: Bayesian", study.name));
    let count = |st: RunStatus| runs.iter().filter(|r| r.result.status == st).count();
    html.facts(&[
        ("file", study.label.clone()),
        (
            "method",
            format!(
                "maximin Latin hypercube of {} points, a Gaussian process per target with fitted scatter, rounds of up to {} points chosen where they most reduce the surrogates' posterior-weighted variance, sequential Monte Carlo on the surrogates ({} particles); stopped because {}",
                calibrator.first_design_size(),
                study.settings.batch,
                study.settings.particles,
                reason.words()
            ),
        ),
        (
            "simulations",
            format!(
                "{} of a budget of {}: {} ok, {} without a response, {} unstable, {} failed; {} found finished from an earlier invocation",
                runs.len(),
                study.settings.budget,
                count(RunStatus::Ok),
                count(RunStatus::NoResponse),
                count(RunStatus::Unstable),
                count(RunStatus::Failed),
                runs.iter().filter(|r| r.result.reused).count()
            ),
        ),
        (
            "seeds",
            format!(
                "run r of point p of target k: {} + 1000000·k + 1000·p + r (in runs.csv)",
                study.settings.seed
            ),
        ),
        (
            "wall time",
            format!(
                "{} for this invocation ({} job(s) at a time)",
                duration_words(wall_time),
                study.jobs(opts)
            ),
        ),
        ("repose", format!("{} ({date})", crate::VERSION)),
    ]);
    posterior_section(&mut html, study, posterior, words, plots);
    targets_section(&mut html, study, posterior, confirmations, plots);
    rounds_section(&mut html, study, calibrator);
    runs_section(&mut html, study, runs);
    html.details("The calibration file", &escape(&study.text));
    write_text(&out.join("report.html"), &html.finish())?;
    Ok(())
}

/// The posterior: each parameter's marginal, what the tests identify and the corner plot.
fn posterior_section(
    html: &mut Html,
    study: &BayesStudy,
    posterior: &Posterior,
    words: &[String],
    plots: &Plots,
) {
    html.heading("Posterior");
    let header: Vec<String> = [
        "parameter",
        "range",
        "mean",
        "median",
        "SD",
        "95 % interval",
        "interval / range",
        "identified",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows: Vec<(Vec<String>, bool)> = study
        .parameters
        .iter()
        .zip(&posterior.summary.marginals)
        .zip(posterior.identified())
        .map(|((p, m), id)| {
            (
                vec![
                    p.name.clone(),
                    interval(p.range.0, p.range.1),
                    sig(m.mean),
                    sig(m.median),
                    sig(m.sd),
                    interval(m.interval_95.0, m.interval_95.1),
                    format!("{:.0} %", 100.0 * m.width_ratio),
                    id.words().to_string(),
                ],
                id == Identified::No,
            )
        })
        .collect();
    html.table(&header, &rows);
    html.heading("What these tests identify");
    for w in words {
        html.paragraph(w);
    }
    if let Some(svg) = &plots.corner {
        html.figure(
            svg,
            "The posterior: each parameter's marginal (histogram, its 95 % interval and mean in orange) and each pair's samples. Also corner.svg and corner.png; the samples are in samples.csv.",
        );
    }
}

/// Each target: measured, predicted, the confirmation, and its plot.
fn targets_section(
    html: &mut Html,
    study: &BayesStudy,
    posterior: &Posterior,
    confirmations: &[Option<Result<Confirmation, String>>],
    plots: &Plots,
) {
    html.heading("Targets");
    let header: Vec<String> = [
        "target",
        "measured",
        "predicted (95 % band)",
        "scatter SD",
        "runs",
        "confirmation at the posterior mean",
        "t-test",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows: Vec<(Vec<String>, bool)> = study
        .targets
        .iter()
        .zip(&posterior.predictions)
        .zip(confirmations)
        .map(|((t, p), c)| {
            let (conf, test, bad) = match c {
                Some(Ok(c)) => (
                    mean_sd(c.sample.mean, c.sample.sd, c.sample.n),
                    format!(
                        "{:?}: t = {}, p = {}: {}",
                        c.test.kind,
                        sig(c.test.t),
                        sig(c.test.p_two_sided),
                        if c.consistent {
                            "consistent"
                        } else {
                            "significantly different"
                        }
                    ),
                    !c.consistent,
                ),
                Some(Err(e)) => (e.clone(), "–".into(), true),
                None => ("none".into(), "–".into(), false),
            };
            (
                vec![
                    format!("{} ({}, {})", t.name, t.base.name, t.response),
                    measured(t.target.mean, &t.target.uncertainty),
                    format!("{} {}", sig(p.mean), interval(p.band_95.0, p.band_95.1)),
                    sig(p.scatter_sd),
                    format!("{} ok, {} failed", p.responses, p.failures),
                    conf,
                    test,
                ],
                bad,
            )
        })
        .collect();
    html.table(&header, &rows);
    for (k, (file, svg)) in plots.targets.iter().enumerate() {
        if let Some(svg) = svg {
            html.figure(
                svg,
                &format!(
                    "Target '{}': every run against each parameter, the measured value with its 95 % band, the surrogate through the posterior mean with its 95 % band, the posterior's 95 % interval and the confirmation runs. Also {file}.svg and {file}.png.",
                    study.targets[k].name
                ),
            );
        }
    }
}

/// The posterior after the first design and after each round.
fn rounds_section(html: &mut Html, study: &BayesStudy, calibrator: &Calibrator) {
    html.heading("Rounds");
    let mut header = vec!["after".to_string(), "points".into(), "simulations".into()];
    header.extend(
        study
            .parameters
            .iter()
            .map(|p| format!("{}: mean [95 %]", p.name)),
    );
    let rows: Vec<(Vec<String>, bool)> = calibrator
        .rounds()
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut row = vec![
                if i == 0 {
                    "first design".to_string()
                } else {
                    format!("round {i}")
                },
                r.points.to_string(),
                r.simulations.to_string(),
            ];
            row.extend(
                r.means
                    .iter()
                    .zip(&r.intervals)
                    .map(|(m, iv)| format!("{} {}", sig(*m), interval(iv.0, iv.1))),
            );
            (row, false)
        })
        .collect();
    html.table(&header, &rows);
}

/// Every run.
fn runs_section(html: &mut Html, study: &BayesStudy, runs: &[BayesRun]) {
    html.heading("Runs");
    let mut header = vec![
        "target".to_string(),
        "run".into(),
        "stage".into(),
        "seed".into(),
    ];
    header.extend(study.parameters.iter().map(|p| p.name.clone()));
    header.extend(["status".to_string(), "response".into(), "wall time".into()]);
    let rows: Vec<(Vec<String>, bool)> = runs
        .iter()
        .map(|r| {
            let mut row = vec![
                study.targets[r.target].name.clone(),
                r.result.run.id.clone(),
                r.stage.clone(),
                r.result.run.seed.to_string(),
            ];
            row.extend(r.values.iter().map(|v| sig(*v)));
            row.extend([
                r.result.status.word().to_string(),
                sig_or(r.result.response, "–"),
                format!("{:.1} s", r.result.wall_time),
            ]);
            (row, r.result.status != RunStatus::Ok)
        })
        .collect();
    html.table(&header, &rows);
}
