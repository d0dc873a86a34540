#![allow(missing_docs)]
use super::{Mesh, NormalsMode};
use glam::Vec3;
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Generator {
    Sphere(Sphere),
}
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sphere {
    pub radius: f32,
    pub slices: u32,
    pub stacks: u32,
}
impl Generator {
    pub fn triangle_count(&self) -> u64 {
        match self {
            Generator::Sphere(s) => u64::from(s.slices) * (2 * u64::from(s.stacks) - 2),
        }
    }
    pub fn build(&self, _mode: NormalsMode) -> Mesh {
        let Generator::Sphere(s) = self;
        let (sl, st) = (s.slices, s.stacks);
        let mut m = Mesh::default();
        for i in 0..=st {
            for j in 0..=sl {
                let t = std::f64::consts::PI * i as f64 / st as f64;
                let f = std::f64::consts::TAU * j as f64 / sl as f64;
                let n = glam::DVec3::new(t.sin() * f.sin(), t.cos(), t.sin() * f.cos());
                m.positions.push((n * s.radius as f64).as_vec3());
                m.normals.push(n.as_vec3());
            }
        }
        let vid = |i: u32, j: u32| i * (sl + 1) + j;
        for i in 0..st - 1 {
            for j in 0..sl {
                m.triangles
                    .push([vid(i, j), vid(i + 1, j), vid(i + 1, j + 1)]);
            }
        }
        for i in 1..st {
            for j in 0..sl {
                m.triangles
                    .push([vid(i, j), vid(i + 1, j + 1), vid(i, j + 1)]);
            }
        }
        let _ = Vec3::ZERO;
        m
    }
}
