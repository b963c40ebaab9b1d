//! Synthetic piles of known angle, to test the measurements against.
//!
//! # What the generator builds
//!
//! A cone of angle θ0 and base radius R on a plate (origin at the plate centre on its surface,
//! `z` up), made of spheres of one radius a, arranged so that the **tops of the surface spheres lie
//! on the cone**
//!
//! ```text
//! L(r) = (R − max(r, r_t)) · tan θ0        (height of a surface sphere's top [m])
//! ```
//!
//! where r is the horizontal distance of the sphere centre from the axis and r_t the radius of the
//! flat top (0 for a sharp cone; a truncated cone has a plateau at height (R − r_t) tan θ0). Every
//! angle method measures sphere tops or the outline of the spheres, never the cone itself, so
//! putting the tops on the cone is what makes θ0 the right answer: the upper envelope of spheres
//! whose tops lie on a line is a line of the same slope (raised by a(1/cos θ0 − 1) where the
//! envelope is taken across the spheres' sides), and the apex sphere's top is the cone's apex.
//!
//! - **Surface layer.** A hexagonal lattice in plan view (spacing 2.2 a, randomly rotated and
//!   offset, each site jittered by up to ±0.1 a), kept within r ≤ R − a; each site's sphere is
//!   lifted to centre height `max(L(r) − a, a)` and then moved vertically by a uniform random
//!   offset in [−noise, +noise], without going below the plate (centre ≥ a). A sharp cone gets one
//!   more sphere exactly on the axis, its top at the apex R tan θ0 (plus noise).
//! - **Toe.** Where the cone is lower than one sphere diameter (L(r) < 2a, the outer
//!   2a / tan θ0 of the radius) a real pile cannot follow it: the surface spheres there rest on
//!   the plate (centre height a, top 2a) and carry no noise. The measurements must cope with this
//!   toe, as they must with a real pile's.
//! - **Interior.** Layers 2a apart (centre heights a, 3a, 5a, …), each its own rotated, offset,
//!   jittered hexagonal lattice, holding the sites whose centre is at least 2a below the surface
//!   layer's (so no interior sphere reaches the surface). The interior only feeds the sphere count,
//!   the footprint (the lowest layer) and the pictures.
//!
//! It is a geometric test object, not a mechanically stable packing: spheres may overlap a little
//! (lattice jitter, noise, and where an interior layer meets the sloping surface layer), and every
//! sphere is its own body.

use glam::DVec3;
use thiserror::Error;

use crate::pile::{Pile, PileError, PlateBase};

/// Parameters of a synthetic cone (or truncated cone) of spheres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticCone {
    /// Cone angle θ0, between the flank and the plate [deg]
    pub angle_deg: f64,
    /// Base radius R, where the cone of sphere tops meets the plate surface [m]
    pub base_radius: f64,
    /// Radius a of every sphere [m]
    pub sphere_radius: f64,
    /// Half-width of the uniform vertical noise on the surface spheres [m]
    pub noise: f64,
    /// Radius r_t of the flat top; 0 for a sharp cone [m]
    pub top_radius: f64,
    /// Seed of the random stream (lattice rotations, offsets, jitter and noise)
    pub seed: u64,
}

/// Why a synthetic cone cannot be generated.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SyntheticError {
    /// A parameter is out of range.
    #[error("synthetic cone: {what} = {value} is out of range; {hint}")]
    Parameter {
        what: &'static str,
        value: f64,
        hint: &'static str,
    },
}

/// Spheres of a synthetic pile in world coordinates, ready for [`Pile::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticPile {
    /// Sphere centres [m]
    pub centres: Vec<DVec3>,
    /// Sphere radii [m]
    pub radii: Vec<f64>,
    /// Body id of each sphere (each sphere is its own body)
    pub body_ids: Vec<u32>,
    /// The plate: centred at the origin, up `+z`, radius R
    pub plate: PlateBase,
}

impl SyntheticPile {
    /// The pile on its plate, as the measurements take it.
    pub fn pile(&self) -> Result<Pile, PileError> {
        Pile::new(&self.centres, &self.radii, &self.body_ids, self.plate)
    }

