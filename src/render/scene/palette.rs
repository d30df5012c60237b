//! The viewer's colours (sRGB). Joint kinds: pin amber, ball cyan, prism violet, fixed grey,
//! free green; goal axes follow the usual x red, y green, z blue.

use super::Srgba;
use crate::kinematics::JointKind;

/// Bones.
pub const BONE: Srgba = [0xc9, 0xc3, 0xb5, 0xff];
/// Bones leaving the selected joint.
pub const BONE_SELECTED: Srgba = [0xe4, 0xe2, 0xdb, 0xff];
/// The ring of a pose goal's handle that faces the viewer.
pub const VIEW_RING: Srgba = [0xe8, 0xe8, 0xe8, 0xff];
/// Bones of the chain a dragged goal moves.
pub const BONE_CHAIN: Srgba = [0xff, 0xc8, 0x6e, 0xff];
/// Revolute (pin) joints and their limit arcs.
pub const PIN: Srgba = [0xff, 0xa0, 0x28, 0xff];
/// Ball joints and their swing cones.
pub const BALL: Srgba = [0x30, 0xc4, 0xe8, 0xff];
/// Prismatic (prism) joints and their ranges.
pub const PRISM: Srgba = [0xb4, 0x6a, 0xff, 0xff];
/// Fixed joints.
pub const FIXED: Srgba = [0x8e, 0x95, 0xa0, 0xff];
/// Free (6-DOF) joints.
pub const FREE: Srgba = [0x58, 0xd0, 0x64, 0xff];
/// The selected joint's marker.
pub const SELECTED: Srgba = [0xff, 0xff, 0xff, 0xff];
/// A reachable goal handle and its link to the effector.
pub const GOAL: Srgba = [0xff, 0xd6, 0x3a, 0xff];
/// An unreachable goal.
pub const GOAL_UNREACHABLE: Srgba = [0xff, 0x3c, 0x3c, 0xff];
/// A pole goal (elbow / knee hint) and its link to its joint.
pub const POLE: Srgba = [0xe0, 0x6c, 0xf0, 0xff];
/// A pinned goal.
pub const PINNED: Srgba = [0xd8, 0xdc, 0xe4, 0xff];
/// World x axis (goal arrows, axis triads).
pub const AXIS_X: Srgba = [0xf0, 0x4c, 0x4c, 0xff];
/// World y axis.
pub const AXIS_Y: Srgba = [0x7c, 0xd0, 0x3c, 0xff];
/// World z axis.
pub const AXIS_Z: Srgba = [0x44, 0x8c, 0xff, 0xff];
/// A goal arrow under the pointer or being dragged.
pub const AXIS_ACTIVE: Srgba = [0xff, 0xf2, 0x96, 0xff];
/// Minor grid lines.
pub const GRID_MINOR: Srgba = [0x7a, 0x80, 0x8a, 0x40];
/// Major grid lines.
pub const GRID_MAJOR: Srgba = [0x8c, 0x92, 0x9c, 0x80];
/// Top of the background gradient.
pub const BACKGROUND_TOP: Srgba = [0x3a, 0x3e, 0x46, 0xff];
/// Bottom of the background gradient.
pub const BACKGROUND_BOTTOM: Srgba = [0x1c, 0x1e, 0x22, 0xff];

/// The marker colour of a joint kind.
#[must_use]
pub fn joint(kind: &JointKind) -> Srgba {
    match kind {
        JointKind::Fixed => FIXED,
        JointKind::Revolute { .. } => PIN,
        JointKind::Prismatic { .. } => PRISM,
        JointKind::Ball { .. } => BALL,
        JointKind::Free => FREE,
        JointKind::Mimic { motion, .. } => match motion {
            crate::kinematics::Motion::Revolute => PIN,
            crate::kinematics::Motion::Prismatic => PRISM,
        },
    }
}

/// `c` moved towards white by `t` (0..1), alpha kept.
#[must_use]
pub fn lighten(c: Srgba, t: f32) -> Srgba {
    let t = t.clamp(0.0, 1.0);
    let m = |v: u8| (f32::from(v) + (255.0 - f32::from(v)) * t).round() as u8;
    [m(c[0]), m(c[1]), m(c[2]), c[3]]
}

/// `c` with alpha `a`.
#[must_use]
pub fn with_alpha(c: Srgba, a: u8) -> Srgba {
    [c[0], c[1], c[2], a]
}
