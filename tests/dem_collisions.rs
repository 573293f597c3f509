//! Binary collisions against the analytic linear spring-dashpot solution (paper eqs 2.8-2.11),
//! momentum conservation, and the external-impulse bookkeeping of the sub-stepper.

use gtab::dns::dem::{Cohesion, DemParams, DemSolver, ExternalForce, NoExternalForce, ParticleSet};

const D: f64 = 20e-6;
const RHO: f64 = 2650.0;

fn pair(gap: f64, v_rel: [f64; 3]) -> ParticleSet {
    let mut s =
        ParticleSet::equal_spheres(vec![[0.0, 0.0, 0.0], [D + gap, 0.0, 0.0]], D, RHO).unwrap();
    s.vel[0] = [0.5 * v_rel[0], 0.5 * v_rel[1], 0.5 * v_rel[2]];
    s.vel[1] = [-0.5 * v_rel[0], -0.5 * v_rel[1], -0.5 * v_rel[2]];
    s
}

fn no_cohesion() -> DemParams {
    DemParams {
        cohesion: Cohesion::None,
        ..DemParams::default()
    }
}

fn gap(s: &ParticleSet) -> f64 {
    let d: f64 = (0..3)
        .map(|k| (s.pos[1][k] - s.pos[0][k]).powi(2))
        .sum::<f64>()
        .sqrt();
    d - D
}

/// Runs a head-on collision with one sub-step per outer step of tau_col / steps and returns
/// (restitution, contact duration / tau_col).
fn head_on(steps: f64) -> (f64, f64) {
    let params = DemParams {
        collision_steps: steps,
        ..no_cohesion()
    };
    let v0 = 0.1;
    let mut s = pair(0.05 * D, [v0, 0.0, 0.0]);
    let mut solver = DemSolver::new(params, &s, None).unwrap();
    let tau = solver.collision_time();
    let dt = tau / steps;
    let (mut t, mut t_in, mut t_out) = (0.0, f64::NAN, f64::NAN);
    let mut g_prev = gap(&s);
    for _ in 0..100_000 {
        let rep = solver.advance(&mut s, dt, &NoExternalForce).unwrap();
        assert_eq!(rep.substeps, 1);
        t += dt;
        let g = gap(&s);
        if g_prev >= 0.0 && g < 0.0 {
            t_in = t - dt * g / (g - g_prev);
        }
        if g_prev < 0.0 && g >= 0.0 {
            t_out = t - dt * g / (g - g_prev);
            // Advance clear of contact to read the final velocities.
            solver.advance(&mut s, 10.0 * dt, &NoExternalForce).unwrap();
            break;
        }
        g_prev = g;
    }
    let v_after = s.vel[0][0] - s.vel[1][0];
    (-v_after / v0, (t_out - t_in) / tau)
}

#[test]
fn head_on_collision_recovers_restitution_and_collision_time() {
    // The paper's resolution: tau_col = 20 dt_p.
    let (e, t) = head_on(20.0);
    eprintln!("20 steps per collision: e = {e}, contact time = {t} tau_col");
    assert!((e / 0.9 - 1.0).abs() < 0.01, "restitution {e}");
    assert!((t - 1.0).abs() < 0.02, "collision time {t} tau_col");
    // Finer steps converge to the analytic values.
    let (e, t) = head_on(200.0);
    eprintln!("200 steps per collision: e = {e}, contact time = {t} tau_col");
    assert!((e / 0.9 - 1.0).abs() < 1e-3, "restitution {e}");
    assert!((t - 1.0).abs() < 2e-3, "collision time {t} tau_col");
}

#[test]
fn collision_time_from_2_10_and_stiffness_from_k_r() {
    let s = pair(0.1 * D, [0.1, 0.0, 0.0]);
    let solver = DemSolver::new(no_cohesion(), &s, None).unwrap();
    assert_eq!(solver.law().stiffness, 10.0);
    let m = s.mass[0];
    let ln_e = 0.9f64.ln();
    // (2.10): k = m_p / (2 tau^2) (pi^2 + ln^2 e).
    let tau = solver.collision_time();
    let k = m / (2.0 * tau * tau) * (std::f64::consts::PI.powi(2) + ln_e * ln_e);
    assert!((k / 10.0 - 1.0).abs() < 1e-12);
}

