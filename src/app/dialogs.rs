//! File dialogs: the desktop's (through rfd) when its file-chooser portal answers, else — on a
//! bare window manager, under Xvfb, wherever no portal runs — a file browser inside the window
//! (egui_file). rfd's portal backend answers "no file" both when the user cancels and when the
//! portal is missing, so the session bus is asked first, once, in the background: is
//! `org.freedesktop.portal.Desktop` there and does it offer `FileChooser`? Dialogs hand back
//! [`Command`]s; nothing here changes the document.

use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, OnceLock};
use std::time::Duration;

use egui_file::{FileDialog, State};

use super::Command;

/// What a dialog picks a file for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    /// A rig to open.
    Open,
    /// Where to save the posed rig (.glb, .gltf or .vrm).
    SaveAs,
    /// Where to write the pose as JSON.
    ExportPose,
}

impl Purpose {
    fn command(self, path: PathBuf) -> Command {
        match self {
            Purpose::Open => Command::Open(path),
            Purpose::SaveAs => Command::SaveAs(path),
            Purpose::ExportPose => Command::ExportPose(path),
        }
    }

    fn title(self) -> &'static str {
        match self {
            Purpose::Open => "Open a rig",
            Purpose::SaveAs => "Save the posed rig as",
            Purpose::ExportPose => "Export the pose (JSON)",
        }
    }

    /// The extensions listed and accepted.
    fn extensions(self) -> &'static [&'static str] {
        match self {
            Purpose::Open => &["gltf", "glb", "vrm", "urdf"],
            Purpose::SaveAs => &["glb", "gltf", "vrm"],
            Purpose::ExportPose => &["json"],
        }
    }
}

/// How long the dialogs wait for the portal probe when a dialog is asked for before it is done.
const PROBE_WAIT: Duration = Duration::from_secs(2);

/// The window's file dialogs (see the module docs).
pub struct Dialogs {
    /// Whether the desktop's file chooser answers (probed once, in the background).
    portal: Arc<OnceLock<bool>>,
    probe: Option<mpsc::Receiver<()>>,
    /// The in-window browser, while one is open.
    browser: Option<(FileDialog, Purpose)>,
    /// A picked file that exists, waiting for "replace it?".
    confirm: Option<(PathBuf, Purpose)>,
}

impl std::fmt::Debug for Dialogs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dialogs")
            .field("portal", &self.portal.get())
            .field("browser", &self.browser.as_ref().map(|b| b.1))
            .finish_non_exhaustive()
    }
}

impl Dialogs {
    /// The dialogs, with the portal probe started; `in_window` skips it and always uses the
    /// in-window browser.
    #[must_use]
    pub fn new(in_window: bool) -> Self {
        let portal = Arc::new(OnceLock::new());
        let probe = if in_window {
            let _ = portal.set(false);
            None
        } else {
            let (tx, rx) = mpsc::channel();
            let slot = Arc::clone(&portal);
            let spawned = std::thread::Builder::new()
                .name("portal probe".into())
                .spawn(move || {
                    let _ = slot.set(portal_file_chooser());
                    let _ = tx.send(());
                });
            if spawned.is_err() {
                let _ = portal.set(false);
            }
            Some(rx)
        };
        Self {
            portal,
            probe,
            browser: None,
            confirm: None,
        }
    }

    /// Whether the desktop's file chooser is there (waiting a little for the probe).
    fn native(&mut self) -> bool {
        if let Some(rx) = self.probe.take() {
            let _ = rx.recv_timeout(PROBE_WAIT);
        }
        self.portal.get().copied().unwrap_or(false)
    }

    /// Whether the in-window browser (or its "replace?" question) is showing.
    #[must_use]
    pub fn is_open(&self) -> bool {
        self.browser.is_some() || self.confirm.is_some()
    }

    /// Asks for a file for `purpose`, starting in `dir` with `name` suggested: the desktop's
    /// dialog answers at once (its command, if a file was picked); the in-window browser opens
    /// and answers through [`Self::show`].
    pub fn request(
        &mut self,
        purpose: Purpose,
        dir: Option<&Path>,
        name: Option<&str>,
    ) -> Option<Command> {
        if self.native() {
            return native_dialog(purpose, dir, name).map(|p| purpose.command(p));
        }
        let exts = purpose.extensions();
        let listed = move |p: &Path| p.is_dir() || has_extension(p, exts);
        let mut d = match purpose {
            Purpose::Open => FileDialog::open_file()
                .filename_filter(Box::new(move |n: &str| has_extension(Path::new(n), exts))),
            Purpose::SaveAs | Purpose::ExportPose => FileDialog::save_file(),
        }
        .title(purpose.title())
        .id(egui::Id::unique(purpose.title()))
        .show_files_filter(Box::new(listed))
        .open_button_text("Open".into())
        .save_button_text("Save".into())
        .cancel_button_text("Cancel".into())
        .default_size([640.0, 460.0]);
        if let Some(dir) = dir {
            d = d.initial_path(dir);
        }
        if let Some(name) = name {
            d = d.default_filename(name);
        }
        d.open();
        self.browser = Some((d, purpose));
        None
    }

