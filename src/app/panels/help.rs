//! The help overlay (F1 or `?`): every control of the window in one table.

/// Every control: what to do, and what it does.
pub const CONTROLS: &[(&str, &str)] = &[
    ("left-drag on empty space", "orbit the view"),
    ("middle-drag, or Shift + left-drag", "pan"),
    ("wheel", "zoom"),
    (
        "left-drag a goal sphere",
        "move the goal in the view plane, or the plane the Goals panel's drag in picks (a planar chain's plane with plane lock)",
    ),
    (
        "left-drag a goal arrow, or hold X / Y / Z while dragging",
        "move the goal along that world axis",
    ),
    ("wheel while dragging a goal", "move it in depth"),
    (
        "Ctrl while dragging a goal",
        "snap it to the grid (the status bar shows the step)",
    ),
    (
        "left-drag a ring of a pose goal",
        "turn the goal about that axis (the outer ring: about the view)",
    ),
    ("Shift while turning a goal", "turn in 15° steps"),
    (
        "click a goal, joint or bone",
        "select it (empty space clears the selection)",
    ),
    (
        "right-click a joint in the outliner",
        "make it an effector, or lock it",
    ),
    (
        "drag a joint slider",
        "1° per pixel; Shift: 0.1°; type a value in the box beside it",
    ),
    ("F", "frame the rig"),
    ("F1 or ?", "this help"),
    (
        "P",
        "a pole for the selected goal's limb (drag it to swing the elbow or knee)",
    ),
    ("Ctrl+Z / Ctrl+Shift+Z (Ctrl+Y)", "undo / redo"),
    ("Ctrl+S", "save over the source file (asks first)"),
    (
        "Goals panel: chain, whole body",
        "how many joints a goal moves, from its effector up",
    ),
    (
        "Goals panel: drag in",
        "the plane a goal sphere moves in: the view plane, the ground plane or the bone's axes",
    ),
    (
        "Goals panel: mirror, mirror drag",
        "copy a limb's pose to the other side; drag both hands at once",
    ),
    ("drop a file on the window", "open it"),
];

/// Draws the help window while `open`.
pub fn show(ctx: &egui::Context, open: &mut bool) {
    egui::Window::new("Controls")
        .open(open)
        .collapsible(false)
        .default_width(560.0)
        .anchor(egui::Align2::CENTER_CENTER, egui::vec2(0.0, 0.0))
        .show(ctx, |ui| {
            egui::Grid::new("controls")
                .num_columns(2)
                .striped(true)
                .spacing([16.0, 4.0])
                .show(ui, |ui| {
                    for (input, action) in CONTROLS {
                        ui.strong(*input);
                        ui.label(*action);
                        ui.end_row();
                    }
                });
            ui.weak("F1 or ? again (or the × above) closes this.");
        });
}

#[cfg(test)]
mod tests {
    use super::CONTROLS;

    /// The README's controls table lists every control of the overlay, in its order.
    #[test]
    fn the_readme_lists_every_control() {
        let readme = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"));
        let rows: Vec<&str> = readme
            .lines()
            .filter_map(|l| l.strip_prefix("| "))
            .filter_map(|l| l.split(" | ").next())
            .collect();
        let mut at = 0;
        for (input, _) in CONTROLS {
            let found = rows[at..].iter().position(|r| r == input);
            assert!(
                found.is_some(),
                "README.md's controls table lacks (or misorders) {input:?}"
            );
            at += found.unwrap_or(0) + 1;
        }
    }
}
