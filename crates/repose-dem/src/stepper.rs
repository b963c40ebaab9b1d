//! The time step as named stages: `delete_particles` (every `check_every` steps) and
//! `insert_particles`, then `integrate_first_half` (kick, drift), `move_walls`, `update_spheres`
//! (which also tests whether any sphere moved far enough to call for a neighbour rebuild), the
//! rebuild when one is due, `compute_contact_forces`, `integrate_second_half` (kick), then
//! `check_health`. When sinks or factories changed the bodies, the neighbour list is rebuilt
//! (carrying contact history by stable sphere ids). Inserted bodies overlap nothing, so the
//! forces on the others stand; forces are recomputed only when a deleted body touched a
//! survivor (or after [`Simulation::bodies_changed`]), so that free insertion and deletion leave
//! the other bodies' trajectories bitwise unchanged. Pair loads are summed per sphere within
//! fixed blocks of spheres (a pair reaching into a later block writes its own slot), and the
//! per-body sums take blocks, slots and wall contacts in a fixed order, so results are bitwise
//! identical for any thread count.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use crate::contact::{self, ContactHistory, ContactInput, ContactModel, Rolling, RollingLever};
use crate::factory::{Factory, FactoryError};
use crate::health::Instability;
use crate::integrate::{self, Symmetry};
use crate::neighbors::{self, NeighborList, PairContact, SphereLoad, WallContact};
use crate::resting::{self, ASLEEP, Resting};
use crate::sink::Sink;
use crate::walls::{WallFrame, WallGeometry, WallTouch};
use crate::world::{Removal, World};

/// Most wall touches of one sphere that are told apart (more are rare: a sphere in a corner
/// of a mesh touches a handful). Touches beyond them get no force and are counted in
/// [`Simulation::dropped_wall_touches`].
pub const MAX_WALL_TOUCHES: usize = 16;

/// Test builds only: every sphere's wall contacts through the general path of the wall stage
/// (`wall_paths`, which checks the one-pass path against it).
#[cfg(test)]
static GENERAL_WALL_PATH: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(test)]
mod wall_paths;

/// Whether the wall stage must take its general path for every sphere (never, outside the
/// one test that compares the two paths).
#[inline(always)]
fn general_wall_path_only() -> bool {
    #[cfg(test)]
    return GENERAL_WALL_PATH.load(std::sync::atomic::Ordering::Relaxed);
    #[cfg(not(test))]
    false
}

/// Settings of the time loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSettings {
    /// Time step [s].
    pub time_step: f64,
    /// Neighbour skin [m].
    pub skin: f64,
    /// An overlap larger than this fraction of the smaller radius is an instability [-].
    pub max_overlap_fraction: f64,
    /// Steps between NaN checks, wall-removal checks and sink checks.
    pub check_every: u64,
    /// Steps between spatial reorderings of the bodies in memory ([`crate::spatial_order`]),
    /// each with a neighbour rebuild, at the steps that are multiples of it; 0: never. At fixed
    /// steps, the order of the force sums does not depend on when the other rebuilds fall, so
    /// the skin and the rebuild criterion change the speed of a run, not its bits.
    pub sort_every: u64,
    /// Resting particles ([`crate::resting`]); `None` (the default): every body moves every step.
    pub resting: Option<Resting>,
}

/// Wall-clock time spent in each stage of the step, accumulated over the run [s].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Both half steps (kick, drift, rotation; kick) and the walls' motion.
    pub integrate: f64,
    /// Sphere states from their bodies, with the displacement test of the neighbour lists.
    pub update_spheres: f64,
    /// Whether a spatial sort (and with it a rebuild) is due.
    pub neighbor_check: f64,
    pub neighbor_build: f64,
    pub pair_forces: f64,
    pub wall_forces: f64,
    pub reduce: f64,
    pub other: f64,
}

impl StageTimes {
    /// Stage names and times, in step order.
    pub fn entries(&self) -> [(&'static str, f64); 8] {
        [
            ("integrate", self.integrate),
            ("update_spheres", self.update_spheres),
            ("neighbor_check", self.neighbor_check),
            ("neighbor_build", self.neighbor_build),
            ("pair_forces", self.pair_forces),
            ("wall_forces", self.wall_forces),
            ("reduce", self.reduce),
            ("other", self.other),
        ]
    }
}

/// A running simulation: the world plus the neighbour lists and settings.
#[derive(Debug)]
pub struct Simulation {
    pub world: World,
    pub neighbors: NeighborList,
    pub settings: StepSettings,
    /// Largest overlap / radius seen in the last force computation [-].
    pub max_overlap_fraction: f64,
    /// Total force on each wall in the last step [N].
    pub wall_forces: Vec<DVec3>,
    /// Sphere–wall touches left without a force since the start, because their sphere already
    /// had [`MAX_WALL_TOUCHES`] (more walls or mesh surfaces touching one sphere at once than
    /// the stage tells apart); a run reports a non-zero count as a warning.
    pub dropped_wall_touches: u64,
    /// Time per stage, accumulated (insertion and deletion count under `other`).
    pub stage_times: StageTimes,
    /// Particle factories, run at the start of every step; add them with
    /// [`Simulation::add_factory`] to get their errors up front.
    pub factories: Vec<Factory>,
    /// Particle sinks, run at the start of every `check_every`-th step.
    pub sinks: Vec<Sink>,
    forces_ready: bool,
    /// Step of the last spatial reordering.
    last_sort: Option<u64>,
    /// Scratch of the sink stage: which bodies go.
    remove_scratch: Vec<bool>,
    /// Scratch of the wall-force stage: each wall's frame at this step.
    wall_frames: Vec<WallFrame>,
    /// With resting particles: per body, whether a contact this step wakes it.
    wake: Vec<AtomicBool>,
    /// With resting particles: each shape's bounding radius [m].
    bound_radii: Vec<f64>,
}

impl Simulation {
    /// Wraps a world; forces are computed before the first step.
    pub fn new(mut world: World, settings: StepSettings) -> Self {
        // Stores grown one body at a time hold up to twice their length; the time loop keeps them.
        world.spheres.shrink_to_fit();
        world.bodies.shrink_to_fit();
        let nw = world.walls.len();
        Self {
            world,
            neighbors: NeighborList::new(settings.skin),
            settings,
            max_overlap_fraction: 0.0,
            wall_forces: vec![DVec3::ZERO; nw],
            dropped_wall_touches: 0,
            stage_times: StageTimes::default(),
            factories: Vec::new(),
            sinks: Vec::new(),
            forces_ready: false,
            last_sort: None,
            remove_scratch: Vec::new(),
            wall_frames: Vec::new(),
            wake: Vec::new(),
            bound_radii: Vec::new(),
        }
    }

