//! The lane pipeline of the prototype: contacts as structure-of-arrays lanes, the contact law
//! evaluated `W` contacts at a time, forces scattered back in a fixed order.
//!
//! Per step it does everything a step's contact stages must: it gathers the spheres' state into
//! the lanes, tests which candidate pairs touch, evaluates the law with its history update on
//! every lane (the ones apart masked out, their history cleared), and sums each sphere's loads
//! in contact order and each body's loads in sphere order. The wall contacts' geometry (which
//! wall a sphere touches, where) stays scalar, as it differs per wall kind; their law runs in
//! lanes over the touches found.
//!
//! The law is written operation for operation as `repose_dem::contact::evaluate` (the same
//! products and sums in the same order, no fused multiply–add), so each contact's force and
//! torques are the scalar law's bits; only the order of the sums per sphere differs.

// Each lane loop indexes several arrays by the same lane `l` (and dimension `d`): written as
// iterators the loops would hide the one index the vectoriser turns into a vector lane.
#![allow(clippy::needless_range_loop)]

use glam::DVec3;
use repose_dem::contact::{
    ContactHistory, ContactModel, Rolling, RollingLever, RollingNormalForce, RollingOmega,
    Tangential,
};
use repose_dem::material::PairProperties;
use repose_dem::neighbors::PairContact;
use repose_dem::stepper::Simulation;
use repose_dem::walls::WallFrame;

/// The widest lane count (AVX-512: eight doubles).
pub const MAX_W: usize = 8;

/// What the lane law supports; the snapshot's model must be one of these.
pub fn supported(model: &ContactModel) -> Result<(), String> {
    if !matches!(model.tangential, Tangential::MindlinNoSlip) {
        return Err("the prototype's lanes run Mindlin no-slip only".into());
    }
    if !matches!(model.rolling, Rolling::ConstantTorque | Rolling::None) {
        return Err("the prototype's lanes run constant-torque rolling or none".into());
    }
    if model.rolling_omega != RollingOmega::Own {
        return Err("the prototype's lanes run rolling_omega = \"own\" only".into());
    }
    if model.rolling_lever != RollingLever::ContactDistance {
        return Err("the prototype's lanes run rolling_lever = \"contact-distance\" only".into());
    }
    Ok(())
}

/// The pair contacts as lanes, made at each neighbour rebuild from the engine's pair list.
#[derive(Default)]
pub struct PairLanes {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub m_eff: Vec<f64>,
    /// The pair's entry of the material table.
    pub props: Vec<u32>,
    pub xi: [Vec<f64>; 3],
    /// Per contact: the force on i, the torques on i and j.
    pub force: [Vec<f64>; 3],
    pub torque_i: [Vec<f64>; 3],
    pub torque_j: [Vec<f64>; 3],
    /// Per sphere, its entries `2·contact + side` (side 1: j) in contact order (CSR).
    pub offsets: Vec<u32>,
    pub entries: Vec<u32>,
    /// The number of real contacts (the lanes are padded to a multiple of `MAX_W`).
    pub len: usize,
}

/// The material table flattened for gathers: one row per (material a, material b).
pub struct Props {
    pub e: Vec<f64>,
    pub g: Vec<f64>,
    pub zeta: Vec<f64>,
    pub mu: Vec<f64>,
    pub mu_r: Vec<f64>,
    pub clamp: Vec<bool>,
    pub t2n: Vec<f64>,
    pub materials: usize,
}

impl Props {
    pub fn new(sim: &Simulation) -> Self {
        let n = 1 + sim
            .world
            .spheres
            .material
            .iter()
            .copied()
            .chain(sim.world.walls.iter().map(|w| w.material.0))
            .max()
            .unwrap_or(0) as usize;
        let mut p = Props {
            e: vec![],
            g: vec![],
            zeta: vec![],
            mu: vec![],
            mu_r: vec![],
            clamp: vec![],
            t2n: vec![],
            materials: n,
        };
        for a in 0..n {
            for b in 0..n {
                let q: &PairProperties = sim.world.pairs.get(a as u16, b as u16);
                p.e.push(q.effective_young_modulus);
                p.g.push(q.effective_shear_modulus);
                p.zeta.push(q.damping_ratio);
                p.mu.push(q.sliding_friction);
                p.mu_r.push(q.rolling_friction);
                p.clamp.push(q.clamp_normal_force);
                p.t2n.push(q.tangential_to_normal_damping);
            }
        }
        p
    }
}

