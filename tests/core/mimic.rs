//! Mimic joints (URDF's `<mimic>`): every method either solves a reachable goal through a chain
//! with followers — the followers staying `m · leader + o` since they are derived, and the FK
//! residual agreeing with the report — or refuses with a reason that names the coupling.

use glam::DVec3;
use ik_playground::ik::{self, limits, Goal, IkError, Method, Problem, Restarts, SolveOptions};
use ik_playground::kinematics::{Joint, JointKind, Limits, Mimic, Motion, Rig, Trs};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

use crate::common::{at, world};

fn pin(axis: DVec3, lim: f64) -> JointKind {
    JointKind::Revolute {
        axis,
        limits: Limits::new(-lim, lim).ok(),
    }
}

fn follower(motion: Motion, axis: DVec3, leader: usize, multiplier: f64, offset: f64) -> JointKind {
    JointKind::Mimic {
        motion,
        axis,
        limits: None,
        mimic: Mimic {
            leader,
            multiplier,
            offset,
        },
    }
}

/// An arm with a gripper: finger2 (a prism) mimics finger1 in the sibling branch (m = −1,
/// o = 0.05); the goal's effector hangs below finger2, so the leader is off its path.
fn gripper() -> (Rig, usize) {
    let rig = Rig::new(vec![
        Joint::new("base", None, Trs::IDENTITY, pin(DVec3::Z, 3.0)),
        Joint::new("shoulder", Some(0), at(0.0, 0.0, 0.3), pin(DVec3::Y, 2.0)),
        Joint::new("elbow", Some(1), at(0.0, 0.0, 0.5), pin(DVec3::Y, 2.5)),
        Joint::new("hand", Some(2), at(0.0, 0.0, 0.4), JointKind::Fixed),
        Joint::new(
            "finger1",
            Some(3),
            at(0.0, 0.05, 0.1),
            JointKind::Prismatic {
                axis: DVec3::Y,
                limits: Limits::new(-0.3, 0.3).ok(),
            },
        ),
        Joint::new(
            "finger2",
            Some(3),
            at(0.0, -0.05, 0.1),
            follower(Motion::Prismatic, DVec3::Y, 4, -1.0, 0.05),
        ),
        Joint::new("tip2", Some(5), at(0.0, 0.0, 0.08), JointKind::Fixed),
    ])
    .unwrap();
    (rig, 6)
}

/// A planar chain: j1 mimics j0 above it (m = 0.5, o = 0.2), and j2 mimics j3 below it
/// (m = −1.5), before its leader in joint order.
fn coupled_chain() -> (Rig, usize) {
    let rig = Rig::new(vec![
        Joint::new("j0", None, Trs::IDENTITY, pin(DVec3::Z, 3.0)),
        Joint::new(
            "j1",
            Some(0),
            at(0.6, 0.0, 0.0),
            follower(Motion::Revolute, DVec3::Z, 0, 0.5, 0.2),
        ),
        Joint::new(
            "j2",
            Some(1),
            at(0.5, 0.0, 0.0),
            follower(Motion::Revolute, DVec3::Z, 3, -1.5, 0.0),
        ),
        Joint::new("j3", Some(2), at(0.4, 0.0, 0.0), pin(DVec3::Z, 2.0)),
        Joint::new("tip", Some(3), at(0.3, 0.0, 0.0), JointKind::Fixed),
    ])
    .unwrap();
    (rig, 4)
}

/// A reachable target: the effector's place at a random pose inside the limits.
fn target(rig: &Rig, effector: usize, rng: &mut SmallRng) -> DVec3 {
    let (lo, hi) = rig.dof_bounds();
    let q: Vec<f64> = lo
        .iter()
        .zip(&hi)
        .map(|(&l, &h)| rng.random_range(l.max(-2.0) * 0.8..h.min(2.0) * 0.8))
        .collect();
    world(rig, &q)[effector].translation
}

