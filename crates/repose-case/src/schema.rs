//! The case-file schema: serde structs mirroring docs/case-file.md, `deny_unknown_fields`
//! everywhere, and `Serialize` too, so the fully resolved case is written back as TOML.
//!
//! Physical values are [`units`](crate::units) quantities: a bare number (SI) or a string with a
//! unit. Names (of materials, shapes) stay strings here; [`build`](crate::build) resolves them to
//! ids.
//!
//! # Keys
//!
//! "q" marks a physical value: a bare SI number or a string with a unit (`"6 mm"`). A vector is
//! an array of three such values. Paths are relative to the case file's folder.
//!
//! | key | value | default |
//! |---|---|---|
//! | `[simulation]` | | required |
//! | `duration` | q, time > 0 | required |
//! | `time_step` | `"auto"` or q, time > 0, ≤ the smallest Rayleigh time | `"auto"` |
//! | `time_step_fraction` | (0, 1], used with `"auto"` | 0.2 |
//! | `gravity` | vector, acceleration | [0, 0, −9.81] |
//! | `seed` | integer ≥ 0 | 1 |
//! | `skin` | q, length > 0 (neighbour skin) | 0.1 × smallest sphere diameter |
//! | `max_overlap_fraction` | (0, 1] (instability threshold) | 0.2 |
//! | `sort_every` | integer ≥ 0, steps between spatial reorderings; 0: never | 1000 |
//! | `resting` | `{ speed, after, wake_speed }`: resting particles, an opt-in | off; `{}`: 5 mm/s, 20 ms, 2 × speed |
//! | `[contact]` | | required |
//! | `normal` | `"hertz"` | `"hertz"` |
//! | `tangential` | `"mindlin-no-slip"`, `"mindlin-deresiewicz"` | required |
//! | `rolling` | `"constant-torque"`, `"epsd"`, `"none"` | required |
//! | `rolling_omega` | `"own"`, `"relative"` | `"own"` |
//! | `rolling_lever` | `"contact-distance"`, `"sphere-radius"`, `"effective-radius"` | `"contact-distance"` |
//! | `rolling_normal_force` | `"total"`, `"elastic"` | `"total"` |
//! | `rolling_damping` | ≥ 0, EPSD η_r (only with `"epsd"`) | 0.3 |
//! | `tangential_damping` | ≥ 0, C_t of eq. 7 (only with `"mindlin-deresiewicz"`) | sqrt(5/6) × normal damping ratio |
//! | `attractive_damping` | bool | false |
//! | `contact_mass` | `"body"`, `"sphere-share"` | `"body"` |
//! | `[materials.NAME]` | | |
//! | `density` | q, density > 0 | required |
//! | `youngs_modulus` | q, pressure > 0 | required |
//! | `poisson_ratio` | (−1, 0.5) | required |
//! | `[[interactions]]` | one per unordered pair that can touch | |
//! | `materials` | [name, name] | required |
//! | `restitution` | (0, 1] | required |
//! | `sliding_friction` | ≥ 0 | required |
//! | `rolling_friction` | ≥ 0 | 0 |
//! | `[shapes.NAME]` | exactly one definition key | |
//! | `spheres` | [[x, y, z, radius], ...], q lengths, radius > 0 | one of `spheres`, `pellet` |
//! | `pellet` | `{ spheres, sphere_diameter, length \| volume \| class_volume, pellet_diameter, mass }` | pellet_diameter 6.08 mm; mass `"cylinder"` with class_volume, else `"union"` |
//! | `[[particles]]` | | |
//! | `shape`, `material` | names | required |
//! | `position` | vector, length (centre of mass) | required |
//! | `velocity` | vector, velocity | [0, 0, 0] |
//! | `angular_velocity` | vector, angular velocity, world frame | [0, 0, 0] |
//! | `orientation` | [w, x, y, z], not zero, normalised | [1, 0, 0, 0] |
//! | `[[particle_files]]` | | |
//! | `file` | CSV path (`x,y,z,vx,vy,vz,wx,wy,wz,radius`) | required |
//! | `material` | name | required |
//! | `[[walls]]` | | |
//! | `name` | unique | required |
//! | `material` | name | required |
//! | `plane` | `{ point, normal }` | one geometry required |
//! | `disk` | `{ centre, normal, radius }` | |
//! | `cylinder` | `{ base_centre, axis, radius, length, side }`, side `"inner"`/`"outer"`/`"both"` required | |
//! | `cone` | `{ base_centre, axis, radius_bottom, radius_top, length, side }` | |
//! | `mesh` | `{ file, scale }` (STL; scale in m per file unit) | scale 1 |
//! | `velocity` | vector, velocity (prescribed translation) | [0, 0, 0] |
//! | `rotation` | `{ axis, centre, speed }`: axis not zero, centre a point of the axis, speed q angular velocity (`"30 rpm"`) | none |
//! | `remove_at` | q, time ≥ 0 | none |
//! | `remove_when_at_rest` | `{ kinetic_energy_per_mass, after }`, not with `remove_at` | none; 1e-4 J/kg, 0 s |
//! | `[[factories]]` | | |
//! | `name` | unique | required |
//! | `region` | `{ cylinder = { base_centre, axis, radius, length } }` or `{ box = { min, max } }` | required |
//! | `count` | integer ≥ 1 | required |
//! | `mix` | `[{ shape, material, fraction }, ...]`, fraction > 0 (normalised) | required; fraction 1 for a single entry |
//! | `rate`, `start` | q rate > 0 [1/s]; q time ≥ 0 | one of `rate`, `at`; start 0 |
//! | `at` | q time ≥ 0 | |
//! | `velocity` | vector, velocity | [0, 0, 0] |
//! | `avoid_walls` | bool | true |
//! | `[[sinks]]` | exactly one rule | |
//! | `name` | unique | required |
//! | `below` | `{ point, normal }` | normal [0, 0, 1] |
//! | `outside`, `inside` | a region, as a factory's | |
//! | `[experiment.funnel_repose]` | see [`FunnelReposeSpec`] | |
//! | `drop_height` | q length > 0 | required |
//! | `base` | `"plate"`, `"pellet-bed"` | `"plate"` |
//! | `plate_radius`, `border_height` | q lengths > 0 | 102 mm, 10 mm (pellet-bed only) |
//! | `funnel_inlet_diameter`, `funnel_outlet_diameter` | q lengths > 0, outlet < inlet | 210 mm, 60 mm |
//! | `funnel_height`, `outlet_tube_length` | q length > 0; q length ≥ 0 | 130 mm (assumed), 0 |
//! | `generator` | `{ radius, height, gap }`, radius < inlet radius | 90 mm, 20 mm, 10 mm |
//! | `count`, `rate` | integer ≥ 1; q rate > 0 | 2000, 4000 /s |
//! | `mix`, `wall_material` | as a factory's mix; a material name | required |
//! | `rest` | `{ kinetic_energy_per_mass, max_speed, check_every }` | 1e-4 J/kg, 0.05 m/s, 10 ms |
//! | `fill_time_limit`, `discharge_time_limit`, `settle_time_limit` | q times > 0 | 3 s, 4 s, 3 s |
//! | `[experiment.lifting_cylinder]` | see [`LiftingCylinderSpec`] | |
//! | `cylinder_diameter`, `cylinder_height` | q lengths > 0 | 100 mm, twice the diameter |
//! | `base`, `plate_radius` | `"plate"`, `"floor"`; q length > cylinder radius (plate only) | `"plate"`, 1.5 × diameter |
//! | `count`, `rate`, `mix`, `wall_material` | integer ≥ 1; q rate > 0; as a factory's mix; a material name | 1000; all at once; required |
//! | `lift_speed` | q velocity > 0 | 10 mm/s |
//! | `rest` | as the funnel's | 1e-4 J/kg, 0.05 m/s, 10 ms |
//! | `fill_time_limit`, `lift_time_limit`, `settle_time_limit` | q times > 0 | 3 s, 1.5 × height / lift_speed, 3 s |
//! | `[experiment.rotating_drum]` | see [`RotatingDrumSpec`] | |
//! | `diameter`, `length` | q lengths > 0 | 84 mm, 20 mm (the GranuDrum's) |
//! | `rotation_speed` | q angular velocity ≠ 0 (`"30 rpm"`) | required |
//! | `fill_fraction` or `count` | (0, 1); integer ≥ 1 | fill_fraction 0.5 |
//! | `loose_packing_fraction` | (0, 0.74] | 0.60 |
//! | `mix`, `wall_material`, `end_wall_material` | as a factory's mix; material names | required; end walls as the shell |
//! | `fill_time_limit` | q time > 0 | 2 s |
//! | `warmup`, `measure_for` | q time > 0 or revolutions (`"2 rev"`) | 1 rev, 1 rev |
//! | `sample_every` | q time > 0 | 50 ms |
//! | `[output]` | | nothing written |
//! | `states` | `{ every, file }`, every: q time > 0 | file `"states.csv"` |
//! | `vtk` | `{ every, folder }`, every: q time > 0 | folder `"vtk"` |
//! | `checkpoint` | `{ every }`, every: q time > 0 | no checkpoints (but one on SIGINT/SIGTERM) |
//! | `[[measurements]]` | see [`crate::measurements`] | none |

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

