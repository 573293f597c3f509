//! Parameters of the particle phase (paper section 2.3) and the errors of the DEM solver.
//!
//! [`DemParams::default()`] is the paper's configuration: restitution e = 0.9, friction
//! mu_f = 0.1, the soft spring k = k_r / 700 with k_r = 7000 N/m (so k = 10 N/m), the
//! Gu, Ozel & Sundaresan (2016) cohesion model with s_min = 1 nm and s_max = d_p/4, and the
//! particle step bounded by tau_col / 20, tau_p / 10 and d_p / (10 |v_p|) (section 2.5).

use serde::{Deserialize, Serialize};

/// Errors of the DEM solver, its packing and its file formats.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DemError {
    /// A parameter outside its allowed range.
    #[error("DEM parameter `{name}` = {value:e} is out of range: allowed {allowed}")]
    InvalidParameter {
        /// The parameter's name, as spelled in [`DemParams`] or the case file.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A particle set that is inconsistent (array lengths, non-positive sizes, NaN positions).
    #[error("particle set: {0}")]
    InvalidParticles(String),
    /// A NaN or infinity appeared during a run.
    #[error(
        "non-finite {quantity} of particle {particle} in sub-step {substep} (t = {time:e} s into the advance)"
    )]
    NonFinite {
        /// What became non-finite ("position", "velocity", "external force", ...).
        quantity: &'static str,
        /// The particle's index.
        particle: usize,
        /// The sub-step within the current advance.
        substep: u64,
        /// Time since the start of the advance, s.
        time: f64,
    },
    /// A file that cannot be read or parsed.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What is wrong, with the line where it applies.
        message: String,
    },
}

impl DemError {
    /// True for failures of a run whose input was accepted (NaN during the run): the CLI maps
    /// them to [`crate::util::RunFailure`] (exit code 1).
    pub fn is_run_failure(&self) -> bool {
        matches!(self, DemError::NonFinite { .. })
    }
}

/// The van der Waals cohesion law (paper section 2.3.2 and appendix A), selectable per run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum Cohesion {
    /// No cohesion: contacts and friction only.
    None,
    /// The unmodified Hamaker force (2.13), saturated below s_min and cut off at s_max.
    Hamaker {
        /// Hamaker constant A, J.
        hamaker: f64,
    },
    /// The Gu, Ozel & Sundaresan (2016) modification (2.14)-(2.16) that makes the work of
    /// separation independent of the artificial spring stiffness k (see [`super::cohesion::GuModel`]).
    Gu {
        /// Hamaker constant A, J (the real one; the model derives A^s = A (k/k_r)^(1/2)).
        hamaker: f64,
    },
    /// JKR contact cohesion after Chen, Li & Marshall (2019) (see [`super::jkr`]): elastic
    /// adhesive contact of real stiffness, independent of k.
    Jkr {
        /// Surface energy gamma, J/m^2 (the paper's gamma = A / (24 pi delta^2), delta = 0.165 nm).
        surface_energy: f64,
        /// Young's modulus E_s of the particle material, Pa.
        young_modulus: f64,
        /// Poisson ratio of the particle material.
        poisson_ratio: f64,
    },
}

/// The paper's minimum separation delta = 0.165 nm (Marshall & Li 2014) relating gamma to A.
pub const VDW_EQUILIBRIUM_SEPARATION: f64 = 0.165e-9;

impl Cohesion {
    /// The Hamaker model with constant `hamaker` (J), validated (0 < A < 1e-15 J).
    pub fn hamaker(hamaker: f64) -> Result<Self, DemError> {
        check_hamaker(hamaker)?;
        Ok(Cohesion::Hamaker { hamaker })
    }

    /// The Gu, Ozel & Sundaresan model with the real Hamaker constant `hamaker` (J), validated.
    /// Its offsets s_0 and s_min^s are solved by [`super::cohesion::GuModel::solve`] once the
    /// particle size and the spring stiffness are known (when the solver is made).
    pub fn gu(hamaker: f64) -> Result<Self, DemError> {
        check_hamaker(hamaker)?;
        Ok(Cohesion::Gu { hamaker })
    }

    /// The JKR model from the surface energy gamma (J/m^2), Young's modulus (Pa) and Poisson ratio.
    pub fn jkr(
        surface_energy: f64,
        young_modulus: f64,
        poisson_ratio: f64,
    ) -> Result<Self, DemError> {
        let c = Cohesion::Jkr {
            surface_energy,
            young_modulus,
            poisson_ratio,
        };
        c.validate()?;
        Ok(c)
    }

    /// The surface energy gamma = A / (24 pi delta^2) that the paper uses (section 2.1).
    pub fn surface_energy_from_hamaker(hamaker: f64) -> f64 {
        hamaker / (24.0 * std::f64::consts::PI * VDW_EQUILIBRIUM_SEPARATION.powi(2))
    }

