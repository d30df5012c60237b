//! The solver interface, shared reports, and the restart driver.

use std::time::{Duration, Instant};

use glam::DVec3;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

use super::goal::{Goal, Tolerance};
use super::limits;
use super::residual::Residual;
use super::search::{Search, SearchMode};
use super::{IkError, LevenbergMarquardt, Method};
use crate::kinematics::{JointKind, Rig};

/// The tunable settings of every method (what the app's solver panel edits); [`Self::build`]
/// makes the solver of one method with its settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SolverParams {
    pub lm: super::LmSettings,
    pub dls: super::DlsSettings,
    pub jt: super::JtSettings,
    pub pinv: super::PinvSettings,
    pub sdls: super::SdlsSettings,
    /// CCD's sweep extrapolation.
    pub ccd_extrapolate: bool,
    /// FABRIK's iteration extrapolation.
    pub fabrik_extrapolate: bool,
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            lm: super::LmSettings::default(),
            dls: super::DlsSettings::default(),
            jt: super::JtSettings::default(),
            pinv: super::PinvSettings::default(),
            sdls: super::SdlsSettings::default(),
            ccd_extrapolate: super::Ccd::default().extrapolate,
            fabrik_extrapolate: super::Fabrik::default().extrapolate,
        }
    }
}

impl SolverParams {
    /// Why these settings cannot be used, if they cannot: every number must be finite and not
    /// negative (what settings read back from a saved session must pass).
    pub fn check(&self) -> Result<(), String> {
        fn walk(v: &serde_json::Value, path: &str) -> Result<(), String> {
            match v {
                serde_json::Value::Number(n) => match n.as_f64() {
                    Some(x) if x.is_finite() && x >= 0.0 => Ok(()),
                    _ => Err(format!(
                        "{path} = {}",
                        n.as_f64()
                            .map_or_else(|| n.to_string(), crate::io::numbers::short)
                    )),
                },
                // serde_json writes NaN and infinities as null
                serde_json::Value::Null => Err(format!("{path} is not a number")),
                serde_json::Value::Object(m) => m
                    .iter()
                    .try_for_each(|(k, v)| walk(v, &format!("{path}.{k}"))),
                serde_json::Value::Array(a) => a
                    .iter()
                    .enumerate()
                    .try_for_each(|(i, v)| walk(v, &format!("{path}[{i}]"))),
                _ => Ok(()),
            }
        }
        let v = serde_json::to_value(self).map_err(|e| e.to_string())?;
        walk(&v, "params")
    }

    /// The solver of `method` with these settings.
    #[must_use]
    pub fn build(&self, method: Method) -> Box<dyn Solver> {
        match method {
            Method::Lm => Box::new(LevenbergMarquardt::new(self.lm)),
            Method::Dls => Box::new(super::DampedLeastSquares::new(self.dls)),
            Method::Jt => Box::new(super::JacobianTranspose::new(self.jt)),
            Method::Pinv => Box::new(super::PseudoInverse::new(self.pinv)),
            Method::Sdls => Box::new(super::SelectivelyDampedLeastSquares::new(self.sdls)),
            Method::Ccd => {
                let mut s = super::Ccd::default();
                s.extrapolate = self.ccd_extrapolate;
                Box::new(s)
            }
            Method::Fabrik => {
                let mut s = super::Fabrik::default();
                s.extrapolate = self.fabrik_extrapolate;
                Box::new(s)
            }
            Method::TwoBone => Box::new(super::TwoBoneSolver::default()),
        }
    }
}

/// What to solve: a rig, its goals, which joints are locked, and when a goal counts as reached.
#[derive(Clone, Copy, Debug)]
pub struct Problem<'a> {
    pub rig: &'a Rig,
    pub goals: &'a [Goal],
    /// Per joint: excluded from IK (held at its current value). Empty = none locked.
    pub locked: &'a [bool],
    pub tolerance: Tolerance,
}

impl<'a> Problem<'a> {
    /// A problem with nothing locked and the default tolerance.
    #[must_use]
    pub fn new(rig: &'a Rig, goals: &'a [Goal]) -> Self {
        Self {
            rig,
            goals,
            locked: &[],
            tolerance: Tolerance::default(),
        }
    }

