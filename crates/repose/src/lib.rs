//! The `repose` application: running case files and writing what users read (VTK series for
//! ParaView, `states.csv`, `summary.json`, geometry exports), and studies of many runs (sweeps and
//! calibrations, [`study`]). The `repose` binary is a thin command line over this library.

pub mod check;
pub mod experiment;
pub mod frames;
pub mod output;
pub mod run;
pub mod study;
pub mod summary;
