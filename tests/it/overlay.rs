//! Overlays and explain, checked against geometry computed here (an analytic sphere and
//! plane), not against the renderer's own numbers.

use crate::common::{pixel_ray, scene};
use glam::{Vec2, Vec3};
use specula::draw::vector_color;
use specula::explain::explain;
use specula::overlay::draw_overlays;
use specula::render::Kernel;
use specula::render::{StageTimes, prepare};
use specula::scene::Scene;
use specula::vectors::VectorKind;
use specula::vectors::{halfway, reflect, refract};

const EYE: Vec3 = Vec3::new(0.0, 0.0, 6.0);
const LIGHT: Vec3 = Vec3::new(-4.0, 4.0, 5.0);
const RADIUS: f32 = 1.5;
const PIXEL: (u32, u32) = (118, 86);

fn sphere_scene(vectors: &str, extra: &str) -> String {
    format!(
        r#"
[image]
width = 320
height = 240
[camera]
eye = [{}, {}, {}]
fov_y = 40.0
[[lights]]
position = [{}, {}, {}]
[materials.m]
ambient = [0.05, 0.02, 0.02]
diffuse = [0.35, 0.12, 0.1]
specular = [0.3, 0.3, 0.3]
shininess = 30.0
[[objects]]
mesh = {{ sphere = {{ radius = {RADIUS}, slices = 192, stacks = 96 }} }}
material = "m"
[[overlays]]
pixel = [{}, {}]
vectors = [{vectors}]
length = 70
{extra}
"#,
        EYE.x, EYE.y, EYE.z, LIGHT.x, LIGHT.y, LIGHT.z, PIXEL.0, PIXEL.1
    )
}

/// Renders the scene with its overlays, as `specula render` does.
fn render_with_overlays(
    s: &Scene,
) -> (
    specula::framebuffer::Framebuffer,
    specula::overlay::OverlayResult,
) {
    let frame = crate::common::render_default(s);
    let mut image = frame.image.to_framebuffer();
    let prepared = prepare(s, Kernel::Simd, &mut StageTimes::default());
    let result = draw_overlays(s, &prepared, Kernel::Simd, &mut image).expect("overlays");
    (image, result)
}

/// The expected shading vectors at the overlay's pixel of the analytic sphere.
fn expected(s: &Scene) -> (Vec3, [(VectorKind, Vec3); 6]) {
    let (o, d) = pixel_ray(s, PIXEL.0 as usize, PIXEL.1 as usize);
    // |o + t d| = R
    let b = o.dot(d);
    let c = o.length_squared() - RADIUS * RADIUS;
    let t = -b - (b * b - c).sqrt();
    let p = o + d * t;
    let n = p.normalize();
    let l = (LIGHT - p).normalize();
    let v = (EYE - p).normalize();
    let tr = refract(n, l, 1.0, 1.5).expect("no TIR going into glass");
    (
        p,
        [
            (VectorKind::N, n),
            (VectorKind::L, l),
            (VectorKind::V, v),
            (VectorKind::R, reflect(n, l)),
            (VectorKind::H, halfway(l, v)),
            (VectorKind::T, tr),
        ],
    )
}

fn project(s: &Scene, q: Vec3) -> Vec2 {
    let (w, h) = (s.image.width as f32, s.image.height as f32);
    let ndc = (s.camera.projection(w / h) * s.camera.view()).project_point3(q);
    Vec2::new((ndc.x + 1.0) * 0.5 * w, (1.0 - ndc.y) * 0.5 * h)
}

