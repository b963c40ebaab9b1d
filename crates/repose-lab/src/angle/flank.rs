//! Fitting one flank: the shared step of the surface and silhouette methods.
//!
//! # Definition
//!
//! Input: the points (s, z) of one profile or outline, s the distance from the plate axis
//! outwards along the flank [m] and z the height [m], and the nominal fit range [s_from, s_to].
//!
//! 1. **Toe.** s_toe is the smallest s ≥ s_from at which z < `toe_height` · a_max (default 3 a_max,
//!    1.5 sphere diameters; a single layer of pellets lying on the plate is 2 a_max high). The fit
//!    ends at s_end = min(s_to, s_toe − 2 a_max): one sphere diameter inside the toe, so that no
//!    point is kept or dropped for the sake of its own roughness.
//! 2. **Line.** Least squares z = c + m s over the points with s_from ≤ s ≤ s_end.
//! 3. **Holes.** Points more than one sphere diameter (2 a_max) below that line are dropped and
//!    the line fitted once more. A surface profile takes the highest sphere top in each bin; where
//!    a bin happens to hold no surface sphere the top it finds belongs to a sphere underneath, a
//!    hole in the surface rather than part of it. A concave or convex flank departs from its chord
//!    by far less than a sphere diameter on the piles this is meant for.

use crate::angle::RadialRange;
use crate::fit::LineFit;

/// A fitted flank with the range it used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlankLine {
    /// The line z(s) [m]
    pub line: LineFit,
    /// The range of s actually fitted, after the toe cut [m]
    pub range: RadialRange,
    /// Points dropped as holes
    pub holes: usize,
}

/// Fits one flank (see the module documentation). `points` must be sorted by s. Returns the fit,
/// or the number of points in range when fewer than `min_points` remain.
pub fn fit_flank(
    points: &[(f64, f64)],
    nominal: RadialRange,
    toe_height: f64,
    sphere_diameter: f64,
    min_points: usize,
) -> Result<FlankLine, usize> {
    let toe = points
        .iter()
        .find(|&&(s, z)| s >= nominal.from && z < toe_height)
        .map_or(f64::INFINITY, |&(s, _)| s - sphere_diameter);
    let range = RadialRange {
        from: nominal.from,
        to: nominal.to.min(toe),
    };
    let kept: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|&(s, _)| range.contains(s))
        .collect();
    if kept.len() < min_points {
        return Err(kept.len());
    }
    let first = LineFit::fit(&kept).ok_or(kept.len())?;
    let solid: Vec<(f64, f64)> = kept
        .iter()
        .copied()
        .filter(|&(s, z)| z >= first.at(s) - sphere_diameter)
        .collect();
    let holes = kept.len() - solid.len();
    if holes == 0 {
        return Ok(FlankLine {
            line: first,
            range,
            holes,
        });
    }
    if solid.len() < min_points {
        return Err(solid.len());
    }
    let line = LineFit::fit(&solid).ok_or(solid.len())?;
    Ok(FlankLine { line, range, holes })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_points(from: f64, to: f64, n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let s = from + (to - from) * i as f64 / (n - 1) as f64;
                (s, 0.05 - 0.5 * s)
            })
            .collect()
    }

    #[test]
    fn stops_before_the_toe_and_drops_holes() {
        let mut points = line_points(0.0, 0.1, 101);
        // Toe: the profile flattens at 6 mm where the line falls below it.
        for p in points.iter_mut() {
            p.1 = p.1.max(0.006);
        }
        points[30].1 -= 0.01; // a hole
        let nominal = RadialRange {
            from: 0.02,
            to: 0.09,
        };
        let fit = fit_flank(&points, nominal, 0.0095, 0.006, 5).unwrap();
        assert!((fit.line.slope + 0.5).abs() < 1e-9, "{:?}", fit);
        assert_eq!(fit.holes, 1);
        // z < 9.5 mm from s = 0.082; the fit ends one diameter inside.
        assert!((fit.range.to - 0.076).abs() < 1e-9, "{:?}", fit.range);
    }

    #[test]
    fn reports_too_few_points() {
        let points = line_points(0.0, 0.1, 4);
        let nominal = RadialRange { from: 0.0, to: 0.2 };
        assert_eq!(fit_flank(&points, nominal, -1.0, 0.006, 5), Err(4));
    }
}
