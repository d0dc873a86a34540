//! The shading vectors: reflection, halfway and refraction.
//!
//! Every function takes and returns unit vectors that point **away from the surface point**
//! (see the crate's conventions): `n` the normal, `l` toward the light, `v` toward the eye.
//! The only exception is the refracted direction `t`, which points *into* the surface, the way
//! light travels after crossing it.

use std::str::FromStr;

use glam::Vec3;

/// The mirror reflection of `l` about `n`: **r = 2(n.l)n - l**.
///
/// `n` and `l` are unit vectors pointing away from the surface (`l` toward the light), so `r`
/// is the direction in which a perfect mirror sends the light: it lies in the plane of `n` and
/// `l`, makes the same angle with `n` as `l` does, and is unit length. This is glam's
/// `(-l).reflect(n)`.
///
/// Edge cases: for `l` behind the surface (`n.l < 0`) the formula still mirrors `l` about the
/// line of `n` (the result is below the surface too); the lighting equation never uses such an
/// `r` because the specular term is off on the dark side. Zero or non-finite inputs give zero
/// or non-finite outputs: no check is made, the formula is linear in `l`.
///
/// ```
/// # use glam::Vec3;
/// let r = specula::vectors::reflect(Vec3::Z, Vec3::Z);
/// assert_eq!(r, Vec3::Z); // light straight above is reflected straight back
/// ```
#[inline]
#[must_use]
pub fn reflect(n: Vec3, l: Vec3) -> Vec3 {
    2.0 * n.dot(l) * n - l
}

/// The halfway vector between the light and the viewer: **h = normalize(l + v)**.
///
/// `h` bisects the angle between `l` and `v`; Blinn's specular term is `(n.h)^s`.
///
/// Edge cases: where `l + v` is zero (the light exactly behind the surface point as seen from
/// the eye, `l = -v`), or either input is non-finite, the halfway vector is undefined and this
/// returns the **zero vector**, so that `n.h = 0` and no highlight appears; it never returns
/// NaN.
///
/// ```
/// # use glam::Vec3;
/// use specula::vectors::halfway;
/// let h = halfway(Vec3::X, Vec3::Y);
/// assert!((h - Vec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-6);
/// assert_eq!(halfway(Vec3::X, -Vec3::X), Vec3::ZERO);
/// ```
#[inline]
#[must_use]
pub fn halfway(l: Vec3, v: Vec3) -> Vec3 {
    (l + v).normalize_or_zero()
}

/// The refracted (transmitted) direction **t** by Snell's law, or `None` on total internal
/// reflection.
///
/// `l` is the unit direction from the surface point back toward where the light comes from; it
/// lies in the medium of refractive index `eta_l`, on the side `n` points to. The light crosses
/// into the medium of index `eta_t`. With `eta = eta_t / eta_l`, `cos(theta_l) = n.l` and
/// `sin^2(theta_t) = (1/eta)^2 (1 - cos^2(theta_l))`:
///
/// **t = -(1/eta) l - (cos(theta_t) - (1/eta) cos(theta_l)) n**
///
/// `t` is unit length, points into the surface (`t.n = -cos(theta_t) <= 0`), lies in the plane
/// of `n` and `l`, and obeys `eta_l sin(theta_l) = eta_t sin(theta_t)`.
///
/// Edge cases:
/// - **Total internal reflection**: when `eta_l > eta_t` and `theta_l` exceeds the critical
///   angle `asin(eta_t / eta_l)` (`sin^2(theta_t) > 1`) no ray is transmitted: `None`. Exactly
///   at the critical angle `t` grazes the surface and is returned.
/// - If `l` is on the other side (`n.l < 0`), the normal is flipped first, so `l` is still the
///   side of medium `eta_l` and `t` goes into medium `eta_t`.
/// - `None` for a non-positive or non-finite index, or zero or non-finite vectors.
///
/// ```
/// # use glam::Vec3;
/// use specula::vectors::refract;
/// // Straight down into glass: no bending.
/// let t = refract(Vec3::Y, Vec3::Y, 1.0, 1.5).unwrap();
/// assert!((t + Vec3::Y).length() < 1e-6);
/// // Grazing light inside glass cannot leave: total internal reflection.
/// let grazing = Vec3::new(1.0, 0.1, 0.0).normalize();
/// assert!(refract(Vec3::Y, grazing, 1.5, 1.0).is_none());
/// ```
#[must_use]
pub fn refract(n: Vec3, l: Vec3, eta_l: f32, eta_t: f32) -> Option<Vec3> {
    let valid_eta = |e: f32| e.is_finite() && e > 0.0;
    if !valid_eta(eta_l) || !valid_eta(eta_t) || !n.is_finite() || !l.is_finite() {
        return None;
    }
    if n.length_squared() == 0.0 || l.length_squared() == 0.0 {
        return None;
    }
    let mut n = n;
    let mut cos_l = n.dot(l);
    if cos_l < 0.0 {
        n = -n;
        cos_l = -cos_l;
    }
    let cos_l = cos_l.min(1.0);
    let inv_eta = eta_l / eta_t;
    let sin2_t = inv_eta * inv_eta * (1.0 - cos_l * cos_l);
    if sin2_t > 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(-inv_eta * l - (cos_t - inv_eta * cos_l) * n)
}

