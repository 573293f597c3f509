//! `gtab pipeline [--campaign FILE] --out DIR [--jobs N] [--json]`: the end-to-end main job:
//! a small DNS sweep (`gtab simulate` per case, resumable), the calibration of
//! the G-TAB coefficients on its dataset, and the figures; prints the fitted coefficients with
//! their uncertainties and the paths of the figures.
//!
//! Without `--campaign` it runs the embedded default campaign
//! (calibration/campaigns/default.toml), sized to finish in about ten minutes on two cores.
//! Layout: DIR/sweep (cases and dataset.csv), DIR/fit.toml, DIR/figures.

use crate::calibrate::dataset::read_csv;
use crate::cli::calibrate::{Args as CalArgs, calibrate};
use crate::cli::sweep::sweep_local_text;
use crate::plot::chart::render_panels;
use crate::plot::figures;
use crate::util::RunFailure;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// The embedded default campaign.
pub const DEFAULT_CAMPAIGN: &str = include_str!("../../calibration/campaigns/default.toml");

/// Arguments of `gtab pipeline`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Campaign file (default: the embedded small DNS campaign).
    #[arg(long, value_name = "FILE")]
    pub campaign: Option<PathBuf>,
    /// Output folder.
    #[arg(
        long,
        alias = "output",
        value_name = "DIR",
        default_value = "gtab-pipeline"
    )]
    pub out: PathBuf,
    /// Cases run at once.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Print one JSON object at the end instead of the tables.
    #[arg(long)]
    pub json: bool,
}

fn histories(sweep: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(sweep.join("cases"))
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path().join("timeseries.csv"))
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Runs `gtab pipeline`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let (text, cpath) = match &args.campaign {
        Some(p) => (
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
            p.clone(),
        ),
        None => (
            DEFAULT_CAMPAIGN.to_string(),
            PathBuf::from("<embedded default campaign>"),
        ),
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("{}", args.out.display()))?;
    let sweep_dir = args.out.join("sweep");
    if !args.json {
        eprintln!(
            "[1/3] sweep: {} -> {}",
            cpath.display(),
            sweep_dir.display()
        );
    }
    let sweep = sweep_local_text(&text, &cpath, &sweep_dir, args.jobs, 0, None, args.json)?;
    let dataset = sweep_dir.join("dataset.csv");
    if sweep.rows == 0 {
        return Err(RunFailure(format!(
            "no case of the campaign finished ({} failed; see {}/cases/*/log.txt)",
            sweep.failed.len(),
            sweep_dir.display()
        ))
        .into());
    }
    let fig_dir = args.out.join("figures");
    let fit_file = args.out.join("fit.toml");
    if !args.json {
        eprintln!(
            "[2/3] calibration on {} cases ({} run now, {} resumed as finished, {} failed)",
            sweep.rows,
            sweep.ran.len(),
            sweep.skipped.len(),
            sweep.failed.len()
        );
    }
    let cal = calibrate(&CalArgs {
        data: vec![dataset.clone()],
        fix: Vec::new(),
        start: None,
        out: fit_file.clone(),
        json: args.json,
        plot: Some(fig_dir.clone()),
        start_decades: 1.0,
        no_rate: false,
        no_theta: false,
        keep_instant: false,
    })?;
    if !args.json {
        eprintln!("[3/3] figures in {}", fig_dir.display());
    }
    let mut plots = cal.plots.clone();
    let runs: Vec<_> = histories(&sweep_dir)
        .iter()
        .filter_map(|p| figures::read_history(p).ok())
        .collect();
    if !runs.is_empty() {
        let (a, b) = figures::history(&runs);
        for (charts, name) in [(a, "history_n_c"), (b, "history_r_g")] {
            if let Ok((png, svg)) = render_panels(&charts, &fig_dir.join(name)) {
                plots.push(png);
                plots.push(svg);
            }
        }
    }
    // The dataset is re-read only to count outcomes for the summary line.
    let rows = read_csv(&dataset)?;
    let wall = t0.elapsed().as_secs_f64();
    if args.json {
        let mut j = cal.report.to_json();
        j["fit_file"] = serde_json::json!(fit_file.display().to_string());
        j["dataset"] = serde_json::json!(dataset.display().to_string());
        j["plots"] = serde_json::json!(
            plots
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
        );
        j["failed_cases"] = serde_json::json!(
            sweep
                .failed
                .iter()
                .map(|(n, _)| n.clone())
                .collect::<Vec<_>>()
        );
        j["wall_seconds"] = serde_json::json!(wall);
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        print!("{}", cal.report.summary());
        println!("dataset: {} ({} cases)", dataset.display(), rows.len());
        println!("fitted coefficients: {}", fit_file.display());
        for p in &plots {
            println!("figure: {}", p.display());
        }
        for s in &cal.skipped {
            println!("figure skipped: {s}");
        }
        println!("wall time: {wall:.1} s");
    }
    if !sweep.failed.is_empty() {
        return Err(RunFailure(format!(
            "{} cases failed (calibrated on the {} that finished); rerun to retry them",
            sweep.failed.len(),
            sweep.rows
        ))
        .into());
    }
    Ok(())
}
