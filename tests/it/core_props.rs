//! Property tests of the shading core: the vectors and the normals, over random input.

use glam::Vec3;
use proptest::prelude::*;
use specula::normals::{implicit_normal, parametric_normal, polygon_normal, triangle_normal};
use specula::vectors::{halfway, reflect, refract};

/// A random unit vector (uniform on the sphere, from a normalized gaussian-ish cube sample).
fn unit() -> impl Strategy<Value = Vec3> {
    (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
        .prop_map(|(x, y, z)| Vec3::new(x, y, z))
        .prop_filter("not too short", |v| v.length() > 0.1)
        .prop_map(Vec3::normalize)
}

/// `n` and an `l` on the side `n` points to.
fn normal_and_light() -> impl Strategy<Value = (Vec3, Vec3)> {
    (unit(), unit()).prop_map(|(n, l)| if n.dot(l) < 0.0 { (n, -l) } else { (n, l) })
}

fn sine(a: Vec3, b: Vec3) -> f64 {
    a.as_dvec3().cross(b.as_dvec3()).length()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn reflect_keeps_the_angle_and_unit_length((n, l) in normal_and_light()) {
        let r = reflect(n, l);
        prop_assert!((r.length() - 1.0).abs() < 1e-5);
        prop_assert!((n.dot(r) - n.dot(l)).abs() < 1e-5);
        // r lies in the plane of n and l, on the other side of n from l.
        prop_assert!(r.dot(n.cross(l)).abs() < 1e-5);
        prop_assert!((r + l - 2.0 * n.dot(l) * n).length() < 1e-5);
    }

    #[test]
    fn halfway_bisects_l_and_v(l in unit(), v in unit()) {
        // Near l = -v the direction of l + v is dominated by the rounding of l and v.
        prop_assume!((l + v).length() > 0.05);
        let h = halfway(l, v);
        prop_assert!((h.length() - 1.0).abs() < 1e-5);
        prop_assert!((h.dot(l) - h.dot(v)).abs() < 1e-5);
        prop_assert!(h.dot(l.cross(v)).abs() < 1e-5);
    }

    #[test]
    fn refract_obeys_snell_and_reports_tir_exactly(
        (n, l) in normal_and_light(),
        eta_l in 1.0f32..2.5,
        eta_t in 1.0f32..2.5,
    ) {
        // sin^2(theta_t) from the inputs, in f64, to know which side of the critical angle we are.
        let sin_l = sine(n, l);
        let sin_t = f64::from(eta_l) / f64::from(eta_t) * sin_l;
        let t = refract(n, l, eta_l, eta_t);
        if sin_t > 1.0 + 1e-5 {
            prop_assert!(t.is_none(), "past the critical angle: sin_t = {sin_t}");
        } else if sin_t < 1.0 - 1e-5 {
            let t = t.expect("below the critical angle a ray is transmitted");
            prop_assert!((t.length() - 1.0).abs() < 1e-5);
            prop_assert!(t.dot(n) <= 0.0, "t goes into the surface");
            prop_assert!(t.dot(n.cross(l)).abs() < 1e-5, "t is in the plane of incidence");
            let lhs = f64::from(eta_l) * sin_l;
            let rhs = f64::from(eta_t) * sine(n, t);
            prop_assert!((lhs - rhs).abs() < 1e-5, "{lhs} vs {rhs}");
            // t bends toward -n on the same side as -l's tangential part.
            let tangent_l = l - n * n.dot(l);
            prop_assert!(t.dot(tangent_l) <= 1e-6);
        }
    }

    #[test]
    fn polygon_normal_agrees_with_triangle_normal(
        a in prop::array::uniform3(-10.0f32..10.0),
        b in prop::array::uniform3(-10.0f32..10.0),
        c in prop::array::uniform3(-10.0f32..10.0),
    ) {
        let (a, b, c) = (Vec3::from(a), Vec3::from(b), Vec3::from(c));
        // Well-shaped triangles only: the sine of the smallest angle is not tiny.
        let area2 = (b - a).cross(c - a).length();
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        prop_assume!(area2 > 1e-2 * longest * longest);
        let t = triangle_normal(a, b, c).unwrap();
        let p = polygon_normal(&[a, b, c]).unwrap();
        prop_assert!((t - p).length() < 1e-5, "{t:?} vs {p:?}");
    }

    #[test]
    fn polygon_normal_recovers_a_noisy_plane(
        n0 in unit(),
        offset in -5.0f32..5.0,
        count in 3usize..24,
        radii in prop::collection::vec(0.5f32..3.0, 24),
        noise in prop::collection::vec(-1.0f32..1.0, 24),
        concave in any::<bool>(),
    ) {
        let (u, w) = n0.any_orthonormal_pair();
        let center = n0 * offset + u * 2.0 - w;
        let pts: Vec<Vec3> = (0..count)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / count as f32;
                // Alternate short and long radii to make a concave star when asked.
                let r = if concave && i % 2 == 1 { 0.3 * radii[i] } else { radii[i] };
                center + r * (a.cos() * u + a.sin() * w) + n0 * (1e-3 * noise[i])
            })
            .collect();
        let n = polygon_normal(&pts).unwrap();
        prop_assert!((n.length() - 1.0).abs() < 1e-5);
        // Noise of 1e-3 against a size of ~1 tilts the plane by at most a few 1e-3 radians.
        prop_assert!(n.dot(n0) > (0.02f32).cos(), "{n:?} vs {n0:?}");
    }

    #[test]
    fn sphere_normals_are_radial(dir in unit(), radius in 0.05f32..100.0) {
        let p = dir * radius;
        let f = |q: Vec3| q.length_squared() - radius * radius;
        let n = implicit_normal(f, p).unwrap();
        prop_assert!((n - dir).length() < 1e-4, "implicit {n:?} vs {dir:?}");

        // The spec's parametrization: r (sin t sin f, cos t, sin t cos f).
        let t = f64::from(dir.y).clamp(-1.0, 1.0).acos() as f32;
        prop_assume!(t > 0.01 && t < std::f32::consts::PI - 0.01);
        let phi = dir.x.atan2(dir.z);
        let sphere = |t: f32, f: f32| radius * Vec3::new(t.sin() * f.sin(), t.cos(), t.sin() * f.cos());
        let q = sphere(t, phi);
        let n = parametric_normal(sphere, t, phi).unwrap();
        let radial = q.as_dvec3().normalize();
        prop_assert!((n.as_dvec3() - radial).length() < 1e-4, "parametric {n:?} vs {radial:?}");
    }
}

#[test]
fn parametric_normal_is_none_at_the_poles() {
    let sphere = |t: f32, f: f32| Vec3::new(t.sin() * f.sin(), t.cos(), t.sin() * f.cos());
    for f in [0.0, 1.0, 4.0] {
        assert!(parametric_normal(sphere, 0.0, f).is_none());
        assert!(parametric_normal(sphere, std::f32::consts::PI, f).is_none());
    }
}
