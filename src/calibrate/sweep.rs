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
    /// An earlier `appendix_a.csv` to merge is not one this campaign wrote.
    #[error("{path}: line {line}: {message}")]
    BadMerge {
        /// The file.
        path: PathBuf,
        /// Its line (1: the header).
        line: u64,
        /// What is wrong and what is allowed.
        message: String,
    },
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
    /// Only these case indices (their positions in the campaign, sorted; None = all), from
    /// [`parse_case_selection`].
    pub cases: Option<Vec<usize>>,
}

/// Reads a case selection such as `0,4-8,16` (indices into the campaign's `[[cases]]`, as in
/// the case folders' `NNNN_` prefix; ranges inclusive) against a campaign of `n` cases: the
/// sorted, distinct indices, or a message naming the item that is not one and what is allowed.
pub fn parse_case_selection(text: &str, n: usize) -> Result<Vec<usize>, String> {
    let allowed = || {
        if n == 0 {
            "the campaign has no cases".to_string()
        } else {
            format!("the campaign has {n} cases, 0-{}", n - 1)
        }
    };
    let index = |item: &str, t: &str| -> Result<usize, String> {
        let i: usize = t.trim().parse().map_err(|_| {
            format!(
                "--cases {text:?}: {item:?} is not a case index or a range A-B ({})",
                allowed()
            )
        })?;
        if i >= n {
            return Err(format!(
                "--cases {text:?}: case {i} does not exist ({})",
                allowed()
            ));
        }
        Ok(i)
    };
    let mut out = Vec::new();
    for item in text.split(',') {
        match item.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (index(item, a)?, index(item, b)?);
                if a > b {
                    return Err(format!(
                        "--cases {text:?}: the range {item:?} runs backwards"
                    ));
                }
                out.extend(a..=b);
            }
            None => out.push(index(item, item)?),
        }
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// The selection as Slurm's `--array` list: runs of consecutive indices as ranges (`0,4-8`).
pub fn selection_to_array_list(sel: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < sel.len() {
        let mut j = i;
        while j + 1 < sel.len() && sel[j + 1] == sel[j] + 1 {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}-{}", sel[i], sel[j])
        } else {
            sel[i].to_string()
        });
        i = j + 1;
    }
    parts.join(",")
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
        .enumerate()
        .filter(|(i, _)| {
            opts.cases
                .as_ref()
                .is_none_or(|sel| sel.binary_search(i).is_ok())
        })
        .map(|(_, c)| c)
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

