//! A checked singular value decomposition.
//!
//! nalgebra's SVD (0.35) sometimes returns wrong singular values or vectors when the vectors
//! are requested — for rank-deficient inputs such as all-ones matrices, and for some full-rank
//! ones (dimforge/nalgebra#1172); the result is still `Some`, and more iterations do not help.
//! A rank-one 3 × 4 Jacobian projected into a null space (the task-priority step) is such an
//! input. So every decomposition is checked by reconstructing the matrix, and one that fails
//! the check is recomputed from the symmetric eigen-decomposition of the smaller Gram matrix
//! (`A Aᵀ` or `Aᵀ A`), whose singular vectors lie exactly in the row and column spaces of `A`.

use nalgebra::{DMatrix, DVector, SymmetricEigen, SVD};

/// `A = U Σ Vᵀ` (thin: `k = min(m, n)` singular values, in no particular order).
#[derive(Clone, Debug)]
pub(crate) struct Svd {
    /// m × k, orthonormal columns (those of zero singular values may be zero instead).
    pub u: DMatrix<f64>,
    pub singular_values: DVector<f64>,
    /// k × n, orthonormal rows (those of zero singular values may be zero instead).
    pub v_t: DMatrix<f64>,
}

/// Relative reconstruction error `‖A − U Σ Vᵀ‖_F / ‖A‖_F`.
#[cfg(test)]
fn reconstruction_error(
    a: &DMatrix<f64>,
    u: &DMatrix<f64>,
    s: &DVector<f64>,
    vt: &DMatrix<f64>,
) -> f64 {
    let mut us = u.clone();
    for (mut col, &sv) in us.column_iter_mut().zip(s.iter()) {
        col *= sv;
    }
    let err = (us * vt - a).norm();
    err / a.norm().max(f64::MIN_POSITIVE)
}

/// Whether `U Σ Vᵀ` is `A`, probed in O(m·n) rather than rebuilt: `Σσ² = ‖A‖²_F`, and
/// `U Σ Vᵀ x = A x` for two fixed, irregular vectors `x` (a wrong decomposition passes both
/// only by a coincidence of measure zero).
fn plausible(a: &DMatrix<f64>, u: &DMatrix<f64>, s: &DVector<f64>, vt: &DMatrix<f64>) -> bool {
    let tol = 1e-10;
    let norm2 = a.norm_squared();
    let ss: f64 = s.iter().map(|v| v * v).sum();
    if (ss - norm2).abs() > tol * norm2 {
        return false;
    }
    let n = a.ncols();
    for phase in [0.61803398875, 0.41421356237] {
        let x = DVector::from_fn(n, |j, _| ((j as f64 + 1.0) * phase * 7.3).sin());
        let want = a * &x;
        let mut y = vt * &x;
        y.component_mul_assign(s);
        let got = u * y;
        if (want - got).norm() > tol * norm2.sqrt() * x.norm() {
            return false;
        }
    }
    true
}

/// The decomposition of `a`, or `None` when `a` holds a non-finite entry.
pub(crate) fn svd(a: &DMatrix<f64>) -> Option<Svd> {
    if a.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let (m, n) = a.shape();
    if m == 0 || n == 0 {
        return Some(Svd {
            u: DMatrix::zeros(m, 0),
            singular_values: DVector::zeros(0),
            v_t: DMatrix::zeros(0, n),
        });
    }
    if a.norm() == 0.0 {
        let k = m.min(n);
        return Some(Svd {
            u: DMatrix::zeros(m, k),
            singular_values: DVector::zeros(k),
            v_t: DMatrix::zeros(k, n),
        });
    }
    if n >= LONG_RATIO * m || m >= LONG_RATIO * n {
        return Some(via_qr(a));
    }
    Some(checked(a))
}

/// From this ratio of the long side to the short one, [`svd`] first reduces the matrix to a
/// square one by a QR decomposition (LAPACK's `dgesvd` switches at about 1.6).
const LONG_RATIO: usize = 2;

/// nalgebra's decomposition, if it passes [`plausible`]; else [`from_gram`].
fn checked(a: &DMatrix<f64>) -> Svd {
    let fast = SVD::new(a.clone(), true, true);
    if let (Some(u), Some(vt)) = (fast.u, fast.v_t) {
        if plausible(a, &u, &fast.singular_values, &vt) {
            return Svd {
                u,
                singular_values: fast.singular_values,
                v_t: vt,
            };
        }
    }
    from_gram(a)
}