    /// Per joint: whether it is on some goal's chain (from the goal's root, or the rig's root
    /// when it has none, down to its effector), or leads an unlocked mimic follower that is
    /// (the follower moves the chain through its leader's entry, wherever the leader is).
    /// Joints off every chain never move.
    #[must_use]
    pub fn on_chains(&self) -> Vec<bool> {
        let mut mark = self.chain_joints();
        for i in 0..mark.len() {
            if let Some(m) = self.rig.joint(i).kind.mimic() {
                if mark[i] && !self.is_locked(i) && m.leader < mark.len() {
                    mark[m.leader] = true;
                }
            }
        }
        mark
    }

    /// Per joint: whether it lies on some goal's chain itself (what [`Self::on_chains`] marks
    /// before it adds the leaders of followers).
    #[must_use]
    fn chain_joints(&self) -> Vec<bool> {
        let mut mark = vec![false; self.rig.len()];
        for g in self.goals {
            let mut j = Some(g.effector).filter(|&e| e < self.rig.len());
            while let Some(i) = j {
                mark[i] = true;
                if Some(i) == g.root {
                    break;
                }
                j = self.rig.joint(i).parent;
            }
        }
        mark
    }

    /// The first mimic follower on some goal's chain, if any.
    #[must_use]
    pub fn follower_on_chains(&self) -> Option<usize> {
        let mark = self.chain_joints();
        (0..mark.len()).find(|&i| mark[i] && self.rig.joint(i).kind.mimic().is_some())
    }

    /// Whether joint `j` is locked.
    #[must_use]
    pub fn is_locked(&self, j: usize) -> bool {
        self.locked.get(j).copied().unwrap_or(false)
    }

    /// Whether the goals use more than one priority level.
    #[must_use]
    pub fn layered(&self) -> bool {
        self.goals
            .iter()
            .any(|g| g.priority != self.goals[0].priority)
    }

    /// Checks goals and pose.
    pub fn validate(&self, q: &[f64]) -> Result<(), IkError> {
        self.rig.check_pose(q)?;
        for (i, g) in self.goals.iter().enumerate() {
            g.validate(self.rig, i)?;
        }
        Ok(())
    }
}

/// What one call of [`Solver::search`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepReport {
    /// Iterations used (each linearises once and evaluates one trial pose).
    pub iterations: usize,
    /// Residual of the returned pose.
    pub residual: Residual,
    /// Whether every goal is within tolerance.
    pub converged: bool,
    /// Whether the search stopped because it stopped making progress (a local minimum, or an
    /// unreachable goal at its closest pose).
    pub stalled: bool,
}

/// A numeric IK method.
pub trait Solver {
    /// Which method this is.
    fn method(&self) -> Method;

    /// The name `--solver` knows it by.
    fn name(&self) -> &'static str {
        self.method().name()
    }

    /// Iterates from `q` (first projected onto the limits) for at most
    /// `search.max_iterations` under `search.mode`, leaving in `q` the best pose found — never
    /// worse than the projected start, never NaN — and showing every iteration to the search's
    /// observer. A method with a memory of its iterations carries it on only when
    /// `search.start` is [`Start::Continue`](super::Start::Continue).
    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        search: Search<'_>,
    ) -> Result<StepReport, IkError>;

    /// Forgets warm-start state (damping) and any memory of earlier searches, e.g. before a
    /// restart from an unrelated pose.
    fn reset(&mut self);

    /// Whether this method can solve `problem` at all (e.g. an analytic two-bone solver needs a
    /// two-bone chain; some methods cannot do pose goals or several effectors). Checked by
    /// [`solve`] and [`step`] before any iteration; the error says why.
    fn check(&self, _problem: &Problem) -> Result<(), IkError> {
        Ok(())
    }

    /// With restarts, how many iterations without halving the cost a search gets before it is
    /// abandoned for a fresh start: short for methods that converge fast near a solution, long
    /// for those that converge linearly.
    fn patience(&self) -> usize {
        8
    }

    /// The iteration cap of a search when the caller names none: long enough for this method
    /// to converge where it will (a first-order method needs more iterations than a
    /// Gauss–Newton one).
    fn max_iterations(&self) -> usize {
        DEFAULT_MAX_ITERATIONS
    }
}

