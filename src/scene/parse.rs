//! The scene file's parser: TOML text to a validated [`Scene`], with meshes loaded.
//!
//! Contract: every key means exactly what `docs/scene.md` says; unknown keys and sections are
//! errors; every number is finite and in its range. Every error names the file, the line and
//! column, the key (as a path such as `lights[1].attenuation`) and what was expected. Nothing
//! here panics on any input.
//!
//! Loading happens once, before any frame: meshes are read or generated here (identical mesh
//! specifications share one [`Mesh`]), so that a frame's time does not include them.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::Vec3;
use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use toml::Spanned;

use super::animation::{Animation, RawAnimation};
use super::camera::{Camera, CameraError};
use super::file::{MAX_SCENE_BYTES, read_regular};
use super::formula::{self, Surface};
use super::mesh::generators::Generator;
use super::mesh::obj::load_obj;
use super::mesh::{Mesh, NormalsMode};
use super::types::{
    Cull, DEFAULT_SCENE, ImageSettings, MAX_IMAGE_SIZE, MAX_SCENE_TRIANGLES, Object, Overlay,
    OverlayAt, SAMPLE_COUNTS, Scene, SceneError, ShadingMode, Transform,
};
use crate::model::lighting::{
    Light, LightModel, LightSource, Material, MaterialPair, SpecularModel, Spot,
};
use crate::model::vectors::VectorKind;

impl Scene {
    /// Reads and validates the scene file at `path`, loading its meshes. An animated scene
    /// gives its frame 0 ([`Animation::load`] gives every frame).
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        load_animation(path).map(Animation::into_first_frame)
    }

    /// The embedded default scene (generated meshes only).
    ///
    /// # Panics
    /// Never in a released build: the embedded text is checked by the test suite.
    #[must_use]
    pub fn default_scene() -> Self {
        Self::parse(DEFAULT_SCENE, "(default scene)", Path::new("."))
            .expect("the embedded default scene is valid")
    }

    /// Parses scene text; `name` is used in messages, `base` resolves mesh paths. An
    /// animated scene gives its frame 0.
    pub fn parse(text: &str, name: &str, base: &Path) -> Result<Self, SceneError> {
        parse_animation(text, name, base).map(Animation::into_first_frame)
    }
}

impl Animation {
    /// Reads and validates the scene file at `path`, loading its meshes, with its
    /// `[animation]` (one frame without).
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        load_animation(path)
    }

    /// Parses scene text with its `[animation]`; `name` is used in messages, `base` resolves
    /// mesh paths.
    pub fn parse(text: &str, name: &str, base: &Path) -> Result<Self, SceneError> {
        parse_animation(text, name, base)
    }
}

fn load_animation(path: &Path) -> Result<Animation, SceneError> {
    let display = path.display().to_string();
    if path.is_dir() {
        return Err(SceneError::IsDirectory { path: display });
    }
    let bytes = read_regular(path, MAX_SCENE_BYTES).map_err(|source| SceneError::Io {
        path: display.clone(),
        source,
    })?;
    let text = text_of(&bytes).map_err(|line| SceneError::NotText {
        path: display.clone(),
        line,
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    parse_animation(text, &display, base)
}

/// The scene is built first, then its animation is checked against it.
fn parse_animation(text: &str, name: &str, base: &Path) -> Result<Animation, SceneError> {
    let src = Source { name, text };
    let deserializer = toml::Deserializer::parse(text).map_err(|e| src.toml_error(&e, ""))?;
    let mut raw: RawScene = serde_path_to_error::deserialize(deserializer).map_err(|e| {
        // Spanned<T> fields show up as a private segment of the path; users never see it.
        let key = e
            .path()
            .to_string()
            .replace(".$__serde_spanned_private_value", "");
        src.toml_error(e.inner(), if key == "." { "" } else { &key })
    })?;
    let animation = raw.animation.take();
    let up = raw.camera.up.as_ref().map_or(Vec3::Y, |u| u.get_ref().0);
    let materials: Vec<String> = raw.materials.keys().cloned().collect();
    let scene = raw.build(&src, base)?;
    match animation {
        None => Ok(Animation::still(scene, up)),
        Some(a) => {
            let at = a.span();
            let invalid =
                |span: &Range<usize>, key: &str, message: String| src.invalid(span, key, message);
            a.into_inner().build(&invalid, &at, scene, up, &materials)
        }
    }
}

/// Returns the text, or the 1-based line of the first byte that makes it not text (invalid
/// UTF-8 or a NUL byte).
pub(crate) fn text_of(bytes: &[u8]) -> Result<&str, usize> {
    let line_at = |offset: usize| 1 + bytes[..offset].iter().filter(|&&b| b == b'\n').count();
    let text = std::str::from_utf8(bytes).map_err(|e| line_at(e.valid_up_to()))?;
    match bytes.iter().position(|&b| b == 0) {
        Some(nul) => Err(line_at(nul)),
        None => Ok(text),
    }
}

/// The text being parsed, for turning byte spans into lines and columns.
struct Source<'a> {
    name: &'a str,
    text: &'a str,
}

impl Source<'_> {
    fn line_column(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = self.text.get(..offset).unwrap_or(self.text);
        let line = 1 + before.matches('\n').count();
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = 1 + before[line_start..].chars().count();
        (line, column)
    }

    fn invalid(&self, span: &Range<usize>, key: &str, message: impl Into<String>) -> SceneError {
        let (line, column) = self.line_column(span.start);
        SceneError::Invalid {
            path: self.name.to_string(),
            line,
            column,
            key: key.to_string(),
            message: message.into(),
        }
    }

    fn toml_error(&self, e: &toml::de::Error, key: &str) -> SceneError {
        let span = e.span().unwrap_or(0..0);
        // toml's messages can span lines; the error is one paragraph.
        let message = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
        self.invalid(&span, key, message)
    }
}

