//! Setup: once per triangle, after clipping: snapping, facing and culling, the edge
//! functions' fill-rule bias and the depth plane; then binning. The attribute planes are set
//! up lazily, only for triangles that win a pixel ([`ShadeTri`]).
//!
//! Contract:
//! - Screen positions are snapped to [`crate::pipeline::fixed::Fixed`] (1/256 pixel) by the vertex
//!   stage. A triangle whose snapped area is zero, or with a non-finite vertex, is
//!   *degenerate*: skipped and counted.
//! - Facing: counter-clockwise in the image is front (see the crate's conventions). In the
//!   screen's y-down coordinates that is a negative `area2 = (x1-x0)(y2-y0) - (y1-y0)(x2-x0)`.
//!   Vertices are reordered so that the edge functions are positive inside.
//! - Planes are evaluated at pixel centers relative to vertex 0 (`dx = x + 0.5 - x0`):
//!   depth `z = z0 + zx dx + zy dy` (screen-linear), and for shading `1/w` and every attribute
//!   divided by `w` (perspective-correct: the attribute is `plane(a/w) / plane(1/w)`).
//! - A triangle that covers no pixel center is counted as drawn but not binned.
//! - A triangle of the side its input marks hidden ([`InputTriangle::hidden`]: the inner
//!   faces of a solid seen from outside) is skipped like a culled one and counted as hidden.
//! - Work is split into fixed-size chunks of input triangles; each chunk's output (triangles,
//!   clipped vertices and bins) is independent, so the frame does not depend on the number of
//!   threads.

use std::ops::Range;

use glam::{Vec2, Vec3, Vec4};

use crate::pipeline::clip::{ClipVertex, clip_triangle};
use crate::pipeline::fixed::{FIXED_HALF, FIXED_ONE, Fixed};
use crate::pipeline::samples::SamplePattern;
use crate::pipeline::tiles::{Bins, TileGrid, TileRuns};
use crate::pipeline::vertex::{ScreenVertex, Vertices, project};
use crate::pipeline::volume::GuardBand;
use crate::scene::Cull;
use crate::scene::camera::Viewport;

/// `a.map(f)` for the three vertices of a triangle, written out: the standard library's
/// array `map` goes through a drain guard that the optimizer does not always see through, and
/// on the per-triangle paths that costs copies (docs/decisions.md, D10).
#[inline(always)]
pub(crate) fn map3<T, U>(a: [T; 3], mut f: impl FnMut(T) -> U) -> [U; 3] {
    let [x, y, z] = a;
    [f(x), f(y), f(z)]
}

/// Input triangles per setup chunk.
pub const CHUNK_TRIANGLES: usize = 8192;
/// Bits of a triangle id that index within a chunk: a chunk outputs at most
/// `CHUNK_TRIANGLES * (MAX_CLIPPED - 2)` triangles.
pub const LOCAL_BITS: u32 = 17;
/// The id of "no triangle" in a tile's id buffer.
pub const NO_TRIANGLE: u32 = u32::MAX;
/// Marks a vertex reference as an index into the chunk's clipped vertices.
pub const EXTRA_VERTEX: u32 = 1 << 31;

const _: () = assert!(CHUNK_TRIANGLES * (crate::pipeline::clip::MAX_CLIPPED - 2) < 1 << LOCAL_BITS);

/// A set-up triangle: what rasterization needs, plus references to its vertices for the
/// lazy attribute setup.
///
/// Exactly one 64-byte cache line, aligned to one: the rasterizer and the resolve read one
/// line per triangle; at 76 bytes most would straddle two (docs/decisions.md, D40).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct RasterTri {
    /// Fixed-point x of the vertices (1/256 px), ordered so that the edge functions are
    /// positive inside.
    pub x: [i32; 3],
    /// Fixed-point y of the vertices.
    pub y: [i32; 3],
    /// Depth plane `[z0, dz/dx, dz/dy]`, relative to vertex 0.
    pub z: [f32; 3],
    /// Pixel bounding box of the covered pixel centers, inclusive, clamped to the image:
    /// `[x0, y0, x1, y1]` (image sides are at most 16384).
    pub bbox: [u16; 4],
    /// The vertices, in the order of `x` and `y`: a global vertex index, or
    /// `EXTRA_VERTEX | i` for the chunk's clipped vertex `i`.
    pub verts: [u32; 3],
    /// The input triangle this came from (global index over all objects).
    pub face: u32,
    /// Object index * 2, plus 1 for a back face.
    pub side: u32,
}

const _: () = assert!(size_of::<RasterTri>() == 64);

/// The vertex order that makes a triangle's edge functions positive inside: vertices 1 and
/// 2 swap for a front face (`area2 < 0`).
#[inline(always)]
fn edge_order(front: bool) -> [usize; 3] {
    if front { [0, 2, 1] } else { [0, 1, 2] }
}

/// Whether the edge from a vertex to the next, with fixed-point deltas `(dx, dy)`, is a top
/// or a left edge of a triangle whose edge functions are positive inside (y down): top is
/// horizontal going right, left is going up.
#[inline(always)]
#[must_use]
pub fn is_top_left(dx: i32, dy: i32) -> bool {
    dy < 0 || (dy == 0 && dx > 0)
}

impl RasterTri {
    /// A set-up triangle from its fixed-point vertices in edge order (`x`, `y`), its depth
    /// plane and its clamped box of pixel centers (non-negative), and the vertex references
    /// `verts` in the input triangle's order, reordered here as `x` and `y` were: vertices 1
    /// and 2 swap for a front face.
    #[inline(always)]
    fn set_up(
        x: [i32; 3],
        y: [i32; 3],
        z: [f32; 3],
        bbox: [i32; 4],
        verts: [u32; 3],
        front: bool,
        tri: &InputTriangle,
    ) -> Self {
        Self {
            x,
            y,
            z,
            bbox: bbox.map(|v| v as u16),
            verts: map3(edge_order(front), |i| verts[i]),
            face: tri.face,
            side: tri.object * 2 + u32::from(!front),
        }
    }

    /// This triangle moved by `shift` (fixed point), its box narrowed to the moved
    /// triangle's pixel centers (a sample's plane: see `raster_tile`).
    #[inline]
    #[must_use]
    pub fn shifted(&self, [dx, dy]: [i32; 2]) -> Self {
        let (x, y) = (self.x.map(|v| v + dx), self.y.map(|v| v + dy));
        // The moved triangle's pixel centers (the extent of one sample at the center).
        let c = pixel_box(x, y, ([FIXED_HALF; 2], [FIXED_HALF; 2]));
        let b = self.bbox.map(i32::from);
        // Empty boxes stay empty (`x0 > x1`) within `u16`.
        let bbox = [
            b[0].max(c[0]).min(b[2] + 1),
            b[1].max(c[1]).min(b[3] + 1),
            b[2].min(c[2]),
            b[3].min(c[3]),
        ];
        Self {
            x,
            y,
            bbox: bbox.map(|v| v.clamp(0, i32::from(u16::MAX)) as u16),
            ..*self
        }
    }

