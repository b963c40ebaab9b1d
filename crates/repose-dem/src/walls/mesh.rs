//! A triangle mesh (any triangle soup, e.g. from an STL file), touched on both sides.

use std::ops::ControlFlow;

use glam::DVec3;

use super::grid::BoxGrid;
use super::triangle::{closest_point_on_triangle, is_degenerate_triangle};
use super::{GeometryError, WallTouch};

/// The sizes a mesh triangle may have (its largest edge component) [m]: the closest-point
/// computation multiplies four lengths, which must neither overflow nor underflow.
pub(super) const TRIANGLE_SIZES: std::ops::RangeInclusive<f64> = 1e-60..=1e60;

/// A two-sided triangle mesh. Each triangle is one feature: the contact with it is at the
/// triangle's closest point to the sphere centre ([`closest_point_on_triangle`], Ericson §5.1.5),
/// with the normal from that point to the centre, so faces, edges and vertices are handled alike;
/// a centre on the triangle itself gets the face normal, on the side of the centre's rounding.
///
/// Where triangles meet, one physical contact shows up in several triangles;
/// [`super::WallGeometry::retain_distinct`] keeps one.
///
/// A uniform grid of the triangles' bounding boxes, built once, makes [`TriMesh::near_triangles`]
/// cost the triangles near the query, not all of them.
#[derive(Clone, Debug)]
pub struct TriMesh {
    /// Vertex positions [m].
    vertices: Vec<DVec3>,
    /// Corner indices into `vertices`, counter-clockwise around `normals`.
    triangles: Vec<[u32; 3]>,
    /// Unit face normals, by the right-hand rule on the corner order [-].
    normals: Vec<DVec3>,
    /// Bounding boxes of the triangles, indexed by triangle id.
    grid: BoxGrid,
}

impl TriMesh {
    /// The mesh of `triangles` (corner indices into `vertices` [m]). Refuses an empty mesh,
    /// non-finite vertices, indices out of range, degenerate (zero-area) triangles and triangles
    /// whose size is outside 1e-60 m to 1e60 m. Vertices that no triangle uses are
    /// allowed.
    pub fn new(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Result<Self, GeometryError> {
        if triangles.is_empty() {
            return Err(GeometryError::EmptyMesh);
        }
        if let Some(vertex) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(GeometryError::NonFiniteVertex { vertex });
        }
        let mut normals = Vec::with_capacity(triangles.len());
        let mut boxes = Vec::with_capacity(triangles.len());
        for (triangle, corners) in triangles.iter().enumerate() {
            let mut points = [DVec3::ZERO; 3];
            for (point, &index) in points.iter_mut().zip(corners) {
                *point = *vertices
                    .get(index as usize)
                    .ok_or(GeometryError::VertexOutOfRange {
                        triangle,
                        index,
                        vertices: vertices.len(),
                    })?;
            }
            let [a, b, c] = points;
            if is_degenerate_triangle(a, b, c) {
                return Err(GeometryError::DegenerateTriangle { triangle });
            }
            // The largest edge component: within √3 of the longest edge, and it cannot overflow.
            let size = (b - a)
                .abs()
                .max((c - a).abs())
                .max((c - b).abs())
                .max_element();
            if !TRIANGLE_SIZES.contains(&size) {
                return Err(GeometryError::TriangleOutOfScale { triangle, size });
            }
            normals.push((b - a).cross(c - a).normalize());
            boxes.push((a.min(b).min(c), a.max(b).max(c)));
        }
        Ok(TriMesh {
            vertices,
            triangles,
            normals,
            grid: BoxGrid::new(boxes),
        })
    }

    /// Vertex positions [m].
    pub fn vertices(&self) -> &[DVec3] {
        &self.vertices
    }

    /// Corner indices of the triangles into [`TriMesh::vertices`].
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The corners of triangle `index` [m], if it exists.
    fn corners(&self, index: usize) -> Option<[DVec3; 3]> {
        let t = self.triangles.get(index)?;
        Some(t.map(|i| self.vertices[i as usize]))
    }

    /// Closest point of triangle `index` to `position` [m] and its distance [m].
    fn closest(&self, index: usize, position: DVec3) -> Option<(DVec3, f64)> {
        let [a, b, c] = self.corners(index)?;
        let point = closest_point_on_triangle(position, a, b, c);
        Some((point, (position - point).length()))
    }