impl PairLanes {
    /// The lanes of `pairs` (with their histories), and each sphere's entries.
    pub fn build(&mut self, sim: &Simulation, props: &Props) {
        let pairs: &[PairContact] = &sim.neighbors.pairs;
        let s = &sim.world.spheres;
        let n = pairs.len();
        let padded = n.div_ceil(MAX_W) * MAX_W;
        self.len = n;
        self.i.clear();
        self.j.clear();
        self.m_eff.clear();
        self.props.clear();
        for c in pairs {
            self.i.push(c.i);
            self.j.push(c.j);
            self.m_eff.push(c.effective_mass);
            let (a, b) = (s.material[c.i as usize], s.material[c.j as usize]);
            self.props
                .push(a as u32 * props.materials as u32 + b as u32);
        }
        // Padding lanes: a pair of sphere 0 with itself, masked out as apart.
        self.i.resize(padded, 0);
        self.j.resize(padded, 0);
        self.m_eff.resize(padded, 0.0);
        self.props.resize(padded, 0);
        for k in 0..3 {
            self.xi[k].clear();
            self.xi[k].extend(pairs.iter().map(|c| c.history.tangential[k]));
            self.xi[k].resize(padded, 0.0);
            for v in [
                &mut self.force[k],
                &mut self.torque_i[k],
                &mut self.torque_j[k],
            ] {
                v.clear();
                v.resize(padded, 0.0);
            }
        }
        // Each sphere's entries in contact order: a counting sort.
        let spheres = s.position.len();
        self.offsets.clear();
        self.offsets.resize(spheres + 1, 0);
        for c in pairs {
            self.offsets[c.i as usize + 1] += 1;
            self.offsets[c.j as usize + 1] += 1;
        }
        for k in 0..spheres {
            self.offsets[k + 1] += self.offsets[k];
        }
        self.entries.clear();
        self.entries.resize(2 * n, 0);
        let mut next: Vec<u32> = self.offsets[..spheres].to_vec();
        for (k, c) in pairs.iter().enumerate() {
            for (side, sphere) in [(0, c.i), (1, c.j)] {
                let at = &mut next[sphere as usize];
                self.entries[*at as usize] = 2 * k as u32 + side;
                *at += 1;
            }
        }
    }

    /// Writes the histories back into the engine's pair list (before its next rebuild).
    pub fn write_back(&self, pairs: &mut [PairContact]) {
        for (k, c) in pairs.iter_mut().enumerate() {
            c.history.tangential = DVec3::new(self.xi[0][k], self.xi[1][k], self.xi[2][k]);
        }
    }
}

/// A sphere's state columns, gathered per lane.
struct Side<const W: usize> {
    x: [[f64; W]; 3],
    v: [[f64; W]; 3],
    w: [[f64; W]; 3],
    wu: [[f64; W]; 3],
    arm: [[f64; W]; 3],
    r: [f64; W],
}

#[inline(always)]
fn gather<const W: usize>(sim: &Simulation, idx: &[u32]) -> Side<W> {
    let s = &sim.world.spheres;
    let mut out = Side {
        x: [[0.0; W]; 3],
        v: [[0.0; W]; 3],
        w: [[0.0; W]; 3],
        wu: [[0.0; W]; 3],
        arm: [[0.0; W]; 3],
        r: [0.0; W],
    };
    for (l, &k) in idx.iter().enumerate() {
        let k = k as usize;
        let (x, v, w, u, a) = (
            s.position[k],
            s.velocity[k],
            s.omega[k],
            s.omega_unit[k],
            s.arm[k],
        );
        for d in 0..3 {
            out.x[d][l] = x[d];
            out.v[d][l] = v[d];
            out.w[d][l] = w[d];
            out.wu[d][l] = u[d];
            out.arm[d][l] = a[d];
        }
        out.r[l] = s.radius[k];
    }
    out
}