    /// True for a back face (clockwise on screen).
    #[must_use]
    pub fn is_back(&self) -> bool {
        self.side & 1 == 1
    }

    /// The object the triangle belongs to.
    #[must_use]
    pub fn object(&self) -> usize {
        (self.side / 2) as usize
    }
}

/// A vertex made by clipping: its `1/w` and its two attributes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtraVertex {
    /// `1 / w_clip`.
    pub inv_w: f32,
    /// First attribute (world position, or front color).
    pub a: Vec3,
    /// Second attribute (normal, or back color).
    pub b: Vec3,
}

/// Counters of what setup did with its input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SetupStats {
    /// Triangles read.
    pub input: u64,
    /// Triangles set up for rasterization (clipping may make several of one input).
    pub drawn: u64,
    /// Dropped by face culling.
    pub culled: u64,
    /// Skipped as faces that cannot be seen: the inner side of a solid seen from outside
    /// ([`InputTriangle::hidden`]), when face culling did not drop them already.
    pub hidden: u64,
    /// Entirely outside the view volume.
    pub outside: u64,
    /// Zero area after snapping, or non-finite.
    pub degenerate: u64,
    /// Inputs that were cut by a clipping plane.
    pub clipped: u64,
}

impl SetupStats {
    /// Adds another chunk's counters.
    pub fn add(&mut self, o: &Self) {
        self.input += o.input;
        self.drawn += o.drawn;
        self.culled += o.culled;
        self.hidden += o.hidden;
        self.outside += o.outside;
        self.degenerate += o.degenerate;
        self.clipped += o.clipped;
    }
}

/// One chunk's output.
#[derive(Clone, Debug, Default)]
pub struct SetupChunk {
    /// Set-up triangles, indexed by chunk-local triangle id.
    pub raster: Vec<RasterTri>,
    /// Vertices made by clipping.
    pub extra: Vec<ExtraVertex>,
    /// Per-tile lists of chunk-local ids.
    pub bins: Bins,
    /// What happened.
    pub stats: SetupStats,
    /// Scratch: the triangles' tiles as runs, kept for the next frame.
    runs: TileRuns,
}

/// A triangle as setup receives it.
#[derive(Clone, Copy, Debug)]
pub struct InputTriangle {
    /// Global vertex indices, in the mesh's winding.
    pub verts: [u32; 3],
    /// Global index of the triangle.
    pub face: u32,
    /// The object it belongs to.
    pub object: u32,
    /// The facing that cannot be seen and is skipped: for the faces of a solid whose
    /// surface lies beyond the near plane, the side its inner faces show on screen
    /// (`crate::pipeline::render` decides; [`Cull::None`] otherwise). Skipping them does not change
    /// the image, only the work: along any pixel's ray the solid's outer surface comes first.
    pub hidden: Cull,
}

/// [`Cull`] as bits: 1 drops back faces, 2 front faces ([`facing_bit`]).
#[inline(always)]
fn cull_bits(cull: Cull) -> i32 {
    match cull {
        Cull::None => 0,
        Cull::Back => 1,
        Cull::Front => 2,
    }
}

/// A triangle's facing as the bit [`cull_bits`] sets to drop it: 2 for a front face, 1 for a
/// back face ([`Facing8::new`] selects the same per lane).
#[inline(always)]
fn facing_bit(front: bool) -> i32 {
    if front { 2 } else { 1 }
}

/// Whether a triangle of facing `front` is dropped by face culling `cull`.
#[inline(always)]
fn drops(cull: Cull, front: bool) -> bool {
    cull_bits(cull) & facing_bit(front) != 0
}

/// Per-vertex data setup reads: the vertex stage's output and the two attributes that
/// clipping interpolates (world position and normal, or front and back color).
#[derive(Clone, Copy, Debug)]
pub struct VertexSource<'a> {
    /// The transformed vertices.
    pub vertices: &'a Vertices,
    /// First attribute per vertex.
    pub a: &'a [Vec3],
    /// Second attribute per vertex.
    pub b: &'a [Vec3],
}

/// Everything setup needs that is the same for every triangle.
#[derive(Clone, Copy, Debug)]
pub struct SetupContext {
    /// Image size.
    pub viewport: Viewport,
    /// Guard band of x/y clipping.
    pub guard: GuardBand,
    /// Face culling.
    pub cull: Cull,
    /// The tile grid to bin into.
    pub grid: TileGrid,
    /// The sample pattern's extent within a pixel ([`SamplePattern::extent`]): a triangle is
    /// binned for the pixels whose samples its box reaches.
    pub sample_extent: ([i32; 2], [i32; 2]),
}

impl SetupContext {
    /// The setup of a frame of `viewport`, binned into `grid`, sampled with `samples`.
    #[must_use]
    pub fn new(
        viewport: Viewport,
        guard: GuardBand,
        cull: Cull,
        grid: TileGrid,
        samples: SamplePattern,
    ) -> Self {
        Self {
            viewport,
            guard,
            cull,
            grid,
            sample_extent: samples.extent(),
        }
    }
}

/// Sets up the triangles `range` (global input indices, mapped to triangles by `fetch`),
/// producing one chunk.
pub fn setup_chunk(
    ctx: &SetupContext,
    src: &VertexSource,
    range: Range<usize>,
    fetch: impl FnMut(usize) -> InputTriangle,
) -> SetupChunk {
    let mut out = SetupChunk::default();
    setup_chunk_into(ctx, src, range, fetch, &mut out);
    out
}

