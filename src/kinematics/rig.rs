//! The rig: a tree of joints stored parents-before-children, with rest transforms, joint
//! kinds, limits and the DOF layout of the pose vector.
//!
//! # DOF layout
//!
//! A pose is a flat `q: &[f64]` of [`Rig::dof_count`] entries. Joints own consecutive slices in
//! joint order ([`Rig::dof_range`]):
//!
//! | kind | entries | meaning |
//! |---|---|---|
//! | [`JointKind::Fixed`] | 0 | — |
//! | [`JointKind::Revolute`] (pin) | 1 | angle θ (rad) about `axis` |
//! | [`JointKind::Prismatic`] (prism) | 1 | displacement d (rig units) along `axis` |
//! | [`JointKind::Ball`] | 3 | rotation vector v (rad), `exp(v)` relative to rest, `|v| ≤ π` |
//! | [`JointKind::Free`] | 6 | translation t (3) then rotation vector v (3) |
//! | [`JointKind::Mimic`] (follower) | 0 | `multiplier · value(leader) + offset`, derived |
//!
//! A mimic follower (URDF's `<mimic>`) is a pin or prism joint whose value is not a pose entry
//! of its own but `multiplier · value(leader) + offset`, where the leader is another pin or
//! prism joint anywhere in the rig (before or after it, on its path or in another branch).
//! Its `limits` are metadata only (they are kept so a saved file round-trips): the leader's
//! limits govern, and nothing clamps the follower's derived value.
//!
//! Axes are expressed in the joint frame: the node frame *after* its rest rotation R and before
//! its scale S, exactly as `ik-bench/1` defines them.

use glam::{DMat3, DQuat, DVec3};
use std::collections::HashMap;
use std::ops::Range;

use super::KinematicsError;

/// An inclusive `[lo, hi]` range of joint values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub lo: f64,
    pub hi: f64,
}

impl Limits {
    /// Builds a range, checking that both ends are ordered and not NaN.
    pub fn new(lo: f64, hi: f64) -> Result<Self, KinematicsError> {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(KinematicsError::BadLimits { lo, hi });
        }
        Ok(Self { lo, hi })
    }

    /// `v` clamped into the range.
    #[must_use]
    pub fn clamp(&self, v: f64) -> f64 {
        v.clamp(self.lo, self.hi)
    }

    /// Whether `v` lies inside the range with `slack` to spare on both ends.
    #[must_use]
    pub fn contains(&self, v: f64, slack: f64) -> bool {
        v >= self.lo - slack && v <= self.hi + slack
    }
}

/// Limits of a ball joint, as a swing cone around `twist_axis` and a twist range about it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallLimits {
    /// Largest swing angle (rad) of the twist axis away from its rest direction; `None` = free.
    pub swing: Option<f64>,
    /// Twist range (rad) about the twist axis; `None` = free.
    pub twist: Option<Limits>,
    /// Unit twist axis in the joint frame; usually the bone direction (towards the first child).
    pub twist_axis: DVec3,
}

impl BallLimits {
    /// A ball joint with no limits.
    pub const FREE: BallLimits = BallLimits {
        swing: None,
        twist: None,
        twist_axis: DVec3::Y,
    };

    /// Whether the joint is limited at all.
    #[must_use]
    pub fn is_limited(&self) -> bool {
        self.swing.is_some() || self.twist.is_some()
    }
}

impl Default for BallLimits {
    fn default() -> Self {
        Self::FREE
    }
}

/// The motion of a 1-DOF joint: a pin (rotation about its axis) or a prism (translation along
/// it). A mimic follower has one of these.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Pin: rotation by θ (rad) about the axis.
    Revolute,
    /// Prism: translation by d (rig units) along the axis.
    Prismatic,
}

impl Motion {
    /// `revolute` or `prismatic`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Motion::Revolute => "revolute",
            Motion::Prismatic => "prismatic",
        }
    }
}

