//! Animation: interpolation against values computed by hand, the turntable, frame 0 as the
//! static scene, errors that name the key, and the command line's frames (`#` patterns,
//! `--skip-existing`, determinism across threads and frame order, animated GIFs).

use std::path::{Path, PathBuf};

use glam::Vec3;
use specula::lighting::LightSource;
use specula::scene::Scene;
use specula::scene::animation::Animation;

use crate::common::{render_default, specula, specula_ok, stderr, temp_dir, write};

fn animation(text: &str) -> Animation {
    Animation::parse(text, "test.toml", Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

fn error(text: &str) -> String {
    match Animation::parse(text, "test.toml", Path::new(".")) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn fov_at(a: &Animation, frame: u32) -> f32 {
    a.frame(frame).unwrap().camera.fov_y_deg()
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-4
}

const LIGHT: &str = "[[lights]]\nposition = [1.0, 2.0, 3.0]\n";

#[test]
fn linear_keys_interpolate_and_hold_at_both_ends() {
    let a = animation(
        "[animation]\nframes = 20\n[[animation.tracks]]\ntarget = \"camera.fov_y\"\n\
         keys = [[2, 30.0], [12, 50.0]]\n",
    );
    assert_eq!(a.frames(), 20);
    for (frame, want) in [(0, 30.0), (1, 30.0), (2, 30.0), (7, 40.0), (9, 44.0)] {
        assert!(
            close(fov_at(&a, frame), want),
            "frame {frame}: {}",
            fov_at(&a, frame)
        );
    }
    for frame in 12..20 {
        assert_eq!(fov_at(&a, frame), 50.0, "held after the last key");
    }
    // A vector, component by component: halfway from [0, 0, 0] to [10, -20, 4].
    let a = animation(&format!(
        "{LIGHT}[animation]\nframes = 11\n[[animation.tracks]]\ntarget = \"lights[0].position\"\n\
         keys = [[0, [0, 0, 0]], [10, [10.0, -20.0, 4.0]]]\n"
    ));
    let LightSource::Point(p) = a.frame(5).unwrap().lights[0].source else {
        panic!("a point light");
    };
    assert!((p - Vec3::new(5.0, -10.0, 2.0)).length() < 1e-5, "{p:?}");
}

#[test]
fn smooth_keys_follow_catmull_rom_by_hand() {
    // Keys 30, 40, 60 at frames 0, 10, 20. The tangent at the inner key is the slope between
    // its neighbours, (60 - 30) / 20 = 1.5 per frame; at the end keys it is 0. On a segment
    // of h = 10 frames at u = 1/2 the Hermite weights are 1/2, 1/8, 1/2, -1/8:
    //   frame 5:  30/2 + 0 + 40/2 - (10 * 1.5)/8 = 33.125
    //   frame 15: 40/2 + (10 * 1.5)/8 + 60/2 - 0 = 51.875
    // and frame 12 is u = 0.2 on the second segment, with weights 2u^3-3u^2+1 = 0.896,
    // u^3-2u^2+u = 0.128, 3u^2-2u^3 = 0.104, u^3-u^2 = -0.032:
    //   frame 12: 40 * 0.896 + 10 * 1.5 * 0.128 + 60 * 0.104 + 0 = 35.84 + 1.92 + 6.24 = 44
    let a = animation(
        "[animation]\nframes = 30\n[[animation.tracks]]\ntarget = \"camera.fov_y\"\n\
         keys = [[0, 30], [10, 40], [20, 60]]\ninterpolation = \"smooth\"\n",
    );
    for (frame, want) in [(5, 33.125), (15, 51.875), (12, 44.0)] {
        assert!(
            close(fov_at(&a, frame), want),
            "frame {frame}: {}",
            fov_at(&a, frame)
        );
    }
    assert_eq!(fov_at(&a, 0), 30.0);
    assert_eq!(fov_at(&a, 10), 40.0, "a key frame is the key's value");
    for frame in 20..30 {
        assert_eq!(fov_at(&a, frame), 60.0, "held after the last key");
    }
    // Two keys: the zero end tangents make it smoothstep, 3u^2 - 2u^3 of the way.
    let a = animation(
        "[animation]\nframes = 5\n[[animation.tracks]]\ntarget = \"camera.fov_y\"\n\
         keys = [[0, 20], [4, 60]]\ninterpolation = \"smooth\"\n",
    );
    assert!(
        close(fov_at(&a, 1), 20.0 + 40.0 * 0.15625),
        "{}",
        fov_at(&a, 1)
    );
}

#[test]
fn a_turntable_orbits_the_eye_about_the_axis_through_the_target() {
    let a = animation(
        "[camera]\neye = [1.0, 2.0, 5.0]\ntarget = [1.0, 0.0, 0.0]\n\
         [animation]\nframes = 4\n[animation.turntable]\naxis = [0, 2, 0]\ndegrees = 360\n",
    );
    // Right-handed about +Y: the offset (0, 2, 5) from the target turns to (5, 2, 0), then
    // (0, 2, -5); the height along the axis stays.
    let eye = |f| a.frame(f).unwrap().camera.eye();
    assert_eq!(
        eye(0),
        Vec3::new(1.0, 2.0, 5.0),
        "frame 0 is the eye as written"
    );
    assert!(
        (eye(1) - Vec3::new(6.0, 2.0, 0.0)).length() < 1e-4,
        "{:?}",
        eye(1)
    );
    assert!(
        (eye(2) - Vec3::new(1.0, 2.0, -5.0)).length() < 1e-4,
        "{:?}",
        eye(2)
    );
    assert_eq!(a.frame(3).unwrap().camera.target(), Vec3::X);
}

/// The scene text of `examples/orbit.toml` without its `[animation]` tables.
fn without_animation(text: &str) -> String {
    text.split("\n[animation]")
        .next()
        .expect("text before [animation]")
        .to_string()
}

#[test]
fn frame_0_renders_the_static_scene_pixel_for_pixel() {
    // Every kind of target whose first key equals the static value, with an `up` that is not
    // unit length (the camera keeps it normalized: frame 0 must not normalize it twice).
    let base = "[image]\nwidth = 96\nheight = 72\nbackground = [0.1, 0.2, 0.3]\n\
        [camera]\neye = [0.3, 1.1, 4.7]\ntarget = [0.1, 0.2, 0.0]\nup = [0.3, 1.7, 0.1]\nfov_y = 43.0\n\
        [[lights]]\nposition = [-3.0, 4.0, 2.0]\n[[lights]]\ndirection = [1.0, 0.3, 0.2]\n\
        diffuse = [0.3, 0.4, 0.5]\n\
        [materials.m]\ndiffuse = [0.7, 0.2, 0.1]\nspecular = [0.9, 0.9, 0.9]\nshininess = 33.0\n\
        [[objects]]\nmesh = { sphere = { radius = 1.0, slices = 24, stacks = 12 } }\n\
        material = \"m\"\ntranslate = [0.2, 0.1, 0.0]\nrotate = [10.0, 20.0, 30.0]\nscale = [1.0, 0.9, 1.1]\n";
    let tracks = [
        ("camera.eye", "[0.3, 1.1, 4.7]", "[0.0, 3.0, 4.0]"),
        ("camera.target", "[0.1, 0.2, 0.0]", "[0.0, 0.0, 0.0]"),
        ("camera.fov_y", "43.0", "50.0"),
        ("image.background", "[0.1, 0.2, 0.3]", "[0.0, 0.0, 0.0]"),
        ("lights[0].position", "[-3.0, 4.0, 2.0]", "[3.0, 4.0, 2.0]"),
        ("lights[1].direction", "[1.0, 0.3, 0.2]", "[-1.0, 0.3, 0.2]"),
        ("lights[1].diffuse", "[0.3, 0.4, 0.5]", "[0.5, 0.4, 0.3]"),
        ("materials.m.shininess", "33.0", "5.0"),
        ("materials.m.diffuse", "[0.7, 0.2, 0.1]", "[0.1, 0.2, 0.7]"),
        ("objects[0].translate", "[0.2, 0.1, 0.0]", "[1.0, 0.0, 0.0]"),
        (
            "objects[0].rotate",
            "[10.0, 20.0, 30.0]",
            "[0.0, 90.0, 0.0]",
        ),
        ("objects[0].scale", "[1.0, 0.9, 1.1]", "2.0"),
    ];
    let mut text = format!("{base}[animation]\nframes = 3\n");
    for (target, first, last) in tracks {
        text += &format!(
            "[[animation.tracks]]\ntarget = \"{target}\"\nkeys = [[0, {first}], [2, {last}]]\ninterpolation = \"smooth\"\n"
        );
    }
    let a = animation(&text);
    let still = crate::common::scene(base);
    let frame0 = a.frame(0).unwrap();
    assert_eq!(frame0.camera, still.camera);
    assert_eq!(
        render_default(&frame0).image.to_framebuffer().pixels(),
        render_default(&still).image.to_framebuffer().pixels()
    );
    // ... and the last frame is another picture, so the tracks did reach the scene.
    let last = a.frame(2).unwrap();
    assert_ne!(
        render_default(&last).image.to_framebuffer().pixels(),
        render_default(&still).image.to_framebuffer().pixels()
    );
    assert_eq!(last.objects[0].transform.scale, Vec3::splat(2.0));
    assert_eq!(
        last.objects[0].materials.back.shininess, 5.0,
        "back = front"
    );

    // The orbit example: frame 0 is the scene without its [animation].
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/orbit.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let orbit = animation(&text);
    let still = crate::common::scene(&without_animation(&text));
    assert!(orbit.frames() > 1 && still.overlays.len() == 1);
    assert_eq!(
        render_default(&orbit.frame(0).unwrap())
            .image
            .to_framebuffer()
            .pixels(),
        render_default(&still).image.to_framebuffer().pixels()
    );
    // Scene::parse gives frame 0 too.
    let parsed = Scene::parse(&text, "orbit.toml", Path::new(".")).unwrap();
    assert_eq!(
        parsed.lights[0].source,
        orbit.frame(0).unwrap().lights[0].source
    );
}

#[test]
fn a_material_track_changes_the_objects_that_use_it_front_and_back() {
    let a = animation(
        "[materials.a]\ndiffuse = [1, 0, 0]\n[materials.b]\ndiffuse = [0, 1, 0]\n\
         [[objects]]\nmesh = { cube = { } }\nmaterial = \"a\"\n\
         [[objects]]\nmesh = { cube = { } }\nmaterial = \"b\"\nback_material = \"a\"\n\
         [animation]\nframes = 2\n[[animation.tracks]]\ntarget = \"materials.a.diffuse\"\n\
         keys = [[0, [1, 0, 0]], [1, [0, 0, 1, 1]]]\n",
    );
    let s = a.frame(1).unwrap();
    assert_eq!(s.objects[0].materials.front.diffuse, Vec3::Z);
    assert_eq!(s.objects[0].materials.back.diffuse, Vec3::Z);
    assert_eq!(
        s.objects[1].materials.front.diffuse,
        Vec3::Y,
        "b is not animated"
    );
    assert_eq!(s.objects[1].materials.back.diffuse, Vec3::Z);
}

#[test]
fn a_scene_without_animation_is_one_frame() {
    let a = animation(LIGHT);
    assert_eq!((a.frames(), a.is_animated()), (1, false));
    let e = a.frame(1).unwrap_err().to_string();
    assert!(e.contains("frame 1") && e.contains("0..=0"), "{e}");
}

#[test]
fn errors_name_the_key_and_the_line() {
    let head =
        "[camera]\nfov_y = 40\n[[objects]]\nmesh = { cube = { } }\n[materials.m]\nshininess = 4\n";
    let track = |target: &str, keys: &str| {
        format!(
            "{head}{LIGHT}[animation]\nframes = 10\n[[animation.tracks]]\ntarget = \"{target}\"\nkeys = {keys}\n"
        )
    };
    // Line numbers: head 6 lines, light 2, then [animation] on 9, frames 10, the track's
    // table 11, target 12, keys 13.
    for (text, fragments) in [
        (
            track("camera.eyes", "[[0, [1, 2, 3]]]"),
            vec![
                "test.toml:12:",
                "animation.tracks[0].target",
                "camera.eyes",
                "camera.eye,",
            ],
        ),
        (
            track("lights[1].position", "[[0, [1, 2, 3]]]"),
            vec!["test.toml:12:", "lights[1] does not exist", "1 lights"],
        ),
        (
            track("materials.x.diffuse", "[[0, [1, 2, 3]]]"),
            vec!["animation.tracks[0].target", "no material `x`", "m"],
        ),
        (
            track("camera.eye", "[[0, 5.0]]"),
            vec![
                "test.toml:13:",
                "animation.tracks[0].keys[0]",
                "a vector [x, y, z]",
                "found a number",
            ],
        ),
        (
            track("camera.fov_y", "[[0, [1, 2, 3]]]"),
            vec![
                "animation.tracks[0].keys[0]",
                "takes a number",
                "a list of 3 numbers",
            ],
        ),
        (
            track("objects[0].translate", "[[0, [1, 2]]]"),
            vec!["animation.tracks[0].keys[0]", "a list of 2 numbers"],
        ),
        (
            track("camera.fov_y", "[[0, 30], [5, 40], [3, 50]]"),
            vec![
                "animation.tracks[0].keys[2]",
                "out of order",
                "after frame 5",
            ],
        ),
        (
            track("camera.fov_y", "[[0, 30], [10, 40]]"),
            vec![
                "animation.tracks[0].keys[1]",
                "frame 10 is outside",
                "0..=9",
            ],
        ),
        (
            track("camera.fov_y", "[[0.5, 30]]"),
            vec!["animation.tracks[0].keys[0]", "integer frame"],
        ),
        (
            track("camera.fov_y", "[[0, 30, 40]]"),
            vec!["animation.tracks[0].keys[0]", "[frame, value]"],
        ),
        (
            track("camera.fov_y", "[]"),
            vec!["animation.tracks[0].keys", "at least one key"],
        ),
        // The same checks as the static key, at the frame where the value goes wrong.
        (
            track("camera.fov_y", "[[0, 30], [9, 200]]"),
            vec![
                "test.toml:11:",
                "animation.tracks[0]",
                "camera.fov_y at frame",
                "(0, 180)",
            ],
        ),
        (
            track("objects[0].scale", "[[0, 1.0], [8, -1.0]]"),
            vec![
                "animation.tracks[0]",
                "objects[0].scale at frame 4",
                "non-zero scale",
            ],
        ),
        (
            track("materials.m.shininess", "[[0, 4], [1, -2]]"),
            vec!["materials.m.shininess at frame 1", ">= 0"],
        ),
        (
            track("camera.eye", "[[0, [0, 0, 5]], [9, [0, 0, 0]]]"),
            vec!["camera.eye at frame 9", "eye and target are the same point"],
        ),
        (
            track("lights[0].direction", "[[0, [0, 0, 1]]]"),
            vec!["lights[0] is a point light", "lights[0].position"],
        ),
    ] {
        let e = error(&text);
        for f in fragments {
            assert!(e.contains(f), "missing `{f}` in: {e}\n{text}");
        }
    }
    let e = error("[animation]\nfps = 30\n");
    assert!(
        e.contains("animation.frames") && e.contains("test.toml:1:"),
        "{e}"
    );
    let e = error("[animation]\nframes = 0\n");
    assert!(e.contains("animation.frames") && e.contains("1..="), "{e}");
    let e = error("[animation]\nframes = 2\nfps = 0\n");
    assert!(e.contains("animation.fps") && e.contains(":3:"), "{e}");
    let e = error("[animation]\nframes = 2\nspeed = 1\n");
    assert!(e.contains("speed") && e.contains(":3:"), "{e}");
    let e = error("[animation]\nframes = 2\n[animation.turntable]\naxis = [0, 0, 0]\n");
    assert!(
        e.contains("animation.turntable.axis") && e.contains(":4:"),
        "{e}"
    );
    let e = error(
        "[animation]\nframes = 2\n[[animation.tracks]]\ntarget = \"camera.fov_y\"\nkeys = [[0, 30]]\n\
         [[animation.tracks]]\ntarget = \"camera.fov_y\"\nkeys = [[0, 30]]\n",
    );
    assert!(
        e.contains("animation.tracks[1].target") && e.contains("already animated"),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------
// The command line.

fn orbit() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/orbit.toml")
        .display()
        .to_string()
}

/// Renders frames of the orbit example, small, with extra arguments.
fn render_orbit(extra: &[&str]) -> std::process::Output {
    let scene = orbit();
    let mut args = vec!["render", &scene, "--width", "80", "--height", "60"];
    args.extend_from_slice(extra);
    specula(&args)
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn hash_patterns_name_the_frames_and_one_name_takes_one_frame() {
    let dir = temp_dir("anim-pattern");
    let pattern = dir.join("f_####.png");
    let o = render_orbit(&["--frame", "3..5", "-o", s(&pattern), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["f_0003.png", "f_0004.png", "f_0005.png"]);
    assert_ne!(
        read(&dir.join("f_0003.png")),
        read(&dir.join("f_0005.png")),
        "the light moved"
    );

    for (args, fragments) in [
        (
            vec!["--frame", "0..1", "-o"],
            vec!["--frame 0..1 renders 2 frames", "# pattern"],
        ),
        (
            vec!["--animation", "-o"],
            vec!["--animation renders 48 frames", "# pattern"],
        ),
        (
            vec!["--frame", "48", "-o"],
            vec!["--frame 48", "48 frames (0..=47)"],
        ),
        (vec!["--frame", "5..2", "-o"], vec!["runs backward"]),
        (vec!["--frame", "x", "-o"], vec!["not a frame number"]),
    ] {
        let one = dir.join("one.png");
        let mut args = args;
        args.push(s(&one));
        let o = render_orbit(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let e = stderr(&o);
        for f in fragments {
            assert!(e.contains(f), "{args:?}: missing `{f}` in {e}");
        }
        assert!(!one.exists());
    }
    let o = specula(&["render", "-o", s(&dir.join("d.png")), "--frame", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("one frame (0)"), "{}", stderr(&o));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn frames_are_the_same_bytes_on_1_and_2_threads_and_in_any_order() {
    let dir = temp_dir("anim-determinism");
    let run = |name: &str, extra: &[&str]| -> PathBuf {
        let sub = dir.join(name);
        std::fs::create_dir_all(&sub).unwrap();
        let pattern = sub.join("f_##.png");
        let mut args = vec!["-o", s(&pattern), "--quiet"];
        args.extend_from_slice(extra);
        let o = render_orbit(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        sub
    };
    let one = run("t1", &["--frame", "10..13", "--threads", "1"]);
    let two = run("t2", &["--frame", "10..13", "--threads", "2"]);
    // Backward, one process per frame: no frame depends on the one rendered before.
    let single = dir.join("single");
    std::fs::create_dir_all(&single).unwrap();
    for f in ["13", "11", "12", "10"] {
        let sub = run("single", &["--frame", f, "--threads", "2"]);
        assert_eq!(sub, single);
    }
    for f in 10..=13 {
        let name = format!("f_{f}.png");
        let a = read(&one.join(&name));
        assert_eq!(a, read(&two.join(&name)), "frame {f}: 1 vs 2 threads");
        assert_eq!(
            a,
            read(&single.join(&name)),
            "frame {f}: alone vs in a range"
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn skip_existing_leaves_written_frames_and_renders_the_rest() {
    let dir = temp_dir("anim-skip");
    let pattern = dir.join("f_###.png");
    let o = render_orbit(&["--frame", "0..2", "-o", s(&pattern), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let f2 = read(&dir.join("f_002.png"));
    // A node failed after frame 1: frame 2 is missing, and frame 1 holds a marker.
    std::fs::remove_file(dir.join("f_002.png")).unwrap();
    std::fs::write(dir.join("f_001.png"), b"marker").unwrap();
    let o = render_orbit(&[
        "--frame",
        "0..2",
        "-o",
        s(&pattern),
        "--skip-existing",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&dir.join("f_001.png")), b"marker", "left as it was");
    assert_eq!(read(&dir.join("f_002.png")), f2, "rendered again, the same");
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let frames: Vec<(u64, bool)> = lines
        .iter()
        .map(|v| (v["frame"].as_u64().unwrap(), v.get("skipped").is_some()))
        .collect();
    assert_eq!(frames, [(0, true), (1, true), (2, false)], "{lines:?}");
    assert!(lines[2]["output"].as_str().unwrap().ends_with("f_002.png"));
    // Without the flag every frame is written again.
    let o = render_orbit(&["--frame", "1", "-o", s(&pattern), "--quiet"]);
    assert!(o.status.success());
    assert_ne!(read(&dir.join("f_001.png")), b"marker");
    // Nothing but the frames: no temporary files left behind.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 3);
    std::fs::remove_dir_all(dir).unwrap();
}

/// The frames of a GIF: (width, height, number of frames, delay of the first in 1/100 s).
fn gif_info(path: &Path) -> (u16, u16, usize, u16) {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut d = options
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap();
    let (w, h) = (d.width(), d.height());
    let (mut n, mut delay) = (0, 0);
    while let Some(frame) = d.read_next_frame().unwrap() {
        if n == 0 {
            delay = frame.delay;
        }
        assert_eq!((frame.width, frame.height), (w, h), "every frame is whole");
        n += 1;
    }
    (w, h, n, delay)
}

#[test]
fn an_animated_gif_holds_every_frame() {
    let dir = temp_dir("anim-gif");
    let out = dir.join("orbit.gif");
    let o = render_orbit(&["--animation", "-o", s(&out), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // 48 frames at 24 fps: 4/100 s each (GIF's unit).
    assert_eq!(gif_info(&out), (80, 60, 48, 4));
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(text.lines().count(), 48, "one JSON line per frame");
    let last: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(last["frame"], 47);
    // A range into a GIF, and --skip-existing keeps a GIF that exists.
    let part = dir.join("part.gif");
    specula_ok(&[
        "render",
        &orbit(),
        "--width",
        "40",
        "--height",
        "30",
        "--frame",
        "5..9",
        "-o",
        s(&part),
    ]);
    assert_eq!(gif_info(&part).2, 5);
    let before = read(&part);
    let o = render_orbit(&["--animation", "-o", s(&part), "--skip-existing"]);
    assert!(
        o.status.success() && stderr(&o).contains("skipped"),
        "{}",
        stderr(&o)
    );
    assert_eq!(read(&part), before);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_turntable_example_turns_once() {
    let dir = temp_dir("anim-turntable");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/turntable.toml");
    let a = Animation::load(&scene).unwrap();
    assert_eq!(a.frames(), 72);
    let eye0 = a.frame(0).unwrap().camera.eye();
    let eye36 = a.frame(36).unwrap().camera.eye();
    let target = a.scene().camera.target();
    // Half a turn: the eye is across the axis, at the same height and distance.
    let (d0, d36) = (eye0 - target, eye36 - target);
    assert!(
        (d36 - Vec3::new(-d0.x, d0.y, -d0.z)).length() < 1e-4,
        "{d0:?} {d36:?}"
    );
    let out = dir.join("t_##.png");
    let o = specula(&[
        "render",
        s(&scene),
        "--frame",
        "36",
        "-o",
        s(&out),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("t_36.png").exists());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn diagram_light_angle_range_writes_a_sweep_gif() {
    let dir = temp_dir("anim-diagram");
    let out = dir.join("sweep.gif");
    specula_ok(&[
        "diagram",
        "--light-angle",
        "10..20",
        "--size",
        "200,150",
        "-o",
        s(&out),
    ]);
    // 10 to 20 one degree a frame (11 frames) and back to 11 (9 more), at 25 fps.
    assert_eq!(gif_info(&out), (200, 150, 20, 4));
    // Negative angles too, and a range with a PNG or an SVG is an error.
    specula_ok(&[
        "diagram",
        "--light-angle",
        "-20..-18",
        "--size",
        "200,150",
        "-o",
        s(&out),
    ]);
    assert_eq!(gif_info(&out).2, 4);
    for args in [
        vec!["diagram", "--light-angle", "10..20", "-o", "x.png"],
        vec![
            "diagram",
            "--light-angle",
            "10..20",
            "-o",
            "x.gif",
            "--svg",
            "x.svg",
        ],
        vec!["diagram", "--light-angle", "10..95", "-o", "x.gif"],
        vec!["diagram", "--light-angle", "10..abc", "-o", "x.gif"],
    ] {
        let o = specula(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            stderr(&o).contains("--light-angle"),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn repeat_times_each_frame_and_frames_is_a_deprecated_name_for_it() {
    let dir = temp_dir("anim-repeat");
    let scene = write(&dir, "s.toml", LIGHT);
    let out = dir.join("o.png");
    let json = |flag: &str| {
        let o = specula_ok(&["render", s(&scene), "-o", s(&out), flag, "3", "--json"]);
        let v: serde_json::Value =
            serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
        (v["frames"].as_u64(), v["frame"].as_u64(), stderr(&o))
    };
    let (frames, frame, err) = json("--repeat");
    assert_eq!((frames, frame), (Some(3), Some(0)));
    assert!(err.is_empty(), "{err}");
    let (frames, _, err) = json("--frames");
    assert_eq!(frames, Some(3));
    assert!(
        err.contains("--frames is deprecated") && err.contains("--repeat 3"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn explain_takes_a_frame() {
    let text = |frame: &str| {
        let o = specula_ok(&["explain", &orbit(), "--pixel", "400,300", "--frame", frame]);
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    // The light's keys: [-6, 3, 3] at frame 0, [0, 3.5, 6.5] at frame 24.
    assert!(
        text("0").contains("point at (-6.0000, 3.0000, 3.0000)"),
        "{}",
        text("0")
    );
    assert!(
        text("24").contains("point at (0.0000, 3.5000, 6.5000)"),
        "{}",
        text("24")
    );
    let o = specula(&["explain", &orbit(), "--pixel", "400,300", "--frame", "48"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--frame 48") && stderr(&o).contains("0..=47"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_smooth_track_near_the_largest_number_stays_finite() {
    // Past the inner key the curve overshoots 3.4e38 by about 15 % (the tangent there is
    // (3.4e38 + 3.4e38) / 20 per frame): more than f32 holds.
    let a = animation(
        "[[objects]]\nmesh = { cube = { } }\n[animation]\nframes = 21\n[[animation.tracks]]\n\
         target = \"objects[0].translate\"\ninterpolation = \"smooth\"\n\
         keys = [[0, [-3.4e38, 0, 0]], [10, [3.4e38, 0, 0]], [20, [3.4e38, 0, 0]]]\n",
    );
    let x = a.frame(13).unwrap().objects[0].transform.translate.x;
    assert_eq!(x, f32::MAX);
}
