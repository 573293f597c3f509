//! `gtab bench fluid|dem|coupled`: user-facing speed measurements of the solver's kernels.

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
    /// A two-way coupled run of the built-in aggregate: seconds per tau_f held, released
    /// before breakup and after it, split fluid / coupling / particles.
    Coupled(super::bench_coupled::Args),
}

/// Runs `gtab bench`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.what {
        What::Fluid(a) => super::bench_fluid::run(a),
        What::Dem(a) => super::bench_dem::run(a),
        What::Coupled(a) => super::bench_coupled::run(a),
    }
}
