//! One way in for every rig: [`open`] reads a RIG argument — a glTF / GLB / VRM file, a robot's
//! URDF, or a built-in rig's name — into an [`Opened`]: the rig with what its meshes say about
//! its bones, the `gltf` crate's document (meshes and animations) where that crate accepts the
//! file, the bytes it was read from, and typed facts about where it came from ([`Origin`]).
//! Every subcommand and the window open rigs through it; nothing else reads a rig from a path.
//!
//! Each format is an importer behind [`Format`]: glTF files are read as they are; a URDF is
//! converted ([`crate::io::urdf`]) and its GLB read as any glTF file is; a built-in rig is the
//! glTF the binary embeds ([`crate::io::builtin`]).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;
use std::sync::Arc;

use glam::DVec3;

use super::builtin::{self, Builtin};
use super::files::{self, FileRef, Folders};
use super::gltf::{self, GltfAsset, LoadError, RigFile};
use super::urdf::{self, UrdfReport};
use crate::ik::DefaultGoal;
use crate::kinematics::{Body, Collider, Rig, Shape, TriangleMesh};

/// How [`open`] may read.
#[derive(Clone, Copy, Debug, Default)]
pub struct Rules<'a> {
    /// Folders a file's references may reach besides its own (`--allow-dir`, `--package-path`).
    pub allowed: &'a [PathBuf],
    /// Bytes of the file read so far (the window's progress bar).
    pub progress: Option<&'a AtomicU64>,
    /// Keep the meshes' primitives read for the bones' hints ([`Opened::primitives`]), for a
    /// caller that draws them.
    pub keep_primitives: bool,
}

/// The formats [`open`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.gltf`, `.glb`, `.vrm`: read as they are.
    Gltf,
    /// A robot's URDF (by name or content, [`urdf::looks_like_urdf`]): converted to a GLB.
    Urdf,
    /// A rig the binary embeds.
    Builtin,
}

/// Where an opened rig came from, with what only that format says.
#[derive(Clone, Debug)]
pub enum Origin {
    /// A built-in rig, and the joints it names for its default goals.
    Builtin(&'static Builtin),
    /// A glTF, GLB or VRM file.
    Gltf { path: PathBuf },
    /// A URDF robot, and what its conversion found.
    Urdf { path: PathBuf, report: UrdfReport },
}

impl Origin {
    /// The format it was read as.
    #[must_use]
    pub fn format(&self) -> Format {
        match self {
            Origin::Builtin(_) => Format::Builtin,
            Origin::Gltf { .. } => Format::Gltf,
            Origin::Urdf { .. } => Format::Urdf,
        }
    }
}

/// A rig, opened.
pub struct Opened {
    /// The rig, with what its meshes say about its bones in its hints (as far as the `gltf`
    /// crate reads its meshes), every file read for it in `inputs`, and the reading's warnings.
    pub file: RigFile,
    /// The `gltf` crate's document with its buffers (meshes, animations); `None` when that
    /// crate refuses the file (the rig itself passed our own checks: it is drawn as a skeleton).
    pub asset: Option<GltfAsset>,
    /// Why the `gltf` crate refused the file, when it did.
    pub asset_error: Option<LoadError>,
    /// The asset's meshes as primitives, or why they cannot be read; kept only when
    /// [`Rules::keep_primitives`] asks (else `None`).
    pub primitives: Option<Result<Vec<gltf::mesh::Primitive>, gltf::mesh::MeshError>>,
    /// The glTF or GLB bytes the rig was read from (a URDF's converted GLB): saving posed
    /// writes them back with the new pose.
    pub bytes: Vec<u8>,
    /// Where the bytes' references resolve (`None` for a built-in rig).
    pub folders: Option<Folders>,
    /// The path as given, or the built-in rig's name: what messages start with.
    pub label: String,
    pub origin: Origin,
}

impl Opened {
    /// A URDF's conversion report.
    #[must_use]
    pub fn urdf(&self) -> Option<&UrdfReport> {
        match &self.origin {
            Origin::Urdf { report, .. } => Some(report),
            _ => None,
        }
    }

    /// The joints a built-in rig names for its default goals (empty for files).
    #[must_use]
    pub fn preferred(&self) -> &'static [&'static str] {
        match self.origin {
            Origin::Builtin(b) => b.effectors,
            _ => &[],
        }
    }

