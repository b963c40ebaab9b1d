//! The `repose` application: running case files and writing what users read (VTK series for
//! ParaView, `states.csv`, `summary.json`, geometry exports), and studies of many runs (sweeps and
//! calibrations, [`study`]). The `repose` binary is a thin command line over this library.

/// The version and the build: `0.1.0 (git 0c55643ab)`, with `, modified` when the source
/// (`crates/`, the Cargo files, `.cargo/`) differed from that commit (build.rs). Written into
/// every `summary.json` and study report.
pub const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("REPOSE_BUILD"), ")");

/// The cores this process may use: the default thread count of a run and the default number of
/// study runs at once.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Worker threads allowed per core: `--threads` above this many times [`cores`] is capped, with
/// a warning. More threads than cores only share them (the results are the same for any count),
/// and 10 000 threads cost their stacks and start-up for nothing.
pub const THREADS_PER_CORE: usize = 4;

/// The thread count for `asked`: at most [`THREADS_PER_CORE`] × [`cores`]; and whether it was
/// capped.
pub fn capped_threads(asked: usize) -> (usize, bool) {
    let cap = THREADS_PER_CORE.saturating_mul(cores()).max(1);
    if asked > cap {
        (cap, true)
    } else {
        (asked, false)
    }
}

// First: its `eprintln!` stands in for the standard one in the modules below.
#[macro_use]
pub mod console;

pub mod check;
pub mod checkpoint;
pub mod facts;
pub mod frames;
pub mod lock;
pub mod measurements;
pub mod output;
pub mod run;
pub mod stepping;
pub mod study;
pub mod summary;
