//! repose-case: case files for repose.

pub mod errors;
pub mod schema;
pub mod units;

mod document;
