//! The CPU-side scene: what to draw (instanced solids, thick lines, translucent triangles) and
//! what can be picked, built from a rig's world transforms. Plain data, refilled every frame
//! into the same `Vec`s.

use bytemuck::{Pod, Zeroable};
use glam::{Affine3A, DAffine3, DMat3, DVec3, Mat3, Vec3};

use super::camera::Up;
use super::mesh::{bone_corners, MeshKind, BONE_FACES};
use crate::kinematics::{JointKind, Rig};

/// An sRGB colour with straight (not premultiplied) alpha, one byte per channel.
pub type Srgba = [u8; 4];

/// The viewer's colours (sRGB). Joint kinds: pin amber, ball cyan, prism violet, fixed grey,
/// free green; goal axes follow the usual x red, y green, z blue.
pub mod palette {
    use super::Srgba;
    use crate::kinematics::JointKind;

    /// Bones.
    pub const BONE: Srgba = [0xc9, 0xc3, 0xb5, 0xff];
    /// Bones leaving the selected joint.
    pub const BONE_SELECTED: Srgba = [0xe4, 0xe2, 0xdb, 0xff];
    /// The ring of a pose goal's handle that faces the viewer.
    pub const VIEW_RING: Srgba = [0xe8, 0xe8, 0xe8, 0xff];
    /// Bones of the chain a dragged goal moves.
    pub const BONE_CHAIN: Srgba = [0xff, 0xc8, 0x6e, 0xff];
    /// Revolute (pin) joints and their limit arcs.
    pub const PIN: Srgba = [0xff, 0xa0, 0x28, 0xff];
    /// Ball joints and their swing cones.
    pub const BALL: Srgba = [0x30, 0xc4, 0xe8, 0xff];
    /// Prismatic (prism) joints and their ranges.
    pub const PRISM: Srgba = [0xb4, 0x6a, 0xff, 0xff];
    /// Fixed joints.
    pub const FIXED: Srgba = [0x8e, 0x95, 0xa0, 0xff];
    /// Free (6-DOF) joints.
    pub const FREE: Srgba = [0x58, 0xd0, 0x64, 0xff];
    /// The selected joint's marker.
    pub const SELECTED: Srgba = [0xff, 0xff, 0xff, 0xff];
    /// A reachable goal handle and its link to the effector.
    pub const GOAL: Srgba = [0xff, 0xd6, 0x3a, 0xff];
    /// An unreachable goal.
    pub const GOAL_UNREACHABLE: Srgba = [0xff, 0x3c, 0x3c, 0xff];
    /// A pole goal (elbow / knee hint) and its link to its joint.
    pub const POLE: Srgba = [0xe0, 0x6c, 0xf0, 0xff];
    /// A pinned goal.
    pub const PINNED: Srgba = [0xd8, 0xdc, 0xe4, 0xff];
    /// World x axis (goal arrows, axis triads).
    pub const AXIS_X: Srgba = [0xf0, 0x4c, 0x4c, 0xff];
    /// World y axis.
    pub const AXIS_Y: Srgba = [0x7c, 0xd0, 0x3c, 0xff];
    /// World z axis.
    pub const AXIS_Z: Srgba = [0x44, 0x8c, 0xff, 0xff];
    /// A goal arrow under the pointer or being dragged.
    pub const AXIS_ACTIVE: Srgba = [0xff, 0xf2, 0x96, 0xff];
    /// Minor grid lines.
    pub const GRID_MINOR: Srgba = [0x7a, 0x80, 0x8a, 0x40];
    /// Major grid lines.
    pub const GRID_MAJOR: Srgba = [0x8c, 0x92, 0x9c, 0x80];
    /// Top of the background gradient.
    pub const BACKGROUND_TOP: Srgba = [0x3a, 0x3e, 0x46, 0xff];
    /// Bottom of the background gradient.
    pub const BACKGROUND_BOTTOM: Srgba = [0x1c, 0x1e, 0x22, 0xff];

    /// The marker colour of a joint kind.
    #[must_use]
    pub fn joint(kind: &JointKind) -> Srgba {
        match kind {
            JointKind::Fixed => FIXED,
            JointKind::Revolute { .. } => PIN,
            JointKind::Prismatic { .. } => PRISM,
            JointKind::Ball { .. } => BALL,
            JointKind::Free => FREE,
        }
    }

    /// `c` moved towards white by `t` (0..1), alpha kept.
    #[must_use]
    pub fn lighten(c: Srgba, t: f32) -> Srgba {
        let t = t.clamp(0.0, 1.0);
        let m = |v: u8| (f32::from(v) + (255.0 - f32::from(v)) * t).round() as u8;
        [m(c[0]), m(c[1]), m(c[2]), c[3]]
    }

    /// `c` with alpha `a`.
    #[must_use]
    pub fn with_alpha(c: Srgba, a: u8) -> Srgba {
        [c[0], c[1], c[2], a]
    }
}

/// Instance flag: draw in the overlay layer, in front of all scene geometry (goal handles).
pub const FLAG_OVERLAY: u32 = 1;
/// Line flag: fade out with distance from the grid centre ([`SceneView::grid_centre`]).
pub const FLAG_GRID_FADE: u32 = 2;
/// Solid flag: flat colour, no lighting.
pub const FLAG_UNLIT: u32 = 4;

