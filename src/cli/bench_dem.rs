//! `gtab bench_dem` (being built: see the issue tracker).

/// Arguments of `gtab bench_dem`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab bench_dem`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab bench_dem is not built yet")
}
