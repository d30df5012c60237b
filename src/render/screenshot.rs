//! `ik-playground screenshot`: render a rig (optionally solved towards goals) to a PNG,
//! headless, with the same renderer as the app.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::builder::PossibleValuesParser;
use clap::{Args, ValueEnum};
use glam::DVec3;
use image::RgbaImage;

use super::camera::{Camera, Up};
use super::model::MeshModel;
use super::offscreen::{describe_adapter, AdapterPreference, OffscreenRenderer};
use super::scene::{guess_up, GoalMarker, SceneView, Selection, ViewMode};
use crate::ik::{self, Goal, Problem, SolveOptions, SOLVER_NAMES};
use crate::io::gltf_import::load_gltf;
use crate::kinematics::forward_kinematics_frames;

/// Image size `WIDTHxHEIGHT`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageSize {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
}

/// Radius of a goal sphere in a 720-pixel-high screenshot.
const HANDLE_PIXELS: f32 = 9.0;
/// Smallest joint marker radius in a 720-pixel-high screenshot.
const MIN_MARKER_PIXELS: f32 = 3.0;

/// Largest side `--size` accepts.
pub const MAX_SIDE: u32 = 16384;

/// Parses `WIDTHxHEIGHT` (e.g. `1280x720`), each side `1..=16384`.
pub fn parse_size(s: &str) -> Result<ImageSize, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, e.g. 1280x720, got '{s}'"))?;
    let side = |v: &str, what: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("{what} '{v}' is not a whole number (expected WIDTHxHEIGHT)"))?;
        if n == 0 || n > MAX_SIDE {
            return Err(format!("{what} {n} is out of range 1..={MAX_SIDE}"));
        }
        Ok(n)
    };
    Ok(ImageSize {
        width: side(w, "width")?,
        height: side(h, "height")?,
    })
}

pub use crate::cli::{parse_goal, GoalArg};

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

