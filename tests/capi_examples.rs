//! The C, C++ and Fortran host programs in examples/ link the static library and print the
//! same t_br as the Rust API.

use gtab::model::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// libgtab.a, built by cargo alongside this test (crate-type staticlib).
fn static_lib() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap();
    // `cargo build` puts it in target/<profile>; a test build leaves it in deps/.
    let candidates = [
        profile_dir.join("libgtab.a"),
        profile_dir.join("deps/libgtab.a"),
    ];
    // The newest: a `cargo build` of an older tree may have left a stale one beside this build's.
    let modified = |p: &PathBuf| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    match candidates
        .iter()
        .filter(|p| p.exists())
        .max_by_key(|p| modified(p))
    {
        Some(lib) => lib.clone(),
        None => panic!("libgtab.a not found in {candidates:?}: cargo builds it with the test"),
    }
}

fn rust_reference() -> Prediction {
    let t = Turbulence::from_re_lambda_eta(64.0, 20e-6 / 0.80, 1.5e-5).unwrap();
    let case = Case::new(
        Particle {
            diameter: 20e-6,
            density: 2650.0,
            hamaker: 8e-19,
            restitution: 0.9,
            youngs_modulus: None,
        },
        Aggregate {
            diameter: 400e-6,
            solid_fraction: Some(0.6),
            max_solid_fraction: None,
            particles: Some(5484.0),
        },
        Fluid::default(),
        t,
    )
    .unwrap();
    predict(&case, &Coefficients::default())
}

fn value(out: &str, key: &str) -> String {
    out.lines()
        .find_map(|l| l.strip_prefix(&format!("{key} ")))
        .unwrap_or_else(|| panic!("no `{key}` line in:\n{out}"))
        .trim()
        .to_string()
}

fn have(tool: &str) -> bool {
    Command::new(tool).arg("--version").output().is_ok()
}

fn require(tool: &str) -> bool {
    if have(tool) {
        return true;
    }
    // CI installs the compilers (.ci/run); a developer machine without them is told so.
    assert!(std::env::var_os("CI").is_none(), "{tool} is required in CI");
    eprintln!("skipping: {tool} is not installed (`apt-get install {tool}`)");
    false
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn check_output(out: &str, rel_tol: f64) {
    let p = rust_reference();
    let t_br: f64 = value(out, "t_br").parse().unwrap();
    let t_ref = p.t_br.unwrap();
    assert!(
        (t_br / t_ref - 1.0).abs() <= rel_tol,
        "t_br {t_br} vs Rust {t_ref}"
    );
    assert_eq!(value(out, "regime"), "1");
    let age: f64 = value(out, "parcel_breakup_age").parse().unwrap();
    assert!((age / t_ref - 1.0).abs() < 1e-9, "parcel {age} vs {t_ref}");
    let bad = value(out, "bad_input");
    assert!(
        bad.starts_with("2 ") && bad.contains("particle.diameter"),
        "{bad}"
    );
    assert_eq!(
        value(out, "batch_regimes")
            .split_whitespace()
            .collect::<Vec<_>>(),
        ["1", "1", "0"]
    );
}

#[test]
fn c_example_links_and_agrees_with_rust() {
    if !require("cc") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("predict_c");
    run(Command::new("cc")
        .arg("-O2")
        .arg("-I")
        .arg(root().join("include"))
        .arg(root().join("examples/c/predict.c"))
        .arg(static_lib())
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe));
    let out = run(&mut Command::new(&exe));
    assert!(value(&out, "gtab") == gtab::VERSION);
    // %.17g round-trips a double exactly, but the C link may resolve libm functions (expm1)
    // to other implementations than the Rust test binary does: allow a few ulp.
    check_output(&out, 1e-14);
    assert_eq!(value(&out, "threads"), "1");
}

#[test]
fn cpp_example_builds_as_cpp17_and_agrees_with_rust() {
    if !require("c++") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("predict_cpp");
    run(Command::new("c++")
        .args([
            "-std=c++17",
            "-O2",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            "-I",
        ])
        .arg(root().join("include"))
        .arg(root().join("examples/cpp/predict.cpp"))
        .arg(static_lib())
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe));
    let out = run(&mut Command::new(&exe));
    assert!(value(&out, "gtab") == gtab::VERSION);
    check_output(&out, 1e-14);
    assert_eq!(value(&out, "threads"), "1");
}

#[test]
fn fortran_example_links_and_agrees_with_rust() {
    if !require("gfortran") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("predict_f");
    run(Command::new("gfortran")
        .arg("-O2")
        .arg("-J")
        .arg(dir.path())
        .arg(root().join("include/gtab.f90"))
        .arg(root().join("examples/fortran/predict.f90"))
        .arg(static_lib())
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe));
    let fit = root().join("calibration/fits/dns_regime_map_re30.toml");
    let out = run(Command::new(&exe).arg(&fit));
    // es25.17 prints 18 significant digits; libm as for C.
    check_output(&out, 1e-14);
    // the coefficient file through the module's loader: its C_k, and a missing file named
    let want = gtab::model::Coefficients::load(&fit).unwrap().c_k;
    let c_k: f64 = value(&out, "loaded_c_k").parse().unwrap();
    assert!((c_k / want - 1.0).abs() < 1e-15, "{c_k} vs {want}");
    let missing = value(&out, "load_missing");
    assert!(
        missing.starts_with("2 ") && missing.contains(".missing"),
        "{missing}"
    );
}
