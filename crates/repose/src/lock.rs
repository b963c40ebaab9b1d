//! One process per output folder. The process that runs a case (`repose run`) or a study (`repose
//! sweep`, `repose calibrate`) holds an exclusive lock on `OUT/.lock` for as long as it runs, and writes into it who holds it: the PID, the host and the
//! start time. A second process on the same folder finds the lock held and refuses (exit 2),
//! naming the holder. The lock is the operating system's (`flock`, through [`File::try_lock`]):
//! it is released when the holder ends however it ends, `kill -9` included, so a lock left by a
//! dead process is recognised (the file names a PID that no longer holds it) and taken over with
//! a note. A file naming another host is not taken over: whether that process still runs cannot
//! be checked from here (and on a network file system whose locks are local to each host the
//! kernel's answer says nothing about it), so the message says so and how to remove it.
//!
//! The file is never deleted (only emptied on release): deleting it would let a process that
//! opened the old file and one that creates a new one both hold "the" lock.

//!
//! A study's runs each run in their own folder inside the study's (`runs/.tmp-ID/`), and each
//! takes the lock of its own folder.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::study::file::{StudyError, StudyErrors};

/// Name of the lock file in an output folder.
pub const LOCK_FILE: &str = ".lock";

/// Why the lock of an output folder was not taken.
#[derive(Debug)]
pub enum LockError {
    /// Another process holds the folder, or a holder on another host cannot be checked: bad
    /// input (exit 2).
    Held {
        /// What holds it.
        message: String,
        /// What to do.
        hint: String,
    },
    /// The lock file cannot be used (a symbolic link there is refused as bad input, see
    /// [`repose_case::confined`]).
    Io {
        /// The lock file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
}

impl std::fmt::Display for LockError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LockError::Held { message, hint } => write!(f, "{message}; hint: {hint}"),
            LockError::Io { path, source } => {
                write!(f, "cannot use the lock file {}: {source}", path.display())
            }
        }
    }
}

impl std::error::Error for LockError {}

impl LockError {
    /// Whether this is bad input (exit 2) rather than an I/O error.
    pub fn is_bad_input(&self) -> bool {
        match self {
            LockError::Held { .. } => true,
            LockError::Io { source, .. } => repose_case::confined::refusal(source).is_some(),
        }
    }

    /// The error of the study `label` (a study reports every refusal as its own).
    pub fn into_study(self, label: &str) -> StudyErrors {
        match self {
            LockError::Held { message, hint } => {
                StudyError::new(label, "", message).with_hint(hint).into()
            }
            e @ LockError::Io { .. } => StudyError::new(label, "", e.to_string()).into(),
        }
    }
}

/// Who holds (or held) an output folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holder {
    /// Process id.
    pub pid: u32,
    /// Host name.
    pub host: String,
    /// When it took the lock (UTC, ISO 8601).
    pub started: String,
    /// The command it runs (`sweep`, `calibrate`, ...).
    pub command: String,
}

impl Holder {
    fn words(&self) -> String {
        format!(
            "process {} on host {} (repose {}, since {})",
            self.pid, self.host, self.command, self.started
        )
    }

    fn parse(text: &str) -> Option<Holder> {
        let v: serde_json::Value = serde_json::from_str(text).ok()?;
        Some(Holder {
            pid: u32::try_from(v["pid"].as_u64()?).ok()?,
            host: v["host"].as_str()?.to_string(),
            started: v["started"].as_str().unwrap_or("").to_string(),
            command: v["command"].as_str().unwrap_or("").to_string(),
        })
    }
}

/// This machine's host name (for the lock and the Slurm job records).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown-host".into())
}

/// The held lock of an output folder; released when dropped.
#[derive(Debug)]
pub struct FolderLock {
    file: File,
    /// A note for the user when the lock was taken over from a dead process.
    pub taken_over: Option<String>,
}

