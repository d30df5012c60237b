//! Damped least squares / Levenberg–Marquardt with adaptive damping, step clamping and joint
//! limits — the default solver.
//!
//! Each iteration linearises the weighted residual `e(q)` (position rows `√w (p* − p)`,
//! orientation rows `√w · ow · log(R* Rᵀ)`) as `e − J̃ Δq`, where `J̃` is the tangent-space
//! Jacobian with the orientation rows mapped through `J_r⁻¹(φ)` (the exact derivative of the
//! log error, so large rotation errors converge like small ones), and solves the damped normal
//! equations
//!
//! ```text
//!   Δq = J̃ᵀ (J̃ J̃ᵀ + λ I)⁻¹ e      (more columns than rows)
//!   Δq = (J̃ᵀ J̃ + λ I)⁻¹ J̃ᵀ e      (otherwise; the same step)
//! ```
//!
//! by Cholesky. The step is clamped to `max_step` per entry, applied (ball joints through the
//! tangent space: `exp(v) ← exp(δ) exp(v)`), projected onto the joint limits, and kept only if
//! it lowers the cost. λ follows Nielsen's gain-ratio rule, so it shrinks to Gauss–Newton near
//! a solution and grows where the linear model lies (singular or unreachable poses) — which is
//! what makes an unreachable goal settle instead of oscillating. Joints pinned at a limit whose
//! gradient points outwards are frozen for the iteration (an active set), so the remaining
//! joints still make full progress.

use super::linearized::{
    run_direction_method, DirectionSearch, JacobianWorkspace, LinearizeOptions, NonMonotone,
    PriorityOptions, LAYERED_BACKTRACKS, PRIORITY_CUTOFF,
};
use super::residual::{level_floor, Residual};
use super::search::{Progress, Search, SearchMode};
use super::solver::{Problem, Solver, StepReport};
use super::IkError;

/// The task-priority path (goals on several levels, or a rest bias): each level's
/// pseudo-inverse is damped by up to this λ ...
const PRIORITY_DAMPING: f64 = 0.1;

/// ... while the level's smallest singular value is below this.
const PRIORITY_THRESHOLD: f64 = 0.1;

/// The task-priority path's largest change of any pose entry in one iteration, when
/// [`LmSettings::max_step`] is larger: its step is not damped adaptively, so it is kept short.
const PRIORITY_MAX_STEP: f64 = 0.5;

/// λ's growth after a damped system that could not be solved (a non-finite Jacobian).
const UNSOLVABLE_GROWTH: f64 = 10.0;

/// The line search after a refused step tries the minimiser of the cost parabola, kept within
/// this fraction of the step ...
const LINE_SEARCH_MIN: f64 = 0.1;

/// ... and this one.
const LINE_SEARCH_MAX: f64 = 0.5;

/// Nielsen's (1999) gain-ratio rule: after an accepted step of gain ratio ρ, λ is multiplied by
/// `1 − (2ρ − 1)³` kept within these factors; after a refused one by ν, which starts at
/// [`NIELSEN_NU`] and doubles with every refusal in a row.
const NIELSEN_MIN_FACTOR: f64 = 1.0 / 3.0;
const NIELSEN_MAX_FACTOR: f64 = 2.0;
const NIELSEN_NU: f64 = 2.0;

/// Tuning of [`LevenbergMarquardt`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct LmSettings {
    /// Weight of orientation errors against position errors (rig units per radian).
    pub orientation_weight: f64,
    /// Largest change of any pose entry in one iteration (rad, or rig units for prisms).
    pub max_step: f64,
    /// Initial damping relative to the largest diagonal entry of the Gram matrix.
    pub initial_damping: f64,
    /// Smallest damping λ.
    pub min_damping: f64,
    /// Largest damping λ: reaching it means no step helps (a stall).
    pub max_damping: f64,
    /// Marquardt's scaling: damp `λ · diag(JᵀJ)` instead of `λ · I`.
    pub scale_columns: bool,
    /// After a rejected step, try once the minimiser of the cost parabola along it.
    pub line_search: bool,
    /// Weighted least norm in solves (not in the per-frame chase, which stays minimum-norm so
    /// the rig moves no more than it must): slow joints down as they approach a limit.
    pub limit_weighting: bool,
    /// Gain of a pull towards the rest pose in the null space of the goals (0 = none), so a
    /// redundant chain keeps a natural pose. With it, or with goals on several priority levels,
    /// each iteration takes the task-priority step (damped, level by level) instead of the
    /// Levenberg–Marquardt one.
    pub rest_bias: f64,
}

