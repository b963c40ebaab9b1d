//! A pile as the measurements see it: the component spheres resting on a circular plate,
//! expressed in the plate's own frame.
//!
//! The plate frame has its origin at the plate centre on the plate surface, `z` along the plate's
//! up axis (height above the plate surface [m]) and `x`, `y` horizontal. With the up axis along
//! world `+z` the frame's `x` and `y` are world `x` and `y`, so a side view in the frame's x–z
//! plane is the world's x–z plane through the plate centre.
//!
//! The caller removes the particles that fell off the plate (into the sink). [`Pile::new`] then
//! drops any sphere whose centre lies below the plate surface or farther from the plate axis than
//! `R_plate + margin`, and counts what it dropped.

use std::collections::BTreeSet;

use glam::DVec3;
use thiserror::Error;

/// The base the pile stands on: a horizontal circular plate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateBase {
    /// Centre of the plate, on its upper surface (world coordinates) [m]
    pub centre: DVec3,
    /// Up axis, normal to the plate (need not be normalised; the usual value is `DVec3::Z`) [-]
    pub up: DVec3,
    /// Plate radius R_plate [m]
    pub radius: f64,
    /// How far beyond the plate edge a sphere centre may lie and still count as part of the pile
    /// [m]. `None` means two radii of the largest sphere (one sphere diameter).
    pub edge_margin: Option<f64>,
}

impl PlateBase {
    /// A plate centred at `centre` with up axis `+z` and the default edge margin.
    pub fn horizontal(centre: DVec3, radius: f64) -> PlateBase {
        PlateBase {
            centre,
            up: DVec3::Z,
            radius,
            edge_margin: None,
        }
    }

    /// The same plate with an explicit edge margin [m].
    pub fn with_edge_margin(self, margin: f64) -> PlateBase {
        PlateBase {
            edge_margin: Some(margin),
            ..self
        }
    }
}

/// One component sphere of the pile, in the plate frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PileSphere {
    /// Centre in the plate frame: x, y horizontal, z height above the plate surface [m]
    pub position: DVec3,
    /// Sphere radius [m]
    pub radius: f64,
    /// Id of the body (pellet) the sphere belongs to
    pub body: u32,
}

impl PileSphere {
    /// Horizontal distance of the centre from the plate axis [m].
    pub fn radial_distance(&self) -> f64 {
        self.position.x.hypot(self.position.y)
    }

    /// Azimuth of the centre about the plate axis, atan2(y, x), in (−π, π] [rad].
    pub fn azimuth(&self) -> f64 {
        self.position.y.atan2(self.position.x)
    }

    /// Height of the sphere's top above the plate surface, z + a [m].
    pub fn top(&self) -> f64 {
        self.position.z + self.radius
    }
}

/// Why the spheres and base given cannot make a pile.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PileError {
    /// The three per-sphere slices differ in length.
    #[error(
        "the sphere slices differ in length: {centres} centres, {radii} radii, {bodies} body ids; \
         pass one entry per sphere in each"
    )]
    LengthMismatch {
        centres: usize,
        radii: usize,
        bodies: usize,
    },
    /// A sphere has a non-finite centre or a radius that is not positive and finite.
    #[error(
        "sphere {index} is not usable: centre {centre:?} m, radius {radius} m; centres must be \
         finite and radii positive"
    )]
    InvalidSphere {
        index: usize,
        centre: DVec3,
        radius: f64,
    },
    /// The plate's radius, centre, up axis or margin is unusable.
    #[error("the plate is not usable: {reason}")]
    InvalidPlate { reason: String },
}

/// The spheres of a pile in the plate frame, with its base.
#[derive(Debug, Clone, PartialEq)]
pub struct Pile {
    spheres: Vec<PileSphere>,
    base: PlateBase,
    frame: [DVec3; 3],
    edge_margin: f64,
    dropped_below: usize,
    dropped_outside: usize,
    body_count: usize,
    max_radius: f64,
}

