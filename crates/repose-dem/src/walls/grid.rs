//! A uniform grid of axis-aligned boxes, for finding the triangles of a mesh near a point without
//! looking at all of them.
//!
//! Each box is listed in every cell it overlaps (compressed rows: `starts` indexes `items`). A query
//! box visits the cells it overlaps; a box met in several of them is reported only in the first
//! cell of the overlap of the two cell ranges, so each item is reported once without a scratch set.

use std::ops::ControlFlow;

use glam::DVec3;

/// Boxes (`lo`, `hi`) [m] indexed by a uniform grid.
#[derive(Clone, Debug)]
pub(super) struct BoxGrid {
    /// Lower corner of the grid and of the union of the boxes [m].
    origin: DVec3,
    /// Upper corner of the union of the boxes [m].
    upper: DVec3,
    /// Inverse cell edge length [1/m].
    inverse_cell: f64,
    /// Cells along x, y, z.
    dims: [usize; 3],
    /// The boxes, by item id [m].
    boxes: Vec<(DVec3, DVec3)>,
    /// `items[starts[cell]..starts[cell + 1]]` are the items overlapping `cell`.
    starts: Vec<usize>,
    items: Vec<u32>,
}

impl BoxGrid {
    /// Indexes `boxes`: finite, with `lo <= hi`, at most `u32::MAX` of them. The cell edge is the
    /// mean box size, enlarged so that there are at most `8 n + 1000` cells for `n` boxes.
    pub fn new(boxes: Vec<(DVec3, DVec3)>) -> Self {
        let origin = boxes.iter().fold(DVec3::INFINITY, |m, b| m.min(b.0));
        let upper = boxes.iter().fold(DVec3::NEG_INFINITY, |m, b| m.max(b.1));
        let extent = (upper - origin).max(DVec3::ZERO);
        let mean_size = boxes
            .iter()
            .map(|(lo, hi)| (*hi - *lo).max_element())
            .sum::<f64>()
            / boxes.len() as f64;
        let mut cell = if mean_size > 0.0 {
            mean_size
        } else {
            extent.max_element().max(1.0)
        };
        let limit = 8.0 * boxes.len() as f64 + 1000.0;
        let count = |cell: f64| (extent / cell).ceil().max(DVec3::ONE);
        loop {
            let n = count(cell);
            let cells = n.x * n.y * n.z;
            if cells <= limit {
                break;
            }
            cell *= (cells / limit).cbrt() * 1.01;
        }
        let n = count(cell);
        let mut grid = BoxGrid {
            origin,
            upper,
            inverse_cell: 1.0 / cell,
            dims: [n.x as usize, n.y as usize, n.z as usize],
            boxes,
            starts: Vec::new(),
            items: Vec::new(),
        };
        grid.fill();
        grid
    }

    /// Lists every box in the cells it overlaps.
    fn fill(&mut self) {
        let [nx, ny, nz] = self.dims;
        let mut counts = vec![0usize; nx * ny * nz + 1];
        for (lo, hi) in &self.boxes {
            self.for_cells(*lo, *hi, |cell| counts[cell] += 1);
        }
        // Exclusive prefix sums: counts[cell] becomes the start of that cell's row.
        let mut total = 0;
        for c in counts.iter_mut() {
            let n = *c;
            *c = total;
            total += n;
        }
        let mut next = counts.clone();
        let mut items = vec![0u32; total];
        for (id, (lo, hi)) in self.boxes.iter().enumerate() {
            self.for_cells(*lo, *hi, |cell| {
                items[next[cell]] = id as u32;
                next[cell] += 1;
            });
        }
        self.starts = counts;
        self.items = items;
    }

    /// The cell coordinates containing `p`, clamped into the grid.
    fn cell_of(&self, p: DVec3) -> [usize; 3] {
        let f = ((p - self.origin) * self.inverse_cell).floor();
        let clamp = |x: f64, n: usize| x.max(0.0).min((n - 1) as f64) as usize;
        [
            clamp(f.x, self.dims[0]),
            clamp(f.y, self.dims[1]),
            clamp(f.z, self.dims[2]),
        ]
    }

    fn index(&self, [i, j, k]: [usize; 3]) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    fn for_cells(&self, lo: DVec3, hi: DVec3, mut f: impl FnMut(usize)) {
        let (a, b) = (self.cell_of(lo), self.cell_of(hi));
        for k in a[2]..=b[2] {
            for j in a[1]..=b[1] {
                for i in a[0]..=b[0] {
                    f(self.index([i, j, k]));
                }
            }
        }
    }

