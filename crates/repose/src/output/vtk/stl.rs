//! ASCII STL export of triangulated geometry.

use std::io::{self, Write};
use std::path::Path;

use glam::DVec3;

use super::check_triangles;
use crate::output::write_atomic;

/// Writes triangles as an ASCII STL solid (atomically: `path.tmp`, then rename).
///
/// Facet normals follow the right-hand rule on the vertex order (zero for degenerate triangles).
/// Whitespace in `name` is replaced by `_`, since the solid name is one word. Numbers use the
/// shortest round-trip scientific form (`1.5e-3`), so coordinates are exact. A triangle index out
/// of range is an `InvalidInput` error.
pub fn write_stl_ascii(
    path: impl AsRef<Path>,
    name: &str,
    vertices: &[DVec3],
    triangles: &[[u32; 3]],
) -> io::Result<()> {
    check_triangles(vertices, triangles)?;
    let name: String = name
        .chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect();
    write_atomic(path.as_ref(), |w| {
        writeln!(w, "solid {name}")?;
        for t in triangles {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            writeln!(w, "  facet normal {:e} {:e} {:e}", n.x, n.y, n.z)?;
            writeln!(w, "    outer loop")?;
            for v in [a, b, c] {
                writeln!(w, "      vertex {:e} {:e} {:e}", v.x, v.y, v.z)?;
            }
            writeln!(w, "    endloop")?;
            writeln!(w, "  endfacet")?;
        }
        writeln!(w, "endsolid {name}")
    })
}
