//! Items as tiny-skia paths, in the four drawing passes (back, halo, body, text), painted into a pixmap.

use glam::Vec2;
use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, Stroke, StrokeDash,
    Transform,
};

use super::geometry::arc_sweep;
use super::items::{IconKind, Item, halo_thickness};
use super::palette::tint;
use super::text::{rich_text_path, text_metrics, text_origin};
use crate::teach::font::FontStyle;

/// The drawing passes, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Pass {
    Back,
    Halo,
    Body,
    Text,
}

pub(crate) const PASSES: [Pass; 4] = [Pass::Back, Pass::Halo, Pass::Body, Pass::Text];

impl Pass {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Self::Back => "back",
            Self::Halo => "halo",
            Self::Body => "body",
            Self::Text => "text",
        }
    }
}

/// How a path is painted.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Ink {
    Fill(Color),
    Stroke {
        color: Color,
        width: f32,
        cap: LineCap,
        join: LineJoin,
        dash: Option<Vec<f32>>,
    },
}

/// One path, how to paint it, in which pass, and whether it belongs to the item's label.
pub(crate) struct Shape {
    pub(crate) pass: Pass,
    pub(crate) path: Path,
    pub(crate) ink: Ink,
    pub(crate) label: bool,
}

/// A valid positive finite width, else `None`.
pub(crate) fn width_ok(w: f32) -> Option<f32> {
    (w.is_finite() && w > 0.0).then_some(w)
}

pub(crate) fn stroke_ink(color: Color, width: f32, cap: LineCap) -> Ink {
    Ink::Stroke {
        color,
        width,
        cap,
        join: LineJoin::Round,
        dash: None,
    }
}

pub(crate) fn line_path(a: Vec2, b: Vec2) -> Option<Path> {
    let mut pb = PathBuilder::new();
    pb.move_to(a.x, a.y);
    pb.line_to(b.x, b.y);
    pb.finish()
}

pub(crate) fn polygon_path(points: &[Vec2]) -> Option<Path> {
    let (first, rest) = points.split_first()?;
    let mut pb = PathBuilder::new();
    pb.move_to(first.x, first.y);
    for p in rest {
        pb.line_to(p.x, p.y);
    }
    if points.len() > 2 {
        pb.close();
    }
    pb.finish()
}

pub(crate) fn circle_path(c: Vec2, r: f32) -> Option<Path> {
    PathBuilder::from_circle(c.x, c.y, width_ok(r)?)
}

/// An arc as cubic Bezier segments of at most 90 degrees (`k = 4/3 tan(step/4)`); `None` for a
/// zero sweep or radius.
pub(crate) fn arc_path(center: Vec2, radius: f32, start: f32, end: f32) -> Option<Path> {
    let sweep = arc_sweep(start, end)?;
    let radius = width_ok(radius)?;
    if sweep == 0.0 || !center.is_finite() || !start.is_finite() {
        return None;
    }
    let n = (sweep.abs() / std::f32::consts::FRAC_PI_2).ceil().max(1.0) as usize;
    let step = sweep / n as f32;
    let k = 4.0 / 3.0 * (step / 4.0).tan();
    let at = |a: f32| center + Vec2::from_angle(a) * radius;
    let tangent = |a: f32| Vec2::from_angle(a).perp() * radius * k;
    let mut pb = PathBuilder::new();
    let p0 = at(start);
    pb.move_to(p0.x, p0.y);
    for i in 0..n {
        let a = start + step * i as f32;
        let b = a + step;
        let (p0, p3) = (at(a), at(b));
        let (c1, c2) = (p0 + tangent(a), p3 - tangent(b));
        pb.cubic_to(c1.x, c1.y, c2.x, c2.y, p3.x, p3.y);
    }
    pb.finish()
}

/// The head of an arrow: a triangle with rounded corners, drawn as an inner triangle filled
/// and stroked `2 rho` wide with round joins, so that its outer hull reaches exactly `to`.
pub(crate) struct Head {
    /// Where the shaft may end: a little inside the head, so that no seam shows.
    pub(crate) shaft_end: Vec2,
    /// The inner triangle, tip first.
    pub(crate) triangle: [Vec2; 3],
    /// The corner radius (half the outline stroke).
    pub(crate) rho: f32,
}

/// The head of an arrow `width` wide from `from` to `to`: `5 width` long and `5 width` wide
/// overall (shrunk to 60% of a short arrow), corners rounded by half the shaft width. A
/// rounded tip is also what keeps pixels of the pure color within about 1.5 px of `to` (a
/// sharp tip thins out to partial coverage 2 to 3 px before its point). `None` when
/// degenerate.
pub(crate) fn arrow_head(from: Vec2, to: Vec2, width: f32) -> Option<Head> {
    let width = width_ok(width)?;
    if !(from.is_finite() && to.is_finite()) {
        return None;
    }
    let d = to - from;
    let dir = d.try_normalize()?;
    let head_len = (5.0 * width).min(0.6 * d.length());
    let rho = (0.5 * width).min(0.15 * head_len);
    let half = 0.5 * head_len - rho;
    let tip = to - dir * rho;
    let base = to - dir * (head_len - rho);
    let side = dir.perp() * half;
    Some(Head {
        shaft_end: base + (tip - base) * 0.3,
        triangle: [tip, base + side, base - side],
        rho,
    })
}

