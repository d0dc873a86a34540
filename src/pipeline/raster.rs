//! Per-tile rasterization into a tile-local depth buffer and triangle-id buffer; the
//! attribute resolve that follows is [`crate::pipeline::resolve`].
//!
//! Contract:
//! - Coverage is exact: integer edge functions of the fixed-point vertices, evaluated at
//!   pixel centers, with the top-left rule (a center exactly on an edge is inside only for a
//!   top or left edge). Shared edges are therefore drawn exactly once.
//! - Triangles up to 64 pixels across test 8-pixel blocks of their bounding box with i32 edge
//!   functions; larger ones get, per row, the exact span where all three edge functions are
//!   non-negative (estimated in f64, corrected exactly), tested in 8-pixel blocks with masked
//!   ends. Both compute the same coverage and the same depth per pixel.
//! - Depth test "less" in f32, screen-linear depth in `[0, 1]`, cleared to 1 (the far plane).
//!   The triangle-id buffer remembers which triangle won each pixel; triangles arrive in
//!   submission order, so the first of two equal depths wins.
//! - Shading is deferred: only after every triangle of the tile is rasterized does the
//!   resolve interpolate the attributes of each pixel's winning triangle. Overdraw costs a
//!   depth compare, never a shade.

use crate::pipeline::fixed::{FIXED_HALF, FIXED_ONE};
use crate::pipeline::samples::SamplePattern;
use crate::pipeline::setup::{
    LOCAL_BITS, NO_TRIANGLE, RasterTri, SetupChunk, is_top_left, pixel_box8, raster_tri_to_dwords,
};
use crate::pipeline::tiles::TILE_SIZE;
use crate::simd::prefetch::prefetch;
use crate::simd::{EdgeBlock, F32x8, LANES, Mask8, depth_test8};

/// Lane offsets `0..8` of the 8 pixels of a segment or block row.
#[inline(always)]
pub(crate) fn lane_offsets() -> F32x8 {
    F32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
}

/// Pixels of a full tile.
pub const TILE_PIXELS: usize = TILE_SIZE * TILE_SIZE;

/// A tile's pixel rectangle in the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileRectPx {
    /// Left pixel column.
    pub x0: usize,
    /// Top pixel row.
    pub y0: usize,
    /// Width (at most `TILE_SIZE`).
    pub w: usize,
    /// Height (at most `TILE_SIZE`).
    pub h: usize,
}

/// The tile-local buffers. Pixel `(x, y)` of the tile is at index `y * TILE_SIZE + x`.
/// Depth and ids are fixed-size arrays, so that the rasterizer holds them as such (their
/// pointers stay in registers across its stores) without checking their length.
#[derive(Clone, Debug)]
pub struct TileBuffers {
    /// Depth, `1.0` where nothing was drawn.
    pub depth: Box<[f32; TILE_PIXELS]>,
    /// Triangle id of the nearest fragment, [`NO_TRIANGLE`] where nothing was drawn.
    pub id: Box<[u32; TILE_PIXELS]>,
    /// Debug coverage counts (every fragment inside a triangle, depth test or not), when
    /// enabled.
    pub coverage: Option<Vec<u16>>,
}

impl TileBuffers {
    /// Cleared buffers, with coverage counting if asked.
    #[must_use]
    pub fn new(count_coverage: bool) -> Self {
        Self {
            depth: Box::new([1.0; TILE_PIXELS]),
            id: Box::new([NO_TRIANGLE; TILE_PIXELS]),
            coverage: count_coverage.then(|| vec![0; TILE_PIXELS]),
        }
    }

    /// Clears for the next tile.
    pub fn clear(&mut self) {
        self.depth.fill(1.0);
        self.id.fill(NO_TRIANGLE);
        if let Some(c) = &mut self.coverage {
            c.fill(0);
        }
    }
}

/// A tile's buffers for a frame's sample pattern: one [`TileBuffers`] plane per sample (a
/// plane holds that sample of every pixel of the tile, so the rasterizer's 8-pixel blocks
/// stay contiguous). With one sample, the plane is the tile's pixel centers.
#[derive(Clone, Debug)]
pub struct TileSamples {
    pattern: SamplePattern,
    /// Sample `s`'s plane at index `s`.
    pub planes: Vec<TileBuffers>,
}

impl TileSamples {
    /// Cleared planes for every sample of `pattern`, with coverage counting if asked.
    #[must_use]
    pub fn new(pattern: SamplePattern, count_coverage: bool) -> Self {
        Self {
            pattern,
            planes: (0..pattern.count())
                .map(|_| TileBuffers::new(count_coverage))
                .collect(),
        }
    }

    /// The sample pattern.
    #[must_use]
    pub fn pattern(&self) -> SamplePattern {
        self.pattern
    }

    /// Whether the planes count coverage.
    #[must_use]
    pub fn counts_coverage(&self) -> bool {
        self.planes[0].coverage.is_some()
    }

    /// Clears every plane for the next tile.
    pub fn clear(&mut self) {
        for p in &mut self.planes {
            p.clear();
        }
    }
}

/// The id a triangle has in the tile's id buffer.
#[inline]
#[must_use]
pub fn triangle_id(chunk: usize, local: u32) -> u32 {
    ((chunk as u32) << LOCAL_BITS) | local
}

/// The chunk and chunk-local index of a triangle id.
#[inline]
#[must_use]
pub fn split_id(id: u32) -> (usize, usize) {
    (
        (id >> LOCAL_BITS) as usize,
        (id & ((1 << LOCAL_BITS) - 1)) as usize,
    )
}

/// The set-up triangle with id `id`.
#[inline]
#[must_use]
pub fn triangle(chunks: &[SetupChunk], id: u32) -> Option<(&SetupChunk, &RasterTri)> {
    let (c, local) = split_id(id);
    let chunk = chunks.get(c)?;
    Some((chunk, chunk.raster.get(local)?))
}

