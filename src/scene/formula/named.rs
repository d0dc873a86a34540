//! The named surfaces: each is a parametric or implicit surface whose formulas are written
//! here, with its parameters substituted (in parentheses) into them. `docs/scene.md` shows
//! the same formulas and defaults.
//!
//! Orientation: the closed orientable ones (`torus_knot`, `superellipsoid`, `heart`) have
//! outward normals; `klein_bottle` and `mobius` have one side, and `gyroid` separates two
//! congruent labyrinths (its normal points toward `f > 0`).

use serde::de::{self, MapAccess};

use super::values::{Count, Real, Resolution, check_segments};

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a klein_bottle table such as { radius = 2.0, segments = [96, 48] }"
)]
struct Klein {
    radius: Option<Real>,
    segments: Option<[Count; 2]>,
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a mobius table such as { radius = 1.0, width = 0.8, segments = [96, 8] }"
)]
struct Mobius {
    radius: Option<Real>,
    width: Option<Real>,
    segments: Option<[Count; 2]>,
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a torus_knot table such as { p = 2, q = 3, radius = 1.0, tube = 0.15, segments = [16, 256] }"
)]
struct Knot {
    p: Option<Count>,
    q: Option<Count>,
    radius: Option<Real>,
    tube: Option<Real>,
    segments: Option<[Count; 2]>,
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a superellipsoid table such as { e1 = 0.5, e2 = 0.5, resolution = 64 }"
)]
struct Superellipsoid {
    e1: Option<Real>,
    e2: Option<Real>,
    resolution: Option<Resolution>,
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a heart table such as { resolution = 64 }"
)]
struct Heart {
    resolution: Option<Resolution>,
}

#[derive(serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a gyroid table such as { periods = 1.0, resolution = 64 }"
)]
struct Gyroid {
    periods: Option<Real>,
    resolution: Option<Resolution>,
}

/// A parameter's value or default, checked against `ok`.
fn param<E: de::Error>(
    key: &str,
    value: Option<Real>,
    default: f64,
    ok: impl Fn(f64) -> bool,
    expected: &str,
) -> Result<f64, E> {
    let v = value.map_or(default, |r| r.0);
    if ok(v) {
        Ok(v)
    } else {
        Err(E::custom(format!(
            "`{key}` = {v} is out of range: expected {expected}"
        )))
    }
}

fn segments<E: de::Error>(
    surface: &str,
    value: Option<[Count; 2]>,
    default: [u32; 2],
) -> Result<[u32; 2], E> {
    check_segments(value.map_or(default, |[a, b]| [a.0, b.0]))
        .map_err(|m| E::custom(format!("`{surface}.segments` = {m}")))
}

/// The formulas of a surface, as `(x, y, z)` or `(f)` texts.
pub enum Formulas {
    /// `x, y, z` in `u, v`, with the ranges.
    Parametric([String; 3], [f64; 2], [f64; 2]),
    /// `f` in `x, y, z`, with the box.
    Implicit(String, [[f64; 3]; 2]),
}

/// Reads the table of named surface `key` (a named surface's key): its
/// formulas and its counts (`segments`, or `[resolution, 0]`).
pub(super) fn read<'de, M: MapAccess<'de>>(
    key: &str,
    map: &mut M,
) -> Result<(Formulas, [u32; 2]), M::Error> {
    let (formulas, counts) = match key {
        "klein_bottle" => {
            let t: Klein = map.next_value()?;
            let r = param(
                "klein_bottle.radius",
                t.radius,
                2.0,
                |r| r > 1.0 && r <= 1e6,
                "a number > 1",
            )?;
            (klein_bottle(r), segments(key, t.segments, [96, 48])?)
        }
        "mobius" => {
            let t: Mobius = map.next_value()?;
            let r = param(
                "mobius.radius",
                t.radius,
                1.0,
                |r| r > 0.0 && r <= 1e6,
                "a number > 0",
            )?;
            let w = param(
                "mobius.width",
                t.width,
                0.8,
                |w| w > 0.0 && w < 2.0 * r,
                "0 < width < 2 radius",
            )?;
            (mobius(r, w), segments(key, t.segments, [96, 8])?)
        }
        "torus_knot" => {
            let t: Knot = map.next_value()?;
            let count = |k: &str, c: Option<Count>, d: u32| {
                param(
                    k,
                    c.map(|c| Real(f64::from(c.0))),
                    f64::from(d),
                    |v| v <= 32.0,
                    "an integer in 1..=32",
                )
            };
            let p = count("torus_knot.p", t.p, 2)?;
            let q = count("torus_knot.q", t.q, 3)?;
            let r = param(
                "torus_knot.radius",
                t.radius,
                1.0,
                |r| r > 0.0 && r <= 1e6,
                "a number > 0",
            )?;
            let tube = param(
                "torus_knot.tube",
                t.tube,
                0.15,
                |s| s > 0.0 && s < 0.4 * r,
                "0 < tube < 0.4 radius",
            )?;
            (
                torus_knot(p, q, r, tube),
                segments(key, t.segments, [16, 256])?,
            )
        }
        "superellipsoid" => {
            let t: Superellipsoid = map.next_value()?;
            let range = |e: f64| (0.1..=4.0).contains(&e);
            let e1 = param("superellipsoid.e1", t.e1, 0.5, range, "a number in 0.1..=4")?;
            let e2 = param("superellipsoid.e2", t.e2, 0.5, range, "a number in 0.1..=4")?;
            (superellipsoid(e1, e2), [resolution(t.resolution), 0])
        }
        "heart" => {
            let t: Heart = map.next_value()?;
            (heart(), [resolution(t.resolution), 0])
        }
        _ => {
            let t: Gyroid = map.next_value()?;
            let k = param(
                "gyroid.periods",
                t.periods,
                1.0,
                |k| k > 0.0 && k <= 8.0,
                "a number in (0, 8]",
            )?;
            (gyroid(k), [resolution(t.resolution), 0])
        }
    };
    Ok((formulas, counts))
}

