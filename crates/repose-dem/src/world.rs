//! The world: plain data. Stores of component spheres and rigid bodies (structure of arrays),
//! walls, materials, shapes and the clock. A single sphere is a body of one sphere: one code path.

use glam::{DQuat, DVec3};

use crate::contact::ContactModel;
use crate::ids::{BodyId, MaterialId, ShapeId};
use crate::material::{Material, PairTable};
use crate::shape::Shape;
use crate::walls::{WallFrame, WallGeometry, WallRotation};

/// Component spheres, the contact geometry. Spheres of one body are contiguous.
#[derive(Clone, Debug, Default)]
pub struct Spheres {
    /// Centre [m].
    pub position: Vec<DVec3>,
    /// Velocity of the centre [m/s].
    pub velocity: Vec<DVec3>,
    /// Angular velocity of the owning body [rad/s].
    pub omega: Vec<DVec3>,
    /// Its direction `ω/|ω|`, or zero when the body does not rotate [-].
    pub omega_unit: Vec<DVec3>,
    /// Vector from the body's centre of mass to the sphere centre, world frame [m].
    pub arm: Vec<DVec3>,
    /// Centre in the body's principal frame [m].
    pub offset: Vec<DVec3>,
    /// Radius [m].
    pub radius: Vec<f64>,
    /// Mass this sphere brings into the effective mass `m*` of its contacts [kg]: the owning
    /// body's mass, or its share of it (see [`ContactMass`]).
    pub contact_mass: Vec<f64>,
    /// Owning body index.
    pub body: Vec<u32>,
    /// Material index.
    pub material: Vec<u16>,
    /// Stable id, unique over the run (keys contact history).
    pub uid: Vec<u32>,
    /// 1 while the owning body rests ([`crate::resting`]), else 0; kept with the body's
    /// `rest` by the stepper.
    pub asleep: Vec<u8>,
}

/// Bytes held by a vector (its capacity).
fn held<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}

/// An operation applied to every column of a store alike (reserve, shrink, keep some rows, put
/// the rows in another order), so that each store lists its columns once.
trait ColumnOp {
    fn apply<T: Copy>(&mut self, column: &mut Vec<T>);
}

struct ReserveExact(usize);
impl ColumnOp for ReserveExact {
    fn apply<T: Copy>(&mut self, column: &mut Vec<T>) {
        column.reserve_exact(self.0);
    }
}

struct ShrinkToFit;
impl ColumnOp for ShrinkToFit {
    fn apply<T: Copy>(&mut self, column: &mut Vec<T>) {
        column.shrink_to_fit();
    }
}

/// Keeps the rows whose flag is true, in order.
struct Keep<'a>(&'a [bool]);
impl ColumnOp for Keep<'_> {
    fn apply<T: Copy>(&mut self, column: &mut Vec<T>) {
        let mut rows = self.0.iter();
        column.retain(|_| *rows.next().unwrap_or(&false));
    }
}

/// Row k becomes old row `order[k]`; the column keeps its capacity (room reserved for
/// insertions).
struct Permute<'a> {
    order: &'a [u32],
}
impl ColumnOp for Permute<'_> {
    fn apply<T: Copy>(&mut self, column: &mut Vec<T>) {
        let new: Vec<T> = self.order.iter().map(|&k| column[k as usize]).collect();
        column.clear();
        column.extend_from_slice(&new);
    }
}

/// A store's columns, listed once: `for_each_column` applies a [`ColumnOp`] to each, and
/// `memory_bytes` sums what they hold. The list destructures the store without `..`, so a column
/// added to the struct and not here does not compile.
macro_rules! columns {
    ($store:ty { $($column:ident),+ $(,)? }) => {
        impl $store {
            /// Applies `op` to every column.
            fn for_each_column(&mut self, op: &mut impl ColumnOp) {
                let Self { $($column),+ } = self;
                $(op.apply($column);)+
            }

            /// Hands every column, with its capacity, to `v` (see [`crate::state`]).
            pub fn visit_state(&mut self, v: &mut impl crate::state::StateVisitor) {
                let Self { $($column),+ } = self;
                $(v.column($column);)+
            }

            /// Bytes held by the store.
            pub fn memory_bytes(&self) -> usize {
                let Self { $($column),+ } = self;
                0 $(+ held($column))+
            }
        }
    };
}

columns!(Spheres {
    position,
    velocity,
    omega,
    omega_unit,
    arm,
    offset,
    radius,
    contact_mass,
    body,
    material,
    uid,
    asleep,
});