/// How a mimic follower derives its value from its leader:
/// `value = multiplier · value(leader) + offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mimic {
    /// Index of the leader joint: a [`JointKind::Revolute`] or [`JointKind::Prismatic`].
    pub leader: usize,
    pub multiplier: f64,
    pub offset: f64,
}

impl Mimic {
    /// The follower's value for the leader's value `leader_value`.
    #[must_use]
    pub fn apply(&self, leader_value: f64) -> f64 {
        self.multiplier * leader_value + self.offset
    }
}

/// What kind of motion a joint allows (the lecture's pin, prism and ball joints, plus fixed, a
/// free 6-DOF root, and pins/prisms that mimic another joint).
#[derive(Clone, Debug, PartialEq)]
pub enum JointKind {
    /// No motion.
    Fixed,
    /// Pin: rotation by θ about the unit `axis`.
    Revolute { axis: DVec3, limits: Option<Limits> },
    /// Prism: translation by d along the unit `axis`.
    Prismatic { axis: DVec3, limits: Option<Limits> },
    /// Ball: any rotation, as a rotation vector relative to rest.
    Ball { limits: BallLimits },
    /// Free: translation plus rotation, for a floating root.
    Free,
    /// A pin or prism follower whose value is `mimic.apply(value(leader))`; it owns no pose
    /// entry. `limits` are metadata only (the leader's limits govern).
    Mimic {
        motion: Motion,
        axis: DVec3,
        limits: Option<Limits>,
        mimic: Mimic,
    },
}

impl JointKind {
    /// Number of entries of the pose vector the joint owns.
    #[must_use]
    pub fn dof_count(&self) -> usize {
        match self {
            JointKind::Fixed | JointKind::Mimic { .. } => 0,
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => 1,
            JointKind::Ball { .. } => 3,
            JointKind::Free => 6,
        }
    }

    /// A short lowercase name: `fixed`, `revolute`, `prismatic`, `ball`, `free`. A mimic
    /// follower is named by its motion (`revolute`/`prismatic`); [`JointKind::mimic`] tells it
    /// apart.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Revolute { .. } => "revolute",
            JointKind::Prismatic { .. } => "prismatic",
            JointKind::Ball { .. } => "ball",
            JointKind::Free => "free",
            JointKind::Mimic { motion, .. } => motion.name(),
        }
    }

    /// The motion of a pin, a prism or a mimic follower (which moves like the pin or prism it
    /// is); `None` for fixed, ball and free joints.
    #[must_use]
    pub fn motion(&self) -> Option<Motion> {
        match self {
            JointKind::Revolute { .. } => Some(Motion::Revolute),
            JointKind::Prismatic { .. } => Some(Motion::Prismatic),
            JointKind::Mimic { motion, .. } => Some(*motion),
            JointKind::Fixed | JointKind::Ball { .. } | JointKind::Free => None,
        }
    }

    /// The kind a joint moves like: a mimic follower's pin or prism (with its own axis and
    /// limits), every other kind itself — what drawing and editing a follower's axis need.
    #[must_use]
    pub fn moves_like(&self) -> JointKind {
        match self {
            JointKind::Mimic {
                motion: Motion::Revolute,
                axis,
                limits,
                ..
            } => JointKind::Revolute {
                axis: *axis,
                limits: *limits,
            },
            JointKind::Mimic {
                motion: Motion::Prismatic,
                axis,
                limits,
                ..
            } => JointKind::Prismatic {
                axis: *axis,
                limits: *limits,
            },
            other => other.clone(),
        }
    }

    /// How a mimic follower derives its value; `None` for every other kind.
    #[must_use]
    pub fn mimic(&self) -> Option<Mimic> {
        match self {
            JointKind::Mimic { mimic, .. } => Some(*mimic),
            _ => None,
        }
    }

    /// The axis of a pin or prism joint, or of a mimic follower.
    #[must_use]
    pub fn axis(&self) -> Option<DVec3> {
        match self {
            JointKind::Revolute { axis, .. }
            | JointKind::Prismatic { axis, .. }
            | JointKind::Mimic { axis, .. } => Some(*axis),
            JointKind::Fixed | JointKind::Ball { .. } | JointKind::Free => None,
        }
    }

    /// The `[lo, hi]` range of a pin or prism joint, or a mimic follower's own (metadata only:
    /// the leader's limits govern a follower, see [`JointKind::dof_limits`]).
    #[must_use]
    pub fn limits(&self) -> Option<Limits> {
        match self {
            JointKind::Revolute { limits, .. }
            | JointKind::Prismatic { limits, .. }
            | JointKind::Mimic { limits, .. } => *limits,
            JointKind::Fixed | JointKind::Ball { .. } | JointKind::Free => None,
        }
    }

    /// The limits of the joint's own pose entry: those of a pin or prism; `None` for every other
    /// kind, a mimic follower included (it owns no entry).
    #[must_use]
    pub fn dof_limits(&self) -> Option<Limits> {
        match self {
            JointKind::Revolute { limits, .. } | JointKind::Prismatic { limits, .. } => *limits,
            JointKind::Fixed
            | JointKind::Ball { .. }
            | JointKind::Free
            | JointKind::Mimic { .. } => None,
        }
    }
}