    /// Calls `visit` once for every box that overlaps the box `lo..=hi` [m], in cell order, until it
    /// breaks.
    pub fn visit(
        &self,
        lo: DVec3,
        hi: DVec3,
        mut visit: impl FnMut(u32) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        // Also refuses NaN corners.
        let overlaps_grid = lo.cmple(self.upper).all() && hi.cmpge(self.origin).all();
        if !overlaps_grid {
            return ControlFlow::Continue(());
        }
        let (a, b) = (self.cell_of(lo), self.cell_of(hi));
        for k in a[2]..=b[2] {
            for j in a[1]..=b[1] {
                for i in a[0]..=b[0] {
                    let cell = self.index([i, j, k]);
                    for &id in &self.items[self.starts[cell]..self.starts[cell + 1]] {
                        let (box_lo, box_hi) = self.boxes[id as usize];
                        if !(box_lo.cmple(hi).all() && box_hi.cmpge(lo).all()) {
                            continue;
                        }
                        // Report only in the first cell shared by the box and the query.
                        let first = self.cell_of(box_lo);
                        if [i, j, k] == [first[0].max(a[0]), first[1].max(a[1]), first[2].max(a[2])]
                        {
                            visit(id)?;
                        }
                    }
                }
            }
        }
        ControlFlow::Continue(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walls::test_support::*;

    fn random_boxes(rng: &mut Lcg, n: usize) -> Vec<(DVec3, DVec3)> {
        (0..n)
            .map(|i| {
                let lo = rng.point(DVec3::splat(-1.0), DVec3::splat(1.0));
                // Mostly small boxes, some large, some flat.
                let size = if i % 50 == 0 { 1.5 } else { 0.05 };
                let mut d = rng.point(DVec3::ZERO, DVec3::splat(size));
                if i % 7 == 0 {
                    d.z = 0.0;
                }
                (lo, lo + d)
            })
            .collect()
    }

    #[test]
    fn visits_exactly_the_overlapping_boxes_once() {
        let mut rng = Lcg::new(7);
        let boxes = random_boxes(&mut rng, 3000);
        let grid = BoxGrid::new(boxes.clone());
        for _ in 0..500 {
            let c = rng.point(DVec3::splat(-1.5), DVec3::splat(2.5));
            let r = rng.range(0.0, 0.3);
            let (lo, hi) = (c - r, c + r);
            let mut got = Vec::new();
            let _ = grid.visit(lo, hi, |id| {
                got.push(id);
                ControlFlow::Continue(())
            });
            let n = got.len();
            got.sort_unstable();
            got.dedup();
            assert_eq!(got.len(), n, "an item was visited twice");
            let want: Vec<u32> = (0..boxes.len() as u32)
                .filter(|&i| {
                    let (a, b) = boxes[i as usize];
                    a.cmple(hi).all() && b.cmpge(lo).all()
                })
                .collect();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn cell_count_is_bounded_and_flat_sets_work() {
        // One huge box among tiny ones must not make the grid explode.
        let mut boxes = vec![(DVec3::splat(-100.0), DVec3::splat(100.0))];
        boxes.extend((0..100).map(|i| {
            let lo = DVec3::new(i as f64 * 1e-3, 0.0, 0.0);
            (lo, lo + DVec3::new(1e-3, 1e-3, 0.0))
        }));
        let grid = BoxGrid::new(boxes);
        assert!(grid.starts.len() <= 8 * 101 + 1001);
        let mut n = 0;
        let _ = grid.visit(DVec3::splat(-1e-4), DVec3::splat(1e-4), |_| {
            n += 1;
            ControlFlow::Continue(())
        });
        assert_eq!(n, 2);
        let nan = DVec3::splat(f64::NAN);
        let _ = grid.visit(nan, nan, |_| panic!("NaN query matched"));
    }

    #[test]
    fn visiting_stops_when_asked() {
        let mut rng = Lcg::new(8);
        let grid = BoxGrid::new(random_boxes(&mut rng, 200));
        let mut n = 0;
        let flow = grid.visit(DVec3::splat(-2.0), DVec3::splat(2.0), |_| {
            n += 1;
            ControlFlow::Break(())
        });
        assert_eq!((flow, n), (ControlFlow::Break(()), 1));
    }
}
