//! Skipping the inner faces of solids (`Scene::skip_hidden_faces`): the image is the one
//! drawn with every face, the skipped faces are counted, and nothing is skipped where an
//! inner face can be seen (the camera inside a solid, a solid cut by the near plane, an open
//! surface, an OBJ file).
//!
//! The scenes light both sides (`two_sided = true`) with a back material far from the front
//! one, and draw with `cull = "none"`: a skipped face that should have been seen would show
//! as a pixel of the wrong color.

use crate::common::{render_default, scene, specula_ok};
use specula::render::Frame;
use specula::scene::Scene;

/// A scene of `objects` seen from `eye`, every object with the `out` material in front and
/// the `in` material behind.
fn solids(eye: [f32; 3], near: f32, objects: &str) -> String {
    let [x, y, z] = eye;
    format!(
        "[image]\nwidth = 160\nheight = 120\nbackground = [0.0, 0.0, 0.0]\n\
         [camera]\neye = [{x}, {y}, {z}]\ntarget = [0.0, 0.0, 0.0]\nnear = {near}\nfar = 60.0\n\
         [lighting]\ntwo_sided = true\ncull = \"none\"\nglobal_ambient = [0.2, 0.2, 0.2]\n\
         [[lights]]\nposition = [3.0, 4.0, 5.0]\n\
         [[lights]]\nposition = [-4.0, -2.0, -3.0]\n\
         [materials.out]\nambient = [0.1, 0.2, 0.6]\ndiffuse = [0.2, 0.3, 0.9]\nspecular = [0.5, 0.5, 0.5]\n\
         [materials.in]\nambient = [0.6, 0.5, 0.0]\ndiffuse = [0.9, 0.8, 0.1]\nspecular = [0.0, 0.0, 0.0]\n\
         {objects}"
    )
}

/// One object of [`solids`]' materials.
fn object(mesh: &str, placement: &str) -> String {
    format!(
        "[[objects]]\nmesh = {{ {mesh} }}\nmaterial = \"out\"\nback_material = \"in\"\n{placement}\n"
    )
}

/// Four solids, one of them mirrored (negative x scale) and one squashed, around the origin.
fn four_solids() -> String {
    [
        object(
            "sphere = { radius = 0.9, slices = 40, stacks = 20 }",
            "translate = [-1.4, 0.6, 0.0]",
        ),
        object(
            "torus = { major_radius = 0.8, minor_radius = 0.3 }",
            "translate = [1.3, 0.7, 0.2]\nrotate = [60.0, 20.0, 0.0]",
        ),
        object(
            "cube = { size = 1.1 }",
            "translate = [-1.2, -1.2, 0.3]\nrotate = [25.0, 40.0, 10.0]\nscale = [-1.0, 0.8, 1.3]",
        ),
        object(
            "cylinder = { radius = 0.5, height = 1.4, slices = 24 }",
            "translate = [1.2, -1.1, -0.2]\nrotate = [0.0, 0.0, 35.0]\nscale = [1.0, 1.0, 0.4]",
        ),
    ]
    .concat()
}

/// The frame rendered with inner faces skipped (as loaded) and drawn.
fn both(text: &str) -> (Frame, Frame) {
    let mut s: Scene = scene(text);
    assert!(s.skip_hidden_faces, "skipping is the default");
    let skipped = render_default(&s);
    s.skip_hidden_faces = false;
    (skipped, render_default(&s))
}

/// The color of the image's center pixel (the images are 160 x 120).
fn center(f: &Frame) -> [u8; 3] {
    f.image.pixel(80, 60).unwrap()
}

/// The inner faces' yellow back material lit: red and green above blue.
fn yellow([r, g, b]: [u8; 3]) -> bool {
    r > b && g > b
}

/// The number of pixels whose colors differ.
fn differing(a: &Frame, b: &Frame) -> usize {
    let (a, b) = (a.image.to_framebuffer(), b.image.to_framebuffer());
    a.pixels()
        .chunks_exact(3)
        .zip(b.pixels().chunks_exact(3))
        .filter(|(p, q)| p != q)
        .count()
}

#[test]
fn skipping_the_inner_faces_of_solids_keeps_every_pixel() {
    let s = scene(&solids([0.0, 0.0, 6.0], 0.1, &four_solids()));
    assert!(s.objects.iter().all(|o| o.solid), "all four are solids");
    let eyes = [
        [0.0, 0.0, 6.0],
        [5.0, 3.0, 2.0],
        [-4.0, -4.5, -3.0],
        [0.5, 5.0, 4.0],
        [-6.5, 0.2, 1.0],
    ];
    for eye in eyes {
        let (skipped, drawn) = both(&solids(eye, 0.1, &four_solids()));
        let (a, b) = (&skipped.stats.setup, &drawn.stats.setup);
        assert_eq!(differing(&skipped, &drawn), 0, "eye {eye:?}");
        assert_eq!(
            b.hidden, 0,
            "eye {eye:?}: nothing skipped when asked to draw all"
        );
        // About half of each solid faces away; every skipped face is one fewer drawn.
        assert!(a.hidden > a.input / 3, "eye {eye:?}: {a:?}");
        assert_eq!(a.drawn + a.hidden, b.drawn, "eye {eye:?}");
        assert_eq!(a.culled, b.culled);
        // The picture is not empty: the solids cover a good part of it.
        assert!(
            skipped.stats.pixels_shaded > 3_000,
            "eye {eye:?}: {} pixels",
            skipped.stats.pixels_shaded
        );
    }
}

