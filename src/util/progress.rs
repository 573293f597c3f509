//! Progress reporting from long library work (spin-up, packing, coupled runs, sweeps) without
//! tying the library to a terminal: the library calls a [`Progress`]; the CLI implements it with
//! an indicatif bar on a terminal and plain log lines elsewhere (Slurm, nohup).

/// Receives progress from long work. Every method has a do-nothing default.
pub trait Progress {
    /// Sets the total amount of work (in the caller's units: steps, seconds of simulated time...).
    fn set_total(&mut self, _total: f64) {}
    /// Starts a phase of the work named `name` (e.g. "hold", "released") of length `total` in
    /// `unit`s; later [`Progress::update`]s count within it.
    fn phase(&mut self, _name: &str, total: f64, _unit: &str) {
        self.set_total(total);
    }
    /// Reports the work done so far and a short status message.
    fn update(&mut self, _done: f64, _message: &str) {}
    /// Reports the number of time steps taken so far (for a step rate).
    fn steps(&mut self, _steps: u64) {}
    /// The work is finished.
    fn finish(&mut self) {}
}

/// A [`Progress`] that reports nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoProgress;

impl Progress for NoProgress {}
