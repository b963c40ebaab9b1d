//! Names the build: the git commit the binary was built from, and whether the source
//! (`crates/`, the Cargo files, `.cargo/`) differed from it, so that `summary.json` and the study
//! reports say which code made a result (the crate version alone does not change between commits).

use std::path::{Path, PathBuf};

#[path = "build/git.rs"]
mod git;
use git::{commit_files, git};

/// The files whose changes make another build: what `modified` looks at and what reruns this.
const SOURCE: [&str; 4] = ["crates", "Cargo.toml", "Cargo.lock", ".cargo"];

fn main() {
    let root: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    // Only this workspace's own repository counts (not one that happens to enclose a packaged
    // copy of the crate).
    let own = git(&root, &["rev-parse", "--show-toplevel"])
        .zip(root.canonicalize().ok())
        .is_some_and(|(top, root)| Path::new(&top).canonicalize().ok() == Some(root));
    let build = if own {
        let commit = git(&root, &["rev-parse", "--short=9", "HEAD"]);
        let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
        status.extend(SOURCE);
        let modified = git(&root, &status).map(|s| !s.is_empty());
        match (commit, modified) {
            (Some(c), Some(true)) => format!("git {c}, modified"),
            (Some(c), _) => format!("git {c}"),
            (None, _) => "git commit unknown".to_string(),
        }
    } else {
        "not built from git".to_string()
    };
    println!("cargo:rustc-env=REPOSE_BUILD={build}");

    // Again when the commit changes (`commit_files`), not when the index does: a change to the
    // source reruns this through the source folders below, which is what `modified` reads.
    if own {
        for p in commit_files(&root) {
            if p.exists() {
                println!("cargo:rerun-if-changed={}", p.display());
            }
        }
    }
    for f in SOURCE {
        let p = root.join(f);
        if p.exists() {
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
}
