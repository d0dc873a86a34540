//! Polygon triangulation: a fan for convex polygons, ear clipping for concave ones.
//!
//! The contract (`scene-v1.md`, "Meshes"): a convex polygon is fan-triangulated from its first
//! vertex, `(0, 1, 2), (0, 2, 3), ...`; a concave one is ear-clipped in its least-squares plane,
//! so that it renders as drawn. Both keep the polygon's winding.
//!
//! The polygon is projected onto an orthonormal basis `(u, w)` of the plane whose normal is
//! `n = `[`polygon_normal`]`(points)`, with `u x w = n`. Because `polygon_normal` orients `n`
//! by the polygon's vector area, the projected polygon runs counter-clockwise (positive signed
//! area) in the `(u, w)` coordinates, and a triangle that runs counter-clockwise there has a
//! [`triangle_normal`](crate::model::normals::triangle_normal) on the side of `n`.
//!
//! All 2-D arithmetic is in f64 relative to the centroid; the input is f32, so the only
//! tolerance needed is for the f32 rounding of the input: a turn whose sine is within four f32
//! epsilons of zero counts as straight.

use glam::{DVec2, DVec3, Vec3};

use crate::model::normals::polygon_normal;

/// The sine of a turn below which consecutive edges count as collinear: a few f32 epsilons,
/// the rounding of the input coordinates (and the same threshold
/// [`crate::model::normals`] uses for degenerate triangles).
const COLLINEAR_SINE: f64 = 4.0 * f32::EPSILON as f64;

/// Triangles covering the polygon `points` (a closed loop, last point joined to the first), as
/// local indices into `points`.
///
/// - **n < 3**: no triangles.
/// - **Convex** polygon: the fan from the first vertex, `(0, 1, 2), (0, 2, 3), ...,
///   (0, n - 2, n - 1)`. Convex means, in the least-squares plane, that every turn between
///   consecutive non-zero edges is non-negative (collinear consecutive points and repeated
///   points count as convex) and not a reversal (a 180 degree spike), and that the turns add
///   up to one full turn (so a self-intersecting star such as the pentagram `{5/2}`, all of
///   whose turns are left, is not convex).
/// - **Concave** (or self-intersecting) polygon: ear clipping in the least-squares plane. An
///   ear is a strictly convex vertex whose triangle with its two neighbours contains no other
///   remaining vertex (on its boundary counts as inside; vertices at the same position as one
///   of the three corners are not counted, which lets duplicate points and bridge edges
///   through). The search walks the polygon from the last clipped vertex. If a whole lap finds
///   no ear (the polygon self-intersects), the *least bad* vertex is clipped: an unblocked
///   collinear vertex first (a zero-area triangle), otherwise the convex vertex whose
///   triangle contains the fewest other vertices (ties: the sharper-turning one), otherwise
///   the least reflex one. Each step removes one vertex, so the loop ends after `n - 3` steps
///   on every input. For a simple polygon the triangles tile it exactly: no overlap, nothing
///   outside.
/// - **No plane** ([`polygon_normal`] is `None`: all points collinear or coincident, or a
///   coordinate not finite): the fan, whose triangles are all degenerate (the renderer skips
///   and counts them).
///
/// Every result has exactly `n - 2` triangles (some may have zero area, e.g. at collinear or
/// repeated points), and every non-degenerate one runs the same way as the polygon: its
/// triangle normal agrees with `polygon_normal(points)`.
///
/// Cost: `O(n)` for a convex polygon, `O(n^2)` for ear clipping of a simple polygon, up to
/// `O(n^3)` for pathological self-intersecting ones.
///
/// ```
/// # use glam::Vec3;
/// use specula::mesh::triangulate::triangulate;
/// use specula::normals::triangle_normal;
/// let square = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
/// assert_eq!(triangulate(&square), vec![[0, 1, 2], [0, 2, 3]]);
/// // An arrow head, concave at vertex 1: the fan from vertex 0 would have a clockwise
/// // triangle (0, 1, 2) covering area outside the polygon; ear clipping cuts along 1-3.
/// let arrow = [[2., 1.], [1., 1.], [0., 2.], [0., 0.]].map(|[x, y]| Vec3::new(x, y, 0.0));
/// let tris = triangulate(&arrow);
/// assert_eq!(tris.len(), 2);
/// for [a, b, c] in tris {
///     let n = triangle_normal(arrow[a as usize], arrow[b as usize], arrow[c as usize]);
///     assert_eq!(n, Some(Vec3::Z));
/// }
/// ```
#[must_use]
pub fn triangulate(points: &[Vec3]) -> Vec<[u32; 3]> {
    let n = points.len();
    // Indices are u32: a polygon with more corners cannot be indexed at all.
    if n < 3 || u32::try_from(n).is_err() {
        return Vec::new();
    }
    if n == 3 {
        return vec![[0, 1, 2]]; // a triangle is its own fan (degenerate or not)
    }
    let Some(normal) = polygon_normal(points) else {
        return fan(n);
    };
    let flat = project(points, normal);
    if is_convex(&flat) {
        fan(n)
    } else {
        ear_clip(&flat)
    }
}

