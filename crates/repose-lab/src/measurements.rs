//! User-defined measurements: a quantity sampled from the world at a regular interval, reduced
//! first over the particles (`across`) and then over a time window (`in_time`) into one number.
//!
//! A [`Measurement`] says what to sample ([`Quantity`]: a particle field reduced over the selected
//! particles, the mass that crossed a plane, or a component of a wall's force), when (`every`,
//! inside an optional `window`) and how the samples become one value ([`InTime`]). The running
//! state of each is a plain [`MeasurementState`] (numbers and one vector), so that a checkpoint can
//! store it and a resumed run continue it; [`Measurements::observe`] advances every state after a
//! step and [`Measurements::results`] gives the values.
//!
//! The two reductions, [`Across::reduce`] and [`TimeReduction`], know nothing of the engine: they
//! fold plain numbers. Only the sampling ([`Quantity::sample`]) reads the world.

use glam::DVec3;
use repose_dem::ids::{MaterialId, ShapeId};
use repose_dem::region::Region;
use repose_dem::world::World;
use serde::{Deserialize, Serialize};

/// A per-particle (per-body) field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Centre-of-mass x [m].
    X,
    /// Centre-of-mass y [m].
    Y,
    /// Centre-of-mass z [m].
    Z,
    /// Velocity x [m/s].
    Vx,
    /// Velocity y [m/s].
    Vy,
    /// Velocity z [m/s].
    Vz,
    /// Speed |v| [m/s].
    Speed,
    /// Angular velocity x, world frame [rad/s].
    Wx,
    /// Angular velocity y, world frame [rad/s].
    Wy,
    /// Angular velocity z, world frame [rad/s].
    Wz,
    /// Kinetic energy, translational and rotational, `½ m v² + ½ ω·L` [J].
    KineticEnergy,
    /// Mass [kg].
    Mass,
}

impl Field {
    /// The field of body `i`.
    #[inline]
    pub fn of(self, world: &World, i: usize) -> f64 {
        let b = &world.bodies;
        match self {
            Field::X => b.position[i].x,
            Field::Y => b.position[i].y,
            Field::Z => b.position[i].z,
            Field::Vx => b.velocity[i].x,
            Field::Vy => b.velocity[i].y,
            Field::Vz => b.velocity[i].z,
            Field::Speed => b.velocity[i].length(),
            Field::Wx => b.omega[i].x,
            Field::Wy => b.omega[i].y,
            Field::Wz => b.omega[i].z,
            Field::KineticEnergy => {
                0.5 * b.mass[i] * b.velocity[i].length_squared()
                    + 0.5 * b.omega[i].dot(b.angular_momentum[i])
            }
            Field::Mass => b.mass[i],
        }
    }

    /// The field's unit.
    pub fn unit(self) -> &'static str {
        match self {
            Field::X | Field::Y | Field::Z => "m",
            Field::Vx | Field::Vy | Field::Vz | Field::Speed => "m/s",
            Field::Wx | Field::Wy | Field::Wz => "rad/s",
            Field::KineticEnergy => "J",
            Field::Mass => "kg",
        }
    }
}

/// Which particles a measurement looks at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Selection {
    /// Every particle.
    All,
    /// The particles of one material.
    Material(MaterialId),
    /// The particles of one shape.
    Shape(ShapeId),
}

impl Selection {
    /// Whether body `i` is selected.
    #[inline]
    pub fn contains(self, world: &World, i: usize) -> bool {
        match self {
            Selection::All => true,
            Selection::Material(m) => world.bodies.material[i] == m.0,
            Selection::Shape(s) => world.bodies.shape[i] == s.0,
        }
    }
}

/// The reduction over the particles of one sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Across {
    Max,
    Min,
    Mean,
    Sum,
    /// The number of particles (the field is not read).
    Count,
}

