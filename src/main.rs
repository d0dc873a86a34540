//! The `specula` command line: `render` (and, later, `explain` and `diagram`).
//!
//! Exit codes: 0 on success, 2 for bad input (scene, mesh, options), 1 when the output
//! cannot be written. Errors are one paragraph on stderr; no backtraces.
#![forbid(unsafe_code)]

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand, ValueEnum};
use specula::render::{Frame, RenderOptions, StageTimes, render};
use specula::scene::Scene;
use specula::shade::Kernel;

#[derive(Parser)]
#[command(
    name = "specula",
    version,
    about = "Phong-lit triangles on the CPU, fast, with the shading explained"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (or the embedded default scene) to a PNG.
    Render(RenderArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum KernelArg {
    /// The scalar reference kernel.
    Scalar,
    /// The 8-lane SIMD kernel.
    Simd,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (TOML, scene format v1). Without it, the embedded default scene.
    scene: Option<PathBuf>,
    /// Output PNG.
    #[arg(short, long, value_name = "OUT.png")]
    output: PathBuf,
    /// Override the image width.
    #[arg(long, value_name = "W")]
    width: Option<u32>,
    /// Override the image height.
    #[arg(long, value_name = "H")]
    height: Option<u32>,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=256))]
    threads: Option<u16>,
    /// Shading kernel.
    #[arg(long, value_enum, default_value = "simd")]
    kernel: KernelArg,
    /// Render the frame N times after one warm-up and report the times.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    frames: u32,
    /// Print one JSON line of figures instead of the summary.
    #[arg(long)]
    json: bool,
}

/// A failure and its exit code.
struct Failure {
    code: u8,
    message: String,
}

impl Failure {
    fn input(message: impl ToString) -> Self {
        Self {
            code: 2,
            message: message.to_string(),
        }
    }
    fn output(message: impl ToString) -> Self {
        Self {
            code: 1,
            message: message.to_string(),
        }
    }
}

fn main() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        eprintln!("specula: internal error (a bug, please report it): {info}");
    }));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Render(args) => run_render(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("specula: error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn load_scene(
    path: Option<&Path>,
    width: Option<u32>,
    height: Option<u32>,
) -> Result<Scene, Failure> {
    let mut scene = match path {
        Some(p) => Scene::load(p).map_err(Failure::input)?,
        None => Scene::default_scene(),
    };
    scene.set_size(width, height).map_err(Failure::input)?;
    Ok(scene)
}

fn thread_pool(threads: Option<u16>) -> Result<rayon::ThreadPool, Failure> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(usize::from(n));
    }
    builder
        .build()
        .map_err(|e| Failure::output(format!("cannot start worker threads: {e}")))
}

