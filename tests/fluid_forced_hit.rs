//! Forced homogeneous isotropic turbulence: the energy budget and the Re_lambda controller.

use gtab::dns::fluid::spinup::{self, SpinUpOptions};
use gtab::dns::fluid::{CouplingSource, FluidParams, FluidSolver, ForcingTarget, Grid};
use gtab::util::progress::NoProgress;

#[test]
fn energy_budget_dk_dt_equals_forcing_power_minus_dissipation() {
    let grid = Grid::new(16, 8e-3).unwrap();
    let mut p = FluidParams::default();
    p.forcing.target = ForcingTarget::ReLambda(20.0);
    let mut solver = FluidSolver::new(&grid, &p).unwrap();
    let mut s = spinup::initial_state(&mut solver, 7, 3.0);
    // Develop the cascade a little, then force with twice the dissipation, so k grows.
    for _ in 0..50 {
        let dt = solver.stable_dt(&s, None);
        solver.step(&mut s, &CouplingSource::none(), dt).unwrap();
    }
    let eps0 = solver.statistics(&s).epsilon;
    p.forcing.target = ForcingTarget::Dissipation(2.0 * eps0);
    solver.set_params(&p).unwrap();
    let mut rows = Vec::new(); // (k at step start, dk/dt rate at step start, dt)
    for _ in 0..301 {
        let dt = solver.stable_dt(&s, None);
        let r = solver.step(&mut s, &CouplingSource::none(), dt).unwrap();
        rows.push((r.tke, r.forcing_power, r.epsilon, r.other_power, dt));
    }
    let dk = rows.last().unwrap().0 - rows[0].0;
    let (mut int_p, mut int_eps, mut int_budget) = (0.0, 0.0, 0.0);
    for w in rows.windows(2) {
        let (a, b) = (w[0], w[1]);
        let dt = a.4;
        int_p += 0.5 * (a.1 + b.1) * dt;
        int_eps += 0.5 * (a.2 + b.2) * dt;
        int_budget += 0.5 * ((a.1 + a.3) + (b.1 + b.3)) * dt;
    }
    eprintln!("dk {dk:e}, int P {int_p:e}, int eps {int_eps:e}, int (P - eps) {int_budget:e}");
    // Convection and pressure do no work: the other terms are exactly -epsilon.
    assert!(((int_budget - (int_p - int_eps)) / int_eps).abs() < 1e-9);
    // The change is substantial and matches the budget within 2 % of the forcing work.
    assert!(dk > 0.1 * int_p, "dk {dk} vs int P {int_p}");
    assert!(
        ((dk - int_budget) / int_p).abs() < 0.02,
        "dk {dk} vs budget {int_budget}"
    );
}

#[test]
fn forced_hit_32_holds_target_re_lambda_within_5_percent() {
    let grid = Grid::new(32, 8e-3).unwrap();
    let mut p = FluidParams::default();
    p.forcing.target = ForcingTarget::ReLambda(30.0);
    let mut solver = FluidSolver::new(&grid, &p).unwrap();
    let mut s = spinup::initial_state(&mut solver, 1, 3.0);
    // About 9 eddy turnover times k/eps of the stationary state (3 ms here).
    let opts = SpinUpOptions {
        end_time: 0.028,
        ..SpinUpOptions::default()
    };
    let rep = spinup::spin_up(&mut solver, &mut s, &opts, &mut NoProgress).unwrap();
    let (re, _, _) = rep.window_mean(0.014).unwrap();
    let rows: Vec<_> = rep.history.iter().filter(|r| r.time >= 0.014).collect();
    eprintln!("steps {}, window mean Re_lambda {re:.3}", rep.steps);
    assert!((re - 30.0).abs() < 1.5, "mean Re_lambda {re}");
    // The controller does not oscillate: k tracks its target closely in the window.
    let worst = rows
        .iter()
        .map(|r| ((r.tke - r.k_target) / r.k_target).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.05, "k departs from its target by {worst}");
    assert!(rows.iter().all(|r| r.divergence_max < 1e-9));
}