/// A rest transform `T · R · S` (glTF's translation, rotation, scale).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trs {
    pub translation: DVec3,
    pub rotation: DQuat,
    pub scale: DVec3,
}

impl Default for Trs {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Trs {
    pub const IDENTITY: Trs = Trs {
        translation: DVec3::ZERO,
        rotation: DQuat::IDENTITY,
        scale: DVec3::ONE,
    };

    /// The transform as an affine matrix.
    #[must_use]
    pub fn to_affine(&self) -> glam::DAffine3 {
        glam::DAffine3::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// One joint of a rig: a node of the source file with its rest transform and motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    /// Index of the parent joint; always smaller than this joint's own index.
    pub parent: Option<usize>,
    pub rest: Trs,
    pub kind: JointKind,
    /// Index of the node in the source file, when the rig came from one.
    pub source_node: Option<usize>,
    /// What the link this joint moves is made of (collision shapes, mass), where known.
    pub body: Option<std::sync::Arc<super::Body>>,
}

impl Joint {
    /// A joint with the given name, parent, rest transform and kind.
    pub fn new(name: impl Into<String>, parent: Option<usize>, rest: Trs, kind: JointKind) -> Self {
        Self {
            name: name.into(),
            parent,
            rest,
            kind,
            source_node: None,
            body: None,
        }
    }
}

/// How a frame's linear part relates to a rotation: `s · σ · Q` with `Q` a rotation, when
/// every scale above it is uniform in magnitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum FrameScale {
    /// The linear part is `scale · sign · Q`, Q a rotation (sign = ±1 for mirrored frames).
    Similar { scale: f64, sign: f64 },
    /// A non-uniform scale somewhere above: linear part is a general matrix.
    General,
}

impl FrameScale {
    fn compose(self, s: DVec3) -> FrameScale {
        let a = s.abs();
        let uniform =
            (a.x - a.y).abs() <= 1e-12 * a.x.max(1.0) && (a.x - a.z).abs() <= 1e-12 * a.x.max(1.0);
        match self {
            FrameScale::Similar { scale, sign } if uniform && a.x > 0.0 => FrameScale::Similar {
                scale: scale * a.x,
                sign: sign * (s.x * s.y * s.z).signum(),
            },
            _ => FrameScale::General,
        }
    }
}

/// An articulated rig: joints in parent-before-child order and everything derived from them.
#[derive(Clone, Debug)]
pub struct Rig {
    /// Identity of this rig's contents, for caches (new on every construction or edit).
    id: u64,
    joints: Vec<Joint>,
    dof_offset: Vec<usize>,
    dof_count: usize,
    children: Vec<Vec<usize>>,
    /// The mimic followers of each joint, in joint order.
    followers: Vec<Vec<usize>>,
    by_name: HashMap<String, usize>,
    /// R of each joint as a matrix.
    pub(crate) rest_rot: Vec<DMat3>,
    /// Whether R is the identity (FK skips the product).
    pub(crate) rest_rot_identity: Vec<bool>,
    /// Whether S is exactly 1 (FK skips the scaling).
    pub(crate) unit_scale: Vec<bool>,
    /// Linear part of the joint frame `world(parent) · T · R`.
    pub(crate) frame_scale: Vec<FrameScale>,
    /// Linear part of `world(joint)` itself (includes the joint's own scale).
    pub(crate) world_scale: Vec<FrameScale>,
}

/// A new rig identity (see [`Rig::id`]).
fn next_id() -> u64 {
    static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

fn check_vec(v: DVec3, joint: &str, what: &'static str) -> Result<(), KinematicsError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(KinematicsError::NonFinite {
            joint: joint.to_string(),
            what,
        })
    }
}

