//! Van der Waals cohesion (paper eqs 2.13-2.16): the Hamaker force with its saturation and
//! cut-off, the Gu et al. work of separation independent of k, and the sticking threshold of a
//! cohesive pair against its energy balance.

use gtab::dns::dem::cohesion::{HamakerModel, hamaker_force};
use gtab::dns::dem::contact::{PairLaw, Side};
use gtab::dns::dem::{Cohesion, DemParams, DemSolver, NoExternalForce, ParticleSet};

const D: f64 = 20e-6;
const RHO: f64 = 2650.0;
const A: f64 = 1e-20;

fn params(cohesion: Cohesion, k: f64) -> DemParams {
    DemParams {
        cohesion,
        hamaker: A,
        stiffness: Some(k),
        ..DemParams::default()
    }
}

fn pair_at_gap(s: f64) -> ParticleSet {
    ParticleSet::equal_spheres(vec![[0.0, 0.0, 0.0], [D + s, 0.0, 0.0]], D, RHO).unwrap()
}

#[test]
fn hamaker_force_follows_2_13_saturates_and_cuts_off() {
    let s_min = 1e-9;
    let s_max = D / 4.0;
    for &s in &[
        -2e-9, 2e-10, 1e-9, 3e-9, 1e-8, 1e-7, 1e-6, 4.9e-6, 5.1e-6, 1e-5,
    ] {
        let mut set = pair_at_gap(s);
        set.held = vec![true; 2];
        let mut solver = DemSolver::new(params(Cohesion::Hamaker, 10.0), &set, None).unwrap();
        solver.advance(&mut set, 1e-9, &NoExternalForce).unwrap();
        let f = solver.last_forces()[0][0];
        let expected = if s >= s_max {
            0.0
        } else {
            let sat = hamaker_force(A, D, s.max(s_min));
            if s < 0.0 { sat + 10.0 * s } else { sat }
        };
        assert!(
            (f - expected).abs() <= 1e-12 * expected.abs().max(1e-30),
            "s = {s:e}: force {f:e}, expected {expected:e}"
        );
        // Equal and opposite.
        assert_eq!(solver.last_forces()[1][0], -f);
    }
    // Saturation: the force at s_min is A d / (24 s_min^2) to 0.1 %.
    let f = hamaker_force(A, D, s_min);
    assert!((f / (A * D / (24.0 * s_min * s_min)) - 1.0).abs() < 1e-3);
}

/// The net attraction (N) on particle 0 of a static pair at gap s.
fn net_attraction(law: &PairLaw, s: f64) -> f64 {
    let side = Side {
        vel: [0.0; 3],
        omega: [0.0; 3],
        radius: D / 2.0,
        mass: 1.0,
    };
    law.pair_force([D + s, 0.0, 0.0], &side, &side, &mut false)[0]
}

