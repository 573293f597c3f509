//! `gtab collect DIR`: gathers the result.json of every case of a sweep folder (run here or by a
//! Slurm array) into DIR/dataset.csv, and for an appendix-A campaign DIR/appendix_a.csv, where
//! `--merge` keeps the rows of an earlier file for cases run elsewhere or whose outputs are gone.

use crate::calibrate::sweep::{collect, collect_appendix_a, open, read_appendix_rows};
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
    /// An earlier appendix_a.csv of this campaign (e.g. calibration/datasets/appendix_a.csv):
    /// its row of a case with no result in DIR is kept in DIR/appendix_a.csv; a result in DIR
    /// replaces the case's earlier row. Only for appendix-A campaigns.
    #[arg(long, value_name = "CSV")]
    pub merge: Option<PathBuf>,
}

/// Runs `gtab collect`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (campaign, cases) = open(&args.dir)?;
    // the file to merge is checked before anything is written
    let keep = match &args.merge {
        Some(path) if !campaign.appendix_a => anyhow::bail!(
            "--merge {}: the campaign in {} is not an appendix-A campaign (`appendix_a = \
             true`), so it writes no appendix_a.csv to merge into",
            path.display(),
            args.dir.display()
        ),
        Some(path) => read_appendix_rows(path, &cases)?,
        None => Vec::new(),
    };
    let c = collect(&args.dir, &cases)?;
    let dataset = args.dir.join("dataset.csv");
    let appendix = if campaign.appendix_a {
        Some(collect_appendix_a(&args.dir, &cases, &keep)?)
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
                "appendix_a": appendix.as_ref().map(|a| serde_json::json!({
                    "rows": a.rows,
                    "kept": a.kept,
                    "file": args.dir.join("appendix_a.csv").display().to_string(),
                    "broken": a.broken.iter().map(|(c, w)| serde_json::json!({"case": c, "reason": w})).collect::<Vec<_>>(),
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
        if let Some(a) = &appendix {
            println!(
                "appendix-A dataset: {} rows in {}{}",
                a.rows,
                args.dir.join("appendix_a.csv").display(),
                match &args.merge {
                    Some(p) => format!(" ({} kept from {})", a.kept, p.display()),
                    None => String::new(),
                }
            );
            for (c, why) in &a.broken {
                eprintln!("case {c}: not in appendix_a.csv: {why}");
            }
        }
    }
    if c.rows.is_empty() && appendix.as_ref().is_none_or(|a| a.rows == 0) {
        return Err(RunFailure(format!("{}: no case has a result yet", args.dir.display())).into());
    }
    Ok(())
}
