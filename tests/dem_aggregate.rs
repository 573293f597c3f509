//! Many-particle checks on a packed aggregate: cell lists against brute force, momentum
//! conservation of an isolated aggregate, independence of the thread count, and packing.

use gtab::dns::dem::neighbour::{Domain, GapFraction, PairList, brute_force_pairs};
use gtab::dns::dem::packing::{Aggregate, PackParams, pack};
use gtab::dns::dem::{DemParams, DemSolver, NoExternalForce, ParticleSet};
use gtab::util::progress::NoProgress;
use gtab::util::threads::with_threads;
use rand::{RngExt, SeedableRng};

fn packed_682() -> ParticleSet {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("calibration/aggregates/d10_n682.json");
    Aggregate::load(&path, 20e-6, 2650.0)
        .unwrap()
        .to_particles()
        .unwrap()
}

fn agitate(set: &mut ParticleSet, speed: f64, seed: u64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for i in 0..set.len() {
        for k in 0..3 {
            set.vel[i][k] = speed * (2.0 * rng.random::<f64>() - 1.0);
            set.omega[i][k] = speed / 1e-5 * (2.0 * rng.random::<f64>() - 1.0);
        }
    }
}

#[test]
fn cell_lists_equal_brute_force_on_the_packed_aggregate() {
    let mut set = packed_682();
    let d = set.diameter[0];
    for range in [GapFraction(0.25), GapFraction(0.0)] {
        let want = brute_force_pairs(&set, Domain::Open, &range);
        let mut list = PairList::default();
        list.build(&set, Domain::Open, &range, 0.1 * d);
        assert_eq!(list.interacting_pairs(&set, Domain::Open, &range), want);
        assert!(want.len() > 2 * set.len(), "{} pairs", want.len());
    }
    // The same aggregate straddling the faces of a periodic box of side 14 d_p (positions
    // wrapped into the box): the same pairs by minimum image.
    let l = 14.0 * d;
    let range = GapFraction(0.25);
    let want = brute_force_pairs(&set, Domain::Open, &range);
    for x in &mut set.pos {
        for c in x.iter_mut() {
            *c = c.rem_euclid(l);
        }
    }
    let mut list = PairList::default();
    list.build(&set, Domain::Periodic(l), &range, 0.1 * d);
    assert_eq!(
        list.interacting_pairs(&set, Domain::Periodic(l), &range),
        want
    );
    assert_eq!(brute_force_pairs(&set, Domain::Periodic(l), &range), want);
}