/// The pair law over one chunk of `W` candidate contacts starting at `base`.
#[inline(always)]
fn pair_chunk<const W: usize>(
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    lanes: &mut PairLanes,
    base: usize,
) {
    let a = gather::<W>(sim, &lanes.i[base..base + W]);
    let b = gather::<W>(sim, &lanes.j[base..base + W]);
    let mut e = [0.0; W];
    let mut g = [0.0; W];
    let mut zeta = [0.0; W];
    let mut mu = [0.0; W];
    let mut mu_r = [0.0; W];
    let mut clamp = [false; W];
    let mut t2n = [0.0; W];
    for l in 0..W {
        let p = lanes.props[base + l] as usize;
        e[l] = props.e[p];
        g[l] = props.g[p];
        zeta[l] = props.zeta[p];
        mu[l] = props.mu[p];
        mu_r[l] = props.mu_r[p];
        clamp[l] = props.clamp[p];
        t2n[l] = props.t2n[p];
    }
    let mut m = [0.0; W];
    let mut x_in = [[0.0; W]; 3];
    let mut live = [false; W];
    for l in 0..W {
        let k = base + l;
        m[l] = lanes.m_eff[k];
        live[l] = k < lanes.len;
        for d in 0..3 {
            x_in[d][l] = lanes.xi[d][k];
        }
    }
    let mut out_xi = [[0.0; W]; 3];
    let mut out_f = [[0.0; W]; 3];
    let mut out_ti = [[0.0; W]; 3];
    let mut out_tj = [[0.0; W]; 3];
    let elastic_rolling = model.rolling_normal_force == RollingNormalForce::Elastic;
    let rolling = matches!(model.rolling, Rolling::ConstantTorque);
    let s56 = (5.0f64 / 6.0).sqrt();
    for l in 0..W {
        let d = [
            a.x[0][l] - b.x[0][l],
            a.x[1][l] - b.x[1][l],
            a.x[2][l] - b.x[2][l],
        ];
        let (ri, rj) = (a.r[l], b.r[l]);
        let sum = ri + rj;
        let dist2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let touching = dist2 < sum * sum && live[l];
        let dist = dist2.sqrt();
        let inv = 1.0 / (dist * sum);
        let coincident = dist <= 0.0;
        let n = if coincident {
            [0.0, 0.0, 1.0]
        } else {
            let f = sum * inv;
            [d[0] * f, d[1] * f, d[2] * f]
        };
        let r_eff = if coincident {
            ri * rj / sum
        } else {
            ri * rj * (dist * inv)
        };
        let overlap = sum - dist;
        let (li, lj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
        // (v_i − v_j) − (l_i ω_i + l_j ω_j) × n
        let q = [
            li * a.w[0][l] + lj * b.w[0][l],
            li * a.w[1][l] + lj * b.w[1][l],
            li * a.w[2][l] + lj * b.w[2][l],
        ];
        let qxn = [
            q[1] * n[2] - n[1] * q[2],
            q[2] * n[0] - n[2] * q[0],
            q[0] * n[1] - n[0] * q[1],
        ];
        let vr = [
            (a.v[0][l] - b.v[0][l]) - qxn[0],
            (a.v[1][l] - b.v[1][l]) - qxn[1],
            (a.v[2][l] - b.v[2][l]) - qxn[2],
        ];
        // The levers: contact point to each body's centre of mass.
        let lever = |arm: &[[f64; W]; 3], sign: f64, len: f64| -> f64 {
            let (ax, ay, az) = (arm[0][l], arm[1][l], arm[2][l]);
            if ax == 0.0 && ay == 0.0 && az == 0.0 {
                len
            } else {
                // arm + c with c = sign·n·len (c_i = −n l_i, c_j = n l_j)
                let c = [sign * n[0] * len, sign * n[1] * len, sign * n[2] * len];
                let p = [ax + c[0], ay + c[1], az + c[2]];
                (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
            }
        };
        let lever_i = lever(&a.arm, -1.0, li);
        let lever_j = lever(&b.arm, 1.0, lj);
        // The law (contact::evaluate with hertz, mindlin_no_slip, constant_torque).
        let v_n = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
        let v_t = [vr[0] - v_n * n[0], vr[1] - v_n * n[1], vr[2] - v_n * n[2]];
        let ca = (r_eff * overlap).sqrt();
        let elastic = (4.0 / 3.0) * e[l] * ca * overlap;
        let stiffness = 2.0 * e[l] * ca;
        let gamma = 2.0 * s56 * zeta[l] * (stiffness * m[l]).sqrt();
        let raw = elastic - gamma * v_n;
        let total = if clamp[l] { raw.max(0.0) } else { raw };
        let kt = 8.0 * g[l] * ca;
        let gt = gamma * t2n[l];
        // ξ rotated onto the plane (rotate_onto_plane), plus v_t dt.
        let x0 = [x_in[0][l], x_in[1][l], x_in[2][l]];
        let along = x0[0] * n[0] + x0[1] * n[1] + x0[2] * n[2];
        let len2 = x0[0] * x0[0] + x0[1] * x0[1] + x0[2] * x0[2];
        let projected = [
            x0[0] - along * n[0],
            x0[1] - along * n[1],
            x0[2] - along * n[2],
        ];
        let lost = along * along;
        let p2 = len2 - lost;
        let scale = (len2 / p2).sqrt();
        let rotated = if along == 0.0 {
            x0
        } else if lost <= 1e-6 * len2 {
            projected
        } else if p2 <= 1e-30 * len2 {
            [0.0; 3]
        } else {
            [
                projected[0] * scale,
                projected[1] * scale,
                projected[2] * scale,
            ]
        };
        let mut xi = [
            rotated[0] + v_t[0] * dt,
            rotated[1] + v_t[1] * dt,
            rotated[2] + v_t[2] * dt,
        ];
        let trial = [
            -kt * xi[0] - gt * v_t[0],
            -kt * xi[1] - gt * v_t[1],
            -kt * xi[2] - gt * v_t[2],
        ];
        let limit = mu[l] * total;
        let t2 = trial[0] * trial[0] + trial[1] * trial[1] + trial[2] * trial[2];
        let sliding = t2 > limit * limit;
        let cap = limit / t2.sqrt();
        let tangential = if !sliding {
            trial
        } else if t2 > 0.0 {
            [trial[0] * cap, trial[1] * cap, trial[2] * cap]
        } else {
            [0.0; 3]
        };
        if sliding {
            xi = if kt > 0.0 {
                [
                    -tangential[0] / kt,
                    -tangential[1] / kt,
                    -tangential[2] / kt,
                ]
            } else {
                [0.0; 3]
            };
        }
        let f_roll = if elastic_rolling { elastic } else { total };
        let sc = mu_r[l] * f_roll.max(0.0);
        let (ti, tj) = if rolling {
            let (si, sj) = (-sc * lever_i, -sc * lever_j);
            (
                [si * a.wu[0][l], si * a.wu[1][l], si * a.wu[2][l]],
                [sj * b.wu[0][l], sj * b.wu[1][l], sj * b.wu[2][l]],
            )
        } else {
            ([0.0; 3], [0.0; 3])
        };
        let f = [
            total * n[0] + tangential[0],
            total * n[1] + tangential[1],
            total * n[2] + tangential[2],
        ];
        let nxf = [
            n[1] * f[2] - f[1] * n[2],
            n[2] * f[0] - f[2] * n[0],
            n[0] * f[1] - f[0] * n[1],
        ];
        for dd in 0..3 {
            out_xi[dd][l] = if touching { xi[dd] } else { 0.0 };
            out_f[dd][l] = if touching { f[dd] } else { 0.0 };
            out_ti[dd][l] = if touching { ti[dd] - li * nxf[dd] } else { 0.0 };
            out_tj[dd][l] = if touching { tj[dd] - lj * nxf[dd] } else { 0.0 };
        }
    }
    for d in 0..3 {
        lanes.xi[d][base..base + W].copy_from_slice(&out_xi[d]);
        lanes.force[d][base..base + W].copy_from_slice(&out_f[d]);
        lanes.torque_i[d][base..base + W].copy_from_slice(&out_ti[d]);
        lanes.torque_j[d][base..base + W].copy_from_slice(&out_tj[d]);
    }
}

/// The pair law over every lane: `W` lanes at a time.
#[inline(always)]
fn pairs_w<const W: usize>(
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    lanes: &mut PairLanes,
) {
    let total = lanes.i.len();
    let mut base = 0;
    while base < total {
        pair_chunk::<W>(sim, model, props, dt, lanes, base);
        base += W;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn pairs_avx512(
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    lanes: &mut PairLanes,
) {
    pairs_w::<8>(sim, model, props, dt, lanes)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn pairs_avx2(
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    lanes: &mut PairLanes,
) {
    pairs_w::<4>(sim, model, props, dt, lanes)
}

/// Which instruction set the lanes run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Avx512,
    Avx2,
    Portable,
}

impl Isa {
    /// The widest this processor has.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx512vl")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }
}

/// The pair law over every lane, on `isa`.
pub fn pairs(
    isa: Isa,
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    lanes: &mut PairLanes,
) {
    match isa {
        // SAFETY: `Isa::detect` found these features on this processor.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { pairs_avx512(sim, model, props, dt, lanes) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { pairs_avx2(sim, model, props, dt, lanes) },
        _ => pairs_w::<4>(sim, model, props, dt, lanes),
    }
}

/// The touching wall contacts of a step, found by the scalar geometry, and their law's lanes.
#[derive(Default)]
pub struct WallLanes {
    /// Per touch: the wall-contact entry (index into `neighbors.walls`), the sphere.
    pub entry: Vec<u32>,
    pub sphere: Vec<u32>,
    pub props: Vec<u32>,
    pub overlap: Vec<f64>,
    pub n: [Vec<f64>; 3],
    /// Velocity of the sphere relative to the wall at the contact point.
    pub vr: [Vec<f64>; 3],
    pub xi: [Vec<f64>; 3],
    pub force: [Vec<f64>; 3],
    pub torque: [Vec<f64>; 3],
    /// Per wall-contact entry: its touch this step, or u32::MAX.
    pub touch_of: Vec<u32>,
    /// Per wall contact entry: the tangential history, kept between steps.
    pub history: [Vec<f64>; 3],
    frames: Vec<WallFrame>,
}

impl WallLanes {
    /// The histories from the engine's wall-contact list (at a rebuild).
    pub fn build(&mut self, sim: &Simulation) {
        let w = &sim.neighbors.walls;
        for k in 0..3 {
            self.history[k].clear();
            self.history[k].extend(w.iter().map(|c| c.history.tangential[k]));
        }
        self.touch_of.clear();
        self.touch_of.resize(w.len(), u32::MAX);
    }

    /// The scalar geometry: which entries touch, with their normal, overlap and relative
    /// velocity; the analytic walls' one pass (one entry per sphere and wall).
    pub fn touches(&mut self, sim: &Simulation, props: &Props) {
        let s = &sim.world.spheres;
        let walls = &sim.world.walls;
        self.frames.clear();
        self.frames.extend(walls.iter().map(|w| w.frame()));
        self.entry.clear();
        self.sphere.clear();
        self.props.clear();
        self.overlap.clear();
        for k in 0..3 {
            self.n[k].clear();
            self.vr[k].clear();
            self.xi[k].clear();
        }
        for (e, c) in sim.neighbors.walls.iter().enumerate() {
            let i = c.sphere as usize;
            let wall = &walls[c.wall as usize];
            let frame = &self.frames[c.wall as usize];
            self.touch_of[e] = u32::MAX;
            if !wall.active {
                continue;
            }
            let (x, r) = (s.position[i], s.radius[i]);
            let Some(t) = wall.geometry.touch(c.feature, frame.to_local(x), r) else {
                continue;
            };
            let normal = frame.direction_to_world(t.normal);
            let lever_c = -normal * (r - 0.5 * t.overlap);
            let vr = s.velocity[i] + s.omega[i].cross(lever_c) - frame.velocity_at(x + lever_c);
            self.touch_of[e] = self.entry.len() as u32;
            self.entry.push(e as u32);
            self.sphere.push(i as u32);
            self.props
                .push(s.material[i] as u32 * props.materials as u32 + wall.material.0 as u32);
            self.overlap.push(t.overlap);
            for k in 0..3 {
                self.n[k].push(normal[k]);
                self.vr[k].push(vr[k]);
                self.xi[k].push(self.history[k][e]);
            }
        }
        let padded = self.entry.len().div_ceil(MAX_W) * MAX_W;
        self.sphere.resize(padded, 0);
        self.props.resize(padded, 0);
        self.overlap.resize(padded, 0.0);
        for k in 0..3 {
            self.n[k].resize(padded, 0.0);
            self.vr[k].resize(padded, 0.0);
            self.xi[k].resize(padded, 0.0);
            self.force[k].clear();
            self.force[k].resize(padded, 0.0);
            self.torque[k].clear();
            self.torque[k].resize(padded, 0.0);
        }
    }
}

/// The wall law over one chunk of `W` touches at `base`.
#[inline(always)]
fn wall_chunk<const W: usize>(
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    t: &mut WallLanes,
    base: usize,
) {
    let s = &sim.world.spheres;
    let a = gather::<W>(sim, &t.sphere[base..base + W]);
    let real = t.entry.len();
    let (mut e, mut g, mut zeta, mut mu, mut mu_r, mut t2n) =
        ([0.0; W], [0.0; W], [0.0; W], [0.0; W], [0.0; W], [0.0; W]);
    let mut clamp = [false; W];
    let (mut mass, mut ov, mut live) = ([0.0; W], [0.0; W], [false; W]);
    let (mut nn, mut vv, mut x_in) = ([[0.0; W]; 3], [[0.0; W]; 3], [[0.0; W]; 3]);
    for l in 0..W {
        let k = base + l;
        let p = t.props[k] as usize;
        e[l] = props.e[p];
        g[l] = props.g[p];
        zeta[l] = props.zeta[p];
        mu[l] = props.mu[p];
        mu_r[l] = props.mu_r[p];
        clamp[l] = props.clamp[p];
        t2n[l] = props.t2n[p];
        mass[l] = s.contact_mass[t.sphere[k] as usize];
        ov[l] = t.overlap[k];
        live[l] = k < real;
        for d in 0..3 {
            nn[d][l] = t.n[d][k];
            vv[d][l] = t.vr[d][k];
            x_in[d][l] = t.xi[d][k];
        }
    }
    let (mut out_xi, mut out_f, mut out_t) = ([[0.0; W]; 3], [[0.0; W]; 3], [[0.0; W]; 3]);
    let elastic_rolling = model.rolling_normal_force == RollingNormalForce::Elastic;
    let rolling = matches!(model.rolling, Rolling::ConstantTorque);
    let s56 = (5.0f64 / 6.0).sqrt();
    for l in 0..W {
        let live = live[l];
        let m = mass[l];
        let r = a.r[l];
        let overlap = ov[l];
        let n = [nn[0][l], nn[1][l], nn[2][l]];
        let len = r - 0.5 * overlap;
        let lc = [-n[0] * len, -n[1] * len, -n[2] * len];
        let (ax, ay, az) = (a.arm[0][l], a.arm[1][l], a.arm[2][l]);
        let lever_i = if ax == 0.0 && ay == 0.0 && az == 0.0 {
            len
        } else {
            let q = [ax + lc[0], ay + lc[1], az + lc[2]];
            (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt()
        };
        let vr = [vv[0][l], vv[1][l], vv[2][l]];
        let v_n = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
        let v_t = [vr[0] - v_n * n[0], vr[1] - v_n * n[1], vr[2] - v_n * n[2]];
        let ca = (r * overlap).sqrt();
        let elastic = (4.0 / 3.0) * e[l] * ca * overlap;
        let stiffness = 2.0 * e[l] * ca;
        let gamma = 2.0 * s56 * zeta[l] * (stiffness * m).sqrt();
        let raw = elastic - gamma * v_n;
        let total = if clamp[l] { raw.max(0.0) } else { raw };
        let kt = 8.0 * g[l] * ca;
        let gt = gamma * t2n[l];
        let x0 = [x_in[0][l], x_in[1][l], x_in[2][l]];
        let along = x0[0] * n[0] + x0[1] * n[1] + x0[2] * n[2];
        let len2 = x0[0] * x0[0] + x0[1] * x0[1] + x0[2] * x0[2];
        let projected = [
            x0[0] - along * n[0],
            x0[1] - along * n[1],
            x0[2] - along * n[2],
        ];
        let lost = along * along;
        let p2 = len2 - lost;
        let scale = (len2 / p2).sqrt();
        let rotated = if along == 0.0 {
            x0
        } else if lost <= 1e-6 * len2 {
            projected
        } else if p2 <= 1e-30 * len2 {
            [0.0; 3]
        } else {
            [
                projected[0] * scale,
                projected[1] * scale,
                projected[2] * scale,
            ]
        };
        let mut xi = [
            rotated[0] + v_t[0] * dt,
            rotated[1] + v_t[1] * dt,
            rotated[2] + v_t[2] * dt,
        ];
        let trial = [
            -kt * xi[0] - gt * v_t[0],
            -kt * xi[1] - gt * v_t[1],
            -kt * xi[2] - gt * v_t[2],
        ];
        let limit = mu[l] * total;
        let t2 = trial[0] * trial[0] + trial[1] * trial[1] + trial[2] * trial[2];
        let sliding = t2 > limit * limit;
        let cap = limit / t2.sqrt();
        let tangential = if !sliding {
            trial
        } else if t2 > 0.0 {
            [trial[0] * cap, trial[1] * cap, trial[2] * cap]
        } else {
            [0.0; 3]
        };
        if sliding {
            xi = if kt > 0.0 {
                [
                    -tangential[0] / kt,
                    -tangential[1] / kt,
                    -tangential[2] / kt,
                ]
            } else {
                [0.0; 3]
            };
        }
        let f_roll = if elastic_rolling { elastic } else { total };
        let sc = mu_r[l] * f_roll.max(0.0);
        let ti = if rolling {
            let si = -sc * lever_i;
            [si * a.wu[0][l], si * a.wu[1][l], si * a.wu[2][l]]
        } else {
            [0.0; 3]
        };
        let f = [
            total * n[0] + tangential[0],
            total * n[1] + tangential[1],
            total * n[2] + tangential[2],
        ];
        // lever_c × F + rolling torque
        let lxf = [
            lc[1] * f[2] - f[1] * lc[2],
            lc[2] * f[0] - f[2] * lc[0],
            lc[0] * f[1] - f[0] * lc[1],
        ];
        for d in 0..3 {
            out_xi[d][l] = if live { xi[d] } else { 0.0 };
            out_f[d][l] = if live { f[d] } else { 0.0 };
            out_t[d][l] = if live { lxf[d] + ti[d] } else { 0.0 };
        }
    }
    for d in 0..3 {
        t.xi[d][base..base + W].copy_from_slice(&out_xi[d]);
        t.force[d][base..base + W].copy_from_slice(&out_f[d]);
        t.torque[d][base..base + W].copy_from_slice(&out_t[d]);
    }
}

#[inline(always)]
fn walls_w<const W: usize>(
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    t: &mut WallLanes,
) {
    let total = t.sphere.len();
    let mut base = 0;
    while base < total {
        wall_chunk::<W>(sim, model, props, dt, t, base);
        base += W;
    }
    // The histories back per entry; an entry without a touch forgets its history.
    for (e, &touch) in t.touch_of.iter().enumerate() {
        for d in 0..3 {
            t.history[d][e] = if touch == u32::MAX {
                0.0
            } else {
                t.xi[d][touch as usize]
            };
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn walls_avx512(
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    t: &mut WallLanes,
) {
    walls_w::<8>(sim, model, props, dt, t)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn walls_avx2(
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    t: &mut WallLanes,
) {
    walls_w::<4>(sim, model, props, dt, t)
}

/// The wall law over every touch, on `isa`.
pub fn walls(
    isa: Isa,
    sim: &Simulation,
    model: &ContactModel,
    props: &Props,
    dt: f64,
    t: &mut WallLanes,
) {
    match isa {
        // SAFETY: `Isa::detect` found these features on this processor.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { walls_avx512(sim, model, props, dt, t) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { walls_avx2(sim, model, props, dt, t) },
        _ => walls_w::<4>(sim, model, props, dt, t),
    }
}

/// Each body's force and torque: gravity, then its spheres' pair entries in contact order and
/// their wall touches in entry order, as the engine's reduction orders them per sphere.
pub fn reduce(
    sim: &Simulation,
    pairs: &PairLanes,
    walls: &WallLanes,
    force: &mut Vec<DVec3>,
    torque: &mut Vec<DVec3>,
) {
    let s = &sim.world.spheres;
    let b = &sim.world.bodies;
    let nl = &sim.neighbors;
    let g = sim.world.gravity;
    force.clear();
    torque.clear();
    for body in 0..b.len() {
        let (first, count) = (b.first_sphere[body] as usize, b.sphere_count[body] as usize);
        let mut f = b.mass[body] * g;
        let mut t = DVec3::ZERO;
        for k in first..first + count {
            let mut fk = DVec3::ZERO;
            let mut tk = DVec3::ZERO;
            let (a, e) = (pairs.offsets[k] as usize, pairs.offsets[k + 1] as usize);
            for &entry in &pairs.entries[a..e] {
                let c = (entry >> 1) as usize;
                let sign = if entry & 1 == 0 { 1.0 } else { -1.0 };
                let tq = if entry & 1 == 0 {
                    &pairs.torque_i
                } else {
                    &pairs.torque_j
                };
                fk += sign * DVec3::new(pairs.force[0][c], pairs.force[1][c], pairs.force[2][c]);
                tk += DVec3::new(tq[0][c], tq[1][c], tq[2][c]);
            }
            let (a, e) = (nl.wall_offsets[k] as usize, nl.wall_offsets[k + 1] as usize);
            for entry in a..e {
                let touch = walls.touch_of[entry];
                if touch != u32::MAX {
                    let c = touch as usize;
                    fk += DVec3::new(walls.force[0][c], walls.force[1][c], walls.force[2][c]);
                    tk += DVec3::new(walls.torque[0][c], walls.torque[1][c], walls.torque[2][c]);
                }
            }
            f += fk;
            t += tk + s.arm[k].cross(fk);
        }
        force.push(f);
        torque.push(t);
    }
}

/// The engine's per-contact law, for a contact of the lanes: its force (a check that the lanes
/// are the scalar law's bits).
pub fn scalar_pair_force(
    sim: &Simulation,
    model: &ContactModel,
    c: &PairContact,
    dt: f64,
) -> Option<(DVec3, ContactHistory)> {
    use repose_dem::contact::{self, ContactInput};
    let s = &sim.world.spheres;
    let (i, j) = (c.i as usize, c.j as usize);
    let d = s.position[i] - s.position[j];
    let (ri, rj) = (s.radius[i], s.radius[j]);
    let sum = ri + rj;
    let dist2 = d.length_squared();
    if dist2 >= sum * sum {
        return None;
    }
    let dist = dist2.sqrt();
    let inv = 1.0 / (dist * sum);
    let (n, r_eff) = (d * (sum * inv), ri * rj * (dist * inv));
    let overlap = sum - dist;
    let (li, lj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
    let lever = |arm: DVec3, to: DVec3, len: f64| {
        if arm == DVec3::ZERO {
            len
        } else {
            (arm + to).length()
        }
    };
    let input = ContactInput {
        overlap,
        normal: n,
        effective_radius: r_eff,
        effective_mass: c.effective_mass,
        relative_velocity: (s.velocity[i] - s.velocity[j])
            - (li * s.omega[i] + lj * s.omega[j]).cross(n),
        omega_i: s.omega[i],
        omega_j: s.omega[j],
        omega_unit_i: s.omega_unit[i],
        omega_unit_j: s.omega_unit[j],
        lever_i: lever(s.arm[i], -n * li, li),
        lever_j: lever(s.arm[j], n * lj, lj),
        rolling_inertia: 0.0,
        wall: false,
        dt,
    };
    let props = sim.world.pairs.get(s.material[i], s.material[j]);
    let mut h = c.history;
    let res = contact::evaluate(model, props, &input, &mut h);
    Some((res.force, h))
}
