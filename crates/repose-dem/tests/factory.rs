//! Contract checks of particle factories and sinks: reproducible, overlap-free insertion of
//! pellet chains, the number mix and orientation statistics, all-at-once insertion into a region
//! too small for it, rate insertion that falls behind, and sinks that delete bodies while the
//! survivors keep their contacts.

mod common;
use std::time::Instant;

use common::*;
use repose_dem::body::{PelletChain, principal_frame, union_of_spheres};
use repose_dem::contact::ContactModel;
use repose_dem::factory::{Factory, FactoryError, FactorySpec, Insertion, ShapeChoice};
use repose_dem::glam::{DQuat, DVec3};
use repose_dem::ids::{MaterialId, ShapeId};
use repose_dem::region::Region;
use repose_dem::shape::Shape;
use repose_dem::sink::{Sink, SinkRule};
use repose_dem::walls::{Cylinder, Disk, Side, WallGeometry};
use repose_dem::world::{BodyState, World};

/// Diameter of the paper's pellet spheres [m].
const D: f64 = 6e-3;

/// A chain of `spheres` spheres of 6 mm, `length` [m] tip to tip, through the mass-properties
/// code (union volume, principal frame).
fn chain_shape(name: &str, spheres: usize, length: f64) -> Shape {
    let chain = PelletChain::with_length(spheres, D, length).expect("reachable length");
    let centres = chain.sphere_centres();
    let props = union_of_spheres(&centres).expect("mass properties");
    let frame = principal_frame(&props.inertia);
    Shape::from_mass_properties(
        name,
        &centres,
        props.volume,
        props.centre,
        frame.rotation,
        frame.moments,
    )
}

/// Soft pellet-like material (E = 10 MPa, ρ = 1000 kg/m³) with friction; shapes: spheres of
/// `radii`, then the chains given.
fn pellet_world(radii: &[f64], chains: Vec<Shape>, gravity: DVec3) -> World {
    let m = material("pellet", 1000.0, 1e7, 0.3);
    let mut w = world(
        m.clone(),
        m,
        interaction(0.3, 0.5, 0.05),
        interaction(0.3, 0.5, 0.05),
        radii,
        ContactModel::default(),
        gravity,
    );
    w.shapes.extend(chains);
    w
}

fn choice(shape: u32, fraction: f64) -> ShapeChoice {
    ShapeChoice {
        shape: ShapeId(shape),
        material: MaterialId(0),
        fraction,
        mass_override: None,
    }
}

/// The paper's insertion cylinder: radius 90 mm, height `height` [m], axis +z from the origin.
fn cylinder(height: f64) -> Region {
    Region::Cylinder {
        base_centre: DVec3::ZERO,
        axis: DVec3::Z,
        radius: 0.09,
        length: height,
    }
}

/// Component spheres of body b: (centre [m], radius [m]).
fn spheres_of(w: &World, b: usize) -> impl Iterator<Item = (DVec3, f64)> + '_ {
    let first = w.bodies.first_sphere[b] as usize;
    let n = w.bodies.sphere_count[b] as usize;
    (first..first + n).map(|k| (w.spheres.position[k], w.spheres.radius[k]))
}

/// Largest overlap (sum of radii − distance) between spheres of different bodies, brute force,
/// over the pairs with at least one sphere of a body in `bodies` [m]; negative when apart.
fn worst_overlap(w: &World, bodies: std::ops::Range<usize>) -> f64 {
    let s = &w.spheres;
    let mut worst = f64::NEG_INFINITY;
    for b in bodies {
        for (c, r) in spheres_of(w, b) {
            for j in 0..s.len() {
                if s.body[j] as usize == b {
                    continue;
                }
                worst = worst.max(r + s.radius[j] - (c - s.position[j]).length());
            }
        }
    }
    worst
}

