//! The reachable workspace: effector positions over random poses inside the limits of the
//! chain that moves it, recomputed only when the rig, the effector or the locks change.

use std::time::Instant;

use glam::{DAffine3, DVec3, Vec3};
use rand::rngs::SmallRng;
use rand::SeedableRng;

use crate::app::document::Document;
use crate::ik::{self, Problem, Tolerance};
use crate::kinematics::{local_transform_at, JointKind, Rig};

/// Random poses sampled for the reachable-workspace cloud.
pub const CLOUD_SAMPLES: usize = 4000;

/// What a workspace cloud was sampled for.
#[derive(Clone, Debug, PartialEq)]
struct CloudKey {
    rig: u64,
    effector: usize,
    /// The grabbed point and the chain root of the goal sampled.
    point: [u64; 3],
    root: Option<usize>,
    /// The joints held still while sampling, with their values.
    held: Vec<(usize, Vec<f64>)>,
}

/// The reachable-workspace point cloud of one effector.
#[derive(Debug, Default)]
pub struct ReachCloud {
    /// Whether the cloud is shown.
    pub enabled: bool,
    /// The effector the cloud belongs to.
    pub effector: Option<usize>,
    /// Effector positions (world) over [`CLOUD_SAMPLES`] random poses.
    pub points: Vec<Vec3>,
    /// How long the last sampling took (ms).
    pub sample_ms: f64,
    /// How many times it was sampled (for tests: not once per frame).
    pub computed: usize,
    /// Bumped whenever `points` changes.
    pub(super) version: usize,
    key: Option<CloudKey>,
}

/// The chain that moves `effector`, root first, and which of its joints the cloud holds still:
/// locked joints and free joints (a floating base would make the workspace unbounded).
/// The path from the root to `effector`, and per joint on it whether it is held still while
/// sampling: locked, free, or above the goal's chain root `root`.
fn chain(
    rig: &Rig,
    locked: &[bool],
    effector: usize,
    root: Option<usize>,
) -> (Vec<usize>, Vec<bool>) {
    let path = rig.path_to_root(effector);
    let held = path
        .iter()
        .map(|&j| {
            locked.get(j).copied().unwrap_or(false)
                || matches!(rig.joint(j).kind, JointKind::Free)
                || root.is_some_and(|r| !rig.is_ancestor_or_self(r, j))
        })
        .collect();
    (path, held)
}

/// The goal a cloud is sampled for: its effector, grabbed point and chain root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudGoal {
    pub effector: usize,
    pub point: DVec3,
    pub root: Option<usize>,
}

impl ReachCloud {
    fn key(doc: &Document, goal: CloudGoal) -> CloudKey {
        let rig = doc.rig();
        let (path, held) = chain(rig, &doc.locked, goal.effector, goal.root);
        CloudKey {
            rig: rig.id(),
            effector: goal.effector,
            point: goal.point.to_array().map(f64::to_bits),
            root: goal.root,
            held: path
                .iter()
                .zip(&held)
                .filter(|(_, &h)| h)
                .map(|(&j, _)| (j, doc.q[rig.dof_range(j)].to_vec()))
                .collect(),
        }
    }

    /// Samples the cloud again if the rig, the effector or the held joints changed.
    pub fn refresh(&mut self, doc: &Document, goal: Option<CloudGoal>) {
        let Some(g) = goal.filter(|g| g.effector < doc.rig().len()) else {
            if self.key.is_some() {
                self.points.clear();
                self.effector = None;
                self.key = None;
                self.version += 1;
            }
            return;
        };
        let key = Self::key(doc, g);
        if self.key.as_ref() == Some(&key) {
            return;
        }
        let t0 = Instant::now();
        self.points = sample_workspace(doc.rig(), &doc.q, &doc.locked, g, CLOUD_SAMPLES, 0x1ab);
        self.sample_ms = t0.elapsed().as_secs_f64() * 1e3;
        self.effector = Some(g.effector);
        self.key = Some(key);
        self.computed += 1;
        self.version += 1;
        log::info!(
            "workspace of {}: {} poses sampled in {:.1} ms",
            doc.rig().joint(g.effector).name,
            self.points.len(),
            self.sample_ms
        );
    }
}

/// Positions of a goal's grabbed point over `n` random poses of the chain that moves it
/// ([`ik::sample_pose`] inside the limits; locked and free joints, and joints above the goal's
/// chain root, keep their values from `q`), seeded.
#[must_use]
pub fn sample_workspace(
    rig: &Rig,
    q: &[f64],
    locked: &[bool],
    goal: CloudGoal,
    n: usize,
    seed: u64,
) -> Vec<Vec3> {
    let effector = goal.effector;
    if effector >= rig.len() || rig.check_pose(q).is_err() {
        return Vec::new();
    }
    let (path, held) = chain(rig, locked, effector, goal.root);
    // Sample only the chain: everything off it (and the held joints) counts as locked.
    let mut hold = vec![true; rig.len()];
    for (&j, &h) in path.iter().zip(&held) {
        hold[j] = h;
    }
    let goals = [ik::Goal::position(effector, DVec3::ZERO)];
    let problem = Problem {
        rig,
        goals: &goals,
        locked: &hold,
        tolerance: Tolerance::default(),
    };
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut sample = q.to_vec();
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        ik::sample_pose(&problem, q, &mut rng, &mut sample);
        // forward kinematics along the chain only
        let mut world = DAffine3::IDENTITY;
        for &j in &path {
            world *= local_transform_at(rig, j, &sample);
        }
        let p = world.transform_point3(goal.point);
        if p.is_finite() {
            out.push(p.as_vec3());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn workspace_points_are_fk_of_sampled_poses() {
        let doc = Document::builtin("humanoid").expect("humanoid");
        let rig = doc.rig();
        let hand = rig.find("hand_l").expect("hand_l");
        let shoulder = rig.find("shoulder_l").expect("shoulder_l");
        let goal = CloudGoal {
            effector: hand,
            point: DVec3::new(0.0, 0.05, 0.0),
            root: Some(shoulder),
        };
        let pts = sample_workspace(rig, &doc.q, &doc.locked, goal, 50, 7);
        // the same poses, by full forward kinematics
        let (path, held) = chain(rig, &doc.locked, hand, goal.root);
        let mut hold = vec![true; rig.len()];
        for (&j, &h) in path.iter().zip(&held) {
            hold[j] = h;
        }
        let goals = [ik::Goal::position(hand, DVec3::ZERO)];
        let problem = Problem {
            rig,
            goals: &goals,
            locked: &hold,
            tolerance: Tolerance::default(),
        };
        let mut rng = SmallRng::seed_from_u64(7);
        let (mut q, mut world) = (doc.q.clone(), Vec::new());
        let clavicle = rig.find("clavicle_l").expect("clavicle_l");
        for p in &pts {
            ik::sample_pose(&problem, &doc.q, &mut rng, &mut q);
            crate::kinematics::forward_kinematics(rig, &q, &mut world);
            // nothing above the chain root moves
            assert_eq!(q[rig.dof_range(clavicle)], doc.q[rig.dof_range(clavicle)]);
            let want = world[hand].transform_point3(goal.point);
            assert!(p.as_dvec3().distance(want) < 1e-5);
        }
        // the chain does move: the points spread
        let spread = pts
            .iter()
            .map(|p| p.distance(pts[0]))
            .fold(0.0f32, f32::max);
        assert!(spread > 0.1, "the cloud did not spread: {spread}");
    }
}
