//! What the scene is told to highlight and what it hands the picker: the selection, goal
//! markers, pick targets and their shapes.

use glam::{Affine3A, DVec3, Vec3};

#[cfg(doc)]
use super::MeshKind;
use super::{palette, Srgba};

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
pub struct Highlights {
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

impl Highlights {
    pub(super) fn highlights(&self, t: PickTarget) -> bool {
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
