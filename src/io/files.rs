//! Every file the program touches, read or written, goes through this module, so that the rules
//! live in one place (they are listed in `docs/files-and-safety.md`):
//!
//! * **Inputs** are regular files (symlinks followed), no larger than their [`Kind`]'s cap,
//!   checked before anything is read. A FIFO, a device, a socket or a directory is refused
//!   without being opened for reading (so a FIFO never blocks and `/dev/zero` never streams).
//! * **References inside a file** (a glTF's buffer and image URIs) resolve against the file's own
//!   folder and must stay inside it, or inside a folder the user allowed ([`Folders`]), after
//!   symlinks and `..` are resolved. Absolute paths and `file:` URIs are refused unless they
//!   lead into an allowed folder.
//! * **Outputs** ([`Outputs`]) may not be an input of the same command (compared by device and
//!   inode, not by spelling), may not be anything but a regular file when they exist, and are
//!   written atomically: every output of a command goes to a temporary file beside its target
//!   first, and only when all are written and flushed are they renamed into place, one after
//!   the other. A symlink to a regular file is followed: its target is replaced, the link stays.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Largest glTF / GLB / VRM file read (512 MiB).
pub const MAX_RIG_FILE: u64 = 512 << 20;
/// Largest external glTF buffer read (512 MiB).
pub const MAX_BUFFER_FILE: u64 = 512 << 20;
/// The most bytes all of one rig's external buffers may have together (512 MiB).
pub const MAX_EXTERNAL_BUFFERS: u64 = 512 << 20;
/// Largest `ik-bench/1` targets or tracking file read (256 MiB).
pub const MAX_BENCH_FILE: u64 = 256 << 20;
/// Largest image file read (256 MiB).
pub const MAX_IMAGE_FILE: u64 = 256 << 20;
/// The most bytes of image files one rig may have read, for its textures or a save (512 MiB).
pub const MAX_IMAGES_TOTAL: u64 = 512 << 20;
/// Largest side of a decoded image, in pixels (the window's texture budget).
pub const MAX_IMAGE_SIDE: u32 = 8192;
/// Largest URDF, SRDF or `package.xml` read (64 MiB).
pub const MAX_XML_FILE: u64 = 64 << 20;
/// Largest mesh file (STL, COLLADA, OBJ) read (256 MiB).
pub const MAX_MESH_FILE: u64 = 256 << 20;

/// What a file is read as: it sets the size cap and the noun in messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A glTF, GLB or VRM file.
    Rig,
    /// An external glTF buffer.
    Buffer,
    /// An image (texture) file.
    Image,
    /// An `ik-bench/1` targets or tracking file.
    Bench,
    /// A URDF, SRDF or `package.xml`.
    Xml,
    /// A mesh file referenced by a URDF.
    Mesh,
}

impl Kind {
    /// The most bytes a file of this kind may have.
    #[must_use]
    pub const fn cap(self) -> u64 {
        match self {
            Kind::Rig => MAX_RIG_FILE,
            Kind::Buffer => MAX_BUFFER_FILE,
            Kind::Image => MAX_IMAGE_FILE,
            Kind::Bench => MAX_BENCH_FILE,
            Kind::Xml => MAX_XML_FILE,
            Kind::Mesh => MAX_MESH_FILE,
        }
    }

    /// The kind's name in messages, with its article ("an image file").
    #[must_use]
    pub const fn noun(self) -> &'static str {
        match self {
            Kind::Rig => "a rig file",
            Kind::Buffer => "a buffer file",
            Kind::Image => "an image file",
            Kind::Bench => "a bench file",
            Kind::Xml => "an XML file",
            Kind::Mesh => "a mesh file",
        }
    }
}

/// A file that cannot be read or written, with the path as the user gave it (or as a
/// reference resolved to it) and the problem, on one line.
#[derive(Debug, thiserror::Error)]
#[error("{}: {problem}", path.display())]
pub struct FileError {
    pub path: PathBuf,
    pub problem: String,
}

impl FileError {
    /// An error about `path`.
    pub fn new(path: &Path, problem: impl Into<String>) -> Self {
        Self {
            path: path.to_path_buf(),
            problem: problem.into(),
        }
    }

    fn io(path: &Path, doing: &str, e: &std::io::Error) -> Self {
        Self::new(path, format!("{doing}: {}", io_reason(e)))
    }
}

/// An I/O error's reason without Rust's `(os error N)` suffix.
pub(crate) fn io_reason(e: &std::io::Error) -> String {
    let s = e.to_string();
    match s.find(" (os error") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}

/// The identity of a file: its device and inode (after symlinks), so that two spellings of one
/// file, hard links included, compare equal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FileId {
    dev: u64,
    ino: u64,
}

impl FileId {
    #[cfg(unix)]
    fn of(meta: &std::fs::Metadata) -> Self {
        use std::os::unix::fs::MetadataExt;
        Self {
            dev: meta.dev(),
            ino: meta.ino(),
        }
    }

