//! Rendering tests whose expected pixels come from the spec (the equation at the exact
//! ray-surface hit point, projections computed by hand), not from an earlier render.

use crate::common::{
    channel_diff, hit_plane, pixel_ray, render_default, render_with, scene, temp_dir, write,
};
use glam::Vec3;
use specula::color::quantize_rgb;
use specula::lighting::Facing;
use specula::render::Kernel;

/// Expected 8-bit color of a point on the plane y = 0 (normal +Y, front face) by the
/// reference `shade`.
fn expected_on_floor(s: &specula::scene::Scene, p: Vec3) -> [u8; 3] {
    let lighting = s.lighting();
    let c = lighting.color_at(&s.objects[0].materials, p, Vec3::Y, Facing::Front);
    quantize_rgb(c, s.image.srgb)
}

const FLOOR_MATERIAL: &str = r#"
[materials.floor]
emission = [0.02, 0.0, 0.05]
ambient = [0.2, 0.3, 0.1]
diffuse = [0.6, 0.5, 0.4]
specular = [0.7, 0.7, 0.7]
shininess = 20.0
"#;

#[test]
fn screen_filling_plane_matches_the_equation_at_every_pixel() {
    let text = format!(
        r#"
[image]
width = 160
height = 120
[camera]
eye = [0.3, 4.0, 0.2]
target = [0.3, 0.0, 0.2]
up = [0.0, 0.0, -1.0]
fov_y = 50.0
near = 0.5
far = 20.0
[lighting]
global_ambient = [0.1, 0.1, 0.1]
[[lights]]
direction = [0.3, 1.0, 0.4]
diffuse = [0.9, 0.8, 0.7]
specular = [1.0, 1.0, 1.0]
{FLOOR_MATERIAL}
[[objects]]
mesh = {{ plane = {{ size = 40.0 }} }}
material = "floor"
"#
    );
    let s = scene(&text);
    let frame = render_default(&s);
    let mut worst = 0;
    for y in 0..120 {
        for x in 0..160 {
            let (o, d) = pixel_ray(&s, x, y);
            let p = hit_plane(o, d, Vec3::Y, 0.0).expect("every pixel sees the floor");
            let want = expected_on_floor(&s, p);
            let got = frame.image.pixel(x, y).unwrap();
            worst = worst.max(channel_diff(got, want));
            assert!(
                channel_diff(got, want) <= 1,
                "pixel ({x}, {y}): {got:?} vs {want:?}"
            );
        }
    }
    assert_eq!(frame.stats.pixels_shaded, 160 * 120);
    eprintln!("worst difference {worst}/255");
}

#[test]
fn slanted_plane_is_interpolated_perspective_correctly() {
    // A floor seen at a grazing angle under a point light: positions vary strongly with depth,
    // so affine (screen-linear) interpolation would be far off.
    let text = format!(
        r#"
[image]
width = 200
height = 150
[camera]
eye = [0.0, 1.2, 3.0]
target = [0.0, 0.0, -6.0]
fov_y = 60.0
near = 0.1
far = 60.0
[[lights]]
position = [1.0, 2.0, -2.0]
attenuation = [1.0, 0.1, 0.05]
{FLOOR_MATERIAL}
[[objects]]
mesh = {{ plane = {{ size = 60.0 }} }}
material = "floor"
"#
    );
    let s = scene(&text);
    let frame = render_default(&s);
    let mut checked = 0;
    for y in (0..150).step_by(7) {
        for x in (0..200).step_by(5) {
            let (o, d) = pixel_ray(&s, x, y);
            let Some(p) = hit_plane(o, d, Vec3::Y, 0.0) else {
                continue;
            };
            if p.x.abs() > 29.0 || p.z.abs() > 29.0 || (p - o).length() > 59.0 {
                continue;
            }
            let want = expected_on_floor(&s, p);
            let got = frame.image.pixel(x, y).unwrap();
            assert!(
                channel_diff(got, want) <= 2,
                "pixel ({x}, {y}) at {p:?}: {got:?} vs {want:?}"
            );
            checked += 1;
        }
    }
    assert!(checked > 300, "{checked} samples");
}