/// A long matrix through a QR decomposition of its long side: for a wide `A` (m ≪ n),
/// `Aᵀ = Q R` with `Q` n × m, then the small `Rᵀ = U Σ Wᵀ` gives `A = U Σ (Q W)ᵀ`; a tall one
/// the same way round. The bidiagonalisation and the QR iterations then work on m × m rather
/// than on the long side (snake100's 3 × 100 Jacobians: `pinv` solves in two thirds of the
/// time), and, unlike the Gram matrix, the reduction does not square the condition number.
fn via_qr(a: &DMatrix<f64>) -> Svd {
    let wide = a.nrows() < a.ncols();
    let long = if wide { a.transpose() } else { a.clone() };
    let qr = long.qr();
    let (q, r) = (qr.q(), qr.r());
    if wide {
        let small = checked(&r.transpose());
        Svd {
            u: small.u,
            singular_values: small.singular_values,
            v_t: small.v_t * q.transpose(),
        }
    } else {
        let small = checked(&r);
        Svd {
            u: q * small.u,
            singular_values: small.singular_values,
            v_t: small.v_t,
        }
    }
}

/// The decomposition from the eigen-decomposition of the smaller Gram matrix: for `m ≤ n`,
/// `A Aᵀ = U Σ² Uᵀ` and `vᵢ = Aᵀuᵢ / σᵢ`; otherwise the same through `Aᵀ A`. Singular values
/// below `√ε · σ_max` (which the Gram matrix cannot resolve) come out as 0 with zero vectors
/// beside them.
fn from_gram(a: &DMatrix<f64>) -> Svd {
    let (m, n) = a.shape();
    let wide = m <= n;
    let gram = if wide {
        a * a.transpose()
    } else {
        a.transpose() * a
    };
    let eig = SymmetricEigen::new(gram);
    let lmax = eig.eigenvalues.iter().fold(0.0f64, |x, &v| x.max(v));
    let floor = lmax * 1e-15 * 4.0;
    let k = m.min(n);
    let mut s = DVector::zeros(k);
    let mut u = DMatrix::zeros(m, k);
    let mut vt = DMatrix::zeros(k, n);
    for i in 0..k {
        let lambda = eig.eigenvalues[i];
        if lambda <= floor {
            continue;
        }
        let sigma = lambda.sqrt();
        s[i] = sigma;
        let e = eig.eigenvectors.column(i);
        if wide {
            let v = a.transpose() * e / sigma;
            u.set_column(i, &e);
            vt.set_row(i, &v.transpose());
        } else {
            let w = a * e / sigma;
            u.set_column(i, &w);
            vt.set_row(i, &e.transpose());
        }
    }
    Svd {
        u,
        singular_values: s,
        v_t: vt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    fn check(a: &DMatrix<f64>) {
        let d = svd(a).expect("finite input");
        let err = reconstruction_error(a, &d.u, &d.singular_values, &d.v_t);
        assert!(err <= 1e-7, "reconstruction error {err} for {a}");
        // the vectors of non-zero singular values are orthonormal
        let smax = d.singular_values.iter().fold(0.0f64, |x, &v| x.max(v));
        let live: Vec<usize> = (0..d.singular_values.len())
            .filter(|&i| d.singular_values[i] > 1e-6 * smax)
            .collect();
        for &i in &live {
            for &j in &live {
                let want = if i == j { 1.0 } else { 0.0 };
                let uu = d.u.column(i).dot(&d.u.column(j));
                let vv = d.v_t.row(i).dot(&d.v_t.row(j));
                assert!((uu - want).abs() <= 1e-6, "U not orthonormal: {uu}");
                assert!((vv - want).abs() <= 1e-6, "V not orthonormal: {vv}");
            }
        }
        // Σσ² = ‖A‖²
        let ss: f64 = d.singular_values.iter().map(|s| s * s).sum();
        assert!((ss - a.norm_squared()).abs() <= 1e-9 * a.norm_squared().max(1.0));
    }

    /// The inputs nalgebra gets wrong (dimforge/nalgebra#1172 and the rank-one projected
    /// Jacobian of a limb's pole goal).
    #[test]
    fn known_bad_inputs_decompose_correctly() {
        check(&DMatrix::from_element(3, 5, 1.0));
        check(&DMatrix::from_element(6, 21, 1.0));
        check(&DMatrix::from_row_slice(
            3,
            3,
            &[1., 2., 2., 2., -1., -1., 2., 1., -1.],
        ));
        // J₁·P of the pole test (rank one)
        let j = DMatrix::from_row_slice(
            6,
            4,
            &[
                0.0,
                0.2,
                0.35,
                -0.21161921866994254,
                -0.2,
                0.0,
                0.1,
                0.12340725291650845,
                -0.35,
                -0.1,
                0.0,
                -0.04987941676808165,
                0.0,
                0.07872488540897052,
                0.1747986693347518,
                0.0,
                -0.07872488540897052,
                0.0,
                0.2307548864404491,
                0.0,
                -0.1747986693347518,
                -0.2307548864404491,
                0.0,
                0.0,
            ],
        );
        let j0 = j.rows(0, 3).into_owned();
        let j1 = j.rows(3, 3).into_owned();
        let d0 = svd(&j0).expect("finite");
        let mut p = DMatrix::<f64>::identity(4, 4);
        for i in 0..3 {
            let v = d0.v_t.row(i).transpose();
            p -= &v * v.transpose();
        }
        check(&(j1 * p));
    }

    #[test]
    fn random_matrices_of_every_shape_and_rank() {
        let mut rng = SmallRng::seed_from_u64(11);
        for _ in 0..300 {
            let m = rng.random_range(1..9);
            let n = rng.random_range(1..9);
            let rank = rng.random_range(0..=m.min(n));
            let mut a = DMatrix::zeros(m, n);
            for _ in 0..rank {
                let x = DVector::from_fn(m, |_, _| rng.random_range(-1.0..1.0));
                let y = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
                a += x * y.transpose();
            }
            if rng.random_bool(0.2) {
                // integer entries, ones, zeros: the structured inputs that trip QR iterations
                a = a.map(|v: f64| v.round());
            }
            check(&a);
        }
    }

    /// Long matrices (the QR reduction): Jacobians' shapes (3 × 100, 12 × 46 and their
    /// transposes), full rank and rank-deficient, with nearly parallel rows.
    #[test]
    fn long_matrices_decompose_through_qr() {
        let mut rng = SmallRng::seed_from_u64(5);
        for &(m, n) in &[(3, 100), (12, 46), (6, 13), (1, 7), (100, 3), (46, 12)] {
            for rank in [m.min(n), m.min(n) / 2, 1] {
                let mut a = DMatrix::zeros(m, n);
                for _ in 0..rank {
                    let x = DVector::from_fn(m, |_, _| rng.random_range(-1.0..1.0));
                    let y = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
                    a += x * y.transpose();
                }
                check(&a);
                // a nearly rank-deficient one: two rows (columns) almost equal
                if m >= 2 && n >= 2 {
                    let mut b = a.clone();
                    if m < n {
                        let r0 = b.row(0).into_owned();
                        b.set_row(1, &(r0 * (1.0 + 1e-9)));
                    } else {
                        let c0 = b.column(0).into_owned();
                        b.set_column(1, &(c0 * (1.0 + 1e-9)));
                    }
                    check(&b);
                }
            }
        }
        // against nalgebra's own decomposition of a well-conditioned wide matrix
        let a = DMatrix::from_fn(3, 40, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
        let ascending = |s: &DVector<f64>| {
            let mut v: Vec<f64> = s.iter().copied().collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let ours = ascending(&svd(&a).expect("finite").singular_values);
        let theirs = ascending(&a.clone().svd(false, false).singular_values);
        for (o, t) in ours.iter().zip(&theirs) {
            assert!((o - t).abs() <= 1e-12 * theirs[2], "{ours:?} vs {theirs:?}");
        }
    }

    #[test]
    fn non_finite_input_has_no_decomposition() {
        let mut a = DMatrix::from_element(2, 2, 1.0);
        a[(1, 0)] = f64::NAN;
        assert!(svd(&a).is_none());
    }
}