    #[cfg(not(unix))]
    fn of(meta: &std::fs::Metadata) -> Self {
        // no inode numbers: the size and modification time stand in (paths are compared too)
        let mtime = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_nanos() as u64);
        Self {
            dev: meta.len(),
            ino: mtime,
        }
    }
}

/// A file a command reads: its path and what it is (for messages), and its identity.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileRef {
    pub path: PathBuf,
    /// What the file is to the command, as a noun phrase: "the file the rig came from".
    pub what: String,
    pub id: FileId,
}

impl FileRef {
    /// The file at `path` (symlinks followed), if it exists.
    #[must_use]
    pub fn of(path: &Path) -> Option<Self> {
        let meta = std::fs::metadata(path).ok()?;
        Some(Self {
            path: path.to_path_buf(),
            what: "an input of this command".into(),
            id: FileId::of(&meta),
        })
    }

    /// The same file, described as `what`.
    #[must_use]
    pub fn described(mut self, what: impl Into<String>) -> Self {
        self.what = what.into();
        self
    }
}

/// What [`read`] hands back.
#[derive(Debug)]
pub struct ReadFile {
    pub bytes: Vec<u8>,
    /// The file's size when it was opened (it may hold more than was read, see [`read_at_most`]).
    pub len: u64,
    pub file: FileRef,
}

/// Why a file's type rules it out as an input or an output, or `None` for a regular file.
fn not_regular(ft: std::fs::FileType) -> Option<&'static str> {
    if ft.is_file() {
        return None;
    }
    if ft.is_dir() {
        return Some("is a directory, not a file");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return Some("is a FIFO (named pipe), not a regular file");
        }
        if ft.is_char_device() || ft.is_block_device() {
            return Some("is a device, not a regular file");
        }
        if ft.is_socket() {
            return Some("is a socket, not a regular file");
        }
    }
    Some("is not a regular file")
}

/// `1.5 GiB`, `12 MiB`, `800 bytes`.
#[must_use]
pub fn human_bytes(n: u64) -> String {
    const UNITS: [(&str, u64); 3] = [("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)];
    for (unit, size) in UNITS {
        if n >= size {
            let v = n as f64 / size as f64;
            return if (v - v.round()).abs() < 0.05 {
                format!("{v:.0} {unit}")
            } else {
                format!("{v:.1} {unit}")
            };
        }
    }
    format!("{n} bytes")
}

/// Opens `path` for reading without blocking on FIFOs and without acquiring a terminal.
fn open_for_reading(path: &Path) -> std::io::Result<std::fs::File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY);
    }
    options.open(path)
}

/// Reads the file at `path` as a `kind` (see the module docs for the rules).
pub fn read(path: &Path, kind: Kind) -> Result<ReadFile, FileError> {
    read_with(path, kind, u64::MAX, None)
}

/// Like [`read`], but reads no more than `limit` bytes (the file may be longer: see
/// [`ReadFile::len`]).
pub fn read_at_most(path: &Path, kind: Kind, limit: u64) -> Result<ReadFile, FileError> {
    read_with(path, kind, limit, None)
}

/// Like [`read`], counting the bytes read so far into `progress` (for a progress bar).
pub fn read_counted(path: &Path, kind: Kind, progress: &AtomicU64) -> Result<ReadFile, FileError> {
    read_with(path, kind, u64::MAX, Some(progress))
}

/// The size of the file at `path` if it is one a `kind` may be read from, without reading it.
pub fn check_input(path: &Path, kind: Kind) -> Result<u64, FileError> {
    let meta = std::fs::metadata(path).map_err(|e| FileError::io(path, "cannot read", &e))?;
    if let Some(why) = not_regular(meta.file_type()) {
        return Err(FileError::new(path, why));
    }
    let cap = kind.cap();
    if meta.len() > cap {
        return Err(FileError::new(
            path,
            format!(
                "is {} ({} bytes); {} may have at most {}",
                human_bytes(meta.len()),
                meta.len(),
                kind.noun(),
                human_bytes(cap)
            ),
        ));
    }
    Ok(meta.len())
}

