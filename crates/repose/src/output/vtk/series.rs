//! A time series of VTK frames in one folder, indexed by `.pvd` collections.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;

use super::encode::Escaped;
use super::{Encoding, ParticleFrame, check_time, check_triangles};
use super::{write_particles, write_surface_with};
use crate::output::{invalid_input, write_atomic};

/// One wall surface for [`VtkSeries::write_walls`]: `(name, vertices, triangles)`.
pub type WallMesh<'a> = (&'a str, &'a [DVec3], &'a [[u32; 3]]);

/// File name of the wall collection inside the series folder.
pub const WALLS_PVD: &str = "walls.pvd";

/// A folder of VTK frames with two ParaView collections:
///
/// * `{prefix}.pvd` lists the particle frames `{prefix}_{index:06}.vtu`;
/// * `walls.pvd` lists, per [`write_walls`](Self::write_walls) call, a multiblock file
///   `walls_{call:06}.vtm` whose blocks are that call's walls, one
///   `wall_{name}_{call:06}.vtp` each.
///
/// **Open both `.pvd` files in ParaView** (they are separate readers sharing the animation time).
/// Both collections are rewritten atomically after every frame, so an interrupted run leaves valid
/// indices of the complete frames written so far; they are also written (empty) by
/// [`create`](Self::create), which replaces indices left by an earlier run in the same folder
/// (frame files of that run are overwritten as the new run reaches them, never deleted).
///
/// Walls are a time series too, because walls move or get removed. Block *k* of every `.vtm` is
/// the wall with `wall_id` *k* (ids are given to names in order of first appearance); a wall
/// missing from a call is an empty block from then on, so it disappears in ParaView. ParaView
/// shows, for an animation time, the first wall set written *at or after* that time (and the last
/// set past the end), so call `write_walls` at the same times as
/// [`write_particles`](Self::write_particles) whenever walls move or change; for walls that never
/// change, one call at the start suffices.
///
/// Times must increase strictly within each of the two series.
#[derive(Debug)]
pub struct VtkSeries {
    dir: PathBuf,
    prefix: String,
    encoding: Encoding,
    frames: Vec<Entry>,
    wall_sets: Vec<Entry>,
    /// Known walls; the index is the `wall_id`.
    walls: Vec<WallName>,
}

/// What a [`VtkSeries`] has written: its particle frames and wall sets as `(time [s], file)`,
/// and its walls as `(name, file stem)` in `wall_id` order.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeriesState {
    pub frames: Vec<(f64, String)>,
    pub wall_sets: Vec<(f64, String)>,
    pub walls: Vec<(String, String)>,
}

/// One `<DataSet>` of a collection.
#[derive(Debug)]
struct Entry {
    time: f64,
    file: String,
}

#[derive(Debug)]
struct WallName {
    name: String,
    /// The name made safe and unique for file names.
    stem: String,
}

impl VtkSeries {
    /// Creates the folder (with parents) if needed and writes empty collections `{prefix}.pvd`
    /// and `walls.pvd`. Uses binary encoding; see [`with_encoding`](Self::with_encoding).
    ///
    /// `prefix` must be non-empty, made of ASCII letters, digits, `_`, `-` and `.`, and must not
    /// be `walls` (that collection name is taken).
    pub fn create(dir: impl AsRef<Path>, prefix: &str) -> io::Result<Self> {
        let ok = |c: char| c.is_ascii_alphanumeric() || "_-.".contains(c);
        if prefix.is_empty() || !prefix.chars().all(ok) {
            return Err(invalid_input(format!(
                "VTK series prefix {prefix:?} must be non-empty ASCII letters, digits, _ - ."
            )));
        }
        if format!("{prefix}.pvd") == WALLS_PVD {
            return Err(invalid_input("VTK series prefix \"walls\" is reserved"));
        }
        let dir = dir.as_ref().to_path_buf();
        repose_case::confined::create_dir(&dir)?;
        let series = VtkSeries {
            dir,
            prefix: prefix.to_owned(),
            encoding: Encoding::Binary,
            frames: Vec::new(),
            wall_sets: Vec::new(),
            walls: Vec::new(),
        };
        write_collection(&series.pvd_path(), &series.frames)?;
        write_collection(&series.walls_pvd_path(), &series.wall_sets)?;
        Ok(series)
    }

