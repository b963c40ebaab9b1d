//! The sequential design loop: the first design, rounds until the budget or the posterior stops
//! changing, the confirmation at the posterior mean, then the outputs.

use std::path::{Path, PathBuf};
use std::time::Instant;

use repose_lab::bayes::posterior::identifiability_words;
use repose_lab::bayes::{
    self, Calibrator, Decision, Evaluation, Posterior, StopReason, Uncertainty,
};
use repose_lab::calibration::{self as lab, Confirmation};
use repose_lab::stats::Summary;

use super::ALPHA;
use super::file::{BayesStudy, BayesTarget};
use super::outputs::{runs_csv, samples_csv, write_posterior_json};
use super::plots::write_plots;
use super::report::write_report;
use crate::study::batch::run_batch;
use crate::study::file::StudyError;
use crate::study::format::{interval, sig};
use crate::study::plan::{Point, Run, runs_of};
use crate::study::report::{utc_now, write_text};
use crate::study::runner::{BatchOptions, RunResult, RunStatus};
use crate::study::{StudyFailure, StudyOptions};

/// One run of the calibration, for runs.csv and the report.
#[derive(Debug, Clone)]
pub struct BayesRun {
    /// Index of the target
    pub target: usize,
    /// `design`, `round N` or `confirmation`
    pub stage: String,
    /// Parameter values [SI]
    pub values: Vec<f64>,
    /// The runner's result
    pub result: RunResult,
}

/// What a Bayesian calibration produced.
pub struct BayesOutcome {
    /// Output folder
    pub out_dir: PathBuf,
    /// The last posterior
    pub posterior: Posterior,
    /// Why the rounds stopped
    pub reason: StopReason,
    /// Every run
    pub runs: Vec<BayesRun>,
    /// Per target, the confirmation's test (or why there is none)
    pub confirmations: Vec<Option<Result<Confirmation, String>>>,
    /// The identifiability in words
    pub words: Vec<String>,
    /// Wall time [s]
    pub wall_time: f64,
}

impl BayesOutcome {
    /// Every DEM run made, repeats and confirmations included.
    pub fn simulations(&self) -> usize {
        self.runs.len()
    }
}

/// Runs one batch of points (every target at each) and returns their evaluations.
#[allow(clippy::too_many_arguments)]
fn run_points(
    study: &BayesStudy,
    opts: &StudyOptions,
    out: &Path,
    first_index: usize,
    stage: &str,
    points: &[Vec<f64>],
    repeats: usize,
    replace_stale: bool,
    all_runs: &mut Vec<BayesRun>,
) -> Result<Vec<Vec<Vec<Option<f64>>>>, StudyFailure> {
    // responses[point][target][repeat]
    let mut responses = vec![vec![Vec::new(); study.targets.len()]; points.len()];
    for (k, t) in study.targets.iter().enumerate() {
        let pts: Vec<Point> = points
            .iter()
            .enumerate()
            .map(|(i, v)| study.point(k, first_index + i, stage, v, repeats))
            .collect();
        let runs: Vec<Run> = runs_of(&pts, study.seed_of_target(k));
        let label = format!("{} (target '{}')", study.label, t.name);
        let batch = BatchOptions {
            runs_dir: out.join("runs").join(format!("t{k}")),
            jobs: study.jobs(opts),
            progress: opts.progress,
            response: &t.response,
            replace_stale,
            label: &label,
            // `--scheduler slurm` sends each batch as one job array per target.
            scheduler: opts.scheduler.clone().unwrap_or_default(),
            interrupt: opts.interrupt.clone(),
        };
        let results = run_batch(&t.base, &pts, &runs, &batch, &|_| {})?;
        for r in results {
            let i = r.run.point;
            responses[i][k].push(if r.status == RunStatus::Ok {
                r.response
            } else {
                None
            });
            all_runs.push(BayesRun {
                target: k,
                stage: stage.to_string(),
                values: points[i].clone(),
                result: r,
            });
        }
    }
    Ok(responses)
}

