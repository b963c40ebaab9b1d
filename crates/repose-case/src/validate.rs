//! Checks on the values that read: physical ranges, references by name, interactions for every
//! pair of materials that can touch, wall geometry keys. Every problem is collected.

use std::collections::{BTreeMap, BTreeSet};

use crate::document::{index, join};
use crate::errors::{ErrorKind, nearest};
use crate::experiment::Chosen;
use crate::experiment::checks::{check_duration, check_rest};
use crate::mix::check_mix;
use crate::problems::{Problems, exact, num, positive};
use crate::read::Partial;
use crate::schema::{
    Base, FunnelReposeSpec, MAX_PELLET_SPHERES, MixSpec, PELLET_TARGET_KEYS, PelletSpec,
    RegionSpec, RollingChoice, SINK_RULE_KEYS, ShapeSpec, TangentialChoice, TimeStep,
    WALL_GEOMETRY_KEYS,
};

/// Checks every value against its physical range.
pub(crate) fn check_ranges(p: &Partial, out: &mut Problems<'_, '_>) {
    if let Some(s) = &p.simulation {
        out.positive("simulation.duration", s.duration.si(), "s", None);
        if let TimeStep::Fixed(dt) = s.time_step {
            out.positive(
                "simulation.time_step",
                dt.si(),
                "s",
                Some("or use time_step = \"auto\""),
            );
        }
        out.fraction(
            "simulation.time_step_fraction",
            s.time_step_fraction,
            Some("0.1 to 0.4 is usual; 0.2 is the default"),
        );
        if let Some(skin) = s.skin {
            out.positive(
                "simulation.skin",
                skin.si(),
                "m",
                Some("leave it out for 0.1 × the smallest sphere diameter"),
            );
        }
        out.fraction(
            "simulation.max_overlap_fraction",
            s.max_overlap_fraction,
            None,
        );
        if let Some(r) = &s.resting {
            if p.measurements.iter().any(|(_, m)| m.wall_force.is_some()) {
                out.warn(
                    "simulation.resting",
                    "with resting particles a wall's force carries the weight of the particles \
                     resting on it as it was when they came to rest: load added on top of them \
                     later does not reach the wall",
                    Some("leave `resting` out where a wall_force measurement matters".to_string()),
                );
            }
            let wake = r.wake_speed.map(|w| ("wake_speed", w.si(), "m/s"));
            for (name, v, unit) in [("speed", r.speed.si(), "m/s"), ("after", r.after.si(), "s")]
                .into_iter()
                .chain(wake)
            {
                out.positive(
                    format!("simulation.resting.{name}"),
                    v,
                    unit,
                    Some("leave it out for the default (docs/case-file.md, \"Resting particles\")"),
                );
            }
        }
    }
    if let Some(c) = &p.contact {
        if let Some(d) = c.rolling_damping {
            out.non_negative("contact.rolling_damping", d, "", None);
            if c.rolling != RollingChoice::Epsd {
                out.warn(
                    "contact.rolling_damping",
                    "rolling_damping is used only with rolling = \"epsd\"; it is ignored here",
                    None,
                );
            }
        }
        if let Some(d) = c.tangential_damping {
            out.non_negative("contact.tangential_damping", d, "", None);
            if c.tangential != TangentialChoice::MindlinDeresiewicz {
                out.warn(
                    "contact.tangential_damping",
                    "tangential_damping is used only with tangential = \"mindlin-deresiewicz\"; \
                     it is ignored here",
                    None,
                );
            }
        }
    }
    for (name, m) in &p.materials {
        let key = join("materials", name);
        out.positive(join(&key, "density"), m.density.si(), "kg/m^3", None);
        out.positive(
            join(&key, "youngs_modulus"),
            m.youngs_modulus.si(),
            "Pa",
            None,
        );
        let nu = m.poisson_ratio;
        out.range(
            nu > -1.0 && nu < 0.5,
            join(&key, "poisson_ratio"),
            nu,
            "in the physical range (-1, 0.5)",
            Some("0.5 is an incompressible material, for which the Hertz stiffness is undefined; use 0.49 for a rubber-like one"),
        );
    }
    for (i, it) in &p.interactions {
        let key = index("interactions", *i);
        out.fraction(
            join(&key, "restitution"),
            it.restitution,
            Some(if it.restitution > 1.0 {
                "above 1 an impact would gain energy; 1 is a perfectly elastic one"
            } else {
                "0 would need infinite damping; use a small value such as 0.01 for a dead impact"
            }),
        );
        out.non_negative(
            join(&key, "sliding_friction"),
            it.sliding_friction,
            "",
            None,
        );
        out.non_negative(
            join(&key, "rolling_friction"),
            it.rolling_friction,
            "",
            None,
        );
    }
    for (name, shape) in &p.shapes {
        let spheres = match shape {
            ShapeSpec::Spheres(spheres) => spheres,
            ShapeSpec::Pellet(pellet) => {
                check_pellet(name, pellet, out);
                continue;
            }
        };
        let key = join(&join("shapes", name), "spheres");
        if spheres.is_empty() {
            out.error(
                ErrorKind::Shape,
                key.clone(),
                "a shape needs at least one sphere",
                Some("spheres = [[x, y, z, radius], ...] (m)".to_string()),
            );
        }
        for (k, s) in spheres.iter().enumerate() {
            if !positive(s[3].si()) {
                out.error(
                    ErrorKind::OutOfRange,
                    key.clone(),
                    format!(
                        "sphere {k} has radius {} m; a radius must be > 0",
                        exact(s[3].si())
                    ),
                    Some("each sphere is [x, y, z, radius]".to_string()),
                );
            }
        }
    }
    for (i, particle) in &p.particles {
        let key = join(&index("particles", *i), "orientation");
        let q = particle.orientation;
        let n2: f64 = q.iter().map(|x| x * x).sum();
        if !(n2.is_finite() && n2 > 0.0) {
            out.error(
                ErrorKind::OutOfRange,
                key,
                "the orientation quaternion is zero (or not finite), so it is no rotation",
                Some("give a quaternion [w, x, y, z], e.g. [1, 0, 0, 0] for no rotation; it is normalised".to_string()),
            );
        }
    }
    for (i, w) in &p.walls {
        check_wall(*i, w, out);
    }
    for (i, f) in &p.factories {
        check_factory(*i, f, out);
    }
    for (i, sink) in &p.sinks {
        check_sink(*i, sink, out);
    }
    if let Some(e) = &p.experiment {
        let given = e.given();
        if given.len() > 1 {
            out.error(
                ErrorKind::InvalidValue,
                "experiment",
                format!(
                    "[experiment] names {} experiments, {}: a case runs one",
                    ["two", "three", "four", "five"][(given.len() - 2).min(3)],
                    given.join(" and ")
                ),
                Some("keep one of the sections; run the others as cases of their own".into()),
            );
        }
        match e.chosen() {
            Some(Chosen::FunnelRepose(f)) => check_funnel(f, p, out),
            Some(Chosen::LiftingCylinder(c)) => {
                crate::experiment::lifting_cylinder::check(c, p, out);
            }
            Some(Chosen::RotatingDrum(d)) => {
                crate::experiment::rotating_drum::check_drum(d, p, out);
                if p.simulation.as_ref().is_some_and(|s| s.resting.is_some()) {
                    out.error(
                        ErrorKind::InvalidValue,
                        "simulation.resting",
                        "resting particles cannot be used with [experiment.rotating_drum]: the \
                         bed turns as a whole, and particles near the drum's axis, slow in the \
                         lab frame, would rest as fixed pins in it",
                        Some("take `resting` out of [simulation]".to_string()),
                    );
                }
            }
            Some(Chosen::HopperDischarge(h)) => {
                crate::experiment::hopper::check_hopper(h, p, out);
            }
            Some(Chosen::BulkDensity(b)) => {
                crate::experiment::bulk_density::check_bulk_density(b, p, out);
            }
            None => out.error(
                ErrorKind::MissingKey,
                "experiment",
                "[experiment] names no experiment",
                Some(
                    "add a section [experiment.funnel_repose] with at least drop_height, mix \
                     and wall_material (or [experiment.lifting_cylinder], rotating_drum, \
                     hopper_discharge or bulk_density with their required keys), or take \
                     [experiment] out"
                        .to_string(),
                ),
            ),
        }
    }
    if let Some(o) = &p.output {
        if let Some(s) = &o.states {
            check_output(
                out,
                "output.states",
                s.every.si(),
                "file",
                &s.file,
                "states.csv",
            );
        }
        if let Some(v) = &o.vtk {
            check_output(out, "output.vtk", v.every.si(), "folder", &v.folder, "vtk");
        }
        if let Some(c) = &o.checkpoint {
            out.positive("output.checkpoint.every", c.every.si(), "s", None);
        }
    }
}

