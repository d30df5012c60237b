//! The solver lab: what the lab views compute, apart from how they are drawn.
//!
//! * [`ResidualHistory`] — the chase's residual, one entry per iteration (the chase's search
//!   records each through its observer, [`ik::Search::observed`]).
//! * [`run_race`] — every method of [`Method::ALL`] from the same start towards the same goals,
//!   on copies of the document's pose, with a timed [`ik::solve`] per method.
//! * [`JacobianAnalysis`] — the Jacobian of the current goals at the current pose, its singular
//!   values and condition number, and the focus effector's manipulability ellipsoid and
//!   columns (drawn in the viewport through [`LabOverlay`]).
//! * Two-bone ghosts — both analytic elbow solutions as ghost skeletons.
//! * [`ReachCloud`] — effector positions over random poses inside the limits of the chain that
//!   moves it, recomputed only when the rig, the effector or the locks change.
//!
//! Nothing here draws: the panels in [`super::panels`] do, and [`LabOverlay::push_into`] adds the
//! 3D parts to the viewport's [`SceneView`].

use std::collections::VecDeque;
use std::sync::mpsc;
use std::time::Instant;

use glam::{DAffine3, DVec3, Vec3};
use nalgebra::DMatrix;
use rand::rngs::SmallRng;
use rand::SeedableRng;

use super::document::{Document, GoalMode, Selection};
use super::SolverSettings;
use crate::ik::{self, Goal, IkError, Method, Problem, SolveOptions, Tolerance, TwoBoneSolver};
use crate::kinematics::{jacobian, local_transform, EffectorRows, JacobianSpace, JointKind, Rig};
use crate::render::{SceneView, Srgba};

/// Iterations the live residual plot keeps.
pub const HISTORY_LEN: usize = 600;
/// Smallest residual the log-scale plots show (mm); exact zeros are drawn here.
pub const PLOT_FLOOR_MM: f64 = 1e-7;
/// Random poses sampled for the reachable-workspace cloud.
pub const CLOUD_SAMPLES: usize = 4000;
/// Default display scale of the ellipsoid: it shows the effector displacements for joint steps
/// of this norm (rad, or rig units for prisms).
pub const DEFAULT_DISPLAY_SCALE: f64 = 0.1;
/// Default display scale of the column arrows: each shows the effector displacement when its
/// DOF alone moves by this much (rad, or rig units for prisms). Larger than the ellipsoid's:
/// a single column is much shorter than the largest singular value of many.
pub const DEFAULT_ARROW_SCALE: f64 = 0.4;

/// Colour of the reachable-workspace points.
pub const CLOUD_COLOUR: Srgba = [0x7c, 0xe8, 0xb0, 0xa0];
/// Fill of the manipulability ellipsoid.
pub const ELLIPSOID_FILL: Srgba = [0x9a, 0x7c, 0xff, 0x38];
/// Outline of the manipulability ellipsoid.
pub const ELLIPSOID_OUTLINE: Srgba = [0xc4, 0xb4, 0xff, 0xe0];
/// Colours of the two analytic two-bone solutions' ghosts (translucent).
pub const GHOST_COLOURS: [Srgba; 2] = [[0x6c, 0xb8, 0xff, 0x58], [0xff, 0x8c, 0xd0, 0x58]];

