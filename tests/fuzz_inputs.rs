//! Fuzzing every input format: mutated model case files, DNS case files, cell CSVs and
//! datasets, and C ABI calls with random structs. The properties: no panic; an accepted input
//! gives only finite, consistent outputs; a refused one names the input it refuses.

use gtab::capi::*;
use gtab::model::case_file::CaseFile;
use proptest::prelude::*;
use std::ffi::CStr;

const MODEL_CASE: &str = "[particle]\ndiameter = 20e-6\ndensity = 2650.0\nhamaker = 8e-19\n\
restitution = 0.9\n[aggregate]\ndiameter = 400e-6\nsolid_fraction = 0.6\nparticles = 5484\n\
[fluid]\ndensity = 1.2\nkinematic_viscosity = 1.5e-5\n[turbulence]\nu_rms = 2.4\neta = 25e-6\n\
[coefficients]\nc_k = 2e-4\nc_f = 0.8\n";

const DNS_CASE: &str = "preset = \"re30\"\n[flow]\nbox_over_dp = 400\ncfl = 0.5\n\
[fluid]\nkinematic_viscosity = 1.5e-5\ndensity = 1.2\n[particle]\ndiameter = 20e-6\ndensity = 2650\nadhesion_number = 3.0\n\
restitution = 0.9\nfriction = 0.1\n[aggregate]\ndiameter_over_dp = 10\n[coupling]\n\
filter_width_over_dp = 8\nparticle_cfl = 1.0\n[protocol]\nend_tau_f = 100\nstop_fraction = 0.1\n\
[diagnostics]\nlink_over_dp = 1.25\n[output]\ncheckpoint_every = 100\n";

/// Values a hostile user types: extremes, signs, specials, garbage.
fn hostile() -> impl Strategy<Value = String> {
    prop_oneof![
        (-320i32..320).prop_map(|e| format!("1e{e}")),
        (-320i32..320).prop_map(|e| format!("-1e{e}")),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        Just("0".to_string()),
        Just("0.0".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("\"text\"".to_string()),
        Just("true".to_string()),
        Just("[1, 2]".to_string()),
        Just("".to_string()),
    ]
}

/// `text` with the value of its `line`-th `key = value` line (modulo their number) replaced.
fn mutate(text: &str, line: usize, value: &str) -> (String, String) {
    let lines: Vec<&str> = text.lines().collect();
    let kv: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].contains(" = "))
        .collect();
    let i = kv[line % kv.len()];
    let key = lines[i].split(" = ").next().unwrap().trim().to_string();
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    out[i] = format!("{key} = {value}");
    (out.join("\n") + "\n", key)
}

