//! Undo / redo of what the user does to a document: joint edits (values, kinds, axes, limits,
//! locks), goal moves and goal changes (add, remove, mode, weight, priority, pin, pole).
//!
//! Before an undoable command is applied, the part of the document it can change is saved (the
//! pose always — IK moves it after every goal change — plus the goals, locks and selection, and
//! the rig itself only for joint-kind edits). A burst of the same command on the same target
//! (a slider or goal being dragged, frame after frame) is one step: it records once.

use std::mem::Discriminant;
use std::time::{Duration, Instant};

use super::command::Command;
use super::document::{Document, GoalEntry, Selection};
use crate::kinematics::Rig;

/// Same command on the same target within this time of the last one: the same undo step.
const COALESCE: Duration = Duration::from_millis(750);

/// Most undo steps kept.
const DEPTH: usize = 200;

/// What an undo step puts back.
#[derive(Clone, Debug)]
struct Snapshot {
    /// The rig, when the step changed it (joint kind, axis or limits).
    rig: Option<Rig>,
    q: Vec<f64>,
    locked: Vec<bool>,
    goals: Vec<GoalEntry>,
    selection: Selection,
}

impl Snapshot {
    fn of(doc: &Document, with_rig: bool) -> Self {
        Self {
            rig: with_rig.then(|| doc.rig().clone()),
            q: doc.q.clone(),
            locked: doc.locked.clone(),
            goals: doc.goals.clone(),
            selection: doc.selection,
        }
    }

    fn restore(self, doc: &mut Document) {
        if let Some(rig) = self.rig {
            doc.file.rig = rig;
        }
        doc.q = self.q;
        doc.locked = self.locked;
        doc.goals = self.goals;
        doc.selection = self.selection;
        doc.reset_fk();
    }
}

/// What a burst coalesces on: the command (its variant, whatever values it carries) and its
/// target (a DOF, joint, goal or clip; `None` when it has none).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct BurstKey {
    command: Discriminant<Command>,
    target: Option<usize>,
}

/// How an undoable command is recorded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Step {
    key: BurstKey,
    /// The command changes the rig itself: its snapshot keeps the rig.
    changes_rig: bool,
}

/// How `cmd` is recorded for undo; `None` for the commands undo leaves alone: the selection,
/// how goals are dragged, the solver, files, undo and redo themselves, and the view. Every
/// command is named here, so that a new one says whether (and how) it is undone.
fn step(cmd: &Command) -> Option<Step> {
    use Command as C;
    let (target, changes_rig) = match *cmd {
        // the pose and the joints
        C::SetDof { dof, .. } => (Some(dof), false),
        C::ResetPose => (None, false),
        C::SetJointKind { joint, .. } => (Some(joint), true),
        C::SetLocked { joint, .. } => (Some(joint), false),
        C::MirrorPose { joint } => (Some(joint), false),
        C::PoseFromAnimation { clip, .. } => (Some(clip), false),
        // the goals
        C::AddGoal { effector } => (Some(effector), false),
        C::RemoveGoal(goal)
        | C::MoveGoal { goal, .. }
        | C::SetGoalMode { goal, .. }
        | C::SetGoalWeight { goal, .. }
        | C::SetGoalEnabled { goal, .. }
        | C::SnapGoal(goal)
        | C::SetGoalPriority { goal, .. }
        | C::SetGoalPinned { goal, .. }
        | C::SetGoalChain { goal, .. }
        | C::SetGoalOrientation { goal, .. }
        | C::AddPole { goal } => (Some(goal), false),
        C::AddPoleOn { joint, .. } => (Some(joint), false),
        // not undone
        C::Select(_)
        | C::SetMirrorDrag(_)
        | C::SetSnapStep(_)
        | C::SetPlaneLock(_)
        | C::SetDragPlane(_)
        | C::SetSolverSettings(_)
        | C::SetPlaying(_)
        | C::StepOnce
        | C::Open(_)
        | C::CancelLoad
        | C::AllowDir(_)
        | C::DisallowDir(_)
        | C::OpenBuiltin(_)
        | C::OpenDialog
        | C::DismissError
        | C::SaveAs(_)
        | C::SaveAsDialog
        | C::Save
        | C::SaveOverSource
        | C::CancelSave
        | C::ExportPose(_)
        | C::ExportPoseDialog
        | C::Undo
        | C::Redo
        | C::FrameCamera
        | C::SetViewMode(_)
        | C::SetShowCollision(_)
        | C::SetHelpOpen(_)
        | C::ShowAllowedFolders
        | C::SetLab { .. } => return None,
    };
    Some(Step {
        key: BurstKey {
            command: std::mem::discriminant(cmd),
            target,
        },
        changes_rig,
    })
}

