//! The ik-bench/1 files: targets, solutions, tracking paths and frames
//! (format: `../shared/bench/README.md`).

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::ik::{Goal, Tolerance};
use crate::kinematics::Rig;

/// A bench file that cannot be used, with the file it came from.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {problem}")]
pub struct BenchError {
    pub path: String,
    pub problem: String,
}

impl BenchError {
    fn new(path: &Path, problem: impl Into<String>) -> Self {
        Self {
            path: path.display().to_string(),
            problem: problem.into(),
        }
    }
}

/// Whether a targets file asks for positions only or full poses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Position,
    Pose,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
pub struct BenchTolerance {
    pub position: f64,
    pub orientation: f64,
}

/// One effector's target in a case: position and (always written) orientation `[x, y, z, w]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct CaseTarget {
    pub position: [f64; 3],
    #[serde(default)]
    pub orientation: Option<[f64; 4]>,
}

/// One IK case: a start pose and the targets.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Case {
    pub seed: Vec<f64>,
    pub targets: Vec<CaseTarget>,
    /// The pose that generated the targets (informative).
    #[serde(default)]
    pub solution: Option<Vec<f64>>,
}

/// An `ik-bench/1` targets file.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Targets {
    pub format: String,
    pub chain: String,
    pub effectors: Vec<String>,
    pub mode: Mode,
    pub dofs: Vec<String>,
    pub tolerance: BenchTolerance,
    pub cases: Vec<Case>,
}

/// The solutions file `verify.py` reads (extra keys are ignored by it).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
pub struct Solutions {
    pub solutions: Vec<Option<Vec<f64>>>,
    pub times_us: Vec<f64>,
    pub iterations: Vec<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cases_run: Option<usize>,
    /// Our own convergence flags (never trusted by the verifier).
    #[serde(default)]
    pub converged: Vec<bool>,
    #[serde(default)]
    pub solver: String,
}

/// A per-frame target of a tracking path.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct FrameTarget {
    pub position: [f64; 3],
}

/// An `ik-bench-track/1` file.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Track {
    pub format: String,
    pub chain: String,
    pub effectors: Vec<String>,
    pub mode: Mode,
    pub dofs: Vec<String>,
    #[serde(default)]
    pub fps: Option<f64>,
    pub start: Vec<f64>,
    #[serde(default)]
    pub certainly_unreachable: Vec<usize>,
    pub frames: Vec<Vec<FrameTarget>>,
}

/// The frames file of a tracking run.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
pub struct Frames {
    pub frames: Vec<Vec<f64>>,
    pub times_us: Vec<f64>,
    pub iterations: Vec<usize>,
    #[serde(default)]
    pub solver: String,
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, BenchError> {
    let text = std::fs::read_to_string(path).map_err(|e| BenchError::new(path, e.to_string()))?;
    serde_json::from_str(&text)
        .map_err(|e| BenchError::new(path, format!("not a valid bench file: {e}")))
}

impl Targets {
    /// Reads and checks a targets file.
    pub fn read(path: &Path) -> Result<Self, BenchError> {
        let t: Targets = read_json(path)?;
        if t.format != "ik-bench/1" {
            return Err(BenchError::new(
                path,
                format!("format is '{}', expected 'ik-bench/1'", t.format),
            ));
        }
        for (i, c) in t.cases.iter().enumerate() {
            if c.seed.len() != t.dofs.len() {
                return Err(BenchError::new(
                    path,
                    format!(
                        "case {i}: seed has {} values for {} dofs",
                        c.seed.len(),
                        t.dofs.len()
                    ),
                ));
            }
            if c.targets.len() != t.effectors.len() {
                return Err(BenchError::new(
                    path,
                    format!(
                        "case {i}: {} targets for {} effectors",
                        c.targets.len(),
                        t.effectors.len()
                    ),
                ));
            }
            if t.mode == Mode::Pose && c.targets.iter().any(|g| g.orientation.is_none()) {
                return Err(BenchError::new(
                    path,
                    format!("case {i}: pose mode needs orientations"),
                ));
            }
        }
        Ok(t)
    }

