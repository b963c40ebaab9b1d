//! The lane-pipeline prototype against the engine's scalar contact stages, on one snapshot.
//!
//! ```sh
//! repose run cases/bench/funnel-700.toml --out /tmp/f700 --stop-at 0.9 --threads 1 -q
//! cargo bench -p repose --bench contact_lanes -- cases/bench/funnel-700.toml \
//!     --checkpoint /tmp/f700/checkpoints/step-*.ckpt
//! cargo bench -p repose --bench contact_lanes -- cases/bench/column-10k.toml --steps 200
//! ```
//!
//! The snapshot is a case's state: restored from a checkpoint the engine wrote, or the case
//! stepped `--steps` times. On it, on one thread, in alternating rounds:
//!
//! - **scalar**: the engine's contact stages of a step (`Simulation::contact_stages`: the pair
//!   forces, the wall forces, the reduction into body loads);
//! - **lanes**: the same work as the prototype does it ([`lanes`]): the gather of the spheres'
//!   state into lanes, the touch test and the law with its history update `W` contacts at a
//!   time, the wall touches (scalar geometry) and their law in lanes, the scatter into the
//!   sphere and body loads in a fixed order;
//! - **rebuild**: what keeping the lanes costs at each neighbour rebuild (the lanes and each
//!   sphere's entries made from the engine's pair list, the histories written back), charged
//!   per step at the snapshot's own rebuild rate and at one rebuild every 10 steps.
//!
//! Before timing, the lanes are checked against the engine: each pair contact's force and
//! history bit for bit against `repose_dem::contact::evaluate`, the body loads to a relative
//! 1e-12 (the sums run in another order). Every round starts from the snapshot's histories.

mod lanes;

use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;
use lanes::{Isa, PairLanes, Props, WallLanes};
use repose_dem::contact::ContactHistory;
use repose_dem::stepper::Simulation;

struct Args {
    case: PathBuf,
    checkpoint: Option<PathBuf>,
    steps: u64,
    rounds: usize,
    reps: usize,
    isa: Option<Isa>,
}

fn args() -> Result<Args, String> {
    let mut a = Args {
        case: PathBuf::new(),
        checkpoint: None,
        steps: 0,
        rounds: 5,
        reps: 200,
        isa: None,
    };
    let mut it = std::env::args().skip(1);
    let mut case = None;
    while let Some(x) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match x.as_str() {
            "--checkpoint" => a.checkpoint = Some(value("--checkpoint")?.into()),
            "--steps" => a.steps = value("--steps")?.parse().map_err(|e| format!("{e}"))?,
            "--rounds" => a.rounds = value("--rounds")?.parse().map_err(|e| format!("{e}"))?,
            "--reps" => a.reps = value("--reps")?.parse().map_err(|e| format!("{e}"))?,
            "--isa" => {
                a.isa = Some(match value("--isa")?.as_str() {
                    "avx512" => Isa::Avx512,
                    "avx2" => Isa::Avx2,
                    "portable" => Isa::Portable,
                    o => return Err(format!("--isa: avx512, avx2 or portable, not {o}")),
                })
            }
            "--bench" => {}
            o if o.starts_with("--") => return Err(format!("unknown option {o}")),
            o => case = Some(PathBuf::from(o)),
        }
    }
    a.case = case.ok_or("usage: contact_lanes CASE [--checkpoint FILE | --steps N] [--rounds R] [--reps K] [--isa avx512|avx2|portable]")?;
    Ok(a)
}

fn snapshot(a: &Args) -> Result<Simulation, String> {
    let mut case = repose_case::load(&a.case).map_err(|e| e.to_string())?;
    let mut sim = case.take_simulation().map_err(|e| e.to_string())?;
    if let Some(c) = &a.checkpoint {
        repose::checkpoint::read(c)?.restore(&mut sim)?;
    }
    // One step at least, so that the neighbour lists and forces are those of a running step.
    for _ in 0..a.steps.max(1) {
        sim.step().map_err(|e| format!("{e:?}"))?;
    }
    Ok(sim)
}

/// The snapshot's contact histories, to start every round from.
struct Histories {
    pairs: Vec<ContactHistory>,
    walls: Vec<ContactHistory>,
}

