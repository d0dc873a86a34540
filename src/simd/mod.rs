//! SIMD in one room: the lane types, the shading kernels written in them, run-time AVX-512,
//! and every `unsafe` block of the crate.
//!
//! [`F32x8`] is eight f32 lanes, [`Mask8`] a per-lane condition, [`Vec3x8`] eight 3-vectors
//! in structure-of-arrays form. The one-side kernel ([`one_side`]) is written once, generic
//! over a `one_side::Simd` token, and instantiated at 8 lanes ([`kernel8`], beside the
//! general 8-lane kernel) and at 16 with AVX-512 ([`kernel16`], entered through [`avx512`]);
//! the kernels and the 8-lane vertex stage read like the scalar formula; [`prefetch`] holds
//! the cache hints. `wide` is used directly elsewhere only for integer lanes and transposes
//! in setup (`setup8`) and the raster (`SmallSetup8`).
//!
//! `wide` chooses its instructions when the crate is compiled: with AVX2 and FMA enabled
//! (`-C target-cpu=x86-64-v3`, this repository's default, see `.cargo/config.toml` and
//! docs/decisions.md, D37) an `F32x8` is one 256-bit register and `mul_add` one FMA; on a
//! plain x86-64 build it is two SSE halves. Results differ between the builds by rounding
//! only; both are tested against the scalar reference.
//!
//! Approximations and their bounds:
//! - [`F32x8::rsqrt`]: the hardware estimate (about 12 bits) refined by one Newton step, to
//!   about 2e-7 relative error, so that normalized vectors are unit to f32 precision on
//!   every build.
//! - [`F32x8::pow`]: `2^(e log2 b)` with `log2` from a degree-8 polynomial in `m - 1` on the
//!   mantissa `m` in `[sqrt(1/2), sqrt(2))` (absolute error below 1.2e-7) and `2^f` from a
//!   degree-7 polynomial (relative error below 3e-9); the relative error of the power is below
//!   `3e-7 + 1e-7 |e|` (2e-5 at shininess 128), far inside one 8-bit level.
//! - [`Power`]: an exponent fixed in advance; an integer one up to 4096 by repeated squaring
//!   (relative error below `e 2^-24`, no intermediate below 1e-30, hence no denormal), any
//!   other by [`F32x8::pow`].

pub mod prefetch;
pub mod avx512;
pub mod one_side;
pub mod kernel8;
pub mod kernel16;

use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use glam::Vec3;
use wide::{f32x8, i32x8};

/// Lanes per SIMD step.
pub const LANES: usize = 8;

/// Eight f32 lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F32x8(f32x8);

/// A per-lane condition: all bits set (true) or clear (false) in each lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mask8(f32x8);

impl F32x8 {
    /// The lanes as an AVX register (a move on AVX builds, through memory on SSE builds).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    #[must_use]
    pub fn to_m256(self) -> std::arch::x86_64::__m256 {
        wide::bytemuck::cast(self.0)
    }

    /// The lanes of an AVX register.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    #[must_use]
    pub fn from_m256(v: std::arch::x86_64::__m256) -> Self {
        Self(wide::bytemuck::cast(v))
    }

    /// All lanes zero.
    pub const ZERO: Self = Self(f32x8::ZERO);
    /// All lanes one.
    pub const ONE: Self = Self(f32x8::ONE);

    /// All lanes `v`.
    #[inline(always)]
    #[must_use]
    pub fn splat(v: f32) -> Self {
        Self(f32x8::splat(v))
    }

    /// The lanes of an array.
    #[inline(always)]
    #[must_use]
    pub fn new(v: [f32; LANES]) -> Self {
        Self(f32x8::new(v))
    }

    /// The 8 values starting at `s[start]`; `None` if fewer than 8 remain.
    #[inline(always)]
    #[must_use]
    pub fn load(s: &[f32], start: usize) -> Option<Self> {
        let chunk: &[f32; LANES] = s.get(start..start + LANES)?.try_into().ok()?;
        Some(Self(f32x8::new(*chunk)))
    }

    /// The lanes as an array.
    #[inline(always)]
    #[must_use]
    pub fn to_array(self) -> [f32; LANES] {
        self.0.to_array()
    }

    /// `self * a + b`, fused where the build has FMA.
    #[inline(always)]
    #[must_use]
    pub fn mul_add(self, a: Self, b: Self) -> Self {
        Self(self.0.mul_add(a.0, b.0))
    }

    /// Lane-wise maximum (NaN handling unspecified: inputs are never NaN here).
    #[inline(always)]
    #[must_use]
    pub fn max(self, o: Self) -> Self {
        Self(self.0.fast_max(o.0))
    }

