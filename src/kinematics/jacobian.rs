//! Jacobians of effector positions (and orientations) with respect to the pose, built column by
//! column from each joint's local derivative, as in the lecture:
//! `∂p/∂q_j = M(0←j−1) · J_j(q_j) · M(j←tip) · x`.
//!
//! In closed form that column is `ω × (p − o)` for a rotation about the world axis `ω` through
//! the joint origin `o`, and the world axis itself for a translation; orientation rows are `ω`
//! (world angular velocity) and zero. Ball and free joints have two parametrisations:
//!
//! * [`JacobianSpace::Coordinates`] — derivatives with respect to the pose entries themselves
//!   (rotation-vector components): the tangent columns times the left Jacobian `J_l(v)`.
//! * [`JacobianSpace::Tangent`] — derivatives with respect to a small rotation `δ` applied as
//!   `exp(v) ← exp(δ) · exp(v)` in the joint frame; this is what the solvers step in, since it
//!   has no singularity anywhere (no gimbal lock, no `|v| = 2π` problem).
//!
//! A mimic follower (`value = m · value(leader) + o`) owns no column: by the chain rule its
//! closed-form column times `m` is added to its leader's column, whenever the follower lies on
//! the effector's path — whether or not the leader does.

use glam::{DAffine3, DMat3, DVec3};
use nalgebra::DMatrix;

use super::rig::{FrameScale, JointKind, Motion, Rig};
use super::so3;

/// One effector's rows in a Jacobian: 3 position rows (of the point `point`, given in the
/// joint's frame — the node frame, after the joint's motion and scale), then 3 orientation rows
/// if `orientation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EffectorRows {
    pub joint: usize,
    /// The effector point in the joint's frame (zero: the joint's origin).
    pub point: DVec3,
    pub orientation: bool,
}

impl EffectorRows {
    /// Rows for the origin of `joint`.
    #[must_use]
    pub fn origin(joint: usize, orientation: bool) -> Self {
        Self {
            joint,
            point: DVec3::ZERO,
            orientation,
        }
    }

    /// The effector point in world space, given the joint's world transform.
    #[must_use]
    pub fn world_point(&self, world: &[DAffine3]) -> DVec3 {
        world[self.joint].transform_point3(self.point)
    }

    /// Number of rows this effector contributes.
    #[must_use]
    pub fn rows(&self) -> usize {
        if self.orientation {
            6
        } else {
            3
        }
    }
}

/// Which parameters the ball/free columns differentiate against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianSpace {
    /// Pose entries (rotation-vector components for ball joints).
    Coordinates,
    /// Small rotations applied on the left of `exp(v)`, in the joint frame.
    Tangent,
}

/// Which rows and columns a Jacobian has, and the joints it depends on — computed once per goal
/// set, reused every iteration.
#[derive(Clone, Debug)]
pub struct JacobianPlan {
    effectors: Vec<EffectorRows>,
    row_offset: Vec<usize>,
    rows: usize,
    /// Pose entry of each column.
    columns: Vec<usize>,
    /// Column of each pose entry, `usize::MAX` if it has none.
    col_of_dof: Vec<usize>,
    /// Joints with at least one column on the path of each effector, root first.
    chains: Vec<Vec<usize>>,
    /// Every joint the effectors depend on (ancestor-closed, increasing).
    fk_joints: Vec<usize>,
    /// Tangent-space columns of each effector as flat ops (the fast path of [`Self::fill`]);
    /// `None` when some frame has a non-uniform scale above it (the general path then runs).
    tangent_ops: Option<Vec<Vec<ColumnOp>>>,
}

/// One tangent-space Jacobian column of one effector: a rotation about `axis` (through the
/// joint origin) or a translation along it, in the joint frame, times `gain`.
#[derive(Clone, Copy, Debug)]
struct ColumnOp {
    col: usize,
    joint: usize,
    /// Index of the principal axis (0..3) when `axis` is ±x/±y/±z, with its sign in `gain`.
    principal: Option<usize>,
    axis: DVec3,
    /// `sign / scale` of a similar frame (rotation) or 1 (translation), times the axis sign.
    gain: f64,
    rotation: bool,
}

