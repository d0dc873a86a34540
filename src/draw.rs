//! Figure primitives: one list of items, drawn by tiny-skia into a pixmap **and** written as
//! SVG, from the same paths.
//!
//! A [`Figure`] is a size and a list of [`Item`]s in pixels, y down (the crate's screen
//! convention). Each item is turned into tiny-skia [`Path`]s once per output; the rasterizer
//! fills or strokes them, the SVG writer prints the same paths as `<path d=...>` through
//! [`crate::font::svg_path_data`]. Text is glyph outlines of the embedded font, so neither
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

use std::borrow::Cow;
use std::fmt::Write as _;
use std::str::FromStr;

use glam::Vec2;
use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, Stroke, StrokeDash,
    Transform,
};

use crate::font::{Font, FontStyle, Metrics, svg_path_data, write_number};

// ------------------------------------------------------------------- vector kinds ----

/// The six shading vectors of the crate's conventions (see the crate docs for which way each
/// points).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VectorKind {
    /// `n`, the surface normal.
    N,
    /// `l`, toward the light.
    L,
    /// `v`, toward the viewer.
    V,
    /// `r = 2(n.l)n - l`, the mirror reflection of `l`.
    R,
    /// `h = normalize(l + v)`, the halfway vector.
    H,
    /// `t`, the refracted (transmitted) direction, into the surface.
    T,
}

impl VectorKind {
    /// All six, in the order figures draw and legends list them.
    pub const ALL: [VectorKind; 6] = [Self::N, Self::L, Self::V, Self::R, Self::H, Self::T];

    /// The one-letter name: `"n"`, `"l"`, `"v"`, `"r"`, `"h"`, `"t"`.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::N => "n",
            Self::L => "l",
            Self::V => "v",
            Self::R => "r",
            Self::H => "h",
            Self::T => "t",
        }
    }

    /// What the vector is, as a legend prints it: `"normal"`, `"to light"`, `"to viewer"`,
    /// `"reflection"`, `"halfway"`, `"refraction"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::N => "normal",
            Self::L => "to light",
            Self::V => "to viewer",
            Self::R => "reflection",
            Self::H => "halfway",
            Self::T => "refraction",
        }
    }

    /// Parses a vector's letter or one word for it, ignoring case and surrounding spaces:
    /// `n`/`normal`, `l`/`light`, `v`/`view`/`viewer`/`eye`, `r`/`reflection`/`reflected`,
    /// `h`/`halfway`, `t`/`refraction`/`refracted`/`transmitted`. `None` for anything else.
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "n" | "normal" => Some(Self::N),
            "l" | "light" => Some(Self::L),
            "v" | "view" | "viewer" | "eye" => Some(Self::V),
            "r" | "reflection" | "reflected" => Some(Self::R),
            "h" | "halfway" => Some(Self::H),
            "t" | "refraction" | "refracted" | "transmitted" => Some(Self::T),
            _ => None,
        }
    }

    /// The 8-bit sRGB color of the vector (see [`vector_color`]).
    #[must_use]
    pub fn rgb(self) -> [u8; 3] {
        match self {
            Self::N => [30, 100, 220],
            Self::L => [230, 150, 0],
            Self::V => [16, 150, 60],
            Self::R => [215, 38, 61],
            Self::H => [142, 60, 203],
            Self::T => [0, 150, 170],
        }
    }
}

impl std::fmt::Display for VectorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// A string that names no shading vector.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown vector `{0}`: expected one of n, l, v, r, h, t")]
pub struct ParseVectorKindError(pub String);

impl FromStr for VectorKind {
    type Err = ParseVectorKindError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s).ok_or_else(|| ParseVectorKindError(s.to_string()))
    }
}

/// The color of a shading vector, the same in every figure (and in its label and legend
/// entry):
///
/// | vector | color | sRGB |
/// |---|---|---|
/// | `n` normal | blue | `#1e64dc` |
/// | `l` to light | amber | `#e69600` |
/// | `v` to viewer | green | `#10963c` |
/// | `r` reflection | red | `#d7263d` |
/// | `h` halfway | purple | `#8e3ccb` |
/// | `t` refraction | teal | `#0096aa` |
///
/// Six saturated hues about 60 degrees apart, none close to white or black, so each stays
/// visible on light and dark backgrounds once drawn with a halo; red and green differ in
/// lightness too, for readers who confuse the two hues.
#[must_use]
pub fn vector_color(v: VectorKind) -> Color {
    let [r, g, b] = v.rgb();
    Color::from_rgba8(r, g, b, 255)
}

/// Dark gray for text: `#222222`.
#[must_use]
pub fn ink() -> Color {
    Color::from_rgba8(0x22, 0x22, 0x22, 255)
}

/// Mid gray for construction lines (angle arcs, the critical angle): `#555555`.
#[must_use]
pub fn guide() -> Color {
    Color::from_rgba8(0x55, 0x55, 0x55, 255)
}

/// `c` mixed with white: `amount = 0` is `c`, `1` is white (alpha kept).
#[must_use]
pub fn tint(c: Color, amount: f32) -> Color {
    let a = if amount.is_finite() {
        amount.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mix = |x: f32| x + (1.0 - x) * a;
    Color::from_rgba(mix(c.red()), mix(c.green()), mix(c.blue()), c.alpha()).unwrap_or(c)
}

// ------------------------------------------------------------------------ bounds ----

/// An axis-aligned box in pixels, `min` the top-left corner and `max` the bottom-right.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Top-left corner.
    pub min: Vec2,
    /// Bottom-right corner.
    pub max: Vec2,
}

impl Bounds {
    /// The box spanned by two corners, in either order.
    #[must_use]
    pub fn new(a: Vec2, b: Vec2) -> Self {
        Self {
            min: a.min(b),
            max: a.max(b),
        }
    }

    /// The box of `size` centered at `center`.
    #[must_use]
    pub fn from_center(center: Vec2, size: Vec2) -> Self {
        let half = size.abs() * 0.5;
        Self {
            min: center - half,
            max: center + half,
        }
    }

    /// The smallest box holding every point, `None` for no points or a non-finite one.
    #[must_use]
    pub fn from_points(points: impl IntoIterator<Item = Vec2>) -> Option<Self> {
        let mut it = points.into_iter();
        let first = it.next()?;
        let mut b = Self::new(first, first);
        for p in it {
            b.min = b.min.min(p);
            b.max = b.max.max(p);
        }
        (b.min.is_finite() && b.max.is_finite()).then_some(b)
    }

