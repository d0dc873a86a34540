//! The `specula` command line: `render`, `merge`, `explain` and `diagram`.
//!
//! `render` draws one frame of a scene, a range of frames (`--frame A..B`, one job of a farm)
//! or every frame (`--animation`): to PNG files named by a `#` pattern, or to one animated
//! GIF. Each frame is independent of the others: its pixels do not depend on which frames
//! were rendered before it, in this process or any other.
//!
//! Unix manners: standard output carries only data (`--json` lines, `explain`'s text, or the
//! PNG itself with `-o -`); the summary, the progress bar and errors go to standard error,
//! and `--quiet` silences all but errors. Exit codes: 0 on success, 2 for bad input (scene,
//! mesh, options, command line), 1 when the output cannot be written. Every error is one
//! paragraph on stderr starting `specula: error:`; no backtraces.
#![forbid(unsafe_code)]

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand, ValueEnum};
use specula::crop::{CropWindow, encode_png_with_record, merge, parse_corners, read_tile};
use specula::diagram::{DiagramError, DiagramSpec, render_png, render_svg};
use specula::explain::explain;
use specula::framebuffer::{Framebuffer, TiledImage, write_atomically};
use specula::output::{GifWriter, frame_path, has_frame_pattern};
use specula::overlay::draw_overlays;
use specula::render::{
    Frame, Isa, Kernel, RenderOptions, Renderer, StageTimes, prepare, tile_count,
};
use specula::scene::Scene;
use specula::scene::animation::Animation;
use specula::vectors::VectorKind;

#[derive(Parser)]
#[command(
    name = "specula",
    version,
    about = "Phong-lit triangles on the CPU, fast, with the shading explained"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print nothing but data and errors: no summary, no progress bar.
    #[arg(short, long, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (or the embedded default scene) to a PNG; an animation's frames
    /// to numbered PNGs or an animated GIF.
    Render(RenderArgs),
    /// Assemble the windows of `render --crop` into the full image.
    Merge(MergeArgs),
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
    /// Samples per pixel (multisample anti-aliasing: 1, 4, 8 or 16; overrides `[image]
    /// samples`).
    #[arg(long, value_name = "N", value_parser = parse_samples)]
    samples: Option<u32>,
    /// The frame of an animated scene whose pixel is explained.
    #[arg(long, value_name = "N", default_value_t = 0)]
    frame: u32,
}

#[derive(clap::Args)]
struct MergeArgs {
    /// PNGs written by `specula render --crop`, covering the image without overlaps.
    #[arg(required = true, value_name = "TILES")]
    tiles: Vec<PathBuf>,
    /// Output PNG (`-` for standard output).
    #[arg(short, long, value_name = "FULL.png")]
    output: PathBuf,
}