/// One output of `[output]` (`key` is `output.states` or `output.vtk`): its interval positive,
/// its path (`path_key`, default `default`) a plain relative one inside the output folder.
fn check_output(
    out: &mut Problems<'_, '_>,
    key: &str,
    every: f64,
    path_key: &str,
    path: &str,
    default: &str,
) {
    out.positive(join(key, "every"), every, "s", None);
    let path_key = join(key, path_key);
    if path.trim().is_empty() {
        let what = if path_key.ends_with("folder") {
            "the folder name is empty"
        } else {
            "the file name is empty"
        };
        out.error(
            ErrorKind::OutOfRange,
            &path_key,
            what,
            Some(format!("leave it out for \"{default}\"")),
        );
    } else if let Err(message) = crate::output_path::check_relative(path) {
        out.error(
            ErrorKind::InvalidValue,
            &path_key,
            message,
            Some(crate::output_path::HINT.to_string()),
        );
    }
}

fn check_pellet(name: &str, pellet: &PelletSpec, out: &mut Problems<'_, '_>) {
    let key = join(&join("shapes", name), "pellet");
    if !(1..=MAX_PELLET_SPHERES).contains(&pellet.spheres) {
        out.error(
            ErrorKind::OutOfRange,
            join(&key, "spheres"),
            format!(
                "spheres = {} is out of range: a pellet chain has 1 to {MAX_PELLET_SPHERES} spheres",
                pellet.spheres
            ),
            Some("the paper's pellets have 2 to 8 spheres".to_string()),
        );
    }
    out.positive(
        join(&key, "sphere_diameter"),
        pellet.sphere_diameter.si(),
        "m",
        Some("the paper's spheres are 6 mm"),
    );
    let targets = pellet.target_keys();
    match targets.len() {
        0 => out.error(
            ErrorKind::Shape,
            key.clone(),
            format!("pellet `{name}` has no length, volume or class_volume to set its spacing"),
            Some(
                "give exactly one of: length (tip to tip), volume (of the union of the spheres), \
                 class_volume (of the real pellet: the chain gets the length of a cylinder of \
                 pellet_diameter and that volume)"
                    .to_string(),
            ),
        ),
        1 => {}
        _ => out.error(
            ErrorKind::Shape,
            join(&key, targets[1]),
            format!(
                "pellet `{name}` has {}, but the spacing of its spheres is set by exactly one of {}",
                targets.join(" and "),
                PELLET_TARGET_KEYS.join(", ")
            ),
            Some(format!("keep one of {}", targets.join(" and "))),
        ),
    }
    for (k, v) in [
        ("length", pellet.length.map(|x| x.si())),
        ("volume", pellet.volume.map(|x| x.si())),
        ("class_volume", pellet.class_volume.map(|x| x.si())),
        ("pellet_diameter", pellet.pellet_diameter.map(|x| x.si())),
    ] {
        if let Some(v) = v {
            let unit = if k.ends_with("volume") { "m^3" } else { "m" };
            out.positive(join(&key, k), v, unit, None);
        }
    }
    if pellet.pellet_diameter.is_some() && !pellet.uses_pellet_diameter() {
        out.warn(
            join(&key, "pellet_diameter"),
            "pellet_diameter is used only with class_volume or mass = \"cylinder\"; it is ignored here",
            None,
        );
    }
}