/// A distinct colour per Jacobian column (shared by the heat map's labels and the arrows):
/// hues spaced by the golden angle.
#[must_use]
pub fn column_colour(i: usize) -> Srgba {
    let h = (i as f64 * 0.618_033_988_749_895 + 0.08).fract() * 6.0;
    let (s, v) = (0.62, 0.98);
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let u = |t: f64| ((t + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    [u(r), u(g), u(b), 0xff]
}

/// A distinct colour per race method (the first is the default method's).
#[must_use]
pub fn method_colour(i: usize) -> Srgba {
    const COLOURS: [Srgba; 8] = [
        [0xff, 0xd6, 0x3a, 0xff],
        [0x4c, 0xc4, 0xff, 0xff],
        [0xff, 0x6e, 0x5a, 0xff],
        [0x8c, 0xe0, 0x5a, 0xff],
        [0xc0, 0x8c, 0xff, 0xff],
        [0xff, 0x9e, 0x30, 0xff],
        [0x3c, 0xe0, 0xc8, 0xff],
        [0xff, 0x7c, 0xc8, 0xff],
    ];
    COLOURS.get(i).copied().unwrap_or_else(|| column_colour(i))
}

/// The goal the lab's per-effector views follow: the selected goal, else the first enabled goal
/// on the selected joint, else the first enabled goal. An index into `doc.goals`.
#[must_use]
pub fn focus_goal(doc: &Document) -> Option<usize> {
    let enabled = |k: usize| doc.goals.get(k).is_some_and(|g| g.enabled);
    let picked = match doc.selection {
        Selection::Goal(k) if enabled(k) => Some(k),
        Selection::Joint(j) => {
            (0..doc.goals.len()).find(|&k| enabled(k) && doc.goals[k].effector == j)
        }
        _ => None,
    };
    picked.or_else(|| (0..doc.goals.len()).find(|&k| enabled(k)))
}

// ---------------------------------------------------------------------------------------------
// The live residual history

/// The chase's residual (largest position error, mm) per iteration, the last
/// [`HISTORY_LEN`] iterations.
#[derive(Clone, Debug, Default)]
pub struct ResidualHistory {
    points: VecDeque<[f64; 2]>,
    /// Iterations recorded since the history was cleared (the x of the next point).
    next: u64,
}

impl ResidualHistory {
    /// Records one iteration's residual.
    pub fn push(&mut self, residual_mm: f64) {
        if self.points.len() == HISTORY_LEN {
            self.points.pop_front();
        }
        self.next += 1;
        self.points.push_back([self.next as f64, residual_mm]);
    }

    /// Forgets everything (a new rig).
    pub fn clear(&mut self) {
        self.points.clear();
        self.next = 0;
    }

    /// (iteration, residual mm), oldest first.
    pub fn points(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.points.iter().copied()
    }

    /// Number of points kept.
    #[must_use]
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether nothing was recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The latest residual (mm).
    #[must_use]
    pub fn last(&self) -> Option<f64> {
        self.points.back().map(|p| p[1])
    }

    /// Iterations recorded since the last clear.
    #[must_use]
    pub fn total_iterations(&self) -> u64 {
        self.next
    }
}

// ---------------------------------------------------------------------------------------------
// The race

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

/// Runs the race: for each method of [`Method::ALL`], a fresh solver, its `check`, then up to
/// `setup.iterations` single-iteration searches ([`crate::ik::SearchMode::Converge`]) from `setup.start`
/// recording the residual after each, then timed [`ik::solve`] calls from the same start. Works
/// on copies: nothing outside `setup` changes.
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
    // The curve: the residual after exactly k iterations of the very search `ik::solve` runs,
    // for k = 1, 2, … (a solve capped at k iterations, from the same start each time). That is
    // O(K²) iterations, cheap next to a frame at K = 100, and exact for every method, whatever
    // state it keeps inside one search (damping ramps, CCD's extrapolation).
    let mut start = setup.start.clone();
    crate::ik::limits::project(problem.rig, &mut start);
    let r0 = ik::evaluate(problem, &start, 1.0);
    let mut curve = Vec::with_capacity(setup.iterations + 1);
    curve.push(r0.position * 1e3);
    let mut iterations = r0.within(&problem.tolerance).then_some(0);
    let mut last = r0;
    let mut stalled_at = None;
    let mut k = 0;
    while iterations.is_none() && k < setup.iterations {
        k += 1;
        let mut qk = setup.start.clone();
        let capped = SolveOptions {
            max_iterations: Some(k),
            restarts: None,
            ..SolveOptions::default()
        };
        let report = match ik::solve(solver.as_mut(), problem, &mut qk, &capped) {
            Ok(r) => r,
            Err(e) => return fail(e),
        };
        if report.iterations < k {
            // the search stopped by itself before the cap: no step lowers the cost any more
            if report.converged {
                last = report.residual;
                curve.push(last.position * 1e3);
                iterations = Some(report.iterations);
            } else {
                stalled_at = Some(report.iterations);
            }
            break;
        }
        last = report.residual;
        curve.push(last.position * 1e3);
        if report.converged {
            iterations = Some(k);
        }
    }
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

// ---------------------------------------------------------------------------------------------
// The Jacobian view

/// The focus effector's part of a [`JacobianAnalysis`]: its 3 × n position block.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectorBlock {
    /// Index into `doc.goals`.
    pub goal: usize,
    /// Joint index of the effector.
    pub effector: usize,
    /// Effector position (world).
    pub position: DVec3,
    /// Singular values of the position block, descending (three; missing ones are 0).
    pub sigma: [f64; 3],
    /// Left singular vectors (world directions, unit), in the order of `sigma`.
    pub directions: [DVec3; 3],
    /// The block's columns (how each active DOF moves the effector, per unit of that DOF), in
    /// the analysis' column order.
    pub columns: Vec<DVec3>,
}

/// The Jacobian of the enabled goals at the current pose, and what the lab reads off it.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianAnalysis {
    /// What the ball and free columns differentiate against.
    pub space: JacobianSpace,
    /// Rows (3 per position goal, 6 per pose goal) × the active columns.
    pub matrix: DMatrix<f64>,
    /// "hand_l x", …, "hand_l ωz".
    pub row_labels: Vec<String>,
    /// Pose entry of each column: the unlocked DOFs of joints on some effector's chain.
    pub dofs: Vec<usize>,
    /// DOF names of the columns ([`Rig::dof_names`]).
    pub col_labels: Vec<String>,
    /// Singular values, descending (min(rows, cols) of them).
    pub singular_values: Vec<f64>,
    /// σ_max / σ_min, `f64::INFINITY` when rank-deficient.
    pub condition: f64,
    /// Numerical rank (singular values above `σ_max · max(rows, cols) · ε`).
    pub rank: usize,
    /// The focus effector's position block.
    pub effector: Option<EffectorBlock>,
}

