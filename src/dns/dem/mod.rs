//! The particle phase of the Euler-Lagrange solver (paper section 2.3, eqs 2.4-2.16) and the
//! aggregates it starts from (sections 2.1 and 3.2, eqs 3.1-3.3).
//!
//! * [`particles`]: the caller-owned particle state ([`ParticleSet`]).
//! * [`params`]: [`DemParams`] (defaults = the paper).
//! * [`cohesion`]: the [`Cohesion`] choice and its laws, one file each: none, Hamaker (2.13),
//!   Gu, Ozel & Sundaresan (2.14)-(2.16) and JKR (Chen, Li & Marshall 2019).
//! * [`batch`]: the same pair force for equal spheres over blocks of pairs (vectorised).
//! * [`contact`]: the pair force: contact (2.8)-(2.10), friction (2.11), torque (2.6), cohesion.
//! * [`neighbour`]: cell lists and the half pair list, and the brute-force reference.
//! * [`solver`]: [`DemSolver`], the RK2 sub-stepper with its step bounds (section 2.5).
//! * [`team`]: the thread team that steps large sets together (spinning barriers).
//! * [`morphology`]: gyration radius (3.1), fractal dimension (3.2)-(3.3), clusters.
//! * [`packing`]: centripetal packing of an aggregate (section 2.1), its JSON and xyz files.

pub mod batch;
pub mod cohesion;
pub mod contact;
pub mod morphology;
pub mod neighbour;
pub mod packing;
pub mod params;
pub mod particles;
pub mod solver;
pub mod team;

pub use cohesion::Cohesion;
pub use neighbour::Domain;
pub use params::{DemError, DemParams};
pub use particles::ParticleSet;
pub use solver::{DemSolver, ExternalForce, NoExternalForce, SubstepReport};