fn all_at_once(region: Region, shapes: Vec<ShapeChoice>, count: usize, seed: u64) -> FactorySpec {
    let mut spec = FactorySpec::new(region, shapes, count, Insertion::AllAtOnce { at: 0.0 });
    spec.seed = seed;
    spec
}

/// Same seed: bitwise the same bodies; another seed: other bodies.
#[test]
fn same_seed_same_bodies() {
    let run = |seed: u64| {
        let mut w = pellet_world(&[], vec![chain_shape("four", 4, 0.018)], DVec3::ZERO);
        let mut f = Factory::new(all_at_once(cylinder(0.1), vec![choice(0, 1.0)], 300, seed))
            .expect("valid spec");
        f.prepare(&w).expect("fits");
        assert_eq!(f.insert_due(&mut w), 300);
        (w.bodies.position.clone(), w.bodies.orientation.clone())
    };
    let (a, qa) = run(7);
    let (b, qb) = run(7);
    let (c, qc) = run(8);
    assert_eq!(a, b);
    assert_eq!(qa, qb);
    assert!(a.iter().zip(&c).all(|(x, y)| x != y));
    assert!(qa.iter().zip(&qc).all(|(x, y)| x != y));
}

/// 2000 four-sphere chains (18 mm) into a 90 mm × 300 mm cylinder that already holds 40 large
/// balls and is cut by a container wall of radius 85 mm: every component sphere lies inside the
/// region, clear of every other body's spheres and of the wall, and it takes well under a second.
#[test]
fn two_thousand_pellets_without_overlap() {
    let mut w = pellet_world(&[0.01], vec![chain_shape("four", 4, 0.018)], DVec3::ZERO);
    add_wall(
        &mut w,
        "container",
        WallGeometry::Cylinder(
            Cylinder::new(
                DVec3::new(0.0, 0.0, -0.1),
                DVec3::Z,
                0.085,
                0.6,
                Side::Inner,
            )
            .expect("valid cylinder"),
        ),
    );
    for k in 0..40 {
        let a = k as f64 * 0.7;
        let x = DVec3::new(0.05 * a.cos(), 0.05 * a.sin(), 0.01 + 0.007 * k as f64);
        add_sphere(&mut w, 0, x, DVec3::ZERO, DVec3::ZERO);
    }
    let region = cylinder(0.3);
    let mut f = Factory::new(all_at_once(region, vec![choice(1, 1.0)], 2000, 1)).unwrap();
    let start = Instant::now();
    f.prepare(&w).expect("room for 2000 pellets");
    assert_eq!(f.insert_due(&mut w), 2000);
    let elapsed = start.elapsed().as_secs_f64();
    println!("2000 pellets inserted in {elapsed:.3} s");
    assert!(elapsed < 5.0, "insertion took {elapsed} s");
    assert_eq!(w.bodies.len(), 2040);
    let wall = &w.walls[0];
    for b in 40..2040 {
        for (c, r) in spheres_of(&w, b) {
            assert!(
                region.contains_sphere(c, r - 1e-12),
                "body {b} leaves the region"
            );
            assert!(
                wall.geometry.touch(0, c, r).is_none(),
                "body {b} hits the wall"
            );
        }
    }
    let worst = worst_overlap(&w, 40..2040);
    assert!(worst <= 1e-12, "overlap of {worst} m");
    let r = f.report();
    assert_eq!((r.inserted, r.pending, r.late), (2000, 0, 0));
}

