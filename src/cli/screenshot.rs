//! `ik-playground screenshot RIG --out shot.png`: a rig (solved towards `--goal` targets, if
//! any) rendered headless, or with `--window` the whole app's window.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};

use super::args::{image_format, parse_goal, parse_size, GoalArg, ImageFormat, ImageSize};
use super::{goals_for, open_rig, tell_warnings};
use crate::app::lab::LabView;
use crate::app::window_shot::{NamedPoint, WindowShot};
use crate::ik::{self, Method, Problem, Restarts, SolveOptions};
use crate::io::files::Outputs;
use crate::kinematics::{forward_kinematics, Rig};
use crate::render::rig_image::{render_rig, RigShot};
use crate::render::{GoalMarker, Up, ViewMode};

/// `--up` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum UpArg {
    /// From the rig: a base pin or prism about z means z-up (robot arms), else y-up.
    Auto,
    /// +Y up.
    Y,
    /// +Z up.
    Z,
}

/// `--view`: what to draw of a rig with a mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ViewArg {
    /// The mesh with the skeleton drawn through it.
    #[value(name = "x-ray")]
    XRay,
    /// Mesh and skeleton, depth-tested together.
    Both,
    /// The mesh alone.
    Mesh,
    /// The skeleton alone.
    Skeleton,
}

impl From<ViewArg> for ViewMode {
    fn from(v: ViewArg) -> Self {
        match v {
            ViewArg::XRay => ViewMode::XRay,
            ViewArg::Both => ViewMode::Both,
            ViewArg::Mesh => ViewMode::Mesh,
            ViewArg::Skeleton => ViewMode::Skeleton,
        }
    }
}

/// Arguments of `screenshot`.
#[derive(Debug, Args)]
pub struct ScreenshotArgs {
    /// The rig file (.gltf, .glb, .vrm), or a built-in rig's name (humanoid, planar2, lecture4,
    /// arm7, tentacle).
    pub rig: PathBuf,
    /// Where to write the image: .png or .jpg / .jpeg (written atomically; never an input).
    #[arg(long)]
    pub out: PathBuf,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH", default_value = "1280x720", value_parser = parse_size)]
    pub size: ImageSize,
    /// A position goal (repeatable): the rig is solved towards the goals from its rest pose.
    #[arg(long = "goal", value_name = "EFFECTOR=X,Y,Z", value_parser = parse_goal)]
    pub goals: Vec<GoalArg>,
    /// A pole goal (repeatable): the named joint (an elbow or knee) turns towards the point, one
    /// priority level below the goals. Needs a method with a null space (lm, dls, pinv) or
    /// two-bone.
    #[arg(long = "pole", value_name = "JOINT=X,Y,Z", value_parser = parse_goal)]
    pub poles: Vec<GoalArg>,
    /// IK method.
    #[arg(long, value_enum, default_value_t = Method::Lm)]
    pub solver: Method,
    /// Up axis of the view and the ground grid.
    #[arg(long, value_enum, default_value_t = UpArg::Auto)]
    pub up: UpArg,
    /// A joint to select: drawn highlighted with its axis and limits.
    #[arg(long, value_name = "JOINT")]
    pub select: Option<String>,
    /// What to draw of a rig with a mesh: the skinned mesh with the skeleton drawn through it
    /// (x-ray), both depth-tested together, the mesh alone or the skeleton alone.
    #[arg(long, value_enum, default_value_t = ViewArg::XRay)]
    pub view: ViewArg,
    /// Also draw a robot's collision geometry (a URDF's `<collision>`), translucent.
    #[arg(long)]
    pub collision: bool,
    /// Capture the whole window (panels included) instead of the 3D view alone: the app runs
    /// headless and its frame is rendered with the same wgpu renderer.
    #[arg(long)]
    pub window: bool,
    /// With `--window`: a solver-lab view to open (repeatable). `race` races every method from
    /// the rest pose to the goals before the solver chases them.
    #[arg(long = "lab", value_enum, value_name = "VIEW", requires = "window")]
    pub lab: Vec<LabView>,
}

fn joint_index(rig: &Rig, name: &str, what: &str, label: &str) -> Result<usize> {
    rig.find(name).with_context(|| {
        let mut names: Vec<String> = rig
            .joints()
            .iter()
            .take(12)
            .map(|j| super::printable(&j.name))
            .collect();
        if rig.len() > 12 {
            names.push("…".into());
        }
        format!(
            "{what}: {label} has no joint '{}' (joints: {})",
            name.escape_debug(),
            names.join(", ")
        )
    })
}

/// The image's bytes in the format its name asks for.
fn encode(image: &image::RgbaImage, path: &std::path::Path) -> Result<Vec<u8>> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    match image_format(path) {
        Some(ImageFormat::Jpeg) => image::DynamicImage::ImageRgba8(image.clone())
            .to_rgb8()
            .write_to(&mut bytes, image::ImageFormat::Jpeg),
        Some(ImageFormat::Png) => image.write_to(&mut bytes, image::ImageFormat::Png),
        None => return Err(bad_extension(path)),
    }
    .with_context(|| format!("{}: cannot encode the image", path.display()))?;
    Ok(bytes.into_inner())
}

fn bad_extension(path: &std::path::Path) -> anyhow::Error {
    anyhow::anyhow!(
        "{}: the image format follows the name's extension: .png, .jpg or .jpeg",
        path.display()
    )
}

