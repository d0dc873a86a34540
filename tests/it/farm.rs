//! Render farms: `--crop` windows are the full render's pixels bit for bit, whatever the
//! window (1 pixel, across tile borders, the last partial tile), they carry their record,
//! and `merge` assembles them into the full image or refuses gaps, overlaps, mixed sizes and
//! files without a record.

use std::path::Path;

use specula::crop::{CROP_KEY, CropWindow, MergeError, Tile, merge, read_tile};
use specula::framebuffer::Framebuffer;
use specula::render::{Kernel, RenderOptions, render};
use specula::scene::Scene;

use crate::common::{example_scenes, scene, specula, specula_ok, stderr, temp_dir};

/// A scene with many small triangles crossing the borders of 128-pixel tiles, in a
/// 300x200 image (a partial last tile in both directions).
const BUSY: &str = r#"
[image]
width = 300
height = 200
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
fov_y = 50.0
[[lights]]
position = [2.0, 2.0, 3.0]
[[objects]]
mesh = { sphere = { radius = 1.0, slices = 48, stacks = 24 } }
[[objects]]
mesh = { torus = { major_radius = 1.2, minor_radius = 0.3, slices = 40, stacks = 12 } }
rotate = [60.0, 0.0, 0.0]
"#;

/// Windows of a `w x h` image: single pixels at corners and tile borders, windows that
/// straddle tile borders without lining up with them, a row, a column, the whole image.
fn windows(w: usize, h: usize) -> Vec<[usize; 4]> {
    let mut v = vec![
        [0, 0, 1, 1],
        [w - 1, h - 1, w, h],
        [127, 127, 128, 128],
        [128, 128, 129, 129],
        [127, 0, 129, 1],
        [5, 7, 131, 133],
        [100, 3, 257.min(w), h],
        [0, h / 2, w, h / 2 + 1],
        [w / 3, 0, w / 3 + 1, h],
        [0, 0, w, h],
    ];
    v.retain(|c| c[2] <= w && c[3] <= h);
    v
}

fn render_window(scene: &Scene, window: Option<CropWindow>) -> specula::render::Frame {
    render(
        scene,
        &RenderOptions {
            window,
            ..RenderOptions::default()
        },
    )
}

#[test]
fn every_window_of_every_example_is_the_full_render_cut() {
    let mut scenes: Vec<(String, Scene)> = example_scenes()
        .iter()
        .map(|p| {
            let s = Scene::load(p).unwrap_or_else(|e| panic!("{e}"));
            (p.display().to_string(), s)
        })
        .collect();
    scenes.push(("busy".into(), scene(BUSY)));
    // Multisampling: a window's edge pixels have all their samples.
    let msaa = BUSY.replace("height = 200\n", "height = 200\nsamples = 4\n");
    scenes.push(("busy, 4 samples".into(), scene(&msaa)));
    for (name, s) in &scenes {
        let (w, h) = (s.image.width as usize, s.image.height as usize);
        let full = render_window(s, None).image.to_framebuffer();
        for corners in windows(w, h) {
            let window = CropWindow::new(corners, w, h).unwrap();
            let frame = render_window(s, Some(window));
            let cut = window.cut_tiled(&frame.image).unwrap();
            assert!(
                cut == window.cut(&full).unwrap(),
                "{name}: window {corners:?} differs from the full render"
            );
            let tiles_met = (corners[0] / 128..corners[2].div_ceil(128)).len()
                * (corners[1] / 128..corners[3].div_ceil(128)).len();
            assert_eq!(frame.stats.tiles, tiles_met, "{name} {corners:?}");
        }
    }
}

/// The windows of a grid cut at columns `xs` and rows `ys`.
fn grid(xs: &[usize], ys: &[usize], w: usize, h: usize) -> Vec<CropWindow> {
    let cols: Vec<usize> = [0].iter().chain(xs).chain([w].iter()).copied().collect();
    let rows: Vec<usize> = [0].iter().chain(ys).chain([h].iter()).copied().collect();
    let mut out = Vec::new();
    for r in rows.windows(2) {
        for c in cols.windows(2) {
            out.push(CropWindow::new([c[0], r[0], c[1], r[1]], w, h).unwrap());
        }
    }
    out
}

