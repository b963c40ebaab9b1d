//! TEMPORARY (replaced by the walls branch).
use super::WallTouch;
use glam::DVec3;
#[derive(Clone, Debug)]
pub struct Plane {
    pub point: DVec3,
    pub normal: DVec3,
}
impl Plane {
    pub fn new(point: DVec3, normal: DVec3) -> Result<Self, ()> {
        Ok(Self {
            point,
            normal: normal.normalize(),
        })
    }
    pub fn may_touch(&self, c: DVec3, reach: f64) -> bool {
        (c - self.point).dot(self.normal) < reach
    }
    pub fn touch(&self, c: DVec3, r: f64) -> Option<WallTouch> {
        let d = (c - self.point).dot(self.normal);
        (d < r).then(|| WallTouch {
            point: c - d * self.normal,
            normal: self.normal,
            overlap: r - d,
        })
    }
    pub fn triangulate(&self, _e: f64) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        (vec![], vec![])
    }
}
