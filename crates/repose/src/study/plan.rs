//! From a study to its runs: the points of a grid, each run's seed and patched case, checked
//! through the case schema before anything runs.

use std::path::{Path, PathBuf};

use repose_case::Case;

use super::file::{Experiment, Grid, Parameter, Setting, StudyError, StudyErrors};
use super::patch::KeyPath;

/// One point: the values of the swept parameters, and what it is compared with.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Global index: the `p` of `pNNN` and of the seed.
    pub index: usize,
    /// What part of the study it belongs to: `sweep`, `design`, `confirmation`, or a validation
    /// group's name.
    pub stage: String,
    /// Each parameter's name and value at this point.
    pub values: Vec<(String, toml::Value)>,
    /// Everything set in the case: the grid's settings, then the point's parameters.
    pub patches: Vec<Setting>,
    /// Runs at the point.
    pub repeats: usize,
    /// The experiment it is compared with.
    pub experiment: Option<Experiment>,
}

impl Point {
    /// `name = value, ...` for messages and tables.
    pub fn describe(&self) -> String {
        if self.values.is_empty() {
            return "base case".into();
        }
        self.values
            .iter()
            .map(|(n, v)| format!("{n} = {}", super::file::short_value(v)))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// `pNNN`.
    pub fn id(&self) -> String {
        format!("p{:03}", self.index)
    }
}

/// One run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// `pNNN-rNN`, the name of its folder.
    pub id: String,
    /// Index into the plan's points.
    pub point: usize,
    /// Repeat, from 0.
    pub repeat: usize,
    /// Its seed: `seed + 1000·point + repeat`.
    pub seed: u64,
}

/// The seed of run `repeat` of point `point`.
pub fn seed_of(seed: u64, point: usize, repeat: usize) -> u64 {
    seed + 1000 * point as u64 + repeat as u64
}

/// The points of `grid` in order: the first parameter outermost, the last varying fastest;
/// `first_index` is the global index of the first; `extra` patches (the calibrated value) go
/// after the grid's settings.
pub fn grid_points(grid: &Grid, stage: &str, first_index: usize, extra: &[Setting]) -> Vec<Point> {
    let mut combos: Vec<Vec<usize>> = vec![Vec::new()];
    for p in &grid.parameters {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                (0..p.values.len()).map(move |i| {
                    let mut next = c.clone();
                    next.push(i);
                    next
                })
            })
            .collect();
    }
    combos
        .into_iter()
        .enumerate()
        .map(|(k, combo)| {
            let values: Vec<(String, toml::Value)> = grid
                .parameters
                .iter()
                .zip(&combo)
                .map(|(p, &i)| (p.name.clone(), p.values[i].clone()))
                .collect();
            let mut patches: Vec<Setting> = grid.set.clone();
            patches.extend_from_slice(extra);
            for (p, &i) in grid.parameters.iter().zip(&combo) {
                for path in &p.paths {
                    patches.push((path.clone(), p.values[i].clone()));
                }
            }
            let experiment = grid
                .experiment
                .iter()
                .find(|e| matches_point(e, &grid.parameters, &combo))
                .cloned();
            Point {
                index: first_index + k,
                stage: stage.to_string(),
                values,
                patches,
                repeats: grid.repeats,
                experiment,
            }
        })
        .collect()
}

/// Whether the experiment entry belongs to the point `combo` of `parameters`.
fn matches_point(e: &Experiment, parameters: &[Parameter], combo: &[usize]) -> bool {
    e.point.iter().all(|(path, value)| {
        parameters.iter().zip(combo).any(|(p, &i)| {
            (p.name == *path || p.paths.iter().any(|k| k.text() == path))
                && super::file::same_value(&p.values[i], value)
        })
    })
}

/// The runs of `points`, in order.
pub fn runs_of(points: &[Point], seed: u64) -> Vec<Run> {
    points
        .iter()
        .enumerate()
        .flat_map(|(k, p)| {
            (0..p.repeats).map(move |r| Run {
                id: format!("p{:03}-r{:02}", p.index, r),
                point: k,
                repeat: r,
                seed: seed_of(seed, p.index, r),
            })
        })
        .collect()
}

