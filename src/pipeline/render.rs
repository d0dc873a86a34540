//! The frame: scene -> vertex -> (vertex or face lighting) -> clip + setup + bin -> per-tile
//! raster + resolve + shade -> framebuffer.
//!
//! Contract: [`render`] runs on the current rayon pool (the caller picks the thread count
//! with `ThreadPool::install`); every parallel split is by fixed-size work items (vertex
//! chunks, triangle chunks, tiles) whose results are combined in a fixed order, so the image
//! is bit-identical for any number of threads. Tiles own disjoint pixels: each tile is
//! rasterized into its thread's tile buffers and shaded into its own part of the framebuffer
//! (a `&mut` slice handed to one rayon task); no locks, no unsafe. Tiles are started in
//! order of estimated work, largest first, so that the frame does not end waiting for one
//! thread's last expensive tile.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use std::cell::RefCell;
use std::sync::Arc;

use glam::{Mat4, Vec3};
use rayon::prelude::*;

use crate::model::color::{pack, quantize_rgb, unpack};
use crate::model::lighting::Facing;
use crate::pipeline::crop::CropWindow;
use crate::pipeline::fixed::MAX_COORD;
use crate::pipeline::framebuffer::TiledImage;
use crate::pipeline::multisample::{Resolve, RowScratch};
use crate::pipeline::raster::{
    TILE_PIXELS, TileBuffers, TileRectPx, TileSamples, raster_tile, triangle,
};
use crate::pipeline::resolve::{
    PREFETCH_MIN_VERTICES, PREFETCH_ROWS_AHEAD, PlaneCache, Segment, SurfaceSource,
    prefetch_row_vertices, resolve_segment,
};
use crate::pipeline::samples::SamplePattern;
use crate::pipeline::setup::{
    CHUNK_TRIANGLES, InputTriangle, SetupChunk, SetupContext, SetupStats, VertexSource, map3,
    setup_chunk_into,
};
pub use crate::pipeline::shade::Kernel;
use crate::pipeline::shade::ShadeContext;
use crate::pipeline::tiles::{TILE_SIZE, TileGrid};
use crate::pipeline::vertex::{Vertices, transform_into};
use crate::pipeline::volume::{GuardBand, NEAR_BIT};
use crate::scene::camera::{EyeRays, Viewport};
use crate::scene::mesh::Mesh;
use crate::scene::{Cull, Scene, ShadingMode};
use crate::simd::LANES;
use crate::simd::avx512::Task;

/// How to render.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions<'a> {
    /// Which shading kernel.
    pub kernel: Kernel,
    /// Which instructions the tile stages are compiled for.
    pub isa: Isa,
    /// Also count, per pixel, every fragment that passes coverage (debug; for tests).
    pub count_coverage: bool,
    /// Incremented once per finished tile, for progress display.
    pub progress: Option<&'a AtomicUsize>,
    /// Render only the tiles that this window of the image meets (`None`: every tile). The
    /// tiles rendered are exactly as in the full frame; the others are left as background.
    /// [`CropWindow::cut_tiled`] copies the window out.
    pub window: Option<CropWindow>,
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
    /// Tiles rendered (all of the frame's, or those a window meets).
    pub tiles: usize,
    /// Stage times.
    pub times: StageTimes,
}

/// A rendered frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The image, in tiles (`image.to_framebuffer()` for rows).
    pub image: TiledImage,
    /// Counters and times.
    pub stats: RenderStats,
    /// Per-sample fragment counts, when asked for: pixels row-major, each pixel's samples
    /// together (sample `s` of pixel `(x, y)` at `(y * width + x) * samples + s`).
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
    /// Gouraud: front and back color per vertex.
    pub vertex_colors: Option<(Vec<Vec3>, Vec<Vec3>)>,
    /// Flat: front and back color per input triangle.
    pub face_colors: Option<(Vec<Vec3>, Vec<Vec3>)>,
    /// Setup output, in triangle order.
    pub chunks: Vec<SetupChunk>,
    /// Shading context.
    pub shade: ShadeContext,
    /// Which shading mode.
    pub mode: ShadingMode,
    /// The background's packed 8-bit color.
    pub background: u32,
    /// The background's linear color, clamped to `[0, 1]`.
    pub background_color: Vec3,
    /// Where each pixel's samples lie.
    pub samples: SamplePattern,
    /// First global triangle index of each object, plus the total.
    pub triangle_starts: Vec<usize>,
    /// Projection * view.
    pub view_projection: Mat4,
    /// The camera's rays through the pixels (per-pixel shading finds positions with them).
    pub rays: EyeRays,
    /// Each object's mesh (shared with the scene).
    pub meshes: Vec<Arc<Mesh>>,
    /// Whether each object's transform mirrors (negative determinant).
    pub mirror: Vec<bool>,
}

/// The visible surface at one pixel, read back from the pipeline that renders it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// Object index.
    pub object: usize,
    /// Triangle index within the object's mesh.
    pub triangle: usize,
    /// Which side is seen.
    pub facing: Facing,
    /// World position.
    pub p: Vec3,
    /// Unit world normal of the front side, interpolated as the shading mode does (per-pixel:
    /// the interpolated vertex normals; Gouraud: the same interpolation at `p`; flat: the face
    /// normal), before any two-sided flip.
    pub n: Vec3,
    /// Screen depth in `[0, 1]`.
    pub depth: f32,
    /// The input triangle's vertices, as indices into [`Prepared::vertices`].
    pub vertices: [usize; 3],
    /// The perspective-correct weights of those vertices at the pixel center: the
    /// barycentric coordinates of `p` in the input triangle (summing to 1). Gouraud shading
    /// interpolates the vertex colors with them.
    pub weights: [f32; 3],
}

