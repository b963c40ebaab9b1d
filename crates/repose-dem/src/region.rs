//! Regions of space: where factories insert particles and where sinks delete them.
//!
//! Two solids, a finite cylinder and an axis-aligned box. Each tells whether a point or a whole
//! sphere lies inside, samples points uniformly inside, and gives its volume and bounding box.

use std::f64::consts::{PI, TAU};

use glam::DVec3;
use rand::{Rng, RngExt};
use thiserror::Error;

/// A solid region of space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Region {
    /// A solid finite cylinder: the disc of `radius` around `base_centre`, normal to `axis`,
    /// swept `length` along `axis`.
    Cylinder {
        /// Centre of the base disc [m].
        base_centre: DVec3,
        /// Direction of the axis, from the base to the top; any non-zero length [-].
        axis: DVec3,
        /// Radius [m].
        radius: f64,
        /// Length along the axis [m].
        length: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Corner with the smallest coordinates [m].
        min: DVec3,
        /// Corner with the largest coordinates [m].
        max: DVec3,
    },
}

/// Why a region is not usable.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum RegionError {
    /// A point of the region has a NaN or infinite coordinate.
    #[error("the region's {what} must have finite coordinates, got [{}, {}, {}] m", .point.x, .point.y, .point.z)]
    NonFinitePoint {
        /// Which point ("base centre", "min corner", "max corner").
        what: &'static str,
        /// The point given [m].
        point: DVec3,
    },
    /// The cylinder axis is zero or not finite.
    #[error("the cylinder axis must be a non-zero, finite direction, got [{}, {}, {}]", .axis.x, .axis.y, .axis.z)]
    InvalidAxis {
        /// The axis given [-].
        axis: DVec3,
    },
    /// The cylinder radius or length is not a positive, finite number.
    #[error("the cylinder {what} must be a positive, finite number, got {value} m")]
    InvalidSize {
        /// "radius" or "length".
        what: &'static str,
        /// The value given [m].
        value: f64,
    },
    /// A box whose max corner is not above its min corner along every axis.
    #[error(
        "the box's max corner must exceed its min corner along x, y and z, got min [{}, {}, {}] m and max [{}, {}, {}] m",
        .min.x, .min.y, .min.z, .max.x, .max.y, .max.z
    )]
    EmptyBox {
        /// Min corner [m].
        min: DVec3,
        /// Max corner [m].
        max: DVec3,
    },
}

impl Region {
    /// Checks that the region is a proper solid (finite points, positive sizes, non-zero axis).
    ///
    /// # Errors
    /// A [`RegionError`] naming the bad field.
    pub fn validate(&self) -> Result<(), RegionError> {
        match *self {
            Region::Cylinder {
                base_centre,
                axis,
                radius,
                length,
            } => {
                if !base_centre.is_finite() {
                    return Err(RegionError::NonFinitePoint {
                        what: "base centre",
                        point: base_centre,
                    });
                }
                if !axis.is_finite() || axis.length_squared() == 0.0 {
                    return Err(RegionError::InvalidAxis { axis });
                }
                for (what, value) in [("radius", radius), ("length", length)] {
                    if !(value.is_finite() && value > 0.0) {
                        return Err(RegionError::InvalidSize { what, value });
                    }
                }
                Ok(())
            }
            Region::Box { min, max } => {
                for (what, point) in [("min corner", min), ("max corner", max)] {
                    if !point.is_finite() {
                        return Err(RegionError::NonFinitePoint { what, point });
                    }
                }
                if max.cmpgt(min).all() {
                    Ok(())
                } else {
                    Err(RegionError::EmptyBox { min, max })
                }
            }
        }
    }

    /// Whether the point `p` [m] lies inside or on the boundary.
    pub fn contains(&self, p: DVec3) -> bool {
        self.contains_sphere(p, 0.0)
    }

