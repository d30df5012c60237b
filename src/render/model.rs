//! A loaded file's meshes, prepared for the GPU: one vertex and index list for all primitives,
//! per vertex up to eight `(palette slot, weight)` influences, materials (base colour factor and
//! texture) and the decoded textures with their mip chains.
//!
//! Every vertex is skinned the same way, `v' = (Σᵢ wᵢ · palette[slotᵢ]) · v`, against a
//! *palette* of matrices rebuilt each frame from the rig's world transforms
//! ([`MeshModel::fill_palette`]):
//!
//! * a skin's joints: `World(joint) · InverseBind(joint)` (linear blend skinning);
//! * a rigid primitive (a mesh on a node below a rig joint): `World(joint) · Offset`, one slot
//!   with weight 1 for all its vertices;
//! * a skinned vertex without influences: its mesh node's rest transform.
//!
//! The renderer uploads the palette to a storage buffer and blends in its vertex shader
//! (`shaders/skin.wgsl`); on a device without storage buffers in the vertex stage it blends on
//! the CPU instead ([`skin_vertices`], the same arithmetic) and uploads the skinned vertices.
//! [`MeshModel::skin_cpu`] gives the positions alone, for tests and bounds.

use std::sync::atomic::{AtomicU64, Ordering};

use bytemuck::{Pod, Zeroable};
use glam::{DAffine3, DMat4, Mat4, Vec3};
use image::RgbaImage;

use crate::io::files;

use crate::io::gltf::mesh::{image_bytes, primitives, MeshError, Primitive};
use crate::io::gltf::GltfAsset;
use crate::io::Skin;

/// Influences per vertex the GPU takes (two JOINTS/WEIGHTS sets); a vertex with more keeps its
/// heaviest eight, renormalised.
pub const MAX_INFLUENCES: usize = 8;

/// One vertex as the skinning shader reads it (96 bytes; `SkinIn` in `shaders/skin.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SkinVertex {
    /// Position in the mesh's own frame.
    pub position: [f32; 3],
    /// Normal in the mesh's own frame (generated from the triangles when the file has none).
    pub normal: [f32; 3],
    /// TEXCOORD_0 of the base colour texture (0 when untextured).
    pub uv: [f32; 2],
    /// Palette slots.
    pub slots: [u32; MAX_INFLUENCES],
    /// Weights (summing to 1).
    pub weights: [f32; MAX_INFLUENCES],
}

/// A vertex skinned on the CPU, in the world (36 bytes; `PreskinnedIn` in `shaders/skin.wgsl`):
/// what the renderer uploads each frame on devices that cannot read the palette in the vertex
/// shader.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct PreskinnedVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
    /// Sign of the blended matrix's determinant (winding for culling).
    pub handedness: f32,
}

/// `Σ wᵢ · palette[slotᵢ]` for one vertex, as the vertex shader blends it.
fn blended(v: &SkinVertex, palette: &[[[f32; 4]; 4]]) -> Mat4 {
    let mut m = Mat4::ZERO;
    for (&s, &w) in v.slots.iter().zip(&v.weights) {
        if w != 0.0 {
            if let Some(p) = palette.get(s as usize) {
                m += Mat4::from_cols_array_2d(p) * w;
            }
        }
    }
    m
}

/// Skins `vertices` with `palette` on the CPU exactly as `vs_skin` does (position by the blended
/// matrix, normal by its cofactor, the determinant's sign), into `out`.
pub fn skin_vertices(
    vertices: &[SkinVertex],
    palette: &[[[f32; 4]; 4]],
    out: &mut Vec<PreskinnedVertex>,
) {
    out.clear();
    out.extend(vertices.iter().map(|v| {
        let m = blended(v, palette);
        let (c0, c1, c2) = (
            m.x_axis.truncate(),
            m.y_axis.truncate(),
            m.z_axis.truncate(),
        );
        let n = Vec3::from(v.normal);
        let normal = c1.cross(c2) * n.x + c2.cross(c0) * n.y + c0.cross(c1) * n.z;
        PreskinnedVertex {
            position: m.transform_point3(Vec3::from(v.position)).to_array(),
            normal: normal.to_array(),
            uv: v.uv,
            handedness: if c0.dot(c1.cross(c2)) >= 0.0 {
                1.0
            } else {
                -1.0
            },
        }
    }));
}

