//! The shared characters of `../shared/gltf` through the CLI (skipped when absent): both hands
//! and both feet get goals of the right shape, and a turned hand is reached moving only its arm.

use glam::DVec3;
use serde_json::Value;

use crate::common::shared;
use crate::posing::*;

#[test]
fn shared_characters_get_both_hands_and_both_feet() {
    // third-party characters in ../shared/gltf (beside the project; see its README)
    let files = [
        "gltf/CesiumMan/CesiumMan.glb",
        "gltf/RiggedFigure/RiggedFigure.glb",
        "gltf/Fox/Fox.glb",
        "gltf/Cryptovoxels_VRM/cryptovoxels.vrm",
        "gltf/RobotExpressive/RobotExpressive.glb",
    ];
    let dir = tempdir();
    for f in files {
        let path = shared(f);
        if !path.is_file() {
            eprintln!("skipped: {} not found", path.display());
            continue;
        }
        let doc = info(&path);
        let origins: Vec<DVec3> = doc["joints"]
            .as_array()
            .expect("joints")
            .iter()
            .map(|j| vec3(&j["origin"]))
            .collect();
        let joints = check_goal_shape(&doc, box_size(&origins), f);
        let goals = goals_of(&doc);
        let list = names_of(goals);
        for role in ["hand_left", "hand_right", "foot_left", "foot_right"] {
            assert!(
                goals.iter().any(|g| g["role"] == role),
                "{f}: no {role}: {list:?}"
            );
        }
        for control in ["Foot.L", "Foot.R", "PoleTarget.L", "PoleTarget.R"] {
            assert!(
                goals.iter().all(|g| g["effector"] != control),
                "{f}: {control} is a goal: {list:?}"
            );
        }
        // the left hand turned 20° about its chain root: reached, only its chain moves
        let g = goals
            .iter()
            .find(|g| g["role"] == "hand_left")
            .expect("a left hand");
        let find = |n: &Value| {
            joints
                .iter()
                .position(|j| j.0 == n.as_str().expect("name"))
                .expect("a joint")
        };
        let (e, r) = (find(&g["effector"]), find(&g["chain_root"]));
        let mut chain = vec![e];
        while *chain.last().expect("one") != r {
            chain.push(joints[*chain.last().expect("one")].2.expect("above"));
        }
        let p = vec3(&g["point"]);
        let pivot = joints[r].1;
        let target = turned(p, pivot, square_to(p - pivot), 20.0);
        let out = dir.path().join("posed.glb");
        let name = g["effector"].as_str().expect("name");
        let res = solve_json(&path, &out, &["--goal", &goal_arg(name, target)]);
        assert_eq!(res["reached"], true, "{f}: {res}");
        assert!(res["goals"][0]["error"].as_f64().expect("error") < TOLERANCE);
        for m in moved_of(&res) {
            assert!(
                chain.iter().any(|&j| joints[j].0 == m),
                "{f}: {m} moved, outside the left arm's chain"
            );
        }
    }
}
