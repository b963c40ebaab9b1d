//! The study's plots as SVG and PNG: the paper's Figures 5–9 redrawn from this project's runs.
//!
//! - [`PlotSpec::drop_height`]: angle of repose against drop height H, simulation means ± SD
//!   (error bars, joined) against the experimental points (Figures 5, 6, 9);
//! - [`PlotSpec::sliding_friction_wall`]: angle against the particle–wall sliding friction μ_pw
//!   (Figure 7);
//! - [`PlotSpec::rolling_friction`]: angle against μ_roll with the fitted response and its
//!   pointwise confidence band, the calibration target (horizontal line) and the estimate with
//!   Fieller's interval (vertical band) (Figure 8).
//!
//! Inputs are plain points — x, mean, SD, n, an optional tolerance and label — in the units the
//! axis is labelled in (mm for drop heights, unlike the rest of repose-lab, which takes metres),
//! not simulation types. A point with a `tolerance` is an "about" value from the paper's text:
//! it is drawn hollow with a light ± tolerance bar, and the legend says so. Error bars are ± one
//! SD, as in the paper's figures.
//!
//! Text is rendered with the bundled DejaVu Sans (see `drawing`); [`write_plot`] writes both
//! files.

use std::path::{Path, PathBuf};

use plotters::chart::{ChartContext, SeriesAnno};
use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::element::ComposedElement;
use plotters::prelude::*;
use thiserror::Error;

use crate::calibration::{Calibration, Target};
use crate::drawing::{self, FAMILY};
use crate::experimental::{Base, ExperimentalData};
use crate::stats::t_quantile;

/// Default width of a plot [px].
pub const WIDTH: u32 = 1000;
/// Default height of a plot [px].
pub const HEIGHT: u32 = 650;

/// Why a plot could not be made.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The bundled font could not be registered.
    #[error("the bundled DejaVu Sans font could not be loaded")]
    Font,
    /// The spec has nothing to draw, or a value that cannot be drawn.
    #[error("cannot plot: {0}")]
    InvalidData(String),
    /// Plotting failed.
    #[error("drawing the plot failed: {0}")]
    Draw(String),
    /// Encoding the PNG failed.
    #[error("encoding the PNG failed: {0}")]
    Png(#[from] png::EncodingError),
    /// Writing a file failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The file
        path: PathBuf,
        /// The error
        source: std::io::Error,
    },
}

/// One plotted value: a mean with its scatter.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Position on the x axis [unit of the x label]
    pub x: f64,
    /// Mean [unit of the y label]
    pub mean: f64,
    /// Standard deviation, drawn as a ± SD error bar [unit of the y label]
    pub sd: Option<f64>,
    /// Number of values in the mean
    pub n: Option<usize>,
    /// Half-width of an "about" value: drawn hollow with a light bar [unit of the y label]
    pub tolerance: Option<f64>,
    /// Text written beside the point
    pub label: Option<String>,
}

impl Point {
    /// A bare mean at x.
    pub fn new(x: f64, mean: f64) -> Point {
        Point {
            x,
            mean,
            sd: None,
            n: None,
            tolerance: None,
            label: None,
        }
    }

    /// With a standard deviation and count.
    pub fn with_sd(self, sd: f64, n: usize) -> Point {
        Point {
            sd: Some(sd),
            n: Some(n),
            ..self
        }
    }

    /// As an "about" value with this tolerance.
    pub fn approximate(self, tolerance: f64) -> Point {
        Point {
            tolerance: Some(tolerance),
            ..self
        }
    }

    /// With text beside it.
    pub fn with_label(self, label: impl Into<String>) -> Point {
        Point {
            label: Some(label.into()),
            ..self
        }
    }

    /// Whether it is an "about" value.
    pub fn is_approximate(&self) -> bool {
        self.tolerance.is_some()
    }
}

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// ●
    Circle,
    /// ■
    Square,
    /// ▲
    Triangle,
    /// ◆
    Diamond,
}

/// An RGB colour.
pub type Colour = [u8; 3];

