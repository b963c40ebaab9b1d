//! EDEM's Hertz–Mindlin (no slip) tangential force with Coulomb limit.
//!
//! `F_t = −S_t·ξ − γ_t·v_t`, `S_t = 8G*·sqrt(R*·δ_n)`, `γ_t = 2·sqrt(5/6)·ζ·sqrt(S_t·m*)`,
//! capped at `μ_s·F_n` (Cundall & Strack 1979). ξ is the tangential spring displacement,
//! accumulated as `ξ += v_t·dt` after rotating the previous ξ onto the current tangent plane.
//! At the Coulomb limit the force is `μ_s·F_n` along the trial force and ξ is reset to the spring
//! displacement that carries that force (LAMMPS `pair granular`; LIGGGHTS `tangential history`).
//! Sources: EDEM help, "Hertz-Mindlin (no slip) model"; Mindlin (1949). Checked in
//! docs/validation.md, Tier 1.

use glam::DVec3;

use super::hertz::NormalForce;
use super::{ContactInput, rotate_onto_plane};
use crate::material::PairProperties;

/// The tangential force on i [N]; updates the spring displacement `xi` [m].
#[inline(always)]
pub fn tangential_force(
    props: &PairProperties,
    input: &ContactInput,
    normal: &NormalForce,
    v_t: DVec3,
    xi: &mut DVec3,
) -> DVec3 {
    let stiffness = 8.0 * props.effective_shear_modulus * normal.contact_radius;
    // 2·sqrt(5/6)·ζ·sqrt(S_t m*) = the normal dashpot × sqrt(S_t/S_n), without a square root.
    let gamma = normal.damping * props.tangential_to_normal_damping;
    *xi = rotate_onto_plane(*xi, input.normal) + v_t * input.dt;
    let trial = -stiffness * *xi - gamma * v_t;
    coulomb_cap(trial, props.sliding_friction * normal.total, stiffness, xi)
}

/// Caps a trial tangential force at `limit`; at the cap, resets the spring displacement so that the
/// spring alone carries the capped force (the dashpot is dropped while sliding).
#[inline]
pub(crate) fn coulomb_cap(trial: DVec3, limit: f64, stiffness: f64, xi: &mut DVec3) -> DVec3 {
    let t2 = trial.length_squared();
    if t2 <= limit * limit {
        return trial;
    }
    let capped = if t2 > 0.0 {
        trial * (limit / t2.sqrt())
    } else {
        DVec3::ZERO
    };
    *xi = if stiffness > 0.0 {
        -capped / stiffness
    } else {
        DVec3::ZERO
    };
    capped
}

#[cfg(test)]
mod tests {
    use super::super::hertz::normal_force;
    use super::super::test_support::*;
    use super::*;

    #[test]
    fn stiffness_is_eight_g_star_a_and_force_opposes_displacement() {
        let p = glass_pair(1.0, 10.0, 0.0);
        let mut i = input(1e-6, DVec3::ZERO);
        i.dt = 1.0;
        let n = normal_force(&p, &i, 0.0);
        let mut xi = DVec3::ZERO;
        let v_t = DVec3::new(1e-9, 0.0, 0.0);
        let f = tangential_force(&p, &i, &n, v_t, &mut xi);
        let s_t = 8.0 * p.effective_shear_modulus * (5e-3f64 * 1e-6).sqrt();
        // ζ = 0 for e = 1, so the force is the spring alone.
        assert!((f.x + s_t * 1e-9).abs() < 1e-9 * s_t * 1e-9);
        assert_eq!(f.y, 0.0);
    }

    #[test]
    fn coulomb_cap_holds_and_resets_spring() {
        let p = glass_pair(0.5, 0.3, 0.0);
        let i = input(1e-6, DVec3::ZERO);
        let n = normal_force(&p, &i, 0.0);
        let mut xi = DVec3::new(1.0, 0.0, 0.0); // far beyond sliding
        let f = tangential_force(&p, &i, &n, DVec3::ZERO, &mut xi);
        assert!((f.length() - 0.3 * n.total).abs() < 1e-12 * n.total);
        let s_t = 8.0 * p.effective_shear_modulus * n.contact_radius;
        assert!((xi.length() * s_t - 0.3 * n.total).abs() < 1e-9 * n.total);
    }
}
