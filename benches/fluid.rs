//! Criterion benchmarks of the fluid solver: one full step and the FFT pair, at 32^3 and 64^3.
//! (128^3 is measured by `gtab bench fluid --grid 128`.)

use criterion::{Criterion, criterion_group, criterion_main};
use gtab::dns::fluid::spinup;
use gtab::dns::fluid::{CouplingSource, Fft3, FluidParams, FluidSolver, Grid};
use std::hint::black_box;

fn step(c: &mut Criterion) {
    for n in [32usize, 64] {
        let grid = Grid::new(n, 8e-3).unwrap();
        let mut solver = FluidSolver::new(&grid, &FluidParams::default()).unwrap();
        let mut s = spinup::initial_state(&mut solver, 1, 3.0);
        let dt = solver.stable_dt(&s, None);
        c.bench_function(&format!("fluid_step_{n}"), |b| {
            b.iter(|| {
                solver
                    .step(black_box(&mut s), &CouplingSource::none(), dt)
                    .unwrap()
            })
        });
    }
}

fn fft(c: &mut Criterion) {
    for n in [32usize, 64] {
        let mut f = Fft3::new(n);
        let x: Vec<f64> = (0..n * n * n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut y = vec![0.0; x.len()];
        c.bench_function(&format!("fft3_forward_inverse_{n}"), |b| {
            b.iter(|| {
                f.forward(black_box(&x));
                f.inverse(&mut y);
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = step, fft
}
criterion_main!(benches);