    /// Draws the in-window browser (and its "replace?" question) if one is open; the command of
    /// the file picked, the frame it is picked.
    pub fn show(&mut self, ctx: &egui::Context) -> Option<Command> {
        if let Some((path, purpose)) = self.confirm.clone() {
            let mut answer = None;
            egui::Modal::new(egui::Id::unique("replace file?")).show(ctx, |ui| {
                ui.heading("Replace the file?");
                ui.label(format!(
                    "{} exists; it will be replaced (atomically: a crash leaves it whole).",
                    path.display()
                ));
                ui.horizontal(|ui| {
                    if ui.button("Replace").clicked() {
                        answer = Some(true);
                    }
                    if ui.button("Cancel").clicked() {
                        answer = Some(false);
                    }
                });
            });
            return match answer {
                Some(true) => {
                    self.confirm = None;
                    Some(purpose.command(path))
                }
                Some(false) => {
                    self.confirm = None;
                    None
                }
                None => None,
            };
        }
        let (d, purpose) = self.browser.as_mut()?;
        let purpose = *purpose;
        match d.show(ctx).state() {
            State::Selected => {
                let picked = d.path().map(Path::to_path_buf);
                self.browser = None;
                let mut path = picked?;
                if purpose != Purpose::Open && !has_extension(&path, purpose.extensions()) {
                    path.set_extension(purpose.extensions()[0]);
                }
                if purpose != Purpose::Open && path.exists() {
                    self.confirm = Some((path, purpose));
                    return None;
                }
                Some(purpose.command(path))
            }
            State::Cancelled | State::Closed => {
                self.browser = None;
                None
            }
            State::Open => None,
        }
    }
}

fn has_extension(p: &Path, exts: &[&str]) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)))
}

/// The desktop's own dialog (rfd), blocking until the user answers.
fn native_dialog(purpose: Purpose, dir: Option<&Path>, name: Option<&str>) -> Option<PathBuf> {
    let mut d = rfd::FileDialog::new();
    d = match purpose {
        Purpose::Open => d.add_filter("Rigs and robots (glTF, VRM, URDF)", purpose.extensions()),
        Purpose::SaveAs => d
            .add_filter("glTF binary", &["glb"])
            .add_filter("glTF", &["gltf"])
            .add_filter("VRM", &["vrm"]),
        Purpose::ExportPose => d.add_filter("JSON", &["json"]),
    };
    if let Some(dir) = dir {
        d = d.set_directory(dir);
    }
    if let Some(name) = name {
        d = d.set_file_name(name);
    }
    match purpose {
        Purpose::Open => d.pick_file(),
        Purpose::SaveAs | Purpose::ExportPose => d.save_file(),
    }
}

/// Whether the session bus has the desktop portal with its file chooser (never more than about
/// two seconds: a bus that accepts and never answers counts as none).
#[cfg(all(unix, not(target_os = "macos")))]
fn portal_file_chooser() -> bool {
    let (tx, rx) = mpsc::channel();
    let limit = Duration::from_millis(1500);
    let spawned = std::thread::Builder::new()
        .name("portal probe bus".into())
        .spawn(move || {
            let _ = tx.send(pollster::block_on(probe(limit)));
        });
    spawned.is_ok()
        && rx
            .recv_timeout(limit + Duration::from_millis(200))
            .unwrap_or(false)
}

#[cfg(all(unix, not(target_os = "macos")))]
async fn probe(limit: Duration) -> bool {
    const BUS: &str = "org.freedesktop.DBus";
    const PORTAL: &str = "org.freedesktop.portal.Desktop";
    let Ok(builder) = zbus::conn::Builder::session() else {
        return false;
    };
    let Ok(conn) = builder.method_timeout(limit).build().await else {
        return false;
    };
    let owned = conn
        .call_method(
            Some(BUS),
            "/org/freedesktop/DBus",
            Some(BUS),
            "NameHasOwner",
            &(PORTAL,),
        )
        .await
        .and_then(|m| m.body().deserialize::<bool>())
        .unwrap_or(false);
    if !owned {
        let names: Vec<String> = conn
            .call_method(
                Some(BUS),
                "/org/freedesktop/DBus",
                Some(BUS),
                "ListActivatableNames",
                &(),
            )
            .await
            .and_then(|m| m.body().deserialize::<Vec<String>>())
            .unwrap_or_default();
        if !names.iter().any(|n| n == PORTAL) {
            return false;
        }
    }
    // the portal may run without a file-chooser backend: ask for the interface itself
    conn.call_method(
        Some(PORTAL),
        "/org/freedesktop/portal/desktop",
        Some("org.freedesktop.DBus.Properties"),
        "Get",
        &("org.freedesktop.portal.FileChooser", "version"),
    )
    .await
    .and_then(|m| m.body().deserialize::<zbus::zvariant::OwnedValue>())
    .is_ok_and(|v| u32::try_from(v).is_ok())
}

/// Elsewhere (Windows, macOS) rfd uses the system's own dialogs, which are always there.
#[cfg(not(all(unix, not(target_os = "macos"))))]
fn portal_file_chooser() -> bool {
    true
}
