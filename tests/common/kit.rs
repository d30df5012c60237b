//! Rigs, poses and goals built in code for the integration tests, on the library's public API
//! (the crate's own `ik::test_kit` is for its unit tests only): a planar chain, and seeded
//! random rigs of every joint kind with random poses and goals on them.

use glam::{DQuat, DVec3};
use ik_playground::ik::{limits, Goal};
use ik_playground::kinematics::{
    forward_kinematics, BallLimits, Joint, JointKind, Limits, Rig, Trs,
};
use rand::rngs::SmallRng;
use rand::Rng;

/// A rest transform that only translates, by (x, y, z).
pub fn at(x: f64, y: f64, z: f64) -> Trs {
    Trs {
        translation: DVec3::new(x, y, z),
        ..Trs::IDENTITY
    }
}

/// A planar chain of pins about z, joint `i` with `limits[i]`, the links along x of
/// `links[i]` (from joint `i` to the next joint, the last one to a fixed tip).
pub fn planar(links: &[f64], limits: &[Option<Limits>]) -> Rig {
    let mut joints = vec![];
    for (i, lim) in limits.iter().enumerate() {
        joints.push(Joint::new(
            format!("j{i}"),
            i.checked_sub(1),
            if i == 0 {
                Trs::IDENTITY
            } else {
                at(links[i - 1], 0.0, 0.0)
            },
            JointKind::Revolute {
                axis: DVec3::Z,
                limits: *lim,
            },
        ));
    }
    let n = limits.len();
    joints.push(Joint::new(
        "tip",
        Some(n - 1),
        at(links[n - 1], 0.0, 0.0),
        JointKind::Fixed,
    ));
    Rig::new(joints).expect("a valid chain")
}

/// A random unit vector (drawn in the unit ball, away from its centre).
pub fn unit(rng: &mut SmallRng) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if (0.1..1.0).contains(&v.length()) {
            return v.normalize();
        }
    }
}

/// A random tree of `n` joints of every kind but free: fixed joints, pins with and without
/// limits, limited prisms, balls with cone and twist limits or none; random rest transforms.
pub fn random_rig(rng: &mut SmallRng, n: usize) -> Rig {
    let mut joints = Vec::new();
    for i in 0..n {
        let parent = (i > 0).then(|| rng.random_range(i.saturating_sub(2)..i));
        let axis = if rng.random_bool(0.6) {
            [DVec3::X, DVec3::Y, DVec3::Z, -DVec3::X][rng.random_range(0..4)]
        } else {
            unit(rng)
        };
        let lo = rng.random_range(-2.5..0.0);
        let hi = rng.random_range(0.0..2.5);
        let kind = match rng.random_range(0..6) {
            0 => JointKind::Fixed,
            1 | 2 => JointKind::Revolute {
                axis,
                limits: rng.random_bool(0.8).then_some(Limits { lo, hi }),
            },
            3 => JointKind::Prismatic {
                axis,
                limits: Some(Limits {
                    lo: lo * 0.1,
                    hi: hi * 0.1,
                }),
            },
            4 => JointKind::Ball {
                limits: BallLimits {
                    swing: rng.random_bool(0.7).then(|| rng.random_range(0.2..2.0)),
                    twist: rng.random_bool(0.7).then_some(Limits {
                        lo: lo * 0.5,
                        hi: hi * 0.5,
                    }),
                    twist_axis: unit(rng),
                },
            },
            _ => JointKind::Ball {
                limits: BallLimits::FREE,
            },
        };
        let rest = Trs {
            translation: unit(rng) * rng.random_range(0.1..0.4),
            rotation: DQuat::from_axis_angle(unit(rng), rng.random_range(-1.0..1.0)),
            scale: DVec3::ONE,
        };
        joints.push(Joint::new(format!("j{i}"), parent, rest, kind));
    }
    Rig::new(joints).expect("valid random rig")
}

/// A random pose: every value in ±2, projected into the limits.
pub fn random_pose(rng: &mut SmallRng, rig: &Rig) -> Vec<f64> {
    let mut q: Vec<f64> = (0..rig.dof_count())
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    limits::project(rig, &mut q);
    q
}

/// Goals on up to three leaves, from FK of a random pose (pushed 5 units away when not
/// `reachable`), with random weights; pose goals with probability 0.3.
pub fn random_goals(rng: &mut SmallRng, rig: &Rig, reachable: bool) -> Vec<Goal> {
    let q = random_pose(rng, rig);
    let mut world = Vec::new();
    forward_kinematics(rig, &q, &mut world);
    let leaves = rig.leaves();
    let count = rng.random_range(1..=leaves.len().min(3));
    leaves[..count]
        .iter()
        .map(|&e| {
            let mut p = world[e].translation;
            if !reachable {
                p += unit(rng) * 5.0;
            }
            let w = rng.random_range(0.5..2.0);
            if rng.random_bool(0.3) {
                let r = DQuat::from_mat3(&world[e].matrix3).normalize();
                Goal::pose(e, p, r).with_weight(w)
            } else {
                Goal::position(e, p).with_weight(w)
            }
        })
        .collect()
}

/// The built-in humanoid's glTF as BrainStem's exporter writes a character: every node's name
/// removed, and three 0.4 m fingers on the left hand only (so the joints' box is lopsided).
pub fn nameless_lopsided_humanoid() -> serde_json::Value {
    use serde_json::Value;
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/humanoid.gltf");
    let mut v: Value =
        serde_json::from_str(&std::fs::read_to_string(&src).expect("reads")).expect("JSON");
    let nodes = v["nodes"].as_array_mut().expect("nodes");
    let hand = nodes
        .iter()
        .position(|n| n["name"] == "hand_l")
        .expect("hand_l");
    let first = nodes.len();
    for (k, z) in [-0.03, 0.0, 0.03].into_iter().enumerate() {
        nodes.push(serde_json::json!({"translation": [0.4, 0.0, z]}));
        let kids = nodes[hand]
            .as_object_mut()
            .expect("node")
            .entry("children")
            .or_insert_with(|| Value::Array(Vec::new()));
        kids.as_array_mut()
            .expect("children")
            .push((first + k).into());
    }
    for n in nodes.iter_mut() {
        n.as_object_mut().expect("node").remove("name");
    }
    v
}