/// What a pixel of the render is: its written 8-bit value and the surface seen there.
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    /// The pixel exactly as [`render`] writes it (the same tile code path).
    pub rgb8: [u8; 3],
    /// `None` for a background pixel. Multisampled: the surface of the share of the most
    /// samples (the first of equal ones).
    pub surface: Option<SurfaceHit>,
    /// Multisampled: what covers the pixel's samples, in the order of their first samples
    /// (empty with one sample per pixel).
    pub shares: Vec<SampleShare>,
}

/// A triangle's (or the background's) part of a multisampled pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleShare {
    /// The triangle's surface at the pixel center (`None`: the background).
    pub surface: Option<SurfaceHit>,
    /// How many of the pixel's samples it covers.
    pub samples: u32,
    /// Its linear color at the pixel center, clamped to `[0, 1]`: the pixel is the mean of
    /// its shares' colors, weighted by their samples, quantized.
    pub color: Vec3,
}

/// The barycentric coordinates of `p` (projected onto the triangle's plane) in triangle `w`:
/// `w[0]` at `[1, 0, 0]`, summing to 1. `[1, 0, 0]` for a degenerate triangle.
fn barycentric(w: [Vec3; 3], p: Vec3) -> [f32; 3] {
    let cross = (w[1] - w[0]).cross(w[2] - w[0]);
    let area = cross.length_squared();
    if area == 0.0 || !area.is_finite() {
        return [1.0, 0.0, 0.0];
    }
    let b1 = (p - w[0]).cross(w[2] - w[0]).dot(cross) / area;
    let b2 = (w[1] - w[0]).cross(p - w[0]).dot(cross) / area;
    [1.0 - b1 - b2, b1, b2]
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

/// The vertex attributes clipping interpolates and shading reads.
fn vertex_source<'a>(
    vertices: &'a Vertices,
    colors: &'a Option<(Vec<Vec3>, Vec<Vec3>)>,
) -> VertexSource<'a> {
    match colors {
        Some((front, back)) => VertexSource {
            vertices,
            a: front,
            b: back,
        },
        None => VertexSource {
            vertices,
            a: &vertices.world,
            b: &vertices.normal,
        },
    }
}

impl Prepared {
    /// The pixel `(x, y)` as the frame renders it, and the surface seen there: the tile is
    /// rasterized and shaded by the same code as in [`render`], so `rgb8` is the written
    /// value bit for bit. `None` outside the image.
    #[must_use]
    pub fn probe(&self, x: usize, y: usize, kernel: Kernel) -> Option<Probe> {
        if x >= self.grid.width || y >= self.grid.height {
            return None;
        }
        let t = (y / TILE_SIZE) * self.grid.tiles_x + x / TILE_SIZE;
        let (tx, ty) = (x % TILE_SIZE, y % TILE_SIZE);
        let i = ty * TILE_SIZE + tx;
        let mut buffers = self.tile_buffers(false);
        self.raster(t, &mut buffers);
        let mut rgb = vec![0u32; TILE_PIXELS];
        self.shade(t, &buffers, kernel, &mut rgb);
        let rgb8 = unpack(rgb[i]);
        let planes = &buffers.planes;
        // The depth of the first sample that holds triangle `id`.
        let depth_of = |id: u32| {
            planes
                .iter()
                .find(|p| p.id[i] == id)
                .map_or(1.0, |p| p.depth[i])
        };
        if planes.len() == 1 {
            let id = planes[0].id[i];
            return Some(Probe {
                rgb8,
                surface: self.surface_at(id, x, y, depth_of(id)),
                shares: Vec::new(),
            });
        }
        // The pixel's row resolved again, as the tile was, listening for its parts.
        let rect = self.tile_rect(t);
        let mut parts = Vec::new();
        let mut row = vec![0u32; rect.w];
        self.multisample_resolve(kernel).row(
            &rect,
            planes,
            &mut PlaneCache::new(),
            &mut RowScratch::default(),
            ty,
            &mut row,
            |px, id, samples, color| {
                if px == tx {
                    parts.push((id, samples, color));
                }
            },
        );
        let shares: Vec<SampleShare> = parts
            .into_iter()
            .map(|(id, samples, color)| SampleShare {
                surface: self.surface_at(id, x, y, depth_of(id)),
                samples,
                color,
            })
            .collect();
        // The share of the most samples (the first of equal ones) is what the pixel shows.
        let surface = shares
            .iter()
            .rev()
            .max_by_key(|s| s.samples)
            .and_then(|s| s.surface);
        Some(Probe {
            rgb8,
            surface,
            shares,
        })
    }

