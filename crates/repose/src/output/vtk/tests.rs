use std::fs;
use std::path::Path;

use glam::DVec3;

use super::testutil::{Element, check_balanced, decode, elements, named};
use super::*;
use crate::output::test_util::{temp_dir, tmp_files};

/// Owned data behind a [`ParticleFrame`].
struct Spheres {
    time: f64,
    positions: Vec<DVec3>,
    radii: Vec<f64>,
    velocities: Vec<DVec3>,
    angular_velocities: Vec<DVec3>,
    particle_ids: Vec<u32>,
    sphere_ids: Vec<u32>,
    materials: Vec<u16>,
}

impl Spheres {
    fn frame(&self) -> ParticleFrame<'_> {
        ParticleFrame {
            time: self.time,
            positions: &self.positions,
            radii: &self.radii,
            velocities: &self.velocities,
            angular_velocities: &self.angular_velocities,
            particle_ids: &self.particle_ids,
            sphere_ids: &self.sphere_ids,
            materials: &self.materials,
        }
    }
}

/// Awkward values: non-terminating binary fractions, signed zero, a subnormal, extremes.
const TRICKY: [f64; 8] = [
    1.0 / 3.0,
    -0.0,
    1e-300,
    5e-324,
    f64::MAX,
    0.1 + 0.2,
    -123456.789,
    6.02214076e23,
];

/// Five spheres: a two-sphere pellet (particle 7), a three-sphere pellet (particle 9).
fn sample(time: f64) -> Spheres {
    let n = 5;
    let t = |i: usize| TRICKY[i % TRICKY.len()];
    Spheres {
        time,
        positions: (0..n)
            .map(|i| DVec3::new(t(i), t(i + 1), t(i + 2)))
            .collect(),
        radii: (0..n).map(|i| 1e-3 * (1.0 + i as f64 / 7.0)).collect(),
        velocities: (0..n)
            .map(|i| DVec3::new(t(i + 3), -t(i + 4), t(i + 5)))
            .collect(),
        angular_velocities: (0..n)
            .map(|i| DVec3::new(t(i + 6), t(i + 7), -(i as f64)))
            .collect(),
        particle_ids: vec![7, 7, 9, 9, u32::MAX],
        sphere_ids: vec![0, 1, 0, 1, 2],
        materials: vec![0, 0, 3, 3, u16::MAX],
    }
}

fn flat(v: &[DVec3]) -> Vec<f64> {
    v.iter().flat_map(|p| p.to_array()).collect()
}

fn assert_bits_eq(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.to_bits(), w.to_bits(), "{what}[{k}]: {g} != {w}");
    }
}

fn read(path: &Path) -> String {
    let xml = fs::read_to_string(path).unwrap();
    check_balanced(&xml).unwrap_or_else(|e| panic!("{}: {e}\n{xml}", path.display()));
    xml
}

fn root(xml: &str) -> Element {
    elements(xml, "VTKFile").pop().expect("VTKFile")
}

