//! `specula explain`: every term of the equation at the surface point seen at one pixel.
//!
//! Contract: the surface is read back from the same rasterization that renders the frame
//! ([`crate::pipeline::render::Prepared::probe`]); the terms come from the reference
//! [`crate::model::lighting::shade`] at that point, and the reported 8-bit value is the pixel the
//! renderer writes (same tile, same kernel), so `explain` and `render` cannot disagree about
//! the output. The terms are those of the color the pixel shows:
//!
//! - per-pixel (Phong) shading: the equation at the pixel's surface point, with the
//!   interpolated normal; `quantize(color) == rgb8` (within 1/255 between kernels);
//! - flat shading: the equation at the face's centroid with the face normal, which is what
//!   every pixel of the face shows;
//! - Gouraud shading: the pixel interpolates the lit colors of the triangle's three vertices
//!   (of the side seen) with its perspective-correct weights, `quantize(sum w_i c_i) ==
//!   rgb8` within 1/255; the equation at the pixel's point follows for comparison, as
//!   per-pixel shading would compute it.
//!
//! Multisampled (`samples` > 1), the pixel is the mean of its samples' colors: the
//! explanation lists each triangle (or the background) that covers samples there, with its
//! sample count and its color at the pixel center, and explains the surface of the share of
//! the most samples.

use std::fmt::Write as _;

use glam::Vec3;
use serde_json::{Value, json};

use crate::model::lighting::{Facing, LightSource, Shading};
use crate::model::vectors::{angle_between, refract};
use crate::pipeline::render::{Prepared, StageTimes, prepare};
use crate::pipeline::shade::Kernel;
use crate::scene::mesh::NormalOrigin;
use crate::scene::{Scene, ShadingMode};

/// Why a pixel cannot be explained.
#[derive(Debug, thiserror::Error)]
pub enum ExplainError {
    /// The pixel is outside the image.
    #[error(
        "pixel ({x}, {y}) is outside the {width}x{height} image; expected 0 <= x < {width} and 0 <= y < {height}"
    )]
    OutsideImage {
        /// Column.
        x: usize,
        /// Row.
        y: usize,
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
    },
}

/// The explanation of one pixel.
#[derive(Clone, Debug)]
pub struct Explanation {
    /// The pixel.
    pub pixel: (usize, usize),
    /// The 8-bit value the renderer writes there.
    pub rgb8: [u8; 3],
    /// The 8-bit background color (for background pixels).
    pub background: Option<[u8; 3]>,
    /// The surface, for a non-background pixel (multisampled: of the share of the most
    /// samples).
    pub surface: Option<SurfaceTerms>,
    /// Samples per pixel.
    pub samples: u32,
    /// Multisampled: what covers the pixel's samples (empty with one sample).
    pub shares: Vec<ShareTerms>,
}

/// A triangle's (or the background's) part of a multisampled pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct ShareTerms {
    /// The object (index and mesh description) and triangle; `None` for the background.
    pub surface: Option<(usize, String, usize, Facing)>,
    /// Samples of the pixel it covers.
    pub samples: u32,
    /// Its linear color at the pixel center, clamped to `[0, 1]`.
    pub color: Vec3,
}

impl Explanation {
    /// Multisampled: the mean of the shares' colors weighted by their samples (the pixel
    /// before quantization); `None` with one sample.
    #[must_use]
    pub fn mean_color(&self) -> Option<Vec3> {
        if self.shares.is_empty() {
            return None;
        }
        let sum: Vec3 = self.shares.iter().map(|s| s.color * s.samples as f32).sum();
        Some(sum / self.samples as f32)
    }
}

