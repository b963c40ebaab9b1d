//! The lifting-cylinder test, run: the static angle of repose of the heap a lifted cylinder
//! leaves on its base (the "cylinder lift" test of DEM calibration kits; Grima & Wypych 2011,
//! Roessler & Katterfeld 2018). Phases: fill (the particles placed in the cylinder fall and come
//! to rest), lift (the cylinder rises at `lift_speed` until its rim is above every particle, and
//! is then taken away), settle (the heap comes to rest). Each ends on its event or on its time
//! limit, and the record says which; the heap is then measured by the three methods of
//! [`crate::angle`].

use repose_case::units::rounded;
use std::path::Path;

use repose_case::{CylinderBase, LiftingCylinder};
use repose_dem::glam::DVec3;
use repose_dem::health::Instability;
use repose_dem::stepper::Simulation;
use repose_dem::world::Wall;
use serde_json::{Map, Value, json};

use super::outline::{Outline, number, text};
use super::phases::{
    Phase, PhaseEnd, PhaseObserver, PhaseRecord, Progress, UNFINISHED_PHASE, at_rest, check_steps,
    step_phase, unfinished,
};
use super::terminal as words;
use super::{Report, heap};

/// The names of the phases, in order.
pub const PHASES: [&str; 3] = ["fill", "lift", "settle"];

