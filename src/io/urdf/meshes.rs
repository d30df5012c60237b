//! URDF geometry as triangle meshes: the primitives (`box`, `cylinder` along Z, `sphere`,
//! `capsule` along Z) generated with normals, and mesh files (STL, COLLADA, OBJ) read with
//! `mesh-loader` through [`crate::io::files`].
//!
//! COLLADA: `mesh-loader` applies `<unit meter>`; it ignores `<up_axis>`, so a `Y_UP` or `X_UP`
//! document is turned here to Z up, as RViz (assimp) does.

use std::path::Path;

use glam::{DAffine3, DMat3, DVec3};

use crate::io::files::{self, FileRef, Folders};

/// A triangle mesh in its link's frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct TriMesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub indices: Vec<u32>,
    /// The mesh file's own colour, if it has one.
    pub color: Option<[f32; 4]>,
}

impl TriMesh {
    fn push(&mut self, p: DVec3, n: DVec3) -> u32 {
        self.positions.push(p.as_vec3().to_array());
        self.normals
            .push(n.normalize_or_zero().as_vec3().to_array());
        (self.positions.len() - 1) as u32
    }

    /// The mesh moved by `m` (normals by its inverse transpose; winding kept outward when `m`
    /// mirrors).
    pub fn transformed(mut self, m: &DAffine3) -> Self {
        let nm: DMat3 = m.matrix3.inverse().transpose();
        for p in &mut self.positions {
            *p = m
                .transform_point3(DVec3::from_array(p.map(f64::from)))
                .as_vec3()
                .to_array();
        }
        for n in &mut self.normals {
            *n = (nm * DVec3::from_array(n.map(f64::from)))
                .normalize_or_zero()
                .as_vec3()
                .to_array();
        }
        if m.matrix3.determinant() < 0.0 {
            for t in self.indices.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
        self
    }

    /// Whether every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.positions
            .iter()
            .chain(&self.normals)
            .all(|p| p.iter().all(|v| v.is_finite()))
    }
}

const SEGMENTS: usize = 32;

/// A box of `size` centred on the origin.
pub(super) fn cuboid(size: [f64; 3]) -> TriMesh {
    let h = DVec3::from_array(size) * 0.5;
    let mut m = TriMesh::default();
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut n = DVec3::ZERO;
            n[axis] = sign;
            let u_axis = (axis + 1) % 3;
            let v_axis = (axis + 2) % 3;
            let mut u = DVec3::ZERO;
            u[u_axis] = 1.0;
            let mut v = DVec3::ZERO;
            v[v_axis] = 1.0;
            let c = n * h;
            let corner = |a: f64, b: f64| c + u * (a * h[u_axis]) + v * (b * h[v_axis]);
            let i0 = m.push(corner(-1.0, -1.0), n);
            let i1 = m.push(corner(1.0, -1.0), n);
            let i2 = m.push(corner(1.0, 1.0), n);
            let i3 = m.push(corner(-1.0, 1.0), n);
            // u × v = n for sign +1; reverse for the opposite face
            if sign > 0.0 {
                m.indices.extend([i0, i1, i2, i0, i2, i3]);
            } else {
                m.indices.extend([i0, i2, i1, i0, i3, i2]);
            }
        }
    }
    m
}

/// A cylinder of `radius` and `length` along Z, centred on the origin.
pub(super) fn cylinder(radius: f64, length: f64) -> TriMesh {
    let mut m = TriMesh::default();
    let h = length * 0.5;
    for k in 0..SEGMENTS {
        let a0 = std::f64::consts::TAU * k as f64 / SEGMENTS as f64;
        let a1 = std::f64::consts::TAU * (k + 1) as f64 / SEGMENTS as f64;
        let (s0, c0) = a0.sin_cos();
        let (s1, c1) = a1.sin_cos();
        let n0 = DVec3::new(c0, s0, 0.0);
        let n1 = DVec3::new(c1, s1, 0.0);
        let b0 = m.push(n0 * radius - DVec3::Z * h, n0);
        let b1 = m.push(n1 * radius - DVec3::Z * h, n1);
        let t1 = m.push(n1 * radius + DVec3::Z * h, n1);
        let t0 = m.push(n0 * radius + DVec3::Z * h, n0);
        m.indices.extend([b0, b1, t1, b0, t1, t0]);
        for (z, n) in [(h, DVec3::Z), (-h, -DVec3::Z)] {
            let c = m.push(DVec3::Z * z, n);
            let p0 = m.push(n0 * radius + DVec3::Z * z, n);
            let p1 = m.push(n1 * radius + DVec3::Z * z, n);
            if z > 0.0 {
                m.indices.extend([c, p0, p1]);
            } else {
                m.indices.extend([c, p1, p0]);
            }
        }
    }
    m
}

