//! From a linear color to 8 bits: the quantization rule of the scene format.
//!
//! `quantize(c) = round(clamp(c, 0, 1) * 255)` (as OpenGL), after the sRGB transfer function
//! when the scene asks for it; and the packed 32-bit pixel the tiles store.

use glam::Vec3;

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in `[0, 1]`.
#[inline]
#[must_use]
pub fn srgb_encode(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The 8-bit value of a linear channel: `round(clamp(c) * 255)` (sRGB-encoded first if
/// `srgb`). NaN maps to 0.
#[inline]
#[must_use]
pub fn quantize(c: f32, srgb: bool) -> u8 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    let c = if srgb { srgb_encode(c) } else { c };
    (c * 255.0 + 0.5) as u8
}

/// An 8-bit RGB pixel packed as `r | g << 8 | b << 16 | 255 << 24`: the tiles' pixel format
/// (one 32-bit store per pixel, eight per SIMD step).
#[inline]
#[must_use]
pub fn pack(rgb: [u8; 3]) -> u32 {
    u32::from(rgb[0]) | u32::from(rgb[1]) << 8 | u32::from(rgb[2]) << 16 | 0xff << 24
}

/// The RGB bytes of a packed pixel.
#[inline]
#[must_use]
pub fn unpack(p: u32) -> [u8; 3] {
    [p as u8, (p >> 8) as u8, (p >> 16) as u8]
}

/// The 8-bit RGB of a linear color.
#[inline]
#[must_use]
pub fn quantize_rgb(c: Vec3, srgb: bool) -> [u8; 3] {
    [
        quantize(c.x, srgb),
        quantize(c.y, srgb),
        quantize(c.z, srgb),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantization_rounds_and_clamps() {
        assert_eq!(quantize(0.5, false), 128); // 127.5 rounds up
        assert_eq!(quantize(127.4 / 255.0, false), 127);
        assert_eq!(quantize(-1.0, false), 0);
        assert_eq!(quantize(7.0, false), 255);
        assert_eq!(quantize(f32::NAN, false), 0);
    }

    #[test]
    fn srgb_matches_the_standard() {
        assert_eq!(quantize(0.0, true), 0);
        assert_eq!(quantize(1.0, true), 255);
        // Linear 0.5 is sRGB 0.7354 -> 187.5... -> 188.
        assert_eq!(quantize(0.5, true), 188);
        assert!((srgb_encode(0.002) - 0.02584).abs() < 1e-5);
    }
}
