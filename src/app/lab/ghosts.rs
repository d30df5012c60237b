//! Two-bone ghosts: both analytic elbow solutions of the two-bone solver as ghost skeletons.

use glam::DAffine3;

use super::PoseKey;
use crate::app::document::Document;
use crate::ik::{IkError, Problem, Tolerance, TwoBoneSolver};
use crate::render::Srgba;

/// Colours of the two analytic two-bone solutions' ghosts (translucent).
pub const GHOST_COLOURS: [Srgba; 2] = [[0x6c, 0xb8, 0xff, 0x58], [0xff, 0x8c, 0xd0, 0x58]];

/// Both analytic solutions of the two-bone solver for the document's single position goal
/// (`Err` says why there are none to show).
pub fn two_bone_poses(doc: &Document) -> Result<[Option<Vec<f64>>; 2], String> {
    let goals = doc.solver_goals();
    let problem = Problem {
        rig: doc.rig(),
        goals: &goals,
        locked: &doc.locked,
        tolerance: Tolerance::default(),
    };
    two_bone_solutions(&problem, &doc.q)
}

/// Both elbow solutions of [`TwoBoneSolver::solutions`] (no pole), or why there are none (the
/// solver's own `check` reason: not a single position goal, no pin elbow with a rotating
/// parent, …).
fn two_bone_solutions(problem: &Problem, q: &[f64]) -> Result<[Option<Vec<f64>>; 2], String> {
    TwoBoneSolver::default()
        .solutions(problem, q)
        .map_err(|e| match e {
            IkError::Unsupported { reason, .. } => reason,
            other => other.to_string(),
        })
}

/// The ghosts' state.
#[derive(Debug, Default)]
pub struct GhostState {
    /// Whether the ghosts are shown.
    pub enabled: bool,
    /// Which elbow solutions are shown (`[+θ, −θ]`; a missing one is excluded by the joint
    /// limits), or why there are none.
    pub status: Option<Result<[bool; 2], String>>,
    key: Option<PoseKey>,
    /// World transforms of each solution (`None`: that elbow solution does not exist).
    poses: [Option<Vec<DAffine3>>; 2],
}

impl GhostState {
    pub(super) fn refresh(&mut self, doc: &Document) {
        if self.key.as_ref().is_some_and(|k| k.matches(doc)) {
            return;
        }
        self.key = Some(PoseKey::of(doc));
        self.poses = [None, None];
        match two_bone_poses(doc) {
            Ok(solutions) => {
                let mut shown = [false; 2];
                for ((slot, q), shown) in self.poses.iter_mut().zip(solutions).zip(&mut shown) {
                    if let Some(q) = q.filter(|q| doc.rig().check_pose(q).is_ok()) {
                        let mut world = Vec::new();
                        crate::kinematics::forward_kinematics(doc.rig(), &q, &mut world);
                        *slot = Some(world);
                        *shown = true;
                    }
                }
                self.status = Some(Ok(shown));
            }
            Err(e) => self.status = Some(Err(e)),
        }
    }

    /// World transforms of the shown ghosts, with their colours.
    pub fn ghosts(&self) -> impl Iterator<Item = (&[DAffine3], Srgba)> {
        self.poses
            .iter()
            .zip(GHOST_COLOURS)
            .filter_map(|(p, c)| p.as_deref().map(|w| (w, c)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn two_bone_ghosts_on_the_humanoid_arm() {
        let mut doc = Document::builtin("humanoid").expect("humanoid");
        for g in doc.goals.iter_mut().skip(1) {
            g.enabled = false;
        }
        doc.goals[0].position += DVec3::new(-0.2, -0.2, 0.15);
        // the elbow's range (0 to 2.5 rad) leaves one of the two elbow solutions
        let solutions = two_bone_poses(&doc).expect("shoulder ball + elbow pin: a two-bone arm");
        assert_eq!(solutions.iter().filter(|s| s.is_some()).count(), 1);
        let mut ghosts = GhostState::default();
        ghosts.refresh(&doc);
        assert_eq!(ghosts.ghosts().count(), 1);
        // and a second goal rules the ghosts out, with the solver's reason
        doc.goals[1].enabled = true;
        ghosts.refresh(&doc);
        assert!(matches!(&ghosts.status, Some(Err(why)) if !why.is_empty()));
        assert_eq!(ghosts.ghosts().count(), 0);
    }
}
