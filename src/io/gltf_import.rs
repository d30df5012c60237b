//! glTF 2.0 rig import: `.gltf` (embedded data URIs or external buffers), `.glb` and `.vrm`
//! (a GLB container) into a [`Rig`].
//!
//! # What becomes the rig
//!
//! * The **scene** is the file's `scene`, else scene 0, else (no scenes at all) every root node.
//! * With skins in that scene, the rig is every joint of every such skin (a joint shared by two
//!   skins appears once) plus every ancestor of a joint, so that nodes above the skeleton keep
//!   their transforms. Skins whose joints lie outside the loaded scene are skipped with a warning.
//! * Without skins in the scene, the rig is the scene's whole node hierarchy.
//! * **Order**: parents before children. When the selected nodes, taken in the order of the glTF
//!   `nodes` array, already list every parent before its children, that order is kept (it is the
//!   DOF order of `ik-bench/1`); otherwise the joints follow a depth-first pre-order walk from the
//!   scene roots.
//! * **Names**: the node name, or `node<index>` for unnamed nodes. A name already taken by an
//!   earlier joint becomes `name#<node index>` (with more `#` until unique), with a warning.
//! * **Kinds** come from `node.extras.ik` (see [`parse_ik_extras`]). Without it, skin joints are
//!   ball joints whose twist axis is the bone direction ([`Rig::bone_direction`]: the first
//!   child's rest translation scaled by the joint's own scale, +Y for leaves), and every other
//!   node is fixed.
//! * `matrix` nodes are decomposed into TRS.
//!
//! # What is checked
//!
//! The loader parses the JSON itself (it does not use `gltf-json`'s deserializer, which rejects
//! some valid files — integers written as `1.0`, scenes without `nodes` — and reads transforms
//! as `f32`; here they are read as `f64`). It rejects, with a one-line [`LoadError`] naming the
//! object:
//!
//! * containers: truncated or oversized GLB headers and chunks, bad magic or version,
//!   unaligned chunks, a first chunk that is not JSON, duplicate or misplaced chunks, an empty
//!   JSON chunk; a byte order mark; JSON syntax errors; a top level that is not an object;
//!   a missing `asset` or an `asset.version` that is not 2.x;
//! * buffers: missing or zero `byteLength`; malformed URIs and data URIs (media type, base64,
//!   percent escapes); external files that are missing or shorter than `byteLength` (they are read
//!   relative to the `.gltf`'s folder, and never more than `byteLength` bytes); a GLB buffer 0
//!   without a BIN chunk or with a BIN chunk shorter than `byteLength`;
//! * buffer views: unresolved buffers, ranges outside the buffer, zero length, `byteStride`
//!   outside 4..=252, not a multiple of 4, larger than the view, or on an index buffer;
//! * accessors: unresolved views, `byteOffset` without a view, misaligned offsets (component
//!   size; 4 bytes for matrices), strides smaller than an element, elements running past the
//!   view, `normalized` on float or 32-bit types, sparse counts out of range, sparse views with
//!   a stride, sparse ranges outside their views, and (when read) sparse indices that are not
//!   strictly increasing or out of range;
//! * meshes: unresolved accessors, `JOINTS_n` without `WEIGHTS_n` (and vice versa), joint and
//!   weight accessors of the wrong format, primitives with different morph target counts, and,
//!   for every mesh instanced with a skin, joint indices outside the skin;
//! * nodes: unresolved children, meshes, skins and cameras; a node with two parents, that lists
//!   itself or lies on a cycle; `matrix` together with TRS; a matrix that is not affine, has a
//!   zero axis or shear; non-unit rotations; non-finite or out-of-`f32`-range values; a skin or
//!   morph weights without a mesh, a skin on a mesh whose primitives lack `JOINTS_0`/`WEIGHTS_0`,
//!   weights that do not match the morph target count;
//! * scenes: unresolved nodes and default scene, scene nodes that are not roots;
//! * skins: empty, unresolved or duplicate joints; joints without a common root; a `skeleton`
//!   that is not an ancestor of every joint; inverse bind matrices that are not `MAT4`/`FLOAT`,
//!   that have fewer elements than joints, whose view has a `byteStride`, or that are non-finite
//!   or not affine; a skinned node in a scene that does not contain the skin's joints;
//! * empty arrays in the collections and lists a rig is made from (`accessors`, `buffers`,
//!   `bufferViews`, `meshes`, `nodes`, `scenes`, `skins`, `children`, `joints`, scene `nodes`);
//! * bad `extras.ik` on a rig joint.
//!
//! Problems in data a rig does not need (images, materials, textures, animations, unknown
//! accessor types, buffers behind non-relative URIs such as `http:`) are reported as warnings.
//! Nothing is allocated from a declared size alone, and no walk over the hierarchy recurses,
//! so hostile files neither exhaust memory nor the stack.

use std::collections::HashSet;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use glam::{DMat3, DMat4, DQuat, DVec3};
use serde_json::{Map, Value};

use super::files::{self, FileRef, Folders};
use crate::ik::{Hints, Role};
use crate::kinematics::{BallLimits, Joint, JointKind, Limits, Rig, Trs};

/// A rig loaded from a glTF file, with its skins.
#[derive(Clone, Debug)]
pub struct RigFile {
    /// The file's path (or the label given to [`load_rig_from_slice`]).
    pub path: PathBuf,
    pub rig: Rig,
    /// The skins of the loaded scene, in file order.
    pub skins: Vec<Skin>,
    /// The loaded scene's index; `None` when the file has no scenes.
    pub scene: Option<usize>,
    /// Everything that was odd but not fatal, one line each.
    pub warnings: Vec<String>,
    /// For each glTF node, its rig joint (`None` for nodes not in the rig).
    pub joint_of_node: Vec<Option<usize>>,
    /// The pose the file was saved in, for files ik-playground saved posed (their nodes hold
    /// the posed transforms and `extras.ik.rest` the rest ones); `None` otherwise.
    pub pose: Option<Vec<f64>>,
    /// Where the file's references resolve, and what they may reach (`None`: bytes without a
    /// folder, such as a built-in rig).
    pub folders: Option<Folders>,
    /// Every file the rig was read from or refers to: the file itself (when loaded from a
    /// path), its external buffers and its external images. Outputs are checked against them.
    pub inputs: Vec<FileRef>,
    /// What the file says about its joints beyond their kinds: bone tips (`extras.ik.tip`, end
    /// nodes; the skinned mesh's, once [`super::mesh::add_body_hints`] has read it), and the
    /// joints a VRM humanoid names.
    pub hints: Hints,
}

/// A glTF skin in terms of rig joints.
#[derive(Clone, Debug, PartialEq)]
pub struct Skin {
    /// The skin's name, or `skin<index>`.
    pub name: String,
    /// Index of the skin in the file's `skins` array.
    pub source_skin: usize,
    /// Rig joint indices, in the skin's order (the order `JOINTS_n` attributes index).
    pub joints: Vec<usize>,
    /// One per joint (identity when the file gives none).
    pub inverse_bind_matrices: Vec<DMat4>,
    /// The rig joint of the skin's `skeleton` node, when given.
    pub skeleton: Option<usize>,
}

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

    fn new(label: &str, kind: LoadErrorKind) -> Self {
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

/// A rig file together with the glTF document and its buffers, for code that goes on to read
/// meshes (skinning) with the `gltf` crate.
#[derive(Debug)]
pub struct GltfAsset {
    pub rig_file: RigFile,
    /// The document, accepted by both this loader's checks and the `gltf` crate's validation.
    pub document: gltf::Document,
    /// One entry per glTF buffer; empty for buffers whose data is not available (a placeholder
    /// buffer without `uri`, or a non-relative URI).
    pub buffers: Vec<Vec<u8>>,
}

type R<T> = Result<T, LoadErrorKind>;

fn bad(msg: impl Into<String>) -> LoadErrorKind {
    LoadErrorKind::Invalid(msg.into())
}

fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// `'name'`, escaped so that it stays on one line.
fn quoted(name: &str) -> String {
    format!("'{}'", name.escape_debug())
}

/// `node 3 ('Hips')`, or `node 3` when unnamed.
fn labelled(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{kind} {index} ({})", quoted(n)),
        None => format!("{kind} {index}"),
    }
}

fn plural(noun: &str) -> String {
    if noun.ends_with('h') {
        format!("{noun}es")
    } else {
        format!("{noun}s")
    }
}

fn is_glb_label(label: &str) -> bool {
    let l = label.to_ascii_lowercase();
    l.ends_with(".glb") || l.ends_with(".vrm")
}

// ---------------------------------------------------------------------------------------------
// Public entry points

/// Loads a rig from a `.gltf`, `.glb` or `.vrm` file; external buffers are read from the file's
/// folder (see [`crate::io::files`] for the rules).
pub fn load_rig(path: &Path) -> Result<RigFile, LoadError> {
    load_rig_allowing(path, &[])
}

/// Like [`load_rig`], with `allowed` folders that the file's references may reach besides its
/// own (`--allow-dir`).
pub fn load_rig_allowing(path: &Path, allowed: &[PathBuf]) -> Result<RigFile, LoadError> {
    let (input, folders, label) = read_input(path, allowed)?;
    let mut rf = load_rig_from_slice(&input.bytes, Some(&folders), &label)?;
    rf.path = path.to_path_buf();
    rf.inputs
        .insert(0, input.file.described("the file the rig came from"));
    Ok(rf)
}

/// Loads a rig from the bytes of a glTF or GLB file. `folders` is where external buffer URIs
/// are resolved, and what they may reach (without it, a file with external buffers is an
/// error); `label` starts every error message and becomes [`RigFile::path`].
pub fn load_rig_from_slice(
    bytes: &[u8],
    folders: Option<&Folders>,
    label: &str,
) -> Result<RigFile, LoadError> {
    guarded(label, || {
        load_core(bytes, folders, label).map(|(rf, _, _)| rf)
    })
}

/// Like [`load_rig`], and also hands back the `gltf::Document` and the buffer data.
///
/// Stricter than [`load_rig`]: the `gltf` crate must accept the document too (its validation,
/// less its complaint about accessors without a buffer view, which glTF allows).
pub fn load_gltf(path: &Path) -> Result<GltfAsset, LoadError> {
    load_gltf_allowing(path, &[])
}

/// Like [`load_gltf`], with `allowed` folders besides the file's own.
pub fn load_gltf_allowing(path: &Path, allowed: &[PathBuf]) -> Result<GltfAsset, LoadError> {
    let (input, folders, label) = read_input(path, allowed)?;
    let mut asset = load_gltf_from_slice(&input.bytes, Some(&folders), &label)?;
    asset.rig_file.path = path.to_path_buf();
    asset
        .rig_file
        .inputs
        .insert(0, input.file.described("the file the rig came from"));
    Ok(asset)
}

/// Like [`load_rig_from_slice`], and also hands back the `gltf::Document` and buffers.
pub fn load_gltf_from_slice(
    bytes: &[u8],
    folders: Option<&Folders>,
    label: &str,
) -> Result<GltfAsset, LoadError> {
    guarded(label, || {
        let (rig_file, json, buffers) = load_core(bytes, folders, label)?;
        let document = gltf_document(json)?;
        Ok(GltfAsset {
            rig_file,
            document,
            buffers,
        })
    })
}

/// The bytes of a rig file (checked as [`files::read`] does), or the load error that says why
/// they cannot be read.
pub fn read_file(path: &Path) -> Result<files::ReadFile, LoadError> {
    files::read(path, files::Kind::Rig).map_err(|e| LoadError::file(&path.display().to_string(), e))
}

fn read_input(
    path: &Path,
    allowed: &[PathBuf],
) -> Result<(files::ReadFile, Folders, String), LoadError> {
    let label = path.display().to_string();
    let input = read_file(path)?;
    Ok((input, Folders::beside(path, allowed), label))
}

/// Runs `f`, turning an error or (as a last line of defence) a panic into a [`LoadError`].
fn guarded<T>(label: &str, f: impl FnOnce() -> R<T>) -> Result<T, LoadError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(kind)) => Err(LoadError::new(label, kind)),
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(LoadError::new(
                label,
                LoadErrorKind::Internal(format!("panic while loading: {msg}")),
            ))
        }
    }
}

