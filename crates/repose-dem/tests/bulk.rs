//! Tier-1/contract checks on many bodies: energy conservation of elastic frictionless collisions,
//! and bitwise determinism across thread counts.

mod common;
use common::*;
use repose_dem::contact::{ContactModel, Rolling};
use repose_dem::glam::DVec3;
use repose_dem::stepper::Simulation;

fn box_walls(w: &mut repose_dem::world::World, half: f64) {
    for (k, n) in [
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        -DVec3::X,
        -DVec3::Y,
        -DVec3::Z,
    ]
    .into_iter()
    .enumerate()
    {
        add_wall(w, &format!("side{k}"), plane_geometry(-n * half, n));
    }
}

/// Hertz elastic energy `(8/15)E*√R*·δ^{5/2}` of every overlapping pair and sphere–wall contact
/// (Hertz theory).
fn elastic_energy(sim: &Simulation) -> f64 {
    let w = &sim.world;
    let s = &w.spheres;
    let mut e = 0.0;
    for c in &sim.neighbors.pairs {
        let (i, j) = (c.i as usize, c.j as usize);
        let d = s.radius[i] + s.radius[j] - (s.position[i] - s.position[j]).length();
        if d > 0.0 {
            let p = w.pairs.get(s.material[i], s.material[j]);
            let r = s.radius[i] * s.radius[j] / (s.radius[i] + s.radius[j]);
            e += 8.0 / 15.0 * p.effective_young_modulus * r.sqrt() * d.powf(2.5);
        }
    }
    for c in &sim.neighbors.walls {
        let i = c.sphere as usize;
        let wall = &w.walls[c.wall as usize];
        if let Some(t) = wall.geometry.touch(c.feature, s.position[i], s.radius[i]) {
            let p = w.pairs.get(s.material[i], wall.material.0);
            e += 8.0 / 15.0 * p.effective_young_modulus * s.radius[i].sqrt() * t.overlap.powf(2.5);
        }
    }
    e
}

/// Elastic (e = 1), frictionless spheres in a closed box: kinetic plus elastic energy is
/// conserved to 0.1 % over many impacts (velocity Verlet is symplectic; the tolerance).
#[test]
fn elastic_collisions_conserve_energy() {
    let r = 2e-3;
    let p = material("glass", 2500.0, 1e8, 0.25);
    let model = ContactModel {
        rolling: Rolling::None,
        ..ContactModel::default()
    };
    let mut w = world(
        p.clone(),
        p,
        interaction(1.0, 0.0, 0.0),
        interaction(1.0, 0.0, 0.0),
        &[r],
        model,
        DVec3::ZERO,
    );
    let half = 0.02;
    let mut rng = Lcg(7);
    // 5 × 5 × 5 lattice with random velocities.
    for a in 0..5 {
        for b in 0..5 {
            for c in 0..5 {
                let x = DVec3::new(a as f64, b as f64, c as f64) * 0.008 - DVec3::splat(0.016);
                let v = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * 2.0;
                add_sphere(&mut w, 0, x, v, DVec3::ZERO);
            }
        }
    }
    box_walls(&mut w, half);
    let mut sim = simulation(w, 1e-6, 0.2 * r);
    sim.step().unwrap();
    let e0 = sim.world.kinetic_energy() + elastic_energy(&sim);
    let mut impacts = 0usize;
    let mut touching_before = 0usize;
    for _ in 0..40_000 {
        sim.step().unwrap();
        let touching = sim
            .neighbors
            .pairs
            .iter()
            .filter(|p| repose_dem::neighbors::touching(&sim.world, p))
            .count()
            + sim
                .neighbors
                .walls
                .iter()
                .filter(|c| c.force != DVec3::ZERO)
                .count();
        impacts += touching.saturating_sub(touching_before);
        touching_before = touching;
    }
    let e1 = sim.world.kinetic_energy() + elastic_energy(&sim);
    assert!(impacts > 500, "only {impacts} impacts");
    assert!(
        rel(e1, e0) < 1e-3,
        "energy {e0} -> {e1} over {impacts} impacts"
    );
}

/// Frictional spheres of two sizes and two materials poured into an open box with rolling
/// friction, run for `steps` on `threads` threads with spatial reordering every `sort_every`
/// steps; returns (body id, position, velocity, angular velocity) in id order.
fn pour(threads: usize, sort_every: u64, steps: usize) -> Vec<(u32, DVec3, DVec3, DVec3)> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = pour_simulation();
        sim.settings.sort_every = sort_every;
        for _ in 0..steps {
            sim.step().unwrap();
        }
        let b = &sim.world.bodies;
        let mut out: Vec<_> = (0..b.len())
            .map(|k| (b.id[k], b.position[k], b.velocity[k], b.omega[k]))
            .collect();
        out.sort_by_key(|e| e.0);
        out
    })
}