    /// Lane-wise minimum (NaN handling unspecified).
    #[inline(always)]
    #[must_use]
    pub fn min(self, o: Self) -> Self {
        Self(self.0.fast_min(o.0))
    }

    /// Clamps every lane to `[0, 1]`.
    #[inline(always)]
    #[must_use]
    pub fn saturate(self) -> Self {
        self.max(Self::ZERO).min(Self::ONE)
    }

    /// Lane-wise square root (IEEE).
    #[inline(always)]
    #[must_use]
    pub fn sqrt(self) -> Self {
        Self(self.0.sqrt())
    }

    /// `1 / sqrt(x)`: the hardware estimate plus one Newton step (relative error about 2e-7
    /// on every build). Infinite or NaN for `x <= 0`: callers mask those lanes.
    #[inline(always)]
    #[must_use]
    pub fn rsqrt(self) -> Self {
        let y = self.0.recip_sqrt();
        // y' = y (1.5 - 0.5 x y^2) = 1.5 y - (0.5 x y^2) y, arranged so that the dependency
        // chain after the estimate is three operations long.
        let half_x = self.0 * f32x8::splat(0.5);
        let u = half_x * (y * y);
        Self(u.mul_neg_add(y, y * f32x8::splat(1.5)))
    }

    /// `1 / x`: the hardware estimate plus one Newton step (relative error about 2e-7 on
    /// every build), without the divider. For `x` in `[2^-126, 2^126]`; beyond, infinite, zero
    /// or NaN (callers keep `x` in range).
    #[inline(always)]
    #[must_use]
    pub fn recip(self) -> Self {
        let r = self.0.recip();
        // r' = r (2 - x r) = r + r (1 - x r)
        let e = self.0.mul_neg_add(r, f32x8::ONE);
        Self(e.mul_add(r, r))
    }

    /// The hardware's `1 / x` estimate alone, without a Newton step: relative error at most
    /// 1.5 * 2^-12 (3.7e-4; the bound of SSE/AVX `rcpps`), for `x` in `[2^-126, 2^126]`.
    /// For a factor that scales a result linearly, where that error stays far below one
    /// quantization step; [`F32x8::recip`] where the result is raised to a power.
    #[inline(always)]
    #[must_use]
    pub fn recip_estimate(self) -> Self {
        Self(self.0.recip())
    }

    /// `|x|` per lane.
    #[inline(always)]
    #[must_use]
    pub fn abs(self) -> Self {
        Self(self.0.abs())
    }

    /// Rounds every lane to the nearest integer, ties away from zero, as `f32::round` does.
    #[inline(always)]
    #[must_use]
    pub fn round(self) -> Self {
        Self(self.0.round())
    }

    /// Lanes that are neither infinite nor NaN.
    #[inline(always)]
    #[must_use]
    pub fn is_finite(self) -> Mask8 {
        Mask8(self.0.is_finite())
    }

    /// Integral lanes within `i32` converted to `i32`, whose bits are returned as the lanes of
    /// an `F32x8` (to carry integer fields through [`transpose8`] beside float ones: read them
    /// back with `f32::to_bits`). Other lanes give `i32::MIN` or an unspecified value.
    #[inline(always)]
    #[must_use]
    pub fn to_i32_bits(self) -> Self {
        Self(wide::bytemuck::cast(self.0.fast_trunc_int()))
    }

    /// Lane-wise `a < b`.
    #[inline(always)]
    #[must_use]
    pub fn lt(self, o: Self) -> Mask8 {
        Mask8(self.0.simd_lt(o.0))
    }

    /// Lane-wise `a <= b`.
    #[inline(always)]
    #[must_use]
    pub fn le(self, o: Self) -> Mask8 {
        Mask8(self.0.simd_le(o.0))
    }

    /// Lane-wise `a > b`.
    #[inline(always)]
    #[must_use]
    pub fn gt(self, o: Self) -> Mask8 {
        Mask8(self.0.simd_gt(o.0))
    }

    /// Lane-wise `a >= b`.
    #[inline(always)]
    #[must_use]
    pub fn ge(self, o: Self) -> Mask8 {
        Mask8(self.0.simd_ge(o.0))
    }

    /// Lane-wise `a == b`.
    #[inline(always)]
    #[must_use]
    pub fn eq(self, o: Self) -> Mask8 {
        Mask8(self.0.simd_eq(o.0))
    }

