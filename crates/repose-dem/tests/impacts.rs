//! Tier-1 validation: single normal impacts against Hertz theory and restitution.
//! References: Chung & Ooi (2011) Granular Matter 13:643, tests 1–3, with the closed-form
//! numbers of Hertz theory and the damping's exact restitution (docs/models/contact.md).

mod common;
use common::*;
use repose_dem::contact::ContactModel;
use repose_dem::glam::DVec3;
use repose_dem::timestep::hertz_contact_time;

/// Peak overlap, peak force, contact duration and rebound speed of one normal impact.
struct Impact {
    max_overlap: f64,
    max_force: f64,
    duration: f64,
    rebound: f64,
}

/// Two spheres approaching along x (or one sphere onto a wall when `wall`).
fn impact(
    particle: repose_dem::material::Material,
    radius: f64,
    speed: f64,
    restitution: f64,
    wall: bool,
    attractive: bool,
    steps_per_contact: f64,
) -> Impact {
    let wall_mat = if wall {
        // A rigid plane: a wall 10⁶ times stiffer than the particle changes E* by 1e-6.
        material(
            "rigid",
            1e4,
            particle.young_modulus * 1e6,
            particle.poisson_ratio,
        )
    } else {
        particle.clone()
    };
    let e = restitution;
    let model = ContactModel {
        attractive_damping: attractive,
        ..ContactModel::default()
    };
    let mut w = world(
        particle.clone(),
        wall_mat,
        interaction(e, 0.0, 0.0),
        interaction(e, 0.0, 0.0),
        &[radius],
        model,
        DVec3::ZERO,
    );
    let gap = 1e-3 * radius;
    let (e_star, m_star);
    let mass = particle.density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    if wall {
        add_sphere(
            &mut w,
            0,
            DVec3::new(radius + gap, 0.0, 0.0),
            DVec3::new(-speed, 0.0, 0.0),
            DVec3::ZERO,
        );
        add_wall(&mut w, "plane", plane_geometry(DVec3::ZERO, DVec3::X));
        e_star = particle.young_modulus / (1.0 - particle.poisson_ratio.powi(2));
        m_star = mass;
    } else {
        let half = 0.5 * speed;
        add_sphere(
            &mut w,
            0,
            DVec3::new(-radius - gap, 0.0, 0.0),
            DVec3::new(half, 0.0, 0.0),
            DVec3::ZERO,
        );
        add_sphere(
            &mut w,
            0,
            DVec3::new(radius + gap, 0.0, 0.0),
            DVec3::new(-half, 0.0, 0.0),
            DVec3::ZERO,
        );
        e_star = particle.young_modulus / (2.0 * (1.0 - particle.poisson_ratio.powi(2)));
        m_star = 0.5 * mass;
    }
    let r_star = if wall { radius } else { 0.5 * radius };
    let t_c = hertz_contact_time(m_star, r_star, e_star, speed);
    let dt = t_c / steps_per_contact;
    let mut sim = simulation(w, dt, 0.1 * radius);
    let (mut max_overlap, mut max_force) = (0.0f64, 0.0f64);
    let (mut first, mut last) = (None, 0.0);
    let end = 2.0 * (2.0 * gap / speed) + 3.0 * t_c;
    while sim.world.time < end {
        sim.step().expect("stable");
        let s = &sim.world.spheres;
        let overlap = if wall {
            radius - s.position[0].x
        } else {
            2.0 * radius - (s.position[1].x - s.position[0].x)
        };
        // No gravity: the body force is the contact force.
        let f = sim.world.bodies.force[s.len() - 1].length();
        if f > 0.0 {
            first.get_or_insert(sim.world.time);
            last = sim.world.time;
        }
        max_overlap = max_overlap.max(overlap);
        max_force = max_force.max(f);
    }
    let v = &sim.world.bodies.velocity;
    let rebound = if wall {
        v[0].x / speed
    } else {
        (v[1].x - v[0].x) / speed
    };
    Impact {
        max_overlap,
        max_force,
        // Steps with force run from first to last; the contact spans one more step.
        duration: last - first.unwrap_or(0.0) + dt,
        rebound,
    }
}

