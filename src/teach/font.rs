//! An embedded font whose glyph outlines become vector paths, so that figures need no font on
//! the machine that draws or views them.
//!
//! The fonts are DejaVu Sans and DejaVu Sans Oblique 2.37 (`assets/fonts/`, under the
//! Bitstream Vera / Arev license in `assets/fonts/LICENSE`), compiled into the binary with
//! `include_bytes!` and parsed once, on first use. They cover Latin, Greek (θ, α, η) and the
//! mathematical signs the diagrams print (·, ×, −, °).
//!
//! Text is laid out on one line: each character's glyph is placed at the pen position, the pen
//! advances by the glyph's advance width plus the pair kerning of the font's `kern` table.
//! There is no shaping (no ligatures, no right-to-left), which Latin and Greek labels do not
//! need. Subscripts are the caller's business: a second, smaller run with a lower baseline.
//!
//! Coordinates: font units have y **up** from the baseline; the paths returned here are in
//! pixels with y **down** (the crate's screen convention), so a glyph point `(gx, gy)` in font
//! units lands at `(x + gx * s, y_baseline - gy * s)` with `s = size_px / units_per_em`.
//! [`Font::text_path`] (for tiny-skia) and [`Font::text_svg_path`] (for SVG) go through that one
//! transformation and the same path, so PNG and SVG show identical geometry.

use std::fmt::Write as _;
use std::sync::OnceLock;

use tiny_skia::{Path, PathBuilder, PathSegment};
use ttf_parser::{Face, GlyphId, OutlineBuilder};

/// DejaVu Sans 2.37, the upright face.
const REGULAR_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// DejaVu Sans Oblique 2.37, for italic math letters.
const OBLIQUE_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Oblique.ttf");

/// Which of the two embedded faces to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FontStyle {
    /// DejaVu Sans: numbers, words, equations.
    #[default]
    Regular,
    /// DejaVu Sans Oblique: the italic letters of math variables (`n`, `l`, `θ`).
    Oblique,
}

/// Why font data could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FontError {
    /// ttf-parser rejected the data.
    #[error("cannot parse font: {0}")]
    Parse(ttf_parser::FaceParsingError),
    /// The font declares a zero em size, so no glyph can be scaled.
    #[error("font has units_per_em = 0")]
    ZeroEm,
}

/// A parsed TrueType/OpenType face plus the numbers layout needs.
///
/// # Guarantees
///
/// `units_per_em > 0`, so every scale factor `size_px / units_per_em` is finite for a finite
/// size.
pub struct Font {
    face: Face<'static>,
    units_per_em: f32,
}

impl std::fmt::Debug for Font {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Font")
            .field("units_per_em", &self.units_per_em)
            .field("glyphs", &self.face.number_of_glyphs())
            .finish_non_exhaustive()
    }
}

/// The advance, ascent and descent of a run of text, in pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Metrics {
    /// The advance width: from the pen start to the pen end, kerning included. The ink may be
    /// slightly narrower (side bearings) or wider (an oblique overhang).
    pub width: f32,
    /// The highest ink above the baseline (`>= 0`): the largest glyph `y_max` of the run.
    pub ascent: f32,
    /// The lowest ink below the baseline as a positive distance (`>= 0`): minus the smallest
    /// glyph `y_min`.
    pub descent: f32,
}

impl Font {
    /// Parses a font (face 0 of the data).
    ///
    /// # Errors
    ///
    /// [`FontError::Parse`] when ttf-parser rejects the data, [`FontError::ZeroEm`] when the
    /// font's em size is zero.
    pub fn parse(data: &'static [u8]) -> Result<Self, FontError> {
        let face = Face::parse(data, 0).map_err(FontError::Parse)?;
        let units_per_em = f32::from(face.units_per_em());
        if units_per_em <= 0.0 {
            return Err(FontError::ZeroEm);
        }
        Ok(Self { face, units_per_em })
    }

