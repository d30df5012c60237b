//! The loop of the direction methods ([`search_along_directions`]): linearise, let the method
//! compute a direction, run the clamping loop, and search back along the direction (and its
//! fallbacks) until a trial is accepted — monotonically, or under a [`NonMonotone`] rule.

use super::linearize::LinearizeOptions;
use super::workspace::{Fallback, JacobianWorkspace};
use crate::ik::goal::Tolerance;
use crate::ik::residual::Residual;
use crate::ik::search::{Progress, Search, SearchMode};
use crate::ik::solver::{Problem, StepReport};
use crate::ik::IkError;

/// Halvings of a step the direction methods try before its direction counts as refused.
pub(crate) const BACKTRACKS: usize = 8;

/// Halvings on problems with several priority levels (and with a null-space pull towards rest),
/// where a lower level's curved step needs more of them to find a fraction that is accepted.
pub(crate) const LAYERED_BACKTRACKS: usize = 16;

/// On layered or rest-biased problems, an accepted step shorter than this (largest entry)
/// counts as creeping ...
const CREEP_STEP: f64 = 1e-4;

/// ... and this many creeping steps in a row settle the search: a lower level that creeps on
/// by tiny steps (a joint limit it runs into spoils every larger step) has settled.
const CREEP_STEPS: usize = 5;

/// With a rest bias, a search within the tolerance goes on pulling towards rest until its
/// accepted step is shorter than this (largest entry).
const REST_SETTLED_STEP: f64 = 1e-7;

/// The whole `search` of a direction method: validates the input, makes (or reuses) the
/// workspace in `slot`, and runs [`search_along_directions`] with `direction`.
pub(crate) fn run_direction_method(
    slot: &mut Option<JacobianWorkspace>,
    problem: &Problem,
    q: &mut [f64],
    search: Search<'_>,
    how: DirectionSearch,
    orientation_weight: f64,
    direction: impl FnMut(&mut JacobianWorkspace) -> bool,
) -> Result<StepReport, IkError> {
    problem.validate(q)?;
    JacobianWorkspace::ensure(slot, problem);
    let Some(ws) = slot.as_mut() else {
        unreachable!("workspace was just created")
    };
    Ok(search_along_directions(
        ws,
        problem,
        q,
        search,
        how,
        orientation_weight,
        direction,
    ))
}

/// How a direction method searches along its directions ([`search_along_directions`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct DirectionSearch {
    /// Largest change of any pose entry in one iteration.
    pub max_step: f64,
    /// Halvings of a step that does not lower the cost, before giving up.
    pub backtracks: usize,
    /// Run [the clamping loop](crate::ik#the-clamping-loop): recompute the direction without
    /// the limited entries it pushes out through their bounds.
    pub clamping_loop: bool,
    /// Whether `direction` reads the Gram matrix.
    pub needs_gram: bool,
    /// The direction carries a pull towards rest: once the goals are met, keep taking steps
    /// that bring the pose closer to rest (keeping the goals within half the tolerance) until
    /// they become negligible.
    pub rest_bias: bool,
    /// When a trial is accepted (see [`NonMonotone`]). Budgeted searches
    /// ([`SearchMode::Budget`]: `step`) and problems with several priority levels or a rest
    /// bias are always searched monotonically.
    pub nonmonotone: NonMonotone,
}

/// How [`search_along_directions`] accepts a trial step. The non-monotone rules let a step rise
/// above the current cost where the cost still fell over the last few, so a search is not
/// held in a two-cycle next to a singular pose; such a search ends on the best pose it saw
/// (unless it ends within the tolerance), so `step` still never makes the pose worse.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) enum NonMonotone {
    /// Below the current cost: the plain monotone search.
    #[default]
    Off,
    /// Below the largest of the current cost and the `n − 1` before it (Grippo, Lampariello
    /// & Lucidi 1986). `Max(0)` and `Max(1)` are the monotone search.
    Max(usize),
    /// Below a running average `C` of the accepted costs `f` (Zhang & Hager 2004): after each
    /// accepted step `Q ← ηQ + 1`, `C ← (ηQ_old·C + f)/Q`, starting from `C = f₀`, `Q = 1`. η in
    /// [0, 1): 0 is the monotone search, and towards 1 `C` tends to the mean of all costs so
    /// far. Zhang & Hager recommend η = 0.85.
    Average(f64),
}

