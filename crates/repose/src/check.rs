//! `repose check`: what a case derives, without running it.

use std::fmt::Write;

use repose_case::Case;
use repose_dem::walls::WallGeometry;

/// Bytes of memory per component sphere in the time loop, measured on the dense-column
/// benchmark (sphere and body stores, about 3 candidate pairs per sphere with history and result
/// buffers, neighbour grid); see docs/performance.md.
const BYTES_PER_SPHERE: f64 = 900.0;

/// The report `repose check` prints.
pub fn report(case: &Case) -> String {
    let w = &case.world;
    let mut out = String::new();
    let _ = writeln!(out, "case {}", case.name);
    let _ = writeln!(
        out,
        "  particles {}  spheres {}  shapes {}  materials {}  walls {}",
        w.bodies.len(),
        w.spheres.len(),
        w.shapes.len(),
        w.materials.len(),
        w.walls.len()
    );
    let _ = writeln!(
        out,
        "  simulated time {:.6} s, seed {}",
        case.duration, case.seed
    );
    for r in &case.rayleigh_times {
        let _ = writeln!(
            out,
            "  Rayleigh time of {} (smallest sphere R = {:.4} mm): {:.4e} s",
            r.material,
            r.radius * 1e3,
            r.time
        );
    }
    let _ = writeln!(
        out,
        "  time step {:.4e} s = {:.3} x the smallest Rayleigh time{}; {} steps",
        case.settings.time_step,
        case.time_step_rayleigh_fraction,
        if case.time_step_auto {
            format!(" (auto, fraction {})", case.time_step_fraction)
        } else {
            String::new()
        },
        (case.duration / case.settings.time_step - 1e-9).ceil() as u64
    );
    let _ = writeln!(
        out,
        "  neighbour skin {:.4} mm, instability at overlap > {:.0} % of a radius",
        case.settings.skin * 1e3,
        100.0 * case.settings.max_overlap_fraction
    );
    let m = crate::run::model_summary(&w.model);
    let _ = writeln!(
        out,
        "  contact: {} normal, {} tangential, {} rolling (omega {}, lever {}, |F_n| {})",
        m.normal, m.tangential, m.rolling, m.rolling_omega, m.rolling_lever, m.rolling_normal_force
    );
    for wall in &w.walls {
        let kind = match &wall.geometry {
            WallGeometry::Plane(_) => "plane".to_string(),
            WallGeometry::Disk(d) => format!("disk, radius {:.4} m", d.radius()),
            WallGeometry::Cylinder(c) => {
                format!(
                    "cylinder, radius {:.4} m, length {:.4} m",
                    c.radius(),
                    c.length()
                )
            }
            WallGeometry::Cone(c) => format!(
                "cone, radii {:.4} m to {:.4} m over {:.4} m",
                c.radius_bottom(),
                c.radius_top(),
                c.length()
            ),
            WallGeometry::Mesh(m) => format!("mesh, {} triangles", m.triangles().len()),
        };
        let _ = writeln!(
            out,
            "  wall {} ({}), material {}",
            wall.name, kind, w.materials[wall.material.0 as usize].name
        );
    }
    let _ = writeln!(
        out,
        "  estimated memory {:.1} MB",
        BYTES_PER_SPHERE * w.spheres.len() as f64 / 1e6
    );
    for warning in &case.warnings {
        let _ = writeln!(out, "  warning: {warning}");
    }
    out
}
