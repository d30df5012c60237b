//! Files: [`gltf`] (rigs from skins or node hierarchies, their meshes and animations, saving
//! them posed, writing rigs as glTF), the ik-bench formats, the built-in rigs, and [`files`], the
//! one module through which every read and write goes.

pub mod bench;
pub mod builtin;
pub mod files;
pub mod gltf;
pub mod numbers;
pub mod urdf;
pub mod xml;

pub use gltf::{load_rig, load_rig_allowing, load_rig_from_slice, LoadError, RigFile, Skin};
