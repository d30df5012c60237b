//! The selected joint's gizmo: its axis and limits.

use glam::{DAffine3, Mat3, Vec3};

use super::{palette, Axis, SceneView};
use crate::kinematics::{JointKind, Rig};

impl SceneView {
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
}
