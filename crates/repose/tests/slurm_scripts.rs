//! The job scripts of `--scheduler slurm` as repose writes them, without a cluster: a study
//! writes each batch's script into `OUT/slurm/` before it calls `sbatch`, so with no `sbatch` on
//! the `PATH` the script is there to read and the study ends there (exit 1, "cannot run
//! sbatch"). What a value of the study file or the command line can put into a script: the
//! `[slurm]` options of the file beside `--scheduler slurm` on the command line, and no line a
//! study file or an option did not mean as one (a newline in a partition, an sbatch argument, a
//! target's name or a study's path).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod support;
use support::{root, temp, text};

/// `repose ARGS` with a `PATH` that has no Slurm commands (nor anything else), so that no job
/// is submitted whether or not a cluster is set up on this machine.
fn without_slurm(args: &[&str], dir: &Path) -> Output {
    let empty = dir.join("no-commands");
    std::fs::create_dir_all(&empty).unwrap();
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .env("PATH", &empty)
        .output()
        .expect("the repose binary runs")
}

fn ball_case() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/cases/study-ball.toml")
        .display()
        .to_string()
}

/// A one-point sweep of the ball case, with `extra` after `[study]`'s keys.
fn sweep_file(dir: &Path, extra: &str) -> PathBuf {
    // A file of its own for each call: a test may make several before it runs any.
    static MADE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = dir.join(format!("s{n}.toml"));
    std::fs::write(
        &path,
        format!(
            "[study]\nname = \"s\"\nbase_case = '{}'\nresponse = \"kinetic_energy\"\n{extra}",
            ball_case()
        ),
    )
    .unwrap();
    path
}

/// Every job script written under `out`.
fn scripts(out: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut dirs = vec![out.join("slurm")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "sh") {
                found.push(std::fs::read_to_string(&p).unwrap());
            }
        }
    }
    found
}

