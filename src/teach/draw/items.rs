//! What a figure is made of: [`Item`]s (lines, arcs, arrows, dots, icons, text) and their [`Label`]s.

use glam::Vec2;
use tiny_skia::{Color, LineCap};

use super::geometry::{Bounds, arc_polyline};
use super::palette::vector_color;
use super::text::{Anchor, text_metrics, text_origin};
use crate::model::vectors::VectorKind;
use crate::teach::font::FontStyle;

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
    pub(crate) fn cap(self) -> LineCap {
        match self {
            Self::Dashed => LineCap::Butt,
            Self::Dotted => LineCap::Round,
        }
    }
}

/// The small pictures drawn at the ends of `l` and `v`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IconKind {
    /// A sun: a yellow disk with eight rays.
    Light,
    /// An eye: an almond outline with iris and pupil.
    Eye,
}

/// A text attached to an arrow, line or arc, placed by [`Figure::place_labels`](super::figure::Figure::place_labels).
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
    /// `min.y + ascent`); `None` until [`Figure::place_labels`](super::figure::Figure::place_labels) runs.
    pub placed: Option<Bounds>,
    /// A region the label must stay inside (within the figure), e.g. its side of a surface;
    /// `None` for the whole figure.
    pub within: Option<Bounds>,
    /// A thin line from the item (its nearest point) to the label's box, set by
    /// [`Figure::place_labels`](super::figure::Figure::place_labels) when the label had to go far from its item (farther than its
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
pub(crate) fn halo_thickness(w: f32) -> f32 {
    (0.6 * w).max(1.0)
}
