//! Both faces in every shading mode: every pixel of scenes whose back faces show (an open
//! tube seen into, a sphere cut open by the near plane) against an independent evaluation
//! of the equation, over {phong, gouraud, flat} x {two_sided false, true} x {cull none, back,
//! front} x {blinn, phong specular}.
//!
//! The expected pixel follows from the scene alone: a ray through the pixel center finds the
//! nearest triangle beyond the near plane (of the facings not culled), and the reference
//! [`specula::lighting::Lighting::color_at`] is evaluated where the mode says: at the hit
//! point with the interpolated normal (phong), at the three vertices and interpolated with
//! the hit's barycentric weights (gouraud, the weights perspective-correct interpolation
//! reproduces), or at the centroid with the face normal (flat). Pixels whose ray passes
//! within a small margin of an edge, or of the near plane's cut, are left out: which
//! triangle owns them is the fill rule's business, tested elsewhere.

use crate::common::{channel_diff, point_ray, ray_plane_hit, render_default, scene};
use glam::Vec3;
use specula::color::quantize_rgb;
use specula::lighting::Facing;
use specula::pipeline::samples::SamplePattern;
use specula::scene::Scene;

/// An open tube tilted toward the camera (its inside, back faces, shows) and a sheet turned
/// away (all back faces).
const TUBE: &str = "
[image]
width = 96
height = 72
[camera]
eye = [0.0, 1.5, 7.0]
target = [0.0, 0.2, 0.0]
fov_y = 40.0
[lighting]
global_ambient = [0.15, 0.15, 0.15]
[[lights]]
position = [2.0, 2.0, 6.0]
specular = [0.8, 0.8, 0.8]
[[lights]]
position = [-3.0, 1.0, -2.0]
diffuse = [0.3, 0.3, 0.6]
[materials.outside]
ambient = [0.1, 0.15, 0.4]
diffuse = [0.2, 0.35, 0.85]
specular = [0.6, 0.6, 0.6]
shininess = 30.0
[materials.inside]
ambient = [0.4, 0.3, 0.05]
diffuse = [0.95, 0.75, 0.15]
specular = [0.5, 0.5, 0.5]
shininess = 12.0
[[objects]]
mesh = { cylinder = { radius = 0.8, height = 1.6, slices = 24, caps = false } }
material = \"outside\"
back_material = \"inside\"
translate = [0.0, 0.2, 0.0]
rotate = [50.0, 0.0, 0.0]
[[objects]]
mesh = { plane = { size = 1.4 } }
material = \"outside\"
back_material = \"inside\"
translate = [2.4, 0.2, 0.0]
rotate = [-90.0, 0.0, 0.0]
";

/// The eye just outside a sphere whose front the near plane cuts away: through the hole
/// the inside (back faces) shows, lit by a light inside the sphere.
const CUT_SPHERE: &str = "
[image]
width = 80
height = 64
[camera]
eye = [0.0, 0.0, 1.6]
target = [0.0, 0.0, 0.0]
fov_y = 60.0
near = 0.9
[lighting]
global_ambient = [0.1, 0.1, 0.1]
[[lights]]
position = [0.2, 0.3, 0.1]
diffuse = [0.9, 0.8, 0.7]
specular = [1.0, 1.0, 1.0]
[[lights]]
position = [3.0, 3.0, 3.0]
[materials.outside]
diffuse = [0.2, 0.6, 0.3]
specular = [0.7, 0.7, 0.7]
shininess = 20.0
[materials.inside]
ambient = [0.3, 0.1, 0.1]
diffuse = [0.9, 0.3, 0.2]
specular = [0.6, 0.6, 0.6]
shininess = 8.0
[[objects]]
mesh = { sphere = { radius = 1.0, slices = 20, stacks = 10 } }
material = \"outside\"
back_material = \"inside\"
";

/// One object's triangles in world space, with their world vertex normals.
struct WorldTri {
    object: usize,
    p: [Vec3; 3],
    n: [Vec3; 3],
}

fn world_triangles(scene: &Scene) -> Vec<WorldTri> {
    let mut out = Vec::new();
    for (o, object) in scene.objects.iter().enumerate() {
        let (m, nm) = (object.transform.matrix(), object.transform.normal_matrix());
        for t in &object.mesh.triangles {
            let i = t.map(|i| i as usize);
            out.push(WorldTri {
                object: o,
                p: i.map(|i| m.transform_point3(object.mesh.positions[i])),
                n: i.map(|i| (nm * object.mesh.normals[i]).normalize()),
            });
        }
    }
    out
}

