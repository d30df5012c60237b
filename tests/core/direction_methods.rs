//! The direction methods' refinements: Jacobian transpose's Barzilai–Borwein step length and
//! conjugate directions, the clamping loop at joint limits, SDLS's lifted clamps next to a
//! solution, and the non-monotone line searches of the pseudo-inverse and SDLS.

use glam::DVec3;
use ik_playground::ik::{
    solve, step_with, Goal, JacobianTranspose, JtSettings, JtStepRule, PinvSettings, Problem,
    PseudoInverse, Residual, SdlsSettings, Search, SelectivelyDampedLeastSquares, SolveOptions,
    Solver, Start,
};
use ik_playground::kinematics::{forward_kinematics, Joint, JointKind, Limits, Rig, Trs};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

use crate::common::planar;

fn tip(rig: &Rig, q: &[f64]) -> DVec3 {
    let mut w = Vec::new();
    forward_kinematics(rig, q, &mut w);
    w[rig.len() - 1].translation
}

fn jt(rule: JtStepRule) -> JacobianTranspose {
    JacobianTranspose::new(JtSettings {
        step_rule: rule,
        ..JtSettings::default()
    })
}

/// A long and two short links: the cost's valley is flat along the long link's joint and steep
/// along the short ones', where steepest descent with the model's (Cauchy) step zig-zags; the
/// Barzilai–Borwein and the Dai–Yuan step lengths, and conjugate directions, follow the valley.
/// Over many goals each reaches the tolerance at least as often, in a fraction of the iterations.
#[test]
fn secant_dai_yuan_and_conjugate_steps_beat_the_model_step_on_an_ill_conditioned_arm() {
    let rig = planar(&[1.0, 0.15, 0.15], &[None, None, None]);
    let run = |rule: JtStepRule| {
        let mut rng = SmallRng::seed_from_u64(7);
        let (mut iterations, mut solved) = (0usize, 0usize);
        for _ in 0..40 {
            let target: Vec<f64> = (0..3).map(|_| rng.random_range(-2.0..2.0)).collect();
            let start: Vec<f64> = (0..3).map(|_| rng.random_range(-2.0..2.0)).collect();
            let goal = [Goal::position(3, tip(&rig, &target))];
            let p = Problem::new(&rig, &goal);
            let opts = SolveOptions {
                max_iterations: Some(3000),
                ..SolveOptions::default()
            };
            let mut q = start.clone();
            let r = solve(&mut jt(rule), &p, &mut q, &opts).expect("valid input");
            iterations += r.iterations;
            if r.converged {
                solved += 1;
                assert!((tip(&rig, &q) - goal[0].position).length() <= 1e-5);
            }
        }
        (iterations, solved)
    };
    let (its_model, ok_model) = run(JtStepRule::Model);
    for rule in [
        JtStepRule::BarzilaiBorwein,
        JtStepRule::DaiYuan,
        JtStepRule::ConjugateGradient,
    ] {
        let (its, ok) = run(rule);
        assert!(
            ok >= ok_model,
            "{rule:?} solved {ok}, the model step {ok_model}"
        );
        assert!(ok >= 36, "{rule:?} solved only {ok} of 40");
        assert!(
            its * 3 <= its_model,
            "{rule:?} took {its} iterations in all, the model step {its_model}"
        );
    }
}