/// The study file's `[slurm]` options survive `--scheduler slurm` on the command line (issue
/// 27: `partition = "short"` and `sbatch_args = ["--account=lab"]` in the file, `repose sweep
/// s.toml --scheduler slurm` wrote a script with neither); an option the command line gives
/// replaces the file's, and `--sbatch-arg` comes after the file's `sbatch_args`.
#[test]
fn the_files_slurm_options_survive_scheduler_slurm_on_the_command_line() {
    let dir = temp("file-options");
    let study = sweep_file(
        &dir,
        "[slurm]\npartition = \"short\"\nmemory = \"2G\"\nsbatch_args = [\"--account=lab\"]\n",
    );
    let out = dir.join("out");
    let o = without_slurm(
        &[
            "sweep",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--scheduler",
            "slurm",
            "-q",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("cannot run sbatch"), "{}", text(&o));
    let s = scripts(&out);
    assert_eq!(s.len(), 1, "{s:?}");
    let lines: Vec<&str> = s[0].lines().collect();
    for line in [
        "#SBATCH --partition=short",
        "#SBATCH --mem=2G",
        "#SBATCH --account=lab",
    ] {
        assert!(lines.contains(&line), "no '{line}' in\n{}", s[0]);
    }

    // The command line's partition wins; its sbatch argument follows the file's.
    let out = dir.join("out2");
    let o = without_slurm(
        &[
            "sweep",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--scheduler",
            "slurm",
            "--partition",
            "long",
            "--sbatch-arg=--qos=fast",
            "-q",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let s = scripts(&out);
    let lines: Vec<&str> = s[0].lines().collect();
    assert!(lines.contains(&"#SBATCH --partition=long"), "{}", s[0]);
    assert!(!s[0].contains("short"), "{}", s[0]);
    let account = lines.iter().position(|l| *l == "#SBATCH --account=lab");
    let qos = lines.iter().position(|l| *l == "#SBATCH --qos=fast");
    assert!(
        matches!((account, qos), (Some(a), Some(q)) if a < q),
        "{}",
        s[0]
    );
    // The dry run says so too.
    let o = without_slurm(
        &[
            "sweep",
            study.to_str().unwrap(),
            "--scheduler",
            "slurm",
            "--dry-run",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("partition short") && text(&o).contains("sbatch arguments --account=lab"),
        "{}",
        text(&o)
    );
}

/// A value with a line break that would reach a job script is refused (exit 2, naming the key)
/// before any script is written: the partition in the file and on the command line, an sbatch
/// argument in the file and on the command line, the memory (issue 27: `partition =
/// "debug\ntouch $T/PWNED\n#"` gave the line `touch $T/PWNED` in `job-000.sh`).
#[test]
fn a_line_break_in_a_slurm_option_is_refused_naming_it() {
    let dir = temp("options");
    let pwned = dir.join("PWNED");
    let injected = format!("touch {}", pwned.display());
    let in_file = |key: &str, value: &str| -> PathBuf {
        let value = toml::Value::String(value.into()).to_string();
        sweep_file(&dir, &format!("[slurm]\n{key} = {value}\n"))
    };
    let bad_partition = format!("debug\n{injected}\n#");
    let bad_arg = format!("--qos=x\n{injected}");
    let cases: Vec<(PathBuf, Vec<String>, &str)> = vec![
        (
            in_file("partition", &bad_partition),
            vec![],
            "slurm.partition",
        ),
        (
            in_file("memory", &format!("2G\r{injected}")),
            vec![],
            "slurm.memory",
        ),
        (
            sweep_file(
                &dir,
                &format!(
                    "[slurm]\nsbatch_args = [\"--account=lab\", {}]\n",
                    toml::Value::String(bad_arg.clone())
                ),
            ),
            vec![],
            "slurm.sbatch_args[1]",
        ),
        (
            sweep_file(&dir, ""),
            vec!["--partition".into(), bad_partition.clone()],
            "--partition",
        ),
        (
            sweep_file(&dir, ""),
            vec![format!("--sbatch-arg={bad_arg}")],
            "--sbatch-arg",
        ),
    ];
    for (i, (study, extra, key)) in cases.iter().enumerate() {
        let out = dir.join(format!("out{i}"));
        let mut args = vec![
            "sweep".to_string(),
            study.display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "--scheduler".into(),
            "slurm".into(),
            "-q".into(),
        ];
        args.extend(extra.iter().cloned());
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = without_slurm(&args, &dir);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{key}: {t}");
        assert!(
            t.contains(&format!("{key}: ")) && t.contains("must be one line"),
            "{key}: {t}"
        );
        assert!(!t.contains(&format!("\n{injected}")), "{key}: {t}");
        assert!(scripts(&out).is_empty(), "{key}: a script was written");
    }
    assert!(!pwned.exists());
}

/// A study file in a folder whose name holds a line break (issue 27: "a study file path with a
/// newline"): its default output folder, beside it, is refused for a job script, naming it;
/// with `--out` elsewhere the path is not in the script at all.
#[test]
fn a_line_break_in_the_study_folder_is_refused_and_the_study_path_stays_out_of_the_script() {
    let dir = temp("path");
    let pwned = dir.join("PWNED");
    let folder = dir.join(format!("a\ntouch {}\n#", pwned.display()));
    std::fs::create_dir_all(&folder).unwrap();
    let study = sweep_file(&folder, "");
    let o = without_slurm(
        &[
            "sweep",
            study.to_str().unwrap(),
            "--scheduler",
            "slurm",
            "-q",
        ],
        &dir,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("the study folder (--out)") && t.contains("line break"),
        "{t}"
    );
    assert!(scripts(&folder.join("s.study")).is_empty());

    let out = dir.join("out");
    let o = without_slurm(
        &[
            "sweep",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--scheduler",
            "slurm",
            "-q",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let s = scripts(&out);
    assert_eq!(s.len(), 1);
    assert!(!s[0].contains("touch"), "{}", s[0]);
    assert!(!pwned.exists());
}

/// A Bayesian target's name goes into no line of a job script (issue 27: `name =
/// "bounce\ntouch $T/PWNED\n#"` ended the script's comment line and ran `touch`), and every
/// line of the script is a comment, an `#SBATCH` option or repose's own commands.
#[test]
fn a_targets_name_stays_out_of_the_job_script() {
    let dir = temp("target");
    let pwned = dir.join("PWNED");
    let drop = root().join("cases/calibration/ball-drop.toml");
    let name = toml::Value::String(format!("bounce\ntouch {}\n#", pwned.display()));
    let study = dir.join("c.toml");
    std::fs::write(
        &study,
        format!(
            "[calibration]\nname = \"x\"\nmethod = \"bayesian\"\nbudget = 10\nfirst_design = 3\n\
             confirm_repeats = 1\n[[calibration.parameters]]\nname = \"e\"\n\
             path = \"interactions[glass,steel].restitution\"\nrange = [0.3, 0.9]\n\
             [[calibration.targets]]\nname = {name}\nbase_case = '{}'\n\
             response = \"measurements.apex\"\nmean = 0.0195\ntolerance = 0.0005\n",
            drop.display()
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let o = without_slurm(
        &[
            "calibrate",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--scheduler",
            "slurm",
            "-q",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let s = scripts(&out);
    assert_eq!(s.len(), 1, "{}", text(&o));
    assert!(!s[0].contains("touch"), "{}", s[0]);
    assert!(!s[0].contains("bounce"), "{}", s[0]);
    assert!(!pwned.exists());
}
