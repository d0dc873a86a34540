//! The one-side kernel, written once for every lane width: the lighting equation for a group
//! of points that all see one side of one object under lights without spots, with everything
//! that depends only on the side or the light folded in advance.
//!
//! The algorithm is generic over `Simd`, a token type whose methods are the lane operations
//! (the `S: Simd` pattern of vello_cpu's fine kernels): the 8-lane kernel
//! ([`super::kernel8`], `wide` on every x86-64 CPU) and the 16-lane kernel
//! ([`super::kernel16`], AVX-512 behind its run-time token) are this code instantiated at
//! their widths. What differs between them is only what a width decides: its lane type, how a
//! constant is read (D30), the lights per group (D28), and the hardware estimates behind
//! `rsqrt` and `recip` (see `kernel16`).

use glam::Vec3;

use crate::model::lighting::{Light, LightSource, Lighting, Material, SpecularModel};
use crate::simd::{F32x8, Power};

/// The lane operations the one-side kernel is written in. A value of the implementing type
/// is a token (zero-sized): for a width that needs run-time detection it proves that the
/// CPU has the instructions, and every method takes it.
pub(crate) trait Simd: Copy {
    /// A vector of `f32` lanes.
    type F: Copy;
    /// One light's products (`kd * Ld`, `ks * Ls`, `ka * La`) as this width reads them.
    type Products;
    /// Lights evaluated together, phase by phase (docs/decisions.md, D28): 2 or 4.
    const GROUP: usize;

    fn splat(self, v: f32) -> Self::F;
    fn add(self, a: Self::F, b: Self::F) -> Self::F;
    fn sub(self, a: Self::F, b: Self::F) -> Self::F;
    fn mul(self, a: Self::F, b: Self::F) -> Self::F;
    fn neg(self, a: Self::F) -> Self::F;
    /// `a * b + c`, fused.
    fn mul_add(self, a: Self::F, b: Self::F, c: Self::F) -> Self::F;
    /// `a * b - c`, fused.
    fn mul_sub(self, a: Self::F, b: Self::F, c: Self::F) -> Self::F;
    /// Lane-wise maximum; a NaN in `a` gives `b`.
    fn max(self, a: Self::F, b: Self::F) -> Self::F;
    /// Lane-wise minimum; a NaN in `a` gives `b`.
    fn min(self, a: Self::F, b: Self::F) -> Self::F;
    /// `1/sqrt(x)`: the hardware estimate and one Newton step.
    fn rsqrt(self, x: Self::F) -> Self::F;
    /// `1/x`: the hardware estimate and one Newton step.
    fn recip(self, x: Self::F) -> Self::F;
    /// `1/x`: the hardware estimate alone (for a factor that scales a result linearly).
    fn recip_estimate(self, x: Self::F) -> Self::F;
    /// `x^e` for a non-integer `e` (`x <= 0` gives 0), as [`F32x8::pow`].
    fn pow(self, x: Self::F, e: f32) -> Self::F;
    /// `a * b` where `n_dot_l > 0`, else 0 (also where `n_dot_l` is NaN).
    fn lit_mul(self, n_dot_l: Self::F, a: Self::F, b: Self::F) -> Self::F;
    /// A light's attenuation coefficients `(a, b, c)`, unless they are `(1, 0, 0)`.
    fn attenuation(self, light: &PlainLight) -> Option<[Self::F; 3]>;
    /// `kd * Ld`.
    fn diffuse(self, p: &Self::Products) -> V3<Self::F>;
    /// `ks * Ls`.
    fn specular(self, p: &Self::Products) -> V3<Self::F>;
    /// `ka * La`.
    fn ambient(self, p: &Self::Products) -> V3<Self::F>;
}

/// 3-vectors in lanes, structure of arrays.
#[derive(Clone, Copy, Debug)]
pub(crate) struct V3<F> {
    pub(crate) x: F,
    pub(crate) y: F,
    pub(crate) z: F,
}