fn read_with(
    path: &Path,
    kind: Kind,
    limit: u64,
    progress: Option<&AtomicU64>,
) -> Result<ReadFile, FileError> {
    check_input(path, kind)?;
    let file = open_for_reading(path).map_err(|e| FileError::io(path, "cannot read", &e))?;
    // what was opened must still be the regular file that was checked
    let meta = file
        .metadata()
        .map_err(|e| FileError::io(path, "cannot read", &e))?;
    if let Some(why) = not_regular(meta.file_type()) {
        return Err(FileError::new(path, why));
    }
    let cap = kind.cap();
    if meta.len() > cap {
        return Err(FileError::new(
            path,
            format!("{} may have at most {}", kind.noun(), human_bytes(cap)),
        ));
    }
    let want = meta.len().min(limit);
    let mut bytes = Vec::with_capacity(usize::try_from(want).unwrap_or(0));
    // one byte past the cap tells a file that grew while being read
    let mut reader = (&file).take(limit.min(cap.saturating_add(1)));
    let mut chunk = vec![0u8; 1 << 20];
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(FileError::io(path, "cannot read", &e)),
        };
        bytes.extend_from_slice(&chunk[..n]);
        if let Some(p) = progress {
            p.store(bytes.len() as u64, Ordering::Relaxed);
        }
    }
    if bytes.len() as u64 > cap {
        return Err(FileError::new(
            path,
            format!(
                "grew beyond {} while being read; {} may have at most that",
                human_bytes(cap),
                kind.noun()
            ),
        ));
    }
    Ok(ReadFile {
        len: meta.len().max(bytes.len() as u64),
        bytes,
        file: FileRef {
            path: path.to_path_buf(),
            what: format!("an input of this command ({})", kind.noun()),
            id: FileId::of(&meta),
        },
    })
}

/// The folder a file's path names as its parent (`.` for a bare file name).
#[must_use]
pub fn folder_of(path: &Path) -> PathBuf {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// The folders the references inside a file may reach: the file's own folder, plus the folders
/// the user allowed (`--allow-dir`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Folders {
    /// Where relative references start, as given (for messages).
    base: PathBuf,
    /// `base` with symlinks and `..` resolved (`None` when it cannot be).
    base_real: Option<PathBuf>,
    /// The allowed folders, resolved; folders that do not exist are left out.
    allowed: Vec<PathBuf>,
}

impl Folders {
    /// References resolve in `base`, and may reach into `allowed` too.
    #[must_use]
    pub fn new(base: &Path, allowed: &[PathBuf]) -> Self {
        Self {
            base: base.to_path_buf(),
            base_real: std::fs::canonicalize(base).ok(),
            allowed: allowed
                .iter()
                .filter_map(|d| std::fs::canonicalize(d).ok())
                .collect(),
        }
    }

    /// For references inside the file at `file`: its folder, plus `allowed`.
    #[must_use]
    pub fn beside(file: &Path, allowed: &[PathBuf]) -> Self {
        Self::new(&folder_of(file), allowed)
    }

    /// The same folders with `extra` allowed as well.
    #[must_use]
    pub fn also_allowing(mut self, extra: &[PathBuf]) -> Self {
        self.allowed
            .extend(extra.iter().filter_map(|d| std::fs::canonicalize(d).ok()));
        self
    }

    /// The folder relative references start from.
    #[must_use]
    pub fn base(&self) -> &Path {
        &self.base
    }

    /// The allowed folders besides the base, resolved.
    #[must_use]
    pub fn allowed(&self) -> &[PathBuf] {
        &self.allowed
    }

    fn inside_allowed(&self, real: &Path) -> bool {
        self.allowed.iter().any(|a| real.starts_with(a))
    }

    /// Resolves `reference` — a path found inside a file, percent-decoded, or a `file:` URI —
    /// to a file that stays inside the folders. The message of a refusal is the same whether
    /// or not such a file exists, so nothing is learnt about files outside.
    pub fn resolve(&self, reference: &str) -> Result<PathBuf, String> {
        let shown = reference.escape_debug().to_string();
        if reference.is_empty() {
            return Err("an empty reference".into());
        }
        if reference.contains('\0') {
            return Err(format!("'{shown}' contains a NUL byte"));
        }
        let outside = || {
            format!(
                "'{shown}' is outside {} (absolute paths, file: URIs and '..' that leave the \
                 file's folder are refused; --allow-dir DIR allows another folder)",
                self.base.display()
            )
        };
        let (candidate, absolute) = match file_uri_path(reference) {
            Some(p) => (p, true),
            None if Path::new(reference).is_absolute() || looks_like_drive(reference) => {
                (PathBuf::from(reference), true)
            }
            None => (self.base.join(reference), false),
        };
        // a reference that climbs out by its spelling is outside, unless another folder is
        // allowed (then where it really leads decides)
        if (absolute || climbs_out(Path::new(reference))) && self.allowed.is_empty() {
            return Err(outside());
        }
        let inside = |real: &Path| {
            (!absolute && self.base_real.as_ref().is_some_and(|b| real.starts_with(b)))
                || self.inside_allowed(real)
        };
        match std::fs::canonicalize(&candidate) {
            Ok(real) if inside(&real) => Ok(real),
            Ok(_) => Err(outside()),
            Err(e) => {
                // "cannot read" only for a file that would have been inside: where its nearest
                // existing folder really is inside, and the name is no broken link; anything
                // else reads as outside, so nothing is learnt about what exists out there
                let is_link = std::fs::symlink_metadata(&candidate).is_ok();
                let folder_inside = candidate
                    .ancestors()
                    .skip(1)
                    .find_map(|a| {
                        let a = if a.as_os_str().is_empty() {
                            Path::new(".")
                        } else {
                            a
                        };
                        std::fs::canonicalize(a).ok()
                    })
                    .is_some_and(|r| inside(&r));
                if !is_link && folder_inside {
                    Err(format!("cannot read '{shown}': {}", io_reason(&e)))
                } else {
                    Err(outside())
                }
            }
        }
    }
}

