//! `[experiment.rotating_drum]`: the rotating-drum test (dynamic angle of repose), its schema
//! section, its checks and its apparatus.
//!
//! A horizontal drum (a cylindrical shell and two end walls) turns about its axis at
//! `rotation_speed` from t = 0. A factory above the drum's centre fills it from t = 0, at the
//! rate [`fill_duration`] sets, with `count` particles of `mix`, or with as many as make
//! `fill_fraction` of the drum's volume at a loose packing; after a `warmup`
//! the free surface of the bed is fitted in every frame of a `measure_for` window (the lab crate's
//! `drum` module).
//!
//! Geometry: the drum's axis is the y axis, its centre at (0, 0, R) so that the bottom of the
//! shell touches z = 0; it spans y ∈ [−L/2, L/2] (R = `diameter`/2, L = `length`). Gravity
//! points along −z.
//!
//! | wall | geometry |
//! |---|---|
//! | `drum-shell` | cylinder of radius R from y = −L/2 to L/2, touched from inside |
//! | `drum-front`, `drum-back` | disks of radius R at y = −L/2 and y = L/2 |
//!
//! All three turn about the axis at `rotation_speed` (right-handed about +y: seen with x to the
//! right and z up, the drum turns clockwise). The shell is of `wall_material`, the end walls of
//! `end_wall_material` (default: the same; the GranuDrum's end walls are glass).
//!
//! # Defaults: the GranuDrum
//!
//! The GranuDrum (GranuTools, Awans, Belgium; Lumay et al. 2012, "Measuring the flowing
//! properties of powders and grains", Powder Technology 224, 19–27, and
//! the instrument's documentation) is a drum 84 mm in diameter and 20 mm long between glass side
//! walls, half filled; a camera takes the interface in the cross-section (40 images 1 s apart
//! per speed, GranuTools' application note). The half fill and the transparent side walls are
//! confirmed by GranuTools; 84 × 20 mm fits the University of Birmingham's LIGGGHTS model of the
//! instrument (a box of ±43 mm by 22 mm) but was not read in a specification (docs/case-file.md
//! names the sources).
//!
//! # From a fill fraction to a count
//!
//! `count = round(fill_fraction × π R² L × φ / v̄)`, with v̄ the number-weighted mean volume of
//! the mix's bodies (each shape's volume for its mass: a pellet's class volume) and φ the
//! `loose_packing_fraction`, the solid fraction of the bed as poured (default 0.60: between
//! random loose packing, 0.555 for frictional spheres, Onoda & Liniger 1990, Phys. Rev. Lett. 64,
//! 2727, and the 0.60–0.62 of poured glass beads, Scott & Kilgour 1969, J. Phys. D 2, 863).

use std::f64::consts::PI;

use glam::DVec3;
use repose_dem::ids::MaterialId;
use repose_dem::region::Region;
use repose_dem::walls::{Cylinder, Disk, GeometryError, Side, WallGeometry, WallRotation};
use repose_dem::world::Wall;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::ExpandInputs;
use crate::document::join;
use crate::errors::ErrorKind;
use crate::mix::check_mix;
use crate::problems::{Problems, num, positive};
use crate::read::Partial;
use crate::schema::MixSpec;
use crate::units::{AngularVelocity, Length, Time, parse_quantity};

/// Name of the drum's shell.
pub const SHELL_WALL: &str = "drum-shell";
/// Name of the end wall at y = −L/2.
pub const FRONT_WALL: &str = "drum-front";
/// Name of the end wall at y = L/2.
pub const BACK_WALL: &str = "drum-back";
/// Name of the drum's factory.
pub const DRUM_FACTORY: &str = "rotating_drum.fill";
/// Name of the sink below the drum (bodies that escaped it).
pub const BELOW_DRUM_SINK: &str = "rotating_drum.below-drum";
/// Depth below the drum's bottom at which escaped bodies are deleted [m].
pub const DRUM_SINK_DEPTH: f64 = 0.05;

