//! The G-TAB model end to end: regimes, groups against their definitions, invalid inputs,
//! the parcel API against the analytic t_br, batch against serial.

use gtab::model::*;

fn turb(u: f64, eta: f64) -> Turbulence {
    Turbulence::from_urms_eta(u, eta, 1.5e-5).unwrap()
}

fn paper64(hamaker: f64) -> Case {
    paper_case(20.0, hamaker, paper_turbulence(64.0).unwrap()).unwrap()
}

#[test]
fn paper_turbulence_reproduces_table_1() {
    for (re, dp_eta) in [(30.0, 0.19), (43.0, 0.42), (64.0, 0.80)] {
        let t = paper_turbulence(re).unwrap();
        let case = paper_case(10.0, 1e-20, t).unwrap();
        let g = Groups::new(&case);
        assert!((g.re_lambda / re - 1.0).abs() < 1e-12, "{}", g.re_lambda);
        assert!((g.dp_over_eta / dp_eta - 1.0).abs() < 1e-12);
        // lambda = sqrt(15 nu/eps) u and tau_f = eta^2/nu.
        assert!((g.tau_f - t.eta * t.eta / 1.5e-5).abs() < 1e-12 * g.tau_f);
    }
    assert!(paper_turbulence(50.0).is_none());
}

#[test]
fn groups_follow_their_definitions() {
    let case = paper64(1e-19);
    let g = Groups::new(&case);
    let t = case.turbulence();
    let gamma = 1e-19 / (24.0 * std::f64::consts::PI * (0.165e-9f64).powi(2));
    assert!((g.gamma / gamma - 1.0).abs() < 1e-14);
    let ad = 2.0 * gamma / (2650.0 * t.u_rms.powi(2) * 20e-6);
    assert!((g.ad / ad - 1.0).abs() < 1e-14);
    // Ad_eta = Ad d_p/(2 eta) (the paper's "Ad (d_p/eta)" drops the 1/2).
    assert!((g.ad_eta / (g.ad * 20e-6 / (2.0 * t.eta)) - 1.0).abs() < 1e-14);
    assert!((g.re_d / (t.u_rms * 400e-6 / 1.5e-5) - 1.0).abs() < 1e-14);
    let tau_p = 2650.0 * 400e-12 / (18.0 * 1.2 * 1.5e-5);
    assert!((g.tau_p / tau_p - 1.0).abs() < 1e-14);
}

#[test]
fn regimes_follow_ad_eta_thresholds() {
    let c = Coefficients::default();
    let mut seen = [false; 3];
    for i in 0..60 {
        let a = 1e-21 * 10f64.powf(i as f64 / 15.0);
        let p = predict(&paper64(a), &c);
        let ad_eta = p.groups.ad_eta;
        match p.regime {
            Regime::Instantaneous => {
                seen[0] = true;
                assert!(ad_eta <= 0.5);
                assert_eq!(p.t_br, Some(0.0));
                assert!(p.breakup_rate > 0.0);
            }
            Regime::Delayed => {
                seen[1] = true;
                assert!(ad_eta > 0.5 && ad_eta <= 1.8);
                let t = p
                    .t_br
                    .expect("default coefficients break in the delayed regime");
                assert!(t > 0.0);
                assert!(p.criterion_agrees);
                assert!((p.t_br_over_tau_f.unwrap() - t / p.groups.tau_f).abs() < 1e-9 * t);
            }
            Regime::None => {
                seen[2] = true;
                assert!(ad_eta > 1.8);
                assert_eq!(p.t_br, None);
                assert_eq!(p.breakup_rate, 0.0);
            }
        }
    }
    assert_eq!(seen, [true; 3]);
}

#[test]
fn t_br_grows_with_adhesion_in_the_delayed_regime() {
    let c = Coefficients::default();
    let mut last = 0.0;
    for i in 0..20 {
        let a = 4e-19 + 4e-20 * i as f64;
        let p = predict(&paper64(a), &c);
        if p.regime == Regime::Delayed {
            let t = p.t_br.unwrap();
            assert!(t > last, "t_br must increase with A");
            last = t;
        }
    }
    assert!(last > 0.0);
}

#[test]
fn k_epsilon_and_re_lambda_forms_agree() {
    let nu = 1.5e-5;
    let a = Turbulence::from_urms_eta(2.0, 30e-6, nu).unwrap();
    let k = 1.5 * a.u_rms * a.u_rms;
    let b = Turbulence::from_k_epsilon(k, a.epsilon, nu).unwrap();
    assert!((a.u_rms - b.u_rms).abs() < 1e-14 && (a.eta - b.eta).abs() < 1e-18);
    let re = gtab::model::groups::taylor_reynolds(a.u_rms, a.epsilon, nu);
    let c = Turbulence::from_re_lambda_eta(re, a.eta, nu).unwrap();
    assert!((c.u_rms / a.u_rms - 1.0).abs() < 1e-13);
    let spec: TurbulenceSpec = toml::from_str("k = 6.0\nepsilon = 1e4").unwrap();
    assert!(matches!(spec, TurbulenceSpec::KEpsilon { .. }));
}

