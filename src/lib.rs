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
//! - [`vectors`]: `reflect`, `halfway`, `refract`.
//! - [`normals`]: normals by cross product, least-squares plane fit, gradient of an implicit
//!   surface, `du x dv` of a parametric one, and smooth vertex normals.
//! - [`lighting`]: materials, lights, the light model and the reference [`lighting::shade`].
//! - [`mesh`]: indexed triangle meshes from Wavefront OBJ files and built-in generators,
//!   polygon triangulation, and the `normals = "auto" | "smooth" | "flat"` modes.
//! - [`diagram`]: the 2D textbook figure of `n`, `l`, `v`, `r`, `h`, `t` and their angles,
//!   computed by [`vectors`], drawn with [`draw`] (figures as PNG and SVG from one list of
//!   items) and the embedded font of [`font`].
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
//! Denied crate-wide, allowed in exactly three blocks, each with its `SAFETY` argument and a
//! test: the entry into the AVX-512 kernel ([`shade16`]) after run-time detection, the entry
//! into the AVX-512 compilation of the tile stages after the same detection
//! ([`render::Isa`]), and the cache prefetch of set-up triangles in the rasterizer
//! ([`raster`]). All three are measured wins (BENCHMARKS.md).
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod bin;
pub mod camera;
pub mod clip;
pub mod diagram;
pub mod draw;
pub mod explain;
pub mod fixed;
pub mod font;
pub mod framebuffer;
pub mod lighting;
pub mod mesh;
pub mod normals;
pub mod overlay;
pub mod raster;
pub mod render;
pub mod scene;
pub mod setup;
pub mod shade;
pub mod shade16;
pub mod simd;
pub mod vectors;
pub mod vertex;
