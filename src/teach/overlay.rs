//! Overlays: the shading vectors at a surface point, drawn over the render with tiny-skia.
//!
//! Contract: for each `[[overlays]]` entry the surface point `p` and its normal come from the
//! rasterized frame ([`crate::pipeline::render::Prepared::probe`]) at the given pixel, or from the
//! surface nearest to the given world point; the vectors come from [`crate::model::vectors`] and
//! [`crate::model::lighting`] (the same code that shades); each arrow goes from the projection of `p`
//! to the projection of `p + k vector`, where `k` is the world length that spans `length`
//! pixels at `p`'s depth across the image plane (so arrows foreshorten as 3D vectors do). The
//! figure is built with [`crate::teach::draw`] and composited over the finished frame before the PNG
//! is written.

use glam::{Mat4, Vec2, Vec3};
use tiny_skia::{Color, Pixmap};

use crate::model::lighting::Facing;
use crate::model::vectors::VectorKind;
use crate::model::vectors::{angle_between, halfway, reflect, refract};
use crate::pipeline::framebuffer::Framebuffer;
use crate::pipeline::render::Prepared;
use crate::pipeline::shade::Kernel;
use crate::scene::{Overlay, OverlayAt, Scene};
use crate::teach::draw::{Bounds, Figure, Item, Label, legend, legend_size, vector_color};

/// Why an overlay cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum OverlayError {
    /// The overlay's pixel shows the background.
    #[error(
        "overlays[{index}]: pixel ({x}, {y}) shows the background, so there is no surface to draw vectors on"
    )]
    Background {
        /// Overlay index.
        index: usize,
        /// Column.
        x: u32,
        /// Row.
        y: u32,
    },
    /// The overlay's pixel lies outside the image: the scene checks its pixels against its own
    /// size, so this happens when `--width` / `--height` render it at another size.
    #[error(
        "overlays[{index}].pixel: [{x}, {y}] is outside the {width}x{height} image being rendered; expected 0 <= x < {width} and 0 <= y < {height} (the scene places its overlays in its own image size: render at that size, or move the overlay)"
    )]
    OutsideImage {
        /// Overlay index.
        index: usize,
        /// Column.
        x: u32,
        /// Row.
        y: u32,
        /// The rendered image's width.
        width: usize,
        /// The rendered image's height.
        height: usize,
    },
    /// The scene has no triangles near the overlay's point.
    #[error("overlays[{index}]: the scene has no surface near the point")]
    NoSurface {
        /// Overlay index.
        index: usize,
    },
    /// The image is too large for a drawing surface.
    #[error("the {width}x{height} image is too large to draw overlays on")]
    Canvas {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
    },
}

/// Where an overlay was drawn: for tests and for callers that annotate further.
#[derive(Clone, Debug, PartialEq)]
pub struct OverlayGeometry {
    /// `p` in world space.
    pub p: Vec3,
    /// `p` on screen (pixels, centers at +0.5).
    pub p_screen: Vec2,
    /// The world length `k` of an arrow.
    pub k: f32,
    /// Each drawn vector, its world direction and its tip on screen.
    pub arrows: Vec<(VectorKind, Vec3, Vec2)>,
    /// `theta` (n, l) and `alpha` (r, v) in degrees, when a light is involved.
    pub angles: Option<(f32, f32)>,
    /// True when `t` was asked for but does not exist (total internal reflection).
    pub total_internal_reflection: bool,
    /// The drawn angle arcs: name (`θ` or `α`), the value in degrees as printed, and the
    /// distance on screen between the arc's two ends (0 for a zero angle).
    pub arcs: Vec<(String, f32, f32)>,
}

/// Everything [`draw_overlays`] drew.
#[derive(Clone, Debug, PartialEq)]
pub struct OverlayResult {
    /// One entry per overlay.
    pub overlays: Vec<OverlayGeometry>,
    /// Every label as placed: its text, color (8-bit RGB) and box.
    pub labels: Vec<(String, [u8; 3], Bounds)>,
}

/// The surface point and normal an overlay starts from, and the side seen.
struct Anchor {
    p: Vec3,
    n: Vec3,
    facing: Facing,
    object: usize,
}

/// Projects a world point to pixel coordinates.
fn to_screen(vp: &Mat4, width: usize, height: usize, q: Vec3) -> Vec2 {
    let c = *vp * q.extend(1.0);
    let ndc = c.truncate() / c.w;
    Vec2::new(
        (ndc.x + 1.0) * 0.5 * width as f32,
        (1.0 - ndc.y) * 0.5 * height as f32,
    )
}

