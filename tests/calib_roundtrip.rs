//! Round trip: data made by the G-TAB model with known coefficients, with instantaneous and
//! no-breakup cases mixed in, fitted back.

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

#[test]
fn noisy_data_come_back_within_their_uncertainty_and_fit_toml_loads() {
    let truth = Coefficients::default();
    let rows = paper_grid(&truth, &AD_ETA, &[10.0, 20.0], 0.05, 42);
    let r = fit(&rows, &FitOptions::default()).unwrap();
    println!("{}", r.summary());
    // The best-determined combinations within 5 % of the truth and within 3 sigma.
    for (name, (v, u)) in &r.combinations {
        let t = match *name {
            "c_f_over_c_k_c_b" => truth.c_f / (truth.c_k * truth.c_b),
            _ => truth.c_d / truth.c_k,
        };
        let u = u.expect("uncertainty defined with 54 cases");
        assert!(rel(*v, t) < 0.05, "{name} = {v}, truth {t}");
        assert!(
            (v - t).abs() < 3.0 * u + 1e-12 * t,
            "{name} = {v} +- {u}, truth {t}"
        );
    }
    // The strongly over-damped paper regime leaves one more direction barely visible: with noise
    // it is reported, and one coefficient along it kept at its start value.
    assert!(!r.identifiability.null_directions.is_empty());
    assert!(
        r.identifiability
            .message
            .contains("C_F and C_b enter t_br only as C_F/C_b")
    );
    let rate = r.rate.as_ref().unwrap();
    assert!(
        rel(rate.rate_constant, 28.0) < 0.05,
        "{}",
        rate.rate_constant
    );
    assert!(rel(rate.ad_eta_crit.unwrap(), 1.8) < 0.05);
    // FIT.toml loads as the coefficients, exactly.
    let text = r.to_toml("synthetic.csv");
    let back = Coefficients::from_toml_str(&text).unwrap();
    assert_eq!(back, r.coefficients);
    let j = r.to_json();
    let mut keys: Vec<String> = [
        "c_f",
        "c_k",
        "c_d",
        "c_b",
        "c_f_over_c_b",
        "c_f_over_c_b_uncertainty",
        "loss",
        "n_cases",
    ]
    .iter()
    .map(|k| k.to_string())
    .collect();
    assert_eq!(r.uncertainty.len(), 2, "two coefficients fitted");
    keys.extend(
        r.uncertainty
            .iter()
            .map(|(p, _)| format!("{}_uncertainty", p.name())),
    );
    for key in keys {
        assert!(
            j.get(&key).is_some_and(|v| v.is_number()),
            "JSON key {key} missing"
        );
    }
    assert_eq!(j["n_cases"], 54);
    assert!(
        j.get("c_b_uncertainty").is_none(),
        "c_b is fixed, not fitted"
    );
}

