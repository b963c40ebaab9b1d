//! The neighbour list against its definition: the candidate pairs are exactly the sphere pairs
//! (i < j) of different bodies whose surfaces are closer than the skin, sorted by (i, j), whatever
//! the grid does (cells enlarged when the spheres spread over a large box, polydisperse radii,
//! multisphere bodies whose own spheres overlap). Checked against an all-pairs search.

mod common;
use common::*;
use repose_dem::body::PelletChain;
use repose_dem::contact::ContactModel;
use repose_dem::glam::{DQuat, DVec3};
use repose_dem::ids::{MaterialId, ShapeId};
use repose_dem::neighbors::NeighborList;
use repose_dem::shape::Shape;
use repose_dem::world::{BodyState, World};

/// Spheres of radii 2–3 mm and pellets of 2–8 overlapping 6 mm spheres, packed at random in a
/// 60 mm box, plus `stray` bodies scattered over a box `spread` wide (a pellet that fell far
/// below the pile enlarges the grid's cells).
fn scattered_world(seed: u64, bodies: usize, stray: usize, spread: f64) -> World {
    let mut w = world(
        material("pellet", 1227.0, 7.333e7, 0.3),
        material("steel", 7900.0, 1.93e11, 0.3),
        interaction(0.62, 0.49, 0.02),
        interaction(0.5, 0.2, 0.02),
        &[3e-3, 2e-3, 2.6e-3],
        ContactModel::default(),
        DVec3::ZERO,
    );
    for k in 2..=8 {
        let chain = PelletChain::with_length(k, 6e-3, 6e-3 + 2.8e-3 * (k - 1) as f64).unwrap();
        w.shapes
            .push(Shape::from_spheres(format!("p{k}"), &chain.sphere_centres()).unwrap());
    }
    let shapes = w.shapes.len();
    let mut rng = Lcg(seed);
    for b in 0..bodies + stray {
        let size = if b < bodies { 0.06 } else { spread };
        let x = DVec3::new(rng.next(), rng.next(), rng.next()) * size;
        let q = DQuat::from_euler(
            repose_dem::glam::EulerRot::XYZ,
            6.3 * rng.next(),
            6.3 * rng.next(),
            6.3 * rng.next(),
        );
        let shape = ((rng.next() * shapes as f64) as u32).min(shapes as u32 - 1);
        w.add_body(
            ShapeId(shape),
            MaterialId(0),
            BodyState {
                position: x,
                velocity: DVec3::ZERO,
                omega: DVec3::ZERO,
                orientation: q,
            },
            None,
        );
    }
    w
}

fn all_pairs(w: &World, skin: f64) -> Vec<(u32, u32)> {
    let s = &w.spheres;
    let mut out = Vec::new();
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            let reach = s.radius[i] + s.radius[j] + skin;
            if s.body[i] != s.body[j]
                && (s.position[i] - s.position[j]).length_squared() < reach * reach
            {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

#[test]
fn candidate_pairs_are_the_all_pairs_search() {
    for (seed, bodies, stray, spread, skin) in [
        (1, 300, 0, 0.06, 0.6e-3),
        (2, 400, 5, 2.0, 0.6e-3),
        (3, 200, 40, 0.5, 1.5e-3),
    ] {
        let w = scattered_world(seed, bodies, stray, spread);
        let mut list = NeighborList::new(skin);
        list.rebuild(&w);
        let got: Vec<(u32, u32)> = list.pairs.iter().map(|p| (p.i, p.j)).collect();
        let want = all_pairs(&w, skin);
        assert!(
            want.len() > bodies,
            "seed {seed}: too few pairs ({}) to test much",
            want.len()
        );
        assert_eq!(got, want, "seed {seed}: {} spheres", w.spheres.len());
    }
}

/// The stepper tests each sphere's displacement as it moves it (`update_spheres`) instead of
/// calling `NeighborList::needs_rebuild` after: it must rebuild at exactly the steps where
/// `needs_rebuild` says so. 500 spheres moving at up to 0.4 m/s in every direction over a floor,
/// under gravity, no spatial sorts (which force builds of their own).
#[test]
fn the_stepper_rebuilds_where_needs_rebuild_says() {
    let mut w = world(
        material("glass", 2500.0, 1e8, 0.3),
        material("steel", 7900.0, 1.93e11, 0.3),
        interaction(0.6, 0.4, 0.0),
        interaction(0.6, 0.4, 0.0),
        &[3e-3],
        ContactModel::default(),
        DVec3::new(0.0, 0.0, -9.81),
    );
    let mut rng = Lcg(7);
    for k in 0..500 {
        let at = DVec3::new((k % 10) as f64, ((k / 10) % 10) as f64, (k / 100) as f64);
        let v = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * 0.8;
        add_sphere(&mut w, 0, at * 7e-3 + DVec3::splat(4e-3), v, DVec3::ZERO);
    }
    add_wall(&mut w, "floor", plane_geometry(DVec3::ZERO, DVec3::Z));
    let mut sim = simulation(w, 1e-5, 0.5e-3);
    sim.settings.sort_every = 0;
    sim.step().unwrap();
    let (mut built, mut kept) = (0, 0);
    for step in 0..3000 {
        let before = sim.neighbors.clone();
        sim.step().unwrap();
        let rebuilt = sim.neighbors.builds > before.builds;
        // Positions change only in the first half of a step: they are those the test saw.
        assert_eq!(
            rebuilt,
            before.needs_rebuild(&sim.world),
            "step {step}: rebuilt {rebuilt}"
        );
        if rebuilt {
            built += 1;
        } else {
            kept += 1;
        }
    }
    assert!(
        built >= 10 && kept >= 1000,
        "{built} builds, {kept} steps without"
    );
}
