//! The writers of a run (states.csv, the VTK series, the wall geometry), where they stand for a
//! checkpoint, and the clearing of a previous run's outputs.

use std::fs;
use std::path::{Component, Path, PathBuf};

use anyhow::{Context, Result};
use repose_case::{Case, confined};
use repose_dem::glam::DVec3;
use repose_dem::stepper::Simulation;
use serde::{Deserialize, Serialize};

use super::ResumeRefused;
use super::schedule::Schedule;
use crate::checkpoint;
use crate::frames::{SphereFrame, plane_extent, wall_meshes};
use crate::output::{Prefix, SeriesState, StatesWriter, VtkSeries, write_stl_ascii, write_surface};

/// Where the writers stand: what a checkpoint keeps of them.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct OutputsState {
    /// `states.csv`: where it stood.
    pub(super) states: Option<StatesAt>,
    /// The VTK series and its schedule.
    pub(super) vtk: Option<(SeriesState, Schedule)>,
    /// The files of the VTK series (frames, wall sets, walls) with their lengths [bytes]: a
    /// resume needs them as they were.
    pub(super) vtk_files: Vec<(String, u64)>,
    pub(super) last_written: Option<u64>,
}

/// Where `states.csv` stood at a checkpoint: what a resume appends to.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct StatesAt {
    /// Its length [bytes].
    pub(super) length: u64,
    /// The SHA-256 of those bytes (lower-case hex).
    pub(super) sha256: String,
    /// Rows written.
    pub(super) rows: u64,
    pub(super) schedule: Schedule,
}

/// Writers of one run.
pub(super) struct Outputs {
    pub(super) states: Option<(StatesWriter, Schedule)>,
    pub(super) vtk: Option<(VtkSeries, Schedule)>,
    pub(super) plane_extent: f64,
    pub(super) files: Vec<String>,
    pub(super) last_written: Option<u64>,
}

/// The files a case writes, relative to the output folder, in the order `summary.json` lists
/// them (before the pictures and `summary.json` itself).
pub(super) fn planned_files(case: &Case) -> Vec<String> {
    let mut files = vec!["case.resolved.toml".to_string()];
    if let Some(s) = &case.output.states {
        files.push(s.file.display().to_string());
    }
    if let Some(v) = &case.output.vtk {
        files.push(format!("{}/particles.pvd", v.folder.display()));
        files.push(format!("{}/walls.pvd", v.folder.display()));
    }
    files
}

impl Outputs {
    /// New writers (files truncated), or, with `resume`, the writers continued from where a
    /// checkpoint left them (checked by [`check_resumable`]).
    pub(super) fn open(
        case: &Case,
        plane_extent: f64,
        out_dir: &Path,
        resume: Option<Resumable<'_>>,
    ) -> Result<Self> {
        let (resume, mut prefix) = match resume {
            Some(r) => (Some(r.state), r.states),
            None => (None, None),
        };
        let states = match &case.output.states {
            Some(s) => {
                let path =
                    repose_case::output_path::confine(out_dir, &s.file, "output.states.file")?;
                // Its folder, as the VTK series makes its own.
                if let Some(parent) = s.file.parent().filter(|p| !p.as_os_str().is_empty()) {
                    confined::create_dir_all(out_dir, parent)
                        .with_context(|| format!("creating {}", out_dir.join(parent).display()))?;
                }
                Some(
                    match resume.and_then(|r| r.states.as_ref()).zip(prefix.take()) {
                        Some((at, prefix)) => (
                            StatesWriter::resume(&path, prefix, at.rows)
                                .map_err(|e| not_continued(&path, "output.states.file", e))?,
                            at.schedule,
                        ),
                        None => (
                            StatesWriter::create(&path)
                                .with_context(|| format!("creating {}", path.display()))?,
                            Schedule::new(s.every),
                        ),
                    },
                )
            }
            None => None,
        };
        let vtk = match &case.output.vtk {
            Some(v) => {
                let dir =
                    repose_case::output_path::confine(out_dir, &v.folder, "output.vtk.folder")?;
                confined::create_dir_all(out_dir, &v.folder)
                    .with_context(|| format!("creating {}", dir.display()))?;
                Some(match resume.and_then(|r| r.vtk.as_ref()) {
                    Some((series, schedule)) => (
                        VtkSeries::resume(&dir, "particles", series)
                            .with_context(|| format!("continuing {}", dir.display()))?,
                        *schedule,
                    ),
                    None => (
                        VtkSeries::create(&dir, "particles")
                            .with_context(|| format!("creating {}", dir.display()))?,
                        Schedule::new(v.every),
                    ),
                })
            }
            None => None,
        };
        Ok(Self {
            states,
            vtk,
            plane_extent,
            files: planned_files(case),
            last_written: resume.and_then(|r| r.last_written),
        })
    }