fn principal(axis: DVec3) -> Option<(usize, f64)> {
    (0..3).find_map(|i| {
        let mut e = DVec3::ZERO;
        e[i] = 1.0;
        if axis == e {
            Some((i, 1.0))
        } else if axis == -e {
            Some((i, -1.0))
        } else {
            None
        }
    })
}

fn tangent_ops(
    rig: &Rig,
    chains: &[Vec<usize>],
    col_of_dof: &[usize],
) -> Option<Vec<Vec<ColumnOp>>> {
    let mut all = Vec::with_capacity(chains.len());
    for chain in chains {
        let mut ops = Vec::new();
        for &j in chain {
            let FrameScale::Similar { scale, sign } = rig.frame_scale[j] else {
                return None;
            };
            let mut push = |dof: usize, axis: DVec3, rotation: bool, factor: f64| {
                let col = col_of_dof[dof];
                if col == usize::MAX {
                    return;
                }
                let base = factor * if rotation { sign / scale } else { 1.0 };
                let (principal, gain) = match principal(axis) {
                    Some((i, s)) => (Some(i), base * s),
                    None => (None, base),
                };
                ops.push(ColumnOp {
                    col,
                    joint: j,
                    principal,
                    axis,
                    gain,
                    rotation,
                });
            };
            let d = rig.dof_range(j).start;
            match &rig.joint(j).kind {
                JointKind::Fixed => {}
                JointKind::Revolute { axis, .. } => push(d, *axis, true, 1.0),
                JointKind::Prismatic { axis, .. } => push(d, *axis, false, 1.0),
                JointKind::Ball { .. } => {
                    for (a, e) in [DVec3::X, DVec3::Y, DVec3::Z].into_iter().enumerate() {
                        push(d + a, e, true, 1.0);
                    }
                }
                JointKind::Free => {
                    for (a, e) in [DVec3::X, DVec3::Y, DVec3::Z].into_iter().enumerate() {
                        push(d + a, e, false, 1.0);
                        push(d + 3 + a, e, true, 1.0);
                    }
                }
                JointKind::Mimic {
                    motion,
                    axis,
                    mimic,
                    ..
                } => push(
                    rig.dof_range(mimic.leader).start,
                    *axis,
                    *motion == Motion::Revolute,
                    mimic.multiplier,
                ),
            }
        }
        all.push(ops);
    }
    Some(all)
}

impl JacobianPlan {
    /// A plan for `effectors` over the pose entries for which `active(dof)` holds and which
    /// move at least one effector.
    pub fn new(rig: &Rig, effectors: &[EffectorRows], active: impl Fn(usize) -> bool) -> Self {
        let n = rig.len();
        let mut needed = vec![false; n];
        let mut chains = Vec::with_capacity(effectors.len());
        for e in effectors {
            let path = rig.path_to_root(e.joint);
            for &j in &path {
                needed[j] = true;
            }
            chains.push(path);
        }
        // the entries that move some effector: those of the path joints, and the leaders' of
        // the mimic followers on the paths (wherever the leaders are)
        let mut moves = vec![false; rig.dof_count()];
        for (j, &need) in needed.iter().enumerate() {
            if need {
                for d in rig.dof_range(j) {
                    moves[d] = true;
                }
                if let Some(m) = rig.joint(j).kind.mimic() {
                    moves[rig.dof_range(m.leader).start] = true;
                }
            }
        }
        let mut col_of_dof = vec![usize::MAX; rig.dof_count()];
        let mut columns = Vec::new();
        for (d, &mv) in moves.iter().enumerate() {
            if mv && active(d) {
                col_of_dof[d] = columns.len();
                columns.push(d);
            }
        }
        for chain in &mut chains {
            chain.retain(|&j| {
                rig.dof_range(j).any(|d| col_of_dof[d] != usize::MAX)
                    || rig
                        .joint(j)
                        .kind
                        .mimic()
                        .is_some_and(|m| col_of_dof[rig.dof_range(m.leader).start] != usize::MAX)
            });
        }
        let tangent_ops = tangent_ops(rig, &chains, &col_of_dof);
        let mut row_offset = Vec::with_capacity(effectors.len());
        let mut rows = 0;
        for e in effectors {
            row_offset.push(rows);
            rows += e.rows();
        }
        Self {
            effectors: effectors.to_vec(),
            row_offset,
            rows,
            columns,
            col_of_dof,
            tangent_ops,
            chains,
            fk_joints: (0..n).filter(|&j| needed[j]).collect(),
        }
    }