fn resolution(r: Option<Resolution>) -> u32 {
    r.map_or(64, |r| r.0)
}

/// The figure-8 Klein bottle of radius `r`, `u, v` in `[0, 2 pi]`.
#[must_use]
pub fn klein_bottle(r: f64) -> Formulas {
    let ring = format!("(({r}) + cos(u/2)*sin(v) - sin(u/2)*sin(2*v))");
    Formulas::Parametric(
        [
            format!("{ring}*cos(u)"),
            "sin(u/2)*sin(v) + cos(u/2)*sin(2*v)".into(),
            format!("{ring}*sin(u)"),
        ],
        [0.0, std::f64::consts::TAU],
        [0.0, std::f64::consts::TAU],
    )
}

/// The Mobius strip of radius `r` and width `w`: `u` in `[0, 2 pi]`, `v` in `[-w/2, w/2]`.
#[must_use]
pub fn mobius(r: f64, w: f64) -> Formulas {
    let ring = format!("(({r}) + v*cos(u/2))");
    Formulas::Parametric(
        [
            format!("{ring}*cos(u)"),
            "v*sin(u/2)".into(),
            format!("{ring}*sin(u)"),
        ],
        [0.0, std::f64::consts::TAU],
        [-w / 2.0, w / 2.0],
    )
}

/// A tube of radius `s` around the `(p, q)` torus knot on the torus of radii `r` and `0.4 r`
/// (the cross-section lies in the meridian plane): `u` around the tube, `v` along the knot.
#[must_use]
pub fn torus_knot(p: f64, q: f64, r: f64, s: f64) -> Formulas {
    let a = 0.4 * r;
    let ring = format!("(({r}) + ({a})*cos({q}*v) + ({s})*sin(u))");
    Formulas::Parametric(
        [
            format!("{ring}*sin({p}*v)"),
            format!("({a})*sin({q}*v) + ({s})*cos(u)"),
            format!("{ring}*cos({p}*v)"),
        ],
        [0.0, std::f64::consts::TAU],
        [0.0, std::f64::consts::TAU],
    )
}

/// Barr's superellipsoid with exponents `e1` (along y) and `e2` (around y), in `[-1.25, 1.25]^3`.
#[must_use]
pub fn superellipsoid(e1: f64, e2: f64) -> Formulas {
    Formulas::Implicit(
        format!("(abs(x)^(2/({e2})) + abs(z)^(2/({e2})))^(({e2})/({e1})) + abs(y)^(2/({e1})) - 1"),
        [[-1.25; 3], [1.25; 3]],
    )
}

/// Taubin's heart, y up.
#[must_use]
pub fn heart() -> Formulas {
    Formulas::Implicit(
        "(x^2 + 9/4*z^2 + y^2 - 1)^3 - x^2*y^3 - 9/80*z^2*y^3".into(),
        [[-1.4, -1.3, -0.9], [1.4, 1.4, 0.9]],
    )
}

/// The gyroid with `k` periods across the box `[-1, 1]^3`.
#[must_use]
pub fn gyroid(k: f64) -> Formulas {
    let w = format!("(({k})*pi)");
    Formulas::Implicit(
        format!("sin({w}*x)*cos({w}*y) + sin({w}*y)*cos({w}*z) + sin({w}*z)*cos({w}*x)"),
        [[-1.0; 3], [1.0; 3]],
    )
}