impl NonMonotone {
    /// Whether this rule ever accepts a step that raises the cost.
    fn active(self) -> bool {
        match self {
            Self::Off => false,
            Self::Max(n) => n > 1,
            Self::Average(eta) => eta > 0.0,
        }
    }
}

/// What a [`NonMonotone`] rule remembers of one search: the costs before the current one
/// (Grippo's, oldest first), or Zhang & Hager's running average and its weight.
#[derive(Debug, Default)]
pub(super) struct Reference {
    rule: NonMonotone,
    recent: Vec<f64>,
    average: f64,
    weight: f64,
}

impl Reference {
    /// A new search under `rule`, from a pose of cost `cost`.
    fn start(&mut self, rule: NonMonotone, cost: f64) {
        self.rule = rule;
        self.recent.clear();
        self.average = cost;
        self.weight = 1.0;
    }

    /// The cost a trial must fall below, with `current` the cost of the current pose.
    fn cost(&self, current: f64) -> f64 {
        match self.rule {
            NonMonotone::Average(_) => self.average.max(current),
            NonMonotone::Max(_) => self.recent.iter().fold(current, |a, &c| a.max(c)),
            NonMonotone::Off => current,
        }
    }

    /// A step from a pose of cost `from` to one of cost `to` was accepted.
    fn accepted(&mut self, from: f64, to: f64) {
        match self.rule {
            NonMonotone::Max(n) => {
                // the n − 1 costs before the current one
                if !self.recent.is_empty() && self.recent.len() + 1 >= n {
                    self.recent.remove(0);
                }
                self.recent.push(from);
            }
            NonMonotone::Average(eta) => {
                let next = eta * self.weight + 1.0;
                self.average = (eta * self.weight * self.average + to) / next;
                self.weight = next;
            }
            NonMonotone::Off => {}
        }
    }
}

/// The loop of the methods that compute a direction and then search along it: linearise
/// (orientation errors weighted by `ow`, no limit weighting or column scaling, the Gram matrix
/// only if `direction` reads it), let `direction` fill `ws.sys.dq` (tangent units; return `false`
/// when it has none), run the clamping loop if asked, clamp `dq` to `max_step`, and halve it
/// until the cost drops (at most `backtracks` times; with a [`NonMonotone`] rule, until it
/// drops below that rule's reference cost). A direction that nowhere lowers the cost ends the
/// search as stalled (the pose is kept; a non-monotone search ends on the best pose it saw),
/// so `step` never makes the pose worse. `search`'s observer sees every iteration.
pub(crate) fn search_along_directions(
    ws: &mut JacobianWorkspace,
    problem: &Problem,
    q: &mut [f64],
    mut search: Search<'_>,
    how: DirectionSearch,
    ow: f64,
    mut direction: impl FnMut(&mut JacobianWorkspace) -> bool,
) -> StepReport {
    let (mut report, work) = ws.begin(problem, q, ow);
    let relax =
        how.rest_bias && report.converged && ws.layout.plan.cols() > 0 && ws.layout.plan.rows() > 0;
    if !work && !relax {
        return report;
    }
    let mut descent = Descent::new(ws, problem, q, how, search.mode, ow, report.residual);
    while report.iterations < search.max_iterations {
        report.iterations += 1;
        let flow = descent.iterate(ws, problem, q, &mut direction);
        search.observe(&descent.outcome());
        match flow {
            Flow::Go => {}
            Flow::Stalled => {
                report.stalled = !descent.res.within(&descent.tol);
                break;
            }
            Flow::Converged => {
                report.converged = true;
                break;
            }
        }
    }
    let Descent {
        mut res,
        best,
        relaxed,
        tol,
        ..
    } = descent;
    if relaxed && !res.within(&tol) && best.cost < res.cost {
        // a non-monotone search ends on the best pose it saw, unless it ends within the
        // tolerance (the cost weighs position against orientation errors while the tolerance
        // bounds each, so a pose of higher cost can be within it; every accepted pose costs
        // less than the start anyway). Its transforms are recomputed by the next search.
        q.copy_from_slice(&ws.best_q);
        res = best;
        ws.fk.world_valid = false;
    }
    report.converged = res.within(&tol);
    ws.finish(q);
    report.residual = res;
    report
}

