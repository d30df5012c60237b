//! The solver lab: what the lab views compute, apart from how they are drawn. One file per
//! view:
//!
//! * `history` — [`ResidualHistory`], the chase's residual, one entry per iteration (the chase's
//!   search records each through its observer, [`crate::ik::Search::observed`]).
//! * `race` — [`run_race`]: every method of [`crate::ik::Method::ALL`] from the same start
//!   towards the same goals, on copies of the document's pose, with a timed
//!   [`crate::ik::solve`] per method.
//! * `jacobian` — [`JacobianAnalysis`]: the Jacobian of the current goals at the current pose,
//!   its singular values and condition number, and the focus effector's manipulability
//!   ellipsoid and columns.
//! * `ghosts` — both analytic two-bone elbow solutions as ghost skeletons ([`GhostState`]).
//! * `workspace` — [`ReachCloud`]: effector positions over random poses inside the limits of
//!   the chain that moves it, recomputed only when the rig, the effector or the locks change.
//! * `overlay` — [`LabOverlay`]: the 3D parts of all of these, as plain data for the viewport.
//!
//! This file holds what they share ([`Lab`], the colours, the focus goal). Nothing here draws:
//! the panels in [`super::panels`] do, and [`LabOverlay::push_into`] adds the 3D parts to the
//! viewport's [`crate::render::SceneView`].

mod ghosts;
mod history;
mod jacobian_analysis;
mod overlay;
mod race;
mod reach_cloud;

use glam::DVec3;

use super::document::{Document, GoalMode, Selection};
use crate::kinematics::JacobianSpace;
use crate::render::Srgba;

pub use ghosts::{two_bone_poses, GhostState, GHOST_COLOURS};
pub use history::{ResidualHistory, HISTORY_LEN};
pub use jacobian_analysis::{
    condition_and_rank, EffectorBlock, JacobianAnalysis, JacobianState, DEFAULT_ARROW_SCALE,
    DEFAULT_DISPLAY_SCALE,
};
pub use overlay::{LabOverlay, OverlayArrow, CLOUD_COLOUR, ELLIPSOID_FILL, ELLIPSOID_OUTLINE};
pub use race::{
    run_race, RaceEntry, RaceOutcome, RaceResults, RaceRun, RaceSetup, RaceState,
    RACE_TIMING_REPEATS,
};
pub use reach_cloud::{sample_workspace, CloudGoal, ReachCloud, CLOUD_SAMPLES};

/// Smallest residual the log-scale plots show (mm); exact zeros are drawn here.
pub const PLOT_FLOOR_MM: f64 = 1e-7;

