//! repose-dem: a Hertz–Mindlin discrete element engine for spheres and rigid multisphere bodies.
//!
//! The world is plain data ([`world::World`]); a [`stepper::Simulation`] advances it through
//! named stages; [`factory`] inserts particles into a [`region`] and [`sink`] deletes them.
//! Contact laws compose from small sub-models ([`contact`]); walls are analytic
//! primitives or triangle meshes ([`walls`]). No files, no configuration formats: the case crate
//! builds worlds from case files.

pub mod body;
pub mod contact;
pub mod factory;
pub mod health;
pub mod ids;
pub mod integrate;
pub mod material;
pub mod neighbors;
pub mod region;
pub mod resting;
pub mod shape;
pub mod sink;
pub mod spatial_order;
pub mod state;
pub mod stepper;
pub mod timestep;
pub mod walls;
pub mod world;

pub use glam;
