//! The task-priority step ([`JacobianWorkspace::prioritized_direction`]: goals on several
//! priority levels, each in the null space of the levels above, with damped inverses), and the
//! secondary tasks the Jacobian methods carry in a null space: the pull towards the rest pose
//! and joint-limit avoidance.

use nalgebra::{DMatrix, DVector};

use super::active_set::bounded_scalars;
use super::level_cost;
use super::workspace::{take_buffer, Col, Fallback, JacobianWorkspace};
use crate::ik::svd::svd;

/// The singular-value cut-off of the damped task-priority steps (`lm`, `dls`): singular values
/// below this times the first level's largest count as zero.
pub(crate) const PRIORITY_CUTOFF: f64 = 1e-9;

/// A level is held (its error taken as zero) below this fraction of the cost at which it counts
/// as met ([`PriorityOptions::met_below`]).
const HELD_BELOW: f64 = 0.25;

/// How [`JacobianWorkspace::prioritized_direction`] inverts each level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PriorityOptions {
    /// Damping of each level's pseudo-inverse: λ² = `max_damping²·(1 − (σ_min/threshold)²)`
    /// while the level's smallest singular value σ_min is below `threshold`, 0 otherwise.
    pub max_damping: f64,
    pub threshold: f64,
    /// Singular values below `cutoff` times the first level's largest count as zero (in the
    /// inverse and in the projector).
    pub cutoff: f64,
    /// Gain of the pull towards the rest pose in the null space of every level (0 = none).
    pub rest_gain: f64,
    /// A level whose cost `½|e_k|²` is below this counts as met (as in
    /// [`Residual::better_than`](crate::ik::Residual::better_than)): it is held where it is rather than driven further down.
    pub met_below: f64,
}

impl JacobianWorkspace {
    /// The task-priority direction (Siciliano & Slotine 1991, with damped inverses): level by
    /// level, highest first,
    ///
    /// ```text
    ///   Δq ← Δq + (J_k P)⁺ (e_k − J_k Δq),     P ← P − (J_k P)⁺ (J_k P)
    /// ```
    ///
    /// (a level already met takes `e_k = 0`: it is held, so that its remaining error, within
    /// tolerance, does not spend the motions of the levels below),
    /// with `P = I` at the start, so each level only uses the motions that leave the levels
    /// above it unchanged (to first order); then the rest bias `Δq ← Δq + P·g·(rest − q)`. Fills
    /// `dq` (conditioned units); `false` when the Jacobian is not finite.
    pub(crate) fn prioritized_direction(&mut self, opts: &PriorityOptions) -> bool {
        let n = self.layout.plan.cols();
        self.sys.dq.iter_mut().for_each(|v| *v = 0.0);
        if n == 0 {
            return false;
        }
        let mut projection = Projection {
            p: None,
            reference: 0.0,
            above: Vec::new(),
        };
        self.clear_fallbacks();
        for level in 0..self.layout.level_rows.len() {
            if level > 0 {
                // the step of the levels so far, kept as a fallback
                push_unscaled(
                    &mut self.fallback,
                    &mut self.spare,
                    &self.sys.dq,
                    &self.sys.scale,
                    Some(self.layout.level_priority[level]),
                );
            }
            if self.layout.level_rows[level].is_empty() {
                continue;
            }
            if !self.add_level(level, opts, &mut projection) {
                return false;
            }
            projection
                .above
                .extend_from_slice(&self.layout.level_rows[level]);
        }
        if opts.rest_gain > 0.0 {
            push_unscaled(
                &mut self.fallback,
                &mut self.spare,
                &self.sys.dq,
                &self.sys.scale,
                None,
            );
            let mut z = vec![0.0; n];
            self.rest_direction(&mut z);
            z.iter_mut().for_each(|v| *v *= opts.rest_gain);
            match &projection.p {
                None => {
                    for (d, zz) in self.sys.dq.iter_mut().zip(&z) {
                        *d += zz;
                    }
                }
                Some(p) => {
                    let pz = p * DVector::from_vec(z);
                    for (d, zz) in self.sys.dq.iter_mut().zip(pz.iter()) {
                        *d += zz;
                    }
                }
            }
        }
        for (d, s) in self.sys.dq.iter_mut().zip(&self.sys.scale) {
            *d *= s;
        }
        // lowest level dropped first
        self.fallback.reverse();
        self.sys.dq.iter().all(|v| v.is_finite())
    }

