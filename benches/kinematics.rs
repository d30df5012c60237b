//! Criterion benches: forward kinematics, Jacobian and one iteration of each Jacobian method
//! (lm, dls, jt, pinv, sdls) on chains of the ik-bench suite (read from `../shared/bench/suite`,
//! beside the project). CCD and FABRIK: `benches/solvers_ccd_fabrik.rs`.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ik_playground::ik::{self, Method, Problem, Search};
use ik_playground::io::bench::{self, DofMap, Targets};
use ik_playground::kinematics::{forward_kinematics_frames, JacobianPlan, JacobianSpace, Rig};

const CHAINS: &[&str] = &["panda", "snake100", "snake1000", "humanoid"];

fn suite() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/bench/suite")
}

struct Fixture {
    rig: Rig,
    goals: Vec<ik::Goal>,
    q: Vec<f64>,
}

fn fixture(chain: &str) -> Fixture {
    let path = suite().join(format!("{chain}.targets.json"));
    let targets = Targets::read(&path)
        .unwrap_or_else(|e| panic!("the benches need ../shared/bench/suite: {e}"));
    let chain = targets
        .chain_path(&path, &[])
        .unwrap_or_else(|e| panic!("{e}"));
    let rig = ik_playground::io::load_rig(&chain)
        .unwrap_or_else(|e| panic!("{e}"))
        .rig;
    let map = DofMap::new(&rig, &targets.dofs, &path).unwrap_or_else(|e| panic!("{e}"));
    let effectors =
        bench::effector_joints(&rig, &targets.effectors, &path).unwrap_or_else(|e| panic!("{e}"));
    let case = &targets.cases[0];
    let mut q = rig.rest_pose();
    map.to_rig(&case.seed, &mut q);
    Fixture {
        goals: bench::case_goals(&effectors, targets.mode, case),
        rig,
        q,
    }
}

fn benches(c: &mut Criterion) {
    for chain in CHAINS {
        let f = fixture(chain);
        let mut world = Vec::new();
        let mut frames = Vec::new();
        c.bench_with_input(BenchmarkId::new("fk", chain), &f, |b, f| {
            b.iter(|| forward_kinematics_frames(&f.rig, black_box(&f.q), &mut world, &mut frames))
        });
        let rows: Vec<_> = f.goals.iter().map(ik::Goal::rows).collect();
        let plan = JacobianPlan::new(&f.rig, &rows, |_| true);
        forward_kinematics_frames(&f.rig, &f.q, &mut world, &mut frames);
        let mut jac = nalgebra::DMatrix::zeros(0, 0);
        c.bench_with_input(BenchmarkId::new("jacobian", chain), &f, |b, f| {
            b.iter(|| {
                plan.fill(
                    &f.rig,
                    black_box(&f.q),
                    &world,
                    &frames,
                    JacobianSpace::Tangent,
                    &mut jac,
                )
            })
        });
        // one iteration of each Jacobian method, from the same start pose each time
        for method in [
            Method::Lm,
            Method::Dls,
            Method::Jt,
            Method::Pinv,
            Method::Sdls,
        ] {
            let name = method.name();
            let mut solver = method.solver();
            let mut q = f.q.clone();
            c.bench_with_input(
                BenchmarkId::new(format!("{name}_iteration"), chain),
                &f,
                |b, f| {
                    let problem = Problem::new(&f.rig, &f.goals);
                    b.iter(|| {
                        q.copy_from_slice(&f.q);
                        solver.search(&problem, black_box(&mut q), Search::budget(1))
                    })
                },
            );
        }
    }
}

criterion_group! {
    name = kinematics;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = benches
}
criterion_main!(kinematics);