/// The critical angle in radians, `asin(eta_t / eta_l)`, beyond which light going from the
/// medium `eta_l` into `eta_t` is totally reflected; `None` when `eta_l <= eta_t` (no total
/// internal reflection is possible) or an index is not a positive finite number.
///
/// ```
/// let c = specula::vectors::critical_angle(1.5, 1.0).unwrap();
/// assert!((c.to_degrees() - 41.81).abs() < 0.01);
/// assert!(specula::vectors::critical_angle(1.0, 1.5).is_none());
/// ```
#[must_use]
pub fn critical_angle(eta_l: f32, eta_t: f32) -> Option<f32> {
    let valid = eta_l.is_finite() && eta_t.is_finite() && eta_l > 0.0 && eta_t > 0.0;
    (valid && eta_l > eta_t).then(|| (eta_t / eta_l).asin())
}

/// The angle in radians between two vectors, `acos(a.b / (|a||b|))`, clamped so that rounding
/// never yields NaN; `0` when either vector is zero.
///
/// This is the angle `explain` and the diagrams print (theta between n and l, alpha between r
/// and v).
#[must_use]
pub fn angle_between(a: Vec3, b: Vec3) -> f32 {
    let len = a.length() * b.length();
    if len == 0.0 || !len.is_finite() {
        return 0.0;
    }
    (a.dot(b) / len).clamp(-1.0, 1.0).acos()
}

/// The six shading vectors of the crate's conventions (see the crate docs for which way each
/// points).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VectorKind {
    /// `n`, the surface normal.
    N,
    /// `l`, toward the light.
    L,
    /// `v`, toward the viewer.
    V,
    /// `r = 2(n.l)n - l`, the mirror reflection of `l`.
    R,
    /// `h = normalize(l + v)`, the halfway vector.
    H,
    /// `t`, the refracted (transmitted) direction, into the surface.
    T,
}

impl VectorKind {
    /// All six, in the order figures draw and legends list them.
    pub const ALL: [VectorKind; 6] = [Self::N, Self::L, Self::V, Self::R, Self::H, Self::T];

    /// The one-letter name: `"n"`, `"l"`, `"v"`, `"r"`, `"h"`, `"t"`.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::N => "n",
            Self::L => "l",
            Self::V => "v",
            Self::R => "r",
            Self::H => "h",
            Self::T => "t",
        }
    }

    /// What the vector is, as a legend prints it: `"normal"`, `"to light"`, `"to viewer"`,
    /// `"reflection"`, `"halfway"`, `"refraction"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::N => "normal",
            Self::L => "to light",
            Self::V => "to viewer",
            Self::R => "reflection",
            Self::H => "halfway",
            Self::T => "refraction",
        }
    }

    /// Parses a vector's letter or one word for it, ignoring case and surrounding spaces:
    /// `n`/`normal`, `l`/`light`, `v`/`view`/`viewer`/`eye`, `r`/`reflection`/`reflected`,
    /// `h`/`halfway`, `t`/`refraction`/`refracted`/`transmitted`. `None` for anything else.
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "n" | "normal" => Some(Self::N),
            "l" | "light" => Some(Self::L),
            "v" | "view" | "viewer" | "eye" => Some(Self::V),
            "r" | "reflection" | "reflected" => Some(Self::R),
            "h" | "halfway" => Some(Self::H),
            "t" | "refraction" | "refracted" | "transmitted" => Some(Self::T),
            _ => None,
        }
    }

    /// The 8-bit sRGB color of the vector (see `vector_color` in the figure palette).
    #[must_use]
    pub fn rgb(self) -> [u8; 3] {
        match self {
            Self::N => [30, 100, 220],
            Self::L => [230, 150, 0],
            Self::V => [16, 150, 60],
            Self::R => [215, 38, 61],
            Self::H => [142, 60, 203],
            Self::T => [0, 150, 170],
        }
    }
}

