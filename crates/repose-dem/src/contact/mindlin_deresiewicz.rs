//! Mindlin–Deresiewicz tangential force, the paper's eqs. 6–8.
//!
//! `F_s^e = −μ_s·F_n^e·[1 − (1 − min(δ_t, δ_t,max)/δ_t,max)^{3/2}]·t̂` (eq. 6, with the ratio
//! inside the power that the print dropped), `δ_t = |ξ|`, `t̂ = ξ/|ξ|`;
//! `δ_t,max = μ_s·δ_n·E*/(4G*)`, which for identical materials is the paper's eq. 8,
//! `μ_s(2 − ν)/(2(1 − ν))·δ_n`;
//! `F_s^d = −C_t·(6·μ_s·m*·F_n^e·sqrt(1 − min(δ_t, δ_t,max)/δ_t,max)/δ_t,max)^{1/2}·v_t` (eq. 7).
//! The tangent stiffness of eq. 6 at zero displacement is `3μ_sF_n^e/(2δ_t,max) = 8G*a`, the
//! no-slip stiffness, so the two laws agree for small displacements. This is the path-independent
//! (integral) form the paper writes; the loading/unloading memory of Thornton (1991) is not kept.
//! The total force is capped at `μ_s·F_n` (total normal force), and ξ is held at `δ_t,max`.

use glam::DVec3;

use super::hertz::NormalForce;
use super::{ContactInput, rotate_onto_plane};
use crate::material::PairProperties;

/// The tangential force on i [N]; updates the displacement `xi` [m].
#[inline(always)]
pub fn tangential_force(
    props: &PairProperties,
    input: &ContactInput,
    normal: &NormalForce,
    v_t: DVec3,
    damping: f64,
    xi: &mut DVec3,
) -> DVec3 {
    let mu = props.sliding_friction;
    let delta_max =
        mu * input.overlap * props.effective_young_modulus / (4.0 * props.effective_shear_modulus);
    *xi = rotate_onto_plane(*xi, input.normal) + v_t * input.dt;
    if delta_max <= 0.0 {
        *xi = DVec3::ZERO;
        return DVec3::ZERO;
    }
    let mut delta_t = xi.length();
    if delta_t > delta_max {
        *xi *= delta_max / delta_t;
        delta_t = delta_max;
    }
    let x = 1.0 - delta_t / delta_max;
    let elastic_magnitude = mu * normal.elastic * (1.0 - x * x.sqrt());
    let elastic = if delta_t > 0.0 {
        -elastic_magnitude / delta_t * *xi
    } else {
        DVec3::ZERO
    };
    let gamma =
        damping * (6.0 * mu * input.effective_mass * normal.elastic * x.sqrt() / delta_max).sqrt();
    let trial = elastic - gamma * v_t;
    let limit = mu * normal.total;
    let t2 = trial.length_squared();
    if t2 > limit * limit {
        trial * (limit / t2.sqrt())
    } else {
        trial
    }
}

#[cfg(test)]
mod tests {
    use super::super::hertz::normal_force;
    use super::super::test_support::*;
    use super::*;

    /// For identical materials δ_t,max = μ·δ_n·(2 − ν)/(2(1 − ν)) (paper eq. 8),
    /// and the force reaches μ·F_n exactly there.
    #[test]
    fn full_sliding_at_delta_t_max() {
        let p = glass_pair(1.0, 0.3, 0.0);
        let i = input(1e-6, DVec3::ZERO);
        let n = normal_force(&p, &i, 0.0);
        let nu: f64 = 0.2;
        let dmax = 0.3 * 1e-6 * (2.0 - nu) / (2.0 * (1.0 - nu));
        let mut xi = DVec3::new(dmax * (1.0 - 1e-12), 0.0, 0.0);
        let f = tangential_force(&p, &i, &n, DVec3::ZERO, 0.0, &mut xi);
        assert!((f.length() - 0.3 * n.elastic).abs() < 1e-6 * n.elastic);
        // Half way: μF_n(1 − 0.5^{3/2}).
        let mut xi = DVec3::new(0.5 * dmax, 0.0, 0.0);
        let f = tangential_force(&p, &i, &n, DVec3::ZERO, 0.0, &mut xi);
        let expected = 0.3 * n.elastic * (1.0 - 0.5f64.powf(1.5));
        assert!((f.x + expected).abs() < 1e-9 * expected);
    }

    #[test]
    fn small_displacement_stiffness_equals_no_slip() {
        let p = glass_pair(1.0, 0.3, 0.0);
        let i = input(1e-6, DVec3::ZERO);
        let n = normal_force(&p, &i, 0.0);
        let d = 1e-14;
        let mut xi = DVec3::new(d, 0.0, 0.0);
        let f = tangential_force(&p, &i, &n, DVec3::ZERO, 0.0, &mut xi);
        let s_t = 8.0 * p.effective_shear_modulus * n.contact_radius;
        assert!((-f.x / d - s_t).abs() < 1e-4 * s_t);
    }
}
