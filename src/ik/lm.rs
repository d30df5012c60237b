//! Damped least squares / Levenberg–Marquardt with adaptive damping, step clamping and joint
//! limits — the default solver.
//!
//! Each iteration linearises the weighted residual `e(q)` (position rows `√w (p* − p)`,
//! orientation rows `√w · ow · log(R* Rᵀ)`) as `e − J̃ Δq`, where `J̃` is the tangent-space
//! Jacobian with the orientation rows mapped through `J_r⁻¹(φ)` (the exact derivative of the
//! log error, so large rotation errors converge like small ones), and solves the damped normal
//! equations
//!
//! ```text
//!   Δq = J̃ᵀ (J̃ J̃ᵀ + λ I)⁻¹ e      (more columns than rows)
//!   Δq = (J̃ᵀ J̃ + λ I)⁻¹ J̃ᵀ e      (otherwise; the same step)
//! ```
//!
//! by Cholesky. The step is clamped to `max_step` per entry, applied (ball joints through the
//! tangent space: `exp(v) ← exp(δ) exp(v)`), projected onto the joint limits, and kept only if
//! it lowers the cost. λ follows Nielsen's gain-ratio rule, so it shrinks to Gauss–Newton near
//! a solution and grows where the linear model lies (singular or unreachable poses) — which is
//! what makes an unreachable goal settle instead of oscillating. Joints pinned at a limit whose
//! gradient points outwards are frozen for the iteration (an active set), so the remaining
//! joints still make full progress.

use glam::{DAffine3, DMat3, DVec3};
use nalgebra::{linalg::Cholesky, DMatrix, DVector};

use super::goal::Goal;
use super::limits::{limit_ball, limit_revolute, wraps};
use super::solver::{frame_rotation, Problem, Residual, SearchMode, Solver, StepReport};
use super::IkError;
use crate::kinematics::fk::forward_subset;
use crate::kinematics::{
    so3, BallLimits, EffectorRows, JacobianPlan, JacobianSpace, JointKind, Limits,
};

/// Tuning of [`LevenbergMarquardt`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmSettings {
    /// Weight of orientation errors against position errors (rig units per radian).
    pub orientation_weight: f64,
    /// Largest change of any pose entry in one iteration (rad, or rig units for prisms).
    pub max_step: f64,
    /// Initial damping relative to the largest diagonal entry of the Gram matrix.
    pub initial_damping: f64,
    /// Smallest damping λ.
    pub min_damping: f64,
    /// Largest damping λ: reaching it means no step helps (a stall).
    pub max_damping: f64,
    /// Marquardt's scaling: damp `λ · diag(JᵀJ)` instead of `λ · I`.
    pub scale_columns: bool,
    /// After a rejected step, try once the minimiser of the cost parabola along it.
    pub line_search: bool,
    /// Weighted least norm in solves (not in the per-frame chase, which stays minimum-norm so
    /// the rig moves no more than it must): slow joints down as they approach a limit.
    pub limit_weighting: bool,
}

