//! Joint limits: projecting a pose onto its limits.

use std::f64::consts::TAU;

use glam::{DQuat, DVec3};

use crate::kinematics::{so3, BallLimits, JointKind, Limits, Rig};

/// Brings a revolute angle inside `l`: the same rotation `θ ± 2πk` if one lies inside the
/// limits, else the nearer end.
#[must_use]
pub fn limit_revolute(theta: f64, l: Limits) -> f64 {
    if theta >= l.lo && theta <= l.hi {
        return theta;
    }
    let wrapped = l.lo + (theta - l.lo).rem_euclid(TAU);
    if wrapped <= l.hi {
        return wrapped;
    }
    l.clamp(theta)
}

/// Whether a revolute joint can wrap freely (its range spans a full turn).
#[must_use]
pub fn wraps(l: Limits) -> bool {
    l.hi - l.lo >= TAU
}

/// Projects a ball joint's rotation vector onto its swing cone and twist range.
#[must_use]
pub fn limit_ball(v: DVec3, limits: &BallLimits) -> DVec3 {
    if !limits.is_limited() {
        return v;
    }
    let q = so3::exp(v);
    let (mut swing, mut twist) = so3::swing_twist(q, limits.twist_axis);
    let mut changed = false;
    // A hair of slack keeps the projection idempotent under rounding.
    const SLACK: f64 = 1e-12;
    if let Some(max) = limits.swing {
        let a = so3::angle(swing);
        if a > max + SLACK {
            let axis = so3::log(swing) / a;
            swing = DQuat::from_scaled_axis(axis * max);
            changed = true;
        }
    }
    if let Some(t) = limits.twist {
        if twist < t.lo - SLACK || twist > t.hi + SLACK {
            twist = t.clamp(twist);
            changed = true;
        }
    }
    if !changed {
        return v;
    }
    so3::log(swing * DQuat::from_axis_angle(limits.twist_axis, twist))
}

/// Whether a ball rotation vector respects its limits (with `slack` rad to spare).
#[must_use]
pub fn ball_within(v: DVec3, limits: &BallLimits, slack: f64) -> bool {
    if !limits.is_limited() {
        return true;
    }
    let (swing, twist) = so3::swing_twist(so3::exp(v), limits.twist_axis);
    limits.swing.is_none_or(|m| so3::angle(swing) <= m + slack)
        && limits.twist.is_none_or(|t| t.contains(twist, slack))
}

/// Projects every joint of `q` onto its limits (in place).
pub fn project(rig: &Rig, q: &mut [f64]) {
    for (i, j) in rig.joints().iter().enumerate() {
        let r = rig.dof_range(i);
        match &j.kind {
            JointKind::Revolute {
                limits: Some(l), ..
            } => q[r.start] = limit_revolute(q[r.start], *l),
            JointKind::Prismatic {
                limits: Some(l), ..
            } => q[r.start] = l.clamp(q[r.start]),
            JointKind::Ball { limits } if limits.is_limited() => {
                let v = limit_ball(DVec3::from_slice(&q[r.clone()]), limits);
                q[r].copy_from_slice(&v.to_array());
            }
            JointKind::Ball { .. } | JointKind::Free => {
                // keep rotation vectors on the short side (|v| ≤ π): same rotation
                let s = if matches!(j.kind, JointKind::Free) {
                    r.start + 3
                } else {
                    r.start
                };
                let v = DVec3::from_slice(&q[s..s + 3]);
                if v.length_squared() > std::f64::consts::PI * std::f64::consts::PI {
                    let w = so3::log(so3::exp(v));
                    q[s..s + 3].copy_from_slice(&w.to_array());
                }
            }
            // unlimited pins and prisms; fixed joints and followers own no entry (a follower's
            // own limits are metadata: its leader's govern)
            JointKind::Revolute { limits: None, .. }
            | JointKind::Prismatic { limits: None, .. }
            | JointKind::Fixed
            | JointKind::Mimic { .. } => {}
        }
    }
}