/// Colours that read well together and in grey.
pub mod palette {
    use super::Colour;
    /// Simulations, metal base
    pub const BLUE: Colour = [31, 87, 180];
    /// Experiments, metal base
    pub const RED: Colour = [200, 40, 40];
    /// Simulations, pellet base
    pub const GREEN: Colour = [30, 140, 70];
    /// Experiments, pellet base
    pub const ORANGE: Colour = [220, 120, 20];
    /// Fits and targets
    pub const PURPLE: Colour = [110, 60, 160];
    /// Reference lines
    pub const GREY: Colour = [90, 90, 90];
}

/// A set of points drawn alike, with one legend entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text
    pub label: String,
    /// The points
    pub points: Vec<Point>,
    /// Marker
    pub marker: Marker,
    /// Colour
    pub colour: Colour,
    /// Join the means with a line, in increasing x
    pub connect: bool,
    /// Draw the markers and bars this many pixels right of their x, so that series at the same
    /// x do not hide each other's error bars [px]
    pub dodge: i32,
}

impl Series {
    /// Simulation means ± SD: filled circles, joined.
    pub fn simulation(label: impl Into<String>, points: Vec<Point>, colour: Colour) -> Series {
        Series {
            label: label.into(),
            points,
            marker: Marker::Circle,
            colour,
            connect: true,
            dodge: 0,
        }
    }

    /// Experimental points: squares, not joined, drawn 9 px right of their x so that they do not
    /// hide a simulation's error bar at the same x.
    pub fn experiment(label: impl Into<String>, points: Vec<Point>, colour: Colour) -> Series {
        Series {
            label: label.into(),
            points,
            marker: Marker::Square,
            colour,
            connect: false,
            dodge: 9,
        }
    }

    /// The paper's experimental angles on `base`, with x the drop height in mm: the stated
    /// means ± SD and the "about" values, and nothing where the paper states nothing.
    pub fn paper_experiment(data: &ExperimentalData, base: Base, colour: Colour) -> Series {
        let mut points: Vec<Point> = Vec::new();
        for o in data.experiment.iter().filter(|o| o.base == base) {
            for &h in &o.drop_heights {
                let mut p = Point::new(h * 1e3, o.mean);
                p.sd = o.sd;
                p.n = o.n.map(|n| n.smallest());
                p.tolerance = o.tolerance;
                points.push(p);
            }
        }
        points.sort_by(|a, b| a.x.total_cmp(&b.x));
        let base_name = match base {
            Base::Metal => "metal base",
            Base::Pellet => "pellet base",
        };
        Series::experiment(
            format!("experiment, {base_name} (paper, mean ± SD)"),
            points,
            colour,
        )
    }
}

/// A fitted curve, optionally with a band (e.g. its pointwise confidence band).
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend text
    pub label: String,
    /// (x, y) along the curve
    pub points: Vec<(f64, f64)>,
    /// A band about it
    pub band: Option<Band>,
    /// Colour
    pub colour: Colour,
}

/// A band about a curve: its lower and upper edges along x.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// (x, lower, upper) [units of the axes]
    pub points: Vec<(f64, f64, f64)>,
    /// Legend text
    pub label: String,
}

/// A horizontal reference line (e.g. the calibration target), with an optional band.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// Height [unit of the y label]
    pub y: f64,
    /// Legend text
    pub label: String,
    /// (lower, upper) of a band about it
    pub band: Option<(f64, f64)>,
    /// Colour
    pub colour: Colour,
}

/// A vertical reference line (e.g. the calibrated value), with an optional band whose ends may
/// be open (an unbounded interval runs to the edge of the plot).
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// Position [unit of the x label]
    pub x: f64,
    /// Legend text
    pub label: String,
    /// (lower, upper) of a band about it; `None` ends run to the plot's edge
    pub band: Option<(Option<f64>, Option<f64>)>,
    /// Legend text of the band
    pub band_label: String,
    /// Colour
    pub colour: Colour,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPosition {
    /// Top left, inside the plot
    UpperLeft,
    /// Top right, inside the plot
    UpperRight,
    /// Bottom left, inside the plot
    LowerLeft,
    /// Bottom right, inside the plot
    LowerRight,
}

