//! The mesh stage from the outside: OBJ files on disk, generators from TOML, and property
//! tests that the parser and the triangulator never panic and keep their contracts.

use std::path::{Path, PathBuf};

use glam::{Quat, Vec2, Vec3};
use proptest::prelude::*;
use specula::mesh::generators::{Cube, Cylinder, Generator, Plane, Sphere, Torus};
use specula::mesh::obj::{MeshError, load_obj, parse_obj};
use specula::mesh::triangulate::triangulate;
use specula::mesh::{Mesh, NormalsMode};
use specula::normals::{polygon_normal, triangle_normal};

use crate::common::signed_volume;

const MODES: [NormalsMode; 3] = [NormalsMode::Auto, NormalsMode::Smooth, NormalsMode::Flat];

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A file in the temp directory with `bytes`, unique to this process and `name`.
fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let path = std::env::temp_dir().join(format!("specula-mesh-{}-{name}", std::process::id()));
    std::fs::write(&path, bytes).unwrap();
    path
}

// ------------------------------------------------------------------------ OBJ files ----

/// `tests/data/quad.obj` is a copy of the llvmpipe harness's `scenes/quad.obj`: the square
/// [-1, 1]^2 in y = 0 as one quad `f 2//2 4//4 3//3 1//1` with +Y normals.
#[test]
fn the_harness_quad_is_two_triangles_facing_up() {
    for mode in MODES {
        let mesh = load_obj(&data("quad.obj"), mode).unwrap();
        assert_eq!(mesh.validate(), Ok(()));
        assert_eq!(mesh.triangle_count(), 2, "{mode:?}");
        assert!(mesh.normals.iter().all(|&n| n == Vec3::Y), "{mode:?}");
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            assert_eq!(triangle_normal(a, b, c), Some(Vec3::Y), "{mode:?}");
        }
    }
    // The fan from the face's first corner, v2 = (-1, 0, 1): (v2, v4, v3), (v2, v3, v1).
    let mesh = load_obj(&data("quad.obj"), NormalsMode::Auto).unwrap();
    assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(mesh.positions[0], Vec3::new(-1.0, 0.0, 1.0));
    assert_eq!(mesh.positions[3], Vec3::new(-1.0, 0.0, -1.0));
}

