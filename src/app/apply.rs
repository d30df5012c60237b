//! [`PlaygroundApp::apply`]: the one place that changes the document, the settings and the
//! window's state. A flat dispatch — each command to one small method — grouped by family: the
//! pose and joints, the goals, dragging options, the solver, files, history and the view.

use std::path::Path;

use glam::{DQuat, DVec3};

use super::command::Command;
use super::document::{GoalEntry, GoalMode, Selection, Source};
use super::{dialogs, Document, PlaygroundApp, SolverSettings};
use crate::ik::{self, limits};
use crate::kinematics::JointKind;

impl PlaygroundApp {
    /// Applies one command (recording it for undo first, where it is undoable).
    pub fn apply(&mut self, cmd: Command) {
        self.history.before(&self.doc, &cmd);
        match cmd {
            Command::Select(s) => self.doc.selection = s,
            // the pose and the joints
            Command::SetDof { dof, value } => self.set_dof(dof, value),
            Command::ResetPose => self.reset_pose(),
            Command::SetJointKind { joint, kind } => self.set_joint_kind(joint, kind),
            Command::SetLocked { joint, locked } => self.set_locked(joint, locked),
            Command::MirrorPose { joint } => self.mirror_pose(joint),
            Command::PoseFromAnimation { clip, time } => self.pose_from_animation(clip, time),
            // the goals
            Command::AddGoal { effector } => self.add_goal(effector),
            Command::RemoveGoal(k) => self.remove_goal(k),
            Command::MoveGoal { goal, position } => self.move_goal(goal, position),
            Command::SetGoalMode { goal, mode } => self.edit_goal(goal, true, |g| g.mode = mode),
            Command::SetGoalWeight { goal, weight } => self.set_goal_weight(goal, weight),
            Command::SetGoalEnabled { goal, enabled } => self.set_goal_enabled(goal, enabled),
            Command::SetGoalPriority { goal, priority } => {
                self.edit_goal(goal, true, |g| g.priority = priority.min(ik::MAX_PRIORITY));
            }
            Command::SnapGoal(k) => {
                self.doc.snap_goal(k);
                self.chase.wake();
            }
            Command::SetGoalPinned { goal, pinned } => self.set_goal_pinned(goal, pinned),
            Command::SetGoalChain { goal, root } => self.set_goal_chain(goal, root),
            Command::SetGoalOrientation { goal, orientation } => {
                self.set_goal_orientation(goal, orientation);
            }
            Command::AddPole { goal } => self.add_pole(goal),
            Command::AddPoleOn { joint, position } => {
                if self.doc.add_pole(joint, position) {
                    self.chase.restart();
                }
            }
            // how goals are dragged
            Command::SetMirrorDrag(on) => self.edit.mirror_drag = on,
            Command::SetSnapStep(step) => {
                if step.is_finite() && step > 0.0 {
                    self.edit.snap_step = step;
                }
            }
            Command::SetPlaneLock(on) => self.edit.plane_lock = on,
            Command::SetDragPlane(plane) => self.edit.drag_plane = plane,
            // the solver
            Command::SetSolverSettings(s) => self.set_solver_settings(s),
            Command::SetPlaying(p) => self.set_playing(p),
            Command::StepOnce => self.chase_step(),
            // files
            Command::Open(path) => self.open(&path),
            Command::OpenBuiltin(name) => self.open_builtin(&name),
            Command::CancelLoad => self.files.loading = None,
            Command::AllowDir(dir) => self.allow_dir(&dir),
            Command::DisallowDir(k) => {
                if k < self.files.allowed_dirs.len() {
                    self.files.allowed_dirs.remove(k);
                }
            }
            Command::OpenDialog => self.open_dialog(),
            Command::SaveAs(path) => self.save_as(&path),
            Command::Save => self.save(),
            Command::CancelSave => self.files.confirm_overwrite = None,
            Command::SaveOverSource => self.save_over_source(),
            Command::SaveAsDialog => self.save_as_dialog(),
            Command::ExportPose(path) => self.export_pose(&path),
            Command::ExportPoseDialog => {
                self.request_dialog(dialogs::Purpose::ExportPose, None, Some("pose.json".into()))
            }
            Command::DismissError => self.messages = super::Messages::default(),
            // history
            Command::Undo => self.undo(false),
            Command::Redo => self.undo(true),
            // the view
            Command::FrameCamera => self.viewport.frame_rig(&self.doc),
            Command::SetViewMode(mode) => self.viewport.view = mode,
            Command::SetShowCollision(on) => self.viewport.show_collision = on,
            Command::SetHelpOpen(open) => self.panels.help_open = open,
            Command::ShowAllowedFolders => self.files.allowed_window.open = true,
            Command::SetLab { view, on } => self.lab.set_shown(view, on),
        }
    }

