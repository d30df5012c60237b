//! Posing the characters of each naming family through the CLI (Mixamo, Blender with IK-control
//! bones, childless limb bones, a four-legged creature, side suffixes and words, a VRM humanoid,
//! `extras.ik.tip`): `info --json` gives the goals they should get, and `solve --json` reaches
//! a turned hand or foot moving only its limb's chain. The characters are built by
//! [`crate::posing`].

use glam::DVec3;
use serde_json::json;

use crate::posing::*;

#[test]
fn mixamo_characters_pose_by_hands_feet_and_head() {
    let dir = tempdir();
    let cm = Build {
        height: 172.0,
        arm_down: 40.0,
        fingers: 5,
        finger_bones: 4,
        ..T_POSE
    };
    let small = Build {
        height: 1.2,
        arm_down: 15.0,
        fingers: 3,
        finger_bones: 4,
        ..T_POSE
    };
    let tall = Build {
        finger_bones: 4,
        ..T_POSE
    };
    let cases = [
        (
            tall,
            Variant {
                skinned: true,
                ..PLAIN
            },
        ),
        // Mixamo's own files: centimetres under an Armature scaled by 0.01, with a mesh
        (
            cm,
            Variant {
                skinned: true,
                mesh: true,
                roll: true,
                armature: Some(0.01),
            },
        ),
        (
            small,
            Variant {
                roll: true,
                ..PLAIN
            },
        ),
    ];
    let m = |s: &str| format!("mixamorig:{s}");
    for (k, (b, v)) in cases.iter().enumerate() {
        let c = humanoid(b, &mixamo).finish(*v);
        let path = c.write(dir.path(), &format!("mixamo{k}.gltf"));
        let want = [
            Want::origin(&c, "hand_left", &m("LeftHand"), &m("LeftShoulder")),
            Want::origin(&c, "hand_right", &m("RightHand"), &m("RightShoulder")),
            Want::origin(&c, "foot_left", &m("LeftFoot"), &m("LeftUpLeg")),
            Want::origin(&c, "foot_right", &m("RightFoot"), &m("RightUpLeg")),
            Want::origin(&c, "head", &m("Head"), &m("Neck")),
        ];
        let what = format!("mixamo {k} {b:?} {v:?}");
        check_goals(
            &c,
            &info(&path),
            &want,
            &[
                &m("LeftHandMiddle4"),
                &m("LeftToe_End"),
                &m("LeftToeBase"),
                &m("HeadTop_End"),
            ],
            &what,
        );
        check_reach(&c, &path, dir.path(), &want[0]);
        check_reach(&c, &path, dir.path(), &want[3]);
    }
}

/// Blender's IK controls: `foot_ik.L`, `knee_target.L`, `hand_ik.R`, … hang from the root bone
/// (or the armature) beside the body.
fn add_blender_controls(c: &mut Character, parent: Option<&str>) {
    for (name, near, lift) in [
        ("foot_ik.L", "foot.L", DVec3::ZERO),
        ("foot_ik.R", "foot.R", DVec3::ZERO),
        ("knee_target.L", "shin.L", DVec3::new(0.0, 0.0, 0.5)),
        ("knee_target.R", "shin.R", DVec3::new(0.0, 0.0, 0.5)),
        ("hand_ik.R", "hand.R", DVec3::ZERO),
    ] {
        let at = c.bones[c.index(near)].head + lift;
        c.add_control(name, parent, at);
    }
}

