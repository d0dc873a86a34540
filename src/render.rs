//! The frame: scene -> vertex -> (vertex or face lighting) -> clip + setup + bin -> per-tile
//! raster + resolve + shade -> framebuffer.
//!
//! Contract: [`render`] runs on the current rayon pool (the caller picks the thread count
//! with `ThreadPool::install`); every parallel split is by fixed-size work items (vertex
//! chunks, triangle chunks, tiles) whose results are combined in a fixed order, so the image
//! is bit-identical for any number of threads. Tiles own disjoint pixels: each tile renders
//! into its own buffers and the results are copied into the framebuffer afterwards; no locks,
//! no unsafe.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use glam::Vec3;
use rayon::prelude::*;

use crate::bin::{TILE_SIZE, TileGrid};
use crate::camera::Viewport;
use crate::clip::{ClipVertex, GuardBand};
use crate::fixed::MAX_COORD;
use crate::framebuffer::{Framebuffer, quantize_rgb};
use crate::raster::{Surface, TILE_PIXELS, TileBuffers, TileRectPx, raster_tile, resolve};
use crate::scene::{Scene, ShadingMode};
use crate::setup::{
    Attributes, CHUNK_TRIANGLES, InputTriangle, SetupChunk, SetupContext, SetupStats, setup_chunk,
};
use crate::shade::{Kernel, ShadeContext};
use crate::vertex::{Vertices, transform};

/// How to render.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions<'a> {
    /// Which shading kernel.
    pub kernel: Kernel,
    /// Also count, per pixel, every fragment that passes coverage (debug; for tests).
    pub count_coverage: bool,
    /// Incremented once per finished tile, for progress display.
    pub progress: Option<&'a AtomicUsize>,
}

/// Time spent per stage. `vertex`, `setup` and `compose` are wall-clock; `raster` and
/// `shade` run interleaved inside the parallel tile loop and are CPU time summed over tiles,
/// with `tiles` the wall-clock time of that loop.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Vertex transform (and vertex/face lighting for Gouraud/flat).
    pub vertex: Duration,
    /// Clip, setup and binning.
    pub setup: Duration,
    /// Rasterization, summed over tiles.
    pub raster: Duration,
    /// Attribute resolve and shading, summed over tiles.
    pub shade: Duration,
    /// Wall-clock time of the parallel tile loop (raster + shade).
    pub tiles: Duration,
    /// Copying tiles into the framebuffer.
    pub compose: Duration,
    /// The whole frame.
    pub total: Duration,
}

/// What a frame did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderStats {
    /// Triangle counts from setup.
    pub setup: SetupStats,
    /// Pixels that were shaded (covered by some triangle; each shaded once).
    pub pixels_shaded: u64,
    /// Tiles in the frame.
    pub tiles: usize,
    /// Stage times.
    pub times: StageTimes,
}

/// A rendered frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The image.
    pub image: Framebuffer,
    /// Counters and times.
    pub stats: RenderStats,
    /// Per-pixel fragment counts (row-major), when asked for.
    pub coverage: Option<Vec<u16>>,
}

/// Everything the frame computes before tiles are rasterized: the input of the per-tile
/// stages, kept so that a single pixel can be re-derived (explain, overlays).
pub struct Prepared {
    /// Image size.
    pub viewport: Viewport,
    /// Tiles.
    pub grid: TileGrid,
    /// Transformed vertices.
    pub vertices: Vertices,
    /// Setup output, in triangle order.
    pub chunks: Vec<SetupChunk>,
    /// Shading context.
    pub shade: ShadeContext,
    /// Which shading mode.
    pub mode: ShadingMode,
}

/// First global triangle index of each object, plus the total.
fn triangle_starts(scene: &Scene) -> Vec<usize> {
    let mut starts = Vec::with_capacity(scene.objects.len() + 1);
    let mut total = 0;
    for o in &scene.objects {
        starts.push(total);
        total += o.mesh.triangle_count();
    }
    starts.push(total);
    starts
}

