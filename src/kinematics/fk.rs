//! Forward kinematics: `world_from_joint[i] = world_from_joint[parent] · L_i(q)` with the
//! node's local transform `L(q) = T · R · J(q) · S` — the lecture's
//! `M = T(parent) · R(θ) · T(−child)` generalised to glTF's TRS nodes: T places the joint on
//! its parent body, J(q) is the joint motion, and the child body hangs off the joint origin.

use glam::{DAffine3, DMat3, DQuat, DVec3};

use super::rig::{JointKind, Motion, Rig};
use super::so3;

#[inline]
fn scale_cols(m: DMat3, s: DVec3) -> DMat3 {
    DMat3::from_cols(m.x_axis * s.x, m.y_axis * s.y, m.z_axis * s.z)
}

/// Rotation by `angle` about a unit `axis`, with fast paths for the principal axes.
#[inline]
pub(crate) fn axis_rotation(axis: DVec3, angle: f64) -> DMat3 {
    let (s, c) = angle.sin_cos();
    if axis.y == 0.0 && axis.z == 0.0 {
        let s = s * axis.x.signum();
        DMat3::from_cols(DVec3::X, DVec3::new(0.0, c, s), DVec3::new(0.0, -s, c))
    } else if axis.x == 0.0 && axis.z == 0.0 {
        let s = s * axis.y.signum();
        DMat3::from_cols(DVec3::new(c, 0.0, -s), DVec3::Y, DVec3::new(s, 0.0, c))
    } else if axis.x == 0.0 && axis.y == 0.0 {
        let s = s * axis.z.signum();
        DMat3::from_cols(DVec3::new(c, s, 0.0), DVec3::new(-s, c, 0.0), DVec3::Z)
    } else {
        // Rodrigues: I + s [a]x + (1 - c) [a]x^2
        let k = so3::hat(axis);
        DMat3::IDENTITY + k * s + k * k * (1.0 - c)
    }
}

/// Local transform `L(q) = T · R · J(q) · S` of joint `i` (its `parent_from_joint`), for the
/// joint's own slice `qj` of the pose vector.
///
/// A mimic follower owns no slice: pass its value `[v]` (see [`Rig::joint_value`]) or use
/// [`local_transform_at`]; an empty `qj` means the value at leader 0, the mimic's offset.
#[must_use]
pub fn local_transform(rig: &Rig, i: usize, qj: &[f64]) -> DAffine3 {
    let j = rig.joint(i);
    let r = rig.rest_rot[i];
    let t = j.rest.translation;
    let s = j.rest.scale;
    match &j.kind {
        JointKind::Fixed => DAffine3::from_mat3_translation(scale_cols(r, s), t),
        JointKind::Revolute { axis, .. } => {
            DAffine3::from_mat3_translation(scale_cols(r * axis_rotation(*axis, qj[0]), s), t)
        }
        JointKind::Prismatic { axis, .. } => {
            DAffine3::from_mat3_translation(scale_cols(r, s), t + r * (*axis * qj[0]))
        }
        JointKind::Ball { .. } => {
            let m = DMat3::from_quat(so3::exp(DVec3::new(qj[0], qj[1], qj[2])));
            DAffine3::from_mat3_translation(scale_cols(r * m, s), t)
        }
        JointKind::Free => {
            let tv = DVec3::new(qj[0], qj[1], qj[2]);
            let m = DMat3::from_quat(so3::exp(DVec3::new(qj[3], qj[4], qj[5])));
            DAffine3::from_mat3_translation(scale_cols(r * m, s), t + r * tv)
        }
        JointKind::Mimic {
            motion,
            axis,
            mimic,
            ..
        } => {
            let v = qj.first().copied().unwrap_or(mimic.offset);
            match motion {
                Motion::Revolute => {
                    DAffine3::from_mat3_translation(scale_cols(r * axis_rotation(*axis, v), s), t)
                }
                Motion::Prismatic => {
                    DAffine3::from_mat3_translation(scale_cols(r, s), t + r * (*axis * v))
                }
            }
        }
    }
}

/// [`local_transform`] of joint `i` at the whole pose `q` (a mimic follower reads its leader's
/// entry).
#[must_use]
pub fn local_transform_at(rig: &Rig, i: usize, q: &[f64]) -> DAffine3 {
    match rig.joint(i).kind.mimic() {
        Some(_) => {
            let v = rig.joint_value(i, q).unwrap_or(0.0);
            local_transform(rig, i, &[v])
        }
        None => local_transform(rig, i, &q[rig.dof_range(i)]),
    }
}

