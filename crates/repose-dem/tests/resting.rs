//! Resting particles (`repose_dem::resting`, an opt-in): a body that stays slow comes to rest,
//! what rests costs no work and stays where it is, the walls still carry it, and a faster touch,
//! a removed wall or a moving wall wakes it. Results stay bitwise independent of the thread
//! count.

mod common;
use common::*;
use repose_dem::contact::ContactModel;
use repose_dem::glam::DVec3;
use repose_dem::resting::{ASLEEP, DEFAULT_AFTER, DEFAULT_SPEED, Resting};
use repose_dem::stepper::Simulation;
use repose_dem::walls::{Disk, WallGeometry};
use repose_dem::world::{Removal, World};

const G: DVec3 = DVec3::new(0.0, 0.0, -9.81);

/// The case file's `resting = {}` at time step `dt`: 5 mm/s for 20 ms, woken at 10 mm/s.
fn resting(dt: f64) -> Resting {
    Resting::new(DEFAULT_SPEED, DEFAULT_AFTER, None, dt)
}

/// A ball of [`ball_world`] (5 mm, sliding friction 0.3) held at `z` above a floor at z = 0.
fn ball_on_floor(z: f64) -> World {
    let mut w = ball_world(G, 0.3);
    add_ball(&mut w, z);
    add_wall(&mut w, "floor", plane_geometry(DVec3::ZERO, DVec3::Z));
    w
}

fn with_resting(w: World, dt: f64) -> Simulation {
    let mut sim = simulation(w, dt, 5e-4);
    sim.settings.resting = Some(resting(dt));
    sim
}

fn run_to(sim: &mut Simulation, t: f64) {
    while sim.world.time < t {
        sim.step().unwrap();
    }
}

/// A ball dropped 2 mm onto a floor bounces, settles and comes to rest. Resting, it does not move
/// (its position the same bits over 0.1 s), and the floor's reaction is still its weight, as is
/// the resting height the awake run's. How close: below 5 mm/s the ball rides the Hertz contact's
/// damped oscillation (k ≈ 2,650 N/m at the static overlap of 2.9 µm, a period of 2.8 ms, the
/// amplitude a quarter per period at restitution 0.5), so the 20 ms it must stay that slow are
/// seven periods, and it comes to rest within 0.25⁷ ≈ 6e-5 of an oscillation of 5 mm/s: about
/// 7e-5 of its weight in force and 1.3e-10 m in height. The bounds below are 1e-4 and 1 nm
/// (measured: 1.9e-5 and 1.6e-11 m).
#[test]
fn a_ball_on_a_floor_comes_to_rest_and_the_floor_still_carries_it() {
    let dt = 5e-6;
    let mut sim = with_resting(ball_on_floor(7e-3), dt);
    run_to(&mut sim, 0.3);
    assert_eq!(
        sim.world.bodies.rest[0], ASLEEP,
        "the ball did not come to rest"
    );
    assert_eq!(sim.world.spheres.asleep[0], 1);
    assert_eq!(sim.world.bodies.velocity[0], DVec3::ZERO);
    let at_rest = sim.world.bodies.position[0];
    let weight = sim.world.bodies.mass[0] * 9.81;
    run_to(&mut sim, 0.4);
    assert_eq!(
        sim.world.bodies.position[0], at_rest,
        "a resting ball moved"
    );
    let reaction = sim.wall_forces[0];
    assert!(
        rel(reaction.z, -weight) < 1e-4 && reaction.x == 0.0 && reaction.y == 0.0,
        "floor reaction {reaction} against the weight {weight} N"
    );
    // The same ball without resting settles at the same height.
    let mut awake = simulation(ball_on_floor(7e-3), dt, 5e-4);
    run_to(&mut awake, 0.4);
    let dz = (awake.world.bodies.position[0].z - at_rest.z).abs();
    assert!(dz < 1e-9, "rests {dz} m from where it settles awake");
}