    /// Width and height.
    #[must_use]
    pub fn size(&self) -> Vec2 {
        self.max - self.min
    }

    /// The center point.
    #[must_use]
    pub fn center(&self) -> Vec2 {
        (self.min + self.max) * 0.5
    }

    /// The box grown by `d` on every side (shrunk for negative `d`, never below zero size).
    #[must_use]
    pub fn expand(&self, d: f32) -> Self {
        let c = self.center();
        let half = (self.size() * 0.5 + Vec2::splat(d)).max(Vec2::ZERO);
        Self {
            min: c - half,
            max: c + half,
        }
    }

    /// The box both share, `None` when they are disjoint (touching edges give a box of zero
    /// width or height).
    #[must_use]
    pub fn intersection(&self, other: &Self) -> Option<Self> {
        let b = Self {
            min: self.min.max(other.min),
            max: self.max.min(other.max),
        };
        b.min.cmple(b.max).all().then_some(b)
    }

    /// The smallest box holding both.
    #[must_use]
    pub fn union(&self, other: &Self) -> Self {
        Self {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Whether the two boxes share interior area (touching edges do not count).
    #[must_use]
    pub fn overlaps(&self, other: &Self) -> bool {
        self.min.x < other.max.x
            && other.min.x < self.max.x
            && self.min.y < other.max.y
            && other.min.y < self.max.y
    }

    /// The area the two boxes share (`0` when they do not overlap).
    #[must_use]
    pub fn overlap_area(&self, other: &Self) -> f32 {
        let size = (self.max.min(other.max) - self.min.max(other.min)).max(Vec2::ZERO);
        size.x * size.y
    }

    /// Whether `other` lies entirely inside this box (edges included).
    #[must_use]
    pub fn contains(&self, other: &Self) -> bool {
        other.min.cmpge(self.min).all() && other.max.cmple(self.max).all()
    }

    /// The point of the box nearest to `p` (`p` itself when inside).
    #[must_use]
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        p.clamp(self.min, self.max.max(self.min))
    }

    /// The distance from `p` to the box (`0` inside).
    #[must_use]
    pub fn distance_to(&self, p: Vec2) -> f32 {
        self.closest_point(p).distance(p)
    }

    /// Whether the point lies inside the box (edges included).
    #[must_use]
    pub fn contains_point(&self, p: Vec2) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Whether the segment from `a` to `b` meets the box (Liang-Barsky clipping).
    #[must_use]
    pub fn intersects_segment(&self, a: Vec2, b: Vec2) -> bool {
        let d = b - a;
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for (p, dp, lo, hi) in [
            (a.x, d.x, self.min.x, self.max.x),
            (a.y, d.y, self.min.y, self.max.y),
        ] {
            if dp.abs() < 1e-9 {
                if p < lo || p > hi {
                    return false;
                }
            } else {
                let (ta, tb) = ((lo - p) / dp, (hi - p) / dp);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
                if t0 > t1 {
                    return false;
                }
            }
        }
        true
    }
}

// ------------------------------------------------------------------------- items ----

/// How a line is stroked besides solid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    /// Dashes `3w` long with `2w` gaps (`w` the line width).
    Dashed,
    /// Round dots every `3w`.
    Dotted,
}

impl Dash {
    /// The dash array (on, off lengths) for a line of width `w`, as tiny-skia and SVG take it.
    #[must_use]
    pub fn array(self, w: f32) -> Vec<f32> {
        let w = w.max(0.5);
        match self {
            Self::Dashed => vec![3.0 * w, 2.0 * w],
            Self::Dotted => vec![0.5 * w, 2.5 * w],
        }
    }

    /// The line cap that goes with the pattern: butt for dashes, round for dots.
    fn cap(self) -> LineCap {
        match self {
            Self::Dashed => LineCap::Butt,
            Self::Dotted => LineCap::Round,
        }
    }
}

/// Where a text's `position` is relative to the text.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Anchor {
    /// On the baseline, at the start of the text (left-aligned).
    #[default]
    BaselineStart,
    /// On the baseline, at the middle of the advance width (centered).
    BaselineMiddle,
    /// On the baseline, at the end of the text (right-aligned).
    BaselineEnd,
    /// At the center of the text's box (advance width by ink ascent + descent).
    Center,
}

/// The small pictures drawn at the ends of `l` and `v`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IconKind {
    /// A sun: a yellow disk with eight rays.
    Light,
    /// An eye: an almond outline with iris and pupil.
    Eye,
}

/// A text attached to an arrow, line or arc, placed by [`Figure::place_labels`].
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// The text, with the subscript markup of [`text_metrics`] (`θ_l`, `η_{air}`).
    pub text: String,
    /// Font size in pixels per em.
    pub size: f32,
    /// Fill color of the glyphs.
    pub color: Color,
    /// Upright or oblique.
    pub style: FontStyle,
    /// Halo color under the glyphs, `None` for none.
    pub halo: Option<Color>,
    /// The label's box once placed (the text is drawn left-aligned in it, baseline at
    /// `min.y + ascent`); `None` until [`Figure::place_labels`] runs.
    pub placed: Option<Bounds>,
    /// A region the label must stay inside (within the figure), e.g. its side of a surface;
    /// `None` for the whole figure.
    pub within: Option<Bounds>,
    /// A thin line from the item (its nearest point) to the label's box, set by
    /// [`Figure::place_labels`] when the label had to go far from its item (farther than its
    /// gap plus 1.5 times its height); `None` otherwise.
    pub leader: Option<[Vec2; 2]>,
}

impl Label {
    /// An upright label with a white halo, not yet placed.
    #[must_use]
    pub fn new(text: impl Into<String>, size: f32, color: Color) -> Self {
        Self {
            text: text.into(),
            size,
            color,
            style: FontStyle::Regular,
            halo: Some(Color::WHITE),
            placed: None,
            within: None,
            leader: None,
        }
    }

    /// The same label kept inside `region`.
    #[must_use]
    pub fn within(mut self, region: Bounds) -> Self {
        self.within = Some(region);
        self
    }

    /// The same label in the oblique face (math letters).
    #[must_use]
    pub fn oblique(mut self) -> Self {
        self.style = FontStyle::Oblique;
        self
    }

    /// Width and height of the label's box.
    #[must_use]
    pub fn box_size(&self) -> Vec2 {
        let m = text_metrics(&self.text, self.size, self.style);
        Vec2::new(m.width, m.ascent + m.descent)
    }
}

