//! Undo / redo of what the user does to a document: joint edits (values, kinds, axes, limits,
//! locks), goal moves and goal changes (add, remove, mode, weight, priority, pin, pole).
//!
//! Before an undoable command is applied, the part of the document it can change is saved (the
//! pose always — IK moves it after every goal change — plus the goals, locks and selection, and
//! the rig itself only for joint-kind edits). A burst of the same command on the same target
//! (a slider or goal being dragged, frame after frame) is one step: it records once.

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

/// Which command on which target (for coalescing), and whether it changes the rig.
fn key(cmd: &Command) -> Option<((u8, usize), bool)> {
    let k = match *cmd {
        Command::SetDof { dof, .. } => ((0, dof), false),
        Command::ResetPose => ((1, 0), false),
        Command::SetJointKind { joint, .. } => ((2, joint), true),
        Command::SetLocked { joint, .. } => ((3, joint), false),
        Command::AddGoal { effector } => ((4, effector), false),
        Command::RemoveGoal(g) => ((5, g), false),
        Command::MoveGoal { goal, .. } => ((6, goal), false),
        Command::SetGoalMode { goal, .. } => ((7, goal), false),
        Command::SetGoalWeight { goal, .. } => ((8, goal), false),
        Command::SetGoalEnabled { goal, .. } => ((9, goal), false),
        Command::SnapGoal(g) => ((10, g), false),
        Command::SetGoalPriority { goal, .. } => ((11, goal), false),
        Command::SetGoalPinned { goal, .. } => ((12, goal), false),
        Command::AddPole { goal } => ((13, goal), false),
        Command::AddPoleOn { joint, .. } => ((18, joint), false),
        Command::PoseFromAnimation { clip, .. } => ((14, clip), false),
        Command::SetGoalChain { goal, .. } => ((15, goal), false),
        Command::SetGoalOrientation { goal, .. } => ((16, goal), false),
        Command::MirrorPose { joint } => ((17, joint), false),
        _ => return None,
    };
    Some(k)
}

/// The undo and redo stacks of one document.
#[derive(Debug, Default)]
pub struct History {
    undo: Vec<Snapshot>,
    redo: Vec<Snapshot>,
    last: Option<((u8, usize), Instant)>,
}

impl History {
    /// Records the state `cmd` is about to change (if it is undoable); call before applying it.
    pub fn before(&mut self, doc: &Document, cmd: &Command) {
        let Some((k, with_rig)) = key(cmd) else {
            return;
        };
        let now = Instant::now();
        let burst = self
            .last
            .is_some_and(|(lk, at)| lk == k && now.duration_since(at) < COALESCE);
        self.last = Some((k, now));
        if burst {
            // the burst's first snapshot holds the state (and rig) from before it
            return;
        }
        self.undo.push(Snapshot::of(doc, with_rig));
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
