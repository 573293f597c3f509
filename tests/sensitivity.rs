//! `gtab sensitivity` as a user runs it: an appendix-A dataset made up here (one-at-a-time and
//! full-factorial groups, replicates, a no-breakup `inf` row), JSON and table output, the
//! figure, the model mode, and errors naming the file, line and column.

use serde_json::Value;
use std::path::Path;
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

const HEADER: &str = "cohesion,stiffness,restitution,coupling,fluid_torque,ad,realisation,outcome,\
t_br_over_tau_f,breakup_rate_tau_p,end_tau_f,re_lambda,d_p_over_eta,u_rms,eta,tau_f,wall_seconds";

/// gu at Ad = 3 one at a time around k = 100 N/m, e = 0.9, two-way, no torque (with a second
/// realisation of the baseline); hamaker at Ad = 3 with a no-breakup run; jkr at Ad = 3 a full
/// factorial of coupling and torque; gu at Ad = 0.3 breaking up at once.
const ROWS: &str = "\
gu,100,0.9,two_way,0,3,1,delayed,20,0.50,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
gu,100,0.9,two_way,0,3,2,delayed,24,0.46,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
gu,10,0.9,two_way,0,3,1,delayed,21,0.49,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
gu,1000,0.9,two_way,0,3,1,delayed,23,0.47,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
gu,100,0.5,two_way,0,3,1,delayed,18,0.55,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
gu,100,0.9,one_way,0,3,1,instantaneous,0,9.0,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
gu,100,0.9,two_way,1,3,1,delayed,22,0.48,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
hamaker,100,0.9,two_way,0,3,1,delayed,30,0.3,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
hamaker,1000,0.9,two_way,0,3,1,none,inf,0,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
hamaker,100,0.9,one_way,0,3,1,instantaneous,0,8,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
jkr,,0.9,two_way,0,3,1,delayed,40,0.2,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
jkr,,0.9,one_way,0,3,1,instantaneous,0,7,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
jkr,,0.9,two_way,1,3,1,delayed,44,0.2,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
jkr,,0.9,one_way,1,3,1,instantaneous,0,7.4,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
gu,100,0.9,two_way,0,0.3,1,instantaneous,0,12,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
gu,100,0.9,one_way,0,0.3,1,instantaneous,0,20,100,64,0.8,0.58,2.5e-5,4.2e-5,3600
";

fn write_data(dir: &Path, header: &str, rows: &str) -> String {
    let p = dir.join("data.csv");
    std::fs::write(&p, format!("{header}\n{rows}")).unwrap();
    p.to_str().unwrap().to_string()
}

fn group<'a>(j: &'a Value, cohesion: &str, ad: f64, qoi: &str) -> &'a Value {
    j["groups"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["cohesion"] == cohesion && g["ad"].as_f64() == Some(ad) && g["qoi"] == qoi)
        .unwrap_or_else(|| panic!("no group {cohesion} {ad} {qoi}"))
}

fn index(g: &Value, input: &str) -> f64 {
    g["total_index"][input].as_f64().unwrap()
}