/// One thing to draw. Coordinates are pixels, y down; widths are pixels; angles are radians.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// A straight line, solid, dashed or dotted.
    Line {
        /// Start point.
        from: Vec2,
        /// End point (where a label goes).
        to: Vec2,
        /// Stroke color.
        color: Color,
        /// Stroke width.
        width: f32,
        /// `None` for a solid line.
        dash: Option<Dash>,
        /// Halo color, `None` for none.
        halo: Option<Color>,
        /// Label beyond `to`.
        label: Option<Label>,
    },
    /// An arrow from `from` to its tip `to`: a shaft with a butt end and a filled triangular
    /// head `5 w` long and `5 w` wide (`w` the width) with corners rounded by `w / 2`, its
    /// outermost point exactly at `to`. The head shrinks to 60% of the arrow when the arrow
    /// is shorter than the head; an arrow of zero length (or with non-finite ends) draws
    /// nothing.
    Arrow {
        /// Start point (tail).
        from: Vec2,
        /// Tip.
        to: Vec2,
        /// Color of shaft and head.
        color: Color,
        /// Shaft width.
        width: f32,
        /// Halo color, `None` for none.
        halo: Option<Color>,
        /// Which shading vector it shows, if any (written to the SVG as `data-vector`).
        kind: Option<VectorKind>,
        /// Label beyond the tip.
        label: Option<Label>,
    },
    /// A circular arc around `center` from `start_angle` to `end_angle`, swept linearly
    /// between them (so the sign of `end - start` is the direction). Angles are screen angles:
    /// `atan2(y, x)` of the screen offset, `0` pointing right and positive turning
    /// **clockwise** on screen (y is down). Equal angles draw nothing (a zero-size arc);
    /// sweeps are clamped to one full turn.
    Arc {
        /// Center.
        center: Vec2,
        /// Radius.
        radius: f32,
        /// Start angle.
        start_angle: f32,
        /// End angle.
        end_angle: f32,
        /// Stroke color.
        color: Color,
        /// Stroke width.
        width: f32,
        /// Halo color, `None` for none.
        halo: Option<Color>,
        /// Label outside the arc's middle.
        label: Option<Label>,
    },
    /// A line of text at a fixed position, with the subscript markup of [`text_metrics`].
    Text {
        /// The text.
        text: String,
        /// Where the text goes; see [`Anchor`].
        position: Vec2,
        /// Font size in pixels per em.
        size: f32,
        /// Fill color.
        color: Color,
        /// Upright or oblique.
        style: FontStyle,
        /// What `position` is.
        anchor: Anchor,
        /// Halo color, `None` for none.
        halo: Option<Color>,
    },
    /// A filled disk.
    Dot {
        /// Center.
        center: Vec2,
        /// Radius.
        radius: f32,
        /// Fill color.
        color: Color,
        /// Halo color (a ring around the disk), `None` for none.
        halo: Option<Color>,
    },
    /// A closed polygon, filled and/or outlined; two points make a plain segment.
    Polygon {
        /// The corners, in order.
        points: Vec<Vec2>,
        /// Fill color, `None` for no fill.
        fill: Option<Color>,
        /// Outline color and width, `None` for no outline.
        stroke: Option<(Color, f32)>,
    },
    /// A small picture, `size` pixels across, centered at `at`.
    Icon {
        /// Which picture.
        kind: IconKind,
        /// Center.
        at: Vec2,
        /// Diameter.
        size: f32,
        /// Halo color (a backing disk), `None` for none.
        halo: Option<Color>,
    },
}

impl Item {
    /// An arrow in the color of a shading vector with its oblique one-letter label and a
    /// white halo.
    #[must_use]
    pub fn vector_arrow(
        kind: VectorKind,
        from: Vec2,
        to: Vec2,
        width: f32,
        label_size: f32,
    ) -> Self {
        Self::Arrow {
            from,
            to,
            color: vector_color(kind),
            width,
            halo: Some(Color::WHITE),
            kind: Some(kind),
            label: Some(Label::new(kind.label(), label_size, vector_color(kind)).oblique()),
        }
    }

    /// The item's label, if it has one.
    #[must_use]
    pub fn label(&self) -> Option<&Label> {
        match self {
            Self::Line { label, .. } | Self::Arrow { label, .. } | Self::Arc { label, .. } => {
                label.as_ref()
            }
            _ => None,
        }
    }

    /// The item's label, mutable, if it has one.
    pub fn label_mut(&mut self) -> Option<&mut Label> {
        match self {
            Self::Line { label, .. } | Self::Arrow { label, .. } | Self::Arc { label, .. } => {
                label.as_mut()
            }
            _ => None,
        }
    }

    /// The box the item covers, strokes and halos included, its label excluded; `None` for an
    /// item with nothing to draw.
    #[must_use]
    pub fn bounds(&self) -> Option<Bounds> {
        match self {
            Self::Line {
                from,
                to,
                width,
                halo,
                ..
            }
            | Self::Arrow {
                from,
                to,
                width,
                halo,
                ..
            } => {
                let head = if matches!(self, Self::Arrow { .. }) {
                    2.5 * width
                } else {
                    0.0
                };
                let r = (width * 0.5).max(head) + halo.map_or(0.0, |_| halo_thickness(*width));
                Bounds::from_points([*from, *to]).map(|b| b.expand(r))
            }
            Self::Arc {
                center,
                radius,
                start_angle,
                end_angle,
                width,
                halo,
                ..
            } => {
                let pts = arc_polyline(*center, *radius, *start_angle, *end_angle)?;
                let r = width * 0.5 + halo.map_or(0.0, |_| halo_thickness(*width));
                Bounds::from_points(pts).map(|b| b.expand(r))
            }
            Self::Text {
                text,
                position,
                size,
                style,
                anchor,
                ..
            } => {
                let (origin, m) = text_origin(text, *size, *style, *anchor, *position);
                let b = Bounds::new(
                    Vec2::new(origin.x, origin.y - m.ascent),
                    Vec2::new(origin.x + m.width, origin.y + m.descent),
                );
                (b.min.is_finite() && b.max.is_finite() && m.width > 0.0).then_some(b)
            }
            Self::Dot {
                center,
                radius,
                halo,
                ..
            } => {
                let r = radius + halo.map_or(0.0, |_| halo_thickness(*radius));
                Bounds::from_points([*center]).map(|b| b.expand(r))
            }
            Self::Polygon { points, stroke, .. } => {
                let r = stroke.map_or(0.0, |(_, w)| w * 0.5);
                Bounds::from_points(points.iter().copied()).map(|b| b.expand(r))
            }
            Self::Icon { at, size, .. } => {
                Bounds::from_points([*at]).map(|b| b.expand(size * 0.55))
            }
        }
    }
}

