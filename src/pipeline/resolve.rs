//! The attribute resolve: after a tile is rasterized, each pixel's winning triangle gives its
//! attributes, interpolated perspective-correctly from the triangle's planes, 8 pixels of a
//! row at a time, into a structure-of-arrays [`Segment`] that the shading kernel reads.
//!
//! Per-pixel shading takes the position from the camera's ray and the pixel's `w`
//! ([`EyeRays`]) and interpolates the normal; Gouraud shading interpolates the vertex colors
//! of the side seen; flat shading takes the face's color.

use glam::Vec3;

use crate::pipeline::raster::{TileBuffers, TileRectPx, lane_offsets, triangle};
use crate::pipeline::setup::{
    NO_TRIANGLE, RasterTri, SetupChunk, ShadeTri, VertexAttributes, VertexSource,
};
use crate::pipeline::tiles::TILE_SIZE;
use crate::scene::camera::EyeRays;
use crate::simd::prefetch::prefetch;
use crate::simd::{F32x8, LANES, Mask8, Vec3x8, lanes_not_equal};

/// Where shading reads its inputs: the set-up triangles, their vertices' attributes, and
/// (flat shading) the per-face colors.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceSource<'a> {
    /// Setup output.
    pub chunks: &'a [SetupChunk],
    /// Vertex attributes.
    pub vertices: VertexSource<'a>,
    /// Flat shading: front and back color per input triangle.
    pub faces: Option<(&'a [Vec3], &'a [Vec3])>,
    /// Per-pixel shading: the camera's rays, from which a pixel's world position follows
    /// from its `w` (the first attribute's planes are then not evaluated). `None` when the
    /// attributes are colors (Gouraud).
    pub rays: Option<EyeRays>,
}

impl SurfaceSource<'_> {
    /// The attribute planes of a triangle (`a` zero when they are not set up).
    #[inline(always)]
    #[must_use]
    pub fn shade_tri(&self, chunk: &SetupChunk, tri: &RasterTri) -> ShadeTri {
        let mut t = ShadeTri::ZERO;
        self.shade_tri_into(chunk, tri, &mut t);
        t
    }

    /// [`SurfaceSource::shade_tri`] into `out`. Without the first attribute's planes
    /// (per-pixel shading) only `out`'s first cache line is written: `a` keeps whatever it
    /// held, and per-pixel shading never reads it.
    #[inline(always)]
    pub fn shade_tri_into(&self, chunk: &SetupChunk, tri: &RasterTri, out: &mut ShadeTri) {
        /// One copy per value of `with_a`, each free of tests of it.
        #[inline(always)]
        fn planes(
            v: &VertexSource,
            chunk: &SetupChunk,
            tri: &RasterTri,
            with_a: bool,
            out: &mut ShadeTri,
        ) {
            let [r0, r1, r2] = tri.verts;
            // Gouraud (`with_a`, no rays): `a` holds the front colors, `b` the back colors; a
            // back face shows its back colors, as GL_LIGHT_MODEL_TWO_SIDE picks the
            // interpolated color by the face's facing.
            let back_colors = with_a && tri.is_back();
            let at = |r| {
                let q = v.attributes(chunk, r, with_a);
                if back_colors {
                    VertexAttributes { a: q.b, ..q }
                } else {
                    q
                }
            };
            let t = ShadeTri::new(tri, [at(r0), at(r1), at(r2)], with_a);
            if with_a {
                *out = t;
            } else {
                (out.b, out.origin, out.side) = (t.b, t.origin, t.side);
            }
        }
        if self.rays.is_none() {
            planes(&self.vertices, chunk, tri, true, out);
        } else {
            planes(&self.vertices, chunk, tri, false, out);
        }
    }

    /// The camera's rays when the resolve takes positions from them (per-pixel shading; not
    /// with flat colors): the one test of that mode.
    #[inline(always)]
    fn position_rays(&self) -> Option<&EyeRays> {
        self.rays.as_ref().filter(|_| self.faces.is_none())
    }

    /// Flat shading: the color of the side of `tri` that is seen (`None` when the mode is not
    /// flat, or the face is unknown).
    #[must_use]
    pub fn face_color(&self, tri: &RasterTri) -> Option<Vec3> {
        let (front, back) = self.faces?;
        let face = tri.face as usize;
        if tri.is_back() {
            back.get(face)
        } else {
            front.get(face)
        }
        .copied()
    }
}

/// Entries of a [`PlaneCache`] (a power of two): 1024 planes (128 KiB, in L2; per-pixel
/// shading touches the first line of each) hold the triangles of several tile rows, so that
/// a small triangle spanning two or three rows is set up once (docs/decisions.md, D18).
const CACHE_ENTRIES: usize = 1024;

/// The attribute planes of recently resolved triangles, direct-mapped by triangle id, so that
/// a triangle covering many segments of a tile is set up once. Valid for one frame; cleared
/// per tile.
#[derive(Clone, Debug)]
pub struct PlaneCache {
    ids: [u32; CACHE_ENTRIES],
    planes: Vec<ShadeTri>,
}