/// `v` in every lane.
#[inline(always)]
pub(crate) fn splat3<S: Simd>(s: S, v: Vec3) -> V3<S::F> {
    V3 {
        x: s.splat(v.x),
        y: s.splat(v.y),
        z: s.splat(v.z),
    }
}

/// `a.b`, as `x * x' + (y * y' + z * z')` with two fused multiply-adds.
#[inline(always)]
fn dot<S: Simd>(s: S, a: V3<S::F>, b: V3<S::F>) -> S::F {
    s.mul_add(a.x, b.x, s.mul_add(a.y, b.y, s.mul(a.z, b.z)))
}

#[inline(always)]
fn sub3<S: Simd>(s: S, a: V3<S::F>, b: V3<S::F>) -> V3<S::F> {
    V3 {
        x: s.sub(a.x, b.x),
        y: s.sub(a.y, b.y),
        z: s.sub(a.z, b.z),
    }
}

/// `a * k + o` per component.
#[inline(always)]
fn mul_add3<S: Simd>(s: S, a: V3<S::F>, k: S::F, o: V3<S::F>) -> V3<S::F> {
    V3 {
        x: s.mul_add(a.x, k, o.x),
        y: s.mul_add(a.y, k, o.y),
        z: s.mul_add(a.z, k, o.z),
    }
}

/// Unit vectors; zero lanes stay zero, never NaN (as `Vec3x8::normalize_or_zero`).
#[inline(always)]
fn normalize_or_zero<S: Simd>(s: S, v: V3<S::F>) -> V3<S::F> {
    let inv = s.rsqrt(s.max(dot(s, v, v), s.splat(1e-30)));
    V3 {
        x: s.mul(v.x, inv),
        y: s.mul(v.y, inv),
        z: s.mul(v.z, inv),
    }
}

/// Clamps every component to `[0, 1]`.
#[inline(always)]
fn saturate3<S: Simd>(s: S, c: V3<S::F>) -> V3<S::F> {
    let (zero, one) = (s.splat(0.0), s.splat(1.0));
    let clamp = |v| s.min(s.max(v, zero), one);
    V3 {
        x: clamp(c.x),
        y: clamp(c.y),
        z: clamp(c.z),
    }
}

/// `x^power` for `K` vectors in place, as [`Power`] plans it: repeated squaring from
/// `max(x, floor)` for an integer exponent, whose `K` chains overlap; `pow` otherwise.
#[inline(always)]
pub(crate) fn power_each<S: Simd, const K: usize>(s: S, power: Power, xs: &mut [S::F; K]) {
    let Some(mut n) = power.integer() else {
        for x in xs.iter_mut() {
            *x = s.pow(*x, power.exponent());
        }
        return;
    };
    if n == 0 {
        *xs = [s.splat(1.0); K];
        return;
    }
    // `max` returns its second operand for NaN: a NaN base counts as the floor.
    let floor = s.splat(power.floor());
    let mut base = xs.map(|x| s.max(x, floor));
    // The lowest set bit starts the product, then square and multiply up.
    while n & 1 == 0 {
        base = base.map(|b| s.mul(b, b));
        n >>= 1;
    }
    let mut acc = base;
    n >>= 1;
    while n > 0 {
        base = base.map(|b| s.mul(b, b));
        if n & 1 == 1 {
            for (a, b) in acc.iter_mut().zip(&base) {
                *a = s.mul(*a, *b);
            }
        }
        n >>= 1;
    }
    *xs = acc;
}

/// The material a side is lit with, resolved once: for a two-sided back face the back
/// material with the normal flipped, else the front material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SideMaterial {
    pub(crate) material: Material,
    pub(crate) flip: bool,
}

/// A light's position (point light) or direction toward it (directional), whether it is a
/// point light, and its `(a, b, c)` attenuation unless that is identically 1 (a directional
/// light, or `(1, 0, 0)`).
pub(crate) fn light_geometry(light: &Light) -> (Vec3, bool, Option<[f32; 3]>) {
    match light.source {
        LightSource::Point(p) => (
            p,
            true,
            (light.attenuation != Vec3::X).then(|| light.attenuation.to_array()),
        ),
        LightSource::Directional(d) => (d, false, None),
    }
}

