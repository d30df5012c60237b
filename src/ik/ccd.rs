//! Cyclic Coordinate Descent (CCD): one joint at a time, tip to root, each moved to its own
//! best value while every other joint holds still.
//!
//! # One iteration (a sweep)
//!
//! Forward kinematics once; then every unlocked joint that moves an effector, in decreasing
//! index order (every child before its parent, so on a tree each branch is done before the
//! joint it hangs from). For joint `j` with world origin `o` the effectors below it give
//! weighted correspondences — *points* `a = p − o → b = p* − o` (weight `w`) and, for pose
//! goals, *directions*: the effector's frame axes `x, y, z` to the target's (weight `w_d`
//! below) — and the joint takes the motion that minimises `½ Σ ω |W a − b|²` over what it
//! can do:
//!
//! * **pin** — the closed-form optimum about its axis `u`: `Σ ω b·W(δ)a = C + A cos δ + B sin δ`
//!   with `A = tr M − uᵀMu`, `B = ⟨[u]×, M⟩` and `M = Σ ω b aᵀ`, so `δ* = atan2(B, A)`. With
//!   limits the optimum is taken over the allowed range (the same rotation `± 2π` if it fits,
//!   else the better end of the range: the objective only falls with angular distance from
//!   `δ*`).
//! * **prism** — the least-squares translation along its axis `t`: `δ = tᵀΣω(b − a) / (Σω |t|²)`,
//!   clamped to the limits.
//! * **ball** — the weighted best-fit rotation (Wahba's problem: `W = U diag(1, 1, ±1) Vᵀ` from
//!   the SVD of `M`, pulled towards the identity by `10⁻⁷·Σω|a||b|` so that free directions —
//!   the twist about a single effector's line — stay where they are), applied in the joint
//!   frame as `exp(v) ← exp(δ)·exp(v)`, then projected onto the swing cone and twist range with
//!   [`limit_ball`].
//! * **free** — the weighted rigid fit (Kabsch about the centroids): rotation as for a ball,
//!   translation to match the centroids.
//!
//! The effectors' positions and frames are carried along rigidly with each joint's motion
//! (`x ← o + M(x − o) + d`), so a sweep costs one FK plus `O(Σ effectors below each joint)`.
//!
//! # Orientation goals
//!
//! A pose goal adds the three frame-axis pairs. `Σᵢ |W eᵢ − tᵢ|² = 4 (1 − cos θ)` for the
//! orientation error θ, so with weight `w_d = w·ow²·θ/(2 sin θ)` (evaluated at the current
//! error, capped at `4·w·ow²`) the per-joint model has the same gradient as the solver's real
//! cost `½ w (|Δp|² + (ow·θ)²)` (`ow` = [`Ccd::orientation_weight`], rig units per radian, as
//! in LM): position and orientation are blended exactly as the cost weighs them.
//!
//! # Guarantees
//!
//! Every candidate joint value is projected onto the joint's limits and kept only if it lowers
//! the real cost of the goals below that joint (a candidate that does not is halved twice
//! before giving up), so a sweep never raises the cost; the search also keeps the best pose
//! seen (evaluated with a fresh FK), returns it, and never returns one worse than the
//! (projected) start. Locked joints never move.
//!
//! # Extrapolation
//!
//! Near a solution CCD converges linearly, and on nearly stretched or folded chains with a
//! rate close to 1 (a two-link arm reaching near the edge of its workspace can take thousands
//! of sweeps). When the steps of the last two sweeps point the same way (cosine > 0.95) and
//! shrink by a ratio `r < 1`, the geometric series they start is summed: the pose
//! `q + d·r/(1 − r)` (at most `1000·d`), projected onto the limits, is tried with one more FK
//! and kept only if it is better than the sweep's own result. It is part of the iteration (a
//! sweep is still one iteration), costs one FK when tried, and can be switched off
//! ([`Ccd::extrapolate`]).
//!
//! # Stopping
//!
//! [`SearchMode::Budget`] runs the whole budget unless the goals are reached — or a sweep moves
//! no joint at all: that pose is a fixed point, and the rest of the budget would repeat it.
//! [`SearchMode::Converge`] also stops at the first sweep that does not lower the cost, and
//! [`SearchMode::Patience`]`(n)` after `n` sweeps that fail to halve it (unless it is within a
//! few tolerances of the goals: the same rule as the Jacobian methods').