/// The base case: its TOML table, folder and name, after checking that it runs as it is.
#[derive(Debug, Clone)]
pub struct BaseCase {
    /// The case file.
    pub path: PathBuf,
    /// Its table.
    pub table: toml::Table,
    /// Its folder (relative paths inside it are read from there).
    pub dir: PathBuf,
    /// Its name (file stem).
    pub name: String,
    /// The base case as read (resolved, with its defaults).
    pub case: Case,
    /// A fingerprint of the base case file's text ([`text_hash`]): recorded in each run's
    /// `point.json`, so that a resumed study whose base case changed is recognised.
    pub hash: String,
}

/// A fingerprint of a text: `fnv1a64:` and the 64-bit FNV-1a hash in hex. It tells whether a
/// file changed between two invocations of a study; it is not a defence against anyone making
/// two texts collide, so a cryptographic hash (and a dependency for it) is not needed. FNV-1a is
/// a few lines (Fowler, Noll, Vo: <http://www.isthe.com/chongo/tech/comp/fnv/>), and std's
/// `DefaultHasher` is not promised to stay the same between Rust releases.
pub fn text_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

impl BaseCase {
    /// Reads and checks the case at `path`; its own problems are reported with their lines.
    pub fn load(path: &Path, study_label: &str) -> Result<BaseCase, StudyErrors> {
        let label = path.display().to_string();
        let case = repose_case::load(path).map_err(|errors| StudyErrors {
            errors: errors
                .iter()
                .map(|e| {
                    StudyError::new(
                        study_label,
                        "study.base_case",
                        format!("the base case cannot run: {e}"),
                    )
                })
                .collect(),
        })?;
        let bytes = repose_case::files::read_capped(
            path,
            repose_case::files::MAX_CASE_FILE_BYTES,
            "a case file",
        )
        .map_err(|e| StudyError::new(study_label, "study.base_case", format!("{label}: {e}")))?;
        let text = String::from_utf8(bytes).map_err(|e| {
            StudyError::new(study_label, "study.base_case", format!("{label}: {e}"))
        })?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| {
            StudyError::new(study_label, "study.base_case", format!("{label}: {e}"))
        })?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(BaseCase {
            path: path.to_path_buf(),
            table,
            dir,
            name: case.name.clone(),
            case,
            hash: text_hash(&text),
        })
    }

    /// The text of the case of `point` with `seed`.
    pub fn patched(&self, point: &Point, seed: u64) -> Result<String, String> {
        let mut table = self.table.clone();
        for (path, value) in &point.patches {
            path.set(&mut table, value.clone())?;
        }
        KeyPath::parse("simulation.seed")
            .and_then(|p| p.set(&mut table, toml::Value::Integer(seed as i64)))?;
        toml::to_string(&table).map_err(|e| format!("writing the patched case: {e}"))
    }

    /// Builds the case of `point` with `seed`, or says why it cannot run: each problem with the
    /// study key `key` and the point.
    pub fn build(
        &self,
        point: &Point,
        seed: u64,
        run_name: &str,
        study_label: &str,
        key: &str,
    ) -> Result<(Case, String), StudyErrors> {
        let at = format!("{key} {} ({})", point.id(), point.describe());
        let text = self
            .patched(point, seed)
            .map_err(|e| StudyError::new(study_label, at.clone(), e))?;
        let name = format!("{}-{run_name}", self.name);
        match repose_case::parse(&text, &self.dir, &name) {
            Ok(case) => Ok((case, text)),
            Err(errors) => Err(StudyErrors {
                errors: errors
                    .iter()
                    .map(|e| {
                        // Lines of the patched text are not the base case's: drop them.
                        let mut e = e.clone();
                        e.location = None;
                        if e.file == name {
                            e.file = String::new();
                        }
                        StudyError::new(
                            study_label,
                            at.clone(),
                            format!("the patched case cannot run: {e}"),
                        )
                    })
                    .collect(),
            }),
        }
    }
}

/// Checks that every point's case builds (with the seed of its first run); collects every
/// problem.
pub fn check_points(
    base: &BaseCase,
    points: &[Point],
    seed: u64,
    study_label: &str,
    key_of: impl Fn(&Point) -> String,
) -> Result<Vec<Case>, StudyErrors> {
    let mut errors = Vec::new();
    let mut cases = Vec::new();
    for p in points {
        match base.build(
            p,
            seed_of(seed, p.index, 0),
            &p.id(),
            study_label,
            &key_of(p),
        ) {
            Ok((case, _)) => cases.push(case),
            Err(e) => errors.extend(e.errors),
        }
    }
    if errors.is_empty() {
        Ok(cases)
    } else {
        Err(StudyErrors { errors })
    }
}

