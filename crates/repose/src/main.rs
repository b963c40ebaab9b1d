//! The `repose` command line.

mod cli;

use std::io::IsTerminal;
use std::process::ExitCode;

use clap::Parser;

use cli::{Cli, Command};
use repose::{check, run};

/// Exit code for a case that cannot run (bad input).
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a run that went unstable.
const EXIT_UNSTABLE: u8 = 3;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check(args) => match repose_case::load(&args.case) {
            Ok(case) => {
                print!("{}", check::report(&case));
                println!("ok: {} can run", args.case.display());
                ExitCode::SUCCESS
            }
            Err(errors) => bad_input(&args.case, &errors),
        },
        Command::Run(args) => {
            let case = match repose_case::load(&args.case) {
                Ok(case) => case,
                Err(errors) => return bad_input(&args.case, &errors),
            };
            if !args.quiet {
                for w in &case.warnings {
                    eprintln!("warning: {w}");
                }
            }
            if args.threads == Some(0) {
                eprintln!("error: --threads must be at least 1");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            let threads = args
                .threads
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let opts = run::RunOptions {
                out_dir: args
                    .out
                    .clone()
                    .unwrap_or_else(|| run::default_out_dir(&args.case)),
                threads,
                progress: !args.quiet && std::io::stderr().is_terminal(),
                export_geometry: args.export_geometry,
            };
            match run::execute(case, &opts) {
                Ok(outcome) => {
                    let s = &outcome.summary;
                    if !args.quiet {
                        println!(
                            "{}: {} — {:.4} s simulated in {} steps of {:.3e} s, {} particles ({} spheres), {:.1} s wall time, {:.3e} sphere-steps/s on {} thread(s)",
                            s.case,
                            s.status.split(':').next().unwrap_or(""),
                            s.simulated_time,
                            s.steps,
                            s.time_step,
                            s.particles,
                            s.spheres,
                            s.wall_time,
                            s.sphere_steps_per_second,
                            s.threads
                        );
                        println!("outputs in {}", outcome.out_dir.display());
                    }
                    match outcome.instability {
                        None => ExitCode::SUCCESS,
                        Some(e) => {
                            eprintln!("error: {e}");
                            eprintln!(
                                "what was written up to then is in {}",
                                outcome.out_dir.display()
                            );
                            ExitCode::from(EXIT_UNSTABLE)
                        }
                    }
                }
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}

fn bad_input(path: &std::path::Path, errors: &repose_case::CaseErrors) -> ExitCode {
    eprintln!("error: {} cannot run:", path.display());
    eprintln!("{errors}");
    ExitCode::from(EXIT_BAD_INPUT)
}