/// A sphere of `radius`, or (with `length > 0`) a capsule: a cylinder of `length` along Z with
/// hemispheres on its ends.
pub(super) fn capsule(radius: f64, length: f64) -> TriMesh {
    let mut m = TriMesh::default();
    let rings = SEGMENTS / 2;
    let h = length * 0.5;
    // vertex rows from the south pole to the north; the equator row doubled for a capsule
    let mut rows: Vec<(f64, f64)> = Vec::new(); // (polar angle, z offset)
    for r in 0..=rings {
        let theta = std::f64::consts::PI * (1.0 - r as f64 / rings as f64);
        let off = if r <= rings / 2 { -h } else { h };
        rows.push((theta, off));
        if length > 0.0 && r == rings / 2 {
            rows.push((theta, h));
        }
    }
    let cols = SEGMENTS + 1;
    for &(theta, off) in &rows {
        for k in 0..cols {
            let phi = std::f64::consts::TAU * k as f64 / SEGMENTS as f64;
            let n = DVec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            m.push(n * radius + DVec3::Z * off, n);
        }
    }
    for r in 0..rows.len() - 1 {
        for k in 0..SEGMENTS {
            let a = (r * cols + k) as u32;
            let b = a + 1;
            let c = a + cols as u32;
            let d = c + 1;
            m.indices.extend([a, b, d, a, d, c]);
        }
    }
    m
}

/// Reads the mesh file at `real` (already resolved inside `folders`), its OBJ material
/// libraries through `folders` too; every file read is pushed on `inputs`.
pub(super) fn load_file(
    real: &Path,
    folders: &Folders,
    inputs: &mut Vec<FileRef>,
) -> Result<Vec<TriMesh>, String> {
    let read = files::read(real, files::Kind::Mesh).map_err(|e| e.problem)?;
    inputs.push(read.file.described("a mesh file the URDF refers to"));
    let mut bytes = read.bytes;
    if binary_stl_named_solid(&bytes) {
        // a binary STL whose 80-byte header starts with "solid" reads as ASCII to mesh-loader
        bytes[..5].copy_from_slice(b"     ");
    }
    let mut side_inputs = Vec::new();
    let reader = |p: &Path| -> std::io::Result<Vec<u8>> {
        let other = |m: String| std::io::Error::other(m);
        let reference = p
            .to_str()
            .ok_or_else(|| other("a path that is not UTF-8".into()))?;
        let resolved = folders.resolve(reference).map_err(other)?;
        let r = files::read(&resolved, files::Kind::Mesh).map_err(|e| other(e.problem))?;
        side_inputs.push(r.file.described("a material library a mesh file refers to"));
        Ok(r.bytes)
    };
    let ext = real
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !matches!(ext.as_str(), "stl" | "dae" | "obj") {
        return Err(format!(
            "unsupported mesh format '.{}' (STL, COLLADA .dae and OBJ are read)",
            ext.escape_debug()
        ));
    }
    if ext == "dae" {
        crate::io::xml::check_depth(&bytes)?;
    }
    let triangles = triangle_bound(&ext, &bytes)?;
    if triangles > MAX_FILE_TRIANGLES {
        return Err(format!(
            "it makes up to {triangles} triangles; a mesh file may make at most \
             {MAX_FILE_TRIANGLES}"
        ));
    }
    let loader = mesh_loader::Loader::default();
    let scene =
        crate::io::gltf::contain(|| loader.load_from_slice_with_reader(&bytes, real, reader))
            .map_err(|_| "the mesh reader could not read it (malformed data)".to_string())?
            .map_err(|e| format!("cannot read the mesh: {}", one_line(&e.to_string())))?;
    inputs.extend(side_inputs);
    let up = if ext == "dae" {
        collada_up(&bytes)
    } else {
        DMat3::IDENTITY
    };
    let same_count = scene.materials.len() == scene.meshes.len();
    let mut out = Vec::new();
    for (k, mesh) in scene.meshes.iter().enumerate() {
        let color = same_count
            .then(|| scene.materials[k].color.diffuse)
            .flatten()
            .filter(|c| c.iter().all(|v| v.is_finite()));
        let mut m = TriMesh {
            positions: mesh.vertices.clone(),
            normals: Vec::new(),
            indices: Vec::with_capacity(mesh.faces.len() * 3),
            color,
        };
        let n = m.positions.len() as u32;
        for f in &mesh.faces {
            if f.iter().all(|&i| i < n) {
                m.indices.extend_from_slice(f);
            }
        }
        if m.indices.is_empty() {
            continue;
        }
        m.normals = if mesh.normals.len() == mesh.vertices.len() {
            mesh.normals.clone()
        } else {
            vertex_normals(&m.positions, &m.indices)
        };
        if up != DMat3::IDENTITY {
            m = m.transformed(&DAffine3::from_mat3(up));
        }
        out.push(m);
    }
    Ok(out)
}