/// A length of time given as a time (`"2 s"`, or a bare number of seconds) or as revolutions of
/// the drum (`"3 rev"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeOrTurns {
    /// A time [s].
    Time(f64),
    /// A number of revolutions of the drum [-].
    Turns(f64),
}

impl TimeOrTurns {
    /// The time [s] at the angular speed `omega` [rad/s]; revolutions of a drum at rest are
    /// infinite.
    pub fn seconds(self, omega: f64) -> f64 {
        match self {
            TimeOrTurns::Time(t) => t,
            TimeOrTurns::Turns(n) => n * std::f64::consts::TAU / omega.abs(),
        }
    }

    /// The value as given (s or rev), for messages.
    pub fn value(self) -> f64 {
        match self {
            TimeOrTurns::Time(v) | TimeOrTurns::Turns(v) => v,
        }
    }
}

impl Serialize for TimeOrTurns {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            TimeOrTurns::Time(t) => s.serialize_f64(*t),
            TimeOrTurns::Turns(n) => s.serialize_str(&format!("{n} rev")),
        }
    }
}

impl<'de> Deserialize<'de> for TimeOrTurns {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(f64),
            Text(String),
        }
        let expected = "a time (\"2 s\", or a number of seconds) or revolutions (\"3 rev\")";
        match Raw::deserialize(d).map_err(|_| D::Error::custom(format!("expected {expected}")))? {
            Raw::Number(t) if t.is_finite() => Ok(TimeOrTurns::Time(t)),
            Raw::Number(t) => Err(D::Error::custom(format!("{t} is not a finite number"))),
            Raw::Text(text) => {
                let (si, dim) = parse_quantity(&text, "2 s").map_err(D::Error::custom)?;
                if dim == crate::units::Dimension::TIME {
                    Ok(TimeOrTurns::Time(si))
                } else if dim == crate::units::Dimension::ANGLE {
                    Ok(TimeOrTurns::Turns(si / std::f64::consts::TAU))
                } else {
                    Err(D::Error::custom(format!(
                        "\"{text}\" is neither a time nor an angle: expected {expected}"
                    )))
                }
            }
        }
    }
}

/// `[experiment.rotating_drum]`: the rotating-drum test (dynamic angle of repose).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotatingDrumSpec {
    /// Inner diameter of the shell, > 0 (default 84 mm, the GranuDrum's) [m].
    #[serde(default = "default_diameter")]
    pub diameter: Length,
    /// Inner length between the end walls, > 0 (default 20 mm, the GranuDrum's) [m].
    #[serde(default = "default_length")]
    pub length: Length,
    /// Angular speed of the drum, ≠ 0 (required; `"rpm"` is a unit: the GranuDrum runs 2 to
    /// 60 rpm) [rad/s].
    pub rotation_speed: AngularVelocity,
    /// Share of the drum's volume the bed fills, in (0, 1) (default 0.5, the GranuDrum's half
    /// filling; not with `count`) [-].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill_fraction: Option<f64>,
    /// Particles to insert, ≥ 1 (not with `fill_fraction`) [-].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    /// Solid fraction of the bed as poured, which converts `fill_fraction` into a count, in
    /// (0, 0.74] (default 0.60) [-].
    #[serde(default = "default_packing")]
    pub loose_packing_fraction: f64,
    /// The particles: shapes, materials and number fractions, as a factory's `mix` (required).
    pub mix: Vec<MixSpec>,
    /// Name of the material of the shell (required).
    pub wall_material: String,
    /// Name of the material of the end walls (default: `wall_material`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_wall_material: Option<String>,
    /// Longest time for the factory to insert every particle, > 0 (default 2 s) [s].
    #[serde(default = "default_fill_limit")]
    pub fill_time_limit: Time,
    /// Turning between the fill and the first frame: a time or revolutions, > 0 (default
    /// "1 rev") [s or rev].
    #[serde(default = "default_warmup")]
    pub warmup: TimeOrTurns,
    /// Length of the measuring window: a time or revolutions, > 0 (default "1 rev") [s or rev].
    #[serde(default = "default_measure_for")]
    pub measure_for: TimeOrTurns,
    /// Time between frames, > 0 (default 50 ms) [s].
    #[serde(default = "default_sample_every")]
    pub sample_every: Time,
}

