//! Animation: the scene file's `[animation]` table, and the scene at any frame.
//!
//! Contract: a scene file is parsed and built once; an [`Animation`] keeps that built scene
//! (the *static* scene) with its tracks, and [`Animation::frame`] returns a plain [`Scene`]
//! for frame `n` by writing each track's value at `n` over the static values. A value is
//! checked as the same key written in the file would be (a field of view in (0, 180), a
//! shininess `>= 0`, a non-zero direction or scale, a camera whose eye is not its target), and
//! every frame is checked when the file is loaded, so that a farm learns of a bad frame 97
//! before it renders frame 0. A key frame's value is the key's own value, bit for bit, and the
//! camera is rebuilt from the values as written: frame 0 of a track whose first key equals
//! the static value renders the static scene pixel for pixel.
//!
//! A scene without `[animation]` is one frame, the static scene.

use std::fmt;
use std::ops::Range;

use glam::{Quat, Vec3};
use serde::Deserialize;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use toml::Spanned;

use super::camera::{Camera, CameraError};
use super::types::{Scene, SceneError};
use crate::model::lighting::LightSource;

/// The most frames an animation may have (Blender's limit is about a million too).
pub const MAX_FRAMES: u32 = 1_000_000;

/// Frames per second when the file does not say.
pub const DEFAULT_FPS: f32 = 24.0;

/// How a track's value runs between two keys.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// A straight line between neighbouring keys.
    #[default]
    Linear,
    /// A Catmull-Rom spline through the keys: at an inner key the slope is that of the line
    /// between its two neighbours; at the first and last keys it is zero, so motion eases in
    /// and out and joins the holds outside the keys without a kink.
    Smooth,
}

/// What a track animates: one numeric key of the scene file.
#[derive(Clone, Debug, PartialEq)]
enum Target {
    Eye,
    LookAt,
    FovY,
    Background,
    GlobalAmbient,
    Light(usize, LightKey),
    Object(usize, ObjectKey),
    Material(String, MaterialKey),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LightKey {
    Position,
    Direction,
    Ambient,
    Diffuse,
    Specular,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ObjectKey {
    Translate,
    Rotate,
    Scale,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MaterialKey {
    Emission,
    Ambient,
    Diffuse,
    Specular,
    Shininess,
}

/// What values a target takes, as the same key in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Shape {
    /// A number.
    Scalar,
    /// `[x, y, z]`.
    Vector,
    /// `[r, g, b]` or `[r, g, b, a]` (alpha ignored).
    Color,
    /// A number or `[sx, sy, sz]`.
    Scale,
}

impl Shape {
    fn expected(self) -> &'static str {
        match self {
            Shape::Scalar => "a number",
            Shape::Vector => "a vector [x, y, z]",
            Shape::Color => "a color [r, g, b] or [r, g, b, a]",
            Shape::Scale => "a number or [sx, sy, sz]",
        }
    }

    /// The value as a `Vec3` (a scalar in `x`), or what was expected.
    fn accept(self, v: &RawValue) -> Option<Vec3> {
        match (self, v) {
            (Shape::Scalar, RawValue::Integer(_) | RawValue::Scalar(_)) => {
                Some(Vec3::new(v.number()? as f32, 0.0, 0.0))
            }
            (Shape::Scale, RawValue::Integer(_) | RawValue::Scalar(_)) => {
                Some(Vec3::splat(v.number()? as f32))
            }
            (Shape::Vector | Shape::Scale, RawValue::List(l)) if l.len() == 3 => {
                Some(Vec3::new(l[0], l[1], l[2]))
            }
            (Shape::Color, RawValue::List(l)) if l.len() == 3 || l.len() == 4 => {
                Some(Vec3::new(l[0], l[1], l[2]))
            }
            _ => None,
        }
    }
}

/// The targets a track may name, for messages.
const TARGETS: &str = "camera.eye, camera.target, camera.fov_y, image.background, \
    lighting.global_ambient, lights[i].position, lights[i].direction, lights[i].ambient, \
    lights[i].diffuse, lights[i].specular, objects[i].translate, objects[i].rotate, \
    objects[i].scale, materials.NAME.emission, materials.NAME.ambient, \
    materials.NAME.diffuse, materials.NAME.specular, materials.NAME.shininess";

/// `name[i]` with `name` as given: the index, if the text is of that form.
fn indexed<'a>(text: &'a str, name: &str) -> Option<&'a str> {
    text.strip_prefix(name)?
        .strip_prefix('[')?
        .strip_suffix(']')
}