    /// The same spheres on a plate of another radius [m] (a plate wider than the cone leaves the
    /// footprint inside the plate).
    pub fn pile_on_plate(&self, plate_radius: f64) -> Result<Pile, PileError> {
        let plate = PlateBase {
            radius: plate_radius,
            ..self.plate
        };
        Pile::new(&self.centres, &self.radii, &self.body_ids, plate)
    }
}

impl SyntheticCone {
    /// A sharp cone without noise, seed 0.
    pub fn cone(angle_deg: f64, base_radius: f64, sphere_radius: f64) -> SyntheticCone {
        SyntheticCone {
            angle_deg,
            base_radius,
            sphere_radius,
            noise: 0.0,
            top_radius: 0.0,
            seed: 0,
        }
    }

    /// The same cone with vertical surface noise of half-width `noise` [m].
    pub fn with_noise(self, noise: f64) -> SyntheticCone {
        SyntheticCone { noise, ..self }
    }

    /// The same cone with another seed.
    pub fn with_seed(self, seed: u64) -> SyntheticCone {
        SyntheticCone { seed, ..self }
    }

    /// The same cone cut flat at radius `top_radius` [m].
    pub fn truncated_at(self, top_radius: f64) -> SyntheticCone {
        SyntheticCone { top_radius, ..self }
    }

    /// Height of the cone of sphere tops at the axis, R tan θ0 [m] (above the flat top, for a
    /// truncated cone).
    pub fn apex_height(&self) -> f64 {
        self.base_radius * self.angle_deg.to_radians().tan()
    }

    /// Height of the highest sphere tops without noise: the apex, or the flat top
    /// (R − r_t) tan θ0 [m].
    pub fn top_height(&self) -> f64 {
        (self.base_radius - self.top_radius) * self.angle_deg.to_radians().tan()
    }

    /// Height L(r) of a surface sphere's top whose centre is at horizontal distance `r` [m]
    /// (before the toe's lower limit of 2a and before noise).
    pub fn surface_top(&self, r: f64) -> f64 {
        (self.base_radius - r.max(self.top_radius)) * self.angle_deg.to_radians().tan()
    }

    fn validate(&self) -> Result<(), SyntheticError> {
        let bad = |what, value, hint| Err(SyntheticError::Parameter { what, value, hint });
        if !(self.angle_deg > 0.0 && self.angle_deg < 80.0) {
            return bad("angle_deg", self.angle_deg, "use 0 < θ0 < 80°");
        }
        if !(self.sphere_radius > 0.0 && self.sphere_radius.is_finite()) {
            return bad("sphere_radius", self.sphere_radius, "use a positive radius");
        }
        if !(self.base_radius >= 4.0 * self.sphere_radius && self.base_radius.is_finite()) {
            return bad(
                "base_radius",
                self.base_radius,
                "use a base radius of at least four sphere radii",
            );
        }
        if !(self.noise >= 0.0 && self.noise <= self.sphere_radius) {
            return bad("noise", self.noise, "use 0 ≤ noise ≤ sphere radius");
        }
        if !(self.top_radius >= 0.0 && self.top_radius < self.base_radius) {
            return bad("top_radius", self.top_radius, "use 0 ≤ r_t < R");
        }
        Ok(())
    }

    /// Generates the spheres (see the module documentation for the construction).
    pub fn generate(&self) -> Result<SyntheticPile, SyntheticError> {
        self.validate()?;
        let a = self.sphere_radius;
        let reach = self.base_radius - a;
        let mut rng = SplitMix64::new(self.seed);
        let mut centres = Vec::new();

        // Surface layer; the apex sphere first, for a sharp cone.
        let surface_centre = |r: f64| (self.surface_top(r) - a).max(a);
        if self.top_radius == 0.0 {
            let z = surface_centre(0.0) + self.noise * rng.symmetric();
            centres.push(DVec3::new(0.0, 0.0, z.max(a)));
        }
        for (x, y) in hexagonal_sites(&mut rng, reach, 2.2 * a, 0.1 * a) {
            let r = x.hypot(y);
            if self.top_radius == 0.0 && r < 2.0 * a {
                continue; // the apex sphere holds the axis
            }
            let base = surface_centre(r);
            let z = if base > a {
                (base + self.noise * rng.symmetric()).max(a)
            } else {
                a
            };
            centres.push(DVec3::new(x, y, z));
        }

        // Interior layers, one sphere diameter apart, each under the surface layer by ≥ 2a.
        let mut layer_z = a;
        while layer_z + 2.0 * a <= surface_centre(0.0) {
            for (x, y) in hexagonal_sites(&mut rng, reach, 2.2 * a, 0.1 * a) {
                if layer_z + 2.0 * a <= surface_centre(x.hypot(y)) {
                    centres.push(DVec3::new(x, y, layer_z));
                }
            }
            layer_z += 2.0 * a;
        }

        let count = centres.len();
        Ok(SyntheticPile {
            centres,
            radii: vec![a; count],
            body_ids: (0..count as u32).collect(),
            plate: PlateBase::horizontal(DVec3::ZERO, self.base_radius),
        })
    }
}