/// A base colour: factor (linear RGBA) times an optional texture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshMaterial {
    pub base_color: [f32; 4],
    /// Index into [`MeshModel::textures`].
    pub texture: Option<usize>,
    /// Back faces are drawn too (else culled, with the winding the transform's determinant
    /// gives, as glTF asks).
    pub double_sided: bool,
}

/// One draw: a range of [`MeshModel::indices`] with one material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshDraw {
    pub first_index: u32,
    pub index_count: u32,
    /// Index into [`MeshModel::materials`].
    pub material: usize,
    /// Collision geometry: drawn translucent, and only when the scene asks for it
    /// ([`crate::render::SceneOptions::show_collision`]).
    pub collision: bool,
}

/// What one palette matrix is made of.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Slot {
    /// `World(joint) · inverse_bind`.
    Skin { joint: usize, inverse_bind: DMat4 },
    /// `World(joint) · offset`.
    Rigid { joint: usize, offset: DAffine3 },
    /// A fixed transform.
    Fixed(DMat4),
}

/// A texture image with its mip chain (level 0 first, each half the size of the one before).
#[derive(Clone, Debug)]
pub struct MeshTexture {
    pub levels: Vec<RgbaImage>,
}

/// The meshes of one file, ready to upload; see the module docs. A clone is a new model (its own
/// [`MeshModel::id`]), so an edited copy is uploaded afresh.
#[derive(Debug)]
pub struct MeshModel {
    /// Identifies this model (the renderer re-uploads when it changes).
    pub id: u64,
    pub vertices: Vec<SkinVertex>,
    /// Triangle list into [`MeshModel::vertices`].
    pub indices: Vec<u32>,
    pub draws: Vec<MeshDraw>,
    pub materials: Vec<MeshMaterial>,
    pub textures: Vec<MeshTexture>,
    /// Images that could not be decoded and the like: the mesh is drawn without them.
    pub warnings: Vec<String>,
    slots: Vec<Slot>,
}

static NEXT_ID: AtomicU64 = AtomicU64::new(1);

impl Clone for MeshModel {
    fn clone(&self) -> Self {
        Self {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            vertices: self.vertices.clone(),
            indices: self.indices.clone(),
            draws: self.draws.clone(),
            materials: self.materials.clone(),
            textures: self.textures.clone(),
            warnings: self.warnings.clone(),
            slots: self.slots.clone(),
        }
    }
}

/// Area-weighted vertex normals of a triangle list.
fn generated_normals(positions: &[[f32; 3]], indices: &[u32]) -> Vec<[f32; 3]> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| Vec3::from(positions[i as usize]));
        let face = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += face;
        }
    }
    n.into_iter()
        .map(|v| v.normalize_or(Vec3::Y).to_array())
        .collect()
}

/// The mip chain of `image`, down to 1×1 (`image`'s triangle filter, on the stored sRGB
/// bytes — slightly darker than filtering in linear light, which is a known simplification).
fn mip_chain(image: RgbaImage) -> Vec<RgbaImage> {
    let mut levels = vec![image];
    loop {
        let last = &levels[levels.len() - 1];
        let (w, h) = last.dimensions();
        if w <= 1 && h <= 1 {
            break;
        }
        let next = image::imageops::resize(
            last,
            (w / 2).max(1),
            (h / 2).max(1),
            image::imageops::FilterType::Triangle,
        );
        levels.push(next);
    }
    levels
}

/// The largest texture side drawn: larger images are scaled down to it once decoded.
pub const MAX_TEXTURE_SIDE: u32 = 4096;