/// One `[[animation.tracks]]` entry, checked against the scene.
#[derive(Clone, Debug)]
struct Track {
    target: Target,
    /// The target as written, like `lights[0].position`.
    path: String,
    /// Strictly increasing frames with their values (a scalar in `x`).
    keys: Vec<(u32, Vec3)>,
    interpolation: Interpolation,
    /// Where the track is, and its index, for messages about one of its frames.
    span: Range<usize>,
    index: usize,
}

impl Track {
    /// The value at `frame`: the key's own value at a key frame, held before the first key
    /// and after the last.
    fn sample(&self, frame: u32) -> Vec3 {
        let keys = &self.keys;
        let after = keys.partition_point(|(f, _)| *f <= frame);
        if after == 0 {
            return keys[0].1;
        }
        let (f1, p1) = keys[after - 1];
        if f1 == frame || after == keys.len() {
            return p1;
        }
        let (f2, p2) = keys[after];
        let u = f64::from(frame - f1) / f64::from(f2 - f1);
        let [a, b] = [p1, p2].map(|p| p.as_dvec3());
        let value = match self.interpolation {
            Interpolation::Linear => a + (b - a) * u,
            Interpolation::Smooth => {
                // Hermite form of the Catmull-Rom segment from key i to key i + 1, with the
                // tangents in value per frame times the segment's length in frames.
                let tangent = |i: usize| {
                    if i == 0 || i + 1 == keys.len() {
                        glam::DVec3::ZERO
                    } else {
                        let (fa, pa) = keys[i - 1];
                        let (fb, pb) = keys[i + 1];
                        (pb.as_dvec3() - pa.as_dvec3()) / f64::from(fb - fa)
                    }
                };
                let h = f64::from(f2 - f1);
                let (m1, m2) = (tangent(after - 1) * h, tangent(after) * h);
                let (u2, u3) = (u * u, u * u * u);
                a * (2.0 * u3 - 3.0 * u2 + 1.0)
                    + m1 * (u3 - 2.0 * u2 + u)
                    + b * (3.0 * u2 - 2.0 * u3)
                    + m2 * (u3 - u2)
            }
        };
        // A smooth curve can overshoot its keys by up to about 60 %: near f32's largest
        // value that would be infinite, and every value of a scene is finite.
        let max = glam::DVec3::splat(f64::from(f32::MAX));
        value.clamp(-max, max).as_vec3()
    }
}

/// `[animation.turntable]`: the camera orbits the line through its target along `axis`.
#[derive(Clone, Debug)]
struct Turntable {
    axis: Vec3,
    degrees: f64,
    span: Range<usize>,
}

/// A scene with its `[animation]`: the static scene, and the scene at each frame.
///
/// # Guarantees
/// Built only by [`Animation::parse`] and [`Animation::load`], which check every frame:
/// [`Animation::frame`] of a frame in `0..frames()` fails only if the static scene was
/// changed through [`Animation::scene_mut`] into one that a track's values do not fit.
#[derive(Clone, Debug)]
pub struct Animation {
    scene: Scene,
    frames: u32,
    fps: f32,
    animated: bool,
    tracks: Vec<Track>,
    turntable: Option<Turntable>,
    /// `camera.up` as written (the camera keeps it normalized): a camera rebuilt from the
    /// values as written is the static camera, bit for bit.
    up: Vec3,
}

/// Why a frame could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrameError {
    /// The frame is not one of the animation's.
    #[error("frame {frame} is outside the animation's {frames} frame(s) (0..={})", .frames - 1)]
    OutOfRange {
        /// The frame asked for.
        frame: u32,
        /// How many frames there are.
        frames: u32,
    },
    /// A track's value at this frame is invalid for its key.
    #[error("{key} ({target}) at frame {frame}: {message}")]
    Invalid {
        /// The track, like `animation.tracks[2]`, or `animation.turntable`.
        key: String,
        /// The scene key it animates, like `camera.fov_y`.
        target: String,
        /// The frame.
        frame: u32,
        /// What is wrong and what was expected.
        message: String,
    },
}

