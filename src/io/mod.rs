//! Files: glTF import (rigs from skins or node hierarchies) and the ik-bench formats.

pub mod animation;
pub mod bench;
pub mod builtin;
pub mod gltf_export;
pub mod gltf_import;
pub mod gltf_save;
pub mod mesh;

pub use gltf_import::{load_rig, load_rig_from_slice, LoadError, RigFile, Skin};

use std::io::Write;
use std::path::Path;

/// Writes a file atomically: `contents` writes to a temporary file beside `path`, which is
/// flushed to disk and then renamed over `path` — readers see the old file or the new one,
/// never a partial one, and a failure leaves `path` as it was.
pub fn write_atomic(
    path: &Path,
    contents: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let write = || -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        contents(&mut w)?;
        w.flush()?;
        w.get_ref().sync_all()?;
        std::fs::rename(&tmp, path)?;
        // the rename itself survives a power cut once the directory is on disk (best effort:
        // not every platform can open a directory)
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    };
    write().inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}