/// [`setup_chunk`] into `out`, reusing its buffers from an earlier frame.
///
/// Input triangles are taken 8 at a time: those inside the guard band whose vertices lie
/// within [`BATCH_DELTA`] of each other (nearly all of a tessellated mesh) are set up together
/// in SIMD (`setup8_from`, the same operations as the one-triangle path, so the same bits), the
/// others one by one, and the results are emitted in submission order.
#[inline(always)]
pub fn setup_chunk_into(
    ctx: &SetupContext,
    src: &VertexSource,
    range: Range<usize>,
    mut fetch: impl FnMut(usize) -> InputTriangle,
    out: &mut SetupChunk,
) {
    out.raster.clear();
    out.extra.clear();
    let mut stats = SetupStats::default();
    let mut runs = std::mem::take(&mut out.runs);
    runs.clear(&ctx.grid);
    let vx = src.vertices;
    // The outcodes and screen positions cut to one length, so that a vertex whose outcode was
    // read needs no second bounds check (they have one length anyway: a vertex each).
    let len = vx.outcode.len().min(vx.screen.len());
    let (outcode, screen) = (&vx.outcode[..len], &vx.screen[..len]);
    let mut start = range.start;
    while start < range.end {
        let n = (range.end - start).min(BATCH);
        let mut batch = Batch::default();
        // Lanes inside the guard band (screen positions valid), and entirely outside; the
        // outcodes' union of each, for the clipper.
        let (mut inside, mut outside) = (0u8, 0u8);
        let mut unions = [0u8; BATCH];
        for (k, union) in unions.iter_mut().enumerate().take(n) {
            let tri = fetch(start + k);
            batch.set_input(k, &tri);
            let [i0, i1, i2] = map3(tri.verts, |i| i as usize);
            let codes = [outcode[i0], outcode[i1], outcode[i2]];
            *union = codes[0] | codes[1] | codes[2];
            if codes[0] & codes[1] & codes[2] != 0 {
                outside |= 1 << k;
            } else if *union == 0 {
                inside |= 1 << k;
                for (v, i) in [i0, i1, i2].into_iter().enumerate() {
                    let q = screen[i];
                    batch.x[v][k] = q.x.raw();
                    batch.y[v][k] = q.y.raw();
                    batch.z[v][k] = q.z;
                }
            }
        }
        let facing = Facing8::new(ctx, &batch);
        // Where solids are seen from outside, about half the batches: eight hidden faces,
        // passed before the rest of their setup (docs/decisions.md, D6).
        if n == BATCH && inside & facing.skipped_hidden() == u8::MAX {
            stats.input += BATCH as u64;
            stats.hidden += BATCH as u64;
            start += n;
            continue;
        }
        let set = setup8_from(ctx, &batch, &facing);
        // Most batches of a tessellated mesh: eight small triangles, all drawn and binned.
        if n == BATCH && inside & set.binned() == u8::MAX {
            stats.input += BATCH as u64;
            stats.drawn += BATCH as u64;
            set.emit_all(&mut out.raster, &mut runs, &ctx.grid);
            start += n;
            continue;
        }
        for (k, &union) in unions.iter().enumerate().take(n) {
            stats.input += 1;
            let bit = 1u8 << k;
            if outside & bit != 0 {
                stats.outside += 1;
            } else if inside & bit != 0 && set.small & bit != 0 {
                set.emit(k, &mut stats, &mut out.raster, &mut runs, &ctx.grid);
            } else if inside & bit != 0 {
                let tri = &batch.input(k);
                let [i0, i1, i2] = map3(tri.verts, |i| i as usize);
                let s = [screen[i0], screen[i1], screen[i2]];
                setup_one(
                    ctx,
                    &s,
                    tri.verts,
                    tri,
                    &mut stats,
                    &mut out.raster,
                    &mut runs,
                );
            } else {
                let tri = &batch.input(k);
                clip_and_setup(ctx, src, tri, union, &mut stats, out, &mut runs);
            }
        }
        start += n;
    }
    out.stats = stats;
    out.bins.rebuild(&ctx.grid, runs.finish());
    out.runs = runs;
}

/// Triangles set up together.
const BATCH: usize = 8;

/// How many set-up triangles ahead of the one being written its line is claimed.
const WRITE_AHEAD: usize = 32;

/// Bound (fixed point, exclusive) on the vertex differences of a triangle set up in the batch
/// path: 128 pixels, so that `area2`, a difference of two products below `2^30` each, is
/// exact in i32.
pub const BATCH_DELTA: i32 = 1 << 15;

/// Eight triangles' screen vertices, structure of arrays: `x[v][lane]`, and what their
/// set-up triangles carry from the input ([`InputTriangle`]).
#[derive(Clone, Copy, Debug, Default)]
struct Batch {
    x: [[i32; BATCH]; 3],
    y: [[i32; BATCH]; 3],
    z: [[f32; BATCH]; 3],
    verts: [[u32; BATCH]; 3],
    face: [u32; BATCH],
    object: [u32; BATCH],
    hidden: [Cull; BATCH],
}

impl Batch {
    /// Lane `k`'s input triangle, whose vertices are `verts` ([`InputTriangle::verts`]).
    #[inline(always)]
    fn set_input(&mut self, k: usize, tri: &InputTriangle) {
        for v in 0..3 {
            self.verts[v][k] = tri.verts[v];
        }
        self.face[k] = tri.face;
        self.object[k] = tri.object;
        self.hidden[k] = tri.hidden;
    }

    /// Lane `k`'s input triangle, as [`Batch::set_input`] stored it.
    #[inline(always)]
    fn input(&self, k: usize) -> InputTriangle {
        InputTriangle {
            verts: [0, 1, 2].map(|v| self.verts[v][k]),
            face: self.face[k],
            object: self.object[k],
            hidden: self.hidden[k],
        }
    }
}

/// What [`setup8_from`] found for eight triangles, per lane.
#[derive(Clone, Copy, Debug)]
struct Setup8 {
    /// Lanes within [`BATCH_DELTA`]: the other fields are valid for them.
    small: u8,
    /// Zero area.
    degenerate: u8,
    /// Dropped by face culling.
    culled: u8,
    /// Not culled but of the facing the input marks hidden.
    hidden: u8,
    /// Lanes whose bounding box holds a pixel center.
    covers: u8,
    /// The lanes' set-up triangles (valid where a lane is small, not degenerate nor culled,
    /// and covers a pixel center), built by transposing the lanes' fields.
    tris: [RasterTri; BATCH],
}

impl Setup8 {
    /// Lanes that [`Setup8::emit`] bins: small, neither degenerate, culled nor hidden, and
    /// covering a pixel center.
    #[inline(always)]
    fn binned(&self) -> u8 {
        self.small & !self.degenerate & !self.culled & !self.hidden & self.covers
    }

    /// Emits lane `k` (a small triangle) like [`setup_one`].
    #[inline(always)]
    fn emit(
        &self,
        k: usize,
        stats: &mut SetupStats,
        raster: &mut Vec<RasterTri>,
        runs: &mut TileRuns,
        grid: &TileGrid,
    ) {
        let bit = 1u8 << k;
        // The set-up triangles leave L2 (64 MB per 1M triangles): claim the line to be
        // written ahead, so the store does not wait for the line to be read in (where the
        // vector has the room: always from the second frame of a `Renderer` on;
        // docs/decisions.md, D3).
        if let Some(ahead) = raster.spare_capacity_mut().get(WRITE_AHEAD) {
            crate::simd::prefetch::prefetch_for_write(ahead);
        }
        if self.degenerate & bit != 0 {
            stats.degenerate += 1;
            return;
        }
        if self.culled & bit != 0 {
            stats.culled += 1;
            return;
        }
        if self.hidden & bit != 0 {
            stats.hidden += 1;
            return;
        }
        stats.drawn += 1;
        if self.covers & bit == 0 {
            return;
        }
        // The box is read before the copy: pushing first and boxing the copy costs more
        // instructions (docs/decisions.md, D8).
        let tri = &self.tris[k];
        runs.push(grid.tiles_of(tri.bbox.map(i32::from)));
        raster.push(*tri);
    }

