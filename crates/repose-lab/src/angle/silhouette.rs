//! Method (c), silhouette: least-squares lines along the flanks of the pile's outline, seen from
//! several horizontal directions, as the paper's images of the pile (its Figure 4) show it.
//!
//! # Definition
//!
//! - **Views.** A view at angle α projects the pile onto the vertical plane through the plate
//!   axis that contains the horizontal direction (cos α, sin α): sphere i lands at
//!   u_i = x_i cos α + y_i sin α on the image's horizontal axis, at height z_i (orthographic
//!   projection, as a distant camera looking along (−sin α, cos α) sees it). The view at 0° is the
//!   x–z side view of the pictures.
//! - **Outline.** z_out(u) = max_i [z_i + √(a_i² − (u − u_i)²)] over the spheres with
//!   |u − u_i| < a_i: the top of the union of the projected discs, sampled every
//!   `outline_step` · a_max along u.
//! - **Flanks.** The right flank is the outline samples with u in the fit range
//!   [from, to] (default 0.2 R_base to 0.9 R_base), the left flank those with −u in it, each
//!   stopped short of the toe as [`crate::angle::flank`] defines. Each is fitted by a
//!   least-squares line z = c + m u; θ = atan(−m) on the right, atan(m) on the left. A flank with
//!   fewer than `min_fit_points` samples is left out and counted.
//! - **Result.** Mean and sample SD of θ over all flanks fitted (at least two).
//!
//! The outline runs along the spheres' sides rather than their tops, a(1/cos θ − 1) above the
//! line of the tops on a straight flank: the offset shifts the line, not its slope. What does
//! bend it is the cone's curvature in plan: at distance u from the axis only the spheres within
//! |v| ≲ √(2 u δ / tan θ) of the image plane come within δ of the outline, so near the apex
//! fewer spheres reach it, the outline sags between them, and the fitted flank comes out a
//! little flatter than the cone. Surface roughness adds to it: the band of spheres that can
//! reach the outline widens with u, so the outline's maxima ride higher on the roughness far from
//! the apex. On the synthetic cones of 3 mm spheres with R = 100 mm the silhouette reads 0.15°
//! low without noise and 0.2–0.3° low on average with ±1 mm of noise (single piles up to 0.5°).

use std::collections::BTreeMap;

use crate::angle::flank::fit_flank;
use crate::angle::{AngleError, AngleOfRepose, AngleSummary, Method, RadialRange};
use crate::fit::{LineFit, mean, sample_sd};
use crate::pile::Pile;

/// Which flank of an outline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flank {
    /// u < 0
    Left,
    /// u > 0
    Right,
}

/// One flank's fitted line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlankFit {
    /// View angle α [deg]
    pub view_deg: f64,
    /// Which flank
    pub flank: Flank,
    /// The line z(u) fitted to the outline, u and z in [m] (u negative on the left flank)
    pub line: LineFit,
    /// The range of |u| fitted, after the toe cut [m]
    pub range: RadialRange,
    /// The flank's angle with the plate [deg]
    pub angle_deg: f64,
}

/// Result of method (c).
#[derive(Debug, Clone, PartialEq)]
pub struct Silhouette {
    /// Mean of the flank angles [deg]
    pub angle_deg: f64,
    /// Sample SD of the flank angles [deg]
    pub spread_deg: f64,
    /// Fit range in |u| [m]
    pub fit_range: RadialRange,
    /// Flanks fitted
    pub fits: Vec<FlankFit>,
    /// Flanks left out for want of samples
    pub flanks_skipped: usize,
}

impl Silhouette {
    /// The method's angle and spread.
    pub fn summary(&self) -> AngleSummary {
        AngleSummary {
            method: Method::Silhouette,
            angle_deg: self.angle_deg,
            spread_deg: self.spread_deg,
        }
    }

