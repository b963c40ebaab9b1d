pub fn placeholder() {}

pub mod stl;
