//! Surfaces from formulas: `mesh = { parametric = { ... } }`, `mesh = { implicit = { ... } }`
//! and the named surfaces built on them (`klein_bottle`, `mobius`, `torus_knot`,
//! `superellipsoid`, `heart`, `gyroid`), lit with their exact normals.
//!
//! This sits beside the built-in generators ([`super::mesh::generators`]): it turns a table
//! of the scene file into one [`Mesh`] whose normals are the surface's own, computed from the
//! formula's symbolic derivatives ([`expr`]) rather than from the triangles:
//!
//! - [`parametric`]: `du x dv` on a regular `(u, v)` grid, poles and seams welded;
//! - [`implicit`]: marching tetrahedra over a box, vertices refined onto `f = 0` along the
//!   gradient, normal `grad f`;
//! - [`named`]: the named surfaces' formulas and defaults.
//!
//! Each mesh records where its normals came from ([`super::mesh::NormalOrigin`]), for `specula explain`.
//! Formulas are checked while the scene is read (a malformed formula or an unknown name is
//! reported at its place, with the character position in the formula); what only building
//! can find (a value that is not finite, an `f` that does not change sign in its box, a mesh
//! over the triangle limit) is a [`FormulaError`] naming the key.
//!
//! The expression front end is specula's own rather than a crate's: `exmex` (the one
//! permissively licensed crate that differentiates symbolically) has no derivative for `abs`,
//! `min` or `max`, and differentiates `a^2` through `ln a`, which is NaN for `a < 0`; the
//! superellipsoid needs all of these. The evaluator runs one compiled program over a row of
//! samples, which keeps 2.1 M samples under the time budget (`BENCHMARKS.md`).

pub mod expr;
mod values;
pub mod parametric;
pub mod implicit;
pub mod named;

use serde::de::{self, MapAccess};

pub use self::expr::FormulaError;
pub use self::implicit::Implicit;
use self::named::Formulas;
pub use self::parametric::Parametric;
pub use self::values::MAX_RESOLUTION;
use self::values::{Bounds, Range, Resolution, Segments, Text, parse_formula};
use super::mesh::{Mesh, NormalsMode};

/// The keys of a `mesh` table that are formula surfaces: the two general forms, then the
/// named surfaces ([`NAMED`]).
pub const KEYS: [&str; 8] = [
    "parametric",
    "implicit",
    "klein_bottle",
    "mobius",
    "torus_knot",
    "superellipsoid",
    "heart",
    "gyroid",
];

/// The named surfaces, each a set of formulas with parameters (`named::read`).
pub const NAMED: &[&str] = KEYS.split_at(2).1;

/// A surface given by formulas: the value of `mesh.parametric`, `mesh.implicit` or a named
/// surface's key.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// The key it was written with (`parametric`, `gyroid`, ...).
    pub key: &'static str,
    /// Its formulas.
    pub shape: Shape,
}

/// A parametric or an implicit surface.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// `(x, y, z) = phi(u, v)`.
    Parametric(Parametric),
    /// `f(x, y, z) = 0`.
    Implicit(Implicit),
}

impl Surface {
    /// Reads the value of `mesh.KEY` when `key` names a formula surface; `Ok(None)` otherwise.
    ///
    /// # Errors
    ///
    /// The deserializer's error for a bad table (an unknown key, a malformed formula, a value
    /// out of range), raised at the value's place.
    pub fn from_map<'de, M: MapAccess<'de>>(
        key: &str,
        map: &mut M,
    ) -> Result<Option<Surface>, M::Error> {
        let Some(&key) = KEYS.iter().find(|&&k| k == key) else {
            return Ok(None);
        };
        let shape = match key {
            "parametric" => Shape::Parametric(map.next_value::<RawParametric>()?.into()),
            "implicit" => Shape::Implicit(map.next_value::<RawImplicit>()?.into()),
            other => {
                let (formulas, counts) = named::read(other, map)?;
                let parse = |text: &str, implicit: bool| {
                    parse_formula(text, implicit).map_err(de::Error::custom)
                };
                match formulas {
                    Formulas::Parametric([x, y, z], u, v) => Shape::Parametric(Parametric {
                        xyz: [parse(&x, false)?, parse(&y, false)?, parse(&z, false)?],
                        u,
                        v,
                        segments: counts,
                    }),
                    Formulas::Implicit(f, bounds) => Shape::Implicit(Implicit {
                        f: parse(&f, true)?,
                        bounds,
                        resolution: counts[0],
                    }),
                }
            }
        };
        Ok(Some(Surface { key, shape }))
    }

    /// The mesh: the formula's normals, or with [`NormalsMode::Flat`] that mesh
    /// [flattened](Mesh::flatten).
    ///
    /// # Errors
    ///
    /// [`FormulaError`] as documented on [`Parametric::build`] and [`Implicit::build`].
    pub fn build(&self, mode: NormalsMode) -> Result<Mesh, FormulaError> {
        let mesh = match &self.shape {
            Shape::Parametric(p) => p.build()?,
            Shape::Implicit(i) => i.build()?,
        };
        Ok(match mode {
            NormalsMode::Auto | NormalsMode::Smooth => mesh,
            NormalsMode::Flat => mesh.flatten(),
        })
    }
}

// ----------------------------------------------------------------- the scene keys ----

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a parametric table such as { x = \"cos(u)\", y = \"sin(u)\", z = \"v\", u = [0.0, 6.2832], v = [0.0, 1.0], segments = [64, 8] }"
)]
struct RawParametric {
    x: Text<false>,
    y: Text<false>,
    z: Text<false>,
    #[serde(default = "unit_range")]
    u: Range,
    #[serde(default = "unit_range")]
    v: Range,
    #[serde(default = "default_segments")]
    segments: Segments,
}

impl From<RawParametric> for Parametric {
    fn from(raw: RawParametric) -> Self {
        Parametric {
            xyz: [raw.x.0, raw.y.0, raw.z.0],
            u: raw.u.0,
            v: raw.v.0,
            segments: raw.segments.0,
        }
    }
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "an implicit table such as { f = \"x^2 + y^2 + z^2 - 1\", bounds = [[-1.3, -1.3, -1.3], [1.3, 1.3, 1.3]], resolution = 64 }"
)]
struct RawImplicit {
    f: Text<true>,
    #[serde(default = "default_bounds")]
    bounds: Bounds,
    #[serde(default = "default_resolution")]
    resolution: Resolution,
}

impl From<RawImplicit> for Implicit {
    fn from(raw: RawImplicit) -> Self {
        Implicit {
            f: raw.f.0,
            bounds: raw.bounds.0,
            resolution: raw.resolution.0,
        }
    }
}

fn unit_range() -> Range {
    Range([0.0, 1.0])
}
fn default_segments() -> Segments {
    Segments([64, 64])
}
fn default_bounds() -> Bounds {
    Bounds([[-1.0; 3], [1.0; 3]])
}
fn default_resolution() -> Resolution {
    Resolution(64)
}
