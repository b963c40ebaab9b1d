//! Typed indices. Stores are plain vectors; these newtypes keep a sphere index from being used as a
//! body index by mistake at API boundaries. Inside hot loops the raw `u32` is used.

/// Index of a component sphere in the sphere store.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct SphereId(pub u32);

/// Index of a rigid body (a particle: one sphere or a multisphere clump) in the body store.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct BodyId(pub u32);

/// Index of a material in the material table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct MaterialId(pub u16);

/// Index of a shape template.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ShapeId(pub u32);

/// Index of a wall.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct WallId(pub u16);
