//! `ik-playground solve RIG --goal EFFECTOR=x,y,z … --out OUT.glb [--pose-json POSE.json]`:
//! solve from the file's pose towards the goals and write the posed rig (and the pose).
//!
//! The goals act as the window's do: on the effectors' grabbed points (a childless bone's
//! tip), each moving the chain of the effector's default goal (an arm its arm; a robot's SRDF
//! chain, widened to the whole robot above the effector when it cannot reach), or the whole
//! body above an effector without one, unless `--chain` or `--whole-body` say otherwise. When
//! one search does not reach the goals, random restarts of the goals' chains follow within the
//! time budget (`--no-restarts`: one search).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use serde_json::json;

use super::args::{
    parse_budget_ms, parse_chain, parse_goal, parse_rotation, parse_searches, ChainArg, GoalArg,
    RotationArg,
};
use super::{goals_for, open_rig};
use crate::ik::{self, Method, Problem, Restarts, SolveOptions};
use crate::io::files::Outputs;
use crate::io::gltf::save::{self, Container};

#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The rig file (.gltf, .glb, .vrm), or a built-in rig's name.
    pub rig: PathBuf,
    /// A position goal (repeatable): EFFECTOR=x,y,z (world) for the effector's grabbed point.
    #[arg(long = "goal", value_name = "EFFECTOR=X,Y,Z", value_parser = parse_goal, required = true)]
    pub goals: Vec<GoalArg>,
    /// A pole goal (repeatable): the joint (elbow, knee) turns towards the point, one priority
    /// level below the goals, its limb only.
    #[arg(long = "pole", value_name = "JOINT=X,Y,Z", value_parser = parse_goal)]
    pub poles: Vec<GoalArg>,
    /// An orientation for a goal (repeatable): the world rotation of the effector's frame as a
    /// quaternion x,y,z,w (as glTF writes it); the goal on EFFECTOR becomes a pose goal. When
    /// the position and the orientation cannot both be met, the position wins and the
    /// orientation gets as close as the limits allow (the report names the limits in the way).
    #[arg(long = "rotation", value_name = "EFFECTOR=QX,QY,QZ,QW", value_parser = parse_rotation)]
    pub rotations: Vec<RotationArg>,
    /// The chain of a goal (repeatable): the goal on EFFECTOR moves the joints from ROOT down
    /// [default: the chain of the effector's default goal (a robot's SRDF chain widened to the
    /// whole robot above the effector when it cannot reach), else the whole body].
    #[arg(long = "chain", value_name = "EFFECTOR=ROOT", value_parser = parse_chain)]
    pub chains: Vec<ChainArg>,
    /// Every goal moves the whole body above its effector.
    #[arg(long, conflicts_with = "chains")]
    pub whole_body: bool,
    /// IK method.
    #[arg(long, value_enum, default_value_t = Method::Lm)]
    pub solver: Method,
    /// Random restarts (within --budget-ms) if one search does not reach the goals: the
    /// default; kept for scripts that name it.
    #[arg(long, conflicts_with = "no_restarts")]
    pub restarts: bool,
    /// One search from the file's pose, no restarts.
    #[arg(long)]
    pub no_restarts: bool,
    /// Time budget of the restarts (milliseconds, at most 60000).
    #[arg(long, default_value_t = 50.0, value_parser = parse_budget_ms, conflicts_with = "no_restarts")]
    pub budget_ms: f64,
    /// Count the restarts instead of timing them: at most N searches in all, the first
    /// included (at most 10000), however long they take, so the same command gives the same
    /// answer on any machine. Instead of --budget-ms.
    #[arg(long, value_name = "N", value_parser = parse_searches, conflicts_with_all = ["no_restarts", "budget_ms"])]
    pub searches: Option<usize>,
    /// Where to write the posed rig: .glb / .vrm (binary) or .gltf (JSON). Never an input.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the pose as JSON (ik-playground-pose/1). Written together with --out: both or
    /// neither.
    #[arg(long, value_name = "POSE.json")]
    pub pose_json: Option<PathBuf>,
    /// Print the result as JSON on stdout: {reached, goals: [{effector, target, point, error}],
    /// moved: [joints whose values changed]}.
    #[arg(long)]
    pub json: bool,
}

/// The goals with every default chain (one neither `--chain` nor `--whole-body` chose) opened to
/// the whole body above its effector.
fn widen_default_chains(goals: &[ik::Goal], a: &SolveArgs) -> Vec<ik::Goal> {
    goals
        .iter()
        .enumerate()
        .map(|(k, g)| match a.goals.get(k) {
            Some(arg) if !a.whole_body && !a.chains.iter().any(|c| c.effector == arg.effector) => {
                g.with_root(None)
            }
            _ => *g,
        })
        .collect()
}