impl Histories {
    fn take(sim: &Simulation) -> Self {
        Self {
            pairs: sim.neighbors.pairs.iter().map(|c| c.history).collect(),
            walls: sim.neighbors.walls.iter().map(|c| c.history).collect(),
        }
    }
    fn put(&self, sim: &mut Simulation) {
        for (c, h) in sim.neighbors.pairs.iter_mut().zip(&self.pairs) {
            c.history = *h;
        }
        for (c, h) in sim.neighbors.walls.iter_mut().zip(&self.walls) {
            c.history = *h;
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    if let Err(e) = run() {
        eprintln!("contact_lanes: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let a = args()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| bench(&a))
}

fn bench(a: &Args) -> Result<(), String> {
    let mut sim = snapshot(a)?;
    let model = sim.world.model;
    lanes::supported(&model)?;
    if sim
        .world
        .walls
        .iter()
        .any(|w| matches!(w.geometry, repose_dem::walls::WallGeometry::Mesh(_)))
    {
        return Err("the prototype's wall lanes run analytic walls only".into());
    }
    let isa = a.isa.unwrap_or_else(Isa::detect);
    let dt = sim.settings.time_step;
    let props = Props::new(&sim);
    let start = Histories::take(&sim);
    let touching_pairs = sim
        .neighbors
        .pairs
        .iter()
        .filter(|c| repose_dem::neighbors::touching(&sim.world, c))
        .count();

    // The check: each pair's law bit for bit, the body loads to 1e-12.
    let mut pl = PairLanes::default();
    let mut wl = WallLanes::default();
    pl.build(&sim, &props);
    wl.build(&sim);
    lanes::pairs(isa, &sim, &model, &props, dt, &mut pl);
    wl.touches(&sim, &props);
    lanes::walls(isa, &sim, &model, &props, dt, &mut wl);
    let touching_walls = wl.entry.len();
    let (mut same, mut differ) = (0usize, 0usize);
    for (k, c) in sim.neighbors.pairs.iter().enumerate() {
        if let Some((f, h)) = lanes::scalar_pair_force(&sim, &model, c, dt) {
            let lf = DVec3::new(pl.force[0][k], pl.force[1][k], pl.force[2][k]);
            let lh = DVec3::new(pl.xi[0][k], pl.xi[1][k], pl.xi[2][k]);
            if lf == f && lh == h.tangential {
                same += 1;
            } else {
                differ += 1;
            }
        }
    }
    let (mut lf, mut lt) = (Vec::new(), Vec::new());
    lanes::reduce(&sim, &pl, &wl, &mut lf, &mut lt);
    sim.contact_stages(dt);
    start.put(&mut sim);
    let (sf, st) = (&sim.world.bodies.force, &sim.world.bodies.torque);
    let scale_f = sf.iter().map(|f| f.abs().max_element()).fold(0.0, f64::max);
    let scale_t = st.iter().map(|f| f.abs().max_element()).fold(0.0, f64::max);
    let worst_f = sf
        .iter()
        .zip(&lf)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0, f64::max)
        / scale_f;
    let worst_t = st
        .iter()
        .zip(&lt)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0, f64::max)
        / scale_t;
    println!(
        "snapshot: {} spheres, {} bodies, {} candidate pairs ({} touching), {} wall entries ({} touching), step {}, {} rebuilds so far ({:.1} steps a rebuild)",
        sim.world.spheres.position.len(),
        sim.world.bodies.len(),
        sim.neighbors.pairs.len(),
        touching_pairs,
        sim.neighbors.walls.len(),
        touching_walls,
        sim.world.step,
        sim.neighbors.builds,
        sim.world.step as f64 / sim.neighbors.builds.max(1) as f64,
    );
    println!(
        "check: {same} touching pairs the scalar law's bits, {differ} not; body loads within {worst_f:.1e} (force) and {worst_t:.1e} (torque) of the largest"
    );
    if differ > 0 || worst_f > 1e-12 || worst_t > 1e-12 {
        return Err("the lanes do not give the engine's forces".into());
    }

    let contacts = (touching_pairs + touching_walls) as f64;
    let (mut scalar, mut lane, mut rebuild) = (vec![], vec![], vec![]);
    for _ in 0..a.rounds {
        start.put(&mut sim);
        let t = Instant::now();
        for _ in 0..a.reps {
            sim.contact_stages(dt);
        }
        scalar.push(t.elapsed().as_secs_f64() / a.reps as f64);

        start.put(&mut sim);
        pl.build(&sim, &props);
        wl.build(&sim);
        let t = Instant::now();
        for _ in 0..a.reps {
            lanes::pairs(isa, &sim, &model, &props, dt, &mut pl);
            wl.touches(&sim, &props);
            lanes::walls(isa, &sim, &model, &props, dt, &mut wl);
            lanes::reduce(&sim, &pl, &wl, &mut lf, &mut lt);
        }
        lane.push(t.elapsed().as_secs_f64() / a.reps as f64);

        let t = Instant::now();
        for _ in 0..a.reps {
            pl.write_back(&mut sim.neighbors.pairs);
            pl.build(&sim, &props);
            wl.build(&sim);
        }
        rebuild.push(t.elapsed().as_secs_f64() / a.reps as f64);
    }
    let (s, l, r) = (
        median(scalar.clone()),
        median(lane.clone()),
        median(rebuild),
    );
    let every = sim.world.step as f64 / sim.neighbors.builds.max(1) as f64;
    let per_step_own = l + r / every.max(1.0);
    let per_step_10 = l + r / 10.0;
    println!(
        "isa: {isa:?}; {} rounds of {} steps, medians per step:",
        a.rounds, a.reps
    );
    println!(
        "  scalar  {:8.1} us  {:6.2} M contacts/s   (rounds {:.1}-{:.1} us)",
        s * 1e6,
        contacts / s / 1e6,
        scalar.iter().copied().fold(f64::INFINITY, f64::min) * 1e6,
        scalar.iter().copied().fold(0.0, f64::max) * 1e6
    );
    println!(
        "  lanes   {:8.1} us  {:6.2} M contacts/s   (rounds {:.1}-{:.1} us)",
        l * 1e6,
        contacts / l / 1e6,
        lane.iter().copied().fold(f64::INFINITY, f64::min) * 1e6,
        lane.iter().copied().fold(0.0, f64::max) * 1e6
    );
    println!("  rebuild {:8.1} us a rebuild", r * 1e6);
    println!(
        "lanes against scalar, all costs counted: {:.2}x (a rebuild every {:.1} steps, the snapshot's rate), {:.2}x (every 10 steps); the law alone {:.2}x",
        s / per_step_own,
        every,
        s / per_step_10,
        s / l
    );
    Ok(())
}
