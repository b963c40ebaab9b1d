//! Tier-1 validation: tangential and rolling friction on single spheres.
//! References: Chung & Ooi (2011) tests 4, 6 and 7 in the gross-sliding regime (rigid-body impulse
//! theory); MFiX DEM04 slip-to-roll (Garg et al. 2012);
//! constant-torque rolling deceleration (5/7)μ_r·g; static Hertz overlap.

mod common;
use common::*;
use repose_dem::contact::{ContactModel, Rolling, RollingOmega, Tangential};
use repose_dem::glam::DVec3;

const ALUMINA: (f64, f64, f64) = (4000.0, 3.8e11, 0.23);

/// Chung & Ooi test 4 (Al oxide R = 2.5 mm, 3.9 m/s, μ = 0.092 on a rigid plane): in the sliding
/// regime θ ≥ 32.5°, `e_t = 1 − μ(1+e)/tanθ` and `ω' = 2.5·μ(1+e)·v_n/R` from the impulse
/// (e = 0.98 gives e_t 0.7829, 0.8948, 0.9679 and ω' 544.22, 355.21, 123.36
/// rad/s at 40°, 60°, 80°). The contact slides throughout, so the no-slip law is exact to the
/// time-step error and the δ/2 lever correction (≤ 0.2 %); tolerance 0.5 %.
///
/// The Mindlin–Deresiewicz law of the paper (eq. 6) slides at μ·F_n^e, the *elastic* normal force,
/// while the impulse theory assumes μ·F_n with the dashpot included; during compression the two
/// differ by the dashpot impulse, a fraction ≈ ζ (0.6 % at e = 0.98). It is therefore checked at
/// e = 1 (ζ = 0), where the same closed form is exact.
#[test]
fn chung_ooi_4_oblique_impact_sliding_regime() {
    let cases = [
        (Tangential::MindlinNoSlip, 0.98),
        (Tangential::MindlinDeresiewicz { damping: None }, 1.0),
    ];
    for (tangential, restitution) in cases {
        for theta_deg in [40.0f64, 60.0, 80.0] {
            let (rho, e, nu) = ALUMINA;
            let p = material("alumina", rho, e, nu);
            let wall = material("rigid", 1e4, e * 1e6, nu);
            let model = ContactModel {
                tangential,
                rolling: Rolling::None,
                ..ContactModel::default()
            };
            let r = 2.5e-3;
            let mu = 0.092;
            let mut w = world(
                p,
                wall,
                interaction(restitution, mu, 0.0),
                interaction(restitution, mu, 0.0),
                &[r],
                model,
                DVec3::ZERO,
            );
            let th = theta_deg.to_radians();
            let v0 = DVec3::new(3.9 * th.sin(), 0.0, -3.9 * th.cos());
            add_sphere(&mut w, 0, DVec3::new(0.0, 0.0, r * 1.0001), v0, DVec3::ZERO);
            add_wall(&mut w, "floor", plane_geometry(DVec3::ZERO, DVec3::Z));
            let mut sim = simulation(w, 2e-9, 0.1 * r);
            while sim.world.time < 2e-5 {
                sim.step().unwrap();
            }
            let v = sim.world.bodies.velocity[0];
            let wy = sim.world.bodies.omega[0].y;
            let e_t = 1.0 - mu * (1.0 + restitution) / th.tan();
            let omega = 2.5 * mu * (1.0 + restitution) * -v0.z / r;
            if restitution == 0.98 {
                // The closed form reproduces the published table.
                let table = [
                    (40.0, 0.7829, 544.22),
                    (60.0, 0.8948, 355.21),
                    (80.0, 0.9679, 123.36),
                ];
                let row = table.iter().find(|t| t.0 == theta_deg).unwrap();
                assert!(rel(e_t, row.1) < 1e-4 && rel(omega, row.2) < 1e-4);
            }
            assert!(
                rel(v.x / v0.x, e_t) < 5e-3,
                "{tangential:?} θ {theta_deg}: e_t {}",
                v.x / v0.x
            );
            assert!(
                rel(wy.abs(), omega) < 5e-3,
                "{tangential:?} θ {theta_deg}: ω {wy}"
            );
            assert!(
                rel(v.z / -v0.z, restitution) < 5e-3,
                "θ {theta_deg}: e_n {}",
                v.z / -v0.z
            );
        }
    }
}

