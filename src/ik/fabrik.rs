//! FABRIK — Forward And Backward Reaching Inverse Kinematics (Aristidou & Lasenby 2011), with
//! several end effectors and the project's joint kinds and limits.
//!
//! The chain is the tree of the effectors and their ancestors: its *nodes* are joint origins,
//! its *bones* join a node to its parent. Each node is weighted by the goal weight at or below
//! it.
//!
//! # One iteration
//!
//! 1. **Backward pass** (tips to roots, on positions): an effector node is put on its target;
//!    every other node on the line from where its child was just put towards where the node is
//!    now, at the bone's length. A node with several children — a *sub-base* — (or with a goal
//!    of its own and children) takes the weighted centroid of their proposals (multi-end-effector
//!    FABRIK). Joint constraints enter here as bone constraints: a prism's bone may take any
//!    length its travel allows, a free joint's any length, and a bone that turns rigidly with a
//!    pin keeps its angle to the pin's (current) axis, so the parent goes to the nearest point of
//!    that cone instead of the line.
//! 2. **Forward pass** (roots to tips) **in joint space** — this is the map from positions back
//!    to joint values. The classic forward pass re-anchors the chain at its base and turns each
//!    bone, root first, towards the backward-pass position of its child. Here each joint, root
//!    first, with its ancestors final and FK evaluated down to it, takes the value that lays the
//!    part of the chain it carries (every node below it, weighted) onto the backward-pass
//!    positions in the least-squares sense — a pin the closed-form angle about its axis, a ball
//!    the weighted best-fit rotation (`exp(v) ← exp(δ)·exp(v)`) projected onto its swing cone and
//!    twist range, a prism the least-squares travel along its axis, a free joint the rigid fit:
//!    the per-joint fits of [`super::Ccd`], clamped to the limits — and FK moves on to its
//!    children. For a chain whose last bone hangs from a joint this is the classic step (its
//!    one node is turned onto the target line); higher up, fitting the whole carried part rather
//!    than only the next bone is what lets a pin, or a ball whose twist sets the plane of the
//!    hinge below it, move the way the chain below needs. The fits come from subtree sums
//!    (`Σω`, `Σω x`, `Σω b`, `Σω b xᵀ`) taken once per iteration and carried through the rigid
//!    motion of the ancestors, so an iteration costs `O(nodes)`.
//!
//! After every iteration the pose is an exact FK pose of the rig inside every limit (the
//! positions of the backward pass are only targets). Locked joints never move. The search keeps
//! the best pose seen and returns it — FABRIK is not a descent method; under joint constraints
//! an iteration can raise the cost, so [`SearchMode::Converge`](super::SearchMode::Converge) stops only after
//! [`Fabrik::non_improving`] iterations in a row without a new best — and it extrapolates along
//! the last two iterations when they line up, as [`super::Ccd`] does.
//!
//! # What FABRIK cannot do
//!
//! Orientation goals: FABRIK places joint *positions*; [`Solver::check`] refuses pose goals with
//! [`IkError::Unsupported`].

use glam::{DAffine3, DMat3, DVec3};

use super::chain::{
    effector_ancestors, outer, propose, Fit, JointFrame, Layout, Motion, MovingJoint,
};
use super::frame_rotation::proper_rotation;
use super::residual::{residual_at, Residual};
use super::search::Search;
use super::solver::{Problem, Solver, StepReport};
use super::sweep::{Driver, Sweep};
use super::trial_fk::TrialFk;
use super::IkError;
use crate::kinematics::fk::{eval_joint, forward_subset};
use crate::kinematics::Limits;

const NONE: usize = usize::MAX;

/// Sums over the nodes of a subtree at the start of an iteration (relative to a reference
/// point): `Σω`, `Σω x`, `Σω b`, `Σω b xᵀ` for current positions `x` and backward-pass
/// positions `b`.
#[derive(Clone, Copy, Debug)]
struct Sums {
    w: f64,
    x: DVec3,
    b: DVec3,
    bx: DMat3,
}

impl Default for Sums {
    fn default() -> Self {
        Self {
            w: 0.0,
            x: DVec3::ZERO,
            b: DVec3::ZERO,
            bx: DMat3::ZERO,
        }
    }
}

