//! A heap at rest on a horizontal base, measured by the three angle-of-repose methods
//! ([`crate::angle`]), with its part of `summary.json` and its picture: what the funnel test and
//! the lifting cylinder share.

use std::path::Path;

use repose_dem::glam::DVec3;
use repose_dem::stepper::Simulation;
use serde_json::{Value, json};

use super::outline::{each, number, text};
use super::terminal::{self as words, no_measurement};
use crate::angle::{AngleOfRepose, PileMeasurement};
use crate::picture::write_side_view;
use crate::pile::{Pile, PlateBase};

/// The measured heap.
pub struct Measured {
    pub pile: Pile,
    pub measurement: PileMeasurement,
}

/// Measures the heap of the bodies whose centre lies below `below_z`, on a horizontal base at
/// z = 0 of `base_radius` [m].
///
/// # Errors
/// When no pile can be formed or measured (no spheres, a degenerate heap): the reason in words.
pub fn measure(sim: &Simulation, below_z: f64, base_radius: f64) -> Result<Measured, String> {
    let s = &sim.world.spheres;
    let b = &sim.world.bodies;
    let keep: Vec<usize> = (0..s.len())
        .filter(|&k| b.position[s.body[k] as usize].z < below_z)
        .collect();
    let centres: Vec<DVec3> = keep.iter().map(|&k| s.position[k]).collect();
    let radii: Vec<f64> = keep.iter().map(|&k| s.radius[k]).collect();
    let ids: Vec<u32> = keep.iter().map(|&k| b.id[s.body[k] as usize]).collect();
    let base = PlateBase::horizontal(DVec3::ZERO, base_radius);
    let pile = Pile::new(&centres, &radii, &ids, base).map_err(|e| e.to_string())?;
    let measurement = AngleOfRepose::default()
        .measure(&pile)
        .map_err(|e| e.to_string())?;
    Ok(Measured { pile, measurement })
}

/// Writes `pile.svg` and `pile.png` into `dir`; returns their names.
///
/// # Errors
/// When the picture cannot be drawn or written, in words naming the folder.
pub fn picture(m: &Measured, dir: &Path, title: &str) -> Result<Vec<String>, String> {
    write_side_view(
        &m.pile,
        &m.measurement,
        &dir.join("pile.svg"),
        &dir.join("pile.png"),
        title,
    )
    .map_err(|e| format!("drawing the pile into {}: {e}", dir.display()))?;
    Ok(vec!["pile.svg".into(), "pile.png".into()])
}

/// Adds the measurement (or why there is none) to an experiment's `summary.json` object:
/// `angle_of_repose_deg`, `primary_method`, `methods`, `pile`, or `measurement_error`.
pub fn add_to_summary(v: &mut Value, measured: &Result<Measured, String>) {
    match measured {
        Ok(m) => {
            let r = &m.measurement;
            v["angle_of_repose_deg"] = json!(r.primary.angle_deg);
            v["primary_method"] = json!("height-base");
            v["methods"] = json!({
                "height_base": {
                    "angle_deg": r.height_base.angle_deg, "spread_deg": r.height_base.spread_deg,
                    "height": r.height_base.height, "point_heights": r.height_base.point_heights,
                    "base_radius": r.height_base.base_radius,
                },
                "surface_fit": {
                    "angle_deg": r.surface.angle_deg, "spread_deg": r.surface.spread_deg,
                    "fit_range": [r.surface.fit_range.from, r.surface.fit_range.to],
                    "sectors": r.surface.fits.len(),
                },
                "silhouette": {
                    "angle_deg": r.silhouette.angle_deg, "spread_deg": r.silhouette.spread_deg,
                    "fit_range": [r.silhouette.fit_range.from, r.silhouette.fit_range.to],
                    "flanks": r.silhouette.fits.len(),
                },
            });
            v["pile"] = json!({ "spheres": r.spheres, "bodies": r.bodies, "height": r.height, "base_radius": r.base_radius });
            // The spheres on the base the measurement left out (beyond the base's edge or below
            // its surface): what the picture counts apart.
            v["pile"]["spheres_left_out"] =
                json!(m.pile.dropped_below() + m.pile.dropped_outside());
        }
        Err(why) => {
            v["angle_of_repose_deg"] = Value::Null;
            v["measurement_error"] = json!(why);
        }
    }
}

/// The phases as `summary.json` lists them.
pub fn phases_json(records: &[super::PhaseRecord]) -> Vec<Value> {
    records
        .iter()
        .map(|p| {
            json!({
                "phase": p.name, "start": p.start, "end": p.end, "ended_by": p.ended_by.as_str(),
                "steps": p.steps, "wall_time": p.wall_time,
            })
        })
        .collect()
}

/// The outline of what [`phases_json`] writes (`super::outline`).
pub fn phases_outline() -> Value {
    let n = number();
    each(json!({
        "phase": text(), "start": n, "end": n, "ended_by": text(), "steps": n, "wall_time": n,
    }))
}

/// Adds the outline of what [`add_to_summary`] writes to an experiment's outline `v`.
pub fn add_to_outline(v: &mut Value) {
    let n = number();
    let method = json!({
        "angle_deg": n, "spread_deg": n, "height": n, "point_heights": each(number()),
        "base_radius": n, "fit_range": [n, n], "sectors": n, "flanks": n,
    });
    v["angle_of_repose_deg"] = number();
    v["primary_method"] = text();
    v["methods"] = json!({
        "height_base": method.clone(), "surface_fit": method.clone(), "silhouette": method,
    });
    v["pile"] = json!({
        "spheres": n, "bodies": n, "height": n, "base_radius": n, "spheres_left_out": n,
    });
    v["measurement_error"] = text();
}

/// The measurement that [`add_to_summary`] wrote into `e`, in words for the terminal: the
/// angle by each method and the picture in `out_dir`, or why there is none.
pub fn result_lines(e: &Value, out_dir: &Path) -> Vec<String> {
    if e["angle_of_repose_deg"].as_f64().is_none() {
        return vec![no_measurement("angle", e, "the pile could not be measured")];
    }
    let m = &e["methods"];
    let line = |key: &str| {
        format!(
            "{:.1}° ± {:.1}°",
            words::number(&m[key]["angle_deg"]),
            words::number(&m[key]["spread_deg"])
        )
    };
    vec![
        format!(
            "angle of repose: {:.1}° (height/base, the paper's method)",
            words::number(&e["angle_of_repose_deg"])
        ),
        format!("  height/base {}", line("height_base")),
        format!("  surface fit {}", line("surface_fit")),
        format!("  silhouette  {}", line("silhouette")),
        format!("picture: {}", out_dir.join("pile.png").display()),
    ]
}
