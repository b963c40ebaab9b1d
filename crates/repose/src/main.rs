//! The `repose` command line.

mod cli;

use std::io::{self, IsTerminal, Write};
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;

use cli::{Cli, Command};
use repose::console::Stdout;
use repose::eprintln;
use repose::study::format::{sig, sig_or};
use repose::{check, run, study};
use repose_lab::experiment::LabTest;

/// Exit code for a case that cannot run (bad input).
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a run that went unstable.
const EXIT_UNSTABLE: u8 = 3;

fn main() -> ExitCode {
    let mut out = Stdout::new();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // `--help` and `--version`: the report, on standard output as any other.
        Err(e) if !e.use_stderr() => {
            let code = u8::try_from(e.exit_code()).unwrap_or(1);
            return finish(write!(out, "{e}").map(|()| ExitCode::from(code)), &mut out);
        }
        Err(e) => e.exit(),
    };
    let code = match cli.command {
        Command::Sweep(args) => run_study(&args, study::Mode::Sweep, &mut out),
        Command::Calibrate(args) => run_study(&args, study::Mode::Calibrate, &mut out),
        Command::Check(args) => check_case(&args, &mut out),
        Command::Run(args) => run_case(&args, &mut out),
    };
    finish(code, &mut out)
}

/// The exit code of a command whose report went to `out`: its own, or 1 when the report could
/// not be written (a closed reader ends the report quietly, `Stdout`, and is no error).
fn finish(code: io::Result<ExitCode>, out: &mut Stdout) -> ExitCode {
    match code.and_then(|code| out.flush().map(|()| code)) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: cannot write to standard output: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `repose check`.
fn check_case(args: &cli::CheckArgs, out: &mut Stdout) -> io::Result<ExitCode> {
    match repose_case::load(&args.case) {
        Ok(case) => {
            write!(out, "{}", check::report(&case))?;
            writeln!(out, "ok: {} can run", args.case.display())?;
            Ok(ExitCode::SUCCESS)
        }
        Err(errors) => Ok(bad_input(&args.case, &errors)),
    }
}

/// `repose run`.
fn run_case(args: &cli::RunArgs, out: &mut Stdout) -> io::Result<ExitCode> {
    let case = match repose_case::load_in(&args.case, args.base_dir.as_deref()) {
        Ok(case) => case,
        Err(errors) => return Ok(bad_input(&args.case, &errors)),
    };
    if !args.quiet {
        for w in &case.warnings {
            eprintln!("warning: {w}");
        }
    }
    if args.threads == Some(0) {
        eprintln!("error: --threads must be at least 1");
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    }
    if let Some(t) = args.stop_at
        && !(t.is_finite() && t >= 0.0)
    {
        eprintln!("error: --stop-at must be a simulated time ≥ 0 in seconds, got {t}");
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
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
    // SIGINT, SIGTERM and SIGHUP stop the run with a checkpoint (a second one ends it at once).
    let interrupt = match run::watch_signals() {
        Ok(flag) => Some(flag),
        Err(e) => {
            eprintln!("warning: SIGINT, SIGTERM and SIGHUP will not write a checkpoint: {e}");
            None
        }
    };
    let terminal = std::io::stderr().is_terminal();
    let opts = run::RunOptions {
        out_dir: args
            .out
            .clone()
            .unwrap_or_else(|| run::default_out_dir(&args.case)),
        threads,
        progress: !args.quiet && terminal,
        progress_lines: (!args.quiet && !terminal).then(progress_interval),
        export_geometry: args.export_geometry,
        resume: args.resume,
        allow_other_build: args.allow_other_build,
        stop_at: args.stop_at,
        interrupt,
        inputs: vec![("the case file".into(), args.case.clone())],
        warn: !args.quiet,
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
            Ok(ExitCode::from(why.exit_code()))
        }
        Ok(outcome) => {
            // Said even when the report cannot be written, before the write error.
            let written = if args.quiet {
                Ok(())
            } else {
                report_run(&outcome, experiment.as_ref(), out)
            };
            let code = match &outcome.instability {
                None => ExitCode::SUCCESS,
                Some(e) => {
                    eprintln!("error: {e}");
                    eprintln!(
                        "what was written up to then is in {}",
                        outcome.out_dir.display()
                    );
                    ExitCode::from(EXIT_UNSTABLE)
                }
            };
            written.map(|()| code)
        }
        Err(e) if e.downcast_ref::<run::ResumeRefused>().is_some() => {
            eprintln!("error: cannot resume: {e}");
            Ok(ExitCode::from(EXIT_BAD_INPUT))
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            // An output path out of the folder, a link in it, a folder in use.
            if run::is_bad_output(&e) {
                Ok(ExitCode::from(EXIT_BAD_INPUT))
            } else {
                Ok(ExitCode::FAILURE)
            }
        }
    }
}

/// Wall time between the progress lines of a run whose standard error is not a terminal:
/// `REPOSE_PROGRESS_INTERVAL` seconds, else 10 s.
fn progress_interval() -> Duration {
    const DEFAULT: Duration = Duration::from_secs(10);
    let Ok(text) = std::env::var("REPOSE_PROGRESS_INTERVAL") else {
        return DEFAULT;
    };
    match text.trim().parse::<f64>() {
        Ok(s) if s.is_finite() && (0.0..1e9).contains(&s) => Duration::from_secs_f64(s),
        _ => {
            eprintln!(
                "warning: REPOSE_PROGRESS_INTERVAL = '{}' is not a number of seconds ≥ 0; \
                 a progress line every {} s",
                text.escape_debug(),
                DEFAULT.as_secs()
            );
            DEFAULT
        }
    }
}

/// The lines a finished run prints: how it ended, the experiment's result, where its outputs
/// are.
fn report_run(
    outcome: &run::RunOutcome,
    experiment: Option<&repose_case::Experiment>,
    out: &mut Stdout,
) -> io::Result<()> {
    let s = &outcome.summary;
    writeln!(
        out,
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
    )?;
    if let (Some(lab), Some(e)) = (experiment, &s.experiment) {
        for line in lab.result_lines(e, &outcome.out_dir) {
            writeln!(out, "{line}")?;
        }
    }
    let pvd = outcome.out_dir.join("vtk/particles.pvd");
    if pvd.exists() {
        writeln!(
            out,
            "ParaView: open {} and {}",
            pvd.display(),
            outcome.out_dir.join("vtk/walls.pvd").display()
        )?;
    }
    writeln!(out, "outputs in {}", outcome.out_dir.display())
}

fn bad_input(path: &std::path::Path, errors: &repose_case::CaseErrors) -> ExitCode {
    eprintln!("error: {} cannot run:", path.display());
    eprintln!("{errors}");
    ExitCode::from(EXIT_BAD_INPUT)
}

/// SIGINT, SIGTERM and SIGHUP stop a study's runs in flight with a checkpoint (a second ends at
/// once).
fn study_signals(args: &cli::StudyArgs) -> Option<std::sync::Arc<std::sync::atomic::AtomicUsize>> {
    if args.dry_run || args.cancel {
        return None;
    }
    match run::watch_signals() {
        Ok(flag) => Some(flag),
        Err(e) => {
            eprintln!(
                "warning: SIGINT, SIGTERM and SIGHUP will not checkpoint the runs in flight: {e}"
            );
            None
        }
    }
}

/// `repose sweep` and `repose calibrate`.
fn run_study(args: &cli::StudyArgs, mode: study::Mode, out: &mut Stdout) -> io::Result<ExitCode> {
    if mode == study::Mode::Calibrate && study::bayes::is_bayesian(&args.study) {
        if args.jobs == Some(0) {
            eprintln!("error: --jobs must be at least 1");
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
        let scheduler =
            match scheduler_of(args, &study::slurm::Scheduler::Local, &Default::default()) {
                Ok(sc) => sc,
                Err(message) => {
                    eprintln!("error: {message}");
                    return Ok(ExitCode::from(EXIT_BAD_INPUT));
                }
            };
        let opts = study::StudyOptions {
            out_dir: args.out.clone(),
            jobs: args.jobs,
            progress: !args.quiet,
            scheduler,
            interrupt: study_signals(args),
        };
        return study::bayes::command(&args.study, &opts, args.dry_run, out).map(ExitCode::from);
    }
    let s = match study::load(&args.study) {
        Ok(s) => s,
        Err(errors) => return Ok(bad_study(&args.study, &errors)),
    };
    if args.jobs == Some(0) {
        eprintln!("error: --jobs must be at least 1");
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    }
    let scheduler = match scheduler_of(args, &s.scheduler, &s.slurm) {
        Ok(sc) => sc,
        Err(message) => {
            eprintln!("error: {message}");
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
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
            Ok(text) => writeln!(out, "{text}").map(|()| ExitCode::SUCCESS),
            Err(f) => Ok(failed(f)),
        };
    }
    if args.dry_run {
        return match study::dry_run(&s, &opts, mode) {
            Ok(text) => write!(out, "{text}").map(|()| ExitCode::SUCCESS),
            Err(f) => Ok(failed(f)),
        };
    }
    match mode {
        study::Mode::Sweep => match study::sweep(&s, &opts) {
            Ok(outcome) => {
                // The error is said even when the report cannot be written.
                let written = report_sweep(&s, &outcome, out);
                if outcome.stats.iter().all(|st| st.responses.is_empty()) {
                    eprintln!(
                        "error: no run gave a response ({}); see runs.csv",
                        s.response
                    );
                    return written.map(|()| ExitCode::FAILURE);
                }
                written.map(|()| ExitCode::SUCCESS)
            }
            Err(f) => Ok(failed(f)),
        },
        study::Mode::Calibrate => match study::calibrate(&s, &opts) {
            Ok(outcome) => report_calibration(&s, &outcome, out),
            Err(f) => Ok(failed(f)),
        },
    }
}

/// The lines of a finished sweep: its runs and each point.
fn report_sweep(
    s: &study::Study,
    outcome: &study::SweepOutcome,
    out: &mut Stdout,
) -> io::Result<()> {
    writeln!(
        out,
        "study {}: {} run(s), {} run now, {} found finished; {:.1} s",
        s.name,
        outcome.results.len(),
        outcome.executed(),
        outcome.results.len() - outcome.executed(),
        outcome.wall_time
    )?;
    for st in &outcome.stats {
        print_point(out, st, s.alpha)?;
    }
    writeln!(
        out,
        "report: {}",
        outcome.out_dir.join("report.html").display()
    )
}

/// The lines of a finished calibration, and its exit code (1 when there is no estimate).
fn report_calibration(
    s: &study::Study,
    outcome: &study::CalibrateOutcome,
    out: &mut Stdout,
) -> io::Result<ExitCode> {
    let name = s.calibration.as_ref().map_or("", |c| c.name.as_str());
    writeln!(out, "study {}: calibration of {name}", s.name)?;
    for st in &outcome.design {
        print_point(out, st, s.alpha)?;
    }
    let code = match &outcome.calibration {
        Ok(c) => {
            writeln!(
                out,
                "estimate {name} = {}, {:.0} % interval [{}, {}] (Fieller){}",
                sig(c.estimate),
                100.0 * c.confidence,
                sig_or(c.interval.lower, "-inf"),
                sig_or(c.interval.upper, "+inf"),
                if c.extrapolated {
                    ", outside the design range"
                } else {
                    ""
                }
            )?;
            match &outcome.confirmation {
                Some(Ok(k)) => writeln!(
                    out,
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
                )?,
                Some(Err(e)) => writeln!(out, "confirmation: no test: {e}")?,
                None => writeln!(out, "confirmation: none")?,
            }
            if !outcome.validation.is_empty() {
                writeln!(out, "validation:")?;
                for st in &outcome.validation {
                    print_point(out, st, s.alpha)?;
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: no calibration: {e}");
            ExitCode::FAILURE
        }
    };
    writeln!(out, "simulations: {}", outcome.simulations())?;
    writeln!(
        out,
        "report: {}",
        outcome.out_dir.join("report.html").display()
    )?;
    Ok(code)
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
    let args_texts = args
        .sbatch_args
        .iter()
        .map(|a| ("--sbatch-arg", Some(a.as_str())));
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
fn print_point(out: &mut Stdout, st: &study::analysis::PointStats, alpha: f64) -> io::Result<()> {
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
    writeln!(
        out,
        "  {} {}: {stats}{}{}",
        st.point.id(),
        st.point.describe(),
        p(&st.welch, "Welch"),
        p(&st.student, "Student")
    )
}

fn bad_study(path: &std::path::Path, errors: &study::StudyErrors) -> ExitCode {
    eprintln!("error: the study {} cannot run:", path.display());
    eprintln!("{errors}");
    ExitCode::from(EXIT_BAD_INPUT)
}
