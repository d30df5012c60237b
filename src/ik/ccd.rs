//! Cyclic Coordinate Descent (CCD): one joint at a time, tip to root, each moved to its own
//! best value while every other joint holds still.
//!
//! # One iteration (a sweep)
//!
//! Forward kinematics once; then every unlocked joint that moves an effector, in decreasing
//! index order (every child before its parent, so on a tree each branch is done before the
//! joint it hangs from). For joint `j` with world origin `o` the effectors below it give
//! weighted correspondences — *points* `a = p − o → b = p* − o` (weight `w`) and, for pose
//! goals, *directions*: the effector's frame axes `x, y, z` to the target's (weight `w_d`
//! below) — and the joint takes the motion that minimises `½ Σ ω |W a − b|²` over what it
//! can do:
//!
//! * **pin** — the closed-form optimum about its axis `u`: `Σ ω b·W(δ)a = C + A cos δ + B sin δ`
//!   with `A = tr M − uᵀMu`, `B = ⟨[u]×, M⟩` and `M = Σ ω b aᵀ`, so `δ* = atan2(B, A)`. With
//!   limits the optimum is taken over the allowed range (the same rotation `± 2π` if it fits,
//!   else the better end of the range: the objective only falls with angular distance from
//!   `δ*`).
//! * **prism** — the least-squares translation along its axis `t`: `δ = tᵀΣω(b − a) / (Σω |t|²)`,
//!   clamped to the limits.
//! * **ball** — the weighted best-fit rotation (Wahba's problem: `W = U diag(1, 1, ±1) Vᵀ` from
//!   the SVD of `M`, pulled towards the identity by `10⁻⁷·Σω|a||b|` so that free directions —
//!   the twist about a single effector's line — stay where they are), applied in the joint
//!   frame as `exp(v) ← exp(δ)·exp(v)`, then projected onto the swing cone and twist range with
//!   [`limit_ball`](super::limits::limit_ball).
//! * **free** — the weighted rigid fit (Kabsch about the centroids): rotation as for a ball,
//!   translation to match the centroids.
//!
//! The effectors' positions and frames are carried along rigidly with each joint's motion
//! (`x ← o + M(x − o) + d`), so a sweep costs one FK plus `O(Σ effectors below each joint)`.
//!
//! # Orientation goals
//!
//! A pose goal adds the three frame-axis pairs. `Σᵢ |W eᵢ − tᵢ|² = 4 (1 − cos θ)` for the
//! orientation error θ, so with weight `w_d = w·ow²·θ/(2 sin θ)` (evaluated at the current
//! error, capped at `4·w·ow²`) the per-joint model has the same gradient as the solver's real
//! cost `½ w (|Δp|² + (ow·θ)²)` (`ow` = [`Ccd::orientation_weight`], rig units per radian, as
//! in LM): position and orientation are blended exactly as the cost weighs them.
//!
//! # Guarantees
//!
//! Every candidate joint value is projected onto the joint's limits and kept only if it lowers
//! the real cost of the goals below that joint (a candidate that does not is halved twice
//! before giving up), so a sweep never raises the cost; the search also keeps the best pose
//! seen (evaluated with a fresh FK), returns it, and never returns one worse than the
//! (projected) start. Locked joints never move.
//!
//! # Extrapolation
//!
//! Near a solution CCD converges linearly, and on nearly stretched or folded chains with a
//! rate close to 1 (a two-link arm reaching near the edge of its workspace can take thousands
//! of sweeps). When the steps of the last two sweeps point the same way (cosine > 0.95) and
//! shrink by a ratio `r < 1`, the geometric series they start is summed: the pose
//! `q + d·r/(1 − r)` (at most `1000·d`), projected onto the limits, is tried with one more FK
//! and kept only if it is better than the sweep's own result. It is part of the iteration (a
//! sweep is still one iteration), costs one FK when tried, and can be switched off
//! ([`Ccd::extrapolate`]).
//!
//! # Stopping
//!
//! [`SearchMode::Budget`](super::SearchMode::Budget) runs the whole budget unless the goals are reached — or a sweep moves
//! no joint at all: that pose is a fixed point, and the rest of the budget would repeat it.
//! [`SearchMode::Converge`](super::SearchMode::Converge) also stops at the first sweep that does not lower the cost, and
//! [`SearchMode::Patience`](super::SearchMode::Patience)`(n)` after `n` sweeps that fail to halve it (unless it is within a
//! few tolerances of the goals: the same rule as the Jacobian methods').

