//! The `states.csv` contract: one row per particle (body, not sphere) per output time.
//!
//! ```text
//! t,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz
//! ```
//!
//! `t` is the time [s], `id` the particle id, `x y z` the body's centre of mass [m], `vx vy vz`
//! its velocity [m/s], `wx wy wz` its angular velocity [rad/s] and `qw qx qy qz` its orientation
//! as a unit quaternion (scalar first). Numbers use Rust's shortest round-trip decimal form
//! (plain `{}`: no exponent, so tiny or huge values can be long), which parses back to exactly the
//! same `f64` in Rust, Python, NumPy or pandas; non-finite values appear as `NaN`, `inf`, `-inf`.
//! Rows of one output time are contiguous and in the order given.
//!
//! The file is streamed through a buffer: call [`StatesWriter::flush`] at checkpoints and at the
//! end (dropping the writer flushes too, but ignores errors). A run killed mid-write can leave a
//! last line without its newline; readers should drop such a line.
//!
//! The writer keeps the SHA-256 of what it has written ([`StatesWriter::sha256`]), so that a
//! checkpoint can record the file as it was and a resume can tell whether it is still that file.

use std::fs::{self, File};
use std::io::{self, BufWriter, Read, Seek, Write};
use std::path::Path;

use glam::{DQuat, DVec3};
use sha2::{Digest, Sha256};

use super::{BUF_CAPACITY, invalid_input};
use repose_case::files::hex;

/// The exact header line of `states.csv` (without the newline).
pub const STATES_HEADER: &str = "t,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz";

/// Writes `states.csv`.
#[derive(Debug)]
pub struct StatesWriter {
    out: BufWriter<Hashed>,
    rows: u64,
}

/// The first bytes of a states file, checked against a checkpoint
/// ([`StatesWriter::check_prefix`]), to continue it with [`StatesWriter::resume`].
#[derive(Debug)]
pub struct Prefix {
    length: u64,
    hasher: Sha256,
}

/// A file with the SHA-256 of every byte written to it (from its start).
#[derive(Debug)]
struct Hashed {
    file: File,
    hasher: Sha256,
}

impl Write for Hashed {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.file.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl Hashed {
    fn new(file: File) -> Self {
        Hashed {
            file,
            hasher: Sha256::new(),
        }
    }
}

impl StatesWriter {
    /// Creates (or truncates) the file at `path` and writes the header line.
    pub fn create(path: impl AsRef<Path>) -> io::Result<Self> {
        let file = Hashed::new(repose_case::confined::create(path)?);
        let mut out = BufWriter::with_capacity(BUF_CAPACITY, file);
        writeln!(out, "{STATES_HEADER}")?;
        Ok(StatesWriter { out, rows: 0 })
    }