impl std::ops::AddAssign for Sums {
    fn add_assign(&mut self, o: Sums) {
        self.w += o.w;
        self.x += o.x;
        self.b += o.b;
        self.bx += o.bx;
    }
}

/// Buffers for one goal layout, reused across iterations and calls.
#[derive(Debug)]
struct FabrikWorkspace {
    layout: Layout,
    /// Joints of the chain tree (the effectors and their ancestors), increasing: the first
    /// nodes, and what forward kinematics evaluates.
    nodes: Vec<usize>,
    /// Per node: its joint, and its point in that joint's frame (zero but for the tip nodes
    /// after `nodes`: a goal's point off its effector's origin, carried rigidly by it).
    node_joint: Vec<usize>,
    node_local: Vec<DVec3>,
    /// Per node: its parent node (`NONE` for a root).
    parent: Vec<usize>,
    /// Children of node `k`: `children[child_start[k]..child_start[k + 1]]`.
    child_start: Vec<usize>,
    children: Vec<usize>,
    /// Goals on node `k`: `node_goals[goal_start[k]..goal_start[k + 1]]`.
    goal_start: Vec<usize>,
    node_goals: Vec<usize>,
    /// Per node: the joint's motion when it moves in IK.
    moving: Vec<Option<MovingJoint>>,
    /// Per node: bone kind towards the parent, for the length a bone may take.
    bone: Vec<Bone>,
    /// Per node: the pin that turns the bone from the parent to this node rigidly (which keeps
    /// the bone at a fixed angle to that pin's axis).
    hinge: Vec<Option<Hinge>>,
    /// Per node: goal weight at or below it (per call).
    weight: Vec<f64>,
    /// Per node: backward-pass position.
    back: Vec<DVec3>,
    /// Per node: sums over its subtree (per iteration).
    sums: Vec<Sums>,
    /// Per node: its world transform at the start of the iteration.
    old: Vec<DAffine3>,
    /// Lengths below this count as zero (a tiny fraction of the chain's size).
    tiny: f64,
    /// The pose's world transforms and frames, and a trial's.
    fk: TrialFk,
}

/// A pin that turns a bone rigidly.
#[derive(Clone, Copy, Debug)]
struct Hinge {
    node: usize,
    /// Axis in the pin's joint frame.
    axis: DVec3,
    /// Similarity of that frame.
    similar: Option<(f64, f64)>,
}

/// How far a node may sit from its parent.
#[derive(Clone, Copy, Debug)]
enum Bone {
    /// A rigid offset: the current length.
    Rigid,
    /// A prism: `|t + a d|` for `d` in the limits (`dof` = the prism's entry).
    Prism {
        axis: DVec3,
        dof: usize,
        limits: Option<Limits>,
    },
    /// A free joint: any length.
    Free,
}

impl FabrikWorkspace {
    fn new(problem: &Problem) -> Self {
        let rig = problem.rig;
        let nodes = effector_ancestors(rig, problem.goals);
        let mut node_of = vec![NONE; rig.len()];
        for (k, &j) in nodes.iter().enumerate() {
            node_of[j] = k;
        }
        // a node per joint, then a tip node for each goal on a point off its joint's origin
        let mut node_joint = nodes.clone();
        let mut node_local = vec![DVec3::ZERO; nodes.len()];
        let mut parent: Vec<usize> = nodes
            .iter()
            .map(|&j| rig.joint(j).parent.map_or(NONE, |p| node_of[p]))
            .collect();
        let goal_node: Vec<usize> = problem
            .goals
            .iter()
            .map(|g| {
                if g.point == DVec3::ZERO {
                    node_of[g.effector]
                } else {
                    node_joint.push(g.effector);
                    node_local.push(g.point);
                    parent.push(node_of[g.effector]);
                    node_joint.len() - 1
                }
            })
            .collect();
        let n = node_joint.len();
        let mut child_start = vec![0; n + 1];
        let mut children = Vec::new();
        let mut goal_start = vec![0; n + 1];
        let mut node_goals = Vec::new();
        for k in 0..n {
            children.extend((k + 1..n).filter(|&c| parent[c] == k));
            child_start[k + 1] = children.len();
            node_goals.extend((0..problem.goals.len()).filter(|&g| goal_node[g] == k));
            goal_start[k + 1] = node_goals.len();
        }
        // a joint moves when it is on some goal's chain
        let on_chains = problem.on_chains();
        let moving: Vec<Option<MovingJoint>> = (0..n)
            .map(|k| {
                (k < nodes.len() && on_chains[nodes[k]])
                    .then(|| MovingJoint::new(problem, nodes[k]))
                    .flatten()
            })
            .collect();
        let bone: Vec<Bone> = node_joint
            .iter()
            .zip(&moving)
            .map(|(&j, m)| match m.map(|m| m.motion) {
                Some(Motion::Prism { axis, limits }) => Bone::Prism {
                    axis,
                    dof: rig.dof_range(j).start,
                    limits,
                },
                Some(Motion::Free) => Bone::Free,
                _ => Bone::Rigid,
            })
            .collect();
        let hinge = hinges(&parent, &bone, &moving);
        let size: f64 = nodes
            .iter()
            .map(|&j| rig.joint(j).rest.translation.length())
            .sum::<f64>()
            + node_local.iter().map(|p| p.length()).sum::<f64>();
        Self {
            layout: Layout::new(problem),
            parent,
            child_start,
            children,
            goal_start,
            node_goals,
            moving,
            bone,
            hinge,
            weight: vec![0.0; n],
            back: vec![DVec3::ZERO; n],
            sums: vec![Sums::default(); n],
            old: vec![DAffine3::IDENTITY; n],
            tiny: 1e-9 * size.max(1e-300),
            fk: TrialFk::new(rig.len()),
            nodes,
            node_joint,
            node_local,
        }
    }

