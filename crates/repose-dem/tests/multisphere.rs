//! Tier-2 validation: single rigid multisphere bodies (the paper's pellets are chains of
//! overlapping 6 mm spheres). References: torque-free rigid-body motion (conservation of L and E);
//! statics (contact forces balance the weight); Coulomb sliding on an incline
//! (a = g(sinθ − μcosθ)); restitution of a flat landing.

mod common;
use common::*;
use repose_dem::body::PelletChain;
use repose_dem::contact::damping::{clamped_restitution, damping_ratio_for_restitution};
use repose_dem::contact::{ContactModel, Rolling};
use repose_dem::glam::{DQuat, DVec3};
use repose_dem::ids::{MaterialId, ShapeId};
use repose_dem::shape::Shape;
use repose_dem::world::{BodyState, ContactMass, World};

const PELLET: (f64, f64, f64) = (1227.0, 73.33e6, 0.3);

fn pellet_world(shape: Shape, e_pw: f64, mu_pw: f64, gravity: DVec3, mass: ContactMass) -> World {
    let (rho, e, nu) = PELLET;
    let mut w = world(
        material("pellet", rho, e, nu),
        material("steel", 7900.0, 1.93e11, 0.3),
        interaction(0.62, 0.49, 0.0),
        interaction(e_pw, mu_pw, 0.0),
        &[],
        ContactModel {
            rolling: Rolling::None,
            ..ContactModel::default()
        },
        gravity,
    );
    w.shapes.push(shape);
    w.contact_mass = mass;
    w
}

fn add_body(w: &mut World, x: DVec3, v: DVec3, omega: DVec3, q: DQuat) {
    w.add_body(
        ShapeId(0),
        MaterialId(0),
        BodyState {
            position: x,
            velocity: v,
            omega,
            orientation: q,
        },
        None,
    );
}

fn four_sphere_pellet() -> Shape {
    let chain = PelletChain::with_length(4, 6e-3, 15.5e-3).unwrap();
    Shape::from_spheres("pellet4", &chain.sphere_centres()).unwrap()
}

/// A torque-free asymmetric clump (three spheres in an L) spun near its major axis through the
/// full stepper: |L| is conserved to rounding and the kinetic energy to 1e-6 over 1e5 steps.
#[test]
fn torque_free_clump_conserves_momentum_and_energy() {
    let spheres = [
        (DVec3::ZERO, 3e-3),
        (DVec3::new(4e-3, 0.0, 0.0), 3e-3),
        (DVec3::new(0.0, 5e-3, 0.0), 2.5e-3),
    ];
    let shape = Shape::from_spheres("ell", &spheres).unwrap();
    let i = shape.inertia_per_density;
    assert!(i.x < i.y && i.y < i.z, "three distinct moments {i:?}");
    let mut w = pellet_world(shape, 0.5, 0.2, DVec3::ZERO, ContactMass::Body);
    // Major axis of the principal frame, seen in the world with identity user orientation.
    let major = w.shapes[0].user_frame * DVec3::Z;
    let omega = major * 50.0 + DVec3::new(1.0, -0.5, 0.3);
    add_body(&mut w, DVec3::ZERO, DVec3::ZERO, omega, DQuat::IDENTITY);
    let mut sim = simulation(w, 1e-5, 1e-4);
    let (l0, e0) = (
        sim.world.bodies.angular_momentum[0],
        sim.world.kinetic_energy(),
    );
    for _ in 0..100_000 {
        sim.step().unwrap();
    }
    let (l1, e1) = (
        sim.world.bodies.angular_momentum[0],
        sim.world.kinetic_energy(),
    );
    assert!((l1 - l0).length() <= 1e-12 * l0.length(), "L {l0} -> {l1}");
    assert!(rel(e1, e0) < 1e-6, "E {e0} -> {e1}");
}