    /// Checks that the file at `path` begins with the `length` bytes whose SHA-256 was `sha256`
    /// (what [`flushed_length`](Self::flushed_length) and [`sha256`](Self::sha256) said at a
    /// checkpoint), changing nothing; the result continues the file with
    /// [`resume`](Self::resume).
    ///
    /// # Errors
    /// I/O errors; `InvalidData` when the file is shorter than `length` or its first `length`
    /// bytes are not those.
    pub fn check_prefix(path: impl AsRef<Path>, length: u64, sha256: &str) -> io::Result<Prefix> {
        let path = path.as_ref();
        // Only a regular file is read (a FIFO would block, a device never end), never through a
        // symbolic link.
        let meta = fs::symlink_metadata(path)?;
        if !meta.is_file() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                "it is not a regular file (a symbolic link, a folder, a FIFO or a device)",
            ));
        }
        let file = File::open(path)?;
        let actual = file.metadata()?.len();
        if actual < length {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("it has {actual} bytes, fewer than the {length} the checkpoint counted"),
            ));
        }
        let mut hasher = Sha256::new();
        let read = io::copy(&mut file.take(length), &mut hasher)?;
        if read != length || hex(&hasher.clone().finalize()) != sha256 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "its first {length} bytes are not those the checkpoint recorded (their \
                     SHA-256 differs): it was changed or replaced since"
                ),
            ));
        }
        Ok(Prefix { length, hasher })
    }

    /// Opens the file at `path` to continue it after the prefix [`check_prefix`](Self::check_prefix)
    /// found (`rows` rows): what follows it, rows written after that point by a run that was then
    /// interrupted, is cut off first.
    ///
    /// # Errors
    /// I/O errors; `InvalidData` when the file is now shorter than the prefix.
    pub fn resume(path: impl AsRef<Path>, prefix: Prefix, rows: u64) -> io::Result<Self> {
        let Prefix { length, hasher } = prefix;
        let mut file = repose_case::confined::open_write(path)?;
        let actual = file.metadata()?.len();
        if actual < length {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("it has {actual} bytes, fewer than the {length} the checkpoint counted"),
            ));
        }
        file.set_len(length)?;
        file.seek(io::SeekFrom::End(0))?;
        let out = BufWriter::with_capacity(BUF_CAPACITY, Hashed { file, hasher });
        Ok(StatesWriter { out, rows })
    }

    /// Flushes the rows and returns the length of the file, the header included [bytes].
    pub fn flushed_length(&mut self) -> io::Result<u64> {
        self.out.flush()?;
        self.out.get_mut().file.stream_position()
    }

    /// The SHA-256 (lower-case hex) of the bytes flushed to the file so far: after
    /// [`flushed_length`](Self::flushed_length), of the file's first that many bytes.
    pub fn sha256(&self) -> String {
        hex(&self.out.get_ref().hasher.clone().finalize())
    }

    /// Appends one row per particle at time `t`. All slices must have the same length
    /// (`InvalidInput` otherwise, with nothing written).
    pub fn write(
        &mut self,
        t: f64,
        ids: &[u32],
        positions: &[DVec3],
        velocities: &[DVec3],
        angular_velocities: &[DVec3],
        orientations: &[DQuat],
    ) -> io::Result<()> {
        let n = ids.len();
        let lens = [
            ("positions", positions.len()),
            ("velocities", velocities.len()),
            ("angular_velocities", angular_velocities.len()),
            ("orientations", orientations.len()),
        ];
        for (name, len) in lens {
            if len != n {
                return Err(invalid_input(format!(
                    "states: {name} has {len} entries, ids has {n}"
                )));
            }
        }
        let w = &mut self.out;
        for i in 0..n {
            let (p, v, o, q) = (
                positions[i],
                velocities[i],
                angular_velocities[i],
                orientations[i],
            );
            writeln!(
                w,
                "{t},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                ids[i], p.x, p.y, p.z, v.x, v.y, v.z, o.x, o.y, o.z, q.w, q.x, q.y, q.z
            )?;
        }
        self.rows += n as u64;
        Ok(())
    }

    /// Number of data rows written so far (the header not counted).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flushes buffered rows to the file.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::test_util::temp_dir;

    /// Values whose decimal forms are awkward: the round trip must still be bit-exact.
    const TRICKY: [f64; 12] = [
        0.1 + 0.2,
        1.0 / 3.0,
        -0.0,
        5e-324,
        2.2250738585072014e-308,
        1e-300,
        f64::MAX,
        f64::MIN_POSITIVE,
        -123456.789e10,
        std::f64::consts::PI,
        9007199254740993.0,
        1e21,
    ];

    fn tricky(i: usize) -> f64 {
        TRICKY[i % TRICKY.len()]
    }

    #[test]
    fn header_and_bit_exact_round_trip() {
        let dir = temp_dir("states");
        let path = dir.join("states.csv");
        let mut w = StatesWriter::create(&path).unwrap();
        let times = [0.0, 0.1 + 0.2, 1e-7 * 3.0];
        let n = 4;
        let mut expected: Vec<Vec<f64>> = Vec::new();
        for (k, &t) in times.iter().enumerate() {
            let ids: Vec<u32> = (0..n as u32).map(|i| i * 1000 + u32::MAX / 2).collect();
            let v3 = |o: usize| -> Vec<DVec3> {
                (0..n)
                    .map(|i| {
                        let j = i + k + o;
                        DVec3::new(tricky(j), -tricky(j + 1), tricky(j + 2))
                    })
                    .collect()
            };
            let (p, v, om) = (v3(0), v3(3), v3(6));
            let q: Vec<DQuat> = (0..n)
                .map(|i| {
                    let axis = DVec3::new(1.0, 2.0, tricky(i + k) % 5.0 + 0.5).normalize();
                    DQuat::from_axis_angle(axis, 0.7 * i as f64 + 0.1)
                })
                .collect();
            w.write(t, &ids, &p, &v, &om, &q).unwrap();
            for i in 0..n {
                let mut row = vec![t, ids[i] as f64];
                row.extend(p[i].to_array());
                row.extend(v[i].to_array());
                row.extend(om[i].to_array());
                row.extend([q[i].w, q[i].x, q[i].y, q[i].z]);
                expected.push(row);
            }
        }
        assert_eq!(w.rows(), (n * times.len()) as u64);
        w.flush().unwrap();
        drop(w);

        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(STATES_HEADER));
        assert!(text.starts_with("t,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz\n"));
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), expected.len());
        for (line, want) in rows.iter().zip(&expected) {
            let fields: Vec<&str> = line.split(',').collect();
            assert_eq!(fields.len(), 15, "{line}");
            assert!(
                !line.contains('e') && !line.contains('E'),
                "no exponent: {line}"
            );
            let id: u32 = fields[1].parse().unwrap();
            assert_eq!(id as f64, want[1]);
            for (k, (f, w)) in fields.iter().zip(want).enumerate() {
                if k == 1 {
                    continue;
                }
                let got: f64 = f.parse().unwrap();
                assert_eq!(got.to_bits(), w.to_bits(), "column {k}: {f} vs {w}");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A resume continues the file and its hash from the checked prefix; a prefix with another
    /// byte, or a file cut short, is refused and left as it was.
    #[test]
    fn a_resume_checks_the_prefix_and_continues_its_hash() {
        let dir = temp_dir("states-resume");
        let path = dir.join("states.csv");
        let one = [DVec3::ONE];
        let row = |w: &mut StatesWriter, t: f64| {
            w.write(t, &[7], &one, &one, &one, &[DQuat::IDENTITY])
                .unwrap()
        };
        let mut w = StatesWriter::create(&path).unwrap();
        row(&mut w, 0.0);
        let length = w.flushed_length().unwrap();
        let sha = w.sha256();
        assert_eq!(sha, hex(&Sha256::digest(fs::read(&path).unwrap())));
        row(&mut w, 1.0);
        w.flush().unwrap();
        drop(w);
        let whole = fs::read(&path).unwrap();

        let prefix = StatesWriter::check_prefix(&path, length, &sha).unwrap();
        let mut w = StatesWriter::resume(&path, prefix, 1).unwrap();
        assert_eq!(fs::metadata(&path).unwrap().len(), length);
        row(&mut w, 1.0);
        let end = w.flushed_length().unwrap();
        assert_eq!(fs::read(&path).unwrap(), whole);
        assert_eq!(w.sha256(), hex(&Sha256::digest(&whole)));
        assert_eq!((end, w.rows()), (whole.len() as u64, 2));
        drop(w);

        let mut changed = whole.clone();
        changed[3] ^= 1;
        fs::write(&path, &changed).unwrap();
        let e = StatesWriter::check_prefix(&path, length, &sha).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData, "{e}");
        assert!(e.to_string().contains("SHA-256 differs"), "{e}");
        fs::write(&path, &whole[..length as usize - 1]).unwrap();
        let e = StatesWriter::check_prefix(&path, length, &sha).unwrap_err();
        assert!(e.to_string().contains("fewer than"), "{e}");
        assert_eq!(fs::read(&path).unwrap(), &whole[..length as usize - 1]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn mismatched_lengths_write_nothing() {
        let dir = temp_dir("states-mismatch");
        let path = dir.join("states.csv");
        let mut w = StatesWriter::create(&path).unwrap();
        let one = [DVec3::ONE];
        let err = w
            .write(0.0, &[1, 2], &one, &one, &one, &[DQuat::IDENTITY])
            .unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        w.write(0.0, &[], &[], &[], &[], &[]).unwrap();
        assert_eq!(w.rows(), 0);
        w.flush().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, format!("{STATES_HEADER}\n"));
        assert!(StatesWriter::create(dir.join("missing/states.csv")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