#[test]
fn load_errors_name_the_file() {
    let dir = data("");
    let e = load_obj(&dir, NormalsMode::Auto).unwrap_err();
    assert!(matches!(e, MeshError::IsDirectory { .. }), "{e:?}");
    let shown = e.to_string();
    assert!(
        shown.contains("tests/data") && shown.contains("is a directory"),
        "{shown}"
    );

    let missing = data("no-such-file.obj");
    let e = load_obj(&missing, NormalsMode::Auto).unwrap_err();
    assert!(matches!(e, MeshError::Io { .. }), "{e:?}");
    let shown = e.to_string();
    assert!(shown.starts_with("cannot read mesh file ") && shown.contains("no-such-file.obj"));

    let nul = temp_file("nul.obj", b"v 0 0 0\nv 1 0 0\nv 0\x001 0\n");
    let e = load_obj(&nul, NormalsMode::Auto).unwrap_err();
    assert!(matches!(e, MeshError::NotText { line: 3, .. }), "{e:?}");
    assert!(e.to_string().contains("not a text file"), "{e}");
    assert!(e.to_string().contains(&*nul.to_string_lossy()), "{e}");

    let latin1 = temp_file("latin1.obj", b"# ok\n# caf\xe9\nv 0 0 0\n");
    let e = load_obj(&latin1, NormalsMode::Auto).unwrap_err();
    assert!(matches!(e, MeshError::NotText { line: 2, .. }), "{e:?}");

    let bad = temp_file("bad.obj", b"v 0 0 0\nvx 1 2 3\n");
    let e = load_obj(&bad, NormalsMode::Auto).unwrap_err();
    match &e {
        MeshError::Obj { line, message, .. } => {
            assert_eq!(*line, 2);
            assert!(message.contains("unsupported OBJ statement `vx`"));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        e.to_string(),
        format!(
            "{}:2: unsupported OBJ statement `vx` (expected v, vn, f, or one of the ignored \
             vt, vp, o, g, s, mtllib, usemtl, l, p)",
            bad.display()
        )
    );

    let bom = temp_file(
        "bom.obj",
        b"\xef\xbb\xbfv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    assert_eq!(
        load_obj(&bom, NormalsMode::Auto).unwrap().triangle_count(),
        1
    );
    for p in [nul, latin1, bad, bom] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn a_cube_obj_with_quads_smooth_and_flat() {
    // The unit cube as 6 quads, counter-clockwise from outside, no vn.
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 4 8 7 3\nf 1 5 8 4\nf 2 3 7 6\n";
    let smooth = parse_obj(text, NormalsMode::Auto).unwrap();
    assert_eq!(smooth, parse_obj(text, NormalsMode::Smooth).unwrap());
    assert_eq!(smooth.positions.len(), 8);
    assert_eq!(smooth.triangle_count(), 12);
    // Each corner touches one or two triangles (area-weights 1 or 2) of each of its three
    // faces, so its smooth normal is a positive mix of the three outward face normals: every
    // component has the sign of the corner's direction from the center.
    for (p, n) in smooth.positions.iter().zip(&smooth.normals) {
        let outward = *p - Vec3::splat(0.5);
        assert!((*n * outward).min_element() > 0.0, "{p}: {n}");
    }
    let flat = parse_obj(text, NormalsMode::Flat).unwrap();
    assert_eq!(flat.positions.len(), 24);
    for t in &flat.triangles {
        let [a, b, c] = t.map(|i| flat.positions[i as usize]);
        let n = triangle_normal(a, b, c).unwrap();
        assert!(
            (a + b + c - Vec3::splat(1.5)).dot(n) > 0.0,
            "{t:?} faces inward"
        );
        assert!(t.iter().all(|&i| flat.normals[i as usize] == n));
    }
}

// ------------------------------------------------------------------ generators in TOML ----

fn generator(text: &str) -> Generator {
    toml::from_str::<Generator>(text).unwrap_or_else(|e| panic!("{text}: {e}"))
}

#[test]
fn generators_deserialize_with_defaults() {
    assert_eq!(
        generator("sphere = {}"),
        Generator::Sphere(Sphere::default())
    );
    let Generator::Sphere(s) = generator("sphere = { radius = 2.0 }") else {
        panic!()
    };
    assert_eq!((s.radius(), s.slices(), s.stacks()), (2.0, 32, 16));
    let Generator::Sphere(s) = generator("sphere = { radius = 3, slices = 64, stacks = 32 }")
    else {
        panic!()
    };
    assert_eq!(s, Sphere::new(3.0, 64, 32).unwrap());

    let Generator::Torus(t) = generator("torus = {}") else {
        panic!()
    };
    assert_eq!(
        (t.major_radius(), t.minor_radius(), t.slices(), t.stacks()),
        (1.0, 0.25, 48, 24)
    );
    let Generator::Torus(t) = generator("torus = { major_radius = 3.0, minor_radius = 1 }") else {
        panic!()
    };
    assert_eq!(t, Torus::new(3.0, 1.0, 48, 24).unwrap());

    let Generator::Plane(p) = generator("plane = {}") else {
        panic!()
    };
    assert_eq!((p.size(), p.subdivisions()), ([2.0, 2.0], [1, 1]));
    let Generator::Plane(p) = generator("plane = { size = 5, subdivisions = 3 }") else {
        panic!()
    };
    assert_eq!((p.size(), p.subdivisions()), ([5.0, 5.0], [3, 3]));
    let Generator::Plane(p) = generator("plane = { size = [4.0, 1.5], subdivisions = [2, 7] }")
    else {
        panic!()
    };
    assert_eq!(p, Plane::new([4.0, 1.5], [2, 7]).unwrap());
    assert_eq!(Generator::Plane(p).triangle_count(), 28);

    assert_eq!(generator("cube = {}"), Generator::Cube(Cube::default()));
    let Generator::Cube(c) = generator("cube = { size = 0.5 }") else {
        panic!()
    };
    assert_eq!(c.size(), 0.5);

    let Generator::Cylinder(c) = generator("cylinder = {}") else {
        panic!()
    };
    assert_eq!(
        (c.radius(), c.height(), c.slices(), c.stacks(), c.caps()),
        (0.5, 1.0, 32, 1, true)
    );
    let c = generator(
        "cylinder = { radius = 2.0, height = 3.0, slices = 8, stacks = 4, caps = false }",
    );
    assert_eq!(
        c,
        Generator::Cylinder(Cylinder::new(2.0, 3.0, 8, 4, false).unwrap())
    );
    assert_eq!(c.triangle_count(), 64);
}

#[test]
fn a_scene_object_reads_mesh_and_normals() {
    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    struct Object {
        mesh: Generator,
        #[serde(default)]
        normals: NormalsMode,
    }
    let o: Object = toml::from_str(
        "mesh = { sphere = { radius = 1.0, slices = 64, stacks = 32 } }\nnormals = \"flat\"\n",
    )
    .unwrap();
    assert_eq!(o.normals, NormalsMode::Flat);
    assert_eq!(o.mesh.triangle_count(), 64 * 62);
    let o: Object = toml::from_str("[mesh.cube]\nsize = 2.0\n").unwrap();
    assert_eq!(o.normals, NormalsMode::Auto);
    assert_eq!(o.mesh.build(o.normals).positions.len(), 24);
    for (text, needle) in [
        (
            "mesh = { cube = {} }\nnormals = \"Flat\"\n",
            "unknown variant `Flat`",
        ),
        (
            "mesh = { cube = {} }\nnormals = \"faceted\"\n",
            "unknown variant `faceted`",
        ),
    ] {
        let e = toml::from_str::<Object>(text).unwrap_err().to_string();
        assert!(e.contains(needle) && e.contains("line 2"), "{e}");
    }
    // An error deep inside the scene is reported at its line.
    let text = "normals = \"smooth\"\n\n[mesh.sphere]\nradius = 1.0\nslices = 1\n";
    let e = toml::from_str::<Object>(text).unwrap_err();
    let shown = e.to_string();
    assert!(
        shown.contains("line 5") && shown.contains("`slices` = 1"),
        "{shown}"
    );
}

#[test]
fn bad_generator_values_are_reported_at_the_value_with_the_key_and_range() {
    // (input, words the message must contain, the text the error points at or "").
    let cases: &[(&str, &[&str], &str)] = &[
        (
            "sphere = { radios = 1.0 }",
            &["unknown field `radios`", "`radius`"],
            "radios",
        ),
        (
            "sphere = { radius = 0.0 }",
            &["`radius` = 0.0", "> 0"],
            "0.0",
        ),
        (
            "sphere = { radius = -2 }",
            &["`radius` = -2.0", "> 0"],
            "-2",
        ),
        (
            "sphere = { radius = nan }",
            &["`radius` = NaN", "finite"],
            "nan",
        ),
        (
            "sphere = { radius = inf }",
            &["`radius` = inf", "finite"],
            "inf",
        ),
        ("sphere = { radius = -inf }", &["`radius`"], "-inf"),
        ("sphere = { radius = 1e31 }", &["`radius`", "1e30"], "1e31"),
        (
            "sphere = { radius = \"big\" }",
            &["`radius`", "string"],
            "\"big\"",
        ),
        (
            "sphere = { slices = 2 }",
            &["`slices` = 2", "3..=4194304"],
            "2",
        ),
        (
            "sphere = { stacks = 1 }",
            &["`stacks` = 1", "2..=4194304"],
            "1",
        ),
        ("sphere = { slices = 2.5 }", &["`slices`", "integer"], "2.5"),
        (
            "sphere = { slices = -3 }",
            &["`slices` = -3", "3..=4194304"],
            "-3",
        ),
        (
            "sphere = { slices = 99999999999 }",
            &["`slices` = 99999999999"],
            "99999999999",
        ),
        (
            "sphere = { slices = 100000, stacks = 100000 }",
            &[
                "sphere",
                "slices = 100000, stacks = 100000",
                "19999800000",
                "8000000",
            ],
            "",
        ),
        (
            "torus = { minor_radius = 1.0 }",
            &["`minor_radius` = 1.0", "major_radius"],
            "",
        ),
        (
            "torus = { major_radius = 0 }",
            &["`major_radius` = 0.0"],
            "0",
        ),
        ("torus = { stacks = 2 }", &["`stacks` = 2", "3..="], "2"),
        (
            "torus = { slices = 4194304, stacks = 4194304 }",
            &["torus", "8000000"],
            "",
        ),
        (
            "plane = { size = [1, 2, 3] }",
            &["`size`", "length 3"],
            "[1, 2, 3]",
        ),
        ("plane = { size = [1] }", &["`size`", "length 1"], "[1]"),
        ("plane = { size = [1, 0] }", &["`size` = 0.0"], "0"),
        (
            "plane = { subdivisions = 0 }",
            &["`subdivisions` = 0", "1..="],
            "0",
        ),
        (
            "plane = { subdivisions = [3, 2.0] }",
            &["`subdivisions`"],
            "2.0",
        ),
        (
            "plane = { subdivisions = [4000, 4000] }",
            &["plane", "32000000"],
            "",
        ),
        ("cube = { size = nan }", &["`size` = NaN"], "nan"),
        ("cube = { edge = 1.0 }", &["unknown field `edge`"], "edge"),
        ("cylinder = { height = 0 }", &["`height` = 0.0"], "0"),
        ("cylinder = { stacks = 0 }", &["`stacks` = 0", "1..="], "0"),
        ("cylinder = { caps = 1 }", &["caps"], "1"),
        ("cylinder = { cap = true }", &["unknown field `cap`"], "cap"),
        (
            "cone = { radius = 1.0 }",
            &["unknown variant `cone`", "`sphere`"],
            "cone",
        ),
    ];
    for &(text, words, at) in cases {
        let Err(e) = toml::from_str::<Generator>(text) else {
            panic!("{text} was accepted")
        };
        let message = e.message();
        for w in words {
            assert!(message.contains(w), "{text}: {message:?} lacks {w:?}");
        }
        if !at.is_empty() {
            let span = e.span().unwrap_or_else(|| panic!("{text}: no span"));
            assert_eq!(&text[span], at, "{text}: {message}");
        }
    }
    assert!(toml::from_str::<Generator>("sphere = {}\ncube = {}\n").is_err());
    assert!(toml::from_str::<Generator>("").is_err());
}

// -------------------------------------------------------------------- property tests ----

/// Words an OBJ file is made of, and some that break it.
const SOUP: &[&str] = &[
    "v",
    "vn",
    "vt",
    "f",
    "g",
    "o",
    "s",
    "l",
    "p",
    "usemtl",
    "#",
    "\\",
    "\n",
    "\r\n",
    " ",
    "0",
    "1",
    "2",
    "3",
    "-1",
    "-2",
    "-4",
    "7",
    "0.5",
    "-0.25",
    "1e3",
    "1e40",
    "nan",
    "inf",
    "1/1",
    "2//1",
    "3/1/1",
    "-1//-1",
    "1/",
    "//",
    "/",
    "4294967296",
    "99999999999999999999",
    "x",
    "\u{feff}",
    "\0",
    "é",
];

fn soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(SOUP), 0..120).prop_map(|words| words.join(" "))
}

