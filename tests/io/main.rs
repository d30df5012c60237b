//! Reading and writing files: the project's assets, the shared corpora, hostile files, saving,
//! animations.
//! One test binary; its modules share `tests/common`.

#[path = "../common/mod.rs"]
mod common;

mod animation;
mod assets;
mod bodies;
mod gltf_corpus;
mod gltf_invalid;
mod hostile;
mod save;
mod skinning_sets;
mod urdf;
mod urdf_wild;