    /// Checks `factory` against the world (and plans an all-at-once insertion) and adds it.
    ///
    /// # Errors
    /// Those of [`Factory::prepare`], e.g. [`FactoryError::RegionTooSmall`]; the factory is then
    /// not added.
    pub fn add_factory(&mut self, factory: Factory) -> Result<(), FactoryError> {
        self.add_factory_until(factory, f64::INFINITY)
    }

    /// [`Simulation::add_factory`] for a run that ends at time `end` [s]: room is reserved in
    /// the stores only for the bodies the factory can insert by then
    /// ([`Factory::insertable_by`]), not for its whole count (a count of 10⁹ at 1000 per second
    /// inserts 21 bodies in 20 ms, and reserving for 10⁹ would abort on the allocation).
    ///
    /// # Errors
    /// Those of [`Factory::prepare`]; the factory is then not added.
    pub fn add_factory_until(
        &mut self,
        mut factory: Factory,
        end: f64,
    ) -> Result<(), FactoryError> {
        factory.prepare(&self.world)?;
        // Room for everything it will insert, so the stores do not grow by doubling.
        let spec = factory.spec();
        let largest = spec
            .shapes
            .iter()
            .map(|c| self.world.shapes[c.shape.0 as usize].spheres.len())
            .max()
            .unwrap_or(1);
        let pending = factory
            .insertable_by(end)
            .saturating_sub(factory.report().inserted);
        self.world.bodies.reserve_exact(pending);
        self.world
            .spheres
            .reserve_exact(pending.saturating_mul(largest));
        self.factories.push(factory);
        Ok(())
    }

    /// Bytes held by the sphere and body stores and the neighbour lists: the memory of the time
    /// loop (shapes, walls and outputs come on top).
    pub fn memory_bytes(&self) -> usize {
        self.world.spheres.memory_bytes()
            + self.world.bodies.memory_bytes()
            + self.neighbors.memory_bytes()
    }

    /// Hands everything that shapes the rest of the run to `v`, in a fixed order (see
    /// [`crate::state`]): the world's state, the neighbour lists, the factories and sinks, the
    /// last forces and overlap, the stage times and the stepper's own counters. Restoring it into
    /// a simulation built from the same case continues the run with the same bits as one that
    /// was never stopped.
    ///
    /// # Errors
    /// [`StateError`](crate::state::StateError) when what was read does not fit this simulation
    /// (another number of walls, factories or sinks, indices out of range).
    pub fn visit_state(
        &mut self,
        v: &mut impl crate::state::StateVisitor,
    ) -> Result<(), crate::state::StateError> {
        use crate::state::{check_len, visit_bool, visit_option_u64, visit_usize};
        self.world.visit_state(v)?;
        self.neighbors.visit_state(v, &self.world)?;
        let mut factories = self.factories.len();
        visit_usize(v, &mut factories);
        check_len("factories", factories, self.factories.len())?;
        for f in &mut self.factories {
            f.visit_state(v)?;
        }
        let mut sinks = self.sinks.len();
        visit_usize(v, &mut sinks);
        check_len("sinks", sinks, self.sinks.len())?;
        for k in &mut self.sinks {
            k.visit_state(v);
        }
        v.scalar(&mut self.max_overlap_fraction);
        v.column(&mut self.wall_forces);
        check_len(
            "wall forces",
            self.wall_forces.len(),
            self.world.walls.len(),
        )?;
        let t = &mut self.stage_times;
        let mut times = [
            t.integrate,
            t.update_spheres,
            t.neighbor_check,
            t.neighbor_build,
            t.pair_forces,
            t.wall_forces,
            t.reduce,
            t.other,
        ];
        v.scalar(&mut times);
        [
            t.integrate,
            t.update_spheres,
            t.neighbor_check,
            t.neighbor_build,
            t.pair_forces,
            t.wall_forces,
            t.reduce,
            t.other,
        ] = times;
        visit_bool(v, &mut self.forces_ready);
        visit_option_u64(v, &mut self.last_sort);
        v.scalar(&mut self.dropped_wall_touches);
        Ok(())
    }

    /// Tells the stepper that bodies were added to or removed from the world: the neighbour list
    /// is rebuilt and forces are recomputed at the current state before the next step (contact
    /// histories do not advance then). Factories and sinks run by the stepper need no call.
    /// With resting particles, every body wakes.
    pub fn bodies_changed(&mut self) {
        self.neighbors.invalidate();
        self.forces_ready = false;
        self.wake_all();
    }

    /// Takes wall `k` away now (an experiment's gate; a wall's own `removal` rule is run by the
    /// stepper): it stops touching anything, the neighbour lists are rebuilt and, with resting
    /// particles, every body wakes. An index out of range or a wall already gone changes nothing.
    pub fn remove_wall(&mut self, k: usize) {
        let time = self.world.time;
        let Some(w) = self.world.walls.get_mut(k).filter(|w| w.active) else {
            return;
        };
        w.active = false;
        w.removed_at = Some(time);
        self.neighbors.invalidate();
        self.wake_all();
    }

    /// With resting particles, wakes every body, with its forces recomputed before the next
    /// step (the resting contacts' forces were not evaluated); call it where something the
    /// stepper cannot see changes what holds the particles (a wall set moving by hand). Without
    /// resting particles it does nothing.
    pub fn wake_all(&mut self) {
        if self.settings.resting.is_some() {
            resting::wake_all(&mut self.world);
            self.forces_ready = false;
        }
    }

