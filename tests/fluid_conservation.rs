//! Divergence at round-off (single phase and with a moving alpha field), momentum with a
//! uniform interphase force, and kinetic-energy conservation of the convective term.

use gtab::dns::fluid::{
    CouplingSource, FluidParams, FluidSolver, FluidState, ForcingParams, ForcingTarget, Grid,
    InitialSpectrum, random_solenoidal,
};

fn params(nu: f64, target: ForcingTarget) -> FluidParams {
    FluidParams {
        nu,
        rho: 1.2,
        forcing: ForcingParams {
            target,
            ..ForcingParams::default()
        },
        ..FluidParams::default()
    }
}

fn field(n: usize, l: f64, p: &FluidParams, seed: u64) -> (FluidSolver, FluidState) {
    let grid = Grid::new(n, l).unwrap();
    let mut solver = FluidSolver::new(&grid, p).unwrap();
    let s = random_solenoidal(
        &grid,
        &InitialSpectrum {
            tke: 0.5,
            peak_mode: 2.0,
        },
        seed,
        &mut solver,
    );
    (solver, s)
}

#[test]
fn divergence_is_round_off_after_every_step_single_phase() {
    let p = params(1e-4, ForcingTarget::ReLambda(20.0));
    let (mut solver, mut s) = field(16, 0.01, &p, 3);
    let scale = 1.0 / s.grid.dx(); // |u| ~ 1 m/s
    for _ in 0..30 {
        let dt = solver.stable_dt(&s, None);
        let r = solver.step(&mut s, &CouplingSource::none(), dt).unwrap();
        assert!(
            r.divergence_max < 1e-12 * scale,
            "step {}: {}",
            r.step,
            r.divergence_max
        );
    }
}

#[test]
fn moving_alpha_field_constraint_is_round_off() {
    let p = params(1e-4, ForcingTarget::ReLambda(20.0));
    let (mut solver, mut s) = field(16, 0.01, &p, 4);
    let g = s.grid;
    let kappa = std::f64::consts::TAU / g.l;
    let speed = 0.5; // m/s, the alpha pattern translates in x
    let alpha_at = |t: f64| -> Vec<f64> {
        let mut a = vec![0.0; g.cells()];
        for k in 0..g.n {
            for j in 0..g.n {
                for i in 0..g.n {
                    let x = (i as f64 + 0.5) * g.dx();
                    let y = (j as f64 + 0.5) * g.dx();
                    a[g.idx(i, j, k)] =
                        0.85 + 0.1 * (kappa * (x - speed * t)).sin() * (kappa * y).cos();
                }
            }
        }
        a
    };
    s.alpha = alpha_at(0.0);
    let scale = 1.0 / g.dx();
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let dt = solver.stable_dt(&s, None);
        let a1 = alpha_at(s.time + dt);
        let a0 = s.alpha.clone();
        let src = CouplingSource {
            scheme: Default::default(),
            alpha_new: Some(&a1),
            f_inter: None,
            porous_planes: None,
        };
        let r = solver.step(&mut s, &src, dt).unwrap();
        assert!(
            r.alpha_mean_rate.abs() * dt < 1e-14,
            "{}",
            r.alpha_mean_rate
        );
        assert!(
            r.divergence_max < 1e-11 * scale,
            "step {}: {}",
            r.step,
            r.divergence_max
        );
        // Independent check: div(alpha_face u) + (alpha1 - alpha0)/dt from the state itself.
        worst = worst.max(constraint_residual(&s, &a0, &a1, dt, 0.0));
    }
    assert!(worst < 1e-10 * scale, "constraint residual {worst}");
}