/// The nearest hit beyond the near plane of a facing that is not culled: the triangle, its
/// facing and barycentric weights, or `None` for the background. `Err(())` when the ray
/// passes within the margin of an edge or of the near plane's cut.
#[allow(
    clippy::result_unit_err,
    reason = "a test helper: Err is 'leave this pixel out'"
)]
fn trace(
    scene: &Scene,
    tris: &[WorldTri],
    (px, py): (f32, f32),
) -> Result<Option<(usize, Facing, [f32; 3])>, ()> {
    let (eye, dir) = point_ray(scene, px, py);
    let forward = -scene.camera.backward();
    let near = scene.camera.near();
    let mut best: Option<(f32, usize, Facing, [f32; 3])> = None;
    // The nearest distance at which a ray passes close to an edge of a drawn triangle.
    let mut nearest_edge = f32::INFINITY;
    for (i, t) in tris.iter().enumerate() {
        let Some((d, w)) = ray_plane_hit(eye, dir, t.p) else {
            continue;
        };
        let (e1, e2) = (t.p[1] - t.p[0], t.p[2] - t.p[0]);
        let depth = (dir * d).dot(forward);
        // Counter-clockwise on screen (front) when the winding normal faces the eye.
        let facing = if e1.cross(e2).dot(dir) < 0.0 {
            Facing::Front
        } else {
            Facing::Back
        };
        let culled = match scene.cull {
            specula::scene::Cull::None => false,
            specula::scene::Cull::Back => facing == Facing::Back,
            specula::scene::Cull::Front => facing == Facing::Front,
        };
        if culled || d <= 0.0 || w.iter().any(|&c| c < -0.03) || depth < near - 0.02 {
            continue;
        }
        if w.iter().any(|&c| c < 0.03) || depth < near + 0.02 {
            nearest_edge = nearest_edge.min(d);
        }
        let inside = w.iter().all(|&c| c >= 0.0);
        if inside && depth > near && best.is_none_or(|b| d < b.0) {
            best = Some((d, i, facing, w));
        }
    }
    // Left out: an edge or the near plane's cut at or in front of the surface seen.
    if best.map_or(f32::INFINITY, |b| b.0) >= nearest_edge - 1e-4 {
        return if nearest_edge.is_finite() {
            Err(())
        } else {
            Ok(None)
        };
    }
    Ok(best.map(|(_, i, f, w)| (i, f, w)))
}

/// The expected 8-bit pixel of triangle `t` seen with `facing` at weights `w`.
fn expected(scene: &Scene, t: &WorldTri, facing: Facing, w: [f32; 3]) -> [u8; 3] {
    let lighting = scene.lighting();
    let materials = &scene.objects[t.object].materials;
    let color = |p: Vec3, n: Vec3| lighting.color_at(materials, p, n.normalize(), facing);
    let at = |v: [Vec3; 3]| v[0] * w[0] + v[1] * w[1] + v[2] * w[2];
    let c = match scene.shading {
        specula::scene::ShadingMode::Phong => color(at(t.p), at(t.n)),
        specula::scene::ShadingMode::Gouraud => {
            let c: [Vec3; 3] = std::array::from_fn(|i| color(t.p[i], t.n[i]));
            at(c)
        }
        specula::scene::ShadingMode::Flat => {
            let centroid = (t.p[0] + t.p[1] + t.p[2]) / 3.0;
            color(centroid, (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]))
        }
    };
    quantize_rgb(c, scene.image.srgb)
}

/// What the pixel `(x, y)` shows for the reference: its center's hit, when every sample of
/// `pattern` sees the same triangle (or the background) with the same facing, none of them
/// near an edge; `Err(())` to leave the pixel out. A multisampled pixel of one triangle is
/// shaded at its center, as without multisampling.
#[allow(
    clippy::result_unit_err,
    reason = "a test helper: Err is 'leave this pixel out'"
)]
fn trace_pixel(
    scene: &Scene,
    tris: &[WorldTri],
    pattern: SamplePattern,
    (x, y): (usize, usize),
) -> Result<Option<(usize, Facing, [f32; 3])>, ()> {
    let at = |[sx, sy]: [f32; 2]| trace(scene, tris, (x as f32 + sx, y as f32 + sy));
    let center = at([0.5, 0.5])?;
    let key = |h: &Option<(usize, Facing, [f32; 3])>| h.map(|(i, f, _)| (i, f));
    for s in 0..pattern.count() {
        if key(&at(pattern.position(s))?) != key(&center) {
            return Err(());
        }
    }
    Ok(center)
}

