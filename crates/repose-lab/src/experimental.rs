//! The paper's experimental and simulated angles of repose, as data.
//!
//! The values live in `data/paper-experiment.toml` at the repository root, one record per
//! statement of the paper (shared/seed, "Determination of the Angle of Repose and Coefficient of
//! Rolling Friction for Wood Pellets"), each with its section, the sentence it was read from and
//! whether it came from a table or the text. The paper's Figures 5–9 are not in its text, so the
//! per-height experimental means are known only where the text states them: the file holds what
//! the text says and nothing more, and [`ExperimentalData::point`] returns `None` elsewhere.
//!
//! "About" values ("about 23° for heights of over 120 mm", §3.1) are approximate: they carry a
//! `tolerance` (this project's reading of "about", explained in `tolerance_note`) instead of a
//! standard deviation, and [`Observation::is_approximate`] says so. Relations that are not values
//! at one point — the slope of the angle against drop height, the pellet base's excess over the
//! metal base — are records of their own ([`Slope`], [`Difference`]).
//!
//! Units: in the file, drop heights in mm (keys ending `_mm`); in this API, metres, as everywhere
//! in repose-lab. Angles, SDs and tolerances in degrees.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer};
use thiserror::Error;

use crate::stats::{StatsError, Summary};

/// The piling surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Base {
    /// The stainless-steel plate, radius 102 mm ("metallic base", §3.1)
    Metal,
    /// A bed of pellets in a stainless-steel container with a 10 mm border ("pellet base", §3.1)
    Pellet,
}

/// Where in the paper a value was read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReadFrom {
    /// A value printed in one of the paper's tables
    Table,
    /// A value read from the prose, e.g. "24.1° ± 0.7°" or "about 23°"
    Text,
}

/// How many repeats a value is the mean of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(untagged)]
pub enum Repeats {
    /// Exactly this many (`n = 6`)
    Exact(usize),
    /// Somewhere in [min, max] (`n = [5, 10]`, the paper's "5–10 times")
    Between([usize; 2]),
}

impl Repeats {
    /// The smallest count the statement allows: the conservative n for a t-test.
    pub fn smallest(&self) -> usize {
        match *self {
            Repeats::Exact(n) => n,
            Repeats::Between([lo, _]) => lo,
        }
    }
}

/// An angle of repose stated in the paper, measured or simulated.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    /// The piling surface
    pub base: Base,
    /// Drop heights H it applies to (one for a measured value; several for "about 23° over
    /// 120 mm") [m]; `drop_heights_mm` in the file
    #[serde(rename = "drop_heights_mm", deserialize_with = "millimetres")]
    pub drop_heights: Vec<f64>,
    /// Mean angle [°]
    pub mean: f64,
    /// Standard deviation, where stated [°]
    #[serde(default)]
    pub sd: Option<f64>,
    /// Repeats, where stated
    #[serde(default)]
    pub n: Option<Repeats>,
    /// Where the repeat count is stated
    #[serde(default)]
    pub n_source: Option<String>,
    /// Half-width of an "about" value, this file's reading of the word [°]; `None` for a stated
    /// value
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Why that tolerance
    #[serde(default)]
    pub tolerance_note: Option<String>,
    /// Particle–wall sliding friction μ_pw of a simulation, where stated [-]
    #[serde(default)]
    pub sliding_friction_wall: Option<f64>,
    /// Rolling friction μ_roll of a simulation, where stated [-]
    #[serde(default)]
    pub rolling_friction: Option<f64>,
    /// Section and figure of the paper
    pub source: String,
    /// Table or text
    pub read_from: ReadFrom,
    /// The sentence it was read from
    pub quote: String,
    /// Anything else a reader should know
    #[serde(default)]
    pub note: Option<String>,
}

impl Observation {
    /// Whether this is an "about" value (it has a tolerance).
    pub fn is_approximate(&self) -> bool {
        self.tolerance.is_some()
    }

    /// Whether it applies at `drop_height` [m] (within 1 µm).
    pub fn applies_at(&self, drop_height: f64) -> bool {
        self.drop_heights
            .iter()
            .any(|h| (h - drop_height).abs() < HEIGHT_MATCH)
    }

    /// The (mean, SD, n) summary for a t-test, where SD and n are stated; a range of repeats
    /// gives its smallest n (the conservative choice).
    pub fn summary(&self) -> Option<Result<Summary, StatsError>> {
        Some(Summary::new(self.mean, self.sd?, self.n?.smallest()))
    }
}

