//! Headless subcommands: `info`, `bench`, `track`. They share the library's core with the app.
//!
//! Exit codes: 0 success, 1 error (one line on stderr), 2 usage error.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::builder::PossibleValuesParser;
use clap::{Args, Parser, Subcommand};
use glam::DVec3;
use serde_json::json;

use crate::ik::{self, Problem, Restarts, SolveOptions, SOLVER_NAMES};
use crate::io::bench::{self, DofMap, Frames, Mode, Solutions, Targets, Track};
use crate::io::load_rig;
use crate::kinematics::{JointKind, Rig};

/// Command line of `ik-playground`.
#[derive(Debug, Parser)]
#[command(
    name = "ik-playground",
    version,
    about = "Inverse-kinematics playground: rigs from glTF, numeric IK, benchmarks"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// A rig to open in the window (.gltf, .glb or .vrm).
    pub rig: Option<PathBuf>,
    /// Window mode: write a JSON dump of the app state (pose, goals, effectors and where the
    /// goals are on screen) to this file whenever it changes — for scripted tests.
    #[arg(long, value_name = "PATH")]
    pub dump_state: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Describe a rig: joints, kinds, axes, limits, DOFs, skins and candidate effectors.
    Info(InfoArgs),
    /// Solve every case of an ik-bench/1 targets file from its seed.
    Bench(BenchArgs),
    /// Run the per-frame chase of an ik-bench-track/1 file.
    Track(TrackArgs),
    /// Solve towards --goal targets and write the posed rig (glTF / GLB), and the pose as JSON.
    Solve(SolveArgs),
    /// Render a rig (solved towards --goal targets, if any) to a PNG, headless.
    #[cfg(feature = "gui")]
    Screenshot(crate::render::screenshot::ScreenshotArgs),
}

#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The rig file (.gltf, .glb, .vrm), or a built-in rig's name.
    pub rig: PathBuf,
    /// A position goal (repeatable): EFFECTOR=x,y,z (world).
    #[arg(long = "goal", value_name = "EFFECTOR=X,Y,Z", value_parser = parse_goal, required = true)]
    pub goals: Vec<GoalArg>,
    /// A pole goal (repeatable): the joint (elbow, knee) turns towards the point, one priority
    /// level below the goals, its limb only.
    #[arg(long = "pole", value_name = "JOINT=X,Y,Z", value_parser = parse_goal)]
    pub poles: Vec<GoalArg>,
    /// IK method.
    #[arg(long, value_parser = solver_arg(), default_value = SOLVER_NAMES[0])]
    pub solver: String,
    /// Random restarts (within --budget-ms) if one search does not reach the goals.
    #[arg(long)]
    pub restarts: bool,
    /// Time budget with --restarts (milliseconds).
    #[arg(long, requires = "restarts", default_value_t = 50.0)]
    pub budget_ms: f64,
    /// Where to write the posed rig: .glb / .vrm (binary) or .gltf (JSON). Never the input file.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the pose as JSON (ik-playground-pose/1).
    #[arg(long, value_name = "POSE.json")]
    pub pose_json: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The rig file (.gltf, .glb, .vrm).
    pub rig: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// A `--goal EFFECTOR=x,y,z` argument.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalArg {
    /// Joint name of the effector.
    pub effector: String,
    /// Target position (world).
    pub position: DVec3,
}

/// Parses `EFFECTOR=x,y,z` (the last `=` separates the name, so names may contain one).
pub fn parse_goal(s: &str) -> Result<GoalArg, String> {
    let (name, xyz) = s
        .rsplit_once('=')
        .ok_or_else(|| format!("expected EFFECTOR=x,y,z, got '{s}'"))?;
    if name.is_empty() {
        return Err(format!("'{s}' names no effector (expected EFFECTOR=x,y,z)"));
    }
    let parts: Vec<&str> = xyz.split(',').collect();
    if parts.len() != 3 {
        return Err(format!(
            "'{xyz}' should be three comma-separated numbers x,y,z"
        ));
    }
    let mut v = [0.0; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("'{p}' in '{xyz}' is not a finite number"))?;
    }
    Ok(GoalArg {
        effector: name.to_string(),
        position: DVec3::from_array(v),
    })
}

