//! The one-side kernel on 16 lanes with AVX-512, chosen at run time.
//!
//! On a CPU with AVX-512 (F and DQ), two 8-pixel segments that see the same side of the same
//! object are shaded together in 512-bit registers: twice the lanes per instruction, and 32
//! registers instead of 16. The algorithm is the one the 8-lane kernel runs
//! ([`super::one_side`], `OneSide::shade_lanes`), instantiated here with
//! [`Avx512`](super::avx512::Avx512) as its `Simd` token: this module gives only the 16-lane
//! operations, in `core::arch` intrinsics, and the entry compiled with `#[target_feature]`
//! that the whole kernel is inlined into. The token exists only after
//! `is_x86_feature_detected!` found the features, so every intrinsic here runs only on a CPU
//! that has it: that is the safety argument of each of this module's `unsafe` blocks.
//!
//! What the width decides, by rounding only:
//! - `1/sqrt` starts from `vrsqrt14ps` (14 bits, against about 12 for `rsqrtps`) and takes
//!   the same Newton step: relative error about 1e-8 before rounding. The refined `1/x`
//!   likewise starts from `vrcp14ps`.
//! - The attenuation `1/(a + b d + c d^2)` is `vrcp14ps` alone (relative error below 2^-14;
//!   the 8-lane kernel's `rcpps` alone is within 1.5 * 2^-12): a light's term is off by at
//!   most 6.1e-5 of full scale. Neither width uses the divider per light; it does not get
//!   wider with the registers, and on 16 lanes it would be the bottleneck.
//! - Constants (light products, attenuation) are scalars that the multiply-adds broadcast
//!   from memory (AVX-512's embedded broadcast), where the 8-lane kernel reads them
//!   pre-broadcast (D30); lights go in groups of four, where AVX2's 16 registers hold two
//!   (D28).
//!
//! It is held to the scalar reference by the same tests as the 8-lane kernel: one proptest
//! body over every kernel (`tests/it/kernel.rs`) and the whole-image comparison of every
//! example.

#[cfg(target_arch = "x86_64")]
mod imp {
    use std::arch::x86_64::{
        __m512, _CMP_GT_OQ, _mm512_add_ps, _mm512_castps_si512, _mm512_castps256_ps512,
        _mm512_castps512_ps256, _mm512_castsi512_ps, _mm512_castsi512_si256, _mm512_cmp_ps_mask,
        _mm512_cvttps_epi32, _mm512_extractf32x8_ps, _mm512_extracti32x8_epi32, _mm512_fmadd_ps,
        _mm512_fmsub_ps, _mm512_fnmadd_ps, _mm512_insertf32x8, _mm512_maskz_mul_ps, _mm512_max_ps,
        _mm512_min_ps, _mm512_mul_ps, _mm512_or_si512, _mm512_rcp14_ps, _mm512_rsqrt14_ps,
        _mm512_set1_epi32, _mm512_set1_ps, _mm512_slli_epi32, _mm512_sub_ps, _mm512_xor_si512,
    };

    use wide::bytemuck::cast;

    use crate::simd::avx512::Avx512;
    use crate::simd::kernel8::quantize8;
    use crate::simd::one_side::{LightProducts, OneSide, PlainLight, Simd, V3, splat3};
    use crate::simd::{F32x8, LANES, Vec3x8};

    /// `$body`, AVX-512 F and DQ intrinsics, inside an `Avx512` method.
    macro_rules! avx512 {
        ($body:expr) => {{
            #[allow(unsafe_code)]
            // SAFETY: the body needs AVX-512 F and DQ; it runs in a method of `Avx512`, whose
            // value exists only once `Avx512::detect` found them (and VL and BW) on this CPU.
            unsafe {
                $body
            }
        }};
    }

    impl Simd for Avx512 {
        type F = __m512;
        /// Scalars: the multiply-adds broadcast them from memory.
        type Products = LightProducts;
        const GROUP: usize = 4;

