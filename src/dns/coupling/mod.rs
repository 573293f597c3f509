//! Two-way coupling of the fluid and particle phases (paper section 2.4) and the multiscale time
//! stepping of section 2.5 and figure 2: the physics only (the coupled run that drives it is
//! [`crate::dns::run`]).
//!
//! * [`drag`]: F(alpha, Re_p) of (2.20) (Tenneti, Garg & Subramaniam 2011).
//! * [`transfer`]: trilinear interpolation to particles and its adjoint extrapolation to the mesh.
//! * [`filter`]: the Gaussian kernel G of (2.17)-(2.18), width delta_f (FWHM).
//! * [`projection`]: alpha (2.17) and F_inter (2.18) from the particles, written only in the box
//!   that the particle data and the filter reach.
//! * [`force`]: the fluid force on the particles (2.19)-(2.20) as the DEM's external force.
//! * [`region`]: the mesh cells the particles can reach in a step, where the frozen face
//!   data are built.
//! * [`balance`]: the local two-phase momentum balance that keeps the two-way drag stable.
//! * [`step`]: one coupled fluid step with particle sub-steps ([`CoupledStepper`], configured by
//!   [`CouplingParams`]).

pub mod balance;
pub mod drag;
pub mod faces;
pub mod filter;
pub mod force;
pub mod projection;
pub mod region;
pub mod step;
pub mod transfer;

pub use balance::BalanceLambda;
pub use force::{FluidSampling, MeanMode, OneWayDragAlpha};
pub use step::{CoupledStepper, CouplingError, CouplingParams};
