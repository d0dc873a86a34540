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
use specula::diagram::{DiagramError, DiagramSpec, render_png, render_svg};
use specula::draw::VectorKind;
use specula::explain::explain;
use specula::framebuffer::Framebuffer;
use specula::overlay::draw_overlays;
use specula::render::{Frame, Isa, RenderOptions, Renderer, StageTimes, prepare};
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
    /// Explain the shading of one pixel: every vector and term of the equation.
    Explain(ExplainArgs),
    /// Draw the textbook figure of n, l, v, r, h and t at a surface point.
    Diagram(DiagramArgs),
}

#[derive(clap::Args)]
struct ExplainArgs {
    /// Scene file. Without it, the embedded default scene.
    scene: Option<PathBuf>,
    /// The pixel, as X,Y (0,0 is the top-left pixel).
    #[arg(long, value_name = "X,Y", value_parser = parse_pair::<usize>)]
    pixel: (usize, usize),
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Refractive indices of the two media for t, as ETA_L,ETA_T.
    #[arg(long, value_name = "ETA_L,ETA_T", default_value = "1.0,1.5", value_parser = parse_pair::<f32>)]
    eta: (f32, f32),
    /// Shading kernel (the 8-bit value reported is the one this kernel writes).
    #[arg(long, value_enum, default_value = "simd")]
    kernel: KernelArg,
    /// Override the image width.
    #[arg(long, value_name = "W")]
    width: Option<u32>,
    /// Override the image height.
    #[arg(long, value_name = "H")]
    height: Option<u32>,
}

#[derive(clap::Args)]
struct DiagramArgs {
    /// Output PNG.
    #[arg(short, long, value_name = "fig.png")]
    output: PathBuf,
    /// Angle of l from n in degrees, positive to the left.
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 40.0,
        allow_negative_numbers = true
    )]
    light_angle: f32,
    /// Angle of v from n in degrees, positive to the left.
    #[arg(long, value_name = "DEG", default_value_t = -30.0, allow_negative_numbers = true)]
    view_angle: f32,
    /// Refractive indices above and below the surface, as ETA_L,ETA_T.
    #[arg(long, value_name = "ETA_L,ETA_T", default_value = "1.0,1.5", value_parser = parse_pair::<f32>)]
    eta: (f32, f32),
    /// Which vectors to draw, comma-separated.
    #[arg(long, value_name = "n,l,v,r,h,t", default_value = "n,l,v,r,h,t")]
    vectors: String,
    /// Figure size in pixels, as W,H.
    #[arg(long, value_name = "W,H", default_value = "800,600", value_parser = parse_pair::<u32>)]
    size: (u32, u32),
    /// Also write the same figure as SVG.
    #[arg(long, value_name = "fig.svg")]
    svg: Option<PathBuf>,
    /// Add the relations with the figure's numbers filled in.
    #[arg(long)]
    equations: bool,
}

/// Parses `A,B`.
/// A value of an `A,B` option, with what its messages say is expected.
trait PairValue: std::str::FromStr {
    const EXPECTED: &'static str;
}

/// What an `A,B` option of integers expects.
const TWO_INTEGERS: &str = "two non-negative integers separated by a comma";

impl PairValue for usize {
    const EXPECTED: &'static str = TWO_INTEGERS;
}

impl PairValue for u32 {
    const EXPECTED: &'static str = TWO_INTEGERS;
}

impl PairValue for f32 {
    const EXPECTED: &'static str = "two numbers separated by a comma";
}

