//! Selectively damped least squares (Buss & Kim 2005): the pseudo-inverse's step split along
//! the singular vectors of J, each part clamped by how far it would move the joints relative
//! to how far it moves the effectors. For singular vector i, with `α_i = u_iᵀe`,
//! `N_i = Σ_ℓ ‖u_i,ℓ‖` (ℓ over the 3-row blocks: positions and orientations of the effectors)
//! and `M_i = σ_i⁻¹ Σ_j |v_ji| Σ_ℓ ‖J_ℓj‖`, the part `φ_i = σ_i⁻¹ α_i v_i` is clamped to
//! `γ_i = min(1, N_i / M_i) · γ_max` (max-abs), and the sum once more to `γ_max`. Near a
//! singularity only the ill-conditioned directions are damped, with no damping constant to
//! tune. Once the residual is within one γ_max turn along J's strongest direction
//! (`|e| < γ_max σ_max`, scale-free) the per-component clamps are lifted — the total clamp
//! stays — so the last iterations converge like the pseudo-inverse's instead of at the clamped
//! rate. Joint limits as an active set with the clamping loop. A backtracking search accepts a
//! step when it lowers a running average of the costs so far (Zhang & Hager 2004), so the
//! search may rise a little on the way rather than being pressed early into a joint-limit
//! corner; it ends on the best pose it saw (unless it ends within the tolerance). A budgeted
//! `step` is searched monotonically.

use nalgebra::DVector;

use super::linearized::{
    run_direction_method, DirectionSearch, JacobianWorkspace, NonMonotone, BACKTRACKS,
};
use super::search::Search;
use super::solver::{Problem, Solver, StepReport};
use super::{IkError, TOLERANCE_RATIO};

/// Singular values below this times the largest count as zero (their directions take no part
/// in the step).
const SINGULAR_CUTOFF: f64 = 1e-12;

/// The largest η of the non-monotone search: at η → 1 its reference becomes the mean of every
/// cost so far and stops following the search.
const MAX_ETA: f64 = 0.99;

/// Tuning of [`SelectivelyDampedLeastSquares`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SdlsSettings {
    /// γ_max: the largest joint change of one step (rad), π/4 in the paper.
    pub gamma_max: f64,
    /// Weight of orientation errors against position errors (rig units per radian).
    pub orientation_weight: f64,
    /// Run [the clamping loop](crate::ik#the-clamping-loop).
    pub clamping_loop: bool,
    /// Non-monotone line search (Zhang & Hager 2004): a step is accepted when it lowers a
    /// running average of the costs so far, weighted by η towards the recent ones, not
    /// necessarily the current cost; the search still ends on the best pose it saw (or on
    /// one within the tolerance). η in [0, 1): 0 = monotone; a budgeted `step` (the per-frame
    /// chase, `track`) is always searched monotonically.
    pub nonmonotone_eta: f64,
}

impl Default for SdlsSettings {
    fn default() -> Self {
        Self {
            gamma_max: std::f64::consts::FRAC_PI_4,
            // errors counted in units of the default tolerances (1e-5 per 1e-4 rad): this
            // method's direction depends on how the rows are scaled, and this ratio solves more
            // of the suite's pose goals (ur5, panda) than a weight of 1
            orientation_weight: TOLERANCE_RATIO,
            clamping_loop: true,
            // SDLS's clamped steps press a snake's root joints onto their limits within a few
            // iterations, in a constrained local minimum a monotone search cannot leave; with
            // Zhang & Hager's recommended η the search may rise a little on the way and is
            // sometimes not pressed into it (Grippo et al.'s maximum of the last 20 or 30
            // costs escapes the same corner but solves fewer of the ur5 and lecture4 cases)
            nonmonotone_eta: 0.85,
        }
    }
}

/// The selectively-damped-least-squares method.
#[derive(Debug, Default)]
pub struct SelectivelyDampedLeastSquares {
    pub settings: SdlsSettings,
    ws: Option<JacobianWorkspace>,
}

