//! The analytic solve of one two-bone chain in world space ([`TwoBone`]): the hinge equation,
//! both elbow solutions, the root aimed at the target and swung towards the pole.

use std::f64::consts::PI;

use glam::{DQuat, DVec3};

use super::{unsupported, wrap, zero_bone, TINY};
use crate::ik::IkError;
use crate::kinematics::KinematicsError;

/// Relative size below which the elbow counts as lying on the root→target line.
const COLLINEAR: f64 = 1e-9;

/// How far inside its range a collinear (stretched or folded) solution is bent to learn which
/// side its elbow is on (rad).
const NUDGE: f64 = 1e-6;

/// Relative distance (of `l1 + l2`) within which [`TwoBoneOutput::reached`] holds.
const REACHED: f64 = 1e-9;

/// `v` normalised, or a [`KinematicsError::BadAxis`] naming `joint`.
fn unit_axis(v: DVec3, joint: &str) -> Result<DVec3, IkError> {
    v.try_normalize().ok_or_else(|| {
        KinematicsError::BadAxis {
            joint: joint.to_string(),
            axis: v.to_array(),
        }
        .into()
    })
}

/// How the root joint of a [`TwoBone`] may turn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RootJoint {
    /// Any rotation about the root position (a shoulder or hip ball joint).
    Ball,
    /// Rotation about one axis through the root position (a pin). Parallel to the hinge, this is
    /// the lecture's planar arm, solved exactly; otherwise the answer is a best effort
    /// ([`TwoBoneOutput::reached`] says whether it got there).
    Pin {
        /// Direction of the pin axis, world space (any nonzero length).
        axis: DVec3,
    },
}

/// Inputs of the analytic two-bone solve. Every field is world space.
///
/// The chain is `root → mid → end`: the upper bone from the root joint to the mid joint (the
/// shoulder → elbow, hip → knee) and the lower bone from the mid joint to the end point (elbow →
/// wrist, knee → ankle). The mid joint is a hinge; the root turns as [`RootJoint`] says.
///
/// # The hinge equation
///
/// With `u = root − mid`, `e = end − mid` and the unit hinge axis `a`, turning the lower bone by
/// `δ` about the hinge gives `|root − end(δ)|² = k − 2ρ cos(δ − φ)`, where `e = e_a + e_p` splits
/// `e` along and across `a`, `k = |u|² + |e|² − 2 u·e_a`, `ρ cos φ = u·e_p` and
/// `ρ sin φ = u·(a × e_p)`. For the lecture's planar arm (hinge perpendicular to both bones) this
/// is the law of cosines, `θ2 = ±acos((p² − l1² − l2²) / (2 l1 l2))`; the general form also
/// handles bones offset along the hinge and hinges that are not perpendicular to the bones. The
/// two solutions are `δ = φ ∓ acos((k − d²) / 2ρ)`; clamping the cosine to `[−1, 1]` is the
/// fully folded / fully stretched closest pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBone {
    /// Position of the root joint, world space; it stays where it is.
    pub root: DVec3,
    /// Position of the mid joint (the hinge), world space.
    pub mid: DVec3,
    /// Position of the end point (what should reach the target), world space.
    pub end: DVec3,
    /// Hinge axis of the mid joint, world space (any nonzero length). A positive mid angle turns
    /// the lower bone right-handedly about it.
    pub hinge: DVec3,
    /// Where the end point should go, world space.
    pub target: DVec3,
    /// A world-space point the mid joint should point toward (ball root); `None` keeps the mid
    /// joint on the side it is on now. Ignored for a pin root.
    pub pole: Option<DVec3>,
    /// How the root may turn.
    pub root_joint: RootJoint,
}

