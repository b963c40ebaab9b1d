//! The rotating-drum test behind the seam (`[experiment.rotating_drum]`): its phases from the
//! resolved apparatus, its report (the dynamic angle, the Froude number and regime, the
//! picture, `summary.json`) and its lines for `repose check`. The measurement itself is in
//! [`crate::drum`].

use std::path::Path;

use repose_case::RotatingDrum;
use repose_dem::stepper::Simulation;
use repose_dem::world::Wall;
use serde_json::{Map, Value, json};

use super::outline::{Outline, each, number, text};
use super::phases::UNFINISHED_PHASE;
use super::terminal as words;
use super::{Report, heap, heap::phases_json};
use crate::drum::picture::{DrumView, write_cross_section};
use crate::drum::regime::{describe, froude_number, regimes};
use crate::drum::{
    DrumFrame, DrumOutcome, DrumPhases, DrumStatus, PHASES as DRUM_PHASES, SurfaceOptions,
};

/// The names of the phases, in order.
pub const PHASES: [&str; 3] = DRUM_PHASES;

/// The central share of the surface's span across the drum that is fitted [-]: the middle 60 %,
/// away from the curved ends where the surface meets the shell.
pub const CHORD_FRACTION: f64 = 0.6;

/// The drum's cross-section (`up` against gravity).
pub fn frame(d: &RotatingDrum) -> Option<DrumFrame> {
    DrumFrame::new(d.centre, d.axis, d.gravity, d.radius, d.length)
}

/// How the surface is fitted: columns one largest sphere diameter wide; the spheres within two
/// diameters of either end wall left out (at most a quarter of the length each, so that the
/// middle half is always measured).
pub fn surface_options(d: &RotatingDrum) -> SurfaceOptions {
    let diameter = 2.0 * d.largest_radius;
    SurfaceOptions {
        bin_width: diameter,
        chord_fraction: CHORD_FRACTION,
        end_zone: (2.0 * diameter).min(0.25 * d.length),
    }
}

/// The phase runner's view of the apparatus; `None` when gravity is along the drum's axis
/// (refused when the case is read).
pub fn phases(d: &RotatingDrum, duration: f64) -> Option<DrumPhases> {
    Some(DrumPhases {
        frame: frame(d)?,
        surface: surface_options(d),
        fill_time_limit: d.fill_time_limit,
        warmup: d.warmup,
        measure_for: d.measure_for,
        sample_every: d.sample_every,
        duration,
    })
}

/// Gravity's part across the drum's axis [m/s²].
fn gravity_across(d: &RotatingDrum) -> f64 {
    let g = d.gravity;
    (g - d.axis * g.dot(d.axis)).length()
}

/// The Froude number `ω² R / g` and the regimes it points to (Mellmann 2001), in words.
pub fn froude(d: &RotatingDrum) -> (f64, String) {
    let fr = froude_number(d.angular_speed, d.radius, gravity_across(d));
    let fill = d
        .fill_fraction
        .unwrap_or(d.count as f64 * d.mean_body_volume / (d.loose_packing_fraction * d.volume()));
    (fr, describe(&regimes(fr, fill)))
}

/// Writes `drum.svg` and `drum.png` into `dir`, when a frame was fitted.
///
/// # Errors
/// A picture that cannot be written, in words.
pub fn picture(
    d: &RotatingDrum,
    outcome: &DrumOutcome,
    dir: &Path,
    title: &str,
) -> Result<Vec<String>, String> {
    let (Some((fit, spheres)), Some(s)) = (&outcome.last_fit, outcome.summary()) else {
        return Ok(Vec::new());
    };
    let (fr, regime) = froude(d);
    let view = DrumView {
        radius: d.radius,
        spheres,
        fit,
        notes: vec![
            format!(
                "dynamic angle of repose {:.1}° ± {:.1}° (SD over {} frames)",
                s.mean_deg, s.sd_deg, s.frames
            ),
            format!(
                "{:.1} rpm, Fr = {fr:.2e} ({regime}); last frame shown",
                d.rpm()
            ),
        ],
        title: title.to_string(),
    };
    write_cross_section(&view, &dir.join("drum.svg"), &dir.join("drum.png"))
        .map_err(|e| format!("drawing the drum into {}: {e}", dir.display()))?;
    Ok(vec!["drum.svg".into(), "drum.png".into()])
}

/// Draws the last frame and writes the `experiment` object of `summary.json` and the top-level
/// `dynamic_angle_of_repose_deg`.
///
/// # Errors
/// A picture that cannot be written, in words.
pub(crate) fn report(
    d: &RotatingDrum,
    outcome: &DrumOutcome,
    sim: &Simulation,
    out_dir: &Path,
    case_name: &str,
) -> Result<Report, String> {
    let title = format!("{case_name} — rotating drum at {:.1} rpm", d.rpm());
    let pictures = picture(d, outcome, out_dir, &title)?;
    let summary = summary(d, outcome, sim);
    let mut responses = Map::new();
    responses.insert(
        "dynamic_angle_of_repose_deg".into(),
        summary["dynamic_angle_of_repose_deg"].clone(),
    );
    Ok(Report {
        summary,
        responses,
        pictures,
    })
}