    /// Emits all eight lanes, each small, drawn and covering a pixel center: what
    /// [`Setup8::emit`] does for each in turn, with one capacity check for the eight.
    #[inline(always)]
    fn emit_all(&self, raster: &mut Vec<RasterTri>, runs: &mut TileRuns, grid: &TileGrid) {
        if let Some(ahead) = raster
            .spare_capacity_mut()
            .get(WRITE_AHEAD..WRITE_AHEAD + BATCH)
        {
            for line in ahead {
                crate::simd::prefetch::prefetch_for_write(line);
            }
        }
        for tri in &self.tris {
            runs.push(grid.tiles_of(tri.bbox.map(i32::from)));
        }
        raster.extend_from_slice(&self.tris);
    }
}

/// A set-up triangle's 16 dwords in memory order, as two rows of eight: the inverse of
/// [`raster_tri_from_dwords`] (the raster transposes them into one vector per field).
#[inline(always)]
#[must_use]
pub(crate) fn raster_tri_to_dwords(t: &RasterTri) -> [[u32; BATCH]; 2] {
    let pair = |a: u16, b: u16| u32::from(a) | (u32::from(b) << 16);
    [
        [
            t.x[0] as u32,
            t.x[1] as u32,
            t.x[2] as u32,
            t.y[0] as u32,
            t.y[1] as u32,
            t.y[2] as u32,
            t.z[0].to_bits(),
            t.z[1].to_bits(),
        ],
        [
            t.z[2].to_bits(),
            pair(t.bbox[0], t.bbox[1]),
            pair(t.bbox[2], t.bbox[3]),
            t.verts[0],
            t.verts[1],
            t.verts[2],
            t.face,
            t.side,
        ],
    ]
}

/// A set-up triangle from its 16 dwords in memory order (see [`RasterTri`]'s fields).
#[inline(always)]
fn raster_tri_from_dwords(a: [u32; 8], b: [u32; 8]) -> RasterTri {
    RasterTri {
        x: [a[0] as i32, a[1] as i32, a[2] as i32],
        y: [a[3] as i32, a[4] as i32, a[5] as i32],
        z: [
            f32::from_bits(a[6]),
            f32::from_bits(a[7]),
            f32::from_bits(b[0]),
        ],
        bbox: [
            b[1] as u16,
            (b[1] >> 16) as u16,
            b[2] as u16,
            (b[2] >> 16) as u16,
        ],
        verts: [b[3], b[4], b[5]],
        face: b[6],
        side: b[7],
    }
}

/// The first part of [`setup8_from`]: eight triangles' vertices as vectors, which lanes are small
/// (within [`BATCH_DELTA`]) and their zero areas, facings, culling and hidden facings (lane
/// masks, all ones where true), enough to pass a batch of eight hidden faces without the rest.
struct Facing8 {
    x: [wide::i32x8; 3],
    y: [wide::i32x8; 3],
    small: wide::i32x8,
    degenerate: wide::i32x8,
    front: wide::i32x8,
    culled: wide::i32x8,
    hidden: wide::i32x8,
}

impl Facing8 {
    #[inline(always)]
    fn new(ctx: &SetupContext, b: &Batch) -> Self {
        use wide::i32x8;
        let (x, y) = (b.x.map(i32x8::new), b.y.map(i32x8::new));
        let d = |v: [i32x8; 3], i: usize| v[i] - v[0];
        let (d1x, d1y, d2x, d2y) = (d(x, 1), d(y, 1), d(x, 2), d(y, 2));
        let limit = i32x8::splat(BATCH_DELTA);
        let near = |v: i32x8| v.abs().simd_lt(limit);
        let small = near(d1x) & near(d1y) & near(d2x) & near(d2y);
        let area2 = d1x * d2y - d1y * d2x;
        let zero = i32x8::ZERO;
        let front = area2.simd_lt(zero);
        // Face culling, then the input's hidden facing: `drops` per lane.
        let facing = front.select(
            i32x8::splat(facing_bit(true)),
            i32x8::splat(facing_bit(false)),
        );
        let culled = !(facing & i32x8::splat(cull_bits(ctx.cull))).simd_eq(zero);
        let hidden = !(facing & i32x8::new(b.hidden.map(cull_bits))).simd_eq(zero) & !culled;
        Self {
            x,
            y,
            small,
            degenerate: area2.simd_eq(zero),
            front,
            culled,
            hidden,
        }
    }

    /// The lanes [`Setup8::emit`] would count as hidden and skip: small, not degenerate, not
    /// culled, and of the hidden facing.
    #[inline(always)]
    fn skipped_hidden(&self) -> u8 {
        (self.small & !self.degenerate & !self.culled & self.hidden).to_bitmask() as u8
    }
}

/// [`setup8_from`] with its first part computed here (for the tests).
#[cfg(test)]
fn setup8(ctx: &SetupContext, b: &Batch) -> Setup8 {
    setup8_from(ctx, b, &Facing8::new(ctx, b))
}