    /// Advances one time step.
    pub fn step(&mut self) -> Result<(), Instability> {
        if !self.factories.is_empty() || !self.sinks.is_empty() {
            let start = Instant::now();
            if self.world.step.is_multiple_of(self.settings.check_every) {
                self.delete_particles();
            }
            self.insert_particles();
            self.stage_times.other += start.elapsed().as_secs_f64();
        }
        if self.settings.resting.is_some() {
            let n = self.world.bodies.len();
            self.wake.truncate(n);
            self.wake.resize_with(n, AtomicBool::default);
            if self.bound_radii.len() != self.world.shapes.len() {
                self.bound_radii = resting::bound_radii(&self.world);
            }
        }
        if !self.forces_ready {
            if self.update_spheres() {
                self.rebuild_neighbors()?;
            }
            // Forces at the current state: no time passes, so contact histories do not advance
            // (they already include this state's increment).
            self.compute_contact_forces(0.0);
            self.forces_ready = true;
            // Flags raised by this evaluation would be read after a spatial sort of this step
            // has moved the bodies: every body it could wake is awake already (bodies_changed,
            // wake_all).
            for w in &self.wake {
                w.store(false, std::sync::atomic::Ordering::Relaxed);
            }
        }
        let dt = self.settings.time_step;
        let mut clock = Instant::now();
        let mut lap = |slot: &mut f64| {
            let now = Instant::now();
            *slot += (now - clock).as_secs_f64();
            clock = now;
        };
        let mut times = self.stage_times;
        self.integrate_first_half(dt);
        self.move_walls(dt);
        lap(&mut times.integrate);
        let moved = self.update_spheres();
        lap(&mut times.update_spheres);
        let rebuild = moved || self.sort_due();
        lap(&mut times.neighbor_check);
        if rebuild {
            let built = self.rebuild_neighbors();
            lap(&mut times.neighbor_build);
            if let Err(e) = built {
                self.stage_times = times;
                return Err(e);
            }
        }
        self.compute_pair_forces(dt);
        lap(&mut times.pair_forces);
        self.compute_wall_forces(dt);
        lap(&mut times.wall_forces);
        self.reduce_forces();
        lap(&mut times.reduce);
        self.integrate_second_half(dt);
        if let Some(r) = &self.settings.resting {
            let per_task = min_len(self.world.bodies.len(), INTEGRATION_CHUNK);
            resting::settle(&mut self.world, r, &self.bound_radii, &self.wake, per_task);
        }
        lap(&mut times.integrate);
        self.world.step += 1;
        // t = n·dt rather than a running sum, so output and removal times do not drift.
        self.world.time = self.world.step as f64 * dt;
        if self.world.step.is_multiple_of(self.settings.check_every) {
            self.remove_walls();
        }
        let health = self.check_health();
        lap(&mut times.other);
        self.stage_times = times;
        health
    }

    /// Runs the sinks and removes the bodies they select. If none of them touched a survivor,
    /// the survivors' forces stand and only the neighbour list is rebuilt; otherwise forces are
    /// recomputed ([`Simulation::bodies_changed`]).
    fn delete_particles(&mut self) {
        let mut remove = std::mem::take(&mut self.remove_scratch);
        remove.clear();
        remove.resize(self.world.bodies.len(), false);
        let marked: usize = self
            .sinks
            .iter_mut()
            .map(|s| s.mark(&self.world, &mut remove))
            .sum();
        if marked > 0 {
            // With forces ready the lists index the current spheres (nothing was added or
            // removed since); an index out of range would mean otherwise: recompute then.
            let body = &self.world.spheres.body;
            let gone = |i: u32| {
                body.get(i as usize)
                    .and_then(|&b| remove.get(b as usize))
                    .copied()
            };
            let world = &self.world;
            let touched = !self.forces_ready
                || self.neighbors.pairs.iter().any(|p| {
                    (p.history != ContactHistory::default() || neighbors::touching(world, p))
                        && match (gone(p.i), gone(p.j)) {
                            (Some(a), Some(b)) => a != b,
                            _ => true,
                        }
                });
            self.world.remove_bodies(&remove);
            if touched {
                self.bodies_changed();
            } else {
                self.neighbors.invalidate();
            }
        }
        self.remove_scratch = remove;
    }

    /// Runs the factories. New bodies overlap nothing, so the forces on the others stand; a new
    /// body's force is its weight until the next force computation, after the neighbour list
    /// is rebuilt.
    fn insert_particles(&mut self) {
        let first = self.world.bodies.len();
        let inserted: usize = self
            .factories
            .iter_mut()
            .map(|f| f.insert_due(&mut self.world))
            .sum();
        if inserted > 0 {
            let b = &mut self.world.bodies;
            for k in first..b.len() {
                b.force[k] = b.mass[k] * self.world.gravity;
                b.torque[k] = DVec3::ZERO;
            }
            self.neighbors.invalidate();
        }
    }

    /// Positions, orientations and half-step velocities: `v += F/m·dt/2`, `L += τ·dt/2`,
    /// `x += v·dt`, free rotation over dt.
    fn integrate_first_half(&mut self, dt: f64) {
        if self.settings.resting.is_some() {
            self.first_half::<true>(dt);
        } else {
            self.first_half::<false>(dt);
        }
    }

    /// [`Simulation::integrate_first_half`]; with `RESTING`, resting bodies are left as they are.
    fn first_half<const RESTING: bool>(&mut self, dt: f64) {
        let b = &mut self.world.bodies;
        let half = 0.5 * dt;
        let chunk = task_len(b.len(), INTEGRATION_CHUNK).next_multiple_of(ROTATION_LANES);
        (
            b.position.par_chunks_mut(chunk),
            b.velocity.par_chunks_mut(chunk),
            b.orientation.par_chunks_mut(chunk),
            b.angular_momentum.par_chunks_mut(chunk),
            b.omega.par_chunks_mut(chunk),
            b.force.par_chunks(chunk),
            b.torque.par_chunks(chunk),
            b.inverse_mass.par_chunks(chunk),
            b.inverse_inertia.par_chunks(chunk),
            b.rest.par_chunks(chunk),
        )
            .into_par_iter()
            .for_each(|(x, v, q, l, w, f, t, inv_m, inv_i, rest)| {
                if RESTING {
                    for k in 0..x.len() {
                        if rest[k] != ASLEEP {
                            v[k] += f[k] * (inv_m[k] * half);
                            l[k] += t[k] * half;
                            x[k] += v[k] * dt;
                        }
                    }
                } else {
                    let translation = x.iter_mut().zip(v.iter_mut()).zip(f).zip(inv_m);
                    for ((((x, v), f), inv_m), (l, t)) in translation.zip(l.iter_mut().zip(t)) {
                        *v += *f * (*inv_m * half);
                        *l += *t * half;
                        *x += *v * dt;
                    }
                }
                // Bodies of three different moments four at a time where four follow each other;
                // each body's arithmetic is the same either way, so the grouping does not change
                // the results. Spheres and axisymmetric bodies (the pellets) rotate exactly, one
                // at a time.
                let mut k = 0;
                while k < q.len() {
                    if RESTING && rest[k] == ASLEEP {
                        k += 1;
                        continue;
                    }
                    // Spheres first, by the two-comparison test alone.
                    if integrate::is_isotropic(inv_i[k]) {
                        let iso = Symmetry::Isotropic;
                        q[k] = integrate::rotate(q[k], inv_i[k], l[k], dt, iso);
                        w[k] = integrate::angular_velocity(q[k], inv_i[k], l[k], iso);
                        k += 1;
                        continue;
                    }
                    let symmetry = Symmetry::of(inv_i[k]);
                    let r = k..(k + ROTATION_LANES).min(q.len());
                    if symmetry == Symmetry::General
                        && let (Ok(qs), Ok(is), Ok(ls)) = (
                            <&mut [DQuat; ROTATION_LANES]>::try_from(&mut q[r.clone()]),
                            <&[DVec3; ROTATION_LANES]>::try_from(&inv_i[r.clone()]),
                            <&[DVec3; ROTATION_LANES]>::try_from(&l[r.clone()]),
                        )
                        && is[1..]
                            .iter()
                            .all(|i| Symmetry::of(*i) == Symmetry::General)
                        && (!RESTING || rest[r.clone()].iter().all(|&r| r != ASLEEP))
                    {
                        integrate::rotate_anisotropic(qs, is, ls, dt);
                        for j in r {
                            w[j] = integrate::angular_velocity(
                                q[j],
                                inv_i[j],
                                l[j],
                                Symmetry::General,
                            );
                        }
                        k += ROTATION_LANES;
                    } else {
                        q[k] = integrate::rotate(q[k], inv_i[k], l[k], dt, symmetry);
                        w[k] = integrate::angular_velocity(q[k], inv_i[k], l[k], symmetry);
                        k += 1;
                    }
                }
            });
    }