/// The largest error of the first `n` goals (the goals proper, not the poles) at `q`.
fn largest_error(rig: &crate::kinematics::Rig, goals: &[ik::Goal], n: usize, q: &[f64]) -> f64 {
    let mut world = Vec::new();
    crate::kinematics::forward_kinematics(rig, q, &mut world);
    goals[..n.min(goals.len())]
        .iter()
        .map(|g| (g.world_point(&world) - g.position).length())
        .fold(0.0, f64::max)
}

pub(super) fn run(a: &SolveArgs, allowed: &[PathBuf]) -> Result<()> {
    let container = Container::of(&a.out)?;
    let source = open_rig(&a.rig, allowed)?;
    let file = &source.file;
    let label = &source.label;
    // every output is checked against every input (and the other output) before any work
    let mut outputs = Outputs::new(file.inputs.iter().cloned());
    outputs.add(&a.out)?;
    if let Some(p) = &a.pose_json {
        outputs.add(p)?;
    }
    let rig = &file.rig;
    let defaults = source.default_goals();
    let mut goals = goals_for(
        file,
        &defaults,
        &super::AskedGoals {
            goals: &a.goals,
            poles: &a.poles,
            chains: &a.chains,
            rotations: &a.rotations,
            whole_body: a.whole_body,
        },
        label,
    )?;
    let q0 = file.pose.clone().unwrap_or_else(|| rig.rest_pose());
    let (q, report) = solve_towards(a, file, label, &mut goals, &q0)?;
    let (glb, saved) = save::posed_bytes(
        &source.bytes,
        source.folders.as_ref(),
        label,
        rig,
        &q,
        container,
    )?;
    let mut contents: Vec<Vec<u8>> = vec![glb];
    if a.pose_json.is_some() {
        let v = save::pose_json(rig, &q, label);
        contents.push(crate::io::bench::json_bytes(&v)?);
    }
    let slices: Vec<&[u8]> = contents.iter().map(Vec::as_slice).collect();
    outputs.write(&slices)?;
    // said once the work is done, so that a refusal stays one line
    super::tell_warnings(&file.warnings);
    for w in &saved.warnings {
        eprintln!("warning: {w}");
    }
    tell_result(a, label, rig, &goals, (&q, &q0), &report)
}

/// The search toward the goals from `q0`, with restarts as asked; where the file's goals (an
/// SRDF's chains) fall short, with chains widened; where a pose goal's position falls short,
/// with the position first ([`position_first`]). The pose found and the search's report.
fn solve_towards(
    a: &SolveArgs,
    file: &crate::io::RigFile,
    label: &str,
    goals: &mut Vec<ik::Goal>,
    q0: &[f64],
) -> Result<(Vec<f64>, ik::SolveReport)> {
    let rig = &file.rig;
    let mut q = q0.to_vec();
    let mut solver = a.solver.solver();
    let opts = SolveOptions {
        restarts: (!a.no_restarts).then(|| match a.searches {
            Some(n) => Restarts::counted(n, 1),
            None => Restarts::timed(std::time::Duration::from_secs_f64(a.budget_ms / 1e3), 1),
        }),
        ..SolveOptions::default()
    };
    let mut report = ik::solve(solver.as_mut(), &Problem::new(rig, goals), &mut q, &opts)
        .with_context(|| format!("{label}: solving towards the goals"))?;
    if file.hints.goals.is_some() {
        let mut run = Solved {
            goals,
            q: &mut q,
            report: &mut report,
        };
        widen_if_short(solver.as_mut(), rig, a, &opts, label, &mut run)?;
    }
    if !all_met(rig, goals, a.goals.len(), &q) {
        position_first(
            solver.as_mut(),
            rig,
            a,
            &opts,
            label,
            goals,
            &mut q,
            &mut report,
        )?;
    }
    Ok((q, report))
}

