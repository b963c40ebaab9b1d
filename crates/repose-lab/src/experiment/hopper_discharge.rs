//! The hopper discharge test, run: fill the hopper with its orifice closed, wait until its
//! content is at rest, take the gate away, record the mass above the orifice every
//! `sample_every` until the hopper is empty or the flow stops; then fit the steady rate
//! (`crate::hopper`) and put Beverloo's prediction beside it. The bulk density ρ_b of the
//! prediction is measured in the filled hopper before the opening (the bodies in a square box
//! inscribed in the cylinder, up to the bed's mean surface: `crate::bulk::bulk_density`), and d
//! is the mean volume-equivalent diameter of the particles (6 V / π)^(1/3).

use repose_case::units::rounded;
use std::f64::consts::PI;
use std::path::Path;

use repose_case::HopperDischarge;
use repose_dem::health::Instability;
use repose_dem::stepper::Simulation;
use repose_dem::world::Wall;
use serde_json::{Map, Value, json};

use super::outline::{Outline, each, number, text};
use super::phases::{
    Phase, PhaseEnd, PhaseObserver, PhaseRecord, Progress, UNFINISHED_PHASE, at_rest, check_steps,
    step_phase, unfinished,
};
use super::terminal as words;
use super::{Report, heap, heap::phases_json};
use crate::bulk::bulk_density;
use crate::hopper::{Beverloo, DischargeCurve, FlowRate, SteadyWindow, mass_above, steady_rate};
use crate::plots::{Curve, LegendPosition, Mark, PlotSpec, palette, write_plot};

/// The names of the phases, in order.
pub const PHASES: [&str; 2] = ["fill", "discharge"];

