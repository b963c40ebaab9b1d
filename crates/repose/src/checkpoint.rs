//! Checkpoints: the whole state of a run in one file, to continue it later with
//! `repose run --resume` and the same bits as a run that was never stopped.
//!
//! Format version 3 (docs/case-file.md, "Checkpoints"; version 1 had no resting columns, version
//! 2 no fingerprints of the inputs and the outputs), all integers little-endian:
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `REPOSECK` |
//! | 4 | format version (u32) |
//! | 8 + n | header: length (u64), then JSON: build, resolved case, the fingerprints of the files it read, time, step, the run's own state (with where its outputs stood) |
//! | 8 + m | engine state: length (u64), then the fields of [`repose_dem::state`] in their order |
//! | 4 | CRC-32 (IEEE) of everything before it |
//!
//! The engine state is the engine's own walk over its state ([`Simulation::visit_state`]),
//! written here as raw little-endian bytes: each plain value as its bytes, each vector as its
//! length and capacity (u64 each) and its entries' bytes, a random generator as a length-prefixed
//! JSON text of its state. The engine has no file formats, so the encoder lives here;
//! it is hand-written because it is twenty lines over `bytemuck`, and a serde format would need
//! serde derives across the engine's hot-loop types.
//!
//! Files are `DIR/checkpoints/step-NNNNNNNNNNNN.ckpt`, written to a temporary name and renamed
//! into place (so a killed writer leaves no partial checkpoint under a real name); the newest two
//! are kept. [`newest_valid`] skips a file whose checksum or structure does not verify, so a
//! truncated or damaged newest checkpoint falls back to the previous one. Only a regular file is
//! read as a checkpoint (a pipe, a device or a symbolic link under a checkpoint's name is
//! skipped without being opened for reading), and no more of it than [`max_bytes`].

use std::collections::BTreeMap;
use std::fs;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use bytemuck::Pod;
use rand_pcg::Pcg64;
use repose_case::confined;
use repose_case::files::{Fingerprint, bytes as byte_words};
use repose_dem::state::{StateError, StateVisitor};
use repose_dem::stepper::Simulation;
use serde::{Deserialize, Serialize};

/// The first bytes of every checkpoint.
pub const MAGIC: &[u8; 8] = b"REPOSECK";

/// The version of the format; a checkpoint of another version is not read.
pub const FORMAT_VERSION: u32 = 3;

/// The folder of the checkpoints inside a run's output folder.
pub const FOLDER: &str = "checkpoints";

/// Checkpoints kept; older ones are deleted after a new one is in place.
pub const KEEP: usize = 2;

/// The JSON header of a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Header {
    /// The build that wrote it ([`crate::VERSION`]).
    pub build: String,
    /// The resolved case it belongs to (`case.resolved.toml`).
    pub case: String,
    /// What each file the case read held (meshes, particle files: `Case::inputs`), by its path
    /// as written in the case.
    pub inputs: BTreeMap<String, Fingerprint>,
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// The run's own state (outputs, schedules, accumulators, experiment phase), as the run
    /// writes it.
    pub run: serde_json::Value,
}

/// A checkpoint read back and verified.
pub struct Checkpoint {
    pub header: Header,
    /// The engine state, for [`Checkpoint::restore`].
    engine: Vec<u8>,
}

/// The most a restored column may hold beyond 64 times its length [bytes].
const MAX_RESERVED_BYTES: u64 = 1 << 30;

/// Writes `value`'s bytes into a buffer (the writing half of the walk).
struct Encoder {
    out: Vec<u8>,
}

impl StateVisitor for Encoder {
    fn scalar<T: Pod>(&mut self, value: &mut T) {
        self.out.extend_from_slice(bytemuck::bytes_of(value));
    }
    fn column<T: Pod>(&mut self, column: &mut Vec<T>) {
        self.out
            .extend_from_slice(&(column.len() as u64).to_le_bytes());
        self.out
            .extend_from_slice(&(column.capacity() as u64).to_le_bytes());
        self.out
            .extend_from_slice(bytemuck::cast_slice(column.as_slice()));
    }
    fn generator(&mut self, generator: &mut Pcg64) {
        // serde_json writes the 128-bit state and increment as exact integers.
        let text = serde_json::to_vec(generator).unwrap_or_default();
        self.out
            .extend_from_slice(&(text.len() as u64).to_le_bytes());
        self.out.extend_from_slice(&text);
    }
    fn restoring(&self) -> bool {
        false
    }
}

/// Reads values back (the reading half); the first problem is kept and later reads give zeros.
struct Decoder<'a> {
    bytes: &'a [u8],
    error: Option<String>,
}

impl Decoder<'_> {
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        if self.error.is_some() {
            return None;
        }
        if n > self.bytes.len() {
            self.error = Some(format!("it ends {} bytes early", n - self.bytes.len()));
            return None;
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Some(head)
    }
    fn u64(&mut self) -> Option<u64> {
        self.take(8)
            .map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    }
}

