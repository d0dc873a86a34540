//! The 8-lane shading kernels: the lighting equation on 8 points per step, in structure of
//! arrays (`wide` f32x8), on every x86-64 CPU.
//!
//! Two forms: the one-side kernel ([`super::one_side`], written once for every width) at 8
//! lanes, for the common case of 8 lanes that see one side of one object under lights
//! without spots, and `Lighting8`, the general form (lanes of mixed sides, spot lights). All
//! are held to the scalar reference `crate::model::lighting::Lighting::color_at` by the same
//! tests.

use glam::Vec3;

use crate::model::lighting::{Lighting, Material, SpecularModel};
use crate::simd::one_side::{
    LightProducts, OneSide, PlainLight, SideMaterial, Simd, V3, ambient_sum, light_geometry,
};
use crate::simd::{F32x8, LANES, Mask8, Vec3x8, pack_rgba8};

/// Lights the SIMD kernel evaluates phase by phase (see `Lighting8::shade`). Two, not four:
/// four lights' values do not fit AVX2's 16 registers beside the point's, and the spills
/// cost more than the extra overlap gains (docs/decisions.md, D28). The 16-lane AVX-512
/// kernel (`kernel16`), with 32 registers, keeps groups of four.
pub(crate) const LIGHT_GROUP: usize = 2;

/// A material in every lane.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Material8 {
    pub(crate) emission: Vec3x8,
    pub(crate) ambient: Vec3x8,
    pub(crate) diffuse: Vec3x8,
    pub(crate) specular: Vec3x8,
    pub(crate) shininess: F32x8,
    pub(crate) flip: Mask8,
}

impl Material8 {
    pub(crate) fn splat(side: &SideMaterial) -> Self {
        let m = &side.material;
        Self {
            emission: Vec3x8::splat(m.emission),
            ambient: Vec3x8::splat(m.ambient),
            diffuse: Vec3x8::splat(m.diffuse),
            specular: Vec3x8::splat(m.specular),
            shininess: F32x8::splat(m.shininess),
            flip: if side.flip {
                Mask8::all_true()
            } else {
                Mask8::all_false()
            },
        }
    }

    /// Lane `i` takes the material of `sides[i]`.
    pub(crate) fn gather(sides: [&SideMaterial; LANES]) -> Self {
        let v = |f: fn(&Material) -> Vec3| {
            Vec3x8::from_vecs(std::array::from_fn(|i| f(&sides[i].material)))
        };
        Self {
            emission: v(|m| m.emission),
            ambient: v(|m| m.ambient),
            diffuse: v(|m| m.diffuse),
            specular: v(|m| m.specular),
            shininess: F32x8::new(std::array::from_fn(|i| sides[i].material.shininess)),
            flip: Mask8::from_bools(std::array::from_fn(|i| sides[i].flip)),
        }
    }
}

/// A light in every lane, with what can be decided per light decided once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Light8 {
    /// Position (point light) or direction toward the light (directional).
    pub(crate) at: Vec3x8,
    pub(crate) point: bool,
    /// `(a, b, c)`, or `None` when the attenuation is identically 1.
    pub(crate) attenuation: Option<[F32x8; 3]>,
    /// Spot axis, cosine of the cutoff, exponent.
    pub(crate) spot: Option<(Vec3x8, F32x8, F32x8)>,
    pub(crate) ambient: Vec3x8,
    pub(crate) diffuse: Vec3x8,
    pub(crate) specular: Vec3x8,
}

/// The lighting environment splatted for the 8-lane kernel.
#[derive(Clone, Debug)]
pub(crate) struct Lighting8 {
    pub(crate) lights: Vec<Light8>,
    pub(crate) eye: Vec3x8,
    pub(crate) backward: Vec3x8,
    /// `global_ambient`, plus every light's ambient when it is not attenuated (then
    /// `sum ka La_i = ka sum La_i` is added once).
    pub(crate) ambient_sum: Vec3x8,
    pub(crate) local_viewer: bool,
    pub(crate) blinn: bool,
    pub(crate) attenuate_ambient: bool,
}

