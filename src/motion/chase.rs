//! The chase: a solver running every frame towards a subject's goals, and what it knows of its
//! own progress — runtime state, never saved. The window chases its document's goals with it,
//! `track` its chain's targets, and a bake its clip's goals, frame by frame; each lends its
//! rig, pose and goals as a [`Subject`] for the frame.
//!
//! * **Converged** is judged on the goals proper: a pole (an elbow or knee hint) is rarely met
//!   exactly and never keeps the status on "solving".
//! * **Settled** (a goal out of reach): not converged, the pose no longer moves visibly (less
//!   than the caller's `visible` motion per frame — half a pixel of the window's view — for a
//!   few frames), and the goals' cost has not fallen by 1 % over the last [`STALL_FRAMES`]
//!   frames — or the step cannot move at all.
//! * **Recovery** ([`ChaseSettings::recover`], the window's): a stall may be a stationary point
//!   that is no solution (a straight arm whose goal lies along it: the gradient is zero there),
//!   so the pose is first perturbed a little (up to [`KICKS`] times, while each gains); a stall
//!   that no perturbation improves gets one rescue — a few random restarts of the goals'
//!   chains ([`RESCUE_SEARCHES`]), taken only when they reach every goal (a straight arm pinned
//!   on its limits, as a robot opens at zero) — and is then settled, the goals still short
//!   marked unreachable. A tracker turns recovery off: its frames must follow one another
//!   without jumps.
//! * The chase keeps running while the pose moves visibly even once converged, or while a pole
//!   still turns its limb (the poles' cost falls by more than 0.1 % a frame, however slowly the
//!   elbow moves), and idles when nothing moves.
//! * Its state follows the goals: adding, removing or enabling a goal, changing a chain or the
//!   solver restarts it (the solver's warm start, the stall detector, the marks); moving a goal
//!   wakes it (the next frame's search starts afresh).

use std::time::Instant;

use glam::{DQuat, DVec3};
use rand::rngs::SmallRng;
use rand::SeedableRng;

use crate::ik::{self, Problem, Solver};
use crate::kinematics::{FkCache, Rig};

/// Frames over which the goals' cost must fall by 1 % for the chase to count as moving on.
pub const STALL_FRAMES: usize = 10;
/// Frames in a row without visible motion before a stall may be declared.
const STILL_FRAMES: usize = 3;

/// How the chase runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChaseSettings {
    /// The most solver iterations a frame takes.
    pub iterations_per_frame: usize,
    /// When a goal counts as reached (a frame's search stops early within it).
    pub tolerance: ik::Tolerance,
    /// Whether a stall short of the goals is first perturbed and rescued (see the module docs).
    pub recover: bool,
}

/// One goal of a [`Subject`], as the chase sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    pub goal: ik::Goal,
    /// Whether it is chased at all (a disabled goal keeps its place in the order).
    pub enabled: bool,
    /// A pole (an elbow or knee hint): never judged met or unmet.
    pub pole: bool,
    /// Held where it was pinned: its orientation is never traded for its position.
    pub pinned: bool,
}

impl Target {
    /// An enabled goal that is neither a pole nor pinned.
    #[must_use]
    pub fn new(goal: ik::Goal) -> Self {
        Self {
            goal,
            enabled: true,
            pole: false,
            pinned: false,
        }
    }
}

/// What the chase moves for one frame: a rig, its pose and world transforms, every goal in the
/// caller's order (the chase's marks use that order), and the joints held still.
pub struct Subject<'a> {
    pub rig: &'a Rig,
    pub q: &'a mut Vec<f64>,
    /// World transforms of `q` (updated by the chase whenever it changes `q`).
    pub fk: &'a mut FkCache,
    pub goals: &'a [Target],
    pub locked: &'a [bool],
}

impl Subject<'_> {
    fn world(&self) -> &[glam::DAffine3] {
        self.fk.world()
    }

    fn update_fk(&mut self) {
        self.fk.update(self.rig, self.q);
    }

    /// Indices of the enabled goals, and those goals.
    fn enabled(&self) -> (Vec<usize>, Vec<ik::Goal>) {
        self.goals
            .iter()
            .enumerate()
            .filter(|(_, t)| t.enabled)
            .map(|(k, t)| (k, t.goal))
            .unzip()
    }
}