/// Decodes an image of at most [`files::MAX_IMAGE_SIDE`] pixels a side (the dimensions are read
/// from the header before any pixel is decoded), scaled down to [`MAX_TEXTURE_SIDE`]. A panic
/// of a decoder on hostile data is an error for this image, never the process's end.
pub fn decode_image(bytes: &[u8]) -> Result<RgbaImage, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| decode_unguarded(bytes)))
        .unwrap_or_else(|payload| {
            let why = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(format!("the image decoder failed (panic: {why})"))
        })
}

/// The most bytes decoding one image may take: its RGBA pixels at the largest side, plus the
/// decoder's own buffers.
const MAX_DECODE_BYTES: u64 =
    3 * (files::MAX_IMAGE_SIDE as u64) * (files::MAX_IMAGE_SIDE as u64) * 4;

/// Why a `w` × `h` image is too large to decode, naming the side(s) over the limit and the
/// limit; `None` when both sides are within it.
fn over_the_side_limit(w: u32, h: u32) -> Option<String> {
    let side = files::MAX_IMAGE_SIDE;
    let over = match (w > side, h > side) {
        (false, false) => return None,
        (true, false) => format!("{w} px wide"),
        (false, true) => format!("{h} px high"),
        (true, true) => format!("{w} px wide and {h} px high"),
    };
    Some(format!(
        "{w} × {h} pixels, {over}: the limit is {side} px per side (width and height each)"
    ))
}

fn decode_unguarded(bytes: &[u8]) -> Result<RgbaImage, String> {
    let side = files::MAX_IMAGE_SIDE;
    let reader = || {
        image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| e.to_string())
    };
    // the header's dimensions first, so that a side over the limit is said as such (a header
    // that cannot be read is the decoder's error below)
    let dims = reader()?.into_dimensions().ok();
    if let Some(why) = dims.and_then(|(w, h)| over_the_side_limit(w, h)) {
        return Err(why);
    }
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(side);
    limits.max_image_height = Some(side);
    limits.max_alloc = Some(MAX_DECODE_BYTES);
    let mut reader = reader()?;
    reader.limits(limits);
    match reader.decode() {
        Ok(i) => {
            let i = i.into_rgba8();
            // drawn at most this large: a bigger texture only costs memory
            let (w, h) = i.dimensions();
            let most = MAX_TEXTURE_SIDE;
            if w.max(h) <= most {
                return Ok(i);
            }
            let k = f64::from(most) / f64::from(w.max(h));
            let (nw, nh) = (
                ((f64::from(w) * k).round() as u32).clamp(1, most),
                ((f64::from(h) * k).round() as u32).clamp(1, most),
            );
            Ok(image::imageops::resize(
                &i,
                nw,
                nh,
                image::imageops::FilterType::Triangle,
            ))
        }
        Err(image::ImageError::Limits(_)) => Err(format!(
            "{}decoding it needs more memory than the limit, {} per image (and at most {side} px \
             per side)",
            dims.map_or(String::new(), |(w, h)| format!("{w} × {h} pixels: ")),
            files::human_bytes(MAX_DECODE_BYTES)
        )),
        Err(e) => Err(e.to_string()),
    }
}

/// The palette slots of primitive `p`: the first of its skin's joints (added once per skin;
/// `skin_base` remembers where) and its own, which vertices without influences keep.
fn primitive_slots(
    p: &Primitive,
    skins: &[Skin],
    slots: &mut Vec<Slot>,
    skin_base: &mut [Option<u32>],
) -> (Option<u32>, u32) {
    let own_slot = |slot: Slot, slots: &mut Vec<Slot>| {
        slots.push(slot);
        (slots.len() - 1) as u32
    };
    match (p.skin, p.rigid) {
        (Some(k), _) if k < skins.len() => {
            let first = *skin_base[k].get_or_insert_with(|| {
                let first = slots.len() as u32;
                for (&j, ibm) in skins[k].joints.iter().zip(&skins[k].inverse_bind_matrices) {
                    slots.push(Slot::Skin {
                        joint: j,
                        inverse_bind: *ibm,
                    });
                }
                first
            });
            // Vertices without influences stay at their rest place.
            let fixed = own_slot(Slot::Fixed(DMat4::from(p.node_world)), slots);
            (Some(first), fixed)
        }
        (None, Some((joint, offset))) => (None, own_slot(Slot::Rigid { joint, offset }, slots)),
        _ => (
            None,
            own_slot(Slot::Fixed(DMat4::from(p.node_world)), slots),
        ),
    }
}

