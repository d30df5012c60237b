//! Damped least squares: `Δq = Jᵀ(JJᵀ + λ²I)⁻¹e` (Wampler 1986; Nakamura & Hanafusa 1986) with
//! a fixed damping λ, or an adaptive one that is zero away from singularities and grows as the
//! smallest singular value σ_min of J falls below a threshold ε:
//! `λ² = λ_max² (1 − (σ_min/ε)²)` (Maciejewski & Klein 1988), times `min(1, |e|²/ε²)` so that it
//! fades as the residual e does (Sugihara 2011's error-dependent damping): near a solution the
//! step is Gauss–Newton's even at a singularity, and converges quadratically rather than at the
//! damped rate; far from one — an unreachable goal — it is as damped as Maciejewski & Klein's
//! rule alone (goals on several priority levels use the plain rule in the task-priority step).
//! Optionally a secondary task in the null space — joint-limit avoidance and a pull of ball
//! joints towards rest — projected with the damped `I − J⁺J`. A backtracking search keeps every
//! step downhill.

use nalgebra::SymmetricEigen;

use super::linearized::{
    run_direction_method, DirectionSearch, JacobianWorkspace, NonMonotone, PriorityOptions,
    BACKTRACKS, LAYERED_BACKTRACKS, PRIORITY_CUTOFF,
};
use super::residual::level_floor;
use super::search::Search;
use super::solver::{Problem, Solver, StepReport};
use super::{IkError, TOLERANCE_RATIO};

/// The smallest λ², relative to the mean diagonal entry of the Gram matrix (plus one), that
/// keeps the damped system solvable exactly at a rank loss (relative, so rigs in cm or mm stay
/// solvable too).
const RANK_LOSS_FLOOR: f64 = 1e-12;

/// How λ is chosen.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Damping {
    /// A constant λ (rig units).
    Fixed(f64),
    /// `λ_max` and the singular-value threshold `ε` of the adaptive rule (ε is also the residual
    /// below which the damping fades, in rig units).
    Adaptive { max: f64, threshold: f64 },
}

/// Tuning of [`DampedLeastSquares`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct DlsSettings {
    pub damping: Damping,
    /// Weight of orientation errors against position errors (rig units per radian).
    pub orientation_weight: f64,
    /// Largest change of any pose entry in one iteration.
    pub max_step: f64,
    /// Gain of the null-space secondary task (0 = none).
    pub null_space_gain: f64,
    /// Run [the clamping loop](crate::ik#the-clamping-loop).
    pub clamping_loop: bool,
}

impl Default for DlsSettings {
    fn default() -> Self {
        Self {
            // small: the line search already keeps steps downhill, so damping only has to tame
            // the neighbourhood of a singularity (a larger λ_max, 0.1, solves clearly fewer of
            // the suite's pose goals; a much smaller one, 0.003, no longer lets an unreachable
            // goal settle)
            damping: Damping::Adaptive {
                max: 0.01,
                threshold: 0.01,
            },
            // errors counted in units of the default tolerances (1e-5 per 1e-4 rad): this
            // method's direction depends on how the rows are scaled, and this ratio solves more
            // of the suite's pose goals (ur5, panda) than a weight of 1
            orientation_weight: TOLERANCE_RATIO,
            max_step: 0.5,
            null_space_gain: 0.0,
            clamping_loop: true,
        }
    }
}

/// The damped-least-squares method.
#[derive(Debug, Default)]
pub struct DampedLeastSquares {
    pub settings: DlsSettings,
    ws: Option<JacobianWorkspace>,
}

impl DampedLeastSquares {
    /// A solver with the given settings.
    #[must_use]
    pub fn new(settings: DlsSettings) -> Self {
        Self { settings, ws: None }
    }
}

impl Solver for DampedLeastSquares {
    fn method(&self) -> super::Method {
        super::Method::Dls
    }

    fn reset(&mut self) {}

