//! The case's `[[measurements]]` as the lab's [`Measurements`]: names resolved to the world's
//! materials, shapes and walls (the case crate checked that they exist), units to SI.

use anyhow::{Result, anyhow};
use repose_case::Case;
use repose_case::measurements::{
    AcrossChoice, ComponentChoice, FieldChoice, InTimeChoice, MeasurementSpec, ParticlesSpec,
};
use repose_dem::glam::DVec3;
use repose_dem::ids::{MaterialId, ShapeId};
use repose_dem::world::World;
use repose_lab::measurements::{
    Across, Component, Field, InTime, Measurement, MeasurementResult, Measurements, Quantity,
    Selection,
};

/// The measurements of `case` against `world` (its walls, materials and shapes).
///
/// # Errors
/// A name that the world does not have (the case crate refuses such a case before).
pub fn of_case(case: &Case, world: &World) -> Result<Measurements> {
    let definitions = case
        .resolved
        .measurements
        .iter()
        .map(|m| definition(m, world))
        .collect::<Result<Vec<_>>>()?;
    Ok(Measurements::new(definitions))
}

fn definition(m: &MeasurementSpec, world: &World) -> Result<Measurement> {
    let selection = selection(&m.particles, world)?;
    let quantity = if let Some(across) = m.across {
        Quantity::Particles {
            field: m.field.map_or(Field::Mass, field),
            selection,
            inside: m.inside.as_ref().map(repose_case::build::region),
            across: match across {
                AcrossChoice::Max => Across::Max,
                AcrossChoice::Min => Across::Min,
                AcrossChoice::Mean => Across::Mean,
                AcrossChoice::Sum => Across::Sum,
                AcrossChoice::Count => Across::Count,
            },
        }
    } else if let Some(c) = &m.crossed {
        Quantity::CrossedMass {
            selection,
            point: repose_case::units::si3(&c.point),
            normal: DVec3::from_array(c.normal).normalize(),
        }
    } else if let Some(f) = &m.wall_force {
        Quantity::WallForce {
            wall: world
                .walls
                .iter()
                .position(|w| w.name == f.wall)
                .ok_or_else(|| anyhow!("measurement `{}`: no wall named `{}`", m.name, f.wall))?,
            component: match f.component {
                ComponentChoice::X => Component::X,
                ComponentChoice::Y => Component::Y,
                ComponentChoice::Z => Component::Z,
                ComponentChoice::Magnitude => Component::Magnitude,
            },
        }
    } else {
        return Err(anyhow!("measurement `{}` says nothing to sample", m.name));
    };
    Ok(Measurement {
        name: m.name.clone(),
        quantity,
        window: m.window.map(|[a, b]| (a.si(), b.si())),
        in_time: match m.in_time {
            InTimeChoice::Max => InTime::Max,
            InTimeChoice::Min => InTime::Min,
            InTimeChoice::Mean => InTime::Mean,
            InTimeChoice::Final => InTime::Final,
        },
        every: m.every.si(),
    })
}

fn field(f: FieldChoice) -> Field {
    match f {
        FieldChoice::X => Field::X,
        FieldChoice::Y => Field::Y,
        FieldChoice::Z => Field::Z,
        FieldChoice::Vx => Field::Vx,
        FieldChoice::Vy => Field::Vy,
        FieldChoice::Vz => Field::Vz,
        FieldChoice::Speed => Field::Speed,
        FieldChoice::Wx => Field::Wx,
        FieldChoice::Wy => Field::Wy,
        FieldChoice::Wz => Field::Wz,
        FieldChoice::KineticEnergy => Field::KineticEnergy,
        FieldChoice::Mass => Field::Mass,
    }
}

fn selection(p: &ParticlesSpec, world: &World) -> Result<Selection> {
    Ok(match p {
        ParticlesSpec::All => Selection::All,
        ParticlesSpec::Material(name) => Selection::Material(MaterialId(
            world
                .materials
                .iter()
                .position(|m| &m.name == name)
                .ok_or_else(|| anyhow!("no material named `{name}`"))? as u16,
        )),
        ParticlesSpec::Shape(name) => Selection::Shape(ShapeId(
            world
                .shapes
                .iter()
                .position(|s| &s.name == name)
                .ok_or_else(|| anyhow!("no shape named `{name}`"))? as u32,
        )),
    })
}

/// `summary.json`'s `measurements`: each name with its value (null when it has none), and one
/// warning per measurement without a value, saying why, and per measurement whose window the
/// end of the run cut.
pub fn summary(
    results: &[MeasurementResult],
) -> (serde_json::Map<String, serde_json::Value>, Vec<String>) {
    let mut values = serde_json::Map::new();
    let mut warnings = Vec::new();
    for r in results {
        values.insert(r.name.clone(), serde_json::json!(r.value));
        if let Some(reason) = &r.reason {
            warnings.push(format!("measurement `{}` has no value: {reason}", r.name));
        }
        if let Some(cut) = &r.cut {
            warnings.push(format!("measurement `{}`: {cut}", r.name));
        }
    }
    (values, warnings)
}
