//! The scene's types: image, camera, lights, materials, objects and overlays, as the parser
//! ([`super::parse`]) builds them from a scene file (the format of `docs/scene.md`), valid by
//! construction.

use std::sync::Arc;

use glam::{Mat3, Mat4, Vec3};
use serde::Deserialize;

use crate::model::lighting::{Light, LightModel, Lighting, MaterialPair};
use crate::model::vectors::VectorKind;
use crate::scene::camera::Camera;
use crate::scene::mesh::obj::MeshError;
use crate::scene::mesh::{Mesh, NormalsMode};

/// Largest image side in pixels.
pub const MAX_IMAGE_SIZE: u32 = 16384;
/// Largest number of triangles in one scene, summed over its objects: a budget that keeps the
/// renderer's per-triangle buffers far below this machine's memory.
pub const MAX_SCENE_TRIANGLES: u64 = 40_000_000;

/// The embedded default scene rendered by `specula render` without a scene file.
pub const DEFAULT_SCENE: &str = include_str!("../../examples/default.toml");

/// How a triangle's color is computed (the scene's `lighting.shading`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShadingMode {
    /// Per pixel: interpolate position and normal, renormalize, light every pixel.
    #[default]
    Phong,
    /// Per vertex: light each vertex, interpolate the color (OpenGL fixed function).
    Gouraud,
    /// Per face: one color per triangle, lit at its centroid with its face normal.
    Flat,
}

/// Which faces are discarded (the scene's `lighting.cull`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Cull {
    /// Draw everything.
    #[default]
    None,
    /// Discard back faces (clockwise on screen).
    Back,
    /// Discard front faces (counter-clockwise on screen).
    Front,
}

/// The `[image]` table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageSettings {
    /// Width in pixels, `1..=16384`.
    pub width: u32,
    /// Height in pixels, `1..=16384`.
    pub height: u32,
    /// Linear color of pixels no triangle covers.
    pub background: Vec3,
    /// Apply the sRGB transfer function before quantizing.
    pub srgb: bool,
    /// Samples per pixel (multisample anti-aliasing): one of [`SAMPLE_COUNTS`].
    pub samples: u32,
}

/// The sample counts per pixel a frame may use: the standard patterns of Direct3D 11 and
/// Vulkan (1 is the pixel center: no multisampling).
pub const SAMPLE_COUNTS: [u32; 4] = [1, 4, 8, 16];

/// An object's placement: `model = T * Rz * Ry * Rx * S`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Translation.
    pub translate: Vec3,
    /// Rotation angles in degrees about X, then Y, then Z.
    pub rotate_deg: Vec3,
    /// Per-axis scale (never zero).
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self {
            translate: Vec3::ZERO,
            rotate_deg: Vec3::ZERO,
            scale: Vec3::ONE,
        }
    }
}

impl Transform {
    /// The model matrix `T * Rz * Ry * Rx * S`.
    #[must_use]
    pub fn matrix(&self) -> Mat4 {
        let r = self.rotate_deg * (std::f32::consts::PI / 180.0);
        Mat4::from_translation(self.translate)
            * Mat4::from_rotation_z(r.z)
            * Mat4::from_rotation_y(r.y)
            * Mat4::from_rotation_x(r.x)
            * Mat4::from_scale(self.scale)
    }

    /// The normal matrix: the inverse transpose of the model's upper 3x3.
    #[must_use]
    pub fn normal_matrix(&self) -> Mat3 {
        Mat3::from_mat4(self.matrix()).inverse().transpose()
    }
}

/// One `[[objects]]` entry with its mesh loaded.
#[derive(Clone, Debug)]
pub struct Object {
    /// The mesh, shared between objects with the same mesh specification.
    pub mesh: Arc<Mesh>,
    /// What the mesh is: the file path or the generator, for messages.
    pub mesh_name: String,
    /// Name of the front material (`"(default)"` when none was given).
    pub material_name: String,
    /// Name of the back material.
    pub back_material_name: String,
    /// Front and back materials.
    pub materials: MaterialPair,
    /// The normals mode the mesh was built with.
    pub normals: NormalsMode,
    /// Placement.
    pub transform: Transform,
    /// The mesh is the whole surface of a solid ([`Generator::encloses_volume`](crate::scene::mesh::generators::Generator::encloses_volume): a built-in
    /// sphere, torus, cube or capped cylinder; never an OBJ file, whose surface specula cannot
    /// prove closed and free of self-intersections). While the whole surface lies beyond the
    /// near plane its inner faces cannot be seen, and the renderer skips them
    /// ([`Scene::skip_hidden_faces`]).
    pub solid: bool,
}

/// A loaded, validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Where it came from (`"(default scene)"` for the embedded one).
    pub name: String,
    /// The `[image]` table.
    pub image: ImageSettings,
    /// The `[camera]` table.
    pub camera: Camera,
    /// The lighting equation's switches (`specular`, `two_sided`, `local_viewer`,
    /// `global_ambient`, `attenuate_ambient`).
    pub model: LightModel,
    /// Per pixel, per vertex or per face.
    pub shading: ShadingMode,
    /// Face culling.
    pub cull: Cull,
    /// The lights, in file order.
    pub lights: Vec<Light>,
    /// The objects, in file order (which is also the drawing order).
    pub objects: Vec<Object>,
    /// Teaching overlays drawn over the render (`[[overlays]]`).
    pub overlays: Vec<Overlay>,
    /// Skip the inner faces of [solid](Object::solid) objects whose surface lies entirely
    /// beyond the near plane (true when loaded; `specula render --draw-hidden-faces` clears
    /// it). Along any pixel's ray such a surface is met first at an outer face, nearer than
    /// every inner face behind it, so the depth test would discard the inner faces anyway:
    /// the image is the same, with less work (half of a `cull = "none"` sphere's triangles).
    /// It can differ only where the two are not kept apart exactly: at a pixel where an outer
    /// and an inner face tie in depth (a silhouette edge through a pixel center) or where
    /// snapping to 1/256 pixel folds a silhouette sliver over; the outer face is drawn there.
    pub skip_hidden_faces: bool,
}

