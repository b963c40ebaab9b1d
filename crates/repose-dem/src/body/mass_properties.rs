//! Mass properties of rigid multisphere clumps.
//!
//! A clump is the **union** of its spheres: where spheres overlap, the shared volume counts once.
//! All quantities here are *per unit density*, so a caller multiplies by the material density ρ
//! [kg/m³] to get mass [kg] and inertia [kg·m²]:
//!
//! * volume `V = ∫ dV`;
//! * centre of volume `c = (1/V) ∫ r dV`;
//! * inertia tensor about the centre `I = ∫ (|r−c|² E − (r−c)(r−c)ᵀ) dV` (E the identity).
//!
//! Two methods are used:
//!
//! * **collinear clumps** (every centre on one line, e.g. pellet chains) are solids of revolution;
//!   they are sliced into discs of radius `r(z) = max_i sqrt(R_i² − (z − z_i)²)`, and
//!   `V = ∫ π r² dz`, `I_axis = ∫ (π/2) r⁴ dz`, `I_trans = I_axis/2 + ∫ π r² (z − z_c)² dz`.
//!   Between breakpoints (sphere ends `z_i ± R_i`, and the points where two spheres' chord radii
//!   are equal, where `R_i² − (z−z_i)² − R_j² + (z−z_j)²` — linear in z — vanishes) a single sphere
//!   gives `r(z)`, every integrand is a polynomial of degree ≤ 4, and 5-point Gauss–Legendre
//!   (exact to degree 9) integrates it exactly to rounding;
//! * **general clumps** use line integration: on a grid of (x, y) lines (midpoint rule) the exact
//!   union of the spheres' chords along z is found by merging intervals, and the ten moments
//!   `1, x, y, z, x², y², z², xy, xz, yz` are integrated exactly along each line. The grid is
//!   refined by doubling until volume, centre and inertia change by less than 1e-5 (relative) in
//!   two successive refinements.
//!
//! Codes in use do this by Monte-Carlo sampling (LIGGGHTS `fix particletemplate/multisphere`) or
//! by a voxel grid (Yade `Clump::updateProperties`); the line method is
//! exact along z, so it converges faster than counting voxels or random points.

use glam::{DMat3, DQuat, DVec3};
use thiserror::Error;

/// Volume, centre of volume and inertia tensor (per unit density) of a rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Volume of the body [m³].
    pub volume: f64,
    /// Centre of volume in the input frame (the centre of mass for a uniform density) [m].
    pub centre: DVec3,
    /// Inertia tensor per unit density about [`Self::centre`], axes of the input frame,
    /// `∫ (|r−c|² E − (r−c)(r−c)ᵀ) dV` [m⁵].
    pub inertia: DMat3,
}

impl MassProperties {
    /// Mass `m = ρ V` for a uniform density `density` [kg/m³]; result [kg].
    pub fn mass(&self, density: f64) -> f64 {
        density * self.volume
    }

    /// Inertia tensor `ρ I` about the centre for a uniform density `density` [kg/m³];
    /// result [kg·m²].
    pub fn inertia_for_density(&self, density: f64) -> DMat3 {
        self.inertia * density
    }

    /// Principal moments and axes of [`Self::inertia`], see [`principal_frame`].
    pub fn principal_frame(&self) -> PrincipalFrame {
        principal_frame(&self.inertia)
    }
}

/// Principal moments and principal axes of an inertia tensor.
///
/// With `R` the rotation matrix of [`Self::rotation`], the tensor in the input frame is
/// `I = R · diag(moments) · Rᵀ`; the columns of `R` are the principal axes in the input frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrincipalFrame {
    /// Principal moments per unit density, ascending `(I₁ ≤ I₂ ≤ I₃)` [m⁵].
    pub moments: DVec3,
    /// Unit quaternion taking body-frame (principal-axis) vectors to the input frame:
    /// `v_input = rotation * v_body` [dimensionless].
    pub rotation: DQuat,
}

/// Why mass properties could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MassError {
    /// No spheres were given.
    #[error("a clump needs at least one sphere, but the sphere list is empty")]
    Empty,
    /// A radius is zero, negative, infinite or NaN.
    #[error(
        "sphere {index} has radius {radius} m; a sphere radius must be a positive, finite number"
    )]
    InvalidRadius {
        /// Position of the sphere in the input list.
        index: usize,
        /// The radius given [m].
        radius: f64,
    },
    /// A centre coordinate is infinite or NaN.
    #[error("sphere {index} has centre {centre} m; every coordinate must be a finite number")]
    InvalidCentre {
        /// Position of the sphere in the input list.
        index: usize,
        /// The centre given [m].
        centre: DVec3,
    },
    /// A cylinder dimension is zero, negative, infinite or NaN.
    #[error(
        "a solid cylinder needs a positive, finite diameter and length, got diameter {diameter} m \
         and length {length} m"
    )]
    InvalidCylinder {
        /// The diameter given [m].
        diameter: f64,
        /// The length given [m].
        length: f64,
    },
    /// The line integration did not reach its tolerance within the finest grid allowed.
    #[error(
        "the mass properties did not converge: with {lines} × {lines} integration lines they still \
         changed by {change:e} (relative) between refinements"
    )]
    NotConverged {
        /// Lines per side of the finest grid tried [dimensionless].
        lines: usize,
        /// Last relative change [dimensionless].
        change: f64,
    },
}

/// Relative change below which the line integration stops refining [dimensionless].
pub(crate) const LINE_TOLERANCE: f64 = 1e-5;
/// Lines per side of the first grid of the line integration [dimensionless].
const LINES_START: usize = 16;
/// Lines per side of the finest grid the line integration may use [dimensionless].
const LINES_MAX: usize = 4096;
/// Perpendicular distance from the axis, relative to the clump size, below which centres count as
/// collinear [dimensionless].
const COLLINEAR_TOLERANCE: f64 = 1e-12;