/// Arguments of `screenshot`.
#[derive(Debug, Args)]
pub struct ScreenshotArgs {
    /// The rig file (.gltf, .glb, .vrm).
    pub rig: PathBuf,
    /// Where to write the PNG (written atomically).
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
    #[arg(long, value_parser = PossibleValuesParser::new(SOLVER_NAMES), default_value = SOLVER_NAMES[0])]
    pub solver: String,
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
    /// Capture the whole window (panels included) instead of the 3D view alone: the app runs
    /// headless and its frame is rendered with the same wgpu renderer. RIG may also name a
    /// built-in rig (humanoid, planar2, lecture4, arm7, tentacle).
    #[arg(long)]
    pub window: bool,
    /// With `--window`: a solver-lab view to open (repeatable). `race` races every method from
    /// the rest pose to the goals before the solver chases them.
    #[arg(long = "lab", value_enum, value_name = "VIEW")]
    pub lab: Vec<LabView>,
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

/// Solver-lab views `screenshot --window --lab` can open.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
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

fn joint_index(rig: &crate::kinematics::Rig, name: &str, what: &str) -> Result<usize> {
    rig.find(name).with_context(|| {
        let mut names: Vec<&str> = rig
            .joints()
            .iter()
            .map(|j| j.name.as_str())
            .take(12)
            .collect();
        if rig.len() > 12 {
            names.push("…");
        }
        format!(
            "{what}: the rig has no joint '{}' (joints: {})",
            name.escape_debug(),
            names.join(", ")
        )
    })
}

/// Writes `image` as a PNG next to `path` and renames it into place, so readers never see a
/// partial file.
pub fn write_png_atomic(path: &Path, image: &RgbaImage) -> Result<()> {
    crate::io::write_atomic(path, |w| {
        image
            .write_to(w, image::ImageFormat::Png)
            .map_err(std::io::Error::other)
    })
    .with_context(|| format!("writing {}", path.display()))
}

/// Runs `screenshot`: load, solve towards the goals (if any), build the scene, frame it,
/// render offscreen and write the PNG. Prints one summary line.
pub fn run_screenshot(args: &ScreenshotArgs) -> Result<()> {
    anyhow::ensure!(
        args.lab.is_empty(),
        "--lab opens a window view: it needs --window"
    );
    let asset = load_gltf(&args.rig)?;
    let file = &asset.rig_file;
    let rig = &file.rig;
    anyhow::ensure!(
        !rig.is_empty(),
        "{}: the rig has no joints",
        args.rig.display()
    );
    let mut goals = Vec::with_capacity(args.goals.len());
    for g in &args.goals {
        let e = joint_index(rig, &g.effector, "--goal")?;
        goals.push(Goal::position(e, g.position));
    }
    for p in &args.poles {
        let j = joint_index(rig, &p.effector, "--pole")?;
        goals.push(Goal::pole(j, p.position).with_root(ik::limb_root(rig, j, &[])));
    }
    let selected = args
        .select
        .as_deref()
        .map(|name| joint_index(rig, name, "--select"))
        .transpose()?;

    let mut q = file.pose.clone().unwrap_or_else(|| rig.rest_pose());
    let mut solved = String::new();
    if !goals.is_empty() {
        let mut solver = ik::solver_by_name(&args.solver)?;
        let problem = Problem::new(rig, &goals);
        let report = ik::solve(solver.as_mut(), &problem, &mut q, &SolveOptions::default())
            .context("solving towards the goals")?;
        solved = format!(
            ", solver {}: {} after {} iterations",
            args.solver,
            if report.converged {
                "converged"
            } else {
                "not converged"
            },
            report.iterations
        );
    }
    let (mut world, mut frames) = (Vec::new(), Vec::new());
    forward_kinematics_frames(rig, &q, &mut world, &mut frames);

    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for w in &world {
        lo = lo.min(w.translation);
        hi = hi.max(w.translation);
    }
    let reach_tol = 1e-3 * (hi - lo).length().max(1e-3);
    let markers: Vec<GoalMarker> = goals
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let pole = k >= args.goals.len();
            GoalMarker {
                unreachable: !pole
                    && world[g.effector].translation.distance(g.position) > reach_tol,
                pole,
                ..GoalMarker::from(g)
            }
        })
        .collect();
    let up = match args.up {
        UpArg::Auto => guess_up(rig, &world, &frames),
        UpArg::Y => Up::Y,
        UpArg::Z => Up::Z,
    };
    // The mesh (a file whose meshes cannot be read is still drawn as a skeleton).
    let mut notes = Vec::new();
    // (read through the `gltf` crate, whose readers assert on some malformed data: contained)
    let read = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        MeshModel::from_asset(&asset)
    }));
    let model = match read {
        Ok(Ok(m)) if !m.is_empty() => {
            notes.extend(m.warnings.iter().cloned());
            Some(m)
        }
        Ok(Ok(_)) => None,
        Ok(Err(e)) => {
            notes.push(format!("{e}; drawing the skeleton only"));
            None
        }
        Err(_) => {
            notes.push(format!(
                "{}: its meshes could not be read (malformed data); drawing the skeleton only",
                args.rig.display()
            ));
            None
        }
    };
    let mut scene = SceneView::new();
    scene.options.up = up;
    scene.options.view = if model.is_some() {
        args.view.into()
    } else {
        ViewMode::Skeleton
    };
    let selection = Selection {
        joint: selected,
        ..Selection::default()
    };
    let mut mesh_box = None;
    if let Some(m) = &model {
        m.fill_palette(&world, &mut scene.skin_palette);
        mesh_box = m.bounds(&scene.skin_palette);
    }
    let fill = |scene: &mut SceneView| {
        scene.fill_from_rig(rig, &world, &frames, &selection, &markers);
        if let (Some((lo, hi)), true) = (mesh_box, scene.options.view.shows_mesh()) {
            scene.include_box(lo, hi);
        }
    };
    fill(&mut scene);

    // Frame, then size the goal handles (and, for huge rigs, the markers) in pixels and frame
    // again with the final sizes.
    let ImageSize { width, height } = args.size;
    let aspect = width as f32 / height as f32;
    let mut camera = Camera::new(up);
    if let Some((lo, hi)) = scene.bounds {
        camera.frame_aspect(lo, hi, aspect);
        let px = camera.world_per_pixel(height as f32) * (height as f32 / 720.0).max(0.5);
        scene.options.handle_radius = Some(HANDLE_PIXELS * px);
        if scene.marker_radius < MIN_MARKER_PIXELS * px {
            scene.options.marker_scale = MIN_MARKER_PIXELS * px / scene.marker_radius.max(1e-9);
        }
        fill(&mut scene);
        if let Some((lo, hi)) = scene.bounds {
            camera.frame_aspect(lo, hi, aspect);
        }
    }
    let mut offscreen =
        OffscreenRenderer::new(AdapterPreference::Hardware).context("opening a GPU device")?;
    if model.is_some() && !offscreen.gpu_skinning() {
        notes.push(format!(
            "{} has no storage buffers in vertex shaders: the mesh is skinned on the CPU",
            describe_adapter(offscreen.adapter_info())
        ));
    }
    offscreen
        .set_model(model.as_ref())
        .context("uploading the mesh")?;
    let image = offscreen
        .render(&scene, &camera, width, height)
        .context("rendering")?;
    write_png_atomic(&args.out, &image)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let unreachable = markers.iter().filter(|m| m.unreachable).count();
    for n in &notes {
        eprintln!("warning: {n}");
    }
    println!(
        "{}: {width}x{height}, {} joints, {} goal(s){}{} -> {} (adapter {})",
        args.rig.display(),
        rig.len(),
        args.goals.len(),
        if unreachable > 0 {
            format!(" ({unreachable} unreachable)")
        } else {
            String::new()
        },
        solved,
        args.out.display(),
        describe_adapter(offscreen.adapter_info()),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes() {
        assert_eq!(
            parse_size("1280x720"),
            Ok(ImageSize {
                width: 1280,
                height: 720
            })
        );
        assert_eq!(parse_size("64X48").map(|s| s.width), Ok(64));
        for bad in [
            "", "1280", "x720", "0x10", "10x0", "1.5x2", "-3x4", "99999x10", "axb",
        ] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn goals() {
        let g = parse_goal("hand_l=0.5,1.0,-0.25").expect("parses");
        assert_eq!(g.effector, "hand_l");
        assert_eq!(g.position, DVec3::new(0.5, 1.0, -0.25));
        assert_eq!(
            parse_goal("a=b=1,2,3").map(|g| g.effector),
            Ok("a=b".into())
        );
        for bad in [
            "hand",
            "=1,2,3",
            "h=1,2",
            "h=1,2,3,4",
            "h=1,x,3",
            "h=1,inf,3",
            "h=nan,0,0",
        ] {
            assert!(parse_goal(bad).is_err(), "{bad}");
        }
    }
}
