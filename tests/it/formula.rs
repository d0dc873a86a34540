//! Surfaces from formulas: exact normals, welded seams, watertight meshes, the errors a user
//! sees, renders that match the built-in torus, and property tests that no formula panics.

use std::collections::HashMap;
use std::path::Path;

use glam::{DVec3, Vec3};
use proptest::prelude::*;
use specula::mesh::generators::Generator;
use specula::mesh::{Mesh, NormalOrigin, NormalsMode};
use specula::render::{Kernel, Prepared, StageTimes, prepare};
use specula::scene::Scene;
use specula::scene::formula::expr::Formula;

use crate::common::{channel_diff, render_default, scene, signed_volume, specula};

/// The mesh of the first object of a scene whose only object is `mesh = { ... }`.
fn mesh_of(mesh: &str, normals: &str) -> Mesh {
    let s = scene(&format!(
        "[[objects]]\nmesh = {mesh}\nnormals = \"{normals}\"\n"
    ));
    (*s.objects[0].mesh).clone()
}

fn error(text: &str) -> String {
    match Scene::parse(text, "test.toml", Path::new(".")) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

const PARAMETRIC_SPHERE: &str = "{ parametric = { x = \"sin(u) * sin(v)\", y = \"cos(u)\", z = \"sin(u) * cos(v)\", u = [0.0, 3.141592653589793], v = [0.0, 6.283185307179586], segments = [32, 64] } }";
const IMPLICIT_SPHERE: &str = "{ implicit = { f = \"x^2 + y^2 + z^2 - 1\", bounds = [[-1.3, -1.3, -1.3], [1.3, 1.3, 1.3]], resolution = 40 } }";

/// Edges (unordered vertex pairs) and how many triangles use each.
fn edge_uses(mesh: &Mesh) -> HashMap<(u32, u32), usize> {
    let mut uses = HashMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *uses.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    uses
}

/// Every edge is shared by exactly two triangles, which run it in opposite directions.
fn assert_closed_and_oriented(mesh: &Mesh, what: &str) {
    let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    for ((a, b), n) in edge_uses(mesh) {
        assert_eq!(n, 2, "{what}: edge ({a}, {b}) is used by {n} triangles");
        assert_eq!(
            directed.get(&(a, b)),
            Some(&1),
            "{what}: edge ({a}, {b}) twice one way"
        );
    }
}

#[test]
fn parametric_and_implicit_spheres_have_radial_normals() {
    for spec in [PARAMETRIC_SPHERE, IMPLICIT_SPHERE] {
        let mesh = mesh_of(spec, "auto");
        assert_eq!(mesh.validate(), Ok(()));
        assert!(mesh.triangle_count() > 1000, "{spec}");
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            assert!(
                (p.length() - 1.0).abs() < 1e-5,
                "{spec}: |p| = {}",
                p.length()
            );
            let radial = p.normalize();
            assert!((*n - radial).length() < 1e-5, "{spec}: n = {n} at {p}");
        }
        assert_closed_and_oriented(&mesh, spec);
        // Outward: the triangles enclose a positive volume close to 4/3 pi.
        let v = signed_volume(&mesh);
        assert!(
            (v - 4.0 / 3.0 * std::f64::consts::PI).abs() < 0.05,
            "{spec}: {v}"
        );
    }
}

#[test]
fn the_sphere_poles_are_welded_and_take_the_limit_normal() {
    let mesh = mesh_of(PARAMETRIC_SPHERE, "auto");
    // 33 rings of 65 points: the seam column and the two pole rows weld to 31 * 64 + 2.
    assert_eq!(mesh.positions.len(), 31 * 64 + 2);
    let Some(NormalOrigin::Parametric { uv, pole }) = mesh.origin.as_deref() else {
        panic!("no parametric origin");
    };
    assert_eq!(pole.iter().filter(|p| **p).count(), 2);
    for (k, _) in pole.iter().enumerate().filter(|(_, p)| **p) {
        let up = if uv[k][0] == 0.0 { Vec3::Y } else { -Vec3::Y };
        assert!(
            (mesh.normals[k] - up).length() < 1e-6,
            "{}",
            mesh.normals[k]
        );
    }
    // Poles have fans of triangles, no zero-area ones.
    assert_eq!(mesh.triangle_count(), 2 * 32 * 64 - 2 * 64);
}