/// Checks a region's sizes and directions.
pub(crate) fn check_region(key: &str, r: &RegionSpec, out: &mut Problems<'_, '_>) {
    match r {
        RegionSpec::Cylinder(c) => {
            let k = join(key, "cylinder");
            out.direction(c.axis, join(&k, "axis"));
            out.positive(join(&k, "radius"), c.radius.si(), "m", None);
            out.positive(join(&k, "length"), c.length.si(), "m", None);
        }
        RegionSpec::Box(b) => {
            let k = join(key, "box");
            let axes = ["x", "y", "z"];
            let flat: Vec<&str> = (0..3)
                .filter(|&a| b.max[a].si() <= b.min[a].si()) // values are finite
                .map(|a| axes[a])
                .collect();
            if !flat.is_empty() {
                out.error(
                    ErrorKind::OutOfRange,
                    join(&k, "max"),
                    format!(
                        "the box's max corner is not above its min corner along {}",
                        flat.join(", ")
                    ),
                    Some("max must exceed min along x, y and z".to_string()),
                );
            }
        }
    }
}

fn check_factory(i: usize, f: &crate::schema::FactorySpec, out: &mut Problems<'_, '_>) {
    let key = index("factories", i);
    if f.name.trim().is_empty() {
        out.error(
            ErrorKind::OutOfRange,
            join(&key, "name"),
            "the factory's name is empty",
            None,
        );
    }
    check_region(&join(&key, "region"), &f.region, out);
    if f.count == 0 {
        out.error(
            ErrorKind::OutOfRange,
            join(&key, "count"),
            "count = 0 is out of range: a factory inserts at least 1 particle",
            Some("take the factory out if it is not wanted".to_string()),
        );
    }
    check_mix(&key, &f.mix, out);
    match (&f.rate, &f.at) {
        (None, None) => out.error(
            ErrorKind::MissingKey,
            key.clone(),
            format!("factory `{}` has neither rate nor at", f.name),
            Some(
                "give rate = \"2000 /s\" (particles per second, optionally with start) or \
                 at = 0.0 (all at once, at that time)"
                    .to_string(),
            ),
        ),
        (Some(_), Some(_)) => out.error(
            ErrorKind::OutOfRange,
            join(&key, "at"),
            format!(
                "factory `{}` has both rate and at, but it inserts one way",
                f.name
            ),
            Some("keep one of the two".to_string()),
        ),
        _ => {}
    }
    if let Some(r) = f.rate {
        out.positive(join(&key, "rate"), r.si(), "particles per second", None);
    }
    if let Some(t) = f.at {
        out.non_negative(join(&key, "at"), t.si(), "s", None);
    }
    if let Some(t) = f.start {
        out.non_negative(join(&key, "start"), t.si(), "s", None);
        if f.rate.is_none() {
            out.error(
                ErrorKind::OutOfRange,
                join(&key, "start"),
                format!(
                    "factory `{}` has start, which goes with rate; with at, the time is at",
                    f.name
                ),
                Some("take start out, or insert at a rate".to_string()),
            );
        }
    }
}