impl Across {
    /// Folds `values`; `None` for the max, min or mean of no values (the sum and count of none
    /// are 0).
    pub fn reduce(self, values: impl IntoIterator<Item = f64>) -> Option<f64> {
        let mut n = 0u64;
        let mut acc = match self {
            Across::Max => f64::NEG_INFINITY,
            Across::Min => f64::INFINITY,
            Across::Mean | Across::Sum | Across::Count => 0.0,
        };
        for v in values {
            n += 1;
            acc = match self {
                Across::Max => acc.max(v),
                Across::Min => acc.min(v),
                Across::Mean | Across::Sum => acc + v,
                Across::Count => acc + 1.0,
            };
        }
        match self {
            Across::Sum | Across::Count => Some(acc),
            _ if n == 0 => None,
            Across::Mean => Some(acc / n as f64),
            Across::Max | Across::Min => Some(acc),
        }
    }
}

/// The reduction over the samples of the window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InTime {
    Max,
    Min,
    /// The mean of the samples (equally spaced: the time average).
    Mean,
    /// The last sample.
    Final,
}

/// The running reduction of samples over time: plain numbers, so a checkpoint can store it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimeReduction {
    /// Samples that had a value [-].
    pub samples: u64,
    /// Running max, min, sum or last value, by the [`InTime`] it serves.
    pub accumulator: f64,
    /// Time of the extreme (max, min) or last sample taken into the accumulator [s].
    pub at: f64,
}

impl TimeReduction {
    /// Takes the sample `value` at time `t` [s].
    pub fn add(&mut self, how: InTime, t: f64, value: f64) {
        let first = self.samples == 0;
        self.samples += 1;
        let (keep, take) = match how {
            InTime::Max => (first || value > self.accumulator, value),
            InTime::Min => (first || value < self.accumulator, value),
            InTime::Mean => (
                true,
                if first {
                    value
                } else {
                    self.accumulator + value
                },
            ),
            InTime::Final => (true, value),
        };
        if keep {
            self.accumulator = take;
            self.at = t;
        }
    }

    /// The reduced value; `None` before the first sample.
    pub fn value(&self, how: InTime) -> Option<f64> {
        match (self.samples, how) {
            (0, _) => None,
            (n, InTime::Mean) => Some(self.accumulator / n as f64),
            _ => Some(self.accumulator),
        }
    }
}

/// A component of a force.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    X,
    Y,
    Z,
    Magnitude,
}

impl Component {
    /// The component of `f`.
    pub fn of(self, f: DVec3) -> f64 {
        match self {
            Component::X => f.x,
            Component::Y => f.y,
            Component::Z => f.z,
            Component::Magnitude => f.length(),
        }
    }
}

/// What one sample reads.
#[derive(Clone, Debug, PartialEq)]
pub enum Quantity {
    /// A field of the selected particles (those whose centre of mass is inside `inside`, when
    /// given), reduced across them.
    Particles {
        field: Field,
        selection: Selection,
        inside: Option<Region>,
        across: Across,
    },
    /// The net mass of the selected particles whose centre of mass crossed the plane through
    /// `point` in the direction of the unit `normal` since the start: a crossing along the normal
    /// adds the particle's mass, one back subtracts it. Checked after every step [kg].
    CrossedMass {
        selection: Selection,
        point: DVec3,
        normal: DVec3,
    },
    /// A component of the force of the particles on wall number `wall` in the last step [N].
    WallForce { wall: usize, component: Component },
}

impl Quantity {
    /// The unit of a sample.
    pub fn unit(&self) -> &'static str {
        match self {
            Quantity::Particles {
                across: Across::Count,
                ..
            } => "-",
            Quantity::Particles { field, .. } => field.unit(),
            Quantity::CrossedMass { .. } => "kg",
            Quantity::WallForce { .. } => "N",
        }
    }

    /// The value of this quantity now, given the wall forces of the last step (`wall_forces`,
    /// one per wall [N]) and the state of a crossing count; `None` when it has none (the max, min
    /// or mean of no particles, a wall that does not exist).
    pub fn sample(&self, world: &World, wall_forces: &[DVec3], state: &Crossings) -> Option<f64> {
        match self {
            Quantity::Particles {
                field,
                selection,
                inside,
                across,
            } => {
                let b = &world.bodies;
                let chosen = (0..b.len()).filter(|&i| {
                    selection.contains(world, i)
                        && inside.as_ref().is_none_or(|r| r.contains(b.position[i]))
                });
                match across {
                    Across::Count => across.reduce(chosen.map(|_| 0.0)),
                    _ => across.reduce(chosen.map(|i| field.of(world, i))),
                }
            }
            Quantity::CrossedMass { .. } => Some(state.mass),
            Quantity::WallForce { wall, component } => {
                wall_forces.get(*wall).map(|&f| component.of(f))
            }
        }
    }
}