impl Spheres {
    /// Reserves room for `additional` more entries, exactly (no doubling).
    pub fn reserve_exact(&mut self, additional: usize) {
        self.for_each_column(&mut ReserveExact(additional));
    }

    /// Releases capacity beyond the length.
    pub fn shrink_to_fit(&mut self) {
        self.for_each_column(&mut ShrinkToFit);
    }

    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.position.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Rigid bodies (particles), the dynamics.
#[derive(Clone, Debug, Default)]
pub struct Bodies {
    /// Centre of mass [m].
    pub position: Vec<DVec3>,
    /// Velocity of the centre of mass [m/s].
    pub velocity: Vec<DVec3>,
    /// Orientation: rotation from the principal body frame to the world.
    pub orientation: Vec<DQuat>,
    /// Angular momentum about the centre of mass, world frame [kg·m²/s].
    pub angular_momentum: Vec<DVec3>,
    /// Angular velocity, world frame [rad/s].
    pub omega: Vec<DVec3>,
    /// Mass [kg].
    pub mass: Vec<f64>,
    /// Principal moments of inertia [kg·m²].
    pub inertia: Vec<DVec3>,
    /// 1 / mass [1/kg].
    pub inverse_mass: Vec<f64>,
    /// 1 / principal moments [1/(kg·m²)].
    pub inverse_inertia: Vec<DVec3>,
    /// Index of the first sphere.
    pub first_sphere: Vec<u32>,
    /// Number of spheres.
    pub sphere_count: Vec<u32>,
    /// Shape template.
    pub shape: Vec<u32>,
    /// Material.
    pub material: Vec<u16>,
    /// Particle id in order of creation, stable for the run.
    pub id: Vec<u32>,
    /// Total force (contacts and gravity) [N].
    pub force: Vec<DVec3>,
    /// Total torque about the centre of mass [N·m].
    pub torque: Vec<DVec3>,
    /// Steps in a row the body has moved slower than the resting speed, or
    /// [`crate::resting::ASLEEP`] while it rests; always 0 without `resting` ([`crate::resting`]).
    pub rest: Vec<u32>,
}

columns!(Bodies {
    position,
    velocity,
    orientation,
    angular_momentum,
    omega,
    mass,
    inertia,
    inverse_mass,
    inverse_inertia,
    first_sphere,
    sphere_count,
    shape,
    material,
    id,
    force,
    torque,
    rest,
});

impl Bodies {
    /// Reserves room for `additional` more entries, exactly (no doubling).
    pub fn reserve_exact(&mut self, additional: usize) {
        self.for_each_column(&mut ReserveExact(additional));
    }

    /// Releases capacity beyond the length.
    pub fn shrink_to_fit(&mut self) {
        self.for_each_column(&mut ShrinkToFit);
    }

    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.position.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Which mass a component sphere of a multisphere body brings into `m*` of its contacts.
///
/// With [`ContactMass::Body`] (LIGGGHTS' convention, `pair_gran_base.h`) every contact sees the
/// whole rigid body. A body that lands on n of its spheres at once then has n dashpots in
/// parallel acting on one mass, so its damping ratio is `sqrt(n)·ζ` and it rebounds lower than the
/// input restitution. [`ContactMass::SphereShare`] gives each sphere its volume share of the body
/// mass (`M·r_k³/Σr³`), which is exact for such a flat landing and too light for a landing on one
/// end. Single spheres are unaffected.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ContactMass {
    /// The rigid body's mass.
    #[default]
    Body,
    /// The sphere's volume share of the body's mass.
    SphereShare,
}

/// When a wall is taken away (the funnel's gate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Removal {
    /// At a simulated time [s].
    AtTime(f64),
    /// When the particles are at rest: mean kinetic energy per unit mass below
    /// `kinetic_energy_per_mass` [J/kg], checked no earlier than `after` [s].
    AtRest {
        kinetic_energy_per_mass: f64,
        after: f64,
    },
}