    // ---- small commands kept out of the dispatch

    fn set_goal_weight(&mut self, goal: usize, weight: f64) {
        if weight.is_finite() && weight > 0.0 {
            self.edit_goal(goal, false, |g| g.weight = weight);
        }
    }

    /// Switched on, a goal holds its effector where it is now (never a jump back to a target
    /// set while it was off); a pole keeps its hint point.
    fn set_goal_enabled(&mut self, goal: usize, enabled: bool) {
        let off = self
            .doc
            .goals
            .get(goal)
            .is_some_and(|g| !g.enabled && !g.pole);
        if enabled && off {
            self.doc.snap_goal(goal);
        }
        self.edit_goal(goal, true, |g| g.enabled = enabled);
    }

    /// Save: over the source file after asking; a URDF (never written over) or a built-in rig
    /// goes to Save As.
    fn save(&mut self) {
        match &self.doc.source {
            Source::File(_) if self.doc.urdf.is_some() => {
                self.messages.notice = Some(format!(
                    "{} is a URDF, which is never written over: Save As writes the robot as glTF",
                    self.doc.name
                ));
                self.apply(Command::SaveAsDialog);
            }
            Source::File(p) => self.files.confirm_overwrite = Some(p.clone()),
            Source::Builtin(_) => self.apply(Command::SaveAsDialog),
        }
    }

    /// Undo (or `redo`) one step; the chase starts over when anything changed.
    fn undo(&mut self, redo: bool) {
        let changed = if redo {
            self.history.redo(&mut self.doc)
        } else {
            self.history.undo(&mut self.doc)
        };
        if changed {
            self.chase.restart();
        }
    }

    // ---- the pose and the joints

    fn set_dof(&mut self, dof: usize, value: f64) {
        let doc = &mut self.doc;
        if dof < doc.q.len() && value.is_finite() {
            doc.q[dof] = value;
            limits::project(&doc.file.rig, &mut doc.q);
            doc.update_fk();
            // forward kinematics by hand: the goals of the effectors this joint moves follow
            // them, so IK does not pull the rig back
            if let Some(joint) = doc.file.rig.joint_of_dof(dof) {
                doc.snap_goals_moved_by(joint);
            }
            self.chase.wake();
        }
    }

    fn reset_pose(&mut self) {
        self.doc.q = self.doc.rig().rest_pose();
        self.doc.update_fk();
        self.chase.restart();
    }

    /// A joint's kind changes; every other joint keeps its values, and this joint its motion as
    /// closely as its new DOFs allow.
    fn set_joint_kind(&mut self, joint: usize, kind: JointKind) {
        let doc = &mut self.doc;
        let old = doc.rig().clone();
        if let Some(reason) = mimic_edit_refused(&old, joint, &kind) {
            self.messages.error = Some(format!("joint edit refused: {reason}"));
            return;
        }
        let mut rig = old.clone();
        if let Err(e) = rig.set_joint_kind(joint, kind) {
            self.messages.error = Some(format!("joint edit refused: {e}"));
            return;
        }
        let mut q = rig.rest_pose();
        for j in 0..rig.len() {
            let (a, b) = (old.dof_range(j), rig.dof_range(j));
            if j == joint {
                let motion = crate::kinematics::joint_motion(&old.joint(j).kind, &doc.q[a]);
                let values = crate::kinematics::joint_values(&rig.joint(j).kind, motion);
                q[b].copy_from_slice(&values);
            } else {
                q[b].copy_from_slice(&doc.q[a]);
            }
        }
        limits::project(&rig, &mut q);
        doc.file.rig = rig;
        doc.q = q;
        doc.reset_fk();
        self.chase.restart();
    }

    fn set_locked(&mut self, joint: usize, locked: bool) {
        if let Some(l) = self.doc.locked.get_mut(joint) {
            *l = locked;
            self.chase.restart();
        }
    }

    /// Copies the pose of `joint`'s limb onto the opposite limb, mirrored.
    fn mirror_pose(&mut self, joint: usize) {
        let doc = &mut self.doc;
        if joint >= doc.rig().len() {
            return;
        }
        let pairs = doc.mirror_pairs(joint);
        if pairs.is_empty() {
            self.messages.error = Some(format!(
                "nothing to mirror: '{}' has no counterpart on the other side (its name says no \
                 side and no hand's or foot's limb of the same shape pairs with it, or no joint \
                 has the mirrored name)",
                doc.rig().joint(joint).name
            ));
            return;
        }
        let mut q = doc.q.clone();
        ik::body::mirror_motions(&doc.file.rig, &mut q, &pairs);
        doc.q = q;
        doc.update_fk();
        for &(_, to) in &pairs {
            doc.snap_goals_moved_by(to);
        }
        self.chase.restart();
    }

