//! Checkpoints of a simulation stepped by a program that embeds repose (the Python package's
//! `Simulation`), in the format of `repose run`'s ([`crate::checkpoint`]): [`write_stepped`]
//! writes one, [`resume_stepped`] builds the case's simulation again at its state, with the
//! same bits as a simulation that was never stopped.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use repose_case::Case;
use repose_case::files::Fingerprint;
use repose_dem::stepper::Simulation;

use crate::checkpoint::{self, Header};
use crate::run::ResumeRefused;

/// The run state of a stepped simulation's checkpoint: a stepped simulation writes no outputs,
/// so it has none of a run's (and `repose run --resume` refuses it as a run state it cannot read).
fn stepped_state() -> serde_json::Value {
    serde_json::json!({ "stepped": true })
}

/// What each file `case` read held (its meshes and particle files), as a checkpoint records it.
#[must_use]
pub fn input_fingerprints(case: &Case) -> BTreeMap<String, Fingerprint> {
    case.inputs
        .iter()
        .map(|(name, f)| (name.clone(), f.fingerprint.clone()))
        .collect()
}

/// Writes a checkpoint of `sim`, stepped from the case whose `case.resolved.toml` is
/// `resolved_case` ([`Case::resolved_toml`]) and whose files held `inputs`
/// ([`input_fingerprints`]), into `out_dir/checkpoints` (atomically, keeping the newest
/// [`checkpoint::KEEP`]); returns its path.
///
/// # Errors
/// I/O errors.
pub fn write_stepped(
    out_dir: &Path,
    resolved_case: &str,
    inputs: &BTreeMap<String, Fingerprint>,
    sim: &mut Simulation,
) -> std::io::Result<PathBuf> {
    let header = Header {
        build: crate::VERSION.to_string(),
        case: resolved_case.to_string(),
        inputs: inputs.clone(),
        time: sim.world.time,
        step: sim.world.step,
        run: stepped_state(),
    };
    checkpoint::write(out_dir, &header, sim)
}

/// The simulation of `case` at the state of the checkpoint at `path`: a checkpoint file, or a
/// folder (a run's output folder or its `checkpoints` folder) whose newest valid checkpoint is
/// taken. The checkpoint may be one of [`write_stepped`] or of `repose run` on a case without an
/// experiment.
///
/// # Errors
/// [`ResumeRefused`], in the words of `repose run --resume`: no checkpoint, a damaged one, one of
/// another case, one whose meshes or particle files have changed since, or of another build
/// unless `allow_other_build`.
pub fn resume_stepped(
    case: &Case,
    path: &Path,
    allow_other_build: bool,
) -> Result<Simulation, ResumeRefused> {
    let file = if path.is_dir() {
        checkpoint::newest_valid(path).ok_or_else(|| {
            ResumeRefused(format!(
                "{} holds no complete checkpoint to resume from",
                path.display()
            ))
        })?
    } else {
        path.to_path_buf()
    };
    let ck = checkpoint::read(&file)
        .map_err(|why| ResumeRefused(format!("checkpoint {}: {why}", file.display())))?;
    if ck.header.case != case.resolved_toml {
        return Err(ResumeRefused(format!(
            "the case differs from the one checkpoint {} was written for; resume with the same \
             case",
            file.display()
        )));
    }
    let changed = crate::run::changed_inputs(case, &ck.header.inputs);
    if !changed.is_empty() {
        return Err(ResumeRefused(format!(
            "{} since checkpoint {} was written: the simulation would go on with other geometry \
             or particles than it started with; put the file(s) back as they were to resume",
            changed.join("; "),
            file.display()
        )));
    }
    if ck.header.build != crate::VERSION && !allow_other_build {
        return Err(ResumeRefused(format!(
            "the build differs: checkpoint {} was written by repose {}, this is repose {}; allow \
             another build to resume anyway (the results will not be bitwise those of an \
             uninterrupted run)",
            file.display(),
            ck.header.build,
            crate::VERSION
        )));
    }
    let mut built = case.clone();
    let mut sim = built
        .take_simulation()
        .map_err(|e| ResumeRefused(format!("a factory could not be prepared: {e}")))?;
    ck.restore(&mut sim)
        .map_err(|e| ResumeRefused(format!("the checkpoint cannot be resumed: {e}")))?;
    Ok(sim)
}