/// The surface point nearest to `q` over all triangles (world space), with the interpolated
/// vertex normal there.
fn nearest_surface(prepared: &Prepared, q: Vec3) -> Option<Anchor> {
    let mut best: Option<(f32, Anchor)> = None;
    for (object, mesh) in prepared.meshes.iter().enumerate() {
        let base = prepared.vertices.object_start[object];
        for tri in &mesh.triangles {
            let i = tri.map(|i| base + i as usize);
            let w = i.map(|k| prepared.vertices.world[k]);
            let (c, b) = closest_point_on_triangle(q, w);
            let d = (c - q).length_squared();
            if best.as_ref().is_none_or(|(bd, _)| d < *bd) {
                let n = prepared.vertices.normal[i[0]] * b[0]
                    + prepared.vertices.normal[i[1]] * b[1]
                    + prepared.vertices.normal[i[2]] * b[2];
                best = Some((
                    d,
                    Anchor {
                        p: c,
                        n: n.normalize_or_zero(),
                        facing: Facing::Front,
                        object,
                    },
                ));
            }
        }
    }
    best.map(|(_, a)| a)
}

/// The closest point to `q` on triangle `w` and its barycentric weights (Ericson's method).
fn closest_point_on_triangle(q: Vec3, w: [Vec3; 3]) -> (Vec3, [f32; 3]) {
    let (a, b, c) = (w[0], w[1], w[2]);
    let (ab, ac, ap) = (b - a, c - a, q - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = q - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let cp = q - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = d2 / (d2 - d6);
        return (a + ac * t, [1.0 - t, 0.0, t]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * t, [0.0, 1.0 - t, t]);
    }
    let denom = va + vb + vc;
    if denom == 0.0 || !denom.is_finite() {
        return (a, [1.0, 0.0, 0.0]);
    }
    let (v, t) = (vb / denom, vc / denom);
    (a + ab * v + ac * t, [1.0 - v - t, v, t])
}

/// Spherical interpolation between unit vectors `a` and `b` (linear, renormalized, when they
/// are nearly parallel or opposite).
fn slerp(a: Vec3, b: Vec3, s: f32) -> Vec3 {
    let angle = angle_between(a, b);
    if angle < 1e-4 || (std::f32::consts::PI - angle) < 1e-4 {
        return (a * (1.0 - s) + b * s).normalize_or(a);
    }
    let sin = angle.sin();
    a * (((1.0 - s) * angle).sin() / sin) + b * ((s * angle).sin() / sin)
}

