//! Surface normals: by cross product, least-squares plane fit, implicit gradient and
//! parametric partials, plus smooth vertex normals for meshes.
//!
//! Every function returns a **unit** normal or `None` when the geometry does not define one
//! (collinear points, a vanishing gradient, a pole of a parametrization, non-finite input).
//! Orientation: counter-clockwise points, seen from the side the normal points to, give that
//! normal (the right-hand rule), matching the crate's front-face convention.

use glam::{DVec3, Vec3};

/// Relative size below which a cross product is taken to be zero: the sine of the angle
/// between the two edges (or partial derivatives) must exceed this. It is a few units of f32
/// rounding, so a triangle whose normal is dominated by rounding noise counts as degenerate.
const DEGENERATE_SINE: f64 = 4.0 * f32::EPSILON as f64;

/// The unit normal of triangle `(p0, p1, p2)`: **normalize((p1 - p0) x (p2 - p0))**.
///
/// The normal points to the side from which the vertices appear counter-clockwise. The cross
/// product is evaluated in f64, so the direction is accurate even for thin triangles.
///
/// Edge cases: `None` when the points are collinear or coincident (the sine of the angle at
/// `p0` is below a few f32 epsilons), or when any coordinate is not finite.
///
/// ```
/// # use glam::Vec3;
/// use specula::normals::triangle_normal;
/// let n = triangle_normal(Vec3::ZERO, Vec3::X, Vec3::Y).unwrap();
/// assert_eq!(n, Vec3::Z);
/// assert!(triangle_normal(Vec3::ZERO, Vec3::X, Vec3::X * 2.0).is_none());
/// ```
#[must_use]
pub fn triangle_normal(p0: Vec3, p1: Vec3, p2: Vec3) -> Option<Vec3> {
    if !(p0.is_finite() && p1.is_finite() && p2.is_finite()) {
        return None;
    }
    let e1 = p1.as_dvec3() - p0.as_dvec3();
    let e2 = p2.as_dvec3() - p0.as_dvec3();
    unit_cross(e1, e2)
}

/// `normalize(a x b)` when `a` and `b` are far enough from parallel, else `None`.
fn unit_cross(a: DVec3, b: DVec3) -> Option<Vec3> {
    let c = a.cross(b);
    let scale = a.length() * b.length();
    let len = c.length();
    if !(len.is_finite() && scale.is_finite()) || len <= DEGENERATE_SINE * scale || len == 0.0 {
        return None;
    }
    Some((c / len).as_vec3())
}