    /// Where node `k` is now.
    fn pos(&self, k: usize) -> DVec3 {
        self.fk.world[self.node_joint[k]].transform_point3(self.node_local[k])
    }

    fn children(&self, k: usize) -> std::ops::Range<usize> {
        self.child_start[k]..self.child_start[k + 1]
    }

    /// Goal weight at or below every node.
    fn weigh(&mut self, problem: &Problem) {
        for k in (0..self.node_joint.len()).rev() {
            let own: f64 = self.node_goals[self.goal_start[k]..self.goal_start[k + 1]]
                .iter()
                .map(|&g| problem.goals[g].weight)
                .sum();
            let below: f64 = self.children[self.children(k)]
                .iter()
                .map(|&c| self.weight[c])
                .sum();
            self.weight[k] = own + below;
        }
    }

    /// The range of lengths the bone from node `c`'s parent to `c` may take.
    fn bone_range(&self, c: usize, q: &[f64]) -> (f64, f64) {
        let jc = self.node_joint[c];
        let pc = self.pos(c);
        let pp = self.pos(self.parent[c]);
        match self.bone[c] {
            Bone::Rigid => {
                let l = (pc - pp).length();
                (l, l)
            }
            Bone::Free => (0.0, f64::INFINITY),
            Bone::Prism { axis, dof, limits } => {
                let a = self.fk.frames[jc] * axis;
                let t = pc - a * q[dof] - pp;
                let aa = a.length_squared();
                if aa <= 0.0 || !aa.is_finite() {
                    let l = t.length();
                    return (l, l);
                }
                let at = |d: f64| (t + a * d).length();
                let dmin = -t.dot(a) / aa;
                match limits {
                    Some(l) => (at(l.clamp(dmin)), at(l.lo).max(at(l.hi))),
                    None => (at(dmin), f64::INFINITY),
                }
            }
        }
    }

    /// Backward pass: `back` for every node, from the goals towards the roots.
    fn backward(&mut self, problem: &Problem, q: &[f64]) {
        for k in (0..self.node_joint.len()).rev() {
            let pk = self.pos(k);
            let mut sum = DVec3::ZERO;
            let mut wsum = 0.0;
            for &g in &self.node_goals[self.goal_start[k]..self.goal_start[k + 1]] {
                let goal = &problem.goals[g];
                sum += goal.position * goal.weight;
                wsum += goal.weight;
            }
            for i in self.children(k) {
                let c = self.children[i];
                let bc = self.back[c];
                let (lo, hi) = self.bone_range(c, q);
                let dir = pk - bc;
                let dist = dir.length();
                let len = dist.clamp(lo, hi);
                let pc = self.pos(c);
                let proposal = if let Some(h) = self.hinge[c] {
                    // the bone keeps its angle to the pin's axis u: b·u = const, |b| = len;
                    // the parent goes to the nearest such place
                    let u = (proper_rotation(self.fk.frames[self.node_joint[h.node]], h.similar)
                        * h.axis)
                        .normalize_or_zero();
                    let bone = pc - pk;
                    let along = bone.dot(u);
                    let across = (len * len - along * along).max(0.0).sqrt();
                    let v = bc - pk;
                    let mut w = v - u * u.dot(v);
                    if w.length_squared() <= self.tiny * self.tiny {
                        w = bone - u * along;
                    }
                    bc - u * along - w.normalize_or_zero() * across
                } else if dist > self.tiny {
                    bc + dir * (len / dist)
                } else {
                    // on top of the child's new place: keep the bone's current direction
                    bc + (pk - pc).normalize_or_zero() * len
                };
                let w = self.weight[c];
                sum += proposal * w;
                wsum += w;
            }
            self.back[k] = if wsum > 0.0 { sum / wsum } else { pk };
        }
    }