/// One instanced solid: a [`MeshKind`] placed by an affine map. GPU layout (64 bytes), matches
/// `MeshIn` locations 2–6 in `shaders/mesh.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct MeshInstance {
    /// Rows of the 3×4 matrix `world_from_mesh` (linear part and translation).
    pub rows: [[f32; 4]; 3],
    /// sRGB colour (alpha ignored: solids are opaque).
    pub colour: Srgba,
    /// `FLAG_*` bits.
    pub flags: u32,
    _pad: [u32; 2],
}

impl MeshInstance {
    /// An instance at `world_from_mesh` (keep its determinant positive: back faces are culled).
    #[must_use]
    pub fn new(world_from_mesh: Affine3A, colour: Srgba, flags: u32) -> Self {
        let m = world_from_mesh.matrix3;
        let t = world_from_mesh.translation;
        Self {
            rows: [
                [m.x_axis.x, m.y_axis.x, m.z_axis.x, t.x],
                [m.x_axis.y, m.y_axis.y, m.z_axis.y, t.y],
                [m.x_axis.z, m.y_axis.z, m.z_axis.z, t.z],
            ],
            colour,
            flags,
            _pad: [0; 2],
        }
    }

    /// The affine map back.
    #[must_use]
    pub fn world_from_mesh(&self) -> Affine3A {
        let r = &self.rows;
        Affine3A::from_mat3_translation(
            Mat3::from_cols(
                Vec3::new(r[0][0], r[1][0], r[2][0]),
                Vec3::new(r[0][1], r[1][1], r[2][1]),
                Vec3::new(r[0][2], r[1][2], r[2][2]),
            ),
            Vec3::new(r[0][3], r[1][3], r[2][3]),
        )
    }
}

/// One thick line segment, expanded to a screen-space quad by `shaders/line.wgsl` (40 bytes,
/// locations 0–5 there).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct LineInstance {
    /// Start (world).
    pub a: [f32; 3],
    /// Width in pixels.
    pub width: f32,
    /// End (world).
    pub b: [f32; 3],
    /// `FLAG_*` bits.
    pub flags: u32,
    /// sRGB colour with alpha.
    pub colour: Srgba,
    /// Dash period in world units (half on, half off); 0 for a solid line.
    pub dash: f32,
}

/// A vertex of the translucent triangle list (limit fans and cones), 16 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct TriVertex {
    /// Position (world).
    pub position: [f32; 3],
    /// sRGB colour with alpha.
    pub colour: Srgba,
}

/// A world axis, for the goal handle's arrows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    /// World x.
    X,
    /// World y.
    Y,
    /// World z.
    Z,
}

impl Axis {
    /// All three, in order.
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

    /// The unit vector.
    #[must_use]
    pub fn unit(self) -> Vec3 {
        match self {
            Axis::X => Vec3::X,
            Axis::Y => Vec3::Y,
            Axis::Z => Vec3::Z,
        }
    }

    /// Its name: `x`, `y` or `z`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }

    /// The axis colour ([`palette::AXIS_X`] …).
    #[must_use]
    pub fn colour(self) -> Srgba {
        match self {
            Axis::X => palette::AXIS_X,
            Axis::Y => palette::AXIS_Y,
            Axis::Z => palette::AXIS_Z,
        }
    }
}

/// Something the pointer can pick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PickTarget {
    /// The sphere of goal `i` (index into the goals given to the scene): free dragging.
    Goal(usize),
    /// One arrow of a goal handle: dragging constrained to that world axis.
    GoalAxis {
        /// Goal index.
        goal: usize,
        /// The arrow's axis.
        axis: Axis,
    },
    /// A rotation ring of a pose goal's handle: dragging turns the goal about the ring's axis
    /// (`axis` one of the goal's own frame axes, `None` the ring facing the viewer).
    GoalRing {
        /// Goal index.
        goal: usize,
        axis: Option<Axis>,
    },
    /// A joint marker.
    Joint(usize),
    /// The bone from joint `parent` to its child joint `child`.
    Bone {
        /// Joint at the bone's head.
        parent: usize,
        /// Joint at the bone's tail.
        child: usize,
    },
}

impl PickTarget {
    /// Whether this is part of a goal handle (those win over rig parts when both are hit).
    #[must_use]
    pub fn is_goal(&self) -> bool {
        matches!(
            self,
            PickTarget::Goal(_) | PickTarget::GoalAxis { .. } | PickTarget::GoalRing { .. }
        )
    }
}

/// The shape a [`Pickable`] is hit-tested against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PickShape {
    /// A sphere.
    Sphere {
        /// Centre (world).
        centre: Vec3,
        /// Radius.
        radius: f32,
    },
    /// A capsule (segment `a`–`b` swept by a sphere).
    Capsule {
        /// One end (world).
        a: Vec3,
        /// The other end (world).
        b: Vec3,
        /// Radius.
        radius: f32,
    },
    /// A ring (circle) of `radius` about `centre` in the plane facing `normal`, picked within
    /// `width` of its line.
    Ring {
        centre: Vec3,
        normal: Vec3,
        radius: f32,
        width: f32,
    },
    /// The bone octahedron ([`MeshKind::Bone`]) mapped by `world_from_bone`.
    Bone {
        /// The instance transform.
        world_from_bone: Affine3A,
        /// Its inverse, precomputed.
        bone_from_world: Affine3A,
    },
}

