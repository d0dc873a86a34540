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
//! depend on the number of threads. Vertices go 8 at a time, one per `F32x8` lane
//! (`transform8`), with the same operations as the one-vertex path (`transform_one`, which
//! takes a run's last few), so the same bits.

use glam::{Mat3, Mat4, Vec3, Vec4};
use rayon::prelude::*;

use crate::pipeline::fixed::Fixed;
use crate::pipeline::volume::GuardBand;
use crate::scene::Scene;
use crate::scene::camera::Viewport;
use crate::simd::prefetch::prefetch_for_write;
use crate::simd::{F32x8, LANES, transpose8};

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
                let mut i = 0;
                while i + LANES <= run {
                    // The output leaves L2 (57 bytes a vertex): claim the lines about to be
                    // written (two 64-byte lines of `clip` and of `screen` per 8 vertices,
                    // 96 bytes of `world` and of `normal`).
                    let ahead = k + i + WRITE_AHEAD;
                    if let (Some(c), Some(s), Some(w), Some(n)) = (
                        clip.get(ahead..ahead + LANES),
                        screen.get(ahead..ahead + LANES),
                        world.get(ahead..ahead + LANES),
                        normal.get(ahead..ahead + LANES),
                    ) {
                        for (a, b) in [(0, 4), (4, 7)] {
                            prefetch_for_write(&c[a]);
                            prefetch_for_write(&s[a]);
                            prefetch_for_write(&w[b]);
                            prefetch_for_write(&n[b]);
                        }
                        prefetch_for_write(&w[0]);
                        prefetch_for_write(&n[0]);
                    }
                    let at = k + i;
                    let (p8, n8) = (&positions[i..i + LANES], &normals[i..i + LANES]);
                    let out = transform8(m, guard, viewport, p8, n8);
                    clip[at..at + LANES].copy_from_slice(&out.clip);
                    outcode[at..at + LANES].copy_from_slice(&out.outcode);
                    screen[at..at + LANES].copy_from_slice(&out.screen);
                    world[at..at + LANES].copy_from_slice(&out.world);
                    normal[at..at + LANES].copy_from_slice(&out.normal);
                    i += LANES;
                }
                for (i, (p, n)) in positions.iter().zip(normals).enumerate().skip(i) {
                    let out = transform_one(m, guard, viewport, *p, *n);
                    clip[k + i] = out.clip;
                    outcode[k + i] = out.outcode;
                    screen[k + i] = out.screen;
                    world[k + i] = out.world;
                    normal[k + i] = out.normal;
                }
                k += run;
                object += 1;
            }
        });
}

/// What the stage computes for one vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
struct VertexOut {
    clip: Vec4,
    outcode: u8,
    /// Zero unless `outcode` is 0.
    screen: ScreenVertex,
    world: Vec3,
    normal: Vec3,
}

/// One vertex through the stage: the reference that [`transform8`] reproduces bit for bit,
/// and the path of a run's last (fewer than 8) vertices.
#[inline(always)]
fn transform_one(
    m: &ObjectMatrices,
    guard: &GuardBand,
    viewport: &Viewport,
    p: Vec3,
    n: Vec3,
) -> VertexOut {
    let clip = m.mvp * p.extend(1.0);
    let mut outcode = guard.outcode(clip);
    let mut screen = ScreenVertex::default();
    if outcode == 0 {
        match project(viewport, clip) {
            Some(s) => screen = s,
            None => outcode = u8::MAX,
        }
    }
    VertexOut {
        clip,
        outcode,
        screen,
        world: m.model.transform_point3(p),
        normal: (m.normal * n).normalize_or_zero(),
    }
}

/// Eight vertices' [`VertexOut`]s, structure of arrays.
struct VertexOut8 {
    clip: [Vec4; LANES],
    outcode: [u8; LANES],
    screen: [ScreenVertex; LANES],
    world: [Vec3; LANES],
    normal: [Vec3; LANES],
}