use glam::{DAffine3, DMat3, DQuat, DVec3};
use nalgebra::Matrix3;

use super::frame::{frame_similar, proper_rotation};
use super::goal::Goal;
use super::limits::{limit_ball, limit_revolute, wraps};
use super::linearized::Progress;
use super::residual::{goal_cost, residual_at, Residual};
use super::solver::{Problem, SearchMode, Solver, StepReport};
use super::IkError;
use crate::kinematics::fk::{axis_rotation, forward_subset};
use crate::kinematics::{so3, BallLimits, JointKind, Limits, Rig};

/// Relative pull of best-fit rotations towards the identity (see the module docs).
const ROTATION_REG: f64 = 1e-7;

/// A pin turns only when its fit has a lever, `|(A, B)| > LEVER_EPS · Σω|a||b|`: when every
/// point lies (to rounding) on its axis, `A` and `B` are noise, and so would be the angle.
const LEVER_EPS: f64 = 1e-10;

/// A change counts as a decrease of the cost only beyond this relative rounding margin (so
/// rounding noise never moves a joint).
const DECREASE_EPS: f64 = 1e-13;

// ---------------------------------------------------------------- shared with FABRIK

/// What the cached per-problem data of CCD and FABRIK depends on: the rig, which joints the
/// goals name (and whether they carry an orientation), and which joints are locked.
#[derive(Debug, Default)]
pub(super) struct Layout {
    rig_id: u64,
    effectors: Vec<usize>,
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
/// ancestor-closed list for [`forward_subset`].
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

/// One method's iteration, for [`Driver::search_loop`].
pub(super) trait Sweep {
    /// One iteration on `q`, whose FK is current; leaves the FK of the new `q` current and
    /// returns its residual and whether any joint moved.
    fn sweep(&mut self, problem: &Problem, q: &mut [f64]) -> (Residual, bool);
    /// FK and residual of a trial pose, kept aside (the current FK stays current).
    fn evaluate_trial(&mut self, problem: &Problem, q: &[f64]) -> Residual;
    /// Makes the last trial's FK the current one.
    fn accept_trial(&mut self);
}

/// Settings and scratch of [`Driver::search_loop`].
#[derive(Debug, Default)]
pub(super) struct Driver {
    /// In `Converge` and `Patience` modes: stop after this many iterations in a row without a
    /// new best cost.
    pub(super) non_improving: usize,
    /// Extrapolate along the last two iterations' steps when they line up (see the CCD docs).
    pub(super) extrapolate: bool,
    best: Vec<f64>,
    before: Vec<f64>,
    step: Vec<f64>,
    last_step: Vec<f64>,
    trial: Vec<f64>,
}

/// Largest extrapolation factor.
const MAX_EXTRAPOLATION: f64 = 1000.0;

/// Extrapolation factor along steps that line up without shrinking.
const VALLEY_STEPS: f64 = 4.0;

impl Driver {
    pub(super) fn new(non_improving: usize, extrapolate: bool) -> Self {
        Self {
            non_improving,
            extrapolate,
            ..Self::default()
        }
    }

