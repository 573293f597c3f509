//! The calibration loss: the misfit between measured and G-TAB times to breakup, using all three
//! kinds of case (instantaneous, delayed, no breakup).
//!
//! Each t_br (measured or predicted) is made dimensionless with the case's Kolmogorov time,
//! s = t_br/tau_f (the axis of figure 10, so that cases at different Re_lambda weigh alike), and
//! mapped to [0, 1] with the bounded transform of the paper's appendix A, (A3):
//!
//! t^ = (s/s_ref)^2 / ((s/s_ref)^2 + 1),
//!
//! so t^ = 0 for instantaneous breakup (t_br = 0) and t^ = 1 for no breakup (t_br = inf). The
//! paper takes s_ref as the mean of the finite t_br; we take the mean of the finite, non-zero
//! measured t_br/tau_f (zeros would only shrink the scale; with none, s_ref = 1). The residual of
//! case i is t^_model,i - t^_data,i and the loss is the sum of squared residuals.
//!
//! A no-breakup row that gives its `end_time` (how long the run was watched after release) is
//! *censored*: it only says t_br > end_time. Its residual is 0 when the model's t_br is at least
//! end_time (or infinite), and t^_model - t^(end_time/tau_f) otherwise, so a short DNS run that
//! saw no breakup pulls the model only away from predicting breakup inside the watched window,
//! never towards "no breakup at all" (the paper needs 1000 tau_f for that, which a calibration
//! campaign on a laptop cannot afford). Rows without `end_time` keep t^ = 1.
//!
//! The predicted t_br is that of [`crate::model::predict()`]: 0 at or below Ad_eta,instant, none
//! above Ad_eta,crit, and the oscillator's first crossing (4.14) in between, where the oscillator
//! itself may also say "no breakup" (max y < 1, (4.13)). So at the true coefficients the residual
//! of data made by the model is exactly zero, and in the delayed window measured instantaneous
//! and no-breakup cases pull the coefficients (towards a short t_br, or towards max y < 1).

use super::dataset::DataRow;
use crate::model::{
    Aggregate, Case, Coefficients, Fluid, ModelError, Particle, Turbulence, predict,
};

/// One of the coefficients the t_br fit can vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Param {
    /// C_F of (4.2).
    CF,
    /// C_k of (4.3).
    CK,
    /// C_d of (4.4).
    CD,
    /// C_b of (4.7).
    CB,
}

impl Param {
    /// All four, in the order c_f, c_k, c_d, c_b.
    pub const ALL: [Param; 4] = [Param::CF, Param::CK, Param::CD, Param::CB];

    /// The coefficient's key, as in the TOML and JSON files.
    pub fn name(self) -> &'static str {
        match self {
            Param::CF => "c_f",
            Param::CK => "c_k",
            Param::CD => "c_d",
            Param::CB => "c_b",
        }
    }

    /// The parameter with this key.
    pub fn from_name(name: &str) -> Option<Param> {
        Param::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Its value in `c`.
    pub fn get(self, c: &Coefficients) -> f64 {
        match self {
            Param::CF => c.c_f,
            Param::CK => c.c_k,
            Param::CD => c.c_d,
            Param::CB => c.c_b,
        }
    }

    /// Sets its value in `c`.
    pub fn set(self, c: &mut Coefficients, v: f64) {
        match self {
            Param::CF => c.c_f = v,
            Param::CK => c.c_k = v,
            Param::CD => c.c_d = v,
            Param::CB => c.c_b = v,
        }
    }
}

