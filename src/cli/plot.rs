//! `gtab plot` (being built: see the issue tracker).

/// Arguments of `gtab plot`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab plot`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab plot is not built yet")
}