    /// The Hamaker constant of the model, if it has one.
    pub fn hamaker_constant(&self) -> Option<f64> {
        match *self {
            Cohesion::Hamaker { hamaker } | Cohesion::Gu { hamaker } => Some(hamaker),
            _ => None,
        }
    }

    /// Checks the model's constants.
    pub fn validate(&self) -> Result<(), DemError> {
        match *self {
            Cohesion::None => Ok(()),
            Cohesion::Hamaker { hamaker } | Cohesion::Gu { hamaker } => check_hamaker(hamaker),
            Cohesion::Jkr {
                surface_energy,
                young_modulus,
                poisson_ratio,
            } => {
                check_range(
                    "cohesion.surface_energy",
                    surface_energy,
                    0.0,
                    10.0,
                    "0 < gamma <= 10 J/m^2",
                )?;
                check_range(
                    "cohesion.young_modulus",
                    young_modulus,
                    1e3,
                    1e13,
                    "1e3 <= E_s <= 1e13 Pa",
                )?;
                if !(0.0..0.5).contains(&poisson_ratio) {
                    return Err(DemError::InvalidParameter {
                        name: "cohesion.poisson_ratio",
                        value: poisson_ratio,
                        allowed: "0 <= nu < 0.5",
                    });
                }
                Ok(())
            }
        }
    }
}

fn check_hamaker(a: f64) -> Result<(), DemError> {
    check_range(
        "cohesion.hamaker",
        a,
        0.0,
        1e-15,
        "0 < A <= 1e-15 J (the paper uses 0.4e-20 to 300e-20 J)",
    )
}

fn check_range(
    name: &'static str,
    v: f64,
    lo_excl: f64,
    hi_incl: f64,
    allowed: &'static str,
) -> Result<(), DemError> {
    if v.is_finite() && v > lo_excl && v <= hi_incl {
        Ok(())
    } else {
        Err(DemError::InvalidParameter {
            name,
            value: v,
            allowed,
        })
    }
}

/// Parameters of the particle phase. Every modelling choice of section 2.3 is a field here.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DemParams {
    /// Coefficient of restitution e of (2.9), 0 < e <= 1 (e = 1: no damping). Paper: 0.9.
    pub restitution: f64,
    /// Coulomb friction coefficient mu_f of (2.11). Paper: 0.1.
    pub friction: f64,
    /// The "real" stiffness k_r of the particles, N/m (Gu et al. 2016). Paper: 7000 N/m.
    pub real_stiffness: f64,
    /// k_r / k: how much softer the simulated spring is than the real one. Paper: 700.
    pub stiffness_ratio: f64,
    /// The simulated spring stiffness k (N/m) given directly; overrides `stiffness_ratio`.
    pub stiffness: Option<f64>,
    /// The collision time tau_col (s); when set, k follows from (2.10) with the smallest particle
    /// mass, and overrides both `stiffness` and `stiffness_ratio`.
    pub collision_time: Option<f64>,
    /// Van der Waals cohesion law. Default: Gu et al. with A = 1e-20 J.
    pub cohesion: Cohesion,
    /// Saturation distance s_min of the Hamaker force, m. Paper: 1 nm.
    pub s_min: f64,
    /// Cut-off s_max of the van der Waals force as a fraction of d_p. Paper: 1/4.
    pub s_max_over_dp: f64,
    /// Particle steps per collision time: dt_p <= tau_col / `collision_steps`. Paper: 20.
    pub collision_steps: f64,
    /// dt_p <= this fraction of the particle response time tau_p. Paper: 0.1.
    pub response_time_fraction: f64,
    /// dt_p <= this fraction of the advection time d_p / |v_p|. Paper: 0.1.
    pub advection_fraction: f64,
    /// Neighbour-list skin as a fraction of d_p: pairs are listed up to the interaction range plus
    /// this, and the list is rebuilt when a particle has moved half of it.
    pub skin_over_dp: f64,
    /// Slip speed (m/s) below which Coulomb friction (2.11) is scaled down linearly to zero,
    /// so that a sticking contact does not chatter; 0 gives the discontinuous law as written.
    pub slip_regularization: f64,
}

impl Default for DemParams {
    fn default() -> Self {
        DemParams {
            restitution: 0.9,
            friction: 0.1,
            real_stiffness: 7000.0,
            stiffness_ratio: 700.0,
            stiffness: None,
            collision_time: None,
            cohesion: Cohesion::Gu { hamaker: 1e-20 },
            s_min: 1e-9,
            s_max_over_dp: 0.25,
            collision_steps: 20.0,
            response_time_fraction: 0.1,
            advection_fraction: 0.1,
            skin_over_dp: 0.1,
            slip_regularization: 1e-6,
        }
    }
}

