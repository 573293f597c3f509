//! # The G-TAB model (paper section 4)
//!
//! A granular Taylor-analogy-breakup model: from local turbulence (u_rms and eta, or RANS k and
//! epsilon, or Re_lambda and eta) and material data it gives the breakup regime, the time to
//! breakup t_br and the breakup rate of a dense cohesive aggregate. It depends on nothing else
//! in this crate, so a host CFD code can build it alone (`default-features = false`).
//!
//! ```
//! use gtab::model::*;
//! let turb = Turbulence::from_urms_eta(2.4, 25e-6, 1.5e-5).unwrap();
//! let case = paper_case(20.0, 8e-19, turb).unwrap();
//! let p = predict(&case, &Coefficients::default());
//! assert_eq!(p.regime, Regime::Delayed);
//! assert!(p.t_br.unwrap() > 0.0);
//! ```
//!
//! * [`inputs`]: validated [`Case`] (particles, aggregate, fluid, turbulence, closure options).
//! * [`groups`]: gamma, Ad, Ad_eta, Re_D, Re_lambda, tau_p, tau_f, Tabor number.
//! * [`closures`]: granular temperature (4.6), solids pressure, Bond number, solids viscosity
//!   (4.5), the Hamaker force (2.13).
//! * [`response`]: the oscillator (4.8) solved exactly in all damping classes, (4.9)-(4.14).
//! * [`predict()`]: one full prediction; [`batch`]: many cells in parallel.
//! * [`rate`]: breakup rate (4.15) and N_c(t).
//! * [`parcel`]: exact time marching of a parcel in changing turbulence.
//! * [`coefficients`]: C_F, C_k, C_d, C_b, C_Theta and the thresholds, as TOML.

pub mod batch;
pub mod case_file;
pub mod closures;
pub mod coefficients;
pub mod error;
pub mod groups;
pub mod inputs;
pub mod parcel;
pub mod predict;
pub mod ranges;
pub mod rate;
pub mod response;

pub use batch::{predict_batch, predict_cells, try_predict_batch};
pub use coefficients::Coefficients;
pub use error::ModelError;
pub use groups::Groups;
pub use inputs::{
    Aggregate, Case, Fluid, ModelOptions, Particle, Turbulence, TurbulenceSpec, paper_case,
};
pub use parcel::{ParcelState, ParcelStep};
pub use predict::{Prediction, Regime, predict, try_predict};
pub use rate::Fragmentation;
pub use response::{Damping, Oscillator};

/// The paper's three turbulence conditions (table 1): Re_lambda = 30, 43, 64 with
/// d_p/eta = 0.19, 0.42, 0.80 for d_p = 20 um in air (nu = 1.5e-5 m^2/s).
/// Returns `None` for any other Re_lambda.
pub fn paper_turbulence(re_lambda: f64) -> Option<Turbulence> {
    let dp_over_eta = match re_lambda as i64 {
        30 => 0.19,
        43 => 0.42,
        64 => 0.80,
        _ => return None,
    };
    Turbulence::from_re_lambda_eta(re_lambda, 20e-6 / dp_over_eta, 1.5e-5).ok()
}
