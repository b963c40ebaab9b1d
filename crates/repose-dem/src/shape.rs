//! Shape templates: rigid sets of spheres in a body frame whose origin is the centre of mass and
//! whose axes are the principal axes of inertia. Defined once, referenced by id.

use glam::{DQuat, DVec3};

use crate::body::{MassError, MassProperties, union_of_spheres};

/// A rigid shape made of one or more spheres.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// Name as given in the case file.
    pub name: String,
    /// Component spheres (centre in the principal body frame [m], radius [m]).
    pub spheres: Vec<(DVec3, f64)>,
    /// Volume used for the mass [m³].
    pub volume: f64,
    /// Principal moments of inertia per unit density [m⁵].
    pub inertia_per_density: DVec3,
    /// Rotation from the principal body frame to the frame the user gave the spheres in.
    pub user_frame: DQuat,
    /// Centre of mass in the user's frame [m].
    pub user_centre: DVec3,
}

impl Shape {
    /// A single sphere of `radius` [m].
    pub fn sphere(name: impl Into<String>, radius: f64) -> Self {
        let volume = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        let i = 0.4 * volume * radius * radius;
        Self {
            name: name.into(),
            spheres: vec![(DVec3::ZERO, radius)],
            volume,
            inertia_per_density: DVec3::splat(i),
            user_frame: DQuat::IDENTITY,
            user_centre: DVec3::ZERO,
        }
    }

    /// A shape from spheres given in a user frame and the mass properties of the body:
    /// `centre` of mass and principal frame (`principal_to_user`, `moments` per unit density).
    pub fn from_mass_properties(
        name: impl Into<String>,
        user_spheres: &[(DVec3, f64)],
        volume: f64,
        centre: DVec3,
        principal_to_user: DQuat,
        moments: DVec3,
    ) -> Self {
        let to_body = principal_to_user.inverse();
        Self {
            name: name.into(),
            spheres: user_spheres
                .iter()
                .map(|&(c, r)| (to_body * (c - centre), r))
                .collect(),
            volume,
            inertia_per_density: moments,
            user_frame: principal_to_user,
            user_centre: centre,
        }
    }

    /// A rigid clump of `spheres` (centre [m], radius [m] in any frame) whose mass properties are
    /// those of the union of the spheres, overlaps counted once.
    pub fn from_spheres(
        name: impl Into<String>,
        spheres: &[(DVec3, f64)],
    ) -> Result<Self, MassError> {
        let props = union_of_spheres(spheres)?;
        Ok(Self::with_mass_properties(name, spheres, &props))
    }

    /// A rigid clump of `spheres` (contact geometry) with the mass properties of another body
    /// `props` given in the same frame (e.g. the solid cylinder of a real pellet).
    pub fn with_mass_properties(
        name: impl Into<String>,
        spheres: &[(DVec3, f64)],
        props: &MassProperties,
    ) -> Self {
        let frame = props.principal_frame();
        Self::from_mass_properties(
            name,
            spheres,
            props.volume,
            props.centre,
            frame.rotation,
            frame.moments,
        )
    }

    /// Smallest component radius [m].
    pub fn min_radius(&self) -> f64 {
        self.spheres
            .iter()
            .map(|s| s.1)
            .fold(f64::INFINITY, f64::min)
    }

    /// Largest distance of a sphere surface from the centre of mass [m].
    pub fn bounding_radius(&self) -> f64 {
        self.spheres
            .iter()
            .map(|(c, r)| c.length() + r)
            .fold(0.0, f64::max)
    }
}