/// Condition number and numerical rank of descending singular values.
#[must_use]
pub fn condition_and_rank(sigma: &[f64], rows: usize, cols: usize) -> (f64, usize) {
    let max = sigma.first().copied().unwrap_or(0.0);
    let tol = max * rows.max(cols) as f64 * f64::EPSILON;
    let rank = sigma.iter().filter(|&&s| s > tol).count();
    let min = sigma.last().copied().unwrap_or(0.0);
    let cond = if sigma.is_empty() || rank < sigma.len() || min <= 0.0 {
        f64::INFINITY
    } else {
        max / min
    };
    (cond, rank)
}

fn descending_svd(m: &DMatrix<f64>, compute_u: bool) -> (Vec<f64>, Option<DMatrix<f64>>) {
    if m.nrows() == 0 || m.ncols() == 0 {
        return (Vec::new(), None);
    }
    // checked: nalgebra's SVD can be wrong when vectors are requested (see `ik::svd`)
    let svd = if compute_u {
        match crate::ik::svd::svd(m) {
            Some(d) => nalgebra::SVD {
                u: Some(d.u),
                v_t: None,
                singular_values: d.singular_values,
            },
            None => return (Vec::new(), None),
        }
    } else {
        m.clone().svd(false, false)
    };
    let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
    idx.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let sigma = idx.iter().map(|&i| svd.singular_values[i]).collect();
    let u = svd
        .u
        .map(|u| DMatrix::from_fn(u.nrows(), idx.len(), |r, c| u[(r, idx[c])]));
    (sigma, u)
}

impl JacobianAnalysis {
    /// The analysis of `doc`'s enabled goals at its pose, in `space`; `None` without goals or
    /// without a DOF that moves them.
    #[must_use]
    pub fn of_document(doc: &Document, space: JacobianSpace) -> Option<Self> {
        let rig = doc.rig();
        let goal_idx = doc.enabled_goal_indices();
        if goal_idx.is_empty() {
            return None;
        }
        let rows: Vec<EffectorRows> = goal_idx
            .iter()
            .map(|&k| EffectorRows {
                joint: doc.goals[k].effector,
                point: doc.goals[k].point,
                orientation: doc.goals[k].mode == GoalMode::Pose,
            })
            .collect();
        let full = jacobian(rig, &doc.q, doc.world(), &rows, space);
        let mut row_labels = Vec::with_capacity(full.nrows());
        for r in &rows {
            let name = &rig.joint(r.joint).name;
            for c in ["x", "y", "z"] {
                row_labels.push(format!("{name} {c}"));
            }
            if r.orientation {
                for c in ["ωx", "ωy", "ωz"] {
                    row_labels.push(format!("{name} {c}"));
                }
            }
        }
        let names = rig.dof_names();
        let dofs: Vec<usize> = (0..rig.dof_count())
            .filter(|&d| {
                rig.joint_of_dof(d).is_some_and(|j| {
                    !doc.locked.get(j).copied().unwrap_or(false)
                        && rows.iter().any(|r| rig.is_ancestor_or_self(j, r.joint))
                })
            })
            .collect();
        if dofs.is_empty() {
            return None;
        }
        let matrix = DMatrix::from_fn(full.nrows(), dofs.len(), |r, c| full[(r, dofs[c])]);
        let col_labels = dofs
            .iter()
            .map(|&d| names.get(d).cloned().unwrap_or_else(|| format!("q{d}")))
            .collect();
        let (singular_values, _) = descending_svd(&matrix, false);
        let (condition, rank) =
            condition_and_rank(&singular_values, matrix.nrows(), matrix.ncols());

        let effector = focus_goal(doc).and_then(|k| {
            let slot = goal_idx.iter().position(|&g| g == k)?;
            let row0: usize = rows[..slot].iter().map(EffectorRows::rows).sum();
            let block = matrix.rows(row0, 3).into_owned();
            let (sigma_v, u) = descending_svd(&block, true);
            let u = u?;
            let mut sigma = [0.0; 3];
            let mut directions = [DVec3::ZERO; 3];
            for c in 0..u.ncols().min(3) {
                sigma[c] = sigma_v[c];
                directions[c] = DVec3::new(u[(0, c)], u[(1, c)], u[(2, c)]).normalize_or_zero();
            }
            complete_basis(&mut directions, u.ncols().min(3));
            let columns = (0..block.ncols())
                .map(|c| DVec3::new(block[(0, c)], block[(1, c)], block[(2, c)]))
                .collect();
            let effector = doc.goals[k].effector;
            Some(EffectorBlock {
                goal: k,
                effector,
                position: doc.world()[effector].transform_point3(doc.goals[k].point),
                sigma,
                directions,
                columns,
            })
        });
        Some(Self {
            space,
            matrix,
            row_labels,
            dofs,
            col_labels,
            singular_values,
            condition,
            rank,
            effector,
        })
    }
}