/// A simple star-shaped polygon: evenly spread angles with random radii, so never
/// self-intersecting, often concave.
fn star_polygon() -> impl Strategy<Value = Vec<Vec2>> {
    prop::collection::vec(0.1f32..2.0, 3..24).prop_map(|radii| {
        let n = radii.len() as f32;
        radii
            .iter()
            .enumerate()
            .map(|(k, &r)| {
                let a = std::f32::consts::TAU * k as f32 / n;
                Vec2::new(r * a.cos(), r * a.sin())
            })
            .collect()
    })
}

fn inside(p: Vec2, poly: &[Vec2]) -> bool {
    let mut odd = false;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            odd = !odd;
        }
    }
    odd
}

fn check_ok(mesh: &Mesh) -> Result<(), TestCaseError> {
    prop_assert_eq!(mesh.validate(), Ok(()));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn parse_obj_never_panics_on_random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        for mode in MODES {
            if let Ok(mesh) = parse_obj(&text, mode) {
                check_ok(&mesh)?;
            }
        }
    }

    #[test]
    fn parse_obj_never_panics_on_token_soup(text in soup()) {
        for mode in MODES {
            match parse_obj(&text, mode) {
                Ok(mesh) => check_ok(&mesh)?,
                Err(e) => prop_assert!(e.line >= 1 && e.line <= text.split('\n').count()),
            }
        }
    }

    #[test]
    fn valid_random_faces_always_parse_to_valid_meshes(
        points in prop::collection::vec((-5i8..5, -5i8..5, -5i8..5), 3..12),
        faces in prop::collection::vec(prop::collection::vec(0usize..100, 3..9), 1..6),
        negative in any::<bool>(),
    ) {
        let mut text = String::new();
        for (x, y, z) in &points {
            text += &format!("v {x} {y} {z}\n");
        }
        let n = points.len();
        let mut corners = 0;
        for face in &faces {
            text += "f";
            for &k in face {
                let k = k % n;
                text += &if negative { format!(" -{}", n - k) } else { format!(" {}", k + 1) };
            }
            text += "\n";
            corners += face.len();
        }
        for mode in MODES {
            let mesh = parse_obj(&text, mode).unwrap();
            check_ok(&mesh)?;
            prop_assert_eq!(mesh.triangle_count(), corners - 2 * faces.len());
        }
    }

    #[test]
    fn star_polygons_triangulate_exactly_in_any_plane(
        poly in star_polygon(),
        axis in (-1.0f32..1.0, -1.0f32..1.0, 0.1f32..1.0),
        angle in 0.0f32..3.0,
        offset in (-50.0f32..50.0, -50.0f32..50.0, -50.0f32..50.0),
    ) {
        let rot = Quat::from_axis_angle(Vec3::from(axis).normalize(), angle);
        let pts: Vec<Vec3> = poly
            .iter()
            .map(|p| rot * Vec3::new(p.x, p.y, 0.0) + Vec3::from(offset))
            .collect();
        let tris = triangulate(&pts);
        prop_assert_eq!(tris.len(), pts.len() - 2);
        let normal = polygon_normal(&pts).unwrap();
        prop_assert!((normal - rot * Vec3::Z).length() < 1e-3);
        let mut area = 0.0f64;
        for t in &tris {
            let [a, b, c] = t.map(|i| poly[i as usize]);
            let signed = f64::from((b - a).perp_dot(c - a)) / 2.0;
            prop_assert!(signed > -1e-5, "{:?} is clockwise ({})", t, signed);
            area += signed;
            if signed > 1e-4 {
                prop_assert!(inside((a + b + c) / 3.0, &poly), "{:?} is outside", t);
                let [p, q, r] = t.map(|i| pts[i as usize]);
                if let Some(n) = triangle_normal(p, q, r) {
                    prop_assert!(n.dot(normal) > 0.99);
                }
            }
        }
        let shoelace: f64 = (0..poly.len())
            .map(|i| f64::from(poly[i].perp_dot(poly[(i + 1) % poly.len()])) / 2.0)
            .sum();
        prop_assert!((area - shoelace).abs() < 1e-4 * shoelace.max(1.0), "{} vs {}", area, shoelace);
    }

    #[test]
    fn arbitrary_point_loops_terminate_with_n_minus_2_valid_triangles(
        pts in prop::collection::vec((-3i8..3, -3i8..3, -1i8..1), 0..40),
    ) {
        let pts: Vec<Vec3> = pts.iter().map(|&(x, y, z)| Vec3::new(x.into(), y.into(), z.into())).collect();
        let tris = triangulate(&pts);
        prop_assert_eq!(tris.len(), pts.len().saturating_sub(2));
        for t in &tris {
            prop_assert!(t.iter().all(|&i| (i as usize) < pts.len()));
            prop_assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
        }
    }
}