use glam::{DMat3, DQuat, DVec3};

use super::chain::{
    effector_ancestors, propose, world_motion, Fit, JointFrame, Layout, MovingJoint,
};
use super::frame_rotation::proper_rotation;
use super::goal::Goal;
use super::residual::{goal_cost, residual_at, Residual};
use super::search::Search;
use super::solver::{Problem, Solver, StepReport};
use super::sweep::{Driver, Sweep, DECREASE_EPS};
use super::trial_fk::TrialFk;
use super::IkError;
use crate::kinematics::fk::forward_subset;
use crate::kinematics::so3;

/// A goal's target, prepared once per call.
#[derive(Clone, Copy, Debug, Default)]
struct Target {
    position: DVec3,
    /// The grabbed point in the effector's frame.
    point: DVec3,
    /// Target frame axes (a rotation matrix) of a pose goal.
    rotation: Option<DMat3>,
    weight: f64,
}

/// An effector carried along through a sweep.
#[derive(Clone, Copy, Debug, Default)]
struct Tracked {
    position: DVec3,
    /// Orientation error (pose goals only).
    angle: f64,
    /// This goal's share of the cost.
    cost: f64,
}

/// The frame of an effector with a pose goal, carried along through a sweep.
#[derive(Clone, Copy, Debug, Default)]
struct Frame {
    /// Linear part of the effector's world transform.
    linear: DMat3,
    /// Its proper rotation.
    rotation: DMat3,
}

/// Buffers for one goal layout, reused across iterations and calls.
#[derive(Debug)]
struct CcdWorkspace {
    layout: Layout,
    fk_joints: Vec<usize>,
    /// Joints to move, tip to root.
    joints: Vec<MovingJoint>,
    /// Goals below `joints[k]`: `below[below_start[k]..below_start[k + 1]]`, each with whether
    /// the joint is on its chain (`moves_for`): a goal whose chain root is below the joint is
    /// carried (and counted in the cost) but does not pull on it.
    below_start: Vec<usize>,
    below: Vec<usize>,
    moves_for: Vec<bool>,
    /// Per goal: `similar_world` of its effector.
    effector_similar: Vec<Option<(f64, f64)>>,
    /// The pose's world transforms and frames, and a trial's.
    fk: TrialFk,
    /// Orientation weight of the current call.
    ow: f64,
    targets: Vec<Target>,
    tracked: Vec<Tracked>,
    trial: Vec<Tracked>,
    /// Per goal: the effector frame (pose goals only).
    frame: Vec<Frame>,
    frame_trial: Vec<Frame>,
}

impl CcdWorkspace {
    fn new(problem: &Problem) -> Self {
        let rig = problem.rig;
        let fk_joints = effector_ancestors(rig, problem.goals);
        let mut joints = Vec::new();
        let mut below_start = vec![0];
        let mut below = Vec::new();
        let mut moves_for = Vec::new();
        for &j in fk_joints.iter().rev() {
            let Some(mj) = MovingJoint::new(problem, j) else {
                continue;
            };
            let on_chain = |g: &Goal| g.root.is_none_or(|r| rig.is_ancestor_or_self(r, j));
            let carried = problem
                .goals
                .iter()
                .enumerate()
                .filter(|(_, g)| rig.is_ancestor_or_self(j, g.effector));
            // a joint on no goal's chain never moves
            if !carried.clone().any(|(_, g)| on_chain(g)) {
                continue;
            }
            joints.push(mj);
            for (k, g) in carried {
                below.push(k);
                moves_for.push(on_chain(g));
            }
            below_start.push(below.len());
        }
        let n = problem.goals.len();
        Self {
            layout: Layout::new(problem),
            fk_joints,
            joints,
            below_start,
            below,
            moves_for,
            effector_similar: problem
                .goals
                .iter()
                .map(|g| rig.similar_world(g.effector))
                .collect(),
            fk: TrialFk::new(rig.len()),
            ow: 1.0,
            targets: vec![Target::default(); n],
            tracked: vec![Tracked::default(); n],
            trial: vec![Tracked::default(); n],
            frame: vec![Frame::default(); n],
            frame_trial: vec![Frame::default(); n],
        }
    }

    fn fk(&mut self, problem: &Problem, q: &[f64]) {
        forward_subset(
            problem.rig,
            q,
            &self.fk_joints,
            &mut self.fk.world,
            &mut self.fk.frames,
        );
    }
}

