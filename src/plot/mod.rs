//! Figures with plotters, PNG and SVG: the paper's figures 6 and 8-10 and a
//! parity plot, drawn from datasets and `gtab simulate` outputs.
//!
//! * [`chart`]: a chart description and its rendering (fonts: embedded DejaVu Sans);
//! * [`figures`]: the figure builders;
//! * [`sensitivity`]: the bar charts of the total-effect indices (figure 12).

pub mod chart;
#[cfg(feature = "calibrate")]
pub mod figures;
#[cfg(feature = "calibrate")]
pub mod sensitivity;