#[test]
fn sphere_silhouette_radius_matches_the_projection() {
    let (r, dist, fov, h) = (1.0f32, 6.0f32, 40.0f32, 301usize);
    let text = format!(
        r#"
[image]
width = {h}
height = {h}
[camera]
eye = [0.0, 0.0, {dist}]
fov_y = {fov}
[materials.white]
emission = [1.0, 1.0, 1.0]
ambient = [0.0, 0.0, 0.0]
diffuse = [0.0, 0.0, 0.0]
[[objects]]
mesh = {{ sphere = {{ radius = {r}, slices = 256, stacks = 128 }} }}
material = "white"
rotate = [90.0, 0.0, 0.0]
"#
    );
    let s = scene(&text);
    let frame = render_default(&s);
    // The cone of rays tangent to the sphere has half-angle asin(r / d).
    let expected = (r / dist).asin().tan() / (fov.to_radians() / 2.0).tan() * h as f32 / 2.0;
    let row = h / 2;
    let lit: Vec<usize> = (0..h)
        .filter(|&x| frame.image.pixel(x, row).unwrap() == [255; 3])
        .collect();
    let measured = lit.len() as f32 / 2.0;
    assert!(
        (measured - expected).abs() <= 1.0,
        "radius {measured} vs {expected}"
    );
    let col: Vec<usize> = (0..h)
        .filter(|&y| frame.image.pixel(row, y).unwrap() == [255; 3])
        .collect();
    assert!((col.len() as f32 / 2.0 - expected).abs() <= 1.0);
}

fn two_quads(near_first: bool) -> String {
    let quad = |z: f32, m: &str| {
        format!(
            "[[objects]]\nmesh = {{ plane = {{ size = 2.0 }} }}\nmaterial = \"{m}\"\nrotate = [90.0, 0.0, 0.0]\ntranslate = [{}, 0.0, {z}]\n",
            if m == "near" { 0.5 } else { -0.5 }
        )
    };
    let (a, b) = if near_first {
        (quad(0.5, "near"), quad(-0.5, "far"))
    } else {
        (quad(-0.5, "far"), quad(0.5, "near"))
    };
    format!(
        "[image]\nwidth = 96\nheight = 64\n[camera]\neye = [0.0, 0.0, 5.0]\n\
         [materials.near]\nemission = [1.0, 0.0, 0.0]\nambient = [0.0, 0.0, 0.0]\ndiffuse = [0.0, 0.0, 0.0]\n\
         [materials.far]\nemission = [0.0, 0.0, 1.0]\nambient = [0.0, 0.0, 0.0]\ndiffuse = [0.0, 0.0, 0.0]\n{a}{b}"
    )
}

#[test]
fn nearer_object_wins_in_either_drawing_order() {
    for near_first in [true, false] {
        let s = scene(&two_quads(near_first));
        let frame = render_default(&s);
        let mut overlap = 0;
        for y in 0..64 {
            for x in 0..96 {
                let (o, d) = pixel_ray(&s, x, y);
                let on = |z: f32, cx: f32| {
                    hit_plane(o, d, Vec3::Z, z)
                        .is_some_and(|p| (p.x - cx).abs() < 0.99 && p.y.abs() < 0.99)
                };
                if on(0.5, 0.5) {
                    assert_eq!(frame.image.pixel(x, y).unwrap(), [255, 0, 0], "({x}, {y})");
                    overlap += usize::from(on(-0.5, -0.5));
                }
            }
        }
        assert!(overlap > 100, "the quads overlap on screen: {overlap}");
    }
}

#[test]
fn object_crossing_the_near_plane_shows_its_visible_part() {
    // A floor that extends far behind the camera: most of its triangles cross the near plane
    // or lie behind the eye. Every pixel below the horizon must be the floor.
    let text = r#"
[image]
width = 120
height = 90
[camera]
eye = [0.0, 1.0, 0.0]
target = [0.0, 1.0, -1.0]
fov_y = 60.0
near = 0.5
far = 1000.0
[materials.floor]
emission = [0.0, 1.0, 0.0]
ambient = [0.0, 0.0, 0.0]
diffuse = [0.0, 0.0, 0.0]
[[objects]]
mesh = { plane = { size = 400.0, subdivisions = 4 } }
material = "floor"
"#;
    let s = scene(text);
    let frame = render_default(&s);
    assert!(frame.stats.setup.clipped > 0, "some triangles were cut");
    for y in 0..90 {
        for x in 0..120 {
            let (o, d) = pixel_ray(&s, x, y);
            let floor = hit_plane(o, d, Vec3::Y, 0.0)
                .is_some_and(|p| p.x.abs() < 200.0 && p.z.abs() < 200.0);
            let got = frame.image.pixel(x, y).unwrap();
            // The horizon row may go either way.
            if d.y.abs() < 0.01 {
                continue;
            }
            assert_eq!(got == [0, 255, 0], floor, "pixel ({x}, {y})");
        }
    }
}

