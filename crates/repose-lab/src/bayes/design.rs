//! The first design: a seeded maximin Latin hypercube over the unit cube.
//!
//! A Latin hypercube of n points (McKay, Beckman & Conover 1979, *Technometrics* 21, 239–245)
//! puts exactly one point in each of the n equal slices of every parameter's range, so every
//! parameter is spread evenly however many others there are. Of [`CANDIDATES`] random
//! hypercubes, the one whose closest pair of points is farthest apart is kept (the maximin
//! criterion of Johnson, Moore & Ylvisaker 1990, *J. Stat. Plan. Inference* 26, 131–148;
//! Morris & Mitchell 1995). Written here (about 30 lines) rather than taken from `egobox-doe`,
//! which works in `ndarray` arrays and would bring ndarray and its linear algebra into the lab
//! crate for this alone.

use rand::RngExt;
use rand_pcg::Pcg64;

/// Random hypercubes drawn; the most spread one is kept.
pub const CANDIDATES: usize = 40;

/// `n` points in [0, 1]^`d`, a maximin Latin hypercube; the same `rng` state gives the same
/// points.
pub fn latin_hypercube(n: usize, d: usize, rng: &mut Pcg64) -> Vec<Vec<f64>> {
    latin_hypercube_until(n, d, rng, &|| false).unwrap_or_default()
}

/// [`latin_hypercube`], asking `stop` as it compares the candidates (a comparison is n² / 2
/// distances): `None` once it says yes.
pub fn latin_hypercube_until(
    n: usize,
    d: usize,
    rng: &mut Pcg64,
    stop: &dyn Fn() -> bool,
) -> Option<Vec<Vec<f64>>> {
    if n == 0 || d == 0 {
        return Some(vec![Vec::new(); n]);
    }
    let mut best: Vec<Vec<f64>> = Vec::new();
    let mut best_distance = f64::NEG_INFINITY;
    for _ in 0..CANDIDATES {
        let mut points = vec![vec![0.0; d]; n];
        for j in 0..d {
            // A random permutation of the slices (Fisher–Yates), a random place in each.
            let mut slices: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                let k = rng.random_range(0..=i);
                slices.swap(i, k);
            }
            for (i, p) in points.iter_mut().enumerate() {
                p[j] = (slices[i] as f64 + rng.random::<f64>()) / n as f64;
            }
        }
        let distance = closest_pair_until(&points, stop)?;
        if distance > best_distance {
            best_distance = distance;
            best = points;
        }
    }
    Some(best)
}

/// `n` more points in [0, 1]^`d` for a design that already has `existing`: greedily, of a
/// maximin Latin hypercube of 10 n candidates, the one whose squared distance to every point so
/// far (the existing and those chosen) times `weight` is largest: the maximin augmentation of a
/// design (Johnson, Moore & Ylvisaker 1990), weighted (the caller's weight is the estimated
/// chance that a run there gives a response, so the new points leave the region where runs
/// failed). Used when failed runs left too few responses for a surrogate.
pub fn augment(
    existing: &[Vec<f64>],
    n: usize,
    d: usize,
    rng: &mut Pcg64,
    weight: impl Fn(&[f64]) -> f64,
) -> Vec<Vec<f64>> {
    let mut candidates = latin_hypercube(10 * n, d, rng);
    let mut all: Vec<Vec<f64>> = existing.to_vec();
    let mut chosen = Vec::with_capacity(n);
    for _ in 0..n.min(candidates.len()) {
        let score = |c: &Vec<f64>| {
            let distance = all
                .iter()
                .map(|a| a.iter().zip(c).map(|(x, y)| (x - y) * (x - y)).sum::<f64>())
                .fold(f64::INFINITY, f64::min);
            distance.min(f64::MAX) * weight(c)
        };
        let best = (0..candidates.len())
            .max_by(|&i, &j| score(&candidates[i]).total_cmp(&score(&candidates[j])))
            .expect("candidates left");
        let c = candidates.swap_remove(best);
        all.push(c.clone());
        chosen.push(c);
    }
    chosen
}

/// The smallest squared distance between two of `points` (infinite for fewer than two).
pub fn closest_pair(points: &[Vec<f64>]) -> f64 {
    closest_pair_until(points, &|| false).unwrap_or(f64::INFINITY)
}

/// [`closest_pair`], asking `stop` before each point's row of distances: `None` once it says
/// yes.
fn closest_pair_until(points: &[Vec<f64>], stop: &dyn Fn() -> bool) -> Option<f64> {
    let mut min = f64::INFINITY;
    for (i, a) in points.iter().enumerate() {
        if stop() {
            return None;
        }
        for b in &points[i + 1..] {
            let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
            min = min.min(d);
        }
    }
    Some(min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn one_point_in_every_slice_of_every_parameter() {
        let mut rng = Pcg64::seed_from_u64(7);
        let points = latin_hypercube(10, 3, &mut rng);
        assert_eq!(points.len(), 10);
        for j in 0..3 {
            let mut slices: Vec<usize> = points.iter().map(|p| (p[j] * 10.0) as usize).collect();
            slices.sort();
            assert_eq!(slices, (0..10).collect::<Vec<_>>());
        }
        let mut again = Pcg64::seed_from_u64(7);
        assert_eq!(latin_hypercube(10, 3, &mut again), points);
    }

    #[test]
    fn maximin_spreads_better_than_one_random_hypercube() {
        let mut rng = Pcg64::seed_from_u64(3);
        let chosen = closest_pair(&latin_hypercube(8, 2, &mut rng));
        // A single random hypercube (one candidate) is on average far less spread.
        let mut sum = 0.0;
        for s in 0..40 {
            let mut r = Pcg64::seed_from_u64(100 + s);
            let mut points = vec![vec![0.0; 2]; 8];
            for j in 0..2 {
                let mut slices: Vec<usize> = (0..8).collect();
                for i in (1..8).rev() {
                    let k = r.random_range(0..=i);
                    slices.swap(i, k);
                }
                for (i, p) in points.iter_mut().enumerate() {
                    p[j] = (slices[i] as f64 + r.random::<f64>()) / 8.0;
                }
            }
            sum += closest_pair(&points);
        }
        assert!(chosen > sum / 40.0, "{chosen} vs {}", sum / 40.0);
    }

    #[test]
    fn augmentation_fills_the_gap_and_follows_the_weight() {
        // Existing points all in the left half: the first new point is in the right half, and
        // the new points are farther from each other and from the old than a tenth of the cube.
        let existing: Vec<Vec<f64>> = (0..5)
            .map(|i| vec![0.1 * f64::from(i), 0.2 * f64::from(i)])
            .collect();
        let mut rng = Pcg64::seed_from_u64(5);
        let more = augment(&existing, 3, 2, &mut rng, |_| 1.0);
        assert_eq!(more.len(), 3);
        assert!(more[0][0] > 0.5, "{more:?}");
        let mut all = existing.clone();
        all.extend(more.iter().cloned());
        assert!(closest_pair(&all) > 0.01, "{all:?}");
        // A weight of zero on the right half keeps every new point in the left.
        let mut rng = Pcg64::seed_from_u64(5);
        let left = augment(&existing, 3, 2, &mut rng, |u| {
            if u[0] > 0.5 { 0.0 } else { 1.0 }
        });
        assert!(left.iter().all(|u| u[0] <= 0.5), "{left:?}");
    }
}
