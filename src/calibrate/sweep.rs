//! Running a campaign on this machine and gathering its results.
//!
//! Layout of a sweep folder `DIR`:
//! * `DIR/campaign.toml`: the campaign as given (so `gtab collect DIR` and Slurm tasks need nothing else);
//! * `DIR/cases/NNNN_slug/case.toml`: one case file per case, `DIR/cases/NNNN_slug/` its output
//!   folder (the runner writes `result.json` there, plus its own files);
//! * `DIR/cases/NNNN_slug/log.txt`: the runner's stdout and stderr (appended on resume);
//! * `DIR/dataset.csv`: one row per finished case (see [`super::dataset`]).
//!
//! A case is finished when its `result.json` parses; [`run_local`] skips finished cases, so an
//! interrupted sweep resumes where it stopped. Cases run as subprocesses of the current executable
//! (`--jobs N` at a time, each told `RAYON_NUM_THREADS` so that the jobs share the cores).

use super::campaign::{Campaign, CaseSpec};
use super::dataset::{self, DataRow};
use crate::util::progress::Progress;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Errors of a sweep.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A result.json is not what `gtab simulate` writes.
    #[error("{path}: {message}")]
    BadResult {
        /// The file.
        path: PathBuf,
        /// What is wrong (names the key).
        message: String,
    },
    /// The campaign in the sweep folder is unreadable.
    #[error(transparent)]
    Campaign(#[from] super::campaign::CampaignError),
    /// The dataset could not be written.
    #[error(transparent)]
    Dataset(#[from] dataset::DatasetError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The files of one case inside a sweep folder.
#[derive(Debug, Clone)]
pub struct CasePaths {
    /// The expanded case.
    pub spec: CaseSpec,
    /// Its output folder.
    pub dir: PathBuf,
    /// Its case file.
    pub case_file: PathBuf,
}

impl CasePaths {
    /// The result file the runner writes.
    pub fn result_file(&self) -> PathBuf {
        self.dir.join("result.json")
    }
    /// Whether the case has a readable result.
    pub fn is_finished(&self) -> bool {
        read_result(&self.result_file()).is_ok()
    }
}

/// Writes `DIR/campaign.toml` and every case file (atomically; existing identical files are
/// left alone) and returns the cases' paths in campaign order.
pub fn prepare(
    campaign_text: &str,
    campaign: &Campaign,
    out: &Path,
) -> Result<Vec<CasePaths>, SweepError> {
    std::fs::create_dir_all(out.join("cases")).map_err(io(out))?;
    let cfile = out.join("campaign.toml");
    write_if_changed(&cfile, campaign_text.as_bytes())?;
    let mut paths = Vec::new();
    for spec in campaign.expand() {
        let dir = out.join("cases").join(&spec.name);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let case_file = dir.join("case.toml");
        let text = toml::to_string(&spec.table).map_err(|e| SweepError::BadResult {
            path: case_file.clone(),
            message: format!("cannot render the case file: {e}"),
        })?;
        write_if_changed(&case_file, text.as_bytes())?;
        paths.push(CasePaths {
            spec,
            dir,
            case_file,
        });
    }
    Ok(paths)
}

/// Reads the campaign saved in a sweep folder and the paths of its cases (no files written).
pub fn open(out: &Path) -> Result<(Campaign, Vec<CasePaths>), SweepError> {
    let campaign = Campaign::load(&out.join("campaign.toml"))?;
    let paths = campaign
        .expand()
        .into_iter()
        .map(|spec| {
            let dir = out.join("cases").join(&spec.name);
            CasePaths {
                case_file: dir.join("case.toml"),
                dir,
                spec,
            }
        })
        .collect();
    Ok((campaign, paths))
}

fn write_if_changed(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    if std::fs::read(path).ok().as_deref() == Some(bytes) {
        return Ok(());
    }
    crate::util::atomic::write_atomic(path, bytes).map_err(io(path))
}

/// The command line of one case, from the campaign's template.
pub fn case_command(
    campaign: &Campaign,
    case: &CasePaths,
    exe: &Path,
    resuming: bool,
) -> Vec<String> {
    let mut v: Vec<String> = campaign
        .command_template()
        .iter()
        .map(|a| {
            a.replace("{gtab}", &exe.to_string_lossy())
                .replace("{case}", &case.case_file.to_string_lossy())
                .replace("{dir}", &case.dir.to_string_lossy())
        })
        .collect();
    if resuming && campaign.restart_flag {
        v.push("--restart".into());
    }
    v
}

/// What a local sweep did.
#[derive(Debug, Clone, Default)]
pub struct SweepReport {
    /// Cases that were already finished and skipped.
    pub skipped: Vec<String>,
    /// Cases run now that finished.
    pub ran: Vec<String>,
    /// Cases that failed: name and the reason (exit status, last log lines).
    pub failed: Vec<(String, String)>,
    /// Rows gathered into DIR/dataset.csv.
    pub rows: usize,
}

/// Options of [`run_local`].
#[derive(Debug, Clone)]
pub struct LocalOptions {
    /// Cases run at once.
    pub jobs: usize,
    /// The executable that runs the cases (normally `std::env::current_exe()`).
    pub exe: PathBuf,
    /// `RAYON_NUM_THREADS` given to each case (0 = cores / jobs, at least 1).
    pub threads_per_case: usize,
}

/// Runs every unfinished case of the campaign in `out` (after [`prepare`]), `jobs` at a time,
/// then gathers DIR/dataset.csv. A failing case does not stop the others; it is reported.
pub fn run_local(
    campaign: &Campaign,
    cases: &[CasePaths],
    out: &Path,
    opts: &LocalOptions,
    progress: &mut dyn Progress,
) -> Result<SweepReport, SweepError> {
    let mut report = SweepReport::default();
    let pending: Vec<&CasePaths> = cases
        .iter()
        .filter(|c| {
            let done = c.is_finished();
            if done {
                report.skipped.push(c.spec.name.clone());
            }
            !done
        })
        .collect();
    let jobs = opts.jobs.max(1);
    let threads = if opts.threads_per_case > 0 {
        opts.threads_per_case
    } else {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        (cores / jobs).max(1)
    };
    progress.set_total(pending.len() as f64);
    progress.update(0.0, &format!("{} cases to run", pending.len()));
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, Result<(), String>)>> = Mutex::new(Vec::new());
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::scope(|s| {
        for _ in 0..jobs.min(pending.len()) {
            let tx = tx.clone();
            s.spawn(|| {
                let tx = tx;
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(case) = pending.get(i) else { break };
                    let r = run_one(campaign, case, &opts.exe, threads);
                    results
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .push((i, r));
                    let _ = tx.send(case.spec.name.clone());
                }
            });
        }
        drop(tx);
        let mut done = 0usize;
        for name in rx {
            done += 1;
            progress.update(done as f64, &name);
        }
    });
    progress.finish();
    let mut results = results.into_inner().unwrap_or_else(|p| p.into_inner());
    results.sort_by_key(|(i, _)| *i);
    for (i, r) in results {
        let name = pending[i].spec.name.clone();
        match r {
            Ok(()) => report.ran.push(name),
            Err(why) => report.failed.push((name, why)),
        }
    }
    report.rows = collect(out, cases)?.rows.len();
    Ok(report)
}