#[derive(clap::Args)]
struct DiagramArgs {
    /// Output PNG (`-` for standard output), or an animated GIF (`.gif`).
    #[arg(short, long, value_name = "fig.png")]
    output: Option<PathBuf>,
    /// Angle of l from n in degrees, positive to the left; a range A..B animates the figure
    /// (a GIF: the light sweeps from A to B and back, one degree a frame, 25 frames a second).
    #[arg(
        long,
        value_name = "DEG|A..B",
        default_value = "40",
        allow_hyphen_values = true,
        value_parser = parse_angles
    )]
    light_angle: (f32, f32),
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
    /// Write the same figure as SVG (`-` for standard output).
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
    /// Output PNG (`-` for standard output). A run of `#` in the file name is the frame
    /// number, zero-padded (`out/frame_####.png`); a `.gif` is one animated GIF of every
    /// frame rendered.
    #[arg(short, long, value_name = "OUT.png")]
    output: PathBuf,
    /// The frame of an animated scene to render, or an inclusive range A..B (default: 0).
    #[arg(long, value_name = "N|A..B", value_parser = parse_frame_range)]
    frame: Option<(u32, u32)>,
    /// Render every frame of the scene's animation.
    #[arg(long, conflicts_with = "frame")]
    animation: bool,
    /// Leave frames whose output file already exists (to resume a job that was stopped).
    #[arg(long)]
    skip_existing: bool,
    /// Override the image width.
    #[arg(long, value_name = "W")]
    width: Option<u32>,
    /// Override the image height.
    #[arg(long, value_name = "H")]
    height: Option<u32>,
    /// Samples per pixel (multisample anti-aliasing: 1, 4, 8 or 16; overrides `[image]
    /// samples`).
    #[arg(long, value_name = "N", value_parser = parse_samples)]
    samples: Option<u32>,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=256))]
    threads: Option<u16>,
    /// Shading kernel.
    #[arg(long, value_enum, default_value = "simd")]
    kernel: KernelArg,
    /// Render each frame N times after one warm-up and report the times.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    repeat: Option<u32>,
    /// The old name of --repeat (deprecated: it says nothing about animation frames).
    #[arg(long, value_name = "N", conflicts_with = "repeat", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    frames: Option<u32>,
    /// Print one JSON line of figures per frame on standard output instead of the summary.
    #[arg(long)]
    json: bool,
    /// Rasterize the inner faces of solids (built-in spheres, tori, cubes, capped cylinders)
    /// even where they cannot be seen. The image is the same; without the flag they are
    /// skipped while a solid lies beyond the near plane (counted as "hidden").
    #[arg(long)]
    draw_hidden_faces: bool,
    /// Render only the window X0,Y0,X1,Y1 of the image (X1, Y1 exclusive), pixel for pixel
    /// as in the full render, and record it in the PNG for `specula merge`.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_crop, allow_hyphen_values = true)]
    crop: Option<[usize; 4]>,
}

