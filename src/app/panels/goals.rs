//! Effectors and their goals: role, chain (length, or the whole body), typed position and
//! orientation, mode, weight, priority, pin, pole, mirror, enable, remove, snap to effector;
//! and how goals are dragged (mirror drag, plane lock, the snapping step).

use glam::{DQuat, DVec3, EulerRot};

use crate::app::command::Command;
use crate::app::document::{Document, GoalMode, Selection};
use crate::app::EditOptions;
use crate::ik::body;
use crate::motion::Chase;

/// Draws the goals panel.
pub fn show(
    ui: &mut egui::Ui,
    doc: &Document,
    chase: &Chase,
    edit: &EditOptions,
    out: &mut Vec<Command>,
) {
    ui.heading("Goals");
    drag_options(ui, edit, out);
    if doc.goals.is_empty() {
        ui.label("No goals. Right-click a joint in the outliner: Make effector.");
    }
    let world = doc.world();
    // a drag speed that suits the rig's size: about a thousandth of it per pixel
    let extent = world
        .iter()
        .map(|w| w.translation.length())
        .fold(0.0f64, f64::max)
        .max(1e-3);
    for (k, g) in doc.goals.iter().enumerate() {
        ui.push_id(k, |ui| {
            header(ui, doc, chase, k, out);
            if !expanded(doc, k) {
                return;
            }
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
            chain(ui, doc, k, out);
            typed_frame(ui, doc, k, extent, out);
            actions(ui, doc, k, out);
        });
        ui.separator();
    }
}

/// Mirror drag, plane lock and the snapping step.
fn drag_options(ui: &mut egui::Ui, edit: &EditOptions, out: &mut Vec<Command>) {
    ui.horizontal_wrapped(|ui| {
        let mut mirror = edit.mirror_drag;
        if ui
            .checkbox(&mut mirror, "mirror drag")
            .on_hover_text(
                "dragging a goal moves the goal of the opposite limb mirrored (hand.L ↔ hand.R)",
            )
            .changed()
        {
            out.push(Command::SetMirrorDrag(mirror));
        }
        let mut plane = edit.plane_lock;
        if ui
            .checkbox(&mut plane, "plane lock")
            .on_hover_text(
                "a goal whose chain turns about one axis only (a planar arm) is dragged in the \
                 chain's plane, where it can be reached",
            )
            .changed()
        {
            out.push(Command::SetPlaneLock(plane));
        }
        let mut drag = edit.drag_plane;
        egui::ComboBox::from_id_salt("drag plane")
            .selected_text(format!("drag in: {}", drag.label()))
            .show_ui(ui, |ui| {
                for p in crate::app::DragPlane::ALL {
                    ui.selectable_value(&mut drag, p, p.label());
                }
            })
            .response
            .on_hover_text(
                "the plane a goal sphere is dragged in: facing the camera, the ground's plane \
                 through the goal, or two of the effector's own axes (the wheel moves it along \
                 the plane's normal)",
            );
        if drag != edit.drag_plane {
            out.push(Command::SetDragPlane(drag));
        }
        let mut step = edit.snap_step;
        if ui
            .add(
                egui::DragValue::new(&mut step)
                    .range(0.001..=10.0)
                    .speed(0.005)
                    .prefix("snap "),
            )
            .on_hover_text("hold Ctrl while dragging a goal: it snaps to a grid of this step")
            .changed()
        {
            out.push(Command::SetSnapStep(step));
        }
    });
}

/// The goal's name, role and how far its effector is from it.
/// Whether goal `k` shows its details (mode, chain, typed frame, actions): every goal does while
/// nothing, or a joint without a goal, is selected; else only the selected goal, or the goals of
/// the selected joint — the others keep their one-line header (click it to select the goal).
fn expanded(doc: &Document, k: usize) -> bool {
    match doc.selection {
        Selection::None => true,
        Selection::Goal(s) => s == k || s >= doc.goals.len(),
        Selection::Joint(j) => {
            doc.goals[k].effector == j || doc.goals.iter().all(|g| g.effector != j)
        }
    }
}

fn header(ui: &mut egui::Ui, doc: &Document, chase: &Chase, k: usize, out: &mut Vec<Command>) {
    let g = &doc.goals[k];
    let rig = doc.rig();
    let name = &rig.joint(g.effector).name;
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
            (false, false) => format!("{}: {name}", g.role.name()),
        };
        let tip = if g.pole {
            "a pole goal: pulls this joint towards the point in the null space of the goals \
             above it (the elbow or knee points at it)"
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
        let err = (doc.world()[g.effector].transform_point3(g.point) - g.position).length();
        if chase.is_unreachable(k) {
            ui.colored_label(
                egui::Color32::from_rgb(230, 90, 80),
                format!("unreachable ({:.1} mm)", err * 1e3),
            );
        } else if !chase.limited_by(k).is_empty() {
            ui.colored_label(
                egui::Color32::from_rgb(230, 170, 70),
                format!(
                    "{:.2} mm; orientation limited by {}",
                    err * 1e3,
                    chase.limited_by(k).join(", ")
                ),
            );
        } else {
            ui.weak(format!("{:.2} mm", err * 1e3));
        }
    });
}