/// The `experiment` object of `summary.json`.
pub fn summary(d: &RotatingDrum, outcome: &DrumOutcome, sim: &Simulation) -> Value {
    let inserted: usize = sim.factories.iter().map(|f| f.report().inserted).sum();
    let escaped: usize = sim.sinks.iter().map(|s| s.report().deleted).sum();
    let (fr, regime) = froude(d);
    let phases = phases_json(&outcome.phases);
    let frames: Vec<Value> = outcome
        .frames
        .iter()
        .map(|f| json!([f.time, f.angle_deg, f.points, f.residual_rms]))
        .collect();
    let mut v = json!({
        "kind": "rotating_drum",
        "status": outcome.status.describe(),
        "diameter": 2.0 * d.radius,
        "length": d.length,
        "rotation_speed": d.angular_speed,
        "rotation_speed_rpm": d.rpm(),
        "froude_number": fr,
        "regime": regime,
        "fill_fraction": d.fill_fraction,
        "loose_packing_fraction": d.loose_packing_fraction,
        "phases": phases,
        "particles": { "requested": d.count, "inserted": inserted, "escaped": escaped },
        "frames_columns": ["time", "angle_deg", "points", "residual_rms"],
        "frames": frames,
        "failed_frames": outcome.failed_frames,
    });
    match outcome.summary() {
        Some(s) => {
            v["dynamic_angle_of_repose_deg"] = json!(s.mean_deg);
            v["dynamic_angle_sd_deg"] = json!(s.sd_deg);
            v["dynamic_angle_range_deg"] = json!([s.min_deg, s.max_deg]);
        }
        None => {
            v["dynamic_angle_of_repose_deg"] = Value::Null;
            v["measurement_error"] = json!(match outcome.status {
                DrumStatus::Unfinished(_) => outcome.status.describe(),
                _ => outcome
                    .last_failure
                    .clone()
                    .unwrap_or_else(|| "no frame was measured".to_string()),
            });
        }
    }
    if let DrumStatus::Unfinished(phase) = outcome.status {
        v[UNFINISHED_PHASE] = json!(phase);
    }
    v
}

/// The apparatus in words for `repose check`.
pub(crate) fn describe_apparatus(d: &RotatingDrum, walls: &[Wall], duration: f64) -> Vec<String> {
    let mm = |x: f64| format!("{:.1} mm", x * 1e3);
    let wall = |i: usize| walls.get(i).map_or("?", |w| w.name.as_str());
    let (fr, regime) = froude(d);
    let fill = match d.fill_fraction {
        Some(f) => format!(
            "{} particles: fill fraction {f} of {:.4e} m³ at a loose packing of {} over a mean \
             body volume of {:.4e} m³",
            d.count,
            d.volume(),
            d.loose_packing_fraction,
            d.mean_body_volume
        ),
        None => format!("{} particles (count)", d.count),
    };
    let o = surface_options(d);
    vec![
        "  experiment rotating_drum (axis y through (0, 0, R); the bottom of the shell at z = 0):"
            .into(),
        format!(
            "    drum: diameter {}, length {} (walls {}, {}, {}), turning at {:.2} rpm = {:.4} rad/s",
            mm(2.0 * d.radius),
            mm(d.length),
            wall(d.shell_wall),
            wall(d.end_walls[0]),
            wall(d.end_walls[1]),
            d.rpm(),
            d.angular_speed
        ),
        format!("    Froude number ω²R/g = {fr:.3e}: {regime} (Mellmann 2001)"),
        format!(
            "    fill: {fill}, made at {:.1} per second in the box above the centre",
            d.fill_rate
        ),
        format!(
            "    phases: fill (at most {} s), warmup {:.4} s, measure {:.4} s with a frame every {} s (duration {} s)",
            d.fill_time_limit, d.warmup, d.measure_for, d.sample_every, duration
        ),
        format!(
            "    surface: highest centre per {} column, middle {:.0} % of the surface's span, {} left out at each end wall; sink below z = {}",
            mm(o.bin_width),
            100.0 * o.chord_fraction,
            mm(o.end_zone),
            mm(d.sink_z)
        ),
    ]
}

/// The responses the test writes at the top level of `summary.json`.
pub const RESPONSES: [super::outline::Response; 1] = [super::outline::Response {
    key: "dynamic_angle_of_repose_deg",
    label: "dynamic angle of repose [°]",
}];

/// The outline of what [`report`] writes (`super::outline`).
pub(crate) fn outline() -> Outline {
    let n = number();
    let v = json!({
        "kind": text(), "status": text(), "diameter": n, "length": n, "rotation_speed": n,
        "rotation_speed_rpm": n, "froude_number": n, "regime": text(), "fill_fraction": n,
        "loose_packing_fraction": n, "phases": heap::phases_outline(),
        "particles": { "requested": n, "inserted": n, "escaped": n },
        "frames_columns": each(text()), "frames": each(each(number())),
        "failed_frames": n,
        "dynamic_angle_of_repose_deg": n, "dynamic_angle_sd_deg": n,
        "dynamic_angle_range_deg": [n, n],
        "measurement_error": text(), "unfinished_phase": text(),
    });
    Outline::new(v, &RESPONSES)
}

/// The result in words for the terminal, from what [`summary`] wrote into `e`: the dynamic
/// angle, the Froude number and regime, the picture in `out_dir`.
pub(crate) fn result_lines(e: &Value, out_dir: &Path) -> Vec<String> {
    let mut lines = vec![
        format!("rotating drum: {}", words::text(&e["status"])),
        format!(
            "  {:.1} rpm, Froude number {:.3e}: {}",
            words::number(&e["rotation_speed_rpm"]),
            words::number(&e["froude_number"]),
            words::text(&e["regime"])
        ),
    ];
    match e["dynamic_angle_of_repose_deg"].as_f64() {
        Some(angle) => {
            lines.push(format!(
                "dynamic angle of repose: {angle:.1}° ± {:.1}° (SD over {} frames)",
                words::number(&e["dynamic_angle_sd_deg"]),
                e["frames"].as_array().map_or(0, Vec::len)
            ));
            lines.push(format!("picture: {}", out_dir.join("drum.png").display()));
        }
        None => lines.push(words::no_measurement("angle", e, "no frame was measured")),
    }
    lines
}