/// A pick target with its shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pickable {
    /// What a hit selects.
    pub target: PickTarget,
    /// What the ray is tested against.
    pub shape: PickShape,
    /// Of the rig's parts hit by one ray, the lowest rank wins (then the nearest): the moving
    /// joints and their bones before fixed helper nodes (a root, an armature node).
    pub rank: u8,
}

/// [`Pickable::rank`] of a rig part that moves, and of one that does not.
pub const RANK_MOVING: u8 = 1;
pub const RANK_HELPER: u8 = 2;

/// What is selected, hovered or dragged; the scene highlights these.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Selection {
    /// The selected joint: highlighted, with its axis and limits drawn.
    pub joint: Option<usize>,
    /// Under the pointer.
    pub hovered: Option<PickTarget>,
    /// Being dragged.
    pub active: Option<PickTarget>,
    /// A chain to highlight, `(root, effector)`: the bones from the root down to the effector
    /// (the joints a dragged goal moves).
    pub chain: Option<(usize, usize)>,
}

impl Selection {
    fn highlights(&self, t: PickTarget) -> bool {
        self.hovered == Some(t) || self.active == Some(t)
    }
}

/// A goal handle to draw: where the effector should go, and whether the solver could get it
/// there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalMarker {
    /// Joint index of the effector.
    pub effector: usize,
    /// The effector's grabbed point in its joint's frame (zero: the joint's origin).
    pub point: DVec3,
    /// Target position (world).
    pub position: DVec3,
    /// Drawn red when set.
    pub unreachable: bool,
    /// A pole goal (elbow / knee hint): drawn in its own colour, never red.
    pub pole: bool,
    /// A pinned goal (holds still): drawn in its own colour.
    pub pinned: bool,
    /// For a pose goal that can be turned: its target orientation, drawn as rotation rings.
    pub rings: Option<glam::DQuat>,
}

impl GoalMarker {
    /// A reachable-looking goal.
    #[must_use]
    pub fn new(effector: usize, position: DVec3) -> Self {
        Self {
            effector,
            point: DVec3::ZERO,
            position,
            unreachable: false,
            pole: false,
            pinned: false,
            rings: None,
        }
    }
}

