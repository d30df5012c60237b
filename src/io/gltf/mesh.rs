//! The meshes of a loaded file, ready to draw and to skin: per primitive its positions and
//! normals, every JOINTS_n / WEIGHTS_n set (u8 and u16 indices, weights normalised over all
//! sets), indices, base colour factor and texture coordinates; skinned primitives name their
//! skin, rigid ones the rig joint they move with (the nearest joint at or above their node);
//! and the bytes of the file's images. How they are skinned: [`super::skinning`].

use glam::{DAffine3, DMat4};

use super::guard::contain;
use super::uri::{reference, split_data_uri, Reference};
use super::GltfAsset;
use crate::io::files;

/// One primitive of a mesh instance (a mesh on a node).
#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    /// The node the mesh hangs on.
    pub node: usize,
    /// That node's world transform in the file's rest pose (skinned vertices are modelled in
    /// its frame: at the bind pose skinning maps them to `node_world · v`).
    pub node_world: DAffine3,
    /// Index into [`super::RigFile::skins`] of the skin deforming it; `None`: rigid.
    pub skin: Option<usize>,
    /// For rigid primitives: the rig joint it moves with and its node's fixed offset below it.
    pub rigid: Option<(usize, DAffine3)>,
    pub positions: Vec<[f32; 3]>,
    /// Empty when the file has none.
    pub normals: Vec<[f32; 3]>,
    /// Per vertex up to 4·sets influences `(index into the skin's joints, weight)`, weights
    /// summing to 1 (empty for rigid primitives).
    pub influences: Vec<Vec<(u32, f32)>>,
    /// Triangle list (generated 0..n when the file has no indices).
    pub indices: Vec<u32>,
    pub base_color: [f32; 4],
    /// The material is double-sided (else back faces are culled).
    pub double_sided: bool,
    /// TEXCOORD_0, empty when absent.
    pub uv: Vec<[f32; 2]>,
    /// The base colour texture's image index, if any.
    pub image: Option<usize>,
    /// Collision geometry (the primitive marked `extras.urdf.collision`, as a URDF's
    /// `<collision>` shapes are converted), drawn only when asked for, translucent.
    pub collision: bool,
}

/// Why a file's meshes could not be read (the rig itself may still be fine).
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// A primitive the `gltf` crate's readers would misread.
    #[error("{label}: mesh {mesh} primitive {primitive}: {what}")]
    Primitive {
        label: String,
        mesh: usize,
        primitive: usize,
        what: String,
    },
    /// The `gltf` crate's readers panicked on data the checks did not foresee.
    #[error("{label}: its meshes could not be read (malformed data)")]
    Malformed { label: String },
}

/// Every triangle primitive of every mesh instance of the loaded scene (read through the
/// module's panic guard: malformed data is an error, never a panic).
pub fn primitives(asset: &GltfAsset) -> Result<Vec<Primitive>, MeshError> {
    let label = asset.rig_file.path.display().to_string();
    contain(|| read_primitives(asset, &label)).unwrap_or_else(|_| {
        Err(MeshError::Malformed {
            label: label.clone(),
        })
    })
}

fn read_primitives(asset: &GltfAsset, label: &str) -> Result<Vec<Primitive>, MeshError> {
    let rf = &asset.rig_file;
    let doc = &asset.document;
    let tree = Tree::new(doc);
    let mut out = Vec::new();
    for node in doc.nodes() {
        let Some(mesh) = node.mesh() else { continue };
        // only nodes of the loaded scene: those with a joint at or above them
        let (joint, offset) = tree.joint_above(node.index(), &rf.joint_of_node);
        let skin = node
            .skin()
            .and_then(|s| rf.skins.iter().position(|k| k.source_skin == s.index()));
        if joint.is_none() && skin.is_none() {
            continue;
        }
        let instance = Instance {
            node: node.index(),
            node_world: tree.global(node.index()),
            skin: skin.map(|k| (k, rf.skins[k].joints.len())),
            rigid: if skin.is_none() {
                joint.map(|j| (j, offset))
            } else {
                None
            },
        };
        for (pi, prim) in mesh.primitives().enumerate() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let err = |what: String| MeshError::Primitive {
                label: label.to_string(),
                mesh: mesh.index(),
                primitive: pi,
                what,
            };
            if let Some(p) = read_primitive(asset, &prim, &instance).map_err(err)? {
                out.push(p);
            }
        }
    }
    Ok(out)
}

/// The node hierarchy as the `gltf` crate reads it, for rigid meshes on nodes that are not
/// joints.
struct Tree<'d> {
    doc: &'d gltf::Document,
    parent: Vec<Option<usize>>,
}

impl<'d> Tree<'d> {
    fn new(doc: &'d gltf::Document) -> Self {
        let mut parent = vec![None; doc.nodes().len()];
        for n in doc.nodes() {
            for c in n.children() {
                parent[c.index()] = Some(n.index());
            }
        }
        Self { doc, parent }
    }

