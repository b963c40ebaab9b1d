//! `[[measurements]]`: the schema and the checks of user-defined measurements (the lab's
//! `measurements` module samples and reduces them).
//!
//! | key | value | default |
//! |---|---|---|
//! | `name` | unique among the measurements: the key in `summary.json`'s `measurements` | required |
//! | `across` | `"max"`, `"min"`, `"mean"`, `"sum"`, `"count"`: a particle field reduced over the particles | one of `across`, `crossed`, `wall_force` |
//! | `field` | `"x"` `"y"` `"z"` `"vx"` `"vy"` `"vz"` `"speed"` `"wx"` `"wy"` `"wz"` `"kinetic_energy"` `"mass"` (with `across`, not with `"count"`) | required with `across` |
//! | `particles` | `"all"`, `{ material = NAME }` or `{ shape = NAME }` (not with `wall_force`) | `"all"` |
//! | `inside` | a region, as a factory's: only the particles whose centre is inside (with `across`) | everywhere |
//! | `crossed` | `{ point, normal }`: the net mass that crossed the plane along the normal since the start [kg] | |
//! | `wall_force` | `{ wall = NAME, component }`: the particles' force on the wall, `"x"`, `"y"`, `"z"` or `"magnitude"` [N] | component `"magnitude"` |
//! | `window` | `[start, end]`, q times, 0 ≤ start < end | the whole run |
//! | `in_time` | `"max"`, `"min"`, `"mean"`, `"final"`: over the samples in the window | `"final"` |
//! | `every` | q time > 0: samples at t = 0, every, 2·every, ... | 1 ms |

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::document::{index, join};
use crate::errors::ErrorKind;
use crate::problems::{Problems, exact};
use crate::read::Partial;
use crate::schema::RegionSpec;
use crate::units::{Length, Time};
use crate::validate::{check_region, reference};

/// Default interval between samples [s].
pub const DEFAULT_EVERY: f64 = 1e-3;

/// The keys that say what a measurement samples; exactly one is given.
pub const QUANTITY_KEYS: [&str; 3] = ["across", "crossed", "wall_force"];

/// `[[measurements]]`: one number reduced from the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementSpec {
    /// Name, unique among the measurements.
    pub name: String,
    /// A particle field (with `across`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<FieldChoice>,
    /// Which particles (default all).
    #[serde(default, skip_serializing_if = "ParticlesSpec::is_all")]
    pub particles: ParticlesSpec,
    /// Only the particles whose centre of mass is inside this region (with `across`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inside: Option<RegionSpec>,
    /// The reduction over the particles of each sample.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub across: Option<AcrossChoice>,
    /// The net mass that crossed a plane.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crossed: Option<CrossedSpec>,
    /// The particles' force on a wall.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_force: Option<WallForceSpec>,
    /// Samples are taken in `[start, end]` only (default the whole run) [s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<[Time; 2]>,
    /// The reduction over the samples (default the last one).
    #[serde(default = "default_in_time")]
    pub in_time: InTimeChoice,
    /// Interval between samples, > 0 (default 1 ms) [s].
    #[serde(default = "default_every")]
    pub every: Time,
}

fn default_in_time() -> InTimeChoice {
    InTimeChoice::Final
}

fn default_every() -> Time {
    Time::new(DEFAULT_EVERY)
}

impl MeasurementSpec {
    /// The quantity keys this measurement gives.
    pub fn quantity_keys(&self) -> Vec<&'static str> {
        let given = [
            self.across.is_some(),
            self.crossed.is_some(),
            self.wall_force.is_some(),
        ];
        QUANTITY_KEYS
            .iter()
            .zip(given)
            .filter(|(_, g)| *g)
            .map(|(k, _)| *k)
            .collect()
    }
}

/// `field`: a per-particle field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldChoice {
    X,
    Y,
    Z,
    Vx,
    Vy,
    Vz,
    Speed,
    Wx,
    Wy,
    Wz,
    KineticEnergy,
    Mass,
}

/// `across`: the reduction over the particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AcrossChoice {
    Max,
    Min,
    Mean,
    Sum,
    Count,
}

/// `in_time`: the reduction over the samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InTimeChoice {
    Max,
    Min,
    Mean,
    Final,
}

/// `wall_force.component`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComponentChoice {
    X,
    Y,
    Z,
    #[default]
    Magnitude,
}