    /// `log2(x)` for finite `x > 0` (see the module doc for its error). Lanes below 1e-30
    /// (zero and negative ones included) give `log2(1e-30) = -99.66`, never NaN.
    #[inline(always)]
    #[must_use]
    pub fn log2(self) -> Self {
        let bits: i32x8 = wide::bytemuck::cast(self.0.fast_max(f32x8::splat(1e-30)));
        // Split x = m 2^e with m in [sqrt(1/2), sqrt(2)).
        let offset = i32x8::splat(0x3f35_04f3); // bits of sqrt(1/2)
        let shifted = bits - offset;
        let e = f32x8::from_i32x8(shifted >> 23u32);
        let m: f32x8 = wide::bytemuck::cast((shifted & i32x8::splat(0x007f_ffff)) + offset);
        // log2(m) = x P(x), x = m - 1 in [-0.293, 0.415], P of degree 7 fitted (least squares
        // on Chebyshev nodes) to log2(1 + x) / x: error below 1.2e-7 in f32. No division;
        // Estrin's scheme keeps the dependency chain short.
        const C: [f32; 8] = [
            1.442_694_8,
            -0.721_357_6,
            0.480_932_3,
            -0.360_064_66,
            0.286_885_1,
            -0.250_497_34,
            0.235_715_54,
            -0.143_023_82,
        ];
        let c = |k: usize| f32x8::splat(C[k]);
        let x = m - f32x8::ONE;
        let x2 = x * x;
        let x4 = x2 * x2;
        let p01 = x.mul_add(c(1), c(0));
        let p23 = x.mul_add(c(3), c(2));
        let p45 = x.mul_add(c(5), c(4));
        let p67 = x.mul_add(c(7), c(6));
        let series = x4.mul_add(x2.mul_add(p67, p45), x2.mul_add(p23, p01));
        Self(x.mul_add(series, e))
    }

    /// `2^x` for `x` in `[-126, 127]` (clamped to that range: below it the result is
    /// `2^-126`, about 1.2e-38).
    #[inline(always)]
    #[must_use]
    pub fn exp2(self) -> Self {
        // Inputs here are at most about 1 (powers of bases <= 1): no upper clamp is needed
        // below 2^127; the lower clamp keeps the exponent bits valid.
        let x = self
            .0
            .fast_max(f32x8::splat(-126.0))
            .fast_min(f32x8::splat(127.0));
        // Round to nearest (the conversion's rounding mode); x is in range, so no fix-ups.
        let n = x.fast_round_int();
        let f = x - f32x8::from_i32x8(n); // [-0.5, 0.5]
        // 2^f = sum (f ln2)^k / k!, k <= 7 (error < 3e-9 relative), by Estrin's scheme.
        let c = |k: i32| {
            let fact: f32 = (1..=k).map(|i| i as f32).product();
            f32x8::splat(std::f32::consts::LN_2.powi(k) / fact)
        };
        let f2 = f * f;
        let f4 = f2 * f2;
        let p01 = f.mul_add(c(1), f32x8::ONE);
        let p23 = f.mul_add(c(3), c(2));
        let p45 = f.mul_add(c(5), c(4));
        let p67 = f.mul_add(c(7), c(6));
        let p = f4.mul_add(f2.mul_add(p67, p45), f2.mul_add(p23, p01));
        let scale: f32x8 = wide::bytemuck::cast((n + i32x8::splat(127)) << 23u32);
        // Below 2^-126 the scale would be a denormal pattern: flush to zero.
        Self(
            x.simd_le(f32x8::splat(-126.0))
                .select(f32x8::ZERO, p * scale),
        )
    }

    /// `base^exp` for `base >= 0` and `exp >= 0`, with `b^0 = 1` for every `b` (the convention
    /// of shininess 0). Bases below 1e-30 (0 and negative ones included) are taken as 1e-30,
    /// so `0^e` is `1e-30^e`: below 1e-30 for `e >= 1`, at most 1e-15 for `e >= 0.5`, which
    /// is invisible in an 8-bit image. See the module doc for the error bound.
    #[inline(always)]
    #[must_use]
    pub fn pow(self, exp: Self) -> Self {
        // Bases below 1e-30 count as 1e-30: their power is below 1e-30 for e >= 1 (2^-126 at
        // the least), and e = 0 gives 2^0 = 1 for every base.
        (exp * self.log2()).exp2()
    }

    /// Converts `[0, 1]` lanes to 8-bit values `round(x * 255)` (clamping first; NaN gives 0,
    /// as `max`/`min` return their second operand for NaN).
    #[inline(always)]
    #[must_use]
    fn unorm8(self) -> i32x8 {
        let scaled = self
            .saturate()
            .mul_add(Self::splat(255.0), Self::splat(0.5));
        scaled.0.fast_trunc_int()
    }

    /// The 8-bit values `round(clamp(x) * 255)` of the lanes.
    #[inline(always)]
    #[must_use]
    pub fn to_u8(self) -> [u8; LANES] {
        let v = self.unorm8().to_array();
        std::array::from_fn(|i| v[i] as u8)
    }
}