// ---------------------------------------------------------------------------------------
// Validated value types: each rejects bad values while deserializing, so that the TOML
// deserializer reports the error at the value's position.

/// A finite number (TOML float or integer).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Num(f32);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Num;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Num, E> {
                finite_f32(v).map(Num).map_err(E::custom)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Num, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Num, E> {
                self.visit_f64(v as f64)
            }
        }
        d.deserialize_any(V)
    }
}

/// A number as a person writes it: plain for ordinary magnitudes, in exponent form otherwise.
fn show(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn finite_f32(v: f64) -> Result<f32, String> {
    let f = v as f32;
    if f.is_finite() {
        Ok(f)
    } else if v.is_finite() {
        Err(format!(
            "{} is too large: expected a finite number of single precision (below 3.4e38)",
            show(v)
        ))
    } else {
        Err(format!("expected a finite number, found {v}"))
    }
}

/// `[x, y, z]` of finite numbers; with `ALPHA`, a 4th component is accepted and ignored.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Triple<const ALPHA: bool>(Vec3);
type V3 = Triple<false>;
type Color = Triple<true>;

impl<'de, const ALPHA: bool> Deserialize<'de> for Triple<ALPHA> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<const A: bool>;
        impl<'de, const A: bool> Visitor<'de> for V<A> {
            type Value = Triple<A>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                if A {
                    f.write_str("a color [r, g, b] or [r, g, b, a] of finite numbers")
                } else {
                    f.write_str("a vector [x, y, z] of finite numbers")
                }
            }
            fn visit_seq<S: SeqAccess<'de>>(self, mut seq: S) -> Result<Self::Value, S::Error> {
                let mut items = Vec::with_capacity(4);
                while let Some(Num(x)) = seq.next_element()? {
                    items.push(x);
                }
                match items.as_slice() {
                    [x, y, z] => Ok(Triple(Vec3::new(*x, *y, *z))),
                    [x, y, z, _alpha] if A => Ok(Triple(Vec3::new(*x, *y, *z))),
                    _ => Err(de::Error::invalid_length(items.len(), &self)),
                }
            }
        }
        d.deserialize_seq(V::<ALPHA>)
    }
}

/// Reads any TOML integer as an i64 (a u64 past `i64::MAX` saturates, which every range check
/// then rejects), saying `expecting` on any other value.
struct IntVisitor(fn(&mut fmt::Formatter) -> fmt::Result);

impl Visitor<'_> for IntVisitor {
    type Value = i64;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        (self.0)(f)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<i64, E> {
        Ok(v)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<i64, E> {
        Ok(i64::try_from(v).unwrap_or(i64::MAX))
    }
}

/// An integer (a pixel coordinate, a light index); the range is checked where it is used.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Int(i64);

impl<'de> Deserialize<'de> for Int {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(IntVisitor(|f| write!(f, "an integer")))
            .map(Int)
    }
}

/// An image side: an integer in `1..=16384`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Side(u32);

impl<'de> Deserialize<'de> for Side {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = d.deserialize_any(IntVisitor(|f| {
            write!(f, "an integer number of pixels in 1..={MAX_IMAGE_SIZE}")
        }))?;
        u32::try_from(v)
            .ok()
            .filter(|v| (1..=MAX_IMAGE_SIZE).contains(v))
            .map(Side)
            .ok_or_else(|| {
                de::Error::custom(format!(
                    "{v} is out of range: expected an integer in 1..={MAX_IMAGE_SIZE}"
                ))
            })
    }
}

/// A sample count: one of [`SAMPLE_COUNTS`].
#[derive(Clone, Copy, Debug, PartialEq)]
struct Samples(u32);

impl<'de> Deserialize<'de> for Samples {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = d.deserialize_any(IntVisitor(|f| {
            write!(f, "a sample count per pixel: 1, 4, 8 or 16")
        }))?;
        u32::try_from(v)
            .ok()
            .filter(|v| SAMPLE_COUNTS.contains(v))
            .map(Samples)
            .ok_or_else(|| {
                de::Error::custom(format!(
                    "{v} samples per pixel: expected 1, 4, 8 or 16 (the standard patterns)"
                ))
            })
    }
}

/// `scale = 2.0` or `scale = [sx, sy, sz]`, every component non-zero.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Scale(Vec3);

impl<'de> Deserialize<'de> for Scale {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged, expecting = "a number or [sx, sy, sz] of finite numbers")]
        enum Either {
            Uniform(Num),
            Axes(V3),
        }
        let s = match Either::deserialize(d)? {
            Either::Uniform(Num(s)) => Vec3::splat(s),
            Either::Axes(Triple(v)) => v,
        };
        if s.cmpeq(Vec3::ZERO).any() {
            return Err(de::Error::custom(
                "a scale component is 0, which flattens the object and has no normal matrix; expected non-zero scale",
            ));
        }
        Ok(Scale(s))
    }
}

