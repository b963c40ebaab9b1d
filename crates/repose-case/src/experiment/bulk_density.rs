//! `[experiment.bulk_density]`: the loose bulk density by the container method of ISO 17828:2015
//! (solid biofuels, determination of bulk density; it replaced EN 15103:2009): a cylindrical
//! measuring container is filled by pouring the particles from a fixed height above its rim until
//! they heap over it, optionally dropped onto a board a number of times (the shocks), struck off
//! level with its rim, and its content weighed: `ρ_b = M / V` (repose-lab `bulk::struck_off`).
//!
//! Defaults are the standard's small container (for pellets and other fuels of nominal top size
//! up to 12 mm): 5 L, inner diameter 167 mm, inner height 228 mm; the pour from 200 to 300 mm above
//! the rim (250 mm here); the shock, a free drop of the filled container from 150 mm onto a wooden
//! board (the standard does it three times; `shocks = 3`), after which the container is refilled
//! to full before it is struck off (here: `refill_count` more particles poured from the same
//! place, by default a fifth of `count`). Without shocks (the default) the result is the poured,
//! loose bulk density the paper's Table 1 reports. The measurement refuses a bed that does not
//! reach the rim.
//!
//! Geometry, with the container's floor at z = 0 and its axis the z axis (`R` its radius, `H` its
//! height):
//!
//! | wall | geometry |
//! |---|---|
//! | `container-floor` | disk of R at z = 0 |
//! | `container-wall` | cylinder of R from z = 0 to H, touched from both sides (the overflow runs down its outside) |
//!
//! The particles come from a factory in a cylinder of `pour_diameter`, `POUR_REGION_DEPTH` deep,
//! whose bottom is `pour_height` above the rim, at `rate` per second from t = 0; a sink deletes
//! the bodies whose centre falls 50 mm below the floor (the overflow).

use glam::DVec3;
use repose_dem::ids::MaterialId;
use repose_dem::region::Region;
use repose_dem::walls::{Cylinder, Disk, GeometryError, Side, WallGeometry};
use repose_dem::world::Wall;
use serde::{Deserialize, Serialize};

use crate::document::join;
use crate::errors::ErrorKind;
use crate::problems::{Problems, positive};
use crate::read::Partial;
use crate::schema::{MixSpec, RestSpec};
use crate::units::{Length, Rate, Time};

use super::checks::{check_duration, check_fill};
use super::{RestCriterion, SINK_DEPTH};

/// Name of the container's floor.
pub const BULK_FLOOR_WALL: &str = "container-floor";
/// Name of the container's wall.
pub const BULK_CYLINDER_WALL: &str = "container-wall";
/// Name of the pouring factory.
pub const BULK_FACTORY: &str = "bulk_density.pour";
/// Name of the sink below the floor.
pub const BULK_SINK: &str = "bulk_density.overflow";
/// Depth of the pouring factory's region [m].
pub const POUR_REGION_DEPTH: f64 = 0.1;

/// `[experiment.bulk_density]`: see the module's documentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BulkDensitySpec {
    /// Inner diameter of the container, > 0 (default 167 mm, ISO 17828's small container) [m].
    #[serde(default = "default_diameter")]
    pub container_diameter: Length,
    /// Inner height of the container, > 0 (default 228 mm, ISO 17828's small container) [m].
    #[serde(default = "default_height")]
    pub container_height: Length,
    /// Height of the pour's bottom above the rim, > 0 (default 250 mm: ISO 17828 pours from 200
    /// to 300 mm) [m].
    #[serde(default = "default_pour_height")]
    pub pour_height: Length,
    /// Diameter of the pour, > 0 and at most the container's (default half the container's) [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pour_diameter: Option<Length>,
    /// Particles poured, ≥ 1 (required: enough to heap over the rim) [-].
    pub count: u64,
    /// Particles poured per second, > 0 (default 4000) [1/s].
    #[serde(default = "default_rate")]
    pub rate: Rate,
    /// The particles: shapes, materials and number fractions, as a factory's `mix` (required).
    pub mix: Vec<MixSpec>,
    /// Name of the material of the container (required).
    pub wall_material: String,
    /// Shocks: the filled container dropped onto a board, ≥ 0 (default 0; ISO 17828 gives 3)
    /// [-].
    #[serde(default)]
    pub shocks: u32,
    /// Drop height of a shock, > 0 (default 150 mm, ISO 17828's) [m].
    #[serde(default = "default_shock_height")]
    pub shock_height: Length,
    /// Particles poured after the shocks to fill the container to full again, ≥ 0 and at most
    /// `count` (default a fifth of `count` with shocks; only with shocks) [-].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refill_count: Option<u64>,
    /// Top-ups when the bed is short of the rim after the last pour, 0 to 20 (default 3): each
    /// pours `refill_count` more (a fifth of `count` without a refill) from the same place and
    /// lets it come to rest, as the standard pours until a cone stands over the rim [-].
    #[serde(default = "default_top_ups")]
    pub top_ups: u32,
    /// When the particles count as at rest (after the pour, after each shock).
    #[serde(default)]
    pub rest: RestSpec,
    /// Longest time for the pour and its coming to rest, from t = 0, > 0 (default 3 s) [s].
    #[serde(default = "default_fill_limit")]
    pub fill_time_limit: Time,
    /// Longest time for the bed to come to rest after a shock, > 0 (default 1 s) [s].
    #[serde(default = "default_settle_limit")]
    pub settle_time_limit: Time,
}

