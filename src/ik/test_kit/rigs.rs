//! Rigs for the solver tests, built in code: small chains and trees, and the built-in rigs
//! (`planar2`, `lecture4`, `arm7`, `humanoid`, from `kinematics::builtin`), so that the solver
//! tests stand without `io`.

use glam::DVec3;

use crate::kinematics::{BallLimits, Joint, JointKind, Limits, Rig, Trs};

pub fn at(x: f64, y: f64, z: f64) -> Trs {
    Trs {
        translation: DVec3::new(x, y, z),
        ..Trs::IDENTITY
    }
}

/// A planar chain of `n` pins about z with links of `link` along x, and a fixed tip.
pub fn planar(n: usize, link: f64, limits: Option<Limits>) -> Rig {
    let mut joints = vec![];
    for i in 0..n {
        joints.push(Joint::new(
            format!("j{i}"),
            i.checked_sub(1),
            if i == 0 {
                Trs::IDENTITY
            } else {
                at(link, 0.0, 0.0)
            },
            JointKind::Revolute {
                axis: DVec3::Z,
                limits,
            },
        ));
    }
    joints.push(Joint::new(
        "tip",
        Some(n - 1),
        at(link, 0.0, 0.0),
        JointKind::Fixed,
    ));
    Rig::new(joints).expect("valid chain")
}

/// A branching tree: a fixed root with three limbs (pin–ball–pin, ball–pin–prism,
/// pin–pin–ball) and a short fixed "hand" on each, plus a spur off the first limb.
pub fn tree() -> Rig {
    let pin = |axis: DVec3| JointKind::Revolute {
        axis,
        limits: Some(Limits { lo: -2.5, hi: 2.5 }),
    };
    let ball = || JointKind::Ball {
        limits: BallLimits {
            swing: Some(1.5),
            twist: Some(Limits { lo: -1.0, hi: 1.0 }),
            twist_axis: DVec3::X,
        },
    };
    let joints = vec![
        Joint::new("root", None, Trs::IDENTITY, JointKind::Fixed),
        // limb a: 1..=4
        Joint::new("a1", Some(0), at(0.1, 0.0, 0.0), pin(DVec3::Z)),
        Joint::new("a2", Some(1), at(0.3, 0.0, 0.0), ball()),
        Joint::new("a3", Some(2), at(0.3, 0.0, 0.0), pin(DVec3::Y)),
        Joint::new("a_hand", Some(3), at(0.2, 0.0, 0.0), JointKind::Fixed),
        // limb b: 5..=8
        Joint::new("b1", Some(0), at(-0.1, 0.0, 0.0), ball()),
        Joint::new("b2", Some(5), at(-0.3, 0.0, 0.0), pin(DVec3::Z)),
        Joint::new(
            "b3",
            Some(6),
            at(-0.3, 0.0, 0.0),
            JointKind::Prismatic {
                axis: -DVec3::X,
                limits: Some(Limits { lo: 0.0, hi: 0.2 }),
            },
        ),
        Joint::new("b_hand", Some(7), at(-0.1, 0.0, 0.0), JointKind::Fixed),
        // limb c: 9..=12
        Joint::new("c1", Some(0), at(0.0, 0.1, 0.0), pin(DVec3::X)),
        Joint::new("c2", Some(9), at(0.0, 0.3, 0.0), pin(DVec3::Z)),
        Joint::new("c3", Some(10), at(0.0, 0.3, 0.0), ball()),
        Joint::new("c_hand", Some(11), at(0.0, 0.2, 0.0), JointKind::Fixed),
        // a spur off a2: 13..=14
        Joint::new("d1", Some(2), at(0.0, 0.2, 0.0), pin(DVec3::X)),
        Joint::new("d_tip", Some(13), at(0.0, 0.2, 0.0), JointKind::Fixed),
    ];
    Rig::new(joints).expect("valid tree")
}

/// The built-in rig called `name`, from [`crate::kinematics::builtin`].
fn builtin(name: &str) -> Rig {
    crate::kinematics::builtin::generate(name).expect("a built-in rig")
}

/// The lecture's two-segment arm in the x–y plane: l1 = 1.0, l2 = 0.8, pins about +z.
pub fn planar2() -> Rig {
    builtin("planar2")
}

/// The lecture's pin–prism–pin–pin chain.
pub fn lecture4() -> Rig {
    builtin("lecture4")
}

/// A 7-DOF arm with alternating pin axes and limits.
pub fn arm7() -> Rig {
    builtin("arm7")
}

/// A y-up humanoid facing +z, 1.75 m tall, the pelvis a fixed root.
pub fn humanoid() -> Rig {
    builtin("humanoid")
}
