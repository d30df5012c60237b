//! The CPU-side scene: what to draw (instanced solids, thick lines, translucent triangles) and
//! what can be picked, built from a rig's world transforms. Plain data, refilled every frame
//! into the same `Vec`s.
//!
//! This file holds [`SceneView`], its options and the primitives everything else is drawn
//! with; beside it:
//!
//! * `instances` — the GPU records ([`MeshInstance`], [`LineInstance`], [`TriVertex`]) and
//!   their flags;
//! * `selection` — what the app hands in and the picker gets back ([`Highlights`],
//!   [`GoalMarker`], [`PickTarget`], [`Pickable`]);
//! * [`palette`] — the viewer's colours;
//! * `rig` — [`SceneView::fill_from_rig`]: bones, joint markers and the ground grid;
//! * `gizmos` — the goal handles and the selected joint's axis and limits;
//! * `overlays` — the solver lab's 3D views (ellipsoids, arrows, ghosts, point clouds).

mod bones;
mod gizmos;
mod instances;
mod overlays;
pub mod palette;
mod selection;

use glam::{Affine3A, DAffine3, DMat3, DVec3, Mat3, Vec3};

use super::camera::Up;
use super::mesh::MeshKind;
use crate::kinematics::Rig;
pub use bones::guess_up;
pub use instances::{
    LineInstance, MeshInstance, TriVertex, FLAG_GRID_FADE, FLAG_OVERLAY, FLAG_UNLIT,
};
pub use selection::{
    Axis, GoalMarker, Highlights, PickShape, PickTarget, Pickable, RANK_HELPER, RANK_MOVING,
};

/// An sRGB colour with straight (not premultiplied) alpha, one byte per channel.
pub type Srgba = [u8; 4];

/// What the viewport shows of a rig that has a mesh.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum ViewMode {
    /// The skinned mesh alone (goal handles stay).
    Mesh,
    /// Bones and joint markers alone.
    Skeleton,
    /// Mesh and skeleton, depth-tested together (the skeleton is mostly inside).
    Both,
    /// The mesh, with the skeleton drawn through it.
    #[default]
    XRay,
}

impl ViewMode {
    /// Every mode, in menu order.
    pub const ALL: [ViewMode; 4] = [
        ViewMode::XRay,
        ViewMode::Both,
        ViewMode::Mesh,
        ViewMode::Skeleton,
    ];

    /// The name shown in menus and taken by `--view`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ViewMode::Mesh => "mesh",
            ViewMode::Skeleton => "skeleton",
            ViewMode::Both => "both",
            ViewMode::XRay => "x-ray",
        }
    }

    /// Whether the skeleton is drawn.
    #[must_use]
    pub fn shows_skeleton(self) -> bool {
        self != ViewMode::Mesh
    }

    /// Whether the mesh is drawn.
    #[must_use]
    pub fn shows_mesh(self) -> bool {
        self != ViewMode::Skeleton
    }
}

/// What the scene shows, besides the rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneOptions {
    /// Up axis: the ground grid lies across it.
    pub up: Up,
    /// Ground grid.
    pub show_grid: bool,
    /// World axis triad at the origin.
    pub show_world_axes: bool,
    /// The selected joint's axis and limits.
    pub show_limits: bool,
    /// Multiplies the automatic joint marker size.
    pub marker_scale: f32,
    /// Radius of a goal sphere in world units; `None` = from the rig's size. (Set it from the
    /// camera distance each frame for handles of constant screen size.)
    pub handle_radius: Option<f32>,
    /// Mesh and skeleton. [`SceneView::fill_from_rig`] leaves the skeleton out in
    /// [`ViewMode::Mesh`], so set [`ViewMode::Skeleton`] for rigs without a mesh.
    pub view: ViewMode,
    /// A robot's collision geometry, translucent over its visual meshes.
    pub show_collision: bool,
    /// The direction towards the viewer (the view ring of a pose goal's handle faces it);
    /// `None`: no view ring.
    pub towards_viewer: Option<Vec3>,
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self {
            up: Up::Y,
            show_grid: true,
            show_collision: false,
            show_world_axes: true,
            show_limits: true,
            marker_scale: 1.0,
            handle_radius: None,
            view: ViewMode::Skeleton,
            towards_viewer: None,
        }
    }
}

