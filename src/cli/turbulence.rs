//! `gtab turbulence` (being built: see the issue tracker).

/// Arguments of `gtab turbulence`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab turbulence`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab turbulence is not built yet")
}