impl Default for LmSettings {
    fn default() -> Self {
        Self {
            orientation_weight: 1.0,
            max_step: 3.0,
            initial_damping: 1e-3,
            min_damping: 1e-12,
            max_damping: 1e10,
            scale_columns: false,
            line_search: true,
            limit_weighting: true,
            rest_bias: 0.0,
        }
    }
}

/// The default solver: damped least squares with Levenberg–Marquardt damping control.
#[derive(Debug, Default)]
pub struct LevenbergMarquardt {
    pub settings: LmSettings,
    ws: Option<JacobianWorkspace>,
    /// Damping carried between calls (0 = start afresh).
    lambda: f64,
}

impl LevenbergMarquardt {
    /// A solver with the given settings.
    #[must_use]
    pub fn new(settings: LmSettings) -> Self {
        Self {
            settings,
            ws: None,
            lambda: 0.0,
        }
    }

    /// Current damping λ (0 before the first iteration).
    #[must_use]
    pub fn damping(&self) -> f64 {
        self.lambda
    }
}

impl Solver for LevenbergMarquardt {
    fn method(&self) -> super::Method {
        super::Method::Lm
    }

    fn reset(&mut self) {
        self.lambda = 0.0;
    }

    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        mut search: Search<'_>,
    ) -> Result<StepReport, IkError> {
        let st = self.settings;
        if problem.layered() || st.rest_bias > 0.0 {
            return self.search_prioritized(problem, q, search);
        }
        let mode = search.mode;
        problem.validate(q)?;
        if JacobianWorkspace::ensure(&mut self.ws, problem) {
            self.lambda = 0.0;
        }
        let Some(ws) = self.ws.as_mut() else {
            unreachable!("workspace was just created")
        };
        let (mut report, work) = ws.begin(problem, q, st.orientation_weight);
        if !work {
            return Ok(report);
        }
        let mut lm = Marquardt {
            st,
            opts: LinearizeOptions {
                orientation_weight: st.orientation_weight,
                limit_weighting: st.limit_weighting && mode != SearchMode::Budget,
                scale_columns: st.scale_columns,
                gram: true,
            },
            mode,
            lambda: self.lambda,
            nu: NIELSEN_NU,
            need_jacobian: true,
            res: report.residual,
            progress: Progress::new(report.residual.cost),
        };
        while report.iterations < search.max_iterations {
            report.iterations += 1;
            let go_on = lm.iterate(ws, problem, q, &mut report);
            search.observe(&lm.res);
            if !go_on {
                break;
            }
        }
        self.lambda = lm.lambda;
        ws.finish(q);
        report.residual = lm.res;
        Ok(report)
    }
}

impl LevenbergMarquardt {
    /// With goals on several priority levels or a rest bias: the task-priority step (damped,
    /// level by level) in the direction methods' loop.
    fn search_prioritized(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        search: Search<'_>,
    ) -> Result<StepReport, IkError> {
        let st = self.settings;
        let opts = PriorityOptions {
            max_damping: PRIORITY_DAMPING,
            threshold: PRIORITY_THRESHOLD,
            cutoff: PRIORITY_CUTOFF,
            rest_gain: st.rest_bias,
            met_below: level_floor(&problem.tolerance),
        };
        run_direction_method(
            &mut self.ws,
            problem,
            q,
            search,
            DirectionSearch {
                max_step: st.max_step.min(PRIORITY_MAX_STEP),
                backtracks: LAYERED_BACKTRACKS,
                clamping_loop: false,
                needs_gram: true,
                rest_bias: st.rest_bias > 0.0,
                nonmonotone: NonMonotone::Off,
            },
            st.orientation_weight,
            |ws| ws.prioritized_direction(&opts),
        )
    }
}