/// Everything the renderer draws and the picker tests, as plain data.
///
/// Fill it with [`SceneView::fill_from_rig`] every frame; the `Vec`s keep their capacity, so
/// a steady frame allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct SceneView {
    /// What to show; read by [`SceneView::fill_from_rig`].
    pub options: SceneOptions,
    /// Opaque instances, one list per [`MeshKind`] (index with [`MeshKind::index`]).
    pub meshes: [Vec<MeshInstance>; MeshKind::COUNT],
    /// Thick lines (drawn after the solids, depth-tested, not depth-writing).
    pub lines: Vec<LineInstance>,
    /// Translucent triangles, three vertices each (drawn before the lines).
    pub tris: Vec<TriVertex>,
    /// Pick targets, tested by [`super::pick`].
    pub pickables: Vec<Pickable>,
    /// Box around the rig's joints, `None` for an empty rig.
    pub rig_bounds: Option<(Vec3, Vec3)>,
    /// Box around everything drawn but the grid (rig, markers, goals): what to frame.
    pub bounds: Option<(Vec3, Vec3)>,
    /// Centre of the ground grid (where its fade is measured from).
    pub grid_centre: Vec3,
    /// Distance from the grid centre at which grid lines have faded out.
    pub grid_radius: f32,
    /// Radius of a joint marker, as chosen for this rig (world units).
    pub marker_radius: f32,
    /// The mesh's skinning palette (see [`super::MeshModel::fill_palette`]); filled by the
    /// caller, not by [`SceneView::fill_from_rig`]. Drawn when the view shows the mesh and its
    /// length matches the model the renderer has.
    pub skin_palette: Vec<[[f32; 4]; 4]>,
    positions: Vec<Vec3>,
}

fn v3(d: DVec3) -> Vec3 {
    d.as_vec3()
}

/// Largest 1, 2 or 5 × 10^k not above `x`.
fn nice_floor(x: f32) -> f32 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f32.powf(x.log10().floor());
    let m = x / p;
    p * if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    }
}

/// A rotation taking +Y to `dir` (unit), with +X as close to `roll_hint` as possible.
fn basis_y(dir: Vec3, roll_hint: Vec3) -> Mat3 {
    let mut x = roll_hint - dir * roll_hint.dot(dir);
    if x.length_squared() < 1e-8 {
        x = dir.any_orthogonal_vector();
    }
    let x = x.normalize();
    let z = x.cross(dir);
    Mat3::from_cols(x, dir, z)
}

impl SceneView {
    /// An empty scene with default options.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// A scene of `rig` at the pose whose world transforms are `world` and joint frames
    /// `frames` (both from [`crate::kinematics::forward_kinematics_frames`]).
    #[must_use]
    pub fn from_rig(
        rig: &Rig,
        world: &[DAffine3],
        frames: &[DMat3],
        selection: &Highlights,
        goals: &[GoalMarker],
    ) -> Self {
        let mut s = Self::new();
        s.fill_from_rig(rig, world, frames, selection, goals);
        s
    }

    /// Empties every list (keeping capacity).
    pub fn clear(&mut self) {
        for m in &mut self.meshes {
            m.clear();
        }
        self.lines.clear();
        self.tris.clear();
        self.pickables.clear();
        self.rig_bounds = None;
        self.bounds = None;
    }

    /// Adds a solid.
    pub fn push_mesh(
        &mut self,
        kind: MeshKind,
        world_from_mesh: Affine3A,
        colour: Srgba,
        flags: u32,
    ) {
        self.meshes[kind.index()].push(MeshInstance::new(world_from_mesh, colour, flags));
    }