    /// The surface of triangle `id` at the center of pixel `(x, y)` (extrapolated when the
    /// center lies outside it), at screen depth `depth`; `None` for [`NO_TRIANGLE`].
    fn surface_at(&self, id: u32, x: usize, y: usize, depth: f32) -> Option<SurfaceHit> {
        let (chunk, tri) = triangle(&self.chunks, id)?;
        let object = tri.object();
        let face = tri.face as usize;
        let triangle = face - self.triangle_starts[object];
        let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
        let facing = if tri.is_back() {
            Facing::Back
        } else {
            Facing::Front
        };
        let vertices = self.input_vertices(face, object);
        let world = vertices.map(|i| self.vertices.world[i]);
        let (p, n) = match self.mode {
            ShadingMode::Phong => {
                // The position as the render finds it (see `EyeRays`).
                let planes = self.source().shade_tri(chunk, tri);
                let (_, n) = planes.attributes_at(px, py);
                (
                    self.rays.at(px, py, planes.w_at(px, py)),
                    n.normalize_or_zero(),
                )
            }
            ShadingMode::Gouraud | ShadingMode::Flat => {
                // Where the pixel's ray meets the input triangle's plane (the depth
                // buffer's point if the ray runs along the plane).
                let p = self.rays.hit_plane(px, py, world).unwrap_or_else(|| {
                    let ndc = Vec3::new(
                        px / self.grid.width as f32 * 2.0 - 1.0,
                        1.0 - py / self.grid.height as f32 * 2.0,
                        depth * 2.0 - 1.0,
                    );
                    self.view_projection.inverse().project_point3(ndc)
                });
                (p, self.input_normal(vertices, object, p))
            }
        };
        Some(SurfaceHit {
            object,
            triangle,
            facing,
            p,
            n,
            depth,
            vertices,
            weights: barycentric(world, p),
        })
    }

    /// The world vertex indices of input triangle `face` (a global triangle index) of
    /// `object`.
    fn input_vertices(&self, face: usize, object: usize) -> [usize; 3] {
        let base = self.vertices.object_start[object];
        self.meshes[object].triangles[face - self.triangle_starts[object]]
            .map(|i| base + i as usize)
    }

    /// The normal a Gouraud or flat pixel stands for at `p`: flat, the face normal; Gouraud,
    /// the vertex normals interpolated with `p`'s barycentric weights.
    fn input_normal(&self, v: [usize; 3], object: usize, p: Vec3) -> Vec3 {
        let w = v.map(|i| self.vertices.world[i]);
        let cross = (w[1] - w[0]).cross(w[2] - w[0]);
        let face_n = cross.normalize_or_zero()
            * self
                .mirror
                .get(object)
                .map_or(1.0, |&m| if m { -1.0 } else { 1.0 });
        if self.mode == ShadingMode::Flat {
            return face_n;
        }
        if cross.length_squared() == 0.0 {
            return face_n;
        }
        let [b0, b1, b2] = barycentric(w, p);
        (self.vertices.normal[v[0]] * b0
            + self.vertices.normal[v[1]] * b1
            + self.vertices.normal[v[2]] * b2)
            .normalize_or_zero()
    }

