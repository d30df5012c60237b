//! The per-joint fits that CCD and FABRIK share: which joints move ([`MovingJoint`], with its
//! [`Motion`]), the weighted correspondences a joint update fits ([`Fit`]), the best change of
//! one joint for them ([`propose`]: the closed-form pin angle, the least-squares prism travel,
//! Wahba's rotation for a ball, Kabsch's rigid fit for a free joint — the formulas are in the
//! module docs of [`super::ccd`]), that change applied within the joint's limits ([`Delta`]),
//! and the rigid motion it gives everything below the joint ([`world_motion`]).

use glam::{DMat3, DVec3};
use nalgebra::Matrix3;

use super::frame_rotation::{frame_similar, proper_rotation};
use super::goal::Goal;
use super::limits::{limit_ball, limit_revolute, wraps};
use super::solver::Problem;
use crate::kinematics::fk::axis_rotation;
use crate::kinematics::{so3, BallLimits, JointKind, Limits, Rig};

/// Relative pull of best-fit rotations towards the identity (see the module docs).
const ROTATION_REG: f64 = 1e-7;

/// A pin turns only when its fit has a lever, `|(A, B)| > LEVER_EPS · Σω|a||b|`: when every
/// point lies (to rounding) on its axis, `A` and `B` are noise, and so would be the angle.
const LEVER_EPS: f64 = 1e-10;

/// What the cached per-problem data of CCD and FABRIK depends on: the rig, which joints the
/// goals name (and whether they carry an orientation), and which joints are locked.
#[derive(Debug, Default)]
pub(super) struct Layout {
    rig_id: u64,
    pub(super) effectors: Vec<usize>,
    orientation: Vec<bool>,
    roots: Vec<Option<usize>>,
    points: Vec<DVec3>,
    locked: Vec<bool>,
}

impl Layout {
    pub(super) fn new(problem: &Problem) -> Self {
        Self {
            rig_id: problem.rig.id(),
            effectors: problem.goals.iter().map(|g| g.effector).collect(),
            orientation: problem
                .goals
                .iter()
                .map(|g| g.orientation.is_some())
                .collect(),
            roots: problem.goals.iter().map(|g| g.root).collect(),
            points: problem.goals.iter().map(|g| g.point).collect(),
            locked: (0..problem.rig.len())
                .map(|j| problem.is_locked(j))
                .collect(),
        }
    }

    pub(super) fn matches(&self, problem: &Problem) -> bool {
        self.rig_id == problem.rig.id()
            && self.effectors.len() == problem.goals.len()
            && problem
                .goals
                .iter()
                .zip(self.effectors.iter().zip(&self.orientation))
                .all(|(g, (&e, &o))| g.effector == e && g.orientation.is_some() == o)
            && problem
                .goals
                .iter()
                .map(|g| g.root)
                .eq(self.roots.iter().copied())
            && problem
                .goals
                .iter()
                .map(|g| g.point)
                .eq(self.points.iter().copied())
            && self.locked.len() == problem.rig.len()
            && (0..self.locked.len()).all(|j| self.locked[j] == problem.is_locked(j))
    }
}

/// Joints the goals depend on (every effector and its ancestors), increasing: an
/// ancestor-closed list for [`forward_subset`](crate::kinematics::fk::forward_subset).
pub(super) fn effector_ancestors(rig: &Rig, goals: &[Goal]) -> Vec<usize> {
    let mut mark = vec![false; rig.len()];
    for g in goals {
        let mut j = Some(g.effector);
        while let Some(i) = j {
            if mark[i] {
                break;
            }
            mark[i] = true;
            j = rig.joint(i).parent;
        }
    }
    (0..rig.len()).filter(|&i| mark[i]).collect()
}

/// What a joint can do, with its limits.
#[derive(Clone, Copy, Debug)]
pub(super) enum Motion {
    Pin { axis: DVec3, limits: Option<Limits> },
    Prism { axis: DVec3, limits: Option<Limits> },
    Ball { limits: Option<BallLimits> },
    Free,
}

impl Motion {
    /// The motion of a joint kind (`None` for fixed joints).
    pub(super) fn of(kind: &JointKind) -> Option<Motion> {
        match kind {
            JointKind::Fixed => None,
            JointKind::Revolute { axis, limits } => Some(Motion::Pin {
                axis: *axis,
                limits: *limits,
            }),
            JointKind::Prismatic { axis, limits } => Some(Motion::Prism {
                axis: *axis,
                limits: *limits,
            }),
            JointKind::Ball { limits } => Some(Motion::Ball {
                limits: limits.is_limited().then_some(*limits),
            }),
            JointKind::Free => Some(Motion::Free),
            // a follower owns no entry to move (CCD and FABRIK refuse chains with one)
            JointKind::Mimic { .. } => None,
        }
    }
}