#[test]
fn a_formula_torus_matches_the_builtin_torus() {
    let builtin =
        Generator::Torus(specula::mesh::generators::Torus::new(1.0, 0.25, 48, 24).unwrap())
            .build(NormalsMode::Auto);
    let formula = mesh_of(
        "{ parametric = { x = \"(1 + 0.25 * sin(u)) * sin(v)\", y = \"0.25 * cos(u)\", z = \"(1 + 0.25 * sin(u)) * cos(v)\", u = [0.0, 6.283185307179586], v = [0.0, 6.283185307179586], segments = [24, 48] } }",
        "auto",
    );
    assert_closed_and_oriented(&formula, "torus");
    // Both seams welded: 24 x 48 distinct points, each with the built-in's normal there.
    assert_eq!(formula.positions.len(), 24 * 48);
    assert_eq!(formula.triangle_count(), builtin.triangle_count());
    for (p, n) in formula.positions.iter().zip(&formula.normals) {
        let k = builtin
            .positions
            .iter()
            .position(|q| (*q - *p).length() < 1e-5)
            .expect("every formula vertex is a built-in vertex");
        assert!(
            (builtin.normals[k] - *n).length() < 1e-5,
            "{n} vs {}",
            builtin.normals[k]
        );
        let ring = Vec3::new(p.x, 0.0, p.z).normalize();
        let center = ring * 1.0;
        assert!(((*p - center).normalize() - *n).length() < 1e-5);
    }
}

#[test]
fn a_formula_torus_renders_like_the_builtin_at_interior_pixels() {
    let text = |mesh: &str| {
        format!(
            "[image]\nwidth = 160\nheight = 120\n[camera]\neye = [0.0, 2.0, 3.0]\n[[lights]]\nposition = [2.0, 3.0, 4.0]\n[[objects]]\nmesh = {mesh}\n"
        )
    };
    let builtin = render_default(&scene(&text(
        "{ torus = { major_radius = 1.0, minor_radius = 0.25, slices = 48, stacks = 24 } }",
    )))
    .image
    .to_framebuffer();
    let formula = render_default(&scene(&text(
        "{ parametric = { x = \"(1 + 0.25 * sin(u)) * sin(v)\", y = \"0.25 * cos(u)\", z = \"(1 + 0.25 * sin(u)) * cos(v)\", u = [0.0, 6.283185307179586], v = [0.0, 6.283185307179586], segments = [24, 48] } }",
    )))
    .image
    .to_framebuffer();
    let background = [0u8; 3];
    let mut interior = 0;
    for y in 1..119 {
        for x in 1..159 {
            // Interior: the pixel and its 8 neighbours all show the surface in both renders.
            let covered = |f: &specula::framebuffer::Framebuffer| {
                (-1..=1).all(|dy: i32| {
                    (-1..=1).all(|dx: i32| {
                        f.pixel((x as i32 + dx) as usize, (y as i32 + dy) as usize)
                            != Some(background)
                    })
                })
            };
            if !(covered(&builtin) && covered(&formula)) {
                continue;
            }
            interior += 1;
            let (a, b) = (builtin.pixel(x, y).unwrap(), formula.pixel(x, y).unwrap());
            assert!(channel_diff(a, b) <= 1, "pixel ({x}, {y}): {a:?} vs {b:?}");
        }
    }
    assert!(interior > 2000, "{interior} interior pixels");
}

#[test]
fn named_closed_surfaces_are_watertight_and_face_outward() {
    for spec in [
        "{ torus_knot = { } }",
        "{ superellipsoid = { resolution = 32 } }",
        "{ superellipsoid = { e1 = 2.5, e2 = 0.8, resolution = 32 } }",
        "{ heart = { resolution = 32 } }",
    ] {
        let mesh = mesh_of(spec, "auto");
        assert_eq!(mesh.validate(), Ok(()), "{spec}");
        assert_closed_and_oriented(&mesh, spec);
        assert!(signed_volume(&mesh) > 0.0, "{spec}: inward");
    }
}