/// Volume, centre and inertia (per unit density) of the **union** of spheres `(centre [m], radius
/// [m])`, overlaps counted once.
///
/// Collinear centres (including a single sphere or coincident centres) are integrated exactly (to
/// rounding) as a solid of revolution; any other clump by line integration to a relative accuracy
/// of about 1e-5 (see the module documentation). Disjoint spheres give the parallel-axis sum
/// `I = Σ [ (2/5) V_i R_i² E + V_i (|d_i|² E − d_i d_iᵀ) ]`, `d_i = c_i − c`.
///
/// # Errors
/// [`MassError::Empty`] for an empty list, [`MassError::InvalidRadius`] for a radius that is not
/// positive and finite, [`MassError::InvalidCentre`] for a non-finite centre, and (not expected
/// for finite input) [`MassError::NotConverged`].
pub fn union_of_spheres(spheres: &[(DVec3, f64)]) -> Result<MassProperties, MassError> {
    validate(spheres)?;
    match collinear_axis(spheres) {
        Some((origin, axis)) => Ok(union_collinear(spheres, origin, axis)),
        None => union_by_lines(spheres, LINE_TOLERANCE).map(|(props, _)| props),
    }
}

/// Mass properties (per unit density) of a solid circular cylinder centred at the origin with its
/// axis along x: `V = π a² L`, `I_xx = V a²/2`, `I_yy = I_zz = V (3a² + L²)/12` with `a = d/2`
/// (any mechanics handbook, e.g. Meriam & Kraige, *Engineering Mechanics: Dynamics*, table D/4).
///
/// `diameter` [m], `length` [m].
///
/// # Errors
/// [`MassError::InvalidCylinder`] unless both are positive and finite.
pub fn solid_cylinder(diameter: f64, length: f64) -> Result<MassProperties, MassError> {
    let valid = |v: f64| v.is_finite() && v > 0.0;
    if !(valid(diameter) && valid(length)) {
        return Err(MassError::InvalidCylinder { diameter, length });
    }
    let a = 0.5 * diameter;
    let volume = std::f64::consts::PI * a * a * length;
    let axial = 0.5 * volume * a * a;
    let transverse = volume * (3.0 * a * a + length * length) / 12.0;
    Ok(MassProperties {
        volume,
        centre: DVec3::ZERO,
        inertia: DMat3::from_diagonal(DVec3::new(axial, transverse, transverse)),
    })
}

fn validate(spheres: &[(DVec3, f64)]) -> Result<(), MassError> {
    if spheres.is_empty() {
        return Err(MassError::Empty);
    }
    for (index, &(centre, radius)) in spheres.iter().enumerate() {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(MassError::InvalidRadius { index, radius });
        }
        if !centre.is_finite() {
            return Err(MassError::InvalidCentre { index, centre });
        }
    }
    Ok(())
}

/// If all centres lie on one line, a point on it (the mean centre) and its unit direction.
/// Coincident centres give the x axis.
fn collinear_axis(spheres: &[(DVec3, f64)]) -> Option<(DVec3, DVec3)> {
    let n = spheres.len() as f64;
    let origin = spheres.iter().map(|s| s.0).sum::<DVec3>() / n;
    let r_max = spheres.iter().map(|s| s.1).fold(0.0, f64::max);
    // The axis through the two centres farthest from the mean is the best conditioned one.
    let far = spheres
        .iter()
        .map(|s| s.0 - origin)
        .max_by(|a, b| a.length_squared().total_cmp(&b.length_squared()))?;
    let spread = far.length();
    let scale = spread.max(r_max);
    if spread <= COLLINEAR_TOLERANCE * scale {
        return Some((origin, DVec3::X));
    }
    let axis = far / spread;
    let collinear = spheres.iter().all(|s| {
        let d = s.0 - origin;
        (d - d.dot(axis) * axis).length() <= COLLINEAR_TOLERANCE * scale
    });
    collinear.then_some((origin, axis))
}

/// 5-point Gauss–Legendre nodes on [−1, 1] (Abramowitz & Stegun, table 25.4), exact for
/// polynomials of degree ≤ 9 [dimensionless].
const GL5_NODES: [f64; 5] = [
    -0.906_179_845_938_664,
    -0.538_469_310_105_683_1,
    0.0,
    0.538_469_310_105_683_1,
    0.906_179_845_938_664,
];
/// 5-point Gauss–Legendre weights matching [`GL5_NODES`] [dimensionless].
const GL5_WEIGHTS: [f64; 5] = [
    0.236_926_885_056_189_1,
    0.478_628_670_499_366_5,
    0.568_888_888_888_888_9,
    0.478_628_670_499_366_5,
    0.236_926_885_056_189_1,
];

