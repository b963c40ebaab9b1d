//! Running the funnel piling test from a case: its phases, the measurement of the pile and the
//! picture, and what goes into `summary.json`.

use std::path::Path;

use anyhow::{Context, Result};
use repose_case::experiment::{Base, FunnelRepose};
use repose_dem::glam::DVec3;
use repose_dem::stepper::Simulation;
use repose_lab::angle::{AngleOfRepose, PileMeasurement};
use repose_lab::funnel::{FunnelOutcome, FunnelPhases, RestCriterion};
use repose_lab::picture::write_side_view;
use repose_lab::pile::{Pile, PlateBase};
use serde_json::{Value, json};

/// The phase runner's view of the apparatus.
pub fn phases(exp: &FunnelRepose, duration: f64) -> FunnelPhases {
    FunnelPhases {
        gate_wall: exp.gate_wall,
        outlet_z: exp.outlet_z,
        outlet_radius: exp.funnel_outlet_radius,
        rest: RestCriterion {
            kinetic_energy_per_mass: exp.rest.kinetic_energy_per_mass,
            max_speed: exp.rest.max_speed,
            check_every: exp.rest.check_every,
        },
        fill_time_limit: exp.fill_time_limit,
        discharge_time_limit: exp.discharge_time_limit,
        settle_time_limit: exp.settle_time_limit,
        duration,
    }
}

/// The measured pile, when the test allows a measurement.
pub struct Measured {
    pub pile: Pile,
    pub measurement: PileMeasurement,
}

/// Measures the pile on the base: the spheres of bodies below the funnel outlet.
pub fn measure(sim: &Simulation, exp: &FunnelRepose) -> Result<Measured, String> {
    let s = &sim.world.spheres;
    let b = &sim.world.bodies;
    let keep: Vec<usize> = (0..s.len())
        .filter(|&k| b.position[s.body[k] as usize].z < exp.outlet_z)
        .collect();
    let centres: Vec<DVec3> = keep.iter().map(|&k| s.position[k]).collect();
    let radii: Vec<f64> = keep.iter().map(|&k| s.radius[k]).collect();
    let ids: Vec<u32> = keep.iter().map(|&k| b.id[s.body[k] as usize]).collect();
    let base = PlateBase::horizontal(DVec3::ZERO, exp.plate_radius);
    let pile = Pile::new(&centres, &radii, &ids, base).map_err(|e| e.to_string())?;
    let measurement = AngleOfRepose::default()
        .measure(&pile)
        .map_err(|e| e.to_string())?;
    Ok(Measured { pile, measurement })
}

/// Writes `pile.svg` and `pile.png` into `dir`.
pub fn picture(m: &Measured, dir: &Path, title: &str) -> Result<Vec<String>> {
    write_side_view(
        &m.pile,
        &m.measurement,
        &dir.join("pile.svg"),
        &dir.join("pile.png"),
        title,
    )
    .with_context(|| format!("drawing the pile into {}", dir.display()))?;
    Ok(vec!["pile.svg".into(), "pile.png".into()])
}

/// The `experiment` object of `summary.json`.
pub fn summary(
    exp: &FunnelRepose,
    outcome: &FunnelOutcome,
    measured: &Result<Measured, String>,
    sim: &Simulation,
) -> Value {
    let inserted: usize = sim.factories.iter().map(|f| f.report().inserted).sum();
    let fell_off: usize = sim.sinks.iter().map(|s| s.report().deleted).sum();
    let phases: Vec<Value> = outcome
        .phases
        .iter()
        .map(|p| {
            json!({
                "phase": p.name, "start": p.start, "end": p.end, "ended_by": p.ended_by.as_str(),
                "steps": p.steps, "wall_time": p.wall_time,
            })
        })
        .collect();
    let mut v = json!({
        "kind": "funnel_repose",
        "status": outcome.status.describe(),
        "base": match exp.base { Base::Plate => "plate", Base::PelletBed => "pellet-bed" },
        "drop_height": exp.drop_height,
        "plate_radius": exp.plate_radius,
        "phases": phases,
        "particles": {
            "inserted": inserted,
            "fell_off_the_base": fell_off,
            "left_in_funnel": outcome.left_in_funnel,
            "on_base": sim.world.bodies.len() - outcome.left_in_funnel,
        },
    });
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
        }
        Err(why) => {
            v["angle_of_repose_deg"] = Value::Null;
            v["measurement_error"] = json!(why);
        }
    }
    v
}