/// A rigid boundary surface.
#[derive(Clone, Debug)]
pub struct Wall {
    /// Name as given in the case file.
    pub name: String,
    /// Material.
    pub material: MaterialId,
    /// Geometry in the wall's own frame.
    pub geometry: WallGeometry,
    /// Prescribed translation velocity [m/s].
    pub velocity: DVec3,
    /// Displacement accumulated since the start [m].
    pub displacement: DVec3,
    /// Optional prescribed rotation about an axis (which travels with the translation).
    pub rotation: Option<WallRotation>,
    /// Angle turned about the rotation's axis since the start (0 without a rotation): with
    /// `displacement`, the whole motion state of the wall [rad].
    pub angle: f64,
    /// Optional removal rule.
    pub removal: Option<Removal>,
    /// Whether the wall is still present.
    pub active: bool,
    /// Time the wall was removed [s].
    pub removed_at: Option<f64>,
}

impl Wall {
    /// A wall at rest in its place, present, without removal rule: set `velocity`, `rotation`
    /// and `removal` as needed.
    pub fn new(name: impl Into<String>, material: MaterialId, geometry: WallGeometry) -> Self {
        Self {
            name: name.into(),
            material,
            geometry,
            velocity: DVec3::ZERO,
            displacement: DVec3::ZERO,
            rotation: None,
            angle: 0.0,
            removal: None,
            active: true,
            removed_at: None,
        }
    }

    /// Where the wall is now: the map between the world and its own frame, and its velocity at
    /// a point ([`WallFrame`]).
    #[inline]
    pub fn frame(&self) -> WallFrame {
        WallFrame::new(
            self.displacement,
            self.velocity,
            self.rotation.as_ref(),
            self.angle,
        )
    }

    /// Advances the wall's motion over `dt` [s]: `d += v·dt`, `θ += Ω·dt`.
    pub fn advance(&mut self, dt: f64) {
        self.displacement += self.velocity * dt;
        if let Some(r) = &self.rotation {
            self.angle += r.angular_speed() * dt;
        }
    }
}

/// The whole simulated system.
#[derive(Clone, Debug)]
pub struct World {
    pub spheres: Spheres,
    pub bodies: Bodies,
    pub walls: Vec<Wall>,
    pub materials: Vec<Material>,
    pub pairs: PairTable,
    pub shapes: Vec<Shape>,
    pub model: ContactModel,
    /// Which mass a component sphere brings into `m*`.
    pub contact_mass: ContactMass,
    /// Gravitational acceleration [m/s²].
    pub gravity: DVec3,
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    next_body_id: u32,
    next_sphere_uid: u32,
}

/// The initial state of a new body.
#[derive(Clone, Copy, Debug)]
pub struct BodyState {
    /// Centre of mass [m].
    pub position: DVec3,
    /// Velocity [m/s].
    pub velocity: DVec3,
    /// Angular velocity, world frame [rad/s].
    pub omega: DVec3,
    /// Orientation of the shape's *user* frame in the world.
    pub orientation: DQuat,
}

impl BodyState {
    /// At rest at `position` [m], in the shape's own orientation.
    pub fn at_rest(position: DVec3) -> Self {
        Self {
            position,
            velocity: DVec3::ZERO,
            omega: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
        }
    }
}

impl Default for World {
    /// A world with nothing in it (no materials, no gravity): a placeholder to move a world out of.
    fn default() -> Self {
        World::new(
            Vec::new(),
            PairTable::default(),
            Vec::new(),
            ContactModel::default(),
            DVec3::ZERO,
        )
    }
}

impl World {
    /// An empty world with the given materials, resolved pair table, shapes and model.
    pub fn new(
        materials: Vec<Material>,
        pairs: PairTable,
        shapes: Vec<Shape>,
        model: ContactModel,
        gravity: DVec3,
    ) -> Self {
        Self {
            spheres: Spheres::default(),
            bodies: Bodies::default(),
            walls: Vec::new(),
            materials,
            pairs,
            shapes,
            model,
            contact_mass: ContactMass::default(),
            gravity,
            time: 0.0,
            step: 0,
            next_body_id: 0,
            next_sphere_uid: 0,
        }
    }