/// How the test ended.
#[derive(Clone, Debug, PartialEq)]
pub enum CylinderStatus {
    /// All phases ended on their events; the heap is measured.
    Completed,
    /// The fill or the settle ran into its time limit; the heap is measured, with this warning.
    TimeLimit(&'static str),
    /// The lift's time limit or the run's duration came before the rim cleared the particles:
    /// the heap still leans on the cylinder and no angle is reported.
    NotCleared {
        /// What ended the lift.
        ended_by: PhaseEnd,
        /// Component spheres whose top is still above the rim.
        under_rim: usize,
    },
    /// The run's duration came in this phase (the fill or the settle), before the end of the
    /// protocol: no angle is reported.
    Unfinished(&'static str),
    /// The run went unstable.
    Unstable(Instability),
}

impl CylinderStatus {
    /// The status in words for `summary.json`.
    pub fn describe(&self) -> String {
        match self {
            CylinderStatus::Completed => "completed".into(),
            CylinderStatus::TimeLimit(phase) => {
                format!("completed (the {phase} phase ended on its time limit, not at rest)")
            }
            CylinderStatus::NotCleared {
                ended_by,
                under_rim,
            } => {
                let (what, key) = if *ended_by == PhaseEnd::TimeLimit {
                    (
                        "lift_time_limit",
                        "experiment.lifting_cylinder.lift_time_limit",
                    )
                } else {
                    ("the run's duration", "simulation.duration")
                };
                format!(
                    "lift unfinished: {what} came with {under_rim} spheres still reaching above \
                     the cylinder's rim; no angle (raise {key})"
                )
            }
            CylinderStatus::Unfinished(phase) => unfinished(phase, "angle"),
            CylinderStatus::Unstable(e) => format!("unstable: {e}"),
        }
    }

    /// The phase the run's duration cut short, if it did.
    pub fn unfinished_phase(&self) -> Option<&'static str> {
        match self {
            CylinderStatus::Unfinished(phase) => Some(phase),
            CylinderStatus::NotCleared {
                ended_by: PhaseEnd::DurationReached,
                ..
            } => Some(PHASES[1]),
            _ => None,
        }
    }

    /// Whether the heap may be measured.
    pub fn measurable(&self) -> bool {
        matches!(
            self,
            CylinderStatus::Completed | CylinderStatus::TimeLimit(_)
        )
    }
}

/// The result of the phase runner.
#[derive(Clone, Debug, PartialEq)]
pub struct CylinderOutcome {
    pub phases: Vec<PhaseRecord>,
    pub status: CylinderStatus,
    /// How far the cylinder was lifted [m].
    pub lifted_by: f64,
}

/// Component spheres whose top reaches the rim of the cylinder (wall `wall`, lifted by its
/// displacement from z = 0) or above it.
pub fn under_rim(sim: &Simulation, wall: usize) -> usize {
    let rim = sim.world.walls.get(wall).map_or(0.0, |w| w.displacement.z);
    let s = &sim.world.spheres;
    s.position
        .iter()
        .zip(&s.radius)
        .filter(|(p, r)| p.z + **r >= rim)
        .count()
}

/// Steps the phases on `sim` from `progress` up to the run's `duration` [s]; `None` when the
/// observer stopped the test (`progress` then says where), else the outcome.
pub(crate) fn run_from<E>(
    exp: &LiftingCylinder,
    sim: &mut Simulation,
    duration: f64,
    progress: &mut Progress,
    observer: &mut impl PhaseObserver<E>,
) -> Result<Option<CylinderOutcome>, E> {
    let check_steps = check_steps(sim, exp.rest.check_every);
    let rest = exp.rest;
    let wall = exp.cylinder_wall;
    let fill_warning = |progress: &Progress| match progress.records.first() {
        Some(r) if r.ended_by != PhaseEnd::AtRest => CylinderStatus::TimeLimit("fill"),
        _ => CylinderStatus::Completed,
    };
    loop {
        let phase = progress.records.len();
        let Some(&name) = PHASES.get(phase) else {
            let status = fill_warning(progress);
            return Ok(Some(finish(progress, status, sim, exp)));
        };
        if phase == 1
            && progress.current.is_none()
            && let Some(w) = sim.world.walls.get_mut(wall)
        {
            // Start the lift (a checkpoint keeps the wall's velocity from here on); resting
            // particles wake, as the cylinder no longer holds them.
            w.velocity = DVec3::new(0.0, 0.0, exp.lift_speed);
            sim.wake_all();
        }
        type Done<'a> = dyn Fn(&Simulation) -> Option<PhaseEnd> + 'a;
        let (limit, done): (f64, &Done<'_>) = match phase {
            // 1. Fill: every particle inserted, and at rest in the cylinder.
            0 => (exp.fill_time_limit, &|sim: &Simulation| {
                let inserted = sim.factories.iter().all(|f| f.is_done());
                (inserted && at_rest(sim, &rest)).then_some(PhaseEnd::AtRest)
            }),
            // 2. Lift: until the rim is above every particle.
            1 => (exp.lift_time_limit, &|sim: &Simulation| {
                (under_rim(sim, wall) == 0).then_some(PhaseEnd::Cleared)
            }),
            // 3. The heap comes to rest.
            _ => (exp.settle_time_limit, &|sim: &Simulation| {
                at_rest(sim, &rest).then_some(PhaseEnd::AtRest)
            }),
        };
        let step = Phase {
            name,
            check_steps,
            limit,
            duration,
            done,
            sample: None,
        };
        let Some(ended) = step_phase(sim, progress, &step, observer)? else {
            return Ok(None);
        };
        let why = match ended {
            Err(e) => {
                return Ok(Some(finish(
                    progress,
                    CylinderStatus::Unstable(e),
                    sim,
                    exp,
                )));
            }
            Ok(why) => why,
        };
        if phase == 1 {
            take_away(sim, wall, why == PhaseEnd::Cleared);
        }
        let stop = match (phase, why) {
            (0 | 2, PhaseEnd::DurationReached) => Some(CylinderStatus::Unfinished(name)),
            (0, _) | (1, PhaseEnd::Cleared) => None,
            (1, why) => Some(CylinderStatus::NotCleared {
                ended_by: why,
                under_rim: under_rim(sim, wall),
            }),
            (_, why) => Some(match fill_warning(progress) {
                CylinderStatus::Completed if why != PhaseEnd::AtRest => {
                    CylinderStatus::TimeLimit("settle")
                }
                status => status,
            }),
        };
        if let Some(status) = stop {
            return Ok(Some(finish(progress, status, sim, exp)));
        }
    }
}

/// Stops the cylinder at the end of the lift and, when it is clear of the particles, takes it
/// away.
fn take_away(sim: &mut Simulation, wall: usize, clear: bool) {
    if let Some(w) = sim.world.walls.get_mut(wall) {
        w.velocity = DVec3::ZERO;
    }
    if clear {
        sim.remove_wall(wall);
    }
}

fn finish(
    progress: &Progress,
    status: CylinderStatus,
    sim: &Simulation,
    exp: &LiftingCylinder,
) -> CylinderOutcome {
    CylinderOutcome {
        phases: progress.records.clone(),
        status,
        lifted_by: sim
            .world
            .walls
            .get(exp.cylinder_wall)
            .map_or(0.0, |w| w.displacement.z),
    }
}

/// A base in the case file's words.
fn base_name(base: CylinderBase) -> &'static str {
    match base {
        CylinderBase::Plate => "plate",
        CylinderBase::Floor => "floor",
    }
}