/// 10,000 spheres of three shapes at 0.2/0.3/0.5 by number: each count within 4σ of its
/// binomial mean; the body x-axes have mean 0 and mean square 1/3 (4σ).
#[test]
fn number_mix_and_orientations() {
    let mut w = pellet_world(&[1e-3, 1.5e-3, 2e-3], vec![], DVec3::ZERO);
    let region = Region::Box {
        min: DVec3::ZERO,
        max: DVec3::splat(0.3),
    };
    let fractions = [0.2, 0.3, 0.5];
    let shapes = (0..3).map(|k| choice(k, fractions[k as usize])).collect();
    let n = 10_000;
    let mut f = Factory::new(all_at_once(region, shapes, n, 3)).unwrap();
    f.prepare(&w).unwrap();
    assert_eq!(f.insert_due(&mut w), n);
    let mut counts = [0usize; 3];
    for &s in &w.bodies.shape {
        counts[s as usize] += 1;
    }
    for (k, p) in fractions.iter().enumerate() {
        let sigma = (n as f64 * p * (1.0 - p)).sqrt();
        let dev = counts[k] as f64 - p * n as f64;
        assert!(dev.abs() < 4.0 * sigma, "shape {k}: {} of {n}", counts[k]);
    }
    let axes: Vec<DVec3> = w.bodies.orientation.iter().map(|q| *q * DVec3::X).collect();
    let mean = axes.iter().copied().sum::<DVec3>() / n as f64;
    let square = axes.iter().map(|a| *a * *a).sum::<DVec3>() / n as f64;
    let sigma_mean = (1.0 / 3.0 / n as f64).sqrt();
    let sigma_square = (4.0 / 45.0 / n as f64).sqrt();
    assert!(mean.abs().max_element() < 4.0 * sigma_mean, "{mean:?}");
    assert!(
        (square - DVec3::splat(1.0 / 3.0)).abs().max_element() < 4.0 * sigma_square,
        "{square:?}"
    );
}

/// The paper's case at once: 2000 pellets do not fit in the 90 mm × 20 mm cylinder. The error
/// says how many fitted (a random packing: well above nothing, below 64 % by volume) and
/// suggests a larger region or rate insertion; `add_factory` refuses the factory.
#[test]
fn all_at_once_into_a_small_region_is_refused() {
    let shape = chain_shape("four", 4, 0.018);
    let volume = shape.volume;
    let w = pellet_world(&[], vec![shape], DVec3::new(0.0, 0.0, -9.81));
    let region = cylinder(0.02);
    let f = Factory::new(all_at_once(region, vec![choice(0, 1.0)], 2000, 5)).unwrap();
    let mut sim = simulation(w, 2e-5, 1e-3);
    let err = sim.add_factory(f).unwrap_err();
    let FactoryError::RegionTooSmall {
        requested, fitted, ..
    } = err
    else {
        panic!("expected RegionTooSmall, got {err}");
    };
    let packing = fitted as f64 * volume / region.volume();
    println!("{fitted} pellets fitted, packing fraction {packing:.3}");
    assert_eq!(requested, 2000);
    assert!(fitted > 100 && fitted < 2000, "fitted {fitted}");
    assert!(packing > 0.05 && packing < 0.64, "packing {packing}");
    let text = err.to_string();
    assert!(
        text.contains(&format!("holds only {fitted} of the 2000")),
        "{text}"
    );
    assert!(text.contains("larger") && text.contains("rate"), "{text}");
    assert!(sim.factories.is_empty());
    sim.step().unwrap();
    assert_eq!(sim.world.bodies.len(), 0);
}