/// The fan `(0, k, k + 1)` for `k = 1 ..= n - 2`. `n` fits in u32 (checked by the caller).
fn fan(n: usize) -> Vec<[u32; 3]> {
    (1..n as u32 - 1).map(|k| [0, k, k + 1]).collect()
}

/// The points in 2-D coordinates of the plane through their centroid with normal `normal`,
/// in a basis `(u, w)` with `u x w = normal`.
fn project(points: &[Vec3], normal: Vec3) -> Vec<DVec2> {
    let n = normal.as_dvec3();
    let u = n.any_orthonormal_vector();
    let w = n.cross(u);
    let centroid = points.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / points.len() as f64;
    points
        .iter()
        .map(|p| {
            let d = p.as_dvec3() - centroid;
            DVec2::new(d.dot(u), d.dot(w))
        })
        .collect()
}

/// The convexity test documented on [`triangulate`]: every turn between consecutive non-zero
/// edges is a left turn or straight on (sine above `-COLLINEAR_SINE`), none is a reversal, and
/// the turning angles add up to one full turn.
fn is_convex(flat: &[DVec2]) -> bool {
    let edges: Vec<DVec2> = (0..flat.len())
        .map(|i| flat[(i + 1) % flat.len()] - flat[i])
        .filter(|e| *e != DVec2::ZERO)
        .collect();
    if edges.len() < 3 {
        return false;
    }
    let mut total = 0.0;
    for (i, &e1) in edges.iter().enumerate() {
        let e2 = edges[(i + 1) % edges.len()];
        let scale = e1.length() * e2.length();
        let (sine, cosine) = (e1.perp_dot(e2) / scale, e1.dot(e2) / scale);
        if sine < -COLLINEAR_SINE || (sine.abs() <= COLLINEAR_SINE && cosine < 0.0) {
            return false;
        }
        total += sine.atan2(cosine);
    }
    (total - std::f64::consts::TAU).abs() < std::f64::consts::PI
}

