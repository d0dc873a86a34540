//! The SIMD kernel against the scalar reference: every term of the equation over random
//! inputs, whole images of every example scene, and thread-count independence.

use glam::Vec3;
use proptest::prelude::*;
use specula::lighting::{
    Light, LightModel, LightSource, Lighting, Material, MaterialPair, SpecularModel, Spot, Viewer,
};
use specula::pipeline::resolve::Segment;
use specula::pipeline::shade::ShadeContext;
use specula::render::Kernel;
use specula::render::{Isa, RenderOptions, render};
use specula::scene::Scene;
use specula::simd::{LANES, Vec3x8};

fn color() -> impl Strategy<Value = Vec3> {
    (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0).prop_map(|(r, g, b)| Vec3::new(r, g, b))
}

fn vector(scale: f32) -> impl Strategy<Value = Vec3> {
    (-scale..scale, -scale..scale, -scale..scale).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn material() -> impl Strategy<Value = Material> {
    (
        color(),
        color(),
        color(),
        color(),
        prop_oneof![Just(0.0f32), 0.5f32..128.0],
    )
        .prop_map(|(e, a, d, s, shininess)| Material {
            emission: e * 0.3,
            ambient: a * 0.5,
            diffuse: d,
            specular: s,
            shininess,
        })
}

fn light() -> impl Strategy<Value = Light> {
    let source = prop_oneof![
        vector(6.0).prop_map(LightSource::Point),
        vector(1.0)
            .prop_filter("non-zero", |v| v.length() > 0.1)
            .prop_map(|v| LightSource::Directional(v.normalize())),
    ];
    let spot = prop_oneof![
        Just(None),
        (
            vector(1.0).prop_filter("non-zero", |v| v.length() > 0.1),
            0.0f32..40.0,
            5.0f32..90.0
        )
            .prop_map(|(d, exponent, cutoff_deg)| Some(Spot {
                direction: d.normalize(),
                exponent,
                cutoff_deg
            })),
    ];
    (
        source,
        color(),
        color(),
        color(),
        (0.2f32..2.0, 0.0f32..0.5, 0.0f32..0.2),
        spot,
    )
        .prop_map(
            |(source, ambient, diffuse, specular, (a, b, c), spot)| Light {
                source,
                ambient: ambient * 0.3,
                diffuse,
                specular,
                attenuation: Vec3::new(a, b, c),
                spot: if matches!(source, LightSource::Point(_)) {
                    spot
                } else {
                    None
                },
            },
        )
}

fn model() -> impl Strategy<Value = LightModel> {
    (
        any::<bool>(),
        color(),
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(
            |(phong, ga, two_sided, local_viewer, attenuate_ambient)| LightModel {
                specular: if phong {
                    SpecularModel::Phong
                } else {
                    SpecularModel::Blinn
                },
                global_ambient: ga * 0.3,
                two_sided,
                local_viewer,
                attenuate_ambient,
            },
        )
}

/// A fully covered segment of points `p` and normals `n` (8 of each) seen from `sides`.
fn segment(p: &[Vec3], n: &[Vec3], sides: [u32; LANES]) -> Segment {
    Segment {
        mask: 0xff,
        a: Vec3x8::from_vecs(std::array::from_fn(|i| p[i])),
        b: Vec3x8::from_vecs(std::array::from_fn(|i| n[i])),
        sides,
    }
}

/// Fails the case unless every lane of `simd` is within one 8-bit level of `scalar`.
fn lanes_within_one(
    simd: &[u32; LANES],
    scalar: &[u32; LANES],
    what: &str,
) -> Result<(), TestCaseError> {
    for i in 0..LANES {
        let (a, b) = (
            specula::color::unpack(simd[i]),
            specula::color::unpack(scalar[i]),
        );
        prop_assert!(
            crate::common::channel_diff(a, b) <= 1,
            "{what}lane {i}: simd {a:?} scalar {b:?}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1500))]

    /// One body for every kernel: each lane of the 8-lane kernel (general and one-side
    /// forms), of the fastest SIMD kernel, and of the 16-lane kernel (two segments at once;
    /// off AVX-512 machines `shade_pair` runs the 8-lane kernel twice) within one 8-bit level
    /// of the scalar reference. Random lights (point, directional, spot, or no spot so that
    /// the one-side and 16-lane forms run), materials with integer or fractional shininess,
    /// light models, points, and sides per lane (all one side, or mixed: silhouettes).
    #[test]
    fn every_kernel_matches_the_scalar_reference(
        model in model(),
        lights in prop::collection::vec(light(), 0..10),
        spots in any::<bool>(),
        front in material(),
        back in material(),
        int_shininess in prop_oneof![Just(None), (0u32..=300).prop_map(Some)],
        srgb in any::<bool>(),
        points in prop::collection::vec(vector(3.0), 2 * LANES),
        normals in prop::collection::vec(vector(1.0), 2 * LANES),
        sides in prop::collection::vec(0u32..2, 2 * LANES),
        uniform in any::<bool>(),
        eye in vector(8.0),
    ) {
        let (mut front, mut back) = (front, back);
        if let Some(s) = int_shininess {
            front.shininess = s as f32;
            back.shininess = (s / 3) as f32;
        }
        let lights = if spots {
            lights
        } else {
            lights.into_iter().map(|l| Light { spot: None, ..l }).collect()
        };
        let side = |i: usize| if uniform { sides[0] } else { sides[i] };
        let lighting = Lighting {
            model,
            lights,
            viewer: Viewer { eye, backward: Vec3::new(0.3, -0.2, 0.9).normalize() },
        };
        let ctx = ShadeContext::new(lighting, vec![MaterialPair { front, back }], srgb);
        let (pa, pb) = points.split_at(LANES);
        let (na, nb) = normals.split_at(LANES);
        let a = segment(pa, na, std::array::from_fn(side));
        let b = segment(pb, nb, std::array::from_fn(|i| side(LANES + i)));
        let scalar = [&a, &b].map(|seg| ctx.shade_segment(Kernel::Scalar, seg));
        for kernel in [Kernel::Simd8, Kernel::Simd] {
            for (k, seg) in [&a, &b].into_iter().enumerate() {
                let what = format!("{} segment {k} ", kernel.name());
                lanes_within_one(&ctx.shade_segment(kernel, seg), &scalar[k], &what)?;
            }
            let pair = ctx.shade_pair(kernel, &a, &b);
            for k in 0..2 {
                let what = format!("{} pair, segment {k} ", kernel.name());
                lanes_within_one(&pair[k], &scalar[k], &what)?;
            }
        }
    }
}

/// On a CPU with AVX-512 F, DQ, VL and BW the pair path is the 16-lane kernel: if detection
/// broke, the proptest above would quietly test the 8-lane kernel twice.
#[test]
fn avx512_is_detected_where_the_cpu_has_it() {
    #[cfg(target_arch = "x86_64")]
    {
        let cpu = std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx512dq")
            && std::is_x86_feature_detected!("avx512vl")
            && std::is_x86_feature_detected!("avx512bw");
        let lighting = Lighting {
            model: LightModel::default(),
            lights: Vec::new(),
            viewer: Viewer {
                eye: Vec3::Z,
                backward: Vec3::Z,
            },
        };
        let ctx = ShadeContext::new(lighting, vec![MaterialPair::default()], false);
        assert_eq!(ctx.has_avx512(), cpu);
    }
}

#[test]
fn every_example_renders_and_simd_matches_scalar_on_the_whole_image() {
    let scenes = crate::common::example_scenes();
    assert!(!scenes.is_empty());
    for path in scenes {
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let scalar = crate::common::render_with(&scene, Kernel::Scalar, false)
            .image
            .to_framebuffer();
        for kernel in [Kernel::Simd, Kernel::Simd8] {
            let simd = crate::common::render_with(&scene, kernel, false)
                .image
                .to_framebuffer();
            let (mut off_by_two, mut worst) = (0usize, 0u8);
            for (a, b) in simd.pixels().iter().zip(scalar.pixels()) {
                let d = a.abs_diff(*b);
                worst = worst.max(d);
                off_by_two += usize::from(d == 2);
            }
            let pixels = simd.width() * simd.height();
            assert!(
                worst <= 2,
                "{} ({kernel:?}): a channel differs by {worst}",
                path.display()
            );
            assert!(
                off_by_two * 1000 <= pixels,
                "{} ({kernel:?}): {off_by_two} channels off by 2",
                path.display()
            );
        }
    }
}

/// The tile stages compiled for AVX-512 compute what the build's compilation computes, bit
/// for bit, with every kernel (on a CPU without AVX-512 both runs take the build's path).
#[test]
fn the_avx512_compilation_of_the_tile_stages_gives_the_same_image() {
    for path in crate::common::example_scenes() {
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for kernel in [Kernel::Scalar, Kernel::Simd, Kernel::Simd8] {
            let frame = |isa| {
                let options = RenderOptions {
                    kernel,
                    isa,
                    ..RenderOptions::default()
                };
                render(&scene, &options).image
            };
            assert!(
                frame(Isa::Detect) == frame(Isa::Build),
                "{} ({kernel:?})",
                path.display()
            );
        }
    }
}

#[test]
fn one_and_two_threads_give_the_same_image() {
    let mut scene = Scene::default_scene();
    scene.set_size(Some(333), Some(211)).unwrap();
    let frame = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| render(&scene, &RenderOptions::default()))
            .image
    };
    let (one, two) = (frame(1), frame(2));
    assert_eq!(one.to_framebuffer(), two.to_framebuffer());
    let four = frame(4);
    assert_eq!(one, four);
}

/// Even integer shininess takes the one-side kernel's `((n.h)^2)^(s/2)` path, which forms
/// `(n.h)^2` without a square root and must zero it where `n.h < 0`: normals over a whole
/// sphere, seen from a viewer on both sides of the surface, against the reference at the
/// peak, at the edge of the highlight, where `n.h < 0 < n.l` and where `l = -v`.
#[test]
fn even_shininess_blinn_matches_the_reference_over_all_normals() {
    let at = Vec3::new(2.0, 1.0, 3.0);
    let light = Light {
        source: LightSource::Point(at),
        specular: Vec3::ONE,
        diffuse: Vec3::splat(0.2),
        attenuation: Vec3::new(1.0, 0.05, 0.01),
        ..Light::default()
    };
    // The eye at the light's mirror point through the origin: lanes at the origin see
    // `l = -v` exactly.
    let eye = Vec3::new(-2.0, -1.0, -3.0);
    let normals: Vec<Vec3> = (0..32 * 16)
        .map(|k| {
            let (theta, phi) = ((k / 32) as f32 * 0.2, (k % 32) as f32 * 0.196);
            Vec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            )
        })
        .collect();
    let points: Vec<Vec3> = (0..normals.len())
        .map(|k| {
            if k % 5 == 0 {
                Vec3::ZERO
            } else {
                Vec3::new((k % 7) as f32 * 0.3 - 1.0, (k % 3) as f32 * 0.5, 0.2)
            }
        })
        .collect();
    let (mut negative_lit, mut bright) = (0, 0);
    for shininess in [2.0f32, 10.0, 40.0, 128.0, 300.0] {
        let lighting = Lighting {
            model: LightModel::default(),
            lights: vec![light],
            viewer: Viewer {
                eye,
                backward: Vec3::Z,
            },
        };
        let front = Material {
            specular: Vec3::ONE,
            shininess,
            ..Material::default()
        };
        let ctx = ShadeContext::new(lighting, vec![MaterialPair { front, back: front }], false);
        for (p, n) in points.chunks(LANES).zip(normals.chunks(LANES)) {
            for (q, m) in p.iter().zip(n) {
                let l = (at - *q).normalize();
                let v = (eye - *q).normalize_or_zero();
                let h = (l + v).normalize_or_zero();
                negative_lit += usize::from(m.dot(l) > 0.0 && m.dot(h) < 0.0);
                bright += usize::from(m.dot(h) > 0.99);
            }
            let seg = segment(p, n, [0; LANES]);
            let simd = ctx.shade_segment(Kernel::Simd8, &seg);
            let scalar = ctx.shade_segment(Kernel::Scalar, &seg);
            lanes_within_one(&simd, &scalar, &format!("shininess {shininess}: "))
                .unwrap_or_else(|e| panic!("{e}"));
        }
        // The same points in pairs of segments: the 16-lane kernel where the CPU has AVX-512.
        for (p, n) in points.chunks(2 * LANES).zip(normals.chunks(2 * LANES)) {
            let (pa, pb) = p.split_at(LANES);
            let (na, nb) = n.split_at(LANES);
            let (a, b) = (segment(pa, na, [0; LANES]), segment(pb, nb, [0; LANES]));
            let simd = ctx.shade_pair(Kernel::Simd, &a, &b);
            for (simd, seg) in simd.iter().zip([&a, &b]) {
                let scalar = ctx.shade_segment(Kernel::Scalar, seg);
                lanes_within_one(simd, &scalar, &format!("16 lanes, shininess {shininess}: "))
                    .unwrap_or_else(|e| panic!("{e}"));
            }
        }
    }
    assert!(negative_lit > 0 && bright > 0, "{negative_lit} {bright}");
}
