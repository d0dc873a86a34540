//! Setup: once per triangle, after clipping: snapping, facing and culling, the edge
//! functions' fill-rule bias and the depth plane; then binning. The attribute planes are set
//! up lazily, only for triangles that win a pixel ([`ShadeTri`]).
//!
//! Contract:
//! - Screen positions are snapped to [`crate::fixed::Fixed`] (1/256 pixel) by the vertex
//!   stage. A triangle whose snapped area is zero, or with a non-finite vertex, is
//!   *degenerate*: skipped and counted.
//! - Facing: counter-clockwise in the image is front (see the crate's conventions). In the
//!   screen's y-down coordinates that is a negative `area2 = (x1-x0)(y2-y0) - (y1-y0)(x2-x0)`.
//!   Vertices are reordered so that the edge functions are positive inside.
//! - Planes are evaluated at pixel centers relative to vertex 0 (`dx = x + 0.5 - x0`):
//!   depth `z = z0 + zx dx + zy dy` (screen-linear), and for shading `1/w` and every attribute
//!   divided by `w` (perspective-correct: the attribute is `plane(a/w) / plane(1/w)`).
//! - A triangle that covers no pixel center is counted as drawn but not binned.
//! - Work is split into fixed-size chunks of input triangles; each chunk's output (triangles,
//!   clipped vertices and bins) is independent, so the frame does not depend on the number of
//!   threads.

use std::ops::Range;

use glam::{Vec2, Vec3};

use crate::bin::{Bins, TileGrid, TileRect};
use crate::camera::Viewport;
use crate::clip::{ClipVertex, GuardBand, clip_triangle};
use crate::fixed::{FIXED_ONE, Fixed};
use crate::scene::Cull;
use crate::vertex::{ScreenVertex, Vertices, project};

/// `a.map(f)` for the three vertices of a triangle, written out: the standard library's
/// array `map` goes through a drain guard that the optimizer does not always see through, and
/// on the per-triangle paths that cost a fifth of a frame in copies.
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

const _: () = assert!(CHUNK_TRIANGLES * (crate::clip::MAX_CLIPPED - 2) < 1 << LOCAL_BITS);

/// A set-up triangle: what rasterization needs, plus references to its vertices for the
/// lazy attribute setup.
///
/// Exactly one 64-byte cache line, aligned to one: the rasterizer and the resolve read one
/// line per triangle (at 76 bytes, most triangles straddled two).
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

/// Whether the edge from a vertex to the next, with fixed-point deltas `(dx, dy)`, is a top
/// or a left edge of a triangle whose edge functions are positive inside (y down): top is
/// horizontal going right, left is going up.
#[inline(always)]
#[must_use]
pub fn is_top_left(dx: i32, dy: i32) -> bool {
    dy < 0 || (dy == 0 && dx > 0)
}

impl RasterTri {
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
    /// Scratch: the tile rectangle of each triangle, kept for the next frame.
    rects: Vec<TileRect>,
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
    out.stats = SetupStats::default();
    let mut rects = std::mem::take(&mut out.rects);
    rects.clear();
    let vx = src.vertices;
    for t in range {
        out.stats.input += 1;
        let tri = fetch(t);
        let [i0, i1, i2] = map3(tri.verts, |i| i as usize);
        let codes = [vx.outcode[i0], vx.outcode[i1], vx.outcode[i2]];
        if codes[0] & codes[1] & codes[2] != 0 {
            out.stats.outside += 1;
            continue;
        }
        let union = codes[0] | codes[1] | codes[2];
        if union == 0 {
            let s = [vx.screen[i0], vx.screen[i1], vx.screen[i2]];
            setup_one(ctx, &s, tri.verts, &tri, out, &mut rects);
            continue;
        }
        out.stats.clipped += 1;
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
                out.stats.outside += 1;
            } else {
                out.stats.degenerate += 1;
            }
            continue;
        }
        for k in 1..refs.len() - 1 {
            let s = [screens[0], screens[k], screens[k + 1]];
            setup_one(
                ctx,
                &s,
                [refs[0], refs[k], refs[k + 1]],
                &tri,
                out,
                &mut rects,
            );
        }
    }
    out.bins.rebuild(&ctx.grid, &rects);
    out.rects = rects;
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

