//! URIs in a glTF file (buffers' and images'): `data:` URIs decoded, file references
//! percent-decoded, other schemes told apart.

use super::error::quoted;

fn uri_scheme(uri: &str) -> Result<Option<&str>, String> {
    let Some(p) = uri.find([':', '/', '?', '#']) else {
        return Ok(None);
    };
    if uri.as_bytes()[p] != b':' {
        return Ok(None);
    }
    let scheme = &uri[..p];
    let mut chars = scheme.chars();
    let valid = chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'));
    if valid {
        Ok(Some(scheme))
    } else {
        Err(format!("{} is not a valid URI", quoted(uri)))
    }
}

fn percent_decode(s: &str) -> Vec<u8> {
    percent_encoding::percent_decode_str(s).collect()
}

fn base64_decode(s: &str) -> Result<Vec<u8>, String> {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD
        .decode(s)
        .map_err(|e| format!("bad base64 data: {e}"))
}

/// A `data:` URI taken apart: its media type, and its data decoded (base64 or percent escapes).
pub(super) fn split_data_uri(uri: &str) -> Result<(String, Vec<u8>), String> {
    let rest = uri
        .get(5..)
        .filter(|_| {
            uri.get(..5)
                .is_some_and(|p| p.eq_ignore_ascii_case("data:"))
        })
        .ok_or_else(|| "not a data URI".to_string())?;
    let comma = rest
        .find(',')
        .ok_or_else(|| "data URI has no ',' before its data".to_string())?;
    let (header, payload) = (&rest[..comma], &rest[comma + 1..]);
    let (media, is_b64) = match header
        .len()
        .checked_sub(7)
        .and_then(|k| Some((header.get(..k)?, header.get(k..)?)))
    {
        Some((m, tail)) if tail.eq_ignore_ascii_case(";base64") => (m, true),
        _ => (header, false),
    };
    let data = if is_b64 {
        base64_decode(payload)?
    } else {
        percent_decode(payload)
    };
    Ok((media.to_string(), data))
}

/// Decodes `data:[<media type>][;base64],<data>`; the media type must be one glTF allows.
pub(super) fn decode_data_uri(uri: &str) -> Result<Vec<u8>, String> {
    let (media, data) = split_data_uri(uri)?;
    let ok = ["application/octet-stream", "application/gltf-buffer"]
        .iter()
        .any(|m| media.eq_ignore_ascii_case(m));
    if !ok {
        return Err(format!(
            "data URI media type {} is not application/octet-stream or application/gltf-buffer",
            quoted(&media)
        ));
    }
    Ok(data)
}

/// What a URI in a glTF file (a buffer's or an image's) refers to. Every reader of the file's
/// references (the loader, the mesh reader, saving) takes them apart here, so they agree.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) enum Reference {
    /// A `data:` URI (any case).
    Data,
    /// A file: a relative path, percent-decoded, or a `file:` URI (for [`crate::io::files::Folders::resolve`]).
    File(String),
    /// A URI with another scheme (`http:`, …), which is never read.
    Other(String),
}

/// Takes a URI apart (see [`Reference`]); a malformed URI or percent escapes that are not UTF-8
/// are an error.
pub(super) fn reference(uri: &str) -> Result<Reference, String> {
    match uri_scheme(uri)? {
        Some(s) if s.eq_ignore_ascii_case("data") => Ok(Reference::Data),
        Some(s) if !s.eq_ignore_ascii_case("file") => Ok(Reference::Other(s.to_string())),
        _ => String::from_utf8(percent_decode(uri))
            .map(Reference::File)
            .map_err(|_| {
                format!(
                    "{} is not a valid URI (its escapes are not UTF-8)",
                    quoted(uri)
                )
            }),
    }
}
