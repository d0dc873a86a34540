//! The command line: summaries, JSON, and bad input (exit code 2, one paragraph naming what
//! and where, no output file created or overwritten, never a panic).

use std::path::{Path, PathBuf};

use crate::common::{specula, specula_ok, stderr, temp_dir, write};

const OK_SCENE: &str = "[image]\nwidth = 32\nheight = 24\n[[lights]]\nposition = [1.0, 2.0, 3.0]\n\
                        [[objects]]\nmesh = { sphere = { radius = 1.0, slices = 8, stacks = 4 } }\n";

#[test]
fn render_writes_a_png_and_prints_a_summary() {
    let dir = temp_dir("cli-ok");
    let scene = write(&dir, "s.toml", OK_SCENE);
    let out = dir.join("out.png");
    let o = specula(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        o.stdout.is_empty(),
        "the summary is not data: it goes to stderr"
    );
    let summary = stderr(&o);
    assert_eq!(summary.lines().count(), 1, "one line: {summary}");
    assert!(
        summary.contains("48 triangles in") && summary.contains("pixels shaded"),
        "{summary}"
    );
    let img = image::open(&out).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (32, 24));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn default_scene_renders_with_size_overrides() {
    let dir = temp_dir("cli-default");
    let out = dir.join("demo.png");
    let o = specula(&[
        "render",
        "-o",
        out.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "40",
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(image::open(&out).unwrap().to_rgb8().dimensions(), (64, 40));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn frames_and_json_report_the_contract_keys() {
    let dir = temp_dir("cli-json");
    let scene = write(&dir, "s.toml", OK_SCENE);
    let out = dir.join("o.png");
    let o = specula(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--repeat",
        "3",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let line = String::from_utf8_lossy(&o.stdout);
    assert_eq!(line.lines().count(), 1);
    let v: serde_json::Value = serde_json::from_str(line.trim()).expect("one JSON object");
    for key in [
        "width",
        "height",
        "triangles",
        "frames",
        "ms_per_frame_median",
        "ms_per_frame_min",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {line}");
    }
    assert_eq!(v["frames"], 3);
    assert_eq!(v["triangles"], 48);
    assert!(v["ms_per_frame_min"].as_f64().unwrap() <= v["ms_per_frame_median"].as_f64().unwrap());
    assert!(v["stages_ms_median"]["raster_cpu"].is_number());
    let lanes = v["simd_lanes"].as_u64().unwrap();
    assert_eq!(
        lanes == 16,
        specula::simd::avx512::Avx512::detect().is_some(),
        "{line}"
    );
    assert!(lanes == 8 || lanes == 16, "{line}");
    assert!(out.exists());
    std::fs::remove_dir_all(dir).unwrap();
}

/// Runs a bad scene and checks the error contract. `scene` is the file to pass; `expect` are
/// fragments the message must contain.
fn assert_bad(dir: &Path, scene: &Path, expect: &[&str]) {
    let out = dir.join("existing.png");
    std::fs::write(&out, b"keep me").unwrap();
    let o = specula(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "exit code for {}: {err}",
        scene.display()
    );
    assert!(
        !err.contains("panicked") && !err.contains("backtrace") && !err.contains("internal error"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "one paragraph: {err}");
    for e in expect {
        assert!(
            err.contains(e),
            "{} should mention `{e}`: {err}",
            scene.display()
        );
    }
    assert_eq!(std::fs::read(&out).unwrap(), b"keep me", "output untouched");
    assert!(o.stdout.is_empty());
}

/// Runs `specula args` and checks that it fails with exit code `code`, without a panic and
/// without printing to standard output, and that its message contains every fragment of
/// `expect`.
fn assert_fails(args: &[&str], code: i32, expect: &[&str]) {
    let o = specula(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for e in expect {
        assert!(err.contains(e), "{args:?} should mention `{e}`: {err}");
    }
    assert!(o.stdout.is_empty(), "{args:?}: nothing printed");
}

fn bad_scene(dir: &Path, name: &str, text: &str, expect: &[&str]) {
    let p = write(dir, name, text);
    let mut all = vec![name];
    all.extend_from_slice(expect);
    assert_bad(dir, &p, &all);
}

#[test]
fn bad_scenes_are_reported_with_file_line_and_key() {
    let dir = temp_dir("cli-bad");
    let sphere = "[[objects]]\nmesh = { sphere = { radius = 1.0, slices = 8, stacks = 4 } }\n";
    let cases: &[(&str, String, &[&str])] = &[
        ("malformed.toml", "[image\nwidth = 3\n".into(), &[":1:"]),
        (
            "unknown_key.toml",
            "[camera]\nfov = 40.0\n".into(),
            &[":2:", "fov"],
        ),
        (
            "unknown_section.toml",
            "[lightning]\nshading = \"phong\"\n".into(),
            &[":1:", "lightning"],
        ),
        (
            "wrong_type.toml",
            "[image]\nwidth = \"wide\"\n".into(),
            &[":2:", "image.width"],
        ),
        (
            "bad_enum.toml",
            "[lighting]\nspecular = \"cook-torrance\"\n".into(),
            &[":2:", "lighting.specular", "blinn"],
        ),
        (
            "bad_material.toml",
            format!("{sphere}material = \"gold\"\n"),
            &[":3:", "objects[0].material", "gold"],
        ),
        (
            "nan.toml",
            "[[lights]]\nposition = [0.0, nan, 1.0]\n".into(),
            &[":2:", "lights[0].position", "finite"],
        ),
        (
            "inf.toml",
            "[materials.m]\ndiffuse = [inf, 0.0, 0.0]\n".into(),
            &[":2:", "finite"],
        ),
        (
            "width0.toml",
            "[image]\nwidth = 0\n".into(),
            &[":2:", "image.width", "1..=16384"],
        ),
        (
            "width_big.toml",
            "[image]\nheight = 16385\n".into(),
            &[":2:", "image.height"],
        ),
        (
            "fov.toml",
            "[camera]\nfov_y = 0.0\n".into(),
            &[":2:", "camera.fov_y"],
        ),
        (
            "near.toml",
            "[camera]\nnear = -1.0\n".into(),
            &[":2:", "camera.near"],
        ),
        (
            "far.toml",
            "[camera]\nnear = 5.0\nfar = 5.0\n".into(),
            &[":3:", "camera.far"],
        ),
        (
            "eye.toml",
            "[camera]\neye = [1.0, 1.0, 1.0]\ntarget = [1.0, 1.0, 1.0]\n".into(),
            &[":3:", "camera.target"],
        ),
        (
            "up.toml",
            "[camera]\neye = [0.0, 5.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\n"
                .into(),
            &[":4:", "camera.up"],
        ),
        (
            "attenuation.toml",
            "[[lights]]\nposition = [0.0, 1.0, 0.0]\nattenuation = [0.0, 0.0, 0.0]\n".into(),
            &[":3:", "attenuation"],
        ),
        (
            "direction.toml",
            "[[lights]]\ndirection = [0.0, 0.0, 0.0]\n".into(),
            &[":2:", "lights[0].direction"],
        ),
        (
            "shininess.toml",
            "[materials.m]\nshininess = -2.0\n".into(),
            &[":2:", "materials.m.shininess"],
        ),
        (
            "tessellation.toml",
            "[[objects]]\nmesh = { sphere = { slices = 100000, stacks = 100000 } }\n".into(),
            &[":2:", "objects[0].mesh"],
        ),
        (
            "generator.toml",
            "[[objects]]\nmesh = { teapot = { size = 1.0 } }\n".into(),
            &[":2:", "teapot"],
        ),
        (
            "scale.toml",
            format!("{sphere}scale = 0.0\n"),
            &[":3:", "objects[0].scale"],
        ),
    ];
    for (name, text, expect) in cases {
        bad_scene(&dir, name, text, expect);
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_files_are_reported() {
    let dir = temp_dir("cli-files");
    // Binary and non-UTF-8 scene files.
    let bin = dir.join("binary.toml");
    std::fs::write(&bin, [0x89, b'P', b'N', b'G', 0, 0, 1, 2]).unwrap();
    assert_bad(&dir, &bin, &["binary.toml", "not a text file"]);
    let latin = dir.join("latin1.toml");
    std::fs::write(&latin, b"[image]\nbackground = [0.0, 0.0, 0.0] # caf\xe9\n").unwrap();
    assert_bad(&dir, &latin, &["latin1.toml", "line 2"]);
    // A missing scene, and a directory as the scene.
    assert_bad(&dir, &dir.join("nope.toml"), &["nope.toml"]);
    assert_bad(&dir, &dir, &["is a directory"]);
    // Mesh files: missing, a directory, bad statements and indices.
    let mesh = |name: &str, obj: Option<&str>| -> PathBuf {
        let scene = format!("[[objects]]\nmesh = \"{name}\"\n");
        if let Some(obj) = obj {
            write(&dir, name, obj);
        }
        write(&dir, &format!("{name}.toml"), &scene)
    };
    std::fs::create_dir_all(dir.join("meshdir.obj")).unwrap();
    assert_bad(
        &dir,
        &mesh("missing.obj", None),
        &["missing.obj", "objects[0].mesh", ":2:"],
    );
    assert_bad(
        &dir,
        &mesh("meshdir.obj", None),
        &["meshdir.obj", "directory"],
    );
    assert_bad(
        &dir,
        &mesh("zero.obj", Some("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")),
        &["zero.obj", ":4:"],
    );
    assert_bad(
        &dir,
        &mesh("range.obj", Some("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")),
        &["range.obj", ":4:"],
    );
    assert_bad(
        &dir,
        &mesh("short.obj", Some("v 0 0 0\nv 1 0 0\nf 1 2\n")),
        &["short.obj", ":3:"],
    );
    assert_bad(
        &dir,
        &mesh("stmt.obj", Some("v 0 0 0\nbogus 1 2 3\n")),
        &["stmt.obj", ":2:", "bogus"],
    );
    assert_bad(
        &dir,
        &mesh("nan.obj", Some("v 0 nan 0\n")),
        &["nan.obj", ":1:"],
    );
    let bin_obj = dir.join("bin.obj");
    std::fs::write(&bin_obj, [b'v', b' ', 0xff, 0xfe, 0]).unwrap();
    assert_bad(
        &dir,
        &mesh("bin.obj", None),
        &["bin.obj", "not a text file"],
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_options_exit_with_2() {
    let dir = temp_dir("cli-opts");
    let scene = write(&dir, "s.toml", OK_SCENE);
    let out = dir.join("o.png");
    let (scene, out_path) = (scene.to_str().unwrap(), out.to_str().unwrap());
    let with = |extra: &[&'static str]| {
        let mut v = vec!["render", scene, "-o", out_path];
        v.extend_from_slice(extra);
        v
    };
    for args in [
        with(&["--width", "0"]),
        with(&["--height", "20000"]),
        with(&["--threads", "0"]),
        with(&["--kernel", "gpu"]),
        vec!["render", scene],
    ] {
        let o = specula(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn overlays_move_with_the_overridden_size_and_errors_name_the_scene() {
    let dir = temp_dir("cli-overlay-size");
    let scene = write(
        &dir,
        "ov.toml",
        &format!("{OK_SCENE}[[overlays]]\npixel = [16, 12]\n[[overlays]]\npixel = [0, 0]\n"),
    );
    let out = dir.join("o.png");
    let (scene, out_path) = (scene.to_str().unwrap(), out.to_str().unwrap());
    // At the scene's own 32x24 the first overlay (the sphere's center) is valid and the
    // second (a corner) shows the background. At 16x12 both move with the image: the first
    // to the sphere's center (8, 6), the second to the corner, still background. At 8x24
    // the field of view keeps its height, so the corner's point leaves the narrower image.
    for (size, expect) in [
        (vec![], vec!["ov.toml: ", "overlays[1]", "background"]),
        (
            vec!["--width", "16", "--height", "12"],
            vec!["ov.toml: ", "overlays[1]", "pixel (0, 0)", "background"],
        ),
        (
            vec!["--width", "8"],
            vec![
                "ov.toml: ",
                "overlays[1].pixel [0, 0]",
                "outside the image",
                "8x24",
            ],
        ),
    ] {
        let mut args = vec!["render", scene, "-o", out_path];
        args.extend(&size);
        assert_fails(&args, 2, &expect);
        assert!(!out.exists(), "{args:?}");
    }
    // With the corner's overlay gone, the scaled image draws the first one.
    let one = write(
        &dir,
        "one.toml",
        &format!("{OK_SCENE}[[overlays]]\npixel = [16, 12]\n"),
    );
    let o = specula(&[
        "render",
        one.to_str().unwrap(),
        "-o",
        out_path,
        "--width",
        "64",
        "--height",
        "48",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn diagram_writes_the_figure_and_bad_options_name_their_flag() {
    let dir = temp_dir("cli-diagram");
    let (png, svg) = (dir.join("fig.png"), dir.join("fig.svg"));
    let (png_path, svg_path) = (png.to_str().unwrap(), svg.to_str().unwrap());
    let o = specula(&[
        "diagram",
        "-o",
        png_path,
        "--svg",
        svg_path,
        "--light-angle=30",
        "--view-angle=-20",
        "--size=400,300",
        "--vectors=n,l,v,r",
        "--equations",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (400, 300));
    let background = *img.get_pixel(0, 0);
    let drawn = img.pixels().filter(|&&p| p != background).count();
    assert!(drawn > 2_000, "the figure draws something: {drawn} pixels");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("<svg") && text.trim_end().ends_with("</svg>"),
        "{text}"
    );
    std::fs::remove_file(&png).unwrap();
    for (arg, flag) in [
        ("--light-angle=95", "--light-angle: light_angle_deg = 95"),
        ("--view-angle=-90", "--view-angle: view_angle_deg = -90"),
        ("--eta=0,1.5", "--eta: eta_l = 0"),
        ("--eta=1,inf", "--eta: eta_t = inf"),
        ("--size=5,100", "--size: width = 5"),
        ("--vectors=n,q", "--vectors: unknown vector `q`"),
    ] {
        assert_fails(&["diagram", "-o", png_path, arg], 2, &[flag]);
        assert!(!png.exists(), "{arg}: no figure written");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn explain_outside_the_image_names_the_flag_and_the_range() {
    let dir = temp_dir("cli-explain");
    let scene = write(&dir, "s.toml", OK_SCENE);
    for (pixel, size, expect) in [
        (
            "32,0",
            None,
            "outside the 32x24 image; expected 0 <= x < 32 and 0 <= y < 24",
        ),
        (
            "20,12",
            Some(["--width", "16", "--height", "12"]),
            "outside the 16x12 image",
        ),
    ] {
        let mut args = vec!["explain", scene.to_str().unwrap(), "--pixel", pixel];
        args.extend(size.iter().flatten());
        assert_fails(&args, 2, &["--pixel: ", expect]);
    }
    // Not a pixel at all: the part that does not parse, and what was expected.
    for (pixel, expect) in [
        (
            "-1,0",
            "`-1` is not valid; expected two non-negative integers",
        ),
        (
            "3",
            "expected two non-negative integers separated by a comma, like 1,2",
        ),
    ] {
        let arg = format!("--pixel={pixel}");
        assert_fails(&["explain", scene.to_str().unwrap(), &arg], 2, &[expect]);
    }
    // Inside, it explains (the sphere's center pixel).
    let o = specula(&["explain", scene.to_str().unwrap(), "--pixel", "16,12"]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn output_paths_are_checked_before_any_work() {
    let dir = temp_dir("cli-output");
    let scene = write(&dir, "s.toml", OK_SCENE);
    let scene = scene.to_str().unwrap();
    let missing = dir.join("no-such-dir");
    let in_missing = missing.join("o.png");
    let jpg = dir.join("o.jpg");
    let (in_missing, jpg) = (in_missing.to_str().unwrap(), jpg.to_str().unwrap());
    for (args, code, expect) in [
        (vec!["render", scene, "-o", in_missing], 1, "does not exist"),
        (
            vec!["render", scene, "-o", jpg],
            2,
            "expected a .png file path",
        ),
        (vec!["diagram", "-o", jpg], 2, "expected a .png file path"),
    ] {
        assert_fails(&args, code, &[expect]);
    }
    assert!(!dir.join("o.jpg").exists() && !missing.exists());
    // A diagram whose SVG cannot be written writes no PNG either.
    let png = dir.join("fig.png");
    let svg = missing.join("fig.svg");
    let o = specula(&[
        "diagram",
        "-o",
        png.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(!png.exists(), "no half-written output");
    // An upper-case extension and no extension are fine: the file is a PNG.
    for name in ["O.PNG", "plain"] {
        let out = dir.join(name);
        let o = specula(&["render", scene, "-o", out.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let img = image::load_from_memory(&std::fs::read(&out).unwrap()).unwrap();
        assert_eq!(img.to_rgb8().dimensions(), (32, 24));
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn standard_output_carries_only_data_and_quiet_silences_the_summary() {
    let dir = temp_dir("cli-stdout");
    let scene = write(&dir, "s.toml", OK_SCENE);
    let (scene, file) = (scene.to_str().unwrap(), dir.join("f.png"));
    // `-o -`: the PNG on stdout, the same bytes as the file; the summary on stderr.
    let piped = specula_ok(&["render", scene, "-o", "-", "--threads", "1"]);
    let to_file = specula_ok(&[
        "render",
        scene,
        "-o",
        file.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert!(piped.stdout.starts_with(b"\x89PNG\r\n\x1a\n"));
    assert_eq!(piped.stdout, std::fs::read(&file).unwrap());
    assert!(
        stderr(&piped).contains("-> standard output"),
        "{}",
        stderr(&piped)
    );
    assert!(to_file.stdout.is_empty());
    // One thread is "1 thread".
    assert!(
        stderr(&to_file).contains("on 1 thread ->"),
        "{}",
        stderr(&to_file)
    );
    // --quiet: nothing on stderr, the same image.
    let quiet = specula_ok(&["render", scene, "-o", "-", "--threads", "1", "--quiet"]);
    assert!(quiet.stderr.is_empty(), "{}", stderr(&quiet));
    assert_eq!(quiet.stdout, piped.stdout);
    // explain prints its data on stdout, nothing on stderr.
    let e = specula_ok(&["explain", scene, "--pixel", "16,12", "-q"]);
    assert!(String::from_utf8_lossy(&e.stdout).contains("rgb8 = "));
    assert!(e.stderr.is_empty());
    // The PNG and the JSON line cannot share stdout.
    assert_fails(
        &["render", scene, "-o", "-", "--json"],
        2,
        &["-o -", "--json"],
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn timed_frames_report_the_median_and_the_minimum() {
    let dir = temp_dir("cli-frames-summary");
    let scene = write(&dir, "s.toml", OK_SCENE);
    let out = dir.join("o.png");
    let o = specula_ok(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--repeat",
        "4",
        "--threads",
        "2",
    ]);
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("ms median, ") && err.contains("ms min over 4 renders on 2 threads"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn command_line_errors_share_one_style_and_exit_code() {
    for args in [
        &["render", "--bogus"][..],
        &["render"][..],
        &["explain", "--pixel", "a,b"][..],
        &["frobnicate"][..],
    ] {
        let o = specula(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("specula: error: "), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}");
    }
    // --help is data, on stdout, exit 0.
    let help = specula_ok(&["render", "--help"]);
    assert!(String::from_utf8_lossy(&help.stdout).contains("--quiet"));
}

#[test]
fn diagram_writes_svg_alone_or_png_to_standard_output() {
    let dir = temp_dir("cli-diagram-outputs");
    let svg = dir.join("fig.svg");
    let o = specula_ok(&["diagram", "--svg", svg.to_str().unwrap()]);
    assert!(o.stdout.is_empty());
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    let png = dir.join("fig.png");
    specula_ok(&["diagram", "-o", png.to_str().unwrap()]);
    let piped = specula_ok(&["diagram", "-o", "-"]);
    assert_eq!(piped.stdout, std::fs::read(&png).unwrap());
    assert_fails(&["diagram"], 2, &["-o fig.png", "--svg fig.svg"]);
    assert_fails(
        &["diagram", "-o", "-", "--svg", "-"],
        2,
        &["standard output"],
    );
    // No temporary file is left behind.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    std::fs::remove_dir_all(dir).unwrap();
}