/// What a Levenberg–Marquardt search carries from one iteration to the next.
struct Marquardt {
    st: LmSettings,
    opts: LinearizeOptions,
    mode: SearchMode,
    /// The damping λ and Nielsen's factor ν by which it grows after a refused step.
    lambda: f64,
    nu: f64,
    /// The pose changed since the last linearisation.
    need_jacobian: bool,
    /// Residual of the current pose.
    res: Residual,
    progress: Progress,
}

impl Marquardt {
    /// One iteration from `q`: the damped step, tried once (and once more at the minimiser of
    /// the cost parabola along it); λ adapted by the gain ratio. Records a convergence or a
    /// stall in `report`; `false` when the search ends.
    fn iterate(
        &mut self,
        ws: &mut JacobianWorkspace,
        problem: &Problem,
        q: &mut [f64],
        report: &mut StepReport,
    ) -> bool {
        let st = &self.st;
        let ow = st.orientation_weight;
        if self.need_jacobian {
            ws.linearize(problem, q, &self.opts);
            if self.lambda <= 0.0 {
                let k = ws.sys.gram.nrows();
                let dmax = (0..k).map(|i| ws.sys.gram[(i, i)]).fold(0.0, f64::max);
                self.lambda = (st.initial_damping * dmax).max(st.min_damping);
            }
            self.need_jacobian = false;
        }
        if !ws.damped_step(self.lambda, st.max_step) {
            self.lambda = (self.lambda * UNSOLVABLE_GROWTH).min(st.max_damping);
            return true;
        }
        ws.retract(q, 1.0);
        let mut trial = ws.evaluate_trial(problem, ow);
        let (slope, curv) = ws.model_along_step();
        let res = self.res;
        let mut accepted = trial.cost < res.cost;
        let mut rho = if slope - curv > 0.0 {
            (res.cost - trial.cost) / (slope - curv)
        } else {
            0.0
        };
        if !accepted && st.line_search && slope > 0.0 && trial.cost.is_finite() {
            // The full step overshot: minimise the parabola through C(0), C'(0) = −slope
            // and C(1) along the same direction, and try that point once.
            let c2 = trial.cost - res.cost + slope;
            let t = (slope / (2.0 * c2)).clamp(LINE_SEARCH_MIN, LINE_SEARCH_MAX);
            ws.retract(q, t);
            trial = ws.evaluate_trial(problem, ow);
            accepted = trial.cost < res.cost;
            rho = 0.0;
        }
        if accepted {
            ws.accept(q);
            self.res = trial;
            self.need_jacobian = true;
            let f = 1.0 - (2.0 * rho - 1.0).powi(3);
            self.lambda =
                (self.lambda * f.clamp(NIELSEN_MIN_FACTOR, NIELSEN_MAX_FACTOR)).max(st.min_damping);
            self.nu = NIELSEN_NU;
            if self.res.within(&problem.tolerance) {
                report.converged = true;
                return false;
            }
        } else {
            self.lambda = (self.lambda * self.nu).min(st.max_damping);
            self.nu *= 2.0;
            if self.lambda >= st.max_damping {
                report.stalled = true;
                if self.mode != SearchMode::Budget {
                    return false;
                }
            }
        }
        if self
            .progress
            .stalled(&self.res, &problem.tolerance, self.mode)
        {
            report.stalled = true;
            return false;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::test_kit::planar;
    use crate::ik::Goal;
    use crate::ik::{solve, step, SolveOptions};
    use crate::kinematics::{forward_kinematics, BallLimits, Joint, JointKind, Limits, Rig, Trs};
    use glam::{DQuat, DVec3};

    fn tip(rig: &Rig, q: &[f64]) -> DVec3 {
        let mut w = Vec::new();
        forward_kinematics(rig, q, &mut w);
        w[rig.len() - 1].translation
    }

    #[test]
    fn reaches_a_reachable_goal() {
        let rig = planar(2, 1.0, None);
        let goal = [Goal::position(2, DVec3::new(0.3, 1.2, 0.0))];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.1, 0.1];
        let r = solve(
            &mut LevenbergMarquardt::default(),
            &p,
            &mut q,
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(r.converged, "{r:?}");
        assert!((tip(&rig, &q) - goal[0].position).length() <= 1e-5);
    }

    #[test]
    fn unreachable_goal_settles_at_the_closest_pose() {
        let rig = planar(2, 1.0, None);
        let target = DVec3::new(3.0, 1.0, 0.0);
        let goal = [Goal::position(2, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.4, 0.9];
        let mut solver = LevenbergMarquardt::default();
        let mut last = q.clone();
        let mut moves = Vec::new();
        for _frame in 0..200 {
            step(&mut solver, &p, &mut q, 4).unwrap();
            let dq: f64 = q
                .iter()
                .zip(&last)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            moves.push(dq);
            last.clone_from(&q);
        }
        // closest reachable point: the stretched arm pointing at the goal
        let closest = target.normalize() * 2.0;
        assert!(
            (tip(&rig, &q) - closest).length() < 1e-3,
            "{}",
            tip(&rig, &q)
        );
        // settled: the last frames barely move, and monotonically less
        assert!(
            moves[150..].iter().all(|&d| d < 1e-4),
            "{:?}",
            &moves[150..]
        );
    }

    #[test]
    fn step_never_worsens_and_never_nans() {
        let rig = planar(4, 0.5, Limits::new(-1.0, 1.0).ok());
        let goals = [Goal::position(4, DVec3::new(-0.2, 0.1, 0.0))];
        let p = Problem::new(&rig, &goals);
        let mut solver = LevenbergMarquardt::default();
        let mut q = vec![0.9, -0.9, 0.9, -0.9];
        let mut prev = crate::ik::evaluate(&p, &q, 1.0).cost;
        for _ in 0..50 {
            let r = step(&mut solver, &p, &mut q, 1).unwrap();
            assert!(q.iter().all(|v| v.is_finite()));
            assert!(r.residual.cost <= prev + 1e-15);
            assert!(q.iter().all(|v| (-1.0..=1.0).contains(v)));
            prev = r.residual.cost;
        }
    }

    #[test]
    fn pose_goal_with_a_ball_joint() {
        let rig = Rig::new(vec![
            Joint::new(
                "ball",
                None,
                Trs::IDENTITY,
                JointKind::Ball {
                    limits: BallLimits::FREE,
                },
            ),
            Joint::new(
                "end",
                Some(0),
                Trs {
                    translation: DVec3::Y,
                    ..Trs::IDENTITY
                },
                JointKind::Fixed,
            ),
        ])
        .unwrap();
        let target_rot = DQuat::from_scaled_axis(DVec3::new(0.3, -2.0, 1.1));
        let goal = [Goal::pose(1, target_rot * DVec3::Y, target_rot)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.0; 3];
        let r = solve(
            &mut LevenbergMarquardt::default(),
            &p,
            &mut q,
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(r.converged, "{r:?}");
        assert!(DVec3::from_slice(&q).length() <= std::f64::consts::PI + 1e-12);
    }

    /// A rig without DOFs still reports the true residual (its FK is not skipped as "already
    /// computed" just because its pose is empty).
    #[test]
    fn zero_dof_rig_reports_the_true_residual() {
        let rig = Rig::new(vec![Joint::new(
            "fixed",
            None,
            Trs {
                translation: DVec3::new(1.0, 2.0, 3.0),
                ..Trs::IDENTITY
            },
            JointKind::Fixed,
        )])
        .unwrap();
        let goal = [Goal::position(0, DVec3::ZERO)];
        let p = Problem::new(&rig, &goal);
        let mut q: Vec<f64> = vec![];
        let r = step(&mut LevenbergMarquardt::default(), &p, &mut q, 4).unwrap();
        assert!((r.residual.position - 14f64.sqrt()).abs() < 1e-12, "{r:?}");
        assert!(!r.converged && r.stalled);
    }

    #[test]
    fn rejects_non_finite_goals() {
        let rig = planar(2, 1.0, None);
        let goal = [Goal::position(2, DVec3::new(f64::NAN, 0.0, 0.0))];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.0, 0.0];
        assert_eq!(
            step(&mut LevenbergMarquardt::default(), &p, &mut q, 4),
            Err(IkError::NonFiniteGoal(0))
        );
    }
}
