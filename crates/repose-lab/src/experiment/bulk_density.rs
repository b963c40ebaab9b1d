//! The bulk density test (ISO 17828's container method), run: pour the particles into the
//! container until they are at rest; for each shock let the container fall and hit the board
//! (`crate::bulk::Shock`: in the container's frame, weightless for the fall, then every body
//! moving at the impact speed towards the floor) and wait until the bed is at rest again; after
//! the shocks refill the container to full (the pour's factory tops up `refill_count` more from
//! the same place) until at rest; while the bed is short of the rim, top it up (`top_ups` at most,
//! each `top_up_count` more, until at rest: the standard pours until a cone stands over the rim,
//! and a free-flowing material rolls off a heap that a fixed count would leave low); then strike
//! the bed off level with the rim and weigh what stays (`crate::bulk::struck_off`).

use repose_case::units::rounded;
use std::path::Path;

use repose_case::BulkDensity;
use repose_dem::glam::DVec3;
use repose_dem::health::Instability;
use repose_dem::stepper::Simulation;
use repose_dem::world::Wall;
use serde_json::{Map, Value, json};

use super::Report;
use super::heap::phases_json;
use super::phases::{
    Phase, PhaseEnd, PhaseObserver, PhaseRecord, Progress, UNFINISHED_PHASE, at_rest, check_steps,
    step_phase, unfinished,
};
use crate::bulk::{Container, Shock, StruckOff, StruckOffError, struck_off};
use crate::plots::{Curve, LegendPosition, Level, PlotSpec, Point, Series, palette, write_plot};

/// The names of the phases: the pour, then a fall and a settle per shock, then the refill, then
/// the top-ups the bed needed to reach the rim.
pub const PHASES: [&str; 5] = ["pour", "shock", "settle", "refill", "top-up"];

/// How the test ended.
#[derive(Clone, Debug, PartialEq)]
pub enum BulkStatus {
    /// Every phase ended at rest.
    Completed,
    /// A phase ran into its time limit before the bed was at rest; the bed is measured, with
    /// this warning.
    NotAtRest(&'static str),
    /// The run's duration came in this phase (in words: `shock 2 of 3`), before the end of the
    /// protocol: no bulk density is reported.
    Unfinished(String),
    /// The run went unstable.
    Unstable(Instability),
    /// The refill could not be scheduled (not expected: the case's values are checked).
    Failed(String),
}

impl BulkStatus {
    /// The status in words for `summary.json`.
    pub fn describe(&self) -> String {
        match self {
            BulkStatus::Completed => "completed".into(),
            BulkStatus::NotAtRest(phase) => {
                format!("completed (the {phase} phase ended before the bed was at rest)")
            }
            BulkStatus::Unfinished(phase) => unfinished(phase, "bulk density"),
            BulkStatus::Unstable(e) => format!("unstable: {e}"),
            BulkStatus::Failed(why) => format!("failed: {why}"),
        }
    }
}

/// The result of the phase runner.
#[derive(Clone, Debug, PartialEq)]
pub struct BulkOutcome {
    pub phases: Vec<PhaseRecord>,
    pub status: BulkStatus,
}

/// The phase at index `k` of the records: the pour, then (shock, settle) per shock, then the
/// refill (after `shocks` shocks, when there is one), then the top-ups.
fn phase_name(k: usize, shocks: usize, refill: bool) -> &'static str {
    let fixed = fixed_phases(shocks, refill);
    match k {
        0 => PHASES[0],
        k if k >= fixed => PHASES[4],
        k if k == 1 + 2 * shocks => PHASES[3],
        k if k % 2 == 1 => PHASES[1],
        _ => PHASES[2],
    }
}

/// The phase at index `k` of the records in words: `pour`, `shock 2 of 3`, `settle after shock
/// 2 of 3`, `refill`, `top-up 1`.
fn phase_label(k: usize, shocks: usize, refill: bool) -> String {
    let name = phase_name(k, shocks, refill);
    let shock = k.div_ceil(2);
    match name {
        "shock" => format!("shock {shock} of {shocks}"),
        "settle" => format!("settle after shock {shock} of {shocks}"),
        "top-up" => format!("top-up {}", k - fixed_phases(shocks, refill) + 1),
        _ => name.to_string(),
    }
}

