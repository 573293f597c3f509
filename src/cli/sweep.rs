//! `gtab sweep CAMPAIGN.toml --out DIR [--jobs N] [--emit slurm]`: runs the cases of a campaign
//! here (in parallel, resuming), or writes them as a Slurm job array (see
//! [`crate::calibrate::sweep`] and [`crate::calibrate::slurm`]).

use crate::calibrate::campaign::Campaign;
use crate::calibrate::slurm::{SlurmOptions, render_script};
use crate::calibrate::sweep::{
    LocalOptions, SweepReport, parse_case_selection, prepare, run_local,
};
use crate::calibrate::synthetic::SyntheticCase;
use crate::cli::progress::Bar;
use crate::util::RunFailure;
use anyhow::{Context, bail};
use std::path::{Path, PathBuf};

/// Where the cases go instead of running here.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Emit {
    /// A Slurm job-array script DIR/sweep.sbatch (one case per array task).
    Slurm,
}

/// Arguments of `gtab sweep`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The campaign file (TOML); `-` reads it from standard input (it is saved as
    /// DIR/campaign.toml either way).
    #[arg(required_unless_present = "model_case")]
    pub campaign: Option<PathBuf>,
    /// The sweep folder (cases, results, dataset.csv).
    #[arg(long, alias = "output", value_name = "DIR")]
    pub out: PathBuf,
    /// Cases run at once on this machine.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Threads per case (RAYON_NUM_THREADS; 0 = cores / jobs; at most 4 x the cores).
    #[arg(long, default_value_t = 0, value_parser = crate::util::threads::parse_threads)]
    pub threads_per_case: usize,
    /// Only these cases, by index into the campaign's `[[cases]]` (the case folders' NNNN_
    /// prefix): a list of indices and inclusive ranges such as `0,4-8`. Locally the others are
    /// left as they are (finished ones still join DIR/dataset.csv); with --emit slurm the array
    /// has only these tasks.
    #[arg(long, value_name = "LIST")]
    pub cases: Option<String>,
    /// Write a scheduler script instead of running.
    #[arg(long, value_enum)]
    pub emit: Option<Emit>,
    /// Slurm partition (with --emit slurm).
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm time limit per task, HH:MM:SS (with --emit slurm).
    #[arg(long, default_value = "02:00:00")]
    pub time_limit: String,
    /// Slurm CPUs per task (with --emit slurm).
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: usize,
    /// At most this many array tasks at once (with --emit slurm; 0 = no limit).
    #[arg(long, default_value_t = 0)]
    pub max_concurrent: usize,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
    /// Internal (the `runner = "model"` per-case command): evaluate one model case file and
    /// write DIR/result.json.
    #[arg(long, value_name = "CASE.toml", hide = true)]
    pub model_case: Option<PathBuf>,
}

/// Runs a campaign on this machine (after writing its folder), with a progress bar.
pub fn sweep_local(
    campaign_path: &Path,
    out: &Path,
    jobs: usize,
    threads_per_case: usize,
    selection: Option<&str>,
    quiet: bool,
) -> anyhow::Result<SweepReport> {
    let text = super::stdio::read_text(campaign_path)?;
    sweep_local_text(
        &text,
        campaign_path,
        out,
        jobs,
        threads_per_case,
        selection,
        quiet,
    )
}

/// The `--cases` selection against the campaign's cases (None = all).
fn selection(text: Option<&str>, n: usize) -> anyhow::Result<Option<Vec<usize>>> {
    text.map(|t| parse_case_selection(t, n).map_err(anyhow::Error::msg))
        .transpose()
}

