//! The run's own state in a checkpoint, and the checkpoint to resume from.

use std::collections::BTreeMap;

use anyhow::Result;
use repose_case::Case;
use repose_case::files::Fingerprint;
use repose_lab::measurements::MeasurementState;
use serde::{Deserialize, Serialize};

use super::outputs::OutputsState;
use super::schedule::Schedule;
use super::{ResumeRefused, RunOptions};
use crate::checkpoint;

/// The run's own state in a checkpoint (the engine's is beside it).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct RunState {
    pub(super) outputs: OutputsState,
    /// Sphere-steps so far.
    pub(super) sphere_steps: f64,
    /// Wall-clock time of the time loop so far [s].
    pub(super) loop_time: f64,
    /// Wall-clock time of the run so far [s].
    pub(super) wall_time: f64,
    /// The next checkpoint's schedule.
    pub(super) checkpoints: Option<Schedule>,
    /// Simulated times at which the run was resumed [s].
    pub(super) resumed_at: Vec<f64>,
    /// The experiment's progress (`LabTest::save_progress`); `funnel` in checkpoints of the
    /// funnel test written before the experiments shared one seam, in the same layout.
    #[serde(alias = "funnel")]
    pub(super) experiment: Option<serde_json::Value>,
    /// The running state of each of the case's `[[measurements]]`, in their order.
    #[serde(default)]
    pub(super) measurements: Vec<MeasurementState>,
}

/// The files the case reads whose content is not what `saved` (a checkpoint's fingerprints)
/// says, each in words naming the file.
pub(crate) fn changed_inputs(case: &Case, saved: &BTreeMap<String, Fingerprint>) -> Vec<String> {
    let mut out = Vec::new();
    let short = |f: &Fingerprint| {
        format!(
            "{} bytes, SHA-256 {}",
            f.bytes,
            f.sha256.get(..16).unwrap_or(&f.sha256)
        )
    };
    for (name, input) in &case.inputs {
        let what = format!("{name} ({}, read from {})", input.key, input.path.display());
        match saved.get(name) {
            Some(was) if *was == input.fingerprint => {}
            Some(was) => out.push(format!(
                "{what} changed: {} then, {} now",
                short(was),
                short(&input.fingerprint)
            )),
            None => out.push(format!("{what} was not read by the run")),
        }
    }
    for name in saved.keys().filter(|n| !case.inputs.contains_key(*n)) {
        out.push(format!("{name}, which the run read, is no longer read"));
    }
    out
}

/// The first line where two texts differ, for a refused resume.
pub(super) fn first_difference(saved: &str, now: &str) -> String {
    let (mut a, mut b) = (saved.lines(), now.lines());
    let mut line = 1;
    loop {
        match (a.next(), b.next()) {
            (Some(x), Some(y)) if x == y => line += 1,
            (None, None) => return "they differ in line endings only".into(),
            (x, y) => {
                let shown = |l: Option<&str>| {
                    l.map_or("(nothing)".to_string(), |l| {
                        let short: String = l.chars().take(80).collect();
                        format!("`{short}`")
                    })
                };
                return format!(
                    "line {line} of the resolved case reads {} in the checkpoint and {} now",
                    shown(x),
                    shown(y)
                );
            }
        }
    }
}

/// The checkpoint to resume from, checked against the case, the files it reads and the build:
/// the newest that reads and was written for this case, with a warning for each newer one
/// skipped (damaged, not a regular file, or of another case).
pub(super) fn checkpoint_to_resume(
    case: &Case,
    opts: &RunOptions,
    warnings: &mut Vec<String>,
) -> Result<(checkpoint::Checkpoint, RunState)> {
    let dir = &opts.out_dir;
    let mut damaged = Vec::new();
    // Checkpoints of another case, newer than the one resumed from: the path and the first
    // difference.
    let mut other_case: Vec<(String, String)> = Vec::new();
    let mut found = None;
    for path in checkpoint::list(dir) {
        match checkpoint::read(&path) {
            Ok(c) if c.header.case == case.resolved_toml => {
                found = Some((path, c));
                break;
            }
            Ok(c) => other_case.push((
                path.display().to_string(),
                first_difference(&c.header.case, &case.resolved_toml),
            )),
            Err(why) => damaged.push(format!("{}: {why}", path.display())),
        }
    }
    let Some((path, ck)) = found else {
        if let Some((newest, difference)) = other_case.first() {
            let mut msg = format!(
                "the case differs from the one checkpoint {newest} was written for: \
                 {difference}"
            );
            if other_case.len() > 1 {
                msg += &format!(
                    " (and from those of the {} older checkpoint(s) there)",
                    other_case.len() - 1
                );
            }
            msg += "; resume with the same case, or run without --resume to start afresh";
            return Err(ResumeRefused(msg).into());
        }
        let mut msg = format!(
            "{} holds no complete checkpoint to resume from",
            dir.display()
        );
        if !damaged.is_empty() {
            msg += &format!(" ({})", damaged.join("; "));
        }
        msg += "; run without --resume to start afresh (checkpoints are written with [output] \
                checkpoint = { every = \"...\" }, and on SIGINT or SIGTERM)";
        return Err(ResumeRefused(msg).into());
    };
    for d in damaged {
        warnings.push(format!(
            "skipped checkpoint {d}; resuming from {}",
            path.display()
        ));
    }
    for (other, difference) in other_case {
        warnings.push(format!(
            "skipped checkpoint {other}, written for another case ({difference}); resuming \
             from {}, written for this one",
            path.display()
        ));
    }
    let changed = changed_inputs(case, &ck.header.inputs);
    if !changed.is_empty() {
        return Err(ResumeRefused(format!(
            "{} since checkpoint {} was written: the run would go on with other geometry or \
             particles than it started with; put the file(s) back as they were to resume, or run \
             without --resume to start afresh",
            changed.join("; "),
            path.display()
        ))
        .into());
    }
    if ck.header.build != crate::VERSION {
        if !opts.allow_other_build {
            return Err(ResumeRefused(format!(
                "the build differs: checkpoint {} was written by repose {}, this is repose {}; \
                 use --allow-other-build to resume anyway (the results will not be bitwise those \
                 of an uninterrupted run)",
                path.display(),
                ck.header.build,
                crate::VERSION
            ))
            .into());
        }
        warnings.push(format!(
            "resumed from a checkpoint of another build (repose {}): the results will not be \
             bitwise those of an uninterrupted run",
            ck.header.build
        ));
    }
    let run: RunState = serde_json::from_value(ck.header.run.clone()).map_err(|e| {
        ResumeRefused(format!(
            "checkpoint {} has a run state this build cannot read: {e}",
            path.display()
        ))
    })?;
    Ok((ck, run))
}
