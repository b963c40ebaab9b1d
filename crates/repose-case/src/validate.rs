//! Checks on the values that read: physical ranges, references by name, interactions for every
//! pair of materials that can touch, wall geometry keys. Every problem is collected.

use std::collections::{BTreeMap, BTreeSet};

use crate::document::{Document, index, join};
use crate::errors::{CaseError, ErrorKind, nearest};
use crate::read::Partial;
use crate::schema::{RollingChoice, ShapeSpec, TangentialChoice, TimeStep, WALL_GEOMETRY_KEYS};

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
    fn range(&mut self, ok: bool, key: String, value: f64, range: &str, hint: Option<&str>) {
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

fn positive(x: f64) -> bool {
    x > 0.0 && x.is_finite()
}

fn non_negative(x: f64) -> bool {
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
        let ShapeSpec::Spheres(spheres) = shape;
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
    if let Some(o) = &p.output {
        if let Some(s) = &o.states {
            out.range(
                positive(s.every.si()),
                "output.states.every".into(),
                s.every.si(),
                "> 0 (s)",
                None,
            );
            if s.file.trim().is_empty() {
                out.error(
                    ErrorKind::OutOfRange,
                    "output.states.file",
                    "the file name is empty",
                    Some("leave it out for \"states.csv\"".to_string()),
                );
            }
        }
        if let Some(v) = &o.vtk {
            out.range(
                positive(v.every.si()),
                "output.vtk.every".into(),
                v.every.si(),
                "> 0 (s)",
                None,
            );
            if v.folder.trim().is_empty() {
                out.error(
                    ErrorKind::OutOfRange,
                    "output.vtk.folder",
                    "the folder name is empty",
                    Some("leave it out for \"vtk\"".to_string()),
                );
            }
        }
    }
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
fn reference(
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

/// An unordered pair as an ordered key.
pub(crate) fn ordered(a: &str, b: &str) -> (String, String) {
    if a <= b {
        (a.to_string(), b.to_string())
    } else {
        (b.to_string(), a.to_string())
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
