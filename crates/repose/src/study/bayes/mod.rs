//! `repose calibrate FILE` for a file with only a `[calibration]` table and `method =
//! "bayesian"`: several parameters against several targets, each target with its own base case
//! and response (docs/studies.md, "Bayesian calibration"). The method is repose-lab's
//! [`repose_lab::bayes`]; this module reads the file, runs the points the method asks for through
//! the study runner's batch entry point ([`super::batch::run_batch`], as sweeps do: atomic run
//! folders, resumable), runs the confirmation at the posterior mean and writes the outputs.
//!
//! Runs of target k go to `OUT/runs/tK/pNNN-r00/` (NNN the point's index over the whole
//! calibration), with seed `seed + 1 000 000·k + 1000·NNN + repeat`. The calibration is a
//! deterministic function of the seed and the runs' responses, so a second invocation proposes
//! the same points, finds their runs finished and goes on where the first stopped.

mod dry_run;
mod file;
mod outputs;
mod plots;
mod report;
mod run;

use std::path::Path;

use super::file::StudyErrors;
use super::format::{interval, mean_sd, sig};
use super::runner::RunStatus;
use super::{StudyFailure, StudyOptions};

pub use dry_run::dry_run;
pub use file::{BayesParameter, BayesStudy, BayesTarget, is_bayesian, load};
pub use run::{BayesOutcome, BayesRun, calibrate};

/// Seeds of target k start at `seed + TARGET_SEED_STRIDE·k`.
pub const TARGET_SEED_STRIDE: u64 = 1_000_000;
/// Significance level of the confirmation t-tests.
pub const ALPHA: f64 = 0.05;

/// `repose calibrate FILE` for a Bayesian file: loads, runs (or plans), prints its report to
/// `out`; the exit code.
///
/// # Errors
/// A report that cannot be written to `out`.
pub fn command(
    path: &Path,
    opts: &StudyOptions,
    dry: bool,
    out: &mut dyn std::io::Write,
) -> std::io::Result<u8> {
    let bad = |e: &StudyErrors| {
        eprintln!("{e}");
        2
    };
    let study = match load(path) {
        Ok(s) => s,
        Err(e) => return Ok(bad(&e)),
    };
    let failed = |f: StudyFailure| match f {
        StudyFailure::BadInput(e) => bad(&e),
        StudyFailure::Other(e) => match e.downcast_ref::<super::runner::Interrupted>() {
            Some(stop) => {
                eprintln!("{}: {stop}", path.display());
                stop.exit_code()
            }
            None => {
                eprintln!("error: {e:#}");
                1
            }
        },
    };
    if dry {
        return match dry_run(&study, opts) {
            Ok(t) => write!(out, "{t}").map(|()| 0),
            Err(f) => Ok(failed(f)),
        };
    }
    match calibrate(&study, opts) {
        Ok(o) => {
            writeln!(
                out,
                "calibration {}: bayesian, {} simulation(s) of a budget of {}; stopped: {}",
                study.name,
                o.simulations(),
                study.settings.budget,
                o.reason.words()
            )?;
            for (p, m) in study.parameters.iter().zip(&o.posterior.summary.marginals) {
                writeln!(
                    out,
                    "{} = {} (median {}), 95 % interval {}",
                    p.name,
                    sig(m.mean),
                    sig(m.median),
                    interval(m.interval_95.0, m.interval_95.1)
                )?;
            }
            for w in &o.words {
                writeln!(out, "{w}")?;
            }
            // Failed runs make their parameters unlikely: say why they failed, so that a test set
            // up too small (not the material) is seen and mended.
            for (k, t) in study.targets.iter().enumerate() {
                let failed: Vec<&BayesRun> = o
                    .runs
                    .iter()
                    .filter(|r| r.target == k && r.result.status != RunStatus::Ok)
                    .collect();
                if let Some(first) = failed.first() {
                    writeln!(
                        out,
                        "target '{}': {} of {} run(s) gave no value, which the posterior reads as \
                         parameters the material does not have; the first: {} ({}). If the test \
                         itself is too small or too short for them, mend the target's set and run \
                         again",
                        t.name,
                        failed.len(),
                        o.runs.iter().filter(|r| r.target == k).count(),
                        first.result.detail,
                        first.result.run.id
                    )?;
                }
            }
            for ((t, p), c) in study
                .targets
                .iter()
                .zip(&o.posterior.predictions)
                .zip(&o.confirmations)
            {
                let conf = match c {
                    Some(Ok(c)) => format!(
                        "; confirmation {}, p = {}: {}",
                        mean_sd(c.sample.mean, c.sample.sd, c.sample.n),
                        sig(c.test.p_two_sided),
                        if c.consistent {
                            "consistent"
                        } else {
                            "significantly different"
                        }
                    ),
                    Some(Err(e)) => format!("; confirmation: {e}"),
                    None => String::new(),
                };
                writeln!(
                    out,
                    "target '{}': measured {}, predicted {} {}{conf}",
                    t.name,
                    sig(t.target.mean),
                    sig(p.mean),
                    interval(p.band_95.0, p.band_95.1)
                )?;
            }
            writeln!(out, "simulations: {}", o.simulations())?;
            writeln!(out, "report: {}", o.out_dir.join("report.html").display())?;
            Ok(0)
        }
        Err(f) => Ok(failed(f)),
    }
}
