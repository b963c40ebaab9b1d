//! What the pictures and plots share: the bundled font and PNG encoding.
//!
//! Text is rendered with DejaVu Sans, bundled in `assets/` and registered with plotters as the
//! "sans-serif" family (plotters' font registry is process-global; registering is idempotent).

use plotters::style::{FontStyle, register_font};

const FONT: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");

/// The font family every picture uses.
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the bundled font as [`FAMILY`]; `Err(())` when it cannot be parsed.
pub(crate) fn register_fonts() -> Result<(), ()> {
    register_font(FAMILY, FontStyle::Normal, FONT).map_err(|_| ())
}

/// Encodes a `width` × `height` RGB buffer (3 bytes a pixel, rows top to bottom) as PNG.
pub(crate) fn encode_png(
    rgb: &[u8],
    width: u32,
    height: u32,
) -> Result<Vec<u8>, png::EncodingError> {
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(bytes)
}
