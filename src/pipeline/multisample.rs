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
//!   every segment, but only a few of its pixels hold a second triangle (docs/decisions.md,
//!   D43).

use glam::Vec3;

use crate::pipeline::raster::{TileBuffers, TileRectPx};
use crate::pipeline::resolve::{PlaneCache, SurfaceSource, resolve_at, resolve_ids};
use crate::pipeline::setup::NO_TRIANGLE;
use crate::pipeline::shade::{Kernel, ShadeContext};
use crate::pipeline::tiles::TILE_SIZE;
use crate::simd::{F32x8, LANES, Mask8, Vec3x8};

use wide::i32x8;

/// The most samples per pixel.
pub const MAX_SAMPLES: usize = 16;

/// Segments of a tile row.
const SEGMENTS: usize = TILE_SIZE / LANES;

/// Most (pixel, triangle) pairs a tile row queues: every sample of every pixel but the first.
const QUEUE: usize = TILE_SIZE * (MAX_SAMPLES - 1);

/// The scratch of a tile row's resolve, kept by the caller so that a tile allocates (and
/// clears) it once: the (pixel, triangle) pairs past each pixel's sample 0, queued for
/// shading in batches of 8, and per segment what the second pass needs.
#[derive(Clone, Debug)]
pub struct RowScratch {
    /// Queued pairs: tile column of the pixel, triangle, samples of the pixel it holds.
    x: [u16; QUEUE],
    id: [u32; QUEUE],
    count: [u8; QUEUE],
    queued: usize,
    /// Per segment: sample 0's colors; per lane the samples of sample 0's triangle and of
    /// the background, and the lanes whose samples are all background.
    colors: [Vec3x8; SEGMENTS],
    first: [F32x8; SEGMENTS],
    background: [F32x8; SEGMENTS],
    empty: [u8; SEGMENTS],
    /// Per pixel: the sums of the queued pairs' colors times their samples, per channel.
    sums: [[f32; TILE_SIZE]; 3],
}

impl Default for RowScratch {
    fn default() -> Self {
        Self {
            x: [0; QUEUE],
            id: [NO_TRIANGLE; QUEUE],
            count: [0; QUEUE],
            queued: 0,
            colors: [Vec3x8::ZERO; SEGMENTS],
            first: [F32x8::ZERO; SEGMENTS],
            background: [F32x8::ZERO; SEGMENTS],
            empty: [0; SEGMENTS],
            sums: [[0.0; TILE_SIZE]; 3],
        }
    }
}

impl RowScratch {
    #[inline(always)]
    fn push(&mut self, x: usize, id: u32, count: u8) {
        let q = self.queued;
        // At most one entry per sample past the first of each pixel of the row.
        if q < QUEUE {
            (self.x[q], self.id[q], self.count[q]) = (x as u16, id, count);
            self.queued = q + 1;
        }
    }
}

/// A segment's ids in plane `p` at tile index `i0`, as a vector.
#[inline(always)]
fn ids_at(p: &TileBuffers, i0: usize) -> i32x8 {
    let ids: [u32; LANES] = p.id[i0..i0 + LANES].try_into().expect("8 pixels");
    wide::bytemuck::cast(ids)
}

/// The first two groups of the samples of a segment's 8 pixels, lane by lane: sample 0's
/// id, how many samples hold it, the id of the first sample that differs (sample 0's id where
/// none does) and how many samples hold that one.
#[inline(always)]
fn two_groups(planes: &[TileBuffers], i0: usize) -> (i32x8, i32x8, i32x8, i32x8) {
    let first_id = ids_at(&planes[0], i0);
    let (mut first, mut second) = (i32x8::splat(1), first_id);
    for p in &planes[1..] {
        let v = ids_at(p, i0);
        let same = v.simd_eq(first_id);
        // Masks are -1 where true.
        first -= same;
        second = (second.simd_eq(first_id) & !same).select(v, second);
    }
    let mut seconds = i32x8::ZERO;
    let has_second = !second.simd_eq(first_id);
    for p in &planes[1..] {
        seconds -= ids_at(p, i0).simd_eq(second) & has_second;
    }
    (first_id, first, second, seconds)
}

/// What a pixel's samples hold besides sample 0's triangle: how many samples that triangle
/// holds, how many the background, and the other triangles (queued, in the order of their
/// first samples). The general case of [`two_groups`], for pixels of three groups or more.
fn group_pixel(planes: &[TileBuffers], i: usize, x: usize, queue: &mut RowScratch) -> (u8, u8) {
    let id0 = planes[0].id[i];
    let (mut first, mut background) = (1u8, 0u8);
    let mut ids = [NO_TRIANGLE; MAX_SAMPLES];
    let mut counts = [0u8; MAX_SAMPLES];
    let mut n = 0;
    for plane in planes.iter().take(MAX_SAMPLES).skip(1) {
        let id = plane.id[i];
        if id == id0 {
            first += 1;
        } else if id == NO_TRIANGLE {
            background += 1;
        } else if let Some(j) = ids[..n].iter().position(|&g| g == id) {
            counts[j] += 1;
        } else {
            ids[n] = id;
            counts[n] = 1;
            n += 1;
        }
    }
    for j in 0..n {
        queue.push(x, ids[j], counts[j]);
    }
    if id0 == NO_TRIANGLE {
        (0, first)
    } else {
        (first, background)
    }
}