    /// Subtree sums of the current and backward-pass positions, relative to `origin`.
    fn sum_subtrees(&mut self, origin: DVec3) {
        for k in 0..self.node_joint.len() {
            self.old[k] = self.fk.world[self.node_joint[k]];
            let x = self.pos(k) - origin;
            let b = self.back[k] - origin;
            let wk = self.weight[k];
            self.sums[k] = Sums {
                w: wk,
                x: x * wk,
                b: b * wk,
                bx: outer(b * wk, x),
            };
        }
        for k in (0..self.node_joint.len()).rev() {
            let p = self.parent[k];
            if p != NONE {
                let s = self.sums[k];
                self.sums[p] += s;
            }
        }
    }

    /// Forward pass in joint space, every moving joint laying the nodes it carries onto their
    /// backward-pass positions; returns whether any joint moved.
    fn forward(&mut self, problem: &Problem, q: &mut [f64], origin: DVec3) -> bool {
        let rig = problem.rig;
        let mut moved = false;
        let mut old = [0.0; 6];
        let mut new = [0.0; 6];
        for k in 0..self.nodes.len() {
            let j = self.nodes[k];
            eval_joint(rig, j, q, &mut self.fk.world, &mut self.fk.frames);
            let Some(mj) = self.moving[k] else { continue };
            let pre = self.fk.world[j];
            let fit = carried_fit(&self.sums[k], pre * self.old[k].inverse(), origin, pre);
            let jf = JointFrame::new(self.fk.frames[j], mj.similar);
            let n = mj.len();
            old[..n].copy_from_slice(&q[mj.dof..mj.dof + n]);
            let Some(delta) = propose(&mj, &fit, &old[..n], &jf) else {
                continue;
            };
            delta.apply(&mj.motion, &old[..n], 1.0, &mut new[..n]);
            if new[..n] != old[..n] && new[..n].iter().all(|v| v.is_finite()) {
                q[mj.dof..mj.dof + n].copy_from_slice(&new[..n]);
                eval_joint(rig, j, q, &mut self.fk.world, &mut self.fk.frames);
                moved = true;
            }
        }
        moved
    }
}

/// Per node `c`: the pin that turns the bone `parent(c) → c` rigidly — the nearest pin at or
/// above the parent when only prisms, fixed or locked joints lie in between (and `c`'s origin
/// is rigid in its parent's frame).
fn hinges(parent: &[usize], bone: &[Bone], moving: &[Option<MovingJoint>]) -> Vec<Option<Hinge>> {
    (0..parent.len())
        .map(|c| {
            if parent[c] == NONE || matches!(bone[c], Bone::Prism { .. } | Bone::Free) {
                return None;
            }
            let mut x = parent[c];
            loop {
                match moving[x].map(|m| m.motion) {
                    Some(Motion::Pin { axis, .. }) => {
                        return moving[x].map(|m| Hinge {
                            node: x,
                            axis,
                            similar: m.similar,
                        });
                    }
                    Some(Motion::Ball { .. } | Motion::Free) => return None,
                    Some(Motion::Prism { .. }) | None => {
                        if parent[x] == NONE {
                            return None;
                        }
                        x = parent[x];
                    }
                }
            }
        })
        .collect()
}