fn run_one(
    campaign: &Campaign,
    case: &CasePaths,
    exe: &Path,
    threads: usize,
) -> Result<(), String> {
    let log_path = case.dir.join("log.txt");
    let started = case.dir.join(".started");
    // A case resumes from its checkpoint; one that stopped before its first checkpoint starts
    // again (the runner refuses --restart without a checkpoint).
    let resuming = started.exists() && case.dir.join("checkpoint.bin").exists();
    let argv = case_command(campaign, case, exe, resuming);
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(|e| format!("{}: {e}", log_path.display()))?;
    let log2 = log.try_clone().map_err(|e| e.to_string())?;
    std::fs::write(&started, b"").map_err(|e| format!("{}: {e}", started.display()))?;
    let status = Command::new(&argv[0])
        .args(&argv[1..])
        .env("RAYON_NUM_THREADS", threads.to_string())
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(log2)
        .status()
        .map_err(|e| format!("cannot start `{}`: {e}", argv[0]))?;
    let tail = || {
        let text = std::fs::read_to_string(&log_path).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(3)..].join(" | ")
    };
    if !status.success() {
        return Err(format!("{status}: {}", tail()));
    }
    read_result(&case.result_file())
        .map(|_| ())
        .map_err(|e| format!("finished without a valid result: {e}"))
}

/// Reads a result.json of `gtab simulate` (or of the model runner) into a dataset row.
///
/// Keys used: `outcome` ("instantaneous" | "delayed" | "none"), `t_br` (s, null for none),
/// `particle_diameter`, `particle_density`, `hamaker`, `aggregate_diameter`, `fluid_density`,
/// `kinematic_viscosity`, `u_rms`, `eta`, and when present `restitution`, `solid_fraction`,
/// `max_solid_fraction`, `breakup_rate` (its magnitude is kept: N_c decreases), `granular_temperature`,
/// `re_lambda`, `label`.
pub fn read_result(path: &Path) -> Result<DataRow, SweepError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    result_to_row(&text, path)
}

