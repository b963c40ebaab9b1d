//! Walls: rigid boundary surfaces that spheres touch.
//!
//! A wall is geometry plus a material, an optional prescribed translation velocity and an optional
//! removal rule. In a contact a wall counts as a body of infinite radius of curvature and infinite
//! mass (`R* = R_sphere`, `m* = m_body`), moving with the wall's velocity at the contact point.
//!
//! Geometry is queried in two steps, so that the expensive search runs only when the neighbour list
//! is rebuilt:
//! 1. [`WallGeometry::near_features`] lists the *features* (one for analytic primitives, one per
//!    triangle for meshes) that a sphere could touch within a reach (radius plus skin);
//! 2. [`WallGeometry::touch`] computes, every step, the exact contact of one sphere with one feature.
//!
//! Positions passed to the geometry are in the wall's own frame: the caller subtracts the wall's
//! accumulated displacement first.

mod cone;
mod cylinder;
mod disk;
mod mesh;
mod plane;

pub use cone::Cone;
pub use cylinder::Cylinder;
pub use disk::Disk;
pub use mesh::TriMesh;
pub use plane::Plane;

use glam::DVec3;

/// Which side of a curved surface the particles live on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Particles inside the surface (a container, a funnel).
    Inner,
    /// Particles outside the surface (an obstacle, a rod).
    Outer,
}

/// One contact of a sphere with a wall feature.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallTouch {
    /// Closest point of the wall surface to the sphere centre [m].
    pub point: DVec3,
    /// Unit normal pointing from the wall towards the sphere centre.
    pub normal: DVec3,
    /// Overlap `radius − distance(centre, point)` [m]; positive when touching.
    pub overlap: f64,
}

/// The shape of a wall.
#[derive(Clone, Debug)]
pub enum WallGeometry {
    Plane(Plane),
    Disk(Disk),
    Cylinder(Cylinder),
    Cone(Cone),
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

    /// The contact of a sphere (`centre`, `radius`) with feature `feature`, if they overlap.
    #[inline]
    pub fn touch(&self, feature: u32, centre: DVec3, radius: f64) -> Option<WallTouch> {
        match self {
            WallGeometry::Plane(g) => g.touch(centre, radius),
            WallGeometry::Disk(g) => g.touch(centre, radius),
            WallGeometry::Cylinder(g) => g.touch(centre, radius),
            WallGeometry::Cone(g) => g.touch(centre, radius),
            WallGeometry::Mesh(m) => m.touch_triangle(feature as usize, centre, radius),
        }
    }

    /// Whether two touches of one sphere with two features of this wall are the same physical
    /// contact (a sphere on the shared edge or vertex of two triangles of one smooth surface).
    /// The stepper keeps only the first of such a group, so no double force arises.
    #[inline]
    pub fn same_contact(&self, a: &WallTouch, b: &WallTouch, radius: f64) -> bool {
        (a.point - b.point).length_squared() <= (1e-9 * radius).powi(2)
    }

    /// The surface as triangles (for VTK/STL output), with `resolution` segments around curved
    /// surfaces. Infinite planes are drawn as a square of half-width `extent` [m] around their point.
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
