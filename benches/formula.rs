//! Surfaces from formulas, on two threads: an implicit surface at resolution 128 (2.1 M
//! samples of f, then marching tetrahedra and refinement) and a 512 x 256 parametric grid.
//! Budgets (issue 35): under 0.25 s and under 50 ms.
//!
//! ```sh
//! cargo bench --bench formula
//! ```

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use specula::scene::formula::expr::Formula;
use specula::scene::formula::{Implicit, Parametric};

const GYROID: &str = "sin(pi*x)*cos(pi*y) + sin(pi*y)*cos(pi*z) + sin(pi*z)*cos(pi*x)";
const SPHERE: &str = "x^2 + y^2 + z^2 - 1";

fn two_threads() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a pool of two threads")
}

fn implicit(c: &mut Criterion) {
    let pool = two_threads();
    let mut g = c.benchmark_group("implicit");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Elements(129 * 129 * 129));
    for (name, f, bounds) in [
        ("gyroid", GYROID, [[-1.0; 3], [1.0; 3]]),
        ("sphere", SPHERE, [[-1.3; 3], [1.3; 3]]),
    ] {
        let surface = Implicit {
            f: Formula::parse(f, &["x", "y", "z"]).unwrap(),
            bounds,
            resolution: 128,
        };
        g.bench_function(BenchmarkId::new(name, 128), |b| {
            b.iter(|| pool.install(|| surface.build().unwrap()));
        });
    }
    g.finish();
}

fn parametric(c: &mut Criterion) {
    let pool = two_threads();
    let mut g = c.benchmark_group("parametric");
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements(513 * 257));
    let uv = |t: &str| Formula::parse(t, &["u", "v"]).unwrap();
    let torus = Parametric {
        xyz: [
            uv("(1 + 0.25*sin(u))*sin(v)"),
            uv("0.25*cos(u)"),
            uv("(1 + 0.25*sin(u))*cos(v)"),
        ],
        u: [0.0, std::f64::consts::TAU],
        v: [0.0, std::f64::consts::TAU],
        segments: [512, 256],
    };
    g.bench_function(BenchmarkId::new("torus", "512x256"), |b| {
        b.iter(|| pool.install(|| torus.build().unwrap()));
    });
    g.finish();
}

criterion_group!(benches, implicit, parametric);
criterion_main!(benches);
