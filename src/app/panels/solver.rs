//! Solver settings: method, iterations per frame, damping, tolerance; play / pause / step.

use crate::app::command::Command;
use crate::app::SolverSettings;
use crate::ik::SOLVER_NAMES;

/// Draws the solver panel.
pub fn show(ui: &mut egui::Ui, settings: &SolverSettings, out: &mut Vec<Command>) {
    ui.heading("Solver");
    let mut s = settings.clone();
    egui::ComboBox::from_label("method")
        .selected_text(s.method.as_str())
        .show_ui(ui, |ui| {
            for name in SOLVER_NAMES {
                ui.selectable_value(&mut s.method, (*name).to_string(), *name)
                    .on_hover_text("damped least squares with Levenberg–Marquardt damping");
            }
        });
    ui.add(
        egui::Slider::new(&mut s.iterations_per_frame, 1..=200)
            .logarithmic(true)
            .text("iterations / frame"),
    );
    ui.add(
        egui::Slider::new(&mut s.initial_damping, 1e-6..=1.0)
            .logarithmic(true)
            .text("initial damping"),
    )
    .on_hover_text("λ relative to the Jacobian's scale when a search starts; it then adapts");
    ui.add(
        egui::Slider::new(&mut s.tolerance_mm, 0.001..=10.0)
            .logarithmic(true)
            .suffix(" mm")
            .text("tolerance"),
    );
    if s != *settings {
        out.push(Command::SetSolverSettings(s));
    }
    ui.horizontal(|ui| {
        if settings.playing {
            if ui.button("Pause").clicked() {
                out.push(Command::SetPlaying(false));
            }
        } else if ui.button("Play").clicked() {
            out.push(Command::SetPlaying(true));
        }
        if ui
            .add_enabled(!settings.playing, egui::Button::new("Step"))
            .clicked()
        {
            out.push(Command::StepOnce);
        }
    });
}
