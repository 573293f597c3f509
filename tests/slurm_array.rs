//! The Slurm job array end to end: bring up a single-node Slurm from Debian's
//! packages with .ci/slurm-up.sh, submit the array that `gtab sweep --emit slurm` writes for a
//! tiny campaign, gather it with `gtab collect`, and compare with the same campaign run locally.
//!
//! Two campaigns go through the same cluster: six cases of the model runner (`runner = "model"`,
//! each task `gtab sweep --model-case CASE --out DIR`, milliseconds), and two real DNS cases of
//! the default runner, each array task running `gtab simulate CASE --out DIR`: a 27-particle cube
//! on 16^3 cells (seconds; the 32^3 campaign cases take minutes).
//! Needs root and apt access the first time (CI has both); port base 6917 avoids a cluster on
//! the default ports.

mod common;

use common::write_cube;
use std::path::{Path, PathBuf};
use std::process::Command;

const CAMPAIGN: &str = r#"
name = "slurm_test"
runner = "model"
[base.noise]
relative = 0.03
[product]
"turbulence.re_lambda" = [43.0, 64.0]
"particle.ad_eta" = [0.4, 1.1, 2.0]
"aggregate.diameter_over_dp" = [20.0]
"#;

/// Two tiny coupled DNS cases (the cube of tests/coupled_runs.rs), run by `gtab simulate`.
fn simulate_campaign(cube: &Path) -> String {
    format!(
        r#"
name = "slurm_dns"
[base]
[base.flow]
grid = 16
box_over_dp = 100
re_lambda = 15
seed = 3
[base.aggregate]
diameter_over_dp = 3
file = "{}"
[base.protocol]
hold_eddy_times = 0.05
end_tau_f = 4.0
stop_fraction = 0.5
[base.diagnostics]
clump_measure = "cluster"
[base.output]
checkpoint_every = 10
[product]
"particle.adhesion_number" = [0.5, 20.0]
"#,
        cube.display()
    )
}

/// `gtab sweep CAMPAIGN --out OUT EXTRA...`, which must succeed.
fn sweep(gtab: &str, campaign: &Path, out: &Path, extra: &[&str]) {
    let o = Command::new(gtab)
        .arg("sweep")
        .arg(campaign)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Emits the Slurm array of `campaign` into `out`, submits it, waits for it and collects it;
/// returns the dataset.
fn run_on_slurm(conf: &str, gtab: &str, campaign: &Path, out: &Path, tasks: usize) -> String {
    sweep(gtab, campaign, out, &["--emit", "slurm"]);
    let script = out.join("sweep.sbatch");
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(
        text.contains(&format!("#SBATCH --array=0-{}\n", tasks - 1)),
        "{text}"
    );
    assert!(
        text.contains(" simulate ") || text.contains("--model-case"),
        "{text}"
    );
    let id = slurm(
        conf,
        "sbatch",
        &["--parsable", "--wait", script.to_str().unwrap()],
    );
    assert!(!id.trim().is_empty());
    let o = Command::new(gtab)
        .args(["collect", out.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "collect: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["rows"], tasks, "{j}");
    std::fs::read_to_string(out.join("dataset.csv")).unwrap()
}

/// Runs `campaign` on this machine, two cases at a time; returns the dataset.
fn run_locally(gtab: &str, campaign: &Path, out: &Path) -> String {
    sweep(gtab, campaign, out, &["--jobs", "2", "--json"]);
    std::fs::read_to_string(out.join("dataset.csv")).unwrap()
}

struct Cluster {
    dir: PathBuf,
    conf: String,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(script())
            .arg("--down")
            .arg(&self.dir)
            .status();
    }
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(".ci/slurm-up.sh")
}

fn slurm(conf: &str, cmd: &str, args: &[&str]) -> String {
    let o = Command::new(cmd)
        .args(args)
        .env("SLURM_CONF", conf)
        .output()
        .unwrap_or_else(|e| panic!("{cmd}: {e}"));
    assert!(
        o.status.success(),
        "{cmd} {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn emitted_job_array_runs_on_slurm_and_matches_the_local_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("slurm");
    let up = Command::new("bash")
        .arg(script())
        .arg(&dir)
        .env("SLURM_PORT_BASE", "6917")
        .output()
        .expect("bash runs .ci/slurm-up.sh");
    assert!(
        up.status.success(),
        ".ci/slurm-up.sh failed (needs root and the Debian packages slurmctld slurmd slurm-client munge): {}{}",
        String::from_utf8_lossy(&up.stdout),
        String::from_utf8_lossy(&up.stderr)
    );
    let cluster = Cluster {
        conf: dir.join("slurm.conf").display().to_string(),
        dir,
    };
    let gtab = env!("CARGO_BIN_EXE_gtab");
    let cfile = tmp.path().join("campaign.toml");
    std::fs::write(&cfile, CAMPAIGN).unwrap();
    let on_slurm = tmp.path().join("on_slurm");
    let a = run_on_slurm(&cluster.conf, gtab, &cfile, &on_slurm, 6);
    let script = on_slurm.join("sweep.sbatch");
    // Every task wrote its Slurm log; the same campaign run locally gives the same dataset.
    let logs = std::fs::read_dir(on_slurm.join("cases"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with("slurm-")
        })
        .count();
    assert_eq!(logs, 6);
    let b = run_locally(gtab, &cfile, &tmp.path().join("local"));
    assert_eq!(a, b);
    assert_eq!(a.lines().count(), 7);
    // Resubmitting the same script redoes nothing: every task finds its result.
    let id2 = slurm(
        &cluster.conf,
        "sbatch",
        &["--parsable", "--wait", script.to_str().unwrap()],
    );
    assert!(!id2.trim().is_empty());
    assert_eq!(
        std::fs::read_to_string(on_slurm.join("dataset.csv")).unwrap(),
        a
    );
    let out = std::fs::read_to_string(
        std::fs::read_dir(on_slurm.join("cases"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with(&format!("slurm-{}_", id2.trim()))
            })
            .expect("log of the resubmitted array"),
    )
    .unwrap();
    assert!(out.contains("already finished"), "{out}");

    // Real DNS cases: every array task runs `gtab simulate`; the dataset equals the local sweep's.
    let cube = write_cube(tmp.path());
    let dns = tmp.path().join("dns.toml");
    std::fs::write(&dns, simulate_campaign(&cube)).unwrap();
    let dns_slurm = tmp.path().join("dns_slurm");
    let a = run_on_slurm(&cluster.conf, gtab, &dns, &dns_slurm, 2);
    let b = run_locally(gtab, &dns, &tmp.path().join("dns_local"));
    assert_eq!(a, b);
    assert_eq!(a.lines().count(), 3, "{a}");
    for case in std::fs::read_dir(dns_slurm.join("cases")).unwrap() {
        let case = case.unwrap().path();
        if case.is_dir() {
            assert!(case.join("timeseries.csv").exists(), "{}", case.display());
            let r: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(case.join("result.json")).unwrap())
                    .unwrap();
            assert_eq!(r["n_p"], 27, "{r}");
        }
    }
}