/// A pellet lying on a steel plate comes to rest with its contact forces summing to its weight.
#[test]
fn pellet_on_plate_carries_its_weight() {
    let g = DVec3::new(0.0, 0.0, -9.81);
    let mut w = pellet_world(four_sphere_pellet(), 0.5, 0.2, g, ContactMass::Body);
    // The chain's long axis along x: the principal frame is rotated back to the user frame.
    let q = DQuat::IDENTITY;
    add_body(
        &mut w,
        DVec3::new(0.0, 0.0, 3.02e-3),
        DVec3::ZERO,
        DVec3::ZERO,
        q,
    );
    add_wall(&mut w, "plate", plane_geometry(DVec3::ZERO, DVec3::Z));
    let mut sim = simulation(w, 1e-5, 3e-4);
    while sim.world.time < 0.3 {
        sim.step().unwrap();
    }
    let weight = sim.world.bodies.mass[0] * 9.81;
    let f = sim.wall_forces[0];
    assert!(
        rel(-f.z, weight) < 1e-3,
        "wall load {} vs weight {weight}",
        -f.z
    );
    assert!(sim.world.bodies.velocity[0].length() < 1e-5);
    // All four spheres carry load: the pellet lies flat.
    let touching = sim
        .neighbors
        .walls
        .iter()
        .filter(|c| c.force != DVec3::ZERO)
        .count();
    assert_eq!(touching, 4);
}

/// A pellet lying along the slope of an incline (gravity tilted by θ) with μ = 0.3: it stays for
/// tanθ < μ and slides with a = g(sinθ − μcosθ) for tanθ > μ, within 2 %.
#[test]
fn pellet_on_incline_sticks_or_slides() {
    for (theta_deg, slides) in [(10.0f64, false), (25.0, true), (35.0, true)] {
        let th = theta_deg.to_radians();
        let g = DVec3::new(9.81 * th.sin(), 0.0, -9.81 * th.cos());
        let mut w = pellet_world(four_sphere_pellet(), 0.5, 0.3, g, ContactMass::Body);
        add_body(
            &mut w,
            DVec3::new(0.0, 0.0, 2.999e-3),
            DVec3::ZERO,
            DVec3::ZERO,
            DQuat::IDENTITY,
        );
        add_wall(&mut w, "incline", plane_geometry(DVec3::ZERO, DVec3::Z));
        let mut sim = simulation(w, 1e-5, 3e-4);
        // Let the normal contact settle, then measure over 0.2 s.
        while sim.world.time < 0.05 {
            sim.step().unwrap();
        }
        let (x0, v0, t0) = (
            sim.world.bodies.position[0].x,
            sim.world.bodies.velocity[0].x,
            sim.world.time,
        );
        while sim.world.time < 0.25 {
            sim.step().unwrap();
        }
        let b = &sim.world.bodies;
        let t = sim.world.time - t0;
        if slides {
            let a = 2.0 * (b.position[0].x - x0 - v0 * t) / (t * t);
            let expected = 9.81 * (th.sin() - 0.3 * th.cos());
            assert!(
                rel(a, expected) < 0.02,
                "θ {theta_deg}: a {a} vs {expected}"
            );
        } else {
            assert!(
                (b.position[0].x - x0).abs() < 1e-6,
                "θ {theta_deg}: crept {}",
                b.position[0].x - x0
            );
        }
    }
}

/// A pellet dropped flat lands on its four spheres at once. With each sphere's volume share of
/// the mass in m* the landing rebounds with the particle–wall restitution (within 1 %). With the
/// whole body's mass in every contact (LIGGGHTS' convention) four dashpots act in parallel on one
/// mass: the damping ratio is 2ζ, and the rebound is the Hertz restitution of damping ratio 2ζ.
#[test]
fn pellet_dropped_flat_rebounds_with_restitution() {
    let e = 0.5;
    for mass in [ContactMass::SphereShare, ContactMass::Body] {
        let mut w = pellet_world(four_sphere_pellet(), e, 0.2, DVec3::ZERO, mass);
        add_body(
            &mut w,
            DVec3::new(0.0, 0.0, 3.01e-3),
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::ZERO,
            DQuat::IDENTITY,
        );
        add_wall(&mut w, "plate", plane_geometry(DVec3::ZERO, DVec3::Z));
        let mut sim = simulation(w, 2e-6, 3e-4);
        while sim.world.time < 0.01 {
            sim.step().unwrap();
        }
        let rebound = sim.world.bodies.velocity[0].z;
        let expected = match mass {
            ContactMass::SphereShare => e,
            ContactMass::Body => clamped_restitution(2.0 * damping_ratio_for_restitution(e, false)),
        };
        assert!(
            rel(rebound, expected) < 0.01,
            "{mass:?}: rebound {rebound} vs {expected}"
        );
        assert!(
            sim.world.bodies.omega[0].length() < 1e-6,
            "no spin from a flat landing"
        );
    }
}

