//! The angle-of-repose methods against synthetic piles of known angle.
//!
//! The synthetic piles put the tops of their surface spheres on the cone (see
//! `repose_lab::synthetic`), so the cone angle θ0 is what every method should read. Piles:
//! R = 100 mm, spheres of radius 3 mm, uniform vertical surface noise of ±1 mm.

use glam::DVec3;
use repose_lab::angle::{BaseRadiusSource, Method, RelativeRange};
use repose_lab::synthetic::SyntheticCone;
use repose_lab::{AngleError, AngleOfRepose, Pile, PlateBase};

const R: f64 = 0.1;
const A: f64 = 0.003;
const NOISE: f64 = 0.001;

#[test]
fn synthetic_cones_are_recovered_within_half_a_degree_by_every_method() {
    println!("θ0    | seed | height/base    | surface        | silhouette     | spheres");
    for theta in [20.0, 25.0, 30.0, 35.0] {
        for seed in 1..=3 {
            let cone = SyntheticCone::cone(theta, R, A)
                .with_noise(NOISE)
                .with_seed(seed);
            let pile = cone.generate().unwrap().pile().unwrap();
            let m = AngleOfRepose::default().measure(&pile).unwrap();
            println!(
                "{theta:.1}° | {seed}    | {:.2}° ± {:.2}° | {:.2}° ± {:.2}° | {:.2}° ± {:.2}° | {}",
                m.height_base.angle_deg,
                m.height_base.spread_deg,
                m.surface.angle_deg,
                m.surface.spread_deg,
                m.silhouette.angle_deg,
                m.silhouette.spread_deg,
                m.spheres
            );
            assert_eq!(m.primary.method, Method::HeightBase);
            assert_eq!(m.primary, m.height_base.summary());
            assert_eq!(m.height_base.base_radius_source, BaseRadiusSource::Plate);
            assert_eq!(m.base_radius, R);
            assert_eq!(m.surface.fits.len(), 8);
            assert_eq!(m.silhouette.fits.len(), 8);
            for summary in m.summaries() {
                assert!(
                    (summary.angle_deg - theta).abs() <= 0.5,
                    "{} read {:.3}° on a {theta}° cone (seed {seed})",
                    summary.method,
                    summary.angle_deg
                );
            }
        }
    }
}

#[test]
fn noiseless_cones_are_read_exactly_by_height_base_and_surface() {
    for theta in [20.0, 35.0] {
        let cone = SyntheticCone::cone(theta, R, A).with_seed(3);
        let pile = cone.generate().unwrap().pile().unwrap();
        let m = AngleOfRepose::default().measure(&pile).unwrap();
        assert!((m.height_base.angle_deg - theta).abs() < 1e-9);
        assert!((m.height - cone.apex_height()).abs() < 1e-12);
        // Holes (bins without a surface sphere) are dropped; the rest lie on the line.
        assert!(
            (m.surface.angle_deg - theta).abs() < 0.1,
            "{}",
            m.surface.angle_deg
        );
        // The silhouette sags near the apex, where the cone's plan curvature lets fewer spheres
        // reach the outline: a little flatter, never steeper.
        let sag = theta - m.silhouette.angle_deg;
        assert!(
            sag > 0.0 && sag < 0.25,
            "silhouette {}",
            m.silhouette.angle_deg
        );
    }
}

#[test]
fn flat_topped_pile_lowers_height_base_but_not_the_flank_fits() {
    let top_radius = 0.015; // inside the apex region, r < 0.2 R_base
    println!("θ0    | plateau h | height/base (atan(h/R)) | surface | silhouette");
    for theta in [20.0, 30.0, 35.0] {
        let cone = SyntheticCone::cone(theta, R, A)
            .with_noise(NOISE)
            .with_seed(2)
            .truncated_at(top_radius);
        let pile = cone.generate().unwrap().pile().unwrap();
        let m = AngleOfRepose::default().measure(&pile).unwrap();
        // The plateau's sphere tops lie at h_top ± noise; the height is the highest of them.
        let h_top = (R - top_radius) * theta.to_radians().tan();
        let expected = (h_top / R).atan().to_degrees();
        let allowance = ((h_top + NOISE) / R).atan().to_degrees() - expected;
        println!(
            "{theta:.1}° | {:.1} mm  | {:.2}° ({:.2}°)         | {:.2}°  | {:.2}°",
            h_top * 1e3,
            m.height_base.angle_deg,
            expected,
            m.surface.angle_deg,
            m.silhouette.angle_deg
        );
        assert!(m.height >= h_top - NOISE && m.height <= h_top + NOISE);
        assert!(
            (m.height_base.angle_deg - expected).abs() <= allowance,
            "height/base {:.3}°, atan(h/R) = {expected:.3}°",
            m.height_base.angle_deg
        );
        assert!(m.height_base.angle_deg < theta - 2.0);
        assert!((m.surface.angle_deg - theta).abs() <= 0.5);
        assert!((m.silhouette.angle_deg - theta).abs() <= 0.5);
    }
}

