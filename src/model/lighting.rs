//! The Phong illumination model: materials, lights, the light model, and the scalar reference
//! [`shade`].
//!
//! For a surface point `p` with unit normal `n`, unit view vector `v` and, per light `i`, unit
//! light vector `l_i` (all pointing away from `p`, see the crate's conventions):
//!
//! ```text
//! I = ke + ka * global_ambient
//!       + sum_i [ ka * La_i + att_i * spot_i * ( kd * max(0, n.l_i) * Ld_i
//!                                               + f_i * ks * spec_i * Ls_i ) ]
//! ```
//!
//! - `att_i = 1 / (a + b d + c d^2)` for a point light at distance `d`, `1` for a directional
//!   one. With `attenuate_ambient` the ambient term `ka * La_i` is multiplied by
//!   `att_i * spot_i` too (OpenGL's rule).
//! - `spec_i = max(0, n.h)^s` with `h = normalize(l + v)` (Blinn, [`SpecularModel::Blinn`]) or
//!   `max(0, r.v)^s` with `r = 2(n.l)n - l` (Phong, [`SpecularModel::Phong`]); `s = 0` gives
//!   `1`.
//! - `f_i = 1` where `n.l_i > 0`, else `0`: no highlight on the dark side.
//! - `spot_i = 1` without a spot, else OpenGL's `max(0, -l.d)^exponent` inside the cutoff cone
//!   and `0` outside.
//! - Each channel of `I` is clamped to `[0, 1]` after the sum.
//!
//! The same equation is evaluated 8 pixels at a time by the SIMD kernel; [`shade`] is the
//! reference it is tested against, and it returns every term so that a pixel can be explained.

use glam::Vec3;

use crate::model::vectors::{halfway, reflect};

/// A surface material, as OpenGL's `glMaterial`: `ke`, `ka`, `kd`, `ks` and the shininess `s`.
///
/// [`Material::default`] is OpenGL's default material: emission 0, ambient 0.2, diffuse 0.8,
/// specular 0, shininess 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// `ke`: light the surface emits by itself, added unconditionally.
    pub emission: Vec3,
    /// `ka`: reflectance for ambient light (global and per light).
    pub ambient: Vec3,
    /// `kd`: Lambertian (diffuse) reflectance.
    pub diffuse: Vec3,
    /// `ks`: specular reflectance.
    pub specular: Vec3,
    /// `s`: the specular exponent, `>= 0` (OpenGL allows 0..=128; larger is allowed here).
    pub shininess: f32,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            emission: Vec3::ZERO,
            ambient: Vec3::splat(0.2),
            diffuse: Vec3::splat(0.8),
            specular: Vec3::ZERO,
            shininess: 0.0,
        }
    }
}

/// The materials of the two sides of a surface. The back material is used only for back faces
/// when the light model is two-sided (`GL_LIGHT_MODEL_TWO_SIDE`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MaterialPair {
    /// Material of front faces (and of back faces when lighting is one-sided).
    pub front: Material,
    /// Material of back faces under two-sided lighting.
    pub back: Material,
}

impl MaterialPair {
    /// The same material on both sides.
    #[must_use]
    pub fn both(material: Material) -> Self {
        Self {
            front: material,
            back: material,
        }
    }
}

/// Which side of a triangle is seen: front faces wind counter-clockwise in the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Facing {
    /// Counter-clockwise on screen.
    Front,
    /// Clockwise on screen.
    Back,
}

/// Where a light is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightSource {
    /// A point light at this world position; `l = normalize(position - p)`, attenuated.
    Point(Vec3),
    /// A directional light: the unit direction **toward** the light (OpenGL's position with
    /// `w = 0`); `l` is this direction everywhere and the attenuation is 1.
    Directional(Vec3),
}

