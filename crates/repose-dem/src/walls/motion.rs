//! Wall kinematics: a prescribed translation and an optional prescribed rotation about an axis,
//! and the one map between the world and a wall's own frame.
//!
//! A wall's geometry is given in its own frame, which coincides with the world at t = 0. At time t
//! the wall has moved by its displacement `d(t)` (the integral of its translation velocity `v`) and
//! turned by the angle `θ(t)` (the integral of its angular speed `Ω`) about the axis through the
//! point `c` (in the wall's own frame, so the axis travels with the translation) along the unit
//! direction `a`. A point `p` of the wall's frame is then, in the world,
//!
//! `x = d + c + R(a, θ)(p − c)`,
//!
//! and the wall's velocity at a world point x is that of the rigid motion:
//!
//! `v_wall(x) = v + Ω a × (x − d − c)`.
//!
//! [`WallFrame`] is the only place that applies these maps: every wall contact (plane, disk,
//! cylinder, cone and mesh alike), the neighbour search, the health check, the factories' wall
//! check and the output of the walls go through it. A wall that only translates skips the rotation
//! entirely, so its arithmetic is that of `x − d` and `x + d`, bit for bit.

use glam::{DQuat, DVec3};

use super::validate::{finite_point, unit_direction};
use super::{GeometryError, WallGeometry};

/// A prescribed rotation of a wall about a fixed axis (fixed in the wall's translating frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallRotation {
    /// A point of the axis, in the wall's own frame (the world at t = 0) [m].
    centre: DVec3,
    /// Unit direction of the axis; the rotation is right-handed about it [-].
    axis: DVec3,
    /// Angular speed about the axis, positive counter-clockwise seen from the tip of the axis
    /// [rad/s].
    angular_speed: f64,
    /// An upper bound on the distance from the axis of any point of the wall's surface, used to
    /// bound how far the surface moves when it turns; 0 when the surface is a surface of
    /// revolution about this very axis (a drum's shell or end plate), which turning leaves in
    /// place [m].
    sweep_radius: f64,
}

impl WallRotation {
    /// A rotation of `geometry` at `angular_speed` [rad/s] about the axis through `centre` [m]
    /// along `axis` (any non-zero length).
    ///
    /// # Errors
    /// A centre or speed that is not finite, or a zero axis.
    pub fn new(
        geometry: &WallGeometry,
        centre: DVec3,
        axis: DVec3,
        angular_speed: f64,
    ) -> Result<Self, GeometryError> {
        let centre = finite_point(centre, "rotation centre")?;
        let axis = unit_direction(axis, "rotation axis")?;
        if !angular_speed.is_finite() {
            return Err(GeometryError::NotFinite {
                what: "rotation speed",
            });
        }
        Ok(Self {
            centre,
            axis,
            angular_speed,
            sweep_radius: sweep_radius(geometry, centre, axis),
        })
    }

    /// A point of the axis, in the wall's own frame [m].
    pub fn centre(&self) -> DVec3 {
        self.centre
    }

    /// Unit direction of the axis [-].
    pub fn axis(&self) -> DVec3 {
        self.axis
    }

    /// Angular speed about the axis [rad/s].
    pub fn angular_speed(&self) -> f64 {
        self.angular_speed
    }

    /// Angular velocity vector `Ω a` [rad/s].
    pub fn angular_velocity(&self) -> DVec3 {
        self.axis * self.angular_speed
    }

    /// Upper bound on the distance of the surface from the axis; 0 for a surface of revolution
    /// about the axis itself [m].
    pub fn sweep_radius(&self) -> f64 {
        self.sweep_radius
    }

    /// The largest distance a point of the surface moves when the wall turns by `angle` [rad]
    /// about this axis (the arc bounds the chord) [m].
    pub fn sweep(&self, angle: f64) -> f64 {
        if self.sweep_radius == 0.0 || angle == 0.0 {
            0.0
        } else {
            self.sweep_radius * angle.abs()
        }
    }
}

/// Distance of `p` from the line through `c` along unit `a` [m].
fn distance_from_axis(p: DVec3, c: DVec3, a: DVec3) -> f64 {
    let d = p - c;
    (d - a * d.dot(a)).length()
}

/// Relative tolerance below which a primitive counts as a surface of revolution about the axis.
const SYMMETRY_TOLERANCE: f64 = 1e-12;

