//! Implicit surfaces `f(x, y, z) = 0` in a box: sampled on a grid, polygonized by marching
//! tetrahedra, vertices refined onto the surface along the gradient, normals `grad f`.
//!
//! - **Sampling**: `f` at the `(N + 1)^3` grid points of `resolution = N` cells per axis, in
//!   f64, one x row per call of the compiled program ([`Rows`]: what depends on `x` alone is
//!   computed once per z plane, what depends on neither `x` nor the point once per row) and
//!   z planes in parallel (2.1 M samples at `N = 128`).
//! - **Polygonization**: every cell is split into the six tetrahedra `[0, a, a + b, 7]` around
//!   its main diagonal (Kuhn's triangulation, the same in every cell, so neighbouring cells
//!   share their faces' triangulations). A tetrahedron whose corners change sign gives one
//!   triangle (one corner alone on its side) or two (two and two), with vertices on its
//!   crossing edges. Every edge's vertex is shared by all tetrahedra around it, so the mesh is
//!   closed wherever the surface does not leave the box: the level set of the piecewise
//!   linear interpolant is a closed 2-manifold. Samples with `f = 0` count as positive. This
//!   was chosen over marching cubes (whose 256-case table has ambiguous faces that need extra
//!   cases to stay watertight) and surface nets (one vertex per cell, non-manifold where two
//!   sheets pass through a cell): no table, and watertight by construction. Triangles run
//!   counter-clockwise seen from the side of increasing `f`.
//! - **Refinement**: each vertex starts at the linear interpolation on its edge `a -> b` and
//!   takes Newton steps with the gradient, `t -= f / (grad f . (b - a))`, kept inside a
//!   bracket of `t` whose ends have opposite signs (a step that leaves it is a bisection),
//!   until `|f| <= 1e-6 |grad f| h` (`h` the smallest cell side: the vertex is within a
//!   millionth of a cell of the surface) or [`NEWTON_STEPS`] steps.
//!   The vertex stays on its edge: free steps along the gradient (tried first) let
//!   neighbouring vertices cross and fold thin triangles over, which `normals = "flat"` then
//!   shows as dark specks. Its normal is `grad f / |grad f|` at the final point (toward
//!   increasing `f`); where the gradient vanishes (a singular point, such as the heart's
//!   cusps), the mean of the adjacent faces' normals.

use std::sync::Arc;

use glam::DVec3;
use rayon::prelude::*;

use super::expr::{Formula, FormulaError, Program, Rows};
use crate::model::normals::vertex_normals;
use crate::scene::mesh::generators::MAX_GENERATED_TRIANGLES;
use crate::scene::mesh::{FALLBACK_NORMAL, Mesh, NormalOrigin};

/// The most Newton steps per vertex. Two or three suffice where the gradient is well away
/// from zero; near a singular curve (the heart's rim, where f has a triple zero) Newton
/// converges linearly, and 8 steps left vertices off the surface with normals up to 77
/// degrees off (dark specks along the rim, found with `specula explain`). Only vertices still moving are evaluated again, so the bound costs
/// nothing on smooth surfaces; with the bisection fallback, 64 steps narrow any bracket to
/// the f64 resolution.
pub const NEWTON_STEPS: usize = 64;

/// Vertices refined per batch (one evaluation of the compiled program covers a batch).
const BATCH: usize = 256;

/// An implicit surface, validated: `f(x, y, z)`, the box (`min < max` on every axis) and the
/// cells per axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Implicit {
    /// `f(x, y, z)`; the surface is `f = 0`, the normal points toward increasing `f`.
    pub f: Formula,
    /// `[min, max]` corners of the box.
    pub bounds: [[f64; 3]; 2],
    /// Cells per axis.
    pub resolution: u32,
}

