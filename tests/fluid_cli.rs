//! The `gtab turbulence` and `gtab bench fluid` commands: JSON keys, checkpoint, resume, errors.

use std::process::Command;

fn gtab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gtab"))
}

#[test]
fn turbulence_json_keys_checkpoint_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("turb.chk");
    let o = gtab()
        .args([
            "turbulence",
            "--grid",
            "12",
            "--box",
            "0.008",
            "--nu",
            "1.5e-5",
            "--re-lambda",
            "15",
            "--duration",
            "0.004",
            "--seed",
            "3",
            "--json",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&out)
        .arg("--spectrum-png")
        .arg(dir.path().join("spec.png"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "re_lambda",
        "u_rms",
        "epsilon",
        "eta",
        "lambda",
        "tau_f",
        "k_max_eta",
        "divergence_max",
        "steps",
        "wall_seconds",
    ] {
        assert!(j[key].is_number(), "key {key} missing in {j}");
    }
    assert!(j["divergence_max"].as_f64().unwrap() < 1e-9);
    let png = std::fs::read(dir.path().join("spec.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // The SVG beside it, in Kolmogorov units.
    let svg = std::fs::read_to_string(dir.path().join("spec.svg")).unwrap();
    assert!(svg.contains("k η") && svg.contains("−5/3"), "{svg}");
    let s = gtab::dns::fluid::FluidState::load(&out).unwrap();
    assert_eq!(s.grid.n, 12);
    assert!((s.time - 0.004).abs() < 1e-12);
    assert_eq!(s.step, j["steps"].as_u64().unwrap());
    // Resume: an interrupted run leaves OUT.partial; --resume continues it to the end time.
    let out2 = dir.path().join("turb2.chk");
    std::fs::copy(&out, dir.path().join("turb2.chk.partial")).unwrap();
    let o = gtab()
        .args([
            "turbulence",
            "--grid",
            "12",
            "--box",
            "0.008",
            "--re-lambda",
            "15",
            "--duration",
            "0.006",
            "--resume",
            "--json",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&out2)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j2: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let s2 = gtab::dns::fluid::FluidState::load(&out2).unwrap();
    assert!((s2.time - 0.006).abs() < 1e-12);
    assert_eq!(s2.step, j2["steps"].as_u64().unwrap());
    assert_eq!(
        s2.step,
        s.step + j2["steps_this_run"].as_u64().unwrap(),
        "the resumed run continues the step count"
    );
    assert!(!dir.path().join("turb2.chk.partial").exists());
}

#[test]
fn turbulence_bad_input_exits_2_with_field_named() {
    let dir = tempfile::tempdir().unwrap();
    let o = gtab()
        .args([
            "turbulence",
            "--grid",
            "2",
            "--box",
            "0.008",
            "--re-lambda",
            "30",
            "--out",
        ])
        .arg(dir.path().join("x.chk"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("grid") && e.contains('2'), "{e}");
    let o = gtab()
        .args(["turbulence", "--preset", "re99", "--out"])
        .arg(dir.path().join("x.chk"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("re30, re43 or re64"));
}

#[test]
fn bench_fluid_json() {
    let o = gtab()
        .args([
            "bench",
            "fluid",
            "--grid",
            "16",
            "--steps",
            "2",
            "--threads",
            "1",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j["cell_steps_per_second"].as_f64().unwrap() > 0.0);
    assert!(j["seconds_per_step"].as_f64().unwrap() > 0.0);
    assert_eq!(j["threads"].as_u64(), Some(1));
}
