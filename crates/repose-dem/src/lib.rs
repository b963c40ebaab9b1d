//! The repose DEM engine.

pub mod walls;