/// The most triangles one mesh file may make (its faces triangulated). With
/// [`super::convert::MAX_ROBOT_TRIANGLES`] it bounds the memory a robot's meshes take.
pub(super) const MAX_FILE_TRIANGLES: u64 = 1_000_000;

/// An upper bound on the triangles the mesh file `bytes` (of format `ext`) makes once its faces
/// are triangulated, counted in one pass before the mesh reader allocates anything: binary STL
/// by its size, ASCII STL by its vertices, OBJ by the corners of its `f` statements (continued
/// lines included), COLLADA by the indices of its primitives over their inputs.
pub(super) fn triangle_bound(ext: &str, bytes: &[u8]) -> Result<u64, String> {
    Ok(match ext {
        "stl" => {
            let ascii = bytes.len() >= 5 && bytes[..5].eq_ignore_ascii_case(b"solid");
            if ascii && !binary_stl_named_solid(bytes) {
                count(bytes, b"vertex") / 3
            } else {
                (bytes.len().saturating_sub(84) / 50) as u64
            }
        }
        "obj" => obj_triangles(bytes),
        "dae" => collada_triangles(bytes)?,
        _ => 0,
    })
}

/// How many times `pat` occurs in `bytes`.
fn count(bytes: &[u8], pat: &[u8]) -> u64 {
    bytes.windows(pat.len()).filter(|w| *w == pat).count() as u64
}

/// Triangles of an OBJ's faces: an `f` statement of n corners (over lines joined by a trailing
/// backslash) makes n − 2.
fn obj_triangles(bytes: &[u8]) -> u64 {
    let mut total = 0u64;
    let mut corners = 0u64;
    let mut in_face = false;
    for line in bytes.split(|&b| b == b'\n') {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        let continued = line.ends_with(b"\\");
        let body = if continued {
            &line[..line.len() - 1]
        } else {
            line
        };
        if !in_face {
            let t = body.trim_ascii_start();
            if t.len() > 1 && t[0] == b'f' && t[1].is_ascii_whitespace() {
                in_face = true;
                corners = 0;
                corners += t[1..]
                    .split(|b| b.is_ascii_whitespace())
                    .filter(|w| !w.is_empty())
                    .count() as u64;
            }
        } else {
            corners += body
                .split(|b| b.is_ascii_whitespace())
                .filter(|w| !w.is_empty())
                .count() as u64;
        }
        if in_face && !continued {
            total += corners.saturating_sub(2);
            in_face = false;
        }
    }
    if in_face {
        total += corners.saturating_sub(2);
    }
    total
}

/// Triangles of a COLLADA document's primitives: each `<p>`'s indices over the inputs of its
/// primitive (a polygon of n corners makes n − 2 triangles, so this bounds them all).
fn collada_triangles(bytes: &[u8]) -> Result<u64, String> {
    let text =
        std::str::from_utf8(bytes).map_err(|_| "a COLLADA file that is not UTF-8".to_string())?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let Ok(doc) = roxmltree::Document::parse_with_options(
        text,
        roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        },
    ) else {
        // the mesh reader tells what is wrong with it
        return Ok(0);
    };
    let mut total = 0u64;
    for prim in doc.descendants().filter(|n| {
        matches!(
            n.tag_name().name(),
            "triangles" | "polylist" | "polygons" | "trifans" | "tristrips"
        )
    }) {
        let inputs = prim
            .children()
            .filter(|c| c.has_tag_name("input"))
            .filter_map(|c| c.attribute("offset")?.trim().parse::<u64>().ok())
            .max()
            .map_or(1, |m| m + 1);
        for p in prim.children().filter(|c| c.has_tag_name("p")) {
            let n = p.text().map_or(0, |t| t.split_ascii_whitespace().count()) as u64;
            total += n / inputs;
        }
    }
    Ok(total)
}

