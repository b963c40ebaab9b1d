//! The lateral surface of a finite cylinder, open at both ends.

use glam::DVec3;

use super::axisymmetric::Revolution;
use super::validate::{finite_point, positive, unit_direction};
use super::{GeometryError, Side, WallTouch};

/// The lateral surface of a cylinder of radius `radius` around the axis from `base_centre` along
/// unit `axis` for `length`; the ends are open.
///
/// On the face the contact is one-sided: for [`Side::Inner`] the normal points towards the axis
/// and a sphere whose centre crossed the surface is pushed back in (likewise outwards for
/// [`Side::Outer`]). Beyond an end a sphere touches the rim circle, with the normal from the rim
/// point to the centre.
#[derive(Clone, Debug, PartialEq)]
pub struct Cylinder {
    surface: Revolution,
}

impl Cylinder {
    /// The cylinder from `base_centre` [m] along `axis` (any non-zero length) for `length` [m],
    /// of radius `radius` [m], with particles on `side`.
    pub fn new(
        base_centre: DVec3,
        axis: DVec3,
        radius: f64,
        length: f64,
        side: Side,
    ) -> Result<Self, GeometryError> {
        let base = finite_point(base_centre, "cylinder base centre")?;
        let axis = unit_direction(axis, "cylinder axis")?;
        let radius = positive(radius, "cylinder radius")?;
        let length = positive(length, "cylinder length")?;
        Ok(Cylinder {
            surface: Revolution::new(base, axis, radius, radius, length, side),
        })
    }

    /// Centre of the bottom rim circle [m].
    pub fn base_centre(&self) -> DVec3 {
        self.surface.base
    }

    /// Unit axis, from the bottom rim to the top rim [-].
    pub fn axis(&self) -> DVec3 {
        self.surface.axis
    }

    /// Radius [m].
    pub fn radius(&self) -> f64 {
        self.surface.radius_bottom
    }

    /// Length along the axis [m].
    pub fn length(&self) -> f64 {
        self.surface.length
    }

    /// The side the particles live on.
    pub fn side(&self) -> Side {
        self.surface.side
    }

