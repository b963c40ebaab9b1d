//! `[experiment.hopper_discharge]`: the discharge of a hopper through its orifice, the mass flow
//! rate test of the calibration kits (EDEM's, MercuryDPM's): a cylindrical container with a flat
//! bottom or a conical one and a circular orifice at its lowest point, closed by a gate; filled
//! from above, left to come to rest, opened; the discharged mass is recorded against time and the
//! steady mass flow rate fitted to it (repose-lab `hopper`), with Beverloo's prediction beside it.
//!
//! No standard fixes a hopper's dimensions, so the container and the orifice are required keys.
//!
//! Geometry, with the orifice plane at z = 0 and the axis the z axis (`R` the container radius,
//! `r` the orifice radius, `θ` = `cone_half_angle` from the vertical, `z_c` the cone's height
//! `(R − r) / tan θ`, 0 for a flat bottom, `H` = `container_height`):
//!
//! | wall | geometry |
//! |---|---|
//! | `hopper-floor` (flat) | flat ring from r to R at z = 0, touched from both sides |
//! | `hopper-cone` (cone) | cone frustum from r at z = 0 to R at z = z_c, particles inside |
//! | `hopper-wall` | cylinder of R from z_c to z_c + H, particles inside |
//! | `hopper-gate` | disk of r + 1 mm at z = 0, closing the orifice; taken away to open it |
//!
//! The particles come from a factory in the top fifth of the cylinder (`HOPPER_FILL_FRACTION`),
//! at `rate` per second from t = 0, clear of the walls; a sink deletes the bodies whose centre
//! falls one orifice diameter below the orifice (at least 20 mm): out of the hopper, in free fall.

use glam::DVec3;
use repose_dem::ids::MaterialId;
use repose_dem::region::Region;
use repose_dem::walls::{Cone, Cylinder, Disk, GeometryError, Side, WallGeometry};
use repose_dem::world::Wall;
use serde::{Deserialize, Serialize};

use crate::document::join;
use crate::errors::ErrorKind;
use crate::problems::{Problems, exact, positive};
use crate::read::Partial;
use crate::schema::{MixSpec, RestSpec};
use crate::units::{Angle, Length, Rate, Time};

use super::checks::{check_duration, check_fill};
use super::{GATE_OVERLAP, RestCriterion};

/// Name of the flat floor (no `cone_half_angle`).
pub const HOPPER_FLOOR_WALL: &str = "hopper-floor";
/// Name of the conical bottom.
pub const HOPPER_CONE_WALL: &str = "hopper-cone";
/// Name of the cylindrical wall.
pub const HOPPER_CYLINDER_WALL: &str = "hopper-wall";
/// Name of the gate closing the orifice.
pub const HOPPER_GATE_WALL: &str = "hopper-gate";
/// Name of the factory that fills the hopper.
pub const HOPPER_FACTORY: &str = "hopper_discharge.fill";
/// Name of the sink below the orifice.
pub const HOPPER_SINK: &str = "hopper_discharge.below-orifice";
/// The factory fills from the top fifth of the cylinder [-].
pub const HOPPER_FILL_FRACTION: f64 = 0.2;
/// Least depth of the sink below the orifice [m].
pub const HOPPER_SINK_DEPTH: f64 = 0.02;

/// `hopper_discharge.beverloo = { c, k }`: the constants of Beverloo's correlation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeverlooSpec {
    /// Discharge coefficient C, > 0 (default 0.58, Beverloo, Leniger & van de Velde 1961) [-].
    #[serde(default = "default_beverloo_c")]
    pub c: f64,
    /// Empty-annulus coefficient k, ≥ 0 (default 1.4, Beverloo et al. 1961) [-].
    #[serde(default = "default_beverloo_k")]
    pub k: f64,
}

impl Default for BeverlooSpec {
    fn default() -> Self {
        Self {
            c: default_beverloo_c(),
            k: default_beverloo_k(),
        }
    }
}

fn default_beverloo_c() -> f64 {
    0.58
}
fn default_beverloo_k() -> f64 {
    1.4
}