/// `m · Rot(axis, angle)` with fast paths for the principal axes (column combinations).
#[inline]
fn mul_axis_rotation(m: DMat3, axis: DVec3, angle: f64) -> DMat3 {
    let (s, c) = angle.sin_cos();
    if axis.y == 0.0 && axis.z == 0.0 {
        let s = s * axis.x.signum();
        DMat3::from_cols(
            m.x_axis,
            m.y_axis * c + m.z_axis * s,
            m.z_axis * c - m.y_axis * s,
        )
    } else if axis.x == 0.0 && axis.z == 0.0 {
        let s = s * axis.y.signum();
        DMat3::from_cols(
            m.x_axis * c - m.z_axis * s,
            m.y_axis,
            m.x_axis * s + m.z_axis * c,
        )
    } else if axis.x == 0.0 && axis.y == 0.0 {
        let s = s * axis.z.signum();
        DMat3::from_cols(
            m.x_axis * c + m.y_axis * s,
            m.y_axis * c - m.x_axis * s,
            m.z_axis,
        )
    } else {
        m * axis_rotation(axis, angle)
    }
}

/// Evaluates joint `i`: `world[i] = world[parent] · L_i(q)`, and `frame[i]`, the linear part of
/// the joint frame `world[parent] · T · R` (in which the joint's axes are expressed).
#[inline]
pub(crate) fn eval_joint(
    rig: &Rig,
    i: usize,
    q: &[f64],
    world: &mut [DAffine3],
    frame: &mut [DMat3],
) {
    let j = rig.joint(i);
    let t = j.rest.translation;
    let (f, origin) = match j.parent {
        Some(p) => {
            let w = world[p];
            let f = if rig.rest_rot_identity[i] {
                w.matrix3
            } else {
                w.matrix3 * rig.rest_rot[i]
            };
            (f, w.matrix3 * t + w.translation)
        }
        None => (rig.rest_rot[i], t),
    };
    let d = rig.dof_range(i).start;
    let (m, origin) = match &j.kind {
        JointKind::Fixed => (f, origin),
        JointKind::Revolute { axis, .. } => (mul_axis_rotation(f, *axis, q[d]), origin),
        JointKind::Prismatic { axis, .. } => (f, origin + f * (*axis * q[d])),
        JointKind::Ball { .. } => (
            f * DMat3::from_quat(so3::exp(DVec3::new(q[d], q[d + 1], q[d + 2]))),
            origin,
        ),
        JointKind::Free => {
            let tv = DVec3::new(q[d], q[d + 1], q[d + 2]);
            let r = DMat3::from_quat(so3::exp(DVec3::new(q[d + 3], q[d + 4], q[d + 5])));
            (f * r, origin + f * tv)
        }
        JointKind::Mimic {
            motion,
            axis,
            mimic,
            ..
        } => {
            let v = mimic.apply(q[rig.dof_range(mimic.leader).start]);
            match motion {
                Motion::Revolute => (mul_axis_rotation(f, *axis, v), origin),
                Motion::Prismatic => (f, origin + f * (*axis * v)),
            }
        }
    };
    let m = if rig.unit_scale[i] {
        m
    } else {
        scale_cols(m, j.rest.scale)
    };
    world[i] = DAffine3::from_mat3_translation(m, origin);
    frame[i] = f;
}

/// Computes `world_from_joint` for every joint at pose `q` into `out` (resized as needed).
///
/// # Panics
/// If `q` is shorter than [`Rig::dof_count`].
pub fn forward_kinematics(rig: &Rig, q: &[f64], out: &mut Vec<DAffine3>) {
    let mut frames = Vec::new();
    forward_kinematics_frames(rig, q, out, &mut frames);
}

/// [`forward_kinematics`] that also returns each joint's frame `world(parent) · T · R` (linear
/// part), which [`super::JacobianPlan::fill`] needs.
pub fn forward_kinematics_frames(
    rig: &Rig,
    q: &[f64],
    world: &mut Vec<DAffine3>,
    frames: &mut Vec<DMat3>,
) {
    world.resize(rig.len(), DAffine3::IDENTITY);
    frames.resize(rig.len(), DMat3::IDENTITY);
    for i in 0..rig.len() {
        eval_joint(rig, i, q, world, frames);
    }
}

/// Forward kinematics over an ancestor-closed, increasing list of joints only (the joints a
/// goal set depends on); the other entries are left as they were.
pub(crate) fn forward_subset(
    rig: &Rig,
    q: &[f64],
    joints: &[usize],
    world: &mut [DAffine3],
    frames: &mut [DMat3],
) {
    for &i in joints {
        eval_joint(rig, i, q, world, frames);
    }
}