/// One vertex: on slot `single` with weight 1, unless `influences` gives its skin's first slot
/// and its `(joint, weight)` pairs (the heaviest eight are kept, renormalised).
fn skin_vertex(
    position: [f32; 3],
    normal: [f32; 3],
    uv: [f32; 2],
    single: u32,
    influences: Option<(u32, &[(u32, f32)])>,
) -> SkinVertex {
    let mut vert = SkinVertex {
        position,
        normal,
        uv,
        slots: [single; MAX_INFLUENCES],
        weights: [0.0; MAX_INFLUENCES],
    };
    vert.weights[0] = 1.0;
    if let Some((first, inf)) = influences {
        if !inf.is_empty() {
            // the heaviest eight (a copy only when there are more)
            let heaviest;
            let inf: &[(u32, f32)] = if inf.len() > MAX_INFLUENCES {
                let mut all = inf.to_vec();
                all.sort_by(|a, b| b.1.total_cmp(&a.1));
                all.truncate(MAX_INFLUENCES);
                heaviest = all;
                &heaviest
            } else {
                inf
            };
            let sum: f32 = inf.iter().map(|(_, w)| w).sum();
            if sum > 0.0 && sum.is_finite() {
                vert.weights = [0.0; MAX_INFLUENCES];
                for (k, &(j, w)) in inf.iter().enumerate() {
                    vert.slots[k] = first + j;
                    vert.weights[k] = w / sum;
                }
            }
        }
    }
    vert
}

/// The textures of a model being built: each glTF image decoded once (or its failure noted
/// once), in the order first used.
#[derive(Default)]
struct Textures {
    decoded: Vec<MeshTexture>,
    of_image: Vec<(usize, Option<usize>)>,
}

impl Textures {
    /// The texture of glTF image `image`, decoded by `decode` the first time it is asked for;
    /// `None` (with a warning, once) for an image that is empty or cannot be decoded.
    fn get(
        &mut self,
        image: usize,
        decode: &mut impl FnMut(usize) -> Result<RgbaImage, String>,
        warnings: &mut Vec<String>,
        label: &str,
    ) -> Option<usize> {
        if let Some(&(_, t)) = self.of_image.iter().find(|(i, _)| *i == image) {
            return t;
        }
        let t = match decode(image) {
            Ok(img) if img.width() > 0 && img.height() > 0 => {
                self.decoded.push(MeshTexture {
                    levels: mip_chain(img),
                });
                Some(self.decoded.len() - 1)
            }
            Ok(_) => {
                warnings.push(format!("{label}: image {image} is empty"));
                None
            }
            Err(e) => {
                warnings.push(format!("{label}: {e}; drawn untextured"));
                None
            }
        };
        self.of_image.push((image, t));
        t
    }
}

impl MeshModel {
    /// The meshes of `asset` (skinned and rigid); images are decoded here. An image that
    /// cannot be decoded leaves its material untextured and adds a warning.
    pub fn from_asset(asset: &GltfAsset) -> Result<Self, MeshError> {
        let prims = primitives(asset)?;
        Ok(Self::from_asset_primitives(asset, &prims))
    }

    /// Like [`Self::from_asset`], with the asset's primitives already read. Primitives marked
    /// as collision geometry are not drawn as they are: the rig's bodies hold them, and every
    /// body's shapes are drawn as collision geometry ([`crate::io::shapes::body_primitives`]).
    #[must_use]
    pub fn from_asset_primitives(asset: &GltfAsset, prims: &[Primitive]) -> Self {
        // the bytes of the image files read, against the rig's budget for them
        let mut read: u64 = 0;
        let bodies = crate::io::shapes::body_primitives(&asset.rig_file.rig);
        Self::from_primitives(
            prims.iter().filter(|p| !p.collision).chain(&bodies),
            &asset.rig_file.skins,
            |image| {
                let (bytes, _mime) = image_bytes(asset, image)?;
                read = read.saturating_add(bytes.len() as u64);
                if read > files::MAX_IMAGES_TOTAL {
                    return Err(format!(
                        "image {image}: the images together are more than {}, the most a rig \
                         may have",
                        files::human_bytes(files::MAX_IMAGES_TOTAL)
                    ));
                }
                decode_image(&bytes).map_err(|e| format!("image {image}: {e}"))
            },
            &asset.rig_file.path.display().to_string(),
        )
    }