    /// Adds a line from `a` to `b`, `width` pixels wide.
    pub fn push_line(&mut self, a: Vec3, b: Vec3, colour: Srgba, width: f32, flags: u32) {
        self.lines.push(LineInstance {
            a: a.to_array(),
            width,
            b: b.to_array(),
            flags,
            colour,
            dash: 0.0,
        });
    }

    /// Adds a dashed line (`dash` = period in world units).
    pub fn push_dashed_line(
        &mut self,
        a: Vec3,
        b: Vec3,
        colour: Srgba,
        width: f32,
        dash: f32,
        flags: u32,
    ) {
        self.lines.push(LineInstance {
            a: a.to_array(),
            width,
            b: b.to_array(),
            flags,
            colour,
            dash,
        });
    }

    /// Adds a translucent triangle.
    pub fn push_tri(&mut self, p: [Vec3; 3], colour: Srgba) {
        for q in p {
            self.tris.push(TriVertex {
                position: q.to_array(),
                colour,
            });
        }
    }

    /// Adds a circle of `segments` lines around `centre` in the plane across `normal`.
    #[allow(clippy::too_many_arguments)]
    pub fn push_circle(
        &mut self,
        centre: Vec3,
        normal: Vec3,
        radius: f32,
        colour: Srgba,
        width: f32,
        flags: u32,
        segments: usize,
    ) {
        let (e1, e2) = normal.normalize_or(Vec3::Y).any_orthonormal_pair();
        self.push_arc(
            centre,
            e1 * radius,
            e2 * radius,
            0.0,
            std::f32::consts::TAU,
            colour,
            width,
            flags,
            segments,
        );
    }

    /// Adds the arc `centre + cos t · u + sin t · v` for t in `[t0, t1]`.
    #[allow(clippy::too_many_arguments)]
    fn push_arc(
        &mut self,
        centre: Vec3,
        u: Vec3,
        v: Vec3,
        t0: f32,
        t1: f32,
        colour: Srgba,
        width: f32,
        flags: u32,
        segments: usize,
    ) {
        let n = segments.max(1);
        let at = |k: usize| {
            let t = t0 + (t1 - t0) * k as f32 / n as f32;
            centre + u * t.cos() + v * t.sin()
        };
        let mut prev = at(0);
        for k in 1..=n {
            let p = at(k);
            self.push_line(prev, p, colour, width, flags);
            prev = p;
        }
    }

    /// Widens [`SceneView::bounds`] to take in the box `lo`..`hi` (e.g. the skinned mesh's).
    pub fn include_box(&mut self, lo: Vec3, hi: Vec3) {
        if lo.is_finite() && hi.is_finite() {
            self.grow_bounds(lo, 0.0);
            self.grow_bounds(hi, 0.0);
        }
    }

    fn grow_bounds(&mut self, p: Vec3, margin: f32) {
        let m = Vec3::splat(margin);
        self.bounds = Some(match self.bounds {
            None => (p - m, p + m),
            Some((lo, hi)) => (lo.min(p - m), hi.max(p + m)),
        });
    }
}

#[cfg(test)]
pub(crate) mod tests_support {
    use crate::kinematics::{BallLimits, Joint, JointKind, Limits, Rig, Trs};
    use glam::DVec3;

    /// base (fixed) – shoulder (ball, limited) – elbow (pin about z) – slide (prism along x) – tip.
    pub fn arm() -> Rig {
        let t = |x: f64, y: f64, z: f64| Trs {
            translation: DVec3::new(x, y, z),
            ..Trs::IDENTITY
        };
        Rig::new(vec![
            Joint::new("base", None, t(0.0, 0.0, 0.0), JointKind::Fixed),
            Joint::new(
                "shoulder",
                Some(0),
                t(0.0, 0.5, 0.0),
                JointKind::Ball {
                    limits: BallLimits {
                        swing: Some(0.8),
                        twist: Some(Limits { lo: -0.5, hi: 0.5 }),
                        twist_axis: DVec3::Y,
                    },
                },
            ),
            Joint::new(
                "elbow",
                Some(1),
                t(0.0, 0.6, 0.0),
                JointKind::Revolute {
                    axis: DVec3::Z,
                    limits: Some(Limits { lo: -2.0, hi: 0.3 }),
                },
            ),
            Joint::new(
                "slide",
                Some(2),
                t(0.4, 0.0, 0.0),
                JointKind::Prismatic {
                    axis: DVec3::X,
                    limits: Some(Limits { lo: 0.0, hi: 0.2 }),
                },
            ),
            Joint::new("tip", Some(3), t(0.2, 0.0, 0.0), JointKind::Fixed),
        ])
        .expect("valid rig")
    }
}