/// Whether `bytes` are a binary STL (the size the triangle count says) whose header starts with
/// `solid`, as some exporters write.
fn binary_stl_named_solid(bytes: &[u8]) -> bool {
    if bytes.len() < 84 || !bytes[..5].eq_ignore_ascii_case(b"solid") {
        return false;
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    84 + 50 * n == bytes.len() as u64
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The rotation that takes a COLLADA document's `<up_axis>` to +Z.
fn collada_up(bytes: &[u8]) -> DMat3 {
    let head = &bytes[..bytes.len().min(1 << 16)];
    let text = String::from_utf8_lossy(head);
    let Some(i) = text.find("<up_axis>") else {
        return DMat3::IDENTITY;
    };
    let rest = text[i + 9..].trim_start();
    if rest.starts_with("Y_UP") {
        // +Y → +Z, +Z → −Y
        DMat3::from_cols(DVec3::X, DVec3::Z, -DVec3::Y)
    } else if rest.starts_with("X_UP") {
        // +X → +Z, +Z → −X
        DMat3::from_cols(DVec3::Z, DVec3::Y, -DVec3::X)
    } else {
        DMat3::IDENTITY
    }
}

/// Area-weighted vertex normals.
fn vertex_normals(positions: &[[f32; 3]], indices: &[u32]) -> Vec<[f32; 3]> {
    let mut acc = vec![DVec3::ZERO; positions.len()];
    let p = |i: u32| DVec3::from_array(positions[i as usize].map(f64::from));
    for t in indices.chunks_exact(3) {
        let n = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
        for &i in t {
            acc[i as usize] += n;
        }
    }
    acc.into_iter()
        .map(|n| n.normalize_or(DVec3::Z).as_vec3().to_array())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds(m: &TriMesh) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = -lo;
        for p in &m.positions {
            let v = DVec3::from_array(p.map(f64::from));
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo, hi)
    }

    /// Every triangle's winding agrees with its vertices' normals (outward).
    fn outward(m: &TriMesh) -> bool {
        m.indices.chunks_exact(3).all(|t| {
            let p = |i: u32| DVec3::from_array(m.positions[i as usize].map(f64::from));
            let n = |i: u32| DVec3::from_array(m.normals[i as usize].map(f64::from));
            let face = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
            face.length() < 1e-12 || face.dot(n(t[0]) + n(t[1]) + n(t[2])) > 0.0
        })
    }

    #[test]
    fn primitives_have_their_sizes_and_face_outwards() {
        let b = cuboid([1.0, 2.0, 3.0]);
        let (lo, hi) = bounds(&b);
        assert!((hi - DVec3::new(0.5, 1.0, 1.5)).length() < 1e-6 && (lo + hi).length() < 1e-6);
        assert!(outward(&b));
        let c = cylinder(0.5, 2.0);
        let (lo, hi) = bounds(&c);
        assert!(
            (hi.z - 1.0).abs() < 1e-6 && (lo.z + 1.0).abs() < 1e-6 && (hi.x - 0.5).abs() < 1e-6
        );
        assert!(outward(&c));
        let s = capsule(0.5, 0.0);
        let (lo, hi) = bounds(&s);
        assert!((hi.z - 0.5).abs() < 1e-6 && (lo.x + 0.5).abs() < 1e-6);
        assert!(outward(&s));
        let k = capsule(0.5, 2.0);
        let (lo, hi) = bounds(&k);
        assert!((hi.z - 1.5).abs() < 1e-6 && (lo.z + 1.5).abs() < 1e-6);
        assert!(outward(&k));
    }

    #[test]
    fn a_mirroring_transform_keeps_faces_outward() {
        let m =
            cuboid([1.0, 1.0, 1.0]).transformed(&DAffine3::from_scale(DVec3::new(-1.0, 2.0, 1.0)));
        assert!(outward(&m));
    }

    #[test]
    fn collada_up_axes() {
        assert_eq!(collada_up(b"<up_axis>Z_UP</up_axis>"), DMat3::IDENTITY);
        assert_eq!(collada_up(b"<up_axis>Y_UP</up_axis>") * DVec3::Y, DVec3::Z);
        assert_eq!(collada_up(b"<up_axis>X_UP</up_axis>") * DVec3::X, DVec3::Z);
    }
}
