//! Several goals at once: task priorities (a lower level never pulls a higher one off its goal),
//! pole goals for limbs, and the rest bias that keeps redundant chains natural. Each test
//! compares against an answer worked out independently (geometry or brute force).

use std::f64::consts::PI;

use glam::DVec3;
use ik_playground::ik::{
    self, Goal, IkError, LevenbergMarquardt, LmSettings, Method, Problem, SolveOptions, Solver,
    POLE_PRIORITY,
};
use ik_playground::kinematics::{BallLimits, Joint, JointKind, Limits, Rig, Trs};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

use crate::common::{planar, world};

/// The methods with a null space, which take several priority levels.
const LAYERED: &[Method] = &[Method::Lm, Method::Dls, Method::Pinv];

fn converge() -> SolveOptions {
    SolveOptions {
        max_iterations: Some(2000),
        ..SolveOptions::default()
    }
}

/// Tip of a 3-link planar arm at a reachable point; the last joint's origin pulled towards a point
/// it cannot reach while the tip stays. On one level the pull drags the tip away; one level down
/// the tip stays on its goal and the joint ends where geometry says is closest: one link from
/// the tip, towards the point.
#[test]
fn a_lower_level_never_pulls_a_higher_one_off_its_goal() {
    let rig = planar(&[1.0; 3], &[None; 3]);
    let tip = DVec3::new(1.5, 1.0, 0.0);
    let pull = DVec3::new(-2.0, 0.0, 0.0);
    let best_joint = tip + (pull - tip).normalize();
    assert!(best_joint.length() < 2.0, "the two-link base reaches it");
    let best = (pull - tip).length() - 1.0;
    for &method in LAYERED {
        let name = method.name();
        let mut solver = method.solver();
        // one level: a compromise
        let goals = [Goal::position(3, tip), Goal::position(2, pull)];
        let mut q = vec![0.3, 0.4, 0.5];
        ik::solve(
            solver.as_mut(),
            &Problem::new(&rig, &goals),
            &mut q,
            &converge(),
        )
        .expect("solves");
        let w = world(&rig, &q);
        assert!(
            (w[3].translation - tip).length() > 1e-2,
            "{name}: one level trades the tip off"
        );
        // two levels: the tip is met, the joint as close as the tip allows
        let goals = [
            Goal::position(3, tip),
            Goal::position(2, pull).with_priority(1),
        ];
        let mut q = vec![0.3, 0.4, 0.5];
        let r = ik::solve(
            solver.as_mut(),
            &Problem::new(&rig, &goals),
            &mut q,
            &converge(),
        )
        .expect("solves");
        let w = world(&rig, &q);
        let tip_err = (w[3].translation - tip).length();
        let joint_err = (w[2].translation - pull).length();
        assert!(tip_err <= 1e-5, "{name}: tip off by {tip_err} ({r:?})");
        assert!(
            (joint_err - best).abs() <= 1e-3,
            "{name}: joint {joint_err} from the point, best {best}"
        );
        assert!(q.iter().all(|v| v.is_finite()));
    }
}