    /// The iteration loop shared by CCD and FABRIK, from `q` (projected, its FK current in
    /// `it`, residual `start`). The best pose seen (the start included) ends in `q`. Returns
    /// the report and whether `it`'s current FK is that of the returned `q`.
    pub(super) fn search_loop(
        &mut self,
        problem: &Problem,
        it: &mut impl Sweep,
        q: &mut [f64],
        start: Residual,
        max_iterations: usize,
        mode: SearchMode,
    ) -> (StepReport, bool) {
        let tol = &problem.tolerance;
        let mut report = StepReport {
            iterations: 0,
            residual: start,
            converged: start.within(tol),
            stalled: false,
        };
        if report.converged || max_iterations == 0 {
            return (report, true);
        }
        for b in [
            &mut self.best,
            &mut self.before,
            &mut self.step,
            &mut self.last_step,
            &mut self.trial,
        ] {
            b.clear();
            b.extend_from_slice(q);
        }
        let mut best = start;
        let mut last_is_best = true;
        let mut have_step = false;
        let mut progress = Progress::new(start.cost);
        let mut since_best = 0usize;
        while report.iterations < max_iterations {
            report.iterations += 1;
            self.before.copy_from_slice(q);
            let (mut res, moved) = it.sweep(problem, q);
            if self.extrapolate && moved {
                for ((d, a), b) in self.step.iter_mut().zip(&*q).zip(&self.before) {
                    *d = a - b;
                }
                if have_step {
                    let (mut dot, mut dd, mut pp) = (0.0, 0.0, 0.0);
                    for (a, b) in self.step.iter().zip(&self.last_step) {
                        dot += a * b;
                        dd += a * a;
                        pp += b * b;
                    }
                    let r = dot / pp;
                    if dot > 0.95 * (dd * pp).sqrt() {
                        // Steps that line up: if they shrink geometrically, jump to the limit
                        // of the series, q + d·r/(1 − r); if they do not (a drift along a flat
                        // valley), try a few steps' worth; while that helps, go twice as far.
                        let mut s = if r < 1.0 {
                            (r / (1.0 - r)).min(MAX_EXTRAPOLATION)
                        } else {
                            VALLEY_STEPS
                        };
                        for _ in 0..3 {
                            for ((t, a), d) in self.trial.iter_mut().zip(&*q).zip(&self.step) {
                                *t = a + s * d;
                            }
                            super::limits::project(problem.rig, &mut self.trial);
                            let tr = it.evaluate_trial(problem, &self.trial);
                            if !(tr.cost < res.cost * (1.0 - DECREASE_EPS)
                                && self.trial.iter().all(|v| v.is_finite()))
                            {
                                break;
                            }
                            it.accept_trial();
                            q.copy_from_slice(&self.trial);
                            res = tr;
                            if res.within(tol) {
                                break;
                            }
                            s *= 2.0;
                        }
                    }
                }
                std::mem::swap(&mut self.step, &mut self.last_step);
                have_step = true;
            }
            last_is_best = res.cost < best.cost;
            if last_is_best {
                best = res;
                self.best.copy_from_slice(q);
                since_best = 0;
            } else {
                since_best += 1;
            }
            if best.within(tol) {
                report.converged = true;
                break;
            }
            if !moved {
                // a fixed point: every further iteration would repeat this one
                report.stalled = true;
                break;
            }
            if mode != SearchMode::Budget && since_best >= self.non_improving {
                report.stalled = true;
                break;
            }
            if progress.stalled(&best, &problem.tolerance, mode) {
                report.stalled = true;
                break;
            }
        }
        if !last_is_best {
            q.copy_from_slice(&self.best);
        }
        report.residual = best;
        (report, last_is_best)
    }
}

// ---------------------------------------------------------------- CCD

/// A goal's target, prepared once per call.
#[derive(Clone, Copy, Debug, Default)]
struct Target {
    position: DVec3,
    /// The grabbed point in the effector's frame.
    point: DVec3,
    /// Target frame axes (a rotation matrix) of a pose goal.
    rotation: Option<DMat3>,
    weight: f64,
}

/// An effector carried along through a sweep.
#[derive(Clone, Copy, Debug, Default)]
struct Tracked {
    position: DVec3,
    /// Orientation error (pose goals only).
    angle: f64,
    /// This goal's share of the cost.
    cost: f64,
}

/// The frame of an effector with a pose goal, carried along through a sweep.
#[derive(Clone, Copy, Debug, Default)]
struct Frame {
    /// Linear part of the effector's world transform.
    linear: DMat3,
    /// Its proper rotation.
    rotation: DMat3,
}

/// Buffers for one goal layout, reused across iterations and calls.
#[derive(Debug)]
struct Workspace {
    layout: Layout,
    fk_joints: Vec<usize>,
    /// Joints to move, tip to root.
    joints: Vec<MovingJoint>,
    /// Goals below `joints[k]`: `below[below_start[k]..below_start[k + 1]]`, each with whether
    /// the joint is on its chain (`moves_for`): a goal whose chain root is below the joint is
    /// carried (and counted in the cost) but does not pull on it.
    below_start: Vec<usize>,
    below: Vec<usize>,
    moves_for: Vec<bool>,
    /// Per goal: `similar_world` of its effector.
    effector_similar: Vec<Option<(f64, f64)>>,
    world: Vec<DAffine3>,
    frames: Vec<DMat3>,
    world_trial: Vec<DAffine3>,
    frames_trial: Vec<DMat3>,
    /// The pose whose transforms are in `world`, when `world_valid`.
    world_q: Vec<f64>,
    world_valid: bool,
    /// Orientation weight of the current call.
    ow: f64,
    targets: Vec<Target>,
    tracked: Vec<Tracked>,
    trial: Vec<Tracked>,
    /// Per goal: the effector frame (pose goals only).
    frame: Vec<Frame>,
    frame_trial: Vec<Frame>,
}

impl Workspace {
    fn new(problem: &Problem) -> Self {
        let rig = problem.rig;
        let fk_joints = effector_ancestors(rig, problem.goals);
        let mut joints = Vec::new();
        let mut below_start = vec![0];
        let mut below = Vec::new();
        let mut moves_for = Vec::new();
        for &j in fk_joints.iter().rev() {
            let Some(mj) = MovingJoint::new(problem, j) else {
                continue;
            };
            let on_chain = |g: &Goal| g.root.is_none_or(|r| rig.is_ancestor_or_self(r, j));
            let carried = problem
                .goals
                .iter()
                .enumerate()
                .filter(|(_, g)| rig.is_ancestor_or_self(j, g.effector));
            // a joint on no goal's chain never moves
            if !carried.clone().any(|(_, g)| on_chain(g)) {
                continue;
            }
            joints.push(mj);
            for (k, g) in carried {
                below.push(k);
                moves_for.push(on_chain(g));
            }
            below_start.push(below.len());
        }
        let n = problem.goals.len();
        Self {
            layout: Layout::new(problem),
            fk_joints,
            joints,
            below_start,
            below,
            moves_for,
            effector_similar: problem
                .goals
                .iter()
                .map(|g| rig.similar_world(g.effector))
                .collect(),
            world: vec![DAffine3::IDENTITY; rig.len()],
            frames: vec![DMat3::IDENTITY; rig.len()],
            world_trial: vec![DAffine3::IDENTITY; rig.len()],
            frames_trial: vec![DMat3::IDENTITY; rig.len()],
            world_q: Vec::new(),
            world_valid: false,
            ow: 1.0,
            targets: vec![Target::default(); n],
            tracked: vec![Tracked::default(); n],
            trial: vec![Tracked::default(); n],
            frame: vec![Frame::default(); n],
            frame_trial: vec![Frame::default(); n],
        }
    }