/// Everything one plot shows.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSpec {
    /// Title, top left
    pub title: String,
    /// A smaller line under the title (conditions, sources)
    pub subtitle: Option<String>,
    /// x-axis label, with its unit
    pub x_label: String,
    /// y-axis label, with its unit
    pub y_label: String,
    /// Point series
    pub series: Vec<Series>,
    /// Fitted curves
    pub curves: Vec<Curve>,
    /// Horizontal lines
    pub levels: Vec<Level>,
    /// Vertical lines
    pub marks: Vec<Mark>,
    /// Fixed x range; `None` fits the data with a margin
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data with a margin
    pub y_range: Option<(f64, f64)>,
    /// Legend position
    pub legend: LegendPosition,
    /// Size [px]
    pub width: u32,
    /// Size [px]
    pub height: u32,
}

impl PlotSpec {
    /// An empty plot with these labels, at the default size.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> PlotSpec {
        PlotSpec {
            title: title.into(),
            subtitle: None,
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            curves: Vec::new(),
            levels: Vec::new(),
            marks: Vec::new(),
            x_range: None,
            y_range: None,
            legend: LegendPosition::UpperRight,
            width: WIDTH,
            height: HEIGHT,
        }
    }

    /// Rows of the legend: one a series, one for hollow "about" values if there are any, one a
    /// curve and its band, a level, a mark and its band (the order `draw` writes them in).
    pub fn legend_entries(&self) -> usize {
        let approximate = self
            .series
            .iter()
            .flat_map(|s| &s.points)
            .any(Point::is_approximate);
        self.series.len()
            + usize::from(approximate)
            + self
                .curves
                .iter()
                .map(|c| 1 + usize::from(c.band.is_some()))
                .sum::<usize>()
            + self.levels.len()
            + self
                .marks
                .iter()
                .map(|m| 1 + usize::from(m.band.is_some()))
                .sum::<usize>()
    }

    /// Writes "n = …" beside every point that has a count and no label of its own.
    pub fn label_points_with_n(&mut self) {
        for p in self.series.iter_mut().flat_map(|s| s.points.iter_mut()) {
            if let (None, Some(n)) = (&p.label, p.n) {
                p.label = Some(format!("n = {n}"));
            }
        }
    }

    /// Angle of repose against drop height (the paper's Figures 5, 6 and 9); x in mm.
    pub fn drop_height(title: impl Into<String>, series: Vec<Series>) -> PlotSpec {
        PlotSpec {
            series,
            ..PlotSpec::new(title, "drop height H [mm]", "angle of repose [°]")
        }
    }

    /// Angle of repose against the particle–wall sliding friction (the paper's Figure 7).
    pub fn sliding_friction_wall(title: impl Into<String>, series: Vec<Series>) -> PlotSpec {
        PlotSpec {
            series,
            legend: LegendPosition::LowerRight,
            ..PlotSpec::new(
                title,
                "particle–wall sliding friction μ_pw [-]",
                "angle of repose [°]",
            )
        }
    }

    /// Angle of repose against rolling friction with the calibration drawn over it (the paper's
    /// Figure 8): the fitted mean response and its pointwise confidence band, the target, and
    /// the estimate with Fieller's interval.
    pub fn rolling_friction(
        title: impl Into<String>,
        series: Vec<Series>,
        calibration: &Calibration,
    ) -> Result<PlotSpec, PlotError> {
        let mut spec = PlotSpec {
            series,
            legend: LegendPosition::UpperLeft,
            ..PlotSpec::new(title, "rolling friction μ_roll [-]", "angle of repose [°]")
        };
        let overlay = CalibrationOverlay::from_calibration(calibration, 101)?;
        spec.curves.push(overlay.curve);
        spec.levels.push(overlay.target);
        spec.marks.push(overlay.estimate);
        Ok(spec)
    }
}

/// The pieces of a calibration that a plot draws.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationOverlay {
    /// The fitted mean response with its pointwise confidence band
    pub curve: Curve,
    /// The target, with the confidence interval of its mean when it was measured
    pub target: Level,
    /// The estimate and its interval
    pub estimate: Mark,
}

