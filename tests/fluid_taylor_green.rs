//! The 2-D Taylor-Green vortex, an exact Navier-Stokes solution u = U sin x cos y e^{-2 nu t},
//! v = -U cos x sin y e^{-2 nu t} (L = 2 pi): observed orders of convergence in space and time.

use gtab::dns::fluid::{
    CouplingSource, FluidParams, FluidSolver, FluidState, ForcingParams, ForcingTarget, Grid,
    taylor_green,
};

const L: f64 = std::f64::consts::TAU;
const NU: f64 = 0.1;
const T_END: f64 = 1.0;

fn params() -> FluidParams {
    FluidParams {
        nu: NU,
        rho: 1.0,
        forcing: ForcingParams {
            target: ForcingTarget::None,
            ..ForcingParams::default()
        },
        ..FluidParams::default()
    }
}

fn run(n: usize, steps: usize) -> FluidState {
    let grid = Grid::new(n, L).unwrap();
    let mut solver = FluidSolver::new(&grid, &params()).unwrap();
    let mut s = taylor_green(&grid, 1.0, false);
    let dt = T_END / steps as f64;
    for _ in 0..steps {
        let r = solver.step(&mut s, &CouplingSource::none(), dt).unwrap();
        assert!(r.divergence_max < 1e-11, "divergence {}", r.divergence_max);
    }
    s
}

/// Max error of u and v against the exact solution at T_END.
fn error_vs_exact(s: &FluidState) -> f64 {
    let exact = taylor_green(&s.grid, (-2.0 * NU * T_END).exp(), false);
    s.u.iter()
        .zip(&exact.u)
        .chain(s.v.iter().zip(&exact.v))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

fn max_diff(a: &FluidState, b: &FluidState) -> f64 {
    a.u.iter()
        .zip(&b.u)
        .chain(a.v.iter().zip(&b.v))
        .chain(a.w.iter().zip(&b.w))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn second_order_in_space() {
    // Time error made negligible: dt = T/200 on every grid (CFL <= 0.05 on 32^3).
    let e: Vec<f64> = [8, 16, 32]
        .iter()
        .map(|&n| error_vs_exact(&run(n, 200)))
        .collect();
    let p1 = (e[0] / e[1]).log2();
    let p2 = (e[1] / e[2]).log2();
    eprintln!("space errors {e:?}, orders {p1:.3} {p2:.3}");
    assert!(p1 >= 1.8 && p2 >= 1.8, "orders {p1} {p2}, errors {e:?}");
    // The 32^3 solution is accurate in absolute terms too (amplitude e^{-0.2} = 0.82).
    assert!(e[2] < 5e-3, "error {}", e[2]);
}

#[test]
fn second_order_in_time() {
    let n = 16;
    let reference = run(n, 640);
    let e: Vec<f64> = [10, 20, 40]
        .iter()
        .map(|&s| max_diff(&run(n, s), &reference))
        .collect();
    let p1 = (e[0] / e[1]).log2();
    let p2 = (e[1] / e[2]).log2();
    eprintln!("time errors {e:?}, orders {p1:.3} {p2:.3}");
    assert!(p1 >= 1.8 && p2 >= 1.8, "orders {p1} {p2}, errors {e:?}");
}
