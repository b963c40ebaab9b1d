//! Closest point on a triangle.

use std::cmp::Ordering;

use glam::DVec3;

/// The point of triangle `abc` closest to `p`.
///
/// Ericson, *Real-Time Collision Detection* (Morgan Kaufmann, 2005), §5.1.5 `ClosestPtPointTriangle`:
/// find the Voronoi region of `p` (three vertex regions, three edge regions, the face) from the
/// signs of dot products and barycentric sub-areas, then project onto that feature.
///
/// The triangle must not be degenerate ([`is_degenerate_triangle`]): its divisions are by the
/// squared lengths of the edges and by the squared double area.
pub fn closest_point_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denominator = 1.0 / (va + vb + vc);
    a + ab * (vb * denominator) + ac * (vc * denominator)
}

/// Whether triangle `abc` has (numerically) no area: coincident or collinear corners, or a
/// height below 1e-12 of its longest edge.
pub fn is_degenerate_triangle(a: DVec3, b: DVec3, c: DVec3) -> bool {
    // Edges scaled to their largest component, so that squares neither overflow nor underflow.
    let (ab, ac, bc) = (b - a, c - a, c - b);
    let scale = ab.abs().max(ac.abs()).max(bc.abs()).max_element();
    let (ab, ac, bc) = (ab / scale, ac / scale, bc / scale);
    let longest_squared = ab
        .length_squared()
        .max(ac.length_squared())
        .max(bc.length_squared());
    let double_area = ab.cross(ac).length();
    // Not "greater", so that coincident (0 / 0) and NaN corners count as degenerate.
    !matches!(
        double_area.partial_cmp(&(1e-12 * longest_squared)),
        Some(Ordering::Greater)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walls::test_support::*;

    /// An independent reference: the projection if it falls inside, else the best edge point.
    fn reference(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
        let n = (b - a).cross(c - a);
        let q = p - n * ((p - a).dot(n) / n.length_squared());
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(s, e)| (e - s).cross(q - s).dot(n) >= 0.0);
        if inside {
            return q;
        }
        let on_segment = |s: DVec3, e: DVec3| {
            let t = ((p - s).dot(e - s) / (e - s).length_squared()).clamp(0.0, 1.0);
            s + (e - s) * t
        };
        [on_segment(a, b), on_segment(b, c), on_segment(c, a)]
            .into_iter()
            .min_by(|x, y| (p - *x).length().total_cmp(&(p - *y).length()))
            .unwrap()
    }

    #[test]
    fn every_region_of_a_right_triangle() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        let cases = [
            (DVec3::new(0.25, 0.25, 1.0), DVec3::new(0.25, 0.25, 0.0)), // face
            (DVec3::new(-1.0, -1.0, 0.5), a),                           // vertex a
            (DVec3::new(2.0, -0.5, 0.0), b),                            // vertex b
            (DVec3::new(-0.1, 3.0, -1.0), c),                           // vertex c
            (DVec3::new(0.5, -2.0, 0.0), DVec3::new(0.5, 0.0, 0.0)),    // edge ab
            (DVec3::new(-1.0, 0.5, 2.0), DVec3::new(0.0, 0.5, 0.0)),    // edge ca
            (DVec3::new(1.0, 1.0, 0.0), DVec3::new(0.5, 0.5, 0.0)),     // edge bc
        ];
        for (p, expected) in cases {
            assert_close_vec(
                closest_point_on_triangle(p, a, b, c),
                expected,
                1.0,
                "region",
            );
        }
    }

    #[test]
    fn matches_the_reference_on_random_triangles() {
        let mut rng = Lcg::new(6);
        for _ in 0..20_000 {
            let [a, b, c] = [(); 3].map(|_| rng.point(DVec3::splat(-1.0), DVec3::splat(1.0)));
            if is_degenerate_triangle(a, b, c) {
                continue;
            }
            let p = rng.point(DVec3::splat(-2.0), DVec3::splat(2.0));
            let got = closest_point_on_triangle(p, a, b, c);
            let want = reference(p, a, b, c);
            // Same distance; the point itself is unique, up to the conditioning of slivers.
            assert_close((p - got).length(), (p - want).length(), 4.0, "distance");
            assert!((got - want).length() < 1e-7, "{p}: {got} vs {want}");
        }
    }

    #[test]
    fn degenerate_triangles_are_recognised() {
        let (a, b) = (DVec3::ZERO, DVec3::X);
        assert!(is_degenerate_triangle(a, a, b));
        assert!(is_degenerate_triangle(a, b, DVec3::new(3.0, 0.0, 0.0)));
        assert!(is_degenerate_triangle(a, b, DVec3::new(0.5, 1e-13, 0.0)));
        assert!(is_degenerate_triangle(a, b, DVec3::splat(f64::NAN)));
        assert!(!is_degenerate_triangle(a, b, DVec3::new(0.5, 1e-9, 0.0)));
        for scale in [1e-200, 1e200] {
            let (a, b, c) = (DVec3::ZERO, DVec3::X * scale, DVec3::Y * scale);
            assert!(!is_degenerate_triangle(a, b, c));
            assert!(is_degenerate_triangle(a, b, b * 2.0));
        }
    }
}