// ------------------------------------------------------------------ closed solids ----

/// The boundary of `mesh` once positions that round to the same point of a `1e-5` grid are
/// merged (a pair split by a grid line stays apart and shows as open edges): the directed
/// edges of its non-degenerate triangles (after merging) whose reverse is not exactly one other
/// edge, or which occur more than once. Empty exactly for a closed, consistently wound mesh.
fn open_edges(mesh: &Mesh) -> Vec<(usize, usize)> {
    use std::collections::HashMap;
    let mut ids: HashMap<[i64; 3], usize> = HashMap::new();
    let welded: Vec<usize> = mesh
        .positions
        .iter()
        .map(|p| {
            let key = p.to_array().map(|c| (f64::from(c) * 1e5).round() as i64);
            let next = ids.len();
            *ids.entry(key).or_insert(next)
        })
        .collect();
    let mut edges: HashMap<(usize, usize), u32> = HashMap::new();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| welded[i as usize]);
        if a == b || b == c || c == a {
            continue; // a merged pole cell: its two edges cancel
        }
        for e in [(a, b), (b, c), (c, a)] {
            *edges.entry(e).or_default() += 1;
        }
    }
    let mut open: Vec<(usize, usize)> = edges
        .iter()
        .filter(|&(&(a, b), &n)| n != 1 || edges.get(&(b, a)) != Some(&1))
        .map(|(&e, _)| e)
        .collect();
    open.sort_unstable();
    open
}