    /// Where shading reads the visible surface.
    #[must_use]
    pub fn source(&self) -> SurfaceSource<'_> {
        SurfaceSource {
            chunks: &self.chunks,
            vertices: vertex_source(&self.vertices, &self.vertex_colors),
            faces: self
                .face_colors
                .as_ref()
                .map(|(f, b)| (f.as_slice(), b.as_slice())),
            rays: (self.mode == ShadingMode::Phong).then_some(self.rays),
        }
    }

    /// An estimate of the work of tile `t`, in arbitrary units: its binned triangles and its
    /// pixels, weighted by their costs on the benchmark frames (about 40 ns per triangle and
    /// 10 ns per pixel, one thread; docs/decisions.md, D27).
    #[must_use]
    pub fn tile_work(&self, t: usize) -> u64 {
        let triangles: usize = self.chunks.iter().map(|c| c.bins.tile(t).len()).sum();
        let r = self.tile_rect(t);
        4 * triangles as u64 + (r.w * r.h) as u64
    }

    /// The pixel rectangle of tile `t`.
    #[must_use]
    pub fn tile_rect(&self, t: usize) -> TileRectPx {
        let (x0, y0, w, h) = self.grid.rect(t);
        TileRectPx { x0, y0, w, h }
    }

    /// Runs `task` compiled as `isa` selects (see [`Isa`]).
    #[inline(always)]
    fn run_as<T: Task>(&self, isa: Isa, task: T) -> T::Output {
        match (isa, self.shade.avx512()) {
            (Isa::Detect, Some(avx512)) => avx512.run(task),
            _ => task.run(),
        }
    }

    /// [`Prepared::raster`] compiled as `isa` selects: with [`Isa::Detect`], the code a
    /// frame runs (a frame's tiles and the benchmarks of the stage call this).
    pub fn raster_as(&self, isa: Isa, t: usize, buffers: &mut TileSamples) {
        self.run_as(
            isa,
            RasterTask {
                prepared: self,
                t,
                buffers,
            },
        );
    }

    /// [`Prepared::shade_with`] compiled as `isa` selects: with [`Isa::Detect`], the code a
    /// frame runs (a frame's tiles and the benchmarks of the stage call this).
    pub fn shade_as(
        &self,
        isa: Isa,
        t: usize,
        buffers: &TileSamples,
        kernel: Kernel,
        rgb: &mut [u32],
        cache: &mut PlaneCache,
    ) -> u64 {
        self.run_as(
            isa,
            ShadeTask {
                prepared: self,
                t,
                kernel,
                buffers,
                cache,
                rgb,
            },
        )
    }

    /// Cleared tile buffers for this frame's sample pattern.
    #[must_use]
    pub fn tile_buffers(&self, count_coverage: bool) -> TileSamples {
        TileSamples::new(self.samples, count_coverage)
    }

    /// Rasterizes tile `t` into `buffers` (cleared first; made by
    /// [`Prepared::tile_buffers`]).
    #[inline(always)]
    pub fn raster(&self, t: usize, buffers: &mut TileSamples) {
        buffers.clear();
        raster_tile(&self.tile_rect(t), t, &self.chunks, buffers);
    }

    /// Resolves and shades rasterized tile `t` into its RGB block (`TILE_SIZE` per row),
    /// returning the number of (pixel, triangle) pairs shaded.
    pub fn shade(&self, t: usize, buffers: &TileSamples, kernel: Kernel, rgb: &mut [u32]) -> u64 {
        self.shade_with(t, buffers, kernel, rgb, &mut PlaneCache::new())
    }

    /// [`Prepared::shade`] with a caller-kept plane cache (cleared here), so that a thread
    /// shading many tiles allocates it once.
    #[inline(always)]
    pub fn shade_with(
        &self,
        t: usize,
        buffers: &TileSamples,
        kernel: Kernel,
        rgb: &mut [u32],
        cache: &mut PlaneCache,
    ) -> u64 {
        if buffers.planes.len() > 1 {
            return self.shade_samples(t, &buffers.planes, kernel, rgb, cache);
        }
        let buffers = &buffers.planes[0];
        // Two copies of the loop, one without prefetches for frames below
        // `PREFETCH_MIN_VERTICES`: a test of the flag per row costs the small frames
        // instructions (docs/decisions.md, D23).
        if self.face_colors.is_none() && self.vertices.screen.len() >= PREFETCH_MIN_VERTICES {
            self.shade_tile::<true>(t, buffers, kernel, rgb, cache)
        } else {
            self.shade_tile::<false>(t, buffers, kernel, rgb, cache)
        }
    }

    /// The multisample resolve of this frame (see [`crate::pipeline::multisample`]).
    #[must_use]
    pub fn multisample_resolve(&self, kernel: Kernel) -> Resolve<'_> {
        Resolve {
            src: self.source(),
            shade: &self.shade,
            kernel,
            per_pixel: self.mode == ShadingMode::Phong,
            background: self.background_color,
            background_pixel: self.background,
        }
    }

    /// [`Prepared::shade_with`] of a multisampled tile (`planes`: one per sample).
    fn shade_samples(
        &self,
        t: usize,
        planes: &[TileBuffers],
        kernel: Kernel,
        rgb: &mut [u32],
        cache: &mut PlaneCache,
    ) -> u64 {
        let rect = self.tile_rect(t);
        let resolve = self.multisample_resolve(kernel);
        cache.clear();
        let mut scratch = Box::<RowScratch>::default();
        let mut shaded = 0;
        for (y, row) in rgb.chunks_exact_mut(TILE_SIZE).enumerate() {
            let (inside, outside) = row.split_at_mut(if y < rect.h { rect.w } else { 0 });
            outside.fill(self.background);
            shaded += resolve.row(
                &rect,
                planes,
                cache,
                &mut scratch,
                y,
                inside,
                |_, _, _, _| {},
            );
        }
        shaded
    }

    /// [`Prepared::shade_with`], prefetching vertex attributes ahead of the resolve when
    /// `PREFETCH` ([`prefetch_row_vertices`]).
    #[inline(always)]
    fn shade_tile<const PREFETCH: bool>(
        &self,
        t: usize,
        buffers: &TileBuffers,
        kernel: Kernel,
        rgb: &mut [u32],
        cache: &mut PlaneCache,
    ) -> u64 {
        let rect = self.tile_rect(t);
        let src = self.source();
        cache.clear();
        let mut shaded = 0u64;
        // A segment's pixels written (background where nothing was drawn).
        let write = |out: &mut [u32], seg: &Segment, c: [u32; LANES]| {
            if seg.mask == 0xff && out.len() == LANES {
                out.copy_from_slice(&c);
                return LANES as u64;
            }
            for (lane, (px, c)) in out.iter_mut().zip(c).enumerate() {
                *px = if seg.mask & (1 << lane) != 0 {
                    c
                } else {
                    self.background
                };
            }
            u64::from(seg.mask.count_ones())
        };
        let shade_one = |seg: &Segment| match self.mode {
            ShadingMode::Phong => self.shade.shade_segment(kernel, seg),
            ShadingMode::Gouraud | ShadingMode::Flat => self.shade.color_segment(kernel, seg),
        };
        // Per row: first every segment resolved, then the segments shaded in pairs (together
        // on 16 lanes where the kernel can). The resolves are short dependent load chains;
        // away from the kernel's long code they overlap each other. Which segments hold a
        // covered pixel is a bit each: an array of `Option<Segment>` would copy each resolved
        // segment once more (docs/decisions.md, D26).
        let mut segs = [Segment::EMPTY; TILE_SIZE / LANES];
        for (y, row) in rgb.chunks_exact_mut(TILE_SIZE).enumerate() {
            let (inside, outside) = row.split_at_mut(if y < rect.h { rect.w } else { 0 });
            outside.fill(self.background);
            let count = inside.len().div_ceil(LANES);
            let mut present = 0u32;
            if PREFETCH {
                prefetch_row_vertices(&src, buffers, y + PREFETCH_ROWS_AHEAD, rect.w);
            }
            for (k, seg) in segs[..count].iter_mut().enumerate() {
                if let Some(s) = resolve_segment(&rect, buffers, &src, cache, k * LANES, y) {
                    *seg = s;
                    present |= 1 << k;
                }
            }
            for (k, pair) in inside.chunks_mut(2 * LANES).enumerate() {
                let (first, second) = pair.split_at_mut(LANES.min(pair.len()));
                let (a, b) = (&segs[2 * k], &segs[(2 * k + 1).min(segs.len() - 1)]);
                let (has_a, has_b) = (present & (1 << (2 * k)) != 0, present & (2 << (2 * k)) != 0);
                if has_a && has_b && self.mode == ShadingMode::Phong {
                    let [ca, cb] = self.shade.shade_pair(kernel, a, b);
                    shaded += write(first, a, ca) + write(second, b, cb);
                    continue;
                }
                for (out, seg, has) in [(first, a, has_a), (second, b, has_b)] {
                    if has {
                        shaded += write(out, seg, shade_one(seg));
                    } else {
                        out.fill(self.background);
                    }
                }
            }
        }
        shaded
    }
}

