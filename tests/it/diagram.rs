//! The textbook figure from the outside: arrows end where the formulas say, labels are drawn
//! where they were placed and never overlap, total internal reflection and mirror views are
//! drawn as such, the SVG is the same figure, and bad specs are errors naming the option.
//!
//! Expected vectors are written here from trigonometry (Snell's law, the mirror image about
//! `n`), not taken from the library: the figure's arrows are computed by `specula::vectors`, so
//! these tests check both that code and its drawing.

use glam::Vec2;
use proptest::prelude::*;
use specula::diagram::{DiagramSpec, TIR_TEXT, build, layout, render_png, render_svg, vectors_2d};
use specula::draw::{Bounds, Dash, Figure, Item};
use specula::vectors::VectorKind;
use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, StrokeDash, Transform,
};

// ----------------------------------------------------------------------- helpers ----

fn spec() -> DiagramSpec {
    DiagramSpec::default()
}

/// The vector of `kind` for a spec, from trigonometry: angles from `n = +Y`, positive to the
/// left; `r` mirrors `l` about `n`; `t` obeys `eta_l sin(theta_l) = eta_t sin(theta_t)` on the
/// far side of `-n`.
fn by_hand(s: &DiagramSpec, kind: VectorKind) -> Option<Vec2> {
    let (sl, cl) = s.light_angle_deg.to_radians().sin_cos();
    let (sv, cv) = s.view_angle_deg.to_radians().sin_cos();
    let l = Vec2::new(-sl, cl);
    let v = Vec2::new(-sv, cv);
    Some(match kind {
        VectorKind::N => Vec2::Y,
        VectorKind::L => l,
        VectorKind::V => v,
        VectorKind::R => Vec2::new(sl, cl),
        VectorKind::H => (l + v).normalize(),
        VectorKind::T => {
            let st = s.eta_l / s.eta_t * sl;
            if st.abs() > 1.0 {
                return None;
            }
            Vec2::new(st, -(1.0 - st * st).sqrt())
        }
    })
}

/// Where the arrow of `kind` must end on screen: `p + length * (x, -y)`.
fn expected_tip(s: &DiagramSpec, kind: VectorKind) -> Option<Vec2> {
    let lay = layout(s).unwrap();
    by_hand(s, kind).map(|v| lay.p + lay.length * Vec2::new(v.x, -v.y))
}

fn rgb(pix: &Pixmap, x: u32, y: u32) -> [u8; 3] {
    let p = pix.pixel(x, y).unwrap();
    [p.red(), p.green(), p.blue()]
}

fn color_rgb(c: Color) -> [u8; 3] {
    let u = c.to_color_u8();
    [u.red(), u.green(), u.blue()]
}

/// Pixel centers of exactly `want`, outside every `exclude` box.
fn pixels_of(pix: &Pixmap, want: [u8; 3], exclude: &[Bounds]) -> Vec<Vec2> {
    let mut out = Vec::new();
    for y in 0..pix.height() {
        for x in 0..pix.width() {
            let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            if rgb(pix, x, y) == want && !exclude.iter().any(|b| b.contains_point(c)) {
                out.push(c);
            }
        }
    }
    out
}

/// Where text, labels, legends and icons are: the places that are not arrows.
fn not_arrows(fig: &Figure) -> Vec<Bounds> {
    let mut out: Vec<Bounds> = fig.labels().iter().map(|(_, b)| b.expand(2.0)).collect();
    out.extend(fig.keep_out.iter().copied());
    for item in &fig.items {
        if matches!(item, Item::Text { .. } | Item::Icon { .. }) {
            out.extend(item.bounds());
        }
    }
    out
}

fn drawn_kinds(fig: &Figure) -> Vec<VectorKind> {
    fig.items
        .iter()
        .filter_map(|i| match i {
            Item::Arrow { kind, .. } => *kind,
            _ => None,
        })
        .collect()
}

