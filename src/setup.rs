//! Setup: once per triangle, after clipping: perspective divide, snapping to fixed point,
//! facing and culling, the edge functions' fill-rule bias, the depth plane and the
//! perspective-correct attribute planes; then binning.
//!
//! Contract:
//! - Screen positions are snapped to [`crate::fixed::Fixed`] (1/256 pixel). A triangle whose
//!   snapped area is zero, or with a non-finite vertex, is *degenerate*: skipped and counted.
//! - Facing: counter-clockwise in the image is front (see the crate's conventions). In the
//!   screen's y-down coordinates that is a negative `area2 = (x1-x0)(y2-y0) - (y1-y0)(x2-x0)`.
//!   Vertices are reordered so that the edge functions are positive inside.
//! - Planes are evaluated at pixel centers relative to vertex 0 (`dx = x + 0.5 - x0`):
//!   depth `z = z0 + zx dx + zy dy` (screen-linear), `1/w` and every attribute divided by `w`
//!   (perspective-correct: the attribute is `plane(a/w) / plane(1/w)`).
//! - Work is split into fixed-size chunks of input triangles; each chunk's output (triangles
//!   and bins) is independent, so the frame does not depend on the number of threads.

use std::ops::Range;

use glam::{Vec2, Vec4};

use crate::bin::{Bins, TileGrid, TileRect};
use crate::camera::Viewport;
use crate::clip::{ClipVertex, GuardBand, clip_triangle};
use crate::fixed::Fixed;
use crate::scene::Cull;

/// Input triangles per setup chunk.
pub const CHUNK_TRIANGLES: usize = 8192;
/// Bits of a triangle id that index within a chunk: a chunk outputs at most
/// `CHUNK_TRIANGLES * (MAX_CLIPPED - 2)` triangles.
pub const LOCAL_BITS: u32 = 17;
/// The id of "no triangle" in a tile's id buffer.
pub const NO_TRIANGLE: u32 = u32::MAX;

const _: () = assert!(CHUNK_TRIANGLES * (crate::clip::MAX_CLIPPED - 2) < 1 << LOCAL_BITS);

/// What rasterization needs of a triangle: compact, read once per covered tile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RasterTri {
    /// Fixed-point x of the vertices (1/256 px), ordered so that the edge functions are
    /// positive inside.
    pub x: [i32; 3],
    /// Fixed-point y of the vertices.
    pub y: [i32; 3],
    /// Bit `i` set when edge `i` (from vertex `i` to `i + 1`) is a top or left edge.
    pub top_left: u8,
    /// Depth plane `[z0, dz/dx, dz/dy]`, relative to vertex 0.
    pub z: [f32; 3],
    /// Pixel bounding box of the covered pixel centers, inclusive, clamped to the image:
    /// `[x0, y0, x1, y1]`.
    pub bbox: [i32; 4],
}

/// What shading needs of a triangle, read only for pixels where it is visible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadeTri {
    /// Screen position of vertex 0 in pixels: the origin of the planes.
    pub origin: Vec2,
    /// Plane of `1/w`: `[c, d/dx, d/dy]`.
    pub inv_w: [f32; 3],
    /// Planes of the attributes divided by `w`: world position (0..3) and normal (3..6) for
    /// per-pixel shading, the color (0..3) for Gouraud and flat.
    pub attr: [[f32; 3]; 6],
    /// Object index * 2, plus 1 for a back face.
    pub side: u32,
}

impl ShadeTri {
    /// Evaluates `1/w` and the six attribute planes at pixel center `(x, y)` (absolute
    /// screen pixels, centers at +0.5), returning the perspective-correct attributes.
    #[inline]
    #[must_use]
    pub fn attributes_at(&self, x: f32, y: f32) -> [f32; 6] {
        let (dx, dy) = (x - self.origin.x, y - self.origin.y);
        let plane = |p: &[f32; 3]| p[0] + p[1] * dx + p[2] * dy;
        let w = 1.0 / plane(&self.inv_w);
        self.attr.map(|a| plane(&a) * w)
    }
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
    /// Raster data, indexed by chunk-local triangle id.
    pub raster: Vec<RasterTri>,
    /// Shading data, same index.
    pub shade: Vec<ShadeTri>,
    /// Per-tile lists of chunk-local ids.
    pub bins: Bins,
    /// What happened.
    pub stats: SetupStats,
}

