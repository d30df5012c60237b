//! Effectors and their goals: mode, weight, priority, pin, pole, enable, remove, snap to
//! effector.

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
                let label = match (g.pole, g.pinned) {
                    (true, _) => format!("pole: {name}"),
                    (false, true) => format!("pinned: {name}"),
                    (false, false) => format!("goal: {name}"),
                };
                let tip = if g.pole {
                    "a pole goal: pulls this joint towards the point in the null space of the \
                     goals above it (the elbow or knee points at it)"
                } else if g.pinned {
                    "pinned: holds the effector's frame where it was pinned"
                } else {
                    "the effector's goal; drag its handle in the viewport"
                };
                if ui
                    .selectable_label(selected, label)
                    .on_hover_text(tip)
                    .clicked()
                {
                    out.push(Command::Select(Selection::Goal(k)));
                }
                let err = (world[g.effector].transform_point3(g.point) - g.position).length();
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
                let mut priority = g.priority;
                if ui
                    .add(
                        egui::DragValue::new(&mut priority)
                            .range(0..=crate::ik::MAX_PRIORITY)
                            .prefix("p "),
                    )
                    .on_hover_text(
                        "priority level, 0 highest: a lower level only uses the motions that \
                         leave every higher level's goals where they are (task-priority \
                         null-space projection); goals on one level trade off by weight. \
                         Only lm, dls and pinv take several levels",
                    )
                    .changed()
                {
                    out.push(Command::SetGoalPriority { goal: k, priority });
                }
            });
            ui.horizontal(|ui| {
                let mut pinned = g.pinned;
                if ui
                    .checkbox(&mut pinned, "pin")
                    .on_hover_text(
                        "hold the effector where it is now (position and orientation, \
                         priority 0); a pinned goal cannot be dragged",
                    )
                    .changed()
                {
                    out.push(Command::SetGoalPinned { goal: k, pinned });
                }
                if !g.pole
                    && ui
                        .add_enabled(
                            doc.pole_for(g.effector).is_some(),
                            egui::Button::new("pole").small(),
                        )
                        .on_hover_text(
                            "add a pole goal for this limb: the joint above the effector (elbow, \
                             knee) turns towards it, one priority level below",
                        )
                        .on_disabled_hover_text("a pole needs two moving joints above the effector")
                        .clicked()
                {
                    out.push(Command::AddPole { goal: k });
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