/// Fills `d[known..]` with unit vectors orthogonal to the first `known` (an orthonormal basis).
fn complete_basis(d: &mut [DVec3; 3], known: usize) {
    match known {
        0 => *d = [DVec3::X, DVec3::Y, DVec3::Z],
        1 => {
            let (a, b) = d[0].any_orthonormal_pair();
            d[1] = a;
            d[2] = b;
        }
        2 => d[2] = d[0].cross(d[1]).normalize_or_zero(),
        _ => {}
    }
}

/// What the pose-dependent lab views were computed for (recomputed when it changes).
#[derive(Clone, Debug, PartialEq)]
struct PoseKey {
    rig: u64,
    q: Vec<f64>,
    goals: Vec<(usize, DVec3, GoalMode, bool)>,
    locked: Vec<bool>,
    focus: Option<usize>,
}

impl PoseKey {
    fn of(doc: &Document) -> Self {
        Self {
            rig: doc.rig().id(),
            q: doc.q.clone(),
            goals: doc
                .goals
                .iter()
                .map(|g| (g.effector, g.position, g.mode, g.enabled))
                .collect(),
            locked: doc.locked.clone(),
            focus: focus_goal(doc),
        }
    }

    fn matches(&self, doc: &Document) -> bool {
        self.rig == doc.rig().id()
            && self.q == doc.q
            && self.locked == doc.locked
            && self.focus == focus_goal(doc)
            && self.goals.len() == doc.goals.len()
            && self
                .goals
                .iter()
                .zip(&doc.goals)
                .all(|(a, g)| *a == (g.effector, g.position, g.mode, g.enabled))
    }
}

/// The Jacobian window's state.
#[derive(Debug)]
pub struct JacobianState {
    /// Which parameters ball and free columns differentiate against.
    pub space: JacobianSpace,
    /// Draw the focus effector's manipulability ellipsoid.
    pub show_ellipsoid: bool,
    /// Draw the focus effector's Jacobian columns as arrows.
    pub show_arrows: bool,
    /// Ellipsoid scale: it shows the effector displacements for joint steps of this norm (rad,
    /// or rig units for prisms): semi-axes `scale · σᵢ · uᵢ`.
    pub scale: f64,
    /// Arrow scale: arrow `j` is column `j` × this, the effector displacement when DOF `j`
    /// alone moves by `arrow_scale`.
    pub arrow_scale: f64,
    /// The latest analysis (kept while the pose does not change).
    pub analysis: Option<JacobianAnalysis>,
    key: Option<(PoseKey, JacobianSpace)>,
}

impl Default for JacobianState {
    fn default() -> Self {
        Self {
            space: JacobianSpace::Coordinates,
            show_ellipsoid: false,
            show_arrows: false,
            scale: DEFAULT_DISPLAY_SCALE,
            arrow_scale: DEFAULT_ARROW_SCALE,
            analysis: None,
            key: None,
        }
    }
}

