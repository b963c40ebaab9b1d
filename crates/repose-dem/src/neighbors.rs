//! Neighbour search: a cell grid with a Verlet skin, rebuilt when any sphere has moved more than
//! half the skin since the last build (a displacement criterion, as LIGGGHTS `neigh_modify check
//! yes`). Candidate pairs are all spheres of different bodies whose surfaces are closer than the
//! skin; candidate wall contacts are the wall features within the skin of a sphere. The contact
//! history of pairs that were touching is carried into the new lists, keyed by stable sphere ids.
//!
//! The grid's cell edge is the largest sphere diameter plus the skin, so a sphere's partners lie in
//! the 27 surrounding cells; building is O(N) for polydisperse radii within one order of magnitude.

use glam::DVec3;
use rayon::prelude::*;

use crate::contact::ContactHistory;
use crate::world::World;

/// Spheres per block of the pair-force stage. The pairs are split by their first sphere into
/// blocks of this many consecutive spheres, fixed whatever the thread count; a block sums the
/// loads of the contacts whose spheres both lie in it straight into those spheres (one writer
/// per sphere, so no atomics), and writes the load on the second sphere of a pair that reaches
/// into a later block to a slot of its own, which the per-body sums add in pair order. After the
/// spatial sort ([`crate::spatial_order`]) a block is a compact region and most pairs are local.
pub const BLOCK_SPHERES: usize = 512;

/// One candidate particle–particle contact: what the force computation reads and updates (one
/// 64-byte cache line).
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct PairContact {
    /// Sphere index i (i < j).
    pub i: u32,
    /// Sphere index j.
    pub j: u32,
    /// Effective mass `m* = m_im_j/(m_i + m_j)` of the two bodies, fixed for the pair [kg].
    pub effective_mass: f64,
    /// History of the contact law.
    pub history: ContactHistory,
}

/// Force and torque (about the sphere's centre) on one sphere from particle–particle contacts.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct SphereLoad {
    /// Force [N].
    pub force: DVec3,
    /// Torque about the sphere centre [N·m].
    pub torque: DVec3,
}

impl std::ops::AddAssign for SphereLoad {
    #[inline(always)]
    fn add_assign(&mut self, other: Self) {
        self.force += other.force;
        self.torque += other.torque;
    }
}

/// Whether the spheres of candidate pair `p` overlap now (the test the force computation uses).
#[inline(always)]
pub fn touching(world: &World, p: &PairContact) -> bool {
    let s = &world.spheres;
    let (i, j) = (p.i as usize, p.j as usize);
    let sum = s.radius[i] + s.radius[j];
    (s.position[i] - s.position[j]).length_squared() < sum * sum
}

/// One candidate sphere–wall contact and its per-step result.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallContact {
    /// Sphere index.
    pub sphere: u32,
    /// Wall index.
    pub wall: u32,
    /// Feature of the wall geometry (triangle index for meshes).
    pub feature: u32,
    /// History of the contact law.
    pub history: ContactHistory,
    /// Force on the sphere this step [N].
    pub force: DVec3,
    /// Torque on the sphere about its centre [N·m].
    pub torque: DVec3,
}

/// The neighbour lists and the state needed to decide when to rebuild them.
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    /// Skin distance [m].
    pub skin: f64,
    /// Whether a rebuild carries the wall contacts' last forces with their histories (set by
    /// the stepper with resting particles).
    pub carry_wall_forces: bool,
    /// Candidate pairs, sorted by (i, j).
    pub pairs: Vec<PairContact>,
    /// Per block of [`BLOCK_SPHERES`] spheres, where its pairs (by sphere i) start in `pairs`
    /// (length blocks + 1).
    pub block_pairs: Vec<u32>,
    /// Per block, where its slots start in `remote_loads` (length blocks + 1).
    pub block_remotes: Vec<u32>,
    /// Per sphere, the load of its contacts within its block, from the last force computation.
    pub loads: Vec<SphereLoad>,
    /// Per pair whose sphere j lies in a later block than i, in pair order: the load on j.
    pub remote_loads: Vec<SphereLoad>,
    /// Per sphere, where its slots start in `remote_index` (length N + 1).
    pub remote_offsets: Vec<u32>,
    /// Slots of `remote_loads` that load each sphere, in pair order.
    pub remote_index: Vec<u32>,
    /// Candidate wall contacts, sorted by sphere.
    pub walls: Vec<WallContact>,
    /// Per sphere, where its wall contacts start in `walls` (length N + 1).
    pub wall_offsets: Vec<u32>,
    /// Sphere positions at the last build [m].
    reference: Vec<DVec3>,
    /// Stable sphere ids at the last build (the indices in the lists refer to that order).
    reference_uids: Vec<u32>,
    /// Wall displacements [m] and angles [rad] at the last build.
    wall_reference: Vec<(DVec3, f64)>,
    /// Set when spheres were added or removed: the lists' indices are stale.
    stale: bool,
    /// Number of builds so far.
    pub builds: u64,
    // Scratch, kept to avoid reallocating at every build.
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
    uid_index: Vec<u32>,
}

