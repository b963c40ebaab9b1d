//! Statistics per point and their comparison with the experiment (repose_lab::stats), and the
//! study's plots (repose_lab::plots).

use repose_case::units::Dimension;
use repose_lab::calibration::Calibration as Fitted;
use repose_lab::plots::{self, CalibrationOverlay, Level, PlotSpec, Series, palette};
use repose_lab::stats::{Sample, Summary, TTest, student_t_test, welch_t_test};

use super::file::{Experiment, numeric};
use super::format::sig;
use super::patch::Selector;
use super::plan::Point;
use super::runner::{RunResult, RunStatus};

/// The statistics of one point.
#[derive(Debug, Clone)]
pub struct PointStats {
    /// The point.
    pub point: Point,
    /// Runs planned at it.
    pub runs: usize,
    /// The responses of its `ok` runs, in repeat order.
    pub responses: Vec<f64>,
    /// Mean of the responses (n ≥ 1).
    pub mean: Option<f64>,
    /// n, mean, SD, CV, SE and the 95 % interval (n ≥ 2).
    pub sample: Option<Sample>,
    /// Welch's t-test against the experiment.
    pub welch: Option<Result<TTest, String>>,
    /// Student's pooled t-test against the experiment (the paper's).
    pub student: Option<Result<TTest, String>>,
    /// What could not be computed, in words.
    pub note: String,
}

impl PointStats {
    /// The experiment the point is compared with.
    pub fn experiment(&self) -> Option<&Experiment> {
        self.point.experiment.as_ref()
    }
}

/// The statistics of every point, from the runs' results (`results[i]` belongs to the point
/// `points[results[i].run.point]`).
pub fn point_stats(points: &[Point], results: &[RunResult]) -> Vec<PointStats> {
    points
        .iter()
        .enumerate()
        .map(|(k, point)| {
            let mine: Vec<&RunResult> = results.iter().filter(|r| r.run.point == k).collect();
            let responses: Vec<f64> = mine
                .iter()
                .filter(|r| r.status == RunStatus::Ok)
                .filter_map(|r| r.response)
                .collect();
            let mut notes = Vec::new();
            let excluded = mine.len() - responses.len();
            if excluded > 0 {
                notes.push(format!("{excluded} run(s) without a response excluded"));
            }
            let mean = (!responses.is_empty())
                .then(|| responses.iter().sum::<f64>() / responses.len() as f64);
            let sample = match Sample::of(&responses) {
                Ok(s) => Some(s),
                Err(e) => {
                    if !responses.is_empty() {
                        notes.push(format!("no SD: {e}"));
                    }
                    None
                }
            };
            let (mut welch, mut student) = (None, None);
            if let Some(e) = &point.experiment {
                match (e.sd, e.n, &sample) {
                    (Some(sd), Some(n), Some(s)) => match Summary::new(e.mean, sd, n) {
                        Ok(exp) => {
                            let sim = s.summary();
                            welch = Some(welch_t_test(&sim, &exp).map_err(|e| e.to_string()));
                            student = Some(student_t_test(&sim, &exp).map_err(|e| e.to_string()));
                        }
                        Err(err) => notes.push(format!("experiment: {err}")),
                    },
                    (None, _, _) => notes
                        .push("the experimental value has no SD: compared, not tested".to_string()),
                    (_, _, None) => notes.push("fewer than two responses: no t-test".to_string()),
                    _ => {}
                }
                for t in [&welch, &student].into_iter().flatten() {
                    if let Err(e) = t {
                        notes.push(format!("t-test: {e}"));
                    }
                }
            }
            notes.dedup();
            PointStats {
                point: point.clone(),
                runs: mine.len(),
                responses,
                mean,
                sample,
                welch,
                student,
                note: notes.join("; "),
            }
        })
        .collect()
}

/// How a swept parameter is drawn on the x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter's name.
    pub name: String,
    /// Its last key (`drop_height`).
    pub last_key: String,
    /// Whether it is a particle–wall (two different materials) interaction.
    pub between_materials: bool,
    /// Factor from SI to the axis unit.
    pub scale: f64,
    /// The axis unit.
    pub unit: &'static str,
}

impl Axis {
    /// The x of a value, in the axis unit.
    pub fn x(&self, v: &toml::Value) -> Option<f64> {
        numeric(v).map(|(x, _)| x * self.scale)
    }

    /// The axis label.
    pub fn label(&self) -> String {
        format!("{} [{}]", self.name, self.unit)
    }
}