/// Measures the heap (every body left) when the test allows, draws it, and writes the
/// `experiment` object of `summary.json`.
pub(crate) fn report(
    exp: &LiftingCylinder,
    outcome: &CylinderOutcome,
    sim: &Simulation,
    out_dir: &Path,
    case_name: &str,
) -> Result<Report, String> {
    let measured = if outcome.status.measurable() {
        heap::measure(sim, f64::INFINITY, exp.plate_radius)
    } else {
        Err(outcome.status.describe())
    };
    let mut pictures = Vec::new();
    if let Ok(m) = &measured {
        let title = format!(
            "{case_name} — lifting cylinder {:.0} mm at {:.0} mm/s",
            2e3 * exp.cylinder_radius,
            exp.lift_speed * 1e3
        );
        pictures = heap::picture(m, out_dir, &title)?;
    }
    let inserted: usize = sim.factories.iter().map(|f| f.report().inserted).sum();
    let fell_off: usize = sim.sinks.iter().map(|s| s.report().deleted).sum();
    let mut v = json!({
        "kind": "lifting_cylinder",
        "status": outcome.status.describe(),
        "base": base_name(exp.base),
        "cylinder_diameter": 2.0 * exp.cylinder_radius,
        "cylinder_height": exp.cylinder_height,
        "lift_speed": exp.lift_speed,
        "lifted_by": outcome.lifted_by,
        "phases": heap::phases_json(&outcome.phases),
        "particles": {
            "inserted": inserted,
            "fell_off_the_base": fell_off,
            "in_heap": sim.world.bodies.len(),
        },
    });
    if exp.base == CylinderBase::Plate {
        v["plate_radius"] = json!(exp.plate_radius);
    }
    heap::add_to_summary(&mut v, &measured);
    if let Some(phase) = outcome.status.unfinished_phase() {
        v[UNFINISHED_PHASE] = json!(phase);
    }
    let mut responses = Map::new();
    responses.insert(
        "angle_of_repose_deg".into(),
        measured
            .as_ref()
            .map_or(Value::Null, |m| json!(m.measurement.primary.angle_deg)),
    );
    Ok(Report {
        summary: v,
        responses,
        pictures,
    })
}

/// The apparatus in words for `repose check`.
pub(crate) fn describe(e: &LiftingCylinder, walls: &[Wall], duration: f64) -> Vec<String> {
    let mm = |x: f64| format!("{:.1} mm", x * 1e3);
    let wall = |i: usize| walls.get(i).map_or("?", |w| w.name.as_str());
    let base = match e.base {
        CylinderBase::Plate => format!("plate of radius {}", mm(e.plate_radius)),
        CylinderBase::Floor => "floor (the plane z = 0)".to_string(),
    };
    vec![
        "  experiment lifting_cylinder (z = 0 is the base surface):".to_string(),
        format!("    base: {base} (wall {})", wall(e.base_wall)),
        format!(
            "    cylinder: radius {} from z = 0 to {} (wall {}), lifted at {} mm/s once the fill \
             is at rest, taken away when its rim is above every particle",
            mm(e.cylinder_radius),
            mm(e.cylinder_height),
            wall(e.cylinder_wall),
            e.lift_speed * 1e3
        ),
        match e.rate {
            Some(r) => format!(
                "    fill: {} particles made inside the cylinder at {r} per second from t = 0",
                e.count
            ),
            None => format!(
                "    fill: {} particles placed at once inside the cylinder at t = 0",
                e.count
            ),
        },
        format!(
            "    sink: bodies below z = {}; at rest: kinetic energy < {:e} J/kg and speed < {} m/s, checked every {} s",
            mm(e.sink_z),
            e.rest.kinetic_energy_per_mass,
            e.rest.max_speed,
            e.rest.check_every
        ),
        format!(
            "    time limits: fill {} s, lift {} s, settle {} s (duration {} s)",
            rounded(e.fill_time_limit),
            rounded(e.lift_time_limit),
            rounded(e.settle_time_limit),
            rounded(duration)
        ),
    ]
}

