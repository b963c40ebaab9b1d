//! `repose check`: what a case derives, without running it.

use std::fmt::Write;

use glam::DVec3;
use repose_case::Case;
use repose_dem::factory::Insertion;
use repose_dem::region::Region;
use repose_dem::sink::SinkRule;
use repose_dem::walls::{Side, WallGeometry};
use repose_lab::experiment::LabTest;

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
        "  simulated time {} s, seed {}",
        num(case.duration),
        case.seed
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
        crate::facts::steps_for(case.duration, case.settings.time_step)
    );
    let _ = writeln!(
        out,
        "  neighbour skin {:.4} mm, instability at overlap > {:.0} % of a radius, {}",
        case.settings.skin * 1e3,
        100.0 * case.settings.max_overlap_fraction,
        match case.settings.sort_every {
            0 => "no spatial sort".to_string(),
            n => format!("spatial sort every {n} steps"),
        }
    );
    if let Some(r) = &case.settings.resting {
        let _ = writeln!(
            out,
            "  resting particles: at rest after {} steps ({:.4} s) slower than {:.4} m/s, woken \
             above {:.4} m/s (docs/case-file.md, \"Resting particles\")",
            r.steps,
            f64::from(r.steps) * case.settings.time_step,
            r.speed,
            r.wake_speed
        );
    }
    let m = crate::run::model_summary(&w.model);
    let _ = writeln!(
        out,
        "  contact: {} normal, {} tangential, {} rolling (omega {}, lever {}, |F_n| {})",
        m.normal, m.tangential, m.rolling, m.rolling_omega, m.rolling_lever, m.rolling_normal_force
    );
    for shape in &w.shapes {
        if shape.spheres.len() > 1 {
            let _ = writeln!(
                out,
                "  shape {}: {} spheres, smallest R = {:.4} mm, {:.4} mm across, mass volume {:.2} mm^3",
                shape.name,
                shape.spheres.len(),
                shape.min_radius() * 1e3,
                2.0 * shape.bounding_radius() * 1e3,
                shape.volume * 1e9
            );
        }
    }
    for wall in &w.walls {
        let kind = match &wall.geometry {
            WallGeometry::Plane(p) => format!(
                "plane through {} m, normal {}",
                vector(p.point()),
                vector(p.normal())
            ),
            WallGeometry::Disk(d) => format!(
                "disk, radius {:.4} m, centre {} m, normal {}",
                d.radius(),
                vector(d.centre()),
                vector(d.normal())
            ),
            WallGeometry::Cylinder(c) => format!(
                "cylinder, radius {:.4} m, length {:.4} m from {} m along {}, side {}",
                c.radius(),
                c.length(),
                vector(c.base_centre()),
                vector(c.axis()),
                side(c.side())
            ),
            WallGeometry::Cone(c) => format!(
                "cone, radii {:.4} m to {:.4} m over {:.4} m from {} m along {}, side {}",
                c.radius_bottom(),
                c.radius_top(),
                c.length(),
                vector(c.base_centre()),
                vector(c.axis()),
                side(c.side())
            ),
            WallGeometry::Mesh(m) => format!("mesh, {} triangles", m.triangles().len()),
        };
        let _ = writeln!(
            out,
            "  wall {} ({}), material {}",
            wall.name, kind, w.materials[wall.material.0 as usize].name
        );
    }
    for ((f, name), &insertable) in case
        .factories
        .iter()
        .zip(&case.factory_names)
        .zip(&case.factory_insertable)
    {
        let spec = f.spec();
        let when = match spec.insertion {
            Insertion::AllAtOnce { at } => format!("all at t = {} s", num(at)),
            Insertion::Rate { per_second, start } => {
                format!("{} per second from t = {} s", num(per_second), num(start))
            }
        };
        let shapes: Vec<&str> = spec
            .shapes
            .iter()
            .map(|c| w.shapes[c.shape.0 as usize].name.as_str())
            .collect();
        let _ = writeln!(
            out,
            "  factory {name}: {} particles{} ({}), {when}, in {}{}",
            spec.count,
            if insertable < spec.count {
                format!(", of which {insertable} can be inserted within the duration")
            } else {
                String::new()
            },
            shapes.join(", "),
            region(&spec.region),
            if spec.avoid_walls {
                ", clear of the walls"
            } else {
                ""
            }
        );
    }
    for (s, name) in case.sinks.iter().zip(&case.sink_names) {
        let rule = match s.rule() {
            SinkRule::BelowPlane { point, normal } => format!(
                "deletes bodies behind the plane through {} m, normal {}",
                vector(*point),
                vector(*normal)
            ),
            SinkRule::Outside(r) => format!("deletes bodies outside {}", region(r)),
            SinkRule::Inside(r) => format!("deletes bodies inside {}", region(r)),
        };
        let _ = writeln!(out, "  sink {name}: {rule}");
    }
    if let Some(e) = &case.experiment {
        for line in e.describe(&w.walls, case.duration) {
            let _ = writeln!(out, "{line}");
        }
    }
    // The estimate the case was checked against the memory available with: the bodies the
    // factories can insert within the duration, at the mean spheres per body of their mixes.
    let m = &case.memory;
    let _ = writeln!(
        out,
        "  estimated memory {:.1} MB{}{}",
        m.bytes as f64 / 1e6,
        match repose_case::memory::available() {
            Some(a) => format!(" of {:.1} MB available", a.bytes as f64 / 1e6),
            None => String::new(),
        },
        if m.spheres_inserted > 0.0 {
            format!(
                " (with the {:.0} spheres the factories can insert)",
                m.spheres_inserted
            )
        } else {
            String::new()
        }
    );
    for warning in &case.warnings {
        let _ = writeln!(out, "  warning: {warning}");
    }
    out
}

/// A value as the case would write it, to six significant digits
/// ([`repose_case::units::rounded`]).
pub fn num(x: f64) -> String {
    repose_case::units::rounded(x)
}

fn vector(v: DVec3) -> String {
    format!("[{:.4}, {:.4}, {:.4}]", v.x, v.y, v.z)
}

fn side(s: Side) -> &'static str {
    match s {
        Side::Inner => "inner",
        Side::Outer => "outer",
        Side::Both => "both",
    }
}

fn region(r: &Region) -> String {
    match r {
        Region::Cylinder {
            base_centre,
            axis,
            radius,
            length,
        } => format!(
            "the cylinder of radius {radius:.4} m and length {length:.4} m from {} m along {}",
            vector(*base_centre),
            vector(*axis)
        ),
        Region::Box { min, max } => {
            format!("the box from {} m to {} m", vector(*min), vector(*max))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::num;

    /// `repose check` printed `0.8999999999999999 s` for a time the case gave as 0.9 s less
    /// arithmetic: values print to six significant digits.
    #[test]
    fn values_print_rounded() {
        assert_eq!(num(0.3 * 3.0), "0.9");
        assert_eq!(num(0.1 + 0.2), "0.3");
        assert_eq!(num(2000.0), "2000");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(1.234_567_89e-7), "1.23457e-7");
        assert_eq!(num(3.0e12), "3e12");
        assert_eq!(num(-0.25), "-0.25");
    }
}
