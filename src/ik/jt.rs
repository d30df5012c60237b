//! Jacobian transpose: `Δq = α Jᵀe`, the steepest-descent direction, no linear solve. The step
//! length is one of: the minimiser of the linear model along the direction,
//! `α = ⟨e, JJᵀe⟩ / ⟨JJᵀe, JJᵀe⟩` (the Cauchy step; Buss 2004) — stable without a hand-tuned
//! gain, but linear convergence that zig-zags along ill-conditioned valleys; Dai & Yuan's
//! alternation of two Cauchy steps with two of Yuan's steps (monotone); Barzilai & Borwein's
//! secant step `α = sᵀy / yᵀy`, with the Cauchy step as its fallback; or, by default,
//! conjugate directions: `Jᵀe` plus a multiple of the last step (Hestenes–Stiefel), the step
//! length again the linear model's minimiser. All keep the cheap iteration — a product with
//! `Jᵀ` and one with `J` — and the last three converge far faster than the first. Joint limits
//! as an active set like every Jacobian method, with the clamping loop; a backtracking search
//! keeps every step downhill.
use super::linearized::{
    run_direction_method, DirectionSearch, Fallback, JacobianWorkspace, NonMonotone, BACKTRACKS,
};
use super::search::{Search, Start};
use super::solver::{Problem, Solver, StepReport};
use super::{IkError, TOLERANCE_RATIO};

/// How the step along `Jᵀe` is chosen: its length, and (conjugate gradients) a correction of
/// its direction by the last step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum JtStepRule {
    /// `α = ⟨e, JJᵀe⟩ / ⟨JJᵀe, JJᵀe⟩`, the minimiser of the linear model along the direction
    /// (Buss 2004): steepest descent proper, linear convergence.
    Model,
    /// Barzilai & Borwein's (1988) second step length `α = sᵀy / yᵀy` from the last step `s`
    /// and the change `y` of the gradient it caused: a secant estimate of the inverse
    /// curvature that lets gradient descent make progress along flat, ill-conditioned valleys
    /// (the model's step is the fallback when it is refused).
    BarzilaiBorwein,
    /// Dai & Yuan's (2005) monotone gradient method: two of the model's (Cauchy) steps, then
    /// two of Yuan's steps, which combine the last two Cauchy steps and gradient norms into an
    /// estimate that, on a quadratic, finds the two extreme curvatures in turn — fast along
    /// ill-conditioned valleys without BB's non-monotone jumps, which a backtracking search
    /// refuses; but it settles more slowly than BB where the valley floor is flat (a chain
    /// stretched towards an unreachable goal).
    DaiYuan,
    /// Nonlinear conjugate gradients (Hestenes & Stiefel 1952, the non-negative `β⁺`): the
    /// direction `d = Jᵀe + β s`, with `s` the last step, `y` the change of the gradient it
    /// caused and `β = max(0, ∇fᵀy / sᵀy)` (scale-free in `s`), and the step the linear
    /// model's minimiser along `d`, `α = ⟨e, Jd⟩ / |Jd|²`. On a quadratic cost this is CG on the
    /// normal equations, which reaches the minimum in as many iterations as there are distinct
    /// curvatures; in the curved, ill-conditioned valleys of pose goals it keeps a memory of
    /// the valley's direction that steepest descent forgets at every step. Steepest descent
    /// (with the model's step) whenever `β⁺` is zero, `d` is not downhill, the clamping loop
    /// has just frozen a joint, or as the fallback when the search refuses `d`. Never
    /// restarted on a schedule (a restart every n iterations solves fewer of the suite's ur5
    /// cases).
    ConjugateGradient,
}

/// Yuan's step from the Cauchy steps `a0`, `a1` and gradient norms `g0`, `g1` of two
/// consecutive iterates: `2 / (√((1/a0 − 1/a1)² + 4 g1² / (a0 g0)²) + 1/a0 + 1/a1)`.
fn yuan_step(a0: f64, g0: f64, a1: f64, g1: f64) -> Option<f64> {
    let (p, q) = (1.0 / a0, 1.0 / a1);
    let r = g1 / (a0 * g0);
    let y = 2.0 / (((p - q).powi(2) + 4.0 * r * r).sqrt() + p + q);
    (y.is_finite() && y > 0.0).then_some(y)
}

