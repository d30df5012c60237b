//! Rotation helpers on SO(3): exponential and logarithm of rotation vectors, the left and right
//! Jacobians, and the swing–twist split used by ball-joint limits.

use glam::{DMat3, DQuat, DVec3};

/// Rotation `exp(v)` of a rotation vector `v` (axis · angle, rad).
#[must_use]
pub fn exp(v: DVec3) -> DQuat {
    DQuat::from_scaled_axis(v)
}

/// Rotation vector of `q` with angle in `[0, π]` (the shortest one).
#[must_use]
pub fn log(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let s = q.xyz().length();
    if s < 1e-12 {
        // angle ≈ 2 s, axis = xyz / s  ⇒  v ≈ 2 xyz (first order, exact to O(s³))
        return 2.0 * q.xyz();
    }
    let angle = 2.0 * s.atan2(q.w);
    q.xyz() * (angle / s)
}

/// Rotation vector of a rotation matrix (robust near 0 and π).
#[must_use]
pub fn log_mat(m: DMat3) -> DVec3 {
    log(DQuat::from_mat3(&m).normalize())
}

/// Cross-product matrix `[v]×`.
#[must_use]
pub fn hat(v: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    )
}

/// Left Jacobian `J_l(v)`: `exp(v + δ) ≈ exp(J_l(v) δ) · exp(v)`.
#[must_use]
pub fn left_jacobian(v: DVec3) -> DMat3 {
    let th2 = v.length_squared();
    let k = hat(v);
    let (a, b) = if th2 < 1e-10 {
        (0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0)
    } else {
        let th = th2.sqrt();
        ((1.0 - th.cos()) / th2, (th - th.sin()) / (th2 * th))
    };
    DMat3::IDENTITY + k * a + k * k * b
}

/// Inverse of the right Jacobian: `log(exp(φ)·exp(δ)) ≈ φ + J_r⁻¹(φ) δ`.
#[must_use]
pub fn right_jacobian_inv(phi: DVec3) -> DMat3 {
    let th2 = phi.length_squared();
    let k = hat(phi);
    let c = if th2 < 1e-8 {
        1.0 / 12.0 + th2 / 720.0
    } else {
        let th = th2.sqrt();
        1.0 / th2 - (1.0 + th.cos()) / (2.0 * th * th.sin())
    };
    DMat3::IDENTITY + k * 0.5 + k * k * c
}

/// Splits `q = swing · twist` with `twist` a rotation about the unit `axis` and `swing` a
/// rotation about an axis perpendicular to it. Returns `(swing, twist_angle)`, the angle in
/// `(-π, π]`.
#[must_use]
pub fn swing_twist(q: DQuat, axis: DVec3) -> (DQuat, f64) {
    let q = if q.w < 0.0 { -q } else { q };
    let p = axis * q.xyz().dot(axis);
    let twist_angle = 2.0 * p.dot(axis).atan2(q.w);
    let twist = DQuat::from_axis_angle(axis, twist_angle);
    (q * twist.inverse(), wrap_angle(twist_angle))
}

/// `a` wrapped into `(-π, π]`.
#[must_use]
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI;
    if r <= -std::f64::consts::PI {
        r + t
    } else {
        r
    }
}

/// Angle (rad, `[0, π]`) of a unit quaternion's rotation.
#[must_use]
pub fn angle(q: DQuat) -> f64 {
    2.0 * q.xyz().length().atan2(q.w.abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn rand_vec(rng: &mut rand::rngs::SmallRng, r: f64) -> DVec3 {
        DVec3::new(
            rng.random_range(-r..r),
            rng.random_range(-r..r),
            rng.random_range(-r..r),
        )
    }

    #[test]
    fn exp_log_round_trip() {
        let mut rng = rand::rngs::SmallRng::seed_from_u64(7);
        for _ in 0..1000 {
            let v = rand_vec(&mut rng, 1.8);
            if v.length() >= std::f64::consts::PI {
                continue;
            }
            let w = log(exp(v));
            assert!((w - v).length() < 1e-12, "{v} -> {w}");
        }
        assert_eq!(log(DQuat::IDENTITY), DVec3::ZERO);
    }

    #[test]
    fn left_jacobian_matches_finite_differences() {
        let mut rng = rand::rngs::SmallRng::seed_from_u64(11);
        for _ in 0..200 {
            let v = rand_vec(&mut rng, 1.5);
            let jl = left_jacobian(v);
            let h = 1e-6;
            for k in 0..3 {
                let mut e = DVec3::ZERO;
                e[k] = h;
                let dq = exp(v + e) * exp(v - e).inverse();
                let fd = log(dq) / (2.0 * h);
                // exp(v+e) exp(v-e)^-1 ≈ exp(2 J_l e) to second order
                let col = jl.col(k);
                assert!(
                    (fd - col).length() < 1e-6 * (1.0 + col.length()),
                    "{fd} vs {col}"
                );
            }
        }
    }

    #[test]
    fn right_jacobian_inverse_matches_finite_differences() {
        let mut rng = rand::rngs::SmallRng::seed_from_u64(13);
        for _ in 0..200 {
            let phi = rand_vec(&mut rng, 1.5);
            let m = right_jacobian_inv(phi);
            let h = 1e-6;
            for k in 0..3 {
                let mut e = DVec3::ZERO;
                e[k] = h;
                let fd = (log(exp(phi) * exp(e)) - log(exp(phi) * exp(-e))) / (2.0 * h);
                assert!((fd - m.col(k)).length() < 1e-6, "{fd} vs {}", m.col(k));
            }
        }
    }

    #[test]
    fn swing_twist_recomposes() {
        let mut rng = rand::rngs::SmallRng::seed_from_u64(17);
        for _ in 0..500 {
            let q = exp(rand_vec(&mut rng, 1.7));
            let axis = rand_vec(&mut rng, 1.0).normalize();
            let (swing, tw) = swing_twist(q, axis);
            let back = swing * DQuat::from_axis_angle(axis, tw);
            assert!(back.dot(q).abs() > 1.0 - 1e-12);
            // swing moves the axis but has no component about it
            assert!(swing.xyz().dot(axis).abs() < 1e-12);
        }
    }
}
