//! Files: [`open`], the one way in for every rig (glTF, URDF, built-in); [`gltf`] (rigs from
//! skins or node hierarchies, their meshes and animations, saving them posed, writing rigs as
//! glTF); [`urdf`] (robots, converted to GLB); the ik-bench formats, the built-in rigs, and
//! [`files`], the one module through which every read and write goes.

pub mod bench;
pub mod builtin;
pub mod files;
pub mod gltf;
pub mod numbers;
pub mod open;
pub mod shapes;
pub mod urdf;
pub mod xml;

pub use gltf::{load_rig_from_slice, LoadError, RigFile, Skin};
pub use open::{
    load_gltf, load_gltf_allowing, load_rig, load_rig_allowing, open, open_builtin, Opened, Origin,
    Rules,
};
