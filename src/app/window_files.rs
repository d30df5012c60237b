//! The window's files: loading off the UI thread, the recent files, the folders references may
//! reach, the file dialogs, the question before overwriting, and the session kept between runs.

use std::path::{Path, PathBuf};

use super::command::Command;
use super::document::{Document, Source};
use super::session::{self, Session};
use super::{dialogs, loader, panels, PlaygroundApp};

/// Recent files kept in the File menu.
pub const MAX_RECENT: usize = 8;
/// eframe storage keys of what outlives a session's rig.
pub const RECENT_KEY: &str = "ik-playground.recent";
pub const ALLOWED_KEY: &str = "ik-playground.allowed-dirs";

/// The file state of the window.
#[derive(Debug)]
pub struct Files {
    /// A rig file being loaded off the UI thread.
    pub loading: Option<loader::Loading>,
    /// Folders that rig files' references may reach besides their own (`--allow-dir`).
    pub allowed_dirs: Vec<PathBuf>,
    /// The window listing them.
    pub allowed_window: panels::allowed::AllowedWindow,
    /// File dialogs: the desktop's, or the in-window browser where it has none.
    pub dialogs: dialogs::Dialogs,
    /// Recently opened files, newest first.
    pub recent: Vec<PathBuf>,
    /// "Overwrite this file?" is being asked, about this file (the document's source then).
    pub confirm_overwrite: Option<PathBuf>,
}

impl Files {
    /// No load running, `recent` files, the in-window browser (see [`dialogs::Dialogs::new`]).
    #[must_use]
    pub fn new(recent: Vec<PathBuf>, in_window_dialogs: bool) -> Self {
        Self {
            loading: None,
            allowed_dirs: Vec::new(),
            allowed_window: panels::allowed::AllowedWindow::default(),
            dialogs: dialogs::Dialogs::new(in_window_dialogs),
            recent,
            confirm_overwrite: None,
        }
    }

    /// Adds folders references may reach (canonical, once each).
    pub fn allow(&mut self, dirs: impl IntoIterator<Item = PathBuf>) {
        for d in dirs {
            let d = std::fs::canonicalize(&d).unwrap_or(d);
            if !self.allowed_dirs.contains(&d) {
                self.allowed_dirs.push(d);
            }
        }
    }
}

impl PlaygroundApp {
    /// Opens a rig file (or, when no such file exists, the built-in rig of that name). A file
    /// loads off the UI thread; on error the current rig stays and the error is shown.
    pub fn open(&mut self, path: &Path) {
        if !path.is_file() {
            if let Some(b) = path.to_str().and_then(crate::io::builtin::builtin) {
                return self.apply(Command::OpenBuiltin(b.name.to_string()));
            }
        }
        self.files.loading = Some(loader::Loading::start(
            path.to_path_buf(),
            self.files.allowed_dirs.clone(),
            loader::AfterLoad::Open,
        ));
    }

    /// Takes the result of a finished load, if there is one.
    pub(super) fn poll_loading(&mut self) {
        let Some(result) = self.files.loading.as_ref().and_then(loader::Loading::poll) else {
            return;
        };
        if let Some(l) = self.files.loading.take() {
            self.finish_load(l, result);
        }
    }

    /// Waits for the file being loaded, if any, and takes it (scripted use: tests and
    /// `screenshot --window`).
    pub fn wait_for_load(&mut self) {
        if let Some(l) = self.files.loading.take() {
            let result = l.wait();
            self.finish_load(l, result);
        }
    }

    fn finish_load(&mut self, l: loader::Loading, result: Result<Document, String>) {
        match (result, l.then) {
            (Ok(doc), loader::AfterLoad::Open) => {
                let recent = &mut self.files.recent;
                recent.retain(|p| p != &l.path);
                recent.insert(0, l.path.clone());
                recent.truncate(MAX_RECENT);
                self.replace_document(doc);
            }
            (Ok(doc), loader::AfterLoad::Restore(s)) => {
                self.replace_document(doc);
                self.restore_fields(*s);
            }
            (Err(e), loader::AfterLoad::Open) => {
                log::warn!("{e}");
                self.messages.error = Some(e);
            }
            (Err(e), loader::AfterLoad::Restore(_)) => {
                log::warn!("{e}");
                self.messages.error = Some(format!("the last session's rig did not load: {e}"));
            }
        }
    }

    /// A new document: history, lab and chase start afresh; what was left out of the file
    /// (missing textures, meshes not read) is said at once.
    pub(super) fn replace_document(&mut self, doc: Document) {
        self.doc = doc;
        self.files.confirm_overwrite = None;
        self.history.clear();
        self.lab.new_document();
        self.chase.restart();
        self.messages.error = None;
        self.messages.warning = self.doc.model_note.clone();
        self.viewport.frame_rig(&self.doc);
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
                self.files.loading = Some(loader::Loading::start(
                    p.clone(),
                    self.files.allowed_dirs.clone(),
                    loader::AfterLoad::Restore(Box::new(s)),
                ));
            }
            (None, Some(b)) => match Document::builtin(b) {
                Ok(doc) => {
                    self.replace_document(doc);
                    self.restore_fields(s);
                }
                Err(e) => {
                    self.messages.error =
                        Some(format!("the last session's rig did not load: {e:#}"));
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
            self.messages.warning = Some(format!(
                "the last session was restored in part: {} (left at the defaults)",
                checked.dropped.join("; ")
            ));
        }
    }
}
