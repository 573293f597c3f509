//! The coupled deagglomeration run (sections 2.1 and 3): the case file, set-up, the protocol
//! loop of hold, release and end, diagnostics every fluid step, the outcome, the outputs and
//! checkpoints. The coupling physics it drives is [`crate::dns::coupling`].
//!
//! Protocol:
//! 1. The flow: a saved turbulence field (`turbulence.field`) or a seeded random solenoidal field
//!    with the estimated stationary energy (forcing (2.3) towards the target Re_lambda).
//! 2. The aggregate: loaded (`aggregate.file`) or made by centripetal packing (`dem::packing`),
//!    its centre of mass placed at the box centre, all particles held.
//! 3. Hold: the two-way coupled flow evolves around the fixed aggregate for `hold_eddy_times`
//!    large-eddy times k/epsilon (measured as it goes; `hold_eddy_times_from_field` from a saved
//!    field); with `release = "surface_stress"` the hold goes on until the surface stress is within
//!    `release_tolerance` of the domain stress 3 rho u_rms^2 (section 3.2), at most
//!    `release_max_eddy_times` more.
//! 4. Release (t = 0): the Hamaker constant is fixed (from Ad with the u_rms measured now, if Ad
//!    is given), the particles are freed, N_c0 is measured.
//! 5. Run until t = `end_tau_f` tau_f (tau_f at release) or N_c <= `stop_fraction` N_c0.
//!
//! * [`case`]: the case file ([`Case`]), its tables and defaults; [`validate`]: its one
//!   validation pass.
//! * [`setup`]: fluid, particle and coupling parameters of a case, the aggregate, the initial
//!   state.
//! * [`protocol`]: the loop ([`run`]) and its rules (hold, release, end, restart).
//! * [`state`]: what a run carries from step to step ([`CoupledState`]).
//! * [`checkpoint`]: the checkpoint format (version, checksums) and its reader
//!   ([`checkpoint::read_checkpoint`]).
//! * [`diagnostics`]: V_c, N_c, R_g, D_f, surface stress, clusters (section 3.2).
//! * [`outcome`]: t_br, breakup rate, outcome class.
//! * [`output`]: result.json, timeseries.csv, VTK frames; [`vtk`]: the VTK XML writer.

pub mod case;
pub mod checkpoint;
pub mod diagnostics;
pub mod outcome;
pub mod output;
pub mod protocol;
pub mod setup;
pub mod state;
pub mod validate;
pub mod vtk;

pub use case::Case;
pub use checkpoint::{CHECKPOINT_VERSION, read_checkpoint};
pub use output::{PVD_NAME, RunResult, result_of};
pub use protocol::{RunOptions, run};
pub use setup::{
    coupling_params, fluid_params, initial_state, load_aggregate, make_aggregate, particle_params,
    release_hamaker,
};
pub use state::{CoupledState, MeasureUsed, Phase, RunRecord};

/// The error of a file of the run (`path`: `e`).
fn io_err(
    path: &std::path::Path,
    e: impl std::fmt::Display,
) -> crate::dns::coupling::CouplingError {
    crate::dns::coupling::CouplingError::Io {
        path: path.display().to_string(),
        msg: e.to_string(),
    }
}
