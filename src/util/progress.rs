//! Progress reporting from long library work (spin-up, packing, coupled runs, sweeps) without
//! tying the library to a terminal: the library calls a [`Progress`]; the CLI implements it with
//! an indicatif bar (hidden with `--json` or off a terminal).

/// Receives progress from long work. Every method has a do-nothing default.
pub trait Progress {
    /// Sets the total amount of work (in the caller's units: steps, seconds of simulated time...).
    fn set_total(&mut self, _total: f64) {}
    /// Reports the work done so far and a short status message.
    fn update(&mut self, _done: f64, _message: &str) {}
    /// The work is finished.
    fn finish(&mut self) {}
}

/// A [`Progress`] that reports nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoProgress;

impl Progress for NoProgress {}
