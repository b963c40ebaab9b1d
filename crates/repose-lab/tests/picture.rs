//! The side view: files written, PNG decodes at 1200 × 700, SVG carries the angles.

use std::fs::File;
use std::io::BufReader;
use std::path::PathBuf;

use repose_lab::AngleOfRepose;
use repose_lab::picture::write_side_view;
use repose_lab::synthetic::SyntheticCone;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("repose-lab-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn side_view_is_written_as_svg_and_png() {
    let cone = SyntheticCone::cone(25.0, 0.1, 0.003)
        .with_noise(0.001)
        .with_seed(1)
        .truncated_at(0.015);
    let pile = cone.generate().unwrap().pile().unwrap();
    let m = AngleOfRepose::default().measure(&pile).unwrap();
    let dir = temp_dir("picture");
    let (svg_path, png_path) = (dir.join("pile.svg"), dir.join("pile.png"));
    write_side_view(
        &pile,
        &m,
        &svg_path,
        &png_path,
        "Synthetic flat-topped cone, 25°",
    )
    .unwrap();

    let svg = std::fs::read_to_string(&svg_path).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..40.min(svg.len())]);
    assert!(
        svg.contains(&m.angle_text()),
        "the SVG lacks '{}'",
        m.angle_text()
    );
    assert!(svg.contains(&format!("{:.1}°", m.primary.angle_deg)));
    assert!(svg.contains("x [mm]") && svg.contains("z [mm]"));

    let decoder = png::Decoder::new(BufReader::new(File::open(&png_path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    assert_eq!((reader.info().width, reader.info().height), (1200, 700));
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut pixels).unwrap();
    // Not blank: the picture has more than the white background.
    assert!(pixels.iter().any(|&p| p < 200));

    if std::env::var_os("REPOSE_KEEP_PICTURES").is_none() {
        std::fs::remove_dir_all(&dir).unwrap();
    } else {
        println!("pictures in {}", dir.display());
    }
}