/// How many binned triangles ahead of the one being rasterized [`raster_tile`] prefetches:
/// on the 1M-triangle frame the set-up triangles come from beyond L2 (docs/decisions.md, D12).
const PREFETCH_AHEAD: usize = 16;

/// Rasterizes every triangle binned into this tile, chunk after chunk, in order, into each
/// sample's plane: plane `s` tests the pixel centers against the triangles moved by the
/// pattern's [`SamplePattern::shift`] of `s`, which is exactly sample `s`'s coverage and
/// depth. One plane at a time, each over the moved triangle's own box, so that only its
/// buffers are written while the tile's triangles are read once per sample: the row loops,
/// not the preamble, are the cost (docs/decisions.md, D42).
#[inline(always)]
pub fn raster_tile(
    tile: &TileRectPx,
    tile_index: usize,
    chunks: &[SetupChunk],
    samples: &mut TileSamples,
) {
    let pattern = samples.pattern;
    for (s, buf) in samples.planes.iter_mut().enumerate() {
        let shift = pattern.shift(s);
        for (c, chunk) in chunks.iter().enumerate() {
            raster_list(
                tile,
                c,
                &chunk.raster,
                chunk.bins.tile(tile_index),
                buf,
                shift,
            );
        }
    }
}

/// Rasterizes the triangles `list` (indices into `raster`, the set-up triangles of chunk
/// `chunk`) in order, for [`raster_tile`]: eight at a time through [`SmallSetup8`], then each
/// by the small path ([`raster_small`]) or [`raster_triangle`]; the same fragments as
/// [`raster_triangle`] on each in turn, moved by `shift` (fixed point; see
/// [`raster_tile`]).
#[inline(always)]
fn raster_list(
    tile: &TileRectPx,
    chunk: usize,
    raster: &[RasterTri],
    list: &[u32],
    buf: &mut TileBuffers,
    shift: [i32; 2],
) {
    for (g, group) in list.chunks(LANES).enumerate() {
        // Eight triangles' small-path preambles at once (a last, partial group padded
        // with its last triangle, whose lanes are not read).
        let last = group.len() - 1;
        // Written out: `std::array::from_fn` here compiles to an out-of-line call per
        // group (docs/decisions.md, D16).
        let pick = |k: usize| &raster[group[k.min(last)] as usize];
        let tris: [&RasterTri; LANES] = [
            pick(0),
            pick(1),
            pick(2),
            pick(3),
            pick(4),
            pick(5),
            pick(6),
            pick(7),
        ];
        let set = SmallSetup8::new(tile, &tris, shift);
        for (k, &local) in group.iter().enumerate() {
            if let Some(&ahead) = list.get(g * LANES + k + PREFETCH_AHEAD) {
                prefetch(&raster[ahead as usize]);
            }
            let (tri, bit) = (tris[k], 1 << k);
            let id = triangle_id(chunk, local);
            if set.small & bit != 0 {
                let (edges, span) = set.lane(k);
                let mut target = Target::at(tile, tri, id, buf, set.origin(k));
                if target.coverage.is_some() {
                    raster_small::<true>(&mut target, &edges, &span);
                } else {
                    raster_small::<false>(&mut target, &edges, &span);
                }
            } else if set.large & bit != 0 {
                let tri = &tri.shifted(shift);
                if buf.coverage.is_some() {
                    raster_triangle::<true>(tile, tri, id, buf);
                } else {
                    raster_triangle::<false>(tile, tri, id, buf);
                }
            }
        }
    }
}

/// The preamble of [`raster_triangle`]'s small-triangle path (the box clipped to the tile,
/// its first 8-pixel block, and the three edge functions there), computed for eight
/// triangles at once, one per lane, with the same i32 arithmetic: done triangle by triangle,
/// this preamble dominated the rasterization of small triangles (docs/decisions.md, D16).
struct SmallSetup8 {
    /// Lanes (bit `k`: triangle `k`) whose tile-clipped box is not empty and that take the
    /// small path.
    small: u8,
    /// Lanes whose tile-clipped box is not empty and that are too large for it.
    large: u8,
    /// Per lane: the edges' values at the first block of the first row, their steps per
    /// pixel to the right and down ([`SmallEdges`]).
    at: [[i32; LANES]; 3],
    step_x: [[i32; LANES]; 3],
    step_y: [[i32; LANES]; 3],
    /// Per lane: [`SmallSpan`]'s fields.
    y_start: [i32; LANES],
    y_end: [i32; LANES],
    first: [i32; LANES],
    lo: [i32; LANES],
    hi: [i32; LANES],
    /// Per lane: the first block's column mask ([`SmallSpan`]'s `columns`).
    columns: [u32; LANES],
    /// Per lane: the depth plane's origin in pixels ([`Target::at`]).
    ox: [f32; LANES],
    oy: [f32; LANES],
}