/// The undo and redo stacks of one document.
#[derive(Debug, Default)]
pub struct History {
    undo: Vec<Snapshot>,
    redo: Vec<Snapshot>,
    /// The last recorded command's burst key, and when it came.
    last: Option<(BurstKey, Instant)>,
}

impl History {
    /// Records the state `cmd` is about to change (if it is undoable); call before applying it.
    pub fn before(&mut self, doc: &Document, cmd: &Command) {
        self.before_at(doc, cmd, Instant::now());
    }

    /// [`History::before`], with `cmd` coming at `now`.
    fn before_at(&mut self, doc: &Document, cmd: &Command, now: Instant) {
        let Some(step) = step(cmd) else {
            return;
        };
        let burst = self
            .last
            .is_some_and(|(key, at)| key == step.key && now.duration_since(at) < COALESCE);
        self.last = Some((step.key, now));
        if burst {
            // the burst's first snapshot holds the state (and rig) from before it
            return;
        }
        self.undo.push(Snapshot::of(doc, step.changes_rig));
        if self.undo.len() > DEPTH {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// Ends a burst: the next command records anew even if it is the same (e.g. a new drag).
    pub fn break_burst(&mut self) {
        self.last = None;
    }

    /// Puts back the state before the last step; `false` when there is nothing to undo.
    pub fn undo(&mut self, doc: &mut Document) -> bool {
        self.last = None;
        Self::shift(&mut self.undo, &mut self.redo, doc)
    }

    /// Re-applies the last undone step; `false` when there is nothing to redo.
    pub fn redo(&mut self, doc: &mut Document) -> bool {
        self.last = None;
        Self::shift(&mut self.redo, &mut self.undo, doc)
    }

    /// Restores the top of `from`, saving the current state (with the rig when that step
    /// changes it) on `to`.
    fn shift(from: &mut Vec<Snapshot>, to: &mut Vec<Snapshot>, doc: &mut Document) -> bool {
        let Some(s) = from.pop() else {
            return false;
        };
        to.push(Snapshot::of(doc, s.rig.is_some()));
        s.restore(doc);
        true
    }

    #[must_use]
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    #[must_use]
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// Forgets everything (a new document).
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use glam::{DQuat, DVec3};

    use super::*;
    use crate::app::document::GoalMode;
    use crate::app::lab::LabView;
    use crate::app::{DragPlane, SolverSettings};

    fn doc() -> Document {
        Document::builtin("planar2").expect("the built-in rig loads")
    }

    fn dof(dof: usize, value: f64) -> Command {
        Command::SetDof { dof, value }
    }

    fn move_goal(goal: usize, x: f64) -> Command {
        Command::MoveGoal {
            goal,
            position: DVec3::new(x, 0.0, 0.0),
        }
    }

    /// How many undo steps `cmds` make, each coming `gap` after the one before.
    fn steps(cmds: &[Command], gap: Duration) -> usize {
        let doc = doc();
        let mut h = History::default();
        let start = Instant::now();
        for (k, cmd) in (0u32..).zip(cmds) {
            h.before_at(&doc, cmd, start + gap * k);
        }
        h.undo.len()
    }

    #[test]
    fn a_burst_of_one_command_on_one_target_is_one_step() {
        let quick = Duration::from_millis(100);
        assert_eq!(steps(&[dof(0, 0.1), dof(0, 0.2), dof(0, 0.3)], quick), 1);
        assert_eq!(steps(&[move_goal(1, 0.1), move_goal(1, 0.2)], quick), 1);
        assert_eq!(steps(&[Command::ResetPose, Command::ResetPose], quick), 1);
        // the time counts from the burst's last command, not its first
        let slow = COALESCE - Duration::from_millis(50);
        assert_eq!(steps(&[dof(0, 0.1), dof(0, 0.2), dof(0, 0.3)], slow), 1);
        assert_eq!(steps(&[dof(0, 0.1), dof(0, 0.2)], COALESCE), 2);
        // commands that are not undone neither record nor end a burst
        let between = [
            dof(0, 0.1),
            Command::Select(Selection::None),
            Command::SetLab {
                view: LabView::Race,
                on: true,
            },
            dof(0, 0.2),
        ];
        assert_eq!(steps(&between, quick), 1);
    }

    #[test]
    fn another_target_or_another_command_is_another_step() {
        let quick = Duration::from_millis(100);
        assert_eq!(steps(&[dof(0, 0.1), dof(1, 0.1), dof(0, 0.2)], quick), 3);
        assert_eq!(steps(&[move_goal(0, 0.1), move_goal(1, 0.1)], quick), 2);
        // the same number as a target of different commands
        let same_number = [
            dof(0, 0.1),
            Command::SetLocked {
                joint: 0,
                locked: true,
            },
            Command::AddGoal { effector: 0 },
            Command::RemoveGoal(0),
            move_goal(0, 0.1),
            Command::SetGoalMode {
                goal: 0,
                mode: GoalMode::Pose,
            },
            Command::SetGoalWeight {
                goal: 0,
                weight: 2.0,
            },
            Command::SetGoalEnabled {
                goal: 0,
                enabled: false,
            },
            Command::SnapGoal(0),
            Command::SetGoalPriority {
                goal: 0,
                priority: 1,
            },
            Command::SetGoalPinned {
                goal: 0,
                pinned: true,
            },
            Command::AddPole { goal: 0 },
            Command::AddPoleOn {
                joint: 0,
                position: DVec3::ZERO,
            },
            Command::PoseFromAnimation { clip: 0, time: 0.0 },
            Command::SetGoalChain {
                goal: 0,
                root: None,
            },
            Command::SetGoalOrientation {
                goal: 0,
                orientation: DQuat::IDENTITY,
            },
            Command::MirrorPose { joint: 0 },
        ];
        assert_eq!(steps(&same_number, quick), same_number.len());
    }

    #[test]
    fn a_burst_ends_when_told_and_at_undo_and_redo() {
        let mut doc = doc();
        let before = doc.q.clone();
        let mut h = History::default();
        h.before(&doc, &dof(0, 0.1));
        doc.q[0] = 0.1;
        h.before(&doc, &dof(0, 0.2));
        doc.q[0] = 0.2;
        // the burst's step holds the pose from before it
        assert!(h.undo(&mut doc));
        assert_eq!(doc.q, before);
        assert!(h.redo(&mut doc));
        assert_eq!(doc.q[0], 0.2);
        h.before(&doc, &dof(0, 0.3));
        h.break_burst();
        h.before(&doc, &dof(0, 0.4));
        assert_eq!(h.undo.len(), 3);
        assert!(h.redo.is_empty());
    }

    /// Which commands record a step, and which of those keep the rig.
    #[test]
    fn which_commands_are_recorded() {
        let doc = doc();
        let kind = doc.rig().joints()[0].kind.clone();
        let file = PathBuf::from("x.glb");
        // (command, None: not recorded / Some(keeps the rig))
        let cases = [
            (Command::Select(Selection::Joint(0)), None),
            (dof(0, 0.1), Some(false)),
            (Command::ResetPose, Some(false)),
            (Command::SetJointKind { joint: 0, kind }, Some(true)),
            (
                Command::SetLocked {
                    joint: 0,
                    locked: true,
                },
                Some(false),
            ),
            (Command::AddGoal { effector: 0 }, Some(false)),
            (Command::RemoveGoal(0), Some(false)),
            (move_goal(0, 0.1), Some(false)),
            (
                Command::SetGoalMode {
                    goal: 0,
                    mode: GoalMode::Position,
                },
                Some(false),
            ),
            (
                Command::SetGoalWeight {
                    goal: 0,
                    weight: 1.0,
                },
                Some(false),
            ),
            (
                Command::SetGoalEnabled {
                    goal: 0,
                    enabled: true,
                },
                Some(false),
            ),
            (Command::SnapGoal(0), Some(false)),
            (
                Command::SetGoalPriority {
                    goal: 0,
                    priority: 0,
                },
                Some(false),
            ),
            (
                Command::SetGoalPinned {
                    goal: 0,
                    pinned: false,
                },
                Some(false),
            ),
            (
                Command::SetGoalChain {
                    goal: 0,
                    root: Some(0),
                },
                Some(false),
            ),
            (
                Command::SetGoalOrientation {
                    goal: 0,
                    orientation: DQuat::IDENTITY,
                },
                Some(false),
            ),
            (Command::MirrorPose { joint: 0 }, Some(false)),
            (Command::SetMirrorDrag(true), None),
            (Command::SetSnapStep(0.1), None),
            (Command::SetPlaneLock(true), None),
            (Command::SetDragPlane(DragPlane::Ground), None),
            (
                Command::AddPoleOn {
                    joint: 0,
                    position: DVec3::ONE,
                },
                Some(false),
            ),
            (Command::AddPole { goal: 0 }, Some(false)),
            (Command::SetSolverSettings(SolverSettings::default()), None),
            (Command::SetPlaying(false), None),
            (Command::StepOnce, None),
        ];
        for (cmd, recorded) in cases.into_iter().chain(file_history_and_view_cases(file)) {
            let mut h = History::default();
            h.before(&doc, &cmd);
            let got = h.undo.first().map(|s| s.rig.is_some());
            assert_eq!(got, recorded, "{cmd:?}");
        }
    }

    /// The files', the history's and the view's commands: none is recorded.
    fn file_history_and_view_cases(file: PathBuf) -> Vec<(Command, Option<bool>)> {
        vec![
            (Command::Open(file.clone()), None),
            (Command::CancelLoad, None),
            (Command::AllowDir(PathBuf::from(".")), None),
            (Command::DisallowDir(0), None),
            (Command::OpenBuiltin("planar2".into()), None),
            (Command::OpenDialog, None),
            (Command::DismissError, None),
            (Command::SaveAs(file.clone()), None),
            (Command::SaveAsDialog, None),
            (Command::Save, None),
            (Command::SaveOverSource, None),
            (Command::CancelSave, None),
            (Command::ExportPose(file), None),
            (Command::ExportPoseDialog, None),
            (
                Command::PoseFromAnimation { clip: 0, time: 0.5 },
                Some(false),
            ),
            (Command::Undo, None),
            (Command::Redo, None),
            (Command::FrameCamera, None),
            (Command::SetViewMode(crate::render::ViewMode::Mesh), None),
            (Command::SetShowCollision(true), None),
            (Command::SetHelpOpen(true), None),
            (Command::ShowAllowedFolders, None),
            (
                Command::SetLab {
                    view: LabView::Ellipsoid,
                    on: true,
                },
                None,
            ),
        ]
    }
}