/// Three prisms along nearly parallel axes: the tip moves linearly with the joints, so the
/// cost is exactly quadratic, with curvatures spread over four orders of magnitude. Conjugate
/// directions with the model's exact step reach the minimum in as many iterations as there
/// are joints (round-off allowing one more); steepest descent with the same step zig-zags for
/// thousands (or does not get there in 5 000), and the secant step needs several times as many.
#[test]
fn conjugate_directions_finish_a_quadratic_in_n_iterations() {
    let axes = [
        DVec3::X,
        DVec3::new(1.0, 0.1, 0.0).normalize(),
        DVec3::new(1.0, 0.1, 0.01).normalize(),
    ];
    let mut joints = vec![];
    for (i, axis) in axes.iter().enumerate() {
        joints.push(Joint::new(
            format!("p{i}"),
            i.checked_sub(1),
            Trs::IDENTITY,
            JointKind::Prismatic {
                axis: *axis,
                limits: None,
            },
        ));
    }
    joints.push(Joint::new("tip", Some(2), Trs::IDENTITY, JointKind::Fixed));
    let rig = Rig::new(joints).expect("a valid chain");
    let iterations = |rule: JtStepRule, target: [f64; 3]| {
        let goal = [Goal::position(3, tip(&rig, &target))];
        let p = Problem::new(&rig, &goal);
        let mut q = vec![0.0; 3];
        let opts = SolveOptions {
            max_iterations: Some(5000),
            ..SolveOptions::default()
        };
        let r = solve(&mut jt(rule), &p, &mut q, &opts).expect("valid input");
        if r.converged {
            assert!((tip(&rig, &q) - goal[0].position).length() <= 1e-5);
        }
        r.converged.then_some(r.iterations)
    };
    for target in [[0.3, -0.2, 0.25], [-0.1, 0.4, -0.3], [0.5, -0.4, 0.1]] {
        let cg = iterations(JtStepRule::ConjugateGradient, target).expect("CG converges");
        assert!(cg <= 4, "CG took {cg} iterations to {target:?}");
        if let Some(model) = iterations(JtStepRule::Model, target) {
            assert!(model >= 25 * cg, "the model step took {model}, CG {cg}");
        }
        if let Some(bb) = iterations(JtStepRule::BarzilaiBorwein, target) {
            assert!(bb >= 2 * cg, "Barzilai–Borwein took {bb}, CG {cg}");
        }
    }
}

/// From a pose pressed on a joint limit, one pseudo-inverse iteration with the clamping loop
/// lands (to first order) on the goal whenever the other joints can reach it alone; without
/// the loop the minimum-norm step gives the limited joint a share that the limit then cuts
/// off, and the effector falls short. Over random nearby goals the loop is never worse and is
/// much better where the step pushes the joint out.
#[test]
fn the_clamping_loop_lets_the_free_joints_make_up_for_a_limited_one() {
    let lim = Limits { lo: -0.2, hi: 0.3 };
    let rig = planar(&[1.0, 1.0, 1.0], &[Some(lim), None, None]);
    let mut rng = SmallRng::seed_from_u64(11);
    let start = [0.3, 0.4, 0.5];
    let mut much_better = 0;
    for _ in 0..200 {
        // a goal the free joints reach with the first one where it is
        let target = [
            0.3,
            start[1] + rng.random_range(-0.05..0.05),
            start[2] + rng.random_range(-0.05..0.05),
        ];
        let goal = [Goal::position(3, tip(&rig, &target))];
        let p = Problem::new(&rig, &goal);
        let one_step = |clamping_loop: bool| {
            let mut s = PseudoInverse::new(PinvSettings {
                clamping_loop,
                ..PinvSettings::default()
            });
            let mut q = start.to_vec();
            let r = s
                .search(&p, &mut q, Search::budget(1))
                .expect("valid input");
            assert!(q[0] <= lim.hi && q[0] >= lim.lo);
            r.residual.cost
        };
        let (with, without) = (one_step(true), one_step(false));
        assert!(
            with <= without * (1.0 + 1e-9) + 1e-18,
            "the loop made the step worse: {with} vs {without}"
        );
        if with < 0.01 * without {
            much_better += 1;
        }
    }
    assert!(
        much_better >= 15,
        "the loop helped much on only {much_better} of 200 goals"
    );
}

