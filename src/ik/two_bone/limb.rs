//! The two-bone [`Solver`] of a rig ([`TwoBoneSolver`]): finding the chain for the goal,
//! mapping the analytic answer onto joint values within the limits, and choosing between the
//! two elbows.

use std::f64::consts::PI;

use glam::{DAffine3, DMat3, DQuat, DVec3};

use super::analytic::{RootJoint, TwoBone};
use super::{unsupported, wrap, zero_bone};
use crate::ik::frame_rotation::{frame_rotation, frame_similar};
use crate::ik::goal::Goal;
use crate::ik::limits::{ball_within, limit_ball, limit_revolute};
use crate::ik::residual::{goal_cost, Residual};
use crate::ik::search::Search;
use crate::ik::solver::{Problem, Solver, StepReport};
use crate::ik::IkError;
use crate::kinematics::{
    forward_kinematics_frames, so3, BallLimits, JointKind, Limits, Motion, Rig,
};

/// Relative difference of two elbows' distances from the pole within which the pole does not
/// choose between them (the smaller change of the mid angle does).
const POLE_TIE: f64 = 1e-9;

/// The chain [`TwoBoneSolver`] moves, as joint indices of the rig.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TwoBoneChain {
    /// The root joint (ball, free or pin) that swings the chain.
    pub root: usize,
    /// The mid joint, a pin whose axis is the hinge.
    pub mid: usize,
    /// The effector whose origin should reach the goal.
    pub effector: usize,
}

/// The root's pose entries.
#[derive(Clone, Copy, Debug)]
enum RootDofs {
    /// A ball joint's rotation vector at `dof`.
    Ball { dof: usize, limits: BallLimits },
    /// A free joint's rotation vector at `dof` (its translation is held).
    Free { dof: usize },
    /// A pin parallel to the hinge: angle at `dof`, `axis` in the joint frame.
    Pin {
        dof: usize,
        axis: DVec3,
        limits: Option<Limits>,
    },
}

/// A chain found in a rig, with what the solve needs about it.
#[derive(Clone, Copy, Debug)]
struct Resolved {
    /// The problem's pole goal, if it has one (it overrides the solver's own pole).
    pole: Option<DVec3>,
    chain: TwoBoneChain,
    /// The goal's point in the effector's frame (the chain's end).
    point: DVec3,
    target: DVec3,
    weight: f64,
    root: RootDofs,
    mid_dof: usize,
    /// Hinge axis in the mid joint's frame.
    mid_axis: DVec3,
    mid_limits: Option<Limits>,
}

/// One candidate pose of the rig solver.
#[derive(Clone, Debug)]
struct Candidate {
    q: Vec<f64>,
    /// No limit had to clamp it.
    exact: bool,
    /// Change of the mid angle (rad, wrapped).
    mid_change: f64,
    /// Mid joint position, world.
    mid: DVec3,
}

/// The analytic two-bone [`Solver`] (`--solver two-bone`): one position goal on an effector
/// below a pin "mid" joint and a ball, free or parallel-pin "root" joint above it.
///
/// One iteration is one analytic solve; [`Solver::search`] returns after it in every
/// [`SearchMode`](crate::ik::SearchMode), with a pose within limits, never NaN, and never worse than the start.
///
/// # Chain selection (the rig solver)
///
/// * **mid** — the nearest *unlocked pin* (revolute) joint strictly above the effector. The
///   effector's own DOFs never move its origin for a position goal, so they are held.
/// * **root** — the nearest unlocked joint above mid that can swing the chain: a *ball* or the
///   rotation of a *free* joint (3-D case), or a *pin* whose axis is parallel to the hinge with
///   no rotating joint between them (the lecture's planar arm). Pins that do not qualify are held
///   and the search goes on upwards.
/// * Every other joint — above the root (the base: spine, clavicle, a lecture4-style yaw pin and
///   prism), between root and mid, between mid and effector (a wrist), and locked joints — is
///   **held** at its current value. Its bone offsets are read from the current pose.
///
/// # Decisions
///
/// * Pole: a world point the mid joint should point toward. With a ball root the chain is
///   swung about the root→target axis so the mid lies in the plane of root, target and pole, on
///   the pole's side; without a pole the *current* mid position serves as the pole (the elbow
///   stays on the side it is on). With a pin root the two solutions are the only ones; the pole
///   then picks which of them is preferred.
/// * Limits: the mid angle is brought inside its limits (wrapping by 2π where that fits); a
///   solution whose angle does not fit is clamped and the root re-aimed for the clamped angle. A
///   ball root outside its swing/twist limits is first swung about the root→target axis to the
///   nearest swing that fits (the end still on the target); only if none fits is it projected
///   with [`limit_ball`]. Pin roots are limited like the mid.
/// * Choice: a solution that needs no clamping wins; between two, the pole side (pin root) and
///   then the smaller change of the mid angle (so the elbow does not flip from frame to frame).
///   Then the result is kept only if it is no worse than the start pose.
#[derive(Clone, Debug, Default)]
pub struct TwoBoneSolver {
    /// A world-space point the mid joint should point toward; `None` keeps the mid joint on the
    /// side it is on. With a pin root it picks which of the two solutions is preferred.
    pub pole: Option<DVec3>,
    world: Vec<DAffine3>,
    frames: Vec<DMat3>,
}

impl TwoBoneSolver {
    /// A solver with no pole.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The same solver with a pole (world point) for the mid joint.
    #[must_use]
    pub fn with_pole(self, pole: Option<DVec3>) -> Self {
        Self { pole, ..self }
    }

    /// The chain this solver would move for `problem`, or why there is none (the error
    /// [`Solver::check`] returns).
    pub fn chain(problem: &Problem) -> Result<TwoBoneChain, IkError> {
        resolve(problem).map(|r| r.chain)
    }

    /// Both full poses for the UI's ghosts, from `q` (projected onto the limits; every joint off
    /// the chain keeps its value): `[0]` bends the mid joint positively about its hinge (the
    /// lecture's `θ2 = +acos(…)`), `[1]` negatively. Each reaches the target (or its closest
    /// reachable point; out of reach both are the stretched or folded pose), or is `None` when
    /// the joint limits exclude it.
    pub fn solutions(
        &self,
        problem: &Problem,
        q: &[f64],
    ) -> Result<[Option<Vec<f64>>; 2], IkError> {
        problem.validate(q)?;
        let resolved = resolve(problem)?;
        let mut start = q.to_vec();
        crate::ik::limits::project(problem.rig, &mut start);
        let (mut world, mut frames) = (Vec::new(), Vec::new());
        let cands = candidates(
            resolved.pole.or(self.pole),
            problem.rig,
            &resolved,
            &start,
            &mut world,
            &mut frames,
        )?;
        Ok(cands.map(|c| c.exact.then_some(c.q)))
    }
}

