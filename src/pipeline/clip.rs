//! Clipping in homogeneous clip space.
//!
//! Contract: a triangle is cut against the near plane (`z >= -w`) and the far plane
//! (`z <= w`), and against a guard band `|x| <= gx w`, `|y| <= gy w` that keeps every vertex
//! within the fixed-point range of setup ([`crate::pipeline::fixed::MAX_COORD`]). Triangles entirely
//! inside pass untouched (the common case costs six compares per vertex); triangles entirely
//! outside one plane are dropped; the others are cut by Sutherland-Hodgman into a convex
//! polygon of at most 9 vertices, with all attributes interpolated linearly in clip space
//! (which is exact for attributes that are affine in world space, and is what perspective-
//! correct interpolation assumes). Because the guard band is much wider than the screen, the
//! x/y planes cut only huge triangles, and exactly: nothing visible is lost.
//!
//! Watertightness across clipped shared edges: an intersection is always computed from the
//! inside vertex toward the outside one, so two triangles sharing an edge produce the same new
//! vertex bit for bit.

use glam::{Vec3, Vec4};

use crate::pipeline::volume::{GuardBand, PLANES};

/// A vertex being clipped: its clip-space position and two attribute vectors (world position
/// and normal for per-pixel shading, color for Gouraud).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipVertex {
    /// Clip-space position.
    pub clip: Vec4,
    /// First attribute.
    pub a: Vec3,
    /// Second attribute.
    pub b: Vec3,
}

impl ClipVertex {
    fn lerp_toward(&self, other: &Self, t: f32) -> Self {
        Self {
            clip: self.clip + (other.clip - self.clip) * t,
            a: self.a + (other.a - self.a) * t,
            b: self.b + (other.b - self.b) * t,
        }
    }
}

/// Largest polygon Sutherland-Hodgman can produce from a triangle and six planes.
pub const MAX_CLIPPED: usize = 3 + PLANES;

/// A small fixed-capacity polygon (no allocation on the hot path).
#[derive(Clone, Copy, Debug)]
pub struct Polygon {
    verts: [ClipVertex; MAX_CLIPPED],
    len: usize,
}

impl Polygon {
    fn new() -> Self {
        let zero = ClipVertex {
            clip: Vec4::ZERO,
            a: Vec3::ZERO,
            b: Vec3::ZERO,
        };
        Self {
            verts: [zero; MAX_CLIPPED],
            len: 0,
        }
    }

    fn push(&mut self, v: ClipVertex) {
        if self.len < MAX_CLIPPED {
            self.verts[self.len] = v;
            self.len += 1;
        }
    }

    /// The vertices.
    #[must_use]
    pub fn vertices(&self) -> &[ClipVertex] {
        &self.verts[..self.len]
    }
}

