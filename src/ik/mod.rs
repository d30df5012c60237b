//! Inverse kinematics: goals, solvers, joint limits, the per-frame step and solve-to-convergence.
//!
//! * [`step`] — a fixed iteration budget, for the per-frame chase: returns a pose at least as good
//!   as the one it was given (after projecting it onto the limits), never NaN. [`step_with`]
//!   takes a [`Search`]: whether the step continues the last one ([`Start`]), and an observer
//!   that sees every iteration's residual.
//! * [`solve`] — iterate to convergence, optionally with random restarts inside a time budget.
//!
//! # The clamping loop
//!
//! The Jacobian methods keep joint limits as an active set: a limited joint that sits at a bound
//! and that the descent pushes outwards is frozen before the direction is computed. The
//! clamping loop (Baerlocher & Boulic 2004; `clamping_loop` in the settings of `dls`, `jt`,
//! `pinv` and `sdls`) goes one step further: a joint at a limit that the computed step would
//! push further out is frozen and the step computed again without it, so that the other joints
//! make up for it instead of the projection onto the limits bending the step. Each round
//! freezes a joint that was not frozen, so the loop ends within as many rounds as there are
//! joints.

pub mod body;
mod ccd;
mod chain;
mod dls;
mod fabrik;
mod frame_rotation;
mod goal;
mod jt;
pub mod limits;
mod linearized;
mod lm;
mod method;
mod pinv;
mod residual;
mod sdls;
mod search;
mod solver;
pub(crate) mod svd;
mod sweep;
#[cfg(test)]
mod test_kit;
mod trial_fk;
mod two_bone;

/// Rig units per radian that weigh an orientation error like a position error of the same
/// multiple of its default tolerance (position 1e-5 per orientation 1e-4 rad): the default
/// orientation weight of the methods whose direction depends on the scaling of the rows
/// (`jt`, `sdls`, `dls`; `lm` and `pinv` are nearly invariant to it and keep 1).
pub const TOLERANCE_RATIO: f64 = 0.1;

pub use body::{DefaultGoal, Hints, Role};
pub use ccd::Ccd;
pub use dls::{DampedLeastSquares, Damping, DlsSettings};
pub use fabrik::Fabrik;
pub use goal::{limb_root, Goal, GoalError, Tolerance, MAX_PRIORITY, POLE_PRIORITY};
pub use jt::{JacobianTranspose, JtSettings, JtStepRule};
pub use lm::{LevenbergMarquardt, LmSettings};
pub use method::Method;
pub use pinv::{PinvSettings, PseudoInverse};
pub use residual::{evaluate, Residual, LEVELS};
pub use sdls::{SdlsSettings, SelectivelyDampedLeastSquares};
pub use search::{Search, SearchMode, Start};
pub use solver::{
    perturb_pose, sample_pose, solve, step, step_with, Problem, Restarts, SolveOptions,
    SolveReport, Solver, SolverParams, StepReport,
};
pub use two_bone::{
    RootJoint, TwoBone, TwoBoneChain, TwoBoneOutput, TwoBoneSolution, TwoBoneSolver,
};

/// Errors from the IK layer (bad input, never numerical trouble: that is reported, not raised).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum IkError {
    #[error("goal {0} has a non-finite position, orientation or weight")]
    NonFiniteGoal(usize),
    #[error("goal {0} has a weight that is not positive")]
    BadWeight(usize),
    #[error("goal {goal} has priority {priority}; levels are 0 (highest) to {max}", max = MAX_PRIORITY)]
    BadPriority { goal: usize, priority: u8 },
    #[error(
        "goal {goal}: joint {root} is not above its effector {effector}, so it cannot be its root"
    )]
    BadRoot {
        goal: usize,
        root: usize,
        effector: usize,
    },
    #[error("goal {goal} names effector {effector}, which the rig does not have")]
    NoSuchEffector { goal: usize, effector: usize },
    #[error(transparent)]
    Pose(#[from] crate::kinematics::KinematicsError),
    #[error("unknown solver '{0}' (known: {known})", known = method_names())]
    UnknownSolver(String),
    #[error("solver '{solver}' cannot do this: {reason}")]
    Unsupported {
        solver: &'static str,
        reason: String,
    },
}

/// Every method's name, comma-separated (for messages).
fn method_names() -> String {
    Method::ALL.map(Method::name).join(", ")
}