/// Parses a written `.vtu` and checks it against the frame it came from.
fn check_vtu(xml: &str, s: &Spheres, encoding: Encoding) {
    let n = s.positions.len();
    let r = root(xml);
    assert_eq!(r.attr("type"), "UnstructuredGrid");
    assert_eq!(r.attr("byte_order"), "LittleEndian");
    assert_eq!(r.attr("header_type"), "UInt64");
    let piece = &elements(xml, "Piece")[0];
    assert_eq!(piece.attr("NumberOfPoints"), n.to_string());
    assert_eq!(piece.attr("NumberOfCells"), n.to_string());
    assert_eq!(elements(xml, "PointData")[0].attr("Scalars"), "radius");

    let arrays = elements(xml, "DataArray");
    assert_eq!(arrays.len(), 12);
    let format = match encoding {
        Encoding::Binary => "binary",
        Encoding::Ascii => "ascii",
    };
    assert!(arrays.iter().all(|a| a.attr("format") == format));
    let time = named(&arrays, "TimeValue");
    assert_eq!(time.attr("NumberOfTuples"), "1");
    assert_bits_eq(&decode::<f64>(time), &[s.time], "TimeValue");

    assert_bits_eq(&decode(named(&arrays, "radius")), &s.radii, "radius");
    let d: Vec<f64> = s.radii.iter().map(|r| 2.0 * r).collect();
    assert_bits_eq(&decode(named(&arrays, "diameter")), &d, "diameter");
    for (name, v) in [
        ("velocity", &s.velocities),
        ("angular_velocity", &s.angular_velocities),
        ("Points", &s.positions),
    ] {
        let a = named(&arrays, name);
        assert_eq!(a.attr("NumberOfComponents"), "3", "{name}");
        assert_bits_eq(&decode(a), &flat(v), name);
    }
    assert_eq!(decode::<u32>(named(&arrays, "particle_id")), s.particle_ids);
    assert_eq!(decode::<u32>(named(&arrays, "sphere_id")), s.sphere_ids);
    assert_eq!(decode::<u16>(named(&arrays, "material")), s.materials);

    let conn: Vec<i64> = (0..n as i64).collect();
    let offsets: Vec<i64> = (1..=n as i64).collect();
    assert_eq!(decode::<i64>(named(&arrays, "connectivity")), conn);
    assert_eq!(decode::<i64>(named(&arrays, "offsets")), offsets);
    assert_eq!(decode::<u8>(named(&arrays, "types")), vec![1u8; n]);
}