/// An oblique collision; returns the normal and tangential impulses on particle 0, measured
/// step by step in the frame of the (slowly turning) line of centres, and the momenta before
/// and after.
fn oblique(vt_over_vn: f64, steps: f64) -> (f64, f64, [f64; 3], [f64; 3], [f64; 3], [f64; 3]) {
    let params = DemParams {
        collision_steps: steps,
        ..no_cohesion()
    };
    let vn = 0.1;
    let mut s = pair(0.002 * D, [vn, vt_over_vn * vn, 0.0]);
    s.omega[0] = [0.0, 0.0, 300.0];
    let p0 = s.momentum();
    let l0 = s.angular_momentum([0.0; 3]);
    let mut solver = DemSolver::new(params, &s, None).unwrap();
    let tau = solver.collision_time();
    let m = s.mass[0];
    let normal = |s: &ParticleSet| {
        let d: Vec<f64> = (0..3).map(|k| s.pos[1][k] - s.pos[0][k]).collect();
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        [d[0] / r, d[1] / r, d[2] / r]
    };
    let (mut jn, mut jt) = (0.0, [0.0; 3]);
    for _ in 0..(5.0 * steps) as usize {
        let n0 = normal(&s);
        let v0 = s.vel[0];
        solver
            .advance(&mut s, tau / steps, &NoExternalForce)
            .unwrap();
        let n1 = normal(&s);
        let n = [
            0.5 * (n0[0] + n1[0]),
            0.5 * (n0[1] + n1[1]),
            0.5 * (n0[2] + n1[2]),
        ];
        let dp: Vec<f64> = (0..3).map(|k| m * (s.vel[0][k] - v0[k])).collect();
        let dpn = dp[0] * n[0] + dp[1] * n[1] + dp[2] * n[2];
        jn += dpn;
        for k in 0..3 {
            jt[k] += dp[k] - dpn * n[k];
        }
    }
    assert!(gap(&s) > 0.0, "the pair must have separated");
    let jt = (jt[0] * jt[0] + jt[1] * jt[1] + jt[2] * jt[2]).sqrt();
    (jn, jt, p0, s.momentum(), l0, s.angular_momentum([0.0; 3]))
}

/// int |f_n| dt / int f_n dt over a linear spring-dashpot collision with restitution e, from
/// the exact solution delta = sin(w t) exp(-b t) (units where it does not matter).
fn abs_over_net_normal_impulse(e: f64) -> f64 {
    let ln_e = e.ln();
    let (w, b) = (std::f64::consts::PI, -ln_e);
    // k/m = w^2 + b^2, zeta/m = 2 b (m = 1, time unit tau_col).
    let k = w * w + b * b;
    let n = 200_000;
    let (mut abs, mut net) = (0.0, 0.0);
    for i in 0..n {
        let t = (i as f64 + 0.5) / n as f64;
        let d = (w * t).sin() * (-b * t).exp();
        let dd = (w * (w * t).cos() - b * (w * t).sin()) * (-b * t).exp();
        let f = k * d + 2.0 * b * dd;
        abs += f.abs();
        net += f;
    }
    abs / net
}

#[test]
fn oblique_collision_friction_bound_and_momentum() {
    let mu = 0.1;
    // The dashpot of (2.8) pulls a little at the end of contact, so the integral of |f_n| exceeds
    // the net normal impulse; kinetic friction mu |f_n| reaches mu times that integral when the
    // contact slides throughout. The ratio from the analytic damped-oscillator solution:
    let tension = abs_over_net_normal_impulse(0.9);
    assert!(tension > 1.001 && tension < 1.005, "{tension}");
    // Sliding throughout (v_t = 2 v_n): J_t = mu int |f_n| dt, to the time-step error.
    let (jn, jt, p0, p1, l0, l1) = oblique(2.0, 20.0);
    let ratio = jt / (mu * jn.abs());
    assert!(
        (ratio / tension - 1.0).abs() < 5e-3,
        "sliding, 20 steps: J_t/(mu J_n) = {ratio}, expected {tension}"
    );
    let (jn200, jt200, ..) = oblique(2.0, 200.0);
    let ratio = jt200 / (mu * jn200.abs());
    assert!(
        (ratio / tension - 1.0).abs() < 5e-4,
        "sliding, 200 steps: J_t/(mu J_n) = {ratio}, expected {tension}"
    );
    for k in 0..3 {
        assert!(
            (p1[k] - p0[k]).abs() <= 1e-12 * (p0[0].abs() + 1e-3 * jn.abs()),
            "momentum {p0:?} {p1:?}"
        );
        let scale = l0.iter().map(|c| c.abs()).fold(0.0, f64::max) + jt.abs() * D;
        // RK2 conserves linear momentum to round-off, and angular momentum (a quadratic
        // invariant) to its truncation error.
        assert!(
            (l1[k] - l0[k]).abs() <= 1e-6 * scale,
            "angular momentum {l0:?} {l1:?}"
        );
    }
    // Small slip: the slip stops during the contact, so friction stays below the bound.
    let (jn, jt, ..) = oblique(0.2, 20.0);
    assert!(
        jt < 0.9 * mu * jn.abs(),
        "sticking: J_t = {jt}, mu J_n = {}",
        mu * jn.abs()
    );
    assert!(jt > 0.0);
}

