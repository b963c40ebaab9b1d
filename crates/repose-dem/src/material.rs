//! Materials and the per-pair contact properties resolved from them before the time loop.
//!
//! Effective properties of a contact between bodies i and j (Hertz 1882; Mindlin 1949; as used by
//! EDEM's Hertz–Mindlin model and LIGGGHTS `global_properties.cpp`):
//! - `1/E* = (1 − ν_i²)/E_i + (1 − ν_j²)/E_j`
//! - `1/G* = 2(2 − ν_i)(1 + ν_i)/E_i + 2(2 − ν_j)(1 + ν_j)/E_j`
//!
//! For identical materials these reduce to the paper's eq. 3, `E* = E/(2(1 − ν²))`. A rigid wall
//! is not special-cased: a wall's material enters through its own E and ν, exactly as in EDEM.

use crate::contact::damping;
use crate::ids::MaterialId;

/// A bulk material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name as given in the case file.
    pub name: String,
    /// Density [kg/m³].
    pub density: f64,
    /// Young's modulus [Pa].
    pub young_modulus: f64,
    /// Poisson ratio [-].
    pub poisson_ratio: f64,
}

impl Material {
    /// Shear modulus `G = E / (2(1 + ν))` [Pa].
    pub fn shear_modulus(&self) -> f64 {
        self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// The per-pair interaction coefficients of the case file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interaction {
    /// Coefficient of restitution, (0, 1] [-].
    pub restitution: f64,
    /// Coulomb sliding friction coefficient μ_s [-].
    pub sliding_friction: f64,
    /// Rolling friction coefficient μ_r (dimensionless, the paper's eq. 9) [-].
    pub rolling_friction: f64,
}

/// Everything a contact law needs about a material pair, resolved once.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairProperties {
    /// Effective Young's modulus E* [Pa].
    pub effective_young_modulus: f64,
    /// Effective shear modulus G* [Pa].
    pub effective_shear_modulus: f64,
    /// Damping ratio ζ ≥ 0 of the normal (and no-slip tangential) dashpot, chosen so that a binary
    /// impact rebounds with the input restitution [-].
    pub damping_ratio: f64,
    /// Restitution coefficient the damping was derived from [-].
    pub restitution: f64,
    /// Sliding friction μ_s [-].
    pub sliding_friction: f64,
    /// Rolling friction μ_r [-].
    pub rolling_friction: f64,
    /// Keep the total normal force non-negative (no pull at the end of a contact).
    pub clamp_normal_force: bool,
    /// `sqrt(S_t/S_n) = sqrt(4G*/E*)`: the no-slip tangential dashpot is this times the normal one.
    pub tangential_to_normal_damping: f64,
}

/// Dense symmetric table of [`PairProperties`] indexed by two material ids.
#[derive(Clone, Debug, Default)]
pub struct PairTable {
    count: usize,
    entries: Vec<PairProperties>,
    defined: Vec<bool>,
}

impl PairTable {
    /// An empty table for `count` materials; every pair must then be [`set`](Self::set).
    pub fn new(count: usize) -> Self {
        Self {
            count,
            entries: vec![PairProperties::default(); count * count],
            defined: vec![false; count * count],
        }
    }

    /// Number of materials.
    pub fn material_count(&self) -> usize {
        self.count
    }

    /// Resolves the properties of the pair (a, b) from the two materials and their interaction.
    /// `attractive_damping_allowed` selects the restitution-to-damping mapping (see
    /// [`damping::damping_ratio_for_restitution`]).
    pub fn set(
        &mut self,
        a: MaterialId,
        b: MaterialId,
        ma: &Material,
        mb: &Material,
        interaction: &Interaction,
        attractive_damping_allowed: bool,
    ) {
        let inv_e = (1.0 - ma.poisson_ratio.powi(2)) / ma.young_modulus
            + (1.0 - mb.poisson_ratio.powi(2)) / mb.young_modulus;
        let inv_g = 2.0 * (2.0 - ma.poisson_ratio) * (1.0 + ma.poisson_ratio) / ma.young_modulus
            + 2.0 * (2.0 - mb.poisson_ratio) * (1.0 + mb.poisson_ratio) / mb.young_modulus;
        let p = PairProperties {
            effective_young_modulus: 1.0 / inv_e,
            effective_shear_modulus: 1.0 / inv_g,
            damping_ratio: damping::damping_ratio_for_restitution(
                interaction.restitution,
                attractive_damping_allowed,
            ),
            restitution: interaction.restitution,
            sliding_friction: interaction.sliding_friction,
            rolling_friction: interaction.rolling_friction,
            clamp_normal_force: !attractive_damping_allowed,
            tangential_to_normal_damping: (4.0 * inv_e / inv_g).sqrt(),
        };
        let (i, j) = (a.0 as usize, b.0 as usize);
        self.entries[i * self.count + j] = p;
        self.entries[j * self.count + i] = p;
        self.defined[i * self.count + j] = true;
        self.defined[j * self.count + i] = true;
    }

    /// Whether the pair (a, b) was set.
    pub fn is_defined(&self, a: MaterialId, b: MaterialId) -> bool {
        self.defined[a.0 as usize * self.count + b.0 as usize]
    }

    /// The properties of the pair (a, b).
    #[inline]
    pub fn get(&self, a: u16, b: u16) -> &PairProperties {
        &self.entries[a as usize * self.count + b as usize]
    }
}
