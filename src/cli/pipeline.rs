//! `gtab pipeline` (being built: see the issue tracker).

/// Arguments of `gtab pipeline`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab pipeline`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab pipeline is not built yet")
}