/// Heights closer than this are the same [m].
const HEIGHT_MATCH: f64 = 1e-6;

/// How the angle changes with drop height over a range of heights.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slope {
    /// The piling surface
    pub base: Base,
    /// d(angle)/dH, negative when the angle falls as H rises [° per mm]
    pub degrees_per_mm: f64,
    /// Half-width of the "around" [° per mm]
    pub tolerance: f64,
    /// Why that tolerance
    pub tolerance_note: String,
    /// The upper end of the heights it applies below, given as a range ("below 60–80 mm") [m];
    /// `applies_below_mm` in the file
    #[serde(rename = "applies_below_mm", deserialize_with = "millimetre_pair")]
    pub applies_below: [f64; 2],
    /// How to read that range
    pub applies_note: String,
    /// Section and figure
    pub source: String,
    /// Table or text
    pub read_from: ReadFrom,
    /// The sentence
    pub quote: String,
}

/// One base's angle relative to another's, at the same drop heights.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Difference {
    /// The base whose angle is higher by `mean`
    pub base: Base,
    /// The base it is compared with
    pub relative_to: Base,
    /// Drop heights it applies to [m]
    #[serde(rename = "drop_heights_mm", deserialize_with = "millimetres")]
    pub drop_heights: Vec<f64>,
    /// angle(base) − angle(relative_to) [°]
    pub mean: f64,
    /// Half-width of the "about" [°]
    pub tolerance: f64,
    /// Why that tolerance
    pub tolerance_note: String,
    /// Section and figure
    pub source: String,
    /// Table or text
    pub read_from: ReadFrom,
    /// The sentence
    pub quote: String,
}

/// Heights at which a base could not be measured.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Unmeasured {
    /// The piling surface
    pub base: Base,
    /// Drop heights with no measurement [m]
    #[serde(rename = "drop_heights_mm", deserialize_with = "millimetres")]
    pub drop_heights: Vec<f64>,
    /// Why
    pub reason: String,
    /// Section
    pub source: String,
    /// The sentence
    pub quote: String,
}

/// A bound on the scatter of repeated measurements.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dispersion {
    /// What it bounds ("experiment")
    pub of: String,
    /// Largest coefficient of variation SD/mean at any point [-]
    pub max_coefficient_of_variation: f64,
    /// Section
    pub source: String,
    /// Table or text
    pub read_from: ReadFrom,
    /// The sentence
    pub quote: String,
}

/// A parameter value the paper calibrated.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibratedValue {
    /// Which parameter ("rolling_friction")
    pub parameter: String,
    /// Its calibrated value [-]
    pub value: f64,
    /// The angle it was chosen to match [°]
    pub target: f64,
    /// The base of the calibration runs
    pub base: Base,
    /// Their drop height [m]
    #[serde(rename = "drop_heights_mm", deserialize_with = "millimetres")]
    pub drop_heights: Vec<f64>,
    /// Their particle–wall sliding friction [-]
    pub sliding_friction_wall: f64,
    /// Section and figure
    pub source: String,
    /// Table or text
    pub read_from: ReadFrom,
    /// The sentence
    pub quote: String,
    /// Anything else
    #[serde(default)]
    pub note: Option<String>,
}

/// Which t-test a comparison used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TestName {
    /// Student's pooled-variance t-test
    Student,
    /// Welch's t-test
    Welch,
}

/// The paper's statement of how simulation and experiment compared.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Comparison {
    /// The base
    pub base: Base,
    /// Drop heights compared [m]
    #[serde(rename = "drop_heights_mm", deserialize_with = "millimetres")]
    pub drop_heights: Vec<f64>,
    /// The test
    pub test: TestName,
    /// Its significance level [-]
    pub alpha: f64,
    /// Every p-value was above this [-]
    pub all_p_above: f64,
    /// Largest |simulation − experiment| / experiment, where stated [-]
    #[serde(default)]
    pub max_relative_difference: Option<f64>,
    /// Rolling friction of the simulations [-]
    pub rolling_friction: f64,
    /// Particle–wall sliding friction of the simulations [-]
    pub sliding_friction_wall: f64,
    /// Section and figure
    pub source: String,
    /// Table or text
    pub read_from: ReadFrom,
    /// The sentence
    pub quote: String,
}