fn check_every_method(rig: &Rig, effector: usize, root: Option<usize>, seed: u64) {
    let mut rng = SmallRng::seed_from_u64(seed);
    for trial in 0..3 {
        let goal = Goal {
            root,
            ..Goal::position(effector, target(rig, effector, &mut rng))
        };
        let goals = [goal];
        let problem = Problem::new(rig, &goals);
        for method in Method::ALL {
            let mut solver = ik::SolverParams::default().build(method);
            let mut q = rig.rest_pose();
            let opts = SolveOptions {
                restarts: Some(Restarts::counted(40, trial)),
                ..SolveOptions::default()
            };
            match ik::solve(solver.as_mut(), &problem, &mut q, &opts) {
                Ok(r) => {
                    assert!(
                        r.converged,
                        "{}: trial {trial} not reached: {r:?}",
                        method.name()
                    );
                    assert!(limits::within_limits(rig, &q, 1e-9));
                    // the report agrees with FK at the returned pose
                    let w = world(rig, &q);
                    let err = (w[effector].translation - goals[0].position).length();
                    assert!(
                        (err - r.residual.position).abs() <= 1e-9,
                        "{}: {err} vs {}",
                        method.name(),
                        r.residual.position
                    );
                    assert!(err <= problem.tolerance.position);
                    // followers sit at m · leader + o
                    for (i, j) in rig.joints().iter().enumerate() {
                        if let Some(m) = j.kind.mimic() {
                            let lead = rig.joint_value(m.leader, &q).unwrap();
                            let v = rig.joint_value(i, &q).unwrap();
                            assert!((v - (m.multiplier * lead + m.offset)).abs() < 1e-15);
                        }
                    }
                }
                Err(IkError::Unsupported { solver, reason }) => {
                    assert!(
                        matches!(method, Method::Ccd | Method::Fabrik | Method::TwoBone),
                        "{solver} refused: {reason}"
                    );
                    assert!(reason.contains("mimics"), "{solver}: {reason}");
                }
                Err(e) => panic!("{}: {e}", method.name()),
            }
        }
    }
}

#[test]
fn a_follower_with_an_off_path_leader_is_solved_or_refused_by_every_method() {
    let (rig, e) = gripper();
    check_every_method(&rig, e, None, 1);
}

#[test]
fn followers_on_their_leaders_path_are_solved_or_refused_by_every_method() {
    let (rig, e) = coupled_chain();
    check_every_method(&rig, e, None, 2);
}

/// A goal whose chain starts below the leader still moves the leader through the follower on
/// its chain (and nothing else above its root).
#[test]
fn a_chain_root_below_the_leader_brings_the_leader_in() {
    let (rig, e) = gripper();
    // the chain is hand..tip2: finger2, whose leader finger1 moves it
    let start = rig.rest_pose();
    let w = world(&rig, &start);
    let goal = Goal {
        root: Some(3),
        ..Goal::position(
            e,
            w[e].translation + w[5].matrix3 * DVec3::new(0.0, 0.1, 0.0),
        )
    };
    let goals = [goal];
    let problem = Problem::new(&rig, &goals);
    assert!(problem.on_chains()[4], "finger1 leads finger2 on the chain");
    assert!(!problem.on_chains()[1]);
    let mut q = start.clone();
    let r = ik::solve(
        ik::SolverParams::default().build(Method::Lm).as_mut(),
        &problem,
        &mut q,
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(r.converged, "{r:?}");
    assert_eq!(&q[..3], &start[..3], "nothing above the root moves");
    assert!((q[3] - (-0.1)).abs() < 1e-6, "finger1 opens: {q:?}");
    // locking the leader leaves nothing to move
    let locked = [false, false, false, false, true, false, false];
    let problem = Problem {
        locked: &locked,
        ..Problem::new(&rig, &goals)
    };
    let mut q = start.clone();
    let r = ik::solve(
        ik::SolverParams::default().build(Method::Lm).as_mut(),
        &problem,
        &mut q,
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(!r.converged);
    assert_eq!(q, start);
    // so does locking the follower: it no longer brings its leader in
    let locked = [false, false, false, false, false, true, false];
    let problem = Problem {
        locked: &locked,
        ..Problem::new(&rig, &goals)
    };
    assert!(!problem.on_chains()[4]);
    let mut q = start.clone();
    let r = ik::solve(
        ik::SolverParams::default().build(Method::Lm).as_mut(),
        &problem,
        &mut q,
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(!r.converged);
    assert_eq!(q, start);
}
