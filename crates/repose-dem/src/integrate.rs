//! Time integration of rigid bodies: velocity Verlet for translation (as LIGGGHTS `fix nve/sphere`:
//! half kick, drift, forces, half kick) and, for rotation, a half kick of the angular momentum
//! followed by the free rotation over the step.
//!
//! The free rotation depends on the body's principal moments ([`Symmetry`]):
//! - **isotropic** (a sphere): the exact exponential `q ← exp(ωh/2)·q`, ω = L/I;
//! - **axisymmetric** (two equal moments: the paper's pellets, chains of spheres on a line, and
//!   any body of revolution): the exact torque-free motion of the symmetric top (Landau &
//!   Lifshitz, *Mechanics*, §33; Goldstein, *Classical Mechanics*, §5.6): the symmetry axis
//!   precesses about the fixed L at |L|/I⊥ while the body spins about that axis at
//!   L_a(1/I_a − 1/I⊥), so `q ← exp(|L|h/(2I⊥)·L̂)·q·exp(L_a(1/I_a − 1/I⊥)h/2·e_a)`: two rotations,
//!   exact for any step, where the splitting below needs five and is exact only to O(h²);
//! - **general** (three different moments): the free-rotation splitting of Dullweber, Leimkuhler
//!   & McLachlan (1997), J. Chem. Phys. 107:5840 ("Symplectic splitting methods for rigid body
//!   molecular dynamics"), the scheme behind LIGGGHTS' symplectic superquadric integrator (Miller
//!   et al. 2002 "NO_SQUISH"): the symmetric sequence of exact rotations about the body's
//!   principal axes x(h/2), y(h/2), z(h), y(h/2), x(h/2). Each sub-rotation is exact, so |L| is
//!   conserved to rounding and the scheme is symplectic and time-reversible; the energy error
//!   stays bounded (O(h²)) for torque-free motion.
//!
//! Orientations are renormalised every step.

use glam::{DQuat, DVec3};

/// Relative tolerance within which principal moments count as equal [-].
const EQUAL_MOMENTS: f64 = 1e-12;

/// Which free rotation a body's principal moments allow (given as their inverses).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Symmetry {
    /// Three equal moments (a sphere): ω = L/I in any frame.
    Isotropic,
    /// Two equal moments: the body's axis of symmetry is this principal axis (0, 1, 2 for x, y,
    /// z); the moments about the other two are I⊥.
    Axial(usize),
    /// Three different moments.
    General,
}

impl Symmetry {
    /// The symmetry of inverse principal moments `inverse_inertia` [1/(kg·m²)]: moments equal
    /// within a relative 1e-12 count as equal (the union-of-spheres and cylinder moments of a
    /// chain are equal to the last bit; a difference of 1e-12 changes ω by as little).
    #[inline(always)]
    pub fn of(inverse_inertia: DVec3) -> Self {
        let i = inverse_inertia;
        let equal = |a: f64, b: f64| (a - b).abs() <= EQUAL_MOMENTS * a;
        if is_isotropic(i) {
            Self::Isotropic
        } else if equal(i.y, i.z) {
            Self::Axial(0)
        } else if equal(i.x, i.z) {
            Self::Axial(1)
        } else if equal(i.x, i.y) {
            Self::Axial(2)
        } else {
            Self::General
        }
    }
}

/// Whether the three principal moments are equal (a sphere: ω = L/I in any frame), the first
/// test of [`Symmetry::of`], in two comparisons; the time loop takes it alone for the spheres of
/// a dense packing, where the other tests of [`Symmetry::of`] cost a third of the integration.
#[inline(always)]
pub fn is_isotropic(inverse_inertia: DVec3) -> bool {
    let i = inverse_inertia;
    (i.x - i.y).abs() <= EQUAL_MOMENTS * i.x && (i.x - i.z).abs() <= EQUAL_MOMENTS * i.x
}

/// The inverse moments of an axisymmetric body about its axis `axis` and across it (the mean of
/// the two equal ones) [1/(kg·m²)].
#[inline(always)]
fn axial_moments(inverse_inertia: DVec3, axis: usize) -> (f64, f64) {
    let i = inverse_inertia;
    match axis {
        0 => (i.x, 0.5 * (i.y + i.z)),
        1 => (i.y, 0.5 * (i.x + i.z)),
        _ => (i.z, 0.5 * (i.x + i.y)),
    }
}

/// Principal axis `axis` (0, 1, 2) of a body with unit orientation `q`, in the world frame: the
/// column of q's rotation matrix, a dozen operations instead of a general `q * v`.
#[inline(always)]
pub fn body_axis(q: DQuat, axis: usize) -> DVec3 {
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    match axis {
        0 => DVec3::new(
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + w * z),
            2.0 * (x * z - w * y),
        ),
        1 => DVec3::new(
            2.0 * (x * y - w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + w * x),
        ),
        _ => DVec3::new(
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        ),
    }
}

