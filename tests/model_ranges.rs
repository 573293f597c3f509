//! Inside the table of input ranges every prediction is finite: inputs drawn log-uniformly over
//! each range (and at its corners), through the validated constructors, give outputs that pass
//! `Prediction::check` from the unchecked `predict`, `predict_batch` and `ParcelState::advance`.

use gtab::model::ranges::range;
use gtab::model::*;
use proptest::prelude::*;

/// A value of the range of `key` from `u` in [0, 1]: log-uniform where the range spans decades,
/// its ends at u = 0 and u = 1.
fn value(key: &str, u: f64) -> f64 {
    let r = range(key);
    let lo = if r.lo_open || r.lo == 0.0 {
        if r.lo == 0.0 {
            r.hi * 1e-12
        } else {
            r.lo * (1.0 + 1e-12)
        }
    } else {
        r.lo
    };
    if r.hi / lo > 100.0 {
        (lo.ln() + u * (r.hi.ln() - lo.ln())).exp().min(r.hi)
    } else {
        (lo + u * (r.hi - lo)).min(r.hi)
    }
}

/// u in [0, 1], often exactly at an end.
fn unit() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(1.0), 0.0..=1.0f64, 0.0..=1.0f64]
}

fn case_of(u: &[f64]) -> Result<(Case, Coefficients), ModelError> {
    let v = |i: usize, key: &str| value(key, u[i]);
    let particle = Particle {
        diameter: v(0, "particle.diameter"),
        density: v(1, "particle.density"),
        hamaker: if u[2] < 0.1 {
            0.0
        } else {
            v(2, "particle.hamaker")
        },
        restitution: v(3, "particle.restitution"),
        youngs_modulus: (u[4] > 0.5).then(|| v(4, "particle.youngs_modulus")),
    };
    // D between d_p and its upper bound, log-uniform.
    let d = particle.diameter * (range("aggregate.diameter").hi / particle.diameter).powf(u[5]);
    let phi_c = v(7, "aggregate.max_solid_fraction");
    let aggregate = Aggregate {
        diameter: d,
        solid_fraction: Some(phi_c * u[6].clamp(1e-9, 1.0 - 1e-9)),
        max_solid_fraction: Some(phi_c),
        particles: (u[8] > 0.5).then(|| v(8, "aggregate.particles")),
    };
    let fluid = Fluid {
        density: v(9, "fluid.density"),
        kinematic_viscosity: v(10, "fluid.kinematic_viscosity"),
    };
    let nu = fluid.kinematic_viscosity;
    let turbulence = match (u[11] * 3.0) as usize {
        0 => Turbulence::from_urms_eta(v(12, "turbulence.u_rms"), v(13, "turbulence.eta"), nu),
        1 => Turbulence::from_k_epsilon(v(12, "turbulence.k"), v(13, "turbulence.epsilon"), nu),
        _ => Turbulence::from_re_lambda_eta(
            v(12, "turbulence.re_lambda"),
            v(13, "turbulence.eta"),
            nu,
        ),
    }?;
    let options = ModelOptions {
        surface_energy_distance: v(14, "options.surface_energy_distance"),
        saturation_distance: v(15, "options.saturation_distance"),
        viscosity_exponent: v(16, "options.viscosity_exponent"),
        bond_factor: v(17, "options.bond_factor"),
        ..ModelOptions::default()
    };
    let case = Case::with_options(particle, aggregate, fluid, turbulence, options)?;
    let crit = v(24, "coefficients.ad_eta_crit");
    let c = Coefficients {
        c_f: v(18, "coefficients.c_f"),
        c_k: v(19, "coefficients.c_k"),
        c_d: v(20, "coefficients.c_d"),
        c_b: v(21, "coefficients.c_b"),
        c_theta: v(22, "coefficients.c_theta"),
        rate_constant: v(23, "coefficients.rate_constant"),
        ad_eta_crit: crit,
        ad_eta_instant: crit * u[25].min(1.0 - 1e-9),
    };
    c.validate()?;
    Ok((case, c))
}

/// Draws 3000 cases; at least half must be valid (so that the property is not vacuous), and
/// every valid one must give finite outputs from the unchecked calls.
#[test]
fn every_prediction_inside_the_ranges_is_finite() {
    use proptest::test_runner::{Config, TestRunner};
    let mut runner = TestRunner::new(Config {
        cases: 3000,
        failure_persistence: None,
        ..Config::default()
    });
    let valid = std::cell::Cell::new(0usize);
    let refused = std::cell::RefCell::new(std::collections::BTreeMap::<String, usize>::new());
    runner
        .run(
            &(prop::collection::vec(unit(), 26), -12.0..3.0f64),
            |(u, dt_exp)| {
                let (case, c) = match case_of(&u) {
                    Ok(x) => x,
                    Err(e) => {
                        *refused
                            .borrow_mut()
                            .entry(e.field().unwrap_or("?").to_string())
                            .or_default() += 1;
                        return Ok(());
                    }
                };
                valid.set(valid.get() + 1);
                let p = predict(&case, &c);
                prop_assert!(
                    p.check(&case, &c).is_ok(),
                    "{:?}\n{case:?}\n{c:?}\n{p:?}",
                    p.check(&case, &c)
                );
                let mut out = vec![p; 2];
                predict_batch(&[case, case], &c, &mut out);
                prop_assert!(out.iter().all(|q| q.check(&case, &c).is_ok()));
                let mut parcel = ParcelState::new(&case);
                for _ in 0..3 {
                    let step = parcel.advance(&case, &c, 10f64.powf(dt_exp));
                    prop_assert!(
                        parcel.validate().is_ok()
                            && step.released.is_finite()
                            && step.breakup_rate.is_finite(),
                        "{parcel:?} {step:?}\n{case:?}\n{c:?}"
                    );
                }
                Ok(())
            },
        )
        .unwrap();
    assert!(
        valid.get() >= 1500,
        "only {} of 3000 drawn cases valid; refused by {:?}",
        valid.get(),
        refused.borrow()
    );
}

/// The README's table of inputs is the table of `src/model/ranges.rs`, row for row.
#[test]
fn the_readme_table_gives_every_range() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    for r in gtab::model::ranges::INPUTS {
        let interval = r.describe();
        let interval = interval
            .trim_start_matches("a number in ")
            .trim_end_matches(r.unit)
            .trim();
        let unit = if r.unit.is_empty() { "-" } else { r.unit };
        let row = format!("| `{}` | {interval} | {unit} |", r.key);
        assert!(readme.contains(&row), "README.md lacks the row {row}");
    }
    for key in [
        "parcel.y",
        "parcel.n_c",
        "parcel.age",
        "parcel.breakup_age",
        "`dt`",
        "--threads",
    ] {
        assert!(
            readme.contains(key),
            "README.md does not give the range of {key}"
        );
    }
}
