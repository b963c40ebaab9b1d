//! Pellet chains: equal spheres overlapping along a line, as the multisphere pellets of the
//! wood-pellet paper ("Determination of the Angle of Repose and Coefficient of Rolling Friction
//! for Wood Pellets", §2.3.2: 2, 3, 4, 5, 7 or 8 spheres of 6 mm, overlapped to reach the desired
//! lengths and approximately 250, 350, 450, 550, 650 and 750 mm³).
//!
//! A chain of `n` spheres of diameter `d = 2R` with centre spacing `s` (0 ≤ s ≤ d) is
//! `L = (n − 1)s + d` long. Between two neighbouring centres the disc radius is set by the nearer
//! centre, so its union volume is
//! `V(s) = (4/3)πR³ + (n − 1)π(R²s − s³/12)`, rising monotonically from one sphere's volume at
//! `s = 0` to `n` spheres' at `s = d` (`dV/ds = (n − 1)π(R² − s²/4) > 0`). Volumes here are
//! computed with the exact collinear union of [`union_of_spheres`], the formula serves as a check.
//!
//! Two 6 mm spheres hold at most 226.2 mm³ and three at most 339.3 mm³, so the paper's 250 and
//! 350 mm³ classes cannot reach their volume; [`paper_classes`] therefore matches each class's
//! chain to the real pellet's *length*, that of a 6.08 mm solid cylinder of the class volume
//! (Table 1 diameter), and keeps that cylinder's mass properties beside the union's so that the
//! caller chooses which to simulate with ([`MassModel`]).

use std::f64::consts::PI;

use glam::DVec3;
use thiserror::Error;

use super::mass_properties::{MassError, MassProperties, solid_cylinder, union_of_spheres};

/// Diameter of the spheres of the paper's multisphere pellets (§2.3.2) [m].
pub const PAPER_SPHERE_DIAMETER: f64 = 6e-3;
/// Mean diameter of the real pellets (paper, Table 1) [m].
pub const PAPER_PELLET_DIAMETER: f64 = 6.08e-3;
/// The paper's six classes: (spheres per pellet, nominal volume [m³]) (§2.3.2).
const PAPER_CLASSES: [(usize, f64); 6] = [
    (2, 250e-9),
    (3, 350e-9),
    (4, 450e-9),
    (5, 550e-9),
    (7, 650e-9),
    (8, 750e-9),
];

/// Relative slack allowed when a target lies just outside the reachable range by rounding
/// [dimensionless].
const REACH_SLACK: f64 = 1e-12;

/// A straight chain of equal spheres along x, centred at the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PelletChain {
    /// Number of spheres [dimensionless].
    pub spheres: usize,
    /// Diameter of every sphere [m].
    pub sphere_diameter: f64,
    /// Distance between neighbouring centres, 0 ≤ spacing ≤ diameter for a connected chain
    /// (ignored for one sphere) [m].
    pub spacing: f64,
}

/// Why a pellet chain could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PelletError {
    /// Zero spheres.
    #[error("a pellet chain needs at least one sphere")]
    NoSpheres,
    /// Diameter not positive and finite.
    #[error("the sphere diameter must be a positive, finite number, got {diameter} m")]
    InvalidDiameter {
        /// The diameter given [m].
        diameter: f64,
    },
    /// Target length not positive and finite.
    #[error("the pellet length must be a positive, finite number, got {length} m")]
    InvalidLength {
        /// The length given [m].
        length: f64,
    },
    /// Target volume not positive and finite.
    #[error("the pellet volume must be a positive, finite number, got {volume} m³")]
    InvalidVolume {
        /// The volume given [m³].
        volume: f64,
    },
    /// No spacing in [0, d] gives the requested length.
    #[error("{}", reach_clause(*.spheres, *.sphere_diameter, *.length))]
    LengthOutOfReach {
        /// Number of spheres [dimensionless].
        spheres: usize,
        /// Sphere diameter [m].
        sphere_diameter: f64,
        /// The length requested [m].
        length: f64,
    },
    /// No spacing in [0, d] gives the requested volume.
    #[error("{}", volume_message(*.spheres, *.sphere_diameter, *.volume))]
    VolumeOutOfReach {
        /// Number of spheres [dimensionless].
        spheres: usize,
        /// Sphere diameter [m].
        sphere_diameter: f64,
        /// The volume requested [m³].
        volume: f64,
    },
    /// A length-matched class would need its spheres apart (spacing > d) or a negative spacing.
    #[error(
        "the {} mm³ class needs a chain {} mm long (a solid cylinder of diameter {} mm and that \
         volume), but {}",
        mm3(*.nominal_volume),
        mm(*.length),
        mm(*.pellet_diameter),
        reach_clause(*.spheres, *.sphere_diameter, *.length)
    )]
    ClassOutOfReach {
        /// The class volume [m³].
        nominal_volume: f64,
        /// Diameter of the real pellet [m].
        pellet_diameter: f64,
        /// Length of the cylinder of the class volume [m].
        length: f64,
        /// Number of spheres [dimensionless].
        spheres: usize,
        /// Sphere diameter [m].
        sphere_diameter: f64,
    },
    /// The mass-property computation rejected the chain.
    #[error(transparent)]
    Mass(#[from] MassError),
}