/// Specs with six distinct, well separated arrows.
fn varied_specs() -> Vec<(&'static str, DiagramSpec)> {
    vec![
        ("default", spec()),
        (
            "equations",
            DiagramSpec {
                equations: true,
                ..spec()
            },
        ),
        (
            "square",
            DiagramSpec {
                width: 400,
                height: 400,
                light_angle_deg: 75.0,
                view_angle_deg: 10.0,
                ..spec()
            },
        ),
        (
            "dense above",
            DiagramSpec {
                eta_l: 1.5,
                eta_t: 1.0,
                light_angle_deg: 30.0,
                view_angle_deg: -60.0,
                equations: true,
                ..spec()
            },
        ),
        (
            "light right",
            DiagramSpec {
                light_angle_deg: -55.0,
                view_angle_deg: 20.0,
                width: 1000,
                height: 700,
                ..spec()
            },
        ),
    ]
}

// ------------------------------------------------------------------------ arrows ----

#[test]
fn arrow_tips_land_where_the_vectors_point() {
    for (name, s) in varied_specs() {
        let fig = build(&s).unwrap();
        let pix = fig.to_png_pixmap(Color::WHITE).unwrap();
        let p = layout(&s).unwrap().p;
        let exclude = not_arrows(&fig);
        assert_eq!(drawn_kinds(&fig), VectorKind::ALL, "{name}");
        for kind in VectorKind::ALL {
            let tip = expected_tip(&s, kind).unwrap();
            let far = pixels_of(&pix, kind.rgb(), &exclude)
                .into_iter()
                .max_by(|a, b| a.distance(p).total_cmp(&b.distance(p)))
                .unwrap_or_else(|| panic!("{name}: no {kind} pixels"));
            assert!(
                far.distance(tip) <= 2.0,
                "{name}: {kind} ends at {far}, expected {tip}"
            );
        }
    }
}

#[test]
fn arrow_items_match_the_formulas_exactly() {
    for (name, s) in varied_specs() {
        let fig = build(&s).unwrap();
        let p = layout(&s).unwrap().p;
        for item in &fig.items {
            if let Item::Arrow {
                from,
                to,
                kind: Some(kind),
                ..
            } = item
            {
                assert!(from.distance(p) < 1e-4, "{name} {kind}");
                let tip = expected_tip(&s, *kind).unwrap();
                assert!(to.distance(tip) < 1e-3, "{name} {kind}: {to} vs {tip}");
            }
        }
    }
}

// ------------------------------------------------------------------------ labels ----

#[test]
fn every_label_is_drawn_in_its_color_where_it_was_placed() {
    for (name, s) in varied_specs() {
        let fig = build(&s).unwrap();
        let pix = fig.to_png_pixmap(Color::WHITE).unwrap();
        let labels = fig.labels();
        // One per arrow, -n, three arcs, plus the critical angle when there is one.
        let critical = usize::from(s.eta_l > s.eta_t);
        assert_eq!(labels.len(), 6 + 1 + 3 + critical, "{name}");
        for (label, b) in &labels {
            let found = pixels_of(&pix, color_rgb(label.color), &[])
                .into_iter()
                .filter(|c| b.expand(3.0).contains_point(*c))
                .count();
            assert!(
                found >= 3,
                "{name}: label {:?} not drawn at {b:?}",
                label.text
            );
        }
    }
}

#[test]
fn label_boxes_overlap_nothing() {
    for (name, s) in varied_specs() {
        let fig = build(&s).unwrap();
        let labels = fig.labels();
        let texts: Vec<Bounds> = fig
            .items
            .iter()
            .filter(|i| matches!(i, Item::Text { .. } | Item::Icon { .. }))
            .filter_map(Item::bounds)
            .chain(fig.keep_out.iter().copied())
            .collect();
        for (i, (la, a)) in labels.iter().enumerate() {
            assert!(
                fig.area().contains(a),
                "{name}: {:?} leaves the figure",
                la.text
            );
            for (lb, b) in &labels[i + 1..] {
                assert!(
                    !a.overlaps(b),
                    "{name}: {:?} overlaps {:?}",
                    la.text,
                    lb.text
                );
            }
            for t in &texts {
                assert!(
                    !a.overlaps(t),
                    "{name}: {:?} overlaps text at {t:?}",
                    la.text
                );
            }
        }
    }
}

#[test]
fn labels_stay_on_their_side_of_the_surface() {
    for (name, s) in varied_specs() {
        let fig = build(&s).unwrap();
        let p = layout(&s).unwrap().p;
        for (label, b) in fig.labels() {
            let below = label.text == "t" || label.text == "−n" || label.text.starts_with("θ_t");
            if below {
                assert!(b.min.y > p.y, "{name}: {:?} at {b:?}", label.text);
            } else {
                assert!(b.max.y < p.y, "{name}: {:?} at {b:?}", label.text);
            }
        }
    }
}