pub use crate::experiment::bulk_density::BulkDensitySpec;
pub use crate::experiment::hopper::{BeverlooSpec, HopperDischargeSpec};
pub use crate::experiment::rotating_drum::{RotatingDrumSpec, TimeOrTurns};
pub use crate::measurements::MeasurementSpec;
use crate::units::{
    Acceleration, AngularVelocity, Density, Length, Pressure, Rate, SpecificEnergy, Time, Velocity,
    Volume,
};

/// A whole case file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// `[simulation]`: duration, time step, gravity, seed.
    pub simulation: Simulation,
    /// `[contact]`: the contact model of every contact.
    pub contact: Contact,
    /// `[materials.NAME]`, keyed by name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub materials: BTreeMap<String, MaterialSpec>,
    /// `[[interactions]]`: one per unordered pair of materials that can touch.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub interactions: Vec<InteractionSpec>,
    /// `[shapes.NAME]`, keyed by name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub shapes: BTreeMap<String, ShapeSpec>,
    /// `[[particles]]`: explicit particles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub particles: Vec<ParticleSpec>,
    /// `[[particle_files]]`: particles read from CSV files of starting states.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub particle_files: Vec<ParticleFileSpec>,
    /// `[[walls]]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<WallSpec>,
    /// `[[factories]]`: particles inserted into a region during the run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub factories: Vec<FactorySpec>,
    /// `[[sinks]]`: regions where particles are deleted.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sinks: Vec<SinkSpec>,
    /// `[experiment.NAME]`: an experiment preset that adds its own walls, factory and sink.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment: Option<ExperimentSpec>,
    /// `[output]`.
    #[serde(default)]
    pub output: OutputSpec,
    /// `[[measurements]]`: numbers reduced from the run into `summary.json`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub measurements: Vec<MeasurementSpec>,
}

/// The top-level keys of a case file, in the order they are described.
pub const TOP_LEVEL_KEYS: [&str; 13] = [
    "simulation",
    "contact",
    "materials",
    "interactions",
    "shapes",
    "particles",
    "particle_files",
    "walls",
    "factories",
    "sinks",
    "experiment",
    "output",
    "measurements",
];