fn base_parts() -> (Particle, Aggregate, Fluid, Turbulence) {
    (
        Particle {
            diameter: 20e-6,
            density: 2650.0,
            hamaker: 1e-19,
            restitution: 0.9,
            youngs_modulus: None,
        },
        Aggregate {
            diameter: 400e-6,
            ..Default::default()
        },
        Fluid::default(),
        turb(2.4, 25e-6),
    )
}

#[test]
fn every_invalid_input_is_named() {
    let (p, a, f, t) = base_parts();
    let check = |r: Result<Case, ModelError>, field: &str| {
        let e = r.expect_err(field);
        assert_eq!(e.field(), Some(field), "{e}");
        assert!(e.to_string().contains(field));
    };
    check(
        Case::new(
            Particle {
                diameter: -1.0,
                ..p
            },
            a,
            f,
            t,
        ),
        "particle.diameter",
    );
    check(
        Case::new(
            Particle {
                diameter: f64::NAN,
                ..p
            },
            a,
            f,
            t,
        ),
        "particle.diameter",
    );
    check(
        Case::new(Particle { density: 0.0, ..p }, a, f, t),
        "particle.density",
    );
    check(
        Case::new(
            Particle {
                hamaker: -1e-20,
                ..p
            },
            a,
            f,
            t,
        ),
        "particle.hamaker",
    );
    check(
        Case::new(
            Particle {
                restitution: 1.5,
                ..p
            },
            a,
            f,
            t,
        ),
        "particle.restitution",
    );
    check(
        Case::new(
            Particle {
                youngs_modulus: Some(-1.0),
                ..p
            },
            a,
            f,
            t,
        ),
        "particle.youngs_modulus",
    );
    check(
        Case::new(
            p,
            Aggregate {
                diameter: 1e-6,
                ..a
            },
            f,
            t,
        ),
        "aggregate.diameter",
    );
    check(
        Case::new(
            p,
            Aggregate {
                solid_fraction: Some(0.64),
                ..a
            },
            f,
            t,
        ),
        "aggregate.solid_fraction",
    );
    check(
        Case::new(
            p,
            Aggregate {
                solid_fraction: Some(0.7),
                max_solid_fraction: Some(0.64),
                ..a
            },
            f,
            t,
        ),
        "aggregate.solid_fraction",
    );
    // The paper's own N_p = 5484 in D = 20 d_p is above random close packing.
    check(
        Case::new(
            p,
            Aggregate {
                particles: Some(5484.0),
                ..a
            },
            f,
            t,
        ),
        "aggregate.particles",
    );
    check(
        Case::new(
            p,
            Aggregate {
                max_solid_fraction: Some(1.2),
                ..a
            },
            f,
            t,
        ),
        "aggregate.max_solid_fraction",
    );
    check(
        Case::new(p, a, Fluid { density: -1.0, ..f }, t),
        "fluid.density",
    );
    check(
        Case::new(
            p,
            a,
            Fluid {
                kinematic_viscosity: 0.0,
                ..f
            },
            t,
        ),
        "fluid.kinematic_viscosity",
    );
    let bad_t = Turbulence {
        u_rms: f64::INFINITY,
        ..t
    };
    check(Case::new(p, a, f, bad_t), "turbulence.u_rms");
    assert_eq!(
        Turbulence::from_k_epsilon(1.0, -1.0, 1.5e-5)
            .unwrap_err()
            .field(),
        Some("turbulence.epsilon")
    );
    assert_eq!(
        Turbulence::from_re_lambda_eta(0.0, 1e-5, 1.5e-5)
            .unwrap_err()
            .field(),
        Some("turbulence.re_lambda")
    );
}

#[test]
fn solid_fraction_defaults() {
    let (p, a, f, t) = base_parts();
    assert_eq!(Case::new(p, a, f, t).unwrap().solid_fraction(), 0.6);
    let with_n = Case::new(
        p,
        Aggregate {
            particles: Some(4000.0),
            ..a
        },
        f,
        t,
    )
    .unwrap();
    assert!((with_n.solid_fraction() - 0.5).abs() < 1e-14);
    assert_eq!(with_n.particles(), 4000.0);
}