// ------------------------------------------------------- refraction and reflection ----

fn tir_spec() -> DiagramSpec {
    DiagramSpec {
        eta_l: 1.5,
        eta_t: 1.0,
        light_angle_deg: 60.0,
        ..spec()
    }
}

#[test]
fn total_internal_reflection_draws_no_t_and_says_so() {
    let s = tir_spec();
    // sin(theta_t) = 1.5 sin(60) = 1.3 > 1: no transmitted ray.
    assert_eq!(by_hand(&s, VectorKind::T), None);
    let fig = build(&s).unwrap();
    assert!(!drawn_kinds(&fig).contains(&VectorKind::T));
    let pix = fig.to_png_pixmap(Color::WHITE).unwrap();
    assert!(pixels_of(&pix, VectorKind::T.rgb(), &[]).is_empty());
    let tir: Vec<&Item> = fig
        .items
        .iter()
        .filter(|i| matches!(i, Item::Text { text, .. } if text == TIR_TEXT))
        .collect();
    assert_eq!(tir.len(), 1);
    // It is where t would be: below the surface, on the far side of -n from l.
    let b = tir[0].bounds().unwrap();
    let p = layout(&s).unwrap().p;
    assert!(b.min.y > p.y && b.min.x > p.x, "{b:?}");
    // No θ_t arc either.
    assert!(!fig.labels().iter().any(|(l, _)| l.text.starts_with("θ_t")));
}

#[test]
fn mirror_view_gives_a_zero_alpha_arc() {
    let s = DiagramSpec {
        view_angle_deg: -40.0,
        ..spec()
    };
    let v = vectors_2d(&s).unwrap();
    assert!((v.r - v.v).length() < 1e-6);
    assert!(v.alpha_deg < 0.05, "{}", v.alpha_deg);
    let fig = build(&s).unwrap();
    let alpha: Vec<&Item> = fig
        .items
        .iter()
        .filter(|i| i.label().is_some_and(|l| l.text.starts_with("α")))
        .collect();
    assert_eq!(alpha.len(), 1);
    assert_eq!(alpha[0].label().unwrap().text, "α = 0.0°");
    let Item::Arc {
        start_angle,
        end_angle,
        ..
    } = alpha[0]
    else {
        panic!("α is an arc");
    };
    assert_eq!(start_angle, end_angle);
    // Drawn alone (label removed), it leaves the canvas blank.
    let mut arc = alpha[0].clone();
    if let Item::Arc { label, .. } = &mut arc {
        *label = None;
    }
    let mut only = Figure::new(s.width, s.height);
    only.push(arc);
    let pix = only.to_png_pixmap(Color::WHITE).unwrap();
    assert!(
        pix.pixels()
            .iter()
            .all(|p| p.red() == 255 && p.green() == 255)
    );
}

fn critical_lines(fig: &Figure) -> Vec<&Item> {
    fig.items
        .iter()
        .filter(|i| {
            matches!(
                i,
                Item::Line {
                    dash: Some(Dash::Dotted),
                    ..
                }
            )
        })
        .collect()
}

#[test]
fn critical_angle_line_is_drawn_exactly_when_light_is_in_the_denser_medium() {
    for (el, et) in [(1.0, 1.5), (1.5, 1.0), (1.2, 1.2), (2.4, 1.33)] {
        let s = DiagramSpec {
            eta_l: el,
            eta_t: et,
            light_angle_deg: 20.0,
            ..spec()
        };
        let fig = build(&s).unwrap();
        let lines = critical_lines(&fig);
        if el > et {
            assert_eq!(lines.len(), 1, "{el} -> {et}");
            let Item::Line {
                from, to, label, ..
            } = lines[0]
            else {
                unreachable!()
            };
            // Its angle from n is asin(eta_t / eta_l), on the side of l.
            let d = (*to - *from).normalize();
            let theta = (-d.y).acos().to_degrees();
            let want = (et / el).asin().to_degrees();
            assert!((theta - want).abs() < 0.01, "{theta} vs {want}");
            assert!(d.x < 0.0, "l is on the left");
            let text = &label.as_ref().unwrap().text;
            assert_eq!(text, &format!("θ_c = {want:.1}°"));
        } else {
            assert!(lines.is_empty(), "{el} -> {et}");
        }
    }
}

