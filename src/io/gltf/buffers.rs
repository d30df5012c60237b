//! Buffers and buffer views: each buffer's data from a `data:` URI, an external file (read
//! through [`files`], within the rig's budget) or the GLB BIN chunk; the images a file refers to
//! noted as inputs.

use std::path::Path;

use serde_json::{Map, Value};

use super::container::Container;
use super::error::{bad, quoted, R};
use super::json::{check_name, Obj};
use super::parsed::Parsed;
use super::uri::{decode_data_uri, reference, Reference};
use crate::io::files::{self, FileRef, Folders};

/// A buffer: its declared length and its data, or why the data is not available.
pub(super) struct BufferInfo {
    pub(super) byte_length: u64,
    /// `None` when the data is not available (placeholder or non-relative URI).
    pub(super) data: Option<Vec<u8>>,
    pub(super) unavailable: String,
}

/// A buffer view: a range of a buffer, with its stride.
pub(super) struct ViewInfo {
    pub(super) buffer: usize,
    pub(super) offset: u64,
    pub(super) length: u64,
    pub(super) stride: Option<u64>,
}

impl Parsed<'_> {
    pub(super) fn parse_buffers(
        &mut self,
        objs: &[Obj<'_>],
        container: &Container<'_>,
        folders: Option<&Folders>,
    ) -> R<()> {
        let mut bin_used = false;
        for (i, b) in objs.iter().enumerate() {
            check_name(b)?;
            let what = &b.what;
            let byte_length = b.req_uint("byteLength")?;
            if byte_length == 0 {
                return Err(bad(format!("{what}: byteLength must be at least 1")));
            }
            let mut info = BufferInfo {
                byte_length,
                data: None,
                unavailable: String::new(),
            };
            match b.string("uri")? {
                Some(uri) => match reference(uri).map_err(|e| bad(format!("{what}: {e}")))? {
                    Reference::Data => {
                        let data = decode_data_uri(uri).map_err(|e| bad(format!("{what}: {e}")))?;
                        let len = data.len() as u64;
                        info.data = Some(self.check_length(
                            what,
                            "data URI",
                            (data, len),
                            byte_length,
                            0,
                        )?);
                    }
                    Reference::Other(s) => {
                        // a valid glTF may name one; it is not loaded (and a save refuses it)
                        info.unavailable =
                            format!("{what} has a non-relative URI ({s}:), which is not loaded");
                        self.warnings.push(info.unavailable.clone());
                    }
                    Reference::File(decoded) => {
                        let Some(folders) = folders else {
                            return Err(bad(format!(
                                "{what}: external file {} cannot be read without a base folder",
                                quoted(&decoded)
                            )));
                        };
                        let path = folders
                            .resolve(&decoded)
                            .map_err(|e| bad(format!("{what}: {e}")))?;
                        self.external_budget(&format!("{what} {}", quoted(&decoded)), &path)?;
                        let read = files::read_at_most(&path, files::Kind::Buffer, byte_length)
                            .map_err(|e| {
                                bad(format!("{what} {}: {}", quoted(&decoded), e.problem))
                            })?;
                        self.inputs.push(
                            read.file
                                .described(format!("{what} ({}) of the rig", quoted(&decoded))),
                        );
                        info.data = Some(self.check_length(
                            what,
                            "the external file",
                            (read.bytes, read.len),
                            byte_length,
                            0,
                        )?);
                    }
                },
                None if container.is_glb && i == 0 => {
                    let bin = container.bin.ok_or_else(|| {
                        bad(format!(
                            "{what} refers to the GLB BIN chunk, but there is none"
                        ))
                    })?;
                    bin_used = true;
                    info.data = Some(self.check_length(
                        what,
                        "the BIN chunk",
                        (bin.to_vec(), bin.len() as u64),
                        byte_length,
                        3,
                    )?);
                }
                None => {
                    info.unavailable =
                        format!("{what} has no uri and no GLB BIN chunk (a placeholder)");
                }
            }
            self.buffers.push(info);
        }
        if container.bin.is_some() && !bin_used {
            self.warnings
                .push("the GLB BIN chunk is not used by any buffer".into());
        }
        Ok(())
    }

    /// Notes the external image files the document refers to (they are inputs too, read later
    /// by the mesh reader and by saving), and warns about references that are refused.
    pub(super) fn note_images(&mut self, root: &Map<String, Value>, folders: Option<&Folders>) {
        let Some(Value::Array(images)) = root.get("images") else {
            return;
        };
        for (k, img) in images.iter().enumerate() {
            let Some(uri) = img.get("uri").and_then(Value::as_str) else {
                continue;
            };
            let decoded = match reference(uri) {
                Ok(Reference::File(d)) => d,
                Ok(Reference::Data) => continue,
                Ok(Reference::Other(s)) => {
                    self.warnings.push(format!(
                        "image {k}: {} is a {s}: URI, which is never read; its material is \
                         drawn untextured",
                        quoted(uri)
                    ));
                    continue;
                }
                Err(e) => {
                    self.warnings
                        .push(format!("image {k}: {e}; its material is drawn untextured"));
                    continue;
                }
            };
            let Some(folders) = folders else {
                continue;
            };
            match folders.resolve(&decoded) {
                Ok(path) => {
                    self.inputs.extend(FileRef::of(&path).map(|f| {
                        f.described(format!("image {k} ({}) of the rig", quoted(&decoded)))
                    }))
                }
                Err(e) if e.contains("is outside") => self
                    .warnings
                    .push(format!("image {k}: {e}; its material is drawn untextured")),
                Err(_) => {}
            }
        }
    }

    /// Counts the external file `path` against the rig's budget for external buffers.
    pub(super) fn external_budget(&mut self, what: &str, path: &Path) -> R<()> {
        let size = files::check_input(path, files::Kind::Buffer)
            .map_err(|e| bad(format!("{what}: {}", e.problem)))?;
        self.external_bytes = self.external_bytes.saturating_add(size);
        if self.external_bytes > files::MAX_EXTERNAL_BUFFERS {
            return Err(bad(format!(
                "{what}: the external buffers together are more than {}, the most a rig may have",
                files::human_bytes(files::MAX_EXTERNAL_BUFFERS)
            )));
        }
        Ok(())
    }

    pub(super) fn check_length(
        &mut self,
        what: &str,
        source: &str,
        (mut data, actual): (Vec<u8>, u64),
        byte_length: u64,
        slack: u64,
    ) -> R<Vec<u8>> {
        if actual < byte_length {
            return Err(bad(format!(
                "{what}: byteLength is {byte_length} but {source} has only {actual} bytes"
            )));
        }
        if actual > byte_length + slack {
            self.warnings.push(format!(
                "{what}: {source} has {actual} bytes, more than byteLength {byte_length}"
            ));
        }
        // Keep exactly byteLength bytes: every range check below is against byteLength.
        data.truncate(byte_length as usize);
        Ok(data)
    }

    pub(super) fn parse_views(&mut self, objs: &[Obj<'_>]) -> R<()> {
        for v in objs {
            check_name(v)?;
            let what = &v.what;
            let buffer = v.req_index("buffer", self.buffers.len(), "buffer")?;
            let offset = v.uint("byteOffset")?.unwrap_or(0);
            let length = v.req_uint("byteLength")?;
            if length == 0 {
                return Err(bad(format!("{what}: byteLength must be at least 1")));
            }
            let buf_len = self.buffers[buffer].byte_length;
            match offset.checked_add(length) {
                Some(end) if end <= buf_len => {}
                _ => {
                    return Err(bad(format!(
                    "{what}: bytes {offset}..{} do not fit in buffer {buffer} ({buf_len} bytes)",
                    u128::from(offset) + u128::from(length)
                )))
                }
            }
            let stride = v.uint("byteStride")?;
            if let Some(s) = stride {
                if !(4..=252).contains(&s) {
                    return Err(bad(format!("{what}: byteStride {s} is outside 4..=252")));
                }
                if s % 4 != 0 {
                    return Err(bad(format!(
                        "{what}: byteStride {s} is not a multiple of 4"
                    )));
                }
                if s > length {
                    return Err(bad(format!(
                        "{what}: byteStride {s} is larger than byteLength {length}"
                    )));
                }
            }
            match v.uint("target")? {
                None | Some(34962) => {}
                Some(34963) => {
                    if stride.is_some() {
                        return Err(bad(format!(
                            "{what}: an index buffer view (target 34963) must not have byteStride"
                        )));
                    }
                }
                Some(t) => self
                    .warnings
                    .push(format!("{what}: unknown target {t} ignored")),
            }
            self.views.push(ViewInfo {
                buffer,
                offset,
                length,
                stride,
            });
        }
        Ok(())
    }
}
#[cfg(test)]
mod tests {
    use super::super::test_util::{err, load};
    use crate::io::load_rig;

    #[test]
    fn hostile_sizes_fail_fast_without_allocating() {
        // A huge byteLength on a 1-byte data URI and on a small external file.
        let e = err(
            r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4000000000000,"uri":"data:application/octet-stream;base64,AA=="}]}"#,
        );
        assert!(e.contains("has only 1 bytes"), "{e}");
        let dir = std::env::temp_dir().join(format!("ik-gltf-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        std::fs::write(dir.join("small.bin"), [0u8; 8]).expect("write");
        let json = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4000000000000,"uri":"small.bin"}]}"#;
        std::fs::write(dir.join("big.gltf"), json).expect("write");
        let e = load_rig(&dir.join("big.gltf"))
            .expect_err("too short")
            .to_string();
        assert!(
            e.contains(
                "buffer 0: byteLength is 4000000000000 but the external file has only 8 bytes"
            ),
            "{e}"
        );
        let ok = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":8,"uri":"small.bin"}]}"#;
        std::fs::write(dir.join("ok.gltf"), ok).expect("write");
        assert!(load_rig(&dir.join("ok.gltf")).is_ok());
        let _ = std::fs::remove_dir_all(&dir);
        // A huge count without a buffer view (all zeros) is never materialised.
        let rf = load(
            r#"{"asset":{"version":"2.0"},"nodes":[{"name":"j"},{"mesh":0,"skin":0}],
            "skins":[{"joints":[0],"inverseBindMatrices":0}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":1,"JOINTS_0":2,"WEIGHTS_0":3}}]}],
            "accessors":[{"componentType":5126,"count":4294967295,"type":"MAT4"},
                         {"componentType":5126,"count":4294967295,"type":"VEC3","min":[0,0,0],"max":[0,0,0]},
                         {"componentType":5121,"count":4294967295,"type":"VEC4"},
                         {"componentType":5126,"count":4294967295,"type":"VEC4"}]}"#,
        )
        .expect("loads");
        assert_eq!(rf.skins[0].inverse_bind_matrices, vec![glam::DMat4::ZERO]);
    }
}