    fn fk(&mut self, problem: &Problem, q: &[f64]) {
        forward_subset(
            problem.rig,
            q,
            &self.fk_joints,
            &mut self.world,
            &mut self.frames,
        );
    }
}

impl Sweep for Workspace {
    fn sweep(&mut self, problem: &Problem, q: &mut [f64]) -> (Residual, bool) {
        track_from_world(self);
        let moved = ccd_sweep(self, q);
        self.fk(problem, q);
        (residual_at(problem, &self.world, self.ow), moved)
    }

    fn evaluate_trial(&mut self, problem: &Problem, q: &[f64]) -> Residual {
        forward_subset(
            problem.rig,
            q,
            &self.fk_joints,
            &mut self.world_trial,
            &mut self.frames_trial,
        );
        residual_at(problem, &self.world_trial, self.ow)
    }

    fn accept_trial(&mut self) {
        std::mem::swap(&mut self.world, &mut self.world_trial);
        std::mem::swap(&mut self.frames, &mut self.frames_trial);
    }
}

/// Orientation state of an effector with linear part `linear` against target axes `target`.
#[inline]
fn orient(linear: DMat3, similar: Option<(f64, f64)>, target: DMat3) -> (DMat3, f64) {
    let r = proper_rotation(linear, similar);
    let a = so3::angle(DQuat::from_mat3(&(target * r.transpose())).normalize());
    (r, a)
}

/// Cyclic Coordinate Descent: every joint in turn, tip to root, moved to the value that best
/// aligns the effectors below it with their goals (see the module docs).
#[derive(Debug)]
pub struct Ccd {
    /// Weight of orientation errors against position errors (rig units per radian), as in
    /// [`super::LmSettings::orientation_weight`].
    pub orientation_weight: f64,
    /// Extrapolate along the last two sweeps when their steps line up and shrink (on by
    /// default; see the module docs).
    pub extrapolate: bool,
    ws: Option<Workspace>,
    driver: Driver,
}

impl Default for Ccd {
    fn default() -> Self {
        Self::new(1.0)
    }
}

impl Ccd {
    /// A CCD solver weighing orientation errors by `orientation_weight` (rig units per rad).
    #[must_use]
    pub fn new(orientation_weight: f64) -> Self {
        Self {
            orientation_weight,
            extrapolate: true,
            ws: None,
            driver: Driver::new(1, true),
        }
    }
}

/// One CCD sweep over `q` (whose FK is in `ws.world`); returns whether any joint moved.
fn ccd_sweep(ws: &mut Workspace, q: &mut [f64]) -> bool {
    let ow = ws.ow;
    let Workspace {
        joints,
        below_start,
        below,
        moves_for,
        effector_similar,
        world,
        frames,
        targets,
        tracked,
        trial,
        frame,
        frame_trial,
        ..
    } = ws;
    let mut moved = false;
    let mut old = [0.0; 6];
    let mut new = [0.0; 6];
    for (k, mj) in joints.iter().enumerate() {
        let span = below_start[k]..below_start[k + 1];
        let goals = &below[span.clone()];
        let o = world[mj.joint].translation;
        let jf = JointFrame::new(frames[mj.joint], mj.similar);
        let mut fit = Fit::default();
        let mut before = 0.0;
        for (&g, &pulls) in goals.iter().zip(&moves_for[span]) {
            let t = &targets[g];
            let s = &tracked[g];
            before += s.cost;
            if !pulls {
                continue;
            }
            fit.point(s.position - o, t.position - o, t.weight);
            if let Some(tr) = t.rotation {
                // θ / (2 sin θ), → ½ at 0, capped near π
                let ratio = if s.angle < 1e-6 {
                    0.5
                } else {
                    (s.angle / (2.0 * s.angle.sin())).min(4.0)
                };
                let wd = t.weight * ow * ow * ratio;
                let r = &frame[g].rotation;
                fit.direction(r.x_axis, tr.x_axis, wd);
                fit.direction(r.y_axis, tr.y_axis, wd);
                fit.direction(r.z_axis, tr.z_axis, wd);
            }
        }
        let n = mj.len();
        let qj = &mut q[mj.dof..mj.dof + n];
        old[..n].copy_from_slice(qj);
        let Some(delta) = propose(mj, &fit, &old[..n], &jf) else {
            continue;
        };
        for t in [1.0, 0.5, 0.25] {
            delta.apply(&mj.motion, &old[..n], t, &mut new[..n]);
            if new[..n] == old[..n] || !new[..n].iter().all(|v| v.is_finite()) {
                break;
            }
            let (m, d) = world_motion(mj, &delta, &old[..n], &new[..n], &jf);
            let mut after = 0.0;
            for &g in goals {
                let tg = &targets[g];
                let s = &tracked[g];
                let position = o + m * (s.position - o) + d;
                let mut angle = 0.0;
                let mut angle2 = None;
                if let Some(tr) = tg.rotation {
                    let linear = m * frame[g].linear;
                    let rotation;
                    (rotation, angle) = orient(linear, effector_similar[g], tr);
                    frame_trial[g] = Frame { linear, rotation };
                    angle2 = Some(angle * angle);
                }
                let d2 = (tg.position - position).length_squared();
                let c = goal_cost(tg.weight, d2, angle2, ow);
                after += c;
                trial[g] = Tracked {
                    position,
                    angle,
                    cost: c,
                };
            }
            if after < before * (1.0 - DECREASE_EPS) {
                qj.copy_from_slice(&new[..n]);
                for &g in goals {
                    tracked[g] = trial[g];
                    if targets[g].rotation.is_some() {
                        frame[g] = frame_trial[g];
                    }
                }
                moved = true;
                break;
            }
        }
    }
    moved
}

/// Fills the tracked effector states from `ws.world`.
fn track_from_world(ws: &mut Workspace) {
    let ow = ws.ow;
    for (g, s) in ws.tracked.iter_mut().enumerate() {
        let t = &ws.targets[g];
        let e = ws.layout.effectors[g];
        let w = &ws.world[e];
        s.position = w.transform_point3(t.point);
        let mut angle2 = None;
        if let Some(tr) = t.rotation {
            let (rotation, angle) = orient(w.matrix3, ws.effector_similar[g], tr);
            ws.frame[g] = Frame {
                linear: w.matrix3,
                rotation,
            };
            s.angle = angle;
            angle2 = Some(angle * angle);
        }
        let d2 = (t.position - s.position).length_squared();
        s.cost = goal_cost(t.weight, d2, angle2, ow);
    }
}

impl Solver for Ccd {
    fn method(&self) -> super::Method {
        super::Method::Ccd
    }