fn parse_pair<T: PairValue>(s: &str) -> Result<(T, T), String> {
    let expected = T::EXPECTED;
    let mut it = s.split(',').map(str::trim);
    match (it.next(), it.next(), it.next()) {
        (Some(a), Some(b), None) => match (a.parse(), b.parse()) {
            (Ok(a), Ok(b)) => Ok((a, b)),
            (Err(_), _) => Err(format!("`{s}`: `{a}` is not valid; expected {expected}")),
            (_, Err(_)) => Err(format!("`{s}`: `{b}` is not valid; expected {expected}")),
        },
        _ => Err(format!("`{s}`: expected {expected}, like 1,2")),
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum KernelArg {
    /// The scalar reference kernel.
    Scalar,
    /// The fastest SIMD kernel this CPU runs (16 lanes with AVX-512, else 8).
    Simd,
    /// The 8-lane SIMD kernel, on every CPU.
    Simd8,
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
    /// Rasterize the inner faces of solids (built-in spheres, tori, cubes, capped cylinders)
    /// even where they cannot be seen. The image is the same; without the flag they are
    /// skipped while a solid lies beyond the near plane (counted as "hidden").
    #[arg(long)]
    draw_hidden_faces: bool,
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
        Command::Explain(args) => run_explain(&args),
        Command::Diagram(args) => run_diagram(&args),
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

/// Checks an output path before any work is done, so that a long render does not end in an
/// error, and a command with two outputs does not write one of them: not a directory, in a
/// directory that exists, and named `.ext` if it has an extension (specula writes only that
/// format, whatever the name says).
fn check_output_path(path: &Path, ext: &str) -> Result<(), Failure> {
    let shown = path.display();
    if path.is_dir() {
        return Err(Failure::input(format!(
            "output {shown} is a directory; expected a .{ext} file path"
        )));
    }
    if let Some(e) = path.extension()
        && !e.eq_ignore_ascii_case(ext)
    {
        return Err(Failure::input(format!(
            "output {shown}: expected a .{ext} file path (specula writes {}, not {})",
            ext.to_uppercase(),
            e.to_string_lossy()
        )));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Err(Failure::output(format!(
            "cannot write {shown}: the directory {} does not exist",
            dir.display()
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
    check_output_path(&args.output, "png")?;
    let mut scene = load_scene(args.scene.as_deref(), args.width, args.height)?;
    scene.skip_hidden_faces = !args.draw_hidden_faces;
    let pool = thread_pool(args.threads)?;
    let kernel = kernel_of(args.kernel);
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
            isa: Isa::Detect,
            count_coverage: false,
            progress: Some(&tiles_done),
        };
        let result = pool.install(|| {
            let mut renderer = Renderer::new();
            let mut frame = renderer.render(&scene, &options);
            let mut times: Vec<StageTimes> = Vec::new();
            for _ in 0..timed_frames {
                renderer.recycle(frame);
                frame = renderer.render(&scene, &options);
                times.push(frame.stats.times);
            }
            (frame, times)
        });
        finished.store(true, Ordering::Relaxed);
        result
    });

    let mut image = frame.image.to_framebuffer();
    if !scene.overlays.is_empty() {
        let prepared = pool.install(|| prepare(&scene, kernel, &mut StageTimes::default()));
        draw_overlays(&scene, &prepared, kernel, &mut image)
            .map_err(|e| Failure::input(format!("{}: {e}", scene.name)))?;
    }
    image.write_png(&args.output).map_err(Failure::output)?;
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

fn kernel_of(k: KernelArg) -> Kernel {
    match k {
        KernelArg::Scalar => Kernel::Scalar,
        KernelArg::Simd => Kernel::Simd,
        KernelArg::Simd8 => Kernel::Simd8,
    }
}

fn run_explain(args: &ExplainArgs) -> Result<(), Failure> {
    let scene = load_scene(args.scene.as_deref(), args.width, args.height)?;
    let (eta_l, eta_t) = args.eta;
    if !(eta_l.is_finite() && eta_t.is_finite() && eta_l > 0.0 && eta_t > 0.0) {
        return Err(Failure::input(format!(
            "--eta {eta_l},{eta_t}: refractive indices must be positive numbers"
        )));
    }
    let (x, y) = args.pixel;
    let e = explain(&scene, x, y, kernel_of(args.kernel), args.eta)
        .map_err(|e| Failure::input(format!("--pixel: {e}")))?;
    if args.json {
        println!("{}", e.to_json(&scene));
    } else {
        print!("{}", e.to_text(&scene));
    }
    Ok(())
}

fn run_diagram(args: &DiagramArgs) -> Result<(), Failure> {
    check_output_path(&args.output, "png")?;
    if let Some(svg) = &args.svg {
        check_output_path(svg, "svg")?;
    }
    let vectors = args
        .vectors
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| {
            VectorKind::parse(s).ok_or_else(|| {
                Failure::input(format!(
                    "--vectors: unknown vector `{}`; expected n, l, v, r, h or t",
                    s.trim()
                ))
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let spec = DiagramSpec {
        light_angle_deg: args.light_angle,
        view_angle_deg: args.view_angle,
        eta_l: args.eta.0,
        eta_t: args.eta.1,
        vectors,
        width: args.size.0,
        height: args.size.1,
        equations: args.equations,
    };
    spec.validate().map_err(|e| {
        // The library names the spec's field; a command-line user typed the flag.
        let flag = match &e {
            DiagramError::Angle {
                option: "light_angle_deg",
                ..
            } => "--light-angle",
            DiagramError::Angle { .. } => "--view-angle",
            DiagramError::Eta { .. } => "--eta",
            DiagramError::Size { .. } => "--size",
            DiagramError::Draw(_) => return Failure::input(e),
        };
        Failure::input(format!("{flag}: {e}"))
    })?;
    let pixmap = render_png(&spec).map_err(Failure::input)?;
    let svg = match &args.svg {
        Some(_) => Some(render_svg(&spec).map_err(Failure::input)?),
        None => None,
    };
    let mut image = Framebuffer::filled(pixmap.width() as usize, pixmap.height() as usize, [0; 3]);
    for (dst, px) in image.pixels_mut().chunks_exact_mut(3).zip(pixmap.pixels()) {
        let c = px.demultiply();
        dst.copy_from_slice(&[c.red(), c.green(), c.blue()]);
    }
    image.write_png(&args.output).map_err(Failure::output)?;
    if let (Some(path), Some(svg)) = (&args.svg, svg) {
        std::fs::write(path, svg)
            .map_err(|e| Failure::output(format!("cannot write {}: {e}", path.display())))?;
    }
    Ok(())
}

fn print_summary(scene: &Scene, frame: &Frame, out: &Path, threads: usize) {
    let s = &frame.stats;
    let t = &s.times;
    println!(
        "{} {}x{}: {} triangles in, {} drawn ({} culled, {} hidden, {} outside, {} degenerate), {} pixels shaded; \
         vertex {:.1} ms, setup+bin {:.1} ms, raster {:.1} ms, shade {:.1} ms (cpu, {:.1} ms wall), \
         compose {:.1} ms, total {:.1} ms on {} threads -> {}",
        scene.name,
        frame.image.grid().width,
        frame.image.grid().height,
        s.setup.input,
        s.setup.drawn,
        s.setup.culled,
        s.setup.hidden,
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
        "triangles_hidden": frame.stats.setup.hidden,
        "pixels_shaded": frame.stats.pixels_shaded,
        "frames": times.len(),
        "threads": threads,
        "kernel": kernel.name(),
        "simd_lanes": kernel.lanes(),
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