impl FolderLock {
    /// Takes the lock of `out_dir` (which must exist) for `command` (`run`, `sweep`,
    /// `calibrate`), or says who holds it.
    ///
    /// # Errors
    /// [`LockError::Held`] when another process holds it; [`LockError::Io`] otherwise.
    pub fn acquire(out_dir: &Path, command: &str) -> Result<FolderLock, LockError> {
        let path = out_dir.join(LOCK_FILE);
        let io = |source: std::io::Error| LockError::Io {
            path: path.clone(),
            source,
        };
        let what = if command == "run" { "run" } else { "study" };
        let mut file = repose_case::confined::open_or_create(&path).map_err(io)?;
        let mut text = String::new();
        let locked = match file.try_lock() {
            Ok(()) => true,
            Err(TryLockError::WouldBlock) => false,
            Err(TryLockError::Error(e)) => return Err(io(e)),
        };
        // Read after trying: the holder writes its record once it holds the lock.
        file.read_to_string(&mut text).map_err(io)?;
        let previous = Holder::parse(&text);
        let here = host_name();
        if !locked {
            let who = previous.map_or_else(
                || "another process (it has not written its record yet)".to_string(),
                |h| h.words(),
            );
            return Err(LockError::Held {
                message: format!(
                    "the output folder {} is in use by {who}: two processes writing one output \
                     folder would mix or delete each other's outputs",
                    out_dir.display()
                ),
                hint: format!(
                    "wait for it to end, stop it, or give this {what} another --out folder"
                ),
            });
        }
        let taken_over = match &previous {
            Some(h) if h.host != here => {
                return Err(LockError::Held {
                    message: format!(
                        "the output folder {} was locked by {}, another host: whether that \
                         process still runs cannot be checked from {here}",
                        out_dir.display(),
                        h.words()
                    ),
                    hint: format!(
                        "if no {what} runs on {} for this folder, delete {} and start again",
                        h.host,
                        path.display()
                    ),
                });
            }
            Some(h) if h.pid == std::process::id() => None,
            Some(h) => Some(format!(
                "the lock of {} was left by {}, which is no longer running: taken over",
                out_dir.display(),
                h.words()
            )),
            None => None,
        };
        let record = serde_json::json!({
            "pid": std::process::id(),
            "host": here,
            "started": crate::study::report::utc_now(),
            "command": command,
        });
        let write = |file: &mut File| -> std::io::Result<()> {
            file.set_len(0)?;
            file.seek(SeekFrom::Start(0))?;
            file.write_all(format!("{record}\n").as_bytes())?;
            file.sync_data()
        };
        write(&mut file).map_err(io)?;
        Ok(FolderLock { file, taken_over })
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Empty, not deleted (see the module's documentation); the lock goes with the file.
        let _ = self.file.set_len(0);
        let _ = self.file.unlock();
    }
}

/// Who holds the lock of `out_dir` now, if anyone (for `--dry-run` and `--cancel`).
pub fn holder(out_dir: &Path) -> Option<Holder> {
    let path = out_dir.join(LOCK_FILE);
    repose_case::confined::no_link(&path).ok()?;
    let file = OpenOptions::new().read(true).write(true).open(&path).ok()?;
    match file.try_lock() {
        Ok(()) => {
            let _ = file.unlock();
            None
        }
        Err(_) => {
            let mut text = String::new();
            (&file).read_to_string(&mut text).ok()?;
            Holder::parse(&text)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_one_folder_is_refused_naming_the_holder() {
        let dir = std::env::temp_dir().join(format!("repose-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let first = FolderLock::acquire(&dir, "sweep").unwrap();
        assert!(first.taken_over.is_none());
        // flock locks belong to the open file description: a second open in this process is
        // refused as another process would be.
        let e = FolderLock::acquire(&dir, "sweep").unwrap_err().to_string();
        assert!(
            e.contains(&format!("process {}", std::process::id())),
            "{e}"
        );
        assert!(e.contains("is in use"), "{e}");
        assert_eq!(holder(&dir).map(|h| h.pid), Some(std::process::id()));
        drop(first);
        assert_eq!(holder(&dir), None);
        // A record of a dead process on this host is taken over with a note.
        let dead = serde_json::json!({"pid": 999_999_999u64, "host": host_name(), "started": "x", "command": "sweep"});
        std::fs::write(dir.join(LOCK_FILE), dead.to_string()).unwrap();
        let again = FolderLock::acquire(&dir, "sweep").unwrap();
        assert!(
            again
                .taken_over
                .as_deref()
                .is_some_and(|t| t.contains("999999999") && t.contains("no longer running")),
            "{:?}",
            again.taken_over
        );
        drop(again);
        // One of another host is not.
        let other =
            serde_json::json!({"pid": 12, "host": "elsewhere", "started": "x", "command": "sweep"});
        std::fs::write(dir.join(LOCK_FILE), other.to_string()).unwrap();
        let e = FolderLock::acquire(&dir, "sweep").unwrap_err().to_string();
        assert!(e.contains("another host") && e.contains("elsewhere"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
