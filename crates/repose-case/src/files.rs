//! Reading the files a case names, with a cap on their size.
//!
//! Every file repose reads is read whole into memory, so each kind has a cap: a file beyond it is
//! refused before it is read (its length, for a regular file) or as soon as the cap is passed (a
//! pipe or a device such as `/dev/zero` reports no length, so at most the cap plus one byte is
//! read, through `Read::take`). The caps are far above any real input and far below the memory
//! of a machine that could run it:
//!
//! | file | cap | why |
//! |---|---|---|
//! | case file | 16 MiB | the largest shipped case is a few kB; 16 MiB holds ~100 000 explicit `[[particles]]`, beyond which a particle file is the way |
//! | STL mesh | 256 MiB | 5.4 million binary triangles (50 bytes each), ~1 million ASCII; DEM wall meshes have thousands |
//! | particle CSV | 512 MiB | ~3.7 million rows at the 143 bytes a row of `bench/column-10k.csv` (more with shorter numbers), beyond what a workstation steps in a day |

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Largest case file read [bytes].
pub const MAX_CASE_FILE_BYTES: u64 = 16 << 20;
/// Largest STL mesh file read [bytes].
pub const MAX_MESH_FILE_BYTES: u64 = 256 << 20;
/// Largest particle CSV file read [bytes].
pub const MAX_PARTICLE_FILE_BYTES: u64 = 512 << 20;

/// Why a file could not be read whole.
#[derive(Debug, thiserror::Error)]
pub enum CappedReadError {
    /// The operating system refused (not found, permission, a folder).
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The file is longer than the cap.
    #[error("it is larger than the {} limit for {what}", bytes(*.cap))]
    TooLarge {
        /// The cap [bytes].
        cap: u64,
        /// What kind of file, for the message ("a case file").
        what: &'static str,
    },
}

impl CappedReadError {
    /// Whether the file is beyond its cap (rather than unreadable).
    pub fn is_too_large(&self) -> bool {
        matches!(self, Self::TooLarge { .. })
    }
}

/// A byte count in words: `16 MiB`, `1 GiB`, `300 bytes`.
pub fn bytes(n: u64) -> String {
    const KIB: u64 = 1 << 10;
    match n {
        n if n >= 1 << 30 && n % (1 << 30) == 0 => format!("{} GiB", n >> 30),
        n if n >= 1 << 20 && n % (1 << 20) == 0 => format!("{} MiB", n >> 20),
        n if n >= KIB && n % KIB == 0 => format!("{} KiB", n >> 10),
        n => format!("{n} bytes"),
    }
}

/// Reads the file at `path` whole, refusing it if it holds more than `cap` bytes; `what` names
/// the kind of file in the message ("a case file").
///
/// # Errors
/// [`CappedReadError::Io`] when it cannot be read, [`CappedReadError::TooLarge`] beyond the cap.
pub fn read_capped(path: &Path, cap: u64, what: &'static str) -> Result<Vec<u8>, CappedReadError> {
    let file = File::open(path)?;
    let meta = file.metadata()?;
    if meta.is_dir() {
        // Reading a folder fails on every system, with a message that says so.
        return Err(std::io::Error::other("it is a folder, not a file").into());
    }
    if meta.is_file() && meta.len() > cap {
        return Err(CappedReadError::TooLarge { cap, what });
    }
    // A regular file's length is known: read exactly that; a stream has none, so grow as it comes.
    let expected = if meta.is_file() { meta.len() } else { 0 };
    let mut buffer = Vec::with_capacity(usize::try_from(expected).unwrap_or(0));
    file.take(cap.saturating_add(1)).read_to_end(&mut buffer)?;
    if buffer.len() as u64 > cap {
        return Err(CappedReadError::TooLarge { cap, what });
    }
    Ok(buffer)
}

/// What a file held when it was read: its length and its SHA-256, to tell later whether it
/// changed (a resumed run or study refuses a mesh or particle file that did).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// Length [bytes].
    pub bytes: u64,
    /// SHA-256 of the content, in lower-case hex.
    pub sha256: String,
}

impl Fingerprint {
    /// The fingerprint of `content`.
    pub fn of(content: &[u8]) -> Self {
        Self {
            bytes: content.len() as u64,
            sha256: hex(&Sha256::digest(content)),
        }
    }