/// Which side of a plane each particle was last seen on, and the net mass that crossed it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Crossings {
    /// Per particle id: 0 not seen yet, 1 before the plane (against the normal), −1 past it (on
    /// the normal's side) [-].
    pub side: Vec<i8>,
    /// Net mass that crossed along the normal [kg].
    pub mass: f64,
}

impl Crossings {
    /// Updates the sides of the selected particles, adding the mass of each that crossed along
    /// the normal since it was last seen and subtracting that of each that crossed back.
    pub fn update(&mut self, world: &World, selection: Selection, point: DVec3, normal: DVec3) {
        let b = &world.bodies;
        for i in 0..b.len() {
            if !selection.contains(world, i) {
                continue;
            }
            let id = b.id[i] as usize;
            if id >= self.side.len() {
                self.side.resize(id + 1, 0);
            }
            // On the plane counts as not yet across.
            let now: i8 = if (b.position[i] - point).dot(normal) > 0.0 {
                -1
            } else {
                1
            };
            let before = self.side[id];
            if before == 1 && now == -1 {
                self.mass += b.mass[i];
            } else if before == -1 && now == 1 {
                self.mass -= b.mass[i];
            }
            self.side[id] = now;
        }
    }
}

/// One measurement: what, how often, over which window, and how the samples are reduced.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    /// Its name, the key in `summary.json`'s `measurements`.
    pub name: String,
    pub quantity: Quantity,
    /// Samples are taken in `[start, end]` only; the whole run when `None` [s].
    pub window: Option<(f64, f64)>,
    pub in_time: InTime,
    /// Interval between samples, on the grid t = k·every from t = 0 [s].
    pub every: f64,
}

/// The running state of one measurement: plain data, for a checkpoint to store.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeasurementState {
    /// Index k of the next sample time k·every [-].
    pub next_sample: u64,
    /// Samples due in the window that had no value (the max of no particles) [-].
    pub empty_samples: u64,
    /// The reduction of the samples so far.
    pub reduction: TimeReduction,
    /// For a crossed mass: the particles' sides and the mass so far.
    pub crossings: Crossings,
}

/// The value of one measurement at the end of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasurementResult {
    pub name: String,
    /// `None` when no sample had a value; then `reason` says why.
    pub value: Option<f64>,
    /// The unit of the value.
    pub unit: &'static str,
    /// Samples taken [-].
    pub samples: u64,
    /// For a max or min over time: when it was reached; for the final value: the time of the
    /// last sample [s].
    pub at: Option<f64>,
    pub reason: Option<String>,
    /// When the run ended inside the measurement's window, so that the value is over its part
    /// up to the end: the window cut, in words.
    pub cut: Option<String>,
}

/// Every measurement of a run with its state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Measurements {
    pub definitions: Vec<Measurement>,
    /// One per definition, in order.
    pub states: Vec<MeasurementState>,
}

/// A sample is due when the time is within this fraction of `every` of its grid time, so that
/// rounding in `k·dt` does not push a sample to the next step.
const GRID_TOLERANCE: f64 = 1e-9;

impl Measurements {
    /// The measurements `definitions`, none sampled yet.
    pub fn new(definitions: Vec<Measurement>) -> Self {
        let states = vec![MeasurementState::default(); definitions.len()];
        Self {
            definitions,
            states,
        }
    }

    /// Whether there is nothing to measure.
    pub fn is_empty(&self) -> bool {
        self.definitions.is_empty()
    }

