//! `gtab simulate [CASE.toml] --out DIR [--restart] [--threads T] [--json]`: a coupled
//! Euler-Lagrange deagglomeration run (see `dns::coupling::run`). Without a case file it runs
//! the embedded default small case (32^3, D = 10 d_p, delayed breakup).

use crate::dns::coupling::{Case, CouplingError, RunOptions};
use crate::util::RunFailure;
use std::path::PathBuf;

/// Arguments of `gtab simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The case file (TOML); omitted = the embedded default small case.
    pub case: Option<PathBuf>,
    /// Output folder (timeseries.csv, result.json, VTK files, checkpoints).
    #[arg(long, default_value = "simulate-out")]
    pub out: PathBuf,
    /// Continue from the last checkpoint in --out (a finished run whose case now has a later
    /// protocol.end_tau_f goes on to it).
    #[arg(long)]
    pub restart: bool,
    /// Worker threads (0 = auto: one on grids of 32^3 or less, where spreading the work costs
    /// more than it saves, all cores otherwise).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Print result.json on stdout and no progress bar.
    #[arg(long)]
    pub json: bool,
    /// Print the embedded default case file and exit.
    #[arg(long)]
    pub print_default_case: bool,
}

/// With `--threads 0`, cases on grids up to this many cells per side run on one thread.
pub const SERIAL_GRID_MAX: usize = 32;

fn wrap(e: CouplingError) -> anyhow::Error {
    if e.is_run_failure() {
        anyhow::Error::new(RunFailure(e.to_string()))
    } else {
        anyhow::Error::new(e)
    }
}

/// Runs `gtab simulate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.print_default_case {
        print!("{}", crate::dns::coupling::case::DEFAULT_CASE);
        return Ok(());
    }
    let case = match &args.case {
        Some(p) => Case::load(p)?,
        None => Case::default_small(),
    };
    let opts = RunOptions {
        out: args.out.clone(),
        restart: args.restart,
        max_steps: None,
    };
    let mut bar = super::progress::Bar::new(args.json, "tau_f");
    // The default case (32^3, 682 particles) ran 35 s on two threads and 26 s on one: rayon's
    // dispatch per fluid step and per particle sub-step outweighs the work it spreads.
    let threads = match args.threads {
        0 if case.grid() <= SERIAL_GRID_MAX => 1,
        t => t,
    };
    let result = crate::util::threads::with_threads(threads, || {
        crate::dns::coupling::run(&case, &opts, &mut bar)
    })
    .map_err(wrap)?
    .ok_or_else(|| anyhow::anyhow!("run stopped before its end"))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&result)?);
    } else {
        eprintln!(
            "outcome {}, t_br/tau_f = {}, breakup rate {:.4e} 1/s ({:.3} per tau_p), Ad_eta = {:.3}, {:.1} s; results in {}",
            result.outcome,
            result
                .t_br_over_tau_f
                .map_or("none".into(), |t| format!("{t:.2}")),
            result.breakup_rate,
            result.breakup_rate_tau_p,
            result.ad_eta,
            result.wall_seconds,
            args.out.display()
        );
    }
    Ok(())
}