/// The iteration cap of a search of most methods ([`Solver::max_iterations`]).
pub const DEFAULT_MAX_ITERATIONS: usize = 500;

/// The error of a method without a null space (`solver`) given goals on several priority levels.
pub(crate) fn refuse_layered(solver: &'static str, problem: &Problem) -> Result<(), IkError> {
    if problem.layered() {
        return Err(IkError::Unsupported {
            solver,
            reason: "the goals are on several priority levels, and only a method with a null \
                     space can keep a lower level from disturbing a higher one (use lm, dls or \
                     pinv, or put every goal on one level)"
                .to_string(),
        });
    }
    Ok(())
}

/// The error of a method that moves one joint at a time (`solver`) given a mimic follower on a
/// goal's chain: it cannot turn a follower, whose value its leader dictates, on its own.
pub(crate) fn refuse_mimic(solver: &'static str, problem: &Problem) -> Result<(), IkError> {
    if let Some(f) = problem.follower_on_chains() {
        let rig = problem.rig;
        let leader = rig
            .joint(f)
            .kind
            .mimic()
            .map_or("?", |m| rig.joint(m.leader).name.as_str());
        return Err(IkError::Unsupported {
            solver,
            reason: format!(
                "joint '{}' on a goal's chain mimics '{leader}', and {solver} moves one joint at \
                 a time, so it cannot honour the coupling (use lm, dls, pinv, sdls or jt)",
                rig.joint(f).name,
            ),
        });
    }
    Ok(())
}

/// One per-frame IK step: at most `iterations` iterations, warm-started from `q`, a fresh
/// search ([`Start::Fresh`](super::Start::Fresh)), unobserved.
pub fn step(
    solver: &mut dyn Solver,
    problem: &Problem,
    q: &mut [f64],
    iterations: usize,
) -> Result<StepReport, IkError> {
    step_with(solver, problem, q, Search::budget(iterations))
}

/// A per-frame step with the caller's [`Search`] (normally [`Search::budget`]): whether it
/// continues the last frame's search, and an observer that sees every iteration — the window's
/// chase runs its frame budget as one such call, its residual plot fed by the observer. Checks
/// the input and the method's [`Solver::check`] first, as [`step`] does.
pub fn step_with(
    solver: &mut dyn Solver,
    problem: &Problem,
    q: &mut [f64],
    search: Search<'_>,
) -> Result<StepReport, IkError> {
    problem.validate(q)?;
    solver.check(problem)?;
    solver.search(problem, q, search)
}

/// Random restarts for [`solve`]: until converged, the budget is spent, or (when set) the
/// searches are counted out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Restarts {
    /// Wall-clock budget for the whole solve, restarts included.
    pub budget: Duration,
    /// Seed of the restart sampler (the same seed gives the same restarts).
    pub seed: u64,
    /// At most this many searches in all, the first included (`None`: as many as the budget
    /// allows). A count does the same work however loaded the machine is.
    pub searches: Option<usize>,
}

impl Restarts {
    /// Restarts within a wall-clock `budget`.
    #[must_use]
    pub const fn timed(budget: Duration, seed: u64) -> Self {
        Self {
            budget,
            seed,
            searches: None,
        }
    }

    /// At most `searches` searches in all, whatever time they take.
    #[must_use]
    pub const fn counted(searches: usize, seed: u64) -> Self {
        Self {
            budget: Duration::MAX,
            seed,
            searches: Some(searches),
        }
    }
}

/// Options for [`solve`] (the default: the method's own iteration cap, no restarts).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveOptions {
    /// Iteration cap of each search (`None`: the method's own [`Solver::max_iterations`]).
    pub max_iterations: Option<usize>,
    /// Random restarts after a stalled search, `None` for a single search from the given pose.
    pub restarts: Option<Restarts>,
    /// With restarts: abandon a search after this many iterations without halving the cost
    /// (`None`: the method's own [`Solver::patience`]).
    pub patience: Option<usize>,
}

