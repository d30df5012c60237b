//! Linearising the weighted residual: the rows `√w (p* − p)` and `√w · ow · log(R* Rᵀ)` of each
//! goal ([`weighted_residual`]), the tangent-space Jacobian with the orientation rows mapped
//! through `J_r⁻¹(φ)`, conditioned for the step ([`JacobianWorkspace::linearize`]: roots masked,
//! the active set frozen, limit weighting, Marquardt scaling), the Gram matrix and the damped
//! step, and the trial pose's evaluation.

use glam::{DAffine3, DMat3, DVec3};
use nalgebra::{linalg::Cholesky, DMatrix};

use super::workspace::JacobianWorkspace;
use crate::ik::residual::Residual;
use crate::ik::solver::Problem;
use crate::kinematics::fk::forward_subset;
use crate::kinematics::{so3, JacobianPlan, JacobianSpace};

/// Marquardt scaling divides each column by its length, but by no less than this times the
/// longest column's: a column that is (nearly) zero is not blown up.
const COLUMN_FLOOR: f64 = 1e-6;

/// How a Jacobian is built and conditioned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LinearizeOptions {
    /// Weight of orientation rows (rig units per radian).
    pub orientation_weight: f64,
    /// Weighted least norm near joint limits.
    pub limit_weighting: bool,
    /// Marquardt's unit-column scaling.
    pub scale_columns: bool,
    /// Form the Gram matrix (the methods that never read it skip its cost).
    pub gram: bool,
}

/// Weighted residual of the pose whose transforms are `world`; fills `e` and the per-goal
/// orientation errors `phi`.
pub(crate) fn weighted_residual(
    problem: &Problem,
    plan: &JacobianPlan,
    world: &[DAffine3],
    ow: f64,
    e: &mut [f64],
    phi: &mut [DVec3],
) -> Residual {
    let mut res = Residual::default();
    for (k, g) in problem.goals.iter().enumerate() {
        let r0 = plan.row_offset(k);
        let sw = g.weight.sqrt();
        let err = g.error(problem.rig, world);
        let dp = err.position;
        e[r0] = sw * dp.x;
        e[r0 + 1] = sw * dp.y;
        e[r0 + 2] = sw * dp.z;
        if let Some(ph) = err.orientation {
            phi[k] = ph;
            let s = sw * ow;
            e[r0 + 3] = s * ph.x;
            e[r0 + 4] = s * ph.y;
            e[r0 + 5] = s * ph.z;
        }
        res.add_goal(g, &err, ow);
    }
    res.finished()
}

impl JacobianWorkspace {
    /// Jacobian at `q` (whose transforms are in `world`), weighted, with orientation rows mapped
    /// through `J_r⁻¹(φ)`, blocked entries frozen, optionally column-scaled; then the Gram matrix.
    pub(crate) fn linearize(&mut self, problem: &Problem, q: &[f64], opts: &LinearizeOptions) {
        self.sys.scale.iter_mut().for_each(|s| *s = 1.0);
        self.layout.plan.fill(
            problem.rig,
            q,
            &self.fk.world,
            &self.fk.frames,
            JacobianSpace::Tangent,
            &mut self.sys.j,
        );
        self.weigh_rows(problem, opts.orientation_weight);
        // A goal with a root sees only the joints from its root down.
        for (r0, rows, cols) in &self.layout.masked {
            for &c in cols {
                for r in *r0..r0 + rows {
                    self.sys.j[(r, c)] = 0.0;
                }
            }
        }
        self.freeze_active_set(problem, q);
        if opts.limit_weighting {
            self.weigh_limits(q);
        }
        if opts.scale_columns {
            self.scale_columns();
        }
        if opts.gram {
            self.update_gram();
        }
    }

    /// The goals' rows of `j` weighted as their residual rows are: `√w` for positions,
    /// `√w · ow · J_r⁻¹(φ)` for orientations.
    fn weigh_rows(&mut self, problem: &Problem, orientation_weight: f64) {
        let (m, n) = (self.layout.plan.rows(), self.layout.plan.cols());
        for (k, g) in problem.goals.iter().enumerate() {
            let r0 = self.layout.plan.row_offset(k);
            let sw = g.weight.sqrt();
            let rot: Option<DMat3> = g
                .orientation
                .map(|_| so3::right_jacobian_inv(self.sys.phi[k]) * (sw * orientation_weight));
            let data = self.sys.j.as_mut_slice();
            for c in 0..n {
                let base = c * m + r0;
                if sw != 1.0 {
                    for v in &mut data[base..base + 3] {
                        *v *= sw;
                    }
                }
                if let Some(t) = rot {
                    let w = t * DVec3::new(data[base + 3], data[base + 4], data[base + 5]);
                    data[base + 3] = w.x;
                    data[base + 4] = w.y;
                    data[base + 5] = w.z;
                }
            }
        }
    }

    /// Marquardt scaling: unit columns, so λ damps every entry alike.
    fn scale_columns(&mut self) {
        let n = self.layout.plan.cols();
        let biggest = (0..n)
            .map(|c| self.sys.j.column(c).norm())
            .fold(0.0f64, f64::max);
        let floor = COLUMN_FLOOR * biggest.max(1e-300);
        for c in 0..n {
            let s = 1.0 / self.sys.j.column(c).norm().max(floor);
            self.sys.scale[c] *= s;
            self.sys.j.column_mut(c).iter_mut().for_each(|v| *v *= s);
        }
    }

