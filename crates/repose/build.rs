//! Names the build: the git commit the binary was built from, and whether the tracked files
//! differed from it, so that `summary.json` and the study reports say which code made a result
//! (the crate version alone does not change between commits).

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "--short=9", "HEAD"]);
    let modified = git(&["status", "--porcelain", "--untracked-files=no"]).map(|s| !s.is_empty());
    let build = match (commit, modified) {
        (Some(c), Some(true)) => format!("git {c}, modified"),
        (Some(c), _) => format!("git {c}"),
        (None, _) => "not built from git".to_string(),
    };
    println!("cargo:rustc-env=REPOSE_BUILD={build}");

    // Again when HEAD moves (a commit, a checkout), the index changes, or a tracked file might.
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        for f in ["HEAD", "logs/HEAD", "index"] {
            let p = Path::new(&dir).join(f);
            if p.exists() {
                println!("cargo:rerun-if-changed={}", p.display());
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for f in ["crates", "Cargo.toml", "Cargo.lock", ".cargo"] {
        let p = root.join(f);
        if p.exists() {
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
}