/// A constant force on every particle, with a response time.
struct Push([f64; 3]);

impl ExternalForce for Push {
    fn forces(&self, _p: &ParticleSet, out: &mut [[f64; 3]]) {
        for o in out {
            *o = self.0;
        }
    }
    fn response_time(&self) -> Option<f64> {
        Some(1e-6)
    }
}

#[test]
fn external_impulse_matches_momentum_gain_and_outer_step_is_exact() {
    // Three touching cohesive particles, one held.
    let mut s = ParticleSet::equal_spheres(
        vec![
            [0.0, 0.0, 0.0],
            [0.999 * D, 0.0, 0.0],
            [0.5 * D, 0.9 * D, 0.0],
        ],
        D,
        RHO,
    )
    .unwrap();
    s.held[2] = true;
    s.vel[0] = [0.01, -0.02, 0.005];
    let f = [1e-9, -2e-9, 5e-10];
    let mut solver = DemSolver::new(DemParams::default(), &s, None).unwrap();
    let dt_outer = 3.25e-6;
    let p0 = s.momentum();
    let rep = solver.advance(&mut s, dt_outer, &Push(f)).unwrap();
    // dt_p <= 0.1 tau_p = 1e-7 s, and the sub-steps add up to the outer step.
    assert!(rep.dt_max <= 1e-7 * (1.0 + 1e-12));
    assert_eq!(rep.substeps, 33);
    let imp = solver.ext_impulse();
    for particle in imp {
        for k in 0..3 {
            assert!((particle[k] - f[k] * dt_outer).abs() <= 1e-12 * (f[k] * dt_outer).abs());
        }
    }
    // Free particles, two of them touching: the pair forces cancel, so the momentum gained is
    // the sum of the external impulses.
    let p1 = s.momentum();
    let mut free = s.clone();
    free.pos = vec![[0.0; 3], [0.999 * D, 0.0, 0.0], [10.0 * D, 0.0, 0.0]];
    free.vel = vec![[0.01, -0.02, 0.005], [0.0; 3], [0.0; 3]];
    free.held = vec![false; 3];
    let mut solver2 = DemSolver::new(DemParams::default(), &free, None).unwrap();
    let q0 = free.momentum();
    solver2.advance(&mut free, dt_outer, &Push(f)).unwrap();
    let q1 = free.momentum();
    for k in 0..3 {
        let gained = q1[k] - q0[k];
        let imp: f64 = solver2.ext_impulse().iter().map(|x| x[k]).sum();
        assert!(
            (gained - imp).abs() <= 1e-9 * imp.abs(),
            "{gained} vs {imp}"
        );
    }
    assert!(p1 != p0);
}

#[test]
fn non_finite_external_force_stops_the_run_with_its_place() {
    struct Bad;
    impl ExternalForce for Bad {
        fn forces(&self, _p: &ParticleSet, out: &mut [[f64; 3]]) {
            out[1] = [f64::NAN, 0.0, 0.0];
        }
    }
    // On the calling thread, and on a team of two (which must leave together, not hang).
    for threads in [1, 2] {
        let msg = gtab::util::threads::with_threads(threads, || {
            let mut s = pair(0.1 * D, [0.0; 3]);
            let mut solver = DemSolver::new(no_cohesion(), &s, None).unwrap();
            solver.set_parallel_min_pairs(0);
            let err = solver.advance(&mut s, 1e-7, &Bad).unwrap_err();
            assert!(err.is_run_failure());
            err.to_string()
        });
        assert!(
            msg.contains("external force")
                && msg.contains("particle 1")
                && msg.contains("sub-step 0"),
            "{threads} threads: {msg}"
        );
    }
}