    /// Node `n`'s local transform.
    fn local(&self, n: usize) -> DAffine3 {
        self.doc.nodes().nth(n).map_or(DAffine3::IDENTITY, |nn| {
            DAffine3::from_mat4(DMat4::from_cols_array_2d(
                &nn.transform().matrix().map(|c| c.map(f64::from)),
            ))
        })
    }

    /// Node `n`'s world transform.
    fn global(&self, n: usize) -> DAffine3 {
        let mut m = self.local(n);
        let mut at = self.parent[n];
        let mut guard = 0;
        while let Some(p) = at {
            m = self.local(p) * m;
            at = self.parent[p];
            guard += 1;
            if guard > self.parent.len() {
                break;
            }
        }
        m
    }

    /// The rig joint at or above node `n` and `n`'s fixed offset below it (`None`: no joint).
    fn joint_above(&self, n: usize, joint_of_node: &[Option<usize>]) -> (Option<usize>, DAffine3) {
        let mut offset = DAffine3::IDENTITY;
        let mut at = Some(n);
        while let Some(n) = at {
            if let Some(Some(j)) = joint_of_node.get(n) {
                return (Some(*j), offset);
            }
            offset = self.local(n) * offset;
            at = self.parent[n];
        }
        (None, offset)
    }
}

/// A mesh instance: the node its mesh hangs on, and what moves it.
struct Instance {
    node: usize,
    node_world: DAffine3,
    /// The skin deforming it (index into the rig file's skins) and the skin's joint count.
    skin: Option<(usize, usize)>,
    rigid: Option<(usize, DAffine3)>,
}

/// One triangle primitive of a mesh instance; `None` when it has no positions.
fn read_primitive(
    asset: &GltfAsset,
    prim: &gltf::Primitive<'_>,
    instance: &Instance,
) -> Result<Option<Primitive>, String> {
    let tex_set = prim
        .material()
        .pbr_metallic_roughness()
        .base_color_texture()
        .map(|t| t.tex_coord());
    check_accessor_types(prim, instance.skin.is_some(), tex_set)?;
    let reader = prim.reader(|b| asset.buffers.get(b.index()).map(Vec::as_slice));
    let Some(pos) = reader.read_positions() else {
        return Ok(None);
    };
    let positions: Vec<[f32; 3]> = pos.collect();
    let n = positions.len();
    let normals: Vec<[f32; 3]> = reader
        .read_normals()
        .map(Iterator::collect)
        .filter(|v: &Vec<[f32; 3]>| v.len() == n)
        .unwrap_or_default();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..u32::try_from(n).map_err(|_| "too many vertices".to_string())?).collect(),
    };
    if let Some(bad) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(format!("index {bad} is out of range ({n} vertices)"));
    }
    let influences = match instance.skin {
        Some((_, joints_len)) => influences(&reader, n, joints_len)?,
        None => Vec::new(),
    };
    let pbr = prim.material().pbr_metallic_roughness();
    let tex = pbr.base_color_texture();
    let uv: Vec<[f32; 2]> = tex
        .as_ref()
        .and_then(|t| reader.read_tex_coords(t.tex_coord()))
        .map(|t| t.into_f32().collect())
        .filter(|v: &Vec<[f32; 2]>| v.len() == n)
        .unwrap_or_default();
    let collision = prim.extras().as_ref().is_some_and(|raw| {
        serde_json::from_str::<serde_json::Value>(raw.get())
            .ok()
            .is_some_and(|v| v["urdf"]["collision"] == serde_json::Value::Bool(true))
    });
    Ok(Some(Primitive {
        node: instance.node,
        node_world: instance.node_world,
        skin: instance.skin.map(|(k, _)| k),
        rigid: instance.rigid,
        positions,
        normals,
        influences,
        indices,
        base_color: pbr.base_color_factor(),
        double_sided: prim.material().double_sided(),
        image: tex
            .map(|t| t.texture().source().index())
            .filter(|_| !uv.is_empty()),
        uv,
        collision,
    }))
}

/// Per vertex (of `n`) its influences from every JOINTS_n / WEIGHTS_n set, the weights
/// normalised (none where they do not sum to a positive number); joint indices must lie within
/// the skin's `joints_len`.
fn influences<'a, 's, F>(
    reader: &gltf::mesh::Reader<'a, 's, F>,
    n: usize,
    joints_len: usize,
) -> Result<Vec<Vec<(u32, f32)>>, String>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let mut influences: Vec<Vec<(u32, f32)>> = vec![Vec::new(); n];
    let mut set = 0;
    while let (Some(js), Some(ws)) = (reader.read_joints(set), reader.read_weights(set)) {
        let js: Vec<[u16; 4]> = js.into_u16().collect();
        let ws: Vec<[f32; 4]> = ws.into_f32().collect();
        if js.len() != n || ws.len() != n {
            return Err(format!(
                "JOINTS_{set} / WEIGHTS_{set} do not have one entry per vertex"
            ));
        }
        for (v, (j4, w4)) in js.iter().zip(&ws).enumerate() {
            for (&j, &w) in j4.iter().zip(w4) {
                if w > 0.0 {
                    if usize::from(j) >= joints_len {
                        return Err(format!(
                            "vertex {v}: JOINTS_{set} names joint {j}, but the skin has {joints_len}"
                        ));
                    }
                    influences[v].push((u32::from(j), w));
                }
            }
        }
        set += 1;
    }
    for inf in &mut influences {
        let sum: f32 = inf.iter().map(|(_, w)| w).sum();
        if sum > 0.0 && sum.is_finite() {
            for (_, w) in inf.iter_mut() {
                *w /= sum;
            }
        } else {
            inf.clear();
        }
    }
    Ok(influences)
}