/// Coverage counts of a scene, row-major.
fn coverage(text: &str) -> (Vec<u16>, usize, usize) {
    let s = scene(text);
    let frame = render_with(&s, Kernel::Simd, true);
    (
        frame.coverage.unwrap(),
        s.image.width as usize,
        s.image.height as usize,
    )
}

/// Pixels covered by `coarse` whose 8 neighbors are covered too.
fn interior(coarse: &[u16], w: usize, h: usize) -> Vec<bool> {
    let mut out = vec![false; w * h];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            out[y * w + x] = (0..9).all(|k| coarse[(y + k / 3 - 1) * w + x + k % 3 - 1] > 0);
        }
    }
    out
}

#[test]
fn a_finely_tessellated_quad_covers_every_pixel_exactly_once() {
    let quad = |sub: u32, rot: &str| {
        format!(
            "[image]\nwidth = 200\nheight = 160\n[camera]\neye = [0.0, 0.0, 3.2]\n\
             [[objects]]\nmesh = {{ plane = {{ size = 2.0, subdivisions = {sub} }} }}\nrotate = {rot}\n"
        )
    };
    // Axis-aligned: the outline of the fine mesh is exactly the coarse one's.
    let (coarse, w, h) = coverage(&quad(1, "[90.0, 0.0, 0.0]"));
    let (fine, _, _) = coverage(&quad(80, "[90.0, 0.0, 0.0]"));
    assert!(coarse.iter().all(|&c| c <= 1));
    assert_eq!(
        fine, coarse,
        "12800 triangles cover exactly what 2 triangles cover, once"
    );
    assert!(coarse.iter().filter(|&&c| c == 1).count() > 10_000);
    // Tilted and turned: shared edges at all angles.
    let rot = "[70.0, 25.0, 10.0]";
    let (coarse, w2, h2) = coverage(&quad(1, rot));
    let (fine, _, _) = coverage(&quad(60, rot));
    assert_eq!((w2, h2), (w, h));
    assert!(fine.iter().all(|&c| c <= 1), "no pixel drawn twice");
    let inside = interior(&coarse, w, h);
    let cracks = (0..w * h).filter(|&i| inside[i] && fine[i] != 1).count();
    assert_eq!(cracks, 0, "no cracks inside the outline");
    assert!(inside.iter().filter(|&&b| b).count() > 5_000);
}