#[inline(always)]
fn setup_one(
    ctx: &SetupContext,
    s: &[ScreenVertex; 3],
    verts: [u32; 3],
    tri: &InputTriangle,
    out: &mut SetupChunk,
    rects: &mut Vec<TileRect>,
) {
    let (x, y) = (map3(*s, |q| q.x.raw()), map3(*s, |q| q.y.raw()));
    let d1 = (i64::from(x[1] - x[0]), i64::from(y[1] - y[0]));
    let d2 = (i64::from(x[2] - x[0]), i64::from(y[2] - y[0]));
    let area2 = d1.0 * d2.1 - d1.1 * d2.0;
    if area2 == 0 {
        out.stats.degenerate += 1;
        return;
    }
    let front = area2 < 0;
    let culled = match ctx.cull {
        Cull::None => false,
        Cull::Back => !front,
        Cull::Front => front,
    };
    if culled {
        out.stats.culled += 1;
        return;
    }
    out.stats.drawn += 1;
    // Order the vertices so that area2 > 0 (edge functions positive inside).
    let order = if front { [0, 2, 1] } else { [0, 1, 2] };
    let v = map3(order, |i| s[i]);
    let (fx, fy) = (map3(v, |q| q.x), map3(v, |q| q.y));
    let (xs, ys) = (map3(fx, Fixed::raw), map3(fy, Fixed::raw));

    // Bounding box of covered pixel centers, clamped to the image.
    let lo = |f: [Fixed; 3]| f[0].min(f[1]).min(f[2]).first_center_at_or_after();
    let hi = |f: [Fixed; 3]| f[0].max(f[1]).max(f[2]).last_center_at_or_before();
    let bbox = [
        lo(fx).max(0),
        lo(fy).max(0),
        hi(fx).min(ctx.viewport.width as i32 - 1),
        hi(fy).min(ctx.viewport.height as i32 - 1),
    ];
    if bbox[0] > bbox[2] || bbox[1] > bbox[3] {
        return; // covers no pixel center on screen
    }

    let g = barycentric_gradients([
        pixels(xs[0], ys[0]),
        pixels(xs[1], ys[1]),
        pixels(xs[2], ys[2]),
    ]);
    out.raster.push(RasterTri {
        x: xs,
        y: ys,
        z: plane(map3(v, |q| q.z), g),
        bbox: bbox.map(|v| v as u16),
        verts: map3(order, |i| verts[i]),
        face: tri.face,
        side: tri.object * 2 + u32::from(!front),
    });
    rects.push(ctx.grid.tiles_of(bbox));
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
    /// finds positions from the camera's rays instead: [`crate::camera::EyeRays`]).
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
            VertexAttributes {
                inv_w: self.vertices.screen[i].inv_w,
                a: if with_a { self.a[i] } else { Vec3::ZERO },
                b: self.b[i],
            }
        }
    }
}

/// The perspective-correct attribute planes of a triangle, set up when it wins a pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadeTri {
    /// Screen position of vertex 0 in pixels: the origin of the planes.
    pub origin: Vec2,
    /// Plane of `1/w`: `[c, d/dx, d/dy]`.
    pub inv_w: [f32; 3],
    /// Planes of the six attribute components divided by `w` (`a.xyz`, `b.xyz`).
    pub attr: [[f32; 3]; 6],
}

impl ShadeTri {
    /// Sets up the planes of triangle `tri` whose vertices (in `tri`'s order) carry `v`.
    ///
    /// Without `with_a` the planes of the first attribute are left zero.
    #[inline(always)]
    #[must_use]
    pub fn new(tri: &RasterTri, v: [VertexAttributes; 3], with_a: bool) -> Self {
        let s = map3([0, 1, 2], |i| pixels(tri.x[i], tri.y[i]));
        let g = barycentric_gradients(s);
        let iw = map3(v, |q| q.inv_w);
        let mut attr = [[0.0f32; 3]; 6];
        for c in 0..3 {
            if with_a {
                attr[c] = plane([v[0].a[c] * iw[0], v[1].a[c] * iw[1], v[2].a[c] * iw[2]], g);
            }
            attr[c + 3] = plane([v[0].b[c] * iw[0], v[1].b[c] * iw[1], v[2].b[c] * iw[2]], g);
        }
        Self {
            origin: s[0],
            inv_w: plane(iw, g),
            attr,
        }
    }

    /// Evaluates the planes at pixel center `(x, y)` (absolute screen pixels, centers at
    /// +0.5), returning the perspective-correct attributes `a` and `b`.
    #[inline]
    #[must_use]
    pub fn attributes_at(&self, x: f32, y: f32) -> (Vec3, Vec3) {
        let w = self.w_at(x, y);
        let a = self.attr.map(|p| self.plane_at(&p, x, y) * w);
        (Vec3::new(a[0], a[1], a[2]), Vec3::new(a[3], a[4], a[5]))
    }

    /// The perspective-correct clip `w` at pixel center `(x, y)`: `1 / plane(1/w)`.
    #[inline]
    #[must_use]
    pub fn w_at(&self, x: f32, y: f32) -> f32 {
        1.0 / self.plane_at(&self.inv_w, x, y)
    }

    /// A plane of this triangle at `(x, y)`.
    #[inline]
    fn plane_at(&self, p: &[f32; 3], x: f32, y: f32) -> f32 {
        let (dx, dy) = (x - self.origin.x, y - self.origin.y);
        p[0] + p[1] * dx + p[2] * dy
    }
}