/// `crossed = { point, normal }`: a plane and the direction of crossing that counts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrossedSpec {
    /// A point of the plane [m].
    pub point: [Length; 3],
    /// The direction of crossing that adds mass; not zero (normalised on reading) [-].
    pub normal: [f64; 3],
}

/// `wall_force = { wall, component }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallForceSpec {
    /// Name of the wall (one of `[[walls]]` or of an experiment's).
    pub wall: String,
    /// Which component of the force (default `"magnitude"`).
    #[serde(default)]
    pub component: ComponentChoice,
}

/// `particles`: `"all"`, `{ material = NAME }` or `{ shape = NAME }`.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub enum ParticlesSpec {
    #[default]
    All,
    Material(String),
    Shape(String),
}

impl ParticlesSpec {
    fn is_all(&self) -> bool {
        *self == ParticlesSpec::All
    }
}

impl Serialize for ParticlesSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ParticlesSpec::All => s.serialize_str("all"),
            ParticlesSpec::Material(m) => BTreeMap::from([("material", m)]).serialize(s),
            ParticlesSpec::Shape(m) => BTreeMap::from([("shape", m)]).serialize(s),
        }
    }
}

/// The table form of `particles`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ParticlesTable {
    material: Option<String>,
    shape: Option<String>,
}

