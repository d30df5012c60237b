//! XML as every reader of ours takes it (URDF, SRDF, `package.xml`, COLLADA before it reaches
//! the mesh reader): a streaming bound on element depth checked before any parser sees the
//! text, then `roxmltree`'s document with errors in one line.
//!
//! The depth bound exists because readers that walk a tree recursively (ours or a
//! dependency's) overflow the stack on a file nested tens of thousands deep, which is a few
//! hundred kilobytes; no real robot, SRDF or mesh file comes near [`MAX_DEPTH`].

use roxmltree::{Document, Error, ParsingOptions};

/// The deepest element nesting read; deeper files are refused.
pub const MAX_DEPTH: usize = 256;

/// How many undeclared namespace prefixes are declared for a document before it is refused.
const MAX_PREFIX_FIXES: usize = 16;

/// Checks, in one pass and without building anything, that no element of `bytes` lies more
/// than [`MAX_DEPTH`] deep. Comments, CDATA, processing instructions, the DOCTYPE and quoted
/// attribute values are skipped as XML says; an `Err` says the bound and the line.
pub fn check_depth(bytes: &[u8]) -> Result<(), String> {
    let n = bytes.len();
    let mut i = 0;
    let mut depth = 0usize;
    while let Some(off) = bytes[i..].iter().position(|&b| b == b'<') {
        let s = i + off;
        let rest = &bytes[s + 1..];
        i = if rest.starts_with(b"!--") {
            find(bytes, s + 4, b"-->").map_or(n, |e| e + 3)
        } else if rest.starts_with(b"![CDATA[") {
            find(bytes, s + 9, b"]]>").map_or(n, |e| e + 3)
        } else if rest.starts_with(b"?") {
            find(bytes, s + 2, b"?>").map_or(n, |e| e + 2)
        } else if rest.starts_with(b"!") {
            skip_declaration(bytes, s + 2)
        } else {
            let (end, self_closing) = tag_end(bytes, s + 1);
            if rest.starts_with(b"/") {
                depth = depth.saturating_sub(1);
            } else if !self_closing {
                depth += 1;
                if depth > MAX_DEPTH {
                    let line = 1 + bytes[..s].iter().filter(|&&b| b == b'\n').count();
                    return Err(format!(
                        "its elements are nested more than {MAX_DEPTH} deep (line {line}); \
                         such files are refused"
                    ));
                }
            }
            end
        };
    }
    Ok(())
}

/// The index of the first `pat` at or after `from`.
fn find(bytes: &[u8], from: usize, pat: &[u8]) -> Option<usize> {
    if from >= bytes.len() {
        return None;
    }
    bytes[from..]
        .windows(pat.len())
        .position(|w| w == pat)
        .map(|p| from + p)
}

/// Past the end of a start or end tag whose name starts at `from`: the index after its `>`
/// (quoted attribute values may hold `>`), and whether it closes itself (`/>`).
fn tag_end(bytes: &[u8], from: usize) -> (usize, bool) {
    let mut quote = None;
    let mut last = 0u8;
    for (k, &c) in bytes.iter().enumerate().skip(from) {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == b'"' || c == b'\'' => quote = Some(c),
            None if c == b'>' => return (k + 1, last == b'/'),
            None => {}
        }
        if !c.is_ascii_whitespace() {
            last = c;
        }
    }
    (bytes.len(), false)
}

/// Past the end of a `<!…>` declaration (a DOCTYPE with its internal subset in brackets).
fn skip_declaration(bytes: &[u8], from: usize) -> usize {
    let mut quote = None;
    let mut brackets = 0usize;
    for (k, &c) in bytes.iter().enumerate().skip(from) {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None => match c {
                b'"' | b'\'' => quote = Some(c),
                b'[' => brackets += 1,
                b']' => brackets = brackets.saturating_sub(1),
                b'>' if brackets == 0 => return k + 1,
                _ => {}
            },
        }
    }
    bytes.len()
}

fn options() -> ParsingOptions {
    ParsingOptions {
        allow_dtd: false,
        ..ParsingOptions::default()
    }
}