/// What one frame of the chase did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChaseReport {
    /// The largest position error of the goals proper (rig units).
    pub residual: f64,
    pub iterations: usize,
    /// Wall time of the IK step (µs).
    pub ik_us: f64,
    /// Every goal proper is met.
    pub converged: bool,
    /// Not converged, and no longer getting closer: a goal is out of reach.
    pub settled: bool,
    /// The largest distance a joint moved this frame (rig units).
    pub motion: f64,
}

/// The per-frame solver and its progress (see the module docs).
pub struct Chase {
    solver: Box<dyn Solver>,
    /// Per goal of the subject (its order): marked unreachable when the chase settled short.
    unreachable: Vec<bool>,
    /// The goals' cost over the last frames, newest last.
    costs: Vec<f64>,
    /// Frames in a row in which the pose did not move visibly.
    still: usize,
    /// Joint origins after the last frame, to measure motion.
    last: Vec<DVec3>,
    /// Whether the chase has work (else the app idles until the next input).
    active: bool,
    /// The poles' cost after the last frame (`None`: no poles, or a fresh start).
    pole_cost: Option<f64>,
    /// Perturbations left before a stall counts as settled (see [`KICKS`]).
    kicks_left: usize,
    /// Whether the one rescue of this stall was tried (see [`RESCUE_SEARCHES`]).
    rescued: bool,
    /// The pose and goals' cost before the last perturbation, while its outcome is pending.
    kicked_from: Option<(Vec<f64>, f64)>,
    /// The perturbations' sampler (seeded: the same session gives the same chase).
    rng: SmallRng,
    /// How the next frame's search starts: continuing the last frame's, unless the goals, the
    /// pose or the solver changed since (a restart, a wake, a perturbation).
    start: ik::Start,
    /// Per goal of the subject: the orientation the solver chases now, on its way to the
    /// goal's own (see [`EASE_STEP`]).
    eased: Vec<Option<DQuat>>,
    /// Per goal of the subject: the limits that stop a pose goal's orientation where the
    /// chase settled with its orientation short.
    limited: Vec<Vec<String>>,
}

/// The most a pose goal's orientation moves per frame on its way to a new target (rad, 5°): a
/// typed, pasted or snapped turn is followed as a drag of the ring would be, so the search stays
/// near the pose it starts from instead of leaping to a far branch of the arm.
const EASE_STEP: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// Small perturbations tried when the chase stalls short of its goals, before the goals still
/// short are marked unreachable: a stationary point that is no solution (a straight arm whose
/// goal lies along it, a joint on its limit) is left this way, while a goal truly out of reach
/// comes back to the same cost and is declared settled.
const KICKS: usize = 2;
/// Searches (the first from the stalled pose, then random restarts of the chains) of the rescue
/// tried once before a stall is settled; each capped at [`RESCUE_ITERATIONS`].
const RESCUE_SEARCHES: usize = 8;
const RESCUE_ITERATIONS: usize = 100;
/// How far a perturbation moves each DOF on the chains (radians; rig units for prism joints).
const KICK_SIZE: f64 = 0.05;

impl std::fmt::Debug for Chase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Chase")
            .field("solver", &self.solver.name())
            .field("active", &self.active)
            .field("unreachable", &self.unreachable)
            .finish_non_exhaustive()
    }
}

impl Chase {
    /// A chase with `solver`, active.
    #[must_use]
    pub fn new(solver: Box<dyn Solver>) -> Self {
        Self {
            solver,
            unreachable: Vec::new(),
            costs: Vec::with_capacity(STALL_FRAMES + 1),
            still: 0,
            last: Vec::new(),
            active: true,
            pole_cost: None,
            kicks_left: KICKS,
            rescued: false,
            kicked_from: None,
            rng: SmallRng::seed_from_u64(1),
            start: ik::Start::Fresh,
            eased: Vec::new(),
            limited: Vec::new(),
        }
    }