    /// Full-step velocities: `v += F/m·dt/2`, `L += τ·dt/2`, ω from L.
    fn integrate_second_half(&mut self, dt: f64) {
        let b = &mut self.world.bodies;
        let per_task = min_len(b.len(), INTEGRATION_CHUNK);
        let half = 0.5 * dt;
        (
            b.velocity.par_iter_mut(),
            b.angular_momentum.par_iter_mut(),
            b.omega.par_iter_mut(),
            b.orientation.par_iter(),
            b.force.par_iter(),
            b.torque.par_iter(),
            b.inverse_mass.par_iter(),
            b.inverse_inertia.par_iter(),
        )
            .into_par_iter()
            .with_min_len(per_task)
            .for_each(|(v, l, w, q, f, t, inv_m, inv_i)| {
                *v += *f * (*inv_m * half);
                *l += *t * half;
                let symmetry = if integrate::is_isotropic(*inv_i) {
                    Symmetry::Isotropic
                } else {
                    Symmetry::of(*inv_i)
                };
                *w = integrate::angular_velocity(*q, *inv_i, *l, symmetry);
            });
    }

    fn move_walls(&mut self, dt: f64) {
        for w in &mut self.world.walls {
            if w.active {
                w.advance(dt);
            }
        }
    }

    /// Removes the walls whose removal rule is met.
    fn remove_walls(&mut self) {
        let t = self.world.time;
        let mut ke_per_mass = None;
        for k in 0..self.world.walls.len() {
            let w = &self.world.walls[k];
            if !w.active {
                continue;
            }
            let due = match w.removal {
                None => false,
                Some(Removal::AtTime(at)) => t >= at,
                Some(Removal::AtRest {
                    kinetic_energy_per_mass,
                    after,
                }) => {
                    t >= after && {
                        let e = *ke_per_mass
                            .get_or_insert_with(|| self.world.kinetic_energy_per_mass());
                        e < kinetic_energy_per_mass
                    }
                }
            };
            if due {
                self.remove_wall(k);
            }
        }
    }

    /// Sphere centres, arms, velocities and angular velocities from their bodies. Returns
    /// whether the neighbour lists must be rebuilt ([`NeighborList::needs_rebuild`]), each
    /// thread's chunk of spheres tested right after it moved them: a separate pass over the
    /// positions read on one thread what the others had just written.
    fn update_spheres(&mut self) -> bool {
        let b = &self.world.bodies;
        let limit = self.neighbors.move_limit(&self.world);
        let s = &mut self.world.spheres;
        let n = s.len();
        // One task per thread, cut about where the half steps and the per-body sums cut the
        // bodies, so that each thread writes the spheres of the bodies it works on: with one
        // task for all spheres, that thread wrote the other's spheres each step, and on two
        // threads the stage took twice its one-thread time (docs/performance.md, "Design of
        // the hot loop").
        let chunk = task_len(n, usize::MAX);
        type Columns<'a> = (
            &'a mut [DVec3],
            &'a mut [DVec3],
            &'a mut [DVec3],
            &'a mut [DVec3],
            &'a mut [DVec3],
            &'a [DVec3],
            &'a [u32],
        );
        let limit2 = limit.map_or(f64::INFINITY, |(_, l)| l);
        // Moves a task's spheres, then tests them against their positions at the last build
        // (`at_build`, empty when a rebuild is due anyway) while they are still in its cache:
        // whether one moved further than `sqrt(limit2)`.
        let update = |(x, arm, v, w, w_unit, offset, body): Columns, at_build: &[DVec3]| {
            // The spheres of a body are consecutive: its ω̂ (a square root and a division) and,
            // for a chain, its x axis in the world are found once and reused for the rest.
            let mut of = (u32::MAX, DVec3::ZERO, None);
            let columns = x.iter_mut().zip(arm.iter_mut()).zip(v.iter_mut());
            let columns = columns.zip(w.iter_mut().zip(w_unit.iter_mut()));
            for ((((x, arm), v), (w, w_unit)), (offset, body)) in
                columns.zip(offset.iter().zip(body))
            {
                let k = *body as usize;
                let omega = b.omega[k];
                if of.0 != *body {
                    of = (*body, contact::constant_torque::unit_or_zero(omega), None);
                }
                // A single sphere sits at its body's centre; the spheres of a chain lie on its
                // x axis (the pellets: the axis of least inertia); others need the rotation.
                let a = if *offset == DVec3::ZERO {
                    DVec3::ZERO
                } else if offset.y == 0.0 && offset.z == 0.0 {
                    *of.2
                        .get_or_insert_with(|| integrate::body_axis(b.orientation[k], 0))
                        * offset.x
                } else {
                    b.orientation[k] * *offset
                };
                *arm = a;
                *x = b.position[k] + a;
                *w = omega;
                *w_unit = of.1;
                *v = b.velocity[k] + omega.cross(a);
            }
            x.iter()
                .zip(at_build)
                .fold(false, |m, (x, r)| m | ((*x - *r).length_squared() > limit2))
        };
        let columns = (
            s.position.par_chunks_mut(chunk),
            s.arm.par_chunks_mut(chunk),
            s.velocity.par_chunks_mut(chunk),
            s.omega.par_chunks_mut(chunk),
            s.omega_unit.par_chunks_mut(chunk),
            s.offset.par_chunks(chunk),
            s.body.par_chunks(chunk),
        );
        match limit {
            Some((reference, _)) => (columns.into_par_iter(), reference.par_chunks(chunk))
                .into_par_iter()
                .map(|(c, r)| update(c, r))
                .reduce(|| false, |a, b| a | b),
            None => {
                columns.into_par_iter().for_each(|c| {
                    update(c, &[]);
                });
                true
            }
        }
    }

