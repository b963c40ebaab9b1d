pub fn placeholder() {}
pub mod funnel;
