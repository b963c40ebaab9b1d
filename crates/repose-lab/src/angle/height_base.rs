//! Method (a), height and base: θ = atan(h / R_base), as the paper's experiment measures it.
//!
//! # Definition
//!
//! With a_max the largest sphere radius, r_i the horizontal distance of sphere i's centre from the
//! plate axis, z_i its height and a_i its radius:
//!
//! - **Footprint radius.** The lowest layer is the spheres resting on the plate or nearly so,
//!   z_i < a_i + a_max / 2. R_fp = q95(r_i) / √0.95 + a_max: the 95th percentile of the lowest
//!   layer's radial distances, scaled to the edge of a uniformly covered disc (whose centres'
//!   95th percentile lies at √0.95 of its radius), plus one sphere radius to reach the spheres'
//!   outer side. The percentile ignores up to 5 % stray pellets.
//! - **Base radius.** [`BaseRadiusRule::Auto`]: R_base = R_plate when the pile covers the plate,
//!   R_fp ≥ R_plate − 2 a_max (the usual case: the plate is narrower than the pile's natural base
//!   and the pellets that roll off fall into the sink), else R_base = R_fp. The other rules force
//!   one or the other.
//! - **Height.** The apex disc is r < r_apex = max(apex_fraction · R_base, 2 a_max). Three points
//!   at azimuths 0°, 120°, 240°: point k's height h_k is the highest sphere top z_i + a_i among
//!   the spheres of the apex disc whose horizontal outline reaches the 120° wedge centred on
//!   azimuth k (a sphere over the axis belongs to all three). This is the paper's height
//!   "measured in triplicate from different points" near the apex. h = (h_0 + h_1 + h_2) / 3.
//! - **Angle.** θ = atan(h / R_base); spread = sample SD of atan(h_k / R_base) over the three
//!   points.
//!
//! h rests on the few highest spheres near the apex, so it carries their roughness: an error δ
//! in h moves θ by cos²θ · δ / R_base (0.5° for δ = 1 mm, R_base = 100 mm, θ = 20°).
//!
//! On a sharp cone whose sphere tops lie on the cone and meet the plate at its edge this gives
//! the cone angle; on a flat-topped pile it gives atan(h_top / R_base), below the flank angle; on
//! a pile whose flank ends in a step at the plate edge it gives more than the flank angle.

use crate::angle::{AngleError, AngleOfRepose, AngleSummary, Method, RadialRange};
use crate::fit::{mean, quantile, sample_sd};
use crate::pile::Pile;

/// How R_base is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseRadiusRule {
    /// The plate radius when the pile covers the plate (R_fp ≥ R_plate − 2 a_max), else the
    /// footprint radius
    Auto,
    /// Always the plate radius
    Plate,
    /// Always the footprint radius
    Footprint,
}

/// Where R_base came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseRadiusSource {
    /// The plate radius
    Plate,
    /// The pile's footprint radius
    Footprint,
}

/// Result of method (a).
#[derive(Debug, Clone, PartialEq)]
pub struct HeightBase {
    /// θ = atan(h / R_base) [deg]
    pub angle_deg: f64,
    /// Sample SD of atan(h_k / R_base) over the three points [deg]
    pub spread_deg: f64,
    /// h, the mean of the three point heights [m]
    pub height: f64,
    /// The three point heights h_k, at azimuths 0°, 120°, 240° [m]
    pub point_heights: [f64; 3],
    /// R_base [m]
    pub base_radius: f64,
    /// Where R_base came from
    pub base_radius_source: BaseRadiusSource,
    /// R_fp, the footprint radius of the lowest layer [m]
    pub footprint_radius: f64,
    /// The apex disc used for the heights, 0 to r_apex [m]
    pub apex_range: RadialRange,
    /// Spheres in the lowest layer
    pub lowest_layer: usize,
}

impl HeightBase {
    /// The method's angle and spread.
    pub fn summary(&self) -> AngleSummary {
        AngleSummary {
            method: Method::HeightBase,
            angle_deg: self.angle_deg,
            spread_deg: self.spread_deg,
        }
    }
}

