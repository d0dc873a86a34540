//! Figure primitives: one list of items, drawn by tiny-skia into a pixmap **and** written as
//! SVG, from the same paths.
//!
//! A [`Figure`] is a size and a list of [`Item`]s in pixels, y down (the crate's screen
//! convention). Each item is turned into tiny-skia [`Path`](tiny_skia::Path)s once per output; the rasterizer
//! fills or strokes them, the SVG writer prints the same paths as `<path d=...>` through
//! [`crate::teach::font::svg_path_data`]. Text is glyph outlines of the embedded font, so neither
//! output needs a font installed.
//!
//! ## Drawing order
//!
//! Items are drawn in four passes, each in item order:
//!
//! 1. **back**: polygons (fills, hatching, legend frames);
//! 2. **halo**: the halos of lines, arcs, arrows, dots and icons: a wider stroke in a
//!    contrasting color under each shape, so it reads on any background;
//! 3. **body**: the lines, arcs, arrows, dots and icons themselves;
//! 4. **text**: text items and labels, each its halo then its glyphs.
//!
//! Because every halo is drawn before every body, a halo never hides part of another arrow
//! (arrows that share a start point stay whole), and labels are always readable on top.
//!
//! ## Labels
//!
//! Arrows, lines and arcs can carry a [`Label`]. [`Figure::place_labels`] puts each one just
//! beyond its anchor (an arrow's tip, the middle of an arc) along the preferred direction and,
//! if that box would overlap another label, an obstacle (text, icon, dot, the
//! [`Figure::keep_out`] boxes, the strokes of lines, arrows and arcs) or leave the figure, tries
//! positions rotated around the anchor and pushed outward: see [`place_labels`]. A label may
//! be kept to a region ([`Label::within`], e.g. its side of a surface); one that had to go
//! far from its item gets a thin leader line back to it.
//!
//! ## Colors
//!
//! Each shading vector has one color, the same in every figure: [`vector_color`].

mod palette;
mod geometry;
mod text;
mod items;
mod shapes;
mod labels;
mod svg;
mod figure;
mod legend;

pub use figure::*;
pub use geometry::*;
pub use items::*;
pub use labels::*;
pub use legend::*;
pub use palette::*;
pub use text::*;

#[cfg(test)]
mod tests {
    use super::shapes::*;
    use super::*;
    use crate::model::vectors::VectorKind;
    use crate::teach::font::FontStyle;
    use glam::Vec2;
    use tiny_skia::{Color, Pixmap};

    fn rgb(p: tiny_skia::PremultipliedColorU8) -> [u8; 3] {
        [p.red(), p.green(), p.blue()]
    }

    #[test]
    fn vector_kinds_round_trip_through_their_names() {
        for k in VectorKind::ALL {
            assert_eq!(VectorKind::parse(k.label()), Some(k));
            assert_eq!(k.label().to_uppercase().parse::<VectorKind>(), Ok(k));
            assert_eq!(k.to_string(), k.label());
        }
        assert_eq!(VectorKind::parse(" Normal "), Some(VectorKind::N));
        let err = "q".parse::<VectorKind>().unwrap_err();
        assert!(err.to_string().contains("`q`"), "{err}");
    }

    #[test]
    fn vector_colors_are_distinct_and_saturated() {
        for (i, a) in VectorKind::ALL.iter().enumerate() {
            let [r, g, b] = a.rgb();
            let (hi, lo) = (r.max(g).max(b), r.min(g).min(b));
            assert!(hi - lo > 120, "{a:?} is not saturated");
            for b2 in &VectorKind::ALL[i + 1..] {
                let d: i32 = a
                    .rgb()
                    .iter()
                    .zip(b2.rgb())
                    .map(|(x, y)| (i32::from(*x) - i32::from(y)).abs())
                    .sum();
                assert!(d > 120, "{a:?} and {b2:?} are too close");
            }
        }
    }