    fn patience(&self) -> usize {
        20
    }

    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        search: Search<'_>,
    ) -> Result<StepReport, IkError> {
        let st = self.settings;
        let orientation_weight = st.orientation_weight;
        let layered = problem.layered();
        let mut z = Vec::new();
        let mut step = Vec::new();
        run_direction_method(
            &mut self.ws,
            problem,
            q,
            search,
            DirectionSearch {
                max_step: f64::INFINITY,
                backtracks: if layered {
                    LAYERED_BACKTRACKS
                } else {
                    BACKTRACKS
                },
                clamping_loop: st.clamping_loop,
                needs_gram: true,
                rest_bias: layered && st.null_space_gain > 0.0,
                nonmonotone: NonMonotone::Off,
            },
            orientation_weight,
            |ws| {
                if layered {
                    let (max_damping, threshold) = match st.damping {
                        Damping::Fixed(l) => (l, f64::INFINITY),
                        Damping::Adaptive { max, threshold } => (max, threshold),
                    };
                    return ws.prioritized_direction(&PriorityOptions {
                        max_damping,
                        threshold,
                        cutoff: PRIORITY_CUTOFF,
                        rest_gain: st.null_space_gain,
                        met_below: level_floor(&problem.tolerance),
                    });
                }
                let lambda2 = damping_squared(ws, &st);
                if !ws.damped_step(lambda2, f64::INFINITY) {
                    return false;
                }
                if st.null_space_gain > 0.0 {
                    add_null_space_motion(ws, &st, lambda2, &mut z, &mut step);
                }
                let biggest = ws.sys.dq.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                if biggest > st.max_step {
                    let s = st.max_step / biggest;
                    ws.sys.dq.iter_mut().for_each(|v| *v *= s);
                }
                true
            },
        )
    }
}

/// λ² of one step: fixed, or adaptive — zero while σ_min of J stays above the threshold, else
/// growing as σ_min falls, faded with the residual below it — never below a floor relative to
/// J's scale, so the system stays solvable exactly at rank loss (in rigs of cm or mm too).
fn damping_squared(ws: &JacobianWorkspace, st: &DlsSettings) -> f64 {
    let lambda2 = match st.damping {
        Damping::Fixed(l) => l * l,
        Damping::Adaptive { max, threshold } => {
            // σ_min² is the smallest eigenvalue of the (undamped) Gram matrix
            let eig = SymmetricEigen::new(ws.sys.gram.clone());
            let smin = eig
                .eigenvalues
                .iter()
                .fold(f64::INFINITY, |a, &v| a.min(v))
                .max(0.0)
                .sqrt();
            if smin >= threshold {
                0.0
            } else {
                // fading with the residual once it is below ε (Sugihara's
                // error-dependent damping): Gauss–Newton, quadratic, close to a
                // solution even at a singularity; as damped as ever far from one
                let e2: f64 = ws.sys.e.iter().map(|v| v * v).sum();
                let fade = (e2 / (threshold * threshold)).min(1.0);
                max * max * (1.0 - (smin / threshold).powi(2)) * fade
            }
        }
    };
    let floor = RANK_LOSS_FLOOR * (1.0 + ws.sys.gram.trace() / ws.sys.gram.nrows().max(1) as f64);
    lambda2.max(floor)
}

/// Adds the rest bias in J's null space to the step: Δq += (I − J⁺J) (−k ∇H), with
/// J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹ as the step's own (`z` and `step` are scratch).
fn add_null_space_motion(
    ws: &mut JacobianWorkspace,
    st: &DlsSettings,
    lambda2: f64,
    z: &mut Vec<f64>,
    step: &mut Vec<f64>,
) {
    z.resize(ws.sys.dq.len(), 0.0);
    ws.secondary_gradient(true, z);
    z.iter_mut().for_each(|v| *v *= -st.null_space_gain);
    step.clear();
    step.extend_from_slice(&ws.sys.dq);
    ws.j_times(z);
    let jz = ws.sys.jdq.clone();
    let saved = std::mem::replace(&mut ws.sys.e, jz);
    let ok = ws.damped_step(lambda2, f64::INFINITY);
    ws.sys.e = saved;
    if ok {
        for ((d, zz), s) in ws.sys.dq.iter_mut().zip(z.iter()).zip(step.iter()) {
            *d = s + (zz - *d);
        }
    } else {
        ws.sys.dq.copy_from_slice(step);
    }
}