    /// Adds a body of `shape` and `material`; `mass_override` replaces density × volume and scales
    /// the inertia with it [kg]. Returns its index.
    pub fn add_body(
        &mut self,
        shape: ShapeId,
        material: MaterialId,
        state: BodyState,
        mass_override: Option<f64>,
    ) -> BodyId {
        let s = &self.shapes[shape.0 as usize];
        let density = self.materials[material.0 as usize].density;
        let natural = density * s.volume;
        let mass = mass_override.unwrap_or(natural);
        let inertia = s.inertia_per_density * density * (mass / natural);
        let orientation = (state.orientation * s.user_frame).normalize();
        let b = self.bodies.len();
        let bodies = &mut self.bodies;
        bodies.position.push(state.position);
        bodies.velocity.push(state.velocity);
        bodies.orientation.push(orientation);
        // L = R·I·Rᵀ·ω
        let w_body = orientation.inverse() * state.omega;
        bodies
            .angular_momentum
            .push(orientation * (inertia * w_body));
        bodies.omega.push(state.omega);
        bodies.mass.push(mass);
        bodies.inertia.push(inertia);
        bodies.inverse_mass.push(1.0 / mass);
        bodies.inverse_inertia.push(1.0 / inertia);
        bodies.first_sphere.push(self.spheres.len() as u32);
        bodies.sphere_count.push(s.spheres.len() as u32);
        bodies.shape.push(shape.0);
        bodies.material.push(material.0);
        bodies.id.push(self.next_body_id);
        bodies.force.push(DVec3::ZERO);
        bodies.torque.push(DVec3::ZERO);
        bodies.rest.push(0);
        self.next_body_id += 1;
        let cube_sum: f64 = s.spheres.iter().map(|c| c.1.powi(3)).sum();
        let sp = &mut self.spheres;
        for &(offset, radius) in &s.spheres {
            let arm = orientation * offset;
            sp.position.push(state.position + arm);
            sp.velocity.push(state.velocity + state.omega.cross(arm));
            sp.omega.push(state.omega);
            sp.omega_unit
                .push(crate::contact::constant_torque::unit_or_zero(state.omega));
            sp.arm.push(arm);
            sp.offset.push(offset);
            sp.radius.push(radius);
            sp.contact_mass.push(match self.contact_mass {
                ContactMass::Body => mass,
                ContactMass::SphereShare => mass * radius.powi(3) / cube_sum,
            });
            sp.body.push(b as u32);
            sp.material.push(material.0);
            sp.uid.push(self.next_sphere_uid);
            sp.asleep.push(0);
            self.next_sphere_uid += 1;
        }
        BodyId(b as u32)
    }

    /// Removes the bodies for which `remove` is true, keeping the order of the rest.
    /// Returns how many were removed.
    pub fn remove_bodies(&mut self, remove: &[bool]) -> usize {
        let nb = self.bodies.len();
        if !remove.iter().any(|&r| r) {
            return 0;
        }
        let keep_body: Vec<bool> = remove.iter().map(|r| !r).collect();
        let keep_sphere: Vec<bool> = self
            .spheres
            .body
            .iter()
            .map(|&b| keep_body[b as usize])
            .collect();
        self.bodies.for_each_column(&mut Keep(&keep_body));
        self.spheres.for_each_column(&mut Keep(&keep_sphere));
        self.index_spheres_by_body();
        nb - self.bodies.len()
    }

    /// Puts the bodies in the order `order` (new index k holds old body `order[k]`, a permutation
    /// of 0..N), their spheres with them, contiguous in the new body order. Ids and uids travel
    /// with their bodies and spheres; only indices change.
    pub fn reorder_bodies(&mut self, order: &[u32]) {
        debug_assert_eq!(order.len(), self.bodies.len());
        // The spheres in the new order: each body's run of spheres, bodies in the new order.
        let b = &self.bodies;
        let mut sphere_order = Vec::with_capacity(self.spheres.len());
        for &k in order {
            let first = b.first_sphere[k as usize];
            sphere_order.extend(first..first + b.sphere_count[k as usize]);
        }
        self.bodies.for_each_column(&mut Permute { order });
        self.spheres.for_each_column(&mut Permute {
            order: &sphere_order,
        });
        self.index_spheres_by_body();
    }

    /// Rewrites the derived columns, where each body's spheres start and which body owns a
    /// sphere, for spheres that lie in runs of `sphere_count`, in body order.
    fn index_spheres_by_body(&mut self) {
        let (b, s) = (&mut self.bodies, &mut self.spheres);
        let mut first = 0u32;
        for (k, (f, &c)) in b.first_sphere.iter_mut().zip(&b.sphere_count).enumerate() {
            *f = first;
            s.body[first as usize..(first + c) as usize].fill(k as u32);
            first += c;
        }
        debug_assert_eq!(first as usize, s.len());
    }

