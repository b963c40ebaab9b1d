//! Walls: rigid boundary surfaces that spheres touch.
//!
//! A wall is geometry plus a material, an optional prescribed translation velocity, an optional
//! prescribed rotation about an axis ([`WallRotation`]) and an optional removal rule. In a contact
//! a wall counts as a body of infinite radius of curvature and infinite mass (`R* = R_sphere`,
//! `m* = m_body`), moving with the wall's velocity at the contact point.
//!
//! Geometry is queried in two steps, so that the expensive search runs only when the neighbour list
//! is rebuilt:
//! 1. [`WallGeometry::near_features`] lists the *features* (one for analytic primitives, one per
//!    triangle for meshes) that a sphere could touch within a reach (radius plus skin);
//! 2. [`WallGeometry::touch`] computes, every step, the exact contact of one sphere with one feature.
//!
//! Positions passed to the geometry are in the wall's own frame, and the touches it returns are in
//! that frame too: the caller maps points with the wall's [`WallFrame`] (`Wall::frame`), the one
//! place that knows how a wall has moved, and turns the touch's normal back into the world.
//!
//! Every constructor validates its input and returns a [`GeometryError`] instead of panicking.

mod axisymmetric;
mod cone;
mod cylinder;
mod disk;
mod grid;
mod mesh;
mod motion;
mod plane;
mod triangle;
mod validate;

#[cfg(test)]
pub(crate) mod test_support;

pub use cone::Cone;
pub use cylinder::Cylinder;
pub use disk::Disk;
pub use mesh::TriMesh;
pub use motion::{WallFrame, WallRotation};
pub use plane::Plane;
pub use triangle::{closest_point_on_triangle, is_degenerate_triangle};

use glam::DVec3;

/// Why a wall geometry could not be built from its input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A coordinate or size is NaN or infinite.
    #[error("the {what} must be finite, but it contains NaN or infinity")]
    NotFinite { what: &'static str },
    /// A direction (normal, axis) has zero length.
    #[error("the {what} has zero length; give a non-zero direction")]
    ZeroDirection { what: &'static str },
    /// A size that must be strictly positive is zero or negative.
    #[error("the {what} must be positive, but it is {value}")]
    NotPositive { what: &'static str, value: f64 },
    /// A size that may be zero is negative.
    #[error("the {what} must not be negative, but it is {value}")]
    Negative { what: &'static str, value: f64 },
    /// A cone whose two radii are both zero is a line, not a surface.
    #[error(
        "a cone needs at least one non-zero radius, but both the bottom and the top radius are 0"
    )]
    ConeWithoutRadius,
    /// A cone of length 0 whose radii are equal is a circle, not a surface.
    #[error(
        "a cone of length 0 is a flat ring from its bottom to its top radius, but both radii are equal, so it has no width"
    )]
    FlatConeWithoutWidth,
    /// A mesh without triangles.
    #[error("the mesh has no triangles")]
    EmptyMesh,
    /// A mesh vertex is NaN or infinite.
    #[error("vertex {vertex} of the mesh is not finite (NaN or infinity)")]
    NonFiniteVertex { vertex: usize },
    /// A triangle refers to a vertex that does not exist.
    #[error(
        "triangle {triangle} of the mesh refers to vertex {index}, but the mesh has only {vertices} vertices"
    )]
    VertexOutOfRange {
        triangle: usize,
        index: u32,
        vertices: usize,
    },
    /// A triangle of zero area (coincident or collinear corners) has no normal.
    #[error(
        "triangle {triangle} of the mesh is degenerate: its corners coincide or lie on one line, so it has no area"
    )]
    DegenerateTriangle { triangle: usize },
    /// A triangle too small or too large for the contact computation in double precision.
    #[error(
        "triangle {triangle} of the mesh is about {size:e} m across, outside the {:e} m to {:e} m that contacts can be computed for; check the mesh's scale",
        mesh::TRIANGLE_SIZES.start(),
        mesh::TRIANGLE_SIZES.end()
    )]
    TriangleOutOfScale { triangle: usize, size: f64 },
}

