//! The lifting cylinder's apparatus (`[experiment.lifting_cylinder]`): the static angle of repose
//! of the heap a lifted cylinder leaves on its base, the "cylinder lift" test of DEM calibration
//! kits (Grima & Wypych 2011, Granular Matter 13:127–132; Roessler & Katterfeld 2018, Powder
//! Technology, "Scaling of the angle of repose test...", who show that the angle depends on the
//! lifting speed and is invariant to the test's size only for slow lifting).
//!
//! Geometry, with the base surface at z = 0 and the cylinder's axis the z axis
//! (`D` = `cylinder_diameter`, `H` = `cylinder_height`):
//!
//! | wall | geometry |
//! |---|---|
//! | `plate` (base = plate) | disk of `plate_radius` at z = 0 |
//! | `floor` (base = floor) | the plane z = 0 |
//! | `cylinder` | cylinder of radius D/2 from z = 0 to H, touched from both sides; lifted at `lift_speed` by the lab, and taken away once its rim is above every particle |
//!
//! The particles come from a factory that places `count` of them inside the cylinder (radius
//! D/2, from z = 0 to H), clear of each other and of the walls, at once at t = 0 or at `rate`
//! per second from t = 0, so that they fall into place; a sink deletes the bodies whose centre falls below z = −50 mm (those that
//! rolled off a plate). Every wall is of `wall_material`.

use glam::DVec3;
use repose_dem::ids::MaterialId;
use repose_dem::region::Region;
use repose_dem::walls::{Cylinder, Disk, GeometryError, Plane, Side, WallGeometry};
use repose_dem::world::Wall;

use super::{PLATE_WALL, RestCriterion, SINK_DEPTH};
use crate::document::join;
use crate::errors::ErrorKind;
use crate::mix::check_mix;
use crate::problems::{Problems, exact, num, positive};
use crate::read::Partial;
use crate::schema::{CylinderBase, LiftingCylinderSpec};

/// Name of the floor (base = floor).
pub const FLOOR_WALL: &str = "floor";
/// Name of the cylinder wall.
pub const CYLINDER_WALL: &str = "cylinder";
/// Name of the factory that fills the cylinder.
pub const FILL_FACTORY: &str = "lifting_cylinder.fill";
/// Name of the sink below the base.
pub const CYLINDER_SINK: &str = "lifting_cylinder.below-base";

/// The lifting-cylinder test, resolved: every value in SI units, and where its walls, factory
/// and sink are in the built case. z = 0 is the base surface; the cylinder's axis is the z axis.
#[derive(Clone, Debug, PartialEq)]
pub struct LiftingCylinder {
    /// Inner radius of the cylinder [m].
    pub cylinder_radius: f64,
    /// Height of the cylinder [m].
    pub cylinder_height: f64,
    /// What the heap forms on.
    pub base: CylinderBase,
    /// Radius of the plate; with a floor, the radius within which the heap is measured (ten
    /// cylinder diameters, so that it never limits the heap) [m].
    pub plate_radius: f64,
    /// Index in `world.walls` of the cylinder.
    pub cylinder_wall: usize,
    /// Index in `world.walls` of the base (the plate or the floor).
    pub base_wall: usize,
    /// Material of every wall of the experiment.
    pub wall_material: MaterialId,
    /// Index in `Case::factories` of the factory that fills the cylinder.
    pub factory: usize,
    /// Index in `Case::sinks` of the sink below the base.
    pub sink: usize,
    /// z below which bodies are deleted [m].
    pub sink_z: f64,
    /// Particles to fill the cylinder with [-].
    pub count: usize,
    /// Particles made per second from t = 0; all at once at t = 0 when `None` [1/s].
    pub rate: Option<f64>,
    /// Speed the cylinder is lifted at [m/s].
    pub lift_speed: f64,
    /// When the particles count as at rest (after the fill, before the heap is measured).
    pub rest: RestCriterion,
    /// Longest time for the particles to settle in the cylinder, from t = 0 [s].
    pub fill_time_limit: f64,
    /// Longest time for the lift [s].
    pub lift_time_limit: f64,
    /// Longest time for the heap to come to rest once the cylinder is clear [s].
    pub settle_time_limit: f64,
}

impl LiftingCylinder {
    /// The inside of the cylinder, as the fill factory's region.
    pub fn fill_region(&self) -> Region {
        Region::Cylinder {
            base_centre: DVec3::ZERO,
            axis: DVec3::Z,
            radius: self.cylinder_radius,
            length: self.cylinder_height,
        }
    }
}