/// The study's interrupted end when a signal stopped the surrogate fits or the sampler, after
/// `finished` runs: every run is in its folder, so the same command goes on from there (and
/// proposes the same points).
fn stopped(opts: &StudyOptions, finished: usize) -> StudyFailure {
    let signal = opts
        .interrupt
        .as_ref()
        .map_or(0, |f| f.load(std::sync::atomic::Ordering::Relaxed));
    StudyFailure::Other(
        crate::study::runner::Interrupted {
            signal: i32::try_from(signal).unwrap_or(15),
            in_flight: 0,
            on_cluster: 0,
            finished,
            of: finished,
        }
        .into(),
    )
}

/// Runs the calibration: the first design, rounds until the budget or the posterior stops
/// changing, the confirmation at the posterior mean, then the outputs.
pub fn calibrate(study: &BayesStudy, opts: &StudyOptions) -> Result<BayesOutcome, StudyFailure> {
    let started = Instant::now();
    let date = utc_now();
    let out = study.out(opts);
    std::fs::create_dir_all(&out)
        .map_err(|e| anyhow::anyhow!("creating {}: {e}", out.display()))?;
    // One study process per output folder (issue 11, defect 5), held until the outputs are out.
    let _lock = crate::lock::FolderLock::acquire(&out, "calibrate")
        .map_err(|e| e.into_study(&study.label))?;
    let mut inputs = vec![("the study file".to_string(), study.path.clone())];
    for t in &study.targets {
        inputs.push((
            format!("the base case of target {}", t.name),
            t.base.path.clone(),
        ));
        inputs.extend(crate::run::case_inputs(&t.base.case));
    }
    crate::study::refuse_overwriting_inputs(&study.label, &out, &inputs)?;
    let mut calibrator = Calibrator::new(study.problem(), study.settings.clone()).map_err(|e| {
        StudyFailure::BadInput(StudyError::new(&study.label, "calibration", e.to_string()).into())
    })?;
    // SIGINT/SIGTERM end the surrogate fits and the sampler too, not only the runs.
    if let Some(flag) = &opts.interrupt {
        calibrator.set_stop(std::sync::Arc::clone(flag));
    }
    let mut runs: Vec<BayesRun> = Vec::new();
    let mut points = calibrator.first_design();
    let mut round = 0;
    let reason = loop {
        let stage = if round == 0 {
            "design".to_string()
        } else {
            format!("round {round}")
        };
        let first = calibrator.evaluations().len();
        let responses = run_points(
            study, opts, &out, first, &stage, &points, 1, false, &mut runs,
        )?;
        calibrator.tell(
            points
                .iter()
                .zip(responses)
                .map(|(p, r)| Evaluation {
                    point: p.clone(),
                    responses: r
                        .into_iter()
                        .map(|v| v.into_iter().next().flatten())
                        .collect(),
                })
                .collect(),
        );
        write_text(&out.join("runs.csv"), &runs_csv(study, &runs))?;
        let decision = calibrator.decide().map_err(|e| match e {
            bayes::BayesError::Stopped => stopped(opts, runs.len()),
            e => anyhow::anyhow!("{}: the calibration cannot go on: {e}", study.label).into(),
        })?;
        if let Some(p) = calibrator.posterior() {
            write_posterior_json(
                study,
                &calibrator,
                p,
                None,
                &[],
                &runs,
                &out,
                &date,
                started,
                None,
            )?;
            if opts.progress {
                eprintln!(
                    "{}: {} simulation(s); posterior means {}",
                    stage,
                    calibrator.simulations(),
                    means_words(study, p)
                );
            }
        }
        match decision {
            Decision::Run(next) => {
                points = next;
                round += 1;
            }
            Decision::Stop(reason) => break reason,
        }
    };
    let posterior = calibrator
        .posterior()
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("no posterior"))?;
    // Confirmation at the posterior mean.
    let mean: Vec<f64> = posterior.summary.marginals.iter().map(|m| m.mean).collect();
    let repeats = study.settings.confirm_repeats;
    let mut confirmations = vec![None; study.targets.len()];
    let mut confirmation_values: Vec<Vec<f64>> = vec![Vec::new(); study.targets.len()];
    if repeats > 0 {
        let index = calibrator.evaluations().len();
        let responses = run_points(
            study,
            opts,
            &out,
            index,
            "confirmation",
            std::slice::from_ref(&mean),
            repeats,
            true,
            &mut runs,
        )?;
        for (k, t) in study.targets.iter().enumerate() {
            let values: Vec<f64> = responses[0][k].iter().flatten().copied().collect();
            confirmations[k] = Some(confirmation_of(t, &values, repeats));
            confirmation_values[k] = values;
        }
    }
    write_text(&out.join("runs.csv"), &runs_csv(study, &runs))?;
    let names: Vec<String> = study.parameters.iter().map(|p| p.name.clone()).collect();
    let words = identifiability_words(&names, &posterior.summary);
    write_text(
        &out.join("samples.csv"),
        &samples_csv(&names, &posterior.samples),
    )?;
    write_posterior_json(
        study,
        &calibrator,
        &posterior,
        Some(reason),
        &confirmations,
        &runs,
        &out,
        &date,
        started,
        Some(&words),
    )?;
    let plots = write_plots(
        study,
        &calibrator,
        &posterior,
        &runs,
        &mean,
        &confirmation_values,
        &out,
    )?;
    let wall_time = started.elapsed().as_secs_f64();
    write_report(
        study,
        &calibrator,
        &posterior,
        reason,
        &confirmations,
        &runs,
        &words,
        &plots,
        &out,
        &date,
        wall_time,
        opts,
    )?;
    Ok(BayesOutcome {
        out_dir: out,
        posterior,
        reason,
        runs,
        confirmations,
        words,
        wall_time,
    })
}

