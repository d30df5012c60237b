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

mod accessors;
pub mod animation;
mod buffers;
mod container;
mod error;
pub mod export;
mod extras;
mod guard;
mod hints;
mod json;
mod load;
pub mod mesh;
mod nodes;
mod parsed;
pub mod save;
mod skeleton;
pub mod skinning;
mod uri;
mod validate;

use std::path::PathBuf;

use glam::DMat4;

use super::files::{FileRef, Folders};
use crate::ik::Hints;
use crate::kinematics::Rig;

pub use error::{LoadError, LoadErrorKind};
pub use extras::{body_json, parse_ik_extras, parse_ik_mimic, MimicSpec};
pub(crate) use guard::contain;
pub use guard::Panicked;
pub use json::MAX_JSON_VALUES;
pub use load::{load_from_slice, load_gltf_from_slice, load_rig_from_slice, read_file, Loaded};
pub use parsed::MAX_NODES;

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
    /// nodes; the skinned mesh's, once [`skinning::add_body_hints`] has read it), and the
    /// joints a VRM humanoid names.
    pub hints: Hints,
    /// The file says it is Z up (`asset.extras.ik.up = "z"`, as a converted URDF does); the
    /// camera then takes Z as up.
    pub z_up: bool,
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

#[cfg(test)]
pub(super) mod test_util {
    //! What the unit tests of the loader's parts share: loading a JSON text, its error, and a
    //! small skinned file.

    use super::{load_rig_from_slice, LoadError, RigFile};

    pub(super) fn load(json: &str) -> Result<RigFile, LoadError> {
        load_rig_from_slice(json.as_bytes(), None, "test.gltf")
    }

    pub(super) fn err(json: &str) -> String {
        match load(json) {
            Ok(_) => panic!("expected an error for {json}"),
            Err(e) => e.to_string(),
        }
    }

    /// A two-joint skin with its inverse bind matrices in a data URI.
    pub(super) fn skin_json(ibm_count: usize) -> String {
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
}