/// The phases every run has: the pour, a fall and a settle per shock, the refill if any.
fn fixed_phases(shocks: usize, refill: bool) -> usize {
    1 + 2 * shocks + usize::from(refill)
}

/// The column of the strike-off's surface test: six largest radii, at least an eighth of the
/// container's radius [m].
fn column(b: &BulkDensity, sim: &Simulation) -> f64 {
    let largest = sim.world.spheres.radius.iter().copied().fold(0.0, f64::max);
    (6.0 * largest).max(b.container_radius / 8.0)
}

/// Runs the phases on `sim` from `progress` up to the run's `duration` [s]; `None` when the
/// observer stopped the test (`progress` then says where).
///
/// The world's gravity on entry is the case's (a checkpoint does not keep it: a resumed run
/// starts from the case's); during a fall it is switched off, and on again at the impact.
pub fn run_from<E>(
    sim: &mut Simulation,
    b: &BulkDensity,
    duration: f64,
    progress: &mut Progress,
    observer: &mut impl PhaseObserver<E>,
) -> Result<Option<BulkOutcome>, E> {
    let gravity = sim.world.gravity;
    let shock = Shock {
        height: b.shock_height,
    };
    let fall = shock.fall_time(gravity.length());
    let rest = b.rest;
    let shocks = b.shocks as usize;
    let fixed = fixed_phases(shocks, b.refill_count > 0);
    loop {
        let k = progress.records.len();
        if k >= fixed && progress.current.is_none() {
            // Between phases after the fixed ones: top up while the bed, at rest, is short of
            // the rim (the same test the strike-off makes).
            let at_rest = progress
                .records
                .last()
                .is_none_or(|r| r.ended_by == PhaseEnd::AtRest);
            let short = matches!(
                struck_off(&sim.world, container(b), column(b, sim)),
                Err(StruckOffError::Underfilled { .. })
            );
            if !(short && at_rest && k - fixed < b.top_ups as usize) {
                return Ok(Some(finish(progress)));
            }
        }
        let name = phase_name(k, shocks, b.refill_count > 0);
        let start = progress.current.map_or(sim.world.time, |c| c.start);
        if name == "shock" {
            // Weightless in the falling container's frame (also when a resumed run starts
            // within the fall).
            sim.world.gravity = DVec3::ZERO;
        }
        if name == "refill" || name == "top-up" {
            // The pour's factory makes refill_count (or top_up_count) more, the first due at the
            // phase's start (again, with the same arguments, when a resumed run starts within
            // the phase).
            let (before, more) = match name {
                "refill" => (b.count, b.refill_count),
                _ => (
                    b.count + b.refill_count + (k - fixed) * b.top_up_count,
                    b.top_up_count,
                ),
            };
            let rescheduled = sim
                .factories
                .get_mut(b.factory)
                .map(|f| f.reschedule(before + more, b.rate, start - before as f64 / b.rate));
            let failed = match rescheduled {
                Some(Ok(())) => None,
                Some(Err(e)) => Some(e.to_string()),
                None => Some("the pour's factory is missing".to_string()),
            };
            if let Some(why) = failed {
                return Ok(Some(BulkOutcome {
                    phases: progress.records.clone(),
                    status: BulkStatus::Failed(format!("the {name}: {why}")),
                }));
            }
        }
        let settled = |sim: &Simulation| {
            let inserted = sim.factories.iter().all(|f| f.is_done());
            (inserted && at_rest(sim, &rest)).then_some(PhaseEnd::AtRest)
        };
        let landed =
            |sim: &Simulation| (sim.world.time - start >= fall).then_some(PhaseEnd::Impact);
        let step = match name {
            "pour" | "refill" | "top-up" => Phase {
                name,
                check_steps: check_steps(sim, rest.check_every),
                limit: b.fill_time_limit,
                duration,
                done: &settled,
                sample: None,
            },
            "shock" => Phase {
                name,
                check_steps: 1,
                // The fall ends on `landed`; the limit is only a backstop a step later.
                limit: fall + sim.settings.time_step,
                duration,
                done: &landed,
                sample: None,
            },
            _ => Phase {
                name,
                check_steps: check_steps(sim, rest.check_every),
                limit: b.settle_time_limit,
                duration,
                done: &settled,
                sample: None,
            },
        };
        let Some(ended) = step_phase(sim, progress, &step, observer)? else {
            return Ok(None);
        };
        match ended {
            Err(e) => {
                sim.world.gravity = gravity;
                return Ok(Some(BulkOutcome {
                    phases: progress.records.clone(),
                    status: BulkStatus::Unstable(e),
                }));
            }
            Ok(why) if name == "shock" => {
                shock.impact(&mut sim.world, gravity);
                if why == PhaseEnd::DurationReached {
                    return Ok(Some(cut_short(progress, k, b)));
                }
            }
            Ok(PhaseEnd::DurationReached) => return Ok(Some(cut_short(progress, k, b))),
            Ok(_) => {}
        }
    }
}

