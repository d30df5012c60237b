//! Joint limits in the Jacobian methods: limits as an active set (a pin or prism at a bound,
//! a ball on its swing cone or twist bound, frozen while the descent pushes it outwards), the
//! clamping loop's freezing of what a step pushes out, weighted least norm near the bounds, and
//! applying a step (ball joints through the tangent space) projected onto the limits.

use glam::{DMat3, DVec3};
use nalgebra::DMatrix;

use super::level_cost;
use super::workspace::{Col, JacobianWorkspace, RotGroup};
use crate::ik::limits::{limit_ball, limit_revolute, wraps};
use crate::ik::residual::level_floor;
use crate::ik::solver::Problem;
use crate::kinematics::{so3, Limits};

/// Relative distance from a bound within which a pin or prism entry sits on it.
const AT_LIMIT: f64 = 1e-10;

/// Angle (rad) within which a ball sits on its swing cone or at a twist bound.
const AT_BALL_LIMIT: f64 = 1e-9;

/// Whether an entry at `v` sits on `bound`.
fn is_at_limit(v: f64, bound: f64) -> bool {
    (v - bound).abs() <= AT_LIMIT * bound.abs().max(1.0)
}

/// Whether an entry at `v` sits on a bound of `l` that a move in the direction of `d` pushes
/// further out.
fn pushed_out(v: f64, d: f64, l: Limits) -> bool {
    (d > 0.0 && is_at_limit(v, l.hi)) || (d < 0.0 && is_at_limit(v, l.lo))
}

/// `(column, pose entry, limits)` of every limited pin or prism entry among `cols` whose limits
/// do not wrap (a pin limited to 2π or more turns freely).
pub(super) fn bounded_scalars(cols: &[Col]) -> impl Iterator<Item = (usize, usize, Limits)> + '_ {
    cols.iter().enumerate().filter_map(|(c, col)| match *col {
        Col::Scalar {
            dof,
            limits: Some(l),
            revolute,
        } if !(revolute && wraps(l)) => Some((c, dof, l)),
        _ => None,
    })
}

impl JacobianWorkspace {
    /// Active set: freezes limited entries that sit at a bound and are pushed outwards. With
    /// priority levels, "pushed" means by the first level not yet met: a lower level must not
    /// freeze a joint that a higher one needs to move off its bound.
    pub(super) fn freeze_active_set(&mut self, problem: &Problem, q: &[f64]) {
        let masked: Option<Vec<f64>> = (self.layout.level_rows.len() > 1).then(|| {
            let floor = level_floor(&problem.tolerance);
            let driving = self
                .layout
                .level_rows
                .iter()
                .find(|rows| level_cost(&self.sys.e, rows) >= floor)
                .or(self.layout.level_rows.last());
            let mut ge = vec![0.0; self.sys.e.len()];
            for &r in driving.into_iter().flatten() {
                ge[r] = self.sys.e[r];
            }
            ge
        });
        let ge: &[f64] = masked.as_deref().unwrap_or(&self.sys.e);
        for (c, dof, l) in bounded_scalars(&self.layout.cols) {
            let g: f64 = self
                .sys
                .j
                .column(c)
                .iter()
                .zip(ge)
                .map(|(a, b)| a * b)
                .sum();
            if pushed_out(q[dof], g, l) {
                self.sys.j.column_mut(c).fill(0.0);
            }
        }
        let m = self.layout.plan.rows();
        for g in &self.layout.groups {
            freeze_ball(&mut self.sys.j, m, g, q, ge);
        }
    }

    /// Weighted least norm (Chan & Dubey): a limited entry moving towards a bound is made
    /// "heavier" by 1 + |∂H/∂q| of the limit-proximity H = Σ (hi−lo)² / (4 (hi−q)(q−lo)), so
    /// redundant joints do the work and no joint runs into a bound it need not touch.
    pub(super) fn weigh_limits(&mut self, q: &[f64]) {
        for (c, col) in self.layout.cols.iter().enumerate() {
            self.sys.scale[c] = 1.0;
            let Col::Scalar {
                dof,
                limits: Some(l),
                revolute,
            } = *col
            else {
                continue;
            };
            if revolute && wraps(l) {
                continue;
            }
            let (a, b) = (l.hi - q[dof], q[dof] - l.lo);
            let range = l.hi - l.lo;
            if a <= 0.0 || b <= 0.0 || range <= 0.0 {
                continue;
            }
            let dh = range * range * (2.0 * q[dof] - l.hi - l.lo) / (4.0 * a * a * b * b);
            let g: f64 = self
                .sys
                .j
                .column(c)
                .iter()
                .zip(&self.sys.e)
                .map(|(x, y)| x * y)
                .sum();
            // moving towards the bound that dh points at
            if dh * g > 0.0 {
                let s = 1.0 / (1.0 + dh.abs()).sqrt();
                self.sys.scale[c] = s;
                self.sys.j.column_mut(c).iter_mut().for_each(|v| *v *= s);
            }
        }
    }

