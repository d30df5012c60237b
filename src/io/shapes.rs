//! The shapes of bodies as triangle meshes, for drawing: a box, a cylinder along Z, a sphere and
//! a capsule along Z generated with outward normals, a body's collision shapes as rigid
//! primitives on their joints ([`body_primitives`]). A URDF's primitive visuals are made here too.

use glam::{DAffine3, DMat3, DVec3};

use crate::io::gltf::mesh::Primitive;
use crate::kinematics::{Rig, Shape};

/// The colour collision shapes are drawn in (the renderer tints and blends them).
pub const COLLISION_COLOR: [f32; 4] = [0.9, 0.5, 0.2, 1.0];

/// A triangle mesh in its link's frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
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
    #[must_use]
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
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.positions
            .iter()
            .chain(&self.normals)
            .all(|p| p.iter().all(|v| v.is_finite()))
    }
}

const SEGMENTS: usize = 32;

/// A box of `size` centred on the origin.
pub fn cuboid(size: [f64; 3]) -> TriMesh {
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
pub fn cylinder(radius: f64, length: f64) -> TriMesh {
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
pub fn capsule(radius: f64, length: f64) -> TriMesh {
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

/// The triangles of `shape`, in its own frame (a mesh's with flat normals).
#[must_use]
pub fn tessellate(shape: &Shape) -> TriMesh {
    match shape {
        Shape::Sphere { radius } => capsule(*radius, 0.0),
        Shape::Box { size } => cuboid(size.to_array()),
        Shape::Cylinder { radius, length } => cylinder(*radius, *length),
        Shape::Capsule { radius, length } => capsule(*radius, *length),
        Shape::Mesh(m) => {
            let mut out = TriMesh::default();
            for t in &m.triangles {
                let p = t.map(|i| m.vertices[i as usize]);
                let n = (p[1] - p[0]).cross(p[2] - p[0]);
                for v in p {
                    let i = out.push(v, n);
                    out.indices.push(i);
                }
            }
            out
        }
    }
}

/// Every collision shape of `rig`'s bodies as a rigid primitive on its joint (marked collision,
/// in [`COLLISION_COLOR`]), for the renderer.
#[must_use]
pub fn body_primitives(rig: &Rig) -> Vec<Primitive> {
    let mut out = Vec::new();
    for j in 0..rig.len() {
        let Some(body) = rig.body(j) else { continue };
        for c in &body.colliders {
            let m = tessellate(&c.shape);
            if m.indices.is_empty() || !m.is_finite() {
                continue;
            }
            out.push(Primitive {
                node: rig.joint(j).source_node.unwrap_or(0),
                node_world: DAffine3::IDENTITY,
                skin: None,
                rigid: Some((j, c.joint_from_shape())),
                positions: m.positions,
                normals: m.normals,
                influences: Vec::new(),
                indices: m.indices,
                base_color: COLLISION_COLOR,
                double_sided: false,
                uv: Vec::new(),
                image: None,
                collision: true,
            });
        }
    }
    out
}