/// Whether `q` respects every limit, with `slack` to spare.
#[must_use]
pub fn within_limits(rig: &Rig, q: &[f64], slack: f64) -> bool {
    rig.joints().iter().enumerate().all(|(i, j)| {
        let r = rig.dof_range(i);
        match &j.kind {
            JointKind::Revolute {
                limits: Some(l), ..
            }
            | JointKind::Prismatic {
                limits: Some(l), ..
            } => l.contains(q[r.start], slack),
            JointKind::Ball { limits } => ball_within(DVec3::from_slice(&q[r]), limits, slack),
            JointKind::Revolute { limits: None, .. }
            | JointKind::Prismatic { limits: None, .. }
            | JointKind::Fixed
            | JointKind::Free
            | JointKind::Mimic { .. } => true,
        }
    })
}

/// A limit a joint sits on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitHit {
    Lower(usize),
    Upper(usize),
    Swing(usize),
    Twist(usize),
}

impl LimitHit {
    /// "elbow's upper limit", "wrist's swing", with the joint named by `name`.
    pub fn described(self, name: impl Fn(usize) -> String) -> String {
        match self {
            Self::Lower(j) => format!("{}'s lower limit", name(j)),
            Self::Upper(j) => format!("{}'s upper limit", name(j)),
            Self::Swing(j) => format!("{}'s swing", name(j)),
            Self::Twist(j) => format!("{}'s twist", name(j)),
        }
    }
}

/// The limits that the joints on goal `g`'s chain sit on at `q` (within a milliradian, or a
/// thousandth of a prism's range), from the effector up: what stops the goal where it is short
/// (an orientation out of reach with its position).
#[must_use]
pub fn in_the_way(rig: &Rig, g: &crate::ik::Goal, q: &[f64]) -> Vec<LimitHit> {
    const SLACK: f64 = 1e-3;
    let mut out = Vec::new();
    let mut j = Some(g.effector).filter(|&e| e < rig.len());
    while let Some(i) = j {
        let r = rig.dof_range(i);
        match &rig.joint(i).kind {
            JointKind::Revolute {
                limits: Some(l), ..
            }
            | JointKind::Prismatic {
                limits: Some(l), ..
            } if !r.is_empty() => {
                let v = q[r.start];
                if v <= l.lo + SLACK {
                    out.push(LimitHit::Lower(i));
                } else if v >= l.hi - SLACK {
                    out.push(LimitHit::Upper(i));
                }
            }
            JointKind::Ball { limits } if limits.is_limited() && !r.is_empty() => {
                let (swing, twist) =
                    so3::swing_twist(so3::exp(DVec3::from_slice(&q[r])), limits.twist_axis);
                if limits.swing.is_some_and(|m| so3::angle(swing) >= m - SLACK) {
                    out.push(LimitHit::Swing(i));
                }
                if limits
                    .twist
                    .is_some_and(|t| twist <= t.lo + SLACK || twist >= t.hi - SLACK)
                {
                    out.push(LimitHit::Twist(i));
                }
            }
            _ => {}
        }
        if Some(i) == g.root {
            break;
        }
        j = rig.joint(i).parent;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    #[test]
    fn revolute_wraps_when_the_same_rotation_fits() {
        let full = Limits { lo: -PI, hi: PI };
        let w = limit_revolute(-PI - 0.25, full);
        assert!((w - (PI - 0.25)).abs() < 1e-12);
        let panda = Limits {
            lo: -2.8973,
            hi: 2.8973,
        };
        assert_eq!(limit_revolute(3.0, panda), 2.8973);
        let off = Limits { lo: 0.0, hi: 5.0 };
        assert!((limit_revolute(-1.5, off) - (TAU - 1.5)).abs() < 1e-12);
        assert_eq!(limit_revolute(-0.5, off), 0.0);
    }

    #[test]
    fn ball_projection_lands_inside_and_is_idempotent() {
        let lim = BallLimits {
            swing: Some(0.6),
            twist: Some(Limits { lo: -0.3, hi: 0.2 }),
            twist_axis: DVec3::new(0.0, 1.0, 0.0),
        };
        let mut rng = SmallRng::seed_from_u64(3);
        for _ in 0..500 {
            let v = DVec3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            );
            let p = limit_ball(v, &lim);
            assert!(ball_within(p, &lim, 1e-9), "{v} -> {p}");
            let pp = limit_ball(p, &lim);
            assert!((pp - p).length() < 1e-9);
            if ball_within(v, &lim, 0.0) {
                assert_eq!(p, v);
            }
        }
    }
}