/// Adds one overlay's items to `figure`, returning where things went.
fn build_one(
    scene: &Scene,
    prepared: &Prepared,
    index: usize,
    overlay: &Overlay,
    kernel: Kernel,
    figure: &mut Figure,
) -> Result<OverlayGeometry, OverlayError> {
    let (width, height) = (prepared.grid.width, prepared.grid.height);
    let anchor = match overlay.at {
        OverlayAt::Pixel([x, y]) => {
            if x as usize >= width || y as usize >= height {
                return Err(OverlayError::OutsideImage {
                    index,
                    x,
                    y,
                    width,
                    height,
                });
            }
            let probe = prepared.probe(x as usize, y as usize, kernel);
            let hit = probe
                .and_then(|p| p.surface)
                .ok_or(OverlayError::Background { index, x, y })?;
            Anchor {
                p: hit.p,
                n: hit.n,
                facing: hit.facing,
                object: hit.object,
            }
        }
        OverlayAt::Point(q) => {
            let mut a = nearest_surface(prepared, q).ok_or(OverlayError::NoSurface { index })?;
            // The side the eye is on.
            if a.n.dot(scene.camera.eye() - a.p) < 0.0 {
                a.facing = Facing::Back;
            }
            a
        }
    };
    let lighting = scene.lighting();
    let materials = &scene.objects[anchor.object].materials;
    let (_, n) = lighting.model.side(materials, anchor.n, anchor.facing);
    let v = lighting.model.view_vector(&lighting.viewer, anchor.p);
    let l = lighting
        .lights
        .get(overlay.light)
        .map(|light| light.vector(anchor.p).0);
    let vp = prepared.view_projection;
    let p_screen = to_screen(&vp, width, height, anchor.p);
    // World length spanning `length` pixels at p's depth, across the image plane.
    let depth = (anchor.p - scene.camera.eye())
        .dot(-scene.camera.backward())
        .max(scene.camera.near());
    let pixel_size =
        2.0 * depth * (scene.camera.fov_y_deg().to_radians() / 2.0).tan() / height as f32;
    let k = overlay.length * pixel_size;
    let scale = (overlay.length / 80.0).clamp(0.5, 3.0);
    let (stroke, label_size) = (2.5 * scale, 16.0 * scale);

    let mut geometry = OverlayGeometry {
        p: anchor.p,
        p_screen,
        k,
        arrows: Vec::new(),
        angles: None,
        total_internal_reflection: false,
        arcs: Vec::new(),
    };
    let r = l.map(|l| reflect(n, l));
    let h = l.map(|l| halfway(l, v));
    let t = l.map(|l| refract(n, l, overlay.eta.0, overlay.eta.1));
    for &kind in &overlay.vectors {
        let dir = match kind {
            VectorKind::N => Some(n),
            VectorKind::V => Some(v),
            VectorKind::L => l,
            VectorKind::R => r,
            VectorKind::H => h,
            VectorKind::T => match t {
                Some(None) => {
                    geometry.total_internal_reflection = true;
                    None
                }
                other => other.flatten(),
            },
        };
        let Some(dir) = dir.filter(|d| d.length_squared() > 0.0) else {
            continue;
        };
        let tip = to_screen(&vp, width, height, anchor.p + dir * k);
        if !tip.is_finite() {
            continue;
        }
        if (tip - p_screen).length() < 0.1 * overlay.length {
            // Along the line of sight (v always is, with a local viewer): the physicist's
            // "out of the page" mark, a ring around p in the vector's color, labelled.
            let mut label = Label::new(
                format!("{} (toward the eye)", kind.label()),
                0.8 * label_size,
                vector_color(kind),
            );
            label.halo = Some(Color::WHITE);
            figure.push(Item::Arc {
                center: p_screen,
                radius: 0.14 * overlay.length,
                start_angle: 0.0,
                end_angle: std::f32::consts::TAU,
                color: vector_color(kind),
                width: 0.8 * stroke,
                halo: Some(Color::WHITE),
                label: Some(label),
            });
            geometry.arrows.push((kind, dir, tip));
            continue;
        }
        let mut arrow = Item::vector_arrow(kind, p_screen, tip, stroke, label_size);
        if let Item::Arrow { halo, .. } = &mut arrow {
            *halo = Some(Color::from_rgba(1.0, 1.0, 1.0, 0.9).unwrap_or(Color::WHITE));
        }
        figure.push(arrow);
        geometry.arrows.push((kind, dir, tip));
    }
    if geometry.total_internal_reflection {
        figure.push(Item::Text {
            text: "t: total internal reflection".into(),
            position: p_screen + Vec2::new(0.0, 2.2 * label_size),
            size: 0.8 * label_size,
            color: vector_color(VectorKind::T),
            style: crate::teach::font::FontStyle::Regular,
            anchor: crate::teach::draw::Anchor::BaselineMiddle,
            halo: Some(Color::WHITE),
        });
    }
    if let (Some(l), Some(r)) = (l, r) {
        let theta = angle_between(n, l).to_degrees();
        let alpha = angle_between(r, v).to_degrees();
        geometry.angles = Some((theta, alpha));
        if overlay.angles {
            // Each angle as an arc in 3D, in the plane of its two vectors at a third of the
            // arrow length, projected: it foreshortens with the arrows it joins.
            let radius = 0.35 * k;
            for (name, from, to, value, scale_r) in
                [("θ", n, l, theta, 1.0), ("α", r, v, alpha, 1.3)]
            {
                let shown = (value * 10.0).round() / 10.0;
                let steps = 24;
                let points: Vec<Vec2> = (0..=steps)
                    .map(|i| {
                        let s = i as f32 / steps as f32;
                        let d = slerp(from, to, if shown == 0.0 { 0.0 } else { s });
                        to_screen(&vp, width, height, anchor.p + d * (radius * scale_r))
                    })
                    .collect();
                let mut label = Label::new(
                    format!("{name} = {shown:.1}°"),
                    0.8 * label_size,
                    Color::BLACK,
                );
                label.halo = Some(Color::WHITE);
                let (first, last) = (points[0], points[steps]);
                geometry
                    .arcs
                    .push((name.to_string(), shown, (last - first).length()));
                let mid = steps / 2;
                for (i, seg) in points.windows(2).enumerate() {
                    figure.push(Item::Line {
                        from: seg[0],
                        to: seg[1],
                        color: Color::from_rgba8(30, 30, 30, 255),
                        width: 0.6 * stroke,
                        dash: None,
                        halo: Some(Color::WHITE),
                        label: (i + 1 == mid).then(|| label.clone()),
                    });
                }
            }
        }
    }
    figure.push(Item::Dot {
        center: p_screen,
        radius: 1.6 * stroke,
        color: Color::BLACK,
        halo: Some(Color::WHITE),
    });
    Ok(geometry)
}