/// `mesh = "file.obj"` or `mesh = { sphere = { ... } }`.
#[derive(Clone, Debug, PartialEq)]
enum MeshSpec {
    File(String),
    Generated(Generator),
    Formula(Box<Surface>),
}

impl<'de> Deserialize<'de> for MeshSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = MeshSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(
                    "a Wavefront OBJ path or a generator table such as { sphere = { radius = 1.0 } } \
                     (generators: sphere, torus, plane, cube, cylinder, parametric, implicit, \
                     klein_bottle, mobius, torus_knot, superellipsoid, heart, gyroid)",
                )
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<MeshSpec, E> {
                Ok(MeshSpec::File(s.to_string()))
            }
            fn visit_map<M: MapAccess<'de>>(self, mut map: M) -> Result<MeshSpec, M::Error> {
                const BUILT_IN: [&str; 5] = ["sphere", "torus", "plane", "cube", "cylinder"];
                /// Every generator, for the unknown-key message: the built-in ones, then the
                /// formula surfaces.
                const GENERATORS: [&str; BUILT_IN.len() + formula::KEYS.len()] = {
                    let mut all = [""; BUILT_IN.len() + formula::KEYS.len()];
                    let mut i = 0;
                    while i < all.len() {
                        all[i] = if i < BUILT_IN.len() {
                            BUILT_IN[i]
                        } else {
                            formula::KEYS[i - BUILT_IN.len()]
                        };
                        i += 1;
                    }
                    all
                };
                let Some(key) = map.next_key::<String>()? else {
                    return Err(de::Error::custom(
                        "an empty mesh table: expected one generator, such as { sphere = { radius = 1.0 } }",
                    ));
                };
                let generator = match key.as_str() {
                    "sphere" => Generator::Sphere(map.next_value()?),
                    "torus" => Generator::Torus(map.next_value()?),
                    "plane" => Generator::Plane(map.next_value()?),
                    "cube" => Generator::Cube(map.next_value()?),
                    "cylinder" => Generator::Cylinder(map.next_value()?),
                    other => match Surface::from_map(other, &mut map)? {
                        Some(surface) => {
                            return finish(map, &key, MeshSpec::Formula(Box::new(surface)));
                        }
                        None => return Err(de::Error::unknown_variant(other, &GENERATORS)),
                    },
                };
                finish(map, &key, MeshSpec::Generated(generator))
            }
        }
        /// The mesh table after its one key: nothing may follow.
        fn finish<'de, M: MapAccess<'de>>(
            mut map: M,
            key: &str,
            spec: MeshSpec,
        ) -> Result<MeshSpec, M::Error> {
            if let Some(extra) = map.next_key::<String>()? {
                return Err(de::Error::custom(format!(
                    "a mesh table holds exactly one generator, but `{key}` is followed by `{extra}`"
                )));
            }
            Ok(spec)
        }
        d.deserialize_any(V)
    }
}

// ---------------------------------------------------------------------------------------
// The file's shape, as serde sees it.

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, expecting = "a scene table")]
struct RawScene {
    #[serde(default)]
    image: RawImage,
    #[serde(default)]
    camera: RawCamera,
    #[serde(default)]
    lighting: RawLighting,
    #[serde(default)]
    lights: Vec<Spanned<RawLight>>,
    #[serde(default)]
    materials: BTreeMap<String, RawMaterial>,
    #[serde(default)]
    objects: Vec<RawObject>,
    #[serde(default)]
    overlays: Vec<Spanned<RawOverlay>>,
    animation: Option<Spanned<RawAnimation>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [[overlays]] table")]
struct RawOverlay {
    pixel: Option<Spanned<[Int; 2]>>,
    point: Option<V3>,
    light: Option<Spanned<Int>>,
    vectors: Option<Vec<Spanned<String>>>,
    eta: Option<Spanned<[Num; 2]>>,
    length: Option<Spanned<Num>>,
    angles: Option<bool>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, expecting = "an [image] table")]
struct RawImage {
    width: Option<Side>,
    height: Option<Side>,
    background: Option<Color>,
    srgb: Option<bool>,
    samples: Option<Samples>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, expecting = "a [camera] table")]
struct RawCamera {
    eye: Option<Spanned<V3>>,
    target: Option<Spanned<V3>>,
    up: Option<Spanned<V3>>,
    fov_y: Option<Spanned<Num>>,
    near: Option<Spanned<Num>>,
    far: Option<Spanned<Num>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, expecting = "a [lighting] table")]