/// What [`solve`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveReport {
    /// Residual of the returned pose.
    pub residual: Residual,
    pub converged: bool,
    /// Iterations over all searches.
    pub iterations: usize,
    /// Searches run (1 + restarts).
    pub searches: usize,
    pub elapsed: Duration,
}

/// Solves to convergence from `q`; with restarts, samples new start poses inside the limits after
/// each stalled search until converged or the budget is spent. `q` receives the best pose found.
pub fn solve(
    solver: &mut dyn Solver,
    problem: &Problem,
    q: &mut [f64],
    opts: &SolveOptions,
) -> Result<SolveReport, IkError> {
    let start = Instant::now();
    problem.validate(q)?;
    solver.check(problem)?;
    solver.reset();
    let max_iterations = opts
        .max_iterations
        .unwrap_or_else(|| solver.max_iterations());
    let mode = if opts.restarts.is_some() {
        SearchMode::Patience(opts.patience.unwrap_or_else(|| solver.patience()))
    } else {
        SearchMode::Converge
    };
    let mut report = solver.search(problem, q, Search::new(max_iterations, mode))?;
    let mut out = SolveReport {
        residual: report.residual,
        converged: report.converged,
        iterations: report.iterations,
        searches: 1,
        elapsed: start.elapsed(),
    };
    let Some(restarts) = opts.restarts else {
        return Ok(out);
    };
    let mut rng = SmallRng::seed_from_u64(restarts.seed);
    let mut best = q.to_vec();
    let mut trial = q.to_vec();
    while !out.converged
        && start.elapsed() < restarts.budget
        && restarts.searches.is_none_or(|n| out.searches < n)
    {
        sample_pose(problem, &best, &mut rng, &mut trial);
        solver.reset();
        report = solver.search(problem, &mut trial, Search::new(max_iterations, mode))?;
        out.iterations += report.iterations;
        out.searches += 1;
        if report.converged
            || report
                .residual
                .better_than(&out.residual, &problem.tolerance)
        {
            best.copy_from_slice(&trial);
            out.residual = report.residual;
            out.converged = report.converged;
        }
    }
    q.copy_from_slice(&best);
    out.elapsed = start.elapsed();
    Ok(out)
}

/// A random pose inside the limits for the unlocked joints on the goals' chains (every other
/// joint keeps `keep`'s value):
/// limited pin and prism joints uniform in their range, unlimited pins uniform in `[-π, π]`,
/// unlimited prisms within ±1 of `keep`, ball joints a rotation vector uniform in the ball of
/// radius π/2 (then projected onto their limits), free joints keep their translation.
pub fn sample_pose(problem: &Problem, keep: &[f64], rng: &mut SmallRng, out: &mut [f64]) {
    use std::f64::consts::{FRAC_PI_2, PI};
    let rig = problem.rig;
    out.copy_from_slice(keep);
    let on_chains = problem.on_chains();
    for (i, j) in rig.joints().iter().enumerate() {
        // nothing off the goals' chains moves, restarts included
        if problem.is_locked(i) || !on_chains[i] {
            continue;
        }
        let r = rig.dof_range(i);
        let ball = |rng: &mut SmallRng| loop {
            let v = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.length_squared() <= 1.0 {
                return v * FRAC_PI_2;
            }
        };
        match &j.kind {
            // a follower owns no entry: it follows its leader's sample
            JointKind::Fixed | JointKind::Mimic { .. } => {}
            JointKind::Revolute { limits, .. } => {
                // a range wider than a few turns (or too wide to measure) is sampled within
                // two turns of the current value: any angle is reachable from there
                let (lo, hi) = match limits {
                    Some(l) => sampling_window(l.lo, l.hi, keep[r.start], 2.0 * PI),
                    None => (-PI, PI),
                };
                out[r.start] = uniform(rng, lo, hi);
            }
            JointKind::Prismatic { limits, .. } => {
                let (lo, hi) = match limits {
                    Some(l) => sampling_window(l.lo, l.hi, keep[r.start], 1.0),
                    None => (keep[r.start] - 1.0, keep[r.start] + 1.0),
                };
                out[r.start] = uniform(rng, lo, hi);
            }
            JointKind::Ball { limits } => {
                let v = limits::limit_ball(ball(rng), limits);
                out[r].copy_from_slice(&v.to_array());
            }
            JointKind::Free => {
                let v = ball(rng);
                out[r.start + 3..r.end].copy_from_slice(&v.to_array());
            }
        }
    }
}