/// The axis of the first parameter of `points` with two or more numeric values; `None` if none.
pub fn choose_axis(
    points: &[Point],
    parameters: &[(String, Vec<super::patch::KeyPath>)],
) -> Option<Axis> {
    let first = points.first()?;
    for (k, (name, _)) in first.values.iter().enumerate() {
        let values: Vec<Option<(f64, Dimension)>> = points
            .iter()
            .map(|p| p.values.get(k).and_then(|(_, v)| numeric(v)))
            .collect();
        if values.iter().any(Option::is_none) {
            continue;
        }
        let mut xs: Vec<f64> = values.iter().flatten().map(|(x, _)| *x).collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        if xs.len() < 2 {
            continue;
        }
        let paths = parameters
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, p)| p.clone())
            .unwrap_or_default();
        let mut dim = values
            .iter()
            .flatten()
            .map(|(_, d)| *d)
            .find(|d| *d != Dimension::NONE)
            .unwrap_or(Dimension::NONE);
        // Drop heights written as bare numbers are metres.
        if dim == Dimension::NONE && paths.iter().any(|p| p.last_key() == "drop_height") {
            dim = Dimension::LENGTH;
        }
        let (scale, unit) = unit_of(dim);
        return Some(axis_for(name, &paths, scale, unit));
    }
    None
}

/// The axis of a parameter with these paths.
pub fn axis_for(
    name: &str,
    paths: &[super::patch::KeyPath],
    scale: f64,
    unit: &'static str,
) -> Axis {
    let last_key = paths.first().map_or(name, |p| p.last_key()).to_string();
    let between_materials = paths.iter().any(|p| {
        p.segments()
            .iter()
            .any(|s| matches!(&s.selector, Some(Selector::Pair(a, b)) if a != b))
    });
    Axis {
        name: name.to_string(),
        last_key,
        between_materials,
        scale,
        unit,
    }
}

/// The axis unit of a dimension: lengths in mm (as the paper's drop heights), others in SI.
pub fn unit_of(dim: Dimension) -> (f64, &'static str) {
    match dim {
        d if d == Dimension::LENGTH => (1e3, "mm"),
        d if d == Dimension::TIME => (1.0, "s"),
        d if d == Dimension::ANGLE => (1.0, "rad"),
        d if d == Dimension::NONE => (1.0, "-"),
        _ => (1.0, "SI"),
    }
}

const SIMULATION_COLOURS: [plots::Colour; 4] = [
    palette::BLUE,
    palette::GREEN,
    palette::PURPLE,
    palette::GREY,
];
const EXPERIMENT_COLOURS: [plots::Colour; 2] = [palette::RED, palette::ORANGE];

/// The words of a plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Labels {
    /// Title
    pub title: String,
    /// Line under the title
    pub subtitle: Option<String>,
    /// The response's axis label
    pub response: String,
    /// Whether the response is the angle of repose (the paper's plot layouts apply)
    pub angle: bool,
}

/// A group of points drawn as one or more series (one per combination of the other parameters).
pub struct PlotGroup<'a> {
    /// Legend prefix ("simulation", or a validation group's name).
    pub label: String,
    /// Its points' statistics.
    pub stats: &'a [PointStats],
}