struct RawLighting {
    specular: Option<SpecularModel>,
    shading: Option<ShadingMode>,
    two_sided: Option<bool>,
    local_viewer: Option<bool>,
    global_ambient: Option<Color>,
    attenuate_ambient: Option<bool>,
    cull: Option<Cull>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [[lights]] table")]
struct RawLight {
    position: Option<V3>,
    direction: Option<Spanned<V3>>,
    ambient: Option<Color>,
    diffuse: Option<Color>,
    specular: Option<Color>,
    attenuation: Option<Spanned<V3>>,
    spot_direction: Option<Spanned<V3>>,
    spot_exponent: Option<Spanned<Num>>,
    spot_cutoff: Option<Spanned<Num>>,
}

#[derive(Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a material table of emission, ambient, diffuse, specular and shininess"
)]
struct RawMaterial {
    emission: Option<Color>,
    ambient: Option<Color>,
    diffuse: Option<Color>,
    specular: Option<Color>,
    shininess: Option<Spanned<Num>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [[objects]] table")]
struct RawObject {
    mesh: Spanned<MeshSpec>,
    material: Option<Spanned<String>>,
    back_material: Option<Spanned<String>>,
    normals: Option<NormalsMode>,
    translate: Option<V3>,
    rotate: Option<V3>,
    scale: Option<Scale>,
}

const DEFAULT_MATERIAL_NAME: &str = "(default)";

impl RawScene {
    fn build(self, src: &Source, base: &Path) -> Result<Scene, SceneError> {
        let image = ImageSettings {
            width: self.image.width.map_or(800, |s| s.0),
            height: self.image.height.map_or(600, |s| s.0),
            background: self.image.background.map_or(Vec3::ZERO, |c| c.0),
            srgb: self.image.srgb.unwrap_or(false),
            samples: self.image.samples.map_or(1, |s| s.0),
        };
        let camera = self.camera.build(src)?;
        let l = &self.lighting;
        let model = LightModel {
            specular: l.specular.unwrap_or_default(),
            global_ambient: l.global_ambient.map_or(Vec3::ZERO, |c| c.0),
            two_sided: l.two_sided.unwrap_or(false),
            local_viewer: l.local_viewer.unwrap_or(true),
            attenuate_ambient: l.attenuate_ambient.unwrap_or(false),
        };
        let lights = self
            .lights
            .into_iter()
            .enumerate()
            .map(|(i, light)| build_light(src, i, light))
            .collect::<Result<Vec<_>, _>>()?;
        let mut materials = BTreeMap::new();
        for (name, m) in self.materials {
            let material = m.build(src, &name)?;
            materials.insert(name, material);
        }
        let mut cache: Vec<((MeshKey, NormalsMode), Arc<Mesh>)> = Vec::new();
        let mut objects = Vec::with_capacity(self.objects.len());
        let mut total_triangles = 0u64;
        for (i, o) in self.objects.into_iter().enumerate() {
            let object = o.build(src, base, i, &materials, &mut cache)?;
            total_triangles += object.mesh.triangle_count() as u64;
            if total_triangles > MAX_SCENE_TRIANGLES {
                return Err(src.invalid(
                    &(0..0),
                    &format!("objects[{i}]"),
                    format!(
                        "the scene has more than {MAX_SCENE_TRIANGLES} triangles in all; \
                         expected at most that many"
                    ),
                ));
            }
            objects.push(object);
        }
        let overlays = self
            .overlays
            .into_iter()
            .enumerate()
            .map(|(i, o)| build_overlay(src, i, o, &image, lights.len()))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Scene {
            overlays,
            name: src.name.to_string(),
            image,
            camera,
            model,
            shading: l.shading.unwrap_or_default(),
            cull: l.cull.unwrap_or_default(),
            lights,
            objects,
            skip_hidden_faces: true,
        })
    }
}

impl RawCamera {
    fn build(&self, src: &Source) -> Result<Camera, SceneError> {
        let vec = |v: &Option<Spanned<V3>>, d: Vec3| v.as_ref().map_or(d, |s| s.get_ref().0);
        let num = |v: &Option<Spanned<Num>>, d: f32| v.as_ref().map_or(d, |s| s.get_ref().0);
        let span = |v: Option<Range<usize>>| v.unwrap_or(0..0);
        let camera = Camera::new(
            vec(&self.eye, Vec3::new(0.0, 0.0, 5.0)),
            vec(&self.target, Vec3::ZERO),
            vec(&self.up, Vec3::Y),
            num(&self.fov_y, 45.0),
            num(&self.near, 0.1),
            num(&self.far, 100.0),
        );
        camera.map_err(|e| {
            let (key, at) = match e {
                CameraError::EyeIsTarget => {
                    ("camera.target", self.target.as_ref().map(Spanned::span))
                }
                CameraError::UpParallel => ("camera.up", self.up.as_ref().map(Spanned::span)),
                CameraError::FieldOfView => {
                    ("camera.fov_y", self.fov_y.as_ref().map(Spanned::span))
                }
                CameraError::Near => ("camera.near", self.near.as_ref().map(Spanned::span)),
                CameraError::Far => ("camera.far", self.far.as_ref().map(Spanned::span)),
                CameraError::NotFinite => ("camera", None),
            };
            let at = at
                .or_else(|| self.eye.as_ref().map(Spanned::span))
                .or_else(|| self.near.as_ref().map(Spanned::span));
            src.invalid(&span(at), key, e.to_string())
        })
    }
}