/// `C:\…` or `C:/…`: an absolute Windows path, whatever the platform.
fn looks_like_drive(s: &str) -> bool {
    let b = s.as_bytes();
    b.len() >= 3 && b[0].is_ascii_alphabetic() && b[1] == b':' && (b[2] == b'\\' || b[2] == b'/')
}

/// The path of a `file:` URI (`file:///a/b`, `file:/a/b`, `file://localhost/a/b`).
fn file_uri_path(reference: &str) -> Option<PathBuf> {
    let scheme = reference.get(..5)?;
    if !scheme.eq_ignore_ascii_case("file:") {
        return None;
    }
    let rest = &reference[5..];
    let path = match rest.strip_prefix("//") {
        Some(r) => match r.find('/') {
            Some(i) => &r[i..],
            None => "/",
        },
        None => rest,
    };
    Some(PathBuf::from(path))
}

/// Whether a relative path's `..` climb above its starting folder at some point.
fn climbs_out(rel: &Path) -> bool {
    let mut depth: i64 = 0;
    for c in rel.components() {
        match c {
            std::path::Component::ParentDir => {
                depth -= 1;
                if depth < 0 {
                    return true;
                }
            }
            std::path::Component::Normal(_) => depth += 1,
            std::path::Component::CurDir => {}
            std::path::Component::RootDir | std::path::Component::Prefix(_) => return true,
        }
    }
    false
}

// ---------------------------------------------------------------------------------------------
// Outputs

/// Where an output is written, once checked.
#[derive(Clone, Debug)]
struct Target {
    /// As the user named it (for messages).
    asked: PathBuf,
    /// The file that is replaced: `asked`, or the regular file a symlink leads to.
    real: PathBuf,
    /// The existing file's identity and permissions.
    existing: Option<(FileId, std::fs::Permissions)>,
    /// The existing file's owner and group (kept when the process may keep them).
    owner: Option<(u32, u32)>,
}

#[cfg(unix)]
fn owner_of(meta: &std::fs::Metadata) -> Option<(u32, u32)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.uid(), meta.gid()))
}

#[cfg(not(unix))]
fn owner_of(_: &std::fs::Metadata) -> Option<(u32, u32)> {
    None
}

/// The outputs of one command, checked against its inputs and each other, written together.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    inputs: Vec<FileRef>,
    targets: Vec<Target>,
}

/// Checks `path` as an output: what it would replace.
fn plan(path: &Path) -> Result<Target, FileError> {
    if path.as_os_str().is_empty() {
        return Err(FileError::new(path, "an empty file name"));
    }
    let trailing_slash = path
        .as_os_str()
        .to_string_lossy()
        .ends_with(std::path::MAIN_SEPARATOR);
    if path.file_name().is_none() || trailing_slash {
        return Err(FileError::new(path, "names a folder, not a file"));
    }
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let dir = folder_of(path);
            match std::fs::metadata(&dir) {
                Ok(m) if m.is_dir() => Ok(Target {
                    asked: path.to_path_buf(),
                    real: path.to_path_buf(),
                    existing: None,
                    owner: None,
                }),
                Ok(_) => Err(FileError::new(
                    path,
                    format!("{} is not a folder", dir.display()),
                )),
                Err(_) => Err(FileError::new(
                    path,
                    format!("the folder {} does not exist", dir.display()),
                )),
            }
        }
        Err(e) => Err(FileError::io(path, "cannot write", &e)),
        Ok(lmeta) if lmeta.file_type().is_symlink() => {
            let meta =
                match std::fs::metadata(path) {
                    Ok(m) => m,
                    Err(_) => return Err(FileError::new(
                        path,
                        "is a symbolic link to nothing (a missing file); remove it or name its \
                         target",
                    )),
                };
            if let Some(why) = not_regular(meta.file_type()) {
                return Err(FileError::new(
                    path,
                    format!("is a symbolic link to something that {why}"),
                ));
            }
            let real =
                std::fs::canonicalize(path).map_err(|e| FileError::io(path, "cannot write", &e))?;
            Ok(Target {
                asked: path.to_path_buf(),
                real,
                existing: Some((FileId::of(&meta), meta.permissions())),
                owner: owner_of(&meta),
            })
        }
        Ok(meta) => {
            if let Some(why) = not_regular(meta.file_type()) {
                return Err(FileError::new(path, format!("{why}; it is never replaced")));
            }
            Ok(Target {
                asked: path.to_path_buf(),
                real: path.to_path_buf(),
                existing: Some((FileId::of(&meta), meta.permissions())),
                owner: owner_of(&meta),
            })
        }
    }
}

