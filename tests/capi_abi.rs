//! The C ABI called from Rust: null pointers, bad values, defaults, thread safety.

use gtab::capi::*;
use std::ffi::CStr;

fn paper_case() -> GtabCase {
    GtabCase {
        particle_diameter: 20e-6,
        particle_density: 2650.0,
        hamaker: 8e-19,
        restitution: 0.9,
        youngs_modulus: 0.0,
        aggregate_diameter: 400e-6,
        solid_fraction: 0.6,
        max_solid_fraction: 0.0,
        particles: 5484.0,
        fluid_density: 1.2,
        kinematic_viscosity: 1.5e-5,
        turbulence_kind: GTAB_TURBULENCE_URMS_ETA,
        turbulence_a: 2.4,
        turbulence_b: 25e-6,
    }
}

fn last_error() -> String {
    let mut buf = [0 as std::ffi::c_char; 256];
    unsafe { gtab_last_error(buf.as_mut_ptr(), buf.len()) };
    unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

#[test]
fn null_pointers_and_bad_values_return_codes() {
    let c = paper_case();
    let mut p = GtabPrediction::default();
    unsafe {
        assert_eq!(
            gtab_predict(std::ptr::null(), std::ptr::null(), &mut p),
            GTAB_ERR_NULL
        );
        assert_eq!(
            gtab_predict(&c, std::ptr::null(), std::ptr::null_mut()),
            GTAB_ERR_NULL
        );
        assert_eq!(
            gtab_coefficients_default(std::ptr::null_mut()),
            GTAB_ERR_NULL
        );
        let bad = GtabCase {
            aggregate_diameter: f64::NAN,
            ..c
        };
        assert_eq!(
            gtab_predict(&bad, std::ptr::null(), &mut p),
            GTAB_ERR_INVALID
        );
        assert!(
            last_error().contains("aggregate.diameter"),
            "{}",
            last_error()
        );
        let bad = GtabCase {
            turbulence_kind: 7,
            ..c
        };
        assert_eq!(
            gtab_predict(&bad, std::ptr::null(), &mut p),
            GTAB_ERR_TURBULENCE_KIND
        );
        let mut coef = GtabCoefficients {
            c_f: 0.0,
            c_k: 0.0,
            c_d: 0.0,
            c_b: 0.0,
            c_theta: 0.0,
            rate_constant: 0.0,
            ad_eta_crit: 0.0,
            ad_eta_instant: 0.0,
        };
        assert_eq!(gtab_coefficients_default(&mut coef), GTAB_OK);
        assert_eq!(coef.c_k, 2e-4);
        coef.c_k = -1.0;
        assert_eq!(gtab_predict(&c, &coef, &mut p), GTAB_ERR_INVALID);
        assert!(last_error().contains("c_k"));
        let mut parcel = GtabParcel::default();
        assert_eq!(gtab_parcel_init(&c, &mut parcel), GTAB_OK);
        assert_eq!(
            gtab_parcel_advance(
                &mut parcel,
                &c,
                std::ptr::null(),
                -1.0,
                std::ptr::null_mut()
            ),
            GTAB_ERR_INVALID
        );
        assert_eq!(
            gtab_predict_batch(
                std::ptr::null(),
                3,
                std::ptr::null(),
                &mut p,
                std::ptr::null_mut()
            ),
            GTAB_ERR_NULL
        );
        assert!(
            !CStr::from_ptr(gtab_error_message(GTAB_ERR_INVALID))
                .to_bytes()
                .is_empty()
        );
        assert_eq!(
            CStr::from_ptr(gtab_version()).to_str().unwrap(),
            gtab::VERSION
        );
    }
}

#[test]
fn predictions_match_the_rust_api_and_infinity_means_no_breakup() {
    let c = paper_case();
    let mut p = GtabPrediction::default();
    assert_eq!(
        unsafe { gtab_predict(&c, std::ptr::null(), &mut p) },
        GTAB_OK
    );
    let t = gtab::model::Turbulence::from_urms_eta(2.4, 25e-6, 1.5e-5).unwrap();
    let rust = gtab::model::predict(
        &gtab::model::paper_case(20.0, 8e-19, t).unwrap(),
        &gtab::model::Coefficients::default(),
    );
    assert_eq!(p.t_br, rust.t_br.unwrap());
    assert_eq!(p.regime, GTAB_REGIME_DELAYED);
    let strong = GtabCase {
        hamaker: 1e-17,
        ..c
    };
    assert_eq!(
        unsafe { gtab_predict(&strong, std::ptr::null(), &mut p) },
        GTAB_OK
    );
    assert_eq!(p.regime, GTAB_REGIME_NONE);
    assert!(p.t_br.is_infinite() && p.breakup_rate == 0.0);
}

#[test]
fn batch_from_many_threads_matches_single_calls() {
    let cases: Vec<GtabCase> = (0..4000)
        .map(|i| GtabCase {
            turbulence_a: 0.5 + i as f64 * 1e-3,
            ..paper_case()
        })
        .collect();
    let singles: Vec<f64> = cases
        .iter()
        .map(|c| {
            let mut p = GtabPrediction::default();
            assert_eq!(
                unsafe { gtab_predict(c, std::ptr::null(), &mut p) },
                GTAB_OK
            );
            p.t_br
        })
        .collect();
    std::thread::scope(|s| {
        for _ in 0..4 {
            s.spawn(|| {
                let mut out = vec![GtabPrediction::default(); cases.len()];
                let mut status = vec![-1; cases.len()];
                let code = unsafe {
                    gtab_predict_batch(
                        cases.as_ptr(),
                        cases.len(),
                        std::ptr::null(),
                        out.as_mut_ptr(),
                        status.as_mut_ptr(),
                    )
                };
                assert_eq!(code, GTAB_OK);
                assert!(status.iter().all(|&s| s == GTAB_OK));
                for (o, t) in out.iter().zip(&singles) {
                    assert!(o.t_br == *t || (o.t_br.is_infinite() && t.is_infinite()));
                }
            });
        }
    });
    // A bad case in a batch: its status, the others fine.
    let mut mixed = cases[..3].to_vec();
    mixed[1].fluid_density = 0.0;
    let mut out = vec![GtabPrediction::default(); 3];
    let mut status = vec![-1; 3];
    let code = unsafe {
        gtab_predict_batch(
            mixed.as_ptr(),
            3,
            std::ptr::null(),
            out.as_mut_ptr(),
            status.as_mut_ptr(),
        )
    };
    assert_eq!(code, GTAB_ERR_INVALID);
    assert_eq!(status, [GTAB_OK, GTAB_ERR_INVALID, GTAB_OK]);
    assert!(last_error().contains("fluid.density"));
}

#[test]
fn host_sets_the_batch_threads_and_results_do_not_depend_on_them() {
    // Enough cases for the parallel path (it splits at 1024) over all three regimes.
    let cases: Vec<GtabCase> = (0..5000)
        .map(|i| GtabCase {
            hamaker: 1e-21 * 1.002f64.powi(i),
            ..paper_case()
        })
        .collect();
    let run = || {
        let mut out = vec![GtabPrediction::default(); cases.len()];
        let s = unsafe {
            gtab_predict_batch(
                cases.as_ptr(),
                cases.len(),
                std::ptr::null(),
                out.as_mut_ptr(),
                std::ptr::null_mut(),
            )
        };
        assert_eq!(s, GTAB_OK);
        out.iter()
            .map(|p| (p.regime, p.t_br.to_bits(), p.breakup_rate.to_bits()))
            .collect::<Vec<_>>()
    };
    let default = run();
    let regimes: std::collections::BTreeSet<i32> = default.iter().map(|r| r.0).collect();
    assert_eq!(regimes.len(), 3, "{regimes:?}");

    assert_eq!(gtab_set_threads(1), GTAB_OK);
    assert_eq!(gtab_threads(), 1);
    assert_eq!(run(), default);
    assert_eq!(gtab_set_threads(3), GTAB_OK);
    assert_eq!(
        gtab_threads(),
        if cfg!(feature = "parallel") { 3 } else { 1 }
    );
    assert_eq!(run(), default);

    assert_eq!(gtab_set_threads(-1), GTAB_ERR_INVALID);
    assert!(last_error().contains("n = -1"), "{}", last_error());
    assert_eq!(gtab_set_threads(5000), GTAB_ERR_INVALID);
    // A refused setting leaves the one in force.
    assert_eq!(
        gtab_threads(),
        if cfg!(feature = "parallel") { 3 } else { 1 }
    );

    assert_eq!(gtab_set_threads(0), GTAB_OK);
    assert!(gtab_threads() >= 1);
    assert_eq!(run(), default);
}
