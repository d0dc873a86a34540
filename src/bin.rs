//! Binning: which screen tiles each set-up triangle may touch.
//!
//! Contract: the screen is cut into square tiles of [`TILE_SIZE`] pixels (the last row and
//! column may be partial). Each triangle is listed in every tile its pixel bounding box
//! overlaps, in the order triangles were submitted, so that a tile sees its triangles in
//! drawing order (the depth test's tie rule depends on it). Bins are built per setup chunk
//! as compressed rows (a counting sort: offsets + items), so binning allocates two vectors per
//! chunk rather than one per tile.
//!
//! Tile size: 128 x 128, chosen by measurement (BENCHMARKS.md, "Tile size"): against 64 and
//! 32 it cut the rasterization time of the 1M-triangle frame by 14% and 29% (fewer triangles
//! straddle tile borders, so fewer are set up per tile and binned twice), and the whole
//! 1920x1080 frames on 2 threads by 0-7%; a tile's depth and triangle-id buffers (128 KiB)
//! stay in the 2 MiB L2, and a 1080p frame still has 135 tiles to share between the cores.

/// Tile side in pixels.
pub const TILE_SIZE: usize = 128;

/// The tiles of a `width x height` image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileGrid {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Tiles per row.
    pub tiles_x: usize,
    /// Tile rows.
    pub tiles_y: usize,
}

impl TileGrid {
    /// The grid covering an image.
    #[must_use]
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            tiles_x: width.div_ceil(TILE_SIZE),
            tiles_y: height.div_ceil(TILE_SIZE),
        }
    }

    /// Number of tiles.
    #[must_use]
    pub fn len(&self) -> usize {
        self.tiles_x * self.tiles_y
    }

    /// True for an empty image (never, for a validated scene).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The pixel rectangle of tile `t`: `(x0, y0, width, height)`.
    #[must_use]
    pub fn rect(&self, t: usize) -> (usize, usize, usize, usize) {
        let (tx, ty) = (t % self.tiles_x, t / self.tiles_x);
        let (x0, y0) = (tx * TILE_SIZE, ty * TILE_SIZE);
        (
            x0,
            y0,
            TILE_SIZE.min(self.width - x0),
            TILE_SIZE.min(self.height - y0),
        )
    }

    /// The inclusive range of tiles a pixel bounding box `[x0, x1] x [y0, y1]` (already
    /// clamped to the image) overlaps.
    #[must_use]
    pub fn tiles_of(&self, bbox: [i32; 4]) -> TileRect {
        let t = |v: i32| (v.max(0) as usize / TILE_SIZE) as u16;
        TileRect {
            x0: t(bbox[0]),
            y0: t(bbox[1]),
            x1: t(bbox[2]),
            y1: t(bbox[3]),
        }
    }
}

/// An inclusive rectangle of tiles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileRect {
    /// First tile column.
    pub x0: u16,
    /// First tile row.
    pub y0: u16,
    /// Last tile column.
    pub x1: u16,
    /// Last tile row.
    pub y1: u16,
}

/// Triangle lists per tile for one setup chunk, in submission order.
#[derive(Clone, Debug, Default)]
pub struct Bins {
    offsets: Vec<u32>,
    items: Vec<u32>,
    /// Scratch of the counting sort, kept for the next frame.
    fill: Vec<u32>,
}

impl Bins {
    /// Bins triangles `0..rects.len()` (chunk-local indices) by their tile rectangles.
    #[must_use]
    pub fn build(grid: &TileGrid, rects: &[TileRect]) -> Self {
        let mut b = Self::default();
        b.rebuild(grid, rects);
        b
    }

    /// [`Bins::build`] in place, reusing the allocations.
    ///
    /// Consecutive triangles of a mesh mostly fall in the same single tile, so both passes
    /// keep the current single tile's count (first pass) or next slot (second pass) in a
    /// register and write it back when the tile changes: a counter in memory, incremented by
    /// every triangle, made each increment wait for the one before (on the 1M-triangle frame
    /// binning took 5% of the time).
    pub fn rebuild(&mut self, grid: &TileGrid, rects: &[TileRect]) {
        let counts = &mut self.offsets;
        counts.clear();
        counts.resize(grid.len() + 1, 0);
        let single = |r: &TileRect| {
            (r.x0 == r.x1 && r.y0 == r.y1)
                .then(|| usize::from(r.y0) * grid.tiles_x + usize::from(r.x0))
        };
        // Pass 1: counts, shifted by one (`counts[t + 1]` for tile `t`).
        let (mut tile, mut run) = (0, 0);
        for r in rects {
            if let Some(t) = single(r) {
                if t != tile {
                    counts[tile + 1] += run;
                    (tile, run) = (t, 0);
                }
                run += 1;
                continue;
            }
            for ty in r.y0..=r.y1 {
                let row = usize::from(ty) * grid.tiles_x;
                for tx in r.x0..=r.x1 {
                    counts[row + usize::from(tx) + 1] += 1;
                }
            }
        }
        counts[tile + 1] += run;
        for t in 1..counts.len() {
            counts[t] += counts[t - 1];
        }
        let fill = &mut self.fill;
        fill.clear();
        fill.extend_from_slice(counts);
        let items = &mut self.items;
        items.clear();
        items.resize(counts[grid.len()] as usize, 0);
        // Pass 2: each triangle into its tiles' next slots, `fill[t]`.
        let (mut tile, mut slot) = (0, fill[0]);
        for (i, r) in rects.iter().enumerate() {
            if let Some(t) = single(r) {
                if t != tile {
                    fill[tile] = slot;
                    (tile, slot) = (t, fill[t]);
                }
                items[slot as usize] = i as u32;
                slot += 1;
                continue;
            }
            // The current tile's slot goes back to memory first: this triangle may be in it.
            fill[tile] = slot;
            for ty in r.y0..=r.y1 {
                let row = usize::from(ty) * grid.tiles_x;
                for tx in r.x0..=r.x1 {
                    let slot = &mut fill[row + usize::from(tx)];
                    items[*slot as usize] = i as u32;
                    *slot += 1;
                }
            }
            slot = fill[tile];
        }
    }