/// Sets up eight triangles at once, from their first part `f` ([`Facing8::new`] of the same
/// batch): the arithmetic of [`setup_one`] (the same operations in the same order, so the
/// same bits), for the lanes whose vertex differences are below [`BATCH_DELTA`]. Lanes with
/// other data compute garbage that `small` marks unused.
#[inline(always)]
fn setup8_from(ctx: &SetupContext, b: &Batch, f: &Facing8) -> Setup8 {
    use wide::{f32x8, i32x8};
    let bits = |m: i32x8| m.to_bitmask() as u8;
    let (x, y, front) = (f.x, f.y, f.front);
    let z = b.z.map(f32x8::new);
    let zero = i32x8::ZERO;
    // Edge order: vertices 1 and 2 swap for a front face.
    let x = [x[0], front.select(x[2], x[1]), front.select(x[1], x[2])];
    let y = [y[0], front.select(y[2], y[1]), front.select(y[1], y[2])];
    let fz = wide::bytemuck::cast::<i32x8, f32x8>(front);
    let z = [z[0], fz.select(z[2], z[1]), fz.select(z[1], z[2])];
    // Bounding box of the pixels with a sample inside the vertices' box (`sample_box`).
    let (w, h) = (
        ctx.viewport.width as i32 - 1,
        ctx.viewport.height as i32 - 1,
    );
    let pixels = pixel_box8(x, y, ctx.sample_extent);
    let bbox = [
        pixels[0].max(zero),
        pixels[1].max(zero),
        pixels[2].min(i32x8::splat(w)),
        pixels[3].min(i32x8::splat(h)),
    ];
    let empty = bbox[0].simd_gt(bbox[2]) | bbox[1].simd_gt(bbox[3]);
    // `barycentric_gradients` and `plane`, lane by lane.
    let scale = f32x8::splat(1.0 / FIXED_ONE as f32);
    let (px, py) = (
        x.map(|v| v.round_float() * scale),
        y.map(|v| v.round_float() * scale),
    );
    let (e1x, e1y, e2x, e2y) = (px[1] - px[0], py[1] - py[0], px[2] - px[0], py[2] - py[0]);
    let inv_det = f32x8::ONE / (e1x * e2y - e2x * e1y);
    let g = [e2y * inv_det, -e2x * inv_det, -e1y * inv_det, e1x * inv_det];
    let (dz1, dz2) = (z[1] - z[0], z[2] - z[0]);
    let zp = [z[0], dz1 * g[0] + dz2 * g[2], dz1 * g[1] + dz2 * g[3]];
    // The lanes' set-up triangles, field by field (`RasterTri::set_up`), then transposed
    // from one vector per field to one row of 16 dwords per triangle.
    let u = |v: i32x8| wide::bytemuck::cast::<i32x8, wide::u32x8>(v);
    let uf = |v: f32x8| wide::bytemuck::cast::<f32x8, wide::u32x8>(v);
    let iv = |v: [u32; BATCH]| wide::bytemuck::cast::<[u32; BATCH], i32x8>(v);
    let pair = |lo: i32x8, hi: i32x8| u(lo | (hi << 16));
    let verts = b.verts.map(iv);
    let back = !front & i32x8::splat(1);
    let fields_a = [
        u(x[0]),
        u(x[1]),
        u(x[2]),
        u(y[0]),
        u(y[1]),
        u(y[2]),
        uf(zp[0]),
        uf(zp[1]),
    ];
    let fields_b = [
        uf(zp[2]),
        pair(bbox[0], bbox[1]),
        pair(bbox[2], bbox[3]),
        u(verts[0]),
        u(front.select(verts[2], verts[1])),
        u(front.select(verts[1], verts[2])),
        u(iv(b.face)),
        u((iv(b.object) << 1) + back),
    ];
    let (rows_a, rows_b) = (
        wide::u32x8::transpose(fields_a),
        wide::u32x8::transpose(fields_b),
    );
    Setup8 {
        small: bits(f.small),
        degenerate: bits(f.degenerate),
        culled: bits(f.culled),
        hidden: bits(f.hidden),
        covers: !bits(empty),
        tris: std::array::from_fn(|k| {
            raster_tri_from_dwords(rows_a[k].to_array(), rows_b[k].to_array())
        }),
    }
}

/// Clips an input triangle that crosses a clipping plane (or has a non-finite vertex), whose
/// vertices' outcodes have the union `union`, and sets up the triangles of the clipped
/// polygon.
#[inline(never)]
fn clip_and_setup(
    ctx: &SetupContext,
    src: &VertexSource,
    tri: &InputTriangle,
    union: u8,
    stats: &mut SetupStats,
    out: &mut SetupChunk,
    runs: &mut TileRuns,
) {
    let vx = src.vertices;
    stats.clipped += 1;
    let cv = map3(tri.verts, |i| {
        let i = i as usize;
        ClipVertex {
            clip: vx.clip[i],
            a: src.a[i],
            b: src.b[i],
        }
    });
    // A NaN outcode (u8::MAX) clips everything away.
    let poly = clip_triangle(cv, union & 0b11_1111, &ctx.guard);
    let mut refs = Vec::with_capacity(poly.vertices().len());
    let mut screens = Vec::with_capacity(poly.vertices().len());
    for v in poly.vertices() {
        match project(&ctx.viewport, v.clip) {
            Some(s) => {
                refs.push(EXTRA_VERTEX | out.extra.len() as u32);
                out.extra.push(ExtraVertex {
                    inv_w: s.inv_w,
                    a: v.a,
                    b: v.b,
                });
                screens.push(s);
            }
            None => {
                refs.clear();
                break;
            }
        }
    }
    if refs.len() < 3 {
        if poly.vertices().is_empty() {
            stats.outside += 1;
        } else {
            stats.degenerate += 1;
        }
        return;
    }
    for k in 1..refs.len() - 1 {
        let s = [screens[0], screens[k], screens[k + 1]];
        setup_one(
            ctx,
            &s,
            [refs[0], refs[k], refs[k + 1]],
            tri,
            stats,
            &mut out.raster,
            runs,
        );
    }
}

/// A plane `[f0, df/dx, df/dy]` through values `f` at the three vertices, given the
/// barycentric gradients `(l1x, l1y, l2x, l2y)`.
#[inline]
fn plane(f: [f32; 3], g: [f32; 4]) -> [f32; 3] {
    let (d1, d2) = (f[1] - f[0], f[2] - f[0]);
    [f[0], d1 * g[0] + d2 * g[2], d1 * g[1] + d2 * g[3]]
}

/// Gradients of the screen-space barycentrics `l1`, `l2` of a triangle with pixel
/// positions `s`: `(dl1/dx, dl1/dy, dl2/dx, dl2/dy)`.
#[inline]
fn barycentric_gradients(s: [Vec2; 3]) -> [f32; 4] {
    let (e1, e2) = (s[1] - s[0], s[2] - s[0]);
    let inv_det = 1.0 / (e1.x * e2.y - e2.x * e1.y);
    [
        e2.y * inv_det,
        -e2.x * inv_det,
        -e1.y * inv_det,
        e1.x * inv_det,
    ]
}

/// The pixel position of a fixed-point vertex.
#[inline]
fn pixels(x: i32, y: i32) -> Vec2 {
    Vec2::new(x as f32, y as f32) * (1.0 / FIXED_ONE as f32)
}

/// The box of the pixels that have a sample inside the box of the fixed-point vertices
/// `x`, `y`, clamped to the image, inclusive (with one sample: the box of the covered pixel
/// centers, `Fixed::first_center_at_or_after` to `Fixed::last_center_at_or_before`). A
/// pixel `p` has a sample at or after `v` when `p one + s_hi >= v`, and one at or before `v`
/// when `p one + s_lo <= v`.
#[inline(always)]
fn sample_box(ctx: &SetupContext, x: [i32; 3], y: [i32; 3]) -> [i32; 4] {
    let b = pixel_box(x, y, ctx.sample_extent);
    [
        b[0].max(0),
        b[1].max(0),
        b[2].min(ctx.viewport.width as i32 - 1),
        b[3].min(ctx.viewport.height as i32 - 1),
    ]
}

/// [`pixel_box`] of eight triangles, one per lane: `-floor((s_hi - v) / one)` and
/// `floor((v - s_lo) / one)` with arithmetic shifts.
#[inline(always)]
pub(crate) fn pixel_box8(
    x: [wide::i32x8; 3],
    y: [wide::i32x8; 3],
    ([lo_x, lo_y], [hi_x, hi_y]): ([i32; 2], [i32; 2]),
) -> [wide::i32x8; 4] {
    use wide::i32x8;
    let shift = FIXED_ONE.trailing_zeros();
    let first = |v: [i32x8; 3], s: i32| -((i32x8::splat(s) - v[0].min(v[1]).min(v[2])) >> shift);
    let last = |v: [i32x8; 3], s: i32| (v[0].max(v[1]).max(v[2]) - i32x8::splat(s)) >> shift;
    [first(x, hi_x), first(y, hi_y), last(x, lo_x), last(y, lo_y)]
}