#[test]
fn blender_characters_never_pick_ik_controls() {
    let dir = tempdir();
    let controls = [
        "foot_ik.L",
        "foot_ik.R",
        "knee_target.L",
        "knee_target.R",
        "hand_ik.R",
    ];
    for (k, (b, v, root_bone)) in [
        (
            T_POSE,
            Variant {
                roll: true,
                ..PLAIN
            },
            true,
        ),
        (
            Build {
                height: 2.3,
                arm_down: 30.0,
                ..T_POSE
            },
            Variant {
                skinned: true,
                mesh: true,
                roll: true,
                armature: Some(1.0),
            },
            false,
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let names = |slot: Slot, side: Side| {
            if slot == Slot::Root && !root_bone {
                None
            } else {
                blender(slot, side)
            }
        };
        let mut c = humanoid(&b, &names);
        add_blender_controls(&mut c, root_bone.then_some("root"));
        let c = c.finish(v);
        let path = c.write(dir.path(), &format!("blender{k}.gltf"));
        let want = [
            Want::origin(&c, "hand_left", "hand.L", "shoulder.L"),
            Want::origin(&c, "hand_right", "hand.R", "shoulder.R"),
            Want::origin(&c, "foot_left", "foot.L", "thigh.L"),
            Want::origin(&c, "foot_right", "foot.R", "thigh.R"),
            // the head is a childless bone: its tip
            Want::tip(&c, "head", "head", "neck"),
        ];
        let what = format!("blender {k} {b:?} {v:?}");
        check_goals(&c, &info(&path), &want, &controls, &what);
        check_reach(&c, &path, dir.path(), &want[1]);
        check_reach(&c, &path, dir.path(), &want[2]);
    }
}

#[test]
fn childless_limb_bones_are_grabbed_at_their_tips() {
    let dir = tempdir();
    // Blender's names without hands, fingers, feet and toes: the forearm and the shin are
    // the limbs' last bones; two root-level controls are named plainly like feet
    let names = |slot: Slot, side: Side| match slot {
        Slot::Root | Slot::Hand | Slot::Finger(..) | Slot::Foot | Slot::Toe => None,
        _ => blender(slot, side),
    };
    let ends = ["forearm.L", "forearm.R", "shin.L", "shin.R", "head"];
    for (k, (b, v)) in [
        (T_POSE, PLAIN),
        (
            Build {
                height: 0.9,
                arm_down: 45.0,
                ..T_POSE
            },
            Variant {
                skinned: true,
                mesh: true,
                roll: true,
                armature: Some(1.0),
            },
        ),
        (
            Build {
                height: 3.0,
                arm_down: 10.0,
                ..T_POSE
            },
            Variant {
                skinned: true,
                mesh: false,
                roll: true,
                armature: Some(0.5),
            },
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let mut c = humanoid(&b, &names);
        for (ctrl, near) in [("foot.L", "shin.L"), ("foot.R", "shin.R")] {
            let at = c.bones[c.index(near)].head * DVec3::new(1.0, 0.1, 1.0);
            c.add_control(ctrl, None, at);
        }
        // the mesh around each last bone ends at 0.6 of the bone before it
        for e in ends {
            let i = c.index(e);
            let p = c.bones[i].parent.expect("parent");
            let (head, before) = (c.bones[i].head, c.bones[p].head);
            c.bones[i].mesh_end = Some(head + (head - before) * 0.6);
        }
        let c = c.finish(Variant {
            armature: v.armature.or(Some(1.0)),
            ..v
        });
        let path = c.write(dir.path(), &format!("leaves{k}.gltf"));
        let want = [
            Want::tip(&c, "hand_left", "forearm.L", "shoulder.L"),
            Want::tip(&c, "hand_right", "forearm.R", "shoulder.R"),
            Want::tip(&c, "foot_left", "shin.L", "thigh.L"),
            Want::tip(&c, "foot_right", "shin.R", "thigh.R"),
            Want::tip(&c, "head", "head", "neck"),
        ];
        for w in &want[..4] {
            // not the pivot: the tip of a limb is a good part of a bone's length away
            assert!(w.point.distance(c.origin(&w.effector)) > 0.05 * c.size());
        }
        let what = format!("leaves {k} {b:?} {v:?}");
        check_goals(&c, &info(&path), &want, &["foot.L", "foot.R"], &what);
        check_reach(&c, &path, dir.path(), &want[0]);
        check_reach(&c, &path, dir.path(), &want[3]);
    }
}

/// A four-legged creature (+Z forward) with a head and a claw of three toes on each foot, their
/// tips within 4 cm of each other; `size` scales the body, not the claws.
fn creature(size: f64, named: bool) -> Character {
    let n = |s: &str| if named { s.to_string() } else { opaque(s) };
    let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z) * size;
    let mut c = Character::default();
    c.add(&n("b_Hip"), None, p(0.0, 0.50, -0.30));
    c.add(&n("b_Spine01"), Some(&n("b_Hip")), p(0.0, 0.52, -0.10));
    c.add(&n("b_Spine02"), Some(&n("b_Spine01")), p(0.0, 0.52, 0.15));
    c.add(&n("b_Neck"), Some(&n("b_Spine02")), p(0.0, 0.58, 0.30));
    c.add(&n("b_Head"), Some(&n("b_Neck")), p(0.0, 0.68, 0.42));
    c.add(&n("b_Jaw"), Some(&n("b_Head")), p(0.0, 0.62, 0.58));
    for (side, sx) in [("Left", 1.0), ("Right", -1.0)] {
        let legs = [
            (
                "b_Spine02",
                [
                    format!("b_{side}UpperArm"),
                    format!("b_{side}ForeArm"),
                    format!("b_{side}Hand"),
                ],
                "Finger",
                [
                    p(0.10 * sx, 0.46, 0.18),
                    p(0.10 * sx, 0.27, 0.20),
                    p(0.10 * sx, 0.07, 0.19),
                ],
            ),
            (
                "b_Hip",
                [
                    format!("b_{side}Leg01"),
                    format!("b_{side}Leg02"),
                    format!("b_{side}Foot"),
                ],
                "Toe",
                [
                    p(0.10 * sx, 0.45, -0.32),
                    p(0.10 * sx, 0.26, -0.36),
                    p(0.10 * sx, 0.07, -0.30),
                ],
            ),
        ];
        for (from, bones, toe, at) in legs {
            let mut up = n(from);
            for (b, a) in bones.iter().zip(at) {
                c.add(&n(b), Some(&up), a);
                up = n(b);
            }
            for k in 0..3 {
                let dx = 0.012 * (f64::from(k) - 1.0);
                let t1 = at[2] + DVec3::new(dx, -0.025, 0.012);
                let t2 = t1 + DVec3::new(0.3 * dx, -0.01, 0.015);
                let a = n(&format!("b_{side}{toe}{k}a"));
                c.add(&a, Some(&up), t1);
                c.add(&n(&format!("b_{side}{toe}{k}b")), Some(&a), t2);
            }
        }
    }
    c
}

#[test]
fn a_creature_keeps_all_four_feet_and_its_head() {
    let dir = tempdir();
    for (k, (size, named, v)) in [
        (
            1.0,
            true,
            Variant {
                skinned: true,
                mesh: true,
                ..PLAIN
            },
        ),
        (
            0.6,
            false,
            Variant {
                skinned: true,
                roll: true,
                ..PLAIN
            },
        ),
        (1.4, false, PLAIN),
    ]
    .into_iter()
    .enumerate()
    {
        let c = creature(size, named).finish(v);
        let n = |s: &str| if named { s.to_string() } else { opaque(s) };
        // the claws really are within 4 cm
        for foot in ["Left", "Right"] {
            for toe in ["Finger", "Toe"] {
                let tips: Vec<DVec3> = (0..3)
                    .map(|t| c.origin(&n(&format!("b_{foot}{toe}{t}b"))))
                    .collect();
                assert!(tips[0].distance(tips[2]) < 0.04, "{tips:?}");
            }
        }
        let path = c.write(dir.path(), &format!("creature{k}.gltf"));
        let what = format!("creature {k} size {size} named {named} {v:?}");
        let doc = info(&path);
        let feet = [
            ("hand_left", "b_LeftHand", "b_LeftUpperArm"),
            ("hand_right", "b_RightHand", "b_RightUpperArm"),
            ("foot_left", "b_LeftFoot", "b_LeftLeg01"),
            ("foot_right", "b_RightFoot", "b_RightLeg01"),
        ];
        if named {
            let mut want: Vec<Want> = feet
                .iter()
                .map(|(r, e, root)| Want::origin(&c, r, e, root))
                .collect();
            want.push(Want::origin(&c, "head", "b_Head", "b_Neck"));
            check_goals(&c, &doc, &want, &[], &what);
            check_reach(&c, &path, dir.path(), &want[0]);
            check_reach(&c, &path, dir.path(), &want[3]);
            continue;
        }
        // without names: a goal on each ankle (above its claw) and one on the head, whatever
        // their roles, a side's role on that side
        check_goal_shape(&doc, c.size(), &what);
        let goals = goals_of(&doc);
        let list = names_of(goals);
        assert_eq!(goals.len(), 5, "{what}: {list:?}");
        for (_, e, root) in feet {
            let g = goals
                .iter()
                .find(|g| g["effector"] == n(e).as_str())
                .unwrap_or_else(|| panic!("{what}: no goal on {e}: {list:?}"));
            assert_eq!(g["chain_root"], n(root).as_str(), "{what}: {e}");
            assert!(vec3(&g["point"]).distance(c.origin(&n(e))) < 1e-5 * c.size());
        }
        let head = [n("b_Head"), n("b_Jaw")];
        assert!(
            goals
                .iter()
                .any(|g| head.iter().any(|h| g["effector"] == h.as_str())),
            "{what}: no goal on the head: {list:?}"
        );
        for g in goals {
            let x = vec3(&g["point"]).x;
            match g["role"].as_str() {
                Some("hand_left" | "foot_left") => assert!(x > 0.0, "{what}: {g}"),
                Some("hand_right" | "foot_right") => assert!(x < 0.0, "{what}: {g}"),
                _ => {}
            }
        }
        let w = Want::origin(&c, "tip", &n("b_RightFoot"), &n("b_RightLeg01"));
        check_reach(&c, &path, dir.path(), &w);
    }
}

#[test]
fn side_suffixes_and_words_name_the_limbs() {
    let dir = tempdir();
    // Unreal's IK bones hang from its root bone
    let mut ue = humanoid(
        &Build {
            arm_down: 45.0,
            ..T_POSE
        },
        &unreal,
    );
    for (name, parent, near) in [
        ("ik_foot_root", "root", None),
        ("ik_foot_l", "ik_foot_root", Some("foot_l")),
        ("ik_foot_r", "ik_foot_root", Some("foot_r")),
        ("ik_hand_root", "root", None),
        ("ik_hand_gun", "ik_hand_root", Some("hand_r")),
        ("ik_hand_r", "ik_hand_gun", Some("hand_r")),
        ("ik_hand_l", "ik_hand_gun", Some("hand_l")),
    ] {
        let at = near.map_or(DVec3::ZERO, |b| ue.bones[ue.index(b)].head);
        ue.add_control(name, Some(parent), at);
    }
    let ue = ue.finish(Variant {
        skinned: true,
        mesh: true,
        ..PLAIN
    });
    let unity_c = humanoid(
        &Build {
            height: 1.6,
            arm_down: 20.0,
            ..T_POSE
        },
        &unity,
    )
    .finish(Variant {
        skinned: true,
        roll: true,
        ..PLAIN
    });
    let spaced_c = humanoid(&T_POSE, &spaced).finish(Variant {
        roll: true,
        armature: Some(2.0),
        ..PLAIN
    });
    let cases: [(&str, &Character, [&str; 10], Vec<&str>); 3] = [
        (
            "unreal",
            &ue,
            [
                "hand_l",
                "clavicle_l",
                "hand_r",
                "clavicle_r",
                "foot_l",
                "thigh_l",
                "foot_r",
                "thigh_r",
                "head",
                "neck_01",
            ],
            vec![
                "ik_foot_l",
                "ik_foot_r",
                "ik_hand_l",
                "ik_hand_r",
                "ik_hand_gun",
                "ball_l",
            ],
        ),
        (
            "unity",
            &unity_c,
            [
                "LeftHand",
                "LeftShoulder",
                "RightHand",
                "RightShoulder",
                "LeftFoot",
                "LeftUpperLeg",
                "RightFoot",
                "RightUpperLeg",
                "Head",
                "Neck",
            ],
            vec!["LeftToes", "LeftMiddleDistal"],
        ),
        (
            "spaced",
            &spaced_c,
            [
                "Left wrist",
                "Left shoulder",
                "Right wrist",
                "Right shoulder",
                "Left ankle",
                "Left leg",
                "Right ankle",
                "Right leg",
                "Head",
                "Neck",
            ],
            vec!["Left toe", "HeadTop", "MiddleFinger3_L"],
        ),
    ];
    for (family, c, n, never) in cases {
        let path = c.write(dir.path(), &format!("{family}.gltf"));
        let grab = |role, e: &str, root: &str| {
            if c.children(c.index(e)).is_empty() {
                Want::tip(c, role, e, root)
            } else {
                Want::origin(c, role, e, root)
            }
        };
        let want = [
            grab("hand_left", n[0], n[1]),
            grab("hand_right", n[2], n[3]),
            grab("foot_left", n[4], n[5]),
            grab("foot_right", n[6], n[7]),
            grab("head", n[8], n[9]),
        ];
        check_goals(c, &info(&path), &want, &never, family);
        check_reach(c, &path, dir.path(), &want[0]);
        check_reach(c, &path, dir.path(), &want[2]);
    }
}

#[test]
fn a_vrm_humanoid_says_which_bone_is_which() {
    let dir = tempdir();
    // meaningless names, facing −Z (VRM 0.x: the left hand at −X), one two-bone finger per hand
    // (so the shape alone would take the fingertip and swap the sides)
    let b = Build {
        fingers: 1,
        finger_bones: 2,
        facing_back: true,
        arm_down: 25.0,
        ..T_POSE
    };
    let mut c = humanoid(&b, &meaningless).finish(Variant {
        skinned: true,
        mesh: true,
        ..PLAIN
    });
    let n = |slot, side| meaningless(slot, side).expect("named");
    for (bone, slot, side) in [
        ("hips", Slot::Hips, Side::Mid),
        ("leftUpperArm", Slot::UpperArm, Side::L),
        ("leftHand", Slot::Hand, Side::L),
        ("rightHand", Slot::Hand, Side::R),
        ("leftFoot", Slot::Foot, Side::L),
        ("rightFoot", Slot::Foot, Side::R),
        ("leftToes", Slot::Toe, Side::L),
        ("head", Slot::Head, Side::Mid),
    ] {
        c.vrm.push((bone, n(slot, side)));
    }
    let path = c.write(dir.path(), "character.vrm.gltf");
    assert!(c.origin(&n(Slot::Hand, Side::L)).x < 0.0);
    let want = [
        Want::origin(
            &c,
            "hand_left",
            &n(Slot::Hand, Side::L),
            &n(Slot::Clavicle, Side::L),
        ),
        Want::origin(
            &c,
            "hand_right",
            &n(Slot::Hand, Side::R),
            &n(Slot::Clavicle, Side::R),
        ),
        Want::origin(
            &c,
            "foot_left",
            &n(Slot::Foot, Side::L),
            &n(Slot::Thigh, Side::L),
        ),
        Want::origin(
            &c,
            "foot_right",
            &n(Slot::Foot, Side::R),
            &n(Slot::Thigh, Side::R),
        ),
        Want::origin(
            &c,
            "head",
            &n(Slot::Head, Side::Mid),
            &n(Slot::Neck, Side::Mid),
        ),
    ];
    check_goals(&c, &info(&path), &want, &[], "vrm");
    check_reach(&c, &path, dir.path(), &want[1]);
}

#[test]
fn an_explicit_ik_tip_is_where_a_childless_bone_is_grabbed() {
    let dir = tempdir();
    // Blender names; hands without fingers (childless), feet with toes
    let b = Build {
        fingers: 0,
        arm_down: 35.0,
        ..T_POSE
    };
    let mut c = humanoid(&b, &blender);
    for e in ["hand.L", "hand.R", "head"] {
        let i = c.index(e);
        let p = c.bones[i].parent.expect("parent");
        let (head, before) = (c.bones[i].head, c.bones[p].head);
        c.bones[i].mesh_end = Some(head + (head - before) * 0.5);
    }
    let mut c = c.finish(Variant {
        skinned: true,
        mesh: true,
        roll: true,
        armature: Some(1.0),
    });
    // the tip in the hand's own frame (rolled, so not the world's axes)
    let tip = DVec3::new(0.01, 0.12, -0.02);
    c.bone_mut("hand.L").ik = Some(json!({"joint": "ball", "tip": tip.to_array()}));
    // a tip on a bone with a child is not where it is grabbed
    c.bone_mut("foot.L").ik = Some(json!({"joint": "ball", "tip": [0.0, 0.3, 0.0]}));
    let path = c.write(dir.path(), "tipped.gltf");
    let explicit = c.world(c.index("hand.L")).transform_point3(tip);
    let want = [
        Want::tip(&c, "hand_left", "hand.L", "shoulder.L"),
        Want::tip(&c, "hand_right", "hand.R", "shoulder.R"),
        Want::origin(&c, "foot_left", "foot.L", "thigh.L"),
        Want::origin(&c, "foot_right", "foot.R", "thigh.R"),
        Want::tip(&c, "head", "head", "neck"),
    ];
    assert!(want[0].point.distance(explicit) < 1e-12);
    // the three sources differ, so the test tells which was taken
    let mesh_end = c.at(c.bones[c.index("hand.L")].mesh_end.expect("mesh end"));
    assert!(explicit.distance(mesh_end) > 0.02 && explicit.distance(c.continued("hand.L")) > 0.02);
    assert!(
        want[1].point.distance(c.continued("hand.R")) > 0.02,
        "the mesh's tip"
    );
    check_goals(&c, &info(&path), &want, &[], "extras.ik.tip");
    check_reach(&c, &path, dir.path(), &want[0]);
    check_reach(&c, &path, dir.path(), &want[1]);
}