impl Default for PlaneCache {
    fn default() -> Self {
        Self::new()
    }
}

impl PlaneCache {
    /// An empty cache.
    #[must_use]
    pub fn new() -> Self {
        Self {
            ids: [NO_TRIANGLE; CACHE_ENTRIES],
            planes: vec![ShadeTri::ZERO; CACHE_ENTRIES],
        }
    }

    /// Forgets every entry.
    pub fn clear(&mut self) {
        self.ids = [NO_TRIANGLE; CACHE_ENTRIES];
    }

    /// The planes of triangle `id`, set up on a miss; `None` when `id` names no triangle
    /// (nothing is cached then). A hit reads nothing but the cache.
    #[inline(always)]
    fn get(&mut self, src: &SurfaceSource, id: u32) -> Option<&ShadeTri> {
        let slot = id as usize & (CACHE_ENTRIES - 1);
        if self.ids[slot] != id {
            let (chunk, tri) = triangle(src.chunks, id)?;
            src.shade_tri_into(chunk, tri, &mut self.planes[slot]);
            self.ids[slot] = id;
        }
        Some(&self.planes[slot])
    }
}

/// How many tile rows ahead of the one being resolved [`prefetch_row_vertices`] is asked for
/// (a row's resolve and shading take about 2 µs, several times the latency of memory;
/// docs/decisions.md, D20).
pub const PREFETCH_ROWS_AHEAD: usize = 3;

/// From how many vertices of a frame on the vertex attributes of the triangles a tile row
/// shows are prefetched ahead of its resolve. Below it they are still in cache when a tile is
/// shaded and the prefetches are pure cost; above it (a 1M-triangle frame's 14 MB of screen
/// vertices and normals, pushed out of L3 by the 64 MB of set-up triangles written after
/// them) they pay (docs/decisions.md, D22).
pub const PREFETCH_MIN_VERTICES: usize = 1 << 17;

/// Prefetches the vertex attributes that the resolve reads (screen `1/w`, the second
/// attribute, and the first when the resolve interpolates it) of the triangle at the first
/// pixel of each segment of tile row `y` (`w` pixels wide), so that a tile row resolved
/// [`PREFETCH_ROWS_AHEAD`] rows later finds them in cache. A small triangle covers two or
/// three rows, so one missed on a row is usually caught on the next, and its neighbours share
/// most of its vertices' lines. One pixel per segment: more per segment find more triangles
/// but cost more than they save (docs/decisions.md, D21).
///
/// On a 1M-triangle frame a plane-cache miss waits for these reads far more than for the
/// set-up triangle or the plane arithmetic (docs/decisions.md, D20).
#[inline(always)]
pub fn prefetch_row_vertices(src: &SurfaceSource, buf: &TileBuffers, y: usize, w: usize) {
    let Some(row) = buf.id.get(y * TILE_SIZE..y * TILE_SIZE + w) else {
        return;
    };
    let v = &src.vertices;
    let with_a = src.rays.is_none();
    for &id in row.iter().step_by(LANES) {
        // A clipped triangle's extra vertices (`EXTRA_VERTEX` references, in the chunk's
        // own array) fail the bounds checks and are skipped: they are few.
        if let Some((_, tri)) = triangle(src.chunks, id) {
            for r in tri.verts {
                let r = r as usize;
                if let (Some(s), Some(b)) = (v.vertices.screen.get(r), v.b.get(r)) {
                    prefetch(s);
                    prefetch(b);
                }
                if with_a && let Some(a) = v.a.get(r) {
                    prefetch(a);
                }
            }
        }
    }
}

/// Eight pixels of a tile row: which are covered, and the visible surface's attributes.
#[derive(Clone, Copy, Debug)]
pub struct Segment {
    /// Bit `i` set when lane `i` is covered.
    pub mask: u8,
    /// First attribute: world position (per-pixel shading) or color (Gouraud, flat).
    pub a: Vec3x8,
    /// Second attribute: the interpolated (unnormalized) normal, per-pixel shading only.
    pub b: Vec3x8,
    /// Side id (`object * 2 + back`) per lane.
    pub sides: [u32; LANES],
}

impl Segment {
    /// No pixel covered.
    pub const EMPTY: Self = Self {
        mask: 0,
        a: Vec3x8::ZERO,
        b: Vec3x8::ZERO,
        sides: [0; LANES],
    };
}