/// Parses result.json text into a dataset row; `path` only names the source in errors.
pub fn result_to_row(text: &str, path: &Path) -> Result<DataRow, SweepError> {
    let bad = |message: String| SweepError::BadResult {
        path: path.to_path_buf(),
        message,
    };
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
    let num = |key: &str| -> Result<f64, SweepError> {
        match v.get(key).and_then(serde_json::Value::as_f64) {
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            Some(x) => Err(bad(format!("key `{key}` = {x} must be finite and > 0"))),
            None => Err(bad(format!("key `{key}` is missing or not a number"))),
        }
    };
    let opt = |key: &str| -> Option<f64> {
        v.get(key)
            .and_then(serde_json::Value::as_f64)
            .filter(|x| x.is_finite())
    };
    let outcome = v
        .get("outcome")
        .and_then(serde_json::Value::as_str)
        .ok_or_else(|| bad("key `outcome` is missing or not a string".into()))?;
    let t_br = match outcome {
        "instantaneous" => 0.0,
        "none" => f64::INFINITY,
        "delayed" => match v.get("t_br").and_then(serde_json::Value::as_f64) {
            Some(t) if t.is_finite() && t >= 0.0 => t,
            _ => {
                return Err(bad(
                    "outcome is \"delayed\" but `t_br` is not a time >= 0".into()
                ));
            }
        },
        other => {
            return Err(bad(format!(
                "key `outcome` = \"{other}\" must be \"instantaneous\", \"delayed\" or \"none\""
            )));
        }
    };
    Ok(DataRow {
        particle_diameter: num("particle_diameter")?,
        particle_density: num("particle_density")?,
        hamaker: num("hamaker")?,
        aggregate_diameter: num("aggregate_diameter")?,
        fluid_density: num("fluid_density")?,
        kinematic_viscosity: num("kinematic_viscosity")?,
        u_rms: num("u_rms")?,
        eta: num("eta")?,
        t_br,
        restitution: opt("restitution"),
        solid_fraction: opt("solid_fraction").filter(|&p| p > 0.0 && p < 1.0),
        max_solid_fraction: opt("max_solid_fraction").filter(|&p| p > 0.0 && p < 1.0),
        breakup_rate: opt("breakup_rate").map(f64::abs),
        granular_temperature: opt("granular_temperature").filter(|&t| t >= 0.0),
        re_lambda: opt("re_lambda"),
        end_time: opt("end_time").filter(|&t| t.is_finite() && t > 0.0),
        label: v
            .get("label")
            .and_then(serde_json::Value::as_str)
            .map(str::to_string),
    })
}

/// What [`collect`] gathered.
#[derive(Debug, Clone, Default)]
pub struct Collected {
    /// One row per finished case, in campaign order (labelled by case name when unlabelled).
    pub rows: Vec<DataRow>,
    /// Cases without a result yet.
    pub pending: Vec<String>,
    /// Cases whose result.json is unreadable, with the reason.
    pub broken: Vec<(String, String)>,
}

/// Gathers the result.json of every case into `out/dataset.csv` (written even when some cases are
/// pending; a campaign with no finished case writes no file).
pub fn collect(out: &Path, cases: &[CasePaths]) -> Result<Collected, SweepError> {
    let mut c = Collected::default();
    for case in cases {
        let rf = case.result_file();
        if !rf.exists() {
            c.pending.push(case.spec.name.clone());
            continue;
        }
        match read_result(&rf) {
            Ok(mut row) => {
                if row.label.is_none() {
                    row.label = Some(case.spec.name.clone());
                }
                c.rows.push(row);
            }
            Err(e) => c.broken.push((case.spec.name.clone(), e.to_string())),
        }
    }
    if !c.rows.is_empty() {
        dataset::write_csv(&out.join("dataset.csv"), &c.rows)?;
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    const RESULT: &str = r#"{"outcome":"delayed","t_br":0.0125,"t_br_over_tau_f":4.1,
        "breakup_rate":-350.0,"particle_diameter":2e-5,"particle_density":2650,"hamaker":1e-20,
        "aggregate_diameter":2e-4,"fluid_density":1.2,"kinematic_viscosity":1.5e-5,"u_rms":0.3,
        "eta":4e-5,"re_lambda":30.5,"solid_fraction":0.6,"granular_temperature":null}"#;

    #[test]
    fn result_json_maps_to_a_row() {
        let r = result_to_row(RESULT, Path::new("r.json")).unwrap();
        assert_eq!(r.t_br, 0.0125);
        assert_eq!(r.breakup_rate, Some(350.0));
        assert_eq!(r.granular_temperature, None);
        assert_eq!(r.re_lambda, Some(30.5));
        let none = RESULT.replace("\"delayed\",\"t_br\":0.0125", "\"none\",\"t_br\":null");
        assert!(
            result_to_row(&none, Path::new("r.json"))
                .unwrap()
                .t_br
                .is_infinite()
        );
        let inst = RESULT.replace(
            "\"delayed\",\"t_br\":0.0125",
            "\"instantaneous\",\"t_br\":0",
        );
        assert_eq!(result_to_row(&inst, Path::new("r.json")).unwrap().t_br, 0.0);
    }

    #[test]
    fn bad_result_names_the_key() {
        let e = result_to_row(&RESULT.replace("\"eta\":4e-5,", ""), Path::new("r.json"))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "r.json: key `eta` is missing or not a number");
        let e = result_to_row(&RESULT.replace("delayed", "maybe"), Path::new("r.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`outcome` = \"maybe\""), "{e}");
    }
}
