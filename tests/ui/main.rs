//! The real window through egui_kittest (headless, wgpu on any adapter).
//! One test binary; its modules share `tests/common`.

#[path = "../common/mod.rs"]
mod common;

mod lab;
mod mesh;
mod mimic;
mod posing;
mod urdf;
mod window;