    /// Number of rows (3 or 6 per effector).
    #[must_use]
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns (active pose entries that move some effector).
    #[must_use]
    pub fn cols(&self) -> usize {
        self.columns.len()
    }

    /// Pose entry of each column.
    #[must_use]
    pub fn columns(&self) -> &[usize] {
        &self.columns
    }

    /// Column of pose entry `dof`, if it has one.
    #[must_use]
    pub fn column_of(&self, dof: usize) -> Option<usize> {
        self.col_of_dof
            .get(dof)
            .copied()
            .filter(|&c| c != usize::MAX)
    }

    /// The effectors, in row order.
    #[must_use]
    pub fn effectors(&self) -> &[EffectorRows] {
        &self.effectors
    }

    /// First row of effector `k`.
    #[must_use]
    pub fn row_offset(&self, k: usize) -> usize {
        self.row_offset[k]
    }

    /// Joints whose world transforms the effectors depend on (ancestor-closed, increasing).
    #[must_use]
    pub fn fk_joints(&self) -> &[usize] {
        &self.fk_joints
    }

    /// Fills `out` (resized to rows × cols) with the Jacobian at pose `q`, whose world transforms
    /// and joint frames are `world` and `frames` (from [`super::forward_kinematics_frames`]).
    pub fn fill(
        &self,
        rig: &Rig,
        q: &[f64],
        world: &[DAffine3],
        frames: &[DMat3],
        space: JacobianSpace,
        out: &mut DMatrix<f64>,
    ) {
        let (m, n) = (self.rows, self.columns.len());
        if out.nrows() != m || out.ncols() != n {
            *out = DMatrix::zeros(m, n);
        } else {
            out.fill(0.0);
        }
        let data = out.as_mut_slice();
        if let (JacobianSpace::Tangent, Some(all_ops)) = (space, &self.tangent_ops) {
            self.fill_ops(all_ops, world, frames, data);
            return;
        }
        self.fill_chains(rig, q, world, frames, space, data);
    }

    /// The fast path of [`Self::fill`]: the tangent-space columns from the flat ops, added to
    /// the zeroed column-major `data`.
    #[inline]
    fn fill_ops(
        &self,
        all_ops: &[Vec<ColumnOp>],
        world: &[DAffine3],
        frames: &[DMat3],
        data: &mut [f64],
    ) {
        let m = self.rows;
        for ((k, e), ops) in self.effectors.iter().enumerate().zip(all_ops) {
            let r0 = self.row_offset[k];
            let p = e.world_point(world);
            for op in ops {
                let f = &frames[op.joint];
                let w = match op.principal {
                    Some(i) => f.col(i) * op.gain,
                    None => *f * op.axis * op.gain,
                };
                let (lin, ang) = if op.rotation {
                    (w.cross(p - world[op.joint].translation), w)
                } else {
                    (w, DVec3::ZERO)
                };
                // accumulated: a leader's column also carries its followers' columns
                add_column(data, op.col * m + r0, lin, ang, e.orientation);
            }
        }
    }