fn gltf_document(json: &[u8]) -> R<gltf::Document> {
    use gltf::json::validation::{Error as VError, Validate};
    let root: gltf::json::Root = gltf::json::deserialize::from_slice(json)
        .map_err(|e| bad(format!("the gltf crate cannot read this document: {e}")))?;
    let mut errors = Vec::new();
    root.validate(&root, gltf::json::Path::new, &mut |path, error| {
        let p = path().to_string();
        // glTF allows accessors without a buffer view (all zeros); gltf-json calls it missing.
        let allowed =
            error == VError::Missing && p.starts_with("accessors[") && p.ends_with("].bufferView");
        if !allowed {
            errors.push(format!("{p}: {error:?}"));
        }
    });
    if !errors.is_empty() {
        return Err(bad(format!(
            "the gltf crate rejects this document: {}",
            errors.join("; ")
        )));
    }
    Ok(gltf::Document::from_json_without_validation(root))
}

/// The rig, the JSON text and every buffer's data of a glTF or GLB file (for saving it back).
pub(crate) fn load_parts<'b>(
    bytes: &'b [u8],
    folders: Option<&Folders>,
    label: &str,
) -> Result<Loaded<'b>, LoadError> {
    guarded(label, || load_core(bytes, folders, label))
}

/// A rig file, the JSON it came from and the buffers' data.
type Loaded<'b> = (RigFile, &'b [u8], Vec<Vec<u8>>);

fn load_core<'b>(bytes: &'b [u8], folders: Option<&Folders>, label: &str) -> R<Loaded<'b>> {
    let mut warnings = Vec::new();
    let container = split_container(bytes, label, &mut warnings)?;
    let root = parse_json(container.json, &mut warnings)?;
    let doc = Parsed::parse(&root, &container, folders, warnings)?;
    let (mut rig_file, buffers) = doc.into_rig_file(label)?;
    rig_file.hints.named = vrm_roles(&root, &rig_file.joint_of_node);
    Ok((rig_file, container.json, buffers))
}

/// The joints a VRM humanoid names for the default goals' roles (VRM 0.x:
/// `extensions.VRM.humanoid.humanBones[] {bone, node}`; VRM 1.0:
/// `extensions.VRMC_vrm.humanoid.humanBones {bone: {node}}`). Anything malformed is ignored.
fn vrm_roles(root: &Value, joint_of_node: &[Option<usize>]) -> Vec<(Role, usize)> {
    let role = |bone: &str| match bone {
        "leftHand" => Some(Role::HandLeft),
        "rightHand" => Some(Role::HandRight),
        "leftFoot" => Some(Role::FootLeft),
        "rightFoot" => Some(Role::FootRight),
        "head" => Some(Role::Head),
        _ => None,
    };
    let joint = |node: Option<&Value>| {
        node.and_then(Value::as_u64)
            .and_then(|n| usize::try_from(n).ok())
            .and_then(|n| joint_of_node.get(n).copied().flatten())
    };
    let ext = root.get("extensions");
    let mut out = Vec::new();
    if let Some(Value::Array(bones)) = ext
        .and_then(|e| e.get("VRM"))
        .and_then(|v| v.get("humanoid"))
        .and_then(|h| h.get("humanBones"))
    {
        for b in bones {
            if let (Some(r), Some(j)) = (
                b.get("bone").and_then(Value::as_str).and_then(role),
                joint(b.get("node")),
            ) {
                out.push((r, j));
            }
        }
    }
    if let Some(Value::Object(bones)) = ext
        .and_then(|e| e.get("VRMC_vrm"))
        .and_then(|v| v.get("humanoid"))
        .and_then(|h| h.get("humanBones"))
    {
        for (name, b) in bones {
            if let (Some(r), Some(j)) = (role(name), joint(b.get("node"))) {
                out.push((r, j));
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Container (GLB) and JSON

struct Container<'b> {
    json: &'b [u8],
    bin: Option<&'b [u8]>,
    is_glb: bool,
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

fn split_container<'b>(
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
    let mut pos = 12usize;
    let mut json: Option<&[u8]> = None;
    let mut bin: Option<&[u8]> = None;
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
        let body = &bytes[start..start + clen];
        match ctype {
            b"JSON" => {
                if n == 0 {
                    json = Some(body);
                } else {
                    return Err(cerr(format!(
                        "chunk {n} is a second JSON chunk (only the first chunk may be JSON)"
                    )));
                }
            }
            b"BIN\0" => {
                if n == 0 {
                    return Err(cerr("the first chunk must be JSON, not BIN".into()));
                } else if bin.is_some() {
                    return Err(cerr(format!("chunk {n} is a second BIN chunk")));
                } else if n != 1 {
                    return Err(cerr(format!(
                        "chunk {n} is a BIN chunk, which must directly follow the JSON chunk"
                    )));
                }
                bin = Some(body);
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
        pos = start + clen;
        n += 1;
    }
    let json = json.ok_or_else(|| cerr("no JSON chunk".into()))?;
    if json.is_empty() {
        return Err(cerr("the JSON chunk is empty".into()));
    }
    Ok(Container {
        json,
        bin,
        is_glb: true,
    })
}

fn parse_json(json: &[u8], warnings: &mut Vec<String>) -> R<Value> {
    if json.starts_with(&[0xEF, 0xBB, 0xBF]) {
        return Err(LoadErrorKind::Json(
            "the JSON starts with a UTF-8 byte order mark, which glTF forbids".into(),
        ));
    }
    let mut end = json.len();
    while end > 0 && json[end - 1] == 0 {
        end -= 1;
    }
    if end < json.len() {
        warnings.push("JSON is padded with NUL bytes instead of spaces".into());
    }
    let json = &json[..end];
    if json.iter().all(u8::is_ascii_whitespace) {
        return Err(LoadErrorKind::Json("the document is empty".into()));
    }
    // counted before parsing: every value costs memory once parsed
    let values = json_values(json);
    if values > MAX_JSON_VALUES {
        return Err(LoadErrorKind::Json(format!(
            "the document has more than {MAX_JSON_VALUES} JSON values (about {values}), the most \
             a rig file may have"
        )));
    }
    let v: Value = serde_json::from_slice(json).map_err(|e| LoadErrorKind::Json(e.to_string()))?;
    if !v.is_object() {
        return Err(bad(format!(
            "the top level of the document is {}, not an object",
            kind_name(&v)
        )));
    }
    Ok(v)
}

/// The most JSON values (objects, arrays, strings, numbers, …) a glTF document may have: about
/// 400 MB once parsed.
pub const MAX_JSON_VALUES: usize = 4_000_000;

/// The most nodes a glTF document may have.
pub const MAX_NODES: usize = 100_000;

/// About how many values a JSON text holds (one per `,`, `:`, `[` and `{` outside strings, so
/// a little more than there are), without parsing it.
fn json_values(json: &[u8]) -> usize {
    let (mut n, mut in_string, mut escaped) = (1usize, false, false);
    for &b in json {
        if in_string {
            if escaped {
                escaped = false;
            } else if b == b'\\' {
                escaped = true;
            } else if b == b'"' {
                in_string = false;
            }
        } else {
            match b {
                b'"' => in_string = true,
                b',' | b':' | b'[' | b'{' => n += 1,
                _ => {}
            }
        }
    }
    n
}

// ---------------------------------------------------------------------------------------------
// Typed access to JSON objects

fn kind_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// A non-negative integer, also when written as `1.0` or `1e0`.
fn as_uint(v: &Value) -> Option<u64> {
    if let Some(u) = v.as_u64() {
        return Some(u);
    }
    let f = v.as_f64()?;
    (f >= 0.0 && f.fract() == 0.0 && f <= 9_007_199_254_740_992.0).then_some(f as u64)
}

struct Obj<'v> {
    map: &'v Map<String, Value>,
    what: String,
}

impl<'v> Obj<'v> {
    fn get(&self, key: &str) -> Option<&'v Value> {
        self.map.get(key)
    }

    fn type_err(&self, key: &str, want: &str, got: &Value) -> LoadErrorKind {
        bad(format!(
            "{}: {key} must be {want}, not {}",
            self.what,
            kind_name(got)
        ))
    }

    fn uint(&self, key: &str) -> R<Option<u64>> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => as_uint(v)
                .map(Some)
                .ok_or_else(|| self.type_err(key, "a non-negative integer", v)),
        }
    }

    fn req_uint(&self, key: &str) -> R<u64> {
        self.uint(key)?
            .ok_or_else(|| bad(format!("{}: {key} is missing", self.what)))
    }

    fn check_index(&self, key: &str, i: u64, len: usize, target: &str) -> R<usize> {
        match usize::try_from(i) {
            Ok(i) if i < len => Ok(i),
            _ => Err(bad(format!(
                "{}: {key} refers to {target} {i}, but the file has {len} {}",
                self.what,
                plural(target)
            ))),
        }
    }

    fn index(&self, key: &str, len: usize, target: &str) -> R<Option<usize>> {
        match self.uint(key)? {
            None => Ok(None),
            Some(i) => self.check_index(key, i, len, target).map(Some),
        }
    }

    fn req_index(&self, key: &str, len: usize, target: &str) -> R<usize> {
        self.index(key, len, target)?
            .ok_or_else(|| bad(format!("{}: {key} is missing", self.what)))
    }

    fn boolean(&self, key: &str) -> R<Option<bool>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Bool(b)) => Ok(Some(*b)),
            Some(v) => Err(self.type_err(key, "a boolean", v)),
        }
    }

    fn string(&self, key: &str) -> R<Option<&'v str>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.as_str())),
            Some(v) => Err(self.type_err(key, "a string", v)),
        }
    }

    fn object(&self, key: &str) -> R<Option<Obj<'v>>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Object(m)) => Ok(Some(Obj {
                map: m,
                what: format!("{}, {key}", self.what),
            })),
            Some(v) => Err(self.type_err(key, "an object", v)),
        }
    }

    fn array(&self, key: &str) -> R<Option<&'v Vec<Value>>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Array(a)) => {
                if a.is_empty() {
                    Err(bad(format!("{}: {key} is an empty array", self.what)))
                } else {
                    Ok(Some(a))
                }
            }
            Some(v) => Err(self.type_err(key, "an array", v)),
        }
    }

    /// An array of exactly `N` finite numbers within the `f32` range.
    fn numbers<const N: usize>(&self, key: &str) -> R<Option<[f64; N]>> {
        let Some(v) = self.get(key) else {
            return Ok(None);
        };
        let arr = match v.as_array() {
            Some(a) if a.len() == N => a,
            _ => {
                return Err(bad(format!(
                    "{}: {key} must be an array of {N} numbers",
                    self.what
                )))
            }
        };
        let mut out = [0.0; N];
        for (k, x) in arr.iter().enumerate() {
            let f = x.as_f64().ok_or_else(|| {
                bad(format!(
                    "{}: {key}[{k}] is {}, not a number",
                    self.what,
                    kind_name(x)
                ))
            })?;
            if !f.is_finite() || f.abs() > f64::from(f32::MAX) {
                return Err(bad(format!(
                    "{}: {key}[{k}] = {f:e} is not a finite float32 value",
                    self.what
                )));
            }
            out[k] = f;
        }
        Ok(Some(out))
    }

    /// A non-empty list of distinct indices into a collection of `len`.
    fn index_list(&self, key: &str, len: usize, target: &str) -> R<Option<Vec<usize>>> {
        let Some(arr) = self.array(key)? else {
            return Ok(None);
        };
        let mut out = Vec::with_capacity(arr.len());
        let mut seen = HashSet::with_capacity(arr.len());
        for (k, v) in arr.iter().enumerate() {
            let key_k = format!("{key}[{k}]");
            let i = as_uint(v).ok_or_else(|| self.type_err(&key_k, "an index", v))?;
            let i = self.check_index(&key_k, i, len, target)?;
            if !seen.insert(i) {
                return Err(bad(format!(
                    "{}: {key} lists {target} {i} twice",
                    self.what
                )));
            }
            out.push(i);
        }
        Ok(Some(out))
    }
}

/// The objects of a top-level collection; absent = empty. `core` collections (what a rig is
/// made of) must be non-empty arrays of objects; for the others a problem is only a warning.
fn collection<'v>(
    root: &'v Map<String, Value>,
    key: &str,
    singular: &str,
    core: bool,
    warnings: &mut Vec<String>,
) -> R<Vec<Obj<'v>>> {
    let Some(v) = root.get(key) else {
        return Ok(Vec::new());
    };
    let problem = |m: String, warnings: &mut Vec<String>| -> R<Vec<Obj<'v>>> {
        if core {
            Err(bad(m))
        } else {
            warnings.push(format!("{m}; ignored"));
            Ok(Vec::new())
        }
    };
    let Some(arr) = v.as_array() else {
        return problem(
            format!("{key} must be an array, not {}", kind_name(v)),
            warnings,
        );
    };
    if arr.is_empty() {
        return problem(format!("{key} is an empty array"), warnings);
    }
    let mut out = Vec::with_capacity(arr.len());
    for (i, item) in arr.iter().enumerate() {
        match item {
            Value::Object(m) => {
                let name = m.get("name").and_then(Value::as_str);
                out.push(Obj {
                    map: m,
                    what: labelled(singular, i, name),
                });
            }
            other => {
                return problem(
                    format!("{singular} {i} must be an object, not {}", kind_name(other)),
                    warnings,
                )
            }
        }
    }
    Ok(out)
}