impl CalibrationOverlay {
    /// The overlay of `calibration`, the curve sampled at `samples` points over the design range
    /// widened to hold the interval. The band is ŷ(x) ± t·se(ŷ(x)) with the interval's t, so the
    /// interval's ends are where the band crosses the target (for an exact target).
    pub fn from_calibration(
        calibration: &Calibration,
        samples: usize,
    ) -> Result<CalibrationOverlay, PlotError> {
        let fit = &calibration.fit;
        let level = calibration.confidence;
        let t = t_quantile(0.5 * (1.0 + level), fit.degrees_of_freedom as f64)
            .map_err(|e| PlotError::InvalidData(e.to_string()))?;
        let (mut lo, mut hi) = fit.x_range;
        for end in [calibration.interval.lower, calibration.interval.upper]
            .into_iter()
            .flatten()
            .chain([calibration.estimate])
        {
            lo = lo.min(end);
            hi = hi.max(end);
        }
        let samples = samples.max(2);
        let xs: Vec<f64> = (0..samples)
            .map(|i| lo + (hi - lo) * i as f64 / (samples - 1) as f64)
            .collect();
        let terms: Vec<String> = fit
            .coefficients
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let sign = if c.value < 0.0 { "−" } else { "+" };
                match k {
                    0 => format!("{:.2}", c.value),
                    1 => format!("{sign} {:.1} μ_roll", c.value.abs()),
                    _ => format!("{sign} {:.0} μ_roll²", c.value.abs()),
                }
            })
            .collect();
        let curve = Curve {
            label: format!(
                "fit: {} (residual SD {:.2}°, {} runs)",
                terms.join(" "),
                fit.residual_sd,
                calibration.observations
            ),
            points: xs.iter().map(|&x| (x, fit.mean_at(x))).collect(),
            band: Some(Band {
                points: xs
                    .iter()
                    .map(|&x| {
                        let (m, s) = (fit.mean_at(x), t * fit.standard_error_at(x));
                        (x, m - s, m + s)
                    })
                    .collect(),
                label: format!("{:.0} % confidence band of the mean", 100.0 * level),
            }),
            colour: palette::PURPLE,
        };
        let target_value = calibration.target.value();
        let target = Level {
            y: target_value,
            label: format!("target {target_value:.1}°"),
            band: match calibration.target {
                Target::Value(_) => None,
                Target::Measured(s) => s
                    .confidence_interval(level)
                    .ok()
                    .map(|i| (i.lower, i.upper)),
            },
            colour: palette::GREY,
        };
        let end = |v: Option<f64>| v.map_or("∞".to_string(), |v| format!("{v:.4}"));
        let estimate = Mark {
            x: calibration.estimate,
            label: format!("estimate μ_roll = {:.4}", calibration.estimate),
            band: Some((calibration.interval.lower, calibration.interval.upper)),
            band_label: format!(
                "{:.0} % interval (Fieller) [{}, {}]",
                100.0 * level,
                end(calibration.interval.lower),
                end(calibration.interval.upper)
            ),
            colour: palette::RED,
        };
        Ok(CalibrationOverlay {
            curve,
            target,
            estimate,
        })
    }
}

/// Writes the plot as SVG to `svg_path` and as PNG to `png_path`.
pub fn write_plot(spec: &PlotSpec, svg_path: &Path, png_path: &Path) -> Result<(), PlotError> {
    let svg = plot_svg(spec)?;
    repose_case::confined::write(svg_path, svg).map_err(|source| PlotError::Io {
        path: svg_path.to_path_buf(),
        source,
    })?;
    let png = plot_png(spec)?;
    repose_case::confined::write(png_path, png).map_err(|source| PlotError::Io {
        path: png_path.to_path_buf(),
        source,
    })
}

/// The plot as an SVG document.
pub fn plot_svg(spec: &PlotSpec) -> Result<String, PlotError> {
    let ranges = prepare(spec)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (spec.width, spec.height)).into_drawing_area();
        draw(&root, spec, ranges).map_err(draw_error)?;
        root.present().map_err(draw_error)?;
    }
    Ok(svg)
}