// --------------------------------------------------------------------------- svg ----

/// Checks that every tag is closed in order; returns the number of elements.
fn check_tags(svg: &str) -> usize {
    let mut stack: Vec<String> = Vec::new();
    let mut count = 0;
    let mut rest = svg;
    while let Some(start) = rest.find('<') {
        let end = rest[start..].find('>').expect("unclosed <") + start;
        let tag = &rest[start + 1..end];
        assert!(!tag.contains('<'), "nested < in {tag}");
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(stack.pop().as_deref(), Some(name), "mismatched </{name}>");
        } else {
            count += 1;
            if !tag.ends_with('/') {
                let name = tag.split_whitespace().next().unwrap().to_string();
                stack.push(name);
            }
        }
        rest = &rest[end + 1..];
    }
    assert!(stack.is_empty(), "unclosed {stack:?}");
    count
}

#[test]
fn svg_is_well_formed_and_has_the_figures_arrows_and_labels() {
    for (name, s) in varied_specs().into_iter().chain([("tir", tir_spec())]) {
        let fig = build(&s).unwrap();
        let svg = render_svg(&s).unwrap();
        assert!(
            svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""),
            "{name}"
        );
        assert!(svg.trim_end().ends_with("</svg>"), "{name}");
        assert!(check_tags(&svg) > 50, "{name}");
        let arrows = drawn_kinds(&fig);
        assert_eq!(
            svg.matches("class=\"arrow\"").count(),
            arrows.len(),
            "{name}"
        );
        for k in &arrows {
            let group = format!("class=\"arrow\" data-vector=\"{k}\"");
            assert_eq!(svg.matches(&group).count(), 1, "{name}: {group}");
        }
        assert_eq!(
            svg.matches("class=\"label\"").count(),
            fig.labels().len(),
            "{name}"
        );
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{name}");
        // Text is glyph outlines: no <text>, no font reference.
        assert!(!svg.contains("<text") && !svg.contains("font"), "{name}");
    }
}

/// Parses an attribute of one `<path .../>` line.
fn attr<'a>(line: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = line.find(&key)? + key.len();
    let len = line[start..].find('"')?;
    Some(&line[start..start + len])
}

fn parse_color(hex: &str, opacity: Option<&str>) -> Color {
    let v = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).unwrap();
    let mut c = Color::from_rgba8(v(1), v(3), v(5), 255);
    if let Some(o) = opacity {
        c.set_alpha(o.parse().unwrap());
    }
    c
}

/// Draws the SVG this crate writes (paths with absolute M/L/Q/C/Z, a background rect) with
/// tiny-skia: a stand-in for an SVG viewer, enough to compare the SVG with the PNG.
fn rasterize_svg(svg: &str, width: u32, height: u32) -> Pixmap {
    let mut pix = Pixmap::new(width, height).unwrap();
    for line in svg.lines() {
        if line.starts_with("<rect") {
            pix.fill(parse_color(attr(line, "fill").unwrap(), None));
            continue;
        }
        if !line.starts_with("<path") {
            continue;
        }
        let mut pb = PathBuilder::new();
        let d = attr(line, "d").unwrap();
        let mut tokens = d
            .split(|c: char| c == ' ' || c.is_ascii_alphabetic())
            .filter(|t| !t.is_empty())
            .map(|t| t.parse::<f32>().unwrap());
        for cmd in d.chars().filter(char::is_ascii_alphabetic) {
            let mut n = || tokens.next().unwrap();
            match cmd {
                'M' => pb.move_to(n(), n()),
                'L' => pb.line_to(n(), n()),
                'Q' => pb.quad_to(n(), n(), n(), n()),
                'C' => pb.cubic_to(n(), n(), n(), n(), n(), n()),
                'Z' => pb.close(),
                other => panic!("unexpected command {other}"),
            }
        }
        let Some(path) = pb.finish() else { continue };
        let mut paint = Paint::default();
        match attr(line, "fill") {
            Some("none") | None => {
                paint.set_color(parse_color(
                    attr(line, "stroke").unwrap(),
                    attr(line, "stroke-opacity"),
                ));
                let stroke = Stroke {
                    width: attr(line, "stroke-width").unwrap().parse().unwrap(),
                    line_cap: match attr(line, "stroke-linecap") {
                        Some("round") => LineCap::Round,
                        Some("square") => LineCap::Square,
                        _ => LineCap::Butt,
                    },
                    line_join: match attr(line, "stroke-linejoin") {
                        Some("round") => LineJoin::Round,
                        Some("bevel") => LineJoin::Bevel,
                        _ => LineJoin::Miter,
                    },
                    dash: attr(line, "stroke-dasharray").and_then(|a| {
                        StrokeDash::new(a.split(' ').map(|v| v.parse().unwrap()).collect(), 0.0)
                    }),
                    ..Stroke::default()
                };
                pix.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
            }
            Some(fill) => {
                paint.set_color(parse_color(fill, attr(line, "fill-opacity")));
                pix.fill_path(
                    &path,
                    &paint,
                    FillRule::Winding,
                    Transform::identity(),
                    None,
                );
            }
        }
    }
    pix
}

