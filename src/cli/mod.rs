//! The subcommands of the `gtab` program, one file each, and what they share.

pub mod bench;
pub mod bench_coupled;
pub mod bench_dem;
pub mod bench_fluid;
pub mod calibrate;
pub mod collect;
pub mod export;
pub mod pack;
pub mod pipeline;
pub mod plot;
pub mod predict;
pub mod progress;
pub mod sensitivity;
pub mod simulate;
pub mod stdio;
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

/// The longest line of an error message: a value echoed from the input (a 100 MB line of a
/// file) is cut, saying how much was cut.
pub const MAX_MESSAGE_LINE: usize = 1000;

/// The text of an error and its causes, each message once: a cause whose message its context
/// already holds (`X: msg` over `msg`) is not repeated, and every line is cut at
/// [`MAX_MESSAGE_LINE`] bytes.
pub fn error_text(err: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in err.chain() {
        let msg = cause.to_string();
        if text.contains(&msg) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&msg);
    }
    text.lines()
        .map(|l| crate::model::error::clip(l, MAX_MESSAGE_LINE).into_owned())
        .collect::<Vec<_>>()
        .join("\n")
}
