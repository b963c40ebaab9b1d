//! Command-line interface definitions.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// repose — discrete element simulation of granular materials (Hertz–Mindlin spheres and
/// multisphere pellets), built to calibrate DEM parameters against the tests a lab can run.
#[derive(Debug, Parser)]
#[command(name = "repose", version, about, long_about = None, propagate_version = true)]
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
    /// Write the walls as STL and VTK into the output folder before running.
    #[arg(long)]
    pub export_geometry: bool,
    /// No progress bar and no report on standard output (errors still go to standard error).
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The case file (TOML).
    pub case: PathBuf,
}
