//! Every answer finite or refused: the hostile inputs that once gave NaN, infinity or a
//! contradiction with exit 0 (or hung), each now a clear error naming the input, or a correct
//! finite answer.

use gtab::capi::*;
use std::ffi::CStr;
use std::process::Command;

fn gtab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gtab"))
}

/// Runs and expects exit 2; returns stderr.
fn fails(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(2),
        "stdout {} stderr {err}",
        String::from_utf8_lossy(&out.stdout)
    );
    err
}

const CASE: &str = "[particle]\ndiameter = 20e-6\ndensity = 2650.0\nhamaker = 8e-19\n\
[aggregate]\ndiameter = 400e-6\nsolid_fraction = 0.6\n[turbulence]\nu_rms = 2.4\neta = 25e-6\n";

#[test]
fn threads_beyond_four_per_core_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let cells = dir.path().join("c.csv");
    std::fs::write(&cells, "u_rms,eta\n2.4,25e-6\n").unwrap();
    let t = std::time::Instant::now();
    let e = fails(
        gtab()
            .args(["predict", "--threads", "100000", "--output"])
            .arg(dir.path().join("o.csv"))
            .arg("--cells")
            .arg(&cells),
    );
    assert!(e.contains("--threads") && e.contains("cores"), "{e}");
    assert!(t.elapsed().as_secs() < 10);
    for sub in [
        vec!["simulate", "--threads", "100000"],
        vec!["pack", "--threads", "100000"],
        vec!["turbulence", "--threads", "100000"],
    ] {
        let e = fails(gtab().args(&sub));
        assert!(e.contains("cores"), "{sub:?}: {e}");
    }
}