/// The halo's extra width on each side of a stroke `w` wide: `max(0.6 w, 1)` pixels.
fn halo_thickness(w: f32) -> f32 {
    (0.6 * w).max(1.0)
}

// ------------------------------------------------------------------- rich text ----

/// One run of text at one size and baseline offset.
struct Run {
    text: String,
    size: f32,
    /// Pen offset from the start of the text.
    dx: f32,
    /// Baseline offset, positive down.
    dy: f32,
}

/// Subscripts are 70% of the size, their baseline 20% of an em lower.
const SUB_SCALE: f32 = 0.7;
const SUB_DROP: f32 = 0.2;

/// Splits text with subscript markup into runs and measures the whole.
fn runs(text: &str, size: f32, style: FontStyle) -> (Vec<Run>, Metrics) {
    let font = Font::embedded_style(style);
    // (text, is_subscript) pieces.
    let mut pieces: Vec<(String, bool)> = vec![(String::new(), false)];
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '_' && chars.peek().is_some() {
            let mut sub = String::new();
            if chars.peek() == Some(&'{') {
                chars.next();
                for c in chars.by_ref() {
                    if c == '}' {
                        break;
                    }
                    sub.push(c);
                }
            } else if let Some(c) = chars.next() {
                sub.push(c);
            }
            pieces.push((sub, true));
            pieces.push((String::new(), false));
        } else if let Some(last) = pieces.last_mut() {
            last.0.push(c);
        }
    }
    let mut out = Vec::new();
    let mut total = Metrics::default();
    let mut pen = 0.0;
    for (text, sub) in pieces.into_iter().filter(|(t, _)| !t.is_empty()) {
        let (run_size, dy) = if sub {
            (size * SUB_SCALE, size * SUB_DROP)
        } else {
            (size, 0.0)
        };
        let m = font.metrics(&text, run_size);
        total.ascent = total.ascent.max(m.ascent - dy);
        total.descent = total.descent.max(m.descent + dy);
        out.push(Run {
            text,
            size: run_size,
            dx: pen,
            dy,
        });
        pen += m.width;
    }
    total.width = pen;
    (out, total)
}

/// The metrics of a text with subscript markup: `_x` sets the one character `x` as a
/// subscript, `_{xyz}` the group `xyz` (an unclosed group runs to the end), and a `_` at the
/// very end is printed. Subscripts are 70% of `size`, their baseline lowered by 0.2 em.
/// Ascent and descent are of the ink (see [`Metrics`]).
#[must_use]
pub fn text_metrics(text: &str, size: f32, style: FontStyle) -> Metrics {
    runs(text, size, style).1
}

/// The glyph outlines of a text with subscript markup (see [`text_metrics`]), the pen
/// starting at `(x, y_baseline)`; `None` when there is nothing to draw.
#[must_use]
pub fn rich_text_path(
    text: &str,
    size: f32,
    style: FontStyle,
    x: f32,
    y_baseline: f32,
) -> Option<Path> {
    let font = Font::embedded_style(style);
    let (runs, _) = runs(text, size, style);
    let mut builder = PathBuilder::new();
    for run in runs {
        if let Some(p) = font.text_path(&run.text, run.size, x + run.dx, y_baseline + run.dy) {
            builder.push_path(&p);
        }
    }
    builder.finish()
}

/// Pen start (on the baseline) and metrics of a text anchored at `position`.
fn text_origin(
    text: &str,
    size: f32,
    style: FontStyle,
    anchor: Anchor,
    position: Vec2,
) -> (Vec2, Metrics) {
    let m = text_metrics(text, size, style);
    let origin = match anchor {
        Anchor::BaselineStart => position,
        Anchor::BaselineMiddle => position - Vec2::new(m.width * 0.5, 0.0),
        Anchor::BaselineEnd => position - Vec2::new(m.width, 0.0),
        Anchor::Center => position + Vec2::new(-m.width * 0.5, (m.ascent - m.descent) * 0.5),
    };
    (origin, m)
}

// ---------------------------------------------------------------- label placement ----

/// A place a label may go: beside `anchor`, toward `direction`, at an extra `cost`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelSpot {
    /// The point the label belongs to (an arrow's tip, a point on an arc).
    pub anchor: Vec2,
    /// The preferred direction from the anchor to the label (normalized here; zero means up).
    pub direction: Vec2,
    /// Extra cost of this spot, in pushes (see [`place_labels`]); `0` for the first choice.
    pub cost: f32,
}

/// A label to place: its box size and where it may go.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelRequest {
    /// Where the label may go, the first spot the label's own anchor (an empty list means
    /// the middle of the area, upward).
    pub spots: Vec<LabelSpot>,
    /// The label box's width and height.
    pub size: Vec2,
    /// Distance kept between the anchor and the box, and half the distance kept between
    /// boxes and from obstacles.
    pub gap: f32,
    /// A region the box must stay inside besides the placement area, `None` for the area
    /// alone.
    pub within: Option<Bounds>,
}

impl LabelRequest {
    /// A request with one spot.
    #[must_use]
    pub fn new(anchor: Vec2, direction: Vec2, size: Vec2, gap: f32) -> Self {
        Self {
            spots: vec![LabelSpot {
                anchor,
                direction,
                cost: 0.0,
            }],
            size,
            gap,
            within: None,
        }
    }
}

/// A stroke labels keep clear of: the segment from `a` to `b`, `radius` thick on each side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// One end.
    pub a: Vec2,
    /// The other end.
    pub b: Vec2,
    /// Half the stroke's thickness, halo included.
    pub radius: f32,
}

/// What labels must not cover besides each other.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Obstacles {
    /// Boxes (text, icons, legends).
    pub boxes: Vec<Bounds>,
    /// Strokes (arrows, lines, arcs).
    pub segments: Vec<Segment>,
}

/// Rotations tried around the anchor, degrees, in order of preference.
const ROTATIONS_DEG: [f32; 20] = [
    0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 60.0, -60.0, 75.0, -75.0, 90.0, -90.0, 110.0,
    -110.0, 130.0, -130.0, 155.0, -155.0, 180.0,
];
/// How many times a label may be pushed outward (each push a third of its height).
const RINGS: usize = 64;

