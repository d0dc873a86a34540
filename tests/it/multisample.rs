//! Multisample anti-aliasing: each sample's coverage by the fill rule at its standard
//! position, one shade per (pixel, triangle), the pixel the mean of its samples; the same
//! image on any number of threads; `explain` lists what covers an edge pixel.

use crate::common::{render_with, scene, specula, stderr, temp_dir, write};
use specula::explain::explain_prepared;
use specula::pipeline::samples::SamplePattern;
use specula::render::{Kernel, RenderOptions, StageTimes, prepare, render};
use specula::scene::Scene;

/// Where the straight edges of [`edge_scene`] lie on screen: the quad covers `x > EDGE_X`
/// and `y > EDGE_Y` (pixels, y down), away from every sample position of every pattern
/// (multiples of 1/16 pixel) by far more than the snapping to 1/256 pixel moves them.
const EDGE_X: f32 = 20.3;
const EDGE_Y: f32 = 12.7;

/// A white emissive quad (no lights, black background) whose left edge is the vertical
/// line `x = EDGE_X` and whose top edge is `y = EDGE_Y` of a 64 x 64 image, `samples` per
/// pixel. With a 90 degree field of view at distance 1, pixel `x` is world `(x - 32) / 32`.
fn edge_scene(samples: u32) -> Scene {
    let dir = temp_dir(&format!("edge-{samples}"));
    let (x0, y0) = ((EDGE_X - 32.0) / 32.0, (32.0 - EDGE_Y) / 32.0);
    write(
        &dir,
        "quad.obj",
        &format!("v {x0} -2 0\nv 2 -2 0\nv 2 {y0} 0\nv {x0} {y0} 0\nf 1 2 3 4\n"),
    );
    let text = format!(
        "[image]\nwidth = 64\nheight = 64\nsamples = {samples}\n\
         [camera]\neye = [0.0, 0.0, 1.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 90.0\n\
         [materials.white]\nemission = [1.0, 1.0, 1.0]\nambient = [0.0, 0.0, 0.0]\n\
         diffuse = [0.0, 0.0, 0.0]\nspecular = [0.0, 0.0, 0.0]\n\
         [[objects]]\nmesh = \"{}\"\nmaterial = \"white\"\n",
        dir.join("quad.obj").display()
    );
    let s = scene(&text);
    std::fs::remove_dir_all(&dir).unwrap();
    s
}

/// A pixel next to a straight edge holds exactly the samples of the pattern that lie on the
/// quad's side of it, and its value is that fraction of white: `round(255 k / N)`.
#[test]
fn straight_edges_give_each_pixel_its_share_of_the_samples() {
    for n in [1u32, 4, 8, 16] {
        let pattern = SamplePattern::new(n).unwrap();
        let s = edge_scene(n);
        let frame = render_with(&s, Kernel::Simd, true);
        let coverage = frame.coverage.as_ref().unwrap();
        let image = frame.image.to_framebuffer();
        let n = n as usize;
        let mut partial = 0;
        for y in 0..64 {
            for x in 0..64 {
                let inside: Vec<bool> = (0..n)
                    .map(|k| {
                        let [sx, sy] = pattern.position(k);
                        x as f32 + sx > EDGE_X && y as f32 + sy > EDGE_Y
                    })
                    .collect();
                let i = (y * 64 + x) * n;
                for (k, &want) in inside.iter().enumerate() {
                    assert_eq!(
                        coverage[i + k],
                        u16::from(want),
                        "{n}x: sample {k} of pixel ({x}, {y})"
                    );
                }
                let covered = inside.iter().filter(|&&b| b).count();
                partial += usize::from(covered > 0 && covered < n);
                let v = (covered as f32 / n as f32 * 255.0).round() as u8;
                assert_eq!(
                    image.pixel(x, y).unwrap(),
                    [v; 3],
                    "{n}x: pixel ({x}, {y}) holds {covered} samples"
                );
            }
        }
        // The edge column and row (and their corner) are partly covered, once sampled.
        assert_eq!(partial, if n == 1 { 0 } else { 63 - 20 + 63 - 12 + 1 });
    }
    // The 4x pattern: column 20 holds the samples at x = 0.375, 0.875 and 0.625 (3 of 4),
    // row 12 the one at y = 0.875.
    let frame = render_with(&edge_scene(4), Kernel::Simd, false);
    let image = frame.image.to_framebuffer();
    assert_eq!(image.pixel(20, 40).unwrap(), [191; 3]);
    assert_eq!(image.pixel(40, 12).unwrap(), [64; 3]);
}

/// The shading mode a scene file names `name`.
fn shading_mode(name: &str) -> specula::scene::ShadingMode {
    match name {
        "phong" => specula::scene::ShadingMode::Phong,
        "gouraud" => specula::scene::ShadingMode::Gouraud,
        _ => specula::scene::ShadingMode::Flat,
    }
}

