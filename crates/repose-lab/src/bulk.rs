//! Loose bulk density of a bed of particles poured into a container, two ways:
//!
//! - [`bulk_density`], in a box, the surface averaged: the free surface is sampled on a square
//!   grid of columns over the box floor: in each column the highest sphere top; the bed height is
//!   the mean over the columns. `ρ_b = M / (A·h)` with M the mass of every body whose centre lies
//!   in the box, A the floor area.
//! - [`struck_off`], in a cylindrical measuring container filled above its rim and struck off
//!   level with it, as the container method of ISO 17828:2015 (solid biofuels, bulk density)
//!   does: `ρ_b = M / V` with V = π R² H the container's volume and M the mass of the bodies
//!   that stay in it. The scantling drawn across the rim is modelled as removing every body whose
//!   centre of mass is above the rim (or outside the container): a body cut by the rim plane
//!   stays when more than about half of it is below. No settling after the strike is modelled.
//!   The shocks of the standard (the filled container dropped from 150 mm onto a board, three
//!   times) are [`Shock`].

use repose_dem::glam::DVec3;
use repose_dem::world::World;

/// The result of a bulk-density measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct BulkDensity {
    /// Loose bulk density [kg/m³].
    pub density: f64,
    /// Mean height of the free surface above the floor [m].
    pub bed_height: f64,
    /// Standard deviation of the column heights [m].
    pub surface_roughness: f64,
    /// Mass of the particles in the box [kg].
    pub mass: f64,
    /// Particles in the box.
    pub bodies: usize,
    /// Columns sampled.
    pub columns: usize,
}

/// Errors of the measurement.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BulkError {
    #[error("the box is empty: no particle centre lies inside it")]
    Empty,
    #[error("the box has no floor area: min {min:?}, max {max:?}")]
    Degenerate { min: [f64; 2], max: [f64; 2] },
    #[error(
        "{empty} of {columns} surface columns hold no particle: the bed does not cover the floor, so its surface height is undefined; fill more or use a smaller box"
    )]
    Uncovered { empty: usize, columns: usize },
}

/// A cylindrical measuring container: its axis the z axis, its floor at `floor_z`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Container {
    /// Inner radius [m].
    pub radius: f64,
    /// Height of the floor [m].
    pub floor_z: f64,
    /// Inner height, floor to rim [m].
    pub height: f64,
}

impl Container {
    /// Height of the rim [m].
    pub fn rim_z(&self) -> f64 {
        self.floor_z + self.height
    }

    /// Inner volume `π R² H` [m³].
    pub fn volume(&self) -> f64 {
        std::f64::consts::PI * self.radius * self.radius * self.height
    }

    /// Whether a point is inside the container, below the rim.
    fn holds(&self, p: DVec3) -> bool {
        p.x * p.x + p.y * p.y <= self.radius * self.radius
            && p.z >= self.floor_z
            && p.z <= self.rim_z()
    }
}

/// The result of a struck-off measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct StruckOff {
    /// Bulk density: the mass that stays over the container's volume [kg/m³].
    pub density: f64,
    /// Solid fraction: the volume of the bodies that stay (mass over material density) over the
    /// container's volume [-].
    pub solid_fraction: f64,
    /// Mass that stays in the container [kg].
    pub mass: f64,
    /// Bodies that stay in the container.
    pub bodies: usize,
    /// Bodies struck off: centre above the rim (above the container or outside it).
    pub struck_off: usize,
    /// Volume of the container [m³].
    pub volume: f64,
    /// Lowest point of the free surface before the strike, above the floor: the lowest of the
    /// column tops ([`StruckOff::columns`] columns over the floor) [m].
    pub lowest_surface: f64,
    /// Surface columns sampled.
    pub columns: usize,
}

/// Errors of a struck-off measurement.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StruckOffError {
    #[error("the container is empty: no particle centre lies inside it")]
    Empty,
    #[error(
        "the container has no volume, or no surface column fits in it: radius {radius} m, height {height} m"
    )]
    Degenerate { radius: f64, height: f64 },
    #[error(
        "the bed does not reach the rim: its surface is {below:.1} mm below the rim at its lowest, so striking it off leaves the container part empty; pour more particles (count)"
    )]
    Underfilled { below: f64 },
}