#[cfg(test)]
mod tests {
    use super::tests_support::arm;
    use super::*;
    use crate::kinematics::{forward_kinematics_frames, Joint, JointKind, Trs};

    fn scene_of(rig: &Rig, selection: Highlights, goals: &[GoalMarker]) -> SceneView {
        let (mut w, mut f) = (Vec::new(), Vec::new());
        forward_kinematics_frames(rig, &rig.rest_pose(), &mut w, &mut f);
        SceneView::from_rig(rig, &w, &f, &selection, goals)
    }

    #[test]
    fn one_bone_per_parent_child_pair_and_one_marker_per_joint() {
        let rig = arm();
        let s = scene_of(&rig, Highlights::default(), &[]);
        assert_eq!(s.meshes[MeshKind::Bone.index()].len(), rig.len() - 1);
        let markers: usize = [MeshKind::Sphere, MeshKind::Cylinder, MeshKind::Cube]
            .iter()
            .map(|k| s.meshes[k.index()].len())
            .sum();
        assert_eq!(markers, rig.len());
        assert_eq!(s.meshes[MeshKind::Cylinder.index()].len(), 1, "one pin");
        assert_eq!(s.meshes[MeshKind::Cube.index()].len(), 1, "one prism");
        let (lo, hi) = s.rig_bounds.expect("bounds");
        assert!((hi.y - 1.1).abs() < 1e-5 && lo.y.abs() < 1e-6);
        assert!(!s.lines.is_empty(), "grid");
        assert!(s.tris.is_empty(), "no limits without a selection");
    }

    #[test]
    fn bones_run_from_parent_to_child() {
        let rig = arm();
        let s = scene_of(&rig, Highlights::default(), &[]);
        for m in &s.meshes[MeshKind::Bone.index()] {
            let a = m.world_from_mesh();
            let head = a.transform_point3(Vec3::ZERO);
            let tail = a.transform_point3(Vec3::Y);
            assert!(s.positions.iter().any(|p| p.distance(head) < 1e-5));
            assert!(s.positions.iter().any(|p| p.distance(tail) < 1e-5));
            assert!(
                a.matrix3.determinant() > 0.0,
                "culling needs a proper rotation"
            );
        }
    }

    #[test]
    fn selection_adds_limit_gizmos_and_goals_add_handles() {
        let rig = arm();
        for (j, fills) in [(1, true), (2, true), (3, false), (0, false)] {
            let s = scene_of(
                &rig,
                Highlights {
                    joint: Some(j),
                    ..Default::default()
                },
                &[],
            );
            assert_eq!(!s.tris.is_empty(), fills, "joint {j}");
        }
        let goals = [
            GoalMarker::new(4, DVec3::new(0.5, 0.8, 0.3)),
            GoalMarker {
                unreachable: true,
                ..GoalMarker::new(2, DVec3::new(3.0, 0.0, 0.0))
            },
        ];
        let s = scene_of(&rig, Highlights::default(), &goals);
        let overlay = s
            .meshes
            .iter()
            .flatten()
            .filter(|m| m.flags & FLAG_OVERLAY != 0)
            .count();
        assert_eq!(
            overlay,
            2 * (1 + 3 + 3),
            "sphere + 3 shafts + 3 heads per goal"
        );
        assert!(s.meshes[MeshKind::Sphere.index()]
            .iter()
            .any(|m| m.colour == palette::GOAL_UNREACHABLE));
        let (lo, hi) = s.bounds.expect("bounds");
        assert!(hi.x >= 3.0 && lo.y <= 0.0);
        let goal_targets = s.pickables.iter().filter(|p| p.target.is_goal()).count();
        assert_eq!(goal_targets, 2 * 4);
    }

