//! Constant directional rolling torque, the paper's eq. 9: `M_r = −μ_r·R_i·|F_n|·ω̂`.
//!
//! The codes read eq. 9 differently:
//! - EDEM "standard rolling friction": ω̂ is the unit angular velocity of *each body itself*, and
//!   `R_i` the distance from the contact point to that body's centre of mass; each body of the
//!   pair gets its own torque ([`RollingOmega::Own`]).
//! - LIGGGHTS `rolling_friction cdt` (Ai et al. 2011 type A): ω̂ is the unit *relative* angular
//!   velocity `ω_i − ω_j` projected on the contact plane, the lever is `R*` and `|F_n|` the elastic
//!   force only; i gets `−M`, j gets `+M` ([`RollingOmega::Relative`]).
//!
//! The lever and force parts are chosen by the caller; see [`super::RollingLever`].
//! A body at rest has no ω̂: the torque is zero there, and the model chatters around rest (Ai et
//! al. 2011), which is what EPSD avoids.

use glam::DVec3;

use super::{ContactInput, RollingOmega};
use crate::material::PairProperties;

/// Below this angular speed a body counts as not rotating [rad/s].
const OMEGA_EPSILON: f64 = 1e-12;

/// `w/|w|`, or zero below [`OMEGA_EPSILON`].
#[inline]
pub fn unit_or_zero(w: DVec3) -> DVec3 {
    let l = w.length();
    if l > OMEGA_EPSILON {
        w / l
    } else {
        DVec3::ZERO
    }
}

/// Rolling torques on i and j [N·m] for normal force magnitude `normal_force` [N].
#[inline(always)]
pub fn rolling_torque(
    props: &PairProperties,
    input: &ContactInput,
    normal_force: f64,
    omega: RollingOmega,
) -> (DVec3, DVec3) {
    let scale = props.rolling_friction * normal_force.max(0.0);
    match omega {
        RollingOmega::Own => {
            let ti = -scale * input.lever_i * input.omega_unit_i;
            let tj = if input.wall {
                DVec3::ZERO
            } else {
                -scale * input.lever_j * input.omega_unit_j
            };
            (ti, tj)
        }
        RollingOmega::Relative => {
            let n = input.normal;
            let w = input.omega_i - input.omega_j;
            let w_hat = unit_or_zero(w - w.dot(n) * n);
            let ti = -scale * input.lever_i * w_hat;
            let tj = if input.wall {
                DVec3::ZERO
            } else {
                scale * input.lever_j * w_hat
            };
            (ti, tj)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::*;

    #[test]
    fn own_reading_opposes_each_bodys_spin() {
        let p = glass_pair(0.5, 0.3, 0.1);
        let mut i = input(1e-6, DVec3::ZERO);
        i.omega_i = DVec3::new(0.0, 3.0, 0.0);
        i.omega_j = DVec3::new(0.0, 3.0, 0.0);
        i.omega_unit_i = DVec3::Y;
        i.omega_unit_j = DVec3::Y;
        let (ti, tj) = rolling_torque(&p, &i, 2.0, RollingOmega::Own);
        assert_eq!(ti, DVec3::new(0.0, -0.1 * 2.0 * 0.01, 0.0));
        assert_eq!(tj, ti);
        // Relative reading: no relative rotation, no torque.
        let (ti, tj) = rolling_torque(&p, &i, 2.0, RollingOmega::Relative);
        assert_eq!((ti, tj), (DVec3::ZERO, DVec3::ZERO));
    }

    #[test]
    fn relative_reading_ignores_twist_and_is_equal_and_opposite() {
        let p = glass_pair(0.5, 0.3, 0.1);
        let mut i = input(1e-6, DVec3::ZERO);
        i.lever_j = i.lever_i;
        i.omega_i = DVec3::new(1.0, 0.0, 5.0); // z is the normal: twist is dropped
        let (ti, tj) = rolling_torque(&p, &i, 1.0, RollingOmega::Relative);
        assert!((ti - DVec3::new(-0.1 * 0.01, 0.0, 0.0)).length() < 1e-15);
        assert_eq!(tj, -ti);
    }

    #[test]
    fn no_torque_at_rest_or_without_load() {
        let p = glass_pair(0.5, 0.3, 0.1);
        let i = input(1e-6, DVec3::ZERO);
        assert_eq!(
            rolling_torque(&p, &i, 1.0, RollingOmega::Own),
            (DVec3::ZERO, DVec3::ZERO)
        );
    }
}
