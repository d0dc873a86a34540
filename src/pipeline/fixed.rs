//! specula's one fixed-point format for screen coordinates: signed 24.8 (8 sub-pixel bits,
//! as llvmpipe's `FIXED_ORDER`), in a newtype so it cannot be mixed up with pixels.
//!
//! Edge functions are products of two coordinate differences: with coordinates bounded by
//! [`MAX_COORD`] pixels, a difference is below `2^(16+8+1)`, a product below `2^50` and an edge
//! function (a difference of two products plus a bias) below `2^52`, well inside `i64`.
//! The bound also keeps f32 exact for snapped coordinates: `2^15` pixels at 1/256 needs 23 bits.

use crate::simd::{F32x8, Mask8};

/// Sub-pixel bits.
pub const FIXED_ORDER: u32 = 8;
/// One pixel in fixed point.
pub const FIXED_ONE: i32 = 1 << FIXED_ORDER;
/// Half a pixel in fixed point: the offset of a pixel center.
pub const FIXED_HALF: i32 = FIXED_ONE / 2;
/// The largest screen coordinate magnitude in pixels that setup accepts; clipping keeps every
/// vertex inside `[-MAX_COORD, MAX_COORD]` (the guard band).
pub const MAX_COORD: f32 = 32768.0;

/// A screen coordinate in 1/256 pixel.
///
/// # Guarantees
/// Built by [`Fixed::from_pixels`], which rejects values outside `[-MAX_COORD, MAX_COORD]` and
/// non-finite ones, so every arithmetic on it in setup and rasterization is overflow-free.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Fixed(i32);

impl Fixed {
    /// Rounds a pixel coordinate to the nearest 1/256 (ties away from zero); `None` outside
    /// the guard band or for NaN.
    #[must_use]
    pub fn from_pixels(x: f32) -> Option<Self> {
        if x.is_finite() && x.abs() <= MAX_COORD {
            Some(Self((x * FIXED_ONE as f32).round() as i32))
        } else {
            None
        }
    }

    /// [`Fixed::from_pixels`] on eight lanes: the raw values, as integral f32 lanes (exact:
    /// at most `2^23`), and the lanes where `from_pixels` succeeds; the values of the other
    /// lanes are unspecified.
    #[inline(always)]
    #[must_use]
    pub fn raw_from_pixels8(x: F32x8) -> (F32x8, Mask8) {
        let ok = x.is_finite() & x.abs().le(F32x8::splat(MAX_COORD));
        ((x * F32x8::splat(FIXED_ONE as f32)).round(), ok)
    }

    /// The value of a raw coordinate that [`Fixed::raw_from_pixels8`] accepted (so one that
    /// [`Fixed::from_pixels`] produces).
    #[inline(always)]
    #[must_use]
    pub(crate) fn from_accepted_raw(raw: i32) -> Self {
        debug_assert!(raw.unsigned_abs() <= (MAX_COORD as u32) << FIXED_ORDER);
        Self(raw)
    }

    /// The raw value in 1/256 pixel.
    #[must_use]
    pub fn raw(self) -> i32 {
        self.0
    }

    /// As a pixel coordinate (exact).
    #[must_use]
    pub fn to_pixels(self) -> f32 {
        self.0 as f32 / FIXED_ONE as f32
    }

    /// The fixed-point position of the center of pixel column/row `i`.
    #[must_use]
    pub fn pixel_center(i: i32) -> i64 {
        i64::from(i) * i64::from(FIXED_ONE) + i64::from(FIXED_HALF)
    }

    /// The first pixel whose center is at or after this coordinate: `ceil(x - 0.5)`.
    #[must_use]
    pub fn first_center_at_or_after(self) -> i32 {
        -(FIXED_HALF - self.0).div_euclid(FIXED_ONE)
    }