/// A ball dropped 10 mm onto a resting ball wakes it (the touch at about 0.4 m/s is far above
/// the wake speed): the lower ball, pressed into the floor, moves, and the upper one rebounds as
/// it does without resting. The woken ball loses the half kick of its first step, 2.5 µs of a
/// Hertz impact of about 830 µs at 0.44 m/s (t_c = 2.87 (m*²/(R* E*² v))^(1/5)), 0.3 % of the
/// push; the upper ball's rebound speed is within 1 % of the awake run's (measured: 0.1 %).
#[test]
fn a_ball_dropped_onto_a_resting_ball_wakes_it() {
    let dt = 5e-6;
    let build = || ball_on_floor(5e-3);
    let drop = |sim: &mut Simulation| {
        let z = sim.world.bodies.position[0].z + 0.02;
        add_ball(&mut sim.world, z);
        sim.bodies_changed();
    };
    let mut rest = with_resting(build(), dt);
    run_to(&mut rest, 0.1);
    assert_eq!(rest.world.bodies.rest[0], ASLEEP);
    let mut awake = simulation(build(), dt, 5e-4);
    run_to(&mut awake, 0.1);
    // bodies_changed wakes every body: put the lower ball back to rest by letting it settle.
    drop(&mut rest);
    drop(&mut awake);
    let mut woke = false;
    let mut rebound = [0.0f64; 2];
    for (k, sim) in [&mut rest, &mut awake].into_iter().enumerate() {
        let start = sim.world.time;
        while sim.world.time < start + 0.08 {
            sim.step().unwrap();
            if k == 0 && sim.world.time < start + 0.04 {
                // Before the impact (at about 45 ms) the lower ball is back at rest.
                if sim.world.time > start + 0.03 {
                    assert_eq!(
                        sim.world.bodies.rest[0], ASLEEP,
                        "not at rest before the impact"
                    );
                }
            } else if k == 0 && sim.world.bodies.rest[0] != ASLEEP {
                woke = true;
            }
            rebound[k] = rebound[k].max(sim.world.bodies.velocity[1].z);
        }
    }
    assert!(woke, "the impact did not wake the resting ball");
    assert!(
        rebound[1] > 0.1,
        "no rebound without resting: {}",
        rebound[1]
    );
    assert!(
        rel(rebound[0], rebound[1]) < 0.01,
        "rebound {} m/s with resting, {} m/s without",
        rebound[0],
        rebound[1]
    );
}

/// A ball at rest on a gate falls when the gate is taken away: a removed wall wakes every body.
/// Velocity Verlet is exact for a constant force, so the drop is ½g(t − t_r)² to rounding, with
/// the ball's 2.9 µm overlap released in the first steps (measured: 4e-13; bound 1e-6, 11 nm).
#[test]
fn a_removed_gate_wakes_the_resting_ball() {
    let dt = 5e-6;
    let mut w = ball_world(G, 0.3);
    add_ball(&mut w, 5e-3);
    add_wall(
        &mut w,
        "gate",
        WallGeometry::Disk(Disk::new(DVec3::ZERO, DVec3::Z, 0.02).unwrap()),
    );
    w.walls[0].removal = Some(Removal::AtTime(0.1));
    let mut sim = with_resting(w, dt);
    run_to(&mut sim, 0.099);
    assert_eq!(sim.world.bodies.rest[0], ASLEEP);
    let z_rest = sim.world.bodies.position[0].z;
    run_to(&mut sim, 0.2);
    let removed = sim.world.walls[0].removed_at.expect("removed");
    let t = sim.world.time - removed;
    let drop = z_rest - sim.world.bodies.position[0].z;
    assert!(
        rel(drop, 0.5 * 9.81 * t * t) < 1e-6,
        "drop {drop} m in {t} s"
    );
}

/// A floor that starts moving under a resting ball: a wall moving at 5 cm/s wakes what rests on
/// it, and the ball rides up with the floor as it does without resting (walls.rs). Its height
/// gains the floor's 5 mm over 0.1 s; the overlap, 2.9 µm at rest, settles back in a few contact
/// periods of 2.8 ms, so the rise is 5 mm to within 1e-6 (5 nm; measured 1.3e-8).
#[test]
fn a_moving_wall_wakes_the_resting_ball() {
    let dt = 5e-6;
    let mut sim = with_resting(ball_on_floor(5e-3), dt);
    run_to(&mut sim, 0.1);
    assert_eq!(sim.world.bodies.rest[0], ASLEEP);
    let z0 = sim.world.bodies.position[0].z;
    sim.world.walls[0].velocity = DVec3::new(0.0, 0.0, 0.05);
    run_to(&mut sim, 0.2);
    let rise = sim.world.bodies.position[0].z - z0;
    assert!(rel(rise, 0.005) < 1e-6, "rose {rise} m");
    assert_ne!(sim.world.bodies.rest[0], ASLEEP);
}

