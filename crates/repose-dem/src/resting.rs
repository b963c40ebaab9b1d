//! Resting particles, an opt-in (off unless a case asks for it): a body that has moved slower
//! than a threshold for a while is put to rest and stops costing work until something moves it
//! again. Commercial DEM codes offer the same idea (Rocky's and PFC's inactive or "sleeping"
//! particles; the sleeping islands of rigid-body engines). It changes the physics of creeping
//! flow, so its effect on a measurement has to be shown, not assumed (docs/performance.md,
//! "Resting particles").
//!
//! The rules, all per body and decided in a fixed order, so a run's bits do not depend on the
//! thread count:
//!
//! - **Falling asleep.** After each step, an awake body whose centre of mass moves slower than
//!   `speed` and whose bounding sphere's rim turns slower than `speed` (|ω|·r_bound) counts one
//!   more step at rest; any faster step resets the count. At `steps` in a row it rests: its
//!   velocity, spin and angular momentum are set to zero and the stepper no longer moves it.
//! - **What a resting body costs.** The half steps skip it; a pair of two resting spheres is not
//!   evaluated (its spring and its force are those of the moment both came to rest, since neither
//!   has moved); a resting sphere's contacts with still walls are not evaluated either, and keep
//!   the force they last had, so the walls' reactions still carry the resting bodies' weight.
//! - **Waking.** A resting body wakes when a contact with an awake sphere begins or ends (a load
//!   put on it, a support gone), when a touching awake sphere moves faster than `wake_speed`
//!   relative to it at the contact (bounded above by |Δv| + |ω_i|·r_i + |ω_j|·r_j of the two
//!   spheres), and when a moving wall touches it. Taking a wall away, deleting a body that
//!   touched others and [`Simulation::wake_all`](crate::stepper::Simulation::wake_all) wake
//!   every body, with the forces recomputed before the next step. A body woken by a contact
//!   starts from rest: the half kick of its first step uses no force (the forces of its resting
//!   contacts were not evaluated in the step it woke), so it loses the impulse of half a step of
//!   the push that woke it.
//!
//! What this does not see: a resting body pushed by an awake body slower than `wake_speed`
//! acts on it as a fixed wall would, so creep slower than that stops where it reaches a resting
//! body, and a load put on a resting body does not travel through it to what lies below (the
//! walls' reactions keep what they carried when the bodies came to rest). The time a body
//! needs to fall asleep (`steps`) keeps a body at the top of a bounce from falling asleep.
//! Solid-body motion (a rotating drum's bed) is slow near the axis in the lab frame; the case
//! crate refuses resting particles for the drum.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use crate::world::World;

/// The value of a body's `rest` while it rests.
pub const ASLEEP: u32 = u32::MAX;

/// The case file's `resting = {}`: a body rests after 5 mm/s ...
pub const DEFAULT_SPEED: f64 = 0.005;
/// ... for 20 ms ...
pub const DEFAULT_AFTER: f64 = 0.02;
/// ... and wakes at twice its resting speed.
pub const DEFAULT_WAKE_FACTOR: f64 = 2.0;

/// When bodies come to rest and what wakes them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resting {
    /// A body rests after moving slower than this, at its centre and at its rim, for `steps`
    /// steps in a row [m/s].
    pub speed: f64,
    /// Steps in a row below `speed` before a body rests, ≥ 1 [-].
    pub steps: u32,
    /// A resting body wakes when something touching it moves faster than this relative to it
    /// [m/s].
    pub wake_speed: f64,
}

impl Resting {
    /// Resting after `speed` [m/s] for `after` [s] at time step `dt` [s] (at least one step),
    /// woken above `wake_speed` [m/s] or, without one, [`DEFAULT_WAKE_FACTOR`] × `speed`. The
    /// values are the case file's, checked > 0 there.
    pub fn new(speed: f64, after: f64, wake_speed: Option<f64>, dt: f64) -> Self {
        Self {
            speed,
            steps: (after / dt).ceil().clamp(1.0, f64::from(ASLEEP - 1)) as u32,
            wake_speed: wake_speed.unwrap_or(DEFAULT_WAKE_FACTOR * speed),
        }
    }
}

/// Whether a touching contact in which one side rests should wake it: an upper bound on the
/// speed of one sphere's surface relative to the other's at the contact [m/s].
#[inline(always)]
pub fn contact_speed(dv: DVec3, spin_i: f64, spin_j: f64) -> f64 {
    dv.length() + spin_i + spin_j
}

/// Each shape's [`Shape::bounding_radius`](crate::shape::Shape::bounding_radius), the lever of
/// a body's rim speed [m].
pub fn bound_radii(world: &World) -> Vec<f64> {
    world.shapes.iter().map(|s| s.bounding_radius()).collect()
}

/// Puts every body to rest's count back to zero and wakes the resting ones (a wall was taken
/// away, a body that touched others was deleted).
pub fn wake_all(world: &mut World) {
    world.bodies.rest.fill(0);
    world.spheres.asleep.fill(0);
}

/// After the second half step: wakes the resting bodies flagged in `wake`, counts the steps at
/// rest of the awake ones and puts to rest those that reached `settings.steps`. A resting or
/// woken body leaves with zero velocity, spin, angular momentum, force and torque, so the next
/// half steps leave it where it is. Keeps the spheres' `asleep` flags with their bodies. `wake`
/// holds one flag per body and is cleared.
pub fn settle(
    world: &mut World,
    settings: &Resting,
    bound: &[f64],
    wake: &[AtomicBool],
    per_task: usize,
) {
    let b = &mut world.bodies;
    let speed2 = settings.speed * settings.speed;
    let changed = (
        b.rest.par_iter_mut(),
        b.velocity.par_iter_mut(),
        b.omega.par_iter_mut(),
        b.angular_momentum.par_iter_mut(),
        b.force.par_iter_mut(),
        b.torque.par_iter_mut(),
        b.shape.par_iter(),
        wake.par_iter(),
    )
        .into_par_iter()
        .with_min_len(per_task)
        .map(|(rest, v, w, l, f, t, shape, wake)| {
            let woken = wake.swap(false, Ordering::Relaxed);
            let was = *rest == ASLEEP;
            if was {
                *rest = if woken { 0 } else { ASLEEP };
            } else {
                let r = bound.get(*shape as usize).copied().unwrap_or(0.0);
                let slow = v.length_squared() < speed2 && w.length_squared() * r * r < speed2;
                *rest = if slow { *rest + 1 } else { 0 };
                if *rest >= settings.steps {
                    *rest = ASLEEP;
                }
            }
            if was || *rest == ASLEEP {
                *v = DVec3::ZERO;
                *w = DVec3::ZERO;
                *l = DVec3::ZERO;
                *f = DVec3::ZERO;
                *t = DVec3::ZERO;
            }
            was != (*rest == ASLEEP)
        })
        .reduce(|| false, |a, b| a | b);
    if changed {
        let s = &mut world.spheres;
        for ((&first, &count), &rest) in b.first_sphere.iter().zip(&b.sphere_count).zip(&b.rest) {
            let (a, e) = (first as usize, (first + count) as usize);
            s.asleep[a..e].fill(u8::from(rest == ASLEEP));
        }
    }
}

/// Marks body `body` to wake at the end of the step.
#[inline(always)]
pub fn mark(wake: &[AtomicBool], body: u32) {
    if let Some(w) = wake.get(body as usize) {
        w.store(true, Ordering::Relaxed);
    }
}