/// The terms at a surface point.
#[derive(Clone, Debug)]
pub struct SurfaceTerms {
    /// Object index and a description of its mesh.
    pub object: (usize, String),
    /// Triangle index in the object's mesh.
    pub triangle: usize,
    /// Material name lit with (the back material for a two-sided back face).
    pub material: String,
    /// Side seen.
    pub facing: Facing,
    /// The shading mode of the scene.
    pub mode: ShadingMode,
    /// Refractive indices used for `t`.
    pub eta: (f32, f32),
    /// Every term of the equation, from the reference `shade` (its `n` is the normal used,
    /// flipped for a two-sided back face).
    pub shading: Shading,
    /// World position the terms are evaluated at: the pixel's surface point, or (flat
    /// shading) the face's centroid.
    pub p: Vec3,
    /// The refracted direction per light (`None` on total internal reflection).
    pub t: Vec<Option<Vec3>>,
    /// Gouraud shading: what the pixel interpolates.
    pub gouraud: Option<GouraudTerms>,
    /// A formula surface (and not flat shading): where each vertex normal came from.
    pub normal_origin: Option<[VertexNormal; 3]>,
}

/// One vertex normal of a formula surface and where it came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VertexNormal {
    /// The unit world normal of the vertex.
    pub n: Vec3,
    /// Its perspective-correct weight at the pixel center.
    pub weight: f32,
    /// How the mesh found it.
    pub origin: VertexOrigin,
}

/// How a formula surface's vertex normal was found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VertexOrigin {
    /// `du x dv / |du x dv|` at `(u, v)`, or at a pole the limit from the neighbouring grid
    /// points.
    Parametric {
        /// The vertex's parameters.
        uv: [f32; 2],
        /// Whether `du x dv` vanishes there.
        pole: bool,
    },
    /// `grad f / |grad f|` at the object-space point `p` where `f = f`, or (singular) the mean
    /// of the adjacent faces' normals.
    Implicit {
        /// The vertex, in object space.
        p: Vec3,
        /// `f(p)` after refinement.
        f: f32,
        /// Whether the gradient vanishes there.
        singular: bool,
    },
}

/// The vertex normals of the hit triangle of a formula mesh, with their origins; `None` for
/// other meshes.
fn normal_origin(
    scene: &Scene,
    prepared: &Prepared,
    object: usize,
    triangle: usize,
    vertices: [usize; 3],
    weights: [f32; 3],
) -> Option<[VertexNormal; 3]> {
    let mesh = &scene.objects[object].mesh;
    let origin = mesh.origin.as_deref()?;
    let local = *mesh.triangles.get(triangle)?;
    let mut out = [None; 3];
    for k in 0..3 {
        let i = local[k] as usize;
        let origin = match origin {
            NormalOrigin::Parametric { uv, pole } => VertexOrigin::Parametric {
                uv: *uv.get(i)?,
                pole: *pole.get(i)?,
            },
            NormalOrigin::Implicit { f, singular } => VertexOrigin::Implicit {
                p: *mesh.positions.get(i)?,
                f: *f.get(i)?,
                singular: *singular.get(i)?,
            },
        };
        out[k] = Some(VertexNormal {
            n: *prepared.vertices.normal.get(vertices[k])?,
            weight: weights[k],
            origin,
        });
    }
    Some(out.map(|v| v.expect("all three set")))
}

/// What a Gouraud-shaded pixel is: the lit colors of its triangle's vertices and its weights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GouraudTerms {
    /// The colors of the side seen at the input triangle's three vertices, as the vertex
    /// stage lit them (clamped to `[0, 1]` when the pixel is written).
    pub vertex_colors: [Vec3; 3],
    /// The pixel center's perspective-correct weights of the three vertices.
    pub weights: [f32; 3],
}

impl GouraudTerms {
    /// The interpolated color, `sum w_i c_i`, clamped to `[0, 1]`.
    #[must_use]
    pub fn color(&self) -> Vec3 {
        let [c0, c1, c2] = self.vertex_colors;
        let [w0, w1, w2] = self.weights;
        (c0 * w0 + c1 * w1 + c2 * w2).clamp(Vec3::ZERO, Vec3::ONE)
    }
}