    /// What the series has written so far: enough to [`resume`](Self::resume) it.
    pub fn state(&self) -> SeriesState {
        let entries = |e: &[Entry]| e.iter().map(|e| (e.time, e.file.clone())).collect();
        SeriesState {
            frames: entries(&self.frames),
            wall_sets: entries(&self.wall_sets),
            walls: self
                .walls
                .iter()
                .map(|w| (w.name.clone(), w.stem.clone()))
                .collect(),
        }
    }

    /// Continues the series in `dir` from `state` (what [`state`](Self::state) returned then):
    /// both collections are rewritten to list exactly its frames, so frames written after that
    /// point are dropped from them (their files are overwritten as the series reaches them
    /// again). Binary encoding.
    pub fn resume(dir: impl AsRef<Path>, prefix: &str, state: &SeriesState) -> io::Result<Self> {
        let mut series = Self::create(dir, prefix)?;
        let entries = |e: &[(f64, String)]| -> Vec<Entry> {
            e.iter()
                .map(|(time, file)| Entry {
                    time: *time,
                    file: file.clone(),
                })
                .collect()
        };
        series.frames = entries(&state.frames);
        series.wall_sets = entries(&state.wall_sets);
        series.walls = state
            .walls
            .iter()
            .map(|(name, stem)| WallName {
                name: name.clone(),
                stem: stem.clone(),
            })
            .collect();
        write_collection(&series.pvd_path(), &series.frames)?;
        write_collection(&series.walls_pvd_path(), &series.wall_sets)?;
        Ok(series)
    }

    /// Sets the encoding of the frames written from now on.
    pub fn with_encoding(mut self, encoding: Encoding) -> Self {
        self.encoding = encoding;
        self
    }

    /// The series folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Path of the particle collection `{prefix}.pvd`.
    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.prefix))
    }

    /// Path of the wall collection `walls.pvd`.
    pub fn walls_pvd_path(&self) -> PathBuf {
        self.dir.join(WALLS_PVD)
    }

    /// Number of particle frames written so far.
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// The `wall_id` given to a wall name, if the name has been written.
    pub fn wall_id(&self, name: &str) -> Option<u32> {
        self.walls
            .iter()
            .position(|w| w.name == name)
            .map(|i| i as u32)
    }

    /// Writes the next particle frame `{prefix}_{index:06}.vtu` and rewrites `{prefix}.pvd`;
    /// returns the path of the frame file. The frame's time must exceed the previous frame's.
    pub fn write_particles(&mut self, frame: &ParticleFrame) -> io::Result<PathBuf> {
        check_next_time(&self.frames, frame.time)?;
        let file = format!("{}_{:06}.vtu", self.prefix, self.frames.len());
        let path = self.dir.join(&file);
        write_particles(&path, frame, self.encoding)?;
        self.frames.push(Entry {
            time: frame.time,
            file,
        });
        write_collection(&self.pvd_path(), &self.frames)?;
        Ok(path)
    }

    /// Writes the wall set at `time`: one `.vtp` per wall, a `.vtm` grouping them by `wall_id`,
    /// and rewrites `walls.pvd`; returns the path of the `.vtm`. Names must be distinct within a
    /// call; a known name keeps its `wall_id`. Everything is validated before anything is written.
    pub fn write_walls(&mut self, time: f64, walls: &[WallMesh]) -> io::Result<PathBuf> {
        check_next_time(&self.wall_sets, time)?;
        for (i, (name, vertices, triangles)) in walls.iter().enumerate() {
            if walls[..i].iter().any(|w| w.0 == *name) {
                return Err(invalid_input(format!("wall name {name:?} given twice")));
            }
            check_triangles(vertices, triangles)?;
        }
        let call = self.wall_sets.len();
        // blocks[id] = file of the wall with that id in this call, if present.
        let mut blocks: Vec<Option<String>> = vec![None; self.walls.len()];
        for &(name, vertices, triangles) in walls {
            let id = self.wall_id_or_insert(name);
            if blocks.len() <= id {
                blocks.resize(id + 1, None);
            }
            let file = wall_file(&self.walls[id].stem, call);
            let path = self.dir.join(&file);
            write_surface_with(&path, vertices, triangles, id as u32, self.encoding)?;
            blocks[id] = Some(file);
        }
        let vtm = format!("walls_{call:06}.vtm");
        let vtm_path = self.dir.join(&vtm);
        let names: Vec<&str> = self.walls.iter().map(|w| w.name.as_str()).collect();
        write_vtm(&vtm_path, &names, &blocks)?;
        self.wall_sets.push(Entry { time, file: vtm });
        write_collection(&self.walls_pvd_path(), &self.wall_sets)?;
        Ok(vtm_path)
    }

    fn wall_id_or_insert(&mut self, name: &str) -> usize {
        if let Some(id) = self.walls.iter().position(|w| w.name == name) {
            return id;
        }
        let id = self.walls.len();
        let mut stem: String = name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if stem.is_empty() {
            stem.push_str("wall");
        }
        while self.walls.iter().any(|w| w.stem == stem) {
            stem = format!("{stem}_{id}");
        }
        self.walls.push(WallName {
            name: name.to_owned(),
            stem,
        });
        id
    }
}

