//! Numbers and values as the studies write them for people (reports, progress lines, dry runs)
//! and as JSON: one copy of each formatter. A leaf: it uses no other study module.

use repose_lab::bayes::Uncertainty;

/// A number to four significant digits, in e-notation when very small or large: `24.10`,
/// `0.01837`, `1.733e-6`.
pub fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

/// [`sig`] of a value, or `none` where there is none.
pub fn sig_or(v: Option<f64>, none: &str) -> String {
    v.map_or_else(|| none.to_string(), sig)
}

/// An interval to four significant digits: `[0.01550, 0.01970]`.
pub fn interval(lower: f64, upper: f64) -> String {
    format!("[{}, {}]", sig(lower), sig(upper))
}

/// A sample's mean and SD to four significant digits with its size: `24.10 ± 0.7000 (n = 6)`.
pub fn mean_sd(mean: f64, sd: f64, n: usize) -> String {
    format!("{} ± {} (n = {n})", sig(mean), sig(sd))
}

/// A Bayesian target's measured value: a measured mean ([`mean_sd`]) or `about mean ± tolerance`.
pub fn measured(mean: f64, uncertainty: &Uncertainty) -> String {
    match *uncertainty {
        Uncertainty::Measured { sd, n } => mean_sd(mean, sd, n),
        Uncertainty::Tolerance(tol) => format!("about {} ± {}", sig(mean), sig(tol)),
    }
}

/// A TOML value as JSON.
pub fn toml_to_json(v: &toml::Value) -> serde_json::Value {
    match v {
        toml::Value::String(s) => serde_json::json!(s),
        toml::Value::Integer(i) => serde_json::json!(i),
        toml::Value::Float(f) => serde_json::json!(f),
        toml::Value::Boolean(b) => serde_json::json!(b),
        toml::Value::Datetime(d) => serde_json::json!(d.to_string()),
        toml::Value::Array(a) => serde_json::Value::Array(a.iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => serde_json::Value::Object(
            t.iter()
                .map(|(k, v)| (k.clone(), toml_to_json(v)))
                .collect(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_have_four_significant_digits() {
        assert_eq!(sig(24.1), "24.10");
        assert_eq!(sig(0.018367), "0.01837");
        assert_eq!(sig(1.733045e-6), "1.733e-6");
        assert_eq!(sig(-0.5), "-0.5000");
        assert_eq!(sig(0.0), "0");
    }

    #[test]
    fn intervals_samples_and_targets_read_as_before() {
        assert_eq!(sig_or(None, "–"), "–");
        assert_eq!(sig_or(Some(0.5), "–"), "0.5000");
        assert_eq!(interval(0.3, 0.9), "[0.3000, 0.9000]");
        assert_eq!(mean_sd(24.1, 0.7, 6), "24.10 ± 0.7000 (n = 6)");
        let m = Uncertainty::Measured { sd: 0.7, n: 6 };
        assert_eq!(measured(24.1, &m), "24.10 ± 0.7000 (n = 6)");
        let t = Uncertainty::Tolerance(5e-4);
        assert_eq!(measured(0.019482, &t), "about 0.01948 ± 5.000e-4");
    }

    #[test]
    fn toml_values_become_json() {
        let v: toml::Value = toml::from_str("a = [1, 2.5, \"x\", true]").unwrap();
        assert_eq!(
            toml_to_json(&v),
            serde_json::json!({ "a": [1, 2.5, "x", true] })
        );
    }
}
