//! Variance-based sensitivity of breakup to its inputs (paper appendix A, figure 12).
//!
//! The total-effect Sobol index (A2) of input X_i on a quantity of interest (QoI) Y is
//!
//! ```text
//! S_Ti = E_{X~i}[ Var_{Xi}(Y | X~i) ] / Var(Y),
//! ```
//!
//! the share of Var(Y) left if every input but X_i were fixed, averaged over where they are
//! fixed. It counts X_i's own effect and every interaction it takes part in, so an input with
//! S_Ti = 0 can be fixed anywhere without changing Y; the indices of several inputs need not
//! sum to 1 (interactions count in each of their inputs).
//!
//! # Quantities of interest
//!
//! * `t_br`: the time to breakup t_br/tau_f through the bounded transform (A3),
//!   t^ = (t/t̄)^2/((t/t̄)^2 + 1) with t̄ the mean of the finite t_br/tau_f of the sample
//!   (zeros included, as the paper), so t^ = 0 for instantaneous breakup and 1 for none
//!   (`inf`, whose variance would be infinite). When every finite value is 0, t^ is 0 for
//!   them; a row whose run ended before breakup counts as no breakup (t^ = 1).
//! * `rate`: the breakup rate dN_c/dt tau_p as it is.
//! * `regime` (model only): 0 instantaneous, 1 delayed, 2 none.
//!
//! # Estimators
//!
//! **Discrete inputs on a full factorial** ([`factorial_total_indices`], `"full_factorial"`).
//! The appendix-A inputs (spring stiffness k, restitution e, two-way or one-way coupling, fluid
//! torque on or off) take a few levels each. Taking every level of input i (L_i of them) as
//! equally likely and knowing Y at every one of the N = prod_i L_i level combinations, (A2) is
//! exact:
//!
//! ```text
//! Var(Y) = (1/N) sum_x (Y(x) - Ybar)^2,
//! S_Ti   = [ (L_i/N) sum_{x~i} (1/L_i) sum_{a} (Y(a, x~i) - Ybar_i(x~i))^2 ] / Var(Y),
//! ```
//!
//! the mean over the other inputs' level combinations x~i of the (population) variance over
//! X_i's levels, Ybar_i(x~i) being the mean over those levels. This is Jansen's formula with
//! the expectation taken over the grid instead of sampled.
//!
//! **Replicates.** Realisations of one design point (the same inputs, other turbulence) are
//! averaged before either estimator: the indices measure the inputs' effect on the expected
//! QoI, and the realisation-to-realisation spread is reported apart (`replicate_variance`, the
//! pooled within-point variance) so that it can be compared with Var(Y) rather than be
//! attributed to an input.
//!
//! **Surrogate** ([`discrete_total_indices`], `"surrogate"`). Appendix A varies one input at a
//! time around a baseline, which is not a full factorial. The design-point means are then
//! fitted by least squares with an additive-plus-pairwise model in indicator encodings,
//!
//! ```text
//! Y(x) ~ b0 + sum_i sum_{a != r_i} b_{i,a} [x_i = a]
//!           + sum_{i<j} sum_{a != r_i, b != r_j} b_{ij,ab} [x_i = a][x_j = b],
//! ```
//!
//! with r_i the reference level of input i (its most frequent level among the design points:
//! the baseline of a one-at-a-time design). Terms are taken in that order (main effects, then
//! pairs) and one whose column over the design points is a linear combination of those already
//! taken is left out (coefficient 0): a one-at-a-time design identifies the main effects only,
//! so its surrogate is additive and interpolates the data exactly. A main effect left out means
//! two inputs changed together in every point (confounded) and is reported. The surrogate is
//! then evaluated on the full factorial of the observed levels and the exact formula above
//! applied to it.
//!
//! **Continuous inputs: Monte Carlo** ([`jansen`]). For the G-TAB model's inputs, each uniform
//! (or log-uniform) in a range, the Saltelli scheme draws two N x d matrices A and B and forms
//! AB_i (A with column i from B); Jansen's (1999) estimator is
//!
//! ```text
//! S_Ti = (1/(2N)) sum_j (f(A)_j - f(AB_i)_j)^2 / Var(Y),
//! ```
//!
//! with Var(Y) from the 2N values f(A), f(B), at the cost of N (d + 2) evaluations.
//!
//! Inputs that take one level (or a degenerate range) get S_Ti = 0 and are flagged; a QoI with
//! Var(Y) = 0 (e.g. t^ when every case breaks up at once) gets all indices 0, flagged
//! `zero_variance`: (A2) is 0/0 there and no input matters.

