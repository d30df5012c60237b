//! Jacobian transpose: `Δq = α Jᵀe`, the steepest-descent direction, no linear solve. The step
//! length is one of: the minimiser of the linear model along the direction,
//! `α = ⟨e, JJᵀe⟩ / ⟨JJᵀe, JJᵀe⟩` (the Cauchy step; Buss 2004) — stable without a hand-tuned
//! gain, but linear convergence that zig-zags along ill-conditioned valleys; Dai & Yuan's
//! alternation of two Cauchy steps with two of Yuan's steps (monotone); or, by default,
//! Barzilai & Borwein's secant step `α = sᵀy / yᵀy`, with the Cauchy step as its fallback. The
//! last two keep the cheap iteration and converge far faster. Joint limits as an active set
//! like every Jacobian method, with the clamping loop; a backtracking search keeps every step
//! downhill.
use super::linearized::{run_direction_method, DirectionSearch, Fallback, Workspace};
use super::solver::{Problem, SearchMode, Solver, StepReport};
use super::{IkError, TOLERANCE_RATIO};

/// How the length of the step along `Jᵀe` is chosen.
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
    /// The clamping loop: a joint at a limit that a step would push further out is frozen and
    /// the step computed again without it (Baerlocher & Boulic 2004).
    pub clamping_loop: bool,
}

impl Default for JtSettings {
    fn default() -> Self {
        Self {
            // errors counted in units of the default tolerances (1e-5 per 1e-4 rad): this
            // method's direction depends on how the rows are scaled (measured on the suite's
            // pose chains, single seed: ur5 71.7 → 84.0 %, panda 42.3 → 48.2 %)
            orientation_weight: TOLERANCE_RATIO,
            max_step: 0.5,
            // measured on the suite (single seed): planar2 84.9 → 100 %, ur5 18.6 → 71.7 %,
            // panda 10.3 → 42.3 %, humanoid 48 → 99.5 %
            step_rule: JtStepRule::BarzilaiBorwein,
            clamping_loop: true,
        }
    }
}

/// The Jacobian-transpose method.
#[derive(Debug, Default)]
pub struct JacobianTranspose {
    pub settings: JtSettings,
    ws: Option<Workspace>,
}

impl JacobianTranspose {
    /// A solver with the given settings.
    #[must_use]
    pub fn new(settings: JtSettings) -> Self {
        Self { settings, ws: None }
    }
}

/// The Barzilai–Borwein step `sᵀy / yᵀy` with `y = ∇f_new − ∇f_old = d_old − d_new` (`d` the
/// descent direction `Jᵀe`), when the curvature along `s` is positive and finite.
fn barzilai_borwein(s: &[f64], d_old: &[f64], d_new: &[f64]) -> Option<f64> {
    if d_old.len() != s.len() || d_new.len() != s.len() {
        return None;
    }
    let (mut sy, mut yy) = (0.0, 0.0);
    for ((s, o), n) in s.iter().zip(d_old).zip(d_new) {
        let y = o - n;
        sy += s * y;
        yy += y * y;
    }
    let a = sy / yy;
    (sy > 0.0 && a.is_finite()).then_some(a)
}

impl Solver for JacobianTranspose {
    fn name(&self) -> &'static str {
        "jt"
    }

    /// Refuses goals on several priority levels (no null space to keep them apart).
    fn check(&self, problem: &Problem) -> Result<(), IkError> {
        super::solver::refuse_layered("jt", problem)
    }

    fn reset(&mut self) {}

    /// Steepest descent converges linearly, and more slowly still near a solution of a pose
    /// goal: 120 iterations to halve the cost (measured on the suite with restarts: 60 → 120
    /// takes ur5 from 96.6 to 97.8 % and panda from 98.6 to 99.0 %).
    fn patience(&self) -> usize {
        120
    }

    /// 2 000 iterations: on the suite's ur5 pose goals 82 of the 160 searches that 500
    /// iterations leave unsolved end within 1 mm, still converging (single seed: 84.0 % at
    /// 500, 88.8 % at 1 000, 90.4 % at 2 000 — the median time unchanged, as it is a solved
    /// case's either way).
    fn max_iterations(&self) -> usize {
        2000
    }

    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        max_iterations: usize,
        mode: SearchMode,
    ) -> Result<StepReport, IkError> {
        let orientation_weight = self.settings.orientation_weight;
        let mut scratch = Vec::new();
        let rule = self.settings.step_rule;
        // Barzilai–Borwein memory: the gradient at the previous iterate, the one at the
        // current iterate (its first call: the clamping loop may call again), and that iterate
        let mut prev_d: Vec<f64> = Vec::new();
        let mut cur_d: Vec<f64> = Vec::new();
        let mut iter_q: Vec<f64> = Vec::new();
        // Dai–Yuan memory: iterates so far, and the Cauchy step and gradient norm at the
        // previous and at the current iterate
        let mut k = 0usize;
        let mut cauchy_prev: Option<(f64, f64)> = None;
        let mut cauchy_cur: Option<(f64, f64)> = None;
        run_direction_method(
            &mut self.ws,
            problem,
            q,
            DirectionSearch {
                max_iterations,
                mode,
                max_step: self.settings.max_step,
                backtracks: 8,
                clamping_loop: self.settings.clamping_loop,
                needs_gram: false,
                rest_bias: false,
            },
            orientation_weight,
            |ws| {
                ws.gradient_into_dq();
                scratch.clear();
                scratch.extend_from_slice(&ws.dq);
                ws.j_times(&scratch);
                let jg2: f64 = ws.jdq.iter().map(|v| v * v).sum();
                let ejg: f64 = ws.e.iter().zip(&ws.jdq).map(|(a, b)| a * b).sum();
                if jg2 <= 0.0 || ejg <= 0.0 {
                    return false;
                }
                let model_alpha = ejg / jg2;
                let mut alpha = model_alpha;
                let new_iterate = ws.q_trial != iter_q;
                if new_iterate {
                    iter_q.clear();
                    iter_q.extend_from_slice(&ws.q_trial);
                    k += 1;
                    cauchy_prev = cauchy_cur;
                }
                if rule == JtStepRule::DaiYuan {
                    // ejg = |Jᵀe|²: the gradient norm squared
                    let g = ejg.sqrt();
                    cauchy_cur = Some((model_alpha, g));
                    if k % 4 >= 2 {
                        if let Some((a0, g0)) = cauchy_prev {
                            if let Some(y) = yuan_step(a0, g0, model_alpha, g) {
                                alpha = y;
                            }
                        }
                    }
                }
                if rule == JtStepRule::BarzilaiBorwein {
                    if new_iterate {
                        // a new iterate: its gradient becomes the memory of the next
                        std::mem::swap(&mut prev_d, &mut cur_d);
                        cur_d.clear();
                        cur_d.extend_from_slice(&ws.dq);
                    }
                    if let Some(a) = barzilai_borwein(&ws.applied, &prev_d, &ws.dq) {
                        // the model's step stays as the fallback when this one is refused
                        let mut dq = ws.fallback_buffer();
                        dq.extend(ws.dq.iter().map(|v| v * model_alpha));
                        ws.fallback.push(Fallback { below: None, dq });
                        alpha = a;
                    }
                }
                ws.dq.iter_mut().for_each(|v| *v *= alpha);
                true
            },
        )
    }
}