/// The shapes of one item (its label's shapes marked `label`).
pub(crate) fn item_shapes(item: &Item) -> Vec<Shape> {
    let mut out = Vec::new();
    let mut push = |pass, path: Option<Path>, ink| {
        if let Some(path) = path {
            out.push(Shape {
                pass,
                path,
                ink,
                label: false,
            });
        }
    };
    match item {
        Item::Line {
            from,
            to,
            color,
            width,
            dash,
            halo,
            ..
        } => {
            if let Some(w) = width_ok(*width) {
                let (cap, dash) = match dash {
                    Some(d) => (d.cap(), Some(d.array(w))),
                    None => (LineCap::Butt, None),
                };
                if let Some(h) = halo {
                    push(
                        Pass::Halo,
                        line_path(*from, *to),
                        Ink::Stroke {
                            color: *h,
                            width: w + 2.0 * halo_thickness(w),
                            cap: LineCap::Round,
                            join: LineJoin::Round,
                            dash: None,
                        },
                    );
                }
                push(
                    Pass::Body,
                    line_path(*from, *to),
                    Ink::Stroke {
                        color: *color,
                        width: w,
                        cap,
                        join: LineJoin::Round,
                        dash,
                    },
                );
            }
        }
        Item::Arrow {
            from,
            to,
            color,
            width,
            halo,
            ..
        } => {
            if let Some(head) = arrow_head(*from, *to, *width) {
                let outline = 2.0 * head.rho;
                if let Some(h) = halo {
                    let t = halo_thickness(*width);
                    push(
                        Pass::Halo,
                        line_path(*from, head.shaft_end),
                        stroke_ink(*h, width + 2.0 * t, LineCap::Round),
                    );
                    push(Pass::Halo, polygon_path(&head.triangle), Ink::Fill(*h));
                    push(
                        Pass::Halo,
                        polygon_path(&head.triangle),
                        stroke_ink(*h, outline + 2.0 * t, LineCap::Round),
                    );
                }
                push(
                    Pass::Body,
                    line_path(*from, head.shaft_end),
                    stroke_ink(*color, *width, LineCap::Butt),
                );
                push(Pass::Body, polygon_path(&head.triangle), Ink::Fill(*color));
                if outline > 0.0 {
                    push(
                        Pass::Body,
                        polygon_path(&head.triangle),
                        stroke_ink(*color, outline, LineCap::Round),
                    );
                }
            }
        }
        Item::Arc {
            center,
            radius,
            start_angle,
            end_angle,
            color,
            width,
            halo,
            ..
        } => {
            if let Some(w) = width_ok(*width) {
                let path = || arc_path(*center, *radius, *start_angle, *end_angle);
                if let Some(h) = halo {
                    push(
                        Pass::Halo,
                        path(),
                        stroke_ink(*h, w + 2.0 * halo_thickness(w), LineCap::Round),
                    );
                }
                push(Pass::Body, path(), stroke_ink(*color, w, LineCap::Butt));
            }
        }
        Item::Text {
            text,
            position,
            size,
            color,
            style,
            anchor,
            halo,
        } => {
            let (origin, _) = text_origin(text, *size, *style, *anchor, *position);
            text_shapes(&mut push, text, *size, *style, origin, *color, *halo);
        }
        Item::Dot {
            center,
            radius,
            color,
            halo,
        } => {
            if let Some(h) = halo {
                let t = halo_thickness(*radius);
                push(Pass::Halo, circle_path(*center, radius + t), Ink::Fill(*h));
            }
            push(Pass::Body, circle_path(*center, *radius), Ink::Fill(*color));
        }
        Item::Polygon {
            points,
            fill,
            stroke,
        } => {
            if let Some(c) = fill {
                push(Pass::Back, polygon_path(points), Ink::Fill(*c));
            }
            if let Some((c, w)) = stroke
                && let Some(w) = width_ok(*w)
            {
                push(
                    Pass::Back,
                    polygon_path(points),
                    stroke_ink(*c, w, LineCap::Butt),
                );
            }
        }
        Item::Icon {
            kind,
            at,
            size,
            halo,
        } => {
            if let Some(s) = width_ok(*size) {
                icon_shapes(&mut push, *kind, *at, s, *halo);
            }
        }
    }
    if let Some(label) = item.label()
        && let Some(b) = label.placed
    {
        let m = text_metrics(&label.text, label.size, label.style);
        let origin = Vec2::new(b.min.x, b.min.y + m.ascent);
        let mut label_shapes = Vec::new();
        let mut push_label = |pass, path: Option<Path>, ink| {
            if let Some(path) = path {
                label_shapes.push(Shape {
                    pass,
                    path,
                    ink,
                    label: true,
                });
            }
        };
        if let Some([from, to]) = label.leader {
            push_label(
                Pass::Text,
                line_path(from, to),
                stroke_ink(
                    tint(label.color, 0.35),
                    (0.06 * label.size).max(0.75),
                    LineCap::Round,
                ),
            );
        }
        text_shapes(
            &mut push_label,
            &label.text,
            label.size,
            label.style,
            origin,
            label.color,
            label.halo,
        );
        out.extend(label_shapes);
    }
    out
}

