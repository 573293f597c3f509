//! Two-way coupling of the fluid and particle phases (paper section 2.4), the multiscale time
//! stepping of section 2.5 and figure 2, and the coupled deagglomeration run with its diagnostics
//! (section 3).
//!
//! * [`drag`]: F(alpha, Re_p) of (2.20) (Tenneti, Garg & Subramaniam 2011).
//! * [`transfer`]: trilinear interpolation to particles and its adjoint extrapolation to the mesh.
//! * [`filter`]: the Gaussian kernel G of (2.17)-(2.18), width delta_f (FWHM).

pub mod case;
pub mod diagnostics;
pub mod drag;
pub mod filter;
pub mod force;
pub mod outcome;
pub mod output;
pub mod projection;
pub mod run;
pub mod step;
pub mod transfer;

pub use case::Case;
pub use run::{CoupledState, RunOptions, run};
pub use step::{CoupledStepper, CouplingError};
