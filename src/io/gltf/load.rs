//! The loader's entry points: a rig from a path or from bytes, with or without the `gltf`
//! crate's document, and the steps every load takes (container, JSON, checks, rig).

use std::path::Path;

use super::container::split_container;
use super::error::{bad, LoadError, LoadErrorKind, R};
use super::guard::{contain, Panicked};
use super::hints::{asset_ik, vrm_roles};
use super::json::parse_json;
use super::parsed::Parsed;
use super::{GltfAsset, RigFile};
use crate::io::files::{self, Folders};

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