    /// The flank fits of the view at `view_deg` [deg].
    pub fn view(&self, view_deg: f64) -> impl Iterator<Item = &FlankFit> {
        self.fits
            .iter()
            .filter(move |f| (f.view_deg - view_deg).abs() < 1e-9)
    }
}

/// The outline of one view: samples (u, z_out(u)) [m], every `step` [m] along u (at integer
/// multiples of `step`), where some sphere covers u, in increasing u. Empty for an empty pile or
/// a step that is not positive and finite.
pub fn outline(pile: &Pile, view_deg: f64, step: f64) -> Vec<(f64, f64)> {
    if !(step > 0.0 && step.is_finite()) {
        return Vec::new();
    }
    let (sin, cos) = view_deg.to_radians().sin_cos();
    // Sparse by sample index, so memory follows the number of spheres covered.
    let mut heights: BTreeMap<i64, f64> = BTreeMap::new();
    for sphere in pile.spheres() {
        let p = sphere.position;
        let u = p.x * cos + p.y * sin;
        let a = sphere.radius;
        let first = ((u - a) / step).ceil() as i64;
        let last = ((u + a) / step).floor() as i64;
        for k in first..=last {
            let du = k as f64 * step - u;
            let half_chord = a * a - du * du;
            if half_chord >= 0.0 {
                let z = p.z + half_chord.sqrt();
                heights.entry(k).and_modify(|h| *h = h.max(z)).or_insert(z);
            }
        }
    }
    heights
        .into_iter()
        .map(|(k, z)| (k as f64 * step, z))
        .collect()
}

/// Method (c) on a pile (see the module documentation); `fit_range` is absolute [m].
pub fn measure(
    pile: &Pile,
    settings: &AngleOfRepose,
    fit_range: RadialRange,
) -> Result<Silhouette, AngleError> {
    let a_max = pile.max_radius();
    let step = settings.outline_step * a_max;
    let mut fits = Vec::new();
    let mut most_points = 0;
    for &view_deg in &settings.view_angles_deg {
        let samples = outline(pile, view_deg, step);
        for flank in [Flank::Left, Flank::Right] {
            // Distance outwards from the axis, s = |u|, sorted ascending.
            let mut points: Vec<(f64, f64)> = samples
                .iter()
                .filter_map(|&(u, z)| match flank {
                    Flank::Left if u < 0.0 => Some((-u, z)),
                    Flank::Right if u > 0.0 => Some((u, z)),
                    _ => None,
                })
                .collect();
            points.sort_by(|p, q| p.0.total_cmp(&q.0));
            match fit_flank(
                &points,
                fit_range,
                settings.toe_height * a_max,
                2.0 * a_max,
                settings.min_fit_points,
            ) {
                Ok(fitted) => {
                    // The fit is z(s); on the left s = −u, so z(u) has the opposite slope.
                    let sign = match flank {
                        Flank::Left => -1.0,
                        Flank::Right => 1.0,
                    };
                    let line = LineFit {
                        slope: sign * fitted.line.slope,
                        ..fitted.line
                    };
                    fits.push(FlankFit {
                        view_deg,
                        flank,
                        line,
                        range: fitted.range,
                        angle_deg: (-fitted.line.slope).atan().to_degrees(),
                    });
                }
                Err(found) => most_points = most_points.max(found),
            }
        }
    }
    if fits.len() < 2 {
        return Err(AngleError::TooFewPoints {
            method: Method::Silhouette,
            what: "outline samples on the best flank's fit range",
            found: most_points,
            needed: settings.min_fit_points,
            hint: "fewer than two flanks could be fitted; the pile is too small for its spheres, \
                   or widen the fit range",
        });
    }
    let angles: Vec<f64> = fits.iter().map(|f| f.angle_deg).collect();
    Ok(Silhouette {
        angle_deg: mean(&angles),
        spread_deg: sample_sd(&angles),
        fit_range,
        flanks_skipped: 2 * settings.view_angles_deg.len() - fits.len(),
        fits,
    })
}