/// How an iteration of [`search_along_directions`] ends.
enum Flow {
    Go,
    Stalled,
    Converged,
}

/// What a direction search carries from one iteration to the next.
struct Descent {
    how: DirectionSearch,
    mode: SearchMode,
    ow: f64,
    opts: LinearizeOptions,
    tol: Tolerance,
    /// With a rest bias, null-space moves are taken while the goals stay within this (half the
    /// tolerance).
    strict: Tolerance,
    progress: Progress,
    /// Residual of the current pose.
    res: Residual,
    /// A non-monotone search's best residual so far (its pose in `best_q`).
    best: Residual,
    /// Accepted steps in a row shorter than [`CREEP_STEP`].
    creeping: usize,
    /// Whether a [`NonMonotone`] rule is in force.
    relaxed: bool,
    /// Layered or rest-biased: the levels above the lowest take their whole step, an accepted
    /// step is halved further while that still improves, and creeping ends the search.
    greedy: bool,
}

impl Descent {
    fn new(
        ws: &mut JacobianWorkspace,
        problem: &Problem,
        q: &[f64],
        how: DirectionSearch,
        mode: SearchMode,
        ow: f64,
        start: Residual,
    ) -> Self {
        let tol = problem.tolerance;
        // A budgeted step (the per-frame chase, `track`) is monotone: it must settle where a
        // goal is out of reach, where a non-monotone search keeps trading tiny rises for
        // tinier falls and creeps on for hundreds of frames.
        let budgeted = matches!(mode, SearchMode::Budget);
        let rule = if budgeted || problem.layered() || how.rest_bias || !how.nonmonotone.active() {
            NonMonotone::Off
        } else {
            how.nonmonotone
        };
        let relaxed = rule != NonMonotone::Off;
        ws.reference.start(rule, start.cost);
        if relaxed {
            ws.best_q.clear();
            ws.best_q.extend_from_slice(q);
        }
        Self {
            how,
            mode,
            ow,
            opts: LinearizeOptions {
                orientation_weight: ow,
                limit_weighting: false,
                scale_columns: false,
                gram: how.needs_gram,
            },
            tol,
            strict: Tolerance {
                position: 0.5 * tol.position,
                orientation: 0.5 * tol.orientation,
            },
            progress: Progress::new(start.cost),
            res: start,
            best: start,
            creeping: 0,
            relaxed,
            greedy: problem.layered() || how.rest_bias,
        }
    }

    /// The residual of the pose the search would end on if it stopped now: the current one, or
    /// for a non-monotone search outside the tolerance the best it saw.
    fn outcome(&self) -> Residual {
        if self.relaxed && !self.res.within(&self.tol) && self.best.cost < self.res.cost {
            self.best
        } else {
            self.res
        }
    }

    /// One iteration from `q`.
    fn iterate(
        &mut self,
        ws: &mut JacobianWorkspace,
        problem: &Problem,
        q: &mut [f64],
        direction: &mut impl FnMut(&mut JacobianWorkspace) -> bool,
    ) -> Flow {
        ws.linearize(problem, q, &self.opts);
        ws.clear_fallbacks();
        if !direction(ws) {
            return Flow::Stalled;
        }
        if self.how.clamping_loop && !clamping_loop(ws, q, self.how.needs_gram, direction) {
            return Flow::Stalled;
        }
        let Some(biggest) = clamp_step(&mut ws.sys.dq, self.how.max_step) else {
            return Flow::Stalled;
        };
        let Some(Accepted { t, biggest, judge }) = self.line_search(ws, problem, q, biggest) else {
            // nothing lowers the cost (or, on the goals, the distance to rest): settled
            return Flow::Stalled;
        };
        // On layered problems a lower level can creep on by tiny steps for a long time (a
        // joint limit it runs into spoils every larger step): a few of them in a row and it
        // has settled.
        if self.greedy && judge.is_none() {
            if t * biggest < CREEP_STEP {
                self.creeping += 1;
            } else {
                self.creeping = 0;
            }
            if self.creeping >= CREEP_STEPS {
                return Flow::Stalled;
            }
        }
        if self.res.within(&self.tol) && (!self.how.rest_bias || t * biggest < REST_SETTLED_STEP) {
            return Flow::Converged;
        }
        if self.progress.stalled(&self.res, &self.tol, self.mode) {
            return Flow::Stalled;
        }
        Flow::Go
    }