/// result.json text as JSON, and the error maker that names `path`.
fn parse_result<'a>(
    text: &str,
    path: &'a Path,
) -> Result<(serde_json::Value, impl Fn(String) -> SweepError + 'a), SweepError> {
    let bad = move |message: String| SweepError::BadResult {
        path: path.to_path_buf(),
        message,
    };
    let v = serde_json::from_str(text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
    Ok((v, bad))
}

/// Parses result.json text into a dataset row; `path` only names the source in errors.
pub fn result_to_row(text: &str, path: &Path) -> Result<DataRow, SweepError> {
    let (v, bad) = parse_result(text, path)?;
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

/// The columns of `appendix_a.csv`: the eleven the sensitivity reader requires, in its order,
/// then what else describes the run.
pub const APPENDIX_A_COLUMNS: [&str; 25] = appendix_a_columns();

/// What `appendix_a.csv` holds after the required columns.
const APPENDIX_A_EXTRA: [&str; 14] = [
    "re_lambda",
    "d_p_over_eta",
    "u_rms",
    "eta",
    "tau_f",
    "wall_seconds",
    "case",
    "ad_measured",
    "ad_eta",
    "n_c0",
    "conclusive",
    "hamaker",
    "particle_substeps",
    "t_br_bonded_over_tau_f",
];

const fn appendix_a_columns() -> [&'static str; 25] {
    let req = crate::calibrate::sensitivity::data::REQUIRED_COLUMNS;
    let mut out = [""; 25];
    let mut i = 0;
    while i < req.len() {
        out[i] = req[i];
        i += 1;
    }
    while i < 25 {
        out[i] = APPENDIX_A_EXTRA[i - req.len()];
        i += 1;
    }
    out
}

/// A number as a CSV cell: plain in [1e-3, 1e7), else in exponent form (1.1e-19, not a run of
/// zeros).
fn cell(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-3..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

/// One `appendix_a.csv` row from a DNS result.json (`case` names the run); the cells in the
/// order of [`APPENDIX_A_COLUMNS`].
pub fn appendix_row(text: &str, path: &Path, case: &str) -> Result<Vec<String>, SweepError> {
    let (v, bad) = parse_result(text, path)?;
    let num = |key: &str| -> Result<f64, SweepError> {
        v.get(key)
            .and_then(serde_json::Value::as_f64)
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(format!("key `{key}` is missing or not a finite number")))
    };
    let cohesion = v
        .get("cohesion")
        .and_then(serde_json::Value::as_str)
        .ok_or_else(|| {
            bad(
                "key `cohesion` is missing: written by an earlier gtab, which did not record \
                 the appendix-A inputs; rerun the case (or add `cohesion`, `stiffness`, \
                 `fluid_torque`, `ad_nominal`, `realisation`)"
                    .into(),
            )
        })?;
    let stiffness = match v.get("stiffness") {
        Some(serde_json::Value::Null) | None => String::new(),
        Some(x) => x
            .as_f64()
            .filter(|k| k.is_finite() && *k > 0.0)
            .ok_or_else(|| {
                bad(format!(
                    "key `stiffness` = {x} must be a number > 0 or null"
                ))
            })?
            .to_string(),
    };
    let flag = |key: &str| v.get(key).and_then(serde_json::Value::as_bool);
    let two_way = flag("two_way").ok_or_else(|| bad("key `two_way` is missing".into()))?;
    let torque = flag("fluid_torque").ok_or_else(|| bad("key `fluid_torque` is missing".into()))?;
    let outcome = v
        .get("outcome")
        .and_then(serde_json::Value::as_str)
        .ok_or_else(|| bad("key `outcome` is missing".into()))?;
    let tau_f = num("tau_f")?;
    let t_br = match v.get("t_br_over_tau_f") {
        Some(serde_json::Value::Null) | None => "inf".to_string(),
        Some(x) => x
            .as_f64()
            .map(cell)
            .ok_or_else(|| bad(format!("key `t_br_over_tau_f` = {x} is not a number")))?,
    };
    let eta = num("eta")?;
    let realisation = v
        .get("realisation")
        .and_then(serde_json::Value::as_str)
        .unwrap_or(case);
    Ok(vec![
        cohesion.into(),
        stiffness,
        cell(num("restitution")?),
        if two_way { "two_way" } else { "one_way" }.into(),
        u8::from(torque).to_string(),
        v.get("ad_nominal")
            .and_then(serde_json::Value::as_f64)
            .map_or_else(|| num("ad"), Ok)
            .map(cell)?,
        realisation.into(),
        outcome.into(),
        t_br,
        cell(num("breakup_rate_tau_p")?.abs()),
        cell(num("end_time")? / tau_f),
        cell(num("re_lambda")?),
        cell(num("particle_diameter")? / eta),
        cell(num("u_rms")?),
        cell(eta),
        cell(tau_f),
        cell(num("wall_seconds")?),
        case.into(),
        cell(num("ad")?),
        cell(num("ad_eta")?),
        cell(num("n_c0")?),
        flag("conclusive").unwrap_or(false).to_string(),
        cell(num("hamaker")?),
        cell(num("particle_substeps")?),
        // absent in results of earlier versions: empty; null (no loss within the run): inf
        match v.get("t_br_bonded_over_tau_f") {
            None => String::new(),
            Some(x) => x.as_f64().map_or_else(|| "inf".to_string(), cell),
        },
    ])
}

/// The rows of an earlier `appendix_a.csv` of this campaign (the committed dataset, or a
/// folder whose case outputs are gone), keyed by their `case` cell, to keep for cases that
/// have no result now. The file must have [`APPENDIX_A_COLUMNS`] as its header, and each row
/// must name a case of `cases`, once.
pub fn read_appendix_rows(
    path: &Path,
    cases: &[CasePaths],
) -> Result<Vec<(String, Vec<String>)>, SweepError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let bad = |line: u64, message: String| SweepError::BadMerge {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| bad(1, format!("not CSV: {e}")))?
        .clone();
    let header: Vec<&str> = headers.iter().collect();
    if header != APPENDIX_A_COLUMNS {
        let at = header
            .iter()
            .zip(APPENDIX_A_COLUMNS)
            .position(|(a, b)| *a != b)
            .unwrap_or(header.len().min(APPENDIX_A_COLUMNS.len()));
        return Err(bad(
            1,
            format!(
                "the header is not that of appendix_a.csv: column {} is `{}`, allowed `{}` \
                 (the {} columns `gtab collect` writes: {})",
                at + 1,
                header.get(at).copied().unwrap_or("(none)"),
                APPENDIX_A_COLUMNS.get(at).copied().unwrap_or("(none)"),
                APPENDIX_A_COLUMNS.len(),
                APPENDIX_A_COLUMNS.join(",")
            ),
        ));
    }
    let case_col = APPENDIX_A_COLUMNS
        .iter()
        .position(|c| *c == "case")
        .expect("appendix_a.csv has a case column");
    let mut rows: Vec<(String, Vec<String>)> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            bad(line, format!("not CSV: {e}"))
        })?;
        let line = record.position().map_or(0, |p| p.line());
        if record.len() != APPENDIX_A_COLUMNS.len() {
            return Err(bad(
                line,
                format!(
                    "{} cells, allowed {} (the header's)",
                    record.len(),
                    APPENDIX_A_COLUMNS.len()
                ),
            ));
        }
        let case = record[case_col].to_string();
        if !cases.iter().any(|c| c.spec.name == case) {
            return Err(bad(
                line,
                format!(
                    "column `case`: value `{case}` is not a case of this campaign (its cases \
                     are named as in DIR/cases, e.g. `{}`)",
                    cases.first().map_or("", |c| c.spec.name.as_str())
                ),
            ));
        }
        if rows.iter().any(|(c, _)| *c == case) {
            return Err(bad(
                line,
                format!("column `case`: value `{case}` is on an earlier line too"),
            ));
        }
        rows.push((case, record.iter().map(str::to_string).collect()));
    }
    Ok(rows)
}