/// A triangle as setup receives it: three clip-space vertices with two attributes each
/// (world position and normal, or front and back color), and its object.
#[derive(Clone, Copy, Debug)]
pub struct InputTriangle {
    /// The vertices, in the mesh's winding.
    pub v: [ClipVertex; 3],
    /// The object it belongs to.
    pub object: u32,
}

/// Whether the attributes are (world position, normal) or (front color, back color).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attributes {
    /// Per-pixel lighting: both attributes are interpolated.
    PositionNormal,
    /// Gouraud or flat: the color of the visible side is interpolated.
    FrontBackColor,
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
    /// What the attributes mean.
    pub attributes: Attributes,
    /// The tile grid to bin into.
    pub grid: TileGrid,
}

/// Sets up the triangles `range` of the triangle source `fetch` (a global triangle index to
/// its input), producing one chunk.
pub fn setup_chunk(
    ctx: &SetupContext,
    range: Range<usize>,
    mut fetch: impl FnMut(usize) -> InputTriangle,
) -> SetupChunk {
    let mut out = SetupChunk {
        raster: Vec::with_capacity(range.len()),
        shade: Vec::with_capacity(range.len()),
        ..SetupChunk::default()
    };
    let mut rects: Vec<TileRect> = Vec::with_capacity(range.len());
    for t in range {
        out.stats.input += 1;
        let tri = fetch(t);
        let codes = tri.v.map(|v| ctx.guard.outcode(v.clip));
        if codes[0] & codes[1] & codes[2] != 0 {
            out.stats.outside += 1;
            continue;
        }
        let union = codes[0] | codes[1] | codes[2];
        if union == 0 {
            setup_one(ctx, &tri.v, tri.object, &mut out, &mut rects);
        } else {
            out.stats.clipped += 1;
            let poly = clip_triangle(tri.v, union, &ctx.guard);
            let verts = poly.vertices();
            if verts.is_empty() {
                out.stats.outside += 1;
            }
            for k in 1..verts.len().saturating_sub(1) {
                setup_one(
                    ctx,
                    &[verts[0], verts[k], verts[k + 1]],
                    tri.object,
                    &mut out,
                    &mut rects,
                );
            }
        }
    }
    out.bins = Bins::build(&ctx.grid, &rects);
    out
}

/// The fixed-point screen position of a clip-space vertex, with its screen depth and `1/w`.
struct Projected {
    x: Fixed,
    y: Fixed,
    z: f32,
    inv_w: f32,
}

fn project(viewport: &Viewport, c: Vec4) -> Option<Projected> {
    let inv_w = 1.0 / c.w;
    let s = viewport.to_screen(c.truncate() * inv_w);
    Some(Projected {
        x: Fixed::from_pixels(s.x)?,
        y: Fixed::from_pixels(s.y)?,
        z: s.z,
        inv_w,
    })
    .filter(|p| p.z.is_finite() && p.inv_w.is_finite())
}

/// A plane `[f0, df/dx, df/dy]` through values `f` at the three vertices, given the
/// barycentric gradients `(l1x, l1y, l2x, l2y)`.
#[inline]
fn plane(f: [f32; 3], g: [f32; 4]) -> [f32; 3] {
    let (d1, d2) = (f[1] - f[0], f[2] - f[0]);
    [f[0], d1 * g[0] + d2 * g[2], d1 * g[1] + d2 * g[3]]
}

