//! Meshes: the indexed triangle lists that every later stage draws, and where they come from.
//!
//! This is the stage after the scene file and before the vertex stage: it turns a Wavefront OBJ
//! file ([`obj`]) or a built-in generator ([`generators`]) into one [`Mesh`] in object space,
//! with exactly one unit normal per position and triangles wound counter-clockwise seen from
//! the front (outside). Polygons are split into triangles by [`triangulate`] (a fan for convex
//! polygons, ear clipping in the least-squares plane for concave ones), as the scene contract
//! `scene-v1.md` ("Meshes") requires.
//!
//! Normals come from [`crate::model::normals`] only: face normals are
//! [`triangle_normal`], polygon normals are the least-squares
//! plane's [`polygon_normal`](crate::model::normals::polygon_normal), smooth normals are the
//! area-weighted [`vertex_normals`](crate::model::normals::vertex_normals) and generator normals are
//! `du x dv` of their parametrization
//! ([`parametric_normal_from_partials`](crate::model::normals::parametric_normal_from_partials)).
//!
//! Where the geometry defines no normal at all (a vertex that only touches zero-area
//! triangles, a polygon whose points are collinear) the module uses [`FALLBACK_NORMAL`] as the
//! last resort; such vertices belong only to triangles the renderer skips as degenerate, so the
//! choice never shows in an image.

pub mod triangulate;
pub mod obj;
pub mod generators;

use std::sync::Arc;

use glam::Vec3;

use crate::model::normals::triangle_normal;

/// The unit normal used where nothing else defines one: `+Z`.
///
/// Every use in this module is the last step of a documented fallback chain, and only ever
/// reaches vertices of zero-area triangles, which are never drawn.
pub const FALLBACK_NORMAL: Vec3 = Vec3::Z;

/// How far `|n|` may be from 1 for [`Mesh::validate`] to accept `n` as a unit normal. Normals
/// normalized in f64 and rounded to f32 are within a few `f32::EPSILON` of unit length; the
/// tolerance is generous so that normals from other tools (rounded to 6 decimals in an OBJ
/// file, say) pass too.
const UNIT_TOLERANCE: f32 = 1e-3;

/// An indexed triangle mesh in object space.
///
/// # Guarantees (when [`Mesh::validate`] returns `Ok`)
///
/// - `normals.len() == positions.len()`: normal `k` belongs to position `k`;
/// - every position and normal is finite, every normal is unit length (within `1e-3`);
/// - every index of every triangle is `< positions.len()`;
/// - a triangle `[a, b, c]` runs counter-clockwise seen from its front (outside) side, so its
///   [`triangle_normal`] points to the front. Zero-area (degenerate) triangles may occur; they
///   have no front and the renderer skips them.
///
/// Every mesh made by [`obj::parse_obj`] and [`generators::Generator::build`] validates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions in object space.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, exactly one per position (same index).
    pub normals: Vec<Vec3>,
    /// Triangles as indices into `positions` / `normals`, counter-clockwise seen from the
    /// front (outside) side.
    pub triangles: Vec<[u32; 3]>,
    /// Where the vertex normals came from, for meshes made from formulas
    /// ([`crate::scene::formula`]); `None` for every other mesh, which costs one pointer.
    pub origin: Option<Arc<NormalOrigin>>,
}

/// How each vertex normal of a formula mesh was found (what `specula explain` reports). One
/// entry per vertex, indexed like [`Mesh::positions`].
#[derive(Clone, Debug, PartialEq)]
pub enum NormalOrigin {
    /// A parametric surface `phi(u, v)`: vertex `k` is `phi(uv[k])` and its normal is
    /// `du x dv / |du x dv|` there, or, where `pole[k]`, the limit from the neighbouring grid
    /// points (`du x dv` vanishes there).
    Parametric {
        /// The parameters `(u, v)` of each vertex (of its first copy, for a welded one).
        uv: Vec<[f32; 2]>,
        /// Whether the vertex is a pole.
        pole: Vec<bool>,
    },
    /// An implicit surface `f(x, y, z) = 0`: vertex `k` lies where `f = f[k]` (the residual
    /// after refinement) and its normal is `grad f / |grad f|` there, or, where `singular[k]`
    /// (the gradient vanishes), the mean of the adjacent faces' normals.
    Implicit {
        /// The value of `f` at each vertex.
        f: Vec<f32>,
        /// Whether the gradient vanishes there.
        singular: Vec<bool>,
    },
}