/// Says how the solve went: `--json`'s document, else one line and the limits that stop each
/// pose goal short of its orientation.
fn tell_result(
    a: &SolveArgs,
    label: &str,
    rig: &crate::kinematics::Rig,
    goals: &[ik::Goal],
    (q, q0): (&[f64], &[f64]),
    report: &ik::SolveReport,
) -> Result<()> {
    let problem = Problem::new(rig, goals);
    let mut world = Vec::new();
    crate::kinematics::forward_kinematics(rig, q, &mut world);
    // reached is judged on the goals proper (poles are hints, rarely met exactly)
    let proper = &goals[..a.goals.len()];
    let errors: Vec<f64> = proper
        .iter()
        .map(|g| (g.world_point(&world) - g.position).length())
        .collect();
    let turns: Vec<Option<f64>> = proper
        .iter()
        .map(|g| g.orientation.map(|o| orientation_error(&world, g, o)))
        .collect();
    let worst = errors.iter().copied().fold(0.0f64, f64::max);
    let tol = problem.tolerance;
    let reached = worst <= tol.position && turns.iter().flatten().all(|&t| t <= tol.orientation);
    // for each pose goal short of its orientation, the limits that stop it
    let limited: Vec<Vec<String>> = proper
        .iter()
        .zip(&turns)
        .map(|(g, t)| match t {
            Some(t) if *t > tol.orientation => ik::limits::in_the_way(rig, g, q)
                .into_iter()
                .map(|l| l.described(|j| super::printable(&rig.joint(j).name)))
                .collect(),
            _ => Vec::new(),
        })
        .collect();
    if a.json {
        let doc = json_report(
            a,
            rig,
            proper,
            (&errors, &turns, &limited),
            &world,
            (q, q0),
            reached,
            report,
        );
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!("{}", text_line(a, label, reached, report, worst));
    for (g, l) in proper.iter().zip(&limited) {
        if !l.is_empty() {
            println!(
                "{}: orientation limited by {}",
                super::printable(&rig.joint(g.effector).name),
                l.join(", ")
            );
        }
    }
    Ok(())
}

/// The angle (rad) between goal `g`'s effector frame and the orientation `o` it asks for.
fn orientation_error(world: &[glam::DAffine3], g: &ik::Goal, o: glam::DQuat) -> f64 {
    let m = world[g.effector].matrix3;
    let r = glam::DQuat::from_mat3(&glam::DMat3::from_cols(
        m.x_axis.normalize_or_zero(),
        m.y_axis.normalize_or_zero(),
        m.z_axis.normalize_or_zero(),
    ));
    r.angle_between(o)
}

/// Whether every goal proper (the first `n`) is met at `q`, orientations included.
fn all_met(rig: &crate::kinematics::Rig, goals: &[ik::Goal], n: usize, q: &[f64]) -> bool {
    let mut world = Vec::new();
    crate::kinematics::forward_kinematics(rig, q, &mut world);
    let tol = ik::Tolerance::default();
    goals[..n.min(goals.len())].iter().all(|g| {
        (g.world_point(&world) - g.position).length() <= tol.position
            && g.orientation
                .is_none_or(|o| orientation_error(&world, g, o) <= tol.orientation)
    })
}

/// When the goals were not all met and some ask for an orientation: the position wins. The
/// pose goals become position goals at their priority, with their orientation one level below
/// (as close as the limits allow), solved from where the first solve got; kept when its
/// positions are closer, or as close and its orientations closer.
#[allow(clippy::too_many_arguments)]
fn position_first(
    solver: &mut dyn ik::Solver,
    rig: &crate::kinematics::Rig,
    a: &SolveArgs,
    opts: &SolveOptions,
    label: &str,
    goals: &[ik::Goal],
    q: &mut Vec<f64>,
    report: &mut ik::SolveReport,
) -> Result<()> {
    let n = a.goals.len();
    if !goals[..n].iter().any(|g| g.orientation.is_some()) {
        return Ok(());
    }
    let mut layered: Vec<ik::Goal> = goals
        .iter()
        .map(|g| ik::Goal {
            orientation: None,
            ..*g
        })
        .collect();
    for g in goals[..n].iter().filter(|g| g.orientation.is_some()) {
        layered.push(ik::Goal {
            priority: (g.priority + 1).min(ik::MAX_PRIORITY),
            ..*g
        });
    }
    let mut q2 = q.clone();
    let r2 = ik::solve(solver, &Problem::new(rig, &layered), &mut q2, opts)
        .with_context(|| format!("{label}: solving towards the goals, positions first"))?;
    report.iterations += r2.iterations;
    report.searches += r2.searches;
    let score = |q: &[f64]| {
        let mut world = Vec::new();
        crate::kinematics::forward_kinematics(rig, q, &mut world);
        let pos = largest_error(rig, goals, n, q);
        let turn = goals[..n]
            .iter()
            .filter_map(|g| g.orientation.map(|o| orientation_error(&world, g, o)))
            .fold(0.0, f64::max);
        (pos, turn)
    };
    let (p1, t1) = score(q);
    let (p2, t2) = score(&q2);
    let tol = ik::Tolerance::default().position;
    let better = if p1 > tol || p2 > tol {
        p2 < p1
    } else {
        t2 < t1
    };
    if better {
        *q = q2;
    }
    Ok(())
}

/// Where a solve got: the goals it solved towards, the pose and the report.
struct Solved<'a> {
    goals: &'a mut Vec<ik::Goal>,
    q: &'a mut Vec<f64>,
    report: &'a mut ik::SolveReport,
}