        #[inline(always)]
        fn splat(self, v: f32) -> __m512 {
            avx512!(_mm512_set1_ps(v))
        }
        #[inline(always)]
        fn add(self, a: __m512, b: __m512) -> __m512 {
            avx512!(_mm512_add_ps(a, b))
        }
        #[inline(always)]
        fn sub(self, a: __m512, b: __m512) -> __m512 {
            avx512!(_mm512_sub_ps(a, b))
        }
        #[inline(always)]
        fn mul(self, a: __m512, b: __m512) -> __m512 {
            avx512!(_mm512_mul_ps(a, b))
        }
        #[inline(always)]
        fn neg(self, a: __m512) -> __m512 {
            avx512!(_mm512_castsi512_ps(_mm512_xor_si512(
                _mm512_castps_si512(a),
                _mm512_set1_epi32(i32::MIN)
            )))
        }
        #[inline(always)]
        fn mul_add(self, a: __m512, b: __m512, c: __m512) -> __m512 {
            avx512!(_mm512_fmadd_ps(a, b, c))
        }
        #[inline(always)]
        fn mul_sub(self, a: __m512, b: __m512, c: __m512) -> __m512 {
            avx512!(_mm512_fmsub_ps(a, b, c))
        }
        #[inline(always)]
        fn max(self, a: __m512, b: __m512) -> __m512 {
            avx512!(_mm512_max_ps(a, b))
        }
        #[inline(always)]
        fn min(self, a: __m512, b: __m512) -> __m512 {
            avx512!(_mm512_min_ps(a, b))
        }
        /// The 14-bit estimate and one Newton step, `y' = 1.5 y - (0.5 x y^2) y` (as
        /// `F32x8::rsqrt`).
        #[inline(always)]
        fn rsqrt(self, x: __m512) -> __m512 {
            let y = avx512!(_mm512_rsqrt14_ps(x));
            let u = self.mul(self.mul(x, self.splat(0.5)), self.mul(y, y));
            avx512!(_mm512_fnmadd_ps(u, y, self.mul(y, self.splat(1.5))))
        }
        /// The 14-bit estimate and one Newton step, `r' = r + r (1 - x r)` (as
        /// `F32x8::recip`).
        #[inline(always)]
        fn recip(self, x: __m512) -> __m512 {
            let r = self.recip_estimate(x);
            let e = avx512!(_mm512_fnmadd_ps(x, r, self.splat(1.0)));
            self.mul_add(e, r, r)
        }
        #[inline(always)]
        fn recip_estimate(self, x: __m512) -> __m512 {
            avx512!(_mm512_rcp14_ps(x))
        }
        /// Each half by `F32x8::pow`.
        #[inline(always)]
        fn pow(self, x: __m512, e: f32) -> __m512 {
            let [lo, hi] = self.halves(x);
            let e = F32x8::splat(e);
            self.join(lo.pow(e), hi.pow(e))
        }
        #[inline(always)]
        fn lit_mul(self, n_dot_l: __m512, a: __m512, b: __m512) -> __m512 {
            // A NaN n.l compares false, as on 8 lanes.
            let lit = avx512!(_mm512_cmp_ps_mask::<_CMP_GT_OQ>(n_dot_l, self.splat(0.0)));
            avx512!(_mm512_maskz_mul_ps(lit, a, b))
        }
        #[inline(always)]
        fn attenuation(self, light: &PlainLight) -> Option<[__m512; 3]> {
            light.attenuation.map(|k| k.map(|c| self.splat(c)))
        }
        #[inline(always)]
        fn diffuse(self, p: &LightProducts) -> V3<__m512> {
            splat3(self, p.diffuse)
        }
        #[inline(always)]
        fn specular(self, p: &LightProducts) -> V3<__m512> {
            splat3(self, p.specular)
        }
        #[inline(always)]
        fn ambient(self, p: &LightProducts) -> V3<__m512> {
            splat3(self, p.ambient)
        }
    }

