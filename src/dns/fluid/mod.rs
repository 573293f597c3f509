//! The gas phase of paper section 2.2: the volume-filtered incompressible equations (2.1)-(2.2)
//! with the modified linear forcing (2.3), in a triply periodic cube.
//!
//! * [`grid`]: the staggered MAC grid and its indexing.
//! * [`state`]: the [`FluidState`] the caller owns, and its checkpoint file.
//! * [`params`]: [`FluidParams`] with the paper's values as defaults.
//! * `momentum` (private): the fused convection and viscous-stress kernel.
//! * [`pressure`]: the exact FFT Poisson solve of the projection.
//! * [`forcing`]: the controller of Q_t.
//! * [`solver`]: [`FluidSolver`], one time step (AB2 + projection; see its docs).
//! * [`stats`]: [`FlowStats`] and the energy spectrum.
//! * [`init`]: initial fields; [`spinup`]: spin-up of forced turbulence with checkpoints.
//! * [`fft`]: the reusable 3-D real FFT [`Fft3`].

pub mod fft;
pub mod forcing;
pub mod grid;
pub mod init;
mod momentum;
pub mod params;
mod predictor;
pub mod pressure;
mod projection;
pub(crate) mod reduce;
pub mod solver;
pub mod spinup;
pub mod state;
pub mod stats;
pub mod stress;

pub use fft::Fft3;
pub use grid::Grid;
pub use init::{InitialSpectrum, random_solenoidal, taylor_green};
pub use params::{CflMeasure, FluidParams, ForcingParams, ForcingTarget};
pub use solver::{
    CouplingSource, FlowSpeeds, FluidSolver, InterphaseScheme, PhaseTimes, StepReport,
};
pub use spinup::{Preset, SpinUpOptions, SpinUpReport, spin_up};
pub use state::{FluidState, ForcingState};
pub use stats::FlowStats;
pub use stress::StressKernel;

/// Errors of the fluid solver.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FluidError {
    /// A parameter outside its range.
    #[error("invalid {name} = {value}: allowed {allowed}")]
    Invalid {
        /// Field name.
        name: String,
        /// Offending value.
        value: f64,
        /// Allowed range.
        allowed: String,
    },
    /// Arrays of the wrong size or a grid mismatch.
    #[error("shape mismatch: {0}")]
    Shape(String),
    /// A checkpoint that cannot be written or read.
    #[error("checkpoint {path}: {msg}")]
    Checkpoint {
        /// File.
        path: String,
        /// Reason.
        msg: String,
    },
    /// The run produced a non-finite value (a failure of the run, not of its input).
    #[error("fluid solver diverged: {0}")]
    Diverged(String),
}

impl FluidError {
    pub(crate) fn invalid(name: &str, value: f64, allowed: &str) -> Self {
        FluidError::Invalid {
            name: name.to_string(),
            value,
            allowed: allowed.to_string(),
        }
    }

    pub(crate) fn invalid_at(name: &str, index: usize, value: f64, allowed: &str) -> Self {
        FluidError::Invalid {
            name: format!("{name}[{index}]"),
            value,
            allowed: allowed.to_string(),
        }
    }

    /// True for a failure of the run (exit code 1), false for bad input (exit code 2).
    pub fn is_run_failure(&self) -> bool {
        matches!(self, FluidError::Diverged(_))
    }
}
