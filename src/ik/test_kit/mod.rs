//! What the solver tests share: random rigs, poses and goals, and property checks that every
//! method must pass (monotone, finite steps within the limits; unreachable goals that settle;
//! reachable goals that are reached; degenerate geometry). The rigs are in [`rigs`].

use glam::{DQuat, DVec3};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

use crate::ik::{self, limits, Goal, Problem, Solver};
use crate::kinematics::{forward_kinematics, BallLimits, Joint, JointKind, Limits, Rig, Trs};

mod rigs;
mod sweeps;
pub use rigs::*;
pub use sweeps::*;

pub fn unit(rng: &mut SmallRng) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if (0.1..1.0).contains(&v.length()) {
            return v.normalize();
        }
    }
}

/// A random tree of every joint kind (pins and prisms with and without limits, balls with
/// cone and twist limits or none, fixed joints, and with `free_root` a free root).
pub fn random_rig(rng: &mut SmallRng, n: usize, free_root: bool) -> Rig {
    let mut joints = Vec::new();
    for i in 0..n {
        let parent = (i > 0).then(|| rng.random_range(i.saturating_sub(2)..i));
        let axis = if rng.random_bool(0.6) {
            [DVec3::X, DVec3::Y, DVec3::Z, -DVec3::X][rng.random_range(0..4)]
        } else {
            unit(rng)
        };
        let lo = rng.random_range(-2.5..0.0);
        let hi = rng.random_range(0.0..2.5);
        let kind = if i == 0 && free_root {
            JointKind::Free
        } else {
            match rng.random_range(0..6) {
                0 => JointKind::Fixed,
                1 | 2 => JointKind::Revolute {
                    axis,
                    limits: rng.random_bool(0.8).then_some(Limits { lo, hi }),
                },
                3 => JointKind::Prismatic {
                    axis,
                    limits: rng.random_bool(0.8).then_some(Limits {
                        lo: lo * 0.1,
                        hi: hi * 0.1,
                    }),
                },
                4 => JointKind::Ball {
                    limits: BallLimits {
                        swing: rng.random_bool(0.7).then(|| rng.random_range(0.2..2.0)),
                        twist: rng.random_bool(0.7).then_some(Limits {
                            lo: lo * 0.5,
                            hi: hi * 0.5,
                        }),
                        twist_axis: unit(rng),
                    },
                },
                _ => JointKind::Ball {
                    limits: BallLimits::FREE,
                },
            }
        };
        let rest = Trs {
            translation: unit(rng) * rng.random_range(0.1..0.4),
            rotation: DQuat::from_axis_angle(unit(rng), rng.random_range(-1.0..1.0)),
            scale: DVec3::ONE,
        };
        joints.push(Joint::new(format!("j{i}"), parent, rest, kind));
    }
    Rig::new(joints).expect("valid random rig")
}

pub fn random_pose(rng: &mut SmallRng, rig: &Rig) -> Vec<f64> {
    let mut q: Vec<f64> = (0..rig.dof_count())
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    limits::project(rig, &mut q);
    q
}

/// Goals on up to three leaves, from FK of a random pose (pushed 5 units away when
/// unreachable); pose goals with probability `pose`.
pub fn random_goals(rng: &mut SmallRng, rig: &Rig, reachable: bool, pose: f64) -> Vec<Goal> {
    let q = random_pose(rng, rig);
    let mut world = Vec::new();
    forward_kinematics(rig, &q, &mut world);
    let leaves = rig.leaves();
    let count = rng.random_range(1..=leaves.len().min(3));
    leaves[..count]
        .iter()
        .map(|&e| {
            let mut p = world[e].translation;
            if !reachable {
                p += unit(rng) * 5.0;
            }
            let w = rng.random_range(0.5..2.0);
            if rng.random_bool(pose) {
                let r = DQuat::from_mat3(&world[e].matrix3).normalize();
                Goal::pose(e, p, r).with_weight(w)
            } else {
                Goal::position(e, p).with_weight(w)
            }
        })
        .collect()
}