/// Parses `text` (a byte-order mark already removed) after [`check_depth`], reading as other
/// XML tools do two things `roxmltree` alone refuses:
/// * blank lines before the `<?xml …?>` declaration (the declaration is moved first, the
///   lines kept after it, so line numbers stay true);
/// * namespace prefixes used but never declared (`<gazebo:plugin>`): they are declared on the
///   root element (one warning each in `warnings`). The prefix `xacro` is not: that is a xacro
///   file, refused by its reader.
///
/// `scratch` holds the text when it had to be changed. Errors are one line.
pub fn document<'a>(
    text: &'a str,
    scratch: &'a mut String,
    warnings: &mut Vec<String>,
) -> Result<Document<'a>, String> {
    check_depth(text.as_bytes())?;
    let mut owned = declaration_first(text);
    if owned.is_none() {
        match Document::parse_with_options(text, options()) {
            Ok(d) => return Ok(d),
            Err(e) if undeclared(&e).is_none() => return Err(message(&e)),
            Err(_) => {}
        }
    }
    let mut fixes = 0;
    loop {
        let t = owned.as_deref().unwrap_or(text);
        let err = match Document::parse_with_options(t, options()) {
            Ok(_) => break,
            Err(e) => e,
        };
        let Some(prefix) = undeclared(&err) else {
            return Err(message(&err));
        };
        fixes += 1;
        let fixed = (fixes <= MAX_PREFIX_FIXES)
            .then(|| declare_prefix(t, prefix))
            .flatten()
            .ok_or_else(|| message(&err))?;
        warnings.push(format!(
            "the namespace prefix '{}' is used but not declared; read as declared",
            prefix.escape_debug()
        ));
        owned = Some(fixed);
    }
    *scratch = owned.unwrap_or_default();
    let s: &'a String = scratch;
    Document::parse_with_options(s, options()).map_err(|e| message(&e))
}

/// The prefix of an undeclared-namespace error (not `xacro`).
fn undeclared(e: &Error) -> Option<&str> {
    match e {
        Error::UnknownNamespace(p, _) if p != "xacro" && !p.is_empty() => Some(p),
        _ => None,
    }
}

/// `roxmltree`'s error in one line.
pub fn message(e: &Error) -> String {
    e.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// `text` with its XML declaration moved before the blank lines that precede it, or `None`
/// when it needs no change.
fn declaration_first(text: &str) -> Option<String> {
    let body = text.trim_start();
    if body.len() == text.len() || !body.starts_with("<?xml") {
        return None;
    }
    let end = body.find("?>")? + 2;
    let mut s = String::with_capacity(text.len());
    s.push_str(&body[..end]);
    s.push_str(&text[..text.len() - body.len()]);
    s.push_str(&body[end..]);
    Some(s)
}

/// `text` with `xmlns:prefix` declared on its root element (after the root's name, on the same
/// line); `None` when no root start tag is found.
fn declare_prefix(text: &str, prefix: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut i = 0;
    loop {
        let s = i + bytes[i..].iter().position(|&b| b == b'<')?;
        let rest = &bytes[s + 1..];
        i = if rest.starts_with(b"!--") {
            find(bytes, s + 4, b"-->")? + 3
        } else if rest.starts_with(b"?") {
            find(bytes, s + 2, b"?>")? + 2
        } else if rest.starts_with(b"!") {
            skip_declaration(bytes, s + 2)
        } else {
            let name_end = s
                + 1
                + rest
                    .iter()
                    .position(|&b| b.is_ascii_whitespace() || b == b'>' || b == b'/')?;
            let decl = format!(" xmlns:{prefix}=\"urn:ik-playground:undeclared:{prefix}\"");
            let mut out = String::with_capacity(text.len() + decl.len());
            out.push_str(&text[..name_end]);
            out.push_str(&decl);
            out.push_str(&text[name_end..]);
            return Some(out);
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nested(depth: usize) -> String {
        format!(
            "<a>{}{}</a>",
            "<b x='>'>".repeat(depth - 1),
            "</b>".repeat(depth - 1)
        )
    }

    #[test]
    fn depth_is_bounded_in_one_pass() {
        assert!(check_depth(nested(MAX_DEPTH).as_bytes()).is_ok());
        let e = check_depth(nested(MAX_DEPTH + 1).as_bytes()).unwrap_err();
        assert!(e.contains("nested more than 256 deep (line 1)"), "{e}");
        // self-closing tags, comments, CDATA and declarations do not nest
        let flat = format!(
            "<?xml version='1.0'?><!DOCTYPE r [<!ENTITY e '<x>'>]><r>{}<!-- <a><a> --><![CDATA[<a>]]></r>",
            "<e a='1' />".repeat(10_000)
        );
        assert!(check_depth(flat.as_bytes()).is_ok());
        // 20 000 levels: refused, quickly and without recursion
        assert!(check_depth("<a>".repeat(20_000).as_bytes()).is_err());
    }

    #[test]
    fn blank_lines_before_the_declaration_and_undeclared_prefixes_are_read() {
        let mut w = Vec::new();
        let mut s = String::new();
        let text =
            "\n\n<?xml version=\"1.0\"?>\n<robot name=\"r\"><gazebo:plugin/>\n<link/></robot>";
        let d = document(text, &mut s, &mut w).unwrap();
        let link = d.descendants().find(|n| n.has_tag_name("link")).unwrap();
        assert_eq!(d.text_pos_at(link.range().start).row, 5);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("'gazebo'"));
        let mut s = String::new();
        assert!(document("<robot><xacro:m/></robot>", &mut s, &mut w)
            .unwrap_err()
            .contains("xacro"));
        let mut s = String::new();
        assert!(document("<robot>", &mut s, &mut w).is_err());
    }
}
