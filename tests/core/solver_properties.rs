//! Solver invariants on seeded random rigs and goals: every joint kind with limits, position
//! and pose goals, reachable and unreachable. The per-frame step never makes the pose worse,
//! never returns NaN and never leaves the limits; solves with restarts reach reachable goals.

use glam::{DQuat, DVec3};
use ik_playground::ik::{
    self, limits, Goal, LevenbergMarquardt, Method, Problem, Restarts, SolveOptions,
};
use ik_playground::kinematics::{
    forward_kinematics, BallLimits, Joint, JointKind, Limits, Rig, Trs,
};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

use crate::common::{random_goals, random_pose, random_rig, unit};

/// A random limb every method takes: a ball (or a pin) root, a pin elbow, maybe a wrist, a
/// fixed tip, on a random base; random lengths, axes and limits.
fn random_limb(rng: &mut SmallRng) -> Rig {
    let mut joints = Vec::new();
    // `turn`: the axis the rest rotation turns about (random when `None`)
    let add =
        |joints: &mut Vec<Joint>, kind, length: f64, turn: Option<DVec3>, rng: &mut SmallRng| {
            let parent = joints.len().checked_sub(1);
            let axis = turn.unwrap_or_else(|| unit(rng));
            let rest = Trs {
                translation: unit(rng) * length,
                rotation: DQuat::from_axis_angle(axis, rng.random_range(-0.5..0.5)),
                scale: DVec3::ONE,
            };
            joints.push(Joint::new(format!("l{}", joints.len()), parent, rest, kind));
        };
    let hinge = unit(rng);
    let pin = |rng: &mut SmallRng, axis| JointKind::Revolute {
        axis,
        limits: rng.random_bool(0.7).then(|| Limits {
            lo: rng.random_range(-2.5..0.0),
            hi: rng.random_range(0.0..2.5),
        }),
    };
    if rng.random_bool(0.5) {
        add(&mut joints, JointKind::Fixed, 0.3, None, rng);
    }
    let ball_root = rng.random_bool(0.7);
    let root = if ball_root {
        JointKind::Ball {
            limits: BallLimits::FREE,
        }
    } else {
        pin(rng, hinge)
    };
    add(&mut joints, root, 0.2, None, rng);
    // a pin root's hinge stays parallel to the elbow's (the planar arm)
    let elbow = pin(rng, hinge);
    let turn = (!ball_root).then_some(hinge);
    add(&mut joints, elbow, rng.random_range(0.2..0.5), turn, rng);
    if rng.random_bool(0.3) {
        let wrist = JointKind::Ball {
            limits: BallLimits::FREE,
        };
        add(&mut joints, wrist, rng.random_range(0.2..0.5), None, rng);
    }
    add(
        &mut joints,
        JointKind::Fixed,
        rng.random_range(0.1..0.4),
        None,
        rng,
    );
    Rig::new(joints).expect("valid limb")
}

/// A random rig and goals for `method`: [`random_rig`] with [`random_goals`], or where the
/// method refuses those, a [`random_limb`] with one position goal on its tip.
fn random_case(rng: &mut SmallRng, method: Method, n: usize, reachable: bool) -> (Rig, Vec<Goal>) {
    let rig = random_rig(rng, n);
    let goals = random_goals(rng, &rig, reachable);
    if method.solver().check(&Problem::new(&rig, &goals)).is_ok() {
        return (rig, goals);
    }
    let rig = random_limb(rng);
    let q = random_pose(rng, &rig);
    let mut world = Vec::new();
    forward_kinematics(&rig, &q, &mut world);
    let tip = rig.len() - 1;
    let mut p = world[tip].translation;
    if !reachable {
        p += unit(rng) * 5.0;
    }
    (rig, vec![Goal::position(tip, p)])
}

#[test]
fn step_is_monotone_finite_and_within_limits() {
    for method in Method::ALL {
        let name = method.name();
        assert_eq!(step_properties(method), 60, "{name}: every case runs");
    }
}

