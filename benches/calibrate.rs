//! Calibration speed: a fit of 30 model-made cases (target: 5 s or less on this 2-core machine).
//! `cargo bench --bench calibrate`

use criterion::{Criterion, criterion_group, criterion_main};
use gtab::calibrate::fit::{FitOptions, fit};
use gtab::calibrate::synthetic::paper_grid;
use gtab::model::Coefficients;

fn calibrate_30(c: &mut Criterion) {
    // 3 Re_lambda x 10 Ad_eta = 30 cases across the three regimes, 3 % noise.
    let rows = paper_grid(
        &Coefficients::default(),
        &[0.3, 0.55, 0.7, 0.9, 1.1, 1.3, 1.5, 1.65, 1.75, 2.5],
        &[20.0],
        0.03,
        11,
    );
    assert_eq!(rows.len(), 30);
    let mut g = c.benchmark_group("calibrate");
    g.sample_size(10);
    g.bench_function("fit_30_cases", |b| {
        b.iter(|| fit(&rows, &FitOptions::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, calibrate_30);
criterion_main!(benches);
