//! Wall behaviour through the stepper: removal (the funnel's gate), prescribed motion, and the
//! no-double-force rule on meshes.

mod common;
use common::*;
use repose_dem::glam::DVec3;
use repose_dem::walls::{Disk, TriMesh, WallGeometry};
use repose_dem::world::{Removal, World};

fn one_ball(gravity: DVec3, mu: f64) -> World {
    let mut w = ball_world(gravity, mu);
    add_ball(&mut w, 5e-3);
    w
}

/// A gate removed at a set time: the ball rests on it until then and falls freely afterwards
/// (z drop ½g(t − t_r)², within 1 %).
#[test]
fn gate_removed_at_time_releases_the_ball() {
    let g = DVec3::new(0.0, 0.0, -9.81);
    let mut w = one_ball(g, 0.3);
    add_wall(
        &mut w,
        "gate",
        WallGeometry::Disk(Disk::new(DVec3::ZERO, DVec3::Z, 0.02).unwrap()),
    );
    w.walls[0].removal = Some(Removal::AtTime(0.1));
    let mut sim = simulation(w, 5e-6, 5e-4);
    while sim.world.time < 0.099 {
        sim.step().unwrap();
    }
    let z_rest = sim.world.bodies.position[0].z;
    assert!(sim.world.walls[0].active && (z_rest - 5e-3).abs() < 1e-4);
    while sim.world.time < 0.2 {
        sim.step().unwrap();
    }
    let removed = sim.world.walls[0].removed_at.expect("removed");
    assert!((removed - 0.1).abs() < 1e-3);
    let t = sim.world.time - removed;
    let drop = z_rest - sim.world.bodies.position[0].z;
    assert!(rel(drop, 0.5 * 9.81 * t * t) < 0.01, "drop {drop}");
}

/// A gate removed when the particles are at rest: the ball is dropped onto it, bounces, settles,
/// and only then is the gate taken away.
#[test]
fn gate_removed_when_at_rest() {
    let g = DVec3::new(0.0, 0.0, -9.81);
    let mut w = one_ball(g, 0.3);
    w.bodies.position[0].z = 0.02;
    add_wall(
        &mut w,
        "gate",
        WallGeometry::Disk(Disk::new(DVec3::ZERO, DVec3::Z, 0.02).unwrap()),
    );
    w.walls[0].removal = Some(Removal::AtRest {
        kinetic_energy_per_mass: 1e-6,
        after: 0.0,
    });
    let mut sim = simulation(w, 5e-6, 5e-4);
    let mut fastest_at_removal = None;
    while sim.world.time < 1.0 {
        sim.step().unwrap();
        if fastest_at_removal.is_none() && !sim.world.walls[0].active {
            fastest_at_removal = Some(sim.world.bodies.velocity[0].length());
        }
    }
    let removed = sim.world.walls[0].removed_at.expect("removed once at rest");
    // It fell 15 mm first (0.055 s) and bounced: removal comes clearly later, at rest.
    assert!(removed > 0.06, "removed at {removed}");
    assert!(fastest_at_removal.unwrap() < 2e-3);
}

/// A plane moving up at constant speed lifts a resting ball with it.
#[test]
fn moving_wall_carries_the_ball() {
    let g = DVec3::new(0.0, 0.0, -9.81);
    let mut w = one_ball(g, 0.3);
    add_wall(&mut w, "lift", plane_geometry(DVec3::ZERO, DVec3::Z));
    w.walls[0].velocity = DVec3::new(0.0, 0.0, 0.05);
    let mut sim = simulation(w, 5e-6, 5e-4);
    while sim.world.time < 0.2 {
        sim.step().unwrap();
    }
    let lifted = sim.world.bodies.position[0].z - 5e-3;
    assert!(rel(lifted, 0.05 * 0.2) < 0.02, "lifted {lifted}");
    assert!(rel(sim.world.bodies.velocity[0].z, 0.05) < 0.02);
}

/// A ball rolling across a flat floor made of triangles (shared edges and vertices everywhere)
/// feels exactly its weight at every step: one contact, never two, at the edges (no double force).
#[test]
fn ball_rolling_over_mesh_edges_feels_no_double_force() {
    let g = DVec3::new(0.0, 0.0, -9.81);
    let mut w = one_ball(g, 0.3);
    // A 10 × 10 grid of squares of 10 mm, two triangles each, centred on the origin.
    let n = 10;
    let mut vertices = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            vertices.push(DVec3::new(
                i as f64 * 0.01 - 0.05,
                j as f64 * 0.01 - 0.05,
                0.0,
            ));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = (j * (n + 1) + i) as u32;
            let (b, c, d) = (a + 1, a + (n + 1) as u32, a + (n + 2) as u32);
            triangles.push([a, b, d]);
            triangles.push([a, d, c]);
        }
    }
    add_wall(
        &mut w,
        "floor",
        WallGeometry::Mesh(TriMesh::new(vertices, triangles).unwrap()),
    );
    // Settle, then roll diagonally across edges and vertices.
    let m = w.bodies.mass[0];
    w.bodies.position[0] = DVec3::new(-0.03, -0.03, 5e-3 - 1.5e-6);
    let mut sim = simulation(w, 5e-6, 5e-4);
    while sim.world.time < 0.05 {
        sim.step().unwrap();
    }
    sim.world.bodies.velocity[0] = DVec3::new(0.3, 0.3, 0.0);
    let mut worst: f64 = 0.0;
    while sim.world.time < 0.25 {
        sim.step().unwrap();
        worst = worst.max((-sim.wall_forces[0].z / (m * 9.81) - 1.0).abs());
        let touching: Vec<_> = sim
            .neighbors
            .walls
            .iter()
            .filter(|c| c.force != DVec3::ZERO)
            .collect();
        if touching.len() > 1 {
            let x = sim.world.spheres.position[0];
            for c in &touching {
                let t = sim.world.walls[0].geometry.touch(c.feature, x, 5e-3);
                eprintln!("feature {} touch {:?}", c.feature, t);
            }
        }
        assert!(
            touching.len() <= 1,
            "{} contacts at t = {}",
            touching.len(),
            sim.world.time
        );
    }
    assert!(
        worst < 0.05,
        "load deviates from the weight by {:.1} %",
        100.0 * worst
    );
    assert!(sim.world.bodies.position[0].x > 0.0, "crossed the mesh");
}
