//! The multisample resolve: a multisampled pixel's color from its samples.
//!
//! Each pixel's samples are grouped by the triangle they hold (or the background). Each
//! (pixel, triangle) pair is shaded once, at the pixel center, with the attributes the
//! triangle's planes give there, inside it or not (OpenGL without sample shading). The pixel
//! is the mean of its samples' linear colors, then quantized: a pixel whose samples all hold
//! one triangle is shaded exactly as without multisampling.
//!
//! A tile row is resolved in two passes, so that shading stays dense on 8 lanes:
//! - each segment's triangles of sample 0, resolved and shaded as without multisampling.
//!   A segment whose pixels' samples all agree with sample 0 (the inside of a triangle, or
//!   background) is then done: one comparison per sample plane more than one sample costs;
//! - every other (pixel, triangle) pair of the row, queued and shaded 8 at a time, whatever
//!   pixels they belong to ([`resolve_at`]). A row of small triangles has an edge in nearly
//!   every segment, but only a few of its pixels hold a second triangle.

use glam::Vec3;

use crate::pipeline::raster::{TileBuffers, TileRectPx};
use crate::pipeline::resolve::{PlaneCache, SurfaceSource, resolve_at, resolve_ids};
use crate::pipeline::setup::NO_TRIANGLE;
use crate::pipeline::shade::{Kernel, ShadeContext};
use crate::pipeline::tiles::TILE_SIZE;
use crate::simd::{F32x8, LANES, Mask8, Vec3x8};

/// The most samples per pixel.
pub const MAX_SAMPLES: usize = 16;

/// Segments of a tile row.
const SEGMENTS: usize = TILE_SIZE / LANES;

/// The (pixel, triangle) pairs of a tile row past each pixel's sample 0: shaded in
/// batches of 8 after the row's segments. Kept by the caller, so that a tile allocates it once.
#[derive(Clone, Debug, Default)]
pub struct RowQueue {
    /// Tile column of the pixel.
    x: Vec<u16>,
    /// The triangle.
    id: Vec<u32>,
    /// Samples of the pixel it holds.
    count: Vec<u8>,
}

impl RowQueue {
    fn clear(&mut self) {
        self.x.clear();
        self.id.clear();
        self.count.clear();
    }

    fn push(&mut self, x: usize, id: u32, count: u8) {
        self.x.push(x as u16);
        self.id.push(id);
        self.count.push(count);
    }
}

/// What a pixel's samples hold besides sample 0's triangle: how many samples that triangle
/// holds, how many the background, and the other triangles (queued).
fn group_pixel(
    planes: &[TileBuffers],
    i: usize,
    x: usize,
    queue: &mut RowQueue,
) -> (u8 /* first */, u8 /* background */) {
    let mut ids = [NO_TRIANGLE; MAX_SAMPLES];
    let mut counts = [0u8; MAX_SAMPLES];
    let mut n = 0;
    for plane in planes.iter().take(MAX_SAMPLES) {
        let id = plane.id[i];
        match ids[..n].iter().position(|&g| g == id) {
            Some(j) => counts[j] += 1,
            None => {
                ids[n] = id;
                counts[n] = 1;
                n += 1;
            }
        }
    }
    let mut background = 0;
    for j in 1..n {
        if ids[j] == NO_TRIANGLE {
            background = counts[j];
        } else {
            queue.push(x, ids[j], counts[j]);
        }
    }
    if ids[0] == NO_TRIANGLE {
        (0, counts[0])
    } else {
        (counts[0], background)
    }
}

/// What the multisample resolve of a tile needs besides its planes.
#[derive(Clone, Copy, Debug)]
pub struct Resolve<'a> {
    /// Where the attributes come from.
    pub src: SurfaceSource<'a>,
    /// The lighting.
    pub shade: &'a ShadeContext,
    /// Which kernel shades.
    pub kernel: Kernel,
    /// Lit per pixel (Phong), else colors interpolated or per face.
    pub per_pixel: bool,
    /// The background's linear color, clamped to `[0, 1]`.
    pub background: Vec3,
    /// The background's pixel (as written without multisampling).
    pub background_pixel: u32,
}