/// What [`collect_appendix_a`] wrote.
#[derive(Debug, Clone, Default)]
pub struct AppendixRows {
    /// Rows written (results and kept rows).
    pub rows: usize,
    /// Of them, rows kept from the earlier file (cases with no result now).
    pub kept: usize,
    /// Cases whose result lacks what the file needs, with the reason.
    pub broken: Vec<(String, String)>,
}

/// Writes `appendix_a.csv` into `out` from every finished case, in campaign order, and for a
/// case with no result the row of `keep` ([`read_appendix_rows`]) if it has one: a result
/// replaces a kept row. Nothing is written when no row results.
pub fn collect_appendix_a(
    out: &Path,
    cases: &[CasePaths],
    keep: &[(String, Vec<String>)],
) -> Result<AppendixRows, SweepError> {
    let path = out.join("appendix_a.csv");
    let csv_err = |e: csv::Error| io(&path)(std::io::Error::other(e));
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(APPENDIX_A_COLUMNS).map_err(csv_err)?;
    let mut done = AppendixRows::default();
    for case in cases {
        let rf = case.result_file();
        let kept = keep.iter().find(|(c, _)| *c == case.spec.name);
        let cells = match std::fs::read_to_string(&rf) {
            Ok(json) => match appendix_row(&json, &rf, &case.spec.name) {
                Ok(cells) => cells,
                Err(e) => {
                    done.broken.push((case.spec.name.clone(), e.to_string()));
                    continue;
                }
            },
            Err(_) => match kept {
                Some((_, cells)) => {
                    done.kept += 1;
                    cells.clone()
                }
                None => continue,
            },
        };
        w.write_record(&cells).map_err(csv_err)?;
        done.rows += 1;
    }
    if done.rows > 0 {
        let text = w.into_inner().map_err(|e| io(&path)(e.into_error()))?;
        crate::util::atomic::write_atomic(&path, &text).map_err(io(&path))?;
    }
    Ok(done)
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
    fn case_selections_read_as_sorted_distinct_indices() {
        assert_eq!(
            parse_case_selection("7,0-2,2,5", 8).unwrap(),
            [0, 1, 2, 5, 7]
        );
        assert_eq!(parse_case_selection(" 3 ", 4).unwrap(), [3]);
        let e = parse_case_selection("1,x", 4).unwrap_err();
        assert!(e.contains("\"x\" is not a case index"), "{e}");
        assert!(parse_case_selection("", 4).is_err());
        assert!(parse_case_selection("4", 4).unwrap_err().contains("0-3"));
        assert!(
            parse_case_selection("0", 0)
                .unwrap_err()
                .contains("no cases")
        );
        assert_eq!(selection_to_array_list(&[0, 1, 2, 5, 7, 8]), "0-2,5,7-8");
        assert_eq!(selection_to_array_list(&[3]), "3");
    }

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
    fn appendix_rows_read_back_as_the_sensitivity_dataset() {
        let full = r#"{"outcome":"delayed","t_br":0.0125,"t_br_over_tau_f":4.1,
            "breakup_rate":-350.0,"breakup_rate_tau_p":-1.2,"particle_diameter":2e-5,
            "hamaker":1e-20,"u_rms":2.4,"eta":2.5e-5,"tau_f":4e-5,"re_lambda":61.0,
            "restitution":0.3,"two_way":false,"end_time":4e-3,"wall_seconds":12.0,"ad":0.29,
            "ad_eta":0.12,"n_c0":4707,"conclusive":true,"particle_substeps":100,
            "cohesion":"gu","stiffness":100.0,"fluid_torque":true,"ad_nominal":0.3,
            "realisation":"re64_eps+hold0.5"}"#;
        let cells = appendix_row(full, Path::new("r.json"), "0001_x").unwrap();
        assert_eq!(cells.len(), APPENDIX_A_COLUMNS.len());
        let none = full
            .replace("\"t_br_over_tau_f\":4.1", "\"t_br_over_tau_f\":null")
            .replace(
                "\"cohesion\":\"gu\",\"stiffness\":100.0",
                "\"cohesion\":\"jkr\",\"stiffness\":null",
            );
        let jkr = appendix_row(&none, Path::new("r.json"), "0002_y").unwrap();
        let text = format!(
            "{}\n{}\n{}\n",
            APPENDIX_A_COLUMNS.join(","),
            cells.join(","),
            jkr.join(",")
        );
        let rows = crate::calibrate::sensitivity::data::parse_sensitivity_csv(
            &text,
            Path::new("appendix_a.csv"),
        )
        .unwrap();
        assert_eq!(rows[0].stiffness, Some(100.0));
        assert_eq!(rows[0].ad, 0.3);
        assert_eq!(rows[0].realisation, "re64_eps+hold0.5");
        assert_eq!(rows[0].t_br_over_tau_f, 4.1);
        assert_eq!(rows[0].breakup_rate_tau_p, 1.2);
        assert!((rows[0].end_tau_f - 100.0).abs() < 1e-12);
        assert!(rows[0].fluid_torque);
        assert_eq!(rows[1].stiffness, None);
        assert!(rows[1].t_br_over_tau_f.is_infinite());
        let old = full.replace("\"cohesion\":\"gu\",", "");
        let e = appendix_row(&old, Path::new("r.json"), "c")
            .unwrap_err()
            .to_string();
        assert!(e.contains("key `cohesion` is missing"), "{e}");
    }

    #[test]
    fn collect_keeps_the_merged_rows_of_cases_without_a_result() {
        let dir = tempfile::tempdir().unwrap();
        let case = |index: usize| {
            let name = format!("{index:04}_case");
            let d = dir.path().join("cases").join(&name);
            std::fs::create_dir_all(&d).unwrap();
            CasePaths {
                spec: CaseSpec {
                    index,
                    name,
                    table: toml::Table::new(),
                },
                case_file: d.join("case.toml"),
                dir: d,
            }
        };
        let cases = [case(0), case(1), case(2)];
        let full = r#"{"outcome":"delayed","t_br_over_tau_f":4.1,"breakup_rate_tau_p":-1.2,
            "particle_diameter":2e-5,"hamaker":1e-20,"u_rms":2.4,"eta":2.5e-5,"tau_f":4e-5,
            "re_lambda":61.0,"restitution":0.3,"two_way":true,"end_time":4e-3,
            "wall_seconds":12.0,"ad":0.29,"ad_eta":0.12,"n_c0":4707,"conclusive":true,
            "particle_substeps":100,"cohesion":"gu","stiffness":100.0,"fluid_torque":false,
            "ad_nominal":0.3,"realisation":"r"}"#;
        std::fs::write(cases[0].result_file(), full).unwrap();
        let new0 = appendix_row(full, Path::new("r.json"), "0000_case").unwrap();
        // an earlier file with rows of cases 0 and 2 (case 0's is replaced by its result)
        let mut old0 = new0.clone();
        old0[9] = "999".into();
        let mut old2 = new0.clone();
        old2[17] = "0002_case".into();
        old2[6] = "a, quoted \"label\"".into();
        let head = APPENDIX_A_COLUMNS.join(",");
        let earlier = dir.path().join("earlier.csv");
        let file = |rows: &[&[String]]| {
            let mut w = csv::Writer::from_writer(Vec::new());
            w.write_record(APPENDIX_A_COLUMNS).unwrap();
            for r in rows {
                w.write_record(*r).unwrap();
            }
            String::from_utf8(w.into_inner().unwrap()).unwrap()
        };
        std::fs::write(&earlier, file(&[&old0, &old2])).unwrap();
        let keep = read_appendix_rows(&earlier, &cases).unwrap();
        assert_eq!(keep.len(), 2);
        let done = collect_appendix_a(dir.path(), &cases, &keep).unwrap();
        assert_eq!((done.rows, done.kept), (2, 1));
        let text = std::fs::read_to_string(dir.path().join("appendix_a.csv")).unwrap();
        assert_eq!(text, file(&[&new0, &old2]));
        let rows = crate::calibrate::sensitivity::data::parse_sensitivity_csv(
            &text,
            Path::new("appendix_a.csv"),
        )
        .unwrap();
        assert_eq!(rows[1].realisation, "a, quoted \"label\"");

        // what a merge refuses, each naming the file, the line and what is allowed
        let refused = |text: String| {
            std::fs::write(&earlier, text).unwrap();
            read_appendix_rows(&earlier, &cases)
                .unwrap_err()
                .to_string()
        };
        let e = refused(file(&[&old2]).replacen("ad,", "adhesion,", 1));
        assert!(
            e.contains("earlier.csv: line 1: ")
                && e.contains("column 6 is `adhesion`, allowed `ad`"),
            "{e}"
        );
        let mut stranger = old2.clone();
        stranger[17] = "0009_other".into();
        let e = refused(file(&[&old2, &stranger]));
        assert!(
            e.contains("line 3: column `case`: value `0009_other` is not a case of this campaign"),
            "{e}"
        );
        let e = refused(file(&[&old2, &old2]));
        assert!(
            e.contains("line 3: column `case`: value `0002_case` is on an earlier line"),
            "{e}"
        );
        let e = refused(format!("{head}\ngu,10\n"));
        assert!(e.contains("line 2: 2 cells, allowed 25"), "{e}");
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
