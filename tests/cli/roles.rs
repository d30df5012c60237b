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

/// The built-in humanoid, by name as the window opens it: its listed effectors include the
/// head.
#[test]
fn the_built_in_humanoid_has_a_head_goal() {
    let o = run(&["info", "humanoid", "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let head = v["goals"]
        .as_array()
        .expect("goals")
        .iter()
        .find(|g| g["role"] == "head")
        .unwrap_or_else(|| panic!("no head goal in {}", v["goals"]));
    assert_eq!(head["effector"], "head");
    assert_eq!(head["chain_root"], "neck");
}

/// A character as BrainStem is written: nodes without names, a skeleton turned upright by its
/// parents' transforms, one hand with three long fingers and the other with none (so the
/// joints' box is lopsided). The shape still gives two hands, two feet and a head, each on its
/// own side.
#[test]
fn a_nameless_lopsided_character_gets_its_roles_from_its_shape() {
    let mut v = crate::common::nameless_lopsided_humanoid();
    // the scene's roots under a Z-up node and its inverse, as COLLADA exporters wrap them
    let roots = v["scenes"][0]["nodes"].clone();
    let nodes = v["nodes"].as_array_mut().expect("nodes");
    let inner = nodes.len();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    nodes.push(serde_json::json!({"children": roots, "rotation": [h, 0.0, 0.0, h]}));
    nodes.push(serde_json::json!({"children": [inner], "rotation": [-h, 0.0, 0.0, h]}));
    v["scenes"][0]["nodes"] = serde_json::json!([inner + 1]);
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("nameless.gltf");
    std::fs::write(&p, v.to_string()).expect("writes");
    let o = run(&["info", p.to_str().expect("utf-8"), "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let goals = v["goals"].as_array().expect("goals");
    let at = |role: &str| -> [f64; 3] {
        let g = goals
            .iter()
            .find(|g| g["role"] == role)
            .unwrap_or_else(|| panic!("no {role} in {goals:?}"));
        let p = g["point"].as_array().expect("point");
        [0, 1, 2].map(|i| p[i].as_f64().expect("number"))
    };
    let (hl, hr, fl, fr, head) = (
        at("hand_left"),
        at("hand_right"),
        at("foot_left"),
        at("foot_right"),
        at("head"),
    );
    assert!(hl[0] > 0.5 && hr[0] < -0.5, "hands {hl:?} {hr:?}");
    assert!(fl[0] > 0.0 && fr[0] < 0.0, "feet {fl:?} {fr:?}");
    assert!(head[1] > hl[1] && head[0].abs() < 0.05, "head {head:?}");
}

/// A robot whose head link is framed at the torso (as the Unitree G1's `head_joint`), its
/// mesh above: the head goal grabs the top of the head, not the torso's origin, and moves
/// the waist that carries it rather than nothing.
#[test]
fn a_robot_head_framed_at_the_torso_is_grabbed_at_its_top() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut links = String::from(r#"<link name="pelvis"/><link name="torso_link"/>"#);
    let mut joints = String::from(
        r#"<joint name="waist_yaw_joint" type="revolute"><parent link="pelvis"/><child link="torso_link"/>
             <origin xyz="0 0 0.05"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
           <link name="head_link"><visual><origin xyz="0 0 0.45"/><geometry><box size="0.15 0.15 0.2"/></geometry></visual></link>
           <joint name="head_joint" type="fixed"><parent link="torso_link"/><child link="head_link"/><origin xyz="0 0 -0.05"/></joint>"#,
    );
    for (side, y) in [("left", 1.0), ("right", -1.0)] {
        let mut parent = "torso_link".to_string();
        for (name, xyz) in [
            ("shoulder", format!("0 {} 0.3", 0.2 * y)),
            ("elbow", "0 0 -0.25".to_string()),
            ("wrist", "0 0 -0.25".to_string()),
        ] {
            let child = format!("{side}_{name}_link");
            links.push_str(&format!(r#"<link name="{child}"/>"#));
            joints.push_str(&format!(
                r#"<joint name="{side}_{name}_joint" type="revolute"><parent link="{parent}"/><child link="{child}"/>
                   <origin xyz="{xyz}"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>"#
            ));
            parent = child;
        }
        let mut parent = "pelvis".to_string();
        for (name, xyz) in [
            ("hip", format!("0 {} -0.05", 0.1 * y)),
            ("knee", "0 0 -0.35".to_string()),
            ("ankle", "0 0 -0.35".to_string()),
        ] {
            let child = format!("{side}_{name}_link");
            links.push_str(&format!(r#"<link name="{child}"/>"#));
            joints.push_str(&format!(
                r#"<joint name="{side}_{name}_joint" type="revolute"><parent link="{parent}"/><child link="{child}"/>
                   <origin xyz="{xyz}"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>"#
            ));
            parent = child;
        }
    }
    let p = dir.path().join("g1like.urdf");
    std::fs::write(
        &p,
        format!(r#"<?xml version="1.0"?><robot name="g1like">{links}{joints}</robot>"#),
    )
    .expect("writes");
    let o = run(&["info", p.to_str().expect("utf-8"), "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let goals = v["goals"].as_array().expect("goals");
    let head = goals
        .iter()
        .find(|g| g["role"] == "head")
        .unwrap_or_else(|| panic!("no head in {goals:?}"));
    let z = head["point"][2].as_f64().expect("z");
    // the box spans 0.35..0.55 above the torso's frame (which sits at the pelvis)
    assert!((z - 0.55).abs() < 0.02, "head grabbed at z = {z}: {head}");
    assert_eq!(head["chain_root"], "waist_yaw_joint", "{head}");
    for role in ["hand_left", "hand_right", "foot_left", "foot_right"] {
        assert!(goals.iter().any(|g| g["role"] == role), "no {role}");
    }
}