/// The attributes this module reads (the weights only of skinned meshes, the texture coordinates
/// only of the base colour texture's set), and the indices, have the types glTF allows them (the
/// `gltf` crate's readers assume so, and its validation does not check).
fn check_accessor_types(
    prim: &gltf::Primitive<'_>,
    skinned: bool,
    tex_set: Option<u32>,
) -> Result<(), String> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    use gltf::Semantic;
    let ok = |what: String, acc: &gltf::Accessor<'_>, dims: D, types: &[T]| {
        if acc.dimensions() == dims && types.contains(&acc.data_type()) {
            Ok(())
        } else {
            Err(format!(
                "{what} is {:?} {:?}; glTF wants {dims:?} of {}",
                acc.dimensions(),
                acc.data_type(),
                types
                    .iter()
                    .map(|t| format!("{t:?}"))
                    .collect::<Vec<_>>()
                    .join(" or ")
            ))
        }
    };
    for (semantic, acc) in prim.attributes() {
        match semantic {
            Semantic::Positions => ok("POSITION".into(), &acc, D::Vec3, &[T::F32])?,
            Semantic::Normals => ok("NORMAL".into(), &acc, D::Vec3, &[T::F32])?,
            Semantic::TexCoords(k) if tex_set == Some(k) => {
                ok(
                    format!("TEXCOORD_{k}"),
                    &acc,
                    D::Vec2,
                    &[T::F32, T::U8, T::U16],
                )?;
            }
            Semantic::Joints(k) if skinned => {
                ok(format!("JOINTS_{k}"), &acc, D::Vec4, &[T::U8, T::U16])?;
            }
            Semantic::Weights(k) if skinned => {
                ok(
                    format!("WEIGHTS_{k}"),
                    &acc,
                    D::Vec4,
                    &[T::F32, T::U8, T::U16],
                )?;
            }
            _ => {}
        }
    }
    if let Some(acc) = prim.indices() {
        ok(
            "the indices".into(),
            &acc,
            D::Scalar,
            &[T::U8, T::U16, T::U32],
        )?;
    }
    Ok(())
}

/// The encoded bytes (PNG, JPEG, …) of image `image` of the asset and its MIME type when the
/// file names one: from a buffer view, a `data:` URI or a file beside the glTF.
pub fn image_bytes(asset: &GltfAsset, image: usize) -> Result<(Vec<u8>, Option<String>), String> {
    // Read the JSON itself: the `gltf` crate's `Image::source` unwraps a missing `uri` or
    // `mimeType`, which its validation lets through.
    let root = asset.document.as_json();
    let img = root
        .images
        .get(image)
        .ok_or_else(|| format!("image {image} does not exist"))?;
    let mime = img.mime_type.as_ref().map(|m| m.0.clone());
    if let Some(view) = img.buffer_view {
        let view = root
            .buffer_views
            .get(view.value())
            .ok_or_else(|| format!("image {image}: buffer view {} does not exist", view.value()))?;
        let data = asset
            .buffers
            .get(view.buffer.value())
            .filter(|b| !b.is_empty())
            .ok_or_else(|| format!("image {image}: its buffer is not available"))?;
        let start = view.byte_offset.map_or(0, |o| o.0 as usize);
        let end = start
            .checked_add(view.byte_length.0 as usize)
            .filter(|&e| e <= data.len())
            .ok_or_else(|| format!("image {image}: its buffer view is out of range"))?;
        return Ok((data[start..end].to_vec(), mime));
    }
    let uri = img
        .uri
        .as_deref()
        .ok_or_else(|| format!("image {image} has neither a uri nor a bufferView"))?;
    let rel = match reference(uri).map_err(|e| format!("image {image}: {e}"))? {
        Reference::Data => {
            let (media, bytes) = split_data_uri(uri).map_err(|e| format!("image {image}: {e}"))?;
            let mime = mime.or_else(|| (!media.is_empty()).then_some(media));
            return Ok((bytes, mime));
        }
        Reference::Other(s) => {
            return Err(format!(
                "image {image}: '{}' is a {s}: URI, which is never read",
                uri.escape_debug()
            ))
        }
        Reference::File(rel) => rel,
    };
    let folders = asset.rig_file.folders.as_ref().ok_or_else(|| {
        format!(
            "image {image}: '{}' cannot be read without a folder",
            uri.escape_debug()
        )
    })?;
    let path = folders
        .resolve(&rel)
        .map_err(|e| format!("image {image}: {e}"))?;
    let read = files::read(&path, files::Kind::Image)
        .map_err(|e| format!("image {image} '{}': {}", rel.escape_debug(), e.problem))?;
    Ok((read.bytes, mime))
}
