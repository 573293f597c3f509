//! Physical and numerical parameters of the gas phase, with the paper's values as defaults.

use super::FluidError;
use serde::{Deserialize, Serialize};

/// What the linear forcing (2.3) holds constant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "value", rename_all = "snake_case")]
pub enum ForcingTarget {
    /// No forcing: Q_t = 0 (decaying flow; the mean interphase force is still removed).
    None,
    /// Hold the Taylor-microscale Reynolds number Re_lambda = u_rms lambda / nu.
    ReLambda(f64),
    /// Hold the dissipation rate epsilon (m^2/s^3): the forcing injects this power.
    Dissipation(f64),
}

/// The controller of the forcing coefficient Q_t (see [`super::forcing`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ForcingParams {
    /// The target.
    pub target: ForcingTarget,
    /// Gain G of the kinetic-energy relaxation dk/dt = -G (k - k_target)/tau (dimensionless).
    pub gain: f64,
    /// Relaxation time tau in eddy turnover times k/epsilon.
    pub relaxation_eddy_times: f64,
    /// Time constant of the running mean of epsilon that sets k_target from Re_lambda, in eddy
    /// turnover times.
    pub epsilon_filter_eddy_times: f64,
    /// Integral length of the linearly forced box as a fraction of L, only used to estimate
    /// the initial energy and dissipation before any is measured (Rosales & Meneveau 2005 found
    /// about 0.2 L; the paper's table 1 implies u_rms^3/epsilon = 0.21 L to 0.28 L, our 32^3 runs 0.17 L).
    pub initial_length_fraction: f64,
}

impl Default for ForcingParams {
    fn default() -> Self {
        ForcingParams {
            target: ForcingTarget::ReLambda(30.0),
            gain: 1.0,
            relaxation_eddy_times: 0.5,
            epsilon_filter_eddy_times: 1.0,
            initial_length_fraction: 0.2,
        }
    }
}

/// How the convective CFL number measures the flow speed (a choice of this crate: the paper
/// names only "the CFL number").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CflMeasure {
    /// dt max over cells of (sum over d of the larger |u_d| of the cell's two d-faces) / dx:
    /// the local advective rate of the cell, the bound of the local central-difference
    /// eigenvalue (|lambda dt| <= cfl at every point), as CaNS measures it (with face maxima in
    /// place of its averages). In forced HIT it allows a 1.5-1.6x longer step than
    /// `component_maxima` (measured on the 32^3 and 128^3 fields; VALIDATION, coupled runs).
    #[default]
    Pointwise,
    /// dt (max|u| + max|v| + max|w|) / dx: the maxima of the three components, wherever they
    /// are, added (the earlier default). Never smaller than `pointwise`, so always the shorter step.
    ComponentMaxima,
}

/// Parameters of the fluid solver. Defaults: air of the paper's table 1 (nu = 1.5e-5 m^2/s,
/// rho = 1.2 kg/m^3), Re_lambda = 30 (the paper's 32^3 case).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FluidParams {
    /// Kinematic viscosity nu (m^2/s).
    pub nu: f64,
    /// Fluid density rho (kg/m^3).
    pub rho: f64,
    /// Convective CFL number: dt times the advective rate that `cfl_measure` defines.
    pub cfl: f64,
    /// How the advective rate of the CFL bound is measured.
    pub cfl_measure: CflMeasure,
    /// Viscous stability number dt 12 nu / dx^2 (the explicit AB2 limit is 1).
    pub viscous_cfl: f64,
    /// The forcing (2.3) and its controller.
    pub forcing: ForcingParams,
}

impl Default for FluidParams {
    fn default() -> Self {
        FluidParams {
            nu: 1.5e-5,
            rho: 1.2,
            cfl: 0.5,
            cfl_measure: CflMeasure::Pointwise,
            viscous_cfl: 0.5,
            forcing: ForcingParams::default(),
        }
    }
}

impl FluidParams {
    /// Checks every field; the error names the field, its value and the allowed range.
    pub fn validate(&self) -> Result<(), FluidError> {
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(FluidError::invalid(name, v, "a finite value > 0"))
            }
        };
        pos("nu", self.nu)?;
        pos("rho", self.rho)?;
        if !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return Err(FluidError::invalid("cfl", self.cfl, "(0, 1]"));
        }
        if !(self.viscous_cfl > 0.0 && self.viscous_cfl <= 1.0) {
            return Err(FluidError::invalid(
                "viscous_cfl",
                self.viscous_cfl,
                "(0, 1]",
            ));
        }
        let f = &self.forcing;
        match f.target {
            ForcingTarget::None => {}
            ForcingTarget::ReLambda(r) => pos("re_lambda", r)?,
            ForcingTarget::Dissipation(e) => pos("epsilon", e)?,
        }
        pos("forcing.gain", f.gain)?;
        pos("forcing.relaxation_eddy_times", f.relaxation_eddy_times)?;
        pos(
            "forcing.epsilon_filter_eddy_times",
            f.epsilon_filter_eddy_times,
        )?;
        if !(f.initial_length_fraction > 0.0 && f.initial_length_fraction <= 1.0) {
            return Err(FluidError::invalid(
                "forcing.initial_length_fraction",
                f.initial_length_fraction,
                "(0, 1]",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_paper_values_and_valid() {
        let p = FluidParams::default();
        assert_eq!(p.nu, 1.5e-5);
        assert_eq!(p.rho, 1.2);
        p.validate().unwrap();
    }

    #[test]
    fn toml_round_trip_and_errors_name_the_field() {
        let p = FluidParams::default();
        let s = toml::to_string(&p).unwrap();
        let q: FluidParams = toml::from_str(&s).unwrap();
        assert_eq!(p, q);
        let bad = FluidParams {
            cfl: 2.0,
            ..FluidParams::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(
            e.contains("cfl") && e.contains('2') && e.contains("(0, 1]"),
            "{e}"
        );
    }
}
