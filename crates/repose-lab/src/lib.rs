//! repose-lab: experiments and measurements on top of the engine.
//!
//! - [`pile`]: the spheres of a pile in the frame of the plate it rests on.
//! - [`angle`]: the angle of repose by three methods (height and base, the paper's; surface fit;
//!   silhouette), reported side by side.
//! - [`picture`]: a side view of a pile with its measurement, as SVG and PNG.
//! - [`synthetic`]: cones and flat-topped cones of spheres of known angle, to test against.
//! - [`fit`]: least-squares lines and sample statistics.
//!
//! Lengths are in metres and angles in degrees throughout the public API; pictures label their
//! axes in millimetres.

pub mod angle;
pub mod fit;
pub mod funnel;
pub mod picture;
pub mod pile;
pub mod synthetic;

pub use angle::{AngleError, AngleOfRepose, PileMeasurement};
pub use pile::{Pile, PileError, PileSphere, PlateBase};