fn build_light(src: &Source, i: usize, spanned: Spanned<RawLight>) -> Result<Light, SceneError> {
    let at = spanned.span();
    let raw = spanned.into_inner();
    let key = |k: &str| format!("lights[{i}].{k}");
    let source = match (raw.position, &raw.direction) {
        (Some(_), Some(d)) => {
            return Err(src.invalid(
                &d.span(),
                &key("direction"),
                "a light has either a position (point light) or a direction (directional light), not both",
            ));
        }
        (Some(p), None) => LightSource::Point(p.0),
        (None, Some(d)) => {
            let dir = d.get_ref().0.try_normalize().ok_or_else(|| {
                src.invalid(
                    &d.span(),
                    &key("direction"),
                    "the direction toward the light is zero; expected a non-zero vector",
                )
            })?;
            LightSource::Directional(dir)
        }
        (None, None) => Light::default().source,
    };
    let mut light = Light {
        source,
        ambient: raw.ambient.map_or(Vec3::ZERO, |c| c.0),
        diffuse: raw.diffuse.map_or(Vec3::ONE, |c| c.0),
        specular: raw.specular.map_or(Vec3::ONE, |c| c.0),
        ..Light::default()
    };
    if let Some(att) = &raw.attenuation {
        let a = att.get_ref().0;
        if a.cmplt(Vec3::ZERO).any() || a.x <= 0.0 {
            return Err(src.invalid(
                &att.span(),
                &key("attenuation"),
                format!(
                    "[{}, {}, {}] makes 1/(a + b d + c d^2) infinite or negative at some distance; \
                     expected a > 0, b >= 0, c >= 0",
                    a.x, a.y, a.z
                ),
            ));
        }
        light.attenuation = a;
    }
    let cutoff = match &raw.spot_cutoff {
        Some(c) => {
            let v = c.get_ref().0;
            if !((0.0..=90.0).contains(&v) || v == 180.0) {
                return Err(src.invalid(
                    &c.span(),
                    &key("spot_cutoff"),
                    format!("{v} degrees: expected 0..=90, or 180 for no spot (as OpenGL)"),
                ));
            }
            v
        }
        None => 180.0,
    };
    let exponent = match &raw.spot_exponent {
        Some(e) if e.get_ref().0 < 0.0 => {
            return Err(src.invalid(
                &e.span(),
                &key("spot_exponent"),
                format!("{}: expected a number >= 0", e.get_ref().0),
            ));
        }
        Some(e) => e.get_ref().0,
        None => 0.0,
    };
    if let Some(sd) = &raw.spot_direction {
        let dir = sd.get_ref().0.try_normalize().ok_or_else(|| {
            src.invalid(
                &sd.span(),
                &key("spot_direction"),
                "the spot direction is zero; expected a non-zero vector",
            )
        })?;
        if cutoff != 180.0 {
            if matches!(light.source, LightSource::Directional(_)) {
                return Err(src.invalid(
                    &sd.span(),
                    &key("spot_direction"),
                    "a spot needs a point light (a position); OpenGL ignores spots on directional lights",
                ));
            }
            light.spot = Some(Spot {
                direction: dir,
                exponent,
                cutoff_deg: cutoff,
            });
        }
    } else if cutoff != 180.0 {
        let at = raw.spot_cutoff.as_ref().map_or(at, Spanned::span);
        return Err(src.invalid(
            &at,
            &key("spot_cutoff"),
            "a spot cutoff without spot_direction; expected spot_direction = [x, y, z] too",
        ));
    }
    Ok(light)
}