/// Chung & Ooi test 6 (Al alloy R = 0.1 m, v_n = 0.2 m/s, μ = 0.4, e = 0.5, spinning ω0 with no
/// tangential translation): sliding for ω0 ≥ 4.2 rad/s with β = χ − 1, ω' = ω0 − 3 rad/s and a
/// final tangential speed of μ(1+e)v_n = 0.12 m/s.
#[test]
fn chung_ooi_6_spinning_sphere_sliding_regime() {
    for omega0 in [7.0, 14.0, 21.0] {
        let p = material("al", 2700.0, 7.0e10, 0.33);
        let wall = material("rigid", 1e4, 7.0e16, 0.33);
        let model = ContactModel {
            rolling: Rolling::None,
            ..ContactModel::default()
        };
        let r = 0.1;
        let mut w = world(
            p,
            wall,
            interaction(0.5, 0.4, 0.0),
            interaction(0.5, 0.4, 0.0),
            &[r],
            model,
            DVec3::ZERO,
        );
        add_sphere(
            &mut w,
            0,
            DVec3::new(0.0, 0.0, r * 1.00001),
            DVec3::new(0.0, 0.0, -0.2),
            DVec3::new(0.0, omega0, 0.0),
        );
        add_wall(&mut w, "floor", plane_geometry(DVec3::ZERO, DVec3::Z));
        let mut sim = simulation(w, 2e-7, 0.1 * r);
        while sim.world.time < 2e-3 {
            sim.step().unwrap();
        }
        let v = sim.world.bodies.velocity[0];
        let wy = sim.world.bodies.omega[0].y;
        // ω about +y with the contact below the centre drives the contact point along −x, so
        // friction pushes the centre along +x.
        assert!(rel(v.x, 0.12) < 5e-3, "ω0 {omega0}: v_t {}", v.x);
        assert!(rel(wy, omega0 - 3.0) < 5e-3, "ω0 {omega0}: ω' {wy}");
    }
}

/// Chung & Ooi test 7: two identical spheres, counter-spinning, colliding head-on: their contact
/// points move together, so no tangential force arises: v_t' = 0 and ω' = ω0 exactly.
#[test]
fn chung_ooi_7_counter_spinning_spheres() {
    let p = material("al", 2700.0, 7.0e10, 0.33);
    let model = ContactModel {
        rolling: Rolling::None,
        ..ContactModel::default()
    };
    let r = 0.1;
    let mut w = world(
        p.clone(),
        p,
        interaction(0.5, 0.4, 0.0),
        interaction(0.5, 0.4, 0.0),
        &[r],
        model,
        DVec3::ZERO,
    );
    let w0 = 10.0;
    add_sphere(
        &mut w,
        0,
        DVec3::new(-r * 1.0001, 0.0, 0.0),
        DVec3::new(0.2, 0.0, 0.0),
        DVec3::new(0.0, 0.0, w0),
    );
    add_sphere(
        &mut w,
        0,
        DVec3::new(r * 1.0001, 0.0, 0.0),
        DVec3::new(-0.2, 0.0, 0.0),
        DVec3::new(0.0, 0.0, -w0),
    );
    let mut sim = simulation(w, 2e-7, 0.1 * r);
    while sim.world.time < 2e-3 {
        sim.step().unwrap();
    }
    let b = &sim.world.bodies;
    assert!(b.velocity[0].y.abs() < 1e-9 && b.velocity[1].y.abs() < 1e-9);
    assert!(rel(b.omega[0].z, w0) < 1e-9 && rel(b.omega[1].z, -w0) < 1e-9);
    assert!(
        rel(b.velocity[1].x, 0.1) < 0.01,
        "e·v = {}",
        b.velocity[1].x
    );
}

