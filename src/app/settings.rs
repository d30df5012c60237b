//! What the user sets that is not the document: the solver's settings (saved with the session)
//! and how goals are dragged.

use crate::ik::{self, Tolerance};

/// Solver settings the user edits, generic over how the method is held: [`SolverSettings`] holds
/// an [`ik::Method`]; a saved session reads the method's name as text ([`SavedSettings`]), so a
/// name this version does not know drops the settings with a message, not the whole session.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SolverSettingsOf<M> {
    pub method: M,
    pub iterations_per_frame: usize,
    /// Every method's own settings (the panel shows the chosen method's).
    pub params: ik::SolverParams,
    /// Position tolerance in millimetres (rig units are metres).
    pub tolerance_mm: f64,
    /// Whether IK chases the goals every frame.
    pub playing: bool,
}

/// The settings the window runs with.
pub type SolverSettings = SolverSettingsOf<ik::Method>;
/// The settings as a session saves them (the method by name).
pub type SavedSettings = SolverSettingsOf<String>;

impl<M: From<ik::Method>> Default for SolverSettingsOf<M> {
    fn default() -> Self {
        Self {
            method: ik::Method::default().into(),
            iterations_per_frame: 8,
            params: ik::SolverParams::default(),
            tolerance_mm: 0.01,
            playing: true,
        }
    }
}

impl SolverSettings {
    /// These settings as a session saves them.
    #[must_use]
    pub fn saved(&self) -> SavedSettings {
        SolverSettingsOf {
            method: self.method.name().to_string(),
            iterations_per_frame: self.iterations_per_frame,
            params: self.params,
            tolerance_mm: self.tolerance_mm,
            playing: self.playing,
        }
    }

    /// Saved settings read back, if their method is one this version knows.
    pub fn from_saved(s: &SavedSettings) -> Result<Self, ik::IkError> {
        Ok(SolverSettingsOf {
            method: s.method.parse()?,
            iterations_per_frame: s.iterations_per_frame,
            params: s.params,
            tolerance_mm: s.tolerance_mm,
            playing: s.playing,
        })
    }

    /// How the window's chase runs: these settings, with recovery from stalls.
    #[must_use]
    pub fn chase(&self) -> crate::motion::ChaseSettings {
        crate::motion::ChaseSettings {
            iterations_per_frame: self.iterations_per_frame,
            tolerance: self.tolerance(),
            recover: true,
        }
    }

    /// When a goal counts as reached.
    #[must_use]
    pub fn tolerance(&self) -> Tolerance {
        Tolerance {
            position: self.tolerance_mm * 1e-3,
            orientation: 1e-4,
        }
    }
}

/// How goals are dragged (editor options, not part of the document).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EditOptions {
    /// A dragged goal moves the goal of the opposite limb mirrored.
    pub mirror_drag: bool,
    /// The grid step (rig units) a goal snaps to while Ctrl is held.
    pub snap_step: f64,
    /// A goal whose chain turns about one axis only is dragged in the chain's plane.
    pub plane_lock: bool,
    /// The plane a goal sphere is dragged in.
    pub drag_plane: DragPlane,
}

/// The plane a dragged goal sphere moves in (the wheel moves it along the plane's normal).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DragPlane {
    /// Facing the camera, through the goal: the goal follows the pointer on screen.
    #[default]
    View,
    /// The ground's plane through the goal: a goal lifts only with the wheel, and a paw
    /// dragged across the floor stays at its height.
    Ground,
    /// Two of the effector's own axes, the pair that faces the camera most: the goal moves
    /// along the bone's frame.
    Bone,
}

impl DragPlane {
    /// Every plane, in the order the Goals panel lists them.
    pub const ALL: [DragPlane; 3] = [DragPlane::View, DragPlane::Ground, DragPlane::Bone];

    /// How the Goals panel and the status bar name it.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            DragPlane::View => "view plane",
            DragPlane::Ground => "ground plane",
            DragPlane::Bone => "bone axes",
        }
    }
}

impl Default for EditOptions {
    fn default() -> Self {
        Self {
            mirror_drag: false,
            snap_step: 0.05,
            plane_lock: true,
            drag_plane: DragPlane::View,
        }
    }
}