fn default_diameter() -> Length {
    Length::new(0.167)
}
fn default_height() -> Length {
    Length::new(0.228)
}
fn default_pour_height() -> Length {
    Length::new(0.25)
}
fn default_rate() -> Rate {
    Rate::new(4000.0)
}
fn default_shock_height() -> Length {
    Length::new(0.15)
}
fn default_fill_limit() -> Time {
    Time::new(3.0)
}
fn default_settle_limit() -> Time {
    Time::new(1.0)
}

/// The test, resolved: SI values, and where its walls, factory and sink are in the built case.
/// z = 0 is the container's floor; the axis is the z axis.
#[derive(Clone, Debug, PartialEq)]
pub struct BulkDensity {
    /// Inner radius of the container [m].
    pub container_radius: f64,
    /// Inner height of the container [m].
    pub container_height: f64,
    /// Height of the pour's bottom above the rim [m].
    pub pour_height: f64,
    /// Radius of the pour [m].
    pub pour_radius: f64,
    /// Indices in `world.walls` of the floor and the wall.
    pub walls: Vec<usize>,
    /// Material of the container.
    pub wall_material: MaterialId,
    /// Index in `Case::factories` of the pour.
    pub factory: usize,
    /// Index in `Case::sinks` of the sink below the floor.
    pub sink: usize,
    /// z below which bodies are deleted [m].
    pub sink_z: f64,
    /// Particles poured [-].
    pub count: usize,
    /// Particles poured per second [1/s].
    pub rate: f64,
    /// Shocks [-].
    pub shocks: u32,
    /// Drop height of a shock [m].
    pub shock_height: f64,
    /// Particles poured after the shocks (0: no refill) [-].
    pub refill_count: usize,
    /// Top-ups at most while the bed is short of the rim [-].
    pub top_ups: u32,
    /// Particles poured by each top-up [-].
    pub top_up_count: usize,
    /// When the particles count as at rest.
    pub rest: RestCriterion,
    /// Longest pour [s].
    pub fill_time_limit: f64,
    /// Longest settling after a shock [s].
    pub settle_time_limit: f64,
}

impl BulkDensity {
    /// The longest the phases may take: the pour, then per shock the fall (in Earth's gravity)
    /// and the settling, then the refill [s].
    pub fn time_limit(&self) -> f64 {
        phases_time_limit(
            self.fill_time_limit,
            self.shocks,
            self.shock_height,
            self.settle_time_limit,
            self.refill_count > 0,
        )
    }

    /// The region the pour comes from.
    pub fn pour_region(&self) -> Region {
        Region::Cylinder {
            base_centre: DVec3::new(0.0, 0.0, self.container_height + self.pour_height),
            axis: DVec3::Z,
            radius: self.pour_radius,
            length: POUR_REGION_DEPTH,
        }
    }
}

fn default_top_ups() -> u32 {
    DEFAULT_TOP_UPS
}

/// Top-ups at most by default.
pub const DEFAULT_TOP_UPS: u32 = 3;

/// Top-ups at most that a case may ask for.
pub const MAX_TOP_UPS: u32 = 20;

/// The particles poured after the shocks: `refill_count`, by default a fifth of `count` (rounded
/// up) when there are shocks; none without shocks.
pub fn refill_count(spec: &BulkDensitySpec) -> u64 {
    match (spec.shocks, spec.refill_count) {
        (0, _) => 0,
        (_, Some(n)) => n,
        (_, None) => a_fifth_of_count(spec),
    }
}