/// One solution of a [`TwoBone`] solve: what to apply, and where the joints end up.
///
/// To pose the chain, turn the lower bone (everything outboard of mid) by `mid_rotation` about
/// `mid`, then the whole chain (everything outboard of root) by `root_rotation` about `root`:
/// a world point `x` of the lower bone goes to
/// `root + root_rotation · (mid − root + mid_rotation · (x − mid))`, a point `x` of the upper bone
/// to `root + root_rotation · (x − root)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneSolution {
    /// Angle (rad) to add at the mid joint, about [`TwoBone::hinge`] (world, right-handed), in
    /// `(−π, π]`.
    pub mid_angle: f64,
    /// `mid_angle` as a world-space rotation about the hinge, applied about the mid position
    /// before `root_rotation`.
    pub mid_rotation: DQuat,
    /// World-space rotation about the root position, applied after `mid_rotation`.
    pub root_rotation: DQuat,
    /// For a pin root, the angle (rad) of `root_rotation` about the pin axis (world,
    /// right-handed); 0 for a ball root.
    pub root_angle: f64,
    /// Position of the mid joint after the solve, world space.
    pub mid: DVec3,
    /// Position of the end point after the solve, world space.
    pub end: DVec3,
}

/// Output of [`TwoBone::solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneOutput {
    /// The two elbow solutions. `[0]` bends the lower bone positively about the hinge relative to
    /// the upper bone (the lecture's `θ2 = +acos(…)`), `[1]` negatively (`θ2 = −acos(…)`). For a
    /// pin root they are mirror images across the root→target line; for a ball root with the
    /// same pole they put the mid joint at the same place, `[1]` with the hinge turned over.
    /// When the target is out of reach both are the stretched (or folded) closest pose.
    pub solutions: [TwoBoneSolution; 2],
    /// Whether the end reaches the target (within `1e-9 · (l1 + l2)`): the target lies within
    /// reach — between the fully folded and fully stretched distance, and for a pin root in the
    /// plane the chain sweeps.
    pub reached: bool,
    /// Distance (world units) from the solved end point to the target: rounding when `reached`,
    /// else the gap from the closest reachable point.
    pub error: f64,
}

/// Derived quantities of a validated [`TwoBone`].
#[derive(Clone, Copy, Debug)]
pub(super) struct Geometry {
    /// Unit hinge axis, world.
    hinge: DVec3,
    /// Unit pin axis of a pin root, world.
    root_axis: Option<DVec3>,
    /// `mid − root`.
    upper: DVec3,
    /// `end − mid`.
    lower: DVec3,
    /// `|root − end(δ)|² = k − 2ρ cos(δ − φ)`.
    k: f64,
    rho: f64,
    phi: f64,
    /// `l1 + l2`.
    scale: f64,
}

impl Geometry {
    /// Whether the hinge can change the root–end distance at all.
    fn bends(&self) -> bool {
        self.rho > TINY * self.upper.length() * self.lower.length()
    }

    /// `end − root` after turning the lower bone by `delta` about the hinge.
    fn end_at(&self, delta: f64) -> DVec3 {
        self.upper + DQuat::from_axis_angle(self.hinge, delta) * self.lower
    }
}

impl TwoBone {
    /// Checks the inputs: every position finite, the hinge (and a pin root's axis) nonzero and
    /// finite, both bones of nonzero length.
    pub fn validate(&self) -> Result<(), IkError> {
        for (joint, p) in [("root", self.root), ("mid", self.mid), ("end", self.end)] {
            if !p.is_finite() {
                return Err(KinematicsError::NonFinite {
                    joint: joint.to_string(),
                    what: "position",
                }
                .into());
            }
        }
        if !self.target.is_finite() || self.pole.is_some_and(|p| !p.is_finite()) {
            return Err(IkError::NonFiniteGoal(0));
        }
        unit_axis(self.hinge, "mid")?;
        if let RootJoint::Pin { axis } = self.root_joint {
            unit_axis(axis, "root")?;
        }
        let l1 = (self.mid - self.root).length();
        let l2 = (self.end - self.mid).length();
        match zero_bone(l1, l2) {
            Some(1) => Err(unsupported("the upper bone (root → mid) has zero length")),
            Some(_) => Err(unsupported("the lower bone (mid → end) has zero length")),
            None => Ok(()),
        }
    }

