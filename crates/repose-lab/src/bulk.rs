//! Loose bulk density of a bed of particles poured into a box: the mass of the particles over the
//! volume up to their free surface, as the container method of EN ISO 17828 measures it (fill,
//! strike level, weigh) — here the surface is not struck but averaged.
//!
//! The free surface is sampled on a square grid of columns over the box floor: in each column the
//! highest sphere top; the bed height is the mean over the columns. `ρ_b = M / (A·h)` with M the
//! mass of every body whose centre lies in the box, A the floor area.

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
    }
}
