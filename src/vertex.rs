//! Vertex stage: object space to world, clip and screen space, once per vertex.
//!
//! Contract: for every object with model matrix `M = T * Rz * Ry * Rx * S` and normal matrix
//! `N = (M3)^-T`, every vertex gets its clip-space position `P * V * M * p`, its world position
//! `M * p`, its unit world normal `normalize(N * n)` (zero when the transformed normal is zero
//! or not finite), its clip outcode and, when the outcode is 0 (inside the view volume and
//! the guard band), its snapped screen position, screen depth and `1/w`. Projecting here,
//! once per vertex, spares setup three divisions per triangle (a vertex of a closed mesh is
//! shared by about six triangles). All objects' vertices land in one buffer, object after
//! object; the work is split into fixed-size chunks run in parallel, so the result does not
//! depend on the number of threads.

use glam::{Mat3, Mat4, Vec3, Vec4};
use rayon::prelude::*;

use crate::camera::Viewport;
use crate::clip::GuardBand;
use crate::fixed::Fixed;
use crate::raster::prefetch_for_write;
use crate::scene::Scene;

/// Vertices processed per parallel work item.
const CHUNK: usize = 4096;

/// How many vertices ahead of the one being written the output lines are claimed.
const WRITE_AHEAD: usize = 32;

/// A projected vertex: snapped screen position, screen depth in `[0, 1]` and `1/w`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ScreenVertex {
    /// Fixed-point x (1/256 pixel).
    pub x: Fixed,
    /// Fixed-point y (1/256 pixel, down).
    pub y: Fixed,
    /// Screen depth `(z_ndc + 1) / 2`.
    pub z: f32,
    /// `1 / w_clip`.
    pub inv_w: f32,
}

/// Projects a clip-space position to the screen; `None` if it does not fit (callers only ask
/// for vertices inside the guard band, for which this always succeeds).
#[inline]
#[must_use]
pub fn project(viewport: &Viewport, c: Vec4) -> Option<ScreenVertex> {
    let inv_w = 1.0 / c.w;
    let s = viewport.to_screen(c.truncate() * inv_w);
    let v = ScreenVertex {
        x: Fixed::from_pixels(s.x)?,
        y: Fixed::from_pixels(s.y)?,
        z: s.z,
        inv_w,
    };
    (v.z.is_finite() && v.inv_w.is_finite()).then_some(v)
}

/// All transformed vertices of a scene, structure of arrays.
#[derive(Clone, Debug, Default)]
pub struct Vertices {
    /// Clip-space positions.
    pub clip: Vec<Vec4>,
    /// Outcodes against the view volume and guard band (0: inside; see [`GuardBand`]).
    pub outcode: Vec<u8>,
    /// Screen positions, valid where the outcode is 0.
    pub screen: Vec<ScreenVertex>,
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

/// Transforms every object of `scene` by `view_projection` (projection * view) and projects
/// the vertices inside `guard` onto `viewport`.
#[must_use]
pub fn transform(
    scene: &Scene,
    view_projection: Mat4,
    viewport: &Viewport,
    guard: &GuardBand,
) -> Vertices {
    let mut out = Vertices::default();
    transform_into(scene, view_projection, viewport, guard, &mut out);
    out
}

/// Sets `v` to `n` elements, keeping its allocation (and, when the size is unchanged, its
/// contents: the caller overwrites every element).
fn size_to<T: Clone>(v: &mut Vec<T>, n: usize, fill: T) {
    if v.len() != n {
        v.clear();
        v.resize(n, fill);
    }
}

/// [`transform`] into `out`, reusing its buffers (no allocation and no page faults when the
/// scene's vertex count is unchanged, as from one frame to the next).
pub fn transform_into(
    scene: &Scene,
    view_projection: Mat4,
    viewport: &Viewport,
    guard: &GuardBand,
    out: &mut Vertices,
) {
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

    size_to(&mut out.clip, total, Vec4::ZERO);
    size_to(&mut out.outcode, total, 0);
    size_to(&mut out.screen, total, ScreenVertex::default());
    size_to(&mut out.world, total, Vec3::ZERO);
    size_to(&mut out.normal, total, Vec3::ZERO);
    out.object_start = object_start;
    let starts = &out.object_start;
    out.clip
        .par_chunks_mut(CHUNK)
        .zip(out.outcode.par_chunks_mut(CHUNK))
        .zip(out.screen.par_chunks_mut(CHUNK))
        .zip(out.world.par_chunks_mut(CHUNK))
        .zip(out.normal.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(chunk, ((((clip, outcode), screen), world), normal))| {
            let first = chunk * CHUNK;
            let end = first + clip.len();
            // The objects overlapping [first, end), each a contiguous run of its mesh.
            let mut object = starts.partition_point(|&s| s <= first) - 1;
            let mut k = 0;
            while first + k < end {
                let (start, stop) = (starts[object], starts[object + 1].min(end));
                let mesh = &scene.objects[object].mesh;
                let m = &matrices[object];
                let local = first + k - start;
                let run = stop.saturating_sub(first + k);
                let positions = &mesh.positions[local..local + run];
                let normals = &mesh.normals[local..local + run];
                for (i, (p, n)) in positions.iter().zip(normals).enumerate() {
                    // The output leaves L2 (57 bytes a vertex): claim the lines about to be
                    // written, once per 4 vertices (a 64-byte line of `clip` and `screen`).
                    if i % 4 == 0 {
                        let ahead = k + i + WRITE_AHEAD;
                        if let (Some(c), Some(s), Some(w), Some(n)) = (
                            clip.get(ahead),
                            screen.get(ahead),
                            world.get(ahead),
                            normal.get(ahead),
                        ) {
                            prefetch_for_write(c);
                            prefetch_for_write(s);
                            prefetch_for_write(w);
                            prefetch_for_write(n);
                        }
                    }
                    let c = m.mvp * p.extend(1.0);
                    clip[k + i] = c;
                    let mut code = guard.outcode(c);
                    if code == 0 {
                        match project(viewport, c) {
                            Some(s) => screen[k + i] = s,
                            None => code = u8::MAX,
                        }
                    }
                    outcode[k + i] = code;
                    world[k + i] = m.model.transform_point3(*p);
                    normal[k + i] = (m.normal * *n).normalize_or_zero();
                }
                k += run;
                object += 1;
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn world_positions_normals_and_screen_follow_the_transform() {
        let text = "[image]\nwidth = 100\nheight = 100\n\
                    [[objects]]\nmesh = { sphere = { radius = 1.0, slices = 4, stacks = 2 } }\n\
                    translate = [1.0, 2.0, 3.0]\nscale = [2.0, 1.0, 1.0]\n\
                    [[objects]]\nmesh = { sphere = { radius = 1.0, slices = 4, stacks = 2 } }\n";
        let scene = Scene::parse(text, "t", Path::new(".")).unwrap();
        let viewport = Viewport {
            width: 100,
            height: 100,
        };
        let guard = GuardBand::for_viewport(100, 100, crate::fixed::MAX_COORD);
        let v = transform(&scene, Mat4::IDENTITY, &viewport, &guard);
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
        // z = 3 is beyond the far plane of the identity projection.
        assert_ne!(v.outcode[6], 0);
        // The second object's equator vertex (1, 0, 0) is at NDC (1, 0): the right edge.
        assert_eq!(v.outcode[n + 6], 0);
        assert_eq!(
            (v.screen[n + 6].x.raw(), v.screen[n + 6].y.raw()),
            (100 * 256, 50 * 256)
        );
        assert_eq!(v.screen[n + 6].z, 0.5);
    }
}