impl JacobianState {
    /// Recomputes the analysis if the pose, goals, locks or space changed since the last one.
    pub fn refresh(&mut self, doc: &Document) {
        let fresh = self
            .key
            .as_ref()
            .is_some_and(|(k, s)| *s == self.space && k.matches(doc));
        if !fresh {
            self.analysis = JacobianAnalysis::of_document(doc, self.space);
            self.key = Some((PoseKey::of(doc), self.space));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Two-bone ghosts

/// Both analytic solutions of the two-bone solver for the document's single position goal
/// (`Err` says why there are none to show).
pub fn two_bone_poses(doc: &Document) -> Result<[Option<Vec<f64>>; 2], String> {
    let goals = doc.solver_goals();
    let problem = Problem {
        rig: doc.rig(),
        goals: &goals,
        locked: &doc.locked,
        tolerance: Tolerance::default(),
    };
    two_bone_solutions(&problem, &doc.q)
}

/// Both elbow solutions of [`TwoBoneSolver::solutions`] (no pole), or why there are none (the
/// solver's own `check` reason: not a single position goal, no pin elbow with a rotating
/// parent, …).
fn two_bone_solutions(problem: &Problem, q: &[f64]) -> Result<[Option<Vec<f64>>; 2], String> {
    TwoBoneSolver::default()
        .solutions(problem, q)
        .map_err(|e| match e {
            IkError::Unsupported { reason, .. } => reason,
            other => other.to_string(),
        })
}

/// The ghosts' state.
#[derive(Debug, Default)]
pub struct GhostState {
    /// Whether the ghosts are shown.
    pub enabled: bool,
    /// Which elbow solutions are shown (`[+θ, −θ]`; a missing one is excluded by the joint
    /// limits), or why there are none.
    pub status: Option<Result<[bool; 2], String>>,
    key: Option<PoseKey>,
    /// World transforms of each solution (`None`: that elbow solution does not exist).
    poses: [Option<Vec<DAffine3>>; 2],
}

impl GhostState {
    fn refresh(&mut self, doc: &Document) {
        if self.key.as_ref().is_some_and(|k| k.matches(doc)) {
            return;
        }
        self.key = Some(PoseKey::of(doc));
        self.poses = [None, None];
        match two_bone_poses(doc) {
            Ok(solutions) => {
                let mut shown = [false; 2];
                for ((slot, q), shown) in self.poses.iter_mut().zip(solutions).zip(&mut shown) {
                    if let Some(q) = q.filter(|q| doc.rig().check_pose(q).is_ok()) {
                        let mut world = Vec::new();
                        crate::kinematics::forward_kinematics(doc.rig(), &q, &mut world);
                        *slot = Some(world);
                        *shown = true;
                    }
                }
                self.status = Some(Ok(shown));
            }
            Err(e) => self.status = Some(Err(e)),
        }
    }

    /// World transforms of the shown ghosts, with their colours.
    pub fn ghosts(&self) -> impl Iterator<Item = (&[DAffine3], Srgba)> {
        self.poses
            .iter()
            .zip(GHOST_COLOURS)
            .filter_map(|(p, c)| p.as_deref().map(|w| (w, c)))
    }
}

// ---------------------------------------------------------------------------------------------
// Reachable workspace

/// What a workspace cloud was sampled for.
#[derive(Clone, Debug, PartialEq)]
struct CloudKey {
    rig: u64,
    effector: usize,
    /// The grabbed point and the chain root of the goal sampled.
    point: [u64; 3],
    root: Option<usize>,
    /// The joints held still while sampling, with their values.
    held: Vec<(usize, Vec<f64>)>,
}

/// The reachable-workspace point cloud of one effector.
#[derive(Debug, Default)]
pub struct ReachCloud {
    /// Whether the cloud is shown.
    pub enabled: bool,
    /// The effector the cloud belongs to.
    pub effector: Option<usize>,
    /// Effector positions (world) over [`CLOUD_SAMPLES`] random poses.
    pub points: Vec<Vec3>,
    /// How long the last sampling took (ms).
    pub sample_ms: f64,
    /// How many times it was sampled (for tests: not once per frame).
    pub computed: usize,
    /// Bumped whenever `points` changes.
    version: usize,
    key: Option<CloudKey>,
}

/// The chain that moves `effector`, root first, and which of its joints the cloud holds still:
/// locked joints and free joints (a floating base would make the workspace unbounded).
/// The path from the root to `effector`, and per joint on it whether it is held still while
/// sampling: locked, free, or above the goal's chain root `root`.
fn chain(
    rig: &Rig,
    locked: &[bool],
    effector: usize,
    root: Option<usize>,
) -> (Vec<usize>, Vec<bool>) {
    let path = rig.path_to_root(effector);
    let held = path
        .iter()
        .map(|&j| {
            locked.get(j).copied().unwrap_or(false)
                || matches!(rig.joint(j).kind, JointKind::Free)
                || root.is_some_and(|r| !rig.is_ancestor_or_self(r, j))
        })
        .collect();
    (path, held)
}

/// The goal a cloud is sampled for: its effector, grabbed point and chain root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudGoal {
    pub effector: usize,
    pub point: DVec3,
    pub root: Option<usize>,
}

impl ReachCloud {
    fn key(doc: &Document, goal: CloudGoal) -> CloudKey {
        let rig = doc.rig();
        let (path, held) = chain(rig, &doc.locked, goal.effector, goal.root);
        CloudKey {
            rig: rig.id(),
            effector: goal.effector,
            point: goal.point.to_array().map(f64::to_bits),
            root: goal.root,
            held: path
                .iter()
                .zip(&held)
                .filter(|(_, &h)| h)
                .map(|(&j, _)| (j, doc.q[rig.dof_range(j)].to_vec()))
                .collect(),
        }
    }

    /// Samples the cloud again if the rig, the effector or the held joints changed.
    pub fn refresh(&mut self, doc: &Document, goal: Option<CloudGoal>) {
        let Some(g) = goal.filter(|g| g.effector < doc.rig().len()) else {
            if self.key.is_some() {
                self.points.clear();
                self.effector = None;
                self.key = None;
                self.version += 1;
            }
            return;
        };
        let key = Self::key(doc, g);
        if self.key.as_ref() == Some(&key) {
            return;
        }
        let t0 = Instant::now();
        self.points = sample_workspace(doc.rig(), &doc.q, &doc.locked, g, CLOUD_SAMPLES, 0x1ab);
        self.sample_ms = t0.elapsed().as_secs_f64() * 1e3;
        self.effector = Some(g.effector);
        self.key = Some(key);
        self.computed += 1;
        self.version += 1;
        log::info!(
            "workspace of {}: {} poses sampled in {:.1} ms",
            doc.rig().joint(g.effector).name,
            self.points.len(),
            self.sample_ms
        );
    }
}

/// Positions of a goal's grabbed point over `n` random poses of the chain that moves it
/// ([`ik::sample_pose`] inside the limits; locked and free joints, and joints above the goal's
/// chain root, keep their values from `q`), seeded.
#[must_use]
pub fn sample_workspace(
    rig: &Rig,
    q: &[f64],
    locked: &[bool],
    goal: CloudGoal,
    n: usize,
    seed: u64,
) -> Vec<Vec3> {
    let effector = goal.effector;
    if effector >= rig.len() || rig.check_pose(q).is_err() {
        return Vec::new();
    }
    let (path, held) = chain(rig, locked, effector, goal.root);
    // Sample only the chain: everything off it (and the held joints) counts as locked.
    let mut hold = vec![true; rig.len()];
    for (&j, &h) in path.iter().zip(&held) {
        hold[j] = h;
    }
    let goals = [ik::Goal::position(effector, DVec3::ZERO)];
    let problem = Problem {
        rig,
        goals: &goals,
        locked: &hold,
        tolerance: Tolerance::default(),
    };
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut sample = q.to_vec();
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        ik::sample_pose(&problem, q, &mut rng, &mut sample);
        // forward kinematics along the chain only
        let mut world = DAffine3::IDENTITY;
        for &j in &path {
            world *= local_transform(rig, j, &sample[rig.dof_range(j)]);
        }
        let p = world.transform_point3(goal.point);
        if p.is_finite() {
            out.push(p.as_vec3());
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Everything together

/// Which lab windows are open.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LabWindows {
    /// The live residual plot.
    pub residual: bool,
    /// The race.
    pub race: bool,
    /// The Jacobian view.
    pub jacobian: bool,
}

/// One of the lab's windows or 3D views, by name (what `screenshot --window --lab` opens).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabView {
    /// The live residual plot.
    Residual,
    /// The race of every method.
    Race,
    /// The Jacobian window.
    Jacobian,
    /// The manipulability ellipsoid in the viewport.
    Ellipsoid,
    /// The Jacobian columns as arrows in the viewport.
    Arrows,
    /// Both analytic two-bone solutions as ghosts.
    Ghosts,
    /// The reachable-workspace point cloud.
    Workspace,
}

/// A snapshot of the lab's view settings ([`Lab::view_state`]); the fields copy [`Lab`]'s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabViewState {
    pub windows: LabWindows,
    pub space: JacobianSpace,
    pub show_ellipsoid: bool,
    pub show_arrows: bool,
    pub scale: f64,
    pub arrow_scale: f64,
    pub ghosts: bool,
    pub cloud: bool,
    /// Wall time of the last finished race (a new one changes it).
    pub race_finished: Option<f64>,
}

/// The solver lab's state (UI state: none of it is part of the document).
#[derive(Debug, Default)]
pub struct Lab {
    /// Which windows are open.
    pub windows: LabWindows,
    /// The chase's residual per iteration.
    pub history: ResidualHistory,
    /// The race window.
    pub race: RaceState,
    /// The Jacobian view and its 3D overlays.
    pub jacobian: JacobianState,
    /// The two-bone ghosts.
    pub ghosts: GhostState,
    /// The reachable-workspace cloud.
    pub cloud: ReachCloud,
}

impl Lab {
    /// A new rig: forget what belonged to the old one.
    pub fn new_document(&mut self) {
        self.history.clear();
        self.race.results = None;
        self.jacobian.analysis = None;
        self.jacobian.key = None;
    }