fn default_diameter() -> Length {
    Length::new(0.084)
}
fn default_length() -> Length {
    Length::new(0.020)
}
fn default_packing() -> f64 {
    DEFAULT_PACKING
}
fn default_fill_limit() -> Time {
    Time::new(2.0)
}
fn default_warmup() -> TimeOrTurns {
    TimeOrTurns::Turns(1.0)
}
fn default_measure_for() -> TimeOrTurns {
    TimeOrTurns::Turns(1.0)
}
fn default_sample_every() -> Time {
    Time::new(0.05)
}

/// Default solid fraction of the poured bed: the loose packing every preset's container is
/// taken to hold ([`super::LOOSE_PACKING_FRACTION`]) [-].
pub const DEFAULT_PACKING: f64 = super::LOOSE_PACKING_FRACTION;
/// Default fill fraction (the GranuDrum's half filling) [-].
pub const DEFAULT_FILL_FRACTION: f64 = 0.5;

/// The rotating-drum test, resolved: every value in SI units, and where its walls, factory and
/// sink are in the built case.
#[derive(Clone, Debug, PartialEq)]
pub struct RotatingDrum {
    /// Centre of the drum, on its axis halfway between the end walls [m].
    pub centre: DVec3,
    /// Unit direction of the axis [-].
    pub axis: DVec3,
    /// Inner radius [m].
    pub radius: f64,
    /// Inner length [m].
    pub length: f64,
    /// Angular speed about `axis` [rad/s].
    pub angular_speed: f64,
    /// The fill fraction asked for, when the count comes from it [-].
    pub fill_fraction: Option<f64>,
    /// Solid fraction of the poured bed used for the count [-].
    pub loose_packing_fraction: f64,
    /// Particles inserted [-].
    pub count: usize,
    /// Number-weighted mean volume of a body of the mix [m³].
    pub mean_body_volume: f64,
    /// Indices in `world.walls` of the shell and the two end walls.
    pub shell_wall: usize,
    pub end_walls: [usize; 2],
    /// Material of the shell and of the end walls.
    pub wall_material: MaterialId,
    pub end_wall_material: MaterialId,
    /// Particles made per second: the count over [`fill_duration`] [1/s].
    pub fill_rate: f64,
    /// Largest component sphere radius of the mix's shapes (sets the surface fit's columns)
    /// [m].
    pub largest_radius: f64,
    /// Gravity [m/s²].
    pub gravity: DVec3,
    /// Index in `Case::factories` of the fill.
    pub factory: usize,
    /// Index in `Case::sinks` of the sink below the drum.
    pub sink: usize,
    /// z below which escaped bodies are deleted [m].
    pub sink_z: f64,
    /// Longest fill [s].
    pub fill_time_limit: f64,
    /// Warm-up and measuring window [s].
    pub warmup: f64,
    pub measure_for: f64,
    /// Time between frames [s].
    pub sample_every: f64,
}

impl RotatingDrum {
    /// Where the factory makes the particles: the box `|x| ≤ 0.8 R`, `0 ≤ z − z_c ≤ 0.55 R`
    /// over the drum's length, inside the upper half of the drum (its corners are 0.97 R from
    /// the axis), above a half-filled bed; the particles fall from it into the drum.
    pub fn region(&self) -> Region {
        let (r, half) = (self.radius, 0.5 * self.length);
        Region::Box {
            min: self.centre + DVec3::new(-0.8 * r, -half, 0.0),
            max: self.centre + DVec3::new(0.8 * r, half, 0.55 * r),
        }
    }

    /// The drum's inner volume `π R² L` [m³].
    pub fn volume(&self) -> f64 {
        PI * self.radius * self.radius * self.length
    }

    /// Revolutions per minute of the drum [1/min].
    pub fn rpm(&self) -> f64 {
        self.angular_speed * 60.0 / std::f64::consts::TAU
    }
}