impl Default for LmSettings {
    fn default() -> Self {
        Self {
            orientation_weight: 1.0,
            max_step: 3.0,
            initial_damping: 1e-3,
            min_damping: 1e-12,
            max_damping: 1e10,
            scale_columns: false,
            line_search: true,
            limit_weighting: true,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Col {
    /// A pin or prism entry (with its limits, and whether it is a pin that may wrap by 2π).
    Scalar {
        dof: usize,
        limits: Option<Limits>,
        revolute: bool,
    },
    /// A translation entry of a free joint.
    Translation { dof: usize },
    /// One of the three tangent rotations of a ball or free joint (applied per group).
    Rotation,
}

#[derive(Clone, Copy, Debug)]
struct RotGroup {
    /// First pose entry of the rotation vector.
    dof: usize,
    /// First of its three columns.
    col: usize,
    limits: Option<BallLimits>,
}

/// Buffers for one goal layout, reused across iterations and calls.
#[derive(Debug)]
struct Workspace {
    rig_id: u64,
    rows: Vec<EffectorRows>,
    locked: Vec<bool>,
    plan: JacobianPlan,
    cols: Vec<Col>,
    groups: Vec<RotGroup>,
    /// Pose whose world transforms are in `world` (to skip FK on a warm start).
    world_q: Vec<f64>,
    world: Vec<DAffine3>,
    world_trial: Vec<DAffine3>,
    frames: Vec<DMat3>,
    frames_trial: Vec<DMat3>,
    j: DMatrix<f64>,
    gram: DMatrix<f64>,
    a: DMatrix<f64>,
    b: DVector<f64>,
    e: Vec<f64>,
    e_trial: Vec<f64>,
    phi: Vec<DVec3>,
    phi_trial: Vec<DVec3>,
    dq: Vec<f64>,
    /// Column scale factors (all 1 without Marquardt scaling).
    scale: Vec<f64>,
    applied: Vec<f64>,
    jdq: Vec<f64>,
    q_trial: Vec<f64>,
}

impl Workspace {
    fn new(problem: &Problem) -> Self {
        let rig = problem.rig;
        let rows: Vec<EffectorRows> = problem.goals.iter().map(Goal::rows).collect();
        let locked: Vec<bool> = (0..rig.len()).map(|j| problem.is_locked(j)).collect();
        let plan = JacobianPlan::new(rig, &rows, |dof| {
            rig.joint_of_dof(dof).is_some_and(|j| !locked[j])
        });
        let mut cols = Vec::with_capacity(plan.cols());
        let mut groups = Vec::new();
        for (c, &dof) in plan.columns().iter().enumerate() {
            let Some(ji) = rig.joint_of_dof(dof) else {
                continue;
            };
            let joint = rig.joint(ji);
            let k = dof - rig.dof_range(ji).start;
            cols.push(match &joint.kind {
                JointKind::Revolute { limits, .. } => Col::Scalar {
                    dof,
                    limits: *limits,
                    revolute: true,
                },
                JointKind::Prismatic { limits, .. } => Col::Scalar {
                    dof,
                    limits: *limits,
                    revolute: false,
                },
                JointKind::Free if k < 3 => Col::Translation { dof },
                JointKind::Ball { limits } => {
                    if k == 0 {
                        groups.push(RotGroup {
                            dof,
                            col: c,
                            limits: limits.is_limited().then_some(*limits),
                        });
                    }
                    Col::Rotation
                }
                JointKind::Free => {
                    if k == 3 {
                        groups.push(RotGroup {
                            dof,
                            col: c,
                            limits: None,
                        });
                    }
                    Col::Rotation
                }
                JointKind::Fixed => continue,
            });
        }
        let (m, n) = (plan.rows(), plan.cols());
        let k = m.min(n);
        Self {
            rig_id: rig.id(),
            rows,
            locked,
            cols,
            groups,
            world_q: Vec::new(),
            world: vec![DAffine3::IDENTITY; rig.len()],
            world_trial: vec![DAffine3::IDENTITY; rig.len()],
            frames: vec![DMat3::IDENTITY; rig.len()],
            frames_trial: vec![DMat3::IDENTITY; rig.len()],
            j: DMatrix::zeros(m, n),
            gram: DMatrix::zeros(k, k),
            a: DMatrix::zeros(k, k),
            b: DVector::zeros(k),
            e: vec![0.0; m],
            e_trial: vec![0.0; m],
            phi: vec![DVec3::ZERO; problem.goals.len()],
            phi_trial: vec![DVec3::ZERO; problem.goals.len()],
            dq: vec![0.0; n],
            scale: vec![1.0; n],
            applied: vec![0.0; n],
            jdq: vec![0.0; m],
            q_trial: Vec::new(),
            plan,
        }
    }

    fn matches(&self, problem: &Problem) -> bool {
        self.rig_id == problem.rig.id()
            && self.rows.len() == problem.goals.len()
            && self
                .rows
                .iter()
                .zip(problem.goals)
                .all(|(r, g)| *r == g.rows())
            && (0..self.locked.len()).all(|j| self.locked[j] == problem.is_locked(j))
    }
}

/// Weighted residual of the pose whose transforms are `world`; fills `e` and the per-goal
/// orientation errors `phi`.
fn residual(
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
        let w = &world[g.effector];
        let dp = g.position - w.translation;
        e[r0] = sw * dp.x;
        e[r0 + 1] = sw * dp.y;
        e[r0 + 2] = sw * dp.z;
        let d2 = dp.length_squared();
        res.position = res.position.max(d2.sqrt());
        res.cost += 0.5 * g.weight * d2;
        if let Some(t) = g.orientation {
            let r = frame_rotation(w.matrix3, problem.rig.similar_world(g.effector));
            let ph = so3::log(t * r.inverse());
            phi[k] = ph;
            let s = sw * ow;
            e[r0 + 3] = s * ph.x;
            e[r0 + 4] = s * ph.y;
            e[r0 + 5] = s * ph.z;
            let a2 = ph.length_squared();
            res.orientation = res.orientation.max(a2.sqrt());
            res.cost += 0.5 * g.weight * ow * ow * a2;
        }
    }
    if !res.cost.is_finite() {
        res.cost = f64::INFINITY;
    }
    res
}

/// The default solver: damped least squares with Levenberg–Marquardt damping control.
#[derive(Debug, Default)]
pub struct LevenbergMarquardt {
    pub settings: LmSettings,
    ws: Option<Workspace>,
    /// Damping carried between calls (0 = start afresh).
    lambda: f64,
}

impl LevenbergMarquardt {
    /// A solver with the given settings.
    #[must_use]
    pub fn new(settings: LmSettings) -> Self {
        Self {
            settings,
            ws: None,
            lambda: 0.0,
        }
    }

    /// Current damping λ (0 before the first iteration).
    #[must_use]
    pub fn damping(&self) -> f64 {
        self.lambda
    }
}

fn is_at_limit(v: f64, bound: f64) -> bool {
    (v - bound).abs() <= 1e-10 * bound.abs().max(1.0)
}

impl Workspace {
    /// Jacobian at `q` (whose transforms are in `world`), weighted, with orientation rows mapped
    /// through `J_r⁻¹(φ)`, blocked entries frozen, optionally column-scaled; then the Gram matrix.
    fn linearize(&mut self, problem: &Problem, q: &[f64], st: &LmSettings, limit_weighting: bool) {
        let rig = problem.rig;
        self.scale.iter_mut().for_each(|s| *s = 1.0);
        let (m, n) = (self.plan.rows(), self.plan.cols());
        self.plan.fill(
            rig,
            q,
            &self.world,
            &self.frames,
            JacobianSpace::Tangent,
            &mut self.j,
        );
        for (k, g) in problem.goals.iter().enumerate() {
            let r0 = self.plan.row_offset(k);
            let sw = g.weight.sqrt();
            let rot: Option<DMat3> = g
                .orientation
                .map(|_| so3::right_jacobian_inv(self.phi[k]) * (sw * st.orientation_weight));
            let data = self.j.as_mut_slice();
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
        // Active set: freeze limited entries that sit at a bound and are pushed outwards.
        for (c, col) in self.cols.iter().enumerate() {
            if let Col::Scalar {
                dof,
                limits: Some(l),
                revolute,
            } = *col
            {
                if revolute && wraps(l) {
                    continue;
                }
                let g: f64 = self
                    .j
                    .column(c)
                    .iter()
                    .zip(&self.e)
                    .map(|(a, b)| a * b)
                    .sum();
                if (g > 0.0 && is_at_limit(q[dof], l.hi)) || (g < 0.0 && is_at_limit(q[dof], l.lo))
                {
                    self.j.column_mut(c).fill(0.0);
                }
            }
        }
        // Ball limits as an active set too: a ball sitting on its swing cone (or at a twist
        // bound) whose descent direction points outwards loses that direction of motion: its
        // three tangent columns are projected onto the plane the limit allows.
        let m_rows = m;
        for g in &self.groups {
            let Some(lim) = &g.limits else { continue };
            let v = DVec3::new(q[g.dof], q[g.dof + 1], q[g.dof + 2]);
            let rot = so3::exp(v);
            let tau = lim.twist_axis;
            let bone = rot * tau;
            let data = self.j.as_slice();
            let col = |k: usize| &data[(g.col + k) * m_rows..(g.col + k + 1) * m_rows];
            // descent direction of the group: its part of Jᵀe
            let grad = DVec3::new(
                col(0).iter().zip(&self.e).map(|(a, b)| a * b).sum(),
                col(1).iter().zip(&self.e).map(|(a, b)| a * b).sum(),
                col(2).iter().zip(&self.e).map(|(a, b)| a * b).sum(),
            );
            let mut blocked: [Option<DVec3>; 2] = [None, None];
            if let Some(max) = lim.swing {
                let (swing, _) = so3::swing_twist(rot, tau);
                let outward = tau.cross(bone).normalize_or_zero();
                if so3::angle(swing) >= max - 1e-9
                    && outward != DVec3::ZERO
                    && grad.dot(outward) > 0.0
                {
                    blocked[0] = Some(outward);
                }
            }
            if let Some(t) = lim.twist {
                let (_, twist) = so3::swing_twist(rot, tau);
                let at_hi = twist >= t.hi - 1e-9 && grad.dot(bone) > 0.0;
                let at_lo = twist <= t.lo + 1e-9 && grad.dot(bone) < 0.0;
                if at_hi || at_lo {
                    blocked[1] = Some(bone);
                }
            }
            if blocked.iter().all(Option::is_none) {
                continue;
            }
            // P = I − Σ n nᵀ over the blocked directions (orthogonal: τ×b ⊥ b)
            let mut p = DMat3::IDENTITY;
            for n in blocked.into_iter().flatten() {
                p -= DMat3::from_cols(n * n.x, n * n.y, n * n.z);
            }
            let data = self.j.as_mut_slice();
            for r in 0..m_rows {
                let row = DVec3::new(
                    data[g.col * m_rows + r],
                    data[(g.col + 1) * m_rows + r],
                    data[(g.col + 2) * m_rows + r],
                );
                // row of J_g times P (P symmetric)
                let out = p * row;
                data[g.col * m_rows + r] = out.x;
                data[(g.col + 1) * m_rows + r] = out.y;
                data[(g.col + 2) * m_rows + r] = out.z;
            }
        }
        // Weighted least norm (Chan & Dubey): a limited entry moving towards a bound is made
        // "heavier" by 1 + |∂H/∂q| of the limit-proximity H = Σ (hi−lo)² / (4 (hi−q)(q−lo)), so
        // redundant joints do the work and no joint runs into a bound it need not touch.
        if limit_weighting {
            for (c, col) in self.cols.iter().enumerate() {
                self.scale[c] = 1.0;
                let Col::Scalar {
                    dof,
                    limits: Some(l),
                    revolute,
                } = *col
                else {
                    continue;
                };
                if revolute && wraps(l) {
                    continue;
                }
                let (a, b) = (l.hi - q[dof], q[dof] - l.lo);
                let range = l.hi - l.lo;
                if a <= 0.0 || b <= 0.0 || range <= 0.0 {
                    continue;
                }
                let dh = range * range * (2.0 * q[dof] - l.hi - l.lo) / (4.0 * a * a * b * b);
                let g: f64 = self
                    .j
                    .column(c)
                    .iter()
                    .zip(&self.e)
                    .map(|(x, y)| x * y)
                    .sum();
                // moving towards the bound that dh points at
                if dh * g > 0.0 {
                    let s = 1.0 / (1.0 + dh.abs()).sqrt();
                    self.scale[c] = s;
                    self.j.column_mut(c).iter_mut().for_each(|v| *v *= s);
                }
            }
        }
        // Marquardt scaling: unit columns, so λ damps every entry alike.
        if st.scale_columns {
            let biggest = (0..n)
                .map(|c| self.j.column(c).norm())
                .fold(0.0f64, f64::max);
            let floor = 1e-6 * biggest.max(1e-300);
            for c in 0..n {
                let s = 1.0 / self.j.column(c).norm().max(floor);
                self.scale[c] *= s;
                self.j.column_mut(c).iter_mut().for_each(|v| *v *= s);
            }
        }
        // Gram matrix without damping: J Jᵀ (m × m) when there are more columns than rows,
        // else Jᵀ J (n × n).
        let data = self.j.as_slice();
        let gd = self.gram.as_mut_slice();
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
    fn damped_step(&mut self, lambda: f64, max_step: f64) -> bool {
        let (m, n) = (self.plan.rows(), self.plan.cols());
        let k = self.gram.nrows();
        self.a.copy_from(&self.gram);
        for i in 0..k {
            self.a[(i, i)] += lambda;
        }
        let data = self.j.as_slice();
        if n > m {
            self.b.as_mut_slice().copy_from_slice(&self.e);
        } else {
            for (c, col) in data.chunks_exact(m).enumerate() {
                self.b[c] = col.iter().zip(&self.e).map(|(a, b)| a * b).sum();
            }
        }
        let a = std::mem::replace(&mut self.a, DMatrix::zeros(0, 0));
        let Some(chol) = Cholesky::new(a) else {
            self.a = DMatrix::zeros(k, k);
            return false;
        };
        chol.solve_mut(&mut self.b);
        self.a = chol.unpack_dirty();
        if n > m {
            for (c, col) in data.chunks_exact(m).enumerate() {
                self.dq[c] = col
                    .iter()
                    .zip(self.b.iter())
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
                    * self.scale[c];
            }
        } else {
            for c in 0..n {
                self.dq[c] = self.b[c] * self.scale[c];
            }
        }
        let biggest = self.dq.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
        if !biggest.is_finite() {
            return false;
        }
        if biggest > max_step {
            let s = max_step / biggest;
            self.dq.iter_mut().for_each(|v| *v *= s);
        }
        true
    }

    /// `q_trial` = `q` moved by `t · dq` (ball joints through the tangent space) and projected
    /// onto the limits; `applied` receives the step the projection let through, in columns.
    fn retract(&mut self, q: &[f64], t: f64) {
        self.q_trial.copy_from_slice(q);
        for (c, col) in self.cols.iter().enumerate() {
            let d = t * self.dq[c];
            self.applied[c] = d;
            match *col {
                Col::Scalar {
                    dof,
                    limits,
                    revolute,
                } => {
                    let want = q[dof] + d;
                    let got = match limits {
                        Some(l) if revolute => limit_revolute(want, l),
                        Some(l) => l.clamp(want),
                        None => want,
                    };
                    self.q_trial[dof] = got;
                    // A wrap by 2π is the same rotation: the model sees the full step.
                    let wrapped =
                        revolute && limits.is_some_and(|l| (got - want).abs() > l.hi - l.lo);
                    if got != want && !wrapped {
                        self.applied[c] = got - q[dof];
                    }
                }
                Col::Translation { dof } => self.q_trial[dof] = q[dof] + d,
                Col::Rotation => {}
            }
        }
        for g in &self.groups {
            let delta = DVec3::new(self.dq[g.col], self.dq[g.col + 1], self.dq[g.col + 2]) * t;
            let v = DVec3::new(q[g.dof], q[g.dof + 1], q[g.dof + 2]);
            let mut w = so3::log(so3::exp(delta) * so3::exp(v));
            if let Some(l) = &g.limits {
                let limited = limit_ball(w, l);
                if limited != w {
                    // the model sees the rotation the projection let through
                    let through = so3::log(so3::exp(limited) * so3::exp(v).inverse());
                    self.applied[g.col..g.col + 3].copy_from_slice(&through.to_array());
                    w = limited;
                }
            }
            self.q_trial[g.dof..g.dof + 3].copy_from_slice(&w.to_array());
        }
    }

    /// Forward kinematics and residual of `q_trial`.
    fn evaluate_trial(&mut self, problem: &Problem, ow: f64) -> Residual {
        forward_subset(
            problem.rig,
            &self.q_trial,
            self.plan.fk_joints(),
            &mut self.world_trial,
            &mut self.frames_trial,
        );
        residual(
            problem,
            &self.plan,
            &self.world_trial,
            ow,
            &mut self.e_trial,
            &mut self.phi_trial,
        )
    }

    /// Slope `e · J Δ` and curvature `½ |J Δ|²` of the linear model along the applied step Δ:
    /// the model predicts a cost reduction of `slope − curvature`.
    fn model_along_step(&mut self) -> (f64, f64) {
        let m = self.plan.rows();
        self.jdq.iter_mut().for_each(|v| *v = 0.0);
        for (c, col) in self.j.as_slice().chunks_exact(m).enumerate() {
            let d = self.applied[c] / self.scale[c];
            if d != 0.0 {
                for (o, v) in self.jdq.iter_mut().zip(col) {
                    *o += v * d;
                }
            }
        }
        let slope: f64 = self.e.iter().zip(&self.jdq).map(|(e, j)| e * j).sum();
        let curv: f64 = 0.5 * self.jdq.iter().map(|j| j * j).sum::<f64>();
        (slope, curv)
    }

    /// Makes the trial pose current.
    fn accept(&mut self, q: &mut [f64]) {
        q.copy_from_slice(&self.q_trial);
        std::mem::swap(&mut self.world, &mut self.world_trial);
        std::mem::swap(&mut self.frames, &mut self.frames_trial);
        std::mem::swap(&mut self.e, &mut self.e_trial);
        std::mem::swap(&mut self.phi, &mut self.phi_trial);
    }
}

impl Solver for LevenbergMarquardt {
    fn name(&self) -> &'static str {
        "lm"
    }

    fn reset(&mut self) {
        self.lambda = 0.0;
    }

    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        max_iterations: usize,
        mode: SearchMode,
    ) -> Result<StepReport, IkError> {
        problem.validate(q)?;
        let st = self.settings;
        let ow = st.orientation_weight;
        if !self.ws.as_ref().is_some_and(|w| w.matches(problem)) {
            self.ws = Some(Workspace::new(problem));
            self.lambda = 0.0;
        }
        let Some(ws) = self.ws.as_mut() else {
            unreachable!("workspace was just created")
        };

        // Start: the given pose projected onto the limits.
        super::limits::project(problem.rig, q);
        if ws.world_q.as_slice() != &*q {
            forward_subset(
                problem.rig,
                q,
                ws.plan.fk_joints(),
                &mut ws.world,
                &mut ws.frames,
            );
            ws.world_q.clear();
            ws.world_q.extend_from_slice(q);
        }
        let mut res = residual(problem, &ws.plan, &ws.world, ow, &mut ws.e, &mut ws.phi);
        let mut report = StepReport {
            iterations: 0,
            residual: res,
            converged: res.within(&problem.tolerance),
            stalled: false,
        };
        if report.converged || ws.plan.cols() == 0 || ws.plan.rows() == 0 {
            report.stalled = !report.converged;
            return Ok(report);
        }
        ws.q_trial.clear();
        ws.q_trial.extend_from_slice(q);

        let mut lambda = self.lambda;
        let mut nu = 2.0;
        let mut need_jacobian = true;
        let mut ref_cost = res.cost;
        let mut since_progress = 0;
        while report.iterations < max_iterations {
            report.iterations += 1;
            if need_jacobian {
                ws.linearize(
                    problem,
                    q,
                    &st,
                    st.limit_weighting && mode != SearchMode::Budget,
                );
                if lambda <= 0.0 {
                    let k = ws.gram.nrows();
                    let dmax = (0..k).map(|i| ws.gram[(i, i)]).fold(0.0, f64::max);
                    lambda = (st.initial_damping * dmax).max(st.min_damping);
                }
                need_jacobian = false;
            }
            if !ws.damped_step(lambda, st.max_step) {
                lambda = (lambda * 10.0).min(st.max_damping);
                continue;
            }
            ws.retract(q, 1.0);
            let mut trial = ws.evaluate_trial(problem, ow);
            let (slope, curv) = ws.model_along_step();
            let mut accepted = trial.cost < res.cost;
            let mut rho = if slope - curv > 0.0 {
                (res.cost - trial.cost) / (slope - curv)
            } else {
                0.0
            };
            if !accepted && st.line_search && slope > 0.0 && trial.cost.is_finite() {
                // The full step overshot: minimise the parabola through C(0), C'(0) = −slope
                // and C(1) along the same direction, and try that point once.
                let c2 = trial.cost - res.cost + slope;
                let t = (slope / (2.0 * c2)).clamp(0.1, 0.5);
                ws.retract(q, t);
                trial = ws.evaluate_trial(problem, ow);
                accepted = trial.cost < res.cost;
                rho = 0.0;
            }
            if accepted {
                ws.accept(q);
                res = trial;
                need_jacobian = true;
                let f = 1.0 - (2.0 * rho - 1.0).powi(3);
                lambda = (lambda * f.clamp(1.0 / 3.0, 2.0)).max(st.min_damping);
                nu = 2.0;
                if res.within(&problem.tolerance) {
                    report.converged = true;
                    break;
                }
            } else {
                lambda = (lambda * nu).min(st.max_damping);
                nu *= 2.0;
                if lambda >= st.max_damping {
                    report.stalled = true;
                    if mode != SearchMode::Budget {
                        break;
                    }
                }
            }
            if let SearchMode::Patience(patience) = mode {
                if res.cost < 0.5 * ref_cost {
                    ref_cost = res.cost;
                    since_progress = 0;
                } else {
                    since_progress += 1;
                    if since_progress >= patience {
                        report.stalled = true;
                        break;
                    }
                }
            }
        }
        self.lambda = lambda;
        ws.world_q.clear();
        ws.world_q.extend_from_slice(q);
        report.residual = res;
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::{solve, step, SolveOptions};
    use crate::kinematics::{forward_kinematics, Joint, Rig, Trs};
    use glam::DQuat;

    fn planar(n: usize, link: f64, limits: Option<Limits>) -> Rig {
        let mut joints = vec![];
        for i in 0..n {
            joints.push(Joint::new(
                format!("j{i}"),
                i.checked_sub(1),
                Trs {
                    translation: if i == 0 { DVec3::ZERO } else { DVec3::X * link },
                    ..Trs::IDENTITY
                },
                JointKind::Revolute {
                    axis: DVec3::Z,
                    limits,
                },
            ));
        }
        joints.push(Joint::new(
            "tip",
            Some(n - 1),
            Trs {
                translation: DVec3::X * link,
                ..Trs::IDENTITY
            },
            JointKind::Fixed,
        ));
        Rig::new(joints).unwrap()
    }

    fn tip(rig: &Rig, q: &[f64]) -> DVec3 {
        let mut w = Vec::new();
        forward_kinematics(rig, q, &mut w);
        w[rig.len() - 1].translation
    }

    #[test]
    fn reaches_a_reachable_goal() {
        let rig = planar(2, 1.0, None);
        let goal = [Goal::position(2, DVec3::new(0.3, 1.2, 0.0))];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.1, 0.1];
        let r = solve(
            &mut LevenbergMarquardt::default(),
            &p,
            &mut q,
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(r.converged, "{r:?}");
        assert!((tip(&rig, &q) - goal[0].position).length() <= 1e-5);
    }

    #[test]
    fn unreachable_goal_settles_at_the_closest_pose() {
        let rig = planar(2, 1.0, None);
        let target = DVec3::new(3.0, 1.0, 0.0);
        let goal = [Goal::position(2, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.4, 0.9];
        let mut solver = LevenbergMarquardt::default();
        let mut last = q.clone();
        let mut moves = Vec::new();
        for _frame in 0..200 {
            step(&mut solver, &p, &mut q, 4).unwrap();
            let dq: f64 = q
                .iter()
                .zip(&last)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            moves.push(dq);
            last.clone_from(&q);
        }
        // closest reachable point: the stretched arm pointing at the goal
        let closest = target.normalize() * 2.0;
        assert!(
            (tip(&rig, &q) - closest).length() < 1e-3,
            "{}",
            tip(&rig, &q)
        );
        // settled: the last frames barely move, and monotonically less
        assert!(
            moves[150..].iter().all(|&d| d < 1e-4),
            "{:?}",
            &moves[150..]
        );
    }

    #[test]
    fn step_never_worsens_and_never_nans() {
        let rig = planar(4, 0.5, Limits::new(-1.0, 1.0).ok());
        let goals = [Goal::position(4, DVec3::new(-0.2, 0.1, 0.0))];
        let p = Problem::new(&rig, &goals);
        let mut solver = LevenbergMarquardt::default();
        let mut q = vec![0.9, -0.9, 0.9, -0.9];
        let mut prev = crate::ik::evaluate(&p, &q, 1.0).cost;
        for _ in 0..50 {
            let r = step(&mut solver, &p, &mut q, 1).unwrap();
            assert!(q.iter().all(|v| v.is_finite()));
            assert!(r.residual.cost <= prev + 1e-15);
            assert!(q.iter().all(|v| (-1.0..=1.0).contains(v)));
            prev = r.residual.cost;
        }
    }

    #[test]
    fn pose_goal_with_a_ball_joint() {
        let rig = Rig::new(vec![
            Joint::new(
                "ball",
                None,
                Trs::IDENTITY,
                JointKind::Ball {
                    limits: BallLimits::FREE,
                },
            ),
            Joint::new(
                "end",
                Some(0),
                Trs {
                    translation: DVec3::Y,
                    ..Trs::IDENTITY
                },
                JointKind::Fixed,
            ),
        ])
        .unwrap();
        let target_rot = DQuat::from_scaled_axis(DVec3::new(0.3, -2.0, 1.1));
        let goal = [Goal::pose(1, target_rot * DVec3::Y, target_rot)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.0; 3];
        let r = solve(
            &mut LevenbergMarquardt::default(),
            &p,
            &mut q,
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(r.converged, "{r:?}");
        assert!(DVec3::from_slice(&q).length() <= std::f64::consts::PI + 1e-12);
    }

    #[test]
    fn rejects_non_finite_goals() {
        let rig = planar(2, 1.0, None);
        let goal = [Goal::position(2, DVec3::new(f64::NAN, 0.0, 0.0))];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.0, 0.0];
        assert_eq!(
            step(&mut LevenbergMarquardt::default(), &p, &mut q, 4),
            Err(IkError::NonFiniteGoal(0))
        );
    }
}
