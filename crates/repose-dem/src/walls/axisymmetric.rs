//! Surfaces of revolution whose generator is one straight segment: the lateral surfaces of a
//! cylinder and of a cone frustum.
//!
//! Geometry: a point at axial coordinate `z` and distance `ρ` from the axis sees the surface, by
//! symmetry, closest in the half-plane through the axis and itself. There the surface is the
//! generator segment from `(r₀, 0)` to `(r₁, L)` in `(ρ, z)` coordinates, so the 3D query is the
//! 2D closest point on a segment. Projections strictly inside the segment are face contacts, with
//! the side convention of [`Side`]; clamped ones are the rim circles (or the apex of a full cone),
//! which are edges: their normal points from the rim point to the sphere centre.

use glam::DVec3;

use super::{Side, WallTouch};

/// The lateral surface between the circles of radius `radius_bottom` at `base` and `radius_top`
/// at `base + axis * length`. Inputs are validated by the primitive that owns it.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Revolution {
    /// Centre of the bottom circle [m].
    pub base: DVec3,
    /// Unit axis, from the bottom circle to the top circle [-].
    pub axis: DVec3,
    /// Radius of the bottom circle [m].
    pub radius_bottom: f64,
    /// Radius of the top circle [m].
    pub radius_top: f64,
    /// Distance between the two circles along the axis [m].
    pub length: f64,
    /// The side the particles live on.
    pub side: Side,
    /// A fixed unit vector normal to the axis: the radial direction used for points on the axis [-].
    on_axis_radial: DVec3,
    /// Unit normal of the generator in `(ρ, z)`, pointing away from the axis [-].
    outward: (f64, f64),
}

impl Revolution {
    pub fn new(
        base: DVec3,
        axis: DVec3,
        radius_bottom: f64,
        radius_top: f64,
        length: f64,
        side: Side,
    ) -> Self {
        let slant = (radius_top - radius_bottom).hypot(length);
        Revolution {
            base,
            axis,
            radius_bottom,
            radius_top,
            length,
            side,
            on_axis_radial: axis.any_orthonormal_vector(),
            outward: (length / slant, (radius_bottom - radius_top) / slant),
        }
    }

    /// +1 where the particles are on the outward side, −1 where they are inside; for a shell
    /// touched from both sides, the side of the signed outward distance `outward_distance`.
    fn side_sign(&self, outward_distance: f64) -> f64 {
        match self.side {
            Side::Outer => 1.0,
            Side::Inner => -1.0,
            Side::Both if outward_distance >= 0.0 => 1.0,
            Side::Both => -1.0,
        }
    }

    /// Closest point of the surface to `position`, the unit normal there (towards the particles'
    /// side on the face, towards `position` at a rim), and the distance along that normal [m]:
    /// on the face it is signed, negative when `position` is behind the face. (The contact takes
    /// the same arithmetic apart, in [`Revolution::touch`].)
    #[cfg(test)]
    pub fn closest(&self, position: DVec3) -> (DVec3, DVec3, f64) {
        let q = self.query(position);
        let distance = q.distance();
        let (point, normal) = self.point_and_normal(&q, distance);
        (point, normal, distance)
    }

    /// The meridian-plane coordinates of `position` and where on the generator it projects:
    /// what the distance needs, before any 3D vector of the result is made.
    #[inline]
    fn query(&self, position: DVec3) -> Query {
        let d = position - self.base;
        let z = d.dot(self.axis);
        let off_axis = d - self.axis * z;
        let rho = off_axis.length();
        // Generator g from P0 = (r0, 0); w = (ρ, z) − P0; t = the projection parameter on g.
        let g = (self.radius_top - self.radius_bottom, self.length);
        let w = (rho - self.radius_bottom, z);
        let t = (w.0 * g.0 + w.1 * g.1) / (g.0 * g.0 + g.1 * g.1);
        let outward_distance = w.0 * self.outward.0 + w.1 * self.outward.1;
        let sign = self.side_sign(outward_distance);
        let region = if t > 0.0 && t < 1.0 {
            Region::Face {
                t,
                distance: sign * outward_distance,
            }
        } else {
            let (rim_r, rim_z) = if t <= 0.0 {
                (self.radius_bottom, 0.0)
            } else {
                (self.radius_top, self.length)
            };
            Region::Rim {
                rim: (rim_r, rim_z),
                offset: (rho - rim_r, z - rim_z),
            }
        };
        Query {
            off_axis,
            rho,
            sign,
            region,
        }
    }