    /// Flushes the states and says where the writers stand.
    pub(super) fn state(&mut self) -> Result<OutputsState> {
        let states = match &mut self.states {
            Some((w, schedule)) => Some(StatesAt {
                length: w.flushed_length().context("flushing the states file")?,
                sha256: w.sha256(),
                rows: w.rows(),
                schedule: *schedule,
            }),
            None => None,
        };
        let vtk = self.vtk.as_ref().map(|(v, s)| (v.state(), *s));
        let vtk_files = match (&self.vtk, &vtk) {
            (Some((series, _)), Some((state, _))) => state
                .possible_files()
                .into_iter()
                .filter_map(|name| {
                    let meta = fs::symlink_metadata(series.dir().join(&name)).ok()?;
                    meta.is_file().then_some((name, meta.len()))
                })
                .collect(),
            _ => Vec::new(),
        };
        Ok(OutputsState {
            states,
            vtk,
            vtk_files,
            last_written: self.last_written,
        })
    }

    /// Writes whatever is due (everything when `force`).
    pub(super) fn write(&mut self, sim: &Simulation, force: bool) -> Result<()> {
        let w = &sim.world;
        if self.last_written == Some(w.step) {
            return Ok(());
        }
        let half = 0.5 * sim.settings.time_step;
        let mut wrote = false;
        if let Some((writer, schedule)) = &mut self.states
            && (schedule.due(w.time, half) || force)
        {
            let b = &w.bodies;
            writer.write(
                w.time,
                &b.id,
                &b.position,
                &b.velocity,
                &b.omega,
                &b.orientation,
            )?;
            writer.flush()?;
            wrote = true;
        }
        if let Some((series, schedule)) = &mut self.vtk
            && (schedule.due(w.time, half) || force)
        {
            let frame = SphereFrame::of(w);
            series.write_particles(&frame.as_vtk(w.time))?;
            let meshes = wall_meshes(w, self.plane_extent);
            let borrowed: Vec<_> = meshes
                .iter()
                .map(|(n, v, t)| (n.as_str(), v.as_slice(), t.as_slice()))
                .collect();
            series.write_walls(w.time, &borrowed)?;
            wrote = true;
        }
        if wrote {
            self.last_written = Some(w.step);
        }
        Ok(())
    }
}

/// Refuses a symbolic link at any name this run writes into `out_dir` (and on the way to it),
/// before anything is written: `summary.json` and its temporary file, the resolved case, the lock,
/// the checkpoints, the geometry, the states file and the VTK folder (naming their keys), the
/// pictures of a lab test ([`repose_lab::experiment::PICTURES`]).
///
/// # Errors
/// A [`confined::LinkRefused`] refusal or an [`repose_case::output_path::OutputPathError`].
pub(super) fn refuse_links(out_dir: &Path, case: &Case, export_geometry: bool) -> Result<()> {
    let mut names = vec![
        "summary.json",
        "summary.json.tmp",
        "case.resolved.toml",
        crate::lock::LOCK_FILE,
        checkpoint::FOLDER,
    ];
    if export_geometry {
        names.push("geometry");
    }
    if case.experiment.is_some() {
        names.extend(repose_lab::experiment::PICTURES);
    }
    for name in names {
        confined::check(out_dir, name)?;
    }
    if let Some(s) = &case.output.states {
        repose_case::output_path::confine(out_dir, &s.file, "output.states.file")?;
    }
    if let Some(v) = &case.output.vtk {
        repose_case::output_path::confine(out_dir, &v.folder, "output.vtk.folder")?;
    }
    Ok(())
}

/// The files `case` reads besides its case file (meshes, particle files), each with the key that
/// names it: what no output may overwrite.
pub(crate) fn case_inputs(case: &Case) -> Vec<(String, PathBuf)> {
    case.inputs
        .values()
        .map(|f| (f.key.clone(), f.path.clone()))
        .collect()
}

