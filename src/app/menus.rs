//! The menu bar: File, Rigs, Edit, View, Lab, Help. Menus only read the app's state and return
//! [`Command`]s.

use super::command::Command;
use super::document::Source;
use super::lab::LabView;
use super::PlaygroundApp;
use crate::io::builtin::BUILTINS;
use crate::render::ViewMode;

/// Draws the menu bar, pushing what the user picks onto `out`.
pub fn menu_bar(app: &PlaygroundApp, ui: &mut egui::Ui, out: &mut Vec<Command>) {
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| file_menu(app, ui, out));
        ui.menu_button("Rigs", |ui| {
            for b in BUILTINS {
                if ui.button(b.name).on_hover_text(b.description).clicked() {
                    out.push(Command::OpenBuiltin(b.name.to_string()));
                    ui.close();
                }
            }
        });
        ui.menu_button("Edit", |ui| {
            let undo = egui::Button::new("Undo (Ctrl+Z)");
            if ui.add_enabled(app.history.can_undo(), undo).clicked() {
                out.push(Command::Undo);
                ui.close();
            }
            let redo = egui::Button::new("Redo (Ctrl+Shift+Z)");
            if ui.add_enabled(app.history.can_redo(), redo).clicked() {
                out.push(Command::Redo);
                ui.close();
            }
        });
        ui.menu_button("View", |ui| view_menu(app, ui, out));
        ui.menu_button("Lab", |ui| lab_menu(app, ui, out));
        if ui
            .button("Help")
            .on_hover_text("every control (F1)")
            .clicked()
        {
            out.push(Command::SetHelpOpen(true));
        }
        ui.separator();
        ui.label(egui::RichText::new(&app.doc.name).strong());
        if let Source::File(p) = &app.doc.source {
            ui.weak(p.display().to_string());
        }
    });
}

fn file_menu(app: &PlaygroundApp, ui: &mut egui::Ui, out: &mut Vec<Command>) {
    let mut item = |ui: &mut egui::Ui, response: egui::Response, cmd: Command| {
        if response.clicked() {
            out.push(cmd);
            ui.close();
        }
    };
    let r = ui.button("Open…");
    item(ui, r, Command::OpenDialog);
    let is_file = matches!(app.doc.source, Source::File(_)) && app.doc.urdf.is_none();
    let disabled_why = if app.doc.urdf.is_some() {
        "a URDF is never written over: Save As writes the robot as glTF"
    } else {
        "a built-in rig has no file: use Save As"
    };
    let r = ui
        .add_enabled(is_file, egui::Button::new("Save (Ctrl+S)…"))
        .on_hover_text(
            "write the posed rig over the file it came from — after asking; the write is \
             atomic, so a crash leaves the old file",
        )
        .on_disabled_hover_text(disabled_why);
    item(ui, r, Command::Save);
    let r = ui.button("Save As…").on_hover_text(
        "write the rig in its current pose, with its joint settings, as .glb, .vrm or .gltf \
         (never over the file it came from)",
    );
    item(ui, r, Command::SaveAsDialog);
    let r = ui
        .button("Export pose (JSON)…")
        .on_hover_text("the joint values, named, as ik-playground-pose/1 JSON");
    item(ui, r, Command::ExportPoseDialog);
    let r = ui.button("Allowed folders…").on_hover_text(
        "folders that a rig file's buffers and images may come from besides its own (as \
         --allow-dir); none by default",
    );
    item(ui, r, Command::ShowAllowedFolders);
    ui.menu_button("Open recent", |ui| {
        if app.files.recent.is_empty() {
            ui.label("(none yet)");
        }
        for p in &app.files.recent {
            let r = ui.button(p.display().to_string());
            item(ui, r, Command::Open(p.clone()));
        }
    });
}

fn view_menu(app: &PlaygroundApp, ui: &mut egui::Ui, out: &mut Vec<Command>) {
    if ui.button("Frame rig (F)").clicked() {
        out.push(Command::FrameCamera);
        ui.close();
    }
    ui.separator();
    let has_mesh = app.doc.model.is_some();
    ui.add_enabled_ui(has_mesh, |ui| {
        for mode in ViewMode::ALL {
            let tip = match mode {
                ViewMode::XRay => "the mesh, the skeleton drawn through it",
                ViewMode::Both => "mesh and skeleton, depth-tested together",
                ViewMode::Mesh => "the skinned mesh alone",
                ViewMode::Skeleton => "bones and joints alone",
            };
            let shown = app.viewport.view == mode;
            if ui
                .radio(shown, format!("Show: {}", mode.name()))
                .on_hover_text(tip)
                .clicked()
                && !shown
            {
                out.push(Command::SetViewMode(mode));
            }
        }
    })
    .response
    .on_disabled_hover_text("this rig has no mesh");
    let has_collision = app.doc.model.as_ref().is_some_and(|m| m.has_collision());
    let mut collision = app.viewport.show_collision;
    if ui
        .add_enabled(
            has_collision,
            egui::Checkbox::new(&mut collision, "Collision geometry"),
        )
        .on_hover_text("a robot's collision shapes, translucent over its visual meshes")
        .on_disabled_hover_text("this rig has no collision geometry (a URDF's <collision>)")
        .changed()
    {
        out.push(Command::SetShowCollision(collision));
    }
    if let Some(note) = &app.doc.model_note {
        ui.weak(note);
    }
    if let Some(e) = &app.viewport.mesh_error {
        ui.weak(e);
    }
    if has_mesh && app.viewport.gpu_skinning() == Some(false) {
        ui.weak(
            "this GPU has no storage buffers in vertex shaders: the mesh is skinned on the CPU",
        );
    }
}

/// The solver lab's windows and 3-D views (view state, not document changes).
fn lab_menu(app: &PlaygroundApp, ui: &mut egui::Ui, out: &mut Vec<Command>) {
    let mut switch = |ui: &mut egui::Ui, view: LabView, text: &str, tip: &str| {
        let mut on = app.lab.shows(view);
        if ui.checkbox(&mut on, text).on_hover_text(tip).changed() {
            out.push(Command::SetLab { view, on });
        }
    };
    switch(
        ui,
        LabView::Residual,
        "Residual plot",
        "the chase's error per iteration, live",
    );
    switch(
        ui,
        LabView::Race,
        "Race",
        "every method from the current pose to the current goals",
    );
    switch(
        ui,
        LabView::Jacobian,
        "Jacobian",
        "J as a heat map, its singular values and condition number",
    );
    ui.separator();
    switch(
        ui,
        LabView::Ellipsoid,
        "Manipulability ellipsoid",
        "at the selected (or first) goal's effector",
    );
    switch(
        ui,
        LabView::Arrows,
        "Jacobian columns as arrows",
        "how each DOF moves the selected (or first) goal's effector",
    );
    switch(
        ui,
        LabView::Ghosts,
        "Two-bone ghosts",
        "both analytic elbow solutions, for a single position goal",
    );
    switch(
        ui,
        LabView::Workspace,
        "Reachable workspace",
        "where the selected (or first) goal's effector can be: random poses inside the limits",
    );
}
