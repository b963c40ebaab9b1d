//! An infinite, one-sided plane.

use glam::DVec3;

use super::validate::{finite_point, unit_direction};
use super::{GeometryError, WallTouch};

/// An infinite plane through `point` with unit `normal`. One-sided: particles live on the side the
/// normal points to, and the half-space behind is solid, so a sphere whose centre went below is
/// still pushed out along the normal.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    /// A point of the plane [m].
    point: DVec3,
    /// Unit normal, pointing to the particles' side [-].
    normal: DVec3,
}

impl Plane {
    /// The plane through `point` [m] with normal `normal` (any non-zero length; it is normalised).
    pub fn new(point: DVec3, normal: DVec3) -> Result<Self, GeometryError> {
        Ok(Plane {
            point: finite_point(point, "plane point")?,
            normal: unit_direction(normal, "plane normal")?,
        })
    }

    /// A point of the plane [m].
    pub fn point(&self) -> DVec3 {
        self.point
    }

    /// Unit normal, pointing to the particles' side [-].
    pub fn normal(&self) -> DVec3 {
        self.normal
    }

    /// Distance of `position` from the plane, negative behind it [m].
    pub fn signed_distance(&self, position: DVec3) -> f64 {
        (position - self.point).dot(self.normal)
    }

    /// Whether a sphere at `centre` with radius `reach` [m] can touch the plane (exact).
    pub fn may_touch(&self, centre: DVec3, reach: f64) -> bool {
        self.signed_distance(centre) <= reach
    }

    /// The contact of a sphere (`centre` [m], `radius` [m]) with the plane: overlap
    /// `radius − signed distance`, normal the plane's.
    #[inline(always)]
    pub fn touch(&self, centre: DVec3, radius: f64) -> Option<WallTouch> {
        let distance = self.signed_distance(centre);
        let overlap = radius - distance;
        (overlap > 0.0).then(|| WallTouch {
            point: centre - self.normal * distance,
            normal: self.normal,
            overlap,
        })
    }

    /// A square of half-width `extent` [m] centred on the plane's point, its triangles
    /// counter-clockwise seen from the particles' side.
    pub fn triangulate(&self, extent: f64) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let (u, v) = self.normal.any_orthonormal_pair();
        let (u, v) = (u * extent, v * extent);
        let p = self.point;
        (
            vec![p - u - v, p + u - v, p + u + v, p - u + v],
            vec![[0, 1, 2], [0, 2, 3]],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walls::test_support::*;

    fn tilted() -> Plane {
        Plane::new(DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.0, 3.0, 4.0)).unwrap()
    }

    #[test]
    fn sphere_above_touches_along_the_normal() {
        let plane = Plane::new(DVec3::ZERO, DVec3::new(0.0, 0.0, 2.0)).unwrap();
        let t = plane.touch(DVec3::new(0.3, -0.2, 0.004), 0.005).unwrap();
        assert_close(t.overlap, 0.001, 0.005, "overlap");
        assert_close_vec(t.normal, DVec3::Z, 1.0, "normal");
        assert_close_vec(t.point, DVec3::new(0.3, -0.2, 0.0), 1.0, "point");
    }

    #[test]
    fn tilted_plane_hand_computed() {
        // Normal (0, 0.6, 0.8); centre 0.5 along it and 7 across it from the point.
        let plane = tilted();
        let n = DVec3::new(0.0, 0.6, 0.8);
        let across = DVec3::new(7.0, 0.0, 0.0);
        let centre = DVec3::new(1.0, 2.0, 3.0) + across + n * 0.5;
        let t = plane.touch(centre, 0.75).unwrap();
        assert_close(t.overlap, 0.25, 1.0, "overlap");
        assert_close_vec(t.normal, n, 1.0, "normal");
        assert_close_vec(t.point, DVec3::new(8.0, 2.0, 3.0), 10.0, "point");
    }

    #[test]
    fn sphere_below_is_pushed_out() {
        let plane = Plane::new(DVec3::ZERO, DVec3::Z).unwrap();
        let t = plane.touch(DVec3::new(0.0, 0.0, -0.002), 0.005).unwrap();
        assert_close(t.overlap, 0.007, 0.005, "overlap");
        assert_eq!(t.normal, DVec3::Z);
        assert!(plane.may_touch(DVec3::new(0.0, 0.0, -100.0), 0.001));
    }

    #[test]
    fn apart_is_none() {
        let plane = tilted();
        let centre = DVec3::new(1.0, 2.0, 3.0) + DVec3::new(0.0, 0.6, 0.8) * 0.75;
        assert!(plane.touch(centre, 0.7499).is_none());
        assert!(plane.touch(centre, 0.5).is_none());
    }

    #[test]
    fn may_touch_is_conservative() {
        let plane = tilted();
        let mut rng = Lcg::new(1);
        for _ in 0..10_000 {
            let c = rng.point(DVec3::splat(-3.0), DVec3::splat(6.0));
            let r = rng.range(0.01, 2.0);
            if plane.touch(c, r).is_some() {
                assert!(plane.may_touch(c, r), "{c} {r}");
            }
        }
    }

    #[test]
    fn triangulation_lies_on_the_plane_and_faces_the_particles() {
        let plane = tilted();
        let (v, t) = plane.triangulate(2.0);
        assert_valid_triangulation(&v, &t);
        for p in &v {
            assert_close(plane.signed_distance(*p), 0.0, 10.0, "vertex on plane");
        }
        for tri in &t {
            let [a, b, c] = tri.map(|k| v[k as usize]);
            assert!((b - a).cross(c - a).dot(plane.normal()) > 0.0);
        }
    }

    #[test]
    fn zero_normal_is_refused() {
        assert_eq!(
            Plane::new(DVec3::ZERO, DVec3::ZERO),
            Err(GeometryError::ZeroDirection {
                what: "plane normal"
            })
        );
    }
}
