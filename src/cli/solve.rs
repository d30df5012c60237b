//! `ik-playground solve RIG --goal EFFECTOR=x,y,z … --out OUT.glb [--pose-json POSE.json]`:
//! solve from the file's pose towards the goals and write the posed rig (and the pose).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use super::args::{parse_budget_ms, parse_goal, GoalArg};
use super::{solver_arg, RigSource};
use crate::ik::{self, Goal, Problem, Restarts, SolveOptions, SOLVER_NAMES};
use crate::io::files::Outputs;
use crate::io::gltf_save::{self, Container};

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
    /// Time budget with --restarts (milliseconds, at most 60000).
    #[arg(long, requires = "restarts", default_value_t = 50.0, value_parser = parse_budget_ms)]
    pub budget_ms: f64,
    /// Where to write the posed rig: .glb / .vrm (binary) or .gltf (JSON). Never an input.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the pose as JSON (ik-playground-pose/1). Written together with --out: both or
    /// neither.
    #[arg(long, value_name = "POSE.json")]
    pub pose_json: Option<PathBuf>,
}

pub(super) fn run(a: &SolveArgs, allowed: &[PathBuf]) -> Result<()> {
    let container = Container::of(&a.out)?;
    let source = RigSource::read(&a.rig, allowed)?;
    let file = source.load()?;
    let label = &source.label;
    // every output is checked against every input (and the other output) before any work
    let mut outputs = Outputs::new(file.inputs.iter().cloned());
    outputs.add(&a.out)?;
    if let Some(p) = &a.pose_json {
        outputs.add(p)?;
    }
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
            budget: std::time::Duration::from_secs_f64(a.budget_ms / 1e3),
            seed: 1,
        }),
        ..SolveOptions::default()
    };
    let report = ik::solve(solver.as_mut(), &problem, &mut q, &opts)
        .with_context(|| format!("{label}: solving towards the goals"))?;
    let (glb, saved) = gltf_save::posed_bytes(
        &source.bytes,
        source.folders.as_ref(),
        label,
        rig,
        &q,
        container,
    )?;
    let mut contents: Vec<Vec<u8>> = vec![glb];
    if a.pose_json.is_some() {
        let v = gltf_save::pose_json(rig, &q, label);
        contents.push(crate::io::bench::json_bytes(&v)?);
    }
    let slices: Vec<&[u8]> = contents.iter().map(Vec::as_slice).collect();
    outputs.write(&slices)?;
    for w in &saved.warnings {
        eprintln!("warning: {w}");
    }
    let world = {
        let mut w = Vec::new();
        crate::kinematics::forward_kinematics(rig, &q, &mut w);
        w
    };
    let worst = goals
        .iter()
        .take(a.goals.len())
        .map(|g| (world[g.effector].translation - g.position).length())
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