    /// Builds the model from primitives; `decode` gives the pixels of a glTF image.
    pub fn from_primitives<'p>(
        prims: impl IntoIterator<Item = &'p Primitive>,
        skins: &[Skin],
        mut decode: impl FnMut(usize) -> Result<RgbaImage, String>,
        label: &str,
    ) -> Self {
        let mut slots = Vec::new();
        // A skin's joints occupy consecutive slots, once per skin.
        let mut skin_base: Vec<Option<u32>> = vec![None; skins.len()];
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut draws = Vec::new();
        let mut materials: Vec<MeshMaterial> = Vec::new();
        let mut textures = Textures::default();
        let mut warnings = Vec::new();
        for p in prims {
            let n = p.positions.len();
            if n == 0 || p.indices.len() < 3 {
                continue;
            }
            let Ok(base) = u32::try_from(vertices.len()) else {
                warnings.push(format!(
                    "{label}: too many vertices; later meshes are not drawn"
                ));
                break;
            };
            let normals = if p.normals.len() == n {
                p.normals.clone()
            } else {
                generated_normals(&p.positions, &p.indices)
            };
            let (skin_first, single) = primitive_slots(p, skins, &mut slots, &mut skin_base);
            let uv_ok = p.uv.len() == n;
            for (v, (&position, &normal)) in p.positions.iter().zip(&normals).enumerate() {
                let uv = if uv_ok { p.uv[v] } else { [0.0; 2] };
                let influences = skin_first.zip(p.influences.get(v).map(Vec::as_slice));
                vertices.push(skin_vertex(position, normal, uv, single, influences));
            }
            // Material (deduplicated) and texture (decoded once per image).
            let texture = p
                .image
                .and_then(|image| textures.get(image, &mut decode, &mut warnings, label));
            let material = MeshMaterial {
                base_color: p.base_color,
                texture: if uv_ok { texture } else { None },
                double_sided: p.double_sided,
            };
            let m = materials
                .iter()
                .position(|x| *x == material)
                .unwrap_or_else(|| {
                    materials.push(material);
                    materials.len() - 1
                });
            let first_index = indices.len() as u32;
            indices.extend(p.indices.chunks_exact(3).flatten().map(|&i| base + i));
            let index_count = indices.len() as u32 - first_index;
            match draws.last_mut() {
                Some(MeshDraw {
                    first_index: f,
                    index_count: c,
                    material: dm,
                    collision,
                }) if *dm == m && *f + *c == first_index && *collision == p.collision => {
                    *c += index_count
                }
                _ => draws.push(MeshDraw {
                    first_index,
                    index_count,
                    material: m,
                    collision: p.collision,
                }),
            }
        }
        Self {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            vertices,
            indices,
            draws,
            materials,
            textures: textures.decoded,
            warnings,
            slots,
        }
    }

    /// Whether some of the model is collision geometry.
    #[must_use]
    pub fn has_collision(&self) -> bool {
        self.draws.iter().any(|d| d.collision)
    }

    /// Whether there is anything to draw.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Number of palette matrices.
    #[must_use]
    pub fn palette_len(&self) -> usize {
        self.slots.len()
    }

    /// Rebuilds the palette (column-major f32 matrices) for the rig's world transforms `world`
    /// (f64 arithmetic, converted at the end). Slots whose joint `world` lacks get identity.
    pub fn fill_palette(&self, world: &[DAffine3], out: &mut Vec<[[f32; 4]; 4]>) {
        out.clear();
        out.extend(self.slots.iter().map(|s| {
            let m = match *s {
                Slot::Skin {
                    joint,
                    inverse_bind,
                } => world
                    .get(joint)
                    .map_or(DMat4::IDENTITY, |w| DMat4::from(*w) * inverse_bind),
                Slot::Rigid { joint, offset } => world
                    .get(joint)
                    .map_or(DMat4::IDENTITY, |w| DMat4::from(*w * offset)),
                Slot::Fixed(m) => m,
            };
            let m = m.as_mat4();
            if m.is_finite() {
                m.to_cols_array_2d()
            } else {
                Mat4::IDENTITY.to_cols_array_2d()
            }
        }));
    }

    /// The skinned world positions, blended as the vertex shader does (the shader clamps a slot
    /// out of range to the last one; the model never makes one).
    #[must_use]
    pub fn skin_cpu(&self, palette: &[[[f32; 4]; 4]]) -> Vec<Vec3> {
        self.vertices
            .iter()
            .map(|v| blended(v, palette).transform_point3(Vec3::from(v.position)))
            .collect()
    }

    /// The box around the skinned mesh for `palette`, `None` when empty.
    #[must_use]
    pub fn bounds(&self, palette: &[[[f32; 4]; 4]]) -> Option<(Vec3, Vec3)> {
        let pts = self.skin_cpu(palette);
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in pts.iter().filter(|p| p.is_finite()) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        (lo.x <= hi.x).then_some((lo, hi))
    }

    /// How much rig joint `joint` moves vertex `vertex` (the weights of its palette slots: a
    /// skin joint's, or 1 for a rigid mesh on it); 0 for vertices out of range.
    #[must_use]
    pub fn joint_weight(&self, vertex: usize, joint: usize) -> f32 {
        let Some(v) = self.vertices.get(vertex) else {
            return 0.0;
        };
        v.slots
            .iter()
            .zip(&v.weights)
            .filter(|(&s, _)| {
                matches!(self.slots.get(s as usize),
                    Some(Slot::Skin { joint: j, .. } | Slot::Rigid { joint: j, .. }) if *j == joint)
            })
            .map(|(_, &w)| w)
            .sum()
    }
}

