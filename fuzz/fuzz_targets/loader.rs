//! The rig loader on arbitrary bytes: as a `.gltf` (JSON) or `.glb` (the container is detected
//! from the bytes), with no directory for external buffers. Any outcome but a panic, a hang or
//! an out-of-memory is fine; a loaded rig must also survive forward kinematics at rest, and what
//! the window reads on top of the rig — animation clips and a sampled pose, the meshes with
//! their skinning at rest, the images' bytes — must not panic either.
#![no_main]

use ik_playground::io::gltf::{animation, load_gltf_from_slice, mesh, skinning};
use ik_playground::io::load_rig_from_slice;
use ik_playground::kinematics::forward_kinematics;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(rf) = load_rig_from_slice(data, None, "fuzz-input") else {
        return;
    };
    let mut world = Vec::new();
    forward_kinematics(&rf.rig, &rf.rig.rest_pose(), &mut world);
    assert!(world.iter().all(|w| w.is_finite()), "a loaded rig with a non-finite rest pose");
    let Ok(asset) = load_gltf_from_slice(data, None, "fuzz-input") else {
        return;
    };
    let clips = animation::clips(&asset).unwrap_or_default();
    if !clips.is_empty() {
        let _ = animation::pose_at(&asset, 0, 0.5);
    }
    if let Ok(prims) = mesh::primitives(&asset) {
        for p in &prims {
            if let Some(k) = p.skin {
                let m = skinning::joint_matrices(&asset.rig_file.skins[k], &world);
                let _ = skinning::skin_positions(p, &m);
            }
        }
        let _ = skinning::bind_pose(&asset.rig_file, &prims);
    }
    for i in 0..asset.document.images().len() {
        let _ = mesh::image_bytes(&asset, i);
    }
});