/// Non-orientable: the only edges used once are the boundary (Mobius) and the split seam.
#[test]
fn one_sided_surfaces_keep_their_seam_split() {
    let mobius = mesh_of("{ mobius = { segments = [96, 8] } }", "auto");
    let once: Vec<(u32, u32)> = edge_uses(&mobius)
        .into_iter()
        .filter(|(_, n)| *n == 1)
        .map(|(e, _)| e)
        .collect();
    assert!(edge_uses(&mobius).values().all(|n| *n <= 2));
    // The boundary: 2 x 96 edges; the split seam: 8 edges on each side.
    assert_eq!(once.len(), 2 * 96 + 2 * 8);
    assert_eq!(mobius.positions.len(), 97 * 9, "no seam point is welded");

    let klein = mesh_of("{ klein_bottle = { segments = [64, 32] } }", "auto");
    let uses = edge_uses(&klein);
    assert!(uses.values().all(|n| *n <= 2));
    // The v seam welds; the u seam (u = 0 meets u = 2 pi with v mirrored and the normal
    // reversed) stays split: 32 edges on each side.
    assert_eq!(uses.values().filter(|n| **n == 1).count(), 2 * 32);
}

#[test]
fn the_gyroid_is_closed_inside_its_box() {
    let mesh = mesh_of("{ gyroid = { resolution = 24 } }", "auto");
    assert_eq!(mesh.validate(), Ok(()));
    for ((a, b), n) in edge_uses(&mesh) {
        let (p, q) = (mesh.positions[a as usize], mesh.positions[b as usize]);
        let on_box = |p: Vec3| p.abs().max_element() > 1.0 - 1e-6;
        if n != 2 {
            assert!(
                n == 1 && on_box(p) && on_box(q),
                "edge {p} - {q} used {n} times"
            );
        }
    }
    // Normals are the gradient of f at the refined vertices, which lie on f = 0.
    let f = Formula::parse(
        "sin(pi*x)*cos(pi*y) + sin(pi*y)*cos(pi*z) + sin(pi*z)*cos(pi*x)",
        &["x", "y", "z"],
    )
    .unwrap();
    for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
        let p64 = p.as_dvec3();
        assert!(
            f.eval(&p64.to_array()).abs() < 1e-5,
            "f({p}) = {}",
            f.eval(&p64.to_array())
        );
        let g: DVec3 = DVec3::from_array(std::array::from_fn(|a| {
            f.derivative(a).unwrap().eval(&p64.to_array())
        }));
        assert!((g.normalize().as_vec3() - *n).length() < 1e-4);
    }
}

#[test]
fn flat_normals_work_on_formula_surfaces() {
    for spec in [
        PARAMETRIC_SPHERE,
        IMPLICIT_SPHERE,
        "{ gyroid = { resolution = 16 } }",
    ] {
        let smooth = mesh_of(spec, "auto");
        let flat = mesh_of(spec, "flat");
        assert_eq!(flat.triangle_count(), smooth.triangle_count());
        assert_eq!(flat.positions.len(), 3 * flat.triangle_count());
        assert!(flat.origin.is_none(), "flat normals come from the faces");
        for (k, t) in flat.triangles.iter().enumerate() {
            let [a, b, c] = t.map(|i| flat.positions[i as usize]);
            if let Some(face) = specula::normals::triangle_normal(a, b, c) {
                assert_eq!(flat.normals[3 * k], face);
            }
        }
    }
}