/// `Generator::encloses_volume` (which lets the renderer skip a solid's inner faces) is true
/// exactly for the generators whose meshes are closed and wound outward: every edge, once
/// the seam's, poles' and cap rims' coincident vertices are merged, is run once in each
/// direction, and the signed volume is positive and within 3% of the solid's own (the tessellation is inscribed). The plane and the
/// open cylinder have boundary edges.
#[test]
fn the_generators_that_enclose_a_volume_are_closed_and_wound_outward() {
    use std::f64::consts::PI;
    let cases: [(&str, Option<f64>); 11] = [
        ("sphere = { radius = 1.5, slices = 3, stacks = 2 }", None),
        (
            "sphere = { radius = 1.0, slices = 190, stacks = 95 }",
            Some(4.0 / 3.0 * PI),
        ),
        ("sphere = { radius = 2.0, slices = 7, stacks = 5 }", None),
        (
            "torus = { major_radius = 1.0, minor_radius = 0.25 }",
            Some(2.0 * PI * PI * 0.0625),
        ),
        (
            "torus = { major_radius = 2.0, minor_radius = 1.9, slices = 3, stacks = 3 }",
            None,
        ),
        ("cube = { size = 2.0 }", Some(8.0)),
        (
            "cylinder = { radius = 0.5, height = 2.0, slices = 64, stacks = 3 }",
            Some(PI * 0.5),
        ),
        (
            "cylinder = { radius = 1.0, height = 0.1, slices = 3 }",
            None,
        ),
        ("cylinder = { caps = false }", None),
        ("plane = { size = 2.0, subdivisions = 3 }", None),
        ("plane = {}", None),
    ];
    for (text, volume) in cases {
        let g = generator(text);
        for mode in MODES {
            let mesh = g.build(mode);
            let open = open_edges(&mesh);
            assert_eq!(
                open.is_empty(),
                g.encloses_volume(),
                "{text} {mode:?}: {open:?}"
            );
            if g.encloses_volume() {
                let v = signed_volume(&mesh);
                assert!(v > 0.0, "{text} {mode:?}: volume {v}");
                if let Some(want) = volume {
                    assert!(
                        (v - want).abs() < 0.03 * want,
                        "{text}: volume {v}, want {want}"
                    );
                }
            }
        }
    }
}