/// Next to a solution at a nearly stretched arm, SDLS's per-component clamps (γ_i ≪ γ_max in
/// the ill-conditioned direction) would make the last iterations crawl; lifted once the
/// residual is within one γ_max turn, it converges like the pseudo-inverse.
#[test]
fn sdls_converges_fast_next_to_a_stretched_solution() {
    let rig = planar(&[1.0, 1.0], &[None, None]);
    let mut worst = 0;
    for bend in [0.02, 0.01, 0.005, 0.002] {
        for start_bend in [0.05, 0.1, 0.2] {
            let target = [0.4, bend];
            let goal = [Goal::position(2, tip(&rig, &target))];
            let p = Problem::new(&rig, &goal);
            let mut q = vec![0.45, start_bend];
            let mut s = SelectivelyDampedLeastSquares::new(SdlsSettings::default());
            let r = solve(&mut s, &p, &mut q, &SolveOptions::default()).expect("valid input");
            assert!(r.converged, "bend {bend}: {r:?}");
            worst = worst.max(r.iterations);
        }
    }
    // measured: 7 with the clamps lifted, 17 without
    assert!(worst <= 10, "{worst} iterations");
}

/// Every step rule of `jt` keeps the guarantees of every method: each call of `step` leaves
/// the pose finite, inside the limits and no worse than it was, on reachable and unreachable
/// goals alike.
#[test]
fn every_jt_step_rule_is_monotone_finite_and_within_limits() {
    let lim = Limits { lo: -1.0, hi: 1.2 };
    let rig = planar(&[0.5, 0.4, 0.3, 0.2], &[Some(lim); 4]);
    for rule in [
        JtStepRule::Model,
        JtStepRule::BarzilaiBorwein,
        JtStepRule::DaiYuan,
        JtStepRule::ConjugateGradient,
    ] {
        let mut rng = SmallRng::seed_from_u64(3);
        for _ in 0..30 {
            let p = DVec3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                0.0,
            );
            let goal = [Goal::position(4, p)];
            let problem = Problem::new(&rig, &goal);
            let mut q: Vec<f64> = (0..4).map(|_| rng.random_range(lim.lo..lim.hi)).collect();
            let mut solver = jt(rule);
            let mut cost = ik_playground::ik::evaluate(&problem, &q, 1.0).cost;
            for _ in 0..50 {
                ik_playground::ik::step(&mut solver, &problem, &mut q, 3).expect("valid input");
                assert!(q
                    .iter()
                    .all(|v| v.is_finite() && *v >= lim.lo && *v <= lim.hi));
                let now = ik_playground::ik::evaluate(&problem, &q, 1.0).cost;
                assert!(now <= cost * (1.0 + 1e-12), "{rule:?}: {now} after {cost}");
                cost = now;
            }
        }
    }
}

/// Passes every call on to Jacobian transpose, recording the iteration cap it was given.
struct Recording {
    inner: JacobianTranspose,
    caps: Vec<usize>,
}