/// Angular velocity (world frame) from the angular momentum `l` (world frame) [rad/s]. For an
/// axisymmetric body ω = L/I⊥ + L_a(1/I_a − 1/I⊥)·u with u its axis in the world and L_a = u·L.
#[inline(always)]
pub fn angular_velocity(q: DQuat, inverse_inertia: DVec3, l: DVec3, symmetry: Symmetry) -> DVec3 {
    match symmetry {
        Symmetry::Isotropic => l * inverse_inertia.x,
        Symmetry::Axial(axis) => {
            let (inv_a, inv_perp) = axial_moments(inverse_inertia, axis);
            let u = body_axis(q, axis);
            l * inv_perp + u * (u.dot(l) * (inv_a - inv_perp))
        }
        Symmetry::General => q * ((q.conjugate() * l) * inverse_inertia),
    }
}

/// `(k·sin x / x, cos x)` for a half angle x with x² = `x2`: by a series for x² < 1e-4 (no square
/// root, no division; error below 1e-17), else from `sin_cos`.
#[inline(always)]
fn scaled_half_rotation(x2: f64, k: f64) -> (f64, f64) {
    if x2 < 1e-4 {
        (
            k * (1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0) * (1.0 - x2 * (1.0 / 42.0)))),
            1.0 - x2 * 0.5 * (1.0 - x2 * (1.0 / 12.0) * (1.0 - x2 * (1.0 / 30.0))),
        )
    } else {
        let x = x2.sqrt();
        let (sin, cos) = x.sin_cos();
        (k * (sin / x), cos)
    }
}

/// Advances orientation `q` over `h` [s] under torque-free motion with angular momentum `l`
/// (world frame), inverse principal moments `inverse_inertia` [1/(kg·m²)] of the given
/// `symmetry` ([`Symmetry::of`]). Returns the new orientation.
#[inline(always)]
pub fn rotate(q: DQuat, inverse_inertia: DVec3, l: DVec3, h: f64, symmetry: Symmetry) -> DQuat {
    match symmetry {
        Symmetry::Isotropic => {
            // Rotation by |ω|h about ω̂, ω = L/I: q_rot = (sin(θ/2)·ω̂, cos(θ/2)). With k = h/(2I)
            // the half angle is |L|k, and sin(|L|k)·L/|L| = L·k·(sin x / x).
            let k = 0.5 * inverse_inertia.x * h;
            let (s, c) = scaled_half_rotation(l.length_squared() * k * k, k);
            let a = l * s;
            renormalize(DQuat::from_xyzw(a.x, a.y, a.z, c) * q)
        }
        Symmetry::Axial(axis) => rotate_axial(q, inverse_inertia, axis, l, h),
        Symmetry::General => {
            let mut q = [q];
            rotate_anisotropic(&mut q, &[inverse_inertia], &[l], h);
            q[0]
        }
    }
}

