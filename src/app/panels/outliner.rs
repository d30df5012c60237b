//! The joint tree: select a joint; right-click to make it an effector or to lock it.

use std::collections::HashSet;

use crate::app::command::Command;
use crate::app::document::{Document, Selection};

/// Which subtrees the user folded away.
#[derive(Debug, Default)]
pub struct OutlinerState {
    pub collapsed: HashSet<usize>,
}

/// Draws the outliner.
pub fn show(ui: &mut egui::Ui, doc: &Document, state: &mut OutlinerState, out: &mut Vec<Command>) {
    let rig = doc.rig();
    ui.heading("Outliner");
    ui.label(format!("{} joints, {} DOFs", rig.len(), rig.dof_count()));
    ui.separator();
    // depth of each joint (parents come first)
    let mut depth = vec![0usize; rig.len()];
    let mut hidden = vec![false; rig.len()];
    for i in 0..rig.len() {
        if let Some(p) = rig.joint(i).parent {
            depth[i] = depth[p] + 1;
            hidden[i] = hidden[p] || state.collapsed.contains(&p);
        }
    }
    let goal_on: HashSet<usize> = doc.goals.iter().map(|g| g.effector).collect();
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            for i in 0..rig.len() {
                if hidden[i] {
                    continue;
                }
                let joint = rig.joint(i);
                ui.horizontal(|ui| {
                    ui.add_space(depth[i] as f32 * 12.0);
                    if rig.children(i).is_empty() {
                        ui.add_space(18.0);
                    } else {
                        let open = !state.collapsed.contains(&i);
                        let arrow = if open { "v" } else { ">" };
                        if ui
                            .small_button(arrow)
                            .on_hover_text("fold / unfold")
                            .clicked()
                        {
                            if open {
                                state.collapsed.insert(i);
                            } else {
                                state.collapsed.remove(&i);
                            }
                        }
                    }
                    let (dot, _) =
                        ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
                    ui.painter()
                        .circle_filled(dot.center(), 4.0, super::kind_color(&joint.kind));
                    let mut text = egui::RichText::new(&joint.name);
                    if doc.locked[i] {
                        text = text.italics().weak();
                    }
                    let selected = doc.selection == Selection::Joint(i);
                    let r = ui.selectable_label(selected, text);
                    if r.clicked() {
                        out.push(Command::Select(Selection::Joint(i)));
                    }
                    if goal_on.contains(&i) {
                        ui.weak("goal").on_hover_text("effector with a goal");
                    }
                    if doc.locked[i] {
                        ui.weak("locked").on_hover_text("locked: excluded from IK");
                    }
                    r.context_menu(|ui| {
                        if ui.button("Make effector (add goal)").clicked() {
                            out.push(Command::AddGoal { effector: i });
                            ui.close();
                        }
                        let lock = if doc.locked[i] {
                            "Unlock"
                        } else {
                            "Lock (exclude from IK)"
                        };
                        if ui.button(lock).clicked() {
                            out.push(Command::SetLocked {
                                joint: i,
                                locked: !doc.locked[i],
                            });
                            ui.close();
                        }
                    });
                });
            }
        });
}
