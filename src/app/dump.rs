//! The state dump (`--dump-state PATH`): the rig's pose and every goal with its effector's
//! position on screen, as JSON, for scripted tests of the real window (`.ci/xvfb-smoke.sh`).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use super::document::Document;
use super::loader::Loading;
use super::viewport::Viewport;
use crate::io::files::{self, FileRef};
use crate::motion::Chase;

/// At most this often (a pending change is written on a later frame).
const INTERVAL: Duration = Duration::from_millis(100);

/// Where the dump goes, and what was last written there.
#[derive(Debug, Default)]
pub struct StateDump {
    path: Option<PathBuf>,
    last: String,
    last_at: Option<Instant>,
}

/// What one dump shows.
pub struct DumpView<'a> {
    pub doc: &'a Document,
    pub viewport: &'a Viewport,
    pub chase: &'a Chase,
    pub converged: bool,
    /// The file being loaded, never written over.
    pub loading: Option<&'a Loading>,
}

impl StateDump {
    /// A dump to `path` (none: nothing is ever written).
    #[must_use]
    pub fn new(path: Option<PathBuf>) -> Self {
        Self {
            path,
            ..Self::default()
        }
    }

    /// Writes the dump if it changed and is due (else asks `ctx` for a later frame); an error
    /// is returned once per failed write, for the message bar.
    pub fn write(&mut self, ctx: &egui::Context, v: &DumpView<'_>) -> Option<String> {
        let path = self.path.clone()?;
        // not due: look again (and build the text) on a later frame
        if self.last_at.is_some_and(|t| t.elapsed() < INTERVAL) {
            ctx.request_repaint_after(INTERVAL);
            return None;
        }
        let text = Self::text(v);
        if text == self.last {
            return None;
        }
        // never over the rig or a file it refers to, nor over a file being loaded
        let mut inputs = v.doc.file.inputs.clone();
        if let Some(l) = v.loading {
            inputs.extend(FileRef::of(&l.path).map(|f| f.described("the file being loaded")));
        }
        let failed = files::write_one(&path, text.as_bytes(), &inputs)
            .err()
            .map(|e| {
                log::warn!("state dump: {e}");
                format!("the state dump cannot be written: {e}")
            });
        self.last = text;
        self.last_at = Some(Instant::now());
        failed
    }

    fn text(v: &DumpView<'_>) -> String {
        let (doc, rig, world) = (v.doc, v.doc.rig(), v.doc.world());
        let goals: Vec<serde_json::Value> = doc
            .goals
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let e = world[g.effector].transform_point3(g.point);
                serde_json::json!({
                    "effector": rig.joint(g.effector).name,
                    "pole": g.pole,
                    "goal": g.position.to_array(),
                    "effector_position": e.to_array(),
                    "error": (e - g.position).length(),
                    "screen": v.viewport.screen_position(g.position),
                    "unreachable": v.chase.is_unreachable(k),
                    "role": g.role.name(),
                    "chain_root": g.root.map(|r| rig.joint(r).name.clone()),
                })
            })
            .collect();
        serde_json::json!({
            "rig": doc.name,
            "q": doc.q,
            "goals": goals,
            "converged": v.converged,
        })
        .to_string()
    }
}
