//! The subcommands of the `gtab` program, one file each, and what they share.

pub mod bench;
pub mod bench_dem;
pub mod bench_fluid;
pub mod calibrate;
pub mod collect;
pub mod pack;
pub mod pipeline;
pub mod plot;
pub mod predict;
pub mod progress;
pub mod sensitivity;
pub mod simulate;
pub mod sweep;
pub mod turbulence;

/// Exit code for an error: 1 for a run that failed after its input was accepted
/// ([`crate::util::RunFailure`]), 2 for everything else (bad input, bad usage).
pub fn exit_code(err: &anyhow::Error) -> i32 {
    if err
        .chain()
        .any(|c| c.downcast_ref::<crate::util::RunFailure>().is_some())
    {
        1
    } else {
        2
    }
}
