//! The buffers of one goal layout ([`JacobianWorkspace`]): which pose entries the Jacobian's
//! columns move, the rows of each priority level, the matrices and vectors every iteration
//! reuses, and the start and end of a search on them.

use glam::DVec3;
use nalgebra::{DMatrix, DVector};

use super::linearize::weighted_residual;
use super::search_loop::Reference;
use crate::ik::goal::Goal;
use crate::ik::solver::{Problem, StepReport};
use crate::ik::trial_fk::TrialFk;
use crate::kinematics::fk::forward_subset;
use crate::kinematics::{BallLimits, EffectorRows, JacobianPlan, JointKind, Limits, Rig};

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
    /// What the problem's rows are: the layout of J for these goals on this rig.
    pub(crate) layout: Layout,
    /// The forward kinematics of the current pose and of a trial one.
    pub(crate) fk: TrialFk,
    /// J, its Gram matrix, the error and the step.
    pub(crate) sys: LinearSystem,
    /// Directions to try, in order, when no fraction of `dq` is accepted (the task-priority
    /// step leaves here the step of every level but the lowest, then of every level but the two
    /// lowest, …: a lower level's second-order effect must not stall a higher one).
    pub(crate) fallback: Vec<Fallback>,
    /// The buffers of spent fallbacks, for the next ones (no allocation per iteration).
    pub(super) spare: Vec<Vec<f64>>,
    /// A non-monotone search's reference cost.
    pub(super) reference: Reference,
    /// A non-monotone search's best pose so far.
    pub(super) best_q: Vec<f64>,
}

/// The layout of a problem's rows and columns: which goals, of which priorities and chains,
/// on which rig, with which joints locked (a workspace is reused while it matches).
#[derive(Debug)]
pub(crate) struct Layout {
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
}

/// The linear system of one iteration: J, its Gram matrix and the solve's buffers, the error
/// (and a trial pose's), and the step.
#[derive(Debug)]
pub(crate) struct LinearSystem {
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
}

/// An empty buffer from `spare` (a new one when it has none).
pub(super) fn take_buffer(spare: &mut Vec<Vec<f64>>) -> Vec<f64> {
    let mut v = spare.pop().unwrap_or_default();
    v.clear();
    v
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
        let (cols, groups) = columns(rig, &plan);
        let (m, n) = (plan.rows(), plan.cols());
        let k = m.min(n);
        let priorities: Vec<u8> = problem.goals.iter().map(|g| g.priority).collect();
        let levels = Levels::new(problem, &plan);
        let roots: Vec<Option<usize>> = problem.goals.iter().map(|g| g.root).collect();
        let masked = masked_columns(problem, &plan);
        Self {
            layout: Layout {
                rig_id: rig.id(),
                rows,
                priorities,
                roots,
                masked,
                level_rows: levels.rows,
                level_priority: levels.priority,
                level_allowed: levels.allowed,
                rest: rig.rest_pose(),
                locked,
                cols,
                groups,
                plan,
            },
            fk: TrialFk::new(rig.len()),
            sys: LinearSystem {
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
            },
            fallback: Vec::new(),
            spare: Vec::new(),
            reference: Reference::default(),
            best_q: Vec::new(),
        }
    }

    pub(crate) fn matches(&self, problem: &Problem) -> bool {
        self.layout.rig_id == problem.rig.id()
            && self.layout.rows.len() == problem.goals.len()
            && self
                .layout
                .rows
                .iter()
                .zip(problem.goals)
                .all(|(r, g)| *r == g.rows())
            && self
                .layout
                .priorities
                .iter()
                .zip(problem.goals)
                .all(|(p, g)| *p == g.priority)
            && self
                .layout
                .roots
                .iter()
                .zip(problem.goals)
                .all(|(r, g)| *r == g.root)
            && (0..self.layout.locked.len()).all(|j| self.layout.locked[j] == problem.is_locked(j))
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
        crate::ik::limits::project(problem.rig, q);
        if !self.fk.world_valid || self.fk.world_q.as_slice() != &*q {
            forward_subset(
                problem.rig,
                q,
                self.layout.plan.fk_joints(),
                &mut self.fk.world,
                &mut self.fk.frames,
            );
            self.fk.world_q.clear();
            self.fk.world_q.extend_from_slice(q);
            self.fk.world_valid = true;
        }
        let res = weighted_residual(
            problem,
            &self.layout.plan,
            &self.fk.world,
            orientation_weight,
            &mut self.sys.e,
            &mut self.sys.phi,
        );
        let converged = res.within(&problem.tolerance);
        let nothing = self.layout.plan.cols() == 0 || self.layout.plan.rows() == 0;
        let report = StepReport {
            iterations: 0,
            residual: res,
            converged,
            stalled: !converged && nothing,
        };
        self.fk.q_trial.clear();
        self.fk.q_trial.extend_from_slice(q);
        (report, !converged && !nothing)
    }

    /// Ends a search on pose `q` (the next one may skip its first FK).
    pub(crate) fn finish(&mut self, q: &[f64]) {
        self.fk.world_q.clear();
        self.fk.world_q.extend_from_slice(q);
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

/// The column kinds of `plan`'s columns, and the rotation groups (three columns each) of its
/// ball and free joints.
fn columns(rig: &Rig, plan: &JacobianPlan) -> (Vec<Col>, Vec<RotGroup>) {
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
            // own no entry, so no column is theirs (a follower's motion is in its leader's)
            JointKind::Fixed | JointKind::Mimic { .. } => continue,
        });
    }
    (cols, groups)
}