#[test]
fn a_triangle_fan_covers_every_pixel_exactly_once() {
    // 720 thin triangles around one vertex, from an OBJ file.
    let n = 720;
    let mut obj = String::from("v 0.1 -0.05 0\n");
    for i in 0..n {
        let a = std::f32::consts::TAU * i as f32 / n as f32;
        obj += &format!("v {} {} 0\n", a.cos(), a.sin());
    }
    for i in 0..n {
        obj += &format!("f 1 {} {}\n", i + 2, (i + 1) % n + 2);
    }
    let dir = temp_dir("fan");
    write(&dir, "fan.obj", &obj);
    let text = format!(
        "[image]\nwidth = 180\nheight = 180\n[camera]\neye = [0.0, 0.0, 2.6]\n\
         [[objects]]\nmesh = \"{}\"\n",
        dir.join("fan.obj").display()
    );
    let (cov, w, h) = coverage(&text);
    assert!(cov.iter().all(|&c| c <= 1), "no pixel drawn twice");
    // Every pixel whose center is well inside the polygon is covered.
    let s = scene(&text);
    let mut inside = 0;
    for y in 0..h {
        for x in 0..w {
            let (o, d) = pixel_ray(&s, x, y);
            let p = hit_plane(o, d, Vec3::Z, 0.0).unwrap();
            if p.truncate().length() < 0.98 {
                inside += 1;
                assert_eq!(cov[y * w + x], 1, "pixel ({x}, {y})");
            }
        }
    }
    assert!(inside > 15_000);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn empty_scene_renders_the_background() {
    let s = scene("[image]\nwidth = 70\nheight = 30\nbackground = [0.2, 0.4, 1.0]\n");
    let frame = render_default(&s);
    for y in 0..30 {
        for x in 0..70 {
            assert_eq!(frame.image.pixel(x, y).unwrap(), [51, 102, 255]);
        }
    }
    assert_eq!(frame.stats.pixels_shaded, 0);
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let dir = temp_dir("degenerate");
    // Triangle 1 is real; 2 is collinear; 3 has two identical vertices.
    write(
        &dir,
        "m.obj",
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 2 2 0\nv 3 3 0\nv 4 4 0\nf 1 2 3\nf 4 5 6\nf 1 1 2\n",
    );
    let text = format!(
        "[image]\nwidth = 40\nheight = 40\n[[objects]]\nmesh = \"{}\"\n",
        dir.join("m.obj").display()
    );
    let frame = render_default(&scene(&text));
    assert_eq!(frame.stats.setup.input, 3);
    assert_eq!(frame.stats.setup.degenerate, 2);
    assert_eq!(frame.stats.setup.drawn, 1);
    assert!(frame.stats.pixels_shaded > 0);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn culling_and_two_sided_lighting() {
    // A quad facing away from the camera (its front is -Z).
    let text = |cull: &str, two_sided: bool| {
        format!(
            "[image]\nwidth = 40\nheight = 40\n[camera]\neye = [0.0, 0.0, 3.0]\n\
             [lighting]\ncull = \"{cull}\"\ntwo_sided = {two_sided}\n\
             [[lights]]\ndirection = [0.0, 0.0, 1.0]\n\
             [materials.front]\nambient = [0.0, 0.0, 0.0]\ndiffuse = [1.0, 0.0, 0.0]\n\
             [materials.back]\nambient = [0.0, 0.0, 0.0]\ndiffuse = [0.0, 0.0, 1.0]\n\
             [[objects]]\nmesh = {{ plane = {{ size = 2.0 }} }}\nrotate = [-90.0, 0.0, 0.0]\n\
             material = \"front\"\nback_material = \"back\"\n"
        )
    };
    let center = |t: String| render_default(&scene(&t)).image.pixel(20, 20).unwrap();
    assert_eq!(center(text("back", false)), [0, 0, 0], "culled");
    assert_eq!(
        center(text("front", true)),
        [0, 0, 255],
        "back face, back material, -n faces the light"
    );
    assert_eq!(
        center(text("none", false)),
        [0, 0, 0],
        "one-sided: front material, n away from the light"
    );
}

#[test]
fn gouraud_and_flat_shading_follow_their_definitions() {
    let base = |mode: &str| {
        format!(
            "[image]\nwidth = 120\nheight = 120\n[camera]\neye = [0.0, 0.0, 3.0]\n[lighting]\nshading = \"{mode}\"\n\
             [[lights]]\nposition = [1.0, 1.0, 3.0]\n\
             [materials.m]\ndiffuse = [0.8, 0.8, 0.8]\nspecular = [0.5, 0.5, 0.5]\nshininess = 10.0\n\
             [[objects]]\nmesh = {{ sphere = {{ radius = 1.0, slices = 12, stacks = 6 }} }}\nmaterial = \"m\"\n"
        )
    };
    // Flat: every triangle has one color; the sphere's faces are big, so neighboring pixels
    // inside a face are equal, and a face's color is the equation at its centroid.
    let s = scene(&base("flat"));
    let frame = render_default(&s);
    let mesh = &s.objects[0].mesh;
    let lighting = s.lighting();
    let mut faces_checked = 0;
    for tri in &mesh.triangles {
        let p = tri.map(|i| mesh.positions[i as usize]);
        let c = (p[0] + p[1] + p[2]) / 3.0;
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        if n.z < 0.3 {
            continue;
        }
        // The pixel through the centroid.
        let want = quantize_rgb(
            lighting.color_at(&s.objects[0].materials, c, n, Facing::Front),
            false,
        );
        let ndc = (s.camera.projection(1.0) * s.camera.view()).project_point3(c);
        let (x, y) = (
            ((ndc.x + 1.0) * 60.0) as usize,
            ((1.0 - ndc.y) * 60.0) as usize,
        );
        assert!(
            channel_diff(frame.image.pixel(x, y).unwrap(), want) <= 1,
            "face at {c:?}"
        );
        faces_checked += 1;
    }
    assert!(faces_checked > 10);
    // Gouraud: each pixel is the perspective-correct interpolation of the vertex colors
    // (the equation evaluated at the vertices), found by casting the pixel's ray.
    let s = scene(&base("gouraud"));
    let frame = render_default(&s);
    let mesh = &s.objects[0].mesh;
    let tris: Vec<[Vec3; 3]> = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| mesh.positions[i as usize]))
        .collect();
    let vertex_color = |i: u32| {
        let (p, n) = (mesh.positions[i as usize], mesh.normals[i as usize]);
        lighting.color_at(&s.objects[0].materials, p, n, Facing::Front)
    };
    let mut checked = 0;
    for y in (2..120).step_by(3) {
        for x in (2..120).step_by(3) {
            let (o, d) = pixel_ray(&s, x, y);
            let Some((t, w)) = crate::common::hit_triangles(o, d, &tris) else {
                continue;
            };
            // Skip pixels within a fraction of a pixel of an edge (either triangle may own them).
            if w.iter().any(|&b| b < 0.02) {
                continue;
            }
            let idx = mesh.triangles[t];
            let c = vertex_color(idx[0]) * w[0]
                + vertex_color(idx[1]) * w[1]
                + vertex_color(idx[2]) * w[2];
            let want = quantize_rgb(c, false);
            let got = frame.image.pixel(x, y).unwrap();
            assert!(
                channel_diff(got, want) <= 1,
                "gouraud pixel ({x}, {y}): {got:?} vs {want:?}"
            );
            checked += 1;
        }
    }
    assert!(checked > 300, "{checked}");
}

