//! The loader's entry points: a rig from a path or from bytes, with or without the `gltf`
//! crate's document, and the steps every load takes (container, JSON, checks, rig).

use std::path::{Path, PathBuf};

use super::container::split_container;
use super::error::{bad, LoadError, LoadErrorKind, R};
use super::guard::{contain, Panicked};
use super::hints::{asset_ik, vrm_roles};
use super::json::parse_json;
use super::parsed::Parsed;
use super::{GltfAsset, RigFile};
use crate::io::files::{self, FileRef, Folders};

/// Loads a rig from a `.gltf`, `.glb` or `.vrm` file; external buffers are read from the file's
/// folder (see [`crate::io::files`] for the rules).
pub fn load_rig(path: &Path) -> Result<RigFile, LoadError> {
    load_rig_allowing(path, &[])
}

/// Like [`load_rig`], with `allowed` folders that the file's references may reach besides its
/// own (`--allow-dir`).
pub fn load_rig_allowing(path: &Path, allowed: &[PathBuf]) -> Result<RigFile, LoadError> {
    let input = read_rig_input(path, allowed, None)?;
    let mut rf = load_rig_from_slice(&input.bytes, Some(&input.folders), &input.label)?;
    rf.path = path.to_path_buf();
    input.add_to(&mut rf);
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
    let input = read_rig_input(path, allowed, None)?;
    let mut asset = load_gltf_from_slice(&input.bytes, Some(&input.folders), &input.label)?;
    asset.rig_file.path = path.to_path_buf();
    input.add_to(&mut asset.rig_file);
    Ok(asset)
}

/// Like [`load_rig_from_slice`], and also hands back the `gltf::Document` and buffers.
pub fn load_gltf_from_slice(
    bytes: &[u8],
    folders: Option<&Folders>,
    label: &str,
) -> Result<GltfAsset, LoadError> {
    load_from_slice(bytes, folders, label)?
        .into_asset()
        .map_err(|(_, e)| e)
}

/// A file's rig, with what the `gltf` crate's document is made from (the JSON and the buffers'
/// data), so that the file is parsed once whether or not the document is wanted.
#[derive(Debug)]
pub struct Loaded<'b> {
    pub rig_file: RigFile,
    label: String,
    json: &'b [u8],
    buffers: Vec<Vec<u8>>,
}

impl Loaded<'_> {
    /// The asset (as [`load_gltf_from_slice`] makes it); when the `gltf` crate refuses the
    /// document, the rig file alone and why.
    pub fn into_asset(self) -> Result<GltfAsset, (Box<RigFile>, LoadError)> {
        match guarded(&self.label, || gltf_document(self.json)) {
            Ok(document) => Ok(GltfAsset {
                rig_file: self.rig_file,
                document,
                buffers: self.buffers,
            }),
            Err(e) => Err((Box::new(self.rig_file), e)),
        }
    }
}

/// Loads the rig from the bytes of a glTF or GLB file, as [`load_rig_from_slice`] does, keeping
/// what [`Loaded::into_asset`] needs for the `gltf` crate's document.
pub fn load_from_slice<'b>(
    bytes: &'b [u8],
    folders: Option<&Folders>,
    label: &str,
) -> Result<Loaded<'b>, LoadError> {
    let (rig_file, json, buffers) = load_parts(bytes, folders, label)?;
    Ok(Loaded {
        rig_file,
        label: label.to_string(),
        json,
        buffers,
    })
}

/// The bytes of a rig file (checked as [`files::read`] does), or the load error that says why
/// they cannot be read.
pub fn read_file(path: &Path) -> Result<files::ReadFile, LoadError> {
    files::read(path, files::Kind::Rig).map_err(|e| LoadError::file(&path.display().to_string(), e))
}

/// A rig file read and ready to load: a glTF / GLB / VRM file's bytes, or a URDF converted to a
/// GLB ([`crate::io::urdf`]), with every file read for it.
#[derive(Debug)]
pub struct RigInput {
    /// glTF or GLB bytes.
    pub bytes: Vec<u8>,
    /// Where the bytes' references resolve.
    pub folders: Folders,
    /// The path as given, for messages.
    pub label: String,
    /// The file itself first, then what a URDF refers to (meshes, packages, SRDF).
    pub inputs: Vec<FileRef>,
    /// What the URDF conversion found odd, one line each.
    pub warnings: Vec<String>,
    /// The URDF conversion's report (`None` for a glTF file).
    pub urdf: Option<UrdfReport>,
}

/// What a URDF's conversion found, beyond the rig.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UrdfReport {
    pub robot: String,
    pub meshes_found: usize,
    pub meshes_missing: Vec<String>,
    pub srdf: Option<PathBuf>,
    /// Per URDF joint (and each node of a planar joint), what the rig's kind does not say.
    pub joints: Vec<UrdfJointInfo>,
    /// Per URDF link, the rig node it became (its own name, or `name#link` where a joint has
    /// that name).
    pub links: Vec<(String, String)>,
}

/// A URDF joint's metadata: its URDF type and its `limit` element's velocity and effort.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UrdfJointInfo {
    /// The rig node.
    pub node: String,
    /// `revolute`, `continuous`, `prismatic`, `fixed`, `floating` or `planar`.
    pub urdf_type: String,
    pub velocity: Option<f64>,
    pub effort: Option<f64>,
}

impl UrdfReport {
    /// The metadata of rig node `node`, if it is a URDF joint's.
    #[must_use]
    pub fn joint(&self, node: &str) -> Option<&UrdfJointInfo> {
        self.joints.iter().find(|j| j.node == node)
    }

