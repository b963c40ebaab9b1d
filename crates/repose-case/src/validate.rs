//! Checks on the values that read: physical ranges, references by name, interactions for every
//! pair of materials that can touch, wall geometry keys. Every problem is collected.

use std::collections::{BTreeMap, BTreeSet};

use crate::document::{Document, index, join};
use crate::errors::{CaseError, ErrorKind, nearest};
use crate::experiment::Chosen;
use crate::read::Partial;
use crate::schema::{
    Base, FunnelReposeSpec, MAX_PELLET_SPHERES, MixSpec, PELLET_TARGET_KEYS, PelletSpec,
    RegionSpec, RollingChoice, SINK_RULE_KEYS, ShapeSpec, TangentialChoice, TimeStep,
    WALL_GEOMETRY_KEYS,
};

/// Problems and warnings found so far.
pub(crate) struct Problems<'d, 'a> {
    pub doc: &'d Document<'a>,
    pub errors: Vec<CaseError>,
    pub warnings: Vec<CaseError>,
}

impl<'d, 'a> Problems<'d, 'a> {
    pub(crate) fn new(doc: &'d Document<'a>) -> Self {
        Self {
            doc,
            errors: Vec::new(),
            warnings: Vec::new(),
        }
    }

    /// Records a problem at `key`.
    pub(crate) fn error(
        &mut self,
        kind: ErrorKind,
        key: impl Into<String>,
        message: impl Into<String>,
        hint: impl Into<Option<String>>,
    ) {
        let mut e = self.doc.error(kind, key, message);
        e.hint = hint.into();
        self.errors.push(e);
    }

    /// Records a warning at `key`.
    pub(crate) fn warn(
        &mut self,
        key: impl Into<String>,
        message: impl Into<String>,
        hint: impl Into<Option<String>>,
    ) {
        let mut e = self.doc.error(ErrorKind::OutOfRange, key, message);
        e.hint = hint.into();
        self.warnings.push(e);
    }

    /// Refuses `value` at `key` unless `ok`; `range` describes the allowed values.
    pub(crate) fn range(
        &mut self,
        ok: bool,
        key: String,
        value: f64,
        range: &str,
        hint: Option<&str>,
    ) {
        if !ok {
            self.error(
                ErrorKind::OutOfRange,
                key.clone(),
                format!(
                    "{} = {} is out of range: it must be {range}",
                    last(&key),
                    exact(value)
                ),
                hint.map(str::to_string),
            );
        }
    }

    /// Refuses a direction that is zero or not finite.
    fn direction(&mut self, v: [f64; 3], key: String) {
        let finite = v.iter().all(|x| x.is_finite());
        if !finite || v.iter().all(|&x| x == 0.0) {
            self.error(
                ErrorKind::OutOfRange,
                key,
                format!(
                    "the direction [{}, {}, {}] is {}",
                    exact(v[0]),
                    exact(v[1]),
                    exact(v[2]),
                    if finite { "zero" } else { "not finite" }
                ),
                Some(
                    "give a non-zero direction, like [0, 0, 1]; its length does not matter".into(),
                ),
            );
        }
    }
}

/// The last segment of a key path.
fn last(key: &str) -> &str {
    key.rsplit('.').next().unwrap_or(key)
}

fn ordinary(a: f64) -> bool {
    a == 0.0 || !a.is_finite() || (1e-3..1e6).contains(&a)
}

/// A derived number for messages, to four significant digits: plain for ordinary magnitudes, in
/// exponent form otherwise.
pub(crate) fn num(x: f64) -> String {
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if ordinary(x.abs()) {
        let decimals = if x == 0.0 || !x.is_finite() {
            0
        } else {
            (3 - x.abs().log10().floor() as i32).max(0) as usize
        };
        trim(format!("{x:.decimals$}"))
    } else {
        let s = format!("{x:.3e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{exponent}", trim(mantissa.to_string()))
    }
}

