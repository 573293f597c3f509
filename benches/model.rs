//! G-TAB model benchmarks: y(t), one full prediction, and a batch of 10^6 cells on 1 and 2
//! threads. `cargo bench --bench model`; results in BENCHMARKS.md.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use gtab::model::*;
use std::hint::black_box;

fn case(a: f64, u: f64) -> Case {
    paper_case(
        20.0,
        a,
        Turbulence::from_urms_eta(u, 25e-6, 1.5e-5).unwrap(),
    )
    .unwrap()
}

fn bench_model(c: &mut Criterion) {
    let coeffs = Coefficients::default();
    let k = case(8e-19, 2.44);
    let osc = predict(&k, &coeffs).oscillator;
    let t_br = osc.breakup_time().unwrap();
    let mut t = 0.37 * t_br;
    c.bench_function("y(t) over-damped", |b| {
        b.iter(|| {
            t += 1e-9;
            black_box(osc.y(black_box(t)))
        })
    });
    let under = Oscillator::new(2.5, 1.0, 0.2);
    c.bench_function("y(t) under-damped", |b| {
        b.iter(|| {
            t += 1e-9;
            black_box(under.y(black_box(t)))
        })
    });
    // Past the Taylor region (omega_0 t = 0.5 to 0.6): the closed form, exp and sincos.
    let mut tu = 0.5;
    c.bench_function("y(t) under-damped (closed form)", |b| {
        b.iter(|| {
            tu += 1e-9;
            black_box(under.y(black_box(tu)))
        })
    });
    c.bench_function("predict (groups, closures, t_br)", |b| {
        b.iter(|| black_box(predict(black_box(&k), &coeffs)))
    });
    let n = 1_000_000;
    let cases: Vec<Case> = (0..n)
        .map(|i| case(4e-19 + 1e-24 * (i % 1000) as f64, 1.5 + 1e-6 * i as f64))
        .collect();
    let mut out = vec![predict(&cases[0], &coeffs); n];
    let mut g = c.benchmark_group("batch 1e6 cells");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_function(format!("{threads} thread(s)"), |b| {
            b.iter_batched(
                || (),
                |_| pool.install(|| predict_batch(&cases, &coeffs, &mut out)),
                BatchSize::SmallInput,
            )
        });
    }
    // The same through the C ABI, as a host code calls it (GtabCase in, GtabPrediction out:
    // validation of every cell included, less than half the memory traffic of the Rust types).
    use gtab::capi::*;
    let ccases: Vec<GtabCase> = (0..n)
        .map(|i| GtabCase {
            particle_diameter: 20e-6,
            particle_density: 2650.0,
            hamaker: 4e-19 + 1e-24 * (i % 1000) as f64,
            restitution: 0.9,
            youngs_modulus: 0.0,
            aggregate_diameter: 400e-6,
            solid_fraction: 0.6,
            max_solid_fraction: 0.64,
            particles: 5484.0,
            fluid_density: 1.2,
            kinematic_viscosity: 1.5e-5,
            turbulence_kind: GTAB_TURBULENCE_URMS_ETA,
            turbulence_a: 1.5 + 1e-6 * i as f64,
            turbulence_b: 25e-6,
        })
        .collect();
    let mut cout: Vec<GtabPrediction> = vec![GtabPrediction::default(); n];
    let mut status = vec![0i32; n];
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_function(format!("C ABI, {threads} thread(s)"), |b| {
            b.iter(|| {
                pool.install(|| {
                    // SAFETY: n valid cases, n writable predictions and statuses.
                    let code = unsafe {
                        gtab_predict_batch(
                            ccases.as_ptr(),
                            n,
                            std::ptr::null(),
                            cout.as_mut_ptr(),
                            status.as_mut_ptr(),
                        )
                    };
                    assert_eq!(code, GTAB_OK);
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_model);
criterion_main!(benches);
