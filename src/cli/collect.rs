//! `gtab collect` (being built: see the issue tracker).

/// Arguments of `gtab collect`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab collect`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab collect is not built yet")
}