/// `[simulation]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// Simulated time, > 0 (required) [s].
    pub duration: Time,
    /// The time step: `"auto"` (default) for `time_step_fraction` × the smallest Rayleigh time, or
    /// a fixed step, > 0 and at most the smallest Rayleigh time [s].
    #[serde(default)]
    pub time_step: TimeStep,
    /// With `time_step = "auto"`: the step as a fraction of the smallest Rayleigh time, in (0, 1]
    /// (default 0.2) [-].
    #[serde(default = "default_time_step_fraction")]
    pub time_step_fraction: f64,
    /// Gravitational acceleration (default [0, 0, −9.81]) [m/s²].
    #[serde(default = "default_gravity")]
    pub gravity: [Acceleration; 3],
    /// Seed from which every random choice derives (default 1) [-].
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Neighbour-list skin, > 0; default 0.1 × the smallest sphere diameter of the particles
    /// (0.2 × the smallest radius) [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skin: Option<Length>,
    /// The run stops as unstable when an overlap exceeds this fraction of the smaller radius,
    /// in (0, 1] (default 0.2) [-].
    #[serde(default = "default_max_overlap_fraction")]
    pub max_overlap_fraction: f64,
    /// Steps between spatial reorderings of the particles in memory, for cache locality (as
    /// LAMMPS `atom_modify sort`); 0: never (default 1000) [-].
    #[serde(default = "default_sort_every")]
    pub sort_every: u64,
    /// Resting particles, an opt-in: bodies that have moved slower than `speed` for `after` are
    /// put to rest until something faster than `wake_speed` touches them (default: off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resting: Option<RestingSpec>,
}

fn default_sort_every() -> u64 {
    1000
}

/// `simulation.resting = { speed, after, wake_speed }` (repose-dem's `resting` module).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RestingSpec {
    /// A body rests once its centre and its rim have moved slower than this for `after`, > 0
    /// (default 5 mm/s) [m/s].
    #[serde(default = "default_resting_speed")]
    pub speed: Velocity,
    /// How long a body moves slower than `speed` before it rests, > 0 (default 20 ms) [s].
    #[serde(default = "default_resting_after")]
    pub after: Time,
    /// A resting body wakes when a touching particle or a moving wall moves faster than this
    /// relative to it, > 0 (default 2 × `speed`) [m/s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wake_speed: Option<Velocity>,
}

fn default_resting_speed() -> Velocity {
    Velocity::new(repose_dem::resting::DEFAULT_SPEED)
}
fn default_resting_after() -> Time {
    Time::new(repose_dem::resting::DEFAULT_AFTER)
}

fn default_time_step_fraction() -> f64 {
    0.2
}
fn default_gravity() -> [Acceleration; 3] {
    [
        Acceleration::new(0.0),
        Acceleration::new(0.0),
        Acceleration::new(-9.81),
    ]
}
fn default_seed() -> u64 {
    1
}
/// `simulation.max_overlap_fraction` when the case does not give it [-].
pub const DEFAULT_MAX_OVERLAP_FRACTION: f64 = 0.2;

fn default_max_overlap_fraction() -> f64 {
    DEFAULT_MAX_OVERLAP_FRACTION
}

/// `simulation.time_step`: `"auto"` or a fixed step.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum TimeStep {
    /// A fraction of the smallest Rayleigh time.
    #[default]
    Auto,
    /// A fixed step [s].
    Fixed(Time),
}

impl Serialize for TimeStep {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            TimeStep::Auto => s.serialize_str("auto"),
            TimeStep::Fixed(t) => t.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for TimeStep {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = TimeStep;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"auto\", a number in s, or a string with a unit, like \"1e-6 s\"")
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<TimeStep, E> {
                Ok(TimeStep::Fixed(Time::new(v as f64)))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<TimeStep, E> {
                Ok(TimeStep::Fixed(Time::new(v as f64)))
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<TimeStep, E> {
                if v.is_finite() {
                    Ok(TimeStep::Fixed(Time::new(v)))
                } else {
                    Err(E::custom(format!("{v} is not a finite number")))
                }
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<TimeStep, E> {
                if v.trim() == "auto" {
                    Ok(TimeStep::Auto)
                } else {
                    Time::parse(v).map(TimeStep::Fixed).map_err(E::custom)
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// `[contact]`: one model for every contact, particle–particle and particle–wall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    /// Normal law (default `"hertz"`).
    #[serde(default)]
    pub normal: NormalChoice,
    /// Tangential law (required).
    pub tangential: TangentialChoice,
    /// Rolling resistance (required).
    pub rolling: RollingChoice,
    /// Which angular velocity sets the direction of the constant rolling torque (default `"own"`,
    /// as EDEM).
    #[serde(default)]
    pub rolling_omega: RollingOmegaChoice,
    /// The lever arm of the rolling torque (default `"contact-distance"`, as EDEM).
    #[serde(default)]
    pub rolling_lever: RollingLeverChoice,
    /// Which normal force enters the rolling torque (default `"total"`, as EDEM).
    #[serde(default)]
    pub rolling_normal_force: RollingNormalForceChoice,
    /// EPSD rolling viscous damping ratio η_r ≥ 0; only with `rolling = "epsd"` (default 0.3,
    /// Ai et al. 2011) [-].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_damping: Option<f64>,
    /// Tangential damping coefficient C_t ≥ 0 of the paper's eq. 7; only with
    /// `tangential = "mindlin-deresiewicz"` (default: sqrt(5/6) × the normal damping ratio) [-].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_damping: Option<f64>,
    /// Let the normal dashpot pull at the end of a contact (EDEM, LIGGGHTS) instead of keeping
    /// F_n ≥ 0 (default false).
    #[serde(default)]
    pub attractive_damping: bool,
    /// Which mass a component sphere of a multisphere body brings into the contact's effective
    /// mass m* (default `"body"`, as LIGGGHTS).
    #[serde(default)]
    pub contact_mass: ContactMassChoice,
}

/// `contact.contact_mass`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactMassChoice {
    /// The whole rigid body's mass (LIGGGHTS).
    #[default]
    Body,
    /// The sphere's volume share of the body's mass, `M r_k³ / Σ r³`.
    SphereShare,
}

/// `contact.normal`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NormalChoice {
    /// Hertz with viscous damping from the restitution coefficient.
    #[default]
    Hertz,
}

/// `contact.tangential`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TangentialChoice {
    /// EDEM's Hertz–Mindlin no-slip spring and dashpot.
    MindlinNoSlip,
    /// Mindlin & Deresiewicz (1953), the paper's eqs. 6–8.
    MindlinDeresiewicz,
}

/// `contact.rolling`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RollingChoice {
    /// Constant directional torque, the paper's eq. 9.
    ConstantTorque,
    /// Elastic–plastic spring–dashpot (Ai et al. 2011).
    Epsd,
    /// No rolling resistance.
    None,
}

/// `contact.rolling_omega`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RollingOmegaChoice {
    /// Each body's own angular velocity (EDEM).
    #[default]
    Own,
    /// The relative angular velocity on the contact plane (LIGGGHTS `cdt`).
    Relative,
}