/// A movable, unlocked joint an effector depends on.
#[derive(Clone, Copy, Debug)]
pub(super) struct MovingJoint {
    pub(super) joint: usize,
    /// First pose entry of the joint.
    pub(super) dof: usize,
    pub(super) motion: Motion,
    /// Similarity of the joint frame (see [`frame_similar`]).
    pub(super) similar: Option<(f64, f64)>,
}

impl MovingJoint {
    /// The entry for joint `j`, or `None` when it is fixed or locked.
    pub(super) fn new(problem: &Problem, j: usize) -> Option<Self> {
        if problem.is_locked(j) {
            return None;
        }
        let rig = problem.rig;
        Motion::of(&rig.joint(j).kind).map(|motion| Self {
            joint: j,
            dof: rig.dof_range(j).start,
            motion,
            similar: frame_similar(rig, j),
        })
    }

    /// Number of pose entries.
    pub(super) fn len(&self) -> usize {
        match self.motion {
            Motion::Pin { .. } | Motion::Prism { .. } => 1,
            Motion::Ball { .. } => 3,
            Motion::Free => 6,
        }
    }
}

/// Weighted correspondences for one joint update, relative to the joint origin: points (moved
/// by the joint's rotation and translation) and directions (rotation only).
#[derive(Clone, Copy, Debug)]
pub(super) struct Fit {
    /// `Σ ω b aᵀ` over points and directions.
    m: DMat3,
    /// `Σ ω |a| |b|`: the scale of `m`.
    scale: f64,
    /// `Σ ω` over the points.
    w: f64,
    /// `Σ ω a` and `Σ ω b` over the points.
    sa: DVec3,
    sb: DVec3,
}

/// `b aᵀ`.
#[inline]
pub(super) fn outer(b: DVec3, a: DVec3) -> DMat3 {
    DMat3::from_cols(b * a.x, b * a.y, b * a.z)
}

impl Default for Fit {
    /// No correspondences (note `DMat3::default()` is the identity, not zero).
    fn default() -> Self {
        Self {
            m: DMat3::ZERO,
            scale: 0.0,
            w: 0.0,
            sa: DVec3::ZERO,
            sb: DVec3::ZERO,
        }
    }
}

impl Fit {
    /// A fit from its sums: `m = Σω b aᵀ`, `w = Σω`, `sa = Σω a`, `sb = Σω b` (points only).
    pub(super) fn from_sums(m: DMat3, w: f64, sa: DVec3, sb: DVec3) -> Self {
        let scale = m.to_cols_array().iter().map(|v| v * v).sum::<f64>().sqrt();
        Self {
            m,
            scale,
            w,
            sa,
            sb,
        }
    }

    /// `(Σω b aᵀ, Σω, Σω a, Σω b)`.
    #[cfg(test)]
    pub(super) fn sums(&self) -> (DMat3, f64, DVec3, DVec3) {
        (self.m, self.w, self.sa, self.sb)
    }

    /// Point `a` (relative to the joint origin) should go to `b`.
    #[inline]
    pub(super) fn point(&mut self, a: DVec3, b: DVec3, w: f64) {
        self.m += outer(b * w, a);
        self.scale += w * (a.length_squared() * b.length_squared()).sqrt();
        self.w += w;
        self.sa += a * w;
        self.sb += b * w;
    }

    /// Direction `a` should turn into `b`.
    #[inline]
    pub(super) fn direction(&mut self, a: DVec3, b: DVec3, w: f64) {
        self.m += outer(b * w, a);
        self.scale += w * (a.length_squared() * b.length_squared()).sqrt();
    }
}

/// The proper rotation `W` maximising `⟨m, W⟩` (Wahba's problem), with `m` regularised by
/// `ROTATION_REG · scale · I`; `None` when there is nothing to fit.
fn best_rotation(m: DMat3, scale: f64) -> Option<DMat3> {
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let r = m + DMat3::IDENTITY * (ROTATION_REG * scale);
    let a = Matrix3::from_column_slice(&r.to_cols_array());
    let svd = a.try_svd_unordered(true, true, 1e-15, 200)?;
    let (u, vt) = (svd.u?, svd.v_t?);
    let s = svd.singular_values;
    let mut d = nalgebra::Vector3::new(1.0, 1.0, 1.0);
    if u.determinant() * vt.determinant() < 0.0 {
        // the closest proper rotation flips the weakest direction
        let k = (0..3).min_by(|&i, &j| s[i].total_cmp(&s[j])).unwrap_or(2);
        d[k] = -1.0;
    }
    let w = u * Matrix3::from_diagonal(&d) * vt;
    let out = DMat3::from_cols_slice(w.as_slice());
    out.is_finite().then_some(out)
}

