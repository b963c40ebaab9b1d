//! The checks experiments share: the fill of a container, the rest criterion, the run's
//! duration against the phases' time limits.

use crate::document::join;
use crate::errors::ErrorKind;
use crate::mix::check_mix;
use crate::problems::{Problems, exact, num, positive};
use crate::read::Partial;
use crate::schema::{MixSpec, RestSpec};

/// Checks what `[experiment.hopper_discharge]` and `[experiment.bulk_density]` share: the count
/// and rate of the fill, its mix, the wall material, the rest criterion.
#[allow(clippy::too_many_arguments)]
pub(crate) fn check_fill(
    key: &str,
    count: u64,
    rate: f64,
    mix: &[MixSpec],
    wall_material: &str,
    rest: &RestSpec,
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
    out.positive(k("rate"), rate, "particles per second", None);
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
pub(crate) fn check_rest(key: &str, rest: &RestSpec, out: &mut Problems<'_, '_>) {
    let rk = join(key, "rest");
    for (name, v, unit) in [
        (
            "kinetic_energy_per_mass",
            rest.kinetic_energy_per_mass.si(),
            "J/kg",
        ),
        ("max_speed", rest.max_speed.si(), "m/s"),
        ("check_every", rest.check_every.si(), "s"),
    ] {
        out.positive(join(&rk, name), v, unit, None);
    }
}

/// Warns when the run's duration is shorter than an experiment's phases may take (`total`, the
/// sum of their time limits; none when a limit is not finite, which its own check refuses).
pub(crate) fn check_duration(
    key: &str,
    total: f64,
    what: &str,
    p: &Partial,
    out: &mut Problems<'_, '_>,
) {
    if let Some(s) = &p.simulation
        && positive(s.duration.si())
        && total.is_finite()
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