#[test]
fn each_arrow_tip_is_at_the_projection_of_p_plus_k_vector() {
    let probe = scene(&sphere_scene("\"n\"", ""));
    let (p, vectors) = expected(&probe);
    // k: the world length of 70 pixels at p's depth across the image plane.
    let depth = (p - EYE).dot(-Vec3::Z);
    let k = 70.0 * depth * 2.0 * 20f32.to_radians().tan() / 240.0;
    let p_screen = project(&probe, p);
    let mut checked = 0;
    for (kind, dir) in vectors {
        // v lies along the line of sight: it projects to p itself (drawn as a ring).
        if (project(&probe, p + dir * k) - p_screen).length() < 25.0 {
            continue;
        }
        checked += 1;
        let s = scene(&sphere_scene(&format!("\"{}\"", kind.label()), ""));
        let (image, result) = render_with_overlays(&s);
        let g = &result.overlays[0];
        assert!(
            (g.p - p).length() < 0.01,
            "p from the raster {:?} vs analytic {p:?}",
            g.p
        );
        let want = project(&s, p + dir * k);
        assert!(
            (g.arrows[0].2 - want).length() < 1.0,
            "{kind:?}: geometry tip {:?} vs {want:?}",
            g.arrows[0].2
        );
        // Find the arrow in the picture by its exact color: the pixel of that color farthest
        // from p is the tip.
        let rgb = vector_color(kind).to_color_u8();
        let rgb = [rgb.red(), rgb.green(), rgb.blue()];
        let mut far: Option<(f32, Vec2)> = None;
        for y in 0..image.height() {
            for x in 0..image.width() {
                if image.pixel(x, y) == Some(rgb) {
                    let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    let d = (c - p_screen).length();
                    // Only the arrow: not the legend's swatch in a corner, nor the label's glyphs
                    // (drawn in the same color beyond the tip).
                    let in_label = result
                        .labels
                        .iter()
                        .any(|(_, _, b)| b.expand(1.0).contains_point(c));
                    if d > 1.5 * 70.0 || in_label {
                        continue;
                    }
                    if far.is_none_or(|(fd, _)| d > fd) {
                        far = Some((d, c));
                    }
                }
            }
        }
        let (_, tip) = far.unwrap_or_else(|| panic!("{kind:?}: arrow color not found"));
        assert!(
            (tip - want).length() <= 2.0,
            "{kind:?}: drawn tip {tip:?} vs expected {want:?}"
        );
    }
    assert_eq!(checked, 5, "n, l, r, h and t are long enough on screen");
}

#[test]
fn labels_are_drawn_in_their_colors_and_never_overlap() {
    let s = scene(&sphere_scene(
        "\"n\", \"l\", \"v\", \"r\", \"h\", \"t\"",
        "angles = true",
    ));
    let (image, result) = render_with_overlays(&s);
    assert!(result.labels.len() >= 6, "{:?}", result.labels);
    for (i, (text, rgb, b)) in result.labels.iter().enumerate() {
        let mut near = 0;
        let (x0, y0) = (
            (b.min.x - 3.0).max(0.0) as usize,
            (b.min.y - 3.0).max(0.0) as usize,
        );
        let (x1, y1) = ((b.max.x + 3.0) as usize, (b.max.y + 3.0) as usize);
        for y in y0..y1.min(image.height()) {
            for x in x0..x1.min(image.width()) {
                let px = image.pixel(x, y).unwrap();
                if crate::common::channel_diff(px, *rgb) <= 40 {
                    near += 1;
                }
            }
        }
        assert!(near >= 3, "label `{text}` not drawn in its color at {b:?}");
        for (other, _, ob) in &result.labels[i + 1..] {
            assert!(!b.overlaps(ob), "labels `{text}` and `{other}` overlap");
        }
    }
}

#[test]
fn coincident_r_and_v_give_a_zero_alpha_arc() {
    // A plane facing the camera; the light sits on the line from p along n, as the eye does:
    // l = v = n, so r = v.
    let text = r#"
[image]
width = 121
height = 121
[camera]
eye = [0.0, 0.0, 5.0]
[[lights]]
position = [0.0, 0.0, 3.0]
[[objects]]
mesh = { plane = { size = 4.0 } }
rotate = [90.0, 0.0, 0.0]
[[overlays]]
pixel = [60, 60]
vectors = ["n", "l", "v", "r"]
angles = true
"#;
    let s = scene(text);
    let (_, result) = render_with_overlays(&s);
    let g = &result.overlays[0];
    let (theta, alpha) = g.angles.unwrap();
    assert!(theta < 0.1 && alpha < 0.1, "{theta} {alpha}");
    let arc = g.arcs.iter().find(|a| a.0 == "α").unwrap();
    assert_eq!(
        (arc.1, arc.2),
        (0.0, 0.0),
        "alpha prints 0.0 and its arc has no extent"
    );
}