impl Lighting8 {
    pub(crate) fn new(l: &Lighting) -> Self {
        let lights = l
            .lights
            .iter()
            .map(|light| {
                let (at, point, attenuation) = light_geometry(light);
                Light8 {
                    at: Vec3x8::splat(at),
                    point,
                    attenuation: attenuation.map(|a| a.map(F32x8::splat)),
                    spot: light.spot.map(|s| {
                        (
                            Vec3x8::splat(s.direction),
                            F32x8::splat(s.cutoff_deg.to_radians().cos()),
                            F32x8::splat(s.exponent),
                        )
                    }),
                    ambient: Vec3x8::splat(light.ambient),
                    diffuse: Vec3x8::splat(light.diffuse),
                    specular: Vec3x8::splat(light.specular),
                }
            })
            .collect();
        Self {
            lights,
            eye: Vec3x8::splat(l.viewer.eye),
            backward: Vec3x8::splat(l.viewer.backward),
            ambient_sum: Vec3x8::splat(ambient_sum(l)),
            local_viewer: l.model.local_viewer,
            blinn: l.model.specular == SpecularModel::Blinn,
            attenuate_ambient: l.model.attenuate_ambient,
        }
    }

    /// The equation of `crate::model::lighting` for 8 points: `p` world positions, `n` interpolated
    /// normals (normalized here), `m` their materials, `products` the precomputed `kd * Ld`
    /// and `ks * Ls` per light when the 8 lanes share one side. Returns the clamped color.
    ///
    /// The lights are evaluated in groups, phase by phase: first every light's geometry (`l`,
    /// `n.l`, the specular base, the gain), then all the powers, then the sums. Each phase is
    /// made of short independent chains, which the processor overlaps far better than one
    /// long chain per light (docs/decisions.md, D29).
    #[inline(always)]
    pub(crate) fn shade(
        &self,
        p: Vec3x8,
        n: Vec3x8,
        m: &Material8,
        products: Option<&[LightProducts]>,
    ) -> Vec3x8 {
        let n = n.normalize_or_zero();
        let n = m.flip.select3(-n, n);
        let v = if self.local_viewer {
            (self.eye - p).normalize_or_zero()
        } else {
            self.backward
        };
        let n_dot_v = n.dot(v);
        // ke + ka * (global ambient + the lights' unattenuated ambient)
        let mut color = m.emission + m.ambient.hadamard(self.ambient_sum);
        for (group_index, group) in self.lights.chunks(LIGHT_GROUP).enumerate() {
            let g0 = group_index * LIGHT_GROUP;
            let mut n_dot_l = [F32x8::ZERO; LIGHT_GROUP];
            let mut base = [F32x8::ZERO; LIGHT_GROUP];
            let mut gain = [F32x8::ZERO; LIGHT_GROUP];
            for (g, light) in group.iter().enumerate() {
                let (l, att) = if light.point {
                    let (l, d) = (light.at - p).normalize_and_length();
                    let att = match light.attenuation {
                        Some([a, b, c]) => F32x8::ONE / d.mul_add(c, b).mul_add(d, a),
                        None => F32x8::ONE,
                    };
                    (l, att)
                } else {
                    (light.at, F32x8::ONE)
                };
                gain[g] = match light.spot {
                    Some((axis, cos_cutoff, exponent)) => {
                        let c = -l.dot(axis);
                        let inside = c.ge(cos_cutoff);
                        att * inside.select(c.max(F32x8::ZERO).pow(exponent), F32x8::ZERO)
                    }
                    None => att,
                };
                n_dot_l[g] = n.dot(l);
                base[g] = if self.blinn {
                    // n.h with h = (l + v) / |l + v| and |l + v|^2 = 2 + 2 l.v for unit l and
                    // v. Where l = -v exactly, n.l + n.v is exactly 0: a zero base, like
                    // `vectors::halfway`.
                    let len2 = l.dot(v).mul_add(F32x8::splat(2.0), F32x8::splat(2.0));
                    let inv = len2.max(F32x8::splat(1e-12)).rsqrt();
                    (n_dot_l[g] + n_dot_v) * inv
                } else {
                    // r = 2 (n.l) n - l
                    let r = n.mul_add(n_dot_l[g] + n_dot_l[g], -l);
                    r.dot(v)
                };
            }
            // pow gives 1 for shininess 0 (and treats a negative base as 0).
            let mut spec = [F32x8::ZERO; LIGHT_GROUP];
            for g in 0..group.len() {
                spec[g] = base[g].pow(m.shininess);
            }
            for (g, light) in group.iter().enumerate() {
                // No highlight on the dark side.
                let s = n_dot_l[g]
                    .gt(F32x8::ZERO)
                    .select(spec[g] * gain[g], F32x8::ZERO);
                let d = n_dot_l[g].max(F32x8::ZERO) * gain[g];
                let (kd_ld, ks_ls) = match products {
                    Some(pr) => (
                        Vec3x8::splat(pr[g0 + g].diffuse),
                        Vec3x8::splat(pr[g0 + g].specular),
                    ),
                    None => (
                        m.diffuse.hadamard(light.diffuse),
                        m.specular.hadamard(light.specular),
                    ),
                };
                color = kd_ld.mul_add(d, color);
                color = ks_ls.mul_add(s, color);
                if self.attenuate_ambient {
                    color = m.ambient.hadamard(light.ambient).mul_add(gain[g], color);
                }
            }
        }
        Vec3x8 {
            x: color.x.saturate(),
            y: color.y.saturate(),
            z: color.z.saturate(),
        }
    }
}