/// Per-frame steps on a layered problem never make the pose worse level by level: the higher
/// level's cost never rises above what it was unless it was already met.
#[test]
fn layered_steps_are_monotone_level_by_level() {
    let rig = planar(&[1.0; 5], &[None; 5]);
    let mut rng = SmallRng::seed_from_u64(7);
    for &method in LAYERED {
        let name = method.name();
        for _case in 0..20 {
            let goals = [
                Goal::position(
                    5,
                    DVec3::new(
                        rng.random_range(-3.0..3.0),
                        rng.random_range(-3.0..3.0),
                        0.0,
                    ),
                ),
                Goal::position(
                    2,
                    DVec3::new(
                        rng.random_range(-3.0..3.0),
                        rng.random_range(-3.0..3.0),
                        0.0,
                    ),
                )
                .with_priority(2),
            ];
            let p = Problem::new(&rig, &goals);
            let mut q: Vec<f64> = (0..5).map(|_| rng.random_range(-PI..PI)).collect();
            let mut solver = method.solver();
            let mut prev = ik::evaluate(&p, &q, 1.0);
            let floor = 0.5 * (0.5 * p.tolerance.position).powi(2);
            for _frame in 0..30 {
                let r = ik::step(solver.as_mut(), &p, &mut q, 3).expect("steps");
                assert!(q.iter().all(|v| v.is_finite()), "{name}: NaN");
                let now = ik::evaluate(&p, &q, 1.0);
                assert!((r.residual.cost - now.cost).abs() <= 1e-9 * now.cost.max(1e-12));
                assert!(
                    now.levels[0] <= prev.levels[0].max(floor) * (1.0 + 1e-9) + 1e-15,
                    "{name}: level 0 rose from {} to {}",
                    prev.levels[0],
                    now.levels[0]
                );
                prev = now;
            }
        }
    }
}

/// A limb: a ball shoulder, a pin elbow (about x), a hand — the humanoid arm in miniature.
fn limb() -> Rig {
    Rig::new(vec![
        Joint::new(
            "shoulder",
            None,
            Trs::IDENTITY,
            JointKind::Ball {
                limits: BallLimits::FREE,
            },
        ),
        Joint::new(
            "elbow",
            Some(0),
            Trs {
                translation: DVec3::new(0.0, -0.3, 0.0),
                ..Trs::IDENTITY
            },
            JointKind::Revolute {
                axis: DVec3::X,
                limits: Some(Limits { lo: 0.0, hi: 2.8 }),
            },
        ),
        Joint::new(
            "hand",
            Some(1),
            Trs {
                translation: DVec3::new(0.0, -0.25, 0.0),
                ..Trs::IDENTITY
            },
            JointKind::Fixed,
        ),
    ])
    .expect("valid rig")
}

/// Angle between the elbow's and the pole's offsets from the shoulder–hand line.
fn pole_angle(w: &[glam::DAffine3], pole: DVec3) -> f64 {
    let a = w[0].translation;
    let u = (w[2].translation - a).normalize();
    let off = |p: DVec3| {
        let d = p - a;
        d - u * d.dot(u)
    };
    off(w[1].translation).angle_between(off(pole))
}

/// A pole goal on the elbow puts it in the plane of shoulder, hand and pole, on the pole's side,
/// with the hand still on its goal — with the numeric methods and with the analytic two-bone
/// solver, which reads the same goal as its pole vector.
#[test]
fn pole_goals_turn_the_elbow_towards_the_pole() {
    let rig = limb();
    let hand = DVec3::new(0.1, -0.35, 0.2);
    for pole in [
        DVec3::new(0.0, 0.0, -1.0),
        DVec3::new(1.0, -0.2, 0.0),
        DVec3::new(-1.0, 0.3, 0.5),
    ] {
        let goals = [Goal::position(2, hand), Goal::pole(1, pole)];
        assert_eq!(goals[1].priority, POLE_PRIORITY);
        for method in [Method::Lm, Method::Dls, Method::Pinv, Method::TwoBone] {
            let name = method.name();
            let mut solver = method.solver();
            let mut q = vec![0.05, 0.02, 0.01, 0.5];
            ik::solve(
                solver.as_mut(),
                &Problem::new(&rig, &goals),
                &mut q,
                &converge(),
            )
            .expect("solves");
            let w = world(&rig, &q);
            let err = (w[2].translation - hand).length();
            assert!(err <= 1e-5, "{name}: hand off by {err}");
            let angle = pole_angle(&w, pole);
            assert!(
                angle <= 5e-4,
                "{name}: elbow {angle} rad off the pole plane"
            );
        }
    }
}

