//! A study's batch of runs, run where its options say: on this machine
//! ([`super::runner::run_local`]) or as Slurm job arrays ([`super::slurm::run_batch`]). The two
//! runners share the batch's types and its progress ([`super::progress`]) and do not call each
//! other.

use anyhow::Result;

use super::plan::{BaseCase, Point, Run};
use super::runner::{BatchOptions, RunResult, run_local};
use super::scheduler::Scheduler;
use super::slurm;

/// Runs every run of `runs` (of `points`) not finished yet, where `opts.scheduler` says;
/// `on_result` is called with every result so far each time a run ends. Returns the results in
/// the order of `runs`.
pub fn run_batch(
    base: &BaseCase,
    points: &[Point],
    runs: &[Run],
    opts: &BatchOptions<'_>,
    on_result: &(dyn Fn(&[Option<RunResult>]) + Sync),
) -> Result<Vec<RunResult>> {
    match &opts.scheduler {
        Scheduler::Slurm(options) => slurm::run_batch(base, points, runs, opts, options, on_result),
        Scheduler::Local => run_local(base, points, runs, opts, on_result),
    }
}