    /// Searches back along `ws.sys.dq` (largest entry `biggest`), then along each fallback in
    /// turn, until a trial is accepted: it becomes the current pose. `None` when none is.
    fn line_search(
        &mut self,
        ws: &mut JacobianWorkspace,
        problem: &Problem,
        q: &mut [f64],
        mut biggest: f64,
    ) -> Option<Accepted> {
        let mut t = 1.0;
        let rest_now = if self.how.rest_bias {
            ws.rest_distance(q)
        } else {
            0.0
        };
        let mut fallbacks = std::mem::take(&mut ws.fallback);
        let mut next_fallback = 0;
        let mut judge: Option<u8> = None;
        let mut split = self.split_step(ws, &fallbacks);
        let mut accepted = false;
        loop {
            if self.backtrack(ws, problem, q, &split, &mut t, judge, rest_now) {
                accepted = true;
                break;
            }
            if next_fallback >= fallbacks.len() {
                break;
            }
            // a lower level's curvature spoilt the step: drop that level and try again
            if let Some((base, full)) = split.take() {
                ws.recycle(base);
                ws.recycle(full);
            }
            std::mem::swap(&mut ws.sys.dq, &mut fallbacks[next_fallback].dq);
            judge = fallbacks[next_fallback].below;
            next_fallback += 1;
            let Some(b) = clamp_step(&mut ws.sys.dq, self.how.max_step) else {
                break;
            };
            biggest = b;
            t = 1.0;
        }
        if let Some((base, full)) = split.take() {
            ws.recycle(base);
            ws.recycle(full);
        }
        ws.fallback = fallbacks;
        accepted.then_some(Accepted { t, biggest, judge })
    }

    /// On layered problems the levels above the lowest take their whole step while only the
    /// lowest level's share is backtracked: scaling the whole step would scale away the repair
    /// of a level met only just, holding it at the edge of its tolerance while the lower
    /// level's curved step crawls along that edge. Returns the step of the levels above
    /// (clamped to `max_step`) and the whole step, when there is such a split.
    fn split_step(
        &self,
        ws: &mut JacobianWorkspace,
        fallbacks: &[Fallback],
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let max_step = self.how.max_step;
        match fallbacks.first() {
            Some(upper) if self.greedy && upper.below.is_some() => {
                let mut base = ws.fallback_buffer();
                base.extend_from_slice(&upper.dq);
                let big = base.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                if big > max_step {
                    base.iter_mut().for_each(|v| *v *= max_step / big);
                }
                let mut full = ws.fallback_buffer();
                full.extend_from_slice(&ws.sys.dq);
                Some((base, full))
            }
            _ => None,
        }
    }

