//! The Slurm job array end to end (issue 6, item 4): bring up a single-node Slurm from Debian's
//! packages with .ci/slurm-up.sh, submit the array that `gtab sweep --emit slurm` writes for a
//! tiny campaign, gather it with `gtab collect`, and compare with the same campaign run locally.
//!
//! The campaign uses the model runner (`runner = "model"`): each array task runs
//! `gtab sweep --model-case CASE --out DIR`, a subprocess exactly like `gtab simulate` would be,
//! but done in milliseconds (a real 32^3 `gtab simulate` case takes minutes here).
//! Needs root and apt access the first time (CI has both); port base 6917 avoids a cluster on
//! the default ports.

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
"aggregate.d_over_dp" = [20.0]
"#;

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
    let o = Command::new(gtab)
        .args([
            "sweep",
            cfile.to_str().unwrap(),
            "--out",
            on_slurm.to_str().unwrap(),
            "--emit",
            "slurm",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = on_slurm.join("sweep.sbatch");
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=0-5\n"), "{text}");
    let id = slurm(
        &cluster.conf,
        "sbatch",
        &["--parsable", script.to_str().unwrap()],
    );
    let id = id.trim().split(';').next().unwrap().to_string();
    let t0 = std::time::Instant::now();
    loop {
        let q = slurm(&cluster.conf, "squeue", &["-h", "-j", &id]);
        if q.trim().is_empty() {
            break;
        }
        assert!(
            t0.elapsed().as_secs() < 180,
            "array {id} still queued/running after 180 s: {q}"
        );
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let o = Command::new(gtab)
        .args(["collect", on_slurm.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "collect: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["rows"], 6, "{j}");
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
    let local = tmp.path().join("local");
    let o = Command::new(gtab)
        .args([
            "sweep",
            cfile.to_str().unwrap(),
            "--out",
            local.to_str().unwrap(),
            "--jobs",
            "2",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let a = std::fs::read_to_string(on_slurm.join("dataset.csv")).unwrap();
    let b = std::fs::read_to_string(local.join("dataset.csv")).unwrap();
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
}
