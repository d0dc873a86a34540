//! Parametric surfaces `(x, y, z) = phi(u, v)`: a regular grid of `nu x nv` cells, normals
//! `du x dv` from the exact partial derivatives, poles and seams welded.
//!
//! - Grid point `(i, j)`, `i = 0 ..= nu` along `u`, `j = 0 ..= nv` along `v`, is
//!   `phi(u0 + (u1 - u0) i / nu, v0 + (v1 - v0) j / nv)`, evaluated in f64, one `v` row at a
//!   time (rows in parallel).
//! - Its normal is `du x dv / |du x dv|`: the orientation follows the parametrization (swap
//!   `u` and `v` to flip it). Cell `(i, j)` gives the triangles `(a, b, c)` and `(a, c, d)`
//!   with `a = (i, j)`, `b = (i + 1, j)`, `c = (i + 1, j + 1)`, `d = (i, j + 1)`, which run
//!   counter-clockwise seen from the side `du x dv` points to (the order is reversed when one
//!   range runs backwards, so that this stays true).
//! - A **pole** is a grid point where `du x dv` is not finite or has at most [`POLE`] times the
//!   largest `|du x dv|` of the grid. Its normal is the limit from its neighbours: the
//!   normalized mean of the normals of the regular vertices next to it (grid neighbours
//!   `(i +- 1, j)`, `(i, j +- 1)` of all the grid points welded with it, each vertex once). For a sphere's pole that is the
//!   mean over the whole first ring, which is the exact pole normal by symmetry. A pole with
//!   no regular neighbour takes the mean of its triangles' face normals.
//! - **Welding**: grid points on the grid's boundary that lie within [`WELD`] times the
//!   bounding box's diagonal of each other become one vertex when their normals agree
//!   (`n1 . n2 > 0.999`) or one of them is a pole: a sphere's seam and poles, a torus's two
//!   seams. Where coinciding points have opposite normals (the Mobius strip's and the Klein
//!   bottle's seam) the seam stays split and each side keeps its own normal. Triangles that
//!   welding collapses (two equal corners) are dropped.

use std::collections::HashMap;
use std::sync::Arc;

use glam::DVec3;
use rayon::prelude::*;

use super::expr::{Formula, FormulaError, Program};
use crate::model::normals::vertex_normals;
use crate::scene::mesh::{FALLBACK_NORMAL, Mesh, NormalOrigin};

/// A grid point is a pole when its `|du x dv|` is at most this fraction of the grid's largest.
pub const POLE: f64 = 1e-7;

/// Boundary points closer than this fraction of the bounding box's diagonal are the same point.
pub const WELD: f64 = 1e-6;

/// Welded normals must agree this well (`n1 . n2`, about 2.6 degrees).
const SAME_NORMAL: f64 = 0.999;

/// A parametric surface, validated: three formulas in `u` and `v`, the two ranges (each with
/// distinct, finite ends) and the cell counts.
#[derive(Clone, Debug, PartialEq)]
pub struct Parametric {
    /// `x(u, v)`, `y(u, v)`, `z(u, v)`.
    pub xyz: [Formula; 3],
    /// `[u0, u1]`.
    pub u: [f64; 2],
    /// `[v0, v1]`.
    pub v: [f64; 2],
    /// `[nu, nv]`, each >= 1, `2 nu nv` at most the generator triangle limit.
    pub segments: [u32; 2],
}

