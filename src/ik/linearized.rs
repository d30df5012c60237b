//! The machinery every Jacobian method shares: the weighted residual, the tangent-space
//! Jacobian with orientation rows mapped through `J_r⁻¹(φ)`, joint limits as an active set
//! (pins and prisms at a bound, balls on their swing cone or twist bound, when the descent
//! pushes outwards), weighted least norm near limits, Marquardt column scaling, applying a step
//! (ball joints through the tangent space), projecting it onto the limits, and evaluating the
//! trial pose. Each method (`lm`, `dls`, `jt`, `pinv`, `sdls`) only decides the step.

use glam::{DAffine3, DMat3, DVec3};
use nalgebra::{linalg::Cholesky, DMatrix, DVector};

use super::goal::{Goal, Tolerance};
use super::limits::{limit_ball, limit_revolute, wraps};
use super::residual::Residual;
use super::search::{Progress, SearchMode};
use super::solver::{Problem, StepReport};
use crate::kinematics::fk::forward_subset;
use crate::kinematics::{
    so3, BallLimits, EffectorRows, JacobianPlan, JacobianSpace, JointKind, Limits,
};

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

#[derive(Clone, Copy, Debug)]
pub(crate) enum Col {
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
pub(crate) struct RotGroup {
    /// First pose entry of the rotation vector.
    pub(crate) dof: usize,
    /// First of its three columns.
    pub(crate) col: usize,
    pub(crate) limits: Option<BallLimits>,
}

/// Buffers for one goal layout, reused across iterations and calls.
#[derive(Debug)]
pub(crate) struct JacobianWorkspace {
    pub(crate) rig_id: u64,
    pub(crate) rows: Vec<EffectorRows>,
    /// Priority of each goal (part of the layout: it decides the levels).
    pub(crate) priorities: Vec<u8>,
    /// Rows of each non-empty priority level, highest priority first.
    pub(crate) level_rows: Vec<Vec<usize>>,
    /// Priority of each entry of `level_rows`.
    pub(crate) level_priority: Vec<u8>,
    /// Per level: when every goal of the level has a root, the columns of the joints at or
    /// below one of those roots (the only ones that level may move); else `None`.
    pub(crate) level_allowed: Vec<Option<Vec<usize>>>,
    /// Root of each goal (part of the layout).
    pub(crate) roots: Vec<Option<usize>>,
    /// Entries `(row, column)` ranges to zero: the columns of joints above a goal's root, for
    /// each of its rows (`(first row, rows, columns)`).
    pub(crate) masked: Vec<(usize, usize, Vec<usize>)>,
    /// The rig's rest pose (target of the rest bias).
    pub(crate) rest: Vec<f64>,
    pub(crate) locked: Vec<bool>,
    pub(crate) plan: JacobianPlan,
    pub(crate) cols: Vec<Col>,
    pub(crate) groups: Vec<RotGroup>,
    /// Pose whose world transforms are in `world` (to skip FK on a warm start).
    pub(crate) world_q: Vec<f64>,
    /// Whether `world` holds the transforms of `world_q` at all (a zero-DOF rig has an empty
    /// pose from the start, which must not count as "already computed").
    pub(crate) world_valid: bool,
    pub(crate) world: Vec<DAffine3>,
    pub(crate) world_trial: Vec<DAffine3>,
    pub(crate) frames: Vec<DMat3>,
    pub(crate) frames_trial: Vec<DMat3>,
    pub(crate) j: DMatrix<f64>,
    pub(crate) gram: DMatrix<f64>,
    pub(crate) a: DMatrix<f64>,
    pub(crate) b: DVector<f64>,
    pub(crate) e: Vec<f64>,
    pub(crate) e_trial: Vec<f64>,
    pub(crate) phi: Vec<DVec3>,
    pub(crate) phi_trial: Vec<DVec3>,
    pub(crate) dq: Vec<f64>,
    /// Column scale factors (all 1 without Marquardt scaling).
    pub(crate) scale: Vec<f64>,
    pub(crate) applied: Vec<f64>,
    pub(crate) jdq: Vec<f64>,
    pub(crate) q_trial: Vec<f64>,
    /// Directions to try, in order, when no fraction of `dq` is accepted (the task-priority
    /// step leaves here the step of every level but the lowest, then of every level but the two
    /// lowest, …: a lower level's second-order effect must not stall a higher one).
    pub(crate) fallback: Vec<Fallback>,
    /// The buffers of spent fallbacks, for the next ones (no allocation per iteration).
    spare: Vec<Vec<f64>>,
    /// A non-monotone search's reference cost.
    reference: Reference,
    /// A non-monotone search's best pose so far.
    best_q: Vec<f64>,
}

/// An empty buffer from `spare` (a new one when it has none).
fn take_buffer(spare: &mut Vec<Vec<f64>>) -> Vec<f64> {
    let mut v = spare.pop().unwrap_or_default();
    v.clear();
    v
}

/// Keeps `dq` (conditioned units), as a step in tangent units (`× scale`), among `fallback`,
/// judged below `below`, in a buffer from `spare`.
fn push_unscaled(
    fallback: &mut Vec<Fallback>,
    spare: &mut Vec<Vec<f64>>,
    dq: &[f64],
    scale: &[f64],
    below: Option<u8>,
) {
    let mut v = take_buffer(spare);
    v.extend(dq.iter().zip(scale).map(|(d, s)| d * s));
    fallback.push(Fallback { below, dq: v });
}

/// A direction to try when the step proper is refused (see [`JacobianWorkspace::fallback`]).
#[derive(Clone, Debug)]
pub(crate) struct Fallback {
    /// Goals of priority below this are judged on their raw costs, level by level (a repair
    /// step for levels that are met but not by much); `None`: judged as the step proper.
    pub(crate) below: Option<u8>,
    pub(crate) dq: Vec<f64>,
}

impl JacobianWorkspace {
    /// Drops every fallback, keeping its buffer for [`Self::fallback_buffer`].
    pub(crate) fn clear_fallbacks(&mut self) {
        self.spare.extend(self.fallback.drain(..).map(|f| f.dq));
    }