/// Measures the struck-off bulk density of the bodies in `container` (see the module's
/// documentation). The bed must reach the rim everywhere: in each square column of edge about
/// `column` [m] that lies inside the container, the highest sphere top must be within the largest
/// sphere diameter of the rim (a surface of spheres is that rough); else the struck bed would not
/// fill the container and the measurement is refused.
///
/// # Errors
/// A container without volume, without particles, or not filled to its rim.
pub fn struck_off(
    world: &World,
    container: Container,
    column: f64,
) -> Result<StruckOff, StruckOffError> {
    let Container { radius, height, .. } = container;
    if !(radius > 0.0 && height > 0.0 && column > 0.0) {
        return Err(StruckOffError::Degenerate { radius, height });
    }
    let b = &world.bodies;
    let (mut mass, mut solid, mut bodies, mut struck_off) = (0.0, 0.0, 0, 0);
    for i in 0..b.len() {
        if container.holds(b.position[i]) {
            mass += b.mass[i];
            solid += b.mass[i] / world.materials[b.material[i] as usize].density;
            bodies += 1;
        } else {
            struck_off += 1;
        }
    }
    if bodies == 0 {
        return Err(StruckOffError::Empty);
    }
    // Columns: a square grid over the floor, those that lie wholly inside the circle (a column
    // cut by the wall may hold too little of the bed to have a top).
    let n = ((2.0 * radius / column).floor() as usize).max(1);
    let edge = 2.0 * radius / n as f64;
    let mut top = vec![f64::NEG_INFINITY; n * n];
    let s = &world.spheres;
    let mut largest: f64 = 0.0;
    for (p, r) in s.position.iter().zip(&s.radius) {
        largest = largest.max(*r);
        if p.x * p.x + p.y * p.y > radius * radius || p.z < container.floor_z {
            continue;
        }
        let i = (((p.x + radius) / edge) as usize).min(n - 1);
        let j = (((p.y + radius) / edge) as usize).min(n - 1);
        let t = &mut top[i + n * j];
        *t = t.max(p.z + r - container.floor_z);
    }
    // The corner of column k's square farthest from the axis, along one direction.
    let far = |k: usize| {
        let (lo, hi) = (k as f64 * edge - radius, (k + 1) as f64 * edge - radius);
        lo.abs().max(hi.abs())
    };
    let tops: Vec<f64> = (0..n * n)
        .filter(|k| far(k % n).hypot(far(k / n)) <= radius)
        .map(|k| top[k])
        .collect();
    if tops.is_empty() {
        return Err(StruckOffError::Degenerate { radius, height });
    }
    let lowest = tops.iter().copied().fold(f64::INFINITY, f64::min);
    if lowest + 2.0 * largest < height {
        return Err(StruckOffError::Underfilled {
            below: (height - lowest.max(0.0)) * 1e3,
        });
    }
    let volume = container.volume();
    Ok(StruckOff {
        density: mass / volume,
        solid_fraction: solid / volume,
        mass,
        bodies,
        struck_off,
        volume,
        lowest_surface: lowest,
        columns: tops.len(),
    })
}

/// One shock of the container method: the filled container dropped from `height` onto a rigid
/// board. Simulated in the container's frame, which is the lab frame shifted by the container's
/// motion (the equivalence of a uniformly accelerated frame and gravity): while the container
/// falls freely its content is weightless in its frame, so gravity is switched off for the
/// fall's duration `√(2h/g)`; at the impact the container stops dead (the board neither yields
/// nor bounces), so in its frame every body gets the velocity `√(2 g h)` along gravity, and
/// gravity is switched back on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shock {
    /// Drop height [m].
    pub height: f64,
}

impl Shock {
    /// Duration of the free fall for gravity of magnitude `g` [m/s²] [s].
    pub fn fall_time(&self, g: f64) -> f64 {
        (2.0 * self.height / g).sqrt()
    }

    /// Speed of the container at the impact [m/s].
    pub fn impact_speed(&self, g: f64) -> f64 {
        (2.0 * g * self.height).sqrt()
    }

    /// The impact: every body of `world` gets `impact_speed` along `gravity` (not zero) added to
    /// its velocity, and the world's gravity is set back to `gravity`.
    pub fn impact(&self, world: &mut World, gravity: DVec3) {
        let v = gravity.normalize_or_zero() * self.impact_speed(gravity.length());
        for u in &mut world.bodies.velocity {
            *u += v;
        }
        world.gravity = gravity;
    }
}

