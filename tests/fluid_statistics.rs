//! Statistics, spectrum and stress divergence against fields with analytically known values.

use gtab::dns::fluid::{FluidParams, FluidSolver, FluidState, Grid};

const A: f64 = 0.3;
const M: usize = 2;

/// u = A sin(kappa y) on the x-faces (y at cell centres), v = w = 0: a solenoidal shear mode.
fn shear(grid: &Grid) -> FluidState {
    let mut s = FluidState::at_rest(*grid);
    let kappa = std::f64::consts::TAU * M as f64 / grid.l;
    for k in 0..grid.n {
        for j in 0..grid.n {
            for i in 0..grid.n {
                let y = (j as f64 + 0.5) * grid.dx();
                s.u[grid.idx(i, j, k)] = A * (kappa * y).sin();
            }
        }
    }
    s
}

#[test]
fn single_fourier_mode_statistics_are_exact() {
    let grid = Grid::new(32, 0.01).unwrap();
    let params = FluidParams::default();
    let nu = params.nu;
    let mut solver = FluidSolver::new(&grid, &params).unwrap();
    let s = shear(&grid);
    let st = solver.statistics(&s);
    let kappa = std::f64::consts::TAU * M as f64 / grid.l;
    let dx = grid.dx();
    // Discrete (modified) wavenumber of the one-sided difference.
    let kd = 2.0 * (0.5 * kappa * dx).sin() / dx;
    let eps_discrete = nu * A * A * kd * kd / 2.0;
    let eps_continuous = nu * A * A * kappa * kappa / 2.0;
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(st.tke, A * A / 4.0) < 1e-13, "tke {}", st.tke);
    assert!(rel(st.u_rms, A / 6f64.sqrt()) < 1e-13, "u_rms {}", st.u_rms);
    assert!(
        rel(st.epsilon, eps_discrete) < 1e-12,
        "eps {} vs {eps_discrete}",
        st.epsilon
    );
    // Second-order consistent with the continuous value: (kappa dx)^2/12 = 1.3 %.
    assert!(
        rel(st.epsilon, eps_continuous) < 0.02,
        "eps {} vs {eps_continuous}",
        st.epsilon
    );
    let lambda = (15.0 * nu / eps_discrete).sqrt() * A / 6f64.sqrt();
    assert!(rel(st.lambda, lambda) < 1e-12);
    assert!(rel(st.re_lambda, A / 6f64.sqrt() * lambda / nu) < 1e-12);
    assert!(rel(st.eta, (nu.powi(3) / eps_discrete).powf(0.25)) < 1e-12);
    assert!(rel(st.tau_f, (nu / eps_discrete).sqrt()) < 1e-12);
    assert!(rel(st.k_max_eta, std::f64::consts::PI / dx * st.eta) < 1e-12);
    assert!(st.divergence_max < 1e-12, "div {}", st.divergence_max);
    // All the energy sits in shell M: E(kappa) dk = A^2/4; L_int = (3 pi / 4) / kappa.
    let spec = solver.spectrum(&s);
    let dk = std::f64::consts::TAU / grid.l;
    for (m, (k, e)) in spec.iter().enumerate() {
        assert!(rel(*k, (m + 1) as f64 * dk) < 1e-14);
        if m + 1 == M {
            assert!(rel(e * dk, A * A / 4.0) < 1e-12, "E {e}");
        } else {
            assert!(e * dk < 1e-28, "shell {} E {e}", m + 1);
        }
    }
    assert!(rel(st.integral_length, 0.75 * std::f64::consts::PI / kappa) < 1e-12);
}

#[test]
fn stress_divergence_of_shear_mode_and_pressure_mode() {
    let grid = Grid::new(16, 0.01).unwrap();
    let params = FluidParams::default();
    let solver = FluidSolver::new(&grid, &params).unwrap();
    let c = grid.cells();
    let kappa = std::f64::consts::TAU * M as f64 / grid.l;
    let dx = grid.dx();
    let kd2 = (2.0 * (0.5 * kappa * dx).sin() / dx).powi(2);
    // Shear mode: div tau = -nu kd^2 u.
    let s = shear(&grid);
    let mut out = [vec![0.0; c], vec![0.0; c], vec![0.0; c]];
    {
        let [a, b, e] = &mut out;
        solver.stress_divergence(&s, [a, b, e]);
    }
    for (x, u) in s.u.iter().enumerate() {
        assert!((out[0][x] + params.nu * kd2 * u).abs() < 1e-12);
        assert!(out[1][x].abs() < 1e-13 && out[2][x].abs() < 1e-13);
    }
    // Pressure mode p = P cos(kappa x) at rest: div tau = -grad p / rho on the faces.
    let mut s = FluidState::at_rest(grid);
    let pa = 2.0;
    for k in 0..grid.n {
        for j in 0..grid.n {
            for i in 0..grid.n {
                s.p[grid.idx(i, j, k)] = pa * (kappa * (i as f64 + 0.5) * dx).cos();
            }
        }
    }
    {
        let [a, b, e] = &mut out;
        solver.stress_divergence(&s, [a, b, e]);
    }
    for i in 0..grid.n {
        let x = i as f64 * dx;
        // (cos(k(x+dx/2)) - cos(k(x-dx/2)))/dx = -2 sin(k x) sin(k dx/2)/dx
        let expect =
            -(1.0 / params.rho) * pa * (-2.0 * (kappa * x).sin() * (0.5 * kappa * dx).sin() / dx);
        let got = out[0][grid.idx(i, 3, 5)];
        assert!((got - expect).abs() < 1e-10, "i {i}: {got} vs {expect}");
    }
}