/// A proposed change of one joint, in joint terms (scaled by `t` in [`Delta::apply`]).
#[derive(Clone, Copy, Debug)]
pub(super) enum Delta {
    /// Angle change; `wrap`: bring the result into the limits by ±2π; `unit`: the
    /// unconstrained optimum δ* with its cosine and sine.
    Pin {
        delta: f64,
        wrap: bool,
        unit: (f64, f64, f64),
    },
    Prism(f64),
    /// Rotation vector in the joint frame, applied as `exp(v) ← exp(δ)·exp(v)`.
    Ball(DVec3),
    Free {
        rotation: DVec3,
        translation: DVec3,
    },
}

impl Delta {
    /// The joint's values moved by `t ·` this change, inside the limits, into `out`.
    pub(super) fn apply(&self, motion: &Motion, old: &[f64], t: f64, out: &mut [f64]) {
        match (*self, motion) {
            (Delta::Pin { delta, wrap, .. }, Motion::Pin { limits, .. }) => {
                let v = old[0] + t * delta;
                out[0] = match limits {
                    Some(l) if wrap => limit_revolute(v, *l),
                    Some(l) => l.clamp(v),
                    None => v,
                };
            }
            (Delta::Prism(d), Motion::Prism { limits, .. }) => {
                let v = old[0] + t * d;
                out[0] = limits.map_or(v, |l| l.clamp(v));
            }
            (Delta::Ball(r), Motion::Ball { limits }) => {
                let v = DVec3::new(old[0], old[1], old[2]);
                let mut w = so3::log(so3::exp(r * t) * so3::exp(v));
                if let Some(l) = limits {
                    w = limit_ball(w, l);
                }
                out[..3].copy_from_slice(&w.to_array());
            }
            (
                Delta::Free {
                    rotation,
                    translation,
                },
                Motion::Free,
            ) => {
                for k in 0..3 {
                    out[k] = old[k] + t * translation[k];
                }
                let v = DVec3::new(old[3], old[4], old[5]);
                let w = so3::log(so3::exp(rotation * t) * so3::exp(v));
                out[3..6].copy_from_slice(&w.to_array());
            }
            _ => out.copy_from_slice(old),
        }
    }
}

/// A joint's frame: the linear part `f` of `world(parent) · T · R`, in which its axes are
/// expressed, and the proper rotation of `f`.
#[derive(Clone, Copy, Debug)]
pub(super) struct JointFrame {
    f: DMat3,
    rot: DMat3,
    /// `σ / s` when `f = s σ rot` (a similarity), `None` otherwise.
    similar: Option<f64>,
}

impl JointFrame {
    pub(super) fn new(f: DMat3, similar: Option<(f64, f64)>) -> Self {
        Self {
            f,
            rot: proper_rotation(f, similar),
            similar: similar.map(|(scale, sign)| sign / scale),
        }
    }

    /// The world map `f J f⁻¹` of a linear map `J` of the joint frame.
    fn conjugate(&self, j: DMat3) -> DMat3 {
        match self.similar {
            Some(_) => self.rot * j * self.rot.transpose(),
            None => self.f * j * self.f.inverse(),
        }
    }

    /// `f⁻¹ v`: a world vector in joint-frame coordinates.
    fn joint_coords(&self, v: DVec3) -> DVec3 {
        match self.similar {
            Some(k) => self.rot.transpose() * v * k,
            None => self.f.inverse() * v,
        }
    }
}