#[test]
fn every_mode_lights_both_faces_like_the_reference() {
    every_mode_like_the_reference(1);
}

/// The same with 4 samples per pixel: a pixel whose samples all see one triangle is that
/// triangle shaded at the pixel center.
#[test]
fn every_mode_lights_both_faces_like_the_reference_multisampled() {
    every_mode_like_the_reference(4);
}

fn every_mode_like_the_reference(samples: u32) {
    let pattern = SamplePattern::new(samples).unwrap();
    let mut report = Vec::new();
    for (name, base) in [("tube", TUBE), ("cut sphere", CUT_SPHERE)] {
        for shading in ["phong", "gouraud", "flat"] {
            for two_sided in [false, true] {
                for cull in ["none", "back", "front"] {
                    for specular in ["blinn", "phong"] {
                        let text = base.replace(
                            "[lighting]\n",
                            &format!(
                                "[lighting]\nshading = \"{shading}\"\ntwo_sided = {two_sided}\ncull = \"{cull}\"\nspecular = \"{specular}\"\n"
                            ),
                        ).replace("[image]\n", &format!("[image]\nsamples = {samples}\n"));
                        let s = scene(&text);
                        let tris = world_triangles(&s);
                        let image = render_default(&s).image.to_framebuffer();
                        let bg = quantize_rgb(s.image.background, s.image.srgb);
                        let (mut checked, mut back, mut worst) = (0, 0, 0);
                        for y in 0..s.image.height as usize {
                            for x in 0..s.image.width as usize {
                                let Ok(hit) = trace_pixel(&s, &tris, pattern, (x, y)) else {
                                    continue;
                                };
                                let want = match hit {
                                    None => bg,
                                    Some((i, facing, w)) => {
                                        back += usize::from(facing == Facing::Back);
                                        expected(&s, &tris[i], facing, w)
                                    }
                                };
                                let got = image.pixel(x, y).unwrap();
                                let d = channel_diff(got, want);
                                worst = worst.max(d);
                                assert!(
                                    d <= 2,
                                    "{name}, {samples}x, {shading}, two_sided {two_sided}, cull {cull}, {specular}: pixel ({x}, {y}) is {got:?}, expected {want:?} ({hit:?})"
                                );
                                checked += 1;
                            }
                        }
                        let pixels = (s.image.width * s.image.height) as usize;
                        // Multisampled, a pixel is left out when any sample is near an
                        // edge: those within half a pixel of one.
                        let share = if samples == 1 { 7 } else { 5 };
                        assert!(
                            checked * 10 > pixels * share,
                            "{name}, {samples}x: {checked} of {pixels} checked"
                        );
                        // Back faces show wherever they are not culled.
                        assert_eq!(
                            back > 50,
                            cull != "back",
                            "{name}, cull {cull}: {back} back-face pixels checked"
                        );
                        report.push((name, shading, two_sided, cull, specular, worst));
                    }
                }
            }
        }
    }
    assert_eq!(report.len(), 72);
}

/// Gouraud back faces take the back material's colors, not the front colors lit with the
/// outward normal (which look dark inside the tube).
#[test]
fn gouraud_back_faces_show_their_back_colors() {
    let text = TUBE.replace(
        "[lighting]\n",
        "[lighting]\nshading = \"gouraud\"\ntwo_sided = true\n",
    );
    let s = scene(&text);
    let tris = world_triangles(&s);
    let image = render_default(&s).image.to_framebuffer();
    let mut yellow = 0;
    for y in 0..s.image.height as usize {
        for x in 0..s.image.width as usize {
            if let Ok(Some((_, Facing::Back, _))) =
                trace(&s, &tris, (x as f32 + 0.5, y as f32 + 0.5))
            {
                let [r, g, b] = image.pixel(x, y).unwrap();
                // The back material is yellow: red and green well above blue.
                assert!(r > b + 30 && g > b + 20, "({x}, {y}): {:?}", [r, g, b]);
                yellow += 1;
            }
        }
    }
    assert!(yellow > 100, "{yellow} back-face pixels");
}
