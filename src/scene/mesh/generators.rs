//! Built-in meshes: sphere, torus, plane, cube and cylinder.
//!
//! In a scene file a generator is the value of `mesh`, a table with exactly one key naming it:
//! `mesh = { sphere = { radius = 1.0, slices = 64, stacks = 32 } }`. Every parameter is
//! optional (its default is documented on the parameter type), unknown keys are errors, and
//! every value is checked while the TOML is deserialized, so that a bad one is reported at its
//! place with a message naming the key, the value and the allowed range. One generator makes
//! at most [`MAX_GENERATED_TRIANGLES`] triangles: a count that would exhaust memory is an
//! error, never an allocation attempt.
//!
//! The parameter types are valid by construction: their fields are private and every way to
//! make one ([`Default`], `new`, deserialization) checks the ranges, so [`Generator::build`]
//! cannot fail.
//!
//! # Layout shared by the curved generators
//!
//! Sphere, torus and the cylinder's side are grids of vertices `(i, j)`, `i = 0 ..= stacks`,
//! `j = 0 ..= slices`, at index `i * (slices + 1) + j` (the seam column `j = slices` repeats
//! `j = 0` with its own vertex). Cell `(i, j)` gives the triangles `(a, b, c)` and `(a, c, d)`
//! with `a = (i, j)`, `b = (i + 1, j)`, `c = (i + 1, j + 1)`, `d = (i, j + 1)`, listed as all
//! `(a, b, c)` row by row, then all `(a, c, d)` row by row. With parameters `u` along `i` and
//! `v` along `j`, `dphi/du x dphi/dv` points outward, so these triangles run
//! counter-clockwise seen from outside. Positions and normals are computed in f64 and rounded
//! to f32.

use std::fmt;

use glam::{DVec3, Vec3};
use serde::de::{self, Deserializer, SeqAccess, Visitor};

use super::{Mesh, NormalsMode};
use crate::model::normals::parametric_normal_from_partials;

/// The most triangles one generator may make (8 million: about 0.6 GB as a flattened mesh).
pub const MAX_GENERATED_TRIANGLES: u64 = 8_000_000;

/// The largest value of any single count (`slices`, `stacks`, `subdivisions`); the product is
/// further limited by [`MAX_GENERATED_TRIANGLES`].
pub const MAX_SEGMENTS: u32 = 1 << 22;

/// A generator parameter outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeneratorError {
    /// One value is out of range.
    #[error("`{key}` = {value} is out of range: expected {expected}")]
    OutOfRange {
        /// The parameter's key, e.g. `radius`.
        key: &'static str,
        /// The value given, as written.
        value: String,
        /// The allowed range, e.g. `a finite number > 0`.
        expected: String,
    },
    /// The counts together make too many triangles.
    #[error(
        "{generator} with {counts} would have {triangles} triangles, more than the maximum of \
         {max}: lower the counts"
    )]
    TooManyTriangles {
        /// The generator, e.g. `sphere`.
        generator: &'static str,
        /// The counts given, e.g. `slices = 100000, stacks = 50000`.
        counts: String,
        /// The triangle count they would make.
        triangles: u64,
        /// [`MAX_GENERATED_TRIANGLES`].
        max: u64,
    },
}

/// A built-in mesh, as written in a scene file: `sphere = { ... }`, `torus = { ... }`,
/// `plane = { ... }`, `cube = { ... }` or `cylinder = { ... }` (serde's externally tagged
/// form; exactly one key).
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Generator {
    /// A UV sphere ([`Sphere`]).
    Sphere(Sphere),
    /// A ring torus around +Y ([`Torus`]).
    Torus(Torus),
    /// A subdivided square in the XZ plane ([`Plane`]).
    Plane(Plane),
    /// An axis-aligned cube ([`Cube`]).
    Cube(Cube),
    /// A cylinder along Y, optionally capped ([`Cylinder`]).
    Cylinder(Cylinder),
}

impl Generator {
    /// The number of triangles [`build`](Self::build) makes (in every mode), at most
    /// [`MAX_GENERATED_TRIANGLES`].
    #[must_use]
    pub fn triangle_count(&self) -> u64 {
        match self {
            Generator::Sphere(s) => s.triangle_count(),
            Generator::Torus(t) => t.triangle_count(),
            Generator::Plane(p) => p.triangle_count(),
            Generator::Cube(_) => 12,
            Generator::Cylinder(c) => c.triangle_count(),
        }
    }

    /// Whether the mesh is the whole surface of a solid: closed (every edge shared by two
    /// triangles running it in opposite directions, once coincident vertices are merged),
    /// wound counter-clockwise seen from outside, and free of self-intersections. True by
    /// construction for the sphere, the torus (always a ring torus), the cube and the capped
    /// cylinder; false for the plane and the open cylinder.
    ///
    /// Seen from outside such a surface, any ray meets it first at an outer (front) face, so
    /// the renderer may skip its inner faces without changing the image
    /// ([`crate::scene::Object::solid`]).
    #[must_use]
    pub fn encloses_volume(&self) -> bool {
        match self {
            Generator::Sphere(_) | Generator::Torus(_) | Generator::Cube(_) => true,
            Generator::Cylinder(c) => c.caps(),
            Generator::Plane(_) => false,
        }
    }

    /// The mesh: with [`NormalsMode::Auto`] or [`NormalsMode::Smooth`] the analytic normals
    /// documented on each parameter type; with [`NormalsMode::Flat`] that mesh
    /// [flattened](Mesh::flatten) (every triangle its own three vertices with its face
    /// normal).
    #[must_use]
    pub fn build(&self, mode: NormalsMode) -> Mesh {
        let mesh = match self {
            Generator::Sphere(s) => s.build(),
            Generator::Torus(t) => t.build(),
            Generator::Plane(p) => p.build(),
            Generator::Cube(c) => c.build(),
            Generator::Cylinder(c) => c.build(),
        };
        match mode {
            NormalsMode::Auto | NormalsMode::Smooth => mesh,
            NormalsMode::Flat => mesh.flatten(),
        }
    }
}

// ------------------------------------------------------------------------- sphere ----

