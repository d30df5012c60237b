//! Rigs for the solver tests, built in code: small chains and trees, and the joints of the
//! built-in rigs (`planar2`, `lecture4`, `arm7`, `humanoid`: the same joints `io::builtin`
//! generates), so that the solver tests stand without `io`.

use std::f64::consts::{FRAC_PI_2, PI};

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

struct Builder {
    joints: Vec<Joint>,
}

impl Builder {
    fn new() -> Self {
        Self { joints: Vec::new() }
    }

    fn add(&mut self, name: &str, parent: Option<usize>, rest: Trs, kind: JointKind) -> usize {
        self.joints.push(Joint::new(name, parent, rest, kind));
        self.joints.len() - 1
    }

    fn rig(self) -> Rig {
        Rig::new(self.joints).expect("a valid built-in rig")
    }
}

fn pin(axis: DVec3, lo: f64, hi: f64) -> JointKind {
    JointKind::Revolute {
        axis,
        limits: Some(Limits { lo, hi }),
    }
}

fn ball(swing: f64, twist: f64, axis: DVec3) -> JointKind {
    JointKind::Ball {
        limits: BallLimits {
            swing: Some(swing),
            twist: Some(Limits {
                lo: -twist,
                hi: twist,
            }),
            twist_axis: axis,
        },
    }
}

/// The lecture's two-segment arm in the x–y plane: l1 = 1.0, l2 = 0.8, pins about +z.
pub fn planar2() -> Rig {
    let mut b = Builder::new();
    let base = b.add("base", None, at(0.0, 0.0, 0.0), JointKind::Fixed);
    let j1 = b.add(
        "theta1",
        Some(base),
        at(0.0, 0.1, 0.0),
        pin(DVec3::Z, -PI, PI),
    );
    let j2 = b.add(
        "theta2",
        Some(j1),
        at(1.0, 0.0, 0.0),
        pin(DVec3::Z, -2.8, 2.8),
    );
    b.add("tip", Some(j2), at(0.8, 0.0, 0.0), JointKind::Fixed);
    b.rig()
}

/// The lecture's chain q = (θ1, d2a, θ2b, θ3): a pin about the vertical, a prism lifting the
/// arm, a pin about a horizontal axis, a pin at the elbow.
pub fn lecture4() -> Rig {
    let mut b = Builder::new();
    let base = b.add("base", None, at(0.0, 0.0, 0.0), JointKind::Fixed);
    let t1 = b.add(
        "theta1",
        Some(base),
        at(0.0, 0.3, 0.0),
        pin(DVec3::Y, -PI, PI),
    );
    let d2 = b.add(
        "d2a",
        Some(t1),
        at(0.0, 0.1, 0.0),
        JointKind::Prismatic {
            axis: DVec3::Y,
            limits: Some(Limits { lo: 0.0, hi: 0.4 }),
        },
    );
    let t2 = b.add(
        "theta2b",
        Some(d2),
        at(0.08, 0.0, 0.0),
        pin(DVec3::Z, -FRAC_PI_2, FRAC_PI_2),
    );
    let t3 = b.add(
        "theta3",
        Some(t2),
        at(0.5, 0.0, 0.0),
        pin(DVec3::Z, -2.5, 2.5),
    );
    b.add("tip", Some(t3), at(0.45, 0.0, 0.0), JointKind::Fixed);
    b.rig()
}