/// The names of the walls the test makes, in the order they are added.
pub fn lifting_cylinder_wall_names(spec: &LiftingCylinderSpec) -> Vec<&'static str> {
    let base = match spec.base {
        CylinderBase::Floor => FLOOR_WALL,
        CylinderBase::Plate => PLATE_WALL,
    };
    vec![base, CYLINDER_WALL]
}

/// The resolved test and its walls; the walls go into `world.walls` from index `first_wall`.
/// Its factory and sink are placed by the build.
///
/// # Errors
/// A wall geometry that cannot be built (ranges are checked before, so this is not expected).
pub(crate) fn expand_lifting_cylinder(
    spec: &LiftingCylinderSpec,
    wall_material: MaterialId,
    first_wall: usize,
) -> Result<(LiftingCylinder, Vec<Wall>), GeometryError> {
    let radius = 0.5 * spec.cylinder_diameter.si();
    let height = spec.cylinder_height_si();
    let names = lifting_cylinder_wall_names(spec);
    let base_geometry = match spec.base {
        CylinderBase::Floor => WallGeometry::Plane(Plane::new(DVec3::ZERO, DVec3::Z)?),
        CylinderBase::Plate => {
            WallGeometry::Disk(Disk::new(DVec3::ZERO, DVec3::Z, spec.plate_radius_si())?)
        }
    };
    // Both sides: particles that spread out under the rising rim must not be pulled inside.
    let cylinder = Cylinder::new(DVec3::ZERO, DVec3::Z, radius, height, Side::Both)?;
    let walls = vec![
        Wall::new(names[0], wall_material, base_geometry),
        Wall::new(names[1], wall_material, WallGeometry::Cylinder(cylinder)),
    ];
    let resolved = LiftingCylinder {
        cylinder_radius: radius,
        cylinder_height: height,
        base: spec.base,
        plate_radius: match spec.base {
            CylinderBase::Floor => 20.0 * radius,
            CylinderBase::Plate => spec.plate_radius_si(),
        },
        base_wall: first_wall,
        cylinder_wall: first_wall + 1,
        wall_material,
        factory: 0,
        sink: 0,
        sink_z: -SINK_DEPTH,
        count: usize::try_from(spec.count).unwrap_or(usize::MAX),
        rate: spec.rate.map(|r| r.si()),
        lift_speed: spec.lift_speed.si(),
        rest: RestCriterion::of(&spec.rest),
        fill_time_limit: spec.fill_time_limit.si(),
        lift_time_limit: spec.lift_time_limit_si(),
        settle_time_limit: spec.settle_time_limit.si(),
    };
    Ok((resolved, walls))
}

/// Checks `[experiment.lifting_cylinder]`'s ranges (its references are checked with the
/// funnel's, through [`super::Chosen`]).
pub(crate) fn check(c: &LiftingCylinderSpec, p: &Partial, out: &mut Problems<'_, '_>) {
    let key = "experiment.lifting_cylinder";
    let k = |name: &str| join(key, name);
    let diameter = c.cylinder_diameter.si();
    out.positive(
        k("cylinder_diameter"),
        diameter,
        "m",
        Some("the inner diameter of the cylinder, several particle lengths wide"),
    );
    if let Some(h) = c.cylinder_height {
        out.positive(
            k("cylinder_height"),
            h.si(),
            "m",
            Some("twice the diameter is usual"),
        );
    }
    if let Some(r) = c.plate_radius {
        out.positive(k("plate_radius"), r.si(), "m", None);
        if c.base == CylinderBase::Floor {
            out.warn(
                k("plate_radius"),
                "plate_radius is used only with base = \"plate\"; it is ignored on a floor",
                None,
            );
        } else if positive(r.si()) && positive(diameter) && r.si() <= 0.5 * diameter {
            out.error(
                ErrorKind::OutOfRange,
                k("plate_radius"),
                format!(
                    "plate_radius = {} m is not wider than the cylinder (radius {} m): the \
                     cylinder must stand on the plate, and the heap spread beyond it",
                    exact(r.si()),
                    num(0.5 * diameter)
                ),
                Some("leave plate_radius out for 1.5 times the cylinder diameter".to_string()),
            );
        }
    }
    if c.count == 0 {
        out.error(
            ErrorKind::OutOfRange,
            k("count"),
            "count = 0 is out of range: the test needs at least 1 particle",
            Some("a heap of a few hundred particles or more".to_string()),
        );
    }
    if let Some(r) = c.rate {
        out.positive(
            k("rate"),
            r.si(),
            "particles per second",
            Some("leave rate out to place every particle at once at t = 0"),
        );
    }
    check_mix(key, &c.mix, out);
    if c.wall_material.trim().is_empty() {
        out.error(
            ErrorKind::OutOfRange,
            k("wall_material"),
            "the wall material's name is empty",
            None,
        );
    }
    out.positive(
        k("lift_speed"),
        c.lift_speed.si(),
        "m/s",
        Some("published lifting-cylinder tests lift at 5 to 50 mm/s"),
    );
    check_lift_speed(c, p, out);
    super::checks::check_rest(key, &c.rest, out);
    let mut limits = vec![
        ("fill_time_limit", c.fill_time_limit.si()),
        ("settle_time_limit", c.settle_time_limit.si()),
    ];
    if let Some(t) = c.lift_time_limit {
        limits.push(("lift_time_limit", t.si()));
    }
    for (name, v) in &limits {
        out.positive(k(name), *v, "s", None);
    }
    let total = c.fill_time_limit.si() + c.lift_time_limit_si() + c.settle_time_limit.si();
    super::checks::check_duration(
        key,
        total,
        "fill_time_limit + lift_time_limit + settle_time_limit",
        p,
        out,
    );
}