/// 600 spheres poured onto a floor, with resting: after 0.25 s most have come to rest and some
/// were woken again by later arrivals, and every position, velocity and rest count is bitwise
/// the same on 1, 2 and 3 threads (the wake flags are an OR, the rest counts per body).
#[test]
fn resting_results_do_not_depend_on_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let r = 3e-3;
            let mut w = world(
                material("pellet", 1227.0, 7.333e7, 0.3),
                material("steel", 7800.0, 2e11, 0.3),
                interaction(0.62, 0.49, 0.02),
                interaction(0.5, 0.2, 0.02),
                &[r, 0.8 * r],
                ContactModel::default(),
                G,
            );
            let mut rng = Lcg(5);
            for a in 0..10 {
                for b in 0..10 {
                    for c in 0..6 {
                        let x = DVec3::new(a as f64, b as f64, c as f64 + 0.6) * 0.0065
                            - DVec3::new(0.03, 0.03, 0.0)
                            + DVec3::new(rng.next(), rng.next(), rng.next()) * 1e-4;
                        let v = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, 0.0) * 0.2;
                        add_sphere(&mut w, (a + b + c) % 2, x, v, DVec3::ZERO);
                    }
                }
            }
            // An open-topped box: floor at z = 0 and four sides at ±36 mm.
            add_wall(&mut w, "floor", plane_geometry(DVec3::ZERO, DVec3::Z));
            for n in [DVec3::X, DVec3::Y, -DVec3::X, -DVec3::Y] {
                add_wall(&mut w, "side", plane_geometry(-n * 0.036, n));
            }
            let mut sim = simulation(w, 1e-5, 3e-4);
            sim.settings.resting = Some(resting(1e-5));
            let mut woken = 0;
            let mut last = sim.world.bodies.rest.clone();
            while sim.world.time < 0.25 {
                sim.step().unwrap();
                let b = &sim.world.bodies;
                woken += (0..b.len())
                    .filter(|&k| last[k] == ASLEEP && b.rest[k] != ASLEEP)
                    .count();
                last.clone_from(&b.rest);
            }
            let b = &sim.world.bodies;
            let resting = b.rest.iter().filter(|&&r| r == ASLEEP).count();
            let mut out: Vec<_> = (0..b.len())
                .map(|k| (b.id[k], b.position[k], b.velocity[k], b.omega[k], b.rest[k]))
                .collect();
            out.sort_by_key(|e| e.0);
            (out, resting, woken)
        })
    };
    let (one, resting, woken) = run(1);
    assert!(resting > 300, "only {resting} of 600 at rest");
    assert!(woken > 0, "no body was woken");
    for threads in [2, 3] {
        let other = run(threads);
        assert!(
            one == other.0,
            "results differ between 1 and {threads} threads"
        );
    }
}

/// A ball at rest on a resting ball on a floor that starts sinking at 2 mm/s, slower than the
/// wake speed: the floor wakes the lower ball, which sinks with it, and the upper ball wakes as
/// its contact with the moving support changes (here a head-on contact without a tangential
/// spring, which reads as just begun) and follows. Its drop is the floor's 0.4 mm over 0.2 s to
/// within 1e-3 (0.4 µm, a seventh of one contact's 2.9 µm overlap; it rests and wakes again on
/// the way, measured 4e-5), against none if it hung in the air where it came to rest.
#[test]
fn a_support_that_comes_away_wakes_what_rests_on_it() {
    let dt = 5e-6;
    let mut w = ball_world(G, 0.3);
    add_ball(&mut w, 5e-3);
    add_ball(&mut w, 15e-3);
    add_wall(&mut w, "floor", plane_geometry(DVec3::ZERO, DVec3::Z));
    let mut sim = with_resting(w, dt);
    run_to(&mut sim, 0.2);
    assert!(sim.world.bodies.rest.iter().all(|&r| r == ASLEEP));
    let z_top = sim.world.bodies.position[1].z;
    sim.world.walls[0].velocity = DVec3::new(0.0, 0.0, -0.002);
    run_to(&mut sim, 0.4);
    let drop = z_top - sim.world.bodies.position[1].z;
    assert!(rel(drop, 0.0004) < 1e-3, "the upper ball fell {drop} m");
}