#[test]
fn pile_narrower_than_its_plate_is_measured_on_its_footprint() {
    let cone = SyntheticCone::cone(25.0, R, A)
        .with_noise(NOISE)
        .with_seed(4);
    let pile = cone.generate().unwrap().pile_on_plate(0.15).unwrap();
    let m = AngleOfRepose::default().measure(&pile).unwrap();
    assert_eq!(
        m.height_base.base_radius_source,
        BaseRadiusSource::Footprint
    );
    assert!(
        (m.base_radius - R).abs() < 0.002,
        "R_base {}",
        m.base_radius
    );
    for summary in m.summaries() {
        assert!((summary.angle_deg - 25.0).abs() <= 0.5, "{summary:?}");
    }
}

#[test]
fn measurement_does_not_depend_on_where_the_plate_stands() {
    let synthetic = SyntheticCone::cone(30.0, R, A)
        .with_noise(NOISE)
        .generate()
        .unwrap();
    let here = AngleOfRepose::default()
        .measure(&synthetic.pile().unwrap())
        .unwrap();
    let shift = DVec3::new(0.3, -0.2, 1.5);
    let moved: Vec<DVec3> = synthetic.centres.iter().map(|c| *c + shift).collect();
    let plate = PlateBase::horizontal(shift, R);
    let pile = Pile::new(&moved, &synthetic.radii, &synthetic.body_ids, plate).unwrap();
    let there = AngleOfRepose::default().measure(&pile).unwrap();
    for (a, b) in here.summaries().iter().zip(there.summaries()) {
        assert!((a.angle_deg - b.angle_deg).abs() < 1e-6, "{a:?} vs {b:?}");
    }
}

#[test]
fn empty_pile_is_an_error() {
    let plate = PlateBase::horizontal(DVec3::ZERO, R);
    let empty = Pile::new(&[], &[], &[], plate).unwrap();
    assert_eq!(
        AngleOfRepose::default().measure(&empty),
        Err(AngleError::EmptyPile)
    );
    // Every sphere below the plate: dropped, so empty too.
    let below = Pile::new(
        &[DVec3::new(0.0, 0.0, -0.01); 3],
        &[A; 3],
        &[0, 1, 2],
        plate,
    )
    .unwrap();
    assert_eq!(below.dropped_below(), 3);
    assert_eq!(
        AngleOfRepose::default().measure(&below),
        Err(AngleError::EmptyPile)
    );
}

#[test]
fn a_handful_of_spheres_is_too_few() {
    let plate = PlateBase::horizontal(DVec3::ZERO, R);
    let centres: Vec<DVec3> = (0..5)
        .map(|i| DVec3::new(0.01 * i as f64, 0.0, A))
        .collect();
    let pile = Pile::new(&centres, &[A; 5], &[0, 1, 2, 3, 4], plate).unwrap();
    let error = AngleOfRepose::default().measure(&pile).unwrap_err();
    assert_eq!(
        error,
        AngleError::TooFewSpheres {
            found: 5,
            needed: 20
        }
    );
    assert!(error.to_string().contains("5 spheres"));
    assert!(error.to_string().contains("at least 20"));
}

#[test]
fn a_tiny_heap_is_too_small_to_fit() {
    // 23 spheres in a heap of 2 cm radius on a 10 cm plate: the base is the footprint, and the
    // flanks hold too few profile points for a line.
    let cone = SyntheticCone::cone(30.0, 0.02, A).generate().unwrap();
    assert_eq!(cone.centres.len(), 23);
    let pile = cone.pile_on_plate(R).unwrap();
    let error = AngleOfRepose::default().measure(&pile).unwrap_err();
    match &error {
        AngleError::TooFewPoints {
            method,
            found,
            needed,
            ..
        } => {
            assert_eq!(*method, Method::SurfaceFit);
            assert!(found < needed);
            assert_eq!(*needed, 5);
        }
        other => panic!("expected TooFewPoints, got {other:?}"),
    }
    let message = error.to_string();
    assert!(message.starts_with("surface: found"), "{message}");
}

#[test]
fn spheres_floating_above_the_plate_are_degenerate() {
    let synthetic = SyntheticCone::cone(30.0, R, A).generate().unwrap();
    let lifted: Vec<DVec3> = synthetic
        .centres
        .iter()
        .map(|c| *c + DVec3::new(0.0, 0.0, 0.01))
        .collect();
    let pile = Pile::new(
        &lifted,
        &synthetic.radii,
        &synthetic.body_ids,
        synthetic.plate,
    )
    .unwrap();
    let error = AngleOfRepose::default().measure(&pile).unwrap_err();
    assert!(
        matches!(error, AngleError::DegenerateGeometry { .. }),
        "{error:?}"
    );
    assert!(error.to_string().contains("10.0 mm above"), "{error}");
}

#[test]
fn bad_settings_are_refused() {
    let pile = SyntheticCone::cone(30.0, R, A)
        .generate()
        .unwrap()
        .pile()
        .unwrap();
    let reversed = AngleOfRepose {
        fit_range: RelativeRange { from: 0.9, to: 0.2 },
        ..AngleOfRepose::default()
    };
    assert!(matches!(
        reversed.measure(&pile),
        Err(AngleError::InvalidSettings { .. })
    ));
    let no_views = AngleOfRepose {
        view_angles_deg: vec![],
        ..AngleOfRepose::default()
    };
    assert!(matches!(
        no_views.measure(&pile),
        Err(AngleError::InvalidSettings { .. })
    ));
}
