//! The iteration loop that CCD and FABRIK share ([`Driver::search_loop`]): one method's
//! iteration ([`Sweep`]) repeated, the best pose seen kept, extrapolation along iterations
//! that line up, and the stopping rules (see the module docs of [`super::ccd`]).

use super::residual::Residual;
use super::search::{Progress, Search, SearchMode};
use super::solver::{Problem, StepReport};

/// A change counts as a decrease of the cost only beyond this relative rounding margin (so
/// rounding noise never moves a joint).
pub(super) const DECREASE_EPS: f64 = 1e-13;

/// One method's iteration, for [`Driver::search_loop`].
pub(super) trait Sweep {
    /// One iteration on `q`, whose FK is current; leaves the FK of the new `q` current and
    /// returns its residual and whether any joint moved.
    fn sweep(&mut self, problem: &Problem, q: &mut [f64]) -> (Residual, bool);
    /// FK and residual of a trial pose, kept aside (the current FK stays current).
    fn evaluate_trial(&mut self, problem: &Problem, q: &[f64]) -> Residual;
    /// Makes the last trial's FK the current one.
    fn accept_trial(&mut self);
}

/// Settings and scratch of [`Driver::search_loop`].
#[derive(Debug, Default)]
pub(super) struct Driver {
    /// In `Converge` and `Patience` modes: stop after this many iterations in a row without a
    /// new best cost.
    pub(super) non_improving: usize,
    /// Extrapolate along the last two iterations' steps when they line up (see the CCD docs).
    pub(super) extrapolate: bool,
    best: Vec<f64>,
    before: Vec<f64>,
    step: Vec<f64>,
    last_step: Vec<f64>,
    trial: Vec<f64>,
}

/// Largest extrapolation factor.
const MAX_EXTRAPOLATION: f64 = 1000.0;

/// Extrapolation factor along steps that line up without shrinking.
const VALLEY_STEPS: f64 = 4.0;

/// Two iterations' steps line up when the cosine of their angle is above this.
const ALIGNED: f64 = 0.95;

/// Extrapolations tried (each twice as far as the last) while they help.
const EXTRAPOLATION_TRIES: usize = 3;

impl Driver {
    pub(super) fn new(non_improving: usize, extrapolate: bool) -> Self {
        Self {
            non_improving,
            extrapolate,
            ..Self::default()
        }
    }

    /// The iteration loop shared by CCD and FABRIK, from `q` (projected, its FK current in
    /// `it`, residual `start`), under `search` (whose observer sees the best residual so far
    /// after every iteration). The best pose seen (the start included) ends in `q`. Returns
    /// the report and whether `it`'s current FK is that of the returned `q`.
    pub(super) fn search_loop(
        &mut self,
        problem: &Problem,
        it: &mut impl Sweep,
        q: &mut [f64],
        start: Residual,
        mut search: Search<'_>,
    ) -> (StepReport, bool) {
        let (max_iterations, mode) = (search.max_iterations, search.mode);
        let tol = &problem.tolerance;
        let mut report = StepReport {
            iterations: 0,
            residual: start,
            converged: start.within(tol),
            stalled: false,
        };
        if report.converged || max_iterations == 0 {
            return (report, true);
        }
        for b in [
            &mut self.best,
            &mut self.before,
            &mut self.step,
            &mut self.last_step,
            &mut self.trial,
        ] {
            b.clear();
            b.extend_from_slice(q);
        }
        let mut best = start;
        let mut last_is_best = true;
        let mut have_step = false;
        let mut progress = Progress::new(start.cost);
        let mut since_best = 0usize;
        while report.iterations < max_iterations {
            report.iterations += 1;
            self.before.copy_from_slice(q);
            let (mut res, moved) = it.sweep(problem, q);
            if self.extrapolate && moved {
                for ((d, a), b) in self.step.iter_mut().zip(&*q).zip(&self.before) {
                    *d = a - b;
                }
                if have_step {
                    res = self.extrapolate_along_steps(problem, it, q, res);
                }
                std::mem::swap(&mut self.step, &mut self.last_step);
                have_step = true;
            }
            last_is_best = res.cost < best.cost;
            if last_is_best {
                best = res;
                self.best.copy_from_slice(q);
                since_best = 0;
            } else {
                since_best += 1;
            }
            search.observe(&best);
            if best.within(tol) {
                report.converged = true;
                break;
            }
            if !moved {
                // a fixed point: every further iteration would repeat this one
                report.stalled = true;
                break;
            }
            if mode != SearchMode::Budget && since_best >= self.non_improving {
                report.stalled = true;
                break;
            }
            if progress.stalled(&best, &problem.tolerance, mode) {
                report.stalled = true;
                break;
            }
        }
        if !last_is_best {
            q.copy_from_slice(&self.best);
        }
        report.residual = best;
        (report, last_is_best)
    }