/// The file a target names, for telling two outputs apart: its folder resolved, and its name.
fn spelled(t: &Target) -> Option<PathBuf> {
    let dir = std::fs::canonicalize(folder_of(&t.real)).ok()?;
    Some(dir.join(t.real.file_name()?))
}

impl Outputs {
    /// Outputs of a command that reads `inputs`.
    #[must_use]
    pub fn new(inputs: impl IntoIterator<Item = FileRef>) -> Self {
        Self {
            inputs: inputs.into_iter().collect(),
            targets: Vec::new(),
        }
    }

    /// Another input of the command (outputs checked before it came are checked again).
    pub fn add_input(&mut self, input: FileRef) -> Result<(), FileError> {
        for t in &self.targets {
            check_against(t, std::slice::from_ref(&input))?;
        }
        self.inputs.push(input);
        Ok(())
    }

    /// The inputs the outputs are checked against.
    #[must_use]
    pub fn inputs(&self) -> &[FileRef] {
        &self.inputs
    }

    /// Adds an output, checked now: it exists as a regular file (or a symlink to one) or not at
    /// all, in a folder that exists; it is none of the inputs and no other output.
    pub fn add(&mut self, path: &Path) -> Result<(), FileError> {
        let t = plan(path)?;
        check_against(&t, &self.inputs)?;
        for other in &self.targets {
            let same_file =
                matches!((&t.existing, &other.existing), (Some(a), Some(b)) if a.0 == b.0);
            let same_name = spelled(&t).is_some_and(|a| spelled(other).is_some_and(|b| a == b));
            if same_file || same_name {
                return Err(FileError::new(
                    path,
                    format!(
                        "is the same file as the other output {}; give each output its own name",
                        other.asked.display()
                    ),
                ));
            }
        }
        self.targets.push(t);
        Ok(())
    }

