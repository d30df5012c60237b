//! The Jacobian view: the Jacobian of the current goals at the current pose, its singular
//! values and condition number, and the focus effector's manipulability ellipsoid and columns.

use glam::DVec3;
use nalgebra::DMatrix;

use super::{focus_goal, PoseKey};
use crate::app::document::{Document, GoalMode};
use crate::kinematics::{jacobian, EffectorRows, JacobianSpace};

/// Default display scale of the ellipsoid: it shows the effector displacements for joint steps
/// of this norm (rad, or rig units for prisms).
pub const DEFAULT_DISPLAY_SCALE: f64 = 0.1;
/// Default display scale of the column arrows: each shows the effector displacement when its
/// DOF alone moves by this much (rad, or rig units for prisms). Larger than the ellipsoid's:
/// a single column is much shorter than the largest singular value of many.
pub const DEFAULT_ARROW_SCALE: f64 = 0.4;

/// The focus effector's part of a [`JacobianAnalysis`]: its 3 × n position block.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectorBlock {
    /// Index into `doc.goals`.
    pub goal: usize,
    /// Joint index of the effector.
    pub effector: usize,
    /// Effector position (world).
    pub position: DVec3,
    /// Singular values of the position block, descending (three; missing ones are 0).
    pub sigma: [f64; 3],
    /// Left singular vectors (world directions, unit), in the order of `sigma`.
    pub directions: [DVec3; 3],
    /// The block's columns (how each active DOF moves the effector, per unit of that DOF), in
    /// the analysis' column order.
    pub columns: Vec<DVec3>,
}

/// The Jacobian of the enabled goals at the current pose, and what the lab reads off it.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianAnalysis {
    /// What the ball and free columns differentiate against.
    pub space: JacobianSpace,
    /// Rows (3 per position goal, 6 per pose goal) × the active columns.
    pub matrix: DMatrix<f64>,
    /// "hand_l x", …, "hand_l ωz".
    pub row_labels: Vec<String>,
    /// Pose entry of each column: the unlocked DOFs of joints on some effector's chain.
    pub dofs: Vec<usize>,
    /// DOF names of the columns ([`crate::kinematics::Rig::dof_names`]).
    pub col_labels: Vec<String>,
    /// Singular values, descending (min(rows, cols) of them).
    pub singular_values: Vec<f64>,
    /// σ_max / σ_min, `f64::INFINITY` when rank-deficient.
    pub condition: f64,
    /// Numerical rank (singular values above `σ_max · max(rows, cols) · ε`).
    pub rank: usize,
    /// The focus effector's position block.
    pub effector: Option<EffectorBlock>,
}

/// Condition number and numerical rank of descending singular values.
#[must_use]
pub fn condition_and_rank(sigma: &[f64], rows: usize, cols: usize) -> (f64, usize) {
    let max = sigma.first().copied().unwrap_or(0.0);
    let tol = max * rows.max(cols) as f64 * f64::EPSILON;
    let rank = sigma.iter().filter(|&&s| s > tol).count();
    let min = sigma.last().copied().unwrap_or(0.0);
    let cond = if sigma.is_empty() || rank < sigma.len() || min <= 0.0 {
        f64::INFINITY
    } else {
        max / min
    };
    (cond, rank)
}

fn descending_svd(m: &DMatrix<f64>, compute_u: bool) -> (Vec<f64>, Option<DMatrix<f64>>) {
    if m.nrows() == 0 || m.ncols() == 0 {
        return (Vec::new(), None);
    }
    // checked: nalgebra's SVD can be wrong when vectors are requested (see `ik::svd`)
    let svd = if compute_u {
        match crate::ik::svd::svd(m) {
            Some(d) => nalgebra::SVD {
                u: Some(d.u),
                v_t: None,
                singular_values: d.singular_values,
            },
            None => return (Vec::new(), None),
        }
    } else {
        m.clone().svd(false, false)
    };
    let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
    idx.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let sigma = idx.iter().map(|&i| svd.singular_values[i]).collect();
    let u = svd
        .u
        .map(|u| DMatrix::from_fn(u.nrows(), idx.len(), |r, c| u[(r, idx[c])]));
    (sigma, u)
}