#[test]
fn uniform_interphase_force_does_not_accelerate_the_mean() {
    let p = params(1e-4, ForcingTarget::ReLambda(20.0));
    let (mut solver, mut s) = field(12, 0.01, &p, 5);
    let c = s.grid.cells();
    let fx = vec![50.0; c];
    let fy = vec![-20.0; c];
    let fz = vec![0.0; c];
    for _ in 0..10 {
        let dt = solver.stable_dt(&s, None);
        let src = CouplingSource {
            scheme: Default::default(),
            alpha_new: None,
            f_inter: Some([&fx, &fy, &fz]),
            porous_planes: None,
        };
        solver.step(&mut s, &src, dt).unwrap();
    }
    for d in 0..3 {
        let mean = s.velocity(d).iter().sum::<f64>() / c as f64;
        assert!(mean.abs() < 1e-13, "component {d}: mean {mean}");
    }
}

fn energy(s: &FluidState) -> f64 {
    (0..3)
        .map(|d| s.velocity(d).iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        * 0.5
        / s.grid.cells() as f64
}

#[test]
fn convective_term_conserves_kinetic_energy() {
    // Inviscid (nu at the smallest positive scale) and unforced.
    let p = params(1e-300, ForcingTarget::None);
    let (mut solver, s0) = field(16, 0.01, &p, 6);
    // Semi-discrete: <u . C(u)> = 0 to round-off (reported as other_power at the step start).
    let mut s = s0.clone();
    let r = solver.step(&mut s, &CouplingSource::none(), 1e-6).unwrap();
    let scale = r.tke * r.max_velocity[0] / s.grid.dx();
    assert!(
        r.other_power.abs() < 1e-13 * scale,
        "<u.C> = {}",
        r.other_power
    );
    // Fully discrete: the energy drift over a fixed time is a time-stepping error, shrinking
    // at least as dt^2 (AB2).
    let e0 = energy(&s0);
    let t_end = 2e-3; // about a third of an eddy turnover of this field
    let mut drift = |steps: usize| {
        let mut s = s0.clone();
        let dt = t_end / steps as f64;
        for _ in 0..steps {
            solver.step(&mut s, &CouplingSource::none(), dt).unwrap();
        }
        ((energy(&s) - e0) / e0).abs()
    };
    let (d1, d2) = (drift(40), drift(80));
    eprintln!("relative energy drift {d1:e} (40 steps), {d2:e} (80 steps)");
    assert!(d1 < 1e-3, "drift {d1}");
    assert!(d2 < d1 / 3.0, "drift {d1} -> {d2}");
}

/// A step told where alpha varies (`porous_planes`) equals the step that searches the whole
/// grid, to round-off, while a compact porous blob moves across planes (so planes enter and
/// leave the flagged set), and still meets the constraint div(alpha_face u) = -d alpha/dt.
#[test]
fn porous_planes_hint_gives_the_whole_grid_step() {
    let p = params(1e-4, ForcingTarget::ReLambda(20.0));
    let (mut plain, mut s_plain) = field(16, 0.01, &p, 5);
    let (mut hinted, mut s_hint) = field(16, 0.01, &p, 5);
    let g = s_plain.grid;
    let n = g.n;
    // A blob of solids around z = zc(t), compact in z (|z - zc| < 2.5 dx), moving up.
    let blob = |t: f64| -> (Vec<f64>, Vec<bool>) {
        let zc = (4.0 + 2.0e4 * t) * g.dx();
        let mut a = vec![1.0; g.cells()];
        let mut planes = vec![false; n];
        for k in 0..n {
            let z = (k as f64 + 0.5) * g.dx();
            let dz = (z - zc) / g.dx();
            if dz.abs() >= 2.5 {
                continue;
            }
            planes[k] = true;
            for j in 0..n {
                for i in 0..n {
                    let x = (i as f64 + 0.5) * g.dx() / g.l;
                    a[g.idx(i, j, k)] =
                        1.0 - 0.2 * (1.0 - (dz / 2.5).powi(2)) * (0.6 + 0.4 * (6.3 * x).sin());
                }
            }
        }
        (a, planes)
    };
    let (a0, mut planes_old) = blob(0.0);
    s_plain.alpha = a0.clone();
    s_hint.alpha = a0;
    let scale = 1.0 / g.dx();
    let mut seen_planes = vec![false; n];
    for _ in 0..25 {
        let dt = plain.stable_dt(&s_plain, None);
        let (a1, planes_new) = blob(s_plain.time + dt);
        let h: Vec<bool> = planes_old
            .iter()
            .zip(&planes_new)
            .map(|(a, b)| *a || *b)
            .collect();
        for (s, x) in seen_planes.iter_mut().zip(&h) {
            *s |= *x;
        }
        let a_before = s_hint.alpha.clone();
        let r0 = plain
            .step(
                &mut s_plain,
                &CouplingSource {
                    scheme: Default::default(),
                    alpha_new: Some(&a1),
                    f_inter: None,
                    porous_planes: None,
                },
                dt,
            )
            .unwrap();
        let r1 = hinted
            .step(
                &mut s_hint,
                &CouplingSource {
                    scheme: Default::default(),
                    alpha_new: Some(&a1),
                    f_inter: None,
                    porous_planes: Some(&h),
                },
                dt,
            )
            .unwrap();
        assert!(r1.divergence_max < 1e-10 * scale, "{}", r1.divergence_max);
        assert_eq!(s_hint.alpha, a1);
        for d in 0..3 {
            let (a, b) = (s_plain.velocity(d), s_hint.velocity(d));
            let worst = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-11, "component {d}: {worst}");
        }
        assert!((r0.tke - r1.tke).abs() < 1e-12 * r0.tke);
        // The constraint from the state itself, on the hinted run: div(alpha_face u) =
        // -(d alpha/dt - <d alpha/dt>) (this blob's solid volume is not conserved).
        let mean_rate =
            a1.iter().zip(&a_before).map(|(x, y)| x - y).sum::<f64>() / (g.cells() as f64 * dt);
        assert!((r1.alpha_mean_rate - mean_rate).abs() <= 1e-9 * mean_rate.abs().max(1e-3));
        let worst = constraint_residual(&s_hint, &a_before, &a1, dt, mean_rate);
        assert!(worst < 1e-10 * scale, "constraint residual {worst}");
        planes_old = planes_new;
    }
    // The blob moved through planes that were flagged and then left behind.
    assert!(
        seen_planes.iter().filter(|x| **x).count() >= 8,
        "{seen_planes:?}"
    );
    assert!(!planes_old[4], "the blob left its first planes");
}