/// `global_ambient`, plus every light's ambient when it is not attenuated (then
/// `sum ka La_i = ka sum La_i` is added once).
pub(crate) fn ambient_sum(l: &Lighting) -> Vec3 {
    if l.model.attenuate_ambient {
        l.model.global_ambient
    } else {
        l.lights
            .iter()
            .fold(l.model.global_ambient, |acc, x| acc + x.ambient)
    }
}

/// The per-light products of one side's material with one light's colors.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LightProducts {
    /// `kd * Ld`.
    pub(crate) diffuse: Vec3,
    /// `ks * Ls`.
    pub(crate) specular: Vec3,
    /// `ka * La` (added per light only when ambient is attenuated).
    pub(crate) ambient: Vec3,
}

/// A light as the one-side kernel reads it: its position as plain scalars (broadcast where
/// used), its attenuation also pre-broadcast.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlainLight {
    /// Position (point light) or unit direction toward the light (directional).
    pub(crate) at: Vec3,
    pub(crate) point: bool,
    /// `(a, b, c)`, or `None` when the attenuation is identically 1.
    pub(crate) attenuation: Option<[f32; 3]>,
    /// The same, broadcast: the 8-lane kernel's multiply-adds read them from memory (D30).
    pub(crate) attenuation8: Option<[F32x8; 3]>,
}

/// What a side contributes that does not depend on the point, folded once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SideTerms {
    /// `ke + ka * (global ambient + every unattenuated light ambient)`.
    pub(crate) base: Vec3,
    /// Two-sided back face: the normal is flipped.
    pub(crate) flip: bool,
    /// The specular power, planned for the side's shininess.
    pub(crate) power: Power,
    /// Under Blinn, for an even integer shininess `s`, the power `s / 2`: the term is then
    /// `((n.h)^2)^(s/2)`, with `(n.h)^2` by a reciprocal, not a square root.
    pub(crate) half_power: Option<Power>,
}

impl SideTerms {
    /// The power the specular base is raised to, and whether that base is `(n.h)^2`
    /// (`half_power`) rather than `n.h` or `r.v`.
    #[inline(always)]
    pub(crate) fn specular_power(&self) -> (Power, bool) {
        self.half_power.map_or((self.power, false), |h| (h, true))
    }
}

/// The kernel for the common case, lanes that see the same side of the same object under
/// lights without spots: everything that depends only on the side or the light is a scalar
/// folded in advance, so that per light the lanes compute just
///
/// - `L = P - p`, `1/|L|` (one refined rsqrt), `n.l = (n.L)/|L|`, `l.v = (L.v)/|L|`,
/// - the attenuation `1/(a + b d + c d^2)` with `d = |L|^2 / |L|`, by the reciprocal
///   estimate alone (relative error at most 1.5 * 2^-12 on 8 lanes, 2^-14 on 16, which the
///   light's terms take linearly: at most 0.1 of a quantization step, D33),
/// - the specular base: Blinn `n.h = (n.l + n.v) / sqrt(2 + 2 l.v)` (as `vectors::halfway`,
///   zero where `l = -v`), Phong `r.v = 2 (n.l)(n.v) - l.v` (`r = 2(n.l)n - l` dotted with `v`),
/// - the power by [`Power`] (repeated squaring for integer shininess); for an even integer
///   shininess `s` Blinn's term is `((n.h)^2)^(s/2)`, `(n.h)^2 = (n.l + n.v)^2 / (2 + 2 l.v)`
///   (zero where `n.h < 0`), by a reciprocal instead of a reciprocal square root,
///
/// without forming `l`, `h` or `r` as vectors. The algebra is exact; roundings and the
/// attenuation's estimate differ from the general kernel (`kernel8::Lighting8`), and both are
/// held to the scalar reference by the same tests.
#[derive(Clone, Debug)]
pub(crate) struct OneSide {
    pub(crate) lights: Vec<PlainLight>,
    /// Per side id.
    pub(crate) sides: Vec<SideTerms>,
    pub(crate) eye: Vec3,
    pub(crate) backward: Vec3,
    pub(crate) local_viewer: bool,
    pub(crate) blinn: bool,
    pub(crate) attenuate_ambient: bool,
}