#[test]
fn identifiability_report_names_the_c_f_c_b_direction_and_honours_fix() {
    let truth = Coefficients::default();
    let rows = paper_grid(&truth, &[0.3, 0.7, 1.1, 1.5, 2.5], &[10.0], 0.0, 3);
    let r = fit(&rows, &FitOptions::default()).unwrap();
    let id = &r.identifiability;
    assert_eq!(id.null_directions.len(), 1, "{}", id.message);
    let d = &id.null_directions[0];
    assert_eq!(d.fixed, Param::CB);
    let comp = |p: Param| {
        d.components
            .iter()
            .find(|(q, _)| *q == p)
            .map_or(0.0, |c| c.1)
    };
    assert!((comp(Param::CF) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-6);
    assert!((comp(Param::CB) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-6);
    assert!(comp(Param::CK).abs() < 1e-6 && comp(Param::CD).abs() < 1e-6);
    assert!(d.relative_singular_value < 1e-6);
    assert!(
        id.message
            .contains("C_F and C_b enter t_br only as C_F/C_b"),
        "{}",
        id.message
    );
    assert!(id.message.contains("c_b is fixed at 1"), "{}", id.message);
    // Fixing C_F instead: C_b is fitted and the ratio is the same.
    let opts = FitOptions {
        fixed: vec![(Param::CF, 0.4)],
        ..Default::default()
    };
    let r2 = fit(&rows, &opts).unwrap();
    assert_eq!(r2.coefficients.c_f, 0.4);
    assert!(
        rel(r2.coefficients.c_b, 0.5) < 0.02,
        "c_b {}",
        r2.coefficients.c_b
    );
    assert!(rel(r2.c_f_over_c_b.0, 0.8) < 0.02);
    assert!(
        r2.identifiability.message.contains("c_f is fixed at 0.4"),
        "{}",
        r2.identifiability.message
    );
}

#[test]
fn noisy_lightly_damped_data_determine_c_k_c_d_and_the_ratio() {
    // With little damping the oscillator rings (under-damped), and t_br then depends on all
    // three of C_k, C_d and C_F/C_b separately.
    let truth = Coefficients {
        c_d: 0.002,
        c_k: 1e-4,
        c_f: 0.3,
        ..Default::default()
    };
    let rows = paper_grid(
        &truth,
        &[0.25, 0.35, 0.45, 0.55, 0.7, 0.85, 1.0, 1.2, 1.4, 1.7, 2.5],
        &[10.0, 20.0],
        0.03,
        9,
    );
    let r = fit(&rows, &FitOptions::default()).unwrap();
    println!("{}", r.summary());
    assert_eq!(
        r.identifiability.null_directions.len(),
        1,
        "{}",
        r.identifiability.message
    );
    for (p, t) in [(Param::CK, truth.c_k), (Param::CD, truth.c_d)] {
        let v = p.get(&r.coefficients);
        let u = r.uncertainty_of(p).expect("uncertainty");
        assert!(
            rel(v, t) < 0.1 && (v - t).abs() < 3.0 * u,
            "{} = {v} +- {u}, truth {t}",
            p.name()
        );
    }
    let (v, u) = r.c_f_over_c_b;
    let u = u.unwrap();
    assert!(
        rel(v, 0.3) < 0.1 && (v - 0.3).abs() < 3.0 * u,
        "c_f/c_b = {v} +- {u}"
    );
}

#[test]
fn instant_threshold_is_placed_between_the_instantaneous_and_delayed_cases() {
    // Model data whose instantaneous band ends at 0.2 instead of the paper's 0.5.
    let truth = Coefficients {
        ad_eta_instant: 0.2,
        ..Default::default()
    };
    let ad = [
        0.05, 0.1, 0.15, 0.3, 0.45, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 2.5,
    ];
    let rows = paper_grid(&truth, &ad, &[10.0, 20.0], 0.0, 1);
    let f = gtab::calibrate::fit::fit_instant(&rows).unwrap();
    assert_eq!(f.misclassified, 0);
    assert!(f.between.0 <= 0.2 && f.between.1 > 0.2, "{f:?}");
    assert!(f.ad_eta_instant > f.between.0 && f.ad_eta_instant < f.between.1);
    // the fit uses it (so the delayed cases at 0.3 and 0.45 are fitted, not called
    // instantaneous), and --keep-instant would not
    let r = fit(&rows, &FitOptions::default()).unwrap();
    assert_eq!(r.coefficients.ad_eta_instant, f.ad_eta_instant);
    assert!(
        r.residuals.iter().all(|c| c.residual.abs() < 1e-3),
        "{}",
        r.summary()
    );
    let kept = fit(
        &rows,
        &FitOptions {
            fit_instant: false,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(kept.coefficients.ad_eta_instant, 0.5);
    assert!(kept.instant.is_none());
    assert!(
        kept.loss > 100.0 * r.loss.max(1e-12),
        "{} vs {}",
        kept.loss,
        r.loss
    );
}

#[test]
fn a_censored_no_breakup_row_only_penalises_breakup_inside_its_window() {
    use gtab::calibrate::loss::TbrLoss;
    let truth = Coefficients::default();
    // two delayed cases of the model; the second becomes "no breakup seen" in a run watched for
    // half / twice its model t_br (the first sets the scale s_ref of (A3))
    let mut rows = paper_grid(&truth, &[0.8, 1.0], &[20.0], 0.0, 1);
    let t = rows[1].t_br;
    assert!(t.is_finite() && t > 0.0 && rows[0].t_br.is_finite());
    rows[1].t_br = f64::INFINITY;
    rows[1].end_time = Some(0.5 * t);
    let short = TbrLoss::new(&rows).unwrap();
    assert!(short.is_censored(1) && !short.is_censored(0));
    assert_eq!(
        short.cost(&truth),
        0.0,
        "breakup after the window agrees with the row"
    );
    rows[1].end_time = Some(2.0 * t);
    let long = TbrLoss::new(&rows).unwrap();
    assert!(
        long.cost(&truth) > 1e-2,
        "breakup inside the window contradicts it"
    );
    rows[1].end_time = None;
    let plain = TbrLoss::new(&rows).unwrap();
    assert!(!plain.is_censored(1));
    assert!(plain.cost(&truth) > long.cost(&truth));
}