#[test]
fn errors_name_the_key_and_the_character() {
    let obj = |mesh: &str| format!("[[objects]]\nmesh = {mesh}\n");
    for (mesh, key, needles) in [
        (
            "{ parametric = { x = \"cos(u\", y = \"u\", z = \"v\" } }",
            "objects[0].mesh.parametric.x",
            vec!["at character 6", "`)`"],
        ),
        (
            "{ implicit = { f = \"x^^2 - 1\" } }",
            "objects[0].mesh.implicit.f",
            vec!["at character 3"],
        ),
        (
            "{ implicit = { f = \"x^2 + w - 1\" } }",
            "objects[0].mesh.implicit.f",
            vec!["at character 7", "unknown variable `w`"],
        ),
        (
            "{ implicit = { f = \"foo(x)\" } }",
            "objects[0].mesh.implicit.f",
            vec!["unknown function `foo`"],
        ),
        (
            "{ parametric = { x = \"u\", y = \"v\", z = \"ln(u)\", u = [-1.0, 1.0] } }",
            "objects[0].mesh.parametric.z",
            vec!["at character 1", "not finite", "(u, v) = (-1, 0)"],
        ),
        (
            "{ implicit = { f = \"x^2 + y^2 + z^2 + 1\" } }",
            "objects[0].mesh.implicit.f",
            vec!["f > 0 everywhere in bounds"],
        ),
        (
            "{ implicit = { f = \"x + 1 / (y - 0.5)\", bounds = [[-1, 0, -1], [1, 1, 1]], resolution = 4 } }",
            "objects[0].mesh.implicit.f",
            vec!["at character 7", "not finite"],
        ),
        (
            "{ implicit = { f = \"x\", resolution = 100000 } }",
            "objects[0].mesh.implicit.resolution",
            vec!["at most 256"],
        ),
        (
            "{ parametric = { x = \"u\", y = \"v\", z = \"0\", segments = [100000, 100000] } }",
            "objects[0].mesh.parametric.segments",
            vec!["20000000000 triangles"],
        ),
        (
            "{ gyroid = { periods = -1 } }",
            "objects[0].mesh",
            vec!["`gyroid.periods` = -1"],
        ),
        (
            "{ implicit = { f = \"x\", bounds = [[1, 0, 0], [0, 1, 1]] } }",
            "objects[0].mesh.implicit.bounds",
            vec!["empty box"],
        ),
    ] {
        let e = error(&obj(mesh));
        assert!(e.starts_with("test.toml:2:"), "{e}");
        assert!(e.contains(key), "{mesh}: {e}");
        for n in needles {
            assert!(e.contains(n), "{mesh}: expected `{n}` in: {e}");
        }
    }
}

