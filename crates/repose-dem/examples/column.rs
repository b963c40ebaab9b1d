//! Profiling driver for the dense-column benchmark without the case crate:
//! `cargo run --release -p repose-dem --example column -- PATH/column-10k.csv [steps]`.
use std::time::Instant;

use repose_dem::contact::ContactModel;
use repose_dem::glam::{DQuat, DVec3};
use repose_dem::ids::{MaterialId, ShapeId};
use repose_dem::material::{Interaction, Material, PairTable};
use repose_dem::shape::Shape;
use repose_dem::stepper::{Simulation, StepSettings};
use repose_dem::walls::{Cylinder, Plane, Side, WallGeometry};
use repose_dem::world::{BodyState, Wall, World};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("csv path");
    let steps: u64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(2000);
    let text = std::fs::read_to_string(path).unwrap();
    let pellet = Material {
        name: "pellet".into(),
        density: 1227.0,
        young_modulus: 73.33e6,
        poisson_ratio: 0.3,
    };
    let mut pairs = PairTable::new(2);
    let pp = Interaction {
        restitution: 0.62,
        sliding_friction: 0.49,
        rolling_friction: 0.02,
    };
    let pw = Interaction {
        restitution: 0.5,
        sliding_friction: 0.2,
        rolling_friction: 0.02,
    };
    pairs.set(MaterialId(0), MaterialId(0), &pellet, &pellet, &pp, false);
    pairs.set(MaterialId(0), MaterialId(1), &pellet, &pellet, &pw, false);
    pairs.set(MaterialId(1), MaterialId(1), &pellet, &pellet, &pw, false);
    let mut w = World::new(
        vec![pellet.clone(), pellet],
        pairs,
        vec![Shape::sphere("ball", 3e-3)],
        ContactModel::default(),
        DVec3::new(0.0, 0.0, -9.81),
    );
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap()).collect();
        w.add_body(
            ShapeId(0),
            MaterialId(0),
            BodyState {
                position: DVec3::new(v[0], v[1], v[2]),
                velocity: DVec3::new(v[3], v[4], v[5]),
                omega: DVec3::new(v[6], v[7], v[8]),
                orientation: DQuat::IDENTITY,
            },
            None,
        );
    }
    w.walls.push(Wall {
        name: "floor".into(),
        material: MaterialId(1),
        geometry: WallGeometry::Plane(Plane::new(DVec3::ZERO, DVec3::Z).unwrap()),
        velocity: DVec3::ZERO,
        displacement: DVec3::ZERO,
        removal: None,
        active: true,
        removed_at: None,
    });
    w.walls.push(Wall {
        name: "column".into(),
        material: MaterialId(1),
        geometry: WallGeometry::Cylinder(
            Cylinder::new(DVec3::ZERO, DVec3::Z, 0.06, 0.5, Side::Inner).unwrap(),
        ),
        velocity: DVec3::ZERO,
        displacement: DVec3::ZERO,
        removal: None,
        active: true,
        removed_at: None,
    });
    let n = w.spheres.len();
    let mut sim = Simulation::new(
        w,
        StepSettings {
            time_step: 1e-5,
            skin: std::env::var("SKIN")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(6e-4),
            max_overlap_fraction: 0.2,
            check_every: 100,
        },
    );
    let threads: usize = std::env::var("THREADS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let dt = pool.install(|| {
        sim.step().unwrap();
        let t0 = Instant::now();
        for _ in 0..steps {
            sim.step().unwrap();
        }
        t0.elapsed().as_secs_f64()
    });
    let contacts = sim
        .neighbors
        .pairs
        .iter()
        .filter(|c| c.force != DVec3::ZERO)
        .count();
    println!(
        "{n} spheres, {steps} steps in {dt:.2} s: {:.3e} sphere-steps/s; {} candidate pairs, {contacts} touching; {} builds; threads {}",
        n as f64 * steps as f64 / dt,
        sim.neighbors.pairs.len(),
        sim.neighbors.builds,
        threads
    );
    println!(
        "memory per sphere: spheres {} B, bodies {} B, neighbour lists {} B (pairs {} of capacity {} x {} B)",
        sim.world.spheres.memory_bytes() / n,
        sim.world.bodies.memory_bytes() / n,
        sim.neighbors.memory_bytes() / n,
        sim.neighbors.pairs.len(),
        sim.neighbors.pairs.capacity(),
        std::mem::size_of::<repose_dem::neighbors::PairContact>()
    );
    for (name, t) in sim.stage_times.entries() {
        println!("  {name:16} {:6.1} %  {:.3} s", 100.0 * t / dt, t);
    }
}