/// Formats a number with about four significant digits, dropping trailing zeros.
fn num(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 15) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A length [m] in millimetres.
fn mm(metres: f64) -> String {
    num(metres * 1e3)
}

/// A volume [m³] in cubic millimetres.
fn mm3(cubic_metres: f64) -> String {
    num(cubic_metres * 1e9)
}

/// "a chain of 2 spheres of diameter 6 mm" / "a single sphere of diameter 6 mm".
fn chain_words(spheres: usize, diameter: f64) -> String {
    if spheres == 1 {
        format!("a single sphere of diameter {} mm", mm(diameter))
    } else {
        format!(
            "a chain of {spheres} spheres of diameter {} mm",
            mm(diameter)
        )
    }
}

/// Reachable length range of a chain and the advice for a length outside it.
fn reach_clause(spheres: usize, diameter: f64, length: f64) -> String {
    let (lo, hi) = (diameter, spheres as f64 * diameter);
    let range = if spheres == 1 {
        format!("is {} mm long", mm(lo))
    } else if length > hi {
        format!("is {}–{} mm long (touching spheres)", mm(lo), mm(hi))
    } else {
        format!("is {}–{} mm long (coincident spheres)", mm(lo), mm(hi))
    };
    let advice = if length > hi {
        "use more spheres or a larger diameter"
    } else {
        "use a smaller diameter"
    };
    format!(
        "{} {range}; {} mm is out of reach — {advice}",
        chain_words(spheres, diameter),
        mm(length)
    )
}

fn volume_message(spheres: usize, diameter: f64, volume: f64) -> String {
    let one = PI * diameter.powi(3) / 6.0;
    let (lo, hi) = (one, spheres as f64 * one);
    let range = if spheres == 1 {
        format!("holds {} mm³", mm3(lo))
    } else if volume > hi {
        format!("holds {}–{} mm³ (touching spheres)", mm3(lo), mm3(hi))
    } else {
        format!("holds {}–{} mm³ (coincident spheres)", mm3(lo), mm3(hi))
    };
    let advice = if volume > hi {
        "use more spheres or a larger diameter"
    } else {
        "use a smaller diameter"
    };
    format!(
        "{} {range}; {} mm³ is out of reach — {advice}",
        chain_words(spheres, diameter),
        mm3(volume)
    )
}

fn check_chain(spheres: usize, diameter: f64) -> Result<(), PelletError> {
    if spheres == 0 {
        return Err(PelletError::NoSpheres);
    }
    if !(diameter.is_finite() && diameter > 0.0) {
        return Err(PelletError::InvalidDiameter { diameter });
    }
    Ok(())
}

impl PelletChain {
    /// The chain of `spheres` spheres of diameter `sphere_diameter` [m] whose length
    /// `L = (n − 1)s + d` is `length` [m]: `s = (L − d)/(n − 1)`.
    ///
    /// # Errors
    /// [`PelletError::LengthOutOfReach`] unless `d ≤ L ≤ n d` (0 ≤ s ≤ d; one sphere: `L = d`),
    /// the message giving the reachable range in mm; [`PelletError::NoSpheres`],
    /// [`PelletError::InvalidDiameter`], [`PelletError::InvalidLength`] for bad input.
    pub fn with_length(
        spheres: usize,
        sphere_diameter: f64,
        length: f64,
    ) -> Result<Self, PelletError> {
        check_chain(spheres, sphere_diameter)?;
        if !(length.is_finite() && length > 0.0) {
            return Err(PelletError::InvalidLength { length });
        }
        let d = sphere_diameter;
        let out = || PelletError::LengthOutOfReach {
            spheres,
            sphere_diameter,
            length,
        };
        let slack = REACH_SLACK * spheres as f64 * d;
        if spheres == 1 {
            return if (length - d).abs() <= 1e-9 * d {
                Ok(Self {
                    spheres,
                    sphere_diameter,
                    spacing: 0.0,
                })
            } else {
                Err(out())
            };
        }
        if length < d - slack || length > spheres as f64 * d + slack {
            return Err(out());
        }
        let spacing = ((length - d) / (spheres - 1) as f64).clamp(0.0, d);
        Ok(Self {
            spheres,
            sphere_diameter,
            spacing,
        })
    }

