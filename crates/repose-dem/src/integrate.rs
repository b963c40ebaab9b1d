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
pub fn angular_velocity(q: DQuat, inverse_inertia: DVec3, l: DVec3, isotropic: bool) -> DVec3 {
    if isotropic {
        l * inverse_inertia.x
    } else {
        q * ((q.conjugate() * l) * inverse_inertia)
    }
}

/// Advances orientation `q` over `h` [s] under torque-free motion with angular momentum `l`
/// (world frame), inverse principal moments `inverse_inertia` [1/(kg·m²)]. Returns the new
/// orientation.
#[inline]
pub fn rotate(q: DQuat, inverse_inertia: DVec3, l: DVec3, h: f64, isotropic: bool) -> DQuat {
    if isotropic {
        // Rotation by |ω|h about ω̂, ω = L/I: q_rot = (sin(θ/2)·ω̂, cos(θ/2)). With k = h/(2I) the
        // half angle is |L|k, and sin(|L|k)·L/|L| = L·k·(sin x / x): for small angles the series
        // needs neither a square root nor a division.
        let k = 0.5 * inverse_inertia.x * h;
        let x2 = l.length_squared() * k * k;
        let (sin_over_x, cos_x) = if x2 < 1e-4 {
            (
                1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0) * (1.0 - x2 * (1.0 / 42.0))),
                1.0 - x2 * 0.5 * (1.0 - x2 * (1.0 / 12.0) * (1.0 - x2 * (1.0 / 30.0))),
            )
        } else {
            let x = x2.sqrt();
            let (sin, cos) = x.sin_cos();
            (sin / x, cos)
        };
        let a = l * (k * sin_over_x);
        let r = DQuat::from_xyzw(a.x, a.y, a.z, cos_x);
        return renormalize(r * q);
    }
    let mut q = [q];
    rotate_anisotropic(&mut q, &[inverse_inertia], &[l], h);
    q[0]
}

/// [`rotate`] for `L` bodies with anisotropic inertia at once, stage by stage across the bodies.
/// The five sub-rotations of one body are a chain of dependent operations whose latency, not the
/// arithmetic, bounds a body at a time; interleaving the chains of several bodies keeps the core
/// busy. Each body's arithmetic is exactly that of [`rotate`], whatever `L`.
#[inline]
pub fn rotate_anisotropic<const L: usize>(
    q: &mut [DQuat; L],
    inverse_inertia: &[DVec3; L],
    l: &[DVec3; L],
    h: f64,
) {
    let mut lb = [DVec3::ZERO; L];
    for k in 0..L {
        lb[k] = q[k].conjugate() * l[k];
    }
    for (axis, h) in [
        (0, 0.5 * h),
        (1, 0.5 * h),
        (2, h),
        (1, 0.5 * h),
        (0, 0.5 * h),
    ] {
        for k in 0..L {
            sub_rotation(axis, h, inverse_inertia[k], &mut q[k], &mut lb[k]);
        }
    }
    for q in q {
        *q = renormalize(*q);
    }
}

/// One exact rotation about body axis `axis` (0, 1, 2) for time `h`: the body turns by
/// φ = L_k·h/I_k, so q ← q·(cos φ/2, sin φ/2·e_k) and, in the body frame, L turns by −φ about
/// e_k. Written out per axis: a quaternion times an axis quaternion and a plane rotation of two
/// components, instead of general products.
#[inline(always)]
fn sub_rotation(axis: usize, h: f64, inverse_inertia: DVec3, q: &mut DQuat, lb: &mut DVec3) {
    let (l_k, inv_i) = match axis {
        0 => (lb.x, inverse_inertia.x),
        1 => (lb.y, inverse_inertia.y),
        _ => (lb.z, inverse_inertia.z),
    };
    let half = 0.5 * l_k * inv_i * h;
    if half == 0.0 {
        return;
    }
    let (s, c) = half_angle_sin_cos(half);
    // sin φ and cos φ from the half angle.
    let (sin, cos) = (2.0 * s * c, c * c - s * s);
    let (w, x, y, z) = (q.w, q.x, q.y, q.z);
    *q = match axis {
        0 => DQuat::from_xyzw(x * c + w * s, y * c + z * s, z * c - y * s, w * c - x * s),
        1 => DQuat::from_xyzw(x * c - z * s, y * c + w * s, z * c + x * s, w * c - y * s),
        _ => DQuat::from_xyzw(x * c + y * s, y * c - x * s, z * c + w * s, w * c - z * s),
    };
    *lb = match axis {
        0 => DVec3::new(lb.x, cos * lb.y + sin * lb.z, cos * lb.z - sin * lb.y),
        1 => DVec3::new(cos * lb.x - sin * lb.z, lb.y, cos * lb.z + sin * lb.x),
        _ => DVec3::new(cos * lb.x + sin * lb.y, cos * lb.y - sin * lb.x, lb.z),
    };
}