    /// Whether the whole sphere of `centre` [m] and `radius` [m] lies inside (touching the
    /// boundary from inside counts as inside).
    pub fn contains_sphere(&self, centre: DVec3, radius: f64) -> bool {
        match *self {
            Region::Cylinder {
                base_centre,
                axis,
                radius: cylinder_radius,
                length,
            } => {
                let a = axis.normalize_or_zero();
                let d = centre - base_centre;
                let t = d.dot(a);
                let room = cylinder_radius - radius;
                t >= radius && t <= length - radius && room >= 0.0 && {
                    let radial = d - t * a;
                    radial.length_squared() <= room * room
                }
            }
            Region::Box { min, max } => {
                (centre - radius).cmpge(min).all() && (centre + radius).cmple(max).all()
            }
        }
    }

    /// A point drawn uniformly inside [m]. For a cylinder: `r = R·sqrt(u₁)`, `φ = 2πu₂`,
    /// `t = L·u₃`, which is uniform in area and length.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> DVec3 {
        let u: [f64; 3] = [rng.random(), rng.random(), rng.random()];
        match *self {
            Region::Cylinder {
                base_centre,
                axis,
                radius,
                length,
            } => {
                let a = axis.normalize_or_zero();
                let (e1, e2) = a.any_orthonormal_pair();
                let r = radius * u[0].sqrt();
                let (s, c) = (TAU * u[1]).sin_cos();
                base_centre + a * (length * u[2]) + e1 * (r * c) + e2 * (r * s)
            }
            Region::Box { min, max } => min + (max - min) * DVec3::from_array(u),
        }
    }

    /// Volume [m³].
    pub fn volume(&self) -> f64 {
        match *self {
            Region::Cylinder { radius, length, .. } => PI * radius * radius * length,
            Region::Box { min, max } => (max - min).max(DVec3::ZERO).element_product(),
        }
    }

    /// Axis-aligned bounding box `(min, max)` [m]. For a cylinder, the base and top discs reach
    /// `R·sqrt(1 − a_k²)` along each world axis k.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        match *self {
            Region::Cylinder {
                base_centre,
                axis,
                radius,
                length,
            } => {
                let a = axis.normalize_or_zero();
                let top = base_centre + a * length;
                let reach = (DVec3::ONE - a * a).max(DVec3::ZERO).powf(0.5) * radius;
                (base_centre.min(top) - reach, base_centre.max(top) + reach)
            }
            Region::Box { min, max } => (min, max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_pcg::Pcg64;

    fn tilted_cylinder() -> Region {
        Region::Cylinder {
            base_centre: DVec3::new(0.1, -0.2, 0.3),
            axis: DVec3::new(1.0, 2.0, 2.0),
            radius: 0.05,
            length: 0.2,
        }
    }

    #[test]
    fn cylinder_contains_points_and_spheres() {
        let c = Region::Cylinder {
            base_centre: DVec3::ZERO,
            axis: DVec3::Z * 3.0,
            radius: 1.0,
            length: 2.0,
        };
        assert!(c.contains(DVec3::new(0.5, 0.5, 1.0)));
        assert!(c.contains(DVec3::new(1.0, 0.0, 0.0)));
        assert!(!c.contains(DVec3::new(0.8, 0.8, 1.0)));
        assert!(!c.contains(DVec3::new(0.0, 0.0, -1e-9)));
        assert!(!c.contains(DVec3::new(0.0, 0.0, 2.0 + 1e-9)));
        assert!(c.contains_sphere(DVec3::new(0.5, 0.0, 1.0), 0.5));
        assert!(!c.contains_sphere(DVec3::new(0.5, 0.0, 1.0), 0.51));
        assert!(!c.contains_sphere(DVec3::new(0.0, 0.0, 0.4), 0.5));
        assert!(!c.contains_sphere(DVec3::new(0.0, 0.0, 1.0), 1.01));
    }

    #[test]
    fn box_contains_points_and_spheres() {
        let b = Region::Box {
            min: DVec3::new(-1.0, 0.0, 0.0),
            max: DVec3::new(1.0, 1.0, 2.0),
        };
        assert!(b.contains(DVec3::new(0.0, 0.5, 1.0)));
        assert!(b.contains(DVec3::new(1.0, 1.0, 2.0)));
        assert!(!b.contains(DVec3::new(0.0, 1.5, 1.0)));
        assert!(b.contains_sphere(DVec3::new(0.0, 0.5, 1.0), 0.5));
        assert!(!b.contains_sphere(DVec3::new(0.0, 0.5, 1.0), 0.50001));
        assert!((b.volume() - 4.0).abs() < 1e-12);
    }

    /// Samples lie inside, and the fraction in an inner sub-region matches its volume ratio.
    #[test]
    fn samples_are_inside_and_uniform() {
        let mut rng = Pcg64::new(3, 1);
        for region in [
            tilted_cylinder(),
            Region::Box {
                min: DVec3::new(-1.0, 0.0, 2.0),
                max: DVec3::new(0.0, 3.0, 2.5),
            },
        ] {
            let n = 40_000;
            let (lo, hi) = region.bounds();
            let mut inner = 0usize;
            for _ in 0..n {
                let p = region.sample(&mut rng);
                assert!(
                    region.contains_sphere(p, -1e-12),
                    "{p:?} outside {region:?}"
                );
                assert!(p.cmpge(lo - 1e-12).all() && p.cmple(hi + 1e-12).all());
                // The inner solid: radius or each half-side scaled by 1/2 in the first two
                // directions, the whole length: a quarter of the volume.
                let inside = match region {
                    Region::Cylinder {
                        base_centre,
                        axis,
                        radius,
                        length,
                    } => Region::Cylinder {
                        base_centre,
                        axis,
                        radius: 0.5 * radius,
                        length,
                    }
                    .contains(p),
                    Region::Box { min, max } => {
                        let c = 0.5 * (min + max);
                        let h = 0.5 * (max - min) * DVec3::new(0.5, 0.5, 1.0);
                        Region::Box {
                            min: c - h,
                            max: c + h,
                        }
                        .contains(p)
                    }
                };
                inner += inside as usize;
            }
            let f = inner as f64 / n as f64;
            let sigma = (0.25 * 0.75 / n as f64).sqrt();
            assert!((f - 0.25).abs() < 4.0 * sigma, "{region:?}: fraction {f}");
        }
    }

    #[test]
    fn cylinder_bounds_enclose_its_rims() {
        let c = tilted_cylinder();
        let (lo, hi) = c.bounds();
        let Region::Cylinder {
            base_centre,
            axis,
            radius,
            length,
        } = c
        else {
            unreachable!()
        };
        let a = axis.normalize();
        let (e1, e2) = a.any_orthonormal_pair();
        let mut reached_lo = DVec3::splat(f64::INFINITY);
        let mut reached_hi = DVec3::splat(f64::NEG_INFINITY);
        for k in 0..720 {
            let (s, co) = (TAU * k as f64 / 720.0).sin_cos();
            for t in [0.0, length] {
                let p = base_centre + a * t + radius * (co * e1 + s * e2);
                assert!(p.cmpge(lo - 1e-12).all() && p.cmple(hi + 1e-12).all());
                reached_lo = reached_lo.min(p);
                reached_hi = reached_hi.max(p);
            }
        }
        assert!((reached_lo - lo).abs().max_element() < 1e-4 * radius);
        assert!((reached_hi - hi).abs().max_element() < 1e-4 * radius);
        assert!((c.volume() - PI * 0.05 * 0.05 * 0.2).abs() < 1e-15);
    }

    #[test]
    fn bad_regions_are_rejected_with_the_field_named() {
        let bad = Region::Cylinder {
            base_centre: DVec3::ZERO,
            axis: DVec3::ZERO,
            radius: 1.0,
            length: 1.0,
        };
        assert!(matches!(
            bad.validate(),
            Err(RegionError::InvalidAxis { .. })
        ));
        let bad = Region::Cylinder {
            base_centre: DVec3::ZERO,
            axis: DVec3::Z,
            radius: -1.0,
            length: 1.0,
        };
        let e = bad.validate().unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
        let bad = Region::Box {
            min: DVec3::ZERO,
            max: DVec3::new(1.0, 0.0, 1.0),
        };
        assert!(matches!(bad.validate(), Err(RegionError::EmptyBox { .. })));
        let bad = Region::Box {
            min: DVec3::new(f64::NAN, 0.0, 0.0),
            max: DVec3::ONE,
        };
        assert!(matches!(
            bad.validate(),
            Err(RegionError::NonFinitePoint { .. })
        ));
        assert!(tilted_cylinder().validate().is_ok());
    }
}
