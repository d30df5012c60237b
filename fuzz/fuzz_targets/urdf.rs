//! The URDF reader with its meshes, on arbitrary bytes. The input is up to four parts separated
//! by [`SEPARATOR`]: the URDF text, then the bytes of `mesh.stl`, `mesh.dae` and `mesh.obj`,
//! written into a private folder beside the URDF (`fuzz/run.sh` seeds it with the shared robots,
//! their mesh references pointed at those three files, and shared meshes). Any outcome but a
//! panic, a hang, a stack overflow or an out-of-memory is fine; a robot that converts must also
//! load as a rig whose rest pose has finite forward kinematics.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use ik_playground::io::load_rig_from_slice;
use ik_playground::io::urdf;
use ik_playground::kinematics::forward_kinematics;
use libfuzzer_sys::fuzz_target;

/// Between the parts of an input.
const SEPARATOR: &[u8] = b"\n@@IKP-PART@@\n";

const MESHES: [&str; 3] = ["mesh.stl", "mesh.dae", "mesh.obj"];

/// This process's folder for the parts.
fn folder() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("ikp-fuzz-urdf-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("a scratch folder");
        d
    })
}

/// `data` split at each [`SEPARATOR`], at most `n` parts.
fn parts(data: &[u8], n: usize) -> Vec<&[u8]> {
    let mut out = Vec::new();
    let mut rest = data;
    while out.len() + 1 < n {
        match rest.windows(SEPARATOR.len()).position(|w| w == SEPARATOR) {
            Some(i) => {
                out.push(&rest[..i]);
                rest = &rest[i + SEPARATOR.len()..];
            }
            None => break,
        }
    }
    out.push(rest);
    out
}

fuzz_target!(|data: &[u8]| {
    let dir = folder();
    let p = parts(data, 1 + MESHES.len());
    for (k, name) in MESHES.iter().enumerate() {
        let path = dir.join(name);
        match p.get(k + 1) {
            Some(bytes) => std::fs::write(&path, bytes).expect("writes a mesh"),
            None => {
                let _ = std::fs::remove_file(&path);
            }
        }
    }
    let urdf_path = dir.join("robot.urdf");
    let Ok(c) = urdf::convert(&urdf_path, p[0], &[]) else {
        return;
    };
    let rf = load_rig_from_slice(&c.glb, None, "fuzz-robot.glb")
        .expect("a converted robot loads as a rig");
    let mut world = Vec::new();
    forward_kinematics(&rf.rig, &rf.rig.rest_pose(), &mut world);
    assert!(
        world.iter().all(|w| w.is_finite()),
        "a converted robot with a non-finite rest pose"
    );
});