    /// An empty buffer for a fallback direction (a spent one when there is one).
    pub(crate) fn fallback_buffer(&mut self) -> Vec<f64> {
        take_buffer(&mut self.spare)
    }

    /// Returns a buffer from [`Self::fallback_buffer`] for reuse.
    pub(crate) fn recycle(&mut self, buffer: Vec<f64>) {
        self.spare.push(buffer);
    }

    pub(crate) fn new(problem: &Problem) -> Self {
        let rig = problem.rig;
        let rows: Vec<EffectorRows> = problem.goals.iter().map(Goal::rows).collect();
        let locked: Vec<bool> = (0..rig.len()).map(|j| problem.is_locked(j)).collect();
        // joints off every goal's chain have no column: they never move
        let on_chains = problem.on_chains();
        let plan = JacobianPlan::new(rig, &rows, |dof| {
            rig.joint_of_dof(dof)
                .is_some_and(|j| !locked[j] && on_chains[j])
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
        let priorities: Vec<u8> = problem.goals.iter().map(|g| g.priority).collect();
        let mut level_rows = Vec::new();
        let mut levels: Vec<u8> = priorities.clone();
        levels.sort_unstable();
        levels.dedup();
        let level_priority = levels.clone();
        let mut level_allowed = Vec::new();
        for &level in &levels {
            let roots: Option<Vec<usize>> = problem
                .goals
                .iter()
                .filter(|g| g.priority == level)
                .map(|g| g.root)
                .collect();
            level_allowed.push(roots.map(|roots| {
                plan.columns()
                    .iter()
                    .enumerate()
                    .filter(|(_, &dof)| {
                        rig.joint_of_dof(dof)
                            .is_some_and(|j| roots.iter().any(|&r| rig.is_ancestor_or_self(r, j)))
                    })
                    .map(|(c, _)| c)
                    .collect()
            }));
        }
        for level in levels {
            let mut r = Vec::new();
            for (gi, g) in problem.goals.iter().enumerate() {
                if g.priority == level {
                    let r0 = plan.row_offset(gi);
                    r.extend(r0..r0 + g.rows().rows());
                }
            }
            level_rows.push(r);
        }
        let roots: Vec<Option<usize>> = problem.goals.iter().map(|g| g.root).collect();
        let mut masked = Vec::new();
        for (gi, g) in problem.goals.iter().enumerate() {
            let Some(root) = g.root else { continue };
            let outside: Vec<usize> = plan
                .columns()
                .iter()
                .enumerate()
                .filter(|(_, &dof)| {
                    rig.joint_of_dof(dof)
                        .is_some_and(|j| !rig.is_ancestor_or_self(root, j))
                })
                .map(|(c, _)| c)
                .collect();
            if !outside.is_empty() {
                masked.push((plan.row_offset(gi), g.rows().rows(), outside));
            }
        }
        Self {
            rig_id: rig.id(),
            rows,
            priorities,
            roots,
            masked,
            level_rows,
            level_priority,
            level_allowed,
            rest: rig.rest_pose(),
            locked,
            cols,
            groups,
            world_q: Vec::new(),
            world_valid: false,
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
            fallback: Vec::new(),
            spare: Vec::new(),
            reference: Reference::default(),
            best_q: Vec::new(),
            plan,
        }
    }

    pub(crate) fn matches(&self, problem: &Problem) -> bool {
        self.rig_id == problem.rig.id()
            && self.rows.len() == problem.goals.len()
            && self
                .rows
                .iter()
                .zip(problem.goals)
                .all(|(r, g)| *r == g.rows())
            && self
                .priorities
                .iter()
                .zip(problem.goals)
                .all(|(p, g)| *p == g.priority)
            && self
                .roots
                .iter()
                .zip(problem.goals)
                .all(|(r, g)| *r == g.root)
            && (0..self.locked.len()).all(|j| self.locked[j] == problem.is_locked(j))
    }
}

/// Weighted residual of the pose whose transforms are `world`; fills `e` and the per-goal
/// orientation errors `phi`.
pub(crate) fn residual(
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

fn is_at_limit(v: f64, bound: f64) -> bool {
    (v - bound).abs() <= 1e-10 * bound.abs().max(1.0)
}

/// Whether an entry at `v` sits on a bound of `l` that a move in the direction of `d` pushes
/// further out.
fn pushed_out(v: f64, d: f64, l: Limits) -> bool {
    (d > 0.0 && is_at_limit(v, l.hi)) || (d < 0.0 && is_at_limit(v, l.lo))
}

/// `(column, pose entry, limits)` of every limited pin or prism entry among `cols` whose limits
/// do not wrap (a pin limited to 2π or more turns freely).
fn bounded_scalars(cols: &[Col]) -> impl Iterator<Item = (usize, usize, Limits)> + '_ {
    cols.iter().enumerate().filter_map(|(c, col)| match *col {
        Col::Scalar {
            dof,
            limits: Some(l),
            revolute,
        } if !(revolute && wraps(l)) => Some((c, dof, l)),
        _ => None,
    })
}

impl JacobianWorkspace {
    /// Jacobian at `q` (whose transforms are in `world`), weighted, with orientation rows mapped
    /// through `J_r⁻¹(φ)`, blocked entries frozen, optionally column-scaled; then the Gram matrix.
    pub(crate) fn linearize(&mut self, problem: &Problem, q: &[f64], opts: &LinearizeOptions) {
        let limit_weighting = opts.limit_weighting;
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
                .map(|_| so3::right_jacobian_inv(self.phi[k]) * (sw * opts.orientation_weight));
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
        // A goal with a root sees only the joints from its root down.
        for (r0, rows, cols) in &self.masked {
            for &c in cols {
                for r in *r0..r0 + rows {
                    self.j[(r, c)] = 0.0;
                }
            }
        }
        // Active set: freeze limited entries that sit at a bound and are pushed outwards. With
        // priority levels, "pushed" means by the first level not yet met: a lower level must not
        // freeze a joint that a higher one needs to move off its bound.
        let masked: Option<Vec<f64>> = (self.level_rows.len() > 1).then(|| {
            let floor = super::residual::level_floor(&problem.tolerance);
            let cost = |rows: &[usize]| 0.5 * rows.iter().map(|&r| self.e[r].powi(2)).sum::<f64>();
            let driving = self
                .level_rows
                .iter()
                .find(|rows| cost(rows) >= floor)
                .or(self.level_rows.last());
            let mut ge = vec![0.0; self.e.len()];
            for &r in driving.into_iter().flatten() {
                ge[r] = self.e[r];
            }
            ge
        });
        let ge: &[f64] = masked.as_deref().unwrap_or(&self.e);
        for (c, dof, l) in bounded_scalars(&self.cols) {
            let g: f64 = self.j.column(c).iter().zip(ge).map(|(a, b)| a * b).sum();
            if pushed_out(q[dof], g, l) {
                self.j.column_mut(c).fill(0.0);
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
                col(0).iter().zip(ge).map(|(a, b)| a * b).sum(),
                col(1).iter().zip(ge).map(|(a, b)| a * b).sum(),
                col(2).iter().zip(ge).map(|(a, b)| a * b).sum(),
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
        if opts.scale_columns {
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
        if opts.gram {
            self.update_gram();
        }
    }

    /// The Gram matrix of `j` without damping: J Jᵀ (m × m) when there are more columns than
    /// rows, else Jᵀ J (n × n).
    pub(crate) fn update_gram(&mut self) {
        let (m, n) = (self.plan.rows(), self.plan.cols());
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
    pub(crate) fn damped_step(&mut self, lambda: f64, max_step: f64) -> bool {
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
    pub(crate) fn retract(&mut self, q: &[f64], t: f64) {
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
    pub(crate) fn evaluate_trial(&mut self, problem: &Problem, ow: f64) -> Residual {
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
    pub(crate) fn model_along_step(&mut self) -> (f64, f64) {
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
    pub(crate) fn accept(&mut self, q: &mut [f64]) {
        q.copy_from_slice(&self.q_trial);
        std::mem::swap(&mut self.world, &mut self.world_trial);
        std::mem::swap(&mut self.frames, &mut self.frames_trial);
        std::mem::swap(&mut self.e, &mut self.e_trial);
        std::mem::swap(&mut self.phi, &mut self.phi_trial);
    }
}

impl JacobianWorkspace {
    /// Starts a search: projects `q` onto the limits, brings the world transforms up to date
    /// (skipped when `q` is the pose the last search ended on) and evaluates the residual.
    /// Returns the start's report, and whether there is anything to do.
    pub(crate) fn begin(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        orientation_weight: f64,
    ) -> (StepReport, bool) {
        super::limits::project(problem.rig, q);
        if !self.world_valid || self.world_q.as_slice() != &*q {
            forward_subset(
                problem.rig,
                q,
                self.plan.fk_joints(),
                &mut self.world,
                &mut self.frames,
            );
            self.world_q.clear();
            self.world_q.extend_from_slice(q);
            self.world_valid = true;
        }
        let res = residual(
            problem,
            &self.plan,
            &self.world,
            orientation_weight,
            &mut self.e,
            &mut self.phi,
        );
        let converged = res.within(&problem.tolerance);
        let nothing = self.plan.cols() == 0 || self.plan.rows() == 0;
        let report = StepReport {
            iterations: 0,
            residual: res,
            converged,
            stalled: !converged && nothing,
        };
        self.q_trial.clear();
        self.q_trial.extend_from_slice(q);
        (report, !converged && !nothing)
    }

    /// Ends a search on pose `q` (the next one may skip its first FK).
    pub(crate) fn finish(&mut self, q: &[f64]) {
        self.world_q.clear();
        self.world_q.extend_from_slice(q);
    }

    /// The workspace for `problem`, made anew when the goal layout, locks or rig changed.
    /// Returns whether it was made anew.
    pub(crate) fn ensure(slot: &mut Option<JacobianWorkspace>, problem: &Problem) -> bool {
        if slot.as_ref().is_some_and(|w| w.matches(problem)) {
            return false;
        }
        *slot = Some(JacobianWorkspace::new(problem));
        true
    }
}

/// The whole `search` of a direction method: validates the input, makes (or reuses) the
/// workspace in `slot`, and runs [`search_along_directions`] with `direction`.
pub(crate) fn run_direction_method(
    slot: &mut Option<JacobianWorkspace>,
    problem: &Problem,
    q: &mut [f64],
    how: DirectionSearch,
    orientation_weight: f64,
    direction: impl FnMut(&mut JacobianWorkspace) -> bool,
) -> Result<StepReport, super::IkError> {
    problem.validate(q)?;
    JacobianWorkspace::ensure(slot, problem);
    let Some(ws) = slot.as_mut() else {
        unreachable!("workspace was just created")
    };
    Ok(search_along_directions(
        ws,
        problem,
        q,
        how,
        orientation_weight,
        direction,
    ))
}

/// Budget and stopping rules of [`search_along_directions`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct DirectionSearch {
    pub max_iterations: usize,
    pub mode: SearchMode,
    /// Largest change of any pose entry in one iteration.
    pub max_step: f64,
    /// Halvings of a step that does not lower the cost, before giving up.
    pub backtracks: usize,
    /// Run the clamping loop: recompute the direction without the limited entries it pushes
    /// out through their bounds.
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
struct Reference {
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
/// only if `direction` reads it), let `direction` fill `ws.dq` (tangent units; return `false`
/// when it has none), clamp it to `max_step`, and halve it until the cost drops (at most
/// `backtracks` times; with a [`NonMonotone`] rule, until it drops below that rule's reference
/// cost). A direction that nowhere lowers the cost ends the search as stalled (the pose is
/// kept; a non-monotone search ends on the best pose it saw), so `step` never makes the pose
/// worse.
pub(crate) fn search_along_directions(
    ws: &mut JacobianWorkspace,
    problem: &Problem,
    q: &mut [f64],
    how: DirectionSearch,
    ow: f64,
    mut direction: impl FnMut(&mut JacobianWorkspace) -> bool,
) -> StepReport {
    let DirectionSearch {
        max_iterations,
        mode,
        max_step,
        backtracks,
        clamping_loop,
        needs_gram,
        rest_bias,
        nonmonotone,
    } = how;
    let opts = LinearizeOptions {
        orientation_weight: ow,
        limit_weighting: false,
        scale_columns: false,
        gram: needs_gram,
    };
    let tol = problem.tolerance;
    // with a rest bias, null-space moves are taken while the goals stay within half the tolerance
    let strict = Tolerance {
        position: 0.5 * tol.position,
        orientation: 0.5 * tol.orientation,
    };
    let (mut report, work) = ws.begin(problem, q, ow);
    let relax = rest_bias && report.converged && ws.plan.cols() > 0 && ws.plan.rows() > 0;
    if !work && !relax {
        return report;
    }
    let mut progress = Progress::new(report.residual.cost);
    let mut res = report.residual;
    let mut creeping = 0;
    // A budgeted step (the per-frame chase, `track`) is monotone: it must settle where a goal
    // is out of reach, where a non-monotone search keeps trading tiny rises for tinier falls
    // and creeps on for hundreds of frames.
    let budgeted = matches!(mode, SearchMode::Budget);
    let rule = if budgeted || problem.layered() || rest_bias || !nonmonotone.active() {
        NonMonotone::Off
    } else {
        nonmonotone
    };
    let relaxed = rule != NonMonotone::Off;
    ws.reference.start(rule, res.cost);
    let mut best = res;
    if relaxed {
        ws.best_q.clear();
        ws.best_q.extend_from_slice(q);
    }
    while report.iterations < max_iterations {
        report.iterations += 1;
        ws.linearize(problem, q, &opts);
        ws.clear_fallbacks();
        if !direction(ws) {
            report.stalled = !res.within(&tol);
            break;
        }
        // The clamping loop (Baerlocher & Boulic 2004): a limited entry at its bound that the
        // step would push further out is frozen and the direction computed again without it,
        // so that the other joints make up for it instead of the projection bending the step.
        // Each round freezes a column that was not frozen, so it ends within n rounds.
        if clamping_loop {
            let mut ok = true;
            while ok && ws.freeze_pushed_out(q) {
                if needs_gram {
                    ws.update_gram();
                }
                ws.clear_fallbacks();
                ok = direction(ws);
            }
            if !ok {
                report.stalled = !res.within(&tol);
                break;
            }
        }
        let mut biggest = ws.dq.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if !biggest.is_finite() || biggest == 0.0 {
            report.stalled = !res.within(&tol);
            break;
        }
        if biggest > max_step {
            let s = max_step / biggest;
            ws.dq.iter_mut().for_each(|v| *v *= s);
            biggest = max_step;
        }
        let mut t = 1.0;
        let mut accepted = false;
        let rest_now = if rest_bias { ws.rest_distance(q) } else { 0.0 };
        let mut fallbacks = std::mem::take(&mut ws.fallback);
        let mut next_fallback = 0;
        let mut judge: Option<u8> = None;
        let greedy = problem.layered() || rest_bias;
        // On layered problems the levels above the lowest take their whole step while only the
        // lowest level's share is backtracked: scaling the whole step would scale away the
        // repair of a level met only just, holding it at the edge of its tolerance while the
        // lower level's curved step crawls along that edge.
        let mut split = match fallbacks.first() {
            Some(upper) if greedy && upper.below.is_some() => {
                let mut base = ws.fallback_buffer();
                base.extend_from_slice(&upper.dq);
                let big = base.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                if big > max_step {
                    base.iter_mut().for_each(|v| *v *= max_step / big);
                }
                let mut full = ws.fallback_buffer();
                full.extend_from_slice(&ws.dq);
                Some((base, full))
            }
            _ => None,
        };
        let try_at = |ws: &mut JacobianWorkspace,
                      q: &[f64],
                      split: &Option<(Vec<f64>, Vec<f64>)>,
                      t: f64| match split {
            Some((base, full)) => {
                for ((d, b), f) in ws.dq.iter_mut().zip(base).zip(full) {
                    *d = b + t * (f - b);
                }
                ws.retract(q, 1.0);
            }
            None => ws.retract(q, t),
        };
        loop {
            for _ in 0..=backtracks {
                try_at(ws, q, &split, t);
                let trial = ws.evaluate_trial(problem, ow);
                let better = match judge {
                    Some(below) => trial.raw_better_than(&res, below),
                    None if relaxed => trial.cost < ws.reference.cost(res.cost),
                    None => {
                        trial.better_than(&res, &tol)
                            || (rest_bias
                                && res.within(&tol)
                                && trial.within(&strict)
                                && ws.rest_distance(&ws.q_trial) < rest_now)
                    }
                };
                if better {
                    // On layered problems a lower level's Gauss–Newton step can overshoot far
                    // (its residual stays large at the optimum, which the linear model
                    // ignores): keep halving while that still improves.
                    let mut kept = trial;
                    if greedy {
                        for _ in 0..backtracks {
                            try_at(ws, q, &split, 0.5 * t);
                            let half = ws.evaluate_trial(problem, ow);
                            let improves = match judge {
                                Some(below) => half.raw_better_than(&kept, below),
                                None => half.better_than(&kept, &tol),
                            };
                            if !improves {
                                // back to the better trial (re-evaluated: FK buffers moved on)
                                try_at(ws, q, &split, t);
                                kept = ws.evaluate_trial(problem, ow);
                                break;
                            }
                            t *= 0.5;
                            kept = half;
                        }
                    }
                    ws.accept(q);
                    if relaxed {
                        ws.reference.accepted(res.cost, kept.cost);
                        if kept.cost < best.cost {
                            best = kept;
                            ws.best_q.clear();
                            ws.best_q.extend_from_slice(q);
                        }
                    }
                    res = kept;
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if accepted || next_fallback >= fallbacks.len() {
                break;
            }
            // a lower level's curvature spoilt the step: drop that level and try again
            if let Some((base, full)) = split.take() {
                ws.recycle(base);
                ws.recycle(full);
            }
            std::mem::swap(&mut ws.dq, &mut fallbacks[next_fallback].dq);
            judge = fallbacks[next_fallback].below;
            next_fallback += 1;
            biggest = ws.dq.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !biggest.is_finite() || biggest == 0.0 {
                break;
            }
            if biggest > max_step {
                let s = max_step / biggest;
                ws.dq.iter_mut().for_each(|v| *v *= s);
                biggest = max_step;
            }
            t = 1.0;
        }
        if let Some((base, full)) = split.take() {
            ws.recycle(base);
            ws.recycle(full);
        }
        ws.fallback = fallbacks;
        if !accepted {
            // nothing lowers the cost (or, on the goals, the distance to rest): settled
            report.stalled = !res.within(&tol);
            break;
        }
        // On layered problems a lower level can creep on by tiny steps for a long time (a
        // joint limit it runs into spoils every larger step): five of them in a row and it has
        // settled.
        if greedy && judge.is_none() {
            if t * biggest < 1e-4 {
                creeping += 1;
            } else {
                creeping = 0;
            }
            if creeping >= 5 {
                report.stalled = !res.within(&tol);
                break;
            }
        }
        if res.within(&tol) && (!rest_bias || t * biggest < 1e-7) {
            report.converged = true;
            break;
        }
        if progress.stalled(&res, &tol, mode) {
            report.stalled = !res.within(&tol);
            break;
        }
    }
    if relaxed && !res.within(&tol) && best.cost < res.cost {
        // a non-monotone search ends on the best pose it saw, unless it ends within the
        // tolerance (the cost weighs position against orientation errors while the tolerance
        // bounds each, so a pose of higher cost can be within it; every accepted pose costs
        // less than the start anyway). Its transforms are recomputed by the next search.
        q.copy_from_slice(&ws.best_q);
        res = best;
        ws.world_valid = false;
    }
    report.converged = res.within(&tol);
    ws.finish(q);
    report.residual = res;
    report
}

impl JacobianWorkspace {
    /// Zeroes the column of every limited entry that sits at a bound and that `dq` moves
    /// outwards (and whose column is not zero already); `true` if there was one.
    pub(crate) fn freeze_pushed_out(&mut self, q: &[f64]) -> bool {
        let mut any = false;
        for (c, dof, l) in bounded_scalars(&self.cols) {
            let d = self.dq[c];
            let out = pushed_out(q[dof], d, l);
            if out && self.j.column(c).iter().any(|v| *v != 0.0) {
                self.j.column_mut(c).fill(0.0);
                any = true;
            }
        }
        any
    }

    /// The steepest-descent direction `Jᵀe` (of the conditioned Jacobian) into `dq`.
    pub(crate) fn gradient_into_dq(&mut self) {
        let m = self.plan.rows();
        for (c, col) in self.j.as_slice().chunks_exact(m).enumerate() {
            self.dq[c] = col.iter().zip(&self.e).map(|(a, b)| a * b).sum();
        }
    }

    /// `J v` (m entries) for a column-space vector `v` (n entries) into `jdq`.
    pub(crate) fn j_times(&mut self, v: &[f64]) {
        let m = self.plan.rows();
        self.jdq.iter_mut().for_each(|x| *x = 0.0);
        for (c, col) in self.j.as_slice().chunks_exact(m).enumerate() {
            let d = v[c];
            if d != 0.0 {
                for (o, a) in self.jdq.iter_mut().zip(col) {
                    *o += a * d;
                }
            }
        }
    }

    /// Gradient (per column, conditioned units) at the current pose (a direction is computed
    /// while `q_trial` holds it) of the joint-limit proximity `H = Σ ((q − mid) / half-range)²`
    /// over the limited pins and prisms, and, with `rest_bias`, of `Σ v²` over ball rotation
    /// vectors (pulling them towards rest).
    pub(crate) fn secondary_gradient(&self, rest_bias: bool, out: &mut [f64]) {
        let q = &self.q_trial;
        out.iter_mut().for_each(|x| *x = 0.0);
        for (c, dof, l) in bounded_scalars(&self.cols) {
            let half = 0.5 * (l.hi - l.lo);
            if half > 0.0 {
                out[c] = 2.0 * (q[dof] - 0.5 * (l.hi + l.lo))
                    / (half * half)
                    / self.scale[c].max(1e-300);
            }
        }
        if rest_bias {
            for g in &self.groups {
                for k in 0..3 {
                    out[g.col + k] = 2.0 * q[g.dof + k];
                }
            }
        }
    }
}

/// How [`JacobianWorkspace::prioritized_direction`] inverts each level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PriorityOptions {
    /// Damping of each level's pseudo-inverse: λ² = `max_damping²·(1 − (σ_min/threshold)²)`
    /// while the level's smallest singular value σ_min is below `threshold`, 0 otherwise.
    pub max_damping: f64,
    pub threshold: f64,
    /// Singular values below `cutoff` times the first level's largest count as zero (in the
    /// inverse and in the projector).
    pub cutoff: f64,
    /// Gain of the pull towards the rest pose in the null space of every level (0 = none).
    pub rest_gain: f64,
    /// A level whose cost `½|e_k|²` is below this counts as met (as in
    /// [`Residual::better_than`]): it is held where it is rather than driven further down.
    pub met_below: f64,
}

impl JacobianWorkspace {
    /// The task-priority direction (Siciliano & Slotine 1991, with damped inverses): level by
    /// level, highest first,
    ///
    /// ```text
    ///   Δq ← Δq + (J_k P)⁺ (e_k − J_k Δq),     P ← P − (J_k P)⁺ (J_k P)
    /// ```
    ///
    /// (a level already met takes `e_k = 0`: it is held, so that its remaining error, within
    /// tolerance, does not spend the motions of the levels below),
    /// with `P = I` at the start, so each level only uses the motions that leave the levels
    /// above it unchanged (to first order); then the rest bias `Δq ← Δq + P·g·(rest − q)`. Fills
    /// `dq` (conditioned units); `false` when the Jacobian is not finite.
    pub(crate) fn prioritized_direction(&mut self, opts: &PriorityOptions) -> bool {
        let n = self.plan.cols();
        self.dq.iter_mut().for_each(|v| *v = 0.0);
        if n == 0 {
            return false;
        }
        let mut proj: Option<DMatrix<f64>> = None;
        let mut reference = 0.0f64;
        self.clear_fallbacks();
        let mut prev_rows: Vec<usize> = Vec::new();
        for (level, rows) in self.level_rows.iter().enumerate() {
            if level > 0 {
                // the step of the levels so far, kept as a fallback
                push_unscaled(
                    &mut self.fallback,
                    &mut self.spare,
                    &self.dq,
                    &self.scale,
                    Some(self.level_priority[level]),
                );
            }
            let k = rows.len();
            if k == 0 {
                continue;
            }
            let jk = DMatrix::from_fn(k, n, |r, c| self.j[(rows[r], c)]);
            let dq = DVector::from_column_slice(&self.dq);
            // held below a quarter of the floor at which it counts as met: in between it is
            // still driven down (by a repair step if need be), so it never sits at the edge
            let met =
                0.5 * rows.iter().map(|&r| self.e[r].powi(2)).sum::<f64>() < 0.25 * opts.met_below;
            let ek = DVector::from_fn(k, |r, _| if met { 0.0 } else { self.e[rows[r]] });
            let r = ek - &jk * &dq;
            // A level whose goals all have roots moves only their limbs' joints: its step lives
            // in those columns, in the null space of the levels above restricted to them.
            let cols = self.level_allowed[level].as_deref();
            let jhat = match (cols, &proj) {
                (None, None) => jk,
                (None, Some(p)) => jk * p,
                (Some(ca), _) => {
                    let na = ca.len();
                    let mut ps = DMatrix::<f64>::identity(na, na);
                    if !prev_rows.is_empty() {
                        let b = DMatrix::from_fn(prev_rows.len(), na, |r, c| {
                            self.j[(prev_rows[r], ca[c])]
                        });
                        let Some(bs) = super::svd::svd(&b) else {
                            return false;
                        };
                        let bcut = opts.cutoff.max(1e-12) * reference;
                        for (i, &s) in bs.singular_values.iter().enumerate() {
                            if s > bcut {
                                let w = bs.v_t.row(i).transpose();
                                ps.ger(-1.0, &w, &w, 1.0);
                            }
                        }
                    }
                    DMatrix::from_fn(k, na, |r, c| jk[(r, ca[c])]) * ps
                }
            };
            let Some(svd) = super::svd::svd(&jhat) else {
                return false;
            };
            let (u, vt) = (&svd.u, &svd.v_t);
            let sv = &svd.singular_values;
            let smax = sv.iter().fold(0.0f64, |a, &v| a.max(v));
            if !smax.is_finite() {
                return false;
            }
            if reference == 0.0 {
                reference = smax;
            }
            let cut = opts.cutoff * reference;
            let width = jhat.ncols();
            let smin = if k <= width {
                sv.iter().fold(f64::INFINITY, |a, &v| a.min(v))
            } else {
                0.0
            };
            let lambda2 = if smin >= opts.threshold {
                0.0
            } else {
                opts.max_damping.powi(2) * (1.0 - (smin / opts.threshold).powi(2))
            };
            let p = proj.get_or_insert_with(|| DMatrix::identity(n, n));
            let mut full = DVector::<f64>::zeros(n);
            for (i, &s) in sv.iter().enumerate() {
                if s <= cut {
                    continue;
                }
                let v = vt.row(i);
                match cols {
                    None => full.copy_from(&v.transpose()),
                    Some(ca) => {
                        full.fill(0.0);
                        for (&c, &vv) in ca.iter().zip(v.iter()) {
                            full[c] = vv;
                        }
                    }
                }
                let coef = u.column(i).dot(&r) * s / (s * s + lambda2);
                for (d, &vv) in self.dq.iter_mut().zip(full.iter()) {
                    *d += coef * vv;
                }
                // P ← P − v vᵀ (v lies in the null space of the levels above, the range of P,
                // so P stays a projector)
                p.ger(-1.0, &full, &full, 1.0);
            }
            prev_rows.extend_from_slice(rows);
        }
        if opts.rest_gain > 0.0 {
            push_unscaled(
                &mut self.fallback,
                &mut self.spare,
                &self.dq,
                &self.scale,
                None,
            );
            let mut z = vec![0.0; n];
            self.rest_direction(&mut z);
            z.iter_mut().for_each(|v| *v *= opts.rest_gain);
            match &proj {
                None => {
                    for (d, zz) in self.dq.iter_mut().zip(&z) {
                        *d += zz;
                    }
                }
                Some(p) => {
                    let pz = p * DVector::from_vec(z);
                    for (d, zz) in self.dq.iter_mut().zip(pz.iter()) {
                        *d += zz;
                    }
                }
            }
        }
        for (d, s) in self.dq.iter_mut().zip(&self.scale) {
            *d *= s;
        }
        // lowest level dropped first
        self.fallback.reverse();
        self.dq.iter().all(|v| v.is_finite())
    }

    /// `Σ (q − rest)²` over the unlocked pins, prisms and free translations plus `Σ |v|²` over
    /// the unlocked rotation vectors: what the rest bias lowers.
    pub(crate) fn rest_distance(&self, q: &[f64]) -> f64 {
        let mut d = 0.0;
        for col in &self.cols {
            if let Col::Scalar { dof, .. } | Col::Translation { dof } = *col {
                d += (q[dof] - self.rest[dof]).powi(2);
            }
        }
        for g in &self.groups {
            d += (0..3).map(|k| q[g.dof + k].powi(2)).sum::<f64>();
        }
        d
    }

    /// The step towards the rest pose (per column, conditioned units) from the pose in
    /// `q_trial`: `rest − q` for pins, prisms and free translations, `−v` for a rotation vector
    /// `v` (exactly: `exp(−v)·exp(v)` is the rest orientation).
    pub(crate) fn rest_direction(&self, out: &mut [f64]) {
        let q = &self.q_trial;
        out.iter_mut().for_each(|x| *x = 0.0);
        for (c, col) in self.cols.iter().enumerate() {
            match *col {
                Col::Scalar { dof, .. } | Col::Translation { dof } => {
                    out[c] = (self.rest[dof] - q[dof]) / self.scale[c].max(1e-300);
                }
                Col::Rotation => {}
            }
        }
        for g in &self.groups {
            for k in 0..3 {
                out[g.col + k] = -q[g.dof + k] / self.scale[g.col + k].max(1e-300);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::residual::level_floor;
    use crate::ik::test_kit::planar;
    use crate::kinematics::{Joint, Rig, Trs};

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
                max_iterations: 3,
                mode: SearchMode::Converge,
                max_step: 10.0,
                backtracks: 0,
                clamping_loop: false,
                needs_gram: false,
                rest_bias: false,
                nonmonotone,
            };
            let r = run_direction_method(&mut slot, &problem, &mut q, how, 1.0, |ws| {
                let to = path[k.min(path.len() - 1)];
                k += 1;
                for (d, (t, now)) in ws.dq.iter_mut().zip(to.iter().zip(&ws.q_trial)) {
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
            max_iterations: path.len(),
            mode,
            max_step: 10.0,
            backtracks: 0,
            clamping_loop: false,
            needs_gram: false,
            rest_bias: false,
            nonmonotone: rule,
        };
        let r = run_direction_method(&mut slot, &problem, &mut q, how, 1.0, |ws| {
            ws.dq[0] = path[k.min(path.len() - 1)] - ws.q_trial[0];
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

    /// The fallback directions (here the task-priority step's, one per level above the
    /// lowest, over a long per-frame chase that never settles) reuse the buffers of spent
    /// ones: the pool never holds more than one iteration's worth.
    #[test]
    fn fallback_buffers_are_reused_not_piled_up() {
        let rig = planar(4, 1.0, None);
        // an unreachable tip goal over a lower-level goal for the second joint: the chase
        // keeps iterating (and keeps making fallbacks) for the whole budget
        let goals = [
            Goal::position(4, DVec3::new(9.0, 1.0, 0.0)),
            Goal::position(2, DVec3::new(0.0, 2.0, 0.0)).with_priority(1),
        ];
        let problem = Problem::new(&rig, &goals);
        let mut slot = None;
        let mut q = vec![0.3, -0.2, 0.4, 0.1];
        let mut most = 0;
        for _frame in 0..50 {
            let how = DirectionSearch {
                max_iterations: 8,
                mode: SearchMode::Budget,
                max_step: 0.5,
                backtracks: 16,
                clamping_loop: true,
                needs_gram: true,
                rest_bias: true,
                nonmonotone: NonMonotone::Off,
            };
            let opts = PriorityOptions {
                max_damping: 0.01,
                threshold: 0.01,
                cutoff: 1e-9,
                rest_gain: 0.1,
                met_below: level_floor(&problem.tolerance),
            };
            run_direction_method(&mut slot, &problem, &mut q, how, 1.0, |ws| {
                ws.prioritized_direction(&opts)
            })
            .expect("valid");
            let ws = slot.as_ref().expect("made");
            most = most.max(ws.spare.len() + ws.fallback.len());
        }
        // two levels and the rest bias: at most two fallbacks alive per direction
        assert!(most <= 2, "{most} fallback buffers after 50 frames");
    }
}
