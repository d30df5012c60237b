//! Saving a rig posed: the source glTF with every joint's node set to its posed transform and
//! its joint metadata in `extras.ik` (the schema the loader reads, plus `extras.ik.rest`, the
//! node's rest transform; a bone tip the file gave in `extras.ik.tip` is kept), everything else in the file kept as it was (meshes, skins,
//! materials, animations, unknown extensions), written self-contained and atomically.
//!
//! Any glTF reader shows the saved pose (the nodes hold it); ik-playground reads the rest
//! transforms back from `extras.ik.rest` and the pose from the difference, so a reload gives the
//! same rig in the same pose.
//!
//! * `.glb` / `.vrm`: one binary chunk holding every buffer (4-byte aligned, buffer views
//!   re-pointed) and every external image (as a buffer view with its MIME type).
//! * `.gltf`: buffers and external images as base64 `data:` URIs.

use std::path::Path;

use base64::Engine;
use glam::{DQuat, DVec3};
use serde_json::{json, Map, Value};

use super::export::{ik_extras, mimic_json};
use super::load::load_parts;
use super::uri::{reference, Reference};
use super::LoadError;
use crate::io::files::{self, FileRef, Folders};
use crate::kinematics::{so3, JointKind, Motion, Rig, Trs};

/// Why a save failed.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error(transparent)]
    File(#[from] files::FileError),
    #[error("{0}")]
    Invalid(String),
}

/// What a save did besides writing (images it could not embed, and so on).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SaveReport {
    pub warnings: Vec<String>,
}

/// The output container, from the file name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    Gltf,
    Glb,
}

impl Container {
    /// `.glb` and `.vrm` are binary, `.gltf` JSON; anything else is refused.
    pub fn of(path: &Path) -> Result<Self, SaveError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("glb" | "vrm") => Ok(Self::Glb),
            Some("gltf") => Ok(Self::Gltf),
            _ => Err(SaveError::Invalid(format!(
                "{}: save as .glb, .vrm or .gltf",
                path.display()
            ))),
        }
    }
}

/// The local transform `L(q) = T·R·J(q)·S` of joint `i`, as TRS.
#[must_use]
pub fn posed_local(rig: &Rig, i: usize, q: &[f64]) -> Trs {
    let j = rig.joint(i);
    let r = rig.dof_range(i);
    let rest = j.rest;
    let rot = |v: &[f64]| so3::exp(DVec3::new(v[0], v[1], v[2]));
    let (t, rq): (DVec3, DQuat) = match &j.kind {
        JointKind::Fixed => (rest.translation, rest.rotation),
        JointKind::Revolute { axis, .. } => (
            rest.translation,
            rest.rotation * DQuat::from_axis_angle(*axis, q[r.start]),
        ),
        JointKind::Prismatic { axis, .. } => (
            rest.translation + rest.rotation * (*axis * q[r.start]),
            rest.rotation,
        ),
        JointKind::Ball { .. } => (rest.translation, rest.rotation * rot(&q[r.clone()])),
        JointKind::Free => (
            rest.translation
                + rest.rotation * DVec3::new(q[r.start], q[r.start + 1], q[r.start + 2]),
            rest.rotation * rot(&q[r.start + 3..r.end]),
        ),
        // a follower at its derived value
        JointKind::Mimic { motion, axis, .. } => {
            let v = rig.joint_value(i, q).unwrap_or(0.0);
            match motion {
                Motion::Revolute => (
                    rest.translation,
                    rest.rotation * DQuat::from_axis_angle(*axis, v),
                ),
                Motion::Prismatic => (
                    rest.translation + rest.rotation * (*axis * v),
                    rest.rotation,
                ),
            }
        }
    };
    Trs {
        translation: t,
        rotation: rq.normalize(),
        scale: rest.scale,
    }
}

fn trs_json(t: &Trs) -> Value {
    json!({
        "translation": t.translation.to_array(),
        "rotation": t.rotation.to_array(),
        "scale": t.scale.to_array(),
    })
}