/// World transforms that follow a pose and recompute only the subtrees of joints whose values
/// changed since the last update — what an interactive slider needs.
#[derive(Clone, Debug, Default)]
pub struct FkCache {
    q: Vec<f64>,
    world: Vec<DAffine3>,
    frames: Vec<DMat3>,
    dirty: Vec<bool>,
    valid: bool,
}

impl FkCache {
    /// An empty cache; the first [`FkCache::update`] computes everything.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Brings the world transforms up to date with `q`; returns how many joints were recomputed.
    pub fn update(&mut self, rig: &Rig, q: &[f64]) -> usize {
        let n = rig.len();
        if !self.valid || self.world.len() != n || self.q.len() != q.len() {
            self.q = q.to_vec();
            forward_kinematics_frames(rig, q, &mut self.world, &mut self.frames);
            self.dirty = vec![false; n];
            self.valid = true;
            return n;
        }
        let mut count = 0;
        for i in 0..n {
            let r = rig.dof_range(i);
            // a follower moves with its leader's entry, wherever the leader is
            let changed = self.q[r.clone()] != q[r.clone()]
                || rig.joint(i).kind.mimic().is_some_and(|m| {
                    let d = rig.dof_range(m.leader).start;
                    self.q[d] != q[d]
                });
            let parent_dirty = rig.joint(i).parent.is_some_and(|p| self.dirty[p]);
            self.dirty[i] = changed || parent_dirty;
            if self.dirty[i] {
                eval_joint(rig, i, q, &mut self.world, &mut self.frames);
                count += 1;
            }
        }
        self.q.copy_from_slice(q);
        count
    }

    /// Forgets everything (after the rig itself was edited).
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// `world_from_joint` for every joint, as of the last update.
    #[must_use]
    pub fn world(&self) -> &[DAffine3] {
        &self.world
    }

