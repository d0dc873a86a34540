//! Multisampling: where in a pixel its samples lie.
//!
//! The patterns are the standard ones of Direct3D 11 and Vulkan
//! (`D3D11_STANDARD_MULTISAMPLE_PATTERN`, Vulkan's "standard sample locations"), in 1/16 of a
//! pixel from the pixel's center, y down. One sample is the pixel center, so a 1-sample frame
//! is exactly the frame without multisampling.
//!
//! Each sample has its own coverage (the top-left rule on that sample) and its own depth test;
//! shading happens once per pixel and triangle at the pixel center. The rasterizer tests
//! sample `s` of every pixel by testing pixel centers against the triangle moved by
//! [`SamplePattern::shift`]: in fixed point, that move is exact, so each sample's coverage is
//! exactly the edge functions' verdict at that sample.

use crate::pipeline::fixed::{FIXED_HALF, FIXED_ONE};
pub use crate::scene::SAMPLE_COUNTS;

/// Offsets from the pixel center, in 1/16 pixel.
const ONE: [[i8; 2]; 1] = [[0, 0]];
const FOUR: [[i8; 2]; 4] = [[-2, -6], [6, -2], [-6, 2], [2, 6]];
const EIGHT: [[i8; 2]; 8] = [
    [1, -3],
    [-1, 3],
    [5, 1],
    [-3, -5],
    [-5, 5],
    [-7, -1],
    [3, 7],
    [7, -7],
];
const SIXTEEN: [[i8; 2]; 16] = [
    [1, 1],
    [-1, -3],
    [-3, 2],
    [4, -1],
    [-5, -2],
    [2, 5],
    [5, 3],
    [3, -5],
    [-2, 6],
    [0, -7],
    [-4, -6],
    [-6, 4],
    [-8, 0],
    [7, -4],
    [6, 7],
    [-7, -8],
];

/// Fixed-point units (1/256 pixel) per pattern unit (1/16 pixel).
const UNIT: i32 = FIXED_ONE / 16;

/// A standard sample pattern: 1, 4, 8 or 16 samples per pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SamplePattern {
    offsets: &'static [[i8; 2]],
}

impl Default for SamplePattern {
    fn default() -> Self {
        Self::SINGLE
    }
}

impl SamplePattern {
    /// One sample, at the pixel center.
    pub const SINGLE: Self = Self { offsets: &ONE };

    /// The standard pattern of `count` samples; `None` unless `count` is one of
    /// [`SAMPLE_COUNTS`].
    #[must_use]
    pub fn new(count: u32) -> Option<Self> {
        let offsets: &'static [[i8; 2]] = match count {
            1 => &ONE,
            4 => &FOUR,
            8 => &EIGHT,
            16 => &SIXTEEN,
            _ => return None,
        };
        Some(Self { offsets })
    }

    /// Samples per pixel.
    #[must_use]
    pub fn count(self) -> usize {
        self.offsets.len()
    }

    /// Sample `s`'s position within its pixel, in fixed point (`0..FIXED_ONE`, the center at
    /// `FIXED_HALF`), x then y.
    #[must_use]
    pub fn fixed_position(self, s: usize) -> [i32; 2] {
        self.offsets[s].map(|o| FIXED_HALF + i32::from(o) * UNIT)
    }

    /// Sample `s`'s position within its pixel, in pixels (`(0.5, 0.5)` is the center).
    #[must_use]
    pub fn position(self, s: usize) -> [f32; 2] {
        self.fixed_position(s).map(|v| v as f32 / FIXED_ONE as f32)
    }

    /// The move (fixed point) that brings sample `s` of every pixel onto that pixel's
    /// center: a triangle moved by it covers a pixel center exactly where the unmoved
    /// triangle covers the pixel's sample `s`, with the depth the unmoved plane has there.
    #[must_use]
    pub fn shift(self, s: usize) -> [i32; 2] {
        self.fixed_position(s).map(|v| FIXED_HALF - v)
    }

    /// The smallest and the largest sample position within a pixel, per axis (fixed point):
    /// `([min x, min y], [max x, max y])`. A triangle touches a pixel's samples only if its
    /// box reaches from `min` to `max` of that pixel.
    #[must_use]
    pub fn extent(self) -> ([i32; 2], [i32; 2]) {
        let (mut lo, mut hi) = ([i32::MAX; 2], [i32::MIN; 2]);
        for s in 0..self.count() {
            let p = self.fixed_position(s);
            for axis in 0..2 {
                lo[axis] = lo[axis].min(p[axis]);
                hi[axis] = hi[axis].max(p[axis]);
            }
        }
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 4-sample pattern is the one the specification of multisampling names, and every
    /// pattern has distinct samples inside the pixel, centered on average.
    #[test]
    fn patterns_are_the_standard_ones() {
        let four = SamplePattern::new(4).unwrap();
        let want = [
            (0.375, 0.125),
            (0.875, 0.375),
            (0.125, 0.625),
            (0.625, 0.875),
        ];
        for (s, (x, y)) in want.into_iter().enumerate() {
            assert_eq!(four.position(s), [x, y]);
        }
        assert_eq!(SamplePattern::SINGLE.position(0), [0.5, 0.5]);
        assert_eq!(SamplePattern::SINGLE.shift(0), [0, 0]);
        for n in SAMPLE_COUNTS {
            let p = SamplePattern::new(n).unwrap();
            assert_eq!(p.count(), n as usize);
            let mut seen = std::collections::HashSet::new();
            let mut sum = [0i32; 2];
            for s in 0..p.count() {
                let q = p.fixed_position(s);
                assert!(
                    q.iter().all(|&v| (0..FIXED_ONE).contains(&v)),
                    "{n}x: {q:?}"
                );
                assert!(seen.insert(q), "{n}x: sample {s} repeats {q:?}");
                let d = p.shift(s);
                assert_eq!([q[0] + d[0], q[1] + d[1]], [FIXED_HALF; 2]);
                sum = [sum[0] + q[0], sum[1] + q[1]];
            }
            // Within 1/2 pattern unit of the center on average (16x is off by 1/32 px on each axis).
            let n = n as i32;
            for v in sum {
                assert!(
                    (v - n * FIXED_HALF).abs() <= n * UNIT / 2,
                    "{n}x mean {sum:?}"
                );
            }
        }
        for n in [0, 2, 3, 5, 32] {
            assert!(SamplePattern::new(n).is_none());
        }
        let (lo, hi) = four.extent();
        assert_eq!((lo, hi), ([32, 32], [224, 224]));
    }
}
