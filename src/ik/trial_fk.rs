//! The trial state every method that tries a step shares: the world transforms of the pose it
//! stands on, and those of a trial pose beside them, so that a kept step costs a swap and a
//! refused one costs nothing. `lm`, `dls`, `jt`, `pinv`, `sdls` (through the linearized
//! workspace), `ccd` and `fabrik` hold one each.

use glam::{DAffine3, DMat3};

/// A pose's world transforms and joint frames, and a trial pose's beside them.
#[derive(Debug)]
pub(crate) struct TrialFk {
    /// The pose whose transforms are in `world` (to skip FK on a warm start).
    pub(crate) world_q: Vec<f64>,
    /// Whether `world` holds the transforms of `world_q` at all (a zero-DOF rig has an empty
    /// pose from the start, which must not count as "already computed").
    pub(crate) world_valid: bool,
    pub(crate) world: Vec<DAffine3>,
    pub(crate) frames: Vec<DMat3>,
    pub(crate) world_trial: Vec<DAffine3>,
    pub(crate) frames_trial: Vec<DMat3>,
    /// The trial pose, for methods that build it here (the linearized step; `ccd` and `fabrik`
    /// move the pose in place and leave it empty).
    pub(crate) q_trial: Vec<f64>,
}

impl TrialFk {
    /// Buffers for a rig of `joints` joints, holding no pose yet.
    pub(crate) fn new(joints: usize) -> Self {
        Self {
            world_q: Vec::new(),
            world_valid: false,
            world: vec![DAffine3::IDENTITY; joints],
            frames: vec![DMat3::IDENTITY; joints],
            world_trial: vec![DAffine3::IDENTITY; joints],
            frames_trial: vec![DMat3::IDENTITY; joints],
            q_trial: Vec::new(),
        }
    }

    /// Whether `world` holds the transforms of `q`.
    pub(crate) fn holds(&self, q: &[f64]) -> bool {
        self.world_valid && self.world_q == q
    }

    /// Records that `world` holds the transforms of `q` (`current`), or that it may not.
    pub(crate) fn remember(&mut self, q: &[f64], current: bool) {
        self.world_q.clear();
        self.world_q.extend_from_slice(q);
        self.world_valid = current;
    }

    /// The trial is kept: its transforms become the pose's.
    pub(crate) fn accept(&mut self) {
        std::mem::swap(&mut self.world, &mut self.world_trial);
        std::mem::swap(&mut self.frames, &mut self.frames_trial);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kept_trial_swaps_and_the_pose_held_is_remembered() {
        let mut fk = TrialFk::new(2);
        assert!(!fk.holds(&[]), "nothing is held before any FK");
        fk.world_trial[1] = DAffine3::from_translation(glam::DVec3::X);
        fk.accept();
        assert_eq!(fk.world[1].translation, glam::DVec3::X);
        assert_eq!(fk.world_trial[1], DAffine3::IDENTITY);
        fk.remember(&[0.5], true);
        assert!(fk.holds(&[0.5]) && !fk.holds(&[0.4]));
        fk.remember(&[0.5], false);
        assert!(!fk.holds(&[0.5]));
    }
}