    #[test]
    fn refilling_keeps_capacity() {
        let rig = arm();
        let (mut w, mut f) = (Vec::new(), Vec::new());
        forward_kinematics_frames(&rig, &rig.rest_pose(), &mut w, &mut f);
        let sel = Highlights {
            joint: Some(2),
            ..Default::default()
        };
        let goals = [GoalMarker::new(4, DVec3::new(0.5, 0.8, 0.3))];
        let mut s = SceneView::new();
        s.fill_from_rig(&rig, &w, &f, &sel, &goals);
        let caps = (
            s.lines.capacity(),
            s.tris.capacity(),
            s.pickables.capacity(),
        );
        let lens = (s.lines.len(), s.tris.len(), s.pickables.len());
        for _ in 0..5 {
            s.fill_from_rig(&rig, &w, &f, &sel, &goals);
        }
        assert_eq!(lens, (s.lines.len(), s.tris.len(), s.pickables.len()));
        assert_eq!(
            caps,
            (
                s.lines.capacity(),
                s.tris.capacity(),
                s.pickables.capacity()
            )
        );
    }

    #[test]
    fn up_guess() {
        let rig = arm();
        let (mut w, mut f) = (Vec::new(), Vec::new());
        forward_kinematics_frames(&rig, &rig.rest_pose(), &mut w, &mut f);
        assert_eq!(guess_up(&rig, &w, &f), Up::Y);
        let t = |z: f64| Trs {
            translation: DVec3::new(0.0, 0.0, z),
            ..Trs::IDENTITY
        };
        let robot = Rig::new(vec![
            Joint::new(
                "j1",
                None,
                t(0.0),
                JointKind::Revolute {
                    axis: DVec3::Z,
                    limits: None,
                },
            ),
            Joint::new(
                "j2",
                Some(0),
                t(0.3),
                JointKind::Revolute {
                    axis: DVec3::Y,
                    limits: None,
                },
            ),
            Joint::new("tip", Some(1), t(0.4), JointKind::Fixed),
        ])
        .expect("valid");
        forward_kinematics_frames(&robot, &robot.rest_pose(), &mut w, &mut f);
        assert_eq!(guess_up(&robot, &w, &f), Up::Z);
    }

    #[test]
    fn odd_inputs_do_not_panic() {
        let rig = arm();
        let (mut w, mut f) = (Vec::new(), Vec::new());
        forward_kinematics_frames(&rig, &rig.rest_pose(), &mut w, &mut f);
        let goals = [
            GoalMarker::new(99, DVec3::ONE),
            GoalMarker::new(1, DVec3::splat(f64::NAN)),
        ];
        let sel = Highlights {
            joint: Some(42),
            ..Default::default()
        };
        let mut s = SceneView::new();
        // Stale transforms (fewer than joints), no frames, out-of-range indices, NaN goal.
        s.fill_from_rig(&rig, &w[..2], &[], &sel, &goals);
        assert_eq!(s.meshes[MeshKind::Bone.index()].len(), 1);
        s.fill_from_rig(&rig, &[], &[], &sel, &goals);
        assert!(s.rig_bounds.is_none());
        let mut nan = w.clone();
        nan[2].translation = DVec3::splat(f64::NAN);
        s.fill_from_rig(&rig, &nan, &f, &sel, &goals);
        assert!(s.lines.iter().all(|l| l.width > 0.0));
    }