fn finish(progress: &Progress) -> BulkOutcome {
    let late = progress
        .records
        .iter()
        .find(|r| r.name != "shock" && r.ended_by != PhaseEnd::AtRest);
    BulkOutcome {
        phases: progress.records.clone(),
        status: late.map_or(BulkStatus::Completed, |r| BulkStatus::NotAtRest(r.name)),
    }
}

/// The outcome of a test whose phase at index `k` the run's duration cut short.
fn cut_short(progress: &Progress, k: usize, b: &BulkDensity) -> BulkOutcome {
    BulkOutcome {
        phases: progress.records.clone(),
        status: BulkStatus::Unfinished(phase_label(k, b.shocks as usize, b.refill_count > 0)),
    }
}

/// The container of the test.
fn container(b: &BulkDensity) -> Container {
    Container {
        radius: b.container_radius,
        floor_z: 0.0,
        height: b.container_height,
    }
}

/// Strikes the bed off, draws it, and writes the `experiment` object of `summary.json`.
pub(crate) fn report(
    b: &BulkDensity,
    outcome: &BulkOutcome,
    sim: &Simulation,
    out_dir: &Path,
    case_name: &str,
) -> Result<Report, String> {
    let measured = match &outcome.status {
        BulkStatus::Unstable(_) | BulkStatus::Failed(_) | BulkStatus::Unfinished(_) => {
            Err(outcome.status.describe())
        }
        _ => struck_off(&sim.world, container(b), column(b, sim)).map_err(|e| e.to_string()),
    };
    let top_ups = outcome
        .phases
        .iter()
        .filter(|r| r.name == PHASES[4])
        .count();
    let pictures = picture(b, sim, measured.as_ref().ok(), out_dir, case_name)?;
    let inserted: usize = sim.factories.iter().map(|f| f.report().inserted).sum();
    let overflow: usize = sim.sinks.iter().map(|s| s.report().deleted).sum();
    let mut v = json!({
        "kind": "bulk_density",
        "status": outcome.status.describe(),
        "container_diameter": 2.0 * b.container_radius,
        "container_height": b.container_height,
        "container_volume": container(b).volume(),
        "pour_height": b.pour_height,
        "shocks": b.shocks,
        "shock_height": b.shock_height,
        "refill_count": b.refill_count,
        "top_ups": top_ups,
        "top_up_count": b.top_up_count,
        "phases": phases_json(&outcome.phases),
        "particles": { "inserted": inserted, "overflowed_and_deleted": overflow },
        "strike_off": "bodies whose centre is above the rim are removed",
    });
    match &measured {
        Ok(s) => {
            v["bulk_density"] = json!(s.density);
            v["solid_fraction"] = json!(s.solid_fraction);
            v["mass_inside"] = json!(s.mass);
            v["count_inside"] = json!(s.bodies);
            v["struck_off"] = json!(s.struck_off);
            v["lowest_surface_before_strike"] = json!(s.lowest_surface);
        }
        Err(why) => {
            v["bulk_density"] = Value::Null;
            v["measurement_error"] = json!(why);
        }
    }
    if let BulkStatus::Unfinished(phase) = &outcome.status {
        v[UNFINISHED_PHASE] = json!(phase);
    }
    let mut responses = Map::new();
    responses.insert(
        "bulk_density".into(),
        measured.as_ref().map_or(Value::Null, |s| json!(s.density)),
    );
    Ok(Report {
        summary: v,
        responses,
        pictures,
    })
}

