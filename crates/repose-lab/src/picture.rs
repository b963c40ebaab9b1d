//! Side view of a pile with its angle measurement, as SVG and PNG.
//!
//! The picture is the projection of the pile onto the plate frame's x–z plane, at true scale
//! (one millimetre is as long across as up), the view the silhouette method calls 0°:
//!
//! - the spheres as circles of their true radius, coloured by the height of their centre
//!   (viridis, plate to top),
//!   drawn back to front;
//! - the plate as a grey bar under z = 0;
//! - the outline of the 0° view (thin black) and its two fitted flanks (red), over the range each
//!   fit used;
//! - the height-and-base triangle, dashed blue: apex (0, h), base corners (±R_base, 0);
//! - the angles of all three methods written on it, axes in mm.
//!
//! Text is rendered with the bundled DejaVu Sans (see `drawing`).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use thiserror::Error;

use crate::angle::silhouette::outline;
use crate::angle::{Flank, PileMeasurement};
use crate::drawing;
use crate::pile::Pile;

/// Width of the pictures [px].
pub const WIDTH: u32 = 1200;
/// Height of the pictures [px].
pub const HEIGHT: u32 = 700;

/// Why a picture could not be made.
#[derive(Debug, Error)]
pub enum PictureError {
    /// The bundled font could not be registered.
    #[error("the bundled DejaVu Sans font could not be loaded")]
    Font,
    /// Plotting failed.
    #[error("drawing the side view failed: {0}")]
    Draw(String),
    /// Encoding the PNG failed.
    #[error("encoding the PNG failed: {0}")]
    Png(#[from] png::EncodingError),
    /// Writing a file failed.
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Writes the side view as SVG to `svg_path` and as a 1200 × 700 px PNG to `png_path`.
pub fn write_side_view(
    pile: &Pile,
    measurement: &PileMeasurement,
    svg_path: &Path,
    png_path: &Path,
    title: &str,
) -> Result<(), PictureError> {
    write_file(svg_path, side_view_svg(pile, measurement, title)?)?;
    write_file(png_path, side_view_png(pile, measurement, title)?)
}

/// Writes a picture's bytes to `path`.
pub(crate) fn write_file(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), PictureError> {
    repose_case::confined::write(path, bytes).map_err(|source| PictureError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The side view as an SVG document (for embedding in reports).
pub fn side_view_svg(
    pile: &Pile,
    measurement: &PileMeasurement,
    title: &str,
) -> Result<String, PictureError> {
    register_fonts()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, pile, measurement, title).map_err(draw_error)?;
        root.present().map_err(draw_error)?;
    }
    Ok(svg)
}

/// The side view as the bytes of a 1200 × 700 px RGB PNG file.
pub fn side_view_png(
    pile: &Pile,
    measurement: &PileMeasurement,
    title: &str,
) -> Result<Vec<u8>, PictureError> {
    register_fonts()?;
    let mut rgb = vec![0u8; WIDTH as usize * HEIGHT as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, pile, measurement, title).map_err(draw_error)?;
        root.present().map_err(draw_error)?;
    }
    Ok(drawing::encode_png(&rgb, WIDTH, HEIGHT)?)
}

pub(crate) fn register_fonts() -> Result<(), PictureError> {
    drawing::register_fonts().map_err(|()| PictureError::Font)
}

pub(crate) fn draw_error(error: impl std::fmt::Display) -> PictureError {
    PictureError::Draw(error.to_string())
}

pub(crate) type DrawResult<DB> =
    Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A chart in millimetres on both axes.
pub(crate) type MmChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Margins and label areas of the chart [px].
pub(crate) const MARGIN: u32 = 20;
pub(crate) const TITLE_HEIGHT: u32 = 40;
pub(crate) const X_LABEL_AREA: u32 = 50;
pub(crate) const Y_LABEL_AREA: u32 = 70;

/// The chart over `x` and `y` [mm] in `area`, with the margin and label areas above.
pub(crate) fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<MmChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x, y)
}