impl SmallSetup8 {
    /// The preambles of `tris` moved by `shift` (fixed point, the same for all; their boxes
    /// are not moved: they hold every sample's pixels).
    #[inline(always)]
    fn new(tile: &TileRectPx, tris: &[&RasterTri; LANES], shift: [i32; 2]) -> Self {
        use wide::{i32x8, u32x8};
        // Each triangle's 16 dwords as two rows, transposed into one vector per field.
        let rows = |second: bool| {
            u32x8::transpose(tris.map(|t| {
                let [a, b] = raster_tri_to_dwords(t);
                u32x8::new(if second { b } else { a })
            }))
            .map(wide::bytemuck::cast::<u32x8, i32x8>)
        };
        let (a, b) = (rows(false), rows(true));
        let (sx, sy) = (i32x8::splat(shift[0]), i32x8::splat(shift[1]));
        let (x, y) = (
            [a[0] + sx, a[1] + sx, a[2] + sx],
            [a[3] + sy, a[4] + sy, a[5] + sy],
        );
        // The box's u16 pairs; the high halves are below 2^15 (image sides at most 16384), so
        // the arithmetic shift is the logical one.
        let low = i32x8::splat(0xffff);
        let (mut bx0, mut by0, mut bx1, mut by1) =
            (b[1] & low, b[1] >> 16i32, b[2] & low, b[2] >> 16i32);
        if shift != [0, 0] {
            // A sample's plane: the box of the moved triangle's pixel centers (setup's box of
            // one sample at the center), within the box of all samples; a tighter box than all
            // samples' is fewer blocks.
            let c = pixel_box8(x, y, ([FIXED_HALF; 2], [FIXED_HALF; 2]));
            (bx0, by0) = (bx0.max(c[0]), by0.max(c[1]));
            (bx1, by1) = (bx1.min(c[2]), by1.min(c[3]));
        }
        let s = |v: usize| i32x8::splat(v as i32);
        let x_start = bx0.max(s(tile.x0));
        let y_start = by0.max(s(tile.y0));
        let x_end = bx1.min(s(tile.x0 + tile.w - 1));
        let y_end = by1.min(s(tile.y0 + tile.h - 1));
        let empty = x_start.simd_gt(x_end) | y_start.simd_gt(y_end);
        let extent = |v: [i32x8; 3]| v[0].max(v[1]).max(v[2]) - v[0].min(v[1]).min(v[2]);
        let limit = i32x8::splat(BLOCK_EXTENT);
        let small = !(extent(x).simd_gt(limit) | extent(y).simd_gt(limit));
        let (lo, hi) = (x_start - s(tile.x0), x_end - s(tile.x0));
        // `blocks(lo, hi)`'s first block: `n` blocks, moved left off the tile's right edge.
        let n = (hi - lo + i32x8::splat(LANES as i32)) >> 3;
        let first = lo.min(s(TILE_SIZE) - (n << 3));
        // `column_mask(first, lo, hi)`: the first block starts at most 7 columns left of `lo`
        // (`hi < TILE_SIZE` and the `n` blocks cover `lo..=hi`), so `0 <= lo - first < LANES`
        // and the shifts stay in range; lanes with an empty box get values nobody reads.
        let cast = wide::bytemuck::cast::<i32x8, u32x8>;
        let ff = i32x8::splat(0xff);
        let to = (hi - first).min(s(LANES - 1));
        let columns = (ff << cast(lo - first)) & (ff >> cast(s(LANES - 1) - to));
        let origin = |v: i32x8| v.round_float() * wide::f32x8::splat(1.0 / FIXED_ONE as f32);
        let shift = FIXED_ONE.trailing_zeros() as i32;
        let half = i32x8::splat(FIXED_HALF);
        let (cx, cy) = (
            ((first + s(tile.x0)) << shift) + half,
            (y_start << shift) + half,
        );
        let zero = i32x8::ZERO;
        let mut set = Self {
            small: 0,
            large: 0,
            at: [[0; LANES]; 3],
            step_x: [[0; LANES]; 3],
            step_y: [[0; LANES]; 3],
            y_start: y_start.to_array(),
            y_end: y_end.to_array(),
            first: first.to_array(),
            lo: lo.to_array(),
            hi: hi.to_array(),
            columns: cast(columns).to_array(),
            ox: origin(x[0]).to_array(),
            oy: origin(y[0]).to_array(),
        };
        for i in 0..3 {
            // `edge_terms` and `SmallEdges::new`, lane by lane.
            let j = (i + 1) % 3;
            let (dx, dy) = (x[j] - x[i], y[j] - y[i]);
            let top_left = dy.simd_lt(zero) | (dy.simd_eq(zero) & dx.simd_gt(zero));
            let bias = !top_left;
            set.at[i] = (dx * (cy - y[i]) - dy * (cx - x[i]) + bias).to_array();
            set.step_x[i] = ((zero - dy) << shift).to_array();
            set.step_y[i] = (dx << shift).to_array();
        }
        let bits = |m: i32x8| m.to_bitmask() as u8;
        set.small = bits(small & !empty);
        set.large = bits(!small & !empty);
        set
    }

    /// Lane `k`'s edges and span.
    #[inline(always)]
    fn lane(&self, k: usize) -> (SmallEdges, SmallSpan) {
        let pick = |v: &[[i32; LANES]; 3]| [v[0][k], v[1][k], v[2][k]];
        (
            SmallEdges {
                at: pick(&self.at),
                step_x: pick(&self.step_x),
                step_y: pick(&self.step_y),
            },
            SmallSpan {
                y_start: self.y_start[k],
                y_end: self.y_end[k],
                first: self.first[k] as usize,
                lo: self.lo[k] as usize,
                hi: self.hi[k] as usize,
                columns: self.columns[k] as u8,
            },
        )
    }

    /// Lane `k`'s depth plane origin.
    #[inline(always)]
    fn origin(&self, k: usize) -> [f32; 2] {
        [self.ox[k], self.oy[k]]
    }
}

/// One edge function `E(P) = (Xj - Xi)(Py - Yi) - (Yj - Yi)(Px - Xi)` at pixel centers,
/// biased by the fill rule so that a pixel is inside exactly when the value is `>= 0`.
#[derive(Clone, Copy)]
struct Edge {
    step_x: i64,
    step_y: i64,
    /// Biased value at the center of pixel (0, 0) of the image.
    origin: i64,
}

/// Edge `i` of a triangle (from vertex `i` to `i + 1`): its fixed-point deltas `(dx, dy)`
/// and the fill-rule bias (0 for a top or left edge, else -1) that makes "inside" exactly
/// `E >= 0`. Vertices lie within the guard band (`|x| < 2^23`), so the deltas fit i32.
#[inline(always)]
fn edge_terms(tri: &RasterTri, i: usize) -> (i32, i32, i32) {
    let j = (i + 1) % 3;
    let (dx, dy) = (tri.x[j] - tri.x[i], tri.y[j] - tri.y[i]);
    (dx, dy, if is_top_left(dx, dy) { 0 } else { -1 })
}