/// The smallest `|q − rest|²` over all poses of the 3-link arm with its tip at `tip`, by brute
/// force: every first-joint angle on a fine grid, both elbow solutions of the other two links.
fn min_rest_distance(tip: DVec3) -> f64 {
    let mut best = f64::INFINITY;
    let steps = 200_000;
    for i in 0..steps {
        let t1 = -PI + 2.0 * PI * (i as f64) / (steps as f64);
        let base = DVec3::new(t1.cos(), t1.sin(), 0.0);
        let d = tip - base;
        let r = d.length();
        if r > 2.0 {
            continue;
        }
        let c2 = ((r * r - 2.0) / 2.0).clamp(-1.0, 1.0);
        for t3 in [c2.acos(), -c2.acos()] {
            // angle of link 2 in the world, then relative angles
            let phi = d.y.atan2(d.x) - (t3.sin()).atan2(1.0 + t3.cos());
            let wrap = |a: f64| (a + PI).rem_euclid(2.0 * PI) - PI;
            let t2 = wrap(phi - t1);
            best = best.min(t1 * t1 + t2 * t2 + t3 * t3);
        }
    }
    best
}

/// With a rest bias the redundant arm meets its goal with the pose closest to rest.
#[test]
fn the_rest_bias_keeps_redundant_chains_near_rest() {
    let rig = planar(&[1.0; 3], &[None; 3]);
    let tip = DVec3::new(1.2, 1.6, 0.0);
    let want = min_rest_distance(tip);
    let mut lm = LevenbergMarquardt::new(LmSettings {
        rest_bias: 0.5,
        ..LmSettings::default()
    });
    let goals = [Goal::position(3, tip)];
    let p = Problem::new(&rig, &goals);
    let mut q = vec![0.2, 0.2, 0.2];
    let r = ik::solve(&mut lm, &p, &mut q, &converge()).expect("solves");
    assert!(r.converged, "{r:?}");
    let got: f64 = q.iter().map(|v| v * v).sum();
    assert!(
        (got - want).abs() <= 1e-3 * want,
        "|q|² = {got}, the closest pose to rest has {want}"
    );
    // from a start far from rest, plain lm ends on the goal far from rest; with the bias, on the
    // goal and nearer rest
    let far = vec![2.0, -2.5, 2.0];
    let mut q0 = far.clone();
    ik::solve(&mut LevenbergMarquardt::default(), &p, &mut q0, &converge()).expect("solves");
    let plain: f64 = q0.iter().map(|v| v * v).sum();
    let mut q1 = far;
    let r = ik::solve(&mut lm, &p, &mut q1, &converge()).expect("solves");
    assert!(r.converged, "{r:?}");
    let biased: f64 = q1.iter().map(|v| v * v).sum();
    assert!(
        biased < plain - 0.1,
        "biased {biased} vs plain {plain} (best {want})"
    );
}

/// Methods without a null space refuse layered goals with a message instead of mixing levels.
#[test]
fn methods_without_a_null_space_refuse_layered_goals() {
    let rig = planar(&[1.0; 3], &[None; 3]);
    let goals = [
        Goal::position(3, DVec3::new(1.0, 1.0, 0.0)),
        Goal::position(2, DVec3::new(-1.0, 0.0, 0.0)).with_priority(1),
    ];
    let p = Problem::new(&rig, &goals);
    for method in Method::ALL {
        let name = method.name();
        let mut solver: Box<dyn Solver> = method.solver();
        let mut q = vec![0.1; 3];
        let r = ik::step(solver.as_mut(), &p, &mut q, 4);
        if LAYERED.contains(&method) || method == Method::TwoBone {
            // two-bone reads the lower-priority goal, on its mid joint, as its pole
            assert!(r.is_ok(), "{name}: {r:?}");
        } else {
            match r {
                Err(IkError::Unsupported { reason, .. }) => {
                    assert!(reason.contains("priority"), "{name}: {reason}")
                }
                other => panic!("{name}: {other:?}"),
            }
        }
    }
    // a lower-priority goal that is not on the mid joint is no pole
    let off_mid = [
        Goal::position(3, DVec3::new(1.0, 1.0, 0.0)),
        Goal::position(1, DVec3::new(-1.0, 0.0, 0.0)).with_priority(1),
    ];
    let r = ik::step(
        Method::TwoBone.solver().as_mut(),
        &Problem::new(&rig, &off_mid),
        &mut [0.1; 3],
        4,
    );
    match r {
        Err(IkError::Unsupported { reason, .. }) => assert!(reason.contains("pole"), "{reason}"),
        other => panic!("two-bone: {other:?}"),
    }
    let bad = [Goal::position(3, DVec3::ONE).with_priority(9)];
    let err = ik::step(
        &mut LevenbergMarquardt::default(),
        &Problem::new(&rig, &bad),
        &mut [0.0; 3],
        1,
    )
    .expect_err("priority 9 does not exist");
    assert!(err.to_string().contains("priority 9"), "{err}");
}