/// `x^e` for one exponent `e >= 0` fixed in advance (a material's shininess), planned once and
/// evaluated on many lanes (by the one-side kernel's `power_each`, at any width).
///
/// An integer exponent up to [`Power::MAX_INT`] runs as repeated squaring (at most
/// `2 log2(e)` multiplications instead of a log2 and an exp2): the relative error is below
/// `e * 2^-24`. The base is first raised to `floor = 1e-30^(1/e)`, so that no intermediate
/// power drops below 1e-30: no denormal (and no slow microcode assist) ever occurs, and bases
/// under the floor, whose true power is below 1e-30, give 1e-30, invisible in 8 bits. Other
/// exponents use [`F32x8::pow`]. Negative bases count as 0, and `e = 0` gives 1, as in `pow`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Power {
    exp: f32,
    /// The exponent when it is a small integer (`Some(0)` for `e = 0`).
    int: Option<u32>,
    floor: f32,
}

impl Power {
    /// The largest exponent evaluated by repeated squaring.
    pub const MAX_INT: u32 = 4096;

    /// Plans `x^exp`.
    #[must_use]
    pub fn new(exp: f32) -> Self {
        let int =
            (exp >= 0.0 && exp.fract() == 0.0 && exp <= Self::MAX_INT as f32).then_some(exp as u32);
        let floor = match int {
            Some(n) if n > 0 => 1e-30f32.powf(1.0 / n as f32),
            _ => 0.0,
        };
        Self { exp, int, floor }
    }

    /// The exponent when it is evaluated by repeated squaring (`Some(0)` for `e = 0`).
    #[inline(always)]
    #[must_use]
    pub fn integer(&self) -> Option<u32> {
        self.int
    }

    /// The floor bases are raised to before repeated squaring.
    #[inline(always)]
    #[must_use]
    pub fn floor(&self) -> f32 {
        self.floor
    }

    /// The exponent.
    #[inline(always)]
    #[must_use]
    pub fn exponent(&self) -> f32 {
        self.exp
    }
}

/// The three edge functions of a triangle at the 8 pixels of one block, stepped by whole
/// vectors from block to block and from row to row (the same integers as stepping scalar
/// values and adding the lane offsets: i32 additions commute), with no per-block broadcast:
/// each 8-pixel coverage test is an OR and a compare, and the coverage stays a vector mask
/// up to the depth test's store.
#[derive(Clone, Copy, Debug)]
pub struct EdgeBlock([i32x8; 3]);

impl EdgeBlock {
    /// The values `e[i] + k * step[i]` at the lanes `k` of a block whose first pixel has the
    /// values `e`, for edges that change by `step[i]` per pixel to the right.
    #[inline(always)]
    #[must_use]
    pub fn new(e: [i32; 3], step: [i32; 3]) -> Self {
        let iota = i32x8::new([0, 1, 2, 3, 4, 5, 6, 7]);
        let lane = |i: usize| i32x8::splat(e[i]) + iota * i32x8::splat(step[i]);
        Self([lane(0), lane(1), lane(2)])
    }

    /// The same increments `d[i]` in every lane, for stepping by rows or blocks.
    #[inline(always)]
    #[must_use]
    pub fn delta(d: [i32; 3]) -> [i32x8; 3] {
        d.map(i32x8::splat)
    }

    /// Adds `d` (from [`EdgeBlock::delta`]) to every edge.
    #[inline(always)]
    pub fn step(&mut self, d: &[i32x8; 3]) {
        for (e, d) in self.0.iter_mut().zip(d) {
            *e += *d;
        }
    }

    /// The lanes where all three edge functions are `>= 0`.
    #[inline(always)]
    #[must_use]
    pub fn covered(&self) -> Mask8 {
        let any_negative = self.0[0] | self.0[1] | self.0[2];
        Mask8(wide::bytemuck::cast(any_negative.simd_gt(i32x8::splat(-1))))
    }
}

