//! The joint tree: select a joint; right-click to make it an effector or to lock it. A search
//! field narrows the tree to the joints whose names hold the text; every row shows the joint's
//! full name and its path on hover; the panel is resizable.

use std::collections::HashSet;

use crate::app::command::Command;
use crate::app::document::{Document, Selection};

/// The widest indentation (points): a deep rig (a robot's links and joints alternate) indents
/// each level less, so names keep their room; deeper still, rows stop indenting and show their
/// depth.
const MAX_INDENT: f32 = 96.0;

/// Which subtrees the user folded away.
#[derive(Debug, Default)]
pub struct OutlinerState {
    pub collapsed: HashSet<usize>,
    /// The search text (empty: the whole tree).
    pub filter: String,
}

/// Draws the outliner.
pub fn show(ui: &mut egui::Ui, doc: &Document, state: &mut OutlinerState, out: &mut Vec<Command>) {
    let rig = doc.rig();
    ui.heading("Outliner");
    ui.label(format!("{} joints, {} DOFs", rig.len(), rig.dof_count()));
    ui.add(
        egui::TextEdit::singleline(&mut state.filter)
            .hint_text("search joints")
            .desired_width(f32::INFINITY),
    )
    .on_hover_text("show the joints whose names hold this text (any case)");
    ui.separator();
    let needle = state.filter.trim().to_lowercase();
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
    let visible: Vec<usize> = if needle.is_empty() {
        (0..rig.len()).filter(|&i| !hidden[i]).collect()
    } else {
        (0..rig.len())
            .filter(|&i| rig.joint(i).name.to_lowercase().contains(&needle))
            .collect()
    };
    let row_height = ui.spacing().interact_size.y.max(18.0);
    let deepest = depth.iter().copied().max().unwrap_or(0).max(1);
    let rows = Rows {
        doc,
        depth: &depth,
        step: (MAX_INDENT / deepest as f32).clamp(3.0, 12.0),
        row_height,
        goal_on: &goal_on,
    };
    // Only the rows on screen are laid out (rigs can have a thousand joints); deep chains
    // stop indenting after a while, with the depth shown instead.
    egui::ScrollArea::both()
        .auto_shrink([false, false])
        .show_rows(ui, row_height, visible.len(), |ui, shown| {
            for &i in &visible[shown] {
                rows.row(ui, i, state, out);
            }
        });
}

/// What every row of the tree needs.
struct Rows<'a> {
    doc: &'a Document,
    /// Depth of each joint.
    depth: &'a [usize],
    /// Indentation per level (points).
    step: f32,
    row_height: f32,
    /// The effectors with a goal.
    goal_on: &'a HashSet<usize>,
}

impl Rows<'_> {
    /// Draws joint `i`'s row: indentation (or its depth), fold arrow, kind dot, its name (select;
    /// hover: kind and path; right-click: effector, lock), and its goal and lock marks.
    fn row(&self, ui: &mut egui::Ui, i: usize, state: &mut OutlinerState, out: &mut Vec<Command>) {
        let doc = self.doc;
        let rig = doc.rig();
        let joint = rig.joint(i);
        ui.horizontal(|ui| {
            ui.set_height(self.row_height);
            let indent = self.depth[i] as f32 * self.step;
            ui.add_space(indent.min(MAX_INDENT));
            if indent > MAX_INDENT {
                ui.weak(format!("{}", self.depth[i]));
            }
            if rig.children(i).is_empty() {
                ui.add_space(18.0);
            } else {
                fold_button(ui, state, i);
            }
            let (dot, _) = ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
            ui.painter()
                .circle_filled(dot.center(), 4.0, super::kind_color(&joint.kind));
            let mut text = egui::RichText::new(&joint.name);
            if doc.locked[i] {
                text = text.italics().weak();
            }
            let selected = doc.selection == Selection::Joint(i);
            // the hover text is built only while hovered (every visible row, every frame)
            let r = ui
                .add(egui::Button::selectable(selected, text).truncate())
                .on_hover_ui(|ui| {
                    ui.label(self.hover_text(i));
                });
            if r.clicked() {
                out.push(Command::Select(Selection::Joint(i)));
            }
            if self.goal_on.contains(&i) {
                ui.weak("goal").on_hover_text("effector with a goal");
            }
            if doc.locked[i] {
                ui.weak("locked").on_hover_text("locked: excluded from IK");
            }
            r.context_menu(|ui| joint_menu(ui, doc, i, out));
        });
    }

    /// Joint `i`'s hover text: its name, kind, mimic leader and depth, then its path to the root.
    fn hover_text(&self, i: usize) -> String {
        let rig = self.doc.rig();
        let joint = rig.joint(i);
        let path: Vec<&str> = rig
            .path_to_root(i)
            .iter()
            .map(|&j| rig.joint(j).name.as_str())
            .collect();
        let mimics = joint.kind.mimic().map_or(String::new(), |m| {
            format!(", mimics {}", rig.joint(m.leader).name)
        });
        format!(
            "{} ({}{mimics}, depth {})\n{}",
            joint.name,
            joint.kind.name(),
            self.depth[i],
            path.join(" / ")
        )
    }
}

/// The arrow that folds or unfolds joint `i`'s subtree.
fn fold_button(ui: &mut egui::Ui, state: &mut OutlinerState, i: usize) {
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

/// A row's right-click menu: make joint `i` an effector, lock or unlock it.
fn joint_menu(ui: &mut egui::Ui, doc: &Document, i: usize, out: &mut Vec<Command>) {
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
}