/// Twice the signed area of triangle `(a, b, c)`: positive when counter-clockwise.
fn cross(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// The sine of the turn at `b` on the way `a -> b -> c` (positive: left, convex for a
/// counter-clockwise polygon); 0 when an edge has zero length.
fn turn_sine(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let (e1, e2) = (b - a, c - b);
    let scale = e1.length() * e2.length();
    if scale > 0.0 {
        e1.perp_dot(e2) / scale
    } else {
        0.0
    }
}

/// Ear clipping of the counter-clockwise 2-D polygon `flat` (n >= 3), as documented on
/// [`triangulate`]. Keeps the polygon as a doubly linked ring of the remaining vertices.
fn ear_clip(flat: &[DVec2]) -> Vec<[u32; 3]> {
    let n = flat.len();
    let mut next: Vec<usize> = (0..n).map(|i| (i + 1) % n).collect();
    let mut prev: Vec<usize> = (0..n).map(|i| (i + n - 1) % n).collect();
    // Tolerance for "on the triangle's boundary": rounding of products of coordinates.
    let extent = flat
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    let on_edge = 1e-12 * extent * extent;
    let mut out = Vec::with_capacity(n - 2);
    let mut remaining = n;
    let mut current = 0;
    let mut failures = 0; // consecutive vertices tested without finding an ear

    while remaining > 3 {
        let b = current;
        let (a, c) = (prev[b], next[b]);
        let convex = turn_sine(flat[a], flat[b], flat[c]) > COLLINEAR_SINE;
        let clip = if convex && blockers(flat, &prev, &next, b, 1, on_edge) == 0 {
            Some(b)
        } else {
            failures += 1;
            if failures < remaining {
                current = c;
                None
            } else {
                Some(least_bad(flat, &prev, &next, b, remaining, on_edge))
            }
        };
        if let Some(b) = clip {
            let (a, c) = (prev[b], next[b]);
            out.push([a as u32, b as u32, c as u32]);
            next[a] = c;
            prev[c] = a;
            remaining -= 1;
            failures = 0;
            current = c;
        }
    }
    let b = current;
    out.push([prev[b] as u32, b as u32, next[b] as u32]);
    out
}

/// How many remaining vertices, other than the triangle's corners and points at the same
/// position as one of them, lie inside or on (within `on_edge`) the triangle
/// `(prev[b], b, next[b])`; counting stops at `limit`.
fn blockers(
    flat: &[DVec2],
    prev: &[usize],
    next: &[usize],
    b: usize,
    limit: usize,
    on_edge: f64,
) -> usize {
    let (a, c) = (prev[b], next[b]);
    let (pa, pb, pc) = (flat[a], flat[b], flat[c]);
    let mut count = 0;
    let mut k = next[c];
    while k != a && count < limit {
        let p = flat[k];
        if p != pa
            && p != pb
            && p != pc
            && cross(pa, pb, p) >= -on_edge
            && cross(pb, pc, p) >= -on_edge
            && cross(pc, pa, p) >= -on_edge
        {
            count += 1;
        }
        k = next[k];
    }
    count
}

/// The vertex to clip when a full lap found no ear, as documented on [`triangulate`]: an
/// unblocked collinear vertex, else the convex vertex with the fewest blockers (ties: larger
/// turn), else the least reflex vertex. `start` is any remaining vertex.
fn least_bad(
    flat: &[DVec2],
    prev: &[usize],
    next: &[usize],
    start: usize,
    remaining: usize,
    on_edge: f64,
) -> usize {
    // Rank (smaller is better): (class, blockers, -sine) with class 0 = collinear and
    // unblocked, 1 = strictly convex, 2 = reflex, or collinear but blocked.
    let mut best = (start, (3u8, usize::MAX, f64::INFINITY));
    let mut b = start;
    for _ in 0..remaining {
        let sine = turn_sine(flat[prev[b]], flat[b], flat[next[b]]);
        let count = if sine >= -COLLINEAR_SINE {
            blockers(flat, prev, next, b, remaining, on_edge)
        } else {
            usize::MAX
        };
        let class = if sine.abs() <= COLLINEAR_SINE && count == 0 {
            0
        } else if sine > COLLINEAR_SINE {
            1
        } else {
            2
        };
        let rank = (class, count, -sine);
        if rank < best.1 {
            best = (b, rank);
        }
        b = next[b];
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::normals::triangle_normal;
    use glam::Vec2;

    fn in_plane(pts: &[[f32; 2]]) -> Vec<Vec3> {
        pts.iter().map(|&[x, y]| Vec3::new(x, y, 0.0)).collect()
    }

    /// Twice the shoelace area of a 2-D polygon.
    fn shoelace(pts: &[Vec2]) -> f64 {
        (0..pts.len())
            .map(|i| {
                let (p, q) = (pts[i].as_dvec2(), pts[(i + 1) % pts.len()].as_dvec2());
                p.perp_dot(q)
            })
            .sum()
    }

    /// Even-odd point-in-polygon test.
    fn inside(p: Vec2, poly: &[Vec2]) -> bool {
        let mut odd = false;
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if p.x < x {
                    odd = !odd;
                }
            }
        }
        odd
    }

    /// Checks a triangulation of a simple polygon given in a plane through `to3d`: n - 2
    /// triangles, each index used in range, total area = shoelace area, every centroid
    /// inside the polygon, every non-degenerate triangle oriented like the polygon.
    fn check_simple(poly2d: &[Vec2], to3d: impl Fn(Vec2) -> Vec3) -> Vec<[u32; 3]> {
        let pts: Vec<Vec3> = poly2d.iter().map(|&p| to3d(p)).collect();
        let tris = triangulate(&pts);
        assert_eq!(tris.len(), pts.len() - 2);
        let normal = polygon_normal(&pts).unwrap();
        let mut area = 0.0;
        for t in &tris {
            let [a, b, c] = t.map(|i| poly2d[i as usize]);
            let signed = (b - a).as_dvec2().perp_dot((c - a).as_dvec2());
            assert!(signed >= -1e-9, "triangle {t:?} is clockwise");
            area += signed;
            if signed > 1e-9 {
                let centroid = (a + b + c) / 3.0;
                assert!(inside(centroid, poly2d), "{t:?} lies outside the polygon");
                let [p, q, r] = t.map(|i| pts[i as usize]);
                let tn = triangle_normal(p, q, r).unwrap();
                assert!(tn.dot(normal) > 0.999, "{t:?}: {tn} vs {normal}");
            }
        }
        let expected = shoelace(poly2d);
        assert!(
            (area - expected).abs() < 1e-6 * expected.abs().max(1.0),
            "{area} vs {expected}"
        );
        tris
    }

    fn v2(pts: &[[f32; 2]]) -> Vec<Vec2> {
        pts.iter().map(|&[x, y]| Vec2::new(x, y)).collect()
    }

    fn flat_xy(p: Vec2) -> Vec3 {
        Vec3::new(p.x, p.y, 0.0)
    }

    /// A tilted plane far from the origin: x' = (1, 0, 1)/sqrt2, y' = (0, 1, 0).
    fn tilted(p: Vec2) -> Vec3 {
        let s = std::f32::consts::FRAC_1_SQRT_2;
        Vec3::new(10.0 + p.x * s, -3.0 + p.y, 7.0 - p.x * s)
    }

    #[test]
    fn fewer_than_three_points_give_nothing() {
        assert!(triangulate(&[]).is_empty());
        assert!(triangulate(&[Vec3::ZERO, Vec3::X]).is_empty());
    }

    #[test]
    fn convex_polygons_are_fans_from_the_first_vertex() {
        let hexagon: Vec<Vec3> = (0..6)
            .map(|k| {
                let a = std::f32::consts::TAU * k as f32 / 6.0;
                Vec3::new(a.cos(), 0.5, -a.sin()) // counter-clockwise seen from +Y
            })
            .collect();
        let expected = vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]];
        assert_eq!(triangulate(&hexagon), expected);
        // Clockwise (seen from +Z) is still convex: the fan, wound like the polygon.
        let cw = in_plane(&[[0., 0.], [0., 1.], [1., 1.], [1., 0.]]);
        assert_eq!(triangulate(&cw), vec![[0, 1, 2], [0, 2, 3]]);
        let n = triangle_normal(cw[0], cw[1], cw[2]).unwrap();
        assert_eq!(n, -Vec3::Z);
    }

    #[test]
    fn collinear_and_repeated_points_still_count_as_convex() {
        // A square with a midpoint on the bottom edge and the top-right corner repeated.
        let pts = in_plane(&[[0., 0.], [1., 0.], [2., 0.], [2., 2.], [2., 2.], [0., 2.]]);
        assert_eq!(
            triangulate(&pts),
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]
        );
    }

    #[test]
    fn collinear_or_coincident_points_give_the_degenerate_fan() {
        let line: Vec<Vec3> = (0..5).map(|k| Vec3::X * k as f32).collect();
        assert_eq!(triangulate(&line), vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
        assert_eq!(triangulate(&[Vec3::ONE; 3]), vec![[0, 1, 2]]);
        let nan = [Vec3::ZERO, Vec3::X, Vec3::NAN, Vec3::Y];
        assert_eq!(triangulate(&nan), vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn a_pentagram_is_not_convex_even_though_every_turn_is_left() {
        let star: Vec<Vec3> = (0..5)
            .map(|k| {
                let a = std::f32::consts::TAU * (2 * k) as f32 / 5.0;
                Vec3::new(a.cos(), a.sin(), 0.0)
            })
            .collect();
        let flat = project(&star, polygon_normal(&star).unwrap());
        assert!(!is_convex(&flat));
        assert_eq!(triangulate(&star).len(), 3);
    }

    #[test]
    fn concave_l_shape_is_ear_clipped_in_its_plane() {
        let l = v2(&[[0., 0.], [2., 0.], [2., 1.], [1., 1.], [1., 2.], [0., 2.]]);
        // From (0, 0) the whole L is visible, so the fan would do; starting at (2, 0) the fan
        // triangle (2,0), (1,1), (1,2) is clockwise and covers the notch.
        let rotated: Vec<Vec2> = (0..6).map(|k| l[(k + 1) % 6]).collect();
        let tris = check_simple(&rotated, flat_xy);
        assert_ne!(tris, fan(6));
        check_simple(&rotated, tilted);
        check_simple(&l, tilted);
    }

    #[test]
    fn concave_u_shape_and_star() {
        let u = v2(&[
            [0., 0.],
            [3., 0.],
            [3., 3.],
            [2., 3.],
            [2., 1.],
            [1., 1.],
            [1., 3.],
            [0., 3.],
        ]);
        check_simple(&u, flat_xy);
        check_simple(&u, tilted);
        let star: Vec<Vec2> = (0..10)
            .map(|k| {
                let a = std::f32::consts::TAU * k as f32 / 10.0;
                let r = if k % 2 == 0 { 2.0 } else { 0.7 };
                Vec2::new(r * a.cos(), r * a.sin())
            })
            .collect();
        check_simple(&star, flat_xy);
        check_simple(&star, tilted);
        // Clockwise star: the polygon normal flips, the triangles follow.
        let cw: Vec<Vec2> = star.iter().rev().copied().collect();
        let pts: Vec<Vec3> = cw.iter().map(|&p| flat_xy(p)).collect();
        let tris = triangulate(&pts);
        assert_eq!(tris.len(), 8);
        for t in tris {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            assert_eq!(triangle_normal(a, b, c), Some(-Vec3::Z));
        }
    }

    #[test]
    fn concave_polygon_with_collinear_runs_and_duplicates() {
        // A U-shape with extra points along its edges and a repeated corner.
        let u = v2(&[
            [0., 0.],
            [1., 0.],
            [2., 0.],
            [3., 0.],
            [3., 3.],
            [3., 3.],
            [2., 3.],
            [2., 2.],
            [2., 1.],
            [1.5, 1.],
            [1., 1.],
            [1., 3.],
            [0., 3.],
            [0., 1.5],
        ]);
        check_simple(&u, flat_xy);
        check_simple(&u, tilted);
    }

    #[test]
    fn comb_with_many_teeth() {
        // A comb: a spine along the bottom with 20 narrow teeth, far from convex.
        // Tooth k spans x in [2k + 1, 2k + 2] up to y = 5; the gaps go down to y = 1.
        let mut pts = vec![Vec2::new(0.0, 0.0), Vec2::new(40.0, 0.0)];
        for k in (0..20).rev() {
            let x = 2.0 * k as f32;
            pts.extend([
                Vec2::new(x + 2.0, 5.0),
                Vec2::new(x + 1.0, 5.0),
                Vec2::new(x + 1.0, 1.0),
                Vec2::new(x, 1.0),
            ]);
        }
        assert_eq!(pts.len(), 82);
        check_simple(&pts, flat_xy);
        check_simple(&pts, tilted);
    }

    #[test]
    fn self_intersecting_and_degenerate_input_terminates_with_n_minus_2_triangles() {
        let bowtie = in_plane(&[[0., 0.], [1., 1.], [1., 0.], [0., 1.]]);
        assert_eq!(triangulate(&bowtie).len(), 2);
        // A square with a spike that goes out and back along the same line.
        let spike = in_plane(&[[0., 0.], [1., 0.], [3., 0.], [1., 0.], [1., 1.], [0., 1.]]);
        let tris = triangulate(&spike);
        assert_eq!(tris.len(), 4);
        // Many repeated points and a twist.
        let messy = in_plane(&[
            [0., 0.],
            [0., 0.],
            [2., 0.],
            [1., 1.],
            [2., 2.],
            [2., 2.],
            [0., 2.],
            [1., 1.],
            [0., 0.],
        ]);
        let tris = triangulate(&messy);
        assert_eq!(tris.len(), 7);
        for t in tris {
            assert!(t.iter().all(|&i| (i as usize) < messy.len()));
            assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
        }
    }
}