/// Everything `data/paper-experiment.toml` holds.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentalData {
    /// Measured angles
    #[serde(default)]
    pub experiment: Vec<Observation>,
    /// Simulated angles
    #[serde(default)]
    pub simulation: Vec<Observation>,
    /// Slopes of angle against drop height
    #[serde(default)]
    pub slope: Vec<Slope>,
    /// One base relative to another
    #[serde(default)]
    pub difference: Vec<Difference>,
    /// Heights not measured
    #[serde(default)]
    pub unmeasured: Vec<Unmeasured>,
    /// Bounds on scatter
    #[serde(default)]
    pub dispersion: Vec<Dispersion>,
    /// Calibrated parameters
    #[serde(default)]
    pub calibration: Vec<CalibratedValue>,
    /// Simulation against experiment
    #[serde(default)]
    pub comparison: Vec<Comparison>,
}

/// Why the data could not be loaded.
#[derive(Debug, Error)]
pub enum DataError {
    /// The file could not be read.
    #[error("reading {path}: {source}")]
    Io {
        /// The file
        path: PathBuf,
        /// The error
        source: std::io::Error,
    },
    /// The file is not valid TOML for this schema (the message has the line and column).
    #[error("{path}: {message}")]
    Parse {
        /// The file
        path: PathBuf,
        /// toml's message, with line, column and the offending key
        message: String,
    },
    /// A value is out of range.
    #[error("{path}: {record}: {message}; {hint}")]
    Invalid {
        /// The file
        path: PathBuf,
        /// Which record, e.g. `experiment[1]`
        record: String,
        /// What is wrong
        message: String,
        /// How to fix it
        hint: &'static str,
    },
}

fn millimetres<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<f64>::deserialize(d)?
        .into_iter()
        .map(|mm| mm * 1e-3)
        .collect())
}

fn millimetre_pair<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let [a, b] = <[f64; 2]>::deserialize(d)?;
    Ok([a * 1e-3, b * 1e-3])
}

impl ExperimentalData {
    /// Loads and checks a data file.
    pub fn load(path: &Path) -> Result<ExperimentalData, DataError> {
        let text = std::fs::read_to_string(path).map_err(|source| DataError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        ExperimentalData::from_toml(&text, path)
    }

    /// Parses and checks the text of a data file; `path` names it in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<ExperimentalData, DataError> {
        let data: ExperimentalData = toml::from_str(text).map_err(|e| DataError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        data.check(path)?;
        Ok(data)
    }

    fn check(&self, path: &Path) -> Result<(), DataError> {
        let invalid = |record: String, message: String, hint: &'static str| DataError::Invalid {
            path: path.to_path_buf(),
            record,
            message,
            hint,
        };
        let heights = |record: &str, hs: &[f64]| -> Result<(), DataError> {
            if hs.is_empty() || hs.iter().any(|h| !(h.is_finite() && *h > 0.0)) {
                return Err(invalid(
                    record.to_string(),
                    format!(
                        "drop_heights_mm must be a non-empty list of positive numbers, not {hs:?} m"
                    ),
                    "give the heights in mm, e.g. drop_heights_mm = [105]",
                ));
            }
            Ok(())
        };
        for (kind, list) in [
            ("experiment", &self.experiment),
            ("simulation", &self.simulation),
        ] {
            for (i, o) in list.iter().enumerate() {
                let record = format!("{kind}[{i}]");
                heights(&record, &o.drop_heights)?;
                if !o.mean.is_finite() {
                    return Err(invalid(
                        record,
                        format!("mean = {}", o.mean),
                        "give a finite angle in degrees",
                    ));
                }
                for (name, value) in [("sd", o.sd), ("tolerance", o.tolerance)] {
                    if let Some(v) = value
                        && !(v.is_finite() && v > 0.0)
                    {
                        return Err(invalid(
                            record,
                            format!("{name} = {v} is not a positive number"),
                            "leave the key out where the paper states none",
                        ));
                    }
                }
                match o.n {
                    Some(Repeats::Exact(0)) => {
                        return Err(invalid(
                            record,
                            "n = 0".into(),
                            "n counts repeats: at least 1",
                        ));
                    }
                    Some(Repeats::Between([lo, hi])) if lo == 0 || lo > hi => {
                        return Err(invalid(
                            record,
                            format!("n = [{lo}, {hi}]"),
                            "a range of repeats is [min, max] with 1 ≤ min ≤ max",
                        ));
                    }
                    _ => {}
                }
                if o.tolerance.is_some() && o.tolerance_note.is_none() {
                    return Err(invalid(
                        record,
                        "an approximate value without tolerance_note".into(),
                        "say why the tolerance is what it is: the paper gives none",
                    ));
                }
            }
        }
        for (i, s) in self.slope.iter().enumerate() {
            let [lo, hi] = s.applies_below;
            if !(s.degrees_per_mm.is_finite() && s.tolerance > 0.0 && lo > 0.0 && lo <= hi) {
                return Err(invalid(
                    format!("slope[{i}]"),
                    "a non-finite slope, a tolerance ≤ 0 or a bad applies_below_mm".into(),
                    "applies_below_mm = [min, max] in mm with 0 < min ≤ max",
                ));
            }
        }
        for (i, d) in self.difference.iter().enumerate() {
            let record = format!("difference[{i}]");
            heights(&record, &d.drop_heights)?;
            if !(d.mean.is_finite() && d.tolerance > 0.0) || d.base == d.relative_to {
                return Err(invalid(
                    record,
                    "a non-finite difference, a tolerance ≤ 0, or a base compared with itself"
                        .into(),
                    "compare two different bases",
                ));
            }
        }
        for (i, u) in self.unmeasured.iter().enumerate() {
            heights(&format!("unmeasured[{i}]"), &u.drop_heights)?;
        }
        for (i, c) in self.calibration.iter().enumerate() {
            heights(&format!("calibration[{i}]"), &c.drop_heights)?;
        }
        for (i, c) in self.comparison.iter().enumerate() {
            heights(&format!("comparison[{i}]"), &c.drop_heights)?;
        }
        Ok(())
    }