/// The chain: its length in moving joints from the effector up (as Blender's chain length), or
/// the whole body.
fn chain(ui: &mut egui::Ui, doc: &Document, k: usize, out: &mut Vec<Command>) {
    let g = &doc.goals[k];
    let rig = doc.rig();
    let all = body::chain_movers(rig, g.effector, None);
    let now = body::chain_movers(rig, g.effector, g.root);
    ui.horizontal(|ui| {
        let mut whole = g.root.is_none();
        let mut n = now.len();
        let root_name = now.last().map_or("-", |&j| rig.joint(j).name.as_str());
        let r = ui.add_enabled(
            !whole && all.len() > 1,
            egui::DragValue::new(&mut n)
                .range(1..=all.len().max(1))
                .prefix("chain "),
        );
        if r.on_hover_ui(|ui| {
            ui.label(format!(
                "how many moving joints the goal moves, from its effector up (now from \
                 '{root_name}' down); the rest of the body holds still"
            ));
        })
        .changed()
        {
            out.push(Command::SetGoalChain {
                goal: k,
                root: Some(body::root_for_length(rig, g.effector, n)),
            });
        }
        if ui
            .checkbox(&mut whole, "whole body")
            .on_hover_text("the goal moves every joint above its effector")
            .changed()
        {
            let root = if whole {
                None
            } else {
                let defaults = body::default_goals(rig, &doc.file.hints, &[]);
                let others: Vec<usize> = doc
                    .goals
                    .iter()
                    .filter(|o| !o.pole)
                    .map(|o| o.effector)
                    .chain(defaults.iter().map(|d| d.effector))
                    .collect();
                Some(body::chain_root(rig, g.effector, &others))
            };
            out.push(Command::SetGoalChain { goal: k, root });
        }
        ui.weak(format!("from {root_name}"));
    });
}

/// The target position, and for a pose goal its orientation as Euler angles (degrees).
fn typed_frame(ui: &mut egui::Ui, doc: &Document, k: usize, extent: f64, out: &mut Vec<Command>) {
    let g = &doc.goals[k];
    let speed = extent * 1e-3;
    ui.horizontal(|ui| {
        let mut p = g.position.to_array();
        let mut changed = false;
        for (v, axis) in p.iter_mut().zip(["x ", "y ", "z "]) {
            changed |= ui
                .add_enabled(
                    !g.pinned,
                    egui::DragValue::new(v)
                        .speed(speed)
                        .max_decimals(4)
                        .prefix(axis),
                )
                .on_hover_text("the goal's position (world); type a value or drag")
                .changed();
        }
        if changed {
            out.push(Command::MoveGoal {
                goal: k,
                position: DVec3::from_array(p),
            });
        }
    });
    if g.mode == GoalMode::Pose {
        ui.horizontal(|ui| {
            let (x, y, z) = g.orientation.to_euler(EulerRot::XYZ);
            let mut e = [x.to_degrees(), y.to_degrees(), z.to_degrees()];
            let mut changed = false;
            for (v, axis) in e.iter_mut().zip(["rx ", "ry ", "rz "]) {
                changed |= ui
                    .add_enabled(
                        !g.pinned,
                        egui::DragValue::new(v)
                            .speed(0.5)
                            .max_decimals(2)
                            .suffix("°")
                            .prefix(axis),
                    )
                    .on_hover_text(
                        "the goal's orientation (world), as rotations about x, then y, then z",
                    )
                    .changed();
            }
            if changed {
                out.push(Command::SetGoalOrientation {
                    goal: k,
                    orientation: DQuat::from_euler(
                        EulerRot::XYZ,
                        e[0].to_radians(),
                        e[1].to_radians(),
                        e[2].to_radians(),
                    ),
                });
            }
        });
    }
}

/// Pin, pole, snap, mirror and remove.
fn actions(ui: &mut egui::Ui, doc: &Document, k: usize, out: &mut Vec<Command>) {
    let g = &doc.goals[k];
    ui.horizontal(|ui| {
        let mut pinned = g.pinned;
        if ui
            .checkbox(&mut pinned, "pin")
            .on_hover_text(
                "hold the effector where it is now (position and orientation, priority 0); a \
                 pinned goal cannot be dragged",
            )
            .changed()
        {
            out.push(Command::SetGoalPinned { goal: k, pinned });
        }
        if !g.pole
            && ui
                .add_enabled(doc.pole_for(k).is_some(), egui::Button::new("pole").small())
                .on_hover_text(
                    "add a pole goal for this limb: the joint above the effector (elbow, knee) \
                     turns towards it, one priority level below",
                )
                .on_disabled_hover_text(
                    "no room for a pole: the goal's chain has no motion that keeps the effector \
                     in place and moves a joint above it (more DOFs than the goal fixes, and two \
                     moving joints above the effector)",
                )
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
        // the effector's own partner (by name) first: the common case, and cheap every frame
        let rig = doc.rig();
        let pairs = body::mirror_joint(rig, g.effector).is_some()
            || !doc.mirror_pairs(g.effector).is_empty();
        if ui
            .add_enabled(pairs, egui::Button::new("mirror").small())
            .on_hover_text("copy this limb's pose onto the opposite limb, mirrored")
            .on_disabled_hover_text(
                "no joint on the other side pairs with this one by name or by the limbs' shape",
            )
            .clicked()
        {
            out.push(Command::MirrorPose { joint: g.effector });
        }
        if ui
            .small_button("remove")
            .on_hover_text("remove goal")
            .clicked()
        {
            out.push(Command::RemoveGoal(k));
        }
    });
}