/// The posterior means with their 95 % intervals, for the progress line of a round.
fn means_words(study: &BayesStudy, p: &Posterior) -> String {
    p.summary
        .marginals
        .iter()
        .zip(&study.parameters)
        .map(|(m, q)| {
            format!(
                "{} = {} {}",
                q.name,
                sig(m.mean),
                interval(m.interval_95.0, m.interval_95.1)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The confirmation of target `t` by the `values` its `repeats` runs at the posterior mean gave:
/// the t-test against what was measured, or why there is none.
fn confirmation_of(
    t: &BayesTarget,
    values: &[f64],
    repeats: usize,
) -> Result<Confirmation, String> {
    let target = match t.target.uncertainty {
        Uncertainty::Measured { sd, n } => Summary::new(t.target.mean, sd, n)
            .map(lab::Target::Measured)
            .unwrap_or(lab::Target::Value(t.target.mean)),
        Uncertainty::Tolerance(_) => lab::Target::Value(t.target.mean),
    };
    let half = 1.96 * t.target.uncertainty.variance().sqrt();
    lab::confirm(values, &target, ALPHA).map_err(|e| {
        // One run, or runs that all agree (a deterministic case): no t-test, but whether
        // they fall within the target's 95 % band.
        let inside = values
            .iter()
            .filter(|v| (**v - t.target.mean).abs() <= half)
            .count();
        if values.is_empty() {
            format!("none of {repeats} run(s) gave a response")
        } else {
            format!(
                "no t-test ({e}); {inside} of {} run(s) ({}) within the target's 95 % band {}",
                values.len(),
                values
                    .iter()
                    .map(|v| sig(*v))
                    .collect::<Vec<_>>()
                    .join(", "),
                interval(t.target.mean - half, t.target.mean + half)
            )
        }
    })
}
