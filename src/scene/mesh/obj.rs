//! Wavefront OBJ files: `v`, `vn` and `f`, polygons triangulated, normals by [`NormalsMode`].
//!
//! # What is read
//!
//! - `v x y z [w]`: a position; exactly 3 or 4 finite numbers, `w` is checked and ignored.
//! - `vn x y z`: a normal; exactly 3 finite numbers, not all zero; normalized (in f64).
//! - `vt u [v [w]]`: a texture coordinate; 1 to 3 finite numbers, checked and ignored.
//! - `f c1 c2 c3 ...`: a polygon of at least 3 corners, each `v`, `v/vt`, `v//vn` or
//!   `v/vt/vn`. Indices are 1-based; a positive index may refer to an element defined
//!   anywhere in the file (checked after the whole file is read, reported with the face's
//!   line); a negative index counts back from the last element defined so far (`-1` is the
//!   latest). Texture indices (`vt`) are checked the same way and then ignored. Within one
//!   face either every corner has a `vn` or none has.
//! - Ignored: `vp`, `o`, `g`, `s`, `mtllib`, `usemtl`, `l`, `p`, comments (`#` to the end
//!   of the line) and blank lines. Several objects or groups are concatenated into one mesh.
//! - Any other statement is an error: "unsupported OBJ statement `xyz`".
//!
//! Lines may end in `\n` or `\r\n`. A line whose content (after its comment is removed) ends
//! in a backslash `\` continues on the next line: the two are joined with a space, and errors
//! are reported at the line where the statement starts. A UTF-8 byte order mark at the start
//! of a file is skipped.
//!
//! # Triangles and normals
//!
//! Every face is split by [`triangulate`] (fan if convex, else ear clipping) into triangles
//! that keep its winding. The normals depend on the mode:
//!
//! - [`NormalsMode::Auto`], face with `vn`: the file's normals; output vertices are shared by
//!   faces that use the same (position, normal) pair.
//! - [`NormalsMode::Smooth`], or `Auto` for a face without `vn`: the area-weighted smooth
//!   normal [`vertex_normals`] over **all** triangles of the file (after triangulation), by
//!   position index; output vertices are shared by position. Where that normal is undefined
//!   (the position only touches zero-area triangles) the vertex takes the least-squares-plane
//!   normal of the first polygon that uses it, or [`FALLBACK_NORMAL`] if that has none.
//! - [`NormalsMode::Flat`]: each polygon's corners take the polygon's least-squares-plane
//!   normal [`polygon_normal`] (one normal for all triangles of a polygon, even a non-planar
//!   one), or [`FALLBACK_NORMAL`] if the polygon has no plane; no vertex is shared between
//!   polygons (one vertex per corner).
//!
//! Output vertices are numbered in order of first use, face by face and corner by corner;
//! positions no face uses are dropped. A file without faces is a valid empty mesh.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};

use super::triangulate::triangulate;
use super::{FALLBACK_NORMAL, Mesh, NormalsMode};
use crate::model::normals::{polygon_normal, vertex_normals};
use crate::scene::file::{MAX_MESH_BYTES, read_regular};

/// A syntax or reference error in OBJ text, at a 1-based line.
///
/// `message` says what was found and what was expected, e.g.
/// ``"face corner `7//2`: position index 7 is out of range (the file has 4 positions)"``.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct ObjError {
    /// The 1-based line where the offending statement starts.
    pub line: usize,
    /// What was wrong and what was expected.
    pub message: String,
}

/// Why an OBJ file could not be loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be opened or read.
    #[error("cannot read mesh file {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The path names a directory.
    #[error("mesh file {} is a directory, expected a Wavefront OBJ file", path.display())]
    IsDirectory {
        /// The directory.
        path: PathBuf,
    },
    /// The file is not UTF-8 text, or contains a NUL byte.
    #[error(
        "mesh file {} is not a text file (invalid UTF-8 or NUL byte at line {line}); \
         expected a Wavefront OBJ file",
        path.display()
    )]
    NotText {
        /// The file.
        path: PathBuf,
        /// The 1-based line of the first bad byte.
        line: usize,
    },
    /// The text is not valid OBJ (see [`ObjError`]).
    #[error("{}:{line}: {message}", path.display())]
    Obj {
        /// The file.
        path: PathBuf,
        /// The 1-based line of the offending statement.
        line: usize,
        /// What was wrong and what was expected.
        message: String,
    },
}

