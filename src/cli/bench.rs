//! `ik-playground bench TARGETS.json` and `ik-playground track TRACK.json`: the `ik-bench/1`
//! suite's solves and per-frame chases (format: `../shared/bench/README.md`).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;

use super::args::{parse_budget_ms, parse_count, parse_iterations, parse_tolerance};
use super::{figure, median, percentile};
use crate::ik::{self, Method, Problem, Restarts, SolveOptions};
use crate::io::bench::{self, DofMap, Frames, Mode, Solutions, Targets, Track};
use crate::io::files::{FileRef, Outputs};
use crate::io::load_rig_allowing;
use crate::kinematics::{FkCache, Rig};
use crate::motion::{Chase, ChaseSettings, Subject, Target};

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The targets file (ik-bench/1).
    pub targets: PathBuf,
    /// IK method.
    #[arg(long, value_enum, default_value_t = Method::Lm)]
    pub solver: Method,
    /// Random restarts after a stalled search, until solved or the budget is spent.
    #[arg(long)]
    pub restarts: bool,
    /// Time budget per case with --restarts (milliseconds, at most 60000).
    #[arg(long, requires = "restarts", default_value_t = 5.0, value_parser = parse_budget_ms)]
    pub budget_ms: f64,
    /// Iteration cap of each search [default: the method's own — 2000 for jt and ccd, which
    /// converge linearly, 500 for the others; at most 1000000].
    #[arg(long, value_parser = parse_iterations)]
    pub max_iterations: Option<usize>,
    /// Only the first N cases (a reduced run; `cases_run` is written).
    #[arg(long, value_parser = parse_count)]
    pub cases: Option<usize>,
    /// Where to write the solutions (the format verify.py reads).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct TrackArgs {
    /// The tracking file (ik-bench-track/1).
    pub track: PathBuf,
    /// IK iterations per frame (1 to 1000000).
    #[arg(long, value_parser = parse_iterations)]
    pub iterations: usize,
    /// IK method.
    #[arg(long, value_enum, default_value_t = Method::Lm)]
    pub solver: Method,
    /// Position error (rig units) below which a frame stops iterating early.
    #[arg(long, default_value_t = 1e-6, value_parser = parse_tolerance)]
    pub tolerance: f64,
    /// Where to write the frames.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The chain a bench file names, with every file read for it (the bench file, the chain and
/// the chain's buffers), and the output checked against them before any work is done.
struct Chain {
    rig: Rig,
    outputs: Outputs,
}