    /// Up to `backtracks` halvings of the step from `t` (judged as `judge` says, see
    /// [`Fallback::below`]) until a trial is better; the better trial becomes the current pose
    /// and `t` its step fraction. `false` when none is.
    #[allow(clippy::too_many_arguments)]
    fn backtrack(
        &mut self,
        ws: &mut JacobianWorkspace,
        problem: &Problem,
        q: &mut [f64],
        split: &Option<(Vec<f64>, Vec<f64>)>,
        t: &mut f64,
        judge: Option<u8>,
        rest_now: f64,
    ) -> bool {
        let (ow, tol, res) = (self.ow, self.tol, self.res);
        for _ in 0..=self.how.backtracks {
            try_at(ws, q, split, *t);
            let trial = ws.evaluate_trial(problem, ow);
            let better = match judge {
                Some(below) => trial.raw_better_than(&res, below),
                None if self.relaxed => trial.cost < ws.reference.cost(res.cost),
                None => {
                    trial.better_than(&res, &tol)
                        || (self.how.rest_bias
                            && res.within(&tol)
                            && trial.within(&self.strict)
                            && ws.rest_distance(&ws.fk.q_trial) < rest_now)
                }
            };
            if better {
                let kept = if self.greedy {
                    self.halve_while_better(ws, problem, q, split, t, judge, trial)
                } else {
                    trial
                };
                ws.accept(q);
                if self.relaxed {
                    ws.reference.accepted(res.cost, kept.cost);
                    if kept.cost < self.best.cost {
                        self.best = kept;
                        ws.best_q.clear();
                        ws.best_q.extend_from_slice(q);
                    }
                }
                self.res = kept;
                return true;
            }
            *t *= 0.5;
        }
        false
    }

    /// On layered problems a lower level's Gauss–Newton step can overshoot far (its residual
    /// stays large at the optimum, which the linear model ignores): keeps halving the accepted
    /// step (fraction `t`, residual `kept`) while that still improves, leaving the better trial
    /// in the workspace. Returns its residual.
    #[allow(clippy::too_many_arguments)]
    fn halve_while_better(
        &self,
        ws: &mut JacobianWorkspace,
        problem: &Problem,
        q: &[f64],
        split: &Option<(Vec<f64>, Vec<f64>)>,
        t: &mut f64,
        judge: Option<u8>,
        mut kept: Residual,
    ) -> Residual {
        for _ in 0..self.how.backtracks {
            try_at(ws, q, split, 0.5 * *t);
            let half = ws.evaluate_trial(problem, self.ow);
            let improves = match judge {
                Some(below) => half.raw_better_than(&kept, below),
                None => half.better_than(&kept, &self.tol),
            };
            if !improves {
                // back to the better trial (re-evaluated: FK buffers moved on)
                try_at(ws, q, split, *t);
                return ws.evaluate_trial(problem, self.ow);
            }
            *t *= 0.5;
            kept = half;
        }
        kept
    }
}

/// What [`Descent::line_search`] accepted: the step fraction `t` of the direction whose largest
/// entry is `biggest`, judged as `judge` says.
struct Accepted {
    t: f64,
    biggest: f64,
    judge: Option<u8>,
}

/// The clamping loop (see [the crate docs](crate::ik#the-clamping-loop)): while the direction
/// pushes a limited entry at its bound further out, that entry's column is frozen and the
/// direction computed again. Each round freezes a column that was not frozen, so it ends
/// within n rounds. `false` when `direction` finds none.
fn clamping_loop(
    ws: &mut JacobianWorkspace,
    q: &[f64],
    needs_gram: bool,
    direction: &mut impl FnMut(&mut JacobianWorkspace) -> bool,
) -> bool {
    let mut ok = true;
    while ok && ws.freeze_pushed_out(q) {
        if needs_gram {
            ws.update_gram();
        }
        ws.clear_fallbacks();
        ok = direction(ws);
    }
    ok
}

/// Scales `dq` down to the largest entry `max_step`; its largest entry after that, or `None`
/// when it is zero or not finite (no direction).
fn clamp_step(dq: &mut [f64], max_step: f64) -> Option<f64> {
    let biggest = dq.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if !biggest.is_finite() || biggest == 0.0 {
        return None;
    }
    if biggest > max_step {
        let s = max_step / biggest;
        dq.iter_mut().for_each(|v| *v *= s);
        return Some(max_step);
    }
    Some(biggest)
}

