//! Jacobian transpose: `Δq = α Jᵀe`, the steepest-descent direction, with the step length
//! that minimises the linear model along it, `α = ⟨e, JJᵀe⟩ / ⟨JJᵀe, JJᵀe⟩` (Buss 2004) — stable
//! without a hand-tuned gain. Cheap per iteration (no linear solve), slow to converge near the
//! end; joint limits as an active set like every Jacobian method, then a backtracking search
//! keeps every step downhill.

use super::linearized::{run_direction_method, DirectionSearch, Workspace};
use super::solver::{Problem, SearchMode, Solver, StepReport};
use super::IkError;

/// Tuning of [`JacobianTranspose`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct JtSettings {
    /// Weight of orientation errors against position errors (rig units per radian).
    pub orientation_weight: f64,
    /// Largest change of any pose entry in one iteration.
    pub max_step: f64,
}

impl Default for JtSettings {
    fn default() -> Self {
        Self {
            orientation_weight: 1.0,
            max_step: 0.5,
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

impl Solver for JacobianTranspose {
    fn name(&self) -> &'static str {
        "jt"
    }

    /// Refuses goals on several priority levels (no null space to keep them apart).
    fn check(&self, problem: &Problem) -> Result<(), IkError> {
        super::solver::refuse_layered("jt", problem)
    }

    fn reset(&mut self) {}

    fn patience(&self) -> usize {
        60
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
        run_direction_method(
            &mut self.ws,
            problem,
            q,
            DirectionSearch {
                max_iterations,
                mode,
                max_step: self.settings.max_step,
                backtracks: 8,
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
                let alpha = ejg / jg2;
                ws.dq.iter_mut().for_each(|v| *v *= alpha);
                true
            },
        )
    }
}