/// Rate insertion into a region that holds a few spheres at a time, under gravity, onto a floor:
/// every sphere is eventually inserted, some late (the report says so), the run stays stable and
/// no sphere overlaps another when it arrives (beyond what one step of approach allows).
#[test]
fn rate_insertion_falls_behind_and_catches_up() {
    let r = 3e-3;
    let mut w = pellet_world(&[r], vec![], DVec3::new(0.0, 0.0, -9.81));
    add_wall(&mut w, "floor", plane_geometry(DVec3::ZERO, DVec3::Z));
    let region = Region::Box {
        min: DVec3::new(-0.012, -0.012, 0.05),
        max: DVec3::new(0.012, 0.012, 0.058),
    };
    let count = 60;
    let mut spec = FactorySpec::new(
        region,
        vec![choice(0, 1.0)],
        count,
        Insertion::Rate {
            per_second: 2000.0,
            start: 0.0,
        },
    );
    spec.velocity = DVec3::new(0.0, 0.0, -0.5);
    let dt = 2e-5;
    let mut sim = simulation(w, dt, 0.3 * r);
    sim.add_factory(Factory::new(spec).unwrap()).unwrap();
    let mut worst_arrival = f64::NEG_INFINITY;
    for _ in 0..40_000 {
        let before = sim.world.bodies.len();
        sim.step().expect("stable");
        let after = sim.world.bodies.len();
        if after > before {
            worst_arrival = worst_arrival.max(worst_overlap(&sim.world, before..after));
        }
        if sim.factories[0].is_done() && sim.world.time > 0.3 {
            break;
        }
    }
    let report = sim.factories[0].report();
    println!("{report}");
    assert_eq!(report.inserted, count, "{report}");
    assert_eq!(report.pending, 0);
    assert!(report.late > 0, "{report}");
    assert!(report.max_delay > 0.0);
    let text = report.lateness().expect("fell behind");
    assert!(text.starts_with("insertion fell behind the rate"), "{text}");
    assert!(
        text.contains("inserted late") && text.contains("the last at t ="),
        "{text}"
    );
    // A step of approach at up to ~2 m/s closes 40 µm at most.
    assert!(
        worst_arrival < 2.0 * 2.0 * dt,
        "arrival overlap {worst_arrival} m"
    );
    assert!(
        sim.max_overlap_fraction < 0.1,
        "{}",
        sim.max_overlap_fraction
    );
}

/// Three balls fall past a small floor while a three-sphere chain rests on it under gravity tilted
/// by 10° (friction 0.5 holds it through the tangential springs of its floor contacts). A sink
/// below z = −20 mm deletes and counts the balls; the chain, whose sphere indices shift down by
/// three, keeps its floor contacts and their springs and does not move; the run goes on.
#[test]
fn sink_deletes_fallen_bodies_and_survivors_keep_their_contacts() {
    let r = 3e-3;
    let tilt = 10f64.to_radians();
    let g = 9.81 * DVec3::new(-tilt.sin(), 0.0, -tilt.cos());
    let mut w = pellet_world(&[r], vec![chain_shape("three", 3, 0.015)], g);
    add_wall(
        &mut w,
        "floor",
        WallGeometry::Disk(Disk::new(DVec3::ZERO, DVec3::Z, 0.05).unwrap()),
    );
    for k in 0..3 {
        let x = DVec3::new(0.3, 0.0, 0.3 + 0.02 * k as f64);
        add_sphere(&mut w, 0, x, DVec3::ZERO, DVec3::ZERO);
    }
    let ball_mass = w.bodies.mass[0];
    w.add_body(
        ShapeId(1),
        MaterialId(0),
        BodyState {
            position: DVec3::new(0.0, 0.0, r),
            velocity: DVec3::ZERO,
            omega: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
        },
        None,
    );
    let chain_uids: Vec<u32> = {
        let first = w.bodies.first_sphere[3] as usize;
        w.spheres.uid[first..first + 3].to_vec()
    };
    let mut sim = simulation(w, 2e-5, 0.3 * r);
    sim.sinks.push(Sink::below_height(-0.02).unwrap());
    // Settle for 0.2 s; the balls are still falling.
    for _ in 0..10_000 {
        sim.step().unwrap();
    }
    assert_eq!(sim.world.bodies.len(), 4);
    // Floor springs of the chain, keyed by stable sphere id.
    let springs = |sim: &repose_dem::stepper::Simulation| -> Vec<(u32, DVec3)> {
        let s = &sim.world.spheres;
        let mut v: Vec<(u32, DVec3)> = sim
            .neighbors
            .walls
            .iter()
            .filter(|c| c.force != DVec3::ZERO)
            .map(|c| (s.uid[c.sphere as usize], c.history.tangential))
            .collect();
        v.sort_by_key(|e| e.0);
        v
    };
    let before = springs(&sim);
    // The chain is body id 3; the stepper may have reordered the bodies in memory.
    let chain = sim.world.bodies.id.iter().position(|&id| id == 3).unwrap();
    let resting_at = sim.world.bodies.position[chain];
    assert!(
        sim.world.bodies.velocity[chain].length() < 1e-4,
        "chain not at rest"
    );
    assert_eq!(
        before.iter().map(|e| e.0).collect::<Vec<_>>(),
        chain_uids,
        "the chain rests on all three spheres"
    );
    assert!(before.iter().all(|e| e.1.length() > 0.0));
    let builds = sim.neighbors.builds;
    let mut removed_at = None;
    for _ in 0..10_000 {
        sim.step().unwrap();
        if removed_at.is_none() && sim.world.bodies.len() == 1 {
            removed_at = Some(sim.world.step);
        }
        if let Some(at) = removed_at
            && sim.world.step > at + 100
        {
            break;
        }
    }
    assert!(removed_at.is_some(), "the balls were not deleted");
    let report = sim.sinks[0].report();
    assert_eq!(report.deleted, 3);
    assert!((report.deleted_mass - 3.0 * ball_mass).abs() < 1e-12 * ball_mass);
    assert!(sim.neighbors.builds > builds);
    // The chain's spheres moved down the store; their contacts and springs followed them.
    assert_eq!(sim.world.spheres.uid, chain_uids);
    let after = springs(&sim);
    assert_eq!(after.len(), 3);
    for ((u0, xi0), (u1, xi1)) in before.iter().zip(&after) {
        assert_eq!(u0, u1);
        assert!(
            (*xi1 - *xi0).length() < 0.05 * xi0.length(),
            "sphere {u0}: spring {xi0:?} became {xi1:?}"
        );
    }
    let moved = (sim.world.bodies.position[0] - resting_at).length();
    assert!(moved < 1e-6, "the chain moved {moved} m");
    for _ in 0..2000 {
        sim.step().unwrap();
    }
    assert_eq!(sim.world.bodies.len(), 1);
}