    /// Everything that decides what the lab views show (to notice a change made in a window).
    #[must_use]
    pub fn view_state(&self) -> LabViewState {
        LabViewState {
            windows: self.windows,
            space: self.jacobian.space,
            show_ellipsoid: self.jacobian.show_ellipsoid,
            show_arrows: self.jacobian.show_arrows,
            scale: self.jacobian.scale,
            arrow_scale: self.jacobian.arrow_scale,
            ghosts: self.ghosts.enabled,
            cloud: self.cloud.enabled,
            race_finished: self.race.results.as_ref().map(|r| r.elapsed_ms),
        }
    }

    /// Whether the 3D view needs the Jacobian.
    #[must_use]
    pub fn needs_jacobian(&self) -> bool {
        self.windows.jacobian || self.jacobian.show_ellipsoid || self.jacobian.show_arrows
    }

    /// Brings the pose-dependent views up to date with `doc` (after the frame's IK step) and
    /// fills `overlay` with their 3D parts. Cheap when nothing changed: each view recomputes
    /// only when its inputs did.
    pub fn update(&mut self, doc: &Document, overlay: &mut LabOverlay) {
        overlay.clear();
        if self.needs_jacobian() {
            self.jacobian.refresh(doc);
        }
        let js = &self.jacobian;
        if let Some(block) = js.analysis.as_ref().and_then(|a| a.effector.as_ref()) {
            let s = js.scale;
            if js.show_ellipsoid {
                overlay.ellipsoid = Some((
                    block.position,
                    [0, 1, 2].map(|i| block.directions[i] * (block.sigma[i] * s)),
                ));
            }
            if js.show_arrows {
                overlay
                    .arrows
                    .extend(block.columns.iter().enumerate().map(|(i, c)| OverlayArrow {
                        from: block.position,
                        vector: *c * js.arrow_scale,
                        colour: column_colour(i),
                    }));
            }
        }
        let mut notes = Vec::new();
        if self.ghosts.enabled {
            self.ghosts.refresh(doc);
            for (world, colour) in self.ghosts.ghosts() {
                overlay.ghosts.push((world.to_vec(), colour));
            }
            match &self.ghosts.status {
                Some(Ok(shown)) => {
                    let part = |on: bool, what: &str| {
                        if on {
                            what.to_string()
                        } else {
                            format!("{what}: excluded by the limits")
                        }
                    };
                    notes.push(format!(
                        "two-bone ghosts: {}, {}",
                        part(shown[0], "elbow +θ (blue)"),
                        part(shown[1], "elbow −θ (pink)")
                    ));
                }
                Some(Err(why)) => notes.push(format!("two-bone ghosts: {why}")),
                None => {}
            }
        }
        if self.cloud.enabled {
            let goal = focus_goal(doc)
                .map(|k| {
                    let g = &doc.goals[k];
                    CloudGoal {
                        effector: g.effector,
                        point: g.point,
                        root: g.root,
                    }
                })
                .or(match doc.selection {
                    Selection::Joint(j) => Some(CloudGoal {
                        effector: j,
                        point: DVec3::ZERO,
                        root: None,
                    }),
                    _ => None,
                });
            self.cloud.refresh(doc, goal);
            // copied only when it was sampled again
            if overlay.cloud_built != Some(self.cloud.version) {
                overlay.cloud.clone_from(&self.cloud.points);
                overlay.cloud_built = Some(self.cloud.version);
            }
            notes.push(match self.cloud.effector {
                Some(e) => format!(
                    "reachable workspace of {}: {} random poses",
                    doc.rig().joint(e).name,
                    self.cloud.points.len()
                ),
                None => "reachable workspace: select a goal or a joint".into(),
            });
        } else {
            overlay.cloud.clear();
            overlay.cloud_built = None;
        }
        if !notes.is_empty() {
            overlay.note = Some(notes.join("\n"));
        }
    }
}

/// An arrow of the Jacobian-columns view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlayArrow {
    /// Tail (world).
    pub from: DVec3,
    /// Tail to tip (world).
    pub vector: DVec3,
    /// sRGB colour.
    pub colour: Srgba,
}