#[test]
fn json_gives_one_index_per_input_qoi_law_and_ad() {
    let tmp = tempfile::tempdir().unwrap();
    let data = write_data(tmp.path(), HEADER, ROWS);
    let plot = tmp.path().join("fig");
    let j: Value = serde_json::from_str(&ok(gtab().args([
        "sensitivity",
        &data,
        "--json",
        "--plot",
        plot.to_str().unwrap(),
    ])))
    .unwrap();
    assert_eq!(j["rows"], 16);
    assert_eq!(j["groups"].as_array().unwrap().len(), 8);
    for g in j["groups"].as_array().unwrap() {
        for input in ["stiffness", "restitution", "coupling", "fluid_torque"] {
            let s = index(g, input);
            assert!((0.0..=1.0 + 1e-12).contains(&s), "{g}");
        }
    }
    // gu, Ad = 3: one at a time, so the surrogate; the coupling dominates (as in the paper).
    let g = group(&j, "gu", 3.0, "t_br");
    assert_eq!(g["estimator"], "surrogate");
    assert_eq!(
        (g["rows"].as_u64(), g["design_points"].as_u64()),
        (Some(7), Some(6))
    );
    assert_eq!(g["grid_points"], 24);
    assert_eq!(g["t_br_mean"].as_f64(), Some(128.0 / 7.0));
    assert!(g["replicate_variance"].as_f64().unwrap() > 0.0);
    assert!(index(g, "coupling") > 0.9);
    assert!(index(g, "stiffness") < 0.01 && index(g, "stiffness") > 0.0);
    // hamaker, Ad = 3, rate: additive fit through 3 of the 4 points, by hand
    // y = 0.3 - 0.3 [k = 1000] + 7.7 [one_way]: S_T = (0.15^2, 3.85^2)/(0.15^2 + 3.85^2).
    let g = group(&j, "hamaker", 3.0, "rate");
    assert_eq!(g["estimator"], "surrogate");
    let v = 0.15f64.powi(2) + 3.85f64.powi(2);
    assert!(
        (index(g, "stiffness") - 0.15f64.powi(2) / v).abs() < 1e-9,
        "{g}"
    );
    assert!((index(g, "coupling") - 3.85f64.powi(2) / v).abs() < 1e-9);
    assert_eq!(
        g["single_level"],
        serde_json::json!(["restitution", "fluid_torque"])
    );
    // The no-breakup run maps to t^ = 1: t^ = 0.8 (t = 30 = 2 t̄), 1 (inf), 0 (instantaneous),
    // so k moves t^ by 0.2 and the coupling by 0.8: S_T,k = 0.1^2/(0.1^2 + 0.4^2).
    let g = group(&j, "hamaker", 3.0, "t_br");
    assert_eq!(g["t_br_mean"].as_f64(), Some(15.0));
    assert!((index(g, "stiffness") - 0.01 / 0.17).abs() < 1e-9, "{g}");
    // jkr: a full factorial of coupling and torque; k and e take one level.
    let g = group(&j, "jkr", 3.0, "rate");
    assert_eq!(g["estimator"], "full_factorial");
    assert_eq!(g["levels"]["stiffness"], serde_json::json!(["none"]));
    assert_eq!(index(g, "stiffness"), 0.0);
    assert!(index(g, "coupling") > 0.99 && index(g, "fluid_torque") > 0.0);
    // gu, Ad = 0.3: every run breaks up at once, t^ has no variance.
    let g = group(&j, "gu", 0.3, "t_br");
    assert_eq!(g["zero_variance"], true);
    assert_eq!(index(g, "coupling"), 0.0);
    assert!((index(group(&j, "gu", 0.3, "rate"), "coupling") - 1.0).abs() < 1e-12);
    // The figure, PNG and SVG.
    let plots = j["plots"].as_array().unwrap();
    assert_eq!(plots.len(), 2);
    let bytes = std::fs::read(plot.join("sensitivity.png")).unwrap();
    let mut r = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1240, 90 + 2 * 430));
    let svg = std::fs::read_to_string(plot.join("sensitivity.svg")).unwrap();
    assert!(svg.contains("Ad = 0.3") && svg.contains("hamaker"));
}

#[test]
fn table_and_one_qoi() {
    let tmp = tempfile::tempdir().unwrap();
    let data = write_data(tmp.path(), HEADER, ROWS);
    let out = ok(gtab().args(["sensitivity", &data]));
    for s in [
        "cohesion",
        "stiffness",
        "fluid_torque",
        "surrogate",
        "full_factorial",
        "jkr",
    ] {
        assert!(out.contains(s), "{s}: {out}");
    }
    assert!(out.contains("Var(t_br) = 0 in this group"), "{out}");
    assert!(out.contains("-: the input takes one level"), "{out}");
    assert_eq!(
        out.lines().filter(|l| l.starts_with("gu ")).count(),
        4,
        "{out}"
    );
    let j: Value = serde_json::from_str(&ok(gtab().args([
        "sensitivity",
        &data,
        "--qoi",
        "rate",
        "--json",
    ])))
    .unwrap();
    let groups = j["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 4);
    assert!(groups.iter().all(|g| g["qoi"] == "rate"));
}

#[test]
fn bad_datasets_name_the_file_line_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let no_coupling = HEADER.replace("coupling,", "");
    let rows: String = ROWS
        .lines()
        .map(|l| {
            let mut c: Vec<&str> = l.split(',').collect();
            c.remove(3);
            c.join(",") + "\n"
        })
        .collect();
    let data = write_data(tmp.path(), &no_coupling, &rows);
    let e = fails(gtab().args(["sensitivity", &data]));
    assert!(
        e.contains(&format!("{data}: line 1 (header): no column `coupling`")),
        "{e}"
    );
    let bad = ROWS.replacen("gu,10,0.9,two_way", "gu,10,0.9,two-way", 1);
    let data = write_data(tmp.path(), HEADER, &bad);
    let e = fails(gtab().args(["sensitivity", &data]));
    assert!(
        e.contains(&format!(
            "{data}: line 4, column `coupling`: value `two-way` is not a coupling (allowed: two_way, one_way)"
        )),
        "{e}"
    );
    let data = write_data(tmp.path(), HEADER, ROWS);
    let e = fails(gtab().args(["sensitivity", &data, "--qoi", "regime"]));
    assert!(e.contains("--qoi regime needs --model"), "{e}");
    let e = fails(gtab().args(["sensitivity", "--json"]));
    assert!(e.contains("DATA.csv"), "{e}");
}

