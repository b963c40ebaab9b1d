//! The angle of repose of a pile, by three methods reported side by side.
//!
//! The methods disagree on real piles by several degrees (LIGGGHTS piles on the paper's plate are
//! flat-topped and concave: 20–24° by height and base against 16–19° by a flank fit), so every
//! measurement reports all three, and the **primary** value is the paper's own, height and base
//! (§2.2 of the paper: "the angle of repose is determined from the height of the cone … and the
//! diameter of the pile's base").
//!
//! All three work in the plate frame of [`Pile`] (r horizontal distance from the plate axis, z
//! height above the plate surface) and measure **sphere tops or sphere outlines**, which is what a
//! ruler, a camera or a laser sees; none of them knows where an ideal cone would be.
//!
//! 1. [`height_base`] — **height and base.** θ = atan(h / R_base): h is the mean of three point
//!    heights (the highest sphere top in each 120° wedge of the apex disc), R_base the plate
//!    radius when the pile covers the plate, else the pile's footprint radius.
//! 2. [`surface`] — **surface fit.** In each of N azimuthal sectors the free-surface profile (the
//!    highest sphere top in each radial bin) is fitted by a least-squares line over the fit range;
//!    θ_sector = atan(−slope), reported as mean ± SD over sectors.
//! 3. [`silhouette`] — **silhouette.** The outline of the pile projected on vertical planes seen
//!    from several directions (as photographs would show it); each outline's left and right flanks
//!    are fitted by least squares over the fit range; reported as mean ± SD over all flanks.
//!
//! The fit range of methods 2 and 3 is relative to R_base (default r from 0.2 R_base to
//! 0.9 R_base), so it leaves out the apex, where a sharp cone rounds and a flat top is flat; each
//! profile's fit also stops short of the toe, where the pile thins to a single layer of pellets
//! lying on the plate, and drops holes (see [`flank`]).

pub mod flank;
pub mod height_base;
pub mod silhouette;
pub mod surface;

use std::fmt;

use thiserror::Error;

use crate::pile::Pile;

pub use height_base::{BaseRadiusRule, BaseRadiusSource, HeightBase};
pub use silhouette::{Flank, FlankFit, Silhouette};
pub use surface::{SectorFit, SurfaceFit};

/// The measurement, configured. [`AngleOfRepose::default`] gives the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleOfRepose {
    /// Number of azimuthal sectors of the surface fit (default 8) [-]
    pub sectors: usize,
    /// View directions of the silhouette method, as the azimuth α of the image's horizontal axis
    /// (cos α, sin α) (default 0°, 45°, 90°, 135°) [deg]
    pub view_angles_deg: Vec<f64>,
    /// Fit range of the surface and silhouette methods, relative to R_base (default 0.2 to 0.9)
    pub fit_range: RelativeRange,
    /// Radius of the apex disc for the height, relative to R_base (default 0.15); the disc is never
    /// narrower than two radii of the largest sphere [-]
    pub apex_fraction: f64,
    /// How R_base is chosen (default [`BaseRadiusRule::Auto`])
    pub base_radius_rule: BaseRadiusRule,
    /// Target area of one profile bin of the surface fit, in units of (2 a_max)², where a_max is
    /// the largest sphere radius (default 3) [-]. Bins have equal area, see [`surface`].
    pub profile_bin_area: f64,
    /// Spacing of the outline samples of the silhouette method, in units of a_max (default 0.5)
    /// [-]
    pub outline_step: f64,
    /// Height below which a profile or outline is the toe rather than the flank, in units of
    /// a_max (default 3: a single layer of pellets lying on the plate is 2 a_max high) [-]
    pub toe_height: f64,
    /// Fewest profile or outline points a line fit accepts (default 5)
    pub min_fit_points: usize,
    /// Fewest spheres a pile must have to be measured (default 20)
    pub min_spheres: usize,
}

impl Default for AngleOfRepose {
    fn default() -> AngleOfRepose {
        AngleOfRepose {
            sectors: 8,
            view_angles_deg: vec![0.0, 45.0, 90.0, 135.0],
            fit_range: RelativeRange { from: 0.2, to: 0.9 },
            apex_fraction: 0.15,
            base_radius_rule: BaseRadiusRule::Auto,
            profile_bin_area: 3.0,
            outline_step: 0.5,
            toe_height: 3.0,
            min_fit_points: 5,
            min_spheres: 20,
        }
    }
}

/// A range of radii relative to R_base [-].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeRange {
    /// Inner end, as a fraction of R_base [-]
    pub from: f64,
    /// Outer end, as a fraction of R_base [-]
    pub to: f64,
}

/// A range of horizontal distances [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadialRange {
    /// Inner end [m]
    pub from: f64,
    /// Outer end [m]
    pub to: f64,
}

impl RadialRange {
    /// Whether `r` [m] lies in the closed range.
    pub fn contains(&self, r: f64) -> bool {
        r >= self.from && r <= self.to
    }
}

/// The three methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Height and base, the paper's (§2.2)
    HeightBase,
    /// Line fits of the free surface in azimuthal sectors
    SurfaceFit,
    /// Line fits of the flanks of projected outlines
    Silhouette,
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Method::HeightBase => "height/base",
            Method::SurfaceFit => "surface",
            Method::Silhouette => "silhouette",
        })
    }
}

/// One method's angle with its spread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleSummary {
    /// The method
    pub method: Method,
    /// Angle of repose [deg]
    pub angle_deg: f64,
    /// Spread: SD over the three point heights (height/base), the sectors (surface) or the
    /// flanks (silhouette) [deg]
    pub spread_deg: f64,
}