/// Reads the OBJ file at `path` and builds its mesh with [`parse_obj`].
///
/// # Errors
///
/// [`MeshError::IsDirectory`] for a directory, [`MeshError::Io`] when it cannot be read,
/// [`MeshError::NotText`] for bytes that are not UTF-8 or contain NUL (binary files), and
/// [`MeshError::Obj`] for the errors of [`parse_obj`], each naming the file.
pub fn load_obj(path: &Path, mode: NormalsMode) -> Result<Mesh, MeshError> {
    if path.is_dir() {
        return Err(MeshError::IsDirectory {
            path: path.to_path_buf(),
        });
    }
    let bytes = read_regular(path, MAX_MESH_BYTES).map_err(|source| MeshError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let line_at = |offset: usize| 1 + bytes[..offset].iter().filter(|&&b| b == b'\n').count();
    let text = std::str::from_utf8(&bytes).map_err(|e| MeshError::NotText {
        path: path.to_path_buf(),
        line: line_at(e.valid_up_to()),
    })?;
    if let Some(offset) = text.find('\0') {
        return Err(MeshError::NotText {
            path: path.to_path_buf(),
            line: line_at(offset),
        });
    }
    parse_obj(text, mode).map_err(|e| MeshError::Obj {
        path: path.to_path_buf(),
        line: e.line,
        message: e.message,
    })
}

/// One face corner: 0-based position index and, if given, 0-based texture coordinate and
/// normal indices. Positive file indices are only range-checked once the whole file is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Corner {
    position: u32,
    texcoord: Option<u32>,
    normal: Option<u32>,
}

/// A face as read, with its line for later error messages.
struct Face {
    line: usize,
    corners: Vec<Corner>,
}

/// Counts of the elements defined so far, for negative (relative) indices.
#[derive(Default)]
struct Counts {
    positions: usize,
    normals: usize,
    texcoords: usize,
}