/// [`sample_box`] before clamping to the image: the pixels with a sample of the extent
/// `([lo_x, lo_y], [hi_x, hi_y])` inside the box of `x`, `y`.
#[inline(always)]
fn pixel_box(
    x: [i32; 3],
    y: [i32; 3],
    ([lo_x, lo_y], [hi_x, hi_y]): ([i32; 2], [i32; 2]),
) -> [i32; 4] {
    let first = |v: [i32; 3], s: i32| -(s - v[0].min(v[1]).min(v[2])).div_euclid(FIXED_ONE);
    let last = |v: [i32; 3], s: i32| (v[0].max(v[1]).max(v[2]) - s).div_euclid(FIXED_ONE);
    [first(x, hi_x), first(y, hi_y), last(x, lo_x), last(y, lo_y)]
}

#[inline(always)]
fn setup_one(
    ctx: &SetupContext,
    s: &[ScreenVertex; 3],
    verts: [u32; 3],
    tri: &InputTriangle,
    stats: &mut SetupStats,
    raster: &mut Vec<RasterTri>,
    runs: &mut TileRuns,
) {
    let (x, y) = (map3(*s, |q| q.x.raw()), map3(*s, |q| q.y.raw()));
    let d1 = (i64::from(x[1] - x[0]), i64::from(y[1] - y[0]));
    let d2 = (i64::from(x[2] - x[0]), i64::from(y[2] - y[0]));
    let area2 = d1.0 * d2.1 - d1.1 * d2.0;
    if area2 == 0 {
        stats.degenerate += 1;
        return;
    }
    let front = area2 < 0;
    if drops(ctx.cull, front) {
        stats.culled += 1;
        return;
    }
    if drops(tri.hidden, front) {
        stats.hidden += 1;
        return;
    }
    stats.drawn += 1;
    // Order the vertices so that area2 > 0 (edge functions positive inside).
    let v = map3(edge_order(front), |i| s[i]);
    let (fx, fy) = (map3(v, |q| q.x), map3(v, |q| q.y));
    let (xs, ys) = (map3(fx, Fixed::raw), map3(fy, Fixed::raw));

    let bbox = sample_box(ctx, xs, ys);
    if bbox[0] > bbox[2] || bbox[1] > bbox[3] {
        return; // covers no sample on screen
    }

    let g = barycentric_gradients([
        pixels(xs[0], ys[0]),
        pixels(xs[1], ys[1]),
        pixels(xs[2], ys[2]),
    ]);
    let z = plane(map3(v, |q| q.z), g);
    raster.push(RasterTri::set_up(xs, ys, z, bbox, verts, front, tri));
    runs.push(ctx.grid.tiles_of(bbox));
}

/// The data of one vertex that the attribute planes need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VertexAttributes {
    /// `1 / w_clip`.
    pub inv_w: f32,
    /// First attribute.
    pub a: Vec3,
    /// Second attribute.
    pub b: Vec3,
}

impl VertexSource<'_> {
    /// The attributes of a vertex reference of a triangle of `chunk`.
    ///
    /// Without `with_a` the first attribute is left zero and not read (per-pixel shading
    /// finds positions from the camera's rays instead: [`crate::scene::camera::EyeRays`]).
    #[inline(always)]
    #[must_use]
    pub fn attributes(&self, chunk: &SetupChunk, r: u32, with_a: bool) -> VertexAttributes {
        if r & EXTRA_VERTEX != 0 {
            let e = chunk.extra[(r & !EXTRA_VERTEX) as usize];
            VertexAttributes {
                inv_w: e.inv_w,
                a: if with_a { e.a } else { Vec3::ZERO },
                b: e.b,
            }
        } else {
            let i = r as usize;
            // Cut to one length: the vertex's index is checked once for both arrays.
            let n = self.vertices.screen.len().min(self.b.len());
            let (screen, b) = (&self.vertices.screen[..n], &self.b[..n]);
            VertexAttributes {
                inv_w: screen[i].inv_w,
                a: if with_a { self.a[i] } else { Vec3::ZERO },
                b: b[i],
            }
        }
    }
}

/// The perspective-correct attribute planes of a triangle, set up when it wins a pixel.
///
/// Each plane group holds four planes side by side, one per vector lane: `[0]` the values at
/// the origin, `[1]` their `d/dx`, `[2]` their `d/dy`. So the planes are set up with four-lane
/// vector arithmetic (the same operations per lane as one plane at a time, so the same bits),
/// and the resolve broadcasts any one coefficient from memory.
///
/// What per-pixel shading reads (`b`, `origin`, `side`) is the first 64-byte line; `a`
/// (Gouraud colors) is the second.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct ShadeTri {
    /// Planes of the second attribute divided by `w` (`b.xyz / w`) and, in lane 3, of `1/w`.
    pub b: [Vec4; 3],
    /// Screen position of vertex 0 in pixels: the origin of the planes.
    pub origin: Vec2,
    /// The triangle's side id ([`RasterTri::side`]), kept here so that the resolve of a
    /// cached triangle needs nothing else.
    pub side: u32,
    /// Planes of the first attribute divided by `w` (`a.xyz / w`, lane 3 zero); all zero
    /// when it was not set up (and, in a plane cache serving per-pixel shading, left as it
    /// was: nothing reads it there).
    pub a: [Vec4; 3],
}

const _: () = assert!(std::mem::offset_of!(ShadeTri, a) == 64 && size_of::<ShadeTri>() == 128);

/// The planes of four values per vertex at once (see [`plane`]).
#[inline(always)]
fn plane4(f: [Vec4; 3], g: [f32; 4]) -> [Vec4; 3] {
    let (d1, d2) = (f[1] - f[0], f[2] - f[0]);
    [f[0], d1 * g[0] + d2 * g[2], d1 * g[1] + d2 * g[3]]
}

impl ShadeTri {
    /// No triangle: every plane zero.
    pub const ZERO: Self = Self {
        b: [Vec4::ZERO; 3],
        a: [Vec4::ZERO; 3],
        origin: Vec2::ZERO,
        side: 0,
    };

    /// Sets up the planes of triangle `tri` whose vertices (in `tri`'s order) carry `v`.
    ///
    /// Without `with_a` the planes of the first attribute are left zero.
    #[inline(always)]
    #[must_use]
    pub fn new(tri: &RasterTri, v: [VertexAttributes; 3], with_a: bool) -> Self {
        let s = map3([0, 1, 2], |i| pixels(tri.x[i], tri.y[i]));
        let g = barycentric_gradients(s);
        let b = plane4(map3(v, |q| q.b.extend(1.0) * q.inv_w), g);
        let a = if with_a {
            plane4(map3(v, |q| q.a.extend(0.0) * q.inv_w), g)
        } else {
            [Vec4::ZERO; 3]
        };
        Self {
            b,
            a,
            origin: s[0],
            side: tri.side,
        }
    }

