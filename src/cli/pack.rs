//! `gtab pack`: make an aggregate by centripetal packing (paper section 2.1) and save it.

use crate::cli::progress::Bar;
use crate::dns::dem::packing::{PackParams, pack_resumable};
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `gtab pack`. The run checkpoints to `OUT.checkpoint` and resumes from it when
/// started again with the same arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Number of particles N_p (the paper: 682 for D = 10 d_p, 5484 for D = 20 d_p).
    #[arg(long)]
    pub particles: usize,
    /// Particle diameter d_p, m (the paper: 20e-6).
    #[arg(long = "particle-diameter", alias = "diameter")]
    pub diameter: f64,
    /// Particle density rho_p, kg/m^3 (the paper: 2650).
    #[arg(long = "particle-density", alias = "density")]
    pub density: f64,
    /// Hamaker constant A, J (the paper: 0.4e-20 to 300e-20).
    #[arg(long)]
    pub hamaker: f64,
    /// Seed of the random initial placement.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output aggregate file (JSON).
    #[arg(long, alias = "output")]
    pub out: PathBuf,
    /// Centripetal force over the van der Waals friction limit at a contact.
    #[arg(long)]
    pub force_factor: Option<f64>,
    /// Threads (0 = all cores; at most 4 x the cores).
    #[arg(long, default_value_t = 0, value_parser = crate::util::threads::parse_threads)]
    pub threads: usize,
    /// Print the aggregate's morphology as JSON on stdout (and hide the progress bar).
    #[arg(long)]
    pub json: bool,
}

/// Runs `gtab pack`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut params = PackParams {
        n_p: args.particles,
        d_p: args.diameter,
        rho_p: args.density,
        hamaker: args.hamaker,
        seed: args.seed,
        ..PackParams::default()
    };
    if let Some(f) = args.force_factor {
        params.centripetal_force_factor = f;
    }
    params.validate().context("gtab pack: invalid arguments")?;
    let mut bar = Bar::new(args.json, "s simulated");
    let start = std::time::Instant::now();
    // Checkpoint beside the output; an existing one with the same arguments is resumed.
    let mut ck = args.out.clone().into_os_string();
    ck.push(".checkpoint");
    let ck = PathBuf::from(ck);
    let agg = crate::util::threads::with_threads(args.threads, || {
        pack_resumable(&params, &mut bar, Some(&ck), None)
    })
    .map_err(|e| {
        if e.is_run_failure() {
            anyhow::Error::new(crate::util::RunFailure(format!("gtab pack: {e}")))
        } else {
            anyhow::Error::new(e).context("gtab pack")
        }
    })?
    .context("gtab pack: the packing stopped before its end")?;
    agg.save(&args.out)
        .with_context(|| format!("gtab pack: writing {}", args.out.display()))?;
    let summary = agg.summary.clone().context("no summary")?;
    if args.json {
        let mut v = serde_json::to_value(&summary)?;
        v["out"] = serde_json::Value::String(args.out.display().to_string());
        v["wall_seconds"] = serde_json::json!(start.elapsed().as_secs_f64());
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{} particles -> {}: R_g/d_p = {:.3}, D_f = {:.3}, solid fraction = {:.3}, D/d_p = {:.2}, clusters = {} (largest {}), max overlap = {:.2e} d_p, {:.1} s",
            summary.n_p,
            args.out.display(),
            summary.r_g_over_dp,
            summary.d_f,
            summary.solid_fraction,
            summary.aggregate_diameter_over_dp,
            summary.clusters,
            summary.largest_cluster,
            summary.max_overlap_over_dp,
            start.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