    /// Takes the samples due at the world's current time (call it after every step, and once
    /// at t = 0); `wall_forces` are the forces on the walls in the last step [N].
    pub fn observe(&mut self, world: &World, wall_forces: &[DVec3]) {
        let t = world.time;
        for (m, s) in self.definitions.iter().zip(&mut self.states) {
            if let Quantity::CrossedMass {
                selection,
                point,
                normal,
            } = &m.quantity
            {
                s.crossings.update(world, *selection, *point, *normal);
            }
            let grid = s.next_sample as f64 * m.every;
            if t + GRID_TOLERANCE * m.every < grid {
                continue;
            }
            // The next grid time after t (several are skipped when `every` is below the step).
            s.next_sample = ((t + GRID_TOLERANCE * m.every) / m.every).floor() as u64 + 1;
            if let Some((start, end)) = m.window
                && (t + GRID_TOLERANCE * m.every < start || t - GRID_TOLERANCE * m.every > end)
            {
                continue;
            }
            match m.quantity.sample(world, wall_forces, &s.crossings) {
                Some(v) => s.reduction.add(m.in_time, t, v),
                None => s.empty_samples += 1,
            }
        }
    }

    /// The value of each measurement, with the end time of the run `end` [s] for the reasons.
    pub fn results(&self, end: f64) -> Vec<MeasurementResult> {
        self.definitions
            .iter()
            .zip(&self.states)
            .map(|(m, s)| {
                let value = s.reduction.value(m.in_time);
                let reason = value.is_none().then(|| match m.window {
                    Some((start, _)) if end < start => format!(
                        "the run ended at t = {end} s, before the window opened at {start} s"
                    ),
                    _ if s.empty_samples > 0 => format!(
                        "none of its {} samples found a particle to reduce",
                        s.empty_samples
                    ),
                    _ => "no sample was taken".to_string(),
                });
                let cut = match m.window {
                    Some((start, stop)) if value.is_some() && end < stop - GRID_TOLERANCE * m.every => {
                        Some(format!(
                            "the run ended at t = {end} s, inside its window [{start} s, {stop} s]: \
                             the value is over [{start} s, {end} s] only"
                        ))
                    }
                    _ => None,
                };
                MeasurementResult {
                    name: m.name.clone(),
                    value,
                    unit: m.quantity.unit(),
                    samples: s.reduction.samples,
                    at: value.map(|_| s.reduction.at),
                    reason,
                    cut,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;
    use repose_dem::contact::ContactModel;
    use repose_dem::material::{Material, PairTable};
    use repose_dem::shape::Shape;
    use repose_dem::walls::{Plane, WallGeometry};
    use repose_dem::world::{BodyState, Wall};

    /// Three balls of 1, 2 and 3 kg-ish (radius 0.1 m, densities chosen per material): two of
    /// material 0 and shape 0, one of material 1 and shape 1, at z = 1, 2, 3 m with vz = −1, 0, 2.
    fn synthetic() -> World {
        let material = |name: &str, density: f64| Material {
            name: name.into(),
            density,
            young_modulus: 1e7,
            poisson_ratio: 0.3,
        };
        let mut w = World::new(
            vec![material("a", 1000.0), material("b", 2000.0)],
            PairTable::new(2),
            vec![Shape::sphere("small", 0.1), Shape::sphere("large", 0.2)],
            ContactModel::default(),
            DVec3::ZERO,
        );
        for (shape, mat, z, vz, wz) in [
            (0, 0, 1.0, -1.0, 0.0),
            (0, 0, 2.0, 0.0, 3.0),
            (1, 1, 3.0, 2.0, 0.0),
        ] {
            w.add_body(
                ShapeId(shape),
                MaterialId(mat),
                BodyState {
                    position: DVec3::new(0.0, 0.0, z),
                    velocity: DVec3::new(0.0, 0.0, vz),
                    omega: DVec3::new(0.0, 0.0, wz),
                    orientation: DQuat::IDENTITY,
                },
                None,
            );
        }
        w.walls.push(Wall::new(
            "floor",
            MaterialId(0),
            WallGeometry::Plane(Plane::new(DVec3::ZERO, DVec3::Z).unwrap()),
        ));
        w
    }

    fn particles(field: Field, selection: Selection, across: Across) -> Quantity {
        Quantity::Particles {
            field,
            selection,
            inside: None,
            across,
        }
    }

    #[test]
    fn across_reducers_on_plain_numbers() {
        let v = [3.0, -1.0, 4.0];
        assert_eq!(Across::Max.reduce(v), Some(4.0));
        assert_eq!(Across::Min.reduce(v), Some(-1.0));
        assert_eq!(Across::Mean.reduce(v), Some(2.0));
        assert_eq!(Across::Sum.reduce(v), Some(6.0));
        assert_eq!(Across::Count.reduce(v), Some(3.0));
        for a in [Across::Max, Across::Min, Across::Mean] {
            assert_eq!(a.reduce([]), None, "{a:?} of nothing");
        }
        assert_eq!(Across::Sum.reduce([]), Some(0.0));
        assert_eq!(Across::Count.reduce([]), Some(0.0));
    }

    #[test]
    fn time_reducers_on_plain_numbers() {
        let samples = [(0.0, 2.0), (1.0, 5.0), (2.0, -1.0), (3.0, 3.0)];
        let run = |how| {
            let mut r = TimeReduction::default();
            assert_eq!(r.value(how), None);
            for (t, v) in samples {
                r.add(how, t, v);
            }
            (r.value(how).unwrap(), r.at)
        };
        assert_eq!(run(InTime::Max), (5.0, 1.0));
        assert_eq!(run(InTime::Min), (-1.0, 2.0));
        assert_eq!(run(InTime::Mean).0, 2.25);
        assert_eq!(run(InTime::Final), (3.0, 3.0));
    }

    #[test]
    fn particle_fields_and_selections_on_a_synthetic_world() {
        let w = synthetic();
        let state = Crossings::default();
        let sample = |q: Quantity| q.sample(&w, &[], &state);
        assert_eq!(
            sample(particles(Field::Z, Selection::All, Across::Max)),
            Some(3.0)
        );
        assert_eq!(
            sample(particles(Field::Z, Selection::All, Across::Min)),
            Some(1.0)
        );
        assert_eq!(
            sample(particles(Field::Vz, Selection::All, Across::Sum)),
            Some(1.0)
        );
        assert_eq!(
            sample(particles(
                Field::Z,
                Selection::Material(MaterialId(0)),
                Across::Mean
            )),
            Some(1.5)
        );
        assert_eq!(
            sample(particles(
                Field::Speed,
                Selection::Shape(ShapeId(1)),
                Across::Max
            )),
            Some(2.0)
        );
        assert_eq!(
            sample(particles(Field::Wz, Selection::All, Across::Max)),
            Some(3.0)
        );
        assert_eq!(
            sample(particles(
                Field::X,
                Selection::Material(MaterialId(1)),
                Across::Count
            )),
            Some(1.0)
        );
        // ½ m v² + ½ I ω² summed: ball 0 moves, ball 1 spins, ball 2 moves.
        let b = &w.bodies;
        let i1 = 0.4 * b.mass[1] * 0.01;
        let expected = 0.5 * b.mass[0] + 0.5 * i1 * 9.0 + 0.5 * b.mass[2] * 4.0;
        let ke = sample(particles(Field::KineticEnergy, Selection::All, Across::Sum)).unwrap();
        assert!(
            (ke - expected).abs() < 1e-12 * expected,
            "{ke} against {expected}"
        );
        let mass = sample(particles(Field::Mass, Selection::All, Across::Sum)).unwrap();
        assert!((mass - w.total_mass()).abs() < 1e-12 * mass);
        // A region: the box around the first two balls only.
        let inside = Quantity::Particles {
            field: Field::Mass,
            selection: Selection::All,
            inside: Some(Region::Box {
                min: DVec3::new(-1.0, -1.0, 0.5),
                max: DVec3::new(1.0, 1.0, 2.5),
            }),
            across: Across::Sum,
        };
        assert_eq!(sample(inside), Some(b.mass[0] + b.mass[1]));
        // The max of nobody has no value.
        assert_eq!(
            sample(particles(
                Field::Z,
                Selection::Shape(ShapeId(7)),
                Across::Max
            )),
            None
        );
        let force = Quantity::WallForce {
            wall: 0,
            component: Component::Z,
        };
        assert_eq!(
            force.sample(&w, &[DVec3::new(3.0, 0.0, 4.0)], &state),
            Some(4.0)
        );
        let size = Quantity::WallForce {
            wall: 0,
            component: Component::Magnitude,
        };
        assert_eq!(
            size.sample(&w, &[DVec3::new(3.0, 0.0, 4.0)], &state),
            Some(5.0)
        );
    }

    #[test]
    fn crossed_mass_counts_net_crossings_along_the_normal() {
        let mut w = synthetic();
        let mut c = Crossings::default();
        // The plane z = 1.5, crossing downwards.
        let (point, normal) = (DVec3::new(0.0, 0.0, 1.5), -DVec3::Z);
        c.update(&w, Selection::All, point, normal);
        assert_eq!(c.mass, 0.0);
        // Ball 1 (z = 2) goes down across, ball 0 (z = 1, already below) further down.
        w.bodies.position[1].z = 1.0;
        w.bodies.position[0].z = 0.5;
        c.update(&w, Selection::All, point, normal);
        assert_eq!(c.mass, w.bodies.mass[1]);
        // It bounces back up: the net mass returns to 0; down again: counted again.
        w.bodies.position[1].z = 1.6;
        c.update(&w, Selection::All, point, normal);
        assert_eq!(c.mass, 0.0);
        w.bodies.position[1].z = 1.4;
        c.update(&w, Selection::All, point, normal);
        assert_eq!(c.mass, w.bodies.mass[1]);
        // Only the selected particles count.
        let mut only_b = Crossings::default();
        only_b.update(&w, Selection::Material(MaterialId(1)), point, normal);
        w.bodies.position[2].z = 0.0;
        w.bodies.position[1].z = 0.0;
        only_b.update(&w, Selection::Material(MaterialId(1)), point, normal);
        assert_eq!(only_b.mass, w.bodies.mass[2]);
    }

    #[test]
    fn samples_follow_the_grid_and_the_window() {
        let mut w = synthetic();
        let apex = Measurement {
            name: "apex".into(),
            quantity: particles(Field::Z, Selection::All, Across::Max),
            window: Some((0.25, 0.75)),
            in_time: InTime::Max,
            every: 0.1,
        };
        let last = Measurement {
            name: "last".into(),
            quantity: particles(Field::Z, Selection::All, Across::Max),
            window: None,
            in_time: InTime::Final,
            every: 0.1,
        };
        let late = Measurement {
            name: "late".into(),
            window: Some((5.0, 6.0)),
            ..last.clone()
        };
        let mut m = Measurements::new(vec![apex, last, late]);
        // Steps of 0.03 s to t = 1.02 s; the top ball rises as z = 3 + t, peaking at t = 0.6
        // then falling.
        let dt = 0.03;
        for k in 0..=34u64 {
            w.time = k as f64 * dt;
            w.step = k;
            let t = w.time;
            w.bodies.position[2].z = 3.0 + if t <= 0.6 { t } else { 1.2 - t };
            m.observe(&w, &[]);
        }
        let r = m.results(w.time);
        // Grid times 0.3..0.7 fall on the steps at 0.3, 0.42 (first at or after 0.4), 0.51,
        // 0.6, 0.72: five samples, the largest at 0.6.
        assert_eq!(r[0].samples, 5, "{r:?}");
        assert!((r[0].value.unwrap() - 3.6).abs() < 1e-12);
        assert!((r[0].at.unwrap() - 0.6).abs() < 1e-12);
        // Eleven grid times 0, 0.1, ..., 1.0 in the run; the last sample at 1.02.
        assert_eq!(r[1].samples, 11);
        assert!((r[1].value.unwrap() - (3.0 + 1.2 - 1.02)).abs() < 1e-12);
        assert_eq!(r[2].value, None);
        assert!(
            r[2].reason.as_ref().unwrap().contains("before the window"),
            "{r:?}"
        );
    }
}