/// The G-TAB case of a dataset row (restitution 0.9, solid fraction 0.6 and phi_c 0.64 where the
/// row does not give them: the model's documented defaults).
///
/// A solid fraction at or above the maximum packing is dropped (the model's default is used):
/// the DNS reports N_p (d_p/D)^3 with the nominal D of table 1, which is 0.68 for both the
/// 682- and 5484-particle aggregates, above random close packing, where (4.5)'s g0 is undefined.
pub fn row_case(row: &DataRow) -> Result<Case, ModelError> {
    let turbulence = Turbulence::from_urms_eta(row.u_rms, row.eta, row.kinematic_viscosity)?;
    Case::new(
        Particle {
            diameter: row.particle_diameter,
            density: row.particle_density,
            hamaker: row.hamaker,
            restitution: row.restitution.unwrap_or(0.9),
            youngs_modulus: None,
        },
        Aggregate {
            diameter: row.aggregate_diameter,
            solid_fraction: row
                .solid_fraction
                .filter(|&phi| phi < row.max_solid_fraction.unwrap_or(0.64)),
            max_solid_fraction: row.max_solid_fraction,
            particles: None,
        },
        Fluid {
            density: row.fluid_density,
            kinematic_viscosity: row.kinematic_viscosity,
        },
        turbulence,
    )
}

/// The bounded transform (A3) of s = t_br/tau_f with reference scale `s_ref`.
#[inline]
pub fn bounded(s: f64, s_ref: f64) -> f64 {
    if s.is_infinite() {
        return 1.0;
    }
    let q = (s / s_ref) * (s / s_ref);
    q / (q + 1.0)
}

/// The t_br misfit of a dataset against the model with coefficients `Coefficients`.
#[derive(Debug, Clone)]
pub struct TbrLoss {
    /// The validated cases, one per row.
    pub cases: Vec<Case>,
    /// Measured t_br/tau_f (0 or inf allowed).
    pub data: Vec<f64>,
    /// Kolmogorov time of each case (s).
    pub tau_f: Vec<f64>,
    /// s_ref of (A3), in tau_f units.
    pub s_ref: f64,
    /// For censored no-breakup rows, end_time/tau_f: the measured t_br only exceeds it.
    pub censored_at: Vec<Option<f64>>,
    data_hat: Vec<f64>,
}

impl TbrLoss {
    /// Prepares the loss; an invalid row is an error naming the row (1-based, as in the
    /// dataset's data lines) and the field.
    pub fn new(rows: &[DataRow]) -> Result<Self, String> {
        let mut cases = Vec::with_capacity(rows.len());
        let mut data = Vec::with_capacity(rows.len());
        let mut tau_f = Vec::with_capacity(rows.len());
        let mut censored_at = Vec::with_capacity(rows.len());
        for (i, r) in rows.iter().enumerate() {
            let case = row_case(r).map_err(|e| {
                format!(
                    "data row {} ({}): {e}",
                    i + 1,
                    r.label.as_deref().unwrap_or("unlabelled")
                )
            })?;
            let tf = crate::model::Groups::new(&case).tau_f;
            cases.push(case);
            tau_f.push(tf);
            data.push(r.t_br / tf);
            censored_at.push(
                r.end_time
                    .filter(|t| r.t_br.is_infinite() && t.is_finite() && *t > 0.0)
                    .map(|t| t / tf),
            );
        }
        let finite: Vec<f64> = data
            .iter()
            .copied()
            .filter(|s| s.is_finite() && *s > 0.0)
            .collect();
        let s_ref = if finite.is_empty() {
            1.0
        } else {
            finite.iter().sum::<f64>() / finite.len() as f64
        };
        let data_hat = data
            .iter()
            .zip(&censored_at)
            .map(|(&s, c)| bounded(c.unwrap_or(s), s_ref))
            .collect();
        Ok(TbrLoss {
            cases,
            data,
            tau_f,
            s_ref,
            censored_at,
            data_hat,
        })
    }

    /// Number of cases.
    pub fn len(&self) -> usize {
        self.cases.len()
    }

    /// Whether there is no case.
    pub fn is_empty(&self) -> bool {
        self.cases.is_empty()
    }

    /// The model's t_br/tau_f for case `i` (0 instantaneous, inf no breakup).
    pub fn model_s(&self, i: usize, c: &Coefficients) -> f64 {
        match predict(&self.cases[i], c).t_br {
            Some(t) => t / self.tau_f[i],
            None => f64::INFINITY,
        }
    }