    /// The chain of `spheres` spheres of diameter `sphere_diameter` [m] whose union volume is
    /// `volume` [m³], the spacing found by bisection on the exact union volume over `[0, d]`
    /// (where it rises monotonically, see the module documentation).
    ///
    /// # Errors
    /// [`PelletError::VolumeOutOfReach`] unless `V₁ ≤ V ≤ n V₁` with `V₁ = πd³/6` (one sphere:
    /// `V = V₁`), the message giving the reachable range in mm³; [`PelletError::NoSpheres`],
    /// [`PelletError::InvalidDiameter`], [`PelletError::InvalidVolume`] for bad input.
    pub fn with_volume(
        spheres: usize,
        sphere_diameter: f64,
        volume: f64,
    ) -> Result<Self, PelletError> {
        check_chain(spheres, sphere_diameter)?;
        if !(volume.is_finite() && volume > 0.0) {
            return Err(PelletError::InvalidVolume { volume });
        }
        let d = sphere_diameter;
        let one = PI * d.powi(3) / 6.0;
        let out = || PelletError::VolumeOutOfReach {
            spheres,
            sphere_diameter,
            volume,
        };
        let chain = |spacing| Self {
            spheres,
            sphere_diameter,
            spacing,
        };
        if spheres == 1 {
            return if (volume - one).abs() <= 1e-9 * one {
                Ok(chain(0.0))
            } else {
                Err(out())
            };
        }
        let slack = REACH_SLACK * spheres as f64 * one;
        if volume < one - slack || volume > spheres as f64 * one + slack {
            return Err(out());
        }
        let (mut lo, mut hi) = (0.0, d);
        // 64 halvings take the bracket below f64 resolution of d; stop earlier when it collapses.
        for _ in 0..64 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if chain(mid).volume()? < volume {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(chain(0.5 * (lo + hi)))
    }

    /// Sphere centres and radii `(centre [m], radius [m])`, along x and centred at the origin:
    /// `x_i = (i − (n − 1)/2)·s`.
    pub fn sphere_centres(&self) -> Vec<(DVec3, f64)> {
        let r = 0.5 * self.sphere_diameter;
        let half = 0.5 * self.spheres.saturating_sub(1) as f64;
        (0..self.spheres)
            .map(|i| (DVec3::new((i as f64 - half) * self.spacing, 0.0, 0.0), r))
            .collect()
    }

    /// Chain length tip to tip, `L = (n − 1)·s + d` (one sphere: `d`) [m].
    pub fn length(&self) -> f64 {
        self.spheres.saturating_sub(1) as f64 * self.spacing + self.sphere_diameter
    }

    /// Volume of the union of the spheres (overlaps counted once) [m³].
    ///
    /// # Errors
    /// [`PelletError::NoSpheres`] or [`PelletError::InvalidDiameter`] for a chain built by hand
    /// with bad fields.
    pub fn volume(&self) -> Result<f64, PelletError> {
        Ok(self.mass_properties()?.volume)
    }

    /// Mass properties (per unit density) of the union of the spheres, see
    /// [`union_of_spheres`].
    ///
    /// # Errors
    /// As [`Self::volume`].
    pub fn mass_properties(&self) -> Result<MassProperties, PelletError> {
        check_chain(self.spheres, self.sphere_diameter)?;
        if !self.spacing.is_finite() {
            return Err(PelletError::InvalidLength {
                length: self.length(),
            });
        }
        Ok(union_of_spheres(&self.sphere_centres())?)
    }
}

/// Which mass and inertia a pellet class is simulated with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MassModel {
    /// Mass and inertia of the union of the chain's spheres (what the contact geometry holds).
    #[default]
    SphereUnion,
    /// Mass and inertia of the real pellet: a solid cylinder of the pellet diameter and the class
    /// volume, with the chain's length.
    SolidCylinder,
}