fn build_overlay(
    src: &Source,
    i: usize,
    spanned: Spanned<RawOverlay>,
    image: &ImageSettings,
    lights: usize,
) -> Result<Overlay, SceneError> {
    let at_span = spanned.span();
    let o = spanned.into_inner();
    let key = |k: &str| format!("overlays[{i}].{k}");
    let at = match (&o.pixel, o.point) {
        (Some(_), Some(_)) | (None, None) => {
            return Err(src.invalid(
                &at_span,
                &format!("overlays[{i}]"),
                "an overlay needs exactly one of pixel = [x, y] or point = [x, y, z]",
            ));
        }
        (Some(px), None) => {
            let [Int(x), Int(y)] = *px.get_ref();
            if !(0..i64::from(image.width)).contains(&x)
                || !(0..i64::from(image.height)).contains(&y)
            {
                return Err(src.invalid(
                    &px.span(),
                    &key("pixel"),
                    format!(
                        "[{x}, {y}] is outside the {}x{} image; expected 0 <= x < {} and 0 <= y < {}",
                        image.width, image.height, image.width, image.height
                    ),
                ));
            }
            OverlayAt::Pixel([x as u32, y as u32])
        }
        (None, Some(p)) => OverlayAt::Point(p.0),
    };
    let vectors = match o.vectors {
        None => VectorKind::ALL.to_vec(),
        Some(v) => v
            .iter()
            .map(|name| {
                VectorKind::parse(name.get_ref()).ok_or_else(|| {
                    src.invalid(
                        &name.span(),
                        &key("vectors"),
                        format!(
                            "unknown vector `{}`; expected n, l, v, r, h or t",
                            name.get_ref()
                        ),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?,
    };
    let needs_light = vectors
        .iter()
        .any(|v| !matches!(v, VectorKind::N | VectorKind::V));
    let light = match &o.light {
        Some(l) => {
            let Int(v) = *l.get_ref();
            if v < 0 || v as usize >= lights {
                return Err(src.invalid(
                    &l.span(),
                    &key("light"),
                    format!(
                        "light {v} does not exist: the scene has {lights} light(s), numbered from 0"
                    ),
                ));
            }
            v as usize
        }
        None if needs_light && lights == 0 => {
            return Err(src.invalid(
                &at_span,
                &key("vectors"),
                "l, r, h and t need a light, and the scene has none",
            ));
        }
        None => 0,
    };
    let eta = match &o.eta {
        Some(e) => {
            let [Num(a), Num(b)] = *e.get_ref();
            if !(a > 0.0 && b > 0.0) {
                return Err(src.invalid(
                    &e.span(),
                    &key("eta"),
                    format!("[{a}, {b}]: refractive indices must be > 0"),
                ));
            }
            (a, b)
        }
        None => (1.0, 1.5),
    };
    let length = match &o.length {
        Some(l) if !(1.0..=10_000.0).contains(&l.get_ref().0) => {
            return Err(src.invalid(
                &l.span(),
                &key("length"),
                format!("{} pixels: expected 1..=10000", l.get_ref().0),
            ));
        }
        Some(l) => l.get_ref().0,
        None => 80.0,
    };
    Ok(Overlay {
        at,
        light,
        vectors,
        eta,
        length,
        angles: o.angles.unwrap_or(false),
    })
}

impl RawMaterial {
    fn build(self, src: &Source, name: &str) -> Result<Material, SceneError> {
        let d = Material::default();
        let shininess = match self.shininess {
            Some(s) if s.get_ref().0 < 0.0 => {
                return Err(src.invalid(
                    &s.span(),
                    &format!("materials.{name}.shininess"),
                    format!(
                        "{}: expected a number >= 0 (OpenGL: 0..=128)",
                        s.get_ref().0
                    ),
                ));
            }
            Some(s) => s.get_ref().0,
            None => d.shininess,
        };
        Ok(Material {
            emission: self.emission.map_or(d.emission, |c| c.0),
            ambient: self.ambient.map_or(d.ambient, |c| c.0),
            diffuse: self.diffuse.map_or(d.diffuse, |c| c.0),
            specular: self.specular.map_or(d.specular, |c| c.0),
            shininess,
        })
    }
}

/// What identifies a mesh for sharing: the canonical file path or the generator.
#[derive(Clone, Debug, PartialEq)]
enum MeshKey {
    File(PathBuf),
    Generated(Generator),
    Formula(Box<Surface>),
}

impl RawObject {
    fn build(
        self,
        src: &Source,
        base: &Path,
        i: usize,
        materials: &BTreeMap<String, Material>,
        cache: &mut Vec<((MeshKey, NormalsMode), Arc<Mesh>)>,
    ) -> Result<Object, SceneError> {
        let lookup = |name: &Option<Spanned<String>>,
                      key: &str|
         -> Result<(String, Material), SceneError> {
            match name {
                None => Ok((DEFAULT_MATERIAL_NAME.to_string(), Material::default())),
                Some(n) => materials
                    .get(n.get_ref())
                    .map(|m| (n.get_ref().clone(), *m))
                    .ok_or_else(|| {
                        let known: Vec<&str> = materials.keys().map(String::as_str).collect();
                        src.invalid(
                            &n.span(),
                            &format!("objects[{i}].{key}"),
                            format!(
                                "unknown material `{}`; expected one of the [materials.*] tables: {}",
                                n.get_ref(),
                                if known.is_empty() { "(none defined)".to_string() } else { known.join(", ") }
                            ),
                        )
                    }),
            }
        };
        let (material_name, front) = lookup(&self.material, "material")?;
        let (back_material_name, back) = if self.back_material.is_some() {
            lookup(&self.back_material, "back_material")?
        } else {
            (material_name.clone(), front)
        };
        let normals = self.normals.unwrap_or_default();
        let mesh_span = self.mesh.span();
        let mesh_key_name = format!("objects[{i}].mesh");
        let (key, mesh_name) = match self.mesh.into_inner() {
            MeshSpec::File(rel) => {
                let path = base.join(&rel);
                (MeshKey::File(path.clone()), path.display().to_string())
            }
            spec => {
                // The generator as written in the file, on one line.
                let text = src.text.get(mesh_span.clone()).unwrap_or("generated mesh");
                let name = text.split_whitespace().collect::<Vec<_>>().join(" ");
                match spec {
                    MeshSpec::Formula(s) => (MeshKey::Formula(s), name),
                    MeshSpec::Generated(g) => (MeshKey::Generated(g), name),
                    MeshSpec::File(_) => unreachable!("matched above"),
                }
            }
        };
        let solid = matches!(&key, MeshKey::Generated(g) if g.encloses_volume());
        let cache_key = (key, normals);
        let mesh = if let Some((_, m)) = cache.iter().find(|(k, _)| *k == cache_key) {
            Arc::clone(m)
        } else {
            let mesh = match &cache_key.0 {
                MeshKey::File(path) => load_obj(path, normals).map_err(|source| {
                    let (line, column) = src.line_column(mesh_span.start);
                    SceneError::Mesh {
                        path: src.name.to_string(),
                        line,
                        column,
                        key: mesh_key_name.clone(),
                        source,
                    }
                })?,
                MeshKey::Generated(g) => g.build(normals),
                MeshKey::Formula(s) => s.build(normals).map_err(|e| {
                    src.invalid(
                        &mesh_span,
                        &format!("{mesh_key_name}.{}.{}", s.key, e.key),
                        e.message,
                    )
                })?,
            };
            let mesh = Arc::new(mesh);
            cache.push((cache_key, Arc::clone(&mesh)));
            mesh
        };
        Ok(Object {
            mesh,
            mesh_name,
            material_name,
            back_material_name,
            materials: MaterialPair { front, back },
            normals,
            transform: Transform {
                translate: self.translate.map_or(Vec3::ZERO, |v| v.0),
                rotate_deg: self.rotate.map_or(Vec3::ZERO, |v| v.0),
                scale: self.scale.map_or(Vec3::ONE, |s| s.0),
            },
            solid,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scene from TOML `text` (relative paths from the working directory).
    fn parse(text: &str) -> Result<Scene, SceneError> {
        Scene::parse(text, "test.toml", Path::new("."))
    }

    fn error(text: &str) -> String {
        match parse(text) {
            Ok(_) => panic!("expected an error for:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn empty_file_gives_the_documented_defaults() {
        let s = parse("").unwrap();
        assert_eq!((s.image.width, s.image.height), (800, 600));
        assert_eq!(s.camera.eye(), Vec3::new(0.0, 0.0, 5.0));
        assert_eq!(s.model, LightModel::default());
        assert!(s.objects.is_empty() && s.lights.is_empty());
    }

    #[test]
    fn unknown_keys_are_errors_with_line_and_key() {
        let e = error("[image]\nwidth = 10\nheigth = 20\n");
        assert!(e.starts_with("test.toml:3:1:"), "{e}");
        assert!(e.contains("heigth"), "{e}");
        let e = error("[imag]\nwidth = 10\n");
        assert!(e.contains("imag") && e.contains("test.toml:1:"), "{e}");
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        let e = error("[image]\nwidth = 0\n");
        assert!(
            e.contains("test.toml:2:9") && e.contains("image.width") && e.contains("1..=16384"),
            "{e}"
        );
        let e = error("[camera]\nfov_y = 180.0\n");
        assert!(
            e.contains("test.toml:2:9") && e.contains("camera.fov_y"),
            "{e}"
        );
        let e = error("[camera]\nnear = 2.0\nfar = 1.0\n");
        assert!(e.contains("camera.far") && e.contains(":3:"), "{e}");
        let e = error("[camera]\neye = [1.0, 2.0, 3.0]\ntarget = [1.0, 2.0, 3.0]\n");
        assert!(e.contains("camera.target"), "{e}");
        let e = error("[camera]\nup = [0.0, 0.0, -2.0]\n");
        assert!(e.contains("camera.up") && e.contains("parallel"), "{e}");
    }

    #[test]
    fn nan_and_infinity_are_rejected_everywhere() {
        for text in [
            "[image]\nbackground = [nan, 0.0, 0.0]\n",
            "[camera]\nfov_y = inf\n",
            "[[lights]]\nposition = [0.0, -inf, 0.0]\n",
            "[materials.a]\nshininess = nan\n",
            "[[objects]]\nmesh = { sphere = { radius = 1.0, slices = 8, stacks = 4 } }\ntranslate = [nan, 0, 0]\n",
        ] {
            let e = error(text);
            assert!(e.contains("finite"), "{text}: {e}");
        }
    }

    #[test]
    fn light_validation() {
        let e = error("[[lights]]\nposition = [0.0, 1.0, 0.0]\nattenuation = [0.0, 1.0, 0.0]\n");
        assert!(
            e.contains("lights[0].attenuation") && e.contains(":3:"),
            "{e}"
        );
        let e = error("[[lights]]\ndirection = [0.0, 0.0, 0.0]\n");
        assert!(e.contains("lights[0].direction"), "{e}");
        let e = error("[[lights]]\nposition = [0.0, 1.0, 0.0]\ndirection = [0.0, 1.0, 0.0]\n");
        assert!(e.contains("not both"), "{e}");
        let e = error(
            "[[lights]]\nposition = [0.0, 1.0, 0.0]\nspot_direction = [0.0, -1.0, 0.0]\nspot_cutoff = 95.0\n",
        );
        assert!(e.contains("spot_cutoff") && e.contains(":4:"), "{e}");
        let s = parse("[[lights]]\nposition = [0.0, 1.0, 0.0]\nspot_direction = [0.0, -2.0, 0.0]\nspot_cutoff = 30.0\nspot_exponent = 4\n").unwrap();
        let spot = s.lights[0].spot.unwrap();
        assert_eq!(
            (spot.direction, spot.exponent, spot.cutoff_deg),
            (-Vec3::Y, 4.0, 30.0)
        );
        let s = parse("[[lights]]\ndiffuse = [0.5, 0.5, 0.5, 1.0]\n").unwrap();
        assert_eq!(s.lights[0].source, LightSource::Directional(Vec3::Z));
        assert_eq!(s.lights[0].diffuse, Vec3::splat(0.5));
    }

    #[test]
    fn materials_and_objects() {
        let text = "[materials.red]\ndiffuse = [1, 0, 0]\nshininess = 10\n\
                    [[objects]]\nmesh = { sphere = { radius = 1.0, slices = 8, stacks = 4 } }\nmaterial = \"red\"\n\
                    [[objects]]\nmesh = { sphere = { radius = 1.0, slices = 8, stacks = 4 } }\nscale = 2.0\n";
        let s = parse(text).unwrap();
        assert_eq!(s.objects[0].materials.front.diffuse, Vec3::X);
        assert_eq!(s.objects[0].materials.back.shininess, 10.0);
        assert_eq!(s.objects[1].materials.front, Material::default());
        assert_eq!(s.objects[1].transform.scale, Vec3::splat(2.0));
        assert!(
            Arc::ptr_eq(&s.objects[0].mesh, &s.objects[1].mesh),
            "same spec, one mesh"
        );
        assert_eq!(s.triangle_count(), 2 * 8 * 6);
        let e = error(
            "[[objects]]\nmesh = { sphere = { radius = 1.0, slices = 8, stacks = 4 } }\nmaterial = \"blue\"\n",
        );
        assert!(
            e.contains("objects[0].material") && e.contains("blue") && e.contains(":3:"),
            "{e}"
        );
        let e = error("[materials.a]\nshininess = -1\n");
        assert!(e.contains("materials.a.shininess"), "{e}");
        let e = error(
            "[[objects]]\nmesh = { sphere = { radius = 1.0, slices = 8, stacks = 4 } }\nscale = [1, 0, 1]\n",
        );
        assert!(e.contains("objects[0].scale"), "{e}");
        let e = error("[[objects]]\nmesh = { sphere = { }, torus = { bogus = 1 } }\n");
        assert!(
            e.contains("exactly one generator") && e.contains("torus"),
            "{e}"
        );
        let e = error("[image]\nwidth = 640.0\n");
        assert!(
            e.contains("integer number of pixels") && !e.contains("i64"),
            "{e}"
        );
        let e = error("[materials]\nred = 3\n");
        assert!(e.contains("material table") && !e.contains("Raw"), "{e}");
        let e = error("[camera]\nnear = 1e300\n");
        assert!(e.contains("1e300") && e.len() < 200, "{e}");
        let e = error("[[objects]]\nmesh = { teapot = { } }\n");
        assert!(e.contains("objects[0].mesh") && e.contains("teapot"), "{e}");
        let e = error("[lighting]\nshading = \"smooth\"\n");
        assert!(
            e.contains("lighting.shading") && e.contains("gouraud"),
            "{e}"
        );
    }

    #[test]
    fn malformed_toml_names_the_line() {
        let e = error("[image]\nwidth = = 3\n");
        assert!(e.starts_with("test.toml:2:"), "{e}");
        assert!(!e.contains('\n'), "one paragraph: {e}");
    }

    #[test]
    fn transform_order_is_t_rz_ry_rx_s() {
        let t = Transform {
            translate: Vec3::new(1.0, 0.0, 0.0),
            rotate_deg: Vec3::new(90.0, 90.0, 0.0),
            scale: Vec3::new(2.0, 1.0, 1.0),
        };
        // x: scaled to (2,0,0); Rx keeps it; Ry(90) sends +x to -z; then translate.
        let p = t.matrix().transform_point3(Vec3::X);
        assert!((p - Vec3::new(1.0, 0.0, -2.0)).length() < 1e-5, "{p:?}");
        // y: Rx(90) sends +y to +z; Ry(90) sends +z to +x.
        let q = t.matrix().transform_point3(Vec3::Y);
        assert!((q - Vec3::new(2.0, 0.0, 0.0)).length() < 1e-5, "{q:?}");
    }

    #[test]
    fn text_detection() {
        assert_eq!(text_of(b"a = 1\n"), Ok("a = 1\n"));
        assert_eq!(text_of(b"a = 1\nb\0"), Err(2));
        assert_eq!(text_of(b"x\ny\n\xff"), Err(3));
    }

    #[test]
    fn overlays_are_validated() {
        let base = "[image]\nwidth = 100\nheight = 80\n[[lights]]\nposition = [1.0, 1.0, 1.0]\n";
        let s = parse(&format!(
            "{base}[[overlays]]\npixel = [10, 20]\nvectors = [\"n\", \"r\"]\nangles = true\n"
        ))
        .unwrap();
        assert_eq!(s.overlays[0].at, OverlayAt::Pixel([10, 20]));
        assert_eq!(s.overlays[0].vectors, vec![VectorKind::N, VectorKind::R]);
        assert_eq!(
            (s.overlays[0].eta, s.overlays[0].length),
            ((1.0, 1.5), 80.0)
        );
        let e = error(&format!("{base}[[overlays]]\npixel = [100, 20]\n"));
        assert!(e.contains("overlays[0].pixel") && e.contains(":7:"), "{e}");
        let e = error(&format!(
            "{base}[[overlays]]\npixel = [1, 2]\nvectors = [\"q\"]\n"
        ));
        assert!(
            e.contains("overlays[0].vectors") && e.contains("`q`"),
            "{e}"
        );
        let e = error(&format!("{base}[[overlays]]\npixel = [1, 2]\nlight = 3\n"));
        assert!(e.contains("overlays[0].light"), "{e}");
        for (text, key) in [
            ("pixel = [10.5, 2]", "pixel[0]"),
            ("pixel = [1, 2]\nlight = \"one\"", "light"),
        ] {
            let e = error(&format!("{base}[[overlays]]\n{text}\n"));
            assert!(
                e.contains(&format!("overlays[0].{key}"))
                    && e.contains("expected an integer")
                    && !e.contains("i64"),
                "{e}"
            );
        }
        let e = error(&format!(
            "{base}[[overlays]]\npixel = [1, 2]\npoint = [0.0, 0.0, 0.0]\n"
        ));
        assert!(e.contains("exactly one"), "{e}");
        let e = error(&format!(
            "{base}[[overlays]]\npoint = [0.0, 0.0, 0.0]\neta = [1.0, 0.0]\n"
        ));
        assert!(e.contains("overlays[0].eta"), "{e}");
        let e = error("[[overlays]]\npixel = [1, 2]\n");
        assert!(e.contains("need a light"), "{e}");
    }

    #[test]
    fn default_scene_is_valid() {
        let s = Scene::default_scene();
        assert!(s.objects.len() >= 5 && s.lights.len() >= 2);
    }
}
