//! Effectors and their goals: mode, weight, enable, remove, snap to effector.

use crate::app::command::Command;
use crate::app::document::{Document, GoalMode, Selection};

/// Draws the goals panel.
pub fn show(ui: &mut egui::Ui, doc: &Document, out: &mut Vec<Command>) {
    ui.heading("Goals");
    if doc.goals.is_empty() {
        ui.label("No goals. Right-click a joint in the outliner: Make effector.");
    }
    let rig = doc.rig();
    let world = doc.world();
    for (k, g) in doc.goals.iter().enumerate() {
        let name = &rig.joint(g.effector).name;
        ui.push_id(k, |ui| {
            ui.horizontal(|ui| {
                let mut enabled = g.enabled;
                if ui
                    .checkbox(&mut enabled, "")
                    .on_hover_text("enable / disable")
                    .changed()
                {
                    out.push(Command::SetGoalEnabled { goal: k, enabled });
                }
                let selected = doc.selection == Selection::Goal(k);
                if ui
                    .selectable_label(selected, format!("goal: {name}"))
                    .clicked()
                {
                    out.push(Command::Select(Selection::Goal(k)));
                }
                let err = (world[g.effector].translation - g.position).length();
                if g.unreachable {
                    ui.colored_label(
                        egui::Color32::from_rgb(230, 90, 80),
                        format!("unreachable ({:.1} mm)", err * 1e3),
                    );
                } else {
                    ui.weak(format!("{:.2} mm", err * 1e3));
                }
            });
            ui.horizontal(|ui| {
                let mut mode = g.mode;
                egui::ComboBox::new("mode", "mode")
                    .selected_text(match mode {
                        GoalMode::Position => "position",
                        GoalMode::Pose => "pose",
                    })
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut mode, GoalMode::Position, "position");
                        ui.selectable_value(&mut mode, GoalMode::Pose, "pose");
                    });
                if mode != g.mode {
                    out.push(Command::SetGoalMode { goal: k, mode });
                }
                let mut w = g.weight;
                if ui
                    .add(
                        egui::DragValue::new(&mut w)
                            .range(0.01..=100.0)
                            .speed(0.05)
                            .prefix("w "),
                    )
                    .on_hover_text("weight")
                    .changed()
                {
                    out.push(Command::SetGoalWeight { goal: k, weight: w });
                }
                if ui
                    .small_button("snap")
                    .on_hover_text("snap goal to effector")
                    .clicked()
                {
                    out.push(Command::SnapGoal(k));
                }
                if ui
                    .small_button("remove")
                    .on_hover_text("remove goal")
                    .clicked()
                {
                    out.push(Command::RemoveGoal(k));
                }
            });
        });
        ui.separator();
    }
}
