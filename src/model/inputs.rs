//! Validated inputs of the G-TAB model (paper section 2.1 and 4), SI units.
//!
//! [`Case::new`] validates everything once; [`super::predict()`] on a [`Case`] is then
//! infallible and finite for validated coefficients ([`super::try_predict`] checks it), and
//! [`Case::with_turbulence`] swaps the local turbulence of a cell cheaply.

use super::error::ModelError;
use super::ranges::check;
use serde::{Deserialize, Serialize};

/// The primary particles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particle {
    /// Diameter d_p (m).
    pub diameter: f64,
    /// Material density rho_p (kg/m^3).
    pub density: f64,
    /// Hamaker constant A (J); 0 for non-cohesive particles.
    pub hamaker: f64,
    /// Normal coefficient of restitution e, in (0, 1] (enters n_0 of the solids pressure).
    #[serde(default = "default_restitution")]
    pub restitution: f64,
    /// Young's modulus E_s (Pa), optional: only the Tabor number (2.7) needs it.
    #[serde(default)]
    pub youngs_modulus: Option<f64>,
}

fn default_restitution() -> f64 {
    0.9
}

/// The aggregate (the "clump").
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aggregate {
    /// Diameter D (m).
    pub diameter: f64,
    /// Solid volume fraction phi inside the aggregate. Default: N_p (d_p/D)^3 when
    /// `particles` is given, else [`ModelOptions::default_solid_fraction`] (0.6).
    #[serde(default)]
    pub solid_fraction: Option<f64>,
    /// Maximum (random close) packing phi_c. Default [`ModelOptions::max_solid_fraction`] (0.64).
    #[serde(default)]
    pub max_solid_fraction: Option<f64>,
    /// Number of primary particles N_p (N_c at release). Default phi (D/d_p)^3.
    #[serde(default)]
    pub particles: Option<f64>,
}

/// The carrier fluid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Density rho (kg/m^3).
    pub density: f64,
    /// Kinematic viscosity nu (m^2/s).
    pub kinematic_viscosity: f64,
}

impl Default for Fluid {
    /// Air as in the paper (table 1): rho = 1.2 kg/m^3, nu = 1.5e-5 m^2/s.
    fn default() -> Self {
        Fluid {
            density: 1.2,
            kinematic_viscosity: 1.5e-5,
        }
    }
}

/// Local turbulence as a host code knows it: any of the three forms resolves to a
/// [`Turbulence`] given the fluid's viscosity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TurbulenceSpec {
    /// Root-mean-square velocity u_rms (m/s) and Kolmogorov length eta (m).
    UrmsEta {
        /// u_rms (m/s).
        u_rms: f64,
        /// eta (m).
        eta: f64,
    },
    /// RANS: turbulent kinetic energy k (m^2/s^2) and dissipation rate epsilon (m^2/s^3).
    KEpsilon {
        /// k (m^2/s^2).
        k: f64,
        /// epsilon (m^2/s^3).
        epsilon: f64,
    },
    /// Taylor-microscale Reynolds number and Kolmogorov length eta (m).
    ReLambdaEta {
        /// Re_lambda.
        re_lambda: f64,
        /// eta (m).
        eta: f64,
    },
}

impl TurbulenceSpec {
    /// Resolves to (u_rms, eta) with the fluid's kinematic viscosity `nu`.
    pub fn resolve(&self, nu: f64) -> Result<Turbulence, ModelError> {
        match *self {
            TurbulenceSpec::UrmsEta { u_rms, eta } => Turbulence::from_urms_eta(u_rms, eta, nu),
            TurbulenceSpec::KEpsilon { k, epsilon } => Turbulence::from_k_epsilon(k, epsilon, nu),
            TurbulenceSpec::ReLambdaEta { re_lambda, eta } => {
                Turbulence::from_re_lambda_eta(re_lambda, eta, nu)
            }
        }
    }
}

/// Resolved local turbulence: u_rms and eta, with the dissipation epsilon = nu^3/eta^4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Turbulence {
    /// u_rms (m/s).
    pub u_rms: f64,
    /// Kolmogorov length eta (m).
    pub eta: f64,
    /// Dissipation rate epsilon = nu^3/eta^4 (m^2/s^3).
    pub epsilon: f64,
}

impl Turbulence {
    /// From u_rms (m/s) and eta (m).
    pub fn from_urms_eta(u_rms: f64, eta: f64, nu: f64) -> Result<Self, ModelError> {
        let u_rms = check("turbulence.u_rms", u_rms)?;
        let eta = check("turbulence.eta", eta)?;
        let nu = check("fluid.kinematic_viscosity", nu)?;
        Ok(Turbulence {
            u_rms,
            eta,
            epsilon: nu.powi(3) / eta.powi(4),
        })
    }