/// `sphere = { radius = 1.0, slices = 32, stacks = 16 }`: the spec's UV sphere, poles on +-Y.
///
/// - `radius`: > 0 and <= 1e30; default 1.0.
/// - `slices` (around the Y axis): integer in `3 ..= 4194304`; default 32.
/// - `stacks` (pole to pole): integer in `2 ..= 4194304`; default 16.
/// - `slices * (2 stacks - 2)` at most [`MAX_GENERATED_TRIANGLES`].
///
/// Vertex `(i, j)`, index `i (slices + 1) + j`, is `r (sin t sin f, cos t, sin t cos f)` with
/// `t = pi i / stacks`, `f = 2 pi j / slices`, and its normal is `p / r` (also at the poles,
/// where `du x dv` vanishes). The triangles are the [shared layout](self#layout-shared-by-the-curved-generators)
/// without the zero-area one of each pole cell: first `(a, b, c)` for `i = 0 .. stacks - 1`,
/// then `(a, c, d)` for `i = 1 .. stacks`, so there are `slices (2 stacks - 2)` triangles
/// (exactly the layout of the llvmpipe harness's `uv_sphere`).
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(try_from = "RawSphere")]
pub struct Sphere {
    radius: f64,
    slices: u32,
    stacks: u32,
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a sphere table such as { radius = 1.0, slices = 32, stacks = 16 }"
)]
struct RawSphere {
    #[serde(default = "one", deserialize_with = "radius")]
    radius: f64,
    #[serde(default = "thirty_two", deserialize_with = "slices_3")]
    slices: u32,
    #[serde(default = "sixteen", deserialize_with = "stacks_2")]
    stacks: u32,
}

impl TryFrom<RawSphere> for Sphere {
    type Error = GeneratorError;
    fn try_from(raw: RawSphere) -> Result<Self, Self::Error> {
        Sphere::new(raw.radius, raw.slices, raw.stacks)
    }
}

impl Default for Sphere {
    fn default() -> Self {
        Sphere {
            radius: 1.0,
            slices: 32,
            stacks: 16,
        }
    }
}

impl Sphere {
    /// A sphere with the given parameters.
    ///
    /// # Errors
    ///
    /// [`GeneratorError`] when a value is outside the ranges documented on [`Sphere`].
    pub fn new(radius: f64, slices: u32, stacks: u32) -> Result<Self, GeneratorError> {
        check_size("radius", radius)?;
        check_count("slices", slices, 3)?;
        check_count("stacks", stacks, 2)?;
        let s = Sphere {
            radius,
            slices,
            stacks,
        };
        check_total(
            "sphere",
            format!("slices = {slices}, stacks = {stacks}"),
            s.triangle_count(),
        )?;
        Ok(s)
    }

    /// The radius.
    #[must_use]
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The number of slices around the Y axis.
    #[must_use]
    pub fn slices(&self) -> u32 {
        self.slices
    }

    /// The number of stacks from pole to pole.
    #[must_use]
    pub fn stacks(&self) -> u32 {
        self.stacks
    }

    /// `slices (2 stacks - 2)`.
    #[must_use]
    pub fn triangle_count(&self) -> u64 {
        u64::from(self.slices) * (2 * u64::from(self.stacks) - 2)
    }

    fn build(&self) -> Mesh {
        let (slices, stacks) = (self.slices, self.stacks);
        let mut mesh = grid(slices, stacks, |i, j| {
            let t = std::f64::consts::PI * f64::from(i) / f64::from(stacks);
            let f = std::f64::consts::TAU * f64::from(j) / f64::from(slices);
            let n = DVec3::new(t.sin() * f.sin(), t.cos(), t.sin() * f.cos());
            (n * self.radius, n)
        });
        mesh.triangles = grid_triangles(slices, stacks, 0, stacks - 1, 1, stacks);
        mesh
    }
}

// -------------------------------------------------------------------------- torus ----

/// `torus = { major_radius = 1.0, minor_radius = 0.25, slices = 48, stacks = 24 }`: a ring
/// torus around the +Y axis, centered at the origin.
///
/// - `major_radius` (axis to the tube's center): > 0 and <= 1e30; default 1.0.
/// - `minor_radius` (the tube's radius): > 0 and < `major_radius` (a ring torus, so
///   that every point has a normal); default 0.25.
/// - `slices` (around the Y axis): integer in `3 ..= 4194304`; default 48.
/// - `stacks` (around the tube): integer in `3 ..= 4194304`; default 24.
/// - `2 slices stacks` at most [`MAX_GENERATED_TRIANGLES`].
///
/// Vertex `(i, j)` of the [shared layout](self#layout-shared-by-the-curved-generators), with
/// `t = 2 pi i / stacks` (around the tube, from its top) and `f = 2 pi j / slices` (around the
/// axis), is `phi(t, f) = ((R + r sin t) sin f, r cos t, (R + r sin t) cos f)`. Its normal is
/// [`parametric_normal_from_partials`] of the analytic partials
/// `dphi/dt = r (cos t sin f, -sin t, cos t cos f)` and
/// `dphi/df = (R + r sin t) (cos f, 0, -sin f)`, whose cross product
/// `r (R + r sin t) (sin t sin f, cos t, sin t cos f)` points outward. Both seams (`i = stacks`
/// and `j = slices`) are duplicated; there are `2 slices stacks` triangles.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(try_from = "RawTorus")]
pub struct Torus {
    major_radius: f64,
    minor_radius: f64,
    slices: u32,
    stacks: u32,
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a torus table such as { major_radius = 1.0, minor_radius = 0.25 }"
)]
struct RawTorus {
    #[serde(default = "one", deserialize_with = "major_radius")]
    major_radius: f64,
    #[serde(default = "quarter", deserialize_with = "minor_radius")]
    minor_radius: f64,
    #[serde(default = "forty_eight", deserialize_with = "slices_3")]
    slices: u32,
    #[serde(default = "twenty_four", deserialize_with = "stacks_3")]
    stacks: u32,
}

impl TryFrom<RawTorus> for Torus {
    type Error = GeneratorError;
    fn try_from(raw: RawTorus) -> Result<Self, Self::Error> {
        Torus::new(raw.major_radius, raw.minor_radius, raw.slices, raw.stacks)
    }
}

impl Default for Torus {
    fn default() -> Self {
        Torus {
            major_radius: 1.0,
            minor_radius: 0.25,
            slices: 48,
            stacks: 24,
        }
    }
}