/// `[experiment.hopper_discharge]`: see the module's documentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HopperDischargeSpec {
    /// Inner diameter of the cylindrical container, > the orifice (required) [m].
    pub container_diameter: Length,
    /// Height of the cylindrical part, > 0 (required) [m].
    pub container_height: Length,
    /// Diameter of the circular orifice, > 0 (required) [m].
    pub outlet_diameter: Length,
    /// Half-angle of a conical bottom from the vertical, in (0°, 90°); a flat bottom when absent
    /// [rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cone_half_angle: Option<Angle>,
    /// Particles to fill in, ≥ 1 (default 2000) [-].
    #[serde(default = "default_count")]
    pub count: u64,
    /// Particles made per second, > 0 (default 4000) [1/s].
    #[serde(default = "default_rate")]
    pub rate: Rate,
    /// The particles: shapes, materials and number fractions, as a factory's `mix` (required).
    pub mix: Vec<MixSpec>,
    /// Name of the material of the walls (required).
    pub wall_material: String,
    /// When the particles count as at rest (before the gate opens; and the flow has stopped).
    #[serde(default)]
    pub rest: RestSpec,
    /// Longest time for the fill and its coming to rest, from t = 0, > 0 (default 3 s) [s].
    #[serde(default = "default_fill_limit")]
    pub fill_time_limit: Time,
    /// Longest time for the discharge once the gate is open, > 0 (default 5 s) [s].
    #[serde(default = "default_discharge_limit")]
    pub discharge_time_limit: Time,
    /// Interval between samples of the discharged mass, > 0 (default 5 ms) [s].
    #[serde(default = "default_sample_every")]
    pub sample_every: Time,
    /// The steady part of the discharge as fractions of the final discharged mass,
    /// 0 ≤ from < to ≤ 1 (default [0.2, 0.8]) [-].
    #[serde(default = "default_steady_window")]
    pub steady_window: [f64; 2],
    /// Beverloo's constants for the prediction beside the measured rate.
    #[serde(default)]
    pub beverloo: BeverlooSpec,
}

fn default_count() -> u64 {
    2000
}
fn default_rate() -> Rate {
    Rate::new(4000.0)
}
fn default_fill_limit() -> Time {
    Time::new(3.0)
}
fn default_discharge_limit() -> Time {
    Time::new(5.0)
}
fn default_sample_every() -> Time {
    Time::new(0.005)
}
fn default_steady_window() -> [f64; 2] {
    [0.2, 0.8]
}

/// The hopper, resolved: SI values, and where its walls, factory and sink are in the built case.
/// z = 0 is the orifice plane; the axis is the z axis.
#[derive(Clone, Debug, PartialEq)]
pub struct HopperDischarge {
    /// Radius of the container [m].
    pub container_radius: f64,
    /// Height of the cylindrical part [m].
    pub container_height: f64,
    /// Radius of the orifice [m].
    pub outlet_radius: f64,
    /// Half-angle of the cone from the vertical; `None` for a flat bottom [rad].
    pub cone_half_angle: Option<f64>,
    /// z of the cylinder's bottom: the top of the cone, or 0 [m].
    pub cylinder_bottom_z: f64,
    /// Index in `world.walls` of the gate.
    pub gate_wall: usize,
    /// Indices in `world.walls` of the floor or cone, and the cylinder.
    pub walls: Vec<usize>,
    /// Material of the walls.
    pub wall_material: MaterialId,
    /// Index in `Case::factories` of the filling factory.
    pub factory: usize,
    /// Index in `Case::sinks` of the sink below the orifice.
    pub sink: usize,
    /// z below which bodies are deleted [m].
    pub sink_z: f64,
    /// Particles filled in [-].
    pub count: usize,
    /// Particles made per second [1/s].
    pub rate: f64,
    /// When the particles count as at rest.
    pub rest: RestCriterion,
    /// Longest fill [s].
    pub fill_time_limit: f64,
    /// Longest discharge [s].
    pub discharge_time_limit: f64,
    /// Interval between samples of the discharged mass [s].
    pub sample_every: f64,
    /// The steady part, fractions of the final discharged mass [-].
    pub steady_window: [f64; 2],
    /// Beverloo's C and k [-].
    pub beverloo: [f64; 2],
}

impl HopperDischarge {
    /// The region the factory fills from: the top fifth of the cylinder.
    pub fn fill_region(&self) -> Region {
        let length = HOPPER_FILL_FRACTION * self.container_height;
        Region::Cylinder {
            base_centre: DVec3::new(
                0.0,
                0.0,
                self.cylinder_bottom_z + self.container_height - length,
            ),
            axis: DVec3::Z,
            radius: self.container_radius,
            length,
        }
    }
}

/// The names of the walls the hopper makes, in the order they are added.
pub fn hopper_wall_names(spec: &HopperDischargeSpec) -> Vec<&'static str> {
    let bottom = match spec.cone_half_angle {
        Some(_) => HOPPER_CONE_WALL,
        None => HOPPER_FLOOR_WALL,
    };
    vec![bottom, HOPPER_CYLINDER_WALL, HOPPER_GATE_WALL]
}

