//! `gtab calibrate DATA.csv... [--fix c_b=1] [--start FILE.toml] --out FIT.toml [--json] [--plot DIR]`:
//! fits the G-TAB coefficients to one dataset or to the rows of several together (see
//! [`crate::calibrate::fit`]).

use super::stdio::{input_name, is_stdio, read_text};
use crate::calibrate::dataset::{parse_csv, read_csv};
use crate::calibrate::fit::{FitOptions, FitReport, fit};
use crate::calibrate::loss::Param;
use crate::model::Coefficients;
use anyhow::{Context, bail};
use std::path::{Path, PathBuf};

/// Arguments of `gtab calibrate`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The dataset (CSV, one row per DNS case; see `gtab collect`); several are fitted together,
    /// as one dataset of all their rows; `-` reads standard input.
    #[arg(required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// Hold a coefficient fixed, e.g. `--fix c_b=1` (repeatable; c_f, c_k, c_d or c_b).
    #[arg(long = "fix", value_name = "NAME=VALUE")]
    pub fix: Vec<String>,
    /// Start values (a coefficient TOML; default: the paper's).
    #[arg(long, value_name = "FILE.toml")]
    pub start: Option<PathBuf>,
    /// Where to write the fitted coefficients (loads as `gtab predict --coefficients`); `-`
    /// writes them to standard output (the summary then goes to stderr; not with `--json`).
    #[arg(long, alias = "output", value_name = "FIT.toml")]
    pub out: PathBuf,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also draw figures 8-10 and the parity plot into this folder.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Half-width of the multi-start design in decades.
    #[arg(long, default_value_t = 1.0)]
    pub start_decades: f64,
    /// Do not fit the rate constant and Ad_eta,crit from the breakup_rate column.
    #[arg(long)]
    pub no_rate: bool,
    /// Do not fit C_Theta from the granular_temperature column.
    #[arg(long)]
    pub no_theta: bool,
    /// Keep Ad_eta,instant at its start value (0.5, or --start's) instead of placing it between
    /// the instantaneous and the delayed cases.
    #[arg(long)]
    pub keep_instant: bool,
}

/// Parses `--fix NAME=VALUE`.
pub fn parse_fix(s: &str) -> anyhow::Result<(Param, f64)> {
    let Some((name, value)) = s.split_once('=') else {
        bail!("--fix {s}: expected NAME=VALUE, e.g. --fix c_b=1");
    };
    let name = name.trim();
    let p = Param::from_name(name).with_context(|| {
        format!("--fix {s}: unknown coefficient `{name}` (allowed: c_f, c_k, c_d, c_b)")
    })?;
    let v: f64 = value
        .trim()
        .parse()
        .with_context(|| format!("--fix {s}: value `{}` is not a number", value.trim()))?;
    if !(v.is_finite() && v > 0.0) {
        bail!("--fix {s}: value {v} is out of range: must be finite and > 0");
    }
    Ok((p, v))
}

/// What a calibration produced.
pub struct Outcome {
    /// The fit.
    pub report: FitReport,
    /// The figures written (PNG and SVG).
    pub plots: Vec<PathBuf>,
    /// Figures skipped, with the reason.
    pub skipped: Vec<String>,
}

/// Runs a calibration: reads the data, fits, writes FIT.toml and the figures.
pub fn calibrate(args: &Args) -> anyhow::Result<Outcome> {
    let rows = read_datasets(&args.data, ("--start", args.start.as_deref()))?;
    let sources = data_names(&args.data);
    let start = match &args.start {
        Some(p) if is_stdio(p) => Coefficients::from_toml_str(&read_text(p)?)
            .with_context(|| "--start <stdin>".to_string())?,
        Some(p) => Coefficients::load(p).with_context(|| format!("--start {}", p.display()))?,
        None => Coefficients::default(),
    };
    let mut fixed = Vec::new();
    for f in &args.fix {
        fixed.push(parse_fix(f)?);
    }
    if !(args.start_decades.is_finite() && args.start_decades >= 0.0) {
        bail!(
            "--start-decades {}: must be finite and >= 0",
            args.start_decades
        );
    }
    let opts = FitOptions {
        start,
        fixed,
        start_decades: args.start_decades,
        fit_rate: !args.no_rate,
        fit_theta: !args.no_theta,
        fit_instant: !args.keep_instant,
        ..Default::default()
    };
    let report = fit(&rows, &opts).with_context(|| format!("calibrating {sources}"))?;
    write_fit(&args.out, &report, &sources)?;
    let (plots, skipped) = match &args.plot {
        Some(dir) => {
            use crate::plot::figures::{DataSource, FigureContext, Sigma, dataset_figures};
            let ctx = FigureContext {
                source: DataSource::from_rows(&rows),
                sigma: Sigma::from_json(&report.to_json()),
            };
            dataset_figures(&rows, &report.coefficients, &ctx, dir)?
        }
        None => (Vec::new(), Vec::new()),
    };
    Ok(Outcome {
        report,
        plots,
        skipped,
    })
}

/// The dataset rows of `path` (`-`: standard input).
pub fn read_rows(path: &Path) -> anyhow::Result<Vec<crate::calibrate::dataset::DataRow>> {
    if is_stdio(path) {
        Ok(parse_csv(&read_text(path)?, Path::new("<stdin>"))?)
    } else {
        Ok(read_csv(path)?)
    }
}

/// The rows of every dataset in `paths`, in the order given (`-`: standard input, which at most
/// one of them and the command's `other` input may read).
pub fn read_datasets(
    paths: &[PathBuf],
    other: (&str, Option<&Path>),
) -> anyhow::Result<Vec<crate::calibrate::dataset::DataRow>> {
    let mut inputs: Vec<(&str, Option<&Path>)> =
        paths.iter().map(|d| ("DATA", Some(d.as_path()))).collect();
    inputs.push(other);
    super::stdio::one_stdin(&inputs)?;
    let mut rows = Vec::new();
    for p in paths {
        rows.extend(read_rows(p)?);
    }
    Ok(rows)
}

/// The datasets' names as FIT.toml and the messages give them ("a.csv, b.csv").
pub fn data_names(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| input_name(p))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Writes FIT.toml atomically (`-`: to standard output); `data` names the datasets it was
/// fitted to.
pub fn write_fit(out: &Path, report: &FitReport, data: &str) -> anyhow::Result<()> {
    let text = report.to_toml(data);
    if is_stdio(out) {
        print!("{text}");
        return Ok(());
    }
    if let Some(dir) = out.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    crate::util::atomic::write_atomic(out, text.as_bytes())
        .with_context(|| format!("writing {}", out.display()))
}

/// Runs `gtab calibrate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.json && is_stdio(&args.out) {
        bail!("--out - and --json both write standard output: give --out a file with --json");
    }
    let o = calibrate(&args)?;
    if is_stdio(&args.out) {
        eprint!("{}", o.report.summary());
        for p in &o.plots {
            eprintln!("figure: {}", p.display());
        }
        return Ok(());
    }
    if args.json {
        let mut j = o.report.to_json();
        j["fit_file"] = serde_json::json!(args.out.display().to_string());
        j["plots"] = serde_json::json!(
            o.plots
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
        );
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        print!("{}", o.report.summary());
        println!("fitted coefficients written to {}", args.out.display());
        for p in &o.plots {
            println!("figure: {}", p.display());
        }
        for s in &o.skipped {
            println!("figure skipped: {s}");
        }
    }
    Ok(())
}
