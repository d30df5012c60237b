//! Linear blend skinning of a file's meshes, the reference the renderer's vertex shader follows:
//! `v' = Σᵢ wᵢ · (World(jointᵢ) · InverseBind(jointᵢ)) · v` ([`joint_matrices`],
//! [`skin_positions`]); the bind pose the meshes were modelled in; and what the skinned meshes
//! say about the bones ([`add_body_hints`]).

use glam::{DAffine3, DMat4, DVec3};

use super::mesh::{primitives, Primitive};
use super::skeleton::pose_from_trs;
use super::{GltfAsset, RigFile, Skin};
use crate::kinematics::{forward_kinematics, Trs};

/// The skinning matrices of `skin` for the rig's world transforms `world`:
/// `World(joint) · InverseBind(joint)`, one per skin joint.
#[must_use]
pub fn joint_matrices(skin: &Skin, world: &[DAffine3]) -> Vec<DMat4> {
    skin.joints
        .iter()
        .zip(&skin.inverse_bind_matrices)
        .map(|(&j, ibm)| DMat4::from(world[j]) * *ibm)
        .collect()
}

/// The skinned (world) positions of a skinned primitive for the joint matrices `m`; a vertex
/// without influences stays where its mesh node puts it at rest (`node_world · v`).
#[must_use]
pub fn skin_positions(p: &Primitive, m: &[DMat4]) -> Vec<DVec3> {
    p.positions
        .iter()
        .zip(&p.influences)
        .map(|(v, inf)| {
            let v = DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
            if inf.is_empty() {
                return p.node_world.transform_point3(v);
            }
            inf.iter()
                .map(|&(j, w)| m[j as usize].transform_point3(v) * f64::from(w))
                .sum()
        })
        .collect()
}

/// Each skin joint's bind transform in the world, `MeshNode · InverseBind⁻¹` (the mesh node
/// being the first of `prims` the skin deforms; the first skin naming a joint wins); `None` for
/// joints of no skin.
#[must_use]
pub fn bind_world(rf: &RigFile, prims: &[Primitive]) -> Vec<Option<DAffine3>> {
    let mut out: Vec<Option<DAffine3>> = vec![None; rf.rig.len()];
    for (k, s) in rf.skins.iter().enumerate() {
        let mesh_world = prims
            .iter()
            .find(|p| p.skin == Some(k))
            .map_or(DAffine3::IDENTITY, |p| p.node_world);
        for (&j, ibm) in s.joints.iter().zip(&s.inverse_bind_matrices) {
            let w = DMat4::from(mesh_world) * ibm.inverse();
            if w.is_finite() && out[j].is_none() {
                out[j] = Some(DAffine3::from_mat4(w));
            }
        }
    }
    out
}

/// The pose in which every skin joint sits at its bind transform ([`bind_world`]), read back as
/// joint values: the pose the mesh was modelled in — as far as the rig's joints can express it
/// (a ball only rotates: a bind transform that also moves or scales a joint is not a pose).
#[must_use]
pub fn bind_pose(rf: &RigFile, prims: &[Primitive]) -> Vec<f64> {
    let rig = &rf.rig;
    let mut rest_world = Vec::new();
    forward_kinematics(rig, &rig.rest_pose(), &mut rest_world);
    let bind = bind_world(rf, prims);
    let world_of = |j: usize| bind[j].unwrap_or(rest_world[j]);
    let mut posed: Vec<Option<Trs>> = vec![None; rig.len()];
    for j in 0..rig.len() {
        if bind[j].is_none() {
            continue;
        }
        let parent = rig.joint(j).parent.map_or(DAffine3::IDENTITY, world_of);
        let local = parent.inverse() * world_of(j);
        let (scale, rotation, translation) = DMat4::from(local).to_scale_rotation_translation();
        posed[j] = Some(Trs {
            translation,
            rotation: rotation.normalize(),
            scale,
        });
    }
    pose_from_trs(rig, &posed)
}

