//! How far a pose is from its goals: [`Residual`], and [`goal_cost`], the one definition of a
//! goal's cost that every method minimises and every residual sums.

use glam::DAffine3;

use super::goal::{Goal, GoalError, Tolerance};
use super::solver::Problem;
use crate::kinematics::forward_kinematics;

/// The cost of one goal of weight `weight` whose position error has the squared length
/// `distance2` and, for a pose goal, whose orientation error has the squared angle `angle2`
/// (rad²): `½ w (|Δp|² + (ow·|Δθ|)²)`, orientation errors weighted by `ow` (rig units per
/// radian). Methods that carry the errors in their own form (CCD's tracked effectors, the
/// two-bone solver's one goal) call this as [`Residual`] does.
#[must_use]
pub(crate) fn goal_cost(weight: f64, distance2: f64, angle2: Option<f64>, ow: f64) -> f64 {
    let mut cost = 0.5 * weight * distance2;
    if let Some(a2) = angle2 {
        cost += 0.5 * weight * ow * ow * a2;
    }
    cost
}

/// How far a pose is from its goals.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Residual {
    /// Largest position error over the goals.
    pub position: f64,
    /// Largest orientation error (rad) over the pose goals.
    pub orientation: f64,
    /// Weighted least-squares cost `½ Σ w (|Δp|² + (ow·|Δθ|)²)` the solver minimises.
    pub cost: f64,
    /// The cost of each priority level's goals (index = [`Goal::priority`]).
    pub levels: [f64; LEVELS],
    /// Whether some goal has a priority below 0: poses then compare level by level.
    pub layered: bool,
}

/// The cost below which a priority level counts as met: that of a position error of half the
/// tolerance.
#[must_use]
pub(crate) fn level_floor(tol: &Tolerance) -> f64 {
    0.5 * (0.5 * tol.position).powi(2)
}

/// Number of priority levels.
pub const LEVELS: usize = super::goal::MAX_PRIORITY as usize + 1;

impl Residual {
    /// Whether every goal is within tolerance.
    #[must_use]
    pub fn within(&self, tol: &Tolerance) -> bool {
        self.position <= tol.position && self.orientation <= tol.orientation
    }

    /// Whether the goals of priority below `below` are lexicographically better on their raw
    /// costs (no floor): a repair step for levels that count as met, but only just.
    #[must_use]
    pub(crate) fn raw_better_than(&self, other: &Residual, below: u8) -> bool {
        if !self.cost.is_finite() {
            return false;
        }
        let n = usize::from(below).min(LEVELS);
        for (a, b) in self.levels[..n].iter().zip(&other.levels[..n]) {
            if a < b {
                return true;
            }
            if a > b {
                return false;
            }
        }
        false
    }

    /// Adds one goal's error `err` (weighted as the goal says, orientation errors by `ow`), and
    /// returns the goal's cost.
    pub(crate) fn add_goal(&mut self, g: &Goal, err: &GoalError, ow: f64) -> f64 {
        let d2 = err.position.length_squared();
        self.position = self.position.max(d2.sqrt());
        let a2 = err.orientation.map(|phi| phi.length_squared());
        if let Some(a2) = a2 {
            self.orientation = self.orientation.max(a2.sqrt());
        }
        let cost = goal_cost(g.weight, d2, a2, ow);
        self.add_cost(g.priority, cost);
        cost
    }

    /// The residual with an unmeasurable cost made infinite (a pose that is no better than any).
    #[must_use]
    pub(crate) fn finished(mut self) -> Self {
        if !self.cost.is_finite() {
            self.cost = f64::INFINITY;
        }
        self
    }

    /// Adds one goal's cost.
    pub(crate) fn add_cost(&mut self, priority: u8, cost: f64) {
        self.cost += cost;
        self.levels[usize::from(priority).min(LEVELS - 1)] += cost;
        if priority > 0 {
            self.layered = true;
        }
    }

    /// Whether this residual is better than `other`: a lower cost or, for layered problems,
    /// lexicographically better level by level — a level whose cost is below the tolerance
    /// floor (that of a position error of half the tolerance) counts as met, and equal within a
    /// relative 1e-9, so a lower level may improve while the ones above stay met.
    #[must_use]
    pub fn better_than(&self, other: &Residual, tol: &Tolerance) -> bool {
        if !(self.layered || other.layered) {
            return self.cost < other.cost;
        }
        if !self.cost.is_finite() {
            return false;
        }
        let floor = level_floor(tol);
        for (a, b) in self.levels.iter().zip(&other.levels) {
            let (a, b) = (a.max(floor), b.max(floor));
            if a < b * (1.0 - 1e-9) {
                return true;
            }
            if a > b * (1.0 + 1e-9) {
                return false;
            }
        }
        false
    }
}

/// Residual of pose `q` against the goals of `problem` (unweighted maxima and the weighted cost
/// with orientation weight `orientation_weight`).
#[must_use]
pub fn evaluate(problem: &Problem, q: &[f64], orientation_weight: f64) -> Residual {
    let mut world: Vec<DAffine3> = Vec::new();
    forward_kinematics(problem.rig, q, &mut world);
    residual_at(problem, &world, orientation_weight)
}

/// Residual of the pose whose world transforms are `world` (see [`evaluate`]).
#[must_use]
pub(crate) fn residual_at(problem: &Problem, world: &[DAffine3], ow: f64) -> Residual {
    let mut res = Residual::default();
    for g in problem.goals {
        res.add_goal(g, &g.error(problem.rig, world), ow);
    }
    res.finished()
}
