//! The writers of a run (states.csv, the VTK series, the wall geometry), where they stand for a
//! checkpoint, and the clearing of a previous run's outputs.

use std::fs;
use std::path::{Component, Path, PathBuf};

use anyhow::{Context, Result};
use repose_case::{Case, confined};
use repose_dem::glam::DVec3;
use repose_dem::stepper::Simulation;
use serde::{Deserialize, Serialize};

use super::schedule::Schedule;
use crate::checkpoint;
use crate::frames::{SphereFrame, plane_extent, wall_meshes};
use crate::output::{SeriesState, StatesWriter, VtkSeries, write_stl_ascii, write_surface};

/// Where the writers stand: what a checkpoint keeps of them.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct OutputsState {
    /// `states.csv`: its length [bytes], rows, schedule.
    pub(super) states: Option<(u64, u64, Schedule)>,
    /// The VTK series and its schedule.
    pub(super) vtk: Option<(SeriesState, Schedule)>,
    pub(super) last_written: Option<u64>,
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
    /// checkpoint left them.
    pub(super) fn open(
        case: &Case,
        plane_extent: f64,
        out_dir: &Path,
        resume: Option<&OutputsState>,
    ) -> Result<Self> {
        let states = match &case.output.states {
            Some(s) => {
                let path =
                    repose_case::output_path::confine(out_dir, &s.file, "output.states.file")?;
                // Its folder, as the VTK series makes its own.
                if let Some(parent) = s.file.parent().filter(|p| !p.as_os_str().is_empty()) {
                    confined::create_dir_all(out_dir, parent)
                        .with_context(|| format!("creating {}", out_dir.join(parent).display()))?;
                }
                Some(match resume.and_then(|r| r.states) {
                    Some((length, rows, schedule)) => (
                        StatesWriter::resume(&path, length, rows)
                            .with_context(|| format!("continuing {}", path.display()))?,
                        schedule,
                    ),
                    None => (
                        StatesWriter::create(&path)
                            .with_context(|| format!("creating {}", path.display()))?,
                        Schedule::new(s.every),
                    ),
                })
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
            Some((w, schedule)) => Some((
                w.flushed_length().context("flushing the states file")?,
                w.rows(),
                *schedule,
            )),
            None => None,
        };
        Ok(OutputsState {
            states,
            vtk: self.vtk.as_ref().map(|(v, s)| (v.state(), *s)),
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
        .chain(crate::study::case_inputs(case))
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