/// Whether pin `root`'s axis is parallel to pin `mid`'s, through the (non-rotating) joints
/// between them.
fn parallel_axes(rig: &Rig, root: usize, mid: usize, root_axis: DVec3, mid_axis: DVec3) -> bool {
    // mid axis carried up into the root joint's frame: R_mid, then R_k · S_k of every joint in
    // between, then S_root (the root's own rotation turns about its axis, so it does not matter)
    let mut v = rig.joint(mid).rest.rotation * mid_axis;
    let mut j = rig.joint(mid).parent;
    while let Some(k) = j {
        let joint = rig.joint(k);
        v *= joint.rest.scale;
        if k == root {
            break;
        }
        v = joint.rest.rotation * v;
        j = joint.parent;
    }
    v.try_normalize()
        .is_some_and(|v| v.cross(root_axis).length() <= 1e-9)
}

/// Finds the two-bone chain of `problem` (see [`TwoBoneSolver`]), or says why there is none.
fn resolve(problem: &Problem) -> Result<Resolved, IkError> {
    let rig = problem.rig;
    let (goal, pole_goal) = goal_and_pole(problem)?;
    let effector = goal.effector;
    if effector >= rig.len() {
        return Err(IkError::NoSuchEffector { goal: 0, effector });
    }
    if goal.orientation.is_some() {
        return Err(unsupported(
            "the goal is a pose goal; a two-bone chain places the end point only (use a position \
             goal, or lm)",
        ));
    }
    let (mid, mid_axis, mid_limits) = find_mid(problem, effector)?;
    let (root, root_dofs) = find_root(problem, mid, mid_axis)?;
    check_chain(problem, goal, pole_goal, root, mid)?;
    Ok(Resolved {
        pole: pole_goal.map(|p| p.position),
        chain: TwoBoneChain {
            root,
            mid,
            effector,
        },
        point: goal.point,
        target: goal.position,
        weight: goal.weight,
        root: root_dofs,
        mid_dof: rig.dof_range(mid).start,
        mid_axis,
        mid_limits,
    })
}

/// The goal (the one of the highest priority) and the pole goal (the one of a lower priority,
/// if any) of `problem`, or why it has not exactly one of the first and at most one of the
/// second.
fn goal_and_pole<'p>(problem: &Problem<'p>) -> Result<(&'p Goal, Option<&'p Goal>), IkError> {
    let top = problem.goals.iter().map(|g| g.priority).min().unwrap_or(0);
    let (main, lower): (Vec<&Goal>, Vec<&Goal>) =
        problem.goals.iter().partition(|g| g.priority == top);
    let goal = match main.as_slice() {
        [g] => *g,
        [] => {
            return Err(unsupported(
                "it solves one position goal, and there is none",
            ))
        }
        gs => {
            return Err(unsupported(format!(
                "it solves one goal at a time, and there are {} (use lm for several effectors)",
                gs.len()
            )))
        }
    };
    let pole_goal = match lower.as_slice() {
        [] => None,
        [p] => Some(*p),
        ps => {
            return Err(unsupported(format!(
                "besides its goal it takes one pole goal (a lower-priority position goal on the \
                 mid joint), and there are {} lower-priority goals (use lm)",
                ps.len()
            )))
        }
    };
    Ok((goal, pole_goal))
}

/// The mid joint above `effector` (the nearest unlocked pin), with its axis and limits.
fn find_mid(problem: &Problem, effector: usize) -> Result<(usize, DVec3, Option<Limits>), IkError> {
    let rig = problem.rig;
    let mut up = rig.joint(effector).parent;
    loop {
        let Some(j) = up else {
            return Err(unsupported(format!(
                "no unlocked pin (revolute) joint above effector '{}' to bend as the mid joint \
                 (a two-bone chain is a pin with a ball, free or parallel pin joint above it)",
                rig.joint(effector).name
            )));
        };
        if let JointKind::Revolute { axis, limits } = rig.joint(j).kind {
            if !problem.is_locked(j) {
                return Ok((j, axis, limits));
            }
        }
        up = rig.joint(j).parent;
    }
}

/// The root joint above `mid` (hinge `mid_axis` in its frame) and its pose entries.
fn find_root(problem: &Problem, mid: usize, mid_axis: DVec3) -> Result<(usize, RootDofs), IkError> {
    let rig = problem.rig;
    let mut up = rig.joint(mid).parent;
    let mut rotating_between = false;
    loop {
        let Some(j) = up else {
            return Err(unsupported(format!(
                "no unlocked ball, free or parallel pin joint above the mid joint '{}' to act as \
                 the root (a pin root must be parallel to the hinge, with no rotating joint \
                 between them)",
                rig.joint(mid).name
            )));
        };
        let joint = rig.joint(j);
        let start = rig.dof_range(j).start;
        let free = !problem.is_locked(j);
        match joint.kind {
            JointKind::Ball { limits } if free => {
                return Ok((j, RootDofs::Ball { dof: start, limits }))
            }
            JointKind::Free if free => return Ok((j, RootDofs::Free { dof: start + 3 })),
            JointKind::Revolute { axis, limits }
                if free && !rotating_between && parallel_axes(rig, j, mid, axis, mid_axis) =>
            {
                return Ok((
                    j,
                    RootDofs::Pin {
                        dof: start,
                        axis,
                        limits,
                    },
                ))
            }
            JointKind::Revolute { .. }
            | JointKind::Ball { .. }
            | JointKind::Free
            | JointKind::Mimic {
                motion: Motion::Revolute,
                ..
            } => {
                rotating_between = true;
            }
            JointKind::Fixed
            | JointKind::Prismatic { .. }
            | JointKind::Mimic {
                motion: Motion::Prismatic,
                ..
            } => {}
        }
        up = joint.parent;
    }
}