/// Refuses a run whose outputs would overwrite one of its inputs: `inputs` (the case file, ...)
/// and the case's meshes and particle files, compared by their canonical paths with every file
/// the run writes into `out_dir` and with the folders it fills (the VTK folder, the checkpoints,
/// the geometry), which may not hold an input. `out_dir` exists; call after [`refuse_links`].
///
/// # Errors
/// An [`repose_case::output_path::OutputPathError`] naming the key of the output (`--out` for
/// the names repose writes itself).
pub(super) fn refuse_overwriting_inputs(
    out_dir: &Path,
    case: &Case,
    export_geometry: bool,
    inputs: &[(String, PathBuf)],
) -> Result<()> {
    let read: Vec<(String, PathBuf)> = inputs
        .iter()
        .cloned()
        .chain(case_inputs(case))
        .filter_map(|(what, p)| Some((what, p.canonicalize().ok()?)))
        .collect();
    // (key, path relative to out_dir, whether it is a folder repose fills)
    let mut written: Vec<(&str, PathBuf, bool)> = [
        "summary.json",
        "summary.json.tmp",
        "case.resolved.toml",
        crate::lock::LOCK_FILE,
    ]
    .into_iter()
    .map(|n| ("--out", PathBuf::from(n), false))
    .collect();
    written.push(("--out", PathBuf::from(checkpoint::FOLDER), true));
    if export_geometry {
        written.push(("--export-geometry", PathBuf::from("geometry"), true));
    }
    if case.experiment.is_some() {
        for p in repose_lab::experiment::PICTURES {
            written.push(("--out", PathBuf::from(p), false));
        }
    }
    if let Some(s) = &case.output.states {
        written.push(("output.states.file", s.file.clone(), false));
    }
    if let Some(v) = &case.output.vtk {
        written.push(("output.vtk.folder", v.folder.clone(), true));
    }
    let root = out_dir
        .canonicalize()
        .with_context(|| format!("resolving {}", out_dir.display()))?;
    for (key, rel, folder) in written {
        let at = root.join(&rel);
        for (what, input) in &read {
            if *input == at || (folder && input.starts_with(&at)) {
                let how = if *input == at {
                    "would overwrite"
                } else {
                    "would write beside and may overwrite"
                };
                return Err(repose_case::output_path::OutputPathError {
                    key: key.to_string(),
                    message: format!(
                        "the run {how} {what}, {}: an output may not be an input; hint: give \
                         another --out folder{}",
                        input.display(),
                        if key.starts_with("output.") {
                            format!(" or another {key}")
                        } else {
                            String::new()
                        }
                    ),
                }
                .into());
            }
        }
    }
    Ok(())
}

/// The outputs of a checkpoint, checked to be as it left them, nothing changed yet: what
/// [`Outputs::open`] continues.
pub(super) struct Resumable<'a> {
    state: &'a OutputsState,
    /// The checked first bytes of `states.csv`.
    states: Option<Prefix>,
}

/// Checks, before anything is written, that the outputs a resume appends to are as the
/// checkpoint left them (`state`): `states.csv` begins with the bytes it had, and the files of
/// the VTK series are there with their lengths. A resume is refused ([`ResumeRefused`]) naming
/// the file otherwise.
pub(super) fn check_resumable<'a>(
    case: &Case,
    out_dir: &Path,
    state: &'a OutputsState,
) -> Result<Resumable<'a>> {
    let mut states = None;
    if let (Some(s), Some(at)) = (&case.output.states, &state.states) {
        let path = repose_case::output_path::confine(out_dir, &s.file, "output.states.file")?;
        states = Some(
            StatesWriter::check_prefix(&path, at.length, &at.sha256)
                .map_err(|e| not_continued(&path, "output.states.file", e))?,
        );
    }
    if let (Some(v), Some(_)) = (&case.output.vtk, &state.vtk) {
        let dir = repose_case::output_path::confine(out_dir, &v.folder, "output.vtk.folder")?;
        check_series_files(&dir, &state.vtk_files)?;
    }
    Ok(Resumable { state, states })
}

/// The refusal of a resume whose output at `path` (the file of case key `key`) is not as the
/// checkpoint left it (missing, shorter, or with other bytes); another I/O error as it is.
fn not_continued(path: &Path, key: &str, e: std::io::Error) -> anyhow::Error {
    let why = match e.kind() {
        std::io::ErrorKind::NotFound => "it is missing".to_string(),
        std::io::ErrorKind::InvalidData => e.to_string(),
        _ => return anyhow::Error::new(e).context(format!("continuing {}", path.display())),
    };
    ResumeRefused(format!(
        "{} ({key}), which the resumed run appends to, is not as the checkpoint left it: {why}; \
         run without --resume to start afresh",
        path.display()
    ))
    .into()
}