/// A 7-DOF arm, y up: base yaw, shoulder pitch, upper-arm roll, elbow, forearm roll, wrist
/// pitch, flange roll.
pub fn arm7() -> Rig {
    let mut b = Builder::new();
    let base = b.add("base", None, at(0.0, 0.0, 0.0), JointKind::Fixed);
    let j1 = b.add(
        "j1_yaw",
        Some(base),
        at(0.0, 0.15, 0.0),
        pin(DVec3::Y, -2.9, 2.9),
    );
    let j2 = b.add(
        "j2_shoulder",
        Some(j1),
        at(0.0, 0.2, 0.0),
        pin(DVec3::Z, -1.8, 1.8),
    );
    let j3 = b.add(
        "j3_roll",
        Some(j2),
        at(0.0, 0.2, 0.0),
        pin(DVec3::Y, -2.9, 2.9),
    );
    let j4 = b.add(
        "j4_elbow",
        Some(j3),
        at(0.0, 0.2, 0.0),
        pin(DVec3::Z, -2.6, 0.1),
    );
    let j5 = b.add(
        "j5_roll",
        Some(j4),
        at(0.0, 0.2, 0.0),
        pin(DVec3::Y, -2.9, 2.9),
    );
    let j6 = b.add(
        "j6_wrist",
        Some(j5),
        at(0.0, 0.2, 0.0),
        pin(DVec3::Z, -2.0, 2.0),
    );
    let j7 = b.add(
        "j7_flange",
        Some(j6),
        at(0.0, 0.08, 0.0),
        pin(DVec3::Y, -2.9, 2.9),
    );
    b.add("flange", Some(j7), at(0.0, 0.06, 0.0), JointKind::Fixed);
    b.rig()
}

/// A y-up humanoid facing +z, 1.75 m tall, the pelvis a fixed root.
pub fn humanoid() -> Rig {
    let mut b = Builder::new();
    let pelvis = b.add("pelvis", None, at(0.0, 1.0, 0.0), JointKind::Fixed);
    let s1 = b.add(
        "spine1",
        Some(pelvis),
        at(0.0, 0.1, 0.0),
        ball(0.5, 0.4, DVec3::Y),
    );
    let s2 = b.add(
        "spine2",
        Some(s1),
        at(0.0, 0.12, 0.0),
        ball(0.4, 0.4, DVec3::Y),
    );
    let s3 = b.add(
        "spine3",
        Some(s2),
        at(0.0, 0.12, 0.0),
        ball(0.4, 0.4, DVec3::Y),
    );
    let neck = b.add(
        "neck",
        Some(s3),
        at(0.0, 0.16, 0.0),
        ball(0.7, 1.0, DVec3::Y),
    );
    b.add("head", Some(neck), at(0.0, 0.14, 0.0), JointKind::Fixed);
    for (side, sx) in [("l", 1.0), ("r", -1.0)] {
        let out = DVec3::X * sx;
        let clav = b.add(
            &format!("clavicle_{side}"),
            Some(s3),
            at(0.04 * sx, 0.12, 0.0),
            ball(0.35, 0.3, out),
        );
        let sh = b.add(
            &format!("shoulder_{side}"),
            Some(clav),
            at(0.14 * sx, 0.0, 0.0),
            ball(2.0, 1.5, out),
        );
        // elbow bends the forearm forward (+z) when positive
        let el = b.add(
            &format!("elbow_{side}"),
            Some(sh),
            at(0.28 * sx, 0.0, 0.0),
            pin(DVec3::Y * -sx, 0.0, 2.5),
        );
        let wr = b.add(
            &format!("wrist_{side}"),
            Some(el),
            at(0.25 * sx, 0.0, 0.0),
            ball(1.2, 1.4, out),
        );
        b.add(
            &format!("hand_{side}"),
            Some(wr),
            at(0.09 * sx, 0.0, 0.0),
            JointKind::Fixed,
        );
    }
    for (side, sx) in [("l", 1.0), ("r", -1.0)] {
        let hip = b.add(
            &format!("hip_{side}"),
            Some(pelvis),
            at(0.09 * sx, -0.06, 0.0),
            ball(1.7, 0.8, -DVec3::Y),
        );
        let knee = b.add(
            &format!("knee_{side}"),
            Some(hip),
            at(0.0, -0.42, 0.0),
            pin(DVec3::X, 0.0, 2.5),
        );
        let ankle = b.add(
            &format!("ankle_{side}"),
            Some(knee),
            at(0.0, -0.42, 0.0),
            ball(0.8, 0.5, -DVec3::Y),
        );
        b.add(
            &format!("foot_{side}"),
            Some(ankle),
            at(0.0, -0.06, 0.14),
            JointKind::Fixed,
        );
    }
    b.rig()
}