/// As [`sweep_local`], with the campaign's text given (`path` names it in errors).
pub fn sweep_local_text(
    text: &str,
    path: &Path,
    out: &Path,
    jobs: usize,
    threads_per_case: usize,
    selection_text: Option<&str>,
    quiet: bool,
) -> anyhow::Result<SweepReport> {
    if jobs == 0 {
        bail!("--jobs 0: must be at least 1");
    }
    let campaign = Campaign::from_toml_str(text, path)?;
    std::fs::create_dir_all(out).with_context(|| format!("{}", out.display()))?;
    let _lock = crate::util::lock::DirLock::acquire(out).map_err(anyhow::Error::msg)?;
    let cases = prepare(text, &campaign, out)?;
    let cases_selected = selection(selection_text, cases.len())?;
    let exe = std::env::current_exe().context("locating the gtab executable")?;
    let mut bar = Bar::new(quiet, "cases");
    let report = run_local(
        &campaign,
        &cases,
        out,
        &LocalOptions {
            jobs,
            exe,
            threads_per_case,
            cases: cases_selected,
        },
        &mut bar,
    )?;
    Ok(report)
}

fn model_case(case: &Path, out: &Path) -> anyhow::Result<()> {
    let c = SyntheticCase::load(case).map_err(anyhow::Error::msg)?;
    let j = c
        .result_json()
        .map_err(|e| anyhow::anyhow!("{}: {e}", case.display()))?;
    std::fs::create_dir_all(out).with_context(|| format!("{}", out.display()))?;
    let path = out.join("result.json");
    crate::util::atomic::write_atomic(&path, serde_json::to_string_pretty(&j)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs `gtab sweep`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(case) = &args.model_case {
        return model_case(case, &args.out);
    }
    let Some(cpath) = &args.campaign else {
        bail!("give a CAMPAIGN.toml");
    };
    if args.emit == Some(Emit::Slurm) {
        let text = super::stdio::read_text(cpath)?;
        let campaign = Campaign::from_toml_str(&text, cpath)?;
        std::fs::create_dir_all(&args.out).with_context(|| format!("{}", args.out.display()))?;
        let _lock = crate::util::lock::DirLock::acquire(&args.out).map_err(anyhow::Error::msg)?;
        let out = args
            .out
            .canonicalize()
            .with_context(|| format!("{}", args.out.display()))?;
        let cases = prepare(&text, &campaign, &out)?;
        let exe = std::env::current_exe().context("locating the gtab executable")?;
        let opts = SlurmOptions {
            partition: args.partition.clone(),
            time_limit: args.time_limit.clone(),
            cpus_per_task: args.cpus_per_task.max(1),
            max_concurrent: args.max_concurrent,
            cases: selection(args.cases.as_deref(), cases.len())?,
        };
        let script = render_script(&campaign, &cases, &out, &exe, &opts);
        let n_tasks = opts.cases.as_ref().map_or(cases.len(), Vec::len);
        let path = out.join("sweep.sbatch");
        crate::util::atomic::write_atomic(&path, script.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        if args.json {
            println!(
                "{}",
                serde_json::json!({"script": path.display().to_string(), "n_cases": cases.len(), "n_tasks": n_tasks})
            );
        } else {
            println!("wrote {} ({n_tasks} array tasks)", path.display());
            println!("submit: sbatch {}", path.display());
            println!("then:   gtab collect {}", out.display());
        }
        return Ok(());
    }
    let report = sweep_local(
        cpath,
        &args.out,
        args.jobs,
        args.threads_per_case,
        args.cases.as_deref(),
        args.json,
    )?;
    let dataset = args.out.join("dataset.csv");
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "skipped": report.skipped,
                "ran": report.ran,
                "failed": report.failed.iter().map(|(n, w)| serde_json::json!({"case": n, "reason": w})).collect::<Vec<_>>(),
                "rows": report.rows,
                "dataset": dataset.display().to_string(),
            })
        );
    } else {
        println!(
            "{} cases run, {} already finished (skipped), {} failed; {} rows in {}",
            report.ran.len(),
            report.skipped.len(),
            report.failed.len(),
            report.rows,
            dataset.display()
        );
        for (n, why) in &report.failed {
            eprintln!("case {n} failed: {why}");
        }
    }
    if !report.failed.is_empty() {
        return Err(RunFailure(format!(
            "{} of {} cases failed (see DIR/cases/<case>/log.txt); rerun the same command to retry them",
            report.failed.len(),
            report.failed.len() + report.ran.len() + report.skipped.len()
        ))
        .into());
    }
    Ok(())
}