    fn pose_from_animation(&mut self, clip: usize, time: f64) {
        if self.doc.pose_from_animation(clip, time) {
            self.chase.restart();
        } else {
            self.messages.error = Some(format!("animation {clip} cannot pose this rig"));
        }
    }

    // ---- the goals

    /// A goal on the joint's grabbed point (a childless bone's tip); a goal the user adds moves
    /// the whole body above it.
    fn add_goal(&mut self, effector: usize) {
        let doc = &mut self.doc;
        if effector < doc.rig().len() {
            let point = ik::body::grab_point(doc.rig(), &doc.file.hints, effector);
            let mut g = GoalEntry::at(effector, point, &doc.world()[effector]);
            g.role = ik::body::role_of(doc.rig(), effector);
            doc.goals.push(g);
            doc.selection = Selection::Goal(doc.goals.len() - 1);
            self.chase.restart();
        }
    }

    fn remove_goal(&mut self, k: usize) {
        let doc = &mut self.doc;
        if k < doc.goals.len() {
            doc.goals.remove(k);
            doc.selection = match doc.selection {
                Selection::Goal(s) if s == k => Selection::None,
                Selection::Goal(s) if s > k => Selection::Goal(s - 1),
                other => other,
            };
            self.chase.restart();
        }
    }

    fn move_goal(&mut self, goal: usize, position: DVec3) {
        let doc = &mut self.doc;
        if self.edit.mirror_drag {
            doc.move_mirror_goal(goal, position);
        }
        if let Some(g) = doc.goals.get_mut(goal) {
            if position.is_finite() && !g.pinned {
                g.position = position;
                self.chase.wake();
                log::info!(
                    "goal {goal} ({}) moved to ({:.4}, {:.4}, {:.4})",
                    doc.file.rig.joint(g.effector).name,
                    position.x,
                    position.y,
                    position.z
                );
            }
        }
    }

    /// Changes goal `goal` with `f`; `restart`: the change alters the problem (the chase starts
    /// afresh), else it only moves a target (the chase wakes).
    fn edit_goal(&mut self, goal: usize, restart: bool, f: impl FnOnce(&mut GoalEntry)) {
        if let Some(g) = self.doc.goals.get_mut(goal) {
            f(g);
            if restart {
                self.chase.restart();
            } else {
                self.chase.wake();
            }
        }
    }

    /// A pinned goal holds its effector where it is now: position and orientation, priority 0.
    fn set_goal_pinned(&mut self, goal: usize, pinned: bool) {
        if pinned {
            self.doc.snap_goal(goal);
        }
        self.edit_goal(goal, true, |g| {
            g.pinned = pinned;
            if pinned {
                g.mode = GoalMode::Pose;
                g.priority = 0;
            }
        });
    }

    fn set_goal_chain(&mut self, goal: usize, root: Option<usize>) {
        let rig = &self.doc.file.rig;
        if let Some(g) = self.doc.goals.get_mut(goal) {
            let fits = root.is_none_or(|r| r < rig.len() && rig.is_ancestor_or_self(r, g.effector));
            if fits && g.root != root {
                g.root = root;
                self.chase.restart();
            }
        }
    }

    fn set_goal_orientation(&mut self, goal: usize, orientation: DQuat) {
        if let Some(g) = self.doc.goals.get_mut(goal) {
            let q = orientation.normalize();
            if q.is_finite() && !g.pinned {
                g.orientation = q;
                self.chase.wake();
            }
        }
    }

    fn add_pole(&mut self, goal: usize) {
        let doc = &mut self.doc;
        match doc.pole_for(goal) {
            Some((mid, at)) => {
                doc.add_pole(mid, at);
                self.chase.restart();
            }
            None => {
                self.messages.error = Some(
                    "no room for a pole: the goal's chain has no motion that keeps the effector in \
                     place and moves a joint above it"
                        .into(),
                );
            }
        }
    }

    // ---- the solver

    fn set_solver_settings(&mut self, s: SolverSettings) {
        if s.method != self.settings.method || s.params != self.settings.params {
            self.chase.set_solver(s.params.build(s.method));
        }
        self.settings = s;
        self.chase.wake();
    }

    fn set_playing(&mut self, playing: bool) {
        self.settings.playing = playing;
        if playing {
            self.chase.wake();
        } else {
            self.chase.sleep();
        }
    }

