//! repose-case: case files for repose.

pub mod errors;
pub mod schema;
pub mod stl;
pub mod units;

mod document;
