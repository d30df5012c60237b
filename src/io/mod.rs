//! Files: glTF import (rigs from skins or node hierarchies) and the ik-bench formats.

pub mod bench;
pub mod builtin;
pub mod gltf_export;
pub mod gltf_import;

pub use gltf_import::{load_rig, load_rig_from_slice, LoadError, RigFile, Skin};