    /// Both solutions (see [`TwoBoneOutput`]), after [`TwoBone::validate`].
    pub fn solve(&self) -> Result<TwoBoneOutput, IkError> {
        self.validate()?;
        let g = self.geometry();
        let [d0, d1] = self.mid_angles(&g);
        let solutions = [self.solution(&g, d0, -1.0), self.solution(&g, d1, 1.0)];
        let error = solutions
            .iter()
            .map(|s| (s.end - self.target).length())
            .fold(0.0, f64::max);
        Ok(TwoBoneOutput {
            solutions,
            reached: error <= REACHED * g.scale,
            error,
        })
    }

    /// The derived geometry; the inputs must be valid.
    pub(super) fn geometry(&self) -> Geometry {
        let hinge = self.hinge.normalize();
        let upper = self.mid - self.root;
        let lower = self.end - self.mid;
        let u = -upper;
        let e_axial = hinge * hinge.dot(lower);
        let e_across = lower - e_axial;
        let (ca, cb) = (u.dot(e_across), u.dot(hinge.cross(e_across)));
        Geometry {
            hinge,
            root_axis: match self.root_joint {
                RootJoint::Ball => None,
                RootJoint::Pin { axis } => Some(axis.normalize()),
            },
            upper,
            lower,
            k: lower.length_squared() + upper.length_squared() - 2.0 * u.dot(e_axial),
            rho: ca.hypot(cb),
            phi: cb.atan2(ca),
            scale: upper.length() + lower.length(),
        }
    }

    /// The root–end distance² to aim for: to the target for a ball root; for a pin root the one
    /// that matches the target's distance from the pin axis (the chain's height along the axis
    /// does not change in the planar case).
    fn wanted_distance2(&self, g: &Geometry) -> f64 {
        let w = self.target - self.root;
        match g.root_axis {
            None => w.length_squared(),
            Some(axis) => {
                let h = axis.dot(g.upper + g.lower);
                let wa = axis.dot(w);
                (w.length_squared() - wa * wa).max(0.0) + h * h
            }
        }
    }

    /// The two mid angles `φ ∓ acos(…)` (equal when out of reach; 0 when the hinge cannot bend
    /// the chain).
    pub(super) fn mid_angles(&self, g: &Geometry) -> [f64; 2] {
        if !g.bends() {
            return [0.0, 0.0];
        }
        let c = ((g.k - self.wanted_distance2(g)) / (2.0 * g.rho)).clamp(-1.0, 1.0);
        let alpha = c.acos();
        [wrap(g.phi - alpha), wrap(g.phi + alpha)]
    }

    /// The pose for mid angle `delta`: the root aimed at the target. `branch` (−1 for solution
    /// 0, +1 for solution 1) tells which side the elbow is on when the chain is collinear.
    pub(super) fn solution(&self, g: &Geometry, delta: f64, branch: f64) -> TwoBoneSolution {
        let (root_rotation, root_angle) = match g.root_axis {
            Some(axis) => self.aim_pin(g, axis, delta),
            None => (self.aim_ball(g, delta, branch), 0.0),
        };
        let mid_rotation = DQuat::from_axis_angle(g.hinge, delta);
        TwoBoneSolution {
            mid_angle: delta,
            mid_rotation,
            root_rotation,
            root_angle,
            mid: self.root + root_rotation * g.upper,
            end: self.root + root_rotation * g.end_at(delta),
        }
    }

    /// The pin angle that turns the end (after the mid angle) toward the target about `axis`.
    fn aim_pin(&self, g: &Geometry, axis: DVec3, delta: f64) -> (DQuat, f64) {
        let across = |v: DVec3| v - axis * axis.dot(v);
        let v = across(g.end_at(delta));
        let w = across(self.target - self.root);
        let tiny = TINY * g.scale;
        if v.length() <= tiny || w.length() <= tiny {
            return (DQuat::IDENTITY, 0.0);
        }
        let angle = axis.dot(v.cross(w)).atan2(v.dot(w));
        (DQuat::from_axis_angle(axis, angle), angle)
    }