/// max |div(alpha_face u) + (alpha1 - alpha0)/dt - mean_rate| over the cells of `s` (whose alpha
/// is alpha1), from the state alone.
fn constraint_residual(s: &FluidState, a0: &[f64], a1: &[f64], dt: f64, mean_rate: f64) -> f64 {
    let g = s.grid;
    let n = g.n;
    let af = |a: &[f64], i: usize, j: usize, k: usize, d: usize| {
        let (im, jm, km) = match d {
            0 => ((i + n - 1) % n, j, k),
            1 => (i, (j + n - 1) % n, k),
            _ => (i, j, (k + n - 1) % n),
        };
        0.5 * (a[g.idx(i, j, k)] + a[g.idx(im, jm, km)])
    };
    let mut worst: f64 = 0.0;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let (ip, jp, kp) = ((i + 1) % n, (j + 1) % n, (k + 1) % n);
                let q = |d: usize, i: usize, j: usize, k: usize| {
                    af(&s.alpha, i, j, k, d) * s.velocity(d)[g.idx(i, j, k)]
                };
                let div = (q(0, ip, j, k) - q(0, i, j, k) + q(1, i, jp, k) - q(1, i, j, k)
                    + q(2, i, j, kp)
                    - q(2, i, j, k))
                    / g.dx();
                let c = g.idx(i, j, k);
                worst = worst.max((div + (a1[c] - a0[c]) / dt - mean_rate).abs());
            }
        }
    }
    worst
}
