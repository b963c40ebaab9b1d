//! TEMPORARY (replaced by the walls branch).
use super::WallTouch;
use glam::DVec3;
#[derive(Clone, Debug)]
pub struct Disk;
impl Disk {
    pub fn may_touch(&self, _c: DVec3, _reach: f64) -> bool {
        false
    }
    pub fn touch(&self, _c: DVec3, _r: f64) -> Option<WallTouch> {
        None
    }
    pub fn triangulate(&self, _n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        (vec![], vec![])
    }
}