impl std::fmt::Display for VectorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// A string that names no shading vector.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown vector `{0}`: expected one of n, l, v, r, h, t")]
pub struct ParseVectorKindError(pub String);

impl FromStr for VectorKind {
    type Err = ParseVectorKindError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s).ok_or_else(|| ParseVectorKindError(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
        (a - b).length() <= tol
    }

    #[test]
    fn reflect_at_45_degrees_mirrors_about_the_normal() {
        let l = Vec3::new(1.0, 1.0, 0.0).normalize();
        assert!(close(
            reflect(Vec3::Y, l),
            Vec3::new(-1.0, 1.0, 0.0).normalize(),
            1e-6
        ));
    }

    #[test]
    fn reflect_equals_glams_reflect_of_the_incident_ray() {
        let n = Vec3::new(0.3, 0.9, -0.1).normalize();
        let l = Vec3::new(-0.5, 0.4, 0.7).normalize();
        assert!(close(reflect(n, l), (-l).reflect(n), 1e-6));
    }

    #[test]
    fn halfway_of_opposite_vectors_is_zero_not_nan() {
        assert_eq!(halfway(Vec3::Z, -Vec3::Z), Vec3::ZERO);
        assert_eq!(halfway(Vec3::NAN, Vec3::Z), Vec3::ZERO);
    }

    #[test]
    fn refract_into_glass_at_30_degrees_by_hand() {
        // sin(theta_t) = sin(30 deg) / 1.5 = 1/3, cos(theta_t) = sqrt(8)/3.
        let l = Vec3::new(-0.5, 3f32.sqrt() / 2.0, 0.0);
        let t = refract(Vec3::Y, l, 1.0, 1.5).unwrap();
        let expected = Vec3::new(1.0 / 3.0, -(8f32.sqrt()) / 3.0, 0.0);
        assert!(close(t, expected, 1e-6), "{t:?}");
    }

    #[test]
    fn refract_from_below_flips_the_normal() {
        let l = Vec3::new(-0.5, -(3f32.sqrt()) / 2.0, 0.0);
        let t = refract(Vec3::Y, l, 1.0, 1.5).unwrap();
        assert!(close(t, Vec3::new(1.0 / 3.0, 8f32.sqrt() / 3.0, 0.0), 1e-6));
    }

    #[test]
    fn refract_rejects_bad_input() {
        assert!(refract(Vec3::Y, Vec3::Y, 0.0, 1.5).is_none());
        assert!(refract(Vec3::Y, Vec3::Y, 1.0, f32::NAN).is_none());
        assert!(refract(Vec3::ZERO, Vec3::Y, 1.0, 1.5).is_none());
        assert!(refract(Vec3::Y, Vec3::NAN, 1.0, 1.5).is_none());
    }

    #[test]
    fn refract_exactly_at_the_critical_angle_grazes() {
        // eta 2 -> 1: critical angle 30 degrees, exactly representable sine 0.5.
        let l = Vec3::new(0.5, (1.0f32 - 0.25).sqrt(), 0.0);
        let t = refract(Vec3::Y, l, 2.0, 1.0).expect("grazing ray");
        assert!(t.y.abs() < 1e-3, "{t:?}");
    }

    #[test]
    fn angle_between_is_nan_free() {
        assert_eq!(angle_between(Vec3::ZERO, Vec3::X), 0.0);
        assert!((angle_between(Vec3::X, Vec3::Y) - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!((angle_between(Vec3::X, Vec3::X * 3.0)).abs() < 1e-3);
    }
}
