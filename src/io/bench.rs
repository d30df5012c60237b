//! The ik-bench/1 files: targets, solutions, tracking paths and frames
//! (format: `../shared/bench/README.md`).

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use super::files::{self, FileRef};
use super::numbers::{short, short_all};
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

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<(T, FileRef), BenchError> {
    let read =
        files::read(path, files::Kind::Bench).map_err(|e| BenchError::new(path, e.problem))?;
    let value = serde_json::from_slice(&read.bytes)
        .map_err(|e| BenchError::new(path, format!("not a valid bench file: {e}")))?;
    Ok((value, read.file))
}

/// The first name that appears twice in `names`.
fn first_duplicate(names: &[String]) -> Option<&str> {
    let mut seen = std::collections::HashSet::with_capacity(names.len());
    names
        .iter()
        .find(|n| !seen.insert(n.as_str()))
        .map(String::as_str)
}

/// Refuses duplicate DOF or effector names.
fn check_names(path: &Path, dofs: &[String], effectors: &[String]) -> Result<(), BenchError> {
    for (list, what) in [(dofs, "dofs"), (effectors, "effectors")] {
        if let Some(d) = first_duplicate(list) {
            return Err(BenchError::new(
                path,
                format!(
                    "'{}' appears twice in {what}; each may be named once",
                    d.escape_debug()
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses a non-finite number.
fn check_finite(path: &Path, values: &[f64], what: impl Fn() -> String) -> Result<(), BenchError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(BenchError::new(
            path,
            format!("{}: {} is not a finite number", what(), short(*v)),
        )),
        None => Ok(()),
    }
}

/// A chain named by a bench file, resolved in the bench file's folder (and the allowed
/// folders): the path to read it from, as spelled, once it is known to stay inside.
fn resolve_chain(path: &Path, chain: &str, allowed: &[PathBuf]) -> Result<PathBuf, BenchError> {
    let real = files::Folders::beside(path, allowed)
        .resolve(chain)
        .map_err(|e| BenchError::new(path, format!("chain: {e}")))?;
    let relative = !Path::new(chain).is_absolute()
        && !chain
            .get(..5)
            .is_some_and(|p| p.eq_ignore_ascii_case("file:"));
    // a relative chain is read as spelled (messages name it so); an absolute one where it is
    Ok(if relative {
        files::folder_of(path).join(chain)
    } else {
        real
    })
}

impl Targets {
    /// Reads and checks a targets file.
    pub fn read(path: &Path) -> Result<Self, BenchError> {
        Self::read_file(path).map(|(t, _)| t)
    }

    /// Reads and checks a targets file; also hands back the file read.
    pub fn read_file(path: &Path) -> Result<(Self, FileRef), BenchError> {
        let (t, file): (Targets, FileRef) = read_json(path)?;
        let file = file.described("the targets file");
        if t.format != "ik-bench/1" {
            return Err(BenchError::new(
                path,
                format!(
                    "format is '{}', expected 'ik-bench/1'",
                    t.format.escape_debug()
                ),
            ));
        }
        check_names(path, &t.dofs, &t.effectors)?;
        let tol = [t.tolerance.position, t.tolerance.orientation];
        if tol.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(BenchError::new(
                path,
                format!(
                    "tolerance {{position: {}, orientation: {}}} must be positive and finite",
                    short(tol[0]),
                    short(tol[1])
                ),
            ));
        }
        for (i, c) in t.cases.iter().enumerate() {
            if c.seed.len() != t.dofs.len() {
                return Err(BenchError::new(
                    path,
                    format!(
                        "case {i}: the seed has {} value(s) for {} DOF(s)",
                        c.seed.len(),
                        t.dofs.len()
                    ),
                ));
            }
            if c.targets.len() != t.effectors.len() {
                return Err(BenchError::new(
                    path,
                    format!(
                        "case {i}: {} target(s) for {} effector(s)",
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
            check_finite(path, &c.seed, || format!("case {i}: seed"))?;
            for (k, g) in c.targets.iter().enumerate() {
                check_finite(path, &g.position, || {
                    format!("case {i}: target {k}: position")
                })?;
                if let Some(o) = g.orientation {
                    // scaled first, so that huge but finite entries do not overflow
                    let big = o.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    let norm = big * o.iter().map(|v| (v / big).powi(2)).sum::<f64>().sqrt();
                    if !(norm.is_finite() && norm > 1e-9) {
                        return Err(BenchError::new(
                            path,
                            format!(
                                "case {i}: target {k}: orientation [{}] is not a rotation",
                                short_all(&o, ", ")
                            ),
                        ));
                    }
                }
            }
        }
        Ok((t, file))
    }

    /// The chain file, relative to the targets file: it must stay inside the targets file's
    /// folder or one of `allowed`.
    pub fn chain_path(
        &self,
        targets_path: &Path,
        allowed: &[PathBuf],
    ) -> Result<PathBuf, BenchError> {
        resolve_chain(targets_path, &self.chain, allowed)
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
        Self::read_file(path).map(|(t, _)| t)
    }

    /// Reads and checks a tracking file; also hands back the file read.
    pub fn read_file(path: &Path) -> Result<(Self, FileRef), BenchError> {
        let (t, file): (Track, FileRef) = read_json(path)?;
        let file = file.described("the tracking file");
        if t.format != "ik-bench-track/1" {
            return Err(BenchError::new(
                path,
                format!(
                    "format is '{}', expected 'ik-bench-track/1'",
                    t.format.escape_debug()
                ),
            ));
        }
        check_names(path, &t.dofs, &t.effectors)?;
        check_finite(path, &t.start, || "start".to_string())?;
        if let Some(fps) = t.fps {
            if !(fps.is_finite() && fps > 0.0) {
                return Err(BenchError::new(
                    path,
                    format!("fps {} must be positive and finite", short(fps)),
                ));
            }
        }
        for (i, f) in t.frames.iter().enumerate() {
            for (k, g) in f.iter().enumerate() {
                check_finite(path, &g.position, || format!("frame {i}: target {k}"))?;
            }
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
        Ok((t, file))
    }

    /// The chain file, relative to the track file: it must stay inside the track file's folder
    /// or one of `allowed`.
    pub fn chain_path(
        &self,
        track_path: &Path,
        allowed: &[PathBuf],
    ) -> Result<PathBuf, BenchError> {
        resolve_chain(track_path, &self.chain, allowed)
    }
}

/// Maps the suite's DOF order onto a rig's pose layout (by DOF name).
///
/// The file may list a subset of the rig's DOFs (a robot's arm without its fingers, say): every
/// joint none of whose DOFs is listed is held at its rest value and locked ([`DofMap::locked`]).
/// A joint with some of its DOFs listed and others not is an error.
#[derive(Clone, Debug)]
pub struct DofMap {
    /// Rig pose entry of each suite DOF.
    to_rig: Vec<usize>,
    /// Per rig joint: whether the file leaves it out (held at rest).
    locked: Vec<bool>,
    /// The rig's rest pose, where the unlisted DOFs stay.
    rest: Vec<f64>,
}

impl DofMap {
    /// Matches every suite DOF name to the rig's; each must be in the rig, once.
    pub fn new(rig: &Rig, suite: &[String], path: &Path) -> Result<Self, BenchError> {
        let names = rig.dof_names();
        if suite.len() > names.len() {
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
                names.iter().position(|n| n == s).ok_or_else(|| {
                    BenchError::new(
                        path,
                        format!("dof '{}' is not in the chain", s.escape_debug()),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut listed = vec![false; names.len()];
        for &r in &to_rig {
            listed[r] = true;
        }
        let mut locked = vec![false; rig.len()];
        for (j, l) in locked.iter_mut().enumerate() {
            let range = rig.dof_range(j);
            let n = range.clone().filter(|&d| listed[d]).count();
            if n == 0 && !range.is_empty() {
                *l = true;
            } else if n != range.len() {
                return Err(BenchError::new(
                    path,
                    format!(
                        "dofs lists some of joint '{}''s values but not all",
                        rig.joint(j).name.escape_debug()
                    ),
                ));
            }
        }
        Ok(Self {
            to_rig,
            locked,
            rest: rig.rest_pose(),
        })
    }

    /// Per rig joint: whether the file leaves its DOFs out, so it is held at rest (for
    /// [`crate::ik::Problem::locked`]).
    #[must_use]
    pub fn locked(&self) -> &[bool] {
        &self.locked
    }

    /// The names of the joints the file leaves out.
    #[must_use]
    pub fn held_joints<'r>(&self, rig: &'r Rig) -> Vec<&'r str> {
        (0..rig.len())
            .filter(|&j| self.locked[j])
            .map(|j| rig.joint(j).name.as_str())
            .collect()
    }

    /// Writes a suite-ordered pose into a rig pose (the unlisted DOFs at rest).
    pub fn to_rig(&self, suite_q: &[f64], rig_q: &mut [f64]) {
        for (d, r) in rig_q.iter_mut().enumerate() {
            if let Some(&v) = self.rest.get(d) {
                *r = v;
            }
        }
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
            rig.find(n).ok_or_else(|| {
                BenchError::new(
                    path,
                    format!("effector '{}' is not in the chain", n.escape_debug()),
                )
            })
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

/// A value as JSON bytes (what the bench subcommands write).
pub fn json_bytes<T: Serialize>(value: &T) -> Result<Vec<u8>, serde_json::Error> {
    serde_json::to_vec(value)
}