    /// The ball rotation that points the end (after the mid angle) at the target and swings the
    /// mid joint toward the pole.
    fn aim_ball(&self, g: &Geometry, delta: f64, branch: f64) -> DQuat {
        let w = self.target - self.root;
        let v = g.end_at(delta);
        let tiny = TINY * g.scale;
        if w.length() <= tiny || v.length() <= tiny {
            // no direction to aim along (target at the root, or the end folded onto it)
            return DQuat::IDENTITY;
        }
        let t = w.normalize();
        let aim = DQuat::from_rotation_arc(v.normalize(), t);
        let across = |x: DVec3| x - t * t.dot(x);
        let l1 = g.upper.length();
        let mut side = across(aim * g.upper);
        if side.length() <= COLLINEAR * l1 && g.bends() {
            // Stretched or folded flat: the elbow's side is the one this solution takes just
            // inside its range, so the hinge does not flip as the target crosses the reach.
            let s = wrap(delta - g.phi);
            let sign = if s != 0.0 && s.abs() < PI {
                s.signum()
            } else {
                branch
            };
            let nudged = g.phi + sign * s.abs().clamp(NUDGE, PI - NUDGE);
            let vn = g.end_at(nudged);
            if vn.length() > tiny {
                side = across(DQuat::from_rotation_arc(vn.normalize(), t) * g.upper);
            }
        }
        if side.length() <= COLLINEAR * l1 {
            return aim;
        }
        let pole_side = |p: DVec3| {
            let p = p - self.root;
            let a = across(p);
            (a.length() > COLLINEAR * p.length().max(g.scale)).then_some(a)
        };
        let Some(pole) = self
            .pole
            .and_then(pole_side)
            .or_else(|| pole_side(self.mid))
        else {
            return aim;
        };
        let swing = t.dot(side.cross(pole)).atan2(side.dot(pole));
        DQuat::from_axis_angle(t, swing) * aim
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::test_kit::unsupported_reason;
    use crate::ik::two_bone::NAME;

    #[test]
    fn core_solutions_apply_as_documented() {
        let tb = TwoBone {
            root: DVec3::new(0.1, 1.0, -0.2),
            mid: DVec3::new(0.3, 0.7, -0.1),
            end: DVec3::new(0.5, 0.5, 0.2),
            hinge: DVec3::new(0.2, 1.0, -0.4),
            target: DVec3::new(-0.1, 0.6, 0.1),
            pole: Some(DVec3::new(0.0, 1.0, 2.0)),
            root_joint: RootJoint::Ball,
        };
        let out = tb.solve().unwrap();
        assert!(out.reached, "{out:?}");
        for s in out.solutions {
            let lower = |x: DVec3| {
                tb.root + s.root_rotation * (tb.mid - tb.root + s.mid_rotation * (x - tb.mid))
            };
            assert!((lower(tb.end) - tb.target).length() < 1e-12);
            assert!((lower(tb.end) - s.end).length() < 1e-12);
            assert!((tb.root + s.root_rotation * (tb.mid - tb.root) - s.mid).length() < 1e-12);
            // bone lengths kept
            assert!(((s.mid - tb.root).length() - (tb.mid - tb.root).length()).abs() < 1e-12);
            assert!(((s.end - s.mid).length() - (tb.end - tb.mid).length()).abs() < 1e-12);
        }
        // validate: non-finite, zero hinge, zero bones
        let bad = TwoBone {
            mid: DVec3::new(f64::NAN, 0.0, 0.0),
            ..tb
        };
        assert!(matches!(
            bad.solve(),
            Err(IkError::Pose(KinematicsError::NonFinite { .. }))
        ));
        let bad = TwoBone {
            target: DVec3::INFINITY,
            ..tb
        };
        assert_eq!(bad.validate(), Err(IkError::NonFiniteGoal(0)));
        let bad = TwoBone {
            hinge: DVec3::ZERO,
            ..tb
        };
        assert!(matches!(
            bad.validate(),
            Err(IkError::Pose(KinematicsError::BadAxis { .. }))
        ));
        let bad = TwoBone { mid: tb.root, ..tb };
        assert!(unsupported_reason(NAME, bad.validate().unwrap_err()).contains("upper bone"));
        let bad = TwoBone { end: tb.mid, ..tb };
        assert!(unsupported_reason(NAME, bad.validate().unwrap_err()).contains("lower bone"));
    }
}
