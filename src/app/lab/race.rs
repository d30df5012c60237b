//! The race: every method of [`Method::ALL`] from the same start towards the same goals, on
//! copies of the document's pose, with a timed [`ik::solve`] per method.

use std::sync::mpsc;
use std::time::Instant;

use crate::app::document::Document;
use crate::app::SolverSettings;
use crate::ik::{
    self, Goal, IkError, Method, Problem, Search, SearchMode, SolveOptions, Tolerance,
};
use crate::kinematics::Rig;

/// Everything one race needs, owned (it runs on a worker thread).
#[derive(Clone, Debug)]
pub struct RaceSetup {
    /// A copy of the document's rig.
    pub rig: Rig,
    /// The enabled goals, as the solver sees them.
    pub goals: Vec<Goal>,
    /// Per joint: excluded from IK.
    pub locked: Vec<bool>,
    /// When a goal counts as reached (the Solver panel's tolerance).
    pub tolerance: Tolerance,
    /// The common start pose (the document's pose when the race was started).
    pub start: Vec<f64>,
    /// Iteration cap of every method.
    pub iterations: usize,
    /// The app's solver settings (`lm` uses its initial damping).
    pub settings: SolverSettings,
}

impl RaceSetup {
    /// A race from the document's current pose towards its enabled goals.
    #[must_use]
    pub fn from_document(doc: &Document, settings: &SolverSettings, iterations: usize) -> Self {
        Self {
            rig: doc.rig().clone(),
            goals: doc.solver_goals(),
            locked: doc.locked.clone(),
            tolerance: settings.tolerance(),
            start: doc.q.clone(),
            iterations: iterations.max(1),
            settings: settings.clone(),
        }
    }
}

/// One method's run.
#[derive(Clone, Debug, PartialEq)]
pub struct RaceRun {
    /// Largest position error (mm) at the start (index 0) and after each iteration, up to
    /// convergence or the iteration cap.
    pub curve: Vec<f64>,
    /// Whether the goals were met within the cap.
    pub converged: bool,
    /// Iterations to convergence (`None`: not within the cap).
    pub iterations: Option<usize>,
    /// The iteration after which the method stalled short of the goals (no step lowered the
    /// cost: a local minimum, or an unreachable goal), if it did.
    pub stalled_at: Option<usize>,
    /// Wall time of a separate [`ik::solve`] from the same start (no restarts, same cap), the
    /// best of [`RACE_TIMING_REPEATS`], when that solve converged.
    pub solve_us: Option<f64>,
    /// Iterations the (last) timed solve used.
    pub solve_iterations: usize,
    /// Whether the timed solve converged.
    pub solve_converged: bool,
    /// Residual (largest position error, mm) where the curve ended.
    pub final_mm: f64,
    /// Largest orientation error (rad) where the curve ended (pose goals).
    pub final_orientation: f64,
}

/// How a method did in the race.
#[derive(Clone, Debug, PartialEq)]
pub enum RaceOutcome {
    /// The method ran: its curve and timings.
    Ran(RaceRun),
    /// The method's [`Solver::check`] refused the problem; the reason.
    Unsupported(String),
    /// Any other error (bad goals, unknown solver).
    Failed(String),
}

/// One row of the race.
#[derive(Clone, Debug, PartialEq)]
pub struct RaceEntry {
    /// The method.
    pub method: Method,
    /// How it did.
    pub outcome: RaceOutcome,
}

impl RaceEntry {
    /// The run, if the method ran.
    #[must_use]
    pub fn run(&self) -> Option<&RaceRun> {
        match &self.outcome {
            RaceOutcome::Ran(r) => Some(r),
            _ => None,
        }
    }
}

/// A finished race.
#[derive(Clone, Debug, PartialEq)]
pub struct RaceResults {
    /// One per method of [`Method::ALL`], in that order.
    pub entries: Vec<RaceEntry>,
    /// The cap every method ran under.
    pub iterations: usize,
    /// The position tolerance (mm) convergence was judged by.
    pub tolerance_mm: f64,
    /// Goals raced towards.
    pub goals: usize,
    /// Wall time of the whole race (ms).
    pub elapsed_ms: f64,
}

/// Timed solves per method; the fastest counts (this machine is shared and noisy).
pub const RACE_TIMING_REPEATS: usize = 3;

/// Runs the race: for each method of [`Method::ALL`], a fresh solver, its `check`, then one
/// search of at most `setup.iterations` iterations ([`SearchMode::Converge`]) from
/// `setup.start`, its observer recording the residual after each iteration, then timed
/// [`ik::solve`] calls from the same start. Works on copies: nothing outside `setup` changes.
#[must_use]
pub fn run_race(setup: &RaceSetup) -> RaceResults {
    let t0 = Instant::now();
    let problem = Problem {
        rig: &setup.rig,
        goals: &setup.goals,
        locked: &setup.locked,
        tolerance: setup.tolerance,
    };
    let entries = Method::ALL
        .into_iter()
        .map(|method| RaceEntry {
            method,
            outcome: race_one(method, &problem, setup),
        })
        .collect();
    RaceResults {
        entries,
        iterations: setup.iterations,
        tolerance_mm: setup.tolerance.position * 1e3,
        goals: setup.goals.len(),
        elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
    }
}