    /// Evaluates the planes at pixel center `(x, y)` (absolute screen pixels, centers at
    /// +0.5), returning the perspective-correct attributes `a` and `b`.
    #[inline]
    #[must_use]
    pub fn attributes_at(&self, x: f32, y: f32) -> (Vec3, Vec3) {
        let w = self.w_at(x, y);
        (
            self.planes_at(&self.a, x, y).truncate() * w,
            self.planes_at(&self.b, x, y).truncate() * w,
        )
    }

    /// The perspective-correct clip `w` at pixel center `(x, y)`: `1 / plane(1/w)`.
    #[inline]
    #[must_use]
    pub fn w_at(&self, x: f32, y: f32) -> f32 {
        1.0 / self.planes_at(&self.b, x, y).w
    }

    /// A plane group of this triangle at `(x, y)`.
    #[inline]
    fn planes_at(&self, p: &[Vec4; 3], x: f32, y: f32) -> Vec4 {
        let (dx, dy) = (x - self.origin.x, y - self.origin.y);
        p[0] + p[1] * dx + p[2] * dy
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::fixed::MAX_COORD;
    use crate::test_support::xorshift_i32;

    /// The dwords of a set-up triangle name its fields in memory order: written out and read
    /// back, every field survives, sign bits, NaN payloads and both halves of each box pair
    /// included.
    #[test]
    fn dwords_round_trip() {
        let tri = RasterTri {
            x: [-1, i32::MAX, 3],
            y: [4, i32::MIN, -6],
            z: [0.5, -0.0, f32::from_bits(0x7fc0_1234)],
            bbox: [1, u16::MAX, 16384, 7],
            verts: [EXTRA_VERTEX | 5, 8, 9],
            face: 10,
            side: 11,
        };
        let [a, b] = raster_tri_to_dwords(&tri);
        assert_eq!(&a[..3], &[u32::MAX, i32::MAX as u32, 3]);
        assert_eq!(b[1], 1 | (u32::from(u16::MAX) << 16));
        let back = raster_tri_from_dwords(a, b);
        assert_eq!(back.z.map(f32::to_bits), tri.z.map(f32::to_bits));
        assert_eq!((back.x, back.y, back.bbox), (tri.x, tri.y, tri.bbox));
        assert_eq!(
            (back.verts, back.face, back.side),
            (tri.verts, tri.face, tri.side)
        );
    }

    /// Four planes at once ([`plane4`]) are, lane by lane, the bits of one plane at a time
    /// ([`plane`]), for values and gradients of every magnitude and sign.
    #[test]
    fn four_planes_at_once_are_four_single_planes() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let m = (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
            m * 10f32.powi((state % 13) as i32 - 6)
        };
        for _ in 0..1000 {
            let f = [0; 3].map(|_| Vec4::new(next(), next(), next(), next()));
            let g = [next(), next(), next(), next()];
            let four = plane4(f, g);
            for lane in 0..4 {
                let one = plane([f[0][lane], f[1][lane], f[2][lane]], g);
                for k in 0..3 {
                    assert_eq!(four[k][lane].to_bits(), one[k].to_bits(), "{f:?} {g:?}");
                }
            }
        }
    }

