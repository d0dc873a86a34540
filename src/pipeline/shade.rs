//! Shading: the lighting equation applied to a tile's visible surface (per-pixel mode), to
//! vertices (Gouraud) or to faces (flat), and quantization to 8 bits.
//!
//! The kernels evaluate the same equation: [`Kernel::Scalar`], one point at a time through the
//! reference [`crate::model::lighting::Lighting::color_at`]; [`Kernel::Simd8`], 8 points per step;
//! and [`Kernel::Simd`], which shades pairs of segments 16 points per step with AVX-512
//! ([`crate::simd::kernel16`]) where the CPU has it and the pair allows, and is `Simd8` otherwise.
//! All consume the same structure-of-arrays input, so any slots into the pipeline.
//!
//! The SIMD kernels have two forms: `OneSide` ([`crate::simd::one_side`]), for the common case
//! of lanes that see one side of one object under lights without spots (per-side and
//! per-light constants folded in advance), written once and run at 8 and at 16 lanes; and
//! `Lighting8`, the general 8-lane form (lanes of mixed sides, spot lights). All are held to
//! the scalar reference by the same tests.

use glam::Vec3;

use crate::model::color::{pack, quantize_rgb};
use crate::model::lighting::{Facing, Lighting, MaterialPair};
use crate::pipeline::resolve::Segment;
use crate::simd::avx512::Avx512;
use crate::simd::kernel8::{LightProducts8, Lighting8, Material8, quantize8, uniform_side};
use crate::simd::one_side::{LightProducts, OneSide, SideMaterial};
use crate::simd::{LANES, Mask8, Vec3x8, lanes_not_equal};

/// Which implementation of the lighting equation runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// One point at a time through the reference `shade` (f32, `powf`).
    Scalar,
    /// The fastest SIMD kernel this CPU runs: 16 points per step with AVX-512
    /// ([`crate::simd::kernel16`]) where two segments see one side and the CPU has it, else
    /// [`Kernel::Simd8`].
    #[default]
    Simd,
    /// Eight points per step in structure of arrays (`wide` f32x8), on every CPU.
    Simd8,
}