/// A distinct colour per Jacobian column (shared by the heat map's labels and the arrows):
/// hues spaced by the golden angle.
#[must_use]
pub fn column_colour(i: usize) -> Srgba {
    let h = (i as f64 * 0.618_033_988_749_895 + 0.08).fract() * 6.0;
    let (s, v) = (0.62, 0.98);
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let u = |t: f64| ((t + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    [u(r), u(g), u(b), 0xff]
}

/// A distinct colour per race method (the first is the default method's).
#[must_use]
pub fn method_colour(i: usize) -> Srgba {
    const COLOURS: [Srgba; 8] = [
        [0xff, 0xd6, 0x3a, 0xff],
        [0x4c, 0xc4, 0xff, 0xff],
        [0xff, 0x6e, 0x5a, 0xff],
        [0x8c, 0xe0, 0x5a, 0xff],
        [0xc0, 0x8c, 0xff, 0xff],
        [0xff, 0x9e, 0x30, 0xff],
        [0x3c, 0xe0, 0xc8, 0xff],
        [0xff, 0x7c, 0xc8, 0xff],
    ];
    COLOURS.get(i).copied().unwrap_or_else(|| column_colour(i))
}

/// The goal the lab's per-effector views follow: the selected goal, else the first enabled goal
/// on the selected joint, else the first enabled goal. An index into `doc.goals`.
#[must_use]
pub fn focus_goal(doc: &Document) -> Option<usize> {
    let enabled = |k: usize| doc.goals.get(k).is_some_and(|g| g.enabled);
    let picked = match doc.selection {
        Selection::Goal(k) if enabled(k) => Some(k),
        Selection::Joint(j) => {
            (0..doc.goals.len()).find(|&k| enabled(k) && doc.goals[k].effector == j)
        }
        _ => None,
    };
    picked.or_else(|| (0..doc.goals.len()).find(|&k| enabled(k)))
}

/// What the pose-dependent lab views were computed for (recomputed when it changes).
#[derive(Clone, Debug, PartialEq)]
struct PoseKey {
    rig: u64,
    q: Vec<f64>,
    goals: Vec<(usize, DVec3, GoalMode, bool)>,
    locked: Vec<bool>,
    focus: Option<usize>,
}

impl PoseKey {
    fn of(doc: &Document) -> Self {
        Self {
            rig: doc.rig().id(),
            q: doc.q.clone(),
            goals: doc
                .goals
                .iter()
                .map(|g| (g.effector, g.position, g.mode, g.enabled))
                .collect(),
            locked: doc.locked.clone(),
            focus: focus_goal(doc),
        }
    }

    fn matches(&self, doc: &Document) -> bool {
        self.rig == doc.rig().id()
            && self.q == doc.q
            && self.locked == doc.locked
            && self.focus == focus_goal(doc)
            && self.goals.len() == doc.goals.len()
            && self
                .goals
                .iter()
                .zip(&doc.goals)
                .all(|(a, g)| *a == (g.effector, g.position, g.mode, g.enabled))
    }
}

/// Which lab windows are open.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LabWindows {
    /// The live residual plot.
    pub residual: bool,
    /// The race.
    pub race: bool,
    /// The Jacobian view.
    pub jacobian: bool,
}

/// One of the lab's windows or 3D views, by name: what the Lab menu and the windows' close
/// buttons switch ([`Command::SetLab`](super::Command::SetLab)) and what
/// `screenshot --window --lab` opens. The CLI takes its values and their help from here, so a
/// variant's name and doc line are part of the command line's contract.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LabView {
    /// The live residual plot.
    Residual,
    /// The race of every method.
    Race,
    /// The Jacobian window.
    Jacobian,
    /// The manipulability ellipsoid in the viewport.
    Ellipsoid,
    /// The Jacobian columns as arrows in the viewport.
    Arrows,
    /// Both analytic two-bone solutions as ghosts.
    Ghosts,
    /// The reachable-workspace point cloud.
    Workspace,
}

/// A snapshot of the lab's view settings ([`Lab::view_state`]); the fields copy [`Lab`]'s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabViewState {
    pub windows: LabWindows,
    pub space: JacobianSpace,
    pub show_ellipsoid: bool,
    pub show_arrows: bool,
    pub scale: f64,
    pub arrow_scale: f64,
    pub ghosts: bool,
    pub cloud: bool,
    /// Wall time of the last finished race (a new one changes it).
    pub race_finished: Option<f64>,
}

/// The solver lab's state (UI state: none of it is part of the document).
#[derive(Debug, Default)]
pub struct Lab {
    /// Which windows are open.
    pub windows: LabWindows,
    /// The chase's residual per iteration.
    pub history: ResidualHistory,
    /// The race window.
    pub race: RaceState,
    /// The Jacobian view and its 3D overlays.
    pub jacobian: JacobianState,
    /// The two-bone ghosts.
    pub ghosts: GhostState,
    /// The reachable-workspace cloud.
    pub cloud: ReachCloud,
}

impl Lab {
    /// A new rig: forget what belonged to the old one.
    pub fn new_document(&mut self) {
        self.history.clear();
        self.race.results = None;
        self.jacobian.analysis = None;
        self.jacobian.key = None;
    }

    /// Everything that decides what the lab views show (to notice a change made in a window).
    #[must_use]
    pub fn view_state(&self) -> LabViewState {
        LabViewState {
            windows: self.windows,
            space: self.jacobian.space,
            show_ellipsoid: self.jacobian.show_ellipsoid,
            show_arrows: self.jacobian.show_arrows,
            scale: self.jacobian.scale,
            arrow_scale: self.jacobian.arrow_scale,
            ghosts: self.ghosts.enabled,
            cloud: self.cloud.enabled,
            race_finished: self.race.results.as_ref().map(|r| r.elapsed_ms),
        }
    }