/// The fit of the nodes of a subtree (sums `s`, relative to `origin`) onto their backward-pass
/// positions for a joint whose transform is now `joint`, after the subtree has moved rigidly by
/// `moved_by` (in world coordinates) since the sums were taken.
fn carried_fit(s: &Sums, moved_by: DAffine3, origin: DVec3, joint: DAffine3) -> Fit {
    // x_now = A x_then + t, relative to `origin`
    let a = moved_by.matrix3;
    let t = a * origin + moved_by.translation - origin;
    let o = joint.translation - origin;
    let sx = a * s.x + t * s.w;
    // Σω (b − o)(x − o)ᵀ = Σω b xᵀ − (Σω b) oᵀ − o (Σω x)ᵀ + Σω o oᵀ
    let sbx = s.bx * a.transpose() + outer(s.b, t);
    let m = sbx - outer(s.b, o) - outer(o, sx) + outer(o * s.w, o);
    Fit::from_sums(m, s.w, sx - o * s.w, s.b - o * s.w)
}

impl Sweep for FabrikWorkspace {
    fn sweep(&mut self, problem: &Problem, q: &mut [f64]) -> (Residual, bool) {
        self.backward(problem, q);
        let origin = self.fk.world[self.nodes[0]].translation;
        self.sum_subtrees(origin);
        let moved = self.forward(problem, q, origin);
        (residual_at(problem, &self.fk.world, 1.0), moved)
    }

    fn evaluate_trial(&mut self, problem: &Problem, q: &[f64]) -> Residual {
        forward_subset(
            problem.rig,
            q,
            &self.nodes,
            &mut self.fk.world_trial,
            &mut self.fk.frames_trial,
        );
        residual_at(problem, &self.fk.world_trial, 1.0)
    }

    fn accept_trial(&mut self) {
        self.fk.accept();
    }
}

/// FABRIK with several effectors and joint constraints (see the module docs). Position goals
/// only: [`Solver::check`] refuses pose goals.
#[derive(Debug)]
pub struct Fabrik {
    /// In [`SearchMode::Converge`](super::SearchMode::Converge) and [`SearchMode::Patience`](super::SearchMode::Patience): stop after this many
    /// iterations in a row without a new best pose (FABRIK's cost is not monotone under joint
    /// constraints, so one bad iteration is not yet a stall).
    pub non_improving: usize,
    /// Extrapolate along the last two iterations when their steps line up and shrink (on by
    /// default; see [`super::Ccd`]).
    pub extrapolate: bool,
    ws: Option<FabrikWorkspace>,
    driver: Driver,
}

impl Default for Fabrik {
    fn default() -> Self {
        Self::new()
    }
}

impl Fabrik {
    /// A FABRIK solver with the default settings.
    #[must_use]
    pub fn new() -> Self {
        Self {
            non_improving: 10,
            extrapolate: true,
            ws: None,
            driver: Driver::default(),
        }
    }
}

impl Solver for Fabrik {
    fn method(&self) -> super::Method {
        super::Method::Fabrik
    }

    /// Nothing to forget: FABRIK keeps no state between calls besides caches.
    fn reset(&mut self) {}

    /// FABRIK converges linearly and not monotonically: a restarted search gets 20 iterations
    /// to halve its cost.
    fn patience(&self) -> usize {
        20
    }