impl Torus {
    /// A torus with the given parameters.
    ///
    /// # Errors
    ///
    /// [`GeneratorError`] when a value is outside the ranges documented on [`Torus`].
    pub fn new(
        major_radius: f64,
        minor_radius: f64,
        slices: u32,
        stacks: u32,
    ) -> Result<Self, GeneratorError> {
        check_size("major_radius", major_radius)?;
        check_size("minor_radius", minor_radius)?;
        if minor_radius >= major_radius {
            return Err(GeneratorError::OutOfRange {
                key: "minor_radius",
                value: format!("{minor_radius:?}"),
                expected: format!("a number below major_radius = {major_radius:?} (a ring torus)"),
            });
        }
        check_count("slices", slices, 3)?;
        check_count("stacks", stacks, 3)?;
        let t = Torus {
            major_radius,
            minor_radius,
            slices,
            stacks,
        };
        check_total(
            "torus",
            format!("slices = {slices}, stacks = {stacks}"),
            t.triangle_count(),
        )?;
        Ok(t)
    }

    /// The distance from the axis to the center of the tube.
    #[must_use]
    pub fn major_radius(&self) -> f64 {
        self.major_radius
    }

    /// The radius of the tube.
    #[must_use]
    pub fn minor_radius(&self) -> f64 {
        self.minor_radius
    }

    /// The number of slices around the Y axis.
    #[must_use]
    pub fn slices(&self) -> u32 {
        self.slices
    }

    /// The number of stacks around the tube.
    #[must_use]
    pub fn stacks(&self) -> u32 {
        self.stacks
    }

    /// `2 slices stacks`.
    #[must_use]
    pub fn triangle_count(&self) -> u64 {
        2 * u64::from(self.slices) * u64::from(self.stacks)
    }

    fn build(&self) -> Mesh {
        let (slices, stacks) = (self.slices, self.stacks);
        let (big, small) = (self.major_radius, self.minor_radius);
        let mut mesh = grid(slices, stacks, |i, j| {
            let t = std::f64::consts::TAU * f64::from(i) / f64::from(stacks);
            let f = std::f64::consts::TAU * f64::from(j) / f64::from(slices);
            let ring = big + small * t.sin();
            let p = DVec3::new(ring * f.sin(), small * t.cos(), ring * f.cos());
            let dt = small * DVec3::new(t.cos() * f.sin(), -t.sin(), t.cos() * f.cos());
            let df = ring * DVec3::new(f.cos(), 0.0, -f.sin());
            let outward = DVec3::new(t.sin() * f.sin(), t.cos(), t.sin() * f.cos());
            // ring >= R - r > 0, so the partials are never parallel; the closed form of
            // their direction is only a guard.
            let n = parametric_normal_from_partials(dt.as_vec3(), df.as_vec3())
                .map_or(outward, Vec3::as_dvec3);
            (p, n)
        });
        mesh.triangles = grid_triangles(slices, stacks, 0, stacks, 0, stacks);
        mesh
    }
}

// -------------------------------------------------------------------------- plane ----

/// `plane = { size = 2.0, subdivisions = 1 }`: a square (or rectangle) in the XZ plane at
/// `y = 0`, centered at the origin, facing +Y.
///
/// - `size`: the edge length, a number or `[sx, sz]`; each > 0 and <= 1e30; default 2.0 (the
///   square `[-1, 1]^2`).
/// - `subdivisions`: cells per edge, an integer or `[nx, nz]`; each in `1 ..= 4194304`;
///   default 1.
/// - `2 nx nz` at most [`MAX_GENERATED_TRIANGLES`].
///
/// Vertex `(i, j)`, `i = 0 ..= nz`, `j = 0 ..= nx`, index `i (nx + 1) + j`, is at
/// `(-sx/2 + sx j / nx, 0, -sz/2 + sz i / nz)` with normal +Y. Cell `(i, j)` gives `(a, b, c)`
/// and `(a, c, d)` (as in the [shared layout](self#layout-shared-by-the-curved-generators):
/// `b` is one step in +Z, `d` one step in +X), counter-clockwise seen from +Y; all `(a, b, c)`
/// first, then all `(a, c, d)`. `(nx + 1)(nz + 1)` vertices, `2 nx nz` triangles.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(try_from = "RawPlane")]
pub struct Plane {
    size: [f64; 2],
    subdivisions: [u32; 2],
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a plane table such as { size = 2.0, subdivisions = 1 }"
)]
struct RawPlane {
    #[serde(default = "two_by_two", deserialize_with = "plane_size")]
    size: [f64; 2],
    #[serde(default = "one_by_one", deserialize_with = "plane_subdivisions")]
    subdivisions: [u32; 2],
}

impl TryFrom<RawPlane> for Plane {
    type Error = GeneratorError;
    fn try_from(raw: RawPlane) -> Result<Self, Self::Error> {
        Plane::new(raw.size, raw.subdivisions)
    }
}

impl Default for Plane {
    fn default() -> Self {
        Plane {
            size: [2.0, 2.0],
            subdivisions: [1, 1],
        }
    }
}

impl Plane {
    /// A plane of `size = [sx, sz]` with `subdivisions = [nx, nz]` cells.
    ///
    /// # Errors
    ///
    /// [`GeneratorError`] when a value is outside the ranges documented on [`Plane`].
    pub fn new(size: [f64; 2], subdivisions: [u32; 2]) -> Result<Self, GeneratorError> {
        check_size("size", size[0])?;
        check_size("size", size[1])?;
        check_count("subdivisions", subdivisions[0], 1)?;
        check_count("subdivisions", subdivisions[1], 1)?;
        let p = Plane { size, subdivisions };
        let [nx, nz] = subdivisions;
        check_total(
            "plane",
            format!("subdivisions = [{nx}, {nz}]"),
            p.triangle_count(),
        )?;
        Ok(p)
    }

    /// The edge lengths `[sx, sz]` along X and Z.
    #[must_use]
    pub fn size(&self) -> [f64; 2] {
        self.size
    }

    /// The cell counts `[nx, nz]` along X and Z.
    #[must_use]
    pub fn subdivisions(&self) -> [u32; 2] {
        self.subdivisions
    }

    /// `2 nx nz`.
    #[must_use]
    pub fn triangle_count(&self) -> u64 {
        2 * u64::from(self.subdivisions[0]) * u64::from(self.subdivisions[1])
    }