    /// From RANS k and epsilon: u_rms = sqrt(2k/3), eta = (nu^3/epsilon)^(1/4).
    pub fn from_k_epsilon(k: f64, epsilon: f64, nu: f64) -> Result<Self, ModelError> {
        let k = check("turbulence.k", k)?;
        let epsilon = check("turbulence.epsilon", epsilon)?;
        let nu = check("fluid.kinematic_viscosity", nu)?;
        let eta = (nu.powi(3) / epsilon).powf(0.25);
        // The Kolmogorov length they imply must be in eta's range too.
        if !super::ranges::range("turbulence.eta").contains(eta) {
            return Err(ModelError::Inconsistent {
                field: "turbulence.epsilon",
                value: epsilon,
                reason: format!(
                    "with fluid.kinematic_viscosity = {nu:e} gives eta = (nu^3/epsilon)^(1/4) = \
                     {eta:e} m, outside turbulence.eta's range, {}",
                    super::ranges::range("turbulence.eta").describe()
                ),
            });
        }
        Ok(Turbulence {
            u_rms: (2.0 * k / 3.0).sqrt(),
            eta,
            epsilon,
        })
    }

    /// From Re_lambda and eta: with lambda = sqrt(15 nu/epsilon) u_rms (section 2.1),
    /// Re_lambda = sqrt(15) u_rms^2 eta^2 / nu^2, so u_rms = (nu/eta) (Re_lambda/sqrt(15))^(1/2).
    pub fn from_re_lambda_eta(re_lambda: f64, eta: f64, nu: f64) -> Result<Self, ModelError> {
        let re_lambda = check("turbulence.re_lambda", re_lambda)?;
        let eta = check("turbulence.eta", eta)?;
        let nu = check("fluid.kinematic_viscosity", nu)?;
        let u_rms = nu / eta * (re_lambda / 15f64.sqrt()).sqrt();
        Turbulence::from_urms_eta(u_rms, eta, nu)
    }
}

/// Modelling choices of the closures, each with the documented default the paper implies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelOptions {
    /// delta of gamma = A/(24 pi delta^2) (section 2.1; Marshall & Li 2014): 0.165 nm.
    pub surface_energy_distance: f64,
    /// Saturation distance s_min at which the Hamaker force (2.13) of the Bond number is
    /// evaluated: 1 nm (section 2.3.2).
    pub saturation_distance: f64,
    /// beta of the solids viscosity (4.5): 1.75 (Bocquet et al. 2001).
    pub viscosity_exponent: f64,
    /// The factor 1.47 of the Bond-number correction (1 + 1.47 Bo) (Roy, Luding & Weinhart 2017).
    pub bond_factor: f64,
    /// phi used when neither a solid fraction nor a particle count is given: 0.6, a dense packing
    /// just below random close packing. The paper does not give one.
    pub default_solid_fraction: f64,
    /// phi_c, random close packing: 0.64.
    pub max_solid_fraction: f64,
}

impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions {
            surface_energy_distance: super::groups::SURFACE_ENERGY_DISTANCE,
            saturation_distance: 1e-9,
            viscosity_exponent: 1.75,
            bond_factor: 1.47,
            default_solid_fraction: 0.6,
            max_solid_fraction: 0.64,
        }
    }
}

impl ModelOptions {
    /// Checks every option.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (key, v) in [
            (
                "options.surface_energy_distance",
                self.surface_energy_distance,
            ),
            ("options.saturation_distance", self.saturation_distance),
            ("options.viscosity_exponent", self.viscosity_exponent),
            ("options.bond_factor", self.bond_factor),
            ("options.max_solid_fraction", self.max_solid_fraction),
            (
                "options.default_solid_fraction",
                self.default_solid_fraction,
            ),
        ] {
            check(key, v)?;
        }
        Ok(())
    }
}

/// A validated case: material, aggregate, fluid and local turbulence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    pub(crate) particle: Particle,
    pub(crate) aggregate_diameter: f64,
    pub(crate) solid_fraction: f64,
    pub(crate) max_solid_fraction: f64,
    pub(crate) particles: f64,
    pub(crate) fluid: Fluid,
    pub(crate) turbulence: Turbulence,
    pub(crate) options: ModelOptions,
}

impl Case {
    /// Validates all inputs with the default [`ModelOptions`].
    pub fn new(
        particle: Particle,
        aggregate: Aggregate,
        fluid: Fluid,
        turbulence: Turbulence,
    ) -> Result<Self, ModelError> {
        Self::with_options(
            particle,
            aggregate,
            fluid,
            turbulence,
            ModelOptions::default(),
        )
    }