/// The saved document (JSON and, for GLB, the binary chunk) of `source` with `rig` (whose joints
/// are the source's, kinds possibly edited) posed at `q`.
pub fn posed_document(
    source: &[u8],
    folders: Option<&Folders>,
    label: &str,
    rig: &Rig,
    q: &[f64],
    container: Container,
) -> Result<(Value, Vec<u8>, SaveReport), SaveError> {
    let (loaded, json_bytes, buffers) = load_parts(source, folders, label)?;
    let mut report = SaveReport::default();
    if loaded.rig.len() != rig.len() {
        return Err(SaveError::Invalid(format!(
            "{label}: the rig has {} joints but the file makes {}",
            rig.len(),
            loaded.rig.len()
        )));
    }
    rig.check_pose(q)
        .map_err(|e| SaveError::Invalid(format!("{label}: {e}")))?;
    let mut doc: Value = serde_json::from_slice(json_bytes)
        .map_err(|e| SaveError::Invalid(format!("{label}: invalid JSON: {e}")))?;
    let Some(root) = doc.as_object_mut() else {
        return Err(SaveError::Invalid(format!("{label}: not a JSON object")));
    };
    pose_nodes(root, rig, q, &mut report);
    if let Some(asset) = root.get_mut("asset").and_then(Value::as_object_mut) {
        asset.insert("generator".into(), json!("ik-playground (posed)"));
    }
    let images = external_images(root, folders, &mut report);
    let declared = declared_lengths(root);
    check_buffers_read(root, &declared, &buffers, label)?;
    let data_of = |k: usize| -> Vec<u8> {
        let mut d = buffers.get(k).cloned().unwrap_or_default();
        // a buffer whose data the loader did not need (or could not have) keeps its size
        let want = declared.get(k).copied().unwrap_or(0);
        if d.len() < want {
            d.resize(want, 0);
        }
        d
    };
    let bin = match container {
        Container::Gltf => {
            embed_as_data_uris(root, data_of, &images);
            Vec::new()
        }
        Container::Glb => embed_in_bin_chunk(root, declared.len(), data_of, &images, label)?,
    };
    Ok((doc, bin, report))
}

/// The encoded bytes and MIME type of an external image, to embed.
type Embedded = Option<(Vec<u8>, String)>;

/// Sets every joint's node to its posed TRS, with the joint's metadata and rest transform in
/// `extras.ik`.
fn pose_nodes(root: &mut Map<String, Value>, rig: &Rig, q: &[f64], report: &mut SaveReport) {
    let Some(nodes) = root.get_mut("nodes").and_then(Value::as_array_mut) else {
        return;
    };
    for (i, joint) in rig.joints().iter().enumerate() {
        let Some(n) = joint.source_node else { continue };
        let Some(node) = nodes.get_mut(n).and_then(Value::as_object_mut) else {
            continue;
        };
        let had_ik = node.get("extras").and_then(|e| e.get("ik")).is_some();
        let posed = posed_local(rig, i, q);
        node.remove("matrix");
        node.insert("translation".into(), json!(posed.translation.to_array()));
        node.insert("rotation".into(), json!(posed.rotation.to_array()));
        node.insert("scale".into(), json!(posed.scale.to_array()));
        if matches!(joint.kind, JointKind::Fixed) && !had_ik {
            continue;
        }
        // the file's own bone tip (`extras.ik.tip`, where goals grab a childless bone) is
        // kept: the kind's metadata replaces the rest of `extras.ik`
        let tip = node
            .get("extras")
            .and_then(|e| e.get("ik"))
            .and_then(|ik| ik.get("tip"))
            .cloned();
        let mut ik = ik_extras(rig, i);
        if let Some(o) = ik.as_object_mut() {
            o.insert("rest".into(), trs_json(&joint.rest));
            if let Some(t) = tip {
                o.insert("tip".into(), t);
            }
        }
        match node.get_mut("extras") {
            Some(Value::Object(e)) => {
                e.insert("ik".into(), ik);
            }
            Some(other) => {
                report.warnings.push(format!(
                    "node {n}: its extras were {}, not an object; they are kept under extras.value",
                    if other.is_array() {
                        "an array"
                    } else {
                        "a value"
                    }
                ));
                let old = other.take();
                *other = json!({ "value": old, "ik": ik });
            }
            None => {
                node.insert("extras".into(), json!({ "ik": ik }));
            }
        }
    }
}