/// Explains pixel `(x, y)` of `scene` rendered with `kernel`; `eta` gives the media for `t`.
pub fn explain(
    scene: &Scene,
    x: usize,
    y: usize,
    kernel: Kernel,
    eta: (f32, f32),
) -> Result<Explanation, ExplainError> {
    let prepared = prepare(scene, kernel, &mut StageTimes::default());
    explain_prepared(scene, &prepared, x, y, kernel, eta)
}

/// [`explain`] on an already prepared frame (to explain many pixels of one frame).
pub fn explain_prepared(
    scene: &Scene,
    prepared: &Prepared,
    x: usize,
    y: usize,
    kernel: Kernel,
    eta: (f32, f32),
) -> Result<Explanation, ExplainError> {
    let outside = || ExplainError::OutsideImage {
        x,
        y,
        width: prepared.grid.width,
        height: prepared.grid.height,
    };
    let probe = prepared.probe(x, y, kernel).ok_or_else(outside)?;
    let samples = prepared.samples.count() as u32;
    let shares: Vec<ShareTerms> = probe
        .shares
        .iter()
        .map(|share| ShareTerms {
            surface: share.surface.map(|h| {
                let name = scene.objects[h.object].mesh_name.clone();
                (h.object, name, h.triangle, h.facing)
            }),
            samples: share.samples,
            color: share.color,
        })
        .collect();
    let Some(hit) = probe.surface else {
        return Ok(Explanation {
            pixel: (x, y),
            rgb8: probe.rgb8,
            background: Some(crate::model::color::unpack(prepared.background)),
            surface: None,
            samples,
            shares,
        });
    };
    let object = &scene.objects[hit.object];
    let lighting = scene.lighting();
    let world = hit.vertices.map(|i| prepared.vertices.world[i]);
    let p = match scene.shading {
        ShadingMode::Flat => (world[0] + world[1] + world[2]) / 3.0,
        ShadingMode::Phong | ShadingMode::Gouraud => hit.p,
    };
    let gouraud = prepared.vertex_colors.as_ref().map(|(front, back)| {
        let colors = match hit.facing {
            Facing::Front => front,
            Facing::Back => back,
        };
        GouraudTerms {
            vertex_colors: hit.vertices.map(|i| colors[i]),
            weights: hit.weights,
        }
    });
    let shading = lighting.shade_point(&object.materials, p, hit.n, hit.facing);
    let two_sided_back = scene.model.two_sided && hit.facing == Facing::Back;
    let material = if two_sided_back {
        object.back_material_name.clone()
    } else {
        object.material_name.clone()
    };
    let t = shading
        .lights
        .iter()
        .map(|l| refract(shading.n, l.l, eta.0, eta.1))
        .collect();
    let normal_origin = match scene.shading {
        ShadingMode::Flat => None,
        ShadingMode::Phong | ShadingMode::Gouraud => normal_origin(
            scene,
            prepared,
            hit.object,
            hit.triangle,
            hit.vertices,
            hit.weights,
        ),
    };
    Ok(Explanation {
        pixel: (x, y),
        rgb8: probe.rgb8,
        background: None,
        samples,
        shares,
        surface: Some(SurfaceTerms {
            object: (hit.object, object.mesh_name.clone()),
            triangle: hit.triangle,
            material,
            facing: hit.facing,
            mode: scene.shading,
            eta,
            p,
            t,
            shading,
            gouraud,
            normal_origin,
        }),
    })
}

fn v3(v: Vec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

fn j3(v: Vec3) -> Value {
    json!([v.x, v.y, v.z])
}

fn facing_name(f: Facing) -> &'static str {
    match f {
        Facing::Front => "front",
        Facing::Back => "back",
    }
}

