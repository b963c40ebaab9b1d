//! TEMPORARY (replaced by the walls branch).
use super::WallTouch;
use glam::DVec3;
#[derive(Clone, Debug)]
pub struct TriMesh {
    v: Vec<DVec3>,
    t: Vec<[u32; 3]>,
}
impl TriMesh {
    pub fn near_triangles(&self, _c: DVec3, _reach: f64, _out: &mut Vec<u32>) {}
    pub fn touch_triangle(&self, _i: usize, _c: DVec3, _r: f64) -> Option<WallTouch> {
        None
    }
    pub fn vertices(&self) -> &[DVec3] {
        &self.v
    }
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.t
    }
}