#[test]
fn total_internal_reflection_draws_no_t() {
    let s = scene(&sphere_scene("\"n\", \"t\"", "eta = [4.0, 1.0]"));
    // Going from eta 4 to 1 the critical angle is asin(1/4) = 14.5 degrees; l is farther off n.
    let (_, vectors) = expected(&s);
    let theta = vectors[0].1.angle_between(vectors[1].1).to_degrees();
    assert!(theta > 18.0, "{theta}");
    let (_, result) = render_with_overlays(&s);
    let g = &result.overlays[0];
    assert!(g.total_internal_reflection);
    assert!(g.arrows.iter().all(|(k, _, _)| *k != VectorKind::T));
    // In air -> glass the same point does transmit.
    let (_, ok) = render_with_overlays(&scene(&sphere_scene("\"n\", \"t\"", "eta = [1.0, 1.5]")));
    assert!(
        ok.overlays[0]
            .arrows
            .iter()
            .any(|(k, _, _)| *k == VectorKind::T)
    );
}

#[test]
fn explain_reports_the_analytic_surface() {
    let s = scene(&sphere_scene("\"n\"", ""));
    let (p, vectors) = expected(&s);
    let e = explain(
        &s,
        PIXEL.0 as usize,
        PIXEL.1 as usize,
        Kernel::Simd,
        (1.0, 1.5),
    )
    .unwrap();
    let t = e.surface.expect("the sphere is there");
    assert!((t.p - p).length() < 0.01);
    assert!((t.shading.n - vectors[0].1).length() < 0.01);
    assert!((t.shading.lights[0].l - vectors[1].1).length() < 0.01);
    assert!((t.shading.v - vectors[2].1).length() < 0.01);
    assert!((t.t[0].unwrap() - vectors[5].1).length() < 0.02);
    let bg = explain(&s, 2, 2, Kernel::Simd, (1.0, 1.5)).unwrap();
    assert!(bg.surface.is_none() && bg.background.is_some());
    assert!(explain(&s, 320, 0, Kernel::Simd, (1.0, 1.5)).is_err());
}

#[test]
fn explain_json_equals_the_rendered_pixel_across_every_example() {
    let dir = crate::common::temp_dir("explain-all");
    let mut compared = 0;
    let mut surfaces = 0;
    for path in crate::common::example_scenes() {
        let out = dir.join("x.png");
        crate::common::specula_ok(&[
            "render",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        // Overlays are drawn over the render; explain reports the shaded pixel.
        let overlay_scene = std::fs::read_to_string(&path)
            .unwrap()
            .contains("[[overlays]]");
        let img = image::open(&out).unwrap().to_rgb8();
        let (w, h) = img.dimensions();
        // A 3 x 3 grid of pixels, off the tile boundaries.
        for (fx, fy) in [
            (1, 1),
            (1, 3),
            (2, 2),
            (3, 1),
            (3, 3),
            (2, 1),
            (1, 2),
            (3, 2),
            (2, 3),
        ] {
            let (x, y) = (w * fx / 4 + 3, h * fy / 4 + 1);
            let o = crate::common::specula_ok(&[
                "explain",
                path.to_str().unwrap(),
                "--pixel",
                &format!("{x},{y}"),
                "--json",
            ]);
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            let rgb8: Vec<u8> = v["rgb8"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_u64().unwrap() as u8)
                .collect();
            let written = img.get_pixel(x, y).0;
            if !overlay_scene {
                assert_eq!(
                    rgb8,
                    written.to_vec(),
                    "{} pixel ({x}, {y})",
                    path.display()
                );
            }
            for key in ["pixel", "background", "rgb8"] {
                assert!(v.get(key).is_some(), "{key}");
            }
            if v["background"] == false {
                surfaces += 1;
                for key in ["p", "n", "v", "facing", "lights", "emission", "color"] {
                    assert!(v.get(key).is_some(), "{key} in {v}");
                }
                for l in v["lights"].as_array().unwrap() {
                    for key in [
                        "l",
                        "d",
                        "attenuation",
                        "r",
                        "h",
                        "t",
                        "ambient",
                        "diffuse",
                        "specular",
                    ] {
                        assert!(l.get(key).is_some(), "{key} in {l}");
                    }
                }
            }
            compared += 1;
        }
    }
    assert!(
        compared >= 20 && surfaces >= 10,
        "{compared} pixels, {surfaces} on surfaces"
    );
    std::fs::remove_dir_all(dir).unwrap();
}
