//! The pseudo-inverse: `Δq = J⁺e` by a singular value decomposition, singular values below
//! `cutoff · σ_max` treated as zero (the lecture's "use pseudo-inverse" — without damping it is
//! fast near solutions and unstable near singularities, which the cut-off and the step clamp
//! tame). The null space `I − J⁺J` carries an optional secondary task: joint-limit avoidance
//! and a pull of ball joints towards rest. A backtracking search, non-monotone in a solve by
//! default (a step must lower the worse of the last two costs; the search ends on the best
//! pose it saw), so that a two-cycle next to a singular pose does not stall it.

use nalgebra::DVector;

use super::linearized::{
    run_direction_method, DirectionSearch, JacobianWorkspace, NonMonotone, PriorityOptions,
    BACKTRACKS, LAYERED_BACKTRACKS,
};
use super::residual::level_floor;
use super::search::Search;
use super::solver::{Problem, Solver, StepReport};
use super::IkError;

/// Tuning of [`PseudoInverse`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct PinvSettings {
    /// Singular values below `cutoff · σ_max` count as zero.
    pub cutoff: f64,
    /// Weight of orientation errors against position errors (rig units per radian).
    pub orientation_weight: f64,
    /// Largest change of any pose entry in one iteration.
    pub max_step: f64,
    /// Gain of the null-space secondary task (0 = none).
    pub null_space_gain: f64,
    /// Run [the clamping loop](crate::ik#the-clamping-loop).
    pub clamping_loop: bool,
    /// Non-monotone line search (Grippo, Lampariello & Lucidi 1986, made for Newton's method):
    /// a step is accepted when it lowers the largest of the last this-many costs, not
    /// necessarily the current one; the search still ends on the best pose it saw (or on one
    /// within the tolerance). 0 or 1 = monotone; a budgeted `step` (the per-frame chase,
    /// `track`), goals on several priority levels, and a null-space pull towards rest, are
    /// always searched monotonically.
    pub nonmonotone: usize,
}

impl Default for PinvSettings {
    fn default() -> Self {
        Self {
            cutoff: 1e-4,
            orientation_weight: 1.0,
            max_step: 0.5,
            null_space_gain: 0.0,
            clamping_loop: true,
            // the pseudo-inverse's steps can fall into a two-cycle next to a singular pose —
            // a near-singular direction that flips sign each iteration, dominating the clamped
            // step so that only a sixteenth of it lowers the cost — which comparing with the
            // worse of the last two costs breaks (a longer memory, 5 costs, does about as well)
            nonmonotone: 2,
        }
    }
}

/// The pseudo-inverse method.
#[derive(Debug, Default)]
pub struct PseudoInverse {
    pub settings: PinvSettings,
    ws: Option<JacobianWorkspace>,
}

impl PseudoInverse {
    /// A solver with the given settings.
    #[must_use]
    pub fn new(settings: PinvSettings) -> Self {
        Self { settings, ws: None }
    }
}

impl Solver for PseudoInverse {
    fn method(&self) -> super::Method {
        super::Method::Pinv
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
        run_direction_method(
            &mut self.ws,
            problem,
            q,
            search,
            DirectionSearch {
                max_step: st.max_step,
                backtracks: if layered {
                    LAYERED_BACKTRACKS
                } else {
                    BACKTRACKS
                },
                clamping_loop: st.clamping_loop,
                needs_gram: false,
                rest_bias: layered && st.null_space_gain > 0.0,
                nonmonotone: NonMonotone::Max(st.nonmonotone),
            },
            orientation_weight,
            |ws| {
                if layered {
                    return ws.prioritized_direction(&PriorityOptions {
                        max_damping: 0.0,
                        threshold: 0.0,
                        cutoff: st.cutoff,
                        rest_gain: st.null_space_gain,
                        met_below: level_floor(&problem.tolerance),
                    });
                }
                let Some(svd) = super::svd::svd(&ws.sys.j) else {
                    return false;
                };
                let smax = svd.singular_values.iter().fold(0.0f64, |a, &v| a.max(v));
                if smax.is_nan() || smax <= 0.0 {
                    return false;
                }
                let (u, vt) = (&svd.u, &svd.v_t);
                let eps = st.cutoff * smax;
                let e = DVector::from_column_slice(&ws.sys.e);
                let n = ws.sys.dq.len();
                ws.sys.dq.iter_mut().for_each(|v| *v = 0.0);
                z.resize(n, 0.0);
                if st.null_space_gain > 0.0 {
                    ws.secondary_gradient(true, &mut z);
                    z.iter_mut().for_each(|v| *v *= -st.null_space_gain);
                } else {
                    z.iter_mut().for_each(|v| *v = 0.0);
                }
                // Δq = Σ_{σ_i > ε} v_i (u_iᵀe / σ_i) + (z − Σ_{σ_i > ε} v_i v_iᵀ z)
                for (i, &s) in svd.singular_values.iter().enumerate() {
                    if s <= eps {
                        continue;
                    }
                    let coef = u.column(i).dot(&e) / s;
                    let vrow = vt.row(i);
                    let vz: f64 = vrow.iter().zip(&z).map(|(a, b)| a * b).sum();
                    for (d, &vv) in ws.sys.dq.iter_mut().zip(vrow.iter()) {
                        *d += vv * (coef - vz);
                    }
                }
                for (d, zz) in ws.sys.dq.iter_mut().zip(&z) {
                    *d += zz;
                }
                true
            },
        )
    }
}