fn check_sink(i: usize, sink: &crate::schema::SinkSpec, out: &mut Problems<'_, '_>) {
    let key = index("sinks", i);
    if sink.name.trim().is_empty() {
        out.error(
            ErrorKind::OutOfRange,
            join(&key, "name"),
            "the sink's name is empty",
            None,
        );
    }
    let given = sink.rule_keys();
    match given.len() {
        0 => out.error(
            ErrorKind::MissingKey,
            key.clone(),
            format!("sink `{}` has no rule", sink.name),
            Some(format!(
                "give exactly one of: {} (e.g. below = {{ point = [0, 0, -0.05] }} deletes the \
                 particles whose centre is below z = -0.05 m)",
                SINK_RULE_KEYS.join(", ")
            )),
        ),
        1 => {}
        _ => out.error(
            ErrorKind::OutOfRange,
            join(&key, given[1]),
            format!(
                "sink `{}` has {} rules ({}), but a sink has exactly one",
                sink.name,
                given.len(),
                given.join(" and ")
            ),
            Some("keep one, and make the others sinks of their own".to_string()),
        ),
    }
    if let Some(b) = &sink.below {
        out.direction(b.normal, join(&join(&key, "below"), "normal"));
    }
    if let Some(r) = &sink.outside {
        check_region(&join(&key, "outside"), r, out);
    }
    if let Some(r) = &sink.inside {
        check_region(&join(&key, "inside"), r, out);
    }
}

