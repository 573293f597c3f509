//! `gtab pack` (being built: see the issue tracker).

/// Arguments of `gtab pack`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab pack`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab pack is not built yet")
}
