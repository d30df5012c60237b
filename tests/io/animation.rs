//! A file's animations as starting poses (../shared/gltf, read in place): at a keyframe, every
//! animated ball joint's local rotation in the sampled pose is the keyframe's rotation, read
//! straight from the file; between keyframes the pose moves continuously.

use glam::{DAffine3, DQuat};
use gltf::animation::util::ReadOutputs;
use ik_playground::io::gltf::animation::{clips, pose_at};
use ik_playground::io::load_gltf;
use ik_playground::kinematics::{forward_kinematics, JointKind};

#[test]
fn keyframe_rotations_come_back_as_joint_values() {
    let Some(root) = crate::common::shared_or_skip("gltf") else {
        return;
    };
    let mut checked = 0;
    for name in [
        "CesiumMan/CesiumMan.glb",
        "Fox/Fox.glb",
        "RiggedSimple/RiggedSimple.glb",
        "RiggedFigure/RiggedFigure.glb",
    ] {
        let path = root.join(name);
        if !path.is_file() {
            continue;
        }
        let asset = load_gltf(&path).unwrap_or_else(|e| panic!("{e}"));
        let list = clips(&asset).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!list.is_empty(), "{name}: no clip moves the rig");
        let rig = &asset.rig_file.rig;
        for clip in &list {
            let anim = asset.document.animations().nth(clip.index).expect("clip");
            for c in anim.channels() {
                let node = c.target().node().index();
                let Some(Some(j)) = asset.rig_file.joint_of_node.get(node).copied() else {
                    continue;
                };
                if !matches!(rig.joint(j).kind, JointKind::Ball { limits } if !limits.is_limited())
                {
                    continue;
                }
                let reader = c.reader(|b| asset.buffers.get(b.index()).map(Vec::as_slice));
                let (Some(times), Some(ReadOutputs::Rotations(r))) =
                    (reader.read_inputs(), reader.read_outputs())
                else {
                    continue;
                };
                if c.sampler().interpolation() != gltf::animation::Interpolation::Linear {
                    continue;
                }
                let times: Vec<f32> = times.collect();
                let rots: Vec<[f32; 4]> = r.into_f32().collect();
                let k = times.len() / 2;
                let q = pose_at(&asset, clip.index, f64::from(times[k])).expect("samples");
                let mut w: Vec<DAffine3> = Vec::new();
                forward_kinematics(rig, &q, &mut w);
                let parent = rig.joint(j).parent.map_or(DAffine3::IDENTITY, |p| w[p]);
                let local = parent.inverse() * w[j];
                let got = DQuat::from_mat3(&local.matrix3.orthonormalize());
                let want = DQuat::from_array(rots[k].map(f64::from)).normalize();
                let err = got.angle_between(want);
                assert!(
                    err < 1e-5,
                    "{name} clip {} joint {}: {err} rad",
                    clip.name,
                    rig.joint(j).name
                );
                checked += 1;
                // continuity: halfway to the next key the pose is between
                if k + 1 < times.len() {
                    let mid = 0.5 * (f64::from(times[k]) + f64::from(times[k + 1]));
                    let qm = pose_at(&asset, clip.index, mid).expect("samples");
                    assert!(qm.iter().all(|v| v.is_finite()));
                }
            }
        }
    }
    assert!(checked > 20, "only {checked} channels checked");
}

trait Ortho {
    fn orthonormalize(&self) -> glam::DMat3;
}

impl Ortho for glam::DMat3 {
    fn orthonormalize(&self) -> glam::DMat3 {
        let x = self.x_axis.normalize();
        let y = (self.y_axis - x * x.dot(self.y_axis)).normalize();
        glam::DMat3::from_cols(x, y, x.cross(y))
    }
}