    /// The experimental angle stated at `base` and `drop_height` [m], if the paper states one:
    /// a stated mean ± SD before an "about" value.
    pub fn point(&self, base: Base, drop_height: f64) -> Option<&Observation> {
        let mut at = self
            .experiment
            .iter()
            .filter(|o| o.base == base && o.applies_at(drop_height));
        let first = at.clone().find(|o| !o.is_approximate());
        first.or_else(|| at.next())
    }

    /// The simulated angles stated at `base` and `drop_height` [m].
    pub fn simulations_at(
        &self,
        base: Base,
        drop_height: f64,
    ) -> impl Iterator<Item = &Observation> {
        self.simulation
            .iter()
            .filter(move |o| o.base == base && o.applies_at(drop_height))
    }

    /// The slope of the angle against drop height stated for `base`.
    pub fn slope(&self, base: Base) -> Option<&Slope> {
        self.slope.iter().find(|s| s.base == base)
    }

    /// The stated excess of `base`'s angle over `relative_to`'s at `drop_height` [m].
    pub fn difference(
        &self,
        base: Base,
        relative_to: Base,
        drop_height: f64,
    ) -> Option<&Difference> {
        self.difference.iter().find(|d| {
            d.base == base
                && d.relative_to == relative_to
                && d.drop_heights
                    .iter()
                    .any(|h| (h - drop_height).abs() < HEIGHT_MATCH)
        })
    }

