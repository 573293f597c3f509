//! `gtab predict` as a user runs it: the default sweep, a case file, flags, JSON keys,
//! errors with exit code 2, and batch CSV in parallel.

use std::process::Command;

fn gtab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gtab"))
}

fn ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn fails(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8(out.stderr).unwrap()
}

const CASE: &str = "[particle]\ndiameter = 20e-6\ndensity = 2650.0\nhamaker = 8e-19\n\
restitution = 0.9\n[aggregate]\ndiameter = 400e-6\nsolid_fraction = 0.6\nparticles = 5484\n\
[fluid]\ndensity = 1.2\nkinematic_viscosity = 1.5e-5\n[turbulence]\nu_rms = 2.4\neta = 25e-6\n";

#[test]
fn default_sweep_covers_all_three_regimes() {
    let out = ok(gtab().arg("predict"));
    for r in ["instantaneous", "delayed", "none"] {
        assert!(out.contains(r), "{out}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&ok(gtab().args(["predict", "--json"]))).unwrap();
    let rows = json.as_array().unwrap();
    assert!(rows.len() >= 10);
    assert!(
        rows.iter()
            .all(|r| (r["re_lambda"].as_f64().unwrap() - 64.0).abs() < 1e-9)
    );
}

#[test]
fn case_file_json_has_every_key_and_matches_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("case.toml");
    std::fs::write(&path, CASE).unwrap();
    let v: serde_json::Value = serde_json::from_str(&ok(gtab()
        .arg("predict")
        .arg("--input")
        .arg(&path)
        .arg("--json")))
    .unwrap();
    for key in [
        "regime",
        "t_br",
        "t_br_over_tau_f",
        "breakup_rate",
        "ad",
        "ad_eta",
        "re_d",
        "bond",
        "granular_temperature",
        "solids_viscosity",
        "tau_p",
        "tau_f",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let (case, c) = gtab::model::case_file::CaseFile::from_toml_str(CASE, "x")
        .unwrap()
        .resolve()
        .unwrap();
    let p = gtab::model::predict(&case, &c);
    assert_eq!(v["regime"], "delayed");
    // serde_json parses floats to within an ulp.
    assert!((v["t_br"].as_f64().unwrap() / p.t_br.unwrap() - 1.0).abs() < 1e-15);
    // The same from flags, and a coefficient file that overrides.
    let flags = ok(gtab().args([
        "predict",
        "--hamaker",
        "8e-19",
        "--u-rms",
        "2.4",
        "--eta",
        "25e-6",
        "--json",
    ]));
    let f: serde_json::Value = serde_json::from_str(&flags).unwrap();
    assert_eq!(f["t_br"], v["t_br"]);
    let coef = dir.path().join("fit.toml");
    std::fs::write(&coef, "[coefficients]\nc_k = 4e-4\n").unwrap();
    let g: serde_json::Value = serde_json::from_str(&ok(gtab()
        .arg("predict")
        .arg("--input")
        .arg(&path)
        .arg("--coefficients")
        .arg(&coef)
        .arg("--json")))
    .unwrap();
    assert_eq!(g["coefficients"]["c_k"].as_f64(), Some(4e-4));
    assert_ne!(g["t_br"], v["t_br"]);
}

#[test]
fn bad_inputs_exit_2_and_name_file_key_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, CASE.replace("hamaker = 8e-19", "hamaker = -8e-19")).unwrap();
    let e = fails(gtab().arg("predict").arg("--input").arg(&bad));
    assert!(
        e.contains("bad.toml") && e.contains("particle.hamaker"),
        "{e}"
    );
    std::fs::write(&bad, CASE.replace("[fluid]", "[fluid]\nviscosity = 1")).unwrap();
    let e = fails(gtab().arg("predict").arg("--input").arg(&bad));
    assert!(
        e.contains("bad.toml") && e.contains("viscosity") && e.contains("line"),
        "{e}"
    );
    let e = fails(gtab().args(["predict", "--input", "/nonexistent/case.toml"]));
    assert!(e.contains("/nonexistent/case.toml"), "{e}");
    let e = fails(gtab().args(["predict", "--solid-fraction", "0.7"]));
    assert!(e.contains("aggregate.solid_fraction"), "{e}");
}

#[test]
fn cells_csv_batch_and_bad_rows() {
    let dir = tempfile::tempdir().unwrap();
    let cells = dir.path().join("cells.csv");
    let mut text = String::from("cell,k,epsilon\n");
    for i in 0..3000 {
        text.push_str(&format!(
            "c{i},{},{}\n",
            1.0 + i as f64 * 0.01,
            5000.0 + i as f64
        ));
    }
    std::fs::write(&cells, &text).unwrap();
    let out = dir.path().join("out.csv");
    ok(gtab()
        .arg("predict")
        .arg("--cells")
        .arg(&cells)
        .arg("--output")
        .arg(&out));
    let mut rdr = csv::Reader::from_path(&out).unwrap();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 3000);
    assert_eq!(&rows[5][0], "c5");
    // Same as one-at-a-time predictions on one thread.
    let one = ok(gtab()
        .arg("predict")
        .arg("--cells")
        .arg(&cells)
        .arg("--output")
        .arg(dir.path().join("one.csv"))
        .args(["--threads", "1"]));
    assert!(one.contains("3000 cells"));
    assert_eq!(
        std::fs::read(&out).unwrap(),
        std::fs::read(dir.path().join("one.csv")).unwrap()
    );
    std::fs::write(&cells, "cell,k,epsilon\na,1.0,5000\nb,2.0,-3\n").unwrap();
    let e = fails(
        gtab()
            .arg("predict")
            .arg("--cells")
            .arg(&cells)
            .arg("--output")
            .arg(&out),
    );
    assert!(
        e.contains("line 3") && e.contains("turbulence.epsilon"),
        "{e}"
    );
    std::fs::write(&cells, "cell,k,epsilon\na,1.0,x5000\n").unwrap();
    let e = fails(
        gtab()
            .arg("predict")
            .arg("--cells")
            .arg(&cells)
            .arg("--output")
            .arg(&out),
    );
    assert!(
        e.contains("line 2") && e.contains("column `epsilon`"),
        "{e}"
    );
}
