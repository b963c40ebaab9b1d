//! Rigid bodies: mass properties of multisphere clumps and the pellet chains built from them.
//!
//! * [`mass_properties`]: volume, centre and inertia tensor of a union of (overlapping) spheres,
//!   the principal frame of an inertia tensor, and the solid cylinder used as the alternative
//!   "mass and inertia of the real pellet";
//! * [`pellet`]: chains of equal overlapping spheres along a line, sized by length or volume, and
//!   the six pellet classes of the wood-pellet paper.

pub mod mass_properties;
pub mod pellet;

pub use mass_properties::{
    MassError, MassProperties, PrincipalFrame, principal_frame, solid_cylinder, union_of_spheres,
};
pub use pellet::{
    MassModel, PAPER_PELLET_DIAMETER, PAPER_SPHERE_DIAMETER, PaperClass, PelletChain, PelletError,
    paper_classes,
};