    fn build(&self) -> Mesh {
        let ([sx, sz], [nx, nz]) = (self.size, self.subdivisions);
        let mut mesh = grid(nx, nz, |i, j| {
            let x = sx * (f64::from(j) / f64::from(nx) - 0.5);
            let z = sz * (f64::from(i) / f64::from(nz) - 0.5);
            (DVec3::new(x, 0.0, z), DVec3::Y)
        });
        mesh.triangles = grid_triangles(nx, nz, 0, nz, 0, nz);
        mesh
    }
}

// --------------------------------------------------------------------------- cube ----

/// `cube = { size = 1.0 }`: an axis-aligned cube centered at the origin.
///
/// - `size`: the edge length, > 0 and <= 1e30; default 1.0.
///
/// 24 vertices, 4 per face in the face order +X, -X, +Y, -Y, +Z, -Z, each with its face's
/// normal; face `k` has the vertices `4k .. 4k + 4` counter-clockwise seen from outside and the
/// triangles `(4k, 4k + 1, 4k + 2)`, `(4k, 4k + 2, 4k + 3)`: 12 triangles.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(try_from = "RawCube")]
pub struct Cube {
    size: f64,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields, expecting = "a cube table such as { size = 1.0 }")]
struct RawCube {
    #[serde(default = "one", deserialize_with = "size")]
    size: f64,
}

impl TryFrom<RawCube> for Cube {
    type Error = GeneratorError;
    fn try_from(raw: RawCube) -> Result<Self, Self::Error> {
        Cube::new(raw.size)
    }
}

impl Default for Cube {
    fn default() -> Self {
        Cube { size: 1.0 }
    }
}

impl Cube {
    /// A cube with edge length `size`.
    ///
    /// # Errors
    ///
    /// [`GeneratorError`] unless `size` is > 0 and <= 1e30.
    pub fn new(size: f64) -> Result<Self, GeneratorError> {
        check_size("size", size)?;
        Ok(Cube { size })
    }

    /// The edge length.
    #[must_use]
    pub fn size(&self) -> f64 {
        self.size
    }

    fn build(&self) -> Mesh {
        let h = self.size / 2.0;
        // (normal, u, w) with u x w = normal: corners n + (-u - w), n + (u - w), n + (u + w),
        // n + (-u + w) run counter-clockwise seen from the side n points to.
        let faces = [
            (DVec3::X, DVec3::Y, DVec3::Z),
            (DVec3::NEG_X, DVec3::Z, DVec3::Y),
            (DVec3::Y, DVec3::Z, DVec3::X),
            (DVec3::NEG_Y, DVec3::X, DVec3::Z),
            (DVec3::Z, DVec3::X, DVec3::Y),
            (DVec3::NEG_Z, DVec3::Y, DVec3::X),
        ];
        let mut mesh = Mesh::default();
        for (k, (n, u, w)) in (0u32..).zip(faces) {
            for (su, sw) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                mesh.positions.push(((n + su * u + sw * w) * h).as_vec3());
                mesh.normals.push(n.as_vec3());
            }
            mesh.triangles
                .extend([[4 * k, 4 * k + 1, 4 * k + 2], [4 * k, 4 * k + 2, 4 * k + 3]]);
        }
        mesh
    }
}

// ----------------------------------------------------------------------- cylinder ----

/// `cylinder = { radius = 0.5, height = 1.0, slices = 32, stacks = 1, caps = true }`: a
/// cylinder along the Y axis, centered at the origin.
///
/// - `radius`: > 0 and <= 1e30; default 0.5.
/// - `height`: > 0 and <= 1e30; default 1.0 (from `y = -0.5` to `y = 0.5`).
/// - `slices` (around the axis): integer in `3 ..= 4194304`; default 32.
/// - `stacks` (along the axis): integer in `1 ..= 4194304`; default 1.
/// - `caps`: whether to close the ends; default true.
/// - `2 slices stacks + 2 slices` (with caps) at most [`MAX_GENERATED_TRIANGLES`].
///
/// The side is the [shared layout](self#layout-shared-by-the-curved-generators) with
/// `s = i / stacks`, `f = 2 pi j / slices`:
/// `phi(s, f) = (r sin f, h (1/2 - s), r cos f)`, top row first; its normal is
/// [`parametric_normal_from_partials`] of `dphi/ds = (0, -h, 0)` and
/// `dphi/df = r (cos f, 0, -sin f)`, which is the outward radial `(sin f, 0, cos f)`.
/// `2 slices stacks` side triangles.
///
/// With `caps`, after the side vertices come the top cap (its center, then `slices` rim
/// vertices `(r sin f, h/2, r cos f)`, `j = 0 .. slices`, all with normal +Y) and the bottom
/// cap (likewise at `-h/2`, normal -Y), each a fan of `slices` triangles from its center,
/// counter-clockwise seen from outside: top `(center, rim j, rim j+1)`, bottom
/// `(center, rim j+1, rim j)`. The cap rims are separate vertices from the side's, so the edge
/// stays sharp.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(try_from = "RawCylinder")]
pub struct Cylinder {
    radius: f64,
    height: f64,
    slices: u32,
    stacks: u32,
    caps: bool,
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a cylinder table such as { radius = 0.5, height = 1.0 }"
)]
struct RawCylinder {
    #[serde(default = "half", deserialize_with = "radius")]
    radius: f64,
    #[serde(default = "one", deserialize_with = "height")]
    height: f64,
    #[serde(default = "thirty_two", deserialize_with = "slices_3")]
    slices: u32,
    #[serde(default = "one_count", deserialize_with = "stacks_1")]
    stacks: u32,
    #[serde(default = "yes", deserialize_with = "caps")]
    caps: bool,
}

impl TryFrom<RawCylinder> for Cylinder {
    type Error = GeneratorError;
    fn try_from(raw: RawCylinder) -> Result<Self, Self::Error> {
        Cylinder::new(raw.radius, raw.height, raw.slices, raw.stacks, raw.caps)
    }
}

impl Default for Cylinder {
    fn default() -> Self {
        Cylinder {
            radius: 0.5,
            height: 1.0,
            slices: 32,
            stacks: 1,
            caps: true,
        }
    }
}

