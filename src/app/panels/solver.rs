//! Solver settings: method, iterations per frame, damping, tolerance; play / pause / step.

use crate::app::command::Command;
use crate::app::SolverSettings;
use crate::ik::{solver_description, SOLVER_NAMES};

/// Draws the solver panel.
pub fn show(ui: &mut egui::Ui, settings: &SolverSettings, out: &mut Vec<Command>) {
    ui.heading("Solver");
    let mut s = settings.clone();
    egui::ComboBox::from_label("method")
        .selected_text(s.method.as_str())
        .show_ui(ui, |ui| {
            for name in SOLVER_NAMES {
                ui.selectable_value(&mut s.method, (*name).to_string(), *name)
                    .on_hover_text(solver_description(name));
            }
        })
        .response
        .on_hover_text(solver_description(&settings.method));
    ui.add(
        egui::Slider::new(&mut s.iterations_per_frame, 1..=200)
            .logarithmic(true)
            .text("iterations / frame"),
    )
    .on_hover_text("IK iterations run each frame while a goal is not met");
    ui.add_enabled(
        s.method == "lm",
        egui::Slider::new(&mut s.initial_damping, 1e-6..=1.0)
            .logarithmic(true)
            .text("initial damping"),
    )
    .on_hover_text("Levenberg–Marquardt: λ relative to the Jacobian's scale when a search starts; it then adapts");
    ui.add(
        egui::Slider::new(&mut s.tolerance_mm, 0.001..=10.0)
            .logarithmic(true)
            .suffix(" mm")
            .text("tolerance"),
    )
    .on_hover_text("a goal counts as reached within this distance");
    if s != *settings {
        out.push(Command::SetSolverSettings(s));
    }
    ui.horizontal(|ui| {
        if settings.playing {
            if ui
                .button("Pause")
                .on_hover_text("stop chasing the goals")
                .clicked()
            {
                out.push(Command::SetPlaying(false));
            }
        } else if ui
            .button("Play")
            .on_hover_text("chase the goals every frame")
            .clicked()
        {
            out.push(Command::SetPlaying(true));
        }
        if ui
            .add_enabled(!settings.playing, egui::Button::new("Step"))
            .on_hover_text("one frame's iterations")
            .clicked()
        {
            out.push(Command::StepOnce);
        }
    });
}