    /// The embedded DejaVu Sans, parsed on first use and shared afterwards.
    ///
    /// The embedded file is checked by this module's tests; should it ever fail to parse, the
    /// result is a panic on first use with the parser's message (the only panic in this
    /// module, and one no input can reach).
    #[must_use]
    pub fn embedded() -> &'static Font {
        static FONT: OnceLock<Font> = OnceLock::new();
        FONT.get_or_init(|| Font::parse(REGULAR_TTF).expect("embedded DejaVuSans.ttf parses"))
    }

    /// The embedded DejaVu Sans Oblique, parsed on first use (see [`Font::embedded`]).
    #[must_use]
    pub fn embedded_oblique() -> &'static Font {
        static FONT: OnceLock<Font> = OnceLock::new();
        FONT.get_or_init(|| {
            Font::parse(OBLIQUE_TTF).expect("embedded DejaVuSans-Oblique.ttf parses")
        })
    }

    /// The embedded face of a style.
    #[must_use]
    pub fn embedded_style(style: FontStyle) -> &'static Font {
        match style {
            FontStyle::Regular => Self::embedded(),
            FontStyle::Oblique => Self::embedded_oblique(),
        }
    }

    /// Whether the font has a glyph for `c` (otherwise it is drawn as the font's `.notdef`
    /// box).
    #[must_use]
    pub fn has_glyph(&self, c: char) -> bool {
        self.face.glyph_index(c).is_some()
    }

    /// Calls `place(glyph, pen_x)` for every glyph of `text`, pen positions in font units from
    /// the start of the run; returns the final pen position (the advance width in units).
    ///
    /// Control characters (`\n`, `\t`, ...) have no glyph and no advance. A character the font
    /// lacks is drawn as glyph 0 (`.notdef`, a box), so missing glyphs are visible but harmless.
    fn layout(&self, text: &str, mut place: impl FnMut(GlyphId, f32)) -> f32 {
        let mut pen = 0.0f32;
        let mut previous: Option<GlyphId> = None;
        for c in text.chars().filter(|c| !c.is_control()) {
            let glyph = self.face.glyph_index(c).unwrap_or(GlyphId(0));
            if let Some(left) = previous {
                pen += f32::from(self.kerning(left, glyph));
            }
            place(glyph, pen);
            pen += f32::from(self.face.glyph_hor_advance(glyph).unwrap_or(0));
            previous = Some(glyph);
        }
        pen
    }

    /// Pair kerning from the `kern` table's horizontal, non-variable subtables, in font units
    /// (`0` when the font has none for this pair). GPOS kerning is not applied.
    fn kerning(&self, left: GlyphId, right: GlyphId) -> i16 {
        let Some(kern) = self.face.tables().kern else {
            return 0;
        };
        kern.subtables
            .into_iter()
            .filter(|s| s.horizontal && !s.variable && !s.has_cross_stream)
            .filter_map(|s| s.glyphs_kerning(left, right))
            .fold(0i16, i16::saturating_add)
    }

    /// The advance width and ink ascent/descent of `text` at `size_px` pixels per em.
    ///
    /// A non-finite or non-positive size, or text without ink (empty, spaces), gives zeros
    /// where there is nothing to measure (an all-space string still has its advance width).
    #[must_use]
    pub fn metrics(&self, text: &str, size_px: f32) -> Metrics {
        if !(size_px.is_finite() && size_px > 0.0) {
            return Metrics::default();
        }
        let s = size_px / self.units_per_em;
        let (mut y_max, mut y_min) = (0i16, 0i16);
        let width = self.layout(text, |glyph, _| {
            if let Some(b) = self.face.glyph_bounding_box(glyph) {
                y_max = y_max.max(b.y_max);
                y_min = y_min.min(b.y_min);
            }
        });
        Metrics {
            width: width * s,
            ascent: f32::from(y_max) * s,
            descent: -f32::from(y_min) * s,
        }
    }

    /// `(width, ascent, descent)` of `text` at `size_px`: see [`Font::metrics`].
    #[must_use]
    pub fn measure(&self, text: &str, size_px: f32) -> (f32, f32, f32) {
        let m = self.metrics(text, size_px);
        (m.width, m.ascent, m.descent)
    }

    /// The glyph outlines of `text` as one path in pixels (y down), the pen starting at
    /// `(x, y_baseline)` on the baseline.
    ///
    /// Fill it with the non-zero winding rule. `None` when there is nothing to draw (empty or
    /// all-space text) or when the size or position is not finite, or the size is not
    /// positive.
    #[must_use]
    pub fn text_path(&self, text: &str, size_px: f32, x: f32, y_baseline: f32) -> Option<Path> {
        if !(size_px.is_finite() && size_px > 0.0 && x.is_finite() && y_baseline.is_finite()) {
            return None;
        }
        let s = size_px / self.units_per_em;
        let mut builder = PathBuilder::new();
        self.layout(text, |glyph, pen| {
            let mut sink = Sink {
                out: &mut builder,
                dx: x + pen * s,
                dy: y_baseline,
                s,
            };
            self.face.outline_glyph(glyph, &mut sink);
        });
        builder.finish()
    }

    /// The same outlines as [`Font::text_path`], as the `d` attribute of an SVG `<path>`
    /// (empty string when there is nothing to draw).
    #[must_use]
    pub fn text_svg_path(&self, text: &str, size_px: f32, x: f32, y_baseline: f32) -> String {
        self.text_path(text, size_px, x, y_baseline)
            .map(|p| svg_path_data(&p))
            .unwrap_or_default()
    }
}