/// Places labels, in order, so that no two boxes overlap.
///
/// Each label first tries the box just beyond its anchor along its direction: the box whose
/// nearest point along that direction is `gap` from the anchor. If that box overlaps an
/// already placed label (kept `gap` apart), an obstacle box or stroke (kept `gap / 2` away),
/// or is not entirely inside `area` (and the request's `within`), it tries boxes rotated around the anchor (up to 180
/// degrees either way) and pushed outward (in steps of a third of its height, up to 64 steps),
/// the candidates ordered by cost `pushes + |rotation| / 15 degrees + spot cost` (for
/// requests with several [`LabelSpot`]s), and takes the first that fits.
///
/// When nothing fits, the obstacles are ignored (labels still never overlap each other and
/// stay in `area`); when even that fails (more labels than room), the candidate with the least
/// overlap is taken. So the boxes are disjoint whenever the area has room for them.
#[must_use]
pub fn place_labels(requests: &[LabelRequest], obstacles: &Obstacles, area: Bounds) -> Vec<Bounds> {
    let mut placed: Vec<Bounds> = Vec::with_capacity(requests.len());
    for req in requests {
        let size = req.size.max(Vec2::ZERO);
        let size = if size.is_finite() { size } else { Vec2::ZERO };
        let gap = if req.gap.is_finite() {
            req.gap.max(0.0)
        } else {
            0.0
        };
        let area = match req.within {
            Some(w) => area.intersection(&w).unwrap_or(area),
            None => area,
        };
        let step = (size.y / 3.0).max(1.0);
        let mut options: Vec<(Vec2, Vec2, f32)> = req
            .spots
            .iter()
            .map(|spot| {
                let anchor = if spot.anchor.is_finite() {
                    spot.anchor
                } else {
                    area.center()
                };
                let cost = if spot.cost.is_finite() {
                    spot.cost.max(0.0)
                } else {
                    0.0
                };
                let dir = spot.direction.try_normalize().unwrap_or(Vec2::NEG_Y);
                (anchor, dir, cost)
            })
            .collect();
        if options.is_empty() {
            options.push((area.center(), Vec2::NEG_Y, 0.0));
        }
        // A stroke that ends at the anchor (the label's own arrow) is kept clear of only up
        // to `radius + gap` from the anchor: the label box is `gap` from the anchor anyway.
        let segments: Vec<Vec<Segment>> = options
            .iter()
            .map(|(anchor, _, _)| {
                obstacles
                    .segments
                    .iter()
                    .filter_map(|s| trim_at(*s, *anchor, s.radius + gap))
                    .collect()
            })
            .collect();
        let mut candidates: Vec<(f32, Bounds, usize)> =
            Vec::with_capacity(options.len() * RINGS * ROTATIONS_DEG.len());
        for (k, (anchor, dir, spot_cost)) in options.iter().enumerate() {
            for ring in 0..RINGS {
                for rot in ROTATIONS_DEG {
                    let u = Vec2::from_angle(rot.to_radians()).rotate(*dir);
                    let extent = u.x.abs() * size.x * 0.5 + u.y.abs() * size.y * 0.5;
                    let center = *anchor + u * (gap + ring as f32 * step + extent);
                    let cost = ring as f32 + rot.abs() / 15.0 + spot_cost;
                    candidates.push((cost, Bounds::from_center(center, size), k));
                }
            }
        }
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        let clear_of_labels =
            |b: &Bounds| area.contains(b) && !placed.iter().any(|p| b.expand(gap).overlaps(p));
        let clear_of_obstacles = |b: &Bounds, k: usize| {
            let padded = b.expand(gap * 0.5);
            !obstacles.boxes.iter().any(|o| padded.overlaps(o))
                && !segments[k]
                    .iter()
                    .any(|s| padded.expand(s.radius).intersects_segment(s.a, s.b))
        };
        let chosen = candidates
            .iter()
            .find(|(_, b, k)| clear_of_labels(b) && clear_of_obstacles(b, *k))
            .or_else(|| candidates.iter().find(|(_, b, _)| clear_of_labels(b)))
            .map(|(_, b, _)| *b)
            .unwrap_or_else(|| {
                let overlap = |b: &Bounds| -> f32 {
                    placed.iter().map(|p| b.overlap_area(p)).sum::<f32>()
                        + (b.size().x * b.size().y - area.overlap_area(b))
                };
                candidates
                    .iter()
                    .map(|(_, b, _)| *b)
                    .min_by(|a, b| overlap(a).total_cmp(&overlap(b)))
                    .unwrap_or_else(|| Bounds::from_center(options[0].0, size))
            });
        placed.push(chosen);
    }
    placed
}

/// Where an arc's label may go: outside the middle of the arc; outside points at 30%, 70%,
/// 15% and 85% of the sweep (spot cost 1.5 and 3); beside either end, outside the wedge
/// (cost 4).
fn arc_spots(center: Vec2, radius: f32, start: f32, end: f32) -> Vec<LabelSpot> {
    let radial = |f: f32, cost: f32| {
        let u = Vec2::from_angle(start + (end - start) * f);
        LabelSpot {
            anchor: center + u * radius,
            direction: u,
            cost,
        }
    };
    let sweep = if end >= start { 1.0 } else { -1.0 };
    let beside = |a: f32, away: f32| {
        let u = Vec2::from_angle(a);
        LabelSpot {
            anchor: center + u * radius,
            direction: u + u.perp() * (away * sweep),
            cost: 4.0,
        }
    };
    vec![
        radial(0.5, 0.0),
        radial(0.3, 1.5),
        radial(0.7, 1.5),
        radial(0.15, 3.0),
        radial(0.85, 3.0),
        beside(end, 1.0),
        beside(start, -1.0),
    ]
}

/// The segment with the end that touches `anchor` (within 0.01 px) shortened by `by`; `None`
/// when nothing is left.
fn trim_at(s: Segment, anchor: Vec2, by: f32) -> Option<Segment> {
    let touches = |p: Vec2| p.distance(anchor) < 0.01;
    let (a, b) = match (touches(s.a), touches(s.b)) {
        (false, false) => return Some(s),
        (true, true) => return None,
        (true, false) => (s.b, s.a),
        (false, true) => (s.a, s.b),
    };
    // Now `b` touches the anchor.
    let len = a.distance(b);
    (len > by).then(|| Segment {
        a,
        b: b + (a - b) * (by / len),
        radius: s.radius,
    })
}

// ------------------------------------------------------------------------ figure ----