/// The depth test of the lanes in `mask` of 8 consecutive pixels: where `z < depth`, `depth`
/// becomes `z` and `ids` becomes `id`. `depth` and `ids` must hold at least 8 values from
/// `start`; otherwise nothing is written.
#[inline(always)]
pub fn depth_test8(
    depth: &mut [f32],
    ids: &mut [u32],
    start: usize,
    z: F32x8,
    id: u32,
    mask: Mask8,
) {
    let (Some(d), Some(t)) = (
        depth.get_mut(start..start + LANES),
        ids.get_mut(start..start + LANES),
    ) else {
        return;
    };
    let (Ok(d), Ok(t)) = (
        <&mut [f32; LANES]>::try_from(d),
        <&mut [u32; LANES]>::try_from(t),
    ) else {
        return;
    };
    // Both arrays are read and written whole (they are the tile's own), but not as
    // `store(select(closer, new, load))`: LLVM turns that form into a masked store
    // (`vmaskmovps`), which AMD's Zen cores run microcoded, and which dominated the
    // rasterizer's time on Zen 3 (docs/decisions.md, D17). Masked-off lanes get `z = +inf`,
    // so the depth is `min` (`minps(a, b)` is `a < b ? a : b`: the same lanes as `closer`,
    // NaN included) and the ids an and/xor merge; both compile to plain stores (`objdump -d`
    // of the release binary shows no `maskmov` in `raster_as`).
    let old = f32x8::new(*d);
    let z = mask.0.select(z.0, f32x8::splat(f32::INFINITY));
    let closer = z.simd_lt(old);
    *d = z.fast_min(old).to_array();
    let old_ids = wide::u32x8::new(*t);
    let closer: wide::u32x8 = wide::bytemuck::cast(closer);
    *t = (old_ids ^ ((old_ids ^ wide::u32x8::splat(id)) & closer)).to_array();
}

/// Bit `i` set where `ids[i] != none`: which lanes of a segment are covered.
#[inline(always)]
#[must_use]
pub fn lanes_not_equal(ids: &[u32; LANES], none: u32) -> u8 {
    !(Mask8::lanes_equal(ids, none).bits() as u8)
}

/// Packs three channels in `[0, 1]` into 8-bit RGBA pixels `r | g << 8 | b << 16 | 255 << 24`
/// (the layout of [`crate::model::color::pack`]).
#[inline(always)]
#[must_use]
pub fn pack_rgba8(r: F32x8, g: F32x8, b: F32x8) -> [u32; LANES] {
    let p = r.unorm8() | (g.unorm8() << 8u32) | (b.unorm8() << 16u32) | i32x8::splat(0xff << 24);
    wide::bytemuck::cast(p)
}

impl Add for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self(self.0 + o.0)
    }
}
impl AddAssign for F32x8 {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        self.0 += o.0;
    }
}
impl Sub for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self(self.0 - o.0)
    }
}
impl Mul for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Self(self.0 * o.0)
    }
}
impl Div for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        Self(self.0 / o.0)
    }
}
impl Neg for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self(-self.0)
    }
}

impl Mask8 {
    /// All lanes true.
    #[inline(always)]
    #[must_use]
    pub fn all_true() -> Self {
        Self(f32x8::ZERO.simd_eq(f32x8::ZERO))
    }

    /// All lanes false.
    #[inline(always)]
    #[must_use]
    pub fn all_false() -> Self {
        Self(f32x8::ZERO)
    }

    /// A mask from booleans.
    #[inline(always)]
    #[must_use]
    pub fn from_bools(b: [bool; LANES]) -> Self {
        let t = Self::all_true().0.to_array()[0];
        Self(f32x8::new(std::array::from_fn(
            |i| if b[i] { t } else { 0.0 },
        )))
    }

    /// A mask from one bit per lane (lane 0 in bit 0).
    #[inline(always)]
    #[must_use]
    pub fn from_bits(bits: u8) -> Self {
        let lane_bits = wide::i32x8::new([1, 2, 4, 8, 16, 32, 64, 128]);
        let set = (wide::i32x8::splat(i32::from(bits)) & lane_bits).simd_eq(lane_bits);
        Self(wide::bytemuck::cast(set))
    }

    /// The lanes where `ids[i] == id` ([`lanes_not_equal`] is its complement as bits).
    #[inline(always)]
    #[must_use]
    pub fn lanes_equal(ids: &[u32; LANES], id: u32) -> Self {
        let eq = wide::u32x8::new(*ids).simd_eq(wide::u32x8::splat(id));
        Self(wide::bytemuck::cast(eq))
    }

    /// The lanes where `a[i] == b[i]`.
    #[inline(always)]
    #[must_use]
    pub fn lanes_match(a: &[u32; LANES], b: &[u32; LANES]) -> Self {
        let eq = wide::u32x8::new(*a).simd_eq(wide::u32x8::new(*b));
        Self(wide::bytemuck::cast(eq))
    }

    /// `if self { a } else { b }` per lane, for a u32 value `a` and u32 lanes `b`.
    #[inline(always)]
    #[must_use]
    pub fn select_u32(self, a: u32, b: [u32; LANES]) -> [u32; LANES] {
        let a: f32x8 = wide::bytemuck::cast(wide::u32x8::splat(a));
        let b: f32x8 = wide::bytemuck::cast(wide::u32x8::new(b));
        let r: wide::u32x8 = wide::bytemuck::cast(self.0.select(a, b));
        r.to_array()
    }