/// Forwards glyph outline commands to a path builder, scaled to pixels and flipped to y down.
struct Sink<'a> {
    out: &'a mut PathBuilder,
    dx: f32,
    dy: f32,
    s: f32,
}

impl Sink<'_> {
    fn map(&self, x: f32, y: f32) -> (f32, f32) {
        (self.dx + x * self.s, self.dy - y * self.s)
    }
}

impl OutlineBuilder for Sink<'_> {
    fn move_to(&mut self, x: f32, y: f32) {
        let (x, y) = self.map(x, y);
        self.out.move_to(x, y);
    }
    fn line_to(&mut self, x: f32, y: f32) {
        let (x, y) = self.map(x, y);
        self.out.line_to(x, y);
    }
    fn quad_to(&mut self, x1: f32, y1: f32, x: f32, y: f32) {
        let (x1, y1) = self.map(x1, y1);
        let (x, y) = self.map(x, y);
        self.out.quad_to(x1, y1, x, y);
    }
    fn curve_to(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, x: f32, y: f32) {
        let (x1, y1) = self.map(x1, y1);
        let (x2, y2) = self.map(x2, y2);
        let (x, y) = self.map(x, y);
        self.out.cubic_to(x1, y1, x2, y2, x, y);
    }
    fn close(&mut self) {
        self.out.close();
    }
}

/// A tiny-skia path as SVG path data (`M`, `L`, `Q`, `C`, `Z` with absolute coordinates,
/// rounded to 1/100 px).
///
/// This is the one writer of SVG geometry: the text outlines of [`Font::text_svg_path`] and
/// every shape of [`crate::teach::draw::Figure::to_svg`] go through it, so the SVG shows the paths the
/// PNG rasterizes.
#[must_use]
pub fn svg_path_data(path: &Path) -> String {
    let mut d = String::with_capacity(path.len() * 12);
    let point = |d: &mut String, p: tiny_skia::Point| {
        write_number(d, p.x);
        d.push(' ');
        write_number(d, p.y);
    };
    for segment in path.segments() {
        if !d.is_empty() {
            d.push(' ');
        }
        match segment {
            PathSegment::MoveTo(p) => {
                d.push('M');
                point(&mut d, p);
            }
            PathSegment::LineTo(p) => {
                d.push('L');
                point(&mut d, p);
            }
            PathSegment::QuadTo(p1, p) => {
                d.push('Q');
                point(&mut d, p1);
                d.push(' ');
                point(&mut d, p);
            }
            PathSegment::CubicTo(p1, p2, p) => {
                d.push('C');
                point(&mut d, p1);
                d.push(' ');
                point(&mut d, p2);
                d.push(' ');
                point(&mut d, p);
            }
            PathSegment::Close => d.push('Z'),
        }
    }
    d
}