/// How long the factory takes to make the particles: four times the time `t_f = √(2R/g)` a
/// particle takes to fall across the drum's radius (g = 9.81 m/s²). A particle leaves the
/// factory's box (0.55 R high) within `√0.55 · t_f`, so the box holds at most a sixth of the
/// count at a time: for a half-filled drum a solid fraction of about 0.2 of the box, which random
/// placement still reaches; particles that do not fit wait and are tried again (the factory's
/// rule) [s].
pub fn fill_duration(radius: f64) -> f64 {
    4.0 * (2.0 * radius / 9.81).sqrt()
}

/// The names of the walls the test makes, in the order they are added.
pub fn drum_wall_names() -> Vec<&'static str> {
    vec![SHELL_WALL, FRONT_WALL, BACK_WALL]
}

/// The count that fills `fill` of a drum of `volume` [m³] at solid fraction `packing` with
/// bodies of mean volume `mean_body_volume` [m³]; at least 1.
pub fn fill_count(fill: f64, volume: f64, packing: f64, mean_body_volume: f64) -> usize {
    let n = (fill * volume * packing / mean_body_volume).round();
    if n.is_finite() && n >= 1.0 {
        n.min(usize::MAX as f64) as usize
    } else {
        1
    }
}

/// The resolved test and its walls; the walls go into `world.walls` from index `first_wall`.
/// The factory and sink indices are set to 0; the build places them.
///
/// # Errors
/// A wall geometry that cannot be built (ranges are checked before, so this is not expected).
pub(crate) fn expand_drum(
    spec: &RotatingDrumSpec,
    inputs: &ExpandInputs,
    first_wall: usize,
) -> Result<(RotatingDrum, Vec<Wall>), GeometryError> {
    let wall_material = inputs.wall_material;
    let end_wall_material = inputs.end_wall_material.unwrap_or(wall_material);
    let mean_body_volume = inputs.mean_body_volume;
    let radius = 0.5 * spec.diameter.si();
    let length = spec.length.si();
    let omega = spec.rotation_speed.si();
    let centre = DVec3::new(0.0, 0.0, radius);
    let axis = DVec3::Y;
    let front = centre - axis * (0.5 * length);
    let back = centre + axis * (0.5 * length);
    let turning = |name: &str, material, geometry: WallGeometry| -> Result<Wall, GeometryError> {
        let rotation = WallRotation::new(&geometry, centre, axis, omega)?;
        let mut wall = Wall::new(name, material, geometry);
        wall.rotation = Some(rotation);
        Ok(wall)
    };
    let shell = Cylinder::new(front, axis, radius, length, Side::Inner)?;
    let walls = vec![
        turning(SHELL_WALL, wall_material, WallGeometry::Cylinder(shell))?,
        turning(
            FRONT_WALL,
            end_wall_material,
            WallGeometry::Disk(Disk::new(front, axis, radius)?),
        )?,
        turning(
            BACK_WALL,
            end_wall_material,
            WallGeometry::Disk(Disk::new(back, axis, radius)?),
        )?,
    ];
    let volume = PI * radius * radius * length;
    let (fill_fraction, count) = match spec.count {
        Some(n) => (None, usize::try_from(n).unwrap_or(usize::MAX)),
        None => {
            let f = spec.fill_fraction.unwrap_or(DEFAULT_FILL_FRACTION);
            let n = fill_count(f, volume, spec.loose_packing_fraction, mean_body_volume);
            (Some(f), n)
        }
    };
    let resolved = RotatingDrum {
        centre,
        axis,
        radius,
        length,
        angular_speed: omega,
        fill_fraction,
        loose_packing_fraction: spec.loose_packing_fraction,
        count,
        mean_body_volume,
        fill_rate: count as f64 / fill_duration(radius),
        largest_radius: inputs.largest_radius,
        gravity: inputs.gravity,
        shell_wall: first_wall,
        end_walls: [first_wall + 1, first_wall + 2],
        wall_material,
        end_wall_material,
        factory: 0,
        sink: 0,
        sink_z: -DRUM_SINK_DEPTH,
        fill_time_limit: spec.fill_time_limit.si(),
        warmup: spec.warmup.seconds(omega),
        measure_for: spec.measure_for.seconds(omega),
        sample_every: spec.sample_every.si(),
    };
    Ok((resolved, walls))
}

