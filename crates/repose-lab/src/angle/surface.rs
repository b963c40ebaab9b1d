//! Method (b), surface fit: least-squares lines through the free-surface profile in azimuthal
//! sectors.
//!
//! # Definition
//!
//! - **Sectors.** N sectors of 360°/N about the plate axis, sector s holding the spheres whose
//!   centre azimuth lies in [s, s + 1) · 360°/N (from the plate frame's +x axis).
//! - **Profile.** Each sector is cut into radial bins of equal area A = `profile_bin_area` ·
//!   (2 a_max)², with edges r_k = √(2 k A / Δφ), Δφ = 2π/N. A bin's profile point is the sphere
//!   with the highest top in it: (r_i, z_i + a_i), at that sphere's own radial distance, not the
//!   bin's centre. Equal areas keep the number of surface spheres per bin the same along the
//!   radius; with equal widths the outer bins would hold more spheres, their maxima would sit
//!   higher in the surface roughness, and the fit would come out flatter.
//! - **Fit.** The profile points with r in the fit range (default 0.2 R_base to 0.9 R_base),
//!   stopped short of the toe and cleared of holes as [`crate::angle::flank`] defines, are fitted
//!   by a least-squares line z = c + m r; θ_s = atan(−m). A sector with fewer than
//!   `min_fit_points` points is left out and counted.
//! - **Result.** Mean and sample SD of θ_s over the sectors fitted (at least two).

use std::collections::BTreeMap;
use std::f64::consts::TAU;

use crate::angle::flank::fit_flank;
use crate::angle::{AngleError, AngleOfRepose, AngleSummary, Method, RadialRange};
use crate::fit::{LineFit, mean, sample_sd};
use crate::pile::Pile;

/// One sector's fitted flank.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectorFit {
    /// Azimuth of the sector's centre line [deg]
    pub azimuth_deg: f64,
    /// The line z(r) fitted to the profile, r and z in [m]
    pub line: LineFit,
    /// The range of r fitted, after the toe cut [m]
    pub range: RadialRange,
    /// Profile points dropped as holes
    pub holes: usize,
    /// atan(−slope) [deg]
    pub angle_deg: f64,
}

/// Result of method (b).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceFit {
    /// Mean of the sector angles [deg]
    pub angle_deg: f64,
    /// Sample SD of the sector angles [deg]
    pub spread_deg: f64,
    /// Fit range in r [m]
    pub fit_range: RadialRange,
    /// Sectors fitted
    pub fits: Vec<SectorFit>,
    /// Sectors left out for want of points
    pub sectors_skipped: usize,
}

impl SurfaceFit {
    /// The method's angle and spread.
    pub fn summary(&self) -> AngleSummary {
        AngleSummary {
            method: Method::SurfaceFit,
            angle_deg: self.angle_deg,
            spread_deg: self.spread_deg,
        }
    }
}

/// Method (b) on a pile (see the module documentation); `fit_range` is absolute [m].
pub fn measure(
    pile: &Pile,
    settings: &AngleOfRepose,
    fit_range: RadialRange,
) -> Result<SurfaceFit, AngleError> {
    let n = settings.sectors;
    let sector_angle = TAU / n as f64;
    let a_max = pile.max_radius();
    let bin_area = settings.profile_bin_area * (2.0 * a_max).powi(2);
    let edge_scale = 2.0 * bin_area / sector_angle;

    // The highest top (r, top) per (sector, bin) that holds a sphere; sparse, so memory follows
    // the number of spheres whatever the ratio of plate to sphere size.
    let mut best: BTreeMap<(usize, u64), (f64, f64)> = BTreeMap::new();
    for sphere in pile.spheres() {
        let r = sphere.radial_distance();
        let sector = ((sphere.azimuth().rem_euclid(TAU) / sector_angle) as usize).min(n - 1);
        let bin = (r * r / edge_scale) as u64;
        let top = sphere.top();
        best.entry((sector, bin))
            .and_modify(|slot| {
                if top > slot.1 {
                    *slot = (r, top);
                }
            })
            .or_insert((r, top));
    }

    let mut fits = Vec::with_capacity(n);
    let mut most_points = 0;
    for sector in 0..n {
        let profile: Vec<(f64, f64)> = best
            .range((sector, 0)..(sector + 1, 0))
            .map(|(_, &point)| point)
            .collect();
        match fit_flank(
            &profile,
            fit_range,
            settings.toe_height * a_max,
            2.0 * a_max,
            settings.min_fit_points,
        ) {
            Ok(flank) => fits.push(SectorFit {
                azimuth_deg: ((sector as f64 + 0.5) * sector_angle).to_degrees(),
                line: flank.line,
                range: flank.range,
                holes: flank.holes,
                angle_deg: (-flank.line.slope).atan().to_degrees(),
            }),
            Err(found) => most_points = most_points.max(found),
        }
    }
    if fits.len() < 2 {
        return Err(AngleError::TooFewPoints {
            method: Method::SurfaceFit,
            what: "profile points in the best sector's fit range",
            found: most_points,
            needed: settings.min_fit_points,
            hint: "fewer than two sectors could be fitted; the pile is too small for its \
                   spheres, or widen the fit range",
        });
    }
    let angles: Vec<f64> = fits.iter().map(|f| f.angle_deg).collect();
    Ok(SurfaceFit {
        angle_deg: mean(&angles),
        spread_deg: sample_sd(&angles),
        fit_range,
        sectors_skipped: n - fits.len(),
        fits,
    })
}