pub(super) fn run(a: &ScreenshotArgs, allowed: &[PathBuf]) -> Result<()> {
    if a.window {
        return run_window(a, allowed);
    }
    // the meshes as the gltf crate reads them; a file it refuses is drawn as a skeleton
    let source = open_rig(&a.rig, allowed)?;
    if let Some(e) = &source.asset_error {
        eprintln!("warning: {e}; drawing the skeleton only");
    }
    let load_warnings = source.file.warnings.clone();
    let file = &source.file;
    let mut outputs = Outputs::new(file.inputs.iter().cloned());
    outputs.add(&a.out)?;
    if image_format(&a.out).is_none() {
        return Err(bad_extension(&a.out));
    }
    let rig = &file.rig;
    let label = &source.label;
    for g in a.goals.iter().chain(&a.poles) {
        joint_index(rig, &g.effector, "--goal", label)?;
    }
    // the goals as solve makes them: on the grabbed points, each moving its default chain
    let defaults = source.default_goals();
    let goals = goals_for(
        file,
        &defaults,
        &super::AskedGoals {
            goals: &a.goals,
            poles: &a.poles,
            ..super::AskedGoals::default()
        },
        label,
    )?;
    let selected = a
        .select
        .as_deref()
        .map(|name| joint_index(rig, name, "--select", label))
        .transpose()?;
    let mut q = file.pose.clone().unwrap_or_else(|| rig.rest_pose());
    let problem = Problem::new(rig, &goals);
    let solved = solve_for_shot(a, &problem, &mut q, label)?;
    let mut world = Vec::new();
    forward_kinematics(rig, &q, &mut world);
    let markers: Vec<GoalMarker> = goals
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let pole = k >= a.goals.len();
            GoalMarker {
                unreachable: !pole
                    && g.world_point(&world).distance(g.position) > problem.tolerance.position,
                pole,
                ..GoalMarker::from(g)
            }
        })
        .collect();
    let shot = render_rig(&RigShot {
        rig_file: file,
        asset: source.asset.as_ref(),
        q: &q,
        goals: &markers,
        selected,
        up: match a.up {
            UpArg::Auto => None,
            UpArg::Y => Some(Up::Y),
            UpArg::Z => Some(Up::Z),
        },
        view: a.view.into(),
        collision: a.collision,
        width: a.size.width,
        height: a.size.height,
    })?;
    outputs.write(&[&encode(&shot.image, &a.out)?])?;
    // said once the work is done, so that a refusal stays one line
    tell_warnings(&load_warnings);
    let unreachable = markers.iter().filter(|m| m.unreachable).count();
    for n in &shot.notes {
        eprintln!("warning: {n}");
    }
    println!(
        "{label}: {}x{}, {} joints, {} goal(s){}{} -> {} (adapter {})",
        a.size.width,
        a.size.height,
        rig.len(),
        a.goals.len(),
        if unreachable > 0 {
            format!(" ({unreachable} unreachable)")
        } else {
            String::new()
        },
        solved,
        a.out.display(),
        shot.adapter,
    );
    Ok(())
}

/// Solves `q` toward the shot's goals as `solve` does (restarts within a budget when one
/// search falls short); what the summary line says of it (empty without goals).
fn solve_for_shot(
    a: &ScreenshotArgs,
    problem: &Problem,
    q: &mut [f64],
    label: &str,
) -> Result<String> {
    if problem.goals.is_empty() {
        return Ok(String::new());
    }
    let mut solver = a.solver.solver();
    let opts = SolveOptions {
        restarts: Some(Restarts::timed(std::time::Duration::from_millis(50), 1)),
        ..SolveOptions::default()
    };
    let report = ik::solve(solver.as_mut(), problem, q, &opts)
        .with_context(|| format!("{label}: solving towards the goals"))?;
    Ok(format!(
        ", solver {}: {} after {} iterations",
        a.solver,
        if report.converged {
            "reached"
        } else {
            "not reached"
        },
        report.iterations
    ))
}

fn named(points: &[GoalArg]) -> Vec<NamedPoint> {
    points
        .iter()
        .map(|g| NamedPoint {
            joint: g.effector.clone(),
            position: g.position,
        })
        .collect()
}

fn run_window(a: &ScreenshotArgs, allowed: &[PathBuf]) -> Result<()> {
    // the output is checked against the rig's files before the window starts
    let inputs = open_rig(&a.rig, allowed)?.file.inputs;
    let mut outputs = Outputs::new(inputs);
    outputs.add(&a.out)?;
    if image_format(&a.out).is_none() {
        return Err(bad_extension(&a.out));
    }
    let shot = crate::app::window_shot::render_window(&WindowShot {
        rig: a.rig.clone(),
        width: a.size.width,
        height: a.size.height,
        solver: a.solver,
        goals: named(&a.goals),
        poles: named(&a.poles),
        select: a.select.clone(),
        lab: a.lab.clone(),
        allowed: allowed.to_vec(),
        collision: a.collision,
    })?;
    outputs.write(&[&encode(&shot.image, &a.out)?])?;
    println!(
        "{}: window {}x{}, {}; residual {:.3} mm -> {}",
        a.rig.display(),
        shot.image.width(),
        shot.image.height(),
        shot.outcome,
        shot.residual_mm,
        a.out.display()
    );
    Ok(())
}
