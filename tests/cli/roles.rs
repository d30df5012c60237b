//! Default goals' roles through `info --json`: every shared character gets its hands, feet and
//! head (by name, or by the skeleton's shape where names say nothing or disagree); a humanoid
//! whose bones have no names gets them from its shape; sides numbered differently still pair
//! for mirroring.

use serde_json::Value;

use crate::common::{run, shared, text};

fn roles(path: &std::path::Path) -> Vec<(String, String)> {
    let o = run(&["info", path.to_str().expect("utf-8"), "--json"]);
    assert!(
        o.status.success(),
        "{}: {}",
        path.display(),
        text(&o.stderr)
    );
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    v["goals"]
        .as_array()
        .expect("goals")
        .iter()
        .map(|g| {
            (
                g["role"].as_str().expect("role").to_string(),
                g["effector"].as_str().expect("effector").to_string(),
            )
        })
        .collect()
}

fn has(roles: &[(String, String)], role: &str) -> bool {
    roles.iter().any(|(r, _)| r == role)
}

/// The shared characters and the built-in humanoid: hands, feet and a head each.
#[test]
fn every_shared_character_gets_hands_feet_and_a_head() {
    let humanoid = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/humanoid.gltf");
    let mut files = vec![humanoid];
    for rel in [
        "gltf/CesiumMan/CesiumMan.glb",
        "gltf/RiggedFigure/RiggedFigure.glb",
        "gltf/Fox/Fox.glb",
        "gltf/RobotExpressive/RobotExpressive.glb",
    ] {
        let p = shared(rel);
        if p.is_file() {
            files.push(p);
        } else {
            eprintln!("skipped: {} is absent", p.display());
        }
    }
    for f in files {
        let r = roles(&f);
        let quadruped = f.ends_with("Fox.glb");
        for role in ["hand_left", "hand_right", "foot_left", "foot_right", "head"] {
            assert!(
                has(&r, role) || quadruped && role.starts_with("hand"),
                "{}: no {role} in {r:?}",
                f.display()
            );
        }
        assert!(has(&r, "head"), "{}: no head in {r:?}", f.display());
    }
}

/// The built-in humanoid with every node's name replaced by a number (as exporters write
/// unnamed nodes): the roles come from the shape — two hands, two feet and a head, not five
/// tips.
#[test]
fn a_humanoid_without_names_gets_its_roles_from_its_shape() {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/humanoid.gltf");
    let mut v: Value =
        serde_json::from_str(&std::fs::read_to_string(&src).expect("reads")).expect("JSON");
    for (i, n) in v["nodes"]
        .as_array_mut()
        .expect("nodes")
        .iter_mut()
        .enumerate()
    {
        n["name"] = Value::String(format!("node{}", 1000 + 37 * i));
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("unnamed.gltf");
    std::fs::write(&p, v.to_string()).expect("writes");
    let r = roles(&p);
    for role in ["hand_left", "hand_right", "foot_left", "foot_right", "head"] {
        assert!(has(&r, role), "no {role} in {r:?}");
    }
}

/// The Fox's hands are `b_LeftHand_011` and `b_RightHand_08`: they pair for mirroring (names
/// compared without case, separators and numbers), and so do the limbs above them.
#[test]
fn sides_numbered_differently_pair_for_mirroring() {
    let p = shared("gltf/Fox/Fox.glb");
    if !p.is_file() {
        eprintln!("skipped: {} is absent", p.display());
        return;
    }
    let rig = ik_playground::io::load_rig(&p).expect("loads").rig;
    let left = rig.find("b_LeftHand_011").expect("left hand");
    let right = rig.find("b_RightHand_08").expect("right hand");
    assert_eq!(
        ik_playground::ik::body::mirror_joint(&rig, left),
        Some(right)
    );
    assert_eq!(
        ik_playground::ik::body::mirror_joint(&rig, right),
        Some(left)
    );
    let pairs = ik_playground::ik::body::mirror_pairs(&rig, left);
    assert!(pairs.len() >= 2, "{pairs:?}");
}