    /// The Gram matrix of `j` without damping: J Jᵀ (m × m) when there are more columns than
    /// rows, else Jᵀ J (n × n).
    pub(crate) fn update_gram(&mut self) {
        let (m, n) = (self.layout.plan.rows(), self.layout.plan.cols());
        let data = self.sys.j.as_slice();
        let gd = self.sys.gram.as_mut_slice();
        if n > m {
            gd.fill(0.0);
            for col in data.chunks_exact(m) {
                for r in 0..m {
                    let v = col[r];
                    if v != 0.0 {
                        for s in 0..=r {
                            gd[s * m + r] += v * col[s];
                        }
                    }
                }
            }
            for r in 0..m {
                for s in 0..r {
                    gd[r * m + s] = gd[s * m + r];
                }
            }
        } else {
            for a in 0..n {
                let ca = &data[a * m..(a + 1) * m];
                for b in 0..=a {
                    let cb = &data[b * m..(b + 1) * m];
                    let v: f64 = ca.iter().zip(cb).map(|(x, y)| x * y).sum();
                    gd[a * n + b] = v;
                    gd[b * n + a] = v;
                }
            }
        }
    }

    /// The damped step `dq` for damping `lambda` (in unscaled entries, clamped to `max_step`).
    /// `false` if the system could not be solved (non-finite input).
    pub(crate) fn damped_step(&mut self, lambda: f64, max_step: f64) -> bool {
        let (m, n) = (self.layout.plan.rows(), self.layout.plan.cols());
        let k = self.sys.gram.nrows();
        self.sys.a.copy_from(&self.sys.gram);
        for i in 0..k {
            self.sys.a[(i, i)] += lambda;
        }
        let data = self.sys.j.as_slice();
        if n > m {
            self.sys.b.as_mut_slice().copy_from_slice(&self.sys.e);
        } else {
            for (c, col) in data.chunks_exact(m).enumerate() {
                self.sys.b[c] = col.iter().zip(&self.sys.e).map(|(a, b)| a * b).sum();
            }
        }
        let a = std::mem::replace(&mut self.sys.a, DMatrix::zeros(0, 0));
        let Some(chol) = Cholesky::new(a) else {
            self.sys.a = DMatrix::zeros(k, k);
            return false;
        };
        chol.solve_mut(&mut self.sys.b);
        self.sys.a = chol.unpack_dirty();
        if n > m {
            for (c, col) in data.chunks_exact(m).enumerate() {
                self.sys.dq[c] = col
                    .iter()
                    .zip(self.sys.b.iter())
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
                    * self.sys.scale[c];
            }
        } else {
            for c in 0..n {
                self.sys.dq[c] = self.sys.b[c] * self.sys.scale[c];
            }
        }
        let biggest = self.sys.dq.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
        if !biggest.is_finite() {
            return false;
        }
        if biggest > max_step {
            let s = max_step / biggest;
            self.sys.dq.iter_mut().for_each(|v| *v *= s);
        }
        true
    }

    /// Forward kinematics and residual of `q_trial`.
    pub(crate) fn evaluate_trial(&mut self, problem: &Problem, ow: f64) -> Residual {
        forward_subset(
            problem.rig,
            &self.fk.q_trial,
            self.layout.plan.fk_joints(),
            &mut self.fk.world_trial,
            &mut self.fk.frames_trial,
        );
        weighted_residual(
            problem,
            &self.layout.plan,
            &self.fk.world_trial,
            ow,
            &mut self.sys.e_trial,
            &mut self.sys.phi_trial,
        )
    }

    /// Slope `e · J Δ` and curvature `½ |J Δ|²` of the linear model along the applied step Δ:
    /// the model predicts a cost reduction of `slope − curvature`.
    pub(crate) fn model_along_step(&mut self) -> (f64, f64) {
        let m = self.layout.plan.rows();
        self.sys.jdq.iter_mut().for_each(|v| *v = 0.0);
        for (c, col) in self.sys.j.as_slice().chunks_exact(m).enumerate() {
            let d = self.sys.applied[c] / self.sys.scale[c];
            if d != 0.0 {
                for (o, v) in self.sys.jdq.iter_mut().zip(col) {
                    *o += v * d;
                }
            }
        }
        let slope: f64 = self
            .sys
            .e
            .iter()
            .zip(&self.sys.jdq)
            .map(|(e, j)| e * j)
            .sum();
        let curv: f64 = 0.5 * self.sys.jdq.iter().map(|j| j * j).sum::<f64>();
        (slope, curv)
    }

    /// Makes the trial pose current.
    pub(crate) fn accept(&mut self, q: &mut [f64]) {
        q.copy_from_slice(&self.fk.q_trial);
        self.fk.accept();
        std::mem::swap(&mut self.sys.e, &mut self.sys.e_trial);
        std::mem::swap(&mut self.sys.phi, &mut self.sys.phi_trial);
    }

    /// The steepest-descent direction `Jᵀe` (of the conditioned Jacobian) into `dq`.
    pub(crate) fn gradient_into_dq(&mut self) {
        let m = self.layout.plan.rows();
        for (c, col) in self.sys.j.as_slice().chunks_exact(m).enumerate() {
            self.sys.dq[c] = col.iter().zip(&self.sys.e).map(|(a, b)| a * b).sum();
        }
    }

    /// `J v` (m entries) for a column-space vector `v` (n entries) into `jdq`.
    pub(crate) fn j_times(&mut self, v: &[f64]) {
        let m = self.layout.plan.rows();
        self.sys.jdq.iter_mut().for_each(|x| *x = 0.0);
        for (c, col) in self.sys.j.as_slice().chunks_exact(m).enumerate() {
            let d = v[c];
            if d != 0.0 {
                for (o, a) in self.sys.jdq.iter_mut().zip(col) {
                    *o += a * d;
                }
            }
        }
    }
}