fn step_properties(method: Method) -> usize {
    let name = method.name();
    let mut rng = SmallRng::seed_from_u64(0x1cab);
    let mut ran = 0;
    for trial in 0..60 {
        let n = rng.random_range(3..14);
        let (rig, goals) = random_case(&mut rng, method, n, trial % 3 != 0);
        let problem = Problem::new(&rig, &goals);
        let mut solver = method.solver();
        solver
            .check(&problem)
            .unwrap_or_else(|e| panic!("{name} trial {trial} refuses a limb: {e}"));
        let mut q = random_pose(&mut rng, &rig);
        let mut prev = f64::INFINITY;
        for frame in 0..40 {
            let r =
                ik::step(solver.as_mut(), &problem, &mut q, 1 + frame % 4).expect("valid input");
            assert!(
                q.iter().all(|v| v.is_finite()),
                "{name} trial {trial}: NaN pose"
            );
            assert!(r.residual.cost.is_finite());
            assert!(
                r.residual.cost <= prev * (1.0 + 1e-12) + 1e-300,
                "{name} trial {trial}: cost rose {prev} -> {}",
                r.residual.cost
            );
            assert!(
                limits::within_limits(&rig, &q, 1e-9),
                "trial {trial}: limits violated: {q:?}"
            );
            prev = r.residual.cost;
        }
        ran += 1;
    }
    ran
}

#[test]
fn unreachable_goals_settle() {
    for method in Method::ALL {
        let name = method.name();
        assert_eq!(settles(method), 20, "{name}: every case runs");
    }
}

fn settles(method: Method) -> usize {
    let name = method.name();
    let mut rng = SmallRng::seed_from_u64(77);
    let mut ran = 0;
    for trial in 0..20 {
        let n = rng.random_range(3..10);
        let (rig, goals) = random_case(&mut rng, method, n, false);
        let problem = Problem::new(&rig, &goals);
        let mut solver = method.solver();
        solver
            .check(&problem)
            .unwrap_or_else(|e| panic!("{name} trial {trial} refuses a limb: {e}"));
        let mut q = random_pose(&mut rng, &rig);
        let mut moves = Vec::new();
        for _ in 0..300 {
            let before = q.clone();
            ik::step(solver.as_mut(), &problem, &mut q, 4).expect("valid input");
            moves.push(
                before
                    .iter()
                    .zip(&q)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt(),
            );
        }
        let late: f64 = moves[280..].iter().sum();
        assert!(
            late < 1e-3,
            "{name} trial {trial}: still moving {late} rad over the last 20 frames"
        );
        ran += 1;
    }
    ran
}

#[test]
fn solve_with_restarts_reaches_reachable_goals() {
    let mut rng = SmallRng::seed_from_u64(4242);
    let (mut solved, mut total) = (0, 0);
    for trial in 0..60 {
        let n = rng.random_range(3..12);
        let rig = random_rig(&mut rng, n);
        let goals = random_goals(&mut rng, &rig, true);
        let problem = Problem::new(&rig, &goals);
        let mut q = random_pose(&mut rng, &rig);
        let opts = SolveOptions {
            restarts: Some(Restarts::counted(100, trial)),
            ..SolveOptions::default()
        };
        let r = ik::solve(&mut LevenbergMarquardt::default(), &problem, &mut q, &opts)
            .expect("valid input");
        assert!(limits::within_limits(&rig, &q, 1e-9));
        let check = ik::evaluate(&problem, &q, 1.0);
        assert_eq!(
            r.converged,
            check.within(&problem.tolerance),
            "trial {trial}: report disagrees with FK"
        );
        solved += usize::from(r.converged);
        total += 1;
    }
    assert!(
        solved * 100 >= total * 95,
        "only {solved}/{total} reachable goal sets solved"
    );
}

#[test]
fn non_finite_goals_are_rejected_with_a_message() {
    for method in Method::ALL {
        rejects_non_finite(method);
    }
}

fn rejects_non_finite(method: Method) {
    let name = method.name();
    let mut rng = SmallRng::seed_from_u64(1);
    let rig = random_rig(&mut rng, 5);
    let leaf = rig.leaves()[0];
    for bad in [
        Goal::position(leaf, DVec3::new(f64::NAN, 0.0, 0.0)),
        Goal::position(leaf, DVec3::new(0.0, f64::INFINITY, 0.0)),
        Goal::pose(leaf, DVec3::ZERO, DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0)),
        Goal::position(leaf, DVec3::ZERO).with_weight(f64::NAN),
    ] {
        let goals = [bad];
        let problem = Problem::new(&rig, &goals);
        let mut q = rig.rest_pose();
        let mut solver = method.solver();
        let err = ik::step(solver.as_mut(), &problem, &mut q, 4).expect_err("must reject");
        assert!(err.to_string().contains("goal 0"), "{name}: {err}");
    }
}

