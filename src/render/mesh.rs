//! Unit meshes the instanced solid pass draws; each instance places one with an affine map.

use std::ops::Range;

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// The solids every instance is a transformed copy of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MeshKind {
    /// Octahedral bone: head at the origin, tail at (0, 1, 0), a square waist at
    /// y = `BONE_WAIST` with corners at (±1, y, 0) and (0, y, ±1). Scale x and z by the half
    /// width and y by the length.
    Bone,
    /// Unit sphere at the origin.
    Sphere,
    /// Cylinder of radius 1 about +Y, from y = 0 to y = 1, capped.
    Cylinder,
    /// Cone with a base of radius 1 at y = 0 and its apex at (0, 1, 0), capped.
    Cone,
    /// Cube `[-1, 1]³`.
    Cube,
}

/// Height of a bone's waist as a fraction of its length.
pub const BONE_WAIST: f32 = 0.12;

impl MeshKind {
    /// Number of kinds.
    pub const COUNT: usize = 5;
    /// Every kind, in draw order.
    pub const ALL: [MeshKind; MeshKind::COUNT] = [
        MeshKind::Bone,
        MeshKind::Sphere,
        MeshKind::Cylinder,
        MeshKind::Cone,
        MeshKind::Cube,
    ];

    /// Position in [`MeshKind::ALL`].
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One vertex of a unit mesh (matches `MeshIn` locations 0–1 in `shaders/mesh.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub(crate) struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}

/// The corners of the unit bone octahedron: head, tail, then the four waist corners.
pub(crate) fn bone_corners() -> [Vec3; 6] {
    [
        Vec3::ZERO,
        Vec3::Y,
        Vec3::new(1.0, BONE_WAIST, 0.0),
        Vec3::new(0.0, BONE_WAIST, -1.0),
        Vec3::new(-1.0, BONE_WAIST, 0.0),
        Vec3::new(0.0, BONE_WAIST, 1.0),
    ]
}

/// The eight faces of the unit bone (indices into [`bone_corners`]), wound CCW from outside.
pub(crate) const BONE_FACES: [[usize; 3]; 8] = [
    [0, 3, 2],
    [0, 4, 3],
    [0, 5, 4],
    [0, 2, 5],
    [1, 2, 3],
    [1, 3, 4],
    [1, 4, 5],
    [1, 5, 2],
];

struct Builder {
    vertices: Vec<Vertex>,
}

impl Builder {
    /// Pushes a triangle, flipping it if needed so that it winds CCW seen from outside
    /// (`interior` is a point inside the convex solid). `normals` = `None` gives a flat face.
    fn tri(&mut self, interior: Vec3, p: [Vec3; 3], normals: Option<[Vec3; 3]>) {
        let face = (p[1] - p[0]).cross(p[2] - p[0]);
        if face.length_squared() < 1e-14 {
            return;
        }
        let centroid = (p[0] + p[1] + p[2]) / 3.0;
        let flip = face.dot(centroid - interior) < 0.0;
        let flat = if flip { -face } else { face }.normalize();
        let n = normals.unwrap_or([flat; 3]);
        let order = if flip { [0, 2, 1] } else { [0, 1, 2] };
        for k in order {
            self.vertices.push(Vertex {
                position: p[k].to_array(),
                normal: n[k].to_array(),
            });
        }
    }
}

fn ring(segments: usize, i: usize) -> (f32, f32) {
    let a = std::f32::consts::TAU * (i % segments) as f32 / segments as f32;
    (a.cos(), a.sin())
}

fn build_bone(b: &mut Builder) {
    let c = bone_corners();
    let interior = Vec3::new(0.0, BONE_WAIST, 0.0);
    for f in BONE_FACES {
        b.tri(interior, [c[f[0]], c[f[1]], c[f[2]]], None);
    }
}

fn build_sphere(b: &mut Builder) {
    const RINGS: usize = 12;
    const SEGMENTS: usize = 20;
    let point = |r: usize, s: usize| {
        let theta = std::f32::consts::PI * r as f32 / RINGS as f32;
        let (c, sn) = ring(SEGMENTS, s);
        Vec3::new(theta.sin() * c, theta.cos(), theta.sin() * sn)
    };
    for r in 0..RINGS {
        for s in 0..SEGMENTS {
            let (p00, p01, p10, p11) = (
                point(r, s),
                point(r, s + 1),
                point(r + 1, s),
                point(r + 1, s + 1),
            );
            b.tri(Vec3::ZERO, [p00, p10, p11], Some([p00, p10, p11]));
            b.tri(Vec3::ZERO, [p00, p11, p01], Some([p00, p11, p01]));
        }
    }
}

fn build_cylinder(b: &mut Builder) {
    const SEGMENTS: usize = 16;
    let interior = Vec3::new(0.0, 0.5, 0.0);
    for s in 0..SEGMENTS {
        let (c0, s0) = ring(SEGMENTS, s);
        let (c1, s1) = ring(SEGMENTS, s + 1);
        let (n0, n1) = (Vec3::new(c0, 0.0, s0), Vec3::new(c1, 0.0, s1));
        let (a0, a1) = (n0, n1);
        let (t0, t1) = (n0 + Vec3::Y, n1 + Vec3::Y);
        b.tri(interior, [a0, a1, t1], Some([n0, n1, n1]));
        b.tri(interior, [a0, t1, t0], Some([n0, n1, n0]));
        b.tri(interior, [Vec3::ZERO, a0, a1], None);
        b.tri(interior, [Vec3::Y, t0, t1], None);
    }
}

fn build_cone(b: &mut Builder) {
    const SEGMENTS: usize = 16;
    let interior = Vec3::new(0.0, 0.25, 0.0);
    for s in 0..SEGMENTS {
        let (c0, s0) = ring(SEGMENTS, s);
        let (c1, s1) = ring(SEGMENTS, s + 1);
        let (a0, a1) = (Vec3::new(c0, 0.0, s0), Vec3::new(c1, 0.0, s1));
        // The side slopes at 45°, so its normal is (cos, 1, sin) / √2.
        let n0 = Vec3::new(c0, 1.0, s0).normalize();
        let n1 = Vec3::new(c1, 1.0, s1).normalize();
        let apex_n = (n0 + n1).normalize();
        b.tri(interior, [a0, a1, Vec3::Y], Some([n0, n1, apex_n]));
        b.tri(interior, [Vec3::ZERO, a0, a1], None);
    }
}

fn build_cube(b: &mut Builder) {
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let n = Vec3::from_array(std::array::from_fn(|k| if k == axis { sign } else { 0.0 }));
            let u = Vec3::from_array(std::array::from_fn(|k| {
                if k == (axis + 1) % 3 {
                    1.0
                } else {
                    0.0
                }
            }));
            let v = n.cross(u);
            let q = [n - u - v, n + u - v, n + u + v, n - u + v];
            b.tri(Vec3::ZERO, [q[0], q[1], q[2]], None);
            b.tri(Vec3::ZERO, [q[0], q[2], q[3]], None);
        }
    }
}

/// All unit meshes in one vertex list (non-indexed triangle list), and each kind's range.
pub(crate) fn build_meshes() -> (Vec<Vertex>, [Range<u32>; MeshKind::COUNT]) {
    let mut b = Builder {
        vertices: Vec::new(),
    };
    let mut ranges: [Range<u32>; MeshKind::COUNT] = Default::default();
    for kind in MeshKind::ALL {
        let start = b.vertices.len() as u32;
        match kind {
            MeshKind::Bone => build_bone(&mut b),
            MeshKind::Sphere => build_sphere(&mut b),
            MeshKind::Cylinder => build_cylinder(&mut b),
            MeshKind::Cone => build_cone(&mut b),
            MeshKind::Cube => build_cube(&mut b),
        }
        ranges[kind.index()] = start..b.vertices.len() as u32;
    }
    (b.vertices, ranges)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_face_winds_outwards_with_matching_normals() {
        let (v, ranges) = build_meshes();
        for kind in MeshKind::ALL {
            let r = &ranges[kind.index()];
            assert!(!r.is_empty(), "{kind:?}");
            assert_eq!(r.len() % 3, 0);
            let interior = match kind {
                MeshKind::Bone => Vec3::new(0.0, BONE_WAIST, 0.0),
                MeshKind::Cylinder => Vec3::new(0.0, 0.5, 0.0),
                MeshKind::Cone => Vec3::new(0.0, 0.25, 0.0),
                _ => Vec3::ZERO,
            };
            for t in v[r.start as usize..r.end as usize].chunks(3) {
                let p: Vec<Vec3> = t.iter().map(|x| Vec3::from(x.position)).collect();
                let face = (p[1] - p[0]).cross(p[2] - p[0]);
                let centroid = (p[0] + p[1] + p[2]) / 3.0;
                assert!(
                    face.dot(centroid - interior) > 0.0,
                    "{kind:?} face winds inwards"
                );
                for x in t {
                    let n = Vec3::from(x.normal);
                    assert!((n.length() - 1.0).abs() < 1e-4);
                    assert!(n.dot(face) > 0.0, "{kind:?} normal against the face");
                }
            }
        }
    }

    #[test]
    fn bone_faces_match_the_corners() {
        let c = bone_corners();
        let interior = Vec3::new(0.0, BONE_WAIST, 0.0);
        for f in BONE_FACES {
            let face = (c[f[1]] - c[f[0]]).cross(c[f[2]] - c[f[0]]);
            let centroid = (c[f[0]] + c[f[1]] + c[f[2]]) / 3.0;
            assert!(face.dot(centroid - interior) > 0.0);
        }
    }
}
