//! Rotations of world frames that may be scaled or mirrored: what the solvers compare with a
//! goal's orientation and turn joints about.

use glam::{DMat3, DQuat};

use crate::kinematics::Rig;

/// `(scale, sign)` of joint `j`'s frame `world(parent) · T · R` (where its axes are expressed)
/// when it is a similarity, `None` otherwise.
#[must_use]
pub(crate) fn frame_similar(rig: &Rig, j: usize) -> Option<(f64, f64)> {
    match rig.joint(j).parent {
        Some(p) => rig.similar_world(p),
        None => Some((1.0, 1.0)),
    }
}

/// The proper rotation of a world frame: `σ · M / s` for a similarity (σ = ±1 makes mirrored
/// frames proper), the orthonormalised columns otherwise.
#[must_use]
pub(crate) fn frame_rotation(m: DMat3, similar: Option<(f64, f64)>) -> DQuat {
    let r = match similar {
        Some((scale, sign)) => m * (sign / scale),
        None => {
            let x = m.x_axis.normalize_or_zero();
            let y = (m.y_axis - x * x.dot(m.y_axis)).normalize_or_zero();
            let z = x.cross(y);
            DMat3::from_cols(x, y, z)
        }
    };
    DQuat::from_mat3(&r).normalize()
}

/// [`frame_rotation`] as a matrix (for a similarity, `σ · M / s` itself, not normalised through
/// a quaternion).
#[must_use]
pub(crate) fn proper_rotation(m: DMat3, similar: Option<(f64, f64)>) -> DMat3 {
    match similar {
        Some((scale, sign)) => m * (sign / scale),
        None => DMat3::from_quat(frame_rotation(m, None)),
    }
}
