//! `gtab bench fluid|dem`: user-facing speed measurements of the solver's kernels.

use clap::Subcommand;

/// Arguments of `gtab bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Subcommand, Debug)]
enum What {
    /// One full fluid step (advection, viscous stress, forcing, FFT projection).
    Fluid(super::bench_fluid::Args),
    /// Particle sub-steps of a packed aggregate (contacts, friction, cohesion).
    Dem(super::bench_dem::Args),
}

/// Runs `gtab bench`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.what {
        What::Fluid(a) => super::bench_fluid::run(a),
        What::Dem(a) => super::bench_dem::run(a),
    }
}