pub mod analysis;
pub mod data;
pub mod factorial;
pub mod jansen;
pub mod model;

pub use analysis::{GroupResult, InputIndex, analyse};
pub use data::{Cohesion, Coupling, SensitivityRow, parse_sensitivity_csv, read_sensitivity_csv};
pub use factorial::{DiscreteIndices, Estimator, discrete_total_indices, factorial_total_indices};
pub use jansen::{JansenIndices, SaltelliDesign, jansen_total_indices, monte_carlo_total_indices};
pub use model::{ModelInput, ModelRanges, ModelSensitivity, Scale, model_sensitivity};

use std::path::PathBuf;

/// A quantity of interest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Qoi {
    /// t_br/tau_f through (A3).
    TBr,
    /// dN_c/dt tau_p.
    Rate,
    /// The model's regime as 0, 1, 2 (model only).
    Regime,
}

impl Qoi {
    /// `t_br`, `rate` or `regime`: the names of `--qoi` and of the JSON.
    pub fn as_str(&self) -> &'static str {
        match self {
            Qoi::TBr => "t_br",
            Qoi::Rate => "rate",
            Qoi::Regime => "regime",
        }
    }

    /// How the QoI is shown in tables and figures.
    pub fn label(&self) -> &'static str {
        match self {
            Qoi::TBr => "t^_br (A3)",
            Qoi::Rate => "dN_c/dt tau_p",
            Qoi::Regime => "regime (0, 1, 2)",
        }
    }
}

/// The transform (A3) of times to breakup s = t_br/tau_f (0 and `inf` allowed) and the t̄ used:
/// the mean of the finite values, `None` when there is none.
pub fn transformed_breakup_time(s: &[f64]) -> (Vec<f64>, Option<f64>) {
    let finite: Vec<f64> = s.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return (vec![1.0; s.len()], None);
    }
    let mean = finite.iter().sum::<f64>() / finite.len() as f64;
    let t = s
        .iter()
        .map(|&v| {
            if v.is_infinite() {
                1.0
            } else if mean > 0.0 {
                super::loss::bounded(v, mean)
            } else {
                0.0
            }
        })
        .collect();
    (t, Some(mean))
}

/// Errors of the sensitivity analysis: each names the file, line, column or key, the value and
/// what is allowed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SensitivityError {
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Malformed CSV (unbalanced quotes, wrong number of fields).
    #[error("{path}: line {line}: malformed CSV: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The parser's message.
        message: String,
    },
    /// A required column is missing.
    #[error("{path}: line 1 (header): no column `{column}` (required columns: {required})")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The missing column.
        column: String,
        /// All required columns.
        required: String,
    },
    /// A cell that does not hold an allowed value.
    #[error("{path}: line {line}, column `{column}`: value `{value}` {reason}")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line (the header is line 1).
        line: u64,
        /// The column.
        column: String,
        /// The cell text.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// A dataset with a header and no row.
    #[error("{path}: no data rows")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A ranges file that cannot be used.
    #[error("{path}: {message}")]
    Ranges {
        /// The file (or a name for text).
        path: String,
        /// What is wrong, with the key.
        message: String,
    },
    /// A sampled model case that the model rejects.
    #[error("sample {sample} ({values}): {message}; narrow the ranges")]
    Sample {
        /// Index of the sampled point.
        sample: usize,
        /// The sampled inputs, `name = value`.
        values: String,
        /// The model's message.
        message: String,
    },
    /// Estimator inputs that do not fit together (a programming error of the caller).
    #[error("{0}")]
    Design(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_a3_maps_zero_and_inf_to_the_ends() {
        let (t, mean) = transformed_breakup_time(&[0.0, 2.0, 4.0, f64::INFINITY]);
        assert_eq!(mean, Some(2.0));
        assert_eq!(t[0], 0.0);
        assert!((t[1] - 0.5).abs() < 1e-15);
        assert!((t[2] - 0.8).abs() < 1e-15);
        assert_eq!(t[3], 1.0);
        assert_eq!(transformed_breakup_time(&[0.0, 0.0]).0, vec![0.0, 0.0]);
        let (t, mean) = transformed_breakup_time(&[f64::INFINITY]);
        assert_eq!((t, mean), (vec![1.0], None));
    }
}