    /// The default goals of the rig (as the window makes them).
    #[must_use]
    pub fn default_goals(&self) -> Vec<DefaultGoal> {
        crate::ik::body::default_goals(&self.file.rig, &self.file.hints, self.preferred())
    }
}

/// Opens `arg`: the rig file at that path, or (when there is no regular file of that name) the
/// built-in rig it names.
pub fn open(arg: &Path, rules: &Rules<'_>) -> Result<Opened, LoadError> {
    if !arg.is_file() {
        if let Some(b) = arg.to_str().and_then(builtin::builtin) {
            return open_builtin(b, rules);
        }
    }
    let input = read_input(arg, rules)?;
    let origin = match input.urdf {
        Some(report) => Origin::Urdf {
            path: arg.to_path_buf(),
            report,
        },
        None => Origin::Gltf {
            path: arg.to_path_buf(),
        },
    };
    finish(
        input.bytes,
        Some(input.folders),
        input.label,
        (input.inputs, input.warnings),
        origin,
        rules.keep_primitives,
    )
}

/// Opens a built-in rig.
pub fn open_builtin(b: &'static Builtin, rules: &Rules<'_>) -> Result<Opened, LoadError> {
    finish(
        b.gltf.as_bytes().to_vec(),
        None,
        b.name.to_string(),
        (Vec::new(), Vec::new()),
        Origin::Builtin(b),
        rules.keep_primitives,
    )
}

/// The rig from glTF `bytes`, with the files read for it and the reading's warnings put first,
/// the `gltf` crate's document where it accepts them, and what the meshes say about the bones.
fn finish(
    bytes: Vec<u8>,
    folders: Option<Folders>,
    label: String,
    (inputs, warnings): (Vec<FileRef>, Vec<String>),
    origin: Origin,
    keep_primitives: bool,
) -> Result<Opened, LoadError> {
    let loaded = gltf::load_from_slice(&bytes, folders.as_ref(), &label)?;
    let (mut file, mut asset, asset_error) = match loaded.into_asset() {
        Ok(asset) => (asset.rig_file.clone(), Some(asset), None),
        Err((file, e)) => (*file, None, Some(e)),
    };
    let path = match &origin {
        Origin::Gltf { path } | Origin::Urdf { path, .. } => Some(path.clone()),
        Origin::Builtin(_) => None,
    };
    for rf in std::iter::once(&mut file).chain(asset.as_mut().map(|a| &mut a.rig_file)) {
        rf.inputs.splice(0..0, inputs.iter().cloned());
        rf.warnings.splice(0..0, warnings.iter().cloned());
        if let Some(p) = &path {
            rf.path.clone_from(p);
        }
    }
    let mut primitives = None;
    if let Some(a) = &mut asset {
        let read = gltf::mesh::primitives(a);
        if let Ok(prims) = &read {
            gltf::skinning::add_body_hints(&mut a.rig_file, prims);
            file.hints = a.rig_file.hints.clone();
            let refused = add_collision_meshes(&mut a.rig_file.rig, prims);
            a.rig_file.warnings.extend(refused.iter().cloned());
            file.warnings.extend(refused);
            file.rig = a.rig_file.rig.clone();
        }
        if keep_primitives {
            primitives = Some(read);
        }
    }
    Ok(Opened {
        file,
        asset,
        asset_error,
        primitives,
        bytes,
        folders,
        label,
        origin,
    })
}

/// Adds each rigid primitive marked as collision geometry to the body of the joint it moves
/// with, as a mesh shape (its vertices in the joint's frame); a warning for each body whose
/// meshes cannot be used (non-finite vertices), which keeps the shapes it had.
fn add_collision_meshes(rig: &mut Rig, prims: &[gltf::mesh::Primitive]) -> Vec<String> {
    let mut bodies: Vec<Option<Body>> = vec![None; rig.len()];
    for p in prims.iter().filter(|p| p.collision) {
        let Some((j, offset)) = p.rigid else { continue };
        let mesh = TriangleMesh {
            vertices: p
                .positions
                .iter()
                .map(|v| offset.transform_point3(DVec3::from_array(v.map(f64::from))))
                .collect(),
            triangles: p
                .indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect(),
        };
        if mesh.triangles.is_empty() {
            continue;
        }
        let Some(body) = bodies.get_mut(j) else {
            continue;
        };
        body.get_or_insert_with(|| rig.body(j).cloned().unwrap_or_default())
            .colliders
            .push(Collider::new(Shape::Mesh(Arc::new(mesh))));
    }
    let mut warnings = Vec::new();
    for (j, body) in bodies.into_iter().enumerate() {
        if let Some(Err(e)) = body.map(|b| rig.set_body(j, Some(b))) {
            warnings.push(format!("{e}; its collision meshes are left out"));
        }
    }
    warnings
}