impl StateVisitor for Decoder<'_> {
    fn scalar<T: Pod>(&mut self, value: &mut T) {
        if let Some(b) = self.take(size_of::<T>()) {
            *value = bytemuck::pod_read_unaligned(b);
        }
    }
    fn column<T: Pod>(&mut self, column: &mut Vec<T>) {
        let (Some(len), Some(capacity)) = (self.u64(), self.u64()) else {
            return;
        };
        let size = size_of::<T>() as u64;
        // Lengths are checked against the bytes left before anything is allocated.
        if capacity < len || len.saturating_mul(size) > self.bytes.len() as u64 {
            self.error = Some(format!(
                "a column of {len} entries (capacity {capacity}) does not fit in the file"
            ));
            return;
        }
        // A capacity far beyond both the length and what a run reserves ahead (a factory's
        // bodies still to come) is what a damaged file would say: refuse it rather than
        // allocate it.
        let limit = len
            .saturating_mul(size)
            .saturating_mul(64)
            .max(MAX_RESERVED_BYTES);
        if capacity.saturating_mul(size) > limit {
            self.error = Some(format!(
                "a column of {len} entries claims a capacity of {capacity}"
            ));
            return;
        }
        let Some(b) = self.take((len * size) as usize) else {
            return;
        };
        let mut restored = Vec::new();
        if restored.try_reserve_exact(capacity as usize).is_err() {
            self.error = Some(format!("no memory for a column of capacity {capacity}"));
            return;
        }
        restored.extend(
            b.chunks_exact(size as usize)
                .map(bytemuck::pod_read_unaligned::<T>),
        );
        *column = restored;
    }
    fn generator(&mut self, generator: &mut Pcg64) {
        let Some(len) = self.u64() else { return };
        let Some(b) = self.take(len.min(usize::MAX as u64) as usize) else {
            return;
        };
        match serde_json::from_slice(b) {
            Ok(g) => *generator = g,
            Err(e) => self.error = Some(format!("a random generator's state: {e}")),
        }
    }
    fn restoring(&self) -> bool {
        true
    }
}

/// The file name of the checkpoint at `step`.
pub fn file_name(step: u64) -> String {
    format!("step-{step:012}.ckpt")
}

/// The step in a checkpoint's file name, if it is one.
fn step_of(name: &str) -> Option<u64> {
    name.strip_prefix("step-")?
        .strip_suffix(".ckpt")?
        .parse()
        .ok()
}

/// The checkpoint files in `dir` (a run's output folder, or its `checkpoints` folder), newest
/// first.
pub fn list(dir: &Path) -> Vec<PathBuf> {
    let folder = if dir.join(FOLDER).is_dir() {
        dir.join(FOLDER)
    } else {
        dir.to_path_buf()
    };
    let mut found: Vec<(u64, PathBuf)> = fs::read_dir(&folder)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name();
            step_of(name.to_str()?).map(|s| (s, e.path()))
        })
        .collect();
    found.sort_by_key(|f| std::cmp::Reverse(f.0));
    found.into_iter().map(|f| f.1).collect()
}

/// The newest checkpoint in `dir` (a run's output folder, or its `checkpoints` folder) whose
/// checksum and structure verify; `None` when there is none.
pub fn newest_valid(dir: &Path) -> Option<PathBuf> {
    list(dir).into_iter().find(|p| read(p).is_ok())
}

/// Writes a checkpoint of `sim` with `header` into `out_dir/checkpoints`, atomically (a
/// temporary file, synced, renamed into place), and deletes all but the newest [`KEEP`].
/// Returns its path.
pub fn write(out_dir: &Path, header: &Header, sim: &mut Simulation) -> std::io::Result<PathBuf> {
    let folder = out_dir.join(FOLDER);
    confined::create_dir(&folder)?;
    let json = serde_json::to_vec(header).map_err(std::io::Error::other)?;
    let mut enc = Encoder { out: Vec::new() };
    // The writing half never fails: only a reader's result is checked.
    let _ = sim.visit_state(&mut enc);
    let mut bytes = Vec::with_capacity(enc.out.len() + json.len() + 40);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&json);
    bytes.extend_from_slice(&(enc.out.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&enc.out);
    let crc = crc32fast::hash(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());

    let path = folder.join(file_name(header.step));
    let tmp = folder.join(format!(".tmp-{}", file_name(header.step)));
    let result = (|| {
        let mut f = confined::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        confined::rename(&tmp, &path)
    })();
    if result.is_err() {
        let _ = confined::remove_file(&tmp);
    }
    result?;
    for old in list(&folder).into_iter().skip(KEEP) {
        let _ = confined::remove_file(old);
    }
    Ok(path)
}

