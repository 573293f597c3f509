//! # gtab: breakup of cohesive particle aggregates in turbulence
//!
//! The system of Yao & Capecelatro, "Deagglomeration of cohesive particles by turbulence",
//! J. Fluid Mech. 911 A10 (2021), in three parts:
//!
//! * [`model`]: the G-TAB reduced-order model (paper section 4) that a host CFD code calls per
//!   cell or per parcel. It depends on nothing else in this crate; with
//!   `default-features = false` the crate builds only the model and its C ABI ([`capi`]).
//! * `dns` (feature `dns`): the Euler-Lagrange DEM-fluid solver of paper section 2.
//! * `calibrate` and `plot` (features `calibrate`, `plot`): fitting the model's coefficients to
//!   DNS data, running campaigns, and figures.
//!
//! All quantities are SI.

pub mod capi;
pub mod model;
pub mod util;

#[cfg(feature = "dns")]
pub mod dns;

#[cfg(feature = "calibrate")]
pub mod calibrate;

#[cfg(feature = "plot")]
pub mod plot;

#[cfg(feature = "cli")]
pub mod cli;

/// The crate version, as reported by `gtab --version` and `gtab_version()`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