/// A fifth of `count`, rounded up: the refill's and the top-ups' default, as ISO 17828 refills.
fn a_fifth_of_count(spec: &BulkDensitySpec) -> u64 {
    spec.count.div_ceil(5)
}

/// The particles each top-up pours: the refill's, or without a refill a fifth of `count`.
pub fn top_up_count(spec: &BulkDensitySpec) -> u64 {
    match refill_count(spec) {
        0 => a_fifth_of_count(spec),
        n => n,
    }
}

/// The longest the phases may take, from a case file's section before it is resolved (for the
/// check of `simulation.duration`): as [`BulkDensity::time_limit`] [s].
pub(crate) fn spec_time_limit(spec: &BulkDensitySpec) -> f64 {
    phases_time_limit(
        spec.fill_time_limit.si(),
        spec.shocks,
        spec.shock_height.si(),
        spec.settle_time_limit.si(),
        refill_count(spec) > 0,
    )
}

/// The pour (`fill` [s]), then per shock the fall from `shock_height` [m] in Earth's gravity and
/// the settling (`settle` [s]), then a second pour when there is a refill [s].
fn phases_time_limit(fill: f64, shocks: u32, shock_height: f64, settle: f64, refill: bool) -> f64 {
    let fall = (2.0 * shock_height / 9.81).sqrt();
    let refill = if refill { fill } else { 0.0 };
    fill + f64::from(shocks) * (fall + settle) + refill
}

/// The names of the walls the test makes, in the order they are added.
pub fn bulk_density_wall_names() -> Vec<&'static str> {
    vec![BULK_FLOOR_WALL, BULK_CYLINDER_WALL]
}

/// The resolved test and its walls, which go into `world.walls` from index `first_wall`.
/// The factory and sink indices are set to 0; the build places them ([`super::Experiment::place`]).
///
/// # Errors
/// A wall geometry that cannot be built (ranges are checked before, so this is not expected).
pub(crate) fn expand_bulk_density(
    spec: &BulkDensitySpec,
    wall_material: MaterialId,
    first_wall: usize,
) -> Result<(BulkDensity, Vec<Wall>), GeometryError> {
    let radius = 0.5 * spec.container_diameter.si();
    let height = spec.container_height.si();
    let floor = Disk::new(DVec3::ZERO, DVec3::Z, radius)?;
    let wall = Cylinder::new(DVec3::ZERO, DVec3::Z, radius, height, Side::Both)?;
    let walls = vec![
        Wall::new(BULK_FLOOR_WALL, wall_material, WallGeometry::Disk(floor)),
        Wall::new(
            BULK_CYLINDER_WALL,
            wall_material,
            WallGeometry::Cylinder(wall),
        ),
    ];
    let resolved = BulkDensity {
        container_radius: radius,
        container_height: height,
        pour_height: spec.pour_height.si(),
        pour_radius: spec.pour_diameter.map_or(0.5 * radius, |d| 0.5 * d.si()),
        walls: vec![first_wall, first_wall + 1],
        wall_material,
        factory: 0,
        sink: 0,
        sink_z: -SINK_DEPTH,
        count: usize::try_from(spec.count).unwrap_or(usize::MAX),
        rate: spec.rate.si(),
        shocks: spec.shocks,
        shock_height: spec.shock_height.si(),
        refill_count: usize::try_from(refill_count(spec)).unwrap_or(usize::MAX),
        top_ups: spec.top_ups,
        top_up_count: usize::try_from(top_up_count(spec)).unwrap_or(usize::MAX),
        rest: RestCriterion::of(&spec.rest),
        fill_time_limit: spec.fill_time_limit.si(),
        settle_time_limit: spec.settle_time_limit.si(),
    };
    Ok((resolved, walls))
}

