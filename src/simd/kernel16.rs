//! The one-side kernel on 16 lanes with AVX-512, chosen at run time.
//!
//! On a CPU with AVX-512 (F and DQ), two 8-pixel segments that see the same side of the same
//! object are shaded together in 512-bit registers: twice the lanes per instruction, and 32
//! registers instead of 16. This is the one-side kernel of [`super::kernel8`]
//! (`OneSide::shade`: the same terms, in the same order) written in `core::arch` intrinsics
//! and compiled with `#[target_feature]`; it is entered only through an
//! [`Avx512`](super::avx512::Avx512) token, which exists only after
//! `is_x86_feature_detected!` found the features. That entry is this module's `unsafe`
//! block.
//!
//! What differs from the 8-lane kernel, by rounding only:
//! - `1/sqrt` starts from `vrsqrt14ps` (14 bits, against about 12) and takes the same Newton
//!   step: relative error about 1e-8 before rounding.
//! - For an even integer shininess both kernels raise `(n.h)^2` to half of it, by a refined
//!   reciprocal (`vrcp14ps` here, `rcpps` there); for an odd one Blinn's `1/sqrt(2 + 2 l.v)`
//!   is the refined `vrsqrt14ps` above.
//! - The attenuation `1/(a + b d + c d^2)` is `vrcp14ps` alone, where the 8-lane kernel
//!   refines `rcpps` with a Newton step (`F32x8::recip`): relative error below 2^-14, so a
//!   light's term is off by at most 6.1e-5 of full scale and ten lights stay within a sixth
//!   of an 8-bit level. Neither kernel uses the divider per light; it does not get wider
//!   with the registers, and on 16 lanes it would be the bottleneck.
//!
//! It is held to the scalar reference by the same tests as the 8-lane kernel: a proptest of
//! the kernel itself (`tests/kernel.rs`) and the whole-image comparison of every example.

#[cfg(target_arch = "x86_64")]
mod imp {
    use std::arch::x86_64::{
        __m512, _CMP_GT_OQ, _mm512_add_ps, _mm512_castps256_ps512, _mm512_castps512_ps256,
        _mm512_castsi512_si256, _mm512_cmp_ps_mask, _mm512_cvttps_epi32, _mm512_extractf32x8_ps,
        _mm512_extracti32x8_epi32, _mm512_fmadd_ps, _mm512_fmsub_ps, _mm512_fnmadd_ps,
        _mm512_insertf32x8, _mm512_maskz_mul_ps, _mm512_max_ps, _mm512_min_ps, _mm512_mul_ps,
        _mm512_or_si512, _mm512_rcp14_ps, _mm512_rsqrt14_ps, _mm512_set1_epi32, _mm512_set1_ps,
        _mm512_slli_epi32, _mm512_sub_ps,
    };

    use glam::Vec3;
    use wide::bytemuck::cast;

    use crate::simd::avx512::Avx512;
    use crate::simd::kernel8::{LightProducts, OneSide, PlainLight, quantize8};
    use crate::simd::{F32x8, LANES, Vec3x8};