    #[test]
    fn bounds_overlap_and_segment_tests() {
        let b = Bounds::new(Vec2::new(0.0, 0.0), Vec2::new(10.0, 10.0));
        assert!(b.overlaps(&Bounds::new(Vec2::splat(9.0), Vec2::splat(20.0))));
        assert!(!b.overlaps(&Bounds::new(Vec2::splat(10.0), Vec2::splat(20.0))));
        assert!(b.intersects_segment(Vec2::new(-5.0, 5.0), Vec2::new(15.0, 5.0)));
        assert!(b.intersects_segment(Vec2::new(5.0, 5.0), Vec2::new(5.0, 5.0)));
        assert!(!b.intersects_segment(Vec2::new(-5.0, 12.0), Vec2::new(15.0, 11.0)));
        assert!(!b.intersects_segment(Vec2::new(11.0, -5.0), Vec2::new(30.0, 5.0)));
        assert_eq!(
            b.overlap_area(&Bounds::new(Vec2::splat(5.0), Vec2::splat(20.0))),
            25.0
        );
    }

    /// The crowded case: six arrows from one point, 5 degrees apart.
    fn fan(n: usize, spacing_deg: f32) -> Figure {
        let mut f = Figure::new(800, 600);
        let p = Vec2::new(400.0, 300.0);
        for (i, kind) in VectorKind::ALL.iter().cycle().take(n).enumerate() {
            let a = (-90.0 + spacing_deg * i as f32).to_radians();
            f.push(Item::vector_arrow(
                *kind,
                p,
                p + Vec2::from_angle(a) * 200.0,
                3.0,
                22.0,
            ));
        }
        f
    }

    #[test]
    fn crowded_labels_never_overlap_and_stay_in_the_figure() {
        for (n, spacing) in [(6, 5.0), (6, 1.0), (12, 3.0), (6, 0.0)] {
            let mut f = fan(n, spacing);
            f.place_labels();
            let labels = f.labels();
            assert_eq!(labels.len(), n);
            for (i, (_, a)) in labels.iter().enumerate() {
                assert!(f.area().contains(a), "{a:?} leaves the figure");
                for (_, b) in &labels[i + 1..] {
                    assert!(!a.overlaps(b), "{n} at {spacing}: {a:?} overlaps {b:?}");
                }
            }
        }
    }

    #[test]
    fn crowded_labels_keep_clear_of_the_arrows() {
        let mut f = fan(6, 5.0);
        f.place_labels();
        let obstacles = f.obstacles();
        for (i, (_, b)) in f.labels().iter().enumerate() {
            for (j, s) in obstacles.segments.iter().enumerate() {
                // Clear of the other arrows' strokes and heads; clear of its own shaft line.
                let radius = if i == j { 0.0 } else { s.radius };
                assert!(
                    !b.expand(radius).intersects_segment(s.a, s.b),
                    "{i} {j} {b:?}"
                );
            }
        }
    }

