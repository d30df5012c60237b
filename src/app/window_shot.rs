//! The whole window, headless: the app runs for a few frames and its frame is rendered through
//! egui_kittest's wgpu renderer (our viewport renderer included). Used by `screenshot --window`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use egui_kittest::Harness;
use glam::DVec3;

use super::lab::{LabView, RaceSetup};
use super::{AppOptions, Command, PlaygroundApp, Selection};

/// A joint named by the user, and a point for it.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedPoint {
    pub joint: String,
    pub position: DVec3,
}

/// What to show in the window.
#[derive(Clone, Debug, Default)]
pub struct WindowShot {
    /// A rig file, or a built-in rig's name.
    pub rig: PathBuf,
    pub width: u32,
    pub height: u32,
    /// The IK method.
    pub solver: crate::ik::Method,
    /// Goals for effectors (their default goals move there; others are added).
    pub goals: Vec<NamedPoint>,
    /// Pole goals for joints.
    pub poles: Vec<NamedPoint>,
    /// A joint to select.
    pub select: Option<String>,
    /// Solver-lab views to open.
    pub lab: Vec<LabView>,
    /// Folders the rig's references may reach besides its own.
    pub allowed: Vec<PathBuf>,
    /// Show a robot's collision geometry.
    pub collision: bool,
}

/// The window's image and how the chase ended.
#[derive(Debug)]
pub struct WindowImage {
    pub image: image::RgbaImage,
    /// The largest error of the goals proper (mm).
    pub residual_mm: f64,
    /// How the chase ended, in words.
    pub outcome: String,
}

/// The most frames the chase runs before the window is captured.
pub const MAX_CHASE_FRAMES: usize = 600;

/// The largest window side rendered (the GPUs' common texture limit).
pub const MAX_WINDOW_SIDE: u32 = 8192;

/// Renders the window on `req.rig` with its goals moved to `req.goals`.
pub fn render_window(req: &WindowShot) -> Result<WindowImage> {
    anyhow::ensure!(
        req.width <= MAX_WINDOW_SIDE && req.height <= MAX_WINDOW_SIDE,
        "--size {}x{}: the window can be at most {MAX_WINDOW_SIDE} pixels a side",
        req.width,
        req.height
    );
    let size = egui::vec2(req.width as f32, req.height as f32);
    let mut h = Harness::builder()
        .with_size(size)
        .wgpu()
        .build_eframe(|cc| {
            PlaygroundApp::new(
                cc,
                AppOptions {
                    allowed_dirs: req.allowed.clone(),
                    in_window_dialogs: true,
                    ..AppOptions::default()
                },
            )
        });
    h.state_mut().apply(Command::Open(req.rig.clone()));
    h.state_mut().wait_for_load();
    if let Some(err) = h.state().messages.error.clone() {
        anyhow::bail!("{err}");
    }
    let mut settings = h.state().settings.clone();
    settings.method = req.solver;
    h.state_mut().apply(Command::SetSolverSettings(settings));
    place_goals(h.state_mut(), req)?;
    if let Some(name) = &req.select {
        let app = h.state_mut();
        let j =
            app.doc.rig().find(name).with_context(|| {
                format!("--select: the rig has no joint '{}'", name.escape_debug())
            })?;
        app.apply(Command::Select(Selection::Joint(j)));
    }
    apply_lab_views(h.state_mut(), &req.lab);
    if req.collision {
        h.state_mut().apply(Command::SetShowCollision(true));
    }
    // let the solver chase the goals until it converges (and the pose is still) or settles,
    // within a cap
    let mut frames = 0;
    while frames < MAX_CHASE_FRAMES {
        h.run_steps(1);
        frames += 1;
        let app = h.state();
        if !app.chase.is_active() && (app.stats.converged || app.stats.stalled) {
            break;
        }
    }
    if !req.lab.is_empty() {
        // frame what the lab views added too (ghosts), at the solved pose
        h.state_mut().apply(Command::FrameCamera);
    }
    // the view settles to its size (the panels take theirs over a few frames; the lab's
    // windows wait for it to open beside the rig)
    for _ in 0..MAX_CHASE_FRAMES {
        if h.state().viewport.has_settled() {
            break;
        }
        h.run_steps(1);
    }
    h.run_steps(2);
    let image = h
        .render()
        .map_err(|e| anyhow::anyhow!("rendering the window: {e}"))?;
    let stats = &h.state().stats;
    let outcome = if stats.converged {
        format!("converged after {frames} frames")
    } else if stats.stalled {
        format!("settled after {frames} frames: a goal is out of reach")
    } else {
        format!("still solving after {frames} frames (the cap)")
    };
    Ok(WindowImage {
        image,
        residual_mm: stats.residual_mm,
        outcome,
    })
}

/// Exactly the goals given (the default ones only when none are): each on its effector's
/// grabbed point, moving the chain of the effector's default goal, as solve makes them; then
/// the poles given.
fn place_goals(app: &mut PlaygroundApp, req: &WindowShot) -> Result<()> {
    if !req.goals.is_empty() {
        let defaults: Vec<(usize, Option<usize>)> =
            app.doc.goals.iter().map(|g| (g.effector, g.root)).collect();
        while !app.doc.goals.is_empty() {
            app.apply(Command::RemoveGoal(app.doc.goals.len() - 1));
        }
        for g in &req.goals {
            let rig = app.doc.rig();
            let effector = rig.find(&g.joint).with_context(|| {
                format!("--goal: the rig has no joint '{}'", g.joint.escape_debug())
            })?;
            app.apply(Command::AddGoal { effector });
            let k = app.doc.goals.len() - 1;
            if let Some(&(_, root)) = defaults.iter().find(|(e, _)| *e == effector) {
                app.apply(Command::SetGoalChain { goal: k, root });
            }
            app.apply(Command::MoveGoal {
                goal: k,
                position: g.position,
            });
        }
    }
    for p in &req.poles {
        let joint = app.doc.rig().find(&p.joint).with_context(|| {
            format!("--pole: the rig has no joint '{}'", p.joint.escape_debug())
        })?;
        app.apply(Command::AddPoleOn {
            joint,
            position: p.position,
        });
    }
    Ok(())
}

/// Opens the solver-lab views of `--lab` with the commands the Lab menu sends. A race runs
/// here, from the current pose, before the solver chases the goals: the window's Run button
/// starts one on a worker thread, and the capture must not come before its result.
fn apply_lab_views(app: &mut PlaygroundApp, views: &[LabView]) {
    for &view in views {
        app.apply(Command::SetLab { view, on: true });
    }
    if views.contains(&LabView::Race) {
        let setup = RaceSetup::from_document(&app.doc, &app.settings, app.lab.race.iterations);
        app.lab.race.run_blocking(&setup);
    }
}