#[test]
fn windows_of_a_grid_merge_to_the_full_render_bit_for_bit() {
    let s = scene(BUSY);
    let full = render_window(&s, None).image.to_framebuffer();
    // Cuts off the tile grid, next to it, and one pixel wide columns and rows.
    for (xs, ys) in [
        (vec![1, 2, 127, 129, 299], vec![1, 128, 199]),
        (vec![150], vec![77]),
        (vec![128, 256], vec![128]),
    ] {
        let tiles: Vec<Tile> = grid(&xs, &ys, 300, 200)
            .into_iter()
            .map(|window| Tile {
                name: window.record(),
                window,
                image: window
                    .cut_tiled(&render_window(&s, Some(window)).image)
                    .unwrap(),
            })
            .collect();
        let merged = merge(&tiles).unwrap_or_else(|e| panic!("{e}"));
        assert!(merged == full, "cuts {xs:?} x {ys:?}");
    }
}

/// The decoded RGB pixels of a PNG file.
fn pixels(path: &Path) -> Framebuffer {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    let mut fb = Framebuffer::filled(img.width() as usize, img.height() as usize, [0; 3]);
    fb.pixels_mut().copy_from_slice(img.as_raw());
    fb
}

/// Renders `args` (after `render SCENE`) to `dir/name`, returning the path as text.
fn cli_render(dir: &Path, scene: &Path, name: &str, extra: &[&str]) -> String {
    let out = dir.join(name).display().to_string();
    let scene = scene.display().to_string();
    let mut args = vec!["render", scene.as_str(), "-o", out.as_str(), "--quiet"];
    args.extend_from_slice(extra);
    specula_ok(&args);
    out
}