/// Checks the section's values (references to materials and shapes are checked with the rest).
pub(crate) fn check_drum(d: &RotatingDrumSpec, p: &Partial, out: &mut Problems<'_, '_>) {
    let key = "experiment.rotating_drum";
    let k = |name: &str| join(key, name);
    let gdrum = Some("the GranuDrum is 84 mm in diameter and 20 mm long");
    for (name, v) in [("diameter", d.diameter.si()), ("length", d.length.si())] {
        out.positive(k(name), v, "m", gdrum);
    }
    let omega = d.rotation_speed.si();
    if omega == 0.0 || !omega.is_finite() {
        out.error(
            ErrorKind::OutOfRange,
            k("rotation_speed"),
            format!(
                "rotation_speed = {} is out of range: the drum must turn",
                num(omega)
            ),
            Some(
                "give a speed with its unit, like \"15 rpm\"; the GranuDrum runs 2 to 60 rpm"
                    .into(),
            ),
        );
    }
    match (d.fill_fraction, d.count) {
        (Some(_), Some(_)) => out.error(
            ErrorKind::OutOfRange,
            k("count"),
            "both fill_fraction and count are given; the drum is filled by one of them",
            Some("keep fill_fraction (a share of the drum's volume) or count (particles)".into()),
        ),
        (Some(f), None) => out.range(
            f > 0.0 && f < 1.0,
            k("fill_fraction"),
            f,
            "in (0, 1)",
            Some(
                "the share of the drum's volume the bed fills; the GranuDrum is half filled (0.5)",
            ),
        ),
        (None, Some(0)) => out.error(
            ErrorKind::OutOfRange,
            k("count"),
            "count = 0 is out of range: the drum needs at least 1 particle",
            None,
        ),
        _ => {}
    }
    let phi = d.loose_packing_fraction;
    out.range(
        phi > 0.0 && phi <= 0.74,
        k("loose_packing_fraction"),
        phi,
        "in (0, 0.74] (0.74: the densest packing of spheres)",
        Some("about 0.6 for poured spheres"),
    );
    check_mix(key, &d.mix, out);
    let materials = std::iter::once(("wall_material", d.wall_material.as_str())).chain(
        d.end_wall_material
            .as_deref()
            .map(|m| ("end_wall_material", m)),
    );
    for (name, m) in materials {
        if m.trim().is_empty() {
            out.error(
                ErrorKind::OutOfRange,
                k(name),
                "the material's name is empty",
                None,
            );
        }
    }
    out.positive(k("fill_time_limit"), d.fill_time_limit.si(), "s", None);
    for (name, v) in [("warmup", d.warmup), ("measure_for", d.measure_for)] {
        let unit = match v {
            TimeOrTurns::Time(_) => "s",
            TimeOrTurns::Turns(_) => "rev",
        };
        out.positive(k(name), v.value(), unit, None);
    }
    out.positive(k("sample_every"), d.sample_every.si(), "s", None);
    if omega != 0.0 && omega.is_finite() && positive(d.sample_every.si()) {
        let window = d.measure_for.seconds(omega);
        if positive(window) && d.sample_every.si() > window {
            out.warn(
                k("sample_every"),
                format!(
                    "sample_every = {} s is longer than the measuring window ({} s): one frame \
                     only, and no standard deviation",
                    num(d.sample_every.si()),
                    num(window)
                ),
                None,
            );
        }
        let fill = d
            .fill_time_limit
            .si()
            .min(fill_duration(0.5 * d.diameter.si()));
        let total = fill + d.warmup.seconds(omega) + window;
        if let Some(s) = &p.simulation
            && positive(s.duration.si())
            && total > s.duration.si()
        {
            out.warn(
                "simulation.duration",
                format!(
                    "duration = {} s is shorter than the rotating_drum phases take (the fill, \
                     about {} s, + warmup + measure_for = {} s); the run stops at duration",
                    num(s.duration.si()),
                    num(fill),
                    num(total)
                ),
                None,
            );
        }
    }
    if let Some(s) = &p.simulation {
        let g = crate::units::si3(&s.gravity);
        if g.x.hypot(g.z) <= 1e-9 * g.length() || g.length() == 0.0 {
            out.error(
                ErrorKind::OutOfRange,
                "simulation.gravity",
                "the rotating_drum test needs gravity across the drum's axis (the y axis): with \
                 none, nothing holds the bed at the bottom of the drum",
                Some("leave gravity out (the default is [0, 0, -9.81])".into()),
            );
        } else {
            check_speed(d, g.x.hypot(g.z), out);
        }
    }
}