pub fn world(rig: &Rig, q: &[f64]) -> Vec<glam::DAffine3> {
    let mut w = Vec::new();
    forward_kinematics(rig, q, &mut w);
    w
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The per-frame step never raises the cost, never returns NaN, never leaves the limits,
/// and never moves a locked joint, on random rigs with reachable and unreachable goals.
pub fn steps_are_monotone_finite_within_limits(
    make: fn() -> Box<dyn Solver>,
    pose: f64,
    seed: u64,
) {
    let mut rng = SmallRng::seed_from_u64(seed);
    for trial in 0..60 {
        let n = rng.random_range(3..14);
        let rig = random_rig(&mut rng, n, trial % 4 == 1);
        let goals = random_goals(&mut rng, &rig, trial % 3 != 0, pose);
        let locked: Vec<bool> = (0..rig.len())
            .map(|_| trial % 2 == 0 && rng.random_bool(0.25))
            .collect();
        let mut problem = Problem::new(&rig, &goals);
        problem.locked = &locked;
        let mut solver = make();
        let mut q = random_pose(&mut rng, &rig);
        let q0 = q.clone();
        let mut prev = f64::INFINITY;
        for frame in 0..40 {
            let r =
                ik::step(solver.as_mut(), &problem, &mut q, 1 + frame % 4).expect("valid input");
            assert!(q.iter().all(|v| v.is_finite()), "trial {trial}: NaN pose");
            assert!(r.residual.cost.is_finite());
            assert!(
                r.residual.cost <= prev * (1.0 + 1e-12) + 1e-300,
                "trial {trial} frame {frame}: cost rose {prev} -> {}",
                r.residual.cost
            );
            let check = ik::evaluate(&problem, &q, 1.0).cost;
            assert!(
                (check - r.residual.cost).abs() <= 1e-9 * (1.0 + check),
                "trial {trial}: reported cost {} but FK gives {check}",
                r.residual.cost
            );
            assert!(
                limits::within_limits(&rig, &q, 1e-9),
                "trial {trial}: limits violated: {q:?}"
            );
            for (j, &l) in locked.iter().enumerate() {
                if l {
                    let d = rig.dof_range(j);
                    assert_eq!(q[d.clone()], q0[d], "trial {trial}: locked joint {j} moved");
                }
            }
            prev = r.residual.cost;
        }
    }
}

/// Unreachable goals: the chase settles (sum of |Δq| over the last 20 of 300 frames).
pub fn unreachable_goals_settle(make: fn() -> Box<dyn Solver>, pose: f64, seed: u64) {
    let mut rng = SmallRng::seed_from_u64(seed);
    for trial in 0..20 {
        let n = rng.random_range(3..10);
        let rig = random_rig(&mut rng, n, false);
        let goals = random_goals(&mut rng, &rig, false, pose);
        let problem = Problem::new(&rig, &goals);
        let mut solver = make();
        let mut q = random_pose(&mut rng, &rig);
        let mut moves = Vec::new();
        for _ in 0..300 {
            let before = q.clone();
            ik::step(solver.as_mut(), &problem, &mut q, 4).expect("valid input");
            moves.push(dist(&before, &q));
        }
        let late: f64 = moves[280..].iter().sum();
        assert!(
            late < 1e-3,
            "trial {trial}: still moving {late} over the last 20 frames"
        );
    }
}

/// A reachable goal on the two-link arm, and the stretched arm for an unreachable one.
pub fn two_link(make: fn() -> Box<dyn Solver>) {
    let rig = planar(2, 1.0, None);
    for target in [
        DVec3::new(0.3, 1.2, 0.0),
        DVec3::new(-1.5, -0.4, 0.0),
        DVec3::new(0.2, 0.1, 0.0),
    ] {
        let goal = [Goal::position(2, target)];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.1, 0.1];
        let r =
            ik::solve(make().as_mut(), &p, &mut q, &ik::SolveOptions::default()).expect("valid");
        assert!(r.converged, "{target}: {r:?}");
        assert!((world(&rig, &q)[2].translation - target).length() <= 1e-5);
    }
    // unreachable: settles on the stretched arm pointing at the goal
    let target = DVec3::new(3.0, 1.0, 0.0);
    let goal = [Goal::position(2, target)];
    let p = Problem::new(&rig, &goal);
    let mut q = vec![0.4, 0.9];
    let mut solver = make();
    let mut moves = Vec::new();
    for _ in 0..300 {
        let before = q.clone();
        ik::step(solver.as_mut(), &p, &mut q, 4).expect("valid");
        moves.push(dist(&before, &q));
    }
    let tip = world(&rig, &q)[2].translation;
    assert!((tip - target.normalize() * 2.0).length() < 1e-3, "{tip}");
    assert!(
        moves[280..].iter().sum::<f64>() < 1e-3,
        "{:?}",
        &moves[280..]
    );
}

