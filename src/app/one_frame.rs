//! One frame of the window, in order: input (shortcuts, dropped files, menus, panels, windows)
//! → commands → [`PlaygroundApp::apply`] → the viewport's input → apply → the chase step (IK)
//! → FK → the scene → draw. The lab's windows are built with the other windows, before the
//! frame's commands are applied and the scene painted.

use std::path::PathBuf;
use std::time::Instant;

use super::command::Command;
use super::dump::DumpView;
use super::lab::LabView;
use super::{lab, menus, panels, PlaygroundApp, Selection};

impl PlaygroundApp {
    /// The whole frame (see the module docs).
    pub(super) fn frame(&mut self, ui: &mut egui::Ui) {
        let t0 = Instant::now();
        self.telemetry.begin(t0, &mut self.stats);
        self.poll_loading();
        if self.files.loading.is_some() {
            // poll for the file being loaded, and keep its progress moving
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(100));
        }
        let mut out = Vec::new();
        self.shortcuts(ui.ctx(), &mut out);
        self.confirm_overwrite(ui.ctx(), &mut out);
        egui::Panel::top("menu").show(ui, |ui| {
            menus::menu_bar(self, ui, &mut out);
            self.message_bar(ui, &mut out);
        });
        egui::Panel::bottom("status").show(ui, |ui| panels::status::show(ui, &self.stats));
        self.side_panels(ui, &mut out);
        self.windows(ui.ctx(), &mut out);
        let tl = Instant::now();
        if self.lab_windows(ui.ctx(), &mut out) {
            ui.ctx().request_repaint();
        }
        let mut lab_ms = tl.elapsed().as_secs_f64() * 1e3;
        for cmd in out.drain(..) {
            self.apply(cmd);
        }
        egui::CentralPanel::no_frame().show(ui, |ui| lab_ms += self.viewport_frame(ui));
        self.stats.lab_ms = lab_ms;
        self.stats.playing = self.settings.playing;
        self.stats.snap = self.viewport.snapping.then_some(self.edit.snap_step);
        // our own per-frame work ends here; the state dump is test instrumentation
        self.stats.frame_cpu_ms = t0.elapsed().as_secs_f64() * 1e3;
        let td = Instant::now();
        let failed = self.dump.write(
            ui.ctx(),
            &DumpView {
                doc: &self.doc,
                viewport: &self.viewport,
                chase: &self.chase,
                converged: self.stats.converged,
                loading: self.files.loading.as_ref(),
            },
        );
        if let Some(e) = failed {
            self.messages.error.get_or_insert(e);
        }
        self.stats.dump_ms = td.elapsed().as_secs_f64() * 1e3;
        self.telemetry.end(&self.stats);
    }

    /// Dropped files, undo / redo, save, help (not while a text field has the keyboard).
    fn shortcuts(&self, ctx: &egui::Context, out: &mut Vec<Command>) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        out.extend(dropped.into_iter().map(Command::Open));
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let shortcut = |m: Modifiers, k: Key| {
            ctx.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(m, k)))
        };
        let redo = shortcut(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z)
            || shortcut(Modifiers::COMMAND, Key::Y);
        let undo = shortcut(Modifiers::COMMAND, Key::Z);
        if redo {
            out.push(Command::Redo);
        } else if undo {
            out.push(Command::Undo);
        }
        if shortcut(Modifiers::COMMAND, Key::S) {
            out.push(Command::Save);
        }
        // P: a pole for the selected goal's limb (as the Goals panel's "pole" button)
        if shortcut(Modifiers::NONE, Key::P) {
            if let Selection::Goal(goal) = self.doc.selection {
                if self.doc.goals.get(goal).is_some_and(|g| !g.pole) {
                    out.push(Command::AddPole { goal });
                }
            }
        }
        let help = ctx.input(|i| {
            i.key_pressed(Key::F1)
                || i.events
                    .iter()
                    .any(|e| matches!(e, egui::Event::Text(t) if t == "?"))
        });
        if help {
            out.push(Command::SetHelpOpen(!self.panels.help_open));
        }
    }

    /// "Overwrite the source file?", while it is being asked.
    fn confirm_overwrite(&self, ctx: &egui::Context, out: &mut Vec<Command>) {
        if self.files.confirm_overwrite.is_none() {
            return;
        }
        let name = &self.doc.name;
        let before = out.len();
        let modal = egui::Modal::new(egui::Id::unique("confirm overwrite")).show(ctx, |ui| {
            ui.heading("Overwrite the source file?");
            ui.label(format!(
                "{name} will be replaced by the rig in its current pose, with its joint \
                 settings (the rest pose is kept in extras.ik.rest). This cannot be undone."
            ));
            ui.horizontal(|ui| {
                if ui.button("Overwrite").clicked() {
                    out.push(Command::SaveOverSource);
                }
                if ui.button("Save As… instead").clicked() {
                    out.push(Command::CancelSave);
                    out.push(Command::SaveAsDialog);
                }
                if ui.button("Cancel").clicked() {
                    out.push(Command::CancelSave);
                }
            });
        });
        if modal.should_close() && out.len() == before {
            out.push(Command::CancelSave);
        }
    }

    /// The message bar under the menu (an error, else a warning, else a notice) and the load
    /// in progress.
    fn message_bar(&self, ui: &mut egui::Ui, out: &mut Vec<Command>) {
        let m = &self.messages;
        let shown = match (&m.error, &m.warning, &m.notice) {
            (Some(e), _, _) => Some((egui::Color32::from_rgb(230, 90, 80), format!("Error: {e}"))),
            (None, Some(w), _) => Some((egui::Color32::from_rgb(230, 180, 60), w.clone())),
            (None, None, Some(n)) => Some((egui::Color32::from_rgb(120, 200, 120), n.clone())),
            _ => None,
        };
        if let Some((colour, text)) = shown {
            ui.horizontal(|ui| {
                ui.colored_label(colour, text);
                if ui.button("Dismiss").clicked() {
                    out.push(Command::DismissError);
                }
            });
        }
        if let Some(l) = &self.files.loading {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(l.status());
                if ui
                    .button("Cancel")
                    .on_hover_text("stop waiting for this file; the current rig stays")
                    .clicked()
                {
                    out.push(Command::CancelLoad);
                }
            });
        }
    }

    /// The outliner (left) and the inspector, goals, animation and solver panels (right).
    fn side_panels(&mut self, ui: &mut egui::Ui, out: &mut Vec<Command>) {
        egui::Panel::left("outliner")
            .resizable(true)
            .default_size(220.0)
            .size_range(140.0..=520.0)
            .show(ui, |ui| {
                panels::outliner::show(ui, &self.doc, &mut self.panels.outliner, out);
            });
        let mut slider_joint = None;
        egui::Panel::right("inspector")
            .resizable(true)
            .default_size(320.0)
            .size_range(260.0..=560.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    panels::inspector::show(ui, &self.doc, out, &mut slider_joint);
                    ui.separator();
                    panels::goals::show(ui, &self.doc, &self.chase, &self.edit, out);
                    ui.separator();
                    if !self.doc.clips.is_empty() {
                        let pick = &mut self.panels.anim_pick;
                        panels::animation::show(ui, &self.doc, pick, out);
                        ui.separator();
                    }
                    panels::solver::show(ui, &self.settings, &self.doc, out);
                });
            });
        self.panels.slider_joint = slider_joint;
    }

    /// The floating windows: allowed folders, the help overlay, the in-window file browser
    /// (where the desktop has no dialog service).
    fn windows(&mut self, ctx: &egui::Context, out: &mut Vec<Command>) {
        let files = &mut self.files;
        panels::allowed::show(ctx, &mut files.allowed_window, &files.allowed_dirs, out);
        let mut help = self.panels.help_open;
        panels::help::show(ctx, &mut help);
        if help != self.panels.help_open {
            out.push(Command::SetHelpOpen(help));
        }
        out.extend(files.dialogs.show(ctx));
    }

    /// The 3-D view: its input (goal drags, picking) applied, the chase step, the lab's
    /// analyses, then the scene painted. Returns the lab's share of the time (ms).
    fn viewport_frame(&mut self, ui: &mut egui::Ui) -> f64 {
        self.viewport.mark_unreachable(self.chase.marks());
        let mut input = self.viewport.input(ui, &self.doc, &self.edit);
        for cmd in std::mem::take(&mut input.commands) {
            self.apply(cmd);
        }
        if self.settings.playing && (self.chase.is_active() || input.dragging) {
            self.chase_step();
        }
        let tl = Instant::now();
        self.lab.update(&self.doc, &mut self.viewport.lab);
        let lab_ms = tl.elapsed().as_secs_f64() * 1e3;
        let tp = Instant::now();
        self.viewport.mark_unreachable(self.chase.marks());
        self.viewport.paint(ui, &self.doc, &input);
        self.stats.paint_ms = tp.elapsed().as_secs_f64() * 1e3;
        if self.chase.is_active() || input.animating {
            ui.ctx().request_repaint();
        }
        lab_ms
    }

    /// One frame of the chase; its report goes to the status bar. A refusal (goals the method
    /// cannot take) pauses the chase and says why.
    pub(super) fn chase_step(&mut self) {
        let visible = 0.5 * self.viewport.world_per_pixel();
        let targets = self.doc.chase_targets();
        let history = &mut self.lab.history;
        let mut plot = |r: &crate::ik::Residual| history.push(r.position * 1e3);
        let report = self.chase.step(
            &mut self.doc.chase_subject(&targets),
            &self.settings.chase(),
            self.panels.slider_joint,
            visible,
            Some(&mut plot),
        );
        match report {
            Ok(r) => {
                self.stats.ik_us = r.ik_us;
                self.stats.iterations = r.iterations;
                self.stats.residual_mm = r.residual * 1e3;
                self.stats.converged = r.converged;
                self.stats.stalled = r.settled;
            }
            Err(e) => {
                self.messages.error = Some(format!("IK refused the goals: {e}"));
                self.settings.playing = false;
                self.chase.sleep();
            }
        }
    }

    /// The solver lab's windows; returns whether their view state changed (the 3-D view then
    /// needs another frame). Closing one is a command.
    fn lab_windows(&mut self, ctx: &egui::Context, out: &mut Vec<Command>) -> bool {
        let before = self.lab.view_state();
        // Where they first open: inside the 3D view (never over the panels) and beside the
        // rig as the view shows it — the Jacobian and below it the residual plot to the left,
        // the race to the right — else in the view's corners (each can be moved).
        let screen = self.viewport.rect();
        let ready =
            self.viewport.has_settled() && screen.width() > 100.0 && screen.height() > 100.0;
        if !ready {
            // the 3D view is laid out after these windows, and takes a few frames to settle to
            // its size when the window opens: until then there is no view to place them in, so
            // they wait
            if self.lab.windows.residual || self.lab.windows.race || self.lab.windows.jacobian {
                ctx.request_repaint();
            }
            return false;
        }
        // the rig's place on screen, only while a window may need it
        let windows = &self.lab.windows;
        let content = if windows.residual || windows.race || windows.jacobian {
            self.rig_on_screen()
        } else {
            None
        };
        let place = |width: f32, height: f32, right: bool, bottom: bool| {
            beside(screen, content, egui::vec2(width, height), right, bottom)
        };
        let mut open = self.lab.windows.residual;
        let history = &self.lab.history;
        let tolerance_mm = self.settings.tolerance_mm;
        let (at, width) = place(440.0, 350.0, false, true);
        egui::Window::new("Residual")
            .open(&mut open)
            .default_pos(at)
            .default_size([width, 230.0])
            .show(ctx, |ui| {
                panels::residual_plot::show(ui, history, tolerance_mm);
            });
        if open != self.lab.windows.residual {
            out.push(Command::SetLab {
                view: LabView::Residual,
                on: open,
            });
        }

        let mut open = self.lab.windows.race;
        let mut run = false;
        let goals = self.doc.goals.iter().filter(|g| g.enabled).count();
        let race = &mut self.lab.race;
        let (at, width) = place(520.0, 240.0, true, false);
        egui::Window::new("Race")
            .open(&mut open)
            .default_pos(at)
            .default_width(width)
            .show(ctx, |ui| {
                run = panels::race::show(ui, race, goals);
            });
        if open != self.lab.windows.race {
            out.push(Command::SetLab {
                view: LabView::Race,
                on: open,
            });
        }
        if run {
            let setup =
                lab::RaceSetup::from_document(&self.doc, &self.settings, self.lab.race.iterations);
            self.lab.race.start(setup);
        }

        let mut open = self.lab.windows.jacobian;
        let (jacobian, doc) = (&mut self.lab.jacobian, &self.doc);
        let (at, width) = place(
            560.0_f32.min(screen.width() - 16.0).max(200.0),
            300.0,
            false,
            false,
        );
        egui::Window::new("Jacobian")
            .open(&mut open)
            .default_pos(at)
            .default_width(width)
            .show(ctx, |ui| {
                panels::jacobian_view::show(ui, jacobian, doc);
            });
        if open != self.lab.windows.jacobian {
            out.push(Command::SetLab {
                view: LabView::Jacobian,
                on: open,
            });
        }
        if self.lab.race.poll() {
            ctx.request_repaint_after(std::time::Duration::from_millis(30));
        }
        self.lab.view_state() != before
    }

    /// The rig as the 3D view shows it: the screen box (points) of its joints, its goals and
    /// the points they grab, grown by the handles drawn around them; `None` when none is in
    /// front of the camera.
    fn rig_on_screen(&self) -> Option<egui::Rect> {
        let world = self.doc.world();
        let points = world
            .iter()
            .map(|w| w.translation)
            .chain(self.doc.goals.iter().flat_map(|g| {
                let grabbed = world.get(g.effector).map(|w| w.transform_point3(g.point));
                [Some(g.position), grabbed].into_iter().flatten()
            }));
        let mut out: Option<egui::Rect> = None;
        for p in points {
            if let Some([x, y]) = self.viewport.screen_position(p) {
                let r = egui::Rect::from_min_max(egui::pos2(x, y), egui::pos2(x, y));
                out = Some(out.map_or(r, |o| o.union(r)));
            }
        }
        out.map(|r| r.expand(24.0))
    }
}