/// Chung & Ooi test 1: two glass spheres R = 10 mm at ±10 m/s; δ_max 2.7411e-4 m,
/// F_max 1.0697e4 N, t_c 4.0340e-5 s (Hertz theory). Tolerance 1 % (the issue's).
#[test]
fn chung_ooi_1_glass_spheres() {
    let glass = material("glass", 2800.0, 4.8e10, 0.2);
    let r = impact(glass, 0.01, 20.0, 1.0, false, false, 400.0);
    assert!(
        rel(r.max_overlap, 2.7411e-4) < 0.01,
        "δ_max {}",
        r.max_overlap
    );
    assert!(rel(r.max_force, 1.0697e4) < 0.01, "F_max {}", r.max_force);
    assert!(rel(r.duration, 4.0340e-5) < 0.01, "t_c {}", r.duration);
    assert!(rel(r.rebound, 1.0) < 1e-3, "e {}", r.rebound);
}

/// Chung & Ooi test 1, limestone: δ_max 3.6830e-4 m, F_max 7.1082e3 N, t_c 5.4201e-5 s.
#[test]
fn chung_ooi_1_limestone_spheres() {
    let limestone = material("limestone", 2500.0, 2.0e10, 0.25);
    let r = impact(limestone, 0.01, 20.0, 1.0, false, false, 400.0);
    assert!(
        rel(r.max_overlap, 3.6830e-4) < 0.01,
        "δ_max {}",
        r.max_overlap
    );
    assert!(rel(r.max_force, 7.1082e3) < 0.01, "F_max {}", r.max_force);
    assert!(rel(r.duration, 5.4201e-5) < 0.01, "t_c {}", r.duration);
}

/// Chung & Ooi test 2: Al alloy sphere R = 0.1 m onto a rigid plane at 0.2 m/s;
/// δ_max 4.9717e-5 m, F_max 1.1370e4 N, t_c 7.3166e-4 s. Mg alloy: 5.2123e-5, 7.2327e3, 7.6707e-4.
#[test]
fn chung_ooi_2_sphere_on_rigid_plane() {
    let al = material("al", 2699.0, 7.0e10, 0.3);
    let r = impact(al, 0.1, 0.2, 1.0, true, false, 400.0);
    assert!(
        rel(r.max_overlap, 4.9717e-5) < 0.01,
        "δ_max {}",
        r.max_overlap
    );
    assert!(rel(r.max_force, 1.1370e4) < 0.01, "F_max {}", r.max_force);
    assert!(rel(r.duration, 7.3166e-4) < 0.01, "t_c {}", r.duration);
    let mg = material("mg", 1800.0, 4.0e10, 0.35);
    let r = impact(mg, 0.1, 0.2, 1.0, true, false, 400.0);
    assert!(rel(r.max_overlap, 5.2123e-5) < 0.01);
    assert!(rel(r.max_force, 7.2327e3) < 0.01);
    assert!(rel(r.duration, 7.6707e-4) < 0.01);
}

/// Chung & Ooi test 3 (Al oxide R = 2.5 mm onto a rigid plane at 3.9 m/s) swept over e, and the
/// same for two spheres: the rebound equals the input restitution within 1 %. With the normal
/// force kept ≥ 0 (the default) this needs the corrected damping of docs/models/contact.md; with
/// attractive damping allowed, EDEM's closed form is exact.
#[test]
fn chung_ooi_3_restitution_sweep() {
    let alumina = material("alumina", 4000.0, 3.8e11, 0.23);
    for e in [0.1, 0.3, 0.5, 0.7, 0.9] {
        for (wall, attractive) in [(true, false), (false, false), (true, true)] {
            let r = impact(alumina.clone(), 2.5e-3, 3.9, e, wall, attractive, 1000.0);
            assert!(
                rel(r.rebound, e) < 0.01,
                "e {e} wall {wall} attractive {attractive}: rebound {}",
                r.rebound
            );
        }
    }
}

#[test]
#[ignore]
fn restitution_error_vs_steps_report() {
    let alumina = material("alumina", 4000.0, 3.8e11, 0.23);
    for steps in [25.0, 50.0, 100.0, 200.0, 1000.0] {
        for e in [0.1, 0.5, 0.9] {
            let r = impact(alumina.clone(), 2.5e-3, 3.9, e, false, false, steps);
            eprintln!(
                "steps {steps} e {e} rebound {:.4} err {:.2} %",
                r.rebound,
                100.0 * (r.rebound / e - 1.0)
            );
        }
    }
}
