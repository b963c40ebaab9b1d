//! Reported, not asserted beyond plausibility (it takes minutes): the loose bulk density of the
//! paper's pellets poured into a 150 × 150 mm box, with each mass-property choice. Table 1 of the
//! paper gives 0.660 kg/L (0.628–0.688) for the real pellets.
//!
//! `cargo test --release -p repose --test bulk_density -- --ignored --nocapture`

use std::path::Path;

use repose_lab::bulk::bulk_density;

fn pour(case: &str) -> repose_lab::bulk::BulkDensity {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../cases/examples")
        .join(case);
    let mut case = repose_case::load(&path).expect("the case loads");
    let mut sim = case.take_simulation().unwrap();
    while sim.world.time < case.duration {
        sim.step().expect("stable");
    }
    assert!(
        sim.factories.iter().all(|f| f.is_done()),
        "all pellets poured"
    );
    let (ke, m) = (sim.world.kinetic_energy(), sim.world.total_mass());
    println!(
        "{}: kinetic energy per mass at the end {:.2e} J/kg",
        case.name,
        ke / m
    );
    bulk_density(&sim.world, [-0.075, -0.075], [0.075, 0.075], 0.0, 0.015).unwrap()
}

#[test]
#[ignore = "minutes: run with --ignored --nocapture"]
fn loose_bulk_density_of_the_paper_pellets() {
    for case in ["bulk-density-cylinder.toml", "bulk-density-union.toml"] {
        let b = pour(case);
        println!(
            "{case}: loose bulk density {:.3} kg/L, bed height {:.1} mm (surface SD {:.1} mm), {} pellets, {:.3} kg",
            b.density / 1000.0,
            b.bed_height * 1e3,
            b.surface_roughness * 1e3,
            b.bodies,
            b.mass
        );
        assert!(
            b.density > 300.0 && b.density < 900.0,
            "implausible {}",
            b.density
        );
    }
}