/// Checks that the files of a VTK series in `dir` are there with the lengths a checkpoint
/// recorded (`files`), before the series is continued.
fn check_series_files(dir: &Path, files: &[(String, u64)]) -> Result<()> {
    let mut problems = Vec::new();
    for (name, length) in files {
        let path = dir.join(name);
        match fs::symlink_metadata(&path) {
            Ok(m) if m.is_file() && m.len() == *length => {}
            Ok(m) if m.is_file() => problems.push(format!(
                "{name} has {} bytes, not the {length} it had",
                m.len()
            )),
            Ok(_) => problems.push(format!("{name} is no longer a regular file")),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                problems.push(format!("{name} is missing"))
            }
            Err(e) => {
                return Err(e).with_context(|| format!("reading {}", path.display()));
            }
        }
    }
    if problems.is_empty() {
        return Ok(());
    }
    let shown = problems.len().min(3);
    let mut list = problems[..shown].join(", ");
    if problems.len() > shown {
        list += &format!(", and {} more", problems.len() - shown);
    }
    Err(ResumeRefused(format!(
        "the VTK series in {} (output.vtk.folder), which the resumed run continues, is not as \
         the checkpoint left it: {} of its {} files are missing or changed ({list}); run \
         without --resume to start afresh",
        dir.display(),
        problems.len(),
        files.len()
    ))
    .into())
}

/// Writes each wall as STL and VTK surface into `dir/geometry`.
pub fn export_geometry(case: &Case, dir: &Path) -> Result<Vec<String>> {
    write_geometry(wall_meshes(&case.world, plane_extent(&case.world)), dir)
}

/// Writes wall meshes `(name, vertices, triangles)` as STL and VTK surface into `dir/geometry`.
pub(super) fn write_geometry(
    meshes: Vec<(String, Vec<DVec3>, Vec<[u32; 3]>)>,
    dir: &Path,
) -> Result<Vec<String>> {
    let geo = dir.join("geometry");
    confined::create_dir(&geo).with_context(|| format!("creating {}", geo.display()))?;
    let mut files = Vec::new();
    for (name, v, t) in meshes {
        let safe: String = name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        write_stl_ascii(geo.join(format!("{safe}.stl")), &name, &v, &t)?;
        write_surface(geo.join(format!("{safe}.vtp")), &v, &t)?;
        files.push(format!("geometry/{safe}.stl"));
        files.push(format!("geometry/{safe}.vtp"));
    }
    Ok(files)
}

/// A path from a `summary.json` outputs list that stays inside the output folder: relative, no
/// `..`, no root or prefix.
pub(super) fn confined_entry(entry: &str) -> Option<PathBuf> {
    let p = Path::new(entry);
    let plain = p
        .components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
    (plain && !entry.is_empty()).then(|| p.to_path_buf())
}

/// Whether `name` is a file of a VTK series as [`VtkSeries`] names them: `particles.pvd`,
/// `walls.pvd`, `particles_NNNNNN.vtu`, `walls_NNNNNN.vtm`, `wall_STEM_NNNNNN.vtp` (and their
/// temporary `.tmp` siblings).
pub(super) fn is_series_file(name: &str) -> bool {
    let name = name.strip_suffix(".tmp").unwrap_or(name);
    let numbered = |stem: &str, prefix: &str| {
        stem.strip_prefix(prefix).is_some_and(|rest| {
            let digits = rest.rsplit('_').next().unwrap_or("");
            digits.len() >= 6 && digits.bytes().all(|b| b.is_ascii_digit())
        })
    };
    name == "particles.pvd"
        || name == "walls.pvd"
        || name
            .strip_suffix(".vtu")
            .is_some_and(|s| numbered(s, "particles_"))
        || name
            .strip_suffix(".vtm")
            .is_some_and(|s| numbered(s, "walls_"))
        || name
            .strip_suffix(".vtp")
            .is_some_and(|s| numbered(s, "wall_"))
}

/// The outputs a `summary.json` in `out_dir` lists (none when there is none).
pub(super) fn listed_outputs(out_dir: &Path) -> Vec<String> {
    fs::read_to_string(out_dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| {
            v.get("outputs")?.as_array().map(|a| {
                a.iter()
                    .filter_map(|e| e.as_str().map(str::to_string))
                    .collect()
            })
        })
        .unwrap_or_default()
}