impl Edge {
    fn new(tri: &RasterTri, i: usize) -> Self {
        let (xi, yi) = (i64::from(tri.x[i]), i64::from(tri.y[i]));
        let (dx, dy, bias) = edge_terms(tri, i);
        let (dx, dy, bias) = (i64::from(dx), i64::from(dy), i64::from(bias));
        let half = i64::from(FIXED_HALF);
        // E at P = (half, half), the center of pixel (0, 0); inside iff E > 0, or E == 0 on a
        // top-left edge; bias so that inside iff value >= 0.
        let e = dx * (half - yi) - dy * (half - xi);
        Self {
            step_x: -dy * i64::from(FIXED_ONE),
            step_y: dx * i64::from(FIXED_ONE),
            origin: e + bias,
        }
    }

    /// `1 / |step_x|` (0 for a horizontal edge), for estimating span ends without dividing.
    fn inv_step_x(&self) -> f64 {
        if self.step_x == 0 {
            0.0
        } else {
            1.0 / (self.step_x.abs() as f64)
        }
    }

    /// Narrows `[lo, hi]` to the pixels of row `y` where this edge is non-negative.
    ///
    /// The end is estimated in f64 (within one pixel: `|e0| < 2^52`) and then corrected with
    /// the exact integer edge function, which is cheaper than an i64 division per row.
    #[inline]
    fn clip_span(&self, inv_step_x: f64, y: i64, lo: &mut i64, hi: &mut i64) {
        let e0 = self.origin + self.step_y * y;
        let sx = self.step_x;
        let inside = |x: i64| e0 + sx * x >= 0;
        if sx > 0 {
            // e0 + sx x >= 0  <=>  x >= ceil(-e0 / sx)
            let mut x = (-(e0 as f64) * inv_step_x).ceil() as i64;
            while !inside(x) {
                x += 1;
            }
            while inside(x - 1) {
                x -= 1;
            }
            *lo = (*lo).max(x);
        } else if sx < 0 {
            // x <= floor(e0 / -sx)
            let mut x = ((e0 as f64) * inv_step_x).floor() as i64;
            while !inside(x) {
                x -= 1;
            }
            while inside(x + 1) {
                x += 1;
            }
            *hi = (*hi).min(x);
        } else if e0 < 0 {
            *hi = *lo - 1;
        }
    }
}

/// The three edge functions of a triangle within [`BLOCK_EXTENT`], in i32 relative to the
/// center of one pixel: the same integers as [`Edge`] (the same formula, exactly, without
/// overflow), without the i64 products.
struct SmallEdges {
    /// Biased values at the reference pixel.
    at: [i32; 3],
    /// Change per pixel to the right.
    step_x: [i32; 3],
    /// Change per pixel down.
    step_y: [i32; 3],
}

impl SmallEdges {
    /// The edges at the center of pixel `(px, py)`, which must lie within 73 pixels of every
    /// vertex (see [`BLOCK_EXTENT`]).
    #[inline(always)]
    fn new(tri: &RasterTri, px: i32, py: i32) -> Self {
        let (cx, cy) = (px * FIXED_ONE + FIXED_HALF, py * FIXED_ONE + FIXED_HALF);
        let mut e = Self {
            at: [0; 3],
            step_x: [0; 3],
            step_y: [0; 3],
        };
        for i in 0..3 {
            let (dx, dy, bias) = edge_terms(tri, i);
            e.at[i] = dx * (cy - tri.y[i]) - dy * (cx - tri.x[i]) + bias;
            e.step_x[i] = -dy * FIXED_ONE;
            e.step_y[i] = dx * FIXED_ONE;
        }
        e
    }
}

/// Largest extent (fixed point) of a triangle rasterized in 8-pixel blocks with i32 edge
/// functions: with every vertex difference at most 64 pixels (2^14 in 24.8) and every
/// evaluated pixel within 73 pixels of a vertex, `|E| <= 2 * 2^14 * 73 * 2^8 < 2^30`.
const BLOCK_EXTENT: i32 = 64 * FIXED_ONE;

/// Up to this many blocks per row, a triangle's blocks are all tested without branching on
/// their coverage (docs/decisions.md, D14).
const BRANCHLESS_BLOCKS: usize = 4;

/// The same for triangles of 5 to this many blocks per row, in a copy of their own (so that
/// the narrower ones keep their 4 hoisted column depths in registers); perf_10k's sphere
/// triangles are 6 or 7 blocks wide (docs/decisions.md, D15).
const WIDE_BRANCHLESS_BLOCKS: usize = 8;

/// `max - min` of three fixed-point coordinates.
#[inline]
fn extent(v: &[i32; 3]) -> i32 {
    v[0].max(v[1]).max(v[2]) - v[0].min(v[1]).min(v[2])
}

/// The starts of the fewest 8-pixel blocks that cover tile columns `lo..=hi` (`hi < TILE_SIZE`):
/// from `lo`, moved left where the last block would pass the tile's right edge. Unaligned, so
/// a 3-pixel triangle costs one block per row, not two.
#[inline(always)]
fn blocks(lo: usize, hi: usize) -> impl ExactSizeIterator<Item = usize> {
    let n = (hi + 1 - lo).div_ceil(LANES);
    let first = lo.min(TILE_SIZE.saturating_sub(n * LANES));
    (0..n).map(move |k| first + k * LANES)
}

/// Lanes `k` of the 8-pixel block starting at tile column `bx` with `lo <= bx + k <= hi`.
#[inline(always)]
fn column_mask(bx: usize, lo: usize, hi: usize) -> u8 {
    if hi < bx || lo >= bx + LANES {
        return 0;
    }
    let from = lo.saturating_sub(bx);
    let to = (hi - bx).min(LANES - 1);
    ((0xffu32 << from) & (0xffu32 >> (LANES - 1 - to))) as u8
}