/// The best change of `joint` for the correspondences in `fit`, from its current values `qj`.
pub(super) fn propose(
    joint: &MovingJoint,
    fit: &Fit,
    qj: &[f64],
    frame: &JointFrame,
) -> Option<Delta> {
    match joint.motion {
        Motion::Pin { axis, limits } => {
            let u = (frame.rot * axis).normalize_or_zero();
            let m = &fit.m;
            let a = m.x_axis.x + m.y_axis.y + m.z_axis.z - u.dot(*m * u);
            // ⟨[u]×, M⟩ = Σ_ij [u]×_ij M_ij
            let b = u.x * (m.y_axis.z - m.z_axis.y)
                + u.y * (m.z_axis.x - m.x_axis.z)
                + u.z * (m.x_axis.y - m.y_axis.x);
            let r = a.hypot(b);
            // The joint turns the points only by their distance from its axis: with none worth
            // the name (all on the axis), A and B are rounding noise, and so would be δ*.
            if !(r.is_finite() && r > LEVER_EPS * fit.scale) {
                return None;
            }
            let dstar = b.atan2(a);
            let unit = (dstar, a / r, b / r);
            let theta = qj[0];
            let (delta, wrap) = match limits {
                None => (dstar, false),
                Some(l) if wraps(l) => (dstar, true),
                Some(l) => (best_pin_angle(theta, dstar, a, b, l) - theta, false),
            };
            Some(Delta::Pin { delta, wrap, unit })
        }
        Motion::Prism { axis, limits } => {
            let t = frame.f * axis;
            let den = fit.w * t.length_squared();
            if !(den > 0.0 && den.is_finite()) {
                return None;
            }
            let d = t.dot(fit.sb - fit.sa) / den;
            let want = qj[0] + d;
            let got = limits.map_or(want, |l| l.clamp(want));
            Some(Delta::Prism(got - qj[0]))
        }
        Motion::Ball { .. } => {
            let w = best_rotation(fit.m, fit.scale)?;
            let r = frame.rot.transpose() * so3::log_mat(w);
            r.is_finite().then_some(Delta::Ball(r))
        }
        Motion::Free => {
            if fit.w <= 0.0 || !fit.w.is_finite() {
                return None;
            }
            let (ca, cb) = (fit.sa / fit.w, fit.sb / fit.w);
            // centred: Σ ω (b − b̄)(a − ā)ᵀ = Σ ω b aᵀ − (Σω b)(Σω a)ᵀ / Σω
            let m = fit.m - outer(fit.sb, ca);
            let w = best_rotation(m, fit.scale).unwrap_or(DMat3::IDENTITY);
            let d = cb - w * ca;
            let rotation = frame.rot.transpose() * so3::log_mat(w);
            let translation = frame.joint_coords(d);
            (rotation.is_finite() && translation.is_finite()).then_some(Delta::Free {
                rotation,
                translation,
            })
        }
    }
}

/// The angle in `l` (a range shorter than a full turn) maximising `A cos(x − θ) + B sin(x − θ)`,
/// whose unconstrained optimum is `θ + δ*`.
fn best_pin_angle(theta: f64, dstar: f64, a: f64, b: f64, l: Limits) -> f64 {
    let want = theta + dstar;
    if want >= l.lo && want <= l.hi {
        return want;
    }
    let wrapped = l.lo + (want - l.lo).rem_euclid(std::f64::consts::TAU);
    if wrapped <= l.hi {
        return wrapped;
    }
    let value = |x: f64| {
        let d = x - theta;
        a * d.cos() + b * d.sin()
    };
    if value(l.lo) >= value(l.hi) {
        l.lo
    } else {
        l.hi
    }
}

/// The world motion `x ↦ o + M (x − o) + d` of everything below a joint whose values change
/// from `old` to `new` (`o` its origin before the change).
pub(super) fn world_motion(
    joint: &MovingJoint,
    delta: &Delta,
    old: &[f64],
    new: &[f64],
    frame: &JointFrame,
) -> (DMat3, DVec3) {
    let rot = |o: &[f64], n: &[f64]| {
        let vo = DVec3::new(o[0], o[1], o[2]);
        let vn = DVec3::new(n[0], n[1], n[2]);
        frame.conjugate(DMat3::from_quat(so3::exp(vn) * so3::exp(vo).inverse()))
    };
    match joint.motion {
        Motion::Pin { axis, .. } => {
            let angle = new[0] - old[0];
            let m = match (frame.similar, delta) {
                (Some(_), Delta::Pin { unit, .. }) => {
                    let u = (frame.rot * axis).normalize();
                    let (dstar, c, s) = *unit;
                    // the optimum itself (also after a wrap by 2π): no trigonometry needed
                    let off = angle - dstar;
                    let turns = (off / std::f64::consts::TAU).round();
                    if (off - turns * std::f64::consts::TAU).abs() < 1e-12 {
                        rodrigues(u, c, s)
                    } else {
                        axis_rotation(u, angle)
                    }
                }
                (Some(_), _) => axis_rotation((frame.rot * axis).normalize(), angle),
                (None, _) => frame.conjugate(axis_rotation(axis, angle)),
            };
            (m, DVec3::ZERO)
        }
        Motion::Prism { axis, .. } => (DMat3::IDENTITY, frame.f * (axis * (new[0] - old[0]))),
        Motion::Ball { .. } => (rot(old, new), DVec3::ZERO),
        Motion::Free => {
            let dt = DVec3::new(new[0] - old[0], new[1] - old[1], new[2] - old[2]);
            (rot(&old[3..6], &new[3..6]), frame.f * dt)
        }
    }
}