impl Sweep for CcdWorkspace {
    fn sweep(&mut self, problem: &Problem, q: &mut [f64]) -> (Residual, bool) {
        track_from_world(self);
        let moved = ccd_sweep(self, q);
        self.fk(problem, q);
        (residual_at(problem, &self.fk.world, self.ow), moved)
    }

    fn evaluate_trial(&mut self, problem: &Problem, q: &[f64]) -> Residual {
        forward_subset(
            problem.rig,
            q,
            &self.fk_joints,
            &mut self.fk.world_trial,
            &mut self.fk.frames_trial,
        );
        residual_at(problem, &self.fk.world_trial, self.ow)
    }

    fn accept_trial(&mut self) {
        self.fk.accept();
    }
}

/// Orientation state of an effector with linear part `linear` against target axes `target`.
#[inline]
fn orient(linear: DMat3, similar: Option<(f64, f64)>, target: DMat3) -> (DMat3, f64) {
    let r = proper_rotation(linear, similar);
    let a = so3::angle(DQuat::from_mat3(&(target * r.transpose())).normalize());
    (r, a)
}

/// Cyclic Coordinate Descent: every joint in turn, tip to root, moved to the value that best
/// aligns the effectors below it with their goals (see the module docs).
#[derive(Debug)]
pub struct Ccd {
    /// Weight of orientation errors against position errors (rig units per radian), as in
    /// [`super::LmSettings::orientation_weight`].
    pub orientation_weight: f64,
    /// Extrapolate along the last two sweeps when their steps line up and shrink (on by
    /// default; see the module docs).
    pub extrapolate: bool,
    ws: Option<CcdWorkspace>,
    driver: Driver,
}

impl Default for Ccd {
    fn default() -> Self {
        Self::new(1.0)
    }
}

impl Ccd {
    /// A CCD solver weighing orientation errors by `orientation_weight` (rig units per rad).
    #[must_use]
    pub fn new(orientation_weight: f64) -> Self {
        Self {
            orientation_weight,
            extrapolate: true,
            ws: None,
            driver: Driver::new(1, true),
        }
    }
}

/// One CCD sweep over `q` (whose FK is in `ws.fk.world`); returns whether any joint moved.
fn ccd_sweep(ws: &mut CcdWorkspace, q: &mut [f64]) -> bool {
    let ow = ws.ow;
    let CcdWorkspace {
        joints,
        below_start,
        below,
        moves_for,
        effector_similar,
        fk,
        targets,
        tracked,
        trial,
        frame,
        frame_trial,
        ..
    } = ws;
    let TrialFk { world, frames, .. } = fk;
    let mut moved = false;
    let mut old = [0.0; 6];
    let mut new = [0.0; 6];
    for (k, mj) in joints.iter().enumerate() {
        let span = below_start[k]..below_start[k + 1];
        let goals = &below[span.clone()];
        let o = world[mj.joint].translation;
        let jf = JointFrame::new(frames[mj.joint], mj.similar);
        let mut fit = Fit::default();
        let mut before = 0.0;
        for (&g, &pulls) in goals.iter().zip(&moves_for[span]) {
            let t = &targets[g];
            let s = &tracked[g];
            before += s.cost;
            if !pulls {
                continue;
            }
            fit.point(s.position - o, t.position - o, t.weight);
            if let Some(tr) = t.rotation {
                // θ / (2 sin θ), → ½ at 0, capped near π
                let ratio = if s.angle < 1e-6 {
                    0.5
                } else {
                    (s.angle / (2.0 * s.angle.sin())).min(4.0)
                };
                let wd = t.weight * ow * ow * ratio;
                let r = &frame[g].rotation;
                fit.direction(r.x_axis, tr.x_axis, wd);
                fit.direction(r.y_axis, tr.y_axis, wd);
                fit.direction(r.z_axis, tr.z_axis, wd);
            }
        }
        let n = mj.len();
        let qj = &mut q[mj.dof..mj.dof + n];
        old[..n].copy_from_slice(qj);
        let Some(delta) = propose(mj, &fit, &old[..n], &jf) else {
            continue;
        };
        for t in [1.0, 0.5, 0.25] {
            delta.apply(&mj.motion, &old[..n], t, &mut new[..n]);
            if new[..n] == old[..n] || !new[..n].iter().all(|v| v.is_finite()) {
                break;
            }
            let (m, d) = world_motion(mj, &delta, &old[..n], &new[..n], &jf);
            let mut after = 0.0;
            for &g in goals {
                let tg = &targets[g];
                let s = &tracked[g];
                let position = o + m * (s.position - o) + d;
                let mut angle = 0.0;
                let mut angle2 = None;
                if let Some(tr) = tg.rotation {
                    let linear = m * frame[g].linear;
                    let rotation;
                    (rotation, angle) = orient(linear, effector_similar[g], tr);
                    frame_trial[g] = Frame { linear, rotation };
                    angle2 = Some(angle * angle);
                }
                let d2 = (tg.position - position).length_squared();
                let c = goal_cost(tg.weight, d2, angle2, ow);
                after += c;
                trial[g] = Tracked {
                    position,
                    angle,
                    cost: c,
                };
            }
            if after < before * (1.0 - DECREASE_EPS) {
                qj.copy_from_slice(&new[..n]);
                for &g in goals {
                    tracked[g] = trial[g];
                    if targets[g].rotation.is_some() {
                        frame[g] = frame_trial[g];
                    }
                }
                moved = true;
                break;
            }
        }
    }
    moved
}