/// What every path needs to write one triangle's fragments into the tile.
struct Target<'a> {
    tile: &'a TileRectPx,
    /// The tile's depth and id buffers ([`TileBuffers`]), as arrays: their pointers stay in
    /// registers across the blocks' stores.
    depth: &'a mut [f32; TILE_PIXELS],
    ids: &'a mut [u32; TILE_PIXELS],
    coverage: Option<&'a mut [u16]>,
    id: u32,
    /// Depth plane: `z = z_row(y) + zx ((x + 0.5) - ox)`, `z_row = z0 + zy ((y + 0.5) - oy)`.
    z0: f32,
    zx: f32,
    zy: f32,
    ox: f32,
    oy: f32,
}

impl<'a> Target<'a> {
    /// The target of triangle `tri` with id `id` in the tile's buffers.
    #[inline(always)]
    fn new(tile: &'a TileRectPx, tri: &RasterTri, id: u32, buf: &'a mut TileBuffers) -> Self {
        let origin = [tri.x[0], tri.y[0]].map(|c| c as f32 / FIXED_ONE as f32);
        Self::at(tile, tri, id, buf, origin)
    }

    /// [`Target::new`] with the depth plane's origin (vertex 0 in pixels) given.
    #[inline(always)]
    fn at(
        tile: &'a TileRectPx,
        tri: &RasterTri,
        id: u32,
        buf: &'a mut TileBuffers,
        [ox, oy]: [f32; 2],
    ) -> Self {
        let [z0, zx, zy] = tri.z;
        Self {
            tile,
            depth: &mut buf.depth,
            ids: &mut buf.id,
            coverage: buf.coverage.as_deref_mut(),
            id,
            z0,
            zx,
            zy,
            ox,
            oy,
        }
    }

    /// Depth-tests the lanes `mask` of tile row `y` (absolute), block at tile column `bx`.
    /// Every path computes a pixel's depth with this one formula, `depth_row(y) +
    /// depth_x(bx)`; the small-triangle paths hoist `depth_x` of their blocks out of the row
    /// loop, the large-triangle path `depth_row` out of the blocks (the same operations, so
    /// the same bits).
    #[inline(always)]
    fn block_mask<const COUNT: bool>(&mut self, y: i32, bx: usize, mask: Mask8) {
        let z = self.depth_row(y) + self.depth_x(bx);
        self.block_z::<COUNT>(y, bx, z, mask);
    }

    /// The depth plane's part that depends on the row: `z0 + zy (y + 0.5 - oy)`, broadcast.
    #[inline(always)]
    fn depth_row(&self, y: i32) -> F32x8 {
        F32x8::splat(self.z0 + self.zy * (y as f32 + 0.5 - self.oy))
    }

    /// The depth plane's part that depends on the column, at the 8 pixels of the block at
    /// tile column `bx`: `zx (x + 0.5 - ox)`.
    #[inline(always)]
    fn depth_x(&self, bx: usize) -> F32x8 {
        let x = (self.tile.x0 + bx) as f32;
        let xs = ((F32x8::splat(x) + lane_offsets()) + F32x8::splat(0.5)) - F32x8::splat(self.ox);
        F32x8::splat(self.zx) * xs
    }

    /// Depth-tests the lanes `mask` of tile row `y` (absolute), block at tile column `bx`,
    /// whose depths are `z`.
    #[inline(always)]
    fn block_z<const COUNT: bool>(&mut self, y: i32, bx: usize, z: F32x8, mask: Mask8) {
        let row = (y as usize - self.tile.y0) * TILE_SIZE + bx;
        if COUNT && let Some(c) = &mut self.coverage {
            let bits = mask.bits();
            for k in 0..LANES {
                if bits & (1 << k) != 0 {
                    c[row + k] = c[row + k].saturating_add(1);
                }
            }
        }
        depth_test8(self.depth, self.ids, row, z, self.id, mask);
    }
}