/// The narrowest a lab window is made to fit beside the rig.
const BESIDE_MIN_WIDTH: f32 = 250.0;

/// Where a window of `size` first opens inside `view`, and how wide: in the strip beside
/// `content` (the rig on screen) on the preferred side (`right`, else left), as wide as the
/// strip allows (never narrower than [`BESIDE_MIN_WIDTH`] nor wider than asked), else in the
/// other side's strip, else at its full width in the view's corner on the preferred side; at
/// the top or (`bottom`) the bottom; 8 points from the view's edges.
fn beside(
    view: egui::Rect,
    content: Option<egui::Rect>,
    size: egui::Vec2,
    right: bool,
    bottom: bool,
) -> (egui::Pos2, f32) {
    const EDGE: f32 = 8.0;
    let y = if bottom {
        (view.bottom() - size.y - EDGE).max(view.top() + EDGE)
    } else {
        view.top() + EDGE
    };
    let x_at = |right: bool, width: f32| {
        if right {
            (view.right() - width - EDGE).max(view.left() + EDGE)
        } else {
            view.left() + EDGE
        }
    };
    let corner = (egui::pos2(x_at(right, size.x), y), size.x);
    let Some(c) = content else {
        return corner;
    };
    let strip = |right: bool| {
        if right {
            view.right() - c.right() - 2.0 * EDGE
        } else {
            c.left() - view.left() - 2.0 * EDGE
        }
    };
    [right, !right]
        .into_iter()
        .find(|&side| strip(side) >= size.x.min(BESIDE_MIN_WIDTH))
        .map_or(corner, |side| {
            let width = size.x.min(strip(side));
            (egui::pos2(x_at(side, width), y), width)
        })
}
