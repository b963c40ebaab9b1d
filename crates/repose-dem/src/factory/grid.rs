//! A cell grid of spheres local to an insertion region, for the overlap test of candidate bodies.
//!
//! Spheres are kept in per-cell linked lists so that a placed body is added in O(1). With the
//! cell edge at least the largest sum of two radii that can meet (candidate plus stored), every
//! sphere a candidate can overlap lies in the 27 cells around the candidate's centre.

use glam::DVec3;

/// Most cells of one grid; the cell edge grows past this (8 MiB of list heads).
const MAX_CELLS: usize = 1 << 21;

/// End of a cell's list.
const NONE: u32 = u32::MAX;

/// Spheres binned in a box-shaped grid; reused between insertions to avoid reallocating.
#[derive(Clone, Debug, Default)]
pub(crate) struct SphereGrid {
    /// Lower corner of the grid [m].
    origin: DVec3,
    /// 1 / cell edge [1/m].
    inverse_cell: f64,
    /// Cells along x, y, z.
    dims: [usize; 3],
    /// First sphere of each cell, or `NONE`.
    head: Vec<u32>,
    /// Next sphere in the same cell, or `NONE`.
    next: Vec<u32>,
    /// Centres [m].
    centre: Vec<DVec3>,
    /// Radii [m].
    radius: Vec<f64>,
}

impl SphereGrid {
    /// Empties the grid and lays it over the box `lo..hi` [m] with cells of edge at least
    /// `cell` [m] (grown if the box would need more than `MAX_CELLS` cells).
    pub(crate) fn reset(&mut self, lo: DVec3, hi: DVec3, cell: f64) {
        let extent = (hi - lo).max(DVec3::ZERO);
        let mut cell = cell;
        let dims = loop {
            let d = (extent / cell).floor() + DVec3::ONE;
            if d.x * d.y * d.z <= MAX_CELLS as f64 {
                break [d.x as usize, d.y as usize, d.z as usize];
            }
            cell *= 1.25;
        };
        self.origin = lo;
        self.inverse_cell = 1.0 / cell;
        self.dims = dims;
        self.head.clear();
        self.head.resize(dims[0] * dims[1] * dims[2], NONE);
        self.next.clear();
        self.centre.clear();
        self.radius.clear();
    }

    /// Number of spheres stored.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.centre.len()
    }

    /// Cell coordinates of `p`, clamped to the grid.
    #[inline]
    fn cell_of(&self, p: DVec3) -> [usize; 3] {
        let c = ((p - self.origin) * self.inverse_cell).floor();
        let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n - 1);
        [
            clamp(c.x, self.dims[0]),
            clamp(c.y, self.dims[1]),
            clamp(c.z, self.dims[2]),
        ]
    }

    /// Adds a sphere of `centre` [m] and `radius` [m].
    pub(crate) fn insert(&mut self, centre: DVec3, radius: f64) {
        let [x, y, z] = self.cell_of(centre);
        let cell = x + self.dims[0] * (y + self.dims[1] * z);
        let k = self.centre.len() as u32;
        self.centre.push(centre);
        self.radius.push(radius);
        self.next.push(self.head[cell]);
        self.head[cell] = k;
    }

    /// Whether a sphere of `centre` [m] and `radius` [m] overlaps a stored sphere
    /// (centre distance below the sum of the radii; touching is not overlapping).
    pub(crate) fn overlaps(&self, centre: DVec3, radius: f64) -> bool {
        if self.centre.is_empty() {
            return false;
        }
        let [cx, cy, cz] = self.cell_of(centre);
        let [nx, ny, nz] = self.dims;
        for z in cz.saturating_sub(1)..=(cz + 1).min(nz - 1) {
            for y in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                for x in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                    let mut k = self.head[x + nx * (y + ny * z)];
                    while k != NONE {
                        let j = k as usize;
                        let reach = radius + self.radius[j];
                        if (self.centre[j] - centre).length_squared() < reach * reach {
                            return true;
                        }
                        k = self.next[j];
                    }
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;
    use rand_pcg::Pcg64;

    /// The grid agrees with a brute-force test on random spheres, including those stored just
    /// outside the grid's box (clamped into its border cells).
    #[test]
    fn agrees_with_brute_force() {
        let mut rng = Pcg64::new(11, 0);
        let mut point = |lo: f64, hi: f64| {
            DVec3::new(
                rng.random_range(lo..hi),
                rng.random_range(lo..hi),
                rng.random_range(lo..hi),
            )
        };
        let mut grid = SphereGrid::default();
        let max_r = 0.02;
        grid.reset(DVec3::ZERO, DVec3::ONE, 2.0 * max_r);
        let mut stored = Vec::new();
        for k in 0..3000 {
            let c = point(-0.02, 1.02);
            let r = max_r * (0.3 + 0.7 * (k % 7) as f64 / 6.0);
            grid.insert(c, r);
            stored.push((c, r));
        }
        assert_eq!(grid.len(), 3000);
        for k in 0..3000 {
            let c = point(0.0, 1.0);
            let r = max_r * (0.2 + 0.8 * (k % 5) as f64 / 4.0);
            let brute = stored
                .iter()
                .any(|&(q, rq)| (q - c).length_squared() < (r + rq) * (r + rq));
            assert_eq!(grid.overlaps(c, r), brute, "candidate {k}");
        }
    }

    #[test]
    fn huge_boxes_grow_the_cells() {
        let mut grid = SphereGrid::default();
        grid.reset(DVec3::ZERO, DVec3::splat(100.0), 1e-3);
        assert!(grid.head.len() <= MAX_CELLS);
        grid.insert(DVec3::splat(50.0), 1e-3);
        assert!(grid.overlaps(DVec3::new(50.0015, 50.0, 50.0), 1e-3));
        assert!(!grid.overlaps(DVec3::splat(50.01), 1e-3));
    }
}