/// Runs the vertex stage and setup (everything before tiles), recording times.
pub fn prepare(scene: &Scene, kernel: Kernel, times: &mut StageTimes) -> Prepared {
    prepare_into(scene, kernel, times, Vertices::default(), Vec::new())
}

/// [`prepare`] reusing buffers from an earlier frame.
fn prepare_into(
    scene: &Scene,
    kernel: Kernel,
    times: &mut StageTimes,
    vertices: Vertices,
    mut chunks: Vec<SetupChunk>,
) -> Prepared {
    let t = Instant::now();
    let stage = vertex_stage_into(scene, kernel, vertices);
    times.vertex = t.elapsed();
    let t = Instant::now();
    setup_stage_into(scene, &stage, &mut chunks);
    times.setup = t.elapsed();
    Prepared {
        viewport: stage.viewport,
        grid: stage.grid,
        vertices: stage.vertices,
        vertex_colors: stage.vertex_colors,
        face_colors: stage.face_colors,
        chunks,
        shade: stage.shade,
        mode: scene.shading,
        background: pack(quantize_rgb(scene.image.background, scene.image.srgb)),
        background_color: scene.image.background.clamp(Vec3::ZERO, Vec3::ONE),
        samples: sample_pattern(scene),
        triangle_starts: stage.triangle_starts,
        view_projection: stage.view_projection,
        rays: stage.rays,
        meshes: scene.objects.iter().map(|o| Arc::clone(&o.mesh)).collect(),
        mirror: scene
            .objects
            .iter()
            .map(|o| o.transform.matrix().determinant() < 0.0)
            .collect(),
    }
}

/// The vertex stage's output: transformed vertices, and the vertex (Gouraud) or face (flat)
/// colors.
pub struct VertexStage {
    /// Image size.
    pub viewport: Viewport,
    /// Tiles.
    pub grid: TileGrid,
    /// Guard band of clipping.
    pub guard: GuardBand,
    /// Transformed vertices.
    pub vertices: Vertices,
    /// Gouraud: front and back color per vertex.
    pub vertex_colors: Option<(Vec<Vec3>, Vec<Vec3>)>,
    /// Flat: front and back color per input triangle.
    pub face_colors: Option<(Vec<Vec3>, Vec<Vec3>)>,
    /// Shading context.
    pub shade: ShadeContext,
    /// First global triangle index of each object, plus the total.
    pub triangle_starts: Vec<usize>,
    /// Projection * view.
    pub view_projection: Mat4,
    /// The camera's rays through the pixels.
    pub rays: EyeRays,
}

/// Transforms and projects every vertex, and lights vertices (Gouraud) or faces (flat).
#[must_use]
pub fn vertex_stage(scene: &Scene, kernel: Kernel) -> VertexStage {
    vertex_stage_into(scene, kernel, Vertices::default())
}