/// The halo stroke and glyph fill of a text whose pen starts at `origin`.
pub(crate) fn text_shapes(
    push: &mut impl FnMut(Pass, Option<Path>, Ink),
    text: &str,
    size: f32,
    style: FontStyle,
    origin: Vec2,
    color: Color,
    halo: Option<Color>,
) {
    let Some(path) = rich_text_path(text, size, style, origin.x, origin.y) else {
        return;
    };
    if let Some(h) = halo {
        push(
            Pass::Text,
            Some(path.clone()),
            stroke_ink(h, (0.22 * size).max(1.5), LineCap::Round),
        );
    }
    push(Pass::Text, Some(path), Ink::Fill(color));
}

/// The shapes of an icon `s` pixels across centered at `c`.
pub(crate) fn icon_shapes(
    push: &mut impl FnMut(Pass, Option<Path>, Ink),
    kind: IconKind,
    c: Vec2,
    s: f32,
    halo: Option<Color>,
) {
    let outline = Color::from_rgba8(0x3a, 0x3a, 0x3a, 255);
    match kind {
        IconKind::Light => {
            let ray = Color::from_rgba8(0xc8, 0x8a, 0x00, 255);
            let rays = || {
                let mut pb = PathBuilder::new();
                for i in 0..8 {
                    let u = Vec2::from_angle(i as f32 * std::f32::consts::FRAC_PI_4);
                    let (a, b) = (c + u * 0.36 * s, c + u * 0.5 * s);
                    pb.move_to(a.x, a.y);
                    pb.line_to(b.x, b.y);
                }
                pb.finish()
            };
            if let Some(h) = halo {
                push(Pass::Halo, rays(), stroke_ink(h, 0.2 * s, LineCap::Round));
                push(Pass::Halo, circle_path(c, 0.34 * s), Ink::Fill(h));
            }
            push(
                Pass::Body,
                rays(),
                stroke_ink(ray, 0.08 * s, LineCap::Round),
            );
            push(
                Pass::Body,
                circle_path(c, 0.25 * s),
                Ink::Fill(Color::from_rgba8(0xff, 0xd2, 0x3f, 255)),
            );
            push(
                Pass::Body,
                circle_path(c, 0.25 * s),
                stroke_ink(ray, 0.06 * s, LineCap::Butt),
            );
        }
        IconKind::Eye => {
            let lens = || {
                let mut pb = PathBuilder::new();
                pb.move_to(c.x - 0.5 * s, c.y);
                pb.quad_to(c.x, c.y - 0.62 * s, c.x + 0.5 * s, c.y);
                pb.quad_to(c.x, c.y + 0.62 * s, c.x - 0.5 * s, c.y);
                pb.close();
                pb.finish()
            };
            if let Some(h) = halo {
                push(Pass::Halo, lens(), Ink::Fill(h));
                push(Pass::Halo, lens(), stroke_ink(h, 0.24 * s, LineCap::Round));
            }
            push(Pass::Body, lens(), Ink::Fill(Color::WHITE));
            push(
                Pass::Body,
                circle_path(c, 0.2 * s),
                Ink::Fill(Color::from_rgba8(0x5a, 0x82, 0xaa, 255)),
            );
            push(Pass::Body, circle_path(c, 0.09 * s), Ink::Fill(outline));
            push(
                Pass::Body,
                circle_path(c + Vec2::new(0.06, -0.06) * s, 0.035 * s),
                Ink::Fill(Color::WHITE),
            );
            push(
                Pass::Body,
                lens(),
                stroke_ink(outline, 0.07 * s, LineCap::Round),
            );
        }
    }
}

pub(crate) fn paint_shape(pixmap: &mut Pixmap, shape: &Shape) {
    let mut paint = Paint {
        anti_alias: true,
        ..Paint::default()
    };
    match &shape.ink {
        Ink::Fill(color) => {
            paint.set_color(*color);
            pixmap.fill_path(
                &shape.path,
                &paint,
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
        Ink::Stroke {
            color,
            width,
            cap,
            join,
            dash,
        } => {
            paint.set_color(*color);
            let stroke = Stroke {
                width: *width,
                miter_limit: 4.0,
                line_cap: *cap,
                line_join: *join,
                dash: dash.clone().and_then(|d| StrokeDash::new(d, 0.0)),
            };
            pixmap.stroke_path(&shape.path, &paint, &stroke, Transform::identity(), None);
        }
    }
}
