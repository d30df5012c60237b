//! The eframe app: state, commands, the viewport widget and one file per panel.
//!
//! Data flows one way each frame: input → commands → goals → IK step (bounded budget) → FK →
//! GPU upload → draw. Panels and the viewport return [`Command`]s; [`PlaygroundApp::apply`] is
//! the one place that changes the document.

pub mod chase;
pub mod command;
pub mod dialogs;
pub mod document;
pub mod lab;
pub mod loader;
pub mod panels;
pub mod screenshot;
pub mod session;
pub mod undo;
mod viewport;

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;

pub use command::Command;
pub use document::{Document, GoalEntry, GoalMode, Selection, Source};
pub use session::{read_session, Session};

use crate::ik::{self, limits, LevenbergMarquardt, Tolerance};
use crate::io::builtin::BUILTINS;

/// Solver settings the user edits, generic over how the method is held: [`SolverSettings`] holds
/// an [`ik::Method`]; a saved session reads the method's name as text ([`SavedSettings`]), so a
/// name this version does not know drops the settings with a message, not the whole session.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SolverSettingsOf<M> {
    pub method: M,
    pub iterations_per_frame: usize,
    /// Every method's own settings (the panel shows the chosen method's).
    pub params: ik::SolverParams,
    /// Position tolerance in millimetres (rig units are metres).
    pub tolerance_mm: f64,
    /// Whether IK chases the goals every frame.
    pub playing: bool,
}

/// The settings the window runs with.
pub type SolverSettings = SolverSettingsOf<ik::Method>;
/// The settings as a session saves them (the method by name).
pub type SavedSettings = SolverSettingsOf<String>;

impl<M: From<ik::Method>> Default for SolverSettingsOf<M> {
    fn default() -> Self {
        Self {
            method: ik::Method::default().into(),
            iterations_per_frame: 8,
            params: ik::SolverParams::default(),
            tolerance_mm: 0.01,
            playing: true,
        }
    }
}

impl SolverSettings {
    /// These settings as a session saves them.
    #[must_use]
    pub fn saved(&self) -> SavedSettings {
        SolverSettingsOf {
            method: self.method.name().to_string(),
            iterations_per_frame: self.iterations_per_frame,
            params: self.params,
            tolerance_mm: self.tolerance_mm,
            playing: self.playing,
        }
    }

    /// Saved settings read back, if their method is one this version knows.
    pub fn from_saved(s: &SavedSettings) -> Result<Self, ik::IkError> {
        Ok(SolverSettingsOf {
            method: s.method.parse()?,
            iterations_per_frame: s.iterations_per_frame,
            params: s.params,
            tolerance_mm: s.tolerance_mm,
            playing: s.playing,
        })
    }

    /// When a goal counts as reached.
    #[must_use]
    pub fn tolerance(&self) -> Tolerance {
        Tolerance {
            position: self.tolerance_mm * 1e-3,
            orientation: 1e-4,
        }
    }
}

/// How goals are dragged (editor options, not part of the document).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EditOptions {
    /// A dragged goal moves the goal of the opposite limb mirrored.
    pub mirror_drag: bool,
    /// The grid step (rig units) a goal snaps to while Ctrl is held.
    pub snap_step: f64,
    /// A goal whose chain turns about one axis only is dragged in the chain's plane.
    pub plane_lock: bool,
}

impl Default for EditOptions {
    fn default() -> Self {
        Self {
            mirror_drag: false,
            snap_step: 0.05,
            plane_lock: true,
        }
    }
}

/// What the status bar shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub residual_mm: f64,
    pub iterations: usize,
    pub ik_us: f64,
    pub frame_cpu_ms: f64,
    pub fps: f64,
    pub converged: bool,
    pub stalled: bool,
    pub playing: bool,
    /// Of `frame_cpu_ms`: building the scene, uploading it and submitting the GPU work.
    pub paint_ms: f64,
    /// After `frame_cpu_ms`: the state dump (only with `--dump-state`).
    pub dump_ms: f64,
    /// Of `frame_cpu_ms`: the solver lab (its analyses, and building its windows).
    pub lab_ms: f64,
    /// While a goal is Ctrl-dragged: the grid step it snaps to.
    pub snap: Option<f64>,
}

/// How the window was asked to start.
#[derive(Clone, Debug, Default)]
pub struct AppOptions {
    /// A rig file to open instead of the default built-in rig.
    pub rig: Option<PathBuf>,
    /// Write a JSON dump of the state here whenever it changes (for scripted tests).
    pub dump_state: Option<PathBuf>,
    /// Folders that the references inside rig files may reach besides the files' own
    /// (`--allow-dir`).
    pub allowed_dirs: Vec<PathBuf>,
    /// When the process started (to log the time to the first frame).
    pub launched: Option<Instant>,
    /// Always use the in-window file browser, never the desktop's dialog (tests, headless
    /// captures; `IK_PLAYGROUND_IN_WINDOW_DIALOGS=1` for the window).
    pub in_window_dialogs: bool,
}

const RECENT_KEY: &str = "ik-playground.recent";
const ALLOWED_KEY: &str = "ik-playground.allowed-dirs";

const DUMP_INTERVAL: std::time::Duration = std::time::Duration::from_millis(100);
const MAX_RECENT: usize = 8;