    /// Refuses goals on several priority levels (no null space to keep them apart).
    fn check(&self, problem: &Problem) -> Result<(), IkError> {
        super::solver::refuse_layered("ccd", problem)
    }

    /// Nothing to forget: CCD keeps no state between calls besides caches.
    fn reset(&mut self) {}

    /// CCD converges linearly (and slowly on pose goals): a restarted search gets 40 sweeps
    /// to halve its cost.
    fn patience(&self) -> usize {
        40
    }

    /// 2 000 sweeps: CCD converges linearly, and on pose goals slowly (500 sweeps leave many of
    /// the suite's ur5 and panda cases unsolved that more sweeps finish).
    fn max_iterations(&self) -> usize {
        2000
    }

    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        max_iterations: usize,
        mode: SearchMode,
    ) -> Result<StepReport, IkError> {
        problem.validate(q)?;
        let ow = self.orientation_weight;
        if !self.ws.as_ref().is_some_and(|w| w.layout.matches(problem)) {
            self.ws = Some(Workspace::new(problem));
        }
        let Some(ws) = self.ws.as_mut() else {
            unreachable!("workspace was just created")
        };
        for (t, g) in ws.targets.iter_mut().zip(problem.goals) {
            *t = Target {
                position: g.position,
                point: g.point,
                rotation: g.orientation.map(|r| DMat3::from_quat(r.normalize())),
                weight: g.weight,
            };
        }
        super::limits::project(problem.rig, q);
        if !ws.world_valid || ws.world_q.as_slice() != &*q {
            ws.fk(problem, q);
            ws.world_q.clear();
            ws.world_q.extend_from_slice(q);
            ws.world_valid = true;
        }
        let start = residual_at(problem, &ws.world, ow);
        if ws.joints.is_empty() {
            let converged = start.within(&problem.tolerance);
            return Ok(StepReport {
                iterations: 0,
                residual: start,
                converged,
                stalled: !converged,
            });
        }
        ws.ow = ow;
        self.driver.extrapolate = self.extrapolate;
        let (report, current) =
            self.driver
                .search_loop(problem, ws, q, start, max_iterations, mode);
        ws.world_q.clear();
        ws.world_q.extend_from_slice(q);
        ws.world_valid = current;
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::test_kit::*;
    use crate::ik::{self, SolveOptions};
    use crate::kinematics::{Joint, Trs};
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    fn ccd() -> Box<dyn Solver> {
        Box::new(Ccd::default())
    }

    fn ccd_plain() -> Box<dyn Solver> {
        Box::new(Ccd {
            extrapolate: false,
            ..Ccd::default()
        })
    }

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

    #[test]
    fn every_joint_kind_reaches_in_one_sweep() {
        let one = |kind: JointKind, child: DVec3| {
            Rig::new(vec![
                Joint::new("j", None, Trs::IDENTITY, kind),
                Joint::new(
                    "e",
                    Some(0),
                    at(child.x, child.y, child.z),
                    JointKind::Fixed,
                ),
            ])
            .expect("valid")
        };
        let cases = [
            (
                one(
                    JointKind::Revolute {
                        axis: DVec3::Z,
                        limits: Some(Limits { lo: -1.0, hi: 2.0 }),
                    },
                    DVec3::X,
                ),
                DVec3::new(0.0, 1.0, 0.0),
            ),
            (
                one(
                    JointKind::Prismatic {
                        axis: DVec3::Y,
                        limits: Some(Limits { lo: -1.0, hi: 1.0 }),
                    },
                    DVec3::X,
                ),
                DVec3::new(1.0, 0.7, 0.0),
            ),
            (
                one(
                    JointKind::Ball {
                        limits: BallLimits::FREE,
                    },
                    DVec3::Y,
                ),
                DVec3::new(0.3, -0.5, 0.2).normalize(),
            ),
            (one(JointKind::Free, DVec3::Y), DVec3::new(2.0, -1.0, 0.5)),
        ];
        for (rig, target) in &cases {
            let goal = [Goal::position(1, *target)];
            let p = Problem::new(rig, &goal);
            let mut q = rig.rest_pose();
            let r = ik::step(ccd().as_mut(), &p, &mut q, 1).expect("valid");
            assert!(r.converged, "{:?}: {r:?}", rig.joint(0).kind);
            assert_eq!(r.iterations, 1);
        }
        // a prism beyond its travel stops at the end of it
        let (rig, _) = &cases[1];
        let goal = [Goal::position(1, DVec3::new(1.0, 3.0, 0.0))];
        let mut q = rig.rest_pose();
        ik::step(ccd().as_mut(), &Problem::new(rig, &goal), &mut q, 3).expect("valid");
        assert_eq!(q, vec![1.0]);
        // a free joint takes a pose goal
        let rig = &cases[3].0;
        let rot = DQuat::from_scaled_axis(DVec3::new(0.4, -1.2, 2.0));
        let goal = [Goal::pose(1, DVec3::new(0.5, 0.2, -0.3), rot)];
        let mut q = rig.rest_pose();
        let r = ik::solve(
            ccd().as_mut(),
            &Problem::new(rig, &goal),
            &mut q,
            &SolveOptions::default(),
        )
        .expect("valid");
        assert!(r.converged, "{r:?}");
        // nothing to move
        let rig = Rig::new(vec![
            Joint::new("a", None, Trs::IDENTITY, JointKind::Fixed),
            Joint::new("b", Some(0), at(1.0, 0.0, 0.0), JointKind::Fixed),
        ])
        .expect("valid");
        let goal = [Goal::position(1, DVec3::Y)];
        let r = ik::step(ccd().as_mut(), &Problem::new(&rig, &goal), &mut [], 4).expect("valid");
        assert!(!r.converged && r.stalled && r.iterations == 0);
    }

    #[test]
    fn ball_joint_takes_a_pose_goal() {
        let rig = Rig::new(vec![
            Joint::new(
                "ball",
                None,
                Trs::IDENTITY,
                JointKind::Ball {
                    limits: BallLimits::FREE,
                },
            ),
            Joint::new("end", Some(0), at(0.0, 1.0, 0.0), JointKind::Fixed),
        ])
        .expect("valid");
        let target = DQuat::from_scaled_axis(DVec3::new(0.3, -2.0, 1.1));
        let goal = [Goal::pose(1, target * DVec3::Y, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.0; 3];
        let r = ik::solve(ccd().as_mut(), &p, &mut q, &SolveOptions::default()).expect("valid");
        assert!(r.converged, "{r:?}");
        assert!(DVec3::from_slice(&q).length() <= std::f64::consts::PI + 1e-12);
    }

    #[test]
    fn steps_are_monotone_finite_and_within_limits() {
        steps_are_monotone_finite_within_limits(ccd, 0.0, 0x1cab);
    }

    #[test]
    fn steps_with_pose_goals_are_monotone_finite_and_within_limits() {
        steps_are_monotone_finite_within_limits(ccd, 0.4, 0x2cab);
    }

    #[test]
    fn steps_without_extrapolation_are_monotone_finite_and_within_limits() {
        steps_are_monotone_finite_within_limits(ccd_plain, 0.3, 0x3cab);
    }

    #[test]
    fn unreachable_goals_settle_position() {
        unreachable_goals_settle(ccd, 0.0, 77);
    }

    #[test]
    fn unreachable_goals_settle_pose() {
        unreachable_goals_settle(ccd, 0.5, 78);
    }

    #[test]
    fn two_link_arm() {
        two_link(ccd);
        two_link(ccd_plain);
    }

    #[test]
    fn seven_dof_arm_reaches_positions_and_poses() {
        let rig = arm7();
        let flange = rig.find("flange").expect("flange");
        reaches_reachable_goals(ccd, &rig, &[flange], false, 7, 20);
        reaches_reachable_goals(ccd, &rig, &[flange], true, 8, 10);
    }

    #[test]
    fn branching_trees_with_two_to_four_effectors() {
        let rig = tree();
        for effectors in [&[4, 8][..], &[4, 8, 12], &[4, 8, 12, 14]] {
            reaches_reachable_goals(ccd, &rig, effectors, false, 9, 10);
        }
        let human = humanoid();
        let ids: Vec<usize> = ["hand_l", "hand_r", "foot_l", "foot_r"]
            .iter()
            .map(|n| human.find(n).expect("joint"))
            .collect();
        reaches_reachable_goals(ccd, &human, &ids, false, 10, 10);
    }

    #[test]
    fn degenerate_geometry_stays_finite() {
        degenerate_geometry(ccd);
    }

    #[test]
    fn locked_joints_never_move() {
        let rig = planar(4, 0.5, None);
        let goal = [Goal::position(4, DVec3::new(0.2, 1.1, 0.0))];
        let locked = [false, true, false, false, false];
        let mut p = Problem::new(&rig, &goal);
        p.locked = &locked;
        let mut q = vec![0.1, 0.7, -0.2, 0.3];
        let r = ik::solve(ccd().as_mut(), &p, &mut q, &SolveOptions::default()).expect("valid");
        assert!(r.converged, "{r:?}");
        assert_eq!(q[1], 0.7);
    }

    #[test]
    fn reuses_its_buffers() {
        let rig = planar(5, 0.3, None);
        let mut solver = Ccd::default();
        let mut q = vec![0.2; 5];
        let mut goal = [Goal::position(5, DVec3::new(0.5, 0.9, 0.0))];
        ik::step(&mut solver, &Problem::new(&rig, &goal), &mut q, 4).expect("valid");
        let ptr = |s: &Ccd| {
            s.ws.as_ref().map(|w| {
                let mut v = [w.world.as_ptr(), w.world_trial.as_ptr()];
                v.sort();
                (v, w.tracked.as_ptr())
            })
        };
        let before = ptr(&solver);
        for i in 0..20 {
            goal[0].position.x = 0.5 + 0.01 * f64::from(i);
            ik::step(&mut solver, &Problem::new(&rig, &goal), &mut q, 4).expect("valid");
        }
        assert_eq!(ptr(&solver), before);
    }
}