fn check_funnel(f: &FunnelReposeSpec, p: &Partial, out: &mut Problems<'_, '_>) {
    let key = "experiment.funnel_repose";
    let k = |name: &str| join(key, name);
    out.positive(
        k("drop_height"),
        f.drop_height.si(),
        "m",
        Some("the height of the funnel outlet above the base; the paper uses 60 to 150 mm"),
    );
    out.positive(k("plate_radius"), f.plate_radius.si(), "m", None);
    if let Some(b) = f.border_height {
        out.positive(k("border_height"), b.si(), "m", None);
        if f.base == Base::Plate {
            out.warn(
                k("border_height"),
                "border_height is used only with base = \"pellet-bed\"; it is ignored here",
                None,
            );
        }
    }
    let (inlet, outlet) = (f.funnel_inlet_diameter.si(), f.funnel_outlet_diameter.si());
    out.positive(k("funnel_inlet_diameter"), inlet, "m", None);
    out.positive(k("funnel_outlet_diameter"), outlet, "m", None);
    if positive(inlet) && positive(outlet) && outlet >= inlet {
        out.error(
            ErrorKind::OutOfRange,
            k("funnel_outlet_diameter"),
            format!(
                "funnel_outlet_diameter = {} m is not below funnel_inlet_diameter = {} m: the \
                 funnel narrows from its inlet down to its outlet",
                exact(outlet),
                exact(inlet)
            ),
            Some("the paper's funnel has a 210 mm inlet and a 60 mm outlet".to_string()),
        );
    }
    out.positive(
        k("funnel_height"),
        f.funnel_height.si(),
        "m",
        Some(
            "the height of the cone; the default 130 mm puts the wall about 30° from the vertical",
        ),
    );
    out.non_negative(
        k("outlet_tube_length"),
        f.outlet_tube_length.si(),
        "m",
        Some("0 for no tube"),
    );
    let g = &f.generator;
    let gk = k("generator");
    out.positive(join(&gk, "radius"), g.radius.si(), "m", None);
    out.positive(join(&gk, "height"), g.height.si(), "m", None);
    out.non_negative(join(&gk, "gap"), g.gap.si(), "m", None);
    if positive(inlet) && positive(g.radius.si()) && g.radius.si() >= 0.5 * inlet {
        out.error(
            ErrorKind::OutOfRange,
            join(&gk, "radius"),
            format!(
                "the generator cylinder (radius {} m) is as wide as the funnel inlet (radius {} m) \
                 or wider: pellets would be made over the funnel's rim or beside it",
                exact(g.radius.si()),
                num(0.5 * inlet)
            ),
            Some(
                "make it narrower than the inlet radius; the paper's is 90 mm under a 105 mm inlet radius"
                    .to_string(),
            ),
        );
    }
    if f.count == 0 {
        out.error(
            ErrorKind::OutOfRange,
            k("count"),
            "count = 0 is out of range: the test needs at least 1 pellet",
            Some("the paper uses 1000 to 2500".to_string()),
        );
    }
    out.positive(k("rate"), f.rate.si(), "pellets per second", None);
    check_mix(key, &f.mix, out);
    if f.wall_material.trim().is_empty() {
        out.error(
            ErrorKind::OutOfRange,
            k("wall_material"),
            "the wall material's name is empty",
            None,
        );
    }
    check_rest(key, &f.rest, out);
    let limits = [
        ("fill_time_limit", f.fill_time_limit.si()),
        ("discharge_time_limit", f.discharge_time_limit.si()),
        ("settle_time_limit", f.settle_time_limit.si()),
    ];
    for (name, v) in limits {
        out.positive(k(name), v, "s", None);
    }
    check_duration(
        key,
        limits.iter().map(|l| l.1).sum(),
        "fill_time_limit + discharge_time_limit + settle_time_limit",
        p,
        out,
    );
}