/// How the test ended.
#[derive(Clone, Debug, PartialEq)]
pub enum HopperStatus {
    /// The hopper emptied, or its flow stopped with the orifice clear (a flat floor keeps a
    /// stagnant ring): the rate is measured.
    Completed,
    /// The fill ran into its time limit before the content was at rest; the rate is measured,
    /// with this warning.
    FillTimeLimit,
    /// The flow stopped with particles over the orifice: an arch jammed it. The rate is fitted
    /// to what flowed, with this warning.
    Jammed,
    /// The discharge was still going when its time limit came; the rate is fitted to what
    /// flowed, with this warning.
    DischargeUnfinished(PhaseEnd),
    /// The run's duration came in this phase, before the end of the protocol: no rate is
    /// reported.
    Unfinished(&'static str),
    /// The run went unstable.
    Unstable(Instability),
}

impl HopperStatus {
    /// The status in words for `summary.json`.
    pub fn describe(&self) -> String {
        match self {
            HopperStatus::Completed => "completed".into(),
            HopperStatus::FillTimeLimit => {
                "completed (the fill phase ended on its time limit, not at rest)".into()
            }
            HopperStatus::Jammed => "the orifice jammed: the flow stopped with particles arching \
                over it; the rate is that of the flow before"
                .into(),
            HopperStatus::DischargeUnfinished(why) => {
                let key = if *why == PhaseEnd::TimeLimit {
                    "experiment.hopper_discharge.discharge_time_limit"
                } else {
                    "simulation.duration"
                };
                format!(
                    "discharge unfinished ({}): the rate is fitted to what flowed (raise {key})",
                    why.as_str()
                )
            }
            HopperStatus::Unfinished(phase) => unfinished(phase, "mass flow rate"),
            HopperStatus::Unstable(e) => format!("unstable: {e}"),
        }
    }
}

/// The result of the phase runner.
#[derive(Clone, Debug, PartialEq)]
pub struct HopperOutcome {
    pub phases: Vec<PhaseRecord>,
    pub status: HopperStatus,
    /// Discharged mass against time since the opening.
    pub curve: DischargeCurve,
    /// Mass above the orifice at the opening [kg].
    pub mass_at_opening: f64,
    /// Bulk density in the filled hopper at the opening, when it could be measured [kg/m³].
    pub bulk_density: Option<f64>,
    /// Mean volume-equivalent particle diameter at the opening [m].
    pub particle_diameter: f64,
}

/// Mean volume-equivalent diameter of the bodies, (6 m / (π ρ))^(1/3) [m]; 0 without bodies.
fn mean_diameter(sim: &Simulation) -> f64 {
    let w = &sim.world;
    let b = &w.bodies;
    let n = b.len();
    if n == 0 {
        return 0.0;
    }
    let total: f64 = (0..n)
        .map(|i| {
            let rho = w.materials[b.material[i] as usize].density;
            (6.0 * b.mass[i] / (PI * rho)).cbrt()
        })
        .sum();
    total / n as f64
}

/// The bulk density of the filled hopper's bed above the cylinder's bottom [kg/m³].
fn hopper_bulk_density(sim: &Simulation, h: &HopperDischarge, d: f64) -> Option<f64> {
    let half = h.container_radius / 2f64.sqrt();
    let column = (3.0 * d).max(half / 8.0);
    bulk_density(
        &sim.world,
        [-half, -half],
        [half, half],
        h.cylinder_bottom_z,
        column,
    )
    .ok()
    .map(|b| b.density)
}

/// Whether a body's centre lies over the middle of the orifice (within half its radius of the
/// axis, at most the orifice radius plus two sphere diameters above it): what an arch (a dome)
/// across the orifice leaves. The stagnant ring a flat floor keeps stops at the orifice's edge,
/// where a sphere resting on the rim overhangs it by less than its radius.
fn orifice_blocked(sim: &Simulation, h: &HopperDischarge) -> bool {
    let w = &sim.world;
    let largest = w.spheres.radius.iter().copied().fold(0.0, f64::max);
    w.bodies.position.iter().any(|p| {
        p.z > 0.0 && p.z < h.outlet_radius + 4.0 * largest && p.x.hypot(p.y) < 0.5 * h.outlet_radius
    })
}

/// The discharge curve of the samples kept in `progress` (first sample: the opening).
fn curve_of(progress: &Progress) -> (DischargeCurve, f64) {
    let mut curve = DischargeCurve::default();
    let Some(&[t0, m0]) = progress.series.first() else {
        return (curve, 0.0);
    };
    for &[t, m] in &progress.series {
        curve.push(t - t0, m0 - m);
    }
    (curve, m0)
}

/// Runs the phases on `sim` from `progress` up to the run's `duration` [s]; `None` when the
/// observer stopped the test (`progress` then says where, with the samples so far).
pub fn run_from<E>(
    sim: &mut Simulation,
    h: &HopperDischarge,
    duration: f64,
    progress: &mut Progress,
    observer: &mut impl PhaseObserver<E>,
) -> Result<Option<HopperOutcome>, E> {
    let rest = h.rest;
    loop {
        let phase = progress.records.len();
        if phase >= PHASES.len() {
            return Ok(Some(finish(progress, HopperStatus::Completed)));
        }
        if phase == 1 && progress.current.is_none() {
            // Open the orifice; measure what the prediction needs; the first sample.
            let d = mean_diameter(sim);
            progress.values = vec![hopper_bulk_density(sim, h, d).unwrap_or(f64::NAN), d];
            progress.series = vec![[sim.world.time, mass_above(&sim.world, 0.0)]];
            sim.remove_wall(h.gate_wall);
        }
        let fill = |sim: &Simulation| {
            let inserted = sim.factories.iter().all(|f| f.is_done());
            (inserted && at_rest(sim, &rest)).then_some(PhaseEnd::AtRest)
        };
        let sample = |sim: &Simulation| [sim.world.time, mass_above(&sim.world, 0.0)];
        let discharge = |sim: &Simulation| {
            if mass_above(&sim.world, 0.0) <= 0.0 {
                return Some(PhaseEnd::HopperEmpty);
            }
            at_rest(sim, &rest).then_some(PhaseEnd::FlowStopped)
        };
        let step = if phase == 0 {
            Phase {
                name: PHASES[0],
                check_steps: check_steps(sim, rest.check_every),
                limit: h.fill_time_limit,
                duration,
                done: &fill,
                sample: None,
            }
        } else {
            Phase {
                name: PHASES[1],
                check_steps: check_steps(sim, h.sample_every),
                limit: h.discharge_time_limit,
                duration,
                done: &discharge,
                sample: Some(&sample),
            }
        };
        let Some(ended) = step_phase(sim, progress, &step, observer)? else {
            return Ok(None);
        };
        let why = match ended {
            Err(e) => return Ok(Some(finish(progress, HopperStatus::Unstable(e)))),
            Ok(why) => why,
        };
        if why == PhaseEnd::DurationReached {
            return Ok(Some(finish(progress, HopperStatus::Unfinished(step.name))));
        }
        if phase == 1 {
            let status = match why {
                PhaseEnd::HopperEmpty => HopperStatus::Completed,
                PhaseEnd::FlowStopped if orifice_blocked(sim, h) => HopperStatus::Jammed,
                PhaseEnd::FlowStopped => HopperStatus::Completed,
                other => HopperStatus::DischargeUnfinished(other),
            };
            return Ok(Some(finish(progress, status)));
        }
    }
}

fn finish(progress: &Progress, status: HopperStatus) -> HopperOutcome {
    let status = match (&status, progress.records.first()) {
        (HopperStatus::Completed, Some(r)) if r.ended_by != PhaseEnd::AtRest => {
            HopperStatus::FillTimeLimit
        }
        _ => status,
    };
    let (curve, mass_at_opening) = curve_of(progress);
    let value = |k: usize| progress.values.get(k).copied().filter(|v| v.is_finite());
    HopperOutcome {
        phases: progress.records.clone(),
        status,
        curve,
        mass_at_opening,
        bulk_density: value(0),
        particle_diameter: value(1).unwrap_or(0.0),
    }
}

/// Whether the rate can be fitted after this ending.
fn measurable(status: &HopperStatus) -> bool {
    !matches!(
        status,
        HopperStatus::Unstable(_) | HopperStatus::Unfinished(_)
    )
}

/// Fits the rate, draws the curve, and writes the `experiment` object of `summary.json`.
pub(crate) fn report(
    h: &HopperDischarge,
    outcome: &HopperOutcome,
    sim: &Simulation,
    out_dir: &Path,
    case_name: &str,
) -> Result<Report, String> {
    let window = SteadyWindow {
        from: h.steady_window[0],
        to: h.steady_window[1],
    };
    let rate = if measurable(&outcome.status) && !outcome.curve.time.is_empty() {
        steady_rate(&outcome.curve, window).map_err(|e| e.to_string())
    } else {
        Err(outcome.status.describe())
    };
    let beverloo = Beverloo {
        c: h.beverloo[0],
        k: h.beverloo[1],
    };
    let g = sim.world.gravity.length();
    let predicted = outcome
        .bulk_density
        .and_then(|rho| beverloo.rate(rho, g, 2.0 * h.outlet_radius, outcome.particle_diameter));
    let mut pictures = Vec::new();
    if !outcome.curve.time.is_empty() {
        pictures = picture(outcome, rate.as_ref().ok(), out_dir, case_name)?;
    }
    let inserted: usize = sim.factories.iter().map(|f| f.report().inserted).sum();
    let below: usize = sim.sinks.iter().map(|s| s.report().deleted).sum();
    let left = sim
        .world
        .bodies
        .position
        .iter()
        .filter(|p| p.z > 0.0)
        .count();
    let mut v = json!({
        "kind": "hopper_discharge",
        "status": outcome.status.describe(),
        "container_diameter": 2.0 * h.container_radius,
        "container_height": h.container_height,
        "outlet_diameter": 2.0 * h.outlet_radius,
        "cone_half_angle_deg": h.cone_half_angle.map(f64::to_degrees),
        "phases": phases_json(&outcome.phases),
        "particles": { "inserted": inserted, "deleted_below": below, "left_in_hopper": left },
        "mass_at_opening": outcome.mass_at_opening,
        "discharged_mass": outcome.curve.final_mass(),
        "discharge": { "time": outcome.curve.time, "mass": outcome.curve.mass },
        "beverloo": {
            "c": beverloo.c, "k": beverloo.k,
            "bulk_density": outcome.bulk_density,
            "particle_diameter": outcome.particle_diameter,
            "gravity": g,
            "mass_flow_rate": predicted,
            "note": if h.cone_half_angle.is_some() {
                "Beverloo's correlation is for flat-bottomed containers; a cone flows faster \
                 (Rose & Tanaka's factor needs the stagnant-zone angle and is not applied)"
            } else {
                "flat-bottomed: Beverloo, Leniger & van de Velde (1961)"
            },
        },
    });
    match &rate {
        Ok(f) => {
            v["mass_flow_rate"] = json!(f.rate);
            v["mass_flow_rate_sd"] = json!(f.sd);
            v["steady_fit"] = json!({
                "from_fraction": window.from, "to_fraction": window.to,
                "start": f.start, "end": f.end, "points": f.points,
                "intercept": f.intercept, "residual_rms": f.residual_rms,
            });
            if let Some(p) = predicted {
                v["measured_over_beverloo"] = json!(f.rate / p);
            }
        }
        Err(why) => {
            v["mass_flow_rate"] = Value::Null;
            v["measurement_error"] = json!(why);
        }
    }
    if let HopperStatus::Unfinished(phase) = outcome.status {
        v[UNFINISHED_PHASE] = json!(phase);
    }
    let mut responses = Map::new();
    responses.insert(
        "mass_flow_rate".into(),
        rate.as_ref().map_or(Value::Null, |f| json!(f.rate)),
    );
    Ok(Report {
        summary: v,
        responses,
        pictures,
    })
}

/// Writes `discharge.svg` and `discharge.png`: the discharged mass against time, the fitted line
/// over its steady part, the window's ends marked.
fn picture(
    outcome: &HopperOutcome,
    rate: Option<&FlowRate>,
    out_dir: &Path,
    case_name: &str,
) -> Result<Vec<String>, String> {
    let c = &outcome.curve;
    let points: Vec<(f64, f64)> = c
        .time
        .iter()
        .zip(&c.mass)
        .map(|(t, m)| (*t, m * 1e3))
        .collect();
    let mut spec = PlotSpec::new(
        format!("{case_name} — hopper discharge"),
        "time since the gate opened [s]",
        "discharged mass [g]",
    );
    spec.curves.push(Curve {
        label: "discharged mass".into(),
        points,
        band: None,
        colour: palette::BLUE,
    });
    if let Some(f) = rate {
        spec.subtitle = Some(format!(
            "steady rate {:.4} ± {:.4} kg/s (line fitted from {:.2} to {:.2} s)",
            f.rate, f.sd, f.start, f.end
        ));
        let line = |t: f64| (t, (f.intercept + f.rate * t) * 1e3);
        spec.curves.push(Curve {
            label: "linear fit of the steady part".into(),
            points: vec![line(f.start), line(f.end)],
            band: None,
            colour: palette::RED,
        });
        for (x, label) in [(f.start, "fit from"), (f.end, "fit to")] {
            spec.marks.push(Mark {
                x,
                label: label.into(),
                band: None,
                band_label: String::new(),
                colour: palette::GREY,
            });
        }
    }
    spec.legend = LegendPosition::LowerRight;
    write_plot(
        &spec,
        &out_dir.join("discharge.svg"),
        &out_dir.join("discharge.png"),
    )
    .map_err(|e| {
        format!(
            "drawing the discharge curve into {}: {e}",
            out_dir.display()
        )
    })?;
    Ok(vec!["discharge.svg".into(), "discharge.png".into()])
}

/// The apparatus in words for `repose check`.
pub(crate) fn describe(h: &HopperDischarge, walls: &[Wall], duration: f64) -> Vec<String> {
    let mm = |x: f64| format!("{:.1} mm", x * 1e3);
    let wall = |i: usize| walls.get(i).map_or("?", |w| w.name.as_str());
    let bottom = match h.cone_half_angle {
        None => format!(
            "flat floor from the orifice to the wall at z = 0 (wall {})",
            wall(h.walls[0])
        ),
        Some(a) => format!(
            "cone of half-angle {:.1}° from the vertical, from the orifice at z = 0 to the \
             wall at z = {} (wall {})",
            a.to_degrees(),
            mm(h.cylinder_bottom_z),
            wall(h.walls[0])
        ),
    };
    let region = h.fill_region();
    let (lo, hi) = region.bounds();
    vec![
        "  experiment hopper_discharge (z = 0 is the orifice plane):".to_string(),
        format!(
            "    container: cylinder of diameter {} from z = {} to {} (wall {})",
            mm(2.0 * h.container_radius),
            mm(h.cylinder_bottom_z),
            mm(h.cylinder_bottom_z + h.container_height),
            wall(h.walls[1])
        ),
        format!("    bottom: {bottom}"),
        format!(
            "    orifice: diameter {}, closed by a gate (wall {}) until the content is at rest",
            mm(2.0 * h.outlet_radius),
            wall(h.gate_wall)
        ),
        format!(
            "    fill: {} particles at {} per second from z = {} to {}",
            h.count,
            h.rate,
            mm(lo.z),
            mm(hi.z)
        ),
        format!(
            "    measurement: mass above the orifice every {} s; steady rate fitted between {} \
             and {} of the discharged mass; Beverloo C = {}, k = {}",
            h.sample_every, h.steady_window[0], h.steady_window[1], h.beverloo[0], h.beverloo[1]
        ),
        format!(
            "    sink: bodies below z = {}; at rest: kinetic energy < {:e} J/kg and speed < {} m/s, checked every {} s",
            mm(h.sink_z),
            h.rest.kinetic_energy_per_mass,
            h.rest.max_speed,
            h.rest.check_every
        ),
        format!(
            "    time limits: fill {} s, discharge {} s (duration {} s)",
            rounded(h.fill_time_limit),
            rounded(h.discharge_time_limit),
            rounded(duration)
        ),
    ]
}

/// The responses the test writes at the top level of `summary.json`.
pub const RESPONSES: [super::outline::Response; 1] = [super::outline::Response {
    key: "mass_flow_rate",
    label: "mass flow rate [kg/s]",
}];

/// The outline of what [`report`] writes (`super::outline`).
pub(crate) fn outline() -> Outline {
    let n = number();
    let v = json!({
        "kind": text(), "status": text(), "container_diameter": n, "container_height": n,
        "outlet_diameter": n, "cone_half_angle_deg": n,
        "phases": heap::phases_outline(),
        "particles": { "inserted": n, "deleted_below": n, "left_in_hopper": n },
        "mass_at_opening": n, "discharged_mass": n,
        "discharge": { "time": each(number()), "mass": each(number()) },
        "beverloo": {
            "c": n, "k": n, "bulk_density": n, "particle_diameter": n, "gravity": n,
            "mass_flow_rate": n, "note": text(),
        },
        "mass_flow_rate": n, "mass_flow_rate_sd": n,
        "steady_fit": {
            "from_fraction": n, "to_fraction": n, "start": n, "end": n, "points": n,
            "intercept": n, "residual_rms": n,
        },
        "measured_over_beverloo": n,
        "measurement_error": text(), "unfinished_phase": text(),
    });
    Outline::new(v, &RESPONSES)
}

/// The result in words for the terminal, from what [`report`] wrote into `e`: the steady rate
/// with its standard error, Beverloo's prediction beside it with the ρ_b and d it used, the
/// phases, the picture in `out_dir`.
pub(crate) fn result_lines(e: &Value, out_dir: &Path) -> Vec<String> {
    let p = &e["particles"];
    let b = &e["beverloo"];
    let mut lines = vec![
        format!("hopper discharge: {}", words::text(&e["status"])),
        format!(
            "  particles: {} inserted, {} through the orifice, {} left in the hopper",
            p["inserted"], p["deleted_below"], p["left_in_hopper"]
        ),
    ];
    lines.extend(words::phase_lines(e));
    let predicted = b["mass_flow_rate"].as_f64();
    match e["mass_flow_rate"].as_f64() {
        Some(rate) => {
            let fit = &e["steady_fit"];
            lines.push(format!(
                "mass flow rate: {rate:.4} ± {:.4} kg/s (the slope and its standard error, \
                 fitted from {:.2} s to {:.2} s after the opening)",
                words::number(&e["mass_flow_rate_sd"]),
                words::number(&fit["start"]),
                words::number(&fit["end"])
            ));
        }
        None => lines.push(words::no_measurement("rate", e, "nothing was fitted")),
    }
    lines.push(match predicted {
        Some(w) => format!(
            "  Beverloo: {w:.4} kg/s (C = {}, k = {}){}",
            b["c"],
            b["k"],
            e["measured_over_beverloo"]
                .as_f64()
                .map_or(String::new(), |r| format!(", measured/Beverloo {r:.2}"))
        ),
        None => "  Beverloo: no prediction (the bulk density of the filled hopper could not be \
                 measured)"
            .to_string(),
    });
    if let Some(rho) = b["bulk_density"].as_f64() {
        lines.push(format!(
            "  bulk density ρ_b = {rho:.1} kg/m³ in the filled hopper, particle diameter d = {:.2} mm",
            words::number(&b["particle_diameter"]) * 1e3
        ));
    }
    if e["discharge"]["time"]
        .as_array()
        .is_some_and(|t| !t.is_empty())
    {
        lines.push(format!(
            "picture: {}",
            out_dir.join("discharge.png").display()
        ));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A jammed hopper with no bulk density: the lines say why there is no rate and no
    /// prediction, and name no picture when nothing was sampled.
    #[test]
    fn a_hopper_without_a_rate_says_why() {
        let e = json!({
            "status": "the orifice jammed", "particles": { "inserted": 10, "deleted_below": 0,
            "left_in_hopper": 10 }, "phases": [], "discharge": { "time": [], "mass": [] },
            "beverloo": { "c": 0.58, "k": 1.4, "bulk_density": null, "mass_flow_rate": null },
            "mass_flow_rate": null, "measurement_error": "nothing was discharged",
        });
        let lines = result_lines(&e, Path::new("/out"));
        assert_eq!(lines[0], "hopper discharge: the orifice jammed");
        assert_eq!(lines[2], "no rate: nothing was discharged");
        assert!(lines[3].contains("no prediction"), "{lines:?}");
        assert!(!lines.iter().any(|l| l.starts_with("picture")), "{lines:?}");
        // Every key it reads is in the outline.
        let o = outline();
        for key in [
            "particles",
            "beverloo",
            "mass_flow_rate",
            "steady_fit",
            "discharge",
        ] {
            assert!(o.experiment.get(key).is_some(), "{key}");
        }
    }
}