/// Tuning of [`JacobianTranspose`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct JtSettings {
    /// Weight of orientation errors against position errors (rig units per radian).
    pub orientation_weight: f64,
    /// Largest change of any pose entry in one iteration.
    pub max_step: f64,
    /// The step length along `Jᵀe`.
    pub step_rule: JtStepRule,
    /// Run [the clamping loop](crate::ik#the-clamping-loop).
    pub clamping_loop: bool,
}

impl Default for JtSettings {
    fn default() -> Self {
        Self {
            // errors counted in units of the default tolerances (1e-5 per 1e-4 rad): this
            // method's direction depends on how the rows are scaled, and this ratio solves
            // clearly more of the suite's pose goals (ur5, panda) than a weight of 1
            orientation_weight: TOLERANCE_RATIO,
            // with conjugate directions, 1 rad solves more of the suite's panda and snake10
            // cases than 0.5 rad (snake10 is sensitive to it: 0.75 and 1.5 rad both do worse)
            max_step: 1.0,
            // conjugate directions solve more of the suite than Barzilai–Borwein (itself far
            // ahead of the model step) — ur5, panda, snake10 and the humanoid from one seed,
            // ur5 and panda with restarts — in about half the time
            step_rule: JtStepRule::ConjugateGradient,
            clamping_loop: true,
        }
    }
}

/// The Jacobian-transpose method.
#[derive(Debug, Default)]
pub struct JacobianTranspose {
    pub settings: JtSettings,
    ws: Option<JacobianWorkspace>,
    memory: Memory,
}

impl JacobianTranspose {
    /// A solver with the given settings.
    #[must_use]
    pub fn new(settings: JtSettings) -> Self {
        Self {
            settings,
            ws: None,
            memory: Memory::default(),
        }
    }
}

/// What the step rules carry from one iteration to the next. It outlives a call of `search`
/// when the caller says the next call continues it ([`Start::Continue`]: the pose the search
/// ended on, towards the same goals), so that a search split over several calls (the window's
/// chase, one call a frame) takes the same path as one longer search; a fresh start, a changed
/// goal layout and [`Solver::reset`] start afresh.
#[derive(Debug, Default)]
struct Memory {
    /// Barzilai–Borwein and conjugate directions: the gradient at the previous iterate, the one
    /// at the current iterate (its first call: the clamping loop may call again), and that
    /// iterate.
    prev_d: Vec<f64>,
    cur_d: Vec<f64>,
    iter_q: Vec<f64>,
    /// Dai–Yuan: iterates so far, and the Cauchy step and gradient norm at the previous and at
    /// the current iterate.
    k: usize,
    cauchy_prev: Option<(f64, f64)>,
    cauchy_cur: Option<(f64, f64)>,
    /// Scratch for directions.
    scratch: Vec<f64>,
    /// Whether the last search ended on a step, neither converged nor stalled: only then is the
    /// workspace's last applied step the one this memory follows, and worth continuing.
    live: bool,
}

impl Memory {
    fn forget(&mut self) {
        self.prev_d.clear();
        self.cur_d.clear();
        self.iter_q.clear();
        self.k = 0;
        self.cauchy_prev = None;
        self.cauchy_cur = None;
        self.live = false;
    }