/// The file of the wall with file stem `stem` in wall set `call` (`wall_{stem}_{call:06}.vtp`).
fn wall_file(stem: &str, call: usize) -> String {
    format!("wall_{stem}_{call:06}.vtp")
}

impl SeriesState {
    /// The files a series in this state may have written: its particle frames and wall sets,
    /// and for each wall set the file of each wall known by then (a wall missing from a set has
    /// none).
    pub fn possible_files(&self) -> Vec<String> {
        let mut files: Vec<String> = self.frames.iter().map(|(_, f)| f.clone()).collect();
        files.extend(self.wall_sets.iter().map(|(_, f)| f.clone()));
        for call in 0..self.wall_sets.len() {
            files.extend(self.walls.iter().map(|(_, stem)| wall_file(stem, call)));
        }
        files
    }
}

/// Rejects a non-finite time or one not after the last entry's.
fn check_next_time(entries: &[Entry], time: f64) -> io::Result<()> {
    check_time(time)?;
    match entries.last() {
        Some(last) if time <= last.time => Err(invalid_input(format!(
            "output time {time} does not follow the previous one, {}",
            last.time
        ))),
        _ => Ok(()),
    }
}

/// Writes a ParaView `.pvd` collection atomically. Times use the shortest round-trip decimal
/// form, so ParaView's timestep values are exactly the `f64` given.
fn write_collection(path: &Path, entries: &[Entry]) -> io::Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <Collection>")?;
        for e in entries {
            writeln!(
                w,
                "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
                e.time,
                Escaped(&e.file)
            )?;
        }
        writeln!(w, "  </Collection>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// Writes a multiblock `.vtm` atomically: block `k` is named `names[k]` and reads `files[k]`, or
/// is empty where `files[k]` is `None` (or beyond its end).
fn write_vtm(path: &Path, names: &[&str], files: &[Option<String>]) -> io::Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"vtkMultiBlockDataSet\" version=\"1.0\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <vtkMultiBlockDataSet>")?;
        for (k, name) in names.iter().enumerate() {
            write!(w, "    <DataSet index=\"{k}\" name=\"{}\"", Escaped(name))?;
            if let Some(Some(file)) = files.get(k) {
                write!(w, " file=\"{}\"", Escaped(file))?;
            }
            writeln!(w, "/>")?;
        }
        writeln!(w, "  </vtkMultiBlockDataSet>")?;
        writeln!(w, "</VTKFile>")
    })
}
