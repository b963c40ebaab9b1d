//! The wall stage's one-pass path for spheres near analytic walls only, against the general path
//! (kept touches, merges, sort) that it replaces there: the same bits (`compute_wall_forces`).
//! The switch `GENERAL_WALL_PATH` sends every sphere through the general path; it exists in
//! test builds only.

use std::sync::Mutex;
use std::sync::atomic::Ordering;

use glam::{DQuat, DVec3};

use super::{GENERAL_WALL_PATH, MAX_WALL_TOUCHES, Simulation, StepSettings};
use crate::contact::ContactModel;
use crate::ids::{MaterialId, ShapeId};
use crate::material::{Interaction, Material, PairTable};
use crate::resting::{ASLEEP, DEFAULT_AFTER, DEFAULT_SPEED, Resting};
use crate::shape::Shape;
use crate::walls::test_support::Lcg;
use crate::walls::{Cone, Cylinder, Disk, Plane, Side, WallGeometry, WallRotation};
use crate::world::{BodyState, Removal, Wall, World};

/// A world of 5 mm balls (material 0, EDEM's law with rolling friction) and steel walls
/// (material 1), with no body or wall yet.
fn balls() -> World {
    let ball = Material {
        name: "ball".into(),
        density: 1000.0,
        young_modulus: 1e7,
        poisson_ratio: 0.3,
    };
    let steel = Material {
        name: "steel".into(),
        density: 7800.0,
        young_modulus: 2e11,
        poisson_ratio: 0.3,
    };
    let contact = Interaction {
        restitution: 0.5,
        sliding_friction: 0.3,
        rolling_friction: 0.05,
    };
    let mut pairs = PairTable::new(2);
    let (p, w) = (MaterialId(0), MaterialId(1));
    pairs.set(p, p, &ball, &ball, &contact, false);
    pairs.set(p, w, &ball, &steel, &contact, false);
    pairs.set(w, w, &steel, &steel, &contact, false);
    let shapes = vec![Shape::sphere("ball", 5e-3)];
    World::new(
        vec![ball, steel],
        pairs,
        shapes,
        ContactModel::EDEM,
        DVec3::new(0.0, 0.0, -9.81),
    )
}

/// Balls of 5 mm (EDEM's law with rolling friction) in a box of analytic walls of every kind:
/// 20 coincident floors (so a ball on the floor has more touches than the MAX_WALL_TOUCHES told
/// apart), four side planes (one of them moving up), a cylinder, a cone taken away at 20 ms
/// and a turning disk.
fn boxed_balls() -> World {
    let mut world = balls();
    let w = MaterialId(1);
    let p = MaterialId(0);
    let mut wall = |name: String, g: WallGeometry| world.walls.push(Wall::new(name, w, g));
    let plane = |x: DVec3, n: DVec3| WallGeometry::Plane(Plane::new(x, n).unwrap());
    for k in 0..20 {
        wall(
            format!("floor{k}"),
            plane(DVec3::new(0.0, 0.0, 1e-6 * k as f64), DVec3::Z),
        );
    }
    for (k, n) in [DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y]
        .into_iter()
        .enumerate()
    {
        wall(format!("side{k}"), plane(-0.04 * n, n));
    }
    let cylinder = Cylinder::new(DVec3::ZERO, DVec3::Z, 0.035, 0.2, Side::Inner).unwrap();
    wall("cylinder".into(), WallGeometry::Cylinder(cylinder));
    let cone = Cone::new(
        DVec3::new(0.0, 0.0, 0.02),
        DVec3::Z,
        0.005,
        0.03,
        0.03,
        Side::Both,
    );
    wall("cone".into(), WallGeometry::Cone(cone.unwrap()));
    let disk = Disk::new(DVec3::new(0.0, 0.0, 0.01), DVec3::Z, 0.015).unwrap();
    wall("disk".into(), WallGeometry::Disk(disk));
    let n = world.walls.len();
    let turn = WallRotation::new(&world.walls[n - 1].geometry, DVec3::ZERO, DVec3::Z, 5.0);
    world.walls[n - 1].rotation = Some(turn.unwrap());
    world.walls[n - 2].removal = Some(Removal::AtTime(0.02));
    world.walls[20].velocity = DVec3::new(0.0, 0.0, 0.01);
    let mut rng = Lcg::new(7);
    for k in 0..12 * 6 * 6 {
        let (kx, ky, kz) = (k % 6, (k / 6) % 6, k / 36);
        let x = DVec3::new(kx as f64, ky as f64, kz as f64) * 0.011
            + DVec3::new(-0.0275, -0.0275, 0.0055);
        if world
            .walls
            .iter()
            .any(|w| w.geometry.touch(0, x, 5.2e-3).is_some())
        {
            continue;
        }
        let v = rng.point(DVec3::splat(-0.5), DVec3::splat(0.5));
        let state = BodyState {
            position: x,
            velocity: v,
            omega: v * 10.0,
            orientation: DQuat::IDENTITY,
        };
        world.add_body(ShapeId(0), p, state, None);
    }
    world
}