/// A sphere sliding to rest on a small floor, with and without a factory that drops balls far
/// away at 500 /s and a sink that deletes them: the sphere's trajectory and its floor spring are
/// bitwise the same. Insertion overlaps nothing and the deleted balls touch nothing, so the
/// stepper keeps the forces it has and only rebuilds the neighbour list.
#[test]
fn free_insertion_and_deletion_leave_other_bodies_untouched() {
    let r = 3e-3;
    let run = |with_traffic: bool| {
        let mut w = pellet_world(&[r], vec![], DVec3::new(0.0, 0.0, -9.81));
        add_wall(
            &mut w,
            "floor",
            WallGeometry::Disk(Disk::new(DVec3::ZERO, DVec3::Z, 0.02).unwrap()),
        );
        let x = DVec3::new(0.0, 0.0, r - 2e-6);
        add_sphere(&mut w, 0, x, DVec3::new(0.05, 0.0, 0.0), DVec3::ZERO);
        let mut sim = simulation(w, 2e-5, 0.3 * r);
        if with_traffic {
            let region = Region::Box {
                min: DVec3::new(0.3, -0.02, 0.0),
                max: DVec3::new(0.34, 0.02, 0.01),
            };
            let spec = FactorySpec::new(
                region,
                vec![choice(0, 1.0)],
                1000,
                Insertion::Rate {
                    per_second: 500.0,
                    start: 0.0,
                },
            );
            sim.add_factory(Factory::new(spec).unwrap()).unwrap();
            sim.sinks.push(Sink::below_height(-0.01).unwrap());
        }
        for _ in 0..5000 {
            sim.step().unwrap();
        }
        let spring = sim
            .neighbors
            .walls
            .iter()
            .find(|c| c.sphere == 0)
            .map(|c| c.history.tangential);
        let deleted = sim.sinks.first().map_or(0, |s| s.report().deleted);
        (
            sim.world.bodies.position[0],
            sim.world.bodies.velocity[0],
            sim.world.bodies.omega[0],
            spring,
            deleted,
        )
    };
    let (x0, v0, w0, xi0, _) = run(false);
    let (x1, v1, w1, xi1, deleted) = run(true);
    assert!(deleted > 10, "only {deleted} balls deleted");
    assert!(xi0.is_some_and(|xi| xi != DVec3::ZERO));
    assert_eq!((x0, v0, w0, xi0), (x1, v1, w1, xi1));
}