/// The chart's faint grid and its axes, described `x_desc` and `y_desc`.
pub(crate) fn draw_mesh<DB: DrawingBackend>(
    chart: &mut MmChart<'_, DB>,
    x_desc: &str,
    y_desc: &str,
) -> DrawResult<DB> {
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
}

/// The legend of the labelled series, top right.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut MmChart<'a, DB>,
) -> DrawResult<DB> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 15))
        .draw()
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pile: &Pile,
    measurement: &PileMeasurement,
    title: &str,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (title_area, chart_area) = root.split_vertically(TITLE_HEIGHT);
    title_area.draw_text(
        title,
        &TextStyle::from(("sans-serif", 24).into_font()).color(&BLACK),
        (MARGIN as i32, 10),
    )?;

    // True scale: the same number of pixels per millimetre on both axes.
    let mm = 1e3;
    let plate_radius = pile.plate_radius() * mm;
    let plate_thickness = (0.02 * plate_radius).max(2.0);
    let x_extent = pile
        .spheres()
        .iter()
        .map(|s| (s.position.x.abs() + s.radius) * mm)
        .fold(plate_radius, f64::max)
        * 1.08;
    let z_top = pile
        .spheres()
        .iter()
        .map(|s| s.top() * mm)
        .fold(measurement.height * mm, f64::max);
    let z_needed = z_top * 1.35 + plate_thickness * 2.0;
    let (area_w, area_h) = chart_area.dim_in_pixel();
    let plot_w = f64::from(area_w.saturating_sub(2 * MARGIN + Y_LABEL_AREA).max(1));
    let plot_h = f64::from(area_h.saturating_sub(2 * MARGIN + X_LABEL_AREA).max(1));
    let scale = (plot_w / (2.0 * x_extent)).min(plot_h / z_needed); // px per mm
    let x_half = plot_w / scale / 2.0;
    let z_min = -2.0 * plate_thickness;
    let z_max = z_min + plot_h / scale;

    let mut chart = build_chart(&chart_area, -x_half..x_half, z_min..z_max)?;
    draw_mesh(&mut chart, "x [mm]", "z [mm]")?;
    // The chart's pixels per millimetre, as built (equal to `scale` up to rounding).
    let (px_w, _) = chart.plotting_area().dim_in_pixel();
    let pixels_per_mm = f64::from(px_w) / (2.0 * x_half);

    // Plate.
    chart.draw_series(std::iter::once(Rectangle::new(
        [(-plate_radius, -plate_thickness), (plate_radius, 0.0)],
        RGBColor(150, 150, 150).filled(),
    )))?;

    // Spheres, back (large y) to front, coloured by height.
    let mut order: Vec<usize> = (0..pile.len()).collect();
    order.sort_by(|&i, &j| {
        let (a, b) = (pile.spheres()[i].position.y, pile.spheres()[j].position.y);
        b.total_cmp(&a)
    });
    let z_scale = z_top.max(1e-9);
    chart.draw_series(order.iter().map(|&i| {
        let s = &pile.spheres()[i];
        let colour = viridis(s.position.z * mm / z_scale);
        Circle::new(
            (s.position.x * mm, s.position.z * mm),
            s.radius * mm * pixels_per_mm,
            colour.mix(0.85).filled(),
        )
    }))?;
    chart.draw_series(order.iter().map(|&i| {
        let s = &pile.spheres()[i];
        Circle::new(
            (s.position.x * mm, s.position.z * mm),
            s.radius * mm * pixels_per_mm,
            BLACK.mix(0.35).stroke_width(1),
        )
    }))?;

    // Outline of the 0° view and its fitted flanks.
    let step = pile.max_radius() * 0.5;
    if step > 0.0 {
        chart
            .draw_series(LineSeries::new(
                outline(pile, 0.0, step)
                    .into_iter()
                    .map(|(u, z)| (u * mm, z * mm)),
                BLACK.stroke_width(1),
            ))?
            .label("outline, view 0°")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(1)));
    }
    let red = RGBColor(220, 30, 30);
    let mut labelled = false;
    for fit in measurement.silhouette.view(0.0) {
        let (from, to) = match fit.flank {
            Flank::Right => (fit.range.from, fit.range.to),
            Flank::Left => (-fit.range.to, -fit.range.from),
        };
        let series = chart.draw_series(LineSeries::new(
            [from, to].map(|u| (u * mm, fit.line.at(u) * mm)),
            red.stroke_width(3),
        ))?;
        if !labelled {
            series
                .label("silhouette flank fits, view 0°")
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], red.stroke_width(3)));
            labelled = true;
        }
    }

    // Height-and-base triangle.
    let h = measurement.height * mm;
    let r_base = measurement.base_radius * mm;
    let blue = RGBColor(20, 60, 200);
    chart
        .draw_series(DashedLineSeries::new(
            [(-r_base, 0.0), (0.0, h), (r_base, 0.0)],
            10,
            6,
            blue.stroke_width(2),
        ))?
        .label(format!(
            "height/base: h = {:.1} mm, R_base = {:.1} mm",
            h, r_base
        ))
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], blue.stroke_width(2)));
    chart.draw_series(DashedLineSeries::new(
        [(0.0, 0.0), (0.0, h)],
        4,
        4,
        blue.stroke_width(1),
    ))?;

    draw_legend(&mut chart)?;

    // The angles, top left inside the plot.
    chart.draw_series(std::iter::once(Text::new(
        measurement.angle_text(),
        (-x_half + 6.0 / pixels_per_mm, z_max - 8.0 / pixels_per_mm),
        ("sans-serif", 18).into_font().color(&BLACK),
    )))?;
    chart.draw_series(std::iter::once(Text::new(
        format!(
            "{}; fits over r = {:.0}–{:.0} mm",
            counted(
                measurement.spheres,
                measurement.bodies,
                pile.dropped_below() + pile.dropped_outside()
            ),
            measurement.fit_range.from * mm,
            measurement.fit_range.to * mm
        ),
        (-x_half + 6.0 / pixels_per_mm, z_max - 34.0 / pixels_per_mm),
        ("sans-serif", 15).into_font().color(&BLACK.mix(0.8)),
    )))?;
    Ok(())
}