    /// Adds level `level`'s step to `dq` in the null space `projection.p` of the levels above,
    /// and takes its motions out of that null space; `false` when its Jacobian is not finite.
    fn add_level(
        &mut self,
        level: usize,
        opts: &PriorityOptions,
        projection: &mut Projection,
    ) -> bool {
        let n = self.layout.plan.cols();
        let rows = &self.layout.level_rows[level];
        let k = rows.len();
        let jk = DMatrix::from_fn(k, n, |r, c| self.sys.j[(rows[r], c)]);
        let dq = DVector::from_column_slice(&self.sys.dq);
        // held below a quarter of the floor at which it counts as met: in between it is
        // still driven down (by a repair step if need be), so it never sits at the edge
        let met = level_cost(&self.sys.e, rows) < HELD_BELOW * opts.met_below;
        let ek = DVector::from_fn(k, |r, _| if met { 0.0 } else { self.sys.e[rows[r]] });
        let r = ek - &jk * &dq;
        // A level whose goals all have roots moves only their limbs' joints: its step lives
        // in those columns, in the null space of the levels above restricted to them.
        let cols = self.layout.level_allowed[level].as_deref();
        let Some(jhat) = self.level_jacobian(jk, cols, projection, opts.cutoff) else {
            return false;
        };
        let Some(svd) = svd(&jhat) else {
            return false;
        };
        let (u, vt) = (&svd.u, &svd.v_t);
        let sv = &svd.singular_values;
        let smax = sv.iter().fold(0.0f64, |a, &v| a.max(v));
        if !smax.is_finite() {
            return false;
        }
        if projection.reference == 0.0 {
            projection.reference = smax;
        }
        let cut = opts.cutoff * projection.reference;
        let width = jhat.ncols();
        let smin = if k <= width {
            sv.iter().fold(f64::INFINITY, |a, &v| a.min(v))
        } else {
            0.0
        };
        let lambda2 = if smin >= opts.threshold {
            0.0
        } else {
            opts.max_damping.powi(2) * (1.0 - (smin / opts.threshold).powi(2))
        };
        let p = projection.p.get_or_insert_with(|| DMatrix::identity(n, n));
        let mut full = DVector::<f64>::zeros(n);
        for (i, &s) in sv.iter().enumerate() {
            if s <= cut {
                continue;
            }
            let v = vt.row(i);
            match cols {
                None => full.copy_from(&v.transpose()),
                Some(ca) => {
                    full.fill(0.0);
                    for (&c, &vv) in ca.iter().zip(v.iter()) {
                        full[c] = vv;
                    }
                }
            }
            let coef = u.column(i).dot(&r) * s / (s * s + lambda2);
            for (d, &vv) in self.sys.dq.iter_mut().zip(full.iter()) {
                *d += coef * vv;
            }
            // P ← P − v vᵀ (v lies in the null space of the levels above, the range of P,
            // so P stays a projector)
            p.ger(-1.0, &full, &full, 1.0);
        }
        true
    }

    /// A level's Jacobian `jk` restricted to what the levels above leave it: `jk · P` on every
    /// column, or, for a level confined to the columns `cols`, `jk` on those columns times the
    /// projector onto the null space of the levels above restricted to them. `None` when an
    /// SVD fails.
    fn level_jacobian(
        &self,
        jk: DMatrix<f64>,
        cols: Option<&[usize]>,
        projection: &Projection,
        cutoff: f64,
    ) -> Option<DMatrix<f64>> {
        let k = jk.nrows();
        Some(match (cols, &projection.p) {
            (None, None) => jk,
            (None, Some(p)) => jk * p,
            (Some(ca), _) => {
                let na = ca.len();
                let above = &projection.above;
                let mut ps = DMatrix::<f64>::identity(na, na);
                if !above.is_empty() {
                    let b = DMatrix::from_fn(above.len(), na, |r, c| self.sys.j[(above[r], ca[c])]);
                    let bs = svd(&b)?;
                    let bcut = cutoff.max(1e-12) * projection.reference;
                    for (i, &s) in bs.singular_values.iter().enumerate() {
                        if s > bcut {
                            let w = bs.v_t.row(i).transpose();
                            ps.ger(-1.0, &w, &w, 1.0);
                        }
                    }
                }
                DMatrix::from_fn(k, na, |r, c| jk[(r, ca[c])]) * ps
            }
        })
    }

    /// `Σ (q − rest)²` over the unlocked pins, prisms and free translations plus `Σ |v|²` over
    /// the unlocked rotation vectors: what the rest bias lowers.
    pub(crate) fn rest_distance(&self, q: &[f64]) -> f64 {
        let mut d = 0.0;
        for col in &self.layout.cols {
            if let Col::Scalar { dof, .. } | Col::Translation { dof } = *col {
                d += (q[dof] - self.layout.rest[dof]).powi(2);
            }
        }
        for g in &self.layout.groups {
            d += (0..3).map(|k| q[g.dof + k].powi(2)).sum::<f64>();
        }
        d
    }