/// A robot's declared chains (its SRDF's planning groups) are a preference: when one cannot
/// reach its goal, the whole robot above the effector tries, from where the chain got, and is
/// kept (its goals and pose, its iterations and searches added) when it gets closer.
/// `--chain` and `--whole-body` are kept as given, and so is a character's limb chain.
fn widen_if_short(
    solver: &mut dyn ik::Solver,
    rig: &crate::kinematics::Rig,
    a: &SolveArgs,
    opts: &SolveOptions,
    label: &str,
    run: &mut Solved,
) -> Result<()> {
    let widened = widen_default_chains(run.goals, a);
    if widened != *run.goals
        && largest_error(rig, run.goals, a.goals.len(), run.q)
            > Problem::new(rig, run.goals).tolerance.position
    {
        let mut q2 = run.q.clone();
        let r2 = ik::solve(solver, &Problem::new(rig, &widened), &mut q2, opts)
            .with_context(|| format!("{label}: solving towards the goals"))?;
        if largest_error(rig, &widened, a.goals.len(), &q2)
            < largest_error(rig, run.goals, a.goals.len(), run.q)
        {
            *run.q = q2;
            *run.goals = widened;
            run.report.iterations += r2.iterations;
            run.report.searches += r2.searches;
        }
    }
    Ok(())
}

/// The `--json` report: whether the goals were reached, each goal proper (effector, target,
/// point, error, chain root), the joints whose values moved from `q0`, the iterations and
/// searches, and the output file.
#[allow(clippy::too_many_arguments)]
fn json_report(
    a: &SolveArgs,
    rig: &crate::kinematics::Rig,
    proper: &[ik::Goal],
    (errors, turns, limited): (&[f64], &[Option<f64>], &[Vec<String>]),
    world: &[glam::DAffine3],
    (q, q0): (&[f64], &[f64]),
    reached: bool,
    report: &ik::SolveReport,
) -> serde_json::Value {
    let moved: Vec<&str> = (0..rig.len())
        .filter(|&j| {
            let r = rig.dof_range(j);
            q[r.clone()] != q0[r]
        })
        .map(|j| rig.joint(j).name.as_str())
        .collect();
    json!({
        "reached": reached,
        "goals": proper.iter().enumerate().map(|(k, g)| {
            let mut v = json!({
                "effector": rig.joint(g.effector).name,
                "target": g.position.to_array(),
                "point": g.world_point(world).to_array(),
                "error": errors[k],
                "chain_root": rig.joint(crate::ik::body::topmost_moving(
                    rig,
                    g.effector,
                    g.root.unwrap_or_else(|| rig.path_to_root(g.effector)[0]),
                )).name,
            });
            if let (Some(o), Some(t)) = (g.orientation, turns[k]) {
                let m = world[g.effector].matrix3;
                let r = glam::DQuat::from_mat3(&glam::DMat3::from_cols(
                    m.x_axis.normalize_or_zero(),
                    m.y_axis.normalize_or_zero(),
                    m.z_axis.normalize_or_zero(),
                ));
                v["target_rotation"] = json!(o.to_array());
                v["rotation"] = json!(r.to_array());
                v["orientation_error"] = json!(t);
                v["limited_by"] = json!(limited[k]);
            }
            v
        }).collect::<Vec<_>>(),
        "moved": moved,
        "iterations": report.iterations,
        "searches": report.searches,
        "out": a.out.display().to_string(),
    })
}

/// The one-line text report: the goals and poles, the solver, whether the goals were reached,
/// the iterations, the largest error (`worst`, metres, shown in mm) and the output file.
fn text_line(
    a: &SolveArgs,
    label: &str,
    reached: bool,
    report: &ik::SolveReport,
    worst: f64,
) -> String {
    format!(
        "{label}: {} goal(s), {} pole(s), solver {}: {} after {} iterations (largest error {:.4} mm) -> {}",
        a.goals.len(),
        a.poles.len(),
        a.solver,
        if reached { "reached" } else { "not reached" },
        report.iterations,
        worst * 1e3,
        a.out.display()
    )
}
