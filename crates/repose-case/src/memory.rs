//! The memory a case needs against the memory the machine has: a case whose estimate exceeds
//! what is available is refused before anything is allocated for it, naming the key that asks
//! for the most and the estimate.
//!
//! The estimate is that of the time loop ([`repose_dem::stepper::estimated_memory_bytes`]) for
//! the particles at the start plus every body the factories can insert within the duration
//! ([`repose_dem::factory::Factory::insertable_by`]): a `count` of 10⁹ at 1000 per second over
//! 20 ms asks for 21 bodies, not 10⁹.
//!
//! The memory available is, on Linux, the smallest of `MemAvailable` in `/proc/meminfo` (what
//! can be allocated without swapping, page cache included), the address-space limit of the
//! process (`ulimit -v`, from `/proc/self/limits`) and the free part of the control group's
//! limit (`memory.max` − `memory.current`, cgroup v2, as under a batch scheduler). Where none of
//! these can be read the machine is not asked: the case is refused only beyond
//! [`FALLBACK_LIMIT_BYTES`].

use std::path::Path;

use repose_dem::factory::Factory;
use repose_dem::world::World;

use crate::build::NewFactory;
use crate::document::{index, join};
use crate::errors::ErrorKind;
use crate::problems::{Problems, num};
use crate::schema::ParticleFileSpec;

/// The limit where the memory available cannot be read (not Linux): 1 TiB, more than a
/// workstation has, so that only an absurd case is refused there [bytes].
pub const FALLBACK_LIMIT_BYTES: u64 = 1 << 40;

/// The memory a case needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Bytes of the time loop with every body the factories can insert [bytes].
    pub bytes: u64,
    /// Component spheres at the start.
    pub spheres_at_start: usize,
    /// Component spheres the factories can add within the duration (at the mean spheres per body
    /// of their mixes).
    pub spheres_inserted: f64,
}

/// What the machine has, and where that was read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Available {
    /// Bytes that can be allocated [bytes].
    pub bytes: u64,
    /// Where the number comes from, for messages.
    pub source: &'static str,
}

/// The memory available to this process; `None` where it cannot be read.
pub fn available() -> Option<Available> {
    let mut best: Option<Available> = None;
    let mut consider = |bytes: Option<u64>, source: &'static str| {
        if let Some(bytes) = bytes
            && best.is_none_or(|b| bytes < b.bytes)
        {
            best = Some(Available { bytes, source });
        }
    };
    consider(
        read("/proc/meminfo").and_then(|t| mem_available(&t)),
        "MemAvailable in /proc/meminfo",
    );
    consider(
        read("/proc/self/limits").and_then(|t| address_space_limit(&t)),
        "the address-space limit of the process (ulimit -v)",
    );
    let cgroup_free = (|| {
        let dir = cgroup_dir()?;
        let max = read(dir.join("memory.max"))?.trim().parse::<u64>().ok()?;
        let current = read(dir.join("memory.current"))?
            .trim()
            .parse::<u64>()
            .ok()?;
        Some(max.saturating_sub(current))
    })();
    consider(
        cgroup_free,
        "the free part of the control group's memory.max",
    );
    best
}

fn read(path: impl AsRef<Path>) -> Option<String> {
    std::fs::read_to_string(path).ok()
}

/// `MemAvailable:  123456 kB` [bytes].
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut words = line.split_whitespace().skip(1);
    let value: u64 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") => value.checked_mul(1024),
        None => Some(value),
        Some(_) => None,
    }
}

