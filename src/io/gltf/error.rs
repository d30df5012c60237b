//! Load errors: one line each, starting with the file's label and naming the object at fault.

use crate::io::files;

/// What went wrong, without the file's label.
#[derive(Debug, thiserror::Error)]
pub enum LoadErrorKind {
    /// A file (the glTF file or an external buffer) could not be read.
    #[error("cannot read {what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// The file itself cannot be used (not a regular file, too large, unreadable).
    #[error("{0}")]
    File(String),
    /// A malformed GLB container.
    #[error("bad GLB container: {0}")]
    Container(String),
    /// The JSON could not be parsed.
    #[error("invalid JSON: {0}")]
    Json(String),
    /// The glTF content breaks a rule; the message names the object.
    #[error("{0}")]
    Invalid(String),
    /// The nodes do not make a valid rig.
    #[error("cannot build the rig: {0}")]
    Rig(String),
    /// A bug in the loader or a library it uses.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

/// A load failure: one line that starts with the file's path or label.
#[derive(Debug, thiserror::Error)]
#[error("{label}: {kind}")]
pub struct LoadError {
    /// The file's path or label, as given.
    pub label: String,
    pub kind: LoadErrorKind,
}

impl LoadError {
    /// The load error of a file that cannot be read (see [`files::read`]).
    #[must_use]
    pub fn file(label: &str, e: files::FileError) -> Self {
        Self::new(label, LoadErrorKind::File(e.problem))
    }

    pub(crate) fn new(label: &str, kind: LoadErrorKind) -> Self {
        let kind = match kind {
            LoadErrorKind::File(m) => LoadErrorKind::File(one_line(&m)),
            LoadErrorKind::Container(m) => LoadErrorKind::Container(one_line(&m)),
            LoadErrorKind::Json(m) => LoadErrorKind::Json(one_line(&m)),
            LoadErrorKind::Invalid(m) => LoadErrorKind::Invalid(one_line(&m)),
            LoadErrorKind::Rig(m) => LoadErrorKind::Rig(one_line(&m)),
            LoadErrorKind::Internal(m) => LoadErrorKind::Internal(one_line(&m)),
            LoadErrorKind::Io { what, source } => LoadErrorKind::Io {
                what: one_line(&what),
                source,
            },
        };
        Self {
            label: one_line(label),
            kind,
        }
    }
}

pub(super) type R<T> = Result<T, LoadErrorKind>;

pub(super) fn bad(msg: impl Into<String>) -> LoadErrorKind {
    LoadErrorKind::Invalid(msg.into())
}

fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// `'name'`, escaped so that it stays on one line.
pub(super) fn quoted(name: &str) -> String {
    format!("'{}'", name.escape_debug())
}

/// `node 3 ('Hips')`, or `node 3` when unnamed.
pub(super) fn labelled(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{kind} {index} ({})", quoted(n)),
        None => format!("{kind} {index}"),
    }
}

pub(super) fn plural(noun: &str) -> String {
    if noun.ends_with('h') {
        format!("{noun}es")
    } else {
        format!("{noun}s")
    }
}