    /// `if self { a } else { b }` per lane.
    #[inline(always)]
    #[must_use]
    pub fn select(self, a: F32x8, b: F32x8) -> F32x8 {
        F32x8(self.0.select(a.0, b.0))
    }

    /// `if self { a } else { b }` per lane, for vectors.
    #[inline(always)]
    #[must_use]
    pub fn select3(self, a: Vec3x8, b: Vec3x8) -> Vec3x8 {
        Vec3x8 {
            x: self.select(a.x, b.x),
            y: self.select(a.y, b.y),
            z: self.select(a.z, b.z),
        }
    }

    /// Is any lane true?
    #[inline(always)]
    #[must_use]
    pub fn any(self) -> bool {
        self.0.any()
    }

    /// Are all lanes true?
    #[inline(always)]
    #[must_use]
    pub fn all(self) -> bool {
        self.0.all()
    }

    /// One bit per lane, lane 0 in bit 0.
    #[inline(always)]
    #[must_use]
    pub fn bits(self) -> u32 {
        self.0.to_bitmask()
    }
}

impl BitAnd for Mask8 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Self(self.0 & o.0)
    }
}
impl BitOr for Mask8 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        Self(self.0 | o.0)
    }
}
impl Not for Mask8 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Self(!self.0)
    }
}

/// The 8x8 transpose: lane `k` of row `i` becomes lane `i` of row `k`, turning eight
/// fields of eight items (structure of arrays) into eight items of eight fields.
#[inline(always)]
#[must_use]
pub fn transpose8(rows: [F32x8; LANES]) -> [F32x8; LANES] {
    f32x8::transpose(rows.map(|r| r.0)).map(F32x8)
}

/// Eight 3-vectors, structure of arrays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec3x8 {
    /// The x components.
    pub x: F32x8,
    /// The y components.
    pub y: F32x8,
    /// The z components.
    pub z: F32x8,
}

impl Vec3x8 {
    /// All zero.
    pub const ZERO: Self = Self {
        x: F32x8::ZERO,
        y: F32x8::ZERO,
        z: F32x8::ZERO,
    };

    /// The same vector in every lane.
    #[inline(always)]
    #[must_use]
    pub fn splat(v: Vec3) -> Self {
        Self {
            x: F32x8::splat(v.x),
            y: F32x8::splat(v.y),
            z: F32x8::splat(v.z),
        }
    }

    /// From eight vectors.
    #[must_use]
    pub fn from_vecs(v: [Vec3; LANES]) -> Self {
        Self {
            x: F32x8::new(std::array::from_fn(|i| v[i].x)),
            y: F32x8::new(std::array::from_fn(|i| v[i].y)),
            z: F32x8::new(std::array::from_fn(|i| v[i].z)),
        }
    }

    /// Lane `i` as a glam vector.
    #[must_use]
    pub fn lane(&self, i: usize) -> Vec3 {
        Vec3::new(
            self.x.to_array()[i],
            self.y.to_array()[i],
            self.z.to_array()[i],
        )
    }

    /// Dot product per lane.
    #[inline(always)]
    #[must_use]
    pub fn dot(self, o: Self) -> F32x8 {
        self.x.mul_add(o.x, self.y.mul_add(o.y, self.z * o.z))
    }

    /// Squared length per lane.
    #[inline(always)]
    #[must_use]
    pub fn length_squared(self) -> F32x8 {
        self.dot(self)
    }

    /// Unit vectors; zero lanes stay zero (lanes shorter than 1e-15 are scaled by 1e15 rather
    /// than normalized), never NaN.
    #[inline(always)]
    #[must_use]
    pub fn normalize_or_zero(self) -> Self {
        // A zero vector times a large finite 1/|v| stays zero.
        let inv = self.length_squared().max(F32x8::splat(1e-30)).rsqrt();
        self * inv
    }

    /// Unit vectors and lengths (zero lanes give a zero vector and a length of 1e-15).
    #[inline(always)]
    #[must_use]
    pub fn normalize_and_length(self) -> (Self, F32x8) {
        let len2 = self.length_squared().max(F32x8::splat(1e-30));
        let inv = len2.rsqrt();
        (self * inv, len2 * inv)
    }

    /// `self * s + o` per component.
    #[inline(always)]
    #[must_use]
    pub fn mul_add(self, s: F32x8, o: Self) -> Self {
        Self {
            x: self.x.mul_add(s, o.x),
            y: self.y.mul_add(s, o.y),
            z: self.z.mul_add(s, o.z),
        }
    }

    /// Component-wise product.
    #[inline(always)]
    #[must_use]
    pub fn hadamard(self, o: Self) -> Self {
        Self {
            x: self.x * o.x,
            y: self.y * o.y,
            z: self.z * o.z,
        }
    }
}