    /// The chain file, relative to the targets file.
    #[must_use]
    pub fn chain_path(&self, targets_path: &Path) -> PathBuf {
        targets_path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&self.chain)
    }

    /// The suite's tolerance.
    #[must_use]
    pub fn tolerance(&self) -> Tolerance {
        Tolerance {
            position: self.tolerance.position,
            orientation: self.tolerance.orientation,
        }
    }
}

impl Track {
    /// Reads and checks a tracking file.
    pub fn read(path: &Path) -> Result<Self, BenchError> {
        let t: Track = read_json(path)?;
        if t.format != "ik-bench-track/1" {
            return Err(BenchError::new(
                path,
                format!("format is '{}', expected 'ik-bench-track/1'", t.format),
            ));
        }
        if t.start.len() != t.dofs.len() {
            return Err(BenchError::new(
                path,
                "start pose length differs from the dof list",
            ));
        }
        if let Some(i) = t.frames.iter().position(|f| f.len() != t.effectors.len()) {
            return Err(BenchError::new(
                path,
                format!("frame {i}: wrong number of targets"),
            ));
        }
        Ok(t)
    }

    /// The chain file, relative to the track file.
    #[must_use]
    pub fn chain_path(&self, track_path: &Path) -> PathBuf {
        track_path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&self.chain)
    }
}

/// Maps the suite's DOF order onto a rig's pose layout (by DOF name).
#[derive(Clone, Debug)]
pub struct DofMap {
    /// Rig pose entry of each suite DOF.
    to_rig: Vec<usize>,
}

impl DofMap {
    /// Matches every suite DOF name to the rig's; both must list the same DOFs.
    pub fn new(rig: &Rig, suite: &[String], path: &Path) -> Result<Self, BenchError> {
        let names = rig.dof_names();
        if names.len() != suite.len() {
            return Err(BenchError::new(
                path,
                format!(
                    "the file lists {} dofs, the chain has {}",
                    suite.len(),
                    names.len()
                ),
            ));
        }
        let to_rig = suite
            .iter()
            .map(|s| {
                names
                    .iter()
                    .position(|n| n == s)
                    .ok_or_else(|| BenchError::new(path, format!("dof '{s}' is not in the chain")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { to_rig })
    }

    /// Writes a suite-ordered pose into a rig pose.
    pub fn to_rig(&self, suite_q: &[f64], rig_q: &mut [f64]) {
        for (i, &r) in self.to_rig.iter().enumerate() {
            rig_q[r] = suite_q[i];
        }
    }

    /// A rig pose in suite order.
    #[must_use]
    pub fn from_rig(&self, rig_q: &[f64]) -> Vec<f64> {
        self.to_rig.iter().map(|&r| rig_q[r]).collect()
    }
}

/// Effector joint indices for the effector names of a bench file.
pub fn effector_joints(rig: &Rig, names: &[String], path: &Path) -> Result<Vec<usize>, BenchError> {
    names
        .iter()
        .map(|n| {
            rig.find(n)
                .ok_or_else(|| BenchError::new(path, format!("effector '{n}' is not in the chain")))
        })
        .collect()
}

/// The goals of a case.
#[must_use]
pub fn case_goals(effectors: &[usize], mode: Mode, case: &Case) -> Vec<Goal> {
    effectors
        .iter()
        .zip(&case.targets)
        .map(|(&e, t)| {
            let p = DVec3::from_array(t.position);
            match (mode, t.orientation) {
                (Mode::Pose, Some(o)) => Goal::pose(e, p, DQuat::from_array(o).normalize()),
                _ => Goal::position(e, p),
            }
        })
        .collect()
}

/// Writes JSON atomically (see [`super::write_atomic`]).
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    super::write_atomic(path, |w| {
        serde_json::to_writer(w, value).map_err(std::io::Error::other)
    })
}