    /// Reads the per-node metadata from the converted document's `extras.urdf`.
    fn fill_from(&mut self, doc: &serde_json::Value) {
        let Some(nodes) = doc["nodes"].as_array() else {
            return;
        };
        for n in nodes {
            let name = n["name"].as_str().unwrap_or_default().to_string();
            let u = &n["extras"]["urdf"];
            match u["type"].as_str() {
                Some("link") => {
                    let link = u["link"].as_str().unwrap_or(&name).to_string();
                    self.links.push((link, name));
                }
                Some(t) => self.joints.push(UrdfJointInfo {
                    node: name,
                    urdf_type: t.to_string(),
                    velocity: u["velocity"].as_f64(),
                    effort: u["effort"].as_f64(),
                }),
                None => {}
            }
        }
    }
}

impl RigInput {
    /// Puts the inputs and warnings into the rig file loaded from these bytes.
    pub fn add_to(&self, rf: &mut RigFile) {
        rf.inputs.splice(0..0, self.inputs.iter().cloned());
        rf.warnings.splice(0..0, self.warnings.iter().cloned());
    }
}

/// Reads the rig file at `path` (counting bytes into `progress`, if given): a glTF, GLB or VRM
/// file as it is; a URDF (by name or content, [`crate::io::urdf::looks_like_urdf`]) converted.
/// `allowed`: folders its references may reach besides its own.
pub fn read_rig_input(
    path: &Path,
    allowed: &[PathBuf],
    progress: Option<&std::sync::atomic::AtomicU64>,
) -> Result<RigInput, LoadError> {
    let label = path.display().to_string();
    let read = match progress {
        Some(p) => files::read_counted(path, files::Kind::Rig, p),
        None => files::read(path, files::Kind::Rig),
    }
    .map_err(|e| LoadError::file(&label, e))?;
    let folders = Folders::beside(path, allowed);
    let file = read.file.described("the file the rig came from");
    if !crate::io::urdf::looks_like_urdf(path, &read.bytes) {
        return Ok(RigInput {
            bytes: read.bytes,
            folders,
            label,
            inputs: vec![file],
            warnings: Vec::new(),
            urdf: None,
        });
    }
    let c = crate::io::urdf::convert(path, &read.bytes, allowed)?;
    let mut inputs = vec![file];
    inputs.extend(c.inputs);
    Ok(RigInput {
        bytes: c.glb,
        folders,
        label,
        inputs,
        warnings: c.warnings,
        urdf: Some({
            let mut r = UrdfReport {
                robot: c.robot,
                meshes_found: c.meshes_found,
                meshes_missing: c.meshes_missing,
                srdf: c.srdf,
                ..UrdfReport::default()
            };
            r.fill_from(&c.json);
            r
        }),
    })
}

/// Runs `f`, turning an error or (as a last line of defence) a panic into a [`LoadError`].
fn guarded<T>(label: &str, f: impl FnOnce() -> R<T>) -> Result<T, LoadError> {
    match contain(f) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(kind)) => Err(LoadError::new(label, kind)),
        Err(Panicked(msg)) => Err(LoadError::new(
            label,
            LoadErrorKind::Internal(format!("panic while loading: {msg}")),
        )),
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
pub(super) fn load_parts<'b>(
    bytes: &'b [u8],
    folders: Option<&Folders>,
    label: &str,
) -> Result<Parts<'b>, LoadError> {
    guarded(label, || load_core(bytes, folders, label))
}

/// A rig file, the JSON it came from and the buffers' data.
type Parts<'b> = (RigFile, &'b [u8], Vec<Vec<u8>>);

fn load_core<'b>(bytes: &'b [u8], folders: Option<&Folders>, label: &str) -> R<Parts<'b>> {
    let mut warnings = Vec::new();
    let container = split_container(bytes, label, &mut warnings)?;
    let root = parse_json(container.json, &mut warnings)?;
    let doc = Parsed::parse(&root, &container, folders, warnings)?;
    let (mut rig_file, buffers) = doc.into_rig_file(label)?;
    rig_file.hints.named = vrm_roles(&root, &rig_file.joint_of_node);
    let asset = asset_ik(&root, &rig_file.rig);
    rig_file.z_up = asset.z_up;
    rig_file.hints.goals = asset.goals;
    if rig_file.pose.is_none() {
        // a robot opens in its SRDF's opening state
        rig_file.pose = asset.pose;
    }
    Ok((rig_file, container.json, buffers))
}

#[cfg(test)]
mod tests {
    use super::super::test_util::skin_json;
    use super::*;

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
    fn one_load_gives_the_rig_and_the_asset_or_why_not() {
        let json = skin_json(2);
        let loaded = load_from_slice(json.as_bytes(), None, "skin.gltf").expect("loads");
        assert_eq!(loaded.rig_file.rig.len(), 3);
        let asset = loaded.into_asset().expect("the gltf crate accepts it");
        assert_eq!(asset.document.skins().count(), 1);
        assert_eq!(asset.buffers[0].len(), 128);
        // an index written as 1.0 is valid JSON and glTF, but not to gltf-json
        let json =
            r#"{"asset":{"version":"2.0"},"nodes":[{"name":"a","children":[1.0]},{"name":"b"}]}"#;
        let loaded = load_from_slice(json.as_bytes(), None, "float.gltf").expect("the rig loads");
        let Err((rf, e)) = loaded.into_asset() else {
            panic!("the gltf crate should refuse it");
        };
        assert_eq!(rf.rig.joint(1).parent, Some(0));
        assert!(
            e.to_string().starts_with("float.gltf: the gltf crate"),
            "{e}"
        );
        let again = load_gltf_from_slice(json.as_bytes(), None, "float.gltf").expect_err("refused");
        assert_eq!(again.to_string(), e.to_string());
    }
}