/// One pellet class: a chain matched to the real pellet's length, and two candidate mass models.
///
/// Both mass properties are in the chain's frame: centred at the origin, axis along x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperClass {
    /// The sphere chain (contact geometry).
    pub chain: PelletChain,
    /// Nominal class volume, the volume of the real pellet [m³].
    pub nominal_volume: f64,
    /// Mass properties (per unit density) of the union of the chain's spheres.
    pub union: MassProperties,
    /// Mass properties (per unit density) of the solid cylinder of diameter `pellet_diameter`
    /// and the nominal volume, whose length is the chain's.
    pub cylinder: MassProperties,
}

impl PaperClass {
    /// The class whose chain of `spheres` spheres of diameter `sphere_diameter` [m] has the
    /// length of a solid cylinder of diameter `pellet_diameter` [m] and volume `nominal_volume`
    /// [m³]: `L = V / (π (D/2)²)`.
    ///
    /// # Errors
    /// [`PelletError::ClassOutOfReach`] when that length would need a spacing outside `[0, d]`
    /// (spheres apart, or negative spacing); other variants for bad input.
    pub fn length_matched(
        spheres: usize,
        sphere_diameter: f64,
        pellet_diameter: f64,
        nominal_volume: f64,
    ) -> Result<Self, PelletError> {
        check_chain(spheres, sphere_diameter)?;
        if !(nominal_volume.is_finite() && nominal_volume > 0.0) {
            return Err(PelletError::InvalidVolume {
                volume: nominal_volume,
            });
        }
        if !(pellet_diameter.is_finite() && pellet_diameter > 0.0) {
            return Err(PelletError::InvalidDiameter {
                diameter: pellet_diameter,
            });
        }
        let a = 0.5 * pellet_diameter;
        let length = nominal_volume / (PI * a * a);
        let chain =
            PelletChain::with_length(spheres, sphere_diameter, length).map_err(|e| match e {
                PelletError::LengthOutOfReach { .. } => PelletError::ClassOutOfReach {
                    nominal_volume,
                    pellet_diameter,
                    length,
                    spheres,
                    sphere_diameter,
                },
                other => other,
            })?;
        Ok(Self {
            chain,
            nominal_volume,
            union: chain.mass_properties()?,
            cylinder: solid_cylinder(pellet_diameter, length)?,
        })
    }

    /// Union volume over nominal volume [dimensionless].
    pub fn volume_fraction(&self) -> f64 {
        self.union.volume / self.nominal_volume
    }

    /// The mass properties (per unit density) of the chosen model.
    pub fn mass_properties(&self, model: MassModel) -> &MassProperties {
        match model {
            MassModel::SphereUnion => &self.union,
            MassModel::SolidCylinder => &self.cylinder,
        }
    }
}