/// A spot cone, as OpenGL's `GL_SPOT_DIRECTION`, `GL_SPOT_EXPONENT`, `GL_SPOT_CUTOFF`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    /// Unit axis of the cone, pointing from the light into the scene.
    pub direction: Vec3,
    /// Falloff exponent `>= 0`: the factor inside the cone is `(-l.d)^exponent`.
    pub exponent: f32,
    /// Half-angle of the cone in degrees, `0..=90`.
    pub cutoff_deg: f32,
}

impl Spot {
    /// The spot factor for light vector `l` (toward the light): with `c = -l.d`, `0` when
    /// `c < cos(cutoff)`, else `max(0, c)^exponent` (`1` for exponent 0), as OpenGL.
    #[must_use]
    pub fn factor(&self, l: Vec3) -> f32 {
        let c = (-l).dot(self.direction);
        if c < self.cutoff_deg.to_radians().cos() {
            0.0
        } else {
            power(c.max(0.0), self.exponent)
        }
    }
}

/// A light, as OpenGL's `glLight`. [`Light::default`] is OpenGL's `GL_LIGHT0`: directional
/// toward `+z`, ambient 0, diffuse 1, specular 1, attenuation `(1, 0, 0)`, no spot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Point or directional.
    pub source: LightSource,
    /// `La`: ambient intensity, reflected by `ka` everywhere.
    pub ambient: Vec3,
    /// `Ld`: diffuse intensity.
    pub diffuse: Vec3,
    /// `Ls`: specular intensity.
    pub specular: Vec3,
    /// `(a, b, c)` in `1 / (a + b d + c d^2)`; ignored for directional lights.
    pub attenuation: Vec3,
    /// An optional spot cone (point lights only).
    pub spot: Option<Spot>,
}

impl Default for Light {
    fn default() -> Self {
        Self {
            source: LightSource::Directional(Vec3::Z),
            ambient: Vec3::ZERO,
            diffuse: Vec3::ONE,
            specular: Vec3::ONE,
            attenuation: Vec3::X,
            spot: None,
        }
    }
}

impl Light {
    /// The unit light vector `l` toward the light from `p` and the distance `d` to it
    /// (`f32::INFINITY` for a directional light). At the light's own position `l` is zero.
    #[must_use]
    pub fn vector(&self, p: Vec3) -> (Vec3, f32) {
        match self.source {
            LightSource::Point(q) => {
                let (l, d) = (q - p).normalize_and_length();
                if d > 0.0 { (l, d) } else { (Vec3::ZERO, 0.0) }
            }
            LightSource::Directional(dir) => (dir, f32::INFINITY),
        }
    }

    /// The distance attenuation `1 / (a + b d + c d^2)`; `1` for a directional light.
    #[must_use]
    pub fn attenuation_at(&self, d: f32) -> f32 {
        match self.source {
            LightSource::Point(_) => {
                let [a, b, c] = self.attenuation.to_array();
                1.0 / (a + b * d + c * d * d)
            }
            LightSource::Directional(_) => 1.0,
        }
    }
}

/// Which specular term the light model uses (the scene's `lighting.specular`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpecularModel {
    /// Blinn-Phong: `(n.h)^s`, `h = normalize(l + v)` (OpenGL's fixed function).
    #[default]
    Blinn,
    /// Phong: `(r.v)^s`, `r = 2(n.l)n - l`.
    Phong,
}

/// The light model, as OpenGL's `glLightModel` plus the choice of specular term.
/// The default is the scene format's: Blinn, no global ambient, one-sided, local viewer,
/// unattenuated ambient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightModel {
    /// Blinn (`n.h`) or Phong (`r.v`) highlights.
    pub specular: SpecularModel,
    /// `GL_LIGHT_MODEL_AMBIENT`, multiplied by each material's `ka`.
    pub global_ambient: Vec3,
    /// `GL_LIGHT_MODEL_TWO_SIDE`: back faces are lit with the back material and `-n`.
    pub two_sided: bool,
    /// `GL_LIGHT_MODEL_LOCAL_VIEWER`: `v = normalize(eye - p)`; otherwise `v` is the camera's
    /// backward axis everywhere.
    pub local_viewer: bool,
    /// OpenGL's rule: the per-light ambient is inside `att * spot` too.
    pub attenuate_ambient: bool,
}

