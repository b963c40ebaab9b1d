//! Triangle meshes from STL files (binary or ASCII), for mesh walls.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::DVec3;
use repose_dem::walls::{GeometryError, TriMesh, is_degenerate_triangle};

use crate::errors::FILE_EXCERPT_CHARS;
use crate::files::{CappedReadError, Fingerprint, MAX_MESH_FILE_BYTES, bytes, read_capped};

/// Why an STL file could not be loaded. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum StlError {
    #[error("STL file {} does not exist", .path.display())]
    NotFound { path: PathBuf },
    #[error("cannot read STL file {}: {error}", .path.display())]
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error(
        "{} is not a valid STL file: it reads neither as ASCII STL (`solid name`, then facets) nor as binary STL (80-byte header, triangle count, 50 bytes per triangle): {reason}",
        .path.display()
    )]
    NotStl {
        path: PathBuf,
        /// What the reader found, quoting at most a short excerpt of each line it read.
        reason: String,
    },
    #[error(
        "STL file {} is larger than the {} limit for a mesh (5.4 million binary triangles)",
        .path.display(),
        bytes(*.cap)
    )]
    TooLarge { path: PathBuf, cap: u64 },
    #[error("STL file {} contains no triangles", .path.display())]
    Empty { path: PathBuf },
    #[error(
        "all {count} triangles of STL file {} are degenerate (zero area), so it has no surface",
        .path.display()
    )]
    OnlyDegenerate { path: PathBuf, count: usize },
    #[error("STL file {} has {count} vertices, more than the 2^32 a mesh can index", .path.display())]
    TooManyVertices { path: PathBuf, count: usize },
    #[error(
        "the scale for STL file {} must be a positive finite number (metres per file unit, e.g. 0.001 for millimetres), but it is {scale}",
        .path.display()
    )]
    BadScale { path: PathBuf, scale: f64 },
    #[error("STL file {}: {error}", .path.display())]
    Geometry { path: PathBuf, error: GeometryError },
}

/// Loads the STL file at `path` as a mesh, multiplying its coordinates by `scale` [m per file
/// unit] (STL has no units: 0.001 for a file in millimetres).
///
/// Reads binary and ASCII STL (through `stl_io`), including binary files whose free-form header
/// happens to begin with `solid`, as some CAD exporters write. Identical vertices are merged.
/// Triangles of zero area, common in exported files, are dropped: they add no surface.
pub fn load_stl(path: &Path, scale: f64) -> Result<TriMesh, StlError> {
    load_stl_fingerprinted(path, scale).map(|(mesh, _)| mesh)
}

/// As [`load_stl`], with the [`Fingerprint`] of the bytes the mesh was read from.
///
/// # Errors
/// A [`StlError`] naming `path`.
pub fn load_stl_fingerprinted(path: &Path, scale: f64) -> Result<(TriMesh, Fingerprint), StlError> {
    let path_buf = || path.to_path_buf();
    if !(scale.is_finite() && scale > 0.0) {
        return Err(StlError::BadScale {
            path: path_buf(),
            scale,
        });
    }
    let bytes = read_capped(path, MAX_MESH_FILE_BYTES, "an STL mesh").map_err(|e| match e {
        CappedReadError::Io(error) if error.kind() == std::io::ErrorKind::NotFound => {
            StlError::NotFound { path: path_buf() }
        }
        CappedReadError::Io(error) => StlError::Read {
            path: path_buf(),
            error,
        },
        CappedReadError::TooLarge { cap, .. } => StlError::TooLarge {
            path: path_buf(),
            cap,
        },
    })?;
    let fingerprint = Fingerprint::of(&bytes);
    parse_stl(bytes, scale, path).map(|mesh| (mesh, fingerprint))
}