    /// Whether `view` is shown.
    #[must_use]
    pub fn shows(&self, view: LabView) -> bool {
        match view {
            LabView::Residual => self.windows.residual,
            LabView::Race => self.windows.race,
            LabView::Jacobian => self.windows.jacobian,
            LabView::Ellipsoid => self.jacobian.show_ellipsoid,
            LabView::Arrows => self.jacobian.show_arrows,
            LabView::Ghosts => self.ghosts.enabled,
            LabView::Workspace => self.cloud.enabled,
        }
    }

    /// Shows or hides `view` (for [`Command::SetLab`](super::Command::SetLab) only: the one
    /// place that switches the lab's views).
    pub(in crate::app) fn set_shown(&mut self, view: LabView, on: bool) {
        let flag = match view {
            LabView::Residual => &mut self.windows.residual,
            LabView::Race => &mut self.windows.race,
            LabView::Jacobian => &mut self.windows.jacobian,
            LabView::Ellipsoid => &mut self.jacobian.show_ellipsoid,
            LabView::Arrows => &mut self.jacobian.show_arrows,
            LabView::Ghosts => &mut self.ghosts.enabled,
            LabView::Workspace => &mut self.cloud.enabled,
        };
        *flag = on;
    }

    /// Whether the 3D view needs the Jacobian.
    #[must_use]
    pub fn needs_jacobian(&self) -> bool {
        self.windows.jacobian || self.jacobian.show_ellipsoid || self.jacobian.show_arrows
    }

    /// Brings the pose-dependent views up to date with `doc` (after the frame's IK step) and
    /// fills `overlay` with their 3D parts. Cheap when nothing changed: each view recomputes
    /// only when its inputs did.
    pub fn update(&mut self, doc: &Document, overlay: &mut LabOverlay) {
        overlay.clear();
        if self.needs_jacobian() {
            self.jacobian.refresh(doc);
        }
        let js = &self.jacobian;
        if let Some(block) = js.analysis.as_ref().and_then(|a| a.effector.as_ref()) {
            let s = js.scale;
            if js.show_ellipsoid {
                overlay.ellipsoid = Some((
                    block.position,
                    [0, 1, 2].map(|i| block.directions[i] * (block.sigma[i] * s)),
                ));
            }
            if js.show_arrows {
                overlay
                    .arrows
                    .extend(block.columns.iter().enumerate().map(|(i, c)| OverlayArrow {
                        from: block.position,
                        vector: *c * js.arrow_scale,
                        colour: column_colour(i),
                    }));
            }
        }
        let mut notes = Vec::new();
        if self.ghosts.enabled {
            self.ghosts.refresh(doc);
            for (world, colour) in self.ghosts.ghosts() {
                overlay.ghosts.push((world.to_vec(), colour));
            }
            match &self.ghosts.status {
                Some(Ok(shown)) => {
                    let part = |on: bool, what: &str| {
                        if on {
                            what.to_string()
                        } else {
                            format!("{what}: excluded by the limits")
                        }
                    };
                    notes.push(format!(
                        "two-bone ghosts: {}, {}",
                        part(shown[0], "elbow +θ (blue)"),
                        part(shown[1], "elbow −θ (pink)")
                    ));
                }
                Some(Err(why)) => notes.push(format!("two-bone ghosts: {why}")),
                None => {}
            }
        }
        if self.cloud.enabled {
            let goal = focus_goal(doc)
                .map(|k| {
                    let g = &doc.goals[k];
                    CloudGoal {
                        effector: g.effector,
                        point: g.point,
                        root: g.root,
                    }
                })
                .or(match doc.selection {
                    Selection::Joint(j) => Some(CloudGoal {
                        effector: j,
                        point: DVec3::ZERO,
                        root: None,
                    }),
                    _ => None,
                });
            self.cloud.refresh(doc, goal);
            // copied only when it was sampled again
            if overlay.cloud_built != Some(self.cloud.version) {
                overlay.cloud.clone_from(&self.cloud.points);
                overlay.cloud_built = Some(self.cloud.version);
            }
            notes.push(match self.cloud.effector {
                Some(e) => format!(
                    "reachable workspace of {}: {} random poses",
                    doc.rig().joint(e).name,
                    self.cloud.points.len()
                ),
                None => "reachable workspace: select a goal or a joint".into(),
            });
        } else {
            overlay.cloud.clear();
            overlay.cloud_built = None;
        }
        if !notes.is_empty() {
            overlay.note = Some(notes.join("\n"));
        }
    }
}