/// The playground window.
pub struct PlaygroundApp {
    pub doc: Document,
    pub settings: SolverSettings,
    pub stats: Stats,
    /// The last load error, shown until dismissed.
    pub error: Option<String>,
    /// The last thing done that is worth saying (a save), shown until dismissed.
    pub notice: Option<String>,
    /// Something that went only partly right (a session restored in part), shown until
    /// dismissed.
    pub warning: Option<String>,
    /// A rig file being loaded off the UI thread.
    pub loading: Option<loader::Loading>,
    /// Folders that rig files' references may reach besides their own (`--allow-dir`).
    pub allowed_dirs: Vec<PathBuf>,
    allowed_window: panels::allowed::AllowedWindow,
    /// The help overlay (F1 or ?) is open.
    pub help_open: bool,
    /// File dialogs: the desktop's, or the in-window browser where it has none.
    pub dialogs: dialogs::Dialogs,
    pub recent: Vec<PathBuf>,
    pub viewport: viewport::Viewport,
    /// The solver lab's views (view state only; see [`lab`]).
    pub lab: lab::Lab,
    /// The solver chasing the goals, and its progress (runtime state).
    pub chase: chase::Chase,
    /// How goals are dragged.
    pub edit: EditOptions,
    /// Undo / redo of the document's edits.
    pub history: undo::History,
    /// The animation clip and time picked in the Animation panel.
    anim_pick: (usize, f64),
    /// "Overwrite this file?" is being asked, about this file (the document's source then).
    pub confirm_overwrite: Option<PathBuf>,
    outliner: panels::outliner::OutlinerState,
    /// The joint whose slider is being dragged (held still for IK).
    slider_joint: Option<usize>,
    dump_state: Option<PathBuf>,
    last_dump: String,
    last_dump_at: Option<Instant>,
    last_frame: Option<Instant>,
    frame_number: u64,
    launched: Option<Instant>,
    /// CPU ms of our own work in recent frames (for the periodic log line).
    recent_cpu_ms: Vec<f64>,
    /// Of it, the solver lab's (its analyses and windows).
    recent_lab_ms: Vec<f64>,
}

impl PlaygroundApp {
    /// The app for eframe (or a test harness), opening `opts.rig` or the default built-in rig.
    #[must_use]
    pub fn new(cc: &eframe::CreationContext<'_>, opts: AppOptions) -> Self {
        let recent: Vec<PathBuf> = cc
            .storage
            .and_then(|s| eframe::get_value::<Vec<PathBuf>>(s, RECENT_KEY))
            .unwrap_or_default();
        let mut app = Self::with_document(
            default_document(),
            recent,
            viewport::Viewport::new(cc.wgpu_render_state.as_ref()),
        );
        app.dump_state = opts.dump_state;
        app.launched = opts.launched;
        app.dialogs = dialogs::Dialogs::new(opts.in_window_dialogs);
        // the folders allowed in earlier sessions, then those given now
        app.allowed_dirs = cc
            .storage
            .and_then(|s| eframe::get_value::<Vec<PathBuf>>(s, ALLOWED_KEY))
            .unwrap_or_default()
            .into_iter()
            .filter(|d| d.is_dir())
            .collect();
        for d in opts.allowed_dirs {
            let d = std::fs::canonicalize(&d).unwrap_or(d);
            if !app.allowed_dirs.contains(&d) {
                app.allowed_dirs.push(d);
            }
        }
        if let Some(path) = opts.rig {
            app.apply(Command::Open(path));
        } else {
            let app_file = eframe::storage_dir("ik-playground").map(|d| d.join("app.ron"));
            let (session, problem) = read_session(cc.storage, app_file.as_deref());
            if let Some(problem) = problem {
                app.warning = Some(problem);
            }
            if let Some(session) = session {
                app.restore_session(session);
            }
        }
        app
    }

    /// This session, for the next one.
    #[must_use]
    pub fn session(&self) -> Session {
        let (file, builtin) = match &self.doc.source {
            Source::File(p) => (Some(p.clone()), None),
            Source::Builtin(n) => (None, Some(n.clone())),
        };
        Session {
            file,
            builtin,
            q: self.doc.q.clone(),
            locked: self.doc.locked.clone(),
            goals: self.doc.goals.clone(),
            camera: Some(self.viewport.camera),
            settings: Some(self.settings.saved()),
            view: Some(self.viewport.view),
        }
    }

    /// Restores a saved session: its rig (a file loads off the UI thread; the rest is restored
    /// once it has), and with it what still fits the rig and is in range. What is dropped is
    /// said in the message bar.
    pub fn restore_session(&mut self, s: Session) {
        match (&s.file, &s.builtin) {
            (Some(p), _) => {
                self.loading = Some(loader::Loading::start(
                    p.clone(),
                    self.allowed_dirs.clone(),
                    loader::AfterLoad::Restore(Box::new(s)),
                ));
            }
            (None, Some(b)) => match Document::builtin(b) {
                Ok(doc) => {
                    self.replace_document(doc);
                    self.restore_fields(s);
                }
                Err(e) => {
                    self.error = Some(format!("the last session's rig did not load: {e:#}"));
                }
            },
            (None, None) => self.restore_fields(s),
        }
    }

    /// Restores the session's pose, locks, goals, camera, view and solver settings onto the
    /// current document, each only when it fits the rig and is in range.
    fn restore_fields(&mut self, s: Session) {
        let checked = session::check(&s, self.doc.rig());
        if let Some(q) = checked.q {
            self.doc.q = q;
        }
        if let Some(l) = checked.locked {
            self.doc.locked = l;
        }
        if let Some(g) = checked.goals {
            self.doc.goals = g;
        }
        self.doc.reset_fk();
        if let Some(c) = checked.camera {
            self.viewport.camera = c;
        }
        if let Some(v) = s.view {
            self.viewport.view = v;
        }
        if let Some(settings) = checked.settings {
            self.apply(Command::SetSolverSettings(settings));
        }
        self.history.clear();
        if !checked.dropped.is_empty() {
            self.warning = Some(format!(
                "the last session was restored in part: {} (left at the defaults)",
                checked.dropped.join("; ")
            ));
        }
    }

