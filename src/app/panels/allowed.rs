//! File → Allowed folders: the folders that a rig file's buffers and images may come from
//! besides the file's own (the window's `--allow-dir`). None by default.

use std::path::{Path, PathBuf};

use crate::app::Command;

/// The window's own state: whether it is open, and the folder being typed.
#[derive(Debug, Default)]
pub struct AllowedWindow {
    pub open: bool,
    typed: String,
}

/// Draws the window (when open): the allowed folders, each with *Remove*, and a field to add one.
pub fn show(
    ctx: &egui::Context,
    state: &mut AllowedWindow,
    allowed: &[PathBuf],
    out: &mut Vec<Command>,
) {
    let mut open = state.open;
    egui::Window::new("Allowed folders")
        .open(&mut open)
        .default_width(420.0)
        .show(ctx, |ui| {
            ui.label(
                "A rig file's buffers and images are read from its own folder only. Folders \
                 listed here may be reached too (by '..' or absolute paths in the file).",
            );
            ui.separator();
            if allowed.is_empty() {
                ui.weak("(none)");
            }
            for (k, dir) in allowed.iter().enumerate() {
                ui.horizontal(|ui| {
                    if ui.small_button("Remove").clicked() {
                        out.push(Command::DisallowDir(k));
                    }
                    ui.label(dir.display().to_string());
                });
            }
            ui.separator();
            ui.horizontal(|ui| {
                let field = ui.add(
                    egui::TextEdit::singleline(&mut state.typed)
                        .hint_text("/path/to/folder")
                        .desired_width(300.0),
                );
                let enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                if (ui.button("Allow").clicked() || enter) && !state.typed.trim().is_empty() {
                    out.push(Command::AllowDir(
                        Path::new(state.typed.trim()).to_path_buf(),
                    ));
                    state.typed.clear();
                }
            });
        });
    state.open = open;
}
