//! Shading: the lighting equation applied to a tile's visible surface (per-pixel mode), to
//! vertices (Gouraud) or to faces (flat), and quantization to 8 bits.
//!
//! Two kernels evaluate the same equation: [`Kernel::Scalar`], one point at a time through the
//! reference [`crate::lighting::Lighting::color_at`], and [`Kernel::Simd`], 8 points per step.
//! Both consume the same structure-of-arrays input, so either slots into the pipeline.

use glam::Vec3;

use crate::framebuffer::{pack, quantize_rgb};
use crate::lighting::{Facing, LightSource, Lighting, Material, MaterialPair, SpecularModel};
use crate::raster::Segment;
use crate::simd::{F32x8, LANES, Mask8, Vec3x8, pack_rgba8};

/// Lights the SIMD kernel evaluates phase by phase (see `Lighting8::shade`).
const LIGHT_GROUP: usize = 4;

/// Which implementation of the lighting equation runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// One point at a time through the reference `shade` (f32, `powf`).
    Scalar,
    /// Eight points per step in structure of arrays (`wide` f32x8).
    #[default]
    Simd,
}

/// The material a side is lit with, resolved once: for a two-sided back face the back
/// material with the normal flipped, else the front material.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SideMaterial {
    material: Material,
    flip: bool,
}

/// A material in every lane.
#[derive(Clone, Copy, Debug)]
struct Material8 {
    emission: Vec3x8,
    ambient: Vec3x8,
    diffuse: Vec3x8,
    specular: Vec3x8,
    shininess: F32x8,
    flip: Mask8,
}

