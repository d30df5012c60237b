//! The eframe app: a thin shell over a persistent [`Document`] and the runtime chase
//! ([`crate::motion::Chase`]: the solver, its settings, its progress), with one file per concern — [`apply`] (the one place
//! that changes state), [`one_frame`] (one frame, in order), [`menus`], [`window_files`], [`telemetry`],
//! [`dump`] — and one file per panel.
//!
//! Data flows one way each frame: input → commands → apply → IK step (bounded budget) → FK →
//! GPU upload → draw. Panels, menus, dialogs and the viewport return [`Command`]s.

mod apply;
pub mod command;
pub mod dialogs;
pub mod document;
pub mod dump;
pub mod lab;
pub mod loader;
mod menus;
mod one_frame;
pub mod panels;
pub mod session;
pub mod settings;
pub mod telemetry;
pub mod undo;
mod viewport;
pub mod window_files;
pub mod window_shot;

use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;

pub use command::Command;
pub use document::{Document, GoalEntry, GoalMode, Selection, Source};
pub use lab::LabView;
pub use session::{read_session, Session};
pub use settings::{DragPlane, EditOptions, SavedSettings, SolverSettings, SolverSettingsOf};
pub use telemetry::Stats;

use crate::ik::LevenbergMarquardt;
use crate::io::builtin::BUILTINS;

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

/// What the message bar says, each shown until dismissed.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Messages {
    /// The last error (a load, a save, a refused edit).
    pub error: Option<String>,
    /// Something that went only partly right (a session restored in part, a missing texture).
    pub warning: Option<String>,
    /// The last thing done that is worth saying (a save).
    pub notice: Option<String>,
}

/// The panels' own view state (not the document's).
#[derive(Debug, Default)]
pub struct PanelState {
    /// The help overlay (F1 or ?) is open.
    pub help_open: bool,
    /// The animation clip and time picked in the Animation panel.
    pub anim_pick: (usize, f64),
    pub outliner: panels::outliner::OutlinerState,
    /// The joint whose slider is being dragged this frame (held still for IK).
    pub slider_joint: Option<usize>,
}

/// The playground window.
pub struct PlaygroundApp {
    pub doc: Document,
    pub settings: SolverSettings,
    /// The solver chasing the goals, and its progress (runtime state, never saved).
    pub chase: crate::motion::Chase,
    /// What the status bar shows.
    pub stats: Stats,
    pub telemetry: telemetry::Telemetry,
    pub messages: Messages,
    pub files: window_files::Files,
    pub viewport: viewport::Viewport,
    /// The solver lab's views (view state only; see [`lab`]).
    pub lab: lab::Lab,
    /// How goals are dragged.
    pub edit: EditOptions,
    /// Undo / redo of the document's edits.
    pub history: undo::History,
    pub panels: PanelState,
    dump: dump::StateDump,
}

impl PlaygroundApp {
    /// The app for eframe (or a test harness), opening `opts.rig` or the default built-in rig
    /// (or the last session's).
    #[must_use]
    pub fn new(cc: &eframe::CreationContext<'_>, opts: AppOptions) -> Self {
        let stored = |key| {
            cc.storage
                .and_then(|s| eframe::get_value::<Vec<PathBuf>>(s, key))
                .unwrap_or_default()
        };
        let mut app = Self::with_document(
            default_document(),
            window_files::Files::new(stored(window_files::RECENT_KEY), opts.in_window_dialogs),
            viewport::Viewport::new(cc.wgpu_render_state.as_ref()),
        );
        app.dump = dump::StateDump::new(opts.dump_state);
        app.telemetry = telemetry::Telemetry::new(opts.launched);
        // the folders allowed in earlier sessions, then those given now
        let earlier = stored(window_files::ALLOWED_KEY)
            .into_iter()
            .filter(|d| d.is_dir());
        app.files.allow(earlier.chain(opts.allowed_dirs));
        if let Some(path) = opts.rig {
            app.apply(Command::Open(path));
        } else {
            let app_file = eframe::storage_dir("ik-playground").map(|d| d.join("app.ron"));
            let (session, problem) = read_session(cc.storage, app_file.as_deref());
            if let Some(problem) = problem {
                app.messages.warning = Some(problem);
            }
            if let Some(session) = session {
                app.restore_session(session);
            }
        }
        app
    }

    fn with_document(
        doc: Document,
        files: window_files::Files,
        viewport: viewport::Viewport,
    ) -> Self {
        let mut app = Self {
            doc,
            settings: SolverSettings::default(),
            chase: crate::motion::Chase::new(Box::new(LevenbergMarquardt::default())),
            stats: Stats::default(),
            telemetry: telemetry::Telemetry::new(None),
            messages: Messages::default(),
            files,
            viewport,
            lab: lab::Lab::default(),
            edit: EditOptions::default(),
            history: undo::History::default(),
            panels: PanelState::default(),
            dump: dump::StateDump::default(),
        };
        app.viewport.frame_rig(&app.doc);
        app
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
        self.frame(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, window_files::RECENT_KEY, &self.files.recent);
        eframe::set_value(storage, window_files::ALLOWED_KEY, &self.files.allowed_dirs);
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