/// Multisampled frames are the same bytes on 1, 2 and 3 threads, in every shading mode.
#[test]
fn multisampled_images_do_not_depend_on_the_thread_count() {
    for (samples, shading) in [(4, "phong"), (8, "gouraud"), (16, "flat")] {
        let mut s = Scene::default_scene();
        s.set_size(Some(301), Some(187)).unwrap();
        s.image.samples = samples;
        s.shading = shading_mode(shading);
        let frame = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| render(&s, &RenderOptions::default()))
                .image
                .to_framebuffer()
        };
        let one = frame(1);
        assert_eq!(one, frame(2), "{samples}x {shading}");
        assert_eq!(one, frame(3), "{samples}x {shading}");
        s.image.samples = 1;
        let plain = render(&s, &RenderOptions::default()).image.to_framebuffer();
        assert_ne!(
            one, plain,
            "{samples}x {shading}: multisampling changes the edges"
        );
    }
}

/// Multisampling costs coverage, not shading: a few shades more than pixels, and inside a
/// triangle the pixel is the one-sample pixel (the default scene's interiors: most of its
/// pixels).
#[test]
fn interiors_are_shaded_once_as_without_multisampling() {
    let mut s = Scene::default_scene();
    s.set_size(Some(480), Some(270)).unwrap();
    s.image.samples = 1;
    let plain = render(&s, &RenderOptions::default());
    s.image.samples = 4;
    let four = render(&s, &RenderOptions::default());
    let (a, b) = (plain.image.to_framebuffer(), four.image.to_framebuffer());
    let pixels = 480 * 270;
    let same = (0..270)
        .flat_map(|y| (0..480).map(move |x| (x, y)))
        .filter(|&(x, y)| a.pixel(x, y) == b.pixel(x, y))
        .count();
    assert!(
        same * 100 > pixels * 90,
        "{same} of {pixels} pixels as without samples"
    );
    assert!(same < pixels, "edges change");
    let (p1, p4) = (plain.stats.pixels_shaded, four.stats.pixels_shaded);
    // Once per (pixel, triangle), not per sample: an edge pixel adds one shade per extra
    // triangle (23% more here, a small image of many edges), never one per sample (4x).
    assert!(
        p4 > p1 && p4 * 100 < p1 * 130,
        "{p1} shades at 1x, {p4} at 4x"
    );
}

/// Inside an object, every multisampled pixel lies within the colors around it without
/// multisampling: per channel, within the range of the one-sample pixels of its 3x3
/// neighbourhood, where those nine show one object. (A pixel's triangles are shaded at its
/// center; where the center lies off a triangle at a silhouette, the shading extrapolates,
/// as OpenGL's does without sample shading, and those pixels are left out.) On finely
/// tessellated spheres and a torus, where many pixels hold three triangles, in every
/// shading mode and pattern.
#[test]
fn multisampled_pixels_stay_within_their_neighbourhood() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/overlay.toml");
    for base in [Scene::default_scene(), Scene::load(&path).unwrap()] {
        let objects = object_ids(&base);
        let (w, h) = (base.image.width as usize, base.image.height as usize);
        for shading in ["phong", "gouraud", "flat"] {
            for samples in [4, 8, 16] {
                let mut s = base.clone();
                s.overlays.clear();
                s.shading = shading_mode(shading);
                s.image.samples = 1;
                let plain = render(&s, &RenderOptions::default()).image.to_framebuffer();
                s.image.samples = samples;
                let aa = render(&s, &RenderOptions::default()).image.to_framebuffer();
                let (mut checked, mut outside) = (0, Vec::new());
                for y in 1..h - 1 {
                    for x in 1..w - 1 {
                        let near: Vec<(usize, usize)> =
                            (0..9).map(|k| (x + k % 3 - 1, y + k / 3 - 1)).collect();
                        let id = objects[y * w + x];
                        if id.is_none() || near.iter().any(|&(nx, ny)| objects[ny * w + nx] != id) {
                            continue;
                        }
                        checked += 1;
                        let got = aa.pixel(x, y).unwrap();
                        let colors: Vec<[u8; 3]> = near
                            .iter()
                            .map(|&(nx, ny)| plain.pixel(nx, ny).unwrap())
                            .collect();
                        let off = (0..3).any(|c| {
                            let lo = colors.iter().map(|p| p[c]).min().unwrap();
                            let hi = colors.iter().map(|p| p[c]).max().unwrap();
                            got[c].saturating_add(2) < lo || got[c] > hi.saturating_add(2)
                        });
                        if off {
                            outside.push((x, y));
                        }
                    }
                }
                assert!(checked * 2 > w * h / 4, "{checked} pixels checked");
                assert!(
                    outside.len() * 1000 <= checked,
                    "{shading}, {samples}x: {} of {checked} pixels outside their neighbourhood, first {:?}",
                    outside.len(),
                    &outside[..outside.len().min(5)]
                );
            }
        }
    }
}