#[test]
fn particle_frame_round_trips_in_both_encodings() {
    let dir = temp_dir("vtu-round-trip");
    let s = sample(0.125);
    for (encoding, file) in [(Encoding::Binary, "b.vtu"), (Encoding::Ascii, "a.vtu")] {
        let path = dir.join(file);
        write_particles(&path, &s.frame(), encoding).unwrap();
        check_vtu(&read(&path), &s, encoding);
    }
    assert!(tmp_files(&dir).is_empty());
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn empty_and_large_frames() {
    let dir = temp_dir("vtu-sizes");
    let empty = Spheres {
        time: 0.0,
        positions: vec![],
        radii: vec![],
        velocities: vec![],
        angular_velocities: vec![],
        particle_ids: vec![],
        sphere_ids: vec![],
        materials: vec![],
    };
    // Large enough that every array spans several base64 chunks.
    let n = 20_000;
    let large = Spheres {
        time: 2.5,
        positions: (0..n).map(|i| DVec3::splat(i as f64 * 1e-4)).collect(),
        radii: (0..n).map(|i| 1e-3 + i as f64 * 1e-9).collect(),
        velocities: (0..n).map(|i| DVec3::new(i as f64, -1.0, 0.5)).collect(),
        angular_velocities: vec![DVec3::ZERO; n],
        particle_ids: (0..n as u32).map(|i| i / 3).collect(),
        sphere_ids: (0..n as u32).map(|i| i % 3).collect(),
        materials: (0..n).map(|i| (i % 4) as u16).collect(),
    };
    for encoding in [Encoding::Binary, Encoding::Ascii] {
        for (k, s) in [&empty, &large].into_iter().enumerate() {
            let path = dir.join(format!("f{k}.vtu"));
            write_particles(&path, &s.frame(), encoding).unwrap();
            check_vtu(&read(&path), s, encoding);
        }
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn malformed_frames_are_errors_and_write_nothing() {
    let dir = temp_dir("vtu-malformed");
    let path = dir.join("x.vtu");
    let mut s = sample(1.0);
    s.materials.pop();
    let err = write_particles(&path, &s.frame(), Encoding::Binary).unwrap_err();
    assert_eq!(err.kind(), std::io::ErrorKind::InvalidInput);
    assert!(err.to_string().contains("materials"), "{err}");

    let mut s = sample(f64::NAN);
    assert!(write_particles(&path, &s.frame(), Encoding::Binary).is_err());
    s.time = f64::INFINITY;
    assert!(write_particles(&path, &s.frame(), Encoding::Binary).is_err());

    assert!(!path.exists());
    assert!(tmp_files(&dir).is_empty());
    // A folder that does not exist is an error, not a panic.
    let s = sample(1.0);
    let missing = dir.join("missing/x.vtu");
    assert!(write_particles(missing, &s.frame(), Encoding::Binary).is_err());
    fs::remove_dir_all(&dir).unwrap();
}

/// A unit square in z = 0 (two triangles) and a tetrahedron sharing no vertices.
fn sample_mesh() -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let v = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(0.1, 0.2, 1.0 / 3.0),
    ];
    let t = vec![[0, 1, 2], [0, 2, 3], [0, 1, 4]];
    (v, t)
}

fn check_vtp(xml: &str, v: &[DVec3], t: &[[u32; 3]], wall_id: u32) {
    let r = root(xml);
    assert_eq!(r.attr("type"), "PolyData");
    assert_eq!(r.attr("header_type"), "UInt64");
    let piece = &elements(xml, "Piece")[0];
    assert_eq!(piece.attr("NumberOfPoints"), v.len().to_string());
    assert_eq!(piece.attr("NumberOfPolys"), t.len().to_string());
    for k in ["NumberOfVerts", "NumberOfLines", "NumberOfStrips"] {
        assert_eq!(piece.attr(k), "0");
    }
    assert_eq!(elements(xml, "CellData")[0].attr("Scalars"), "wall_id");
    let arrays = elements(xml, "DataArray");
    assert_eq!(arrays.len(), 4);
    assert_bits_eq(&decode(named(&arrays, "Points")), &flat(v), "Points");
    let conn: Vec<i64> = t.iter().flatten().map(|&i| i as i64).collect();
    assert_eq!(decode::<i64>(named(&arrays, "connectivity")), conn);
    let offsets: Vec<i64> = (1..=t.len() as i64).map(|k| 3 * k).collect();
    assert_eq!(decode::<i64>(named(&arrays, "offsets")), offsets);
    assert_eq!(
        decode::<u32>(named(&arrays, "wall_id")),
        vec![wall_id; t.len()]
    );
}

#[test]
fn surface_round_trips() {
    let dir = temp_dir("vtp");
    let (v, t) = sample_mesh();
    let path = dir.join("s.vtp");
    write_surface(&path, &v, &t).unwrap();
    check_vtp(&read(&path), &v, &t, 0);
    write_surface_with(&path, &v, &t, 42, Encoding::Ascii).unwrap();
    let xml = read(&path);
    assert!(xml.contains("format=\"ascii\""));
    check_vtp(&xml, &v, &t, 42);

    let bad = dir.join("bad.vtp");
    let err = write_surface(&bad, &v, &[[0, 1, 5]]).unwrap_err();
    assert_eq!(err.kind(), std::io::ErrorKind::InvalidInput);
    assert!(!bad.exists());
    assert!(tmp_files(&dir).is_empty());
    fs::remove_dir_all(&dir).unwrap();
}

/// `(timestep, file)` of each `DataSet` in a `.pvd`.
fn pvd_entries(path: &Path) -> Vec<(f64, String)> {
    let xml = read(path);
    let r = root(&xml);
    assert_eq!(r.attr("type"), "Collection");
    elements(&xml, "DataSet")
        .iter()
        .map(|d| {
            assert!(d.body.is_none(), "DataSet is self-closing");
            (
                d.attr("timestep").parse().unwrap(),
                d.attr("file").to_string(),
            )
        })
        .collect()
}

#[test]
fn series_pvd_lists_every_frame() {
    let dir = temp_dir("series");
    let mut series = VtkSeries::create(&dir, "particles").unwrap();
    assert_eq!(series.pvd_path(), dir.join("particles.pvd"));
    assert!(pvd_entries(&series.pvd_path()).is_empty());
    assert!(pvd_entries(&series.walls_pvd_path()).is_empty());

    let times = [0.0, 0.1, 0.1 + 0.2, 1e-3 * 7.0, 12.5];
    let times = [times[0], times[1], times[2], times[2] + times[3], times[4]];
    for (k, &t) in times.iter().enumerate() {
        let s = sample(t);
        let path = series.write_particles(&s.frame()).unwrap();
        assert_eq!(path, dir.join(format!("particles_{k:06}.vtu")));
        check_vtu(&read(&path), &s, Encoding::Binary);

        let entries = pvd_entries(&series.pvd_path());
        assert_eq!(entries.len(), k + 1);
        for (j, (time, file)) in entries.iter().enumerate() {
            assert_eq!(time.to_bits(), times[j].to_bits());
            assert_eq!(*file, format!("particles_{j:06}.vtu"));
            assert!(dir.join(file).is_file());
        }
        assert!(tmp_files(&dir).is_empty());
    }
    assert_eq!(series.frame_count(), times.len());

    // A time that does not advance is rejected and leaves the index as it was.
    let before = fs::read_to_string(series.pvd_path()).unwrap();
    for bad in [12.5, 3.0, f64::NAN] {
        assert!(series.write_particles(&sample(bad).frame()).is_err());
    }
    assert_eq!(fs::read_to_string(series.pvd_path()).unwrap(), before);
    assert!(!dir.join("particles_000005.vtu").exists());

    // Re-creating the series replaces the old index with an empty one, atomically.
    let series = VtkSeries::create(&dir, "particles").unwrap();
    assert!(pvd_entries(&series.pvd_path()).is_empty());
    assert!(tmp_files(&dir).is_empty());
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn series_encoding_and_prefix_rules() {
    let dir = temp_dir("series-prefix");
    for bad in ["", "a/b", "..\\x", "walls", "sp ace", "é"] {
        let err = VtkSeries::create(&dir, bad).unwrap_err();
        assert_eq!(err.kind(), std::io::ErrorKind::InvalidInput, "{bad:?}");
    }
    let mut series = VtkSeries::create(dir.join("nested/out"), "run-1.p")
        .unwrap()
        .with_encoding(Encoding::Ascii);
    let s = sample(0.5);
    let path = series.write_particles(&s.frame()).unwrap();
    check_vtu(&read(&path), &s, Encoding::Ascii);
    fs::remove_dir_all(&dir).unwrap();
}

/// `(index, name, file)` of each block of a `.vtm`.
fn vtm_blocks(path: &Path) -> Vec<(usize, String, Option<String>)> {
    let xml = read(path);
    assert_eq!(root(&xml).attr("type"), "vtkMultiBlockDataSet");
    assert_eq!(root(&xml).attr("version"), "1.0");
    elements(&xml, "DataSet")
        .iter()
        .map(|d| {
            (
                d.attr("index").parse().unwrap(),
                d.attr("name").to_string(),
                d.get("file").map(str::to_string),
            )
        })
        .collect()
}

#[test]
fn walls_are_a_time_series_with_stable_ids() {
    let dir = temp_dir("walls");
    let mut series = VtkSeries::create(&dir, "particles").unwrap();
    let (v, t) = sample_mesh();
    let moved: Vec<DVec3> = v.iter().map(|p| *p + DVec3::Z).collect();

    let vtm0 = series
        .write_walls(0.0, &[("floor", &v, &t), ("gate <1>", &v, &t[..1])])
        .unwrap();
    let vtm1 = series.write_walls(0.5, &[("floor", &moved, &t)]).unwrap();
    let vtm2 = series
        .write_walls(1.0, &[("lid", &v, &t), ("gate <1>", &moved, &t[..1])])
        .unwrap();
    assert_eq!(series.wall_id("floor"), Some(0));
    assert_eq!(series.wall_id("gate <1>"), Some(1));
    assert_eq!(series.wall_id("lid"), Some(2));
    assert_eq!(series.wall_id("nope"), None);

    let entries = pvd_entries(&series.walls_pvd_path());
    let files: Vec<_> = entries.iter().map(|(_, f)| dir.join(f)).collect();
    assert_eq!(files, [vtm0.clone(), vtm1.clone(), vtm2.clone()]);
    let times: Vec<f64> = entries.iter().map(|e| e.0).collect();
    assert_eq!(times, [0.0, 0.5, 1.0]);
    // Particles are a separate collection, untouched by walls.
    assert!(pvd_entries(&series.pvd_path()).is_empty());

    let some = |s: &str| Some(s.to_string());
    assert_eq!(
        vtm_blocks(&vtm0),
        [
            (0, "floor".into(), some("wall_floor_000000.vtp")),
            (1, "gate <1>".into(), some("wall_gate__1__000000.vtp")),
        ]
    );
    assert_eq!(
        vtm_blocks(&vtm1),
        [
            (0, "floor".into(), some("wall_floor_000001.vtp")),
            (1, "gate <1>".into(), None),
        ]
    );
    assert_eq!(
        vtm_blocks(&vtm2),
        [
            (0, "floor".into(), None),
            (1, "gate <1>".into(), some("wall_gate__1__000002.vtp")),
            (2, "lid".into(), some("wall_lid_000002.vtp")),
        ]
    );
    check_vtp(&read(&dir.join("wall_floor_000001.vtp")), &moved, &t, 0);
    check_vtp(
        &read(&dir.join("wall_gate__1__000002.vtp")),
        &moved,
        &t[..1],
        1,
    );
    check_vtp(&read(&dir.join("wall_lid_000002.vtp")), &v, &t, 2);

    // Invalid calls write nothing and leave the index as it was.
    let before = fs::read_to_string(series.walls_pvd_path()).unwrap();
    let dup = series.write_walls(2.0, &[("floor", &v, &t), ("floor", &v, &t)]);
    assert!(dup.is_err());
    let bad_index = series.write_walls(2.0, &[("new", &v, &[[0, 1, 99]])]);
    assert!(bad_index.is_err());
    assert!(series.write_walls(1.0, &[]).is_err());
    assert_eq!(fs::read_to_string(series.walls_pvd_path()).unwrap(), before);
    assert_eq!(series.wall_id("new"), None);
    assert!(!dir.join("walls_000003.vtm").exists());

    // No walls at all is a valid, empty set.
    let vtm3 = series.write_walls(2.0, &[]).unwrap();
    assert_eq!(
        vtm_blocks(&vtm3).iter().filter(|b| b.2.is_some()).count(),
        0
    );
    assert!(tmp_files(&dir).is_empty());
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn wall_file_stems_stay_unique() {
    let dir = temp_dir("walls-stems");
    let mut series = VtkSeries::create(&dir, "p").unwrap();
    let (v, t) = sample_mesh();
    let names = ["a b", "a_b", "a/b", "", "a_b_1"];
    let walls: Vec<WallMesh> = names.iter().map(|&n| (n, &v[..], &t[..])).collect();
    let vtm = series.write_walls(0.0, &walls).unwrap();
    let blocks = vtm_blocks(&vtm);
    let mut files: Vec<String> = blocks.iter().map(|b| b.2.clone().unwrap()).collect();
    for f in &files {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let n = files.len();
    files.sort();
    files.dedup();
    assert_eq!(files.len(), n, "{files:?}");
    let got: Vec<&str> = blocks.iter().map(|b| b.1.as_str()).collect();
    assert_eq!(got, names);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn stl_ascii_round_trips() {
    let dir = temp_dir("stl");
    let (v, t) = sample_mesh();
    let path = dir.join("part.stl");
    write_stl_ascii(&path, "my part", &v, &t).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().map(str::trim).collect();
    assert_eq!(lines[0], "solid my_part");
    assert_eq!(*lines.last().unwrap(), "endsolid my_part");
    assert_eq!(lines.len(), 2 + 7 * t.len());
    let nums = |line: &str, prefix: &str| -> DVec3 {
        let rest = line
            .strip_prefix(prefix)
            .unwrap_or_else(|| panic!("{line}"));
        let x: Vec<f64> = rest
            .split_whitespace()
            .map(|s| s.parse().unwrap())
            .collect();
        DVec3::from_slice(&x)
    };
    for (k, tri) in t.iter().enumerate() {
        let f = &lines[1 + 7 * k..1 + 7 * (k + 1)];
        let n = nums(f[0], "facet normal ");
        let [a, b, c] = tri.map(|i| v[i as usize]);
        assert!((n - (b - a).cross(c - a).normalize()).length() < 1e-15);
        assert_eq!(f[1], "outer loop");
        for (j, &i) in tri.iter().enumerate() {
            let p = nums(f[2 + j], "vertex ");
            assert_eq!(
                p.to_array().map(f64::to_bits),
                v[i as usize].to_array().map(f64::to_bits)
            );
        }
        assert_eq!(&f[5..], ["endloop", "endfacet"]);
    }
    // The square's first triangle is counter-clockwise seen from +z.
    assert_eq!(nums(lines[1], "facet normal "), DVec3::Z);

    let err = write_stl_ascii(dir.join("bad.stl"), "x", &v, &[[7, 0, 1]]).unwrap_err();
    assert_eq!(err.kind(), std::io::ErrorKind::InvalidInput);
    assert!(!dir.join("bad.stl").exists());
    assert!(tmp_files(&dir).is_empty());
    fs::remove_dir_all(&dir).unwrap();
}

/// Optional cross-check with an independent reader: meshio, if the Python interpreter named by
/// `REPOSE_PYTHON` (default `python3`) can import it; ignored by a plain `cargo test` (run it with
/// `-- --ignored` where meshio is installed), and failing when meshio is missing.
#[test]
#[ignore = "needs Python with meshio (pip install meshio; REPOSE_PYTHON names the interpreter)"]
fn meshio_reads_the_vtu() {
    let python = std::env::var("REPOSE_PYTHON").unwrap_or_else(|_| "python3".into());
    let has_meshio = std::process::Command::new(&python)
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        has_meshio,
        "`{python} -c \"import meshio\"` failed (set REPOSE_PYTHON)"
    );
    let dir = temp_dir("meshio");
    let s = sample(0.25);
    let script = "import sys, meshio\n\
        m = meshio.read(sys.argv[1])\n\
        print('cells', ' '.join(f'{c.type}:{len(c.data)}' for c in m.cells))\n\
        print('Points', ' '.join(repr(float(x)) for x in m.points.ravel()))\n\
        for k in ['radius', 'diameter', 'velocity', 'angular_velocity', 'particle_id', \
                  'sphere_id', 'material']:\n    \
            print(k, ' '.join(repr(x) for x in m.point_data[k].ravel().tolist()))\n";
    for (encoding, file) in [(Encoding::Binary, "b.vtu"), (Encoding::Ascii, "a.vtu")] {
        let path = dir.join(file);
        write_particles(&path, &s.frame(), encoding).unwrap();
        let out = std::process::Command::new(&python)
            .args(["-c", script])
            .arg(&path)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "meshio failed on {file}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let field = |name: &str| -> Vec<f64> {
            let line = stdout
                .lines()
                .find(|l| l.split(' ').next() == Some(name))
                .unwrap_or_else(|| panic!("{name} missing in {stdout}"));
            line.split_whitespace()
                .skip(1)
                .map(|x| x.parse().unwrap())
                .collect()
        };
        assert!(stdout.contains("cells vertex:5"), "{stdout}");
        assert_bits_eq(&field("Points"), &flat(&s.positions), "meshio Points");
        assert_bits_eq(&field("radius"), &s.radii, "meshio radius");
        assert_bits_eq(&field("velocity"), &flat(&s.velocities), "meshio velocity");
        let omega = flat(&s.angular_velocities);
        assert_bits_eq(
            &field("angular_velocity"),
            &omega,
            "meshio angular_velocity",
        );
        let ids: Vec<f64> = s.particle_ids.iter().map(|&i| i as f64).collect();
        assert_eq!(field("particle_id"), ids);
        let mats: Vec<f64> = s.materials.iter().map(|&i| i as f64).collect();
        assert_eq!(field("material"), mats);
    }
    fs::remove_dir_all(&dir).unwrap();
}

/// Optional cross-check with VTK's own XML readers (the ones ParaView uses), if the Python
/// interpreter named by `REPOSE_PYTHON` (default `python3`) can import `vtk`. Any error or warning
/// the readers report fails the test. Ignored by a plain `cargo test` (run it with `-- --ignored`
/// where VTK's Python module is installed), and failing when it is missing.
#[test]
#[ignore = "needs Python with vtk (pip install vtk; REPOSE_PYTHON names the interpreter)"]
fn vtk_readers_accept_the_files() {
    let python = std::env::var("REPOSE_PYTHON").unwrap_or_else(|_| "python3".into());
    let has_vtk = std::process::Command::new(&python)
        .args(["-c", "import vtk"])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        has_vtk,
        "`{python} -c \"import vtk\"` failed (set REPOSE_PYTHON)"
    );
    let dir = temp_dir("pyvtk");
    let s = sample(0.25);
    let (v, t) = sample_mesh();
    let mut series = VtkSeries::create(&dir, "particles").unwrap();
    series.write_particles(&s.frame()).unwrap();
    series
        .write_walls(0.25, &[("floor", &v, &t), ("gate", &v, &t[..1])])
        .unwrap();
    series.write_walls(0.5, &[("gate", &v, &t[..1])]).unwrap();
    let ascii = dir.join("ascii.vtu");
    write_particles(&ascii, &s.frame(), Encoding::Ascii).unwrap();

    let script = r#"
import sys, vtk
def read(cls, path):
    r = cls(); events = []
    for ev in ("ErrorEvent", "WarningEvent"):
        r.AddObserver(ev, lambda obj, e: events.append(e))
    r.SetFileName(path); r.Update()
    assert not events and r.GetErrorCode() == 0, (path, events)
    return r.GetOutput()
d = sys.argv[1]
for f in ("particles_000000.vtu", "ascii.vtu"):
    g = read(vtk.vtkXMLUnstructuredGridReader, d + "/" + f)
    pd = g.GetPointData()
    print(f, g.GetNumberOfPoints(), g.GetNumberOfCells(), g.GetCellType(0),
          pd.GetScalars().GetName(), g.GetFieldData().GetArray("TimeValue").GetValue(0))
    print("radius", " ".join(repr(pd.GetArray("radius").GetValue(i)) for i in range(5)))
    pts = g.GetPoints()
    print("Points", " ".join(repr(x) for i in range(5) for x in pts.GetPoint(i)))
    print("particle_id", pd.GetArray("particle_id").GetDataTypeAsString(),
          " ".join(str(int(pd.GetArray("particle_id").GetValue(i))) for i in range(5)))
for f in ("walls_000000.vtm", "walls_000001.vtm"):
    m = read(vtk.vtkXMLMultiBlockDataReader, d + "/" + f)
    blocks = []
    for i in range(m.GetNumberOfBlocks()):
        b = m.GetBlock(i)
        w = None if b is None else int(b.GetCellData().GetArray("wall_id").GetValue(0))
        n = None if b is None else b.GetNumberOfPolys()
        blocks.append(f"{m.GetMetaData(i).Get(vtk.vtkCompositeDataSet.NAME())}:{n}:{w}")
    print(f, " ".join(blocks))
"#;
    let out = std::process::Command::new(&python)
        .args(["-c", script])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "VTK readers failed: {}{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 10, "{stdout}");
    let floats = |line: &str, key: &str| -> Vec<f64> {
        let rest = line
            .strip_prefix(key)
            .unwrap_or_else(|| panic!("{key}: {line}"));
        rest.split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect()
    };
    for (k, file) in ["particles_000000.vtu", "ascii.vtu"].iter().enumerate() {
        let l = &lines[4 * k..4 * k + 4];
        assert_eq!(l[0], format!("{file} 5 5 1 radius 0.25"));
        assert_bits_eq(&floats(l[1], "radius"), &s.radii, "vtk radius");
        assert_bits_eq(&floats(l[2], "Points"), &flat(&s.positions), "vtk Points");
        assert_eq!(l[3], "particle_id unsigned int 7 7 9 9 4294967295");
    }
    assert_eq!(lines[8], "walls_000000.vtm floor:3:0 gate:1:1");
    assert_eq!(lines[9], "walls_000001.vtm floor:None:None gate:1:1");
    fs::remove_dir_all(&dir).unwrap();
}