/// `contact.rolling_lever`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RollingLeverChoice {
    /// Distance from the contact point to the body's centre of mass (EDEM).
    #[default]
    ContactDistance,
    /// Radius of the component sphere in contact.
    SphereRadius,
    /// The effective radius R* of the contact (LIGGGHTS `cdt`).
    EffectiveRadius,
}

/// `contact.rolling_normal_force`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RollingNormalForceChoice {
    /// Elastic plus damping, clamped at zero (EDEM).
    #[default]
    Total,
    /// The elastic part only (LIGGGHTS `cdt`).
    Elastic,
}

/// `[materials.NAME]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Density, > 0 [kg/m³].
    pub density: Density,
    /// Young's modulus, > 0 [Pa].
    pub youngs_modulus: Pressure,
    /// Poisson ratio, in (−1, 0.5) [-].
    pub poisson_ratio: f64,
}

/// `[[interactions]]`: the coefficients of one unordered pair of materials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InteractionSpec {
    /// The two material names (the same name twice for a material with itself).
    pub materials: [String; 2],
    /// Coefficient of restitution, in (0, 1] [-].
    pub restitution: f64,
    /// Coulomb sliding friction coefficient, ≥ 0 [-].
    pub sliding_friction: f64,
    /// Rolling friction coefficient, ≥ 0, dimensionless as in the paper's eq. 9 (default 0) [-].
    #[serde(default)]
    pub rolling_friction: f64,
}

/// `[shapes.NAME]`: a rigid shape, defined by exactly one of its alternative keys.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeSpec {
    /// `spheres = [[x, y, z, radius], ...]` in any frame the user likes [m]; mass properties of
    /// the union of the spheres.
    Spheres(Vec<[Length; 4]>),
    /// `pellet = { spheres, sphere_diameter, length | volume | class_volume, ... }`: a straight
    /// chain of equal overlapping spheres.
    Pellet(PelletSpec),
}

/// Spheres in a pellet chain at most (a guard against typos such as `spheres = 40000`).
pub const MAX_PELLET_SPHERES: u64 = 1000;

/// Default diameter of the real pellet, for `class_volume` and `mass = "cylinder"` (the paper's
/// Table 1 mean) [m].
pub const DEFAULT_PELLET_DIAMETER: f64 = 6.08e-3;

/// `pellet = { ... }`: a chain of `spheres` equal spheres of `sphere_diameter` along a line, its
/// spacing solved from exactly one of `length`, `volume` or `class_volume`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PelletSpec {
    /// Number of spheres, 1 to [`MAX_PELLET_SPHERES`] [-].
    pub spheres: u64,
    /// Diameter of every sphere, > 0 [m].
    pub sphere_diameter: Length,
    /// Length tip to tip, `(n − 1)s + d`, in [d, n d] [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<Length>,
    /// Volume of the union of the spheres, in [V₁, n V₁] with V₁ = πd³/6 [m³].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volume: Option<Volume>,
    /// Volume of the real pellet: the chain gets the length of the solid cylinder of diameter
    /// `pellet_diameter` and this volume [m³].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class_volume: Option<Volume>,
    /// Diameter of the real pellet, > 0, used with `class_volume` and `mass = "cylinder"`
    /// (default 6.08 mm) [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pellet_diameter: Option<Length>,
    /// Mass and inertia: `"union"` of the spheres (default with `length` or `volume`) or the
    /// solid `"cylinder"` of `pellet_diameter` and the chain's length (default with
    /// `class_volume`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<PelletMassChoice>,
}

/// The keys of a pellet that set its spacing.
pub const PELLET_TARGET_KEYS: [&str; 3] = ["length", "volume", "class_volume"];

impl PelletSpec {
    /// The target keys this pellet gives.
    pub fn target_keys(&self) -> Vec<&'static str> {
        let given = [
            self.length.is_some(),
            self.volume.is_some(),
            self.class_volume.is_some(),
        ];
        PELLET_TARGET_KEYS
            .iter()
            .zip(given)
            .filter(|(_, g)| *g)
            .map(|(k, _)| *k)
            .collect()
    }

    /// The mass model, with its default.
    pub fn mass_model(&self) -> PelletMassChoice {
        self.mass.unwrap_or(if self.class_volume.is_some() {
            PelletMassChoice::Cylinder
        } else {
            PelletMassChoice::Union
        })
    }

    /// Whether `pellet_diameter` is used.
    pub fn uses_pellet_diameter(&self) -> bool {
        self.class_volume.is_some() || self.mass_model() == PelletMassChoice::Cylinder
    }

    /// The pellet diameter, with its default [m].
    pub fn pellet_diameter_si(&self) -> f64 {
        self.pellet_diameter
            .map(|d| d.si())
            .unwrap_or(DEFAULT_PELLET_DIAMETER)
    }
}

