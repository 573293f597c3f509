//! Round trip: data made by the G-TAB model with known coefficients, with instantaneous and
//! no-breakup cases mixed in, fitted back (issue 6, "What it must show").

use gtab::calibrate::fit::{FitOptions, fit};
use gtab::calibrate::loss::Param;
use gtab::calibrate::synthetic::paper_grid;
use gtab::model::Coefficients;

const AD_ETA: [f64; 9] = [0.3, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.75, 2.5];

fn start() -> Coefficients {
    Coefficients {
        c_f: 0.5,
        c_k: 5e-4,
        c_d: 0.1,
        c_b: 1.0,
        ..Default::default()
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[test]
fn noise_free_paper_coefficients_come_back_within_2_percent() {
    let truth = Coefficients::default();
    let rows = paper_grid(&truth, &AD_ETA, &[10.0, 20.0], 0.0, 1);
    assert!(rows.iter().any(|r| r.t_br == 0.0) && rows.iter().any(|r| r.t_br.is_infinite()));
    let t0 = std::time::Instant::now();
    let r = fit(
        &rows,
        &FitOptions {
            start: start(),
            ..Default::default()
        },
    )
    .unwrap();
    println!(
        "{:?}\nloss {} -> {}, evals {}, {:?}",
        r.coefficients,
        r.start_loss,
        r.loss,
        r.evaluations,
        t0.elapsed()
    );
    println!("{}", r.identifiability.message);
    println!("{:?}", r.identifiability.singular_values);
    let c = r.coefficients;
    assert!(rel(c.c_k, truth.c_k) < 0.02, "c_k {}", c.c_k);
    assert!(rel(c.c_d, truth.c_d) < 0.02, "c_d {}", c.c_d);
    assert!(
        rel(c.c_f / c.c_b, truth.c_f / truth.c_b) < 0.02,
        "c_f/c_b {}",
        c.c_f / c.c_b
    );
    assert_eq!(c.c_b, 1.0);
    assert!(r.fixed.iter().any(|(p, v)| *p == Param::CB && *v == 1.0));
    let rate = r.rate.unwrap();
    assert!(rel(rate.rate_constant, 28.0) < 1e-9);
    assert!(rel(rate.ad_eta_crit.unwrap(), 1.8) < 1e-9);
    assert!(rel(r.theta.unwrap().c_theta, 0.2) < 1e-12);
}