fn race_one(method: Method, problem: &Problem, setup: &RaceSetup) -> RaceOutcome {
    let fail = |e: IkError| match e {
        IkError::Unsupported { reason, .. } => RaceOutcome::Unsupported(reason),
        other => RaceOutcome::Failed(other.to_string()),
    };
    let mut solver = setup.settings.params.build(method);
    if let Err(e) = problem
        .validate(&setup.start)
        .and_then(|()| solver.check(problem))
    {
        return fail(e);
    }
    let Curve {
        curve,
        iterations,
        stalled_at,
        last,
    } = match observed_curve(solver.as_mut(), problem, setup) {
        Ok(c) => c,
        Err(e) => return fail(e),
    };
    // The clock: separate solves from the same start, as a user of `ik::solve` would call it.
    let opts = SolveOptions {
        max_iterations: Some(setup.iterations),
        restarts: None,
        ..SolveOptions::default()
    };
    let mut best_us = f64::INFINITY;
    let (mut solve_iterations, mut solve_converged) = (0, false);
    for _ in 0..RACE_TIMING_REPEATS {
        let mut q2 = setup.start.clone();
        match ik::solve(solver.as_mut(), problem, &mut q2, &opts) {
            Ok(r) => {
                best_us = best_us.min(r.elapsed.as_secs_f64() * 1e6);
                solve_iterations = r.iterations;
                solve_converged = r.converged;
            }
            Err(e) => return fail(e),
        }
    }
    RaceOutcome::Ran(RaceRun {
        converged: iterations.is_some(),
        iterations,
        stalled_at,
        solve_us: solve_converged.then_some(best_us),
        solve_iterations,
        solve_converged,
        final_mm: last.position * 1e3,
        final_orientation: last.orientation,
        curve,
    })
}

/// One search's path, as [`observed_curve`] records it.
struct Curve {
    /// Largest position error (mm) at the projected start and after every iteration.
    curve: Vec<f64>,
    /// Iterations to convergence (`None`: not within the cap).
    iterations: Option<usize>,
    /// The iteration after which no step lowered the cost, short of the goals.
    stalled_at: Option<usize>,
    /// The residual where the search ended.
    last: ik::Residual,
}

/// The curve of one search: the residual at the projected start and after every iteration of
/// the very search [`ik::solve`] runs (a fresh, reset solver, [`SearchMode::Converge`], the
/// race's cap, no restarts), as its observer sees them.
fn observed_curve(
    solver: &mut dyn ik::Solver,
    problem: &Problem,
    setup: &RaceSetup,
) -> Result<Curve, IkError> {
    let mut q = setup.start.clone();
    crate::ik::limits::project(problem.rig, &mut q);
    let r0 = ik::evaluate(problem, &q, 1.0);
    let mut curve = Vec::with_capacity(setup.iterations + 1);
    curve.push(r0.position * 1e3);
    if r0.within(&problem.tolerance) {
        return Ok(Curve {
            curve,
            iterations: Some(0),
            stalled_at: None,
            last: r0,
        });
    }
    let mut last = r0;
    solver.reset();
    let mut observe = |r: &ik::Residual| {
        curve.push(r.position * 1e3);
        last = *r;
    };
    let search = Search::new(setup.iterations, SearchMode::Converge).observed(&mut observe);
    let report = solver.search(problem, &mut q, search)?;
    let stalled_at =
        (!report.converged && report.iterations < setup.iterations).then_some(report.iterations);
    Ok(Curve {
        curve,
        iterations: report.converged.then_some(report.iterations),
        stalled_at,
        last,
    })
}

/// The race window's state: settings, the running race and the last results.
#[derive(Debug)]
pub struct RaceState {
    /// Iteration cap K.
    pub iterations: usize,
    /// The last finished race.
    pub results: Option<RaceResults>,
    running: Option<mpsc::Receiver<RaceResults>>,
}

impl Default for RaceState {
    fn default() -> Self {
        Self {
            iterations: 100,
            results: None,
            running: None,
        }
    }
}

impl RaceState {
    /// Starts a race on a worker thread (the window stays responsive); a running race is
    /// abandoned. Falls back to running it here if no thread can be started.
    pub fn start(&mut self, setup: RaceSetup) {
        let (tx, rx) = mpsc::channel();
        let fallback = setup.clone();
        let spawned = std::thread::Builder::new()
            .name("ik race".into())
            .spawn(move || {
                // The receiver may be gone (a newer race, or the app closed): nothing to do then.
                let _ = tx.send(run_race(&setup));
            });
        match spawned {
            Ok(_) => self.running = Some(rx),
            Err(e) => {
                log::warn!("could not start the race thread ({e}); racing on the UI thread");
                self.run_blocking(&fallback);
            }
        }
    }

    /// Runs a race to the end on this thread.
    pub fn run_blocking(&mut self, setup: &RaceSetup) {
        self.running = None;
        self.results = Some(run_race(setup));
    }