/// `(sin x, cos x)`, by a series for |x| < 0.01 (error below 1e-17) and `sin_cos` above.
#[inline]
fn half_angle_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < 0.01 {
        let x2 = x * x;
        (
            x * (1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0) * (1.0 - x2 * (1.0 / 42.0)))),
            1.0 - x2 * 0.5 * (1.0 - x2 * (1.0 / 12.0) * (1.0 - x2 * (1.0 / 30.0))),
        )
    } else {
        x.sin_cos()
    }
}

/// Brings a quaternion whose norm is 1 to within rounding back to unit norm with one Newton step
/// for 1/|q| (`q·(3 − |q|²)/2`), which needs no square root; falls back to a full normalisation
/// for a norm further from 1.
#[inline]
fn renormalize(q: DQuat) -> DQuat {
    let n2 = q.length_squared();
    if (n2 - 1.0).abs() < 1e-6 {
        q * (0.5 * (3.0 - n2))
    } else {
        q.normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec4;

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
            q = rotate(q, 1.0 / inertia, l, 1e-3, false);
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
            q = rotate(q, 1.0 / inertia, l, 1e-3, false);
            min_dot = min_dot.min((q * DVec3::Y).dot(DVec3::Y));
        }
        assert!(min_dot < -0.9, "body y axis never flipped: {min_dot}");
    }

    /// Four bodies rotated together give the bits of four rotated one at a time, including a
    /// body turning fast enough for `sin_cos`, one with a zero body-frame component, and one at
    /// rest (the stepper relies on it: results do not depend on how bodies are grouped).
    #[test]
    fn four_lanes_give_the_bits_of_one_at_a_time() {
        let inverse_inertia = [
            1.0 / DVec3::new(1.0, 2.0, 3.0),
            1.0 / DVec3::new(2e-9, 4e-8, 4.1e-8),
            1.0 / DVec3::new(1e-9, 5e-8, 5e-8),
            1.0 / DVec3::new(3.0, 1.0, 2.0),
        ];
        let l = [
            DVec3::new(3.0, -20.0, 400.0),
            DVec3::new(1e-8, -2e-8, 3e-9),
            DVec3::new(0.0, 1e-8, 0.0),
            DVec3::ZERO,
        ];
        let mut q = [
            DQuat::from_rotation_x(0.3),
            DQuat::from_rotation_y(-1.2) * DQuat::from_rotation_z(0.4),
            DQuat::IDENTITY,
            DQuat::from_rotation_z(2.0),
        ];
        for _ in 0..1000 {
            let one: Vec<DQuat> = (0..4)
                .map(|k| rotate(q[k], inverse_inertia[k], l[k], 1e-3, false))
                .collect();
            rotate_anisotropic(&mut q, &inverse_inertia, &l, 1e-3);
            for k in 0..4 {
                assert_eq!(
                    DVec4::from(q[k]).to_array().map(f64::to_bits),
                    DVec4::from(one[k]).to_array().map(f64::to_bits),
                    "body {k}"
                );
            }
        }
    }

    #[test]
    fn small_angle_series_matches_sin_cos() {
        for x in [1e-9, 1e-4, 0.005, 0.0099, 0.011, 0.5] {
            let (s, c) = half_angle_sin_cos(x);
            assert!(
                (s - x.sin()).abs() < 1e-17 && (c - x.cos()).abs() < 1e-16,
                "{x}"
            );
        }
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