impl Add for Vec3x8 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}
impl AddAssign for Vec3x8 {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl Sub for Vec3x8 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}
impl Mul<F32x8> for Vec3x8 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: F32x8) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
}
impl Neg for Vec3x8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lanes(f: impl Fn(usize) -> f32) -> F32x8 {
        F32x8::new(std::array::from_fn(f))
    }

    #[test]
    fn log2_and_exp2_are_accurate() {
        for k in 0..2000 {
            let x = 1e-6f32 * 1.013f32.powi(k);
            let got = F32x8::splat(x).log2().to_array()[3];
            assert!(
                (got - x.log2()).abs() < 3e-6 * x.log2().abs().max(1.0),
                "log2({x}) = {got}"
            );
            let y = -30.0 + 0.03 * k as f32;
            let got = F32x8::splat(y).exp2().to_array()[5];
            let want = y.exp2();
            assert!(
                (got - want).abs() <= 4e-7 * want,
                "exp2({y}) = {got} vs {want}"
            );
        }
    }

    #[test]
    fn pow_matches_powf_with_the_shininess_conventions() {
        let b = lanes(|i| i as f32 / 7.0);
        for s in [0.5f32, 1.0, 8.0, 32.0, 128.0, 1000.0] {
            let got = b.pow(F32x8::splat(s)).to_array();
            for (i, g) in got.iter().enumerate() {
                let want = (i as f32 / 7.0).powf(s);
                // Relative 2e-5; a zero base gives at most 1e-15 (the documented 1e-30^e).
                assert!(
                    (g - want).abs() <= 2e-5 * want.max(1e-30) + 1e-15,
                    "{i}/7 ^ {s}: {g} vs {want}"
                );
            }
        }
        let zero = F32x8::ZERO.pow(F32x8::ZERO).to_array();
        assert_eq!(zero, [1.0; 8], "0^0 = 1 (shininess 0)");
        assert_eq!(F32x8::ZERO.pow(F32x8::splat(3.0)).to_array(), [0.0; 8]);
        assert_eq!(
            F32x8::splat(-0.5).pow(F32x8::splat(3.0)).to_array(),
            [0.0; 8]
        );
    }

    #[test]
    fn rsqrt_is_refined() {
        let x = lanes(|i| 0.001 + i as f32 * 17.3);
        for (i, r) in x.rsqrt().to_array().iter().enumerate() {
            let v = 0.001 + i as f32 * 17.3;
            assert!((r * v.sqrt() - 1.0).abs() < 5e-7, "{v}: {r}");
        }
    }

    #[test]
    fn recip_is_refined() {
        // Attenuation denominators span 1e-30 (c d^2 with d clamped) to beyond 1e30.
        let values = [
            1e-30f32,
            1e-12,
            0.37,
            1.0,
            1.0 + 1e-7,
            3.0,
            1234.5,
            1e20,
            1e30,
        ];
        for k in 0..values.len() {
            let v: [f32; LANES] = std::array::from_fn(|i| values[(i + k) % values.len()]);
            for (r, v) in F32x8::new(v).recip().to_array().iter().zip(v) {
                assert!((r * v - 1.0).abs() < 5e-7, "{v}: {r}");
            }
        }
    }

    #[test]
    fn recip_estimate_is_within_its_documented_bound() {
        // 4,096 values from 1e-30 to 1e30 (attenuation denominators), every mantissa region.
        for k in 0..512 {
            let v: [f32; LANES] = std::array::from_fn(|i| {
                let t = (k * LANES + i) as f32 / (512 * LANES) as f32;
                10f32.powf(-30.0 + 60.0 * t) * (1.0 + 0.123 * i as f32)
            });
            for (r, v) in F32x8::new(v).recip_estimate().to_array().iter().zip(v) {
                let e = (f64::from(*r) * f64::from(v) - 1.0).abs() as f32;
                assert!(e <= 1.5 / 4096.0, "{v}: {r} (relative error {e})");
            }
        }
    }

    #[test]
    fn normalize_or_zero_never_makes_nan() {
        let v = Vec3x8::from_vecs([
            Vec3::ZERO,
            Vec3::new(3.0, 4.0, 0.0),
            Vec3::splat(1e-20),
            Vec3::X,
            Vec3::Y * 1e10,
            Vec3::ZERO,
            Vec3::ONE,
            -Vec3::Z,
        ]);
        let n = v.normalize_or_zero();
        assert_eq!(n.lane(0), Vec3::ZERO);
        assert!((n.lane(1) - Vec3::new(0.6, 0.8, 0.0)).length() < 1e-6);
        assert!(n.lane(2).length() < 1e-4, "tiny lanes stay tiny");
        assert!((n.lane(4) - Vec3::Y).length() < 1e-6);
        let (_, len) = v.normalize_and_length();
        assert!((len.to_array()[1] - 5.0).abs() < 1e-5);
    }

    #[test]
    fn masks_and_quantization() {
        let a = lanes(|i| i as f32);
        let m = a.gt(F32x8::splat(3.5));
        assert_eq!(m.bits(), 0b1111_0000);
        assert!(m.any() && !m.all());
        assert_eq!((!m).bits(), 0b0000_1111);
        assert_eq!(
            Mask8::from_bools([true, false, true, false, false, false, false, true]).bits(),
            0b1000_0101
        );
        let q = lanes(|i| [0.0, 0.5, 1.0, 2.0, -1.0, 127.4 / 255.0, 0.999, 0.002][i]).to_u8();
        assert_eq!(q, [0, 128, 255, 255, 0, 127, 255, 1]);
        assert_eq!(lanes_not_equal(&[7, 9, 9, 7, 7, 7, 7, 1], 7), 0b1000_0110);
        let ids = [7, 9, 9, 7, u32::MAX, 7, 7, 1];
        assert_eq!(Mask8::lanes_equal(&ids, 9).bits(), 0b0000_0110);
        assert_eq!(Mask8::lanes_equal(&ids, u32::MAX).bits(), 0b0001_0000);
        assert_eq!(Mask8::lanes_equal(&ids, 3).bits(), 0);
        // Edges -2 + k, 5 - k and 100 at lanes k: covered where k >= 2 and k <= 5.
        let mut edges = EdgeBlock::new([-2, 5, 100], [1, -1, 0]);
        assert_eq!(edges.covered().bits(), 0b0011_1100);
        // Stepped to 0 + k: an edge value of exactly 0 is inside.
        edges.step(&EdgeBlock::delta([2, 0, 0]));
        assert_eq!(edges.covered().bits(), 0b0011_1111);
        // -1 is outside, in every lane.
        edges.step(&EdgeBlock::delta([0, 0, -101]));
        assert_eq!(edges.covered().bits(), 0);
        let mut d2 = [0.5f32; 8];
        let mut i2 = [3u32; 8];
        depth_test8(
            &mut d2,
            &mut i2,
            0,
            F32x8::splat(0.1),
            9,
            Mask8::from_bits(0b0000_0101),
        );
        assert_eq!(i2, [9, 3, 9, 3, 3, 3, 3, 3]);
        let mut depth = [0.5f32; 10];
        let mut ids = [3u32; 10];
        depth_test8(
            &mut depth,
            &mut ids,
            1,
            lanes(|i| i as f32 * 0.1),
            9,
            Mask8::all_true(),
        );
        assert_eq!(ids, [3, 9, 9, 9, 9, 9, 3, 3, 3, 3]);
        assert_eq!(depth[1..6], [0.0, 0.1, 0.2, 0.3, 0.4]);
        assert_eq!(depth[6..9], [0.5, 0.5, 0.5]);
        let px = pack_rgba8(F32x8::ONE, F32x8::splat(0.5), F32x8::ZERO);
        assert_eq!(px, [0xff00_80ff; 8]);
        assert_eq!(F32x8::load(&[1.0; 7], 0), None);
    }

    /// The depth test against its definition (`z < depth` on the lanes of the mask, nothing
    /// else written), on the values where a min/merge formulation could go wrong: NaN, ties,
    /// signed zeros, infinities, masked-off lanes nearer than the depth.
    #[test]
    fn depth_test_is_less_on_masked_lanes() {
        let specials = [
            f32::NAN,
            0.0,
            -0.0,
            0.5,
            0.25,
            1.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -1.0,
            1e-30,
        ];
        for (k, &old) in specials.iter().enumerate() {
            for mask in [0u8, 0xff, 0b1010_0110, 0b0101_1001] {
                let z: [f32; LANES] = std::array::from_fn(|i| specials[(i + k) % specials.len()]);
                let mut depth = [old; LANES];
                let mut ids: [u32; LANES] = std::array::from_fn(|i| 100 + i as u32);
                depth_test8(
                    &mut depth,
                    &mut ids,
                    0,
                    F32x8::new(z),
                    7,
                    Mask8::from_bits(mask),
                );
                for i in 0..LANES {
                    let pass = mask & (1 << i) != 0 && z[i] < old;
                    let (d, id) = if pass {
                        (z[i], 7)
                    } else {
                        (old, 100 + i as u32)
                    };
                    assert_eq!(
                        depth[i].to_bits(),
                        d.to_bits(),
                        "depth {old} z {} lane {i}",
                        z[i]
                    );
                    assert_eq!(ids[i], id, "id, depth {old} z {} lane {i}", z[i]);
                }
            }
        }
    }
}
