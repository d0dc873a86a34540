//! The values of the formula tables, checked while the scene is read so that an error points
//! at the value: formula strings (parsed here, with the character position of an error),
//! finite numbers, counts, ranges, boxes, and the limits that keep a mesh within memory.

use std::fmt;

use serde::de::{self, Deserialize, Deserializer, SeqAccess, Visitor};

use super::expr::Formula;
use crate::scene::mesh::generators::{MAX_GENERATED_TRIANGLES, MAX_SEGMENTS};

/// The largest implicit `resolution` (cells per axis): `257^3` samples of f64 take 136 MB.
pub const MAX_RESOLUTION: u32 = 256;

/// The variables of an implicit (`x y z`) or a parametric (`u v`) formula.
#[must_use]
pub fn variables(implicit: bool) -> &'static [&'static str] {
    if implicit {
        &["x", "y", "z"]
    } else {
        &["u", "v"]
    }
}

/// Parses `text` as a formula, with an error message that quotes it.
///
/// # Errors
///
/// The parse error, as `` `cos(u`, at character 6: expected `)` ... ``.
pub fn parse_formula(text: &str, implicit: bool) -> Result<Formula, String> {
    Formula::parse(text, variables(implicit)).map_err(|e| {
        let shown: String = text.chars().take(60).collect();
        let more = if shown.len() < text.len() { "..." } else { "" };
        format!("`{shown}{more}`, {e}")
    })
}

/// A formula string, parsed while deserializing (so its errors point at it).
pub(super) struct Text<const IMPLICIT: bool>(pub Formula);

impl<'de, const IMPLICIT: bool> Deserialize<'de> for Text<IMPLICIT> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        parse_formula(&text, IMPLICIT)
            .map(Text)
            .map_err(de::Error::custom)
    }
}

/// A finite number (TOML float or integer).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Real(pub f64);

impl<'de> Deserialize<'de> for Real {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        // serde's f64 takes TOML integers too.
        let v = f64::deserialize(d)?;
        if v.is_finite() {
            Ok(Real(v))
        } else {
            Err(de::Error::custom(format!(
                "expected a finite number, found {v}"
            )))
        }
    }
}

/// A non-negative integer count (TOML integer), saturating at `u32::MAX`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Count(pub u32);

impl<'de> Deserialize<'de> for Count {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Count;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a positive integer")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Count, E> {
                if v < 1 {
                    return Err(E::custom(format!("{v}: expected a positive integer")));
                }
                Ok(Count(u32::try_from(v).unwrap_or(u32::MAX)))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Count, E> {
                self.visit_i64(i64::try_from(v).unwrap_or(i64::MAX))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[a, b]`, finite and distinct.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Range(pub [f64; 2]);

impl<'de> Deserialize<'de> for Range {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let [Real(a), Real(b)] = <[Real; 2]>::deserialize(d)?;
        if a == b {
            return Err(de::Error::custom(format!(
                "[{a}, {b}] is an empty range; expected two different numbers"
            )));
        }
        Ok(Range([a, b]))
    }
}

/// `[nu, nv]` cells, checked against the triangle limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Segments(pub [u32; 2]);

impl<'de> Deserialize<'de> for Segments {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let [Count(nu), Count(nv)] = <[Count; 2]>::deserialize(d)?;
        check_segments([nu, nv])
            .map(Segments)
            .map_err(de::Error::custom)
    }
}

/// Checks `[nu, nv]` against [`MAX_SEGMENTS`] and [`MAX_GENERATED_TRIANGLES`].
pub(super) fn check_segments([nu, nv]: [u32; 2]) -> Result<[u32; 2], String> {
    let triangles = 2 * u64::from(nu) * u64::from(nv);
    if nu > MAX_SEGMENTS || nv > MAX_SEGMENTS || triangles > MAX_GENERATED_TRIANGLES {
        return Err(format!(
            "[{nu}, {nv}] would make {triangles} triangles; expected at most {MAX_GENERATED_TRIANGLES} (2 nu nv), each count at most {MAX_SEGMENTS}"
        ));
    }
    Ok([nu, nv])
}

/// `[[x0, y0, z0], [x1, y1, z1]]` with `x0 < x1`, `y0 < y1`, `z0 < z1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Bounds(pub [[f64; 3]; 2]);

impl<'de> Deserialize<'de> for Bounds {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Bounds;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a box [[x0, y0, z0], [x1, y1, z1]] of finite numbers")
            }
            fn visit_seq<S: SeqAccess<'de>>(self, mut seq: S) -> Result<Bounds, S::Error> {
                let mut corners = Vec::with_capacity(2);
                while let Some(c) = seq.next_element::<[Real; 3]>()? {
                    corners.push(c.map(|r| r.0));
                }
                let [lo, hi] = corners[..] else {
                    return Err(de::Error::invalid_length(corners.len(), &self));
                };
                if (0..3).any(|a| lo[a] >= hi[a]) {
                    return Err(de::Error::custom(format!(
                        "{lo:?} to {hi:?} is an empty box; expected the first corner below the second on every axis"
                    )));
                }
                Ok(Bounds([lo, hi]))
            }
        }
        d.deserialize_seq(V)
    }
}

/// Cells per axis, `1 ..= MAX_RESOLUTION`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Resolution(pub u32);

impl<'de> Deserialize<'de> for Resolution {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let Count(n) = Count::deserialize(d)?;
        check_resolution(n)
            .map(Resolution)
            .map_err(de::Error::custom)
    }
}

/// Checks a resolution against [`MAX_RESOLUTION`].
pub(super) fn check_resolution(n: u32) -> Result<u32, String> {
    if n > MAX_RESOLUTION {
        let samples = (u64::from(n) + 1).pow(3);
        return Err(format!(
            "{n} cells per axis would take {samples} samples ({} MB); expected at most {MAX_RESOLUTION}",
            samples * 8 / 1_000_000
        ));
    }
    Ok(n)
}
