//! `gtab predict` (being built: see the issue tracker).

/// Arguments of `gtab predict`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab predict`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab predict is not built yet")
}
