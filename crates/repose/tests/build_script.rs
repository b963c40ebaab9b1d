//! The build script names the build by its commit and reruns when the commit changes, and only
//! then: a `git status` after cloning (which rewrites the index) made the next `cargo build`
//! rebuild the whole binary for minutes. The script's own git questions, asked of repositories
//! made here.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::SystemTime;

#[path = "../build/git.rs"]
mod git;

mod support;
use support::temp;

/// `git ARGS` in `dir` as a user types it (optional locks and all), which must succeed.
fn user_git(dir: &Path, args: &[&str]) {
    let o = Command::new("git")
        .args(["-c", "user.name=t", "-c", "user.email=t@example.org"])
        .args([
            "-c",
            "commit.gpgsign=false",
            "-c",
            "init.defaultBranch=main",
        ])
        .args(args)
        .current_dir(dir)
        .output()
        .expect("git runs");
    assert!(
        o.status.success(),
        "git {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// What tells a file changed: its time of modification and its bytes (`None`: no such file).
fn seen(files: &[PathBuf]) -> Vec<Option<(SystemTime, Vec<u8>)>> {
    files
        .iter()
        .map(|f| {
            let modified = std::fs::metadata(f).and_then(|m| m.modified()).ok()?;
            Some((modified, std::fs::read(f).ok()?))
        })
        .collect()
}

/// Sets a file's time of modification a minute ahead (its bytes as they were): what a checkout
/// or an editor's save leaves, and what makes the next `git status` refresh the index.
fn touch(path: &Path) {
    let later = SystemTime::now() + std::time::Duration::from_secs(60);
    std::fs::File::options()
        .write(true)
        .open(path)
        .unwrap()
        .set_modified(later)
        .unwrap();
}

/// The reproduction: in a fresh clone a `git status` rewrote `.git/index`, which the build
/// script watched, so the next build reran it and rebuilt everything. The files it watches for
/// the commit do not change under `git status` and do change under a commit, a checkout and a
/// reset, in a repository and in a worktree of it.
#[test]
fn the_build_reruns_when_the_commit_changes_not_when_git_status_runs() {
    let dir = temp("git");
    let repo = dir.join("repo");
    std::fs::create_dir_all(repo.join("crates")).unwrap();
    std::fs::write(repo.join("crates/a.rs"), "fn a() {}\n").unwrap();
    user_git(&repo, &["init", "-q"]);
    user_git(&repo, &["add", "."]);
    user_git(&repo, &["commit", "-q", "-m", "one"]);
    user_git(&repo, &["branch", "other"]);
    user_git(&repo, &["worktree", "add", "-q", "../wt", "other"]);
    let wt = dir.join("wt");
    for root in [&repo, &wt] {
        let watched = git::commit_files(root);
        assert!(!watched.is_empty(), "{}: nothing watched", root.display());
        assert!(
            watched.iter().all(|f| f.file_name().unwrap() != "index"),
            "{watched:?}"
        );
        let index = PathBuf::from(git::git(root, &["rev-parse", "--git-path", "index"]).unwrap());
        let index = if index.is_absolute() {
            index
        } else {
            root.join(index)
        };
        let before = seen(&watched);
        let index_before = seen(std::slice::from_ref(&index));
        touch(&root.join("crates/a.rs"));
        user_git(root, &["status"]);
        assert_ne!(
            seen(std::slice::from_ref(&index)),
            index_before,
            "{}: git status left the index as it was (the reproduction needs it rewritten)",
            root.display()
        );
        assert_eq!(
            seen(&watched),
            before,
            "{}: git status changed a watched file of {watched:?}",
            root.display()
        );
        // A commit moves the branch and HEAD's log.
        std::fs::write(root.join("crates/a.rs"), "fn b() {}\n").unwrap();
        user_git(root, &["commit", "-q", "-am", "two"]);
        let after_commit = seen(&git::commit_files(root));
        assert_ne!(
            after_commit,
            before,
            "{}: a commit went unseen",
            root.display()
        );
        // So does a reset to the commit before.
        user_git(root, &["reset", "-q", "--hard", "HEAD~1"]);
        assert_ne!(
            seen(&git::commit_files(root)),
            after_commit,
            "{}: a reset went unseen",
            root.display()
        );
    }
    // A checkout of another branch in the repository.
    let before = seen(&git::commit_files(&repo));
    user_git(&repo, &["checkout", "-q", "-b", "third"]);
    assert_ne!(
        seen(&git::commit_files(&repo)),
        before,
        "a checkout went unseen"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
