//! Spatial ordering of the particles in memory: bodies sorted along a Z-order (Morton) curve of a
//! grid of about one sphere diameter, so that particles close in space are close in the stores.
//! Contacts then read their partners' data from nearby cache lines and the per-body force sums
//! read nearby pair results — LAMMPS and LIGGGHTS do the same (`atom_modify sort`), for the same
//! reason. Particles inserted by a factory or a file arrive in no spatial order; flow mixes them.

use glam::DVec3;

/// Bits per axis of the Morton code (2²¹ cells per axis).
const BITS: u32 = 21;

/// The order that sorts `positions` along the Z-order curve of cubic cells of edge `cell` [m]:
/// `order[k]` is the index of the k-th body. Ties (bodies in one cell) keep their index order,
/// so the result depends only on the positions.
pub fn spatial_order(positions: &[DVec3], cell: f64) -> Vec<u32> {
    let lo = positions
        .iter()
        .fold(DVec3::splat(f64::INFINITY), |lo, p| lo.min(*p));
    let max = ((1u64 << BITS) - 1) as f64;
    let mut keyed: Vec<(u64, u32)> = positions
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let c = ((*p - lo) / cell)
                .floor()
                .clamp(DVec3::ZERO, DVec3::splat(max));
            (morton(c.x as u64, c.y as u64, c.z as u64), k as u32)
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, k)| k).collect()
}

/// Interleaves the low 21 bits of x, y, z (x lowest).
fn morton(x: u64, y: u64, z: u64) -> u64 {
    spread(x) | (spread(y) << 1) | (spread(z) << 2)
}

/// Spreads the low 21 bits of `v` to every third bit.
fn spread(v: u64) -> u64 {
    let mut v = v & 0x1f_ffff;
    v = (v | (v << 32)) & 0x001f_0000_0000_ffff;
    v = (v | (v << 16)) & 0x001f_0000_ff00_00ff;
    v = (v | (v << 8)) & 0x100f_00f0_0f00_f00f;
    v = (v | (v << 4)) & 0x10c3_0c30_c30c_30c3;
    v = (v | (v << 2)) & 0x1249_2492_4924_9249;
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves_bits() {
        assert_eq!(morton(1, 0, 0), 1);
        assert_eq!(morton(0, 1, 0), 2);
        assert_eq!(morton(0, 0, 1), 4);
        assert_eq!(morton(3, 0, 0), 0b1001);
        assert_eq!(morton((1 << 20) as u64, 0, 0), 1 << 60);
    }

    #[test]
    fn order_is_a_permutation_that_groups_neighbours() {
        // Points on a line, given in a scrambled order, come out sorted along it.
        let xs = [5.0, 1.0, 3.0, 0.0, 4.0, 2.0];
        let p: Vec<DVec3> = xs.iter().map(|&x| DVec3::new(x, 0.0, 0.0)).collect();
        let order = spatial_order(&p, 1.0);
        let sorted: Vec<f64> = order.iter().map(|&k| xs[k as usize]).collect();
        assert_eq!(sorted, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        // Two points in one cell keep their index order.
        let p = vec![DVec3::splat(0.2), DVec3::splat(0.1)];
        assert_eq!(spatial_order(&p, 1.0), vec![0, 1]);
    }
}