/// Clips triangle `tri` against the planes in `outcode_union` (the OR of its vertices'
/// outcodes). Returns the convex polygon left inside (empty if nothing is).
#[must_use]
pub fn clip_triangle(tri: [ClipVertex; 3], outcode_union: u8, guard: &GuardBand) -> Polygon {
    let mut poly = Polygon::new();
    for v in tri {
        poly.push(v);
    }
    for plane in 0..PLANES {
        if outcode_union & (1 << plane) == 0 {
            continue;
        }
        let mut next = Polygon::new();
        let verts = poly.vertices();
        for (i, cur) in verts.iter().enumerate() {
            let nxt = &verts[(i + 1) % verts.len()];
            let dc = guard.distances(cur.clip)[plane];
            let dn = guard.distances(nxt.clip)[plane];
            let cur_in = dc >= 0.0;
            let nxt_in = dn >= 0.0;
            if cur_in {
                next.push(*cur);
            }
            if cur_in != nxt_in {
                // Interpolate from the inside vertex toward the outside one.
                let (inside, outside, di, d_out) = if cur_in {
                    (cur, nxt, dc, dn)
                } else {
                    (nxt, cur, dn, dc)
                };
                let t = di / (di - d_out);
                if t.is_finite() {
                    next.push(inside.lerp_toward(outside, t));
                }
            }
        }
        poly = next;
        if poly.len < 3 {
            poly.len = 0;
            return poly;
        }
    }
    poly
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f32, y: f32, z: f32, w: f32) -> ClipVertex {
        ClipVertex {
            clip: Vec4::new(x, y, z, w),
            a: Vec3::new(x, y, z),
            b: Vec3::splat(w),
        }
    }

    const GUARD: GuardBand = GuardBand { gx: 10.0, gy: 10.0 };

    #[test]
    fn outcodes() {
        assert_eq!(GUARD.outcode(Vec4::new(0.0, 0.0, 0.0, 1.0)), 0);
        assert_eq!(GUARD.outcode(Vec4::new(0.0, 0.0, -2.0, 1.0)), 1); // in front of near
        assert_eq!(GUARD.outcode(Vec4::new(0.0, 0.0, 2.0, 1.0)), 2); // beyond far
        assert_eq!(GUARD.outcode(Vec4::new(11.0, 0.0, 0.0, 1.0)), 8);
        assert_eq!(GUARD.outcode(Vec4::NAN), 0b11_1111);
    }

    #[test]
    fn near_plane_cut_keeps_the_visible_part() {
        // One vertex behind the near plane: the triangle becomes a quad.
        let tri = [
            v(-1.0, 0.0, 0.0, 1.0),
            v(1.0, 0.0, 0.0, 1.0),
            v(0.0, 1.0, -3.0, 1.0),
        ];
        let code = tri.iter().fold(0, |c, t| c | GUARD.outcode(t.clip));
        let poly = clip_triangle(tri, code, &GUARD);
        assert_eq!(poly.vertices().len(), 4);
        for p in poly.vertices() {
            assert!(p.clip.z + p.clip.w >= -1e-6, "{p:?}");
            // Attributes were interpolated with the position.
            assert!((p.a - p.clip.truncate()).length() < 1e-6);
        }
        // The cut is at z = -1 on both edges: t = 1/3 of the way to the far vertex.
        let cut: Vec<_> = poly
            .vertices()
            .iter()
            .filter(|p| (p.clip.z + 1.0).abs() < 1e-6)
            .collect();
        assert_eq!(cut.len(), 2);
        assert!(cut.iter().all(|p| (p.clip.y - 1.0 / 3.0).abs() < 1e-6));
    }

    #[test]
    fn fully_outside_gives_nothing() {
        let tri = [
            v(0.0, 0.0, -2.0, 1.0),
            v(1.0, 0.0, -3.0, 1.0),
            v(0.0, 1.0, -2.5, 1.0),
        ];
        let code = tri.iter().fold(0, |c, t| c | GUARD.outcode(t.clip));
        assert!(clip_triangle(tri, code, &GUARD).vertices().is_empty());
    }

    #[test]
    fn shared_edges_clip_to_identical_vertices() {
        let p = v(-0.3, 0.2, 0.5, 1.0);
        let q = v(0.7, -0.4, -4.0, 1.0);
        let a = clip_triangle([p, q, v(1.0, 1.0, 0.0, 1.0)], 1, &GUARD);
        let b = clip_triangle([q, p, v(-1.0, -1.0, 0.0, 1.0)], 1, &GUARD);
        let on_plane = |poly: &Polygon| -> Vec<Vec4> {
            poly.vertices()
                .iter()
                .filter(|x| x.clip.z + x.clip.w == 0.0 || (x.clip.z + x.clip.w).abs() < 1e-7)
                .map(|x| x.clip)
                .collect()
        };
        let shared: Vec<Vec4> = on_plane(&a)
            .into_iter()
            .filter(|x| on_plane(&b).contains(x))
            .collect();
        assert_eq!(
            shared.len(),
            1,
            "the cut of the shared edge is bit-identical"
        );
    }

    #[test]
    fn guard_band_for_a_full_hd_viewport() {
        let g = GuardBand::for_viewport(1920, 1080, 32768.0);
        // The guard band's screen edge stays within the fixed-point range.
        assert!((g.gx + 1.0) * 0.5 * 1920.0 <= 32768.0);
        assert!((g.gy + 1.0) * 0.5 * 1080.0 <= 32768.0);
        assert!(g.gx > 30.0);
    }
}