/// The pour of [`pour`] before its first step: 2880 spheres in a 12 × 12 × 20 lattice.
fn pour_simulation() -> Simulation {
    {
        let r = 3e-3;
        let p = material("pellet", 1227.0, 7.333e7, 0.3);
        let steel = material("steel", 7800.0, 2e11, 0.3);
        let mut w = world(
            p,
            steel,
            interaction(0.62, 0.49, 0.02),
            interaction(0.5, 0.2, 0.02),
            &[r, 0.8 * r],
            ContactModel::default(),
            DVec3::new(0.0, 0.0, -9.81),
        );
        let mut rng = Lcg(11);
        for a in 0..12 {
            for b in 0..12 {
                for c in 0..20 {
                    let x = DVec3::new(a as f64, b as f64, c as f64) * 0.0065
                        - DVec3::new(0.036, 0.036, 0.0)
                        + DVec3::new(rng.next(), rng.next(), rng.next()) * 1e-4;
                    let v = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, 0.0);
                    add_sphere(
                        &mut w,
                        (a + b + c) % 2,
                        x + DVec3::Z * 0.005,
                        v,
                        DVec3::ZERO,
                    );
                }
            }
        }
        // An open-topped box: floor at z = 0 and four sides at ±45 mm.
        add_wall(&mut w, "floor", plane_geometry(DVec3::ZERO, DVec3::Z));
        for n in [DVec3::X, DVec3::Y, -DVec3::X, -DVec3::Y] {
            add_wall(&mut w, "side", plane_geometry(-n * 0.045, n));
        }
        simulation(w, 1e-5, 3e-4)
    }
}

/// Newton's third law over the whole system: the contact forces on the bodies and on the walls
/// sum to zero, `Σ_b (F_b − m_b·g) + Σ_w F_w = 0`. The pour's 2880 spheres fill six blocks of
/// the pair stage and about a fifth of the pairs reach across blocks; a pair load lost or
/// counted twice (a remote slot, the last sphere of a block) unbalances the sum by a whole
/// contact force, while rounding leaves about 1e-16 of the summed magnitudes per term.
#[test]
fn contact_forces_balance_over_bodies_and_walls() {
    let mut sim = pour_simulation();
    sim.settings.sort_every = 500;
    let mut checked = 0;
    for step in 1..=3000 {
        sim.step().unwrap();
        if step % 250 != 0 {
            continue;
        }
        let b = &sim.world.bodies;
        let g = sim.world.gravity;
        let (mut total, mut scale) = (DVec3::ZERO, 0.0);
        for k in 0..b.len() {
            let contact = b.force[k] - b.mass[k] * g;
            total += contact;
            scale += contact.length();
        }
        for f in &sim.wall_forces {
            total += *f;
            scale += f.length();
        }
        assert!(
            scale > 1.0,
            "step {step}: almost no contact force ({scale} N)"
        );
        assert!(
            total.length() < 1e-11 * scale,
            "step {step}: contact forces sum to {total} N of {scale} N"
        );
        checked += 1;
    }
    assert_eq!(checked, 12);
}

/// The pour on 1, 2 and 3 threads (with spatial reordering every 1000 steps, the default):
/// every position and velocity is bitwise identical (contact-indexed buffers reduced
/// in a fixed order).
#[test]
fn results_do_not_depend_on_thread_count() {
    let one = pour(1, 1000, 3000);
    for threads in [2, 3] {
        let other = pour(threads, 1000, 3000);
        assert!(
            one == other,
            "results differ between 1 and {threads} threads"
        );
    }
}

/// Reordering the bodies in memory at every neighbour rebuild changes only the order of the
/// force sums: after 2000 steps of the pour (about 10 rebuilds, each one reordering 2880 bodies
/// and re-finding every contact's spring through the sphere uids, pairs whose spheres swap order
/// included) the bodies are where they are without reordering to 1e-9 m, a thousandth of a
/// micrometre. A lost or mis-signed spring moves a sphere by micrometres within a few steps.
#[test]
fn spatial_reordering_keeps_contact_histories() {
    let plain = pour(1, 0, 2000);
    let sorted = pour(1, 1, 2000);
    assert_eq!(plain.len(), sorted.len());
    let worst = plain
        .iter()
        .zip(&sorted)
        .map(|(a, b)| {
            assert_eq!(a.0, b.0);
            (a.1 - b.1).length()
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "positions differ by up to {worst} m");
    assert!(plain != sorted, "reordering changed nothing: was it done?");
}