#[test]
fn parcel_reproduces_the_analytic_breakup_time_for_any_step() {
    let c = Coefficients::default();
    for a in [5e-19, 6.5e-19, 8e-19] {
        let case = paper64(a);
        let p = predict(&case, &c);
        assert_eq!(p.regime, Regime::Delayed);
        let t_br = p.t_br.unwrap();
        for &frac in &[1e-3, 0.037, 0.5, 0.999, 1.0, 3.0, 1e3, 1e6] {
            let dt = frac * t_br;
            let mut s = ParcelState::new(&case);
            let mut steps = 0;
            while !s.broken {
                s.advance(&case, &c, dt);
                steps += 1;
                assert!(steps < 2_000_000);
            }
            assert!(
                (s.breakup_age / t_br - 1.0).abs() < 1e-9,
                "A={a} dt={frac} t_br: {} vs {t_br}",
                s.breakup_age
            );
            // Then N_c falls at the rate (4.15) from the breakup instant on.
            let n_expected = (case.particles() - p.breakup_rate * (s.age - t_br)).max(1.0);
            assert!((s.n_c - n_expected).abs() < 1e-6 * case.particles());
            assert!(s.y.is_finite() && s.dydt.is_finite());
        }
    }
}

#[test]
fn parcel_fragments_fully_and_reports_the_breakup_instant() {
    let c = Coefficients::default();
    let case = paper64(6e-19);
    let p = predict(&case, &c);
    let t_br = p.t_br.unwrap();
    let mut s = ParcelState::new(&case);
    let first = s.advance(&case, &c, 0.5 * t_br);
    assert!(first.breakup_in_step.is_none() && first.released == 0.0);
    let second = s.advance(&case, &c, t_br);
    assert!((second.breakup_in_step.unwrap() - 0.5 * t_br).abs() < 1e-9 * t_br);
    let tf = p.full_fragmentation_time.unwrap();
    s.advance(&case, &c, 10.0 * tf);
    assert!(s.fragmented());
    // Instantaneous regime: breaks at the start of the first step.
    let weak = paper64(1e-21);
    let mut s = ParcelState::new(&weak);
    let st = s.advance(&weak, &c, 1e-6);
    assert_eq!(st.breakup_in_step, Some(0.0));
    // No-breakup regime: y evolves, nothing breaks.
    let strong = paper64(1e-17);
    let mut s = ParcelState::new(&strong);
    for _ in 0..100 {
        s.advance(&strong, &c, 1e-3);
    }
    assert!(!s.broken && s.n_c == strong.particles() && s.y.is_finite());
}

#[test]
fn parcel_in_changing_turbulence_matches_piecewise_exact_solution() {
    // Calm then strong turbulence: the parcel must integrate through the calm phase exactly and
    // break in the strong one; compare with a fine sub-stepping of the same piecewise problem.
    let c = Coefficients::default();
    let calm = paper64(7e-19).with_turbulence(turb(1.8, 25e-6)).unwrap();
    let strong = paper64(7e-19);
    let run = |n_sub: usize| {
        let mut s = ParcelState::new(&strong);
        let dt = 2e-3 / n_sub as f64;
        for _ in 0..n_sub {
            s.advance(&calm, &c, dt);
        }
        let mut k = 0;
        while !s.broken && k < 100_000 {
            s.advance(&strong, &c, 1e-3 / n_sub as f64);
            k += 1;
        }
        s.breakup_age
    };
    let coarse = run(1);
    let fine = run(1000);
    assert!(coarse.is_finite());
    assert!((coarse / fine - 1.0).abs() < 1e-9, "{coarse} vs {fine}");
}

#[test]
fn batch_equals_serial_exactly() {
    let c = Coefficients::default();
    let cases: Vec<Case> = (0..5000)
        .map(|i| {
            let u = 0.5 + 3.0 * (i as f64 / 5000.0);
            paper64(1e-20 + 1e-21 * (i % 997) as f64)
                .with_turbulence(turb(u, 20e-6 + 1e-8 * (i % 101) as f64))
                .unwrap()
        })
        .collect();
    let p0 = predict(&cases[0], &c);
    let mut par = vec![p0; cases.len()];
    let mut ser = vec![p0; cases.len()];
    predict_batch(&cases, &c, &mut par);
    gtab::model::batch::predict_batch_serial(&cases, &c, &mut ser);
    assert!(par == ser);
    let turbs: Vec<Turbulence> = cases.iter().map(|k| *k.turbulence()).collect();
    let cells = predict_cells(&cases[0], &turbs, &c);
    assert_eq!(cells.len(), cases.len());
    assert!(cells[17].as_ref().unwrap().groups.ad_eta > 0.0);
}