fn solver_arg() -> PossibleValuesParser {
    PossibleValuesParser::new(SOLVER_NAMES)
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The targets file (ik-bench/1).
    pub targets: PathBuf,
    /// IK method.
    #[arg(long, value_parser = solver_arg(), default_value = SOLVER_NAMES[0])]
    pub solver: String,
    /// Random restarts after a stalled search, until solved or the budget is spent.
    #[arg(long)]
    pub restarts: bool,
    /// Time budget per case with --restarts (milliseconds).
    #[arg(long, requires = "restarts", default_value_t = 5.0)]
    pub budget_ms: f64,
    /// Iteration cap of each search [default: the method's own — 2000 for jt and ccd, which
    /// converge linearly, 500 for the others].
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// Only the first N cases (a reduced run; `cases_run` is written).
    #[arg(long)]
    pub cases: Option<usize>,
    /// Where to write the solutions (the format verify.py reads).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct TrackArgs {
    /// The tracking file (ik-bench-track/1).
    pub track: PathBuf,
    /// IK iterations per frame.
    #[arg(long)]
    pub iterations: usize,
    /// IK method.
    #[arg(long, value_parser = solver_arg(), default_value = SOLVER_NAMES[0])]
    pub solver: String,
    /// Position error (rig units) below which a frame stops iterating early.
    #[arg(long, default_value_t = 1e-6)]
    pub tolerance: f64,
    /// Where to write the frames.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs a subcommand.
pub fn run(command: Command) -> Result<()> {
    match command {
        Command::Info(a) => info(&a),
        Command::Bench(a) => run_bench(&a),
        Command::Track(a) => run_track(&a),
        Command::Solve(a) => run_solve(&a),
        #[cfg(feature = "gui")]
        Command::Screenshot(a) if a.window => crate::app::screenshot::run_window_screenshot(&a),
        #[cfg(feature = "gui")]
        Command::Screenshot(a) => crate::render::screenshot::run_screenshot(&a),
    }
}

fn fmt_axis(a: glam::DVec3) -> String {
    for (v, name) in [
        (glam::DVec3::X, "x"),
        (glam::DVec3::Y, "y"),
        (glam::DVec3::Z, "z"),
    ] {
        if a == v {
            return format!("+{name}");
        }
        if a == -v {
            return format!("-{name}");
        }
    }
    format!("({}, {}, {})", num(a.x), num(a.y), num(a.z))
}

/// A number for the info table: at most 4 decimals, no trailing zeros.
fn num(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn kind_details(kind: &JointKind) -> (String, String) {
    match kind {
        JointKind::Revolute { axis, limits } | JointKind::Prismatic { axis, limits } => (
            fmt_axis(*axis),
            limits.map_or("unlimited".into(), |l| {
                format!("[{}, {}]", num(l.lo), num(l.hi))
            }),
        ),
        JointKind::Ball { limits } => {
            let mut parts = Vec::new();
            if let Some(s) = limits.swing {
                parts.push(format!("swing ≤ {}", num(s)));
            }
            if let Some(t) = limits.twist {
                parts.push(format!(
                    "twist [{}, {}] about {}",
                    t.lo,
                    t.hi,
                    fmt_axis(limits.twist_axis)
                ));
            }
            (
                "-".into(),
                if parts.is_empty() {
                    "unlimited".into()
                } else {
                    parts.join(", ")
                },
            )
        }
        JointKind::Fixed | JointKind::Free => ("-".into(), "-".into()),
    }
}

fn joint_json(rig: &Rig, i: usize) -> serde_json::Value {
    let j = rig.joint(i);
    let r = rig.dof_range(i);
    let mut v = json!({
        "index": i,
        "name": j.name,
        "parent": j.parent,
        "kind": j.kind.name(),
        "dofs": [r.start, r.end],
        "source_node": j.source_node,
    });
    match &j.kind {
        JointKind::Revolute { axis, limits } | JointKind::Prismatic { axis, limits } => {
            v["axis"] = json!(axis.to_array());
            v["limits"] = json!(limits.map(|l| [l.lo, l.hi]));
        }
        JointKind::Ball { limits } => {
            v["swing"] = json!(limits.swing);
            v["twist"] = json!(limits.twist.map(|l| [l.lo, l.hi]));
            v["twist_axis"] = json!(limits.twist_axis.to_array());
        }
        JointKind::Fixed | JointKind::Free => {}
    }
    v
}

fn info(a: &InfoArgs) -> Result<()> {
    let mut out = std::io::stdout().lock();
    let file = load_rig(&a.rig)?;
    let rig = &file.rig;
    let leaves = rig.leaves();
    if a.json {
        let skins: Vec<_> = file
            .skins
            .iter()
            .map(|s| {
                json!({
                    "name": s.name,
                    "joints": s.joints.iter().map(|&j| rig.joint(j).name.clone()).collect::<Vec<_>>(),
                    "skeleton": s.skeleton.map(|j| rig.joint(j).name.clone()),
                })
            })
            .collect();
        let doc = json!({
            "file": a.rig.display().to_string(),
            "joint_count": rig.len(),
            "dof_count": rig.dof_count(),
            "dof_names": rig.dof_names(),
            "joints": (0..rig.len()).map(|i| joint_json(rig, i)).collect::<Vec<_>>(),
            "skins": skins,
            "effectors": leaves.iter().map(|&j| rig.joint(j).name.clone()).collect::<Vec<_>>(),
            "warnings": file.warnings,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "{}: {} joints, {} DOFs, {} skin(s)",
        a.rig.display(),
        rig.len(),
        rig.dof_count(),
        file.skins.len()
    )?;
    let width = rig
        .joints()
        .iter()
        .map(|j| j.name.chars().count())
        .max()
        .unwrap_or(4)
        .max(4);
    writeln!(
        out,
        "{:>4}  {:<width$}  {:<9}  {:>7}  {:<8}  {:<40}  parent",
        "#", "name", "kind", "dofs", "axis", "limits"
    )?;
    for (i, j) in rig.joints().iter().enumerate() {
        let r = rig.dof_range(i);
        let dofs = if r.is_empty() {
            "-".to_string()
        } else {
            format!("{}..{}", r.start, r.end)
        };
        let (axis, limits) = kind_details(&j.kind);
        let parent = j
            .parent
            .map_or("-".to_string(), |p| rig.joint(p).name.clone());
        writeln!(
            out,
            "{i:>4}  {:<width$}  {:<9}  {dofs:>7}  {axis:<8}  {limits:<40}  {parent}",
            j.name,
            j.kind.name()
        )?;
    }
    for (k, s) in file.skins.iter().enumerate() {
        let skel = s
            .skeleton
            .map_or("-".to_string(), |j| rig.joint(j).name.clone());
        writeln!(
            out,
            "skin {k} '{}': {} joints, skeleton {skel}",
            s.name,
            s.joints.len()
        )?;
    }
    let names: Vec<&str> = leaves.iter().map(|&j| rig.joint(j).name.as_str()).collect();
    writeln!(out, "candidate effectors (leaves): {}", names.join(", "))?;
    for w in &file.warnings {
        writeln!(out, "warning: {w}")?;
    }
    Ok(())
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn percentile(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let pos = p / 100.0 * (s.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    s[lo] + (s[hi] - s[lo]) * (pos - lo as f64)
}

fn load_chain(path: &Path) -> Result<Rig> {
    Ok(load_rig(path)?.rig)
}

fn run_bench(a: &BenchArgs) -> Result<()> {
    let targets = Targets::read(&a.targets)?;
    let chain = targets.chain_path(&a.targets);
    let rig = load_chain(&chain)?;
    let map = DofMap::new(&rig, &targets.dofs, &a.targets)?;
    let effectors = bench::effector_joints(&rig, &targets.effectors, &a.targets)?;
    let n_cases = a
        .cases
        .map_or(targets.cases.len(), |n| n.min(targets.cases.len()));
    let mut solver = ik::solver_by_name(&a.solver)?;
    let opts = SolveOptions {
        max_iterations: a.max_iterations,
        ..SolveOptions::default()
    };
    let budget = Duration::from_secs_f64((a.budget_ms.max(0.0)) / 1000.0);
    let mut stdout = std::io::stdout().lock();
    let mut out = Solutions {
        solver: a.solver.clone(),
        cases_run: (n_cases < targets.cases.len()).then_some(n_cases),
        ..Default::default()
    };
    if let Some(first) = targets.cases.first() {
        // a method that cannot do these goals at all says so once, not per case
        let goals = bench::case_goals(&effectors, targets.mode, first);
        solver
            .check(&Problem::new(&rig, &goals))
            .with_context(|| a.targets.display().to_string())?;
    }
    let mut q = rig.rest_pose();
    for (i, case) in targets.cases.iter().take(n_cases).enumerate() {
        let goals = bench::case_goals(&effectors, targets.mode, case);
        let mut problem = Problem::new(&rig, &goals);
        problem.tolerance = targets.tolerance();
        // A hair inside the suite's tolerance, so an independent FK agrees to the last bit.
        problem.tolerance.position *= 0.999;
        problem.tolerance.orientation *= 0.999;
        let opts = SolveOptions {
            restarts: a.restarts.then_some(Restarts {
                budget,
                seed: 0x9e37_79b9_7f4a_7c15 ^ i as u64,
            }),
            ..opts
        };
        let t0 = Instant::now();
        map.to_rig(&case.seed, &mut q);
        let report = ik::solve(solver.as_mut(), &problem, &mut q, &opts)
            .with_context(|| format!("case {i}"))?;
        let us = t0.elapsed().as_secs_f64() * 1e6;
        out.solutions.push(Some(map.from_rig(&q)));
        out.times_us.push(us);
        out.iterations.push(report.iterations);
        out.converged.push(report.converged);
    }
    let conv = out.converged.iter().filter(|&&c| c).count();
    let iters: Vec<f64> = out.iterations.iter().map(|&i| i as f64).collect();
    let name = a
        .targets
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    writeln!(
        stdout,
        "{name}: {n_cases} cases, solver {}{}: {conv} converged ({:.1}%, own check), median {:.1} µs, p95 {:.1} µs, median {} iterations{}",
        a.solver,
        if a.restarts { format!(" with restarts ({} ms budget)", a.budget_ms) } else { String::new() },
        100.0 * conv as f64 / n_cases.max(1) as f64,
        median(&out.times_us),
        percentile(&out.times_us, 95.0),
        median(&iters),
        a.out.as_ref().map_or(String::new(), |p| format!(" -> {}", p.display())),
    )?;
    if let Some(path) = &a.out {
        bench::write_json_atomic(path, &out)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn run_track(a: &TrackArgs) -> Result<()> {
    anyhow::ensure!(a.iterations > 0, "--iterations must be at least 1");
    let track = Track::read(&a.track)?;
    let chain = track.chain_path(&a.track);
    let rig = load_chain(&chain)?;
    let map = DofMap::new(&rig, &track.dofs, &a.track)?;
    let effectors = bench::effector_joints(&rig, &track.effectors, &a.track)?;
    anyhow::ensure!(
        track.mode == Mode::Position,
        "{}: tracking files give positions only; mode must be 'position'",
        a.track.display()
    );
    let mut solver = ik::solver_by_name(&a.solver)?;
    let mut q = rig.rest_pose();
    map.to_rig(&track.start, &mut q);
    let mut goals: Vec<ik::Goal> = effectors
        .iter()
        .map(|&e| ik::Goal::position(e, glam::DVec3::ZERO))
        .collect();
    solver
        .check(&Problem::new(&rig, &goals))
        .with_context(|| a.track.display().to_string())?;
    let mut stdout = std::io::stdout().lock();
    let mut out = Frames {
        solver: a.solver.clone(),
        ..Default::default()
    };
    let tolerance = ik::Tolerance {
        position: a.tolerance,
        orientation: 1e-4,
    };
    for frame in &track.frames {
        let t0 = Instant::now();
        for (g, t) in goals.iter_mut().zip(frame) {
            g.position = glam::DVec3::from_array(t.position);
        }
        let mut problem = Problem::new(&rig, &goals);
        problem.tolerance = tolerance;
        let report = ik::step(solver.as_mut(), &problem, &mut q, a.iterations)?;
        let us = t0.elapsed().as_secs_f64() * 1e6;
        out.frames.push(map.from_rig(&q));
        out.times_us.push(us);
        out.iterations.push(report.iterations);
    }
    let name = a
        .track
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    writeln!(
        stdout,
        "{name}: {} frames, solver {}, {} iterations/frame: median {:.2} µs/frame{}",
        out.frames.len(),
        a.solver,
        a.iterations,
        median(&out.times_us),
        a.out
            .as_ref()
            .map_or(String::new(), |p| format!(" -> {}", p.display())),
    )?;
    if let Some(path) = &a.out {
        bench::write_json_atomic(path, &out)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// Opens the interactive window on `rig` (or the default built-in rig).
#[cfg(feature = "gui")]
pub fn open_window(rig: Option<&Path>, dump_state: Option<&Path>, launched: Instant) -> Result<()> {
    crate::app::run_window(crate::app::AppOptions {
        rig: rig.map(Path::to_path_buf),
        dump_state: dump_state.map(Path::to_path_buf),
        launched: Some(launched),
    })
}

/// Without the `gui` feature there is no window.
#[cfg(not(feature = "gui"))]
pub fn open_window(
    _rig: Option<&Path>,
    _dump_state: Option<&Path>,
    _launched: Instant,
) -> Result<()> {
    anyhow::bail!(
        "this build has no window (built without the `gui` feature); run a subcommand (see --help)"
    )
}

/// The bytes, directory and label of a rig argument: a file, or (when no such file exists) a
/// built-in rig by name.
fn read_rig_source(path: &Path) -> Result<(Vec<u8>, Option<PathBuf>, String)> {
    if !path.exists() {
        if let Some(b) = path.to_str().and_then(crate::io::builtin::builtin) {
            return Ok((b.gltf.as_bytes().to_vec(), None, b.name.to_string()));
        }
    }
    let bytes = crate::io::gltf_import::read_file(path)?;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    Ok((bytes, Some(dir), path.display().to_string()))
}

fn run_solve(a: &SolveArgs) -> Result<()> {
    use crate::ik::Goal;
    let (bytes, dir, label) = read_rig_source(&a.rig)?;
    let file = crate::io::load_rig_from_slice(&bytes, dir.as_deref(), &label)?;
    let rig = &file.rig;
    let find = |name: &str, flag: &str| {
        rig.find(name)
            .with_context(|| format!("{flag}: {label} has no joint '{}'", name.escape_debug()))
    };
    let mut goals = Vec::new();
    for g in &a.goals {
        goals.push(Goal::position(find(&g.effector, "--goal")?, g.position));
    }
    for p in &a.poles {
        let j = find(&p.effector, "--pole")?;
        goals.push(Goal::pole(j, p.position).with_root(ik::limb_root(rig, j, &[])));
    }
    let mut q = file.pose.clone().unwrap_or_else(|| rig.rest_pose());
    let mut solver = ik::solver_by_name(&a.solver)?;
    let problem = Problem::new(rig, &goals);
    let opts = SolveOptions {
        restarts: a.restarts.then(|| Restarts {
            budget: std::time::Duration::from_secs_f64(a.budget_ms.max(0.0) / 1e3),
            seed: 1,
        }),
        ..SolveOptions::default()
    };
    let report = ik::solve(solver.as_mut(), &problem, &mut q, &opts)
        .with_context(|| format!("{label}: solving towards the goals"))?;
    let source_path = dir.as_ref().map(|_| a.rig.as_path());
    let saved = crate::io::gltf_save::save_posed(
        &bytes,
        dir.as_deref(),
        source_path,
        &label,
        rig,
        &q,
        &a.out,
        false,
    )?;
    for w in &saved.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(p) = &a.pose_json {
        let v = crate::io::gltf_save::pose_json(rig, &q, &label);
        crate::io::bench::write_json_atomic(p, &v)
            .with_context(|| format!("{}: cannot write the pose", p.display()))?;
    }
    let world = {
        let mut w = Vec::new();
        crate::kinematics::forward_kinematics(rig, &q, &mut w);
        w
    };
    let worst = a
        .goals
        .iter()
        .zip(&goals)
        .map(|(_, g)| (world[g.effector].translation - g.position).length())
        .fold(0.0f64, f64::max);
    println!(
        "{label}: {} goal(s), {} pole(s), solver {}: {} after {} iterations (largest error {:.4} mm) -> {}",
        a.goals.len(),
        a.poles.len(),
        a.solver,
        if worst <= problem.tolerance.position { "reached" } else { "not reached" },
        report.iterations,
        worst * 1e3,
        a.out.display()
    );
    Ok(())
}
