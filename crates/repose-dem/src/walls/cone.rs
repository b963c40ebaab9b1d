//! The lateral surface of a cone frustum (or of a full cone), open at both ends: a hopper or funnel.

use glam::DVec3;

use super::axisymmetric::Revolution;
use super::validate::{finite_point, non_negative, unit_direction};
use super::{GeometryError, Side, WallTouch};

/// The lateral surface around the axis from `base_centre` along unit `axis` for `length`, whose
/// radius varies linearly from `radius_bottom` at `base_centre` to `radius_top` at
/// `base_centre + axis * length`. One radius may be 0: a full cone with its apex there. The length
/// may be 0 when the radii differ: a flat ring (an annulus) in the plane through `base_centre`
/// normal to the axis, such as a flat hopper floor around its orifice.
///
/// Side and rims as for [`super::Cylinder`]: one-sided on the face, the rim circles (and the apex,
/// a point) touched from anywhere with the normal from the rim point to the centre.
///
/// A sphere centred exactly on the axis inside a narrowing cone touches it around a whole circle;
/// like every primitive, the cone reports one contact, here at a fixed azimuth.
#[derive(Clone, Debug, PartialEq)]
pub struct Cone {
    surface: Revolution,
}

impl Cone {
    /// The frustum from `base_centre` [m] along `axis` (any non-zero length) for `length` [m],
    /// from `radius_bottom` [m] to `radius_top` [m] (both >= 0, not both 0), with particles on
    /// `side`. A funnel with a 30 mm outlet under a 105 mm inlet, 0.1 m tall:
    /// `Cone::new(outlet_centre, DVec3::Z, 0.030, 0.105, 0.1, Side::Inner)`.
    pub fn new(
        base_centre: DVec3,
        axis: DVec3,
        radius_bottom: f64,
        radius_top: f64,
        length: f64,
        side: Side,
    ) -> Result<Self, GeometryError> {
        let base = finite_point(base_centre, "cone base centre")?;
        let axis = unit_direction(axis, "cone axis")?;
        let radius_bottom = non_negative(radius_bottom, "cone bottom radius")?;
        let radius_top = non_negative(radius_top, "cone top radius")?;
        let length = non_negative(length, "cone length")?;
        if radius_bottom == 0.0 && radius_top == 0.0 {
            return Err(GeometryError::ConeWithoutRadius);
        }
        if length == 0.0 && radius_bottom == radius_top {
            return Err(GeometryError::FlatConeWithoutWidth);
        }
        Ok(Cone {
            surface: Revolution::new(base, axis, radius_bottom, radius_top, length, side),
        })
    }

    /// Centre of the bottom circle [m].
    pub fn base_centre(&self) -> DVec3 {
        self.surface.base
    }

    /// Unit axis, from the bottom circle to the top circle [-].
    pub fn axis(&self) -> DVec3 {
        self.surface.axis
    }

    /// Radius at the base centre [m].
    pub fn radius_bottom(&self) -> f64 {
        self.surface.radius_bottom
    }

    /// Radius at `base_centre + axis * length` [m].
    pub fn radius_top(&self) -> f64 {
        self.surface.radius_top
    }

    /// Length along the axis [m].
    pub fn length(&self) -> f64 {
        self.surface.length
    }

    /// The side the particles live on.
    pub fn side(&self) -> Side {
        self.surface.side
    }