#[test]
fn extreme_inputs_are_refused_naming_the_input() {
    let e = fails(gtab().args(["predict", "--particle-diameter", "1e-300", "--json"]));
    assert!(e.contains("particle.diameter") && e.contains("1e-9"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("case.toml");
    std::fs::write(&path, CASE.replace("8e-19", "1e308")).unwrap();
    let e = fails(gtab().arg("predict").arg("--input").arg(&path));
    assert!(e.contains("particle.hamaker") && e.contains(":4:11"), "{e}");
    // A negative number after a flag is a value, refused by its range.
    let e = fails(gtab().args(["predict", "--hamaker", "-1"]));
    assert!(
        e.contains("particle.hamaker") && e.contains("[0, 1e-15] J"),
        "{e}"
    );
    // A range is printed readably, never as a 309-digit float.
    let e = fails(gtab().args(["predict", "--particles", "1e300"]));
    assert!(e.contains("1e12") && e.len() < 400, "{e}");
}

#[test]
fn an_overflowing_prediction_is_an_error_not_a_nan() {
    use gtab::model::*;
    let turb = Turbulence::from_urms_eta(2.4, 25e-6, 1.5e-5).unwrap();
    let case = paper_case(20.0, 8e-19, turb).unwrap();
    // In range each, but the product of the extreme coefficients overflows nothing: finite.
    let c = Coefficients {
        c_f: 1e6,
        c_k: 1e-300,
        ..Default::default()
    };
    match try_predict(&case, &c) {
        Ok(p) => assert!(p.t_br.is_none_or(f64::is_finite)),
        Err(e) => assert!(e.field().is_some(), "{e}"),
    }
    // A prediction with a NaN output names an input.
    let mut p = predict(&case, &Coefficients::default());
    p.closures.bond = f64::NAN;
    let e = p.check(&case, &Coefficients::default()).unwrap_err();
    assert!(e.to_string().contains("bond") && e.field().is_some(), "{e}");
}

#[test]
fn turbulence_in_two_forms_is_refused_everywhere() {
    let e = fails(gtab().args([
        "predict",
        "--k",
        "8.92",
        "--epsilon",
        "8640",
        "--u-rms",
        "2",
        "--eta",
        "1e-5",
    ]));
    assert!(e.contains("--u-rms") || e.contains("--eta"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let cells = dir.path().join("c.csv");
    std::fs::write(&cells, "k,epsilon,u_rms,eta\n8.92,8640,2,1e-5\n").unwrap();
    let out = dir.path().join("o.csv");
    let e = fails(
        gtab()
            .arg("predict")
            .arg("--cells")
            .arg(&cells)
            .arg("--output")
            .arg(&out),
    );
    assert!(
        e.contains("two forms") && e.contains("k, epsilon, u_rms, eta"),
        "{e}"
    );
    assert!(!out.exists());
    std::fs::write(&cells, "u_rms,eta\n2,1e-5\n").unwrap();
    let e = fails(
        gtab()
            .args(["predict", "--k", "8.92", "--epsilon", "8640", "--cells"])
            .arg(&cells)
            .arg("--output")
            .arg(&out),
    );
    assert!(e.contains("two forms"), "{e}");
    std::fs::write(&cells, "k,epsilon,k\n8.92,8640,9\n").unwrap();
    let e = fails(
        gtab()
            .arg("predict")
            .arg("--cells")
            .arg(&cells)
            .arg("--output")
            .arg(&out),
    );
    assert!(e.contains("`k` appears twice"), "{e}");
    let path = dir.path().join("case.toml");
    std::fs::write(&path, format!("{CASE}k = 8.6\n")).unwrap();
    let e = fails(gtab().arg("predict").arg("--input").arg(&path));
    assert!(
        e.contains("exactly one") && e.contains("u_rms, eta, k"),
        "{e}"
    );
}

#[test]
fn unknown_coefficient_keys_are_refused_by_the_cli_and_the_c_abi() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.toml");
    std::fs::write(&path, "c_kk = 1\n").unwrap();
    let e = fails(gtab().arg("predict").arg("--coefficients").arg(&path));
    assert!(e.contains("c_kk") && e.contains("c.toml"), "{e}");
    let cpath = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    let mut out = GtabCoefficients {
        c_f: 0.0,
        c_k: 0.0,
        c_d: 0.0,
        c_b: 0.0,
        c_theta: 0.0,
        rate_constant: 0.0,
        ad_eta_crit: 0.0,
        ad_eta_instant: 0.0,
    };
    assert_eq!(
        unsafe { gtab_coefficients_load(cpath.as_ptr(), &mut out) },
        GTAB_ERR_INVALID
    );
    assert!(last_error().contains("c_kk"), "{}", last_error());
}

#[test]
fn io_errors_name_the_file_and_long_values_are_cut() {
    let dir = tempfile::tempdir().unwrap();
    let cells = dir.path().join("c.csv");
    std::fs::write(&cells, "u_rms,eta\n2.4,25e-6\n").unwrap();
    if std::path::Path::new("/dev/full").exists() {
        let e = fails(
            gtab()
                .arg("predict")
                .arg("--cells")
                .arg(&cells)
                .args(["--output", "/dev/full"]),
        );
        assert!(e.contains("/dev/full"), "{e}");
    }
    let long = "9".repeat(1_000_000);
    std::fs::write(&cells, format!("u_rms,eta\nx{long},25e-6\n")).unwrap();
    let e = fails(
        gtab()
            .arg("predict")
            .arg("--cells")
            .arg(&cells)
            .arg("--output")
            .arg(dir.path().join("o.csv")),
    );
    assert!(
        e.len() < 2000 && e.contains("more bytes"),
        "{} bytes",
        e.len()
    );
    // phi >= phi_c given explicitly is not told to be given explicitly.
    let e = fails(gtab().args(["predict", "--solid-fraction", "0.7"]));
    assert!(
        !e.contains("give aggregate.solid_fraction explicitly"),
        "{e}"
    );
}

fn last_error() -> String {
    let mut buf = [0 as std::ffi::c_char; 512];
    unsafe { gtab_last_error(buf.as_mut_ptr(), buf.len()) };
    unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

fn paper() -> GtabCase {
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

#[test]
fn c_abi_extreme_fields_are_refused_not_ok_with_nan() {
    let base = paper();
    let cases = [
        GtabCase {
            particle_diameter: 1e-308,
            ..base
        },
        GtabCase {
            aggregate_diameter: 1e308,
            ..base
        },
        GtabCase {
            fluid_density: 1e308,
            ..base
        },
        GtabCase {
            hamaker: 1e308,
            ..base
        },
        GtabCase {
            turbulence_a: 1e-308,
            ..base
        },
    ];
    for c in cases {
        let mut p = GtabPrediction::default();
        let code = unsafe { gtab_predict(&c, std::ptr::null(), &mut p) };
        assert_eq!(code, GTAB_ERR_INVALID, "{c:?}");
        assert!(!last_error().is_empty());
    }
}

#[test]
fn c_abi_every_error_sets_the_last_error() {
    let c = paper();
    let mut p = GtabPrediction::default();
    // An older message first, then a null error must replace it.
    let bad = GtabCase {
        particle_density: -1.0,
        ..c
    };
    unsafe { gtab_predict(&bad, std::ptr::null(), &mut p) };
    assert!(last_error().contains("particle.density"));
    assert_eq!(
        unsafe { gtab_predict(std::ptr::null(), std::ptr::null(), &mut p) },
        GTAB_ERR_NULL
    );
    let e = last_error();
    assert!(e.contains("gtab_predict") && e.contains("case"), "{e}");
    assert_eq!(
        unsafe { gtab_parcel_init(&c, std::ptr::null_mut()) },
        GTAB_ERR_NULL
    );
    assert!(last_error().contains("parcel"), "{}", last_error());
    assert_eq!(
        unsafe { gtab_coefficients_load(std::ptr::null(), std::ptr::null_mut()) },
        GTAB_ERR_NULL
    );
    assert!(last_error().contains("path"), "{}", last_error());
    // A zero-length buffer is a buffer error; a null buffer a null error.
    let mut b = [0 as std::ffi::c_char; 4];
    assert_eq!(
        unsafe { gtab_last_error(b.as_mut_ptr(), 0) },
        GTAB_ERR_BUFFER
    );
    assert_eq!(
        unsafe { gtab_last_error(std::ptr::null_mut(), 4) },
        GTAB_ERR_NULL
    );
    assert_eq!(
        unsafe { gtab_last_error(b.as_mut_ptr(), 4) },
        GTAB_ERR_BUFFER
    );
}

#[test]
fn c_abi_parcel_states_are_checked_on_entry() {
    let c = paper();
    let mut parcel = GtabParcel::default();
    assert_eq!(unsafe { gtab_parcel_init(&c, &mut parcel) }, GTAB_OK);
    let good = parcel;
    for (bad, name) in [
        (
            GtabParcel {
                y: f64::NAN,
                ..good
            },
            "parcel.y",
        ),
        (
            GtabParcel {
                dydt: f64::INFINITY,
                ..good
            },
            "parcel.dydt",
        ),
        (GtabParcel { n_c: -5.0, ..good }, "parcel.n_c"),
        (
            GtabParcel {
                n_c: f64::NAN,
                ..good
            },
            "parcel.n_c",
        ),
        (GtabParcel { age: -1.0, ..good }, "parcel.age"),
        (
            GtabParcel {
                breakup_age: -1.0,
                ..good
            },
            "parcel.breakup_age",
        ),
    ] {
        let mut p = bad;
        let code = unsafe {
            gtab_parcel_advance(&mut p, &c, std::ptr::null(), 1e-4, std::ptr::null_mut())
        };
        assert_eq!(code, GTAB_ERR_INVALID, "{name}");
        assert!(last_error().contains(name), "{name}: {}", last_error());
    }
    let mut p = good;
    let code =
        unsafe { gtab_parcel_advance(&mut p, &c, std::ptr::null(), 1e-4, std::ptr::null_mut()) };
    assert_eq!(code, GTAB_OK);
    // A step that would overflow the age is refused, and the parcel left as it was.
    let mut p = GtabParcel { age: 1e308, ..good };
    let before = p;
    let code =
        unsafe { gtab_parcel_advance(&mut p, &c, std::ptr::null(), 1e308, std::ptr::null_mut()) };
    assert_eq!(code, GTAB_ERR_INVALID, "{}", last_error());
    assert_eq!(p.age, before.age);
}

#[test]
fn calibration_refuses_outliers_late_breakup_and_datasets_without_delayed_rows() {
    let dir = tempfile::tempdir().unwrap();
    let head = "particle_diameter,particle_density,hamaker,aggregate_diameter,fluid_density,kinematic_viscosity,u_rms,eta,t_br,end_time\n";
    let row =
        |t: &str, end: &str| format!("2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,2.5e-5,{t},{end}\n");
    let data = dir.path().join("d.csv");
    let fit = dir.path().join("fit.toml");
    let calibrate = |text: String| {
        std::fs::write(&data, text).unwrap();
        fails(gtab().arg("calibrate").arg(&data).arg("--out").arg(&fit))
    };
    let good: String = (0..11).map(|_| row("1e-3", "")).collect();
    let e = calibrate(format!("{head}{good}{}", row("1e100", "")));
    assert!(
        e.contains("line 13") && e.contains("t_br") && e.contains("tau_f"),
        "{e}"
    );
    let e = calibrate(format!("{head}{}", row("1e10", "")));
    assert!(e.contains("line 2") && e.contains("t_br"), "{e}");
    let e = calibrate(format!("{head}{}", row("2e-3", "1e-3")));
    assert!(e.contains("end_time"), "{e}");
    let e = calibrate(format!("{head}{}{}", row("0", ""), row("0", "")));
    assert!(
        e.contains("no delayed row") && e.contains("2 instantaneous"),
        "{e}"
    );
    let e = calibrate(format!(
        "{head}{}{}",
        row("inf", "1e-2"),
        row("inf", "1e-2")
    ));
    assert!(
        e.contains("no delayed row") && e.contains("2 of them censored"),
        "{e}"
    );
    assert!(!fit.exists());
}

#[test]
fn rust_parcel_states_are_checked_by_try_advance() {
    use gtab::model::*;
    let turb = Turbulence::from_urms_eta(2.4, 25e-6, 1.5e-5).unwrap();
    let case = paper_case(20.0, 8e-19, turb).unwrap();
    let c = Coefficients::default();
    let good = ParcelState::new(&case);
    assert!(good.validate().is_ok());
    for (bad, field) in [
        (
            ParcelState {
                y: f64::NAN,
                ..good
            },
            "parcel.y",
        ),
        (
            ParcelState {
                dydt: f64::NEG_INFINITY,
                ..good
            },
            "parcel.dydt",
        ),
        (ParcelState { n_c: -5.0, ..good }, "parcel.n_c"),
        (
            ParcelState {
                n_c: f64::NAN,
                ..good
            },
            "parcel.n_c",
        ),
        (ParcelState { age: -1.0, ..good }, "parcel.age"),
        (
            ParcelState {
                breakup_age: -1.0,
                ..good
            },
            "parcel.breakup_age",
        ),
    ] {
        let mut p = bad;
        let e = p.try_advance(&case, &c, 1e-4).unwrap_err();
        assert_eq!(e.field(), Some(field), "{e}");
        assert!(e.to_string().contains(field), "{e}");
    }
    // dt and the coefficients are checked too.
    let mut p = good;
    assert_eq!(
        p.try_advance(&case, &c, f64::NAN).unwrap_err().field(),
        Some("dt")
    );
    let wild = Coefficients {
        c_f: 1e300,
        ..Default::default()
    };
    assert_eq!(
        p.try_advance(&case, &wild, 1e-4).unwrap_err().field(),
        Some("coefficients.c_f")
    );
    assert_eq!(format!("{p:?}"), format!("{good:?}"));
    // A step that overflows the age is refused and leaves the state as it was.
    let mut p = ParcelState { age: 1e308, ..good };
    let e = p.try_advance(&case, &c, 1e308).unwrap_err();
    assert!(e.to_string().contains("parcel.age"), "{e}");
    assert_eq!(p.age, 1e308);
    // A good state breaks as the unchecked advance does, step for step.
    let t_br = predict(&case, &c).t_br.unwrap();
    assert!(t_br > 0.0);
    let (mut a, mut b) = (good, good);
    for _ in 0..100 {
        let sa = a.try_advance(&case, &c, t_br / 50.0).unwrap();
        let sb = b.advance(&case, &c, t_br / 50.0);
        // Debug text: NaN breakup ages compare equal there.
        assert_eq!(format!("{a:?} {sa:?}"), format!("{b:?} {sb:?}"));
    }
    assert!(a.broken && a.n_c < good.n_c, "{a:?}");
}