/// The scene key `normals`: which normals a mesh's vertices carry.
///
/// In a scene file: `normals = "auto"`, `"smooth"` or `"flat"` (lower case).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NormalsMode {
    /// The file's own normals: an OBJ face's `vn` where it has them, else the smooth normal;
    /// a generator's analytic normals.
    #[default]
    Auto,
    /// Smooth normals: for OBJ files the area-weighted vertex normals over all triangles
    /// (ignoring any `vn`); for generators their analytic normals.
    Smooth,
    /// Faceted: an OBJ polygon's corners all take the polygon's least-squares-plane normal; a
    /// generator's triangles each take their own face normal ([`Mesh::flatten`]).
    Flat,
}

impl Mesh {
    /// The number of triangles, `triangles.len()` (degenerate ones included).
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The faceted copy of this mesh: every triangle gets its own three vertices, all carrying
    /// its face normal [`triangle_normal`]`(p0, p1, p2)`.
    ///
    /// Triangle `k` of the result is `[3k, 3k + 1, 3k + 2]`, with the positions of triangle `k`
    /// of `self` in the same order, so winding and triangle order are kept and
    /// `result.positions.len() == 3 * result.triangle_count()`.
    ///
    /// Edge cases:
    /// - a degenerate triangle (zero area, no face normal) keeps its three vertices, all with
    ///   the normalized sum of its three original vertex normals (what smooth shading would
    ///   give its centroid), or [`FALLBACK_NORMAL`] when that sum is zero or not finite (or
    ///   the mesh has no normal for one of its vertices). It has zero area and is never drawn;
    /// - a triangle with an index out of range (a mesh that does not [`validate`](Self::validate))
    ///   is dropped rather than panicking.
    ///
    /// ```
    /// # use glam::Vec3;
    /// use specula::mesh::Mesh;
    /// let mesh = Mesh {
    ///     positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
    ///     normals: vec![Vec3::Z; 4],
    ///     triangles: vec![[0, 1, 2], [0, 3, 1]],
    ///     origin: None,
    /// };
    /// let flat = mesh.flatten();
    /// assert_eq!(flat.triangles, vec![[0, 1, 2], [3, 4, 5]]);
    /// assert_eq!(flat.normals[3], Vec3::Y); // (Z - 0) x (X - 0) = +Y
    /// ```
    #[must_use]
    pub fn flatten(&self) -> Mesh {
        let mut out = Mesh {
            positions: Vec::with_capacity(3 * self.triangles.len()),
            normals: Vec::with_capacity(3 * self.triangles.len()),
            triangles: Vec::with_capacity(self.triangles.len()),
            origin: None,
        };
        for tri in &self.triangles {
            let Some(p) = corners(&self.positions, tri) else {
                continue;
            };
            let Ok(base) = u32::try_from(out.positions.len()) else {
                break; // more than u32::MAX vertices: cannot be indexed
            };
            let n = triangle_normal(p[0], p[1], p[2]).unwrap_or_else(|| {
                corners(&self.normals, tri)
                    .and_then(|n| (n[0] + n[1] + n[2]).try_normalize())
                    .unwrap_or(FALLBACK_NORMAL)
            });
            out.positions.extend_from_slice(&p);
            out.normals.extend_from_slice(&[n; 3]);
            out.triangles.push([base, base + 1, base + 2]);
        }
        out
    }

    /// Checks the [guarantees](Mesh#guarantees): `normals.len() == positions.len()`, every
    /// position finite, every normal finite and unit length within `1e-3`, every triangle
    /// index `< positions.len()`.
    ///
    /// # Errors
    ///
    /// The first violation found, as a message naming the element, e.g.
    /// `"triangle 7 has index 12, but there are only 10 vertices"`.
    pub fn validate(&self) -> Result<(), String> {
        if self.normals.len() != self.positions.len() {
            return Err(format!(
                "{} normals for {} positions: expected exactly one normal per position",
                self.normals.len(),
                self.positions.len()
            ));
        }
        if let Some((k, p)) = self
            .positions
            .iter()
            .enumerate()
            .find(|(_, p)| !p.is_finite())
        {
            return Err(format!("position {k} is not finite: {p}"));
        }
        if let Some((k, n)) = self
            .normals
            .iter()
            .enumerate()
            .find(|(_, n)| !n.is_finite())
        {
            return Err(format!("normal {k} is not finite: {n}"));
        }
        if let Some((k, n)) = self
            .normals
            .iter()
            .enumerate()
            .find(|(_, n)| (n.length() - 1.0).abs() > UNIT_TOLERANCE)
        {
            return Err(format!(
                "normal {k} = {n} has length {}, expected a unit vector",
                n.length()
            ));
        }
        for (k, tri) in self.triangles.iter().enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i as usize >= self.positions.len()) {
                return Err(format!(
                    "triangle {k} has index {i}, but there are only {} vertices",
                    self.positions.len()
                ));
            }
        }
        Ok(())
    }
}