impl Default for LightModel {
    fn default() -> Self {
        Self {
            specular: SpecularModel::Blinn,
            global_ambient: Vec3::ZERO,
            two_sided: false,
            local_viewer: true,
            attenuate_ambient: false,
        }
    }
}

/// Where the eye is: its position and the camera's unit backward axis (from the target toward
/// the eye), which is `v` for a non-local viewer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Viewer {
    /// World position of the eye.
    pub eye: Vec3,
    /// Unit vector from the target toward the eye (the camera's +Z axis).
    pub backward: Vec3,
}

impl LightModel {
    /// The view vector at `p`: `normalize(eye - p)` for a local viewer (zero at the eye itself),
    /// else the camera's backward axis.
    #[must_use]
    pub fn view_vector(&self, viewer: &Viewer, p: Vec3) -> Vec3 {
        if self.local_viewer {
            (viewer.eye - p).normalize_or_zero()
        } else {
            viewer.backward
        }
    }

    /// The material and normal a side is lit with: for a back face under two-sided lighting
    /// the back material and `-n`; otherwise the front material and `n` (OpenGL lights back
    /// faces of one-sided models exactly like front faces).
    #[must_use]
    pub fn side<'a>(
        &self,
        materials: &'a MaterialPair,
        n: Vec3,
        facing: Facing,
    ) -> (&'a Material, Vec3) {
        if self.two_sided && facing == Facing::Back {
            (&materials.back, -n)
        } else {
            (&materials.front, n)
        }
    }
}

/// `base^s` for `base >= 0` with the convention `0^0 = 1` (shininess 0 gives a specular
/// factor of 1 wherever the light reaches, as OpenGL and Mesa do).
#[inline]
#[must_use]
pub fn power(base: f32, s: f32) -> f32 {
    if s == 0.0 { 1.0 } else { base.powf(s) }
}

/// Every term of one light's contribution at a surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightTerms {
    /// Unit vector toward the light.
    pub l: Vec3,
    /// Distance to the light, `f32::INFINITY` for a directional light.
    pub distance: f32,
    /// `1 / (a + b d + c d^2)`, or 1.
    pub attenuation: f32,
    /// The spot factor, 1 without a spot.
    pub spot: f32,
    /// `n.l` (unclamped; the diffuse term uses `max(0, n.l)`).
    pub n_dot_l: f32,
    /// `r = 2(n.l)n - l`.
    pub r: Vec3,
    /// `h = normalize(l + v)` (zero when `l = -v`).
    pub h: Vec3,
    /// `max(0, n.h)` or `max(0, r.v)`, as the light model says.
    pub specular_base: f32,
    /// `f * specular_base^s`: 0 on the dark side.
    pub specular_factor: f32,
    /// `ka * La` (times `att * spot` with `attenuate_ambient`).
    pub ambient: Vec3,
    /// `att * spot * kd * max(0, n.l) * Ld`.
    pub diffuse: Vec3,
    /// `att * spot * f * ks * spec * Ls`.
    pub specular: Vec3,
}

impl LightTerms {
    /// This light's total contribution `ambient + diffuse + specular`.
    #[must_use]
    pub fn total(&self) -> Vec3 {
        self.ambient + self.diffuse + self.specular
    }
}

/// The full evaluation of the equation at one surface point.
#[derive(Clone, Debug, PartialEq)]
pub struct Shading {
    /// The normal used (already flipped for a two-sided back face).
    pub n: Vec3,
    /// The view vector used.
    pub v: Vec3,
    /// `ke`.
    pub emission: Vec3,
    /// `ka * global_ambient`.
    pub global_ambient: Vec3,
    /// One entry per light, in the scene's order.
    pub lights: Vec<LightTerms>,
    /// The unclamped sum.
    pub sum: Vec3,
    /// The sum clamped to `[0, 1]` per channel: the linear color of the pixel.
    pub color: Vec3,
}