    /// Joint frames (see [`forward_kinematics_frames`]), as of the last update.
    #[must_use]
    pub fn frames(&self) -> &[DMat3] {
        &self.frames
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{Joint, Limits, Trs};
    use glam::DQuat;
    use std::f64::consts::FRAC_PI_2;

    fn at(x: f64, y: f64, z: f64) -> Trs {
        Trs {
            translation: DVec3::new(x, y, z),
            ..Trs::IDENTITY
        }
    }

    /// The lecture's two-segment planar arm: p = (l1 cos θ1 + l2 cos(θ1+θ2), l1 sin θ1 + …).
    #[test]
    fn planar_two_link_matches_the_lecture() {
        let pin = |lim| JointKind::Revolute {
            axis: DVec3::Z,
            limits: lim,
        };
        let rig = Rig::new(vec![
            Joint::new("j1", None, Trs::IDENTITY, pin(None)),
            Joint::new(
                "j2",
                Some(0),
                at(1.0, 0.0, 0.0),
                pin(Limits::new(-3.0, 3.0).ok()),
            ),
            Joint::new("tip", Some(1), at(0.7, 0.0, 0.0), JointKind::Fixed),
        ])
        .unwrap();
        let mut w = Vec::new();
        for (t1, t2) in [(0.3, 0.4), (-1.2, 2.0), (2.5, -0.7)] {
            forward_kinematics(&rig, &[t1, t2], &mut w);
            let p = w[2].translation;
            let want = DVec3::new(
                t1.cos() + 0.7 * (t1 + t2).cos(),
                t1.sin() + 0.7 * (t1 + t2).sin(),
                0.0,
            );
            assert!((p - want).length() < 1e-14, "{p} vs {want}");
        }
    }

    /// The lecture's pin joint is T(parent) · R(θ) · T(−child): check the composition with the
    /// child offset explicit.
    #[test]
    fn pin_joint_is_translate_rotate_translate() {
        let t_parent = DVec3::new(0.2, -0.1, 0.5);
        let t_child = DVec3::new(0.3, 0.0, 0.0);
        let rig = Rig::new(vec![
            Joint::new(
                "pin",
                None,
                at(t_parent.x, t_parent.y, t_parent.z),
                JointKind::Revolute {
                    axis: DVec3::new(1.0, 1.0, 0.0),
                    limits: None,
                },
            ),
            // the child body's point x sits at -t_child from its inboard joint
            Joint::new(
                "body",
                Some(0),
                at(-t_child.x, -t_child.y, -t_child.z),
                JointKind::Fixed,
            ),
        ])
        .unwrap();
        let theta = 0.83;
        let mut w = Vec::new();
        forward_kinematics(&rig, &[theta], &mut w);
        let m = DAffine3::from_translation(t_parent)
            * DAffine3::from_axis_angle(DVec3::new(1.0, 1.0, 0.0).normalize(), theta)
            * DAffine3::from_translation(-t_child);
        assert!(w[1].abs_diff_eq(m, 1e-14));
    }

    #[test]
    fn prism_translates_along_the_rotated_axis() {
        let rest = Trs {
            translation: DVec3::new(0.0, 0.0, 1.0),
            rotation: DQuat::from_rotation_x(FRAC_PI_2),
            scale: DVec3::ONE,
        };
        let rig = Rig::new(vec![Joint::new(
            "slide",
            None,
            rest,
            JointKind::Prismatic {
                axis: DVec3::Z,
                limits: None,
            },
        )])
        .unwrap();
        let mut w = Vec::new();
        forward_kinematics(&rig, &[0.25], &mut w);
        // axis +z after Rx(90°) is world -y
        assert!((w[0].translation - DVec3::new(0.0, -0.25, 1.0)).length() < 1e-14);
    }

    #[test]
    fn cache_recomputes_only_the_changed_subtree() {
        let pin = JointKind::Revolute {
            axis: DVec3::Z,
            limits: None,
        };
        // two branches from a root
        let rig = Rig::new(vec![
            Joint::new("root", None, Trs::IDENTITY, JointKind::Fixed),
            Joint::new("a1", Some(0), at(1.0, 0.0, 0.0), pin.clone()),
            Joint::new("a2", Some(1), at(1.0, 0.0, 0.0), pin.clone()),
            Joint::new("b1", Some(0), at(-1.0, 0.0, 0.0), pin.clone()),
            Joint::new("b2", Some(3), at(-1.0, 0.0, 0.0), pin),
        ])
        .unwrap();
        let mut cache = FkCache::new();
        let mut q = vec![0.1, 0.2, 0.3, 0.4];
        assert_eq!(cache.update(&rig, &q), 5);
        q[2] = -0.5; // b1
        assert_eq!(cache.update(&rig, &q), 2);
        let mut full = Vec::new();
        forward_kinematics(&rig, &q, &mut full);
        for (a, b) in cache.world().iter().zip(&full) {
            assert!(a.abs_diff_eq(*b, 0.0));
        }
        assert_eq!(cache.update(&rig, &q), 0);
    }

    /// A follower in another branch is recomputed when its leader's entry changes.
    #[test]
    fn cache_recomputes_followers_of_a_changed_leader() {
        use crate::kinematics::{Mimic, Motion};
        let pin = JointKind::Revolute {
            axis: DVec3::Z,
            limits: None,
        };
        let follower = |leader| JointKind::Mimic {
            motion: Motion::Revolute,
            axis: DVec3::Z,
            limits: None,
            mimic: Mimic {
                leader,
                multiplier: -2.0,
                offset: 0.1,
            },
        };
        // b1 mimics a1 (later in a sibling branch); a0 mimics b2 (earlier than its leader)
        let rig = Rig::new(vec![
            Joint::new("root", None, Trs::IDENTITY, JointKind::Fixed),
            Joint::new("a0", Some(0), at(0.5, 0.0, 0.0), follower(5)),
            Joint::new("a1", Some(1), at(1.0, 0.0, 0.0), pin.clone()),
            Joint::new("a2", Some(2), at(1.0, 0.0, 0.0), JointKind::Fixed),
            Joint::new("b1", Some(0), at(-1.0, 0.0, 0.0), follower(2)),
            Joint::new("b2", Some(4), at(-1.0, 0.0, 0.0), pin),
            Joint::new("b3", Some(5), at(-1.0, 0.0, 0.0), JointKind::Fixed),
        ])
        .unwrap();
        assert_eq!(rig.dof_count(), 2);
        let mut cache = FkCache::new();
        let mut q = vec![0.1, 0.2];
        cache.update(&rig, &q);
        let mut full = Vec::new();
        for (k, v) in [(0, -0.5), (1, 0.7), (0, 0.3)] {
            q[k] = v;
            // a1's subtree (a1, a2) and b1's (b1, b2, b3); or b2's and a0's (a0..a2, b2, b3)
            assert_eq!(cache.update(&rig, &q), 5, "dof {k}");
            forward_kinematics(&rig, &q, &mut full);
            for (a, b) in cache.world().iter().zip(&full) {
                assert!(a.abs_diff_eq(*b, 0.0));
            }
        }
        // the follower's angle is −2·θ(leader) + 0.1
        let b1 = full[4].matrix3 * DVec3::X;
        let want: f64 = -2.0 * 0.3 + 0.1;
        assert!((b1 - DVec3::new(want.cos(), want.sin(), 0.0)).length() < 1e-12);
        // local_transform_at agrees with FK
        let l = local_transform_at(&rig, 4, &q);
        assert!((full[0] * l).abs_diff_eq(full[4], 1e-14));
    }
}

/// A joint's own motion at values `qj`: the rotation and the translation (in the joint frame,
/// after its rest rotation, before its scale) that its kind applies — what `J(q)` does in
/// `L(q) = T·R·J(q)·S`. A mimic follower takes its value as `qj = [v]` (empty: its offset), as
/// in [`local_transform`].
#[must_use]
pub fn joint_motion(kind: &JointKind, qj: &[f64]) -> (DQuat, DVec3) {
    let v3 = |k: usize| DVec3::new(qj[k], qj[k + 1], qj[k + 2]);
    match kind {
        JointKind::Fixed => (DQuat::IDENTITY, DVec3::ZERO),
        JointKind::Revolute { axis, .. } => (DQuat::from_axis_angle(*axis, qj[0]), DVec3::ZERO),
        JointKind::Prismatic { axis, .. } => (DQuat::IDENTITY, *axis * qj[0]),
        JointKind::Ball { .. } => (so3::exp(v3(0)), DVec3::ZERO),
        JointKind::Free => (so3::exp(v3(3)), v3(0)),
        JointKind::Mimic {
            motion,
            axis,
            mimic,
            ..
        } => {
            let v = qj.first().copied().unwrap_or(mimic.offset);
            match motion {
                Motion::Revolute => (DQuat::from_axis_angle(*axis, v), DVec3::ZERO),
                Motion::Prismatic => (DQuat::IDENTITY, *axis * v),
            }
        }
    }
}

/// The values of a joint of `kind` whose motion comes closest to `motion` ([`joint_motion`]):
/// a pin takes the rotation's twist about its axis, a prism the translation along its axis, a
/// ball the rotation, a free joint both; a fixed joint and a mimic follower (which owns no pose
/// entry) have none.
#[must_use]
pub fn joint_values(kind: &JointKind, motion: (DQuat, DVec3)) -> Vec<f64> {
    let (rotation, translation) = motion;
    let r = if rotation.w < 0.0 {
        -rotation
    } else {
        rotation
    };
    match kind {
        JointKind::Fixed | JointKind::Mimic { .. } => Vec::new(),
        JointKind::Revolute { axis, .. } => {
            // swing-twist: the twist about the axis is the rotation's part along it
            let along = DVec3::new(r.x, r.y, r.z).dot(*axis);
            vec![2.0 * along.atan2(r.w)]
        }
        JointKind::Prismatic { axis, .. } => vec![translation.dot(*axis)],
        JointKind::Ball { .. } => so3::log(r).to_array().to_vec(),
        JointKind::Free => {
            let mut v = translation.to_array().to_vec();
            v.extend_from_slice(&so3::log(r).to_array());
            v
        }
    }
}

#[cfg(test)]
mod motion_tests {
    use super::*;