    /// Takes the result of a finished load, if there is one.
    fn poll_loading(&mut self) {
        let Some(result) = self.loading.as_ref().and_then(loader::Loading::poll) else {
            return;
        };
        if let Some(l) = self.loading.take() {
            self.finish_load(l, result);
        }
    }

    /// Waits for the file being loaded, if any, and takes it (scripted use: tests and
    /// `screenshot --window`).
    pub fn wait_for_load(&mut self) {
        if let Some(l) = self.loading.take() {
            let result = l.wait();
            self.finish_load(l, result);
        }
    }

    fn finish_load(&mut self, l: loader::Loading, result: Result<Document, String>) {
        match (result, l.then) {
            (Ok(doc), loader::AfterLoad::Open) => {
                self.recent.retain(|p| p != &l.path);
                self.recent.insert(0, l.path.clone());
                self.recent.truncate(MAX_RECENT);
                self.replace_document(doc);
            }
            (Ok(doc), loader::AfterLoad::Restore(s)) => {
                self.replace_document(doc);
                self.restore_fields(*s);
            }
            (Err(e), loader::AfterLoad::Open) => {
                log::warn!("{e}");
                self.error = Some(e);
            }
            (Err(e), loader::AfterLoad::Restore(_)) => {
                log::warn!("{e}");
                self.error = Some(format!("the last session's rig did not load: {e}"));
            }
        }
    }

    fn with_document(doc: Document, recent: Vec<PathBuf>, viewport: viewport::Viewport) -> Self {
        let mut app = Self {
            doc,
            settings: SolverSettings::default(),
            stats: Stats::default(),
            error: None,
            notice: None,
            warning: None,
            loading: None,
            allowed_dirs: Vec::new(),
            allowed_window: panels::allowed::AllowedWindow::default(),
            help_open: false,
            // the desktop's dialogs are probed for by `new`
            dialogs: dialogs::Dialogs::new(true),
            recent,
            viewport,
            lab: lab::Lab::default(),
            chase: chase::Chase::new(Box::new(LevenbergMarquardt::default())),
            edit: EditOptions::default(),
            history: undo::History::default(),
            anim_pick: (0, 0.0),
            confirm_overwrite: None,
            outliner: panels::outliner::OutlinerState::default(),
            slider_joint: None,
            dump_state: None,
            last_dump: String::new(),
            last_dump_at: None,
            last_frame: None,
            frame_number: 0,
            launched: None,
            recent_cpu_ms: Vec::with_capacity(60),
            recent_lab_ms: Vec::with_capacity(60),
        };
        app.viewport.frame_rig(&app.doc);
        app
    }