#[test]
fn svg_draws_the_same_picture_as_the_png() {
    for (name, s) in varied_specs().into_iter().chain([("tir", tir_spec())]) {
        let png = render_png(&s).unwrap();
        let svg = rasterize_svg(&render_svg(&s).unwrap(), s.width, s.height);
        let differ = png
            .pixels()
            .iter()
            .zip(svg.pixels())
            .filter(|(a, b)| {
                let d = |x: u8, y: u8| x.abs_diff(y);
                d(a.red(), b.red())
                    .max(d(a.green(), b.green()))
                    .max(d(a.blue(), b.blue()))
                    > 24
            })
            .count();
        // Coordinates are rounded to 1/100 px in the SVG: a few edge pixels may move.
        let total = png.pixels().len();
        assert!(
            differ * 1000 < total,
            "{name}: {differ} of {total} pixels differ"
        );
    }
}

// ------------------------------------------------------------------ bad specs ----

#[test]
fn bad_specs_are_errors_naming_the_option() {
    let cases: [(DiagramSpec, &str); 5] = [
        (
            DiagramSpec {
                light_angle_deg: 95.0,
                ..spec()
            },
            "light_angle_deg",
        ),
        (
            DiagramSpec {
                view_angle_deg: -120.0,
                ..spec()
            },
            "view_angle_deg",
        ),
        (
            DiagramSpec {
                eta_l: 0.0,
                ..spec()
            },
            "eta_l",
        ),
        (
            DiagramSpec {
                eta_t: f32::NAN,
                ..spec()
            },
            "eta_t",
        ),
        (DiagramSpec { width: 0, ..spec() }, "width"),
    ];
    for (s, option) in cases {
        for message in [
            render_png(&s).unwrap_err().to_string(),
            render_svg(&s).unwrap_err().to_string(),
            build(&s).unwrap_err().to_string(),
            vectors_2d(&s).unwrap_err().to_string(),
        ] {
            assert!(message.starts_with(option), "{message}");
        }
    }
    let tall = DiagramSpec {
        height: 100_000,
        ..spec()
    };
    assert!(
        render_png(&tall)
            .unwrap_err()
            .to_string()
            .contains("height = 100000")
    );
}

// ----------------------------------------------------------------- scaling ----

#[test]
fn a_bigger_figure_is_the_same_geometry_scaled() {
    let small = build(&spec()).unwrap();
    let big = build(&DiagramSpec {
        width: 2400,
        height: 1800,
        ..spec()
    })
    .unwrap();
    assert_eq!(small.items.len(), big.items.len());
    for (a, b) in small.items.iter().zip(&big.items) {
        if let (
            Item::Arrow {
                from: fa,
                to: ta,
                width: wa,
                ..
            },
            Item::Arrow {
                from: fb,
                to: tb,
                width: wb,
                ..
            },
        ) = (a, b)
        {
            assert!((*fa * 3.0).distance(*fb) < 1e-3);
            assert!((*ta * 3.0).distance(*tb) < 1e-3);
            assert!((wa * 3.0 - wb).abs() < 1e-4);
        }
    }
    for ((la, a), (lb, b)) in small.labels().iter().zip(big.labels()) {
        assert_eq!(la.text, lb.text);
        assert!((la.size * 3.0 - lb.size).abs() < 1e-3);
        assert!(
            (a.center() * 3.0).distance(b.center()) < 3.0,
            "{:?}: {a:?} vs {b:?}",
            la.text
        );
    }
}