/// The three elements of `values` that `tri` indexes, or `None` if an index is out of range.
fn corners(values: &[Vec3], tri: &[u32; 3]) -> Option<[Vec3; 3]> {
    let get = |i: u32| values.get(i as usize).copied();
    Some([get(tri[0])?, get(tri[1])?, get(tri[2])?])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_triangles() -> Mesh {
        Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)],
            normals: vec![Vec3::Z; 4],
            triangles: vec![[0, 1, 2], [1, 3, 2]],
            origin: None,
        }
    }

    #[test]
    fn flatten_gives_each_triangle_its_face_normal() {
        let mut mesh = two_triangles();
        // Lift vertex 3 so that the second triangle tilts: its normal is no longer +Z.
        mesh.positions[3].z = 1.0;
        let flat = mesh.flatten();
        assert_eq!(flat.triangle_count(), 2);
        assert_eq!(flat.positions.len(), 6);
        assert_eq!(flat.triangles, vec![[0, 1, 2], [3, 4, 5]]);
        assert_eq!(&flat.positions[3..], &[Vec3::X, mesh.positions[3], Vec3::Y]);
        assert_eq!(&flat.normals[..3], &[Vec3::Z; 3]);
        // (p3 - p1) x (p2 - p1) = (0, 1, 1) x (-1, 1, 0) = (-1, -1, 1).
        let expected = Vec3::new(-1.0, -1.0, 1.0).normalize();
        for n in &flat.normals[3..] {
            assert!((*n - expected).length() < 1e-6, "{n}");
        }
        assert_eq!(flat.validate(), Ok(()));
    }

    #[test]
    fn flatten_of_a_degenerate_triangle_uses_its_vertex_normals_then_the_fallback() {
        let mesh = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0],
            normals: vec![Vec3::X, Vec3::Y, Vec3::Y],
            triangles: vec![[0, 1, 2]],
            origin: None,
        };
        let flat = mesh.flatten();
        let expected = Vec3::new(1.0, 2.0, 0.0).normalize();
        assert!((flat.normals[0] - expected).length() < 1e-6);
        let opposite = Mesh {
            normals: vec![Vec3::X, -Vec3::X, Vec3::ZERO],
            ..mesh
        };
        assert_eq!(opposite.flatten().normals, vec![FALLBACK_NORMAL; 3]);
    }

    #[test]
    fn flatten_drops_triangles_with_bad_indices_instead_of_panicking() {
        let mut mesh = two_triangles();
        mesh.triangles.push([0, 1, 99]);
        assert_eq!(mesh.flatten().triangle_count(), 2);
    }

    #[test]
    fn validate_accepts_a_good_mesh_and_names_each_problem() {
        assert_eq!(two_triangles().validate(), Ok(()));
        assert_eq!(Mesh::default().validate(), Ok(()));

        let mut m = two_triangles();
        m.normals.pop();
        assert!(
            m.validate()
                .unwrap_err()
                .contains("3 normals for 4 positions")
        );

        let mut m = two_triangles();
        m.positions[2].y = f32::NAN;
        assert!(m.validate().unwrap_err().contains("position 2"));

        let mut m = two_triangles();
        m.normals[1] = Vec3::new(0.0, f32::INFINITY, 0.0);
        assert!(m.validate().unwrap_err().contains("normal 1 is not finite"));

        let mut m = two_triangles();
        m.normals[3] = Vec3::new(0.0, 0.0, 2.0);
        assert!(m.validate().unwrap_err().contains("normal 3"));

        let mut m = two_triangles();
        m.triangles[1] = [1, 4, 2];
        let err = m.validate().unwrap_err();
        assert!(err.contains("triangle 1 has index 4"), "{err}");
    }
}
