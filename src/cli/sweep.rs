//! `gtab sweep` (being built: see the issue tracker).

/// Arguments of `gtab sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab sweep`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab sweep is not built yet")
}
