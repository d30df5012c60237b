//! Goals: where effectors should be.

use glam::{DQuat, DVec3};

use super::IkError;
use crate::kinematics::{EffectorRows, Rig};

/// A goal for one effector: a world position and, for pose goals, a world orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goal {
    /// Joint whose origin (and frame) should reach the target.
    pub effector: usize,
    /// Target origin, world space.
    pub position: DVec3,
    /// Target orientation of the effector frame, world space; `None` for a position goal.
    pub orientation: Option<DQuat>,
    /// Relative weight of this goal's rows (cost is `Σ weight · |error|²`).
    pub weight: f64,
}

impl Goal {
    /// A position goal with weight 1.
    #[must_use]
    pub fn position(effector: usize, position: DVec3) -> Self {
        Self {
            effector,
            position,
            orientation: None,
            weight: 1.0,
        }
    }

    /// A pose (position + orientation) goal with weight 1.
    #[must_use]
    pub fn pose(effector: usize, position: DVec3, orientation: DQuat) -> Self {
        Self {
            effector,
            position,
            orientation: Some(orientation),
            weight: 1.0,
        }
    }

    /// The same goal with another weight.
    #[must_use]
    pub fn with_weight(self, weight: f64) -> Self {
        Self { weight, ..self }
    }

    /// Jacobian rows this goal needs.
    #[must_use]
    pub fn rows(&self) -> EffectorRows {
        EffectorRows {
            joint: self.effector,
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
        Ok(())
    }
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
