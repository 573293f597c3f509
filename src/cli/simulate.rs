//! `gtab simulate` (being built: see the issue tracker).

/// Arguments of `gtab simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab simulate`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab simulate is not built yet")
}