/// What the lab adds to the 3D view this frame (plain data, kept by the viewport).
#[derive(Clone, Debug, Default)]
pub struct LabOverlay {
    /// Centre and semi-axes of the manipulability ellipsoid.
    pub ellipsoid: Option<(DVec3, [DVec3; 3])>,
    /// The Jacobian columns as arrows.
    pub arrows: Vec<OverlayArrow>,
    /// Ghost skeletons: world transforms and colour.
    pub ghosts: Vec<(Vec<DAffine3>, Srgba)>,
    /// Reachable-workspace points.
    pub cloud: Vec<Vec3>,
    /// A line for the viewport's corner (what a lab view shows, or why it shows nothing).
    pub note: Option<String>,
    /// Version of the [`ReachCloud`] copied into `cloud`.
    cloud_built: Option<usize>,
}

impl LabOverlay {
    /// Removes the per-frame parts (the cloud stays until the lab replaces or drops it).
    fn clear(&mut self) {
        self.note = None;
        self.ellipsoid = None;
        self.arrows.clear();
        self.ghosts.clear();
    }

    /// Adds everything to `scene` (after [`SceneView::fill_from_rig`]): arrow heads are sized
    /// from the scene's joint markers.
    pub fn push_into(&self, scene: &mut SceneView, rig: &Rig) {
        let r = scene.marker_radius.max(1e-6);
        if !self.cloud.is_empty() {
            scene.push_points(&self.cloud, CLOUD_COLOUR, 3.0);
        }
        for (world, colour) in &self.ghosts {
            scene.push_ghost_rig(rig, world, *colour);
        }
        if let Some((c, axes)) = self.ellipsoid {
            scene.push_ellipsoid(
                c.as_vec3(),
                axes.map(|a| a.as_vec3()),
                ELLIPSOID_FILL,
                ELLIPSOID_OUTLINE,
            );
        }
        for a in &self.arrows {
            scene.push_arrow(a.from.as_vec3(), a.vector.as_vec3(), a.colour, 3.0, 2.5 * r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn workspace_points_are_fk_of_sampled_poses() {
        let doc = Document::builtin("humanoid").expect("humanoid");
        let rig = doc.rig();
        let hand = rig.find("hand_l").expect("hand_l");
        let shoulder = rig.find("shoulder_l").expect("shoulder_l");
        let goal = CloudGoal {
            effector: hand,
            point: DVec3::new(0.0, 0.05, 0.0),
            root: Some(shoulder),
        };
        let pts = sample_workspace(rig, &doc.q, &doc.locked, goal, 50, 7);
        // the same poses, by full forward kinematics
        let (path, held) = chain(rig, &doc.locked, hand, goal.root);
        let mut hold = vec![true; rig.len()];
        for (&j, &h) in path.iter().zip(&held) {
            hold[j] = h;
        }
        let goals = [ik::Goal::position(hand, DVec3::ZERO)];
        let problem = Problem {
            rig,
            goals: &goals,
            locked: &hold,
            tolerance: Tolerance::default(),
        };
        let mut rng = SmallRng::seed_from_u64(7);
        let (mut q, mut world) = (doc.q.clone(), Vec::new());
        let clavicle = rig.find("clavicle_l").expect("clavicle_l");
        for p in &pts {
            ik::sample_pose(&problem, &doc.q, &mut rng, &mut q);
            crate::kinematics::forward_kinematics(rig, &q, &mut world);
            // nothing above the chain root moves
            assert_eq!(q[rig.dof_range(clavicle)], doc.q[rig.dof_range(clavicle)]);
            let want = world[hand].transform_point3(goal.point);
            assert!(p.as_dvec3().distance(want) < 1e-5);
        }
        // the chain does move: the points spread
        let spread = pts
            .iter()
            .map(|p| p.distance(pts[0]))
            .fold(0.0f32, f32::max);
        assert!(spread > 0.1, "the cloud did not spread: {spread}");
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

    #[test]
    fn two_bone_ghosts_on_the_humanoid_arm() {
        let mut doc = Document::builtin("humanoid").expect("humanoid");
        for g in doc.goals.iter_mut().skip(1) {
            g.enabled = false;
        }
        doc.goals[0].position += DVec3::new(-0.2, -0.2, 0.15);
        // the elbow's range (0 to 2.5 rad) leaves one of the two elbow solutions
        let solutions = two_bone_poses(&doc).expect("shoulder ball + elbow pin: a two-bone arm");
        assert_eq!(solutions.iter().filter(|s| s.is_some()).count(), 1);
        let mut ghosts = GhostState::default();
        ghosts.refresh(&doc);
        assert_eq!(ghosts.ghosts().count(), 1);
        // and a second goal rules the ghosts out, with the solver's reason
        doc.goals[1].enabled = true;
        ghosts.refresh(&doc);
        assert!(matches!(&ghosts.status, Some(Err(why)) if !why.is_empty()));
        assert_eq!(ghosts.ghosts().count(), 0);
    }
}
