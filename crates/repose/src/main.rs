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
                        if let Some(e) = &s.experiment {
                            print_experiment(e, &outcome.out_dir);
                        }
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

/// The funnel test's result in words: the angle by each method, and where the pictures are.
fn print_experiment(e: &serde_json::Value, out: &std::path::Path) {
    println!("piling test: {}", e["status"].as_str().unwrap_or(""));
    let p = &e["particles"];
    println!(
        "  pellets: {} inserted, {} on the base, {} rolled off, {} left in the funnel",
        p["inserted"], p["on_base"], p["fell_off_the_base"], p["left_in_funnel"]
    );
    if let Some(phases) = e["phases"].as_array() {
        for ph in phases {
            println!(
                "  {:9} {:.3} s to {:.3} s, ended by {} ({:.1} s wall)",
                ph["phase"].as_str().unwrap_or(""),
                ph["start"].as_f64().unwrap_or(0.0),
                ph["end"].as_f64().unwrap_or(0.0),
                ph["ended_by"].as_str().unwrap_or(""),
                ph["wall_time"].as_f64().unwrap_or(0.0)
            );
        }
    }
    match e["angle_of_repose_deg"].as_f64() {
        Some(angle) => {
            let m = &e["methods"];
            let line = |key: &str| {
                format!(
                    "{:.1}° ± {:.1}°",
                    m[key]["angle_deg"].as_f64().unwrap_or(f64::NAN),
                    m[key]["spread_deg"].as_f64().unwrap_or(f64::NAN)
                )
            };
            println!("angle of repose: {angle:.1}° (height/base, the paper's method)");
            println!("  height/base {}", line("height_base"));
            println!("  surface fit {}", line("surface_fit"));
            println!("  silhouette  {}", line("silhouette"));
            println!("picture: {}", out.join("pile.png").display());
        }
        None => println!(
            "no angle: {}",
            e["measurement_error"]
                .as_str()
                .unwrap_or("the pile could not be measured")
        ),
    }
}

fn bad_input(path: &std::path::Path, errors: &repose_case::CaseErrors) -> ExitCode {
    eprintln!("error: {} cannot run:", path.display());
    eprintln!("{errors}");
    ExitCode::from(EXIT_BAD_INPUT)
}