/// Reads the bytes of an STL file as a mesh, multiplying its coordinates by `scale` [m per file
/// unit]; `path` names the file in messages. What [`load_stl`] does after reading the file.
///
/// # Errors
/// A [`StlError`] naming `path`.
pub fn parse_stl(mut bytes: Vec<u8>, scale: f64, path: &Path) -> Result<TriMesh, StlError> {
    let path_buf = || path.to_path_buf();
    if !(scale.is_finite() && scale > 0.0) {
        return Err(StlError::BadScale {
            path: path_buf(),
            scale,
        });
    }
    disambiguate_binary_header(&mut bytes);
    let stl = stl_io::read_stl(&mut Cursor::new(bytes)).map_err(|error| StlError::NotStl {
        path: path_buf(),
        reason: cut_quotes(&error.to_string()),
    })?;
    if stl.faces.is_empty() {
        return Err(StlError::Empty { path: path_buf() });
    }
    if u32::try_from(stl.vertices.len()).is_err() {
        return Err(StlError::TooManyVertices {
            path: path_buf(),
            count: stl.vertices.len(),
        });
    }
    let vertices: Vec<DVec3> = stl
        .vertices
        .iter()
        .map(|v| DVec3::new(v.0[0].into(), v.0[1].into(), v.0[2].into()) * scale)
        .collect();
    // Scaling can overflow; refuse that before judging areas.
    if let Some(vertex) = vertices.iter().position(|v| !v.is_finite()) {
        return Err(StlError::Geometry {
            path: path_buf(),
            error: GeometryError::NonFiniteVertex { vertex },
        });
    }
    let triangles: Vec<[u32; 3]> = stl
        .faces
        .iter()
        .map(|face| face.vertices.map(|i| i as u32))
        .filter(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            !is_degenerate_triangle(a, b, c)
        })
        .collect();
    if triangles.is_empty() {
        return Err(StlError::OnlyDegenerate {
            path: path_buf(),
            count: stl.faces.len(),
        });
    }
    TriMesh::new(vertices, triangles).map_err(|error| StlError::Geometry {
        path: path_buf(),
        error,
    })
}

/// `message` with each double-quoted part (a line of the file, as `stl_io` quotes it) cut to a
/// short excerpt: any file can be named as a mesh, and a message does not copy it out.
fn cut_quotes(message: &str) -> String {
    let mut out = String::with_capacity(message.len().min(256));
    let mut chars = message.chars();
    let mut quoted: Option<usize> = None;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (None, '"') => {
                quoted = Some(0);
                out.push(c);
            }
            (Some(_), '"') => {
                quoted = None;
                out.push(c);
            }
            (Some(n), _) => {
                // An escape (`\n`, `\"`, `\u{1b}`) counts as one character and is kept whole.
                let mut unit = String::from(c);
                if c == '\\' {
                    match chars.next() {
                        Some('u') => {
                            unit.push('u');
                            for d in chars.by_ref() {
                                unit.push(d);
                                if d == '}' {
                                    break;
                                }
                            }
                        }
                        Some(d) => unit.push(d),
                        None => {}
                    }
                }
                if n < FILE_EXCERPT_CHARS {
                    out.push_str(&unit);
                } else if n == FILE_EXCERPT_CHARS {
                    out.push('…');
                }
                quoted = Some(n + 1);
            }
            (None, _) => out.push(c),
        }
    }
    out
}