impl Kernel {
    /// The name the command line and the JSON report use.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Scalar => "scalar",
            Kernel::Simd => "simd",
            Kernel::Simd8 => "simd8",
        }
    }

    /// How many points one step of this kernel shades on this CPU (16 for [`Kernel::Simd`]
    /// where AVX-512 is detected).
    #[must_use]
    pub fn lanes(self) -> usize {
        match self {
            Kernel::Scalar => 1,
            Kernel::Simd8 => LANES,
            Kernel::Simd if Avx512::detect().is_some() => 2 * LANES,
            Kernel::Simd => LANES,
        }
    }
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
    /// Per side and light (`side * lights + light`): `kd * Ld`, `ks * Ls` and `ka * La`, the
    /// products the kernel would otherwise form per segment.
    products: Vec<LightProducts>,
    /// The same, broadcast for the one-side kernel.
    products8: Vec<LightProducts8>,
    lighting8: Lighting8,
    /// The one-side kernel, when the lighting has no spot light.
    one_side: Option<OneSide>,
    /// The CPU's AVX-512, for [`Kernel::Simd`] on segment pairs.
    avx512: Option<Avx512>,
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
        let products: Vec<LightProducts> = sides
            .iter()
            .flat_map(|side| {
                let m = side.material;
                lighting.lights.iter().map(move |l| LightProducts {
                    diffuse: m.diffuse * l.diffuse,
                    specular: m.specular * l.specular,
                    ambient: m.ambient * l.ambient,
                })
            })
            .collect();
        Self {
            one_side: OneSide::new(&lighting, &sides),
            avx512: Avx512::detect(),
            products8: products.iter().map(LightProducts8::splat).collect(),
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
        match uniform_side(sides) {
            Some(s) => &self.sides8[s as usize],
            None => scratch.insert(Material8::gather(std::array::from_fn(|i| {
                &self.sides[sides[i] as usize]
            }))),
        }
    }

    /// The precomputed light products of a segment whose lanes share one side; `None` for
    /// mixed sides (the kernel forms them per lane).
    #[inline(always)]
    fn products(&self, sides: &[u32; LANES]) -> Option<&[LightProducts]> {
        uniform_side(sides).map(|s| self.side_products(s))
    }

    /// The light products of side `side`, one per light.
    #[inline(always)]
    fn side_products(&self, side: u32) -> &[LightProducts] {
        &self.products[self.side_lights(side)]
    }

    /// [`ShadeContext::side_products`] broadcast, for the one-side kernel.
    #[inline(always)]
    fn side_products8(&self, side: u32) -> &[LightProducts8] {
        &self.products8[self.side_lights(side)]
    }

    /// Where side `side`'s per-light entries lie in the per-side-and-light tables.
    #[inline(always)]
    fn side_lights(&self, side: u32) -> std::ops::Range<usize> {
        let lights = self.lighting.lights.len();
        let s = side as usize;
        s * lights..(s + 1) * lights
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
            Kernel::Simd | Kernel::Simd8 => {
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
        quantize8(c, self.srgb)
    }

    /// Shades a segment per pixel (world position in `a`, normal in `b`) to RGB bytes.
    /// Uncovered lanes are computed too (they repeat a covered lane) and ignored by callers.
    #[inline(always)]
    #[must_use]
    pub fn shade_segment(&self, kernel: Kernel, seg: &Segment) -> [u32; LANES] {
        match kernel {
            Kernel::Scalar => std::array::from_fn(|i| {
                let c = self.color_scalar(seg.a.lane(i), seg.b.lane(i), seg.sides[i]);
                pack(quantize_rgb(c, self.srgb))
            }),
            Kernel::Simd | Kernel::Simd8 => self.quantize8(self.colors8(seg.a, seg.b, &seg.sides)),
        }
    }

    /// The reference kernel at one point: the side's materials and facing, the normalized
    /// normal, [`Lighting::color_at`].
    fn color_scalar(&self, p: Vec3, n: Vec3, side: u32) -> Vec3 {
        let (materials, facing) = self.side(side);
        self.lighting
            .color_at(materials, p, n.normalize_or_zero(), facing)
    }

    /// The SIMD kernel at 8 points, with their sides' materials and light products: the
    /// one-side kernel when the 8 lanes share a side and the lighting allows it, else the
    /// general one.
    #[inline(always)]
    fn colors8(&self, p: Vec3x8, n: Vec3x8, sides: &[u32; LANES]) -> Vec3x8 {
        if let Some(one) = &self.one_side {
            if let Some(s) = uniform_side(sides) {
                return one.shade(p, n, s as usize, self.side_products8(s));
            }
            // Two sides (a silhouette: an object and what lies behind it): the one-side
            // kernel once per side, each lane taking its own side's result.
            let (s0, s1) = (sides[0], sides[LANES - 1]);
            if sides.iter().all(|&x| x == s0 || x == s1) {
                let c0 = one.shade(p, n, s0 as usize, self.side_products8(s0));
                let c1 = one.shade(p, n, s1 as usize, self.side_products8(s1));
                let first = Mask8::from_bools(std::array::from_fn(|i| sides[i] == s0));
                return first.select3(c0, c1);
            }
        }
        let mut scratch = None;
        self.lighting8.shade(
            p,
            n,
            self.material8(sides, &mut scratch),
            self.products(sides),
        )
    }

    /// Whether [`Kernel::Simd`] shades segment pairs on 16 lanes on this CPU (AVX-512).
    #[must_use]
    pub fn has_avx512(&self) -> bool {
        self.avx512.is_some()
    }

    /// The AVX-512 token, when the CPU has the features.
    #[must_use]
    pub(crate) fn avx512(&self) -> Option<Avx512> {
        self.avx512
    }

    /// Shades two segments like [`ShadeContext::shade_segment`]. With [`Kernel::Simd`], on a
    /// CPU with AVX-512, when all 16 lanes see one side under spot-free lights (any shininess:
    /// the 16-lane kernel raises a fractional one by `pow` on each half), they run through the
    /// 16-lane kernel together.
    #[inline(always)]
    #[must_use]
    pub fn shade_pair(&self, kernel: Kernel, a: &Segment, b: &Segment) -> [[u32; LANES]; 2] {
        if let Some(c) = self.shade16(kernel, a, b) {
            return c;
        }
        [self.shade_segment(kernel, a), self.shade_segment(kernel, b)]
    }

    /// The 16-lane kernel's pixels of two segments, when it applies.
    #[inline(always)]
    fn shade16(&self, kernel: Kernel, a: &Segment, b: &Segment) -> Option<[[u32; LANES]; 2]> {
        let (Kernel::Simd, Some(isa), Some(one)) = (kernel, self.avx512, &self.one_side) else {
            return None;
        };
        let run = |side: u32| {
            one.sides.get(side as usize)?;
            let products = self.side_products(side);
            Some(isa.shade(
                one,
                [a.a, b.a],
                [a.b, b.b],
                side as usize,
                products,
                self.srgb,
            ))
        };
        // Lanes of each segment that see a side other than `side`.
        let other = |seg: &Segment, side: u32| lanes_not_equal(&seg.sides, side);
        let (s0, s1) = (a.sides[0], b.sides[LANES - 1]);
        let (a_other, b_other) = (other(a, s0), other(b, s0));
        if a_other == 0 && b_other == 0 {
            return run(s0);
        }
        // Two sides, at least one segment a silhouette holding both (an object's edge over
        // what lies behind it): all 16 lanes once per side, each lane taking its own side's
        // pixel, instead of three or four 8-lane runs. Two segments of one side each stay on
        // 8 lanes, one run each.
        if a_other & other(a, s1) != 0 || b_other & other(b, s1) != 0 {
            return None;
        }
        if a_other == 0 && other(b, s1) == 0 {
            return None;
        }
        let (c0, c1) = (run(s0)?, run(s1)?);
        let pick = |c0: [u32; LANES], c1: [u32; LANES], second: u8| {
            std::array::from_fn(|i| if second & (1 << i) != 0 { c1[i] } else { c0[i] })
        };
        Some([pick(c0[0], c1[0], a_other), pick(c0[1], c1[1], b_other)])
    }

    /// Shades segments per pixel like [`ShadeContext::shade_segment`], in pairs like
    /// [`ShadeContext::shade_pair`]; `out` gets one entry per segment.
    pub fn shade_segments(&self, kernel: Kernel, segs: &[Segment], out: &mut [[u32; LANES]]) {
        for (s, o) in segs.chunks(2).zip(out.chunks_mut(2)) {
            if let ([a, b], [oa, ob]) = (s, &mut *o) {
                [*oa, *ob] = self.shade_pair(kernel, a, b);
            } else {
                for (s, o) in s.iter().zip(o.iter_mut()) {
                    *o = self.shade_segment(kernel, s);
                }
            }
        }
    }

    /// The linear colors, clamped to `[0, 1]`, of a resolved segment: lit per pixel
    /// (`per_pixel`: position in `a`, normal in `b`, as [`ShadeContext::shade_segment`]) or
    /// the color in `a` (Gouraud, flat). Quantized with [`ShadeContext::quantize_colors`],
    /// they give the pixels those functions give, for every kernel but the 16-lane one.
    #[inline(always)]
    #[must_use]
    pub fn linear_colors(&self, kernel: Kernel, per_pixel: bool, seg: &Segment) -> Vec3x8 {
        match (per_pixel, kernel) {
            (true, Kernel::Scalar) => Vec3x8::from_vecs(std::array::from_fn(|i| {
                self.color_scalar(seg.a.lane(i), seg.b.lane(i), seg.sides[i])
            })),
            (true, Kernel::Simd | Kernel::Simd8) => self.colors8(seg.a, seg.b, &seg.sides),
            (false, _) => Vec3x8 {
                x: seg.a.x.saturate(),
                y: seg.a.y.saturate(),
                z: seg.a.z.saturate(),
            },
        }
    }

    /// Quantizes 8 linear colors in `[0, 1]` to packed pixels, with the kernel's quantization
    /// (the scalar kernel's sRGB curve uses `powf`).
    #[inline(always)]
    #[must_use]
    pub fn quantize_colors(&self, kernel: Kernel, c: Vec3x8) -> [u32; LANES] {
        match kernel {
            Kernel::Scalar => std::array::from_fn(|i| pack(quantize_rgb(c.lane(i), self.srgb))),
            Kernel::Simd | Kernel::Simd8 => self.quantize8(c),
        }
    }

    /// Quantizes a segment's colors (Gouraud, flat: the color in `a`) to RGB bytes, with the
    /// kernel's quantization (the scalar kernel's sRGB curve uses `powf`).
    #[must_use]
    pub fn color_segment(&self, kernel: Kernel, seg: &Segment) -> [u32; LANES] {
        match kernel {
            Kernel::Scalar => std::array::from_fn(|i| pack(quantize_rgb(seg.a.lane(i), self.srgb))),
            Kernel::Simd | Kernel::Simd8 => self.quantize8(Vec3x8 {
                x: seg.a.x.saturate(),
                y: seg.a.y.saturate(),
                z: seg.a.z.saturate(),
            }),
        }
    }
}