    /// The direction of `rule` into `ws.sys.dq` (see [`JtStepRule`]); `false` when there is none
    /// (a zero gradient, or one the linear model says cannot lower the cost).
    fn direction(&mut self, ws: &mut JacobianWorkspace, rule: JtStepRule) -> bool {
        let Memory {
            prev_d,
            cur_d,
            iter_q,
            k,
            cauchy_prev,
            cauchy_cur,
            scratch,
            ..
        } = self;
        ws.gradient_into_dq();
        scratch.clear();
        scratch.extend_from_slice(&ws.sys.dq);
        ws.j_times(scratch);
        let jg2: f64 = ws.sys.jdq.iter().map(|v| v * v).sum();
        let ejg: f64 = ws.sys.e.iter().zip(&ws.sys.jdq).map(|(a, b)| a * b).sum();
        if jg2 <= 0.0 || ejg <= 0.0 {
            return false;
        }
        let model_alpha = ejg / jg2;
        let mut alpha = model_alpha;
        let new_iterate = ws.fk.q_trial != *iter_q;
        if new_iterate {
            iter_q.clear();
            iter_q.extend_from_slice(&ws.fk.q_trial);
            *k += 1;
            *cauchy_prev = *cauchy_cur;
        }
        if rule == JtStepRule::DaiYuan {
            // ejg = |Jᵀe|²: the gradient norm squared
            let g = ejg.sqrt();
            *cauchy_cur = Some((model_alpha, g));
            if *k % 4 >= 2 {
                if let Some((a0, g0)) = *cauchy_prev {
                    if let Some(y) = yuan_step(a0, g0, model_alpha, g) {
                        alpha = y;
                    }
                }
            }
        }
        if rule == JtStepRule::ConjugateGradient && new_iterate {
            // a new iterate: its gradient becomes the memory of the next (a second call for
            // the same iterate comes from the clamping loop, which has just frozen a joint:
            // steepest descent then)
            std::mem::swap(prev_d, cur_d);
            cur_d.clear();
            cur_d.extend_from_slice(&ws.sys.dq);
            if let Some(beta) = hestenes_stiefel(&ws.sys.applied, prev_d, &ws.sys.dq) {
                scratch.clear();
                scratch.extend(
                    ws.sys
                        .dq
                        .iter()
                        .zip(&ws.sys.applied)
                        .map(|(g, s)| g + beta * s),
                );
                if conjugate_into_dq(ws, scratch, model_alpha) {
                    return true;
                }
            }
        }
        if rule == JtStepRule::BarzilaiBorwein {
            if new_iterate {
                // a new iterate: its gradient becomes the memory of the next
                std::mem::swap(prev_d, cur_d);
                cur_d.clear();
                cur_d.extend_from_slice(&ws.sys.dq);
            }
            if let Some(a) = barzilai_borwein(&ws.sys.applied, prev_d, &ws.sys.dq) {
                // the model's step stays as the fallback when this one is refused
                let mut dq = ws.fallback_buffer();
                dq.extend(ws.sys.dq.iter().map(|v| v * model_alpha));
                ws.fallback.push(Fallback { below: None, dq });
                alpha = a;
            }
        }
        ws.sys.dq.iter_mut().for_each(|v| *v *= alpha);
        true
    }
}

/// The sums `sᵀy`, `yᵀy` and `∇f_newᵀy` over the last step `s` and the change of the gradient
/// it caused, `y = ∇f_new − ∇f_old = d_old − d_new` (`d` the descent direction `Jᵀe`, so
/// `∇f = −d`); `None` when the lengths differ (no previous iterate).
fn secant_sums(s: &[f64], d_old: &[f64], d_new: &[f64]) -> Option<(f64, f64, f64)> {
    if d_old.len() != s.len() || d_new.len() != s.len() {
        return None;
    }
    let (mut sy, mut yy, mut gy) = (0.0, 0.0, 0.0);
    for ((s, o), n) in s.iter().zip(d_old).zip(d_new) {
        let y = o - n;
        sy += s * y;
        yy += y * y;
        gy -= n * y;
    }
    Some((sy, yy, gy))
}

/// The Barzilai–Borwein step `sᵀy / yᵀy` (see [`secant_sums`]), when the curvature along `s`
/// is positive and finite.
fn barzilai_borwein(s: &[f64], d_old: &[f64], d_new: &[f64]) -> Option<f64> {
    let (sy, yy, _) = secant_sums(s, d_old, d_new)?;
    let a = sy / yy;
    (sy > 0.0 && a.is_finite()).then_some(a)
}