    impl Avx512 {
        /// The packed pixels of two segments (points in `a`, normals in `b`, normalized
        /// here) whose 16 lanes all see side `side` of the one-side kernel `one`, whose light
        /// products are `products`; quantized through the sRGB curve when `srgb`. The side's
        /// shininess must be an integer power ([`crate::simd::Power::integer`]; the caller
        /// checks).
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
                shade16(one, points, normals, side, products, srgb)
            }
        }
    }

    /// Sixteen 3-vectors, structure of arrays.
    #[derive(Clone, Copy)]
    struct V3 {
        x: __m512,
        y: __m512,
        z: __m512,
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn splat(v: f32) -> __m512 {
        _mm512_set1_ps(v)
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn splat3(v: Vec3) -> V3 {
        V3 {
            x: splat(v.x),
            y: splat(v.y),
            z: splat(v.z),
        }
    }

    /// Lanes 0-7 from `lo`, 8-15 from `hi`.
    #[target_feature(enable = "avx512f,avx512dq")]
    #[inline]
    fn join(lo: F32x8, hi: F32x8) -> __m512 {
        _mm512_insertf32x8::<1>(_mm512_castps256_ps512(lo.to_m256()), hi.to_m256())
    }

    #[target_feature(enable = "avx512f,avx512dq")]
    #[inline]
    fn join3(lo: Vec3x8, hi: Vec3x8) -> V3 {
        V3 {
            x: join(lo.x, hi.x),
            y: join(lo.y, hi.y),
            z: join(lo.z, hi.z),
        }
    }

    /// The two halves of 16 lanes.
    #[target_feature(enable = "avx512f,avx512dq")]
    #[inline]
    fn split3(v: V3) -> [Vec3x8; 2] {
        let half = |lo, hi| (F32x8::from_m256(lo), F32x8::from_m256(hi));
        let (x0, x1) = half(
            _mm512_castps512_ps256(v.x),
            _mm512_extractf32x8_ps::<1>(v.x),
        );
        let (y0, y1) = half(
            _mm512_castps512_ps256(v.y),
            _mm512_extractf32x8_ps::<1>(v.y),
        );
        let (z0, z1) = half(
            _mm512_castps512_ps256(v.z),
            _mm512_extractf32x8_ps::<1>(v.z),
        );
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

    /// `a.b`, in the 8-lane kernel's order.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn dot(a: V3, b: V3) -> __m512 {
        _mm512_fmadd_ps(a.x, b.x, _mm512_fmadd_ps(a.y, b.y, _mm512_mul_ps(a.z, b.z)))
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn scale(v: V3, s: __m512) -> V3 {
        V3 {
            x: _mm512_mul_ps(v.x, s),
            y: _mm512_mul_ps(v.y, s),
            z: _mm512_mul_ps(v.z, s),
        }
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn sub3(a: V3, b: V3) -> V3 {
        V3 {
            x: _mm512_sub_ps(a.x, b.x),
            y: _mm512_sub_ps(a.y, b.y),
            z: _mm512_sub_ps(a.z, b.z),
        }
    }

    /// `a * s + o`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn mul_add3(a: V3, s: __m512, o: V3) -> V3 {
        V3 {
            x: _mm512_fmadd_ps(a.x, s, o.x),
            y: _mm512_fmadd_ps(a.y, s, o.y),
            z: _mm512_fmadd_ps(a.z, s, o.z),
        }
    }

    /// Clamps to `[0, 1]` (as `F32x8::saturate`).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn saturate(c: __m512) -> __m512 {
        _mm512_min_ps(_mm512_max_ps(c, splat(0.0)), splat(1.0))
    }

    /// `1/sqrt(x)`: the 14-bit estimate and one Newton step,
    /// `y' = 1.5 y - (0.5 x y^2) y` (as `F32x8::rsqrt`).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn rsqrt(x: __m512) -> __m512 {
        let y = _mm512_rsqrt14_ps(x);
        let u = _mm512_mul_ps(_mm512_mul_ps(x, splat(0.5)), _mm512_mul_ps(y, y));
        _mm512_fnmadd_ps(u, y, _mm512_mul_ps(y, splat(1.5)))
    }

    /// `1/x`: the 14-bit estimate and one Newton step, `r' = r + r (1 - x r)` (as
    /// `F32x8::recip`).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn recip(x: __m512) -> __m512 {
        let r = _mm512_rcp14_ps(x);
        _mm512_fmadd_ps(_mm512_fnmadd_ps(x, r, splat(1.0)), r, r)
    }

    /// `v / |v|`, zero for a zero vector (as `Vec3x8::normalize_or_zero`).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn normalize_or_zero(v: V3) -> V3 {
        scale(v, rsqrt(_mm512_max_ps(dot(v, v), splat(1e-30))))
    }

    /// `x^n` for `K` vectors by repeated squaring from `max(x, floor)`, as
    /// [`crate::simd::Power::eval_each`].
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn power_each<const K: usize>(mut n: u32, floor: f32, xs: &mut [__m512; K]) {
        if n == 0 {
            *xs = [splat(1.0); K];
            return;
        }
        let floor = splat(floor);
        let mut base = *xs;
        for b in &mut base {
            *b = _mm512_max_ps(*b, floor);
        }
        while n & 1 == 0 {
            for b in &mut base {
                *b = _mm512_mul_ps(*b, *b);
            }
            n >>= 1;
        }
        let mut acc = base;
        n >>= 1;
        while n > 0 {
            for b in &mut base {
                *b = _mm512_mul_ps(*b, *b);
            }
            if n & 1 == 1 {
                for (a, b) in acc.iter_mut().zip(&base) {
                    *a = _mm512_mul_ps(*a, *b);
                }
            }
            n >>= 1;
        }
        *xs = acc;
    }

    /// The point-dependent inputs of every light.
    #[derive(Clone, Copy)]
    struct Surface {
        p: V3,
        n: V3,
        v: V3,
        n_dot_v: __m512,
    }

    /// One light's `n.l`, specular base and attenuation at the surface points.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn light_terms(
        one: &OneSide,
        light: &PlainLight,
        at: &Surface,
        squared: bool,
    ) -> (__m512, __m512, __m512) {
        let Surface { p, n, v, n_dot_v } = *at;
        let mut gain = splat(1.0);
        let (n_dot_l, l_dot_v);
        if light.point {
            let to_light = sub3(splat3(light.at), p);
            let len2 = _mm512_max_ps(dot(to_light, to_light), splat(1e-30));
            let inv = rsqrt(len2);
            if let Some([a, b, c]) = light.attenuation {
                let d = _mm512_mul_ps(len2, inv);
                let q = _mm512_fmadd_ps(_mm512_fmadd_ps(d, splat(c), splat(b)), d, splat(a));
                gain = _mm512_rcp14_ps(q);
            }
            n_dot_l = _mm512_mul_ps(dot(n, to_light), inv);
            l_dot_v = _mm512_mul_ps(dot(to_light, v), inv);
        } else {
            let l = splat3(light.at);
            n_dot_l = dot(n, l);
            l_dot_v = dot(l, v);
        }
        let base = if one.blinn {
            let len2 = _mm512_max_ps(
                _mm512_fmadd_ps(l_dot_v, splat(2.0), splat(2.0)),
                splat(1e-12),
            );
            let num = _mm512_add_ps(n_dot_l, n_dot_v);
            if squared {
                // `(n.h)^2 = num^2 / |l + v|^2`, zero where `n.h < 0`, as the 8 lanes.
                let num = _mm512_max_ps(num, splat(0.0));
                _mm512_mul_ps(_mm512_mul_ps(num, num), recip(len2))
            } else {
                _mm512_mul_ps(num, rsqrt(len2))
            }
        } else {
            _mm512_fmsub_ps(_mm512_add_ps(n_dot_l, n_dot_l), n_dot_v, l_dot_v)
        };
        (n_dot_l, base, gain)
    }

    /// Adds one light's diffuse and specular terms (and attenuated ambient), given its
    /// `n.l`, powered specular base and attenuation.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn accumulate(
        one: &OneSide,
        pr: &LightProducts,
        (n_dot_l, powered, gain): (__m512, __m512, __m512),
        color: &mut V3,
    ) {
        let zero = splat(0.0);
        // No highlight on the dark side (a NaN n.l compares false, as in the 8 lanes).
        let lit = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(n_dot_l, zero);
        let s = _mm512_maskz_mul_ps(lit, powered, gain);
        let d = _mm512_mul_ps(_mm512_max_ps(n_dot_l, zero), gain);
        *color = mul_add3(splat3(pr.diffuse), d, *color);
        *color = mul_add3(splat3(pr.specular), s, *color);
        if one.attenuate_ambient {
            *color = mul_add3(splat3(pr.ambient), gain, *color);
        }
    }

    /// Four lights phase by phase (geometry, powers, sums), as `OneSide::group`, written out
    /// so that every value stays in a register.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn group4(
        one: &OneSide,
        lights: &[PlainLight; 4],
        products: &[LightProducts; 4],
        (n_pow, floor, squared): (u32, f32, bool),
        at: &Surface,
        color: &mut V3,
    ) {
        let t0 = light_terms(one, &lights[0], at, squared);
        let t1 = light_terms(one, &lights[1], at, squared);
        let t2 = light_terms(one, &lights[2], at, squared);
        let t3 = light_terms(one, &lights[3], at, squared);
        let mut base = [t0.1, t1.1, t2.1, t3.1];
        power_each(n_pow, floor, &mut base);
        accumulate(one, &products[0], (t0.0, base[0], t0.2), color);
        accumulate(one, &products[1], (t1.0, base[1], t1.2), color);
        accumulate(one, &products[2], (t2.0, base[2], t2.2), color);
        accumulate(one, &products[3], (t3.0, base[3], t3.2), color);
    }

    /// One light.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn group1(
        one: &OneSide,
        light: &PlainLight,
        pr: &LightProducts,
        (n_pow, floor, squared): (u32, f32, bool),
        at: &Surface,
        color: &mut V3,
    ) {
        let t = light_terms(one, light, at, squared);
        let mut base = [t.1];
        power_each(n_pow, floor, &mut base);
        accumulate(one, pr, (t.0, base[0], t.2), color);
    }

    /// `OneSide::shade` on 16 lanes.
    #[target_feature(enable = "avx512f,avx512dq")]
    fn shade16(
        one: &OneSide,
        [pa, pb]: [Vec3x8; 2],
        [na, nb]: [Vec3x8; 2],
        side: usize,
        products: &[LightProducts],
        srgb: bool,
    ) -> [[u32; LANES]; 2] {
        let Some(terms) = one.sides.get(side) else {
            return [[0; LANES]; 2];
        };
        // Blinn with an even shininess `s`: `((n.h)^2)^(s/2)`, as the 8 lanes.
        let (power, squared) = terms.specular_power();
        let power = (power.integer().unwrap_or(0), power.floor(), squared);
        let p = join3(pa, pb);
        let n = normalize_or_zero(join3(na, nb));
        let n = if terms.flip {
            sub3(splat3(Vec3::ZERO), n)
        } else {
            n
        };
        let v = if one.local_viewer {
            normalize_or_zero(sub3(splat3(one.eye), p))
        } else {
            splat3(one.backward)
        };
        let at = Surface {
            p,
            n,
            v,
            n_dot_v: dot(n, v),
        };
        let mut color = splat3(terms.base);
        let mut light_groups = one.lights.chunks_exact(4);
        let mut product_groups = products.chunks_exact(4);
        for (l, pr) in (&mut light_groups).zip(&mut product_groups) {
            if let (Ok(l), Ok(pr)) = (<&[PlainLight; 4]>::try_from(l), <&[_; 4]>::try_from(pr)) {
                group4(one, l, pr, power, &at, &mut color);
            }
        }
        for (l, pr) in light_groups
            .remainder()
            .iter()
            .zip(product_groups.remainder())
        {
            group1(one, l, pr, power, &at, &mut color);
        }
        let color = V3 {
            x: saturate(color.x),
            y: saturate(color.y),
            z: saturate(color.z),
        };
        if srgb {
            let [lo, hi] = split3(color);
            return [quantize8(lo, srgb), quantize8(hi, srgb)];
        }
        pack16(color)
    }

    /// Linear colors in `[0, 1]` to packed pixels, as `quantize8` without sRGB:
    /// `trunc(c * 255 + 0.5)` per channel (the same fused multiply-add), `r | g << 8 |
    /// b << 16 | 255 << 24`.
    #[target_feature(enable = "avx512f,avx512dq")]
    #[inline]
    fn pack16(c: V3) -> [[u32; LANES]; 2] {
        let q = |v| _mm512_cvttps_epi32(_mm512_fmadd_ps(v, splat(255.0), splat(0.5)));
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
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl Avx512 {
    pub(crate) fn shade(
        self,
        _: &crate::simd::kernel8::OneSide,
        _: [crate::simd::Vec3x8; 2],
        _: [crate::simd::Vec3x8; 2],
        _: usize,
        _: &[crate::simd::kernel8::LightProducts],
        _: bool,
    ) -> [[u32; crate::simd::LANES]; 2] {
        match self.0 {}
    }
}