    /// Rebuilds the neighbour lists, after the spatial sort when one is due. A position or
    /// velocity that is not finite stops the run here, before the build: the health check that
    /// looks for them runs only every `check_every` steps, and a sphere gone to infinity moves
    /// further than the skin at once.
    fn rebuild_neighbors(&mut self) -> Result<(), Instability> {
        crate::health::check_finite(&self.world)?;
        self.sort_if_due();
        self.neighbors.carry_wall_forces = self.settings.resting.is_some();
        self.neighbors.rebuild(&self.world);
        if self.wall_forces.len() != self.world.walls.len() {
            self.wall_forces = vec![DVec3::ZERO; self.world.walls.len()];
        }
        Ok(())
    }

    /// Whether this step is one of the spatial sort's (a multiple of `sort_every`) and the sort
    /// has not run at it yet.
    fn sort_due(&self) -> bool {
        let every = self.settings.sort_every;
        let step = self.world.step;
        every > 0 && step.is_multiple_of(every) && self.last_sort != Some(step)
    }

    /// Reorders the bodies along a space-filling curve at the steps that are multiples of
    /// `sort_every` (see [`Simulation::sort_due`]); called just before a neighbour rebuild, which
    /// re-finds every contact and its history through the spheres' stable uids.
    fn sort_if_due(&mut self) {
        if !self.sort_due() {
            return;
        }
        self.last_sort = Some(self.world.step);
        let max_r = self
            .world
            .spheres
            .radius
            .iter()
            .copied()
            .fold(0.0, f64::max);
        if self.world.bodies.len() < 2 || max_r <= 0.0 {
            return;
        }
        let order = crate::spatial_order::spatial_order(&self.world.bodies.position, 2.0 * max_r);
        self.world.reorder_bodies(&order);
    }

    /// The contact stages of one step on the present state, nothing moved: pair forces, wall
    /// forces and their reduction into the bodies' loads, the histories advanced over `dt` [s].
    /// For benchmarks that time these stages against another pipeline on one snapshot
    /// (`crates/repose/benches/contact_lanes/`); a run calls them through [`Simulation::step`].
    #[doc(hidden)]
    pub fn contact_stages(&mut self, dt: f64) {
        self.compute_contact_forces(dt);
    }

    /// All contact forces, then per-sphere and per-body sums (with gravity); contact histories
    /// advance over `dt` [s].
    fn compute_contact_forces(&mut self, dt: f64) {
        self.compute_pair_forces(dt);
        self.compute_wall_forces(dt);
        self.reduce_forces();
    }

    /// Particle–particle contacts, into the per-sphere loads of each block and the remote
    /// slots (see [`neighbors::BLOCK_SPHERES`]); histories advance over `dt` [s].
    fn compute_pair_forces(&mut self, dt: f64) {
        let world = &self.world;
        let model = world.model;
        let nl = &mut self.neighbors;
        let blocks = nl.block_pairs.len().saturating_sub(1);
        let split = BlockSplit {
            pairs: &nl.block_pairs,
            remotes: &nl.block_remotes,
        };
        self.max_overlap_fraction = if blocks == 0 {
            0.0
        } else {
            let (pairs, loads, remote) = (&mut nl.pairs, &mut nl.loads, &mut nl.remote_loads);
            let wake = &self.wake;
            let resting = self.settings.resting.map(|r| r.wake_speed);
            split.run(
                0..blocks,
                pairs,
                loads,
                remote,
                &|first, p, l, r| match resting {
                    Some(speed) => {
                        let waking = Waking { wake, speed };
                        block_pair_forces::<true>(world, &model, dt, first, p, l, r, waking)
                    }
                    None => {
                        let waking = Waking {
                            wake: &[],
                            speed: f64::INFINITY,
                        };
                        block_pair_forces::<false>(world, &model, dt, first, p, l, r, waking)
                    }
                },
            )
        };
    }