/// A bad value at one frame: which track (`None` for the turntable) and why.
struct Bad {
    track: Option<usize>,
    message: String,
}

impl Animation {
    /// The embedded default scene, one frame.
    #[must_use]
    pub fn default_scene() -> Self {
        Self::still(Scene::default_scene(), Vec3::Y)
    }

    /// A scene without animation: one frame.
    pub(super) fn still(scene: Scene, up: Vec3) -> Self {
        Self {
            scene,
            frames: 1,
            fps: DEFAULT_FPS,
            animated: false,
            tracks: Vec::new(),
            turntable: None,
            up,
        }
    }

    /// Frame 0, as [`Scene::load`] gives an animated scene (checked when loaded, so it is
    /// never an error).
    pub(super) fn into_first_frame(self) -> Scene {
        if self.tracks.is_empty() && self.turntable.is_none() {
            return self.scene;
        }
        match self.frame(0) {
            Ok(scene) => scene,
            Err(_) => self.scene,
        }
    }

    /// Frames `0..frames()`; 1 without `[animation]`.
    #[must_use]
    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// Frames per second (for an animated GIF).
    #[must_use]
    pub fn fps(&self) -> f32 {
        self.fps
    }

    /// The file has an `[animation]` table.
    #[must_use]
    pub fn is_animated(&self) -> bool {
        self.animated
    }

    /// The static scene: every key as written in the file, no track applied.
    #[must_use]
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The static scene, to change what no track animates (the image size, face skipping).
    pub fn scene_mut(&mut self) -> &mut Scene {
        &mut self.scene
    }

    /// The scene at `frame`, in `0..frames()`.
    ///
    /// # Errors
    /// [`FrameError::OutOfRange`], or [`FrameError::Invalid`] naming the track and key.
    pub fn frame(&self, frame: u32) -> Result<Scene, FrameError> {
        if frame >= self.frames {
            return Err(FrameError::OutOfRange {
                frame,
                frames: self.frames,
            });
        }
        let mut scene = self.scene.clone();
        self.apply(frame, &mut scene).map_err(|bad| {
            let (key, target) = self.name_of(bad.track);
            FrameError::Invalid {
                key,
                target,
                frame,
                message: bad.message,
            }
        })?;
        Ok(scene)
    }

    /// The track's key and the target it animates, for messages.
    fn name_of(&self, track: Option<usize>) -> (String, String) {
        match track.map(|i| &self.tracks[i]) {
            Some(t) => (format!("animation.tracks[{}]", t.index), t.path.clone()),
            None => ("animation.turntable".into(), "camera.eye".into()),
        }
    }