/// A random pose strictly inside the limits: pins and prisms in the middle 90 % of their
/// range (unlimited pins in ±π, unlimited prisms in ±0.3), balls within 90 % of their swing
/// cone and twist range (unlimited: swing and twist up to 1.5 rad).
pub fn interior_pose(rng: &mut SmallRng, rig: &Rig) -> Vec<f64> {
    use crate::kinematics::so3;
    let mut q = rig.rest_pose();
    let inner = |rng: &mut SmallRng, l: Option<Limits>, free: f64| {
        let (lo, hi) = l.map_or((-free, free), |l| (l.lo, l.hi));
        let m = 0.05 * (hi - lo);
        rng.random_range(lo + m..=hi - m)
    };
    for (i, j) in rig.joints().iter().enumerate() {
        let r = rig.dof_range(i);
        match &j.kind {
            JointKind::Revolute { limits, .. } => {
                q[r.start] = inner(rng, *limits, std::f64::consts::PI)
            }
            JointKind::Prismatic { limits, .. } => q[r.start] = inner(rng, *limits, 0.3),
            JointKind::Ball { limits } => {
                let tau = limits.twist_axis;
                let perp = (unit(rng) - tau * unit(rng).dot(tau)).normalize_or_zero();
                let perp = if perp == DVec3::ZERO {
                    tau.any_orthonormal_vector()
                } else {
                    perp
                };
                let axis = (perp - tau * perp.dot(tau)).normalize();
                let swing = rng.random_range(0.0..=0.9 * limits.swing.unwrap_or(1.5 / 0.9));
                let twist = inner(rng, limits.twist, 1.5);
                let v = so3::log(
                    DQuat::from_axis_angle(axis, swing) * DQuat::from_axis_angle(tau, twist),
                );
                q[r].copy_from_slice(&v.to_array());
            }
            JointKind::Free | JointKind::Fixed | JointKind::Mimic { .. } => {}
        }
    }
    q
}

/// Goals from FK of random poses inside the limits are reached (with seeded restarts when
/// the first search from the rest pose is not enough).
pub fn reaches_reachable_goals(
    make: fn() -> Box<dyn Solver>,
    rig: &Rig,
    effectors: &[usize],
    pose: bool,
    seed: u64,
    trials: usize,
) {
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut single = 0;
    for trial in 0..trials {
        // a pose strictly inside the limits (a joint exactly at a limit is reachable, but
        // CCD crawls along a ball's twist bound)
        let sample = interior_pose(&mut rng, rig);
        let w = world(rig, &sample);
        let goals: Vec<Goal> = effectors
            .iter()
            .map(|&e| {
                let r = DQuat::from_mat3(&w[e].matrix3).normalize();
                if pose {
                    Goal::pose(e, w[e].translation, r)
                } else {
                    Goal::position(e, w[e].translation)
                }
            })
            .collect();
        let problem = Problem::new(rig, &goals);
        let mut q = rig.rest_pose();
        let r = ik::solve(
            make().as_mut(),
            &problem,
            &mut q,
            &ik::SolveOptions::default(),
        )
        .expect("valid");
        single += usize::from(r.converged);
        if !r.converged {
            // seeded restarts (not against the clock, so the test does not depend on load)
            let mut restart_rng = SmallRng::seed_from_u64(trial as u64);
            let keep = q.clone();
            let reached = (0..200).any(|_| {
                ik::sample_pose(&problem, &keep, &mut restart_rng, &mut q);
                ik::solve(
                    make().as_mut(),
                    &problem,
                    &mut q,
                    &ik::SolveOptions::default(),
                )
                .expect("valid")
                .converged
            });
            assert!(
                reached,
                "trial {trial} ({effectors:?}): not reached in 200 restarts"
            );
        }
        assert!(limits::within_limits(rig, &q, 1e-9));
        assert!(ik::evaluate(&problem, &q, 1.0).within(&problem.tolerance));
    }
    // a good share are reached by the first search already
    assert!(
        single * 4 >= trials,
        "only {single}/{trials} reached without restarts ({effectors:?})"
    );
}