impl Explanation {
    /// The explanation as text, one term per line.
    #[must_use]
    pub fn to_text(&self, scene: &Scene) -> String {
        let mut o = String::new();
        let (x, y) = self.pixel;
        self.shares_text(&mut o);
        let Some(s) = &self.surface else {
            let _ = writeln!(o, "pixel ({x}, {y}): background, no surface");
            let what = if self.shares.is_empty() {
                "the background color"
            } else {
                "the pixel `specula render` writes"
            };
            let _ = writeln!(o, "rgb8 = {:?} ({what})", self.rgb8);
            return o;
        };
        let sh = &s.shading;
        let _ = writeln!(
            o,
            "pixel ({x}, {y}): object {} ({}), triangle {}, {} face, material \"{}\"",
            s.object.0,
            s.object.1,
            s.triangle,
            facing_name(s.facing),
            s.material
        );
        match (s.mode, &s.gouraud) {
            (ShadingMode::Gouraud, Some(g)) => {
                let _ = writeln!(
                    o,
                    "shading = \"gouraud\": the pixel interpolates its triangle's vertex colors with its perspective-correct weights"
                );
                for (i, (c, w)) in g.vertex_colors.iter().zip(g.weights).enumerate() {
                    let _ = writeln!(o, "  vertex {i}: color {}  weight w{i} = {w:.5}", v3(*c));
                }
                let _ = writeln!(o, "  w0 c0 + w1 c1 + w2 c2 = {} (clamped)", v3(g.color()));
                let _ = writeln!(
                    o,
                    "rgb8 = {:?} (the pixel `specula render` writes)",
                    self.rgb8
                );
                let _ = writeln!(
                    o,
                    "for comparison, the equation at the pixel's point (what per-pixel shading shows):"
                );
            }
            (ShadingMode::Flat, _) => {
                let _ = writeln!(
                    o,
                    "shading = \"flat\": the pixel shows its face's color, the equation at the face's centroid with the face normal"
                );
            }
            _ => {
                let _ = writeln!(
                    o,
                    "shading = \"phong\": the pixel shows the equation at its surface point, with the interpolated normal"
                );
            }
        }
        let at = if s.mode == ShadingMode::Flat {
            " (the face's centroid)"
        } else {
            ""
        };
        let _ = writeln!(o, "p = {}{at}", v3(s.p));
        let flipped = if scene.model.two_sided && s.facing == Facing::Back {
            " (flipped: two-sided back face)"
        } else {
            ""
        };
        let _ = writeln!(o, "n = {}{flipped}", v3(sh.n));
        if let Some(vertices) = &s.normal_origin {
            let _ = writeln!(
                o,
                "  from the surface's formula: its vertex normals n_i, interpolated with the weights w_i and normalized"
            );
            for (i, v) in vertices.iter().enumerate() {
                let why = match v.origin {
                    VertexOrigin::Parametric { uv, pole: false } => format!(
                        "du x dv / |du x dv| at (u, v) = ({:.4}, {:.4})",
                        uv[0], uv[1]
                    ),
                    VertexOrigin::Parametric { uv, pole: true } => format!(
                        "the limit of du x dv from the neighbouring grid points at the pole (u, v) = ({:.4}, {:.4})",
                        uv[0], uv[1]
                    ),
                    VertexOrigin::Implicit {
                        p,
                        f,
                        singular: false,
                    } => format!(
                        "grad f / |grad f| at p = {} (object space), f(p) = {f:.4}",
                        v3(p)
                    ),
                    VertexOrigin::Implicit {
                        p,
                        f,
                        singular: true,
                    } => format!(
                        "the mean of the adjacent faces' normals (grad f = 0) at p = {} (object space), f(p) = {f:.4}",
                        v3(p)
                    ),
                };
                let _ = writeln!(
                    o,
                    "  vertex {i}: n{i} = {why}; world n{i} = {}, w{i} = {:.5}",
                    v3(v.n),
                    v.weight
                );
            }
        }
        let _ = writeln!(
            o,
            "v = {} ({})",
            v3(sh.v),
            if scene.model.local_viewer {
                "toward the eye"
            } else {
                "camera's backward axis"
            }
        );
        let _ = writeln!(o, "emission        ke                = {}", v3(sh.emission));
        let _ = writeln!(
            o,
            "global ambient  ka * global       = {}",
            v3(sh.global_ambient)
        );
        for (i, (l, t)) in sh.lights.iter().zip(&s.t).enumerate() {
            let light = &scene.lights[i];
            let what = match light.source {
                LightSource::Point(q) => format!("point at {}", v3(q)),
                LightSource::Directional(d) => format!("directional toward {}", v3(d)),
            };
            let _ = writeln!(o, "light {i} ({what}):");
            let d = if l.distance.is_finite() {
                format!("{:.4}", l.distance)
            } else {
                "infinite".into()
            };
            let _ = writeln!(
                o,
                "  l = {}  d = {d}  attenuation = {:.5}  spot = {:.5}",
                v3(l.l),
                l.attenuation,
                l.spot
            );
            let _ = writeln!(
                o,
                "  n.l = {:.5} (theta = {:.2} deg){}",
                l.n_dot_l,
                angle_between(sh.n, l.l).to_degrees(),
                if l.n_dot_l > 0.0 {
                    ""
                } else {
                    ": the dark side, no diffuse, no highlight"
                }
            );
            let alpha = angle_between(l.r, sh.v).to_degrees();
            let _ = writeln!(
                o,
                "  r = {} (alpha between r and v = {alpha:.2} deg)  h = {}",
                v3(l.r),
                v3(l.h)
            );
            let _ = match t {
                Some(t) => writeln!(o, "  t = {} (eta {} -> {})", v3(*t), s.eta.0, s.eta.1),
                None => writeln!(
                    o,
                    "  t: total internal reflection (eta {} -> {})",
                    s.eta.0, s.eta.1
                ),
            };
            let model = match scene.model.specular {
                crate::model::lighting::SpecularModel::Blinn => "n.h",
                crate::model::lighting::SpecularModel::Phong => "r.v",
            };
            let _ = writeln!(
                o,
                "  ambient   ka * La{}          = {}",
                if scene.model.attenuate_ambient {
                    " * att * spot"
                } else {
                    ""
                },
                v3(l.ambient)
            );
            let _ = writeln!(
                o,
                "  diffuse   att * spot * kd * max(0, n.l) * Ld = {}",
                v3(l.diffuse)
            );
            let _ = writeln!(
                o,
                "  specular  att * spot * ks * max(0, {model})^s * Ls = {}  ({model} = {:.5}, ^s = {:.5})",
                v3(l.specular),
                l.specular_base,
                l.specular_factor
            );
        }
        let _ = writeln!(o, "sum            = {}", v3(sh.sum));
        let _ = writeln!(o, "color (clamped) = {}", v3(sh.color));
        if s.gouraud.is_none() {
            let _ = writeln!(
                o,
                "rgb8 = {:?} (the pixel `specula render` writes)",
                self.rgb8
            );
        }
        o
    }