/// Why the chain `root`–`mid` cannot serve `goal` and `pole_goal`, if it cannot: the goal's own
/// root lies below the chain's, a scale on the chain is not uniform, or the pole goal is not a
/// position goal on the mid joint.
fn check_chain(
    problem: &Problem,
    goal: &Goal,
    pole_goal: Option<&Goal>,
    root: usize,
    mid: usize,
) -> Result<(), IkError> {
    let rig = problem.rig;
    let effector = goal.effector;
    let name = |j: usize| rig.joint(j).name.as_str();
    if let Some(r) = goal.root {
        if !rig.is_ancestor_or_self(r, root) {
            return Err(unsupported(format!(
                "the goal's chain starts at '{}', below the two-bone root '{}' (give it a chain \
                 that includes '{}', or use lm)",
                name(r),
                name(root),
                name(root)
            )));
        }
    }
    // The effector has a parent (mid is above it); a similar world there means every frame on
    // the chain is a similarity, so rotations keep bone lengths.
    if rig
        .joint(effector)
        .parent
        .and_then(|p| rig.similar_world(p))
        .is_none()
    {
        return Err(unsupported(format!(
            "a non-uniform scale on the chain to '{}' distorts bone lengths",
            name(effector)
        )));
    }
    if let Some(p) = pole_goal {
        if p.effector != mid || p.orientation.is_some() {
            return Err(unsupported(format!(
                "its lower-priority goal must be a pole: a position goal on the mid joint '{}' \
                 (this one is {} goal on '{}'; use lm)",
                name(mid),
                if p.orientation.is_some() {
                    "a pose"
                } else {
                    "a position"
                },
                rig.joint(p.effector).name
            )));
        }
    }
    Ok(())
}

/// Residual of pose `q` (whose world transforms `world` holds) against the one goal.
fn residual(r: &Resolved, world: &[DAffine3]) -> Residual {
    let d2 = (r.target - world[r.chain.effector].transform_point3(r.point)).length_squared();
    let cost = goal_cost(r.weight, d2, None, 1.0);
    let mut res = Residual {
        position: d2.sqrt(),
        ..Residual::default()
    };
    res.add_cost(
        0,
        if cost.is_finite() {
            cost
        } else {
            f64::INFINITY
        },
    );
    res
}

/// `v` written into `q[dof..dof + 3]`.
fn put(q: &mut [f64], dof: usize, v: DVec3) {
    q[dof..dof + 3].copy_from_slice(&v.to_array());
}

/// The ball rotation vector for a world rotation `delta` about the root (joint frame rotation
/// `frame`), brought inside `limits`: swung about the root→target axis `t` to the nearest swing
/// that fits when the pole's does not (the end stays on the target), projected when none does.
/// Returns the vector and whether it fitted without projection.
fn fit_ball(
    v0: DVec3,
    frame: DQuat,
    delta: DQuat,
    t: Option<DVec3>,
    limits: &BallLimits,
) -> (DVec3, bool) {
    let start = so3::exp(v0);
    let to_v = |d: DQuat| so3::log((frame.inverse() * d * frame * start).normalize());
    let v = to_v(delta);
    let fits = |v: DVec3| ball_within(v, limits, 0.0);
    if fits(v) {
        return (v, true);
    }
    let Some(t) = t else {
        return (limit_ball(v, limits), false);
    };
    let at = |swing: f64| to_v(DQuat::from_axis_angle(t, swing) * delta);
    const STEPS: usize = 36;
    let step = PI / STEPS as f64;
    let mut closest = (v, (limit_ball(v, limits) - v).length());
    for k in 1..=STEPS {
        let mut found: Option<(f64, DVec3)> = None;
        for sign in [1.0, -1.0] {
            let swing = sign * k as f64 * step;
            let vk = at(swing);
            if fits(vk) {
                // bisect between the last swing that did not fit and this one
                let (mut out, mut inside) = (sign * (k - 1) as f64 * step, swing);
                for _ in 0..40 {
                    let m = 0.5 * (out + inside);
                    if fits(at(m)) {
                        inside = m;
                    } else {
                        out = m;
                    }
                }
                if found.is_none_or(|(s, _)| inside.abs() < s.abs()) {
                    found = Some((inside, at(inside)));
                }
            } else {
                let miss = (limit_ball(vk, limits) - vk).length();
                if miss < closest.1 {
                    closest = (vk, miss);
                }
            }
        }
        if let Some((_, v)) = found {
            if fits(v) {
                return (v, true);
            }
        }
    }
    (limit_ball(closest.0, limits), false)
}

/// A revolute value `want` inside `limits`; whether it is the same rotation.
fn fit_pin(want: f64, limits: Option<Limits>) -> (f64, bool) {
    match limits {
        Some(l) => {
            let got = limit_revolute(want, l);
            (got, wrap(got - want).abs() <= 1e-12)
        }
        None => (want, true),
    }
}

/// The two candidate poses from `q` (within limits; solution order as in [`TwoBoneOutput`](super::TwoBoneOutput)).
fn candidates(
    pole: Option<DVec3>,
    rig: &Rig,
    r: &Resolved,
    q: &[f64],
    world: &mut Vec<DAffine3>,
    frames: &mut Vec<DMat3>,
) -> Result<[Candidate; 2], IkError> {
    forward_kinematics_frames(rig, q, world, frames);
    let TwoBoneChain {
        root,
        mid,
        effector,
    } = r.chain;
    let rotation = |i: usize| frame_rotation(frames[i], frame_similar(rig, i));
    let root_frame = rotation(root);
    let tb = TwoBone {
        root: world[root].translation,
        mid: world[mid].translation,
        end: world[effector].transform_point3(r.point),
        hinge: rotation(mid) * r.mid_axis,
        target: r.target,
        pole,
        root_joint: match r.root {
            RootDofs::Pin { axis, .. } => RootJoint::Pin {
                axis: root_frame * axis,
            },
            RootDofs::Ball { .. } | RootDofs::Free { .. } => RootJoint::Ball,
        },
    };
    let name = |j: usize| rig.joint(j).name.as_str();
    match zero_bone((tb.mid - tb.root).length(), (tb.end - tb.mid).length()) {
        Some(1) => {
            return Err(unsupported(format!(
                "the bone from '{}' to '{}' has zero length",
                name(root),
                name(mid)
            )))
        }
        Some(_) => {
            return Err(unsupported(format!(
                "the bone from '{}' to '{}' has zero length",
                name(mid),
                name(effector)
            )))
        }
        None => {}
    }
    tb.validate()?;
    let g = tb.geometry();
    let deltas = tb.mid_angles(&g);
    let axis_to_target = (r.target - tb.root).try_normalize();
    let make = |k: usize| {
        let theta0 = q[r.mid_dof];
        let (theta, mut exact) = fit_pin(theta0 + deltas[k], r.mid_limits);
        let sol = tb.solution(&g, theta - theta0, if k == 0 { -1.0 } else { 1.0 });
        let mut qk = q.to_vec();
        qk[r.mid_dof] = theta;
        match r.root {
            RootDofs::Pin { dof, limits, .. } => {
                let (v, ok) = fit_pin(q[dof] + sol.root_angle, limits);
                qk[dof] = v;
                exact &= ok;
            }
            RootDofs::Ball { dof, limits } => {
                let v0 = DVec3::from_slice(&q[dof..dof + 3]);
                let (v, ok) = fit_ball(v0, root_frame, sol.root_rotation, axis_to_target, &limits);
                put(&mut qk, dof, v);
                exact &= ok;
            }
            RootDofs::Free { dof } => {
                let v0 = DVec3::from_slice(&q[dof..dof + 3]);
                let (v, _) = fit_ball(v0, root_frame, sol.root_rotation, None, &BallLimits::FREE);
                put(&mut qk, dof, v);
            }
        }
        Candidate {
            q: qk,
            exact,
            mid_change: wrap(theta - theta0).abs(),
            mid: sol.mid,
        }
    };
    Ok([make(0), make(1)])
}

