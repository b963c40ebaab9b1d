//! Output writers: ParaView (VTK XML) frames, the `states.csv` contract, STL geometry export and
//! `summary.json`.
//!
//! The writers take plain slices, so they do not depend on engine types. Every function returns
//! [`std::io::Result`]; none panics on bad input or I/O errors (mismatched slice lengths and other
//! malformed input give [`std::io::ErrorKind::InvalidInput`]).
//!
//! Files that are rewritten in place (collections, `summary.json`) and whole-file outputs (VTK
//! frames, STL) are written *atomically*: to `NAME.tmp` in the same folder first, then renamed over
//! `NAME`. A run interrupted at any point therefore leaves either the old or the new complete file,
//! never a truncated one. (This protects against the process being killed; it does not `fsync`, so
//! it does not promise durability across a power loss.)

pub mod states;
pub mod vtk;

pub use states::{Prefix, STATES_HEADER, StatesWriter};
pub use vtk::{
    Encoding, ParticleFrame, SeriesState, VtkSeries, WallMesh, write_particles, write_stl_ascii,
    write_surface, write_surface_with,
};

use std::ffi::OsString;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use repose_case::confined;

/// Buffer size of the writers: large enough that the kernel sees few, large writes.
pub(crate) const BUF_CAPACITY: usize = 1 << 16;

/// Writes `value` as pretty-printed JSON (plus a final newline) to `path`, atomically: a temporary
/// file `path.tmp` is written and then renamed over `path`.
pub fn write_json_atomic(path: impl AsRef<Path>, value: &serde_json::Value) -> io::Result<()> {
    write_atomic(path.as_ref(), |w| {
        serde_json::to_writer_pretty(&mut *w, value)?;
        w.write_all(b"\n")
    })
}

/// The temporary sibling of `path` used by [`write_atomic`]: `NAME.tmp` in the same folder.
pub(crate) fn tmp_path(path: &Path) -> io::Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| invalid_input(format!("output path {} has no file name", path.display())))?;
    let mut tmp_name = OsString::from(name);
    tmp_name.push(".tmp");
    Ok(path.with_file_name(tmp_name))
}

/// Writes a file atomically: `body` fills a buffered writer on `path.tmp`, which is then flushed
/// and renamed over `path`. On any error the temporary file is removed (best effort) and the error
/// returned; `path` is then left as it was. A symbolic link at `path.tmp` or `path` is refused
/// ([`repose_case::confined`]), not written through or replaced.
pub(crate) fn write_atomic<F>(path: &Path, body: F) -> io::Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    let tmp = tmp_path(path)?;
    let result = (|| {
        let mut w = BufWriter::with_capacity(BUF_CAPACITY, confined::create(&tmp)?);
        body(&mut w)?;
        let file = w.into_inner().map_err(io::IntoInnerError::into_error)?;
        drop(file);
        confined::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = confined::remove_file(&tmp);
    }
    result
}

/// An [`io::ErrorKind::InvalidInput`] error with a message.
pub(crate) fn invalid_input(msg: impl Into<String>) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg.into())
}

#[cfg(test)]
pub(crate) mod test_util {
    use std::path::PathBuf;

    /// A fresh, empty, per-test and per-process temporary folder.
    pub fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("repose-test-{}-{}", name, std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create test dir");
        dir
    }

    /// Names of the files in `dir` that end in `.tmp`.
    pub fn tmp_files(dir: &std::path::Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .expect("read dir")
            .map(|e| {
                e.expect("dir entry")
                    .file_name()
                    .to_string_lossy()
                    .into_owned()
            })
            .filter(|n| n.ends_with(".tmp"))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::{temp_dir, tmp_files};
    use super::*;
    use std::fs;

    #[test]
    fn json_atomic_round_trip_and_replace() {
        let dir = temp_dir("json");
        let path = dir.join("summary.json");
        let first = serde_json::json!({"steps": 10, "t_end": 0.1, "name": "a \"quoted\" case"});
        write_json_atomic(&path, &first).unwrap();
        let back: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(back, first);

        let second = serde_json::json!({"steps": 20, "values": [1.0, 2.5, -3e-9]});
        write_json_atomic(&path, &second).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.ends_with('\n'));
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, second);
        assert!(tmp_files(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn atomic_write_error_leaves_no_tmp_and_keeps_old_file() {
        let dir = temp_dir("atomic-err");
        let path = dir.join("x.txt");
        fs::write(&path, "old").unwrap();
        let err = write_atomic(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "boom");
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
        assert!(tmp_files(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_folder_is_an_error_not_a_panic() {
        let dir = temp_dir("json-missing");
        let path = dir.join("no/such/folder/summary.json");
        assert!(write_json_atomic(&path, &serde_json::json!({})).is_err());
        assert!(write_json_atomic("/", &serde_json::json!({})).is_err());
        fs::remove_dir_all(&dir).unwrap();
    }
}