    /// Applies one command.
    pub fn apply(&mut self, cmd: Command) {
        self.history.before(&self.doc, &cmd);
        let doc = &mut self.doc;
        match cmd {
            Command::Select(s) => doc.selection = s,
            Command::SetDof { dof, value } => {
                if dof < doc.q.len() && value.is_finite() {
                    doc.q[dof] = value;
                    limits::project(&doc.file.rig, &mut doc.q);
                    doc.update_fk();
                    // Forward kinematics by hand: the goals of the effectors this joint moves
                    // follow them, so IK does not pull the rig back.
                    if let Some(joint) = doc.file.rig.joint_of_dof(dof) {
                        doc.snap_goals_moved_by(joint);
                    }
                    self.chase.wake();
                }
            }
            Command::ResetPose => {
                doc.q = doc.rig().rest_pose();
                doc.update_fk();
                self.chase.restart();
            }
            Command::SetJointKind { joint, kind } => {
                let old = doc.rig().clone();
                let mut rig = old.clone();
                match rig.set_joint_kind(joint, kind) {
                    Ok(()) => {
                        // keep the values of every other joint, and this joint's motion as
                        // closely as its new DOFs allow
                        let mut q = rig.rest_pose();
                        for j in 0..rig.len() {
                            let (a, b) = (old.dof_range(j), rig.dof_range(j));
                            if j == joint {
                                let motion =
                                    crate::kinematics::joint_motion(&old.joint(j).kind, &doc.q[a]);
                                let values =
                                    crate::kinematics::joint_values(&rig.joint(j).kind, motion);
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
                    Err(e) => self.error = Some(format!("joint edit refused: {e}")),
                }
            }
            Command::SetLocked { joint, locked } => {
                if let Some(l) = doc.locked.get_mut(joint) {
                    *l = locked;
                    self.chase.restart();
                }
            }
            Command::AddGoal { effector } => {
                if effector < doc.rig().len() {
                    // on the joint's grabbed point (a childless bone's tip); a goal the user
                    // adds moves the whole body above it
                    let point = ik::body::grab_point(doc.rig(), &doc.file.hints, effector);
                    let mut g = GoalEntry::at(effector, point, &doc.world()[effector]);
                    g.role = ik::body::role_of(doc.rig(), effector);
                    doc.goals.push(g);
                    doc.selection = Selection::Goal(doc.goals.len() - 1);
                    self.chase.restart();
                }
            }
            Command::RemoveGoal(k) => {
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
            Command::MoveGoal { goal, position } => {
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
            Command::SetGoalMode { goal, mode } => {
                if let Some(g) = doc.goals.get_mut(goal) {
                    g.mode = mode;
                    self.chase.restart();
                }
            }
            Command::SetGoalWeight { goal, weight } => {
                if let Some(g) = doc.goals.get_mut(goal) {
                    if weight.is_finite() && weight > 0.0 {
                        g.weight = weight;
                        self.chase.wake();
                    }
                }
            }
            Command::SetGoalEnabled { goal, enabled } => {
                if let Some(g) = doc.goals.get_mut(goal) {
                    g.enabled = enabled;
                    self.chase.restart();
                }
            }
            Command::SnapGoal(k) => {
                doc.snap_goal(k);
                self.chase.wake();
            }
            Command::SetGoalPriority { goal, priority } => {
                if let Some(g) = doc.goals.get_mut(goal) {
                    g.priority = priority.min(ik::MAX_PRIORITY);
                    self.chase.restart();
                }
            }
            Command::SetGoalPinned { goal, pinned } => {
                if pinned {
                    doc.snap_goal(goal);
                }
                if let Some(g) = doc.goals.get_mut(goal) {
                    g.pinned = pinned;
                    if pinned {
                        g.mode = GoalMode::Pose;
                        g.priority = 0;
                    }
                    self.chase.restart();
                }
            }
            Command::SetGoalChain { goal, root } => {
                let rig = &doc.file.rig;
                if let Some(g) = doc.goals.get_mut(goal) {
                    let fits = root
                        .is_none_or(|r| r < rig.len() && rig.is_ancestor_or_self(r, g.effector));
                    if fits && g.root != root {
                        g.root = root;
                        self.chase.restart();
                    }
                }
            }
            Command::SetGoalOrientation { goal, orientation } => {
                if let Some(g) = doc.goals.get_mut(goal) {
                    let q = orientation.normalize();
                    if q.is_finite() && !g.pinned {
                        g.orientation = q;
                        self.chase.wake();
                    }
                }
            }
            Command::MirrorPose { joint } => {
                if joint < doc.rig().len() {
                    let pairs = ik::body::mirror_pairs(doc.rig(), joint);
                    if pairs.is_empty() {
                        self.error = Some(format!(
                            "nothing to mirror: '{}' has no counterpart on the other side (its \
                             name says no side, or no joint has the mirrored name)",
                            doc.rig().joint(joint).name
                        ));
                    } else {
                        let mut q = doc.q.clone();
                        ik::body::mirror_motions(&doc.file.rig, &mut q, &pairs);
                        doc.q = q;
                        doc.update_fk();
                        for &(_, to) in &pairs {
                            doc.snap_goals_moved_by(to);
                        }
                        self.chase.restart();
                    }
                }
            }
            Command::SetMirrorDrag(on) => self.edit.mirror_drag = on,
            Command::SetSnapStep(step) => {
                if step.is_finite() && step > 0.0 {
                    self.edit.snap_step = step;
                }
            }
            Command::SetPlaneLock(on) => self.edit.plane_lock = on,
            Command::AddPole { goal } => {
                let effector = doc.goals.get(goal).map(|g| g.effector);
                match effector.and_then(|e| doc.pole_for(e)) {
                    Some((mid, at)) => {
                        doc.add_pole(mid, at);
                        self.chase.restart();
                    }
                    None => {
                        self.error = Some(
                            "no limb for a pole: the effector needs two moving joints above it"
                                .to_string(),
                        )
                    }
                }
            }
            Command::AddPoleOn { joint, position } => {
                if doc.add_pole(joint, position) {
                    self.chase.restart();
                }
            }
            Command::SetSolverSettings(s) => {
                if s.method != self.settings.method || s.params != self.settings.params {
                    self.chase.set_solver(s.params.build(s.method));
                }
                self.settings = s;
                self.chase.wake();
            }
            Command::SetPlaying(p) => {
                self.settings.playing = p;
                if p {
                    self.chase.wake();
                } else {
                    self.chase.sleep();
                }
            }
            Command::StepOnce => self.chase_step(),
            Command::Open(path) => self.open(&path),
            Command::CancelLoad => self.loading = None,
            Command::AllowDir(dir) => match std::fs::canonicalize(&dir) {
                Ok(real) if real.is_dir() => {
                    if !self.allowed_dirs.contains(&real) {
                        self.allowed_dirs.push(real.clone());
                    }
                    self.notice = Some(format!(
                        "rig files' references may now reach {} (open the file again to use it)",
                        real.display()
                    ));
                }
                _ => {
                    self.error = Some(format!("{}: not a folder", dir.display()));
                }
            },
            Command::DisallowDir(k) => {
                if k < self.allowed_dirs.len() {
                    self.allowed_dirs.remove(k);
                }
            }
            Command::OpenBuiltin(name) => match Document::builtin(&name) {
                Ok(d) => self.replace_document(d),
                Err(e) => self.error = Some(format!("{e:#}")),
            },
            Command::OpenDialog => {
                let dir = match &self.doc.source {
                    Source::File(p) => p.parent().map(Path::to_path_buf),
                    Source::Builtin(_) => None,
                };
                if let Some(cmd) =
                    self.dialogs
                        .request(dialogs::Purpose::Open, dir.as_deref(), None)
                {
                    self.apply(cmd);
                }
            }
            Command::DismissError => {
                self.error = None;
                self.notice = None;
                self.warning = None;
            }
            Command::SaveAs(path) => match self.doc.save_as(&path) {
                Ok(report) => {
                    let mut msg = format!("saved the posed rig to {}", path.display());
                    for w in report.warnings {
                        msg.push_str(&format!("; {w}"));
                    }
                    log::info!("{msg}");
                    self.notice = Some(msg);
                }
                Err(e) => self.error = Some(format!("save failed: {e}")),
            },
            Command::Save => match &self.doc.source {
                Source::File(p) => self.confirm_overwrite = Some(p.clone()),
                Source::Builtin(_) => self.apply(Command::SaveAsDialog),
            },
            Command::CancelSave => self.confirm_overwrite = None,
            Command::SaveOverSource => {
                let asked = self.confirm_overwrite.take();
                // only the file the user was asked about, and only while it is the source
                let same =
                    matches!((&asked, &self.doc.source), (Some(a), Source::File(p)) if a == p);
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
                        self.notice = Some(msg);
                    }
                    Some(Err(e)) => self.error = Some(format!("save failed: {e}")),
                    None => self.apply(Command::SaveAsDialog),
                }
            }
            Command::SaveAsDialog => {
                let (stem, dir) = match &self.doc.source {
                    Source::File(p) => (
                        p.file_stem()
                            .map_or_else(|| "rig".into(), |s| s.to_string_lossy().into_owned()),
                        p.parent().map(Path::to_path_buf),
                    ),
                    Source::Builtin(n) => (n.clone(), None),
                };
                let name = format!("{stem}-posed.glb");
                if let Some(cmd) =
                    self.dialogs
                        .request(dialogs::Purpose::SaveAs, dir.as_deref(), Some(&name))
                {
                    self.apply(cmd);
                }
            }
            Command::ExportPose(path) => match self.doc.export_pose(&path) {
                Ok(()) => self.notice = Some(format!("wrote the pose to {}", path.display())),
                Err(e) => self.error = Some(format!("exporting the pose failed: {e}")),
            },
            Command::ExportPoseDialog => {
                if let Some(cmd) =
                    self.dialogs
                        .request(dialogs::Purpose::ExportPose, None, Some("pose.json"))
                {
                    self.apply(cmd);
                }
            }
            Command::PoseFromAnimation { clip, time } => {
                if self.doc.pose_from_animation(clip, time) {
                    self.chase.restart();
                } else {
                    self.error = Some(format!("animation {clip} cannot pose this rig"));
                }
            }
            Command::Undo => {
                if self.history.undo(&mut self.doc) {
                    self.chase.restart();
                }
            }
            Command::Redo => {
                if self.history.redo(&mut self.doc) {
                    self.chase.restart();
                }
            }
            Command::FrameCamera => self.viewport.frame_rig(&self.doc),
        }
    }

    /// Opens a rig file (or, when no such file exists, the built-in rig of that name). A file
    /// loads off the UI thread; on error the current rig stays and the error is shown.
    pub fn open(&mut self, path: &Path) {
        if !path.is_file() {
            if let Some(b) = path.to_str().and_then(crate::io::builtin::builtin) {
                return self.apply(Command::OpenBuiltin(b.name.to_string()));
            }
        }
        self.loading = Some(loader::Loading::start(
            path.to_path_buf(),
            self.allowed_dirs.clone(),
            loader::AfterLoad::Open,
        ));
    }

    fn replace_document(&mut self, doc: Document) {
        self.doc = doc;
        self.confirm_overwrite = None;
        self.history.clear();
        self.lab.new_document();
        self.chase.restart();
        self.error = None;
        // what was left out of the file (missing textures, meshes not read) is said at once
        self.warning = self.doc.model_note.clone();
        self.viewport.frame_rig(&self.doc);
    }

    /// One frame of the chase; its report goes to the status bar.
    fn chase_step(&mut self) {
        let visible = 0.5 * self.viewport.world_per_pixel();
        match self.chase.step(
            &mut self.doc,
            &self.settings,
            self.slider_joint,
            visible,
            &mut self.lab.history,
        ) {
            Ok(r) => {
                self.stats.ik_us = r.ik_us;
                self.stats.iterations = r.iterations;
                self.stats.residual_mm = r.residual * 1e3;
                self.stats.converged = r.converged;
                self.stats.stalled = r.settled;
            }
            Err(e) => {
                self.error = Some(format!("IK refused the goals: {e}"));
                self.settings.playing = false;
                self.chase.sleep();
            }
        }
    }

    fn menu_bar(&mut self, ui: &mut egui::Ui, out: &mut Vec<Command>) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("Open…").clicked() {
                    out.push(Command::OpenDialog);
                    ui.close();
                }
                let is_file = matches!(self.doc.source, Source::File(_));
                if ui
                    .add_enabled(is_file, egui::Button::new("Save (Ctrl+S)…"))
                    .on_hover_text(
                        "write the posed rig over the file it came from — after asking; the \
                         write is atomic, so a crash leaves the old file",
                    )
                    .on_disabled_hover_text("a built-in rig has no file: use Save As")
                    .clicked()
                {
                    out.push(Command::Save);
                    ui.close();
                }
                if ui
                    .button("Save As…")
                    .on_hover_text(
                        "write the rig in its current pose, with its joint settings, as .glb, \
                         .vrm or .gltf (never over the file it came from)",
                    )
                    .clicked()
                {
                    out.push(Command::SaveAsDialog);
                    ui.close();
                }
                if ui
                    .button("Export pose (JSON)…")
                    .on_hover_text("the joint values, named, as ik-playground-pose/1 JSON")
                    .clicked()
                {
                    out.push(Command::ExportPoseDialog);
                    ui.close();
                }
                if ui
                    .button("Allowed folders…")
                    .on_hover_text(
                        "folders that a rig file's buffers and images may come from besides its \
                         own (as --allow-dir); none by default",
                    )
                    .clicked()
                {
                    self.allowed_window.open = true;
                    ui.close();
                }
                ui.menu_button("Open recent", |ui| {
                    if self.recent.is_empty() {
                        ui.label("(none yet)");
                    }
                    for p in &self.recent {
                        if ui.button(p.display().to_string()).clicked() {
                            out.push(Command::Open(p.clone()));
                            ui.close();
                        }
                    }
                });
            });
            ui.menu_button("Rigs", |ui| {
                for b in BUILTINS {
                    if ui.button(b.name).on_hover_text(b.description).clicked() {
                        out.push(Command::OpenBuiltin(b.name.to_string()));
                        ui.close();
                    }
                }
            });
            ui.menu_button("Edit", |ui| {
                if ui
                    .add_enabled(self.history.can_undo(), egui::Button::new("Undo (Ctrl+Z)"))
                    .clicked()
                {
                    out.push(Command::Undo);
                    ui.close();
                }
                if ui
                    .add_enabled(
                        self.history.can_redo(),
                        egui::Button::new("Redo (Ctrl+Shift+Z)"),
                    )
                    .clicked()
                {
                    out.push(Command::Redo);
                    ui.close();
                }
            });
            ui.menu_button("View", |ui| {
                if ui.button("Frame rig (F)").clicked() {
                    out.push(Command::FrameCamera);
                    ui.close();
                }
                ui.separator();
                let has_mesh = self.doc.model.is_some();
                ui.add_enabled_ui(has_mesh, |ui| {
                    for mode in crate::render::ViewMode::ALL {
                        let tip = match mode {
                            crate::render::ViewMode::XRay => {
                                "the mesh, the skeleton drawn through it"
                            }
                            crate::render::ViewMode::Both => {
                                "mesh and skeleton, depth-tested together"
                            }
                            crate::render::ViewMode::Mesh => "the skinned mesh alone",
                            crate::render::ViewMode::Skeleton => "bones and joints alone",
                        };
                        ui.radio_value(
                            &mut self.viewport.view,
                            mode,
                            format!("Show: {}", mode.name()),
                        )
                        .on_hover_text(tip);
                    }
                })
                .response
                .on_disabled_hover_text("this rig has no mesh");
                if let Some(note) = &self.doc.model_note {
                    ui.weak(note);
                }
                if let Some(e) = &self.viewport.mesh_error {
                    ui.weak(e);
                }
                if has_mesh && self.viewport.gpu_skinning() == Some(false) {
                    ui.weak(
                        "this GPU has no storage buffers in vertex shaders: the mesh is skinned \
                         on the CPU",
                    );
                }
            });
            ui.menu_button("Lab", |ui| self.lab_menu(ui));
            if ui
                .button("Help")
                .on_hover_text("every control (F1)")
                .clicked()
            {
                self.help_open = true;
            }
            ui.separator();
            ui.label(egui::RichText::new(&self.doc.name).strong());
            if let Source::File(p) = &self.doc.source {
                ui.weak(p.display().to_string());
            }
        });
    }

    /// The solver lab's menu: its windows and 3D views (view state, not document changes).
    fn lab_menu(&mut self, ui: &mut egui::Ui) {
        let lab = &mut self.lab;
        ui.checkbox(&mut lab.windows.residual, "Residual plot")
            .on_hover_text("the chase's error per iteration, live");
        ui.checkbox(&mut lab.windows.race, "Race")
            .on_hover_text("every method from the current pose to the current goals");
        ui.checkbox(&mut lab.windows.jacobian, "Jacobian")
            .on_hover_text("J as a heat map, its singular values and condition number");
        ui.separator();
        ui.checkbox(&mut lab.jacobian.show_ellipsoid, "Manipulability ellipsoid")
            .on_hover_text("at the selected (or first) goal's effector");
        ui.checkbox(&mut lab.jacobian.show_arrows, "Jacobian columns as arrows")
            .on_hover_text("how each DOF moves the selected (or first) goal's effector");
        ui.checkbox(&mut lab.ghosts.enabled, "Two-bone ghosts")
            .on_hover_text("both analytic elbow solutions, for a single position goal");
        ui.checkbox(&mut lab.cloud.enabled, "Reachable workspace")
            .on_hover_text(
            "where the selected (or first) goal's effector can be: random poses inside the limits",
        );
    }

    /// The solver lab's windows; returns whether their view state changed (the 3D view then
    /// needs another frame).
    fn lab_windows(&mut self, ctx: &egui::Context) -> bool {
        let before = self.lab.view_state();
        // Default places inside the 3D view (never over the panels): the Jacobian top left,
        // the race top right, the residual plot bottom right (each can be moved).
        let screen = {
            let v = self.viewport.rect();
            if v.width() > 100.0 && v.height() > 100.0 {
                v
            } else {
                ctx.content_rect()
            }
        };
        let mut open = self.lab.windows.residual;
        let history = &self.lab.history;
        let tolerance_mm = self.settings.tolerance_mm;
        egui::Window::new("Residual")
            .open(&mut open)
            .default_pos([
                (screen.right() - 450.0).max(screen.left() + 8.0),
                (screen.bottom() - 290.0).max(screen.top() + 8.0),
            ])
            .default_size([440.0, 230.0])
            .show(ctx, |ui| {
                panels::residual_plot::show(ui, history, tolerance_mm);
            });
        self.lab.windows.residual = open;

        let mut open = self.lab.windows.race;
        let mut run = false;
        let goals = self.doc.goals.iter().filter(|g| g.enabled).count();
        let race = &mut self.lab.race;
        egui::Window::new("Race")
            .open(&mut open)
            .default_pos([
                (screen.right() - 530.0).max(screen.left() + 8.0),
                screen.top() + 8.0,
            ])
            .default_width(520.0)
            .show(ctx, |ui| {
                run = panels::race::show(ui, race, goals);
            });
        self.lab.windows.race = open;
        if run {
            let setup =
                lab::RaceSetup::from_document(&self.doc, &self.settings, self.lab.race.iterations);
            self.lab.race.start(setup);
        }

        let mut open = self.lab.windows.jacobian;
        let (jacobian, doc) = (&mut self.lab.jacobian, &self.doc);
        egui::Window::new("Jacobian")
            .open(&mut open)
            .default_pos([screen.left() + 8.0, screen.top() + 8.0])
            .default_width(560.0_f32.min(screen.width() - 16.0).max(200.0))
            .show(ctx, |ui| {
                panels::jacobian::show(ui, jacobian, doc);
            });
        self.lab.windows.jacobian = open;
        if self.lab.race.poll() {
            ctx.request_repaint_after(std::time::Duration::from_millis(30));
        }
        self.lab.view_state() != before
    }

    /// Writes the state dump (at most ten times a second; a pending change is written on a
    /// later frame, which is requested here).
    fn write_dump(&mut self, ctx: &egui::Context) {
        let Some(path) = self.dump_state.clone() else {
            return;
        };
        let rig = self.doc.rig();
        let world = self.doc.world();
        let goals: Vec<serde_json::Value> = self
            .doc
            .goals
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let e = world[g.effector].transform_point3(g.point);
                serde_json::json!({
                    "effector": rig.joint(g.effector).name,
                    "goal": g.position.to_array(),
                    "effector_position": e.to_array(),
                    "error": (e - g.position).length(),
                    "screen": self.viewport.screen_position(g.position),
                    "unreachable": self.chase.is_unreachable(k),
                    "role": g.role.name(),
                    "chain_root": g.root.map(|r| rig.joint(r).name.clone()),
                })
            })
            .collect();
        let doc = serde_json::json!({
            "rig": self.doc.name,
            "q": self.doc.q,
            "goals": goals,
            "converged": self.stats.converged,
        });
        let text = doc.to_string();
        if text == self.last_dump {
            return;
        }
        let due = self
            .last_dump_at
            .is_none_or(|t| t.elapsed() >= DUMP_INTERVAL);
        if !due {
            ctx.request_repaint_after(DUMP_INTERVAL);
            return;
        }
        // never over the rig or a file it refers to, nor over a file being loaded
        let mut inputs = self.doc.file.inputs.clone();
        if let Some(l) = &self.loading {
            inputs.extend(
                crate::io::files::FileRef::of(&l.path)
                    .map(|f| f.described("the file being loaded")),
            );
        }
        if let Err(e) = crate::io::files::write_one(&path, text.as_bytes(), &inputs) {
            log::warn!("state dump: {e}");
            if self.error.is_none() {
                self.error = Some(format!("the state dump cannot be written: {e}"));
            }
        }
        self.last_dump = text;
        self.last_dump_at = Some(Instant::now());
    }

    /// Moves a goal by `delta` (used by tests and scripted input).
    pub fn nudge_goal(&mut self, goal: usize, delta: DVec3) {
        if let Some(g) = self.doc.goals.get(goal) {
            let position = g.position + delta;
            self.apply(Command::MoveGoal { goal, position });
        }
    }
}