    /// Whether the paper says `base` could not be measured at `drop_height` [m].
    pub fn is_unmeasured(&self, base: Base, drop_height: f64) -> bool {
        self.unmeasured.iter().any(|u| {
            u.base == base
                && u.drop_heights
                    .iter()
                    .any(|h| (h - drop_height).abs() < HEIGHT_MATCH)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> ExperimentalData {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/paper-experiment.toml");
        ExperimentalData::load(&path).unwrap()
    }

    #[test]
    fn loads_the_paper_and_returns_only_what_it_states() {
        let data = paper();
        // §3.2: 24.1° ± 0.7°, n = 6 (§2.2), read from the text.
        let p = data.point(Base::Metal, 0.105).unwrap();
        assert_eq!(
            (p.mean, p.sd, p.n),
            (24.1, Some(0.7), Some(Repeats::Exact(6)))
        );
        assert_eq!(p.read_from, ReadFrom::Text);
        assert!(!p.is_approximate());
        assert!(p.source.contains("§3.2"));
        let s = p.summary().unwrap().unwrap();
        assert_eq!((s.mean, s.sd, s.n), (24.1, 0.7, 6));
        // "about 23° for heights of over 120 mm".
        let about = data.point(Base::Metal, 0.150).unwrap();
        assert!(about.is_approximate());
        assert_eq!(
            (about.mean, about.tolerance, about.sd),
            (23.0, Some(1.0), None)
        );
        assert!(about.summary().is_none());
        assert!(data.point(Base::Metal, 0.135).is_some());
        // Not stated: the other heights and every pellet-base value.
        for h in [0.060, 0.075, 0.090, 0.120] {
            assert!(data.point(Base::Metal, h).is_none(), "metal {h}");
        }
        for h in [0.060, 0.075, 0.090, 0.105, 0.120, 0.135, 0.150] {
            assert!(data.point(Base::Pellet, h).is_none(), "pellet {h}");
        }
        assert!(data.is_unmeasured(Base::Pellet, 0.075));
        assert!(!data.is_unmeasured(Base::Pellet, 0.105));
        let d = data.difference(Base::Pellet, Base::Metal, 0.120).unwrap();
        assert_eq!((d.mean, d.tolerance), (10.0, 2.0));
        assert!(data.difference(Base::Pellet, Base::Metal, 0.090).is_none());
        let slope = data.slope(Base::Metal).unwrap();
        assert_eq!(slope.degrees_per_mm, -0.13);
        assert!((slope.applies_below[0] - 0.060).abs() < 1e-12);
        assert!(data.slope(Base::Pellet).is_none());
        assert_eq!(data.dispersion[0].max_coefficient_of_variation, 0.03);
    }

    #[test]
    fn simulations_and_the_calibration() {
        let data = paper();
        let sims: Vec<&Observation> = data.simulations_at(Base::Metal, 0.105).collect();
        assert_eq!(sims.len(), 3);
        let at = |mu: f64| {
            sims.iter()
                .find(|o| o.rolling_friction == Some(mu))
                .map(|o| o.mean)
        };
        assert_eq!(at(0.0), Some(20.1));
        assert_eq!(at(0.05), Some(29.9));
        let stated = sims.iter().find(|o| o.sd.is_some()).unwrap();
        assert_eq!((stated.mean, stated.sd), (23.7, Some(0.9)));
        assert_eq!(stated.n, Some(Repeats::Between([5, 10])));
        assert_eq!(stated.summary().unwrap().unwrap().n, 5);
        assert_eq!(stated.sliding_friction_wall, Some(0.2));
        assert!(data.simulations_at(Base::Pellet, 0.105).next().is_none());
        let c = &data.calibration[0];
        assert_eq!(
            (c.parameter.as_str(), c.value, c.target),
            ("rolling_friction", 0.02, 23.7)
        );
        assert_eq!(data.comparison.len(), 2);
        assert_eq!(data.comparison[1].max_relative_difference, Some(0.10));
        assert!(data.comparison.iter().all(|c| c.test == TestName::Student));
    }

    #[test]
    fn refuses_bad_files() {
        let path = Path::new("bad.toml");
        let typo = "[[experiment]]\nbase = \"metal\"\ndrop_heights_mm = [105]\nmean = 24.1\n\
                    sdd = 0.7\nsource = \"x\"\nread_from = \"text\"\nquote = \"q\"\n";
        let e = ExperimentalData::from_toml(typo, path).unwrap_err();
        assert!(
            matches!(&e, DataError::Parse { message, .. } if message.contains("sdd")),
            "{e}"
        );
        let negative = typo.replace("sdd = 0.7", "sd = -0.7");
        let e = ExperimentalData::from_toml(&negative, path).unwrap_err();
        assert!(
            matches!(&e, DataError::Invalid { record, .. } if record == "experiment[0]"),
            "{e}"
        );
        let no_heights = typo.replace("sdd = 0.7\n", "").replace("[105]", "[]");
        assert!(matches!(
            ExperimentalData::from_toml(&no_heights, path),
            Err(DataError::Invalid { .. })
        ));
        let bad_source = typo
            .replace("sdd = 0.7\n", "")
            .replace("\"text\"", "\"figure\"");
        assert!(matches!(
            ExperimentalData::from_toml(&bad_source, path),
            Err(DataError::Parse { .. })
        ));
        let about = typo.replace("sdd = 0.7", "tolerance = 1.0");
        assert!(matches!(
            ExperimentalData::from_toml(&about, path),
            Err(DataError::Invalid { .. })
        ));
        let ok = typo.replace("sdd = 0.7\n", "");
        assert_eq!(
            ExperimentalData::from_toml(&ok, path)
                .unwrap()
                .experiment
                .len(),
            1
        );
        assert!(matches!(
            ExperimentalData::load(Path::new("/nonexistent/x.toml")),
            Err(DataError::Io { .. })
        ));
    }
}
