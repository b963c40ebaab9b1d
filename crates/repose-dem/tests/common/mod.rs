//! Small builders shared by the validation tests (no case files: the engine is tested alone).
#![allow(dead_code)]

use repose_dem::contact::{ContactModel, Rolling};
use repose_dem::glam::{DQuat, DVec3};
use repose_dem::ids::{MaterialId, ShapeId};
use repose_dem::material::{Interaction, Material, PairTable};
use repose_dem::shape::Shape;
use repose_dem::stepper::{Simulation, StepSettings};
use repose_dem::walls::{Plane, WallGeometry};
use repose_dem::world::{BodyState, Wall, World};

pub fn material(name: &str, density: f64, e: f64, nu: f64) -> Material {
    Material {
        name: name.into(),
        density,
        young_modulus: e,
        poisson_ratio: nu,
    }
}

/// A world with one particle material (id 0) and one wall material (id 1).
pub fn world(
    particle: Material,
    wall: Material,
    pp: Interaction,
    pw: Interaction,
    radii: &[f64],
    model: ContactModel,
    gravity: DVec3,
) -> World {
    let mut pairs = PairTable::new(2);
    let allow_pull = model.attractive_damping;
    pairs.set(
        MaterialId(0),
        MaterialId(0),
        &particle,
        &particle,
        &pp,
        allow_pull,
    );
    pairs.set(
        MaterialId(0),
        MaterialId(1),
        &particle,
        &wall,
        &pw,
        allow_pull,
    );
    pairs.set(MaterialId(1), MaterialId(1), &wall, &wall, &pw, allow_pull);
    let shapes = radii
        .iter()
        .enumerate()
        .map(|(k, &r)| Shape::sphere(format!("ball{k}"), r))
        .collect();
    World::new(vec![particle, wall], pairs, shapes, model, gravity)
}

pub fn interaction(e: f64, mu: f64, mu_r: f64) -> Interaction {
    Interaction {
        restitution: e,
        sliding_friction: mu,
        rolling_friction: mu_r,
    }
}

pub fn add_sphere(w: &mut World, shape: u32, x: DVec3, v: DVec3, omega: DVec3) -> usize {
    w.add_body(
        ShapeId(shape),
        MaterialId(0),
        BodyState {
            position: x,
            velocity: v,
            omega,
            orientation: DQuat::IDENTITY,
        },
        None,
    )
    .0 as usize
}

pub fn plane_geometry(point: DVec3, normal: DVec3) -> WallGeometry {
    WallGeometry::Plane(Plane::new(point, normal).expect("valid plane"))
}

pub fn add_wall(w: &mut World, name: &str, geometry: WallGeometry) {
    w.walls.push(Wall::new(name, MaterialId(1), geometry));
}

pub fn simulation(world: World, dt: f64, skin: f64) -> Simulation {
    Simulation::new(
        world,
        StepSettings {
            time_step: dt,
            skin,
            max_overlap_fraction: 0.5,
            check_every: 100,
            sort_every: 1000,
            resting: None,
        },
    )
}

/// Relative error |a/b − 1|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// A deterministic pseudo-random sequence (64-bit LCG, Knuth MMIX constants) for test set-ups.
pub struct Lcg(pub u64);
impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Balls of 5 mm radius (1000 kg/m³, 10 MPa, restitution 0.5, sliding friction `mu` with each
/// other and with steel) without rolling friction, and no body yet: add them with [`add_ball`].
pub fn ball_world(gravity: DVec3, mu: f64) -> World {
    world(
        material("ball", 1000.0, 1e7, 0.3),
        material("steel", 7800.0, 2e11, 0.3),
        interaction(0.5, mu, 0.0),
        interaction(0.5, mu, 0.0),
        &[5e-3],
        ContactModel {
            rolling: Rolling::None,
            ..ContactModel::default()
        },
        gravity,
    )
}

/// A ball of [`ball_world`] at rest with its centre at height `z` [m] above the origin.
pub fn add_ball(w: &mut World, z: f64) -> usize {
    add_sphere(w, 0, DVec3::new(0.0, 0.0, z), DVec3::ZERO, DVec3::ZERO)
}