    // ---- files

    fn open_builtin(&mut self, name: &str) {
        match Document::builtin(name) {
            Ok(d) => self.replace_document(d),
            Err(e) => self.messages.error = Some(format!("{e:#}")),
        }
    }

    fn allow_dir(&mut self, dir: &Path) {
        match std::fs::canonicalize(dir) {
            Ok(real) if real.is_dir() => {
                if !self.files.allowed_dirs.contains(&real) {
                    self.files.allowed_dirs.push(real.clone());
                }
                self.messages.notice = Some(format!(
                    "rig files' references may now reach {} (open the file again to use it)",
                    real.display()
                ));
            }
            _ => self.messages.error = Some(format!("{}: not a folder", dir.display())),
        }
    }

    /// Asks the file dialogs (the desktop's, or the in-window browser) for a path; what the
    /// desktop's dialog answers at once is applied at once.
    fn request_dialog(
        &mut self,
        purpose: dialogs::Purpose,
        dir: Option<std::path::PathBuf>,
        name: Option<String>,
    ) {
        if let Some(cmd) = self
            .files
            .dialogs
            .request(purpose, dir.as_deref(), name.as_deref())
        {
            self.apply(cmd);
        }
    }

    fn open_dialog(&mut self) {
        let dir = match &self.doc.source {
            Source::File(p) => p.parent().map(Path::to_path_buf),
            Source::Builtin(_) => None,
        };
        self.request_dialog(dialogs::Purpose::Open, dir, None);
    }

    fn save_as_dialog(&mut self) {
        let (stem, dir) = match &self.doc.source {
            Source::File(p) => (
                p.file_stem()
                    .map_or_else(|| "rig".into(), |s| s.to_string_lossy().into_owned()),
                p.parent().map(Path::to_path_buf),
            ),
            Source::Builtin(n) => (n.clone(), None),
        };
        self.request_dialog(
            dialogs::Purpose::SaveAs,
            dir,
            Some(format!("{stem}-posed.glb")),
        );
    }

    fn save_as(&mut self, path: &Path) {
        match self.doc.save_as(path) {
            Ok(report) => {
                let mut msg = format!("saved the posed rig to {}", path.display());
                for w in report.warnings {
                    msg.push_str(&format!("; {w}"));
                }
                log::info!("{msg}");
                self.messages.notice = Some(msg);
            }
            Err(e) => self.messages.error = Some(format!("save failed: {e}")),
        }
    }

    /// Writes over the source file: only the file the user was asked about, and only while it
    /// is still the document's source.
    fn save_over_source(&mut self) {
        let asked = self.files.confirm_overwrite.take();
        let same = matches!((&asked, &self.doc.source), (Some(a), Source::File(p)) if a == p);
        if !same {
            return;
        }
        match self.doc.save_over_source() {
            Some(Ok(report)) => {
                let mut msg = format!("saved the posed rig over {}", self.doc.name);
                for w in report.warnings {
                    msg.push_str(&format!("; {w}"));
                }
                log::info!("{msg}");
                self.messages.notice = Some(msg);
            }
            Some(Err(e)) => self.messages.error = Some(format!("save failed: {e}")),
            None => self.apply(Command::SaveAsDialog),
        }
    }

    fn export_pose(&mut self, path: &Path) {
        match self.doc.export_pose(path) {
            Ok(()) => {
                self.messages.notice = Some(format!("wrote the pose to {}", path.display()));
            }
            Err(e) => self.messages.error = Some(format!("exporting the pose failed: {e}")),
        }
    }
}

/// Why giving `joint` of `rig` the kind `new` is refused for the sake of mimic couplings, if it
/// is: a follower keeps its coupling (a new kind would silently drop it), and a leader stays a
/// pin or prism while it has followers.
fn mimic_edit_refused(
    rig: &crate::kinematics::Rig,
    joint: usize,
    new: &JointKind,
) -> Option<String> {
    let j = rig.joints().get(joint)?;
    if let Some(m) = j.kind.mimic() {
        if new.mimic() != Some(m) {
            return Some(format!(
                "'{}' mimics '{}'; its kind comes from the file's coupling",
                j.name,
                rig.joint(m.leader).name
            ));
        }
    }
    let followers = rig.followers(joint);
    if !followers.is_empty()
        && !matches!(
            new,
            JointKind::Revolute { .. } | JointKind::Prismatic { .. }
        )
    {
        return Some(format!(
            "'{}' leads {} mimic follower(s) ('{}'…), so it must stay revolute or prismatic",
            j.name,
            followers.len(),
            rig.joint(followers[0]).name
        ));
    }
    None
}