/// The plot as the bytes of an RGB PNG file of `spec.width` × `spec.height` px.
pub fn plot_png(spec: &PlotSpec) -> Result<Vec<u8>, PlotError> {
    let ranges = prepare(spec)?;
    let mut rgb = vec![0u8; spec.width as usize * spec.height as usize * 3];
    {
        let root =
            BitMapBackend::with_buffer(&mut rgb, (spec.width, spec.height)).into_drawing_area();
        draw(&root, spec, ranges).map_err(draw_error)?;
        root.present().map_err(draw_error)?;
    }
    Ok(drawing::encode_png(&rgb, spec.width, spec.height)?)
}

fn draw_error(error: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(error.to_string())
}

type Range2 = ((f64, f64), (f64, f64));

/// Registers the font, checks the spec and finds the axis ranges.
fn prepare(spec: &PlotSpec) -> Result<Range2, PlotError> {
    drawing::register_fonts().map_err(|()| PlotError::Font)?;
    if spec.width < 200 || spec.height < 150 {
        return Err(PlotError::InvalidData(format!(
            "{} × {} px is too small (at least 200 × 150)",
            spec.width, spec.height
        )));
    }
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for s in &spec.series {
        for p in &s.points {
            let spread = p.sd.unwrap_or(0.0).max(p.tolerance.unwrap_or(0.0));
            for (what, v) in [("x", p.x), ("mean", p.mean), ("sd or tolerance", spread)] {
                if !v.is_finite() || (what == "sd or tolerance" && v < 0.0) {
                    return Err(PlotError::InvalidData(format!(
                        "series '{}': {what} = {v}",
                        s.label
                    )));
                }
            }
            xs.push(p.x);
            ys.extend([p.mean - spread, p.mean + spread]);
        }
    }
    for c in &spec.curves {
        for &(x, y) in &c.points {
            xs.push(x);
            ys.push(y);
        }
        if let Some(band) = &c.band {
            for &(_, lo, hi) in &band.points {
                ys.extend([lo, hi]);
            }
        }
    }
    for l in &spec.levels {
        ys.push(l.y);
        if let Some((lo, hi)) = l.band {
            ys.extend([lo, hi]);
        }
    }
    for m in &spec.marks {
        xs.push(m.x);
    }
    if xs.is_empty() || ys.is_empty() {
        return Err(PlotError::InvalidData("nothing to plot".to_string()));
    }
    if xs.iter().chain(&ys).any(|v| !v.is_finite()) {
        return Err(PlotError::InvalidData(
            "a curve, level or mark is not finite".to_string(),
        ));
    }
    let padded = |values: &[f64], fraction: f64| {
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        (lo - fraction * span, hi + fraction * span)
    };
    let x = spec.x_range.unwrap_or_else(|| padded(&xs, 0.06));
    // Room above (or below) the data for the legend box and the "n = …" labels over the top
    // points, in pixels of the plotting area, so that the box covers no data. At most 60 % of
    // the plot goes to it: a legend of more than about 12 rows (at the default size) can cover
    // data, and a taller `height` then makes room.
    let y = spec.y_range.unwrap_or_else(|| {
        let (lo, hi) = padded(&ys, 0.08);
        let plot_px = (f64::from(spec.height)
            - f64::from(title_height(spec) + 2 * MARGIN + X_LABEL_AREA))
        .max(1.0);
        let legend_px =
            f64::from(LEGEND_FRAME + LEGEND_ROW * spec.legend_entries() as u32 + POINT_LABEL_RISE);
        let fraction = (legend_px / plot_px).clamp(0.0, 0.6);
        let span = (hi - lo) / (1.0 - fraction);
        match spec.legend {
            LegendPosition::UpperLeft | LegendPosition::UpperRight => (lo, lo + span),
            LegendPosition::LowerLeft | LegendPosition::LowerRight => (hi - span, hi),
        }
    });
    if !(x.0 < x.1 && y.0 < y.1) {
        return Err(PlotError::InvalidData(format!(
            "empty axis range x {x:?}, y {y:?}"
        )));
    }
    Ok((x, y))
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

const MARGIN: u32 = 20;
const MARKER_SIZE: i32 = 6;
const X_LABEL_AREA: u32 = 56;
/// The legend box as plotters draws it with a 15 px font, measured in our SVGs (88 px for four
/// rows, 124 px for six, 5 px from the plot's edge): its padding and offset, and one row [px].
const LEGEND_FRAME: u32 = 21;
const LEGEND_ROW: u32 = 18;
/// How far a point's "n = …" label reaches above the point, with a gap [px].
const POINT_LABEL_RISE: u32 = 30;

/// Height of the title (and subtitle) strip [px].
fn title_height(spec: &PlotSpec) -> u32 {
    if spec.subtitle.is_some() { 62 } else { 46 }
}

fn rgb(c: Colour) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Vertices of a marker of half-size `r` px about (0, 0), y down.
fn marker_vertices(marker: Marker, r: i32) -> Vec<(i32, i32)> {
    match marker {
        Marker::Circle => (0..20)
            .map(|i| {
                let a = std::f64::consts::TAU * f64::from(i) / 20.0;
                (
                    (f64::from(r) * a.cos()).round() as i32,
                    (f64::from(r) * a.sin()).round() as i32,
                )
            })
            .collect(),
        Marker::Square => vec![(-r, -r), (r, -r), (r, r), (-r, r)],
        Marker::Triangle => vec![(0, -r - 1), (r + 1, r), (-r - 1, r)],
        Marker::Diamond => vec![(0, -r - 2), (r + 1, 0), (0, r + 2), (-r - 1, 0)],
    }
}

type MarkerElement<C, DB> = ComposedElement<C, DB, Polygon<(i32, i32)>, PathElement<(i32, i32)>>;

/// A marker at `at`, shifted `dodge` px right: filled, or hollow (white inside) for "about"
/// values.
fn marker_at<C, DB: DrawingBackend>(
    at: C,
    dodge: i32,
    marker: Marker,
    colour: RGBColor,
    hollow: bool,
) -> MarkerElement<C, DB> {
    let vertices: Vec<(i32, i32)> = marker_vertices(marker, MARKER_SIZE)
        .into_iter()
        .map(|(x, y)| (x + dodge, y))
        .collect();
    let mut outline = vertices.clone();
    outline.push(vertices[0]);
    let fill = if hollow { WHITE } else { colour };
    EmptyElement::at(at)
        + Polygon::new(vertices, fill.filled())
        + PathElement::new(outline, colour.stroke_width(2))
}

/// A tick label: enough decimals for ticks about span/20 apart, trailing zeros dropped
/// ("0.005", "0.01", "60").
///
/// Values below 10⁻³ or from 10⁴ in size are written in scientific notation ("1.8e-5"), so that
/// a tick label stays short (issue 13: "0.000018" ran under the y-axis title).
fn tick_label(value: f64, span: f64) -> String {
    let size = value.abs().max(span.abs());
    if value != 0.0 && !(1e-3..1e4).contains(&size) {
        return crate::bayes::plots::tick_text(value, span);
    }
    let decimals = (-(span / 20.0).log10()).ceil().clamp(0.0, 10.0) as usize;
    let text = format!("{value:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    };
    if text == "-0" { "0".to_string() } else { text }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    spec: &PlotSpec,
    ((x0, x1), (y0, y1)): Range2,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (title_area, chart_area) = root.split_vertically(title_height(spec));
    title_area.draw_text(
        &spec.title,
        &TextStyle::from((FAMILY, 24).into_font()).color(&BLACK),
        (MARGIN as i32, 10),
    )?;
    if let Some(subtitle) = &spec.subtitle {
        title_area.draw_text(
            subtitle,
            &TextStyle::from((FAMILY, 15).into_font()).color(&BLACK.mix(0.7)),
            (MARGIN as i32, 40),
        )?;
    }
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(76.max(crate::bayes::plots::y_label_area(y0, y1)))
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let x_format = move |v: &f64| tick_label(*v, x1 - x0);
    let y_format = move |v: &f64| tick_label(*v, y1 - y0);
    chart
        .configure_mesh()
        .light_line_style(BLACK.mix(0.03))
        .bold_line_style(BLACK.mix(0.10))
        .x_desc(spec.x_label.as_str())
        .y_desc(spec.y_label.as_str())
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format)
        .label_style((FAMILY, 16))
        .axis_desc_style((FAMILY, 19))
        .draw()?;

    // Bands first, so everything else lies on top.
    for m in &spec.marks {
        if let Some((lo, hi)) = m.band {
            let (a, b) = (lo.unwrap_or(x0).max(x0), hi.unwrap_or(x1).min(x1));
            chart.draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                rgb(m.colour).mix(0.12).filled(),
            )))?;
        }
    }
    for c in &spec.curves {
        if let Some(band) = &c.band {
            let mut outline: Vec<(f64, f64)> =
                band.points.iter().map(|&(x, _, hi)| (x, hi)).collect();
            outline.extend(band.points.iter().rev().map(|&(x, lo, _)| (x, lo)));
            chart.draw_series(std::iter::once(Polygon::new(
                outline,
                rgb(c.colour).mix(0.18).filled(),
            )))?;
        }
    }
    for l in &spec.levels {
        if let Some((lo, hi)) = l.band {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x0, lo), (x1, hi)],
                rgb(l.colour).mix(0.10).filled(),
            )))?;
        }
    }

    // Lines.
    for c in &spec.curves {
        chart.draw_series(LineSeries::new(
            c.points.iter().copied(),
            rgb(c.colour).stroke_width(3),
        ))?;
    }
    for l in &spec.levels {
        chart.draw_series(DashedLineSeries::new(
            [(x0, l.y), (x1, l.y)],
            10,
            6,
            rgb(l.colour).stroke_width(2),
        ))?;
    }
    for m in &spec.marks {
        chart.draw_series(DashedLineSeries::new(
            [(m.x, y0), (m.x, y1)],
            8,
            5,
            rgb(m.colour).stroke_width(2),
        ))?;
    }

    // Point series: joining line, then error bars, markers and labels, all drawn in pixels
    // about each point's anchor so that a series can be shifted sideways (`dodge`).
    for s in &spec.series {
        let colour = rgb(s.colour);
        if s.connect && s.points.len() > 1 {
            let mut line: Vec<(f64, f64)> = s.points.iter().map(|p| (p.x, p.mean)).collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart.draw_series(LineSeries::new(line, colour.mix(0.6).stroke_width(2)))?;
        }
        for p in &s.points {
            let anchor = chart.backend_coord(&(p.x, p.mean));
            let dx = s.dodge;
            let (bar, style) = match (p.sd, p.tolerance) {
                (Some(sd), _) => (Some(sd), colour.stroke_width(2)),
                (None, Some(tol)) => (Some(tol), colour.mix(0.45).stroke_width(2)),
                (None, None) => (None, colour.stroke_width(2)),
            };
            if let Some(half) = bar {
                let top = chart.backend_coord(&(p.x, p.mean + half)).1 - anchor.1;
                let bottom = chart.backend_coord(&(p.x, p.mean - half)).1 - anchor.1;
                for path in [
                    vec![(dx, top), (dx, bottom)],
                    vec![(dx - 5, top), (dx + 5, top)],
                    vec![(dx - 5, bottom), (dx + 5, bottom)],
                ] {
                    chart
                        .plotting_area()
                        .draw(&(EmptyElement::at((p.x, p.mean)) + PathElement::new(path, style)))?;
                }
            }
        }
        for p in &s.points {
            chart.plotting_area().draw(&marker_at(
                (p.x, p.mean),
                s.dodge,
                s.marker,
                colour,
                p.is_approximate(),
            ))?;
            if let Some(label) = &p.label {
                // A light box under the text keeps it readable over lines and grid.
                let (left, top) = (s.dodge + 11, -22);
                let width = 8 * label.chars().count() as i32 + 4;
                chart.plotting_area().draw(
                    &(EmptyElement::at((p.x, p.mean))
                        + Rectangle::new(
                            [(left, top), (left + width, top + 18)],
                            WHITE.mix(0.85).filled(),
                        )),
                )?;
                chart.plotting_area().draw(
                    &(EmptyElement::at((p.x, p.mean))
                        + Text::new(
                            label.clone(),
                            (s.dodge + 13, -21),
                            (FAMILY, 14).into_font().color(&BLACK.mix(0.8)),
                        )),
                )?;
            }
        }
    }

    // Legend entries, in reading order: data, fits, reference lines.
    let swatch = |colour: RGBColor, alpha: f64| {
        move |(x, y): (i32, i32)| {
            Rectangle::new([(x, y - 6), (x + 20, y + 6)], colour.mix(alpha).filled())
        }
    };
    let stroke = |colour: RGBColor, width: u32| {
        move |(x, y): (i32, i32)| {
            PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(width))
        }
    };
    for s in &spec.series {
        let (marker, colour) = (s.marker, rgb(s.colour));
        legend_entry(&mut chart, &s.label)?
            .legend(move |(x, y)| marker_at((x + 10, y), 0, marker, colour, false));
    }
    if spec
        .series
        .iter()
        .flat_map(|s| &s.points)
        .any(Point::is_approximate)
    {
        legend_entry(
            &mut chart,
            "hollow: 'about' value from the paper's text, ± its tolerance",
        )?
        .legend(|(x, y)| {
            marker_at(
                (x + 10, y),
                0,
                Marker::Square,
                RGBColor(110, 110, 110),
                true,
            )
        });
    }
    for c in &spec.curves {
        legend_entry(&mut chart, &c.label)?.legend(stroke(rgb(c.colour), 3));
        if let Some(band) = &c.band {
            legend_entry(&mut chart, &band.label)?.legend(swatch(rgb(c.colour), 0.3));
        }
    }
    for l in &spec.levels {
        legend_entry(&mut chart, &l.label)?.legend(stroke(rgb(l.colour), 2));
    }
    for m in &spec.marks {
        legend_entry(&mut chart, &m.label)?.legend(stroke(rgb(m.colour), 2));
        if m.band.is_some() {
            legend_entry(&mut chart, &m.band_label)?.legend(swatch(rgb(m.colour), 0.25));
        }
    }

    let position = match spec.legend {
        LegendPosition::UpperLeft => SeriesLabelPosition::UpperLeft,
        LegendPosition::UpperRight => SeriesLabelPosition::UpperRight,
        LegendPosition::LowerLeft => SeriesLabelPosition::LowerLeft,
        LegendPosition::LowerRight => SeriesLabelPosition::LowerRight,
    };
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.3))
        .label_font((FAMILY, 15))
        .draw()?;
    Ok(())
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// An empty series that only carries a legend entry.
fn legend_entry<'a, 'b, DB: DrawingBackend + 'a>(
    chart: &'b mut Chart<'a, DB>,
    label: &str,
) -> Result<&'b mut SeriesAnno<'a, DB>, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>> {
    Ok(chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
        .label(label))
}

#[cfg(test)]
mod tests {
    use super::tick_label;

    #[test]
    fn tick_labels_are_short_and_exact() {
        assert_eq!(tick_label(60.0, 110.0), "60");
        assert_eq!(tick_label(0.005, 0.055), "0.005");
        assert_eq!(tick_label(0.01, 0.055), "0.01");
        assert_eq!(tick_label(0.015000000000000001, 0.055), "0.015");
        assert_eq!(tick_label(29.0, 7.0), "29");
        // Small and large values in scientific notation (they ran under the axis title).
        assert_eq!(tick_label(0.000018, 0.00002), "1.8e-5");
        assert_eq!(tick_label(0.0, 0.00002), "0");
        assert_eq!(tick_label(25000.0, 20000.0), "2.5e4");
        assert_eq!(tick_label(22.5, 7.0), "22.5");
        assert_eq!(tick_label(-0.0001, 1.0), "0");
    }
}