fn check_wall(i: usize, w: &crate::schema::WallSpec, out: &mut Problems<'_, '_>) {
    let key = index("walls", i);
    let given = w.geometry_keys();
    match given.len() {
        0 => out.error(
            ErrorKind::WallGeometry,
            key.clone(),
            format!("wall `{}` has no geometry", w.name),
            Some(format!(
                "give exactly one of: {}",
                WALL_GEOMETRY_KEYS.join(", ")
            )),
        ),
        1 => {}
        _ => out.error(
            ErrorKind::WallGeometry,
            key.clone(),
            format!(
                "wall `{}` has {} geometries ({}), but a wall has exactly one",
                w.name,
                given.len(),
                given.join(" and ")
            ),
            Some("keep one, and make the others walls of their own".to_string()),
        ),
    }
    if let Some(g) = &w.plane {
        out.direction(g.normal, join(&join(&key, "plane"), "normal"));
    }
    if let Some(g) = &w.disk {
        let k = join(&key, "disk");
        out.direction(g.normal, join(&k, "normal"));
        out.positive(join(&k, "radius"), g.radius.si(), "m", None);
    }
    if let Some(g) = &w.cylinder {
        let k = join(&key, "cylinder");
        out.direction(g.axis, join(&k, "axis"));
        out.positive(join(&k, "radius"), g.radius.si(), "m", None);
        out.positive(join(&k, "length"), g.length.si(), "m", None);
    }
    if let Some(g) = &w.cone {
        let k = join(&key, "cone");
        out.direction(g.axis, join(&k, "axis"));
        let (rb, rt) = (g.radius_bottom.si(), g.radius_top.si());
        out.non_negative(join(&k, "radius_bottom"), rb, "m", None);
        out.non_negative(join(&k, "radius_top"), rt, "m", None);
        if rb == 0.0 && rt == 0.0 {
            out.error(
                ErrorKind::WallGeometry,
                k.clone(),
                "both radii of the cone are 0, so it is a line, not a surface",
                Some("give radius_bottom or radius_top > 0".to_string()),
            );
        }
        out.positive(join(&k, "length"), g.length.si(), "m", None);
    }
    if let Some(g) = &w.mesh {
        let k = join(&key, "mesh");
        out.positive(
            join(&k, "scale"),
            g.scale,
            "metres per file unit",
            Some("0.001 for a file in millimetres"),
        );
        if g.file.trim().is_empty() {
            out.error(
                ErrorKind::OutOfRange,
                join(&k, "file"),
                "the file name is empty",
                None,
            );
        }
    }
    if let Some(t) = w.remove_at {
        out.non_negative(join(&key, "remove_at"), t.si(), "s", None);
    }
    if let Some(r) = &w.remove_when_at_rest {
        let k = join(&key, "remove_when_at_rest");
        let e = r.kinetic_energy_per_mass.si();
        out.positive(join(&k, "kinetic_energy_per_mass"), e, "J/kg", None);
        out.non_negative(join(&k, "after"), r.after.si(), "s", None);
        if w.remove_at.is_some() {
            out.error(
                ErrorKind::OutOfRange,
                k,
                format!(
                    "wall `{}` has both remove_at and remove_when_at_rest, but a wall is removed one way",
                    w.name
                ),
                Some("keep one of the two".to_string()),
            );
        }
    }
}

/// Checks a reference by name to an item of `what` kind; returns whether the name is in the file
/// (a broken item counts: its own problems are reported where it is).
pub(crate) fn reference(
    out: &mut Problems<'_, '_>,
    key: String,
    name: &str,
    what: &str,
    section: &str,
    defined: &BTreeSet<&str>,
    broken: &BTreeSet<String>,
) -> bool {
    if defined.contains(name) || broken.contains(name) {
        return true;
    }
    let suggestion = nearest(
        name,
        defined
            .iter()
            .copied()
            .chain(broken.iter().map(String::as_str)),
    )
    .map(|k| format!("; did you mean `{k}`?"))
    .unwrap_or_default();
    let mut all: Vec<&str> = defined
        .iter()
        .copied()
        .chain(broken.iter().map(String::as_str))
        .collect();
    all.sort_unstable();
    let known = if all.is_empty() {
        format!("none is defined; add a section [{section}.{name}]")
    } else {
        format!("the {what}s defined are: {}", all.join(", "))
    };
    out.error(
        ErrorKind::UnknownName,
        key,
        format!("no {what} named `{name}`{suggestion}"),
        Some(known),
    );
    false
}

