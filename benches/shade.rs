//! The shading stage alone: the scalar reference kernel against the SIMD kernels (`simd`: the
//! fastest this CPU runs, 16 lanes with AVX-512; `simd8`: the 8-lane kernel every x86-64
//! runs), for 1, 4 and 8 point lights (per-pixel Blinn-Phong, attenuated, as in the perf
//! scenes).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use specula::lighting::{Light, LightModel, LightSource, Lighting, Material, MaterialPair, Viewer};
use specula::pipeline::resolve::Segment;
use specula::pipeline::shade::ShadeContext;
use specula::render::Kernel;
use specula::simd::{LANES, Vec3x8};

/// `count` attenuated point lights around the scene, like the perf scenes' four.
fn lights(count: usize) -> Vec<Light> {
    (0..count)
        .map(|i| {
            let a = i as f32 * 2.4;
            Light {
                source: LightSource::Point(Vec3::new(5.0 * a.cos(), 3.0 * a.sin(), 6.0)),
                diffuse: Vec3::new(0.5, 0.45, 0.4),
                specular: Vec3::splat(0.6),
                attenuation: Vec3::new(1.0, 0.01, 0.002),
                ..Light::default()
            }
        })
        .collect()
}

fn context(count: usize) -> ShadeContext {
    let lighting = Lighting {
        model: LightModel {
            global_ambient: Vec3::splat(0.05),
            ..LightModel::default()
        },
        lights: lights(count),
        viewer: Viewer {
            eye: Vec3::new(0.0, 0.0, 10.0),
            backward: Vec3::Z,
        },
    };
    let material = Material {
        emission: Vec3::ZERO,
        ambient: Vec3::new(0.2, 0.05, 0.05),
        diffuse: Vec3::new(0.8, 0.2, 0.2),
        specular: Vec3::splat(0.8),
        shininess: 40.0,
    };
    ShadeContext::new(lighting, vec![MaterialPair::both(material)], false)
}

/// Segments of a sphere's visible hemisphere: positions and radial normals.
fn segments(count: usize) -> Vec<Segment> {
    (0..count)
        .map(|s| {
            let pts: [Vec3; LANES] = std::array::from_fn(|i| {
                let k = (s * LANES + i) as f32;
                let (u, v) = ((k * 0.618_034).fract(), (k * 0.000_37).fract());
                let (t, f) = (0.2 + 1.2 * u, -1.2 + 2.4 * v);
                Vec3::new(t.sin() * f.sin(), t.cos(), t.sin() * f.cos())
            });
            Segment {
                mask: 0xff,
                a: Vec3x8::from_vecs(pts),
                b: Vec3x8::from_vecs(pts),
                sides: [0; LANES],
            }
        })
        .collect()
}

fn shade(c: &mut Criterion) {
    let segs = segments(4096);
    let mut group = c.benchmark_group("shade");
    group.throughput(Throughput::Elements((segs.len() * LANES) as u64));
    for lights in [1usize, 4, 8] {
        let ctx = context(lights);
        for (name, kernel) in [
            ("scalar", Kernel::Scalar),
            ("simd", Kernel::Simd),
            ("simd8", Kernel::Simd8),
        ] {
            group.bench_with_input(
                BenchmarkId::new(name, format!("{lights}_lights")),
                &segs,
                |b, segs| {
                    let mut out = vec![[0u32; LANES]; segs.len()];
                    b.iter(|| {
                        // A tile row at a time, as the renderer does.
                        for (s, o) in segs.chunks(8).zip(out.chunks_mut(8)) {
                            ctx.shade_segments(kernel, std::hint::black_box(s), o);
                        }
                        out[7][3]
                    });
                },
            );
        }
    }
    group.finish();
}

/// The SIMD kernel on both cores: each thread shades the one-thread benchmark's segments
/// (read-only and shared, so each core keeps its own cached copy: the same L2-resident
/// working set per core) into its own output, `REPEAT` times per iteration so that waking
/// the second worker is a small part of an iteration. On a KVM guest a sleeping worker can
/// take 0.2-0.4 ms to wake, which at 4 repeats (about 0.85 ms per side) held two threads to
/// 1.1-1.4x one; at 64 it is at most 3% (docs/decisions.md, D39).
fn shade_two_threads(c: &mut Criterion) {
    const REPEAT: usize = 64;
    let segs = segments(4096);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let mut group = c.benchmark_group("shade_2_threads");
    group.throughput(Throughput::Elements(
        (2 * REPEAT * segs.len() * LANES) as u64,
    ));
    for lights in [1usize, 4, 8] {
        let ctx = context(lights);
        for (name, kernel) in [("simd", Kernel::Simd), ("simd8", Kernel::Simd8)] {
            let work = |out: &mut Vec<[u32; LANES]>| {
                for _ in 0..REPEAT {
                    for (s, o) in segs.chunks(8).zip(out.chunks_mut(8)) {
                        ctx.shade_segments(kernel, std::hint::black_box(s), o);
                    }
                }
                out[7][3]
            };
            group.bench_function(BenchmarkId::new(name, format!("{lights}_lights")), |b| {
                let mut a = vec![[0u32; LANES]; segs.len()];
                let mut b2 = vec![[0u32; LANES]; segs.len()];
                b.iter(|| pool.install(|| rayon::join(|| work(&mut a), || work(&mut b2))));
            });
        }
    }
    group.finish();
}

criterion_group!(benches, shade, shade_two_threads);
criterion_main!(benches);