/// Per image, the bytes of the external file it refers to (embedded by the caller), or `None`
/// with a warning when it cannot be read (`None` too for `data:` URIs, which stay as they are).
fn external_images(
    root: &Map<String, Value>,
    folders: Option<&Folders>,
    report: &mut SaveReport,
) -> Vec<Embedded> {
    let mut images: Vec<Embedded> = Vec::new();
    let mut image_bytes: u64 = 0;
    let Some(list) = root.get("images").and_then(Value::as_array) else {
        return images;
    };
    for (k, img) in list.iter().enumerate() {
        let uri = img.get("uri").and_then(Value::as_str);
        let rel = match uri.map(reference) {
            Some(Ok(Reference::File(rel))) => rel,
            // data: URIs stay as they are
            None | Some(Ok(Reference::Data)) => {
                images.push(None);
                continue;
            }
            // nothing else is ever read
            Some(Ok(Reference::Other(_))) | Some(Err(_)) => {
                report.warnings.push(format!(
                    "image {k}: '{}' is not a file reference that is read; its URI is kept \
                     as it was",
                    uri.unwrap_or_default().escape_debug()
                ));
                images.push(None);
                continue;
            }
        };
        let u = uri.unwrap_or_default();
        let read = folders
            .ok_or_else(|| "there is no folder to read it from".to_string())
            .and_then(|f| f.resolve(&rel))
            .and_then(|p| files::read(&p, files::Kind::Image).map_err(|e| e.problem))
            .and_then(|r| {
                image_bytes = image_bytes.saturating_add(r.bytes.len() as u64);
                if image_bytes > files::MAX_IMAGES_TOTAL {
                    Err(format!(
                        "the images together are more than {}, the most a rig may have",
                        files::human_bytes(files::MAX_IMAGES_TOTAL)
                    ))
                } else {
                    Ok(r)
                }
            });
        match read {
            Ok(files::ReadFile { bytes, .. }) => {
                images.push(Some((bytes, mime_of(&rel).to_string())));
            }
            Err(e) => {
                report.warnings.push(format!(
                    "image {k}: '{}' could not be read ({e}); its URI is kept as it was",
                    u.escape_debug()
                ));
                images.push(None);
            }
        }
    }
    images
}

/// The MIME type of an image file, from its name.
fn mime_of(rel: &str) -> &'static str {
    let lower = rel.to_ascii_lowercase();
    if lower.ends_with(".png") {
        "image/png"
    } else if lower.ends_with(".jpg") || lower.ends_with(".jpeg") {
        "image/jpeg"
    } else if lower.ends_with(".webp") {
        "image/webp"
    } else {
        "application/octet-stream"
    }
}

/// Each buffer's `byteLength` (0 where it has none).
fn declared_lengths(root: &Map<String, Value>) -> Vec<usize> {
    root.get("buffers")
        .and_then(Value::as_array)
        .map(|bs| {
            bs.iter()
                .map(|b| {
                    b.get("byteLength")
                        .and_then(Value::as_u64)
                        .and_then(|n| usize::try_from(n).ok())
                        .unwrap_or(0)
                })
                .collect()
        })
        .unwrap_or_default()
}