    /// Validates all inputs. Errors name the field (as in the case file), the value and the
    /// allowed range; a solid fraction at or above its maximum is an error.
    pub fn with_options(
        particle: Particle,
        aggregate: Aggregate,
        fluid: Fluid,
        turbulence: Turbulence,
        options: ModelOptions,
    ) -> Result<Self, ModelError> {
        options.validate()?;
        let d_p = check("particle.diameter", particle.diameter)?;
        check("particle.density", particle.density)?;
        check("particle.hamaker", particle.hamaker)?;
        check("particle.restitution", particle.restitution)?;
        if let Some(e) = particle.youngs_modulus {
            check("particle.youngs_modulus", e)?;
        }
        let d = check("aggregate.diameter", aggregate.diameter)?;
        if d < d_p {
            return Err(ModelError::Inconsistent {
                field: "aggregate.diameter",
                value: d,
                reason: format!("must be at least particle.diameter = {d_p:e}"),
            });
        }
        let phi_c = match aggregate.max_solid_fraction {
            Some(v) => check("aggregate.max_solid_fraction", v)?,
            None => options.max_solid_fraction,
        };
        if let Some(n) = aggregate.particles {
            check("aggregate.particles", n)?;
        }
        let (phi, phi_field) = match (aggregate.solid_fraction, aggregate.particles) {
            (Some(phi), _) => (
                check("aggregate.solid_fraction", phi)?,
                "aggregate.solid_fraction",
            ),
            (None, Some(n)) => (n * (d_p / d).powi(3), "aggregate.particles"),
            (None, None) => (
                options.default_solid_fraction,
                "options.default_solid_fraction",
            ),
        };
        if phi >= phi_c {
            let hint = if phi_field == "aggregate.solid_fraction" {
                "lower aggregate.solid_fraction or raise aggregate.max_solid_fraction"
            } else {
                "give aggregate.solid_fraction explicitly"
            };
            return Err(ModelError::Inconsistent {
                field: phi_field,
                value: if phi_field == "aggregate.particles" {
                    aggregate.particles.unwrap_or(phi)
                } else {
                    phi
                },
                reason: format!(
                    "gives solid fraction {phi:.4}, not below the maximum packing {phi_c} \
                     (g0 = (1 - phi/phi_c)^-1 of (4.5) would be infinite or negative); {hint}"
                ),
            });
        }
        let particles = aggregate
            .particles
            .unwrap_or(phi * (d / d_p).powi(3))
            .max(1.0);
        check("fluid.density", fluid.density)?;
        let nu = check("fluid.kinematic_viscosity", fluid.kinematic_viscosity)?;
        let turbulence = Turbulence::from_urms_eta(turbulence.u_rms, turbulence.eta, nu)?;
        Ok(Case {
            particle,
            aggregate_diameter: d,
            solid_fraction: phi,
            max_solid_fraction: phi_c,
            particles,
            fluid,
            turbulence,
            options,
        })
    }

    /// The same case with other local turbulence (validated): the cheap per-cell update.
    pub fn with_turbulence(&self, turbulence: Turbulence) -> Result<Self, ModelError> {
        let t = Turbulence::from_urms_eta(
            turbulence.u_rms,
            turbulence.eta,
            self.fluid.kinematic_viscosity,
        )?;
        Ok(Case {
            turbulence: t,
            ..*self
        })
    }

    /// The particles.
    pub fn particle(&self) -> &Particle {
        &self.particle
    }
    /// Aggregate diameter D (m).
    pub fn aggregate_diameter(&self) -> f64 {
        self.aggregate_diameter
    }
    /// Solid fraction phi in use.
    pub fn solid_fraction(&self) -> f64 {
        self.solid_fraction
    }
    /// Maximum packing phi_c in use.
    pub fn max_solid_fraction(&self) -> f64 {
        self.max_solid_fraction
    }
    /// Number of primary particles N_0 in use.
    pub fn particles(&self) -> f64 {
        self.particles
    }
    /// The fluid.
    pub fn fluid(&self) -> &Fluid {
        &self.fluid
    }
    /// The local turbulence.
    pub fn turbulence(&self) -> &Turbulence {
        &self.turbulence
    }
    /// The closure options.
    pub fn options(&self) -> &ModelOptions {
        &self.options
    }
}

/// The paper's conditions (table 1, section 2.1): d_p = 20 um, rho_p = 2650 kg/m^3, air,
/// e = 0.9, phi = 0.6 (see below), at the given aggregate size, Hamaker constant and turbulence.
///
/// The paper's N_p = 5484 for D = 20 d_p gives N_p (d_p/D)^3 = 0.686, above random close
/// packing, so its D is nominal; we keep N_p for the fragmentation history and take phi = 0.6.
pub fn paper_case(
    aggregate_over_dp: f64,
    hamaker: f64,
    turbulence: Turbulence,
) -> Result<Case, ModelError> {
    let d_p = 20e-6;
    let particles = if (aggregate_over_dp - 10.0).abs() < 1e-9 {
        Some(682.0)
    } else if (aggregate_over_dp - 20.0).abs() < 1e-9 {
        Some(5484.0)
    } else {
        None
    };
    Case::new(
        Particle {
            diameter: d_p,
            density: 2650.0,
            hamaker,
            restitution: 0.9,
            youngs_modulus: None,
        },
        Aggregate {
            diameter: aggregate_over_dp * d_p,
            solid_fraction: Some(0.6),
            max_solid_fraction: None,
            particles,
        },
        Fluid::default(),
        turbulence,
    )
}