impl<'de> Deserialize<'de> for ParticlesSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = ParticlesSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"all\", { material = \"NAME\" } or { shape = \"NAME\" }")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ParticlesSpec, E> {
                if v == "all" {
                    Ok(ParticlesSpec::All)
                } else {
                    Err(E::custom(format!(
                        "unknown choice `{v}`: write \"all\", {{ material = \"{v}\" }} or \
                         {{ shape = \"{v}\" }}"
                    )))
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<ParticlesSpec, A::Error> {
                let t =
                    ParticlesTable::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                match (t.material, t.shape) {
                    (Some(m), None) => Ok(ParticlesSpec::Material(m)),
                    (None, Some(s)) => Ok(ParticlesSpec::Shape(s)),
                    _ => Err(serde::de::Error::custom(
                        "give exactly one of `material` or `shape`",
                    )),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// Checks every measurement that read: one quantity key with the keys it takes, names unique,
/// references to materials and shapes, the plane, the window and the interval.
pub(crate) fn check(p: &Partial, out: &mut Problems<'_, '_>) {
    let mut names = BTreeSet::new();
    let materials: BTreeSet<&str> = p.materials.keys().map(String::as_str).collect();
    let shapes: BTreeSet<&str> = p.shapes.keys().map(String::as_str).collect();
    for (i, m) in &p.measurements {
        let key = index("measurements", *i);
        // An item with a key already refused (a typo) is not checked further: what looks
        // missing may be the misspelt key.
        let prefix = format!("{key}.");
        if out
            .errors
            .iter()
            .any(|e| e.key == key || e.key.starts_with(&prefix))
        {
            continue;
        }
        if m.name.trim().is_empty() {
            out.error(
                ErrorKind::InvalidValue,
                join(&key, "name"),
                "the measurement's name is empty",
                Some("give it a name, the key of its value in summary.json".to_string()),
            );
        } else if !names.insert(m.name.as_str()) {
            out.error(
                ErrorKind::DuplicateName,
                join(&key, "name"),
                format!("a second measurement is named `{}`", m.name),
                Some("measurement names must be unique".to_string()),
            );
        }
        let given = m.quantity_keys();
        if given.len() != 1 {
            let message = if given.is_empty() {
                "the measurement says nothing to sample".to_string()
            } else {
                format!(
                    "the measurement gives {}: only one may be given",
                    given
                        .iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(" and ")
                )
            };
            out.error(
                ErrorKind::MissingKey,
                key.clone(),
                message,
                Some(
                    "give exactly one of `across` (with `field`: a particle field reduced over \
                     the particles), `crossed = { point, normal }` or `wall_force = { wall }`"
                        .to_string(),
                ),
            );
            continue;
        }
        // Keys that belong to another kind of measurement.
        let stray = |k: &str, present: bool, out: &mut Problems<'_, '_>, takes: &str| {
            if present {
                out.error(
                    ErrorKind::InvalidValue,
                    join(&key, k),
                    format!("`{k}` has no meaning for a measurement with `{}`", given[0]),
                    Some(format!("`{k}` goes with {takes}; remove it")),
                );
            }
        };
        match given[0] {
            "across" => {
                let count = m.across == Some(AcrossChoice::Count);
                if m.field.is_none() && !count {
                    out.error(
                        ErrorKind::MissingKey,
                        key.clone(),
                        "the measurement reduces a particle field but gives no `field`",
                        Some(
                            "add `field = \"z\"` (x y z vx vy vz speed wx wy wz kinetic_energy \
                             mass)"
                                .to_string(),
                        ),
                    );
                }
                if m.field.is_some() && count {
                    out.error(
                        ErrorKind::InvalidValue,
                        join(&key, "field"),
                        "`across = \"count\"` counts the particles and reads no field",
                        Some("remove `field`, or reduce it with max, min, mean or sum".to_string()),
                    );
                }
                if let Some(r) = &m.inside {
                    check_region(&join(&key, "inside"), r, out);
                }
            }
            "crossed" => {
                stray("field", m.field.is_some(), out, "`across`");
                stray("inside", m.inside.is_some(), out, "`across`");
                if let Some(c) = &m.crossed {
                    let n = c.normal;
                    if !n.iter().all(|x| x.is_finite()) || n.iter().all(|&x| x == 0.0) {
                        out.error(
                            ErrorKind::OutOfRange,
                            join(&join(&key, "crossed"), "normal"),
                            format!(
                                "the direction [{}, {}, {}] is zero or not finite",
                                exact(n[0]),
                                exact(n[1]),
                                exact(n[2])
                            ),
                            Some(
                                "give the direction of crossing that counts, e.g. [0, 0, -1] \
                                 for falling through a horizontal plane"
                                    .to_string(),
                            ),
                        );
                    }
                }
            }
            _ => {
                stray("field", m.field.is_some(), out, "`across`");
                stray("inside", m.inside.is_some(), out, "`across`");
                stray(
                    "particles",
                    !m.particles.is_all(),
                    out,
                    "`across` or `crossed`",
                );
            }
        }
        match &m.particles {
            ParticlesSpec::All => {}
            ParticlesSpec::Material(name) => {
                reference(
                    out,
                    join(&join(&key, "particles"), "material"),
                    name,
                    "material",
                    "materials",
                    &materials,
                    &p.broken_materials,
                );
            }
            ParticlesSpec::Shape(name) => {
                reference(
                    out,
                    join(&join(&key, "particles"), "shape"),
                    name,
                    "shape",
                    "shapes",
                    &shapes,
                    &p.broken_shapes,
                );
            }
        }
        let every = m.every.si();
        if every.is_nan() || every <= 0.0 {
            out.error(
                ErrorKind::OutOfRange,
                join(&key, "every"),
                format!(
                    "every = {} is out of range: it must be > 0 (s)",
                    exact(every)
                ),
                Some("the interval between samples, e.g. \"1 ms\"".to_string()),
            );
        }
        if let Some([start, end]) = m.window {
            let (a, b) = (start.si(), end.si());
            if !(a >= 0.0 && b > a) {
                out.error(
                    ErrorKind::OutOfRange,
                    join(&key, "window"),
                    format!(
                        "the window [{} s, {} s] is empty or starts before 0",
                        exact(a),
                        exact(b)
                    ),
                    Some("write window = [start, end] with 0 <= start < end".to_string()),
                );
            } else if let Some(d) = p.simulation.as_ref().map(|s| s.duration.si())
                && d > 0.0
                && b > d
            {
                let what = if a >= d {
                    "the run ends before it opens, so the measurement has no value".to_string()
                } else {
                    format!(
                        "it is cut there: the value is over [{} s, {} s]",
                        exact(a),
                        exact(d)
                    )
                };
                out.warn(
                    join(&key, "window"),
                    format!(
                        "the window [{} s, {} s] ends after the run's duration ({} s): {what}",
                        exact(a),
                        exact(b),
                        exact(d)
                    ),
                    Some(
                        "end the window by simulation.duration, or raise the duration".to_string(),
                    ),
                );
            }
        }
    }
}

/// Checks that each `wall_force` names a wall of the built world (the case's walls and the
/// experiment's), listing them when not.
pub(crate) fn check_walls(p: &Partial, walls: &[&str], out: &mut Problems<'_, '_>) {
    let defined: BTreeSet<&str> = walls.iter().copied().collect();
    for (i, m) in &p.measurements {
        if let Some(f) = &m.wall_force
            && !defined.contains(f.wall.as_str())
        {
            let key = join(&join(&index("measurements", *i), "wall_force"), "wall");
            reference(
                out,
                key,
                &f.wall,
                "wall",
                "walls",
                &defined,
                &BTreeSet::new(),
            );
        }
    }
}