/// A sink that deletes a body pressed against another (no gravity): from the same step on, the
/// survivor feels no force from it (its velocity stays as it was), and the run goes on.
#[test]
fn deleting_a_touching_body_releases_its_partner() {
    let r = 3e-3;
    let mut w = pellet_world(&[r], vec![], DVec3::ZERO);
    add_sphere(&mut w, 0, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    let partner = DVec3::new(2.0 * r - 1e-5, 0.0, 0.0);
    add_sphere(&mut w, 0, partner, DVec3::ZERO, DVec3::ZERO);
    let mut sim = simulation(w, 2e-5, 0.3 * r);
    sim.settings.check_every = 1;
    for _ in 0..3 {
        sim.step().unwrap();
    }
    assert!(
        sim.world.bodies.force[1].x > 0.0,
        "the spheres do not press"
    );
    sim.sinks.push(
        Sink::new(SinkRule::Inside(Region::Box {
            min: DVec3::splat(-r),
            max: DVec3::splat(r),
        }))
        .unwrap(),
    );
    let v = sim.world.bodies.velocity[1];
    sim.step().unwrap();
    assert_eq!(sim.world.bodies.len(), 1);
    assert_eq!(sim.sinks[0].report().deleted, 1);
    assert_eq!(sim.world.bodies.velocity[0], v);
    assert_eq!(sim.world.bodies.force[0], DVec3::ZERO);
    for _ in 0..100 {
        sim.step().unwrap();
    }
}

/// Fixed bug: after [`Simulation::bodies_changed`] the stepper recomputed the forces at the same
/// state with the full time step, so every change advanced each sticking contact's tangential
/// spring by one extra `v_t·dt`. A sphere pressed onto a floor and moving slowly (sticking):
/// flagging a change before one step moves its spring by under a tenth of one step's increment
/// (only through the full- rather than half-step velocities of the recomputed forces).
#[test]
fn recomputing_forces_after_a_change_does_not_advance_contact_history() {
    let r = 3e-3;
    let run = |flag_at: Option<usize>| {
        let mut w = pellet_world(&[r], vec![], DVec3::new(0.0, 0.0, -9.81));
        add_wall(&mut w, "floor", plane_geometry(DVec3::ZERO, DVec3::Z));
        // About the static overlap (2 µm), sliding at 1 mm/s.
        let x = DVec3::new(0.0, 0.0, r - 2e-6);
        add_sphere(&mut w, 0, x, DVec3::new(1e-3, 0.0, 0.0), DVec3::ZERO);
        let mut sim = simulation(w, 2e-5, 0.3 * r);
        let mut springs = Vec::new();
        for k in 0..10 {
            if flag_at == Some(k) {
                sim.bodies_changed();
            }
            sim.step().unwrap();
            let c = &sim.neighbors.walls[0];
            assert!(c.force != DVec3::ZERO, "the sphere left the floor");
            springs.push(c.history.tangential);
        }
        springs
    };
    let steady = run(None);
    let flagged = run(Some(9));
    let increment = (steady[9] - steady[8]).length();
    assert!(increment > 0.0);
    let shift = (flagged[9] - steady[9]).length();
    assert!(
        shift < 0.1 * increment,
        "the spring moved {shift} m, one step's increment is {increment} m"
    );
}