impl Resolve<'_> {
    /// Resolves tile row `y` of a multisampled tile (`planes`: one per sample) into `out`
    /// (the row's pixels inside the tile), returning how many (pixel, triangle) pairs were
    /// shaded. `share(x, id, samples, color)` hears every part of every pixel (tile column
    /// `x`): the triangle `id` (or [`NO_TRIANGLE`], the background) that holds `samples` of
    /// its samples, and its linear color at the pixel center: sample 0's part, the
    /// background's, then the other triangles' in the order of their first samples.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn row(
        &self,
        rect: &TileRectPx,
        planes: &[TileBuffers],
        cache: &mut PlaneCache,
        queue: &mut RowQueue,
        y: usize,
        out: &mut [u32],
        mut share: impl FnMut(usize, u32, u32, Vec3),
    ) -> u64 {
        let n = planes.len() as u8;
        let bg = self.background_pixel;
        let mut shaded = 0;
        queue.clear();
        // Per segment not done in the first pass: sample 0's colors and triangles, and per
        // lane the samples of sample 0's triangle and of the background.
        let mut colors = [Vec3x8::ZERO; SEGMENTS];
        let mut first = [[0u8; LANES]; SEGMENTS];
        let mut background = [[0u8; LANES]; SEGMENTS];
        let mut mixed = 0u32;
        for (k, out) in out.chunks_mut(LANES).enumerate() {
            let x = k * LANES;
            let i0 = y * TILE_SIZE + x;
            let ids: &[u32; LANES] = planes[0].id[i0..i0 + LANES]
                .try_into()
                .expect("a segment is 8 pixels");
            let mut agree = Mask8::all_true();
            for p in &planes[1..] {
                let other = p.id[i0..i0 + LANES].try_into().expect("8 pixels");
                agree = agree & Mask8::lanes_match(ids, other);
            }
            let agree = agree.bits() as u8;
            let (mask, c) = match resolve_ids(rect, ids, &self.src, cache, x, y) {
                Some(seg) => (
                    seg.mask,
                    self.shade.linear_colors(self.kernel, self.per_pixel, &seg),
                ),
                None => (0, Vec3x8::ZERO),
            };
            shaded += u64::from(mask.count_ones());
            if agree == 0xff {
                let q = self.shade.quantize_colors(self.kernel, c);
                for (lane, px) in out.iter_mut().enumerate() {
                    let covered = mask & (1 << lane) != 0;
                    *px = if covered { q[lane] } else { bg };
                    let color = if covered {
                        c.lane(lane)
                    } else {
                        self.background
                    };
                    share(x + lane, ids[lane], u32::from(n), color);
                }
                continue;
            }
            mixed |= 1 << k;
            colors[k] = c;
            for lane in 0..out.len() {
                let (f, b) = if agree & (1 << lane) != 0 {
                    if mask & (1 << lane) != 0 {
                        (n, 0)
                    } else {
                        (0, n)
                    }
                } else {
                    group_pixel(planes, i0 + lane, x + lane, queue)
                };
                (first[k][lane], background[k][lane]) = (f, b);
                if f > 0 {
                    share(x + lane, ids[lane], u32::from(f), c.lane(lane));
                }
                if b > 0 {
                    share(x + lane, NO_TRIANGLE, u32::from(b), self.background);
                }
            }
        }
        if mixed == 0 {
            return shaded;
        }
        // The queued pairs, 8 at a time: each lane's sum of color times samples.
        let mut sums = [Vec3::ZERO; TILE_SIZE];
        let py = (rect.y0 + y) as f32 + 0.5;
        for start in (0..queue.id.len()).step_by(LANES) {
            let end = (start + LANES).min(queue.id.len());
            let mut ids = [NO_TRIANGLE; LANES];
            ids[..end - start].copy_from_slice(&queue.id[start..end]);
            let x0 = queue.x[start];
            let offsets = F32x8::new(std::array::from_fn(|l| {
                queue.x.get(start + l).map_or(0.0, |&x| f32::from(x - x0))
            }));
            let px = (rect.x0 + usize::from(x0)) as f32 + 0.5;
            let Some(seg) = resolve_at(&ids, &self.src, cache, (px, offsets), py) else {
                continue;
            };
            let c = self.shade.linear_colors(self.kernel, self.per_pixel, &seg);
            for (lane, q) in (start..end).enumerate() {
                let (x, count) = (usize::from(queue.x[q]), queue.count[q]);
                let color = c.lane(lane);
                sums[x] += color * f32::from(count);
                share(x, queue.id[q], u32::from(count), color);
            }
            shaded += (end - start) as u64;
        }
        let inv_n = F32x8::splat(1.0 / f32::from(n));
        let bg_color = Vec3x8::splat(self.background);
        for (k, out) in out.chunks_mut(LANES).enumerate() {
            if mixed & (1 << k) == 0 {
                continue;
            }
            let x = k * LANES;
            let counts = |c: &[u8; LANES]| F32x8::new(c.map(f32::from));
            let (f, b) = (counts(&first[k]), counts(&background[k]));
            // Lanes without sample 0's triangle count it 0 times (its color there is
            // whatever the lane computed; masked, not multiplied, in case it is not finite).
            let has_first =
                Mask8::from_bits((0..LANES).fold(0, |m, l| m | (u8::from(first[k][l] > 0) << l)));
            let sum = Vec3x8::from_vecs(std::array::from_fn(|l| sums[x + l]));
            let sum = has_first.select3(colors[k].mul_add(f, sum), sum);
            let sum = bg_color.mul_add(b, sum);
            let q = self.shade.quantize_colors(self.kernel, sum * inv_n);
            for (lane, px) in out.iter_mut().enumerate() {
                *px = if background[k][lane] == n {
                    bg
                } else {
                    q[lane]
                };
            }
        }
        shaded
    }
}