    /// Sphere–wall contacts, into the wall-contact buffer; histories advance over `dt` [s].
    fn compute_wall_forces(&mut self, dt: f64) {
        let world = &self.world;
        let model = world.model;
        let s = &world.spheres;
        let walls = &world.walls;
        // Each wall's frame once per step (a rotation's sine and cosine), not once per contact.
        self.wall_frames.clear();
        self.wall_frames.extend(walls.iter().map(|w| w.frame()));
        let frames = &self.wall_frames;
        let resting = self.settings.resting.is_some();
        let wake = &self.wake;
        // The contact law of one touching wall contact of sphere `i`: its force, torque and
        // history; the overlap over the radius back.
        let law = |i: usize, c: &mut WallContact, t: WallTouch, asleep: bool| -> f64 {
            let (x, r) = (s.position[i], s.radius[i]);
            let wall = &walls[c.wall as usize];
            let frame = &frames[c.wall as usize];
            let m = s.contact_mass[i];
            // The touch is in the wall's frame: its normal back into the world.
            let normal = frame.direction_to_world(t.normal);
            let lever_c = -normal * (r - 0.5 * t.overlap);
            // The wall's velocity and spin at the contact point (v + ω × r).
            let omega_wall = frame.angular_velocity();
            let input = ContactInput {
                overlap: t.overlap,
                normal,
                effective_radius: r,
                effective_mass: m,
                relative_velocity: s.velocity[i] + s.omega[i].cross(lever_c)
                    - frame.velocity_at(x + lever_c),
                omega_i: s.omega[i],
                omega_j: omega_wall,
                omega_unit_i: s.omega_unit[i],
                omega_unit_j: contact::constant_torque::unit_or_zero(omega_wall),
                lever_i: lever(
                    model.rolling_lever,
                    s.arm[i],
                    lever_c,
                    r - 0.5 * t.overlap,
                    r,
                    r,
                ),
                lever_j: 0.0,
                rolling_inertia: 1.4 * m * r * r,
                wall: true,
                dt,
            };
            let props = world.pairs.get(s.material[i], wall.material.0);
            let res = contact::evaluate(&model, props, &input, &mut c.history);
            c.force = res.force;
            c.torque = lever_c.cross(res.force) + res.rolling_torque_i;
            if asleep && !frame.is_still() {
                resting::mark(wake, s.body[i]);
            }
            t.overlap / r
        };
        let clear = |c: &mut WallContact| {
            c.history = Default::default();
            c.force = DVec3::ZERO;
            c.torque = DVec3::ZERO;
        };
        let (max_wall, dropped) = self
            .neighbors
            .walls
            .par_chunk_by_mut(|a, b| a.sphere == b.sphere)
            // The kept touches in a scratch vector per task: an array of them cleared for every
            // sphere cost a kilobyte of stores per sphere near a wall.
            .map_init(Vec::new, |kept: &mut Vec<(usize, WallTouch)>, group| {
                let i = group[0].sphere as usize;
                let (x, r) = (s.position[i], s.radius[i]);
                // A resting sphere's contacts with still walls keep their history and their
                // last force ([`crate::resting`]); a moving wall that touches it wakes it.
                let asleep = resting && s.asleep[i] != 0;
                if asleep
                    && group.iter().all(|c| {
                        !walls[c.wall as usize].active || frames[c.wall as usize].is_still()
                    })
                {
                    return (0.0, 0);
                }
                let mut worst = 0.0f64;
                // Without a mesh, each wall is one feature (0) and one entry of the group, in
                // increasing wall order (`NeighborList::build_walls`), and the general path below
                // merges only touches of one wall: it keeps every touch, the first
                // MAX_WALL_TOUCHES in group order, and clears the rest. This path does the same in
                // one pass, with no list, merge or sort: the same forces, bit for bit.
                if !general_wall_path_only()
                    && group
                        .iter()
                        .all(|c| !matches!(walls[c.wall as usize].geometry, WallGeometry::Mesh(_)))
                {
                    debug_assert!(
                        group.windows(2).all(|p| p[0].wall < p[1].wall),
                        "one entry per sphere and analytic wall, in wall order"
                    );
                    let (mut n_kept, mut dropped) = (0usize, 0u64);
                    for c in group.iter_mut() {
                        let wall = &walls[c.wall as usize];
                        let touch = if wall.active {
                            let local = frames[c.wall as usize].to_local(x);
                            wall.geometry.touch(c.feature, local, r)
                        } else {
                            None
                        };
                        match touch {
                            Some(t) if n_kept < MAX_WALL_TOUCHES => {
                                n_kept += 1;
                                worst = worst.max(law(i, c, t, asleep));
                            }
                            Some(_) => {
                                dropped += 1;
                                clear(c);
                            }
                            None => clear(c),
                        }
                    }
                    return (worst, dropped);
                }
                // The general path, for a sphere near a mesh. Touches of this sphere; of those that
                // are one physical contact with one smooth surface (a sphere on the shared edge of
                // two triangles), only the deepest is kept (ties to the lower feature id), so no
                // double force arises.
                kept.clear();
                let mut dropped = 0u64;
                for (k, c) in group.iter().enumerate() {
                    let wall = &walls[c.wall as usize];
                    if !wall.active {
                        continue;
                    }
                    let local = frames[c.wall as usize].to_local(x);
                    let Some(t) = wall.geometry.touch(c.feature, local, r) else {
                        continue;
                    };
                    // Merge t with every kept touch it is the same contact as (the relation is
                    // not transitive, so one touch can join two kept ones): the deepest survives.
                    let mut best = (k, t);
                    let mut p = 0;
                    while p < kept.len() {
                        let (m, u) = kept[p];
                        if group[m].wall == c.wall && wall.geometry.same_contact(&u, &t, r) {
                            if u.overlap > best.1.overlap
                                || (u.overlap == best.1.overlap && group[m].feature < c.feature)
                            {
                                best = (m, u);
                            }
                            kept.swap_remove(p);
                        } else {
                            p += 1;
                        }
                    }
                    if kept.len() < MAX_WALL_TOUCHES {
                        kept.push(best);
                    } else {
                        dropped += 1;
                    }
                }
                let mut next_kept = 0usize;
                let n_kept = kept.len();
                kept.sort_unstable_by_key(|e| e.0);
                for (k, c) in group.iter_mut().enumerate() {
                    if next_kept >= n_kept || kept[next_kept].0 != k {
                        clear(c);
                        continue;
                    }
                    let t = kept[next_kept].1;
                    next_kept += 1;
                    worst = worst.max(law(i, c, t, asleep));
                }
                (worst, dropped)
            })
            .reduce(|| (0.0, 0), |a, b| (a.0.max(b.0), a.1 + b.1));
        self.max_overlap_fraction = self.max_overlap_fraction.max(max_wall);
        self.dropped_wall_touches += dropped;
    }

    /// Per-body sums of the contact loads plus gravity: for each component sphere its block's
    /// load, its remote slots in pair order and its wall contacts, then the spheres in order.
    fn reduce_forces(&mut self) {
        let nl = &self.neighbors;
        let g = self.world.gravity;
        let s = &self.world.spheres;
        let b = &mut self.world.bodies;
        let per_task = min_len(b.len(), INTEGRATION_CHUNK);
        let sphere_load = |i: usize| -> (DVec3, DVec3) {
            let mut load = nl.loads[i];
            let (a, e) = (
                nl.remote_offsets[i] as usize,
                nl.remote_offsets[i + 1] as usize,
            );
            for &slot in &nl.remote_index[a..e] {
                load += nl.remote_loads[slot as usize];
            }
            let (a, e) = (nl.wall_offsets[i] as usize, nl.wall_offsets[i + 1] as usize);
            for c in &nl.walls[a..e] {
                load.force += c.force;
                load.torque += c.torque;
            }
            (load.force, load.torque)
        };
        (
            b.force.par_iter_mut(),
            b.torque.par_iter_mut(),
            b.first_sphere.par_iter(),
            b.sphere_count.par_iter(),
            b.mass.par_iter(),
        )
            .into_par_iter()
            .with_min_len(per_task)
            .for_each(|(f, t, first, count, m)| {
                let (a, e) = (*first as usize, (*first + *count) as usize);
                let mut force = *m * g;
                let mut torque = DVec3::ZERO;
                for k in a..e {
                    let (fk, tk) = sphere_load(k);
                    force += fk;
                    torque += tk + s.arm[k].cross(fk);
                }
                *f = force;
                *t = torque;
            });

        // Reaction on the walls, summed in a fixed order.
        for f in &mut self.wall_forces {
            *f = DVec3::ZERO;
        }
        for c in &self.neighbors.walls {
            self.wall_forces[c.wall as usize] -= c.force;
        }
    }