#[test]
fn objects_without_triangles_between_others_are_harmless() {
    let dir = temp_dir("empty-object");
    write(&dir, "empty.obj", "v 0 0 0\nv 1 0 0\n# no faces\n");
    let text = format!(
        "[image]\nwidth = 64\nheight = 64\n[[objects]]\nmesh = {{ sphere = {{ slices = 8, stacks = 4 }} }}\n\
         [[objects]]\nmesh = \"{}\"\n[[objects]]\nmesh = {{ cube = {{ size = 1.0 }} }}\ntranslate = [1.0, 0.0, 0.0]\n",
        dir.join("empty.obj").display()
    );
    let with_empty = render_default(&scene(&text));
    let without = render_default(&scene(&text.replace(
        &format!(
            "[[objects]]\nmesh = \"{}\"\n",
            dir.join("empty.obj").display()
        ),
        "",
    )));
    assert_eq!(with_empty.stats.setup.input, 48 + 12);
    assert_eq!(
        with_empty.image, without.image,
        "the empty mesh changes nothing"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// An OBJ grid of `n` x `n` cells over the square [-1, 1]^2 in z = 0, its inner vertices
/// moved by up to `jitter` of a cell (at most 0.2, so every cell stays convex), each cell
/// cut along a diagonal chosen by `seed`. Vertices are shared, as a mesh exporter writes them.
fn jittered_grid(n: usize, jitter: f32, seed: u64) -> String {
    let mut state = seed | 1;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let cell = 2.0 / n as f32;
    let mut obj = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let inner = i > 0 && i < n && j > 0 && j < n;
            let (dx, dy) = if inner {
                ((next() * 2.0 - 1.0) * jitter, (next() * 2.0 - 1.0) * jitter)
            } else {
                (0.0, 0.0)
            };
            let x = -1.0 + (i as f32 + dx) * cell;
            let y = -1.0 + (j as f32 + dy) * cell;
            obj += &format!("v {x} {y} 0\n");
        }
    }
    let at = |i: usize, j: usize| j * (n + 1) + i + 1;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            if next() < 0.5 {
                obj += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
            } else {
                obj += &format!("f {a} {b} {d}\nf {b} {c} {d}\n");
            }
        }
    }
    obj
}