    /// The closest point and the unit normal of a query whose distance is `distance`, in 3D
    /// (the meridian plane's radial direction made once for both).
    #[inline]
    fn point_and_normal(&self, q: &Query, distance: f64) -> (DVec3, DVec3) {
        let radial = if q.rho > 0.0 {
            q.off_axis / q.rho
        } else {
            self.on_axis_radial
        };
        let to_3d = |r: f64, z: f64| radial * r + self.axis * z;
        let face_normal = || to_3d(self.outward.0, self.outward.1) * q.sign;
        match q.region {
            Region::Face { t, .. } => {
                let r = self.radius_bottom + t * (self.radius_top - self.radius_bottom);
                (self.base + to_3d(r, t * self.length), face_normal())
            }
            Region::Rim {
                rim: (rim_r, rim_z),
                offset: (vr, vz),
            } => {
                let normal = if distance > 0.0 {
                    to_3d(vr, vz) / distance
                } else {
                    // Exactly on the rim: take the face's normal.
                    face_normal()
                };
                (self.base + to_3d(rim_r, rim_z), normal)
            }
        }
    }

    /// A box around the surface (lower and upper corners): it lies in the convex hull of its two
    /// rim circles [m].
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let (lo0, hi0) = super::circle_bounds(self.base, self.axis, self.radius_bottom);
        let top = self.base + self.axis * self.length;
        let (lo1, hi1) = super::circle_bounds(top, self.axis, self.radius_top);
        (lo0.min(lo1), hi0.max(hi1))
    }

    pub fn may_touch(&self, centre: DVec3, reach: f64) -> bool {
        self.query(centre).distance() <= reach
    }

    /// The contact of a sphere, with the arithmetic of [`Revolution::closest`]; the point and
    /// normal are made only when the sphere touches, and a rim whose distance is at least the
    /// radius in one coordinate is refused before its `hypot` (which is never below either).
    #[inline(always)]
    pub fn touch(&self, centre: DVec3, radius: f64) -> Option<WallTouch> {
        let q = self.query(centre);
        if let Region::Rim {
            offset: (vr, vz), ..
        } = q.region
            && (vr.abs() >= radius || vz.abs() >= radius)
        {
            return None;
        }
        let distance = q.distance();
        let overlap = radius - distance;
        (overlap > 0.0).then(|| {
            let (point, normal) = self.point_and_normal(&q, distance);
            WallTouch {
                point,
                normal,
                overlap,
            }
        })
    }

    /// `resolution` (at least 3) segments around; a zero radius becomes a single apex vertex.
    /// Triangles are counter-clockwise seen from the particles' side.
    pub fn triangulate(&self, resolution: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let n = resolution.max(3);
        let u = self.on_axis_radial;
        let v = self.axis.cross(u);
        let mut vertices = Vec::with_capacity(2 * n);
        let mut ring = |radius: f64, z: f64| -> Vec<u32> {
            let centre = self.base + self.axis * z;
            if radius == 0.0 {
                vertices.push(centre);
                return vec![vertices.len() as u32 - 1; n];
            }
            (0..n)
                .map(|i| {
                    let (sin, cos) = (std::f64::consts::TAU * i as f64 / n as f64).sin_cos();
                    vertices.push(centre + (u * cos + v * sin) * radius);
                    vertices.len() as u32 - 1
                })
                .collect()
        };
        let bottom = ring(self.radius_bottom, 0.0);
        let top = ring(self.radius_top, self.length);
        let mut triangles = Vec::with_capacity(2 * n);
        // (u, v, axis) is right-handed, so these wind counter-clockwise seen from outside.
        for i in 0..n {
            let j = (i + 1) % n;
            if self.radius_bottom > 0.0 {
                triangles.push([bottom[i], bottom[j], top[i]]);
            }
            if self.radius_top > 0.0 {
                triangles.push([bottom[j], top[j], top[i]]);
            }
        }
        if self.side == Side::Inner {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        (vertices, triangles)
    }
}

/// Where a point projects on the generator, in the meridian plane through it.
#[derive(Clone, Copy, Debug)]
enum Region {
    /// Strictly inside the segment, at parameter `t`, at the signed `distance` along the normal.
    Face { t: f64, distance: f64 },
    /// Beyond an end: the rim circle at `rim` (ρ, z), the point's `offset` (ρ, z) from it.
    Rim { rim: (f64, f64), offset: (f64, f64) },
}

/// A point in the meridian plane through it ([`Revolution::query`]).
#[derive(Clone, Copy, Debug)]
struct Query {
    /// The point's offset from the axis, in 3D [m].
    off_axis: DVec3,
    /// Its length ρ [m].
    rho: f64,
    /// +1 or −1: the particles' side ([`Revolution::side_sign`]).
    sign: f64,
    region: Region,
}

impl Query {
    /// The distance of [`Revolution::closest`] [m].
    #[inline]
    fn distance(&self) -> f64 {
        match self.region {
            Region::Face { distance, .. } => distance,
            Region::Rim {
                offset: (vr, vz), ..
            } => vr.hypot(vz),
        }
    }
}