/// Writes `container.svg` and `container.png`: a side view of a slice through the axis (the
/// bodies whose centre lies within two of the largest sphere diameters of the plane y = 0), the
/// container's outline, the rim; the bodies that stay and those struck off in two colours.
fn picture(
    b: &BulkDensity,
    sim: &Simulation,
    measured: Option<&StruckOff>,
    out_dir: &Path,
    case_name: &str,
) -> Result<Vec<String>, String> {
    let w = &sim.world;
    let largest = w.spheres.radius.iter().copied().fold(0.0, f64::max);
    let c = container(b);
    let (r, h) = (c.radius * 1e3, c.height * 1e3);
    let (mut kept, mut off) = (Vec::new(), Vec::new());
    for p in &w.bodies.position {
        if p.y.abs() > 4.0 * largest {
            continue;
        }
        let point = Point::new(p.x * 1e3, p.z * 1e3);
        let inside = p.x.hypot(p.y) <= c.radius && p.z >= 0.0 && p.z <= c.rim_z();
        if inside { &mut kept } else { &mut off }.push(point);
    }
    let mut spec = PlotSpec::new(
        format!("{case_name} — bulk density container"),
        "x [mm]",
        "z [mm]",
    );
    spec.subtitle = Some(match measured {
        Some(s) => format!(
            "bulk density {:.1} kg/m³, solid fraction {:.3}, {} particles inside ({} shocks)",
            s.density, s.solid_fraction, s.bodies, b.shocks
        ),
        None => "no measurement".to_string(),
    });
    let dot = |label: &str, points, colour| Series {
        connect: false,
        ..Series::simulation(label, points, colour)
    };
    spec.series.push(dot(
        "centres that stay (slice |y| < 2 d)",
        kept,
        palette::BLUE,
    ));
    spec.series
        .push(dot("centres struck off", off, palette::ORANGE));
    spec.curves.push(Curve {
        label: "container".into(),
        points: vec![(-r, h), (-r, 0.0), (r, 0.0), (r, h)],
        band: None,
        colour: palette::GREY,
    });
    spec.levels.push(Level {
        y: h,
        label: "rim (strike-off level)".into(),
        band: None,
        colour: palette::RED,
    });
    spec.x_range = Some((-1.2 * r, 1.2 * r));
    spec.y_range = Some((-0.05 * h, 1.6 * h));
    spec.legend = LegendPosition::UpperRight;
    write_plot(
        &spec,
        &out_dir.join("container.svg"),
        &out_dir.join("container.png"),
    )
    .map_err(|e| format!("drawing the container into {}: {e}", out_dir.display()))?;
    Ok(vec!["container.svg".into(), "container.png".into()])
}

/// The apparatus in words for `repose check`.
pub(crate) fn describe(b: &BulkDensity, walls: &[Wall], duration: f64) -> Vec<String> {
    let mm = |x: f64| format!("{:.1} mm", x * 1e3);
    let wall = |i: usize| walls.get(i).map_or("?", |w| w.name.as_str());
    let (lo, hi) = b.pour_region().bounds();
    vec![
        "  experiment bulk_density (z = 0 is the container's floor):".to_string(),
        format!(
            "    container: diameter {}, height {}, volume {:.3} L (walls {}, {})",
            mm(2.0 * b.container_radius),
            mm(b.container_height),
            container(b).volume() * 1e3,
            wall(b.walls[0]),
            wall(b.walls[1])
        ),
        format!(
            "    pour: {} particles at {} per second from a cylinder of diameter {} from z = {} to {} ({} above the rim)",
            b.count,
            b.rate,
            mm(2.0 * b.pour_radius),
            mm(lo.z),
            mm(hi.z),
            mm(b.pour_height)
        ),
        format!(
            "    shocks: {} drops from {} (in the container's frame: weightless for the fall, then the impact speed)",
            b.shocks,
            mm(b.shock_height)
        ),
        if b.refill_count > 0 {
            format!(
                "    refill: {} more particles poured from the same place after the shocks, until at rest",
                b.refill_count
            )
        } else {
            "    refill: none".to_string()
        },
        if b.top_ups > 0 {
            format!(
                "    top-ups: while the bed at rest is short of the rim, {} more particles from the same place, until at rest, at most {} time(s)",
                b.top_up_count, b.top_ups
            )
        } else {
            "    top-ups: none (a bed short of the rim gives no value)".to_string()
        },
        "    strike-off: the bodies whose centre is above the rim are removed; bulk density = mass inside / container volume".to_string(),
        format!(
            "    sink: bodies below z = {}; at rest: kinetic energy < {:e} J/kg and speed < {} m/s, checked every {} s",
            mm(b.sink_z),
            b.rest.kinetic_energy_per_mass,
            b.rest.max_speed,
            b.rest.check_every
        ),
        format!(
            "    time limits: pour {} s, settle after each shock {} s, refill {} s (duration {} s)",
            rounded(b.fill_time_limit), rounded(b.settle_time_limit), rounded(b.fill_time_limit), rounded(duration)
        ),
    ]
}