fn unit_axis(axis: DVec3, joint: &str) -> Result<DVec3, KinematicsError> {
    let len = axis.length();
    if !len.is_finite() || len < 1e-12 {
        return Err(KinematicsError::BadAxis {
            joint: joint.to_string(),
            axis: axis.to_array(),
        });
    }
    Ok(axis / len)
}

/// Checks joint `name`'s kind in place: unit axes (normalised), ordered limits (a ball's swing
/// not negative), a mimic's finite multiplier and offset.
fn check_kind(kind: &mut JointKind, name: &str) -> Result<(), KinematicsError> {
    match kind {
        JointKind::Revolute { axis, limits } | JointKind::Prismatic { axis, limits } => {
            *axis = unit_axis(*axis, name)?;
            if let Some(l) = limits {
                *l = Limits::new(l.lo, l.hi)?;
            }
        }
        JointKind::Ball { limits } => {
            limits.twist_axis = unit_axis(limits.twist_axis, name)?;
            if let Some(s) = limits.swing {
                if s.is_nan() || s < 0.0 {
                    return Err(KinematicsError::BadLimits { lo: 0.0, hi: s });
                }
            }
            if let Some(t) = limits.twist {
                limits.twist = Some(Limits::new(t.lo, t.hi)?);
            }
        }
        JointKind::Mimic {
            axis,
            limits,
            mimic,
            ..
        } => {
            *axis = unit_axis(*axis, name)?;
            if let Some(l) = limits {
                *l = Limits::new(l.lo, l.hi)?;
            }
            if !mimic.multiplier.is_finite() {
                return Err(KinematicsError::NonFinite {
                    joint: name.to_string(),
                    what: "mimic multiplier",
                });
            }
            if !mimic.offset.is_finite() {
                return Err(KinematicsError::NonFinite {
                    joint: name.to_string(),
                    what: "mimic offset",
                });
            }
        }
        JointKind::Fixed | JointKind::Free => {}
    }
    Ok(())
}

/// Why follower `i` (mimic `m`) of `joints` is refused: its leader out of range, itself, or not
/// a plain pin or prism; `None` when the leader is fine.
fn mimic_fault(joints: &[Joint], i: usize, m: &Mimic) -> Option<String> {
    let n = joints.len();
    if m.leader >= n {
        Some(format!("leader index {} is out of range", m.leader))
    } else if m.leader == i {
        Some("it cannot mimic itself".to_string())
    } else {
        let leader = &joints[m.leader];
        match leader.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => None,
            JointKind::Mimic { .. } => Some(format!(
                "its leader '{}' is itself a mimic follower",
                leader.name
            )),
            _ => Some(format!(
                "its leader '{}' is a {} joint, not revolute or prismatic",
                leader.name,
                leader.kind.name()
            )),
        }
    }
}