fn default_document() -> Document {
    // The built-in rigs are generated and checked by tests; failing here is a bug.
    match Document::builtin(BUILTINS[0].name) {
        Ok(d) => d,
        Err(e) => panic!("built-in rig '{}' does not load: {e:#}", BUILTINS[0].name),
    }
}

impl eframe::App for PlaygroundApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let t0 = Instant::now();
        self.frame_number += 1;
        self.poll_loading();
        if self.loading.is_some() {
            // poll for the file being loaded, and keep its progress moving
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(100));
        }
        if let Some(prev) = self.last_frame.replace(t0) {
            let dt = t0.duration_since(prev).as_secs_f64();
            if dt > 0.0 {
                self.stats.fps = 0.9 * self.stats.fps + 0.1 / dt;
            }
        }
        let mut out = Vec::new();

        // dropped files
        let dropped: Vec<PathBuf> = ui.ctx().input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        for p in dropped {
            out.push(Command::Open(p));
        }
        // undo / redo shortcuts (not while a text field has the keyboard)
        if !ui.ctx().egui_wants_keyboard_input() {
            use egui::{Key, KeyboardShortcut, Modifiers};
            let redo = ui.ctx().input_mut(|i| {
                i.consume_shortcut(&KeyboardShortcut::new(
                    Modifiers::COMMAND | Modifiers::SHIFT,
                    Key::Z,
                )) || i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Y))
            });
            let undo = ui.ctx().input_mut(|i| {
                i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Z))
            });
            if redo {
                out.push(Command::Redo);
            } else if undo {
                out.push(Command::Undo);
            }
            if ui.ctx().input_mut(|i| {
                i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::S))
            }) {
                out.push(Command::Save);
            }
            let help = ui.ctx().input(|i| {
                i.key_pressed(Key::F1)
                    || i.events
                        .iter()
                        .any(|e| matches!(e, egui::Event::Text(t) if t == "?"))
            });
            if help {
                self.help_open = !self.help_open;
            }
        }
        if self.confirm_overwrite.is_some() {
            let name = self.doc.name.clone();
            let modal =
                egui::Modal::new(ui.make_persistent_id("confirm overwrite")).show(ui.ctx(), |ui| {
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
            if modal.should_close() && out.is_empty() {
                out.push(Command::CancelSave);
            }
        }

        egui::Panel::top("menu").show(ui, |ui| {
            self.menu_bar(ui, &mut out);
            if let Some(err) = &self.error {
                ui.horizontal(|ui| {
                    ui.colored_label(
                        egui::Color32::from_rgb(230, 90, 80),
                        format!("Error: {err}"),
                    );
                    if ui.button("Dismiss").clicked() {
                        out.push(Command::DismissError);
                    }
                });
            } else if let Some(warning) = &self.warning {
                ui.horizontal(|ui| {
                    ui.colored_label(egui::Color32::from_rgb(230, 180, 60), warning);
                    if ui.button("Dismiss").clicked() {
                        out.push(Command::DismissError);
                    }
                });
            } else if let Some(note) = &self.notice {
                ui.horizontal(|ui| {
                    ui.colored_label(egui::Color32::from_rgb(120, 200, 120), note);
                    if ui.button("Dismiss").clicked() {
                        out.push(Command::DismissError);
                    }
                });
            }
            if let Some(l) = &self.loading {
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
        });
        egui::Panel::bottom("status").show(ui, |ui| panels::status::show(ui, &self.stats));
        egui::Panel::left("outliner")
            .resizable(true)
            .default_size(220.0)
            .size_range(140.0..=520.0)
            .show(ui, |ui| {
                panels::outliner::show(ui, &self.doc, &mut self.outliner, &mut out)
            });
        let mut slider_joint = None;
        egui::Panel::right("inspector")
            .resizable(true)
            .default_size(320.0)
            .size_range(260.0..=560.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    panels::inspector::show(ui, &self.doc, &mut out, &mut slider_joint);
                    ui.separator();
                    panels::goals::show(ui, &self.doc, &self.chase, &self.edit, &mut out);
                    ui.separator();
                    if !self.doc.clips.is_empty() {
                        panels::animation::show(ui, &self.doc, &mut self.anim_pick, &mut out);
                        ui.separator();
                    }
                    panels::solver::show(ui, &self.settings, &self.doc, &mut out);
                });
            });
        self.slider_joint = slider_joint;
        for cmd in out.drain(..) {
            self.apply(cmd);
        }

        let mut lab_ms = 0.0;
        egui::CentralPanel::no_frame().show(ui, |ui| {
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
            lab_ms = tl.elapsed().as_secs_f64() * 1e3;
            let tp = Instant::now();
            self.viewport.mark_unreachable(self.chase.marks());
            self.viewport.paint(ui, &self.doc, &input);
            self.stats.paint_ms = tp.elapsed().as_secs_f64() * 1e3;
            if self.chase.is_active() || input.animating {
                ui.ctx().request_repaint();
            }
        });
        panels::allowed::show(
            ui.ctx(),
            &mut self.allowed_window,
            &self.allowed_dirs,
            &mut out,
        );
        panels::help::show(ui.ctx(), &mut self.help_open);
        // the in-window file browser, where the desktop has no dialog service
        if let Some(cmd) = self.dialogs.show(ui.ctx()) {
            out.push(cmd);
        }
        for cmd in out.drain(..) {
            self.apply(cmd);
        }
        let tl = Instant::now();
        if self.lab_windows(ui.ctx()) {
            ui.ctx().request_repaint();
        }
        self.stats.lab_ms = lab_ms + tl.elapsed().as_secs_f64() * 1e3;
        self.stats.playing = self.settings.playing;
        self.stats.snap = self.viewport.snapping.then_some(self.edit.snap_step);
        // our own per-frame work ends here; the state dump is test instrumentation
        self.stats.frame_cpu_ms = t0.elapsed().as_secs_f64() * 1e3;
        let td = Instant::now();
        self.write_dump(ui.ctx());
        self.stats.dump_ms = td.elapsed().as_secs_f64() * 1e3;
        if let Some(launched) = self.launched.take() {
            log::info!(
                "first frame drawn {:.0} ms after launch",
                launched.elapsed().as_secs_f64() * 1e3
            );
        }
        self.recent_cpu_ms.push(self.stats.frame_cpu_ms);
        self.recent_lab_ms.push(self.stats.lab_ms);
        log::debug!(
            "frame {}: {:.3} ms (paint {:.3}, dump {:.3}, IK {:.1} µs)",
            self.frame_number,
            self.stats.frame_cpu_ms,
            self.stats.paint_ms,
            self.stats.dump_ms,
            self.stats.ik_us
        );
        if self.recent_cpu_ms.len() == 60 {
            self.recent_cpu_ms.sort_by(f64::total_cmp);
            self.recent_lab_ms.sort_by(f64::total_cmp);
            log::info!(
                "frame CPU (our work: input, IK, FK, upload, UI build) over 60 frames: median {:.3} ms, p95 {:.3} ms; last IK {:.1} µs; of it the solver lab's views: median {:.3} ms",
                self.recent_cpu_ms[30],
                self.recent_cpu_ms[57],
                self.stats.ik_us,
                self.recent_lab_ms[30]
            );
            self.recent_cpu_ms.clear();
            self.recent_lab_ms.clear();
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, RECENT_KEY, &self.recent);
        eframe::set_value(storage, ALLOWED_KEY, &self.allowed_dirs);
        eframe::set_value(storage, session::SESSION_KEY, &self.session());
    }
}

/// eframe's wgpu setup, asking for the adapter's own limits: egui's default for GL is the
/// WebGL2 set, which has no storage buffers, and the skinning shader reads its matrices from one.
fn wgpu_options() -> egui_wgpu::WgpuConfiguration {
    let mut options = eframe::NativeOptions::default().wgpu_options;
    if let egui_wgpu::WgpuSetup::CreateNew(setup) = &mut options.wgpu_setup {
        setup.device_descriptor = std::sync::Arc::new(|adapter| wgpu::DeviceDescriptor {
            label: Some("ik-playground device"),
            required_limits: adapter.limits(),
            ..Default::default()
        });
    }
    options
}

/// Opens the window (blocking until it is closed).
pub fn run_window(opts: AppOptions) -> anyhow::Result<()> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("ik-playground")
            .with_inner_size([1280.0, 800.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        depth_buffer: 24,
        wgpu_options: wgpu_options(),
        ..Default::default()
    };
    eframe::run_native(
        "ik-playground",
        native,
        Box::new(move |cc| Ok(Box::new(PlaygroundApp::new(cc, opts)))),
    )
    .map_err(|e| anyhow::anyhow!("could not open the window: {e}"))
}
