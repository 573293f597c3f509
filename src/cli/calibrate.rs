//! `gtab calibrate` (being built: see the issue tracker).

/// Arguments of `gtab calibrate`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `gtab calibrate`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("gtab calibrate is not built yet")
}
