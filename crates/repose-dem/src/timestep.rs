//! Time-step criteria.
//!
//! Rayleigh time (LIGGGHTS `fix check/timestep/gran`; EDEM "Selecting a time step"; checked in
//! docs/validation.md, Tier 1): `T_R = π·R·sqrt(ρ/G)/(0.1631·ν + 0.8766)`, `G = E/(2(1 + ν))`,
//! for the smallest sphere of each material. EDEM's normal range is 10–40 % of T_R (20 %
//! recommended for dense packings); repose's `"auto"` step is a fraction (default 0.2) of the
//! smallest T_R.
//!
//! Hertz contact duration (Hertz theory; LIGGGHTS' "Hertz time" rounds the constant to 2.87):
//! `t_c = 2.868266·(m*²/(R*·E*²·v))^{1/5}`.

use crate::material::Material;

/// Rayleigh time of a sphere of `radius` [m] of `material` [s].
pub fn rayleigh_time(material: &Material, radius: f64) -> f64 {
    std::f64::consts::PI * radius * (material.density / material.shear_modulus()).sqrt()
        / (0.1631 * material.poisson_ratio + 0.8766)
}

/// Duration of an elastic Hertz impact at relative normal speed `speed` [s].
pub fn hertz_contact_time(
    effective_mass: f64,
    effective_radius: f64,
    effective_young_modulus: f64,
    speed: f64,
) -> f64 {
    2.868_266
        * (effective_mass.powi(2) / (effective_radius * effective_young_modulus.powi(2) * speed))
            .powf(0.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The formula above for Chung & Ooi's materials: the Rayleigh time of glass (E 48 GPa,
    /// ν 0.2, ρ 2800) spheres of R = 10 mm is 1.293e-5 s; of Al oxide (380 GPa, 0.23, 4000)
    /// spheres of R = 2.5 mm 1.383e-6 s.
    #[test]
    fn rayleigh_time_reference_values() {
        let glass = Material {
            name: "glass".into(),
            density: 2800.0,
            young_modulus: 4.8e10,
            poisson_ratio: 0.2,
        };
        assert!((rayleigh_time(&glass, 0.01) / 1.293e-5 - 1.0).abs() < 1e-3);
        let alumina = Material {
            name: "alumina".into(),
            density: 4000.0,
            young_modulus: 3.8e11,
            poisson_ratio: 0.23,
        };
        assert!((rayleigh_time(&alumina, 2.5e-3) / 1.383e-6 - 1.0).abs() < 1e-3);
    }

    /// Chung & Ooi (2011) test 1, glass, by Hertz theory: t_c = 4.0340e-5 s.
    #[test]
    fn hertz_contact_time_reference_value() {
        let t = hertz_contact_time(5.8643e-3, 5e-3, 2.5e10, 20.0);
        assert!((t / 4.0340e-5 - 1.0).abs() < 1e-4);
    }
}