/// Which object each pixel of `scene` (one sample) shows: each object emits its own color,
/// nothing is lit.
fn object_ids(scene: &Scene) -> Vec<Option<usize>> {
    let mut s = scene.clone();
    s.image.samples = 1;
    s.image.srgb = false;
    s.image.background = glam::Vec3::ZERO;
    s.lights.clear();
    s.model.global_ambient = glam::Vec3::ZERO;
    s.model.two_sided = false;
    s.shading = specula::scene::ShadingMode::Flat;
    for (i, o) in s.objects.iter_mut().enumerate() {
        let code = glam::Vec3::new((i + 1) as f32 / 255.0, 0.0, 0.0);
        for m in [&mut o.materials.front, &mut o.materials.back] {
            m.emission = code;
        }
    }
    let image = render(&s, &RenderOptions::default()).image.to_framebuffer();
    let (w, h) = (s.image.width as usize, s.image.height as usize);
    (0..w * h)
        .map(|i| {
            let [r, _, _] = image.pixel(i % w, i / w).unwrap();
            (r > 0).then(|| usize::from(r) - 1)
        })
        .collect()
}

/// `explain` on an edge pixel lists every triangle or background share of its samples; the
/// shares' samples add up to the pattern, their weighted mean quantizes to the pixel, and that
/// pixel is the one `render` writes; with one sample there are no shares.
#[test]
fn explain_lists_the_shares_of_an_edge_pixel() {
    for samples in [4u32, 16] {
        let mut s = Scene::default_scene();
        s.set_size(Some(320), Some(180)).unwrap();
        s.image.samples = samples;
        let image = render(&s, &RenderOptions::default()).image.to_framebuffer();
        let prepared = prepare(&s, Kernel::Simd, &mut StageTimes::default());
        let (mut edges, mut backgrounds, mut triangles) = (0, 0, 0);
        for y in (0..180).step_by(3) {
            for x in (0..320).step_by(3) {
                let e = explain_prepared(&s, &prepared, x, y, Kernel::Simd, (1.0, 1.5)).unwrap();
                assert_eq!(e.samples, samples);
                assert_eq!(Some(e.rgb8), image.pixel(x, y), "({x}, {y})");
                let total: u32 = e.shares.iter().map(|sh| sh.samples).sum();
                assert_eq!(total, samples, "({x}, {y}): {:?}", e.shares);
                let mean = e.mean_color().unwrap();
                let want = specula::color::quantize_rgb(mean, s.image.srgb);
                assert!(
                    crate::common::channel_diff(want, e.rgb8) <= 1,
                    "({x}, {y}): mean {mean} -> {want:?}, rgb8 {:?}",
                    e.rgb8
                );
                if e.shares.len() > 1 {
                    edges += 1;
                    backgrounds += usize::from(e.shares.iter().any(|sh| sh.surface.is_none()));
                    triangles +=
                        usize::from(e.shares.iter().filter(|sh| sh.surface.is_some()).count() > 1);
                    let text = e.to_text(&s);
                    assert!(text.contains(&format!("/{samples} samples")), "{text}");
                    let json = e.to_json(&s);
                    assert_eq!(json["shares"].as_array().unwrap().len(), e.shares.len());
                }
                // The surface explained is the share of the most samples.
                let most = e.shares.iter().map(|sh| sh.samples).max().unwrap();
                let first_most = e.shares.iter().find(|sh| sh.samples == most).unwrap();
                assert_eq!(
                    first_most.surface.as_ref().map(|t| (t.0, t.2)),
                    e.surface.as_ref().map(|t| (t.object.0, t.triangle)),
                    "({x}, {y})"
                );
            }
        }
        assert!(
            edges > 50 && backgrounds > 10 && triangles > 10,
            "{edges} {backgrounds} {triangles}"
        );
    }
    let mut s = Scene::default_scene();
    assert_eq!(s.image.samples, 4, "the default scene is anti-aliased");
    s.image.samples = 1;
    let prepared = prepare(&s, Kernel::Simd, &mut StageTimes::default());
    let e = explain_prepared(&s, &prepared, 480, 270, Kernel::Simd, (1.0, 1.5)).unwrap();
    assert!(e.shares.is_empty() && e.samples == 1);
}

/// `[image] samples` and `--samples` take 1, 4, 8 or 16; anything else is an error naming
/// the key, exit code 2; `--json` reports the count.
#[test]
fn sample_counts_are_validated_and_reported() {
    for bad in ["3", "0", "32", "4.0", "\"4\""] {
        let text = format!("[image]\nsamples = {bad}\n");
        let e = Scene::parse(&text, "s.toml", std::path::Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.toml") && e.contains("samples"), "{bad}: {e}");
        assert!(e.contains("1, 4, 8 or 16"), "{bad}: {e}");
    }
    let o = specula(&["render", "--samples", "3", "-o", "/dev/null"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("1, 4, 8 or 16"), "{}", stderr(&o));
    let dir = temp_dir("samples-json");
    let out = dir.join("a.png");
    let o = specula(&[
        "render",
        "--samples",
        "8",
        "--width",
        "64",
        "--height",
        "48",
        "--json",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["samples"], 8);
    std::fs::remove_dir_all(&dir).unwrap();
}