/// The responses the test writes at the top level of `summary.json`.
pub const RESPONSES: [super::outline::Response; 1] = [super::outline::Response {
    key: "angle_of_repose_deg",
    label: "angle of repose [°]",
}];

/// The outline of what [`report`] writes (`super::outline`).
pub(crate) fn outline(exp: &LiftingCylinder) -> Outline {
    let n = number();
    let mut v = json!({
        "kind": text(), "status": text(), "base": text(), "cylinder_diameter": n,
        "cylinder_height": n, "lift_speed": n, "lifted_by": n,
        "phases": heap::phases_outline(),
        "particles": { "inserted": n, "fell_off_the_base": n, "in_heap": n },
    });
    if exp.base == CylinderBase::Plate {
        v["plate_radius"] = number();
    }
    heap::add_to_outline(&mut v);
    v[UNFINISHED_PHASE] = text();
    Outline::new(v, &RESPONSES)
}

/// The result in words for the terminal, from what [`report`] wrote into `e`.
pub(crate) fn result_lines(e: &Value, out_dir: &Path) -> Vec<String> {
    let p = &e["particles"];
    let mut lines = vec![
        format!("lifting cylinder: {}", words::text(&e["status"])),
        format!(
            "  particles: {} inserted, {} in the heap, {} rolled off; cylinder lifted {:.1} mm",
            p["inserted"],
            p["in_heap"],
            p["fell_off_the_base"],
            words::number(&e["lifted_by"]) * 1e3
        ),
    ];
    lines.extend(words::phase_lines(e));
    lines.extend(heap::result_lines(e, out_dir));
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lines `repose run` printed for the lifting cylinder before they moved here, for a
    /// measured heap: the status, the counts, a line per phase, the three angles, the picture.
    #[test]
    fn a_measured_heap_prints_its_angles_and_picture() {
        let method = |a: f64, s: f64| json!({ "angle_deg": a, "spread_deg": s });
        let e = json!({
            "status": "completed", "lifted_by": 0.0145,
            "particles": { "inserted": 400, "in_heap": 398, "fell_off_the_base": 2 },
            "phases": [
                { "phase": "fill", "start": 0.0, "end": 0.21, "ended_by": "at rest", "wall_time": 0.3 },
                { "phase": "lift", "start": 0.21, "end": 0.499, "ended_by": "clear of the particles", "wall_time": 0.5 },
            ],
            "angle_of_repose_deg": 23.7,
            "methods": {
                "height_base": method(23.7, 0.0), "surface_fit": method(22.3, 6.5),
                "silhouette": method(27.6, 5.7),
            },
        });
        assert_eq!(
            result_lines(&e, Path::new("/out")),
            [
                "lifting cylinder: completed",
                "  particles: 400 inserted, 398 in the heap, 2 rolled off; cylinder lifted 14.5 mm",
                "  fill      0.000 s to 0.210 s, ended by at rest (0.3 s wall)",
                "  lift      0.210 s to 0.499 s, ended by clear of the particles (0.5 s wall)",
                "angle of repose: 23.7° (height/base, the paper's method)",
                "  height/base 23.7° ± 0.0°",
                "  surface fit 22.3° ± 6.5°",
                "  silhouette  27.6° ± 5.7°",
                "picture: /out/pile.png",
            ]
        );
        let e = json!({ "status": "unstable: NaN", "particles": {}, "angle_of_repose_deg": null });
        assert_eq!(
            result_lines(&e, Path::new("/out")).last().unwrap(),
            "no angle: the pile could not be measured"
        );
    }
}
