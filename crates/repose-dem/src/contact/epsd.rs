//! Elastic–plastic spring–dashpot rolling resistance (Ai, Chen, Rotter & Ooi 2011, Powder
//! Technol. 206:269, model type C), as implemented by LIGGGHTS `rolling_friction epsd`.
//!
//! - relative rolling velocity `ω_r = (ω_i − ω_j)` projected on the contact plane [rad/s];
//! - spring torque `M_k ← M_k − k_r·ω_r·dt`, `k_r = 2.25·k_n·μ_r²·R*²` with the Hertz secant
//!   stiffness `k_n = (4/3)E*·sqrt(R*δ)` [N·m/rad];
//! - limit `|M_k| ≤ M_m = μ_r·R*·|F_n|` (full mobilisation: the spring slips, no damping);
//! - dashpot `M_d = −C_r·ω_r`, `C_r = 2·η_r·sqrt(I_e·k_r)`, `I_e` the equivalent rolling inertia
//!   (harmonic combination of `I + mR²` of the two bodies).
//!
//! Unlike the constant torque, the spring holds a body at rest without chatter, so a static pile
//! can stand still.

use glam::DVec3;

use super::hertz::NormalForce;
use super::{ContactInput, rotate_onto_plane};
use crate::material::PairProperties;

/// Rolling torques on i and j [N·m]; updates the spring torque `m_k` [N·m].
#[inline(always)]
pub fn rolling_torque(
    props: &PairProperties,
    input: &ContactInput,
    normal: &NormalForce,
    damping_ratio: f64,
    m_k: &mut DVec3,
) -> (DVec3, DVec3) {
    let n = input.normal;
    let r = input.effective_radius;
    let mu_r = props.rolling_friction;
    let w = input.omega_i - input.omega_j;
    let w_r = w - w.dot(n) * n;
    let k_n = (4.0 / 3.0) * props.effective_young_modulus * normal.contact_radius;
    let k_r = 2.25 * k_n * (mu_r * r).powi(2);
    *m_k = rotate_onto_plane(*m_k, n) - k_r * w_r * input.dt;
    let limit = mu_r * r * normal.total.max(0.0);
    let m2 = m_k.length_squared();
    let torque = if m2 > limit * limit {
        *m_k *= limit / m2.sqrt();
        *m_k
    } else {
        let c_r = 2.0 * damping_ratio * (input.rolling_inertia * k_r).sqrt();
        *m_k - c_r * w_r
    };
    (torque, if input.wall { DVec3::ZERO } else { -torque })
}

#[cfg(test)]
mod tests {
    use super::super::hertz::normal_force;
    use super::super::test_support::*;
    use super::*;

    #[test]
    fn spring_builds_up_then_limits_at_mu_r_r_fn() {
        let p = glass_pair(1.0, 0.3, 0.1);
        let mut i = input(1e-6, DVec3::ZERO);
        i.omega_i = DVec3::new(0.0, 1.0, 0.0);
        i.dt = 1e-9;
        let n = normal_force(&p, &i, 0.0);
        let mut m = DVec3::ZERO;
        let (t1, t1j) = rolling_torque(&p, &i, &n, 0.0, &mut m);
        let k_n = 4.0 / 3.0 * p.effective_young_modulus * n.contact_radius;
        let k_r = 2.25 * k_n * (0.1f64 * 5e-3).powi(2);
        assert!((t1.y + k_r * 1e-9).abs() < 1e-9 * k_r * 1e-9);
        assert_eq!(t1j, -t1);
        i.dt = 1.0;
        let (t2, _) = rolling_torque(&p, &i, &n, 0.3, &mut m);
        assert!((t2.length() - 0.1 * 5e-3 * n.total).abs() < 1e-12);
    }
}