#[test]
fn isolated_aggregate_conserves_momentum_and_threads_do_not_matter() {
    let mut start = packed_682();
    agitate(&mut start, 2e-3, 11);
    let run = |threads: usize| {
        with_threads(threads, || {
            let mut set = start.clone();
            let mut solver = DemSolver::new(DemParams::default(), &set, None).unwrap();
            // the parallel path even for this small set
            solver.set_parallel_min_pairs(0);
            let dt = solver.step_bound(&set, &NoExternalForce);
            let rep = solver
                .advance(&mut set, 300.0 * dt, &NoExternalForce)
                .unwrap();
            assert!(rep.substeps >= 300 && rep.interacting_pairs > set.len());
            set
        })
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.pos, two.pos, "positions differ between 1 and 2 threads");
    assert_eq!(one.vel, two.vel);
    assert_eq!(one.omega, two.omega);
    let scale: f64 = start
        .vel
        .iter()
        .zip(&start.mass)
        .map(|(v, m)| m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
        .sum();
    let (p0, p1) = (start.momentum(), one.momentum());
    for k in 0..3 {
        assert!(
            (p1[k] - p0[k]).abs() < 1e-13 * scale,
            "momentum {p0:?} -> {p1:?}"
        );
    }
    let c = start.centre_of_mass();
    let (l0, l1) = (start.angular_momentum(c), one.angular_momentum(c));
    let l_scale = scale * 20e-6 * 10.0;
    for k in 0..3 {
        assert!(
            (l1[k] - l0[k]).abs() < 1e-8 * l_scale,
            "angular momentum {l0:?} -> {l1:?}"
        );
    }
}

#[test]
fn packing_gives_one_aggregate_independent_of_threads() {
    let params = PackParams {
        n_p: 80,
        seed: 5,
        fall_times: 2.0,
        ramp_collision_times: 200.0,
        relax_collision_times: 100.0,
        ..PackParams::default()
    };
    let a1 = with_threads(1, || pack(&params, &mut NoProgress).unwrap());
    let a2 = with_threads(2, || pack(&params, &mut NoProgress).unwrap());
    assert_eq!(
        a1.positions, a2.positions,
        "packing differs between 1 and 2 threads"
    );
    let s = a1.summary.clone().unwrap();
    assert_eq!(s.n_p, 80);
    assert_eq!(s.clusters, 1, "{s:?}");
    assert_eq!(s.largest_cluster, 80);
    assert!(s.max_overlap_over_dp < 0.01, "{s:?}");
    // A compact aggregate: solid fraction well above a loose fractal's (the short schedule of
    // this test leaves the surface particles rattling, so contacts are not counted here).
    assert!(s.solid_fraction > 0.45 && s.solid_fraction < 0.75, "{s:?}");
    assert!(s.d_f > 2.5 && s.d_f < 3.1, "{s:?}");
}

#[test]
fn packing_resumes_from_its_checkpoint() {
    let params = PackParams {
        n_p: 30,
        seed: 2,
        fall_times: 1.5,
        ramp_collision_times: 100.0,
        relax_collision_times: 50.0,
        ..PackParams::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("a.json.checkpoint");
    let whole = with_threads(1, || {
        gtab::dns::dem::packing::pack_resumable(&params, &mut NoProgress, None, None)
    })
    .unwrap()
    .unwrap();
    let stopped = with_threads(1, || {
        gtab::dns::dem::packing::pack_resumable(&params, &mut NoProgress, Some(&ck), Some(1e-3))
    })
    .unwrap();
    assert!(stopped.is_none() && ck.exists());
    // Other parameters refuse the checkpoint.
    let other = PackParams {
        seed: 3,
        ..params.clone()
    };
    let err = gtab::dns::dem::packing::pack_resumable(&other, &mut NoProgress, Some(&ck), None)
        .unwrap_err();
    assert!(err.to_string().contains("other parameters"), "{err}");
    let resumed = with_threads(1, || {
        gtab::dns::dem::packing::pack_resumable(&params, &mut NoProgress, Some(&ck), None)
    })
    .unwrap()
    .unwrap();
    assert!(!ck.exists(), "the checkpoint is removed at the end");
    let (a, b) = (whole.summary.unwrap(), resumed.summary.unwrap());
    assert_eq!(b.n_p, 30);
    assert_eq!(b.clusters, 1);
    // Round-off differences grow chaotically in a packing, so compare the morphology.
    assert!(
        (a.r_g_over_dp - b.r_g_over_dp).abs() < 0.1 * a.r_g_over_dp,
        "{a:?} vs {b:?}"
    );
}

#[test]
fn stored_5484_aggregate_meets_the_paper_morphology() {
    // The recorded `gtab pack --particles 5484` run (VALIDATION.md, DEM), re-measured from
    // its positions: one aggregate, D_f within 0.05 of the paper's 2.94, random close packing.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("calibration/aggregates/d20_n5484.json");
    let agg = Aggregate::load(&path, 20e-6, 2650.0).unwrap();
    let s = agg.summarize(0.25);
    assert_eq!(s.n_p, 5484);
    assert_eq!(s.clusters, 1);
    assert!((s.d_f - 2.94).abs() < 0.05, "{s:?}");
    assert!(s.solid_fraction > 0.58 && s.solid_fraction < 0.66, "{s:?}");
    assert!(s.max_overlap_over_dp < 0.01, "{s:?}");
    assert!(s.coordination_number > 5.0, "{s:?}");
}

/// JKR with the surface energy of A = 1e-20 J and a silica glass.
fn jkr_params() -> DemParams {
    let gamma =
        gtab::model::groups::surface_energy(1e-20, gtab::model::groups::SURFACE_ENERGY_DISTANCE);
    DemParams {
        cohesion: gtab::dns::dem::Cohesion::Jkr,
        surface_energy: Some(gamma),
        youngs_modulus: 7e10,
        poisson_ratio: 0.25,
        ..DemParams::default()
    }
}

/// A coupled checkpoint carries the JKR contact history: a solver made afresh from the saved
/// particle state and `bonded_pairs` continues bit for bit like the one that kept running, and
/// one made without the history does not.
#[test]
fn jkr_history_restored_into_a_new_solver_continues_bit_for_bit() {
    let mut set = packed_682();
    agitate(&mut set, 5e-3, 21);
    let params = jkr_params();
    let mut solver = DemSolver::new(params.clone(), &set, None).unwrap();
    let dt_outer = 5.0 * solver.collision_time();
    solver
        .advance(&mut set, dt_outer, &NoExternalForce)
        .unwrap();
    let saved = set.clone();
    let history = solver.bonded_pairs();
    assert!(history.len() > set.len() / 2, "{} bonds", history.len());
    assert!(history.windows(2).all(|w| w[0] < w[1] && w[0][0] < w[0][1]));
    // Some bonds are stretched (gap > 0): a fresh solver would not form them.
    let stretched = history
        .iter()
        .filter(|p| {
            let (a, b) = (saved.pos[p[0] as usize], saved.pos[p[1] as usize]);
            let r = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
            r > 20e-6
        })
        .count();
    assert!(stretched > 0, "no stretched bond to restore");
    solver
        .advance(&mut set, dt_outer, &NoExternalForce)
        .unwrap();

    let mut restored_set = saved.clone();
    let mut restored = DemSolver::new(params.clone(), &restored_set, None).unwrap();
    restored.set_bonded_pairs(&history);
    assert_eq!(restored.bonded_pairs(), history);
    restored
        .advance(&mut restored_set, dt_outer, &NoExternalForce)
        .unwrap();
    assert_eq!(restored_set.pos, set.pos);
    assert_eq!(restored_set.vel, set.vel);
    assert_eq!(restored_set.omega, set.omega);
    assert_eq!(restored.bonded_pairs(), solver.bonded_pairs());

    let mut forgetful_set = saved;
    let mut forgetful = DemSolver::new(params, &forgetful_set, None).unwrap();
    forgetful
        .advance(&mut forgetful_set, dt_outer, &NoExternalForce)
        .unwrap();
    assert_ne!(forgetful_set.vel, set.vel, "the history made no difference");
}

/// The neighbour-list skin is a numerical choice only: listed pairs beyond the interaction
/// range add exact zeros, so an agitated cohesive aggregate (Gu et al. and JKR, whose contact
/// history crosses rebuilds) takes the same path bit for bit with skins that rebuild the list at
/// different sub-steps, on one thread and on two.
#[test]
fn the_neighbour_skin_changes_no_bit() {
    use gtab::dns::dem::Cohesion;
    let mut start = packed_682();
    agitate(&mut start, 2e-2, 5);
    let laws = [
        DemParams {
            cohesion: Cohesion::Gu,
            hamaker: 1e-20,
            ..DemParams::default()
        },
        jkr_params(),
    ];
    for law in laws {
        let run = |skin: f64, threads: usize| {
            with_threads(threads, || {
                let mut set = start.clone();
                let params = DemParams {
                    skin_over_dp: skin,
                    ..law.clone()
                };
                let mut solver = DemSolver::new(params, &set, None).unwrap();
                solver.set_parallel_min_pairs(0);
                let dt = 40.0 * solver.collision_time();
                let rep = solver.advance(&mut set, dt, &NoExternalForce).unwrap();
                (set, rep.neighbour_builds, solver.bonded_pairs())
            })
        };
        let (thin, thin_builds, thin_bonds) = run(0.002, 1);
        let (thick, thick_builds, thick_bonds) = run(0.6, 2);
        assert!(
            thin_builds > thick_builds + 2,
            "{:?}: builds {thin_builds} and {thick_builds}",
            law.cohesion
        );
        assert_eq!(thin.pos, thick.pos, "{:?}", law.cohesion);
        assert_eq!(thin.vel, thick.vel);
        assert_eq!(thin.omega, thick.omega);
        assert_eq!(thin_bonds, thick_bonds);
    }
}
