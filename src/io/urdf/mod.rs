//! URDF robot descriptions, converted into an in-memory GLB that the glTF loader reads as it
//! reads any file, so that rendering, saving, the window and every subcommand work on robots
//! through one path. `kinematics` and `ik` know nothing of URDF.
//!
//! # The mapping
//!
//! * Every **link** is a glTF node named by the link (a fixed joint of the rig), `extras.urdf =
//!   {"type":"link"}`; its visuals are the primitives of its mesh, in the link's frame.
//! * Every URDF **joint** is its own node, named by the joint, child of its parent link's node,
//!   with the child link's node as its child (identity transform). Its TRS is the joint's
//!   `origin` (R = Rz(yaw)·Ry(pitch)·Rx(roll)) and its `extras.ik`: `revolute` → a revolute
//!   joint with `limits`, `continuous` → revolute without limits, `prismatic` → prismatic with
//!   limits, `fixed` → fixed, `floating` → free. The axis is normalised. `extras.urdf` keeps
//!   the URDF type, `velocity` and `effort`, and the `mimic` coupling.
//! * A **planar** joint is three nodes: `<joint>.x` and `<joint>.y`, prisms along two unit
//!   vectors orthogonal to the axis (the first carries the origin), then `<joint>`, a pin about
//!   the axis.
//! * Joints keep their URDF names (they name the DOFs, as ROS tools and Pinocchio do); a link
//!   named like a joint becomes `<link>#link` (then `#link2`, …); `info` lists the links with
//!   their node names.
//! * **Mimic** (`<mimic joint= multiplier= offset=>`) is written in the follower's `extras.ik`
//!   as `"mimic": {"joint": leader node, "multiplier": m, "offset": o}` (defaults 1 and 0).
//! * **Visuals**: `mesh` files (STL, COLLADA, OBJ; `scale` applied), `box`, `cylinder` (along
//!   Z), `sphere`, `capsule`; their `origin` is baked into the vertices. Colour: the visual's
//!   `<material>` colour (or the robot-level material it names), else the mesh's own, else
//!   [`convert::DEFAULT_COLOR`]. **Collision** shapes become primitives of the same mesh marked
//!   `extras.urdf.collision` (drawn translucent on request: View → Collision geometry,
//!   `screenshot --collision`).
//! * The GLB's `asset.extras.ik` says `"up": "z"` (URDF is Z up, in metres) and, from an SRDF,
//!   `"default_goals"` (see [`srdf`]).
//!
//! # Files
//!
//! A URDF's references follow the rules of [`crate::io::files`]: `package://NAME/…` is resolved
//! as [`packages`] says; relative paths from the URDF's folder; absolute paths and `file://`
//! only into allowed folders. The allowed folders are the URDF's own, the package roots found,
//! and those passed in (`--allow-dir`, `--package-path`, `ROS_PACKAGE_PATH`'s entries). A mesh
//! that cannot be read is a warning (the robot loads without it). Every file read is listed in
//! [`Converted::inputs`].

mod convert;
mod meshes;
mod model;
pub mod packages;
mod parse;
mod report;
pub mod srdf;

use std::path::{Path, PathBuf};

use serde_json::json;

use crate::io::files::{self, FileRef};
use crate::io::gltf::{LoadError, LoadErrorKind};

pub use convert::DEFAULT_COLOR;
pub use report::{UrdfJointInfo, UrdfReport};

/// A URDF converted into a GLB.
#[derive(Debug)]
pub struct Converted {
    /// The GLB (JSON and BIN chunk), self-contained.
    pub glb: Vec<u8>,
    /// The GLB's JSON document (also inside `glb`).
    pub json: serde_json::Value,
    /// Every file read besides the URDF itself: meshes, material libraries, `package.xml`s, the
    /// SRDF.
    pub inputs: Vec<FileRef>,
    /// What was odd but not fatal (missing meshes, an unreadable SRDF), one line each.
    pub warnings: Vec<String>,
    /// The robot's name.
    pub robot: String,
    /// Visual mesh files read, and those that could not be (as written in the URDF).
    pub meshes_found: usize,
    pub meshes_missing: Vec<String>,
    /// The SRDF the default goals came from.
    pub srdf: Option<PathBuf>,
}

/// Options of [`convert_with`].
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Write mimic couplings into `extras.ik` (else into `extras.urdf` only).
    pub mimic: bool,
}

impl Default for Options {
    fn default() -> Self {
        Self { mimic: true }
    }
}

/// Whether a file is to be read as a URDF: its name ends in `.urdf` or `.xacro`, or its first
/// bytes (`head`) are XML with a `<robot` element.
#[must_use]
pub fn looks_like_urdf(path: &Path, head: &[u8]) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if name.ends_with(".urdf") || name.ends_with(".xacro") {
        return true;
    }
    let head = &head[..head.len().min(1 << 16)];
    let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let start = head.iter().position(|b| !b.is_ascii_whitespace());
    start.is_some_and(|s| head[s] == b'<') && head.windows(6).any(|w| w == b"<robot")
}

/// Whether the file at `path` is a URDF (by name, else by its first bytes; files that cannot
/// be read are not).
#[must_use]
pub fn is_urdf(path: &Path) -> bool {
    looks_like_urdf(path, b"")
        || files::read_at_most(path, files::Kind::Rig, 4096)
            .is_ok_and(|r| looks_like_urdf(path, &r.bytes))
}

