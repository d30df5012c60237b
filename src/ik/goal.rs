//! Goals: where effectors should be.

use glam::{DAffine3, DQuat, DVec3};

use super::frame_rotation::frame_rotation;
use super::residual::goal_cost;
use super::IkError;
use crate::kinematics::{so3, EffectorRows, Rig};

/// A goal's error at a pose: what is left to move (target minus effector).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalError {
    /// Target position minus the effector point (world).
    pub position: DVec3,
    /// For a pose goal, the rotation vector from the effector frame's rotation to the target's
    /// (world): `log(target · current⁻¹)`.
    pub orientation: Option<DVec3>,
}

impl GoalError {
    /// The cost of this error for a goal of weight `weight`, orientation errors weighted by `ow`
    /// (rig units per radian): `½ w (|Δp|² + (ow·|Δθ|)²)`, as every method and
    /// [`Residual`](super::Residual) count it.
    #[must_use]
    pub fn cost(&self, weight: f64, ow: f64) -> f64 {
        let a2 = self.orientation.map(|phi| phi.length_squared());
        goal_cost(weight, self.position.length_squared(), a2, ow)
    }
}

/// A goal for one effector: a world position and, for pose goals, a world orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goal {
    /// Joint whose point (and frame) should reach the target.
    pub effector: usize,
    /// The grabbed point in the effector joint's frame (the node frame, after the joint's motion
    /// and scale): zero for the joint's origin, a bone's tip for a childless bone.
    pub point: DVec3,
    /// Target origin, world space.
    pub position: DVec3,
    /// Target orientation of the effector frame, world space; `None` for a position goal.
    pub orientation: Option<DQuat>,
    /// Relative weight of this goal's rows (cost is `Σ weight · |error|²`).
    pub weight: f64,
    /// Priority level, 0 (highest) to [`MAX_PRIORITY`]. Goals of one level are traded off by
    /// weight; a lower level only acts in the null space of the levels above it (task-priority
    /// projection), so it never pulls a higher-priority effector off its goal. Methods without a
    /// null space refuse problems with more than one level.
    pub priority: u8,
    /// Only the joints from this one down to the effector move for this goal (a limb's own
    /// goal); `None`: every joint above the effector.
    pub root: Option<usize>,
}

/// Lowest priority level a goal may have (levels are 0 ..= `MAX_PRIORITY`).
pub const MAX_PRIORITY: u8 = 3;

/// Priority given to pole goals by [`Goal::pole`]: below the default level of effector goals.
pub const POLE_PRIORITY: u8 = 1;

impl Goal {
    /// A position goal with weight 1.
    #[must_use]
    pub fn position(effector: usize, position: DVec3) -> Self {
        Self {
            effector,
            point: DVec3::ZERO,
            position,
            orientation: None,
            weight: 1.0,
            priority: 0,
            root: None,
        }
    }

    /// A pole goal (elbow or knee hint) for the middle joint `joint` of a limb: a position goal
    /// toward `point` at [`POLE_PRIORITY`]. Acting only in the null space of the limb's
    /// effector goal, it turns the limb about its root–effector line until `joint` is as close to
    /// `point` as the effector goal allows — for a two-bone limb that is exactly the pole-vector
    /// rule: the elbow lies in the plane through the root, the effector and the pole. Give it
    /// the limb's root ([`Self::with_root`], [`limb_root`]) so that only the limb turns, not the
    /// body above it.
    #[must_use]
    pub fn pole(joint: usize, point: DVec3) -> Self {
        Self {
            priority: POLE_PRIORITY,
            ..Self::position(joint, point)
        }
    }

    /// A pose (position + orientation) goal with weight 1.
    #[must_use]
    pub fn pose(effector: usize, position: DVec3, orientation: DQuat) -> Self {
        Self {
            effector,
            point: DVec3::ZERO,
            position,
            orientation: Some(orientation),
            weight: 1.0,
            priority: 0,
            root: None,
        }
    }

    /// The same goal on another point of its effector (in the joint's frame).
    #[must_use]
    pub fn with_point(self, point: DVec3) -> Self {
        Self { point, ..self }
    }

    /// The grabbed point in world space, given the world transforms.
    #[must_use]
    pub fn world_point(&self, world: &[DAffine3]) -> DVec3 {
        world[self.effector].transform_point3(self.point)
    }

    /// How far the effector is from this goal at the world transforms `world` (whose rig is
    /// `rig`): the one definition of a goal's error that every method's cost is built from.
    #[must_use]
    pub fn error(&self, rig: &Rig, world: &[DAffine3]) -> GoalError {
        let w = &world[self.effector];
        let position = self.position - w.transform_point3(self.point);
        let orientation = self.orientation.map(|t| {
            let r = frame_rotation(w.matrix3, rig.similar_world(self.effector));
            so3::log(t * r.inverse())
        });
        GoalError {
            position,
            orientation,
        }
    }

    /// The same goal with another weight.
    #[must_use]
    pub fn with_weight(self, weight: f64) -> Self {
        Self { weight, ..self }
    }

    /// The same goal moving only the joints from `root` down to the effector.
    #[must_use]
    pub fn with_root(self, root: Option<usize>) -> Self {
        Self { root, ..self }
    }

    /// The same goal at another priority level (0 = highest).
    #[must_use]
    pub fn with_priority(self, priority: u8) -> Self {
        Self { priority, ..self }
    }

    /// Jacobian rows this goal needs.
    #[must_use]
    pub fn rows(&self) -> EffectorRows {
        EffectorRows {
            joint: self.effector,
            point: self.point,
            orientation: self.orientation.is_some(),
        }
    }

    /// Checks the goal against a rig: the effector exists, values are finite, weight positive.
    pub fn validate(&self, rig: &Rig, index: usize) -> Result<(), IkError> {
        if self.effector >= rig.len() {
            return Err(IkError::NoSuchEffector {
                goal: index,
                effector: self.effector,
            });
        }
        let finite = self.position.is_finite()
            && self.point.is_finite()
            && self
                .orientation
                .is_none_or(|q| q.is_finite() && q.length() > 1e-9)
            && self.weight.is_finite();
        if !finite {
            return Err(IkError::NonFiniteGoal(index));
        }
        if self.weight <= 0.0 {
            return Err(IkError::BadWeight(index));
        }
        if let Some(root) = self.root {
            if root >= rig.len() || !rig.is_ancestor_or_self(root, self.effector) {
                return Err(IkError::BadRoot {
                    goal: index,
                    root,
                    effector: self.effector,
                });
            }
        }
        if self.priority > MAX_PRIORITY {
            return Err(IkError::BadPriority {
                goal: index,
                priority: self.priority,
            });
        }
        Ok(())
    }
}

/// The root of the limb whose middle joint is `mid`: the first joint above `mid` that moves
/// (has DOFs and is not locked) — the shoulder of an elbow, the hip of a knee.
#[must_use]
pub fn limb_root(rig: &Rig, mid: usize, locked: &[bool]) -> Option<usize> {
    let mut up = rig.joints().get(mid)?.parent;
    while let Some(j) = up {
        if crate::ik::body::moves(rig, j) && !locked.get(j).copied().unwrap_or(false) {
            return Some(j);
        }
        up = rig.joint(j).parent;
    }
    None
}

/// When a goal counts as reached.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Largest position error (rig units, usually m).
    pub position: f64,
    /// Largest orientation error (rad).
    pub orientation: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Self {
            position: 1e-5,
            orientation: 1e-4,
        }
    }
}