#[test]
fn cli_windows_carry_their_record_and_merge_to_the_full_render() {
    let dir = temp_dir("farm-cli");
    let scene_path = crate::common::write(&dir, "busy.toml", BUSY);
    let full = cli_render(&dir, &scene_path, "full.png", &[]);
    let crops = ["0,0,131,77", "131,0,300,77", "0,77,1,200", "1,77,300,200"];
    let mut tiles = Vec::new();
    for (i, c) in crops.iter().enumerate() {
        tiles.push(cli_render(
            &dir,
            &scene_path,
            &format!("t{i}.png"),
            &["--crop", c],
        ));
    }
    // The record is a tEXt chunk: its bytes are the key, a zero, and the text.
    let bytes = std::fs::read(&tiles[2]).unwrap();
    let chunk = format!("tEXt{CROP_KEY}\0{} of 300x200", crops[2]);
    assert!(
        bytes.windows(chunk.len()).any(|w| w == chunk.as_bytes()),
        "no crop record in {}",
        tiles[2]
    );
    let t = read_tile(Path::new(&tiles[2])).unwrap();
    assert_eq!(t.window.corners(), [0, 77, 1, 200]);
    assert_eq!((t.image.width(), t.image.height()), (1, 123));

    let merged = dir.join("merged.png").display().to_string();
    let mut args = vec!["merge", "-o", merged.as_str()];
    // In any order.
    args.extend(tiles.iter().rev().map(String::as_str));
    specula_ok(&args);
    assert!(pixels(Path::new(&merged)) == pixels(Path::new(&full)));
    // A one-pixel window is that pixel of the full render.
    let one = cli_render(&dir, &scene_path, "one.png", &["--crop", "150,100,151,101"]);
    assert_eq!(
        pixels(Path::new(&one)).pixel(0, 0),
        pixels(Path::new(&full)).pixel(150, 100)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn overlays_on_a_window_are_the_full_renders_clipped() {
    let dir = temp_dir("farm-overlay");
    let scene_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/overlay.toml");
    let full = pixels(Path::new(&cli_render(&dir, &scene_path, "full.png", &[])));
    // Across the upper left overlay at pixel (330, 220), off the tile grid.
    let corners = [301, 150, 419, 263];
    let crop = cli_render(
        &dir,
        &scene_path,
        "crop.png",
        &["--crop", "301,150,419,263"],
    );
    let window = CropWindow::new(corners, 800, 600).unwrap();
    let expected = window.cut(&full).unwrap();
    assert!(pixels(Path::new(&crop)) == expected);
    // The window holds overlay strokes, not only the sphere: it is not the plain render's.
    let plain = render_window(&Scene::load(&scene_path).unwrap(), None);
    assert!(window.cut(&plain.image.to_framebuffer()).unwrap() != expected);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn json_lines_carry_the_window() {
    let json = |extra: &[&str]| {
        let mut args = vec![
            "render",
            "--width",
            "64",
            "--height",
            "48",
            "-o",
            "/dev/null",
        ];
        args.extend_from_slice(extra);
        args.push("--json");
        let o = specula_ok(&args);
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let v = json(&["--crop", "3,4,10,20"]);
    assert_eq!(v["crop"], serde_json::json!([3, 4, 10, 20]));
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(64), Some(48))
    );
    assert!(json(&[])["crop"].is_null());
    // The summary on standard error names the window.
    let o = specula_ok(&[
        "render",
        "--width",
        "64",
        "--height",
        "48",
        "--crop",
        "3,4,10,20",
        "-o",
        "/dev/null",
    ]);
    assert!(
        stderr(&o).contains("(window 3,4,10,20 of 64x48)"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_windows_are_refused_with_exit_code_2() {
    for (crop, expect) in [
        ("5,5,5,9", "empty window"),
        ("9,0,3,4", "empty window"),
        ("0,0,65,10", "outside the 64x48 image"),
        ("0,40,10,49", "outside the 64x48 image"),
        ("1,2,3", "expected four non-negative integers"),
        ("a,b,c,d", "expected four non-negative integers"),
        ("-1,0,3,4", "expected four non-negative integers"),
    ] {
        let o = specula(&[
            "render",
            "--width",
            "64",
            "--height",
            "48",
            "--crop",
            crop,
            "-o",
            "/dev/null",
        ]);
        assert_eq!(o.status.code(), Some(2), "--crop {crop}");
        let e = stderr(&o);
        assert!(
            e.contains(expect) && e.contains("--crop"),
            "--crop {crop}: {e}"
        );
    }
}

#[test]
fn merge_refuses_gaps_overlaps_mixed_sizes_and_missing_records() {
    let dir = temp_dir("farm-refuse");
    let d = |n: &str| dir.join(n).display().to_string();
    let render_crop = |name: &str, size: &str, crop: &str| {
        let out = d(name);
        specula_ok(&[
            "render", "--width", size, "--height", "40", "--crop", crop, "-o", &out, "--quiet",
        ]);
        out
    };
    let left = render_crop("left.png", "64", "0,0,30,40");
    let right = render_crop("right.png", "64", "30,0,64,40");
    let wide = render_crop("wide.png", "64", "29,0,64,40");
    let narrow = render_crop("narrow.png", "64", "31,0,64,40");
    let other = render_crop("other.png", "65", "30,0,65,40");
    let plain = d("plain.png");
    specula_ok(&[
        "render", "--width", "64", "--height", "40", "-o", &plain, "--quiet",
    ]);
    let out = d("out.png");
    let refuse = |tiles: &[&str], expect: &[&str]| {
        let mut args = vec!["merge", "-o", out.as_str()];
        args.extend_from_slice(tiles);
        let o = specula(&args);
        assert_eq!(o.status.code(), Some(2), "{tiles:?}");
        let e = stderr(&o);
        for x in expect {
            assert!(e.contains(x), "{tiles:?}: `{x}` not in: {e}");
        }
        assert!(!Path::new(&out).exists(), "{tiles:?} wrote {out}");
    };
    refuse(&[&left, &wide], &["overlap", &left, &wide, "pixel 29,0"]);
    refuse(&[&left, &narrow], &["uncovered", "pixel 30,0", "64x40"]);
    refuse(&[&left], &["uncovered", "pixel 30,0"]);
    refuse(&[&left, &other], &[&other, "65x40", "64x40"]);
    refuse(&[&left, &plain], &[&plain, "no crop record"]);
    let junk = crate::common::write(&dir, "junk.png", "not a png");
    refuse(&[&left, &junk.display().to_string()], &["junk.png"]);
    refuse(&[&left, &d("missing.png")], &["cannot read", "missing.png"]);
    specula_ok(&["merge", "-o", &out, &left, &right]);
    assert!(pixels(Path::new(&out)) == pixels(Path::new(&plain)));
    // Two copies of one window overlap.
    match merge(&[
        read_tile(Path::new(&left)).unwrap(),
        read_tile(Path::new(&left)).unwrap(),
    ]) {
        Err(MergeError::Overlap { x: 0, y: 0, .. }) => {}
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_window_renders_alike_on_one_and_two_threads_with_each_kernel() {
    let s = scene(BUSY);
    let window = CropWindow::new([101, 57, 203, 181], 300, 200).unwrap();
    for kernel in [Kernel::Scalar, Kernel::Simd, Kernel::Simd8] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let frame = render(
                    &s,
                    &RenderOptions {
                        kernel,
                        window: Some(window),
                        ..RenderOptions::default()
                    },
                );
                window.cut_tiled(&frame.image).unwrap()
            })
        };
        assert!(run(1) == run(2), "{kernel:?}");
    }
}

/// Runs a script of `deploy/slurm/` with bash, as Slurm would run it for array task `task`.
fn slurm_script(script: &str, task: Option<usize>, args: &[&str]) -> std::process::Output {
    slurm_script_env(script, task, args, &[])
}

/// [`slurm_script`] with more variables in its environment.
fn slurm_script_env(
    script: &str,
    task: Option<usize>,
    args: &[&str],
    env: &[(&str, &str)],
) -> std::process::Output {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("deploy/slurm")
        .join(script);
    let mut cmd = std::process::Command::new("bash");
    cmd.arg(path)
        .args(args)
        .env("SPECULA", env!("CARGO_BIN_EXE_specula"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_CPUS_PER_TASK")
        .env_remove("FRAMES_PER_TASK")
        .envs(env.iter().copied());
    if let Some(t) = task {
        cmd.env("SLURM_ARRAY_TASK_ID", t.to_string());
    }
    cmd.output().expect("run bash")
}

/// The tile script's grid covers an image whose sides do not divide evenly, the merge script
/// assembles it into the full render, and a task past the grid is refused.
#[test]
fn the_slurm_tile_and_merge_scripts_cover_the_image() {
    let dir = temp_dir("farm-slurm-scripts");
    let scene_path = crate::common::write(&dir, "busy.toml", BUSY);
    let scene_arg = scene_path.display().to_string();
    let tiles = dir.join("tiles");
    std::fs::create_dir_all(&tiles).unwrap();
    let tiles_arg = tiles.display().to_string();
    let grid_args = [
        scene_arg.as_str(),
        "301",
        "203",
        "3",
        "2",
        tiles_arg.as_str(),
    ];
    for task in 0..6 {
        let o = slurm_script("render-tiles.sbatch", Some(task), &grid_args);
        assert!(o.status.success(), "task {task}: {}", stderr(&o));
    }
    let o = slurm_script("render-tiles.sbatch", Some(6), &grid_args);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("past the 3 x 2 grid"), "{}", stderr(&o));
    let merged = dir.join("merged.png").display().to_string();
    let o = slurm_script("merge.sbatch", None, &[tiles_arg.as_str(), merged.as_str()]);
    assert!(o.status.success(), "merge: {}", stderr(&o));
    let full = cli_render(
        &dir,
        &scene_path,
        "full.png",
        &["--width", "301", "--height", "203"],
    );
    assert!(pixels(Path::new(&merged)) == pixels(Path::new(&full)));
    let t = read_tile(&tiles.join("tile_0004.png")).unwrap();
    assert_eq!(t.window.corners(), [100, 101, 200, 203]);
    // FRAMES_PER_TASK=3: task 1 renders frames 3, 4 and 5 of an animation.
    let orbit = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/orbit.toml");
    let pattern = dir.join("orbit_##.png").display().to_string();
    let args = [
        orbit.to_str().unwrap(),
        pattern.as_str(),
        "--width",
        "64",
        "--height",
        "48",
    ];
    let o = slurm_script_env(
        "render-array.sbatch",
        Some(1),
        &args,
        &[("FRAMES_PER_TASK", "3")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let frames: Vec<bool> = (0..8)
        .map(|f| dir.join(format!("orbit_{f:02}.png")).exists())
        .collect();
    assert_eq!(
        frames,
        [false, false, false, true, true, true, false, false]
    );
    // Outside an array job, the frame script says how to submit it.
    let o = slurm_script(
        "render-array.sbatch",
        None,
        &[scene_arg.as_str(), "f_#.png"],
    );
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("sbatch --array"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A PNG whose header claims a huge image is refused before its pixels are allocated.
#[test]
fn merge_refuses_a_window_larger_than_it_may_hold() {
    let dir = temp_dir("farm-huge");
    let path = dir.join("huge.png");
    // Written by hand: a header of 100000 x 100000 RGB pixels and a few bytes of data.
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&100_000u32.to_be_bytes());
    ihdr.extend_from_slice(&100_000u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    let mut bytes = b"\x89PNG\r\n\x1a\n".to_vec();
    for (kind, body) in [
        (b"IHDR", ihdr),
        (b"IDAT", vec![0x78, 0x9c, 0, 0]),
        (b"IEND", vec![]),
    ] {
        bytes.extend_from_slice(&(body.len() as u32).to_be_bytes());
        let start = bytes.len();
        bytes.extend_from_slice(kind);
        bytes.extend_from_slice(&body);
        let crc = crc32(&bytes[start..]);
        bytes.extend_from_slice(&crc.to_be_bytes());
    }
    std::fs::write(&path, &bytes).unwrap();
    match read_tile(&path) {
        Err(e @ MergeError::Decode { .. }) => {
            let e = e.to_string();
            assert!(e.contains("huge.png") && e.contains("100000x100000"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The CRC-32 of PNG chunks (ISO 3309, bit by bit).
fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A window of an animation frame is that frame's full render cut, overlays included, and
/// `--skip-existing` leaves an existing window alone.
#[test]
fn a_window_of_an_animation_frame_is_that_frames_render_cut() {
    let dir = temp_dir("farm-frames");
    let scene_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/orbit.toml");
    let size = ["--width", "320", "--height", "240"];
    let full = cli_render(
        &dir,
        &scene_path,
        "full_##.png",
        &[&size[..], &["--frame", "17"]].concat(),
    );
    let full = pixels(Path::new(&full.replace("##", "17")));
    let crop = [&size[..], &["--frame", "17", "--crop", "100,50,229,181"]].concat();
    let out = cli_render(&dir, &scene_path, "crop_##.png", &crop);
    let out = out.replace("##", "17");
    let window = CropWindow::new([100, 50, 229, 181], 320, 240).unwrap();
    assert!(pixels(Path::new(&out)) == window.cut(&full).unwrap());
    let frame_0 = cli_render(&dir, &scene_path, "f0.png", &size);
    assert!(window.cut(&pixels(Path::new(&frame_0))).unwrap() != window.cut(&full).unwrap());
    // Skipped: the file is the one written before (its record and all).
    let before = std::fs::read(&out).unwrap();
    std::fs::write(&out, b"kept").unwrap();
    cli_render(
        &dir,
        &scene_path,
        "crop_##.png",
        &[&crop[..], &["--skip-existing"]].concat(),
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"kept");
    assert!(before.windows(12).any(|w| w == CROP_KEY.as_bytes()));
    // A GIF has no place for the record.
    let gif = dir.join("a.gif").display().to_string();
    let o = specula(&[
        "render",
        &scene_path.display().to_string(),
        "-o",
        &gif,
        "--crop",
        "0,0,8,8",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--crop") && stderr(&o).contains("GIF"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
