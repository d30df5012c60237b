//! The machinery every Jacobian method shares, so that each method (`lm`, `dls`, `jt`, `pinv`,
//! `sdls`) only decides its step:
//!
//! * [`workspace`] — the buffers of one goal layout ([`JacobianWorkspace`]) and the start and
//!   end of a search on them;
//! * [`linearize`] — the weighted residual and the tangent-space Jacobian with orientation rows
//!   mapped through `J_r⁻¹(φ)`, Marquardt column scaling, the Gram matrix and the damped step;
//! * [`active_set`] — joint limits: pins and prisms at a bound, balls on their swing cone or
//!   twist bound, frozen when the descent pushes outwards; weighted least norm near limits;
//!   applying a step (ball joints through the tangent space) projected onto the limits;
//! * [`search_loop`] — the loop of the direction methods: the clamping loop and the line
//!   search along the direction and its fallbacks, monotone or non-monotone;
//! * [`priority`] — the task-priority step for goals on several levels, and the null-space
//!   secondary tasks (rest pose, limit avoidance).

mod active_set;
mod linearize;
mod priority;
mod search_loop;
mod workspace;

pub(crate) use linearize::LinearizeOptions;
pub(crate) use priority::{PriorityOptions, PRIORITY_CUTOFF};
pub(crate) use search_loop::{
    run_direction_method, DirectionSearch, NonMonotone, BACKTRACKS, LAYERED_BACKTRACKS,
};
pub(crate) use workspace::{Fallback, JacobianWorkspace};

/// `½|e_k|²` over the rows `rows` of the weighted residual `e`: the cost of one priority level.
fn level_cost(e: &[f64], rows: &[usize]) -> f64 {
    0.5 * rows.iter().map(|&r| e[r].powi(2)).sum::<f64>()
}
