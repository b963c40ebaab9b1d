//! The `repose` command line.

mod cli;

use std::io::IsTerminal;
use std::process::ExitCode;

use clap::Parser;

use cli::{Cli, Command};
use repose::study::report::sig;
use repose::{check, run, study};
use repose_lab::experiment::LabTest;

/// Exit code for a case that cannot run (bad input).
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a run that went unstable.
const EXIT_UNSTABLE: u8 = 3;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Sweep(args) => run_study(&args, study::Mode::Sweep),
        Command::Calibrate(args) => run_study(&args, study::Mode::Calibrate),
        Command::Check(args) => match repose_case::load(&args.case) {
            Ok(case) => {
                print!("{}", check::report(&case));
                println!("ok: {} can run", args.case.display());
                ExitCode::SUCCESS
            }
            Err(errors) => bad_input(&args.case, &errors),
        },
        Command::Run(args) => {
            let case = match repose_case::load_in(&args.case, args.base_dir.as_deref()) {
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
            if let Some(t) = args.stop_at
                && !(t.is_finite() && t >= 0.0)
            {
                eprintln!("error: --stop-at must be a simulated time ≥ 0 in seconds, got {t}");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            let threads = match args.threads {
                Some(asked) => {
                    let (threads, capped) = repose::capped_threads(asked);
                    if capped {
                        eprintln!(
                            "warning: --threads {asked} is more than {} x the {} core(s) of this \
                             machine; using {threads} (the results are the same for any count)",
                            repose::THREADS_PER_CORE,
                            repose::cores()
                        );
                    }
                    threads
                }
                None => repose::cores(),
            };
            // SIGINT and SIGTERM stop the run with a checkpoint (a second one ends it at once).
            let interrupt = match run::watch_signals() {
                Ok(flag) => Some(flag),
                Err(e) => {
                    eprintln!("warning: SIGINT and SIGTERM will not write a checkpoint: {e}");
                    None
                }
            };
            let opts = run::RunOptions {
                out_dir: args
                    .out
                    .clone()
                    .unwrap_or_else(|| run::default_out_dir(&args.case)),
                threads,
                progress: !args.quiet && std::io::stderr().is_terminal(),
                export_geometry: args.export_geometry,
                resume: args.resume,
                allow_other_build: args.allow_other_build,
                stop_at: args.stop_at,
                interrupt,
                inputs: vec![("the case file".into(), args.case.clone())],
            };
            // The experiment, to say its result in words after the run (`execute` takes the case).
            let experiment = case.experiment.clone();
            match run::execute(case, &opts) {
                Ok(outcome) if outcome.interrupted.is_some() => {
                    let s = &outcome.summary;
                    let why = outcome.interrupted.unwrap_or(run::Interruption::StopAt);
                    eprintln!(
                        "{}: interrupted ({}) at t = {} s after {} steps; a checkpoint is in {}; \
                         continue with --resume",
                        s.case,
                        why.describe(),
                        s.simulated_time,
                        s.steps,
                        outcome.out_dir.join(repose::checkpoint::FOLDER).display()
                    );
                    ExitCode::from(why.exit_code())
                }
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
                        if let (Some(lab), Some(e)) = (&experiment, &s.experiment) {
                            for line in lab.result_lines(e, &outcome.out_dir) {
                                println!("{line}");
                            }
                        }
                        let pvd = outcome.out_dir.join("vtk/particles.pvd");
                        if pvd.exists() {
                            println!(
                                "ParaView: open {} and {}",
                                pvd.display(),
                                outcome.out_dir.join("vtk/walls.pvd").display()
                            );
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
                Err(e) if e.downcast_ref::<run::ResumeRefused>().is_some() => {
                    eprintln!("error: cannot resume: {e}");
                    ExitCode::from(EXIT_BAD_INPUT)
                }
                Err(e) => {
                    eprintln!("error: {e:#}");
                    // An output path out of the folder, a link in it, a folder in use.
                    if run::is_bad_output(&e) {
                        ExitCode::from(EXIT_BAD_INPUT)
                    } else {
                        ExitCode::FAILURE
                    }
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

/// SIGINT and SIGTERM stop a study's runs in flight with a checkpoint (a second ends at once).
fn study_signals(args: &cli::StudyArgs) -> Option<std::sync::Arc<std::sync::atomic::AtomicUsize>> {
    if args.dry_run || args.cancel {
        return None;
    }
    match run::watch_signals() {
        Ok(flag) => Some(flag),
        Err(e) => {
            eprintln!("warning: SIGINT and SIGTERM will not checkpoint the runs in flight: {e}");
            None
        }
    }
}

/// `repose sweep` and `repose calibrate`.
fn run_study(args: &cli::StudyArgs, mode: study::Mode) -> ExitCode {
    if mode == study::Mode::Calibrate && study::bayes::is_bayesian(&args.study) {
        if args.jobs == Some(0) {
            eprintln!("error: --jobs must be at least 1");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
        let scheduler = match scheduler_of(args, &study::slurm::Scheduler::Local, &Default::default()) {
            Ok(sc) => sc,
            Err(message) => {
                eprintln!("error: {message}");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        };
        let opts = study::StudyOptions {
            out_dir: args.out.clone(),
            jobs: args.jobs,
            progress: !args.quiet,
            scheduler,
            interrupt: study_signals(args),
        };
        return ExitCode::from(study::bayes::command(&args.study, &opts, args.dry_run));
    }
    let s = match study::load(&args.study) {
        Ok(s) => s,
        Err(errors) => return bad_study(&args.study, &errors),
    };
    if args.jobs == Some(0) {
        eprintln!("error: --jobs must be at least 1");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let scheduler = match scheduler_of(args, &s.scheduler, &s.slurm) {
        Ok(sc) => sc,
        Err(message) => {
            eprintln!("error: {message}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let opts = study::StudyOptions {
        out_dir: args.out.clone(),
        jobs: args.jobs,
        progress: !args.quiet,
        scheduler,
        interrupt: study_signals(args),
    };
    let failed = |f: study::StudyFailure| match f {
        study::StudyFailure::BadInput(errors) => bad_study(&args.study, &errors),
        study::StudyFailure::Other(e) => match e.downcast_ref::<study::runner::Interrupted>() {
            Some(stop) => {
                eprintln!("{}: {stop}", args.study.display());
                ExitCode::from(stop.exit_code())
            }
            None => {
                eprintln!("error: {e:#}");
                if run::is_bad_output(&e) {
                    ExitCode::from(EXIT_BAD_INPUT)
                } else {
                    ExitCode::FAILURE
                }
            }
        },
    };
    if args.cancel {
        return match study::cancel(&s, &opts, mode) {
            Ok(text) => {
                println!("{text}");
                ExitCode::SUCCESS
            }
            Err(f) => failed(f),
        };
    }
    if args.dry_run {
        return match study::dry_run(&s, &opts, mode) {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(f) => failed(f),
        };
    }
    match mode {
        study::Mode::Sweep => match study::sweep(&s, &opts) {
            Ok(outcome) => {
                println!(
                    "study {}: {} run(s), {} run now, {} found finished; {:.1} s",
                    s.name,
                    outcome.results.len(),
                    outcome.executed(),
                    outcome.results.len() - outcome.executed(),
                    outcome.wall_time
                );
                for st in &outcome.stats {
                    print_point(st, s.alpha);
                }
                println!("report: {}", outcome.out_dir.join("report.html").display());
                if outcome.stats.iter().all(|st| st.responses.is_empty()) {
                    eprintln!(
                        "error: no run gave a response ({}); see runs.csv",
                        s.response
                    );
                    return ExitCode::FAILURE;
                }
                ExitCode::SUCCESS
            }
            Err(f) => failed(f),
        },
        study::Mode::Calibrate => match study::calibrate(&s, &opts) {
            Ok(outcome) => {
                let name = s.calibration.as_ref().map_or("", |c| c.name.as_str());
                println!("study {}: calibration of {name}", s.name);
                for st in &outcome.design {
                    print_point(st, s.alpha);
                }
                let code = match &outcome.calibration {
                    Ok(c) => {
                        let end = |v: Option<f64>, inf: &str| v.map_or(inf.to_string(), sig);
                        println!(
                            "estimate {name} = {}, {:.0} % interval [{}, {}] (Fieller){}",
                            sig(c.estimate),
                            100.0 * c.confidence,
                            end(c.interval.lower, "-inf"),
                            end(c.interval.upper, "+inf"),
                            if c.extrapolated {
                                ", outside the design range"
                            } else {
                                ""
                            }
                        );
                        match &outcome.confirmation {
                            Some(Ok(k)) => println!(
                                "confirmation: {} runs, {} ± {}, p = {} against the target: {}",
                                k.sample.n,
                                sig(k.sample.mean),
                                sig(k.sample.sd),
                                sig(k.test.p_two_sided),
                                if k.consistent {
                                    "consistent"
                                } else {
                                    "significantly different"
                                }
                            ),
                            Some(Err(e)) => println!("confirmation: no test: {e}"),
                            None => println!("confirmation: none"),
                        }
                        if !outcome.validation.is_empty() {
                            println!("validation:");
                            for st in &outcome.validation {
                                print_point(st, s.alpha);
                            }
                        }
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("error: no calibration: {e}");
                        ExitCode::FAILURE
                    }
                };
                println!("simulations: {}", outcome.simulations());
                println!("report: {}", outcome.out_dir.join("report.html").display());
                code
            }
            Err(f) => failed(f),
        },
    }
}

/// `--scheduler` and the Slurm options beside it, over the study file's (`file_default`, and
/// its `[slurm]` options `file_slurm`, which `--scheduler slurm` starts from whatever the file's
/// `scheduler` says): `None` when the command line says nothing (the study file decides). Each
/// option given replaces the file's; `--sbatch-arg`s come after the file's `sbatch_args`.
fn scheduler_of(
    args: &cli::StudyArgs,
    file_default: &study::slurm::Scheduler,
    file_slurm: &study::slurm::SlurmOptions,
) -> Result<Option<study::slurm::Scheduler>, String> {
    use study::slurm::{Scheduler, control_words};
    let slurm_flags = args.partition.is_some()
        || args.time_limit.is_some()
        || args.cpus_per_run.is_some()
        || args.memory.is_some()
        || !args.sbatch_args.is_empty()
        || args.max_running.is_some()
        || args.retries.is_some();
    let mut options = match (&args.scheduler, file_default) {
        (Some(cli::SchedulerArg::Local), _) => {
            if slurm_flags {
                return Err("the Slurm options (--partition, --time-limit, --cpus-per-run, --memory, --sbatch-arg, --max-running, --retries) need --scheduler slurm".into());
            }
            return Ok(Some(Scheduler::Local));
        }
        (_, Scheduler::Slurm(o)) => o.clone(),
        (Some(cli::SchedulerArg::Slurm), Scheduler::Local) => file_slurm.clone(),
        (None, Scheduler::Local) => {
            if slurm_flags {
                return Err("the Slurm options need --scheduler slurm (or scheduler = \"slurm\" in the study file)".into());
            }
            return Ok(None);
        }
    };
    // Each value goes into a job script's line: a line break in one would start a command.
    let texts = [
        ("--partition", args.partition.as_deref()),
        ("--time-limit", args.time_limit.as_deref()),
        ("--memory", args.memory.as_deref()),
    ];
    let args_texts = args.sbatch_args.iter().map(|a| ("--sbatch-arg", Some(a.as_str())));
    for (key, value) in texts.into_iter().chain(args_texts) {
        if let Some(words) = value.and_then(control_words) {
            return Err(format!("{key}: {words}"));
        }
    }
    if let Some(p) = &args.partition {
        options.partition = Some(p.clone());
    }
    if let Some(t) = &args.time_limit {
        let value = match t.trim().parse::<i64>() {
            Ok(m) => toml::Value::Integer(m),
            Err(_) => toml::Value::String(t.clone()),
        };
        options.time_limit = Some(study::file::slurm_time(&value).map_err(|e| {
            format!("--time-limit: {e}; minutes, a time with a unit (\"2 h\") or D-HH:MM:SS")
        })?);
    }
    if let Some(c) = args.cpus_per_run {
        if c == 0 {
            return Err("--cpus-per-run must be at least 1".into());
        }
        options.cpus_per_run = c;
    }
    if let Some(m) = &args.memory {
        if !study::file::slurm_memory_ok(m) {
            return Err(format!(
                "--memory: '{m}' is not a memory size as Slurm writes it (\"4G\", \"500M\")"
            ));
        }
        options.memory = Some(m.trim().to_string());
    }
    if !args.sbatch_args.is_empty() {
        if let Some(a) = args.sbatch_args.iter().find(|a| !a.starts_with('-')) {
            return Err(format!("--sbatch-arg: '{a}' is not an sbatch option"));
        }
        // After the file's: sbatch takes the last of an option given twice.
        options.sbatch_args.extend(args.sbatch_args.iter().cloned());
    }
    if let Some(m) = args.max_running {
        if m == 0 {
            return Err("--max-running must be at least 1".into());
        }
        options.max_running = Some(m);
    }
    if let Some(r) = args.retries {
        options.retries = r;
    }
    Ok(Some(Scheduler::Slurm(options)))
}

/// One point in a line: values, n, mean ± SD, and the p-values against the experiment.
fn print_point(st: &study::analysis::PointStats, alpha: f64) {
    let stats = match (&st.sample, st.mean) {
        (Some(sm), _) => format!("n = {}, {} ± {}", sm.n, sig(sm.mean), sig(sm.sd)),
        (None, Some(m)) => format!("n = 1, {}", sig(m)),
        (None, None) => "no response".to_string(),
    };
    let p = |t: &Option<Result<repose_lab::stats::TTest, String>>, name: &str| match t {
        Some(Ok(t)) => format!(
            ", {name} p = {}{}",
            sig(t.p_two_sided),
            if t.significant(alpha) {
                " (significant)"
            } else {
                ""
            }
        ),
        _ => String::new(),
    };
    println!(
        "  {} {}: {stats}{}{}",
        st.point.id(),
        st.point.describe(),
        p(&st.welch, "Welch"),
        p(&st.student, "Student")
    );
}

fn bad_study(path: &std::path::Path, errors: &study::StudyErrors) -> ExitCode {
    eprintln!("error: the study {} cannot run:", path.display());
    eprintln!("{errors}");
    ExitCode::from(EXIT_BAD_INPUT)
}