/// A sphere on a plate under gravity, with an initial speed and no spin.
fn launch_on_plate(
    mu: f64,
    mu_r: f64,
    omega: RollingOmega,
    u0: f64,
    t_end: f64,
) -> Vec<(f64, f64, f64)> {
    let r = 5e-3;
    let p = material("ball", 1000.0, 1e7, 0.3);
    let wall = material("steel", 7800.0, 2e11, 0.3);
    let model = ContactModel {
        rolling: Rolling::ConstantTorque,
        rolling_omega: omega,
        ..ContactModel::default()
    };
    let mut w = world(
        p.clone(),
        wall.clone(),
        interaction(0.5, mu, mu_r),
        interaction(0.5, mu, mu_r),
        &[r],
        model,
        DVec3::new(0.0, 0.0, -9.81),
    );
    // Start at the static Hertz overlap of the sphere's weight, so it does not bounce.
    let m = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let e_star = 1.0 / ((1.0 - 0.09) / 1e7 + (1.0 - 0.09) / 2e11);
    let delta = (3.0 * m * 9.81 / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    add_sphere(
        &mut w,
        0,
        DVec3::new(0.0, 0.0, r - delta),
        DVec3::new(u0, 0.0, 0.0),
        DVec3::ZERO,
    );
    add_wall(&mut w, "plate", plane_geometry(DVec3::ZERO, DVec3::Z));
    let mut sim = simulation(w, 2e-6, 0.1 * r);
    let mut out = Vec::new();
    while sim.world.time < t_end {
        sim.step().unwrap();
        let b = &sim.world.bodies;
        out.push((sim.world.time, b.position[0].x, b.velocity[0].x));
    }
    out
}

/// MFiX DEM04: launched without spin at u0 on a plate with friction μ, the sphere slides with
/// du/dt = −μg until t_s = 2u0/(7μg), then rolls at 5u0/7 (MFiX's case: u0 = 1 m/s,
/// μ = 0.3 → t_s = 0.09708 s). Tolerances: 1 % on t_s and 0.2 % on the rolling speed.
#[test]
fn slip_then_roll_at_five_sevenths() {
    let run = launch_on_plate(0.3, 0.0, RollingOmega::Own, 1.0, 0.2);
    let t_s = run
        .iter()
        .find(|(_, _, v)| *v <= 5.0 / 7.0 + 1e-6)
        .map(|r| r.0)
        .expect("reaches rolling");
    assert!(rel(t_s, 0.09708) < 0.01, "t_s {t_s}");
    let v_end = run.last().unwrap().2;
    assert!(rel(v_end, 5.0 / 7.0) < 2e-3, "rolling speed {v_end}");
}

/// Constant-torque rolling friction: once rolling, the sphere decelerates at (5/7)μ_r·g and stops
/// after 7v²/(10μ_r·g) — within 2 % (the issue's), for both readings of ω̂
/// (against a wall they coincide).
#[test]
fn rolling_friction_stopping_distance() {
    let (mu_r, u0) = (0.05, 1.0);
    for omega in [RollingOmega::Own, RollingOmega::Relative] {
        let run = launch_on_plate(0.3, mu_r, omega, u0, 2.5);
        // Slip ends where the speed stops falling at the sliding rate; from there it rolls.
        let slip_end = run
            .windows(2)
            .position(|w| (w[0].2 - w[1].2) / (w[1].0 - w[0].0) < 0.5 * 0.3 * 9.81)
            .expect("slip ends");
        let (_, x0, v0) = run[slip_end];
        let stop = run[slip_end..].iter().find(|r| r.2 <= 0.0).expect("stops");
        let expected = 7.0 * v0 * v0 / (10.0 * mu_r * 9.81);
        assert!(
            rel(stop.1 - x0, expected) < 0.02,
            "{omega:?}: {} vs {expected}",
            stop.1 - x0
        );
        // Deceleration in the middle of the rolling phase.
        let mid = slip_end
            + (run[slip_end..]
                .iter()
                .position(|r| r.2 <= 0.5 * v0)
                .unwrap());
        let (a, b) = (run[mid - 500], run[mid + 500]);
        let decel = -(b.2 - a.2) / (b.0 - a.0);
        assert!(rel(decel, 5.0 / 7.0 * mu_r * 9.81) < 0.02, "decel {decel}");
    }
}

/// A sphere at rest on a plate settles to the static Hertz overlap of its weight,
/// δ = (3mg/(4E*√R))^{2/3}, within 0.5 %.
#[test]
fn resting_sphere_settles_to_static_hertz_overlap() {
    let r = 5e-3;
    let p = material("ball", 1000.0, 1e7, 0.3);
    let wall = material("steel", 7800.0, 2e11, 0.3);
    let mut w = world(
        p,
        wall,
        interaction(0.3, 0.5, 0.0),
        interaction(0.3, 0.5, 0.0),
        &[r],
        ContactModel::default(),
        DVec3::new(0.0, 0.0, -9.81),
    );
    add_sphere(
        &mut w,
        0,
        DVec3::new(0.0, 0.0, r + 1e-4),
        DVec3::ZERO,
        DVec3::ZERO,
    );
    add_wall(&mut w, "plate", plane_geometry(DVec3::ZERO, DVec3::Z));
    let mut sim = simulation(w, 5e-6, 0.1 * r);
    while sim.world.time < 0.5 {
        sim.step().unwrap();
    }
    let m = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let e_star = 1.0 / ((1.0 - 0.09) / 1e7 + (1.0 - 0.09) / 2e11);
    let expected = (3.0 * m * 9.81 / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let delta = r - sim.world.bodies.position[0].z;
    assert!(rel(delta, expected) < 5e-3, "δ {delta} vs {expected}");
    assert!(sim.world.bodies.velocity[0].length() < 1e-6);
}