/// 600 four-sphere pellets on a plate, thrown with random velocities and spins into each other,
/// for 600 steps on `threads` threads with neighbour skin `skin` [m] and a spatial sort every
/// `sort_every` steps; returns (position, orientation, angular momentum) per body in id order,
/// and the number of neighbour builds.
fn pellet_heap(threads: usize, skin: f64, sort_every: u64) -> (Vec<(DVec3, DQuat, DVec3)>, u64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let g = DVec3::new(0.0, 0.0, -9.81);
        let mut w = pellet_world(four_sphere_pellet(), 0.5, 0.3, g, ContactMass::Body);
        let mut rng = Lcg(7);
        // 10 × 10 × 6 sites 17 mm apart (a pellet is 15.5 mm long): no overlap at the start.
        for k in 0..600 {
            let (x, y, z) = ((k % 10) as f64, ((k / 10) % 10) as f64, (k / 100) as f64);
            let at = DVec3::new(x * 17e-3, y * 17e-3, 9e-3 + z * 17e-3);
            let mut r = || 2.0 * rng.next() - 1.0;
            let v = DVec3::new(r(), r(), r()) * 0.5;
            let omega = DVec3::new(r(), r(), r()) * 50.0;
            let q = DQuat::from_axis_angle(DVec3::new(r(), r(), r()).normalize(), 3.0 * r());
            add_body(&mut w, at, v, omega, q);
        }
        add_wall(&mut w, "plate", plane_geometry(DVec3::ZERO, DVec3::Z));
        let mut sim = simulation(w, 1e-5, skin);
        sim.settings.sort_every = sort_every;
        for _ in 0..600 {
            sim.step().unwrap();
        }
        let b = &sim.world.bodies;
        let mut out: Vec<_> = (0..b.len())
            .map(|k| {
                (
                    b.id[k],
                    (b.position[k], b.orientation[k], b.angular_momentum[k]),
                )
            })
            .collect();
        out.sort_by_key(|e| e.0);
        (out.into_iter().map(|e| e.1).collect(), sim.neighbors.builds)
    })
}

/// The per-body stages (the rotations four pellets at a time, the per-body sums) run in one
/// task per thread for a run this small (crate::stepper's task size): 600 pellets on 1, 2 and
/// 3 threads give the same bits (the thread count changes no result).
#[test]
fn a_pellet_heap_gives_the_same_bits_on_any_thread_count() {
    let one = pellet_heap(1, 3e-4, 1000).0;
    for threads in [2, 3] {
        assert!(
            one == pellet_heap(threads, 3e-4, 1000).0,
            "results differ between 1 and {threads} threads"
        );
    }
}

/// The spatial sort runs at fixed steps (multiples of `sort_every`), so the skin decides only
/// when the other rebuilds fall, and the force sums see the same touching pairs in the same
/// order: three skins, rebuilding at different steps and different numbers of times, with a
/// sort every 100 steps, give the same bits (docs/performance.md, "Design of the hot
/// loop").
#[test]
fn the_skin_changes_when_lists_are_rebuilt_not_the_results() {
    let (reference, builds) = pellet_heap(1, 3e-4, 100);
    for skin in [1.5e-4, 1.2e-3] {
        let (other, other_builds) = pellet_heap(1, skin, 100);
        assert_ne!(
            builds, other_builds,
            "skin {skin} m rebuilt as often as 3e-4 m"
        );
        assert!(
            reference == other,
            "results differ between skins 3e-4 m and {skin} m"
        );
    }
}