impl Solver for Recording {
    fn method(&self) -> ik_playground::ik::Method {
        self.inner.method()
    }
    fn search(
        &mut self,
        problem: &Problem,
        q: &mut [f64],
        search: Search<'_>,
    ) -> Result<ik_playground::ik::StepReport, ik_playground::ik::IkError> {
        self.caps.push(search.max_iterations);
        self.inner.search(problem, q, search)
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
    fn max_iterations(&self) -> usize {
        self.inner.max_iterations()
    }
}

/// A solve that names no cap gives each search the method's own (Jacobian transpose, a
/// first-order method, gets more than the Gauss–Newton methods), one that names a cap gives
/// that, and the report never counts more iterations than the cap allows.
#[test]
fn a_solve_without_a_cap_uses_the_methods_own() {
    let rig = planar(&[1.0, 0.3, 0.1], &[None, None, None]);
    let goal = [Goal::position(3, tip(&rig, &[0.9, -1.2, 0.7]))];
    let problem = Problem::new(&rig, &goal);
    let own = JacobianTranspose::default().max_iterations();
    let gauss_newton = PseudoInverse::new(PinvSettings::default()).max_iterations();
    assert!(own > gauss_newton, "jt {own} vs pinv {gauss_newton}");
    for (cap, expect) in [(None, own), (Some(7), 7)] {
        let mut s = Recording {
            inner: JacobianTranspose::default(),
            caps: vec![],
        };
        let mut q = vec![0.1, 0.2, 0.3];
        let opts = SolveOptions {
            max_iterations: cap,
            ..SolveOptions::default()
        };
        let r = solve(&mut s, &problem, &mut q, &opts).expect("valid");
        assert_eq!(s.caps, vec![expect]);
        assert!(r.iterations <= expect);
    }
}

/// Solves one case of the suite's snake10 (read in place from `../shared/bench/suite`) from its
/// seed with `solver`, checks what every search must keep whatever it reaches — the returned
/// pose costs no more than the start, the report is that pose's (not one passed on the way),
/// and no limit is broken — and returns the report; `None` (with a note) where the suite is
/// absent.
fn solve_snake10_case(
    case: usize,
    solver: &mut dyn Solver,
) -> Option<ik_playground::ik::SolveReport> {
    use ik_playground::io::bench::{self, DofMap, Targets};
    let path = crate::common::shared_or_skip("bench/suite/snake10.targets.json")?;
    let targets = Targets::read(&path).expect("the suite's targets");
    let chain = targets.chain_path(&path, &[]).expect("the suite's chain");
    let rig = ik_playground::io::load_rig(&chain)
        .expect("the suite's chain")
        .rig;
    let map = DofMap::new(&rig, &targets.dofs, &path).expect("dofs");
    let effectors = bench::effector_joints(&rig, &targets.effectors, &path).expect("effectors");
    let goals = bench::case_goals(&effectors, targets.mode, &targets.cases[case]);
    let mut problem = Problem::new(&rig, &goals);
    problem.tolerance = targets.tolerance();
    let mut q = rig.rest_pose();
    map.to_rig(&targets.cases[case].seed, &mut q);
    let start = ik_playground::ik::evaluate(&problem, &q, 1.0).cost;
    let r = solve(solver, &problem, &mut q, &SolveOptions::default()).expect("valid");
    assert!(r.residual.cost <= start, "case {case}: {r:?}");
    let again = ik_playground::ik::evaluate(&problem, &q, 1.0);
    assert!((again.cost - r.residual.cost).abs() <= 1e-12 * (1.0 + again.cost));
    assert_eq!(again.within(&problem.tolerance), r.converged);
    assert!(ik_playground::ik::limits::within_limits(&rig, &q, 1e-9));
    if r.converged {
        assert!(r.residual.position <= problem.tolerance.position);
    }
    Some(r)
}

/// Two cases of the suite's snake10 where the monotone pseudo-inverse falls into a two-cycle:
/// a near-singular direction of the straight tail flips sign every iteration, dominates the
/// clamped step, and only a sixteenth of the step lowers the cost, so the search creeps and
/// stalls 0.13–0.27 m from the goal. Comparing with the worse of the last two costs (the
/// default) lets a full step through, and both converge.
#[test]
fn the_non_monotone_search_breaks_the_pseudo_inverses_two_cycle() {
    for case in [7, 85] {
        let run = |nonmonotone: usize| {
            let mut s = PseudoInverse::new(PinvSettings {
                nonmonotone,
                ..PinvSettings::default()
            });
            solve_snake10_case(case, &mut s)
        };
        let Some(monotone) = run(1) else { return };
        assert!(
            !monotone.converged && monotone.residual.position > 0.1,
            "case {case}: {monotone:?}"
        );
        let default = run(PinvSettings::default().nonmonotone).expect("read above");
        assert!(default.converged, "case {case}: {default:?}");
    }
}

/// A case of the suite's snake10 where SDLS's clamped steps, searched monotonically, press the
/// snake into a joint-limit corner (the root joints on their limits, the tail stretched
/// straight, 0.09 m short of the goal) that no descent leaves. With Zhang & Hager's averaged
/// acceptance (the default, η = 0.85) the search may rise a little on the way and converges.
#[test]
fn the_averaged_non_monotone_search_keeps_sdls_out_of_a_limit_corner() {
    let run = |nonmonotone_eta: f64| {
        let mut s = SelectivelyDampedLeastSquares::new(SdlsSettings {
            nonmonotone_eta,
            ..SdlsSettings::default()
        });
        solve_snake10_case(135, &mut s)
    };
    let Some(monotone) = run(0.0) else { return };
    assert!(
        !monotone.converged && monotone.residual.position > 0.05,
        "{monotone:?}"
    );
    let default = run(SdlsSettings::default().nonmonotone_eta).expect("read above");
    assert!(default.converged, "{default:?}");
}

/// `jt`'s step rules remember the last steps; that memory carries over between calls that the
/// caller says continue one another (`Start::Continue`), so that a search split over several
/// calls — the window's chase, one call a frame — takes the same path as one longer search; a
/// fresh start (plain `step`, or a moved goal) forgets it. (Without it every single-iteration
/// step would be plain steepest descent.) The observer of the longer search sees each of its
/// iterations, the last one with the report's residual.
#[test]
fn single_iteration_jt_steps_follow_one_longer_search() {
    let rig = planar(&[1.0, 0.6, 0.4, 0.25, 0.15, 0.1], &[None; 6]);
    for rule in [
        JtStepRule::ConjugateGradient,
        JtStepRule::BarzilaiBorwein,
        JtStepRule::DaiYuan,
    ] {
        let goal = [Goal::position(
            3,
            tip(&rig, &[1.9, -1.2, 0.7, 0.4, -0.9, 1.1]),
        )];
        let p = Problem::new(&rig, &goal);
        let start = [0.2, 0.4, -0.3, 0.1, 0.3, -0.2];
        let mut long = start.to_vec();
        let mut seen = Vec::new();
        let mut observe = |r: &Residual| seen.push(r.cost);
        let one = step_with(
            &mut jt(rule),
            &p,
            &mut long,
            Search::budget(6).observed(&mut observe),
        )
        .expect("valid");
        assert_eq!(one.iterations, 6, "{rule:?}: {one:?}");
        assert_eq!(seen.len(), 6, "{rule:?}: {seen:?}");
        assert_eq!(seen.last(), Some(&one.residual.cost), "{rule:?}");
        assert!(seen.windows(2).all(|w| w[1] <= w[0]), "{rule:?}: {seen:?}");
        let mut solver = jt(rule);
        let mut short = start.to_vec();
        for i in 0..6 {
            let start = if i == 0 {
                Start::Fresh
            } else {
                Start::Continue
            };
            step_with(
                &mut solver,
                &p,
                &mut short,
                Search::budget(1).starting(start),
            )
            .expect("valid");
        }
        for (a, b) in long.iter().zip(&short) {
            assert!((a - b).abs() < 1e-12, "{rule:?}: {long:?} vs {short:?}");
        }
        // the same solver told that every call is a fresh start: the model step alone (memory
        // lost at every call) ends elsewhere
        let mut forgetful = start.to_vec();
        let mut solver_fresh = jt(rule);
        for _ in 0..6 {
            ik_playground::ik::step(&mut solver_fresh, &p, &mut forgetful, 1).expect("valid");
        }
        let apart = long
            .iter()
            .zip(&forgetful)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(apart > 1e-6, "{rule:?}: no memory made no difference");
        // a moved goal: the caller starts afresh, and the step is a new search's
        let moved = [Goal::position(
            3,
            tip(&rig, &[1.7, -1.0, 0.9, 0.2, -0.5, 0.8]),
        )];
        let p2 = Problem::new(&rig, &moved);
        let mut fresh = short.clone();
        ik_playground::ik::step(&mut jt(rule), &p2, &mut fresh, 1).expect("valid");
        step_with(
            &mut solver,
            &p2,
            &mut short,
            Search::budget(1).starting(Start::Fresh),
        )
        .expect("valid");
        assert_eq!(fresh, short, "{rule:?}");
    }
}