#[test]
fn external_relaxation_is_exact_conserves_its_impulse_and_ignores_the_threads() {
    // A force whose whole effect is its exact relaxation towards a stream u at rate a (the
    // shape of the coupled drag's exponential mean mode): two free particles far apart must
    // end at u + (v0 - u) exp(-a t) whatever the sub-steps, gain exactly the impulse the DEM
    // reports, and come out the same on one thread and on a team of two.
    struct Relax {
        u: [f64; 3],
        a: f64,
    }
    impl ExternalForce for Relax {
        fn forces(&self, _p: &ParticleSet, _out: &mut [[f64; 3]]) {}
        fn relaxes(&self) -> bool {
            true
        }
        fn relax(&self, p: &ParticleSet, dt: f64, dv: &mut [[f64; 3]]) -> bool {
            for (d, v) in dv.iter_mut().zip(&p.vel) {
                *d = std::array::from_fn(|k| -(-self.a * dt).exp_m1() * (self.u[k] - v[k]));
            }
            true
        }
    }
    let f = Relax {
        u: [0.2, -0.1, 0.05],
        a: 3e6,
    };
    let dt_outer = 2e-6;
    // relaxing after every sub-step or once per group of 4 (the multi-rate step): the same
    // exact decay
    for every in [1, 4] {
        let run = |threads: usize| {
            gtab::util::threads::with_threads(threads, || {
                let mut s = pair(5.0 * D, [0.0; 3]);
                s.vel[0] = [0.01, 0.0, -0.02];
                s.vel[1] = [-0.03, 0.04, 0.0];
                let q0 = s.momentum();
                let mut solver = DemSolver::new(no_cohesion(), &s, None).unwrap();
                solver.set_parallel_min_pairs(0);
                solver.set_external_force_every(every);
                let rep = solver.advance(&mut s, dt_outer, &f).unwrap();
                assert!(rep.substeps > 1);
                let q1 = s.momentum();
                for k in 0..3 {
                    let imp: f64 = solver.ext_impulse().iter().map(|x| x[k]).sum();
                    assert!(
                        ((q1[k] - q0[k]) - imp).abs() <= 1e-12 * imp.abs(),
                        "component {k}"
                    );
                }
                s
            })
        };
        let one = run(1);
        let decay = (-f.a * dt_outer).exp();
        for (v, v0) in one.vel.iter().zip([[0.01, 0.0, -0.02], [-0.03, 0.04, 0.0]]) {
            for k in 0..3 {
                let want = f.u[k] + (v0[k] - f.u[k]) * decay;
                assert!((v[k] - want).abs() < 1e-12, "{} vs {want}", v[k]);
            }
        }
        let two = run(2);
        assert_eq!(one.vel, two.vel);
        assert_eq!(one.pos, two.pos);
    }
}

#[test]
fn multi_rate_step_holds_the_external_force_and_ignores_the_threads() {
    // A stiff (k = 7000 N/m) head-on collision under a force the DEM evaluates once per group
    // of sub-steps. A constant force gives the same bits held or not; a force that depends on
    // the state (a drag towards rest) held over groups of 8 stays close to the one evaluated at
    // every stage; in both, one thread and a team of two agree bit for bit and the impulse
    // reported is the momentum gained.
    struct Drag(f64);
    impl ExternalForce for Drag {
        fn forces(&self, p: &ParticleSet, out: &mut [[f64; 3]]) {
            for ((o, v), m) in out.iter_mut().zip(&p.vel).zip(&p.mass) {
                *o = std::array::from_fn(|k| -self.0 * m * v[k]);
            }
        }
    }
    let stiff = DemParams {
        cohesion: Cohesion::None,
        stiffness_ratio: 1.0,
        ..DemParams::default()
    };
    let run = |ext: &dyn ExternalForce, every: u32, threads: usize| {
        gtab::util::threads::with_threads(threads, || {
            let mut s = pair(0.001 * D, [0.4, 0.05, 0.0]);
            let q0 = s.momentum();
            let mut solver = DemSolver::new(stiff.clone(), &s, None).unwrap();
            solver.set_parallel_min_pairs(0);
            solver.set_external_force_every(every);
            let rep = solver.advance(&mut s, 3e-7, ext).unwrap();
            assert!(rep.substeps > 40, "{}", rep.substeps);
            let q1 = s.momentum();
            for k in 0..3 {
                let imp: f64 = solver.ext_impulse().iter().map(|x| x[k]).sum();
                // to the round-off of the momenta themselves
                let scale = imp.abs() + s.mass[0] * 0.4;
                assert!(((q1[k] - q0[k]) - imp).abs() <= 1e-12 * scale);
            }
            s
        })
    };
    let push = Push([1e-9, -2e-9, 5e-10]);
    let every_stage = run(&push, 1, 1);
    for threads in [1, 2] {
        let held = run(&push, 8, threads);
        assert_eq!(held.vel, every_stage.vel, "{threads} threads");
        assert_eq!(held.pos, every_stage.pos, "{threads} threads");
    }
    let drag = Drag(2e4);
    let fine = run(&drag, 1, 1);
    let held = run(&drag, 8, 1);
    assert_eq!(held.vel, run(&drag, 8, 2).vel);
    // the collision has reversed the approach; the drag's share differs by its held value
    // only (rate x group length = 2e4 x 8 dt_p << 1)
    assert!(fine.vel[0][0] < 0.0, "{:?}", fine.vel);
    for (a, b) in held.vel.iter().zip(&fine.vel) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-4 * 0.4, "{a:?} vs {b:?}");
        }
    }
    assert_ne!(held.vel, fine.vel);
}
