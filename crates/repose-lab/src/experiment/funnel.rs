//! The funnel piling test, run: the phases of the test (the paper's §2.2 and §2.3.2): fill the blocked funnel
//! from the generator, wait until its content is at rest, remove the gate, let the funnel
//! discharge onto the base, wait until the pile is at rest. Each phase ends on a detected event or
//! on its time limit, and the record says which.

use repose_case::units::rounded;
use std::path::Path;

use repose_case::{Base, FunnelRepose, RestCriterion};
use repose_dem::glam::DVec3;
use repose_dem::world::Wall;
use serde_json::{Map, Value, json};

use super::outline::{Outline, number, text};
use super::terminal as words;
use super::{Report, heap};
use repose_dem::health::Instability;
use repose_dem::stepper::Simulation;

use super::phases::{
    Phase, PhaseEnd, PhaseObserver, PhaseRecord, Progress, UNFINISHED_PHASE, at_rest, check_steps,
    step_phase, unfinished,
};

/// What the phase runner needs to know about the apparatus.
#[derive(Clone, Debug, PartialEq)]
pub struct FunnelPhases {
    /// Index of the gate wall in `world.walls`.
    pub gate_wall: usize,
    /// Height of the funnel outlet above the base [m].
    pub outlet_z: f64,
    /// Radius of the funnel outlet [m].
    pub outlet_radius: f64,
    /// Rest criterion for the end of filling and of piling.
    pub rest: RestCriterion,
    /// Longest filling phase (insertion plus settling in the funnel) [s].
    pub fill_time_limit: f64,
    /// Longest discharge [s].
    pub discharge_time_limit: f64,
    /// Longest settling of the pile after the discharge [s].
    pub settle_time_limit: f64,
    /// Upper bound on the simulated time of the whole test [s].
    pub duration: f64,
}

