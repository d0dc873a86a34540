//! The 8-lane shading kernel: the lighting equation on 8 points per step, in structure of
//! arrays (`wide` f32x8), on every x86-64 CPU.
//!
//! Two forms: `OneSide`, for the common case of 8 lanes that see one side of one object under
//! lights without spots (per-side and per-light constants folded in advance), and
//! `Lighting8`, the general form (lanes of mixed sides, spot lights). The 16-lane kernel
//! ([`super::kernel16`]) is `OneSide` on 16 lanes. All are held to the scalar reference
//! `crate::model::lighting::Lighting::color_at` by the same tests.

use glam::Vec3;

use crate::model::lighting::{Light, LightSource, Lighting, Material, SpecularModel};
use crate::simd::{F32x8, LANES, Mask8, Power, Vec3x8, pack_rgba8};

/// Lights the SIMD kernel evaluates phase by phase (see `Lighting8::shade`). Two, not four:
/// four lights' values do not fit AVX2's 16 registers beside the point's, and the spills
/// cost more than the extra overlap gains (docs/decisions.md, D28). The 16-lane AVX-512
/// kernel (`kernel16`), with 32 registers, keeps groups of four.
pub(crate) const LIGHT_GROUP: usize = 2;

/// The material a side is lit with, resolved once: for a two-sided back face the back
/// material with the normal flipped, else the front material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SideMaterial {
    pub(crate) material: Material,
    pub(crate) flip: bool,
}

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

/// The 8 points being lit: positions, unit normals, unit view vectors and `n.v`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Surface {
    pub(crate) p: Vec3x8,
    pub(crate) n: Vec3x8,
    pub(crate) v: Vec3x8,
    pub(crate) n_dot_v: F32x8,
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

/// A light as the one-side kernel reads it: its position as plain scalars (broadcast where
/// used), its attenuation also pre-broadcast.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlainLight {
    /// Position (point light) or unit direction toward the light (directional).
    pub(crate) at: Vec3,
    pub(crate) point: bool,
    /// `(a, b, c)`, or `None` when the attenuation is identically 1.
    pub(crate) attenuation: Option<[f32; 3]>,
    /// The same, broadcast: the 8-lane kernel's multiply-adds read them from memory.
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
    /// Under Blinn, for an even integer shininess `s`, the power `s / 2`: the one-side
    /// kernels' term (8 and 16 lanes) is then `((n.h)^2)^(s/2)`, with `(n.h)^2` by a
    /// reciprocal, not a square root.
    pub(crate) half_power: Option<Power>,
}

impl SideTerms {
    /// The power the one-side kernels raise their specular base to, and whether that base is
    /// `(n.h)^2` (`half_power`) rather than `n.h` or `r.v`.
    #[inline(always)]
    pub(crate) fn specular_power(&self) -> (Power, bool) {
        self.half_power.map_or((self.power, false), |h| (h, true))
    }
}

/// The kernel for the common case, 8 lanes that see the same side of the same object under
/// lights without spots: everything that depends only on the side or the light is a scalar
/// folded in advance, so that per light the lanes compute just
///
/// - `L = P - p`, `1/|L|` (one refined rsqrt), `n.l = (n.L)/|L|`, `l.v = (L.v)/|L|`,
/// - the attenuation `1/(a + b d + c d^2)` with `d = |L|^2 / |L|`, by the reciprocal
///   estimate alone ([`F32x8::recip_estimate`]: relative error at most 1.5 * 2^-12, which the
///   light's terms take linearly, at most 0.1 of a quantization step),
/// - the specular base: Blinn `n.h = (n.l + n.v) / sqrt(2 + 2 l.v)` (as `vectors::halfway`,
///   zero where `l = -v`), Phong `r.v = 2 (n.l)(n.v) - l.v` (`r = 2(n.l)n - l` dotted with `v`),
/// - the power by [`Power`] (repeated squaring for integer shininess); for an even integer
///   shininess `s` Blinn's term is `((n.h)^2)^(s/2)`, `(n.h)^2 = (n.l + n.v)^2 / (2 + 2 l.v)`
///   (zero where `n.h < 0`), by a reciprocal instead of a reciprocal square root,
///
/// without forming `l`, `h` or `r` as vectors. The algebra is exact; roundings and the
/// attenuation's estimate differ from [`Lighting8::shade`], and both are held to the scalar
/// reference by the same tests.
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

    /// The clamped color of 8 points `p` with interpolated normals `n` (normalized here) that
    /// all see side `side`, whose light products are `products`.
    #[inline(always)]
    pub(crate) fn shade(
        &self,
        p: Vec3x8,
        n: Vec3x8,
        side: usize,
        products: &[LightProducts8],
    ) -> Vec3x8 {
        let terms = &self.sides[side];
        let n = n.normalize_or_zero();
        let n = if terms.flip { -n } else { n };
        let v = if self.local_viewer {
            (Vec3x8::splat(self.eye) - p).normalize_or_zero()
        } else {
            Vec3x8::splat(self.backward)
        };
        let n_dot_v = n.dot(v);
        let mut color = Vec3x8::splat(terms.base);
        // Lights in groups of fixed size, phase by phase (geometry, powers, sums), as in
        // `Lighting8::shade`: the chains of different lights are independent and overlap, and
        // a fixed group size lets the compiler keep each phase's values in registers.
        let at = Surface { p, n, v, n_dot_v };
        let (power, squared) = terms.specular_power();
        let mut lights = self.lights.as_slice();
        let mut products = products;
        while lights.len() >= LIGHT_GROUP {
            let (l, rest) = lights.split_at(LIGHT_GROUP);
            let (pr, prest) = products.split_at(LIGHT_GROUP);
            group::<LIGHT_GROUP>(self, l, pr, (power, squared), &at, &mut color);
            (lights, products) = (rest, prest);
        }
        // The rest (fewer than LIGHT_GROUP) one light at a time, in order.
        for (l, pr) in lights.chunks(1).zip(products.chunks(1)) {
            group::<1>(self, l, pr, (power, squared), &at, &mut color);
        }
        Vec3x8 {
            x: color.x.saturate(),
            y: color.y.saturate(),
            z: color.z.saturate(),
        }
    }
}