/// [`vertex_stage`] reusing the buffers of `vertices` (from an earlier frame).
#[must_use]
pub fn vertex_stage_into(scene: &Scene, kernel: Kernel, mut vertices: Vertices) -> VertexStage {
    let viewport = Viewport {
        width: scene.image.width,
        height: scene.image.height,
    };
    let grid = TileGrid::new(viewport.width as usize, viewport.height as usize);
    let guard = GuardBand::for_viewport(viewport.width, viewport.height, MAX_COORD);
    let view_projection = scene.camera.projection(viewport.aspect()) * scene.camera.view();
    let shade = ShadeContext::new(
        scene.lighting(),
        scene.objects.iter().map(|o| o.materials).collect(),
        scene.image.srgb,
    );

    transform_into(scene, view_projection, &viewport, &guard, &mut vertices);
    let tri_starts = triangle_starts(scene);
    let two_sided = scene.model.two_sided;
    // Gouraud: light every vertex (front, and back when two-sided). Flat: light every face at
    // its centroid with its face normal.
    let mut vertex_colors = None;
    let mut face_colors = None;
    match scene.shading {
        ShadingMode::Phong => {}
        ShadingMode::Gouraud => {
            let sides: Vec<u32> = (0..scene.objects.len())
                .flat_map(|o| {
                    let n = vertices.object_start[o + 1] - vertices.object_start[o];
                    std::iter::repeat_n(o as u32 * 2, n)
                })
                .collect();
            vertex_colors = Some(light_both_sides(
                &shade,
                kernel,
                &vertices.world,
                &vertices.normal,
                &sides,
                two_sided,
            ));
        }
        ShadingMode::Flat => {
            let total = tri_starts[scene.objects.len()];
            let mut centroid = Vec::with_capacity(total);
            let mut normal = Vec::with_capacity(total);
            let mut sides = Vec::with_capacity(total);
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
            face_colors = Some(light_both_sides(
                &shade, kernel, &centroid, &normal, &sides, two_sided,
            ));
        }
    }
    VertexStage {
        viewport,
        grid,
        guard,
        vertices,
        vertex_colors,
        face_colors,
        shade,
        triangle_starts: tri_starts,
        view_projection,
        rays: EyeRays::new(&scene.camera, &viewport),
    }
}

/// Clips, sets up and bins every triangle, in fixed-size chunks run in parallel.
#[must_use]
pub fn setup_stage(scene: &Scene, stage: &VertexStage) -> Vec<SetupChunk> {
    let mut chunks = Vec::new();
    setup_stage_into(scene, stage, &mut chunks);
    chunks
}

/// [`setup_stage`] into `chunks`, reusing their buffers (from an earlier frame).
pub fn setup_stage_into(scene: &Scene, stage: &VertexStage, chunks: &mut Vec<SetupChunk>) {
    let ctx = SetupContext::new(
        stage.viewport,
        stage.guard,
        scene.cull,
        stage.grid,
        sample_pattern(scene),
    );
    let tri_starts = &stage.triangle_starts;
    let vertices = &stage.vertices;
    let total = tri_starts[scene.objects.len()];
    let chunk_count = total.div_ceil(CHUNK_TRIANGLES);
    let src = vertex_source(vertices, &stage.vertex_colors);
    let hidden = hidden_sides(scene, vertices);
    let hidden = hidden.as_slice();
    chunks.resize_with(chunk_count, SetupChunk::default);
    chunks.par_iter_mut().enumerate().for_each(|(c, chunk)| {
        let range = c * CHUNK_TRIANGLES..((c + 1) * CHUNK_TRIANGLES).min(total);
        // The current object's triangles, first triangle, end and first vertex, looked up
        // once per object rather than once per triangle.
        let mut object = tri_starts.partition_point(|&s| s <= range.start) - 1;
        let enter = |object: usize| {
            (
                scene.objects[object].mesh.triangles.as_slice(),
                tri_starts[object],
                tri_starts[object + 1],
                vertices.object_start[object] as u32,
            )
        };
        let (mut triangles, mut start, mut end, mut base) = enter(object);
        let fetch = |t: usize| {
            while t >= end {
                object += 1;
                (triangles, start, end, base) = enter(object);
            }
            InputTriangle {
                verts: map3(triangles[t - start], |i| base + i),
                face: t as u32,
                object: object as u32,
                hidden: hidden[object],
            }
        };
        setup_chunk_into(&ctx, &src, range, fetch, chunk);
    });
}

/// Per object, the facing on screen that cannot be seen this frame ([`InputTriangle::hidden`]):
/// for a [solid](crate::scene::Object::solid) object with every vertex on or beyond the near
/// plane (no vertex's outcode has [`NEAR_BIT`]; a non-finite vertex has it), the facing of
/// its inner faces: back faces (clockwise on screen), or front faces when its transform
/// mirrors (a negative determinant turns its outer faces clockwise). [`Cull::None`] for
/// every other object, and for all of them without [`Scene::skip_hidden_faces`].
///
/// Why this is exact: the surface lies in the region the near plane bounds, so a pixel's
/// ray enters that region outside the solid, and a ray from outside a closed surface without
/// self-intersections meets it first where it enters the solid, at an outer face; every inner
/// face along the ray is farther and loses the depth test. Clipping at the far plane or the
/// guard band removes the farther point before the nearer one.
fn hidden_sides(scene: &Scene, vertices: &Vertices) -> Vec<Cull> {
    let starts = &vertices.object_start;
    scene
        .objects
        .iter()
        .enumerate()
        .map(|(o, object)| {
            if !scene.skip_hidden_faces || !object.solid {
                return Cull::None;
            }
            let Some(codes) = vertices.outcode.get(starts[o]..starts[o + 1]) else {
                return Cull::None;
            };
            let det = object.transform.matrix().determinant();
            let near = codes.iter().fold(0, |u, &c| u | c) & NEAR_BIT != 0;
            if near || !det.is_finite() || det == 0.0 {
                Cull::None
            } else if det > 0.0 {
                Cull::Back
            } else {
                Cull::Front
            }
        })
        .collect()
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

/// The instructions the per-tile stages (raster, resolve, the 8-lane kernel) run.
///
/// They are written once, in `wide` and plain Rust, and compiled twice: for the build's
/// target (x86-64-v3 by default), and inside functions with AVX-512 F, DQ, VL and BW
/// enabled, where the same operations may use 32 vector registers and mask registers
/// (`vmovups` under a mask instead of `vmaskmovps`). Both compute the same IEEE operations
/// in the same order, so the image is the same bit for bit (tested), and faster per frame
/// (docs/decisions.md, D35). A tile's raster and its resolve + shading are two such
/// functions, not one: each then gets the registers to itself and the rasterizer's loops
/// spill less (D36).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Isa {
    /// The AVX-512 compilation where the CPU has AVX-512 F, DQ, VL and BW, else the build's.
    #[default]
    Detect,
    /// The build's target only (for comparisons).
    Build,
}