    /// The outputs added so far, as named.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.targets.iter().map(|t| t.asked.as_path())
    }

    /// Writes `contents[k]` to the `k`-th output: all to temporary files first (flushed to disk),
    /// then renamed into place one after the other. If writing any fails, none of the outputs
    /// is changed and no temporary file is left; a rename that fails after others succeeded
    /// (a rare window: the disk was written already) says which outputs were replaced.
    pub fn write(&self, contents: &[&[u8]]) -> Result<(), FileError> {
        let mut writers: Vec<Box<Writer<'_>>> = contents
            .iter()
            .map(|&bytes| Box::new(move |w: &mut dyn Write| w.write_all(bytes)) as Box<Writer<'_>>)
            .collect();
        self.write_with(&mut writers)
    }

    /// Like [`Self::write`], each output's bytes coming from a writer function.
    pub fn write_with(&self, writers: &mut [Box<Writer<'_>>]) -> Result<(), FileError> {
        assert_eq!(writers.len(), self.targets.len(), "one writer per output");
        // the files may have changed since they were checked
        let mut targets = Vec::with_capacity(self.targets.len());
        for t in &self.targets {
            let now = plan(&t.asked)?;
            check_against(&now, &self.inputs)?;
            targets.push(now);
        }
        let mut temps: Vec<PathBuf> = Vec::with_capacity(targets.len());
        let cleanup = |temps: &[PathBuf]| {
            for t in temps {
                let _ = std::fs::remove_file(t);
                unregister(t);
            }
        };
        for (k, (t, writer)) in targets.iter().zip(writers.iter_mut()).enumerate() {
            match write_temp(t, k, writer) {
                Ok(tmp) => temps.push(tmp),
                Err(e) => {
                    cleanup(&temps);
                    return Err(e);
                }
            }
        }
        for (k, (t, tmp)) in targets.iter().zip(&temps).enumerate() {
            let renamed = std::fs::rename(tmp, &t.real);
            if renamed.is_ok() {
                unregister(tmp);
            }
            if let Err(e) = renamed {
                cleanup(&temps[k..]);
                let done: Vec<String> = targets[..k]
                    .iter()
                    .map(|t| t.asked.display().to_string())
                    .collect();
                let mut problem = format!("cannot write: {}", io_reason(&e));
                if !done.is_empty() {
                    problem.push_str(&format!(" ({} already written)", done.join(", ")));
                }
                return Err(FileError::new(&t.asked, problem));
            }
        }
        // the renames survive a power cut once their folders are on disk (best effort)
        let mut synced: Vec<PathBuf> = Vec::new();
        for t in &targets {
            let dir = folder_of(&t.real);
            if !synced.contains(&dir) {
                if let Ok(d) = std::fs::File::open(&dir) {
                    let _ = d.sync_all();
                }
                synced.push(dir);
            }
        }
        Ok(())
    }
}

/// A function that writes one output's bytes.
pub type Writer<'a> = dyn FnMut(&mut dyn Write) -> std::io::Result<()> + 'a;

/// Refuses a target that is one of `inputs`.
fn check_against(t: &Target, inputs: &[FileRef]) -> Result<(), FileError> {
    let Some((id, _)) = &t.existing else {
        return Ok(());
    };
    match inputs.iter().find(|i| i.id == *id) {
        Some(input) => {
            let what = if input.path == t.asked {
                format!("is {}", input.what)
            } else {
                format!("is {} ({})", input.path.display(), input.what)
            };
            Err(FileError::new(
                &t.asked,
                format!("{what}; inputs are never written over: choose another name"),
            ))
        }
        None => Ok(()),
    }
}

/// Temporary files being written (removed by [`remove_pending_temporaries`] when the process
/// is interrupted), and whether that happened. A temporary is created and registered under
/// this one lock, and the interrupt handler keeps the lock until the process exits, so no
/// temporary can appear unregistered, or after the handler has cleaned up.
static PENDING: std::sync::Mutex<Pending> = std::sync::Mutex::new(Pending {
    files: Vec::new(),
    interrupted: false,
});

struct Pending {
    files: Vec<PathBuf>,
    interrupted: bool,
}

fn pending_lock() -> std::sync::MutexGuard<'static, Pending> {
    PENDING
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Forgets a temporary that was renamed into place or removed.
fn unregister(p: &Path) {
    pending_lock().files.retain(|x| x != p);
}

/// Creates `tmp` (never following an existing name) and registers it, atomically with
/// respect to [`remove_pending_temporaries`].
fn create_registered(tmp: &Path) -> std::io::Result<std::fs::File> {
    let mut list = pending_lock();
    if list.interrupted {
        return Err(std::io::Error::new(
            std::io::ErrorKind::Interrupted,
            "the program is being interrupted",
        ));
    }
    let mut options = std::fs::OpenOptions::new();
    // a name that exists (an attacker's symlink, say) is never followed
    options.write(true).create_new(true);
    let file = options.open(tmp)?;
    list.files.push(tmp.to_path_buf());
    Ok(file)
}

/// Removes the temporary files of writes in progress and exits with `code`: for a handler of
/// Ctrl-C / SIGTERM, so an interrupted command leaves no temporary behind (the outputs stay as
/// they were). The lock is held until the exit, so no new temporary is created meanwhile.
pub fn remove_pending_temporaries_and_exit(code: i32) -> ! {
    let mut list = pending_lock();
    list.interrupted = true;
    for p in std::mem::take(&mut list.files) {
        let _ = std::fs::remove_file(p);
    }
    std::process::exit(code)
}

/// The temporary file's name for output `k`: hidden, beside the target, and short enough for
/// the file system's 255-byte name limit however long the target's name is.
fn temp_name(target: &Path, k: usize) -> PathBuf {
    let suffix = format!(".{}-{k}.tmp", std::process::id());
    let name = target.file_name().unwrap_or_default();
    let budget = 255 - 1 - suffix.len();
    #[cfg(unix)]
    let stem: std::ffi::OsString = {
        use std::os::unix::ffi::{OsStrExt, OsStringExt};
        let b = name.as_bytes();
        std::ffi::OsString::from_vec(b[..b.len().min(budget)].to_vec())
    };
    #[cfg(not(unix))]
    let stem: std::ffi::OsString = {
        let s = name.to_string_lossy();
        let mut end = s.len().min(budget);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        std::ffi::OsString::from(&s[..end])
    };
    let mut file = std::ffi::OsString::from(".");
    file.push(stem);
    file.push(suffix);
    folder_of(target).join(file)
}

fn write_temp(t: &Target, k: usize, writer: &mut Box<Writer<'_>>) -> Result<PathBuf, FileError> {
    let tmp = temp_name(&t.real, k);
    let file = create_registered(&tmp).map_err(|e| FileError::io(&t.asked, "cannot write", &e))?;
    let written = (|| -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(&file);
        writer(&mut w)?;
        w.flush()?;
        drop(w);
        #[cfg(unix)]
        if let Some((uid, gid)) = t.owner {
            // the replaced file keeps its owner where the process may give it (as root, say)
            let _ = std::os::unix::fs::fchown(&file, Some(uid), Some(gid));
        }
        if let Some((_, perms)) = &t.existing {
            // and its permissions
            file.set_permissions(perms.clone())?;
        }
        file.sync_all()
    })();
    match written {
        Ok(()) => Ok(tmp),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            unregister(&tmp);
            Err(FileError::io(&t.asked, "cannot write", &e))
        }
    }
}