/// Coverage of the jittered grid and of the plain square with the same outline, rendered
/// with `camera` and `rotate` at `width` x `height`: no pixel drawn twice, every pixel inside
/// the outline drawn once, and the outline holds more than 2,000 pixels. Returns how
/// many of the fine grid's triangles the near or far plane cut. `tag` keeps the temporary
/// files of tests running side by side apart.
fn check_watertight(
    tag: &str,
    grid: (usize, f32, u64),
    camera: &str,
    rotate: [f32; 3],
    (width, height, samples): (u32, u32, usize),
) -> Result<u64, proptest::test_runner::TestCaseError> {
    let (n, jitter, seed) = grid;
    let dir = temp_dir(&format!("grid-{tag}-{seed:x}"));
    write(&dir, "fine.obj", &jittered_grid(n, jitter, seed));
    write(&dir, "coarse.obj", &jittered_grid(1, 0.0, 0));
    let [rx, ry, rz] = rotate;
    let text = |mesh: &str| {
        format!(
            "[image]\nwidth = {width}\nheight = {height}\nsamples = {samples}\n[camera]\n{camera}\n\
             [lighting]\ncull = \"none\"\n\
             [[objects]]\nmesh = \"{}\"\nrotate = [{rx}, {ry}, {rz}]\n",
            dir.join(mesh).display()
        )
    };
    let (coarse, w, h) = coverage(&text("coarse.obj"));
    let fine_scene = scene(&text("fine.obj"));
    let frame = render_with(&fine_scene, Kernel::Simd, true);
    let fine = frame.coverage.unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    proptest::prop_assert_eq!(fine.len(), w * h * samples);
    proptest::prop_assert!(fine.iter().all(|&c| c <= 1), "a sample drawn twice");
    // Inside: pixels all of whose samples the square covers, with such neighbours; there,
    // every sample of the fine grid is drawn exactly once.
    let coarse: Vec<u16> = coarse
        .chunks(samples)
        .map(|c| *c.iter().min().unwrap())
        .collect();
    let inside = interior(&coarse, w, h);
    let cracks: Vec<usize> = (0..w * h)
        .filter(|&i| inside[i] && fine[i * samples..(i + 1) * samples].iter().any(|&c| c != 1))
        .collect();
    proptest::prop_assert!(
        cracks.is_empty(),
        "{} cracks inside the outline, first at ({}, {})",
        cracks.len(),
        cracks[0] % w,
        cracks[0] / w
    );
    let count = inside.iter().filter(|&&b| b).count();
    proptest::prop_assert!(count > 2_000, "{count} pixels inside");
    Ok(frame.stats.setup.clipped)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(40))]

    /// Watertightness for meshes of every triangle size and shape: a jittered grid (cells
    /// from about 8 pixels down to a fraction of one, slivers included), turned to any angle
    /// and spanning tile boundaries, covers every pixel inside its outline exactly once, and
    /// with 4, 8 or 16 samples per pixel every sample exactly once.
    #[test]
    fn jittered_grids_cover_every_pixel_exactly_once(
        n in 2usize..160,
        jitter in 0.0f32..0.2,
        seed in proptest::prelude::any::<u64>(),
        rx in -55.0f32..55.0,
        ry in -55.0f32..55.0,
        rz in -180.0f32..180.0,
        width in 130u32..300,
        height in 130u32..260,
        distance in 2.6f32..4.0,
        samples in proptest::sample::select(vec![1usize, 1, 4, 8, 16]),
    ) {
        check_watertight(
            "open",
            (n, jitter, seed),
            &format!("eye = [0.0, 0.0, {distance}]"),
            [rx, ry, rz],
            (width, height, samples),
        )?;
    }

    /// The same where the near plane cuts the grid: the triangles it crosses are clipped,
    /// and the new vertices on an edge two triangles share must be the same for both.
    #[test]
    fn jittered_grids_cut_by_the_near_plane_stay_watertight(
        n in 2usize..100,
        jitter in 0.0f32..0.2,
        seed in proptest::prelude::any::<u64>(),
        rx in 45.0f32..75.0,
        rz in -30.0f32..30.0,
        distance in 1.1f32..1.6,
        samples in proptest::sample::select(vec![1usize, 1, 4, 8, 16]),
    ) {
        let clipped = check_watertight(
            "near",
            (n, jitter, seed),
            &format!("eye = [0.0, 0.0, {distance}]\nnear = 1.0"),
            [rx, 0.0, rz],
            (200, 150, samples),
        )?;
        proptest::prop_assert!(clipped > 0, "the near plane cuts the grid");
    }
}

