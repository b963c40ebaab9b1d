//! The build script's questions to git, in a file of their own so that a test can ask them of a
//! repository it makes (`tests/build_script.rs`).

use std::path::{Path, PathBuf};
use std::process::Command;

/// `git ARGS` in `root`, its standard output trimmed; `None` when git fails or is missing.
pub fn git(root: &Path, args: &[&str]) -> Option<String> {
    // No optional locks: `git status` would otherwise rewrite .git/index for nothing.
    let out = Command::new("git")
        .arg("--no-optional-locks")
        .args(args)
        .current_dir(root)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The files git changes when the checked-out commit changes, and only then: HEAD (a checkout),
/// the branch it names (a commit, a reset), the packed refs where that branch has no file of its
/// own, and HEAD's log (written on every move of HEAD). Not the index, which any `git status`
/// may rewrite.
pub fn commit_files(root: &Path) -> Vec<PathBuf> {
    let Some(dir) = git(root, &["rev-parse", "--absolute-git-dir"]) else {
        return Vec::new();
    };
    let dir = PathBuf::from(dir);
    // A worktree's branches live in the main repository's folder.
    let common = git(
        root,
        &["rev-parse", "--path-format=absolute", "--git-common-dir"],
    )
    .map_or_else(|| dir.clone(), PathBuf::from);
    let mut files = vec![dir.join("HEAD"), dir.join("logs/HEAD")];
    if let Some(branch) = git(root, &["symbolic-ref", "-q", "HEAD"]) {
        let loose = common.join(&branch);
        if !loose.exists() {
            files.push(common.join("packed-refs"));
        }
        files.push(loose);
    }
    files
}