/// `stl_io` takes a file that starts with `solid ` for ASCII. A binary STL's 80-byte header is
/// free text, and some exporters begin it with `solid` too; a file whose length is exactly that of
/// a binary STL with its triangle count (84 + 50 n bytes) is binary, so blank those header bytes.
fn disambiguate_binary_header(bytes: &mut [u8]) {
    if bytes.len() < 84 || !bytes.starts_with(b"solid") {
        return;
    }
    let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    if bytes.len() as u64 == 84 + 50 * count {
        bytes[..5].fill(b' ');
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch folder unique to this test process and test, removed when dropped.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(test: &str) -> Self {
            let name = format!("repose-stl-{}-{test}", std::process::id());
            let dir = std::env::temp_dir().join(name);
            std::fs::create_dir_all(&dir).unwrap();
            Scratch(dir)
        }

        fn path(&self, name: &str) -> PathBuf {
            self.0.join(name)
        }

        fn write(&self, name: &str, contents: &[u8]) -> PathBuf {
            let path = self.path(name);
            std::fs::write(&path, contents).unwrap();
            path
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    const SQUARE_ASCII: &str = "solid square
facet normal 0 0 1
  outer loop
    vertex 0 0 0
    vertex 10 0 0
    vertex 10 20 0
  endloop
endfacet
facet normal 0 0 1
  outer loop
    vertex 0 0 0
    vertex 10 20 0
    vertex 0 20 0
  endloop
endfacet
endsolid square
";

    fn triangle(v: [[f32; 3]; 3]) -> stl_io::Triangle {
        stl_io::Triangle {
            normal: stl_io::Normal::new([0.0, 0.0, 1.0]),
            vertices: v.map(stl_io::Vertex::new),
        }
    }

    fn binary(triangles: &[stl_io::Triangle]) -> Vec<u8> {
        let mut bytes = Vec::new();
        stl_io::write_stl(&mut bytes, triangles.iter()).unwrap();
        bytes
    }

    #[test]
    fn ascii_stl_loads_and_scales() {
        let scratch = Scratch::new("ascii_stl_loads_and_scales");
        let path = scratch.write("square.stl", SQUARE_ASCII.as_bytes());
        let mesh = load_stl(&path, 0.001).unwrap();
        assert_eq!(mesh.triangles().len(), 2);
        assert_eq!(mesh.vertices().len(), 4, "shared corners are merged");
        let far = mesh.vertices().iter().fold(DVec3::ZERO, |m, v| m.max(*v));
        assert!((far - DVec3::new(0.01, 0.02, 0.0)).length() < 1e-15);
        let mut near = Vec::new();
        mesh.near_triangles(DVec3::new(0.005, 0.01, 0.001), 0.002, &mut near);
        assert_eq!(near, vec![0, 1]);
    }

    #[test]
    fn binary_stl_loads_and_scales() {
        let scratch = Scratch::new("binary_stl_loads_and_scales");
        let bytes = binary(&[
            triangle([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
            triangle([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]),
            triangle([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.5, 0.25]]),
        ]);
        let path = scratch.write("binary.stl", &bytes);
        let mesh = load_stl(&path, 2.0).unwrap();
        assert_eq!(mesh.triangles().len(), 3);
        assert!(mesh.vertices().contains(&DVec3::new(0.0, 1.0, 0.5)));
        assert!(mesh.vertices().contains(&DVec3::new(2.0, 2.0, 0.0)));
    }

    #[test]
    fn binary_stl_whose_header_starts_with_solid_loads() {
        let scratch = Scratch::new("binary_stl_whose_header_starts_with_solid_loads");
        let mut bytes = binary(&[triangle([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])]);
        bytes[..14].copy_from_slice(b"solid exported");
        let path = scratch.write("solid-header.stl", &bytes);
        assert_eq!(load_stl(&path, 1.0).unwrap().triangles().len(), 1);
    }

    #[test]
    fn degenerate_triangles_are_dropped() {
        let scratch = Scratch::new("degenerate_triangles_are_dropped");
        let bytes = binary(&[
            triangle([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
            triangle([[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]),
        ]);
        let path = scratch.write("one-degenerate.stl", &bytes);
        assert_eq!(load_stl(&path, 1.0).unwrap().triangles().len(), 1);

        let bytes = binary(&[triangle([[0.0; 3], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])]);
        let path = scratch.write("all-degenerate.stl", &bytes);
        let error = load_stl(&path, 1.0).unwrap_err();
        assert!(
            matches!(error, StlError::OnlyDegenerate { count: 1, .. }),
            "{error}"
        );
    }

    #[test]
    fn errors_name_the_file_and_the_problem() {
        let scratch = Scratch::new("errors_name_the_file_and_the_problem");
        let missing = scratch.path("missing.stl");
        let error = load_stl(&missing, 1.0).unwrap_err();
        assert!(matches!(error, StlError::NotFound { .. }));
        let message = error.to_string();
        assert!(
            message.contains("missing.stl") && message.contains("does not exist"),
            "{message}"
        );

        let text = scratch.write("notes.stl", b"these are my notes, not a mesh\n");
        let error = load_stl(&text, 1.0).unwrap_err();
        assert!(matches!(error, StlError::NotStl { .. }), "{error}");
        assert!(error.to_string().contains("notes.stl"));

        let broken = scratch.write(
            "broken.stl",
            b"solid broken\nfacet normal 0 0 1\n  outer loop\n",
        );
        let error = load_stl(&broken, 1.0).unwrap_err();
        assert!(matches!(error, StlError::NotStl { .. }), "{error}");

        let empty = scratch.write("empty.stl", b"solid empty\nendsolid empty\n");
        let error = load_stl(&empty, 1.0).unwrap_err();
        assert!(matches!(error, StlError::Empty { .. }), "{error}");
        assert!(error.to_string().contains("no triangles"));
        let empty_binary = scratch.write("empty-binary.stl", &binary(&[]));
        assert!(matches!(
            load_stl(&empty_binary, 1.0),
            Err(StlError::Empty { .. })
        ));

        let square = scratch.write("scaled.stl", SQUARE_ASCII.as_bytes());
        for scale in [0.0, -1.0, f64::NAN] {
            assert!(matches!(
                load_stl(&square, scale),
                Err(StlError::BadScale { .. })
            ));
        }
        for scale in [1e300, 1e-300] {
            let error = load_stl(&square, scale).unwrap_err();
            assert!(matches!(error, StlError::Geometry { .. }), "{error}");
            assert!(error.to_string().contains("scaled.stl"), "{error}");
        }

        let directory = scratch.path("");
        assert!(matches!(
            load_stl(&directory, 1.0),
            Err(StlError::Read { .. })
        ));
        for error in [
            load_stl(&missing, 1.0),
            load_stl(&text, 1.0),
            load_stl(&empty, 1.0),
            load_stl(&square, -1.0),
            load_stl(&square, 1e-300),
            load_stl(&directory, 1.0),
        ] {
            let message = error.unwrap_err().to_string();
            assert!(message.contains(&*scratch.0.to_string_lossy()), "{message}");
        }
    }
}