/// `Max address space   unlimited   unlimited   bytes`: the soft limit [bytes].
fn address_space_limit(limits: &str) -> Option<u64> {
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    line["Max address space".len()..]
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// The cgroup v2 folder of this process (`0::/path` in `/proc/self/cgroup`).
fn cgroup_dir() -> Option<std::path::PathBuf> {
    let text = read("/proc/self/cgroup")?;
    let path = text.lines().find_map(|l| l.strip_prefix("0::"))?;
    Some(Path::new("/sys/fs/cgroup").join(path.trim_start_matches('/')))
}

/// Mean component spheres per body of a factory's mix, by number fraction.
fn mean_spheres(world: &World, factory: &Factory) -> f64 {
    let spec = factory.spec();
    let total: f64 = spec.shapes.iter().map(|c| c.fraction).sum();
    let spheres: f64 = spec
        .shapes
        .iter()
        .map(|c| {
            let n = world
                .shapes
                .get(c.shape.0 as usize)
                .map_or(1, |s| s.spheres.len());
            c.fraction * n as f64
        })
        .sum();
    if total > 0.0 { spheres / total } else { 1.0 }
}

/// The memory of the world's particles plus those the factories can insert
/// (`insertable[k]` bodies of factory `k`).
pub(crate) fn estimate(world: &World, factories: &[NewFactory], insertable: &[usize]) -> Estimate {
    let mut bodies = world.bodies.len() as f64;
    let mut spheres = world.spheres.len() as f64;
    let mut inserted = 0.0;
    for (m, &n) in factories.iter().zip(insertable) {
        bodies += n as f64;
        inserted += n as f64 * mean_spheres(world, &m.factory);
    }
    spheres += inserted;
    // In floating point: a product of 10⁹ bodies and their bytes overflows nothing here, and
    // the engine's estimate is linear in both counts.
    let per = |s: usize, b: usize| repose_dem::stepper::estimated_memory_bytes(s, b) as f64;
    let per_sphere = per(1_000, 0) / 1_000.0;
    let per_body = per(0, 1_000) / 1_000.0;
    let bytes = spheres * per_sphere + bodies * per_body;
    Estimate {
        bytes: if bytes >= u64::MAX as f64 {
            u64::MAX
        } else {
            bytes as u64
        },
        spheres_at_start: world.spheres.len(),
        spheres_inserted: inserted,
    }
}

/// Megabytes, as `check` prints them.
pub fn megabytes(bytes: u64) -> String {
    format!("{} MB", num(bytes as f64 / 1e6))
}

/// Refuses the case when its estimate exceeds the memory available, at the key that asks for the
/// most: the factory that inserts the most spheres, else the particle files, else the particles.
pub(crate) fn check(
    memory: &Estimate,
    factories: &[NewFactory],
    insertable: &[usize],
    duration: f64,
    particle_files: &[(usize, ParticleFileSpec)],
    out: &mut Problems<'_, '_>,
) {
    let (limit, source) = match available() {
        Some(a) => (a.bytes, a.source),
        None => (
            FALLBACK_LIMIT_BYTES,
            "the limit where the memory available cannot be read",
        ),
    };
    if memory.bytes <= limit {
        return;
    }
    let largest = factories.iter().zip(insertable).max_by_key(|(_, n)| **n);
    let needs = format!(
        "the run needs an estimated {} of memory, more than the {} available ({source})",
        megabytes(memory.bytes),
        megabytes(limit)
    );
    let (key, message, hint) = match largest {
        Some((m, &n)) if memory.spheres_inserted >= memory.spheres_at_start as f64 => (
            join(&m.key, "count"),
            format!(
                "{needs}: factory `{}` can insert {n} of its {} particles within the \
                     duration of {} s",
                m.name,
                m.factory.spec().count,
                num(duration)
            ),
            "lower count (or the rate, or the duration), or run on a machine with more memory"
                .to_string(),
        ),
        _ if !particle_files.is_empty() => (
            join(&index("particle_files", particle_files[0].0), "file"),
            format!("{needs}: {} spheres at the start", memory.spheres_at_start),
            "read fewer particles, or run on a machine with more memory".to_string(),
        ),
        _ => (
            "particles".to_string(),
            format!("{needs}: {} spheres at the start", memory.spheres_at_start),
            "give fewer particles, or run on a machine with more memory".to_string(),
        ),
    };
    out.error(ErrorKind::OutOfRange, key, message, Some(hint));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_machine_files_read() {
        let meminfo = "MemTotal:       24000000 kB\nMemFree:  1 kB\nMemAvailable:   23000000 kB\n";
        assert_eq!(mem_available(meminfo), Some(23_000_000 * 1024));
        assert_eq!(mem_available("MemTotal: 1 kB\n"), None);
        let limits = "Limit                     Soft Limit           Hard Limit           Units     \n\
                      Max address space         unlimited            unlimited            bytes     \n";
        assert_eq!(address_space_limit(limits), None);
        let limits =
            "Max address space         4294967296           unlimited            bytes     \n";
        assert_eq!(address_space_limit(limits), Some(4 << 30));
        if cfg!(target_os = "linux") {
            let a = available().expect("Linux has /proc/meminfo");
            assert!(a.bytes > 0, "{a:?}");
        }
    }
}