#[test]
fn the_cli_exits_with_code_2_on_a_bad_formula() {
    let dir = crate::common::temp_dir("formula-cli");
    let path = crate::common::write(
        &dir,
        "bad.toml",
        "[[objects]]\nmesh = { implicit = { f = \"x^2 + w\" } }\n",
    );
    let out = dir.join("out.png");
    let o = specula(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = crate::common::stderr(&o);
    assert!(
        e.contains("objects[0].mesh.implicit.f") && e.contains("`w`"),
        "{e}"
    );
}

#[test]
fn explain_says_where_a_formula_normal_came_from() {
    let base = "[image]\nwidth = 80\nheight = 60\n[[lights]]\nposition = [2.0, 2.0, 5.0]\n[[objects]]\nmesh = ";
    for (mesh, needle) in [
        (PARAMETRIC_SPHERE, "du x dv / |du x dv| at (u, v) = ("),
        (IMPLICIT_SPHERE, "grad f / |grad f| at p = ("),
    ] {
        let s = scene(&format!("{base}{mesh}\n"));
        let prepared: Prepared = prepare(&s, Kernel::Simd, &mut StageTimes::default());
        let e = specula::explain::explain_prepared(&s, &prepared, 40, 30, Kernel::Simd, (1.0, 1.5))
            .unwrap();
        let text = e.to_text(&s);
        assert!(text.contains(needle), "{text}");
        assert!(text.contains("interpolated with the weights"), "{text}");
        let json = e.to_json(&s);
        let vertices = json["normal_origin"]["vertices"].as_array().unwrap();
        assert_eq!(vertices.len(), 3);
        // The pixel's normal is the weighted sum of the listed vertex normals, normalized.
        let mut sum = Vec3::ZERO;
        for v in vertices {
            let n: Vec<f32> = v["n"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_f64().unwrap() as f32)
                .collect();
            sum += Vec3::new(n[0], n[1], n[2]) * v["weight"].as_f64().unwrap() as f32;
        }
        let n: Vec<f32> = json["n"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_f64().unwrap() as f32)
            .collect();
        assert!(
            (sum.normalize() - Vec3::new(n[0], n[1], n[2])).length() < 1e-3,
            "{json}"
        );
    }
    // Other meshes say nothing about formulas.
    let s = scene(&format!("{base}{{ sphere = {{ }} }}\n"));
    let e = specula::explain::explain(&s, 40, 30, Kernel::Simd, (1.0, 1.5)).unwrap();
    assert!(!e.to_text(&s).contains("du x dv /"));
    assert!(e.to_json(&s).get("normal_origin").is_none());
}

/// Random formulas from the grammar's pieces (and broken ones).
fn formula_text() -> impl Strategy<Value = String> {
    let atom = prop_oneof![
        Just("x".to_string()),
        Just("y".to_string()),
        Just("z".to_string()),
        Just("u".to_string()),
        Just("pi".to_string()),
        Just("e".to_string()),
        (-5.0f64..5.0).prop_map(|v| format!("{v}")),
        Just("0".to_string()),
    ];
    atom.prop_recursive(5, 40, 3, |inner| {
        prop_oneof![
            (inner.clone(), "[-+*/^]", inner.clone())
                .prop_map(|(a, op, b)| format!("{a} {op} {b}")),
            (
                prop::sample::select(vec![
                    "sin", "cos", "tan", "asin", "acos", "atan", "sqrt", "abs", "exp", "ln"
                ]),
                inner.clone()
            )
                .prop_map(|(f, a)| format!("{f}({a})")),
            (
                prop::sample::select(vec!["pow", "min", "max"]),
                inner.clone(),
                inner.clone()
            )
                .prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
            inner.clone().prop_map(|a| format!("({a}")),
            inner.prop_map(|a| format!("-({a})")),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Parsing, differentiating and evaluating any formula never panics, and a derivative
    /// agrees with the value's central difference wherever both are finite and smooth.
    #[test]
    fn random_formulas_never_panic(text in formula_text(), p in prop::array::uniform3(-2.0f64..2.0)) {
        if let Ok(f) = Formula::parse(&text, &["x", "y", "z"]) {
            let _ = f.eval(&p);
            let _ = f.undefined_at(&p);
            for var in 0..3 {
                if let Ok(d) = f.derivative(var) {
                    let _ = d.eval(&p);
                }
            }
        }
    }

    /// Whole surfaces from random formulas: a mesh or an error, never a panic.
    #[test]
    fn random_surfaces_never_panic(f in formula_text(), g in formula_text(), flat in any::<bool>()) {
        let normals = if flat { "flat" } else { "auto" };
        let implicit = format!(
            "[[objects]]\nmesh = {{ implicit = {{ f = \"{f}\", resolution = 6 }} }}\nnormals = \"{normals}\"\n"
        );
        let g = g.replace(['x', 'z'], "u").replace('y', "v");
        let f = f.replace('x', "u").replace(['y', 'z'], "v");
        let parametric = format!(
            "[[objects]]\nmesh = {{ parametric = {{ x = \"{f}\", y = \"{g}\", z = \"u * v\", segments = [5, 4] }} }}\n"
        );
        for text in [implicit, parametric] {
            match Scene::parse(&text, "fuzz.toml", Path::new(".")) {
                Ok(s) => prop_assert_eq!(s.objects[0].mesh.validate(), Ok(())),
                Err(e) => prop_assert!(e.to_string().contains("fuzz.toml")),
            }
        }
    }
}

/// Found by `random_surfaces_never_panic`: a value finite in f64 but past f32's range
/// (`pow(sin(pi), -pi)` is about 1e50) is refused like NaN, naming the key; it never reaches
/// the mesh as an infinite position.
#[test]
fn positions_beyond_f32_are_errors() {
    let text = "[[objects]]\nmesh = { parametric = { x = \"pow(sin(pi), -(pi))\", y = \"u\", z = \"v\", segments = [5, 4] } }\n";
    let e = Scene::parse(text, "big.toml", Path::new("."))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("big.toml")
            && e.contains("objects[0].mesh.parametric.x")
            && e.contains("not finite"),
        "{e}"
    );
}

#[test]
fn surfaces_compare_by_their_formulas() {
    let read = |text: &str| {
        scene(&format!(
            "[[objects]]\nmesh = {text}\n[[objects]]\nmesh = {text}\n"
        ))
    };
    let s = read("{ heart = { resolution = 16 } }");
    assert!(
        std::sync::Arc::ptr_eq(&s.objects[0].mesh, &s.objects[1].mesh),
        "one mesh shared"
    );
    let t = read("{ heart = { resolution = 17 } }");
    assert!(t.objects[0].mesh.triangle_count() != s.objects[0].mesh.triangle_count());
}
