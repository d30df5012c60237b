//! Loading a rig file off the UI thread: the window keeps drawing (and the current rig stays
//! usable) while a file is read, parsed and its meshes decoded; the frame polls for the result.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Instant;

use super::document::Document;
use super::Session;

/// What to do with the document once it has loaded.
#[derive(Debug)]
pub enum AfterLoad {
    /// Show it, and put the file at the top of the recent files.
    Open,
    /// Show it and restore the rest of a saved session onto it.
    Restore(Box<Session>),
}

/// A load in progress.
pub struct Loading {
    /// The file being loaded.
    pub path: PathBuf,
    /// When it started.
    pub started: Instant,
    /// Bytes of the file read so far.
    progress: Arc<AtomicU64>,
    /// The file's size (0 when not known yet).
    pub size: u64,
    /// What to do with the result.
    pub then: AfterLoad,
    result: mpsc::Receiver<Result<Document, String>>,
}

impl std::fmt::Debug for Loading {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Loading")
            .field("path", &self.path)
            .field("read", &self.read())
            .field("size", &self.size)
            .finish_non_exhaustive()
    }
}

impl Loading {
    /// Starts loading `path` on a thread of its own (with the same rules as everywhere:
    /// [`crate::io::files`]).
    #[must_use]
    pub fn start(path: PathBuf, allowed: Vec<PathBuf>, then: AfterLoad) -> Self {
        let progress = Arc::new(AtomicU64::new(0));
        let size = std::fs::metadata(&path)
            .ok()
            .filter(std::fs::Metadata::is_file)
            .map_or(0, |m| m.len());
        let (tx, rx) = mpsc::channel();
        let (p, counter) = (path.clone(), Arc::clone(&progress));
        let spawned = std::thread::Builder::new()
            .name("rig loader".into())
            .spawn(move || {
                let doc = Document::open_counted(&p, &allowed, &counter).map_err(|e| e.to_string());
                // the window may have moved on (another file, or closed): nobody listens then
                let _ = tx.send(doc);
            });
        if let Err(e) = spawned {
            // the sender went with the closure: `poll` reports the load as stopped
            log::warn!("{}: cannot start loading: {e}", path.display());
        }
        Self {
            path,
            started: Instant::now(),
            progress,
            size,
            then,
            result: rx,
        }
    }

    /// Bytes read so far.
    #[must_use]
    pub fn read(&self) -> u64 {
        self.progress.load(Ordering::Relaxed)
    }

    /// The result, once there is one.
    pub fn poll(&self) -> Option<Result<Document, String>> {
        match self.result.try_recv() {
            Ok(r) => Some(r),
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => Some(Err(format!(
                "{}: loading stopped unexpectedly",
                self.path.display()
            ))),
        }
    }

    /// Waits for the result (scripted use: tests and `screenshot --window`).
    pub fn wait(&self) -> Result<Document, String> {
        self.result.recv().unwrap_or_else(|_| {
            Err(format!(
                "{}: loading stopped unexpectedly",
                self.path.display()
            ))
        })
    }

    /// A line for the message bar: the file, how much of it is read, for how long.
    #[must_use]
    pub fn status(&self) -> String {
        let name = self.path.file_name().map_or_else(
            || self.path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let read = self.read();
        let secs = self.started.elapsed().as_secs_f64();
        let human = crate::io::files::human_bytes;
        if self.size > 0 && read < self.size {
            format!(
                "loading {name}: {} of {} read ({:.0} %), {secs:.1} s",
                human(read),
                human(self.size),
                100.0 * read as f64 / self.size as f64
            )
        } else if self.size > 0 {
            format!("loading {name}: reading its rig and meshes, {secs:.1} s")
        } else {
            format!("loading {name}, {secs:.1} s")
        }
    }
}