impl Cylinder {
    /// A cylinder with the given parameters.
    ///
    /// # Errors
    ///
    /// [`GeneratorError`] when a value is outside the ranges documented on [`Cylinder`].
    pub fn new(
        radius: f64,
        height: f64,
        slices: u32,
        stacks: u32,
        caps: bool,
    ) -> Result<Self, GeneratorError> {
        check_size("radius", radius)?;
        check_size("height", height)?;
        check_count("slices", slices, 3)?;
        check_count("stacks", stacks, 1)?;
        let c = Cylinder {
            radius,
            height,
            slices,
            stacks,
            caps,
        };
        check_total(
            "cylinder",
            format!("slices = {slices}, stacks = {stacks}, caps = {caps}"),
            c.triangle_count(),
        )?;
        Ok(c)
    }

    /// The radius.
    #[must_use]
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The height along Y.
    #[must_use]
    pub fn height(&self) -> f64 {
        self.height
    }

    /// The number of slices around the axis.
    #[must_use]
    pub fn slices(&self) -> u32 {
        self.slices
    }

    /// The number of stacks along the axis.
    #[must_use]
    pub fn stacks(&self) -> u32 {
        self.stacks
    }

    /// Whether the ends are closed.
    #[must_use]
    pub fn caps(&self) -> bool {
        self.caps
    }

    /// `2 slices stacks`, plus `2 slices` with caps.
    #[must_use]
    pub fn triangle_count(&self) -> u64 {
        let side = 2 * u64::from(self.slices) * u64::from(self.stacks);
        side + if self.caps {
            2 * u64::from(self.slices)
        } else {
            0
        }
    }

    fn build(&self) -> Mesh {
        let (slices, stacks, r, h) = (self.slices, self.stacks, self.radius, self.height);
        let angle = |j: u32| std::f64::consts::TAU * f64::from(j) / f64::from(slices);
        let mut mesh = grid(slices, stacks, |i, j| {
            let (s, f) = (f64::from(i) / f64::from(stacks), angle(j));
            let p = DVec3::new(r * f.sin(), h * (0.5 - s), r * f.cos());
            let ds = DVec3::new(0.0, -h, 0.0);
            let df = r * DVec3::new(f.cos(), 0.0, -f.sin());
            let radial = DVec3::new(f.sin(), 0.0, f.cos());
            let n = parametric_normal_from_partials(ds.as_vec3(), df.as_vec3())
                .map_or(radial, Vec3::as_dvec3);
            (p, n)
        });
        mesh.triangles = grid_triangles(slices, stacks, 0, stacks, 0, stacks);
        if self.caps {
            for (y, n) in [(h / 2.0, DVec3::Y), (-h / 2.0, DVec3::NEG_Y)] {
                let center = mesh.positions.len() as u32; // < 3 * MAX_GENERATED_TRIANGLES
                mesh.positions.push(DVec3::new(0.0, y, 0.0).as_vec3());
                mesh.normals.push(n.as_vec3());
                for j in 0..slices {
                    let f = angle(j);
                    mesh.positions
                        .push(DVec3::new(r * f.sin(), y, r * f.cos()).as_vec3());
                    mesh.normals.push(n.as_vec3());
                }
                let rim = |j: u32| center + 1 + j % slices;
                for j in 0..slices {
                    mesh.triangles.push(if n.y > 0.0 {
                        [center, rim(j), rim(j + 1)]
                    } else {
                        [center, rim(j + 1), rim(j)]
                    });
                }
            }
        }
        mesh
    }
}

// ------------------------------------------------------------------ shared layout ----

/// The `(rows + 1) x (columns + 1)` vertex grid `(i, j)`, index `i (columns + 1) + j`, with
/// position and (not necessarily unit) normal from `at(i, j)`, rounded to f32; normals are
/// normalized in f64 first. The triangles are left empty.
fn grid(columns: u32, rows: u32, at: impl Fn(u32, u32) -> (DVec3, DVec3)) -> Mesh {
    let count = (rows as usize + 1) * (columns as usize + 1);
    let mut mesh = Mesh {
        positions: Vec::with_capacity(count),
        normals: Vec::with_capacity(count),
        triangles: Vec::new(),
        origin: None,
    };
    for i in 0..=rows {
        for j in 0..=columns {
            let (p, n) = at(i, j);
            mesh.positions.push(p.as_vec3());
            mesh.normals.push(n.normalize_or(DVec3::Y).as_vec3());
        }
    }
    mesh
}

/// The grid's triangles: `(a, b, c)` for rows `abc_from .. abc_to`, then `(a, c, d)` for rows
/// `acd_from .. acd_to`, each row by row and column by column, with `a = (i, j)`,
/// `b = (i + 1, j)`, `c = (i + 1, j + 1)`, `d = (i, j + 1)`.
fn grid_triangles(
    columns: u32,
    rows: u32,
    abc_from: u32,
    abc_to: u32,
    acd_from: u32,
    acd_to: u32,
) -> Vec<[u32; 3]> {
    debug_assert!(abc_to <= rows && acd_to <= rows);
    let id = |i: u32, j: u32| i * (columns + 1) + j;
    let count = (abc_to - abc_from) as usize * columns as usize
        + (acd_to - acd_from) as usize * columns as usize;
    let mut out = Vec::with_capacity(count);
    for i in abc_from..abc_to {
        out.extend((0..columns).map(|j| [id(i, j), id(i + 1, j), id(i + 1, j + 1)]));
    }
    for i in acd_from..acd_to {
        out.extend((0..columns).map(|j| [id(i, j), id(i + 1, j + 1), id(i, j + 1)]));
    }
    out
}

// ------------------------------------------------------------------- validation ----

/// The largest radius, size or height: every coordinate a generator makes (at most twice
/// this) stays far inside the f32 range, as [`Mesh::validate`] requires.
const MAX_SIZE: f64 = 1e30;

fn check_size(key: &'static str, value: f64) -> Result<(), GeneratorError> {
    // NaN fails both comparisons.
    if value > 0.0 && value <= MAX_SIZE {
        Ok(())
    } else {
        Err(GeneratorError::OutOfRange {
            key,
            value: format!("{value:?}"),
            expected: format!("a finite number > 0 and <= {MAX_SIZE:e}"),
        })
    }
}

fn check_count(key: &'static str, value: u32, min: u32) -> Result<(), GeneratorError> {
    if (min..=MAX_SEGMENTS).contains(&value) {
        Ok(())
    } else {
        Err(count_error(key, value.to_string(), min))
    }
}