/// Rasterizing one tile.
struct RasterTask<'a> {
    prepared: &'a Prepared,
    t: usize,
    buffers: &'a mut TileSamples,
}

impl Task for RasterTask<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        self.prepared.raster(self.t, self.buffers);
    }
}

/// Resolving and shading one rasterized tile: pixels shaded.
struct ShadeTask<'a> {
    prepared: &'a Prepared,
    t: usize,
    kernel: Kernel,
    buffers: &'a TileSamples,
    cache: &'a mut PlaneCache,
    rgb: &'a mut [u32],
}

impl Task for ShadeTask<'_> {
    type Output = u64;

    #[inline(always)]
    fn run(self) -> u64 {
        self.prepared
            .shade_with(self.t, self.buffers, self.kernel, self.rgb, self.cache)
    }
}

/// Per-tile counters.
struct TileStats {
    shaded: u64,
    raster: Duration,
    shade: Duration,
    coverage: Option<Vec<u16>>,
}

/// The sample pattern of `scene`'s frames (`[image] samples`; a count the scene cannot hold
/// falls back to one sample).
#[must_use]
pub fn sample_pattern(scene: &Scene) -> SamplePattern {
    SamplePattern::new(scene.image.samples).unwrap_or_default()
}

/// A tile's coverage counts (when counted), each pixel's samples together: sample `s` of
/// tile pixel `i` at `i * samples + s`.
fn coverage_of(buffers: &TileSamples) -> Option<Vec<u16>> {
    let planes: Vec<&[u16]> = buffers
        .planes
        .iter()
        .map(|p| p.coverage.as_deref())
        .collect::<Option<_>>()?;
    Some(
        (0..TILE_PIXELS)
            .flat_map(|i| planes.iter().map(move |p| p[i]))
            .collect(),
    )
}

/// How many tiles a frame of `scene` renders, in full or of a window (what
/// [`RenderOptions::progress`] counts to).
#[must_use]
pub fn tile_count(scene: &Scene, window: Option<&CropWindow>) -> usize {
    let grid = TileGrid::new(scene.image.width as usize, scene.image.height as usize);
    (0..grid.len())
        .filter(|&t| window.is_none_or(|w| w.meets(grid.rect(t))))
        .count()
}

/// Renders one frame of `scene` (see [`Renderer`] to render many, reusing memory).
#[must_use]
pub fn render(scene: &Scene, options: &RenderOptions) -> Frame {
    Renderer::new().render(scene, options)
}

/// Renders frames, keeping its buffers (vertices, set-up triangles, bins, the image) from one
/// frame to the next, so that a steady stream of frames allocates nothing and touches no new
/// memory (as a GPU driver keeps its buffers).
#[derive(Default)]
pub struct Renderer {
    vertices: Vertices,
    chunks: Vec<SetupChunk>,
    image: Option<TiledImage>,
}

impl Renderer {
    /// A renderer with no buffers yet.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Gives a frame's image buffer back for the next frame.
    pub fn recycle(&mut self, frame: Frame) {
        self.image = Some(frame.image);
    }

    /// Renders one frame of `scene`.
    #[must_use]
    pub fn render(&mut self, scene: &Scene, options: &RenderOptions) -> Frame {
        let start = Instant::now();
        let mut times = StageTimes::default();
        let prepared = prepare_into(
            scene,
            options.kernel,
            &mut times,
            std::mem::take(&mut self.vertices),
            std::mem::take(&mut self.chunks),
        );
        let mut frame = render_tiles(&prepared, options, self.image.take(), times, start);
        self.vertices = prepared.vertices;
        self.chunks = prepared.chunks;
        frame.stats.times.total = start.elapsed();
        frame
    }
}

thread_local! {
    /// Each thread's tile buffers and plane cache, made on its first tile and kept: a
    /// thread renders many tiles, of this frame and the next.
    static SCRATCH: RefCell<Option<(TileSamples, PlaneCache)>> = const { RefCell::new(None) };
}