/// The rows of each priority level, highest first (see [`JacobianWorkspace::level_rows`]).
struct Levels {
    rows: Vec<Vec<usize>>,
    priority: Vec<u8>,
    allowed: Vec<Option<Vec<usize>>>,
}

impl Levels {
    fn new(problem: &Problem, plan: &JacobianPlan) -> Self {
        let rig = problem.rig;
        let priorities: Vec<u8> = problem.goals.iter().map(|g| g.priority).collect();
        let mut level_rows = Vec::new();
        let mut levels: Vec<u8> = priorities.clone();
        levels.sort_unstable();
        levels.dedup();
        let level_priority = levels.clone();
        let mut level_allowed = Vec::new();
        for &level in &levels {
            let roots: Option<Vec<(usize, usize)>> = problem
                .goals
                .iter()
                .filter(|g| g.priority == level)
                .map(|g| g.root.map(|r| (r, g.effector)))
                .collect();
            level_allowed.push(roots.map(|roots| {
                plan.columns()
                    .iter()
                    .enumerate()
                    .filter(|(_, &dof)| roots.iter().any(|&(r, e)| within_chain(rig, r, e, dof)))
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
        Self {
            rows: level_rows,
            priority: level_priority,
            allowed: level_allowed,
        }
    }
}

/// Whether pose entry `dof` moves the chain from `root` down to `effector`: its joint lies
/// below `root`, or it leads a mimic follower that lies on that chain (the leader itself may be
/// anywhere).
fn within_chain(rig: &Rig, root: usize, effector: usize, dof: usize) -> bool {
    rig.joint_of_dof(dof).is_some_and(|j| {
        rig.is_ancestor_or_self(root, j)
            || rig
                .followers(j)
                .iter()
                .any(|&f| rig.is_ancestor_or_self(root, f) && rig.is_ancestor_or_self(f, effector))
    })
}

/// The entries to zero for the goals with a root: `(first row, rows, columns)` with the
/// columns of the joints above the root (a leader of a follower on the chain is not above it).
fn masked_columns(problem: &Problem, plan: &JacobianPlan) -> Vec<(usize, usize, Vec<usize>)> {
    let rig = problem.rig;
    let mut masked = Vec::new();
    for (gi, g) in problem.goals.iter().enumerate() {
        let Some(root) = g.root else { continue };
        let outside: Vec<usize> = plan
            .columns()
            .iter()
            .enumerate()
            .filter(|(_, &dof)| !within_chain(rig, root, g.effector, dof))
            .map(|(c, _)| c)
            .collect();
        if !outside.is_empty() {
            masked.push((plan.row_offset(gi), g.rows().rows(), outside));
        }
    }
    masked
}