/// One light's `n.l`, specular base and attenuation at the surface points.
#[inline(always)]
pub(crate) fn light_terms(
    one: &OneSide,
    light: &PlainLight,
    at: &Surface,
    squared: bool,
) -> (F32x8, F32x8, F32x8) {
    let Surface { p, n, v, n_dot_v } = *at;
    let mut gain = F32x8::ONE;
    let (n_dot_l, l_dot_v);
    if light.point {
        let to_light = Vec3x8::splat(light.at) - p;
        let len2 = to_light.length_squared().max(F32x8::splat(1e-30));
        let inv = len2.rsqrt();
        if let Some([a, b, c]) = light.attenuation8 {
            let d = len2 * inv;
            // The estimate alone: the light's terms scale linearly with the gain, so its
            // relative error (at most 1.5 * 2^-12) moves a channel by at most 0.1 of a
            // quantization step (docs/decisions.md, D33).
            gain = d.mul_add(c, b).mul_add(d, a).recip_estimate();
        }
        n_dot_l = n.dot(to_light) * inv;
        l_dot_v = to_light.dot(v) * inv;
    } else {
        let l = Vec3x8::splat(light.at);
        n_dot_l = n.dot(l);
        l_dot_v = l.dot(v);
    }
    let base = if one.blinn {
        // A refined rsqrt, and the attenuation above a reciprocal estimate: no square root
        // or division per light, whose one unit would be the bottleneck (docs/decisions.md, D32).
        let len2 = l_dot_v
            .mul_add(F32x8::splat(2.0), F32x8::splat(2.0))
            .max(F32x8::splat(1e-12));
        let num = n_dot_l + n_dot_v;
        if squared {
            // `(n.h)^2 = num^2 / |l + v|^2`, zero where `n.h < 0` (which the power takes as
            // 0): no square root on the chain, and one squaring fewer.
            let num = num.max(F32x8::ZERO);
            num * num * len2.recip()
        } else {
            num * len2.rsqrt()
        }
    } else {
        (n_dot_l + n_dot_l).mul_add(n_dot_v, -l_dot_v)
    };
    (n_dot_l, base, gain)
}

/// Adds one light's diffuse and specular terms (and attenuated ambient), given its `n.l`,
/// powered specular base and attenuation.
#[inline(always)]
pub(crate) fn accumulate(
    one: &OneSide,
    pr: &LightProducts8,
    (n_dot_l, powered, gain): (F32x8, F32x8, F32x8),
    color: &mut Vec3x8,
) {
    // No highlight on the dark side.
    let s = n_dot_l.gt(F32x8::ZERO).select(powered * gain, F32x8::ZERO);
    let d = n_dot_l.max(F32x8::ZERO) * gain;
    *color = pr.diffuse.mul_add(d, *color);
    *color = pr.specular.mul_add(s, *color);
    if one.attenuate_ambient {
        *color = pr.ambient.mul_add(gain, *color);
    }
}

/// `K` lights phase by phase (geometry, powers, sums): the chains of different lights are
/// independent and overlap, and a fixed group size keeps each phase's values in registers.
/// `lights` and `products` hold exactly `K` each (nothing is added otherwise).
#[inline(always)]
pub(crate) fn group<const K: usize>(
    one: &OneSide,
    lights: &[PlainLight],
    products: &[LightProducts8],
    (power, squared): (Power, bool),
    at: &Surface,
    color: &mut Vec3x8,
) {
    let (Ok(lights), Ok(products)) = (
        <&[PlainLight; K]>::try_from(lights),
        <&[LightProducts8; K]>::try_from(products),
    ) else {
        return;
    };
    let mut n_dot_l = [F32x8::ZERO; K];
    let mut base = [F32x8::ZERO; K];
    let mut gain = [F32x8::ONE; K];
    for g in 0..K {
        (n_dot_l[g], base[g], gain[g]) = light_terms(one, &lights[g], at, squared);
    }
    power.eval_each(&mut base);
    for g in 0..K {
        accumulate(one, &products[g], (n_dot_l[g], base[g], gain[g]), color);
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
