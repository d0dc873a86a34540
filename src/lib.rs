//! # specula: Phong-lit triangles on the CPU, fast, with the shading explained
//!
//! specula is a tile-based CPU triangle rasterizer with a z-buffer whose one job is to draw
//! triangles lit by the Phong illumination model exactly as it is taught (and as OpenGL's
//! fixed-function `glMaterial` / `glLightModel` define it), and to explain every term it
//! computes.
//!
//! This page states every convention of the crate once; the modules refer back here.
//!
//! ## Conventions
//!
//! - **Vectors** are [`glam::Vec3`] (`f32`), column vectors, matrices multiply on the left
//!   (`M * v`). Angles in scene files are degrees; angles in code are radians unless the name
//!   says `_deg`.
//! - **World space is right-handed**. The camera follows `gluLookAt`: it looks down its own
//!   `-Z`, `+Y` is up in the image. The projection follows `gluPerspective` (OpenGL clip space,
//!   NDC depth in `[-1, 1]`).
//! - **Screen space**: x to the right, **y down**; row 0 is the top row of the image. Pixel
//!   `(x, y)` has its center at `(x + 0.5, y + 0.5)`.
//! - **Winding**: a triangle is *front-facing* when its vertices run **counter-clockwise as
//!   seen in the image** (the usual OpenGL rule, unaffected by the y-down screen convention).
//! - **Coverage** follows the **top-left fill rule**: a pixel center exactly on an edge belongs
//!   to the triangle for which that edge is a top edge (horizontal, with the triangle below it)
//!   or a left edge. A pixel on an edge shared by two triangles is therefore drawn exactly
//!   once.
//! - **Depth test** is "less": the nearer fragment wins, the first one drawn wins a tie.
//! - **Shading vectors** all point *away from the surface point* `p` and are unit length:
//!   - `n`: the surface normal (for a back face lit two-sided, `-n`);
//!   - `l`: toward the light (for a directional light, the scene's `direction`);
//!   - `v`: toward the eye (`normalize(eye - p)`, or the camera's backward axis when
//!     `local_viewer = false`);
//!   - `r = 2(n.l)n - l`: the mirror reflection of `l` about `n` (glam's `(-l).reflect(n)`);
//!   - `h = normalize(l + v)`: the halfway vector;
//!   - `t`: the refracted (transmitted) direction, pointing *into* the surface, by Snell's law.
//! - **Colors** are linear RGB in `Vec3`, clamped to `[0, 1]` per channel after the lighting
//!   sum, and quantized as `round(c * 255)` (after the sRGB transfer function when the scene
//!   asks for it).
//!
//! ## Where to start
//!
//! The code is grouped by what it is, and each folder lists its files in the order a
//! triangle meets them:
//!
//! - **The model** (`src/model/`): the equation, scalar, exactly as taught.
//!   [`vectors`] (`reflect`, `halfway`, `refract`), [`normals`] (cross product,
//!   least-squares plane of a polygon, gradient of an implicit surface, `du x dv` of a
//!   parametric one, smooth vertex normals), [`lighting`] (materials, lights, the light model
//!   and the reference [`lighting::shade`]), and [`color`] (quantization to 8 bits).
//! - **The scene** ([`scene`], `src/scene/`): the camera, the meshes ([`mesh`]: OBJ files and
//!   generators), the scene file's types and their parser.
//! - **SIMD** (`src/simd/`): the lane types the kernels are written in, run-time CPU
//!   detection, and every `unsafe` block.
//! - **The pipeline** (`src/pipeline/`), in frame order: fixed-point coordinates and the
//!   tile grid, then vertex -> clip -> setup (and binning) -> raster -> resolve -> shade ->
//!   framebuffer, driven by [`render`]; [`crop`] renders a window of the image alone and
//!   merges windows back (render farms).
//! - **Teaching** (`src/teach/`): [`explain`] (every term at one pixel), [`overlay`] (the
//!   vectors drawn on a render) and [`diagram`] (the textbook figure), drawn with the
//!   figure primitives and the embedded font.
//! - **Output** ([`output`]): the files of many frames, frame-numbered names and animated
//!   GIFs. A scene's frames come from [`scene::animation`].
//!
//! Imports run one way, down this list and down each folder's list; `.ci/check_layers.py`
//! fails on a wrong-way import or a cycle.
//!
//! ```
//! use glam::Vec3;
//! use specula::vectors::reflect;
//!
//! // Light 45 degrees off the normal is mirrored to the other side.
//! let n = Vec3::Y;
//! let l = Vec3::new(1.0, 1.0, 0.0).normalize();
//! let r = reflect(n, l);
//! assert!((r - Vec3::new(-1.0, 1.0, 0.0).normalize()).length() < 1e-6);
//! ```
//!
//! ## Unsafe code
//!
//! Denied crate-wide, allowed only inside `src/simd/`, in blocks each with its `SAFETY`
//! argument and a test: the entries into AVX-512 code after run-time detection (the 16-lane
//! kernel and the AVX-512 compilation of the tile stages), and the cache prefetch of set-up
//! triangles. Each is a measured win (`docs/decisions.md`, D34, D35 and D12).
#![deny(unsafe_code)]
#![warn(missing_docs)]

#[cfg(test)]
mod test_support;
mod model;
pub mod scene;
#[doc(hidden)]
pub mod simd;
#[doc(hidden)]
pub mod pipeline;
mod teach;
pub mod output;

pub use model::{color, lighting, normals, vectors};
pub use pipeline::{crop, framebuffer, render};
pub use scene::mesh;
pub use teach::{diagram, explain, overlay};
#[doc(hidden)]
pub use teach::{draw, font};
