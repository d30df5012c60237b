//! The joints of the built-in rigs, defined in code: what `io::builtin` writes to
//! `assets/*.gltf` and embeds in the binary, and what solver tests build their rigs from.

use std::f64::consts::{FRAC_PI_2, PI};

use glam::{DQuat, DVec3};

use super::{BallLimits, Joint, JointKind, Limits, Rig, Trs};

/// The built-in rig called `name` (what `assets/<name>.gltf` holds), or `None`.
#[must_use]
pub fn generate(name: &str) -> Option<Rig> {
    let joints = match name {
        "planar2" => planar2(),
        "lecture4" => lecture4(),
        "arm7" => arm7(),
        "humanoid" => humanoid(),
        "tentacle" => tentacle(),
        _ => return None,
    };
    Rig::new(joints).ok()
}

fn at(x: f64, y: f64, z: f64) -> Trs {
    Trs {
        translation: DVec3::new(x, y, z),
        ..Trs::IDENTITY
    }
}

fn pin(axis: DVec3, lo: f64, hi: f64) -> JointKind {
    JointKind::Revolute {
        axis,
        limits: Some(Limits { lo, hi }),
    }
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
}

/// The lecture's two-segment arm in the x–y plane: l1 = 1.0, l2 = 0.8, pins about +z.
fn planar2() -> Vec<Joint> {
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
    b.joints
}

/// The lecture's chain q = (θ1, d2a, θ2b, θ3): a pin about the vertical, a prism lifting the
/// arm, a pin about a horizontal axis, a pin at the elbow.
fn lecture4() -> Vec<Joint> {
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
    b.joints
}

/// A 7-DOF arm, y up: base yaw, shoulder pitch, upper-arm roll, elbow, forearm roll, wrist
/// pitch, flange roll.
fn arm7() -> Vec<Joint> {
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
    b.joints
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

/// A y-up humanoid facing +z, 1.75 m tall, the pelvis a fixed root.
fn humanoid() -> Vec<Joint> {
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
    b.joints
}

/// A 120-joint tentacle rising along +y, links tapering from 2 cm to 1 cm, pins alternating
/// about x and z with ±0.5 rad each.
fn tentacle() -> Vec<Joint> {
    let mut b = Builder::new();
    let n = 120;
    let mut parent = b.add("base", None, Trs::IDENTITY, JointKind::Fixed);
    let mut offset = 0.0;
    for i in 0..n {
        let axis = if i % 2 == 0 { DVec3::X } else { DVec3::Z };
        parent = b.add(
            &format!("seg{i:03}"),
            Some(parent),
            at(0.0, offset, 0.0),
            pin(axis, -0.5, 0.5),
        );
        offset = 0.02 - 0.01 * i as f64 / n as f64;
    }
    b.add("tip", Some(parent), at(0.0, offset, 0.0), JointKind::Fixed);
    // a slight rest curl so the tentacle is not born singular
    let curl = DQuat::from_rotation_x(0.01);
    for j in b.joints.iter_mut().skip(1) {
        j.rest.rotation = curl;
    }
    b.joints
}