impl DemParams {
    /// Checks every field; the error names the field, its value and the allowed range.
    pub fn validate(&self) -> Result<(), DemError> {
        check_range("restitution", self.restitution, 0.0, 1.0, "0 < e <= 1")?;
        if !(self.friction.is_finite() && (0.0..=10.0).contains(&self.friction)) {
            return Err(DemError::InvalidParameter {
                name: "friction",
                value: self.friction,
                allowed: "0 <= mu_f <= 10",
            });
        }
        check_range(
            "real_stiffness",
            self.real_stiffness,
            0.0,
            1e12,
            "0 < k_r <= 1e12 N/m",
        )?;
        check_range(
            "stiffness_ratio",
            self.stiffness_ratio,
            0.0,
            1e12,
            "0 < k_r/k <= 1e12 (use >= 1)",
        )?;
        if let Some(k) = self.stiffness {
            check_range("stiffness", k, 0.0, 1e12, "0 < k <= 1e12 N/m")?;
        }
        if let Some(t) = self.collision_time {
            check_range("collision_time", t, 0.0, 1.0, "0 < tau_col <= 1 s")?;
        }
        self.cohesion.validate()?;
        check_range("s_min", self.s_min, 0.0, 1e-6, "0 < s_min <= 1e-6 m")?;
        check_range(
            "s_max_over_dp",
            self.s_max_over_dp,
            0.0,
            10.0,
            "0 < s_max/d_p <= 10",
        )?;
        check_range(
            "collision_steps",
            self.collision_steps,
            1.0 - 1e-12,
            1e6,
            "1 <= tau_col/dt_p <= 1e6",
        )?;
        check_range(
            "response_time_fraction",
            self.response_time_fraction,
            0.0,
            1.0,
            "0 < fraction <= 1",
        )?;
        check_range(
            "advection_fraction",
            self.advection_fraction,
            0.0,
            1.0,
            "0 < fraction <= 1",
        )?;
        check_range(
            "skin_over_dp",
            self.skin_over_dp,
            0.0,
            10.0,
            "0 < skin/d_p <= 10",
        )?;
        if !(self.slip_regularization.is_finite() && self.slip_regularization >= 0.0) {
            return Err(DemError::InvalidParameter {
                name: "slip_regularization",
                value: self.slip_regularization,
                allowed: ">= 0 m/s",
            });
        }
        Ok(())
    }

    /// The simulated spring stiffness k (N/m): from `collision_time` by (2.10) with the pair mass
    /// m_p/2 of the lightest particle `m_min`, else `stiffness`, else k_r / (k_r/k).
    pub fn spring_stiffness(&self, m_min: f64) -> f64 {
        if let Some(tau) = self.collision_time {
            let ln_e = self.restitution.ln();
            m_min / (2.0 * tau * tau) * (std::f64::consts::PI.powi(2) + ln_e * ln_e)
        } else if let Some(k) = self.stiffness {
            k
        } else {
            self.real_stiffness / self.stiffness_ratio
        }
    }

    /// The damping coefficient zeta of (2.9) for a pair of reduced mass `m_pair`
    /// (m_p/2 for equal particles): zeta = -2 ln e sqrt(k m_pair) / sqrt(pi^2 + ln^2 e).
    pub fn damping(&self, k: f64, m_pair: f64) -> f64 {
        let ln_e = self.restitution.ln();
        -2.0 * ln_e * (k * m_pair).sqrt() / (std::f64::consts::PI.powi(2) + ln_e * ln_e).sqrt()
    }

    /// The duration of a linear spring-dashpot collision with stiffness `k` and reduced mass
    /// `m_pair`: tau_col = sqrt(m_pair (pi^2 + ln^2 e) / k), the inverse of (2.10).
    pub fn collision_duration(&self, k: f64, m_pair: f64) -> f64 {
        let ln_e = self.restitution.ln();
        (m_pair * (std::f64::consts::PI.powi(2) + ln_e * ln_e) / k).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_the_paper() {
        let p = DemParams::default();
        p.validate().unwrap();
        assert_eq!(p.spring_stiffness(1.0), 10.0);
        assert_eq!(p.restitution, 0.9);
        assert_eq!(p.friction, 0.1);
    }

    #[test]
    fn stiffness_and_collision_time_are_inverse() {
        let p = DemParams {
            collision_time: Some(2e-7),
            ..DemParams::default()
        };
        let m = 1.1e-11;
        let k = p.spring_stiffness(m);
        assert!((p.collision_duration(k, m / 2.0) - 2e-7).abs() < 1e-20);
    }

    #[test]
    fn bad_values_name_the_field() {
        let p = DemParams {
            restitution: 1.5,
            ..DemParams::default()
        };
        let msg = p.validate().unwrap_err().to_string();
        assert!(
            msg.contains("restitution") && msg.contains("0 < e <= 1"),
            "{msg}"
        );
        let msg = Cohesion::gu(-1.0).unwrap_err().to_string();
        assert!(msg.contains("cohesion.hamaker"), "{msg}");
    }
}