    /// The method now chasing.
    #[must_use]
    pub fn solver_name(&self) -> &'static str {
        self.solver.name()
    }

    /// Another method (the chase restarts).
    pub fn set_solver(&mut self, solver: Box<dyn Solver>) {
        self.solver = solver;
        self.restart();
    }

    /// The goals or the rig changed: forget the warm start, the stall detector and the marks.
    pub fn restart(&mut self) {
        self.solver.reset();
        self.eased.clear();
        self.wake();
    }

    /// A goal moved or something else asks for frames: forget the stall detector and the marks.
    pub fn wake(&mut self) {
        self.start = ik::Start::Fresh;
        self.unreachable.clear();
        self.costs.clear();
        self.still = 0;
        self.active = true;
        self.pole_cost = None;
        self.kicks_left = KICKS;
        self.rescued = false;
        self.kicked_from = None;
        self.limited.clear();
    }

    /// Stops until woken (paused).
    pub fn sleep(&mut self) {
        self.active = false;
    }

    /// Whether the chase has work.
    #[must_use]
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Per goal (the subject's order): marked unreachable.
    #[must_use]
    pub fn marks(&self) -> &[bool] {
        &self.unreachable
    }

    /// The limits that stop pose goal `k`'s orientation (the subject's order; empty unless the
    /// chase settled with its orientation short).
    #[must_use]
    pub fn limited_by(&self, k: usize) -> &[String] {
        self.limited.get(k).map_or(&[], Vec::as_slice)
    }

    /// Whether goal `k` (the subject's order) was found out of reach.
    #[must_use]
    pub fn is_unreachable(&self, k: usize) -> bool {
        self.unreachable.get(k).copied().unwrap_or(false)
    }

    /// Moves each enabled pose goal's orientation in `goals` (the subject's enabled goals, in
    /// order) at most [`EASE_STEP`] from where the solver chased it last frame (or from the
    /// effector's own rotation, for a goal not seen before) toward its target; whether any is
    /// still on its way.
    fn ease(&mut self, s: &Subject<'_>, enabled: &[usize], goals: &mut [ik::Goal]) -> bool {
        if self.eased.len() != s.goals.len() {
            self.eased = vec![None; s.goals.len()];
        }
        let world = s.world();
        let mut easing = false;
        for (&k, g) in enabled.iter().zip(goals.iter_mut()) {
            let Some(target) = g.orientation else {
                self.eased[k] = None;
                continue;
            };
            let from = self.eased[k].unwrap_or_else(|| {
                let m = world[g.effector].matrix3;
                DQuat::from_mat3(&glam::DMat3::from_cols(
                    m.x_axis.normalize_or_zero(),
                    m.y_axis.normalize_or_zero(),
                    m.z_axis.normalize_or_zero(),
                ))
                .normalize()
            });
            let angle = from.angle_between(target);
            let now = if angle.is_finite() && angle > EASE_STEP {
                easing = true;
                from.slerp(target, EASE_STEP / angle).normalize()
            } else {
                target
            };
            self.eased[k] = Some(now);
            g.orientation = Some(now);
        }
        easing
    }

    /// A stall short of the goals: undoes the last perturbation if it made things worse (and
    /// judges the stall again from there), else perturbs the pose while perturbations are left
    /// and the last one gained; `true` while the chase goes on, `false` once settled.
    fn kick(
        &mut self,
        s: &mut Subject<'_>,
        goals: &[ik::Goal],
        locked: &[bool],
        tolerance: ik::Tolerance,
        cost: f64,
    ) -> bool {
        let gained = self
            .kicked_from
            .as_ref()
            .is_none_or(|(_, before)| cost < 0.99 * before);
        if let Some((q, before)) = self.kicked_from.take() {
            if cost > before {
                // worse than before the perturbation: back there, and the stall is judged
                // again from there (never declared on the frame of a jump)
                *s.q = q;
                s.update_fk();
                self.start = ik::Start::Fresh;
                self.kicks_left = 0;
                self.costs.clear();
                self.still = 0;
                return true;
            }
        }
        if !gained || self.kicks_left == 0 {
            return self.rescue(s, goals, locked, tolerance);
        }
        self.kicks_left -= 1;
        let problem = Problem {
            rig: s.rig,
            goals,
            locked,
            tolerance,
        };
        let mut q = s.q.clone();
        ik::perturb_pose(&problem, &*s.q, KICK_SIZE, &mut self.rng, &mut q);
        self.kicked_from = Some((std::mem::replace(s.q, q), cost));
        s.update_fk();
        self.solver.reset();
        self.start = ik::Start::Fresh;
        self.costs.clear();
        self.still = 0;
        true
    }

    /// Settled with a pose goal's position short (its orientation out of reach with it): the
    /// position wins. A search with each such goal's orientation one priority level below its
    /// position ([`position_first`]; random restarts of the chains, as the rescue's) is kept
    /// when it brings those positions closer — within the tolerance, or at least halfway —
    /// and the orientation gets as close as the limits allow.
    fn position_wins(
        &mut self,
        s: &mut Subject<'_>,
        enabled: &[usize],
        goals: &[ik::Goal],
        locked: &[bool],
        tolerance: ik::Tolerance,
    ) {
        let short_of = |s: &Subject<'_>, goals: &[ik::Goal]| {
            enabled
                .iter()
                .zip(goals)
                .filter(|&(&k, g)| {
                    g.orientation.is_some() && !s.goals[k].pole && !s.goals[k].pinned
                })
                .map(|(_, g)| g.error(s.rig, s.world()).position.length())
                .fold(0.0, f64::max)
        };
        let before = short_of(s, goals);
        if before <= tolerance.position {
            return;
        }
        let split: Vec<bool> = enabled.iter().map(|&k| !s.goals[k].pinned).collect();
        let layered = position_first(goals, &split);
        let problem = Problem {
            rig: s.rig,
            goals: &layered,
            locked,
            tolerance,
        };
        let mut q = s.q.clone();
        let opts = ik::SolveOptions {
            max_iterations: Some(RESCUE_ITERATIONS),
            restarts: Some(ik::Restarts::counted(RESCUE_SEARCHES, 0x0050_5171)),
            patience: None,
        };
        if ik::solve(self.solver.as_mut(), &problem, &mut q, &opts).is_err() {
            // a method that cannot solve priority levels keeps the compromise
            self.solver.reset();
            return;
        }
        self.solver.reset();
        let kept = std::mem::replace(s.q, q);
        s.update_fk();
        let after = short_of(s, goals);
        if !(after <= tolerance.position || after <= 0.5 * before) {
            *s.q = kept;
            s.update_fk();
        }
    }

    /// The last resort before a stall is settled, once: random restarts of the goals' chains;
    /// `true` (the chase goes on from the new pose) only when they reach every goal.
    fn rescue(
        &mut self,
        s: &mut Subject<'_>,
        goals: &[ik::Goal],
        locked: &[bool],
        tolerance: ik::Tolerance,
    ) -> bool {
        if self.rescued {
            return false;
        }
        self.rescued = true;
        let problem = Problem {
            rig: s.rig,
            goals,
            locked,
            tolerance,
        };
        let mut q = s.q.clone();
        let opts = ik::SolveOptions {
            max_iterations: Some(RESCUE_ITERATIONS),
            restarts: Some(ik::Restarts::counted(RESCUE_SEARCHES, 0x005e_5c0e)),
            patience: None,
        };
        let reached =
            ik::solve(self.solver.as_mut(), &problem, &mut q, &opts).is_ok_and(|r| r.converged);
        self.solver.reset();
        if !reached {
            return false;
        }
        *s.q = q;
        s.update_fk();
        self.start = ik::Start::Fresh;
        self.costs.clear();
        self.still = 0;
        true
    }

    /// The largest motion of a joint since the last frame (infinite on the first), remembering
    /// this frame's positions.
    fn motion_since_last(&mut self, world: &[glam::DAffine3]) -> f64 {
        let motion = if self.last.len() == world.len() {
            world
                .iter()
                .zip(&self.last)
                .map(|(w, p)| (w.translation - *p).length())
                .fold(0.0, f64::max)
        } else {
            f64::INFINITY
        };
        self.last.clear();
        self.last.extend(world.iter().map(|w| w.translation));
        motion
    }

    /// Settled: the limits in the way of each pose goal short of its orientation, and which
    /// goals are marked unreachable (drawn red).
    fn mark_settled(
        &mut self,
        s: &Subject<'_>,
        enabled: &[usize],
        goals: &[ik::Goal],
        tolerance: ik::Tolerance,
    ) {
        let world = s.world();
        self.limited = vec![Vec::new(); s.goals.len()];
        for (&k, g) in enabled.iter().zip(goals) {
            let e = g.error(s.rig, world);
            let turned_short = e
                .orientation
                .is_some_and(|o| o.length() > tolerance.orientation);
            if turned_short && !s.goals[k].pole {
                self.limited[k] = ik::limits::in_the_way(s.rig, g, &*s.q)
                    .into_iter()
                    .map(|l| l.described(|j| s.rig.joint(j).name.clone()))
                    .collect();
            }
        }
        let tol = tolerance.position;
        self.unreachable = s
            .goals
            .iter()
            .map(|t| {
                let g = &t.goal;
                t.enabled
                    && !t.pole
                    && (s.world()[g.effector].transform_point3(g.point) - g.position).length() > tol
            })
            .collect();
    }

    /// One frame: one search of up to `settings.iterations_per_frame` iterations towards the
    /// enabled goals (joint `hold` held still: a slider being dragged), continuing the last
    /// frame's search unless something changed since, each iteration's residual shown to
    /// `observer`; `visible` is the motion per frame (rig units) below which the pose does not
    /// visibly move (half a pixel of the window's view).
    pub fn step(
        &mut self,
        s: &mut Subject<'_>,
        settings: &ChaseSettings,
        hold: Option<usize>,
        visible: f64,
        observer: Option<&mut dyn FnMut(&ik::Residual)>,
    ) -> Result<ChaseReport, ik::IkError> {
        let (enabled, mut goals) = s.enabled();
        if enabled.is_empty() {
            self.active = false;
            return Ok(ChaseReport {
                converged: true,
                ..ChaseReport::default()
            });
        }
        let easing = self.ease(s, &enabled, &mut goals);
        let mut locked = s.locked.to_vec();
        if let Some(l) = hold.and_then(|j| locked.get_mut(j)) {
            *l = true;
        }
        let tolerance = settings.tolerance;
        let problem = Problem {
            rig: s.rig,
            goals: &goals,
            locked: &locked,
            tolerance,
        };
        let before = s.q.clone();
        let t0 = Instant::now();
        let mut search =
            ik::Search::budget(settings.iterations_per_frame.max(1)).starting(self.start);
        if let Some(o) = observer {
            search = search.observed(o);
        }
        let iterations = ik::step_with(self.solver.as_mut(), &problem, s.q, search)?.iterations;
        self.start = ik::Start::Continue;
        let ik_us = t0.elapsed().as_secs_f64() * 1e6;
        let stuck = before == *s.q;
        s.update_fk();
        let motion = self.motion_since_last(s.world());
        let Measure {
            residual,
            cost,
            mut met,
            pole_cost,
        } = measure(s, &enabled, &goals, tolerance);
        self.still = if motion < visible { self.still + 1 } else { 0 };
        self.costs.push(cost);
        if self.costs.len() > STALL_FRAMES + 1 {
            self.costs.remove(0);
        }
        let no_progress =
            self.costs.len() > STALL_FRAMES && self.costs[STALL_FRAMES] >= 0.99 * self.costs[0];
        // a goal still easing toward its orientation is neither met nor settled
        met &= !easing;
        let mut settled = !easing && !met && (stuck || (self.still >= STILL_FRAMES && no_progress));
        let recover = settings.recover && hold.is_none();
        if settled && recover {
            // perturbations and restarts vary only the chains of the goals still short: a limb
            // whose goal holds keeps its pose
            let free = unmet_chains_only(s, &enabled, &goals, &locked, tolerance);
            settled = !self.kick(s, &goals, &free, tolerance, cost);
        }
        if settled && recover {
            self.position_wins(s, &enabled, &goals, &locked, tolerance);
        }
        if settled {
            self.mark_settled(s, &enabled, &goals, tolerance);
        }
        // a pole still turning its limb: its cost fell by more than 0.1 % this frame
        let turning = match (pole_cost, self.pole_cost) {
            (Some(now), Some(before)) => !stuck && now < 0.999 * before,
            (Some(_), None) => !stuck,
            _ => false,
        };
        self.pole_cost = pole_cost;
        // idle once nothing is left to do: met (or settled) and still, no pole turning
        self.active = easing || !(settled || (met && (self.still > 0 || stuck) && !turning));
        Ok(ChaseReport {
            residual,
            iterations,
            ik_us,
            converged: met,
            settled,
            motion,
        })
    }
}