/// The responses the test writes at the top level of `summary.json`.
pub const RESPONSES: [super::outline::Response; 1] = [super::outline::Response {
    key: "bulk_density",
    label: "bulk density [kg/m³]",
}];

/// The outline of what [`report`] writes (`super::outline`).
pub(crate) fn outline() -> super::outline::Outline {
    use super::outline::{Outline, number, text};
    let n = number();
    let v = json!({
        "kind": text(), "status": text(), "container_diameter": n, "container_height": n,
        "container_volume": n, "pour_height": n, "shocks": n, "shock_height": n,
        "refill_count": n, "top_ups": n, "top_up_count": n,
        "phases": super::heap::phases_outline(),
        "particles": { "inserted": n, "overflowed_and_deleted": n },
        "strike_off": text(),
        "bulk_density": n, "solid_fraction": n, "mass_inside": n, "count_inside": n,
        "struck_off": n, "lowest_surface_before_strike": n,
        "measurement_error": text(), "unfinished_phase": text(),
    });
    Outline::new(v, &RESPONSES)
}

/// The result in words for the terminal, from what [`report`] wrote into `e`: ρ_b, the solid
/// fraction, the count and mass inside, the shocks and the refill, the phases, the picture in
/// `out_dir`.
pub(crate) fn result_lines(e: &Value, out_dir: &Path) -> Vec<String> {
    use super::terminal as words;
    let p = &e["particles"];
    let mut lines = vec![
        format!("bulk density test: {}", words::text(&e["status"])),
        format!(
            "  particles: {} inserted, {} overflowed (deleted); {} shock(s) from {:.1} mm, \
             {} refilled after them",
            p["inserted"],
            p["overflowed_and_deleted"],
            e["shocks"],
            words::number(&e["shock_height"]) * 1e3,
            e["refill_count"]
        ),
    ];
    if let Some(n) = e["top_ups"].as_u64().filter(|&n| n > 0) {
        lines.push(format!(
            "  the bed was short of the rim: {n} top-up(s) of {} particles",
            e["top_up_count"]
        ));
    }
    lines.extend(words::phase_lines(e));
    match e["bulk_density"].as_f64() {
        Some(rho) => {
            lines.push(format!(
                "bulk density ρ_b = {rho:.1} kg/m³, solid fraction {:.3}",
                words::number(&e["solid_fraction"])
            ));
            lines.push(format!(
                "  inside the container ({:.3} L, struck off level with the rim): {} particles, \
                 {:.2} g; {} struck off",
                words::number(&e["container_volume"]) * 1e3,
                e["count_inside"],
                words::number(&e["mass_inside"]) * 1e3,
                e["struck_off"]
            ));
        }
        None => lines.push(words::no_measurement(
            "bulk density",
            e,
            "the bed could not be measured",
        )),
    }
    lines.push(format!(
        "picture: {}",
        out_dir.join("container.png").display()
    ));
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bed that could not be struck off: the lines say why, and still name the picture (it is
    /// drawn either way).
    #[test]
    fn a_bed_without_a_measurement_says_why() {
        let e = json!({
            "status": "unstable: NaN", "shocks": 2, "shock_height": 0.15, "refill_count": 1,
            "particles": { "inserted": 5, "overflowed_and_deleted": 0 }, "phases": [],
            "bulk_density": null, "measurement_error": "unstable: NaN",
        });
        let lines = result_lines(&e, Path::new("/out"));
        assert_eq!(
            lines,
            [
                "bulk density test: unstable: NaN",
                "  particles: 5 inserted, 0 overflowed (deleted); 2 shock(s) from 150.0 mm, 1 \
                 refilled after them",
                "no bulk density: unstable: NaN",
                "picture: /out/container.png",
            ]
        );
    }
}
