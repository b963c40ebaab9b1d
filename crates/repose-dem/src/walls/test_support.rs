//! Helpers for the geometry tests: a deterministic random generator and tolerant comparisons.

use glam::DVec3;

/// Knuth's MMIX linear congruential generator; the high bits give the samples.
pub struct Lcg(u64);

impl Lcg {
    pub fn new(seed: u64) -> Self {
        Lcg(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in the box [lo, hi).
    pub fn point(&mut self, lo: DVec3, hi: DVec3) -> DVec3 {
        DVec3::new(
            self.range(lo.x, hi.x),
            self.range(lo.y, hi.y),
            self.range(lo.z, hi.z),
        )
    }

    /// A random unit vector.
    pub fn direction(&mut self) -> DVec3 {
        loop {
            let v = self.point(DVec3::splat(-1.0), DVec3::splat(1.0));
            let l2 = v.length_squared();
            if l2 > 1e-4 && l2 <= 1.0 {
                return v / l2.sqrt();
            }
        }
    }
}

/// `|a - b| <= 1e-12 * scale`, with a message naming `what`.
#[track_caller]
pub fn assert_close(a: f64, b: f64, scale: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-12 * scale,
        "{what}: {a} != {b} (difference {})",
        a - b
    );
}

/// `|a - b| <= 1e-12 * scale` for vectors.
#[track_caller]
pub fn assert_close_vec(a: DVec3, b: DVec3, scale: f64, what: &str) {
    assert!(
        (a - b).length() <= 1e-12 * scale,
        "{what}: {a} != {b} (difference {})",
        (a - b).length()
    );
}

/// Indices in range and every triangle of positive area.
#[track_caller]
pub fn assert_valid_triangulation(vertices: &[DVec3], triangles: &[[u32; 3]]) {
    assert!(!triangles.is_empty(), "no triangles");
    for t in triangles {
        for &i in t {
            assert!((i as usize) < vertices.len(), "index {i} out of range");
        }
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        let scale = (b - a).length().max((c - a).length());
        assert!(
            (b - a).cross(c - a).length() > 1e-9 * scale * scale,
            "degenerate triangle {t:?}"
        );
    }
}
