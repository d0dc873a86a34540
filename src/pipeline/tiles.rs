//! Binning: which screen tiles each set-up triangle may touch.
//!
//! Contract: the screen is cut into square tiles of [`TILE_SIZE`] pixels (the last row and
//! column may be partial). Each triangle is listed in every tile its pixel bounding box
//! overlaps, in the order triangles were submitted, so that a tile sees its triangles in
//! drawing order (the depth test's tie rule depends on it). Bins are built per setup chunk
//! as compressed rows (a counting sort: offsets + items), so binning allocates two vectors per
//! chunk rather than one per tile; setup hands them over as runs of consecutive triangles per
//! tile ([`TileRuns`]), so the sort moves runs, not triangles.
//!
//! Tile size: 128 x 128, chosen by measurement (docs/decisions.md, D1). Fewer triangles
//! straddle tile borders than with 32 or 64, so fewer are binned and rasterized twice. A
//! tile's depth and triangle-id buffers (128 KiB) fit in L2, and a 1080p frame still has 135
//! tiles to share between the cores.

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
///
/// Aligned to its 8 bytes, so that [`TileRuns::push`] compares two in one 8-byte comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(8))]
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

/// A run of consecutive chunk-local triangles, `start..end`, binned into tile `tile`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    /// The tile (`u32::MAX`: none, for the builder's closed run).
    pub tile: u32,
    /// First triangle.
    pub start: u32,
    /// One past the last triangle.
    pub end: u32,
}

impl Run {
    const NONE: Self = Self {
        tile: u32::MAX,
        start: 0,
        end: 0,
    };
}

/// A rectangle of no tile (`x0 > x1`).
const NO_RECT: TileRect = TileRect {
    x0: 1,
    y0: 0,
    x1: 0,
    y1: 0,
};

/// Setup's side of binning: the tile rectangles of a chunk's triangles (chunk-local ids
/// `0, 1, 2, ...` in push order) as runs of consecutive triangles per tile.
///
/// Consecutive triangles of a mesh mostly fall in the same single tile, so a chunk of 8192
/// triangles makes a few hundred runs, and [`Bins::rebuild`] sorts those instead of every
/// triangle (docs/decisions.md, D9). A triangle over several tiles extends the open run if
/// that run's tile is among them, and gets a run of its own in each of the others.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TileRuns {
    /// Closed runs, each tile's in order of their triangles.
    runs: Vec<Run>,
    /// The run being extended ([`Run::NONE`] when there is none).
    open: Run,
    /// The rectangle of a triangle in the open run's tile alone (an empty one when there is
    /// no open run): most triangles have it, and one comparison extends the run.
    open_rect: TileRect,
    /// The id of the next triangle.
    next: u32,
    /// Tiles per row of the grid.
    tiles_x: u32,
}

impl Default for TileRuns {
    fn default() -> Self {
        Self {
            runs: Vec::new(),
            open: Run::NONE,
            open_rect: NO_RECT,
            next: 0,
            tiles_x: 0,
        }
    }
}

impl TileRuns {
    /// No triangle yet, for `grid`.
    #[must_use]
    pub fn new(grid: &TileGrid) -> Self {
        let mut runs = Self::default();
        runs.clear(grid);
        runs
    }

    /// No triangle yet, for `grid` (keeping the allocation).
    pub fn clear(&mut self, grid: &TileGrid) {
        self.runs.clear();
        self.open = Run::NONE;
        self.open_rect = NO_RECT;
        self.next = 0;
        self.tiles_x = grid.tiles_x as u32;
    }

    /// Bins the next triangle (id: the number pushed before it) into the tiles of `r`.
    #[inline(always)]
    pub fn push(&mut self, r: TileRect) {
        let i = self.next;
        self.next += 1;
        if r == self.open_rect {
            self.open.end = i + 1;
            return;
        }
        let tiles_x = self.tiles_x;
        let tile = |tx: u16, ty: u16| u32::from(ty) * tiles_x + u32::from(tx);
        if r.x0 == r.x1 && r.y0 == r.y1 {
            self.close();
            self.open = Run {
                tile: tile(r.x0, r.y0),
                start: i,
                end: i + 1,
            };
            self.open_rect = r;
            return;
        }
        let mut in_open = false;
        for ty in r.y0..=r.y1 {
            for tx in r.x0..=r.x1 {
                let t = tile(tx, ty);
                if t == self.open.tile {
                    in_open = true;
                } else if let Some(last) = self.runs.last_mut()
                    && last.tile == t
                    && last.end == i
                {
                    // Triangles along a tile border alternate between its two sides.
                    last.end = i + 1;
                } else {
                    self.runs.push(Run {
                        tile: t,
                        start: i,
                        end: i + 1,
                    });
                }
            }
        }
        if in_open {
            self.open.end = i + 1;
        } else {
            self.close();
        }
    }