/// The most of a file read as a checkpoint [bytes]: the memory available to the process
/// ([`repose_case::memory::available`]: a checkpoint holds the engine's state, which had to fit
/// in it, and is read whole), or [`repose_case::memory::FALLBACK_LIMIT_BYTES`] where that cannot
/// be read.
pub fn max_bytes() -> u64 {
    repose_case::memory::available().map_or(repose_case::memory::FALLBACK_LIMIT_BYTES, |a| a.bytes)
}

/// The bytes of the file at `path` if it is a regular file of at most `cap` bytes: a symbolic
/// link, a pipe or a device is refused before it is opened for reading, and the file is opened
/// without following links and without waiting for a writer, and checked again once open.
fn read_regular(path: &Path, cap: u64) -> Result<Vec<u8>, String> {
    use std::os::unix::fs::OpenOptionsExt;
    let meta = fs::symlink_metadata(path).map_err(|e| format!("cannot read it: {e}"))?;
    let kind = |t: fs::FileType| {
        use std::os::unix::fs::FileTypeExt;
        if t.is_symlink() {
            "a symbolic link"
        } else if t.is_dir() {
            "a folder"
        } else if t.is_fifo() {
            "a named pipe"
        } else if t.is_char_device() || t.is_block_device() {
            "a device"
        } else if t.is_socket() {
            "a socket"
        } else {
            "not a regular file"
        }
    };
    let not_regular = |t: fs::FileType| {
        format!(
            "it is {}, not a regular file as repose writes checkpoints",
            kind(t)
        )
    };
    if !meta.file_type().is_file() {
        return Err(not_regular(meta.file_type()));
    }
    let file = fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| format!("cannot read it: {e}"))?;
    let meta = file
        .metadata()
        .map_err(|e| format!("cannot read it: {e}"))?;
    if !meta.file_type().is_file() {
        return Err(not_regular(meta.file_type()));
    }
    let too_large = || {
        format!(
            "it is larger than the {} a checkpoint may have here (the memory available)",
            byte_words(cap)
        )
    };
    if meta.len() > cap {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(usize::try_from(meta.len()).unwrap_or(usize::MAX))
        .map_err(|_| too_large())?;
    file.take(cap.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read it: {e}"))?;
    if bytes.len() as u64 > cap {
        return Err(too_large());
    }
    Ok(bytes)
}

/// Reads and verifies the checkpoint at `path`: a regular file of at most [`max_bytes`], magic,
/// version, checksum, header.
///
/// # Errors
/// A sentence on what is wrong with the file.
pub fn read(path: &Path) -> Result<Checkpoint, String> {
    let bytes = read_regular(path, max_bytes())?;
    if bytes.len() < 8 + 4 + 8 + 8 + 4 || &bytes[..8] != MAGIC {
        return Err("it is not a repose checkpoint (or it is truncated)".into());
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    let crc = u32::from_le_bytes(crc.try_into().unwrap_or([0; 4]));
    if crc32fast::hash(body) != crc {
        return Err("its checksum does not match: it is truncated or damaged".into());
    }
    let version = u32::from_le_bytes(body[8..12].try_into().unwrap_or([0; 4]));
    if version != FORMAT_VERSION {
        return Err(format!(
            "it has format version {version}; this build reads version {FORMAT_VERSION}"
        ));
    }
    let mut d = Decoder {
        bytes: &body[12..],
        error: None,
    };
    let header = d.u64().and_then(|n| {
        d.take(n.min(usize::MAX as u64) as usize)
            .map(<[u8]>::to_vec)
    });
    let engine = d.u64().and_then(|n| {
        d.take(n.min(usize::MAX as u64) as usize)
            .map(<[u8]>::to_vec)
    });
    let (Some(header), Some(engine)) = (header, engine) else {
        return Err(format!(
            "its layout is broken: {}",
            d.error.unwrap_or_default()
        ));
    };
    let header: Header =
        serde_json::from_slice(&header).map_err(|e| format!("its header is broken: {e}"))?;
    Ok(Checkpoint { header, engine })
}

impl Checkpoint {
    /// Restores the engine state into `sim`, built from the same case.
    ///
    /// # Errors
    /// What does not fit, in a sentence.
    pub fn restore(&self, sim: &mut Simulation) -> Result<(), String> {
        let mut d = Decoder {
            bytes: &self.engine,
            error: None,
        };
        let checked = sim.visit_state(&mut d);
        if let Some(e) = d.error {
            return Err(format!("its engine state is broken: {e}"));
        }
        checked.map_err(|StateError(e)| format!("its engine state does not fit the case: {e}"))?;
        if !d.bytes.is_empty() {
            return Err(format!(
                "its engine state has {} bytes more than this build reads",
                d.bytes.len()
            ));
        }
        Ok(())
    }
}
