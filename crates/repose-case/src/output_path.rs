//! Output paths stay inside the output folder.
//!
//! A case names where its outputs go (`output.states.file`, `output.vtk.folder`) relative to the
//! output folder of the run (`--out`). Such a path must be relative, made of plain names only: no
//! `..`, no `.`, no root, no drive, and not one of the names repose writes itself. Otherwise a
//! case could overwrite itself (`file = "../case.toml"`), or every run of a study could write one
//! shared file through an absolute path, mixing their rows. These are checked when the case is
//! read ([`check_relative`]). When the run creates its outputs, [`confine`] checks that no
//! symbolic link is already in the output folder on the way to them.

use std::path::{Component, Path, PathBuf};

/// Every picture a lab test may write into its output folder, by name.
pub const PICTURES: [&str; 8] = [
    "pile.svg",
    "pile.png",
    "drum.svg",
    "drum.png",
    "discharge.svg",
    "discharge.png",
    "container.svg",
    "container.png",
];

/// Files repose writes into an output folder itself: into every run's (the summary, its
/// temporary file, the resolved case, the lock), into a study's runs (`point.json`, the point's
/// values), and a lab test's [`PICTURES`]. An output of the case may not take their names.
pub const RESERVED_NAMES: [&str; 13] = [
    "summary.json",
    "summary.json.tmp",
    "case.resolved.toml",
    ".lock",
    "point.json",
    PICTURES[0],
    PICTURES[1],
    PICTURES[2],
    PICTURES[3],
    PICTURES[4],
    PICTURES[5],
    PICTURES[6],
    PICTURES[7],
];

/// Why an output path is refused: at `key`, `message`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct OutputPathError {
    /// The case-file key that names the path (`output.states.file`).
    pub key: String,
    /// What is wrong.
    pub message: String,
}

/// Checks the path of an output: relative, plain names only, not a reserved name.
///
/// # Errors
/// What is wrong with it, in words (the caller adds the key).
pub fn check_relative(path: &str) -> Result<(), String> {
    let quoted = crate::errors::excerpt(path);
    if path.trim().is_empty() {
        return Err("the path is empty".into());
    }
    // Both separators count, whatever the system: a case file moves between machines.
    if path.starts_with(['/', '\\']) || Path::new(path).has_root() {
        return Err(format!(
            "`{quoted}` is an absolute path; outputs go inside the output folder"
        ));
    }
    for (i, part) in path.split(['/', '\\']).enumerate() {
        match part {
            "" => {} // `a//b` is `a/b`
            ".." => {
                return Err(format!(
                    "`{quoted}` has a `..` component, which would lead out of the output folder"
                ));
            }
            "." => {
                return Err(format!(
                    "`{quoted}` has a `.` component; give plain folder and file names"
                ));
            }
            p if i == 0
                && p.len() >= 2
                && p.as_bytes()[0].is_ascii_alphabetic()
                && p.as_bytes()[1] == b':' =>
            {
                return Err(format!(
                    "`{quoted}` names a drive (`{}`); outputs go inside the output folder",
                    &p[..2]
                ));
            }
            _ => {}
        }
    }
    let components: Vec<Component<'_>> = Path::new(path).components().collect();
    if components
        .iter()
        .any(|c| !matches!(c, Component::Normal(_)))
    {
        return Err(format!(
            "`{quoted}` is not a plain relative path; outputs go inside the output folder"
        ));
    }
    if let [Component::Normal(only)] = components.as_slice()
        && RESERVED_NAMES.iter().any(|r| *only == *r)
    {
        return Err(format!(
            "`{quoted}` is a file repose writes itself into the output folder (the names \
             taken are {})",
            RESERVED_NAMES.join(", ")
        ));
    }
    Ok(())
}

/// The hint for a refused output path.
pub const HINT: &str = "give a path relative to the output folder (--out), such as \
                        \"states.csv\" or \"frames/vtk\", without `..`";

/// `out_dir/relative`, checked at run time: [`check_relative`] again, and no part of it that
/// already exists in `out_dir` may be a symbolic link (which writing the output would follow,
/// perhaps out of the folder); see [`crate::confined`]. `key` names the path in the error.
///
/// # Errors
/// An [`OutputPathError`] naming `key`.
pub fn confine(out_dir: &Path, relative: &Path, key: &str) -> Result<PathBuf, OutputPathError> {
    let error = |message: String| OutputPathError {
        key: key.to_string(),
        message,
    };
    let text = relative.to_string_lossy();
    check_relative(&text).map_err(error)?;
    crate::confined::check(out_dir, relative).map_err(|e| error(e.to_string()))?;
    Ok(out_dir.join(relative))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_plain_relative_paths_pass() {
        for ok in [
            "states.csv",
            "out/states.csv",
            "vtk",
            "a//b.csv",
            "frames/vtk/",
        ] {
            assert_eq!(check_relative(ok), Ok(()), "{ok}");
        }
        for bad in [
            "",
            "  ",
            "../self.toml",
            "a/../../b",
            "a/..",
            "/tmp/shared.csv",
            "\\\\server\\share\\x.csv",
            "C:\\data\\x.csv",
            "c:x.csv",
            "./states.csv",
            "summary.json",
            "case.resolved.toml",
            "point.json",
            ".lock",
            "pile.png",
            "..\\x.csv",
        ] {
            assert!(check_relative(bad).is_err(), "{bad:?} passed");
        }
        // A long path is quoted as an excerpt.
        let long = format!("/{}", "a".repeat(100_000));
        assert!(check_relative(&long).unwrap_err().len() < 200);
    }

    #[cfg(unix)]
    #[test]
    fn symbolic_links_in_the_folder_are_refused() {
        let base = std::env::temp_dir().join(format!("repose-confine-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let out = base.join("out");
        let outside = base.join("outside");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::create_dir_all(&outside).unwrap();
        std::fs::create_dir_all(out.join("inner")).unwrap();
        std::os::unix::fs::symlink(&outside, out.join("escape")).unwrap();
        std::os::unix::fs::symlink(outside.join("x.csv"), out.join("dangling.csv")).unwrap();
        std::os::unix::fs::symlink(out.join("inner"), out.join("inside")).unwrap();
        let key = "output.states.file";
        assert_eq!(
            confine(&out, Path::new("states.csv"), key),
            Ok(out.join("states.csv"))
        );
        assert!(confine(&out, Path::new("new/deeper/states.csv"), key).is_ok());
        assert!(confine(&out, Path::new("inner/states.csv"), key).is_ok());
        for link in ["escape/states.csv", "dangling.csv", "inside/states.csv"] {
            let e = confine(&out, Path::new(link), key).unwrap_err();
            assert_eq!(e.key, key);
            assert!(e.message.contains("is a symbolic link"), "{e}");
        }
        assert!(confine(&out, Path::new("../x.csv"), key).is_err());
        std::fs::remove_dir_all(&base).unwrap();
    }
}
