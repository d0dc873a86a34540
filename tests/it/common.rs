//! Helpers shared by the integration tests: scenes from text, rendering, and the camera ray
//! through a pixel center (for expected values derived from the spec, not from a render).

use std::path::Path;
use std::process::{Command, Output};

use glam::{Vec3, Vec4};
use specula::render::Kernel;
use specula::render::{Frame, RenderOptions, render};
use specula::scene::Scene;

/// Runs the `specula` binary with `args`.
pub fn specula(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_specula"))
        .args(args)
        .output()
        .expect("run specula")
}

/// The standard error of a run, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `specula` with `args` and asserts that it succeeds (naming the arguments and showing
/// standard error otherwise).
pub fn specula_ok(args: &[&str]) -> Output {
    let o = specula(args);
    assert!(o.status.success(), "specula {args:?}: {}", stderr(&o));
    o
}

/// Parses a scene from text (paths relative to the working directory).
pub fn scene(text: &str) -> Scene {
    Scene::parse(text, "test.toml", Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

/// Renders with the given kernel (and coverage counting if asked).
pub fn render_with(scene: &Scene, kernel: Kernel, count_coverage: bool) -> Frame {
    render(
        scene,
        &RenderOptions {
            kernel,
            count_coverage,
            ..RenderOptions::default()
        },
    )
}

/// Renders with the default (SIMD) kernel.
pub fn render_default(scene: &Scene) -> Frame {
    render_with(scene, Kernel::Simd, false)
}

/// The world-space ray through the center of pixel `(x, y)`: origin at the eye, unit
/// direction, from the inverse of the projection * view matrix (independent of the
/// rasterizer).
pub fn pixel_ray(scene: &Scene, x: usize, y: usize) -> (Vec3, Vec3) {
    point_ray(scene, x as f32 + 0.5, y as f32 + 0.5)
}

/// The world-space ray through the image point `(px, py)` (pixels, y down; a pixel's center
/// is at `+0.5`), as [`pixel_ray`].
pub fn point_ray(scene: &Scene, px: f32, py: f32) -> (Vec3, Vec3) {
    let (w, h) = (scene.image.width as f32, scene.image.height as f32);
    let aspect = w / h;
    let inv = (scene.camera.projection(aspect) * scene.camera.view()).inverse();
    let ndc_x = px / w * 2.0 - 1.0;
    let ndc_y = 1.0 - py / h * 2.0;
    let far = inv * Vec4::new(ndc_x, ndc_y, 1.0, 1.0);
    let far = far.truncate() / far.w;
    let eye = scene.camera.eye();
    (eye, (far - eye).normalize())
}

/// Where a ray hits the plane `n . x = d`, if in front.
pub fn hit_plane(origin: Vec3, dir: Vec3, n: Vec3, d: f32) -> Option<Vec3> {
    let denom = n.dot(dir);
    if denom.abs() < 1e-9 {
        return None;
    }
    let t = (d - n.dot(origin)) / denom;
    (t > 0.0).then(|| origin + dir * t)
}

/// The largest per-channel difference between two RGB pixels.
pub fn channel_diff(a: [u8; 3], b: [u8; 3]) -> u8 {
    (0..3).map(|i| a[i].abs_diff(b[i])).max().unwrap_or(0)
}

/// A temporary directory unique to this test process and name, removed by the caller.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("specula-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Writes a file into `dir`.
pub fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write test file");
    p
}

/// The nearest hit of a ray with a triangle list (Moller-Trumbore): the triangle index and the
/// barycentric weights `(w0, w1, w2)` of the hit (world-space barycentrics, which is what
/// perspective-correct interpolation reproduces).
pub fn hit_triangles(origin: Vec3, dir: Vec3, tris: &[[Vec3; 3]]) -> Option<(usize, [f32; 3])> {
    let mut best: Option<(f32, usize, [f32; 3])> = None;
    for (i, t) in tris.iter().enumerate() {
        if let Some((d, w)) = ray_plane_hit(origin, dir, *t)
            && w.iter().all(|&c| c >= 0.0)
            && d > 0.0
            && best.is_none_or(|b| d < b.0)
        {
            best = Some((d, i, w));
        }
    }
    best.map(|(_, i, w)| (i, w))
}

/// Where a ray meets the plane of triangle `t` (Moller-Trumbore): the distance along `dir`
/// and the barycentric weights `(w0, w1, w2)` of the hit, negative outside the triangle.
/// `None` when the ray runs along the plane.
pub fn ray_plane_hit(origin: Vec3, dir: Vec3, t: [Vec3; 3]) -> Option<(f32, [f32; 3])> {
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let s = origin - t[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = dir.dot(q) / det;
    let d = e2.dot(q) / det;
    Some((d, [1.0 - u - v, u, v]))
}

/// Every scene file under `examples/`, sorted.
pub fn example_scenes() -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .expect("examples/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

/// The volume a mesh's triangles enclose, signed: positive when they wind counter-clockwise
/// seen from outside.
pub fn signed_volume(mesh: &specula::mesh::Mesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}