/// Everything one measurement of a pile gives.
#[derive(Debug, Clone, PartialEq)]
pub struct PileMeasurement {
    /// The paper's value: method (a), height and base. Compare with experiments through this one.
    pub primary: AngleSummary,
    /// Method (a) in full
    pub height_base: HeightBase,
    /// Method (b) in full
    pub surface: SurfaceFit,
    /// Method (c) in full
    pub silhouette: Silhouette,
    /// Pile height h, as used by method (a) [m]
    pub height: f64,
    /// Base radius R_base [m]
    pub base_radius: f64,
    /// Fit range of methods (b) and (c), absolute [m]
    pub fit_range: RadialRange,
    /// Spheres measured
    pub spheres: usize,
    /// Bodies (pellets) those spheres belong to
    pub bodies: usize,
}

impl PileMeasurement {
    /// The three methods' angles, primary first.
    pub fn summaries(&self) -> [AngleSummary; 3] {
        [
            self.primary,
            self.surface.summary(),
            self.silhouette.summary(),
        ]
    }

    /// One line for captions: `θ = 23.8° ± 0.3° (height/base), 21.1° ± 1.2° (surface),
    /// 22.0° ± 0.9° (silhouette)`.
    pub fn angle_text(&self) -> String {
        let parts: Vec<String> = self
            .summaries()
            .iter()
            .map(|s| format!("{:.1}° ± {:.1}° ({})", s.angle_deg, s.spread_deg, s.method))
            .collect();
        format!("θ = {}", parts.join(", "))
    }
}

/// Why a pile could not be measured.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AngleError {
    /// No sphere is left on the plate.
    #[error(
        "the pile is empty: no sphere rests on the plate (check the plate centre, up axis and \
         radius, and that the caller did not drop every sphere)"
    )]
    EmptyPile,
    /// The pile has too few spheres to measure.
    #[error("the pile has {found} spheres; measuring an angle needs at least {needed}")]
    TooFewSpheres { found: usize, needed: usize },
    /// A method found too few points or fits.
    #[error("{method}: found {found} {what}, needs at least {needed}; {hint}")]
    TooFewPoints {
        method: Method,
        what: &'static str,
        found: usize,
        needed: usize,
        hint: &'static str,
    },
    /// The pile's geometry does not allow a measurement.
    #[error("degenerate pile geometry: {reason}")]
    DegenerateGeometry { reason: String },
    /// A setting of [`AngleOfRepose`] is out of range.
    #[error("angle of repose settings: {reason}")]
    InvalidSettings { reason: String },
}

impl AngleOfRepose {
    /// Measures the pile by all three methods.
    ///
    /// Order: method (a) first, because it fixes R_base; the fit range of (b) and (c) is
    /// `fit_range × R_base`.
    pub fn measure(&self, pile: &Pile) -> Result<PileMeasurement, AngleError> {
        self.validate()?;
        if pile.is_empty() {
            return Err(AngleError::EmptyPile);
        }
        if pile.len() < self.min_spheres {
            return Err(AngleError::TooFewSpheres {
                found: pile.len(),
                needed: self.min_spheres,
            });
        }
        let height_base = height_base::measure(pile, self)?;
        let base_radius = height_base.base_radius;
        let fit_range = RadialRange {
            from: self.fit_range.from * base_radius,
            to: self.fit_range.to * base_radius,
        };
        let surface = surface::measure(pile, self, fit_range)?;
        let silhouette = silhouette::measure(pile, self, fit_range)?;
        Ok(PileMeasurement {
            primary: height_base.summary(),
            height: height_base.height,
            base_radius,
            fit_range,
            spheres: pile.len(),
            bodies: pile.body_count(),
            height_base,
            surface,
            silhouette,
        })
    }

    fn validate(&self) -> Result<(), AngleError> {
        let invalid = |reason: String| Err(AngleError::InvalidSettings { reason });
        let RelativeRange { from, to } = self.fit_range;
        if !(from >= 0.0 && from < to && to.is_finite()) {
            return invalid(format!(
                "fit range {from}..{to} of R_base must satisfy 0 ≤ from < to"
            ));
        }
        if self.sectors < 2 {
            return invalid(format!("{} sectors: use at least 2", self.sectors));
        }
        if self.view_angles_deg.is_empty() || self.view_angles_deg.iter().any(|a| !a.is_finite()) {
            return invalid("view angles: give at least one finite angle".to_string());
        }
        if !(self.apex_fraction > 0.0 && self.apex_fraction < 1.0) {
            return invalid(format!(
                "apex fraction {} must lie in (0, 1)",
                self.apex_fraction
            ));
        }
        if !(self.profile_bin_area >= 0.01 && self.profile_bin_area <= 100.0) {
            return invalid(format!(
                "profile bin area {} (2 a_max)² must lie in [0.01, 100]",
                self.profile_bin_area
            ));
        }
        if !(self.outline_step >= 0.01 && self.outline_step <= 10.0) {
            return invalid(format!(
                "outline step {} a_max must lie in [0.01, 10]",
                self.outline_step
            ));
        }
        if !(self.toe_height >= 0.0 && self.toe_height.is_finite()) {
            return invalid(format!(
                "toe height {} must be finite and not negative",
                self.toe_height
            ));
        }
        if self.min_fit_points < 2 {
            return invalid(format!(
                "min_fit_points {}: a line needs at least 2",
                self.min_fit_points
            ));
        }
        Ok(())
    }
}
