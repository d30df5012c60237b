//! Files: glTF import (rigs from skins or node hierarchies), saving, the ik-bench formats, and
//! [`files`], the one module through which every read and write goes.

pub mod animation;
pub mod bench;
pub mod builtin;
pub mod files;
pub mod gltf;
pub mod gltf_export;
pub mod gltf_save;
pub mod mesh;

pub use gltf::{load_rig, load_rig_allowing, load_rig_from_slice, LoadError, RigFile, Skin};