impl JacobianAnalysis {
    /// The analysis of `doc`'s enabled goals at its pose, in `space`; `None` without goals or
    /// without a DOF that moves them.
    #[must_use]
    pub fn of_document(doc: &Document, space: JacobianSpace) -> Option<Self> {
        let rig = doc.rig();
        let goal_idx = doc.enabled_goal_indices();
        if goal_idx.is_empty() {
            return None;
        }
        let rows: Vec<EffectorRows> = goal_idx
            .iter()
            .map(|&k| EffectorRows {
                joint: doc.goals[k].effector,
                point: doc.goals[k].point,
                orientation: doc.goals[k].mode == GoalMode::Pose,
            })
            .collect();
        let full = jacobian(rig, &doc.q, doc.world(), &rows, space);
        let mut row_labels = Vec::with_capacity(full.nrows());
        for r in &rows {
            let name = &rig.joint(r.joint).name;
            for c in ["x", "y", "z"] {
                row_labels.push(format!("{name} {c}"));
            }
            if r.orientation {
                for c in ["ωx", "ωy", "ωz"] {
                    row_labels.push(format!("{name} {c}"));
                }
            }
        }
        let names = rig.dof_names();
        let dofs: Vec<usize> = (0..rig.dof_count())
            .filter(|&d| {
                rig.joint_of_dof(d).is_some_and(|j| {
                    !doc.locked.get(j).copied().unwrap_or(false)
                        && rows.iter().any(|r| rig.is_ancestor_or_self(j, r.joint))
                })
            })
            .collect();
        if dofs.is_empty() {
            return None;
        }
        let matrix = DMatrix::from_fn(full.nrows(), dofs.len(), |r, c| full[(r, dofs[c])]);
        let col_labels = dofs
            .iter()
            .map(|&d| names.get(d).cloned().unwrap_or_else(|| format!("q{d}")))
            .collect();
        let (singular_values, _) = descending_svd(&matrix, false);
        let (condition, rank) =
            condition_and_rank(&singular_values, matrix.nrows(), matrix.ncols());

        let effector = focus_goal(doc).and_then(|k| {
            let slot = goal_idx.iter().position(|&g| g == k)?;
            let row0: usize = rows[..slot].iter().map(EffectorRows::rows).sum();
            let block = matrix.rows(row0, 3).into_owned();
            let (sigma_v, u) = descending_svd(&block, true);
            let u = u?;
            let mut sigma = [0.0; 3];
            let mut directions = [DVec3::ZERO; 3];
            for c in 0..u.ncols().min(3) {
                sigma[c] = sigma_v[c];
                directions[c] = DVec3::new(u[(0, c)], u[(1, c)], u[(2, c)]).normalize_or_zero();
            }
            complete_basis(&mut directions, u.ncols().min(3));
            let columns = (0..block.ncols())
                .map(|c| DVec3::new(block[(0, c)], block[(1, c)], block[(2, c)]))
                .collect();
            let effector = doc.goals[k].effector;
            Some(EffectorBlock {
                goal: k,
                effector,
                position: doc.world()[effector].transform_point3(doc.goals[k].point),
                sigma,
                directions,
                columns,
            })
        });
        Some(Self {
            space,
            matrix,
            row_labels,
            dofs,
            col_labels,
            singular_values,
            condition,
            rank,
            effector,
        })
    }
}

/// Fills `d[known..]` with unit vectors orthogonal to the first `known` (an orthonormal basis).
fn complete_basis(d: &mut [DVec3; 3], known: usize) {
    match known {
        0 => *d = [DVec3::X, DVec3::Y, DVec3::Z],
        1 => {
            let (a, b) = d[0].any_orthonormal_pair();
            d[1] = a;
            d[2] = b;
        }
        2 => d[2] = d[0].cross(d[1]).normalize_or_zero(),
        _ => {}
    }
}

/// The Jacobian window's state.
#[derive(Debug)]
pub struct JacobianState {
    /// Which parameters ball and free columns differentiate against.
    pub space: JacobianSpace,
    /// Draw the focus effector's manipulability ellipsoid.
    pub show_ellipsoid: bool,
    /// Draw the focus effector's Jacobian columns as arrows.
    pub show_arrows: bool,
    /// Ellipsoid scale: it shows the effector displacements for joint steps of this norm (rad,
    /// or rig units for prisms): semi-axes `scale · σᵢ · uᵢ`.
    pub scale: f64,
    /// Arrow scale: arrow `j` is column `j` × this, the effector displacement when DOF `j`
    /// alone moves by `arrow_scale`.
    pub arrow_scale: f64,
    /// The latest analysis (kept while the pose does not change).
    pub analysis: Option<JacobianAnalysis>,
    pub(super) key: Option<(PoseKey, JacobianSpace)>,
}

impl Default for JacobianState {
    fn default() -> Self {
        Self {
            space: JacobianSpace::Coordinates,
            show_ellipsoid: false,
            show_arrows: false,
            scale: DEFAULT_DISPLAY_SCALE,
            arrow_scale: DEFAULT_ARROW_SCALE,
            analysis: None,
            key: None,
        }
    }
}

impl JacobianState {
    /// Recomputes the analysis if the pose, goals, locks or space changed since the last one.
    pub fn refresh(&mut self, doc: &Document) {
        let fresh = self
            .key
            .as_ref()
            .is_some_and(|(k, s)| *s == self.space && k.matches(doc));
        if !fresh {
            self.analysis = JacobianAnalysis::of_document(doc, self.space);
            self.key = Some((PoseKey::of(doc), self.space));
        }
    }
}
