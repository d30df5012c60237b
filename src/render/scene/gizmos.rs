//! Gizmos: the goal handles (sphere, axis arrows, rotation rings, the link to the effector)
//! and the selected joint's axis and limits.

use glam::{Affine3A, DAffine3, DQuat, Mat3, Vec3};

use super::bones::Posed;
use super::{
    basis_y, palette, v3, Axis, GoalMarker, Highlights, MeshKind, PickShape, PickTarget, Pickable,
    SceneView, FLAG_OVERLAY,
};
use crate::kinematics::{BallLimits, JointKind, Limits, Rig};

/// How far a goal's axis arrows reach from its centre, in sphere radii.
const GOAL_ARROW_TIP: f32 = 5.0;

/// Where a joint's limit gizmo is drawn, and how large.
#[derive(Clone, Copy)]
struct GizmoAt {
    /// The joint's position (world).
    p: Vec3,
    /// The joint's frame, in which its axis is expressed.
    frame: Mat3,
    /// Radius of the gizmo's arcs, cones and ranges.
    big: f32,
    /// Joint marker radius.
    r: f32,
    /// From the joint to its first child at the current pose, if it has one.
    current_dir: Option<Vec3>,
}

impl SceneView {
    /// Goal `k`'s handle: a ring around its effector and a dashed link to it, the sphere, the
    /// three axis arrows and (a pose goal that can turn) its rotation rings, in the overlay
    /// layer; `r` is the joint marker radius and `g` the sphere's.
    pub(super) fn push_goal_handle(
        &mut self,
        k: usize,
        goal: &GoalMarker,
        posed: Posed<'_>,
        selection: &Highlights,
        r: f32,
        g: f32,
    ) {
        let gp = v3(goal.position);
        if !gp.is_finite() {
            return;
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
        if goal.effector < posed.n {
            let e = v3(posed.world[goal.effector].transform_point3(goal.point));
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
        self.push_goal_arrows(k, gp, g, selection);
        if let Some(o) = goal.rings {
            self.push_goal_rings(k, gp, o, g, selection);
        }
        self.grow_bounds(gp, GOAL_ARROW_TIP * g);
    }

    /// The arrows of the goal handle at `gp` (sphere radius `g`): drag along a world axis.
    fn push_goal_arrows(&mut self, k: usize, gp: Vec3, g: f32, selection: &Highlights) {
        let (shaft_end, tip) = (3.6 * g, GOAL_ARROW_TIP * g);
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
    }

    /// The rotation rings of the goal handle at `gp` (sphere radius `g`) for a goal turned
    /// to `o`: one about each of its axes and one facing the viewer.
    fn push_goal_rings(&mut self, k: usize, gp: Vec3, o: DQuat, g: f32, selection: &Highlights) {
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

    /// Axis and limits of joint `i`: arc (pin), swing cone (ball), range (prism), frame triad
    /// (fixed, free).
    pub(super) fn limit_gizmo(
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
        let place = GizmoAt {
            p,
            frame,
            big,
            r,
            current_dir,
        };
        // a mimic follower is drawn as the pin or prism it is
        match &joint.kind.moves_like() {
            JointKind::Revolute { axis, limits } => {
                self.pin_gizmo(place, axis.as_vec3(), limits.as_ref(), rest_dir);
            }
            JointKind::Prismatic { axis, limits } => {
                let base = match joint.parent.filter(|&q| q < world.len()) {
                    Some(q) => world[q].transform_point3(joint.rest.translation),
                    None => joint.rest.translation,
                }
                .as_vec3();
                self.prism_gizmo(place, axis.as_vec3(), limits.as_ref(), base);
            }
            JointKind::Ball { limits } => self.ball_gizmo(place, limits),
            JointKind::Fixed | JointKind::Free | JointKind::Mimic { .. } => {
                let m = world[i].matrix3.as_mat3();
                for (col, axis) in [m.x_axis, m.y_axis, m.z_axis].into_iter().zip(Axis::ALL) {
                    let d = col.normalize_or(axis.unit());
                    self.push_line(p, p + d * (0.8 * big), axis.colour(), 2.0, 0);
                }
            }
        }
    }

    /// A pin's axis, its limit arc and fan (a full circle when unlimited) and the bone's
    /// current direction; `rest_dir` is the bone's rest direction (the arc's zero).
    fn pin_gizmo(&mut self, place: GizmoAt, axis: Vec3, limits: Option<&Limits>, rest_dir: Vec3) {
        let GizmoAt {
            p,
            frame,
            big,
            current_dir,
            ..
        } = place;
        let a = (frame * axis).normalize_or(Vec3::Y);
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
                let steps = (((t1 - t0).abs() / 4f32.to_radians()).ceil() as usize).clamp(6, 90);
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

    /// A prism's range along its axis from `base` (its rest place), with end ticks (dashed
    /// both ways when unlimited), and a cross at the joint.
    fn prism_gizmo(&mut self, place: GizmoAt, axis: Vec3, limits: Option<&Limits>, base: Vec3) {
        let GizmoAt {
            p, frame, big, r, ..
        } = place;
        let step = frame * axis;
        let a = step.normalize_or(Vec3::Y);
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

    /// A ball's twist axis, its swing cone (three faint circles when the swing is free), its
    /// twist range and the bone's current direction.
    fn ball_gizmo(&mut self, place: GizmoAt, limits: &BallLimits) {
        let GizmoAt {
            p,
            frame,
            big,
            current_dir,
            ..
        } = place;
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
}