impl Rig {
    /// Builds a rig from joints listed parents before children.
    ///
    /// Axes are normalised; rotations are normalised; non-finite transforms, zero axes,
    /// out-of-order parents, duplicate names and inverted limits are errors. So are mimic
    /// followers whose leader is out of range, themselves, not a plain pin or prism (a fixed,
    /// ball or free joint, or another follower), or whose multiplier or offset is not finite;
    /// the error names the follower.
    pub fn new(mut joints: Vec<Joint>) -> Result<Self, KinematicsError> {
        let n = joints.len();
        let mut by_name = HashMap::with_capacity(n);
        for (i, j) in joints.iter_mut().enumerate() {
            if let Some(p) = j.parent {
                if p >= i {
                    return Err(KinematicsError::ParentOrder {
                        joint: j.name.clone(),
                        index: i,
                        parent: p,
                    });
                }
            }
            if by_name.insert(j.name.clone(), i).is_some() {
                return Err(KinematicsError::DuplicateName(j.name.clone()));
            }
            check_vec(j.rest.translation, &j.name, "translation")?;
            check_vec(j.rest.scale, &j.name, "scale")?;
            let r = j.rest.rotation;
            let rl = r.length();
            if !rl.is_finite() || rl < 1e-12 {
                return Err(KinematicsError::NonFinite {
                    joint: j.name.clone(),
                    what: "rotation",
                });
            }
            j.rest.rotation = r / rl;
            if j.rest.scale.abs().min_element() == 0.0 {
                return Err(KinematicsError::ZeroScale(j.name.clone()));
            }
            check_kind(&mut j.kind, &j.name)?;
            if let Some(b) = &j.body {
                b.check(&j.name)?;
            }
        }
        // followers: the leader must be another pin or prism of this rig
        for (i, j) in joints.iter().enumerate() {
            let Some(m) = j.kind.mimic() else { continue };
            let reason = mimic_fault(&joints, i, &m);
            if let Some(reason) = reason {
                return Err(KinematicsError::BadMimic {
                    joint: j.name.clone(),
                    reason,
                });
            }
        }
        let mut rig = Rig {
            id: next_id(),
            joints,
            dof_offset: Vec::new(),
            dof_count: 0,
            children: Vec::new(),
            followers: Vec::new(),
            by_name,
            rest_rot: Vec::new(),
            rest_rot_identity: Vec::new(),
            unit_scale: Vec::new(),
            frame_scale: Vec::new(),
            world_scale: Vec::new(),
        };
        rig.rebuild();
        Ok(rig)
    }

