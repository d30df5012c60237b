//! The rig loader on arbitrary bytes: as a `.gltf` (JSON) or `.glb` (the container is detected
//! from the bytes), with no directory for external buffers. Any outcome but a panic, a hang or
//! an out-of-memory is fine; a loaded rig must also survive forward kinematics at rest.
#![no_main]

use ik_playground::io::load_rig_from_slice;
use ik_playground::kinematics::forward_kinematics;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(rf) = load_rig_from_slice(data, None, "fuzz-input") {
        let mut world = Vec::new();
        forward_kinematics(&rf.rig, &rf.rig.rest_pose(), &mut world);
        assert!(world.iter().all(|w| w.is_finite()), "a loaded rig with a non-finite rest pose");
    }
});