/// `pellet.mass`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PelletMassChoice {
    /// Mass properties of the union of the spheres (what the contact geometry holds).
    Union,
    /// Mass properties of the solid cylinder of `pellet_diameter` and the chain's length.
    Cylinder,
}

/// `[[particles]]`: one explicit particle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Name of the shape.
    pub shape: String,
    /// Name of the material.
    pub material: String,
    /// Position of the shape's centre of mass [m].
    pub position: [Length; 3],
    /// Velocity of the centre of mass (default 0) [m/s].
    #[serde(default)]
    pub velocity: [Velocity; 3],
    /// Angular velocity, world frame (default 0) [rad/s].
    #[serde(default)]
    pub angular_velocity: [AngularVelocity; 3],
    /// Orientation of the shape's own frame as a quaternion [w, x, y, z], normalised on reading;
    /// not zero (default identity) [-].
    #[serde(default = "default_orientation")]
    pub orientation: [f64; 4],
}

fn default_orientation() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

/// `[[particle_files]]`: spheres read from a CSV file of starting states.
///
/// The file has a header line naming the columns `x,y,z,vx,vy,vz,wx,wy,wz,radius` (in any order)
/// and one sphere a row, in SI units. Every distinct radius becomes a sphere shape of its own.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleFileSpec {
    /// Path of the CSV file, relative to the case file's folder.
    pub file: String,
    /// Name of the material of every particle in the file.
    pub material: String,
}

/// `[[walls]]`: a rigid boundary with a name, a material and exactly one geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Name, unique among the walls.
    pub name: String,
    /// Name of the material.
    pub material: String,
    /// An infinite plane.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plane: Option<PlaneSpec>,
    /// A flat disk.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disk: Option<DiskSpec>,
    /// A finite cylinder surface (open ends).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cylinder: Option<CylinderSpec>,
    /// A cone or frustum surface (open ends).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cone: Option<ConeSpec>,
    /// A triangle mesh read from an STL file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<MeshSpec>,
    /// Prescribed translation velocity (default 0) [m/s].
    #[serde(default)]
    pub velocity: [Velocity; 3],
    /// Prescribed rotation about an axis (default none): `{ axis, centre, speed }`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<RotationSpec>,
    /// Remove the wall at this simulated time, ≥ 0 [s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remove_at: Option<Time>,
    /// Remove the wall when the particles have come to rest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remove_when_at_rest: Option<AtRestSpec>,
}

/// `rotation = { axis, centre, speed }`: a wall turning at a constant rate about an axis. The
/// axis travels with the wall's `velocity`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationSpec {
    /// Axis direction; not zero (normalised on reading); the rotation is right-handed about it [-].
    pub axis: [f64; 3],
    /// A point of the axis, at t = 0 [m].
    pub centre: [Length; 3],
    /// Angular speed about the axis (`"30 rpm"`, `"2 rad/s"`); negative turns the other way
    /// [rad/s].
    pub speed: AngularVelocity,
}

/// The geometry keys of a wall.
pub const WALL_GEOMETRY_KEYS: [&str; 5] = ["plane", "disk", "cylinder", "cone", "mesh"];

impl WallSpec {
    /// The geometry keys this wall gives.
    pub fn geometry_keys(&self) -> Vec<&'static str> {
        let given = [
            self.plane.is_some(),
            self.disk.is_some(),
            self.cylinder.is_some(),
            self.cone.is_some(),
            self.mesh.is_some(),
        ];
        WALL_GEOMETRY_KEYS
            .iter()
            .zip(given)
            .filter(|(_, g)| *g)
            .map(|(k, _)| *k)
            .collect()
    }
}

/// `plane = { point, normal }`: infinite; particles live on the normal's side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// A point of the plane [m].
    pub point: [Length; 3],
    /// Normal, towards the particles; not zero (normalised on reading) [-].
    pub normal: [f64; 3],
}

/// `disk = { centre, normal, radius }`: a flat disk, touched from both sides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiskSpec {
    /// Centre [m].
    pub centre: [Length; 3],
    /// Normal; not zero [-].
    pub normal: [f64; 3],
    /// Radius, > 0 [m].
    pub radius: Length,
}

/// Which side of a curved wall the particles are on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SideChoice {
    /// Inside (a container, a funnel).
    Inner,
    /// Outside (an obstacle, a rod).
    Outer,
    /// Both: a thin shell that particles can touch from either side (a funnel that a pile can
    /// reach from outside).
    Both,
}

/// `cylinder = { base_centre, axis, radius, length, side }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    /// Centre of the base circle [m].
    pub base_centre: [Length; 3],
    /// Axis direction, from the base towards the top; not zero [-].
    pub axis: [f64; 3],
    /// Radius, > 0 [m].
    pub radius: Length,
    /// Length along the axis, > 0 [m].
    pub length: Length,
    /// Which side the particles are on (required).
    pub side: SideChoice,
}

/// `cone = { base_centre, axis, radius_bottom, radius_top, length, side }`: a cone or frustum.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConeSpec {
    /// Centre of the base (bottom) circle [m].
    pub base_centre: [Length; 3],
    /// Axis direction, from the bottom towards the top; not zero [-].
    pub axis: [f64; 3],
    /// Radius at the base, ≥ 0 [m].
    pub radius_bottom: Length,
    /// Radius at the top, ≥ 0; not both radii zero [m].
    pub radius_top: Length,
    /// Length along the axis, > 0 [m].
    pub length: Length,
    /// Which side the particles are on (required).
    pub side: SideChoice,
}