/// Three balls dropped onto 15 coincident floors, where they come to rest, and a plane moving
/// at 4 mm/s that reaches the first one after about 0.3 s and wakes it.
fn resting_balls() -> World {
    let mut world = balls();
    let plane = |x: DVec3, n: DVec3| WallGeometry::Plane(Plane::new(x, n).unwrap());
    for k in 0..15 {
        let floor = Wall::new(
            format!("floor{k}"),
            MaterialId(1),
            plane(DVec3::ZERO, DVec3::Z),
        );
        world.walls.push(floor);
    }
    let mut pusher = Wall::new(
        "pusher",
        MaterialId(1),
        plane(DVec3::new(-0.0062, 0.0, 0.0), DVec3::X),
    );
    pusher.velocity = DVec3::new(0.004, 0.0, 0.0);
    world.walls.push(pusher);
    for k in 0..3 {
        let state = BodyState {
            position: DVec3::new(0.02 * k as f64, 0.0, 0.0052),
            velocity: DVec3::ZERO,
            omega: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
        };
        world.add_body(ShapeId(0), MaterialId(0), state, None);
    }
    world
}

/// What a run did: its final state as bits (bodies, every wall contact, the walls' loads, the
/// largest overlap), the most wall contacts with a force that one sphere had in a step, the most
/// bodies at rest at once, and how many steps woke a body.
struct Outcome {
    bits: Vec<u64>,
    most_touches: usize,
    most_asleep: usize,
    wakes: usize,
    /// Touches dropped beyond the told-apart ones (`Simulation::dropped_wall_touches`).
    dropped: u64,
}

fn run(world: World, general: bool, resting: bool, steps: usize) -> Outcome {
    // The switch is global: one run at a time holds it, so each run takes one path throughout.
    static ONE_RUN: Mutex<()> = Mutex::new(());
    let _held = ONE_RUN.lock().unwrap_or_else(|e| e.into_inner());
    GENERAL_WALL_PATH.store(general, Ordering::Relaxed);
    let dt = 5e-6;
    let settings = StepSettings {
        time_step: dt,
        skin: 5e-4,
        max_overlap_fraction: 0.5,
        check_every: 100,
        sort_every: 1000,
        resting: resting.then(|| Resting::new(DEFAULT_SPEED, DEFAULT_AFTER, None, dt)),
    };
    let mut sim = Simulation::new(world, settings);
    let (mut most, mut most_asleep, mut wakes, mut asleep) = (0, 0, 0, 0);
    for _ in 0..steps {
        sim.step().unwrap();
        let now = sim
            .world
            .bodies
            .rest
            .iter()
            .filter(|&&r| r == ASLEEP)
            .count();
        wakes += usize::from(now < asleep);
        asleep = now;
        most_asleep = most_asleep.max(now);
        let nl = &sim.neighbors;
        for k in nl.wall_offsets.windows(2) {
            let group = &nl.walls[k[0] as usize..k[1] as usize];
            most = most.max(group.iter().filter(|c| c.force != DVec3::ZERO).count());
        }
    }
    GENERAL_WALL_PATH.store(false, Ordering::Relaxed);
    let mut bits = Vec::new();
    let mut put = |v: DVec3| bits.extend(v.to_array().map(f64::to_bits));
    let b = &sim.world.bodies;
    b.position
        .iter()
        .chain(&b.velocity)
        .chain(&b.omega)
        .for_each(|&v| put(v));
    for c in &sim.neighbors.walls {
        [c.force, c.torque, c.history.tangential]
            .into_iter()
            .for_each(&mut put);
    }
    sim.wall_forces.iter().for_each(|&v| put(v));
    bits.push(sim.max_overlap_fraction.to_bits());
    bits.push(sim.dropped_wall_touches);
    Outcome {
        dropped: sim.dropped_wall_touches,
        bits,
        most_touches: most,
        most_asleep,
        wakes,
    }
}

/// The number of words in which two runs' bits differ.
fn differ(a: &Outcome, b: &Outcome) -> usize {
    assert_eq!(a.bits.len(), b.bits.len());
    a.bits.iter().zip(&b.bits).filter(|(x, y)| x != y).count()
}

#[test]
fn the_one_pass_path_gives_the_general_paths_bits() {
    for resting in [false, true] {
        let one_pass = run(boxed_balls(), false, resting, 6000);
        let general = run(boxed_balls(), true, resting, 6000);
        let d = differ(&one_pass, &general);
        assert_eq!(d, 0, "resting {resting}: {d} words differ");
        // The balls on the floor touched more walls than are told apart, and the touches
        // beyond them were counted (the same count on both paths: it is among the bits).
        assert_eq!(one_pass.most_touches, MAX_WALL_TOUCHES, "resting {resting}");
        assert!(one_pass.dropped > 0, "resting {resting}");
    }
}

#[test]
fn the_one_pass_path_gives_the_general_paths_bits_at_rest() {
    let one_pass = run(resting_balls(), false, true, 100_000);
    let general = run(resting_balls(), true, true, 100_000);
    let d = differ(&one_pass, &general);
    assert_eq!(d, 0, "{d} words differ");
    // All three came to rest on the floors, and the moving plane woke one.
    assert_eq!(one_pass.most_asleep, 3);
    // Fifteen floors are fewer than the touches told apart: none was dropped.
    assert_eq!(one_pass.dropped, 0);
    assert!(one_pass.wakes >= 1);
}