/// [`LightProducts`] broadcast to 8 lanes, as the one-side kernel reads them: each term's
/// multiply-add takes its factor straight from memory (on AVX2's 16 registers each broadcast
/// would be a separate instruction: docs/decisions.md, D30).
#[derive(Clone, Copy, Debug)]
pub(crate) struct LightProducts8 {
    pub(crate) diffuse: Vec3x8,
    pub(crate) specular: Vec3x8,
    pub(crate) ambient: Vec3x8,
}

impl LightProducts8 {
    pub(crate) fn splat(p: &LightProducts) -> Self {
        Self {
            diffuse: Vec3x8::splat(p.diffuse),
            specular: Vec3x8::splat(p.specular),
            ambient: Vec3x8::splat(p.ambient),
        }
    }
}

/// The 8-lane token: `wide`'s f32x8, compiled for the build's target (AVX2 in the default
/// build, two SSE halves on plain x86-64). Every CPU runs it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Wide8;

impl Simd for Wide8 {
    type F = F32x8;
    /// Pre-broadcast: each term's multiply-add takes its factor straight from memory (D30).
    type Products = LightProducts8;
    const GROUP: usize = LIGHT_GROUP;

    #[inline(always)]
    fn splat(self, v: f32) -> F32x8 {
        F32x8::splat(v)
    }
    #[inline(always)]
    fn add(self, a: F32x8, b: F32x8) -> F32x8 {
        a + b
    }
    #[inline(always)]
    fn sub(self, a: F32x8, b: F32x8) -> F32x8 {
        a - b
    }
    #[inline(always)]
    fn mul(self, a: F32x8, b: F32x8) -> F32x8 {
        a * b
    }
    #[inline(always)]
    fn neg(self, a: F32x8) -> F32x8 {
        -a
    }
    #[inline(always)]
    fn mul_add(self, a: F32x8, b: F32x8, c: F32x8) -> F32x8 {
        a.mul_add(b, c)
    }
    #[inline(always)]
    fn mul_sub(self, a: F32x8, b: F32x8, c: F32x8) -> F32x8 {
        a.mul_add(b, -c)
    }
    #[inline(always)]
    fn max(self, a: F32x8, b: F32x8) -> F32x8 {
        a.max(b)
    }
    #[inline(always)]
    fn min(self, a: F32x8, b: F32x8) -> F32x8 {
        a.min(b)
    }
    #[inline(always)]
    fn rsqrt(self, x: F32x8) -> F32x8 {
        x.rsqrt()
    }
    #[inline(always)]
    fn recip(self, x: F32x8) -> F32x8 {
        x.recip()
    }
    #[inline(always)]
    fn recip_estimate(self, x: F32x8) -> F32x8 {
        x.recip_estimate()
    }
    #[inline(always)]
    fn pow(self, x: F32x8, e: f32) -> F32x8 {
        x.pow(F32x8::splat(e))
    }
    #[inline(always)]
    fn lit_mul(self, n_dot_l: F32x8, a: F32x8, b: F32x8) -> F32x8 {
        n_dot_l.gt(F32x8::ZERO).select(a * b, F32x8::ZERO)
    }
    #[inline(always)]
    fn attenuation(self, light: &PlainLight) -> Option<[F32x8; 3]> {
        light.attenuation8
    }
    #[inline(always)]
    fn diffuse(self, p: &LightProducts8) -> V3<F32x8> {
        v3(p.diffuse)
    }
    #[inline(always)]
    fn specular(self, p: &LightProducts8) -> V3<F32x8> {
        v3(p.specular)
    }
    #[inline(always)]
    fn ambient(self, p: &LightProducts8) -> V3<F32x8> {
        v3(p.ambient)
    }
}