/// Method (a) on a pile (see the module documentation).
pub fn measure(pile: &Pile, settings: &AngleOfRepose) -> Result<HeightBase, AngleError> {
    let a_max = pile.max_radius();
    let lowest: Vec<f64> = pile
        .spheres()
        .iter()
        .filter(|s| s.position.z < s.radius + 0.5 * a_max)
        .map(|s| s.radial_distance())
        .collect();
    let Some(q95) = quantile(&lowest, 0.95) else {
        let lowest_centre = pile
            .spheres()
            .iter()
            .map(|s| s.position.z - s.radius)
            .fold(f64::INFINITY, f64::min);
        return Err(AngleError::DegenerateGeometry {
            reason: format!(
                "no sphere rests on the plate (the lowest sphere's underside is {:.1} mm above \
                 it); check the plate centre and up axis",
                lowest_centre * 1e3
            ),
        });
    };
    let footprint_radius = q95 / 0.95f64.sqrt() + a_max;
    let plate_radius = pile.plate_radius();
    let (base_radius, base_radius_source) = match settings.base_radius_rule {
        BaseRadiusRule::Plate => (plate_radius, BaseRadiusSource::Plate),
        BaseRadiusRule::Footprint => (footprint_radius, BaseRadiusSource::Footprint),
        BaseRadiusRule::Auto if footprint_radius >= plate_radius - 2.0 * a_max => {
            (plate_radius, BaseRadiusSource::Plate)
        }
        BaseRadiusRule::Auto => (footprint_radius, BaseRadiusSource::Footprint),
    };
    if !(base_radius > 0.0 && base_radius.is_finite()) {
        return Err(AngleError::DegenerateGeometry {
            reason: format!("base radius {base_radius} m is not positive"),
        });
    }

    let apex_radius = (settings.apex_fraction * base_radius).max(2.0 * a_max);
    let mut point_heights = [f64::NEG_INFINITY; 3];
    for sphere in pile.spheres() {
        let r = sphere.radial_distance();
        if r >= apex_radius {
            continue;
        }
        for (k, height) in point_heights.iter_mut().enumerate() {
            let centre = (k as f64 * 120.0).to_radians();
            if reaches_wedge(r, sphere.azimuth(), sphere.radius, centre) {
                *height = height.max(sphere.top());
            }
        }
    }
    let found = point_heights.iter().filter(|h| h.is_finite()).count();
    if found < 3 {
        return Err(AngleError::TooFewPoints {
            method: Method::HeightBase,
            what: "apex points with a sphere",
            found,
            needed: 3,
            hint: "the apex disc has an empty wedge; widen apex_fraction or check the pile is \
                   centred on the plate",
        });
    }
    let height = mean(&point_heights);
    let point_angles: Vec<f64> = point_heights
        .iter()
        .map(|h| (h / base_radius).atan().to_degrees())
        .collect();
    Ok(HeightBase {
        angle_deg: (height / base_radius).atan().to_degrees(),
        spread_deg: sample_sd(&point_angles),
        height,
        point_heights,
        base_radius,
        base_radius_source,
        footprint_radius,
        apex_range: RadialRange {
            from: 0.0,
            to: apex_radius,
        },
        lowest_layer: lowest.len(),
    })
}

/// Whether a sphere of radius `radius` centred at polar (`r`, `azimuth`) reaches the 120° wedge
/// centred on azimuth `centre` [rad]: its centre is within 60° of the wedge's axis, widened by
/// the angle asin(radius / r) that the sphere subtends, or it covers the axis.
fn reaches_wedge(r: f64, azimuth: f64, radius: f64, centre: f64) -> bool {
    if r <= radius {
        return true;
    }
    let difference = (azimuth - centre).rem_euclid(std::f64::consts::TAU);
    let difference = difference.min(std::f64::consts::TAU - difference);
    difference <= 60f64.to_radians() + (radius / r).asin()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wedges() {
        let third = 120f64.to_radians();
        assert!(reaches_wedge(0.001, 2.0, 0.003, 0.0)); // covers the axis
        assert!(reaches_wedge(0.01, 0.5, 0.003, 0.0));
        assert!(!reaches_wedge(0.01, third, 0.001, 0.0));
        assert!(reaches_wedge(0.01, -1.1, 0.003, 0.0)); // wraps around ±π
        assert!(reaches_wedge(
            0.01,
            std::f64::consts::PI,
            0.003,
            2.0 * third
        ));
    }
}
