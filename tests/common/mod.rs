//! Helpers shared by the integration-test binaries (`tests/{core,io,render,ui,cli}/main.rs`
//! each include this module as `common`; not every binary uses every helper).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DAffine3;
use ik_playground::kinematics::{forward_kinematics, Rig};

mod kit;
#[allow(unused_imports)] // not every test binary builds rigs
pub use kit::*;

/// The shared third-party folder: `IK_SHARED_DIR` where it is set (read when the test runs, so
/// pointing it elsewhere, or at an empty folder to check that every test skips without it,
/// needs no rebuild), else `../shared` beside the project. Read in place, never copied into it.
pub fn shared_root() -> PathBuf {
    match std::env::var_os("IK_SHARED_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"),
    }
}

/// A path inside the shared folder ([`shared_root`]); it may not exist.
pub fn shared(rel: &str) -> PathBuf {
    shared_root().join(rel)
}

/// A path inside the shared folder if it is there; otherwise says `skipped` (on stderr) and
/// gives `None`, for a test that needs it to return early.
pub fn shared_or_skip(rel: &str) -> Option<PathBuf> {
    let p = shared(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} is not there", p.display());
        None
    }
}

/// A fresh, empty folder for one test under Cargo's target temporary folder.
pub fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// A binary STL of one triangle with a vertex at (123.5, 0, 0): a coordinate no other test
/// mesh has, so that its bytes (a little-endian f32 123.5) can be looked for in an output.
pub fn secret_stl() -> Vec<u8> {
    let mut b = vec![b' '; 80];
    b.extend_from_slice(&1u32.to_le_bytes());
    for v in [
        [0.0f32, 0.0, 1.0],
        [123.5, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
    ] {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b.extend_from_slice(&[0, 0]);
    b
}

/// The release binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ik-playground"))
}

/// Runs the binary with `args` and waits for it.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Bytes (a process's stdout or stderr) as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// World transforms of every joint of `rig` at pose `q`.
pub fn world(rig: &Rig, q: &[f64]) -> Vec<DAffine3> {
    let mut w = Vec::new();
    forward_kinematics(rig, q, &mut w);
    w
}

/// The real app in an egui_kittest harness of `width` × `height` points, rendered with wgpu
/// (any adapter, a software one included), with `opts`.
#[cfg(feature = "gui")]
pub fn harness_with(
    width: f32,
    height: f32,
    opts: ik_playground::app::AppOptions,
) -> egui_kittest::Harness<'static, ik_playground::app::PlaygroundApp> {
    egui_kittest::Harness::builder()
        .with_size(egui::vec2(width, height))
        .wgpu()
        .build_eframe(move |cc| ik_playground::app::PlaygroundApp::new(cc, opts))
}

/// [`harness_with`] with the default options.
#[cfg(feature = "gui")]
pub fn harness(
    width: f32,
    height: f32,
) -> egui_kittest::Harness<'static, ik_playground::app::PlaygroundApp> {
    harness_with(width, height, ik_playground::app::AppOptions::default())
}

/// The app in a kittest harness.
#[cfg(feature = "gui")]
pub type AppHarness = egui_kittest::Harness<'static, ik_playground::app::PlaygroundApp>;

/// A 1280 × 800 harness whose file dialogs are always the in-window browser (as where no
/// desktop portal answers), a few frames run.
#[cfg(feature = "gui")]
pub fn harness_in_window_dialogs() -> AppHarness {
    let mut h = harness_with(
        1280.0,
        800.0,
        ik_playground::app::AppOptions {
            in_window_dialogs: true,
            ..ik_playground::app::AppOptions::default()
        },
    );
    h.run_steps(3);
    h
}

/// Opens `path` in the app, waits for it to load (failing on a load error) and lets the layout
/// settle and the camera frame the rig.
#[cfg(feature = "gui")]
pub fn open(h: &mut AppHarness, path: &Path) {
    h.state_mut().open(path);
    h.state_mut().wait_for_load();
    assert!(
        h.state().messages.error.is_none(),
        "{:?}",
        h.state().messages.error
    );
    h.run_steps(8);
}

/// Where the viewport draws world point `p`, in the window (points).
#[cfg(feature = "gui")]
pub fn screen(h: &AppHarness, p: glam::DVec3) -> egui::Pos2 {
    let s = h.state().viewport.screen_position(p).expect("on screen");
    egui::pos2(s[0], s[1])
}

/// Presses at `from`, moves to `to` in `n` steps (one frame each) and, if `drop`, releases.
#[cfg(feature = "gui")]
pub fn drag(h: &mut AppHarness, from: egui::Pos2, to: egui::Pos2, n: usize, drop: bool) {
    h.drag_at(from);
    h.run_steps(2);
    for i in 1..=n {
        h.hover_at(from + (to - from) * (i as f32 / n as f32));
        h.run_steps(1);
    }
    if drop {
        h.drop_at(to);
        h.run_steps(1);
    }
}