fn load_chain(
    bench_file: FileRef,
    bench_path: &Path,
    chain_path: &Path,
    out: Option<&Path>,
    allowed: &[PathBuf],
) -> Result<Chain> {
    let mut outputs = Outputs::new([bench_file]);
    if let Some(out) = out {
        // an output that cannot be written is found before the work, not after it
        outputs.add(out)?;
    }
    let file = load_rig_allowing(chain_path, allowed)
        .with_context(|| format!("{}: its chain", bench_path.display()))?;
    let named = format!("the chain {} names", bench_path.display());
    for (k, input) in file.inputs.into_iter().enumerate() {
        let what = if k == 0 {
            named.clone()
        } else {
            input.what.replace(" of the rig", " of the chain")
        };
        outputs.add_input(input.described(what))?;
    }
    Ok(Chain {
        rig: file.rig,
        outputs,
    })
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

pub(super) fn run_bench(a: &BenchArgs, allowed: &[PathBuf]) -> Result<()> {
    let (targets, file) = Targets::read_file(&a.targets)?;
    let chain = targets.chain_path(&a.targets, allowed)?;
    let Chain { rig, outputs } = load_chain(file, &a.targets, &chain, a.out.as_deref(), allowed)?;
    let map = DofMap::new(&rig, &targets.dofs, &a.targets)?;
    let held = map.held_joints(&rig);
    if !held.is_empty() {
        eprintln!(
            "{}: joints the file does not list are held at rest: {}",
            a.targets.display(),
            held.iter()
                .map(|n| super::printable(n))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let effectors = bench::effector_joints(&rig, &targets.effectors, &a.targets)?;
    let n_cases = a
        .cases
        .map_or(targets.cases.len(), |n| n.min(targets.cases.len()));
    let mut solver = a.solver.solver();
    let opts = SolveOptions {
        max_iterations: a.max_iterations,
        ..SolveOptions::default()
    };
    let budget = Duration::from_secs_f64(a.budget_ms / 1000.0);
    let mut stdout = std::io::stdout().lock();
    let mut out = Solutions {
        solver: a.solver.name().to_string(),
        cases_run: (n_cases < targets.cases.len()).then_some(n_cases),
        ..Default::default()
    };
    if let Some(first) = targets.cases.first() {
        // a method that cannot do these goals at all says so once, not per case
        let goals = bench::case_goals(&effectors, targets.mode, first);
        let mut problem = Problem::new(&rig, &goals);
        problem.locked = map.locked();
        solver
            .check(&problem)
            .with_context(|| a.targets.display().to_string())?;
    }
    let mut q = rig.rest_pose();
    for (i, case) in targets.cases.iter().take(n_cases).enumerate() {
        let goals = bench::case_goals(&effectors, targets.mode, case);
        let mut problem = Problem::new(&rig, &goals);
        problem.locked = map.locked();
        problem.tolerance = targets.tolerance();
        // A hair inside the suite's tolerance, so an independent FK agrees to the last bit.
        problem.tolerance.position *= 0.999;
        problem.tolerance.orientation *= 0.999;
        let opts = SolveOptions {
            restarts: a
                .restarts
                .then_some(Restarts::timed(budget, 0x9e37_79b9_7f4a_7c15 ^ i as u64)),
            ..opts
        };
        let t0 = Instant::now();
        map.to_rig(&case.seed, &mut q);
        let report = ik::solve(solver.as_mut(), &problem, &mut q, &opts)
            .with_context(|| format!("{}: case {i}", a.targets.display()))?;
        let us = t0.elapsed().as_secs_f64() * 1e6;
        out.solutions.push(Some(map.from_rig(&q)));
        out.times_us.push(us);
        out.iterations.push(report.iterations);
        out.converged.push(report.converged);
    }
    let conv = out.converged.iter().filter(|&&c| c).count();
    let iters: Vec<f64> = out.iterations.iter().map(|&i| i as f64).collect();
    if a.out.is_some() {
        outputs.write(&[&bench::json_bytes(&out)?])?;
    }
    let rate = if n_cases == 0 {
        "-".to_string()
    } else {
        format!("{:.1}%", 100.0 * conv as f64 / n_cases as f64)
    };
    writeln!(
        stdout,
        "{}: {n_cases} cases, solver {}{}: {conv} converged ({rate}, own check), median {} µs, p95 {} µs, median {} iterations{}",
        file_name(&a.targets),
        a.solver,
        if a.restarts { format!(" with restarts ({} ms budget)", a.budget_ms) } else { String::new() },
        figure(median(&out.times_us), 1),
        figure(percentile(&out.times_us, 95.0), 1),
        figure(median(&iters), 0),
        a.out.as_ref().map_or(String::new(), |p| format!(" -> {}", p.display())),
    )?;
    Ok(())
}

pub(super) fn run_track(a: &TrackArgs, allowed: &[PathBuf]) -> Result<()> {
    let (track, file) = Track::read_file(&a.track)?;
    anyhow::ensure!(
        track.mode == Mode::Position,
        "{}: tracking files give positions only; mode must be 'position'",
        a.track.display()
    );
    let chain = track.chain_path(&a.track, allowed)?;
    let Chain { rig, outputs } = load_chain(file, &a.track, &chain, a.out.as_deref(), allowed)?;
    let map = DofMap::new(&rig, &track.dofs, &a.track)?;
    let held = map.held_joints(&rig);
    if !held.is_empty() {
        eprintln!(
            "{}: joints the file does not list are held at rest: {}",
            a.track.display(),
            held.iter()
                .map(|n| super::printable(n))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let effectors = bench::effector_joints(&rig, &track.effectors, &a.track)?;
    let solver = a.solver.solver();
    let mut q = rig.rest_pose();
    map.to_rig(&track.start, &mut q);
    let locked = map.locked();
    let mut targets: Vec<Target> = effectors
        .iter()
        .map(|&e| Target::new(ik::Goal::position(e, glam::DVec3::ZERO)))
        .collect();
    let goals: Vec<ik::Goal> = targets.iter().map(|t| t.goal).collect();
    let mut problem = Problem::new(&rig, &goals);
    problem.locked = locked;
    solver
        .check(&problem)
        .with_context(|| a.track.display().to_string())?;
    let mut stdout = std::io::stdout().lock();
    let mut out = Frames {
        solver: a.solver.name().to_string(),
        ..Default::default()
    };
    // the window's chase, without its recovery from stalls: a tracker's frames follow one
    // another without jumps
    let settings = ChaseSettings {
        iterations_per_frame: a.iterations,
        tolerance: ik::Tolerance {
            position: a.tolerance,
            orientation: 1e-4,
        },
        recover: false,
    };
    let mut chase = Chase::new(solver);
    let mut fk = FkCache::new();
    for (i, frame) in track.frames.iter().enumerate() {
        let t0 = Instant::now();
        for (g, t) in targets.iter_mut().zip(frame) {
            g.goal.position = glam::DVec3::from_array(t.position);
        }
        // a frame that holds the last frame's targets continues its search
        let held = i > 0
            && frame
                .iter()
                .map(|t| t.position)
                .eq(track.frames[i - 1].iter().map(|t| t.position));
        if !held {
            chase.wake();
        }
        let mut subject = Subject {
            rig: &rig,
            q: &mut q,
            fk: &mut fk,
            goals: &targets,
            locked,
        };
        let report = chase
            .step(&mut subject, &settings, None, 0.0, None)
            .with_context(|| format!("{}: frame {i}", a.track.display()))?;
        let us = t0.elapsed().as_secs_f64() * 1e6;
        out.frames.push(map.from_rig(&q));
        out.times_us.push(us);
        out.iterations.push(report.iterations);
    }
    if a.out.is_some() {
        outputs.write(&[&bench::json_bytes(&out)?])?;
    }
    writeln!(
        stdout,
        "{}: {} frames, solver {}, {} iterations/frame: median {} µs/frame{}",
        file_name(&a.track),
        out.frames.len(),
        a.solver,
        a.iterations,
        figure(median(&out.times_us), 2),
        a.out
            .as_ref()
            .map_or(String::new(), |p| format!(" -> {}", p.display())),
    )?;
    Ok(())
}