    /// A box around the cone (lower and upper corners) [m].
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.surface.bounds()
    }

    /// Whether a sphere at `centre` with radius `reach` [m] can touch the cone (exact).
    pub fn may_touch(&self, centre: DVec3, reach: f64) -> bool {
        self.surface.may_touch(centre, reach)
    }

    /// The contact of a sphere (`centre` [m], `radius` [m]) with the cone, if they overlap.
    #[inline(always)]
    pub fn touch(&self, centre: DVec3, radius: f64) -> Option<WallTouch> {
        self.surface.touch(centre, radius)
    }

    /// `resolution` segments around (at least 3): two triangles per segment, one at a full cone's
    /// apex; counter-clockwise seen from the particles' side.
    pub fn triangulate(&self, resolution: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        self.surface.triangulate(resolution)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walls::test_support::*;

    /// The hopper: outlet 30 mm at z = 0, inlet 105 mm at z = 0.1 m. Generator (0.075, 0.1),
    /// slant 0.125, outward normal (0.8, −0.6) in (ρ, z).
    fn hopper() -> Cone {
        Cone::new(DVec3::ZERO, DVec3::Z, 0.03, 0.105, 0.1, Side::Inner).unwrap()
    }

    fn check(t: Option<WallTouch>, overlap: f64, normal: DVec3, point: DVec3, what: &str) {
        let t = t.unwrap_or_else(|| panic!("{what}: no touch"));
        assert_close(t.overlap, overlap, 0.01, what);
        assert_close_vec(t.normal, normal, 1.0, what);
        assert_close_vec(t.point, point, 1.0, what);
    }

    #[test]
    fn hopper_face_from_inside() {
        // Mid-generator point (0.0675, 0.05); the centre is 0.004 inside along (−0.8, 0.6).
        let c = hopper();
        let centre = DVec3::new(0.0, 0.0675 - 0.0032, 0.05 + 0.0024);
        let point = DVec3::new(0.0, 0.0675, 0.05);
        let normal = DVec3::new(0.0, -0.8, 0.6);
        check(c.touch(centre, 0.005), 0.001, normal, point, "inside");
        // Crossed 0.001 behind the wall: pushed back in.
        let crossed = DVec3::new(0.0, 0.0675 + 0.0008, 0.05 - 0.0006);
        check(c.touch(crossed, 0.005), 0.006, normal, point, "crossed");
        assert!(c.touch(centre, 0.00399).is_none());
    }

    /// A cone of length 0 is a flat ring: a hopper floor from the 15 mm orifice radius out to
    /// 50 mm. A sphere above it is pushed up, one below it down, one over the orifice touches
    /// only the inner rim; a ring without width (equal radii) is refused.
    #[test]
    fn a_cone_of_length_zero_is_a_flat_ring() {
        let ring = Cone::new(DVec3::ZERO, DVec3::Z, 0.015, 0.05, 0.0, Side::Both).unwrap();
        let above = ring.touch(DVec3::new(0.03, 0.0, 0.002), 0.003).unwrap();
        assert!((above.normal - DVec3::Z).length() < 1e-12);
        assert!((above.overlap - 0.001).abs() < 1e-12);
        assert!((above.point - DVec3::new(0.03, 0.0, 0.0)).length() < 1e-12);
        let below = ring.touch(DVec3::new(0.0, -0.03, -0.002), 0.003).unwrap();
        assert!((below.normal + DVec3::Z).length() < 1e-12);
        assert!(ring.touch(DVec3::new(0.005, 0.0, 0.0), 0.003).is_none());
        let rim = ring.touch(DVec3::new(0.013, 0.0, 0.0), 0.003).unwrap();
        assert!((rim.normal + DVec3::X).length() < 1e-12 && (rim.overlap - 0.001).abs() < 1e-12);
        assert_eq!(
            Cone::new(DVec3::ZERO, DVec3::Z, 0.02, 0.02, 0.0, Side::Both),
            Err(GeometryError::FlatConeWithoutWidth)
        );
        let (v, t) = ring.triangulate(16);
        assert_valid_triangulation(&v, &t);
    }

    /// A shell touched from both sides: a sphere just inside is pushed inwards, one just outside
    /// outwards (generator outward normal (0.8, −0.6) at mid-height, ρ = 0.0675 m, z = 0.05 m).
    #[test]
    fn shell_is_touched_from_both_sides() {
        let c = Cone::new(DVec3::ZERO, DVec3::Z, 0.03, 0.105, 0.1, Side::Both).unwrap();
        let on = DVec3::new(0.0675, 0.0, 0.05);
        let n = DVec3::new(0.8, 0.0, -0.6);
        let inside = c.touch(on - n * 0.002, 0.003).expect("inside touch");
        assert!((inside.normal + n).length() < 1e-12 && (inside.overlap - 0.001).abs() < 1e-12);
        let outside = c.touch(on + n * 0.002, 0.003).expect("outside touch");
        assert!((outside.normal - n).length() < 1e-12 && (outside.overlap - 0.001).abs() < 1e-12);
    }

    #[test]
    fn hopper_outlet_rim_from_below() {
        let c = hopper();
        // Offset (−0.003, −0.004) in (ρ, z) from the outlet rim along −x.
        let centre = DVec3::new(-0.027, 0.0, -0.004);
        let rim = DVec3::new(-0.03, 0.0, 0.0);
        check(
            c.touch(centre, 0.006),
            0.001,
            DVec3::new(0.6, 0.0, -0.8),
            rim,
            "outlet",
        );
        assert!(c.touch(centre, 0.00499).is_none());
    }

    #[test]
    fn outer_frustum_face() {
        let c = Cone::new(DVec3::ZERO, DVec3::Z, 0.03, 0.105, 0.1, Side::Outer).unwrap();
        let centre = DVec3::new(0.0675 + 0.0032, 0.0, 0.05 - 0.0024);
        let point = DVec3::new(0.0675, 0.0, 0.05);
        check(
            c.touch(centre, 0.005),
            0.001,
            DVec3::new(0.8, 0.0, -0.6),
            point,
            "outer",
        );
    }

    #[test]
    fn apex_of_an_upward_cone_from_outside() {
        // Radius 0.05 at z = 0 narrowing to the apex (0, 0, 0.1).
        let c = Cone::new(DVec3::ZERO, DVec3::Z, 0.05, 0.0, 0.1, Side::Outer).unwrap();
        let apex = DVec3::new(0.0, 0.0, 0.1);
        check(
            c.touch(DVec3::new(0.0, 0.0, 0.104), 0.005),
            0.001,
            DVec3::Z,
            apex,
            "on axis",
        );
        // (0.003, 0.004) off the apex is still in the apex's region (projection parameter 1.02).
        let centre = DVec3::new(0.003, 0.0, 0.104);
        check(
            c.touch(centre, 0.006),
            0.001,
            DVec3::new(0.6, 0.0, 0.8),
            apex,
            "off axis",
        );
    }

    #[test]
    fn apex_of_a_closed_funnel() {
        // Apex at the origin opening to radius 0.05 at z = 0.1; outward normal (2, −1)/√5.
        let c = Cone::new(DVec3::ZERO, DVec3::Z, 0.0, 0.05, 0.1, Side::Inner).unwrap();
        let s5 = 5f64.sqrt();
        let centre = DVec3::new(0.025 - 0.008 / s5, 0.0, 0.05 + 0.004 / s5);
        let normal = DVec3::new(-2.0, 0.0, 1.0) / s5;
        check(
            c.touch(centre, 0.005),
            0.001,
            normal,
            DVec3::new(0.025, 0.0, 0.05),
            "wall",
        );
        // Below the tip, outside: the apex point.
        let below = DVec3::new(0.0, 0.0, -0.004);
        check(
            c.touch(below, 0.005),
            0.001,
            -DVec3::Z,
            DVec3::ZERO,
            "below tip",
        );
        // Centred on the axis inside: one contact at a fixed azimuth, at the distance to the wall.
        let t = c.touch(DVec3::new(0.0, 0.0, 0.01), 0.005).unwrap();
        assert_close(t.overlap, 0.005 - 0.01 / s5, 0.01, "on-axis overlap");
        assert_close(t.normal.length(), 1.0, 1.0, "on-axis normal length");
        assert_close(t.normal.z, 1.0 / s5, 1.0, "on-axis normal axial part");
        assert_close(
            t.point.truncate().length(),
            t.point.z / 2.0,
            0.1,
            "on-axis point",
        );
    }

    #[test]
    fn closest_point_matches_a_brute_force_search() {
        let mut rng = Lcg::new(4);
        let cones = [
            hopper(),
            Cone::new(DVec3::ZERO, DVec3::Z, 0.05, 0.0, 0.1, Side::Outer).unwrap(),
            Cone::new(DVec3::ZERO, DVec3::Z, 0.0, 0.05, 0.1, Side::Inner).unwrap(),
        ];
        let (around, along) = (360, 200);
        for cone in &cones {
            for _ in 0..100 {
                let p = rng.point(
                    DVec3::new(-0.15, -0.15, -0.05),
                    DVec3::new(0.15, 0.15, 0.15),
                );
                let (point, normal, _) = cone.surface.closest(p);
                let found = (p - point).length();
                let mut best = f64::INFINITY;
                for j in 0..=along {
                    let z = 0.1 * j as f64 / along as f64;
                    let r =
                        cone.radius_bottom() + (cone.radius_top() - cone.radius_bottom()) * z / 0.1;
                    for i in 0..around {
                        let (s, c) = (std::f64::consts::TAU * i as f64 / around as f64).sin_cos();
                        best = best.min((p - DVec3::new(r * c, r * s, z)).length());
                    }
                }
                assert!(found <= best + 1e-14, "{p}: {found} > {best}");
                assert!(found >= best - 2e-3, "{p}: {found} << {best}");
                assert_close(normal.length(), 1.0, 1.0, "unit normal");
                if found > 1e-9 {
                    assert!(
                        normal.cross(p - point).length() <= 1e-12 * found,
                        "normal along"
                    );
                }
            }
        }
    }

    /// The contact takes `closest` apart and refuses far centres early: it must give that
    /// function's point, normal and overlap bit for bit, and no contact exactly where the distance
    /// is not below the radius (the early refusals included), on all three sides.
    #[test]
    fn touch_is_closest_bit_for_bit() {
        let mut rng = Lcg::new(6);
        for (r0, r1) in [(0.03, 0.105), (0.05, 0.0), (0.0, 0.05), (0.04, 0.04)] {
            for side in [Side::Inner, Side::Outer, Side::Both] {
                let c = Cone::new(DVec3::ZERO, DVec3::Z, r0, r1, 0.1, side).unwrap();
                for _ in 0..10_000 {
                    let p = rng.point(
                        DVec3::new(-0.15, -0.15, -0.05),
                        DVec3::new(0.15, 0.15, 0.15),
                    );
                    let r = rng.range(0.001, 0.03);
                    let (point, normal, distance) = c.surface.closest(p);
                    let expected = (r - distance > 0.0).then_some(WallTouch {
                        point,
                        normal,
                        overlap: r - distance,
                    });
                    assert_eq!(c.touch(p, r), expected, "{p} {r}");
                }
            }
        }
    }

    #[test]
    fn may_touch_is_conservative() {
        let mut rng = Lcg::new(5);
        for (r0, r1) in [(0.03, 0.105), (0.05, 0.0), (0.0, 0.05)] {
            for side in [Side::Inner, Side::Outer] {
                let c = Cone::new(DVec3::ZERO, DVec3::Z, r0, r1, 0.1, side).unwrap();
                for _ in 0..10_000 {
                    let p = rng.point(
                        DVec3::new(-0.15, -0.15, -0.05),
                        DVec3::new(0.15, 0.15, 0.15),
                    );
                    let r = rng.range(0.001, 0.03);
                    if c.touch(p, r).is_some() {
                        assert!(c.may_touch(p, r), "{p} {r}");
                    }
                }
            }
        }
    }

    #[test]
    fn triangulation_lies_on_the_surface_and_faces_the_particles() {
        for (r0, r1) in [(0.03, 0.105), (0.05, 0.0), (0.0, 0.05)] {
            for side in [Side::Inner, Side::Outer] {
                let c = Cone::new(DVec3::ZERO, DVec3::Z, r0, r1, 0.1, side).unwrap();
                let (v, t) = c.triangulate(12);
                let expected = if r0 == 0.0 || r1 == 0.0 {
                    (13, 12)
                } else {
                    (24, 24)
                };
                assert_eq!((v.len(), t.len()), expected);
                assert_valid_triangulation(&v, &t);
                for p in &v {
                    assert_close(c.surface.closest(*p).2, 0.0, 0.1, "vertex on the surface");
                }
                for tri in &t {
                    let [a, b, d] = tri.map(|k| v[k as usize]);
                    let towards_particles = c.surface.closest((a + b + d) / 3.0).1;
                    assert!((b - a).cross(d - a).dot(towards_particles) > 0.0);
                }
            }
        }
    }

    #[test]
    fn bad_input_is_refused() {
        let z = DVec3::Z;
        assert_eq!(
            Cone::new(DVec3::ZERO, z, 0.0, 0.0, 1.0, Side::Inner),
            Err(GeometryError::ConeWithoutRadius)
        );
        assert!(matches!(
            Cone::new(DVec3::ZERO, z, -0.1, 0.1, 1.0, Side::Inner),
            Err(GeometryError::Negative { .. })
        ));
        assert!(matches!(
            Cone::new(DVec3::ZERO, z, 0.1, 0.2, -1.0, Side::Inner),
            Err(GeometryError::Negative { .. })
        ));
        assert!(matches!(
            Cone::new(DVec3::ZERO, DVec3::ZERO, 0.1, 0.1, 1.0, Side::Inner),
            Err(GeometryError::ZeroDirection { .. })
        ));
    }
}
