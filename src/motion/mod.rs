//! Motion: what moves a rig over time, apart from any window — the per-frame chase that the
//! window, `track` and the bake share ([`chase`]).

pub mod chase;

pub use chase::{Chase, ChaseReport, ChaseSettings, Subject, Target};