    /// Collects a finished race; returns whether one is still running.
    pub fn poll(&mut self) -> bool {
        let Some(rx) = &self.running else {
            return false;
        };
        match rx.try_recv() {
            Ok(results) => {
                log::info!(
                    "race: {} methods, {} goal(s), K = {}, {:.1} ms",
                    results.entries.len(),
                    results.goals,
                    results.iterations,
                    results.elapsed_ms
                );
                self.results = Some(results);
                self.running = None;
                false
            }
            Err(mpsc::TryRecvError::Empty) => true,
            Err(mpsc::TryRecvError::Disconnected) => {
                log::warn!("the race thread ended without a result");
                self.running = None;
                false
            }
        }
    }

    /// Whether a race is running.
    #[must_use]
    pub fn is_running(&self) -> bool {
        self.running.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The residual (mm) after exactly k iterations, k = 1, 2, …: one [`ik::solve`] capped at k
    /// per point, each from the start (O(K²) iterations), until it converges or stops by itself.
    fn capped_curve(method: Method, problem: &Problem, setup: &RaceSetup) -> Vec<f64> {
        let mut solver = setup.settings.params.build(method);
        let mut start = setup.start.clone();
        crate::ik::limits::project(problem.rig, &mut start);
        let r0 = ik::evaluate(problem, &start, 1.0);
        let mut curve = vec![r0.position * 1e3];
        if r0.within(&problem.tolerance) {
            return curve;
        }
        for k in 1..=setup.iterations {
            let mut qk = setup.start.clone();
            let capped = SolveOptions {
                max_iterations: Some(k),
                restarts: None,
                ..SolveOptions::default()
            };
            let report = ik::solve(solver.as_mut(), problem, &mut qk, &capped).expect("solves");
            if report.iterations < k && !report.converged {
                break;
            }
            curve.push(report.residual.position * 1e3);
            if report.converged {
                break;
            }
        }
        curve
    }

    /// The observed search takes the very path of solves capped at 1, 2, … iterations: the
    /// observer sees what each capped solve would have returned, for every method.
    #[test]
    fn the_observed_curve_is_the_capped_solves_curve() {
        let mut compared = 0;
        for (rig, dx) in [
            ("humanoid", DVec3::new(-0.2, -0.15, 0.1)),
            ("arm7", DVec3::new(-0.1, 0.1, -0.15)),
            ("lecture4", DVec3::new(0.3, -0.2, 0.0)),
            ("tentacle", DVec3::new(0.2, -0.3, 0.2)),
            ("planar2", DVec3::new(5.0, 0.0, 0.0)),
        ] {
            let mut doc = Document::builtin(rig).expect("builtin");
            doc.goals[0].position += dx;
            let setup = RaceSetup::from_document(&doc, &SolverSettings::default(), 60);
            let results = run_race(&setup);
            let problem = Problem {
                rig: &setup.rig,
                goals: &setup.goals,
                locked: &setup.locked,
                tolerance: setup.tolerance,
            };
            for e in &results.entries {
                let Some(r) = e.run() else { continue };
                let oracle = capped_curve(e.method, &problem, &setup);
                assert_eq!(r.curve.len(), oracle.len(), "{rig} {}", e.method);
                for (k, (a, b)) in r.curve.iter().zip(&oracle).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                        "{rig} {} after {k} iterations: {a} observed, {b} capped",
                        e.method
                    );
                }
                compared += 1;
            }
        }
        assert!(compared >= 30, "only {compared} curves compared");
    }

    #[test]
    fn race_curves_and_timed_solves_agree() {
        for (rig, dx) in [
            ("humanoid", DVec3::new(-0.2, -0.15, 0.1)),
            ("arm7", DVec3::new(-0.1, 0.1, -0.15)),
            ("lecture4", DVec3::new(0.3, -0.2, 0.0)),
            ("tentacle", DVec3::new(0.2, -0.3, 0.2)),
        ] {
            let mut doc = Document::builtin(rig).expect("builtin");
            doc.goals[0].position += dx;
            let settings = SolverSettings::default();
            let setup = RaceSetup::from_document(&doc, &settings, 100);
            let results = run_race(&setup);
            for e in &results.entries {
                let r = match &e.outcome {
                    RaceOutcome::Ran(r) => r,
                    RaceOutcome::Unsupported(why) => {
                        assert!(!why.is_empty());
                        continue;
                    }
                    RaceOutcome::Failed(why) => panic!("{rig} {}: {why}", e.method),
                };
                // a converging curve is the timed solve's path, iteration by iteration (a
                // stalling one may give up elsewhere: the damping ramp restarts every call)
                assert_eq!(r.converged, r.solve_converged, "{rig} {}", e.method);
                if r.converged {
                    assert_eq!(r.iterations, Some(r.solve_iterations), "{rig} {}", e.method);
                    assert_eq!(r.curve.len() - 1, r.solve_iterations);
                    assert!(r.solve_us.is_some());
                } else {
                    assert!(r.solve_us.is_none());
                }
                assert!(r.curve.len() <= 101 && r.curve.iter().all(|v| v.is_finite()));
            }
        }
    }
}