fn check_name(o: &Obj<'_>) -> R<()> {
    o.string("name").map(|_| ())
}

// ---------------------------------------------------------------------------------------------
// URIs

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
pub(crate) fn split_data_uri(uri: &str) -> Result<(String, Vec<u8>), String> {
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
fn decode_data_uri(uri: &str) -> Result<Vec<u8>, String> {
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
pub(crate) enum Reference {
    /// A `data:` URI (any case).
    Data,
    /// A file: a relative path, percent-decoded, or a `file:` URI (for [`Folders::resolve`]).
    File(String),
    /// A URI with another scheme (`http:`, …), which is never read.
    Other(String),
}

/// Takes a URI apart (see [`Reference`]); a malformed URI or percent escapes that are not UTF-8
/// are an error.
pub(crate) fn reference(uri: &str) -> Result<Reference, String> {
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

// ---------------------------------------------------------------------------------------------
// Parsed document

struct BufferInfo {
    byte_length: u64,
    /// `None` when the data is not available (placeholder or non-relative URI).
    data: Option<Vec<u8>>,
    unavailable: String,
}

struct ViewInfo {
    buffer: usize,
    offset: u64,
    length: u64,
    stride: Option<u64>,
}

#[derive(Clone, Copy, Debug)]
struct Layout {
    comp_type: u64,
    comp_size: u64,
    rows: u64,
    cols: u64,
}

impl Layout {
    fn new(comp_type: u64, ty: &str) -> Option<Layout> {
        let comp_size = match comp_type {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            5125 | 5126 => 4,
            _ => return None,
        };
        let (rows, cols) = match ty {
            "SCALAR" => (1, 1),
            "VEC2" => (2, 1),
            "VEC3" => (3, 1),
            "VEC4" => (4, 1),
            "MAT2" => (2, 2),
            "MAT3" => (3, 3),
            "MAT4" => (4, 4),
            _ => return None,
        };
        Some(Layout {
            comp_type,
            comp_size,
            rows,
            cols,
        })
    }
    fn comps(&self) -> u64 {
        self.rows * self.cols
    }
    fn is_matrix(&self) -> bool {
        self.cols > 1
    }
    /// Bytes between matrix columns (columns start on 4-byte boundaries).
    fn col_stride(&self) -> u64 {
        let c = self.rows * self.comp_size;
        if self.is_matrix() {
            c.div_ceil(4) * 4
        } else {
            c
        }
    }
    fn elem_size(&self) -> u64 {
        self.col_stride() * self.cols
    }
    /// Bytes the last element occupies (without the padding after its last column).
    fn last_elem_len(&self) -> u64 {
        (self.cols - 1) * self.col_stride() + self.rows * self.comp_size
    }
}

struct SparseInfo {
    count: u64,
    idx_view: usize,
    idx_offset: u64,
    idx_type: u64,
    val_view: usize,
    val_offset: u64,
}

struct AccessorInfo {
    layout: Option<Layout>,
    type_desc: String,
    normalized: bool,
    view: Option<usize>,
    offset: u64,
    count: u64,
    sparse: Option<SparseInfo>,
}

struct PrimInfo {
    attributes: Vec<(String, usize)>,
}

impl PrimInfo {
    fn has(&self, name: &str) -> bool {
        self.attributes.iter().any(|(n, _)| n == name)
    }
}

struct MeshInfo {
    prims: Vec<PrimInfo>,
    targets: usize,
}

struct NodeInfo<'v> {
    name: Option<&'v str>,
    children: Vec<usize>,
    rest: Trs,
    mesh: Option<usize>,
    skin: Option<usize>,
    extras: Option<&'v Value>,
}

struct SkinInfo {
    name: Option<String>,
    joints: Vec<usize>,
    ibm: Option<usize>,
    skeleton: Option<usize>,
}

struct Parsed<'v> {
    warnings: Vec<String>,
    /// The external files read or referred to (buffers, images).
    inputs: Vec<FileRef>,
    folders: Option<Folders>,
    /// Bytes of external buffer files read so far (see [`files::MAX_EXTERNAL_BUFFERS`]).
    external_bytes: u64,
    buffers: Vec<BufferInfo>,
    views: Vec<ViewInfo>,
    accessors: Vec<AccessorInfo>,
    meshes: Vec<MeshInfo>,
    nodes: Vec<NodeInfo<'v>>,
    parent: Vec<Option<usize>>,
    root_of: Vec<usize>,
    /// Pre/post order numbers of a walk over the forest, for O(1) ancestor tests.
    tin: Vec<usize>,
    tout: Vec<usize>,
    scenes: Vec<Vec<usize>>,
    scene: Option<usize>,
    skins: Vec<SkinInfo>,
}

const UNIT_TOLERANCE: f64 = 1e-5;

impl<'v> Parsed<'v> {
    fn node_label(&self, i: usize) -> String {
        labelled("node", i, self.nodes[i].name)
    }

    fn skin_label(&self, k: usize) -> String {
        labelled("skin", k, self.skins[k].name.as_deref())
    }

    fn is_ancestor_or_self(&self, a: usize, n: usize) -> bool {
        self.tin[a] <= self.tin[n] && self.tout[n] <= self.tout[a]
    }

    fn parse(
        root_value: &'v Value,
        container: &Container<'_>,
        folders: Option<&Folders>,
        mut warnings: Vec<String>,
    ) -> R<Parsed<'v>> {
        let root = root_value
            .as_object()
            .ok_or_else(|| bad("the top level is not an object"))?;
        check_asset(root, &mut warnings)?;
        check_extensions(root, &mut warnings)?;

        let w = &mut warnings;
        let buffer_objs = collection(root, "buffers", "buffer", true, w)?;
        let view_objs = collection(root, "bufferViews", "bufferView", true, w)?;
        let accessor_objs = collection(root, "accessors", "accessor", true, w)?;
        let mesh_objs = collection(root, "meshes", "mesh", true, w)?;
        let node_objs = collection(root, "nodes", "node", true, w)?;
        if node_objs.len() > MAX_NODES {
            return Err(bad(format!(
                "the file has {} nodes, more than the {MAX_NODES} a rig file may have",
                node_objs.len()
            )));
        }
        let scene_objs = collection(root, "scenes", "scene", true, w)?;
        let skin_objs = collection(root, "skins", "skin", true, w)?;
        let camera_count = collection(root, "cameras", "camera", false, w)?.len();
        for (key, singular) in [
            ("animations", "animation"),
            ("images", "image"),
            ("materials", "material"),
            ("samplers", "sampler"),
            ("textures", "texture"),
        ] {
            collection(root, key, singular, false, w)?;
        }

        let mut doc = Parsed {
            warnings,
            inputs: Vec::new(),
            folders: folders.cloned(),
            external_bytes: 0,
            buffers: Vec::new(),
            views: Vec::new(),
            accessors: Vec::new(),
            meshes: Vec::new(),
            nodes: Vec::new(),
            parent: Vec::new(),
            root_of: Vec::new(),
            tin: Vec::new(),
            tout: Vec::new(),
            scenes: Vec::new(),
            scene: None,
            skins: Vec::new(),
        };
        doc.parse_buffers(&buffer_objs, container, folders)?;
        doc.note_images(root, folders);
        doc.parse_views(&view_objs)?;
        doc.parse_accessors(&accessor_objs)?;
        doc.parse_meshes(&mesh_objs)?;
        doc.parse_nodes(&node_objs, skin_objs.len(), camera_count)?;
        doc.build_hierarchy()?;
        let scene_key = Obj {
            map: root,
            what: "the top level".into(),
        };
        doc.parse_scenes(&scene_objs, &scene_key)?;
        doc.parse_skins(&skin_objs)?;
        doc.check_skin_scenes()?;
        doc.check_vertex_joints()?;
        Ok(doc)
    }

    // -- buffers ------------------------------------------------------------------------------

    fn parse_buffers(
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
    fn note_images(&mut self, root: &Map<String, Value>, folders: Option<&Folders>) {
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
    fn external_budget(&mut self, what: &str, path: &Path) -> R<()> {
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

    fn check_length(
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

    // -- buffer views ---------------------------------------------------------------------------

    fn parse_views(&mut self, objs: &[Obj<'_>]) -> R<()> {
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

    // -- accessors ------------------------------------------------------------------------------

    fn parse_accessors(&mut self, objs: &[Obj<'_>]) -> R<()> {
        for a in objs {
            check_name(a)?;
            let what = &a.what;
            let comp_type = a.req_uint("componentType")?;
            let ty = a
                .string("type")?
                .ok_or_else(|| bad(format!("{what}: type is missing")))?;
            let count = a.req_uint("count")?;
            if count == 0 {
                return Err(bad(format!("{what}: count must be at least 1")));
            }
            let layout = Layout::new(comp_type, ty);
            if layout.is_none() {
                self.warnings.push(format!(
                    "{what}: unknown type {} / componentType {comp_type}; it cannot be read",
                    quoted(ty)
                ));
            }
            let normalized = a.boolean("normalized")?.unwrap_or(false);
            if normalized && matches!(comp_type, 5125 | 5126) {
                return Err(bad(format!(
                    "{what}: normalized is only allowed for 8- and 16-bit integer components"
                )));
            }
            let view = a.index("bufferView", self.views.len(), "bufferView")?;
            let offset = a.uint("byteOffset")?;
            if offset.is_some() && view.is_none() {
                return Err(bad(format!(
                    "{what}: byteOffset is given without a bufferView"
                )));
            }
            let offset = offset.unwrap_or(0);
            if let (Some(v), Some(l)) = (view, layout) {
                let vi = &self.views[v];
                if offset % l.comp_size != 0 {
                    return Err(bad(format!(
                        "{what}: byteOffset {offset} is not a multiple of the component size {}",
                        l.comp_size
                    )));
                }
                if (vi.offset + offset) % l.comp_size != 0 {
                    return Err(bad(format!(
                        "{what}: total offset {} (bufferView {v} + accessor) is not a multiple of the component size {}",
                        vi.offset + offset,
                        l.comp_size
                    )));
                }
                if l.is_matrix() && offset % 4 != 0 {
                    return Err(bad(format!(
                        "{what}: byteOffset {offset} of a matrix accessor is not a multiple of 4"
                    )));
                }
                let stride = vi.stride.unwrap_or(l.elem_size());
                if stride < l.elem_size() {
                    return Err(bad(format!(
                        "{what}: byteStride {stride} of bufferView {v} is smaller than one element ({} bytes)",
                        l.elem_size()
                    )));
                }
                let need = u128::from(offset)
                    + u128::from(stride) * u128::from(count - 1)
                    + u128::from(l.last_elem_len());
                if need > u128::from(vi.length) {
                    return Err(bad(format!(
                        "{what}: {count} elements need {need} bytes of bufferView {v}, which has {}",
                        vi.length
                    )));
                }
            }
            let sparse = match a.object("sparse")? {
                None => None,
                Some(s) => Some(self.parse_sparse(&s, count, layout)?),
            };
            self.accessors.push(AccessorInfo {
                layout,
                type_desc: format!("{ty}/{comp_type}"),
                normalized,
                view,
                offset,
                count,
                sparse,
            });
        }
        Ok(())
    }

    fn parse_sparse(&self, s: &Obj<'_>, count: u64, layout: Option<Layout>) -> R<SparseInfo> {
        let what = &s.what;
        let scount = s.req_uint("count")?;
        if scount == 0 || scount > count {
            return Err(bad(format!(
                "{what}: count {scount} is outside 1..={count} (the accessor's count)"
            )));
        }
        let idx = s
            .object("indices")?
            .ok_or_else(|| bad(format!("{what}: indices is missing")))?;
        let val = s
            .object("values")?
            .ok_or_else(|| bad(format!("{what}: values is missing")))?;
        let idx_view = idx.req_index("bufferView", self.views.len(), "bufferView")?;
        let idx_offset = idx.uint("byteOffset")?.unwrap_or(0);
        let idx_type = idx.req_uint("componentType")?;
        let isz = match idx_type {
            5121 => 1,
            5123 => 2,
            5125 => 4,
            t => {
                return Err(bad(format!(
                    "{what}: indices componentType {t} is not 5121, 5123 or 5125"
                )))
            }
        };
        let val_view = val.req_index("bufferView", self.views.len(), "bufferView")?;
        let val_offset = val.uint("byteOffset")?.unwrap_or(0);
        let elem = layout.map(|l| (l.elem_size(), l.comp_size));
        for (part, v, off, sizes) in [
            ("indices", idx_view, idx_offset, Some((isz, isz))),
            ("values", val_view, val_offset, elem),
        ] {
            let vi = &self.views[v];
            if vi.stride.is_some() {
                return Err(bad(format!(
                    "{what}: {part} bufferView {v} must not have byteStride"
                )));
            }
            if let Some((esz, csz)) = sizes {
                if off % csz != 0 || (vi.offset + off) % csz != 0 {
                    return Err(bad(format!(
                        "{what}: {part} offset is not a multiple of the component size {csz}"
                    )));
                }
                let need = u128::from(off) + u128::from(esz) * u128::from(scount);
                if need > u128::from(vi.length) {
                    return Err(bad(format!(
                        "{what}: {part} need {need} bytes of bufferView {v}, which has {}",
                        vi.length
                    )));
                }
            }
        }
        Ok(SparseInfo {
            count: scount,
            idx_view,
            idx_offset,
            idx_type,
            val_view,
            val_offset,
        })
    }

    fn buffer_data(&self, view: usize, ctx: &str) -> R<(&[u8], u64)> {
        let vi = &self.views[view];
        let b = &self.buffers[vi.buffer];
        match &b.data {
            Some(d) => Ok((d.as_slice(), vi.offset)),
            None => Err(bad(format!(
                "{ctx}: the data is in buffer {}, which is not available ({})",
                vi.buffer, b.unavailable
            ))),
        }
    }

    fn view_available(&self, view: usize) -> bool {
        self.buffers[self.views[view].buffer].data.is_some()
    }

    /// The sparse overrides of accessor `a`: (element index, components), indices checked.
    fn read_sparse(&self, a: usize, ctx: &str) -> R<Vec<(u64, Vec<f64>)>> {
        let acc = &self.accessors[a];
        let Some(sp) = &acc.sparse else {
            return Ok(Vec::new());
        };
        let l = acc
            .layout
            .ok_or_else(|| bad(format!("{ctx}: accessor {a} has an unknown type")))?;
        let (idata, ibase) = self.buffer_data(sp.idx_view, ctx)?;
        let (vdata, vbase) = self.buffer_data(sp.val_view, ctx)?;
        let isz = match sp.idx_type {
            5121 => 1,
            5123 => 2,
            _ => 4,
        };
        let mut out = Vec::new();
        let mut prev: Option<u64> = None;
        for k in 0..sp.count {
            let pos = ibase + sp.idx_offset + k * isz;
            let idx = read_comp(idata, pos, sp.idx_type)
                .ok_or_else(|| bad(format!("{ctx}: sparse index {k} lies outside its buffer")))?
                as u64;
            if idx >= acc.count || prev.is_some_and(|p| idx <= p) {
                return Err(bad(format!(
                    "{ctx}: accessor {a}: sparse index {k} = {idx} is out of range or not increasing"
                )));
            }
            prev = Some(idx);
            let mut vals = Vec::with_capacity(l.comps() as usize);
            let ebase = vbase + sp.val_offset + k * l.elem_size();
            for c in 0..l.cols {
                for r in 0..l.rows {
                    let pos = ebase + c * l.col_stride() + r * l.comp_size;
                    vals.push(read_comp(vdata, pos, l.comp_type).ok_or_else(|| {
                        bad(format!("{ctx}: sparse value {k} lies outside its buffer"))
                    })?);
                }
            }
            out.push((idx, vals));
        }
        Ok(out)
    }

    /// The first `n` elements of accessor `a` (raw component values, column-major).
    fn read_elements(&self, a: usize, n: usize, ctx: &str) -> R<Vec<Vec<f64>>> {
        let acc = &self.accessors[a];
        let l = acc
            .layout
            .ok_or_else(|| bad(format!("{ctx}: accessor {a} has an unknown type")))?;
        let n = n.min(usize::try_from(acc.count).unwrap_or(usize::MAX));
        let comps = l.comps() as usize;
        let mut out = vec![vec![0.0; comps]; n];
        if let Some(v) = acc.view {
            let (data, vbase) = self.buffer_data(v, ctx)?;
            let stride = self.views[v].stride.unwrap_or(l.elem_size());
            for (e, elem) in out.iter_mut().enumerate() {
                let ebase = vbase + acc.offset + e as u64 * stride;
                for c in 0..l.cols {
                    for r in 0..l.rows {
                        let pos = ebase + c * l.col_stride() + r * l.comp_size;
                        elem[(c * l.rows + r) as usize] = read_comp(data, pos, l.comp_type)
                            .ok_or_else(|| {
                                bad(format!("{ctx}: element {e} lies outside its buffer"))
                            })?;
                    }
                }
            }
        }
        for (idx, vals) in self.read_sparse(a, ctx)? {
            if let Some(slot) = usize::try_from(idx).ok().and_then(|i| out.get_mut(i)) {
                *slot = vals;
            }
        }
        Ok(out)
    }

    // -- meshes ---------------------------------------------------------------------------------

    fn parse_meshes(&mut self, objs: &[Obj<'_>]) -> R<()> {
        let n_acc = self.accessors.len();
        for m in objs {
            check_name(m)?;
            let prims = m
                .array("primitives")?
                .ok_or_else(|| bad(format!("{}: primitives is missing", m.what)))?;
            let mut infos = Vec::with_capacity(prims.len());
            let mut targets: Option<usize> = None;
            for (p, pv) in prims.iter().enumerate() {
                let pmap = pv
                    .as_object()
                    .ok_or_else(|| bad(format!("{}: primitive {p} must be an object", m.what)))?;
                let po = Obj {
                    map: pmap,
                    what: format!("{}, primitive {p}", m.what),
                };
                let attrs = po
                    .object("attributes")?
                    .ok_or_else(|| bad(format!("{}: attributes is missing", po.what)))?;
                let mut attributes = Vec::with_capacity(attrs.map.len());
                for key in attrs.map.keys() {
                    let i = attrs.req_index(key, n_acc, "accessor")?;
                    attributes.push((key.clone(), i));
                }
                po.index("indices", n_acc, "accessor")?;
                let t = match po.array("targets")? {
                    None => 0,
                    Some(ts) => {
                        for (k, tv) in ts.iter().enumerate() {
                            let tm = tv.as_object().ok_or_else(|| {
                                bad(format!("{}: target {k} must be an object", po.what))
                            })?;
                            let to = Obj {
                                map: tm,
                                what: format!("{}, target {k}", po.what),
                            };
                            for key in tm.keys() {
                                to.req_index(key, n_acc, "accessor")?;
                            }
                        }
                        ts.len()
                    }
                };
                match targets {
                    None => targets = Some(t),
                    Some(t0) if t0 != t => {
                        return Err(bad(format!(
                            "{}: primitives have different numbers of morph targets ({t0} and {t})",
                            m.what
                        )))
                    }
                    _ => {}
                }
                let info = PrimInfo { attributes };
                self.check_skin_attributes(&po.what, &info)?;
                infos.push(info);
            }
            let targets = targets.unwrap_or(0);
            if let Some(w) = m.array("weights")? {
                if w.len() != targets {
                    return Err(bad(format!(
                        "{}: has {} weights for {targets} morph targets",
                        m.what,
                        w.len()
                    )));
                }
            }
            self.meshes.push(MeshInfo {
                prims: infos,
                targets,
            });
        }
        Ok(())
    }

    fn check_skin_attributes(&self, what: &str, p: &PrimInfo) -> R<()> {
        for (name, acc) in &p.attributes {
            let (partner, is_joints) = if let Some(set) = name.strip_prefix("JOINTS_") {
                (format!("WEIGHTS_{set}"), true)
            } else if let Some(set) = name.strip_prefix("WEIGHTS_") {
                (format!("JOINTS_{set}"), false)
            } else {
                continue;
            };
            if !p.has(&partner) {
                return Err(bad(format!("{what}: has {name} but no {partner}")));
            }
            let a = &self.accessors[*acc];
            let ok = match a.layout {
                Some(l) if l.rows == 4 && l.cols == 1 => {
                    if is_joints {
                        matches!(l.comp_type, 5121 | 5123) && !a.normalized
                    } else {
                        l.comp_type == 5126 || (matches!(l.comp_type, 5121 | 5123) && a.normalized)
                    }
                }
                _ => false,
            };
            if !ok {
                let want = if is_joints {
                    "VEC4 of unsigned byte or short"
                } else {
                    "VEC4 of float or normalized unsigned byte or short"
                };
                return Err(bad(format!(
                    "{what}: {name} accessor {acc} is {}, must be {want}",
                    a.type_desc
                )));
            }
        }
        Ok(())
    }

    // -- nodes ----------------------------------------------------------------------------------

    fn parse_nodes(&mut self, objs: &[Obj<'v>], skin_count: usize, camera_count: usize) -> R<()> {
        let n = objs.len();
        for (i, o) in objs.iter().enumerate() {
            let name = o.string("name")?;
            let what = &o.what;
            let children = o.index_list("children", n, "node")?.unwrap_or_default();
            if children.contains(&i) {
                return Err(bad(format!("{what}: lists itself as a child")));
            }
            let mesh = o.index("mesh", self.meshes.len(), "mesh")?;
            let skin = o.index("skin", skin_count, "skin")?;
            o.index("camera", camera_count, "camera")?;
            let weights = match o.array("weights")? {
                None => None,
                Some(w) => {
                    if w.iter().any(|x| !x.is_number()) {
                        return Err(bad(format!("{what}: weights must be numbers")));
                    }
                    Some(w.len())
                }
            };
            if skin.is_some() && mesh.is_none() {
                return Err(bad(format!("{what}: has a skin but no mesh")));
            }
            if weights.is_some() && mesh.is_none() {
                return Err(bad(format!("{what}: has morph weights but no mesh")));
            }
            if let Some(m) = mesh {
                let mi = &self.meshes[m];
                if let Some(w) = weights {
                    if w != mi.targets {
                        return Err(bad(format!(
                            "{what}: has {w} morph weights, but mesh {m} has {} morph targets",
                            mi.targets
                        )));
                    }
                }
                if let Some(s) = skin {
                    if let Some(p) = mi
                        .prims
                        .iter()
                        .position(|p| !p.has("JOINTS_0") || !p.has("WEIGHTS_0"))
                    {
                        return Err(bad(format!(
                            "{what}: has skin {s}, but primitive {p} of mesh {m} has no JOINTS_0/WEIGHTS_0"
                        )));
                    }
                } else if mi.prims.iter().any(|p| p.has("JOINTS_0")) {
                    self.warnings
                        .push(format!("{what}: has a skinned mesh ({m}) but no skin"));
                }
            }
            let rest = node_transform(o)?;
            self.nodes.push(NodeInfo {
                name,
                children,
                rest,
                mesh,
                skin,
                extras: o.get("extras"),
            });
        }
        Ok(())
    }

    fn build_hierarchy(&mut self) -> R<()> {
        let n = self.nodes.len();
        let mut parent: Vec<Option<usize>> = vec![None; n];
        for i in 0..n {
            for &c in &self.nodes[i].children {
                if let Some(p) = parent[c] {
                    return Err(bad(format!(
                        "{} is a child of both node {p} and node {i}",
                        self.node_label(c)
                    )));
                }
                parent[c] = Some(i);
            }
        }
        // Cycles: with at most one parent each, walk up from every node (marking as we go).
        let mut state = vec![0u8; n]; // 0 = new, 1 = on the current walk, 2 = done
        let mut root_of = vec![usize::MAX; n];
        let mut path = Vec::new();
        for start in 0..n {
            let mut i = start;
            path.clear();
            while state[i] == 0 {
                state[i] = 1;
                path.push(i);
                match parent[i] {
                    Some(p) => i = p,
                    None => break,
                }
            }
            if state[i] == 1 && parent[i].is_some() {
                return Err(bad(format!(
                    "{} is part of a cycle in the node hierarchy",
                    self.node_label(i)
                )));
            }
            let r = if state[i] == 2 { root_of[i] } else { i };
            for &k in &path {
                state[k] = 2;
                root_of[k] = r;
            }
        }
        // Pre/post numbering over the forest, iteratively.
        let mut tin = vec![0; n];
        let mut tout = vec![0; n];
        let mut clock = 0;
        let mut stack: Vec<(usize, usize)> = Vec::new();
        for r in (0..n).filter(|&i| parent[i].is_none()) {
            stack.push((r, 0));
            tin[r] = clock;
            clock += 1;
            while let Some(top) = stack.last_mut() {
                let (node, k) = *top;
                if let Some(&c) = self.nodes[node].children.get(k) {
                    top.1 += 1;
                    tin[c] = clock;
                    clock += 1;
                    stack.push((c, 0));
                } else {
                    tout[node] = clock;
                    clock += 1;
                    stack.pop();
                }
            }
        }
        self.parent = parent;
        self.root_of = root_of;
        self.tin = tin;
        self.tout = tout;
        Ok(())
    }

    // -- scenes ---------------------------------------------------------------------------------

    fn parse_scenes(&mut self, objs: &[Obj<'_>], root: &Obj<'_>) -> R<()> {
        let n = self.nodes.len();
        for s in objs {
            check_name(s)?;
            let nodes = s.index_list("nodes", n, "node")?.unwrap_or_default();
            for &k in &nodes {
                if let Some(p) = self.parent[k] {
                    return Err(bad(format!(
                        "{}: lists {}, which is a child of node {p} (scene nodes must be roots)",
                        s.what,
                        self.node_label(k)
                    )));
                }
            }
            self.scenes.push(nodes);
        }
        self.scene = root.index("scene", objs.len(), "scene")?;
        if self.scene.is_none() && !self.scenes.is_empty() {
            self.scene = Some(0);
        }
        Ok(())
    }

    /// Roots of the loaded scene (all root nodes when the file has no scenes).
    fn scene_roots(&self) -> Vec<usize> {
        match self.scene {
            Some(s) => self.scenes[s].clone(),
            None => (0..self.nodes.len())
                .filter(|&i| self.parent[i].is_none())
                .collect(),
        }
    }

    // -- skins ----------------------------------------------------------------------------------

    fn parse_skins(&mut self, objs: &[Obj<'_>]) -> R<()> {
        let n = self.nodes.len();
        for s in objs {
            let name = s.string("name")?.map(str::to_string);
            let what = &s.what;
            let joints = s
                .index_list("joints", n, "node")?
                .ok_or_else(|| bad(format!("{what}: joints is missing")))?;
            let skeleton = s.index("skeleton", n, "node")?;
            let ibm = s.index("inverseBindMatrices", self.accessors.len(), "accessor")?;
            let r0 = self.root_of[joints[0]];
            if let Some(&j) = joints.iter().find(|&&j| self.root_of[j] != r0) {
                return Err(bad(format!(
                    "{what}: joints have no common root ({} is under root node {r0}, {} under root node {})",
                    self.node_label(joints[0]),
                    self.node_label(j),
                    self.root_of[j]
                )));
            }
            if let Some(sk) = skeleton {
                if let Some(&j) = joints.iter().find(|&&j| !self.is_ancestor_or_self(sk, j)) {
                    return Err(bad(format!(
                        "{what}: skeleton {} is not an ancestor of joint {}",
                        self.node_label(sk),
                        self.node_label(j)
                    )));
                }
            }
            if let Some(a) = ibm {
                let acc = &self.accessors[a];
                let ok = matches!(acc.layout, Some(l) if l.rows == 4 && l.cols == 4 && l.comp_type == 5126)
                    && !acc.normalized;
                if !ok {
                    return Err(bad(format!(
                        "{what}: inverseBindMatrices accessor {a} is {}, must be MAT4/5126 (float)",
                        acc.type_desc
                    )));
                }
                if acc.count < joints.len() as u64 {
                    return Err(bad(format!(
                        "{what}: inverseBindMatrices accessor {a} has {} elements for {} joints",
                        acc.count,
                        joints.len()
                    )));
                }
                if acc.count > joints.len() as u64 {
                    self.warnings.push(format!(
                        "{what}: inverseBindMatrices accessor {a} has {} elements for {} joints; the extra ones are ignored",
                        acc.count,
                        joints.len()
                    ));
                }
                if let Some(v) = acc.view {
                    if self.views[v].stride.is_some() {
                        return Err(bad(format!(
                            "{what}: inverseBindMatrices accessor {a} uses bufferView {v}, which has a byteStride"
                        )));
                    }
                }
            }
            self.skins.push(SkinInfo {
                name,
                joints,
                ibm,
                skeleton,
            });
        }
        Ok(())
    }

    /// A skinned node in a scene needs the skin's joints in that scene too.
    fn check_skin_scenes(&self) -> R<()> {
        let scene_sets: Vec<HashSet<usize>> = self
            .scenes
            .iter()
            .map(|s| s.iter().copied().collect())
            .collect();
        for (i, node) in self.nodes.iter().enumerate() {
            let Some(k) = node.skin else { continue };
            let jr = self.root_of[self.skins[k].joints[0]];
            for (s, set) in scene_sets.iter().enumerate() {
                if set.contains(&self.root_of[i]) && !set.contains(&jr) {
                    return Err(bad(format!(
                        "{} in scene {s} uses {}, whose joints are not in that scene",
                        self.node_label(i),
                        self.skin_label(k)
                    )));
                }
            }
        }
        Ok(())
    }

    fn inverse_bind_matrices(&self, k: usize) -> R<Vec<DMat4>> {
        let skin = &self.skins[k];
        let n = skin.joints.len();
        let Some(a) = skin.ibm else {
            return Ok(vec![DMat4::IDENTITY; n]);
        };
        let ctx = format!("{}: inverseBindMatrices accessor {a}", self.skin_label(k));
        let elems = self.read_elements(a, n, &ctx)?;
        let mut out = Vec::with_capacity(n);
        for (j, e) in elems.iter().enumerate() {
            let mut cols = [0.0; 16];
            cols.copy_from_slice(&e[..16]);
            if cols.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!("{ctx}: matrix {j} has non-finite entries")));
            }
            let affine = cols[3].abs() <= 1e-5
                && cols[7].abs() <= 1e-5
                && cols[11].abs() <= 1e-5
                && (cols[15] - 1.0).abs() <= 1e-5;
            // An accessor without bufferView is all zeros, which glTF allows.
            let all_zero = cols.iter().all(|&v| v == 0.0);
            if !affine && !all_zero {
                return Err(bad(format!(
                    "{ctx}: matrix {j} is not affine (last row [{}, {}, {}, {}])",
                    cols[3], cols[7], cols[11], cols[15]
                )));
            }
            out.push(DMat4::from_cols_array(&cols));
        }
        Ok(out)
    }

    /// Joint indices of every mesh instanced with a skin must lie inside that skin.
    fn check_vertex_joints(&mut self) -> R<()> {
        let warnings = self.vertex_joint_problems()?;
        self.warnings.extend(warnings);
        Ok(())
    }

    fn vertex_joint_problems(&self) -> R<Vec<String>> {
        let mut warnings = Vec::new();
        let mut done = HashSet::new();
        for i in 0..self.nodes.len() {
            let (Some(m), Some(k)) = (self.nodes[i].mesh, self.nodes[i].skin) else {
                continue;
            };
            if !done.insert((m, k)) {
                continue;
            }
            let joint_count = self.skins[k].joints.len() as f64;
            for (p, prim) in self.meshes[m].prims.iter().enumerate() {
                for (name, a) in &prim.attributes {
                    if !name.starts_with("JOINTS_") {
                        continue;
                    }
                    let ctx = format!(
                        "{} with {}: mesh {m} primitive {p} {name} (accessor {a})",
                        self.node_label(i),
                        self.skin_label(k)
                    );
                    let acc = &self.accessors[*a];
                    let avail = acc.view.is_none_or(|v| self.view_available(v))
                        && acc.sparse.as_ref().is_none_or(|s| {
                            self.view_available(s.idx_view) && self.view_available(s.val_view)
                        });
                    if !avail {
                        warnings.push(format!(
                            "{ctx}: data not available; joint indices not checked"
                        ));
                        continue;
                    }
                    let sparse = self.read_sparse(*a, &ctx)?;
                    for (idx, vals) in &sparse {
                        if let Some(v) = vals.iter().find(|&&v| v >= joint_count) {
                            return Err(bad(format!(
                                "{ctx}: vertex {idx} uses joint {v}, but the skin has {joint_count} joints"
                            )));
                        }
                    }
                    let Some(v) = acc.view else { continue };
                    let l = acc
                        .layout
                        .ok_or_else(|| bad(format!("{ctx}: unknown type")))?;
                    let (data, vbase) = self.buffer_data(v, &ctx)?;
                    let stride = self.views[v].stride.unwrap_or(l.elem_size());
                    let mut next_sparse = sparse.iter().map(|(i, _)| *i).peekable();
                    for e in 0..acc.count {
                        if next_sparse.peek() == Some(&e) {
                            next_sparse.next();
                            continue;
                        }
                        let ebase = vbase + acc.offset + e * stride;
                        for r in 0..l.rows {
                            let val = read_comp(data, ebase + r * l.comp_size, l.comp_type)
                                .ok_or_else(|| {
                                    bad(format!("{ctx}: vertex {e} lies outside its buffer"))
                                })?;
                            if val >= joint_count {
                                return Err(bad(format!(
                                    "{ctx}: vertex {e} uses joint {val}, but the skin has {joint_count} joints"
                                )));
                            }
                        }
                    }
                }
            }
        }
        Ok(warnings)
    }

    // -- the rig --------------------------------------------------------------------------------

    fn into_rig_file(mut self, label: &str) -> R<(RigFile, Vec<Vec<u8>>)> {
        let n = self.nodes.len();
        let roots = self.scene_roots();
        if n > 0 && roots.is_empty() {
            self.warnings.push("the loaded scene has no nodes".into());
        }
        // Nodes of the loaded scene.
        let mut in_scene = vec![false; n];
        let mut stack = roots.clone();
        while let Some(i) = stack.pop() {
            in_scene[i] = true;
            stack.extend(self.nodes[i].children.iter().copied());
        }
        // Skins of the loaded scene.
        let mut used_skins = Vec::new();
        for k in 0..self.skins.len() {
            if in_scene[self.skins[k].joints[0]] {
                used_skins.push(k);
            } else {
                let msg = format!(
                    "{}: its joints are not in the loaded scene; skipped",
                    self.skin_label(k)
                );
                self.warnings.push(msg);
            }
        }
        let mut is_joint = vec![false; n];
        for &k in &used_skins {
            for &j in &self.skins[k].joints {
                is_joint[j] = true;
            }
        }
        let selected: Vec<bool> = if used_skins.is_empty() {
            if !self.skins.is_empty() {
                self.warnings
                    .push("no skin in the loaded scene; the rig is its node hierarchy".into());
            }
            in_scene
        } else {
            let mut sel = vec![false; n];
            for j in (0..n).filter(|&j| is_joint[j]) {
                let mut i = Some(j);
                while let Some(k) = i {
                    if sel[k] {
                        break;
                    }
                    sel[k] = true;
                    i = self.parent[k];
                }
            }
            sel
        };
        // Order: the nodes array when it is parent-first, else DFS pre-order from the roots.
        let parent_first = (0..n)
            .filter(|&i| selected[i])
            .all(|i| self.parent[i].is_none_or(|p| p < i));
        let order: Vec<usize> = if parent_first {
            (0..n).filter(|&i| selected[i]).collect()
        } else {
            let mut order = Vec::new();
            let mut stack: Vec<usize> = roots.iter().rev().copied().collect();
            while let Some(i) = stack.pop() {
                if !selected[i] {
                    continue;
                }
                order.push(i);
                stack.extend(self.nodes[i].children.iter().rev().copied());
            }
            order
        };
        let mut joint_of_node: Vec<Option<usize>> = vec![None; n];
        for (j, &i) in order.iter().enumerate() {
            joint_of_node[i] = Some(j);
        }
        // Extras on nodes that are not joints.
        for (i, joint) in joint_of_node.iter().enumerate() {
            if joint.is_none() && has_ik(self.nodes[i].extras) {
                let msg = format!(
                    "{}: extras.ik ignored (the node is not part of the rig)",
                    self.node_label(i)
                );
                self.warnings.push(msg);
            }
        }
        // Names, kinds, joints.
        let mut taken: HashSet<String> = HashSet::with_capacity(order.len());
        let mut joints = Vec::with_capacity(order.len());
        let mut bone_axis = Vec::with_capacity(order.len());
        // for files saved posed: each joint's posed transform (its node's TRS)
        let mut posed: Vec<Option<Trs>> = Vec::with_capacity(order.len());
        for &i in &order {
            let node = &self.nodes[i];
            let base = match node.name {
                Some(s) if !s.is_empty() => s.to_string(),
                _ => format!("node{i}"),
            };
            let mut name = base.clone();
            if taken.contains(&name) {
                name = format!("{base}#{i}");
                while taken.contains(&name) {
                    name.push('#');
                }
                self.warnings.push(format!(
                    "{}: name already used by another joint; renamed to {}",
                    self.node_label(i),
                    quoted(&name)
                ));
            }
            taken.insert(name.clone());
            let nl = self.node_label(i);
            let parsed = match node.extras {
                Some(e) => parse_ik(&nl, e).map_err(bad)?,
                None => None,
            };
            let (kind, needs_axis) = match parsed {
                Some(p) => p,
                None if is_joint[i] => (
                    JointKind::Ball {
                        limits: BallLimits::FREE,
                    },
                    true,
                ),
                None => (JointKind::Fixed, false),
            };
            if node.rest.scale.abs().min_element() == 0.0 {
                return Err(LoadErrorKind::Rig(format!(
                    "{nl} has a zero scale, which a rig joint cannot have"
                )));
            }
            let parent = match self.parent[i] {
                None => None,
                Some(p) => Some(joint_of_node[p].ok_or_else(|| {
                    LoadErrorKind::Internal(format!("parent of {nl} is not in the rig"))
                })?),
            };
            let saved_rest = match node.extras {
                Some(e) => parse_ik_rest(&nl, e).map_err(bad)?,
                None => None,
            };
            posed.push(saved_rest.map(|_| node.rest));
            joints.push(Joint {
                name,
                parent,
                rest: saved_rest.unwrap_or(node.rest),
                kind,
                source_node: Some(i),
            });
            bone_axis.push(needs_axis);
        }
        let rig_err = |e: crate::kinematics::KinematicsError| LoadErrorKind::Rig(e.to_string());
        let mut rig = Rig::new(joints.clone()).map_err(rig_err)?;
        if bone_axis.iter().any(|&b| b) {
            for (j, joint) in joints.iter_mut().enumerate() {
                if let (true, JointKind::Ball { limits }) = (bone_axis[j], &mut joint.kind) {
                    limits.twist_axis = rig.bone_direction(j);
                }
            }
            rig = Rig::new(joints).map_err(rig_err)?;
        }
        // Every transform is a finite float32, yet their products can overflow (scales of 1e37
        // ten deep): a rig whose rest pose has no finite world transforms is no rig.
        let mut world = Vec::new();
        crate::kinematics::forward_kinematics(&rig, &rig.rest_pose(), &mut world);
        if let Some(j) = world.iter().position(|w| !w.is_finite()) {
            let joint = rig.joint(j);
            let node = joint
                .source_node
                .map_or_else(String::new, |n| format!("node {n} "));
            return Err(LoadErrorKind::Invalid(format!(
                "{node}('{}'): its world transform overflows (the product of the transforms above \
                 it is not finite)",
                joint.name.escape_debug()
            )));
        }
        let pose = posed
            .iter()
            .any(Option::is_some)
            .then(|| pose_from_trs(&rig, &posed));
        // Skins.
        let mut skins = Vec::with_capacity(used_skins.len());
        for &k in &used_skins {
            let s = &self.skins[k];
            let map = |node: usize| {
                joint_of_node[node].ok_or_else(|| {
                    LoadErrorKind::Internal(format!("skin {k}: node {node} is not in the rig"))
                })
            };
            skins.push(Skin {
                name: s.name.clone().unwrap_or_else(|| format!("skin{k}")),
                source_skin: k,
                joints: s.joints.iter().map(|&j| map(j)).collect::<R<Vec<_>>>()?,
                inverse_bind_matrices: self.inverse_bind_matrices(k)?,
                skeleton: s.skeleton.map(map).transpose()?,
            });
        }
        // Bone tips: `extras.ik.tip`, else (for a joint with no child in the rig) an end node the
        // rig leaves out.
        let mut tips: Vec<Option<DVec3>> = vec![None; rig.len()];
        for (j, tip) in tips.iter_mut().enumerate() {
            let Some(i) = rig.joint(j).source_node else {
                continue;
            };
            let nl = self.node_label(i);
            *tip = match self.nodes[i].extras {
                Some(e) => parse_ik_tip(&nl, e).map_err(bad)?,
                None => None,
            };
            if tip.is_none() && rig.children(j).is_empty() {
                *tip = self.nodes[i]
                    .children
                    .iter()
                    .filter(|&&c| joint_of_node[c].is_none())
                    .map(|&c| self.nodes[c].rest.translation)
                    .find(|t| t.length() > 0.0 && t.is_finite());
            }
        }
        let buffers = self
            .buffers
            .into_iter()
            .map(|b| b.data.unwrap_or_default())
            .collect();
        Ok((
            RigFile {
                path: PathBuf::from(label),
                rig,
                skins,
                scene: self.scene,
                warnings: self.warnings,
                joint_of_node,
                pose,
                folders: self.folders,
                inputs: self.inputs,
                hints: Hints {
                    tips,
                    deforms: None,
                    named: Vec::new(),
                },
            },
            buffers,
        ))
    }
}

fn read_comp(data: &[u8], pos: u64, comp_type: u64) -> Option<f64> {
    let pos = usize::try_from(pos).ok()?;
    let size = match comp_type {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        _ => 4,
    };
    let b = data.get(pos..pos.checked_add(size)?)?;
    Some(match comp_type {
        5120 => f64::from(b[0] as i8),
        5121 => f64::from(b[0]),
        5122 => f64::from(i16::from_le_bytes([b[0], b[1]])),
        5123 => f64::from(u16::from_le_bytes([b[0], b[1]])),
        5125 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        _ => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
    })
}

fn check_asset(root: &Map<String, Value>, warnings: &mut Vec<String>) -> R<()> {
    let asset = match root.get("asset") {
        Some(Value::Object(m)) => Obj {
            map: m,
            what: "asset".into(),
        },
        Some(v) => {
            return Err(bad(format!(
                "asset must be an object, not {}",
                kind_name(v)
            )))
        }
        None => return Err(bad("asset is missing")),
    };
    let parse = |key: &str| -> R<Option<(u64, u64)>> {
        let Some(s) = asset.string(key)? else {
            return Ok(None);
        };
        let mut it = s.splitn(2, '.');
        let num = |p: Option<&str>| {
            p.filter(|p| !p.is_empty() && p.bytes().all(|c| c.is_ascii_digit()))
                .and_then(|p| p.parse::<u64>().ok())
        };
        match (num(it.next()), num(it.next())) {
            (Some(a), Some(b)) => Ok(Some((a, b))),
            _ => Err(bad(format!(
                "asset.{key} {} is not of the form <major>.<minor>",
                quoted(s)
            ))),
        }
    };
    let version = parse("version")?.ok_or_else(|| bad("asset.version is missing"))?;
    if version.0 != 2 {
        return Err(bad(format!(
            "asset.version {}.{} is not glTF 2.x",
            version.0, version.1
        )));
    }
    if version.1 > 0 {
        warnings.push(format!(
            "asset.version 2.{} is newer than 2.0; loading as 2.0",
            version.1
        ));
    }
    if let Some(min) = parse("minVersion")? {
        if min > version {
            return Err(bad(format!(
                "asset.minVersion {}.{} is greater than asset.version",
                min.0, min.1
            )));
        }
        if min > (2, 0) {
            warnings.push(format!(
                "asset.minVersion {}.{} is newer than 2.0; loading as 2.0",
                min.0, min.1
            ));
        }
    }
    Ok(())
}

fn check_extensions(root: &Map<String, Value>, warnings: &mut Vec<String>) -> R<()> {
    for key in ["extensionsUsed", "extensionsRequired"] {
        match root.get(key) {
            None => {}
            Some(Value::Array(a))
                if key == "extensionsRequired" && a.iter().all(Value::is_string) =>
            {
                let names: Vec<&str> = a.iter().filter_map(Value::as_str).collect();
                warnings.push(format!(
                    "required extensions ignored by the rig loader: {}",
                    names.join(", ")
                ));
            }
            Some(Value::Array(a)) if a.iter().all(Value::is_string) => {}
            Some(_) => warnings.push(format!("{key} is not an array of strings; ignored")),
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Transforms

fn node_transform(o: &Obj<'_>) -> R<Trs> {
    let what = &o.what;
    let matrix = o.numbers::<16>("matrix")?;
    let t = o.numbers::<3>("translation")?;
    let r = o.numbers::<4>("rotation")?;
    let s = o.numbers::<3>("scale")?;
    if let Some(m) = matrix {
        if t.is_some() || r.is_some() || s.is_some() {
            return Err(bad(format!(
                "{what}: has both a matrix and translation/rotation/scale"
            )));
        }
        return decompose_matrix(&m).map_err(|e| bad(format!("{what}: matrix {e}")));
    }
    let rotation = match r {
        None => DQuat::IDENTITY,
        Some(q) => {
            let q = DQuat::from_xyzw(q[0], q[1], q[2], q[3]);
            let len = q.length();
            if (len - 1.0).abs() > UNIT_TOLERANCE {
                return Err(bad(format!(
                    "{what}: rotation is not a unit quaternion (length {len})"
                )));
            }
            q / len
        }
    };
    Ok(Trs {
        translation: t.map_or(DVec3::ZERO, DVec3::from_array),
        rotation,
        scale: s.map_or(DVec3::ONE, DVec3::from_array),
    })
}

/// Splits a column-major affine matrix into translation, rotation and (possibly negative)
/// scale; fails for projective matrices, zero axes and shear.
fn decompose_matrix(m: &[f64; 16]) -> Result<Trs, String> {
    if m[3].abs() > 1e-6 || m[7].abs() > 1e-6 || m[11].abs() > 1e-6 || (m[15] - 1.0).abs() > 1e-6 {
        return Err(format!(
            "is not affine (last row [{}, {}, {}, {}])",
            m[3], m[7], m[11], m[15]
        ));
    }
    let c = [
        DVec3::new(m[0], m[1], m[2]),
        DVec3::new(m[4], m[5], m[6]),
        DVec3::new(m[8], m[9], m[10]),
    ];
    let s = [c[0].length(), c[1].length(), c[2].length()];
    let smax = s[0].max(s[1]).max(s[2]);
    if s.iter()
        .any(|&x| x.is_nan() || x <= 1e-12 * smax.max(1e-300))
    {
        return Err("has a zero axis (zero scale) and cannot be decomposed into TRS".into());
    }
    let u = [c[0] / s[0], c[1] / s[1], c[2] / s[2]];
    let shear = u[0]
        .dot(u[1])
        .abs()
        .max(u[0].dot(u[2]).abs())
        .max(u[1].dot(u[2]).abs());
    if shear > 1e-4 {
        return Err(format!(
            "is not a TRS matrix: its axes are not orthogonal (largest cosine {shear:.2e})"
        ));
    }
    let mut rot = DMat3::from_cols(u[0], u[1], u[2]);
    let mut scale = DVec3::new(s[0], s[1], s[2]);
    if rot.determinant() < 0.0 {
        scale.x = -scale.x;
        rot = DMat3::from_cols(-u[0], u[1], u[2]);
    }
    Ok(Trs {
        translation: DVec3::new(m[12], m[13], m[14]),
        rotation: DQuat::from_mat3(&rot).normalize(),
        scale,
    })
}

// ---------------------------------------------------------------------------------------------
// extras.ik

fn has_ik(extras: Option<&Value>) -> bool {
    extras
        .and_then(Value::as_object)
        .is_some_and(|m| m.contains_key("ik"))
}

/// Reads the joint kind from a node's `extras` (the `ik-bench/1` schema); `Ok(None)` when
/// there is no `"ik"` key (or `extras` is not an object).
///
/// | `extras.ik` | kind |
/// |---|---|
/// | `{"joint":"revolute","axis":[x,y,z],"limits":[lo,hi]}` | [`JointKind::Revolute`] (`limits` optional) |
/// | `{"joint":"prismatic","axis":[x,y,z],"limits":[lo,hi]}` | [`JointKind::Prismatic`] (`limits` optional) |
/// | `{"joint":"ball"}` | [`JointKind::Ball`], unlimited |
/// | `{"joint":"fixed"}` | [`JointKind::Fixed`] |
///
/// Extensions beyond `ik-bench/1`: `"pin"` = revolute, `"prism"` = prismatic, `"free"` (6 DOF,
/// [`JointKind::Free`]), and for ball joints the optional `"swing"` (largest cone angle, rad,
/// ≥ 0), `"twist"` (`[lo, hi]`, rad) and `"twist_axis"` (`[x, y, z]`). Here a ball's twist axis
/// defaults to +Y; the loader replaces that default with the bone direction.
///
/// Errors (the message starts with `node_label`): `ik` not an object, a missing or unknown
/// `joint`, keys that do not belong to the joint type, axes that are not 3 finite numbers or
/// have zero length, limits that are not 2 finite numbers or have `lo > hi`, negative or
/// non-finite swing.
pub fn parse_ik_extras(node_label: &str, extras: &Value) -> Result<Option<JointKind>, String> {
    parse_ik(node_label, extras).map(|o| o.map(|(k, _)| k))
}

/// The pose whose local transforms are `posed` (per joint; `None`: at rest): each joint's value
/// read back from `L(q) = T·R·J(q)·S` — a pin's angle about its axis, a prism's travel, a ball's
/// rotation vector, a free joint's translation and rotation — then projected onto the limits.
pub(crate) fn pose_from_trs(rig: &Rig, posed: &[Option<Trs>]) -> Vec<f64> {
    use crate::kinematics::so3;
    let mut q = rig.rest_pose();
    for (i, p) in posed.iter().enumerate() {
        let Some(p) = p else { continue };
        let j = rig.joint(i);
        let d = rig.dof_range(i).start;
        let rel = (j.rest.rotation.inverse() * p.rotation).normalize();
        let moved = j.rest.rotation.inverse() * (p.translation - j.rest.translation);
        match &j.kind {
            JointKind::Fixed => {}
            JointKind::Revolute { axis, .. } => {
                let v = so3::log(rel);
                q[d] = v.dot(*axis);
            }
            JointKind::Prismatic { axis, .. } => q[d] = moved.dot(*axis),
            JointKind::Ball { .. } => {
                q[d..d + 3].copy_from_slice(&so3::log(rel).to_array());
            }
            JointKind::Free => {
                q[d..d + 3].copy_from_slice(&moved.to_array());
                q[d + 3..d + 6].copy_from_slice(&so3::log(rel).to_array());
            }
        }
    }
    crate::ik::limits::project(rig, &mut q);
    q
}

/// `extras.ik.tip`: the far end of the joint's bone in its own frame (the node frame), where a
/// goal on the childless bone grabs it.
pub(crate) fn parse_ik_tip(node_label: &str, extras: &Value) -> Result<Option<DVec3>, String> {
    let Some(tip) = extras
        .as_object()
        .and_then(|m| m.get("ik"))
        .and_then(Value::as_object)
        .and_then(|ik| ik.get("tip"))
    else {
        return Ok(None);
    };
    let bad = || format!("{node_label}: extras.ik: tip must be an array of 3 finite numbers");
    let a = tip.as_array().filter(|a| a.len() == 3).ok_or_else(bad)?;
    let mut out = [0.0; 3];
    for (k, x) in a.iter().enumerate() {
        out[k] = x
            .as_f64()
            .filter(|f| f.is_finite() && f.abs() <= f64::from(f32::MAX))
            .ok_or_else(bad)?;
    }
    Ok(Some(DVec3::from_array(out)))
}

/// `extras.ik.rest` of a file ik-playground saved posed: the node's rest transform (its TRS then
/// holds the posed transform, which every other reader shows).
pub(crate) fn parse_ik_rest(node_label: &str, extras: &Value) -> Result<Option<Trs>, String> {
    let Some(rest) = extras
        .as_object()
        .and_then(|m| m.get("ik"))
        .and_then(|ik| ik.as_object())
        .and_then(|ik| ik.get("rest"))
    else {
        return Ok(None);
    };
    let e = |m: String| format!("{node_label}: extras.ik.rest: {m}");
    let o = rest
        .as_object()
        .ok_or_else(|| e(format!("must be an object, not {}", kind_name(rest))))?;
    let nums = |key: &str, n: usize| -> Result<Vec<f64>, String> {
        let a = o
            .get(key)
            .and_then(Value::as_array)
            .filter(|a| a.len() == n)
            .ok_or_else(|| e(format!("{key} must be an array of {n} numbers")))?;
        a.iter()
            .map(|x| x.as_f64().filter(|f| f.is_finite()))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| e(format!("{key} must hold finite numbers")))
    };
    if let Some(k) = o
        .keys()
        .find(|k| !["translation", "rotation", "scale"].contains(&k.as_str()))
    {
        return Err(e(format!("unexpected key {}", quoted(k))));
    }
    let t = nums("translation", 3)?;
    let r = nums("rotation", 4)?;
    let sc = nums("scale", 3)?;
    let rotation = DQuat::from_xyzw(r[0], r[1], r[2], r[3]);
    if (rotation.length() - 1.0).abs() > 1e-3 {
        return Err(e("rotation is not a unit quaternion".into()));
    }
    // what was written was already unit: renormalising would only move the last bits
    let rotation = if (rotation.length_squared() - 1.0).abs() <= 1e-14 {
        rotation
    } else {
        rotation.normalize()
    };
    Ok(Some(Trs {
        translation: DVec3::new(t[0], t[1], t[2]),
        rotation,
        scale: DVec3::new(sc[0], sc[1], sc[2]),
    }))
}

/// As [`parse_ik_extras`], plus whether a ball joint still needs its twist axis (none given).
fn parse_ik(node_label: &str, extras: &Value) -> Result<Option<(JointKind, bool)>, String> {
    let Some(ik) = extras.as_object().and_then(|m| m.get("ik")) else {
        return Ok(None);
    };
    let e = |m: String| format!("{node_label}: extras.ik: {m}");
    let ik = ik
        .as_object()
        .ok_or_else(|| e(format!("must be an object, not {}", kind_name(ik))))?;
    let joint = match ik.get("joint") {
        Some(Value::String(s)) => s.as_str(),
        Some(v) => {
            return Err(e(format!(
                "\"joint\" must be a string, not {}",
                kind_name(v)
            )))
        }
        None => return Err(e("\"joint\" is missing".into())),
    };
    let allowed: &[&str] = match joint {
        "revolute" | "pin" | "prismatic" | "prism" => &["joint", "axis", "limits", "rest", "tip"],
        "ball" => &["joint", "swing", "twist", "twist_axis", "rest", "tip"],
        "fixed" | "free" => &["joint", "rest", "tip"],
        other => {
            return Err(e(format!(
            "unknown joint type {} (expected revolute, prismatic, ball, fixed, free, pin or prism)",
            quoted(other)
        )))
        }
    };
    if let Some(k) = ik.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(e(format!(
            "unexpected key {} for a {joint} joint (allowed: {})",
            quoted(k),
            allowed.join(", ")
        )));
    }
    let vec3 = |key: &str| -> Result<Option<DVec3>, String> {
        let Some(v) = ik.get(key) else {
            return Ok(None);
        };
        let a = v
            .as_array()
            .filter(|a| a.len() == 3)
            .ok_or_else(|| e(format!("{key} must be an array of 3 numbers")))?;
        let mut out = [0.0; 3];
        for (k, x) in a.iter().enumerate() {
            out[k] = x
                .as_f64()
                .filter(|f| f.is_finite())
                .ok_or_else(|| e(format!("{key}[{k}] is not a finite number")))?;
        }
        let v = DVec3::from_array(out);
        let len = v.length();
        if !len.is_finite() || len <= 1e-12 {
            return Err(e(format!("{key} {out:?} has zero (or non-finite) length")));
        }
        Ok(Some(v.normalize()))
    };
    let range = |key: &str| -> Result<Option<Limits>, String> {
        let Some(v) = ik.get(key) else {
            return Ok(None);
        };
        let a = v
            .as_array()
            .filter(|a| a.len() == 2)
            .ok_or_else(|| e(format!("{key} must be an array [lo, hi]")))?;
        let lo = a[0].as_f64().filter(|f| f.is_finite());
        let hi = a[1].as_f64().filter(|f| f.is_finite());
        let (Some(lo), Some(hi)) = (lo, hi) else {
            return Err(e(format!("{key} must hold 2 finite numbers")));
        };
        Limits::new(lo, hi)
            .map(Some)
            .map_err(|_| e(format!("{key} [{lo}, {hi}] has lo > hi")))
    };
    let kind = match joint {
        "revolute" | "pin" | "prismatic" | "prism" => {
            let axis = vec3("axis")?.ok_or_else(|| e(format!("a {joint} joint needs an axis")))?;
            let limits = range("limits")?;
            if matches!(joint, "revolute" | "pin") {
                JointKind::Revolute { axis, limits }
            } else {
                JointKind::Prismatic { axis, limits }
            }
        }
        "ball" => {
            let swing = match ik.get("swing") {
                None => None,
                Some(v) => Some(
                    v.as_f64()
                        .filter(|f| f.is_finite() && *f >= 0.0)
                        .ok_or_else(|| e("swing must be a finite angle >= 0".into()))?,
                ),
            };
            let twist = range("twist")?;
            let axis = vec3("twist_axis")?;
            let limits = BallLimits {
                swing,
                twist,
                twist_axis: axis.unwrap_or(DVec3::Y),
            };
            return Ok(Some((JointKind::Ball { limits }, axis.is_none())));
        }
        "free" => JointKind::Free,
        _ => JointKind::Fixed,
    };
    Ok(Some((kind, false)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;
    use serde_json::json;

    fn load(json: &str) -> Result<RigFile, LoadError> {
        load_rig_from_slice(json.as_bytes(), None, "test.gltf")
    }

    fn err(json: &str) -> String {
        match load(json) {
            Ok(_) => panic!("expected an error for {json}"),
            Err(e) => e.to_string(),
        }
    }

    fn ik(v: Value) -> Result<Option<JointKind>, String> {
        parse_ik_extras("node 1 ('elbow')", &json!({ "ik": v }))
    }

    #[test]
    fn ik_kinds() {
        assert_eq!(parse_ik_extras("n", &json!({})), Ok(None));
        assert_eq!(parse_ik_extras("n", &json!("text")), Ok(None));
        assert_eq!(
            ik(json!({"joint":"revolute","axis":[0,0,2],"limits":[-1,1]})),
            Ok(Some(JointKind::Revolute {
                axis: DVec3::Z,
                limits: Some(Limits { lo: -1.0, hi: 1.0 })
            }))
        );
        assert_eq!(
            ik(json!({"joint":"pin","axis":[1,0,0]})),
            Ok(Some(JointKind::Revolute {
                axis: DVec3::X,
                limits: None
            }))
        );
        assert_eq!(
            ik(json!({"joint":"prismatic","axis":[0,-1,0],"limits":[0,0.3]})),
            Ok(Some(JointKind::Prismatic {
                axis: -DVec3::Y,
                limits: Some(Limits { lo: 0.0, hi: 0.3 })
            }))
        );
        assert!(matches!(
            ik(json!({"joint":"prism","axis":[0,0,1]})),
            Ok(Some(JointKind::Prismatic { .. }))
        ));
        assert_eq!(
            ik(json!({"joint":"ball"})),
            Ok(Some(JointKind::Ball {
                limits: BallLimits::FREE
            }))
        );
        assert_eq!(
            ik(json!({"joint":"ball","swing":0.5,"twist":[-0.2,0.3],"twist_axis":[2,0,0]})),
            Ok(Some(JointKind::Ball {
                limits: BallLimits {
                    swing: Some(0.5),
                    twist: Some(Limits { lo: -0.2, hi: 0.3 }),
                    twist_axis: DVec3::X
                }
            }))
        );
        assert_eq!(ik(json!({"joint":"fixed"})), Ok(Some(JointKind::Fixed)));
        assert_eq!(ik(json!({"joint":"free"})), Ok(Some(JointKind::Free)));
    }

    #[test]
    fn ik_errors_name_the_node() {
        let cases = [
            (json!({"joint":"hinge"}), "unknown joint type 'hinge'"),
            (json!({"axis":[0,0,1]}), "\"joint\" is missing"),
            (json!({"joint":3}), "\"joint\" must be a string"),
            (json!("revolute"), "must be an object"),
            (json!({"joint":"revolute"}), "needs an axis"),
            (json!({"joint":"revolute","axis":[0,0,0]}), "has zero"),
            (
                json!({"joint":"revolute","axis":[0,0]}),
                "array of 3 numbers",
            ),
            (
                json!({"joint":"revolute","axis":["x",0,0]}),
                "axis[0] is not a finite number",
            ),
            (
                json!({"joint":"revolute","axis":[0,0,1],"limits":[1,-1]}),
                "lo > hi",
            ),
            (
                json!({"joint":"revolute","axis":[0,0,1],"limits":[1]}),
                "[lo, hi]",
            ),
            (
                json!({"joint":"prismatic","axis":[0,0,1],"limits":[0,"a"]}),
                "finite numbers",
            ),
            (json!({"joint":"ball","swing":-1}), "swing"),
            (json!({"joint":"ball","twist":[2,1]}), "lo > hi"),
            (json!({"joint":"ball","twist_axis":[0,0,0]}), "has zero"),
            (
                json!({"joint":"ball","limits":[0,1]}),
                "unexpected key 'limits'",
            ),
            (
                json!({"joint":"fixed","axis":[0,0,1]}),
                "unexpected key 'axis'",
            ),
        ];
        for (v, want) in cases {
            let e = ik(v.clone()).expect_err(&format!("{v} should fail"));
            assert!(e.starts_with("node 1 ('elbow'): extras.ik: "), "{e}");
            assert!(e.contains(want), "{v}: {e} should contain {want}");
        }
    }

    #[test]
    fn bad_extras_in_a_file_names_the_node() {
        let e = err(
            r#"{"asset":{"version":"2.0"},"nodes":[{"name":"base","children":[1]},
            {"name":"elbow","extras":{"ik":{"joint":"hinge"}}}]}"#,
        );
        assert!(
            e.starts_with("test.gltf: node 1 ('elbow'): extras.ik: unknown joint type"),
            "{e}"
        );
    }

    #[test]
    fn chain_keeps_node_order_and_kinds() {
        let rf = load(
            r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[
            {"name":"j1","children":[1],"extras":{"ik":{"joint":"revolute","axis":[0,0,1],"limits":[-3,3]}}},
            {"name":"j2","translation":[0,0,1],"children":[2],"extras":{"ik":{"joint":"prismatic","axis":[0,0,1]}}},
            {"name":"j3","translation":[1,0,0],"children":[3],"extras":{"ik":{"joint":"ball"}}},
            {"name":"tip","translation":[1,0,0]}]}"#,
        )
        .expect("loads");
        let names: Vec<&str> = rf.rig.joints().iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["j1", "j2", "j3", "tip"]);
        assert_eq!(rf.rig.dof_names(), ["j1", "j2", "j3.x", "j3.y", "j3.z"]);
        assert_eq!(rf.rig.joint(3).kind, JointKind::Fixed);
        assert_eq!(rf.scene, Some(0));
        assert!(rf.skins.is_empty());
        assert_eq!(rf.joint_of_node, vec![Some(0), Some(1), Some(2), Some(3)]);
    }

    #[test]
    fn children_before_parents_are_reordered_depth_first() {
        let rf = load(
            r#"{"asset":{"version":"2.0"},"nodes":[
            {"name":"leaf"},{"name":"mid","children":[0]},{"name":"root","children":[3,1]},{"name":"side"}]}"#,
        )
        .expect("loads");
        let names: Vec<&str> = rf.rig.joints().iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["root", "side", "mid", "leaf"]);
        assert_eq!(rf.rig.joint(2).parent, Some(0));
        assert_eq!(rf.rig.joint(3).parent, Some(2));
        assert_eq!(rf.rig.joint(3).source_node, Some(0));
        assert_eq!(rf.scene, None);
    }

    #[test]
    fn unnamed_and_duplicate_names() {
        let rf = load(
            r#"{"asset":{"version":"2.0"},"nodes":[
            {"name":"a","children":[1,2,3,4]},{"name":"a"},{},{"name":"node2"},{"name":""}]}"#,
        )
        .expect("loads");
        let names: Vec<&str> = rf.rig.joints().iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["a", "a#1", "node2", "node2#3", "node4"]);
        assert_eq!(rf.warnings.len(), 2, "{:?}", rf.warnings);
    }

    #[test]
    fn matrix_nodes_are_decomposed() {
        let q = DQuat::from_rotation_z(0.7) * DQuat::from_rotation_x(-0.3);
        let m = glam::DMat4::from_scale_rotation_translation(
            DVec3::new(2.0, 0.5, 3.0),
            q,
            DVec3::new(1.0, -2.0, 0.25),
        );
        let trs = decompose_matrix(&m.to_cols_array()).expect("decomposes");
        assert!((trs.scale - DVec3::new(2.0, 0.5, 3.0)).abs().max_element() < 1e-12);
        assert!(trs.rotation.dot(q).abs() > 1.0 - 1e-12);
        assert!(
            (trs.translation - DVec3::new(1.0, -2.0, 0.25))
                .abs()
                .max_element()
                < 1e-12
        );
        // Mirrored: the product must still match.
        let mm = m * glam::DMat4::from_scale(DVec3::new(1.0, -1.0, 1.0));
        let t = decompose_matrix(&mm.to_cols_array()).expect("mirrored decomposes");
        let back = glam::DMat4::from_scale_rotation_translation(t.scale, t.rotation, t.translation);
        assert!(back.abs_diff_eq(mm, 1e-12));
        // Shear, projective and degenerate matrices are refused.
        let mut shear = glam::DMat4::IDENTITY.to_cols_array();
        shear[4] = 0.5;
        assert!(decompose_matrix(&shear)
            .unwrap_err()
            .contains("not orthogonal"));
        let mut proj = glam::DMat4::IDENTITY.to_cols_array();
        proj[3] = 0.5;
        assert!(decompose_matrix(&proj).unwrap_err().contains("not affine"));
        let mut zero = glam::DMat4::IDENTITY.to_cols_array();
        zero[5] = 0.0;
        assert!(decompose_matrix(&zero).unwrap_err().contains("zero axis"));

        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"nodes":[{{"name":"m","matrix":{:?}}}]}}"#,
            m.to_cols_array()
        );
        let rf = load(&json).expect("loads");
        let mut world = Vec::new();
        forward_kinematics(&rf.rig, &rf.rig.rest_pose(), &mut world);
        assert!(glam::DMat4::from(world[0]).abs_diff_eq(m, 1e-12));

        let e = err(
            r#"{"asset":{"version":"2.0"},"nodes":[{"name":"sheared","matrix":[1,0,0,0, 0.5,1,0,0, 0,0,1,0, 0,0,0,1]}]}"#,
        );
        assert!(
            e.contains("node 0 ('sheared'): matrix is not a TRS matrix"),
            "{e}"
        );
        let e = err(
            r#"{"asset":{"version":"2.0"},"nodes":[{"name":"both","translation":[1,0,0],"matrix":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}]}"#,
        );
        assert!(e.contains("node 0 ('both'): has both a matrix"), "{e}");
    }

    /// A two-joint skin with its inverse bind matrices in a data URI.
    fn skin_json(ibm_count: usize) -> String {
        let mut bytes = Vec::new();
        for k in 0..ibm_count {
            let m = glam::Mat4::from_translation(glam::Vec3::new(0.0, -(k as f32), 0.0));
            for v in m.to_cols_array() {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        let b64 = base64_encode(&bytes);
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0,3]}}],
            "nodes":[{{"name":"Armature","children":[1],"rotation":[0,0,0.7071067811865476,0.7071067811865476]}},
                     {{"name":"hip","children":[2]}},{{"name":"knee","translation":[0,1,0],"scale":[2,2,2]}},
                     {{"name":"body","mesh":0,"skin":0}}],
            "skins":[{{"name":"legs","joints":[2,1],"inverseBindMatrices":0,"skeleton":1}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":1,"JOINTS_0":2,"WEIGHTS_0":3}}}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":{ibm_count},"type":"MAT4"}},
                         {{"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}},
                         {{"componentType":5123,"count":3,"type":"VEC4"}},
                         {{"componentType":5126,"count":3,"type":"VEC4"}}],
            "bufferViews":[{{"buffer":0,"byteLength":{len}}}],
            "buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{b64}"}}]}}"#,
            len = bytes.len()
        )
    }

    fn base64_encode(b: &[u8]) -> String {
        use base64::Engine as _;
        base64::engine::general_purpose::STANDARD.encode(b)
    }

    #[test]
    fn small_skin_from_data_uri() {
        let rf = load(&skin_json(2)).expect("loads");
        let names: Vec<&str> = rf.rig.joints().iter().map(|j| j.name.as_str()).collect();
        // Armature is the hip's ancestor (kept, fixed); the mesh node is not a joint.
        assert_eq!(names, ["Armature", "hip", "knee"]);
        assert_eq!(rf.rig.joint(0).kind, JointKind::Fixed);
        assert_eq!(rf.skins.len(), 1);
        let s = &rf.skins[0];
        assert_eq!(s.name, "legs");
        assert_eq!(s.joints, vec![2, 1]);
        assert_eq!(s.skeleton, Some(1));
        assert_eq!(s.inverse_bind_matrices[1].w_axis.y, -1.0);
        // Default balls twist about the bone direction (+Y for the hip, leaf default for knee).
        match &rf.rig.joint(1).kind {
            JointKind::Ball { limits } => assert!((limits.twist_axis - DVec3::Y).length() < 1e-12),
            k => panic!("hip is {k:?}"),
        }
        assert_eq!(rf.rig.dof_count(), 6);
        assert_eq!(rf.joint_of_node[3], None);
    }

    #[test]
    fn skin_errors() {
        let e = err(&skin_json(1));
        assert!(
            e.contains(
                "skin 0 ('legs'): inverseBindMatrices accessor 0 has 1 elements for 2 joints"
            ),
            "{e}"
        );
        let j = skin_json(2).replace(r#""skeleton":1"#, r#""skeleton":2"#);
        let e = err(&j);
        assert!(
            e.contains("skeleton node 2 ('knee') is not an ancestor of joint node 1 ('hip')"),
            "{e}"
        );
        let j = skin_json(2).replace(r#""joints":[2,1]"#, r#""joints":[2,3]"#);
        let e = err(&j);
        assert!(e.contains("joints have no common root"), "{e}");
        let j = skin_json(2).replace(r#""joints":[2,1]"#, r#""joints":[]"#);
        assert!(err(&j).contains("joints is an empty array"));
    }

    #[test]
    fn structural_errors_name_objects() {
        let cases = [
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"a","children":[1]},{"name":"b","children":[0]}]}"#,
                "part of a cycle",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"children":[2]},{"children":[2]},{"name":"kid"}]}"#,
                "node 2 ('kid') is a child of both node 0 and node 1",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"r","rotation":[1,1,1,1]}]}"#,
                "node 0 ('r'): rotation is not a unit quaternion",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"t","translation":[1e39,0,0]}]}"#,
                "node 0 ('t'): translation[0]",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"c","children":[5]}]}"#,
                "node 0 ('c'): children[0] refers to node 5",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[]}"#,
                "nodes is an empty array",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"children":[1]},{}],"scenes":[{"nodes":[1]}]}"#,
                "scene 0: lists node 1, which is a child of node 0",
            ),
            (r#"{"asset":{"version":"1.0"}}"#, "asset.version 1.0"),
            (r#"{}"#, "asset is missing"),
            (r#"[]"#, "not an object"),
            (
                r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AA=="}]}"#,
                "buffer 0: byteLength is 4 but data URI has only 1 bytes",
            ),
            (
                r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"x.bin"}]}"#,
                "without a base folder",
            ),
        ];
        for (json, want) in cases {
            let e = err(json);
            assert!(e.starts_with("test.gltf: "), "{e}");
            assert!(e.contains(want), "{json}: {e} should contain {want}");
            assert!(!e.contains('\n'));
        }
    }

    #[test]
    fn deep_hierarchy_does_not_recurse() {
        let n = 20_000;
        let mut nodes = Vec::with_capacity(n);
        for i in 0..n {
            if i + 1 < n {
                nodes.push(format!(
                    r#"{{"children":[{}],"translation":[0,0.001,0]}}"#,
                    i + 1
                ));
            } else {
                nodes.push("{}".to_string());
            }
        }
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"nodes":[{}]}}"#,
            nodes.join(",")
        );
        let rf = load(&json).expect("loads");
        assert_eq!(rf.rig.len(), n);
    }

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

    #[test]
    fn skins_outside_the_loaded_scene_are_skipped() {
        let rf = load(
            r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]},{"nodes":[1,3]}],
            "nodes":[{"name":"prop"},{"name":"hip","children":[2]},{"name":"knee"},{"mesh":0,"skin":0}],
            "skins":[{"joints":[1,2]}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0,"JOINTS_0":1,"WEIGHTS_0":2}}]}],
            "accessors":[{"componentType":5126,"count":1,"type":"VEC3","min":[0,0,0],"max":[0,0,0]},
                         {"componentType":5121,"count":1,"type":"VEC4"},
                         {"componentType":5126,"count":1,"type":"VEC4"}]}"#,
        )
        .expect("loads");
        assert_eq!(rf.rig.len(), 1);
        assert_eq!(rf.rig.joint(0).name, "prop");
        assert!(rf.skins.is_empty());
        assert!(rf
            .warnings
            .iter()
            .any(|w| w.contains("skin 0") && w.contains("skipped")));
    }

    #[test]
    fn gltf_asset_hands_back_document_and_buffers() {
        let json = skin_json(2);
        let asset = load_gltf_from_slice(json.as_bytes(), None, "skin.gltf").expect("loads");
        assert_eq!(asset.document.skins().count(), 1);
        assert_eq!(asset.buffers.len(), 1);
        assert_eq!(asset.buffers[0].len(), 128);
        assert_eq!(asset.rig_file.rig.len(), 3);
    }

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