impl OneSide {
    /// `None` when some light is a spot (the general kernel handles those).
    pub(crate) fn new(l: &Lighting, sides: &[SideMaterial]) -> Option<Self> {
        if l.lights.iter().any(|x| x.spot.is_some()) {
            return None;
        }
        let lights = l
            .lights
            .iter()
            .map(|light| {
                let (at, point, attenuation) = light_geometry(light);
                PlainLight {
                    at,
                    point,
                    attenuation,
                    attenuation8: attenuation.map(|k| k.map(F32x8::splat)),
                }
            })
            .collect();
        let ambient_sum = ambient_sum(l);
        let blinn = l.model.specular == SpecularModel::Blinn;
        let terms = sides
            .iter()
            .map(|side| {
                let m = &side.material;
                let power = Power::new(m.shininess);
                SideTerms {
                    base: m.emission + m.ambient * ambient_sum,
                    flip: side.flip,
                    power,
                    half_power: power
                        .integer()
                        .filter(|n| blinn && n % 2 == 0 && *n > 0)
                        .map(|n| Power::new((n / 2) as f32)),
                }
            })
            .collect();
        Some(Self {
            lights,
            sides: terms,
            eye: l.viewer.eye,
            backward: l.viewer.backward,
            local_viewer: l.model.local_viewer,
            blinn,
            attenuate_ambient: l.model.attenuate_ambient,
        })
    }

    /// The clamped color of the points `p` with interpolated normals `n` (normalized here)
    /// that all see side `side` (an index into `sides`), whose light products are `products`
    /// (one per light), on the lanes of `s`.
    #[inline(always)]
    pub(crate) fn shade_lanes<S: Simd>(
        &self,
        s: S,
        p: V3<S::F>,
        n: V3<S::F>,
        side: usize,
        products: &[S::Products],
    ) -> V3<S::F> {
        let terms = &self.sides[side];
        let n = normalize_or_zero(s, n);
        let n = if terms.flip {
            V3 {
                x: s.neg(n.x),
                y: s.neg(n.y),
                z: s.neg(n.z),
            }
        } else {
            n
        };
        let v = if self.local_viewer {
            normalize_or_zero(s, sub3(s, splat3(s, self.eye), p))
        } else {
            splat3(s, self.backward)
        };
        let at = Surface {
            p,
            n,
            v,
            n_dot_v: dot(s, n, v),
        };
        let mut color = splat3(s, terms.base);
        let power = terms.specular_power();
        match S::GROUP {
            4 => self.groups::<S, 4>(s, products, power, &at, &mut color),
            _ => self.groups::<S, 2>(s, products, power, &at, &mut color),
        }
        saturate3(s, color)
    }

    /// Every light: in groups of `K`, phase by phase (geometry, powers, sums), so that the
    /// chains of different lights are independent and overlap and a fixed group size keeps
    /// each phase's values in registers; the rest (fewer than `K`) one light at a time, in
    /// order.
    #[inline(always)]
    fn groups<S: Simd, const K: usize>(
        &self,
        s: S,
        products: &[S::Products],
        power: (Power, bool),
        at: &Surface<S::F>,
        color: &mut V3<S::F>,
    ) {
        let (mut lights, mut products) = (self.lights.as_slice(), products);
        while lights.len() >= K && products.len() >= K {
            let (l, rest) = lights.split_at(K);
            let (pr, prest) = products.split_at(K);
            if let (Ok(l), Ok(pr)) = (<&[PlainLight; K]>::try_from(l), <&[_; K]>::try_from(pr)) {
                self.group::<S, K>(s, l, pr, power, at, color);
            }
            (lights, products) = (rest, prest);
        }
        for (l, pr) in lights.iter().zip(products) {
            let (l, pr) = (std::array::from_ref(l), std::array::from_ref(pr));
            self.group::<S, 1>(s, l, pr, power, at, color);
        }
    }