const EXAMPLES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples");

#[test]
fn model_mode_on_the_example_ranges() {
    let tmp = tempfile::tempdir().unwrap();
    let case = format!("{EXAMPLES}/case.toml");
    let ranges = format!("{EXAMPLES}/sensitivity_ranges.toml");
    let plot = tmp.path().join("m");
    let j: Value = serde_json::from_str(&ok(gtab().args([
        "sensitivity",
        "--model",
        "--input",
        &case,
        "--ranges",
        &ranges,
        "--samples",
        "512",
        "--json",
        "--plot",
        plot.to_str().unwrap(),
    ])))
    .unwrap();
    assert_eq!(j["estimator"], "monte_carlo_jansen");
    assert_eq!(j["evaluations"], 512 * 13);
    assert_eq!(j["seed"], 1);
    assert_eq!(j["inputs"].as_array().unwrap().len(), 11);
    let regime = &j["qois"]["regime"]["total_index"];
    // The regime is Ad_eta against the thresholds: the oscillator's coefficients do not enter.
    for c in ["c_f", "c_k", "c_d", "c_b"] {
        assert_eq!(regime[c].as_f64(), Some(0.0), "{c}");
    }
    // Nor does d_p (Ad_eta = gamma/(rho_p u_rms^2 eta)).
    assert_eq!(regime["particle_diameter"].as_f64(), Some(0.0));
    let t = &j["qois"]["t_br"]["total_index"];
    assert!(t["hamaker"].as_f64().unwrap() > 0.05, "{t}");
    assert!(j["qois"]["regime"]["variance"].as_f64().unwrap() > 0.0);
    assert!(plot.join("model_sensitivity.png").is_file());
    let table = ok(gtab().args([
        "sensitivity",
        "--model",
        "--input",
        &case,
        "--ranges",
        &ranges,
        "--samples",
        "64",
        "--qoi",
        "t_br",
    ]));
    assert!(
        table.contains("c_f") && table.contains("log") && table.contains("t_br"),
        "{table}"
    );
}

#[test]
fn model_mode_errors_name_the_file_and_key() {
    let tmp = tempfile::tempdir().unwrap();
    let case = format!("{EXAMPLES}/case.toml");
    let r = tmp.path().join("r.toml");
    std::fs::write(
        &r,
        "[c_f]\nmin = 0.4\nmax = 1.6\n[c_g]\nmin = 1.0\nmax = 2.0\n",
    )
    .unwrap();
    let args = |r: &Path| {
        vec![
            "sensitivity".to_string(),
            "--model".into(),
            "--input".into(),
            case.clone(),
            "--ranges".into(),
            r.to_str().unwrap().into(),
        ]
    };
    let e = fails(gtab().args(args(&r)));
    assert!(
        e.contains(&format!("{}: unknown key `c_g`", r.display())),
        "{e}"
    );
    std::fs::write(&r, "[c_f]\nmin = 0.4\nmax = 1.6\nscael = \"log\"\n").unwrap();
    let e = fails(gtab().args(args(&r)));
    assert!(e.contains("[c_f]: unknown field `scael`"), "{e}");
    std::fs::write(&r, "[solid_fraction]\nmin = 0.5\nmax = 0.9\n").unwrap();
    let e = fails(gtab().args(args(&r)));
    assert!(
        e.contains("solid_fraction = ") && e.contains("narrow the ranges"),
        "{e}"
    );
    let e = fails(gtab().args(["sensitivity", "--model", "--input", &case]));
    assert!(e.contains("--ranges"), "{e}");
}
