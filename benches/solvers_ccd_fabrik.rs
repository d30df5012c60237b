//! Criterion benches of the CCD and FABRIK solvers: one iteration and a full solve (single
//! search, `SolveOptions::default()`) from the first case's seed, on chains of the ik-bench
//! suite (read from `../shared/bench/suite`, beside the project).

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ik_playground::ik::{self, Ccd, Fabrik, Problem, Search, SolveOptions, Solver};
use ik_playground::io::bench::{self, DofMap, Targets};
use ik_playground::kinematics::Rig;

const CHAINS: &[&str] = &["snake100", "snake1000", "humanoid"];

fn suite() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/bench/suite")
}

struct Fixture {
    rig: Rig,
    goals: Vec<ik::Goal>,
    tolerance: ik::Tolerance,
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
        tolerance: targets.tolerance(),
        rig,
        q,
    }
}

fn benches(c: &mut Criterion) {
    for chain in CHAINS {
        let f = fixture(chain);
        let mut problem = Problem::new(&f.rig, &f.goals);
        problem.tolerance = f.tolerance;
        let solvers: [(&str, Box<dyn Solver>); 2] = [
            ("ccd", Box::new(Ccd::default())),
            ("fabrik", Box::new(Fabrik::default())),
        ];
        for (name, mut solver) in solvers {
            let mut q = f.q.clone();
            c.bench_with_input(
                BenchmarkId::new(format!("{name}_iteration"), chain),
                &f,
                |b, f| {
                    b.iter(|| {
                        // one iteration from the same start pose each time
                        q.copy_from_slice(&f.q);
                        solver.search(&problem, black_box(&mut q), Search::budget(1))
                    })
                },
            );
            c.bench_with_input(
                BenchmarkId::new(format!("{name}_solve"), chain),
                &f,
                |b, f| {
                    b.iter(|| {
                        q.copy_from_slice(&f.q);
                        ik::solve(
                            solver.as_mut(),
                            &problem,
                            black_box(&mut q),
                            &SolveOptions::default(),
                        )
                    })
                },
            );
        }
    }
}

criterion_group! {
    name = solvers_ccd_fabrik;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = benches
}
criterion_main!(solvers_ccd_fabrik);