/// Refuses a lift faster than a particle falls the cylinder's height, `√(2gH)`: the cylinder
/// would leave the column standing in the air, not let it flow out from under the rim, and the
/// heap would be that of a column dropped, not of the test.
fn check_lift_speed(c: &LiftingCylinderSpec, p: &Partial, out: &mut Problems<'_, '_>) {
    let (speed, height) = (c.lift_speed.si(), c.cylinder_height_si());
    let g = p
        .simulation
        .as_ref()
        .map_or(9.81, |s| crate::units::si3(&s.gravity).length());
    let fall = (2.0 * g * height).sqrt();
    if positive(speed) && positive(height) && positive(fall) && speed > fall {
        out.error(
            ErrorKind::OutOfRange,
            join("experiment.lifting_cylinder", "lift_speed"),
            format!(
                "lift_speed = {} m/s is faster than a particle falls the cylinder's height: \
                 √(2gH) = {} m/s for H = {} m, so the cylinder would leave the particles \
                 standing in the air",
                exact(speed),
                num(fall),
                num(height)
            ),
            Some(format!(
                "at most {} m/s; published lifting-cylinder tests lift at 5 to 50 mm/s",
                num(fall)
            )),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(extra: &str) -> LiftingCylinderSpec {
        toml::from_str(&format!("wall_material = \"steel\"\nmix = []\n{extra}")).unwrap()
    }

    /// With the defaults, a 100 mm cylinder 200 mm high stands on a 150 mm plate; its fill
    /// region is its inside; the lift may take 1.5 × 200 mm at 10 mm/s = 30 s.
    #[test]
    fn the_defaults_give_a_cylinder_twice_as_high_as_wide_on_a_plate() {
        let (c, walls) = expand_lifting_cylinder(&spec(""), MaterialId(0), 3).unwrap();
        assert_eq!((c.base_wall, c.cylinder_wall), (3, 4));
        assert_eq!((c.cylinder_radius, c.cylinder_height), (0.05, 0.2));
        assert!((c.plate_radius - 0.15).abs() < 1e-15);
        assert!((c.lift_time_limit - 30.0).abs() < 1e-12);
        let WallGeometry::Cylinder(cyl) = &walls[1].geometry else {
            panic!("a cylinder")
        };
        assert_eq!(
            (cyl.radius(), cyl.length(), cyl.side()),
            (0.05, 0.2, Side::Both)
        );
        let WallGeometry::Disk(d) = &walls[0].geometry else {
            panic!("a plate")
        };
        // 1.5 × 0.1 m, to the rounding of the product.
        assert_eq!(d.centre().z, 0.0);
        assert!((d.radius() - 0.15).abs() < 1e-15);
        assert_eq!(walls[0].name, "plate");
    }

    #[test]
    fn a_floor_is_an_unbounded_plane() {
        let s =
            spec("base = \"floor\"\ncylinder_diameter = \"40 mm\"\ncylinder_height = \"60 mm\"");
        assert_eq!(lifting_cylinder_wall_names(&s), ["floor", "cylinder"]);
        let (c, walls) = expand_lifting_cylinder(&s, MaterialId(0), 0).unwrap();
        assert!(matches!(walls[0].geometry, WallGeometry::Plane(_)));
        assert_eq!((c.cylinder_radius, c.cylinder_height), (0.02, 0.06));
        assert!(c.plate_radius > 10.0 * c.cylinder_radius);
    }
}
