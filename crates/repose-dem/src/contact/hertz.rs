//! Hertz normal contact with the EDEM/Tsuji viscous dashpot.
//!
//! `F_n^e = (4/3)·E*·sqrt(R*)·δ_n^{3/2}` (the paper's eq. 1; Hertz 1882),
//! `F_n^d = 2·sqrt(5/6)·ζ·sqrt(S_n·m*)·(−v_n)`, `S_n = 2E*·sqrt(R*·δ_n)` (eq. 2, see
//! [`super::damping`]), with `v_n` the normal relative velocity (negative on approach).
//! The total `F_n = F_n^e + F_n^d` is kept ≥ 0 unless attractive damping is allowed.

use super::ContactInput;
use crate::material::PairProperties;

/// Normal force parts of one contact [N].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalForce {
    /// Elastic Hertz force `F_n^e` [N].
    pub elastic: f64,
    /// Total normal force along the normal (elastic + damping, clamped at 0 by default) [N].
    pub total: f64,
    /// Normal tangent stiffness `S_n = dF_n^e/dδ = 2E*·sqrt(R*δ)` [N/m].
    pub stiffness: f64,
    /// Contact radius `a = sqrt(R*·δ)` [m].
    pub contact_radius: f64,
    /// Normal dashpot coefficient `γ_n` [N·s/m].
    pub damping: f64,
}

/// The Hertz normal force for `v_n` = relative normal velocity of i with respect to j [m/s].
#[inline(always)]
pub fn normal_force(props: &PairProperties, input: &ContactInput, v_n: f64) -> NormalForce {
    let e = props.effective_young_modulus;
    let a = (input.effective_radius * input.overlap).sqrt();
    let elastic = (4.0 / 3.0) * e * a * input.overlap;
    let stiffness = 2.0 * e * a;
    let gamma = 2.0
        * (5.0f64 / 6.0).sqrt()
        * props.damping_ratio
        * (stiffness * input.effective_mass).sqrt();
    let raw = elastic - gamma * v_n;
    NormalForce {
        elastic,
        total: if props.clamp_normal_force {
            raw.max(0.0)
        } else {
            raw
        },
        stiffness,
        contact_radius: a,
        damping: gamma,
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::*;
    use glam::DVec3;

    #[test]
    fn hertz_force_formula_and_zero_at_zero_overlap() {
        let p = glass_pair(1.0, 0.0, 0.0);
        let i = input(1e-5, DVec3::ZERO);
        let f = normal_force(&p, &i, 0.0);
        // E* = E / (2(1 − ν²)) = 2.5e10 Pa for glass (paper eq. 3).
        let expected = 4.0 / 3.0 * 2.5e10 * (5e-3f64).sqrt() * (1e-5f64).powf(1.5);
        assert!((f.elastic - expected).abs() < 1e-9 * expected);
        assert_eq!(normal_force(&p, &input(0.0, DVec3::ZERO), 0.0).total, 0.0);
    }

    #[test]
    fn damping_opposes_approach_and_clamp_forbids_pull() {
        let p = glass_pair(0.5, 0.0, 0.0);
        let i = input(1e-6, DVec3::ZERO);
        let approaching = normal_force(&p, &i, -5.0);
        assert!(approaching.total > approaching.elastic);
        let separating = normal_force(&p, &i, 50.0);
        assert_eq!(separating.total, 0.0);
    }
}