/// An upper bound on the distance from the axis (through `c` along unit `a`) of any point of the
/// surface; 0 when the surface is one of revolution about that axis. A point at distance `ρ_k`
/// from its own circle's centre `k` lies within `dist(k, axis) + ρ_k` of the axis; the distance
/// from a line is convex, so over a straight generator the bound is largest at its ends, and over
/// a mesh the distance is largest at a vertex. An infinite plane has no bound.
fn sweep_radius(geometry: &WallGeometry, c: DVec3, a: DVec3) -> f64 {
    // Whether the primitive's axis `g` through `base` is the rotation axis.
    let coaxial = |base: DVec3, g: DVec3, size: f64| {
        let scale = size + (base - c).length() + c.length();
        a.cross(g).length() <= SYMMETRY_TOLERANCE
            && distance_from_axis(base, c, a) <= SYMMETRY_TOLERANCE * scale
    };
    match geometry {
        WallGeometry::Plane(_) => f64::INFINITY,
        WallGeometry::Disk(g) => {
            if coaxial(g.centre(), g.normal(), g.radius()) {
                0.0
            } else {
                distance_from_axis(g.centre(), c, a) + g.radius()
            }
        }
        WallGeometry::Cylinder(g) => {
            let top = g.base_centre() + g.axis() * g.length();
            if coaxial(g.base_centre(), g.axis(), g.radius() + g.length()) {
                0.0
            } else {
                distance_from_axis(g.base_centre(), c, a).max(distance_from_axis(top, c, a))
                    + g.radius()
            }
        }
        WallGeometry::Cone(g) => {
            let top = g.base_centre() + g.axis() * g.length();
            let size = g.radius_bottom().max(g.radius_top()) + g.length();
            if coaxial(g.base_centre(), g.axis(), size) {
                0.0
            } else {
                (distance_from_axis(g.base_centre(), c, a) + g.radius_bottom())
                    .max(distance_from_axis(top, c, a) + g.radius_top())
            }
        }
        WallGeometry::Mesh(m) => m
            .vertices()
            .iter()
            .map(|&v| distance_from_axis(v, c, a))
            .fold(0.0, f64::max),
    }
}

/// Where a wall is at one instant: the map between the world and the wall's own frame (where its
/// geometry is given), and the wall's velocity field. Built by [`super::super::world::Wall::frame`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallFrame {
    /// Displacement of the wall's frame since t = 0 [m].
    displacement: DVec3,
    /// Translation velocity [m/s].
    velocity: DVec3,
    /// For a rotating wall: the turn (world from wall), the axis point in the wall's frame [m]
    /// and the angular velocity [rad/s].
    rotation: Option<Turn>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Turn {
    /// Rotation from the wall's frame to the world [-].
    to_world: DQuat,
    /// Axis point in the wall's own frame [m].
    centre: DVec3,
    /// Angular velocity [rad/s].
    omega: DVec3,
}

impl WallFrame {
    /// The frame of a wall displaced by `displacement` [m], moving at `velocity` [m/s], and, when
    /// it has a rotation, turned by `angle` [rad] about that rotation's axis.
    pub fn new(
        displacement: DVec3,
        velocity: DVec3,
        rotation: Option<&WallRotation>,
        angle: f64,
    ) -> Self {
        Self {
            displacement,
            velocity,
            rotation: rotation.map(|r| Turn {
                to_world: DQuat::from_axis_angle(r.axis, angle),
                centre: r.centre,
                omega: r.angular_velocity(),
            }),
        }
    }

    /// The world point `x` [m] in the wall's own frame [m].
    #[inline]
    pub fn to_local(&self, x: DVec3) -> DVec3 {
        match &self.rotation {
            None => x - self.displacement,
            Some(t) => t.centre + t.to_world.inverse() * (x - self.displacement - t.centre),
        }
    }

    /// The point `p` of the wall's own frame [m] in the world [m].
    #[inline]
    pub fn to_world(&self, p: DVec3) -> DVec3 {
        match &self.rotation {
            None => p + self.displacement,
            Some(t) => self.displacement + t.centre + t.to_world * (p - t.centre),
        }
    }

    /// A direction (a normal) of the wall's own frame in the world [-].
    #[inline]
    pub fn direction_to_world(&self, n: DVec3) -> DVec3 {
        match &self.rotation {
            None => n,
            Some(t) => t.to_world * n,
        }
    }

    /// The velocity of the wall's material point at the world point `x` [m]: `v + ω × (x − d − c)`
    /// [m/s].
    #[inline]
    pub fn velocity_at(&self, x: DVec3) -> DVec3 {
        match &self.rotation {
            None => self.velocity,
            Some(t) => self.velocity + t.omega.cross(x - self.displacement - t.centre),
        }
    }

    /// Whether the wall stands still at this step (no translation, no rotation).
    #[inline]
    pub fn is_still(&self) -> bool {
        self.velocity == DVec3::ZERO && self.angular_velocity() == DVec3::ZERO
    }