/// Rasterizes one triangle into the tile: depth test less, id and (with `COUNT`) coverage.
///
/// Two paths with the same coverage and depth per pixel: triangles up to 64 pixels
/// across (nearly all of a tessellated mesh) test 8-pixel blocks of their bounding box with
/// i32 edge functions, no per-pixel branch (and, up to 8 blocks per row, nearly all of them,
/// no branch on a block's coverage either: a masked depth test of an empty block writes
/// nothing, and costs less than a branch that goes a different way for each small triangle;
/// docs/decisions.md, D14, D15); larger ones get, per row, the exact span where all three
/// edge functions are non-negative, then full blocks with masked ends (unless the tile's part
/// of the box is entirely inside or entirely outside the triangle, tested at its four
/// corners).
#[inline(always)]
pub fn raster_triangle<const COUNT: bool>(
    tile: &TileRectPx,
    tri: &RasterTri,
    id: u32,
    buf: &mut TileBuffers,
) {
    let [bx0, by0, bx1, by1] = tri.bbox.map(i32::from);
    let x_start = bx0.max(tile.x0 as i32);
    let y_start = by0.max(tile.y0 as i32);
    let x_end = bx1.min((tile.x0 + tile.w) as i32 - 1);
    let y_end = by1.min((tile.y0 + tile.h) as i32 - 1);
    if x_start > x_end || y_start > y_end {
        return;
    }
    let mut target = Target::new(tile, tri, id, buf);
    // Tile columns of the clipped bounding box.
    let (lo, hi) = (x_start as usize - tile.x0, x_end as usize - tile.x0);
    if extent(&tri.x) <= BLOCK_EXTENT && extent(&tri.y) <= BLOCK_EXTENT {
        let first = blocks(lo, hi).next().unwrap_or(lo);
        let edges = SmallEdges::new(tri, (tile.x0 + first) as i32, y_start);
        let span = SmallSpan {
            y_start,
            y_end,
            first,
            lo,
            hi,
            columns: column_mask(first, lo, hi),
        };
        raster_small::<COUNT>(&mut target, &edges, &span);
        return;
    }
    let edges = [Edge::new(tri, 0), Edge::new(tri, 1), Edge::new(tri, 2)];
    // An edge function is affine, so over the (tile-clipped) box it is smallest at a corner:
    // if every corner is outside one edge, no pixel is covered; if every corner is inside
    // all three, every pixel is (a large triangle behind the scene, over most of its tiles).
    let mut inside_all = true;
    for e in &edges {
        let at = |x: i32, y: i32| e.origin + e.step_x * i64::from(x) + e.step_y * i64::from(y);
        let corners = [
            at(x_start, y_start),
            at(x_end, y_start),
            at(x_start, y_end),
            at(x_end, y_end),
        ];
        if corners.iter().all(|&v| v < 0) {
            return;
        }
        inside_all &= corners.iter().all(|&v| v >= 0);
    }
    let inv = edges.map(|e| e.inv_step_x());
    for y in y_start..=y_end {
        let (mut l, mut h) = (i64::from(x_start), i64::from(x_end));
        if !inside_all {
            for (e, inv) in edges.iter().zip(inv) {
                e.clip_span(inv, i64::from(y), &mut l, &mut h);
            }
        }
        if l > h {
            continue;
        }
        let (l, h) = (l as usize - tile.x0, h as usize - tile.x0);
        // The first and the last block hold the span's ends; those between are full (the
        // first starts at most 7 columns left of `l`, see `blocks`), so only the two ends
        // compute a column mask.
        let row_blocks = blocks(l, h);
        let n = row_blocks.len();
        let z_row = target.depth_row(y);
        for (k, bx) in row_blocks.enumerate() {
            let columns = if k == 0 || k + 1 == n {
                Mask8::from_bits(column_mask(bx, l, h))
            } else {
                Mask8::all_true()
            };
            target.block_z::<COUNT>(y, bx, z_row + target.depth_x(bx), columns);
        }
    }
}

/// Where a small triangle's blocks are: rows `y_start..=y_end` (absolute), tile columns
/// `lo..=hi` of its clipped box, whose first 8-pixel block starts at tile column `first`.
struct SmallSpan {
    y_start: i32,
    y_end: i32,
    first: usize,
    lo: usize,
    hi: usize,
    /// `column_mask(first, lo, hi)`: the first block's columns (its only block when
    /// `hi - lo < LANES`).
    columns: u8,
}

/// The small-triangle path of [`raster_triangle`], from its preamble: `edges` at the first
/// block of the first row.
#[inline(always)]
fn raster_small<const COUNT: bool>(target: &mut Target, edges: &SmallEdges, span: &SmallSpan) {
    let &SmallSpan {
        y_start,
        y_end,
        first,
        lo,
        hi,
        columns,
    } = span;
    // Edge values fit i32 here (see BLOCK_EXTENT): step them per block and per row.
    let step8 = EdgeBlock::delta(edges.step_x.map(|s| s * LANES as i32));
    let step_y = EdgeBlock::delta(edges.step_y);
    // The edges at the first block of the current row, as vectors: stepped by whole
    // vectors, and the coverage stays a vector mask to the depth test's store.
    let mut row = EdgeBlock::new(edges.at, edges.step_x);
    if hi - lo < LANES {
        // One block per row (most triangles of a finely tessellated mesh).
        let columns = Mask8::from_bits(columns);
        let z_x = target.depth_x(first);
        for y in y_start..=y_end {
            // No branch on the mask: an empty row's masked test writes nothing, and costs
            // less than the misprediction of a branch whose outcome differs per triangle
            // (docs/decisions.md, D14).
            let z = target.depth_row(y) + z_x;
            target.block_z::<COUNT>(y, first, z, row.covered() & columns);
            row.step(&step_y);
        }
        return;
    }
    let mut columns = [Mask8::all_false(); TILE_SIZE / LANES];
    let mut n = 0;
    for (m, bx) in columns.iter_mut().zip(blocks(lo, hi)) {
        *m = Mask8::from_bits(column_mask(bx, lo, hi));
        n += 1;
    }
    if n <= WIDE_BRANCHLESS_BLOCKS {
        let rows = (row, &step8, &step_y, &columns[..n]);
        if n <= BRANCHLESS_BLOCKS {
            branchless_rows::<COUNT, BRANCHLESS_BLOCKS>(target, span, rows);
        } else {
            branchless_rows::<COUNT, WIDE_BRANCHLESS_BLOCKS>(target, span, rows);
        }
        return;
    }
    // 9 blocks: only a box 65 pixel centers wide (a triangle exactly 64 pixels across).
    for y in y_start..=y_end {
        let mut e = row;
        // A row of a triangle is one span: after covered blocks, the first empty block
        // ends the row.
        let mut inside = false;
        for (k, &columns) in columns[..n].iter().enumerate() {
            let mask = e.covered() & columns;
            if mask.any() {
                target.block_mask::<COUNT>(y, first + k * LANES, mask);
                inside = true;
            } else if inside {
                break;
            }
            e.step(&step8);
        }
        row.step(&step_y);
    }
}

