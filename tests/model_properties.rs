//! Property tests of the G-TAB model over wide parameter ranges.

use gtab::model::*;
use proptest::prelude::*;

fn case(d_p: f64, rho_p: f64, hamaker: f64, d_over_dp: f64, phi: f64, u: f64, eta: f64) -> Case {
    Case::new(
        Particle {
            diameter: d_p,
            density: rho_p,
            hamaker,
            restitution: 0.9,
            youngs_modulus: Some(7e10),
        },
        Aggregate {
            diameter: d_over_dp * d_p,
            solid_fraction: Some(phi),
            ..Default::default()
        },
        Fluid::default(),
        Turbulence::from_urms_eta(u, eta, 1.5e-5).unwrap(),
    )
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn no_nan_and_consistent_regimes(
        ld_p in -6.5f64..-3.5,
        rho_p in 500.0f64..8000.0,
        la in -22.0f64..-16.0,
        d_over_dp in 1.0f64..100.0,
        phi in 0.05f64..0.639,
        lu in -2.0f64..1.5,
        leta in -6.0f64..-3.0,
        lck in -6.0f64..-2.0,
        cd in 0.0f64..3.0,
    ) {
        let c = Coefficients { c_k: 10f64.powf(lck), c_d: cd, ..Default::default() };
        let k = case(10f64.powf(ld_p), rho_p, 10f64.powf(la), d_over_dp, phi,
                     10f64.powf(lu), 10f64.powf(leta));
        let p = predict(&k, &c);
        prop_assert!(p.groups.ad_eta.is_finite() && p.groups.ad_eta > 0.0);
        prop_assert!(p.closures.solids_viscosity.is_finite() && p.closures.solids_viscosity > 0.0);
        prop_assert!(p.breakup_rate.is_finite() && p.breakup_rate >= 0.0);
        prop_assert!(p.groups.tabor.unwrap().is_finite());
        if let Some(t) = p.t_br { prop_assert!(t.is_finite() && t >= 0.0); }
        if let Some(t) = p.response.t_br {
            prop_assert!(t >= 0.0);
            let y = p.oscillator.y(t);
            prop_assert!((y - 1.0).abs() <= 1e-12, "y(t_br) = {}", y);
        }
        match p.regime {
            Regime::Instantaneous => prop_assert!(p.groups.ad_eta <= c.ad_eta_instant && p.t_br == Some(0.0)),
            Regime::Delayed => prop_assert!(p.groups.ad_eta > c.ad_eta_instant && p.groups.ad_eta <= c.ad_eta_crit),
            Regime::None => prop_assert!(p.groups.ad_eta > c.ad_eta_crit && p.t_br.is_none()),
        }
        // The oscillator from rest never exceeds its supremum.
        if let Some(t) = p.response.t_br {
            prop_assert!(p.response.max_y >= 1.0 - 1e-12, "crossed at {} but max {}", t, p.response.max_y);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]
    /// The crossing over all damping classes, from barely breaking (Ad_c -> 1) to strongly
    /// over-damped (sigma^2/omega_0^2 up to 1e8, where the slow-mode root is returned directly).
    #[test]
    fn breakup_time_is_an_exact_first_crossing(
        lw in -3.0f64..6.0,
        lad in -4.0f64..3.0,
        lratio in -3.0f64..4.0,
    ) {
        let omega0_sq = 10f64.powf(lw);
        let a = omega0_sq * (1.0 + 10f64.powf(lad));
        let sigma = omega0_sq.sqrt() * 10f64.powf(lratio);
        let o = Oscillator::new(a, omega0_sq, sigma);
        let t = o.breakup_time();
        prop_assert!(t.is_some(), "Ad_c = {} > 1 must break", o.ad_c());
        let t = t.unwrap();
        prop_assert!(t.is_finite() && t > 0.0);
        let y = o.y(t);
        prop_assert!((y - 1.0).abs() <= 1e-12, "y(t_br) - 1 = {:e} (sigma^2/omega_0^2 = {:e})",
                     y - 1.0, sigma * sigma / omega0_sq);
        for k in 1..50 {
            let tk = t * k as f64 / 50.0;
            prop_assert!(o.y(tk) < 1.0, "y({:e}) = {} before t_br = {:e}", tk, o.y(tk), t);
        }
    }
}
