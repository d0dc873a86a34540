//! A fuzzed scene rendered at 64 x 64 with every shading kernel: an image of that size,
//! never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use specula::render::{Kernel, RenderOptions, render};

/// Scenes larger than this are parsed but not rendered, so that a run spends its time on
/// many scenes rather than on a few large meshes.
const MAX_TRIANGLES: usize = 200_000;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let base = std::env::temp_dir().join("specula-fuzz-empty");
    let _ = std::fs::create_dir_all(&base);
    let Ok(mut scene) = specula::scene::Scene::parse(text, "fuzz.toml", &base) else {
        return;
    };
    if scene.triangle_count() > MAX_TRIANGLES || scene.set_size(Some(64), Some(64)).is_err() {
        return;
    }
    let frame = |kernel| {
        let options = RenderOptions {
            kernel,
            ..RenderOptions::default()
        };
        render(&scene, &options).image.to_framebuffer()
    };
    let (simd, simd8) = (frame(Kernel::Simd), frame(Kernel::Simd8));
    assert_eq!((simd.width(), simd.height()), (64, 64));
    assert_eq!((simd8.width(), simd8.height()), (64, 64));
    let _ = frame(Kernel::Scalar);
});