    /// A box around the cylinder (lower and upper corners) [m].
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.surface.bounds()
    }

    /// Whether a sphere at `centre` with radius `reach` [m] can touch the cylinder (exact).
    pub fn may_touch(&self, centre: DVec3, reach: f64) -> bool {
        self.surface.may_touch(centre, reach)
    }

    /// The contact of a sphere (`centre` [m], `radius` [m]) with the cylinder, if they overlap.
    #[inline(always)]
    pub fn touch(&self, centre: DVec3, radius: f64) -> Option<WallTouch> {
        self.surface.touch(centre, radius)
    }

    /// `2 * resolution` triangles (at least 3 segments around), counter-clockwise seen from the
    /// particles' side.
    pub fn triangulate(&self, resolution: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        self.surface.triangulate(resolution)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walls::test_support::*;

    const R: f64 = 0.06;
    const L: f64 = 0.2;

    fn upright(side: Side) -> Cylinder {
        Cylinder::new(DVec3::ZERO, DVec3::new(0.0, 0.0, 3.0), R, L, side).unwrap()
    }

    fn check(t: Option<WallTouch>, overlap: f64, normal: DVec3, point: DVec3, what: &str) {
        let t = t.unwrap_or_else(|| panic!("{what}: no touch"));
        assert_close(t.overlap, overlap, 0.01, what);
        assert_close_vec(t.normal, normal, 1.0, what);
        assert_close_vec(t.point, point, 1.0, what);
    }

    #[test]
    fn inner_face_pushes_towards_the_axis() {
        let c = upright(Side::Inner);
        let point = DVec3::new(0.0, R, 0.1);
        check(
            c.touch(DVec3::new(0.0, 0.057, 0.1), 0.005),
            0.002,
            -DVec3::Y,
            point,
            "inside",
        );
        // A centre that crossed the wall is pushed back in, with the larger overlap.
        check(
            c.touch(DVec3::new(0.0, 0.061, 0.1), 0.005),
            0.006,
            -DVec3::Y,
            point,
            "crossed",
        );
        assert!(c.touch(DVec3::new(0.0, 0.054, 0.1), 0.005).is_none());
    }

    #[test]
    fn outer_face_pushes_away_from_the_axis() {
        let c = upright(Side::Outer);
        let point = DVec3::new(R, 0.0, 0.05);
        check(
            c.touch(DVec3::new(0.063, 0.0, 0.05), 0.005),
            0.002,
            DVec3::X,
            point,
            "outside",
        );
        check(
            c.touch(DVec3::new(0.059, 0.0, 0.05), 0.005),
            0.006,
            DVec3::X,
            point,
            "crossed",
        );
        assert!(c.touch(DVec3::new(0.066, 0.0, 0.05), 0.005).is_none());
    }

    #[test]
    fn beyond_an_end_the_rim_circle_is_touched() {
        for side in [Side::Inner, Side::Outer] {
            let c = upright(side);
            // Above the top rim, outside: offset (0.003, 0.004) in (ρ, z) from the rim point.
            let above = DVec3::new(0.063, 0.0, L + 0.004);
            let rim = DVec3::new(R, 0.0, L);
            check(
                c.touch(above, 0.006),
                0.001,
                DVec3::new(0.6, 0.0, 0.8),
                rim,
                "top",
            );
            // Below the bottom rim, inside.
            let below = DVec3::new(0.0, -0.057, -0.004);
            let rim = DVec3::new(0.0, -R, 0.0);
            let normal = DVec3::new(0.0, 0.6, -0.8);
            check(c.touch(below, 0.006), 0.001, normal, rim, "bottom");
            assert!(c.touch(below, 0.00499).is_none());
        }
    }

    #[test]
    fn tilted_cylinder_hand_computed() {
        let base = DVec3::new(1.0, 2.0, 3.0);
        let axis = DVec3::new(1.0, 1.0, 0.0).normalize();
        let c = Cylinder::new(base, DVec3::new(2.0, 2.0, 0.0), R, L, Side::Inner).unwrap();
        // (1, −1, 1) is perpendicular to the axis (1, 1, 0).
        let radial = DVec3::new(1.0, -1.0, 1.0).normalize();
        let centre = base + axis * 0.15 + radial * (R - 0.004);
        check(
            c.touch(centre, 0.005),
            0.001,
            -radial,
            base + axis * 0.15 + radial * R,
            "face",
        );
    }

    #[test]
    fn may_touch_is_conservative() {
        let mut rng = Lcg::new(3);
        for side in [Side::Inner, Side::Outer] {
            let c = upright(side);
            let mut touching = 0;
            for _ in 0..20_000 {
                let p = rng.point(DVec3::new(-0.1, -0.1, -0.05), DVec3::new(0.1, 0.1, 0.25));
                let r = rng.range(0.001, 0.03);
                if c.touch(p, r).is_some() {
                    touching += 1;
                    assert!(c.may_touch(p, r), "{p} {r}");
                }
            }
            assert!(touching > 1000);
        }
    }

    #[test]
    fn triangulation_lies_on_the_surface_and_faces_the_particles() {
        for side in [Side::Inner, Side::Outer] {
            let c = upright(side);
            let (v, t) = c.triangulate(16);
            assert_eq!((v.len(), t.len()), (32, 32));
            assert_valid_triangulation(&v, &t);
            for p in &v {
                assert_close((p.x.hypot(p.y) - R).abs(), 0.0, R, "on the surface");
                assert!(p.z == 0.0 || (p.z - L).abs() < 1e-15);
            }
            for tri in &t {
                let [a, b, d] = tri.map(|k| v[k as usize]);
                let centroid = (a + b + d) / 3.0;
                let towards_particles = c.surface.closest(centroid).1;
                assert!((b - a).cross(d - a).dot(towards_particles) > 0.0);
            }
        }
    }

    #[test]
    fn bad_input_is_refused() {
        let z = DVec3::Z;
        assert!(matches!(
            Cylinder::new(DVec3::ZERO, z, -1.0, 1.0, Side::Inner),
            Err(GeometryError::NotPositive { .. })
        ));
        assert!(matches!(
            Cylinder::new(DVec3::ZERO, z, 1.0, 0.0, Side::Inner),
            Err(GeometryError::NotPositive { .. })
        ));
        assert!(matches!(
            Cylinder::new(DVec3::ZERO, DVec3::ZERO, 1.0, 1.0, Side::Outer),
            Err(GeometryError::ZeroDirection { .. })
        ));
    }
}