/// The resolved hopper and its walls, which go into `world.walls` from index `first_wall`.
/// The factory and sink indices are set to 0; the build places them ([`super::Experiment::place`]).
///
/// # Errors
/// A wall geometry that cannot be built (ranges are checked before, so this is not expected).
pub(crate) fn expand_hopper(
    spec: &HopperDischargeSpec,
    wall_material: MaterialId,
    first_wall: usize,
) -> Result<(HopperDischarge, Vec<Wall>), GeometryError> {
    let big_r = 0.5 * spec.container_diameter.si();
    let r = 0.5 * spec.outlet_diameter.si();
    let height = spec.container_height.si();
    let theta = spec.cone_half_angle.map(|a| a.si());
    let z_c = theta.map_or(0.0, |t| (big_r - r) / t.tan());
    let mut walls = Vec::new();
    let mut push = |name: &str, geometry: WallGeometry| {
        walls.push(Wall::new(name, wall_material, geometry));
        first_wall + walls.len() - 1
    };
    let bottom = match theta {
        // Both sides: nothing should come under it, but a one-sided ring would pull through
        // whatever did.
        None => push(
            HOPPER_FLOOR_WALL,
            WallGeometry::Cone(Cone::new(DVec3::ZERO, DVec3::Z, r, big_r, 0.0, Side::Both)?),
        ),
        Some(_) => push(
            HOPPER_CONE_WALL,
            WallGeometry::Cone(Cone::new(
                DVec3::ZERO,
                DVec3::Z,
                r,
                big_r,
                z_c,
                Side::Inner,
            )?),
        ),
    };
    let at = DVec3::new(0.0, 0.0, z_c);
    let cylinder = Cylinder::new(at, DVec3::Z, big_r, height, Side::Inner)?;
    let wall = push(HOPPER_CYLINDER_WALL, WallGeometry::Cylinder(cylinder));
    let gate = Disk::new(DVec3::ZERO, DVec3::Z, r + GATE_OVERLAP)?;
    let gate_wall = push(HOPPER_GATE_WALL, WallGeometry::Disk(gate));
    let resolved = HopperDischarge {
        container_radius: big_r,
        container_height: height,
        outlet_radius: r,
        cone_half_angle: theta,
        cylinder_bottom_z: z_c,
        gate_wall,
        walls: vec![bottom, wall],
        wall_material,
        factory: 0,
        sink: 0,
        sink_z: -(2.0 * r).max(HOPPER_SINK_DEPTH),
        count: usize::try_from(spec.count).unwrap_or(usize::MAX),
        rate: spec.rate.si(),
        rest: RestCriterion::of(&spec.rest),
        fill_time_limit: spec.fill_time_limit.si(),
        discharge_time_limit: spec.discharge_time_limit.si(),
        sample_every: spec.sample_every.si(),
        steady_window: spec.steady_window,
        beverloo: [spec.beverloo.c, spec.beverloo.k],
    };
    Ok((resolved, walls))
}