/// Writes one output atomically, refusing to write over any of `inputs`.
pub fn write_one(path: &Path, bytes: &[u8], inputs: &[FileRef]) -> Result<(), FileError> {
    let mut out = Outputs::new(inputs.iter().cloned());
    out.add(path)?;
    out.write(&[bytes])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_stay_inside_the_folder() {
        let root = tempfile::tempdir().expect("temp dir");
        let dir = root.path().join("rig");
        std::fs::create_dir_all(dir.join("sub")).expect("mkdir");
        std::fs::write(dir.join("a.bin"), b"a").expect("write");
        std::fs::write(dir.join("sub/b.bin"), b"b").expect("write");
        std::fs::write(root.path().join("secret"), b"s").expect("write");
        let f = Folders::new(&dir, &[]);
        assert!(f.resolve("a.bin").is_ok());
        assert!(f.resolve("sub/b.bin").is_ok());
        assert!(f.resolve("sub/../a.bin").is_ok());
        assert!(f.resolve("./sub/./b.bin").is_ok());
        for bad in [
            "../secret",
            "../nothing-here",
            "sub/../../secret",
            "/etc/passwd",
            "file:///etc/passwd",
            "file:/etc/passwd",
            "FILE://localhost/etc/passwd",
        ] {
            let e = f.resolve(bad).expect_err(bad);
            assert!(e.contains("is outside"), "{bad}: {e}");
        }
        // the same words whether or not the file outside exists
        let a = f.resolve("../secret").expect_err("outside");
        let b = f.resolve("../nothing-here").expect_err("outside");
        assert_eq!(
            a.replace("../secret", "X"),
            b.replace("../nothing-here", "X")
        );
        // a missing file inside says so
        assert!(f
            .resolve("missing.bin")
            .expect_err("missing")
            .contains("cannot read"));
        // --allow-dir opens the parent
        let wide = Folders::new(&dir, &[root.path().to_path_buf()]);
        assert!(wide.resolve("../secret").is_ok());
        let abs = root.path().join("secret");
        assert!(wide.resolve(&abs.display().to_string()).is_ok());
        assert!(f.resolve(&abs.display().to_string()).is_err());
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_out_of_the_folder_is_refused() {
        let root = tempfile::tempdir().expect("temp dir");
        let dir = root.path().join("rig");
        std::fs::create_dir_all(&dir).expect("mkdir");
        std::fs::write(root.path().join("secret"), b"s").expect("write");
        std::os::unix::fs::symlink(root.path().join("secret"), dir.join("link.bin"))
            .expect("symlink");
        let e = Folders::new(&dir, &[])
            .resolve("link.bin")
            .expect_err("refused");
        assert!(e.contains("is outside"), "{e}");
    }

    /// Whether a file outside exists is never told: through a symlinked folder, a broken link,
    /// or with another folder allowed.
    #[cfg(unix)]
    #[test]
    fn refusals_read_the_same_whether_the_outside_file_exists() {
        let root = tempfile::tempdir().expect("temp dir");
        let (dir, out, other) = (
            root.path().join("rig"),
            root.path().join("out"),
            root.path().join("other"),
        );
        for d in [&dir, &out, &other] {
            std::fs::create_dir_all(d).expect("mkdir");
        }
        std::fs::write(out.join("here.bin"), b"x").expect("write");
        std::os::unix::fs::symlink(&out, dir.join("dirlink")).expect("symlink");
        std::os::unix::fs::symlink(out.join("here.bin"), dir.join("to-here.bin")).expect("ln");
        std::os::unix::fs::symlink(out.join("gone.bin"), dir.join("to-gone.bin")).expect("ln");
        for allowed in [vec![], vec![other.clone()]] {
            let f = Folders::new(&dir, &allowed);
            let pairs = [
                ("dirlink/../out/here.bin", "dirlink/../out/gone.bin"),
                ("dirlink/here.bin", "dirlink/gone.bin"),
                ("to-here.bin", "to-gone.bin"),
                ("../out/here.bin", "../out/gone.bin"),
            ];
            for (a, b) in pairs {
                let ea = f.resolve(a).expect_err(a);
                let eb = f.resolve(b).expect_err(b);
                assert!(ea.contains("is outside"), "{a}: {ea}");
                assert_eq!(ea.replace(a, "X"), eb.replace(b, "X"), "{a} / {b}");
            }
        }
        // a missing file in a real sub-folder inside is simply missing
        std::fs::create_dir(dir.join("sub")).expect("mkdir");
        let e = Folders::new(&dir, &[])
            .resolve("sub/none/x.bin")
            .expect_err("missing");
        assert!(e.contains("cannot read"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn inputs_must_be_regular_files() {
        let root = tempfile::tempdir().expect("temp dir");
        let e = read(root.path(), Kind::Rig).expect_err("a folder");
        assert!(e.to_string().contains("is a directory"), "{e}");
        let e = read(Path::new("/dev/zero"), Kind::Rig).expect_err("a device");
        assert!(e.to_string().contains("is a device"), "{e}");
        let fifo = root.path().join("fifo");
        let c = std::ffi::CString::new(fifo.display().to_string()).expect("path");
        // SAFETY: mkfifo on a valid C string.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read(&fifo, Kind::Bench).expect_err("a fifo");
        assert!(e.to_string().contains("FIFO"), "{e}");
        let big = root.path().join("big.png");
        let f = std::fs::File::create(&big).expect("create");
        f.set_len(MAX_IMAGE_FILE + 1).expect("sparse");
        let e = read(&big, Kind::Image).expect_err("too big");
        assert!(e.to_string().contains("at most 256 MiB"), "{e}");
        std::fs::write(root.path().join("ok"), b"12345").expect("write");
        let r = read_at_most(&root.path().join("ok"), Kind::Buffer, 3).expect("reads");
        assert_eq!((r.bytes.as_slice(), r.len), (&b"123"[..], 5));
    }

    #[test]
    fn outputs_never_replace_inputs_or_each_other() {
        let root = tempfile::tempdir().expect("temp dir");
        let input = root.path().join("rig.glb");
        std::fs::write(&input, b"rig").expect("write");
        let inputs = vec![FileRef::of(&input).expect("exists")];
        let mut out = Outputs::new(inputs.clone());
        let e = out.add(&input).expect_err("the input");
        assert!(e.to_string().contains("input"), "{e}");
        // another spelling of it
        let spelled = root.path().join(".").join("rig.glb");
        assert!(out.add(&spelled).is_err());
        #[cfg(unix)]
        {
            let hard = root.path().join("hard.glb");
            std::fs::hard_link(&input, &hard).expect("link");
            assert!(out.add(&hard).is_err(), "a hard link is the same file");
        }
        let a = root.path().join("a.json");
        out.add(&a).expect("new file");
        let e = out.add(&root.path().join("./a.json")).expect_err("twice");
        assert!(e.to_string().contains("same file"), "{e}");
        out.add(&root.path().join("b.json")).expect("another");
        out.write(&[b"A", b"B"]).expect("writes");
        assert_eq!(std::fs::read(&a).expect("a"), b"A");
        assert_eq!(std::fs::read(&input).expect("rig"), b"rig");
        let left: Vec<_> = std::fs::read_dir(root.path())
            .expect("list")
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(left.is_empty(), "temporaries left: {left:?}");
    }

    #[test]
    fn a_failed_write_changes_no_output() {
        let root = tempfile::tempdir().expect("temp dir");
        let (a, b) = (root.path().join("a.glb"), root.path().join("b.json"));
        std::fs::write(&a, b"old a").expect("write");
        let mut out = Outputs::new([]);
        out.add(&a).expect("a");
        out.add(&b).expect("b");
        let mut writers: Vec<Box<Writer<'_>>> = vec![
            Box::new(|w: &mut dyn Write| w.write_all(b"new a")),
            // the disk fills up halfway through the second output
            Box::new(|w: &mut dyn Write| {
                w.write_all(b"partial")?;
                Err(std::io::Error::other("no space left on device"))
            }),
        ];
        let e = out.write_with(&mut writers).expect_err("fails");
        assert!(
            e.to_string().contains("b.json") && e.to_string().contains("no space"),
            "{e}"
        );
        assert_eq!(
            std::fs::read(&a).expect("a"),
            b"old a",
            "the first output is untouched"
        );
        assert!(!b.exists());
        let names: Vec<String> = std::fs::read_dir(root.path())
            .expect("list")
            .filter_map(Result::ok)
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.glb"], "no temporary is left");
    }

    #[test]
    fn temporary_names_fit_the_name_limit() {
        let long = "x".repeat(255);
        let t = temp_name(Path::new(&long), 3);
        assert!(t.file_name().expect("name").len() <= 255);
        let root = tempfile::tempdir().expect("temp dir");
        let target = root.path().join("y".repeat(250) + ".json");
        write_one(&target, b"{}", &[]).expect("a 255-byte name is written");
        assert_eq!(std::fs::read(&target).expect("read"), b"{}");
    }

    #[cfg(unix)]
    #[test]
    fn a_symlinked_output_replaces_its_target_and_keeps_the_link() {
        let root = tempfile::tempdir().expect("temp dir");
        let target = root.path().join("real.json");
        std::fs::write(&target, b"old").expect("write");
        let link = root.path().join("link.json");
        std::os::unix::fs::symlink(&target, &link).expect("symlink");
        write_one(&link, b"new", &[]).expect("writes");
        assert!(std::fs::symlink_metadata(&link)
            .expect("link")
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read(&target).expect("read"), b"new");
        // a link to a missing file, a FIFO, a device: refused
        std::os::unix::fs::symlink(root.path().join("nothing"), root.path().join("dangling"))
            .expect("symlink");
        assert!(write_one(&root.path().join("dangling"), b"x", &[]).is_err());
        assert!(write_one(Path::new("/dev/null"), b"x", &[]).is_err());
        assert!(write_one(root.path(), b"x", &[]).is_err());
        assert!(write_one(&root.path().join("no/such/dir/x.json"), b"x", &[]).is_err());
    }

    #[test]
    fn sizes_read_well() {
        assert_eq!(human_bytes(800), "800 bytes");
        assert_eq!(human_bytes(256 << 20), "256 MiB");
        assert_eq!(human_bytes(1 << 30), "1 GiB");
        assert_eq!(human_bytes(1536 << 20), "1.5 GiB");
    }
}