fn count_error(key: &'static str, value: String, min: u32) -> GeneratorError {
    GeneratorError::OutOfRange {
        key,
        value,
        expected: format!("an integer in {min}..={MAX_SEGMENTS}"),
    }
}

fn check_total(
    generator: &'static str,
    counts: String,
    triangles: u64,
) -> Result<(), GeneratorError> {
    if triangles <= MAX_GENERATED_TRIANGLES {
        Ok(())
    } else {
        Err(GeneratorError::TooManyTriangles {
            generator,
            counts,
            triangles,
            max: MAX_GENERATED_TRIANGLES,
        })
    }
}

// ------------------------------------------------------- serde: defaults and fields ----

fn one() -> f64 {
    1.0
}
fn half() -> f64 {
    0.5
}
fn quarter() -> f64 {
    0.25
}
fn one_count() -> u32 {
    1
}
fn sixteen() -> u32 {
    16
}
fn twenty_four() -> u32 {
    24
}
fn thirty_two() -> u32 {
    32
}
fn forty_eight() -> u32 {
    48
}
fn two_by_two() -> [f64; 2] {
    [2.0, 2.0]
}
fn one_by_one() -> [u32; 2] {
    [1, 1]
}
fn yes() -> bool {
    true
}

fn radius<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    d.deserialize_any(SizeVisitor("radius"))
}
fn major_radius<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    d.deserialize_any(SizeVisitor("major_radius"))
}
fn minor_radius<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    d.deserialize_any(SizeVisitor("minor_radius"))
}
fn height<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    d.deserialize_any(SizeVisitor("height"))
}
fn size<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    d.deserialize_any(SizeVisitor("size"))
}
fn slices_3<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    d.deserialize_any(CountVisitor("slices", 3))
}
fn stacks_1<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    d.deserialize_any(CountVisitor("stacks", 1))
}
fn stacks_2<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    d.deserialize_any(CountVisitor("stacks", 2))
}
fn stacks_3<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    d.deserialize_any(CountVisitor("stacks", 3))
}
fn plane_size<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    d.deserialize_any(PairVisitor(SizeVisitor("size")))
}
fn plane_subdivisions<'de, D: Deserializer<'de>>(d: D) -> Result<[u32; 2], D::Error> {
    d.deserialize_any(PairVisitor(CountVisitor("subdivisions", 1)))
}

fn caps<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    d.deserialize_any(BoolVisitor("caps"))
}

/// Accepts a TOML boolean, naming `self.0` in errors.
struct BoolVisitor(&'static str);

impl Visitor<'_> for BoolVisitor {
    type Value = bool;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "true or false for `{}`", self.0)
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<bool, E> {
        Ok(v)
    }
}

/// Accepts a TOML integer or float that is finite and > 0, naming `self.0` in errors.
#[derive(Clone, Copy)]
struct SizeVisitor(&'static str);

impl<'de> Visitor<'de> for SizeVisitor {
    type Value = f64;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "a finite number > 0 and <= {MAX_SIZE:e} for `{}`",
            self.0
        )
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        check_size(self.0, v).map(|()| v).map_err(E::custom)
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        self.visit_f64(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        self.visit_f64(v as f64)
    }
}

/// Accepts a TOML integer in `self.1 ..= MAX_SEGMENTS`, naming `self.0` in errors.
#[derive(Clone, Copy)]
struct CountVisitor(&'static str, u32);

impl<'de> Visitor<'de> for CountVisitor {
    type Value = u32;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "an integer in {}..={MAX_SEGMENTS} for `{}`",
            self.1, self.0
        )
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<u32, E> {
        match u32::try_from(v) {
            Ok(n) => check_count(self.0, n, self.1)
                .map(|()| n)
                .map_err(E::custom),
            Err(_) => Err(E::custom(count_error(self.0, v.to_string(), self.1))),
        }
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<u32, E> {
        match u32::try_from(v) {
            Ok(n) => check_count(self.0, n, self.1)
                .map(|()| n)
                .map_err(E::custom),
            Err(_) => Err(E::custom(count_error(self.0, v.to_string(), self.1))),
        }
    }
}

/// Accepts one value for both components, or an array of exactly two, each checked by the
/// inner visitor.
struct PairVisitor<V>(V);

impl<'de, V> Visitor<'de> for PairVisitor<V>
where
    V: Visitor<'de> + Copy,
    V::Value: Copy,
{
    type Value = [V::Value; 2];

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        self.0.expecting(f)?;
        f.write_str(", or an array of two of them")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        self.0.visit_f64(v).map(|x| [x, x])
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        self.0.visit_i64(v).map(|x| [x, x])
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        self.0.visit_u64(v).map(|x| [x, x])
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let first = seq
            .next_element_seed(Seed(self.0))?
            .ok_or_else(|| de::Error::invalid_length(0, &self))?;
        let second = seq
            .next_element_seed(Seed(self.0))?
            .ok_or_else(|| de::Error::invalid_length(1, &self))?;
        if seq.next_element::<de::IgnoredAny>()?.is_some() {
            return Err(de::Error::invalid_length(3, &self));
        }
        Ok([first, second])
    }
}

/// Deserializes one element with visitor `V`.
struct Seed<V>(V);

