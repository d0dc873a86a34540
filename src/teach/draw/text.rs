//! Rich text: subscript markup, its metrics and outlines, and where an anchored text stands.

use glam::Vec2;
use tiny_skia::{Path, PathBuilder};

use crate::teach::font::{Font, FontStyle, Metrics};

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

/// One run of text at one size and baseline offset.
pub(crate) struct Run {
    pub(crate) text: String,
    pub(crate) size: f32,
    /// Pen offset from the start of the text.
    pub(crate) dx: f32,
    /// Baseline offset, positive down.
    pub(crate) dy: f32,
}

/// Subscripts are 70% of the size, their baseline 20% of an em lower.
pub(crate) const SUB_SCALE: f32 = 0.7;
pub(crate) const SUB_DROP: f32 = 0.2;

/// Splits text with subscript markup into runs and measures the whole.
pub(crate) fn runs(text: &str, size: f32, style: FontStyle) -> (Vec<Run>, Metrics) {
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
pub(crate) fn text_origin(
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