/// A small random perturbation of `keep` into `out`, to leave a stationary point that is not a
/// solution (a straight arm whose goal lies on the arm's line, a joint resting on its limit with
/// the gradient pointing out of it): every unlocked DOF on the goals' chains moves by up to
/// `size` (radians for pin and ball joints, rig units for prism joints; free joints keep their
/// pose), then the pose is projected onto the limits.
pub fn perturb_pose(
    problem: &Problem,
    keep: &[f64],
    size: f64,
    rng: &mut SmallRng,
    out: &mut [f64],
) {
    let rig = problem.rig;
    out.copy_from_slice(keep);
    let on_chains = problem.on_chains();
    for (i, j) in rig.joints().iter().enumerate() {
        if problem.is_locked(i) || !on_chains[i] || matches!(j.kind, JointKind::Free) {
            continue;
        }
        for v in &mut out[rig.dof_range(i)] {
            *v += uniform(rng, -size, size);
        }
    }
    limits::project(rig, out);
}

/// Where to sample a limited DOF: its whole range `[lo, hi]` when that is at most `2·half`
/// wide, else the window `current ± half` clamped into the range (so that huge but finite
/// limits, `±1e308`, neither overflow the sampler nor send the joint out of sight).
fn sampling_window(lo: f64, hi: f64, current: f64, half: f64) -> (f64, f64) {
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    if hi - lo <= 2.0 * half {
        return (lo, hi);
    }
    let c = if current.is_finite() {
        current.clamp(lo, hi)
    } else {
        lo.max(-half).min(hi)
    };
    ((c - half).max(lo), (c + half).min(hi))
}

/// A uniform sample of `[lo, hi]` (`lo` itself for an empty or unmeasurable range).
fn uniform(rng: &mut SmallRng, lo: f64, hi: f64) -> f64 {
    if hi > lo && (hi - lo).is_finite() {
        rng.random_range(lo..=hi)
    } else {
        lo
    }
}

#[cfg(test)]
mod tests {
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::ik::test_kit::{planar, random_goals, random_pose, random_rig};
    use crate::ik::Goal;

    /// Every method shows the observer each iteration its report counts, in every mode, the
    /// last time with the report's residual (what the window's residual plot relies on).
    #[test]
    fn the_observer_sees_every_iteration_and_ends_on_the_report() {
        for method in Method::ALL {
            let mut rng = SmallRng::seed_from_u64(0x0b5e);
            let mut ran = 0;
            for trial in 0..30 {
                let (rig, goals) = if trial == 0 {
                    let rig = planar(2, 1.0, None);
                    (rig, vec![Goal::position(2, DVec3::new(0.3, 1.2, 0.0))])
                } else {
                    let n = rng.random_range(3..10);
                    let rig = random_rig(&mut rng, n, false);
                    let goals = random_goals(&mut rng, &rig, trial % 2 == 0, 0.3);
                    (rig, goals)
                };
                let problem = Problem::new(&rig, &goals);
                let mut solver = method.solver();
                if solver.check(&problem).is_err() {
                    continue;
                }
                let start = random_pose(&mut rng, &rig);
                for mode in [
                    SearchMode::Budget,
                    SearchMode::Converge,
                    SearchMode::Patience(3),
                ] {
                    let mut seen = Vec::new();
                    let mut observe = |r: &Residual| seen.push(*r);
                    let search = Search::new(12, mode).observed(&mut observe);
                    let mut q = start.clone();
                    let r = solver.search(&problem, &mut q, search).expect("valid");
                    let name = method.name();
                    assert_eq!(seen.len(), r.iterations, "{name} trial {trial} {mode:?}");
                    if let Some(last) = seen.last() {
                        assert_eq!(*last, r.residual, "{name} trial {trial} {mode:?}");
                    }
                }
                ran += 1;
            }
            assert!(ran > 0, "{}: no case ran", method.name());
        }
    }
}