/// Position, `du`, `dv` at one grid point.
#[derive(Clone, Copy, Default)]
struct Sample {
    p: DVec3,
    du: DVec3,
    dv: DVec3,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl Parametric {
    /// The grid's parameter at index `i` of `n` along `range`.
    fn at(range: [f64; 2], i: u32, n: u32) -> f64 {
        range[0] + (range[1] - range[0]) * f64::from(i) / f64::from(n)
    }

    /// The mesh with its `du x dv` normals and their origin.
    ///
    /// # Errors
    ///
    /// [`FormulaError`] naming `x` (`y`, `z`) when a formula is not finite at a
    /// grid point, or a derivative would be too large.
    pub fn build(&self) -> Result<Mesh, FormulaError> {
        let [nu, nv] = self.segments;
        let (cols, rows) = (nu as usize + 1, nv as usize + 1);
        let mut partials = Vec::with_capacity(6);
        for (k, f) in self.xyz.iter().enumerate() {
            for var in 0..2 {
                partials.push(f.derivative(var).map_err(|e| FormulaError {
                    key: AXES[k].to_string(),
                    message: e.to_string(),
                })?);
            }
        }
        // x, x_u, x_v, y, y_u, y_v, z, z_u, z_v in one program (common subexpressions once).
        let all: Vec<&Formula> = (0..3)
            .flat_map(|k| [&self.xyz[k], &partials[2 * k], &partials[2 * k + 1]])
            .collect();
        let program = Program::new(&all);
        let us: Vec<f64> = (0..=nu).map(|i| Self::at(self.u, i, nu)).collect();
        let mut samples = vec![Sample::default(); cols * rows];
        samples
            .par_chunks_mut(cols)
            .enumerate()
            .for_each(|(j, row)| {
                let v = [Self::at(self.v, j as u32, nv)];
                let mut out: Vec<Vec<f64>> = vec![vec![0.0; cols]; 9];
                let mut outs: Vec<&mut [f64]> = out.iter_mut().map(Vec::as_mut_slice).collect();
                program.eval(&[&us, &v], &mut outs);
                for (i, s) in row.iter_mut().enumerate() {
                    for k in 0..3 {
                        s.p[k] = out[3 * k][i];
                        s.du[k] = out[3 * k + 1][i];
                        s.dv[k] = out[3 * k + 2][i];
                    }
                }
            });
        // Positions are stored in f32: a value past its range is as undefined as NaN.
        let fits = |c: f64| (c as f32).is_finite();
        if let Some(bad) = samples
            .iter()
            .position(|s| !s.p.to_array().into_iter().all(fits))
        {
            let (i, j) = (bad % cols, bad / cols);
            let uv = [us[i], Self::at(self.v, j as u32, nv)];
            let k = (0..3).find(|&k| !fits(samples[bad].p[k])).unwrap_or(0);
            let at = self.xyz[k].undefined_at(&uv).unwrap_or(1);
            return Err(FormulaError {
                key: AXES[k].to_string(),
                message: format!(
                    "at character {at}: the formula is not finite (NaN, infinite, or beyond +-3.4e38) at (u, v) = ({}, {}); expected a formula defined over the whole u and v ranges",
                    uv[0], uv[1]
                ),
            });
        }
        Ok(self.mesh(&samples, &us))
    }

    fn mesh(&self, samples: &[Sample], us: &[f64]) -> Mesh {
        let [nu, nv] = self.segments;
        let cols = nu as usize + 1;
        let cross: Vec<DVec3> = samples.iter().map(|s| s.du.cross(s.dv)).collect();
        let largest = cross
            .iter()
            .map(|c| c.length())
            .filter(|l| l.is_finite())
            .fold(0.0f64, f64::max);
        let unit: Vec<Option<DVec3>> = cross
            .iter()
            .map(|c| {
                let l = c.length();
                (l.is_finite() && l > POLE * largest).then(|| *c / l)
            })
            .collect();

        // Weld boundary points: union-find over the grid.
        let mut parent: Vec<u32> = (0..samples.len() as u32).collect();
        fn find(parent: &mut [u32], mut a: u32) -> u32 {
            while parent[a as usize] != a {
                parent[a as usize] = parent[parent[a as usize] as usize];
                a = parent[a as usize];
            }
            a
        }
        let (lo, hi) = samples.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), s| (lo.min(s.p), hi.max(s.p)),
        );
        let tol = (WELD * (hi - lo).length()).max(f64::MIN_POSITIVE);
        let cell = |p: DVec3| ((p - lo) / tol).floor().as_i64vec3();
        let boundary = (0..samples.len()).filter(|&k| {
            let (i, j) = (k % cols, k / cols);
            i == 0 || i == nu as usize || j == 0 || j == nv as usize
        });
        // Per cell of size `tol`, a few representatives (distinct normals) to weld onto.
        let mut reps: HashMap<glam::I64Vec3, Vec<u32>> = HashMap::new();
        for k in boundary {
            let c = cell(samples[k].p);
            let mut target = None;
            'search: for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let Some(list) = reps.get(&(c + glam::I64Vec3::new(dx, dy, dz))) else {
                            continue;
                        };
                        for &r in list {
                            let r = r as usize;
                            let close = samples[r].p.distance(samples[k].p) <= tol;
                            let agree = match (unit[r], unit[k]) {
                                (Some(a), Some(b)) => a.dot(b) > SAME_NORMAL,
                                _ => true,
                            };
                            if close && agree {
                                target = Some(r as u32);
                                break 'search;
                            }
                        }
                    }
                }
            }
            match target {
                Some(r) => {
                    let (a, b) = (find(&mut parent, r), find(&mut parent, k as u32));
                    parent[b as usize] = a;
                }
                None => {
                    let list = reps.entry(c).or_default();
                    if list.len() < 16 {
                        list.push(k as u32);
                    }
                }
            }
        }

        // One vertex per group, numbered in grid order of the group's first point.
        let mut index = vec![u32::MAX; samples.len()];
        let mut first = Vec::new();
        for k in 0..samples.len() {
            let root = find(&mut parent, k as u32) as usize;
            if index[root] == u32::MAX {
                index[root] = first.len() as u32;
                first.push(k);
            }
            index[k] = index[root];
        }
        let count = first.len();
        let mut sum = vec![DVec3::ZERO; count];
        let mut regular = vec![false; count];
        for k in 0..samples.len() {
            if let Some(n) = unit[k] {
                sum[index[k] as usize] += n;
                regular[index[k] as usize] = true;
            }
        }
        // Poles: the mean of the normals of the regular vertices next to any of its copies,
        // each neighbouring vertex counted once (a seam's two copies are one vertex).
        let mut around: Vec<(u32, u32)> = Vec::new(); // (pole vertex, neighbour vertex)
        for k in 0..samples.len() {
            let g = index[k];
            if regular[g as usize] {
                continue;
            }
            let (i, j) = (k % cols, k / cols);
            let steps = [
                (i > 0).then(|| k - 1),
                (i < nu as usize).then(|| k + 1),
                (j > 0).then(|| k - cols),
                (j < nv as usize).then(|| k + cols),
            ];
            for q in steps.into_iter().flatten() {
                if regular[index[q] as usize] {
                    around.push((g, index[q]));
                }
            }
        }
        around.sort_unstable();
        around.dedup();
        let unit_sum: Vec<DVec3> = sum.iter().map(|s| s.normalize_or_zero()).collect();
        for (g, q) in around {
            sum[g as usize] += unit_sum[q as usize];
        }
        let flip = (self.u[1] - self.u[0]) * (self.v[1] - self.v[0]) < 0.0;
        let mut triangles = Vec::with_capacity(2 * nu as usize * nv as usize);
        for j in 0..nv as usize {
            for i in 0..nu as usize {
                let a = index[j * cols + i];
                let b = index[j * cols + i + 1];
                let c = index[(j + 1) * cols + i + 1];
                let d = index[(j + 1) * cols + i];
                for t in [[a, b, c], [a, c, d]] {
                    if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                        triangles.push(if flip { [t[0], t[2], t[1]] } else { t });
                    }
                }
            }
        }
        let positions: Vec<_> = first.iter().map(|&k| samples[k].p.as_vec3()).collect();
        // The faces' normals only where a pole has no regular neighbour.
        let faces = if sum.iter().any(|s| s.try_normalize().is_none()) {
            vertex_normals(&positions, &triangles)
        } else {
            vec![None; positions.len()]
        };
        let normals = sum
            .iter()
            .zip(&faces)
            .map(|(s, face)| {
                s.try_normalize()
                    .map(|n| n.as_vec3())
                    .or(*face)
                    .unwrap_or(FALLBACK_NORMAL)
            })
            .collect();
        let uv = first
            .iter()
            .map(|&k| {
                let j = (k / cols) as u32;
                [us[k % cols] as f32, Self::at(self.v, j, nv) as f32]
            })
            .collect();
        Mesh {
            positions,
            normals,
            triangles,
            origin: Some(Arc::new(NormalOrigin::Parametric {
                uv,
                pole: regular.iter().map(|r| !r).collect(),
            })),
        }
    }
}