/// The narrow case of [`raster_small`]: every block of every row, unconditionally (as in its
/// one-block case), for `columns.len() <= B` blocks per row (`row`: the edges at the first
/// block of the first row, stepped by `step8` per block and `step_y` per row). Each block's
/// depth is `depth_row(y) + depth_x(bx)`, with `depth_x` of the `B` first blocks hoisted out
/// of the rows (the same operations as the other paths, so the same bits).
#[inline(always)]
fn branchless_rows<const COUNT: bool, const B: usize>(
    target: &mut Target,
    span: &SmallSpan,
    (mut row, step8, step_y, columns): (EdgeBlock, &[wide::i32x8; 3], &[wide::i32x8; 3], &[Mask8]),
) {
    let (first, y_start, y_end) = (span.first, span.y_start, span.y_end);
    let z_x: [F32x8; B] = std::array::from_fn(|k| target.depth_x(first + k * LANES));
    for y in y_start..=y_end {
        let mut e = row;
        let z_row = target.depth_row(y);
        for (k, (&columns, &z_x)) in columns.iter().zip(&z_x).enumerate() {
            let z = z_row + z_x;
            target.block_z::<COUNT>(y, first + k * LANES, z, e.covered() & columns);
            e.step(step8);
        }
        row.step(step_y);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::test_support::{xorshift, xorshift_i32};

    /// A counter-clockwise triangle `(x, y)` (fixed point; snapped to half pixels with
    /// `snap`, so that edges run through pixel centers, where the fill rule decides) with
    /// depth plane `z`, its box clipped to a `width` x `height` image: `None` when it has no
    /// area or its box no pixel center.
    fn test_triangle(
        [mut x, mut y]: [[i32; 3]; 2],
        snap: bool,
        z: [f32; 3],
        (width, height): (i32, i32),
    ) -> Option<RasterTri> {
        if snap {
            x = x.map(|v| v & !(FIXED_HALF - 1));
            y = y.map(|v| v & !(FIXED_HALF - 1));
        }
        let area2 = i64::from(x[1] - x[0]) * i64::from(y[2] - y[0])
            - i64::from(y[1] - y[0]) * i64::from(x[2] - x[0]);
        if area2 == 0 {
            return None;
        }
        if area2 < 0 {
            x.swap(1, 2);
            y.swap(1, 2);
        }
        let fixed = |v: i32| crate::pipeline::fixed::Fixed::from_pixels(v as f32 / 256.0).unwrap();
        let lo = |v: [i32; 3]| fixed(v[0].min(v[1]).min(v[2])).first_center_at_or_after();
        let hi = |v: [i32; 3]| fixed(v[0].max(v[1]).max(v[2])).last_center_at_or_before();
        let bbox = [
            lo(x).max(0),
            lo(y).max(0),
            hi(x).min(width - 1),
            hi(y).min(height - 1),
        ];
        (bbox[0] <= bbox[2] && bbox[1] <= bbox[3]).then(|| RasterTri {
            x,
            y,
            z,
            bbox: bbox.map(|v| v as u16),
            verts: [0; 3],
            face: 0,
            side: 0,
        })
    }

    /// The batched rasterization ([`raster_list`]: eight preambles at once) writes the same
    /// depths, ids and coverage counts as [`raster_triangle`] on each triangle in turn, for
    /// overlapping triangles of every size (sub-pixel to larger than the block path's limit),
    /// inside, across and outside a partial tile, in groups of eight and a partial last one.
    #[test]
    fn batched_raster_equals_one_triangle_at_a_time() {
        let (width, height) = (300, 356);
        let tile = TileRectPx {
            x0: 128,
            y0: 256,
            w: 128,
            h: 100,
        };
        let mut next = xorshift(0x853c_49e6_748f_ea9bu64);
        let mut tris = Vec::new();
        let mut sizes = [0usize; 3];
        while tris.len() < 301 {
            // Extents up to 2, 40 and 200 pixels, around a point near the tile.
            let reach = [2, 40, 200][tris.len() % 3] * FIXED_ONE;
            let (cx, cy) = (
                (100 + next(190)) * FIXED_ONE + next(FIXED_ONE as u32),
                (230 + next(150)) * FIXED_ONE + next(FIXED_ONE as u32),
            );
            let x = [0; 3].map(|_| cx + next(reach as u32 + 1) - reach / 2);
            let y = [0; 3].map(|_| cy + next(reach as u32 + 1) - reach / 2);
            let z = |v: i32| v as f32 / 1000.0;
            let z = [
                z(next(1000)),
                z(next(21) - 10) / 8.0,
                z(next(21) - 10) / 8.0,
            ];
            let Some(tri) = test_triangle([x, y], tris.len() % 4 < 2, z, (width, height)) else {
                continue;
            };
            sizes[usize::from(extent(&tri.x) > 8 * FIXED_ONE)
                + usize::from(extent(&tri.x) > BLOCK_EXTENT)] += 1;
            tris.push(tri);
        }
        assert!(sizes.iter().all(|&n| n > 30), "every size class: {sizes:?}");
        let list: Vec<u32> = (0..tris.len() as u32).collect();
        for count in [false, true] {
            let (mut batched, mut single) = (TileBuffers::new(count), TileBuffers::new(count));
            raster_list(&tile, 3, &tris, &list, &mut batched, [0, 0]);
            for (i, tri) in tris.iter().enumerate() {
                let id = triangle_id(3, i as u32);
                if count {
                    raster_triangle::<true>(&tile, tri, id, &mut single);
                } else {
                    raster_triangle::<false>(&tile, tri, id, &mut single);
                }
            }
            let drawn = single.id.iter().filter(|&&t| t != NO_TRIANGLE).count();
            assert!(drawn > TILE_PIXELS / 2, "{drawn} pixels drawn");
            assert_eq!(batched.id, single.id);
            assert_eq!(
                batched.depth.map(f32::to_bits),
                single.depth.map(f32::to_bits)
            );
            assert_eq!(batched.coverage, single.coverage);
        }
    }

    /// Every path of [`raster_triangle`] (one block per row, up to 4 and up to 8 blocks
    /// without branches, wider small triangles, large ones) writes exactly the pixels whose
    /// centers the i64 edge functions put inside, each with the one depth formula, on a tile
    /// that clips some of them.
    #[test]
    fn every_raster_path_draws_the_pixels_the_edge_functions_select() {
        let (width, height) = (500, 400);
        let tile = TileRectPx {
            x0: 256,
            y0: 128,
            w: 128,
            h: 110,
        };
        let mut next = xorshift(0x9e37_79b9_7f4a_7c15u64);
        // Triangles by blocks per row of the tile-clipped box: 1, 2-4, 5-8, 9, and large.
        let mut classes = [0usize; 5];
        let mut tested = 0;
        while tested < 1500 {
            let reach = [6, 30, 60, 64, 150][tested % 5] * FIXED_ONE;
            let (cx, cy) = (
                (250 + next(140)) * FIXED_ONE + next(FIXED_ONE as u32),
                (120 + next(125)) * FIXED_ONE + next(FIXED_ONE as u32),
            );
            let mut x = [0; 3].map(|_| cx + next(reach as u32 + 1) - reach / 2);
            let y = [0; 3].map(|_| cy + next(reach as u32 + 1) - reach / 2);
            if tested % 5 == 3 {
                // Exactly 64 pixels wide, from pixel center to pixel center inside the tile:
                // 65 centers, the one box a small triangle can have with 9 blocks per row.
                let left = (tile.x0 as i32 + next(60)) * FIXED_ONE + FIXED_HALF;
                x = [left, left + BLOCK_EXTENT, left + next(BLOCK_EXTENT as u32)];
            }
            let z = [
                0.2 + next(600) as f32 / 1000.0,
                (next(21) - 10) as f32 / 8000.0,
                (next(21) - 10) as f32 / 8000.0,
            ];
            let Some(tri) = test_triangle([x, y], tested % 3 == 0, z, (width, height)) else {
                continue;
            };
            let (x, y, bbox) = (tri.x, tri.y, tri.bbox.map(i32::from));
            let x_lo = bbox[0].max(tile.x0 as i32);
            let x_hi = bbox[2].min((tile.x0 + tile.w) as i32 - 1);
            if x_lo > x_hi
                || bbox[1].max(tile.y0 as i32) > bbox[3].min((tile.y0 + tile.h) as i32 - 1)
            {
                continue;
            }
            let blocks = (x_hi - x_lo) as usize / LANES + 1;
            let large = extent(&x) > BLOCK_EXTENT || extent(&y) > BLOCK_EXTENT;
            classes[match blocks {
                _ if large => 4,
                1 => 0,
                2..=BRANCHLESS_BLOCKS => 1,
                _ if blocks <= WIDE_BRANCHLESS_BLOCKS => 2,
                _ => 3,
            }] += 1;
            let mut buf = TileBuffers::new(false);
            buf.clear();
            raster_triangle::<false>(&tile, &tri, 7, &mut buf);
            let edges = [Edge::new(&tri, 0), Edge::new(&tri, 1), Edge::new(&tri, 2)];
            let [ox, oy] = [x[0], y[0]].map(|c| c as f32 / FIXED_ONE as f32);
            for ty in 0..TILE_SIZE {
                for tx in 0..TILE_SIZE {
                    let (px, py) = ((tile.x0 + tx) as i64, (tile.y0 + ty) as i64);
                    let inside = tx < tile.w
                        && ty < tile.h
                        && edges
                            .iter()
                            .all(|e| e.origin + e.step_x * px + e.step_y * py >= 0);
                    let i = ty * TILE_SIZE + tx;
                    let want_id = if inside { 7 } else { NO_TRIANGLE };
                    assert_eq!(buf.id[i], want_id, "pixel ({px}, {py}) of {tri:?}");
                    if inside {
                        let z_row = z[0] + z[2] * (py as f32 + 0.5 - oy);
                        let want = z_row + z[1] * ((px as f32 + 0.5) - ox);
                        assert_eq!(
                            buf.depth[i].to_bits(),
                            want.to_bits(),
                            "depth at ({px}, {py})"
                        );
                    }
                }
            }
            tested += 1;
        }
        assert!(classes.iter().all(|&n| n >= 40), "every class: {classes:?}");
    }

    /// The i32 edges of the block path are the i64 edges of the span path, at every pixel a
    /// block can evaluate, for triangles up to the block extent anywhere in a large image.
    #[test]
    fn small_edges_equal_the_i64_edges() {
        let mut next = xorshift_i32(0x2545_f491_4f6c_dd1d);
        for _ in 0..2000 {
            let (ox, oy) = (next(16000 * FIXED_ONE), next(16000 * FIXED_ONE));
            let x = [ox, ox + next(BLOCK_EXTENT + 1), ox + next(BLOCK_EXTENT + 1)];
            let y = [oy + next(BLOCK_EXTENT + 1), oy, oy + next(BLOCK_EXTENT + 1)];
            let tri = RasterTri {
                x,
                y,
                z: [0.0; 3],
                bbox: [0; 4],
                verts: [0; 3],
                face: 0,
                side: 0,
            };
            let (min_x, min_y) = (x.iter().min().unwrap() / FIXED_ONE, oy / FIXED_ONE);
            // The farthest reference a block can take: 8 pixels left of the bounding box.
            let (px, py) = (min_x - 8 + next(8), min_y + next(4));
            let small = SmallEdges::new(&tri, px, py);
            for i in 0..3 {
                let e = Edge::new(&tri, i);
                for (dx, dy) in [(0, 0), (72, 0), (0, 65), (72, 65), (next(72), next(65))] {
                    let want =
                        e.origin + e.step_x * i64::from(px + dx) + e.step_y * i64::from(py + dy);
                    let got = i64::from(small.at[i])
                        + i64::from(small.step_x[i]) * i64::from(dx)
                        + i64::from(small.step_y[i]) * i64::from(dy);
                    assert_eq!(got, want, "edge {i} of {tri:?} at +({dx}, {dy})");
                    assert!(want.abs() < 1 << 31, "i32 range");
                }
            }
        }
    }
}