    fn check_health(&self) -> Result<(), Instability> {
        let limit = self.settings.max_overlap_fraction;
        let check_nan = self.world.step.is_multiple_of(self.settings.check_every);
        if self.max_overlap_fraction <= limit && !check_nan {
            return Ok(());
        }
        crate::health::check(&self.world, &self.neighbors, limit, check_nan)
    }
}

/// Candidate pairs per sphere assumed by [`estimated_memory_bytes`]: a dense packing with the
/// default skin (the dense-column benchmark has 3.1) plus a margin [-].
pub const ESTIMATED_PAIRS_PER_SPHERE: f64 = 3.5;

/// Share of the candidate pairs whose second sphere lies in a later block, assumed by
/// [`estimated_memory_bytes`] (0.19 on the sorted dense column) [-].
const REMOTE_PAIR_SHARE: f64 = 0.2;

/// The memory [`Simulation::memory_bytes`] will report for `spheres` component spheres in
/// `bodies` bodies in a dense packing, from the sizes of the stores' entries [bytes].
pub fn estimated_memory_bytes(spheres: usize, bodies: usize) -> usize {
    use crate::world::{Bodies, Spheres};
    // One entry of each store, measured rather than listed again.
    let mut s = Spheres::default();
    s.reserve_exact(1);
    let mut b = Bodies::default();
    b.reserve_exact(1);
    // A pair, and for the share of pairs that reach into another block a load slot and its index.
    let per_pair = std::mem::size_of::<PairContact>() as f64
        + REMOTE_PAIR_SHARE
            * (std::mem::size_of::<SphereLoad>() + std::mem::size_of::<u32>()) as f64;
    // Neighbour-list entries per sphere besides the pairs: its load, reference position and id,
    // cell index, sorted index, two offsets, about two grid cells.
    let per_sphere_lists = std::mem::size_of::<SphereLoad>()
        + std::mem::size_of::<DVec3>()
        + 7 * std::mem::size_of::<u32>();
    spheres * (s.memory_bytes() + per_sphere_lists)
        + bodies * b.memory_bytes()
        + (spheres as f64 * ESTIMATED_PAIRS_PER_SPHERE * per_pair) as usize
}

/// Bodies rotated together by [`integrate::rotate_anisotropic`].
const ROTATION_LANES: usize = 4;

/// Bodies per task of the half steps and of the per-body sums, at most.
const INTEGRATION_CHUNK: usize = 1024;

/// Items per task, at least: below this a task costs more to hand to a thread (a few
/// microseconds) than its work takes.
const MIN_TASK: usize = 128;

/// Items per task of a loop over `n` independent items: one task per thread where the loop is
/// short (a run of 700 pellets would otherwise leave the second thread idle in every per-body
/// stage), `most` where it is long, never below [`MIN_TASK`]. Each item's arithmetic is the same
/// in any task, so the size changes no result.
fn task_len(n: usize, most: usize) -> usize {
    n.div_ceil(rayon::current_num_threads().max(1))
        .clamp(MIN_TASK, most)
}

/// The `with_min_len` of a parallel loop over `n` independent items that should make one task
/// per thread where the loop is short, as [`task_len`] does for chunks. Rayon halves a run only
/// while `len / 2 ≥ min`, so the minimum is `n / threads` rounded down: rounded up, as
/// [`task_len`] rounds a chunk, an odd count (701 bodies during a fill) is never halved and the
/// loop runs on one thread.
fn min_len(n: usize, most: usize) -> usize {
    (n / rayon::current_num_threads().max(1)).clamp(MIN_TASK, most)
}

/// Rolling lever arm of one side of a contact: `arm` from the body's centre of mass to the sphere
/// centre, `to_contact` from the sphere centre to the contact point [m].
#[inline(always)]
fn lever(
    kind: RollingLever,
    arm: DVec3,
    to_contact: DVec3,
    to_contact_length: f64,
    radius: f64,
    r_eff: f64,
) -> f64 {
    match kind {
        // For a single sphere the arm is zero and the distance is |to_contact| = R − δ/2.
        RollingLever::ContactDistance if arm == DVec3::ZERO => to_contact_length,
        RollingLever::ContactDistance => (arm + to_contact).length(),
        RollingLever::SphereRadius => radius,
        RollingLever::EffectiveRadius => r_eff,
    }
}

/// How the pair-force stage splits the blocks between threads: recursively in halves, at block
/// boundaries, so each task owns its blocks' pairs, sphere loads and remote slots.
struct BlockSplit<'a> {
    /// Per block, its first pair (length blocks + 1).
    pairs: &'a [u32],
    /// Per block, its first remote slot (length blocks + 1).
    remotes: &'a [u32],
}

impl BlockSplit<'_> {
    /// Runs `block(first sphere, pairs, loads, remote slots)` on every block in `range` (whose
    /// slices start at the range's first block); returns the largest of the results.
    fn run<F>(
        &self,
        range: std::ops::Range<usize>,
        pairs: &mut [PairContact],
        loads: &mut [SphereLoad],
        remote: &mut [SphereLoad],
        block: &F,
    ) -> f64
    where
        F: Fn(usize, &mut [PairContact], &mut [SphereLoad], &mut [SphereLoad]) -> f64 + Sync,
    {
        let first = range.start;
        if range.len() == 1 {
            return block(first * neighbors::BLOCK_SPHERES, pairs, loads, remote);
        }
        let mid = first + range.len() / 2;
        let at = |offsets: &[u32]| (offsets[mid] - offsets[first]) as usize;
        let (pairs_a, pairs_b) = pairs.split_at_mut(at(self.pairs));
        let (remote_a, remote_b) = remote.split_at_mut(at(self.remotes));
        let (loads_a, loads_b) = loads.split_at_mut((mid - first) * neighbors::BLOCK_SPHERES);
        let (a, b) = rayon::join(
            || self.run(first..mid, pairs_a, loads_a, remote_a, block),
            || self.run(mid..range.end, pairs_b, loads_b, remote_b, block),
        );
        a.max(b)
    }
}