    #[test]
    fn a_kind_change_keeps_what_the_new_kind_can_express() {
        let z = DVec3::Z;
        let pin = JointKind::Revolute {
            axis: z,
            limits: None,
        };
        let ball = JointKind::Ball {
            limits: crate::kinematics::BallLimits::FREE,
        };
        let prism = JointKind::Prismatic {
            axis: DVec3::X,
            limits: None,
        };
        // a 105° elbow switched to a ball and back
        let bent = 105f64.to_radians();
        let m = joint_motion(&pin, &[bent]);
        let v = joint_values(&ball, m);
        assert!(
            (DVec3::new(v[0], v[1], v[2]) - z * bent).length() < 1e-12,
            "{v:?}"
        );
        let back = joint_values(&pin, joint_motion(&ball, &v));
        assert!((back[0] - bent).abs() < 1e-12, "{back:?}");
        // a ball's swing is dropped by a pin, its twist kept
        let twisted = DQuat::from_axis_angle(z, 0.4) * DQuat::from_axis_angle(DVec3::X, 0.3);
        let t = joint_values(&pin, (twisted, DVec3::ZERO));
        assert!((t[0] - 0.4).abs() < 0.05, "{t:?}");
        // a free joint's translation becomes a prism's travel
        let f = joint_values(
            &prism,
            joint_motion(&JointKind::Free, &[0.2, 0.1, 0.0, 0.0, 0.0, 0.0]),
        );
        assert!((f[0] - 0.2).abs() < 1e-12);
        assert!(joint_values(&JointKind::Fixed, m).is_empty());
    }
}
