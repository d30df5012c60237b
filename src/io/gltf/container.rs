//! The GLB container: its header and chunks, taken apart into the JSON and the BIN chunk (a
//! `.gltf` is all JSON).

use super::error::{LoadErrorKind, R};

/// A file's JSON and BIN chunk (a `.gltf` is all JSON, without BIN).
pub(super) struct Container<'b> {
    pub(super) json: &'b [u8],
    pub(super) bin: Option<&'b [u8]>,
    pub(super) is_glb: bool,
}

fn fourcc(b: &[u8]) -> String {
    b.iter()
        .map(|&c| {
            if c.is_ascii_graphic() {
                (c as char).to_string()
            } else {
                format!("\\x{c:02x}")
            }
        })
        .collect()
}

pub(super) fn split_container<'b>(
    bytes: &'b [u8],
    label: &str,
    warnings: &mut Vec<String>,
) -> R<Container<'b>> {
    if bytes.starts_with(b"glTF") || is_glb_label(label) {
        parse_glb(bytes, warnings)
    } else {
        Ok(Container {
            json: bytes,
            bin: None,
            is_glb: false,
        })
    }
}

fn parse_glb<'b>(bytes: &'b [u8], warnings: &mut Vec<String>) -> R<Container<'b>> {
    let cerr = |m: String| LoadErrorKind::Container(m);
    let length = glb_length(bytes, warnings)?;
    let u32_at =
        |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let mut pos = 12usize;
    let mut chunks = Chunks::default();
    let mut n = 0usize;
    while pos < length {
        if length - pos < 8 {
            return Err(cerr(format!(
                "chunk {n}: its header at byte {pos} is truncated ({} of 8 bytes)",
                length - pos
            )));
        }
        let clen = u32_at(pos) as usize;
        let ctype = &bytes[pos + 4..pos + 8];
        let start = pos + 8;
        if clen % 4 != 0 {
            return Err(cerr(format!(
                "chunk {n} ('{}'): length {clen} is not a multiple of 4",
                fourcc(ctype)
            )));
        }
        if clen > length - start {
            return Err(cerr(format!(
                "chunk {n} ('{}') declares {clen} bytes but only {} remain",
                fourcc(ctype),
                length - start
            )));
        }
        chunks.take(n, ctype, &bytes[start..start + clen], warnings)?;
        pos = start + clen;
        n += 1;
    }
    let json = chunks.json.ok_or_else(|| cerr("no JSON chunk".into()))?;
    if json.is_empty() {
        return Err(cerr("the JSON chunk is empty".into()));
    }
    Ok(Container {
        json,
        bin: chunks.bin,
        is_glb: true,
    })
}

/// The GLB header's total length, checked against the file (bytes past it are a warning).
fn glb_length(bytes: &[u8], warnings: &mut Vec<String>) -> R<usize> {
    let cerr = |m: String| LoadErrorKind::Container(m);
    if bytes.len() < 12 {
        return Err(cerr(format!(
            "the file has {} bytes, fewer than the 12-byte GLB header",
            bytes.len()
        )));
    }
    let u32_at =
        |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    if &bytes[0..4] != b"glTF" {
        return Err(cerr(format!(
            "magic is '{}', not 'glTF'",
            fourcc(&bytes[0..4])
        )));
    }
    let version = u32_at(4);
    if version != 2 {
        return Err(cerr(format!(
            "GLB version {version} is not supported (only 2)"
        )));
    }
    let length = u32_at(8) as usize;
    if length < 20 {
        return Err(cerr(format!(
            "the header declares a total length of {length} bytes, too small for a header and a JSON chunk (20)"
        )));
    }
    if length > bytes.len() {
        return Err(cerr(format!(
            "the header declares {length} bytes but the file has only {}",
            bytes.len()
        )));
    }
    if length < bytes.len() {
        warnings.push(format!(
            "{} bytes after the end of the GLB data are ignored",
            bytes.len() - length
        ));
    }
    Ok(length)
}

/// The chunks a GLB holds: its JSON (first) and its BIN (second, if any).
#[derive(Default)]
struct Chunks<'b> {
    json: Option<&'b [u8]>,
    bin: Option<&'b [u8]>,
}

impl<'b> Chunks<'b> {
    /// Takes chunk `n` of type `ctype`: the first must be JSON, a BIN may only follow it
    /// directly, and chunks of other types are ignored with a warning.
    fn take(
        &mut self,
        n: usize,
        ctype: &[u8],
        body: &'b [u8],
        warnings: &mut Vec<String>,
    ) -> R<()> {
        let cerr = |m: String| LoadErrorKind::Container(m);
        match ctype {
            b"JSON" => {
                if n == 0 {
                    self.json = Some(body);
                } else {
                    return Err(cerr(format!(
                        "chunk {n} is a second JSON chunk (only the first chunk may be JSON)"
                    )));
                }
            }
            b"BIN\0" => {
                if n == 0 {
                    return Err(cerr("the first chunk must be JSON, not BIN".into()));
                } else if self.bin.is_some() {
                    return Err(cerr(format!("chunk {n} is a second BIN chunk")));
                } else if n != 1 {
                    return Err(cerr(format!(
                        "chunk {n} is a BIN chunk, which must directly follow the JSON chunk"
                    )));
                }
                self.bin = Some(body);
            }
            other => {
                if n == 0 {
                    return Err(cerr(format!(
                        "the first chunk must be JSON, not '{}'",
                        fourcc(other)
                    )));
                }
                warnings.push(format!(
                    "GLB chunk {n} of unknown type '{}' ignored",
                    fourcc(other)
                ));
            }
        }
        Ok(())
    }
}

fn is_glb_label(label: &str) -> bool {
    let l = label.to_ascii_lowercase();
    l.ends_with(".glb") || l.ends_with(".vrm")
}

#[cfg(test)]
mod tests {
    use crate::io::gltf::load_rig_from_slice;

    #[test]
    fn glb_container() {
        let json = br#"{"asset":{"version":"2.0"},"nodes":[{"name":"only"}]}"#;
        let mut chunk = json.to_vec();
        while chunk.len() % 4 != 0 {
            chunk.push(b' ');
        }
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&((20 + chunk.len()) as u32).to_le_bytes());
        glb.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
        glb.extend_from_slice(b"JSON");
        glb.extend_from_slice(&chunk);
        let rf = load_rig_from_slice(&glb, None, "x.glb").expect("loads");
        assert_eq!(rf.rig.joint(0).name, "only");
        for cut in [0, 5, 12, 19, glb.len() - 1] {
            let e = load_rig_from_slice(&glb[..cut], None, "x.glb").expect_err("truncated");
            assert!(e.to_string().starts_with("x.glb: bad GLB container"), "{e}");
        }
        let mut huge = glb.clone();
        huge[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(load_rig_from_slice(&huge, None, "x.glb").is_err());
    }
}
