//! Criterion bench of the DEM sub-step: packed aggregates with contacts, friction and Gu et al.
//! cohesion, a full RK2 sub-step (two force evaluations), on 1 and 2 threads.
//! Throughput is in particle sub-steps.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gtab::cli::bench_dem::replicate;
use gtab::dns::dem::packing::Aggregate;
use gtab::dns::dem::{DemParams, DemSolver, NoExternalForce};
use std::path::Path;

const SUBSTEPS: f64 = 10.0;

fn bench(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("calibration/aggregates");
    let mut cases = Vec::new();
    for (name, copies) in [("d10_n682", 1usize), ("d20_n5484", 1)] {
        let path = dir.join(format!("{name}.json"));
        if let Ok(agg) = Aggregate::load(&path, 20e-6, 2650.0) {
            cases.push((name.to_string(), agg.clone(), copies));
            if name == "d20_n5484" {
                cases.push(("d20_n5484_x9".to_string(), agg, 9));
            }
        }
    }
    let mut group = c.benchmark_group("dem_substep");
    group.sample_size(10);
    for (name, agg, copies) in &cases {
        let set0 = replicate(agg, *copies, 1e-3).expect("aggregate");
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let mut set = set0.clone();
            let mut solver = DemSolver::new(DemParams::default(), &set, None).expect("solver");
            let dt = solver.step_bound(&set, &NoExternalForce);
            pool.install(|| solver.advance(&mut set, dt, &NoExternalForce))
                .expect("warm-up");
            group.throughput(Throughput::Elements((set.len() as f64 * SUBSTEPS) as u64));
            group.bench_function(format!("{name}/{}p/{threads}t", set.len()), |b| {
                b.iter(|| {
                    pool.install(|| solver.advance(&mut set, SUBSTEPS * dt, &NoExternalForce))
                        .expect("advance")
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