/// Fills the tracked effector states from `ws.fk.world`.
fn track_from_world(ws: &mut CcdWorkspace) {
    let ow = ws.ow;
    for (g, s) in ws.tracked.iter_mut().enumerate() {
        let t = &ws.targets[g];
        let e = ws.layout.effectors[g];
        let w = &ws.fk.world[e];
        s.position = w.transform_point3(t.point);
        let mut angle2 = None;
        if let Some(tr) = t.rotation {
            let (rotation, angle) = orient(w.matrix3, ws.effector_similar[g], tr);
            ws.frame[g] = Frame {
                linear: w.matrix3,
                rotation,
            };
            s.angle = angle;
            angle2 = Some(angle * angle);
        }
        let d2 = (t.position - s.position).length_squared();
        s.cost = goal_cost(t.weight, d2, angle2, ow);
    }
}

impl Solver for Ccd {
    fn method(&self) -> super::Method {
        super::Method::Ccd
    }

    /// Refuses goals on several priority levels (no null space to keep them apart) and mimic
    /// followers on a goal's chain (CCD turns one joint at a time).
    fn check(&self, problem: &Problem) -> Result<(), IkError> {
        super::solver::refuse_layered("ccd", problem)?;
        super::solver::refuse_mimic("ccd", problem)
    }

    /// Nothing to forget: CCD keeps no state between calls besides caches.
    fn reset(&mut self) {}

    /// CCD converges linearly (and slowly on pose goals): a restarted search gets 40 sweeps
    /// to halve its cost.
    fn patience(&self) -> usize {
        40
    }