/// How the test ended.
#[derive(Clone, Debug, PartialEq)]
pub enum FunnelStatus {
    /// All phases ended on their events; the pile can be measured.
    Completed,
    /// A phase ran into its time limit; the pile is measured, with this warning.
    TimeLimit(&'static str),
    /// The pile grew up to the funnel outlet and the flow stopped (the paper's pellet base below
    /// 100 mm): no angle is reported.
    PileReachedOutlet,
    /// Pellets stayed in the funnel although the pile is below the outlet: an arch blocked it.
    Jammed,
    /// The discharge was still going (pellets in the funnel, not at rest) when its time limit or
    /// the run's duration came: no angle is reported.
    DischargeUnfinished {
        /// What ended it: the discharge's time limit or the run's duration.
        ended_by: PhaseEnd,
        /// Pellets still above the outlet.
        in_funnel: usize,
    },
    /// The run's duration came in this phase (the fill or the settle), before the end of the
    /// protocol: no angle is reported.
    Unfinished(&'static str),
    /// The run went unstable.
    Unstable(Instability),
}

impl FunnelStatus {
    /// The status in words for `summary.json`.
    pub fn describe(&self) -> String {
        match self {
            FunnelStatus::Completed => "completed".into(),
            FunnelStatus::TimeLimit(phase) => {
                format!("completed (the {phase} phase ended on its time limit, not at rest)")
            }
            FunnelStatus::PileReachedOutlet => "pile reached the funnel outlet: the flow stopped \
                and no angle can be measured (as in the paper's pellet base below 100 mm)"
                .into(),
            FunnelStatus::Jammed => {
                "the funnel outlet jammed: pellets stayed in the funnel above a pile that does not \
                 reach it"
                    .into()
            }
            FunnelStatus::DischargeUnfinished {
                ended_by,
                in_funnel,
            } => {
                let (what, key) = if *ended_by == PhaseEnd::TimeLimit {
                    (
                        "discharge_time_limit",
                        "experiment.funnel_repose.discharge_time_limit",
                    )
                } else {
                    ("the run's duration", "simulation.duration")
                };
                format!(
                    "discharge unfinished: {what} came with {in_funnel} pellets still in the \
                     funnel, not at rest (so not a jam); no angle (raise {key})"
                )
            }
            FunnelStatus::Unfinished(phase) => unfinished(phase, "angle"),
            FunnelStatus::Unstable(e) => format!("unstable: {e}"),
        }
    }

    /// The phase the run's duration cut short, if it did.
    pub fn unfinished_phase(&self) -> Option<&'static str> {
        match self {
            FunnelStatus::Unfinished(phase) => Some(phase),
            FunnelStatus::DischargeUnfinished {
                ended_by: PhaseEnd::DurationReached,
                ..
            } => Some(PHASES[1]),
            _ => None,
        }
    }

    /// Whether the pile may be measured.
    pub fn measurable(&self) -> bool {
        matches!(self, FunnelStatus::Completed | FunnelStatus::TimeLimit(_))
    }
}

/// The result of the phase runner.
#[derive(Clone, Debug, PartialEq)]
pub struct FunnelOutcome {
    pub phases: Vec<PhaseRecord>,
    pub status: FunnelStatus,
    /// Bodies still above the outlet at the end.
    pub left_in_funnel: usize,
}

/// Bodies whose centre is above the funnel outlet.
pub fn in_funnel(sim: &Simulation, outlet_z: f64) -> usize {
    sim.world
        .bodies
        .position
        .iter()
        .filter(|p| p.z > outlet_z)
        .count()
}

/// Whether the pile reached the outlet when the flow stopped.
fn pile_at_outlet(sim: &Simulation, phases: &FunnelPhases) -> bool {
    let s = &sim.world.spheres;
    stack_reaches(
        &s.position,
        &s.radius,
        phases.outlet_z,
        phases.outlet_radius,
    )
}

/// Whether the spheres below a plane at `outlet_z` within `outlet_radius` (plus their radius)
/// of the vertical axis form one unbroken stack from the lowest of them up to within three
/// radii of the plane: the pile itself blocks the outlet. An arch that jams the outlet hangs
/// from it with spheres just below the plane too, but above a gap to the pile's top: a gap
/// between successive heights in the column wider than the largest sphere's diameter ends the
/// stack there.
fn stack_reaches(positions: &[DVec3], radii: &[f64], outlet_z: f64, outlet_radius: f64) -> bool {
    let mut column: Vec<(f64, f64)> = positions
        .iter()
        .zip(radii)
        .filter(|(p, r)| {
            p.z <= outlet_z && DVec3::new(p.x, p.y, 0.0).length() <= outlet_radius + **r
        })
        .map(|(p, r)| (p.z, *r))
        .collect();
    column.sort_by(|a, b| a.0.total_cmp(&b.0));
    let largest = column.iter().map(|c| c.1).fold(0.0, f64::max);
    let mut top = None;
    for (z, r) in column {
        match top {
            Some((t, _)) if z - t > 2.0 * largest => break,
            _ => top = Some((z, r)),
        }
    }
    top.is_some_and(|(z, r)| z + 3.0 * r >= outlet_z)
}

/// The names of the phases, in order.
pub const PHASES: [&str; 3] = ["fill", "discharge", "settle"];

/// Runs the phases on `sim` from `progress` (the default: from the start): the same steps, in
/// the same order, whether or not the test was stopped and continued on the way. Returns `None`
/// when the observer stopped it (`progress` then says where), else the outcome.
pub fn run_from<E>(
    sim: &mut Simulation,
    phases: &FunnelPhases,
    progress: &mut Progress,
    observer: &mut impl PhaseObserver<E>,
) -> Result<Option<FunnelOutcome>, E> {
    let check_steps = check_steps(sim, phases.rest.check_every);
    let rest = phases.rest;
    let outlet_z = phases.outlet_z;
    // A fill that ran into its time limit: the pile is measured with this warning.
    let fill_warning = |progress: &Progress| match progress.records.first() {
        Some(r) if r.ended_by != PhaseEnd::AtRest => FunnelStatus::TimeLimit("fill"),
        _ => FunnelStatus::Completed,
    };
    loop {
        let phase = progress.records.len();
        let Some(&name) = PHASES.get(phase) else {
            // All three phases are done (a test stopped right after its last step).
            let status = fill_warning(progress);
            return Ok(Some(finish(progress.records.clone(), status, sim, phases)));
        };
        if phase == 1 && progress.current.is_none() {
            // Open the outlet.
            sim.remove_wall(phases.gate_wall);
        }
        type Done<'a> = dyn Fn(&Simulation) -> Option<PhaseEnd> + 'a;
        let (limit, done): (f64, &Done<'_>) = match phase {
            // 1. Fill: every pellet inserted, and the funnel's content at rest.
            0 => (phases.fill_time_limit, &|sim: &Simulation| {
                let inserted = sim.factories.iter().all(|f| f.is_done());
                (inserted && at_rest(sim, &rest)).then_some(PhaseEnd::AtRest)
            }),
            // 2. Discharge: until the funnel is empty, or the flow has stopped.
            1 => (phases.discharge_time_limit, &|sim: &Simulation| {
                if in_funnel(sim, outlet_z) == 0 {
                    return Some(PhaseEnd::FunnelEmpty);
                }
                at_rest(sim, &rest).then_some(PhaseEnd::FlowStopped)
            }),
            // 3. The pile comes to rest.
            _ => (phases.settle_time_limit, &|sim: &Simulation| {
                at_rest(sim, &rest).then_some(PhaseEnd::AtRest)
            }),
        };
        let step = Phase {
            name,
            check_steps,
            limit,
            duration: phases.duration,
            done,
            sample: None,
        };
        let Some(ended) = step_phase(sim, progress, &step, observer)? else {
            return Ok(None);
        };
        let why = match ended {
            Err(e) => {
                let records = progress.records.clone();
                return Ok(Some(finish(
                    records,
                    FunnelStatus::Unstable(e),
                    sim,
                    phases,
                )));
            }
            Ok(why) => why,
        };
        let stop = match (phase, why) {
            (0 | 2, PhaseEnd::DurationReached) => Some(FunnelStatus::Unfinished(name)),
            (1, PhaseEnd::FunnelEmpty) | (0, _) => None,
            (1, PhaseEnd::FlowStopped) => Some(if pile_at_outlet(sim, phases) {
                FunnelStatus::PileReachedOutlet
            } else {
                FunnelStatus::Jammed
            }),
            (1, why) => Some(FunnelStatus::DischargeUnfinished {
                ended_by: why,
                in_funnel: in_funnel(sim, outlet_z),
            }),
            (_, why) => {
                let status = match fill_warning(progress) {
                    FunnelStatus::Completed if why != PhaseEnd::AtRest => {
                        FunnelStatus::TimeLimit("settle")
                    }
                    status => status,
                };
                Some(status)
            }
        };
        if let Some(status) = stop {
            return Ok(Some(finish(progress.records.clone(), status, sim, phases)));
        }
    }
}

fn finish(
    phases: Vec<PhaseRecord>,
    status: FunnelStatus,
    sim: &Simulation,
    p: &FunnelPhases,
) -> FunnelOutcome {
    FunnelOutcome {
        phases,
        status,
        left_in_funnel: in_funnel(sim, p.outlet_z),
    }
}

/// The phase runner's view of the apparatus, up to the run's `duration` [s].
pub fn phases(exp: &FunnelRepose, duration: f64) -> FunnelPhases {
    FunnelPhases {
        gate_wall: exp.gate_wall,
        outlet_z: exp.outlet_z,
        outlet_radius: exp.funnel_outlet_radius,
        rest: exp.rest,
        fill_time_limit: exp.fill_time_limit,
        discharge_time_limit: exp.discharge_time_limit,
        settle_time_limit: exp.settle_time_limit,
        duration,
    }
}

/// Measures the pile on the base (the bodies below the funnel outlet) when the test allows,
/// draws it, and writes the `experiment` object of `summary.json`.
pub(crate) fn report(
    exp: &FunnelRepose,
    outcome: &FunnelOutcome,
    sim: &Simulation,
    out_dir: &Path,
    case_name: &str,
) -> Result<Report, String> {
    let measured = if outcome.status.measurable() {
        heap::measure(sim, exp.outlet_z, exp.plate_radius)
    } else {
        Err(outcome.status.describe())
    };
    let mut pictures = Vec::new();
    if let Ok(m) = &measured {
        let title = format!("{case_name} — drop height {:.0} mm", exp.drop_height * 1e3);
        pictures = heap::picture(m, out_dir, &title)?;
    }
    let inserted: usize = sim.factories.iter().map(|f| f.report().inserted).sum();
    let fell_off: usize = sim.sinks.iter().map(|s| s.report().deleted).sum();
    let mut v = json!({
        "kind": "funnel_repose",
        "status": outcome.status.describe(),
        "base": base_name(exp.base),
        "drop_height": exp.drop_height,
        "plate_radius": exp.plate_radius,
        "phases": heap::phases_json(&outcome.phases),
        "particles": {
            "inserted": inserted,
            "fell_off_the_base": fell_off,
            "left_in_funnel": outcome.left_in_funnel,
            "on_base": sim.world.bodies.len() - outcome.left_in_funnel,
        },
    });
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

/// A base in the case file's words.
pub(crate) fn base_name(base: Base) -> &'static str {
    match base {
        Base::Plate => "plate",
        Base::PelletBed => "pellet-bed",
    }
}

/// The apparatus in words for `repose check`.
pub(crate) fn describe(e: &FunnelRepose, walls: &[Wall], duration: f64) -> Vec<String> {
    let mm = |x: f64| format!("{:.1} mm", x * 1e3);
    let base = match e.base {
        Base::Plate => format!("plate of radius {}", mm(e.plate_radius)),
        Base::PelletBed => format!(
            "pellet bed: container of radius {} with a {} border",
            mm(e.plate_radius),
            mm(e.border_height)
        ),
    };
    let wall = |i: usize| walls.get(i).map_or("?", |w| w.name.as_str());
    vec![
        "  experiment funnel_repose (z = 0 is the base surface):".to_string(),
        format!(
            "    base: {base} at z = 0 (walls {})",
            e.base_walls
                .iter()
                .map(|&i| wall(i))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        format!(
            "    funnel: outlet radius {} at z = {} (drop height), inlet radius {} at z = {}, \
             cone {} high{} (wall {})",
            mm(e.funnel_outlet_radius),
            mm(e.outlet_z),
            mm(e.funnel_inlet_radius),
            mm(e.inlet_z),
            mm(e.funnel_height),
            if e.outlet_tube_length > 0.0 {
                format!(" above a {} outlet tube", mm(e.outlet_tube_length))
            } else {
                String::new()
            },
            wall(e.funnel_wall)
        ),
        format!(
            "    gate: disk of radius {} at z = {} (wall {}, opened by the orchestrator)",
            mm(e.gate_radius),
            mm(e.outlet_z),
            wall(e.gate_wall)
        ),
        format!(
            "    generator: cylinder of radius {} from z = {} to {}, {} pellets at {} per second",
            mm(e.generator_radius),
            mm(e.generator_bottom_z),
            mm(e.generator_bottom_z + e.generator_height),
            e.count,
            e.rate
        ),
        format!(
            "    sink: bodies below z = {}; at rest: kinetic energy < {:e} J/kg and speed < {} m/s, checked every {} s",
            mm(e.sink_z),
            e.rest.kinetic_energy_per_mass,
            e.rest.max_speed,
            e.rest.check_every
        ),
        format!(
            "    time limits: fill {} s, discharge {} s, settle {} s (duration {} s)",
            rounded(e.fill_time_limit),
            rounded(e.discharge_time_limit),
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
pub(crate) fn outline() -> Outline {
    let n = number();
    let mut v = json!({
        "kind": text(), "status": text(), "base": text(), "drop_height": n, "plate_radius": n,
        "phases": heap::phases_outline(),
        "particles": { "inserted": n, "fell_off_the_base": n, "left_in_funnel": n, "on_base": n },
    });
    heap::add_to_outline(&mut v);
    v[UNFINISHED_PHASE] = text();
    Outline::new(v, &RESPONSES)
}

/// The result in words for the terminal, from what [`report`] wrote into `e`.
pub(crate) fn result_lines(e: &Value, out_dir: &Path) -> Vec<String> {
    let p = &e["particles"];
    let mut lines = vec![
        format!("piling test: {}", words::text(&e["status"])),
        format!(
            "  pellets: {} inserted, {} on the base, {} rolled off, {} left in the funnel",
            p["inserted"], p["on_base"], p["fell_off_the_base"], p["left_in_funnel"]
        ),
    ];
    lines.extend(words::phase_lines(e));
    lines.extend(heap::result_lines(e, out_dir));
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A column of 3 mm spheres stacked 5 mm apart from z = 3 mm up to `top` [m], and optionally
    /// an arch of spheres hanging 2–4 mm under an outlet at 105 mm.
    fn column(top: f64, arch: bool) -> (Vec<DVec3>, Vec<f64>) {
        let mut p: Vec<DVec3> = (0..)
            .map(|k| 0.003 + 0.005 * k as f64)
            .take_while(|z| *z <= top)
            .map(|z| DVec3::new(0.01, 0.0, z))
            .collect();
        if arch {
            p.extend([
                DVec3::new(-0.02, 0.0, 0.101),
                DVec3::new(0.0, 0.01, 0.103),
                DVec3::new(0.02, 0.0, 0.102),
            ]);
        }
        let r = vec![0.003; p.len()];
        (p, r)
    }

    #[test]
    fn a_pile_up_to_the_outlet_is_told_from_an_arch_above_a_low_pile() {
        let (outlet_z, outlet_r) = (0.105, 0.03);
        // The pile itself reaches the outlet (with or without spheres jammed in it).
        let (p, r) = column(0.1, false);
        assert!(stack_reaches(&p, &r, outlet_z, outlet_r));
        let (p, r) = column(0.1, true);
        assert!(stack_reaches(&p, &r, outlet_z, outlet_r));
        // A 45 mm pile under an arch that hangs in the outlet: jammed, not a pile at the outlet.
        let (p, r) = column(0.045, true);
        assert!(!stack_reaches(&p, &r, outlet_z, outlet_r));
        // A low pile and nothing at the outlet.
        let (p, r) = column(0.045, false);
        assert!(!stack_reaches(&p, &r, outlet_z, outlet_r));
    }
}