/// Exact union of collinear spheres, as a solid of revolution about `axis` through `origin`.
fn union_collinear(spheres: &[(DVec3, f64)], origin: DVec3, axis: DVec3) -> MassProperties {
    use std::f64::consts::PI;
    // (z_i, R_i) along the axis, measured from `origin`.
    let along: Vec<(f64, f64)> = spheres
        .iter()
        .map(|&(c, r)| ((c - origin).dot(axis), r))
        .collect();
    let z_min = along
        .iter()
        .map(|&(z, r)| z - r)
        .fold(f64::INFINITY, f64::min);
    let z_max = along
        .iter()
        .map(|&(z, r)| z + r)
        .fold(f64::NEG_INFINITY, f64::max);

    let mut breaks: Vec<f64> = along.iter().flat_map(|&(z, r)| [z - r, z + r]).collect();
    for (i, &(zi, ri)) in along.iter().enumerate() {
        for &(zj, rj) in &along[i + 1..] {
            // R_i² − (z − z_i)² = R_j² − (z − z_j)²  ⇔  z = (R_i² − R_j² + z_j² − z_i²) / (2(z_j − z_i)).
            // Only pairs whose extents overlap can swap the maximum.
            if zi != zj && (zi - zj).abs() < ri + rj {
                let z = (ri * ri - rj * rj + zj * zj - zi * zi) / (2.0 * (zj - zi));
                if z.is_finite() && z > z_min && z < z_max {
                    breaks.push(z);
                }
            }
        }
    }
    breaks.sort_unstable_by(f64::total_cmp);
    breaks.dedup();

    // Pieces [a, b] on which one sphere (index k) gives r(z); r² = R_k² − (z − z_k)².
    let pieces: Vec<(f64, f64, f64, f64)> = breaks
        .windows(2)
        .filter_map(|w| {
            let (a, b) = (w[0], w[1]);
            let m = 0.5 * (a + b);
            along
                .iter()
                .map(|&(z, r)| (z, r, r * r - (m - z) * (m - z)))
                .filter(|t| t.2 > 0.0)
                .max_by(|p, q| p.2.total_cmp(&q.2))
                .map(|(z, r, _)| (a, b, z, r))
        })
        .collect();

    // Integrates f(z, r²) over every piece with 5-point Gauss–Legendre.
    let integrate = |f: &dyn Fn(f64, f64) -> f64| -> f64 {
        pieces
            .iter()
            .map(|&(a, b, zk, rk)| {
                let (half, mid) = (0.5 * (b - a), 0.5 * (a + b));
                let sum: f64 = GL5_NODES
                    .iter()
                    .zip(GL5_WEIGHTS)
                    .map(|(&x, w)| {
                        let z = mid + half * x;
                        let u = z - zk;
                        w * f(z, rk * rk - u * u)
                    })
                    .sum();
                half * sum
            })
            .sum()
    };

    let volume = PI * integrate(&|_, r2| r2);
    let z_c = PI * integrate(&|z, r2| r2 * z) / volume;
    let axial = 0.5 * PI * integrate(&|_, r2| r2 * r2);
    let transverse = 0.5 * axial + PI * integrate(&|z, r2| r2 * (z - z_c) * (z - z_c));

    // I = I_axis u uᵀ + I_trans (E − u uᵀ).
    let uu = DMat3::from_cols(axis * axis.x, axis * axis.y, axis * axis.z);
    MassProperties {
        volume,
        centre: origin + z_c * axis,
        inertia: uu * axial + (DMat3::IDENTITY - uu) * transverse,
    }
}

/// Raw moments of a body about a reference point: `∫ 1, x, y, z, x², y², z², xy, xz, yz dV`.
#[derive(Debug, Clone, Copy, Default)]
struct RawMoments {
    v: f64,
    first: DVec3,
    /// `∫ x², y², z² dV`.
    square: DVec3,
    /// `∫ xy, xz, yz dV`.
    cross: DVec3,
}

impl RawMoments {
    /// Mass properties, `reference` being the point the moments were taken about.
    fn to_properties(self, reference: DVec3) -> MassProperties {
        let c = self.first / self.v;
        // Second moments about the centre: J_ab = ∫ ab dV − V c_a c_b.
        let j_sq = self.square - self.v * c * c;
        let j_xy = self.cross.x - self.v * c.x * c.y;
        let j_xz = self.cross.y - self.v * c.x * c.z;
        let j_yz = self.cross.z - self.v * c.y * c.z;
        let inertia = DMat3::from_cols(
            DVec3::new(j_sq.y + j_sq.z, -j_xy, -j_xz),
            DVec3::new(-j_xy, j_sq.x + j_sq.z, -j_yz),
            DVec3::new(-j_xz, -j_yz, j_sq.x + j_sq.y),
        );
        MassProperties {
            volume: self.v,
            centre: reference + c,
            inertia,
        }
    }
}