#[cfg(test)]
mod decode_tests {
    use super::*;

    fn png(w: u32, h: u32) -> Vec<u8> {
        let img = RgbaImage::from_pixel(w, h, image::Rgba([1, 2, 3, 255]));
        let mut c = std::io::Cursor::new(Vec::new());
        img.write_to(&mut c, image::ImageFormat::Png)
            .expect("encodes");
        c.into_inner()
    }

    #[test]
    fn images_over_the_texture_budget_are_refused_before_decoding() {
        assert_eq!(
            decode_image(&png(3, 2)).expect("decodes").dimensions(),
            (3, 2)
        );
        let e = decode_image(&png(files::MAX_IMAGE_SIDE + 1, 1)).expect_err("too wide");
        assert_eq!(
            e,
            "8193 × 1 pixels, 8193 px wide: the limit is 8192 px per side (width and height each)"
        );
        assert!(decode_image(b"not an image").is_err());
    }

    /// The message says which side is over the limit and what the limit is: for an image of
    /// 1 × 100 000, its height and the per-side limit, not a square bound it does not meet.
    #[test]
    fn the_size_limit_message_names_the_side_and_the_limit() {
        let e = decode_image(&png(1, 100_000)).expect_err("too high");
        assert_eq!(
            e,
            "1 × 100000 pixels, 100000 px high: the limit is 8192 px per side (width and height \
             each)"
        );
        assert!(!e.contains("8192 × 8192"), "{e}");
        assert_eq!(
            over_the_side_limit(9000, 10_000).as_deref(),
            Some(
                "9000 × 10000 pixels, 9000 px wide and 10000 px high: the limit is 8192 px per \
                 side (width and height each)"
            )
        );
        assert_eq!(over_the_side_limit(8192, 8192), None);
        let side = decode_image(&png(files::MAX_IMAGE_SIDE, 1)).expect("at the limit");
        assert_eq!(side.dimensions(), (MAX_TEXTURE_SIDE, 1));
    }
}