/// A rig file read and ready to load: a glTF / GLB / VRM file's bytes, or a URDF converted to a
/// GLB, with every file read for it.
struct Input {
    bytes: Vec<u8>,
    folders: Folders,
    label: String,
    /// The file itself first, then what a URDF refers to (meshes, packages, SRDF).
    inputs: Vec<FileRef>,
    /// What the URDF conversion found odd, one line each.
    warnings: Vec<String>,
    urdf: Option<UrdfReport>,
}

impl Input {
    /// Puts what reading found (the files read, the warnings) first in a rig file loaded from
    /// these bytes, and its path.
    fn add_to(&self, rf: &mut RigFile, path: &Path) {
        rf.path = path.to_path_buf();
        rf.inputs.splice(0..0, self.inputs.iter().cloned());
        rf.warnings.splice(0..0, self.warnings.iter().cloned());
    }
}

/// Reads the rig file at `path`: a glTF, GLB or VRM file as it is; a URDF converted.
fn read_input(path: &Path, rules: &Rules<'_>) -> Result<Input, LoadError> {
    let label = path.display().to_string();
    let read = match rules.progress {
        Some(p) => files::read_counted(path, files::Kind::Rig, p),
        None => files::read(path, files::Kind::Rig),
    }
    .map_err(|e| LoadError::file(&label, e))?;
    let folders = Folders::beside(path, rules.allowed);
    let file = read.file.described("the file the rig came from");
    if !urdf::looks_like_urdf(path, &read.bytes) {
        return Ok(Input {
            bytes: read.bytes,
            folders,
            label,
            inputs: vec![file],
            warnings: Vec::new(),
            urdf: None,
        });
    }
    let c = urdf::convert(path, &read.bytes, rules.allowed)?;
    let report = UrdfReport::of(&c);
    let mut inputs = vec![file];
    inputs.extend(c.inputs);
    Ok(Input {
        bytes: c.glb,
        folders,
        label,
        inputs,
        warnings: c.warnings,
        urdf: Some(report),
    })
}

/// Loads the rig of a `.gltf`, `.glb`, `.vrm` or `.urdf` file (references resolved from its
/// folder and the `allowed` ones), without the `gltf` crate's document or mesh hints.
pub fn load_rig_allowing(path: &Path, allowed: &[PathBuf]) -> Result<RigFile, LoadError> {
    let input = read_input(
        path,
        &Rules {
            allowed,
            ..Rules::default()
        },
    )?;
    let mut rf = gltf::load_rig_from_slice(&input.bytes, Some(&input.folders), &input.label)?;
    input.add_to(&mut rf, path);
    Ok(rf)
}

/// [`load_rig_allowing`] with no folders besides the file's own.
pub fn load_rig(path: &Path) -> Result<RigFile, LoadError> {
    load_rig_allowing(path, &[])
}

/// Like [`load_rig_allowing`], and also the `gltf` crate's document and the buffer data; an
/// error where that crate refuses the document.
pub fn load_gltf_allowing(path: &Path, allowed: &[PathBuf]) -> Result<GltfAsset, LoadError> {
    let input = read_input(
        path,
        &Rules {
            allowed,
            ..Rules::default()
        },
    )?;
    let mut asset = gltf::load_gltf_from_slice(&input.bytes, Some(&input.folders), &input.label)?;
    input.add_to(&mut asset.rig_file, path);
    Ok(asset)
}

/// [`load_gltf_allowing`] with no folders besides the file's own.
pub fn load_gltf(path: &Path) -> Result<GltfAsset, LoadError> {
    load_gltf_allowing(path, &[])
}