    /// The step towards the rest pose (per column, conditioned units) from the pose in
    /// `q_trial`: `rest − q` for pins, prisms and free translations, `−v` for a rotation vector
    /// `v` (exactly: `exp(−v)·exp(v)` is the rest orientation).
    pub(crate) fn rest_direction(&self, out: &mut [f64]) {
        let q = &self.fk.q_trial;
        out.iter_mut().for_each(|x| *x = 0.0);
        for (c, col) in self.layout.cols.iter().enumerate() {
            match *col {
                Col::Scalar { dof, .. } | Col::Translation { dof } => {
                    out[c] = (self.layout.rest[dof] - q[dof]) / self.sys.scale[c].max(1e-300);
                }
                Col::Rotation => {}
            }
        }
        for g in &self.layout.groups {
            for k in 0..3 {
                out[g.col + k] = -q[g.dof + k] / self.sys.scale[g.col + k].max(1e-300);
            }
        }
    }

    /// Gradient (per column, conditioned units) at the current pose (a direction is computed
    /// while `q_trial` holds it) of the joint-limit proximity `H = Σ ((q − mid) / half-range)²`
    /// over the limited pins and prisms, and, with `rest_bias`, of `Σ v²` over ball rotation
    /// vectors (pulling them towards rest).
    pub(crate) fn secondary_gradient(&self, rest_bias: bool, out: &mut [f64]) {
        let q = &self.fk.q_trial;
        out.iter_mut().for_each(|x| *x = 0.0);
        for (c, dof, l) in bounded_scalars(&self.layout.cols) {
            let half = 0.5 * (l.hi - l.lo);
            if half > 0.0 {
                out[c] = 2.0 * (q[dof] - 0.5 * (l.hi + l.lo))
                    / (half * half)
                    / self.sys.scale[c].max(1e-300);
            }
        }
        if rest_bias {
            for g in &self.layout.groups {
                for k in 0..3 {
                    out[g.col + k] = 2.0 * q[g.dof + k];
                }
            }
        }
    }
}

/// The null space the task-priority step has left after the levels so far.
struct Projection {
    /// The projector onto it (`None`: the identity, no level yet).
    p: Option<DMatrix<f64>>,
    /// The first level's largest singular value (the scale of the cut-offs; 0 before it).
    reference: f64,
    /// The rows of the levels so far.
    above: Vec<usize>,
}

/// Keeps `dq` (conditioned units), as a step in tangent units (`× scale`), among `fallback`,
/// judged below `below`, in a buffer from `spare`.
fn push_unscaled(
    fallback: &mut Vec<Fallback>,
    spare: &mut Vec<Vec<f64>>,
    dq: &[f64],
    scale: &[f64],
    below: Option<u8>,
) {
    let mut v = take_buffer(spare);
    v.extend(dq.iter().zip(scale).map(|(d, s)| d * s));
    fallback.push(Fallback { below, dq: v });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::goal::Goal;
    use crate::ik::linearized::{run_direction_method, DirectionSearch, NonMonotone};
    use crate::ik::residual::level_floor;
    use crate::ik::search::Search;
    use crate::ik::solver::Problem;
    use crate::ik::test_kit::planar;
    use glam::DVec3;

    /// The fallback directions (here the task-priority step's, one per level above the
    /// lowest, over a long per-frame chase that never settles) reuse the buffers of spent
    /// ones: the pool never holds more than one iteration's worth.
    #[test]
    fn fallback_buffers_are_reused_not_piled_up() {
        let rig = planar(4, 1.0, None);
        // an unreachable tip goal over a lower-level goal for the second joint: the chase
        // keeps iterating (and keeps making fallbacks) for the whole budget
        let goals = [
            Goal::position(4, DVec3::new(9.0, 1.0, 0.0)),
            Goal::position(2, DVec3::new(0.0, 2.0, 0.0)).with_priority(1),
        ];
        let problem = Problem::new(&rig, &goals);
        let mut slot = None;
        let mut q = vec![0.3, -0.2, 0.4, 0.1];
        let mut most = 0;
        for _frame in 0..50 {
            let how = DirectionSearch {
                max_step: 0.5,
                backtracks: 16,
                clamping_loop: true,
                needs_gram: true,
                rest_bias: true,
                nonmonotone: NonMonotone::Off,
            };
            let opts = PriorityOptions {
                max_damping: 0.01,
                threshold: 0.01,
                cutoff: 1e-9,
                rest_gain: 0.1,
                met_below: level_floor(&problem.tolerance),
            };
            let search = Search::budget(8);
            run_direction_method(&mut slot, &problem, &mut q, search, how, 1.0, |ws| {
                ws.prioritized_direction(&opts)
            })
            .expect("valid");
            let ws = slot.as_ref().expect("made");
            most = most.max(ws.spare.len() + ws.fallback.len());
        }
        // two levels and the rest bias: at most two fallbacks alive per direction
        assert!(most <= 2, "{most} fallback buffers after 50 frames");
    }
}