/// The paper's six pellet classes (§2.3.2): 2, 3, 4, 5, 7, 8 spheres of 6 mm, nominal volumes
/// 250, 350, 450, 550, 650, 750 mm³, each chain matched to the length of a 6.08 mm solid cylinder
/// of the class volume (`L = V/(π·(3.04 mm)²)`); see [`PaperClass::length_matched`]. The unions
/// hold about 73–84 % of the class volumes (`pellet-paper.md`).
///
/// # Errors
/// [`PelletError::ClassOutOfReach`] if a class could not be matched (does not happen for the
/// paper's values).
pub fn paper_classes() -> Result<Vec<PaperClass>, PelletError> {
    PAPER_CLASSES
        .iter()
        .map(|&(n, v)| {
            PaperClass::length_matched(n, PAPER_SPHERE_DIAMETER, PAPER_PELLET_DIAMETER, v)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    /// Closed form of the module documentation: V = (4/3)πR³ + (n − 1)π(R²s − s³/12).
    fn chain_volume(n: usize, d: f64, s: f64) -> f64 {
        let r = 0.5 * d;
        4.0 / 3.0 * PI * r.powi(3) + (n - 1) as f64 * PI * (r * r * s - s.powi(3) / 12.0)
    }

    #[test]
    fn geometry() {
        let c = PelletChain {
            spheres: 4,
            sphere_diameter: 6e-3,
            spacing: 3e-3,
        };
        assert!((c.length() - 15e-3).abs() < 1e-15);
        for (s, x) in c
            .sphere_centres()
            .iter()
            .zip([-4.5e-3, -1.5e-3, 1.5e-3, 4.5e-3])
        {
            assert!((s.0 - DVec3::new(x, 0.0, 0.0)).length() < 1e-15);
        }
        assert!(c.sphere_centres().iter().all(|s| s.1 == 3e-3));
        let one = PelletChain {
            spheres: 1,
            sphere_diameter: 6e-3,
            spacing: 2e-3,
        };
        assert_eq!(one.length(), 6e-3);
        assert_eq!(one.sphere_centres(), vec![(DVec3::ZERO, 3e-3)]);
    }

    /// Union volume equals the closed form (n = 5, r = s = 3 mm: 5πr³).
    #[test]
    fn volume_matches_closed_form() {
        for n in [2, 3, 5, 8] {
            for s in [0.0, 0.5e-3, 1.7e-3, 3e-3, 4.4e-3, 6e-3] {
                let c = PelletChain {
                    spheres: n,
                    sphere_diameter: 6e-3,
                    spacing: s,
                };
                assert!(rel(c.volume().unwrap(), chain_volume(n, 6e-3, s)) < 1e-12);
            }
        }
        let c = PelletChain {
            spheres: 5,
            sphere_diameter: 6e-3,
            spacing: 3e-3,
        };
        assert!(rel(c.volume().unwrap(), 5.0 * PI * 27e-9) < 1e-12);
    }

    #[test]
    fn with_length_round_trips() {
        for (n, l) in [(2, 8.6e-3), (3, 12e-3), (8, 25.8e-3), (4, 6e-3), (4, 24e-3)] {
            let c = PelletChain::with_length(n, 6e-3, l).unwrap();
            assert!(rel(c.length(), l) < 1e-14, "{n} {l}");
            assert!((0.0..=6e-3).contains(&c.spacing));
        }
        let c = PelletChain::with_length(1, 6e-3, 6e-3).unwrap();
        assert_eq!(c.spacing, 0.0);
    }

    #[test]
    fn with_volume_round_trips() {
        for (n, v) in [
            (2, 150e-9),
            (3, 300e-9),
            (5, 424e-9),
            (8, 750e-9),
            (8, 904e-9),
        ] {
            let c = PelletChain::with_volume(n, 6e-3, v).unwrap();
            assert!(rel(c.volume().unwrap(), v) < 1e-9, "{n} {v}");
            assert!(rel(chain_volume(n, 6e-3, c.spacing), v) < 1e-9);
        }
        // The ends of the range. V is flat at s = d (dV/ds = 0 there, V(d) − V(d − ε) ≈
        // (n − 1)πRε²/2), so a volume exact to rounding pins the spacing to about √ε_mach.
        let one = PI * 216e-9 / 6.0;
        let c = PelletChain::with_volume(3, 6e-3, 3.0 * one).unwrap();
        assert!(rel(c.volume().unwrap(), 3.0 * one) < 1e-12);
        assert!(rel(c.spacing, 6e-3) < 1e-6);
        let c = PelletChain::with_volume(3, 6e-3, one).unwrap();
        assert!(c.spacing < 1e-9);
        let c = PelletChain::with_volume(1, 6e-3, one).unwrap();
        assert_eq!(c.spacing, 0.0);
        // §8.1: five 6 mm spheres holding 5πr³ are 3 mm apart.
        let c = PelletChain::with_volume(5, 6e-3, 5.0 * PI * 27e-9).unwrap();
        assert!(rel(c.spacing, 3e-3) < 1e-9);
    }

    #[test]
    fn unreachable_targets_give_the_range() {
        let e = PelletChain::with_volume(2, 6e-3, 250e-9).unwrap_err();
        assert!(matches!(e, PelletError::VolumeOutOfReach { .. }));
        assert_eq!(
            e.to_string(),
            "a chain of 2 spheres of diameter 6 mm holds 113.1–226.2 mm³ (touching spheres); \
             250 mm³ is out of reach — use more spheres or a larger diameter"
        );
        let e = PelletChain::with_volume(3, 6e-3, 100e-9).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a chain of 3 spheres of diameter 6 mm holds 113.1–339.3 mm³ (coincident spheres); \
             100 mm³ is out of reach — use a smaller diameter"
        );
        let e = PelletChain::with_length(2, 6e-3, 20e-3).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a chain of 2 spheres of diameter 6 mm is 6–12 mm long (touching spheres); \
             20 mm is out of reach — use more spheres or a larger diameter"
        );
        let e = PelletChain::with_length(1, 6.08e-3, 8e-3).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a single sphere of diameter 6.08 mm is 6.08 mm long; 8 mm is out of reach — use more \
             spheres or a larger diameter"
        );
        assert!(PelletChain::with_length(3, 6e-3, 5e-3).is_err());
        assert!(PelletChain::with_volume(1, 6e-3, 120e-9).is_err());
    }

    #[test]
    fn bad_input_is_an_error() {
        assert_eq!(
            PelletChain::with_length(0, 6e-3, 6e-3),
            Err(PelletError::NoSpheres)
        );
        assert!(matches!(
            PelletChain::with_length(2, -6e-3, 6e-3),
            Err(PelletError::InvalidDiameter { .. })
        ));
        assert!(matches!(
            PelletChain::with_volume(2, f64::NAN, 1e-7),
            Err(PelletError::InvalidDiameter { .. })
        ));
        assert!(matches!(
            PelletChain::with_length(2, 6e-3, f64::INFINITY),
            Err(PelletError::InvalidLength { .. })
        ));
        assert!(matches!(
            PelletChain::with_volume(2, 6e-3, -1.0),
            Err(PelletError::InvalidVolume { .. })
        ));
        let bad = PelletChain {
            spheres: 0,
            sphere_diameter: 6e-3,
            spacing: 1e-3,
        };
        assert_eq!(bad.volume(), Err(PelletError::NoSpheres));
        let bad = PelletChain {
            spheres: 2,
            sphere_diameter: 0.0,
            spacing: 1e-3,
        };
        assert!(bad.volume().is_err());
        let bad = PelletChain {
            spheres: 2,
            sphere_diameter: 6e-3,
            spacing: f64::NAN,
        };
        assert!(bad.volume().is_err());
    }

    /// pellet-paper.md: length-matched chains hold 73–84 % of the class volume; checked in
    /// 0.70–0.90. The table is printed (`cargo test -- --nocapture`).
    #[test]
    fn paper_classes_table() {
        let classes = paper_classes().unwrap();
        assert_eq!(classes.len(), 6);
        println!(" n  spacing/mm  length/mm  union/mm³  class/mm³  fraction");
        for (c, &(n, v)) in classes.iter().zip(&PAPER_CLASSES) {
            let f = c.volume_fraction();
            println!(
                "{:2}  {:10.4}  {:9.4}  {:9.2}  {:9.0}  {:8.4}",
                c.chain.spheres,
                c.chain.spacing * 1e3,
                c.chain.length() * 1e3,
                c.union.volume * 1e9,
                c.nominal_volume * 1e9,
                f
            );
            assert_eq!(c.chain.spheres, n);
            assert_eq!(c.nominal_volume, v);
            assert!((0.70..=0.90).contains(&f), "{f}");
            assert!(c.chain.spacing > 0.0 && c.chain.spacing < PAPER_SPHERE_DIAMETER);
            // The cylinder holds the class volume and has the chain's length.
            assert!(rel(c.cylinder.volume, v) < 1e-12);
            let a = 0.5 * PAPER_PELLET_DIAMETER;
            assert!(rel(v / (PI * a * a), c.chain.length()) < 1e-12);
            assert!(rel(c.union.volume, chain_volume(n, 6e-3, c.chain.spacing)) < 1e-12);
            assert_eq!(c.mass_properties(MassModel::SolidCylinder), &c.cylinder);
            assert_eq!(c.mass_properties(MassModel::default()), &c.union);
            // Both share the chain's frame: centre at the origin, axis along x.
            assert!(c.union.centre.length() < 1e-15);
            assert!(c.union.inertia.x_axis.x < c.union.inertia.y_axis.y);
        }
    }

    #[test]
    fn class_out_of_reach_is_an_error() {
        // 750 mm³ as a 2-sphere chain would need the spheres apart.
        let e = PaperClass::length_matched(2, 6e-3, 6.08e-3, 750e-9).unwrap_err();
        assert!(matches!(e, PelletError::ClassOutOfReach { .. }));
        assert_eq!(
            e.to_string(),
            "the 750 mm³ class needs a chain 25.83 mm long (a solid cylinder of diameter 6.08 mm \
             and that volume), but a chain of 2 spheres of diameter 6 mm is 6–12 mm long \
             (touching spheres); 25.83 mm is out of reach — use more spheres or a larger diameter"
        );
        // A class shorter than one sphere would need a negative spacing.
        let e = PaperClass::length_matched(3, 6e-3, 6.08e-3, 100e-9).unwrap_err();
        assert!(matches!(e, PelletError::ClassOutOfReach { .. }));
    }
}