/// A sphere as the candidate test of the neighbour build reads it (in cell order).
struct Candidate {
    position: DVec3,
    radius: f64,
    body: u32,
    index: u32,
}

type PairKey = (u32, u32);

/// Spheres per task of the neighbour build's candidate searches. A piling run has 2,600–3,300
/// spheres: chunks of 1,024 made three or four tasks, which two threads share unevenly.
const BUILD_CHUNK: usize = 256;

/// Most times the cell edge of the pair grid grows by 1.25 to fit the sphere extent.
const MAX_CELL_GROWTHS: usize = 4000;

/// A [`WallContact`] as plain data for [`NeighborList::visit_state`] (the contact itself has
/// padding after its three ids).
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct WallRecord {
    ids: [u32; 4],
    vectors: [DVec3; 4],
}

impl NeighborList {
    /// An empty list with skin `skin` [m].
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            ..Default::default()
        }
    }

    /// Whether the lists must be rebuilt: sphere count changed, or any sphere (relative to the
    /// walls) moved more than half the skin.
    pub fn needs_rebuild(&self, world: &World) -> bool {
        let Some((reference, limit2)) = self.move_limit(world) else {
            return true;
        };
        world
            .spheres
            .position
            .par_iter()
            .zip(reference.par_iter())
            .with_min_len(4096)
            .any(|(p, r)| (*p - *r).length_squared() > limit2)
    }

    /// The displacement test of [`NeighborList::needs_rebuild`] for a stage that moves the
    /// spheres and tests them as it goes: `None` when the lists must be rebuilt whatever the
    /// spheres do (spheres added or removed, the walls moved by half the skin), otherwise the
    /// spheres' positions at the last build and the square of the distance beyond which one of
    /// them calls for a rebuild.
    pub fn move_limit(&self, world: &World) -> Option<(&[DVec3], f64)> {
        if self.stale
            || self.reference.len() != world.spheres.len()
            || self.wall_reference.len() != world.walls.len()
        {
            return None;
        }
        let wall_move = world
            .walls
            .iter()
            .zip(&self.wall_reference)
            .map(|(w, (d, angle))| {
                let turn = w
                    .rotation
                    .as_ref()
                    .map_or(0.0, |r| r.sweep(w.angle - *angle));
                (w.displacement - *d).length() + turn
            })
            .fold(0.0, f64::max);
        let limit = 0.5 * self.skin - wall_move;
        (limit > 0.0).then_some((self.reference.as_slice(), limit * limit))
    }

    /// Bytes held by the lists and their scratch buffers (capacities, not lengths).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.pairs.capacity() * size_of::<PairContact>()
            + (self.loads.capacity() + self.remote_loads.capacity()) * size_of::<SphereLoad>()
            + self.walls.capacity() * size_of::<WallContact>()
            + (self.block_pairs.capacity()
                + self.block_remotes.capacity()
                + self.remote_offsets.capacity()
                + self.remote_index.capacity()
                + self.wall_offsets.capacity()
                + self.reference_uids.capacity()
                + self.cell_of.capacity()
                + self.cell_start.capacity()
                + self.sorted.capacity()
                + self.uid_index.capacity())
                * size_of::<u32>()
            + (self.reference.capacity() + self.wall_reference.capacity()) * size_of::<DVec3>()
    }

    /// Hands the lists, their build references and scratch (with capacities: they count in
    /// [`NeighborList::memory_bytes`]) to `v` (see [`crate::state`]); a reader's result is checked
    /// against `world`. Restoring the lists rather than building them again keeps the next steps'
    /// bits: a build at another step gives other candidate pairs and sums their loads in another
    /// order.
    ///
    /// # Errors
    /// [`StateError`](crate::state::StateError) when what was read does not fit.
    pub fn visit_state(
        &mut self,
        v: &mut impl crate::state::StateVisitor,
        world: &World,
    ) -> Result<(), crate::state::StateError> {
        use crate::state::{check_indices, check_len, check_offsets, visit_bool, visit_mapped};
        // The skin is the case's: read to check it.
        let mut skin = self.skin;
        v.scalar(&mut skin);
        if skin.to_bits() != self.skin.to_bits() {
            return Err(crate::state::StateError(format!(
                "the neighbour skin is {skin} m, the case's {} m",
                self.skin
            )));
        }
        v.column(&mut self.pairs);
        v.column(&mut self.block_pairs);
        v.column(&mut self.block_remotes);
        v.column(&mut self.loads);
        v.column(&mut self.remote_loads);
        v.column(&mut self.remote_offsets);
        v.column(&mut self.remote_index);
        visit_mapped(
            v,
            &mut self.walls,
            |c| WallRecord {
                ids: [c.sphere, c.wall, c.feature, 0],
                vectors: [c.history.tangential, c.history.rolling, c.force, c.torque],
            },
            |r| WallContact {
                sphere: r.ids[0],
                wall: r.ids[1],
                feature: r.ids[2],
                history: ContactHistory {
                    tangential: r.vectors[0],
                    rolling: r.vectors[1],
                },
                force: r.vectors[2],
                torque: r.vectors[3],
            },
        );
        v.column(&mut self.wall_offsets);
        v.column(&mut self.reference);
        v.column(&mut self.reference_uids);
        crate::state::visit_mapped(
            v,
            &mut self.wall_reference,
            |(d, angle)| [d.x, d.y, d.z, *angle],
            |[x, y, z, angle]| (DVec3::new(x, y, z), angle),
        );
        visit_bool(v, &mut self.stale);
        v.scalar(&mut self.builds);
        v.column(&mut self.cell_of);
        v.column(&mut self.cell_start);
        v.column(&mut self.sorted);
        v.column(&mut self.uid_index);
        if !v.restoring() || self.builds == 0 {
            return Ok(());
        }
        // The lists index the spheres as they were at the last build.
        let n = self.reference.len();
        check_len("neighbour reference ids", self.reference_uids.len(), n)?;
        check_len("neighbour loads", self.loads.len(), n)?;
        let ends: Vec<u32> = self.pairs.iter().flat_map(|p| [p.i, p.j]).collect();
        check_indices("neighbour pairs", &ends, n)?;
        let blocks = n.div_ceil(BLOCK_SPHERES);
        check_offsets(
            "neighbour blocks",
            &self.block_pairs,
            blocks,
            self.pairs.len(),
        )?;
        check_offsets(
            "neighbour block slots",
            &self.block_remotes,
            blocks,
            self.remote_loads.len(),
        )?;
        check_offsets(
            "neighbour remote offsets",
            &self.remote_offsets,
            n,
            self.remote_index.len(),
        )?;
        check_indices(
            "neighbour remote slots",
            &self.remote_index,
            self.remote_loads.len(),
        )?;
        // Each block's pairs start in it (i < j) and its slots count the pairs reaching beyond it,
        // as the pair-force stage takes them.
        for b in 0..blocks {
            let (first, end) = (b * BLOCK_SPHERES, ((b + 1) * BLOCK_SPHERES).min(n));
            let pairs = &self.pairs[self.block_pairs[b] as usize..self.block_pairs[b + 1] as usize];
            let inside = pairs
                .iter()
                .all(|p| (first..end).contains(&(p.i as usize)) && p.i < p.j && (p.j as usize) < n);
            let remote = pairs.iter().filter(|p| p.j as usize >= end).count();
            if !inside || remote != (self.block_remotes[b + 1] - self.block_remotes[b]) as usize {
                return Err(crate::state::StateError(format!(
                    "the pairs of neighbour block {b} do not fit its spheres and slots"
                )));
            }
        }
        check_offsets(
            "wall contact offsets",
            &self.wall_offsets,
            n,
            self.walls.len(),
        )?;
        let spheres: Vec<u32> = self.walls.iter().map(|c| c.sphere).collect();
        check_indices("wall contacts", &spheres, n)?;
        let walls: Vec<u32> = self.walls.iter().map(|c| c.wall).collect();
        check_indices("wall contacts' walls", &walls, world.walls.len())?;
        // A mesh's features are its triangles; the analytic walls have the one feature 0.
        for c in &self.walls {
            let features = match &world.walls[c.wall as usize].geometry {
                crate::walls::WallGeometry::Mesh(m) => m.triangles().len(),
                _ => 1,
            };
            if c.feature as usize >= features {
                return Err(crate::state::StateError(format!(
                    "a contact with wall {} names its feature {}, beyond its {features}",
                    c.wall, c.feature
                )));
            }
        }
        Ok(())
    }

    /// Marks the lists stale (spheres were added or removed); the next check rebuilds them.
    pub fn invalidate(&mut self) {
        self.stale = true;
    }

    /// Rebuilds both lists, carrying contact history over by stable sphere ids.
    pub fn rebuild(&mut self, world: &World) {
        self.builds += 1;
        let s = &world.spheres;
        let n = s.len();

        // Where each sphere of the last build is now (u32::MAX: removed): the identity unless
        // spheres were removed, added or reordered since, then found through the stable uids.
        let moved = self.reference_uids.as_slice() != s.uid.as_slice();
        if moved {
            let max_uid = s.uid.iter().chain(&self.reference_uids).copied().max();
            self.uid_index.clear();
            self.uid_index
                .resize(max_uid.map_or(0, |u| u as usize + 1), u32::MAX);
            for (k, &u) in s.uid.iter().enumerate() {
                self.uid_index[u as usize] = k as u32;
            }
        }
        let uid_index = &self.uid_index;
        let reference_uids = &self.reference_uids;
        let now = |old: u32| -> u32 {
            if moved {
                reference_uids
                    .get(old as usize)
                    .map_or(u32::MAX, |&u| uid_index[u as usize])
            } else {
                old
            }
        };

        // History of the contacts that were touching, keyed by the current (i, j), i < j; a pair
        // whose spheres swapped order is the same contact seen from the other side, and its
        // history vectors change sign.
        let mut old_pairs: Vec<(PairKey, ContactHistory)> = self
            .pairs
            .iter()
            .filter(|p| p.history != ContactHistory::default())
            .filter_map(|p| {
                let (a, b) = (now(p.i), now(p.j));
                if a == u32::MAX || b == u32::MAX {
                    None
                } else if a < b {
                    Some(((a, b), p.history))
                } else {
                    let h = p.history;
                    let flipped = ContactHistory {
                        tangential: -h.tangential,
                        rolling: -h.rolling,
                    };
                    Some(((b, a), flipped))
                }
            })
            .collect();
        old_pairs.sort_unstable_by_key(|e| e.0);
        let mut old_walls: Vec<((u32, u32, u32), ContactHistory)> = self
            .walls
            .iter()
            .filter(|c| c.history != ContactHistory::default())
            .filter_map(|c| {
                let k = now(c.sphere);
                (k != u32::MAX).then_some(((k, c.wall, c.feature), c.history))
            })
            .collect();
        old_walls.sort_unstable_by_key(|e| e.0);
        // With resting particles the last force travels too: the force stage recomputes it for
        // every contact but those of resting spheres with still walls (crate::resting), whose
        // last force is what the wall's reaction sums. Only then: twice the bytes to sort made
        // the rebuild 10-15 % slower.
        type WallKey = (u32, u32, u32);
        let mut old_forces: Vec<(WallKey, (DVec3, DVec3))> = Vec::new();
        if self.carry_wall_forces {
            old_forces.extend(self.walls.iter().filter_map(|c| {
                let k = now(c.sphere);
                (k != u32::MAX && c.force != DVec3::ZERO)
                    .then_some(((k, c.wall, c.feature), (c.force, c.torque)))
            }));
            old_forces.sort_unstable_by_key(|e| e.0);
        }

        // The new pairs come out sorted by (i, j): a merge join finds the history in linear time.
        self.build_pairs(world);
        let mut k = 0;
        for p in &mut self.pairs {
            let key = (p.i, p.j);
            while k < old_pairs.len() && old_pairs[k].0 < key {
                k += 1;
            }
            if k < old_pairs.len() && old_pairs[k].0 == key {
                p.history = old_pairs[k].1;
            }
        }
        // Wall contacts are sorted by sphere but not always by feature within one: a search.
        self.build_walls(world);
        for c in &mut self.walls {
            let key = (c.sphere, c.wall, c.feature);
            if let Ok(k) = old_walls.binary_search_by_key(&key, |e| e.0) {
                c.history = old_walls[k].1;
            }
            if self.carry_wall_forces
                && let Ok(k) = old_forces.binary_search_by_key(&key, |e| e.0)
            {
                (c.force, c.torque) = old_forces[k].1;
            }
        }

        self.build_blocks(n);

        self.reference.clear();
        self.reference.extend_from_slice(&s.position);
        self.reference_uids.clear();
        self.reference_uids.extend_from_slice(&s.uid);
        self.wall_reference = world
            .walls
            .iter()
            .map(|w| (w.displacement, w.angle))
            .collect();
        self.stale = false;
    }

    /// The blocks of the pair-force stage, their remote slots, and per sphere the slots that
    /// load it (CSR, in pair order: the sums are deterministic).
    fn build_blocks(&mut self, n: usize) {
        let blocks = n.div_ceil(BLOCK_SPHERES);
        let block_of = |i: u32| i as usize / BLOCK_SPHERES;
        let remote = |p: &PairContact| block_of(p.j) != block_of(p.i);
        let prefix_sum = |v: &mut Vec<u32>| {
            for k in 1..v.len() {
                v[k] += v[k - 1];
            }
        };
        for v in [&mut self.block_pairs, &mut self.block_remotes] {
            v.clear();
            v.reserve_exact(blocks + 1);
            v.resize(blocks + 1, 0);
        }
        self.remote_offsets.clear();
        self.remote_offsets.reserve_exact(n + 1);
        self.remote_offsets.resize(n + 1, 0);
        for p in &self.pairs {
            let b = block_of(p.i);
            self.block_pairs[b + 1] += 1;
            if remote(p) {
                self.block_remotes[b + 1] += 1;
                self.remote_offsets[p.j as usize + 1] += 1;
            }
        }
        prefix_sum(&mut self.block_pairs);
        prefix_sum(&mut self.block_remotes);
        prefix_sum(&mut self.remote_offsets);
        let slots = self.block_remotes[blocks] as usize;
        self.remote_index.clear();
        self.remote_index.reserve_exact(slots);
        self.remote_index.resize(slots, 0);
        let mut fill = self.remote_offsets.clone();
        for (slot, p) in self.pairs.iter().filter(|p| remote(p)).enumerate() {
            let f = &mut fill[p.j as usize];
            self.remote_index[*f as usize] = slot as u32;
            *f += 1;
        }
        self.remote_loads.clear();
        self.remote_loads.reserve_exact(slots);
        self.remote_loads.resize(slots, SphereLoad::default());
        self.loads.clear();
        self.loads.reserve_exact(n);
        self.loads.resize(n, SphereLoad::default());
    }

    fn build_pairs(&mut self, world: &World) {
        let s = &world.spheres;
        let n = s.len();
        self.pairs.clear();
        if n < 2 {
            return;
        }
        let max_r = s.radius.iter().copied().fold(0.0, f64::max);
        let (lo, hi) = s.position.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let mut cell = 2.0 * max_r + self.skin;
        let extent = (hi - lo).max(DVec3::splat(cell));
        // Bound the grid's memory: at most ~8 cells per sphere plus a floor.
        let max_cells = (8 * n).max(1 << 16) as f64;
        // Grow the cells until the grid fits. Any finite extent fits within MAX_CELL_GROWTHS
        // (1.25^4000 > 10^387 exceeds every ratio of finite doubles); an infinite or NaN extent
        // never does, and then one cell holds every sphere: slow, but it ends (the stepper
        // refuses such a state before building, see `health::check_finite`).
        let mut fitted = None;
        for _ in 0..MAX_CELL_GROWTHS {
            let d = (extent / cell).floor() + DVec3::ONE;
            if d.x * d.y * d.z <= max_cells {
                fitted = Some(d);
                break;
            }
            cell *= 1.25;
        }
        let dims = fitted
            .unwrap_or_else(|| {
                cell = f64::INFINITY;
                DVec3::ONE
            })
            .as_uvec3();
        let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
        let cell_index = |p: DVec3| -> (usize, usize, usize) {
            let c = ((p - lo) / cell).floor();
            (
                (c.x.max(0.0) as usize).min(nx - 1),
                (c.y.max(0.0) as usize).min(ny - 1),
                (c.z.max(0.0) as usize).min(nz - 1),
            )
        };
        let ncells = nx * ny * nz;
        self.cell_of.clear();
        self.cell_of.extend(s.position.iter().map(|p| {
            let (x, y, z) = cell_index(*p);
            (x + nx * (y + ny * z)) as u32
        }));
        // The spheres by cell (in increasing index within one), each cell's start behind.
        let cells = self.cell_of.iter().enumerate().map(|(i, &c)| (c, i as u32));
        counting_sort(ncells, cells, &mut self.cell_start, &mut self.sorted);
        // What the candidate test reads, in cell order: a row of cells is then one contiguous
        // run of memory instead of three loads at scattered indices per candidate. A transient
        // buffer of the build (not kept, so not part of the state or its memory).
        let packed: Vec<Candidate> = self
            .sorted
            .iter()
            .map(|&j| {
                let ju = j as usize;
                Candidate {
                    position: s.position[ju],
                    radius: s.radius[ju],
                    body: s.body[ju],
                    index: j,
                }
            })
            .collect();
        let skin = self.skin;
        let cell_start = &self.cell_start;
        // Each pair is tested once, from the sphere whose cell comes first: the half-shell of
        // LAMMPS' `half/bin/newton` (the sphere's own cell after it in cell order, the next cell
        // of its row, then the three cells x − 1..=x + 1 of the four rows (y + 1, z) and
        // (y − 1..=y + 1, z + 1)), half the candidate tests of the 27 cells. The 13 cells and the
        // rest of the own cell are five contiguous runs of `packed`. A candidate is kept without a
        // branch (another body, within reach): the tests are unpredictable, and mispredicting
        // them cost most of the build in a dense multisphere pile. The test is symmetric in the
        // two spheres (a sum of squares of differences, a sum of radii), so the half shell keeps
        // exactly the pairs the full one kept.
        let found: Vec<Vec<PairKey>> = (0..n)
            .into_par_iter()
            .chunks(BUILD_CHUNK)
            .map(|ks| {
                let mut out: Vec<PairKey> = Vec::with_capacity(ks.len() * 4);
                for k in ks {
                    let a = &packed[k];
                    let (pa, ra, ba) = (a.position, a.radius, a.body);
                    let c = self.cell_of[a.index as usize] as usize;
                    let (cx, cy, cz) = (c % nx, (c / nx) % ny, c / (nx * ny));
                    let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(nx - 1));
                    let row = |y: usize, z: usize| {
                        let r = nx * (y + ny * z);
                        cell_start[r + x0] as usize..cell_start[r + x1 + 1] as usize
                    };
                    let mut test = |run: std::ops::Range<usize>| {
                        let kept0 = out.len();
                        let mut kept = kept0;
                        out.resize(kept0 + run.len(), (0, 0));
                        for b in &packed[run] {
                            let reach = ra + b.radius + skin;
                            let near = (b.position - pa).length_squared() < reach * reach;
                            out[kept] = (a.index.min(b.index), a.index.max(b.index));
                            kept += usize::from(near & (b.body != ba));
                        }
                        out.truncate(kept);
                    };
                    test(k + 1..cell_start[c + 1 + usize::from(cx + 1 < nx)] as usize);
                    if cy + 1 < ny {
                        test(row(cy + 1, cz));
                    }
                    if cz + 1 < nz {
                        for y in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                            test(row(y, cz + 1));
                        }
                    }
                }
                out
            })
            .collect();
        // The pairs in (i, j) order: sorted by i, then each sphere's partners sorted (a handful
        // each). Transient buffers, like `packed`.
        let (mut start, mut partners) = (Vec::new(), Vec::new());
        counting_sort(
            n,
            found.iter().flatten().copied(),
            &mut start,
            &mut partners,
        );
        let total = partners.len();
        self.pairs.reserve_exact(total);
        for i in 0..n {
            let js = &mut partners[start[i] as usize..start[i + 1] as usize];
            js.sort_unstable();
            let mi = s.contact_mass[i];
            self.pairs.extend(js.iter().map(|&j| {
                let mj = s.contact_mass[j as usize];
                PairContact {
                    i: i as u32,
                    j,
                    effective_mass: mi * mj / (mi + mj),
                    ..Default::default()
                }
            }));
        }
    }

    fn build_walls(&mut self, world: &World) {
        let s = &world.spheres;
        let n = s.len();
        let skin = self.skin;
        // Each wall's frame once (a turning wall's costs a sine and a cosine), and a box around
        // each finite wall: a sphere further than its reach outside it is near no feature, and is
        // skipped before the exact query (the same list, for a fraction of the queries: the
        // funnel's gate and plate are far from most pellets).
        let walls: Vec<_> = world
            .walls
            .iter()
            .map(|w| (w.frame(), w.geometry.bounds()))
            .collect();
        let chunks: Vec<Vec<WallContact>> = (0..n)
            .into_par_iter()
            .chunks(BUILD_CHUNK)
            .map(|idx| {
                let mut out = Vec::new();
                let mut features = Vec::new();
                for i in idx {
                    let reach = s.radius[i] + skin;
                    for (w, (wall, (frame, bounds))) in world.walls.iter().zip(&walls).enumerate() {
                        if !wall.active {
                            continue;
                        }
                        let local = frame.to_local(s.position[i]);
                        if let Some((lo, hi)) = bounds
                            && (local.cmplt(*lo - reach).any() || local.cmpgt(*hi + reach).any())
                        {
                            continue;
                        }
                        features.clear();
                        wall.geometry.near_features(local, reach, &mut features);
                        out.extend(features.iter().map(|&f| WallContact {
                            sphere: i as u32,
                            wall: w as u32,
                            feature: f,
                            ..Default::default()
                        }));
                    }
                }
                out
            })
            .collect();
        self.walls.clear();
        for c in chunks {
            self.walls.extend(c);
        }
        self.wall_offsets.clear();
        self.wall_offsets.reserve_exact(n + 1);
        self.wall_offsets.resize(n + 1, 0);
        for c in &self.walls {
            self.wall_offsets[c.sphere as usize + 1] += 1;
        }
        for k in 0..n {
            self.wall_offsets[k + 1] += self.wall_offsets[k];
        }
    }
}

/// A counting sort of `items` (key below `keys`, value) by key: `sorted` gets the values, those
/// of one key in the order of `items`, and `start` each key's first slot (length `keys` + 1, the
/// last the number of items). Counts, their running sums (each key's end), then the items placed
/// from the last, each at its key's end less one, which leaves each key's start behind without a
/// copy of the counts.
fn counting_sort<I>(keys: usize, items: I, start: &mut Vec<u32>, sorted: &mut Vec<u32>)
where
    I: DoubleEndedIterator<Item = (u32, u32)> + Clone,
{
    start.clear();
    start.reserve_exact(keys + 1);
    start.resize(keys + 1, 0);
    let mut len = 0u32;
    for (k, _) in items.clone() {
        start[k as usize] += 1;
        len += 1;
    }
    for k in 1..keys {
        start[k] += start[k - 1];
    }
    start[keys] = len;
    sorted.clear();
    sorted.reserve_exact(len as usize);
    sorted.resize(len as usize, 0);
    for (k, v) in items.rev() {
        let at = &mut start[k as usize];
        *at -= 1;
        sorted[*at as usize] = v;
    }
}
