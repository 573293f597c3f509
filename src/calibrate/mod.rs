//! Calibration of the G-TAB coefficients against DNS data (paper section 4).
//!
//! * [`dataset`]: the CSV dataset, one row per DNS case;
//! * [`campaign`], [`sweep`], [`slurm`]: campaigns of DNS cases, run here or as a Slurm job array,
//!   and gathering their `result.json` into a dataset;
//! * [`sensitivity`]: total-effect Sobol indices of the breakup time and rate (appendix A).

pub mod campaign;
pub mod dataset;
pub mod fit;
pub mod loss;
pub mod report;
pub mod sensitivity;
pub mod slurm;
pub mod sweep;
pub mod synthetic;