fn prediction_is_finite(p: &gtab::model::Prediction) {
    let g = &p.groups;
    for v in [
        g.ad,
        g.ad_eta,
        g.re_d,
        g.tau_p,
        g.tau_f,
        p.breakup_rate,
        p.closures.bond,
        p.closures.solids_viscosity,
        p.closures.granular_temperature,
    ] {
        assert!(v.is_finite(), "{p:?}");
    }
    for t in [p.t_br, p.t_br_over_tau_f, p.full_fragmentation_time]
        .into_iter()
        .flatten()
    {
        assert!(t.is_finite() && t >= 0.0, "{p:?}");
    }
    // Consistent: the regime and t_br agree.
    match p.regime {
        gtab::model::Regime::Instantaneous => assert_eq!(p.t_br, Some(0.0)),
        gtab::model::Regime::None => assert_eq!(p.t_br, None),
        gtab::model::Regime::Delayed => {}
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_model_case_files(line in 0usize..64, value in hostile(), twice in any::<bool>()) {
        let (text, key) = mutate(MODEL_CASE, line, &value);
        let text = if twice { mutate(&text, line * 7 + 3, &value).0 } else { text };
        match CaseFile::from_toml_str(&text, "fuzz.toml").and_then(|f| f.resolve()) {
            Ok((case, c)) => match gtab::model::try_predict(&case, &c) {
                Ok(p) => prediction_is_finite(&p),
                Err(e) => prop_assert!(e.field().is_some(), "{e}"),
            },
            Err(e) => {
                let m = e.to_string();
                prop_assert!(
                    m.contains(&key) || m.contains("fuzz.toml") || m.contains("turbulence"),
                    "{key} = {value}: {m}"
                );
            }
        }
    }

    #[test]
    fn mutated_dns_case_files(line in 0usize..64, value in hostile()) {
        use gtab::dns::run::case::Case;
        let (text, key) = mutate(DNS_CASE, line, &value);
        match Case::from_toml(&text, "fuzz.toml") {
            // Accepted: consistent, i.e. the resolved case written out reads back as itself.
            Ok(case) => {
                let resolved = case.resolved();
                let back = Case::from_toml(&toml::to_string(&resolved).unwrap(), "back.toml");
                prop_assert!(back.as_ref().is_ok_and(|b| b.resolved() == resolved),
                    "{key} = {value}: {back:?}");
            }
            Err(e) => {
                let m = e.to_string();
                prop_assert!(m.contains("fuzz.toml"), "{m}");
                prop_assert!(m.contains(&key) || m.contains("line"), "{key} = {value}: {m}");
                prop_assert!(m.len() < 3000);
            }
        }
    }

    #[test]
    fn mutated_datasets(col in 0usize..10, value in hostile()) {
        let head = "particle_diameter,particle_density,hamaker,aggregate_diameter,fluid_density,\
                    kinematic_viscosity,u_rms,eta,t_br,end_time";
        let mut cells: Vec<String> =
            "2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,2.5e-5,1e-3,1e-2".split(',').map(String::from).collect();
        cells[col] = value.replace(',', ";");
        let text = format!("{head}\n{}\n", cells.join(","));
        match gtab::calibrate::dataset::parse_csv(&text, std::path::Path::new("d.csv")) {
            Ok(rows) => {
                let r = &rows[0];
                prop_assert!(r.t_br >= 0.0 && !r.t_br.is_nan());
                prop_assert!(r.end_time.is_none_or(|e| r.t_br.is_infinite() || r.t_br <= e));
            }
            Err(e) => {
                let m = e.to_string();
                let name = head.split(',').nth(col).unwrap().trim();
                prop_assert!(m.contains("d.csv") && (m.contains(name) || m.contains("t_br")), "{m}");
            }
        }
    }

    #[test]
    fn c_abi_random_cases(fields in prop::collection::vec(prop_oneof![
        any::<f64>(),
        (-320i32..320).prop_map(|e| 10f64.powi(e)),
        Just(0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
    ], 13), kind in -1i32..4, mutate_mask in any::<u16>()) {
        let base = [20e-6, 2650.0, 8e-19, 0.9, 0.0, 400e-6, 0.6, 0.0, 5484.0, 1.2, 1.5e-5, 2.4, 25e-6];
        let v: Vec<f64> = (0..13).map(|i| if mutate_mask >> i & 1 == 1 { fields[i] } else { base[i] }).collect();
        let case = GtabCase {
            particle_diameter: v[0], particle_density: v[1], hamaker: v[2], restitution: v[3],
            youngs_modulus: v[4], aggregate_diameter: v[5], solid_fraction: v[6],
            max_solid_fraction: v[7], particles: v[8], fluid_density: v[9],
            kinematic_viscosity: v[10], turbulence_kind: kind, turbulence_a: v[11], turbulence_b: v[12],
        };
        let mut p = GtabPrediction::default();
        let code = unsafe { gtab_predict(&case, std::ptr::null(), &mut p) };
        if code == GTAB_OK {
            for x in [p.ad, p.ad_eta, p.re_d, p.re_lambda, p.bond, p.granular_temperature,
                      p.solids_viscosity, p.tau_p, p.tau_f, p.omega_sq, p.breakup_rate] {
                prop_assert!(x.is_finite(), "{case:?} -> {p:?}");
            }
            prop_assert!(p.t_br.is_finite() || p.regime == GTAB_REGIME_NONE || p.criterion_agrees == 0);
        } else {
            let mut buf = [0 as std::ffi::c_char; 512];
            unsafe { gtab_last_error(buf.as_mut_ptr(), buf.len()) };
            let m = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_string_lossy().into_owned();
            prop_assert!(m.contains('=') || m.contains("turbulence_kind"), "{m}");
        }
        let mut parcel = GtabParcel { y: v[0] * 1e5, dydt: v[1], age: v[2] * 1e18, n_c: v[8], breakup_age: f64::NAN, broken: 0 };
        let code = unsafe { gtab_parcel_advance(&mut parcel, &case, std::ptr::null(), v[3].abs(), std::ptr::null_mut()) };
        if code == GTAB_OK {
            for x in [parcel.y, parcel.dydt, parcel.age, parcel.n_c] {
                prop_assert!(x.is_finite(), "{parcel:?}");
            }
        }
    }
}

/// The last error of this thread.
fn last_error() -> String {
    let mut buf = [0 as std::ffi::c_char; 512];
    unsafe { gtab_last_error(buf.as_mut_ptr(), buf.len()) };
    unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

/// A hostile f64: any bit pattern, powers of ten, zero, the specials.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        (-320i32..320).prop_map(|e| 10f64.powi(e)),
        (-320i32..320).prop_map(|e| -(10f64.powi(e))),
        Just(0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, failure_persistence: None, ..ProptestConfig::default() })]

    /// Random coefficients and stored parcel states through the C ABI, one case and a batch:
    /// OK only with finite outputs and a consistent status array; an error names its input.
    #[test]
    fn c_abi_random_coefficients_parcels_and_batches(
        coef in prop::collection::vec(wild(), 8),
        coef_mask in any::<u8>(),
        state in prop::collection::vec(wild(), 5),
        state_mask in any::<u8>(),
        broken in any::<bool>(),
        dt in wild(),
    ) {
        let mut d = GtabCoefficients { c_f: 0.0, c_k: 0.0, c_d: 0.0, c_b: 0.0, c_theta: 0.0,
            rate_constant: 0.0, ad_eta_crit: 0.0, ad_eta_instant: 0.0 };
        prop_assert_eq!(unsafe { gtab_coefficients_default(&mut d) }, GTAB_OK);
        let pick = |i: usize, v: f64| if coef_mask >> i & 1 == 1 { coef[i] } else { v };
        let c = GtabCoefficients {
            c_f: pick(0, d.c_f), c_k: pick(1, d.c_k), c_d: pick(2, d.c_d), c_b: pick(3, d.c_b),
            c_theta: pick(4, d.c_theta), rate_constant: pick(5, d.rate_constant),
            ad_eta_crit: pick(6, d.ad_eta_crit), ad_eta_instant: pick(7, d.ad_eta_instant),
        };
        let case = GtabCase {
            particle_diameter: 20e-6, particle_density: 2650.0, hamaker: 8e-19, restitution: 0.9,
            youngs_modulus: 0.0, aggregate_diameter: 400e-6, solid_fraction: 0.6,
            max_solid_fraction: 0.0, particles: 5484.0, fluid_density: 1.2,
            kinematic_viscosity: 1.5e-5, turbulence_kind: GTAB_TURBULENCE_URMS_ETA,
            turbulence_a: 2.4, turbulence_b: 25e-6,
        };
        let bad_case = GtabCase { hamaker: coef[0], ..case };
        let mut one = GtabPrediction::default();
        let code = unsafe { gtab_predict(&case, &c, &mut one) };
        if code == GTAB_OK {
            for x in [one.ad_eta, one.bond, one.solids_viscosity, one.omega_sq, one.breakup_rate] {
                prop_assert!(x.is_finite(), "{c:?} -> {one:?}");
            }
        } else {
            let m = last_error();
            prop_assert!(m.contains("coefficients.") || m.contains("not finite"), "{m}");
        }
        // The batch agrees with the single calls, case by case, and its status array too.
        let cases = [case, bad_case, case];
        let mut out = [GtabPrediction::default(); 3];
        let mut status = [99i32; 3];
        let batch = unsafe { gtab_predict_batch(cases.as_ptr(), 3, &c, out.as_mut_ptr(), status.as_mut_ptr()) };
        if batch != GTAB_OK {
            let m = last_error();
            prop_assert!(m.starts_with("case ") || m.contains("coefficients."), "{m}");
        }
        for k in 0..3 {
            let mut single = GtabPrediction::default();
            let s = unsafe { gtab_predict(&cases[k], &c, &mut single) };
            prop_assert_eq!(s, status[k]);
            if s == GTAB_OK {
                prop_assert_eq!(format!("{:?}", single), format!("{:?}", out[k]));
            }
        }
        prop_assert_eq!(batch, status.iter().copied().find(|&s| s != GTAB_OK).unwrap_or(GTAB_OK));
        // A stored parcel state with random fields: refused naming the field, or advanced to a
        // finite state.
        let mut parcel = GtabParcel::default();
        prop_assert_eq!(unsafe { gtab_parcel_init(&case, &mut parcel) }, GTAB_OK);
        let pick = |i: usize, v: f64| if state_mask >> i & 1 == 1 { state[i] } else { v };
        let mut p = GtabParcel {
            y: pick(0, parcel.y), dydt: pick(1, parcel.dydt), age: pick(2, parcel.age),
            n_c: pick(3, parcel.n_c), breakup_age: pick(4, parcel.breakup_age), broken: broken as i32,
        };
        let before = format!("{p:?}");
        let code = unsafe { gtab_parcel_advance(&mut p, &case, &c, dt, std::ptr::null_mut()) };
        if code == GTAB_OK {
            for x in [p.y, p.dydt, p.age, p.n_c] {
                prop_assert!(x.is_finite(), "{p:?}");
            }
            prop_assert!(p.n_c >= 0.0 && p.age >= 0.0);
        } else {
            prop_assert_eq!(code, GTAB_ERR_INVALID);
            let m = last_error();
            prop_assert!(m.contains("parcel.") || m.contains("dt") || m.contains("coefficients."), "{m}");
            prop_assert_eq!(before, format!("{p:?}"), "a refused step changed the parcel");
        }
    }

    /// Random text as a coefficient file through `gtab_coefficients_load`: OK only with valid,
    /// finite coefficients; an error names the file.
    #[test]
    fn c_abi_random_coefficient_files(key in prop::sample::select(vec!["c_f", "c_k", "c_d", "c_b",
        "c_theta", "rate_constant", "ad_eta_crit", "ad_eta_instant", "c_kk", "[coefficients]"]),
        value in hostile(), table in any::<bool>()) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("coef.toml");
        let head = if table { "[coefficients]\n" } else { "" };
        std::fs::write(&path, format!("{head}{key} = {value}\n")).unwrap();
        let cpath = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
        let mut c = GtabCoefficients { c_f: 0.0, c_k: 0.0, c_d: 0.0, c_b: 0.0, c_theta: 0.0,
            rate_constant: 0.0, ad_eta_crit: 0.0, ad_eta_instant: 0.0 };
        let code = unsafe { gtab_coefficients_load(cpath.as_ptr(), &mut c) };
        if code == GTAB_OK {
            let model = gtab::model::Coefficients {
                c_f: c.c_f, c_k: c.c_k, c_d: c.c_d, c_b: c.c_b, c_theta: c.c_theta,
                rate_constant: c.rate_constant, ad_eta_crit: c.ad_eta_crit,
                ad_eta_instant: c.ad_eta_instant,
            };
            prop_assert!(model.validate().is_ok(), "{key} = {value} -> {c:?}");
        } else {
            prop_assert!(last_error().contains("coef.toml"), "{key} = {value}: {}", last_error());
        }
    }
}