/// Limited ball joints are an active set: a shoulder or clavicle sitting on its swing cone
/// must not stop the rest of the arm from reaching (the built-in humanoid has cone and twist
/// limits on every ball).
#[test]
fn limited_balls_do_not_stall_the_humanoid() {
    let rig = ik_playground::io::builtin::generate("humanoid").expect("built-in humanoid");
    let find = |n: &str| rig.find(n).expect("joint");
    let cases = [
        [(0.55, 1.25, 0.25), (-0.45, 1.6, 0.2)],
        [(0.35, 1.65, 0.3), (-0.6, 1.2, 0.15)],
        [(0.3, 1.1, 0.35), (-0.3, 1.1, 0.35)],
    ];
    for (i, [l, r]) in cases.into_iter().enumerate() {
        let goals = [
            Goal::position(find("hand_l"), DVec3::new(l.0, l.1, l.2)),
            Goal::position(find("hand_r"), DVec3::new(r.0, r.1, r.2)),
            Goal::position(find("foot_l"), DVec3::new(0.09, 0.04, 0.14)),
            Goal::position(find("foot_r"), DVec3::new(-0.09, 0.04, 0.14)),
        ];
        let problem = Problem::new(&rig, &goals);
        let mut q = rig.rest_pose();
        let r = ik::solve(
            &mut LevenbergMarquardt::default(),
            &problem,
            &mut q,
            &SolveOptions::default(),
        )
        .expect("valid");
        assert!(r.converged, "case {i}: {r:?}");
        assert!(limits::within_limits(&rig, &q, 1e-9));
    }
}

/// Limits that are finite but huge (`±1e308`, wider than an f64 can measure) are a range like
/// any other: no method panics, with or without restarts, and the pose stays finite.
#[test]
fn huge_finite_limits_never_panic_any_method() {
    let huge = Some(Limits {
        lo: -1e308,
        hi: 1e308,
    });
    let link = |i: usize, kind| {
        let rest = Trs {
            translation: if i == 0 { DVec3::ZERO } else { DVec3::X * 0.3 },
            ..Trs::IDENTITY
        };
        Joint::new(format!("j{i}"), i.checked_sub(1), rest, kind)
    };
    let rig = Rig::new(vec![
        link(
            0,
            JointKind::Revolute {
                axis: DVec3::Z,
                limits: huge,
            },
        ),
        link(
            1,
            JointKind::Revolute {
                axis: DVec3::Z,
                limits: huge,
            },
        ),
        link(
            2,
            JointKind::Prismatic {
                axis: DVec3::X,
                limits: huge,
            },
        ),
        link(
            3,
            JointKind::Revolute {
                axis: DVec3::Z,
                limits: huge,
            },
        ),
        link(4, JointKind::Fixed),
    ])
    .expect("a valid chain");
    let tip = rig.len() - 1;
    let mut ran = 0;
    for method in Method::ALL {
        let name = method.name();
        for target in [DVec3::new(0.4, 0.5, 0.0), DVec3::new(40.0, 0.0, 0.0)] {
            let goals = [Goal::position(tip, target)];
            let problem = Problem::new(&rig, &goals);
            let mut solver = method.solver();
            if solver.check(&problem).is_err() {
                continue; // (two-bone wants two bones)
            }
            let mut q = rig.rest_pose();
            ik::step(solver.as_mut(), &problem, &mut q, 4).expect("a step");
            assert!(q.iter().all(|v| v.is_finite()), "{name}: {q:?}");
            let opts = SolveOptions {
                restarts: Some(Restarts::counted(20, 7)),
                ..SolveOptions::default()
            };
            ik::solve(solver.as_mut(), &problem, &mut q, &opts).expect("a solve");
            assert!(q.iter().all(|v| v.is_finite()), "{name}: {q:?}");
            assert!(limits::within_limits(&rig, &q, 1e-9), "{name}");
            ran += 1;
        }
    }
    assert!(ran >= 2 * (Method::ALL.len() - 1), "only {ran} cases ran");
}