/// Rotation about the unit `u` by the angle with cosine `c` and sine `s`.
#[inline]
fn rodrigues(u: DVec3, c: f64, s: f64) -> DMat3 {
    let k = 1.0 - c;
    DMat3::from_cols(
        DVec3::new(
            c + k * u.x * u.x,
            k * u.x * u.y + s * u.z,
            k * u.x * u.z - s * u.y,
        ),
        DVec3::new(
            k * u.x * u.y - s * u.z,
            c + k * u.y * u.y,
            k * u.y * u.z + s * u.x,
        ),
        DVec3::new(
            k * u.x * u.z + s * u.y,
            k * u.y * u.z - s * u.x,
            c + k * u.z * u.z,
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::test_kit::unit;
    use crate::kinematics::{Joint, Trs};
    use glam::DQuat;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    #[test]
    fn best_rotation_recovers_a_rotation() {
        let mut rng = SmallRng::seed_from_u64(1);
        for _ in 0..200 {
            let r = DMat3::from_quat(DQuat::from_scaled_axis(unit(&mut rng) * 3.0));
            let mut fit = Fit::default();
            for _ in 0..rng.random_range(3..6) {
                let a = unit(&mut rng) * rng.random_range(0.1..2.0);
                fit.point(a, r * a, rng.random_range(0.5..2.0));
            }
            // (the pull towards the identity biases it by ~1e-7 relative)
            let w = best_rotation(fit.m, fit.scale).expect("a fit");
            assert!(
                (w - r).to_cols_array().iter().all(|v| v.abs() < 1e-4),
                "{w} vs {r}"
            );
            assert!((w.determinant() - 1.0).abs() < 1e-12);
        }
        // one point: the shortest arc (no twist about the line)
        let mut fit = Fit::default();
        fit.point(DVec3::X, DVec3::Y, 1.0);
        let w = best_rotation(fit.m, fit.scale).expect("a fit");
        let want = DMat3::from_quat(DQuat::from_rotation_arc(DVec3::X, DVec3::Y));
        assert!((w - want).to_cols_array().iter().all(|v| v.abs() < 1e-5));
        assert!(best_rotation(DMat3::ZERO, 0.0).is_none());
    }

    /// The closed-form pin angle is the minimum of the cost over a fine grid, limits included.
    #[test]
    fn pin_optimum_matches_a_grid_search() {
        let mut rng = SmallRng::seed_from_u64(2);
        for trial in 0..100 {
            let axis = unit(&mut rng);
            let limits = (trial % 2 == 0).then(|| Limits {
                lo: rng.random_range(-2.0..0.0),
                hi: rng.random_range(0.0..2.0),
            });
            let rig = Rig::new(vec![Joint::new(
                "pin",
                None,
                Trs::IDENTITY,
                JointKind::Revolute { axis, limits },
            )])
            .expect("valid");
            let mj = MovingJoint::new(&Problem::new(&rig, &[]), 0).expect("a pin");
            let frame = JointFrame::new(DMat3::IDENTITY, Some((1.0, 1.0)));
            let pairs: Vec<(DVec3, DVec3, f64)> = (0..rng.random_range(1..4))
                .map(|_| {
                    (
                        unit(&mut rng),
                        unit(&mut rng) * rng.random_range(0.2..1.5),
                        rng.random_range(0.5..2.0),
                    )
                })
                .collect();
            let mut fit = Fit::default();
            for &(a, b, w) in &pairs {
                fit.point(a, b, w);
            }
            let theta = limits.map_or(0.3, |l| l.clamp(0.3));
            let cost = |x: f64| -> f64 {
                let r = axis_rotation(axis, x - theta);
                pairs
                    .iter()
                    .map(|&(a, b, w)| w * (r * a - b).length_squared())
                    .sum()
            };
            let delta = propose(&mj, &fit, &[theta], &frame).expect("a move");
            let mut out = [0.0];
            delta.apply(&mj.motion, &[theta], 1.0, &mut out);
            let (lo, hi) = limits.map_or((-4.0, 4.0), |l| (l.lo, l.hi));
            let grid = (0..=20000)
                .map(|i| lo + (hi - lo) * f64::from(i) / 20000.0)
                .map(cost)
                .fold(f64::INFINITY, f64::min);
            assert!(cost(out[0]) <= grid + 1e-9, "trial {trial}");
            assert!(limits.is_none_or(|l| l.contains(out[0], 0.0)));
        }
    }
}