/// Why two materials can touch, for messages.
#[derive(Clone, Debug)]
enum Touch {
    Particles(String, String),
    Wall(String, String),
}

/// Checks every reference by name, wall names, and the interactions.
pub(crate) fn check_references(p: &Partial, out: &mut Problems<'_, '_>) {
    let materials: BTreeSet<&str> = p.materials.keys().map(String::as_str).collect();
    let shapes: BTreeSet<&str> = p.shapes.keys().map(String::as_str).collect();
    // Materials of particles, and of walls, that exist.
    let mut particle_materials: BTreeSet<String> = BTreeSet::new();
    let mut wall_materials: BTreeMap<String, String> = BTreeMap::new();
    for (i, particle) in &p.particles {
        let key = index("particles", *i);
        reference(
            out,
            join(&key, "shape"),
            &particle.shape,
            "shape",
            "shapes",
            &shapes,
            &p.broken_shapes,
        );
        if reference(
            out,
            join(&key, "material"),
            &particle.material,
            "material",
            "materials",
            &materials,
            &p.broken_materials,
        ) {
            particle_materials.insert(particle.material.clone());
        }
    }
    for (i, f) in &p.particle_files {
        if reference(
            out,
            join(&index("particle_files", *i), "material"),
            &f.material,
            "material",
            "materials",
            &materials,
            &p.broken_materials,
        ) {
            particle_materials.insert(f.material.clone());
        }
    }
    let mut factory_names: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, f) in &p.factories {
        let key = index("factories", *i);
        if let Some(first) = factory_names.insert(&f.name, *i) {
            out.error(
                ErrorKind::DuplicateName,
                join(&key, "name"),
                format!(
                    "factories[{first}] and factories[{i}] are both named `{}`",
                    f.name
                ),
                Some("give every factory a name of its own".to_string()),
            );
        }
        mix_references(
            out,
            &key,
            &f.mix,
            &shapes,
            &materials,
            p,
            &mut particle_materials,
        );
    }
    let mut sink_names: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, sink) in &p.sinks {
        if let Some(first) = sink_names.insert(&sink.name, *i) {
            out.error(
                ErrorKind::DuplicateName,
                join(&index("sinks", *i), "name"),
                format!(
                    "sinks[{first}] and sinks[{i}] are both named `{}`",
                    sink.name
                ),
                Some("give every sink a name of its own".to_string()),
            );
        }
    }
    // The walls an experiment adds, by name.
    let mut experiment_walls: Vec<&str> = Vec::new();
    let mut experiment_name = "";
    if let Some(c) = p.experiment.as_ref().and_then(|e| e.chosen()) {
        let key = c.key();
        mix_references(
            out,
            key,
            c.mix(),
            &shapes,
            &materials,
            p,
            &mut particle_materials,
        );
        if reference(
            out,
            join(key, "wall_material"),
            c.wall_material(),
            "material",
            "materials",
            &materials,
            &p.broken_materials,
        ) {
            wall_materials
                .entry(c.wall_material().to_string())
                .or_insert_with(|| c.main_wall().to_string());
        }
        if let Some(end) = c.end_wall_material()
            && reference(
                out,
                join(key, "end_wall_material"),
                end,
                "material",
                "materials",
                &materials,
                &p.broken_materials,
            )
        {
            wall_materials
                .entry(end.to_string())
                .or_insert_with(|| crate::experiment::FRONT_WALL.to_string());
        }
        experiment_walls = c.wall_names();
        experiment_name = key.trim_start_matches("experiment.");
    }
    let mut wall_names: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, w) in &p.walls {
        let key = index("walls", *i);
        if let Some(first) = wall_names.insert(&w.name, *i) {
            out.error(
                ErrorKind::DuplicateName,
                join(&key, "name"),
                format!("walls[{first}] and walls[{i}] are both named `{}`", w.name),
                Some("give every wall a name of its own".to_string()),
            );
        }
        if w.name.trim().is_empty() {
            out.error(
                ErrorKind::OutOfRange,
                join(&key, "name"),
                "the wall's name is empty",
                None,
            );
        }
        if experiment_walls.contains(&w.name.as_str()) {
            out.error(
                ErrorKind::DuplicateName,
                join(&key, "name"),
                format!(
                    "the {} experiment makes a wall named `{}` too",
                    experiment_name, w.name
                ),
                Some(format!(
                    "rename this wall; the experiment's walls are: {}",
                    experiment_walls.join(", ")
                )),
            );
        }
        if reference(
            out,
            join(&key, "material"),
            &w.material,
            "material",
            "materials",
            &materials,
            &p.broken_materials,
        ) {
            wall_materials
                .entry(w.material.clone())
                .or_insert_with(|| w.name.clone());
        }
    }
    // Interactions: references, duplicates.
    let mut defined: BTreeMap<(String, String), usize> = BTreeMap::new();
    for (i, it) in &p.interactions {
        let key = join(&index("interactions", *i), "materials");
        let mut ok = true;
        for m in &it.materials {
            ok &= reference(
                out,
                key.clone(),
                m,
                "material",
                "materials",
                &materials,
                &p.broken_materials,
            );
        }
        if !ok {
            continue;
        }
        let pair = ordered(&it.materials[0], &it.materials[1]);
        if let Some(first) = defined.get(&pair) {
            out.error(
                ErrorKind::DuplicateInteraction,
                key,
                format!(
                    "interactions[{i}] repeats the pair ({}, {}) of interactions[{first}]",
                    pair.0, pair.1
                ),
                Some("keep one interaction per unordered pair of materials".to_string()),
            );
        } else {
            defined.insert(pair, *i);
        }
    }
    if p.broken_interactions {
        return;
    }
    // Every pair that can touch needs an interaction.
    let mut needed: BTreeMap<(String, String), Touch> = BTreeMap::new();
    let pm: Vec<&String> = particle_materials.iter().collect();
    for (a, ma) in pm.iter().enumerate() {
        for mb in &pm[a..] {
            needed
                .entry(ordered(ma, mb))
                .or_insert_with(|| Touch::Particles((*ma).clone(), (*mb).clone()));
        }
        for (mw, wall) in &wall_materials {
            needed
                .entry(ordered(ma, mw))
                .or_insert_with(|| Touch::Wall((*ma).clone(), wall.clone()));
        }
    }
    for (pair, why) in needed {
        if defined.contains_key(&pair) {
            continue;
        }
        let reason = match why {
            Touch::Particles(a, b) if a == b => format!("particles of `{a}` touch each other"),
            Touch::Particles(a, b) => format!("particles of `{a}` touch particles of `{b}`"),
            Touch::Wall(a, w) => format!("particles of `{a}` touch the wall `{w}`"),
        };
        out.error(
            ErrorKind::MissingInteraction,
            "interactions",
            format!(
                "no interaction for the materials `{}` and `{}`, which can touch: {reason}",
                pair.0, pair.1
            ),
            Some(format!(
                "add [[interactions]] with materials = [\"{}\", \"{}\"], restitution, \
                 sliding_friction and rolling_friction",
                pair.0, pair.1
            )),
        );
    }
}

/// Checks the shapes and materials of a mix; notes the materials that exist.
fn mix_references(
    out: &mut Problems<'_, '_>,
    key: &str,
    mix: &[MixSpec],
    shapes: &BTreeSet<&str>,
    materials: &BTreeSet<&str>,
    p: &Partial,
    particle_materials: &mut BTreeSet<String>,
) {
    for (k, m) in mix.iter().enumerate() {
        let at = index(&join(key, "mix"), k);
        reference(
            out,
            join(&at, "shape"),
            &m.shape,
            "shape",
            "shapes",
            shapes,
            &p.broken_shapes,
        );
        if reference(
            out,
            join(&at, "material"),
            &m.material,
            "material",
            "materials",
            materials,
            &p.broken_materials,
        ) {
            particle_materials.insert(m.material.clone());
        }
    }
}

/// An unordered pair as an ordered key.
pub(crate) fn ordered(a: &str, b: &str) -> (String, String) {
    if a <= b {
        (a.to_string(), b.to_string())
    } else {
        (b.to_string(), a.to_string())
    }
}