/// Sphere-steps per second of one thread, measured on the dense-column benchmark
/// (docs/performance.md), for the upper bound of a run's cost.
pub const SPHERE_STEPS_PER_SECOND: f64 = 6.0e6;

/// An upper bound on the wall time of one run of `case` on one thread [s]: every step to the
/// case's duration (for the funnel test, to the sum of its phase limits if shorter) with every
/// sphere the case and its factories can hold, at [`SPHERE_STEPS_PER_SECOND`].
pub fn cost_upper_bound(case: &Case) -> f64 {
    let mut duration = case.duration;
    if let Some(e) = &case.experiment {
        duration = duration.min(e.time_limit());
    }
    let steps = (duration / case.settings.time_step).ceil();
    let shapes = &case.world.shapes;
    let mut spheres = case.world.spheres.len() as f64;
    for f in &case.factories {
        let spec = f.spec();
        let total: f64 = spec.shapes.iter().map(|c| c.fraction).sum();
        let mean: f64 = spec
            .shapes
            .iter()
            .map(|c| {
                c.fraction / total.max(1e-300)
                    * shapes
                        .get(c.shape.0 as usize)
                        .map_or(1.0, |s| s.spheres.len() as f64)
            })
            .sum();
        spheres += spec.count as f64 * mean;
    }
    steps * spheres.max(1.0) / SPHERE_STEPS_PER_SECOND
}

/// A duration in words: `42 s`, `8 min`, `2 h 05 min`.
pub fn duration_words(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "unknown".into();
    }
    if seconds < 90.0 {
        format!("{seconds:.0} s")
    } else if seconds < 5400.0 {
        format!("{:.0} min", seconds / 60.0)
    } else {
        let minutes = (seconds / 60.0).round() as u64;
        format!("{} h {:02} min", minutes / 60, minutes % 60)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::file::Parameter;

    fn param(name: &str, values: &[f64]) -> Parameter {
        Parameter {
            name: name.into(),
            paths: vec![KeyPath::parse(name).unwrap()],
            values: values.iter().map(|&v| toml::Value::Float(v)).collect(),
        }
    }

    #[test]
    fn grid_is_the_product_with_the_last_axis_fastest() {
        let grid = Grid {
            name: "sweep".into(),
            set: vec![],
            parameters: vec![param("a.x", &[1.0, 2.0]), param("b.y", &[10.0, 20.0, 30.0])],
            repeats: 2,
            experiment: vec![Experiment {
                point: vec![("b.y".into(), toml::Value::Integer(20))],
                mean: 1.0,
                sd: None,
                n: None,
                tolerance: None,
                source: None,
            }],
        };
        let points = grid_points(&grid, "sweep", 0, &[]);
        assert_eq!(points.len(), 6);
        assert_eq!(points[1].describe(), "a.x = 1, b.y = 20");
        assert_eq!(points[3].values[0].1, toml::Value::Float(2.0));
        let with_experiment: Vec<usize> = points
            .iter()
            .filter(|p| p.experiment.is_some())
            .map(|p| p.index)
            .collect();
        assert_eq!(with_experiment, [1, 4]);
        let runs = runs_of(&points, 5);
        assert_eq!(runs.len(), 12);
        assert_eq!(runs[3].id, "p001-r01");
        assert_eq!(runs[3].seed, 5 + 1000 + 1);
        // Seeds are distinct.
        let mut seeds: Vec<u64> = runs.iter().map(|r| r.seed).collect();
        seeds.dedup();
        assert_eq!(seeds.len(), 12);
    }

    /// The published FNV-1a 64 test vectors (the empty string and "a").
    #[test]
    fn text_hash_is_fnv1a64() {
        assert_eq!(text_hash(""), "fnv1a64:cbf29ce484222325");
        assert_eq!(text_hash("a"), "fnv1a64:af63dc4c8601ec8c");
        assert_ne!(text_hash("seed = 1"), text_hash("seed = 2"));
    }

    #[test]
    fn durations_read_well() {
        assert_eq!(duration_words(42.0), "42 s");
        assert_eq!(duration_words(480.0), "8 min");
        assert_eq!(duration_words(7.5 * 3600.0), "7 h 30 min");
    }
}