/// Why a figure could not become a pixmap.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DrawError {
    /// tiny-skia cannot make a pixmap of this size: a side is zero, or the width exceeds
    /// `i32::MAX / 4`.
    #[error(
        "figure size {width}x{height} cannot be drawn: both sides must be at least 1 and the \
         width at most {}",
        i32::MAX / 4
    )]
    Size {
        /// Figure width.
        width: u32,
        /// Figure height.
        height: u32,
    },
}

/// A figure: a size in pixels and the items to draw, in order (see the module docs for the
/// four drawing passes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Figure {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// What to draw.
    pub items: Vec<Item>,
    /// Extra boxes labels must stay out of (legends, crowded regions).
    pub keep_out: Vec<Bounds>,
}

impl Figure {
    /// An empty figure.
    #[must_use]
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            items: Vec::new(),
            keep_out: Vec::new(),
        }
    }

    /// Appends an item.
    pub fn push(&mut self, item: Item) {
        self.items.push(item);
    }

    /// The figure's area, `(0, 0)` to `(width, height)`.
    #[must_use]
    pub fn area(&self) -> Bounds {
        Bounds::new(Vec2::ZERO, Vec2::new(self.width as f32, self.height as f32))
    }

    /// The strokes and boxes labels keep clear of: every line, arrow and arc (as segments,
    /// halos included), the boxes of text, dots and icons, and [`Figure::keep_out`].
    #[must_use]
    pub fn obstacles(&self) -> Obstacles {
        let mut o = Obstacles {
            boxes: self.keep_out.clone(),
            segments: Vec::new(),
        };
        for item in &self.items {
            match item {
                Item::Line {
                    from,
                    to,
                    width,
                    halo,
                    ..
                }
                | Item::Arrow {
                    from,
                    to,
                    width,
                    halo,
                    ..
                } => {
                    let head = if matches!(item, Item::Arrow { .. }) {
                        2.5 * width
                    } else {
                        0.0
                    };
                    let radius =
                        (width * 0.5).max(head) + halo.map_or(0.0, |_| halo_thickness(*width));
                    o.segments.push(Segment {
                        a: *from,
                        b: *to,
                        radius,
                    });
                }
                Item::Arc {
                    center,
                    radius,
                    start_angle,
                    end_angle,
                    width,
                    halo,
                    ..
                } => {
                    let r = width * 0.5 + halo.map_or(0.0, |_| halo_thickness(*width));
                    if let Some(pts) = arc_polyline(*center, *radius, *start_angle, *end_angle) {
                        for w in pts.windows(2) {
                            o.segments.push(Segment {
                                a: w[0],
                                b: w[1],
                                radius: r,
                            });
                        }
                    }
                }
                Item::Text { .. } | Item::Dot { .. } | Item::Icon { .. } => {
                    o.boxes.extend(item.bounds());
                }
                Item::Polygon { .. } => {}
            }
        }
        o
    }

    /// The placement request of each label, with the index of its item.
    fn label_requests(&self) -> Vec<(usize, LabelRequest)> {
        let mut out = Vec::new();
        for (i, item) in self.items.iter().enumerate() {
            let Some(label) = item.label() else { continue };
            let spots = match item {
                Item::Line { from, to, .. } | Item::Arrow { from, to, .. } => vec![LabelSpot {
                    anchor: *to,
                    direction: *to - *from,
                    cost: 0.0,
                }],
                Item::Arc {
                    center,
                    radius,
                    start_angle,
                    end_angle,
                    ..
                } => arc_spots(*center, *radius, *start_angle, *end_angle),
                _ => continue,
            };
            out.push((
                i,
                LabelRequest {
                    spots,
                    size: label.box_size(),
                    gap: 0.3 * label.size,
                    within: label.within,
                },
            ));
        }
        out
    }

    /// Places every label (placed or not) with [`place_labels`], in item order, inside the
    /// figure less a 1-pixel margin, clear of [`Figure::obstacles`].
    pub fn place_labels(&mut self) {
        let requests = self.label_requests();
        let only: Vec<LabelRequest> = requests.iter().map(|(_, r)| r.clone()).collect();
        let boxes = place_labels(&only, &self.obstacles(), self.area().expand(-1.0));
        for ((i, req), b) in requests.iter().zip(boxes) {
            // The point of the item nearest the box: an arrow's or line's end, or the
            // nearest point of an arc.
            let anchor = req.spots.first().map_or(b.center(), |s| s.anchor);
            let nearest = match &self.items[*i] {
                Item::Arc {
                    center,
                    radius,
                    start_angle,
                    end_angle,
                    ..
                } => arc_polyline(*center, *radius, *start_angle, *end_angle)
                    .unwrap_or_default()
                    .into_iter()
                    .min_by(|p, q| b.distance_to(*p).total_cmp(&b.distance_to(*q)))
                    .unwrap_or(anchor),
                _ => anchor,
            };
            let far = b.distance_to(nearest) > req.gap + 1.5 * req.size.y;
            if let Some(label) = self.items[*i].label_mut() {
                label.placed = Some(b);
                label.leader = far.then(|| {
                    let end = b.expand(0.5 * req.gap).closest_point(nearest);
                    [nearest, end]
                });
            }
        }
    }

    /// This figure with every label placed: itself when they all are, else a copy after
    /// [`Figure::place_labels`].
    fn with_labels_placed(&self) -> Cow<'_, Figure> {
        if self
            .items
            .iter()
            .filter_map(Item::label)
            .all(|l| l.placed.is_some())
        {
            Cow::Borrowed(self)
        } else {
            let mut f = self.clone();
            f.place_labels();
            Cow::Owned(f)
        }
    }

    /// Every label with its box, in item order (placing them first if any is not placed).
    #[must_use]
    pub fn labels(&self) -> Vec<(Label, Bounds)> {
        let f = self.with_labels_placed();
        f.items
            .iter()
            .filter_map(Item::label)
            .filter_map(|l| l.placed.map(|b| (l.clone(), b)))
            .collect()
    }

    /// The shapes of every item, in item order.
    fn shapes(&self) -> Vec<Vec<Shape>> {
        let f = self.with_labels_placed();
        f.items.iter().map(item_shapes).collect()
    }

    /// Draws the figure over what is already in `pixmap` (a blank canvas or a rendered image),
    /// in the four passes of the module docs. Parts outside the pixmap are clipped.
    pub fn render(&self, pixmap: &mut Pixmap) {
        let shapes = self.shapes();
        for pass in PASSES {
            for shape in shapes.iter().flatten().filter(|s| s.pass == pass) {
                paint_shape(pixmap, shape);
            }
        }
    }

    /// A new pixmap of the figure's size filled with `background`, with the figure drawn on
    /// it.
    ///
    /// # Errors
    ///
    /// [`DrawError::Size`] when tiny-skia cannot make a pixmap of this size (a zero side, or
    /// a width over `i32::MAX / 4`).
    pub fn to_png_pixmap(&self, background: Color) -> Result<Pixmap, DrawError> {
        let mut pixmap = Pixmap::new(self.width, self.height).ok_or(DrawError::Size {
            width: self.width,
            height: self.height,
        })?;
        pixmap.fill(background);
        self.render(&mut pixmap);
        Ok(pixmap)
    }

    /// The figure as a standalone SVG document with a transparent background; see
    /// [`Figure::to_svg_with_background`].
    #[must_use]
    pub fn to_svg(&self) -> String {
        self.to_svg_with_background(None)
    }

    /// The figure as a standalone SVG document: the same paths as [`Figure::render`] draws,
    /// text as glyph outlines (no font needed), optionally over a background rectangle.
    ///
    /// Structure: one `<g class="back|halo|body|text">` per pass; inside, one group per item
    /// with shapes in that pass: `class="arrow"` (with `data-vector="n"` etc. for a vector),
    /// `"line"`, `"arc"`, `"dot"`, `"icon"`, `"polygon"`, `"halo"` (the halo pass), `"text"`,
    /// and `"label"` for a label (with a `<title>` holding its text).
    #[must_use]
    pub fn to_svg_with_background(&self, background: Option<Color>) -> String {
        let f = self.with_labels_placed();
        let shapes: Vec<Vec<Shape>> = f.items.iter().map(item_shapes).collect();
        let mut svg = String::new();
        let (w, h) = (self.width, self.height);
        let _ = writeln!(
            svg,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#
        );
        if let Some(bg) = background {
            let _ = writeln!(svg, r#"<rect width="{w}" height="{h}"{}/>"#, fill_attrs(bg));
        }
        for pass in PASSES {
            let _ = writeln!(svg, r#"<g class="{}">"#, pass.name());
            for (item, item_shapes) in f.items.iter().zip(&shapes) {
                for part in [false, true] {
                    let group: Vec<&Shape> = item_shapes
                        .iter()
                        .filter(|s| s.pass == pass && s.label == part)
                        .collect();
                    if group.is_empty() {
                        continue;
                    }
                    svg.push_str(&group_open(item, pass, part));
                    for s in group {
                        write_shape(&mut svg, s);
                    }
                    svg.push_str("</g>\n");
                }
            }
            svg.push_str("</g>\n");
        }
        svg.push_str("</svg>\n");
        svg
    }
}

// ---------------------------------------------------------------------- legend ----

/// Padding, row height, swatch length of a legend with text `size`.
fn legend_layout(size: f32) -> (f32, f32, f32) {
    (0.6 * size, 1.45 * size, 1.6 * size)
}

/// The width and height of the box [`legend`] draws for these vectors at text `size`
/// (zero for no vectors).
#[must_use]
pub fn legend_size(kinds: &[VectorKind], size: f32) -> Vec2 {
    if kinds.is_empty() {
        return Vec2::ZERO;
    }
    let (pad, row, swatch) = legend_layout(size);
    let letter = legend_letter_width(size);
    let names = kinds
        .iter()
        .map(|k| text_metrics(k.name(), size, FontStyle::Regular).width)
        .fold(0.0, f32::max);
    Vec2::new(
        pad + swatch + 0.5 * size + letter + names + pad,
        2.0 * pad + row * kinds.len() as f32 - (row - size),
    )
}

/// The width of the letter column: the widest vector letter plus a space.
fn legend_letter_width(size: f32) -> f32 {
    VectorKind::ALL
        .iter()
        .map(|k| text_metrics(k.label(), size, FontStyle::Oblique).width)
        .fold(0.0, f32::max)
        + 0.45 * size
}

/// Adds a legend with its top-left corner at `top_left`: a white, gray-framed box with one
/// row per vector (a short stroke in its color, its oblique letter in its color, its name in
/// [`ink`]), e.g. "n normal", "l to light". Text is `size` pixels. The box is added to
/// [`Figure::keep_out`] so labels stay off it; it is returned. No vectors: nothing is added
/// and the box is empty.
pub fn legend(figure: &mut Figure, kinds: &[VectorKind], top_left: Vec2, size: f32) -> Bounds {
    let dims = legend_size(kinds, size);
    let b = Bounds::new(top_left, top_left + dims);
    if kinds.is_empty() {
        return b;
    }
    let (pad, row, swatch) = legend_layout(size);
    figure.push(Item::Polygon {
        points: vec![
            b.min,
            Vec2::new(b.max.x, b.min.y),
            b.max,
            Vec2::new(b.min.x, b.max.y),
        ],
        fill: Color::from_rgba(1.0, 1.0, 1.0, 0.92),
        stroke: Some((
            Color::from_rgba8(0xb0, 0xb0, 0xb0, 255),
            (0.07 * size).max(1.0),
        )),
    });
    let letter = legend_letter_width(size);
    for (i, &kind) in kinds.iter().enumerate() {
        // Row i's text sits on a baseline so that its capitals are centered in the row.
        let baseline = top_left.y + pad + row * i as f32 + 0.8 * size;
        let middle = baseline - 0.36 * size;
        let x0 = top_left.x + pad;
        figure.push(Item::Line {
            from: Vec2::new(x0, middle),
            to: Vec2::new(x0 + swatch, middle),
            color: vector_color(kind),
            width: (0.22 * size).max(1.0),
            dash: None,
            halo: None,
            label: None,
        });
        let x_letter = x0 + swatch + 0.5 * size;
        figure.push(Item::Text {
            text: kind.label().to_string(),
            position: Vec2::new(x_letter, baseline),
            size,
            color: vector_color(kind),
            style: FontStyle::Oblique,
            anchor: Anchor::BaselineStart,
            halo: None,
        });
        figure.push(Item::Text {
            text: kind.name().to_string(),
            position: Vec2::new(x_letter + letter, baseline),
            size,
            color: ink(),
            style: FontStyle::Regular,
            anchor: Anchor::BaselineStart,
            halo: None,
        });
    }
    figure.keep_out.push(b);
    b
}

// ------------------------------------------------------------------------ shapes ----

/// The drawing passes, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Pass {
    Back,
    Halo,
    Body,
    Text,
}