fn setup_one(
    ctx: &SetupContext,
    v: &[ClipVertex; 3],
    object: u32,
    out: &mut SetupChunk,
    rects: &mut Vec<TileRect>,
) {
    let (Some(p0), Some(p1), Some(p2)) = (
        project(&ctx.viewport, v[0].clip),
        project(&ctx.viewport, v[1].clip),
        project(&ctx.viewport, v[2].clip),
    ) else {
        out.stats.degenerate += 1;
        return;
    };
    let mut p = [p0, p1, p2];
    let ex = |a: &Projected, b: &Projected| {
        (
            i64::from(b.x.raw()) - i64::from(a.x.raw()),
            i64::from(b.y.raw()) - i64::from(a.y.raw()),
        )
    };
    let (d1, d2) = (ex(&p[0], &p[1]), ex(&p[0], &p[2]));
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
    // Order the vertices so that area2 > 0 (edge functions positive inside).
    let mut order = [0usize, 1, 2];
    if front {
        p.swap(1, 2);
        order.swap(1, 2);
    }
    let xs = p.each_ref().map(|q| q.x.raw());
    let ys = p.each_ref().map(|q| q.y.raw());

    // Bounding box of covered pixel centers, clamped to the image.
    let (fx, fy) = (p.each_ref().map(|q| q.x), p.each_ref().map(|q| q.y));
    let lo = |f: [Fixed; 3]| f[0].min(f[1]).min(f[2]).first_center_at_or_after();
    let hi = |f: [Fixed; 3]| f[0].max(f[1]).max(f[2]).last_center_at_or_before();
    let (min_x, max_x, min_y, max_y) = (lo(fx), hi(fx), lo(fy), hi(fy));
    let bbox = [
        min_x.max(0),
        min_y.max(0),
        max_x.min(ctx.viewport.width as i32 - 1),
        max_y.min(ctx.viewport.height as i32 - 1),
    ];
    out.stats.drawn += 1;
    if bbox[0] > bbox[2] || bbox[1] > bbox[3] {
        return; // covers no pixel center on screen
    }

    // Top-left edges (area2 > 0 orientation, y down): top = horizontal going right,
    // left = going up.
    let mut top_left = 0u8;
    for i in 0..3 {
        let j = (i + 1) % 3;
        let (dx, dy) = (xs[j] - xs[i], ys[j] - ys[i]);
        if dy < 0 || (dy == 0 && dx > 0) {
            top_left |= 1 << i;
        }
    }

    // Barycentric gradients in pixels.
    let s = p
        .each_ref()
        .map(|q| Vec2::new(q.x.to_pixels(), q.y.to_pixels()));
    let (e1, e2) = (s[1] - s[0], s[2] - s[0]);
    let det = e1.x * e2.y - e2.x * e1.y;
    let g = [e2.y / det, -e2.x / det, -e1.y / det, e1.x / det];
    let z = plane([p[0].z, p[1].z, p[2].z], g);
    let iw = [p[0].inv_w, p[1].inv_w, p[2].inv_w];
    let inv_w = plane(iw, g);
    let vo = order.map(|i| &v[i]);
    let mut attr = [[0.0f32; 3]; 6];
    let side = object * 2 + u32::from(!front);
    match ctx.attributes {
        Attributes::PositionNormal => {
            for c in 0..3 {
                attr[c] = plane(
                    [vo[0].a[c] * iw[0], vo[1].a[c] * iw[1], vo[2].a[c] * iw[2]],
                    g,
                );
                attr[c + 3] = plane(
                    [vo[0].b[c] * iw[0], vo[1].b[c] * iw[1], vo[2].b[c] * iw[2]],
                    g,
                );
            }
        }
        Attributes::FrontBackColor => {
            let color = |k: usize| if front { vo[k].a } else { vo[k].b };
            let cs = [color(0), color(1), color(2)];
            for c in 0..3 {
                attr[c] = plane([cs[0][c] * iw[0], cs[1][c] * iw[1], cs[2][c] * iw[2]], g);
            }
        }
    }
    out.raster.push(RasterTri {
        x: xs,
        y: ys,
        top_left,
        z,
        bbox,
    });
    out.shade.push(ShadeTri {
        origin: s[0],
        inv_w,
        attr,
        side,
    });
    rects.push(ctx.grid.tiles_of(bbox));
}