impl Solver for TwoBoneSolver {
    fn method(&self) -> crate::ik::Method {
        crate::ik::Method::TwoBone
    }

    fn reset(&mut self) {}

    /// Refuses, besides what [`resolve`] refuses, mimic followers on a goal's chain (the
    /// closed form bends two joints only).
    fn check(&self, problem: &Problem) -> Result<(), IkError> {
        crate::ik::solver::refuse_mimic(super::NAME, problem)?;
        resolve(problem).map(|_| ())
    }

    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        mut search: Search<'_>,
    ) -> Result<StepReport, IkError> {
        problem.validate(q)?;
        crate::ik::solver::refuse_mimic(super::NAME, problem)?;
        let r = resolve(problem)?;
        let rig = problem.rig;
        crate::ik::limits::project(rig, q);
        forward_kinematics_frames(rig, q, &mut self.world, &mut self.frames);
        let start = residual(&r, &self.world);
        let mut report = StepReport {
            iterations: 0,
            residual: start,
            converged: start.within(&problem.tolerance),
            stalled: false,
        };
        if report.converged || search.max_iterations == 0 {
            report.stalled = !report.converged;
            return Ok(report);
        }
        report.iterations = 1;
        let pole = r.pole.or(self.pole);
        let cands = candidates(pole, rig, &r, q, &mut self.world, &mut self.frames)?;
        let mut costs = [Residual::default(); 2];
        for (c, cost) in cands.iter().zip(&mut costs) {
            forward_kinematics_frames(rig, &c.q, &mut self.world, &mut self.frames);
            *cost = residual(&r, &self.world);
        }
        let pole_distance = |c: &Candidate| match (r.root, pole) {
            (RootDofs::Pin { .. }, Some(p)) => (c.mid - p).length(),
            _ => 0.0,
        };
        let pick = match (cands[0].exact, cands[1].exact) {
            (true, false) => 0,
            (false, true) => 1,
            (true, true) => {
                let key = |c: &Candidate| (pole_distance(c), c.mid_change);
                let (k0, k1) = (key(&cands[0]), key(&cands[1]));
                // a pole decides unless both elbows are (all but) equally close to it
                let tie = (k0.0 - k1.0).abs() <= POLE_TIE * k0.0.max(k1.0).max(1e-300);
                let first = if tie { k0.1 <= k1.1 } else { k0.0 < k1.0 };
                usize::from(!first)
            }
            (false, false) => usize::from(costs[1].cost < costs[0].cost),
        };
        let best = costs[pick];
        if best.cost <= start.cost && cands[pick].q.iter().all(|v| v.is_finite()) {
            q.copy_from_slice(&cands[pick].q);
            report.residual = best;
        }
        report.converged = report.residual.within(&problem.tolerance);
        report.stalled = !report.converged;
        search.observe(&report.residual);
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::test_kit::unsupported_reason;
    use crate::ik::two_bone::NAME;
    use crate::ik::SearchMode;
    use crate::ik::{limits::within_limits, solve, step, Goal, SolveOptions};
    use crate::kinematics::{forward_kinematics, Joint, Trs};
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    fn at(v: DVec3) -> Trs {
        Trs {
            translation: v,
            ..Trs::IDENTITY
        }
    }

    fn pin(axis: DVec3, limits: Option<Limits>) -> JointKind {
        JointKind::Revolute { axis, limits }
    }

    fn ball(limits: BallLimits) -> JointKind {
        JointKind::Ball { limits }
    }

    /// The lecture's two-segment planar arm: pins about +z, bones of `l1` and `l2` along +x.
    fn planar(l1: f64, l2: f64, mid_limits: Option<Limits>) -> Rig {
        Rig::new(vec![
            Joint::new("j1", None, Trs::IDENTITY, pin(DVec3::Z, None)),
            Joint::new("j2", Some(0), at(DVec3::X * l1), pin(DVec3::Z, mid_limits)),
            Joint::new("tip", Some(1), at(DVec3::X * l2), JointKind::Fixed),
        ])
        .unwrap()
    }

    /// A 3-D arm: ball shoulder at the origin, pin elbow (hinge +z) below it, a held wrist ball.
    fn arm(shoulder: BallLimits, elbow: Option<Limits>) -> Rig {
        Rig::new(vec![
            Joint::new("base", None, Trs::IDENTITY, JointKind::Fixed),
            Joint::new("shoulder", Some(0), at(DVec3::Y), ball(shoulder)),
            Joint::new(
                "elbow",
                Some(1),
                at(DVec3::new(0.0, -0.3, 0.0)),
                pin(DVec3::Z, elbow),
            ),
            Joint::new(
                "wrist",
                Some(2),
                at(DVec3::new(0.0, -0.25, 0.0)),
                ball(BallLimits::FREE),
            ),
            Joint::new(
                "hand",
                Some(3),
                at(DVec3::new(0.0, -0.05, 0.0)),
                JointKind::Fixed,
            ),
        ])
        .unwrap()
    }

    fn positions(rig: &Rig, q: &[f64]) -> Vec<DVec3> {
        let mut w = Vec::new();
        forward_kinematics(rig, q, &mut w);
        w.iter().map(|a| a.translation).collect()
    }

    fn search_once(solver: &mut TwoBoneSolver, problem: &Problem, q: &mut [f64]) -> StepReport {
        let r = solver
            .search(problem, q, Search::new(10, SearchMode::Converge))
            .unwrap();
        assert!(q.iter().all(|v| v.is_finite()), "{q:?}");
        assert!(within_limits(problem.rig, q, 1e-9), "{q:?}");
        r
    }

    #[test]
    fn planar_arm_matches_the_lecture_formula() {
        let (l1, l2) = (1.0, 0.7);
        let rig = planar(l1, l2, None);
        let target = DVec3::new(0.9, 0.8, 0.0);
        let goal = [Goal::position(2, target)];
        let p = Problem::new(&rig, &goal);
        let start = [0.3, 0.4];
        let [Some(a), Some(b)] = TwoBoneSolver::new().solutions(&p, &start).unwrap() else {
            panic!("both solutions should be within (absent) limits");
        };
        let d2 = target.length_squared();
        let theta2 = ((d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).acos();
        for (q, sign) in [(&a, 1.0), (&b, -1.0)] {
            // rebuilt with FK: the tip is on the target
            let pos = positions(&rig, q);
            assert!((pos[2] - target).length() < 1e-9, "{q:?}: {}", pos[2]);
            // θ2 = ±acos(…), θ1 = atan2(p) − atan2(l2 sin θ2, l1 + l2 cos θ2)
            let t2 = sign * theta2;
            let t1 = target.y.atan2(target.x) - (l2 * t2.sin()).atan2(l1 + l2 * t2.cos());
            assert!(wrap(q[1] - t2).abs() < 1e-9, "θ2 {} vs {t2}", q[1]);
            assert!(wrap(q[0] - t1).abs() < 1e-9, "θ1 {} vs {t1}", q[0]);
        }
        // mirror images across the root→target line
        let (ma, mb) = (positions(&rig, &a)[1], positions(&rig, &b)[1]);
        let t = target.normalize();
        let mirrored = 2.0 * t * t.dot(ma) - ma;
        assert!((mirrored - mb).length() < 1e-9, "{ma} vs {mb}");
        assert!((ma - mb).length() > 0.1);

        // the solver picks the solution with the same elbow sign as the start
        let mut q = start.to_vec();
        let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!(r.converged && r.iterations == 1, "{r:?}");
        assert!((q[1] - theta2).abs() < 1e-9);
        let mut q = vec![0.3, -0.4];
        search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!((q[1] + theta2).abs() < 1e-9);
    }

    #[test]
    fn ball_shoulder_elbow_faces_the_pole() {
        let rig = arm(BallLimits::FREE, None);
        let root = positions(&rig, &rig.rest_pose())[1];
        let target = root + DVec3::new(0.25, -0.2, 0.3);
        let goal = [Goal::position(4, target)];
        let p = Problem::new(&rig, &goal);
        for pole in [
            DVec3::new(0.0, 1.0, -1.0),
            DVec3::new(3.0, 0.5, 0.0),
            DVec3::new(-1.0, -2.0, 0.5),
        ] {
            let mut solver = TwoBoneSolver::new().with_pole(Some(pole));
            let mut q = vec![0.1, -0.2, 0.05, 0.6, 0.2, 0.1, -0.3];
            let r = search_once(&mut solver, &p, &mut q);
            assert!(r.converged, "{r:?}");
            let pos = positions(&rig, &q);
            assert!((pos[4] - target).length() < 1e-9);
            let (m, t, pl) = (pos[2] - root, target - root, pole - root);
            let n = t.cross(pl).normalize();
            assert!(
                m.dot(n).abs() < 1e-9,
                "elbow off the pole plane: {}",
                m.dot(n)
            );
            let across = |v: DVec3| v - t.normalize() * t.normalize().dot(v);
            assert!(across(m).dot(across(pl)) > 0.0, "elbow on the far side");
            // the held wrist kept its value
            assert_eq!(&q[4..7], &[0.2, 0.1, -0.3]);
            // both ghosts reach, with the elbow at the same place
            let [Some(a), Some(b)] = solver
                .solutions(&p, &[0.1, -0.2, 0.05, 0.6, 0.2, 0.1, -0.3])
                .unwrap()
            else {
                panic!("no limits, both solutions exist");
            };
            let (pa, pb) = (positions(&rig, &a), positions(&rig, &b));
            assert!((pa[4] - target).length() < 1e-9 && (pb[4] - target).length() < 1e-9);
            assert!((pa[2] - pb[2]).length() < 1e-9);
            assert!(
                a[3] * b[3] < 0.0,
                "elbows bend opposite ways: {} {}",
                a[3],
                b[3]
            );
        }
        // no pole: the elbow stays on its side
        let mut q = vec![0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0];
        let before = positions(&rig, &q)[2];
        search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        let after = positions(&rig, &q);
        assert!((after[4] - target).length() < 1e-9);
        let t = (target - root).normalize();
        let across = |v: DVec3| v - t * t.dot(v);
        assert!(across(after[2] - root).dot(across(before - root)) > 0.0);
    }

    /// Random chains with offsets along the hinge, tilted hinges and rest rotations: a target
    /// made by FK from a random pose is always reached.
    #[test]
    fn general_geometry_reaches_reachable_targets() {
        let mut rng = SmallRng::seed_from_u64(5);
        let v = |rng: &mut SmallRng, r: f64| {
            DVec3::new(
                rng.random_range(-r..r),
                rng.random_range(-r..r),
                rng.random_range(-r..r),
            )
        };
        let rot = |rng: &mut SmallRng| DQuat::from_scaled_axis(v(rng, 1.5));
        for case in 0..300 {
            let planar_root = case % 3 == 0;
            let hinge = v(&mut rng, 1.0).normalize();
            let r_mid = rot(&mut rng);
            let root_kind = if planar_root {
                // the root pin parallel to the hinge (through the mid's rest rotation)
                pin(r_mid * hinge, None)
            } else {
                ball(BallLimits::FREE)
            };
            let rig = Rig::new(vec![
                Joint::new(
                    "root",
                    None,
                    Trs {
                        translation: v(&mut rng, 1.0),
                        rotation: if planar_root {
                            DQuat::IDENTITY
                        } else {
                            rot(&mut rng)
                        },
                        scale: DVec3::ONE,
                    },
                    root_kind,
                ),
                Joint::new(
                    "mid",
                    Some(0),
                    Trs {
                        translation: v(&mut rng, 1.0),
                        rotation: r_mid,
                        scale: DVec3::ONE,
                    },
                    pin(hinge, None),
                ),
                Joint::new("end", Some(1), at(v(&mut rng, 1.0)), JointKind::Fixed),
            ])
            .unwrap();
            let n = rig.dof_count();
            let random_pose = |rng: &mut SmallRng| {
                (0..n)
                    .map(|_| rng.random_range(-1.5..1.5))
                    .collect::<Vec<_>>()
            };
            let truth = random_pose(&mut rng);
            let target = positions(&rig, &truth)[2];
            let goal = [Goal::position(2, target)];
            let p = Problem::new(&rig, &goal);
            let mut q = random_pose(&mut rng);
            let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
            let got = positions(&rig, &q)[2];
            assert!(
                r.converged && (got - target).length() < 1e-9,
                "case {case} (planar {planar_root}): {r:?}, miss {}",
                (got - target).length()
            );
        }
    }

    #[test]
    fn unreachable_targets_stretch_toward_the_target() {
        // planar: the closest point is l1 + l2 along root→target
        let rig = planar(1.0, 0.7, None);
        let target = DVec3::new(-3.0, 2.0, 0.0);
        let goal = [Goal::position(2, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.3, 0.9];
        let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!(!r.converged && r.stalled && r.iterations == 1);
        let pos = positions(&rig, &q);
        assert!(
            (pos[2] - target.normalize() * 1.7).length() < 1e-9,
            "{}",
            pos[2]
        );
        assert!((r.residual.position - (target.length() - 1.7)).abs() < 1e-9);
        // planar, target above the plane: the closest point in the plane's annulus
        let off = DVec3::new(0.8, 0.6, 0.5);
        let goal = [Goal::position(2, off)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.3, 0.9];
        let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!(!r.converged);
        let pos = positions(&rig, &q);
        assert!(
            (pos[2] - DVec3::new(0.8, 0.6, 0.0)).length() < 1e-9,
            "{}",
            pos[2]
        );

        // 3-D ball arm: stretched along root→target, the elbow on the line
        let rig = arm(BallLimits::FREE, None);
        let root = positions(&rig, &rig.rest_pose())[1];
        let target = root + DVec3::new(2.0, 1.0, -0.5);
        let goal = [Goal::position(4, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0];
        let reach = 0.3 + positions(&rig, &q)[4].distance(positions(&rig, &q)[2]);
        let r = search_once(
            &mut TwoBoneSolver::new().with_pole(Some(DVec3::Z)),
            &p,
            &mut q,
        );
        assert!(!r.converged);
        let pos = positions(&rig, &q);
        let t = (target - root).normalize();
        assert!((pos[4] - (root + t * reach)).length() < 1e-9, "{}", pos[4]);
        assert!((pos[2] - (root + t * 0.3)).length() < 1e-9);
        // a target far out but just inside reach keeps the same elbow side as the stretched pose
        let near = root + t * (reach - 1e-4);
        let goal = [Goal::position(4, near)];
        let p = Problem::new(&rig, &goal);
        let mut q2 = q.clone();
        search_once(
            &mut TwoBoneSolver::new().with_pole(Some(DVec3::Z)),
            &p,
            &mut q2,
        );
        assert!((positions(&rig, &q2)[4] - near).length() < 1e-9);
        assert!(
            (q2[3] - q[3]).abs() < 0.1,
            "hinge flipped: {} -> {}",
            q[3],
            q2[3]
        );
    }

    #[test]
    fn targets_inside_the_inner_radius_fold_the_arm() {
        let rig = planar(1.0, 0.4, None);
        let target = DVec3::new(0.1, -0.25, 0.0);
        let goal = [Goal::position(2, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![1.0, 0.5];
        let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!(!r.converged);
        let pos = positions(&rig, &q);
        // fully folded: the tip 0.6 from the root, toward the target
        assert!(
            (pos[2] - target.normalize() * 0.6).length() < 1e-9,
            "{}",
            pos[2]
        );
        assert!(wrap(q[1].abs() - PI).abs() < 1e-9);
    }

    #[test]
    fn limits_choose_the_solution_within_them() {
        let rig = planar(1.0, 0.7, Limits::new(-0.2, 2.8).ok());
        let target = DVec3::new(0.9, 0.8, 0.0);
        let goal = [Goal::position(2, target)];
        let p = Problem::new(&rig, &goal);
        // the start bends negatively: the nearer solution is the negative one, outside the limits
        let mut q = vec![0.3, -0.1];
        let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!(r.converged, "{r:?}");
        assert!(q[1] > 0.0);
        let ghosts = TwoBoneSolver::new().solutions(&p, &[0.3, -0.1]).unwrap();
        assert!(ghosts[0].is_some() && ghosts[1].is_none(), "{ghosts:?}");

        // neither fits: clamped, root re-aimed, not converged, never worse than the start
        let rig = planar(1.0, 0.7, Limits::new(0.2, 0.3).ok());
        let goal = [Goal::position(2, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![2.0, 0.25];
        let before = crate::ik::evaluate(&p, &q, 1.0).cost;
        let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!(!r.converged && r.residual.cost <= before);
        assert!((q[1] - 0.2).abs() < 1e-12 || (q[1] - 0.3).abs() < 1e-12);
        // the tip points straight at the target: the best the clamped elbow allows
        let tip = positions(&rig, &q)[2];
        assert!(tip.normalize().cross(target.normalize()).length() < 1e-9);
        assert_eq!(
            TwoBoneSolver::new().solutions(&p, &q).unwrap(),
            [None, None]
        );

        // a ball shoulder whose twist limit rules out the pole's swing: swung until it fits
        let lim = BallLimits {
            swing: Some(1.5),
            twist: Some(Limits { lo: -0.3, hi: 0.3 }),
            twist_axis: DVec3::NEG_Y,
        };
        let rig = arm(lim, Limits::new(0.0, 2.5).ok());
        let root = positions(&rig, &rig.rest_pose())[1];
        let target = root + DVec3::new(0.3, -0.3, 0.2);
        let goal = [Goal::position(4, target)];
        let p = Problem::new(&rig, &goal);
        let pole = DVec3::new(0.0, 5.0, -5.0);
        // (the pole's own swing breaks the twist limit, so this needs the swing search)
        let free = arm(BallLimits::FREE, Limits::new(0.0, 2.5).ok());
        let mut q = free.rest_pose();
        q[3] = 0.5;
        search_once(
            &mut TwoBoneSolver::new().with_pole(Some(pole)),
            &Problem::new(&free, &goal),
            &mut q,
        );
        assert!(!ball_within(DVec3::from_slice(&q[..3]), &lim, 0.0));
        let mut q = rig.rest_pose();
        q[3] = 0.5;
        let r = search_once(&mut TwoBoneSolver::new().with_pole(Some(pole)), &p, &mut q);
        assert!(r.converged, "{r:?}");
        assert!((positions(&rig, &q)[4] - target).length() < 1e-9);
    }

    #[test]
    fn never_worse_never_nan_within_limits() {
        let mut rng = SmallRng::seed_from_u64(9);
        let lim = BallLimits {
            swing: Some(0.8),
            twist: Some(Limits { lo: -0.5, hi: 0.4 }),
            twist_axis: DVec3::NEG_Y,
        };
        let rig = arm(lim, Limits::new(0.1, 1.9).ok());
        let planar_rig = planar(0.8, 0.5, Limits::new(-1.0, 2.0).ok());
        for (rig, eff) in [(&rig, 4), (&planar_rig, 2)] {
            for _ in 0..300 {
                let target = DVec3::new(
                    rng.random_range(-1.5..1.5),
                    rng.random_range(-0.5..1.5),
                    rng.random_range(-1.0..1.0),
                );
                let goal = [Goal::position(eff, target)];
                let p = Problem::new(rig, &goal);
                let mut q: Vec<f64> = (0..rig.dof_count())
                    .map(|_| rng.random_range(-1.0..1.0))
                    .collect();
                crate::ik::limits::project(rig, &mut q);
                let before = crate::ik::evaluate(&p, &q, 1.0).cost;
                let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
                assert!(r.residual.cost <= before, "{r:?} vs {before}");
                let after = crate::ik::evaluate(&p, &q, 1.0).cost;
                assert!((after - r.residual.cost).abs() < 1e-12);
                for g in TwoBoneSolver::new()
                    .solutions(&p, &q)
                    .unwrap()
                    .into_iter()
                    .flatten()
                {
                    assert!(within_limits(rig, &g, 1e-9));
                }
            }
        }
    }

    #[test]
    fn degenerate_bones_and_targets_are_clean() {
        // a zero-length upper bone: a clear error, no panic
        let rig = planar(0.0, 0.7, None);
        let goal = [Goal::position(2, DVec3::new(0.3, 0.2, 0.0))];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.1, 0.2];
        let e = TwoBoneSolver::new()
            .search(&p, &mut q, Search::budget(1))
            .unwrap_err();
        assert!(unsupported_reason(NAME, e).contains("'j1' to 'j2' has zero length"));
        assert_eq!(q, vec![0.1, 0.2]);
        let rig = planar(0.7, 0.0, None);
        let p = Problem::new(&rig, &goal);
        let e = TwoBoneSolver::new().solutions(&p, &q).unwrap_err();
        assert!(unsupported_reason(NAME, e).contains("'j2' to 'tip' has zero length"));

        // target at the root with equal bones: folded onto it exactly
        let rig = planar(0.5, 0.5, None);
        let goal = [Goal::position(2, DVec3::ZERO)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.4, 0.3];
        let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!(r.converged, "{r:?}");
        assert!(positions(&rig, &q)[2].length() < 1e-9);
        // unequal bones: folded as far as it goes
        let rig = arm(BallLimits::FREE, None);
        let root = positions(&rig, &rig.rest_pose())[1];
        let goal = [Goal::position(4, root)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.2, 0.1, 0.0, 0.5, 0.0, 0.0, 0.0];
        let r = search_once(&mut TwoBoneSolver::new().with_pole(Some(root)), &p, &mut q);
        assert!(r.converged, "{r:?}");
        // unequal bones (the wrist bent shortens the lower one): folded as far as it goes
        let mut q = vec![0.2, 0.1, 0.0, 0.5, 0.0, 0.0, 1.2];
        let pos = positions(&rig, &q);
        let (l1, l2) = (pos[2].distance(root), pos[4].distance(pos[2]));
        let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!(
            !r.converged && (r.residual.position - (l1 - l2).abs()).abs() < 1e-9,
            "{r:?}"
        );
        // the core with the target at the root, a pole on the line and the end on the hinge
        let tb = TwoBone {
            root: DVec3::ZERO,
            mid: DVec3::X,
            end: DVec3::X + DVec3::Z,
            hinge: DVec3::Z,
            target: DVec3::ZERO,
            pole: Some(DVec3::X * 2.0),
            root_joint: RootJoint::Ball,
        };
        let out = tb.solve().unwrap();
        assert!(!out.reached && out.error.is_finite());
        for s in out.solutions {
            assert_eq!(s.mid_angle, 0.0);
            assert!(s.end.is_finite() && s.root_rotation.is_finite());
        }
    }

    #[test]
    fn unsupported_problems_say_why() {
        let rig = planar(1.0, 0.7, None);
        let goals = [Goal::position(2, DVec3::X), Goal::position(1, DVec3::Y)];
        let solver = TwoBoneSolver::new();
        let e = solver.check(&Problem::new(&rig, &goals)).unwrap_err();
        assert!(unsupported_reason(NAME, e).contains("one goal at a time, and there are 2"));
        let e = solver.check(&Problem::new(&rig, &[])).unwrap_err();
        assert!(unsupported_reason(NAME, e).contains("there is none"));
        let pose = [Goal::pose(2, DVec3::X, DQuat::IDENTITY)];
        let e = solver.check(&Problem::new(&rig, &pose)).unwrap_err();
        assert!(unsupported_reason(NAME, e).contains("pose goal"));
        // step and solve check before iterating
        let mut q = vec![0.0, 0.0];
        assert!(step(
            &mut TwoBoneSolver::new(),
            &Problem::new(&rig, &pose),
            &mut q,
            1
        )
        .is_err());
        assert_eq!(
            TwoBoneSolver::new().check(&Problem::new(&rig, &[Goal::position(7, DVec3::X)])),
            Err(IkError::NoSuchEffector {
                goal: 0,
                effector: 7
            })
        );

        // a ball-only chain has no pin to bend
        let balls = Rig::new(vec![
            Joint::new("a", None, Trs::IDENTITY, ball(BallLimits::FREE)),
            Joint::new("b", Some(0), at(DVec3::Y), ball(BallLimits::FREE)),
            Joint::new("tip", Some(1), at(DVec3::Y), JointKind::Fixed),
        ])
        .unwrap();
        let goal = [Goal::position(2, DVec3::X)];
        let e = solver.check(&Problem::new(&balls, &goal)).unwrap_err();
        let msg = unsupported_reason(NAME, e);
        assert!(
            msg.contains("no unlocked pin") && msg.contains("'tip'"),
            "{msg}"
        );

        // a pin with nothing to swing it: no root
        let goal = [Goal::position(2, DVec3::X)];
        let locked = [true, false, false];
        let p = Problem {
            locked: &locked,
            ..Problem::new(&rig, &goal)
        };
        let msg = unsupported_reason(NAME, solver.check(&p).unwrap_err());
        assert!(msg.contains("above the mid joint 'j2'"), "{msg}");

        // a root pin not parallel to the hinge is not a planar two-bone chain
        let skew = Rig::new(vec![
            Joint::new("yaw", None, Trs::IDENTITY, pin(DVec3::Y, None)),
            Joint::new("elbow", Some(0), at(DVec3::X), pin(DVec3::Z, None)),
            Joint::new("tip", Some(1), at(DVec3::X), JointKind::Fixed),
        ])
        .unwrap();
        let msg = unsupported_reason(NAME, solver.check(&Problem::new(&skew, &goal)).unwrap_err());
        assert!(msg.contains("parallel"), "{msg}");

        // a locked elbow is held: the next pin up becomes the mid joint, if there is one
        let three = Rig::new(vec![
            Joint::new("j0", None, Trs::IDENTITY, pin(DVec3::Z, None)),
            Joint::new("j1", Some(0), at(DVec3::X), pin(DVec3::Z, None)),
            Joint::new("j2", Some(1), at(DVec3::X), pin(DVec3::Z, None)),
            Joint::new("tip", Some(2), at(DVec3::X), JointKind::Fixed),
        ])
        .unwrap();
        let goal = [Goal::position(3, DVec3::new(1.5, 1.0, 0.0))];
        let locked = [false, false, true];
        let p = Problem {
            locked: &locked,
            ..Problem::new(&three, &goal)
        };
        assert_eq!(
            TwoBoneSolver::chain(&p),
            Ok(TwoBoneChain {
                root: 0,
                mid: 1,
                effector: 3
            })
        );
        let mut q = vec![0.1, 0.2, 0.3];
        let r = search_once(&mut TwoBoneSolver::new(), &p, &mut q);
        assert!(r.converged && q[2] == 0.3, "{r:?} {q:?}");
    }

    #[test]
    fn lecture_and_planar_assets() {
        let rig = crate::ik::test_kit::planar2();
        let tip = rig.find("tip").unwrap();
        let goal = [Goal::position(tip, DVec3::new(0.5, 0.9, 0.0))];
        let p = Problem::new(&rig, &goal);
        let mut q = rig.rest_pose();
        let r = solve(
            &mut TwoBoneSolver::new(),
            &p,
            &mut q,
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(r.converged && r.iterations == 1, "{r:?}");

        // lecture4: theta3 bends, theta2b (parallel) swings; theta1 and the prism are the base
        let rig = crate::ik::test_kit::lecture4();
        let tip = rig.find("tip").unwrap();
        let goal = [Goal::position(tip, DVec3::ZERO)];
        let chain = TwoBoneSolver::chain(&Problem::new(&rig, &goal)).unwrap();
        assert_eq!(rig.joint(chain.mid).name, "theta3");
        assert_eq!(rig.joint(chain.root).name, "theta2b");
        // a target the sub-chain can reach (made by moving only those two joints) is reached
        let mut truth = rig.rest_pose();
        truth[0] = 0.4;
        truth[1] = 0.2;
        truth[2] = 0.9;
        truth[3] = -1.1;
        let target = positions(&rig, &truth)[tip];
        let goal = [Goal::position(tip, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = truth.clone();
        q[2] = 0.0;
        q[3] = 0.3;
        let r = solve(
            &mut TwoBoneSolver::new(),
            &p,
            &mut q,
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(r.converged, "{r:?}");
        assert_eq!(&q[..2], &truth[..2]);
    }

    /// The per-frame chase: a target circling in front of the humanoid's left shoulder is
    /// followed one analytic step per frame, without jumps.
    #[test]
    fn chase_is_smooth() {
        let rig = crate::ik::test_kit::humanoid();
        let hand = rig.find("hand_l").unwrap();
        let shoulder = rig.find("shoulder_l").unwrap();
        let mut q = rig.rest_pose();
        let centre = positions(&rig, &q)[shoulder] + DVec3::new(0.25, -0.1, 0.3);
        let mut solver = TwoBoneSolver::new();
        let mut last = q.clone();
        for frame in 0..400 {
            let a = frame as f64 * 0.02;
            let target = centre + 0.15 * DVec3::new(a.cos(), a.sin(), 0.3 * (2.0 * a).sin());
            let goal = [Goal::position(hand, target)];
            let r = step(&mut solver, &Problem::new(&rig, &goal), &mut q, 1).unwrap();
            assert!(r.converged, "frame {frame}: {r:?}");
            let jump = q
                .iter()
                .zip(&last)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            // (frame 0 acquires the target from the rest pose)
            assert!(
                frame == 0 || jump < 0.1,
                "frame {frame}: a joint jumped by {jump}"
            );
            last.clone_from(&q);
        }
    }

    #[test]
    fn humanoid_arm_and_leg() {
        let rig = crate::ik::test_kit::humanoid();
        let mut rng = SmallRng::seed_from_u64(21);
        for (effector, root, mid) in [
            ("hand_l", "shoulder_l", "elbow_l"),
            ("hand_r", "shoulder_r", "elbow_r"),
            ("foot_l", "hip_l", "knee_l"),
            ("foot_r", "hip_r", "knee_r"),
        ] {
            let e = rig.find(effector).unwrap();
            let probe = [Goal::position(e, DVec3::ZERO)];
            let chain = TwoBoneSolver::chain(&Problem::new(&rig, &probe)).unwrap();
            assert_eq!(rig.joint(chain.root).name, root);
            assert_eq!(rig.joint(chain.mid).name, mid);
            let (rr, mr) = (rig.dof_range(chain.root), rig.dof_range(chain.mid));
            let mut reached = 0;
            for _ in 0..50 {
                // a reachable point: move the root and mid joints of the rest pose within limits
                let mut truth = rig.rest_pose();
                for d in rr.clone() {
                    truth[d] = rng.random_range(-0.8..0.8);
                }
                truth[mr.start] = rng.random_range(0.2..2.3);
                crate::ik::limits::project(&rig, &mut truth);
                let target = positions(&rig, &truth)[e];
                let goal = [Goal::position(e, target)];
                let p = Problem::new(&rig, &goal);
                let mut q = rig.rest_pose();
                let r = solve(
                    &mut TwoBoneSolver::new(),
                    &p,
                    &mut q,
                    &SolveOptions::default(),
                )
                .unwrap();
                assert!(within_limits(&rig, &q, 1e-9));
                // only the chain moved
                let rest = rig.rest_pose();
                for (d, (a, b)) in q.iter().zip(&rest).enumerate() {
                    if !rr.contains(&d) && !mr.contains(&d) {
                        assert_eq!(a, b, "entry {d} moved");
                    }
                }
                if r.converged {
                    assert!((positions(&rig, &q)[e] - target).length() < 1e-9);
                    reached += 1;
                }
            }
            assert_eq!(reached, 50, "{effector}: {reached}/50 reached");
        }
        // the head has no pin above it; four goals are not one
        let head = [Goal::position(rig.find("head").unwrap(), DVec3::Y)];
        let msg = unsupported_reason(
            NAME,
            TwoBoneSolver::new()
                .check(&Problem::new(&rig, &head))
                .unwrap_err(),
        );
        assert!(msg.contains("'head'"), "{msg}");
    }
}