const PASSES: [Pass; 4] = [Pass::Back, Pass::Halo, Pass::Body, Pass::Text];

impl Pass {
    fn name(self) -> &'static str {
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
enum Ink {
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
struct Shape {
    pass: Pass,
    path: Path,
    ink: Ink,
    label: bool,
}

/// A valid positive finite width, else `None`.
fn width_ok(w: f32) -> Option<f32> {
    (w.is_finite() && w > 0.0).then_some(w)
}

fn stroke_ink(color: Color, width: f32, cap: LineCap) -> Ink {
    Ink::Stroke {
        color,
        width,
        cap,
        join: LineJoin::Round,
        dash: None,
    }
}

fn line_path(a: Vec2, b: Vec2) -> Option<Path> {
    let mut pb = PathBuilder::new();
    pb.move_to(a.x, a.y);
    pb.line_to(b.x, b.y);
    pb.finish()
}

fn polygon_path(points: &[Vec2]) -> Option<Path> {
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

fn circle_path(c: Vec2, r: f32) -> Option<Path> {
    PathBuilder::from_circle(c.x, c.y, width_ok(r)?)
}

/// The sweep of an arc, clamped to one turn; `None` when not finite.
fn arc_sweep(start: f32, end: f32) -> Option<f32> {
    let sweep = end - start;
    sweep
        .is_finite()
        .then(|| sweep.clamp(-std::f32::consts::TAU, std::f32::consts::TAU))
}

/// Points along an arc every 10 degrees at most (the end points included); a zero sweep is
/// the one point at the start angle.
fn arc_polyline(center: Vec2, radius: f32, start: f32, end: f32) -> Option<Vec<Vec2>> {
    let sweep = arc_sweep(start, end)?;
    if !(center.is_finite() && radius.is_finite() && start.is_finite()) {
        return None;
    }
    let n = (sweep.abs() / 10f32.to_radians()).ceil().max(1.0) as usize;
    Some(
        (0..=n)
            .map(|i| center + Vec2::from_angle(start + sweep * i as f32 / n as f32) * radius)
            .collect(),
    )
}

/// An arc as cubic Bezier segments of at most 90 degrees (`k = 4/3 tan(step/4)`); `None` for a
/// zero sweep or radius.
fn arc_path(center: Vec2, radius: f32, start: f32, end: f32) -> Option<Path> {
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
struct Head {
    /// Where the shaft may end: a little inside the head, so that no seam shows.
    shaft_end: Vec2,
    /// The inner triangle, tip first.
    triangle: [Vec2; 3],
    /// The corner radius (half the outline stroke).
    rho: f32,
}

/// The head of an arrow `width` wide from `from` to `to`: `5 width` long and `5 width` wide
/// overall (shrunk to 60% of a short arrow), corners rounded by half the shaft width. A
/// rounded tip is also what keeps pixels of the pure color within about 1.5 px of `to` (a
/// sharp tip thins out to partial coverage 2 to 3 px before its point). `None` when
/// degenerate.
fn arrow_head(from: Vec2, to: Vec2, width: f32) -> Option<Head> {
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
fn item_shapes(item: &Item) -> Vec<Shape> {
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
fn text_shapes(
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
fn icon_shapes(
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

fn paint_shape(pixmap: &mut Pixmap, shape: &Shape) {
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

// --------------------------------------------------------------------------- svg ----

/// `#rrggbb` of a color.
fn hex(c: Color) -> String {
    let u = c.to_color_u8();
    format!("#{:02x}{:02x}{:02x}", u.red(), u.green(), u.blue())
}

fn fill_attrs(c: Color) -> String {
    let mut s = format!(r#" fill="{}""#, hex(c));
    if c.alpha() < 1.0 {
        s.push_str(r#" fill-opacity=""#);
        write_number(&mut s, c.alpha());
        s.push('"');
    }
    s
}

fn write_shape(svg: &mut String, shape: &Shape) {
    let _ = write!(svg, r#"<path d="{}""#, svg_path_data(&shape.path));
    match &shape.ink {
        Ink::Fill(c) => svg.push_str(&fill_attrs(*c)),
        Ink::Stroke {
            color,
            width,
            cap,
            join,
            dash,
        } => {
            let _ = write!(svg, r#" fill="none" stroke="{}""#, hex(*color));
            if color.alpha() < 1.0 {
                svg.push_str(r#" stroke-opacity=""#);
                write_number(svg, color.alpha());
                svg.push('"');
            }
            svg.push_str(r#" stroke-width=""#);
            write_number(svg, *width);
            svg.push('"');
            let cap = match cap {
                LineCap::Butt => "butt",
                LineCap::Round => "round",
                LineCap::Square => "square",
            };
            let join = match join {
                LineJoin::Round => "round",
                LineJoin::Bevel => "bevel",
                LineJoin::Miter | LineJoin::MiterClip => "miter",
            };
            let _ = write!(svg, r#" stroke-linecap="{cap}" stroke-linejoin="{join}""#);
            if let Some(d) = dash {
                svg.push_str(r#" stroke-dasharray=""#);
                for (i, v) in d.iter().enumerate() {
                    if i > 0 {
                        svg.push(' ');
                    }
                    write_number(svg, *v);
                }
                svg.push('"');
            }
        }
    }
    svg.push_str("/>\n");
}

/// Escapes text for XML content and attribute values.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c if c.is_control() => {}
            c => out.push(c),
        }
    }
    out
}

/// The opening tag of an item's group in a pass (`label` for the shapes of its label).
fn group_open(item: &Item, pass: Pass, label: bool) -> String {
    if label {
        let text = item.label().map_or("", |l| l.text.as_str());
        return format!("<g class=\"label\"><title>{}</title>\n", xml_escape(text));
    }
    let class = match (pass, item) {
        (Pass::Halo, _) => "halo",
        (_, Item::Line { .. }) => "line",
        (_, Item::Arrow { .. }) => "arrow",
        (_, Item::Arc { .. }) => "arc",
        (_, Item::Text { .. }) => "text",
        (_, Item::Dot { .. }) => "dot",
        (_, Item::Polygon { .. }) => "polygon",
        (_, Item::Icon { .. }) => "icon",
    };
    match item {
        Item::Arrow {
            kind: Some(kind), ..
        } => format!("<g class=\"{class}\" data-vector=\"{kind}\">\n"),
        Item::Text { text, .. } if pass == Pass::Text => {
            format!("<g class=\"{class}\"><title>{}</title>\n", xml_escape(text))
        }
        _ => format!("<g class=\"{class}\">\n"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