    /// Refuses pose goals (FABRIK places positions and has no handle on orientations) and goals
    /// on several priority levels (no null space to keep them apart), and mimic followers on a
    /// goal's chain (FABRIK fits one joint at a time).
    fn check(&self, problem: &Problem) -> Result<(), IkError> {
        super::solver::refuse_layered("fabrik", problem)?;
        super::solver::refuse_mimic("fabrik", problem)?;
        match problem
            .goals
            .iter()
            .enumerate()
            .find(|(_, g)| g.orientation.is_some())
        {
            Some((i, g)) => Err(IkError::Unsupported {
                solver: "fabrik",
                reason: format!(
                    "goal {i} (effector '{}') is a pose goal, and FABRIK places joint positions \
                     only, so it cannot honour orientations (use position goals, or the ccd or \
                     lm solver)",
                    problem
                        .rig
                        .joints()
                        .get(g.effector)
                        .map_or("?", |j| j.name.as_str())
                ),
            }),
            None => Ok(()),
        }
    }

    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        search: Search<'_>,
    ) -> Result<StepReport, IkError> {
        problem.validate(q)?;
        self.check(problem)?;
        if !self.ws.as_ref().is_some_and(|w| w.layout.matches(problem)) {
            self.ws = Some(FabrikWorkspace::new(problem));
        }
        let Some(ws) = self.ws.as_mut() else {
            unreachable!("workspace was just created")
        };
        super::limits::project(problem.rig, q);
        if !ws.fk.holds(q) {
            forward_subset(
                problem.rig,
                q,
                &ws.nodes,
                &mut ws.fk.world,
                &mut ws.fk.frames,
            );
            ws.fk.remember(q, true);
        }
        let start = residual_at(problem, &ws.fk.world, 1.0);
        if ws.moving.iter().all(Option::is_none) {
            let converged = start.within(&problem.tolerance);
            return Ok(StepReport {
                iterations: 0,
                residual: start,
                converged,
                stalled: !converged,
            });
        }
        ws.weigh(problem);
        self.driver.non_improving = self.non_improving.max(1);
        self.driver.extrapolate = self.extrapolate;
        let (report, current) = self.driver.search_loop(problem, ws, q, start, search);
        ws.fk.remember(q, current);
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::test_kit::*;
    use crate::ik::{self, limits, Goal, SolveOptions};
    use crate::kinematics::{BallLimits, Joint, JointKind, Rig, Trs};
    use glam::DQuat;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    #[test]
    fn rejects_pose_goals() {
        let rig = planar(3, 0.5, None);
        let goals = [
            Goal::position(2, DVec3::new(0.5, 0.5, 0.0)),
            Goal::pose(3, DVec3::new(1.0, 0.2, 0.0), DQuat::IDENTITY),
        ];
        let p = Problem::new(&rig, &goals);
        let mut q = vec![0.0; 3];
        for err in [
            Fabrik::default().check(&p).expect_err("pose goal"),
            ik::step(FABRIK.solver().as_mut(), &p, &mut q, 4).expect_err("pose goal"),
            ik::solve(
                FABRIK.solver().as_mut(),
                &p,
                &mut q,
                &SolveOptions::default(),
            )
            .expect_err("pose goal"),
            Fabrik::default()
                .search(&p, &mut q, Search::budget(4))
                .expect_err("pose goal"),
        ] {
            let IkError::Unsupported { solver, reason } = &err else {
                panic!("{err:?}")
            };
            assert_eq!(*solver, "fabrik");
            assert!(
                reason.contains("goal 1") && reason.contains("'tip'"),
                "{reason}"
            );
            assert!(!err.to_string().contains('\n'));
        }
        assert_eq!(q, vec![0.0; 3]);
        // position goals only: fine
        assert!(Fabrik::default()
            .check(&Problem::new(&rig, &goals[..1]))
            .is_ok());
    }

    /// The fit from carried subtree sums equals the fit computed point by point.
    #[test]
    fn carried_sums_match_a_direct_fit() {
        let mut rng = SmallRng::seed_from_u64(3);
        for _ in 0..100 {
            let origin = unit(&mut rng) * 3.0;
            let moved_by = DAffine3::from_rotation_translation(
                DQuat::from_scaled_axis(unit(&mut rng) * rng.random_range(0.0..3.0)),
                unit(&mut rng) * rng.random_range(0.0..2.0),
            );
            let joint = DAffine3::from_translation(unit(&mut rng) * 2.0);
            let mut sums = Sums::default();
            let mut direct = Fit::default();
            let o = joint.translation;
            for _ in 0..rng.random_range(1..8) {
                let (x, b, w) = (
                    unit(&mut rng) * 2.0,
                    unit(&mut rng) * 2.0,
                    rng.random_range(0.1..3.0),
                );
                sums += Sums {
                    w,
                    x: (x - origin) * w,
                    b: (b - origin) * w,
                    bx: outer((b - origin) * w, x - origin),
                };
                direct.point(moved_by.transform_point3(x) - o, b - o, w);
            }
            let carried = carried_fit(&sums, moved_by, origin, joint);
            let (m1, w1, sa1, sb1) = carried.sums();
            let (m2, w2, sa2, sb2) = direct.sums();
            assert!((m1 - m2).to_cols_array().iter().all(|v| v.abs() < 1e-10));
            assert!((w1 - w2).abs() < 1e-12);
            assert!((sa1 - sa2).length() < 1e-10 && (sb1 - sb2).length() < 1e-10);
        }
    }

    #[test]
    fn every_joint_kind_reaches_its_goal() {
        let one = |kind: JointKind, child: DVec3| {
            Rig::new(vec![
                Joint::new("j", None, Trs::IDENTITY, kind),
                Joint::new(
                    "e",
                    Some(0),
                    at(child.x, child.y, child.z),
                    JointKind::Fixed,
                ),
            ])
            .expect("valid")
        };
        let cases = [
            (
                one(
                    JointKind::Revolute {
                        axis: DVec3::Z,
                        limits: Some(Limits { lo: -1.0, hi: 2.0 }),
                    },
                    DVec3::X,
                ),
                DVec3::new(0.0, 1.0, 0.0),
            ),
            (
                one(
                    JointKind::Prismatic {
                        axis: DVec3::Y,
                        limits: Some(Limits { lo: -1.0, hi: 1.0 }),
                    },
                    DVec3::X,
                ),
                DVec3::new(1.0, 0.7, 0.0),
            ),
            (
                one(
                    JointKind::Ball {
                        limits: BallLimits {
                            swing: Some(2.0),
                            twist: Some(Limits { lo: -0.5, hi: 0.5 }),
                            twist_axis: DVec3::Y,
                        },
                    },
                    DVec3::Y,
                ),
                DVec3::new(0.6, 0.3, 0.2).normalize(),
            ),
            (one(JointKind::Free, DVec3::Y), DVec3::new(2.0, -1.0, 0.5)),
        ];
        for (rig, target) in &cases {
            let goal = [Goal::position(1, *target)];
            let p = Problem::new(rig, &goal);
            let mut q = rig.rest_pose();
            let r = ik::solve(
                FABRIK.solver().as_mut(),
                &p,
                &mut q,
                &SolveOptions::default(),
            )
            .expect("valid");
            assert!(r.converged, "{:?}: {r:?}", rig.joint(0).kind);
            assert!(limits::within_limits(rig, &q, 1e-9));
        }
        // a prism beyond its travel stops at the end of it
        let (rig, _) = &cases[1];
        let goal = [Goal::position(1, DVec3::new(1.0, 3.0, 0.0))];
        let mut q = rig.rest_pose();
        ik::step(
            FABRIK.solver().as_mut(),
            &Problem::new(rig, &goal),
            &mut q,
            3,
        )
        .expect("valid");
        assert_eq!(q, vec![1.0]);
        // the ball's swing cone holds a goal outside it off
        let (rig, _) = &cases[2];
        let goal = [Goal::position(1, -DVec3::Y)];
        let mut q = rig.rest_pose();
        ik::step(
            FABRIK.solver().as_mut(),
            &Problem::new(rig, &goal),
            &mut q,
            10,
        )
        .expect("valid");
        assert!(limits::within_limits(rig, &q, 1e-9));
        assert!(DVec3::from_slice(&q).length() > 1.0);
    }

    #[test]
    fn steps_without_extrapolation_are_monotone_finite_and_within_limits() {
        steps_are_monotone_finite_within_limits(FABRIK.plain, 0.0, 0x4cab);
    }

    #[test]
    fn unreachable_goals_settle_without_extrapolation() {
        unreachable_goals_settle(FABRIK.plain, 0.0, 79);
    }

    #[test]
    fn reuses_its_buffers() {
        let rig = planar(5, 0.3, None);
        let mut solver = Fabrik::default();
        let mut q = vec![0.2; 5];
        let mut goal = [Goal::position(5, DVec3::new(0.5, 0.9, 0.0))];
        ik::step(&mut solver, &Problem::new(&rig, &goal), &mut q, 4).expect("valid");
        let ptr = |s: &Fabrik| {
            s.ws.as_ref().map(|w| {
                let mut v = [w.fk.world.as_ptr(), w.fk.world_trial.as_ptr()];
                v.sort();
                (v, w.sums.as_ptr(), w.back.as_ptr())
            })
        };
        let before = ptr(&solver);
        for i in 0..20 {
            goal[0].position.x = 0.5 + 0.01 * f64::from(i);
            ik::step(&mut solver, &Problem::new(&rig, &goal), &mut q, 4).expect("valid");
        }
        assert_eq!(ptr(&solver), before);
    }
}