    /// When this iteration's step (`step`) and the last one's (`last_step`) line up: if they
    /// shrink geometrically, the pose at the limit of their series, `q + d·r/(1 − r)`; if they
    /// do not (a drift along a flat valley), a few steps' worth; while that helps, twice as far.
    /// Each trial is projected onto the limits and kept (in `q`, its FK current in `it`) only
    /// if it lowers the cost of `res`, the residual of `q`. Returns the residual of `q`.
    fn extrapolate_along_steps(
        &mut self,
        problem: &Problem,
        it: &mut impl Sweep,
        q: &mut [f64],
        mut res: Residual,
    ) -> Residual {
        let (mut dot, mut dd, mut pp) = (0.0, 0.0, 0.0);
        for (a, b) in self.step.iter().zip(&self.last_step) {
            dot += a * b;
            dd += a * a;
            pp += b * b;
        }
        let r = dot / pp;
        let aligned = dot > ALIGNED * (dd * pp).sqrt();
        if !aligned {
            return res;
        }
        let mut s = if r < 1.0 {
            (r / (1.0 - r)).min(MAX_EXTRAPOLATION)
        } else {
            VALLEY_STEPS
        };
        for _ in 0..EXTRAPOLATION_TRIES {
            for ((t, a), d) in self.trial.iter_mut().zip(&*q).zip(&self.step) {
                *t = a + s * d;
            }
            crate::ik::limits::project(problem.rig, &mut self.trial);
            let tr = it.evaluate_trial(problem, &self.trial);
            if !(tr.cost < res.cost * (1.0 - DECREASE_EPS)
                && self.trial.iter().all(|v| v.is_finite()))
            {
                break;
            }
            it.accept_trial();
            q.copy_from_slice(&self.trial);
            res = tr;
            if res.within(&problem.tolerance) {
                break;
            }
            s *= 2.0;
        }
        res
    }
}

/// The cases CCD and FABRIK share, each run for both methods ([`SWEEP_METHODS`]); what only
/// one of them does is tested beside it.
#[cfg(test)]
mod tests {
    use glam::DVec3;

    use crate::ik::test_kit::*;
    use crate::ik::{self, Goal, Problem, SolveOptions};

    /// Runs `case` for each sweep method, first saying which (a failure's captured output
    /// names the method it failed on).
    fn for_each_method(case: impl Fn(&SweepMethod)) {
        for m in &SWEEP_METHODS {
            eprintln!("method: {}", m.name);
            case(m);
        }
    }

    #[test]
    fn steps_are_monotone_finite_and_within_limits() {
        for_each_method(|m| steps_are_monotone_finite_within_limits(m.make, 0.0, 0x1cab));
    }

    #[test]
    fn unreachable_position_goals_settle() {
        for_each_method(|m| unreachable_goals_settle(m.make, 0.0, 77));
    }

    #[test]
    fn two_link_arm() {
        for_each_method(|m| {
            two_link(m.make);
            two_link(m.plain);
        });
    }

    #[test]
    fn seven_dof_arm_reaches_positions() {
        for_each_method(|m| {
            let rig = arm7();
            let flange = rig.find("flange").expect("flange");
            reaches_reachable_goals(m.make, &rig, &[flange], false, 7, 20);
        });
    }

    #[test]
    fn branching_trees_with_two_to_four_effectors() {
        for_each_method(|m| {
            let rig = tree();
            for effectors in [&[4, 8][..], &[4, 8, 12], &[4, 8, 12, 14]] {
                reaches_reachable_goals(m.make, &rig, effectors, false, 9, 10);
            }
            let human = humanoid();
            let ids: Vec<usize> = ["hand_l", "hand_r", "foot_l", "foot_r"]
                .iter()
                .map(|n| human.find(n).expect("joint"))
                .collect();
            reaches_reachable_goals(m.make, &human, &ids, false, 10, 10);
        });
    }

    #[test]
    fn degenerate_geometry_stays_finite() {
        for_each_method(|m| degenerate_geometry(m.make));
    }

    #[test]
    fn locked_joints_never_move() {
        for_each_method(|m| {
            let rig = planar(4, 0.5, None);
            let goal = [Goal::position(4, DVec3::new(0.2, 1.1, 0.0))];
            let locked = [false, true, false, false, false];
            let mut p = Problem::new(&rig, &goal);
            p.locked = &locked;
            let mut q = vec![0.1, 0.7, -0.2, 0.3];
            let r = ik::solve(m.solver().as_mut(), &p, &mut q, &SolveOptions::default())
                .expect("valid");
            assert!(r.converged, "{r:?}");
            assert_eq!(q[1], 0.7);
        });
    }
}