/// Measures the bulk density of the bodies in the box `min`..`max` (x and y), floor at `floor_z`,
/// sampling the surface in square columns of edge `column` [m].
pub fn bulk_density(
    world: &World,
    min: [f64; 2],
    max: [f64; 2],
    floor_z: f64,
    column: f64,
) -> Result<BulkDensity, BulkError> {
    let (wx, wy) = (max[0] - min[0], max[1] - min[1]);
    if !(wx > 0.0 && wy > 0.0 && column > 0.0) {
        return Err(BulkError::Degenerate { min, max });
    }
    let inside = |p: DVec3| {
        p.x >= min[0] && p.x <= max[0] && p.y >= min[1] && p.y <= max[1] && p.z >= floor_z
    };
    let b = &world.bodies;
    let (mut mass, mut bodies) = (0.0, 0);
    for (p, m) in b.position.iter().zip(&b.mass) {
        if inside(*p) {
            mass += m;
            bodies += 1;
        }
    }
    if bodies == 0 {
        return Err(BulkError::Empty);
    }
    let (nx, ny) = (
        ((wx / column).floor() as usize).max(1),
        ((wy / column).floor() as usize).max(1),
    );
    let mut top = vec![f64::NEG_INFINITY; nx * ny];
    let s = &world.spheres;
    for (p, r) in s.position.iter().zip(&s.radius) {
        if !inside(*p) {
            continue;
        }
        let i = (((p.x - min[0]) / wx * nx as f64) as usize).min(nx - 1);
        let j = (((p.y - min[1]) / wy * ny as f64) as usize).min(ny - 1);
        let t = &mut top[i + nx * j];
        *t = t.max(p.z + r - floor_z);
    }
    let empty = top.iter().filter(|t| !t.is_finite()).count();
    if empty > 0 {
        return Err(BulkError::Uncovered {
            empty,
            columns: top.len(),
        });
    }
    let h = top.iter().sum::<f64>() / top.len() as f64;
    let var = top.iter().map(|t| (t - h).powi(2)).sum::<f64>() / (top.len().max(2) - 1) as f64;
    Ok(BulkDensity {
        density: mass / (wx * wy * h),
        bed_height: h,
        surface_roughness: var.sqrt(),
        mass,
        bodies,
        columns: top.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use repose_dem::contact::ContactModel;
    use repose_dem::ids::{MaterialId, ShapeId};
    use repose_dem::material::{Material, PairTable};
    use repose_dem::shape::Shape;
    use repose_dem::world::BodyState;

    /// A simple cubic lattice of spheres of diameter d fills the box with a packing fraction of
    /// π/6; with the surface at the top of the last layer, ρ_b = ρ·π/6 exactly.
    #[test]
    fn simple_cubic_lattice_has_packing_fraction_pi_over_6() {
        let (r, rho) = (0.003, 1000.0);
        let material = Material {
            name: "m".into(),
            density: rho,
            young_modulus: 1e7,
            poisson_ratio: 0.3,
        };
        let mut w = World::new(
            vec![material],
            PairTable::new(1),
            vec![Shape::sphere("ball", r)],
            ContactModel::default(),
            DVec3::ZERO,
        );
        let n = 10;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let p = DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * 2.0 * r;
                    w.add_body(ShapeId(0), MaterialId(0), BodyState::at_rest(p), None);
                }
            }
        }
        let side = n as f64 * 2.0 * r;
        let m = bulk_density(&w, [0.0, 0.0], [side, side], 0.0, 4.0 * r).unwrap();
        assert!((m.bed_height - side).abs() < 1e-12);
        assert!(
            (m.density / (rho * std::f64::consts::PI / 6.0) - 1.0).abs() < 1e-9,
            "{}",
            m.density
        );
        assert_eq!(m.bodies, 1000);
        // A box the bed does not cover is refused.
        assert!(matches!(
            bulk_density(&w, [0.0, 0.0], [2.0 * side, side], 0.0, 4.0 * r),
            Err(BulkError::Uncovered { .. })
        ));
        // Struck off in a cylinder of radius 4.5 d about the lattice's axis, rim at 6 d: the
        // bodies kept are those whose centre is in it (counted here directly: six layers of the
        // lattice's middle); the bed, 10 d deep, reaches above the rim everywhere.
        let centre = DVec3::new(side / 2.0, side / 2.0, 0.0);
        for p in &mut w.bodies.position {
            *p -= centre;
        }
        for p in &mut w.spheres.position {
            *p -= centre;
        }
        let c = Container {
            radius: 9.0 * r,
            floor_z: 0.0,
            height: 12.0 * r,
        };
        let kept = w
            .bodies
            .position
            .iter()
            .filter(|p| p.x.hypot(p.y) <= 9.0 * r && p.z <= 12.0 * r)
            .count();
        let s = struck_off(&w, c, 4.0 * r).unwrap();
        assert_eq!(s.columns, 4);
        assert_eq!((s.bodies, s.struck_off), (kept, 1000 - kept));
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((s.density - kept as f64 * m / c.volume()).abs() < 1e-9 * s.density);
        assert!((s.solid_fraction - s.density / rho).abs() < 1e-12);
        // A rim above the bed is refused: 30 d high, the bed is 10 d deep.
        let tall = Container {
            height: 60.0 * r,
            ..c
        };
        assert!(matches!(
            struck_off(&w, tall, 4.0 * r),
            Err(StruckOffError::Underfilled { .. })
        ));
    }

    /// A shock in the container's frame: a ball at rest on the floor, the container dropped from
    /// h = 150 mm. The ball hits the stopped floor at √(2 g h) and rebounds with the pair's
    /// restitution e, so it rises to e² h (energy: ½ (e v)² = g h_max). The engine's rebound
    /// equals the input e within 1 % (repose-dem tests/impacts.rs, chung_ooi_3), so the apex is
    /// e² h within 2 %, plus the ball's rest overlap (micrometres).
    #[test]
    fn a_shock_bounces_a_resting_ball_to_e_squared_h() {
        use repose_dem::material::Interaction;
        use repose_dem::stepper::{Simulation, StepSettings};
        use repose_dem::walls::{Plane, WallGeometry};
        use repose_dem::world::Wall;
        let (r, e, g) = (0.005, 0.6, DVec3::new(0.0, 0.0, -9.81));
        let m = Material {
            name: "m".into(),
            density: 2500.0,
            young_modulus: 1e8,
            poisson_ratio: 0.3,
        };
        let mut pairs = PairTable::new(1);
        let i = Interaction {
            restitution: e,
            sliding_friction: 0.3,
            rolling_friction: 0.0,
        };
        pairs.set(MaterialId(0), MaterialId(0), &m, &m, &i, false);
        let mut w = World::new(
            vec![m],
            pairs,
            vec![Shape::sphere("ball", r)],
            ContactModel::default(),
            g,
        );
        let floor = Plane::new(DVec3::ZERO, DVec3::Z).unwrap();
        w.walls.push(Wall::new(
            "floor",
            MaterialId(0),
            WallGeometry::Plane(floor),
        ));
        w.add_body(
            ShapeId(0),
            MaterialId(0),
            BodyState::at_rest(DVec3::new(0.0, 0.0, r)),
            None,
        );
        let dt = 2e-6;
        let mut sim = Simulation::new(
            w,
            StepSettings {
                time_step: dt,
                skin: 0.001,
                max_overlap_fraction: 0.5,
                check_every: 100,
                sort_every: 1000,
                resting: None,
            },
        );
        // Settle on the floor.
        for _ in 0..20_000 {
            sim.step().unwrap();
        }
        let shock = Shock { height: 0.15 };
        let fall = shock.fall_time(9.81);
        assert!((fall - 0.174_874).abs() < 1e-5, "{fall}");
        sim.world.gravity = DVec3::ZERO;
        let t0 = sim.world.time;
        while sim.world.time - t0 < fall {
            sim.step().unwrap();
        }
        shock.impact(&mut sim.world, g);
        let mut apex: f64 = 0.0;
        for _ in 0..200_000 {
            sim.step().unwrap();
            apex = apex.max(sim.world.bodies.position[0].z - r);
        }
        let expected = e * e * 0.15;
        assert!(
            (apex / expected - 1.0).abs() < 0.02,
            "apex {apex} m, e² h {expected} m"
        );
    }
}
