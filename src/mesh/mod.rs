//! TEMPORARY STUB: replaced by the mesh branch.
#![allow(missing_docs)]
pub mod generators;
pub mod obj;
use glam::Vec3;
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NormalsMode {
    #[default]
    Auto,
    Smooth,
    Flat,
}
impl Mesh {
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }
}