#[test]
fn a_solid_around_the_camera_shows_its_inner_faces() {
    // The eye at the center of a sphere: every pixel sees its inside, in the back material.
    let text = solids(
        [0.0, 0.0, 0.5],
        0.1,
        &object(
            "sphere = { radius = 4.0, slices = 32, stacks = 16 }",
            "translate = [0.0, 0.0, 0.5]",
        ),
    );
    let (skipped, drawn) = both(&text);
    assert_eq!(skipped.stats.setup.hidden, 0);
    assert_eq!(differing(&skipped, &drawn), 0);
    let c = center(&skipped);
    assert!(yellow(c), "the inside's yellow at the center: {c:?}");
}

#[test]
fn a_solid_cut_by_the_near_plane_shows_its_inner_faces_through_the_cut() {
    // The near plane (2.6 from the eye at z = 3) cuts the front of a unit sphere at the
    // origin: the center pixel looks through the cut at the inner faces behind.
    let seen_from = |z: f32| {
        solids(
            [0.0, 0.0, z],
            2.6,
            &object("sphere = { radius = 1.0, slices = 48, stacks = 24 }", ""),
        )
    };
    let (skipped, drawn) = both(&seen_from(3.0));
    assert_eq!(
        skipped.stats.setup.hidden, 0,
        "a solid crossing near is not skipped"
    );
    assert!(skipped.stats.setup.clipped > 0, "the near plane cuts it");
    assert_eq!(differing(&skipped, &drawn), 0);
    let c = center(&skipped);
    assert!(yellow(c), "the inside's yellow through the cut: {c:?}");
    // Moved back beyond the near plane, the sphere's inside is hidden and skipped.
    let (skipped, drawn) = both(&seen_from(4.0));
    assert!(skipped.stats.setup.hidden > 1000);
    assert_eq!(differing(&skipped, &drawn), 0);
    let [r, g, b] = center(&skipped);
    assert!(b > r && b > g, "the outside's blue: {:?}", [r, g, b]);
}

#[test]
fn open_surfaces_and_obj_meshes_are_never_skipped() {
    let dir = std::env::temp_dir().join(format!("specula-hidden-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A closed cube as an OBJ file: closed, but specula cannot prove an OBJ surface free of
    // self-intersections, so it is drawn whole.
    let cube = dir.join("cube.obj");
    std::fs::write(
        &cube,
        "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
         f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n",
    )
    .unwrap();
    let objects = [
        object(
            "cylinder = { radius = 0.6, height = 1.5, caps = false }",
            "translate = [-1.2, 0.0, 0.0]\nrotate = [50.0, 0.0, 0.0]",
        ),
        object(
            "plane = { size = 1.2 }",
            "translate = [1.2, 0.8, 0.0]\nrotate = [70.0, 0.0, 0.0]",
        ),
        format!(
            "[[objects]]\nmesh = \"{}\"\nmaterial = \"out\"\nback_material = \"in\"\n\
             translate = [1.2, -1.0, 0.0]\nscale = 0.5\n",
            cube.display()
        ),
    ]
    .concat();
    let text = solids([0.0, 1.0, 6.0], 0.1, &objects);
    let s = scene(&text);
    assert!(s.objects.iter().all(|o| !o.solid));
    let (skipped, drawn) = both(&text);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(skipped.stats.setup.hidden, 0);
    assert_eq!(skipped.stats.setup.drawn, drawn.stats.setup.drawn);
    assert_eq!(differing(&skipped, &drawn), 0);
}

#[test]
fn the_command_line_draws_hidden_faces_on_request_with_the_same_png() {
    let dir = std::env::temp_dir().join(format!("specula-hidden-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = (dir.join("skipped.png"), dir.join("drawn.png"));
    let json = |o: &std::process::Output| -> serde_json::Value {
        let text = String::from_utf8_lossy(&o.stdout);
        serde_json::from_str(text.lines().last().unwrap()).unwrap()
    };
    // One sample per pixel: with the default scene's 4, one rim pixel of the shiny sphere
    // differs, where an inner face drawn ties with the outer one at a sample.
    let skipped = json(&specula_ok(&[
        "render",
        "-o",
        a.to_str().unwrap(),
        "--json",
        "--samples",
        "1",
    ]));
    let drawn = json(&specula_ok(&[
        "render",
        "-o",
        b.to_str().unwrap(),
        "--json",
        "--draw-hidden-faces",
        "--samples",
        "1",
    ]));
    let (pa, pb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(pa, pb, "the same PNG bytes");
    let hidden = skipped["triangles_hidden"].as_u64().unwrap();
    assert!(hidden > 1000, "{skipped}");
    assert_eq!(drawn["triangles_hidden"].as_u64(), Some(0), "{drawn}");
    assert_eq!(
        skipped["triangles_drawn"].as_u64().unwrap() + hidden,
        drawn["triangles_drawn"].as_u64().unwrap()
    );
}