    /// The fingerprint of the file at `path` as it is now, read through `cap` as [`read_capped`]
    /// reads it, but streamed (not held in memory).
    ///
    /// # Errors
    /// As [`read_capped`].
    pub fn of_file(path: &Path, cap: u64) -> Result<Self, CappedReadError> {
        let file = File::open(path)?;
        if file.metadata()?.is_dir() {
            return Err(std::io::Error::other("it is a folder, not a file").into());
        }
        let mut hasher = Sha256::new();
        let mut reader = file.take(cap.saturating_add(1));
        let mut buffer = vec![0u8; 1 << 16];
        let mut bytes = 0u64;
        loop {
            let n = match reader.read(&mut buffer) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e.into()),
            };
            hasher.update(&buffer[..n]);
            bytes += n as u64;
        }
        if bytes > cap {
            return Err(CappedReadError::TooLarge {
                cap,
                what: "an input file",
            });
        }
        Ok(Self {
            bytes,
            sha256: hex(&hasher.finalize()),
        })
    }
}

/// Bytes as lower-case hex.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A file a case reads besides the case file itself (an STL mesh, a particle file).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputFile {
    /// The first case-file key that names it (`walls[0].mesh.file`).
    pub key: String,
    /// The path it was read from (the case folder joined with the path as written).
    pub path: PathBuf,
    /// What it held when the case was read.
    pub fingerprint: Fingerprint,
}

/// The largest input file a case reads [bytes]: the largest of the caps of its kinds.
pub const MAX_INPUT_FILE_BYTES: u64 = if MAX_MESH_FILE_BYTES > MAX_PARTICLE_FILE_BYTES {
    MAX_MESH_FILE_BYTES
} else {
    MAX_PARTICLE_FILE_BYTES
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stream_without_end_stops_at_the_cap() {
        // /dev/zero never ends: before the cap it was read until memory ran out.
        let zero = Path::new("/dev/zero");
        if !zero.exists() {
            return;
        }
        let e = read_capped(zero, 4096, "a test file").unwrap_err();
        assert!(e.is_too_large(), "{e}");
        assert_eq!(
            e.to_string(),
            "it is larger than the 4 KiB limit for a test file"
        );
    }

    #[test]
    fn files_up_to_the_cap_read_and_longer_ones_are_refused() {
        let dir = std::env::temp_dir().join(format!("repose-capped-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("ten.txt");
        std::fs::write(&path, b"0123456789").unwrap();
        assert_eq!(read_capped(&path, 10, "x").unwrap(), b"0123456789");
        assert!(read_capped(&path, 9, "x").unwrap_err().is_too_large());
        let folder = read_capped(&dir, 100, "x").unwrap_err();
        assert!(!folder.is_too_large(), "{folder}");
        let missing = read_capped(&dir.join("missing"), 100, "x").unwrap_err();
        assert!(
            matches!(&missing, CappedReadError::Io(e) if e.kind() == std::io::ErrorKind::NotFound)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_fingerprint_is_the_length_and_the_sha256() {
        // The SHA-256 of "abc" (FIPS 180-2, appendix B.1).
        let abc = Fingerprint::of(b"abc");
        assert_eq!(abc.bytes, 3);
        assert_eq!(
            abc.sha256,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        let dir = std::env::temp_dir().join(format!("repose-fingerprint-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("abc.txt");
        std::fs::write(&path, b"abc").unwrap();
        assert_eq!(Fingerprint::of_file(&path, 3).unwrap(), abc);
        assert!(Fingerprint::of_file(&path, 2).unwrap_err().is_too_large());
        assert!(Fingerprint::of_file(&dir, 100).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn byte_counts_read_in_words() {
        assert_eq!(bytes(MAX_CASE_FILE_BYTES), "16 MiB");
        assert_eq!(bytes(MAX_MESH_FILE_BYTES), "256 MiB");
        assert_eq!(bytes(MAX_PARTICLE_FILE_BYTES), "512 MiB");
        assert_eq!(bytes(1 << 30), "1 GiB");
        assert_eq!(bytes(300), "300 bytes");
    }
}