    /// `K` lights phase by phase, each with its products.
    #[inline(always)]
    fn group<S: Simd, const K: usize>(
        &self,
        s: S,
        lights: &[PlainLight; K],
        products: &[S::Products; K],
        (power, squared): (Power, bool),
        at: &Surface<S::F>,
        color: &mut V3<S::F>,
    ) {
        let zero = s.splat(0.0);
        let (mut n_dot_l, mut base, mut gain) = ([zero; K], [zero; K], [zero; K]);
        for g in 0..K {
            (n_dot_l[g], base[g], gain[g]) = self.light_terms(s, &lights[g], at, squared);
        }
        power_each(s, power, &mut base);
        for g in 0..K {
            self.accumulate(s, &products[g], (n_dot_l[g], base[g], gain[g]), color);
        }
    }

    /// One light's `n.l`, specular base and attenuation at the surface points.
    #[inline(always)]
    fn light_terms<S: Simd>(
        &self,
        s: S,
        light: &PlainLight,
        at: &Surface<S::F>,
        squared: bool,
    ) -> (S::F, S::F, S::F) {
        let Surface { p, n, v, n_dot_v } = *at;
        let mut gain = s.splat(1.0);
        let (n_dot_l, l_dot_v);
        if light.point {
            let to_light = sub3(s, splat3(s, light.at), p);
            let len2 = s.max(dot(s, to_light, to_light), s.splat(1e-30));
            let inv = s.rsqrt(len2);
            if let Some([a, b, c]) = s.attenuation(light) {
                let d = s.mul(len2, inv);
                // The estimate alone: the light's terms scale linearly with the gain
                // (docs/decisions.md, D33).
                gain = s.recip_estimate(s.mul_add(s.mul_add(d, c, b), d, a));
            }
            n_dot_l = s.mul(dot(s, n, to_light), inv);
            l_dot_v = s.mul(dot(s, to_light, v), inv);
        } else {
            let l = splat3(s, light.at);
            n_dot_l = dot(s, n, l);
            l_dot_v = dot(s, l, v);
        }
        let base = if self.blinn {
            // A refined rsqrt, and the attenuation above a reciprocal estimate: no square root
            // or division per light, whose one unit would be the bottleneck
            // (docs/decisions.md, D32).
            let len2 = s.max(
                s.mul_add(l_dot_v, s.splat(2.0), s.splat(2.0)),
                s.splat(1e-12),
            );
            let num = s.add(n_dot_l, n_dot_v);
            if squared {
                // `(n.h)^2 = num^2 / |l + v|^2`, zero where `n.h < 0` (which the power takes
                // as 0): no square root on the chain, and one squaring fewer.
                let num = s.max(num, s.splat(0.0));
                s.mul(s.mul(num, num), s.recip(len2))
            } else {
                s.mul(num, s.rsqrt(len2))
            }
        } else {
            s.mul_sub(s.add(n_dot_l, n_dot_l), n_dot_v, l_dot_v)
        };
        (n_dot_l, base, gain)
    }

    /// Adds one light's diffuse and specular terms (and attenuated ambient), given its `n.l`,
    /// powered specular base and attenuation.
    #[inline(always)]
    fn accumulate<S: Simd>(
        &self,
        s: S,
        pr: &S::Products,
        (n_dot_l, powered, gain): (S::F, S::F, S::F),
        color: &mut V3<S::F>,
    ) {
        // No highlight on the dark side.
        let spec = s.lit_mul(n_dot_l, powered, gain);
        let diff = s.mul(s.max(n_dot_l, s.splat(0.0)), gain);
        *color = mul_add3(s, s.diffuse(pr), diff, *color);
        *color = mul_add3(s, s.specular(pr), spec, *color);
        if self.attenuate_ambient {
            *color = mul_add3(s, s.ambient(pr), gain, *color);
        }
    }
}

/// The point-dependent inputs of every light: positions, unit normals, unit view vectors
/// and `n.v`.
#[derive(Clone, Copy, Debug)]
struct Surface<F> {
    p: V3<F>,
    n: V3<F>,
    v: V3<F>,
    n_dot_v: F,
}