    #[test]
    fn place_labels_separates_a_crowded_fan_of_requests() {
        // Six tips 5 degrees apart, 200 px from one point: about 17 px between tips, less
        // than a label's width.
        let p = Vec2::new(400.0, 300.0);
        let requests: Vec<LabelRequest> = (0..6)
            .map(|i| {
                let u = Vec2::from_angle((-90.0 + 5.0 * i as f32).to_radians());
                LabelRequest::new(p + u * 200.0, u, Vec2::new(14.0, 18.0), 5.0)
            })
            .collect();
        let area = Bounds::new(Vec2::ZERO, Vec2::new(800.0, 600.0));
        let boxes = place_labels(&requests, &Obstacles::default(), area);
        assert_eq!(boxes.len(), 6);
        for (i, a) in boxes.iter().enumerate() {
            assert!(area.contains(a));
            assert!((a.size() - Vec2::new(14.0, 18.0)).length() < 1e-3);
            // Each stays near its own tip (within a few label heights).
            assert!(a.distance_to(requests[i].spots[0].anchor) < 60.0, "{a:?}");
            for b in &boxes[i + 1..] {
                assert!(!a.expand(5.0).overlaps(b), "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn place_labels_survives_degenerate_requests() {
        let area = Bounds::new(Vec2::ZERO, Vec2::new(50.0, 50.0));
        let requests = [
            LabelRequest::new(Vec2::NAN, Vec2::ZERO, Vec2::new(10.0, 10.0), f32::NAN),
            LabelRequest::new(
                Vec2::splat(25.0),
                Vec2::X,
                Vec2::new(f32::INFINITY, 5.0),
                1.0,
            ),
            // Bigger than the area: placed anyway, with the least overlap.
            LabelRequest::new(Vec2::splat(25.0), Vec2::Y, Vec2::new(80.0, 80.0), 1.0),
            LabelRequest {
                spots: vec![],
                ..LabelRequest::new(Vec2::ZERO, Vec2::ZERO, Vec2::splat(4.0), 1.0)
            },
        ];
        let boxes = place_labels(&requests, &Obstacles::default(), area);
        assert_eq!(boxes.len(), 4);
        assert!(boxes.iter().all(|b| b.min.is_finite() && b.max.is_finite()));
    }

    #[test]
    fn labels_stay_within_their_region() {
        let mut f = Figure::new(400, 400);
        let mut arrow = Item::vector_arrow(
            VectorKind::T,
            Vec2::splat(200.0),
            Vec2::new(200.0, 100.0),
            3.0,
            20.0,
        );
        let below = Bounds::new(Vec2::new(0.0, 120.0), Vec2::splat(400.0));
        if let Some(l) = arrow.label_mut() {
            l.within = Some(below);
        }
        f.push(arrow);
        f.place_labels();
        let (_, b) = &f.labels()[0];
        assert!(below.contains(b), "{b:?}");
    }

    #[test]
    fn a_label_pushed_far_gets_a_leader_from_its_tip() {
        let mut f = Figure::new(400, 400);
        let tip = Vec2::new(200.0, 100.0);
        f.push(Item::vector_arrow(
            VectorKind::L,
            Vec2::splat(200.0),
            tip,
            3.0,
            20.0,
        ));
        // Keep everything within 60 px of the tip free of labels.
        f.keep_out
            .push(Bounds::from_center(tip, Vec2::splat(120.0)));
        f.place_labels();
        let (label, b) = &f.labels()[0];
        assert!(b.distance_to(tip) > 20.0, "{b:?}");
        let [from, to] = label.leader.expect("a leader");
        assert_eq!(from, tip);
        assert!(b.expand(label.size).contains_point(to));
        // A label next to its tip has none.
        let mut g = fan(1, 0.0);
        g.place_labels();
        assert_eq!(g.labels()[0].0.leader, None);
    }

    #[test]
    fn a_lone_label_sits_just_beyond_its_tip() {
        let mut f = Figure::new(400, 400);
        let (p, tip) = (Vec2::new(200.0, 300.0), Vec2::new(200.0, 100.0));
        f.push(Item::vector_arrow(VectorKind::N, p, tip, 3.0, 20.0));
        f.place_labels();
        let (label, b) = &f.labels()[0];
        // Straight up: centered over the tip, its bottom `gap` above it.
        assert!((b.center().x - tip.x).abs() < 1e-3, "{b:?}");
        assert!((b.max.y - (tip.y - 0.3 * label.size)).abs() < 1e-3, "{b:?}");
    }

    #[test]
    fn labels_pushed_to_the_edge_stay_inside() {
        let mut f = Figure::new(200, 200);
        f.push(Item::vector_arrow(
            VectorKind::R,
            Vec2::new(100.0, 100.0),
            Vec2::new(199.0, 1.0),
            2.0,
            18.0,
        ));
        f.place_labels();
        let (_, b) = &f.labels()[0];
        assert!(f.area().contains(b), "{b:?}");
    }

    /// The pixel of exactly `want` farthest from `p`, as a pixel center.
    fn farthest_pixel(pix: &Pixmap, want: [u8; 3], p: Vec2) -> Option<Vec2> {
        let mut far: Option<(f32, Vec2)> = None;
        for y in 0..pix.height() {
            for x in 0..pix.width() {
                if pix.pixel(x, y).map(rgb) == Some(want) {
                    let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    let d = c.distance(p);
                    if far.is_none_or(|(fd, _)| d > fd) {
                        far = Some((d, c));
                    }
                }
            }
        }
        far.map(|(_, c)| c)
    }

    #[test]
    fn arrow_tip_pixels_reach_the_tip_in_every_direction() {
        // In 360 directions at scattered sub-pixel offsets and three widths, the farthest pixel
        // of the arrow's exact color is within 2 px of the geometric tip, halo or not.
        for k in 0..360u16 {
            let deg = f32::from(k * 37 % 360);
            let offset = Vec2::new(
                (f32::from(k) * 0.377).fract(),
                (f32::from(k) * 0.619).fract(),
            );
            let width = [2.0, 3.0, 4.5][usize::from(k % 3)];
            let mut f = Figure::new(200, 200);
            let p = Vec2::splat(100.0) + offset;
            let tip = p + Vec2::from_angle(deg.to_radians()) * 70.0;
            f.push(Item::Arrow {
                from: p,
                to: tip,
                color: vector_color(VectorKind::H),
                width,
                halo: (k % 2 == 0).then_some(Color::BLACK),
                kind: None,
                label: None,
            });
            let pix = f.to_png_pixmap(Color::WHITE).unwrap();
            let c = farthest_pixel(&pix, VectorKind::H.rgb(), p).expect("arrow drawn");
            assert!(
                c.distance(tip) <= 2.0,
                "{deg} deg, width {width}: {c} vs {tip}"
            );
        }
    }

    #[test]
    fn zero_arcs_and_degenerate_items_draw_nothing() {
        let mut f = Figure::new(50, 50);
        let c = Vec2::splat(25.0);
        f.push(Item::Arc {
            center: c,
            radius: 10.0,
            start_angle: 1.0,
            end_angle: 1.0,
            color: Color::BLACK,
            width: 2.0,
            halo: Some(Color::BLACK),
            label: None,
        });
        f.push(Item::vector_arrow(VectorKind::N, c, c, 3.0, 0.0));
        f.push(Item::Line {
            from: c,
            to: Vec2::NAN,
            color: Color::BLACK,
            width: f32::NAN,
            dash: Some(Dash::Dotted),
            halo: None,
            label: None,
        });
        f.push(Item::Dot {
            center: c,
            radius: -1.0,
            color: Color::BLACK,
            halo: None,
        });
        f.push(Item::Polygon {
            points: vec![],
            fill: Some(Color::BLACK),
            stroke: Some((Color::BLACK, 1.0)),
        });
        f.push(Item::Icon {
            kind: IconKind::Eye,
            at: c,
            size: f32::INFINITY,
            halo: None,
        });
        let pix = f.to_png_pixmap(Color::WHITE).unwrap();
        assert!(pix.pixels().iter().all(|p| rgb(*p) == [255, 255, 255]));
        assert!(!f.to_svg().contains("class=\"arc\""));
    }

    #[test]
    fn arcs_pass_through_their_ends() {
        let path = arc_path(Vec2::ZERO, 10.0, 0.0, 2.0).unwrap();
        let pts = path.points();
        let (first, last) = (pts[0], pts[pts.len() - 1]);
        assert!((Vec2::new(first.x, first.y) - Vec2::new(10.0, 0.0)).length() < 1e-4);
        assert!((Vec2::new(last.x, last.y) - Vec2::from_angle(2.0) * 10.0).length() < 1e-4);
        // The midpoint of a 90-degree Bezier arc is within 0.03% of the radius.
        let b = arc_path(Vec2::ZERO, 100.0, 0.0, std::f32::consts::FRAC_PI_2)
            .unwrap()
            .compute_tight_bounds()
            .unwrap();
        assert!((b.right() - 100.0).abs() < 0.05 && (b.bottom() - 100.0).abs() < 0.05);
    }

    #[test]
    fn a_zero_size_figure_is_an_error() {
        let e = Figure::new(0, 10).to_png_pixmap(Color::WHITE).unwrap_err();
        assert_eq!(
            e,
            DrawError::Size {
                width: 0,
                height: 10
            }
        );
        assert!(
            e.to_string()
                .starts_with("figure size 0x10 cannot be drawn"),
            "{e}"
        );
        // The SVG of an empty figure is still a document.
        assert!(Figure::new(0, 0).to_svg().contains("</svg>"));
    }

    #[test]
    fn overlay_keeps_the_background_outside_the_items() {
        let mut pix = Pixmap::new(40, 40).unwrap();
        pix.fill(Color::from_rgba8(10, 20, 30, 255));
        let mut f = Figure::new(40, 40);
        f.push(Item::Dot {
            center: Vec2::splat(20.0),
            radius: 4.0,
            color: Color::WHITE,
            halo: None,
        });
        f.render(&mut pix);
        assert_eq!(rgb(pix.pixel(0, 0).unwrap()), [10, 20, 30]);
        assert_eq!(rgb(pix.pixel(20, 20).unwrap()), [255, 255, 255]);
    }

    #[test]
    fn subscript_markup_lowers_and_shrinks() {
        let plain = text_metrics("θl", 20.0, FontStyle::Regular);
        let sub = text_metrics("θ_l", 20.0, FontStyle::Regular);
        assert!(sub.width < plain.width);
        assert!(sub.descent > plain.descent);
        let group = text_metrics("η_{ab}c", 20.0, FontStyle::Regular);
        let parts = text_metrics("η", 20.0, FontStyle::Regular).width
            + text_metrics("ab", 14.0, FontStyle::Regular).width
            + text_metrics("c", 20.0, FontStyle::Regular).width;
        assert!((group.width - parts).abs() < 1e-3);
        // Trailing and unclosed markup do not panic.
        assert!(text_metrics("a_", 20.0, FontStyle::Regular).width > 0.0);
        assert!(text_metrics("a_{b", 20.0, FontStyle::Regular).width > 0.0);
    }

    #[test]
    fn legend_lists_each_vector_with_its_color() {
        let mut f = Figure::new(300, 300);
        let kinds = [VectorKind::N, VectorKind::T];
        let b = legend(&mut f, &kinds, Vec2::splat(10.0), 16.0);
        assert!((b.size() - legend_size(&kinds, 16.0)).length() < 1e-3);
        assert_eq!(f.keep_out, vec![b]);
        let texts: Vec<&str> = f
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Text { text, .. } => Some(text.as_str()),
                _ => None,
            })
            .collect();
        assert_eq!(texts, ["n", "normal", "t", "refraction"]);
        for item in &f.items {
            assert!(b.contains(&item.bounds().unwrap().expand(-1.0)), "{item:?}");
        }
        let pix = f.to_png_pixmap(Color::WHITE).unwrap();
        for k in kinds {
            assert!(pix.pixels().iter().any(|p| rgb(*p) == k.rgb()), "{k:?}");
        }
    }

    #[test]
    fn svg_has_one_group_per_arrow_and_label() {
        let f = fan(6, 5.0);
        let svg = f.to_svg();
        assert!(svg.starts_with("<svg"));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("class=\"arrow\"").count(), 6);
        assert_eq!(svg.matches("class=\"label\"").count(), 6);
        assert_eq!(svg.matches("<g").count(), svg.matches("</g>").count());
        assert!(svg.contains("data-vector=\"h\""));
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }
}