/// The box around a circle of radius `radius` [m] centred on `centre` [m] in the plane of unit
/// normal `normal`: along axis k the circle reaches `radius · sqrt(1 − n_k²)` from its centre.
fn circle_bounds(centre: DVec3, normal: DVec3, radius: f64) -> (DVec3, DVec3) {
    let reach = (DVec3::ONE - normal * normal).max(DVec3::ZERO).sqrt() * radius;
    (centre - reach, centre + reach)
}

/// Which side of a curved surface the particles live on. The face is one-sided, like a
/// [`Plane`]: a sphere whose centre crossed it is pushed back to this side, so a sphere on the
/// other side is pushed through (keep particles off the other side, or use a mesh, which is
/// two-sided). The rim circles are edges and push from any side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Particles inside the surface (a container, a funnel): the normal points towards the axis.
    Inner,
    /// Particles outside the surface (an obstacle, a rod): the normal points away from the axis.
    Outer,
    /// A thin shell touched from both sides (a funnel that a pile can grow up to from outside):
    /// the normal points from the surface towards the side the sphere centre is on.
    Both,
}

/// One contact of a sphere with a wall feature.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallTouch {
    /// Closest point of the wall surface to the sphere centre [m].
    pub point: DVec3,
    /// Unit normal pushing the sphere off the wall: from the wall towards the sphere centre, or,
    /// where a centre crossed a one-sided face, towards the particles' side [-].
    pub normal: DVec3,
    /// Overlap `radius − distance(centre, point)` [m]; positive when touching. Behind a one-sided
    /// face the distance counts negative, so the overlap exceeds the radius.
    pub overlap: f64,
}

/// The shape of a wall.
#[derive(Clone, Debug)]
pub enum WallGeometry {
    /// An infinite, one-sided plane.
    Plane(Plane),
    /// A flat circular plate, two-sided.
    Disk(Disk),
    /// The lateral surface of a finite cylinder.
    Cylinder(Cylinder),
    /// The lateral surface of a cone frustum or full cone.
    Cone(Cone),
    /// A two-sided triangle mesh; each triangle is a feature.
    Mesh(TriMesh),
}

impl WallGeometry {
    /// Appends to `out` the ids of the features whose surface lies within `reach` of `centre`
    /// (`reach` = sphere radius + neighbour skin). Analytic primitives have the single feature 0.
    pub fn near_features(&self, centre: DVec3, reach: f64, out: &mut Vec<u32>) {
        match self {
            WallGeometry::Plane(g) => {
                if g.may_touch(centre, reach) {
                    out.push(0)
                }
            }
            WallGeometry::Disk(g) => {
                if g.may_touch(centre, reach) {
                    out.push(0)
                }
            }
            WallGeometry::Cylinder(g) => {
                if g.may_touch(centre, reach) {
                    out.push(0)
                }
            }
            WallGeometry::Cone(g) => {
                if g.may_touch(centre, reach) {
                    out.push(0)
                }
            }
            WallGeometry::Mesh(m) => m.near_triangles(centre, reach, out),
        }
    }