/// The equation for one light, shared by [`shade`] and [`shade_color`].
#[inline]
fn light_terms(
    model: &LightModel,
    light: &Light,
    material: &Material,
    p: Vec3,
    n: Vec3,
    v: Vec3,
) -> LightTerms {
    let (l, distance) = light.vector(p);
    let attenuation = light.attenuation_at(distance);
    let spot = light.spot.map_or(1.0, |s| s.factor(l));
    let n_dot_l = n.dot(l);
    let r = reflect(n, l);
    let h = halfway(l, v);
    let specular_base = match model.specular {
        SpecularModel::Blinn => n.dot(h),
        SpecularModel::Phong => r.dot(v),
    }
    .max(0.0);
    let lit = n_dot_l > 0.0;
    let specular_factor = if lit {
        power(specular_base, material.shininess)
    } else {
        0.0
    };
    let gain = attenuation * spot;
    let ambient = if model.attenuate_ambient {
        material.ambient * light.ambient * gain
    } else {
        material.ambient * light.ambient
    };
    LightTerms {
        l,
        distance,
        attenuation,
        spot,
        n_dot_l,
        r,
        h,
        specular_base,
        specular_factor,
        ambient,
        diffuse: gain * n_dot_l.max(0.0) * material.diffuse * light.diffuse,
        specular: gain * specular_factor * material.specular * light.specular,
    }
}

/// Evaluates the equation at surface point `p` with unit normal `n` and unit view vector `v`,
/// returning every term (see the module doc for the formula).
///
/// `n` must already be the normal of the side being lit (use [`LightModel::side`] for
/// two-sided back faces) and `v` the view vector ([`LightModel::view_vector`]).
///
/// Edge cases: nothing here produces NaN from finite input. A zero `n` (a degenerate normal)
/// gets only emission and ambient; a point exactly at a point light gets `l = 0`, so no
/// diffuse or specular from that light; `l = -v` gives `h = 0` and no Blinn highlight.
///
/// ```
/// use glam::Vec3;
/// use specula::lighting::{shade, Light, LightModel, LightSource, Material};
///
/// // A white light straight above a surface 2 units away, attenuation 1/(1 + d^2/4) = 1/2.
/// let light = Light {
///     source: LightSource::Point(Vec3::new(0.0, 2.0, 0.0)),
///     attenuation: Vec3::new(1.0, 0.0, 0.25),
///     ..Light::default()
/// };
/// let matte = Material { ambient: Vec3::ZERO, diffuse: Vec3::splat(0.8), ..Material::default() };
/// let s = shade(&LightModel::default(), &[light], &matte, Vec3::ZERO, Vec3::Y, Vec3::Y);
/// assert!((s.lights[0].attenuation - 0.5).abs() < 1e-6);
/// assert!((s.color - Vec3::splat(0.4)).length() < 1e-6); // 0.8 * 1 * 0.5
/// ```
#[must_use]
pub fn shade(
    model: &LightModel,
    lights: &[Light],
    material: &Material,
    p: Vec3,
    n: Vec3,
    v: Vec3,
) -> Shading {
    let emission = material.emission;
    let global_ambient = material.ambient * model.global_ambient;
    let terms: Vec<LightTerms> = lights
        .iter()
        .map(|light| light_terms(model, light, material, p, n, v))
        .collect();
    let sum = terms
        .iter()
        .fold(emission + global_ambient, |acc, t| acc + t.total());
    Shading {
        n,
        v,
        emission,
        global_ambient,
        lights: terms,
        sum,
        color: sum.clamp(Vec3::ZERO, Vec3::ONE),
    }
}

/// The clamped color of [`shade`] without recording the terms (no allocation): the scalar
/// reference kernel calls this per pixel. It evaluates the same per-light function as
/// [`shade`], so the two cannot disagree.
#[must_use]
pub fn shade_color(
    model: &LightModel,
    lights: &[Light],
    material: &Material,
    p: Vec3,
    n: Vec3,
    v: Vec3,
) -> Vec3 {
    let base = material.emission + material.ambient * model.global_ambient;
    lights
        .iter()
        .fold(base, |acc, light| {
            acc + light_terms(model, light, material, p, n, v).total()
        })
        .clamp(Vec3::ZERO, Vec3::ONE)
}