/// The plot of `groups` against `axis`: simulation means ± SD and the experiment.
pub fn grid_plot(labels: &Labels, axis: &Axis, groups: &[PlotGroup<'_>]) -> Option<PlotSpec> {
    let (title, subtitle, response_label, angle) = (
        labels.title.as_str(),
        labels.subtitle.clone(),
        labels.response.as_str(),
        labels.angle,
    );
    let mut series = Vec::new();
    let mut experiment_series = Vec::new();
    let mut levels: Vec<Level> = Vec::new();
    for group in groups {
        // Series by the values of the other parameters.
        let mut keys: Vec<String> = Vec::new();
        let mut by_key: Vec<(Vec<plots::Point>, Vec<plots::Point>)> = Vec::new();
        for s in group.stats {
            let Some(x) = s
                .point
                .values
                .iter()
                .find(|(n, _)| *n == axis.name)
                .and_then(|(_, v)| axis.x(v))
            else {
                continue;
            };
            let others: Vec<String> = s
                .point
                .values
                .iter()
                .filter(|(n, _)| *n != axis.name)
                .map(|(n, v)| format!("{n} = {}", super::file::short_value(v)))
                .collect();
            let key = others.join(", ");
            let slot = match keys.iter().position(|k| *k == key) {
                Some(i) => i,
                None => {
                    keys.push(key);
                    by_key.push((Vec::new(), Vec::new()));
                    keys.len() - 1
                }
            };
            if let Some(mean) = s.mean {
                let mut p = plots::Point::new(x, mean);
                if let Some(sample) = &s.sample {
                    p = p.with_sd(sample.sd, sample.n);
                } else {
                    p.n = Some(s.responses.len());
                }
                by_key[slot].0.push(p);
            }
            if let Some(e) = s.experiment() {
                if e.point.is_empty() {
                    let label = experiment_label(e);
                    if !levels.iter().any(|l| l.label == label) {
                        levels.push(Level {
                            y: e.mean,
                            label,
                            band: e.sd.or(e.tolerance).map(|d| (e.mean - d, e.mean + d)),
                            colour: palette::RED,
                        });
                    }
                } else {
                    let mut p = plots::Point::new(x, e.mean);
                    p.sd = e.sd;
                    p.n = e.n;
                    p.tolerance = if e.sd.is_none() { e.tolerance } else { None };
                    by_key[slot].1.push(p);
                }
            }
        }
        // An experiment that every series of the group meets alike (it names none of the other
        // parameters, as the paper's data name only the drop height and the base) is one series,
        // not one per series and not labelled with parameters it does not have.
        let (sims, exps): (Vec<_>, Vec<_>) = by_key.into_iter().unzip();
        let experiments: Vec<(&str, Vec<plots::Point>)> = if exps.windows(2).all(|w| w[0] == w[1]) {
            exps.into_iter().take(1).map(|exp| ("", exp)).collect()
        } else {
            keys.iter().map(String::as_str).zip(exps).collect()
        };
        for (key, sim) in keys.iter().zip(sims) {
            let label = match (group.label.as_str(), key.is_empty()) {
                (l, true) => format!("{l}, mean ± SD"),
                (l, false) => format!("{l}, {key}, mean ± SD"),
            };
            if !sim.is_empty() {
                let colour = SIMULATION_COLOURS[series.len() % SIMULATION_COLOURS.len()];
                series.push(Series::simulation(label, sim, colour));
            }
        }
        for (key, exp) in experiments.into_iter().filter(|(_, exp)| !exp.is_empty()) {
            let colour = EXPERIMENT_COLOURS[experiment_series.len() % EXPERIMENT_COLOURS.len()];
            let label = match (key.is_empty(), groups.len() == 1) {
                (true, true) => "experiment, mean ± SD".to_string(),
                (true, false) => format!("experiment, {}", group.label),
                (false, true) => format!("experiment, {key}"),
                (false, false) => format!("experiment, {}, {key}", group.label),
            };
            experiment_series.push(Series::experiment(label, exp, colour));
        }
    }
    if series.is_empty() && experiment_series.is_empty() {
        return None;
    }
    series.extend(experiment_series);
    let mut spec = if angle && axis.last_key == "drop_height" && axis.unit == "mm" {
        PlotSpec::drop_height(title, series)
    } else if angle && axis.last_key == "sliding_friction" && axis.between_materials {
        PlotSpec::sliding_friction_wall(title, series)
    } else {
        let mut spec = PlotSpec::new(title, axis.label(), response_label);
        spec.series = series;
        spec
    };
    spec.y_label = response_label.to_string();
    spec.subtitle = subtitle;
    spec.levels.extend(levels);
    spec.label_points_with_n();
    Some(spec)
}

/// `experiment 24.1 ± 0.7 (n = 6)`: the numbers as the study file gives them (shortest form
/// that reads back exactly), not rounded to a number of digits.
pub fn experiment_label(e: &Experiment) -> String {
    let (mean, sd, n, tolerance) = (e.mean, e.sd, e.n, e.tolerance);
    match (sd, n, tolerance) {
        (Some(sd), Some(n), _) => format!("experiment {mean} ± {sd} (n = {n})"),
        (_, _, Some(t)) => format!("experiment about {mean} ± {t}"),
        _ => format!("experiment {mean}"),
    }
}

/// The calibration plot: the design's means ± SD, the confirmation, the fit with its band, the
/// target and the estimate with its interval (the paper's Figure 8 when the parameter is
/// μ_roll and the response the angle).
pub fn calibration_plot(
    labels: &Labels,
    axis: &Axis,
    design: &[PointStats],
    confirmation: &[PointStats],
    fitted: &Fitted,
) -> Option<PlotSpec> {
    let (title, subtitle, response_label, angle) = (
        labels.title.as_str(),
        labels.subtitle.clone(),
        labels.response.as_str(),
        labels.angle,
    );
    let points = |stats: &[PointStats]| -> Vec<plots::Point> {
        stats
            .iter()
            .filter_map(|s| {
                let x = s.point.values.first().and_then(|(_, v)| axis.x(v))?;
                let mut p = plots::Point::new(x, s.mean?);
                if let Some(sample) = &s.sample {
                    p = p.with_sd(sample.sd, sample.n);
                }
                Some(p)
            })
            .collect()
    };
    let mut series = vec![Series::simulation(
        "design runs, mean ± SD",
        points(design),
        palette::BLUE,
    )];
    let confirm = points(confirmation);
    if !confirm.is_empty() {
        let mut s = Series::simulation(
            "confirmation at the estimate, mean ± SD",
            confirm,
            palette::GREEN,
        );
        s.marker = plots::Marker::Diamond;
        s.connect = false;
        s.dodge = -9;
        series.push(s);
    }
    let mut spec = if angle && axis.last_key == "rolling_friction" && axis.scale == 1.0 {
        PlotSpec::rolling_friction(title, series, fitted).ok()?
    } else {
        // The overlay is drawn in the parameter's SI unit; only unscaled axes get it.
        let mut spec = PlotSpec::new(title, axis.label(), response_label);
        spec.series = series;
        if axis.scale == 1.0 {
            // The lab's overlay speaks of μ_roll and degrees: relabel it for this parameter.
            let mut overlay = CalibrationOverlay::from_calibration(fitted, 101).ok()?;
            overlay.curve.label = format!(
                "fit: {:?}, residual SD {} ({} runs)",
                fitted.fit.model,
                sig(fitted.fit.residual_sd),
                fitted.observations
            );
            overlay.target.label = format!("target {}", sig(fitted.target.value()));
            overlay.estimate.label = format!("estimate {} = {}", axis.name, sig(fitted.estimate));
            spec.curves.push(overlay.curve);
            spec.levels.push(overlay.target);
            spec.marks.push(overlay.estimate);
        }
        spec.legend = plots::LegendPosition::UpperLeft;
        spec
    };
    spec.y_label = response_label.to_string();
    spec.subtitle = subtitle;
    spec.label_points_with_n();
    Some(spec)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::plan::Run;

    fn point(index: usize, x: f64, experiment: Option<Experiment>) -> Point {
        Point {
            index,
            stage: "sweep".into(),
            values: vec![("mu".into(), toml::Value::Float(x))],
            patches: vec![],
            repeats: 3,
            experiment,
        }
    }

    fn angle_labels() -> Labels {
        Labels {
            title: "t".into(),
            subtitle: None,
            response: "angle [°]".into(),
            angle: true,
        }
    }

    fn result(point: usize, repeat: usize, status: RunStatus, y: Option<f64>) -> RunResult {
        RunResult {
            run: Run {
                id: format!("p{point:03}-r{repeat:02}"),
                point,
                repeat,
                seed: 1,
            },
            status,
            detail: String::new(),
            response: y,
            wall_time: 1.0,
            version: "0".into(),
            reused: false,
        }
    }

    #[test]
    fn statistics_exclude_failed_runs_and_test_against_the_experiment() {
        let exp = Experiment {
            point: vec![],
            mean: 24.1,
            sd: Some(0.7),
            n: Some(6),
            tolerance: None,
            source: None,
        };
        let points = vec![point(0, 0.1, Some(exp.clone())), point(1, 0.2, None)];
        let results = vec![
            result(0, 0, RunStatus::Ok, Some(23.0)),
            result(0, 1, RunStatus::Ok, Some(24.0)),
            result(0, 2, RunStatus::Unstable, None),
            result(1, 0, RunStatus::Ok, Some(25.0)),
            result(1, 1, RunStatus::Failed, None),
            result(1, 2, RunStatus::NoResponse, None),
        ];
        let stats = point_stats(&points, &results);
        let s = stats[0].sample.unwrap();
        assert_eq!((s.n, s.mean), (2, 23.5));
        assert!(stats[0].note.contains("1 run(s)"));
        let welch = stats[0].welch.clone().unwrap().unwrap();
        let expected = welch_t_test(&s.summary(), &Summary::new(24.1, 0.7, 6).unwrap()).unwrap();
        assert_eq!(welch, expected);
        assert!(stats[0].student.clone().unwrap().is_ok());
        assert_eq!(stats[1].mean, Some(25.0));
        assert!(stats[1].sample.is_none() && stats[1].welch.is_none());
        // The plot has the simulation and the experiment as a level.
        let axis = choose_axis(&points, &[]).unwrap();
        assert_eq!(axis.unit, "-");
        let labels = angle_labels();
        let spec = grid_plot(
            &labels,
            &axis,
            &[PlotGroup {
                label: "simulation".into(),
                stats: &stats,
            }],
        )
        .unwrap();
        assert_eq!(spec.series.len(), 1);
        assert_eq!(spec.levels.len(), 1);
        // The experiment as the study file gives it, not as "24.10 ± 0.7000".
        assert_eq!(spec.levels[0].label, "experiment 24.1 ± 0.7 (n = 6)");
        assert!(plots::plot_svg(&spec).unwrap().contains("<svg"));
    }

    #[test]
    fn an_experiment_met_alike_by_every_series_is_drawn_once_under_its_base() {
        // Two values of a second parameter at each drop height (as a μ_roll sweep over the
        // validation heights): the experiment names only the drop height, so it is one series
        // labelled by the group, not one per μ_roll value labelled with a μ_roll it does not have.
        let exp = |x: f64, mean: f64| Experiment {
            point: vec![(
                "experiment.funnel_repose.drop_height".into(),
                toml::Value::Float(x),
            )],
            mean,
            sd: Some(0.7),
            n: Some(6),
            tolerance: None,
            source: None,
        };
        let mut points = Vec::new();
        for (k, (h, mean)) in [(0.09, 24.5), (0.105, 24.1)].into_iter().enumerate() {
            for (j, mu) in [0.01, 0.02].into_iter().enumerate() {
                let mut p = point(2 * k + j, mu, Some(exp(h, mean)));
                p.values = vec![
                    ("drop_height".into(), toml::Value::Float(h)),
                    ("mu_roll".into(), toml::Value::Float(mu)),
                ];
                points.push(p);
            }
        }
        let results: Vec<RunResult> = (0..points.len())
            .flat_map(|p| (0..2).map(move |r| result(p, r, RunStatus::Ok, Some(23.0 + r as f64))))
            .collect();
        // The metal base has the points, the pellet base none.
        let plot_two_bases = |points: &[Point], results: &[RunResult]| {
            let stats = point_stats(points, results);
            let axis = choose_axis(points, &[]).unwrap();
            assert_eq!(axis.name, "drop_height");
            let groups = [
                PlotGroup {
                    label: "metal base".into(),
                    stats: &stats,
                },
                PlotGroup {
                    label: "pellet base".into(),
                    stats: &stats[..0],
                },
            ];
            grid_plot(&angle_labels(), &axis, &groups).unwrap()
        };
        let spec = plot_two_bases(&points, &results);
        let names: Vec<&str> = spec.series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(
            names,
            [
                "metal base, mu_roll = 0.01, mean ± SD",
                "metal base, mu_roll = 0.02, mean ± SD",
                "experiment, metal base",
            ]
        );
        assert_eq!(spec.series[2].points.len(), 2);

        // An experiment that names μ_roll too meets one series only: it keeps that value and
        // the group in its label.
        for p in points
            .iter_mut()
            .filter(|p| p.values[1].1.as_float() != Some(0.01))
        {
            p.experiment = None;
        }
        let spec = plot_two_bases(&points, &results);
        assert_eq!(
            spec.series[2].label,
            "experiment, metal base, mu_roll = 0.01"
        );
        assert_eq!(spec.series.len(), 3);
    }

    #[test]
    fn lengths_are_drawn_in_millimetres() {
        let mut p0 = point(0, 0.0, None);
        p0.values = vec![("drop_height".into(), toml::Value::String("60 mm".into()))];
        let mut p1 = p0.clone();
        p1.values = vec![("drop_height".into(), toml::Value::Float(0.105))];
        let axis = choose_axis(
            &[p0.clone(), p1],
            &[(
                "drop_height".into(),
                vec![
                    super::super::patch::KeyPath::parse("experiment.funnel_repose.drop_height")
                        .unwrap(),
                ],
            )],
        )
        .unwrap();
        assert_eq!(axis.unit, "mm");
        assert_eq!(axis.last_key, "drop_height");
        assert!((axis.x(&p0.values[0].1).unwrap() - 60.0).abs() < 1e-9);
    }
}
