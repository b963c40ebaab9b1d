//! A flat circular plate of zero thickness, touched on both faces and at its rim.

use glam::DVec3;

use super::validate::{finite_point, positive, unit_direction};
use super::{GeometryError, WallTouch};

/// A disk of radius `radius` centred on `centre`, perpendicular to unit `normal`. Two-sided: a
/// sphere is pushed away from the face its centre is on; a centre that projects outside the disk
/// touches the rim circle.
#[derive(Clone, Debug, PartialEq)]
pub struct Disk {
    /// Centre of the disk [m].
    centre: DVec3,
    /// Unit normal of the disk's plane [-].
    normal: DVec3,
    /// Radius [m].
    radius: f64,
}

impl Disk {
    /// The disk of radius `radius` [m] around `centre` [m], perpendicular to `normal` (any non-zero
    /// length).
    pub fn new(centre: DVec3, normal: DVec3, radius: f64) -> Result<Self, GeometryError> {
        Ok(Disk {
            centre: finite_point(centre, "disk centre")?,
            normal: unit_direction(normal, "disk normal")?,
            radius: positive(radius, "disk radius")?,
        })
    }

    /// Centre of the disk [m].
    pub fn centre(&self) -> DVec3 {
        self.centre
    }

    /// Unit normal of the disk's plane [-].
    pub fn normal(&self) -> DVec3 {
        self.normal
    }

    /// Radius [m].
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Closest point of the disk to `position`, the unit normal from it towards `position`, and the
    /// distance between them [m].
    fn closest(&self, position: DVec3) -> (DVec3, DVec3, f64) {
        let d = position - self.centre;
        let height = d.dot(self.normal);
        let in_plane = d - self.normal * height;
        let rho = in_plane.length();
        if rho <= self.radius {
            // Over a face. A centre in the plane itself counts as over the front face.
            let normal = if height >= 0.0 {
                self.normal
            } else {
                -self.normal
            };
            (self.centre + in_plane, normal, height.abs())
        } else {
            // Outside the rim: the closest point is on the rim circle, in the plane through the
            // axis and the centre; work in that plane's (radial, height) coordinates.
            let radial = in_plane / rho;
            let (dr, dh) = (rho - self.radius, height);
            let distance = dr.hypot(dh);
            let normal = (radial * dr + self.normal * dh) / distance;
            (self.centre + radial * self.radius, normal, distance)
        }
    }

    /// A box around the disk (lower and upper corners) [m].
    pub fn bounds(&self) -> (DVec3, DVec3) {
        super::circle_bounds(self.centre, self.normal, self.radius)
    }

    /// Whether a sphere at `centre` with radius `reach` [m] can touch the disk (exact).
    pub fn may_touch(&self, centre: DVec3, reach: f64) -> bool {
        self.closest(centre).2 <= reach
    }

    /// The contact of a sphere (`centre` [m], `radius` [m]) with the disk, if they overlap.
    #[inline(always)]
    pub fn touch(&self, centre: DVec3, radius: f64) -> Option<WallTouch> {
        // The distance is never below the height over the plane (it is |height| over a face and
        // its hypot with the radial offset beyond the rim): a sphere that far is refused before
        // the square root, with the same answer.
        if (centre - self.centre).dot(self.normal).abs() >= radius {
            return None;
        }
        let (point, normal, distance) = self.closest(centre);
        let overlap = radius - distance;
        (overlap > 0.0).then_some(WallTouch {
            point,
            normal,
            overlap,
        })
    }

    /// A fan of `resolution` (at least 3) triangles, counter-clockwise seen from the normal's side;
    /// vertex 0 is the centre.
    pub fn triangulate(&self, resolution: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let n = resolution.max(3);
        let u = self.normal.any_orthonormal_vector();
        let v = self.normal.cross(u);
        let mut vertices = Vec::with_capacity(n + 1);
        vertices.push(self.centre);
        for i in 0..n {
            let angle = std::f64::consts::TAU * i as f64 / n as f64;
            let (sin, cos) = angle.sin_cos();
            vertices.push(self.centre + (u * cos + v * sin) * self.radius);
        }
        let triangles = (0..n as u32)
            .map(|i| [0, 1 + i, 1 + (i + 1) % n as u32])
            .collect();
        (vertices, triangles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walls::test_support::*;

    /// Radius 0.1 m, centred on (1, 2, 3), facing +z.
    fn disk() -> Disk {
        Disk::new(DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.0, 0.0, 5.0), 0.1).unwrap()
    }

    /// The early refusal by the height over the plane changes no answer: the contact is that of
    /// `closest`, bit for bit, over the faces, beyond the rim and in the plane.
    #[test]
    fn touch_is_closest_bit_for_bit() {
        let d = Disk::new(DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.3, -0.5, 0.8), 0.1).unwrap();
        let mut rng = Lcg::new(8);
        for _ in 0..20_000 {
            let p = rng.point(DVec3::new(0.8, 1.8, 2.8), DVec3::new(1.2, 2.2, 3.2));
            let r = rng.range(0.001, 0.05);
            let (point, normal, distance) = d.closest(p);
            let expected = (r - distance > 0.0).then_some(WallTouch {
                point,
                normal,
                overlap: r - distance,
            });
            assert_eq!(d.touch(p, r), expected, "{p} {r}");
        }
    }

