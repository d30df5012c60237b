//! The command-line contract, file safety and posing through the CLI (the release binary).
//! One test binary; its modules share `tests/common`.

#[path = "../common/mod.rs"]
mod common;

mod contract;
mod files;
mod posing;
mod posing_families;
#[cfg(feature = "gui")]
mod posing_screenshots;
mod posing_shared;
mod posing_solve;
mod roles;
mod rotation;
mod unchanged;
mod urdf;
mod urdf_wild;