/// Sites of a hexagonal lattice of spacing `spacing` [m], rotated by a random angle and offset by
/// a random vector, each jittered by up to ±`jitter` [m] per axis, within a disc of radius
/// `reach` [m].
fn hexagonal_sites(rng: &mut SplitMix64, reach: f64, spacing: f64, jitter: f64) -> Vec<(f64, f64)> {
    let rotation = rng.unit() * std::f64::consts::TAU;
    let (sin, cos) = rotation.sin_cos();
    let offset = (rng.unit() * spacing, rng.unit() * spacing);
    let row = spacing * 3f64.sqrt() / 2.0;
    let extent = reach + 2.0 * spacing;
    let rows = (extent / row).ceil() as i64;
    let columns = (extent / spacing).ceil() as i64;
    let mut sites = Vec::new();
    for j in -rows..=rows {
        let shift = if j.rem_euclid(2) == 1 {
            spacing / 2.0
        } else {
            0.0
        };
        for i in -columns..=columns {
            let u = i as f64 * spacing + shift + offset.0;
            let v = j as f64 * row + offset.1;
            let x = cos * u - sin * v + jitter * rng.symmetric();
            let y = sin * u + cos * v + jitter * rng.symmetric();
            if x.hypot(y) <= reach {
                sites.push((x, y));
            }
        }
    }
    sites
}

/// SplitMix64 (Steele, Lea & Flood 2014): a small, seeded, reproducible stream, enough for test
/// geometry.
#[derive(Debug, Clone)]
struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [−1, 1).
    fn symmetric(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn surface_tops_lie_on_the_cone_without_noise() {
        let cone = SyntheticCone::cone(30.0, 0.1, 0.003);
        let pile = cone.generate().unwrap();
        let a = cone.sphere_radius;
        let tan = 30f64.to_radians().tan();
        // No sphere top rises above the cone (or above one layer at the toe).
        for c in &pile.centres {
            let r = c.x.hypot(c.y);
            let limit = ((cone.base_radius - r) * tan).max(2.0 * a);
            assert!(
                c.z + a <= limit + 1e-12,
                "top {} above {limit} at r {r}",
                c.z + a
            );
            assert!(c.z >= a - 1e-12);
            assert!(r <= cone.base_radius - a + 1e-12);
        }
        // The apex sphere's top is the apex.
        assert!((pile.centres[0].z + a - cone.apex_height()).abs() < 1e-12);
    }

    #[test]
    fn is_reproducible_and_seed_dependent() {
        let cone = SyntheticCone::cone(25.0, 0.1, 0.003).with_noise(0.001);
        assert_eq!(cone.generate().unwrap(), cone.generate().unwrap());
        assert_ne!(
            cone.generate().unwrap(),
            cone.with_seed(7).generate().unwrap()
        );
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(SyntheticCone::cone(0.0, 0.1, 0.003).generate().is_err());
        assert!(SyntheticCone::cone(30.0, 0.005, 0.003).generate().is_err());
        assert!(
            SyntheticCone::cone(30.0, 0.1, 0.003)
                .with_noise(0.01)
                .generate()
                .is_err()
        );
        assert!(
            SyntheticCone::cone(30.0, 0.1, 0.003)
                .truncated_at(0.2)
                .generate()
                .is_err()
        );
    }

    #[test]
    fn truncated_cone_has_a_flat_top() {
        let cone = SyntheticCone::cone(30.0, 0.1, 0.003).truncated_at(0.03);
        let pile = cone.generate().unwrap();
        let highest = pile.centres.iter().map(|c| c.z + 0.003).fold(0.0, f64::max);
        assert!((highest - cone.top_height()).abs() < 1e-12);
    }
}