/// A buffer the loader could not read (a placeholder, an http: URI) cannot be embedded: saving
/// it as zeros would write a broken file that looks whole.
fn check_buffers_read(
    root: &Map<String, Value>,
    declared: &[usize],
    buffers: &[Vec<u8>],
    label: &str,
) -> Result<(), SaveError> {
    let Some(k) = declared
        .iter()
        .enumerate()
        .position(|(k, &len)| len > 0 && buffers.get(k).is_none_or(Vec::is_empty))
    else {
        return Ok(());
    };
    let uri = root
        .get("buffers")
        .and_then(|b| b.get(k))
        .and_then(|b| b.get("uri"))
        .and_then(Value::as_str)
        .map_or_else(
            || "no uri".to_string(),
            |u| format!("'{}'", u.escape_debug()),
        );
    Err(SaveError::Invalid(format!(
        "{label}: buffer {k} ({uri}) was not read, so the posed rig cannot be written \
         self-contained"
    )))
}

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// `.gltf`: every buffer (`data_of` gives its bytes) and every external image as a base64
/// `data:` URI.
fn embed_as_data_uris(
    root: &mut Map<String, Value>,
    data_of: impl Fn(usize) -> Vec<u8>,
    images: &[Embedded],
) {
    if let Some(bs) = root.get_mut("buffers").and_then(Value::as_array_mut) {
        for (k, b) in bs.iter_mut().enumerate() {
            if let Some(o) = b.as_object_mut() {
                let data = data_of(k);
                o.insert("byteLength".into(), json!(data.len()));
                o.insert(
                    "uri".into(),
                    json!(format!(
                        "data:application/octet-stream;base64,{}",
                        b64(&data)
                    )),
                );
            }
        }
    }
    if let Some(list) = root.get_mut("images").and_then(Value::as_array_mut) {
        for (img, got) in list.iter_mut().zip(images) {
            if let (Some(o), Some((bytes, mime))) = (img.as_object_mut(), got) {
                o.insert(
                    "uri".into(),
                    json!(format!("data:{mime};base64,{}", b64(bytes))),
                );
            }
        }
    }
}

/// `.glb`: the `count` buffers (`data_of` gives their bytes) one after the other in the binary
/// chunk, 4-byte aligned, their views re-pointed, and every external image as a view of its
/// own; gives the chunk.
fn embed_in_bin_chunk(
    root: &mut Map<String, Value>,
    count: usize,
    data_of: impl Fn(usize) -> Vec<u8>,
    images: &[Embedded],
    label: &str,
) -> Result<Vec<u8>, SaveError> {
    let mut bin = Vec::new();
    let mut base = Vec::with_capacity(count);
    for k in 0..count {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        base.push(bin.len());
        bin.extend_from_slice(&data_of(k));
    }
    if let Some(views) = root.get_mut("bufferViews").and_then(Value::as_array_mut) {
        for v in views.iter_mut().filter_map(Value::as_object_mut) {
            let b = v
                .get("buffer")
                .and_then(Value::as_u64)
                .and_then(|b| usize::try_from(b).ok())
                .unwrap_or(0);
            let off = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0);
            let shifted = base.get(b).copied().unwrap_or(0) as u64 + off;
            v.insert("buffer".into(), json!(0));
            v.insert("byteOffset".into(), json!(shifted));
        }
    }
    let mut new_views = Vec::new();
    if let Some(list) = root.get_mut("images").and_then(Value::as_array_mut) {
        for (img, got) in list.iter_mut().zip(images) {
            if let (Some(o), Some((bytes, mime))) = (img.as_object_mut(), got) {
                while bin.len() % 4 != 0 {
                    bin.push(0);
                }
                new_views.push((bin.len(), bytes.len()));
                bin.extend_from_slice(bytes);
                o.remove("uri");
                o.insert("mimeType".into(), json!(mime));
            }
        }
    }
    if !new_views.is_empty() {
        add_image_views(root, &new_views, images, label)?;
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    if bin.is_empty() {
        root.remove("buffers");
    } else {
        root.insert("buffers".into(), json!([{ "byteLength": bin.len() }]));
    }
    Ok(bin)
}

/// Appends a buffer view for each embedded image (`new_views`: offset and length in the binary
/// chunk) and points the image at it (by order of appearance).
fn add_image_views(
    root: &mut Map<String, Value>,
    new_views: &[(usize, usize)],
    images: &[Embedded],
    label: &str,
) -> Result<(), SaveError> {
    let views = root
        .entry("bufferViews")
        .or_insert_with(|| json!([]))
        .as_array_mut()
        .ok_or_else(|| SaveError::Invalid(format!("{label}: bufferViews is not an array")))?;
    let first = views.len();
    for &(off, len) in new_views {
        views.push(json!({"buffer": 0, "byteOffset": off, "byteLength": len}));
    }
    if let Some(list) = root.get_mut("images").and_then(Value::as_array_mut) {
        let mut next = first;
        for (img, got) in list.iter_mut().zip(images) {
            if got.is_some() {
                if let Some(o) = img.as_object_mut() {
                    o.insert("bufferView".into(), json!(next));
                }
                next += 1;
            }
        }
    }
    Ok(())
}