    /// A triangle's planes give back each vertex's attributes and `w` at its own position,
    /// and perspective-correct values between them: at the screen centroid `(sum a/w) /
    /// (sum 1/w)`. Without the first attribute its planes stay zero.
    #[test]
    fn the_planes_interpolate_perspective_correctly() {
        let (px, py) = ([10.25f32, 70.5, 30.0], [5.0f32, 20.75, 60.5]);
        let fixed = |p: f32| (p * FIXED_ONE as f32) as i32;
        let tri = RasterTri {
            x: px.map(fixed),
            y: py.map(fixed),
            z: [0.0; 3],
            bbox: [0; 4],
            verts: [0, 1, 2],
            face: 0,
            side: 5,
        };
        let v = [
            (0.5, Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 0.0, 1.0)),
            (0.25, Vec3::new(-4.0, 0.5, 8.0), Vec3::new(1.0, 0.0, 0.0)),
            (0.125, Vec3::new(2.0, -6.0, 1.0), Vec3::new(0.0, -1.0, 0.5)),
        ]
        .map(|(inv_w, a, b)| VertexAttributes { inv_w, a, b });
        let close = |x: Vec3, y: Vec3| (x - y).length() <= 1e-5 * y.length().max(1.0);
        let planes = ShadeTri::new(&tri, v, true);
        assert_eq!(planes.side, 5);
        for (k, q) in v.iter().enumerate() {
            let (a, b) = planes.attributes_at(px[k], py[k]);
            assert!(close(a, q.a) && close(b, q.b), "vertex {k}: {a} {b}");
            assert!((planes.w_at(px[k], py[k]) * q.inv_w - 1.0).abs() < 1e-5);
        }
        let (cx, cy) = (px.iter().sum::<f32>() / 3.0, py.iter().sum::<f32>() / 3.0);
        let iw: f32 = v.iter().map(|q| q.inv_w).sum();
        let want_a = v.iter().map(|q| q.a * q.inv_w).sum::<Vec3>() / iw;
        let want_b = v.iter().map(|q| q.b * q.inv_w).sum::<Vec3>() / iw;
        let (a, b) = planes.attributes_at(cx, cy);
        assert!(
            close(a, want_a) && close(b, want_b),
            "{a} {want_a} {b} {want_b}"
        );
        let without = ShadeTri::new(&tri, v, false);
        assert_eq!((without.a, without.b), ([Vec4::ZERO; 3], planes.b));
        assert_eq!(without.attributes_at(cx, cy).0, Vec3::ZERO);
    }

    /// The batch path ([`setup8`] and `Setup8::emit`) sets up exactly what [`setup_one`] does,
    /// bit for bit, for every cull mode and every hidden facing (lanes of three objects, one
    /// per [`Cull`] value): both facings, zero areas, boxes off the image, and triangles at
    /// the batch's size limit (which go to the one-by-one path).
    #[test]
    fn the_batch_path_equals_the_one_triangle_path() {
        let mut next = xorshift_i32(0x9e37_79b9_7f4a_7c15);
        let viewport = Viewport {
            width: 300,
            height: 200,
        };
        let grid = TileGrid::new(300, 200);
        let mut batched_small = 0;
        let (mut hidden, mut culled, mut passed_hidden) = (0, 0, 0);
        // Lane k's input: three distinct vertices, its own face, an object other than 0, and
        // that object's hidden facing.
        let input = |k: usize| InputTriangle {
            verts: [3 * k as u32, 3 * k as u32 + 1, 3 * k as u32 + 2],
            face: k as u32,
            object: 1 + k as u32 % 3,
            hidden: [Cull::None, Cull::Back, Cull::Front][k % 3],
        };
        // Each cull mode, with one and with sixteen samples per pixel (the widest boxes).
        for (cull, n) in [
            (Cull::None, 1),
            (Cull::Back, 16),
            (Cull::Front, 1),
            (Cull::None, 16),
        ] {
            let ctx = SetupContext::new(
                viewport,
                GuardBand::for_viewport(300, 200, MAX_COORD),
                cull,
                grid,
                SamplePattern::new(n).unwrap(),
            );
            for _ in 0..400 {
                let mut batch = Batch::default();
                let mut screens = [[ScreenVertex::default(); 3]; BATCH];
                for (k, s) in screens.iter_mut().enumerate() {
                    // Around the image (and off it), up to 140 pixels across; every fourth
                    // triangle a line (zero area).
                    let (ox, oy) = (next(360 * 256) - 30 * 256, next(260 * 256) - 30 * 256);
                    let reach = if next(2) == 0 { 4 * 256 } else { 140 * 256 };
                    for v in 0..3 {
                        let (x, y) = if k % 4 == 3 && v == 2 {
                            (
                                2 * s[1].x.raw() - s[0].x.raw(),
                                2 * s[1].y.raw() - s[0].y.raw(),
                            )
                        } else {
                            (ox + next(reach), oy + next(reach))
                        };
                        s[v] = ScreenVertex {
                            x: Fixed::from_pixels(x as f32 / 256.0).unwrap(),
                            y: Fixed::from_pixels(y as f32 / 256.0).unwrap(),
                            z: next(1000) as f32 / 1000.0,
                            inv_w: 1.0,
                        };
                        batch.x[v][k] = s[v].x.raw();
                        batch.y[v][k] = s[v].y.raw();
                        batch.z[v][k] = s[v].z;
                    }
                    batch.set_input(k, &input(k));
                }
                let set = setup8(&ctx, &batch);
                // The lanes the chunk loop passes as hidden before the rest of `setup8`: the
                // one-triangle path counts each as hidden and sets up nothing.
                let passed = Facing8::new(&ctx, &batch).skipped_hidden();
                for (k, s) in screens.iter().enumerate() {
                    if passed & (1 << k) != 0 {
                        let tri = input(k);
                        let (mut stats, mut tris) = (SetupStats::default(), Vec::new());
                        let mut runs = TileRuns::new(&grid);
                        setup_one(&ctx, s, tri.verts, &tri, &mut stats, &mut tris, &mut runs);
                        let want = SetupStats {
                            hidden: 1,
                            ..SetupStats::default()
                        };
                        assert_eq!((stats, tris.len()), (want, 0));
                        passed_hidden += 1;
                    }
                }
                let (mut want, mut got) = (Vec::new(), Vec::new());
                let (mut want_runs, mut got_runs) = (TileRuns::new(&grid), TileRuns::new(&grid));
                let (mut want_stats, mut got_stats) =
                    (SetupStats::default(), SetupStats::default());
                for (k, s) in screens.iter().enumerate() {
                    let tri = input(k);
                    setup_one(
                        &ctx,
                        s,
                        tri.verts,
                        &tri,
                        &mut want_stats,
                        &mut want,
                        &mut want_runs,
                    );
                    if set.small & (1 << k) != 0 {
                        batched_small += 1;
                        set.emit(k, &mut got_stats, &mut got, &mut got_runs, &grid);
                    } else {
                        setup_one(
                            &ctx,
                            s,
                            tri.verts,
                            &tri,
                            &mut got_stats,
                            &mut got,
                            &mut got_runs,
                        );
                    }
                }
                assert_eq!(got, want);
                assert_eq!(got_runs, want_runs);
                assert_eq!(got_stats, want_stats);
                hidden += want_stats.hidden;
                culled += want_stats.culled;
            }
        }
        assert!(
            batched_small > 3 * 400 * BATCH / 3,
            "most lanes take the batch path"
        );
        assert!(
            hidden > 500 && culled > 500 && passed_hidden > 500,
            "{hidden} hidden ({passed_hidden} passed early), {culled} culled"
        );
    }

    /// `Setup8::emit_all`, the path of a batch whose eight lanes are all small, drawn and
    /// binned, appends the same set-up triangles, runs and (with the caller's counts) stats as
    /// `Setup8::emit` on each lane in turn, after earlier triangles in the same buffers: for
    /// batches inside one tile, across tile borders, and spread over the image.
    #[test]
    fn emitting_a_whole_batch_equals_emitting_each_lane() {
        let mut next = xorshift_i32(0x2545_f491_4f6c_dd1d);
        let grid = TileGrid::new(300, 200);
        let ctx = SetupContext::new(
            Viewport {
                width: 300,
                height: 200,
            },
            GuardBand::for_viewport(300, 200, MAX_COORD),
            Cull::None,
            grid,
            SamplePattern::SINGLE,
        );
        let mut whole = 0;
        for round in 0..600 {
            // A cluster of eight triangles a few pixels across: near one point (mostly
            // within one tile; near a border for some), or each anywhere on the image.
            let (cx, cy) = (next(290 * 256), next(190 * 256));
            let spread = round % 3 == 0;
            let mut batch = Batch::default();
            for k in 0..BATCH {
                let (ox, oy) = if spread {
                    (next(290 * 256), next(190 * 256))
                } else {
                    (cx + next(6 * 256), cy + next(6 * 256))
                };
                for v in 0..3 {
                    batch.x[v][k] = ox + next(4 * 256);
                    batch.y[v][k] = oy + next(4 * 256);
                    batch.z[v][k] = next(1000) as f32 / 1000.0;
                }
                batch.set_input(
                    k,
                    &InputTriangle {
                        verts: [3 * k as u32, 3 * k as u32 + 1, 3 * k as u32 + 2],
                        face: k as u32,
                        object: 1,
                        hidden: Cull::None,
                    },
                );
            }
            let set = setup8(&ctx, &batch);
            if set.binned() != u8::MAX {
                continue;
            }
            whole += 1;
            // Both start from the same earlier triangle (lane 0, emitted once).
            let (mut want, mut got) = (Vec::new(), Vec::new());
            let (mut want_runs, mut got_runs) = (TileRuns::new(&grid), TileRuns::new(&grid));
            let (mut want_stats, mut got_stats) = (SetupStats::default(), SetupStats::default());
            set.emit(0, &mut want_stats, &mut want, &mut want_runs, &grid);
            set.emit(0, &mut got_stats, &mut got, &mut got_runs, &grid);
            for k in 0..BATCH {
                set.emit(k, &mut want_stats, &mut want, &mut want_runs, &grid);
            }
            set.emit_all(&mut got, &mut got_runs, &grid);
            got_stats.drawn += BATCH as u64;
            assert_eq!(got, want);
            assert_eq!(got_runs.finish(), want_runs.finish());
            assert_eq!(got_stats, want_stats);
        }
        assert!(whole > 100, "{whole} whole batches");
    }
}
