//! The check of a mix of shapes, which factories and every experiment that inserts particles
//! share (the references to its shapes and materials are checked with the other references).

use crate::document::{index, join};
use crate::errors::ErrorKind;
use crate::problems::{Problems, num};
use crate::schema::MixSpec;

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
                out.positive(join(&at, "fraction"), f, "", Some("the fractions are shares by number, normalised over the mix; leave out a shape that is not wanted"));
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
