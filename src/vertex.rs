//! Vertex stage: object space to world space and clip space.
//!
//! Contract: for every object with model matrix `M = T * Rz * Ry * Rx * S` and normal matrix
//! `N = (M3)^-T`, every vertex gets its clip-space position `P * V * M * p`, its world position
//! `M * p` and its unit world normal `normalize(N * n)` (zero when the transformed normal is
//! zero or not finite). All objects' vertices land in one buffer, object after object; the
//! work is split into fixed-size chunks run in parallel, so the result does not depend on the
//! number of threads.

use glam::{Mat3, Mat4, Vec3, Vec4};
use rayon::prelude::*;

use crate::scene::Scene;

/// Vertices processed per parallel work item.
const CHUNK: usize = 4096;

/// All transformed vertices of a scene, structure of arrays.
#[derive(Clone, Debug, Default)]
pub struct Vertices {
    /// Clip-space positions.
    pub clip: Vec<Vec4>,
    /// World-space positions.
    pub world: Vec<Vec3>,
    /// Unit world-space normals.
    pub normal: Vec<Vec3>,
    /// Index of each object's first vertex in the arrays above (one entry per object, plus the
    /// total at the end).
    pub object_start: Vec<usize>,
}

/// Per-object matrices.
struct ObjectMatrices {
    model: Mat4,
    mvp: Mat4,
    normal: Mat3,
}

/// Transforms every object of `scene` by `view_projection` (projection * view).
#[must_use]
pub fn transform(scene: &Scene, view_projection: Mat4) -> Vertices {
    let mut object_start = Vec::with_capacity(scene.objects.len() + 1);
    let mut total = 0usize;
    for o in &scene.objects {
        object_start.push(total);
        total += o.mesh.positions.len();
    }
    object_start.push(total);
    let matrices: Vec<ObjectMatrices> = scene
        .objects
        .iter()
        .map(|o| {
            let model = o.transform.matrix();
            ObjectMatrices {
                model,
                mvp: view_projection * model,
                normal: o.transform.normal_matrix(),
            }
        })
        .collect();

    let mut out = Vertices {
        clip: vec![Vec4::ZERO; total],
        world: vec![Vec3::ZERO; total],
        normal: vec![Vec3::ZERO; total],
        object_start,
    };
    let starts = &out.object_start;
    out.clip
        .par_chunks_mut(CHUNK)
        .zip(out.world.par_chunks_mut(CHUNK))
        .zip(out.normal.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(chunk, ((clip, world), normal))| {
            let first = chunk * CHUNK;
            // The object holding vertex `first`: the last start <= first.
            let mut object = starts.partition_point(|&s| s <= first) - 1;
            for k in 0..clip.len() {
                let global = first + k;
                while global >= starts[object + 1] {
                    object += 1;
                }
                let mesh = &scene.objects[object].mesh;
                let local = global - starts[object];
                let m = &matrices[object];
                let p = mesh.positions[local];
                clip[k] = m.mvp * p.extend(1.0);
                world[k] = m.model.transform_point3(p);
                normal[k] = (m.normal * mesh.normals[local]).normalize_or_zero();
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn world_positions_and_normals_follow_the_transform() {
        let text = "[[objects]]\nmesh = { sphere = { radius = 1.0, slices = 4, stacks = 2 } }\n\
                    translate = [1.0, 2.0, 3.0]\nscale = [2.0, 1.0, 1.0]\n\
                    [[objects]]\nmesh = { sphere = { radius = 1.0, slices = 4, stacks = 2 } }\n";
        let scene = Scene::parse(text, "t", Path::new(".")).unwrap();
        let v = transform(&scene, Mat4::IDENTITY);
        let n = scene.objects[0].mesh.positions.len();
        assert_eq!(v.object_start, vec![0, n, 2 * n]);
        // Vertex 6 of the 4x2 sphere is on the equator at f = pi/2: (1, 0, 0).
        let p = scene.objects[0].mesh.positions[6];
        assert!((p - Vec3::X).length() < 1e-6);
        assert!((v.world[6] - Vec3::new(3.0, 2.0, 3.0)).length() < 1e-5);
        assert!(
            (v.normal[6] - Vec3::X).length() < 1e-5,
            "scale does not tilt this normal"
        );
        assert_eq!(v.clip[6], v.world[6].extend(1.0));
        // The second object is untransformed.
        assert!((v.world[n + 6] - Vec3::X).length() < 1e-6);
    }
}