#[inline(always)]
fn v3(v: Vec3x8) -> V3<F32x8> {
    V3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

impl OneSide {
    /// The clamped color of 8 points `p` with interpolated normals `n` (normalized here) that
    /// all see side `side`, whose light products are `products`: the one-side kernel on 8
    /// lanes.
    #[inline(always)]
    pub(crate) fn shade(
        &self,
        p: Vec3x8,
        n: Vec3x8,
        side: usize,
        products: &[LightProducts8],
    ) -> Vec3x8 {
        let c = self.shade_lanes(Wide8, v3(p), v3(n), side, products);
        Vec3x8 {
            x: c.x,
            y: c.y,
            z: c.z,
        }
    }
}

/// The side all 8 lanes see, if they see one.
#[inline(always)]
pub(crate) fn uniform_side(sides: &[u32; LANES]) -> Option<u32> {
    sides.iter().all(|&x| x == sides[0]).then_some(sides[0])
}

/// Quantizes 8 colors in `[0, 1]` to packed pixels, through the sRGB curve when `srgb`.
#[inline(always)]
pub(crate) fn quantize8(c: Vec3x8, srgb: bool) -> [u32; LANES] {
    if srgb {
        pack_rgba8(srgb_encode8(c.x), srgb_encode8(c.y), srgb_encode8(c.z))
    } else {
        pack_rgba8(c.x, c.y, c.z)
    }
}

/// sRGB transfer function of 8 lanes in `[0, 1]`.
#[inline(always)]
pub(crate) fn srgb_encode8(c: F32x8) -> F32x8 {
    let curve = F32x8::splat(1.055).mul_add(c.pow(F32x8::splat(1.0 / 2.4)), F32x8::splat(-0.055));
    c.le(F32x8::splat(0.003_130_8))
        .select(c * F32x8::splat(12.92), curve)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::Power;
    use crate::simd::one_side::power_each;

    fn lanes(f: impl Fn(usize) -> f32) -> F32x8 {
        F32x8::new(std::array::from_fn(f))
    }

    /// `x^p` on 8 lanes, as the one-side kernel raises its specular bases.
    fn eval(p: Power, x: F32x8) -> F32x8 {
        let mut v = [x];
        power_each(Wide8, p, &mut v);
        v[0]
    }

    #[test]
    fn planned_powers_match_powf_and_never_go_denormal() {
        let b = lanes(|i| [0.0, 1e-6, 0.05, 0.3, 0.5, 0.9, 0.999, 1.0][i]);
        for s in [
            0.0f32, 1.0, 2.0, 3.0, 7.0, 40.0, 64.0, 128.0, 4096.0, 12.5, 5000.0,
        ] {
            let p = Power::new(s);
            assert_eq!(
                p.integer().is_some(),
                s.fract() == 0.0 && s <= 4096.0,
                "{s}"
            );
            let got = eval(p, b).to_array();
            let direct = b.pow(F32x8::splat(s)).to_array();
            for (i, g) in got.iter().enumerate() {
                let x = b.to_array()[i];
                let want = crate::model::lighting::power(x, s);
                // The documented bound: relative e 2^-24 (rounding per squaring doubles), or
                // pow's 2e-5.
                let rel = (s * 2f32.powi(-24)).max(2e-5);
                assert!(
                    (g - want).abs() <= rel * want + 1e-15,
                    "{x}^{s}: {g} vs {want}"
                );
                if p.integer().is_some() {
                    assert!(g.is_normal(), "{x}^{s} = {g} is not normal");
                }
                assert!((g - direct[i]).abs() <= 2.0 * rel * want + 1e-15);
            }
        }
        let neg = eval(Power::new(3.0), F32x8::splat(-0.5)).to_array();
        assert!(
            neg.iter().all(|&v| v <= 1e-29),
            "negative bases count as 0: {neg:?}"
        );
        assert_eq!(
            eval(Power::new(0.0), F32x8::splat(-2.0)).to_array(),
            [1.0; 8]
        );
    }
}
