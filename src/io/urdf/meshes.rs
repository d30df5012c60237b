//! URDF geometry as triangle meshes: the primitives (`box`, `cylinder` along Z, `sphere`,
//! `capsule` along Z) generated with normals, and mesh files (STL, COLLADA, OBJ) read with
//! `mesh-loader` through [`crate::io::files`].
//!
//! COLLADA: `mesh-loader` applies `<unit meter>`; it ignores `<up_axis>`, so a `Y_UP` or `X_UP`
//! document is turned here to Z up, as RViz (assimp) does.

use std::path::Path;

use glam::{DAffine3, DMat3, DVec3};

use crate::io::files::{self, FileRef, Folders};

pub(super) use crate::io::shapes::{capsule, cuboid, cylinder, TriMesh};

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
