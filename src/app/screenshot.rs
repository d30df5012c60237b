//! `ik-playground screenshot --window`: the whole app, run headless for a few frames and
//! rendered through egui_kittest's wgpu renderer (our viewport renderer included).

use anyhow::{Context, Result};
use egui_kittest::Harness;

use super::lab::RaceSetup;
use super::{AppOptions, Command, PlaygroundApp, Selection};
use crate::render::screenshot::{write_png_atomic, LabView, ScreenshotArgs};

/// Renders the window on `args.rig` with its goals moved to `args.goals`, writes the PNG.
pub fn run_window_screenshot(args: &ScreenshotArgs) -> Result<()> {
    let size = egui::vec2(args.size.width as f32, args.size.height as f32);
    let mut h = Harness::builder()
        .with_size(size)
        .wgpu()
        .build_eframe(|cc| PlaygroundApp::new(cc, AppOptions::default()));
    h.state_mut().apply(Command::Open(args.rig.clone()));
    if let Some(err) = h.state().error.clone() {
        anyhow::bail!("{err}");
    }
    let mut settings = h.state().settings.clone();
    settings.method.clone_from(&args.solver);
    h.state_mut().apply(Command::SetSolverSettings(settings));
    for g in &args.goals {
        let app = h.state_mut();
        let rig = app.doc.rig();
        let effector = rig.find(&g.effector).with_context(|| {
            format!(
                "--goal: the rig has no joint '{}'",
                g.effector.escape_debug()
            )
        })?;
        let k = match app.doc.goals.iter().position(|x| x.effector == effector) {
            Some(k) => k,
            None => {
                app.apply(Command::AddGoal { effector });
                app.doc.goals.len() - 1
            }
        };
        app.apply(Command::MoveGoal {
            goal: k,
            position: g.position,
        });
    }
    for p in &args.poles {
        let app = h.state_mut();
        let joint = app.doc.rig().find(&p.effector).with_context(|| {
            format!(
                "--pole: the rig has no joint '{}'",
                p.effector.escape_debug()
            )
        })?;
        app.apply(Command::AddGoal { effector: joint });
        let k = app.doc.goals.len() - 1;
        app.doc.goals[k].pole = true;
        app.doc.goals[k].root = crate::ik::limb_root(app.doc.rig(), joint, &app.doc.locked);
        app.apply(Command::SetGoalPriority {
            goal: k,
            priority: crate::ik::POLE_PRIORITY,
        });
        app.apply(Command::MoveGoal {
            goal: k,
            position: p.position,
        });
    }
    if let Some(name) = &args.select {
        let app = h.state_mut();
        let j =
            app.doc.rig().find(name).with_context(|| {
                format!("--select: the rig has no joint '{}'", name.escape_debug())
            })?;
        app.apply(Command::Select(Selection::Joint(j)));
    }
    apply_lab_views(h.state_mut(), &args.lab);
    // let the solver chase the goals (it idles once converged or settled)
    for _ in 0..300 {
        h.run_steps(1);
        let s = &h.state().stats;
        if s.converged || s.stalled {
            break;
        }
    }
    if !args.lab.is_empty() {
        // frame what the lab views added too (ghosts), at the solved pose
        h.state_mut().apply(Command::FrameCamera);
    }
    h.run_steps(2);
    let image = h
        .render()
        .map_err(|e| anyhow::anyhow!("rendering the window: {e}"))?;
    write_png_atomic(&args.out, &image)?;
    let stats = &h.state().stats;
    println!(
        "{}: window {}x{}, residual {:.3} mm -> {}",
        args.rig.display(),
        image.width(),
        image.height(),
        stats.residual_mm,
        args.out.display()
    );
    Ok(())
}

/// Opens the solver-lab views of `--lab` (a race runs here, from the current pose, before the
/// solver chases the goals).
fn apply_lab_views(app: &mut PlaygroundApp, views: &[LabView]) {
    let lab = &mut app.lab;
    for v in views {
        match v {
            LabView::Residual => lab.windows.residual = true,
            LabView::Race => lab.windows.race = true,
            LabView::Jacobian => lab.windows.jacobian = true,
            LabView::Ellipsoid => lab.jacobian.show_ellipsoid = true,
            LabView::Arrows => lab.jacobian.show_arrows = true,
            LabView::Ghosts => lab.ghosts.enabled = true,
            LabView::Workspace => lab.cloud.enabled = true,
        }
    }
    if views.contains(&LabView::Race) {
        let setup = RaceSetup::from_document(&app.doc, &app.settings, app.lab.race.iterations);
        app.lab.race.run_blocking(&setup);
    }
}