/// Reads the URDF at `path` and converts it (see the module docs). `allowed`: folders its
/// references may reach besides its own and its packages'.
pub fn to_glb(path: &Path, allowed: &[PathBuf]) -> Result<Converted, LoadError> {
    let label = path.display().to_string();
    let read = files::read(path, files::Kind::Xml).map_err(|e| LoadError::file(&label, e))?;
    convert(path, &read.bytes, allowed)
}

/// Converts the URDF text `bytes`, read from `path`.
pub fn convert(path: &Path, bytes: &[u8], allowed: &[PathBuf]) -> Result<Converted, LoadError> {
    convert_with(path, bytes, allowed, Options::default())
}

/// Like [`convert`], with [`Options`].
pub fn convert_with(
    path: &Path,
    bytes: &[u8],
    allowed: &[PathBuf],
    options: Options,
) -> Result<Converted, LoadError> {
    let label = path.display().to_string();
    let err = |m: String| LoadError::new(&label, LoadErrorKind::Invalid(m));
    crate::io::gltf::contain(|| convert_inner(path, bytes, allowed, options).map_err(err))
        .unwrap_or_else(|p| {
            Err(LoadError::new(
                &label,
                LoadErrorKind::Internal(format!("panic while converting the URDF: {}", p.0)),
            ))
        })
}

fn convert_inner(
    path: &Path,
    bytes: &[u8],
    allowed: &[PathBuf],
    options: Options,
) -> Result<Converted, String> {
    if bytes.len() as u64 > files::MAX_XML_FILE {
        return Err(format!(
            "a URDF may have at most {}",
            files::human_bytes(files::MAX_XML_FILE)
        ));
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if parse::is_xacro_name(&name) {
        return Err(parse::XACRO.into());
    }
    // ROS's parser reads bytes as they are: a file that is not UTF-8 (a Latin-1 comment) is read
    // as Latin-1, with a warning
    let mut early_warnings = Vec::new();
    let text: std::borrow::Cow<str> = match std::str::from_utf8(bytes) {
        Ok(t) => t.into(),
        Err(_) => {
            early_warnings.push("the file is not UTF-8 text; read as Latin-1".to_string());
            bytes
                .iter()
                .map(|&b| char::from(b))
                .collect::<String>()
                .into()
        }
    };
    let mut tree = parse::parse(text.strip_prefix('\u{feff}').unwrap_or(&text))?;
    tree.warnings.splice(0..0, early_warnings);
    let urdf_dir = files::folder_of(path);
    let mut roots = packages::ros_package_path();
    roots.extend(allowed.iter().cloned());
    let pk = packages::Packages::new(&urdf_dir, &roots);
    let mut mesh_files = convert::MeshFiles::new(&urdf_dir, &roots, pk);
    let mut built = convert::build(&tree, &mut mesh_files, options.mimic);
    built.warnings.splice(0..0, tree.warnings.iter().cloned());
    built.inputs.append(&mut mesh_files.packages.inputs);
    let mut ik = json!({"up": "z", "source": "urdf", "robot": tree.robot.name});
    let mut srdf_path = None;
    match srdf::find_and_read(path, &tree.robot.name) {
        Ok(Some(s)) => {
            let goals = srdf::goals(&s, &tree, &built.joint_nodes, &built.link_nodes);
            built.warnings.extend(goals.warnings);
            if !goals.goals.is_empty() {
                ik["default_goals"] = json!(goals
                    .goals
                    .iter()
                    .map(|(e, r)| json!({"effector": e, "chain_root": r}))
                    .collect::<Vec<_>>());
            }
            if let Some((state, values)) = srdf::opening_state(&s.text) {
                let values: serde_json::Map<String, serde_json::Value> = values
                    .into_iter()
                    .filter_map(|(j, v)| Some((built.joint_nodes.get(&j)?.clone(), json!(v))))
                    .collect();
                ik["pose"] = json!({"state": state, "values": values});
            }
            built.inputs.push(s.file.clone());
            srdf_path = Some(s.file.path.clone());
        }
        Ok(None) => {}
        Err(w) => built.warnings.push(w),
    }
    built.json["asset"]["extras"] = json!({ "ik": ik });
    let glb = crate::io::gltf::save::glb_bytes(&built.json, &built.bin)
        .map_err(|e| format!("cannot build the GLB: {e}"))?;
    Ok(Converted {
        glb,
        json: built.json,
        inputs: built.inputs,
        warnings: built.warnings,
        robot: tree.robot.name.clone(),
        meshes_found: built.meshes_found,
        meshes_missing: built.meshes_missing,
        srdf: srdf_path,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urdf_is_told_by_name_or_content() {
        assert!(looks_like_urdf(Path::new("a.URDF"), b""));
        assert!(looks_like_urdf(Path::new("a.urdf.xacro"), b""));
        assert!(looks_like_urdf(
            Path::new("a.xml"),
            b"\xEF\xBB\xBF <?xml?>\n<robot name='r'>"
        ));
        assert!(!looks_like_urdf(Path::new("a.gltf"), b"{\"asset\":{}}"));
        assert!(!looks_like_urdf(Path::new("a.glb"), b"glTF\x02\0\0\0"));
    }
}
