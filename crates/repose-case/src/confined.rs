//! Writing into an output folder without following symbolic links.
//!
//! Every file and folder repose writes, renames or removes in an output folder goes through these
//! functions, so that a symbolic link planted in the folder (`case.resolved.toml -> ~/thesis.tex`,
//! `checkpoints -> /elsewhere`) is never written, replaced or emptied through. None of them follows
//! a link at the name it acts on: a file is opened with `O_NOFOLLOW`, and a folder, a rename and a
//! removal look at the name with [`std::fs::symlink_metadata`] first. [`create_dir_all`] and
//! [`check`] also refuse a link at every part of the path between the output folder and the name;
//! a caller makes the folders it writes into with [`create_dir_all`] (or checks them with
//! [`check`]) before it writes in them. The output folder itself may be a link: the user chose it.
//!
//! A refusal is an [`io::Error`] whose inner error is a [`LinkRefused`] naming the path;
//! [`refusal`] finds it, for the caller to report it as bad input (exit 2).

use std::fs::{self, File, OpenOptions};
use std::io;
use std::path::{Component, Path, PathBuf};

/// A name in an output folder is a symbolic link, and repose does not act through it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "{} is a symbolic link: repose writes, replaces and deletes nothing through a symbolic link \
     in an output folder; hint: remove the link (or give another output folder)",
    path.display()
)]
pub struct LinkRefused {
    /// The link.
    pub path: PathBuf,
}

/// The [`LinkRefused`] inside `e`, if `e` is a refusal of this module.
pub fn refusal(e: &io::Error) -> Option<&LinkRefused> {
    e.get_ref()?.downcast_ref::<LinkRefused>()
}

fn refused(path: &Path) -> io::Error {
    io::Error::other(LinkRefused {
        path: path.to_path_buf(),
    })
}

/// Refuses `path` when it is a symbolic link; a missing `path` passes.
///
/// # Errors
/// A [`LinkRefused`] refusal.
pub fn no_link(path: impl AsRef<Path>) -> io::Result<()> {
    let path = path.as_ref();
    match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(refused(path)),
        _ => Ok(()),
    }
}

/// Refuses a symbolic link at any part of `path` below `root` (the output folder): `root` itself
/// is not looked at, and parts that do not exist yet pass. `path` is relative to `root`, or
/// `root` joined with such a path.
///
/// # Errors
/// A [`LinkRefused`] refusal naming the first link.
pub fn check(root: &Path, path: impl AsRef<Path>) -> io::Result<()> {
    let path = path.as_ref();
    let mut at = root.to_path_buf();
    for part in below(root, path)?.components() {
        at.push(part);
        match fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => return Err(refused(&at)),
            Ok(_) => {}
            Err(_) => break,
        }
    }
    Ok(())
}

/// `path` relative to `root`, made of plain names only.
fn below<'a>(root: &Path, path: &'a Path) -> io::Result<&'a Path> {
    let rel = path.strip_prefix(root).unwrap_or(path);
    if rel.is_absolute() || rel.components().any(|c| !matches!(c, Component::Normal(_))) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{} is not a path of plain names inside the output folder {}",
                path.display(),
                root.display()
            ),
        ));
    }
    Ok(rel)
}

/// Opens `path` with `options`, refusing a symbolic link at it (`O_NOFOLLOW`).
fn open(path: &Path, options: &mut OpenOptions) -> io::Result<File> {
    no_link(path)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW);
    }
    options.open(path).map_err(|e| {
        #[cfg(unix)]
        if e.raw_os_error() == Some(libc::ELOOP) {
            return refused(path);
        }
        e
    })
}

/// Creates (or truncates) the file `path` for writing.
///
/// # Errors
/// I/O errors; a [`LinkRefused`] refusal when `path` is a symbolic link.
pub fn create(path: impl AsRef<Path>) -> io::Result<File> {
    open(
        path.as_ref(),
        OpenOptions::new().write(true).create(true).truncate(true),
    )
}

/// Opens the existing file `path` for writing (not truncated).
///
/// # Errors
/// I/O errors; a [`LinkRefused`] refusal when `path` is a symbolic link.
pub fn open_write(path: impl AsRef<Path>) -> io::Result<File> {
    open(path.as_ref(), OpenOptions::new().write(true))
}

/// Opens `path` to read and write, created when missing and never truncated (a lock file).
///
/// # Errors
/// I/O errors; a [`LinkRefused`] refusal when `path` is a symbolic link.
pub fn open_or_create(path: impl AsRef<Path>) -> io::Result<File> {
    open(
        path.as_ref(),
        OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false),
    )
}

