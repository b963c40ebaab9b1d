//! The problems a case file has, collected as they are found (every section and experiment adds
//! its own), the checks of one value against its range, and the number formats of the messages.
//!
//! A leaf: it reads nothing of the case but the document the problems point into.

use crate::document::Document;
use crate::errors::{CaseError, ErrorKind};

/// Problems and warnings found so far.
pub(crate) struct Problems<'d, 'a> {
    /// The case file the problems point into (for their lines).
    pub doc: &'d Document<'a>,
    /// The problems that refuse the case.
    pub errors: Vec<CaseError>,
    /// The warnings, which do not.
    pub warnings: Vec<CaseError>,
}

impl<'d, 'a> Problems<'d, 'a> {
    /// No problems yet, in `doc`.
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

    /// Refuses `value` at `key` unless it is finite and > 0: "it must be > 0 (`unit`)", or
    /// "> 0" where `unit` is empty.
    pub(crate) fn positive(
        &mut self,
        key: impl Into<String>,
        value: f64,
        unit: &str,
        hint: Option<&str>,
    ) {
        if !positive(value) {
            self.range(false, key.into(), value, &bound("> 0", unit), hint);
        }
    }

    /// Refuses `value` at `key` unless it is finite and >= 0: "it must be >= 0 (`unit`)", or
    /// ">= 0" where `unit` is empty.
    pub(crate) fn non_negative(
        &mut self,
        key: impl Into<String>,
        value: f64,
        unit: &str,
        hint: Option<&str>,
    ) {
        if !non_negative(value) {
            self.range(false, key.into(), value, &bound(">= 0", unit), hint);
        }
    }

    /// Refuses `value` at `key` unless it is in (0, 1].
    pub(crate) fn fraction(&mut self, key: impl Into<String>, value: f64, hint: Option<&str>) {
        if !fraction(value) {
            self.range(false, key.into(), value, "in (0, 1]", hint);
        }
    }

    /// Refuses a direction that is zero or not finite.
    pub(crate) fn direction(&mut self, v: [f64; 3], key: String) {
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

/// A bound with its unit in brackets, or bare where `unit` is empty.
fn bound(op: &str, unit: &str) -> String {
    if unit.is_empty() {
        op.to_string()
    } else {
        format!("{op} ({unit})")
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

/// Whether `x` is finite and > 0.
pub(crate) fn positive(x: f64) -> bool {
    x > 0.0 && x.is_finite()
}

/// Whether `x` is finite and >= 0.
pub(crate) fn non_negative(x: f64) -> bool {
    x >= 0.0 && x.is_finite()
}

/// Whether `x` is in (0, 1].
fn fraction(x: f64) -> bool {
    x > 0.0 && x <= 1.0
}

#[cfg(test)]
mod tests {
    use super::{bound, exact, num};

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

    #[test]
    fn a_bound_carries_its_unit_in_brackets() {
        assert_eq!(bound("> 0", "s"), "> 0 (s)");
        assert_eq!(bound(">= 0", ""), ">= 0");
    }
}