/// Degenerate geometry: a fully stretched start with the goal on the chain's line (ahead,
/// out of reach, and behind the base), two pins sharing an origin, a zero-length bone and
/// an effector on top of a joint: finite, within limits, reached when reachable.
pub fn degenerate_geometry(make: fn() -> Box<dyn Solver>) {
    let pin = |axis: DVec3| JointKind::Revolute {
        axis,
        limits: Some(Limits { lo: -3.0, hi: 3.0 }),
    };
    let rig = Rig::new(vec![
        Joint::new("yaw", None, Trs::IDENTITY, pin(DVec3::Z)),
        // same origin as its parent
        Joint::new("pitch", Some(0), Trs::IDENTITY, pin(DVec3::Y)),
        Joint::new("elbow", Some(1), at(0.5, 0.0, 0.0), pin(DVec3::Y)),
        // zero-length bone
        Joint::new(
            "wrist",
            Some(2),
            at(0.5, 0.0, 0.0),
            JointKind::Ball {
                limits: BallLimits::FREE,
            },
        ),
        Joint::new("knuckle", Some(3), Trs::IDENTITY, pin(DVec3::Z)),
        Joint::new("tip", Some(4), at(0.2, 0.0, 0.0), JointKind::Fixed),
        // an effector on top of its joint
        Joint::new("on_tip", Some(5), Trs::IDENTITY, JointKind::Fixed),
    ])
    .expect("valid");
    let stretched = vec![0.0; rig.dof_count()];
    // on the stretched chain's line: ahead and out of reach, ahead and reachable, behind
    // the base, on the base (a stretched chain is a saddle for these: no NaN, no blow-up,
    // never worse); then off the line: reached
    for (target, reach) in [
        (DVec3::new(1.25, 0.0, 0.0), false),
        (DVec3::new(5.0, 0.0, 0.0), false),
        (DVec3::new(1.0, 0.0, 0.0), false),
        (DVec3::new(-0.8, 0.0, 0.0), false),
        (DVec3::ZERO, false),
        (DVec3::new(0.9, 0.3, 0.1), true),
        (DVec3::new(-0.5, 0.4, 0.2), true),
    ] {
        for eff in [5, 6] {
            let goal = [Goal::position(eff, target)];
            let p = Problem::new(&rig, &goal);
            let start = ik::evaluate(&p, &stretched, 1.0).cost;
            let mut q = stretched.clone();
            let r = ik::solve(make().as_mut(), &p, &mut q, &ik::SolveOptions::default())
                .expect("valid");
            assert!(q.iter().all(|v| v.is_finite()), "{target}: {q:?}");
            assert!(limits::within_limits(&rig, &q, 1e-9));
            assert!(r.residual.cost <= start, "{target}: {r:?}");
            if reach && !r.converged {
                let mut restart_rng = SmallRng::seed_from_u64(5);
                let reached = (0..200).any(|_| {
                    ik::sample_pose(&p, &stretched, &mut restart_rng, &mut q);
                    ik::solve(make().as_mut(), &p, &mut q, &ik::SolveOptions::default())
                        .expect("valid")
                        .converged
                });
                assert!(reached, "{target} on {eff}: {r:?}");
            }
        }
    }
}

/// The reason of an [`ik::IkError::Unsupported`] from the method named `solver` (any other error
/// fails the test).
pub fn unsupported_reason(solver: &str, e: ik::IkError) -> String {
    match e {
        ik::IkError::Unsupported { solver: s, reason } => {
            assert_eq!(s, solver);
            reason
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
}