    /// Multisampled: the shares of the pixel, one line each, and their mean.
    fn shares_text(&self, o: &mut String) {
        let Some(mean) = self.mean_color() else {
            return;
        };
        let (x, y) = self.pixel;
        let _ = writeln!(
            o,
            "pixel ({x}, {y}): {} samples; each triangle is shaded once, at the pixel center, and the pixel is the mean of its samples' colors:",
            self.samples
        );
        for share in &self.shares {
            let what = match &share.surface {
                Some((object, mesh, triangle, facing)) => format!(
                    "object {object} ({mesh}), triangle {triangle}, {} face",
                    facing_name(*facing)
                ),
                None => "background".to_string(),
            };
            let _ = writeln!(
                o,
                "  {}/{} samples  {what}: color {}",
                share.samples,
                self.samples,
                v3(share.color)
            );
        }
        let _ = writeln!(o, "  mean = {}", v3(mean));
        if self.surface.is_some() && self.shares.len() > 1 {
            let _ = writeln!(o, "the share of the most samples, explained:");
        }
    }

    /// The shares as JSON (`[]` with one sample).
    fn shares_json(&self) -> Value {
        let shares: Vec<Value> = self
            .shares
            .iter()
            .map(|share| match &share.surface {
                Some((object, mesh, triangle, facing)) => json!({
                    "samples": share.samples,
                    "background": false,
                    "object": object,
                    "mesh": mesh,
                    "triangle": triangle,
                    "facing": facing_name(*facing),
                    "color": j3(share.color),
                }),
                None => json!({
                    "samples": share.samples,
                    "background": true,
                    "color": j3(share.color),
                }),
            })
            .collect();
        Value::Array(shares)
    }