impl Pile {
    /// Builds the pile from component spheres in world coordinates: `centres` [m], `radii` [m]
    /// and `body_ids` (one per sphere; spheres of one pellet share an id).
    ///
    /// Spheres whose centre lies below the plate surface (height < 0) or whose centre is farther
    /// than `R_plate + edge_margin` from the plate axis are dropped and counted
    /// ([`Pile::dropped_below`], [`Pile::dropped_outside`]). An input with no spheres left is
    /// still a pile (an empty one); the measurements report it as an error.
    pub fn new(
        centres: &[DVec3],
        radii: &[f64],
        body_ids: &[u32],
        base: PlateBase,
    ) -> Result<Pile, PileError> {
        if centres.len() != radii.len() || centres.len() != body_ids.len() {
            return Err(PileError::LengthMismatch {
                centres: centres.len(),
                radii: radii.len(),
                bodies: body_ids.len(),
            });
        }
        for (index, (&centre, &radius)) in centres.iter().zip(radii).enumerate() {
            if !(centre.is_finite() && radius > 0.0 && radius.is_finite()) {
                return Err(PileError::InvalidSphere {
                    index,
                    centre,
                    radius,
                });
            }
        }
        let frame = plate_frame(&base)?;
        let max_input_radius = radii.iter().copied().fold(0.0, f64::max);
        let edge_margin = match base.edge_margin {
            Some(margin) if margin >= 0.0 && margin.is_finite() => margin,
            Some(margin) => {
                return Err(PileError::InvalidPlate {
                    reason: format!("edge margin {margin} m must be finite and not negative"),
                });
            }
            None => 2.0 * max_input_radius,
        };
        let reach = base.radius + edge_margin;

        let mut spheres = Vec::with_capacity(centres.len());
        let (mut dropped_below, mut dropped_outside) = (0, 0);
        for ((&centre, &radius), &body) in centres.iter().zip(radii).zip(body_ids) {
            let d = centre - base.centre;
            let position = DVec3::new(d.dot(frame[0]), d.dot(frame[1]), d.dot(frame[2]));
            if position.z < 0.0 {
                dropped_below += 1;
            } else if position.x.hypot(position.y) > reach {
                dropped_outside += 1;
            } else {
                spheres.push(PileSphere {
                    position,
                    radius,
                    body,
                });
            }
        }
        let body_count = spheres
            .iter()
            .map(|s| s.body)
            .collect::<BTreeSet<_>>()
            .len();
        let max_radius = spheres.iter().map(|s| s.radius).fold(0.0, f64::max);
        Ok(Pile {
            spheres,
            base,
            frame,
            edge_margin,
            dropped_below,
            dropped_outside,
            body_count,
            max_radius,
        })
    }

    /// The spheres kept, in input order.
    pub fn spheres(&self) -> &[PileSphere] {
        &self.spheres
    }

    /// Number of spheres kept.
    pub fn len(&self) -> usize {
        self.spheres.len()
    }

    /// Whether no sphere was kept.
    pub fn is_empty(&self) -> bool {
        self.spheres.is_empty()
    }

    /// Number of distinct bodies among the spheres kept.
    pub fn body_count(&self) -> usize {
        self.body_count
    }

    /// The base as given.
    pub fn base(&self) -> &PlateBase {
        &self.base
    }

    /// Plate radius R_plate [m].
    pub fn plate_radius(&self) -> f64 {
        self.base.radius
    }

    /// The edge margin used for the filter [m].
    pub fn edge_margin(&self) -> f64 {
        self.edge_margin
    }

    /// The plate frame's axes in world coordinates: horizontal x, horizontal y, up.
    pub fn frame(&self) -> [DVec3; 3] {
        self.frame
    }

    /// Spheres dropped because their centre lay below the plate surface.
    pub fn dropped_below(&self) -> usize {
        self.dropped_below
    }

    /// Spheres dropped because their centre lay beyond `R_plate + edge_margin`.
    pub fn dropped_outside(&self) -> usize {
        self.dropped_outside
    }