/// The most a drum may turn, in multiples of its critical speed [-]: at the critical speed
/// `ω_c = √(2g/D)` (Froude number 1) the bed is held against the shell all the way round, so a
/// faster drum is centrifuging, a regime a user may mean to run; at ten times it (Froude number
/// 100, the shell pressing the bed with a hundred times its weight) there has long been no free
/// surface left, and a faster one only flings particles through the shell between steps.
pub const MAX_CRITICAL_SPEEDS: f64 = 10.0;

/// Warns about a drum turning faster than its critical speed, and refuses one faster than
/// [`MAX_CRITICAL_SPEEDS`] times it (`g` the gravity across the axis [m/s²]).
fn check_speed(d: &RotatingDrumSpec, g: f64, out: &mut Problems<'_, '_>) {
    let (omega, diameter) = (d.rotation_speed.si().abs(), d.diameter.si());
    if !(omega.is_finite() && omega > 0.0 && positive(diameter)) {
        return;
    }
    let critical = (2.0 * g / diameter).sqrt();
    let times = omega / critical;
    let rpm = |w: f64| w * 60.0 / std::f64::consts::TAU;
    let key = "experiment.rotating_drum.rotation_speed";
    let says = format!(
        "rotation_speed = {} rpm is {} times the drum's critical speed ω_c = √(2g/D) = {} rpm, \
         at which the bed is held against the shell all the way round",
        num(rpm(omega)),
        num(times),
        num(rpm(critical))
    );
    if times > MAX_CRITICAL_SPEEDS {
        out.error(
            ErrorKind::OutOfRange,
            key,
            format!(
                "{says}: more than {} times it leaves no surface to measure",
                num(MAX_CRITICAL_SPEEDS)
            ),
            Some(format!(
                "at most {} rpm ({} × ω_c); the GranuDrum runs 2 to 60 rpm",
                num(MAX_CRITICAL_SPEEDS * rpm(critical)),
                num(MAX_CRITICAL_SPEEDS)
            )),
        );
    } else if times > 1.0 {
        out.warn(
            key,
            format!("{says}: the bed centrifuges, and its surface angle means little"),
            None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(mean_body_volume: f64) -> ExpandInputs {
        ExpandInputs {
            wall_material: MaterialId(1),
            end_wall_material: None,
            mean_body_volume,
            largest_radius: 0.001,
            gravity: DVec3::new(0.0, 0.0, -9.81),
        }
    }

    fn spec(extra: &str) -> RotatingDrumSpec {
        toml::from_str(&format!(
            "rotation_speed = \"30 rpm\"\nwall_material = \"steel\"\nmix = []\n{extra}"
        ))
        .unwrap()
    }

    /// The GranuDrum's defaults: an 84 mm × 20 mm drum, half filled; 30 rpm is π rad/s.
    #[test]
    fn the_defaults_make_a_half_filled_granudrum() {
        let s = spec("");
        // 2 mm spheres: v = 4.189e-9 m³; 0.5 × π 0.042² × 0.02 × 0.6 / v = 3.325e-5 / 4.189e-9.
        let v = 4.0 / 3.0 * PI * 1e-9;
        let (d, walls) = expand_drum(&s, &inputs(v), 3).unwrap();
        assert_eq!((d.radius, d.length), (0.042, 0.02));
        assert!((d.angular_speed - PI).abs() < 1e-12 && (d.rpm() - 30.0).abs() < 1e-9);
        assert_eq!(d.count, 7938);
        assert_eq!(d.fill_fraction, Some(0.5));
        // One revolution at 30 rpm takes 2 s.
        assert!((d.warmup - 2.0).abs() < 1e-12 && (d.measure_for - 2.0).abs() < 1e-12);
        assert_eq!((d.shell_wall, d.end_walls), (3, [4, 5]));
        let names: Vec<&str> = walls.iter().map(|w| w.name.as_str()).collect();
        assert_eq!(names, drum_wall_names());
        for w in &walls {
            let r = w.rotation.as_ref().unwrap();
            assert_eq!(r.axis(), DVec3::Y);
            // Every wall is a surface of revolution about the drum's axis.
            assert_eq!(r.sweep_radius(), 0.0);
        }
    }

    /// A sphere resting on the bottom of the shell touches it there, and the shell's surface
    /// moves at ω R there, along −x for a positive speed (clockwise, x right and z up).
    #[test]
    fn the_shell_holds_the_particles_and_turns_at_omega_r() {
        let (d, walls) = expand_drum(&spec(""), &inputs(1e-9), 0).unwrap();
        let at = DVec3::new(0.0, 0.0, 0.0009);
        let t = walls[0].geometry.touch(0, at, 0.001).unwrap();
        assert!((t.overlap - 1e-4).abs() < 1e-12);
        assert!((t.normal - DVec3::Z).length() < 1e-12);
        let v = walls[0].frame().velocity_at(DVec3::ZERO);
        assert!(
            (v - DVec3::new(-PI * 0.042, 0.0, 0.0)).length() < 1e-12,
            "{v}"
        );
        // The end walls hold it axially.
        let near_front = DVec3::new(0.0, -0.0095, 0.02);
        assert!(walls[1].geometry.touch(0, near_front, 0.001).is_some());
        assert!(walls[2].geometry.touch(0, near_front, 0.001).is_none());
        assert!(d.region().contains(DVec3::new(0.0, 0.0, 0.05)));
        assert!(!d.region().contains(DVec3::new(0.0, 0.0, 0.03)));
        // The box's corners are inside the shell.
        let (lo, hi) = d.region().bounds();
        let corner = DVec3::new(hi.x, 0.0, hi.z) - d.centre;
        assert!(corner.length() < d.radius && lo.z >= d.centre.z);
        // 4 √(2 · 0.042 / 9.81) = 0.370 s.
        assert!((fill_duration(0.042) - 0.3701).abs() < 1e-4);
    }

    #[test]
    fn count_and_time_or_turns_read_as_given() {
        let s = spec("count = 300\nwarmup = \"0.5 s\"\nmeasure_for = \"3 rev\"");
        let (d, _) = expand_drum(&s, &inputs(1e-9), 0).unwrap();
        assert_eq!((d.count, d.fill_fraction), (300, None));
        assert!((d.warmup - 0.5).abs() < 1e-15 && (d.measure_for - 6.0).abs() < 1e-12);
        let s = spec("warmup = 0.25\nmeasure_for = \"720 deg\"");
        assert_eq!(s.warmup, TimeOrTurns::Time(0.25));
        assert!((s.measure_for.value() - 2.0).abs() < 1e-12);
        let bad: Result<RotatingDrumSpec, _> = toml::from_str(
            "rotation_speed = \"30 rpm\"\nwall_material = \"s\"\nmix = []\nwarmup = \"3 mm\"",
        );
        let e = bad.unwrap_err().to_string();
        assert!(e.contains("neither a time nor an angle"), "{e}");
        assert_eq!(fill_count(0.5, 1.0, 0.6, 0.0), 1);
    }
}