/// Runs the vertex stage and setup (everything before tiles), recording times.
pub fn prepare(scene: &Scene, kernel: Kernel, times: &mut StageTimes) -> Prepared {
    let viewport = Viewport {
        width: scene.image.width,
        height: scene.image.height,
    };
    let grid = TileGrid::new(viewport.width as usize, viewport.height as usize);
    let view_projection = scene.camera.projection(viewport.aspect()) * scene.camera.view();
    let shade = ShadeContext::new(
        scene.lighting(),
        scene.objects.iter().map(|o| o.materials).collect(),
        scene.image.srgb,
    );

    let t = Instant::now();
    let vertices = transform(scene, view_projection);
    let tri_starts = triangle_starts(scene);
    let two_sided = scene.model.two_sided;
    // Gouraud: light every vertex (front, and back when two-sided). Flat: light every face at
    // its centroid with its face normal.
    let (front, back): (Vec<Vec3>, Vec<Vec3>) = match scene.shading {
        ShadingMode::Phong => (Vec::new(), Vec::new()),
        ShadingMode::Gouraud => {
            let sides: Vec<u32> = (0..scene.objects.len())
                .flat_map(|o| {
                    let n = vertices.object_start[o + 1] - vertices.object_start[o];
                    std::iter::repeat_n(o as u32 * 2, n)
                })
                .collect();
            light_both_sides(
                &shade,
                kernel,
                &vertices.world,
                &vertices.normal,
                &sides,
                two_sided,
            )
        }
        ShadingMode::Flat => {
            let mut centroid = Vec::with_capacity(tri_starts[scene.objects.len()]);
            let mut normal = Vec::with_capacity(centroid.capacity());
            let mut sides = Vec::with_capacity(centroid.capacity());
            for (o, object) in scene.objects.iter().enumerate() {
                let base = vertices.object_start[o];
                let mirror = object.transform.matrix().determinant() < 0.0;
                for tri in &object.mesh.triangles {
                    let w = tri.map(|i| vertices.world[base + i as usize]);
                    centroid.push((w[0] + w[1] + w[2]) / 3.0);
                    // The object-space winding's normal, carried through the normal matrix:
                    // the world cross product, flipped back if the transform mirrors.
                    let n = (w[1] - w[0]).cross(w[2] - w[0]).normalize_or_zero();
                    normal.push(if mirror { -n } else { n });
                    sides.push(o as u32 * 2);
                }
            }
            light_both_sides(&shade, kernel, &centroid, &normal, &sides, two_sided)
        }
    };
    times.vertex = t.elapsed();

    let t = Instant::now();
    let ctx = SetupContext {
        viewport,
        guard: GuardBand::for_viewport(viewport.width, viewport.height, MAX_COORD),
        cull: scene.cull,
        attributes: match scene.shading {
            ShadingMode::Phong => Attributes::PositionNormal,
            ShadingMode::Gouraud | ShadingMode::Flat => Attributes::FrontBackColor,
        },
        grid,
    };
    let total = tri_starts[scene.objects.len()];
    let chunk_count = total.div_ceil(CHUNK_TRIANGLES);
    let mode = scene.shading;
    let chunks: Vec<SetupChunk> = (0..chunk_count)
        .into_par_iter()
        .map(|c| {
            let range = c * CHUNK_TRIANGLES..((c + 1) * CHUNK_TRIANGLES).min(total);
            let mut object = tri_starts.partition_point(|&s| s <= range.start) - 1;
            setup_chunk(&ctx, range, |t| {
                while t >= tri_starts[object + 1] {
                    object += 1;
                }
                let local = t - tri_starts[object];
                let tri = scene.objects[object].mesh.triangles[local];
                let base = vertices.object_start[object];
                let v = tri.map(|i| {
                    let g = base + i as usize;
                    let (a, b) = match mode {
                        ShadingMode::Phong => (vertices.world[g], vertices.normal[g]),
                        ShadingMode::Gouraud => (front[g], back[g]),
                        ShadingMode::Flat => (front[t], back[t]),
                    };
                    ClipVertex {
                        clip: vertices.clip[g],
                        a,
                        b,
                    }
                });
                InputTriangle {
                    v,
                    object: object as u32,
                }
            })
        })
        .collect();
    times.setup = t.elapsed();
    Prepared {
        viewport,
        grid,
        vertices,
        chunks,
        shade,
        mode,
    }
}

/// Front colors, and back colors (the same as the front when lighting is one-sided).
fn light_both_sides(
    shade: &ShadeContext,
    kernel: Kernel,
    p: &[Vec3],
    n: &[Vec3],
    front_sides: &[u32],
    two_sided: bool,
) -> (Vec<Vec3>, Vec<Vec3>) {
    const CH: usize = 4096;
    let light = |sides: &[u32]| -> Vec<Vec3> {
        p.par_chunks(CH)
            .zip(n.par_chunks(CH))
            .zip(sides.par_chunks(CH))
            .flat_map_iter(|((p, n), s)| shade.light_points(kernel, p, n, s))
            .collect()
    };
    let front = light(front_sides);
    let back = if two_sided {
        let back_sides: Vec<u32> = front_sides.iter().map(|s| s | 1).collect();
        light(&back_sides)
    } else {
        front.clone()
    };
    (front, back)
}