    /// Writes every track's value at `frame` over `out`, whose other values are the static
    /// scene's.
    fn apply(&self, frame: u32, out: &mut Scene) -> Result<(), Bad> {
        let base = &self.scene;
        let mut camera = (
            base.camera.eye(),
            base.camera.target(),
            base.camera.fov_y_deg(),
        );
        let mut camera_tracks = [None; 3];
        for (i, track) in self.tracks.iter().enumerate() {
            let v = track.sample(frame);
            let bad = |message: String| Bad {
                track: Some(i),
                message,
            };
            match &track.target {
                Target::Eye => (camera.0, camera_tracks[0]) = (v, Some(i)),
                Target::LookAt => (camera.1, camera_tracks[1]) = (v, Some(i)),
                Target::FovY => (camera.2, camera_tracks[2]) = (v.x, Some(i)),
                Target::Background => out.image.background = v,
                Target::GlobalAmbient => out.model.global_ambient = v,
                Target::Light(l, key) => {
                    let light = &mut out.lights[*l];
                    match key {
                        LightKey::Position => light.source = LightSource::Point(v),
                        LightKey::Direction => {
                            let d = v.try_normalize().ok_or_else(|| {
                                bad("the direction toward the light is zero; expected a non-zero vector".into())
                            })?;
                            light.source = LightSource::Directional(d);
                        }
                        LightKey::Ambient => light.ambient = v,
                        LightKey::Diffuse => light.diffuse = v,
                        LightKey::Specular => light.specular = v,
                    }
                }
                Target::Object(o, key) => {
                    let t = &mut out.objects[*o].transform;
                    match key {
                        ObjectKey::Translate => t.translate = v,
                        ObjectKey::Rotate => t.rotate_deg = v,
                        ObjectKey::Scale => {
                            if v.cmpeq(Vec3::ZERO).any() {
                                return Err(bad(format!(
                                    "the scale [{}, {}, {}] has a 0 component, which flattens the object; expected non-zero scale",
                                    v.x, v.y, v.z
                                )));
                            }
                            t.scale = v;
                        }
                    }
                }
                Target::Material(name, key) => {
                    if *key == MaterialKey::Shininess && v.x < 0.0 {
                        return Err(bad(format!(
                            "shininess {}: expected a number >= 0 (OpenGL: 0..=128)",
                            v.x
                        )));
                    }
                    for object in &mut out.objects {
                        let pair = &mut object.materials;
                        let sides = [
                            (&object.material_name, &mut pair.front),
                            (&object.back_material_name, &mut pair.back),
                        ];
                        for (_, m) in sides.into_iter().filter(|(n, _)| *n == name) {
                            match key {
                                MaterialKey::Emission => m.emission = v,
                                MaterialKey::Ambient => m.ambient = v,
                                MaterialKey::Diffuse => m.diffuse = v,
                                MaterialKey::Specular => m.specular = v,
                                MaterialKey::Shininess => m.shininess = v.x,
                            }
                        }
                    }
                }
            }
        }
        let mut up = self.up;
        if let Some(turn) = &self.turntable {
            let angle = turn.degrees * f64::from(frame) / f64::from(self.frames);
            // Frame 0 keeps the eye as written, not as rotated by 0 degrees.
            if angle != 0.0 {
                let q = Quat::from_axis_angle(turn.axis, angle.to_radians() as f32);
                camera.0 = camera.1 + q * (camera.0 - camera.1);
                up = q * up;
            }
        }
        if self.turntable.is_some() || camera_tracks.iter().any(Option::is_some) {
            let c = &base.camera;
            out.camera =
                Camera::new(camera.0, camera.1, up, camera.2, c.near(), c.far()).map_err(|e| {
                    let [eye, target, fov] = camera_tracks;
                    let track = match e {
                        CameraError::FieldOfView => fov,
                        CameraError::UpParallel if self.turntable.is_some() => None,
                        _ => eye.or(target),
                    };
                    let message = match e {
                        CameraError::FieldOfView => format!("{} degrees: {e}", camera.2),
                        _ => e.to_string(),
                    };
                    Bad { track, message }
                })?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// The `[animation]` table as serde sees it, and its checks against the built scene.

/// `[animation]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [animation] table")]
pub(super) struct RawAnimation {
    frames: Option<Spanned<RawValue>>,
    fps: Option<Spanned<RawValue>>,
    #[serde(default)]
    tracks: Vec<Spanned<RawTrack>>,
    turntable: Option<Spanned<RawTurntable>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [[animation.tracks]] table")]
struct RawTrack {
    target: Spanned<String>,
    keys: Spanned<Vec<Spanned<RawKey>>>,
    interpolation: Option<Interpolation>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [animation.turntable] table")]
struct RawTurntable {
    axis: Option<Spanned<RawValue>>,
    degrees: Option<Spanned<RawValue>>,
}

/// A number or a list of numbers, every one finite, matched to its key later (so that a
/// message can say what the key takes).
#[derive(Clone, Debug, PartialEq)]
enum RawValue {
    Integer(i64),
    Scalar(f64),
    List(Vec<f32>),
}

/// The value as single precision, if finite.
fn finite(v: f64) -> Result<f32, String> {
    let f = v as f32;
    if f.is_finite() {
        Ok(f)
    } else {
        Err(format!(
            "expected a finite number of single precision (below 3.4e38), found {v}"
        ))
    }
}

impl<'de> Deserialize<'de> for RawValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawValue;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or a list of numbers like [1.0, 2.0, 3.0]")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawValue, E> {
                finite(v).map_err(E::custom)?;
                Ok(RawValue::Scalar(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawValue, E> {
                Ok(RawValue::Integer(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawValue, E> {
                // Past i64::MAX saturates, which every range check then rejects.
                Ok(RawValue::Integer(i64::try_from(v).unwrap_or(i64::MAX)))
            }
            fn visit_seq<S: SeqAccess<'de>>(self, mut seq: S) -> Result<RawValue, S::Error> {
                let mut items = Vec::with_capacity(4);
                while let Some(v) = seq.next_element::<RawValue>()? {
                    match v {
                        RawValue::Integer(x) => items.push(x as f32),
                        RawValue::Scalar(x) => items.push(finite(x).map_err(de::Error::custom)?),
                        RawValue::List(_) => {
                            return Err(de::Error::custom(
                                "a list inside a list; expected numbers like [1.0, 2.0, 3.0]",
                            ));
                        }
                    }
                }
                Ok(RawValue::List(items))
            }
        }
        d.deserialize_any(V)
    }
}

impl RawValue {
    /// The value as a number, if it is one (finite: checked when read).
    fn number(&self) -> Option<f64> {
        match self {
            RawValue::Integer(x) => Some(*x as f64),
            RawValue::Scalar(x) => Some(*x),
            RawValue::List(_) => None,
        }
    }

    /// What the value is, for messages.
    fn kind(&self) -> String {
        match self {
            RawValue::Integer(_) => "an integer".into(),
            RawValue::Scalar(_) => "a number".into(),
            RawValue::List(l) => format!("a list of {} numbers", l.len()),
        }
    }
}

/// `[frame, value]`.
struct RawKey {
    frame: RawValue,
    value: RawValue,
}

impl<'de> Deserialize<'de> for RawKey {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawKey;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a key [frame, value], like [0, 45.0] or [0, [1.0, 2.0, 3.0]]")
            }
            fn visit_seq<S: SeqAccess<'de>>(self, mut seq: S) -> Result<RawKey, S::Error> {
                let Some(frame) = seq.next_element()? else {
                    return Err(de::Error::invalid_length(0, &self));
                };
                let Some(value) = seq.next_element()? else {
                    return Err(de::Error::invalid_length(1, &self));
                };
                if seq.next_element::<de::IgnoredAny>()?.is_some() {
                    return Err(de::Error::invalid_length(3, &self));
                }
                Ok(RawKey { frame, value })
            }
        }
        d.deserialize_seq(V)
    }
}

/// A value as written, for messages.
fn show(v: &RawValue) -> String {
    match v {
        RawValue::Integer(x) => x.to_string(),
        RawValue::Scalar(x) => x.to_string(),
        RawValue::List(l) => format!("{l:?}"),
    }
}

/// Makes the error for a span of the file, a key and a message (the parser's, which knows
/// the file's name and lines).
pub(super) type Invalid<'a> = &'a dyn Fn(&Range<usize>, &str, String) -> SceneError;

impl RawAnimation {
    /// Checks the animation against the built `scene` (`up` is `camera.up` as written and
    /// `materials` the names of the `[materials.*]` tables), then every frame.
    pub(super) fn build(
        self,
        invalid: Invalid,
        at: &Range<usize>,
        scene: Scene,
        up: Vec3,
        materials: &[String],
    ) -> Result<Animation, SceneError> {
        let frames = match &self.frames {
            Some(f) => match f.get_ref() {
                RawValue::Integer(n) => u32::try_from(*n)
                    .ok()
                    .filter(|n| (1..=MAX_FRAMES).contains(n))
                    .ok_or_else(|| {
                        invalid(
                            &f.span(),
                            "animation.frames",
                            format!("{n} is out of range: expected an integer in 1..={MAX_FRAMES}"),
                        )
                    })?,
                other => {
                    return Err(invalid(
                        &f.span(),
                        "animation.frames",
                        format!(
                            "expected an integer number of frames in 1..={MAX_FRAMES}, found {}",
                            other.kind()
                        ),
                    ));
                }
            },
            None => {
                return Err(invalid(
                    at,
                    "animation.frames",
                    "an [animation] table needs frames = N (frames 0..N-1)".into(),
                ));
            }
        };
        let fps = match &self.fps {
            Some(f) => match f.get_ref().number() {
                Some(v) if v > 0.0 && v <= 1000.0 => v as f32,
                _ => {
                    return Err(invalid(
                        &f.span(),
                        "animation.fps",
                        format!(
                            "{}: expected a number of frames per second in (0, 1000]",
                            show(f.get_ref())
                        ),
                    ));
                }
            },
            None => DEFAULT_FPS,
        };
        let mut tracks: Vec<Track> = Vec::with_capacity(self.tracks.len());
        for (i, t) in self.tracks.into_iter().enumerate() {
            let span = t.span();
            let t = t.into_inner();
            let track = t.build(invalid, i, span, frames, &scene, materials)?;
            if let Some(other) = tracks.iter().find(|o| o.target == track.target) {
                return Err(invalid(
                    &track.span,
                    &format!("animation.tracks[{i}].target"),
                    format!(
                        "{} is already animated by animation.tracks[{}]; expected one track per key",
                        track.path, other.index
                    ),
                ));
            }
            tracks.push(track);
        }
        let turntable = match self.turntable {
            Some(t) => {
                let span = t.span();
                let t = t.into_inner();
                let axis = match &t.axis {
                    Some(a) => match a.get_ref() {
                        RawValue::List(l) if l.len() == 3 => {
                            Vec3::new(l[0], l[1], l[2]).try_normalize().ok_or_else(|| {
                                invalid(
                                    &a.span(),
                                    "animation.turntable.axis",
                                    "the axis is zero; expected a non-zero vector".into(),
                                )
                            })?
                        }
                        other => {
                            return Err(invalid(
                                &a.span(),
                                "animation.turntable.axis",
                                format!("expected a vector [x, y, z], found {}", other.kind()),
                            ));
                        }
                    },
                    None => Vec3::Y,
                };
                let degrees = match &t.degrees {
                    Some(d) => d.get_ref().number().ok_or_else(|| {
                        invalid(
                            &d.span(),
                            "animation.turntable.degrees",
                            format!("expected a number of degrees, found {}", d.get_ref().kind()),
                        )
                    })?,
                    None => 360.0,
                };
                Some(Turntable {
                    axis,
                    degrees,
                    span,
                })
            }
            None => None,
        };
        let animation = Animation {
            scene,
            frames,
            fps,
            animated: true,
            tracks,
            turntable,
            up,
        };
        // Every frame, checked once here; a scratch scene takes each frame's values in turn.
        let mut scratch = animation.scene.clone();
        for frame in 0..frames {
            if let Err(bad) = animation.apply(frame, &mut scratch) {
                let (key, target) = animation.name_of(bad.track);
                let span = match bad.track {
                    Some(i) => animation.tracks[i].span.clone(),
                    None => animation
                        .turntable
                        .as_ref()
                        .map_or(at.clone(), |t| t.span.clone()),
                };
                return Err(invalid(
                    &span,
                    &key,
                    format!("{target} at frame {frame}: {}", bad.message),
                ));
            }
        }
        Ok(animation)
    }
}

impl RawTrack {
    fn build(
        self,
        invalid: Invalid,
        i: usize,
        span: Range<usize>,
        frames: u32,
        scene: &Scene,
        materials: &[String],
    ) -> Result<Track, SceneError> {
        let key = |k: &str| format!("animation.tracks[{i}].{k}");
        let path = self.target.get_ref().trim().to_string();
        let (target, shape) = parse_target(&path, scene, materials)
            .map_err(|message| invalid(&self.target.span(), &key("target"), message))?;
        let keys_span = self.keys.span();
        let raw_keys = self.keys.into_inner();
        if raw_keys.is_empty() {
            return Err(invalid(
                &keys_span,
                &key("keys"),
                "no keys; expected keys = [[frame, value], ...] with at least one key".into(),
            ));
        }
        let mut keys: Vec<(u32, Vec3)> = Vec::with_capacity(raw_keys.len());
        for (k, raw) in raw_keys.iter().enumerate() {
            let at = raw.span();
            let raw = raw.get_ref();
            let here = format!("animation.tracks[{i}].keys[{k}]");
            let RawValue::Integer(f) = raw.frame else {
                return Err(invalid(
                    &at,
                    &here,
                    format!(
                        "the frame is {}; expected an integer frame number",
                        raw.frame.kind()
                    ),
                ));
            };
            let frame = u32::try_from(f)
                .ok()
                .filter(|f| *f < frames)
                .ok_or_else(|| {
                    invalid(
                        &at,
                        &here,
                        format!(
                            "frame {f} is outside the animation's frames 0..{frames}; expected 0..={}",
                            frames - 1
                        ),
                    )
                })?;
            if let Some(&(previous, _)) = keys.last()
                && frame <= previous
            {
                return Err(invalid(
                    &at,
                    &here,
                    format!(
                        "frame {frame} comes after frame {previous}: keys are out of order; expected increasing frames"
                    ),
                ));
            }
            let value = shape.accept(&raw.value).ok_or_else(|| {
                invalid(
                    &at,
                    &here,
                    format!(
                        "{path} takes {}, found {}",
                        shape.expected(),
                        raw.value.kind()
                    ),
                )
            })?;
            keys.push((frame, value));
        }
        Ok(Track {
            target,
            path,
            keys,
            interpolation: self.interpolation.unwrap_or_default(),
            span,
            index: i,
        })
    }
}

/// The target named by `path`, checked against the scene, with the shape of its values.
fn parse_target(
    path: &str,
    scene: &Scene,
    materials: &[String],
) -> Result<(Target, Shape), String> {
    let unknown = || format!("unknown target `{path}`; expected one of {TARGETS}");
    let index = |text: &str, count: usize, what: &str| -> Result<usize, String> {
        let i: usize = text.trim().parse().map_err(|_| unknown())?;
        if i < count {
            Ok(i)
        } else {
            Err(format!(
                "`{path}`: {what}[{i}] does not exist: the scene has {count} {what}, numbered from 0"
            ))
        }
    };
    let simple = match path {
        "camera.eye" => Some((Target::Eye, Shape::Vector)),
        "camera.target" => Some((Target::LookAt, Shape::Vector)),
        "camera.fov_y" => Some((Target::FovY, Shape::Scalar)),
        "image.background" => Some((Target::Background, Shape::Color)),
        "lighting.global_ambient" => Some((Target::GlobalAmbient, Shape::Color)),
        _ => None,
    };
    if let Some(t) = simple {
        return Ok(t);
    }
    if let Some(rest) = path.strip_prefix("materials.") {
        let (name, field) = rest.rsplit_once('.').ok_or_else(unknown)?;
        let name = name.trim_matches('"');
        let key = match field {
            "emission" => MaterialKey::Emission,
            "ambient" => MaterialKey::Ambient,
            "diffuse" => MaterialKey::Diffuse,
            "specular" => MaterialKey::Specular,
            "shininess" => MaterialKey::Shininess,
            _ => return Err(unknown()),
        };
        if !materials.iter().any(|m| m == name) {
            return Err(format!(
                "`{path}`: no material `{name}`; expected one of the [materials.*] tables: {}",
                if materials.is_empty() {
                    "(none defined)".to_string()
                } else {
                    materials.join(", ")
                }
            ));
        }
        let shape = if key == MaterialKey::Shininess {
            Shape::Scalar
        } else {
            Shape::Color
        };
        return Ok((Target::Material(name.to_string(), key), shape));
    }
    let (head, field) = path.split_once('.').ok_or_else(unknown)?;
    if let Some(i) = indexed(head, "lights") {
        let l = index(i, scene.lights.len(), "lights")?;
        let key = match field {
            "position" => LightKey::Position,
            "direction" => LightKey::Direction,
            "ambient" => LightKey::Ambient,
            "diffuse" => LightKey::Diffuse,
            "specular" => LightKey::Specular,
            _ => return Err(unknown()),
        };
        let point = matches!(scene.lights[l].source, LightSource::Point(_));
        match key {
            LightKey::Position if !point => {
                return Err(format!(
                    "`{path}`: lights[{l}] is a directional light (it has no position); expected lights[{l}].direction, or a position in the light's table"
                ));
            }
            LightKey::Direction if point => {
                return Err(format!(
                    "`{path}`: lights[{l}] is a point light (it has a position); expected lights[{l}].position"
                ));
            }
            LightKey::Position | LightKey::Direction => {
                return Ok((Target::Light(l, key), Shape::Vector));
            }
            _ => return Ok((Target::Light(l, key), Shape::Color)),
        }
    }
    if let Some(i) = indexed(head, "objects") {
        let o = index(i, scene.objects.len(), "objects")?;
        let (key, shape) = match field {
            "translate" => (ObjectKey::Translate, Shape::Vector),
            "rotate" => (ObjectKey::Rotate, Shape::Vector),
            "scale" => (ObjectKey::Scale, Shape::Scale),
            _ => return Err(unknown()),
        };
        return Ok((Target::Object(o, key), shape));
    }
    Err(unknown())
}