impl SelectivelyDampedLeastSquares {
    /// A solver with the given settings.
    #[must_use]
    pub fn new(settings: SdlsSettings) -> Self {
        Self { settings, ws: None }
    }
}

fn clamp_max_abs(v: &mut [f64], limit: f64) {
    let biggest = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if biggest > limit && biggest > 0.0 {
        let s = limit / biggest;
        v.iter_mut().for_each(|x| *x *= s);
    }
}

impl Solver for SelectivelyDampedLeastSquares {
    fn method(&self) -> super::Method {
        super::Method::Sdls
    }

    /// Refuses goals on several priority levels (no null space to keep them apart).
    fn check(&self, problem: &Problem) -> Result<(), IkError> {
        super::solver::refuse_layered("sdls", problem)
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
        let mut rho = Vec::new();
        let mut phi = Vec::new();
        run_direction_method(
            &mut self.ws,
            problem,
            q,
            search,
            DirectionSearch {
                max_step: st.gamma_max,
                backtracks: BACKTRACKS,
                clamping_loop: st.clamping_loop,
                needs_gram: false,
                rest_bias: false,
                nonmonotone: NonMonotone::Average(st.nonmonotone_eta.clamp(0.0, MAX_ETA)),
            },
            orientation_weight,
            |ws| {
                let (m, n) = (ws.sys.j.nrows(), ws.sys.j.ncols());
                // ρ_j = Σ_ℓ ‖J_ℓj‖ over the 3-row blocks
                rho.clear();
                for c in 0..n {
                    let col = ws.sys.j.column(c);
                    let mut r = 0.0;
                    for b in (0..m).step_by(3) {
                        r += (col[b].powi(2) + col[b + 1].powi(2) + col[b + 2].powi(2)).sqrt();
                    }
                    rho.push(r);
                }
                let Some(svd) = super::svd::svd(&ws.sys.j) else {
                    return false;
                };
                let (u, vt) = (&svd.u, &svd.v_t);
                let smax = svd.singular_values.iter().fold(0.0f64, |a, &v| a.max(v));
                if smax.is_nan() || smax <= 0.0 {
                    return false;
                }
                let e = DVector::from_column_slice(&ws.sys.e);
                // Once one γ_max turn along J's strongest direction would cover the whole
                // residual, the linear model is trusted as it is: the per-component clamps,
                // there to keep far-off steps inside it, would only slow the last iterations
                // (linear at a near-singular pose, quadratic without them).
                let near = e.norm() < st.gamma_max * smax;
                ws.sys.dq.iter_mut().for_each(|v| *v = 0.0);
                phi.resize(n, 0.0);
                for (i, &s) in svd.singular_values.iter().enumerate() {
                    if s <= SINGULAR_CUTOFF * smax {
                        continue;
                    }
                    let ui = u.column(i);
                    let alpha = ui.dot(&e);
                    let mut big_n = 0.0;
                    for b in (0..m).step_by(3) {
                        big_n += (ui[b].powi(2) + ui[b + 1].powi(2) + ui[b + 2].powi(2)).sqrt();
                    }
                    let vrow = vt.row(i);
                    let big_m: f64 =
                        vrow.iter().zip(&rho).map(|(v, r)| v.abs() * r).sum::<f64>() / s;
                    let gamma = if big_m > 0.0 && !near {
                        (big_n / big_m).min(1.0)
                    } else {
                        1.0
                    } * st.gamma_max;
                    for (p, &vv) in phi.iter_mut().zip(vrow.iter()) {
                        *p = alpha / s * vv;
                    }
                    clamp_max_abs(&mut phi, gamma);
                    for (d, p) in ws.sys.dq.iter_mut().zip(&phi) {
                        *d += p;
                    }
                }
                clamp_max_abs(&mut ws.sys.dq, st.gamma_max);
                true
            },
        )
    }
}
