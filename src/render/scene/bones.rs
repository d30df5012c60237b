//! Building the scene from a rig: bones, joint markers and the ground grid, calling on
//! `gizmos` for the goal handles and the selected joint's limits.

use glam::{Affine3A, DAffine3, DMat3, DVec3, Mat3, Vec3};

use super::{
    basis_y, nice_floor, palette, v3, Axis, GoalMarker, Highlights, MeshKind, PickShape,
    PickTarget, Pickable, SceneView, ViewMode, FLAG_GRID_FADE, FLAG_OVERLAY, RANK_HELPER,
    RANK_MOVING,
};
use crate::kinematics::{JointKind, Rig};
use crate::render::camera::Up;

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

/// The rig at one pose, as [`SceneView::fill_from_rig`] reads it.
#[derive(Clone, Copy)]
pub(super) struct Posed<'a> {
    pub rig: &'a Rig,
    /// `world_from_joint` per joint.
    pub world: &'a [DAffine3],
    /// Each joint's frame (may be empty, then `world` stands in).
    pub frames: &'a [DMat3],
    /// Joints drawn: those with a world transform.
    pub n: usize,
}

impl Posed<'_> {
    /// Joint `i`'s frame, in which its axis is expressed.
    pub fn frame(&self, i: usize) -> Mat3 {
        self.frames
            .get(i)
            .copied()
            .unwrap_or(self.world[i].matrix3)
            .as_mat3()
    }
}

/// Sizes of things, from the rig's extent and its typical bone.
#[derive(Clone, Copy)]
struct Sizes {
    /// The rig's box (zero when it has none).
    lo: Vec3,
    hi: Vec3,
    /// Diagonal of that box (at least 1e-3).
    extent: f32,
    /// Mean bone length.
    mean_bone: f32,
    /// Joint marker radius.
    r: f32,
}

/// The solid marking a joint of `kind` at `p`, `s` its radius, `frame` the joint's frame.
fn joint_marker(kind: &JointKind, p: Vec3, s: f32, frame: Mat3) -> (MeshKind, Affine3A) {
    let axis_dir = |axis: DVec3| (frame * axis.as_vec3()).normalize_or(Vec3::Y);
    let hint = frame.x_axis;
    // a mimic follower is marked as the pin or prism it is
    match &kind.moves_like() {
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
            Affine3A::from_scale_rotation_translation(Vec3::splat(s), glam::Quat::IDENTITY, p),
        ),
        // (no follower reaches here: moves_like made it a pin or prism)
        JointKind::Fixed | JointKind::Mimic { .. } => (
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
    }
}

impl SceneView {
    /// Rebuilds the scene for `rig` at the pose given by `world` (`world_from_joint` per joint)
    /// and `frames` (each joint's frame `world(parent) · T · R`, in which its axis is
    /// expressed; may be empty, then `world` stands in). `goals` index [`PickTarget::Goal`].
    pub fn fill_from_rig(
        &mut self,
        rig: &Rig,
        world: &[DAffine3],
        frames: &[DMat3],
        selection: &Highlights,
        goals: &[GoalMarker],
    ) {
        self.clear();
        let n = rig.len().min(world.len());
        self.positions.clear();
        self.positions
            .extend(world[..n].iter().map(|w| v3(w.translation)));
        let posed = Posed {
            rig,
            world,
            frames,
            n,
        };
        let size = self.measure(rig, n);
        let r = size.r;

        if self.options.view.shows_skeleton() {
            let flags = if self.options.view == ViewMode::XRay {
                FLAG_OVERLAY
            } else {
                0
            };
            self.push_bones(posed, selection, size, flags);
            self.push_joint_markers(posed, selection, r, flags);
        }

        // The selected joint's axis and limits.
        if self.options.show_limits {
            if let Some(i) = selection.joint.filter(|&i| i < n) {
                let first_line = self.lines.len();
                self.limit_gizmo(rig, world, i, posed.frame(i), r, size.mean_bone);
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
            self.push_goal_handle(k, goal, posed, selection, r, g);
        }

        self.ground(size.lo, size.hi, size.extent);
    }

    /// The rig's box, extent and mean bone, and the joint marker radius (kept in
    /// [`SceneView::marker_radius`]), from the first `n` positions.
    fn measure(&mut self, rig: &Rig, n: usize) -> Sizes {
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
        Sizes {
            lo,
            hi,
            extent,
            mean_bone,
            r,
        }
    }

    /// Bones: an octahedron from each joint to each child, as wide as its length allows.
    fn push_bones(&mut self, posed: Posed<'_>, selection: &Highlights, size: Sizes, flags: u32) {
        let Posed { rig, n, .. } = posed;
        let (r, extent) = (size.r, size.extent);
        for c in 0..n {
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
            let rot = basis_y(dir, posed.frame(p).x_axis);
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
            self.push_mesh(MeshKind::Bone, m, colour, flags);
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
    }

    /// Joint markers, shaped and coloured by kind; the selected one larger, with a ring.
    fn push_joint_markers(&mut self, posed: Posed<'_>, selection: &Highlights, r: f32, flags: u32) {
        let Posed { rig, n, .. } = posed;
        for i in 0..n {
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
            let axis_dir = |axis: DVec3| (posed.frame(i) * axis.as_vec3()).normalize_or(Vec3::Y);
            let (kind, m) = joint_marker(&joint.kind, p, s, posed.frame(i));
            self.push_mesh(kind, m, colour, flags);
            if selected {
                // A white ring across the joint's axis (pin, prism) or its bone.
                let normal = match &joint.kind.moves_like() {
                    JointKind::Revolute { axis, .. } | JointKind::Prismatic { axis, .. } => {
                        axis_dir(*axis)
                    }
                    _ => rig
                        .children(i)
                        .first()
                        .filter(|&&c| c < n)
                        .map_or(Vec3::Y, |&c| (self.positions[c] - p).normalize_or(Vec3::Y)),
                };
                self.push_circle(p, normal, 2.4 * s, palette::SELECTED, 2.0, flags, 40);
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