    /// The general path of [`Self::fill`]: each effector's chain, joint by joint, in `space`,
    /// added to the zeroed column-major `data`.
    fn fill_chains(
        &self,
        rig: &Rig,
        q: &[f64],
        world: &[DAffine3],
        frames: &[DMat3],
        space: JacobianSpace,
        data: &mut [f64],
    ) {
        let m = self.rows;
        for (k, e) in self.effectors.iter().enumerate() {
            let r0 = self.row_offset[k];
            let p = e.world_point(world);
            for &j in &self.chains[k] {
                let joint = rig.joint(j);
                let frame = frames[j];
                let o = world[j].translation;
                let rot_col = |a: DVec3| rotation_column(&rig.frame_scale[j], frame, a, p - o);
                let off = rig.dof_range(j).start;
                let mut put = |dof: usize, lin: DVec3, ang: DVec3| {
                    let c = self.col_of_dof[dof];
                    if c == usize::MAX {
                        return;
                    }
                    add_column(data, c * m + r0, lin, ang, e.orientation);
                };
                match &joint.kind {
                    JointKind::Fixed => {}
                    JointKind::Revolute { axis, .. } => {
                        let (lin, ang) = rot_col(*axis);
                        put(off, lin, ang);
                    }
                    JointKind::Prismatic { axis, .. } => put(off, frame * *axis, DVec3::ZERO),
                    JointKind::Mimic {
                        motion,
                        axis,
                        mimic,
                        ..
                    } => {
                        let k = mimic.multiplier;
                        let lead = rig.dof_range(mimic.leader).start;
                        match motion {
                            Motion::Revolute => {
                                let (lin, ang) = rot_col(*axis);
                                put(lead, lin * k, ang * k);
                            }
                            Motion::Prismatic => put(lead, frame * *axis * k, DVec3::ZERO),
                        }
                    }
                    JointKind::Ball { .. } | JointKind::Free => {
                        let roff = if matches!(joint.kind, JointKind::Free) {
                            for a in 0..3 {
                                put(off + a, frame.col(a), DVec3::ZERO);
                            }
                            off + 3
                        } else {
                            off
                        };
                        let cols = [rot_col(DVec3::X), rot_col(DVec3::Y), rot_col(DVec3::Z)];
                        match space {
                            JacobianSpace::Tangent => {
                                for (a, (lin, ang)) in cols.into_iter().enumerate() {
                                    put(roff + a, lin, ang);
                                }
                            }
                            JacobianSpace::Coordinates => {
                                let v = DVec3::new(q[roff], q[roff + 1], q[roff + 2]);
                                let jl: DMat3 = so3::left_jacobian(v);
                                for a in 0..3 {
                                    let c = jl.col(a);
                                    let lin = cols[0].0 * c.x + cols[1].0 * c.y + cols[2].0 * c.z;
                                    let ang = cols[0].1 * c.x + cols[1].1 * c.y + cols[2].1 * c.z;
                                    put(roff + a, lin, ang);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Adds a column's position rows `lin` (and orientation rows `ang`, if `orientation`) to
/// column-major `data` from index `base` on.
#[inline]
fn add_column(data: &mut [f64], base: usize, lin: DVec3, ang: DVec3, orientation: bool) {
    data[base] += lin.x;
    data[base + 1] += lin.y;
    data[base + 2] += lin.z;
    if orientation {
        data[base + 3] += ang.x;
        data[base + 4] += ang.y;
        data[base + 5] += ang.z;
    }
}

/// The (position, orientation) column of a rotation about local axis `a` of a joint whose
/// world frame is `frame` (with scale `scale`), for a point at `d` (world) from the joint origin.
#[inline]
fn rotation_column(scale: &FrameScale, frame: DMat3, a: DVec3, d: DVec3) -> (DVec3, DVec3) {
    match *scale {
        FrameScale::Similar { scale, sign } => {
            let w = frame * a * (sign / scale);
            (w.cross(d), w)
        }
        FrameScale::General => {
            let fa = frame * a;
            let local = frame.inverse() * d;
            let w = fa.normalize_or_zero() * frame.determinant().signum();
            (frame * a.cross(local), w)
        }
    }
}

/// The full Jacobian (every pose entry a column) of `effectors` at pose `q`, whose world
/// transforms are `world`.
#[must_use]
pub fn jacobian(
    rig: &Rig,
    q: &[f64],
    world: &[DAffine3],
    effectors: &[EffectorRows],
    space: JacobianSpace,
) -> DMatrix<f64> {
    let plan = JacobianPlan::new(rig, effectors, |_| true);
    let frames: Vec<DMat3> = (0..rig.len())
        .map(|j| match rig.joint(j).parent {
            Some(p) => world[p].matrix3 * rig.rest_rot[j],
            None => rig.rest_rot[j],
        })
        .collect();
    let mut small = DMatrix::zeros(0, 0);
    plan.fill(rig, q, world, &frames, space, &mut small);
    let mut out = DMatrix::zeros(plan.rows(), rig.dof_count());
    for (c, &dof) in plan.columns().iter().enumerate() {
        out.set_column(dof, &small.column(c));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{forward_kinematics, BallLimits, Joint, Trs};
    use glam::DQuat;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    fn rand_unit(rng: &mut SmallRng) -> DVec3 {
        loop {
            let v = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.length() > 0.2 && v.length() < 1.0 {
                return v.normalize();
            }
        }
    }

    fn rand_kind(rng: &mut SmallRng) -> JointKind {
        let axis = if rng.random_bool(0.5) {
            [DVec3::X, DVec3::Y, DVec3::Z, -DVec3::Z][rng.random_range(0..4)]
        } else {
            rand_unit(rng)
        };
        match rng.random_range(0..5) {
            0 => JointKind::Fixed,
            1 => JointKind::Revolute { axis, limits: None },
            2 => JointKind::Prismatic { axis, limits: None },
            3 => JointKind::Ball {
                limits: BallLimits::FREE,
            },
            _ => JointKind::Free,
        }
    }

    /// A random tree of every joint kind, with random rest rotations and (uniform or general)
    /// scales.
    fn rand_rig(rng: &mut SmallRng, n: usize, scale: impl Fn(&mut SmallRng) -> DVec3) -> Rig {
        let mut joints = Vec::new();
        for i in 0..n {
            let parent = if i == 0 {
                None
            } else {
                Some(rng.random_range(i.saturating_sub(3)..i))
            };
            let rest = Trs {
                translation: rand_unit(rng) * rng.random_range(0.1..0.6),
                rotation: DQuat::from_axis_angle(rand_unit(rng), rng.random_range(-3.0..3.0)),
                scale: scale(rng),
            };
            let kind = if i == 0 {
                JointKind::Free
            } else {
                rand_kind(rng)
            };
            joints.push(Joint::new(format!("j{i}"), parent, rest, kind));
        }
        Rig::new(joints).unwrap()
    }

    fn rand_pose(rng: &mut SmallRng, rig: &Rig) -> Vec<f64> {
        let mut q: Vec<f64> = (0..rig.dof_count())
            .map(|_| rng.random_range(-1.2..1.2))
            .collect();
        // keep rotation vectors inside |v| < π
        for (i, j) in rig.joints().iter().enumerate() {
            let r = rig.dof_range(i);
            let rot = match j.kind {
                JointKind::Ball { .. } => Some(r.start),
                JointKind::Free => Some(r.start + 3),
                _ => None,
            };
            if let Some(s) = rot {
                let v = DVec3::new(q[s], q[s + 1], q[s + 2]);
                if v.length() > 2.5 {
                    let w = v * (2.5 / v.length());
                    q[s..s + 3].copy_from_slice(&w.to_array());
                }
            }
        }
        q
    }

    fn effector_state(rig: &Rig, q: &[f64], eff: &EffectorRows) -> (DVec3, DQuat) {
        let mut w = Vec::new();
        forward_kinematics(rig, q, &mut w);
        let e = eff.joint;
        let m = w[e].matrix3;
        // proper rotation of a similarity frame: sign(det) · M / s
        let det = m.determinant();
        let s = det.abs().cbrt();
        let r = m * (det.signum() / s);
        (eff.world_point(&w), DQuat::from_mat3(&r).normalize())
    }

    /// Central differences of position and orientation (as a world angular velocity).
    fn fd_column(
        rig: &Rig,
        q: &[f64],
        e: &EffectorRows,
        perturb: impl Fn(&mut Vec<f64>, f64),
    ) -> (DVec3, DVec3) {
        let h = 1e-6;
        let mut qp = q.to_vec();
        perturb(&mut qp, h);
        let mut qm = q.to_vec();
        perturb(&mut qm, -h);
        let (pp, rp) = effector_state(rig, &qp, e);
        let (pm, rm) = effector_state(rig, &qm, e);
        (
            (pp - pm) / (2.0 * h),
            so3::log(rp * rm.inverse()) / (2.0 * h),
        )
    }

    fn rel_err(a: DVec3, b: DVec3) -> f64 {
        (a - b).length() / (1.0 + b.length())
    }

    fn check_rig(rig: &Rig, rng: &mut SmallRng, orientation: bool) {
        for trial in 0..20 {
            let q = rand_pose(rng, rig);
            let mut world = Vec::new();
            forward_kinematics(rig, &q, &mut world);
            let leaves = rig.leaves();
            // every other trial, points away from the joint origins (bone tips)
            let effs: Vec<EffectorRows> = leaves
                .iter()
                .map(|&joint| EffectorRows {
                    point: if trial % 2 == 1 {
                        DVec3::new(
                            rng.random_range(-0.3..0.3),
                            rng.random_range(-0.3..0.3),
                            rng.random_range(-0.3..0.3),
                        )
                    } else {
                        DVec3::ZERO
                    },
                    ..EffectorRows::origin(joint, orientation)
                })
                .collect();
            let jc = jacobian(rig, &q, &world, &effs, JacobianSpace::Coordinates);
            let jt = jacobian(rig, &q, &world, &effs, JacobianSpace::Tangent);
            let mut row = 0;
            for e in &effs {
                for dof in 0..rig.dof_count() {
                    // coordinates: plain central difference on the pose entry
                    let (fp, fo) = fd_column(rig, &q, e, |q, h| q[dof] += h);
                    let col = |m: &DMatrix<f64>, r: usize| {
                        DVec3::new(m[(r, dof)], m[(r + 1, dof)], m[(r + 2, dof)])
                    };
                    assert!(
                        rel_err(col(&jc, row), fp) <= 1e-6,
                        "coords pos dof {dof}: {} vs {fp}",
                        col(&jc, row)
                    );
                    if orientation {
                        assert!(
                            rel_err(col(&jc, row + 3), fo) <= 1e-6,
                            "coords ori dof {dof}: {} vs {fo}",
                            col(&jc, row + 3)
                        );
                    }
                    // tangent: rotate the ball on the left by a small δ about a frame axis
                    let j = rig.joint_of_dof(dof).unwrap();
                    let r = rig.dof_range(j);
                    let rot_start = match rig.joint(j).kind {
                        JointKind::Ball { .. } => Some(r.start),
                        JointKind::Free => Some(r.start + 3),
                        _ => None,
                    };
                    let (tp, to) = match rot_start {
                        Some(s) if dof >= s => {
                            let a = dof - s;
                            fd_column(rig, &q, e, |q, h| {
                                let v = DVec3::new(q[s], q[s + 1], q[s + 2]);
                                let mut d = DVec3::ZERO;
                                d[a] = h;
                                let w = so3::log(so3::exp(d) * so3::exp(v));
                                q[s..s + 3].copy_from_slice(&w.to_array());
                            })
                        }
                        _ => (fp, fo),
                    };
                    assert!(rel_err(col(&jt, row), tp) <= 1e-6, "tangent pos dof {dof}");
                    if orientation {
                        assert!(
                            rel_err(col(&jt, row + 3), to) <= 1e-6,
                            "tangent ori dof {dof}"
                        );
                    }
                }
                row += e.rows();
            }
        }
    }

    #[test]
    fn every_joint_kind_matches_central_differences() {
        let mut rng = SmallRng::seed_from_u64(2024);
        for _ in 0..10 {
            let rig = rand_rig(&mut rng, 12, |rng| DVec3::splat(rng.random_range(0.5..1.5)));
            check_rig(&rig, &mut rng, true);
        }
    }

    #[test]
    fn mirrored_frames_match_central_differences() {
        let mut rng = SmallRng::seed_from_u64(99);
        for _ in 0..5 {
            let rig = rand_rig(&mut rng, 10, |rng| {
                let s = rng.random_range(0.6..1.4);
                DVec3::new(if rng.random_bool(0.3) { -s } else { s }, s, s)
            });
            check_rig(&rig, &mut rng, true);
        }
    }

    #[test]
    fn non_uniform_scale_position_rows_match_central_differences() {
        let mut rng = SmallRng::seed_from_u64(5);
        for _ in 0..5 {
            let rig = rand_rig(&mut rng, 10, |rng| {
                DVec3::new(
                    rng.random_range(0.5..1.5),
                    rng.random_range(0.5..1.5),
                    rng.random_range(0.5..1.5),
                )
            });
            check_rig(&rig, &mut rng, false);
        }
    }

    /// `rig` with some pin and prism joints turned into mimic followers of other pins and
    /// prisms (anywhere: before or after, on the path or in another branch), with negative and
    /// positive multipliers and non-zero offsets.
    fn with_followers(rig: &Rig, rng: &mut SmallRng) -> Rig {
        use crate::kinematics::{Mimic, Motion};
        let mut joints = rig.joints().to_vec();
        let one_dof: Vec<usize> = (0..joints.len())
            .filter(|&i| joints[i].kind.motion().is_some())
            .collect();
        let mut leaders = Vec::new();
        for &i in &one_dof {
            if leaders.contains(&i) || !rng.random_bool(0.5) {
                continue;
            }
            let candidates: Vec<usize> = one_dof
                .iter()
                .copied()
                .filter(|&l| l != i && joints[l].kind.mimic().is_none())
                .collect();
            if candidates.is_empty() {
                continue;
            }
            let leader = candidates[rng.random_range(0..candidates.len())];
            let (axis, limits) = (joints[i].kind.axis().unwrap(), joints[i].kind.limits());
            let motion = joints[i].kind.motion().unwrap();
            let _ = Motion::Revolute;
            joints[i].kind = JointKind::Mimic {
                motion,
                axis,
                limits,
                mimic: Mimic {
                    leader,
                    multiplier: rng.random_range(-2.0..2.0),
                    offset: rng.random_range(-0.5..0.5),
                },
            };
            leaders.push(leader);
        }
        Rig::new(joints).unwrap()
    }

    #[test]
    fn mimic_followers_match_central_differences() {
        let mut rng = SmallRng::seed_from_u64(77);
        let mut followers = 0;
        for _ in 0..10 {
            let rig = rand_rig(&mut rng, 12, |rng| DVec3::splat(rng.random_range(0.5..1.5)));
            let rig = with_followers(&rig, &mut rng);
            followers += (0..rig.len())
                .filter(|&i| rig.joint(i).kind.mimic().is_some())
                .count();
            check_rig(&rig, &mut rng, true);
        }
        assert!(followers >= 5, "only {followers} followers");
        // the general (non-uniform scale) path too
        for _ in 0..4 {
            let rig = rand_rig(&mut rng, 10, |rng| {
                DVec3::new(
                    rng.random_range(0.5..1.5),
                    rng.random_range(0.5..1.5),
                    rng.random_range(0.5..1.5),
                )
            });
            let rig = with_followers(&rig, &mut rng);
            check_rig(&rig, &mut rng, false);
        }
    }

    /// A gripper: finger2 mimics finger1 (m = −1, o = 0.01) in a sibling branch, and a wrist
    /// pin mimics the shoulder pin on its own path (m = −0.5, o = 0.3).
    fn gripper() -> Rig {
        use crate::kinematics::{Mimic, Motion};
        let at = |x: f64, y: f64, z: f64| Trs {
            translation: DVec3::new(x, y, z),
            ..Trs::IDENTITY
        };
        let pin = JointKind::Revolute {
            axis: DVec3::Z,
            limits: None,
        };
        Rig::new(vec![
            Joint::new("shoulder", None, Trs::IDENTITY, pin),
            Joint::new(
                "wrist",
                Some(0),
                at(1.0, 0.0, 0.0),
                JointKind::Mimic {
                    motion: Motion::Revolute,
                    axis: DVec3::Y,
                    limits: None,
                    mimic: Mimic {
                        leader: 0,
                        multiplier: -0.5,
                        offset: 0.3,
                    },
                },
            ),
            Joint::new(
                "finger1",
                Some(1),
                at(0.2, 0.1, 0.0),
                JointKind::Prismatic {
                    axis: DVec3::Y,
                    limits: None,
                },
            ),
            Joint::new(
                "finger2",
                Some(1),
                at(0.2, -0.1, 0.0),
                JointKind::Mimic {
                    motion: Motion::Prismatic,
                    axis: DVec3::Y,
                    limits: None,
                    mimic: Mimic {
                        leader: 2,
                        multiplier: -1.0,
                        offset: 0.01,
                    },
                },
            ),
            Joint::new("tip2", Some(3), at(0.1, 0.0, 0.0), JointKind::Fixed),
        ])
        .unwrap()
    }

    #[test]
    fn a_follower_moves_its_branch_through_an_off_path_leader() {
        let rig = gripper();
        assert_eq!(rig.dof_count(), 2);
        assert_eq!(rig.dof_names(), ["shoulder", "finger1"]);
        assert_eq!(rig.followers(2), &[3]);
        assert_eq!(rig.joint_value(3, &[0.4, 0.02]), Some(-0.02 + 0.01));
        assert_eq!(rig.joint_value(1, &[0.4, 0.02]), Some(-0.2 + 0.3));
        assert_eq!(rig.joint_value(4, &[0.4, 0.02]), None);
        let mut rng = SmallRng::seed_from_u64(3);
        check_rig(&rig, &mut rng, true);
        // the plan for tip2 has finger1's column although finger1 is not on its path
        let plan = JacobianPlan::new(&rig, &[EffectorRows::origin(4, false)], |_| true);
        assert_eq!(plan.columns(), &[0, 1]);
        let q = [0.4, 0.02];
        let mut world = Vec::new();
        forward_kinematics(&rig, &q, &mut world);
        let j = jacobian(
            &rig,
            &q,
            &world,
            &[EffectorRows::origin(4, false)],
            JacobianSpace::Tangent,
        );
        // finger2 slides along −(its y) as finger1 opens
        let y = world[1].matrix3 * DVec3::Y;
        let col = DVec3::new(j[(0, 1)], j[(1, 1)], j[(2, 1)]);
        assert!((col + y).length() < 1e-12, "{col} vs {}", -y);
        // locking finger1 leaves the finger without a column
        let plan = JacobianPlan::new(&rig, &[EffectorRows::origin(4, false)], |d| d != 1);
        assert_eq!(plan.columns(), &[0]);
    }
}