/// One SIMD evaluation of triangle `id` at the pixel centers `(px + offsets[i], py)`: its
/// attributes, `1/w` and side id, for all 8 lanes (a segment holds one, two or three
/// triangles, usually one).
#[inline(always)]
fn resolve_triangle(
    src: &SurfaceSource,
    cache: &mut PlaneCache,
    id: u32,
    (px, offsets): (f32, F32x8),
    py: f32,
) -> Option<(Vec3x8, Vec3x8, F32x8, u32)> {
    if src.faces.is_some() {
        let (_, tri) = triangle(src.chunks, id)?;
        return Some((
            Vec3x8::splat(src.face_color(tri)?),
            Vec3x8::ZERO,
            F32x8::ZERO,
            tri.side,
        ));
    }
    let t = cache.get(src, id)?;
    let dx = F32x8::splat(px - t.origin.x) + offsets;
    let dy = F32x8::splat(py - t.origin.y);
    // Lane `k` of a plane group, at the segment's 8 pixels.
    let plane = |p: &[glam::Vec4; 3], k: usize| {
        dx.mul_add(
            F32x8::splat(p[1][k]),
            dy.mul_add(F32x8::splat(p[2][k]), F32x8::splat(p[0][k])),
        )
    };
    let iw = plane(&t.b, 3);
    let planes3 = |p: &[glam::Vec4; 3]| Vec3x8 {
        x: plane(p, 0),
        y: plane(p, 1),
        z: plane(p, 2),
    };
    Some(if src.position_rays().is_some() {
        // The normal is normalized by the kernel, so its scale `w` is left out; the position
        // follows from `w`, once per segment (`resolve_segment`).
        (Vec3x8::ZERO, planes3(&t.b), iw, t.side)
    } else {
        let w = F32x8::ONE / iw;
        (planes3(&t.a) * w, planes3(&t.b) * w, iw, t.side)
    })
}

/// Resolves the 8 pixels of tile row `y` starting at tile column `x` (a multiple of 8):
/// `None` when none is covered. Uncovered lanes repeat a covered lane's data.
///
/// Inlined into the shading loop: returned through memory, the 232-byte segment costs a
/// store-forwarding stall per segment (docs/decisions.md, D24).
#[inline(always)]
#[must_use]
pub fn resolve_segment(
    tile: &TileRectPx,
    buf: &TileBuffers,
    src: &SurfaceSource,
    cache: &mut PlaneCache,
    x: usize,
    y: usize,
) -> Option<Segment> {
    let i = y * TILE_SIZE + x;
    let ids: &[u32; LANES] = buf.id.get(i..i + LANES)?.try_into().ok()?;
    resolve_ids(tile, ids, src, cache, x, y)
}

/// [`resolve_segment`] of the triangles `ids` (one per lane, [`NO_TRIANGLE`] where none) at
/// the 8 pixel centers of tile row `y` from tile column `x`: a multisampled pixel's triangles
/// are resolved at its center, inside them or not, as OpenGL does without sample shading.
#[inline(always)]
#[must_use]
pub fn resolve_ids(
    tile: &TileRectPx,
    ids: &[u32; LANES],
    src: &SurfaceSource,
    cache: &mut PlaneCache,
    x: usize,
    y: usize,
) -> Option<Segment> {
    let px = (tile.x0 + x) as f32 + 0.5;
    let py = (tile.y0 + y) as f32 + 0.5;
    resolve_at(ids, src, cache, (px, lane_offsets()), py)
}

/// [`resolve_ids`] at the pixel centers `(px + offsets[i], py)` (absolute pixels): the 8
/// lanes need not be neighbours.
#[inline(always)]
#[must_use]
pub fn resolve_at(
    ids: &[u32; LANES],
    src: &SurfaceSource,
    cache: &mut PlaneCache,
    (px, offsets): (f32, F32x8),
    py: f32,
) -> Option<Segment> {
    let mask = lanes_not_equal(ids, NO_TRIANGLE);
    if mask == 0 {
        return None;
    }
    let at = (px, offsets);
    // The first triangle fills every lane (covered or not), the others only theirs.
    let id = ids[mask.trailing_zeros() as usize];
    let (a, b, mut inv_w, side) = resolve_triangle(src, cache, id, at, py)?;
    let mut seg = Segment {
        mask,
        a,
        b,
        sides: [side; LANES],
    };
    let mut remaining = mask & lanes_not_equal(ids, id);
    while remaining != 0 {
        let id = ids[remaining.trailing_zeros() as usize];
        let m = Mask8::lanes_equal(ids, id);
        let (a, b, iw, side) = resolve_triangle(src, cache, id, at, py)?;
        if src.position_rays().is_none() {
            // (Per-pixel shading takes the position from the ray below.)
            seg.a = m.select3(a, seg.a);
        }
        seg.b = m.select3(b, seg.b);
        inv_w = m.select(iw, inv_w);
        seg.sides = m.select_u32(side, seg.sides);
        remaining &= !(m.bits() as u8);
    }
    if let Some(rays) = src.position_rays() {
        let dir = Vec3x8::splat(rays.dx).mul_add(offsets, Vec3x8::splat(rays.direction(px, py)));
        seg.a = dir.mul_add(F32x8::ONE / inv_w, Vec3x8::splat(rays.eye));
    }
    Some(seg)
}
