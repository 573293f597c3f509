//! The Euler-Lagrange DEM-fluid solver of paper section 2 (feature `dns`).
//!
//! Laid out as the paper's algorithm reads: [`fluid`] (grid, fields, fluid step, projection,
//! forcing, statistics), [`dem`] (particles, contacts, cohesion, neighbour lists, sub-steps,
//! packing, morphology), [`coupling`] (interpolation, drag, projection to the mesh, the coupled
//! step) and [`run`] (the case file, set-up, the protocol loop, diagnostics, checkpoints and
//! outputs of a coupled run).

pub mod coupling;
pub mod dem;
pub mod export;
pub mod fluid;
pub mod run;