/// Hestenes & Stiefel's `β⁺ = max(0, ∇f_newᵀy / sᵀy)` (see [`secant_sums`]) for the direction
/// `d_new + β s`; `None` when it is zero or the curvature along `s` is not positive.
fn hestenes_stiefel(s: &[f64], d_old: &[f64], d_new: &[f64]) -> Option<f64> {
    let (sy, _, gy) = secant_sums(s, d_old, d_new)?;
    let beta = gy / sy;
    (sy > 0.0 && beta > 0.0 && beta.is_finite()).then_some(beta)
}

/// Sets `ws.sys.dq` to the conjugate direction `d` scaled by the linear model's minimiser along
/// it, with the steepest-descent step (`Jᵀe`, in `ws.sys.dq`, times `model_alpha`) as the fallback;
/// `false` (and `ws.sys.dq` untouched) if `d` is not downhill.
fn conjugate_into_dq(ws: &mut JacobianWorkspace, d: &[f64], model_alpha: f64) -> bool {
    let gd: f64 = d.iter().zip(&ws.sys.dq).map(|(a, b)| a * b).sum();
    if gd <= 0.0 || !gd.is_finite() {
        return false;
    }
    ws.j_times(d);
    let jd2: f64 = ws.sys.jdq.iter().map(|v| v * v).sum();
    let ejd: f64 = ws.sys.e.iter().zip(&ws.sys.jdq).map(|(a, b)| a * b).sum();
    let alpha = ejd / jd2;
    if jd2 <= 0.0 || ejd <= 0.0 || !alpha.is_finite() {
        return false;
    }
    let mut steepest = ws.fallback_buffer();
    steepest.extend(ws.sys.dq.iter().map(|v| v * model_alpha));
    ws.fallback.push(Fallback {
        below: None,
        dq: steepest,
    });
    ws.sys
        .dq
        .iter_mut()
        .zip(d)
        .for_each(|(v, d)| *v = alpha * d);
    true
}

impl Solver for JacobianTranspose {
    fn method(&self) -> super::Method {
        super::Method::Jt
    }

    /// Refuses goals on several priority levels (no null space to keep them apart).
    fn check(&self, problem: &Problem) -> Result<(), IkError> {
        super::solver::refuse_layered("jt", problem)
    }

    fn reset(&mut self) {
        self.memory.forget();
    }

    /// Steepest descent converges linearly, and more slowly still near a solution of a pose
    /// goal: 120 iterations to halve the cost (with restarts, a patience of 60 abandons
    /// searches on the suite's ur5 and panda that would have converged).
    fn patience(&self) -> usize {
        120
    }

    /// 2 000 iterations: on the suite's ur5 pose goals about half of the searches that 500
    /// iterations leave unsolved end within 1 mm, still converging, and the longer cap solves
    /// many of them (the median time is a solved case's, so the cap does not change it).
    fn max_iterations(&self) -> usize {
        2000
    }

    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        search: Search<'_>,
    ) -> Result<StepReport, IkError> {
        let Self {
            settings,
            ws: slot,
            memory,
        } = self;
        let rule = settings.step_rule;
        let same_layout = slot.as_ref().is_some_and(|w| w.matches(problem));
        if !(same_layout && search.start == Start::Continue && memory.live) {
            memory.forget();
        }
        let report = run_direction_method(
            slot,
            problem,
            q,
            search,
            DirectionSearch {
                max_step: settings.max_step,
                backtracks: BACKTRACKS,
                clamping_loop: settings.clamping_loop,
                needs_gram: false,
                rest_bias: false,
                nonmonotone: NonMonotone::Off,
            },
            settings.orientation_weight,
            |ws| memory.direction(ws, rule),
        )?;
        memory.live = report.iterations > 0 && !report.stalled && !report.converged;
        Ok(report)
    }
}