/// Parses Wavefront OBJ `text` into one mesh, as described in the [module docs](self).
///
/// # Errors
///
/// An [`ObjError`] naming the line and what was expected, for: an unsupported statement; a
/// `v` without exactly 3 or 4 numbers or a `vn` without exactly 3; a number that does not
/// parse or is not finite (`nan`, `inf`, or beyond the f32 range); a zero-length `vn`; a face
/// with fewer than 3 corners; a corner that is not `v`, `v/vt`, `v//vn` or `v/vt/vn`; an index
/// that does not parse, is 0, or is out of range; a face mixing corners with and without
/// `vn`; more elements than u32 indices can address.
///
/// ```
/// use specula::mesh::{obj::parse_obj, NormalsMode};
/// let mesh = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", NormalsMode::Auto).unwrap();
/// assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
/// assert_eq!(mesh.normals, vec![glam::Vec3::Z; 3]);
/// let err = parse_obj("v 0 0 0\nf 1 2 3\n", NormalsMode::Auto).unwrap_err();
/// assert_eq!(err.line, 2);
/// ```
pub fn parse_obj(text: &str, mode: NormalsMode) -> Result<Mesh, ObjError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut positions: Vec<Vec3> = Vec::new();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut faces: Vec<Face> = Vec::new();
    let mut counts = Counts::default();

    for (line, statement) in statements(text) {
        let err = |message: String| ObjError { line, message };
        let mut tokens = statement.split_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        let args: Vec<&str> = tokens.collect();
        match keyword {
            "v" => {
                if !(args.len() == 3 || args.len() == 4) {
                    return Err(err(format!(
                        "`v` needs 3 numbers x y z (and optionally w), found {} value(s)",
                        args.len()
                    )));
                }
                let mut xyz = [0.0f32; 3];
                for (k, token) in args.iter().enumerate() {
                    let value = number(token, "v", ["x", "y", "z", "w"][k]).map_err(err)?;
                    if let Some(slot) = xyz.get_mut(k) {
                        *slot = value;
                    }
                }
                positions.push(Vec3::from_array(xyz));
                counts.positions += 1;
            }
            "vn" => {
                if args.len() != 3 {
                    return Err(err(format!(
                        "`vn` needs exactly 3 numbers x y z, found {} value(s)",
                        args.len()
                    )));
                }
                let mut xyz = [0.0f64; 3];
                for (slot, (token, axis)) in xyz.iter_mut().zip(args.iter().zip(["x", "y", "z"])) {
                    *slot = f64::from(number(token, "vn", axis).map_err(err)?);
                }
                let Some(n) = DVec3::from_array(xyz).try_normalize() else {
                    return Err(err(format!(
                        "`vn {}` has zero length, expected a nonzero normal direction",
                        args.join(" ")
                    )));
                };
                normals.push(n.as_vec3());
                counts.normals += 1;
            }
            "vt" => {
                // Checked like `v` and `vn`, then ignored (specula has no textures).
                if args.is_empty() || args.len() > 3 {
                    return Err(err(format!(
                        "`vt` needs 1 to 3 numbers u [v [w]], found {} value(s)",
                        args.len()
                    )));
                }
                for (token, axis) in args.iter().zip(["u", "v", "w"]) {
                    number(token, "vt", axis).map_err(err)?;
                }
                counts.texcoords += 1;
            }
            "f" => {
                if args.len() < 3 {
                    return Err(err(format!(
                        "a face needs at least 3 corners, found {}",
                        args.len()
                    )));
                }
                let corners = args
                    .iter()
                    .map(|token| corner(token, &counts))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(err)?;
                let with_normal = corners.iter().filter(|c| c.normal.is_some()).count();
                if with_normal != 0 && with_normal != corners.len() {
                    return Err(err(format!(
                        "face mixes corners with and without a normal (`{}`): expected either \
                         `v//vn` / `v/vt/vn` on every corner or on none",
                        args.join(" ")
                    )));
                }
                faces.push(Face { line, corners });
            }
            "vp" | "o" | "g" | "s" | "mtllib" | "usemtl" | "l" | "p" => {}
            other => {
                return Err(err(format!(
                    "unsupported OBJ statement `{other}` (expected v, vn, f, or one of the \
                     ignored vt, vp, o, g, s, mtllib, usemtl, l, p)"
                )));
            }
        }
    }

    // Forward references: every index must now be in range.
    let too_many = |what: &str, count: usize| {
        if u32::try_from(count).is_err() {
            Err(ObjError {
                line: text.lines().count(),
                message: format!("{count} {what}: more than u32 indices can address"),
            })
        } else {
            Ok(())
        }
    };
    too_many("positions", positions.len())?;
    too_many("normals", normals.len())?;
    for face in &faces {
        for (k, c) in face.corners.iter().enumerate() {
            // Only positive indices can be out of range here (relative ones were checked as
            // they were read), so index + 1 is the number written in the file.
            let check = |what: &str, index: Option<u32>, count: usize| match index {
                Some(i) if i as usize >= count => Err(ObjError {
                    line: face.line,
                    message: format!(
                        "face corner `{}`: {what} index {} is out of range (the file has {count} \
                         {what}s)",
                        corner_token(text, face.line, k),
                        u64::from(i) + 1
                    ),
                }),
                _ => Ok(()),
            };
            check("position", Some(c.position), positions.len())?;
            check("texture coordinate", c.texcoord, counts.texcoords)?;
            check("normal", c.normal, normals.len())?;
        }
    }
    build(&positions, &normals, &faces, mode)
}

/// The logical lines of `text`: `(first physical line, content)`, with comments removed, CR
/// stripped, and backslash continuations joined with a space (borrowed unless joined).
fn statements(text: &str) -> Vec<(usize, Cow<'_, str>)> {
    let mut out = Vec::new();
    let mut pending: Option<(usize, String)> = None;
    for (k, raw) in text.split('\n').enumerate() {
        let raw = raw.strip_suffix('\r').unwrap_or(raw);
        let content = raw.split('#').next().unwrap_or("").trim_end();
        let (content, continues) = match content.strip_suffix('\\') {
            Some(head) => (head, true),
            None => (content, false),
        };
        match (pending.take(), continues) {
            (None, false) => out.push((k + 1, Cow::Borrowed(content))),
            (None, true) => pending = Some((k + 1, content.to_owned())),
            (Some((line, mut joined)), more) => {
                joined.push(' ');
                joined.push_str(content);
                if more {
                    pending = Some((line, joined));
                } else {
                    out.push((line, Cow::Owned(joined)));
                }
            }
        }
    }
    if let Some((line, joined)) = pending {
        out.push((line, Cow::Owned(joined))); // a continuation on the last line
    }
    out
}