/// What a frame's pose gives the goals proper (poles apart): their largest position error,
/// their summed cost, whether all are met; and the poles' summed cost, if there are poles.
struct Measure {
    residual: f64,
    cost: f64,
    met: bool,
    pole_cost: Option<f64>,
}

fn measure(
    s: &Subject<'_>,
    enabled: &[usize],
    goals: &[ik::Goal],
    tolerance: ik::Tolerance,
) -> Measure {
    let world = s.world();
    let mut m = Measure {
        residual: 0.0,
        cost: 0.0,
        met: true,
        pole_cost: None,
    };
    for (&k, g) in enabled.iter().zip(goals) {
        let e = g.error(s.rig, world);
        if s.goals[k].pole {
            *m.pole_cost.get_or_insert(0.0) += e.cost(g.weight, 1.0);
            continue;
        }
        let dp = e.position.length();
        let da = e.orientation.map_or(0.0, DVec3::length);
        m.residual = m.residual.max(dp);
        m.cost += e.cost(g.weight, 1.0);
        m.met &= dp <= tolerance.position && da <= tolerance.orientation;
    }
    m
}

/// `locked` with every joint locked that is not on the chain of an enabled goal still short of
/// its target (poles aside): what a perturbation or a restart may vary.
fn unmet_chains_only(
    s: &Subject<'_>,
    enabled: &[usize],
    goals: &[ik::Goal],
    locked: &[bool],
    tolerance: ik::Tolerance,
) -> Vec<bool> {
    let world = s.world();
    let unmet: Vec<ik::Goal> = enabled
        .iter()
        .zip(goals)
        .filter(|&(&k, g)| {
            let e = g.error(s.rig, world);
            !s.goals[k].pole
                && (e.position.length() > tolerance.position
                    || e.orientation
                        .is_some_and(|o| o.length() > tolerance.orientation))
        })
        .map(|(_, g)| *g)
        .collect();
    let on = Problem {
        rig: s.rig,
        goals: &unmet,
        locked,
        tolerance,
    }
    .on_chains();
    (0..s.rig.len())
        .map(|i| locked.get(i).copied().unwrap_or(false) || !on[i])
        .collect()
}

/// `goals` with each pose goal that `split` marks split in two: its position at its own
/// priority (where it stands), its orientation one level below — so that where both cannot be
/// met, the position is, and the orientation gets as close as the limits allow.
fn position_first(goals: &[ik::Goal], split: &[bool]) -> Vec<ik::Goal> {
    let splits = |i: usize, g: &ik::Goal| g.orientation.is_some() && split.get(i) == Some(&true);
    let mut out: Vec<ik::Goal> = goals
        .iter()
        .enumerate()
        .map(|(i, g)| {
            if splits(i, g) {
                ik::Goal {
                    orientation: None,
                    ..*g
                }
            } else {
                *g
            }
        })
        .collect();
    out.extend(
        goals
            .iter()
            .enumerate()
            .filter(|&(i, g)| splits(i, g))
            .map(|(_, g)| ik::Goal {
                priority: (g.priority + 1).min(ik::MAX_PRIORITY),
                ..*g
            }),
    );
    out
}