    impl Avx512 {
        /// The packed pixels of two segments (points in `a`, normals in `b`, normalized
        /// here) whose 16 lanes all see side `side` of the one-side kernel `one`, whose light
        /// products are `products`; quantized through the sRGB curve when `srgb`.
        #[inline]
        pub(crate) fn shade(
            self,
            one: &OneSide,
            points: [Vec3x8; 2],
            normals: [Vec3x8; 2],
            side: usize,
            products: &[LightProducts],
            srgb: bool,
        ) -> [[u32; LANES]; 2] {
            #[allow(unsafe_code)]
            // SAFETY: `shade16` needs AVX-512 F and DQ, and an `Avx512` is only made by
            // `detect`, after `is_x86_feature_detected!` found both on the running CPU.
            unsafe {
                shade16(self, one, points, normals, side, products, srgb)
            }
        }

        /// Lanes 0-7 from `lo`, 8-15 from `hi`.
        #[inline(always)]
        fn join(self, lo: F32x8, hi: F32x8) -> __m512 {
            avx512!(_mm512_insertf32x8::<1>(
                _mm512_castps256_ps512(lo.to_m256()),
                hi.to_m256()
            ))
        }

        /// The two halves of 16 lanes.
        #[inline(always)]
        fn halves(self, v: __m512) -> [F32x8; 2] {
            avx512!([
                F32x8::from_m256(_mm512_castps512_ps256(v)),
                F32x8::from_m256(_mm512_extractf32x8_ps::<1>(v)),
            ])
        }

        #[inline(always)]
        fn join3(self, [lo, hi]: [Vec3x8; 2]) -> V3<__m512> {
            V3 {
                x: self.join(lo.x, hi.x),
                y: self.join(lo.y, hi.y),
                z: self.join(lo.z, hi.z),
            }
        }

        #[inline(always)]
        fn split3(self, v: V3<__m512>) -> [Vec3x8; 2] {
            let ([x0, x1], [y0, y1], [z0, z1]) =
                (self.halves(v.x), self.halves(v.y), self.halves(v.z));
            [
                Vec3x8 {
                    x: x0,
                    y: y0,
                    z: z0,
                },
                Vec3x8 {
                    x: x1,
                    y: y1,
                    z: z1,
                },
            ]
        }

        /// Linear colors in `[0, 1]` to packed pixels, as `quantize8` without sRGB:
        /// `trunc(c * 255 + 0.5)` per channel (the same fused multiply-add), `r | g << 8 |
        /// b << 16 | 255 << 24`.
        #[inline(always)]
        fn pack16(self, c: V3<__m512>) -> [[u32; LANES]; 2] {
            let q = |v| {
                avx512!(_mm512_cvttps_epi32(_mm512_fmadd_ps(
                    v,
                    self.splat(255.0),
                    self.splat(0.5)
                )))
            };
            avx512!({
                let rg = _mm512_or_si512(q(c.x), _mm512_slli_epi32::<8>(q(c.y)));
                let ba = _mm512_or_si512(
                    _mm512_slli_epi32::<16>(q(c.z)),
                    _mm512_set1_epi32(0xff << 24),
                );
                let p = _mm512_or_si512(rg, ba);
                [
                    cast(_mm512_castsi512_si256(p)),
                    cast(_mm512_extracti32x8_epi32::<1>(p)),
                ]
            })
        }
    }

    /// The one-side kernel on 16 lanes, compiled with AVX-512: everything it calls is
    /// `#[inline(always)]`, so the generic algorithm and the intrinsics are inlined here.
    #[target_feature(enable = "avx512f,avx512dq")]
    fn shade16(
        s: Avx512,
        one: &OneSide,
        points: [Vec3x8; 2],
        normals: [Vec3x8; 2],
        side: usize,
        products: &[LightProducts],
        srgb: bool,
    ) -> [[u32; LANES]; 2] {
        let color = one.shade_lanes(s, s.join3(points), s.join3(normals), side, products);
        if srgb {
            let [lo, hi] = s.split3(color);
            return [quantize8(lo, srgb), quantize8(hi, srgb)];
        }
        s.pack16(color)
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl crate::simd::avx512::Avx512 {
    pub(crate) fn shade(
        self,
        _: &crate::simd::one_side::OneSide,
        _: [crate::simd::Vec3x8; 2],
        _: [crate::simd::Vec3x8; 2],
        _: usize,
        _: &[crate::simd::one_side::LightProducts],
        _: bool,
    ) -> [[u32; crate::simd::LANES]; 2] {
        match self.0 {}
    }
}