/// A segment's pixels (`out`: at most 8): `q`, but `bg` in the lanes of bits `background`.
#[inline(always)]
fn write_pixels(out: &mut [u32], q: [u32; LANES], bg: u32, background: u8) {
    let px = Mask8::from_bits(background).select_u32(bg, q);
    out.copy_from_slice(&px[..out.len()]);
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
        scratch: &mut RowScratch,
        y: usize,
        out: &mut [u32],
        mut share: impl FnMut(usize, u32, u32, Vec3),
    ) -> u64 {
        let n = planes.len() as u8;
        let bg = self.background_pixel;
        let mut shaded = 0;
        scratch.queued = 0;
        let mut mixed = 0u32;
        let none = i32x8::splat(NO_TRIANGLE as i32);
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
                write_pixels(out, q, bg, !mask);
                for (lane, &id) in ids.iter().enumerate().take(out.len()) {
                    let color = if mask & (1 << lane) != 0 {
                        c.lane(lane)
                    } else {
                        self.background
                    };
                    share(x + lane, id, u32::from(n), color);
                }
                continue;
            }
            mixed |= 1 << k;
            scratch.colors[k] = c;
            for sums in &mut scratch.sums {
                sums[x..x + LANES].fill(0.0);
            }
            // Two groups per pixel, lane by lane: sample 0's id and the first other one.
            let (first_id, first, second, seconds) = two_groups(planes, i0);
            let first_bg = first_id.simd_eq(none);
            let has_second = !second.simd_eq(first_id);
            let second_bg = second.simd_eq(none) & has_second;
            let more = (first + seconds).simd_lt(i32x8::splat(i32::from(n)));
            let f = first_bg.select(i32x8::ZERO, first);
            let b = first_bg.select(first, i32x8::ZERO) + second_bg.select(seconds, i32x8::ZERO);
            let (mut f, mut b) = (f.to_array(), b.to_array());
            let lanes = (1u32 << out.len()) - 1;
            let bits = |m: i32x8| m.to_bitmask() & lanes;
            // Pixels of three groups or more: counted one by one.
            let mut three = bits(more);
            while three != 0 {
                let lane = three.trailing_zeros() as usize;
                three &= three - 1;
                let (fl, bl) = group_pixel(planes, i0 + lane, x + lane, scratch);
                (f[lane], b[lane]) = (i32::from(fl), i32::from(bl));
            }
            // Pixels of two groups whose second is a triangle: queued.
            let mut queue = bits(has_second & !second_bg & !more);
            let (second, seconds) = (second.to_array(), seconds.to_array());
            while queue != 0 {
                let lane = queue.trailing_zeros() as usize;
                queue &= queue - 1;
                scratch.push(x + lane, second[lane] as u32, seconds[lane] as u8);
            }
            let to_f32 = |v: [i32; LANES]| F32x8::new(v.map(|c| c as f32));
            scratch.first[k] = to_f32(f);
            scratch.background[k] = to_f32(b);
            scratch.empty[k] = i32x8::new(b)
                .simd_eq(i32x8::splat(i32::from(n)))
                .to_bitmask() as u8;
            for lane in 0..out.len() {
                if f[lane] > 0 {
                    share(x + lane, ids[lane], f[lane] as u32, c.lane(lane));
                }
                if b[lane] > 0 {
                    share(x + lane, NO_TRIANGLE, b[lane] as u32, self.background);
                }
            }
        }
        if mixed == 0 {
            return shaded;
        }
        // The queued pairs, 8 at a time: each pixel's sum of color times samples.
        let py = (rect.y0 + y) as f32 + 0.5;
        let queued = scratch.queued;
        for start in (0..queued).step_by(LANES) {
            let end = (start + LANES).min(queued);
            let mut ids = [NO_TRIANGLE; LANES];
            ids[..end - start].copy_from_slice(&scratch.id[start..end]);
            let x0 = scratch.x[start];
            // (The queue is in segment order; within a segment, pixels of three groups come
            // first, so columns may go down: the offsets are signed.)
            let offsets = F32x8::new(std::array::from_fn(|l| {
                if start + l < end {
                    f32::from(scratch.x[start + l]) - f32::from(x0)
                } else {
                    0.0
                }
            }));
            let px = (rect.x0 + usize::from(x0)) as f32 + 0.5;
            let Some(seg) = resolve_at(&ids, &self.src, cache, (px, offsets), py) else {
                continue;
            };
            let c = self.shade.linear_colors(self.kernel, self.per_pixel, &seg);
            let (cx, cy, cz) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
            for (lane, q) in (start..end).enumerate() {
                let (x, count) = (usize::from(scratch.x[q]), f32::from(scratch.count[q]));
                scratch.sums[0][x] += cx[lane] * count;
                scratch.sums[1][x] += cy[lane] * count;
                scratch.sums[2][x] += cz[lane] * count;
                let color = Vec3::new(cx[lane], cy[lane], cz[lane]);
                share(x, scratch.id[q], u32::from(scratch.count[q]), color);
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
            let load = |c: usize| F32x8::load(&scratch.sums[c], x).unwrap_or(F32x8::ZERO);
            let sum = Vec3x8 {
                x: load(0),
                y: load(1),
                z: load(2),
            };
            // Lanes without sample 0's triangle count it 0 times (its color there is
            // whatever the lane computed; masked, not multiplied, in case it is not finite).
            let first = scratch.first[k];
            let has_first = first.gt(F32x8::ZERO);
            let sum = has_first.select3(scratch.colors[k].mul_add(first, sum), sum);
            let sum = bg_color.mul_add(scratch.background[k], sum);
            let q = self.shade.quantize_colors(self.kernel, sum * inv_n);
            write_pixels(out, q, bg, scratch.empty[k]);
        }
        shaded
    }
}