/// What wakes resting bodies in the force stages: a flag per body, and the contact speed above
/// which a resting body wakes [m/s].
#[derive(Clone, Copy)]
struct Waking<'a> {
    wake: &'a [AtomicBool],
    speed: f64,
}

/// The contacts of one block: the loads on its spheres `first..first + loads.len()` are summed in
/// pair order; the load on a sphere j beyond the block goes to the pair's remote slot. Returns
/// the largest overlap / radius [-]. With `RESTING`, a pair of two resting spheres is skipped
/// (its history kept, no load) and a touching pair of a resting and an awake sphere wakes the
/// resting one when it is fast enough ([`crate::resting`]).
#[allow(clippy::too_many_arguments)]
fn block_pair_forces<const RESTING: bool>(
    world: &World,
    model: &ContactModel,
    dt: f64,
    first: usize,
    pairs: &mut [PairContact],
    loads: &mut [SphereLoad],
    remote: &mut [SphereLoad],
    waking: Waking<'_>,
) -> f64 {
    loads.fill(SphereLoad::default());
    let end = first + loads.len();
    let mut slot = 0usize;
    let mut worst = 0.0f64;
    // The pairs come sorted by i: sphere i's own side is summed in registers and added once.
    let mut current = first;
    let mut on_current = SphereLoad::default();
    for c in pairs {
        let (i, j) = (c.i as usize, c.j as usize);
        if i != current {
            loads[current - first] += on_current;
            on_current = SphereLoad::default();
            current = i;
        }
        let mut resting_side = None;
        if RESTING {
            let s = &world.spheres;
            let (rest_i, rest_j) = (s.asleep[i] != 0, s.asleep[j] != 0);
            if rest_i && rest_j {
                if j >= end {
                    remote[slot] = SphereLoad::default();
                    slot += 1;
                }
                continue;
            }
            resting_side = if rest_i {
                Some(i)
            } else if rest_j {
                Some(j)
            } else {
                None
            };
        }
        // A contact that begins or ends between a resting and an awake sphere wakes the resting
        // one (a load added, a support gone), as does a fast one.
        let touched_before = RESTING && c.history != ContactHistory::default();
        match pair_contact(world, model, c, dt) {
            Some(p) => {
                if RESTING && let Some(k) = resting_side {
                    let s = &world.spheres;
                    let speed = resting::contact_speed(
                        s.velocity[i] - s.velocity[j],
                        s.omega[i].length() * s.radius[i],
                        s.omega[j].length() * s.radius[j],
                    );
                    if speed > waking.speed || !touched_before {
                        resting::mark(waking.wake, s.body[k]);
                    }
                }
                on_current += p.on_i;
                if j < end {
                    loads[j - first] += p.on_j;
                } else {
                    remote[slot] = p.on_j;
                    slot += 1;
                }
                // The largest overlap / radius, dividing only when it grows.
                if p.overlap > worst * p.radius {
                    worst = p.overlap / p.radius;
                }
            }
            None => {
                if RESTING
                    && touched_before
                    && let Some(k) = resting_side
                {
                    resting::mark(waking.wake, world.spheres.body[k]);
                }
                if j >= end {
                    remote[slot] = SphereLoad::default();
                    slot += 1;
                }
            }
        }
    }
    if let Some(l) = loads.get_mut(current - first) {
        *l += on_current;
    }
    worst
}

/// The loads of one touching pair, its overlap and the smaller radius [m].
struct PairOutcome {
    on_i: SphereLoad,
    on_j: SphereLoad,
    overlap: f64,
    radius: f64,
}

/// One particle–particle contact, or `None` when the spheres are apart (the history is then
/// cleared).
#[inline(always)]
fn pair_contact(
    world: &World,
    model: &ContactModel,
    c: &mut PairContact,
    dt: f64,
) -> Option<PairOutcome> {
    let s = &world.spheres;
    let (i, j) = (c.i as usize, c.j as usize);
    let d = s.position[i] - s.position[j];
    let (ri, rj) = (s.radius[i], s.radius[j]);
    let sum = ri + rj;
    let dist2 = d.length_squared();
    if dist2 >= sum * sum {
        // Apart: forget the history (writing only when there is something to clear).
        if c.history != ContactHistory::default() {
            c.history = ContactHistory::default();
        }
        return None;
    }
    let dist = dist2.sqrt();
    // One division for both 1/dist and R* = R_iR_j/(R_i + R_j).
    let (n, r_eff) = if dist > 0.0 {
        let inv = 1.0 / (dist * sum);
        (d * (sum * inv), ri * rj * (dist * inv))
    } else {
        (DVec3::Z, ri * rj / sum)
    };
    let overlap = sum - dist;
    // Contact point at the middle of the overlap; arms from each centre.
    let (li, lj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
    let ci = -n * li;
    let cj = n * lj;
    let input = ContactInput {
        overlap,
        normal: n,
        effective_radius: r_eff,
        effective_mass: c.effective_mass,
        // (v_i + ω_i × c_i) − (v_j + ω_j × c_j) with c_i = −l_i·n, c_j = l_j·n: one cross product.
        relative_velocity: (s.velocity[i] - s.velocity[j])
            - (li * s.omega[i] + lj * s.omega[j]).cross(n),
        omega_i: s.omega[i],
        omega_j: s.omega[j],
        omega_unit_i: s.omega_unit[i],
        omega_unit_j: s.omega_unit[j],
        lever_i: lever(model.rolling_lever, s.arm[i], ci, li, ri, r_eff),
        lever_j: lever(model.rolling_lever, s.arm[j], cj, lj, rj, r_eff),
        rolling_inertia: if matches!(model.rolling, Rolling::Epsd { .. }) {
            let (mi, mj) = (s.contact_mass[i], s.contact_mass[j]);
            let (a, b) = (1.4 * mi * ri * ri, 1.4 * mj * rj * rj);
            a * b / (a + b)
        } else {
            0.0
        },
        wall: false,
        dt,
    };
    let props = world.pairs.get(s.material[i], s.material[j]);
    let res = contact::evaluate(model, props, &input, &mut c.history);
    // c_i × F = −l_i·(n × F) and c_j × (−F) = −l_j·(n × F): one cross product for both torques.
    let n_cross_f = n.cross(res.force);
    Some(PairOutcome {
        on_i: SphereLoad {
            force: res.force,
            torque: res.rolling_torque_i - li * n_cross_f,
        },
        on_j: SphereLoad {
            force: -res.force,
            torque: res.rolling_torque_j - lj * n_cross_f,
        },
        overlap,
        radius: ri.min(rj),
    })
}
