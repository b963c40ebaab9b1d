//! Command-line interface definitions.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// repose — discrete element simulation of granular materials (Hertz–Mindlin spheres and
/// multisphere pellets), built to calibrate DEM parameters against the tests a lab can run.
#[derive(Debug, Parser)]
#[command(name = "repose", version = repose::VERSION, about, long_about = None, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a case file and write summary.json, states.csv and VTK files.
    Run(RunArgs),
    /// Validate a case file and print what it derives (Rayleigh time, time step, counts, memory)
    /// without running it.
    Check(CheckArgs),
    /// Run a study: a grid of parameter values with repeats, statistics per point, t-tests
    /// against the experiment, a plot and an HTML report. Resumes an interrupted sweep.
    Sweep(StudyArgs),
    /// Calibrate parameters against measurements: one parameter against one target (a study
    /// file), or several parameters against several tests at once (a calibration file with
    /// `method = "bayesian"`).
    ///
    /// A study file ([study] with [calibration]): a design of runs with repeats at values of the
    /// one parameter, a fit of the response, its inversion at the target with Fieller's
    /// confidence interval, confirmation runs at the estimate, and the [[validation]] points.
    ///
    /// A calibration file ([calibration] with method = "bayesian", [[calibration.parameters]]
    /// and [[calibration.targets]]): a first design, a Gaussian-process surrogate of each test's response,
    /// rounds of runs where the posterior needs them within the budget, a posterior with 95 %
    /// intervals and correlations, which parameters the tests identify, and confirmation runs at
    /// the posterior mean (posterior.json, plots, report.html).
    ///
    /// docs/studies.md describes both files; examples: studies/paper-quick.toml (a study file)
    /// and studies/ball-bayes.toml (a calibration file, seconds).
    Calibrate(StudyArgs),
}

#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// The study file (TOML; docs/studies.md).
    pub study: PathBuf,
    /// Output folder [default: beside the study file, NAME.study/ for sweep, NAME.calibration/
    /// for calibrate].
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Runs at once; cores left over go to threads within each run [default: the study file's
    /// jobs, else all cores].
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
    /// List the runs, what is already finished and an estimate of the cost; run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// No progress bar or per-run lines (errors still go to standard error).
    #[arg(long, short)]
    pub quiet: bool,
    /// Where the runs run: local (this machine, the default) or slurm (one job array per batch;
    /// docs/cluster.md) [default: the study file's scheduler].
    #[arg(long, value_enum)]
    pub scheduler: Option<SchedulerArg>,
    /// Slurm: the partition [default: the study file's [slurm] partition, else the cluster's].
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm: the time limit of each run: minutes, a time with a unit ("2 h") or D-HH:MM:SS.
    #[arg(long)]
    pub time_limit: Option<String>,
    /// Slurm: CPUs of each run, which are its threads [default: 1].
    #[arg(long)]
    pub cpus_per_run: Option<usize>,
    /// Slurm: memory of each run, as sbatch --mem takes it ("4G").
    #[arg(long)]
    pub memory: Option<String>,
    /// Slurm: one more sbatch argument (repeat it for several: --sbatch-arg=--account=lab).
    #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// Slurm: the most runs of one batch running at once (the array's %N).
    #[arg(long)]
    pub max_running: Option<usize>,
    /// Slurm: times a failed run is submitted again [default: 2].
    #[arg(long)]
    pub retries: Option<usize>,
    /// Slurm: cancel the study's queued and running jobs, and stop the study process that
    /// follows them.
    #[arg(long)]
    pub cancel: bool,
}

/// `--scheduler`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SchedulerArg {
    /// Runs on this machine, --jobs at a time.
    Local,
    /// Slurm job arrays.
    Slurm,
}

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The case file (TOML).
    pub case: PathBuf,
    /// Output folder [default: a folder named after the case file, beside it].
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Worker threads [default: all cores]. Results are identical for any count.
    #[arg(long, short = 'j')]
    pub threads: Option<usize>,
    /// Read relative paths in the case (meshes, particle files) from this folder [default: the
    /// case file's folder]. A study's Slurm tasks use it: their patched cases are in the study
    /// folder, their files beside the base case.
    #[arg(long)]
    pub base_dir: Option<PathBuf>,
    /// Write the walls as STL and VTK into the output folder before running.
    #[arg(long)]
    pub export_geometry: bool,
    /// No progress bar, no report on standard output and no warnings (they are in summary.json;
    /// errors still go to standard error).
    #[arg(long, short)]
    pub quiet: bool,
    /// Continue from the newest complete checkpoint in the output folder (same case, same
    /// build): the finished run's outputs are bitwise those of an uninterrupted run.
    #[arg(long)]
    pub resume: bool,
    /// With --resume: accept a checkpoint written by another build (with a warning: the bits
    /// will differ from an uninterrupted run).
    #[arg(long, requires = "resume")]
    pub allow_other_build: bool,
    /// Stop with a checkpoint once the simulated time reaches this many seconds (resume later
    /// with --resume).
    #[arg(long, value_name = "SECONDS")]
    pub stop_at: Option<f64>,
}

#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The case file (TOML).
    pub case: PathBuf,
}
