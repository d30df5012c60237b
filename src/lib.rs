//! ik-playground: articulated rigs, forward kinematics, Jacobians and numeric IK, glTF import,
//! and the headless benchmark CLI.
//!
//! Conventions, stated once: kinematics is f64 (glam's D-types); transforms are named by what
//! they map (`world_from_joint`); a pose is a flat `&[f64]` in the rig's DOF layout (see
//! [`kinematics::Rig`]); rotations are right-handed, angles in radians.

#[cfg(feature = "gui")]
pub mod app;
pub mod cli;
pub mod ik;
pub mod io;
pub mod kinematics;
pub mod motion;
#[cfg(feature = "gui")]
pub mod render;