    /// The explanation as one JSON object (keys documented in `docs/explain.md`).
    #[must_use]
    pub fn to_json(&self, scene: &Scene) -> Value {
        let (x, y) = self.pixel;
        let Some(s) = &self.surface else {
            return json!({
                "pixel": [x, y],
                "background": true,
                "rgb8": self.rgb8,
                "background_rgb8": self.background,
                "samples": self.samples,
                "shares": self.shares_json(),
            });
        };
        let sh = &s.shading;
        let lights: Vec<Value> = sh
            .lights
            .iter()
            .zip(&s.t)
            .map(|(l, t)| {
                json!({
                    "l": j3(l.l),
                    "d": if l.distance.is_finite() { json!(l.distance) } else { Value::Null },
                    "attenuation": l.attenuation,
                    "spot": l.spot,
                    "n_dot_l": l.n_dot_l,
                    "theta_deg": angle_between(sh.n, l.l).to_degrees(),
                    "r": j3(l.r),
                    "h": j3(l.h),
                    "alpha_deg": angle_between(l.r, sh.v).to_degrees(),
                    "t": t.map(j3),
                    "specular_base": l.specular_base,
                    "specular_factor": l.specular_factor,
                    "ambient": j3(l.ambient),
                    "diffuse": j3(l.diffuse),
                    "specular": j3(l.specular),
                })
            })
            .collect();
        let mut value = json!({
            "pixel": [x, y],
            "background": false,
            "object": s.object.0,
            "mesh": s.object.1,
            "triangle": s.triangle,
            "material": s.material,
            "facing": facing_name(s.facing),
            "shading": match s.mode { ShadingMode::Phong => "phong", ShadingMode::Gouraud => "gouraud", ShadingMode::Flat => "flat" },
            "specular_model": match scene.model.specular { crate::model::lighting::SpecularModel::Blinn => "blinn", crate::model::lighting::SpecularModel::Phong => "phong" },
            "eta": [s.eta.0, s.eta.1],
            "p": j3(s.p),
            "n": j3(sh.n),
            "v": j3(sh.v),
            "emission": j3(sh.emission),
            "global_ambient": j3(sh.global_ambient),
            "lights": lights,
            "sum": j3(sh.sum),
            "color": j3(sh.color),
            "rgb8": self.rgb8,
            "samples": self.samples,
            "shares": self.shares_json(),
        });
        if let Some(vertices) = &s.normal_origin {
            let list: Vec<Value> = vertices
                .iter()
                .map(|v| {
                    let mut item = json!({ "n": j3(v.n), "weight": v.weight });
                    match v.origin {
                        VertexOrigin::Parametric { uv, pole } => {
                            item["rule"] = json!(if pole { "pole_limit" } else { "du_cross_dv" });
                            item["uv"] = json!(uv);
                        }
                        VertexOrigin::Implicit { p, f, singular } => {
                            item["rule"] = json!(if singular { "face_mean" } else { "gradient" });
                            item["p"] = j3(p);
                            item["f"] = json!(f);
                        }
                    }
                    item
                })
                .collect();
            value["normal_origin"] = json!({ "vertices": list });
        }
        if let Some(g) = &s.gouraud {
            value["gouraud"] = json!({
                "vertex_colors": g.vertex_colors.map(j3),
                "weights": g.weights,
            });
        }
        value
    }
}