/// Checks the section's values (references to materials and shapes are checked with the rest).
pub(crate) fn check_bulk_density(f: &BulkDensitySpec, p: &Partial, out: &mut Problems<'_, '_>) {
    let key = "experiment.bulk_density";
    let k = |name: &str| join(key, name);
    let big_d = f.container_diameter.si();
    for (name, v) in [
        ("container_diameter", big_d),
        ("container_height", f.container_height.si()),
        ("pour_height", f.pour_height.si()),
        ("shock_height", f.shock_height.si()),
    ] {
        out.positive(k(name), v, "m", None);
    }
    if let Some(d) = f.pour_diameter {
        let d = d.si();
        out.range(
            positive(d) && (!positive(big_d) || d <= big_d),
            k("pour_diameter"),
            d,
            "> 0 and at most container_diameter (m)",
            Some("the pour falls into the container; the default is half its diameter"),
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
    for (name, v) in [
        ("fill_time_limit", f.fill_time_limit.si()),
        ("settle_time_limit", f.settle_time_limit.si()),
    ] {
        out.positive(k(name), v, "s", None);
    }
    if let Some(n) = f.refill_count {
        if f.shocks == 0 && n > 0 {
            out.error(
                ErrorKind::InvalidValue,
                k("refill_count"),
                "refill_count is the top-up after the shocks, and this test has none".to_string(),
                Some("set shocks (ISO 17828 gives 3) or remove refill_count".to_string()),
            );
        }
        out.range(
            n <= f.count,
            k("refill_count"),
            n as f64,
            "at most count (a top-up of the container after the shocks)",
            Some("ISO 17828 refills the container to full; a fifth of count is the default"),
        );
    }
    out.range(
        f.top_ups <= MAX_TOP_UPS,
        k("top_ups"),
        f64::from(f.top_ups),
        &format!("an integer from 0 to {MAX_TOP_UPS}"),
        Some(&format!(
            "each top-up pours a fifth of count more (refill_count with shocks); \
             {DEFAULT_TOP_UPS} is the default"
        )),
    );
    check_duration(
        key,
        spec_time_limit(f),
        "fill_time_limit + shocks × (fall + settle_time_limit) + fill_time_limit for the refill",
        p,
        out,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The defaults are ISO 17828's small container (5 L: π · 83.5² · 228 mm³ = 4.994 L) and
    /// pour; the pour is centred above the rim.
    #[test]
    fn the_defaults_are_the_standard_container() {
        let s: BulkDensitySpec =
            toml::from_str("count = 100\nwall_material = \"steel\"\nmix = []").unwrap();
        let (b, walls) = expand_bulk_density(&s, MaterialId(0), 2).unwrap();
        let volume = std::f64::consts::PI * b.container_radius.powi(2) * b.container_height;
        assert!((volume * 1e3 - 4.994).abs() < 1e-3, "{volume}");
        assert_eq!((b.shocks, b.shock_height, b.refill_count), (0, 0.15, 0));
        assert_eq!(b.walls, [2, 3]);
        assert_eq!(walls.len(), 2);
        let Region::Cylinder {
            base_centre,
            radius,
            ..
        } = b.pour_region()
        else {
            panic!("a cylinder")
        };
        assert!((base_centre.z - 0.478).abs() < 1e-12);
        assert!((radius - 0.04175).abs() < 1e-12);
        let WallGeometry::Cylinder(c) = &walls[1].geometry else {
            panic!("a cylinder")
        };
        assert_eq!(c.side(), Side::Both);
    }

    /// With shocks the container is refilled, by default with a fifth of the count; the time
    /// limit then holds a second pour.
    #[test]
    fn shocks_bring_a_refill() {
        let text = "count = 101\nwall_material = \"steel\"\nmix = []\nshocks = 3";
        let s: BulkDensitySpec = toml::from_str(text).unwrap();
        let (b, _) = expand_bulk_density(&s, MaterialId(0), 0).unwrap();
        assert_eq!(b.refill_count, 21);
        let fall = (2.0 * 0.15 / 9.81f64).sqrt();
        assert!((b.time_limit() - (3.0 + 3.0 * (fall + 1.0) + 3.0)).abs() < 1e-12);
        let s: BulkDensitySpec = toml::from_str(&format!("{text}\nrefill_count = 0")).unwrap();
        assert_eq!(refill_count(&s), 0);
    }

    /// A top-up pours the refill's count, or a fifth of the count (rounded up) without a refill;
    /// three at most by default.
    #[test]
    fn a_top_up_pours_the_refill_or_a_fifth_of_the_count() {
        let text = "count = 101\nwall_material = \"steel\"\nmix = []";
        let plain: BulkDensitySpec = toml::from_str(text).unwrap();
        let (b, _) = expand_bulk_density(&plain, MaterialId(0), 0).unwrap();
        assert_eq!((b.refill_count, b.top_up_count, b.top_ups), (0, 21, 3));
        let shaken: BulkDensitySpec =
            toml::from_str(&format!("{text}\nshocks = 2\nrefill_count = 40")).unwrap();
        assert_eq!(top_up_count(&shaken), 40);
    }
}