/// Line integration with `lines` midpoint lines along the longer side of the clump's (x, y)
/// bounding box (the shorter side gets proportionally fewer, at least one).
pub(crate) fn union_by_lines_at(spheres: &[(DVec3, f64)], lines: usize) -> MassProperties {
    let lo = spheres
        .iter()
        .fold(DVec3::INFINITY, |m, &(c, r)| m.min(c - DVec3::splat(r)));
    let hi = spheres
        .iter()
        .fold(DVec3::NEG_INFINITY, |m, &(c, r)| m.max(c + DVec3::splat(r)));
    let reference = 0.5 * (lo + hi);
    // Sphere centres relative to the reference point, and R².
    let local: Vec<(DVec3, f64)> = spheres
        .iter()
        .map(|&(c, r)| (c - reference, r * r))
        .collect();
    let size = hi - lo;
    let longest = size.x.max(size.y);
    let lines = lines.max(1) as f64;
    let nx = ((lines * size.x / longest).ceil() as usize).max(1);
    let ny = ((lines * size.y / longest).ceil() as usize).max(1);
    let (hx, hy) = (size.x / nx as f64, size.y / ny as f64);
    let (x0, y0) = (-0.5 * size.x, -0.5 * size.y);

    let mut m = RawMoments::default();
    // (c_y, c_z, s²) of the spheres cut by the current column x: s² = R² − (x − c_x)².
    let mut column: Vec<(f64, f64, f64)> = Vec::with_capacity(local.len());
    let mut chords: Vec<(f64, f64)> = Vec::with_capacity(local.len());
    for i in 0..nx {
        let x = x0 + (i as f64 + 0.5) * hx;
        column.clear();
        column.extend(local.iter().filter_map(|&(c, r2)| {
            let s2 = r2 - (x - c.x) * (x - c.x);
            (s2 > 0.0).then_some((c.y, c.z, s2))
        }));
        if column.is_empty() {
            continue;
        }
        // Column sums: ∫ 1, z, z² dz summed over y, and weighted by y, y².
        let (mut l, mut lz, mut lzz, mut ly, mut lyy, mut lyz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for j in 0..ny {
            let y = y0 + (j as f64 + 0.5) * hy;
            chords.clear();
            chords.extend(column.iter().filter_map(|&(cy, cz, s2)| {
                let h2 = s2 - (y - cy) * (y - cy);
                (h2 > 0.0).then(|| {
                    let h = h2.sqrt();
                    (cz - h, cz + h)
                })
            }));
            if chords.is_empty() {
                continue;
            }
            let (len, z1, z2) = merged_chord_moments(&mut chords);
            l += len;
            lz += z1;
            lzz += z2;
            ly += y * len;
            lyy += y * y * len;
            lyz += y * z1;
        }
        m.v += l;
        m.first += DVec3::new(x * l, ly, lz);
        m.square += DVec3::new(x * x * l, lyy, lzz);
        m.cross += DVec3::new(x * ly, x * lz, lyz);
    }
    let w = hx * hy;
    m.v *= w;
    m.first *= w;
    m.square *= w;
    m.cross *= w;
    m.to_properties(reference)
}

/// `∫ 1, z, z² dz` over the union of the intervals (sorted and merged in place).
fn merged_chord_moments(chords: &mut [(f64, f64)]) -> (f64, f64, f64) {
    let moments = |a: f64, b: f64| (b - a, 0.5 * (b * b - a * a), (b * b * b - a * a * a) / 3.0);
    if chords.len() > 1 {
        chords.sort_unstable_by(|p, q| p.0.total_cmp(&q.0));
    }
    let (mut len, mut z1, mut z2) = (0.0, 0.0, 0.0);
    let (mut a, mut b) = chords[0];
    for &(p, q) in &chords[1..] {
        if p > b {
            let (l, m1, m2) = moments(a, b);
            (len, z1, z2) = (len + l, z1 + m1, z2 + m2);
            (a, b) = (p, q);
        } else {
            b = b.max(q);
        }
    }
    let (l, m1, m2) = moments(a, b);
    (len + l, z1 + m1, z2 + m2)
}

/// Relative change between two estimates: the largest of `|ΔV|/V`, `|Δc|/ℓ` and `‖ΔI‖_F/‖I‖_F`,
/// with `ℓ = sqrt(trace(I)/V)` the clump's radius of gyration scale.
pub(crate) fn relative_change(a: &MassProperties, b: &MassProperties) -> f64 {
    let frob = |m: DMat3| {
        (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
    };
    let trace = b.inertia.x_axis.x + b.inertia.y_axis.y + b.inertia.z_axis.z;
    let gyration = (trace / b.volume).sqrt();
    let dv = (a.volume - b.volume).abs() / b.volume;
    let dc = (a.centre - b.centre).length() / gyration;
    let di = frob(a.inertia - b.inertia) / frob(b.inertia);
    dv.max(dc).max(di)
}

/// Line integration refined by doubling until [`relative_change`] between successive grids is
/// below `tolerance` twice in a row. (The midpoint error, about second order, carries a small
/// erratic part from the spheres' rims cutting the grid; one accidentally small change must not
/// stop the refinement.) Returns the finest result and the history `(lines, change)`.
pub(crate) fn union_by_lines(
    spheres: &[(DVec3, f64)],
    tolerance: f64,
) -> Result<(MassProperties, Vec<(usize, f64)>), MassError> {
    validate(spheres)?;
    let mut lines = LINES_START;
    let mut previous = union_by_lines_at(spheres, lines);
    let mut history = Vec::new();
    loop {
        lines *= 2;
        let current = union_by_lines_at(spheres, lines);
        let change = relative_change(&previous, &current);
        history.push((lines, change));
        // A NaN change never counts as converged.
        let converged =
            history.len() >= 2 && history[history.len() - 2..].iter().all(|h| h.1 < tolerance);
        if converged {
            return Ok((current, history));
        }
        if lines >= LINES_MAX || !change.is_finite() {
            return Err(MassError::NotConverged { lines, change });
        }
        previous = current;
    }
}

/// Most Jacobi sweeps; a 3×3 matrix converges (quadratically) in 4–6 [dimensionless].
const JACOBI_SWEEPS: usize = 50;

/// Principal moments (ascending) and axes of a symmetric 3×3 tensor, by the cyclic Jacobi method
/// (Golub & Van Loan, *Matrix Computations*, 4th ed., §8.5.2–8.5.3, algorithms 8.5.1 `symSchur2`
/// and 8.5.3 "cyclic Jacobi").
///
/// Each rotation `J(p, q, θ)` zeroes the off-diagonal entry `a_pq` of `A ← JᵀAJ`, with
/// `τ = (a_qq − a_pp)/(2a_pq)`, `t = sign(τ)/(|τ| + sqrt(1 + τ²))`, `c = 1/sqrt(1 + t²)`, `s = t c`;
/// sweeps over (0,1), (0,2), (1,2) repeat until `off(A) ≤ ε‖A‖_F`. The accumulated rotations are
/// orthonormal whatever the eigenvalues, so repeated moments (a sphere, an axisymmetric chain) are
/// handled without special cases. The eigenvectors are sorted by ascending moment and the third is
/// flipped if needed to make a right-handed basis, then converted to a unit quaternion.
///
/// Only the symmetric part of `inertia` is used. Non-finite input gives non-finite output (no
/// panic).
pub fn principal_frame(inertia: &DMat3) -> PrincipalFrame {
    let m = inertia.to_cols_array_2d(); // m[col][row]
    let mut a = [[0.0f64; 3]; 3];
    for (r, row) in a.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = 0.5 * (m[c][r] + m[r][c]);
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let norm = a.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    for _ in 0..JACOBI_SWEEPS {
        let off = (2.0 * (a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2])).sqrt();
        // NaN or infinite entries would never converge: stop (the result is then non-finite).
        if off <= f64::EPSILON * norm || !off.is_finite() || !norm.is_finite() {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            let apq = a[p][q];
            if apq == 0.0 {
                continue;
            }
            let tau = (a[q][q] - a[p][p]) / (2.0 * apq);
            let t = if tau >= 0.0 {
                1.0 / (tau + tau.hypot(1.0))
            } else {
                -1.0 / (-tau + tau.hypot(1.0))
            };
            let c = 1.0 / t.hypot(1.0);
            let s = t * c;
            // A ← A J, then A ← Jᵀ A; V ← V J. J = E except J_pp = J_qq = c, J_pq = s, J_qp = −s.
            for row in a.iter_mut() {
                let (kp, kq) = (row[p], row[q]);
                row[p] = c * kp - s * kq;
                row[q] = s * kp + c * kq;
            }
            let (row_p, row_q) = (a[p], a[q]);
            a[p] = std::array::from_fn(|k| c * row_p[k] - s * row_q[k]);
            a[q] = std::array::from_fn(|k| s * row_p[k] + c * row_q[k]);
            a[p][q] = 0.0;
            a[q][p] = 0.0;
            for row in v.iter_mut() {
                let (kp, kq) = (row[p], row[q]);
                row[p] = c * kp - s * kq;
                row[q] = s * kp + c * kq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_unstable_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let column = |k: usize| DVec3::new(v[0][k], v[1][k], v[2][k]);
    let (e0, e1) = (column(order[0]), column(order[1]));
    let mut e2 = column(order[2]);
    if e0.cross(e1).dot(e2) < 0.0 {
        e2 = -e2;
    }
    PrincipalFrame {
        moments: DVec3::new(
            a[order[0]][order[0]],
            a[order[1]][order[1]],
            a[order[2]][order[2]],
        ),
        rotation: DQuat::from_mat3(&DMat3::from_cols(e0, e1, e2)).normalize(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    fn mat_rel(a: DMat3, b: DMat3) -> f64 {
        let frob = |m: DMat3| {
            (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared())
                .sqrt()
        };
        frob(a - b) / frob(b)
    }

    /// Parallel-axis (Steiner) sum for disjoint spheres: `I = Σ (2/5)V_i R_i² E + V_i(|d|²E − ddᵀ)`.
    fn parallel_axis_sum(spheres: &[(DVec3, f64)]) -> MassProperties {
        let vols: Vec<f64> = spheres
            .iter()
            .map(|s| 4.0 / 3.0 * PI * s.1.powi(3))
            .collect();
        let volume: f64 = vols.iter().sum();
        let centre = spheres
            .iter()
            .zip(&vols)
            .map(|(s, v)| s.0 * *v)
            .sum::<DVec3>()
            / volume;
        let mut inertia = DMat3::ZERO;
        for (s, v) in spheres.iter().zip(&vols) {
            let d = s.0 - centre;
            let ddt = DMat3::from_cols(d * d.x, d * d.y, d * d.z);
            inertia += DMat3::IDENTITY * (0.4 * v * s.1 * s.1 + v * d.length_squared()) - ddt * *v;
        }
        MassProperties {
            volume,
            centre,
            inertia,
        }
    }

    /// Single sphere: V = 4/3 π r³, I = 2/5 V r² (per unit density) — textbook closed form.
    #[test]
    fn single_sphere_exact() {
        let r = 0.7;
        let c = DVec3::new(0.3, -1.2, 2.5);
        let p = union_of_spheres(&[(c, r)]).unwrap();
        let v = 4.0 / 3.0 * PI * r.powi(3);
        assert!(rel(p.volume, v) < 1e-12);
        assert!((p.centre - c).length() < 1e-12);
        assert!(mat_rel(p.inertia, DMat3::IDENTITY * (0.4 * v * r * r)) < 1e-12);
    }

    /// The lens formula: two spheres R = 1, centre distance 1: V = 9π/4 = 7.0685834706,
    /// I_axis = 3.0041479750, I_trans(COM) = 5.2130803096, exact (collinear) method.
    #[test]
    fn two_spheres_collinear_reference() {
        // Along a skew axis, to exercise the frame handling.
        let u = DVec3::new(1.0, 2.0, -2.0) / 3.0;
        let c0 = DVec3::new(0.1, 0.2, 0.3);
        let p = union_of_spheres(&[(c0, 1.0), (c0 + u, 1.0)]).unwrap();
        assert!((p.volume - 9.0 * PI / 4.0).abs() < 1e-9);
        assert!((p.volume - 7.068_583_470_6).abs() < 1e-9);
        assert!((p.centre - (c0 + 0.5 * u)).length() < 1e-12);
        let axial = u.dot(p.inertia * u);
        let w = DVec3::new(2.0, -2.0, -1.0) / 3.0; // ⟂ u
        let trans = w.dot(p.inertia * w);
        assert!((axial - 3.004_147_975_0).abs() < 1e-9, "{axial}");
        assert!((trans - 5.213_080_309_6).abs() < 1e-9, "{trans}");
        // Closed form of §8.1: I_axis = π[8R⁵/15 + R⁴(d/2) − (2/3)R²(d/2)³ + (d/2)⁵/5].
        let h: f64 = 0.5;
        let closed = PI * (8.0 / 15.0 + h - 2.0 / 3.0 * h.powi(3) + h.powi(5) / 5.0);
        assert!((axial - closed).abs() < 1e-12);
    }

    /// The same lens with the general (line) method forced: within 1e-3 relative (it reaches
    /// about 1e-5).
    #[test]
    fn two_spheres_general_method() {
        let spheres = [
            (DVec3::new(0.0, 0.0, 0.0), 1.0),
            (DVec3::new(0.6, 0.8, 0.0), 1.0),
        ];
        let (p, _) = union_by_lines(&spheres, LINE_TOLERANCE).unwrap();
        let u = DVec3::new(0.6, 0.8, 0.0);
        let w = DVec3::new(-0.8, 0.6, 0.0);
        assert!(rel(p.volume, 7.068_583_470_6) < 1e-4, "{}", p.volume);
        assert!((p.centre - 0.5 * u).length() < 1e-4);
        assert!(rel(u.dot(p.inertia * u), 3.004_147_975_0) < 1e-3);
        assert!(rel(w.dot(p.inertia * w), 5.213_080_309_6) < 1e-3);
        assert!(rel(DVec3::Z.dot(p.inertia * DVec3::Z), 5.213_080_309_6) < 1e-3);
    }

    /// A chain, closed form: 5 spheres r = 3 mm, spacing 3 mm, ρ = 1200 kg/m³: V = 4.241150e-7 m³,
    /// m = 5.089380e-4 kg, I_axis = 2.038297e-9 kg·m², I_trans = 1.247789e-8 kg·m².
    #[test]
    fn five_sphere_pellet_reference() {
        let spheres: Vec<_> = (0..5)
            .map(|i| (DVec3::new(3e-3 * (i as f64 - 2.0), 0.0, 0.0), 3e-3))
            .collect();
        let p = union_of_spheres(&spheres).unwrap();
        let rho = 1200.0;
        assert!(rel(p.volume, 4.241_150e-7) < 1e-6);
        assert!(rel(p.volume, 5.0 * PI * 27e-9) < 1e-12);
        assert!(rel(p.mass(rho), 5.089_380e-4) < 1e-6);
        let i = p.inertia_for_density(rho);
        assert!(rel(i.x_axis.x, 2.038_297e-9) < 1e-6);
        assert!(rel(i.y_axis.y, 1.247_789e-8) < 1e-6);
        assert!(rel(i.z_axis.z, 1.247_789e-8) < 1e-6);
        assert!(i.x_axis.y.abs() + i.x_axis.z.abs() + i.y_axis.z.abs() < 1e-20);
    }

    /// Capsule limit (cylinder of length h with hemispherical caps; e.g. Meriam & Kraige table D/4
    /// for the cylinder and hemisphere). n equal spheres over the same length, spacing s: the
    /// union's squared disc radius differs from the capsule's R² by at most s²/4 (between two
    /// centres r² = R² − u², |u| ≤ s/2), so V, ∫r²z², ∫r⁴ differ by at most a fraction s²/(4R²),
    /// s²/(4R²) and s²/(2R²): the tolerance s²/R² bounds all of them. The volume deficit is also
    /// known exactly: (n − 1) π s³/12 (each gap loses ∫ π u² du over |u| ≤ s/2).
    #[test]
    fn long_chain_approaches_capsule() {
        let (r, h, n) = (1.0, 4.0, 200usize);
        let s = h / (n - 1) as f64;
        let spheres: Vec<_> = (0..n)
            .map(|i| (DVec3::new(-0.5 * h + s * i as f64, 0.0, 0.0), r))
            .collect();
        let p = union_of_spheres(&spheres).unwrap();

        let v_cyl = PI * r * r * h;
        let v_hemi = 2.0 / 3.0 * PI * r.powi(3);
        let v = v_cyl + 2.0 * v_hemi;
        let axial = 0.5 * v_cyl * r * r + 0.4 * (2.0 * v_hemi) * r * r;
        let d = 3.0 * r / 8.0; // hemisphere centroid from its flat face
        let hemi_own = 0.4 * v_hemi * r * r - v_hemi * d * d;
        let trans = v_cyl * (3.0 * r * r + h * h) / 12.0
            + 2.0 * (hemi_own + v_hemi * (0.5 * h + d).powi(2));

        let tol = s * s / (r * r);
        assert!(rel(p.volume, v) < tol);
        assert!(rel(p.inertia.x_axis.x, axial) < tol);
        assert!(rel(p.inertia.y_axis.y, trans) < tol);
        assert!(p.centre.length() < 1e-12);
        let deficit = (n - 1) as f64 * PI * s.powi(3) / 12.0;
        assert!(rel(v - p.volume, deficit) < 1e-8);
    }

    /// Disjoint, non-collinear spheres: the union is the parallel-axis (Steiner) sum.
    #[test]
    fn disjoint_general_equals_parallel_axis() {
        let spheres = [
            (DVec3::new(0.0, 0.0, 0.0), 1.0),
            (DVec3::new(2.5, 0.3, -0.4), 0.8),
            (DVec3::new(-0.5, 2.6, 1.0), 1.2),
        ];
        let p = union_of_spheres(&spheres).unwrap();
        let q = parallel_axis_sum(&spheres);
        assert!(rel(p.volume, q.volume) < 1e-4);
        assert!((p.centre - q.centre).length() < 1e-4);
        assert!(
            mat_rel(p.inertia, q.inertia) < 1e-4,
            "{}",
            mat_rel(p.inertia, q.inertia)
        );
    }

    /// Convergence of the line method on the §8.1 two-sphere clump (posed off-axis so it takes
    /// the general path): the change between successive grids falls steadily, the adaptive
    /// result stops below 1e-5, and its error against the exact values is of the same size.
    #[test]
    fn line_method_converges() {
        let u = DVec3::new(0.6, 0.0, 0.8);
        let spheres = [(DVec3::ZERO, 1.0), (u, 1.0)];
        let exact = union_of_spheres(&spheres).unwrap();
        let (p, history) = union_by_lines(&spheres, LINE_TOLERANCE).unwrap();
        println!("lines  change      error vs exact");
        let mut errors = Vec::new();
        for &(lines, change) in &history {
            let err = relative_change(&union_by_lines_at(&spheres, lines), &exact);
            println!("{lines:5}  {change:.3e}  {err:.3e}");
            errors.push(err);
        }
        assert!(history.iter().rev().take(2).all(|h| h.1 < LINE_TOLERANCE));
        assert!(relative_change(&p, &exact) < 1e-5);
        // Error falls by at least ×2.5 per doubling overall (observed order ≈ 2).
        let k = errors.len() as i32 - 1;
        assert!(
            errors[0] / errors[errors.len() - 1] > 2.5f64.powi(k),
            "{errors:?}"
        );
    }

    /// The general method is frame-independent: rotating a non-collinear overlapping clump
    /// rotates its tensor, `I' = R I Rᵀ`, within the method's accuracy.
    #[test]
    fn general_method_is_frame_independent() {
        let spheres = [
            (DVec3::new(0.0, 0.0, 0.0), 1.0),
            (DVec3::new(1.2, 0.0, 0.0), 0.9),
            (DVec3::new(0.0, 1.1, 0.3), 0.8),
            (DVec3::new(-0.4, -0.3, 1.0), 0.7),
        ];
        let q = DQuat::from_euler(glam::EulerRot::ZYX, 0.4, -0.9, 1.3);
        let rot = DMat3::from_quat(q);
        let turned: Vec<_> = spheres.iter().map(|&(c, r)| (q * c, r)).collect();
        let a = union_of_spheres(&spheres).unwrap();
        let b = union_of_spheres(&turned).unwrap();
        assert!(rel(a.volume, b.volume) < 3e-5);
        assert!((q * a.centre - b.centre).length() < 3e-5);
        assert!(mat_rel(rot * a.inertia * rot.transpose(), b.inertia) < 3e-5);
    }

    /// Spheres inside a larger concentric sphere add nothing.
    #[test]
    fn coincident_centres_are_largest_sphere() {
        let c = DVec3::new(1.0, 2.0, 3.0);
        let p = union_of_spheres(&[(c, 0.5), (c, 1.0), (c, 0.2)]).unwrap();
        let v = 4.0 / 3.0 * PI;
        assert!(rel(p.volume, v) < 1e-12);
        assert!(mat_rel(p.inertia, DMat3::IDENTITY * (0.4 * v)) < 1e-12);
    }

    /// A small sphere inside a large one on a line: still only the large sphere.
    #[test]
    fn contained_sphere_adds_nothing() {
        let p = union_of_spheres(&[(DVec3::ZERO, 1.0), (DVec3::new(0.3, 0.0, 0.0), 0.5)]).unwrap();
        let v = 4.0 / 3.0 * PI;
        assert!(rel(p.volume, v) < 1e-12);
        assert!(p.centre.length() < 1e-12);
        assert!(mat_rel(p.inertia, DMat3::IDENTITY * (0.4 * v)) < 1e-12);
    }

    /// Unequal collinear spheres, disjoint: the exact method equals the parallel-axis sum.
    #[test]
    fn disjoint_collinear_equals_parallel_axis() {
        let spheres = [
            (DVec3::new(0.0, 0.0, 0.0), 1.0),
            (DVec3::new(0.0, 0.0, 3.0), 0.5),
            (DVec3::new(0.0, 0.0, -2.5), 1.5),
        ];
        let p = union_of_spheres(&spheres).unwrap();
        let q = parallel_axis_sum(&spheres);
        assert!(rel(p.volume, q.volume) < 1e-12);
        assert!((p.centre - q.centre).length() < 1e-12);
        assert!(mat_rel(p.inertia, q.inertia) < 1e-12);
    }

    /// Unequal overlapping collinear spheres: exact and line methods agree.
    #[test]
    fn unequal_collinear_agrees_with_general() {
        let spheres = [
            (DVec3::new(0.0, 0.0, 0.0), 1.0),
            (DVec3::new(1.1, 0.0, 0.0), 0.6),
            (DVec3::new(-0.8, 0.0, 0.0), 1.3),
        ];
        let exact = union_of_spheres(&spheres).unwrap();
        let (lines, _) = union_by_lines(&spheres, LINE_TOLERANCE).unwrap();
        assert!(relative_change(&lines, &exact) < 3e-5);
    }

    /// An 8-sphere pellet chain (6 mm spheres, 2.8 mm apart) on a skew axis, forced through the
    /// line method, matches the exact collinear result: the general method on a real pellet size.
    #[test]
    fn skew_pellet_chain_general_matches_exact() {
        let u = DVec3::new(0.3, -0.5, 0.8).normalize();
        let spheres: Vec<_> = (0..8)
            .map(|i| {
                (
                    DVec3::new(1e-3, 2e-3, -3e-3) + u * (2.8e-3 * i as f64),
                    3e-3,
                )
            })
            .collect();
        let exact = union_of_spheres(&spheres).unwrap();
        let (lines, _) = union_by_lines(&spheres, LINE_TOLERANCE).unwrap();
        let change = relative_change(&lines, &exact);
        assert!(change < 3e-5, "{change}");
    }

    #[test]
    fn bad_input_is_an_error() {
        assert_eq!(union_of_spheres(&[]), Err(MassError::Empty));
        let e = union_of_spheres(&[(DVec3::ZERO, 1.0), (DVec3::X, -1.0)]).unwrap_err();
        assert_eq!(
            e,
            MassError::InvalidRadius {
                index: 1,
                radius: -1.0
            }
        );
        assert!(e.to_string().contains("positive, finite"));
        assert!(matches!(
            union_of_spheres(&[(DVec3::ZERO, 0.0)]),
            Err(MassError::InvalidRadius { index: 0, .. })
        ));
        assert!(matches!(
            union_of_spheres(&[(DVec3::ZERO, f64::NAN)]),
            Err(MassError::InvalidRadius { .. })
        ));
        assert!(matches!(
            union_of_spheres(&[(DVec3::ZERO, f64::INFINITY)]),
            Err(MassError::InvalidRadius { .. })
        ));
        assert!(matches!(
            union_of_spheres(&[(DVec3::new(f64::NAN, 0.0, 0.0), 1.0)]),
            Err(MassError::InvalidCentre { index: 0, .. })
        ));
        assert!(solid_cylinder(-1.0, 1.0).is_err());
        assert!(solid_cylinder(1.0, f64::NAN).is_err());
    }

    /// Solid cylinder against §8.1: a = 3 mm, L = 18 mm, ρ = 1200: V 5.089380e-7 m³,
    /// m 6.107256e-4 kg, I_axis 2.748265e-9 kg·m², I_trans 1.786372e-8 kg·m².
    #[test]
    fn solid_cylinder_reference() {
        let p = solid_cylinder(6e-3, 18e-3).unwrap();
        assert!(rel(p.volume, 5.089_380e-7) < 1e-6);
        assert!(rel(p.mass(1200.0), 6.107_256e-4) < 1e-6);
        let i = p.inertia_for_density(1200.0);
        assert!(rel(i.x_axis.x, 2.748_265e-9) < 1e-6);
        assert!(rel(i.y_axis.y, 1.786_372e-8) < 1e-6);
        assert!(rel(i.z_axis.z, 1.786_372e-8) < 1e-6);
    }

    fn check_frame(inertia: DMat3) -> PrincipalFrame {
        let f = principal_frame(&inertia);
        let r = DMat3::from_quat(f.rotation);
        let back = r * DMat3::from_diagonal(f.moments) * r.transpose();
        assert!(mat_rel(back, inertia) < 1e-9, "{back} vs {inertia}");
        assert!((f.rotation.length() - 1.0).abs() < 1e-12);
        let (a, b, c) = (r.x_axis, r.y_axis, r.z_axis);
        for (u, v) in [(a, b), (a, c), (b, c)] {
            assert!(u.dot(v).abs() < 1e-12);
        }
        for u in [a, b, c] {
            assert!((u.length() - 1.0).abs() < 1e-12);
        }
        assert!((a.cross(b).dot(c) - 1.0).abs() < 1e-12, "right-handed");
        assert!(f.moments.x <= f.moments.y && f.moments.y <= f.moments.z);
        f
    }

    /// L-shaped clump of three overlapping spheres: the principal frame reproduces the tensor
    /// (R diag Rᵀ = I), with orthonormal right-handed axes and ascending moments.
    #[test]
    fn principal_frame_of_l_clump() {
        let spheres = [
            (DVec3::new(0.0, 0.0, 0.0), 1.0),
            (DVec3::new(1.5, 0.0, 0.0), 1.0),
            (DVec3::new(0.0, 1.5, 0.0), 1.0),
        ];
        let p = union_of_spheres(&spheres).unwrap();
        let f = check_frame(p.inertia);
        // Mirror symmetry in x = y (exact also on the integration grid, which is symmetric)
        // makes z and (1, ±1, 0)/√2 principal; the clump is flat, so z has the largest moment,
        // and it is most spread along (1, −1, 0), so that axis has the smallest.
        let r = DMat3::from_quat(f.rotation);
        assert!(r.z_axis.dot(DVec3::Z).abs() > 1.0 - 1e-9);
        let diagonal = DVec3::new(1.0, -1.0, 0.0) / 2f64.sqrt();
        assert!(r.x_axis.dot(diagonal).abs() > 1.0 - 1e-9);
    }

    #[test]
    fn principal_frame_repeated_and_general() {
        // Sphere: all three equal.
        let f = check_frame(DMat3::IDENTITY * 2.5);
        assert!((f.moments - DVec3::splat(2.5)).abs().max_element() < 1e-15);
        // Axisymmetric chain along a skew axis: two equal moments.
        let u = DVec3::new(1.0, 2.0, -2.0) / 3.0;
        let p = union_of_spheres(&[(DVec3::ZERO, 1.0), (u, 1.0), (2.0 * u, 1.0)]).unwrap();
        let f = check_frame(p.inertia);
        assert!(rel(f.moments.y, f.moments.z) < 1e-12);
        let axis = DMat3::from_quat(f.rotation).x_axis;
        assert!(axis.dot(u).abs() > 1.0 - 1e-12);
        // A general rotated tensor with distinct moments, and already-diagonal unsorted input.
        let q = DQuat::from_euler(glam::EulerRot::XYZ, 0.3, 1.1, -2.0);
        let r = DMat3::from_quat(q);
        let t = r * DMat3::from_diagonal(DVec3::new(3.0, 1.0, 2.0)) * r.transpose();
        let f = check_frame(t);
        assert!((f.moments - DVec3::new(1.0, 2.0, 3.0)).abs().max_element() < 1e-12);
        check_frame(DMat3::from_diagonal(DVec3::new(5.0, 1.0, 3.0)));
        // Non-finite input: no panic.
        let _ = principal_frame(&DMat3::from_diagonal(DVec3::new(f64::NAN, 1.0, 2.0)));
    }
}