    /// Largest radius among the spheres kept (0 for an empty pile) [m].
    pub fn max_radius(&self) -> f64 {
        self.max_radius
    }
}

/// Orthonormal plate frame: horizontal x (world x projected on the plate, or world y when the up
/// axis is along x), horizontal y = up × x, and up.
fn plate_frame(base: &PlateBase) -> Result<[DVec3; 3], PileError> {
    if !(base.radius > 0.0 && base.radius.is_finite()) {
        return Err(PileError::InvalidPlate {
            reason: format!("radius {} m must be positive and finite", base.radius),
        });
    }
    if !base.centre.is_finite() {
        return Err(PileError::InvalidPlate {
            reason: format!("centre {:?} m must be finite", base.centre),
        });
    }
    let up = base
        .up
        .try_normalize()
        .ok_or_else(|| PileError::InvalidPlate {
            reason: format!("up axis {:?} must be a finite, non-zero vector", base.up),
        })?;
    let reference = if up.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let x = (reference - up * reference.dot(up)).normalize();
    let y = up.cross(x);
    Ok([x, y, up])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filters_spheres_below_the_plate_and_beyond_its_edge() {
        let base = PlateBase::horizontal(DVec3::new(0.0, 0.0, 0.5), 0.1);
        let centres = [
            DVec3::new(0.0, 0.0, 0.503),   // on the plate
            DVec3::new(0.05, 0.0, 0.499),  // below the surface
            DVec3::new(0.105, 0.0, 0.503), // beyond the edge, inside the margin (6 mm)
            DVec3::new(0.0, 0.2, 0.503),   // far outside
        ];
        let pile = Pile::new(&centres, &[0.003; 4], &[1, 1, 2, 3], base).unwrap();
        assert_eq!(pile.len(), 2);
        assert_eq!(pile.dropped_below(), 1);
        assert_eq!(pile.dropped_outside(), 1);
        assert_eq!(pile.body_count(), 2);
        assert!((pile.spheres()[0].position.z - 0.003).abs() < 1e-12);
        assert!((pile.spheres()[0].top() - 0.006).abs() < 1e-12);
        assert!((pile.edge_margin() - 0.006).abs() < 1e-15);
    }

    #[test]
    fn tilted_up_axis_gives_heights_along_it() {
        let base = PlateBase {
            centre: DVec3::ZERO,
            up: DVec3::new(1.0, 0.0, 0.0),
            radius: 0.1,
            edge_margin: Some(0.0),
        };
        let pile = Pile::new(&[DVec3::new(0.02, 0.01, 0.0)], &[0.003], &[0], base).unwrap();
        let s = pile.spheres()[0];
        assert!((s.position.z - 0.02).abs() < 1e-15);
        assert!((s.radial_distance() - 0.01).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_input() {
        let base = PlateBase::horizontal(DVec3::ZERO, 0.1);
        assert!(matches!(
            Pile::new(&[DVec3::ZERO], &[], &[0], base),
            Err(PileError::LengthMismatch { .. })
        ));
        assert!(matches!(
            Pile::new(&[DVec3::NAN], &[0.003], &[0], base),
            Err(PileError::InvalidSphere { index: 0, .. })
        ));
        assert!(matches!(
            Pile::new(&[DVec3::ZERO], &[-1.0], &[0], base),
            Err(PileError::InvalidSphere { .. })
        ));
        let flat = PlateBase::horizontal(DVec3::ZERO, 0.0);
        assert!(matches!(
            Pile::new(&[], &[], &[], flat),
            Err(PileError::InvalidPlate { .. })
        ));
        let no_up = PlateBase {
            up: DVec3::ZERO,
            ..base
        };
        assert!(matches!(
            Pile::new(&[], &[], &[], no_up),
            Err(PileError::InvalidPlate { .. })
        ));
        let empty = Pile::new(&[], &[], &[], base).unwrap();
        assert!(empty.is_empty());
    }
}