/// The unit normal of the **least-squares plane** through `points` (n >= 3).
///
/// The plane `a x + b y + c z + d = 0` is the total least-squares fit: it passes through the
/// centroid `c` and its normal `(a, b, c)` is the eigenvector of the smallest eigenvalue of the
/// scatter matrix `sum (p - c)(p - c)^T`, which minimizes the sum of squared orthogonal
/// distances. The eigenvector is found by Jacobi rotations in f64.
///
/// Orientation: the sign is chosen to agree with the polygon's vector area (Newell's method,
/// `sum p_i x p_(i+1)`), so a counter-clockwise polygon seen from the side the normal points
/// to keeps its orientation, and for a triangle the result equals [`triangle_normal`]. This
/// holds for concave polygons too. For a self-intersecting polygon whose vector area vanishes
/// (a symmetric figure-eight) the orientation is that of the first corner triangle that has a
/// normal.
///
/// Slightly non-planar polygons get the best-fitting plane; concave ones are handled because
/// only the point cloud and the vector area are used.
///
/// Edge cases: `None` for fewer than 3 points, for points that are all coincident or all
/// collinear (the second-smallest eigenvalue is negligible against the largest), and for
/// non-finite coordinates.
///
/// ```
/// # use glam::Vec3;
/// use specula::normals::polygon_normal;
/// // An L-shaped (concave) hexagon in the plane z = 2, counter-clockwise seen from +z.
/// let pts = [[0., 0.], [2., 0.], [2., 1.], [1., 1.], [1., 2.], [0., 2.]]
///     .map(|[x, y]| Vec3::new(x, y, 2.0));
/// assert!((polygon_normal(&pts).unwrap() - Vec3::Z).length() < 1e-6);
/// ```
#[must_use]
pub fn polygon_normal(points: &[Vec3]) -> Option<Vec3> {
    if points.len() < 3 || points.iter().any(|p| !p.is_finite()) {
        return None;
    }
    let pts: Vec<DVec3> = points.iter().map(|p| p.as_dvec3()).collect();
    let centroid = pts.iter().copied().sum::<DVec3>() / pts.len() as f64;
    let mut scatter = [[0.0f64; 3]; 3];
    for p in &pts {
        let d = (*p - centroid).to_array();
        for (i, row) in scatter.iter_mut().enumerate() {
            for (j, s) in row.iter_mut().enumerate() {
                *s += d[i] * d[j];
            }
        }
    }
    let (values, vectors) = symmetric_eigen3(scatter);
    // Sort eigenvalues ascending, keeping their vectors.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let (smallest, middle, largest) = (order[0], order[1], order[2]);
    let spread = values[largest];
    if !(spread.is_finite()) || spread <= 0.0 {
        return None; // all points coincide
    }
    // Collinear: the cloud has only one significant direction.
    if values[middle] <= DEGENERATE_SINE * DEGENERATE_SINE * spread {
        return None;
    }
    let mut n = DVec3::from_array(vectors[smallest]).normalize();
    // Orientation from the vector area (Newell), relative to the centroid for accuracy.
    let mut area = DVec3::ZERO;
    for (i, p) in pts.iter().enumerate() {
        let q = pts[(i + 1) % pts.len()];
        area += (*p - centroid).cross(q - centroid);
    }
    let mut side = n.dot(area);
    if side.abs() <= 1e-12 * area.length().max(spread) {
        // Vector area is (numerically) perpendicular or zero: use the first corner triangle.
        side = pts
            .windows(3)
            .map(|w| (w[1] - w[0]).cross(w[2] - w[0]))
            .find(|c| c.length() > DEGENERATE_SINE * spread)
            .map_or(1.0, |c| n.dot(c));
    }
    if side < 0.0 {
        n = -n;
    }
    Some(n.as_vec3())
}

/// Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations.
///
/// Returns the eigenvalues and, for each, its unit eigenvector (`vectors[k]` belongs to
/// `values[k]`). Converges quadratically; 32 sweeps are far more than f64 ever needs.
fn symmetric_eigen3(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..32 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if off <= f64::EPSILON * f64::EPSILON * diag || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A' = J^T A J with the rotation J in the (p, q) plane: columns, then rows.
            for row in &mut a {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (row_p, row_q) = (a[p], a[q]);
            a[p] = [0, 1, 2].map(|k| c * row_p[k] - s * row_q[k]);
            a[q] = [0, 1, 2].map(|k| s * row_p[k] + c * row_q[k]);
            for row in &mut v {
                let vp = row[p];
                let vq = row[q];
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let values = [a[0][0], a[1][1], a[2][2]];
    // Column k of v is the eigenvector of values[k].
    let vectors = [0, 1, 2].map(|k| [v[0][k], v[1][k], v[2][k]]);
    (values, vectors)
}

/// The central-difference step for a coordinate of magnitude `scale`: the cube root of the
/// machine epsilon balances the truncation error `O(h^2)` against the rounding error
/// `O(eps / h)` of a central difference; it is scaled so that the step is relative to the
/// size of the coordinates (but never below `1e-2` of a unit in absolute terms near the
/// origin, where `|p|` says nothing about the scale). Used for implicit surfaces.
fn central_step(scale: f32) -> f32 {
    f32::EPSILON.cbrt() * scale.abs().max(1e-2)
}

/// The unit normal of the implicit surface `f(x, y, z) = 0` at `p`: **normalize(grad f(p))**,
/// with the gradient estimated by central differences.
///
/// The step is `h = cbrt(eps) * max(|p|, 0.01)` on every axis. The normal points toward
/// increasing `f` (outward for `f = |p|^2 - r^2`).
///
/// Edge cases: `None` where the gradient vanishes, that is where no axis changes `f` by more
/// than the rounding of `f` itself over the step (the center of `|p|^2 - r^2`, the apex of a
/// cone), and where `f` or `p` is not finite. `p` need not lie exactly on the surface.
///
/// ```
/// # use glam::Vec3;
/// use specula::normals::implicit_normal;
/// let sphere = |q: Vec3| q.length_squared() - 4.0;
/// let p = Vec3::new(0.0, 2.0, 0.0);
/// assert!((implicit_normal(sphere, p).unwrap() - Vec3::Y).length() < 1e-4);
/// assert!(implicit_normal(sphere, Vec3::ZERO).is_none());
/// ```
#[must_use]
pub fn implicit_normal(f: impl Fn(Vec3) -> f32, p: Vec3) -> Option<Vec3> {
    if !p.is_finite() {
        return None;
    }
    let h = central_step(p.length());
    let mut grad = Vec3::ZERO;
    let mut meaningful = false;
    for axis in 0..3 {
        let mut e = Vec3::ZERO;
        e[axis] = h;
        let (fp, fm) = (f(p + e), f(p - e));
        if !(fp.is_finite() && fm.is_finite()) {
            return None;
        }
        let diff = fp - fm;
        // A difference within the rounding of the values themselves carries no gradient.
        if diff.abs() > 4.0 * f32::EPSILON * fp.abs().max(fm.abs()) {
            meaningful = true;
        }
        grad[axis] = diff / (2.0 * h);
    }
    if !meaningful {
        return None;
    }
    grad.try_normalize()
}

/// The unit normal of an implicit surface from its **analytic gradient**:
/// `normalize(grad(p))`, `None` where the gradient is zero or not finite.
///
/// ```
/// # use glam::Vec3;
/// let grad = |q: Vec3| 2.0 * q; // of |q|^2 - r^2
/// let n = specula::normals::implicit_normal_from_gradient(grad, Vec3::new(0.0, 0.0, 3.0));
/// assert_eq!(n, Some(Vec3::Z));
/// ```
#[must_use]
pub fn implicit_normal_from_gradient(grad: impl Fn(Vec3) -> Vec3, p: Vec3) -> Option<Vec3> {
    grad(p).try_normalize()
}

/// The unit normal of the parametric surface `phi(u, v)` at `(u, v)`:
/// **normalize(dphi/du x dphi/dv)**, with both partials by central differences.
///
/// The steps are `cbrt(eps) * max(|u|, 1)` and likewise for `v`. Orientation follows the
/// parametrization: `du x dv` (for the spec's sphere `r (sin t sin f, cos t, sin t cos f)` with
/// `u = t`, `v = f` that is outward).
///
/// Edge cases: `None` where the cross product vanishes, i.e. one partial is zero (its change
/// over the step is within the rounding of the points) or the two are parallel (a sphere's
/// poles, where every `v` maps to the same point), or where a value is not finite.
///
/// ```
/// # use glam::Vec3;
/// use specula::normals::parametric_normal;
/// let sphere = |t: f32, f: f32| Vec3::new(t.sin() * f.sin(), t.cos(), t.sin() * f.cos());
/// let n = parametric_normal(sphere, 1.0, 2.0).unwrap();
/// assert!((n - sphere(1.0, 2.0)).length() < 1e-4);
/// assert!(parametric_normal(sphere, 0.0, 2.0).is_none()); // the north pole
/// ```
#[must_use]
pub fn parametric_normal(phi: impl Fn(f32, f32) -> Vec3, u: f32, v: f32) -> Option<Vec3> {
    if !(u.is_finite() && v.is_finite()) {
        return None;
    }
    // Parameters are usually angles or unit-range coordinates: their scale is 1, not |u|.
    let hu = f32::EPSILON.cbrt() * u.abs().max(1.0);
    let hv = f32::EPSILON.cbrt() * v.abs().max(1.0);
    let center = phi(u, v);
    let (u_plus, u_minus) = (phi(u + hu, v), phi(u - hu, v));
    let (v_plus, v_minus) = (phi(u, v + hv), phi(u, v - hv));
    // A partial whose change over the step is within the rounding of the points themselves
    // has vanished (the poles of a sphere, where f32 sin(pi) is 1e-7 rather than 0).
    let size = [center, u_plus, u_minus, v_plus, v_minus]
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0f32, f32::max);
    let rounding = 4.0 * f32::EPSILON * size;
    let (du2, dv2) = (u_plus - u_minus, v_plus - v_minus);
    if du2.abs().max_element() <= rounding || dv2.abs().max_element() <= rounding {
        return None;
    }
    parametric_normal_from_partials(du2 / (2.0 * hu), dv2 / (2.0 * hv))
}

/// The unit normal from **analytic partial derivatives**: `normalize(du x dv)`, `None` when
/// they are parallel, zero or not finite.
///
/// ```
/// # use glam::Vec3;
/// let n = specula::normals::parametric_normal_from_partials(Vec3::X, Vec3::Y);
/// assert_eq!(n, Some(Vec3::Z));
/// ```
#[must_use]
pub fn parametric_normal_from_partials(du: Vec3, dv: Vec3) -> Option<Vec3> {
    if !(du.is_finite() && dv.is_finite()) {
        return None;
    }
    unit_cross(du.as_dvec3(), dv.as_dvec3())
}

/// Smooth per-vertex normals of an indexed triangle mesh: for each vertex, the normalized sum
/// of the **area-weighted** normals `(p1 - p0) x (p2 - p0)` of the triangles that use it.
///
/// Area weighting (rather than angle weighting) is what the llvmpipe harness and most modelling
/// tools use, so specula's smooth shading matches them. Sums are kept in f64.
///
/// Edge cases: a vertex used by no triangle of non-zero area gets `None` (the caller decides a
/// fallback, typically the face normal); triangles with an out-of-range index are ignored, as
/// are non-finite positions.
///
/// ```
/// # use glam::Vec3;
/// use specula::normals::vertex_normals;
/// // Two triangles folded 90 degrees along the x axis.
/// let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
/// let n = vertex_normals(&p, &[[0, 1, 2], [0, 3, 1]]);
/// let shared = Vec3::new(0.0, 1.0, 1.0).normalize();
/// assert!((n[0].unwrap() - shared).length() < 1e-6);
/// assert_eq!(n[2], Some(Vec3::Z));
/// ```
#[must_use]
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Option<Vec3>> {
    let mut sums = vec![DVec3::ZERO; positions.len()];
    for tri in triangles {
        let Some(p) = tri
            .map(|i| positions.get(i as usize).copied())
            .iter()
            .copied()
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        if p.iter().any(|q| !q.is_finite()) {
            continue;
        }
        let c = (p[1].as_dvec3() - p[0].as_dvec3()).cross(p[2].as_dvec3() - p[0].as_dvec3());
        for &i in tri {
            sums[i as usize] += c;
        }
    }
    sums.into_iter()
        .map(|s| s.try_normalize().map(DVec3::as_vec3))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_normal_follows_the_right_hand_rule() {
        assert_eq!(
            triangle_normal(Vec3::ZERO, Vec3::Y, Vec3::X),
            Some(-Vec3::Z)
        );
        let n = triangle_normal(Vec3::X, Vec3::Y, Vec3::Z).unwrap();
        assert!((n - Vec3::ONE.normalize()).length() < 1e-6);
    }

    #[test]
    fn triangle_normal_rejects_degenerate_input() {
        assert!(triangle_normal(Vec3::ONE, Vec3::ONE, Vec3::ONE).is_none());
        assert!(triangle_normal(Vec3::ZERO, Vec3::ONE, Vec3::ONE * 7.0).is_none());
        assert!(triangle_normal(Vec3::NAN, Vec3::X, Vec3::Y).is_none());
        assert!(triangle_normal(Vec3::INFINITY, Vec3::X, Vec3::Y).is_none());
    }

    #[test]
    fn thin_but_real_triangle_keeps_its_normal() {
        let n = triangle_normal(
            Vec3::ZERO,
            Vec3::new(1000.0, 0.0, 0.0),
            Vec3::new(500.0, 0.01, 0.0),
        );
        assert_eq!(n, Some(Vec3::Z));
    }

    #[test]
    fn polygon_normal_rejects_degenerate_input() {
        assert!(polygon_normal(&[Vec3::X, Vec3::Y]).is_none());
        assert!(polygon_normal(&[Vec3::ONE; 5]).is_none());
        let line: Vec<Vec3> = (0..6)
            .map(|i| Vec3::new(1.0, 2.0, 3.0) * i as f32)
            .collect();
        assert!(polygon_normal(&line).is_none());
        assert!(polygon_normal(&[Vec3::X, Vec3::Y, Vec3::new(0.0, f32::NAN, 0.0)]).is_none());
    }

    #[test]
    fn polygon_normal_of_clockwise_square_points_down() {
        let pts = [Vec3::ZERO, Vec3::Y, Vec3::new(1.0, 1.0, 0.0), Vec3::X];
        assert!((polygon_normal(&pts).unwrap() + Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn polygon_normal_of_a_tilted_concave_star() {
        // A 5-pointed star (concave decagon), counter-clockwise, rotated into a tilted plane.
        let axis = Vec3::new(1.0, 2.0, 0.5).normalize();
        let rot = glam::Quat::from_axis_angle(axis, 1.1);
        let pts: Vec<Vec3> = (0..10)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / 10.0;
                let r = if i % 2 == 0 { 2.0 } else { 0.8 };
                rot * Vec3::new(r * a.cos(), r * a.sin(), 0.0) + Vec3::splat(5.0)
            })
            .collect();
        let n = polygon_normal(&pts).unwrap();
        assert!((n - rot * Vec3::Z).length() < 1e-5, "{n:?}");
    }

    #[test]
    fn figure_eight_still_gets_a_unit_normal() {
        let pts = [
            Vec3::ZERO,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let n = polygon_normal(&pts).unwrap();
        assert!((n.z.abs() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn jacobi_recovers_a_diagonal_matrix() {
        let (values, vectors) =
            symmetric_eigen3([[3.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]);
        assert_eq!(values, [3.0, 1.0, 2.0]);
        assert_eq!(vectors[1], [0.0, 1.0, 0.0]);
    }

    #[test]
    fn implicit_normal_of_a_plane_and_a_vanishing_gradient() {
        let plane = |q: Vec3| q.dot(Vec3::new(0.0, 3.0, 4.0)) - 1.0;
        let n = implicit_normal(plane, Vec3::new(7.0, 0.2, 0.1)).unwrap();
        assert!((n - Vec3::new(0.0, 0.6, 0.8)).length() < 1e-4);
        assert!(implicit_normal(|_| 1.0, Vec3::ONE).is_none());
        assert!(implicit_normal(|q: Vec3| q.length_squared(), Vec3::ZERO).is_none());
        assert!(implicit_normal(|_| f32::NAN, Vec3::ONE).is_none());
        assert!(implicit_normal(|q: Vec3| q.x, Vec3::NAN).is_none());
    }

    #[test]
    fn analytic_variants_reject_zero() {
        assert!(implicit_normal_from_gradient(|_| Vec3::ZERO, Vec3::ONE).is_none());
        assert!(parametric_normal_from_partials(Vec3::X, Vec3::X * 2.0).is_none());
        assert!(parametric_normal_from_partials(Vec3::X, Vec3::ZERO).is_none());
        assert!(parametric_normal_from_partials(Vec3::NAN, Vec3::Y).is_none());
    }

    #[test]
    fn parametric_normal_of_a_plane_and_a_torus() {
        let plane = |u: f32, v: f32| Vec3::new(u, v, 0.0);
        assert_eq!(parametric_normal(plane, 3.0, -2.0), Some(Vec3::Z));
        // Torus: outer equator point faces +x when (u along the tube, v around the axis).
        let torus = |u: f32, v: f32| {
            let r = 2.0 + 0.5 * u.cos();
            Vec3::new(r * v.cos(), 0.5 * u.sin(), -r * v.sin())
        };
        let n = parametric_normal(torus, 0.0, 0.0).unwrap();
        assert!((n.abs() - Vec3::X).length() < 1e-4, "{n:?}");
    }

    #[test]
    fn vertex_normals_handle_isolated_vertices_and_bad_indices() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::splat(9.0)];
        let n = vertex_normals(&p, &[[0, 1, 2], [0, 1, 99]]);
        assert_eq!(n[0], Some(Vec3::Z));
        assert_eq!(n[3], None);
    }
}
