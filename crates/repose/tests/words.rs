//! What the command line says, each from a reproduction of issue 27: a study or calibration
//! file given to `repose run`, a power without its caret, numbers that arithmetic left
//! unrounded, `calibrate --help`, a file named as an input that is not one, and a material so
//! soft that its Rayleigh time has 150 digits.

use std::path::{Path, PathBuf};

mod support;
use support::{repose, root, temp, text};

fn case(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/cases")
        .join(name)
}

/// `tests/cases/balls.toml` with `from` replaced by `to`, written into `dir` as `name`.
fn balls_with(dir: &Path, name: &str, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(case("balls.toml")).unwrap();
    assert!(text.contains(from), "balls.toml has no `{from}`");
    let path = dir.join(name);
    std::fs::write(&path, text.replace(from, to)).unwrap();
    path.display().to_string()
}

/// The longest run of digits in `text` (a number printed with every digit arithmetic left).
fn longest_digit_run(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

/// Reproduction: `repose run` on a calibration file listed its tables as unknown keys and did
/// not say to use `calibrate`; on a study file, `sweep`. `run` and `check` name the command.
#[test]
fn a_study_or_calibration_file_given_as_a_case_names_its_command() {
    // In a folder whose path is longer than a quoted value may be: the command must stay whole.
    let dir = temp("study-file")
        .join("a-folder-with-a-name-long-enough-for-a-path-over-eighty-characters");
    std::fs::create_dir_all(&dir).unwrap();
    let sweep = dir.join("sweep.toml");
    std::fs::write(
        &sweep,
        format!(
            "[study]\nname = \"s\"\nbase_case = '{}'\nresponse = \"kinetic_energy\"\n\
             [[study.parameters]]\nname = \"e\"\npath = \"interactions[glass,steel].restitution\"\n\
             values = [0.5, 0.9]\n",
            case("study-ball.toml").display()
        ),
    )
    .unwrap();
    let bayes = dir.join("ball-bayes.toml");
    std::fs::copy(root().join("studies/ball-bayes.toml"), &bayes).unwrap();
    let out = dir.join("out").display().to_string();
    for (file, command) in [
        (bayes.display().to_string(), "repose calibrate"),
        (sweep.display().to_string(), "repose sweep"),
    ] {
        for args in [vec!["run", &file, "--out", &out], vec!["check", &file]] {
            let o = repose(&args);
            let said = String::from_utf8_lossy(&o.stderr).into_owned();
            assert_eq!(o.status.code(), Some(2), "{args:?}: {said}");
            assert!(said.contains("not a case file"), "{args:?}: {said}");
            assert!(
                said.contains(&format!("{command} {file}")),
                "{args:?}: {said}"
            );
            assert!(!said.contains("unknown key"), "{args:?}: {said}");
            assert_eq!(said.lines().count(), 2, "one problem: {said}");
        }
    }
    assert!(!dir.join("out").exists(), "a refused run wrote its folder");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reproduction: `density = "2500 kg/m3"` was refused as a malformed unit without saying that a
/// power takes a caret.
#[test]
fn a_power_without_its_caret_is_refused_suggesting_the_caret() {
    let dir = temp("caret");
    let file = balls_with(&dir, "m3.toml", "\"2500 kg/m^3\"", "\"2500 kg/m3\"");
    let o = repose(&["check", &file]);
    let said = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{said}");
    assert!(said.contains("materials.glass.density"), "{said}");
    assert!(said.contains("did you mean `kg/m^3`?"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reproduction: `repose check` printed `0.8999999999999999 s` for a time that the case gives
/// as 0.9 s less arithmetic. No number of `check`'s report on a shipped case, nor on one whose
/// times are such sums, carries more digits than the case could mean.
#[test]
fn check_prints_rounded_numbers() {
    let dir = temp("rounded");
    let mut files: Vec<String> = Vec::new();
    for folder in ["cases/examples", "cases/calibration", "cases/paper"] {
        let mut found: Vec<String> = std::fs::read_dir(root().join(folder))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .map(|p| p.display().to_string())
            .collect();
        found.sort();
        files.extend(found);
    }
    // Times that binary arithmetic cannot give exactly: 0.3 s × 3 and 0.1 s + 0.2 s.
    files.push(balls_with(
        &dir,
        "sums.toml",
        "duration = 0.05",
        "duration = 0.8999999999999999",
    ));
    for file in &files {
        let o = repose(&["check", file]);
        assert!(o.status.success(), "{file}: {}", text(&o));
        let report = String::from_utf8_lossy(&o.stdout);
        for line in report.lines() {
            // A seed is an integer of up to 20 digits, a count may be long; numbers are not.
            if line.contains("seed") {
                continue;
            }
            assert!(longest_digit_run(line) <= 8, "{file}: unrounded: {line}");
        }
    }
    let o = repose(&["check", files.last().unwrap()]);
    assert!(text(&o).contains("simulated time 0.9 s"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reproduction: `repose calibrate --help` described only the one-parameter method (a study
/// file), not the Bayesian calibration of several parameters from several tests.
#[test]
fn calibrate_help_describes_both_methods() {
    let o = repose(&["calibrate", "--help"]);
    assert!(o.status.success(), "{}", text(&o));
    let help = String::from_utf8_lossy(&o.stdout);
    for words in [
        "one parameter",
        "Fieller",
        "several parameters",
        "method = \"bayesian\"",
        "posterior",
        "studies/ball-bayes.toml",
    ] {
        assert!(help.contains(words), "no `{words}` in\n{help}");
    }
}

/// A file that is no input of its kind, with long lines and control characters, as
/// `/etc/passwd` is: a user list with a secret-looking tail and an escape sequence.
const NOT_AN_INPUT: &str = "root:x:0:0:root:/root:/bin/bash-SECRET-TAIL-OF-THE-FIRST-LINE\n\
    daemon:x:1:1:\u{1b}[31mdaemon:/usr/sbin:/usr/sbin/nologin-SECRET-TAIL\n";

/// Reproduction: `mesh.file = "/etc/passwd"` (or such a file as a particle file) was refused
/// quoting the file's first line whole (`unknown column 'root:x:0:0:…'`). The message names the
/// file and what it is not, and quotes at most a short, printable excerpt of it.
#[test]
fn a_file_that_is_not_an_input_is_named_and_quoted_only_briefly() {
    let dir = temp("not-input");
    let users = dir.join("passwd");
    std::fs::write(&users, NOT_AN_INPUT).unwrap();
    // The same text after `solid `: read as ASCII STL, whose reader quotes the lines it meets.
    let solid = dir.join("solid.stl");
    std::fs::write(&solid, format!("solid x\n{NOT_AN_INPUT}")).unwrap();
    let plate =
        "disk = { centre = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0], radius = \"100 mm\" }";
    let cases = [
        balls_with(
            &dir,
            "mesh.toml",
            plate,
            &format!("mesh = {{ file = '{}' }}", users.display()),
        ),
        balls_with(
            &dir,
            "solid.toml",
            plate,
            &format!("mesh = {{ file = '{}' }}", solid.display()),
        ),
        balls_with(
            &dir,
            "particles.toml",
            "[[walls]]",
            &format!(
                "[[particle_files]]\nfile = '{}'\nmaterial = \"glass\"\n\n[[walls]]",
                users.display()
            ),
        ),
    ];
    for file in &cases {
        let o = repose(&["check", file]);
        let said = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{file}: {said}");
        assert!(
            said.contains("passwd") || said.contains("solid.stl"),
            "{said}"
        );
        assert!(
            said.contains("not a valid STL file") || said.contains("not a particle file"),
            "{said}"
        );
        assert!(!said.contains("SECRET"), "{file}: quoted whole: {said}");
        assert!(
            !said.contains('\u{1b}'),
            "{file}: a control character: {said}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reproduction: `youngs_modulus = 1e-300` gives a Rayleigh time of about 1e150 s, which the
/// refusal (`time_step = "auto" gives … s`) printed with all of its 150 digits.
#[test]
fn a_refusal_for_a_very_soft_material_prints_rounded_times() {
    let dir = temp("soft");
    let file = balls_with(
        &dir,
        "soft.toml",
        "youngs_modulus = \"10 MPa\"",
        "youngs_modulus = 1e-300",
    );
    let o = repose(&["check", &file]);
    let said = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{said}");
    assert!(said.contains("Rayleigh time"), "{said}");
    assert!(longest_digit_run(&said) <= 8, "unrounded: {said}");
    let _ = std::fs::remove_dir_all(&dir);
}
