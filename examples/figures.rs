//! Makes the README's pictures with the library API:
//!
//! ```sh
//! cargo run --release --example figures            # writes docs/images/*.png and .svg
//! ```
//!
//! - `default.png`: the embedded default scene;
//! - `overlay.png`: `examples/overlay.toml`, with its vector overlays, at 4 samples per
//!   pixel (`--samples 4`), as every picture of a render here;
//! - `diagram.png` / `diagram.svg`: the textbook figure with the relations filled in;
//! - `diagram_tir.png`: the same from inside glass, past the critical angle;
//! - the gallery of formula surfaces: each `examples/NAME.toml` of the named surfaces ([`NAMED`]) at 200x150, 4
//!   samples per pixel (`NAME.png`).

use std::path::Path;

use specula::diagram::{DiagramSpec, render_png, render_svg};
use specula::framebuffer::Framebuffer;
use specula::overlay::draw_overlays;
use specula::render::Kernel;
use specula::render::{RenderOptions, StageTimes, prepare, render};
use specula::scene::Scene;
use specula::scene::formula::NAMED;

fn save_pixmap(pixmap: &tiny_skia::Pixmap, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let mut image = Framebuffer::filled(pixmap.width() as usize, pixmap.height() as usize, [0; 3]);
    for (dst, px) in image.pixels_mut().chunks_exact_mut(3).zip(pixmap.pixels()) {
        let c = px.demultiply();
        dst.copy_from_slice(&[c.red(), c.green(), c.blue()]);
    }
    image.write_png(path)?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/images");
    std::fs::create_dir_all(&out)?;

    // The default scene, as `specula render -o demo.png` draws it.
    let scene = Scene::default_scene();
    let frame = render(&scene, &RenderOptions::default());
    frame.image.write_png(&out.join("default.png"))?;
    println!(
        "default.png: {} pixels shaded in {:.1} ms",
        frame.stats.pixels_shaded,
        frame.stats.times.total.as_secs_f64() * 1e3
    );

    // A render with overlays, as `specula render examples/overlay.toml --samples 4 -o
    // overlay.png` draws it.
    let mut scene =
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/overlay.toml"))?;
    scene.image.samples = 4;
    let frame = render(&scene, &RenderOptions::default());
    let mut image = frame.image.to_framebuffer();
    let prepared = prepare(&scene, Kernel::Simd, &mut StageTimes::default());
    let drawn = draw_overlays(&scene, &prepared, Kernel::Simd, &mut image)?;
    image.write_png(&out.join("overlay.png"))?;
    for (i, o) in drawn.overlays.iter().enumerate() {
        if let Some((theta, alpha)) = o.angles {
            println!(
                "overlay {i}: p = {:.3}, theta = {theta:.1} deg, alpha = {alpha:.1} deg",
                o.p
            );
        }
    }

    // The gallery, as `specula render examples/NAME.toml --width 200 --height 150 --samples 4`.
    for name in NAMED {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("examples/{name}.toml"));
        let mut scene = Scene::load(&path)?;
        scene.set_size(Some(200), Some(150))?;
        scene.image.samples = 4;
        let frame = render(&scene, &RenderOptions::default());
        frame.image.write_png(&out.join(format!("{name}.png")))?;
    }

    // The textbook figure, as `specula diagram -o diagram.png --equations --svg diagram.svg`.
    let spec = DiagramSpec {
        equations: true,
        ..DiagramSpec::default()
    };
    save_pixmap(&render_png(&spec)?, &out.join("diagram.png"))?;
    std::fs::write(out.join("diagram.svg"), render_svg(&spec)?)?;
    let tir = DiagramSpec {
        light_angle_deg: 55.0,
        view_angle_deg: -35.0,
        eta_l: 1.5,
        eta_t: 1.0,
        width: 640,
        height: 480,
        ..DiagramSpec::default()
    };
    save_pixmap(&render_png(&tir)?, &out.join("diagram_tir.png"))?;
    println!("wrote {}", out.display());
    Ok(())
}