    /// The chunk-local triangle indices binned into tile `t`, in submission order.
    #[must_use]
    pub fn tile(&self, t: usize) -> &[u32] {
        match (self.offsets.get(t), self.offsets.get(t + 1)) {
            (Some(&a), Some(&b)) => &self.items[a as usize..b as usize],
            _ => &[],
        }
    }

    /// Total (triangle, tile) pairs.
    #[must_use]
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when no triangle was binned.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

const _: () = assert!(
    TILE_SIZE.is_multiple_of(8),
    "tiles hold whole 8-pixel SIMD rows"
);
const _: () = assert!(
    TILE_SIZE * TILE_SIZE <= u16::MAX as usize + 1,
    "pixel index fits u16"
);

#[cfg(test)]
mod tests {
    use super::*;

    const T: usize = TILE_SIZE;

    #[test]
    fn grid_covers_partial_tiles() {
        let g = TileGrid::new(2 * T + 2, T / 2);
        assert_eq!((g.tiles_x, g.tiles_y, g.len()), (3, 1, 3));
        assert_eq!(g.rect(2), (2 * T, 0, 2, T / 2));
    }

    /// Runs of triangles in one tile, interleaved with triangles over several tiles (which
    /// include the current run's tile or not), bin as the definition says: tile `t` lists,
    /// in order, every triangle whose rectangle holds `t`.
    #[test]
    fn bins_follow_the_definition_across_runs_and_multi_tile_triangles() {
        let g = TileGrid::new(5 * T + 3, 4 * T);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |m: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % m) as u16
        };
        let (tx, ty) = (g.tiles_x as u64, g.tiles_y as u64);
        let mut rects = Vec::new();
        let mut current = TileRect {
            x0: 0,
            y0: 0,
            x1: 0,
            y1: 0,
        };
        for _ in 0..3000 {
            match next(10) {
                // A new single tile, then the same one for a while.
                0 => {
                    let (x, y) = (next(tx), next(ty));
                    current = TileRect {
                        x0: x,
                        y0: y,
                        x1: x,
                        y1: y,
                    };
                }
                1 | 2 => {
                    let (x0, y0) = (next(tx), next(ty));
                    let (x1, y1) = (x0 + next(tx - u64::from(x0)), y0 + next(ty - u64::from(y0)));
                    rects.push(TileRect { x0, y0, x1, y1 });
                    continue;
                }
                _ => {}
            }
            rects.push(current);
        }
        let b = Bins::build(&g, &rects);
        let mut total = 0;
        for t in 0..g.len() {
            let (x, y) = ((t % g.tiles_x) as u16, (t / g.tiles_x) as u16);
            let want: Vec<u32> = (0..rects.len() as u32)
                .filter(|&i| {
                    let r = rects[i as usize];
                    (r.x0..=r.x1).contains(&x) && (r.y0..=r.y1).contains(&y)
                })
                .collect();
            assert_eq!(b.tile(t), want.as_slice(), "tile {t}");
            total += want.len();
        }
        assert_eq!(b.len(), total);
        assert!(total > rects.len(), "some triangles span several tiles");
    }

    #[test]
    fn bins_keep_submission_order() {
        let g = TileGrid::new(2 * T, 2 * T);
        let t = |v: usize| v as i32;
        let rects = [
            g.tiles_of([0, 0, t(T + T / 2), 10]), // tiles 0, 1
            g.tiles_of([t(T + 6), t(T + 6), t(T + 16), t(T + 16)]), // tile 3
            g.tiles_of([0, 0, t(2 * T - 1), t(2 * T - 1)]), // all
        ];
        let b = Bins::build(&g, &rects);
        assert_eq!(b.tile(0), &[0, 2]);
        assert_eq!(b.tile(1), &[0, 2]);
        assert_eq!(b.tile(2), &[2]);
        assert_eq!(b.tile(3), &[1, 2]);
        assert_eq!(b.len(), 7);
        assert!(b.tile(99).is_empty());
    }
}
