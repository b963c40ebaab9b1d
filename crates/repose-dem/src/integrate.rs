//! Time integration of rigid bodies: velocity Verlet for translation (as LIGGGHTS `fix nve/sphere`:
//! half kick, drift, forces, half kick) and, for rotation, a half kick of the angular momentum
//! followed by the free-rotation splitting of Dullweber, Leimkuhler & McLachlan (1997), J. Chem.
//! Phys. 107:5840 ("Symplectic splitting methods for rigid body molecular dynamics"), the
//! scheme behind LIGGGHTS' symplectic superquadric integrator (Miller et al. 2002 "NO_SQUISH").
//!
//! The free rotation over a step `h` is the symmetric sequence of exact rotations about the body's
//! principal axes x(h/2), y(h/2), z(h), y(h/2), x(h/2). Each sub-rotation is exact, so |L| is
//! conserved to rounding and the scheme is symplectic and time-reversible; the energy error stays
//! bounded (O(h²)) for torque-free motion. A body with isotropic inertia (a sphere) rotates by
//! the exact exponential `q ← exp(ωh/2)·q` instead. Orientations are renormalised every step.

use glam::{DQuat, DVec3};

/// Angular velocity (world frame) from the angular momentum `l` (world frame) [rad/s].
#[inline]
pub fn angular_velocity(q: DQuat, inertia: DVec3, l: DVec3) -> DVec3 {
    q * ((q.conjugate() * l) / inertia)
}

/// Advances orientation `q` over `h` [s] under torque-free motion with angular momentum `l`
/// (world frame), principal moments `inertia` [kg·m²]. Returns the new orientation.
#[inline]
pub fn rotate(q: DQuat, inertia: DVec3, l: DVec3, h: f64, isotropic: bool) -> DQuat {
    if isotropic {
        let w = l / inertia.x;
        let angle = w.length() * h;
        if angle == 0.0 {
            return q;
        }
        return (DQuat::from_axis_angle(w / w.length(), angle) * q).normalize();
    }
    let mut q = q;
    let mut lb = q.conjugate() * l;
    let sub = |axis: usize, h: f64, q: &mut DQuat, lb: &mut DVec3| {
        let (i, e) = match axis {
            0 => (inertia.x, DVec3::X),
            1 => (inertia.y, DVec3::Y),
            _ => (inertia.z, DVec3::Z),
        };
        let angle = lb.dot(e) / i * h;
        if angle == 0.0 {
            return;
        }
        let r = DQuat::from_axis_angle(e, angle);
        // The body turns by +angle about its axis; in the body frame L turns by −angle.
        *q *= r;
        *lb = r.conjugate() * *lb;
    };
    sub(0, 0.5 * h, &mut q, &mut lb);
    sub(1, 0.5 * h, &mut q, &mut lb);
    sub(2, h, &mut q, &mut lb);
    sub(1, 0.5 * h, &mut q, &mut lb);
    sub(0, 0.5 * h, &mut q, &mut lb);
    q.normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn energy(q: DQuat, inertia: DVec3, l: DVec3) -> f64 {
        let lb = q.conjugate() * l;
        0.5 * (lb * lb / inertia).element_sum()
    }

    /// Torque-free asymmetric body spun near its major axis: |L| is fixed in the world and the
    /// kinetic energy is conserved (validation.md §8.2: standard integrator checks).
    #[test]
    fn torque_free_major_axis_conserves_energy_and_momentum() {
        let inertia = DVec3::new(1.0, 2.0, 3.0);
        let q0 = DQuat::IDENTITY;
        let w0 = DVec3::new(0.01, 0.02, 1.0);
        let l = q0 * (inertia * w0);
        let e0 = energy(q0, inertia, l);
        let mut q = q0;
        for _ in 0..100_000 {
            q = rotate(q, inertia, l, 1e-3, false);
        }
        let e1 = energy(q, inertia, l);
        assert!(
            ((e1 - e0) / e0).abs() < 1e-6,
            "energy drift {}",
            (e1 - e0) / e0
        );
        // World L is untouched by construction; the body-frame |L| is conserved to rounding.
        let lb = q.conjugate() * l;
        assert!((lb.length() - l.length()).abs() < 1e-9 * l.length());
    }

    /// Rotation about the intermediate axis is unstable (Dzhanibekov effect): the body flips.
    #[test]
    fn intermediate_axis_flips() {
        let inertia = DVec3::new(1.0, 2.0, 3.0);
        let w0 = DVec3::new(1e-3, 1.0, 1e-3);
        let l = inertia * w0;
        let mut q = DQuat::IDENTITY;
        let mut min_dot = 1.0f64;
        for _ in 0..200_000 {
            q = rotate(q, inertia, l, 1e-3, false);
            min_dot = min_dot.min((q * DVec3::Y).dot(DVec3::Y));
        }
        assert!(min_dot < -0.9, "body y axis never flipped: {min_dot}");
    }

    #[test]
    fn sphere_rotation_is_exact() {
        let l = DVec3::new(0.0, 0.0, 2.0);
        let q = rotate(
            DQuat::IDENTITY,
            DVec3::splat(1.0),
            l,
            0.25 * std::f64::consts::PI,
            true,
        );
        // ω = 2 rad/s for π/4 s: a quarter turn about z.
        assert!(((q * DVec3::X) - DVec3::Y).length() < 1e-12);
    }
}
