//! The renderer: shaders, golden images, skinning, headless screenshots.
//! One test binary; its modules share `tests/common`.

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod golden;
mod models;
mod shaders;
mod skinning;