    /// Hands the state that changes over the run to `v` (see [`crate::state`]): the sphere and
    /// body stores, the walls' motion and removal, the clock and the next ids. Materials, shapes,
    /// wall geometry and the model are the case's and are not visited. A reader's result is
    /// checked: stores of one length each, indices within them.
    ///
    /// # Errors
    /// [`StateError`](crate::state::StateError) when what was read does not fit this world.
    pub fn visit_state(
        &mut self,
        v: &mut impl crate::state::StateVisitor,
    ) -> Result<(), crate::state::StateError> {
        use crate::state::{StateError, check_indices, check_len, visit_bool, visit_option_f64};
        self.spheres.visit_state(v);
        self.bodies.visit_state(v);
        let mut walls = self.walls.len();
        crate::state::visit_usize(v, &mut walls);
        check_len("walls", walls, self.walls.len())?;
        for w in &mut self.walls {
            let mut motion = [w.velocity, w.displacement];
            v.scalar(&mut motion);
            [w.velocity, w.displacement] = motion;
            v.scalar(&mut w.angle);
            visit_bool(v, &mut w.active);
            visit_option_f64(v, &mut w.removed_at);
        }
        v.scalar(&mut self.time);
        v.scalar(&mut self.step);
        v.scalar(&mut self.next_body_id);
        v.scalar(&mut self.next_sphere_uid);
        if !v.restoring() {
            return Ok(());
        }
        let (s, b) = (&self.spheres, &self.bodies);
        let (ns, nb) = (s.len(), b.len());
        for (what, len) in [
            ("sphere velocities", s.velocity.len()),
            ("sphere angular velocities", s.omega.len()),
            ("sphere rotation axes", s.omega_unit.len()),
            ("sphere arms", s.arm.len()),
            ("sphere offsets", s.offset.len()),
            ("sphere radii", s.radius.len()),
            ("sphere contact masses", s.contact_mass.len()),
            ("sphere bodies", s.body.len()),
            ("sphere materials", s.material.len()),
            ("sphere ids", s.uid.len()),
        ] {
            check_len(what, len, ns)?;
        }
        for (what, len) in [
            ("body velocities", b.velocity.len()),
            ("body orientations", b.orientation.len()),
            ("body angular momenta", b.angular_momentum.len()),
            ("body angular velocities", b.omega.len()),
            ("body masses", b.mass.len()),
            ("body inertias", b.inertia.len()),
            ("body inverse masses", b.inverse_mass.len()),
            ("body inverse inertias", b.inverse_inertia.len()),
            ("body first spheres", b.first_sphere.len()),
            ("body sphere counts", b.sphere_count.len()),
            ("body shapes", b.shape.len()),
            ("body materials", b.material.len()),
            ("body ids", b.id.len()),
            ("body forces", b.force.len()),
            ("body torques", b.torque.len()),
        ] {
            check_len(what, len, nb)?;
        }
        // A checkpoint is taken of a healthy run: every number of the stores is finite, radii
        // and masses positive.
        let vectors = [
            &s.position,
            &s.velocity,
            &s.omega,
            &s.omega_unit,
            &s.arm,
            &s.offset,
            &b.position,
            &b.velocity,
            &b.angular_momentum,
            &b.omega,
            &b.inertia,
            &b.inverse_inertia,
            &b.force,
            &b.torque,
        ];
        let finite = vectors.iter().all(|c| c.iter().all(|v| v.is_finite()))
            && b.orientation.iter().all(|q| q.is_finite())
            && [&s.radius, &s.contact_mass, &b.mass, &b.inverse_mass]
                .iter()
                .all(|c| c.iter().all(|x| x.is_finite() && *x > 0.0));
        if !finite || !self.time.is_finite() {
            return Err(StateError(
                "a position, velocity, mass or radius is not finite (or not positive)".into(),
            ));
        }
        check_indices("sphere bodies", &s.body, nb)?;
        check_indices("body shapes", &b.shape, self.shapes.len())?;
        let materials = self.materials.len();
        if s.material
            .iter()
            .chain(&b.material)
            .any(|&m| m as usize >= materials)
        {
            return Err(StateError(format!(
                "a material index lies beyond the {materials} materials"
            )));
        }
        // Each body's spheres are the run that follows the previous body's.
        let mut next = 0u64;
        for (k, (&first, &count)) in b.first_sphere.iter().zip(&b.sphere_count).enumerate() {
            let end = u64::from(first) + u64::from(count);
            if u64::from(first) != next
                || end > ns as u64
                || s.body[first as usize..end as usize]
                    .iter()
                    .any(|&o| o as usize != k)
            {
                return Err(StateError(format!(
                    "body {k}'s spheres are not the run after the previous body's"
                )));
            }
            next = end;
        }
        check_len("spheres of the bodies", next as usize, ns)?;
        Ok(())
    }