/// The text of corner `k` (0-based) of the face statement starting at `line`, for error
/// messages (faces do not keep their text: this re-reads it on the error path only).
fn corner_token(text: &str, line: usize, k: usize) -> String {
    statements(text)
        .into_iter()
        .find(|(l, _)| *l == line)
        .and_then(|(_, statement)| statement.split_whitespace().nth(k + 1).map(str::to_owned))
        .unwrap_or_else(|| format!("#{}", k + 1))
}

/// A finite f32 from `token`, the `axis` coordinate of statement `keyword`.
fn number(token: &str, keyword: &str, axis: &str) -> Result<f32, String> {
    match token.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!(
            "`{keyword}` {axis} coordinate `{token}` is not finite, expected a finite number"
        )),
        Err(_) => Err(format!(
            "`{keyword}` {axis} coordinate `{token}` is not a number"
        )),
    }
}

/// Parses one face corner `v`, `v/vt`, `v//vn` or `v/vt/vn` (indices resolved to 0-based).
fn corner(token: &str, counts: &Counts) -> Result<Corner, String> {
    let parts: Vec<&str> = token.split('/').collect();
    let form_error =
        || format!("face corner `{token}` is not of the form v, v/vt, v//vn or v/vt/vn");
    let (v, vt, vn) = match parts.as_slice() {
        [v] => (*v, None, None),
        [v, vt] => (*v, Some(*vt), None),
        [v, "", vn] => (*v, None, Some(*vn)),
        [v, vt, vn] => (*v, Some(*vt), Some(*vn)),
        _ => return Err(form_error()),
    };
    if v.is_empty() || vt == Some("") || vn == Some("") {
        return Err(form_error());
    }
    let position = index(v, "position", counts.positions, token)?;
    let texcoord = vt
        .map(|vt| index(vt, "texture coordinate", counts.texcoords, token))
        .transpose()?;
    let normal = vn
        .map(|vn| index(vn, "normal", counts.normals, token))
        .transpose()?;
    Ok(Corner {
        position,
        texcoord,
        normal,
    })
}

/// Resolves a 1-based or negative (relative) OBJ index of a `what` to a 0-based index.
/// `defined` is how many have been defined so far. Positive indices are range-checked later.
fn index(text: &str, what: &str, defined: usize, token: &str) -> Result<u32, String> {
    let value: i64 = text
        .parse()
        .map_err(|_| format!("face corner `{token}`: {what} index `{text}` is not an integer"))?;
    if value == 0 {
        return Err(format!(
            "face corner `{token}`: {what} index 0 is invalid (OBJ indices start at 1; negative \
             ones count back from the last)"
        ));
    }
    let resolved = if value > 0 {
        Some(value - 1)
    } else {
        i64::try_from(defined)
            .ok()
            .and_then(|d| d.checked_add(value))
            .filter(|&r| r >= 0)
    };
    let Some(resolved) = resolved else {
        return Err(format!(
            "face corner `{token}`: relative {what} index {value} is out of range (only \
             {defined} {what}s defined so far)"
        ));
    };
    u32::try_from(resolved).map_err(|_| {
        format!("face corner `{token}`: {what} index {value} is too large for a u32 index")
    })
}

/// How an output vertex is identified, for sharing between corners.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum Key {
    /// A corner with the file's normal: (position, normal).
    FileNormal(u32, u32),
    /// A corner with the smooth normal of its position.
    Smooth(u32),
}