/// The per-tile stages and the frame's statistics.
fn render_tiles(
    prepared: &Prepared,
    options: &RenderOptions,
    image: Option<TiledImage>,
    mut times: StageTimes,
    start: Instant,
) -> Frame {
    let t = Instant::now();
    let grid = prepared.grid;
    let mut image = image
        .filter(|i| *i.grid() == grid)
        .unwrap_or_else(|| TiledImage::new(grid));
    // Most work first (longest processing time first), so that the last tiles to finish are
    // cheap ones: sorted by estimated work, then dealt alternately to the two halves that
    // rayon's first split gives the two threads, each of which runs its half from the front
    // (thieves take from the back). The order changes only who renders a tile, never its
    // pixels.
    // A window's tiles only: the others are background (never a recycled frame's pixels).
    let mut order: Vec<(usize, &mut [u32])> = image
        .data_mut()
        .chunks_exact_mut(TILE_PIXELS)
        .enumerate()
        .filter_map(|(t, rgb)| {
            if options.window.is_none_or(|w| w.meets(grid.rect(t))) {
                return Some((t, rgb));
            }
            rgb.fill(prepared.background);
            None
        })
        .collect();
    let rendered = order.len();
    order.sort_by_key(|&(t, _)| std::cmp::Reverse(prepared.tile_work(t)));
    let (mut front, mut back) = (Vec::new(), Vec::new());
    for (k, tile) in order.into_iter().enumerate() {
        if k % 2 == 0 {
            front.push(tile);
        } else {
            back.push(tile);
        }
    }
    front.append(&mut back);
    let tiles: Vec<(usize, TileStats)> = front
        .into_par_iter()
        .with_max_len(1)
        .map(|(t, rgb)| {
            let stats = SCRATCH.with_borrow_mut(|scratch| {
                let (buffers, cache) = match scratch {
                    Some((b, c))
                        if b.counts_coverage() == options.count_coverage
                            && b.pattern() == prepared.samples =>
                    {
                        (b, c)
                    }
                    _ => {
                        let fresh = (
                            prepared.tile_buffers(options.count_coverage),
                            PlaneCache::new(),
                        );
                        let (b, c) = scratch.insert(fresh);
                        (b, c)
                    }
                };
                let s = Instant::now();
                prepared.raster_as(options.isa, t, buffers);
                let raster = s.elapsed();
                let s = Instant::now();
                let shaded = prepared.shade_as(options.isa, t, buffers, options.kernel, rgb, cache);
                let shade = s.elapsed();
                TileStats {
                    shaded,
                    raster,
                    shade,
                    coverage: coverage_of(buffers),
                }
            });
            if let Some(p) = options.progress {
                p.fetch_add(1, Ordering::Relaxed);
            }
            (t, stats)
        })
        .collect();
    times.tiles = t.elapsed();

    let t = Instant::now();
    let w = grid.width;
    let n = prepared.samples.count();
    let mut coverage = options
        .count_coverage
        .then(|| vec![0u16; w * grid.height * n]);
    let mut pixels_shaded = 0;
    // In the order the threads finished: sums of integers, and copies into disjoint places.
    for (t, tile) in &tiles {
        pixels_shaded += tile.shaded;
        times.raster += tile.raster;
        times.shade += tile.shade;
        if let (Some(cov), Some(tc)) = (&mut coverage, &tile.coverage) {
            let (x0, y0, tw, th) = grid.rect(*t);
            for y in 0..th {
                let at = ((y0 + y) * w + x0) * n;
                cov[at..at + tw * n]
                    .copy_from_slice(&tc[y * TILE_SIZE * n..(y * TILE_SIZE + tw) * n]);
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
            tiles: rendered,
            times,
        },
        coverage,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tile loop's two copies (with and without [`prefetch_row_vertices`]) shade every
    /// pixel of every tile alike, in per-pixel and Gouraud shading, on a mesh big enough
    /// that frames take the prefetching one.
    #[test]
    fn prefetching_shades_the_same_pixels() {
        for shading in ["phong", "gouraud"] {
            let text = format!(
                r#"
[image]
width = 300
height = 200
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
fov_y = 50.0
[lighting]
shading = "{shading}"
cull = "none"
[[lights]]
position = [2.0, 2.0, 3.0]
[[objects]]
mesh = {{ sphere = {{ radius = 1.0, slices = 400, stacks = 330 }} }}
"#
            );
            let scene = crate::scene::Scene::parse(&text, "test.toml", std::path::Path::new("."))
                .unwrap_or_else(|e| panic!("{e}"));
            let prepared = prepare(&scene, Kernel::Simd, &mut StageTimes::default());
            assert!(prepared.vertices.screen.len() >= PREFETCH_MIN_VERTICES);
            let mut buffers = prepared.tile_buffers(false);
            let mut shaded = 0;
            for t in 0..prepared.grid.len() {
                prepared.raster(t, &mut buffers);
                let run = |fill: u32, prefetch: bool| {
                    let mut rgb = vec![fill; TILE_PIXELS];
                    let mut cache = PlaneCache::new();
                    let n = if prefetch {
                        prepared.shade_tile::<true>(
                            t,
                            &buffers.planes[0],
                            Kernel::Simd,
                            &mut rgb,
                            &mut cache,
                        )
                    } else {
                        prepared.shade_tile::<false>(
                            t,
                            &buffers.planes[0],
                            Kernel::Simd,
                            &mut rgb,
                            &mut cache,
                        )
                    };
                    (n, rgb)
                };
                let (with, without) = (run(0, true), run(1, false));
                assert!(with == without, "{shading}: tile {t} differs");
                shaded += with.0;
            }
            // The sphere covers about 16,000 pixels: the comparison covered shaded pixels.
            assert!(shaded > 15_000, "{shading}: {shaded} pixels shaded");
        }
    }
}