/// A value as the user gave it (every digit), in exponent form for tiny and huge magnitudes.
pub(crate) fn exact(x: f64) -> String {
    if ordinary(x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

pub(crate) fn positive(x: f64) -> bool {
    x > 0.0 && x.is_finite()
}

pub(crate) fn non_negative(x: f64) -> bool {
    x >= 0.0 && x.is_finite()
}

fn fraction(x: f64) -> bool {
    x > 0.0 && x <= 1.0
}

/// Checks every value against its physical range.
pub(crate) fn check_ranges(p: &Partial, out: &mut Problems<'_, '_>) {
    if let Some(s) = &p.simulation {
        out.range(
            positive(s.duration.si()),
            "simulation.duration".into(),
            s.duration.si(),
            "> 0 (s)",
            None,
        );
        if let TimeStep::Fixed(dt) = s.time_step {
            out.range(
                positive(dt.si()),
                "simulation.time_step".into(),
                dt.si(),
                "> 0 (s)",
                Some("or use time_step = \"auto\""),
            );
        }
        out.range(
            fraction(s.time_step_fraction),
            "simulation.time_step_fraction".into(),
            s.time_step_fraction,
            "in (0, 1]",
            Some("0.1 to 0.4 is usual; 0.2 is the default"),
        );
        if let Some(skin) = s.skin {
            out.range(
                positive(skin.si()),
                "simulation.skin".into(),
                skin.si(),
                "> 0 (m)",
                Some("leave it out for 0.1 × the smallest sphere diameter"),
            );
        }
        out.range(
            fraction(s.max_overlap_fraction),
            "simulation.max_overlap_fraction".into(),
            s.max_overlap_fraction,
            "in (0, 1]",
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
            let wake = r.wake_speed.map(|w| ("wake_speed", w.si(), "> 0 (m/s)"));
            for (name, v, range) in [
                ("speed", r.speed.si(), "> 0 (m/s)"),
                ("after", r.after.si(), "> 0 (s)"),
            ]
            .into_iter()
            .chain(wake)
            {
                out.range(
                    positive(v),
                    format!("simulation.resting.{name}"),
                    v,
                    range,
                    Some("leave it out for the default (docs/case-file.md, \"Resting particles\")"),
                );
            }
        }
    }
    if let Some(c) = &p.contact {
        if let Some(d) = c.rolling_damping {
            out.range(
                non_negative(d),
                "contact.rolling_damping".into(),
                d,
                ">= 0",
                None,
            );
            if c.rolling != RollingChoice::Epsd {
                out.warn(
                    "contact.rolling_damping",
                    "rolling_damping is used only with rolling = \"epsd\"; it is ignored here",
                    None,
                );
            }
        }
        if let Some(d) = c.tangential_damping {
            out.range(
                non_negative(d),
                "contact.tangential_damping".into(),
                d,
                ">= 0",
                None,
            );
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
        out.range(
            positive(m.density.si()),
            join(&key, "density"),
            m.density.si(),
            "> 0 (kg/m^3)",
            None,
        );
        out.range(
            positive(m.youngs_modulus.si()),
            join(&key, "youngs_modulus"),
            m.youngs_modulus.si(),
            "> 0 (Pa)",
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
        out.range(
            it.restitution > 0.0 && it.restitution <= 1.0,
            join(&key, "restitution"),
            it.restitution,
            "in (0, 1]",
            Some(if it.restitution > 1.0 {
                "above 1 an impact would gain energy; 1 is a perfectly elastic one"
            } else {
                "0 would need infinite damping; use a small value such as 0.01 for a dead impact"
            }),
        );
        out.range(
            non_negative(it.sliding_friction),
            join(&key, "sliding_friction"),
            it.sliding_friction,
            ">= 0",
            None,
        );
        out.range(
            non_negative(it.rolling_friction),
            join(&key, "rolling_friction"),
            it.rolling_friction,
            ">= 0",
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
            out.range(
                positive(c.every.si()),
                "output.checkpoint.every".into(),
                c.every.si(),
                "> 0 (s)",
                None,
            );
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
    out.range(positive(every), join(key, "every"), every, "> 0 (s)", None);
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
    out.range(
        positive(pellet.sphere_diameter.si()),
        join(&key, "sphere_diameter"),
        pellet.sphere_diameter.si(),
        "> 0 (m)",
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
            out.range(
                positive(v),
                join(&key, k),
                v,
                &format!("> 0 ({unit})"),
                None,
            );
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
            out.range(
                positive(c.radius.si()),
                join(&k, "radius"),
                c.radius.si(),
                "> 0 (m)",
                None,
            );
            out.range(
                positive(c.length.si()),
                join(&k, "length"),
                c.length.si(),
                "> 0 (m)",
                None,
            );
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

/// Checks a mix of shapes: at least one entry, fractions > 0, given for every entry of a mix of
/// several.
pub(crate) fn check_mix(key: &str, mix: &[MixSpec], out: &mut Problems<'_, '_>) {
    let key = join(key, "mix");
    if mix.is_empty() {
        out.error(
            ErrorKind::OutOfRange,
            key.clone(),
            "the mix is empty, so there is nothing to insert",
            Some("mix = [{ shape = \"...\", material = \"...\" }]".to_string()),
        );
        return;
    }
    let mut total = 0.0;
    let mut all = true;
    for (k, m) in mix.iter().enumerate() {
        let at = index(&key, k);
        match m.fraction {
            Some(f) => {
                out.range(
                    positive(f),
                    join(&at, "fraction"),
                    f,
                    "> 0",
                    Some("the fractions are shares by number, normalised over the mix; leave out a shape that is not wanted"),
                );
                total += f;
            }
            None if mix.len() > 1 => {
                all = false;
                out.error(
                    ErrorKind::MissingKey,
                    join(&at, "fraction"),
                    format!(
                        "missing key `fraction` in {at}: a mix of {} shapes needs a fraction for each",
                        mix.len()
                    ),
                    Some("fraction = 0.25 (shares by number; they are normalised)".to_string()),
                );
            }
            None => total += 1.0,
        }
    }
    let usual = |t: f64| (t - 1.0).abs() <= 1e-3 || (t - 100.0).abs() <= 1e-1;
    if all && total.is_finite() && total > 0.0 && mix.len() > 1 && !usual(total) {
        out.warn(
            key,
            format!(
                "the fractions sum to {}; they are normalised to 1",
                num(total)
            ),
            Some("check for a typo if they were meant to sum to 1".to_string()),
        );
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
        out.range(
            positive(r.si()),
            join(&key, "rate"),
            r.si(),
            "> 0 (particles per second)",
            None,
        );
    }
    if let Some(t) = f.at {
        out.range(
            non_negative(t.si()),
            join(&key, "at"),
            t.si(),
            ">= 0 (s)",
            None,
        );
    }
    if let Some(t) = f.start {
        out.range(
            non_negative(t.si()),
            join(&key, "start"),
            t.si(),
            ">= 0 (s)",
            None,
        );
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
    let length = |out: &mut Problems<'_, '_>, name: &str, v: f64, hint: Option<&str>| {
        out.range(positive(v), k(name), v, "> 0 (m)", hint);
    };
    length(
        out,
        "drop_height",
        f.drop_height.si(),
        Some("the height of the funnel outlet above the base; the paper uses 60 to 150 mm"),
    );
    length(out, "plate_radius", f.plate_radius.si(), None);
    if let Some(b) = f.border_height {
        length(out, "border_height", b.si(), None);
        if f.base == Base::Plate {
            out.warn(
                k("border_height"),
                "border_height is used only with base = \"pellet-bed\"; it is ignored here",
                None,
            );
        }
    }
    let (inlet, outlet) = (f.funnel_inlet_diameter.si(), f.funnel_outlet_diameter.si());
    length(out, "funnel_inlet_diameter", inlet, None);
    length(out, "funnel_outlet_diameter", outlet, None);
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
    length(
        out,
        "funnel_height",
        f.funnel_height.si(),
        Some(
            "the height of the cone; the default 130 mm puts the wall about 30° from the vertical",
        ),
    );
    out.range(
        non_negative(f.outlet_tube_length.si()),
        k("outlet_tube_length"),
        f.outlet_tube_length.si(),
        ">= 0 (m)",
        Some("0 for no tube"),
    );
    let g = &f.generator;
    let gk = k("generator");
    out.range(
        positive(g.radius.si()),
        join(&gk, "radius"),
        g.radius.si(),
        "> 0 (m)",
        None,
    );
    out.range(
        positive(g.height.si()),
        join(&gk, "height"),
        g.height.si(),
        "> 0 (m)",
        None,
    );
    out.range(
        non_negative(g.gap.si()),
        join(&gk, "gap"),
        g.gap.si(),
        ">= 0 (m)",
        None,
    );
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
    out.range(
        positive(f.rate.si()),
        k("rate"),
        f.rate.si(),
        "> 0 (pellets per second)",
        None,
    );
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
        out.range(positive(v), k(name), v, "> 0 (s)", None);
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
        out.range(
            positive(g.radius.si()),
            join(&k, "radius"),
            g.radius.si(),
            "> 0 (m)",
            None,
        );
    }
    if let Some(g) = &w.cylinder {
        let k = join(&key, "cylinder");
        out.direction(g.axis, join(&k, "axis"));
        out.range(
            positive(g.radius.si()),
            join(&k, "radius"),
            g.radius.si(),
            "> 0 (m)",
            None,
        );
        out.range(
            positive(g.length.si()),
            join(&k, "length"),
            g.length.si(),
            "> 0 (m)",
            None,
        );
    }
    if let Some(g) = &w.cone {
        let k = join(&key, "cone");
        out.direction(g.axis, join(&k, "axis"));
        let (rb, rt) = (g.radius_bottom.si(), g.radius_top.si());
        out.range(
            non_negative(rb),
            join(&k, "radius_bottom"),
            rb,
            ">= 0 (m)",
            None,
        );
        out.range(
            non_negative(rt),
            join(&k, "radius_top"),
            rt,
            ">= 0 (m)",
            None,
        );
        if rb == 0.0 && rt == 0.0 {
            out.error(
                ErrorKind::WallGeometry,
                k.clone(),
                "both radii of the cone are 0, so it is a line, not a surface",
                Some("give radius_bottom or radius_top > 0".to_string()),
            );
        }
        out.range(
            positive(g.length.si()),
            join(&k, "length"),
            g.length.si(),
            "> 0 (m)",
            None,
        );
    }
    if let Some(g) = &w.mesh {
        let k = join(&key, "mesh");
        out.range(
            positive(g.scale),
            join(&k, "scale"),
            g.scale,
            "> 0 (metres per file unit)",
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
        out.range(
            non_negative(t.si()),
            join(&key, "remove_at"),
            t.si(),
            ">= 0 (s)",
            None,
        );
    }
    if let Some(r) = &w.remove_when_at_rest {
        let k = join(&key, "remove_when_at_rest");
        let e = r.kinetic_energy_per_mass.si();
        out.range(
            positive(e),
            join(&k, "kinetic_energy_per_mass"),
            e,
            "> 0 (J/kg)",
            None,
        );
        out.range(
            non_negative(r.after.si()),
            join(&k, "after"),
            r.after.si(),
            ">= 0 (s)",
            None,
        );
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

/// Checks what `[experiment.hopper_discharge]` and `[experiment.bulk_density]` share: the count
/// and rate of the fill, its mix, the wall material, the rest criterion.
#[allow(clippy::too_many_arguments)]
pub(crate) fn check_fill(
    key: &str,
    count: u64,
    rate: f64,
    mix: &[MixSpec],
    wall_material: &str,
    rest: &crate::schema::RestSpec,
    out: &mut Problems<'_, '_>,
) {
    let k = |name: &str| join(key, name);
    if count == 0 {
        out.error(
            ErrorKind::OutOfRange,
            k("count"),
            "count = 0 is out of range: the test needs at least 1 particle",
            None,
        );
    }
    out.range(
        positive(rate),
        k("rate"),
        rate,
        "> 0 (particles per second)",
        None,
    );
    check_mix(key, mix, out);
    if wall_material.trim().is_empty() {
        out.error(
            ErrorKind::OutOfRange,
            k("wall_material"),
            "the wall material's name is empty",
            None,
        );
    }
    check_rest(key, rest, out);
}

/// Checks an experiment's `rest = { kinetic_energy_per_mass, max_speed, check_every }`: each
/// positive.
pub(crate) fn check_rest(key: &str, rest: &crate::schema::RestSpec, out: &mut Problems<'_, '_>) {
    let rk = join(key, "rest");
    for (name, v, range) in [
        (
            "kinetic_energy_per_mass",
            rest.kinetic_energy_per_mass.si(),
            "> 0 (J/kg)",
        ),
        ("max_speed", rest.max_speed.si(), "> 0 (m/s)"),
        ("check_every", rest.check_every.si(), "> 0 (s)"),
    ] {
        out.range(positive(v), join(&rk, name), v, range, None);
    }
}

/// Warns when the run's duration is shorter than an experiment's phases may take.
pub(crate) fn check_duration(
    key: &str,
    total: f64,
    what: &str,
    p: &Partial,
    out: &mut Problems<'_, '_>,
) {
    if let Some(s) = &p.simulation
        && positive(s.duration.si())
        && total > s.duration.si()
    {
        out.warn(
            "simulation.duration",
            format!(
                "duration = {} s is shorter than the {} phases may take ({what} = {} s); the \
                 run stops at duration",
                exact(s.duration.si()),
                key.trim_start_matches("experiment."),
                num(total)
            ),
            None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::{exact, num};

    #[test]
    fn numbers_print_briefly() {
        assert_eq!(num(3.867453), "3.867");
        assert_eq!(num(0.0196), "0.0196");
        assert_eq!(exact(-0.123456), "-0.123456");
        assert_eq!(exact(1.2345678e-7), "1.2345678e-7");
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(2800.0), "2800");
        assert_eq!(num(1e-5), "1e-5");
        assert_eq!(num(1.2934e-5), "1.293e-5");
        assert_eq!(num(4.8e10), "4.8e10");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(-1.0), "-1");
    }
}