    fn rebuild(&mut self) {
        let n = self.joints.len();
        self.dof_offset.clear();
        self.children = vec![Vec::new(); n];
        self.rest_rot.clear();
        self.rest_rot_identity.clear();
        self.unit_scale.clear();
        self.frame_scale.clear();
        self.world_scale.clear();
        self.followers = vec![Vec::new(); n];
        let mut k = 0;
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(m) = j.kind.mimic() {
                self.followers[m.leader].push(i);
            }
            self.dof_offset.push(k);
            k += j.kind.dof_count();
            if let Some(p) = j.parent {
                self.children[p].push(i);
            }
            self.rest_rot.push(DMat3::from_quat(j.rest.rotation));
            self.rest_rot_identity
                .push(j.rest.rotation == DQuat::IDENTITY);
            self.unit_scale.push(j.rest.scale == DVec3::ONE);
            let above = match j.parent {
                Some(p) => self.world_scale[p],
                None => FrameScale::Similar {
                    scale: 1.0,
                    sign: 1.0,
                },
            };
            self.frame_scale.push(above);
            self.world_scale.push(above.compose(j.rest.scale));
        }
        self.dof_offset.push(k);
        self.dof_count = k;
    }

    /// Replaces the kind of joint `index` (re-laying out the pose vector).
    ///
    /// Fails (leaving the rig unchanged) when the new rig would be invalid, e.g. when a leader
    /// of mimic followers stops being a pin or prism.
    pub fn set_joint_kind(&mut self, index: usize, kind: JointKind) -> Result<(), KinematicsError> {
        let mut joints = self.joints.clone();
        let j = joints
            .get_mut(index)
            .ok_or(KinematicsError::NoSuchJoint(index.to_string()))?;
        j.kind = kind;
        *self = Rig::new(joints)?;
        Ok(())
    }

    /// Replaces the body of joint `index` (`None`: none); fails (leaving the rig unchanged) on
    /// a body with bad numbers.
    pub fn set_body(
        &mut self,
        index: usize,
        body: Option<super::Body>,
    ) -> Result<(), KinematicsError> {
        let j = self
            .joints
            .get(index)
            .ok_or(KinematicsError::NoSuchJoint(index.to_string()))?;
        if let Some(b) = &body {
            b.check(&j.name)?;
        }
        self.joints[index].body = body.filter(|b| !b.is_empty()).map(std::sync::Arc::new);
        self.id = next_id();
        Ok(())
    }

    /// The body of joint `i`'s link, if it has one.
    #[must_use]
    pub fn body(&self, i: usize) -> Option<&super::Body> {
        self.joints.get(i)?.body.as_deref()
    }

    /// An identity for caches: equal ids mean equal contents.
    #[must_use]
    pub fn id(&self) -> u64 {
        self.id
    }

    /// All joints, parents before children.
    #[must_use]
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Joint `i`.
    #[must_use]
    pub fn joint(&self, i: usize) -> &Joint {
        &self.joints[i]
    }

    /// Number of joints.
    #[must_use]
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Whether the rig has no joints.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Length of the pose vector.
    #[must_use]
    pub fn dof_count(&self) -> usize {
        self.dof_count
    }

    /// The slice of the pose vector owned by joint `i`.
    #[must_use]
    pub fn dof_range(&self, i: usize) -> Range<usize> {
        self.dof_offset[i]..self.dof_offset[i + 1]
    }

    /// The joint that owns pose entry `dof`.
    #[must_use]
    pub fn joint_of_dof(&self, dof: usize) -> Option<usize> {
        if dof >= self.dof_count {
            return None;
        }
        // dof_offset is non-decreasing: find the last joint whose offset <= dof with DOFs.
        let i = self.dof_offset.partition_point(|&o| o <= dof) - 1;
        Some(i)
    }

    /// The mimic followers of joint `i` (empty unless it is a leader), in joint order.
    #[must_use]
    pub fn followers(&self, i: usize) -> &[usize] {
        &self.followers[i]
    }

    /// The pose entry that drives joint `i`'s single value: its own for a pin or prism, its
    /// leader's for a mimic follower; `None` for fixed, ball and free joints.
    #[must_use]
    pub fn value_dof(&self, i: usize) -> Option<usize> {
        match &self.joints[i].kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => Some(self.dof_offset[i]),
            JointKind::Mimic { mimic, .. } => Some(self.dof_offset[mimic.leader]),
            JointKind::Fixed | JointKind::Ball { .. } | JointKind::Free => None,
        }
    }

    /// The value (angle or displacement) of a pin or prism joint at pose `q`, or the derived
    /// value `multiplier · value(leader) + offset` of a mimic follower; `None` for fixed, ball
    /// and free joints, or when `q` is too short.
    #[must_use]
    pub fn joint_value(&self, i: usize, q: &[f64]) -> Option<f64> {
        let v = *q.get(self.value_dof(i)?)?;
        Some(match self.joints[i].kind.mimic() {
            Some(m) => m.apply(v),
            None => v,
        })
    }

    /// Children of joint `i`, in order.
    #[must_use]
    pub fn children(&self, i: usize) -> &[usize] {
        &self.children[i]
    }

    /// Joint index by name.
    #[must_use]
    pub fn find(&self, name: &str) -> Option<usize> {
        self.by_name.get(name).copied()
    }

    /// Joints with no children: the natural end effectors.
    #[must_use]
    pub fn leaves(&self) -> Vec<usize> {
        (0..self.len())
            .filter(|&i| self.children[i].is_empty())
            .collect()
    }

    /// Root joints (no parent).
    #[must_use]
    pub fn roots(&self) -> Vec<usize> {
        (0..self.len())
            .filter(|&i| self.joints[i].parent.is_none())
            .collect()
    }

    /// Whether `ancestor` is `joint` or lies on its path to the root.
    #[must_use]
    pub fn is_ancestor_or_self(&self, ancestor: usize, joint: usize) -> bool {
        let mut j = Some(joint);
        while let Some(i) = j {
            if i == ancestor {
                return true;
            }
            if i < ancestor {
                return false;
            }
            j = self.joints[i].parent;
        }
        false
    }

    /// The path from a root down to `joint` (inclusive), root first.
    #[must_use]
    pub fn path_to_root(&self, joint: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut j = Some(joint);
        while let Some(i) = j {
            path.push(i);
            j = self.joints[i].parent;
        }
        path.reverse();
        path
    }

    /// A name for every pose entry: the joint name for 1-DOF joints, `name.x/.y/.z` for ball
    /// joints (rotation-vector components), `name.tx … name.rz` for free joints.
    #[must_use]
    pub fn dof_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.dof_count);
        for j in &self.joints {
            match j.kind {
                JointKind::Fixed | JointKind::Mimic { .. } => {}
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                    names.push(j.name.clone())
                }
                JointKind::Ball { .. } => {
                    for c in ["x", "y", "z"] {
                        names.push(format!("{}.{c}", j.name));
                    }
                }
                JointKind::Free => {
                    for c in ["tx", "ty", "tz", "rx", "ry", "rz"] {
                        names.push(format!("{}.{c}", j.name));
                    }
                }
            }
        }
        names
    }

    /// The rest pose: every entry 0, pulled inside the limits of pin and prism joints.
    #[must_use]
    pub fn rest_pose(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.dof_count];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(l) = j.kind.dof_limits() {
                q[self.dof_offset[i]] = l.clamp(0.0);
            }
        }
        q
    }

    /// Per-entry `[lo, hi]` bounds of the pose vector (±∞ for unlimited and ball entries).
    #[must_use]
    pub fn dof_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let mut lo = vec![f64::NEG_INFINITY; self.dof_count];
        let mut hi = vec![f64::INFINITY; self.dof_count];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(l) = j.kind.dof_limits() {
                lo[self.dof_offset[i]] = l.lo;
                hi[self.dof_offset[i]] = l.hi;
            }
        }
        (lo, hi)
    }

    /// Checks that `q` has the right length and only finite entries.
    pub fn check_pose(&self, q: &[f64]) -> Result<(), KinematicsError> {
        if q.len() != self.dof_count {
            return Err(KinematicsError::PoseLength {
                expected: self.dof_count,
                got: q.len(),
            });
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFinitePose(i));
        }
        Ok(())
    }

    /// `(scale, sign)` when `world_from_joint[i]`'s linear part is `scale · sign · rotation`
    /// (every scale on the path uniform in magnitude), `None` otherwise.
    #[must_use]
    pub fn similar_world(&self, i: usize) -> Option<(f64, f64)> {
        match self.world_scale[i] {
            FrameScale::Similar { scale, sign } => Some((scale, sign)),
            FrameScale::General => None,
        }
    }

    /// Direction from joint `i` towards its first child in the joint frame (after R, before
    /// the joint motion), or +Y for leaves: the default twist axis of a ball joint.
    #[must_use]
    pub fn bone_direction(&self, i: usize) -> DVec3 {
        self.children[i]
            .first()
            .map(|&c| self.joints[i].rest.scale * self.joints[c].rest.translation)
            .and_then(|d| d.try_normalize())
            .unwrap_or(DVec3::Y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pin() -> JointKind {
        JointKind::Revolute {
            axis: DVec3::Z,
            limits: Limits::new(-1.0, 1.0).ok(),
        }
    }

    fn follower(leader: usize, multiplier: f64, offset: f64) -> JointKind {
        JointKind::Mimic {
            motion: Motion::Prismatic,
            axis: DVec3::new(0.0, 2.0, 0.0),
            limits: Limits::new(-5.0, 5.0).ok(),
            mimic: Mimic {
                leader,
                multiplier,
                offset,
            },
        }
    }

    fn rig(kinds: Vec<JointKind>) -> Result<Rig, KinematicsError> {
        Rig::new(
            kinds
                .into_iter()
                .enumerate()
                .map(|(i, k)| Joint::new(format!("j{i}"), i.checked_sub(1), Trs::IDENTITY, k))
                .collect(),
        )
    }

    #[test]
    fn followers_own_no_entry_and_derive_their_value() {
        let r = rig(vec![follower(2, -2.0, 0.5), JointKind::Fixed, pin(), pin()]).unwrap();
        assert_eq!(r.dof_count(), 2);
        assert_eq!(r.dof_names(), ["j2", "j3"]);
        assert_eq!(r.dof_range(0), 0..0);
        assert_eq!(r.joint_of_dof(0), Some(2));
        // the follower's own limits are metadata: they neither bound nor clamp anything
        assert_eq!(r.rest_pose(), [0.0, 0.0]);
        assert_eq!(r.dof_bounds(), (vec![-1.0, -1.0], vec![1.0, 1.0]));
        assert_eq!(r.joint(0).kind.limits(), Limits::new(-5.0, 5.0).ok());
        assert_eq!(r.joint(0).kind.dof_limits(), None);
        assert_eq!(r.joint(0).kind.axis(), Some(DVec3::Y), "normalised");
        assert_eq!(r.joint(0).kind.name(), "prismatic");
        assert_eq!(r.joint(0).kind.motion(), Some(Motion::Prismatic));
        assert_eq!(r.followers(2), &[0]);
        assert_eq!(r.value_dof(0), Some(0));
        assert_eq!(r.joint_value(0, &[0.25, 0.0]), Some(0.0));
        assert_eq!(r.joint_value(2, &[0.25, 0.0]), Some(0.25));
        assert_eq!(r.joint_value(1, &[0.25, 0.0]), None);
        assert_eq!(
            r.joint(0).kind.moves_like(),
            JointKind::Prismatic {
                axis: DVec3::Y,
                limits: Limits::new(-5.0, 5.0).ok()
            }
        );
    }

    #[test]
    fn bad_followers_are_refused_naming_the_joint() {
        let cases = [
            (vec![pin(), follower(5, 1.0, 0.0)], "out of range"),
            (vec![pin(), follower(1, 1.0, 0.0)], "itself"),
            (vec![JointKind::Free, follower(0, 1.0, 0.0)], "free joint"),
            (
                vec![pin(), follower(0, 1.0, 0.0), follower(1, 1.0, 0.0)],
                "itself a mimic follower",
            ),
            (vec![pin(), follower(0, f64::NAN, 0.0)], "multiplier"),
            (vec![pin(), follower(0, 1.0, f64::INFINITY)], "offset"),
        ];
        for (kinds, want) in cases {
            let e = rig(kinds).expect_err(want).to_string();
            assert!(e.contains("'j1'") || e.contains("'j2'"), "{e}");
            assert!(e.contains(want), "{e} should contain {want}");
        }
        // a leader cannot stop being a pin or prism while it leads
        let mut r = rig(vec![pin(), follower(0, 1.0, 0.0)]).unwrap();
        assert!(r.set_joint_kind(0, JointKind::Fixed).is_err());
        assert_eq!(r.joint(0).kind, pin());
    }
}