    /// Angular velocity of the wall [rad/s].
    #[inline]
    pub fn angular_velocity(&self) -> DVec3 {
        match &self.rotation {
            None => DVec3::ZERO,
            Some(t) => t.omega,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Cylinder, Disk, Plane, Side, TriMesh};
    use super::*;

    fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
        (a - b).length() <= tol
    }

    #[test]
    fn translation_only_is_a_plain_shift_bit_for_bit() {
        let d = DVec3::new(0.1, -0.2, 0.3);
        let f = WallFrame::new(d, DVec3::new(1.0, 2.0, 3.0), None, 0.0);
        let x = DVec3::new(0.7, 0.11, -0.05);
        assert_eq!(f.to_local(x), x - d);
        assert_eq!(f.to_world(x), x + d);
        assert_eq!(f.direction_to_world(DVec3::Z), DVec3::Z);
        assert_eq!(f.velocity_at(x), DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(f.angular_velocity(), DVec3::ZERO);
    }

    #[test]
    fn rotation_maps_round_trip_and_give_the_rigid_velocity() {
        let disk = WallGeometry::Disk(Disk::new(DVec3::ZERO, DVec3::Z, 1.0).unwrap());
        let c = DVec3::new(0.2, 0.0, 0.0);
        let r = WallRotation::new(&disk, c, DVec3::Z * 3.0, 2.0).unwrap();
        let d = DVec3::new(0.0, 0.0, 0.5);
        let f = WallFrame::new(d, DVec3::X, Some(&r), std::f64::consts::FRAC_PI_2);
        // The wall point at c + x̂ has turned a quarter turn about z to c + ŷ, then moved by d.
        let p = c + DVec3::X;
        assert!(close(f.to_world(p), d + c + DVec3::Y, 1e-15));
        assert!(close(f.to_local(f.to_world(p)), p, 1e-15));
        assert!(close(f.direction_to_world(DVec3::X), DVec3::Y, 1e-15));
        // v + Ω ẑ × (x − d − c) at x = d + c + ŷ: x̂ + 2 ẑ × ŷ = x̂ − 2 x̂.
        assert!(close(
            f.velocity_at(d + c + DVec3::Y),
            DVec3::new(-1.0, 0.0, 0.0),
            1e-15
        ));
        assert_eq!(f.angular_velocity(), DVec3::new(0.0, 0.0, 2.0));
    }

    #[test]
    fn sweep_is_zero_for_a_surface_of_revolution_about_the_axis() {
        let drum = WallGeometry::Cylinder(
            Cylinder::new(DVec3::new(0.0, 0.0, 0.1), DVec3::Y, 0.1, 0.05, Side::Inner).unwrap(),
        );
        let about_own_axis =
            WallRotation::new(&drum, DVec3::new(0.0, 0.3, 0.1), DVec3::Y, 1.0).unwrap();
        assert_eq!(about_own_axis.sweep(1.0), 0.0);
        // About a parallel axis 0.1 m away: the far rim is 0.2 m off it.
        let off = WallRotation::new(&drum, DVec3::new(0.1, 0.0, 0.1), DVec3::Y, 1.0).unwrap();
        assert!((off.sweep_radius() - 0.2).abs() < 1e-15);
        let plane = WallGeometry::Plane(Plane::new(DVec3::ZERO, DVec3::Z).unwrap());
        let tilt = WallRotation::new(&plane, DVec3::ZERO, DVec3::X, 1.0).unwrap();
        assert_eq!(tilt.sweep(0.0), 0.0);
        assert_eq!(tilt.sweep(1e-9), f64::INFINITY);
        let mesh = WallGeometry::Mesh(
            TriMesh::new(
                vec![
                    DVec3::ZERO,
                    DVec3::new(0.3, 0.0, 0.0),
                    DVec3::new(0.0, 0.4, 0.0),
                ],
                vec![[0, 1, 2]],
            )
            .unwrap(),
        );
        let spin = WallRotation::new(&mesh, DVec3::ZERO, DVec3::Z, 1.0).unwrap();
        assert!((spin.sweep_radius() - 0.4).abs() < 1e-15);
    }

    #[test]
    fn bad_input_is_an_error() {
        let plane = WallGeometry::Plane(Plane::new(DVec3::ZERO, DVec3::Z).unwrap());
        assert!(WallRotation::new(&plane, DVec3::ZERO, DVec3::ZERO, 1.0).is_err());
        assert!(WallRotation::new(&plane, DVec3::NAN, DVec3::Z, 1.0).is_err());
        assert!(WallRotation::new(&plane, DVec3::ZERO, DVec3::Z, f64::INFINITY).is_err());
    }
}