    /// Appends to `out`, in increasing order, the triangles within `reach` [m] of `centre` [m]
    /// (exactly: the same distance that [`TriMesh::touch_triangle`] uses).
    pub fn near_triangles(&self, centre: DVec3, reach: f64, out: &mut Vec<u32>) {
        // A negative or NaN reach gives an empty query box, and no distance passes the test.
        let start = out.len();
        let _ = self.grid.visit(centre - reach, centre + reach, |id| {
            if let Some((_, distance)) = self.closest(id as usize, centre)
                && distance <= reach
            {
                out.push(id);
            }
            ControlFlow::Continue(())
        });
        out[start..].sort_unstable();
    }

    /// Whether any triangle lies within `reach` [m] of `centre` [m] (exact).
    pub fn may_touch(&self, centre: DVec3, reach: f64) -> bool {
        let flow = self.grid.visit(centre - reach, centre + reach, |id| {
            match self.closest(id as usize, centre) {
                Some((_, distance)) if distance <= reach => ControlFlow::Break(()),
                _ => ControlFlow::Continue(()),
            }
        });
        flow.is_break()
    }

    /// The contact of a sphere (`centre` [m], `radius` [m]) with triangle `index`, if they overlap
    /// (none for an index out of range).
    pub fn touch_triangle(&self, index: usize, centre: DVec3, radius: f64) -> Option<WallTouch> {
        let (point, distance) = self.closest(index, centre)?;
        let overlap = radius - distance;
        (overlap > 0.0).then(|| {
            // Below rounding of the coordinates (or far below the radius) the direction from the
            // point to the centre is noise: use the face normal, on the centre's side.
            let tolerance = 1e-9 * radius + 64.0 * f64::EPSILON * centre.abs().max_element();
            let normal = if distance > tolerance {
                (centre - point) / distance
            } else {
                let face = self.normals[index];
                if (centre - point).dot(face) < 0.0 {
                    -face
                } else {
                    face
                }
            };
            WallTouch {
                point,
                normal,
                overlap,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walls::WallGeometry;
    use crate::walls::test_support::*;

    fn mesh(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> TriMesh {
        let vertices = vertices.iter().map(|&v| DVec3::from_array(v)).collect();
        TriMesh::new(vertices, triangles.to_vec()).unwrap()
    }

    /// The unit square in z = 0, split along its diagonal (0,0)–(1,1).
    fn square(z: f64) -> TriMesh {
        let v = [[0.0, 0.0, z], [1.0, 0.0, z], [1.0, 1.0, z], [0.0, 1.0, z]];
        mesh(&v, &[[0, 1, 2], [0, 2, 3]])
    }

    /// All touches of a sphere with the mesh, then those left by `retain_distinct`.
    fn touches(m: &TriMesh, centre: DVec3, radius: f64) -> (usize, Vec<(u32, WallTouch)>) {
        let mut near = Vec::new();
        m.near_triangles(centre, radius, &mut near);
        let mut all: Vec<(u32, WallTouch)> = near
            .iter()
            .filter_map(|&i| Some((i, m.touch_triangle(i as usize, centre, radius)?)))
            .collect();
        let raw = all.len();
        WallGeometry::Mesh(m.clone()).retain_distinct(&mut all, radius);
        (raw, all)
    }

    #[test]
    fn face_edge_and_vertex_of_one_triangle() {
        let m = mesh(
            &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            &[[0, 1, 2]],
        );
        // Face, from above and from below (two-sided).
        let t = m
            .touch_triangle(0, DVec3::new(0.2, 0.3, 0.09), 0.1)
            .unwrap();
        assert_close(t.overlap, 0.01, 0.1, "face overlap");
        assert_close_vec(t.normal, DVec3::Z, 1.0, "face normal");
        assert_close_vec(t.point, DVec3::new(0.2, 0.3, 0.0), 1.0, "face point");
        let t = m
            .touch_triangle(0, DVec3::new(0.2, 0.3, -0.06), 0.1)
            .unwrap();
        assert_close(t.overlap, 0.04, 0.1, "below overlap");
        assert_close_vec(t.normal, -DVec3::Z, 1.0, "below normal");
        // Edge y = 0, offset (0, −0.03, 0.04) from (0.5, 0, 0).
        let t = m
            .touch_triangle(0, DVec3::new(0.5, -0.03, 0.04), 0.06)
            .unwrap();
        assert_close(t.overlap, 0.01, 0.1, "edge overlap");
        assert_close_vec(t.normal, DVec3::new(0.0, -0.6, 0.8), 1.0, "edge normal");
        assert_close_vec(t.point, DVec3::new(0.5, 0.0, 0.0), 1.0, "edge point");
        // Hypotenuse edge, in the plane: from (0.5, 0.5) outwards along (1, 1)/√2.
        let out = DVec3::new(1.0, 1.0, 0.0).normalize();
        let t = m
            .touch_triangle(0, DVec3::new(0.5, 0.5, 0.0) + out * 0.05, 0.06)
            .unwrap();
        assert_close(t.overlap, 0.01, 0.1, "hypotenuse overlap");
        assert_close_vec(t.normal, out, 1.0, "hypotenuse normal");
        // Vertex (1, 0, 0), offset (0.02, −0.02, 0.01)·... with length 0.03.
        let offset = DVec3::new(2.0, -2.0, 1.0) * 0.01;
        let t = m.touch_triangle(0, DVec3::X + offset, 0.04).unwrap();
        assert_close(t.overlap, 0.01, 0.1, "vertex overlap");
        assert_close_vec(t.normal, offset / 0.03, 1.0, "vertex normal");
        assert_close_vec(t.point, DVec3::X, 1.0, "vertex point");
        // Apart.
        assert!(
            m.touch_triangle(0, DVec3::new(0.2, 0.3, 0.1), 0.0999)
                .is_none()
        );
        assert!(m.touch_triangle(0, DVec3::X + offset, 0.0299).is_none());
        assert!(
            m.touch_triangle(1, DVec3::ZERO, 0.1).is_none(),
            "no such triangle"
        );
    }

    #[test]
    fn centre_on_the_face_gets_the_face_normal() {
        let (a, b, c) = (
            DVec3::new(0.1, 0.2, 0.3),
            DVec3::new(1.3, -0.4, 0.7),
            DVec3::new(-0.2, 0.9, 1.1),
        );
        let m = TriMesh::new(vec![a, b, c], vec![[0, 1, 2]]).unwrap();
        let face = (b - a).cross(c - a).normalize();
        let mut rng = Lcg::new(9);
        for _ in 0..1000 {
            let (u, v) = (rng.unit(), rng.unit());
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            let on_face = a + (b - a) * u + (c - a) * v;
            let t = m.touch_triangle(0, on_face, 0.01).unwrap();
            assert_close(t.overlap, 0.01, 0.01, "overlap");
            assert_close(t.normal.dot(face).abs(), 1.0, 1.0, "face normal");
        }
    }

    #[test]
    fn shared_edge_of_coplanar_triangles_is_one_contact() {
        let m = square(0.0);
        // Centred over the shared diagonal: both triangles give the same point.
        let (raw, kept) = touches(&m, DVec3::new(0.5, 0.5, 0.09), 0.1);
        assert_eq!((raw, kept.len()), (2, 1));
        let t = kept[0].1;
        assert_close(t.overlap, 0.01, 0.1, "overlap");
        assert_close_vec(t.normal, DVec3::Z, 1.0, "normal");
        let a = m
            .touch_triangle(0, DVec3::new(0.5, 0.5, 0.09), 0.1)
            .unwrap();
        let b = m
            .touch_triangle(1, DVec3::new(0.5, 0.5, 0.09), 0.1)
            .unwrap();
        assert!((a.point - b.point).length() <= 1e-15, "the points coincide");

        // Off the edge: the face touch of one triangle and the edge touch of the other.
        let (raw, kept) = touches(&m, DVec3::new(0.52, 0.5, 0.09), 0.1);
        assert_eq!((raw, kept.len()), (2, 1));
        assert_eq!(kept[0].0, 0, "the face, not the edge, is kept");
        assert_close(kept[0].1.overlap, 0.01, 0.1, "overlap");
        assert_close_vec(kept[0].1.normal, DVec3::Z, 1.0, "normal");
    }

    #[test]
    fn vertex_shared_by_six_triangles_is_one_contact() {
        let mut v = vec![[0.0, 0.0, 0.0]];
        v.extend((0..6).map(|i| {
            let (s, c) = (std::f64::consts::TAU * i as f64 / 6.0).sin_cos();
            [c, s, 0.0]
        }));
        let t: Vec<[u32; 3]> = (0..6).map(|i| [0, 1 + i, 1 + (i + 1) % 6]).collect();
        let m = mesh(&v, &t);
        let (raw, kept) = touches(&m, DVec3::new(0.0, 0.0, 0.09), 0.1);
        assert_eq!((raw, kept.len()), (6, 1));
        assert_close(kept[0].1.overlap, 0.01, 0.1, "overlap");
        assert_close_vec(kept[0].1.normal, DVec3::Z, 1.0, "normal");
        assert_close_vec(kept[0].1.point, DVec3::ZERO, 1.0, "point");
        // Slightly off the vertex, inside one triangle: still one contact, that face's.
        let (raw, kept) = touches(&m, DVec3::new(0.02, 0.005, 0.09), 0.1);
        assert!(raw >= 3, "{raw}");
        assert_eq!(kept.len(), 1);
        assert_close(kept[0].1.overlap, 0.01, 0.1, "overlap off the vertex");
        assert_close_vec(kept[0].1.normal, DVec3::Z, 1.0, "normal off the vertex");
    }

    #[test]
    fn concave_crease_gives_two_contacts() {
        // Floor z = 0 (x in [0, 1]) and wall x = 0 (z in [0, 1]), meeting at 90°.
        let v = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 1.0],
            [0.0, 0.0, 1.0],
        ];
        let m = mesh(&v, &[[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]);
        let (raw, kept) = touches(&m, DVec3::new(0.07, 0.3, 0.09), 0.1);
        assert_eq!((raw, kept.len()), (2, 2));
        let (wall, floor) = (kept[0].1, kept[1].1);
        assert_close(wall.overlap, 0.03, 0.1, "wall overlap");
        assert_close_vec(wall.normal, DVec3::X, 1.0, "wall normal");
        assert_close_vec(wall.point, DVec3::new(0.0, 0.3, 0.09), 1.0, "wall point");
        assert_close(floor.overlap, 0.01, 0.1, "floor overlap");
        assert_close_vec(floor.normal, DVec3::Z, 1.0, "floor normal");
        assert_close_vec(floor.point, DVec3::new(0.07, 0.3, 0.0), 1.0, "floor point");
    }

    #[test]
    fn convex_ridge_and_thin_plate_give_one_contact() {
        // Roof: flat for x < 0, falling at 45° for x > 0.
        let v = [
            [-1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-1.0, 1.0, 0.0],
            [1.0, 0.0, -1.0],
            [1.0, 1.0, -1.0],
        ];
        let roof = mesh(&v, &[[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]]);
        let (raw, kept) = touches(&roof, DVec3::new(-0.02, 0.5, 0.09), 0.1);
        assert!(raw >= 2, "{raw}");
        assert_eq!(kept.len(), 1);
        assert_close(kept[0].1.overlap, 0.01, 0.1, "ridge overlap");
        assert_close_vec(kept[0].1.normal, DVec3::Z, 1.0, "ridge normal");

        // A plate 0.01 thick modelled by its two faces: only the near face pushes.
        let mut v: Vec<DVec3> = square(0.0).vertices().to_vec();
        v.extend(square(-0.01).vertices());
        let plate = TriMesh::new(v, vec![[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6]]).unwrap();
        let (raw, kept) = touches(&plate, DVec3::new(0.5, 0.3, 0.05), 0.1);
        assert_eq!((raw, kept.len()), (2, 1));
        assert_close(kept[0].1.overlap, 0.05, 0.1, "plate overlap");
        assert_close_vec(kept[0].1.normal, DVec3::Z, 1.0, "plate normal");
    }

    /// A bumpy 30 × 30 height field over the unit square crossed by a coarse tilted sheet.
    fn terrain() -> TriMesh {
        let mut rng = Lcg::new(10);
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        let mut sheet = |n: usize, height: &mut dyn FnMut(f64, f64) -> f64| {
            let first = vertices.len() as u32;
            for j in 0..=n {
                for i in 0..=n {
                    let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
                    vertices.push(DVec3::new(x, y, height(x, y)));
                }
            }
            let id = |i: usize, j: usize| first + (i + (n + 1) * j) as u32;
            for j in 0..n {
                for i in 0..n {
                    triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                    triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
        };
        sheet(30, &mut |x, y| {
            0.05 * (7.0 * x).sin() * (5.0 * y).cos() + 0.005 * rng.unit()
        });
        sheet(5, &mut |x, y| 0.3 * x - 0.2 * y);
        TriMesh::new(vertices, triangles).unwrap()
    }

    #[test]
    fn grid_query_matches_brute_force() {
        let m = terrain();
        let n = m.triangles().len();
        let mut rng = Lcg::new(11);
        let mut near = Vec::new();
        let mut touching_queries = 0;
        for _ in 0..2000 {
            let c = rng.point(DVec3::new(-0.1, -0.1, -0.3), DVec3::new(1.1, 1.1, 0.4));
            let r = rng.range(0.005, 0.08);
            let reach = r + 0.02;
            let brute: Vec<u32> = (0..n as u32)
                .filter(|&i| m.touch_triangle(i as usize, c, r).is_some())
                .collect();
            let within: Vec<u32> = (0..n as u32)
                .filter(|&i| m.closest(i as usize, c).unwrap().1 <= reach)
                .collect();
            near.clear();
            m.near_triangles(c, reach, &mut near);
            assert_eq!(near, within, "near_triangles is exact and sorted");
            assert!(
                brute.iter().all(|i| near.contains(i)),
                "superset of touching"
            );
            assert_eq!(m.may_touch(c, reach), !within.is_empty());
            if !brute.is_empty() {
                touching_queries += 1;
                assert!(m.may_touch(c, r));
                // The deepest touch found through the grid is the deepest of all triangles.
                let deepest = |ids: &[u32]| {
                    ids.iter()
                        .filter_map(|&i| m.touch_triangle(i as usize, c, r))
                        .map(|t| t.overlap)
                        .fold(f64::NEG_INFINITY, f64::max)
                };
                assert_eq!(deepest(&near), deepest(&brute));
            }
        }
        assert!(touching_queries > 200, "{touching_queries}");
        // Appending keeps what was there.
        near.clear();
        near.push(u32::MAX);
        m.near_triangles(DVec3::new(0.5, 0.5, 0.0), 0.05, &mut near);
        assert_eq!(near[0], u32::MAX);
        assert!(near.len() > 1);
    }

    #[test]
    fn may_touch_is_conservative() {
        let m = terrain();
        let mut rng = Lcg::new(12);
        for _ in 0..5000 {
            let c = rng.point(DVec3::new(-0.1, -0.1, -0.3), DVec3::new(1.1, 1.1, 0.4));
            let r = rng.range(0.005, 0.08);
            let mut near = Vec::new();
            m.near_triangles(c, r, &mut near);
            if near
                .iter()
                .any(|&i| m.touch_triangle(i as usize, c, r).is_some())
            {
                assert!(m.may_touch(c, r));
            }
        }
        assert!(!m.may_touch(DVec3::splat(f64::NAN), 1.0));
        assert!(!m.may_touch(DVec3::ZERO, -1.0));
    }

    #[test]
    fn triangulation_is_the_mesh() {
        let m = terrain();
        let (v, t) = WallGeometry::Mesh(m.clone()).triangulate(8, 1.0);
        assert_eq!((v.as_slice(), t.as_slice()), (m.vertices(), m.triangles()));
        assert_valid_triangulation(&v, &t);
    }

    #[test]
    fn bad_meshes_are_refused() {
        let v = vec![DVec3::ZERO, DVec3::X, DVec3::Y];
        assert_eq!(
            TriMesh::new(v.clone(), vec![]).unwrap_err(),
            GeometryError::EmptyMesh
        );
        assert_eq!(
            TriMesh::new(v.clone(), vec![[0, 1, 2], [0, 1, 3]]).unwrap_err(),
            GeometryError::VertexOutOfRange {
                triangle: 1,
                index: 3,
                vertices: 3
            }
        );
        assert_eq!(
            TriMesh::new(v.clone(), vec![[0, 1, 1]]).unwrap_err(),
            GeometryError::DegenerateTriangle { triangle: 0 }
        );
        let mut bad = v.clone();
        bad[2].z = f64::INFINITY;
        assert_eq!(
            TriMesh::new(bad, vec![[0, 1, 2]]).unwrap_err(),
            GeometryError::NonFiniteVertex { vertex: 2 }
        );
        let huge = vec![DVec3::ZERO, DVec3::X * 1e61, DVec3::Y * 1e61];
        assert!(matches!(
            TriMesh::new(huge, vec![[0, 1, 2]]),
            Err(GeometryError::TriangleOutOfScale { triangle: 0, .. })
        ));
        let message = TriMesh::new(v, vec![[2, 0, 2]]).unwrap_err().to_string();
        assert!(
            message.contains("triangle 0") && message.contains("degenerate"),
            "{message}"
        );
    }
}