fn parse_crop(s: &str) -> Result<[usize; 4], String> {
    parse_corners(s).map_err(|e| e.to_string())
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
        Err(e) if e.use_stderr() => {
            // clap's own message, in the style of specula's: `specula: error: ...`.
            let text = e.render().to_string();
            let text = text.strip_prefix("error: ").unwrap_or(&text);
            eprint!("specula: error: {text}");
            return ExitCode::from(2);
        }
        Err(e) => {
            // --help and --version, on stdout.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
    };
    let quiet = cli.quiet;
    let result = match cli.command {
        Command::Render(args) => run_render(&args, quiet),
        Command::Merge(args) => run_merge(&args),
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

/// A scene with its animation (one frame without `[animation]`), at the size and with the
/// samples per pixel asked for.
fn load_animation(
    path: Option<&Path>,
    width: Option<u32>,
    height: Option<u32>,
    samples: Option<u32>,
) -> Result<Animation, Failure> {
    let mut animation = match path {
        Some(p) => Animation::load(p).map_err(Failure::input)?,
        None => Animation::default_scene(),
    };
    let scene = animation.scene_mut();
    scene.set_size(width, height).map_err(Failure::input)?;
    if let Some(n) = samples {
        scene.image.samples = n;
    }
    Ok(animation)
}

/// `--samples`: one of the standard sample counts.
fn parse_samples(s: &str) -> Result<u32, String> {
    s.parse::<u32>()
        .ok()
        .filter(|n| specula::scene::SAMPLE_COUNTS.contains(n))
        .ok_or_else(|| format!("`{s}` samples per pixel: expected 1, 4, 8 or 16"))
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

/// `-` as an output path: standard output.
fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Writes `bytes` of a format to `path`, atomically ([`write_atomically`]), or to standard
/// output for `-`.
fn write_output(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> Result<(), image::ImageError>,
) -> Result<(), Failure> {
    if is_stdout(path) {
        let mut out = std::io::stdout().lock();
        match body(&mut out).and_then(|()| out.flush().map_err(image::ImageError::IoError)) {
            // The reader closed the pipe (`| head`): it has what it wanted, as for cat.
            Err(image::ImageError::IoError(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => {
                Ok(())
            }
            r => r.map_err(|e| Failure::output(format!("cannot write to standard output: {e}"))),
        }
    } else {
        write_atomically(path, |w| body(w)).map_err(Failure::output)
    }
}

/// Checks an output path before any work is done, so that a long render does not end in an
/// error, and a command with two outputs does not write one of them: not a directory, in a
/// directory that exists, and named `.ext` if it has an extension (specula writes only that
/// format, whatever the name says).
fn check_output_path(path: &Path, ext: &str) -> Result<(), Failure> {
    if is_stdout(path) {
        return Ok(());
    }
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

fn run_render(args: &RenderArgs, quiet: bool) -> Result<(), Failure> {
    let gif = is_gif(&args.output);
    check_output_path(&args.output, if gif { "gif" } else { "png" })?;
    if args.json && is_stdout(&args.output) {
        return Err(Failure::input(
            "-o - and --json both write to standard output; expected one of them (write the PNG to a file, or drop --json)",
        ));
    }
    let repeat = repeat_count(args);
    let mut animation =
        load_animation(args.scene.as_deref(), args.width, args.height, args.samples)?;
    animation.scene_mut().skip_hidden_faces = !args.draw_hidden_faces;
    let (first, last) = frames_to_render(args, &animation)?;
    let window = crop_window(args, &animation)?;
    if last > first && !gif && (is_stdout(&args.output) || !has_frame_pattern(&args.output)) {
        let asked = if args.animation {
            "--animation".to_string()
        } else {
            format!("--frame {first}..{last}")
        };
        return Err(Failure::input(format!(
            "{asked} renders {} frames, but -o {} names one file; expected a # pattern for the frame number, like frame_####.png, or a .gif",
            last - first + 1,
            args.output.display()
        )));
    }
    let pool = thread_pool(args.threads)?;
    let job = FrameJob {
        animation: &animation,
        kernel: kernel_of(args.kernel),
        timed: if repeat > 1 || args.json { repeat } else { 0 },
        threads: pool.current_num_threads(),
        json: args.json,
        quiet,
        window,
    };
    // The frames still to render; a GIF is one file, kept or rendered whole.
    let exists =
        |f: u32| args.skip_existing && !is_stdout(&args.output) && output_of(args, f).exists();
    let todo: Vec<u32> = if gif {
        if exists(first) {
            Vec::new()
        } else {
            (first..=last).collect()
        }
    } else {
        (first..=last).filter(|&f| !exists(f)).collect()
    };
    if todo.is_empty() {
        job.report_skipped(first, last, &output_of(args, first));
        return Ok(());
    }
    for f in (first..=last).filter(|f| !todo.contains(f)) {
        job.report_skipped(f, f, &output_of(args, f));
    }

    let tiles_done = AtomicUsize::new(0);
    let finished = AtomicBool::new(false);
    let show_progress = std::io::stderr().is_terminal() && !quiet;
    std::thread::scope(|s| {
        if show_progress {
            let per_frame =
                tile_count(animation.scene(), window.as_ref()) * (1 + job.timed as usize);
            let (done, fin) = (&tiles_done, &finished);
            let total = per_frame * todo.len();
            s.spawn(move || progress_bar(done, fin, total));
        }
        let result = pool.install(|| {
            let mut renderer = Renderer::new();
            if gif {
                job.render_gif(&mut renderer, &todo, &args.output, &tiles_done)
            } else {
                for &f in &todo {
                    let out = output_of(args, f);
                    let ((), line) = job.render(&mut renderer, f, &out, &tiles_done, |image| {
                        write_output(&out, |w| image.encode(w))
                    })?;
                    job.print(line.as_deref());
                }
                Ok(())
            }
        });
        finished.store(true, Ordering::Relaxed);
        result
    })
}

/// Writes a JSON line on standard output; a closed pipe is not an error (the reader has what
/// it wanted, as for `cat`).
fn json_out(line: &str) {
    let _ = writeln!(std::io::stdout().lock(), "{line}");
}

/// Writes an animated GIF of `count` frames of `size` to `path`, atomically: the frames are
/// made (`frame(i)`) and encoded one at a time inside the write, so that a failure or a kill
/// leaves no partial file, and memory does not grow with the number of frames.
fn write_gif(
    path: &Path,
    (width, height): (usize, usize),
    fps: f32,
    count: usize,
    mut frame: impl FnMut(usize) -> Result<Framebuffer, Failure>,
) -> Result<(), Failure> {
    let mut failure = None;
    let io = |e: specula::output::GifError| image::ImageError::IoError(e.into());
    let written = write_atomically(path, |w| {
        let mut gif = GifWriter::new(w, width, height, fps).map_err(io)?;
        for i in 0..count {
            match frame(i) {
                Ok(image) => gif.push(&image).map_err(io)?,
                Err(e) => {
                    failure = Some(e);
                    let stopped = std::io::Error::other("a frame failed");
                    return Err(image::ImageError::IoError(stopped));
                }
            }
        }
        gif.finish().map_err(io)?;
        Ok(())
    });
    match failure {
        Some(f) => Err(f),
        None => written.map_err(Failure::output),
    }
}

/// The `--crop` window of the scene's image, if one was asked for (PNG output only: a GIF
/// has no place for the record that `merge` reads).
fn crop_window(args: &RenderArgs, animation: &Animation) -> Result<Option<CropWindow>, Failure> {
    let Some(corners) = args.crop else {
        return Ok(None);
    };
    if is_gif(&args.output) {
        return Err(Failure::input(format!(
            "--crop writes windows as PNGs for `specula merge`, but -o {} is a GIF; expected a .png output",
            args.output.display()
        )));
    }
    let image = &animation.scene().image;
    CropWindow::new(corners, image.width as usize, image.height as usize)
        .map(Some)
        .map_err(|e| Failure::input(format!("--crop {e}")))
}

/// `--repeat N`, or the deprecated `--frames N` with a note on stderr.
fn repeat_count(args: &RenderArgs) -> u32 {
    if let Some(n) = args.frames {
        eprintln!(
            "specula: note: --frames is deprecated, use --repeat {n} (it times {n} renders of each frame; --frame N picks an animation frame)"
        );
        return n;
    }
    args.repeat.unwrap_or(1)
}

/// The inclusive range of frames asked for: `--frame`, every frame with `--animation`, or
/// frame 0.
fn frames_to_render(args: &RenderArgs, animation: &Animation) -> Result<(u32, u32), Failure> {
    let count = animation.frames();
    let (first, last) = match args.frame {
        Some(range) => range,
        None if args.animation => (0, count - 1),
        None => (0, 0),
    };
    if last >= count {
        let shown = if first == last {
            format!("{first}")
        } else {
            format!("{first}..{last}")
        };
        let has = if animation.is_animated() {
            format!("{count} frames (0..={})", count - 1)
        } else {
            "no [animation], so one frame (0)".to_string()
        };
        return Err(Failure::input(format!(
            "--frame {shown}: {} has {has}",
            animation.scene().name
        )));
    }
    Ok((first, last))
}

/// The output file of `frame`: the `#` pattern filled in (a GIF's name as it is).
fn output_of(args: &RenderArgs, frame: u32) -> PathBuf {
    if is_gif(&args.output) {
        args.output.clone()
    } else {
        frame_path(&args.output, frame)
    }
}

/// The output is an animated GIF (named `.gif`).
fn is_gif(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gif"))
}

/// `N` or `A..B` (inclusive; `A..=B` too): frame numbers.
fn parse_frame_range(s: &str) -> Result<(u32, u32), String> {
    let number = |t: &str| {
        t.trim().parse::<u32>().map_err(|_| {
            format!(
                "`{s}`: `{t}` is not a frame number; expected N or A..B with non-negative integers"
            )
        })
    };
    let (first, last) = match s.split_once("..") {
        Some((a, b)) => (number(a)?, number(b.strip_prefix('=').unwrap_or(b))?),
        None => (number(s)?, number(s)?),
    };
    if first > last {
        return Err(format!(
            "`{s}`: the range runs backward; expected A..B with A <= B"
        ));
    }
    Ok((first, last))
}

/// What every frame of one `render` shares.
struct FrameJob<'a> {
    animation: &'a Animation,
    kernel: Kernel,
    /// Timed renders after the first (`--repeat`), 0 for one render.
    timed: u32,
    threads: usize,
    json: bool,
    quiet: bool,
    /// `--crop`: the window rendered, in place of the whole image.
    window: Option<CropWindow>,
}

impl FrameJob<'_> {
    /// Renders frame `f` (with its timed repeats and overlays) and hands its image to
    /// `write`; returns what `write` returned and the line that reports the frame (a JSON
    /// line, a summary, or nothing with `--quiet`).
    fn render<T>(
        &self,
        renderer: &mut Renderer,
        f: u32,
        out: &Path,
        progress: &AtomicUsize,
        write: impl FnOnce(FrameImage<'_>) -> Result<T, Failure>,
    ) -> Result<(T, Option<String>), Failure> {
        let scene = self.animation.frame(f).map_err(Failure::input)?;
        let options = RenderOptions {
            kernel: self.kernel,
            isa: Isa::Detect,
            count_coverage: false,
            progress: Some(progress),
            window: self.window,
        };
        let mut frame = renderer.render(&scene, &options);
        let mut times: Vec<StageTimes> = Vec::new();
        for _ in 0..self.timed {
            renderer.recycle(frame);
            frame = renderer.render(&scene, &options);
            times.push(frame.stats.times);
        }
        let image = frame_image(&scene, &frame, self.kernel, self.window.as_ref())?;
        let shown = self.animation.is_animated().then_some(f);
        let line = if self.json {
            Some(json_line(&scene, &frame, &times, self, f, out))
        } else if !self.quiet {
            let line = summary(&scene, &frame, &times, out, self.threads, shown);
            Some(match &self.window {
                Some(w) => format!("{line} (window {})", w.record()),
                None => line,
            })
        } else {
            None
        };
        let written = write(image)?;
        renderer.recycle(frame);
        Ok((written, line))
    }

    /// Renders `frames` into one animated GIF at `path`, written atomically: a failure or a
    /// kill leaves no partial file. The frames' lines are printed once the file is written.
    fn render_gif(
        &self,
        renderer: &mut Renderer,
        frames: &[u32],
        path: &Path,
        progress: &AtomicUsize,
    ) -> Result<(), Failure> {
        let size = &self.animation.scene().image;
        let (width, height) = (size.width as usize, size.height as usize);
        let mut lines = Vec::with_capacity(frames.len());
        write_gif(
            path,
            (width, height),
            self.animation.fps(),
            frames.len(),
            |i| {
                let (image, line) = self.render(renderer, frames[i], path, progress, |image| {
                    Ok(image.into_framebuffer())
                })?;
                lines.push(line);
                Ok(image)
            },
        )?;
        for line in &lines {
            self.print(line.as_deref());
        }
        Ok(())
    }

    /// Prints a frame's line: JSON on standard output, a summary on standard error. A reader
    /// that closed standard output (`| head -1`) stops the lines, not the render.
    fn print(&self, line: Option<&str>) {
        match line {
            Some(l) if self.json => json_out(l),
            Some(l) => eprintln!("{l}"),
            None => {}
        }
    }

    /// Reports frames `first..=last` left as they are by `--skip-existing`.
    fn report_skipped(&self, first: u32, last: u32, out: &Path) {
        let name = &self.animation.scene().name;
        if self.json {
            for f in first..=last {
                let value = serde_json::json!({
                    "renderer": "specula",
                    "scene": name,
                    "frame": f,
                    "output": out.display().to_string(),
                    "crop": self.window.as_ref().map(CropWindow::corners),
                    "skipped": true,
                });
                json_out(&value.to_string());
            }
        } else if !self.quiet {
            let frames = if first == last {
                format!("frame {first}")
            } else {
                format!("frames {first}..{last}")
            };
            eprintln!(
                "{name} {frames}: {} exists, skipped (--skip-existing)",
                out.display()
            );
        }
    }
}

/// A frame's finished image: the renderer's tiles as they are, streamed into the PNG row by
/// row (no second copy of a large image); rows made for overlays; or a window's rows.
enum FrameImage<'a> {
    Tiles(&'a TiledImage),
    Rows(Framebuffer),
    Window(Framebuffer, CropWindow),
}

impl FrameImage<'_> {
    /// Encodes the image as PNG, a window with its record.
    fn encode(&self, out: &mut dyn Write) -> Result<(), image::ImageError> {
        match self {
            Self::Tiles(tiles) => tiles.encode_png(out),
            Self::Rows(image) => image.encode_png(out),
            Self::Window(image, w) => encode_png_with_record(image, w, out),
        }
    }

    fn into_framebuffer(self) -> Framebuffer {
        match self {
            Self::Tiles(tiles) => tiles.to_framebuffer(),
            Self::Rows(image) | Self::Window(image, _) => image,
        }
    }
}

/// The image a frame writes: the render with its overlays, cut to the window if there is
/// one. Overlays are drawn in full-image coordinates on the full canvas (background outside
/// the window's tiles) before the window is cut out: a window's pixels are the full
/// render's, overlays clipped to the window.
fn frame_image<'a>(
    scene: &Scene,
    frame: &'a Frame,
    kernel: Kernel,
    window: Option<&CropWindow>,
) -> Result<FrameImage<'a>, Failure> {
    if scene.overlays.is_empty() {
        let Some(&w) = window else {
            return Ok(FrameImage::Tiles(&frame.image));
        };
        return window_image(w.cut_tiled(&frame.image), w);
    }
    let mut image = frame.image.to_framebuffer();
    let prepared = prepare(scene, kernel, &mut StageTimes::default());
    draw_overlays(scene, &prepared, kernel, &mut image)
        .map_err(|e| Failure::input(format!("{}: {e}", scene.name)))?;
    match window {
        Some(&w) => window_image(w.cut(&image), w),
        None => Ok(FrameImage::Rows(image)),
    }
}

/// The window `w` cut out of a frame (`None` if it did not fit, which a checked window
/// cannot do).
fn window_image(cut: Option<Framebuffer>, w: CropWindow) -> Result<FrameImage<'static>, Failure> {
    cut.map(|image| FrameImage::Window(image, w))
        .ok_or_else(|| Failure::output("internal error: the window does not fit the frame"))
}

fn run_merge(args: &MergeArgs) -> Result<(), Failure> {
    check_output_path(&args.output, "png")?;
    let tiles = args
        .tiles
        .iter()
        .map(|p| read_tile(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(Failure::input)?;
    let image = merge(&tiles).map_err(Failure::input)?;
    write_output(&args.output, |w| image.encode_png(w))
}

fn kernel_of(k: KernelArg) -> Kernel {
    match k {
        KernelArg::Scalar => Kernel::Scalar,
        KernelArg::Simd => Kernel::Simd,
        KernelArg::Simd8 => Kernel::Simd8,
    }
}

fn run_explain(args: &ExplainArgs) -> Result<(), Failure> {
    let scene = load_animation(args.scene.as_deref(), args.width, args.height, args.samples)?
        .frame(args.frame)
        .map_err(|e| Failure::input(format!("--frame {}: {e}", args.frame)))?;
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
    let (png_out, svg_out) = (args.output.as_deref(), args.svg.as_deref());
    match (png_out, svg_out) {
        (None, None) => {
            return Err(Failure::input(
                "no output: expected -o fig.png, --svg fig.svg, or both",
            ));
        }
        (Some(a), Some(b)) if is_stdout(a) && is_stdout(b) => {
            return Err(Failure::input(
                "-o - and --svg - both write to standard output; expected at most one of them",
            ));
        }
        _ => {}
    }
    let gif = png_out.is_some_and(is_gif);
    let angles = light_sweep(args.light_angle);
    if angles.len() > 1 {
        let (a, b) = args.light_angle;
        if !gif || svg_out.is_some() {
            return Err(Failure::input(format!(
                "--light-angle {a}..{b} animates the figure; expected -o NAME.gif (and no --svg)"
            )));
        }
    }
    if let Some(png) = png_out {
        check_output_path(png, if gif { "gif" } else { "png" })?;
    }
    if let Some(svg) = svg_out {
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
    let specs: Vec<DiagramSpec> = angles
        .iter()
        .map(|&light_angle_deg| DiagramSpec {
            light_angle_deg,
            view_angle_deg: args.view_angle,
            eta_l: args.eta.0,
            eta_t: args.eta.1,
            vectors: vectors.clone(),
            width: args.size.0,
            height: args.size.1,
            equations: args.equations,
        })
        .collect();
    for spec in &specs {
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
    }
    let spec = &specs[0];
    if gif && let Some(path) = png_out {
        // Every figure is drawn inside the atomic write: a failure writes nothing.
        let size = (spec.width as usize, spec.height as usize);
        return write_gif(path, size, DIAGRAM_FPS, specs.len(), |i| {
            figure_image(&specs[i])
        });
    }
    // Both figures are drawn before either is written, so a failure writes neither.
    let image = match png_out {
        Some(_) => Some(figure_image(spec)?),
        None => None,
    };
    let svg = match svg_out {
        Some(_) => Some(render_svg(spec).map_err(Failure::input)?),
        None => None,
    };
    if let (Some(path), Some(image)) = (png_out, image) {
        write_output(path, |w| image.encode_png(w))?;
    }
    if let (Some(path), Some(svg)) = (svg_out, svg) {
        write_output(path, |w| {
            w.write_all(svg.as_bytes())
                .map_err(image::ImageError::IoError)
        })?;
    }
    Ok(())
}

/// Frames per second of an animated figure: one degree of the light a frame.
const DIAGRAM_FPS: f32 = 25.0;

/// The light angles of the figure's frames for `--light-angle A..B`: from A to B one degree
/// a frame (the last step shorter if the span is not whole degrees), and back to just after
/// A, so that the GIF loops without a jump. One angle for a plain `--light-angle DEG`.
fn light_sweep((a, b): (f32, f32)) -> Vec<f32> {
    let steps = (b - a).abs().ceil() as usize;
    if steps == 0 {
        return vec![a];
    }
    let there: Vec<f32> = (0..=steps)
        .map(|i| {
            if i == steps {
                b
            } else {
                a + (b - a).signum() * i as f32
            }
        })
        .collect();
    let back = there[1..steps].iter().rev().copied();
    there.iter().copied().chain(back).collect()
}

/// `DEG` (one figure) or `A..B` (the light sweeping from A to B and back), in degrees.
fn parse_angles(s: &str) -> Result<(f32, f32), String> {
    let number = |t: &str| {
        t.trim()
            .parse::<f32>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("`{s}`: `{t}` is not a number of degrees; expected DEG or A..B, like 40 or 10..80"))
    };
    match s.split_once("..") {
        Some((a, b)) => Ok((number(a)?, number(b)?)),
        None => number(s).map(|v| (v, v)),
    }
}

/// The textbook figure as an RGB image.
fn figure_image(spec: &DiagramSpec) -> Result<Framebuffer, Failure> {
    let pixmap = render_png(spec).map_err(Failure::input)?;
    let mut image = Framebuffer::filled(pixmap.width() as usize, pixmap.height() as usize, [0; 3]);
    for (dst, px) in image.pixels_mut().chunks_exact_mut(3).zip(pixmap.pixels()) {
        let c = px.demultiply();
        dst.copy_from_slice(&[c.red(), c.green(), c.blue()]);
    }
    Ok(image)
}

/// The one-line summary of a render: what was drawn, and its times. With timed renders
/// (`--repeat N`) the times are the medians over those renders, with the fastest one's
/// total; otherwise the one render's. An animation's frame is named after the scene.
fn summary(
    scene: &Scene,
    frame: &Frame,
    times: &[StageTimes],
    out: &Path,
    threads: usize,
    frame_number: Option<u32>,
) -> String {
    let s = &frame.stats;
    let one = [s.times];
    let times = if times.is_empty() { &one[..] } else { times };
    let stage = |f: fn(&StageTimes) -> Duration| stage_median(times, f);
    let total = if times.len() > 1 {
        format!(
            "total {:.1} ms median, {:.1} ms min over {} renders",
            stage(|t| t.total),
            min_total(times),
            times.len()
        )
    } else {
        format!("total {:.1} ms", stage(|t| t.total))
    };
    let shown = if is_stdout(out) {
        "standard output".to_string()
    } else {
        out.display().to_string()
    };
    let name = match frame_number {
        Some(f) => format!("{} frame {f}", scene.name),
        None => scene.name.clone(),
    };
    format!(
        "{name} {}x{}: {} triangles in, {} drawn ({} culled, {} hidden, {} outside, {} degenerate), {} pixels shaded; \
         vertex {:.1} ms, setup+bin {:.1} ms, raster {:.1} ms, shade {:.1} ms (cpu, {:.1} ms wall), \
         compose {:.1} ms, {total} on {threads} thread{} -> {shown}",
        frame.image.grid().width,
        frame.image.grid().height,
        s.setup.input,
        s.setup.drawn,
        s.setup.culled,
        s.setup.hidden,
        s.setup.outside,
        s.setup.degenerate,
        s.pixels_shaded,
        stage(|t| t.vertex),
        stage(|t| t.setup),
        stage(|t| t.raster),
        stage(|t| t.shade),
        stage(|t| t.tiles),
        stage(|t| t.compose),
        if threads == 1 { "" } else { "s" },
    )
}

/// The median over frames of one stage's time, in milliseconds.
fn stage_median(times: &[StageTimes], f: fn(&StageTimes) -> Duration) -> f64 {
    let mut v: Vec<f64> = times.iter().map(|t| ms(f(t))).collect();
    median(&mut v)
}

/// The fastest frame's total, in milliseconds (0 without frames).
fn min_total(times: &[StageTimes]) -> f64 {
    let min = times
        .iter()
        .map(|t| ms(t.total))
        .fold(f64::INFINITY, f64::min);
    if min.is_finite() { min } else { 0.0 }
}

/// The JSON line of a render: the frame, where it went, and the figures of [`summary`].
/// `frames` is the number of timed renders (`--repeat`), as before animation existed.
fn json_line(
    scene: &Scene,
    frame: &Frame,
    times: &[StageTimes],
    job: &FrameJob,
    frame_number: u32,
    out: &Path,
) -> String {
    let (threads, kernel, window) = (job.threads, job.kernel, job.window.as_ref());
    let stage = |f: fn(&StageTimes) -> Duration| stage_median(times, f);
    let value = serde_json::json!({
        "renderer": "specula",
        "scene": scene.name,
        "frame": frame_number,
        "output": out.display().to_string(),
        "width": frame.image.grid().width,
        "height": frame.image.grid().height,
        "crop": window.map(CropWindow::corners),
        "triangles": scene.triangle_count(),
        "triangles_drawn": frame.stats.setup.drawn,
        "triangles_hidden": frame.stats.setup.hidden,
        "samples": scene.image.samples,
        "pixels_shaded": frame.stats.pixels_shaded,
        "frames": times.len(),
        "threads": threads,
        "kernel": kernel.name(),
        "simd_lanes": kernel.lanes(),
        "ms_per_frame_median": stage(|t| t.total),
        "ms_per_frame_min": min_total(times),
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