    /// The last pixel whose center is at or before this coordinate: `floor(x - 0.5)`.
    #[must_use]
    pub fn last_center_at_or_before(self) -> i32 {
        (self.0 - FIXED_HALF).div_euclid(FIXED_ONE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 8-lane conversion accepts exactly what `from_pixels` accepts, with its raw values:
    /// ties (away from zero), the largest value below one half, the guard band's ends, values
    /// just outside it, infinities, NaN and random values.
    #[test]
    fn the_8_lane_conversion_is_from_pixels() {
        let tie = 0.5 / FIXED_ONE as f32;
        let mut xs = vec![
            0.0,
            -0.0,
            tie,
            -tie,
            3.0 * tie,
            -3.0 * tie,
            0.5f32.next_down() / FIXED_ONE as f32,
            1.5,
            MAX_COORD,
            -MAX_COORD,
            MAX_COORD.next_up(),
            -MAX_COORD.next_up(),
            MAX_COORD - tie,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            1e30,
        ];
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..4000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let unit = (state >> 40) as f32 / (1u64 << 24) as f32;
            // Mostly inside the guard band, some beyond it, some on exact 1/512 steps (ties).
            xs.push(match state % 3 {
                0 => (unit - 0.5) * 2.2 * MAX_COORD,
                1 => (unit - 0.5) * 64.0,
                _ => ((state >> 8) % 20_000) as f32 * tie - 5000.0 * tie,
            });
        }
        for chunk in xs.chunks(8) {
            let mut lanes = [0.0; 8];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let (raw, ok) = Fixed::raw_from_pixels8(F32x8::new(lanes));
            let (raw, ok) = (raw.to_i32_bits().to_array(), ok.bits());
            for (k, &x) in lanes.iter().enumerate() {
                let want = Fixed::from_pixels(x).map(Fixed::raw);
                let got = (ok & (1 << k) != 0).then(|| raw[k].to_bits() as i32);
                assert_eq!(got, want, "{x:e}");
            }
        }
    }

    #[test]
    fn rounding_and_range() {
        assert_eq!(Fixed::from_pixels(1.5).map(Fixed::raw), Some(384));
        assert_eq!(Fixed::from_pixels(-0.001953125).map(Fixed::raw), Some(-1)); // -0.5/256
        assert_eq!(
            Fixed::from_pixels(MAX_COORD).map(Fixed::raw),
            Some(32768 * 256)
        );
        assert!(Fixed::from_pixels(MAX_COORD + 1.0).is_none());
        assert!(Fixed::from_pixels(f32::NAN).is_none());
        assert_eq!(Fixed::from_pixels(3.25).unwrap().to_pixels(), 3.25);
    }

    #[test]
    fn pixel_centers_covered_by_a_span() {
        // [0.5, 2.5]: centers of pixels 0, 1 and 2 are inside.
        let a = Fixed::from_pixels(0.5).unwrap();
        let b = Fixed::from_pixels(2.5).unwrap();
        assert_eq!(
            (a.first_center_at_or_after(), b.last_center_at_or_before()),
            (0, 2)
        );
        // (0.6, 2.4): only pixel 1.
        let a = Fixed::from_pixels(0.6).unwrap();
        let b = Fixed::from_pixels(2.4).unwrap();
        assert_eq!(
            (a.first_center_at_or_after(), b.last_center_at_or_before()),
            (1, 1)
        );
        let n = Fixed::from_pixels(-3.7).unwrap();
        assert_eq!(
            (n.first_center_at_or_after(), n.last_center_at_or_before()),
            (-4, -5)
        );
    }

    #[test]
    fn the_largest_edge_function_fits_in_i64() {
        let d = 2 * i64::from(Fixed::from_pixels(MAX_COORD).unwrap().raw());
        let e = d
            .checked_mul(d)
            .and_then(|p| p.checked_add(p))
            .and_then(|s| s.checked_add(1));
        assert!(e.is_some());
        assert!(e.unwrap() < 1 << 52);
    }
}