/// Everything needed to light a point of a scene: the light model, the lights and the viewer.
#[derive(Clone, Debug, PartialEq)]
pub struct Lighting {
    /// The light model.
    pub model: LightModel,
    /// The lights, summed in order.
    pub lights: Vec<Light>,
    /// The eye.
    pub viewer: Viewer,
}

impl Lighting {
    /// Shades the surface point `p` with interpolated unit normal `n` seen from `facing`:
    /// picks the side's material and normal ([`LightModel::side`]), computes `v`
    /// ([`LightModel::view_vector`]) and evaluates [`shade`].
    #[must_use]
    pub fn shade_point(
        &self,
        materials: &MaterialPair,
        p: Vec3,
        n: Vec3,
        facing: Facing,
    ) -> Shading {
        let (material, n) = self.model.side(materials, n, facing);
        let v = self.model.view_vector(&self.viewer, p);
        shade(&self.model, &self.lights, material, p, n, v)
    }

    /// The clamped color of [`Lighting::shade_point`], without the terms.
    #[must_use]
    pub fn color_at(&self, materials: &MaterialPair, p: Vec3, n: Vec3, facing: Facing) -> Vec3 {
        let (material, n) = self.model.side(materials, n, facing);
        let v = self.model.view_vector(&self.viewer, p);
        shade_color(&self.model, &self.lights, material, p, n, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS: f32 = 1e-6;

    fn black() -> Material {
        Material {
            emission: Vec3::ZERO,
            ambient: Vec3::ZERO,
            diffuse: Vec3::ZERO,
            specular: Vec3::ZERO,
            shininess: 0.0,
        }
    }

    fn directional(dir: Vec3) -> Light {
        Light {
            source: LightSource::Directional(dir.normalize()),
            ..Light::default()
        }
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).abs().max_element() <= EPS
    }

    fn at_origin(model: &LightModel, lights: &[Light], m: &Material, n: Vec3, v: Vec3) -> Shading {
        shade(model, lights, m, Vec3::ZERO, n, v)
    }

    #[test]
    fn emission_only() {
        let m = Material {
            emission: Vec3::new(0.0, 0.8, 0.0),
            ..black()
        };
        let s = at_origin(&LightModel::default(), &[], &m, Vec3::Y, Vec3::Y);
        assert!(close(s.color, Vec3::new(0.0, 0.8, 0.0)));
        assert!(s.lights.is_empty());
    }

    #[test]
    fn ambient_only_global_plus_per_light() {
        let m = Material {
            ambient: Vec3::new(0.5, 0.25, 1.0),
            ..black()
        };
        let model = LightModel {
            global_ambient: Vec3::splat(0.2),
            ..LightModel::default()
        };
        let light = Light {
            ambient: Vec3::new(0.4, 0.4, 0.0),
            ..directional(-Vec3::Y) // behind: no diffuse, but ambient still counts
        };
        let s = at_origin(&model, &[light], &m, Vec3::Y, Vec3::Y);
        // 0.5*0.2 + 0.5*0.4, 0.25*0.2 + 0.25*0.4, 1*0.2 + 0
        assert!(close(s.color, Vec3::new(0.3, 0.15, 0.2)), "{:?}", s.color);
        assert!(close(s.global_ambient, Vec3::new(0.1, 0.05, 0.2)));
    }

    #[test]
    fn diffuse_at_0_60_and_past_90_degrees() {
        let m = Material {
            diffuse: Vec3::splat(0.8),
            ..black()
        };
        let model = LightModel::default();
        let at = |deg: f32| {
            let a = deg.to_radians();
            let l = Vec3::new(a.sin(), a.cos(), 0.0);
            at_origin(&model, &[directional(l)], &m, Vec3::Y, Vec3::Y)
                .color
                .x
        };
        assert!((at(0.0) - 0.8).abs() < EPS);
        assert!((at(60.0) - 0.4).abs() < EPS); // cos 60 = 1/2
        assert_eq!(at(90.0 + 1e-3), 0.0);
        assert_eq!(at(135.0), 0.0);
    }

    #[test]
    fn blinn_specular_by_the_halfway_vector() {
        // l at 60 degrees, v at 0: h at 30 degrees, n.h = cos 30, s = 2 -> 3/4.
        let m = Material {
            specular: Vec3::ONE,
            shininess: 2.0,
            ..black()
        };
        let a = 60f32.to_radians();
        let l = Vec3::new(a.sin(), a.cos(), 0.0);
        let s = at_origin(
            &LightModel::default(),
            &[directional(l)],
            &m,
            Vec3::Y,
            Vec3::Y,
        );
        assert!((s.lights[0].specular_factor - 0.75).abs() < EPS);
        assert!(close(s.color, Vec3::splat(0.75)));
    }

    #[test]
    fn phong_specular_by_the_reflection_vector() {
        // l at 30 degrees one side, v at 30 degrees the other: r = v, r.v = 1.
        let m = Material {
            specular: Vec3::splat(0.5),
            shininess: 50.0,
            ..black()
        };
        let model = LightModel {
            specular: SpecularModel::Phong,
            ..LightModel::default()
        };
        let a = 30f32.to_radians();
        let l = Vec3::new(a.sin(), a.cos(), 0.0);
        let v = Vec3::new(-a.sin(), a.cos(), 0.0);
        let s = at_origin(&model, &[directional(l)], &m, Vec3::Y, v);
        assert!(close(s.lights[0].r, v));
        assert!(close(s.color, Vec3::splat(0.5)));
        // v straight up: r.v = cos 60 = 1/2, (1/2)^2 with s = 2.
        let m2 = Material {
            shininess: 2.0,
            ..m
        };
        let s2 = at_origin(&model, &[directional(l)], &m2, Vec3::Y, Vec3::Y);
        // r is at -30 degrees, v at 0: r.v = cos 30, squared = 3/4.
        assert!((s2.lights[0].specular_factor - 0.75).abs() < EPS);
        assert!(close(s2.color, Vec3::splat(0.375)));
    }

    #[test]
    fn attenuation_with_linear_and_quadratic_terms() {
        let m = Material {
            diffuse: Vec3::ONE,
            ..black()
        };
        let light = Light {
            source: LightSource::Point(Vec3::new(0.0, 4.0, 0.0)),
            attenuation: Vec3::new(1.0, 0.5, 0.25),
            ..Light::default()
        };
        // d = 4: 1 / (1 + 2 + 4) = 1/7.
        let s = at_origin(&LightModel::default(), &[light], &m, Vec3::Y, Vec3::Y);
        assert!((s.lights[0].distance - 4.0).abs() < EPS);
        assert!((s.lights[0].attenuation - 1.0 / 7.0).abs() < EPS);
        assert!(close(s.color, Vec3::splat(1.0 / 7.0)));
    }

    #[test]
    fn attenuate_ambient_moves_ambient_inside_the_attenuation() {
        let m = Material {
            ambient: Vec3::ONE,
            ..black()
        };
        let light = Light {
            source: LightSource::Point(Vec3::new(0.0, 1.0, 0.0)),
            ambient: Vec3::splat(0.6),
            attenuation: Vec3::new(2.0, 0.0, 0.0),
            ..Light::default()
        };
        let plain = at_origin(&LightModel::default(), &[light], &m, Vec3::Y, Vec3::Y);
        assert!(close(plain.lights[0].ambient, Vec3::splat(0.6)));
        let gl = LightModel {
            attenuate_ambient: true,
            ..LightModel::default()
        };
        let att = at_origin(&gl, &[light], &m, Vec3::Y, Vec3::Y);
        assert!(close(att.lights[0].ambient, Vec3::splat(0.3)));
    }

    #[test]
    fn several_lights_are_summed_and_clamped() {
        let m = Material {
            diffuse: Vec3::new(1.0, 0.5, 0.25),
            ..black()
        };
        let red = Light {
            diffuse: Vec3::new(0.7, 0.0, 0.0),
            ..directional(Vec3::Y)
        };
        let white = Light {
            diffuse: Vec3::splat(0.6),
            ..directional(Vec3::Y)
        };
        let s = at_origin(&LightModel::default(), &[red, white], &m, Vec3::Y, Vec3::Y);
        assert!(close(s.sum, Vec3::new(1.3, 0.3, 0.15)));
        assert!(close(s.color, Vec3::new(1.0, 0.3, 0.15)));
        assert_eq!(s.lights.len(), 2);
    }

    #[test]
    fn no_specular_on_the_dark_side() {
        // The light is below the surface but v is placed so that n.h and r.v would be > 0.
        let m = Material {
            specular: Vec3::ONE,
            shininess: 1.0,
            ..black()
        };
        let l = Vec3::new(1.0, -0.1, 0.0).normalize();
        for (specular, v) in [
            (SpecularModel::Blinn, Vec3::new(1.0, 0.5, 0.0).normalize()),
            (SpecularModel::Phong, Vec3::new(-1.0, 0.05, 0.0).normalize()),
        ] {
            let model = LightModel {
                specular,
                ..LightModel::default()
            };
            let s = at_origin(&model, &[directional(l)], &m, Vec3::Y, v);
            assert!(s.lights[0].specular_base > 0.0, "{specular:?}");
            assert_eq!(s.lights[0].specular, Vec3::ZERO, "{specular:?}");
            // shininess 0 does not turn the dark side on either
            let m0 = Material {
                shininess: 0.0,
                ..m
            };
            assert_eq!(
                at_origin(&model, &[directional(l)], &m0, Vec3::Y, v).color,
                Vec3::ZERO
            );
        }
    }

    #[test]
    fn shininess_zero_gives_full_specular_where_lit() {
        let m = Material {
            specular: Vec3::splat(0.3),
            ..black()
        };
        let s = at_origin(
            &LightModel::default(),
            &[directional(Vec3::X + Vec3::Y)],
            &m,
            Vec3::Y,
            -Vec3::X,
        );
        assert!(close(s.color, Vec3::splat(0.3)));
    }

    #[test]
    fn back_face_two_sided_on_and_off() {
        let front = Material {
            diffuse: Vec3::new(1.0, 0.0, 0.0),
            ..black()
        };
        let back = Material {
            diffuse: Vec3::new(0.0, 0.0, 1.0),
            ..black()
        };
        let pair = MaterialPair { front, back };
        // The surface's normal is +Y, the light and eye are below it: we see the back.
        let viewer = Viewer {
            eye: Vec3::new(0.0, -5.0, 0.0),
            backward: -Vec3::Y,
        };
        let mut lighting = Lighting {
            model: LightModel::default(),
            lights: vec![directional(-Vec3::Y)],
            viewer,
        };
        let one_sided = lighting.shade_point(&pair, Vec3::ZERO, Vec3::Y, Facing::Back);
        assert_eq!(
            one_sided.color,
            Vec3::ZERO,
            "front material, n away from the light"
        );
        lighting.model.two_sided = true;
        let two = lighting.shade_point(&pair, Vec3::ZERO, Vec3::Y, Facing::Back);
        assert!(close(two.n, -Vec3::Y));
        assert!(close(two.color, Vec3::new(0.0, 0.0, 1.0)));
        // Front faces are unaffected by two-sidedness.
        let f = lighting.shade_point(&pair, Vec3::ZERO, -Vec3::Y, Facing::Front);
        assert!(close(f.color, Vec3::new(1.0, 0.0, 0.0)));
    }

    #[test]
    fn spot_inside_and_outside_the_cone() {
        let m = Material {
            diffuse: Vec3::ONE,
            ..black()
        };
        let light = Light {
            source: LightSource::Point(Vec3::new(0.0, 1.0, 0.0)),
            spot: Some(Spot {
                direction: -Vec3::Y,
                exponent: 2.0,
                cutoff_deg: 30.0,
            }),
            ..Light::default()
        };
        let model = LightModel::default();
        let on_axis = shade(&model, &[light], &m, Vec3::ZERO, Vec3::Y, Vec3::Y);
        assert!((on_axis.lights[0].spot - 1.0).abs() < EPS);
        // 20 degrees off axis: cos^2(20).
        let p = Vec3::new(20f32.to_radians().tan(), 0.0, 0.0);
        let s = shade(&model, &[light], &m, p, Vec3::Y, Vec3::Y);
        let c = 20f32.to_radians().cos();
        assert!((s.lights[0].spot - c * c).abs() < 1e-5);
        // 40 degrees: outside the 30 degree cone.
        let p = Vec3::new(40f32.to_radians().tan(), 0.0, 0.0);
        assert_eq!(
            shade(&model, &[light], &m, p, Vec3::Y, Vec3::Y).color,
            Vec3::ZERO
        );
    }

    #[test]
    fn local_and_infinite_viewer() {
        let viewer = Viewer {
            eye: Vec3::new(3.0, 4.0, 0.0),
            backward: Vec3::Z,
        };
        let local = LightModel::default();
        assert!(close(
            local.view_vector(&viewer, Vec3::ZERO),
            Vec3::new(0.6, 0.8, 0.0)
        ));
        assert_eq!(local.view_vector(&viewer, viewer.eye), Vec3::ZERO);
        let infinite = LightModel {
            local_viewer: false,
            ..local
        };
        assert_eq!(infinite.view_vector(&viewer, Vec3::ZERO), Vec3::Z);
    }

    #[test]
    fn degenerate_inputs_do_not_make_nan() {
        let m = Material {
            emission: Vec3::splat(0.1),
            diffuse: Vec3::ONE,
            specular: Vec3::ONE,
            shininess: 10.0,
            ..black()
        };
        let at_light = Light {
            source: LightSource::Point(Vec3::ZERO),
            ..Light::default()
        };
        for (n, v) in [
            (Vec3::ZERO, Vec3::Y),
            (Vec3::Y, Vec3::ZERO),
            (Vec3::Y, -Vec3::Z),
        ] {
            let s = at_origin(
                &LightModel::default(),
                &[at_light, directional(Vec3::Z)],
                &m,
                n,
                v,
            );
            assert!(s.color.is_finite(), "{n:?} {v:?}: {:?}", s.color);
        }
        let zero = at_origin(&LightModel::default(), &[at_light], &m, Vec3::ZERO, Vec3::Y);
        assert!(close(zero.color, Vec3::splat(0.1)));
    }

    #[test]
    fn shade_color_equals_shade() {
        let m = Material {
            emission: Vec3::splat(0.05),
            ambient: Vec3::splat(0.2),
            diffuse: Vec3::new(0.8, 0.3, 0.1),
            specular: Vec3::splat(0.9),
            shininess: 30.0,
        };
        let lights = [
            directional(Vec3::new(1.0, 2.0, 3.0)),
            Light {
                source: LightSource::Point(Vec3::new(-1.0, 2.0, 1.0)),
                attenuation: Vec3::new(1.0, 0.1, 0.01),
                ambient: Vec3::splat(0.1),
                ..Light::default()
            },
        ];
        let model = LightModel::default();
        let n = Vec3::new(0.1, 1.0, 0.2).normalize();
        let v = Vec3::new(0.0, 1.0, 1.0).normalize();
        let p = Vec3::new(0.3, 0.0, 0.1);
        assert_eq!(
            shade(&model, &lights, &m, p, n, v).color,
            shade_color(&model, &lights, &m, p, n, v)
        );
    }
}