    /// Total kinetic energy, translational and rotational [J].
    pub fn kinetic_energy(&self) -> f64 {
        let b = &self.bodies;
        (0..b.len())
            .map(|i| {
                0.5 * b.mass[i] * b.velocity[i].length_squared()
                    + 0.5 * b.omega[i].dot(b.angular_momentum[i])
            })
            .sum()
    }

    /// Mean kinetic energy per unit mass of the bodies, the rest measure of walls removed at rest
    /// and of the piling test's phases; 0 without bodies [J/kg].
    pub fn kinetic_energy_per_mass(&self) -> f64 {
        let m = self.total_mass();
        if m > 0.0 {
            self.kinetic_energy() / m
        } else {
            0.0
        }
    }

    /// Total mass of the bodies [kg].
    pub fn total_mass(&self) -> f64 {
        self.bodies.mass.iter().sum()
    }

    /// The world point `p` [m] in the own frame of wall `w` (where its geometry is given) [m].
    #[inline]
    pub fn wall_local(&self, w: usize, p: DVec3) -> DVec3 {
        self.walls[w].frame().to_local(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Shape;

    /// Bodies of one, two and three spheres, in that order twice over.
    fn mixed_world() -> World {
        let material = Material {
            name: "m".into(),
            density: 1000.0,
            young_modulus: 1e7,
            poisson_ratio: 0.3,
        };
        let chain = |n: usize| {
            let spheres: Vec<(DVec3, f64)> = (0..n)
                .map(|k| (DVec3::new(0.004 * k as f64, 0.0, 0.0), 0.003))
                .collect();
            Shape::from_spheres(format!("chain-{n}"), &spheres).unwrap()
        };
        let mut w = World::new(
            vec![material],
            PairTable::new(1),
            vec![chain(1), chain(2), chain(3)],
            ContactModel::default(),
            DVec3::ZERO,
        );
        for k in 0..6u32 {
            let at = DVec3::new(0.05 * f64::from(k), 0.0, 0.0);
            w.add_body(ShapeId(k % 3), MaterialId(0), BodyState::at_rest(at), None);
        }
        w
    }

    /// Each body's spheres are the run `first_sphere..+sphere_count`, owned by it, and are the
    /// spheres it was created with (told by their uids, given in creation order).
    fn assert_indexed(w: &World, uids_of_id: &dyn Fn(u32) -> Vec<u32>) {
        let (b, s) = (&w.bodies, &w.spheres);
        let mut next = 0;
        for k in 0..b.len() {
            let (first, count) = (b.first_sphere[k] as usize, b.sphere_count[k] as usize);
            assert_eq!(
                first, next,
                "body {k}'s spheres do not follow the previous body's"
            );
            assert!(
                s.body[first..first + count]
                    .iter()
                    .all(|&o| o as usize == k)
            );
            assert_eq!(s.uid[first..first + count], uids_of_id(b.id[k])[..]);
            next += count;
        }
        assert_eq!(next, s.len());
    }

    #[test]
    fn removing_and_reordering_bodies_keeps_each_body_with_its_spheres() {
        let mut w = mixed_world();
        // Creation order: body id k has k % 3 + 1 spheres, uids counted on from the bodies before.
        let uids_of_id = |id: u32| -> Vec<u32> {
            let first: u32 = (0..id).map(|k| k % 3 + 1).sum();
            (first..first + id % 3 + 1).collect()
        };
        assert_indexed(&w, &uids_of_id);
        assert_eq!(
            w.remove_bodies(&[false, true, false, false, true, false]),
            2
        );
        assert_eq!(w.bodies.id, vec![0, 2, 3, 5]);
        assert_eq!(w.spheres.len(), 1 + 3 + 1 + 3);
        assert_indexed(&w, &uids_of_id);
        w.reorder_bodies(&[3, 0, 2, 1]);
        assert_eq!(w.bodies.id, vec![5, 0, 3, 2]);
        assert_indexed(&w, &uids_of_id);
        assert_eq!(w.remove_bodies(&[false; 4]), 0);
        assert_eq!(w.remove_bodies(&[true, false, false, true]), 2);
        assert_eq!(w.bodies.id, vec![0, 3]);
        assert_indexed(&w, &uids_of_id);
    }
}
