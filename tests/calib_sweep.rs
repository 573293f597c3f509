//! The local sweep: every case run as a subprocess of `gtab`, resumed without redoing finished
//! cases, failures reported with the others still gathered.

use std::path::{Path, PathBuf};
use std::process::Command;

const CAMPAIGN: &str = r#"
name = "resume_test"
runner = "model"
[base.noise]
relative = 0.02
[product]
"turbulence.re_lambda" = [30.0, 64.0]
"aggregate.diameter_over_dp" = [10.0]
"particle.ad_eta" = [0.3, 1.0, 2.5]
"#;

fn gtab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gtab"))
        .args(args)
        .output()
        .expect("gtab runs")
}

fn dataset(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("dataset.csv")).unwrap()
}

/// A temporary folder with the campaign written to c.toml, and the sweep folder's path.
fn campaign_dir() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let cfile = tmp.path().join("c.toml");
    std::fs::write(&cfile, CAMPAIGN).unwrap();
    let out = tmp.path().join("sweep");
    (tmp, cfile, out)
}

/// The case names a sweep's JSON reply lists under `key` ("ran", "skipped").
fn names<'a>(j: &'a serde_json::Value, key: &str) -> Vec<&'a str> {
    j[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect()
}

#[test]
fn sweep_resumes_skipping_finished_cases_and_collect_gathers_them() {
    let (_tmp, cfile, out) = campaign_dir();
    let (c, o) = (cfile.to_str().unwrap(), out.to_str().unwrap());
    let r = gtab(&["sweep", c, "--out", o, "--jobs", "2", "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(j["ran"].as_array().unwrap().len(), 6);
    assert_eq!(j["rows"], 6);
    let first = dataset(&out);
    assert_eq!(first.lines().count(), 7);
    // Interrupt: two cases lose their result; a finished one is marked so that redoing it shows.
    let cases: Vec<_> = {
        let mut v: Vec<_> = std::fs::read_dir(out.join("cases"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        v.sort();
        v
    };
    std::fs::remove_file(cases[1].join("result.json")).unwrap();
    std::fs::remove_file(cases[4].join("result.json")).unwrap();
    let marked = cases[0].join("result.json");
    let text = std::fs::read_to_string(&marked)
        .unwrap()
        .replace("\"synthetic\": true", "\"synthetic\": true, \"marker\": 1");
    std::fs::write(&marked, &text).unwrap();
    let r = gtab(&["sweep", c, "--out", o, "--jobs", "2", "--json"]);
    assert!(r.status.success());
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let ran = names(&j, "ran");
    assert_eq!(ran.len(), 2, "{j}");
    assert!(
        ran[0].starts_with("0001_") && ran[1].starts_with("0004_"),
        "{ran:?}"
    );
    assert_eq!(j["skipped"].as_array().unwrap().len(), 4);
    assert!(
        std::fs::read_to_string(&marked)
            .unwrap()
            .contains("\"marker\": 1"),
        "finished case was redone"
    );
    // The resumed sweep gathers the same dataset as the uninterrupted one (same seeds).
    assert_eq!(dataset(&out), first);
    // collect alone rebuilds it.
    std::fs::remove_file(out.join("dataset.csv")).unwrap();
    let r = gtab(&["collect", o, "--json"]);
    assert!(r.status.success());
    assert_eq!(dataset(&out), first);
    // --merge is for the appendix-A file, which this campaign does not write: refused before
    // anything is written.
    std::fs::remove_file(out.join("dataset.csv")).unwrap();
    let r = gtab(&["collect", o, "--merge", "earlier.csv"]);
    assert_eq!(r.status.code(), Some(2), "bad usage exits with 2");
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("is not an appendix-A campaign"), "{err}");
    assert!(!out.join("dataset.csv").exists());
}

#[test]
fn a_failing_case_is_reported_and_the_others_are_gathered() {
    let tmp = tempfile::tempdir().unwrap();
    let cfile = tmp.path().join("c.toml");
    // re_lambda = 50 is not one of the model runner's paper conditions: that case fails.
    std::fs::write(&cfile, CAMPAIGN.replace("[30.0, 64.0]", "[30.0, 50.0]")).unwrap();
    let out = tmp.path().join("sweep");
    let r = gtab(&[
        "sweep",
        cfile.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(1), "a run failure exits with 1");
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("3 of 6 cases failed"), "{err}");
    assert!(err.contains("turbulence.re_lambda = 50"), "{err}");
    assert_eq!(dataset(&out).lines().count(), 4);
}

#[test]
fn bad_campaign_and_dataset_are_input_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let cfile = tmp.path().join("c.toml");
    std::fs::write(
        &cfile,
        "name = \"x\"\nrunner = \"nope\"\n[product]\n\"a.b\" = [1]\n",
    )
    .unwrap();
    let r = gtab(&[
        "sweep",
        cfile.to_str().unwrap(),
        "--out",
        tmp.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("runner"));
    let data = tmp.path().join("d.csv");
    std::fs::write(&data, "particle_diameter,particle_density,hamaker,aggregate_diameter,fluid_density,kinematic_viscosity,u_rms,eta,t_br\n2e-5,2650,1e-20,2e-4,1.2,1.5e-5,zero,1e-4,0\n").unwrap();
    let r = gtab(&[
        "calibrate",
        data.to_str().unwrap(),
        "--out",
        tmp.path().join("f.toml").to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("line 2, column `u_rms`: value `zero` is not a number"),
        "{err}"
    );
    let r = gtab(&[
        "calibrate",
        data.to_str().unwrap(),
        "--fix",
        "c_x=1",
        "--out",
        "f.toml",
    ]);
    assert_eq!(r.status.code(), Some(2));
}

#[test]
fn a_case_selection_runs_only_those_cases_and_becomes_the_array_list() {
    let (tmp, cfile, out) = campaign_dir();
    let (c, o) = (cfile.to_str().unwrap(), out.to_str().unwrap());
    let r = gtab(&["sweep", c, "--out", o, "--cases", "4,0-1", "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let ran = names(&j, "ran");
    assert_eq!(ran.len(), 3, "{j}");
    for (name, idx) in ran.iter().zip(["0000_", "0001_", "0004_"]) {
        assert!(name.starts_with(idx), "{ran:?}");
    }
    assert_eq!(j["rows"], 3);
    // The rest of the campaign, later: the three finished cases are skipped.
    let r = gtab(&["sweep", c, "--out", o, "--json"]);
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(j["ran"].as_array().unwrap().len(), 3, "{j}");
    assert_eq!(j["skipped"].as_array().unwrap().len(), 3, "{j}");
    // A selection outside the campaign is an input error naming what is allowed.
    let r = gtab(&["sweep", c, "--out", o, "--cases", "2,6"]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("case 6 does not exist (the campaign has 6 cases, 0-5)"),
        "{err}"
    );
    let r = gtab(&["sweep", c, "--out", o, "--cases", "3-1"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("runs backwards"));
    // With --emit slurm the selection is the job array's task list.
    let s = tmp.path().join("slurm");
    let r = gtab(&[
        "sweep",
        c,
        "--out",
        s.to_str().unwrap(),
        "--emit",
        "slurm",
        "--cases",
        "5,0,3-4",
        "--json",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(j["n_tasks"], 4);
    let script = std::fs::read_to_string(s.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0,3-5\n"), "{script}");
}