/// A goal with a root moves only the joints from its root down: a limb on a body, its hand goal
/// and pole both rooted at the shoulder, leaves the body exactly where it was — and a root that
/// is not above the effector is refused.
#[test]
fn rooted_goals_move_only_their_limb() {
    let body = Joint::new(
        "spine",
        None,
        Trs::IDENTITY,
        JointKind::Ball {
            limits: BallLimits::FREE,
        },
    );
    let mut joints = vec![body];
    for j in limb().joints() {
        let mut j = j.clone();
        j.parent = Some(j.parent.map_or(0, |p| p + 1));
        if j.name == "shoulder" {
            j.rest.translation = DVec3::new(0.2, 0.5, 0.0);
        }
        joints.push(j);
    }
    let rig = Rig::new(joints).expect("valid rig");
    let (shoulder, elbow, hand) = (1, 2, 3);
    let w0 = world(&rig, &[0.0; 7]);
    let target = w0[shoulder].translation + DVec3::new(0.1, -0.35, 0.2);
    let pole = w0[shoulder].translation + DVec3::new(1.0, -0.2, 0.0);
    let goals = [
        Goal::position(hand, target).with_root(Some(shoulder)),
        Goal::pole(elbow, pole).with_root(ik::limb_root(&rig, elbow, &[])),
    ];
    assert_eq!(goals[1].root, Some(shoulder));
    for &method in LAYERED {
        let name = method.name();
        let mut solver = method.solver();
        let start = vec![0.1, -0.2, 0.05, 0.05, 0.02, 0.01, 0.5];
        let mut q = start.clone();
        ik::solve(
            solver.as_mut(),
            &Problem::new(&rig, &goals),
            &mut q,
            &converge(),
        )
        .expect("solves");
        // (the ball's rotation vector goes through exp and log: rounding only)
        let moved = (0..3).map(|i| (q[i] - start[i]).abs()).fold(0.0, f64::max);
        assert!(moved <= 1e-12, "{name}: the body moved by {moved}");
        let w = world(&rig, &q);
        assert!((w[hand].translation - target).length() <= 1e-5, "{name}");
        let a = w[shoulder].translation;
        let u = (w[hand].translation - a).normalize();
        let off = |p: DVec3| (p - a) - u * (p - a).dot(u);
        let angle = off(w[elbow].translation).angle_between(off(pole));
        assert!(
            angle <= 5e-4,
            "{name}: elbow {angle} rad off the pole plane"
        );
    }
    let bad = [Goal::position(hand, target).with_root(Some(99))];
    let err = ik::step(
        &mut LevenbergMarquardt::default(),
        &Problem::new(&rig, &bad),
        &mut [0.0; 7],
        1,
    )
    .expect_err("joint 99 is no root");
    assert!(matches!(err, IkError::BadRoot { .. }), "{err}");
}