    #[test]
    fn lab_overlays_add_what_they_say() {
        let rig = arm();
        let (mut w, mut f) = (Vec::new(), Vec::new());
        forward_kinematics_frames(&rig, &rig.rest_pose(), &mut w, &mut f);
        let mut s = SceneView::from_rig(&rig, &w, &f, &Highlights::default(), &[]);
        let (tris, lines, picks) = (s.tris.len(), s.lines.len(), s.pickables.len());

        // an ellipsoid: every surface vertex on it, and three outlines
        let c = Vec3::new(0.1, 0.9, -0.2);
        let axes = [
            Vec3::new(0.3, 0.0, 0.0),
            Vec3::new(0.0, 0.2, 0.0),
            Vec3::new(0.0, 0.0, 0.05),
        ];
        s.push_ellipsoid(c, axes, [1, 2, 3, 40], [4, 5, 6, 200]);
        assert_eq!(s.tris.len() - tris, 3 * SceneView::ELLIPSOID_TRIANGLES);
        assert_eq!(s.lines.len() - lines, SceneView::ELLIPSOID_LINES);
        for v in &s.tris[tris..] {
            let d = Vec3::from(v.position) - c;
            let q: f32 = axes
                .iter()
                .map(|a| (d.dot(*a) / a.length_squared()).powi(2))
                .sum();
            assert!((q - 1.0).abs() < 1e-4, "{q}");
        }
        s.push_ellipsoid(c, [Vec3::NAN, Vec3::X, Vec3::Y], [0; 4], [0; 4]);
        assert_eq!(s.tris.len() - tris, 3 * SceneView::ELLIPSOID_TRIANGLES);

        // arrows: a cone whose apex is the arrow's tip; nothing for a zero vector
        let cones = s.meshes[MeshKind::Cone.index()].len();
        let from = Vec3::new(0.0, 1.0, 0.0);
        assert!(s.push_arrow(from, Vec3::new(0.0, 0.0, 0.5), [9; 4], 2.0, 0.05));
        assert!(s.push_arrow(from, Vec3::new(0.01, 0.0, 0.0), [9; 4], 2.0, 0.05));
        assert!(!s.push_arrow(from, Vec3::ZERO, [9; 4], 2.0, 0.05));
        let heads = &s.meshes[MeshKind::Cone.index()][cones..];
        assert_eq!(heads.len(), 2);
        let apex = |m: &MeshInstance| m.world_from_mesh().transform_point3(Vec3::Y);
        assert!(apex(&heads[0]).distance(Vec3::new(0.0, 1.0, 0.5)) < 1e-6);
        assert!(apex(&heads[1]).distance(Vec3::new(0.01, 1.0, 0.0)) < 1e-6);
        assert!(heads
            .iter()
            .all(|m| m.world_from_mesh().matrix3.determinant() > 0.0));

        // a ghost: eight translucent triangles per bone, a dot per joint, nothing pickable
        let (tris, lines) = (s.tris.len(), s.lines.len());
        let ghost = [0x10, 0x20, 0x30, 0x50];
        s.push_ghost_rig(&rig, &w, ghost);
        let bones = rig.len() - 1;
        assert_eq!(s.tris.len() - tris, 3 * 8 * bones);
        assert!(s.tris[tris..].iter().all(|v| v.colour == ghost));
        assert_eq!(s.lines.len() - lines, rig.len() + bones);

        // points: a zero-length line each, non-finite ones skipped
        let lines = s.lines.len();
        s.push_points(&[Vec3::ONE, Vec3::NAN, Vec3::ZERO], [1; 4], 3.0);
        assert_eq!(s.lines.len() - lines, 2);
        assert!(s.lines[lines..]
            .iter()
            .all(|l| l.a == l.b && l.width == 3.0));
        assert_eq!(s.pickables.len(), picks, "overlays are not pickable");
    }

    #[test]
    fn nice_steps() {
        assert_eq!(nice_floor(0.47), 0.2);
        assert_eq!(nice_floor(7.0), 5.0);
        assert_eq!(nice_floor(1.0), 1.0);
        assert_eq!(nice_floor(0.0), 1.0);
    }
}