/// `mesh = { file, scale }`: a triangle mesh from an STL file (ASCII or binary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// Path of the STL file, relative to the case file's folder.
    pub file: String,
    /// Factor from the file's coordinates to metres, > 0 (default 1; 0.001 for a file in mm) [-].
    #[serde(default = "default_scale")]
    pub scale: f64,
}

fn default_scale() -> f64 {
    1.0
}

/// `remove_when_at_rest = { kinetic_energy_per_mass, after }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AtRestSpec {
    /// Rest threshold: the particles' kinetic energy per unit mass, > 0 (default 1e-4) [J/kg].
    #[serde(default = "default_rest_energy")]
    pub kinetic_energy_per_mass: SpecificEnergy,
    /// No earlier than this simulated time, ≥ 0 (default 0) [s].
    #[serde(default)]
    pub after: Time,
}

fn default_rest_energy() -> SpecificEnergy {
    SpecificEnergy::new(1e-4)
}

/// `[output]`: what to write; nothing by default.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// `states = { every, file }`: the CSV of particle states of the spec.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub states: Option<StatesSpec>,
    /// `vtk = { every, folder }`: a VTK series for ParaView.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vtk: Option<VtkSpec>,
    /// `checkpoint = { every }`: checkpoints to resume the run from (`repose run --resume`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint: Option<CheckpointSpec>,
}

/// `[output] checkpoint`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointSpec {
    /// Simulated time between checkpoints, > 0 [s].
    pub every: Time,
}

/// `[output] states`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatesSpec {
    /// Interval between rows of states, > 0 [s].
    pub every: Time,
    /// File name, relative to the output folder (default `"states.csv"`).
    #[serde(default = "default_states_file")]
    pub file: String,
}

fn default_states_file() -> String {
    "states.csv".into()
}

/// `[output] vtk`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VtkSpec {
    /// Interval between frames, > 0 [s].
    pub every: Time,
    /// Folder name, relative to the output folder (default `"vtk"`).
    #[serde(default = "default_vtk_folder")]
    pub folder: String,
}

fn default_vtk_folder() -> String {
    "vtk".into()
}

/// `region = { cylinder = { ... } }` or `region = { box = { ... } }`: a solid region of space.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RegionSpec {
    /// A solid finite cylinder.
    Cylinder(RegionCylinderSpec),
    /// An axis-aligned box.
    Box(RegionBoxSpec),
}

/// `cylinder = { base_centre, axis, radius, length }`: a solid cylinder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionCylinderSpec {
    /// Centre of the base disc [m].
    pub base_centre: [Length; 3],
    /// Axis direction, from the base towards the top; not zero [-].
    pub axis: [f64; 3],
    /// Radius, > 0 [m].
    pub radius: Length,
    /// Length along the axis, > 0 [m].
    pub length: Length,
}

/// `box = { min, max }`: an axis-aligned box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionBoxSpec {
    /// Corner with the smallest coordinates [m].
    pub min: [Length; 3],
    /// Corner with the largest coordinates, above `min` along x, y and z [m].
    pub max: [Length; 3],
}

/// One entry of a factory's `mix`: a shape, its material and its share by number.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixSpec {
    /// Name of the shape.
    pub shape: String,
    /// Name of the material.
    pub material: String,
    /// Share by number, > 0; the fractions are normalised over the mix. Required when the mix
    /// has more than one entry (default 1 for a single entry) [-].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fraction: Option<f64>,
}

/// `[[factories]]`: particles inserted into a region, all at once or at a rate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FactorySpec {
    /// Name, unique among the factories.
    pub name: String,
    /// Where the particles go; every component sphere lies wholly inside.
    pub region: RegionSpec,
    /// Particles to insert in all, ≥ 1 [-].
    pub count: u64,
    /// The shapes and materials made, with their number fractions.
    pub mix: Vec<MixSpec>,
    /// Insert at this rate from `start`: particle k is due at `start + k/rate`; not with `at`
    /// [1/s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<Rate>,
    /// With `rate`: the time the first particle is due, ≥ 0 (default 0) [s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<Time>,
    /// Insert every particle at this time, ≥ 0; not with `rate` [s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at: Option<Time>,
    /// Initial velocity of every particle (default 0) [m/s].
    #[serde(default)]
    pub velocity: [Velocity; 3],
    /// Keep new particles clear of the walls too (default true).
    #[serde(default = "default_true")]
    pub avoid_walls: bool,
}

fn default_true() -> bool {
    true
}

/// `below = { point, normal }`: the half-space behind a plane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BelowSpec {
    /// A point of the plane [m].
    pub point: [Length; 3],
    /// Normal towards the side that is kept; not zero (default [0, 0, 1]: bodies below the
    /// point's height are deleted) [-].
    #[serde(default = "default_up")]
    pub normal: [f64; 3],
}

fn default_up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// `[[sinks]]`: bodies whose centre of mass is in a region (or leaves it, or passes below a
/// plane) are deleted; exactly one of `below`, `outside`, `inside`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SinkSpec {
    /// Name, unique among the sinks.
    pub name: String,
    /// Delete the bodies behind the plane (below it, for an upward normal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub below: Option<BelowSpec>,
    /// Delete the bodies outside the region (the region is kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outside: Option<RegionSpec>,
    /// Delete the bodies inside the region.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inside: Option<RegionSpec>,
}

/// The rule keys of a sink.
pub const SINK_RULE_KEYS: [&str; 3] = ["below", "outside", "inside"];

impl SinkSpec {
    /// The rule keys this sink gives.
    pub fn rule_keys(&self) -> Vec<&'static str> {
        let given = [
            self.below.is_some(),
            self.outside.is_some(),
            self.inside.is_some(),
        ];
        SINK_RULE_KEYS
            .iter()
            .zip(given)
            .filter(|(_, g)| *g)
            .map(|(k, _)| *k)
            .collect()
    }
}