/// Checks the section's values (references to materials and shapes are checked with the rest).
pub(crate) fn check_hopper(f: &HopperDischargeSpec, p: &Partial, out: &mut Problems<'_, '_>) {
    let key = "experiment.hopper_discharge";
    let k = |name: &str| join(key, name);
    let (big_d, d) = (f.container_diameter.si(), f.outlet_diameter.si());
    for (name, v) in [
        ("container_diameter", big_d),
        ("container_height", f.container_height.si()),
        ("outlet_diameter", d),
    ] {
        out.positive(k(name), v, "m", None);
    }
    if positive(big_d) && positive(d) && d >= big_d {
        out.error(
            ErrorKind::OutOfRange,
            k("outlet_diameter"),
            format!(
                "outlet_diameter = {} m is not below container_diameter = {} m: the orifice \
                 is a hole in the container's bottom",
                exact(d),
                exact(big_d)
            ),
            Some("make the orifice narrower than the container".to_string()),
        );
    }
    if let Some(a) = f.cone_half_angle {
        let deg = a.si().to_degrees();
        out.range(
            a.si() > 0.0 && deg < 90.0,
            k("cone_half_angle"),
            deg,
            "between 0 and 90 degrees, exclusive (from the vertical)",
            Some("leave cone_half_angle out for a flat bottom"),
        );
    }
    check_fill(
        key,
        f.count,
        f.rate.si(),
        &f.mix,
        &f.wall_material,
        &f.rest,
        out,
    );
    let limits = [
        ("fill_time_limit", f.fill_time_limit.si()),
        ("discharge_time_limit", f.discharge_time_limit.si()),
        ("sample_every", f.sample_every.si()),
    ];
    for (name, v) in limits {
        out.positive(k(name), v, "s", None);
    }
    let [from, to] = f.steady_window;
    if !(0.0 <= from && from < to && to <= 1.0) {
        out.error(
            ErrorKind::OutOfRange,
            k("steady_window"),
            format!(
                "steady_window = [{}, {}] is out of range: it must be two fractions of the \
                 discharged mass with 0 <= from < to <= 1",
                exact(from),
                exact(to)
            ),
            Some("the default [0.2, 0.8] leaves out the start-up and the tail".to_string()),
        );
    }
    let bk = k("beverloo");
    out.positive(
        join(&bk, "c"),
        f.beverloo.c,
        "",
        Some("Beverloo et al. (1961) give 0.58; Nedderman (1992) 0.55 to 0.65"),
    );
    out.non_negative(
        join(&bk, "k"),
        f.beverloo.k,
        "",
        Some("Beverloo et al. (1961) give 1.4; Nedderman (1992) 1 to 3"),
    );
    check_duration(
        key,
        f.fill_time_limit.si() + f.discharge_time_limit.si(),
        "fill_time_limit + discharge_time_limit",
        p,
        out,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(extra: &str) -> HopperDischargeSpec {
        toml::from_str(&format!(
            "container_diameter = \"100 mm\"\ncontainer_height = \"150 mm\"\n\
             outlet_diameter = \"20 mm\"\nwall_material = \"steel\"\nmix = []\n{extra}"
        ))
        .unwrap()
    }

    /// A flat bottom: a ring from the orifice to the container at z = 0, the cylinder on it,
    /// the gate closing the orifice; a sphere resting on the ring is pushed up, one over the
    /// orifice falls through once the gate is gone.
    #[test]
    fn a_flat_hopper_is_a_ring_a_cylinder_and_a_gate() {
        let s = spec("");
        assert_eq!(
            hopper_wall_names(&s),
            ["hopper-floor", "hopper-wall", "hopper-gate"]
        );
        let (h, walls) = expand_hopper(&s, MaterialId(0), 1).unwrap();
        assert_eq!((h.walls.clone(), h.gate_wall), (vec![1, 2], 3));
        assert_eq!((h.cylinder_bottom_z, h.outlet_radius), (0.0, 0.01));
        let floor = &walls[0].geometry;
        let t = floor.touch(0, DVec3::new(0.03, 0.0, 0.002), 0.003).unwrap();
        assert!((t.normal - DVec3::Z).length() < 1e-12);
        assert!(floor.touch(0, DVec3::new(0.0, 0.0, 0.002), 0.003).is_none());
        let gate = &walls[2].geometry;
        assert!(gate.touch(0, DVec3::new(0.0, 0.0, 0.002), 0.003).is_some());
        assert_eq!(h.sink_z, -0.02);
        // The fill region: the top fifth of the cylinder.
        let Region::Cylinder {
            base_centre,
            length,
            ..
        } = h.fill_region()
        else {
            panic!("a cylinder")
        };
        assert!((base_centre.z - 0.12).abs() < 1e-12 && (length - 0.03).abs() < 1e-12);
    }

    /// A 30° cone from the 10 mm orifice radius to the 50 mm container radius rises
    /// 40 mm / tan 30° = 69.28 mm; the cylinder stands on it.
    #[test]
    fn a_cone_lifts_the_cylinder_to_its_top() {
        let s = spec("cone_half_angle = \"30 deg\"");
        let (h, walls) = expand_hopper(&s, MaterialId(0), 0).unwrap();
        let z_c = 0.04 / (30f64.to_radians()).tan();
        assert!((h.cylinder_bottom_z - z_c).abs() < 1e-12 && (z_c - 0.06928).abs() < 1e-5);
        let WallGeometry::Cone(c) = &walls[0].geometry else {
            panic!("a cone")
        };
        assert_eq!(
            (c.radius_bottom(), c.radius_top(), c.side()),
            (0.01, 0.05, Side::Inner)
        );
        let WallGeometry::Cylinder(y) = &walls[1].geometry else {
            panic!("a cylinder")
        };
        assert!((y.base_centre().z - z_c).abs() < 1e-12);
        assert_eq!(hopper_wall_names(&s)[0], "hopper-cone");
    }
}