/// Draws every overlay of `scene` over `image` (the finished frame), with one legend of the
/// vectors drawn. Returns where each overlay went.
pub fn draw_overlays(
    scene: &Scene,
    prepared: &Prepared,
    kernel: Kernel,
    image: &mut Framebuffer,
) -> Result<OverlayResult, OverlayError> {
    if scene.overlays.is_empty() {
        return Ok(OverlayResult {
            overlays: Vec::new(),
            labels: Vec::new(),
        });
    }
    let (w, h) = (image.width(), image.height());
    let canvas = || OverlayError::Canvas {
        width: w,
        height: h,
    };
    let mut figure = Figure::new(
        u32::try_from(w).map_err(|_| canvas())?,
        u32::try_from(h).map_err(|_| canvas())?,
    );
    let mut out = Vec::with_capacity(scene.overlays.len());
    for (i, o) in scene.overlays.iter().enumerate() {
        out.push(build_one(scene, prepared, i, o, kernel, &mut figure)?);
    }
    // One legend of the kinds drawn, in the corner farthest from every overlay point.
    let mut kinds: Vec<VectorKind> = Vec::new();
    for g in &out {
        for (k, _, _) in &g.arrows {
            if !kinds.contains(k) {
                kinds.push(*k);
            }
        }
    }
    kinds.sort_by_key(|k| VectorKind::ALL.iter().position(|a| a == k));
    let size = (h as f32 / 40.0).clamp(10.0, 24.0);
    let dims = legend_size(&kinds, size);
    let margin = 0.6 * size;
    let corners = [
        Vec2::splat(margin),
        Vec2::new(w as f32 - dims.x - margin, margin),
        Vec2::new(margin, h as f32 - dims.y - margin),
        Vec2::new(w as f32 - dims.x - margin, h as f32 - dims.y - margin),
    ];
    let fits = dims.x + 2.0 * margin <= w as f32 && dims.y + 2.0 * margin <= h as f32;
    if fits && !kinds.is_empty() {
        let far = |c: &Vec2| {
            let b = Bounds::new(*c, *c + dims);
            out.iter()
                .map(|g| b.distance_to(g.p_screen))
                .fold(f32::INFINITY, f32::min)
        };
        let best = corners
            .iter()
            .copied()
            .max_by(|a, b| far(a).total_cmp(&far(b)))
            .unwrap_or(corners[0]);
        legend(&mut figure, &kinds, best, size);
    }
    figure.place_labels();
    let mut pixmap = Pixmap::new(figure.width, figure.height).ok_or_else(canvas)?;
    for (dst, src) in pixmap
        .data_mut()
        .chunks_exact_mut(4)
        .zip(image.pixels().chunks_exact(3))
    {
        dst.copy_from_slice(&[src[0], src[1], src[2], 255]);
    }
    figure.render(&mut pixmap);
    for (dst, src) in image
        .pixels_mut()
        .chunks_exact_mut(3)
        .zip(pixmap.data().chunks_exact(4))
    {
        dst.copy_from_slice(&src[..3]);
    }
    let labels = figure
        .labels()
        .into_iter()
        .map(|(label, b)| {
            let c = label.color.to_color_u8();
            (label.text, [c.red(), c.green(), c.blue()], b)
        })
        .collect();
    Ok(OverlayResult {
        overlays: out,
        labels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let w = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let inside = closest_point_on_triangle(Vec3::new(0.2, 0.2, 5.0), w).0;
        assert!((inside - Vec3::new(0.2, 0.2, 0.0)).length() < 1e-6);
        assert_eq!(
            closest_point_on_triangle(Vec3::new(-1.0, -1.0, 0.0), w).0,
            Vec3::ZERO
        );
        let (c, b) = closest_point_on_triangle(Vec3::new(0.5, -3.0, 1.0), w);
        assert_eq!(c, Vec3::new(0.5, 0.0, 0.0));
        assert_eq!(b, [0.5, 0.5, 0.0]);
        let (c, _) = closest_point_on_triangle(Vec3::new(2.0, 2.0, 0.0), w);
        assert!((c - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
    }
}
