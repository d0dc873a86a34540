//! `explain` agrees with itself: in every shading mode the terms it prints are those of the
//! color the pixel shows, on every example scene at many pixels.

use crate::common::{channel_diff, example_scenes, render_default};
use specula::color::quantize_rgb;
use specula::explain::explain_prepared;
use specula::render::Kernel;
use specula::render::{StageTimes, prepare};
use specula::scene::{Scene, ShadingMode};

#[test]
fn explain_shows_what_the_pixel_shows_in_every_mode() {
    let mut counts = [0usize; 3];
    for path in example_scenes() {
        for (m, mode) in [ShadingMode::Phong, ShadingMode::Gouraud, ShadingMode::Flat]
            .into_iter()
            .enumerate()
        {
            let mut scene = Scene::load(&path).unwrap();
            scene.shading = mode;
            let image = render_default(&scene).image.to_framebuffer();
            let prepared = prepare(&scene, Kernel::Simd, &mut StageTimes::default());
            let (w, h) = (image.width(), image.height());
            for (gx, gy) in (1..16).flat_map(|gx| (1..12).map(move |gy| (gx, gy))) {
                let (x, y) = (w * gx / 16, h * gy / 12);
                let e =
                    explain_prepared(&scene, &prepared, x, y, Kernel::Simd, (1.0, 1.5)).unwrap();
                let at = format!("{} {mode:?} ({x}, {y})", path.display());
                assert_eq!(Some(e.rgb8), image.pixel(x, y), "{at}: explain's rgb8");
                let Some(s) = &e.surface else { continue };
                let srgb = scene.image.srgb;
                // A multisampled edge pixel is the mean of its shares (the surface explained is
                // the share of the most samples, its center possibly off its triangle).
                let edge = e.shares.len() > 1;
                let shown = match (mode, &s.gouraud) {
                    _ if edge => e.mean_color().unwrap(),
                    (ShadingMode::Gouraud, Some(g)) => {
                        let sum: f32 = g.weights.iter().sum();
                        assert!((sum - 1.0).abs() < 1e-4, "{at}: weights {:?}", g.weights);
                        assert!(
                            g.weights.iter().all(|&w| w > -1e-3),
                            "{at}: {:?}",
                            g.weights
                        );
                        g.color()
                    }
                    (ShadingMode::Gouraud, None) => panic!("{at}: no vertex colors"),
                    (_, Some(_)) => panic!("{at}: vertex colors outside Gouraud shading"),
                    _ => s.shading.color,
                };
                let d = channel_diff(quantize_rgb(shown, srgb), e.rgb8);
                assert!(d <= 1, "{at}: explained {shown:?}, pixel {:?}", e.rgb8);
                let json = e.to_json(&scene);
                assert_eq!(
                    json.get("gouraud").is_some(),
                    mode == ShadingMode::Gouraud,
                    "{at}"
                );
                let text = e.to_text(&scene);
                let says = match mode {
                    ShadingMode::Phong => "the pixel shows the equation at its surface point",
                    ShadingMode::Gouraud => "interpolates its triangle's vertex colors",
                    ShadingMode::Flat => "the equation at the face's centroid",
                };
                assert!(text.contains(says), "{at}: {text}");
                counts[m] += 1;
            }
        }
    }
    assert!(
        counts.iter().all(|&c| c > 500),
        "surface pixels per mode: {counts:?}"
    );
}

/// With the scalar kernel the pixel is the reference itself: per-pixel and flat shading's
/// explained color quantizes to exactly the written pixel, Gouraud's interpolation to within
/// 1/255.
#[test]
fn with_the_scalar_kernel_explain_is_exact() {
    let mut checked = 0;
    for path in example_scenes() {
        for mode in [ShadingMode::Phong, ShadingMode::Gouraud, ShadingMode::Flat] {
            let mut scene = Scene::load(&path).unwrap();
            scene.shading = mode;
            let prepared = prepare(&scene, Kernel::Scalar, &mut StageTimes::default());
            let (w, h) = (scene.image.width as usize, scene.image.height as usize);
            for (gx, gy) in (1..10).flat_map(|gx| (1..8).map(move |gy| (gx, gy))) {
                let (x, y) = (w * gx / 10, h * gy / 8);
                let e =
                    explain_prepared(&scene, &prepared, x, y, Kernel::Scalar, (1.0, 1.5)).unwrap();
                let Some(s) = &e.surface else { continue };
                let at = format!("{} {mode:?} ({x}, {y})", path.display());
                let srgb = scene.image.srgb;
                if e.shares.len() > 1 {
                    // A multisampled edge pixel: the mean of its shares, quantized once.
                    let mean = quantize_rgb(e.mean_color().unwrap(), srgb);
                    assert!(
                        channel_diff(mean, e.rgb8) <= 1,
                        "{at}: {mean:?} vs {:?}",
                        e.rgb8
                    );
                    checked += 1;
                    continue;
                }
                match &s.gouraud {
                    Some(g) => {
                        let d = channel_diff(quantize_rgb(g.color(), srgb), e.rgb8);
                        assert!(d <= 1, "{at}: {:?} vs {:?}", g.color(), e.rgb8);
                    }
                    None => assert_eq!(quantize_rgb(s.shading.color, srgb), e.rgb8, "{at}"),
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 500, "{checked} surface pixels");
}

#[test]
fn gouraud_json_carries_the_vertex_colors_and_weights() {
    let path = example_scenes()
        .into_iter()
        .find(|p| p.ends_with("two_sided.toml"))
        .unwrap();
    let mut scene = Scene::load(&path).unwrap();
    scene.shading = ShadingMode::Gouraud;
    let prepared = prepare(&scene, Kernel::Simd, &mut StageTimes::default());
    let e = explain_prepared(&scene, &prepared, 300, 200, Kernel::Simd, (1.0, 1.5)).unwrap();
    let v = e.to_json(&scene);
    let g = &v["gouraud"];
    let colors = g["vertex_colors"].as_array().unwrap();
    let weights: Vec<f64> = g["weights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_f64().unwrap())
        .collect();
    assert_eq!((colors.len(), weights.len()), (3, 3));
    // The pixel, inside the tube, shows the back material's colors interpolated.
    let c: Vec<f64> = (0..3)
        .map(|k| {
            (0..3)
                .map(|i| colors[i][k].as_f64().unwrap() * weights[i])
                .sum::<f64>()
        })
        .collect();
    let rgb8: Vec<f64> = v["rgb8"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_f64().unwrap())
        .collect();
    for k in 0..3 {
        assert!(
            (c[k].clamp(0.0, 1.0) * 255.0 - rgb8[k]).abs() <= 1.5,
            "{c:?} vs {rgb8:?}"
        );
    }
    assert_eq!(v["facing"], "back");
    assert!(rgb8[0] > 100.0, "yellow inside: {rgb8:?}");
}