/// Which spheres the picture counts: the `spheres` (of `bodies`) of the heap measured
/// (`pile.spheres` of `summary.json`), and apart the `left_out` given with it that the
/// measurement left out (beyond the base's edge or below its surface), so that the two add up to
/// the spheres on the base.
fn counted(spheres: usize, bodies: usize, left_out: usize) -> String {
    let mut words = format!("{spheres} spheres ({bodies} bodies) in the heap measured");
    if left_out > 0 {
        words.push_str(&format!(
            ", {left_out} more beyond the base's edge or below it left out"
        ));
    }
    words
}

/// Viridis colour at `t` in [0, 1] (clamped), interpolated between five of its anchors.
pub(crate) fn viridis(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let position = t * (ANCHORS.len() - 1) as f64;
    let i = (position.floor() as usize).min(ANCHORS.len() - 2);
    let f = position - i as f64;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reproduction: the picture said "4831 spheres" where `summary.json` counted 4837 on
    /// the base; it now says which it counts, and the six it left out.
    #[test]
    fn the_count_names_the_spheres_left_out() {
        assert_eq!(
            counted(4831, 4831, 6),
            "4831 spheres (4831 bodies) in the heap measured, 6 more beyond the base's edge or \
             below it left out"
        );
        assert_eq!(
            counted(600, 120, 0),
            "600 spheres (120 bodies) in the heap measured"
        );
    }
}
