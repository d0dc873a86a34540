//! Per-tile rasterization into a tile-local depth buffer and triangle-id buffer, then the
//! attribute resolve that turns the visible triangle of each pixel into its surface data.
//!
//! Contract:
//! - Coverage is exact: integer edge functions of the fixed-point vertices, evaluated at
//!   pixel centers, with the top-left rule (a center exactly on an edge is inside only for a
//!   top or left edge). Shared edges are therefore drawn exactly once.
//! - Depth test "less" in f32, screen-linear depth in `[0, 1]`, cleared to 1 (the far plane).
//!   The triangle-id buffer remembers which triangle won each pixel; triangles arrive in
//!   submission order, so the first of two equal depths wins.
//! - Shading is deferred: only after every triangle of the tile is rasterized does
//!   [`resolve`] interpolate the attributes of the winning triangle, once per covered pixel,
//!   perspective-correctly, into a structure-of-arrays [`Surface`] that the shading kernel
//!   reads 8 pixels at a time. Overdraw costs a depth compare, never a shade.

use crate::bin::TILE_SIZE;
use crate::fixed::{FIXED_HALF, FIXED_ONE};
use crate::setup::{LOCAL_BITS, NO_TRIANGLE, RasterTri, SetupChunk, ShadeTri};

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
#[derive(Clone, Debug)]
pub struct TileBuffers {
    /// Depth, `1.0` where nothing was drawn.
    pub depth: Vec<f32>,
    /// Triangle id of the nearest fragment, [`NO_TRIANGLE`] where nothing was drawn.
    pub id: Vec<u32>,
    /// Debug coverage counts (every fragment inside a triangle, depth test or not), when
    /// enabled.
    pub coverage: Option<Vec<u16>>,
}

