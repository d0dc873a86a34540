//! The legend: which color is which vector.

use glam::Vec2;
use tiny_skia::Color;

use super::figure::Figure;
use super::geometry::Bounds;
use super::items::Item;
use super::palette::{ink, vector_color};
use super::text::{Anchor, text_metrics};
use crate::model::vectors::VectorKind;
use crate::teach::font::FontStyle;

/// Padding, row height, swatch length of a legend with text `size`.
pub(crate) fn legend_layout(size: f32) -> (f32, f32, f32) {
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
pub(crate) fn legend_letter_width(size: f32) -> f32 {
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