#[test]
fn the_smallest_and_a_large_figure_draw() {
    for (w, h) in [(16, 16), (16, 400), (3000, 16)] {
        let s = DiagramSpec {
            width: w,
            height: h,
            equations: true,
            ..spec()
        };
        let pix = render_png(&s).unwrap();
        assert_eq!((pix.width(), pix.height()), (w, h));
        assert!(render_svg(&s).unwrap().contains("</svg>"));
    }
}

// ---------------------------------------------------------------- properties ----

fn any_vectors() -> impl Strategy<Value = Vec<VectorKind>> {
    proptest::sample::subsequence(VectorKind::ALL.to_vec(), 0..=6)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn any_valid_spec_builds_with_disjoint_labels_and_exact_arrows(
        light in -89.0f32..89.0,
        view in -89.0f32..89.0,
        eta_l in 0.5f32..3.0,
        eta_t in 0.5f32..3.0,
        vectors in any_vectors(),
        width in 200u32..1400,
        height in 200u32..1000,
        equations in any::<bool>(),
    ) {
        let s = DiagramSpec {
            light_angle_deg: light,
            view_angle_deg: view,
            eta_l,
            eta_t,
            vectors: vectors.clone(),
            width,
            height,
            equations,
        };
        let fig = build(&s).unwrap();
        let labels = fig.labels();
        for (i, (_, a)) in labels.iter().enumerate() {
            prop_assert!(fig.area().contains(a));
            for (_, b) in &labels[i + 1..] {
                prop_assert!(!a.overlaps(b), "{:?} {:?}", a, b);
            }
        }
        for item in &fig.items {
            if let Item::Arrow { to, kind: Some(kind), .. } = item {
                prop_assert!(vectors.contains(kind));
                let tip = expected_tip(&s, *kind).unwrap();
                // The trigonometry here and the vector code agree to f32 rounding.
                prop_assert!(to.distance(tip) < 0.01, "{}: {} vs {}", kind, to, tip);
            }
        }
        let t_drawn = drawn_kinds(&fig).contains(&VectorKind::T);
        prop_assert_eq!(t_drawn, vectors.contains(&VectorKind::T) && by_hand(&s, VectorKind::T).is_some());
    }

    #[test]
    fn any_invalid_number_is_an_error_not_a_panic(
        light in prop_oneof![Just(f32::NAN), Just(f32::INFINITY), 90.0f32..1e9, -1e9f32..-90.0],
        eta in prop_oneof![Just(f32::NAN), Just(0.0f32), -10.0f32..0.0, Just(f32::NEG_INFINITY)],
        size in prop_oneof![0u32..16, 16385u32..u32::MAX],
        which in 0usize..3,
    ) {
        let mut s = spec();
        match which {
            0 => s.light_angle_deg = light,
            1 => s.eta_t = eta,
            _ => s.height = size,
        }
        let name = ["light_angle_deg", "eta_t", "height"][which];
        let e = render_png(&s).unwrap_err().to_string();
        prop_assert!(e.starts_with(name), "{}", e);
    }
}

// ---------------------------------------------------------------- samples ----

/// Writes sample figures to the temp directory to look at:
/// `cargo test --release --test diagram -- --ignored`.
#[test]
#[ignore = "writes sample PNG and SVG files to the temp directory"]
fn write_samples() {
    let mut specs = varied_specs();
    specs.push(("tir", tir_spec()));
    specs.push((
        "mirror",
        DiagramSpec {
            view_angle_deg: -40.0,
            ..spec()
        },
    ));
    specs.push((
        "square-big",
        DiagramSpec {
            width: 1200,
            height: 1200,
            light_angle_deg: 75.0,
            view_angle_deg: 10.0,
            ..spec()
        },
    ));
    let dir = std::env::temp_dir();
    for (name, s) in specs {
        let name = name.replace(' ', "-");
        render_png(&s)
            .unwrap()
            .save_png(dir.join(format!("specula-diagram-{name}.png")))
            .unwrap();
        std::fs::write(
            dir.join(format!("specula-diagram-{name}.svg")),
            render_svg(&s).unwrap(),
        )
        .unwrap();
    }
}