impl TileBuffers {
    /// Cleared buffers, with coverage counting if asked.
    #[must_use]
    pub fn new(count_coverage: bool) -> Self {
        Self {
            depth: vec![1.0; TILE_PIXELS],
            id: vec![NO_TRIANGLE; TILE_PIXELS],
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

/// Rasterizes every triangle binned into this tile, chunk after chunk, in order.
pub fn raster_tile(
    tile: &TileRectPx,
    tile_index: usize,
    chunks: &[SetupChunk],
    buf: &mut TileBuffers,
) {
    for (c, chunk) in chunks.iter().enumerate() {
        for &local in chunk.bins.tile(tile_index) {
            let tri = &chunk.raster[local as usize];
            let id = triangle_id(c, local);
            if buf.coverage.is_some() {
                raster_triangle::<true>(tile, tri, id, buf);
            } else {
                raster_triangle::<false>(tile, tri, id, buf);
            }
        }
    }
}

/// One edge function `E(P) = (Xj - Xi)(Py - Yi) - (Yj - Yi)(Px - Xi)`, biased by the fill
/// rule so that a pixel is inside exactly when the biased value is `>= 0`.
#[derive(Clone, Copy)]
struct Edge {
    step_x: i64,
    step_y: i64,
    /// Biased value at the center of pixel (0, 0) of the image.
    origin: i64,
}

impl Edge {
    fn new(tri: &RasterTri, i: usize) -> Self {
        let j = (i + 1) % 3;
        let (xi, yi) = (i64::from(tri.x[i]), i64::from(tri.y[i]));
        let (dx, dy) = (i64::from(tri.x[j]) - xi, i64::from(tri.y[j]) - yi);
        let half = i64::from(FIXED_HALF);
        // E at P = (half, half), the center of pixel (0, 0); inside iff E > 0, or E == 0 on a
        // top-left edge; bias so that inside iff value >= 0.
        let e = dx * (half - yi) - dy * (half - xi);
        let bias = if tri.top_left & (1 << i) != 0 { 0 } else { -1 };
        Self {
            step_x: -dy * i64::from(FIXED_ONE),
            step_y: dx * i64::from(FIXED_ONE),
            origin: e + bias,
        }
    }

    #[inline]
    fn at(&self, x: i64, y: i64) -> i64 {
        self.origin + self.step_x * x + self.step_y * y
    }
}

/// Rasterizes one triangle into the tile: depth test less, id and (with `COUNT`) coverage.
pub fn raster_triangle<const COUNT: bool>(
    tile: &TileRectPx,
    tri: &RasterTri,
    id: u32,
    buf: &mut TileBuffers,
) {
    let x_start = tri.bbox[0].max(tile.x0 as i32);
    let y_start = tri.bbox[1].max(tile.y0 as i32);
    let x_end = tri.bbox[2].min((tile.x0 + tile.w) as i32 - 1);
    let y_end = tri.bbox[3].min((tile.y0 + tile.h) as i32 - 1);
    if x_start > x_end || y_start > y_end {
        return;
    }
    let edges = [Edge::new(tri, 0), Edge::new(tri, 1), Edge::new(tri, 2)];
    let ox = tri.x[0] as f32 / FIXED_ONE as f32;
    let oy = tri.y[0] as f32 / FIXED_ONE as f32;
    let [z0, zx, zy] = tri.z;
    for y in y_start..=y_end {
        let row = (y as usize - tile.y0) * TILE_SIZE;
        let (xs, ys) = (i64::from(x_start), i64::from(y));
        let mut e = [
            edges[0].at(xs, ys),
            edges[1].at(xs, ys),
            edges[2].at(xs, ys),
        ];
        let z_row = z0 + zy * (y as f32 + 0.5 - oy);
        for x in x_start..=x_end {
            if (e[0] | e[1] | e[2]) >= 0 {
                let i = row + (x as usize - tile.x0);
                let z = z_row + zx * (x as f32 + 0.5 - ox);
                if COUNT && let Some(c) = &mut buf.coverage {
                    c[i] = c[i].saturating_add(1);
                }
                if z < buf.depth[i] {
                    buf.depth[i] = z;
                    buf.id[i] = id;
                }
            }
            e[0] += edges[0].step_x;
            e[1] += edges[1].step_x;
            e[2] += edges[2].step_x;
        }
    }
}

/// The visible surface of a tile's covered pixels, structure of arrays: for pixel `k`,
/// `index[k]` is its tile pixel index and `a`, `b` its interpolated attributes (world
/// position and unnormalized normal, or the color in `a`), `side` its object * 2 + back.
#[derive(Clone, Debug, Default)]
pub struct Surface {
    /// Tile pixel index `y * TILE_SIZE + x`.
    pub index: Vec<u16>,
    /// First attribute, per component.
    pub a: [Vec<f32>; 3],
    /// Second attribute, per component.
    pub b: [Vec<f32>; 3],
    /// Object * 2 + back face.
    pub side: Vec<u32>,
}

impl Surface {
    /// Empties it for the next tile, keeping the allocations.
    pub fn clear(&mut self) {
        self.index.clear();
        self.side.clear();
        for v in self.a.iter_mut().chain(self.b.iter_mut()) {
            v.clear();
        }
    }

    /// Number of covered pixels.
    #[must_use]
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// True when no pixel is covered.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    fn push(&mut self, index: u16, attr: [f32; 6], side: u32) {
        self.index.push(index);
        for c in 0..3 {
            self.a[c].push(attr[c]);
            self.b[c].push(attr[c + 3]);
        }
        self.side.push(side);
    }
}

/// The shading data of the triangle with id `id`.
#[inline]
#[must_use]
pub fn shade_tri(chunks: &[SetupChunk], id: u32) -> Option<&ShadeTri> {
    let (c, local) = split_id(id);
    chunks.get(c)?.shade.get(local)
}

/// Interpolates the visible triangle's attributes at every covered pixel of the tile.
pub fn resolve(tile: &TileRectPx, buf: &TileBuffers, chunks: &[SetupChunk], surface: &mut Surface) {
    surface.clear();
    for y in 0..tile.h {
        for x in 0..tile.w {
            let i = y * TILE_SIZE + x;
            let id = buf.id[i];
            if id == NO_TRIANGLE {
                continue;
            }
            let Some(t) = shade_tri(chunks, id) else {
                continue;
            };
            let px = (tile.x0 + x) as f32 + 0.5;
            let py = (tile.y0 + y) as f32 + 0.5;
            surface.push(i as u16, t.attributes_at(px, py), t.side);
        }
    }
}