/// `[experiment.NAME]`: exactly one experiment preset.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    /// `[experiment.funnel_repose]`: the funnel piling test of the wood-pellet paper.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub funnel_repose: Option<FunnelReposeSpec>,
    /// `[experiment.lifting_cylinder]`: the static angle of repose of a heap left by a lifted
    /// cylinder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lifting_cylinder: Option<LiftingCylinderSpec>,
    /// `[experiment.rotating_drum]`: the rotating-drum test (dynamic angle of repose).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotating_drum: Option<RotatingDrumSpec>,
    /// `[experiment.hopper_discharge]`: the mass flow rate through a hopper's orifice.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hopper_discharge: Option<HopperDischargeSpec>,
    /// `[experiment.bulk_density]`: the loose bulk density by ISO 17828's container method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bulk_density: Option<BulkDensitySpec>,
}

/// The experiment keys of `[experiment]`.
pub const EXPERIMENT_KEYS: [&str; 5] = [
    "funnel_repose",
    "lifting_cylinder",
    "rotating_drum",
    "hopper_discharge",
    "bulk_density",
];

impl ExperimentSpec {
    /// The experiment keys given in this section.
    pub fn given(&self) -> Vec<&'static str> {
        let given = [
            self.funnel_repose.is_some(),
            self.lifting_cylinder.is_some(),
            self.rotating_drum.is_some(),
            self.hopper_discharge.is_some(),
            self.bulk_density.is_some(),
        ];
        EXPERIMENT_KEYS
            .iter()
            .zip(given)
            .filter(|(_, g)| *g)
            .map(|(k, _)| *k)
            .collect()
    }
}

/// `funnel_repose.base`: what the pile forms on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Base {
    /// A circular plate of `plate_radius` ("metallic base" in the paper).
    #[default]
    Plate,
    /// A container with a low border, in which the pellets first collect and form a bed
    /// ("pellet base" in the paper).
    PelletBed,
}

/// `lifting_cylinder.base`: what the heap forms on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CylinderBase {
    /// A circular plate of `plate_radius`.
    #[default]
    Plate,
    /// An unbounded floor, the plane z = 0.
    Floor,
}

/// `funnel_repose.generator = { radius, height, gap }`: the cylinder the pellets are generated in,
/// above the funnel inlet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeneratorSpec {
    /// Radius, > 0 and below the funnel inlet radius (default 90 mm, the paper's) [m].
    #[serde(default = "default_generator_radius")]
    pub radius: Length,
    /// Height, > 0 (default 20 mm, the paper's) [m].
    #[serde(default = "default_generator_height")]
    pub height: Length,
    /// Gap between the funnel inlet and the cylinder's bottom, ≥ 0 (default 10 mm) [m].
    #[serde(default = "default_generator_gap")]
    pub gap: Length,
}

impl Default for GeneratorSpec {
    fn default() -> Self {
        Self {
            radius: default_generator_radius(),
            height: default_generator_height(),
            gap: default_generator_gap(),
        }
    }
}

fn default_generator_radius() -> Length {
    Length::new(0.090)
}
fn default_generator_height() -> Length {
    Length::new(0.020)
}
fn default_generator_gap() -> Length {
    Length::new(0.010)
}

/// `funnel_repose.rest = { kinetic_energy_per_mass, max_speed, check_every }`: when the
/// particles count as at rest (before the gate opens, and before the pile is measured).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RestSpec {
    /// The particles' mean kinetic energy per unit mass (total kinetic energy over total mass)
    /// is below this, > 0 (default 1e-4 J/kg) [J/kg].
    #[serde(default = "default_rest_energy")]
    pub kinetic_energy_per_mass: SpecificEnergy,
    /// And no particle's centre of mass moves faster than this, > 0 (default 0.05 m/s) [m/s].
    #[serde(default = "default_rest_speed")]
    pub max_speed: Velocity,
    /// Interval between checks, > 0 (default 10 ms) [s].
    #[serde(default = "default_rest_every")]
    pub check_every: Time,
}

impl Default for RestSpec {
    fn default() -> Self {
        Self {
            kinetic_energy_per_mass: default_rest_energy(),
            max_speed: default_rest_speed(),
            check_every: default_rest_every(),
        }
    }
}

fn default_rest_speed() -> Velocity {
    Velocity::new(0.05)
}
fn default_rest_every() -> Time {
    Time::new(0.01)
}