/// The work to pull a bonded pair quasi-statically from its equilibrium overlap to s_max (J).
fn separation_work(cohesion: Cohesion, k: f64) -> f64 {
    let set = pair_at_gap(0.0);
    let solver = DemSolver::new(params(cohesion, k), &set, None).unwrap();
    let law = *solver.law();
    // Equilibrium overlap: net attraction zero, by bisection on [-1 um, 0].
    let (mut lo, mut hi) = (-1e-6, 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if net_attraction(&law, mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let s_eq = 0.5 * (lo + hi);
    let simpson = |a: f64, b: f64| {
        (b - a) / 6.0
            * (net_attraction(&law, a)
                + 4.0 * net_attraction(&law, 0.5 * (a + b))
                + net_attraction(&law, b))
    };
    let mut w = 0.0;
    let n = 4000;
    for i in 0..n {
        let a = s_eq + (0.0 - s_eq) * i as f64 / n as f64;
        let b = s_eq + (0.0 - s_eq) * (i + 1) as f64 / n as f64;
        w += simpson(a, b);
    }
    let s0 = 1e-14;
    w += net_attraction(&law, 0.0) * s0;
    let m = 200_000;
    let r = (D / 4.0 / s0).powf(1.0 / m as f64);
    let mut a = s0;
    for _ in 0..m {
        let b = a * r;
        w += simpson(a, b);
        a = b;
    }
    w
}

#[test]
fn gu_work_of_separation_does_not_depend_on_k_and_hamaker_does() {
    let ks = [10.0, 100.0, 7000.0];
    let gu: Vec<f64> = ks
        .iter()
        .map(|&k| separation_work(Cohesion::Gu, k))
        .collect();
    let ham: Vec<f64> = ks
        .iter()
        .map(|&k| separation_work(Cohesion::Hamaker, k))
        .collect();
    // The real contact's value: F_c^2/(2 k_r) + the work from contact to the cut-off.
    let f_c = hamaker_force(A, D, 1e-9);
    let w_real = f_c * f_c / (2.0 * 7000.0)
        + HamakerModel {
            hamaker: A,
            s_min: 1e-9,
            s_max_over_dp: 0.25,
        }
        .work_contact_to_cutoff(D);
    eprintln!(
        "real contact W = {w_real:e} J; Gu W(k = 10, 100, 7000) = {gu:?}; Hamaker W = {ham:?}"
    );
    for (k, w) in ks.iter().zip(&gu) {
        assert!(
            (w / w_real - 1.0).abs() < 0.02,
            "Gu, k = {k}: W = {w:e}, real contact {w_real:e}"
        );
    }
    let spread = |v: &[f64]| {
        let max = v.iter().cloned().fold(f64::MIN, f64::max);
        let min = v.iter().cloned().fold(f64::MAX, f64::min);
        max / min - 1.0
    };
    assert!(spread(&gu) < 0.02, "Gu: {gu:?}");
    // Hamaker: the soft spring stores F_c^2/(2k): 21 % more work at k = 10 than at 7000 N/m.
    assert!(spread(&ham) > 0.1, "Hamaker: {ham:?}");
    assert!((ham[2] / w_real - 1.0).abs() < 0.02);
}

/// Two particles at their equilibrium overlap pulled apart with relative speed `v`, without
/// damping (e = 1); returns whether they end beyond s_max and the largest gap reached.
fn separates(k: f64, v: f64) -> (bool, f64) {
    let p = DemParams {
        restitution: 1.0,
        ..params(Cohesion::Gu, k)
    };
    let set = pair_at_gap(0.0);
    let solver = DemSolver::new(p.clone(), &set, None).unwrap();
    let s_eq = -net_attraction(solver.law(), 0.0) / k;
    let mut set = pair_at_gap(s_eq);
    set.vel[0] = [-0.5 * v, 0.0, 0.0];
    set.vel[1] = [0.5 * v, 0.0, 0.0];
    let mut solver = DemSolver::new(p, &set, None).unwrap();
    let mut max_gap = f64::MIN;
    for _ in 0..200 {
        solver.advance(&mut set, 1e-4, &NoExternalForce).unwrap();
        let g = set.pos[1][0] - set.pos[0][0] - D;
        max_gap = max_gap.max(g);
        if g > D / 4.0 {
            return (true, max_gap);
        }
    }
    (false, max_gap)
}

#[test]
fn cohesive_pair_sticks_below_and_separates_above_its_energy_balance() {
    let m_pair = ParticleSet::equal_spheres(vec![[0.0; 3]], D, RHO)
        .unwrap()
        .mass[0]
        / 2.0;
    for k in [10.0, 100.0] {
        let w = separation_work(Cohesion::Gu, k);
        let v_c = (2.0 * w / m_pair).sqrt();
        eprintln!("k = {k}: W = {w:e} J, v_c = {v_c:e} m/s");
        let (sep, max_gap) = separates(k, 0.97 * v_c);
        assert!(
            !sep && max_gap < D / 4.0 && max_gap > 0.0,
            "k = {k}: 0.97 v_c separated (max gap {max_gap:e})"
        );
        let (sep, _) = separates(k, 1.03 * v_c);
        assert!(sep, "k = {k}: 1.03 v_c stayed bonded");
    }
}

#[test]
fn jkr_pair_settles_at_its_equilibrium_overlap_and_breaks_when_pulled_hard() {
    let gamma =
        gtab::model::groups::surface_energy(A, gtab::model::groups::SURFACE_ENERGY_DISTANCE);
    let p = DemParams {
        cohesion: Cohesion::Jkr,
        surface_energy: Some(gamma),
        youngs_modulus: 7e10,
        poisson_ratio: 0.25,
        ..DemParams::default()
    };
    let mut set = pair_at_gap(0.0);
    let mut solver = DemSolver::new(p.clone(), &set, None).unwrap();
    let gtab::dns::dem::cohesion::CohesionModel::Jkr(j) = solver.law().cohesion else {
        panic!("not JKR")
    };
    // Touching at rest: the adhesion pulls the pair to a = a_0, delta_0 = (2/3) 6^(1/3) delta_C.
    let delta_0 = 2.0 / 3.0 * 6f64.cbrt() * j.critical_overlap;
    let tau = solver.collision_time();
    solver
        .advance(&mut set, 400.0 * tau, &NoExternalForce)
        .unwrap();
    let overlap = D - (set.pos[1][0] - set.pos[0][0]);
    assert!(
        (overlap / delta_0 - 1.0).abs() < 0.01,
        "overlap {overlap:e}, delta_0 {delta_0:e}"
    );
    // Pulled apart much faster than the bond can hold: the contact breaks at -delta_C and the
    // pair flies apart.
    set.vel[0] = [-0.05, 0.0, 0.0];
    set.vel[1] = [0.05, 0.0, 0.0];
    solver
        .advance(&mut set, 200.0 * tau, &NoExternalForce)
        .unwrap();
    let gap = set.pos[1][0] - set.pos[0][0] - D;
    assert!(gap > 10.0 * j.critical_overlap, "gap {gap:e}");
    assert!(
        set.vel[1][0] > 0.04 && set.vel[1][0] < 0.05,
        "{:?}",
        set.vel[1]
    );
}

/// Quasi-static JKR loading and unloading of a held pair (Chen, Li & Marshall 2019): no force on
/// approach until the surfaces touch; the contact then forms with the attraction of a/a_0 =
/// (2/3)^(2/3), follows F_ne of the overlap, and on separation stays attractive past delta = 0
/// down to -delta_C, where it breaks at 5/9 F_C. The largest tension is the pull-off force
/// F_C = (3/2) pi w R*, w = 2 gamma. The bond survives a neighbour-list rebuild.
#[test]
fn jkr_pair_loading_unloading_hysteresis_and_pull_off_force() {
    let gamma =
        gtab::model::groups::surface_energy(A, gtab::model::groups::SURFACE_ENERGY_DISTANCE);
    let p = DemParams {
        cohesion: Cohesion::Jkr,
        surface_energy: Some(gamma),
        youngs_modulus: 7e10,
        poisson_ratio: 0.25,
        ..DemParams::default()
    };
    let mut set = pair_at_gap(D);
    set.held = vec![true; 2];
    let mut solver = DemSolver::new(p.clone(), &set, None).unwrap();
    let gtab::dns::dem::cohesion::CohesionModel::Jkr(j) = solver.law().cohesion else {
        panic!("not JKR")
    };
    let (dc, fc) = (j.critical_overlap, j.pull_off_force);
    let r_star = D / 4.0;
    assert!((fc / (1.5 * std::f64::consts::PI * 2.0 * gamma * r_star) - 1.0).abs() < 1e-12);
    let skin = p.skin_over_dp * D;
    // Attraction on particle 0 (towards particle 1, +x) at overlap delta; `shift` moves both.
    fn force_at(
        solver: &mut DemSolver,
        set: &mut ParticleSet,
        delta: f64,
        shift: f64,
    ) -> (f64, u64) {
        set.pos[0] = [0.0, shift, 0.0];
        set.pos[1] = [D - delta, shift, 0.0];
        let rep = solver.advance(set, 1e-12, &NoExternalForce).unwrap();
        assert_eq!(rep.substeps, 1);
        (solver.last_forces()[0][0], rep.neighbour_builds)
    }
    let mut at =
        |solver: &mut DemSolver, delta: f64, shift: f64| force_at(solver, &mut set, delta, shift);
    // delta(x) = 6^(1/3) delta_C (2 x^2 - (4/3) x^(1/2)), x = a/a_0.
    let delta_of = |x: f64| 6f64.cbrt() * dc * (2.0 * x * x - 4.0 / 3.0 * x.sqrt());
    let f_ne = |x: f64| 4.0 * fc * (x.powi(3) - x.powf(1.5));
    // Approach from -3 dc to 0 (exactly) in steps: no force until touch.
    for k in 0..300 {
        let delta = -3.0 * dc * (1.0 - k as f64 / 300.0);
        assert!(delta < 0.0);
        assert_eq!(
            at(&mut solver, delta, 0.0).0,
            0.0,
            "approach at delta = {delta:e}"
        );
    }
    let (f0, _) = at(&mut solver, 0.0, 0.0);
    assert!((f0 / (8.0 / 9.0 * fc) - 1.0).abs() < 1e-9, "jump-in {f0:e}");
    assert_eq!(solver.bonded_pairs(), vec![[0, 1]]);
    // Loaded: the force follows F_ne on the contact radius that the overlap fixes.
    for x in [0.8, 1.0, 1.5, 2.0] {
        let (f, _) = at(&mut solver, delta_of(x), 0.0);
        assert!(
            (f + f_ne(x)).abs() < 1e-6 * fc,
            "x = {x}: {f:e} vs {:e}",
            -f_ne(x)
        );
    }
    // Unloading from delta(2) to -2 dc, finely around the break at -dc (there the force has
    // an infinite slope in delta); past -0.25 dc both particles move by 3 skins, which
    // rebuilds the neighbour list while the pair is stretched and bonded.
    let hi = delta_of(2.0);
    let fine = 1e-6 * dc;
    let mut deltas: Vec<f64> = (0..4000)
        .map(|k| hi - (hi + 0.99 * dc) * k as f64 / 4000.0)
        .collect();
    deltas.extend((0..20_000).map(|k| -0.99 * dc - fine * k as f64));
    deltas.extend((0..100).map(|k| -1.01 * dc - 0.01 * dc * k as f64));
    let (mut f_max, mut last_attraction, mut broke_at, mut builds_bonded) = (0.0f64, 0.0, None, 0);
    for &delta in &deltas {
        let shift = if delta < -0.25 * dc { 3.0 * skin } else { 0.0 };
        let (f, builds) = at(&mut solver, delta, shift);
        if delta < 0.0 && broke_at.is_none() {
            if f > 0.0 {
                last_attraction = f;
                builds_bonded += builds;
                assert_eq!(solver.bonded_pairs(), vec![[0, 1]]);
            } else {
                broke_at = Some(delta);
            }
        }
        if broke_at.is_some() {
            assert_eq!(f, 0.0, "force after the break at delta = {delta:e}");
        }
        f_max = f_max.max(f);
    }
    let broke_at = broke_at.expect("the contact never broke");
    assert!(
        (broke_at + dc).abs() <= 1.5 * fine,
        "broke at {broke_at:e}, -delta_C = {:e}",
        -dc
    );
    assert!(
        (f_max / fc - 1.0).abs() < 0.01,
        "largest tension {f_max:e} vs F_C {fc:e}"
    );
    assert!(
        (last_attraction / (5.0 / 9.0 * fc) - 1.0).abs() < 0.01,
        "force at necking {last_attraction:e}"
    );
    assert!(builds_bonded >= 1, "no neighbour rebuild while bonded");
    assert!(solver.bonded_pairs().is_empty());
    // Hysteresis: at delta = -dc/2 the approaching pair feels nothing, the separating one F_C.
    let mut fresh_set = pair_at_gap(D);
    fresh_set.held = vec![true; 2];
    let mut fresh = DemSolver::new(p, &fresh_set, None).unwrap();
    fresh_set.pos[1] = [D + 0.5 * dc, 0.0, 0.0];
    fresh
        .advance(&mut fresh_set, 1e-12, &NoExternalForce)
        .unwrap();
    assert_eq!(fresh.last_forces()[0][0], 0.0);
}
