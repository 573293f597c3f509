//! `gtab bench_fluid` (being built: see the issue tracker).

/// Arguments of `gtab bench_fluid`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab bench_fluid`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab bench_fluid is not built yet")
}
