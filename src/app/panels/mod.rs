//! One file per panel. Each draws from the app's state and returns [`Command`](super::Command)s. The solver
//! lab's windows (`residual_plot`, `race`, `jacobian`) only show and hold view state: they
//! never change the document.

pub mod allowed;
pub mod animation;
pub mod goals;
pub mod inspector;
pub mod jacobian;
pub mod outliner;
pub mod race;
pub mod residual_plot;
pub mod solver;
pub mod status;

use crate::kinematics::JointKind;

/// Colour of a joint kind, shared by the outliner and the viewport (sRGB).
#[must_use]
pub fn kind_color(kind: &JointKind) -> egui::Color32 {
    let [r, g, b, _] = crate::render::palette::joint(kind);
    egui::Color32::from_rgb(r, g, b)
}