    /// Closes the open run.
    fn close(&mut self) {
        if self.open.tile != Run::NONE.tile {
            self.runs.push(self.open);
        }
        self.open = Run::NONE;
        self.open_rect = NO_RECT;
    }

    /// Every run, the open one closed.
    pub fn finish(&mut self) -> &[Run] {
        self.close();
        &self.runs
    }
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
    /// Bins the triangles of `runs` (chunk-local ids) by tile.
    #[must_use]
    pub fn build(grid: &TileGrid, runs: &[Run]) -> Self {
        let mut b = Self::default();
        b.rebuild(grid, runs);
        b
    }

    /// [`Bins::build`] in place, reusing the allocations: a counting sort of the runs by
    /// tile (stable, so each tile keeps its runs in order), each run then written out as its
    /// ids.
    pub fn rebuild(&mut self, grid: &TileGrid, runs: &[Run]) {
        let counts = &mut self.offsets;
        counts.clear();
        counts.resize(grid.len() + 1, 0);
        // Counts, shifted by one (`counts[t + 1]` for tile `t`).
        for r in runs {
            counts[r.tile as usize + 1] += r.end - r.start;
        }
        for t in 1..counts.len() {
            counts[t] += counts[t - 1];
        }
        let fill = &mut self.fill;
        fill.clear();
        fill.extend_from_slice(counts);
        let items = &mut self.items;
        items.clear();
        items.resize(counts[grid.len()] as usize, 0);
        for r in runs {
            let slot = &mut fill[r.tile as usize];
            let (from, n) = (*slot as usize, (r.end - r.start) as usize);
            for (item, id) in items[from..from + n].iter_mut().zip(r.start..) {
                *item = id;
            }
            *slot += r.end - r.start;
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

const _: () = assert!(size_of::<TileRect>() == 8);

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

    /// The runs of triangles `0..rects.len()` with those tile rectangles, as setup builds
    /// them.
    fn runs_of(g: &TileGrid, rects: &[TileRect]) -> Vec<Run> {
        let mut runs = TileRuns::new(g);
        for &r in rects {
            runs.push(r);
        }
        runs.finish().to_vec()
    }

    /// The bins of triangles `0..rects.len()` with those tile rectangles.
    fn build(g: &TileGrid, rects: &[TileRect]) -> Bins {
        Bins::build(g, &runs_of(g, rects))
    }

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
        let b = build(&g, &rects);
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
        let runs = runs_of(&g, &rects);
        assert!(runs.len() < total, "{} runs", runs.len());
        assert!(runs.iter().all(|r| r.start < r.end), "{runs:?}");
    }

    /// A mesh's triangles in one tile make one run, even with triangles over a tile border
    /// among them; triangles along the border make one run on each side of it.
    #[test]
    fn runs_follow_a_mesh() {
        let g = TileGrid::new(2 * T, T);
        let t = |v: usize| v as i32;
        let inside = g.tiles_of([0, 0, 10, 10]);
        let border = g.tiles_of([t(T - 2), 0, t(T + 2), 10]);
        // 100 triangles in tile 0, every tenth over the border.
        let rects: Vec<_> = (0..100)
            .map(|i| if i % 10 == 9 { border } else { inside })
            .collect();
        let runs = runs_of(&g, &rects);
        assert_eq!(runs.len(), 11, "{runs:?}");
        assert_eq!(
            runs.last(),
            Some(&Run {
                tile: 0,
                start: 0,
                end: 100
            })
        );
        // Then 50 along the border, and 50 in tile 0 again.
        let rects: Vec<_> = (0..150)
            .map(|i| {
                if (100..150).contains(&i) {
                    border
                } else {
                    inside
                }
            })
            .collect();
        let runs = runs_of(&g, &rects);
        let (from, to) = (
            Run {
                tile: 0,
                start: 0,
                end: 150,
            },
            Run {
                tile: 1,
                start: 100,
                end: 150,
            },
        );
        assert_eq!(runs, [to, from]);
        let b = build(&g, &rects);
        assert_eq!(b.tile(0), (0..150).collect::<Vec<_>>());
        assert_eq!(b.tile(1), (100..150).collect::<Vec<_>>());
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
        let b = build(&g, &rects);
        assert_eq!(b.tile(0), &[0, 2]);
        assert_eq!(b.tile(1), &[0, 2]);
        assert_eq!(b.tile(2), &[2]);
        assert_eq!(b.tile(3), &[1, 2]);
        assert_eq!(b.len(), 7);
        assert!(b.tile(99).is_empty());
        let run = |tile, start, end| Run { tile, start, end };
        assert_eq!(
            runs_of(&g, &rects),
            [
                run(0, 0, 1),
                run(1, 0, 1),
                run(0, 2, 3),
                run(1, 2, 3),
                run(2, 2, 3),
                run(3, 1, 3)
            ]
        );
    }
}