/// The trial pose at fraction `t` of the step: of `dq`, or, with a split (levels above, whole
/// step), the levels above in full and `t` of the rest.
fn try_at(ws: &mut JacobianWorkspace, q: &[f64], split: &Option<(Vec<f64>, Vec<f64>)>, t: f64) {
    match split {
        Some((base, full)) => {
            for ((d, b), f) in ws.sys.dq.iter_mut().zip(base).zip(full) {
                *d = b + t * (f - b);
            }
            ws.retract(q, 1.0);
        }
        None => ws.retract(q, t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::goal::Goal;
    use crate::kinematics::{Joint, JointKind, Rig, Trs};
    use glam::DVec3;

    /// A non-monotone search that ends within the tolerance keeps that pose, although it passed
    /// a pose of lower cost on the way: with two goals the cost sums the squared errors while
    /// the tolerance bounds the largest, so the scripted path S → A → B below goes from cost 4.5
    /// to 0.72 (A: one goal 1.2 away, outside the tolerance of 1) to 0.79 (B: both within it).
    /// Ending on A would report a solved search as unsolved. Every rule that is not monotone
    /// accepts B; the monotone ones (`Max(1)` and `Average(0)` among them) refuse it.
    #[test]
    fn a_non_monotone_search_keeps_the_pose_that_meets_the_tolerance() {
        let prism = |name: &str, parent: Option<usize>, axis: DVec3| {
            Joint::new(
                name,
                parent,
                Trs::IDENTITY,
                JointKind::Prismatic { axis, limits: None },
            )
        };
        let rig = Rig::new(vec![
            prism("x", None, DVec3::X),
            prism("y", Some(0), DVec3::Y),
            Joint::new("tip", Some(1), Trs::IDENTITY, JointKind::Fixed),
        ])
        .expect("a valid chain");
        let goals = [
            Goal::position(0, DVec3::ZERO),
            Goal::position(2, DVec3::ZERO),
        ];
        let mut problem = Problem::new(&rig, &goals);
        problem.tolerance.position = 1.0;
        let path = [[0.0, 1.2], [0.8, 0.55]];
        for nonmonotone in [
            NonMonotone::Off,
            NonMonotone::Max(1),
            NonMonotone::Average(0.0),
            NonMonotone::Max(2),
            NonMonotone::Average(0.85),
        ] {
            let mut slot = None;
            let mut q = vec![0.0, 3.0];
            let mut k = 0;
            let how = DirectionSearch {
                max_step: 10.0,
                backtracks: 0,
                clamping_loop: false,
                needs_gram: false,
                rest_bias: false,
                nonmonotone,
            };
            let search = Search::new(3, SearchMode::Converge);
            let r = run_direction_method(&mut slot, &problem, &mut q, search, how, 1.0, |ws| {
                let to = path[k.min(path.len() - 1)];
                k += 1;
                for (d, (t, now)) in ws.sys.dq.iter_mut().zip(to.iter().zip(&ws.fk.q_trial)) {
                    *d = t - now;
                }
                true
            })
            .expect("valid input");
            let again = crate::ik::evaluate(&problem, &q, 1.0);
            assert_eq!(again.within(&problem.tolerance), r.converged);
            // Zhang & Hager's average after A: (0.85·4.5 + 0.72)/1.85 ≈ 2.46 > 0.79
            if !nonmonotone.active() {
                // monotone: B costs more than A and is refused
                assert!(
                    (q[0] - 0.0).abs() < 1e-12 && (q[1] - 1.2).abs() < 1e-12,
                    "{q:?}"
                );
                assert!(!r.converged);
            } else {
                assert!(
                    (q[0] - 0.8).abs() < 1e-12 && (q[1] - 0.55).abs() < 1e-12,
                    "{q:?}"
                );
                assert!(r.converged, "{r:?}");
                assert!(r.residual.cost < 4.5);
            }
        }
    }

    /// Runs a scripted search on one prism along X whose tip has a goal at the origin (cost
    /// ½x², outside the tolerance all along): from x = 3 each iteration proposes the next
    /// entry of `path` as the full step, with no backtracking. Returns the final x (rounded to
    /// 1e-9, to compare exactly), and how many iterations were taken.
    fn scripted(rule: NonMonotone, mode: SearchMode, path: &[f64]) -> (f64, usize) {
        let rig = Rig::new(vec![
            Joint::new(
                "x",
                None,
                Trs::IDENTITY,
                JointKind::Prismatic {
                    axis: DVec3::X,
                    limits: None,
                },
            ),
            Joint::new("tip", Some(0), Trs::IDENTITY, JointKind::Fixed),
        ])
        .expect("a valid chain");
        let goals = [Goal::position(1, DVec3::ZERO)];
        let mut problem = Problem::new(&rig, &goals);
        problem.tolerance.position = 1e-3;
        let mut slot = None;
        let mut q = vec![3.0];
        let mut k = 0;
        let how = DirectionSearch {
            max_step: 10.0,
            backtracks: 0,
            clamping_loop: false,
            needs_gram: false,
            rest_bias: false,
            nonmonotone: rule,
        };
        let search = Search::new(path.len(), mode);
        let r = run_direction_method(&mut slot, &problem, &mut q, search, how, 1.0, |ws| {
            ws.sys.dq[0] = path[k.min(path.len() - 1)] - ws.fk.q_trial[0];
            k += 1;
            true
        })
        .expect("valid input");
        let again = crate::ik::evaluate(&problem, &q, 1.0);
        assert!((again.cost - r.residual.cost).abs() < 1e-12, "{r:?}");
        assert!(r.residual.cost <= 4.5);
        ((q[0] * 1e9).round() / 1e9, r.iterations)
    }

    /// Each rule's reference cost, on scripted paths from x = 3 (cost 4.5) through x = 1
    /// (0.5). Zhang & Hager's average with η = 0.85 is then C₁ = (0.85·4.5 + 0.5)/1.85 ≈ 2.338:
    /// a rise to 2.0 is accepted, a rise to 3.125 refused (an average that was never updated,
    /// still 4.5, would accept it). After the rise to 2.0, C₂ = (0.85·1.85·C₁ + 2)/2.5725 ≈
    /// 2.2065, so 2.18 is accepted (a weight stuck at 1 would give ≈ 2.155 and refuse it).
    /// Grippo's maximum of the last three costs accepts 3.125 after 4.5, 0.5, 2.0; of the last
    /// two it refuses it. Whatever they pass on the way, the searches end on the best pose seen
    /// (x = 1 where a later rise was the last accepted step); and a budgeted search is monotone.
    #[test]
    fn the_non_monotone_rules_accept_against_their_reference_costs() {
        let zh = NonMonotone::Average(0.85);
        let converge = SearchMode::Converge;
        // a rise to 2.0 is accepted and then undone: the search ends on x = 1
        assert_eq!(scripted(zh, converge, &[1.0, 2.0]), (1.0, 2));
        assert_eq!(scripted(NonMonotone::Off, converge, &[1.0, 2.0]), (1.0, 2));
        // 3.125 lies above C₁: refused, the search stalls (before reaching 0.9)
        assert_eq!(scripted(zh, converge, &[1.0, 2.5, 0.9]), (1.0, 2));
        // 2.18 lies below C₂: accepted, and the search goes on to 0.9
        let x218 = (2.0f64 * 2.18).sqrt();
        assert_eq!(scripted(zh, converge, &[1.0, 2.0, x218, 0.9]), (0.9, 4));
        // Grippo: the last three costs admit 3.125 (after 4.5), the last two do not
        assert_eq!(
            scripted(NonMonotone::Max(3), converge, &[1.0, 2.0, 2.5, 0.9]),
            (0.9, 4)
        );
        assert_eq!(
            scripted(NonMonotone::Max(2), converge, &[1.0, 2.0, 2.5, 0.9]),
            (1.0, 3)
        );
        // monotone rules and budgeted searches refuse the first rise
        for (rule, mode) in [
            (NonMonotone::Off, converge),
            (NonMonotone::Max(1), converge),
            (NonMonotone::Average(0.0), converge),
            (zh, SearchMode::Budget),
            (NonMonotone::Max(3), SearchMode::Budget),
        ] {
            assert_eq!(
                scripted(rule, mode, &[1.0, 2.0, 0.9]),
                (1.0, 2),
                "{rule:?} {mode:?}"
            );
        }
    }
}