/// One tile's output.
struct TileOut {
    rgb: Vec<[u8; 3]>,
    coverage: Option<Vec<u16>>,
    shaded: u64,
    raster: Duration,
    shade: Duration,
}

/// Per-thread scratch buffers, reused across tiles.
struct Scratch {
    buffers: TileBuffers,
    surface: Surface,
}

/// Renders one frame of `scene`.
#[must_use]
pub fn render(scene: &Scene, options: &RenderOptions) -> Frame {
    let start = Instant::now();
    let mut times = StageTimes::default();
    let prepared = prepare(scene, options.kernel, &mut times);
    let background = quantize_rgb(scene.image.background, scene.image.srgb);

    let t = Instant::now();
    let grid = prepared.grid;
    let tiles: Vec<TileOut> = (0..grid.len())
        .into_par_iter()
        .map_init(
            || Scratch {
                buffers: TileBuffers::new(options.count_coverage),
                surface: Surface::default(),
            },
            |scratch, t| {
                let out = render_tile(&prepared, t, scratch, background, options.kernel);
                if let Some(p) = options.progress {
                    p.fetch_add(1, Ordering::Relaxed);
                }
                out
            },
        )
        .collect();
    times.tiles = t.elapsed();

    let t = Instant::now();
    let (w, h) = (grid.width, grid.height);
    let mut image = Framebuffer::filled(w, h, background);
    let mut coverage = options.count_coverage.then(|| vec![0u16; w * h]);
    let mut pixels_shaded = 0;
    // Copy tile rows into image rows, one band of tiles per parallel item.
    let tiles_x = grid.tiles_x;
    image
        .pixels_mut()
        .par_chunks_mut(3 * w * TILE_SIZE)
        .enumerate()
        .for_each(|(ty, band)| {
            for tx in 0..tiles_x {
                let tile = &tiles[ty * tiles_x + tx];
                let (x0, _, tw, th) = grid.rect(ty * tiles_x + tx);
                for y in 0..th {
                    let row = &mut band[3 * (y * w + x0)..3 * (y * w + x0 + tw)];
                    for (x, px) in row.chunks_exact_mut(3).enumerate() {
                        px.copy_from_slice(&tile.rgb[y * TILE_SIZE + x]);
                    }
                }
            }
        });
    for (i, tile) in tiles.iter().enumerate() {
        pixels_shaded += tile.shaded;
        times.raster += tile.raster;
        times.shade += tile.shade;
        if let (Some(cov), Some(tc)) = (&mut coverage, &tile.coverage) {
            let (x0, y0, tw, th) = grid.rect(i);
            for y in 0..th {
                for x in 0..tw {
                    cov[(y0 + y) * w + x0 + x] = tc[y * TILE_SIZE + x];
                }
            }
        }
    }
    times.compose = t.elapsed();

    let mut setup = SetupStats::default();
    for c in &prepared.chunks {
        setup.add(&c.stats);
    }
    times.total = start.elapsed();
    Frame {
        image,
        stats: RenderStats {
            setup,
            pixels_shaded,
            tiles: grid.len(),
            times,
        },
        coverage,
    }
}

/// The pixel rectangle of tile `t`.
#[must_use]
pub fn tile_rect(grid: &TileGrid, t: usize) -> TileRectPx {
    let (x0, y0, w, h) = grid.rect(t);
    TileRectPx { x0, y0, w, h }
}

fn render_tile(
    prepared: &Prepared,
    t: usize,
    scratch: &mut Scratch,
    background: [u8; 3],
    kernel: Kernel,
) -> TileOut {
    let rect = tile_rect(&prepared.grid, t);
    let start = Instant::now();
    scratch.buffers.clear();
    raster_tile(&rect, t, &prepared.chunks, &mut scratch.buffers);
    let raster = start.elapsed();

    let start = Instant::now();
    resolve(
        &rect,
        &scratch.buffers,
        &prepared.chunks,
        &mut scratch.surface,
    );
    let mut rgb = vec![background; TILE_PIXELS];
    match prepared.mode {
        ShadingMode::Phong => prepared
            .shade
            .shade_surface(kernel, &scratch.surface, &mut rgb),
        ShadingMode::Gouraud | ShadingMode::Flat => {
            prepared.shade.write_colors(&scratch.surface, &mut rgb)
        }
    }
    let shade = start.elapsed();
    TileOut {
        rgb,
        coverage: scratch.buffers.coverage.clone(),
        shaded: scratch.surface.len() as u64,
        raster,
        shade,
    }
}