fn check_output_path(path: &Path) -> Result<(), Failure> {
    if path.is_dir() {
        return Err(Failure::input(format!(
            "output {} is a directory; expected a PNG file path",
            path.display()
        )));
    }
    Ok(())
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn run_render(args: &RenderArgs) -> Result<(), Failure> {
    check_output_path(&args.output)?;
    let scene = load_scene(args.scene.as_deref(), args.width, args.height)?;
    let pool = thread_pool(args.threads)?;
    let kernel = match args.kernel {
        KernelArg::Scalar => Kernel::Scalar,
        KernelArg::Simd => Kernel::Simd,
    };
    let tiles_done = AtomicUsize::new(0);
    let finished = AtomicBool::new(false);
    let show_progress = std::io::stdout().is_terminal() && !args.json;
    let timed_frames = if args.frames > 1 || args.json {
        args.frames
    } else {
        0
    };

    let (frame, times) = std::thread::scope(|s| {
        if show_progress {
            let grid = specula::bin::TileGrid::new(
                scene.image.width as usize,
                scene.image.height as usize,
            );
            let total = grid.len() * (1 + timed_frames as usize);
            let (done, fin) = (&tiles_done, &finished);
            s.spawn(move || progress_bar(done, fin, total));
        }
        let options = RenderOptions {
            kernel,
            count_coverage: false,
            progress: Some(&tiles_done),
        };
        let result = pool.install(|| {
            let mut frame = render(&scene, &options);
            let mut times: Vec<StageTimes> = Vec::new();
            for _ in 0..timed_frames {
                frame = render(&scene, &options);
                times.push(frame.stats.times);
            }
            (frame, times)
        });
        finished.store(true, Ordering::Relaxed);
        result
    });

    frame
        .image
        .to_framebuffer()
        .write_png(&args.output)
        .map_err(Failure::output)?;
    if args.json {
        println!(
            "{}",
            json_line(&scene, &frame, &times, pool.current_num_threads(), kernel)
        );
    } else {
        print_summary(&scene, &frame, &args.output, pool.current_num_threads());
    }
    Ok(())
}

fn print_summary(scene: &Scene, frame: &Frame, out: &Path, threads: usize) {
    let s = &frame.stats;
    let t = &s.times;
    println!(
        "{} {}x{}: {} triangles in, {} drawn ({} culled, {} outside, {} degenerate), {} pixels shaded; \
         vertex {:.1} ms, setup+bin {:.1} ms, raster {:.1} ms, shade {:.1} ms (cpu, {:.1} ms wall), \
         compose {:.1} ms, total {:.1} ms on {} threads -> {}",
        scene.name,
        frame.image.grid().width,
        frame.image.grid().height,
        s.setup.input,
        s.setup.drawn,
        s.setup.culled,
        s.setup.outside,
        s.setup.degenerate,
        s.pixels_shaded,
        ms(t.vertex),
        ms(t.setup),
        ms(t.raster),
        ms(t.shade),
        ms(t.tiles),
        ms(t.compose),
        ms(t.total),
        threads,
        out.display()
    );
}

fn json_line(
    scene: &Scene,
    frame: &Frame,
    times: &[StageTimes],
    threads: usize,
    kernel: Kernel,
) -> String {
    let stage = |f: fn(&StageTimes) -> Duration| {
        let mut v: Vec<f64> = times.iter().map(|t| ms(f(t))).collect();
        median(&mut v)
    };
    let mut total: Vec<f64> = times.iter().map(|t| ms(t.total)).collect();
    let min = total.iter().copied().fold(f64::INFINITY, f64::min);
    let value = serde_json::json!({
        "renderer": "specula",
        "scene": scene.name,
        "width": frame.image.grid().width,
        "height": frame.image.grid().height,
        "triangles": scene.triangle_count(),
        "triangles_drawn": frame.stats.setup.drawn,
        "pixels_shaded": frame.stats.pixels_shaded,
        "frames": times.len(),
        "threads": threads,
        "kernel": match kernel { Kernel::Scalar => "scalar", Kernel::Simd => "simd" },
        "ms_per_frame_median": median(&mut total),
        "ms_per_frame_min": if min.is_finite() { min } else { 0.0 },
        "stages_ms_median": {
            "vertex": stage(|t| t.vertex),
            "setup_bin": stage(|t| t.setup),
            "raster_cpu": stage(|t| t.raster),
            "shade_cpu": stage(|t| t.shade),
            "tiles_wall": stage(|t| t.tiles),
            "compose": stage(|t| t.compose),
        },
    });
    value.to_string()
}

/// Shows a progress bar once a render has run for a second, on a terminal only.
fn progress_bar(tiles_done: &AtomicUsize, finished: &AtomicBool, total_tiles: usize) {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(1) {
        if finished.load(Ordering::Relaxed) {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let bar = indicatif::ProgressBar::new(total_tiles as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "rendering [{bar:40}] {pos}/{len} tiles, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    while !finished.load(Ordering::Relaxed) {
        bar.set_position(tiles_done.load(Ordering::Relaxed) as u64);
        std::thread::sleep(Duration::from_millis(50));
    }
    bar.finish_and_clear();
}
