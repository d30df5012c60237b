//! Plain f64 kinematics: the rig, forward kinematics and Jacobians, as the lecture builds them.
//!
//! Nothing here knows about glTF, wgpu or egui. Transforms are named by what they map:
//! `world_from_joint[i]` maps joint `i`'s node frame to world.

mod body;
pub mod builtin;
pub(crate) mod fk;
mod jacobian;
mod rig;
pub mod so3;

use crate::io::numbers::{short, short_all};
pub use body::{centre_of_mass, Body, Collider, Inertial, Shape, TriangleMesh};
pub use fk::{
    forward_kinematics, forward_kinematics_frames, joint_motion, joint_values, local_transform,
    local_transform_at, FkCache,
};
pub use jacobian::{jacobian, EffectorRows, JacobianPlan, JacobianSpace};
pub use rig::{BallLimits, Joint, JointKind, Limits, Mimic, Motion, Rig, Trs};

/// Errors building or using a rig.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum KinematicsError {
    #[error(
        "joint '{joint}' (index {index}) lists parent {parent}, which does not come before it"
    )]
    ParentOrder {
        joint: String,
        index: usize,
        parent: usize,
    },
    #[error("two joints are named '{0}'")]
    DuplicateName(String),
    #[error("joint '{joint}' has a non-finite {what}")]
    NonFinite { joint: String, what: &'static str },
    #[error("joint '{0}' has a zero scale")]
    ZeroScale(String),
    #[error("joint '{joint}' has an unusable axis [{}]", short_all(.axis, ", "))]
    BadAxis { joint: String, axis: [f64; 3] },
    #[error("bad limits [{}, {}]", short(*.lo), short(*.hi))]
    BadLimits { lo: f64, hi: f64 },
    #[error("no joint '{0}'")]
    NoSuchJoint(String),
    #[error("pose has {got} entries, the rig has {expected} DOFs")]
    PoseLength { expected: usize, got: usize },
    #[error("joint '{joint}' cannot mimic: {reason}")]
    BadMimic { joint: String, reason: String },
    #[error("joint '{joint}' has a bad body: {what}")]
    BadBody { joint: String, what: String },
    #[error("pose entry {0} is not finite")]
    NonFinitePose(usize),
}

#[cfg(test)]
mod tests {
    use super::KinematicsError;

    #[test]
    fn numbers_in_errors_are_short() {
        let e = KinematicsError::BadLimits {
            lo: 0.1 + 0.2,
            hi: 1e-320,
        };
        assert_eq!(e.to_string(), "bad limits [0.3, 1e-320]");
        let e = KinematicsError::BadAxis {
            joint: "j".into(),
            axis: [1e-320, 0.0, f64::NAN],
        };
        assert_eq!(
            e.to_string(),
            "joint 'j' has an unusable axis [1e-320, 0, NaN]"
        );
    }
}
