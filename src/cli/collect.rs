//! `gtab collect DIR`: gathers the result.json of every case of a sweep folder (run here or by a
//! Slurm array) into DIR/dataset.csv.

use crate::calibrate::sweep::{collect, collect_appendix_a, open};
use crate::util::RunFailure;
use std::path::PathBuf;

/// Arguments of `gtab collect`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The sweep folder (as given to `gtab sweep --out`).
    pub dir: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
}

/// Runs `gtab collect`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (campaign, cases) = open(&args.dir)?;
    let c = collect(&args.dir, &cases)?;
    let dataset = args.dir.join("dataset.csv");
    let appendix = if campaign.appendix_a {
        Some(collect_appendix_a(&args.dir, &cases)?)
    } else {
        None
    };
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "rows": c.rows.len(),
                "pending": c.pending,
                "broken": c.broken.iter().map(|(n, w)| serde_json::json!({"case": n, "reason": w})).collect::<Vec<_>>(),
                "dataset": dataset.display().to_string(),
                "appendix_a": appendix.as_ref().map(|(n, broken)| serde_json::json!({
                    "rows": n,
                    "file": args.dir.join("appendix_a.csv").display().to_string(),
                    "broken": broken.iter().map(|(c, w)| serde_json::json!({"case": c, "reason": w})).collect::<Vec<_>>(),
                })),
            })
        );
    } else {
        println!(
            "{} of {} cases finished; {} pending, {} unreadable; dataset: {}",
            c.rows.len(),
            cases.len(),
            c.pending.len(),
            c.broken.len(),
            dataset.display()
        );
        for (n, why) in &c.broken {
            eprintln!("case {n}: {why}");
        }
        if let Some((n, broken)) = &appendix {
            println!(
                "appendix-A dataset: {n} rows in {}",
                args.dir.join("appendix_a.csv").display()
            );
            for (c, why) in broken {
                eprintln!("case {c}: not in appendix_a.csv: {why}");
            }
        }
    }
    if c.rows.is_empty() {
        return Err(RunFailure(format!("{}: no case has a result yet", args.dir.display())).into());
    }
    Ok(())
}