/// Cell CSVs through the program: fewer cases, as each one starts a process.
#[test]
fn mutated_cell_csvs_through_the_cli() {
    use proptest::test_runner::{Config, TestRunner};
    let dir = tempfile::tempdir().unwrap();
    let mut runner = TestRunner::new(Config {
        cases: 60,
        failure_persistence: None,
        ..Config::default()
    });
    let cols = [
        "u_rms",
        "eta",
        "k",
        "epsilon",
        "hamaker",
        "aggregate_diameter",
        "particles",
        "k",
    ];
    runner
        .run(
            &(prop::sample::subsequence(cols.to_vec(), 1..4), hostile()),
            |(chosen, value)| {
                let cells = dir.path().join("c.csv");
                let out = dir.path().join("o.csv");
                let _ = std::fs::remove_file(&out);
                let row: Vec<String> = chosen
                    .iter()
                    .enumerate()
                    .map(|(i, _)| {
                        if i == 0 {
                            value.replace(',', ";")
                        } else {
                            "1e-5".into()
                        }
                    })
                    .collect();
                std::fs::write(&cells, format!("{}\n{}\n", chosen.join(","), row.join(",")))
                    .unwrap();
                let o = std::process::Command::new(env!("CARGO_BIN_EXE_gtab"))
                    .arg("predict")
                    .arg("--cells")
                    .arg(&cells)
                    .arg("--output")
                    .arg(&out)
                    .output()
                    .unwrap();
                let err = String::from_utf8_lossy(&o.stderr);
                match o.status.code() {
                    Some(0) => {
                        let text = std::fs::read_to_string(&out).unwrap();
                        for field in text.lines().nth(1).unwrap().split(',').skip(2) {
                            let x: f64 = field.parse().unwrap();
                            prop_assert!(x.is_finite() || field == "inf", "{text}");
                        }
                    }
                    Some(2) => {
                        prop_assert!(err.contains("c.csv"), "{err}");
                        prop_assert!(!out.exists(), "an output after an error");
                    }
                    c => prop_assert!(false, "exit {c:?}: {err}"),
                }
                Ok(())
            },
        )
        .unwrap();
}