/// A goal on a point off its joint's origin (a childless bone's tip) is reached by that point,
/// by every method that takes the problem, single seed and with restarts.
#[test]
fn goals_on_bone_tips_are_reached_by_the_tip() {
    let pin = |axis| JointKind::Revolute {
        axis,
        limits: Some(Limits { lo: -2.5, hi: 2.5 }),
    };
    let link = |i: usize, parent: Option<usize>, t: DVec3, kind| {
        Joint::new(
            format!("j{i}"),
            parent,
            Trs {
                translation: t,
                ..Trs::IDENTITY
            },
            kind,
        )
    };
    // a ball root, a pin elbow, and a ball "hand" with no child: its tip is the grabbed point
    let rig = Rig::new(vec![
        link(
            0,
            None,
            DVec3::ZERO,
            JointKind::Ball {
                limits: BallLimits::FREE,
            },
        ),
        link(1, Some(0), DVec3::Y * 0.4, pin(DVec3::Z)),
        link(
            2,
            Some(1),
            DVec3::Y * 0.35,
            JointKind::Ball {
                limits: BallLimits::FREE,
            },
        ),
    ])
    .expect("valid");
    let tip = DVec3::Y * 0.2;
    let mut rng = SmallRng::seed_from_u64(5);
    let mut ran = 0;
    for method in Method::ALL {
        let name = method.name();
        for trial in 0..6 {
            // a target made by FK of a random pose, so it is reachable
            let truth = random_pose(&mut rng, &rig);
            let mut w = Vec::new();
            forward_kinematics(&rig, &truth, &mut w);
            let target = w[2].transform_point3(tip);
            let goals = [Goal::position(2, target).with_point(tip)];
            let problem = Problem::new(&rig, &goals);
            let mut solver = method.solver();
            if solver.check(&problem).is_err() {
                continue;
            }
            let mut q = rig.rest_pose();
            let opts = SolveOptions {
                restarts: Some(Restarts::counted(50, trial)),
                ..SolveOptions::default()
            };
            let r = ik::solve(solver.as_mut(), &problem, &mut q, &opts).expect("solves");
            forward_kinematics(&rig, &q, &mut w);
            let got = w[2].transform_point3(tip);
            let check = ik::evaluate(&problem, &q, 1.0);
            assert_eq!(r.converged, check.within(&problem.tolerance), "{name}");
            if r.converged {
                assert!(
                    (got - target).length() <= problem.tolerance.position * 1.01,
                    "{name}"
                );
            }
            assert!(
                r.converged || method == Method::TwoBone,
                "{name} trial {trial}: {r:?}"
            );
            ran += 1;
        }
    }
    assert!(ran >= 6 * (Method::ALL.len() - 1), "only {ran} cases ran");
}

/// A goal's chain root: only the joints from the root down to the effector move, for every
/// method, restarts included.
#[test]
fn nothing_above_a_goals_chain_root_moves() {
    let mut rng = SmallRng::seed_from_u64(11);
    let mut ran = 0;
    for trial in 0..8 {
        let rig = random_rig(&mut rng, 9);
        let leaf = *rig.leaves().last().expect("a leaf");
        let path = rig.path_to_root(leaf);
        // the chain starts half way down the path
        let root = path[path.len() / 2];
        let mut q0 = random_pose(&mut rng, &rig);
        limits::project(&rig, &mut q0);
        let mut w = Vec::new();
        forward_kinematics(&rig, &q0, &mut w);
        let target = w[leaf].translation + DVec3::new(0.05, -0.03, 0.02);
        let goals = [Goal::position(leaf, target).with_root(Some(root))];
        let problem = Problem::new(&rig, &goals);
        for method in Method::ALL {
            let name = method.name();
            let mut solver = method.solver();
            if solver.check(&problem).is_err() {
                continue;
            }
            let mut q = q0.clone();
            let opts = SolveOptions {
                restarts: Some(Restarts::counted(20, trial)),
                ..SolveOptions::default()
            };
            ik::solve(solver.as_mut(), &problem, &mut q, &opts).expect("solves");
            for j in 0..rig.len() {
                let on_chain = rig.is_ancestor_or_self(root, j) && rig.is_ancestor_or_self(j, leaf);
                if !on_chain {
                    for d in rig.dof_range(j) {
                        assert_eq!(q[d], q0[d], "{name} trial {trial}: joint {j} moved");
                    }
                }
            }
            ran += 1;
        }
    }
    assert!(ran >= 8 * 5, "only {ran} cases ran");
}