/// The resolve (`resolve_segment`: 8 pixels at once, one SIMD evaluation per distinct
/// triangle, its lanes selected) gives every covered pixel the side of the triangle that won
/// it and the attributes that triangle's planes give at the pixel center one pixel at a time,
/// on segments of several small triangles of three objects, front and back sides, across tile
/// edges and in partial tiles; the plane cache is kept across tiles as a frame keeps it.
#[test]
fn resolved_segments_hold_each_pixels_own_triangle() {
    use specula::pipeline::raster::triangle;
    use specula::pipeline::resolve::{PlaneCache, resolve_segment};
    use specula::pipeline::setup::NO_TRIANGLE;
    use specula::pipeline::tiles::TILE_SIZE;
    use specula::render::{StageTimes, prepare};
    use specula::simd::LANES;
    let s = scene(
        r#"
[image]
width = 200
height = 150
[camera]
eye = [0.0, 0.0, 4.0]
[lighting]
cull = "none"
two_sided = true
[[objects]]
mesh = { sphere = { radius = 1.0, slices = 120, stacks = 60 } }
translate = [-0.5, 0.0, 0.0]
[[objects]]
mesh = { sphere = { radius = 0.6, slices = 40, stacks = 20 } }
translate = [0.7, 0.3, 0.8]
[[objects]]
mesh = { plane = { size = 3.0 } }
rotate = [-90.0, 0.0, 0.0]
translate = [0.0, 0.0, -1.5]
[[objects]]
mesh = { plane = { size = 3.0 } }
rotate = [90.0, 0.0, 0.0]
translate = [0.5, -1.2, -1.0]
"#,
    );
    let prepared = prepare(&s, Kernel::Simd, &mut StageTimes::default());
    let src = prepared.source();
    let mut cache = PlaneCache::new();
    let mut buffers = prepared.tile_buffers(false);
    let (mut pixels, mut mixed, mut partial) = (0u32, 0u32, 0u32);
    let mut sides = std::collections::BTreeSet::new();
    for t in 0..prepared.grid.len() {
        let rect = prepared.tile_rect(t);
        prepared.raster(t, &mut buffers);
        for y in 0..rect.h {
            for x in (0..rect.w).step_by(LANES) {
                let ids = &buffers.planes[0].id[y * TILE_SIZE + x..][..LANES];
                let covered = (0..LANES)
                    .filter(|&i| ids[i] != NO_TRIANGLE)
                    .fold(0u8, |m, i| m | 1 << i);
                let Some(seg) = resolve_segment(&rect, &buffers.planes[0], &src, &mut cache, x, y)
                else {
                    assert_eq!(covered, 0, "tile {t} ({x}, {y}): covered pixels unresolved");
                    continue;
                };
                assert_eq!(seg.mask, covered, "tile {t} ({x}, {y})");
                let distinct: std::collections::BTreeSet<u32> = ids
                    .iter()
                    .copied()
                    .filter(|&id| id != NO_TRIANGLE)
                    .collect();
                mixed += u32::from(distinct.len() > 1);
                partial += u32::from(covered != 0xff);
                for (i, &id) in ids.iter().enumerate().filter(|(_, id)| **id != NO_TRIANGLE) {
                    let (chunk, tri) = triangle(&prepared.chunks, id).expect("a drawn id");
                    let planes = src.shade_tri(chunk, tri);
                    let (px, py) = ((rect.x0 + x + i) as f32 + 0.5, (rect.y0 + y) as f32 + 0.5);
                    let (_, n) = planes.attributes_at(px, py);
                    let p = prepared.rays.at(px, py, planes.w_at(px, py));
                    let at = format!("tile {t} pixel ({px}, {py}), triangle {id:#x}");
                    assert_eq!(seg.sides[i], tri.side, "{at}");
                    assert!(
                        (seg.a.lane(i) - p).length() <= 1e-5 * p.length().max(1.0),
                        "{at}: position {} against {p}",
                        seg.a.lane(i)
                    );
                    // The normal is interpolated unnormalized (divided by `w` only for the
                    // pixel-at-a-time planes); its direction is what shading uses.
                    let (a, b) = (seg.b.lane(i).normalize(), n.normalize());
                    assert!((a - b).length() <= 1e-5, "{at}: normal {a} against {b}");
                    sides.insert(tri.side);
                    pixels += 1;
                }
            }
        }
    }
    assert!(pixels > 12_000, "{pixels} pixels covered");
    assert!(mixed > 800, "{mixed} segments of several triangles");
    assert!(partial > 100, "{partial} partly covered segments");
    assert!(sides.len() >= 4, "sides seen: {sides:?}");
}