/// The exact free rotation of an axisymmetric body (module docs): the precession
/// `p = exp(|L|h/(2I⊥)·L̂)` in the world frame, then the spin `s = exp(Ω h/2·e_a)`,
/// Ω = L_a(1/I_a − 1/I⊥), in the body frame: `q ← p·q·s`. L_a = u·L is constant in torque-free
/// motion (u precesses about L), so it is taken at the start of the step.
#[inline(always)]
fn rotate_axial(q: DQuat, inverse_inertia: DVec3, axis: usize, l: DVec3, h: f64) -> DQuat {
    let (inv_a, inv_perp) = axial_moments(inverse_inertia, axis);
    let k = 0.5 * inv_perp * h;
    let (ps, pc) = scaled_half_rotation(l.length_squared() * k * k, k);
    let pa = l * ps;
    let p = DQuat::from_xyzw(pa.x, pa.y, pa.z, pc);
    let spin = 0.5 * body_axis(q, axis).dot(l) * (inv_a - inv_perp) * h;
    let (ss, sc) = half_angle_sin_cos(spin);
    let (w, x, y, z) = (q.w, q.x, q.y, q.z);
    // q·(cos, sin·e_a), written out per axis as in `sub_rotation`.
    let qs = match axis {
        0 => DQuat::from_xyzw(
            x * sc + w * ss,
            y * sc + z * ss,
            z * sc - y * ss,
            w * sc - x * ss,
        ),
        1 => DQuat::from_xyzw(
            x * sc - z * ss,
            y * sc + w * ss,
            z * sc + x * ss,
            w * sc - y * ss,
        ),
        _ => DQuat::from_xyzw(
            x * sc + y * ss,
            y * sc - x * ss,
            z * sc + w * ss,
            w * sc - z * ss,
        ),
    };
    renormalize(p * qs)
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
    /// kinetic energy is conserved (the standard checks of a rotation integrator).
    #[test]
    fn torque_free_major_axis_conserves_energy_and_momentum() {
        let inertia = DVec3::new(1.0, 2.0, 3.0);
        let q0 = DQuat::IDENTITY;
        let w0 = DVec3::new(0.01, 0.02, 1.0);
        let l = q0 * (inertia * w0);
        let e0 = energy(q0, inertia, l);
        let mut q = q0;
        for _ in 0..100_000 {
            q = rotate(q, 1.0 / inertia, l, 1e-3, Symmetry::General);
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
            q = rotate(q, 1.0 / inertia, l, 1e-3, Symmetry::General);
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
                .map(|k| rotate(q[k], inverse_inertia[k], l[k], 1e-3, Symmetry::General))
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

    /// The symmetric top (Landau & Lifshitz, *Mechanics*, §33): with I₁ = I₂ = I⊥ about the
    /// symmetry axis e₃, Euler's equations give ω₃ constant and the body-frame (ω₁, ω₂) turning
    /// at Ω = ω₃(I₃ − I⊥)/I⊥: ω₁ + iω₂ = (ω₁ + iω₂)(0)·e^{iΩt}. The exact axisymmetric rotation
    /// meets it after 100 steps of 0.05 s (a 27-radian precession) to rounding, for the symmetry
    /// axis along x, y or z, and for a long (prolate, I₃ < I⊥) and a flat (oblate) body.
    #[test]
    fn axisymmetric_rotation_is_the_symmetric_top_of_landau() {
        for axis in 0..3 {
            for (i_axis, i_perp) in [(0.4, 2.0), (3.0, 2.0)] {
                let mut inertia = DVec3::splat(i_perp);
                inertia[axis] = i_axis;
                let inverse = 1.0 / inertia;
                assert_eq!(Symmetry::of(inverse), Symmetry::Axial(axis));
                let q0 = DQuat::from_rotation_y(0.7) * DQuat::from_rotation_x(-0.3);
                let mut w_body = DVec3::splat(0.6);
                w_body[axis] = 1.5;
                let l = q0 * (inertia * w_body);
                let (h, steps) = (0.05, 100);
                let mut q = q0;
                for _ in 0..steps {
                    q = rotate(q, inverse, l, h, Symmetry::Axial(axis));
                }
                let t = h * steps as f64;
                let omega = w_body[axis] * (i_axis - i_perp) / i_perp;
                // The two perpendicular axes in right-handed order after the symmetry axis.
                let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
                let (cos, sin) = ((omega * t).cos(), (omega * t).sin());
                let mut expected = w_body;
                expected[b] = w_body[b] * cos - w_body[c] * sin;
                expected[c] = w_body[b] * sin + w_body[c] * cos;
                let got = (q.conjugate() * l) / inertia;
                assert!(
                    (got - expected).length() < 1e-12 * w_body.length(),
                    "axis {axis}, I = {inertia}: body-frame ω {got}, Euler's equations {expected}"
                );
                // The world-frame ω of the stepper is the body-frame one turned out.
                let w = angular_velocity(q, inverse, l, Symmetry::Axial(axis));
                assert!((w - q * got).length() < 1e-12 * w.length());
            }
        }
    }

    /// The exact axisymmetric rotation and the general splitting at a step 100 times shorter
    /// agree to the splitting's O(h²) error: the two are the same motion.
    #[test]
    fn axisymmetric_rotation_agrees_with_the_splitting() {
        let inverse = 1.0 / DVec3::new(1.0e-9, 4.0e-9, 4.0e-9);
        let l = DVec3::new(2e-8, -3e-8, 1e-8);
        let q0 = DQuat::from_rotation_z(0.4) * DQuat::from_rotation_x(1.1);
        let (mut exact, mut split) = (q0, q0);
        for _ in 0..1000 {
            exact = rotate(exact, inverse, l, 1e-3, Symmetry::Axial(0));
        }
        for _ in 0..100_000 {
            split = rotate(split, inverse, l, 1e-5, Symmetry::General);
        }
        let dot = DVec4::from(exact).dot(DVec4::from(split)).abs();
        assert!(1.0 - dot < 1e-9, "1 - |q_exact · q_split| = {}", 1.0 - dot);
    }

    #[test]
    fn symmetry_is_told_from_the_moments() {
        assert_eq!(Symmetry::of(DVec3::splat(2.0)), Symmetry::Isotropic);
        assert_eq!(Symmetry::of(DVec3::new(5.0, 1.0, 1.0)), Symmetry::Axial(0));
        assert_eq!(Symmetry::of(DVec3::new(1.0, 5.0, 1.0)), Symmetry::Axial(1));
        assert_eq!(Symmetry::of(DVec3::new(1.0, 1.0, 5.0)), Symmetry::Axial(2));
        assert_eq!(Symmetry::of(DVec3::new(1.0, 2.0, 3.0)), Symmetry::General);
        // Equal within 1e-12: a chain's moments computed by different sums.
        assert_eq!(
            Symmetry::of(DVec3::new(5.0, 1.0, 1.0 + 1e-13)),
            Symmetry::Axial(0)
        );
        assert_eq!(
            Symmetry::of(DVec3::new(5.0, 1.0, 1.0 + 1e-9)),
            Symmetry::General
        );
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
            Symmetry::Isotropic,
        );
        // ω = 2 rad/s for π/4 s: a quarter turn about z.
        assert!(((q * DVec3::X) - DVec3::Y).length() < 1e-12);
    }
}