/// Writes `bytes` as the whole file `path` (as [`std::fs::write`] does).
///
/// # Errors
/// I/O errors; a [`LinkRefused`] refusal when `path` is a symbolic link.
pub fn write(path: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> io::Result<()> {
    use std::io::Write;
    create(path)?.write_all(bytes.as_ref())
}

/// Renames `from` to `to` (a file over a file, or a folder to a new name).
///
/// # Errors
/// I/O errors; a [`LinkRefused`] refusal when either is a symbolic link.
pub fn rename(from: impl AsRef<Path>, to: impl AsRef<Path>) -> io::Result<()> {
    let (from, to) = (from.as_ref(), to.as_ref());
    no_link(from)?;
    no_link(to)?;
    fs::rename(from, to)
}

/// Removes the file `path`.
///
/// # Errors
/// I/O errors (`NotFound` included); a [`LinkRefused`] refusal when `path` is a symbolic link.
pub fn remove_file(path: impl AsRef<Path>) -> io::Result<()> {
    let path = path.as_ref();
    no_link(path)?;
    fs::remove_file(path)
}

/// Removes the folder `path` when it is empty.
///
/// # Errors
/// I/O errors (not empty, not found); a [`LinkRefused`] refusal when `path` is a symbolic link.
pub fn remove_dir(path: impl AsRef<Path>) -> io::Result<()> {
    let path = path.as_ref();
    no_link(path)?;
    fs::remove_dir(path)
}

/// Removes the folder `path` with everything in it (a link inside it is removed, not followed).
///
/// # Errors
/// I/O errors (`NotFound` included); a [`LinkRefused`] refusal when `path` is a symbolic link.
pub fn remove_dir_all(path: impl AsRef<Path>) -> io::Result<()> {
    let path = path.as_ref();
    no_link(path)?;
    fs::remove_dir_all(path)
}

/// Lists the folder `path`.
///
/// # Errors
/// I/O errors; a [`LinkRefused`] refusal when `path` is a symbolic link.
pub fn read_dir(path: impl AsRef<Path>) -> io::Result<fs::ReadDir> {
    let path = path.as_ref();
    no_link(path)?;
    fs::read_dir(path)
}

/// Makes the folder `path` (with the parents it lacks), or finds it there. Only `path` itself is
/// looked at: the caller has made or checked the folders above it ([`create_dir_all`],
/// [`check`]).
///
/// # Errors
/// I/O errors (a file of that name among them); a [`LinkRefused`] refusal when `path` is a
/// symbolic link.
pub fn create_dir(path: impl AsRef<Path>) -> io::Result<()> {
    let path = path.as_ref();
    match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(refused(path)),
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!("{} is a file, where a folder is to be", path.display()),
        )),
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            fs::create_dir_all(path)?;
            // Made now, or by another process in the meantime: a folder, not a link.
            no_link(path)
        }
        Err(e) => Err(e),
    }
}

/// Makes the folder `path` and the folders between `root` (which must exist) and it, refusing a
/// symbolic link at any of them. `path` is relative to `root`, or `root` joined with such a path.
///
/// # Errors
/// I/O errors; a [`LinkRefused`] refusal naming the first link.
pub fn create_dir_all(root: &Path, path: impl AsRef<Path>) -> io::Result<()> {
    let path = path.as_ref();
    let mut at = root.to_path_buf();
    for part in below(root, path)?.components() {
        at.push(part);
        match fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => return Err(refused(&at)),
            Ok(m) if m.is_dir() => {}
            _ => create_dir(&at)?,
        }
    }
    Ok(())
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    #[test]
    fn no_function_acts_through_a_symbolic_link() {
        let base = std::env::temp_dir().join(format!("repose-confined-{}", std::process::id()));
        let _ = fs::remove_dir_all(&base);
        let (out, outside) = (base.join("out"), base.join("outside"));
        fs::create_dir_all(&out).unwrap();
        fs::create_dir_all(outside.join("d")).unwrap();
        fs::write(outside.join("v"), "victim").unwrap();
        fs::write(outside.join("d/f"), "kept").unwrap();
        symlink(outside.join("v"), out.join("file")).unwrap();
        symlink(outside.join("nothing"), out.join("dangling")).unwrap();
        symlink(outside.join("d"), out.join("dir")).unwrap();
        let is_refusal = |r: io::Result<()>, link: &str| {
            let e = r.expect_err(link);
            assert_eq!(refusal(&e).map(|r| r.path.clone()), Some(out.join(link)));
            assert!(e.to_string().contains("is a symbolic link"), "{e}");
        };
        is_refusal(create(out.join("file")).map(drop), "file");
        is_refusal(create(out.join("dangling")).map(drop), "dangling");
        is_refusal(open_write(out.join("file")).map(drop), "file");
        is_refusal(open_or_create(out.join("file")).map(drop), "file");
        is_refusal(write(out.join("file"), "x"), "file");
        is_refusal(rename(out.join("file"), out.join("moved")), "file");
        fs::write(out.join("real"), "r").unwrap();
        is_refusal(rename(out.join("real"), out.join("file")), "file");
        is_refusal(remove_file(out.join("file")), "file");
        is_refusal(remove_dir_all(out.join("dir")), "dir");
        is_refusal(remove_dir(out.join("dir")), "dir");
        is_refusal(read_dir(out.join("dir")).map(drop), "dir");
        is_refusal(create_dir(out.join("dir")), "dir");
        is_refusal(create_dir_all(&out, out.join("dir/sub")), "dir");
        is_refusal(check(&out, Path::new("dir/sub/f.csv")), "dir");
        assert_eq!(fs::read_to_string(outside.join("v")).unwrap(), "victim");
        assert_eq!(fs::read_to_string(outside.join("d/f")).unwrap(), "kept");
        assert!(!outside.join("nothing").exists() && !outside.join("d/sub").exists());
        // Plain names pass, and the output folder itself may be a link.
        symlink(&out, base.join("out-link")).unwrap();
        let via = base.join("out-link");
        create_dir_all(&via, via.join("a/b")).unwrap();
        write(via.join("a/b/f"), "new").unwrap();
        check(&via, Path::new("a/b/f")).unwrap();
        rename(via.join("a/b/f"), via.join("a/g")).unwrap();
        assert_eq!(fs::read_to_string(out.join("a/g")).unwrap(), "new");
        remove_dir_all(via.join("a")).unwrap();
        assert!(create_dir_all(&out, Path::new("../x")).is_err());
        fs::remove_dir_all(&base).unwrap();
    }
}
