//! Everything the UI can ask for. Panels and the viewport return commands; the app applies
//! them in one place, where undo records them too (see [`super::undo`]).

use std::path::PathBuf;

use glam::DVec3;

use super::document::{GoalMode, Selection};
use super::lab::LabView;
use super::SolverSettings;
use crate::kinematics::JointKind;

/// A change requested by the UI.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Select(Selection),
    /// Set one pose entry (a slider), moving the rig at once.
    SetDof {
        dof: usize,
        value: f64,
    },
    /// Every joint back to its rest value.
    ResetPose,
    /// Change a joint's kind, axis or limits.
    SetJointKind {
        joint: usize,
        kind: JointKind,
    },
    /// Lock or unlock a joint (locked joints are excluded from IK).
    SetLocked {
        joint: usize,
        locked: bool,
    },
    /// Make a joint an effector: add a goal on it.
    AddGoal {
        effector: usize,
    },
    RemoveGoal(usize),
    MoveGoal {
        goal: usize,
        position: DVec3,
    },
    SetGoalMode {
        goal: usize,
        mode: GoalMode,
    },
    SetGoalWeight {
        goal: usize,
        weight: f64,
    },
    SetGoalEnabled {
        goal: usize,
        enabled: bool,
    },
    /// Put the goal back on its effector's current frame.
    SnapGoal(usize),
    SetGoalPriority {
        goal: usize,
        priority: u8,
    },
    /// Pin a goal (hold its effector's frame where it is now; no dragging) or release it.
    SetGoalPinned {
        goal: usize,
        pinned: bool,
    },
    /// Set a goal's chain: only the joints from `root` down to the effector move for it
    /// (`None`: the whole body above the effector).
    SetGoalChain {
        goal: usize,
        root: Option<usize>,
    },
    /// Put a goal's target frame at this orientation (world), for pose goals.
    SetGoalOrientation {
        goal: usize,
        orientation: glam::DQuat,
    },
    /// Copy the pose of the limb `joint` is in onto the opposite limb, mirrored (rigs whose
    /// names pair left and right).
    MirrorPose {
        joint: usize,
    },
    /// While a goal is dragged, move the goal of the opposite limb mirrored.
    SetMirrorDrag(bool),
    /// Ctrl-drag snapping: the grid step (rig units) a dragged goal snaps to.
    SetSnapStep(f64),
    /// Keep drags of planar chains in their plane.
    SetPlaneLock(bool),
    /// The plane goal spheres are dragged in.
    SetDragPlane(super::settings::DragPlane),
    /// Add a pole goal on `joint` (an elbow, a knee) at `position`: it turns its limb, one
    /// priority level below the goals.
    AddPoleOn {
        joint: usize,
        position: DVec3,
    },
    /// Add a pole goal for the limb of this goal's effector.
    AddPole {
        goal: usize,
    },
    SetSolverSettings(SolverSettings),
    SetPlaying(bool),
    /// Run one IK step (one frame's budget) while paused.
    StepOnce,
    /// Open a rig file (loaded off the UI thread; the current rig stays until it has loaded).
    Open(PathBuf),
    /// Stop waiting for a file that is loading; the current rig stays.
    CancelLoad,
    /// Let rig files' references reach this folder too (`--allow-dir`); applies to loads from
    /// now on.
    AllowDir(PathBuf),
    /// Stop allowing the `k`-th of the allowed folders.
    DisallowDir(usize),
    OpenBuiltin(String),
    /// Show the native open dialog.
    OpenDialog,
    DismissError,
    /// Save the rig posed (with its joint metadata) to this file: .glb, .vrm or .gltf.
    SaveAs(PathBuf),
    /// Show the native save dialog for [`Command::SaveAs`].
    SaveAsDialog,
    /// Save over the file the rig came from: asks first (a built-in rig goes to Save As).
    Save,
    /// The user confirmed: write the posed rig over its source file (atomically).
    SaveOverSource,
    /// The user declined the overwrite.
    CancelSave,
    /// Write the pose as JSON to this file.
    ExportPose(PathBuf),
    /// Show the native save dialog for [`Command::ExportPose`].
    ExportPoseDialog,
    /// Pose the rig as one of the file's animations at a time (s); the goals move onto their
    /// effectors.
    PoseFromAnimation {
        clip: usize,
        time: f64,
    },
    /// Undo the last joint edit, goal move or goal change (Ctrl+Z).
    Undo,
    /// Redo what was undone (Ctrl+Shift+Z, Ctrl+Y).
    Redo,
    /// Fit the camera to the rig.
    FrameCamera,
    /// What the viewport draws of a rig with a mesh (View → Show).
    SetViewMode(crate::render::ViewMode),
    /// Draw a robot's collision geometry, translucent (View → Collision geometry).
    SetShowCollision(bool),
    /// Open or close the help overlay (F1, `?`, Help).
    SetHelpOpen(bool),
    /// Open the window listing the folders references may reach (File → Allowed folders).
    ShowAllowedFolders,
    /// Show or hide one of the solver lab's windows or 3-D views (the Lab menu).
    SetLab {
        view: LabView,
        on: bool,
    },
}