/// The six tetrahedra of a cell, as corner bit masks (x = 1, y = 2, z = 4), each a chain
/// `0 < a < a + b < 7` of subsets.
const TETS: [[u8; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

fn fail(message: String) -> FormulaError {
    FormulaError {
        key: "f".into(),
        message,
    }
}

impl Implicit {
    fn lo(&self) -> DVec3 {
        DVec3::from_array(self.bounds[0])
    }

    fn step(&self) -> DVec3 {
        (DVec3::from_array(self.bounds[1]) - self.lo()) / f64::from(self.resolution)
    }

    /// `f` at every grid point, index `(k (N + 1) + j) (N + 1) + i`.
    #[must_use]
    pub fn sample(&self) -> Vec<f64> {
        let np = self.resolution as usize + 1;
        let (lo, step) = (self.lo(), self.step());
        let xs: Vec<f64> = (0..np).map(|i| lo.x + step.x * i as f64).collect();
        let mut values = vec![0.0; np * np * np];
        values
            .par_chunks_mut(np * np)
            .enumerate()
            .for_each(|(k, plane)| {
                let z = lo.z + step.z * k as f64;
                let mut rows = Rows::new(self.f.program(), &xs);
                for (j, row) in plane.chunks_mut(np).enumerate() {
                    rows.eval(&[lo.y + step.y * j as f64, z], row);
                }
            });
        values
    }

    /// The mesh with its gradient normals and their origin.
    ///
    /// # Errors
    ///
    /// [`FormulaError`] naming `f` (or `resolution`) when `f` is not finite at a grid point, does not
    /// change sign in the box, its derivative is too large, or the mesh would have more than
    /// [`MAX_GENERATED_TRIANGLES`] triangles.
    pub fn build(&self) -> Result<Mesh, FormulaError> {
        let gradient = (0..3)
            .map(|v| self.f.derivative(v).map_err(|e| fail(e.to_string())))
            .collect::<Result<Vec<_>, _>>()?;
        // f and its gradient in one program: their common subexpressions run once.
        let f_and_gradient = Program::new(&[&self.f, &gradient[0], &gradient[1], &gradient[2]]);
        let values = self.sample();
        let np = self.resolution as usize + 1;
        let point = |index: usize| {
            let (i, j, k) = (index % np, (index / np) % np, index / (np * np));
            self.lo() + self.step() * DVec3::new(i as f64, j as f64, k as f64)
        };
        if let Some(bad) = values.par_iter().position_first(|v| !v.is_finite()) {
            let p = point(bad);
            let at = self.f.undefined_at(&p.to_array()).unwrap_or(1);
            return Err(fail(format!(
                "at character {at}: f is not finite (NaN or infinite) at (x, y, z) = ({}, {}, {}); expected f defined in the whole box",
                p.x, p.y, p.z
            )));
        }
        let negative = values.par_iter().any(|v| *v < 0.0);
        let positive = values.par_iter().any(|v| *v > 0.0);
        if !negative {
            return Err(fail(if positive {
                "f > 0 everywhere in bounds: the surface f = 0 does not cross the box; expected a box that f changes sign in".into()
            } else {
                "f = 0 at every grid point: expected an f that changes sign in the box".into()
            }));
        }
        if !values.iter().any(|v| *v >= 0.0) {
            return Err(fail(
                "f < 0 everywhere in bounds: the surface f = 0 does not cross the box; expected a box that f changes sign in".into(),
            ));
        }
        let (edges, triangles) = self.polygonize(&values)?;
        Ok(self.refine(&values, &edges, triangles, &f_and_gradient, point))
    }

    /// The crossing edges (their two grid point indices) and the triangles over them.
    #[expect(
        clippy::type_complexity,
        reason = "a private pair of plain lists, named at the one call"
    )]
    fn polygonize(&self, values: &[f64]) -> Result<(Vec<[u32; 2]>, Vec<[u32; 3]>), FormulaError> {
        let n = self.resolution as usize;
        let np = n + 1;
        let plane = np * np;
        let offset = |m: u8| {
            usize::from(m & 1) + usize::from((m >> 1) & 1) * np + usize::from(m >> 2) * plane
        };
        // Edge vertices of the z planes, per grid point and direction bit mask: plane `p` in
        // `planes[p % 2]`, each entry `(p + 1) << 32 | vertex` (an older plane's entry is
        // stale, so nothing is cleared between slabs).
        let mut planes = [vec![0u64; plane * 8], vec![0u64; plane * 8]];
        let mut edges: Vec<[u32; 2]> = Vec::new();
        let mut triangles: Vec<[u32; 3]> = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let base = k * plane + j * np + i;
                    let val: [f64; 8] = std::array::from_fn(|m| values[base + offset(m as u8)]);
                    let pos = val.iter().filter(|v| **v >= 0.0).count();
                    if pos == 0 || pos == 8 {
                        continue;
                    }
                    let mut vertex = |m1: u8, m2: u8| -> u32 {
                        let (m1, m2) = if m1 & m2 == m1 { (m1, m2) } else { (m2, m1) };
                        let dir = usize::from(m1 ^ m2);
                        let at = (j + usize::from((m1 >> 1) & 1)) * np + i + usize::from(m1 & 1);
                        let p = k + usize::from(m1 >> 2);
                        let slot = &mut planes[p % 2][at * 8 + dir];
                        let stamp = (p as u64 + 1) << 32;
                        if *slot >> 32 != p as u64 + 1 {
                            *slot = stamp | edges.len() as u64;
                            edges.push([(base + offset(m1)) as u32, (base + offset(m2)) as u32]);
                        }
                        *slot as u32
                    };
                    for tet in TETS {
                        let s = tet.map(|m| val[usize::from(m)] >= 0.0);
                        let count = s.iter().filter(|p| **p).count();
                        let mut faces: [[(u8, u8); 3]; 2] = [[(0, 0); 3]; 2];
                        let used = match count {
                            1 | 3 => {
                                let alone = (0..4)
                                    .find(|&a| s.iter().filter(|&&x| x == s[a]).count() == 1)
                                    .unwrap_or(0);
                                let mut others = [0usize; 3];
                                for (slot, o) in
                                    others.iter_mut().zip((0..4).filter(|&o| o != alone))
                                {
                                    *slot = o;
                                }
                                faces[0] = others.map(|o| (tet[alone], tet[o]));
                                1
                            }
                            2 => {
                                let (mut p, mut q) = ([0u8; 2], [0u8; 2]);
                                let (mut np_, mut nq) = (0, 0);
                                for a in 0..4 {
                                    if s[a] {
                                        p[np_] = tet[a];
                                        np_ += 1;
                                    } else {
                                        q[nq] = tet[a];
                                        nq += 1;
                                    }
                                }
                                let quad = [(p[0], q[0]), (p[0], q[1]), (p[1], q[1]), (p[1], q[0])];
                                faces[0] = [quad[0], quad[1], quad[2]];
                                faces[1] = [quad[0], quad[2], quad[3]];
                                2
                            }
                            _ => 0,
                        };
                        if used == 0 {
                            continue;
                        }
                        // Orientation, exactly, in integer cell coordinates: the triangle
                        // through the crossing edges' midpoints faces the same way as the
                        // real one (its vertices stay inside their edges, where the triangle
                        // never degenerates), and must face from the mean negative corner
                        // toward the mean positive one.
                        let ip = |m: u8| {
                            glam::I64Vec3::new(
                                i64::from(m & 1),
                                i64::from((m >> 1) & 1),
                                i64::from(m >> 2),
                            )
                        };
                        let (np_, nn) = (count as i64, 4 - count as i64);
                        let mut toward = glam::I64Vec3::ZERO;
                        for (m, positive) in tet.iter().zip(s) {
                            toward += if positive { ip(*m) * nn } else { -ip(*m) * np_ };
                        }
                        for face in &faces[..used] {
                            let t = face.map(|(a, b)| vertex(a, b));
                            let [a, b, c] = face.map(|(x, y)| ip(x) + ip(y));
                            let outward = (b - a).cross(c - a).dot(toward) > 0;
                            triangles.push(if outward { t } else { [t[0], t[2], t[1]] });
                        }
                    }
                }
            }
            if triangles.len() as u64 > MAX_GENERATED_TRIANGLES {
                return Err(FormulaError {
                    key: "resolution".into(),
                    message: format!(
                        "the surface at resolution {} has more than {MAX_GENERATED_TRIANGLES} triangles; expected a lower resolution",
                        self.resolution
                    ),
                });
            }
        }
        Ok((edges, triangles))
    }

    /// Moves every edge vertex onto the surface and gives it its gradient normal.
    fn refine(
        &self,
        values: &[f64],
        edges: &[[u32; 2]],
        triangles: Vec<[u32; 3]>,
        gradient: &Program,
        point: impl Fn(usize) -> DVec3 + Sync,
    ) -> Mesh {
        let h = self.step().min_element();
        let mut refined = vec![(DVec3::ZERO, 0.0f64, DVec3::ZERO); edges.len()];
        refined
            .par_chunks_mut(BATCH)
            .zip(edges.par_chunks(BATCH))
            .for_each(|(out, edges)| {
                // Per vertex: its edge from `a` to `b`, and a bracket [lo, hi] of the edge
                // parameter t whose ends have opposite signs of f.
                let ends: Vec<(DVec3, DVec3)> = edges
                    .iter()
                    .map(|&[a, b]| (point(a as usize), point(b as usize)))
                    .collect();
                let mut bracket: Vec<(f64, f64, bool)> = edges
                    .iter()
                    .map(|&[a, _]| (0.0, 1.0, values[a as usize] < 0.0))
                    .collect();
                let mut t: Vec<f64> = edges
                    .iter()
                    .map(|&[a, b]| {
                        let (fa, fb) = (values[a as usize], values[b as usize]);
                        if fa == fb {
                            0.5
                        } else {
                            (fa / (fa - fb)).clamp(0.0, 1.0)
                        }
                    })
                    .collect();
                let at = |t: &[f64]| -> Vec<DVec3> {
                    t.iter()
                        .zip(&ends)
                        .map(|(t, (a, b))| *a + (*b - *a) * *t)
                        .collect()
                };
                let mut fg = vec![(0.0, DVec3::ZERO); t.len()];
                // The vertices still moving; each pass evaluates f and grad f at those only,
                // and the last pass is an evaluation at the final points.
                let mut active: Vec<usize> = (0..t.len()).collect();
                for pass in 0..=NEWTON_STEPS {
                    if active.is_empty() {
                        break;
                    }
                    let points: Vec<DVec3> = active
                        .iter()
                        .map(|&q| ends[q].0 + (ends[q].1 - ends[q].0) * t[q])
                        .collect();
                    let now = self.value_and_gradient(gradient, &points);
                    let mut still = Vec::with_capacity(active.len());
                    for (&q, (f, g)) in active.iter().zip(now) {
                        fg[q] = (f, g);
                        if pass == NEWTON_STEPS
                            || f.abs() <= 1e-6 * g.length() * h
                            || !f.is_finite()
                        {
                            continue;
                        }
                        let (lo, hi, lo_negative) = &mut bracket[q];
                        if (f < 0.0) == *lo_negative {
                            *lo = t[q];
                        } else {
                            *hi = t[q];
                        }
                        // Newton on the edge: df/dt = grad f . (b - a).
                        let newton = t[q] - f / g.dot(ends[q].1 - ends[q].0);
                        t[q] = if newton > *lo && newton < *hi {
                            newton
                        } else {
                            0.5 * (*lo + *hi)
                        };
                        still.push(q);
                    }
                    active = still;
                }
                for ((o, p), (f, g)) in out.iter_mut().zip(at(&t)).zip(fg) {
                    *o = (p, f, g);
                }
            });
        let positions: Vec<_> = refined.iter().map(|r| r.0.as_vec3()).collect();
        // The faces' normals only where some gradient vanishes.
        let faces = if refined.iter().any(|r| r.2.try_normalize().is_none()) {
            vertex_normals(&positions, &triangles)
        } else {
            vec![None; positions.len()]
        };
        let mut singular = Vec::with_capacity(refined.len());
        let normals = refined
            .iter()
            .zip(&faces)
            .map(|(&(_, _, g), face)| {
                let n = g.try_normalize().map(|n| n.as_vec3());
                singular.push(n.is_none());
                n.or(*face).unwrap_or(FALLBACK_NORMAL)
            })
            .collect();
        Mesh {
            positions,
            normals,
            triangles,
            origin: Some(Arc::new(NormalOrigin::Implicit {
                f: refined.iter().map(|r| r.1 as f32).collect(),
                singular,
            })),
        }
    }

    /// `f` and its gradient at every point of `p` (one batch), from the program of `f` and
    /// its three partial derivatives.
    fn value_and_gradient(&self, gradient: &Program, p: &[DVec3]) -> Vec<(f64, DVec3)> {
        let cols: [Vec<f64>; 3] = std::array::from_fn(|a| p.iter().map(|q| q[a]).collect());
        let vars: [&[f64]; 3] = [&cols[0], &cols[1], &cols[2]];
        let mut out: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; p.len()]);
        let [f, gx, gy, gz] = &mut out;
        gradient.eval(&vars, &mut [f, gx, gy, gz]);
        (0..p.len())
            .map(|i| (out[0][i], DVec3::new(out[1][i], out[2][i], out[3][i])))
            .collect()
    }
}