    /// 2 000 sweeps: CCD converges linearly, and on pose goals slowly (500 sweeps leave many of
    /// the suite's ur5 and panda cases unsolved that more sweeps finish).
    fn max_iterations(&self) -> usize {
        2000
    }

    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        search: Search<'_>,
    ) -> Result<StepReport, IkError> {
        problem.validate(q)?;
        let ow = self.orientation_weight;
        if !self.ws.as_ref().is_some_and(|w| w.layout.matches(problem)) {
            self.ws = Some(CcdWorkspace::new(problem));
        }
        let Some(ws) = self.ws.as_mut() else {
            unreachable!("workspace was just created")
        };
        for (t, g) in ws.targets.iter_mut().zip(problem.goals) {
            *t = Target {
                position: g.position,
                point: g.point,
                rotation: g.orientation.map(|r| DMat3::from_quat(r.normalize())),
                weight: g.weight,
            };
        }
        super::limits::project(problem.rig, q);
        if !ws.fk.holds(q) {
            ws.fk(problem, q);
            ws.fk.remember(q, true);
        }
        let start = residual_at(problem, &ws.fk.world, ow);
        if ws.joints.is_empty() {
            let converged = start.within(&problem.tolerance);
            return Ok(StepReport {
                iterations: 0,
                residual: start,
                converged,
                stalled: !converged,
            });
        }
        ws.ow = ow;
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
    use crate::ik::{self, SolveOptions};
    use crate::kinematics::{BallLimits, Joint, JointKind, Limits, Rig, Trs};

    #[test]
    fn every_joint_kind_reaches_in_one_sweep() {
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
                        limits: BallLimits::FREE,
                    },
                    DVec3::Y,
                ),
                DVec3::new(0.3, -0.5, 0.2).normalize(),
            ),
            (one(JointKind::Free, DVec3::Y), DVec3::new(2.0, -1.0, 0.5)),
        ];
        for (rig, target) in &cases {
            let goal = [Goal::position(1, *target)];
            let p = Problem::new(rig, &goal);
            let mut q = rig.rest_pose();
            let r = ik::step(CCD.solver().as_mut(), &p, &mut q, 1).expect("valid");
            assert!(r.converged, "{:?}: {r:?}", rig.joint(0).kind);
            assert_eq!(r.iterations, 1);
        }
        // a prism beyond its travel stops at the end of it
        let (rig, _) = &cases[1];
        let goal = [Goal::position(1, DVec3::new(1.0, 3.0, 0.0))];
        let mut q = rig.rest_pose();
        ik::step(CCD.solver().as_mut(), &Problem::new(rig, &goal), &mut q, 3).expect("valid");
        assert_eq!(q, vec![1.0]);
        // a free joint takes a pose goal
        let rig = &cases[3].0;
        let rot = DQuat::from_scaled_axis(DVec3::new(0.4, -1.2, 2.0));
        let goal = [Goal::pose(1, DVec3::new(0.5, 0.2, -0.3), rot)];
        let mut q = rig.rest_pose();
        let r = ik::solve(
            CCD.solver().as_mut(),
            &Problem::new(rig, &goal),
            &mut q,
            &SolveOptions::default(),
        )
        .expect("valid");
        assert!(r.converged, "{r:?}");
        // nothing to move
        let rig = Rig::new(vec![
            Joint::new("a", None, Trs::IDENTITY, JointKind::Fixed),
            Joint::new("b", Some(0), at(1.0, 0.0, 0.0), JointKind::Fixed),
        ])
        .expect("valid");
        let goal = [Goal::position(1, DVec3::Y)];
        let r = ik::step(
            CCD.solver().as_mut(),
            &Problem::new(&rig, &goal),
            &mut [],
            4,
        )
        .expect("valid");
        assert!(!r.converged && r.stalled && r.iterations == 0);
    }

    #[test]
    fn ball_joint_takes_a_pose_goal() {
        let rig = Rig::new(vec![
            Joint::new(
                "ball",
                None,
                Trs::IDENTITY,
                JointKind::Ball {
                    limits: BallLimits::FREE,
                },
            ),
            Joint::new("end", Some(0), at(0.0, 1.0, 0.0), JointKind::Fixed),
        ])
        .expect("valid");
        let target = DQuat::from_scaled_axis(DVec3::new(0.3, -2.0, 1.1));
        let goal = [Goal::pose(1, target * DVec3::Y, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.0; 3];
        let r =
            ik::solve(CCD.solver().as_mut(), &p, &mut q, &SolveOptions::default()).expect("valid");
        assert!(r.converged, "{r:?}");
        assert!(DVec3::from_slice(&q).length() <= std::f64::consts::PI + 1e-12);
    }

    #[test]
    fn steps_with_pose_goals_are_monotone_finite_and_within_limits() {
        steps_are_monotone_finite_within_limits(CCD.make, 0.4, 0x2cab);
    }

    #[test]
    fn steps_without_extrapolation_are_monotone_finite_and_within_limits() {
        steps_are_monotone_finite_within_limits(CCD.plain, 0.3, 0x3cab);
    }

    #[test]
    fn unreachable_goals_settle_pose() {
        unreachable_goals_settle(CCD.make, 0.5, 78);
    }

    #[test]
    fn seven_dof_arm_reaches_poses() {
        let rig = arm7();
        let flange = rig.find("flange").expect("flange");
        reaches_reachable_goals(CCD.make, &rig, &[flange], true, 8, 10);
    }

    #[test]
    fn reuses_its_buffers() {
        let rig = planar(5, 0.3, None);
        let mut solver = Ccd::default();
        let mut q = vec![0.2; 5];
        let mut goal = [Goal::position(5, DVec3::new(0.5, 0.9, 0.0))];
        ik::step(&mut solver, &Problem::new(&rig, &goal), &mut q, 4).expect("valid");
        let ptr = |s: &Ccd| {
            s.ws.as_ref().map(|w| {
                let mut v = [w.fk.world.as_ptr(), w.fk.world_trial.as_ptr()];
                v.sort();
                (v, w.tracked.as_ptr())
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