impl<'de, V: Visitor<'de>> de::DeserializeSeed<'de> for Seed<V> {
    type Value = V::Value;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<V::Value, D::Error> {
        d.deserialize_any(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::normals::triangle_normal;
    use std::f64::consts::{PI, TAU};

    fn corners(mesh: &Mesh, t: [u32; 3]) -> [Vec3; 3] {
        t.map(|i| mesh.positions[i as usize])
    }

    fn total_area(mesh: &Mesh) -> f64 {
        mesh.triangles
            .iter()
            .map(|&t| {
                let [a, b, c] = corners(mesh, t).map(Vec3::as_dvec3);
                (b - a).cross(c - a).length() / 2.0
            })
            .sum()
    }

    #[test]
    fn sphere_has_the_spec_layout() {
        let (slices, stacks, r) = (4u32, 3u32, 2.0);
        let mesh = Sphere::new(r, slices, stacks).unwrap().build();
        assert_eq!(mesh.validate(), Ok(()));
        assert_eq!(mesh.positions.len(), 4 * 5);
        // slices (2 stacks - 2) = 4 * 4.
        assert_eq!(mesh.triangle_count(), 16);
        // First the (a, b, c) of rows 0 and 1, then the (a, c, d) of rows 1 and 2; vertex
        // (i, j) is i * 5 + j.
        assert_eq!(&mesh.triangles[..3], &[[0, 5, 6], [1, 6, 7], [2, 7, 8]]);
        assert_eq!(mesh.triangles[4], [5, 10, 11]);
        assert_eq!(mesh.triangles[8], [5, 11, 6]);
        assert_eq!(mesh.triangles[15], [13, 19, 14]);
        // Vertex (1, 1): t = pi/3, f = pi/2 -> r (sin t, cos t, 0).
        let p = mesh.positions[6];
        let expected = Vec3::new(2.0 * (PI / 3.0).sin() as f32, 1.0, 0.0);
        assert!((p - expected).length() < 1e-6, "{p}");
        // Poles and seam.
        assert!((mesh.positions[0] - Vec3::new(0.0, 2.0, 0.0)).length() < 1e-6);
        assert!((mesh.positions[19] - Vec3::new(0.0, -2.0, 0.0)).length() < 1e-6);
        assert!((mesh.positions[5] - mesh.positions[9]).length() < 1e-6);
        assert_eq!(mesh.normals[0], Vec3::Y);
    }

    #[test]
    fn sphere_counts_match_the_formula_and_the_harness() {
        // The perf scenes' spheres: 28 spheres + a 2-triangle quad (README of the harness).
        let s = Sphere::new(1.0, 60, 31).unwrap();
        assert_eq!(28 * s.triangle_count() + 2, 100_802);
        let s = Sphere::new(1.0, 18, 11).unwrap();
        assert_eq!(28 * s.triangle_count() + 2, 10_082);
        let default = Generator::Sphere(Sphere::default());
        assert_eq!(default.triangle_count(), 32 * 30);
        for mode in [NormalsMode::Auto, NormalsMode::Smooth, NormalsMode::Flat] {
            assert_eq!(default.build(mode).triangle_count(), 960);
        }
    }

    #[test]
    fn sphere_is_counter_clockwise_from_outside_with_du_cross_dv_normals() {
        let (slices, stacks, r) = (7u32, 5u32, 1.5);
        let mesh = Sphere::new(r, slices, stacks).unwrap().build();
        for &t in &mesh.triangles {
            let [a, b, c] = corners(&mesh, t);
            let n = triangle_normal(a, b, c).expect("no degenerate triangle at the poles");
            assert!(n.dot((a + b + c) / 3.0) > 0.0, "{t:?} faces inward");
        }
        for i in 0..=stacks {
            for j in 0..=slices {
                let k = (i * (slices + 1) + j) as usize;
                let (t, f) = (
                    PI * f64::from(i) / f64::from(stacks),
                    TAU * f64::from(j) / 7.0,
                );
                let dt = r * DVec3::new(t.cos() * f.sin(), -t.sin(), t.cos() * f.cos());
                let df = r * DVec3::new(t.sin() * f.cos(), 0.0, -t.sin() * f.sin());
                let n = mesh.normals[k];
                assert!((n - mesh.positions[k] / r as f32).length() < 1e-6);
                // At the poles df vanishes (in f64 at the south pole only nearly: sin(pi) is
                // 1e-16, and du x dv still has the right direction there).
                let expected = parametric_normal_from_partials(dt.as_vec3(), df.as_vec3());
                assert!(expected.is_some() || i == 0 || i == stacks, "({i}, {j})");
                if let Some(expected) = expected {
                    assert!((n - expected).length() < 1e-6, "({i}, {j}): {n} {expected}");
                }
            }
        }
    }

    #[test]
    fn torus_is_outward_counter_clockwise_and_its_normals_point_away_from_the_tube() {
        let (big, small) = (1.0f32, 0.25f32);
        let torus = Torus::new(f64::from(big), f64::from(small), 12, 8).unwrap();
        let mesh = torus.build();
        assert_eq!(mesh.validate(), Ok(()));
        assert_eq!(mesh.positions.len(), 13 * 9);
        assert_eq!(mesh.triangle_count(), 2 * 12 * 8);
        assert_eq!(Generator::Torus(torus).triangle_count(), 192);
        let tube_center = |p: Vec3| Vec3::new(p.x, 0.0, p.z).normalize() * big;
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            assert!(((*p - tube_center(*p)).length() - small).abs() < 1e-6);
            assert!(
                (*n - (*p - tube_center(*p)) / small).length() < 1e-5,
                "{p} {n}"
            );
        }
        for &t in &mesh.triangles {
            let [a, b, c] = corners(&mesh, t);
            let g = (a + b + c) / 3.0;
            let n = triangle_normal(a, b, c).unwrap();
            assert!(n.dot(g - tube_center(g)) > 0.0, "{t:?} faces into the tube");
        }
        // Vertex (0, 0) is the top of the tube at f = 0: (0, r, R).
        assert!((mesh.positions[0] - Vec3::new(0.0, small, big)).length() < 1e-6);
        assert_eq!(mesh.normals[0], Vec3::Y);
        // The area approaches 4 pi^2 R r from below.
        let fine = Torus::new(1.0, 0.25, 200, 100).unwrap().build();
        let exact = 4.0 * PI * PI * 0.25;
        let area = total_area(&fine);
        assert!(area < exact && area > 0.999 * exact, "{area} vs {exact}");
    }

    #[test]
    fn plane_is_a_subdivided_rectangle_facing_up() {
        let plane = Plane::new([3.0, 1.0], [3, 2]).unwrap();
        let mesh = plane.build();
        assert_eq!(mesh.validate(), Ok(()));
        assert_eq!(mesh.positions.len(), 4 * 3);
        assert_eq!(mesh.triangle_count(), 2 * 3 * 2);
        assert_eq!(Generator::Plane(plane).triangle_count(), 12);
        assert_eq!(mesh.positions[0], Vec3::new(-1.5, 0.0, -0.5));
        assert_eq!(mesh.positions[1], Vec3::new(-0.5, 0.0, -0.5));
        assert_eq!(mesh.positions[4], Vec3::new(-1.5, 0.0, 0.0));
        assert_eq!(mesh.positions[11], Vec3::new(1.5, 0.0, 0.5));
        assert_eq!(mesh.triangles[0], [0, 4, 5]);
        assert_eq!(mesh.triangles[6], [0, 5, 1]);
        assert!(mesh.normals.iter().all(|&n| n == Vec3::Y));
        for &t in &mesh.triangles {
            let [a, b, c] = corners(&mesh, t);
            assert_eq!(triangle_normal(a, b, c), Some(Vec3::Y), "{t:?}");
        }
        assert!((total_area(&mesh) - 3.0).abs() < 1e-9);
        // The default is the harness's quad: [-1, 1]^2, 2 triangles.
        let quad = Plane::default().build();
        assert_eq!(quad.triangle_count(), 2);
        assert_eq!(quad.positions[3], Vec3::new(1.0, 0.0, 1.0));
    }

    #[test]
    fn cube_has_six_outward_faces() {
        let mesh = Cube::new(2.0).unwrap().build();
        assert_eq!(mesh.validate(), Ok(()));
        assert_eq!(mesh.positions.len(), 24);
        assert_eq!(mesh.triangle_count(), 12);
        assert!(mesh.positions.iter().all(|p| p.abs() == Vec3::ONE));
        for &t in &mesh.triangles {
            let [a, b, c] = corners(&mesh, t);
            let n = triangle_normal(a, b, c).unwrap();
            assert!(t.iter().all(|&i| mesh.normals[i as usize] == n), "{t:?}");
            // Outward: the face normal is the direction of the face's center.
            assert_eq!((a + b + c - n * 3.0).dot(n), 0.0, "{t:?}");
        }
        let mut seen: Vec<Vec3> = mesh.normals.clone();
        seen.dedup();
        assert_eq!(
            seen,
            vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z]
        );
        assert!((total_area(&mesh) - 24.0).abs() < 1e-9);
    }

    #[test]
    fn cylinder_side_is_radial_and_caps_face_up_and_down() {
        let (r, h, slices, stacks) = (0.5f32, 2.0f32, 6u32, 2u32);
        let cyl = Cylinder::new(f64::from(r), f64::from(h), slices, stacks, true).unwrap();
        let mesh = cyl.build();
        assert_eq!(mesh.validate(), Ok(()));
        assert_eq!(mesh.triangle_count(), 2 * 6 * 2 + 2 * 6);
        assert_eq!(Generator::Cylinder(cyl).triangle_count(), 36);
        assert_eq!(mesh.positions.len(), 7 * 3 + 2 * 7);
        let side = (slices + 1) * (stacks + 1);
        for (k, (p, n)) in mesh.positions.iter().zip(&mesh.normals).enumerate() {
            assert!(p.y.abs() <= h / 2.0);
            if (k as u32) < side {
                let radial = Vec3::new(p.x, 0.0, p.z) / r;
                assert!((*n - radial).length() < 1e-6, "{k}: {n} vs {radial}");
            } else {
                assert_eq!(*n, Vec3::Y * p.y.signum());
                assert_eq!(p.y.abs(), h / 2.0);
            }
        }
        let mut cap_area = 0.0;
        for &t in &mesh.triangles {
            let [a, b, c] = corners(&mesh, t);
            let n = triangle_normal(a, b, c).unwrap();
            // A side triangle spans 60 degrees: its normal is within 60 degrees of each
            // vertex normal (0.5 = cos 60); a reversed one would be opposite.
            for &i in &t {
                assert!(
                    n.dot(mesh.normals[i as usize]) > 0.5,
                    "{t:?} runs the wrong way"
                );
            }
            if t[0] >= side {
                cap_area += f64::from((b - a).cross(c - a).length()) / 2.0;
            }
        }
        // Two regular hexagons of circumradius r: 2 * (6/2) r^2 sin(60 deg).
        let expected = 2.0 * 3.0 * 0.25 * (PI / 3.0).sin();
        assert!((cap_area - expected).abs() < 1e-6);
        let open = Cylinder::new(0.5, 1.0, 5, 1, false).unwrap();
        assert_eq!(open.build().triangle_count(), 10);
        assert_eq!(open.triangle_count(), 10);
    }

    #[test]
    fn flat_mode_flattens_the_analytic_mesh() {
        for g in [
            Generator::Sphere(Sphere::new(1.0, 5, 4).unwrap()),
            Generator::Torus(Torus::default()),
            Generator::Plane(Plane::default()),
            Generator::Cube(Cube::default()),
            Generator::Cylinder(Cylinder::default()),
        ] {
            let smooth = g.build(NormalsMode::Smooth);
            assert_eq!(g.build(NormalsMode::Auto), smooth);
            let flat = g.build(NormalsMode::Flat);
            assert_eq!(flat, smooth.flatten());
            assert_eq!(flat.triangle_count() as u64, g.triangle_count());
            assert_eq!(flat.positions.len(), 3 * flat.triangle_count());
            assert_eq!(flat.validate(), Ok(()));
        }
    }

    #[test]
    fn constructors_reject_bad_values() {
        assert!(Sphere::new(0.0, 32, 16).is_err());
        assert!(Sphere::new(f64::NAN, 32, 16).is_err());
        assert!(Sphere::new(1.0, 2, 16).is_err());
        assert!(Sphere::new(1.0, 3, 1).is_err());
        assert!(Sphere::new(1e31, 3, 2).is_err());
        let e = Sphere::new(1.0, 4000, 1002).unwrap_err();
        assert_eq!(
            e,
            GeneratorError::TooManyTriangles {
                generator: "sphere",
                counts: "slices = 4000, stacks = 1002".into(),
                triangles: 4000 * 2002,
                max: MAX_GENERATED_TRIANGLES,
            }
        );
        // Exactly at the limit is fine: 4000 * (2 * 1001 - 2) = 8e6.
        assert_eq!(
            Sphere::new(1.0, 4000, 1001).unwrap().triangle_count(),
            8_000_000
        );
        assert!(Torus::new(1.0, 1.0, 8, 8).is_err());
        assert!(Torus::new(1.0, 0.0, 8, 8).is_err());
        assert!(Plane::new([1.0, -1.0], [1, 1]).is_err());
        assert!(Plane::new([1.0, 1.0], [0, 1]).is_err());
        assert!(Plane::new([1.0, 1.0], [2000, 2001]).is_err());
        assert!(Cube::new(f64::INFINITY).is_err());
        assert!(Cylinder::new(1.0, 1.0, 3, 0, true).is_err());
        assert!(Cylinder::new(1.0, 1.0, MAX_SEGMENTS, MAX_SEGMENTS, true).is_err());
    }
}