/// [`transform_one`] on eight vertices at once, 8 lanes wide: the same IEEE operations in
/// the same order (separate multiplies and adds, as glam's matrix products on this build,
/// and no FMA), so the same bits; a test holds it to that.
#[inline(always)]
fn transform8(
    m: &ObjectMatrices,
    guard: &GuardBand,
    viewport: &Viewport,
    p: &[Vec3],
    n: &[Vec3],
) -> VertexOut8 {
    let lanes = |v: &[Vec3], c: usize| F32x8::new(std::array::from_fn(|k| v[k][c]));
    let (px, py, pz) = (lanes(p, 0), lanes(p, 1), lanes(p, 2));
    let (nx, ny, nz) = (lanes(n, 0), lanes(n, 1), lanes(n, 2));
    let s = F32x8::splat;
    // Row `r` of a matrix product `((X p.x + Y p.y) + Z p.z) + W`, as glam sums its columns.
    let row4 = |mat: &Mat4, r: usize| {
        s(mat.x_axis[r]) * px + s(mat.y_axis[r]) * py + s(mat.z_axis[r]) * pz + s(mat.w_axis[r])
    };
    let [cx, cy, cz, cw] = [0, 1, 2, 3].map(|r| row4(&m.mvp, r));
    let [wx, wy, wz] = [0, 1, 2].map(|r| row4(&m.model, r));
    let nm = &m.normal;
    let [tx, ty, tz] =
        [0, 1, 2].map(|r| s(nm.x_axis[r]) * nx + s(nm.y_axis[r]) * ny + s(nm.z_axis[r]) * nz);
    // `normalize_or_zero`: `v * (1 / sqrt(v.v))` where that factor is finite and positive.
    let rcp = F32x8::ONE / (tx * tx + ty * ty + tz * tz).sqrt();
    let unit = rcp.is_finite() & rcp.gt(F32x8::ZERO);
    let [ux, uy, uz] = [tx, ty, tz].map(|c| unit.select(c * rcp, F32x8::ZERO));
    // `GuardBand::outcode`: bit `i` where distance `i` is negative or NaN, summed as exact
    // small integers in f32.
    let (gx, gy) = (s(guard.gx), s(guard.gy));
    let distances = [
        cz + cw,
        cw - cz,
        cx + gx * cw,
        gx * cw - cx,
        cy + gy * cw,
        gy * cw - cy,
    ];
    let mut code = F32x8::ZERO;
    for (i, d) in distances.into_iter().enumerate() {
        code += (!d.ge(F32x8::ZERO)).select(s(f32::from(1u8 << i)), F32x8::ZERO);
    }
    // `project` and `Viewport::to_screen`.
    let inv_w = F32x8::ONE / cw;
    let (w, h) = (s(viewport.width as f32), s(viewport.height as f32));
    let sx = (cx * inv_w + F32x8::ONE) * s(0.5) * w;
    let sy = (F32x8::ONE - cy * inv_w) * s(0.5) * h;
    let sz = (cz * inv_w + F32x8::ONE) * s(0.5);
    let (fx, x_ok) = Fixed::raw_from_pixels8(sx);
    let (fy, y_ok) = Fixed::raw_from_pixels8(sy);
    let inside = code.eq(F32x8::ZERO);
    let projected = inside & x_ok & y_ok & sz.is_finite() & inv_w.is_finite();
    let code = (inside & !projected).select(s(f32::from(u8::MAX)), code);
    let keep = |v: F32x8| projected.select(v, F32x8::ZERO);
    let rows_a = transpose8([
        cx,
        cy,
        cz,
        cw,
        keep(fx.to_i32_bits()),
        keep(fy.to_i32_bits()),
        keep(sz),
        keep(inv_w),
    ]);
    let rows_b = transpose8([wx, wy, wz, ux, uy, uz, F32x8::ZERO, F32x8::ZERO]);
    let (a, b) = (rows_a.map(F32x8::to_array), rows_b.map(F32x8::to_array));
    let code = code.to_array();
    VertexOut8 {
        clip: std::array::from_fn(|k| Vec4::new(a[k][0], a[k][1], a[k][2], a[k][3])),
        outcode: std::array::from_fn(|k| code[k] as u8),
        screen: std::array::from_fn(|k| ScreenVertex {
            x: Fixed::from_accepted_raw(a[k][4].to_bits() as i32),
            y: Fixed::from_accepted_raw(a[k][5].to_bits() as i32),
            z: a[k][6],
            inv_w: a[k][7],
        }),
        world: std::array::from_fn(|k| Vec3::new(b[k][0], b[k][1], b[k][2])),
        normal: std::array::from_fn(|k| Vec3::new(b[k][3], b[k][4], b[k][5])),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bits of everything [`transform_one`] computes (NaN compares equal to itself).
    fn bits(o: &VertexOut) -> Vec<u32> {
        let mut v: Vec<u32> = o.clip.to_array().iter().map(|c| c.to_bits()).collect();
        v.push(u32::from(o.outcode));
        v.extend([o.screen.x.raw() as u32, o.screen.y.raw() as u32]);
        v.extend([o.screen.z.to_bits(), o.screen.inv_w.to_bits()]);
        v.extend(o.world.to_array().iter().map(|c| c.to_bits()));
        v.extend(o.normal.to_array().iter().map(|c| c.to_bits()));
        v
    }

    /// The 8-lane vertex path computes what the one-vertex path does, bit for bit, under
    /// several transforms: vertices inside the view, behind the eye, beyond the guard band,
    /// on the plane `w = 0`, non-finite ones, and zero, tiny and huge normals.
    #[test]
    fn eight_vertices_at_once_equal_one_at_a_time() {
        let viewport = Viewport {
            width: 1920,
            height: 1080,
        };
        let guard = GuardBand::for_viewport(1920, 1080, crate::pipeline::fixed::MAX_COORD);
        let projection = glam::camera::rh::proj::opengl::perspective(0.8, 16.0 / 9.0, 0.5, 60.0);
        let view =
            glam::camera::rh::view::look_at_mat4(Vec3::new(0.3, 0.2, 8.0), Vec3::ZERO, Vec3::Y);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let special = [
            Vec3::ZERO,
            Vec3::splat(f32::NAN),
            Vec3::new(f32::INFINITY, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 8.0), // at the eye: w = 0
            Vec3::new(0.0, 0.0, 9.0), // behind it
            Vec3::new(1e6, 0.0, 0.0),
            Vec3::splat(1e-30),
            Vec3::splat(3e38),
        ];
        let mut checked = 0;
        for (model, scale) in [
            (Mat4::IDENTITY, 3.0),
            (
                Mat4::from_scale_rotation_translation(
                    Vec3::new(2.0, 0.5, -1.0),
                    glam::Quat::from_rotation_y(0.7),
                    Vec3::new(0.5, -1.0, 2.0),
                ),
                6.0,
            ),
            (Mat4::from_translation(Vec3::new(0.0, 0.0, -30.0)), 40.0),
        ] {
            let m = ObjectMatrices {
                model,
                mvp: projection * view * model,
                normal: Mat3::from_mat4(model).inverse().transpose(),
            };
            for round in 0..64 {
                let (mut p, mut n) = ([Vec3::ZERO; LANES], [Vec3::ZERO; LANES]);
                for k in 0..LANES {
                    p[k] = Vec3::new(next(), next(), next()) * scale;
                    n[k] = Vec3::new(next(), next(), next());
                }
                if round < special.len() {
                    p[round % LANES] = special[round];
                    n[(round + 3) % LANES] = special[round];
                }
                let eight = transform8(&m, &guard, &viewport, &p, &n);
                for k in 0..LANES {
                    let one = transform_one(&m, &guard, &viewport, p[k], n[k]);
                    let lane = VertexOut {
                        clip: eight.clip[k],
                        outcode: eight.outcode[k],
                        screen: eight.screen[k],
                        world: eight.world[k],
                        normal: eight.normal[k],
                    };
                    assert_eq!(bits(&lane), bits(&one), "{:?} {:?}", p[k], n[k]);
                    checked += usize::from(one.outcode == 0);
                }
            }
        }
        assert!(checked > 200, "too few projected vertices: {checked}");
    }

    #[test]
    fn world_positions_normals_and_screen_follow_the_transform() {
        let text = "[image]\nwidth = 100\nheight = 100\n\
                    [[objects]]\nmesh = { sphere = { radius = 1.0, slices = 4, stacks = 2 } }\n\
                    translate = [1.0, 2.0, 3.0]\nscale = [2.0, 1.0, 1.0]\n\
                    [[objects]]\nmesh = { sphere = { radius = 1.0, slices = 4, stacks = 2 } }\n";
        let scene =
            crate::scene::Scene::parse(text, "test.toml", std::path::Path::new(".")).unwrap();
        let viewport = Viewport {
            width: 100,
            height: 100,
        };
        let guard = GuardBand::for_viewport(100, 100, crate::pipeline::fixed::MAX_COORD);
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
