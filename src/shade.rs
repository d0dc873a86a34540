//! Shading: the lighting equation applied to a tile's visible surface (per-pixel mode), to
//! vertices (Gouraud) or to faces (flat), and quantization to 8 bits.
//!
//! Two kernels evaluate the same equation: [`Kernel::Scalar`], one point at a time through the
//! reference [`crate::lighting::Lighting::color_at`], and [`Kernel::Simd`], 8 points per step.
//! Both consume the same structure-of-arrays input, so either slots into the pipeline.

use glam::Vec3;

use crate::framebuffer::quantize_rgb;
use crate::lighting::{Facing, LightSource, Lighting, Material, MaterialPair, SpecularModel};
use crate::raster::Surface;
use crate::simd::{F32x8, LANES, Mask8, Vec3x8};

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
        let v = |f: fn(&Material) -> Vec3| Vec3x8::from_vecs(sides.map(|s| f(&s.material)));
        Self {
            emission: v(|m| m.emission),
            ambient: v(|m| m.ambient),
            diffuse: v(|m| m.diffuse),
            specular: v(|m| m.specular),
            shininess: F32x8::new(sides.map(|s| s.material.shininess)),
            flip: Mask8::from_bools(sides.map(|s| s.flip)),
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
    global_ambient: Vec3x8,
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
            global_ambient: Vec3x8::splat(l.model.global_ambient),
            local_viewer: l.model.local_viewer,
            blinn: l.model.specular == SpecularModel::Blinn,
            attenuate_ambient: l.model.attenuate_ambient,
        }
    }

    /// The equation of `crate::lighting` for 8 points at once: `p` world positions, `n`
    /// interpolated normals (normalized here), `m` their materials. Returns the clamped color.
    #[inline(always)]
    fn shade(&self, p: Vec3x8, n: Vec3x8, m: &Material8) -> Vec3x8 {
        let n = n.normalize_or_zero();
        let n = m.flip.select3(-n, n);
        let v = if self.local_viewer {
            (self.eye - p).normalize_or_zero()
        } else {
            self.backward
        };
        let mut color = m.emission + m.ambient.hadamard(self.global_ambient);
        let shininess_zero = m.shininess.eq(F32x8::ZERO);
        for light in &self.lights {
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
            let gain = match light.spot {
                Some((axis, cos_cutoff, exponent)) => {
                    let c = -l.dot(axis);
                    let inside = c.ge(cos_cutoff);
                    att * inside.select(c.max(F32x8::ZERO).pow(exponent), F32x8::ZERO)
                }
                None => att,
            };
            let n_dot_l = n.dot(l);
            let base = if self.blinn {
                n.dot((l + v).normalize_or_zero())
            } else {
                // r = 2 (n.l) n - l
                let r = n.mul_add(n_dot_l + n_dot_l, -l);
                r.dot(v)
            }
            .max(F32x8::ZERO);
            let lit = n_dot_l.gt(F32x8::ZERO);
            let spec = shininess_zero.select(F32x8::ONE, base.pow(m.shininess));
            let spec = lit.select(spec, F32x8::ZERO);
            let ambient = m.ambient.hadamard(light.ambient);
            let ambient = if self.attenuate_ambient {
                ambient * gain
            } else {
                ambient
            };
            let diffuse = m.diffuse.hadamard(light.diffuse) * (n_dot_l.max(F32x8::ZERO) * gain);
            let specular = m.specular.hadamard(light.specular) * (spec * gain);
            color += ambient + diffuse + specular;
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
        Self {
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

    /// The 8 lanes' materials: the precomputed splat when all lanes share a side.
    #[inline(always)]
    fn material8(&self, sides: &[u32; LANES]) -> std::borrow::Cow<'_, Material8> {
        if sides.iter().all(|&s| s == sides[0]) {
            std::borrow::Cow::Borrowed(&self.sides8[sides[0] as usize])
        } else {
            std::borrow::Cow::Owned(Material8::gather(sides.map(|s| &self.sides[s as usize])))
        }
    }

    /// Lights points `p` with interpolated normals `n` (normalized here; a zero normal stays
    /// zero) seen from the sides `side`, returning clamped linear colors.
    #[must_use]
    pub fn light_points(&self, kernel: Kernel, p: &[Vec3], n: &[Vec3], side: &[u32]) -> Vec<Vec3> {
        let len = p.len().min(n.len()).min(side.len());
        match kernel {
            Kernel::Scalar => (0..len)
                .map(|k| {
                    let (materials, facing) = self.side(side[k]);
                    self.lighting
                        .color_at(materials, p[k], n[k].normalize_or_zero(), facing)
                })
                .collect(),
            Kernel::Simd => {
                let mut out = Vec::with_capacity(len);
                for start in (0..len).step_by(LANES) {
                    // Lanes past the end repeat the last point; their results are dropped.
                    let at = |i: usize| (start + i).min(len - 1);
                    let pp = Vec3x8::from_vecs(std::array::from_fn(|i| p[at(i)]));
                    let nn = Vec3x8::from_vecs(std::array::from_fn(|i| n[at(i)]));
                    let ss: [u32; LANES] = std::array::from_fn(|i| side[at(i)]);
                    let c = self.lighting8.shade(pp, nn, &self.material8(&ss));
                    for i in 0..LANES.min(len - start) {
                        out.push(c.lane(i));
                    }
                }
                out
            }
        }
    }

    /// Quantizes 8 colors to RGB bytes.
    #[inline(always)]
    fn quantize8(&self, c: Vec3x8) -> [[u8; 3]; LANES] {
        let enc = |x: F32x8| if self.srgb { srgb_encode8(x) } else { x };
        let (r, g, b) = (enc(c.x).to_u8(), enc(c.y).to_u8(), enc(c.z).to_u8());
        std::array::from_fn(|i| [r[i], g[i], b[i]])
    }

    /// Shades a tile's visible surface per pixel (world position in `a`, normal in `b`) into
    /// the tile's RGB bytes (indexed by the surface's pixel indices).
    pub fn shade_surface(&self, kernel: Kernel, surface: &Surface, rgb: &mut [[u8; 3]]) {
        let len = surface.len();
        match kernel {
            Kernel::Scalar => {
                for k in 0..len {
                    let p = Vec3::new(surface.a[0][k], surface.a[1][k], surface.a[2][k]);
                    let n = Vec3::new(surface.b[0][k], surface.b[1][k], surface.b[2][k]);
                    let (materials, facing) = self.side(surface.side[k]);
                    let c = self
                        .lighting
                        .color_at(materials, p, n.normalize_or_zero(), facing);
                    rgb[usize::from(surface.index[k])] = quantize_rgb(c, self.srgb);
                }
            }
            Kernel::Simd => {
                let load = |v: &[f32], k: usize| {
                    F32x8::load(v, k).unwrap_or_else(|| {
                        // The partial last batch: pad with the last value.
                        F32x8::new(std::array::from_fn(|i| v[(k + i).min(len - 1)]))
                    })
                };
                for k in (0..len).step_by(LANES) {
                    let p = Vec3x8 {
                        x: load(&surface.a[0], k),
                        y: load(&surface.a[1], k),
                        z: load(&surface.a[2], k),
                    };
                    let n = Vec3x8 {
                        x: load(&surface.b[0], k),
                        y: load(&surface.b[1], k),
                        z: load(&surface.b[2], k),
                    };
                    let sides: [u32; LANES] =
                        std::array::from_fn(|i| surface.side[(k + i).min(len - 1)]);
                    let c = self.lighting8.shade(p, n, &self.material8(&sides));
                    let q = self.quantize8(c);
                    for (i, px) in q.iter().enumerate().take(LANES.min(len - k)) {
                        rgb[usize::from(surface.index[k + i])] = *px;
                    }
                }
            }
        }
    }

    /// Writes interpolated colors (Gouraud, flat: the color in `a`) into the tile's RGB bytes.
    pub fn write_colors(&self, surface: &Surface, rgb: &mut [[u8; 3]]) {
        for k in 0..surface.len() {
            let c = Vec3::new(surface.a[0][k], surface.a[1][k], surface.a[2][k]);
            rgb[usize::from(surface.index[k])] = quantize_rgb(c, self.srgb);
        }
    }
}