    /// Zeroes the column of every limited entry that sits at a bound and that `dq` moves
    /// outwards (and whose column is not zero already); `true` if there was one.
    pub(crate) fn freeze_pushed_out(&mut self, q: &[f64]) -> bool {
        let mut any = false;
        for (c, dof, l) in bounded_scalars(&self.layout.cols) {
            let d = self.sys.dq[c];
            let out = pushed_out(q[dof], d, l);
            if out && self.sys.j.column(c).iter().any(|v| *v != 0.0) {
                self.sys.j.column_mut(c).fill(0.0);
                any = true;
            }
        }
        any
    }

    /// `q_trial` = `q` moved by `t · dq` (ball joints through the tangent space) and projected
    /// onto the limits; `applied` receives the step the projection let through, in columns.
    pub(crate) fn retract(&mut self, q: &[f64], t: f64) {
        self.fk.q_trial.copy_from_slice(q);
        for (c, col) in self.layout.cols.iter().enumerate() {
            let d = t * self.sys.dq[c];
            self.sys.applied[c] = d;
            match *col {
                Col::Scalar {
                    dof,
                    limits,
                    revolute,
                } => {
                    let want = q[dof] + d;
                    let got = match limits {
                        Some(l) if revolute => limit_revolute(want, l),
                        Some(l) => l.clamp(want),
                        None => want,
                    };
                    self.fk.q_trial[dof] = got;
                    // A wrap by 2π is the same rotation: the model sees the full step.
                    let wrapped =
                        revolute && limits.is_some_and(|l| (got - want).abs() > l.hi - l.lo);
                    if got != want && !wrapped {
                        self.sys.applied[c] = got - q[dof];
                    }
                }
                Col::Translation { dof } => self.fk.q_trial[dof] = q[dof] + d,
                Col::Rotation => {}
            }
        }
        for g in &self.layout.groups {
            let delta = DVec3::new(
                self.sys.dq[g.col],
                self.sys.dq[g.col + 1],
                self.sys.dq[g.col + 2],
            ) * t;
            let v = DVec3::new(q[g.dof], q[g.dof + 1], q[g.dof + 2]);
            let mut w = so3::log(so3::exp(delta) * so3::exp(v));
            if let Some(l) = &g.limits {
                let limited = limit_ball(w, l);
                if limited != w {
                    // the model sees the rotation the projection let through
                    let through = so3::log(so3::exp(limited) * so3::exp(v).inverse());
                    self.sys.applied[g.col..g.col + 3].copy_from_slice(&through.to_array());
                    w = limited;
                }
            }
            self.fk.q_trial[g.dof..g.dof + 3].copy_from_slice(&w.to_array());
        }
    }
}

/// Ball limits as an active set: a ball sitting on its swing cone (or at a twist bound) whose
/// descent direction (its part of `Jᵀge`) points outwards loses that direction of motion: its
/// three tangent columns of `j` (`m` rows) are projected onto the plane the limit allows.
fn freeze_ball(j: &mut DMatrix<f64>, m: usize, g: &RotGroup, q: &[f64], ge: &[f64]) {
    let Some(lim) = &g.limits else { return };
    let v = DVec3::new(q[g.dof], q[g.dof + 1], q[g.dof + 2]);
    let rot = so3::exp(v);
    let tau = lim.twist_axis;
    let bone = rot * tau;
    let data = j.as_slice();
    let col = |k: usize| &data[(g.col + k) * m..(g.col + k + 1) * m];
    // descent direction of the group: its part of Jᵀe
    let grad = DVec3::new(
        col(0).iter().zip(ge).map(|(a, b)| a * b).sum(),
        col(1).iter().zip(ge).map(|(a, b)| a * b).sum(),
        col(2).iter().zip(ge).map(|(a, b)| a * b).sum(),
    );
    let mut blocked: [Option<DVec3>; 2] = [None, None];
    if let Some(max) = lim.swing {
        let (swing, _) = so3::swing_twist(rot, tau);
        let outward = tau.cross(bone).normalize_or_zero();
        if so3::angle(swing) >= max - AT_BALL_LIMIT
            && outward != DVec3::ZERO
            && grad.dot(outward) > 0.0
        {
            blocked[0] = Some(outward);
        }
    }
    if let Some(t) = lim.twist {
        let (_, twist) = so3::swing_twist(rot, tau);
        let at_hi = twist >= t.hi - AT_BALL_LIMIT && grad.dot(bone) > 0.0;
        let at_lo = twist <= t.lo + AT_BALL_LIMIT && grad.dot(bone) < 0.0;
        if at_hi || at_lo {
            blocked[1] = Some(bone);
        }
    }
    if blocked.iter().all(Option::is_none) {
        return;
    }
    // P = I − Σ n nᵀ over the blocked directions (orthogonal: τ×b ⊥ b)
    let mut p = DMat3::IDENTITY;
    for n in blocked.into_iter().flatten() {
        p -= DMat3::from_cols(n * n.x, n * n.y, n * n.z);
    }
    let data = j.as_mut_slice();
    for r in 0..m {
        let row = DVec3::new(
            data[g.col * m + r],
            data[(g.col + 1) * m + r],
            data[(g.col + 2) * m + r],
        );
        // row of J_g times P (P symmetric)
        let out = p * row;
        data[g.col * m + r] = out.x;
        data[(g.col + 1) * m + r] = out.y;
        data[(g.col + 2) * m + r] = out.z;
    }
}