impl From<&crate::ik::Goal> for GoalMarker {
    fn from(g: &crate::ik::Goal) -> Self {
        Self {
            point: g.point,
            ..Self::new(g.effector, g.position)
        }
    }
}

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
    /// The direction towards the viewer (the view ring of a pose goal's handle faces it);
    /// `None`: no view ring.
    pub towards_viewer: Option<Vec3>,
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self {
            up: Up::Y,
            show_grid: true,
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

/// Guesses the up axis of a rig at the pose given by `world` and `frames`: z-up when its base
/// joint (the first pin or prism with only fixed joints above it) turns or slides about ±z,
/// as robot arms converted from URDF do; y-up (glTF's convention) otherwise.
#[must_use]
pub fn guess_up(rig: &Rig, world: &[DAffine3], frames: &[DMat3]) -> Up {
    for (i, (j, w)) in rig.joints().iter().zip(world).enumerate() {
        let Some(axis) = j.kind.axis() else {
            continue;
        };
        let base = rig
            .path_to_root(i)
            .iter()
            .skip(1)
            .all(|&a| matches!(rig.joint(a).kind, JointKind::Fixed));
        if !base {
            continue;
        }
        let m = frames.get(i).copied().unwrap_or(w.matrix3);
        let a = (m * axis).normalize_or_zero();
        return if a.z.abs() > 0.99 { Up::Z } else { Up::Y };
    }
    Up::Y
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
        selection: &Selection,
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

    /// Rebuilds the scene for `rig` at the pose given by `world` (`world_from_joint` per joint)
    /// and `frames` (each joint's frame `world(parent) · T · R`, in which its axis is
    /// expressed; may be empty, then `world` stands in). `goals` index [`PickTarget::Goal`].
    pub fn fill_from_rig(
        &mut self,
        rig: &Rig,
        world: &[DAffine3],
        frames: &[DMat3],
        selection: &Selection,
        goals: &[GoalMarker],
    ) {
        self.clear();
        let n = rig.len().min(world.len());
        self.positions.clear();
        self.positions
            .extend(world[..n].iter().map(|w| v3(w.translation)));
        let frame_of = |i: usize| frames.get(i).copied().unwrap_or(world[i].matrix3).as_mat3();

        // Size of things, from the rig's extent and its typical bone.
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in &self.positions {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        if n > 0 && lo.is_finite() && hi.is_finite() {
            self.rig_bounds = Some((lo, hi));
        } else {
            lo = Vec3::ZERO;
            hi = Vec3::ZERO;
        }
        let (mut bone_sum, mut bone_count) = (0.0f32, 0usize);
        for i in 0..n {
            if let Some(p) = rig.joint(i).parent.filter(|&p| p < n) {
                let l = self.positions[i].distance(self.positions[p]);
                if l > 1e-9 && l.is_finite() {
                    bone_sum += l;
                    bone_count += 1;
                }
            }
        }
        let extent = (hi - lo).length().max(1e-3);
        let mean_bone = if bone_count > 0 {
            bone_sum / bone_count as f32
        } else {
            0.1 * extent
        };
        let r = (0.11 * mean_bone).min(0.011 * extent).max(0.002 * extent)
            * self.options.marker_scale.max(1e-3);
        self.marker_radius = r;

        // Bones: an octahedron from each joint to each child, as wide as its length allows.
        let skeleton = self.options.view.shows_skeleton();
        let skeleton_flags = if self.options.view == ViewMode::XRay {
            FLAG_OVERLAY
        } else {
            0
        };
        for c in (0..n).filter(|_| skeleton) {
            let Some(p) = rig.joint(c).parent.filter(|&p| p < n) else {
                continue;
            };
            let (a, b) = (self.positions[p], self.positions[c]);
            let d = b - a;
            let len = d.length();
            if !(len > 1e-6 * extent && len.is_finite()) {
                continue;
            }
            let dir = d / len;
            let half_width = (0.1 * len).min(2.0 * r);
            let rot = basis_y(dir, frame_of(p).x_axis);
            let m = Affine3A::from_mat3_translation(
                rot * Mat3::from_diagonal(Vec3::new(half_width, len, half_width)),
                a,
            );
            let target = PickTarget::Bone {
                parent: p,
                child: c,
            };
            let on_chain = selection.chain.is_some_and(|(root, e)| {
                c <= e && rig.is_ancestor_or_self(root, p) && rig.is_ancestor_or_self(c, e)
            });
            let mut colour = if on_chain {
                palette::BONE_CHAIN
            } else if selection.joint == Some(p) {
                palette::BONE_SELECTED
            } else {
                palette::BONE
            };
            if selection.highlights(target) {
                colour = palette::lighten(colour, 0.45);
            }
            self.push_mesh(MeshKind::Bone, m, colour, skeleton_flags);
            self.pickables.push(Pickable {
                target,
                shape: PickShape::Bone {
                    world_from_bone: m,
                    bone_from_world: m.inverse(),
                },
                rank: if rig.dof_range(p).is_empty() && rig.dof_range(c).is_empty() {
                    RANK_HELPER
                } else {
                    RANK_MOVING
                },
            });
        }

        // Joint markers, shaped and coloured by kind.
        for i in (0..n).filter(|_| skeleton) {
            let joint = rig.joint(i);
            let p = self.positions[i];
            let target = PickTarget::Joint(i);
            let selected = selection.joint == Some(i);
            let mut colour = palette::joint(&joint.kind);
            if selected {
                colour = palette::lighten(colour, 0.4);
            } else if selection.highlights(target) {
                colour = palette::lighten(colour, 0.35);
            }
            let s = if selected { 1.3 * r } else { r };
            let axis_dir = |axis: DVec3| (frame_of(i) * axis.as_vec3()).normalize_or(Vec3::Y);
            let hint = frame_of(i).x_axis;
            let (kind, m) = match &joint.kind {
                JointKind::Revolute { axis, .. } => {
                    let rot = basis_y(axis_dir(*axis), hint);
                    let len = 2.6 * s;
                    (
                        MeshKind::Cylinder,
                        Affine3A::from_mat3_translation(
                            rot * Mat3::from_diagonal(Vec3::new(0.8 * s, len, 0.8 * s)),
                            p - rot.y_axis * (0.5 * len),
                        ),
                    )
                }
                JointKind::Prismatic { axis, .. } => {
                    let rot = basis_y(axis_dir(*axis), hint);
                    (
                        MeshKind::Cube,
                        Affine3A::from_mat3_translation(
                            rot * Mat3::from_diagonal(Vec3::new(0.7 * s, 1.5 * s, 0.7 * s)),
                            p,
                        ),
                    )
                }
                JointKind::Ball { .. } => (
                    MeshKind::Sphere,
                    Affine3A::from_scale_rotation_translation(
                        Vec3::splat(s),
                        glam::Quat::IDENTITY,
                        p,
                    ),
                ),
                JointKind::Fixed => (
                    MeshKind::Sphere,
                    Affine3A::from_scale_rotation_translation(
                        Vec3::splat(0.7 * s),
                        glam::Quat::IDENTITY,
                        p,
                    ),
                ),
                JointKind::Free => (
                    MeshKind::Sphere,
                    Affine3A::from_scale_rotation_translation(
                        Vec3::splat(1.25 * s),
                        glam::Quat::IDENTITY,
                        p,
                    ),
                ),
            };
            self.push_mesh(kind, m, colour, skeleton_flags);
            if selected {
                // A white ring across the joint's axis (pin, prism) or its bone.
                let normal = match &joint.kind {
                    JointKind::Revolute { axis, .. } | JointKind::Prismatic { axis, .. } => {
                        axis_dir(*axis)
                    }
                    _ => rig
                        .children(i)
                        .first()
                        .filter(|&&c| c < n)
                        .map_or(Vec3::Y, |&c| (self.positions[c] - p).normalize_or(Vec3::Y)),
                };
                self.push_circle(
                    p,
                    normal,
                    2.4 * s,
                    palette::SELECTED,
                    2.0,
                    skeleton_flags,
                    40,
                );
            }
            self.pickables.push(Pickable {
                target,
                shape: PickShape::Sphere {
                    centre: p,
                    radius: 1.6 * s,
                },
                rank: if rig.dof_range(i).is_empty() {
                    RANK_HELPER
                } else {
                    RANK_MOVING
                },
            });
            self.grow_bounds(p, 1.6 * s);
        }

        // The selected joint's axis and limits.
        if self.options.show_limits {
            if let Some(i) = selection.joint.filter(|&i| i < n) {
                let first_line = self.lines.len();
                self.limit_gizmo(rig, world, i, frame_of(i), r, mean_bone);
                for k in first_line..self.lines.len() {
                    let (a, b) = (Vec3::from(self.lines[k].a), Vec3::from(self.lines[k].b));
                    self.grow_bounds(a, 0.0);
                    self.grow_bounds(b, 0.0);
                }
            }
        }

        // Goals: effector ring, dashed link, sphere and three arrows, in the overlay layer.
        let g = self.options.handle_radius.unwrap_or(1.5 * r).max(1e-6);
        for (k, goal) in goals.iter().enumerate() {
            let gp = v3(goal.position);
            if !gp.is_finite() {
                continue;
            }
            let base = if goal.pole {
                palette::POLE
            } else if goal.pinned {
                palette::PINNED
            } else if goal.unreachable {
                palette::GOAL_UNREACHABLE
            } else {
                palette::GOAL
            };
            if goal.effector < n {
                let e = v3(world[goal.effector].transform_point3(goal.point));
                for axis in Axis::ALL {
                    self.push_circle(e, axis.unit(), 2.2 * r, base, 1.5, 0, 32);
                }
                if e.distance(gp) > g {
                    let dir = (e - gp).normalize();
                    self.push_dashed_line(
                        gp + dir * g,
                        e,
                        palette::with_alpha(base, 0xe0),
                        1.6,
                        2.0 * r,
                        FLAG_OVERLAY,
                    );
                }
            }
            let target = PickTarget::Goal(k);
            let colour = if selection.highlights(target) {
                palette::lighten(base, 0.5)
            } else {
                base
            };
            self.push_mesh(
                MeshKind::Sphere,
                Affine3A::from_scale_rotation_translation(Vec3::splat(g), glam::Quat::IDENTITY, gp),
                colour,
                FLAG_OVERLAY,
            );
            self.pickables.push(Pickable {
                target,
                shape: PickShape::Sphere {
                    centre: gp,
                    radius: 1.15 * g,
                },
                rank: 0,
            });
            let (shaft_end, tip) = (3.6 * g, 5.0 * g);
            for axis in Axis::ALL {
                let target = PickTarget::GoalAxis { goal: k, axis };
                let colour = if selection.highlights(target) {
                    palette::AXIS_ACTIVE
                } else {
                    axis.colour()
                };
                let rot = basis_y(axis.unit(), axis.unit().any_orthogonal_vector());
                let start = 0.9 * g;
                self.push_mesh(
                    MeshKind::Cylinder,
                    Affine3A::from_mat3_translation(
                        rot * Mat3::from_diagonal(Vec3::new(0.16 * g, shaft_end - start, 0.16 * g)),
                        gp + axis.unit() * start,
                    ),
                    colour,
                    FLAG_OVERLAY,
                );
                self.push_mesh(
                    MeshKind::Cone,
                    Affine3A::from_mat3_translation(
                        rot * Mat3::from_diagonal(Vec3::new(0.45 * g, tip - shaft_end, 0.45 * g)),
                        gp + axis.unit() * shaft_end,
                    ),
                    colour,
                    FLAG_OVERLAY,
                );
                self.pickables.push(Pickable {
                    target,
                    shape: PickShape::Capsule {
                        a: gp + axis.unit() * g,
                        b: gp + axis.unit() * tip,
                        radius: 0.55 * g,
                    },
                    rank: 0,
                });
            }
            if let Some(o) = goal.rings {
                let o = o.as_quat();
                let rings = Axis::ALL
                    .into_iter()
                    .map(|a| (Some(a), o * a.unit(), 6.5 * g, a.colour()))
                    .chain(
                        self.options
                            .towards_viewer
                            .map(|v| (None, v, 7.6 * g, palette::VIEW_RING)),
                    );
                for (axis, normal, radius, colour) in rings {
                    let target = PickTarget::GoalRing { goal: k, axis };
                    let colour = if selection.highlights(target) {
                        palette::AXIS_ACTIVE
                    } else {
                        colour
                    };
                    self.push_circle(gp, normal, radius, colour, 2.0, FLAG_OVERLAY, 48);
                    self.pickables.push(Pickable {
                        target,
                        shape: PickShape::Ring {
                            centre: gp,
                            normal,
                            radius,
                            width: 0.5 * g,
                        },
                        rank: 0,
                    });
                }
            }
            self.grow_bounds(gp, tip);
        }

        self.ground(lo, hi, extent);
    }

    /// Axis and limits of joint `i`: arc (pin), swing cone (ball), range (prism), frame triad
    /// (fixed, free).
    fn limit_gizmo(
        &mut self,
        rig: &Rig,
        world: &[DAffine3],
        i: usize,
        frame: Mat3,
        r: f32,
        mean_bone: f32,
    ) {
        let joint = rig.joint(i);
        let p = self.positions[i];
        let first_child = rig
            .children(i)
            .iter()
            .copied()
            .find(|&c| c < self.positions.len());
        let out_len = first_child.map_or(mean_bone, |c| self.positions[c].distance(p));
        let big = (0.55 * out_len).clamp(5.0 * r, 14.0 * r);
        let rest_dir = frame * rig.bone_direction(i).as_vec3();
        let current_dir = first_child.map(|c| self.positions[c] - p);
        match &joint.kind {
            JointKind::Revolute { axis, limits } => {
                let a = (frame * axis.as_vec3()).normalize_or(Vec3::Y);
                let perp = |v: Vec3| {
                    let w = v - a * v.dot(a);
                    (w.length_squared() > 1e-10).then(|| w.normalize())
                };
                let e1 = perp(rest_dir).unwrap_or_else(|| a.any_orthogonal_vector().normalize());
                let e2 = a.cross(e1);
                self.push_line(
                    p - a * (1.1 * big),
                    p + a * (1.1 * big),
                    palette::PIN,
                    2.5,
                    0,
                );
                match limits {
                    Some(l) if (l.hi - l.lo) < std::f64::consts::TAU - 1e-9 => {
                        let (t0, t1) = (l.lo as f32, l.hi as f32);
                        let steps =
                            (((t1 - t0).abs() / 4f32.to_radians()).ceil() as usize).clamp(6, 90);
                        let fill = palette::with_alpha(palette::PIN, 0x40);
                        let at = |t: f32| p + (e1 * t.cos() + e2 * t.sin()) * big;
                        for k in 0..steps {
                            let ta = t0 + (t1 - t0) * k as f32 / steps as f32;
                            let tb = t0 + (t1 - t0) * (k + 1) as f32 / steps as f32;
                            self.push_tri([p, at(ta), at(tb)], fill);
                        }
                        self.push_arc(p, e1 * big, e2 * big, t0, t1, palette::PIN, 2.0, 0, steps);
                        self.push_line(p, at(t0), palette::PIN, 1.5, 0);
                        self.push_line(p, at(t1), palette::PIN, 1.5, 0);
                    }
                    _ => {
                        self.push_arc(
                            p,
                            e1 * big,
                            e2 * big,
                            0.0,
                            std::f32::consts::TAU,
                            palette::with_alpha(palette::PIN, 0xa0),
                            1.5,
                            0,
                            64,
                        );
                    }
                }
                if let Some(cur) = current_dir.and_then(perp) {
                    self.push_line(p, p + cur * big, palette::SELECTED, 2.0, 0);
                }
            }
            JointKind::Prismatic { axis, limits } => {
                let step = frame * axis.as_vec3();
                let a = step.normalize_or(Vec3::Y);
                let base = match joint.parent.filter(|&q| q < world.len()) {
                    Some(q) => world[q].transform_point3(joint.rest.translation),
                    None => joint.rest.translation,
                }
                .as_vec3();
                let (e1, e2) = a.any_orthonormal_pair();
                let tick = 1.8 * r;
                match limits {
                    Some(l) => {
                        let (s0, s1) = (base + step * l.lo as f32, base + step * l.hi as f32);
                        self.push_line(s0, s1, palette::PRISM, 3.0, 0);
                        for s in [s0, s1] {
                            self.push_line(s - e1 * tick, s + e1 * tick, palette::PRISM, 2.0, 0);
                            self.push_line(s - e2 * tick, s + e2 * tick, palette::PRISM, 2.0, 0);
                        }
                    }
                    None => {
                        self.push_dashed_line(
                            p - a * (1.5 * big),
                            p + a * (1.5 * big),
                            palette::PRISM,
                            2.0,
                            1.5 * r,
                            0,
                        );
                    }
                }
                self.push_line(p - e1 * tick, p + e1 * tick, palette::SELECTED, 2.0, 0);
                self.push_line(p - e2 * tick, p + e2 * tick, palette::SELECTED, 2.0, 0);
            }
            JointKind::Ball { limits } => {
                let a = (frame * limits.twist_axis.as_vec3()).normalize_or(Vec3::Y);
                let (e1, e2) = a.any_orthonormal_pair();
                self.push_line(p, p + a * (1.2 * big), palette::BALL, 2.5, 0);
                if let Some(swing) = limits.swing {
                    let s = (swing as f32).clamp(0.0, std::f32::consts::PI);
                    let (rim_c, rim_r) = (p + a * (big * s.cos()), big * s.sin());
                    let fill = palette::with_alpha(palette::BALL, 0x38);
                    const SEG: usize = 40;
                    let rim = |k: usize| {
                        let t = std::f32::consts::TAU * k as f32 / SEG as f32;
                        rim_c + (e1 * t.cos() + e2 * t.sin()) * rim_r
                    };
                    for k in 0..SEG {
                        self.push_tri([p, rim(k), rim(k + 1)], fill);
                    }
                    self.push_arc(
                        rim_c,
                        e1 * rim_r,
                        e2 * rim_r,
                        0.0,
                        std::f32::consts::TAU,
                        palette::BALL,
                        2.0,
                        0,
                        SEG,
                    );
                    for k in (0..SEG).step_by(SEG / 8) {
                        self.push_line(p, rim(k), palette::with_alpha(palette::BALL, 0x90), 1.0, 0);
                    }
                } else {
                    let faint = palette::with_alpha(palette::BALL, 0x70);
                    self.push_circle(p, a, big, faint, 1.2, 0, 48);
                    self.push_circle(p, e1, big, faint, 1.2, 0, 48);
                    self.push_circle(p, e2, big, faint, 1.2, 0, 48);
                }
                if let Some(tw) = limits.twist {
                    let c = p + a * (0.6 * big);
                    let rr = 0.35 * big;
                    let (t0, t1) = (tw.lo as f32, tw.hi as f32);
                    self.push_arc(
                        c,
                        e1 * rr,
                        e2 * rr,
                        t0,
                        t1,
                        palette::lighten(palette::BALL, 0.4),
                        2.0,
                        0,
                        24,
                    );
                }
                if let Some(cur) = current_dir.and_then(|d| d.try_normalize()) {
                    self.push_line(p, p + cur * big, palette::SELECTED, 2.0, 0);
                }
            }
            JointKind::Fixed | JointKind::Free => {
                let m = world[i].matrix3.as_mat3();
                for (col, axis) in [m.x_axis, m.y_axis, m.z_axis].into_iter().zip(Axis::ALL) {
                    let d = col.normalize_or(axis.unit());
                    self.push_line(p, p + d * (0.8 * big), axis.colour(), 2.0, 0);
                }
            }
        }
    }

    /// Ground grid (across the up axis) and the world axis triad.
    fn ground(&mut self, lo: Vec3, hi: Vec3, extent: f32) {
        let up = self.options.up.vector();
        let (u, v) = self.options.up.ground_axes();
        let ground_h = lo.dot(up).min(0.0);
        let mut step = nice_floor(extent / 4.0);
        let major = 5.0;
        let mut half = ((extent * 1.6).max(major * step) / (major * step)).ceil() * major * step;
        while half / step > 100.0 {
            step *= 2.0;
            half = (half / (major * step)).ceil() * major * step;
        }
        let centre3 = 0.5 * (lo + hi);
        let snap = |x: f32| (x / (major * step)).round() * (major * step);
        let (cu, cv) = (snap(centre3.dot(u)), snap(centre3.dot(v)));
        let centre = u * cu + v * cv + up * ground_h;
        self.grid_centre = centre;
        self.grid_radius = half;
        if self.options.show_grid {
            let count = (half / step).round() as i32;
            for (dir, across, c_across) in [(u, v, cv), (v, u, cu)] {
                for k in -count..=count {
                    let off = k as f32 * step;
                    let world_coord = c_across + off;
                    let on_axis = world_coord.abs() < 0.25 * step;
                    // The centre is snapped to a major line, so every fifth line is major.
                    let is_major = k.rem_euclid(major as i32) == 0;
                    let base = centre + across * off;
                    let (a, b) = (base - dir * half, base + dir * half);
                    let (colour, width) = if on_axis {
                        // The line along `dir` through the world origin is that axis.
                        let axis_colour = if dir == Vec3::X {
                            palette::AXIS_X
                        } else if dir == Vec3::Y {
                            palette::AXIS_Y
                        } else {
                            palette::AXIS_Z
                        };
                        (palette::with_alpha(axis_colour, 0x90), 1.5)
                    } else if is_major {
                        (palette::GRID_MAJOR, 1.2)
                    } else {
                        (palette::GRID_MINOR, 1.0)
                    };
                    self.push_line(a, b, colour, width, FLAG_GRID_FADE);
                }
            }
        }
        if self.options.show_world_axes {
            let len = step;
            let o = up * ground_h;
            for axis in Axis::ALL {
                self.push_line(o, o + axis.unit() * len, axis.colour(), 2.5, 0);
            }
        }
    }
}

/// Latitude rings (pole to pole, poles included) of [`SceneView::push_ellipsoid`]'s surface.
const ELLIPSOID_RINGS: usize = 10;
/// Longitude segments of [`SceneView::push_ellipsoid`]'s surface.
const ELLIPSOID_SEGMENTS: usize = 24;
/// Line segments of each principal outline of [`SceneView::push_ellipsoid`].
const ELLIPSE_SEGMENTS: usize = 48;

/// Solver-lab overlays: ellipsoids, arrows, ghost skeletons and point clouds. Call these after
/// [`SceneView::fill_from_rig`] (which clears the scene and sets [`SceneView::marker_radius`]);
/// none of them adds pick targets.
impl SceneView {
    /// Translucent triangles one [`SceneView::push_ellipsoid`] adds (to [`SceneView::tris`],
    /// three vertices each).
    pub const ELLIPSOID_TRIANGLES: usize = 2 * ELLIPSOID_SEGMENTS * (ELLIPSOID_RINGS - 1);
    /// Lines one [`SceneView::push_ellipsoid`] adds: three principal ellipses.
    pub const ELLIPSOID_LINES: usize = 3 * ELLIPSE_SEGMENTS;

    /// Adds the ellipsoid `{centre + Σ sᵢ axesᵢ : |s| ≤ 1}` — semi-axes `axes` (need not be
    /// orthogonal; a zero axis gives a flat ellipsoid) — as a translucent `fill` surface
    /// ([`Self::ELLIPSOID_TRIANGLES`] triangles) and its three principal ellipses as `outline`
    /// lines ([`Self::ELLIPSOID_LINES`]). Non-finite input adds nothing.
    pub fn push_ellipsoid(&mut self, centre: Vec3, axes: [Vec3; 3], fill: Srgba, outline: Srgba) {
        if !(centre.is_finite() && axes.iter().all(|a| a.is_finite())) {
            return;
        }
        let [a, b, c] = axes;
        let at = |ring: usize, seg: usize| {
            let theta = std::f32::consts::PI * ring as f32 / (ELLIPSOID_RINGS - 1) as f32;
            let phi = std::f32::consts::TAU * seg as f32 / ELLIPSOID_SEGMENTS as f32;
            centre + (a * phi.cos() + b * phi.sin()) * theta.sin() + c * theta.cos()
        };
        for ring in 0..ELLIPSOID_RINGS - 1 {
            for seg in 0..ELLIPSOID_SEGMENTS {
                let (p00, p01) = (at(ring, seg), at(ring, seg + 1));
                let (p10, p11) = (at(ring + 1, seg), at(ring + 1, seg + 1));
                self.push_tri([p00, p10, p11], fill);
                self.push_tri([p00, p11, p01], fill);
            }
        }
        for (u, v) in [(a, b), (b, c), (c, a)] {
            self.push_arc(
                centre,
                u,
                v,
                0.0,
                std::f32::consts::TAU,
                outline,
                1.5,
                0,
                ELLIPSE_SEGMENTS,
            );
        }
    }

    /// Adds an arrow from `from` along `vector`: a `width`-pixel shaft line and a lit cone head
    /// ([`MeshKind::Cone`]) `head` long (shorter arrows are all head, scaled down). Returns
    /// whether anything was added (nothing for a zero or non-finite vector).
    pub fn push_arrow(
        &mut self,
        from: Vec3,
        vector: Vec3,
        colour: Srgba,
        width: f32,
        head: f32,
    ) -> bool {
        let len = vector.length();
        if !(len > 1e-9 && len.is_finite() && from.is_finite() && head > 0.0) {
            return false;
        }
        let dir = vector / len;
        let h = head.min(len);
        let tip = from + vector;
        if len > h {
            self.push_line(from, tip - dir * h, colour, width, 0);
        }
        let rot = basis_y(dir, dir.any_orthogonal_vector());
        self.push_mesh(
            MeshKind::Cone,
            Affine3A::from_mat3_translation(
                rot * Mat3::from_diagonal(Vec3::new(0.38 * h, h, 0.38 * h)),
                tip - dir * h,
            ),
            colour,
            0,
        );
        true
    }

    /// Adds a "ghost" of `rig` at another pose (`world`, from forward kinematics): every bone a
    /// translucent octahedron in `colour` (its alpha sets the translucency) with a thin centre
    /// line, every joint a small dot. Nothing is pickable; sizes follow
    /// [`SceneView::marker_radius`] as set by the last [`SceneView::fill_from_rig`], and
    /// [`SceneView::bounds`] grows to include the ghost (framing shows it).
    pub fn push_ghost_rig(&mut self, rig: &Rig, world: &[DAffine3], colour: Srgba) {
        let n = rig.len().min(world.len());
        let r = self.marker_radius.max(1e-6);
        let line = palette::with_alpha(colour, colour[3].saturating_add(0x40));
        let corners = bone_corners();
        for c in 0..n {
            let pc = v3(world[c].translation);
            if !pc.is_finite() {
                continue;
            }
            self.push_line(pc, pc, line, 6.0, 0);
            self.grow_bounds(pc, r);
            let Some(p) = rig.joint(c).parent.filter(|&p| p < n) else {
                continue;
            };
            let pp = v3(world[p].translation);
            let d = pc - pp;
            let len = d.length();
            if !(len > 1e-6 && len.is_finite()) {
                continue;
            }
            let dir = d / len;
            let half_width = (0.1 * len).min(2.0 * r);
            let rot = basis_y(dir, world[p].matrix3.x_axis.as_vec3());
            let m = Affine3A::from_mat3_translation(
                rot * Mat3::from_diagonal(Vec3::new(half_width, len, half_width)),
                pp,
            );
            let k = corners.map(|v| m.transform_point3(v));
            for f in BONE_FACES {
                self.push_tri([k[f[0]], k[f[1]], k[f[2]]], colour);
            }
            self.push_line(pp, pc, line, 1.5, 0);
        }
    }

    /// Adds each point as a square dot `size` pixels across (a zero-length line). Non-finite
    /// points are skipped.
    pub fn push_points(&mut self, points: &[Vec3], colour: Srgba, size: f32) {
        self.lines.reserve(points.len());
        for p in points.iter().filter(|p| p.is_finite()) {
            self.push_line(*p, *p, colour, size, 0);
        }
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
    use crate::kinematics::{forward_kinematics_frames, Joint, Trs};

    fn scene_of(rig: &Rig, selection: Selection, goals: &[GoalMarker]) -> SceneView {
        let (mut w, mut f) = (Vec::new(), Vec::new());
        forward_kinematics_frames(rig, &rig.rest_pose(), &mut w, &mut f);
        SceneView::from_rig(rig, &w, &f, &selection, goals)
    }

    #[test]
    fn one_bone_per_parent_child_pair_and_one_marker_per_joint() {
        let rig = arm();
        let s = scene_of(&rig, Selection::default(), &[]);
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
        let s = scene_of(&rig, Selection::default(), &[]);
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
                Selection {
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
        let s = scene_of(&rig, Selection::default(), &goals);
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
        let sel = Selection {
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
        let sel = Selection {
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
        let mut s = SceneView::from_rig(&rig, &w, &f, &Selection::default(), &[]);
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
