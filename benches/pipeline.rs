//! One group per stage of the pipeline, plus whole frames.
//!
//! Scenes: `benches/scenes/perf_*.toml`, copies of the llvmpipe harness's perf scenes (7 x 4
//! spheres and a back quad filling a 1920x1080 frame, 4 attenuated point lights, per-pixel
//! Blinn-Phong), with about 10k, 100k and 1M triangles.
//!
//! ```sh
//! cargo bench --bench pipeline              # everything
//! cargo bench --bench pipeline -- frame/    # whole frames only
//! cargo bench --bench pipeline -- multisample  # 1, 4, 8 and 16 samples per pixel
//! ```

use std::path::Path;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use specula::pipeline::raster::TileSamples;
use specula::pipeline::resolve::PlaneCache;
use specula::render::Kernel;
use specula::render::{
    Isa, RenderOptions, Renderer, StageTimes, prepare, setup_stage, vertex_stage,
};
use specula::scene::Scene;

fn load(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("benches/scenes")
        .join(format!("{name}.toml"));
    Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

const SCENES: [&str; 3] = ["perf_10k", "perf_100k", "perf_1m"];

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// Vertex transform, projection and outcodes (the clip test), on both cores.
fn vertex_clip(c: &mut Criterion) {
    let mut g = c.benchmark_group("vertex+clip");
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    for name in SCENES {
        let scene = load(name);
        g.throughput(Throughput::Elements(scene.triangle_count() as u64));
        g.bench_function(name, |b| {
            b.iter(|| vertex_stage(&scene, Kernel::Simd).vertices.clip.len())
        });
    }
    g.finish();
}

/// Clipping, triangle setup and binning, on both cores.
fn setup_bin(c: &mut Criterion) {
    let mut g = c.benchmark_group("setup+bin");
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    for name in SCENES {
        let scene = load(name);
        let stage = vertex_stage(&scene, Kernel::Simd);
        g.throughput(Throughput::Elements(scene.triangle_count() as u64));
        g.bench_function(name, |b| b.iter(|| setup_stage(&scene, &stage).len()));
    }
    g.finish();
}

/// Rasterizing every tile of the frame (depth test and triangle ids), one core, compiled as a
/// frame runs it (`Isa::Detect`).
fn raster(c: &mut Criterion) {
    let mut g = c.benchmark_group("raster");
    g.sample_size(15).measurement_time(Duration::from_secs(4));
    for name in SCENES {
        let scene = load(name);
        let prepared = prepare(&scene, Kernel::Simd, &mut StageTimes::default());
        let mut buffers = prepared.tile_buffers(false);
        g.throughput(Throughput::Elements(scene.triangle_count() as u64));
        g.bench_function(name, |b| {
            b.iter(|| {
                for t in 0..prepared.grid.len() {
                    prepared.raster_as(Isa::Detect, t, &mut buffers);
                }
                buffers.planes[0].depth[0]
            });
        });
    }
    g.finish();
}

/// Resolving and shading every tile of a rasterized 1920x1080 frame (4 lights), one core:
/// the scalar reference against the SIMD kernels (`simd`: 16 lanes where the CPU has
/// AVX-512; `simd8`: 8 lanes), compiled as a frame runs them (`Isa::Detect`).
fn shade_frame(c: &mut Criterion) {
    let mut g = c.benchmark_group("shade_frame");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    let scene = load("perf_100k");
    let prepared = prepare(&scene, Kernel::Simd, &mut StageTimes::default());
    let tiles: Vec<TileSamples> = (0..prepared.grid.len())
        .map(|t| {
            let mut b = prepared.tile_buffers(false);
            prepared.raster(t, &mut b);
            b
        })
        .collect();
    g.throughput(Throughput::Elements(
        (prepared.grid.width * prepared.grid.height) as u64,
    ));
    let mut rgb = vec![0u32; specula::pipeline::raster::TILE_PIXELS];
    let mut cache = PlaneCache::new();
    for (id, kernel) in [
        ("scalar", Kernel::Scalar),
        ("simd", Kernel::Simd),
        ("simd8", Kernel::Simd8),
    ] {
        g.bench_function(BenchmarkId::new(id, "4_lights"), |b| {
            b.iter(|| {
                let mut shaded = 0;
                for (t, buf) in tiles.iter().enumerate() {
                    shaded += prepared.shade_as(Isa::Detect, t, buf, kernel, &mut rgb, &mut cache);
                }
                shaded
            });
        });
    }
    g.finish();
}

/// Frames of `scene` on `pool`, by one renderer that keeps its buffers from frame to frame.
fn bench_renders(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    pool: &rayon::ThreadPool,
    scene: &Scene,
) {
    let mut renderer = Renderer::new();
    g.bench_function(id, |b| {
        b.iter(|| {
            pool.install(|| {
                let frame = renderer.render(scene, &RenderOptions::default());
                let shaded = frame.stats.pixels_shaded;
                renderer.recycle(frame);
                shaded
            })
        });
    });
}

/// Whole frames, from the loaded scene to the finished framebuffer, by resolution, triangle
/// count and thread count.
fn frame(c: &mut Criterion) {
    let mut g = c.benchmark_group("frame");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    let pools = [(1, pool(1)), (2, pool(2))];
    for name in SCENES {
        for (w, h) in [(1280, 720), (1920, 1080), (3840, 2160)] {
            let mut scene = load(name);
            scene.set_size(Some(w), Some(h)).expect("size");
            for (threads, pool) in &pools {
                let id = BenchmarkId::new(format!("{name}/{w}x{h}"), format!("{threads}_threads"));
                bench_renders(&mut g, id, pool, &scene);
            }
        }
    }
    g.finish();
}

/// Multisampled frames: perf_100k at 1920x1080 on 2 threads with 1, 4, 8 and 16 samples per
/// pixel, interleaved in one group, so that the ratios to one sample come from one run.
fn multisample(c: &mut Criterion) {
    let mut g = c.benchmark_group("multisample");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(5))
        .warm_up_time(Duration::from_secs(1));
    let pool = pool(2);
    for samples in [1, 4, 8, 16] {
        let mut scene = load("perf_100k");
        scene.image.samples = samples;
        let id = BenchmarkId::new("perf_100k/2_threads", samples);
        bench_renders(&mut g, id, &pool, &scene);
    }
    g.finish();
}

criterion_group!(
    benches,
    vertex_clip,
    setup_bin,
    raster,
    shade_frame,
    frame,
    multisample
);
criterion_main!(benches);
