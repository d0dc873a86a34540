//! The view volume: the near and far planes and the guard band, with the outcode of a clip-
//! space point against them. The vertex stage classifies every vertex with it; clipping cuts
//! the triangles that cross it. The guard band is the region of the screen that the fixed-
//! point format holds ([`crate::pipeline::fixed::MAX_COORD`]).

use glam::Vec4;

/// The six planes as bits of an outcode.
pub const PLANES: usize = 6;

/// The outcode bit of the near plane ([`GuardBand::outcode`]): set for a point in front of
/// it (nearer to the eye), or not finite.
pub const NEAR_BIT: u8 = 1;

/// The guard band: how far outside the screen (in NDC units) vertices may go before x/y
/// clipping cuts them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardBand {
    /// `|x_ndc| <= gx`.
    pub gx: f32,
    /// `|y_ndc| <= gy`.
    pub gy: f32,
}

impl GuardBand {
    /// The widest guard band whose screen coordinates stay within `max_coord` pixels for an
    /// image of `width x height`: `g = 2 max_coord / size - 1`, with a small safety margin.
    #[must_use]
    pub fn for_viewport(width: u32, height: u32, max_coord: f32) -> Self {
        let g = |size: u32| ((2.0 * max_coord / size as f32 - 1.0) * 0.999).max(1.0);
        Self {
            gx: g(width),
            gy: g(height),
        }
    }

    /// Signed distances of `c` to the six planes (positive inside).
    #[inline]
    pub(crate) fn distances(&self, c: Vec4) -> [f32; PLANES] {
        [
            c.z + c.w,           // near
            c.w - c.z,           // far
            c.x + self.gx * c.w, // left
            self.gx * c.w - c.x, // right
            c.y + self.gy * c.w, // bottom
            self.gy * c.w - c.y, // top
        ]
    }

    /// A bit per plane that `c` is outside of (NaN counts as outside every plane).
    #[inline]
    #[must_use]
    pub fn outcode(&self, c: Vec4) -> u8 {
        let d = self.distances(c);
        let mut code = 0u8;
        for (i, di) in d.iter().enumerate() {
            // Outside, or NaN (which compares as neither).
            if di.partial_cmp(&0.0).is_none_or(|o| o.is_lt()) {
                code |= 1 << i;
            }
        }
        code
    }
}