    #[test]
    fn sphere_over_either_face_is_pushed_away_from_it() {
        let d = disk();
        let above = d.touch(DVec3::new(1.05, 2.0, 3.004), 0.005).unwrap();
        assert_close(above.overlap, 0.001, 0.005, "overlap above");
        assert_close_vec(above.normal, DVec3::Z, 1.0, "normal above");
        assert_close_vec(above.point, DVec3::new(1.05, 2.0, 3.0), 1.0, "point above");

        let below = d.touch(DVec3::new(1.0, 2.06, 2.997), 0.005).unwrap();
        assert_close(below.overlap, 0.002, 0.005, "overlap below");
        assert_close_vec(below.normal, -DVec3::Z, 1.0, "normal below");
        assert_close_vec(below.point, DVec3::new(1.0, 2.06, 3.0), 1.0, "point below");
    }

    #[test]
    fn sphere_beside_the_rim_touches_the_rim_circle() {
        let d = disk();
        // In the plane, 0.004 beyond the rim along -y.
        let t = d.touch(DVec3::new(1.0, 2.0 - 0.104, 3.0), 0.005).unwrap();
        assert_close(t.overlap, 0.001, 0.005, "overlap in plane");
        assert_close_vec(t.normal, -DVec3::Y, 1.0, "normal in plane");
        assert_close_vec(t.point, DVec3::new(1.0, 1.9, 3.0), 1.0, "point in plane");

        // Diagonally below the rim along +x: offset (0.003, 0, -0.004) from the rim point.
        let t = d.touch(DVec3::new(1.103, 2.0, 2.996), 0.006).unwrap();
        assert_close(t.overlap, 0.001, 0.006, "overlap diagonal");
        assert_close_vec(t.normal, DVec3::new(0.6, 0.0, -0.8), 1.0, "normal diagonal");
        assert_close_vec(t.point, DVec3::new(1.1, 2.0, 3.0), 1.0, "point diagonal");
    }

    #[test]
    fn apart_is_none() {
        let d = disk();
        assert!(d.touch(DVec3::new(1.0, 2.0, 3.006), 0.005).is_none());
        assert!(d.touch(DVec3::new(1.103, 2.0, 2.996), 0.00499).is_none());
        assert!(d.touch(DVec3::new(1.2, 2.0, 3.0), 0.05).is_none());
    }

    #[test]
    fn may_touch_is_conservative() {
        let d = disk();
        let mut rng = Lcg::new(2);
        let mut touching = 0;
        for _ in 0..20_000 {
            let c = rng.point(DVec3::new(0.8, 1.8, 2.9), DVec3::new(1.2, 2.2, 3.1));
            let r = rng.range(0.001, 0.1);
            if d.touch(c, r).is_some() {
                touching += 1;
                assert!(d.may_touch(c, r), "{c} {r}");
            }
        }
        assert!(touching > 1000);
    }

    #[test]
    fn triangulation_lies_on_the_disk() {
        let d = disk();
        let (v, t) = d.triangulate(24);
        assert_eq!((v.len(), t.len()), (25, 24));
        assert_valid_triangulation(&v, &t);
        for p in &v {
            assert_close(d.closest(*p).2, 0.0, 1.0, "vertex on disk");
        }
        for tri in &t {
            let [a, b, c] = tri.map(|k| v[k as usize]);
            assert!((b - a).cross(c - a).dot(d.normal()) > 0.0);
        }
        assert_eq!(d.triangulate(0).1.len(), 3);
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(matches!(
            Disk::new(DVec3::ZERO, DVec3::Z, 0.0),
            Err(GeometryError::NotPositive { .. })
        ));
        assert!(matches!(
            Disk::new(DVec3::ZERO, DVec3::ZERO, 1.0),
            Err(GeometryError::ZeroDirection { .. })
        ));
        assert!(matches!(
            Disk::new(DVec3::splat(f64::NAN), DVec3::Z, 1.0),
            Err(GeometryError::NotFinite { .. })
        ));
    }
}