/// Writes `v` with at most two decimals and no trailing zeros (`12`, `12.5`, `-0.25`); `-0`
/// is written as `0`.
pub(crate) fn write_number(out: &mut String, v: f32) {
    let r = (v * 100.0).round() / 100.0;
    let r = if r == 0.0 { 0.0 } else { r };
    let mut s = format!("{r:.2}");
    while s.ends_with('0') {
        s.pop();
    }
    if s.ends_with('.') {
        s.pop();
    }
    // Writing to a String cannot fail.
    let _ = write!(out, "{s}");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_embedded_faces_parse_and_have_the_greek_and_math_glyphs() {
        for font in [Font::embedded(), Font::embedded_oblique()] {
            for c in "θαηnlvrht0123456789=·×−°(),.: ".chars() {
                assert!(font.has_glyph(c), "missing {c:?}");
            }
        }
    }

    #[test]
    fn text_path_of_greek_spans_the_measured_width() {
        let font = Font::embedded();
        let (w, ascent, descent) = font.measure("θα", 20.0);
        let path = font.text_path("θα", 20.0, 10.0, 50.0).expect("θα has ink");
        let b = path.bounds();
        // Ink lies within the advance box up to the side bearings (a pixel or two at 20 px).
        assert!(b.left() >= 10.0 && b.left() < 12.0, "{b:?}");
        assert!((b.right() - (10.0 + w)).abs() < 2.0, "{b:?} vs width {w}");
        assert!(
            (b.top() - (50.0 - ascent)).abs() < 0.01,
            "{b:?} vs ascent {ascent}"
        );
        assert!(
            (b.bottom() - (50.0 + descent)).abs() < 0.01,
            "{b:?} vs descent {descent}"
        );
        // θ is about as tall as a digit: 0.73 em in DejaVu Sans.
        assert!(ascent > 13.0 && ascent < 16.0, "{ascent}");
    }

    #[test]
    fn width_is_the_sum_of_advances_plus_kerning() {
        let font = Font::embedded();
        let face = &font.face;
        let advance = |c| {
            f32::from(
                face.glyph_hor_advance(face.glyph_index(c).unwrap())
                    .unwrap(),
            )
        };
        let (a, v) = (
            face.glyph_index('A').unwrap(),
            face.glyph_index('V').unwrap(),
        );
        let kern = f32::from(font.kerning(a, v));
        assert!(kern < 0.0, "DejaVu Sans kerns A-V");
        let expected = (advance('A') + advance('V') + kern) * 10.0 / font.units_per_em;
        assert!((font.measure("AV", 10.0).0 - expected).abs() < 1e-4);
    }

    #[test]
    fn unknown_glyphs_and_bad_sizes_do_not_panic() {
        let font = Font::embedded();
        // A private-use code point and a CJK ideograph DejaVu Sans lacks: .notdef boxes.
        assert!(!font.has_glyph('\u{E000}'));
        assert!(font.text_path("\u{E000}字", 12.0, 0.0, 12.0).is_some());
        assert!(font.measure("\u{E000}", 12.0).0 > 0.0);
        assert!(font.text_path("", 12.0, 0.0, 0.0).is_none());
        assert!(font.text_path("   ", 12.0, 0.0, 0.0).is_none());
        assert!(font.text_path("x", f32::NAN, 0.0, 0.0).is_none());
        assert!(font.text_path("x", -3.0, 0.0, 0.0).is_none());
        assert!(font.text_path("x", 12.0, f32::INFINITY, 0.0).is_none());
        assert_eq!(font.measure("x", 0.0), (0.0, 0.0, 0.0));
        assert_eq!(font.measure("a\nb", 12.0).0, font.measure("ab", 12.0).0);
    }

    #[test]
    fn svg_path_data_has_the_same_points_as_the_path() {
        let font = Font::embedded();
        let path = font.text_path("η", 16.0, 3.0, 20.0).unwrap();
        let d = font.text_svg_path("η", 16.0, 3.0, 20.0);
        let moves = path
            .segments()
            .filter(|s| matches!(s, PathSegment::MoveTo(_)))
            .count();
        assert_eq!(d.matches('M').count(), moves);
        assert_eq!(d.matches('Z').count(), moves);
        // The first point, rounded to 1/100 px.
        let PathSegment::MoveTo(p) = path.segments().next().unwrap() else {
            panic!("a path starts with a move");
        };
        let mut first = String::from("M");
        write_number(&mut first, p.x);
        first.push(' ');
        write_number(&mut first, p.y);
        assert!(d.starts_with(&first), "{d} vs {first}");
    }

    #[test]
    fn numbers_are_short_and_never_negative_zero() {
        let mut s = String::new();
        for v in [12.0, 12.5, -0.25, -0.001, 1.004_f32, 7.12345] {
            write_number(&mut s, v);
            s.push(',');
        }
        assert_eq!(s, "12,12.5,-0.25,0,1,7.12,");
    }
}