/// The GLB container of `json` and `bin`.
pub fn glb_bytes(json: &Value, bin: &[u8]) -> Result<Vec<u8>, SaveError> {
    let mut j = json.to_string().into_bytes();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let with_bin = !bin.is_empty();
    let total = 12 + 8 + j.len() + if with_bin { 8 + bin.len() } else { 0 };
    if u32::try_from(total).is_err() {
        return Err(SaveError::Invalid(format!(
            "the posed rig would be {} bytes, more than a GLB can hold (4 GiB); save it as .gltf",
            total
        )));
    }
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    if with_bin {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(bin);
    }
    Ok(out)
}

/// The bytes of `rig` posed at `q` (see the module docs) as `container`. `source` is the file
/// the rig was loaded from (`folders` where its external buffers and images are).
pub fn posed_bytes(
    source: &[u8],
    folders: Option<&Folders>,
    label: &str,
    rig: &Rig,
    q: &[f64],
    container: Container,
) -> Result<(Vec<u8>, SaveReport), SaveError> {
    let (json, bin, report) = posed_document(source, folders, label, rig, q, container)?;
    let bytes = match container {
        Container::Glb => glb_bytes(&json, &bin)?,
        Container::Gltf => {
            let mut s = serde_json::to_string_pretty(&json)
                .map_err(|e| SaveError::Invalid(format!("{label}: {e}")))?
                .into_bytes();
            s.push(b'\n');
            s
        }
    };
    Ok((bytes, report))
}

/// Saves `rig` posed at `q` to `out`, atomically (see [`posed_bytes`]), never over any of
/// `inputs` (the rig's own files: [`super::RigFile::inputs`]; leave the source out of them
/// to write over it, after asking the user).
#[allow(clippy::too_many_arguments)]
pub fn save_posed(
    source: &[u8],
    folders: Option<&Folders>,
    label: &str,
    rig: &Rig,
    q: &[f64],
    out: &Path,
    inputs: &[FileRef],
) -> Result<SaveReport, SaveError> {
    let container = Container::of(out)?;
    let mut outputs = files::Outputs::new(inputs.iter().cloned());
    outputs.add(out)?;
    let (bytes, report) = posed_bytes(source, folders, label, rig, q, container)?;
    outputs.write(&[&bytes])?;
    Ok(report)
}

/// The pose as JSON (`ik-playground-pose/1`): the DOF names and values in the rig's order, and
/// per joint with values its kind and values. A mimic follower, which owns no DOF, is listed
/// in `joints` only, with its derived value (`"q": [value]`) and its `"mimic"` (leader name,
/// multiplier, offset).
#[must_use]
pub fn pose_json(rig: &Rig, q: &[f64], rig_label: &str) -> Value {
    let joints: Vec<Value> = rig
        .joints()
        .iter()
        .enumerate()
        .filter(|(i, j)| !rig.dof_range(*i).is_empty() || j.kind.mimic().is_some())
        .map(|(i, j)| {
            let mut v = json!({
                "name": j.name,
                "kind": j.kind.name(),
                "q": match &j.kind {
                    JointKind::Mimic { .. } => rig.joint_value(i, q).into_iter().collect(),
                    _ => q[rig.dof_range(i)].to_vec(),
                },
            });
            if let JointKind::Mimic { mimic, .. } = &j.kind {
                v["mimic"] = mimic_json(rig, mimic);
            }
            v
        })
        .collect();
    json!({
        "format": "ik-playground-pose/1",
        "rig": rig_label,
        "dofs": rig.dof_names(),
        "q": q,
        "joints": joints,
    })
}