impl Material8 {
    fn splat(side: &SideMaterial) -> Self {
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
    fn gather(sides: [&SideMaterial; LANES]) -> Self {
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
struct Light8 {
    /// Position (point light) or direction toward the light (directional).
    at: Vec3x8,
    point: bool,
    /// `(a, b, c)`, or `None` when the attenuation is identically 1.
    attenuation: Option<[F32x8; 3]>,
    /// Spot axis, cosine of the cutoff, exponent.
    spot: Option<(Vec3x8, F32x8, F32x8)>,
    ambient: Vec3x8,
    diffuse: Vec3x8,
    specular: Vec3x8,
}

/// The lighting environment splatted for the 8-lane kernel.
#[derive(Clone, Debug)]
struct Lighting8 {
    lights: Vec<Light8>,
    eye: Vec3x8,
    backward: Vec3x8,
    /// `global_ambient`, plus every light's ambient when it is not attenuated (then
    /// `sum ka La_i = ka sum La_i` is added once).
    ambient_sum: Vec3x8,
    local_viewer: bool,
    blinn: bool,
    attenuate_ambient: bool,
}

impl Lighting8 {
    fn new(l: &Lighting) -> Self {
        let lights = l
            .lights
            .iter()
            .map(|light| {
                let (at, point) = match light.source {
                    LightSource::Point(p) => (p, true),
                    LightSource::Directional(d) => (d, false),
                };
                Light8 {
                    at: Vec3x8::splat(at),
                    point,
                    attenuation: (point && light.attenuation != Vec3::X)
                        .then(|| light.attenuation.to_array().map(F32x8::splat)),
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
            ambient_sum: Vec3x8::splat(if l.model.attenuate_ambient {
                l.model.global_ambient
            } else {
                l.lights
                    .iter()
                    .fold(l.model.global_ambient, |acc, x| acc + x.ambient)
            }),
            local_viewer: l.model.local_viewer,
            blinn: l.model.specular == SpecularModel::Blinn,
            attenuate_ambient: l.model.attenuate_ambient,
        }
    }

    /// The equation of `crate::lighting` for 8 points: `p` world positions, `n` interpolated
    /// normals (normalized here), `m` their materials, `products` the precomputed `kd * Ld`
    /// and `ks * Ls` per light when the 8 lanes share one side. Returns the clamped color.
    ///
    /// The lights are evaluated in groups, phase by phase: first every light's geometry (`l`,
    /// `n.l`, the specular base, the gain), then all the powers, then the sums. Each phase is
    /// made of short independent chains, which the processor overlaps far better than one
    /// long chain per light (two square roots, a division and a power); measured 30% faster
    /// than light after light (BENCHMARKS.md).
    #[inline(always)]
    fn shade(
        &self,
        p: Vec3x8,
        n: Vec3x8,
        m: &Material8,
        products: Option<&[(Vec3, Vec3)]>,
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
                    Some(pr) => (Vec3x8::splat(pr[g0 + g].0), Vec3x8::splat(pr[g0 + g].1)),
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

/// sRGB transfer function of 8 lanes in `[0, 1]`.
#[inline(always)]
fn srgb_encode8(c: F32x8) -> F32x8 {
    let curve = F32x8::splat(1.055).mul_add(c.pow(F32x8::splat(1.0 / 2.4)), F32x8::splat(-0.055));
    c.le(F32x8::splat(0.003_130_8))
        .select(c * F32x8::splat(12.92), curve)
}

/// What shading needs besides the points: the lighting, each object's materials, and the
/// output encoding.
#[derive(Clone, Debug)]
pub struct ShadeContext {
    lighting: Lighting,
    materials: Vec<MaterialPair>,
    srgb: bool,
    /// Per side id (`object * 2 + back`): the material and flip the side is lit with.
    sides: Vec<SideMaterial>,
    /// The same, splatted for the SIMD kernel.
    sides8: Vec<Material8>,
    /// Per side and light (`side * lights + light`): `kd * Ld` and `ks * Ls`, the products
    /// the kernel would otherwise form per segment.
    products: Vec<(Vec3, Vec3)>,
    lighting8: Lighting8,
}

impl ShadeContext {
    /// Prepares shading for a scene's lighting and its objects' materials.
    #[must_use]
    pub fn new(lighting: Lighting, materials: Vec<MaterialPair>, srgb: bool) -> Self {
        let sides: Vec<SideMaterial> = materials
            .iter()
            .flat_map(|pair| {
                [Facing::Front, Facing::Back].map(|facing| {
                    let (material, n) = lighting.model.side(pair, Vec3::Z, facing);
                    SideMaterial {
                        material: *material,
                        flip: n.z < 0.0,
                    }
                })
            })
            .collect();
        let products = sides
            .iter()
            .flat_map(|side| {
                let m = side.material;
                lighting
                    .lights
                    .iter()
                    .map(move |l| (m.diffuse * l.diffuse, m.specular * l.specular))
            })
            .collect();
        Self {
            products,
            lighting8: Lighting8::new(&lighting),
            sides8: sides.iter().map(Material8::splat).collect(),
            sides,
            lighting,
            materials,
            srgb,
        }
    }

    /// The lighting environment.
    #[must_use]
    pub fn lighting(&self) -> &Lighting {
        &self.lighting
    }

    /// The materials of an object.
    #[must_use]
    pub fn materials(&self, object: usize) -> Option<&MaterialPair> {
        self.materials.get(object)
    }

    /// Whether output is sRGB-encoded.
    #[must_use]
    pub fn srgb(&self) -> bool {
        self.srgb
    }

    /// The object and facing encoded in a side id (`object * 2 + back`).
    #[inline]
    fn side(&self, side: u32) -> (&MaterialPair, Facing) {
        let facing = if side & 1 == 1 {
            Facing::Back
        } else {
            Facing::Front
        };
        (&self.materials[(side / 2) as usize], facing)
    }

    /// The 8 lanes' materials: the precomputed splat when all lanes share a side (the common
    /// case), else gathered lane by lane into `scratch`.
    #[inline(always)]
    fn material8<'a>(
        &'a self,
        sides: &[u32; LANES],
        scratch: &'a mut Option<Material8>,
    ) -> &'a Material8 {
        if sides.iter().all(|&s| s == sides[0]) {
            &self.sides8[sides[0] as usize]
        } else {
            scratch.insert(Material8::gather(std::array::from_fn(|i| {
                &self.sides[sides[i] as usize]
            })))
        }
    }

    /// The precomputed light products of a segment whose lanes share one side; `None` for
    /// mixed sides (the kernel forms them per lane).
    #[inline(always)]
    fn products(&self, sides: &[u32; LANES]) -> Option<&[(Vec3, Vec3)]> {
        let lights = self.lighting.lights.len();
        let s = sides[0] as usize;
        sides
            .iter()
            .all(|&x| x == sides[0])
            .then(|| &self.products[s * lights..(s + 1) * lights])
    }

    /// Lights points `p` with interpolated normals `n` (normalized here; a zero normal stays
    /// zero) seen from the sides `side`, returning clamped linear colors.
    #[must_use]
    pub fn light_points(&self, kernel: Kernel, p: &[Vec3], n: &[Vec3], side: &[u32]) -> Vec<Vec3> {
        let len = p.len().min(n.len()).min(side.len());
        match kernel {
            Kernel::Scalar => (0..len)
                .map(|k| self.color_scalar(p[k], n[k], side[k]))
                .collect(),
            Kernel::Simd => {
                let mut out = Vec::with_capacity(len);
                for start in (0..len).step_by(LANES) {
                    // Lanes past the end repeat the last point; their results are dropped.
                    let at = |i: usize| (start + i).min(len - 1);
                    let pp = Vec3x8::from_vecs(std::array::from_fn(|i| p[at(i)]));
                    let nn = Vec3x8::from_vecs(std::array::from_fn(|i| n[at(i)]));
                    let ss: [u32; LANES] = std::array::from_fn(|i| side[at(i)]);
                    let c = self.colors8(pp, nn, &ss);
                    for i in 0..LANES.min(len - start) {
                        out.push(c.lane(i));
                    }
                }
                out
            }
        }
    }

    /// Quantizes 8 colors in `[0, 1]` to packed pixels.
    #[inline(always)]
    fn quantize8(&self, c: Vec3x8) -> [u32; LANES] {
        if self.srgb {
            pack_rgba8(srgb_encode8(c.x), srgb_encode8(c.y), srgb_encode8(c.z))
        } else {
            pack_rgba8(c.x, c.y, c.z)
        }
    }

    /// Shades a segment per pixel (world position in `a`, normal in `b`) to RGB bytes.
    /// Uncovered lanes are computed too (they repeat a covered lane) and ignored by callers.
    #[must_use]
    pub fn shade_segment(&self, kernel: Kernel, seg: &Segment) -> [u32; LANES] {
        match kernel {
            Kernel::Scalar => std::array::from_fn(|i| {
                let c = self.color_scalar(seg.a.lane(i), seg.b.lane(i), seg.sides[i]);
                pack(quantize_rgb(c, self.srgb))
            }),
            Kernel::Simd => self.quantize8(self.colors8(seg.a, seg.b, &seg.sides)),
        }
    }

    /// The reference kernel at one point: the side's materials and facing, the normalized
    /// normal, [`Lighting::color_at`].
    fn color_scalar(&self, p: Vec3, n: Vec3, side: u32) -> Vec3 {
        let (materials, facing) = self.side(side);
        self.lighting
            .color_at(materials, p, n.normalize_or_zero(), facing)
    }

    /// The SIMD kernel at 8 points, with their sides' materials and light products.
    #[inline(always)]
    fn colors8(&self, p: Vec3x8, n: Vec3x8, sides: &[u32; LANES]) -> Vec3x8 {
        let mut scratch = None;
        let products = self.products(sides);
        self.lighting8
            .shade(p, n, self.material8(sides, &mut scratch), products)
    }

    /// Shades segments per pixel like [`ShadeContext::shade_segment`]; `out` gets one entry
    /// per segment.
    pub fn shade_segments(&self, kernel: Kernel, segs: &[Segment], out: &mut [[u32; LANES]]) {
        for (s, o) in segs.iter().zip(out.iter_mut()) {
            *o = self.shade_segment(kernel, s);
        }
    }

    /// Quantizes a segment's colors (Gouraud, flat: the color in `a`) to RGB bytes, with the
    /// kernel's quantization (the scalar kernel's sRGB curve uses `powf`).
    #[must_use]
    pub fn color_segment(&self, kernel: Kernel, seg: &Segment) -> [u32; LANES] {
        match kernel {
            Kernel::Scalar => std::array::from_fn(|i| pack(quantize_rgb(seg.a.lane(i), self.srgb))),
            Kernel::Simd => self.quantize8(Vec3x8 {
                x: seg.a.x.saturate(),
                y: seg.a.y.saturate(),
                z: seg.a.z.saturate(),
            }),
        }
    }
}