    /// A box (lower and upper corners, in the wall's frame) that holds the surface, a little
    /// enlarged against rounding, for the walls whose distance is never negative: the disk and
    /// the cylinder and cone touched from both sides. A sphere whose centre is further than its
    /// reach outside the box has no near feature, and the neighbour build skips it without the
    /// exact query. `None` for the plane (infinite), for a one-sided cylinder or cone (a centre
    /// anywhere behind the face is near it: it is pushed back) and for the mesh (its own grid
    /// bounds its triangles).
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let (lo, hi) = match self {
            WallGeometry::Plane(_) | WallGeometry::Mesh(_) => return None,
            WallGeometry::Disk(g) => g.bounds(),
            WallGeometry::Cylinder(g) if g.side() == Side::Both => g.bounds(),
            WallGeometry::Cone(g) if g.side() == Side::Both => g.bounds(),
            WallGeometry::Cylinder(_) | WallGeometry::Cone(_) => return None,
        };
        // The exact queries round at about 1e-16 of the coordinates; 1e-9 of them is ample.
        let margin = 1e-9 * (lo.abs().max(hi.abs()).max_element() + (hi - lo).max_element());
        Some((lo - margin, hi + margin))
    }

    /// The contact of a sphere (`centre`, `radius`) with feature `feature`, if they overlap.
    #[inline(always)]
    pub fn touch(&self, feature: u32, centre: DVec3, radius: f64) -> Option<WallTouch> {
        match self {
            WallGeometry::Plane(g) => g.touch(centre, radius),
            WallGeometry::Disk(g) => g.touch(centre, radius),
            WallGeometry::Cylinder(g) => g.touch(centre, radius),
            WallGeometry::Cone(g) => g.touch(centre, radius),
            WallGeometry::Mesh(m) => m.touch_triangle(feature as usize, centre, radius),
        }
    }

    /// Whether two touches of one sphere (of radius `radius` [m]) with two features of this wall are
    /// the same physical contact, so that only one of them may give a force.
    ///
    /// The true contacts of a sphere with a surface are the local minima of the distance from its
    /// centre. A per-triangle closest point that is not one is spurious; it arises where triangles
    /// meet:
    /// - the points coincide: the sphere rests on an edge or vertex shared by several triangles;
    /// - one point lies on or behind the tangent plane of the other touch (the plane through its
    ///   point, normal to its normal): a sphere over one face near a shared edge also reaches the
    ///   neighbour's edge, which lies in the first face's plane (flat or convex join), or a face of a
    ///   thin plate reaches the face on its far side. The touch behind is never the deeper one.
    ///
    /// Two faces of a concave crease both touch a sphere in front of each other's plane: they stay
    /// distinct. The test is symmetric. Its blind spot: two coplanar triangles that do not share an
    /// edge (a slot between them) count as one surface, so the shallower touch is dropped.
    ///
    /// Use [`WallGeometry::retain_distinct`], which keeps the deepest touch of each group.
    #[inline]
    pub fn same_contact(&self, a: &WallTouch, b: &WallTouch, radius: f64) -> bool {
        // Tolerance: relative to the radius, plus the rounding of coordinates of this magnitude.
        let scale = a.point.abs().max_element() + b.point.abs().max_element();
        let tolerance = 1e-9 * radius + 64.0 * f64::EPSILON * scale;
        let ab = b.point - a.point;
        ab.length_squared() <= tolerance * tolerance
            || ab.dot(a.normal) <= tolerance
            || -ab.dot(b.normal) <= tolerance
    }

    /// Keeps in `touches` (feature id, touch) one touch per physical contact: the deepest of each
    /// group of touches that [`WallGeometry::same_contact`] calls the same. The survivors are
    /// ordered by decreasing overlap, ties by feature id, so the result does not depend on the input
    /// order. Call it once per sphere and wall with all the touches of that sphere; it does not
    /// allocate.
    pub fn retain_distinct(&self, touches: &mut Vec<(u32, WallTouch)>, radius: f64) {
        touches
            .sort_unstable_by(|(fa, a), (fb, b)| b.overlap.total_cmp(&a.overlap).then(fa.cmp(fb)));
        let mut kept = 0;
        for i in 0..touches.len() {
            let candidate = touches[i].1;
            let duplicate = touches[..kept]
                .iter()
                .any(|(_, k)| self.same_contact(k, &candidate, radius));
            if !duplicate {
                touches.swap(kept, i);
                kept += 1;
            }
        }
        touches.truncate(kept);
    }

    /// The surface as triangles (for VTK/STL output), with `resolution` segments around curved
    /// surfaces (at least 3). Infinite planes are drawn as a square of half-width `extent` [m] around their point.
    pub fn triangulate(&self, resolution: usize, extent: f64) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        match self {
            WallGeometry::Plane(g) => g.triangulate(extent),
            WallGeometry::Disk(g) => g.triangulate(resolution),
            WallGeometry::Cylinder(g) => g.triangulate(resolution),
            WallGeometry::Cone(g) => g.triangulate(resolution),
            WallGeometry::Mesh(m) => (m.vertices().to_vec(), m.triangles().to_vec()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_support::*;
    use super::*;

    fn touch(point: DVec3, normal: DVec3, overlap: f64) -> WallTouch {
        WallTouch {
            point,
            normal,
            overlap,
        }
    }

    #[test]
    fn same_contact_is_symmetric_and_keeps_crease_contacts_apart() {
        let wall = WallGeometry::Plane(Plane::new(DVec3::ZERO, DVec3::Z).unwrap());
        let floor = touch(DVec3::new(0.07, 0.3, 0.0), DVec3::Z, 0.01);
        let side = touch(DVec3::new(0.0, 0.3, 0.09), DVec3::X, 0.03);
        let edge = touch(
            DVec3::new(0.0, 0.3, 0.0),
            DVec3::new(0.07, 0.0, 0.09).normalize(),
            0.1 - 0.07f64.hypot(0.09),
        );
        assert!(!wall.same_contact(&floor, &side, 0.1));
        assert!(!wall.same_contact(&side, &floor, 0.1));
        assert!(wall.same_contact(&floor, &edge, 0.1) && wall.same_contact(&edge, &floor, 0.1));
        assert!(wall.same_contact(&side, &edge, 0.1) && wall.same_contact(&edge, &side, 0.1));
        let mut rng = Lcg::new(13);
        for _ in 0..1000 {
            let a = touch(rng.point(DVec3::ZERO, DVec3::ONE), rng.direction(), 0.1);
            let b = touch(rng.point(DVec3::ZERO, DVec3::ONE), rng.direction(), 0.1);
            assert_eq!(
                wall.same_contact(&a, &b, 0.1),
                wall.same_contact(&b, &a, 0.1)
            );
        }
    }

    #[test]
    fn retain_distinct_keeps_the_deepest_whatever_the_order() {
        let wall = WallGeometry::Plane(Plane::new(DVec3::ZERO, DVec3::Z).unwrap());
        let floor = touch(DVec3::new(0.07, 0.3, 0.0), DVec3::Z, 0.01);
        let side = touch(DVec3::new(0.0, 0.3, 0.09), DVec3::X, 0.03);
        let edge = touch(
            DVec3::new(0.0, 0.3, 0.0),
            DVec3::new(0.07, 0.0, 0.09).normalize(),
            0.1 - 0.07f64.hypot(0.09),
        );
        let orders = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        for order in orders {
            let all = [(7, floor), (3, side), (5, edge)];
            let mut touches: Vec<_> = order.iter().map(|&i| all[i]).collect();
            wall.retain_distinct(&mut touches, 0.1);
            assert_eq!(touches, vec![(3, side), (7, floor)]);
        }
    }

    /// The box of [`WallGeometry::bounds`] is conservative: every centre that is near a feature
    /// lies within its reach of the box (the neighbour build skips the others), for tilted and
    /// off-origin disks, cylinders and cones touched from both sides, and centres on, near and far
    /// from each surface.
    #[test]
    fn bounds_hold_every_near_centre() {
        let tilted = DVec3::new(0.3, -0.5, 0.8).normalize();
        let origin = DVec3::new(0.2, -0.1, 0.3);
        let walls = [
            WallGeometry::Disk(Disk::new(origin, tilted, 0.07).unwrap()),
            WallGeometry::Disk(Disk::new(origin, DVec3::Z, 0.07).unwrap()),
            WallGeometry::Cylinder(Cylinder::new(origin, tilted, 0.05, 0.1, Side::Both).unwrap()),
            WallGeometry::Cone(Cone::new(origin, tilted, 0.03, 0.105, 0.1, Side::Both).unwrap()),
            WallGeometry::Cone(Cone::new(origin, DVec3::Z, 0.0, 0.05, 0.1, Side::Both).unwrap()),
        ];
        let mut rng = Lcg::new(17);
        let mut near = 0;
        for wall in &walls {
            let (lo, hi) = wall.bounds().expect("a finite wall has a box");
            let (vertices, _) = wall.triangulate(64, 1.0);
            for _ in 0..20_000 {
                // Half the centres close to a point of the surface, half anywhere around it.
                let v = vertices
                    [(rng.range(0.0, vertices.len() as f64) as usize).min(vertices.len() - 1)];
                let p = if rng.range(0.0, 1.0) < 0.5 {
                    v + rng.direction() * rng.range(0.0, 0.02)
                } else {
                    rng.point(origin - 0.3, origin + 0.3)
                };
                let reach = rng.range(0.001, 0.02);
                let mut features = Vec::new();
                wall.near_features(p, reach, &mut features);
                if !features.is_empty() {
                    near += 1;
                    assert!(
                        p.cmpge(lo - reach).all() && p.cmple(hi + reach).all(),
                        "{wall:?}: {p} within {reach} of the surface, outside the box"
                    );
                }
            }
        }
        assert!(near > 10_000, "only {near} near centres were tried");
        // One-sided curved walls, the plane and the mesh have no box.
        let one_sided = Cone::new(origin, DVec3::Z, 0.03, 0.1, 0.1, Side::Inner).unwrap();
        assert!(WallGeometry::Cone(one_sided).bounds().is_none());
        let plane = Plane::new(origin, DVec3::Z).unwrap();
        assert!(WallGeometry::Plane(plane).bounds().is_none());
    }

    #[test]
    fn every_geometry_dispatches() {
        let walls = [
            WallGeometry::Plane(Plane::new(DVec3::ZERO, DVec3::Z).unwrap()),
            WallGeometry::Disk(Disk::new(DVec3::ZERO, DVec3::Z, 1.0).unwrap()),
            WallGeometry::Cylinder(
                Cylinder::new(DVec3::new(-1.0, 0.0, -1.0), DVec3::X, 1.0, 2.0, Side::Outer)
                    .unwrap(),
            ),
            WallGeometry::Cone(
                Cone::new(
                    DVec3::new(0.0, 0.0, -1.0),
                    DVec3::Z,
                    1.0,
                    0.0,
                    1.0,
                    Side::Outer,
                )
                .unwrap(),
            ),
            WallGeometry::Mesh(
                TriMesh::new(
                    vec![
                        DVec3::new(-1.0, -1.0, 0.0),
                        DVec3::new(2.0, -1.0, 0.0),
                        DVec3::Y,
                    ],
                    vec![[0, 1, 2]],
                )
                .unwrap(),
            ),
        ];
        // Every wall has the origin on its surface with normal +z.
        for wall in &walls {
            let mut features = Vec::new();
            wall.near_features(DVec3::new(0.0, 0.0, 0.01), 0.02, &mut features);
            assert_eq!(features, vec![0], "{wall:?}");
            let t = wall.touch(0, DVec3::new(0.0, 0.0, 0.01), 0.02).unwrap();
            assert_close(t.overlap, 0.01, 0.1, &format!("overlap {wall:?}"));
            assert_close_vec(t.normal, DVec3::Z, 1.0, "normal");
            features.clear();
            wall.near_features(DVec3::new(0.0, 0.0, 0.5), 0.02, &mut features);
            assert!(features.is_empty(), "{wall:?}");
            let (v, t) = wall.triangulate(8, 1.0);
            assert_valid_triangulation(&v, &t);
        }
    }
}