/// Where an overlay's vectors start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OverlayAt {
    /// The visible surface point at this pixel.
    Pixel([u32; 2]),
    /// The surface point nearest to this world point.
    Point(Vec3),
}

/// One `[[overlays]]` entry: which shading vectors to draw where (see `docs/scene.md`).
#[derive(Clone, Debug, PartialEq)]
pub struct Overlay {
    /// The surface point.
    pub at: OverlayAt,
    /// Index of the light whose `l`, `r`, `h`, `t` are drawn.
    pub light: usize,
    /// The vectors to draw, in order.
    pub vectors: Vec<VectorKind>,
    /// Refractive indices `(eta_l, eta_t)` for `t`.
    pub eta: (f32, f32),
    /// Arrow length in pixels (for a vector parallel to the image plane).
    pub length: f32,
    /// Draw the angle arcs theta (n, l) and alpha (r, v) with their values.
    pub angles: bool,
}

impl Scene {
    /// The lighting environment: light model, lights and viewer.
    #[must_use]
    pub fn lighting(&self) -> Lighting {
        Lighting {
            model: self.model,
            lights: self.lights.clone(),
            viewer: self.camera.viewer(),
        }
    }

    /// Total triangles over all objects.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(|o| o.mesh.triangle_count()).sum()
    }

    /// Changes the image size (the projection follows the new aspect ratio). Overlays given
    /// by pixel move to the pixel that sees the same surface point, and their arrows scale
    /// with the image height.
    pub fn set_size(&mut self, width: Option<u32>, height: Option<u32>) -> Result<(), SceneError> {
        for (key, value) in [("--width", width), ("--height", height)] {
            if let Some(v) = value
                && !(1..=MAX_IMAGE_SIZE).contains(&v)
            {
                return Err(SceneError::Option {
                    option: key.into(),
                    message: format!("{v} is out of range: expected 1..={MAX_IMAGE_SIZE}"),
                });
            }
        }
        let (w0, h0) = (self.image.width, self.image.height);
        let (w1, h1) = (width.unwrap_or(w0), height.unwrap_or(h0));
        // The camera keeps its vertical field of view, so a world point's offset from the
        // image center scales with the height: an overlay's pixel moves to the pixel that sees
        // the same point, and its arrows keep their length relative to the surface.
        let scale = f64::from(h1) / f64::from(h0);
        let map = |c: u32, old: u32, new: u32| {
            let moved = ((f64::from(c) + 0.5 - f64::from(old) / 2.0) * scale
                + f64::from(new) / 2.0)
                .floor();
            (0.0..f64::from(new))
                .contains(&moved)
                .then_some(moved as u32)
        };
        let mut moved = Vec::with_capacity(self.overlays.len());
        for (i, overlay) in self.overlays.iter().enumerate() {
            moved.push(match overlay.at {
                OverlayAt::Pixel([x, y]) => match (map(x, w0, w1), map(y, h0, h1)) {
                    (Some(x), Some(y)) => OverlayAt::Pixel([x, y]),
                    _ => {
                        return Err(SceneError::Option {
                            option: "--width/--height".into(),
                            message: format!(
                                "{}: at {w1}x{h1}, overlays[{i}].pixel [{x}, {y}] (of the scene's {w0}x{h0} image) sees a point outside the image; expected a size whose image keeps it in view",
                                self.name
                            ),
                        });
                    }
                },
                at @ OverlayAt::Point(_) => at,
            });
        }
        for (overlay, at) in self.overlays.iter_mut().zip(moved) {
            overlay.at = at;
            overlay.length *= scale as f32;
        }
        self.image.width = w1;
        self.image.height = h1;
        Ok(())
    }
}

/// Why a scene could not be loaded. Every variant names the file; those about content also
/// give the line, column and key.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene file {path}: {source}")]
    Io {
        /// The scene file.
        path: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A directory was given instead of a file.
    #[error("scene file {path} is a directory, expected a TOML scene file")]
    IsDirectory {
        /// The path given.
        path: String,
    },
    /// The file is binary or not UTF-8.
    #[error(
        "scene file {path} is not a text file (invalid UTF-8 or a NUL byte at line {line}); expected a TOML scene file"
    )]
    NotText {
        /// The scene file.
        path: String,
        /// First bad line.
        line: usize,
    },
    /// A key has a bad value, is unknown, or the TOML is malformed.
    #[error("{path}:{line}:{column}: {}{message}", key_prefix(.key))]
    Invalid {
        /// The scene file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The key, as a path like `objects[2].mesh` (empty for syntax errors).
        key: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A mesh file could not be loaded.
    #[error("{path}:{line}:{column}: {key}: {source}")]
    Mesh {
        /// The scene file.
        path: String,
        /// 1-based line of the `mesh` key.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The key, like `objects[0].mesh`.
        key: String,
        /// The mesh loader's error (it names the mesh file).
        source: MeshError,
    },
    /// A command-line override is out of range.
    #[error("{option}: {message}")]
    Option {
        /// The option, like `--width`.
        option: String,
        /// What is wrong.
        message: String,
    },
}

fn key_prefix(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("{key}: ")
    }
}