    /// Transformed measured value t^_data of case `i`.
    pub fn data_hat(&self, i: usize) -> f64 {
        self.data_hat[i]
    }

    /// The residual of case `i` given the model's t_br/tau_f `s_model`: t^_model - t^_data, or
    /// for a censored row 0 once the model's t_br reaches the end of the watched window.
    #[inline]
    fn residual(&self, i: usize, s_model: f64) -> f64 {
        match self.censored_at[i] {
            Some(end) if s_model >= end => 0.0,
            _ => bounded(s_model, self.s_ref) - self.data_hat[i],
        }
    }

    /// Whether case `i` is a censored no-breakup row (t_br > end_time).
    pub fn is_censored(&self, i: usize) -> bool {
        self.censored_at[i].is_some()
    }

    /// Residuals t^_model - t^_data, written into `out` (length = number of cases).
    pub fn residuals_into(&self, c: &Coefficients, out: &mut [f64]) {
        for (i, r) in out.iter_mut().enumerate() {
            *r = self.residual(i, self.model_s(i, c));
        }
    }

    /// Residuals t^_model - t^_data.
    pub fn residuals(&self, c: &Coefficients) -> Vec<f64> {
        let mut r = vec![0.0; self.len()];
        self.residuals_into(c, &mut r);
        r
    }

    /// The loss: sum of squared residuals (summed in case order).
    pub fn cost(&self, c: &Coefficients) -> f64 {
        let mut s = 0.0;
        for i in 0..self.len() {
            let r = self.residual(i, self.model_s(i, c));
            s += r * r;
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(hamaker: f64, t_br: f64) -> DataRow {
        DataRow {
            particle_diameter: 2e-5,
            particle_density: 2650.0,
            hamaker,
            aggregate_diameter: 4e-4,
            fluid_density: 1.2,
            kinematic_viscosity: 1.5e-5,
            u_rms: 0.3,
            eta: 2.5e-5,
            t_br,
            restitution: None,
            solid_fraction: None,
            max_solid_fraction: None,
            breakup_rate: None,
            granular_temperature: None,
            re_lambda: None,
            end_time: None,
            label: None,
        }
    }

    #[test]
    fn transform_maps_zero_and_infinity_to_the_ends() {
        assert_eq!(bounded(0.0, 3.0), 0.0);
        assert_eq!(bounded(f64::INFINITY, 3.0), 1.0);
        assert!((bounded(3.0, 3.0) - 0.5).abs() < 1e-15);
        assert!(bounded(2.0, 3.0) < bounded(4.0, 3.0));
    }

    #[test]
    fn residual_vanishes_on_model_data_and_names_bad_rows() {
        let c = Coefficients::default();
        // Build rows whose t_br is the model's own, across the three regimes.
        let mut rows: Vec<DataRow> = [1e-22, 8e-21, 1.2e-20, 1.8e-20, 1e-19]
            .iter()
            .map(|&a| row(a, 0.0))
            .collect();
        for r in rows.iter_mut() {
            let case = row_case(r).unwrap();
            r.t_br = predict(&case, &c).t_br.unwrap_or(f64::INFINITY);
        }
        assert!(rows.iter().any(|r| r.t_br == 0.0));
        assert!(rows.iter().any(|r| r.t_br.is_infinite()));
        assert!(rows.iter().any(|r| r.t_br > 0.0 && r.t_br.is_finite()));
        let loss = TbrLoss::new(&rows).unwrap();
        assert!(loss.cost(&c) == 0.0);
        let other = Coefficients { c_k: 3e-4, ..c };
        assert!(loss.cost(&other) > 0.0);
        rows[2].aggregate_diameter = 1e-6;
        let e = TbrLoss::new(&rows).unwrap_err();
        assert!(
            e.starts_with("data row 3 (unlabelled): aggregate.diameter"),
            "{e}"
        );
    }
}