/// Removes the outputs of a previous run in `out_dir`: the files its `summary.json` listed
/// (`listed`, read before this run superseded it) and
/// the files this case writes (its states file, the frames of its VTK series and the series
/// listed there, pile pictures, the resolved case, checkpoints), never other files. A folder
/// left empty by this is removed.
pub(super) fn remove_previous_outputs(
    out_dir: &Path,
    case: &Case,
    mut listed: Vec<String>,
) -> Result<()> {
    listed.extend(planned_files(case));
    listed.extend(["pile.svg".into(), "pile.png".into()]);
    let remove = |path: &Path| -> Result<()> {
        match confined::remove_file(path) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(e).with_context(|| {
                format!("removing {}, an output of the previous run", path.display())
            }),
        }
    };
    let mut folders = Vec::new();
    for entry in &listed {
        let Some(rel) = confined_entry(entry) else {
            continue;
        };
        if rel.file_name().is_some_and(|n| n == "summary.json") {
            continue;
        }
        // Nothing is removed through a symbolic link: what it leads to is not ours.
        if confined::check(out_dir, &rel).is_err() {
            continue;
        }
        let path = out_dir.join(&rel);
        if rel.file_name().is_some_and(|n| n == "particles.pvd") {
            // The whole series: its frames are not listed one by one.
            let dir = path.parent().unwrap_or(out_dir).to_path_buf();
            for e in confined::read_dir(&dir).into_iter().flatten().flatten() {
                if e.file_name().to_str().is_some_and(is_series_file)
                    && e.file_type().is_ok_and(|t| t.is_file())
                {
                    remove(&e.path())?;
                }
            }
            folders.push(dir);
        } else if fs::symlink_metadata(&path).is_ok_and(|m| m.is_file()) {
            remove(&path)?;
            if let Some(parent) = path.parent() {
                folders.push(parent.to_path_buf());
            }
        }
    }
    let checkpoints = out_dir.join(checkpoint::FOLDER);
    for e in confined::read_dir(&checkpoints)
        .into_iter()
        .flatten()
        .flatten()
    {
        let name = e.file_name();
        let name = name.to_string_lossy();
        if name.ends_with(".ckpt") && (name.starts_with("step-") || name.starts_with(".tmp-step-"))
        {
            remove(&e.path())?;
        }
    }
    folders.push(checkpoints);
    for dir in folders {
        if dir != out_dir && dir.starts_with(out_dir) {
            // Only when empty; a folder with other files in it stays.
            let _ = confined::remove_dir(&dir);
        }
    }
    Ok(())
}

/// Removes the temporary files a killed run may have left beside its outputs (`NAME.tmp` of
/// `summary.json` and of the VTK series' files, half-written checkpoints), before a resume.
pub(super) fn remove_leftover_temporaries(out_dir: &Path, case: &Case) {
    let mut folders = vec![out_dir.to_path_buf(), out_dir.join(checkpoint::FOLDER)];
    if let Some(v) = &case.output.vtk {
        folders.push(out_dir.join(&v.folder));
    }
    for dir in folders {
        for e in confined::read_dir(&dir).into_iter().flatten().flatten() {
            let name = e.file_name();
            let name = name.to_string_lossy();
            let ours = name == "summary.json.tmp"
                || (name.ends_with(".tmp") && is_series_file(&name))
                || (name.starts_with(".tmp-step-") && name.ends_with(".ckpt"));
            if ours && e.file_type().is_ok_and(|t| t.is_file()) {
                let _ = confined::remove_file(e.path());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_series_files_and_confined_paths_are_taken_for_a_previous_run() {
        for name in [
            "particles.pvd",
            "walls.pvd",
            "particles_000012.vtu",
            "walls_000003.vtm",
            "wall_funnel_cone_000003.vtp",
            "particles_000012.vtu.tmp",
        ] {
            assert!(is_series_file(name), "{name}");
        }
        for name in [
            "notes.vtu",
            "particles_12.vtu",
            "wall_a.vtp",
            "mine.pvd",
            "walls.vtm",
        ] {
            assert!(!is_series_file(name), "{name}");
        }
        assert!(confined_entry("vtk/particles.pvd").is_some());
        for bad in ["../x.csv", "/etc/passwd", "a/../../b", ""] {
            assert!(confined_entry(bad).is_none(), "{bad}");
        }
    }
}