/// `[experiment.funnel_repose]`: the funnel piling test (paper §2.2, §2.3.2). z = 0 is the base
/// surface; the funnel's axis is the z axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FunnelReposeSpec {
    /// Height of the funnel outlet above the base surface, > 0 (required; the paper uses 60 to
    /// 150 mm) [m].
    pub drop_height: Length,
    /// `"plate"` (default) or `"pellet-bed"`.
    #[serde(default)]
    pub base: Base,
    /// Radius of the plate (or of the container's floor), > 0 (default 102 mm) [m].
    #[serde(default = "default_plate_radius")]
    pub plate_radius: Length,
    /// Height of the container's border, > 0; only with `base = "pellet-bed"` (default 10 mm)
    /// [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub border_height: Option<Length>,
    /// Funnel inlet diameter, > the outlet diameter (default 210 mm) [m].
    #[serde(default = "default_inlet_diameter")]
    pub funnel_inlet_diameter: Length,
    /// Funnel outlet diameter, > 0 (default 60 mm) [m].
    #[serde(default = "default_outlet_diameter")]
    pub funnel_outlet_diameter: Length,
    /// Height of the funnel's cone, > 0 (default 130 mm, an assumption: the paper does not give
    /// it) [m].
    #[serde(default = "default_funnel_height")]
    pub funnel_height: Length,
    /// Length of a straight outlet tube below the cone, ≥ 0 (default 0: none) [m].
    #[serde(default)]
    pub outlet_tube_length: Length,
    /// The generator cylinder above the inlet.
    #[serde(default)]
    pub generator: GeneratorSpec,
    /// Pellets to generate, ≥ 1 (default 2000) [-].
    #[serde(default = "default_funnel_count")]
    pub count: u64,
    /// Pellets generated per second, > 0 (default 4000) [1/s].
    #[serde(default = "default_funnel_rate")]
    pub rate: Rate,
    /// The pellets: shapes, materials and number fractions, as a factory's `mix` (required).
    pub mix: Vec<MixSpec>,
    /// Name of the material of the walls (stainless steel; required).
    pub wall_material: String,
    /// When the particles count as at rest.
    #[serde(default)]
    pub rest: RestSpec,
    /// Longest time for the funnel to fill and its content to come to rest, > 0 (default 3 s)
    /// [s].
    #[serde(default = "default_fill_limit")]
    pub fill_time_limit: Time,
    /// Longest time for the funnel to empty once the gate is open, > 0 (default 4 s) [s].
    #[serde(default = "default_discharge_limit")]
    pub discharge_time_limit: Time,
    /// Longest time for the pile to come to rest once the funnel is empty, > 0 (default 3 s)
    /// [s].
    #[serde(default = "default_settle_limit")]
    pub settle_time_limit: Time,
}

/// Default height of the pellet-bed container's border (paper §2.2) [m].
pub const DEFAULT_BORDER_HEIGHT: f64 = 0.010;

fn default_plate_radius() -> Length {
    Length::new(0.102)
}
fn default_inlet_diameter() -> Length {
    Length::new(0.210)
}
fn default_outlet_diameter() -> Length {
    Length::new(0.060)
}
fn default_funnel_height() -> Length {
    Length::new(0.130)
}
fn default_funnel_count() -> u64 {
    2000
}
fn default_funnel_rate() -> Rate {
    Rate::new(4000.0)
}
fn default_fill_limit() -> Time {
    Time::new(3.0)
}
fn default_discharge_limit() -> Time {
    Time::new(4.0)
}
fn default_settle_limit() -> Time {
    Time::new(3.0)
}

/// `[experiment.lifting_cylinder]`: the lifting-cylinder test of the static angle of repose (the
/// "cylinder lift" or slump test of DEM calibration kits). A cylinder standing on a base is
/// filled, its content comes to rest, the cylinder is lifted at `lift_speed` and taken away once
/// it is clear of the particles, and the heap left on the base is measured at rest. z = 0 is the
/// base surface; the cylinder's axis is the z axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiftingCylinderSpec {
    /// Inner diameter of the cylinder, > 0 (default 100 mm) [m].
    #[serde(default = "default_cylinder_diameter")]
    pub cylinder_diameter: Length,
    /// Height of the cylinder, > 0 (default twice the diameter) [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cylinder_height: Option<Length>,
    /// `"plate"` (default) or `"floor"`.
    #[serde(default)]
    pub base: CylinderBase,
    /// Radius of the plate, > half the cylinder diameter; only with `base = "plate"` (default
    /// 1.5 times the cylinder diameter) [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plate_radius: Option<Length>,
    /// Particles to fill the cylinder with, >= 1 (default 1000) [-].
    #[serde(default = "default_cylinder_count")]
    pub count: u64,
    /// Particles made per second inside the cylinder, > 0; when absent all are placed at once at
    /// t = 0 (more fit in the cylinder at a rate, as the first ones fall out of the way) [1/s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<Rate>,
    /// The particles: shapes, materials and number fractions, as a factory's `mix` (required).
    pub mix: Vec<MixSpec>,
    /// Name of the material of the cylinder and the base (required).
    pub wall_material: String,
    /// Speed the cylinder is lifted at, > 0 (default 10 mm/s) [m/s].
    #[serde(default = "default_lift_speed")]
    pub lift_speed: Velocity,
    /// When the particles count as at rest (after the fill, and before the heap is measured).
    #[serde(default)]
    pub rest: RestSpec,
    /// Longest time for the particles to settle in the cylinder, from t = 0, > 0 (default 3 s)
    /// [s].
    #[serde(default = "default_fill_limit")]
    pub fill_time_limit: Time,
    /// Longest time for the lift, > 0 (default the time to lift the cylinder by 1.5 times its
    /// height) [s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lift_time_limit: Option<Time>,
    /// Longest time for the heap to come to rest once the cylinder is clear, > 0 (default 3 s)
    /// [s].
    #[serde(default = "default_settle_limit")]
    pub settle_time_limit: Time,
}

impl LiftingCylinderSpec {
    /// The cylinder's height, given or by default twice its diameter [m].
    pub fn cylinder_height_si(&self) -> f64 {
        self.cylinder_height
            .map_or(2.0 * self.cylinder_diameter.si(), |h| h.si())
    }

    /// The plate's radius, given or by default 1.5 times the cylinder diameter [m].
    pub fn plate_radius_si(&self) -> f64 {
        self.plate_radius
            .map_or(1.5 * self.cylinder_diameter.si(), |r| r.si())
    }

    /// The lift's time limit, given or by default the time to lift the cylinder by 1.5 times
    /// its height [s].
    pub fn lift_time_limit_si(&self) -> f64 {
        self.lift_time_limit.map_or(
            1.5 * self.cylinder_height_si() / self.lift_speed.si(),
            |t| t.si(),
        )
    }
}

fn default_cylinder_diameter() -> Length {
    Length::new(0.100)
}
fn default_cylinder_count() -> u64 {
    1000
}
fn default_lift_speed() -> Velocity {
    Velocity::new(0.010)
}
