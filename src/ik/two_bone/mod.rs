//! Analytic two-bone IK: the lecture's *direct IK* for a two-segment arm, in closed form.
//!
//! Two layers:
//!
//! * [`TwoBone`] — a plain struct of world-space inputs (root, mid and end positions, the mid
//!   joint's hinge axis, the target, an optional pole) with [`TwoBone::validate`] and
//!   [`TwoBone::solve`], which returns **both** elbow solutions (the lecture's "multiple
//!   disconnected solutions") as world rotations to apply at the mid and root joints. Targets out
//!   of reach ("solutions don't always exist") get the closest reachable point: the chain
//!   stretched (or folded) and pointed straight at the target.
//! * [`TwoBoneSolver`] — the [`Solver`](super::Solver) named `two-bone`: finds the two-bone chain of a rig for a
//!   single position goal, maps the analytic answer onto joint values within the joint limits,
//!   and exposes both full poses for the UI's ghosts ([`TwoBoneSolver::solutions`]).
//!
//! The hinge equation is on [`TwoBone`] (`analytic.rs`); chain selection, poles and limits on
//! [`TwoBoneSolver`] (`limb.rs`).

mod analytic;
mod limb;

pub use analytic::{RootJoint, TwoBone, TwoBoneOutput, TwoBoneSolution};
pub use limb::{TwoBoneChain, TwoBoneSolver};

use super::IkError;
use crate::kinematics::so3;

/// The name `--solver` knows [`TwoBoneSolver`] by.
pub(super) const NAME: &str = "two-bone";

/// Relative size below which a length or direction counts as zero.
pub(super) const TINY: f64 = 1e-12;

pub(super) fn unsupported(reason: impl Into<String>) -> IkError {
    IkError::Unsupported {
        solver: NAME,
        reason: reason.into(),
    }
}

/// `a` wrapped into `(−π, π]`.
pub(super) fn wrap(a: f64) -> f64 {
    so3::wrap_angle(a)
}

/// Which bone is degenerate, if any: 1 for the upper (root→mid), 2 for the lower (mid→end).
pub(super) fn zero_bone(l1: f64, l2: f64) -> Option<u8> {
    let scale = l1 + l2;
    if l1 <= TINY * scale || scale == 0.0 {
        Some(1)
    } else if l2 <= TINY * scale {
        Some(2)
    } else {
        None
    }
}