/// Builds the mesh from checked faces (all indices in range, all counts fit u32).
fn build(
    positions: &[Vec3],
    normals: &[Vec3],
    faces: &[Face],
    mode: NormalsMode,
) -> Result<Mesh, ObjError> {
    // Triangulate every face once: local corner indices per face.
    let local: Vec<Vec<[u32; 3]>> = faces
        .iter()
        .map(|face| {
            let pts: Vec<Vec3> = face
                .corners
                .iter()
                .map(|c| {
                    positions
                        .get(c.position as usize)
                        .copied()
                        .unwrap_or(Vec3::ZERO)
                })
                .collect();
            triangulate(&pts)
        })
        .collect();
    let polygon_normal_of = |face: &Face| {
        let pts: Vec<Vec3> = face
            .corners
            .iter()
            .filter_map(|c| positions.get(c.position as usize).copied())
            .collect();
        polygon_normal(&pts)
    };

    let mut mesh = Mesh::default();
    let overflow = |face: &Face| ObjError {
        line: face.line,
        message: "more mesh vertices than u32 indices can address".to_owned(),
    };

    if mode == NormalsMode::Flat {
        for (face, tris) in faces.iter().zip(&local) {
            let n = polygon_normal_of(face).unwrap_or(FALLBACK_NORMAL);
            let base = u32::try_from(mesh.positions.len()).map_err(|_| overflow(face))?;
            u32::try_from(mesh.positions.len() + face.corners.len()).map_err(|_| overflow(face))?;
            for c in &face.corners {
                mesh.positions.push(
                    positions
                        .get(c.position as usize)
                        .copied()
                        .unwrap_or_default(),
                );
                mesh.normals.push(n);
            }
            mesh.triangles
                .extend(tris.iter().map(|t| t.map(|k| base + k)));
        }
        return Ok(mesh);
    }

    let uses_file_normals = |face: &Face| {
        mode == NormalsMode::Auto && face.corners.first().is_some_and(|c| c.normal.is_some())
    };
    // Smooth normals over all triangles of the file, by position index.
    let smooth = if faces.iter().all(uses_file_normals) {
        Vec::new()
    } else {
        let all: Vec<[u32; 3]> = faces
            .iter()
            .zip(&local)
            .flat_map(|(face, tris)| {
                tris.iter().map(|t| {
                    t.map(|k| {
                        face.corners
                            .get(k as usize)
                            .map_or(u32::MAX, |c| c.position)
                    })
                })
            })
            .collect();
        vertex_normals(positions, &all)
    };

    let mut ids: HashMap<Key, u32> = HashMap::new();
    for (face, tris) in faces.iter().zip(&local) {
        let file = uses_file_normals(face);
        let mut plane: Option<Option<Vec3>> = None; // this polygon's normal, computed lazily
        let mut out = Vec::with_capacity(face.corners.len());
        for c in &face.corners {
            let key = match (file, c.normal) {
                (true, Some(n)) => Key::FileNormal(c.position, n),
                _ => Key::Smooth(c.position),
            };
            let id = match ids.get(&key) {
                Some(&id) => id,
                None => {
                    let id = u32::try_from(mesh.positions.len()).map_err(|_| overflow(face))?;
                    let normal = match key {
                        Key::FileNormal(_, n) => normals.get(n as usize).copied(),
                        Key::Smooth(p) => smooth.get(p as usize).copied().flatten(),
                    };
                    let normal = normal.unwrap_or_else(|| {
                        plane
                            .get_or_insert_with(|| polygon_normal_of(face))
                            .unwrap_or(FALLBACK_NORMAL)
                    });
                    mesh.positions.push(
                        positions
                            .get(c.position as usize)
                            .copied()
                            .unwrap_or_default(),
                    );
                    mesh.normals.push(normal);
                    ids.insert(key, id);
                    id
                }
            };
            out.push(id);
        }
        mesh.triangles.extend(
            tris.iter()
                .map(|t| t.map(|k| out.get(k as usize).copied().unwrap_or(0))),
        );
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::normals::triangle_normal;

    fn parse(text: &str) -> Mesh {
        let mesh = parse_obj(text, NormalsMode::Auto).unwrap();
        assert_eq!(mesh.validate(), Ok(()));
        mesh
    }

    fn error_line(text: &str) -> (usize, String) {
        let e = parse_obj(text, NormalsMode::Auto).unwrap_err();
        (e.line, e.message)
    }

    /// A unit square in z = 0, counter-clockwise seen from +Z.
    const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

    #[test]
    fn every_corner_form_gives_the_same_triangles() {
        let normals = "vn 0 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n";
        for face in [
            "f 1 2 3 4",
            "f 1/1 2/2 3/3 4/4",
            "f 1//1 2//1 3//1 4//1",
            "f 1/1/1 2/2/1 3/3/1 4/4/1",
        ] {
            let mesh = parse(&format!("{SQUARE}{normals}{face}\n"));
            assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]], "{face}");
            assert_eq!(mesh.positions[2], Vec3::new(1.0, 1.0, 0.0), "{face}");
            assert_eq!(mesh.normals, vec![Vec3::Z; 4], "{face}");
        }
    }

    #[test]
    fn auto_uses_the_files_normals_normalized_and_shares_by_position_and_normal() {
        // Two triangles on the same positions, each with its own (non-geometric) normal.
        let text = format!("{SQUARE}vn 0 3 4\nvn 1 0 0\nf 1//1 2//1 3//1\nf 1//2 3//2 4//2\n");
        let mesh = parse(&text);
        // Positions 1 and 3 are used with two different normals: 6 vertices.
        assert_eq!(mesh.positions.len(), 6);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [3, 4, 5]]);
        assert_eq!(mesh.normals[0], Vec3::new(0.0, 0.6, 0.8));
        assert_eq!(mesh.normals[3], Vec3::X);
        // The same (position, normal) pair in two faces is one vertex.
        let text = format!("{SQUARE}vn 0 0 1\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n");
        let mesh = parse(&text);
        assert_eq!(mesh.positions.len(), 4);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn negative_indices_count_back_from_the_latest_element() {
        let text = "v 9 9 9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 -1\nvn 0 0 1\nf -3//-1 -2//-1 -1//-1\n\
                    v 5 5 5\nf -4 -3 -1\n";
        let mesh = parse(text);
        assert_eq!(mesh.triangle_count(), 2);
        let [a, b, c] = mesh.triangles[0].map(|i| mesh.positions[i as usize]);
        assert_eq!([a, b, c], [Vec3::ZERO, Vec3::X, Vec3::Y]);
        assert_eq!(mesh.normals[0], Vec3::Z);
        let [a, b, c] = mesh.triangles[1].map(|i| mesh.positions[i as usize]);
        assert_eq!([a, b, c], [Vec3::ZERO, Vec3::X, Vec3::splat(5.0)]);
    }

    #[test]
    fn positive_indices_may_refer_forward() {
        let mesh = parse("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
        assert_eq!(mesh.normals[1], Vec3::Z);
    }

    #[test]
    fn crlf_comments_groups_and_ignored_statements() {
        let text = "# a comment\r\nmtllib x.mtl\r\no first\r\ng a b\r\nusemtl red\r\ns 1\r\n\
                    v 0 0 0 1.0\r\nv 1 0 0   # trailing comment\r\nv 0 1 0\r\nvt 0.5 0.5\r\n\
                    vp 0.1\r\n\r\n   \r\nf 1 2 3\r\nl 1 2\r\np 1\r\no second\r\ns off\r\n\
                    v 0 0 1\r\nf 1 3 4\r\n";
        let mesh = parse(text);
        assert_eq!(mesh.triangle_count(), 2);
        assert_eq!(mesh.positions.len(), 4);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        // The line numbers of errors count CRLF lines too.
        assert_eq!(error_line("v 0 0 0\r\n\r\nbogus 1\r\n").0, 3);
    }

    #[test]
    fn a_backslash_continues_the_statement_on_the_next_line() {
        let mesh = parse("v 0 0 \\\n 0\nv 1 0 0\nv 0 1 0\nf 1 \\\n2 \\\r\n3\n");
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
        // An error in a continued statement is reported at its first line.
        let (line, message) = error_line("v 0 0 0\nv 1 \\\n0 x\n");
        assert_eq!(line, 2);
        assert!(message.contains("`x`"), "{message}");
    }

    #[test]
    fn a_file_without_faces_is_an_empty_mesh() {
        assert_eq!(parse(""), Mesh::default());
        assert_eq!(parse("# nothing\nv 1 2 3\nvn 0 1 0\n"), Mesh::default());
    }

    #[test]
    fn concave_faces_are_ear_clipped() {
        // An L-shaped hexagon starting at (2, 0): the fan would cover the notch.
        let text = "v 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nv 0 0 0\nf 1 2 3 4 5 6\n";
        for mode in [NormalsMode::Auto, NormalsMode::Smooth, NormalsMode::Flat] {
            let mesh = parse_obj(text, mode).unwrap();
            assert_eq!(mesh.triangle_count(), 4);
            let mut area = 0.0;
            for t in &mesh.triangles {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                assert_eq!(triangle_normal(a, b, c), Some(Vec3::Z), "{t:?}");
                area += (b - a).cross(c - a).z / 2.0;
                // No triangle's centroid lies in the notch (x > 1 and y > 1).
                let g = (a + b + c) / 3.0;
                assert!(!(g.x > 1.0 && g.y > 1.0), "{t:?} covers the notch");
            }
            assert!((area - 3.0).abs() < 1e-6);
            assert!(mesh.normals.iter().all(|&n| n == Vec3::Z));
        }
    }

    #[test]
    fn smooth_normals_are_area_weighted_over_the_whole_file() {
        // Two faces folded along the x axis: a 1x1 triangle facing +Z and a 1x2 one facing +Y.
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 -2\nvn 1 0 0\nf 1//1 2//1 3//1\nf 1 2 4\n";
        let smooth = parse_obj(text, NormalsMode::Smooth).unwrap();
        assert_eq!(smooth.positions.len(), 4, "shared by position");
        // Weights: x cross y = +Z (area-weight 1), x cross -2z = 2 (+Y) (weight 2).
        let shared = Vec3::new(0.0, 2.0, 1.0).normalize();
        assert!((smooth.normals[0] - shared).length() < 1e-6);
        assert!((smooth.normals[1] - shared).length() < 1e-6);
        assert_eq!(smooth.normals[2], Vec3::Z);
        assert_eq!(smooth.normals[3], Vec3::Y);
        // Auto: the face with vn keeps the file's normal, the other face is smooth and
        // shares no vertex with it (different keys).
        let auto = parse(text);
        assert_eq!(auto.positions.len(), 6);
        assert_eq!(&auto.normals[..3], &[Vec3::X; 3]);
        assert_eq!(auto.triangles, vec![[0, 1, 2], [3, 4, 5]]);
        assert!((auto.normals[3] - shared).length() < 1e-6);
        assert!((auto.normals[4] - shared).length() < 1e-6);
        assert_eq!(auto.normals[5], Vec3::Y);
    }

    #[test]
    fn a_vertex_without_a_smooth_normal_takes_its_polygons_normal() {
        // A square in y = 0 facing +Y with a collinear point B on its first edge; the fan's
        // first triangle (A, B, C) is degenerate and B touches nothing else.
        let text = "v 0 0 0\nv 0 0 1\nv 0 0 2\nv 2 0 2\nv 2 0 0\nf 1 2 3 4 5\n";
        let mesh = parse(text);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
        assert_eq!(mesh.normals[1], Vec3::Y);
        // A face with no plane at all falls back to +Z.
        let mesh = parse("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
        assert_eq!(mesh.normals, vec![FALLBACK_NORMAL; 3]);
    }

    #[test]
    fn flat_gives_every_polygon_its_least_squares_plane_normal() {
        // A non-planar quad: z = +-0.1 alternating. Its least-squares plane is z = 0 (normal
        // +Z), while its two fan triangles tilt in different directions.
        let text =
            "v 0 0 0.1\nv 1 0 -0.1\nv 1 1 0.1\nv 0 1 -0.1\nvn 1 0 0\nf 1//1 2//1 3//1 4//1\n";
        let mesh = parse_obj(text, NormalsMode::Flat).unwrap();
        assert_eq!(mesh.triangle_count(), 2);
        let expected = polygon_normal(&mesh.positions).unwrap();
        assert!((expected - Vec3::Z).length() < 1e-6);
        assert_eq!(mesh.normals, vec![expected; 4]);
        let [a, b, c] = mesh.triangles[0].map(|i| mesh.positions[i as usize]);
        let [d, e, f] = mesh.triangles[1].map(|i| mesh.positions[i as usize]);
        let (n0, n1) = (
            triangle_normal(a, b, c).unwrap(),
            triangle_normal(d, e, f).unwrap(),
        );
        assert!(
            (n0 - n1).length() > 0.1,
            "the triangles themselves differ: {n0} {n1}"
        );
        // Two quads sharing an edge share no vertex in flat mode.
        let two = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 1 0 -1\nv 1 1 -1\nf 1 2 3 4\nf 2 5 6 3\n";
        let mesh = parse_obj(two, NormalsMode::Flat).unwrap();
        assert_eq!(mesh.positions.len(), 8);
        assert_eq!(
            mesh.triangles,
            vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]]
        );
        assert_eq!(&mesh.normals[..4], &[Vec3::Z; 4]);
        assert_eq!(&mesh.normals[4..], &[Vec3::X; 4]);
        assert_eq!(mesh.validate(), Ok(()));
    }

    #[test]
    fn statement_errors_name_the_line_and_what_was_expected() {
        let cases: &[(&str, usize, &str)] = &[
            ("v 0 0 0\nfoo 1 2\n", 2, "unsupported OBJ statement `foo`"),
            ("\n\ncurv 0 1\n", 3, "`curv`"),
            ("v 1 2\n", 1, "3 numbers"),
            ("v 1 2 3 4 5\n", 1, "found 5"),
            ("v 1 abc 3\n", 1, "`abc` is not a number"),
            ("v 1 2 3 w\n", 1, "w coordinate `w`"),
            ("v 1 nan 3\n", 1, "`nan` is not finite"),
            ("v inf 0 0\n", 1, "not finite"),
            ("v 0 0 1e39\n", 1, "`1e39` is not finite"),
            ("vn 0 0\n", 1, "exactly 3 numbers"),
            ("vn 0 0 1 1\n", 1, "exactly 3 numbers"),
            ("vn 0 -inf 0\n", 1, "not finite"),
            ("# c\nvn 0 0 0\n", 2, "zero length"),
            ("vn 0.0 -0.0 0e5\n", 1, "zero length"),
            (
                "v 0 0 0\nvt\n",
                2,
                "`vt` needs 1 to 3 numbers u [v [w]], found 0",
            ),
            ("vt 0 0 0 0\n", 1, "found 4"),
            ("vt 0.5 x\n", 1, "`vt` v coordinate `x` is not a number"),
            ("vt 0 0 nan\n", 1, "`vt` w coordinate `nan` is not finite"),
        ];
        for &(text, line, needle) in cases {
            let (got, message) = error_line(text);
            assert_eq!(got, line, "{text:?}: {message}");
            assert!(message.contains(needle), "{text:?}: {message}");
        }
    }

    #[test]
    fn texture_coordinates_of_one_to_three_numbers_are_read_and_ignored() {
        let texcoords = "vt 0.5\nvt 0 1\nvt 1 1 0\n";
        let mesh = parse(&format!("{SQUARE}{texcoords}f 1/1 2/2 3/3\n"));
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
        // The indices still count them: a fourth texture coordinate does not exist.
        let (line, message) = error_line(&format!("{SQUARE}{texcoords}f 1/1 2/2 3/4\n"));
        assert_eq!(line, 8, "{message}");
        assert!(
            message.contains("texture coordinate index 4 is out of range"),
            "{message}"
        );
    }

    #[test]
    fn face_errors_name_the_line_and_the_token() {
        let v = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\n"; // lines 1-4
        let cases: &[(&str, usize, &str)] = &[
            ("f 1 2\n", 5, "at least 3 corners, found 2"),
            ("f\n", 5, "found 0"),
            ("f 1 2 0\n", 5, "`0`: position index 0 is invalid"),
            (
                "f 1 2 4\n",
                5,
                "position index 4 is out of range (the file has 3 positions)",
            ),
            (
                "f 1 2 -4\n",
                5,
                "relative position index -4 is out of range",
            ),
            ("f 1 2 1.5\n", 5, "`1.5` is not an integer"),
            ("f 1 2 x\n", 5, "index `x` is not an integer"),
            ("f 1 2 99999999999999999999\n", 5, "not an integer"),
            ("f 1 2 9999999999\n", 5, "too large"),
            ("f 1//1 2//1 3//2\n", 5, "normal index 2 is out of range"),
            ("f 1//1 2//1 3//0\n", 5, "normal index 0 is invalid"),
            ("f 1//1 2//1 3//-2\n", 5, "relative normal index -2"),
            (
                "f 1/1 2/1 3/1\n",
                5,
                "texture coordinate index 1 is out of range",
            ),
            (
                "f 1//1 2//1 3\n",
                5,
                "mixes corners with and without a normal",
            ),
            ("f 1/2/3/4 2 3\n", 5, "`1/2/3/4` is not of the form"),
            ("f 1/ 2 3\n", 5, "`1/` is not of the form"),
            ("f /1 2 3\n", 5, "`/1` is not of the form"),
            ("f 1// 2 3\n", 5, "`1//` is not of the form"),
            (
                "f 1 2 3\nf 1 2 3 7/1\n",
                6,
                "`7/1`: position index 7 is out of range",
            ),
            (
                "f 1//1 \\\n 2//1 3//9\n",
                5,
                "`3//9`: normal index 9 is out of range",
            ),
        ];
        for &(face, line, needle) in cases {
            let text = format!("{v}{face}");
            let (got, message) = error_line(&text);
            assert_eq!(got, line, "{face:?}: {message}");
            assert!(message.contains(needle), "{face:?}: {message}");
        }
        // A forward reference that is never defined is reported at the face's line.
        let (line, message) = error_line("v 0 0 0\nf 1 2 3\nv 1 0 0\n");
        assert_eq!(line, 2);
        assert!(message.contains("index 3 is out of range (the file has 2 positions)"));
    }

    #[test]
    fn error_display_is_line_then_message() {
        let e = parse_obj("x\n", NormalsMode::Auto).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("line 1: unsupported OBJ statement `x`")
        );
    }
}