/// What the skinned meshes say about the rig's joints, added to `rf.hints`: which joints some
/// vertex is weighted to (`deforms`), and for a childless bone without a tip of its own, its
/// tip — the extent along the bone of the vertices it moves most (the 98th percentile of their
/// bind-space positions along the bone's direction, so a stray vertex does not stretch it).
pub fn add_body_hints(rf: &mut RigFile, prims: &[Primitive]) {
    add_rigid_grabs(rf, prims);
    let rig = &rf.rig;
    let n = rig.len();
    let skinned: Vec<&Primitive> = prims.iter().filter(|p| p.skin.is_some()).collect();
    if skinned.is_empty() {
        return;
    }
    let mut deforms = vec![false; n];
    // the childless bones that want a tip, with their directions
    let mut dir: Vec<Option<DVec3>> = vec![None; n];
    for (j, d) in dir.iter_mut().enumerate() {
        let explicit = rf.hints.tips.get(j).copied().flatten().is_some();
        if !explicit && rig.children(j).is_empty() {
            *d = crate::ik::body::continued_bone(rig, j).and_then(DVec3::try_normalize);
        }
    }
    let mut along: Vec<Vec<f64>> = vec![Vec::new(); n];
    for p in skinned {
        let Some(skin) = p.skin.and_then(|k| rf.skins.get(k)) else {
            continue;
        };
        for (v, inf) in p.positions.iter().zip(&p.influences) {
            let Some(&(main, _)) = inf.iter().max_by(|a, b| a.1.total_cmp(&b.1)) else {
                continue;
            };
            for &(k, w) in inf {
                if w > 0.0 {
                    if let Some(&j) = skin.joints.get(k as usize) {
                        deforms[j] = true;
                    }
                }
            }
            let (Some(&j), Some(ibm)) = (
                skin.joints.get(main as usize),
                skin.inverse_bind_matrices.get(main as usize),
            ) else {
                continue;
            };
            if let Some(d) = dir[j] {
                let v = DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
                let local = ibm.transform_point3(v);
                if local.is_finite() {
                    along[j].push(local.dot(d));
                }
            }
        }
    }
    let tips = &mut rf.hints.tips;
    tips.resize(n, None);
    for j in 0..n {
        let (Some(d), list) = (dir[j], &mut along[j]) else {
            continue;
        };
        if list.len() < 3 {
            continue;
        }
        list.sort_by(f64::total_cmp);
        let reach = list[(list.len() - 1) * 98 / 100];
        if reach > 0.0 && reach.is_finite() {
            tips[j] = Some(d * reach);
        }
    }
    rf.hints.deforms = Some(deforms);
}

/// Where a childless joint's rigid (drawn, not collision) mesh lies away from the joint's frame
/// — its frame outside the mesh's box, as a robot's head link framed at the torso — the point a
/// user would grab, added to `rf.hints.grabs`: the mesh's far end seen from the frame (the box
/// centre carried along the direction from the frame to it, to the 98th percentile of the
/// vertices there); the same point for the joints above it that it alone hangs from, fixed.
fn add_rigid_grabs(rf: &mut RigFile, prims: &[Primitive]) {
    let rig = &rf.rig;
    let n = rig.len();
    let mut points: Vec<Vec<DVec3>> = vec![Vec::new(); n];
    for p in prims.iter().filter(|p| !p.collision) {
        let Some((j, offset)) = p.rigid else { continue };
        if j >= n || !rig.children(j).is_empty() {
            continue;
        }
        points[j].extend(p.positions.iter().map(|v| {
            offset.transform_point3(DVec3::new(
                f64::from(v[0]),
                f64::from(v[1]),
                f64::from(v[2]),
            ))
        }));
    }
    let grabs = &mut rf.hints.grabs;
    grabs.resize(n, None);
    for (grab, list) in grabs.iter_mut().zip(&points) {
        if list.iter().all(|v| v.is_finite()) {
            *grab = far_end(list);
        }
    }
    // a joint whose one child is fixed to it (a URDF joint above its link) is grabbed where
    // that child is
    for j in (0..n).rev() {
        if let [c] = rig.children(j) {
            let child = rig.joint(*c);
            if grabs[j].is_none() && matches!(child.kind, crate::kinematics::JointKind::Fixed) {
                grabs[j] = grabs[*c].map(|g| child.rest.to_affine().transform_point3(g));
            }
        }
    }
}

/// The far end of a mesh's points as seen from the origin, when the origin lies outside their
/// box (grown by 5 % of its diagonal); `None` otherwise or for fewer than 3 points.
fn far_end(points: &[DVec3]) -> Option<DVec3> {
    if points.len() < 3 {
        return None;
    }
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for v in points {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    let grow = 0.05 * (hi - lo).length();
    if grow <= 0.0 {
        return None;
    }
    let inside = (lo - grow).max_element() <= 0.0 && (hi + grow).min_element() >= 0.0;
    if inside {
        return None;
    }
    let centre = 0.5 * (lo + hi);
    let d = centre.try_normalize()?;
    let mut along: Vec<f64> = points.iter().map(|v| v.dot(d)).collect();
    along.sort_by(f64::total_cmp);
    let reach = along[(along.len() - 1) * 98 / 100];
    let end = centre + d * (reach - centre.dot(d));
    end.is_finite().then_some(end)
}

/// Adds what the asset's meshes say to its rig file's hints ([`add_body_hints`]), only as far as the meshes can be read (meshes that cannot be read
/// leave the hints as the rig had them).
pub fn read_body_hints(asset: &mut GltfAsset) {
    if let Ok(prims) = primitives(asset) {
        add_body_hints(&mut asset.rig_file, &prims);
    }
}
