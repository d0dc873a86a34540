//! The colors of figures: one per shading vector, the ink and the guides.

use tiny_skia::Color;

use crate::model::vectors::VectorKind;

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
