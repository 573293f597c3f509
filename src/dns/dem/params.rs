//! Parameters of the particle phase (paper section 2.3) and the errors of the DEM solver.
//!
//! [`DemParams::default()`] is the paper's configuration: restitution e = 0.9, friction
//! mu_f = 0.1, the soft spring k = k_r / 700 with k_r = 7000 N/m (so k = 10 N/m), the
//! Gu, Ozel & Sundaresan (2016) cohesion model with A = 1e-20 J, s_min = 1 nm and s_max = d_p/4,
//! and the particle step bounded by tau_col / 20, tau_p / 10 and d_p / (10 |v_p|) (section 2.5).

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

pub use super::cohesion::Cohesion;
use super::cohesion::check_range;
use super::cohesion::jkr::{DEFAULT_POISSON_RATIO, DEFAULT_YOUNGS_MODULUS};

/// Parameters of the particle phase. Every modelling choice of section 2.3 is a field here.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "legacy::DemParamsFile")]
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
    /// The cohesion law ([`Cohesion`]): "gu" (default, the paper's), "hamaker", "jkr" or
    /// "none". Each law reads the fields below that it needs and checks them.
    pub cohesion: Cohesion,
    /// Hamaker constant A, J (hamaker, gu; jkr when `surface_energy` is not given). 1e-20 J.
    pub hamaker: f64,
    /// Surface energy gamma, J/m^2 (jkr). Default: A / (24 pi delta^2) of `hamaker`, delta =
    /// 0.165 nm (section 2.1).
    pub surface_energy: Option<f64>,
    /// Young's modulus E_s of the particle material, Pa (jkr): 7e10, a silica glass.
    pub youngs_modulus: f64,
    /// Poisson ratio of the particle material (jkr): 0.25, a silica glass.
    pub poisson_ratio: f64,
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
            cohesion: Cohesion::Gu,
            hamaker: 1e-20,
            surface_energy: None,
            youngs_modulus: DEFAULT_YOUNGS_MODULUS,
            poisson_ratio: DEFAULT_POISSON_RATIO,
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

/// Reading [`DemParams`] as written before the cohesion parameters became fields of their own:
/// `"cohesion": {"model": "gu", "hamaker": 1e-20}` (as in the aggregate files of `gtab pack`)
/// reads as `"cohesion": "gu", "hamaker": 1e-20`.
mod legacy {
    use super::{Cohesion, DemParams};
    use serde::Deserialize;

    /// The cohesion entry: a law's name, or the earlier table.
    #[derive(Deserialize)]
    #[serde(untagged)]
    pub enum CohesionEntry {
        /// `"gu"`.
        Name(Cohesion),
        /// `{"model": "gu", "hamaker": 1e-20}`.
        Table(CohesionTable),
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct CohesionTable {
        model: Cohesion,
        hamaker: Option<f64>,
        surface_energy: Option<f64>,
        young_modulus: Option<f64>,
        poisson_ratio: Option<f64>,
    }

    /// [`DemParams`] as a file holds it: every field optional.
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct DemParamsFile {
        restitution: Option<f64>,
        friction: Option<f64>,
        real_stiffness: Option<f64>,
        stiffness_ratio: Option<f64>,
        #[serde(default)]
        stiffness: Option<f64>,
        #[serde(default)]
        collision_time: Option<f64>,
        cohesion: Option<CohesionEntry>,
        hamaker: Option<f64>,
        #[serde(default)]
        surface_energy: Option<f64>,
        youngs_modulus: Option<f64>,
        poisson_ratio: Option<f64>,
        s_min: Option<f64>,
        s_max_over_dp: Option<f64>,
        collision_steps: Option<f64>,
        response_time_fraction: Option<f64>,
        advection_fraction: Option<f64>,
        skin_over_dp: Option<f64>,
        slip_regularization: Option<f64>,
    }

    impl TryFrom<DemParamsFile> for DemParams {
        type Error = String;

        fn try_from(f: DemParamsFile) -> Result<Self, String> {
            let d = DemParams::default();
            let mut p = DemParams {
                restitution: f.restitution.unwrap_or(d.restitution),
                friction: f.friction.unwrap_or(d.friction),
                real_stiffness: f.real_stiffness.unwrap_or(d.real_stiffness),
                stiffness_ratio: f.stiffness_ratio.unwrap_or(d.stiffness_ratio),
                stiffness: f.stiffness,
                collision_time: f.collision_time,
                cohesion: d.cohesion,
                hamaker: f.hamaker.unwrap_or(d.hamaker),
                surface_energy: f.surface_energy,
                youngs_modulus: f.youngs_modulus.unwrap_or(d.youngs_modulus),
                poisson_ratio: f.poisson_ratio.unwrap_or(d.poisson_ratio),
                s_min: f.s_min.unwrap_or(d.s_min),
                s_max_over_dp: f.s_max_over_dp.unwrap_or(d.s_max_over_dp),
                collision_steps: f.collision_steps.unwrap_or(d.collision_steps),
                response_time_fraction: f
                    .response_time_fraction
                    .unwrap_or(d.response_time_fraction),
                advection_fraction: f.advection_fraction.unwrap_or(d.advection_fraction),
                skin_over_dp: f.skin_over_dp.unwrap_or(d.skin_over_dp),
                slip_regularization: f.slip_regularization.unwrap_or(d.slip_regularization),
            };
            match f.cohesion {
                None => {}
                Some(CohesionEntry::Name(c)) => p.cohesion = c,
                Some(CohesionEntry::Table(t)) => {
                    let twice = [
                        (t.hamaker.is_some() && f.hamaker.is_some(), "hamaker"),
                        (
                            t.surface_energy.is_some() && f.surface_energy.is_some(),
                            "surface_energy",
                        ),
                        (
                            t.young_modulus.is_some() && f.youngs_modulus.is_some(),
                            "youngs_modulus",
                        ),
                        (
                            t.poisson_ratio.is_some() && f.poisson_ratio.is_some(),
                            "poisson_ratio",
                        ),
                    ];
                    if let Some((_, key)) = twice.iter().find(|(both, _)| *both) {
                        return Err(format!(
                            "`{key}` is given both in the `cohesion` table and as a field"
                        ));
                    }
                    p.cohesion = t.model;
                    p.hamaker = t.hamaker.unwrap_or(p.hamaker);
                    p.surface_energy = t.surface_energy.or(p.surface_energy);
                    p.youngs_modulus = t.young_modulus.unwrap_or(p.youngs_modulus);
                    p.poisson_ratio = t.poisson_ratio.unwrap_or(p.poisson_ratio);
                }
            }
            Ok(p)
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
            1.0 - 1e-12,
            1e12,
            "1 <= k_r/k <= 1e12 (the simulated spring is not stiffer than the real one)",
        )?;
        if let Some(k) = self.stiffness {
            check_range("stiffness", k, 0.0, 1e12, "0 < k <= 1e12 N/m")?;
        }
        if let Some(t) = self.collision_time {
            check_range("collision_time", t, 0.0, 1.0, "0 < tau_col <= 1 s")?;
        }
        self.cohesion.validate(self)?;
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
    fn the_earlier_cohesion_table_reads_as_the_fields() {
        let old: DemParams = serde_json::from_str(
            r#"{"restitution": 0.8, "cohesion": {"model": "hamaker", "hamaker": 3e-20}}"#,
        )
        .unwrap();
        let new: DemParams = serde_json::from_str(
            r#"{"restitution": 0.8, "cohesion": "hamaker", "hamaker": 3e-20}"#,
        )
        .unwrap();
        assert_eq!(old, new);
        assert_eq!(
            (new.cohesion, new.hamaker, new.friction),
            (Cohesion::Hamaker, 3e-20, 0.1)
        );
        let jkr: DemParams = serde_json::from_str(
            r#"{"cohesion": {"model": "jkr", "surface_energy": 0.1, "young_modulus": 1e9, "poisson_ratio": 0.3}}"#,
        )
        .unwrap();
        assert_eq!(
            (jkr.surface_energy, jkr.youngs_modulus, jkr.poisson_ratio),
            (Some(0.1), 1e9, 0.3)
        );
        // What is written reads back; unknown keys and a value given twice are errors.
        let text = serde_json::to_string(&jkr).unwrap();
        assert_eq!(serde_json::from_str::<DemParams>(&text).unwrap(), jkr);
        assert!(serde_json::from_str::<DemParams>(r#"{"restitutoin": 0.8}"#).is_err());
        let e = serde_json::from_str::<DemParams>(
            r#"{"hamaker": 1e-20, "cohesion": {"model": "gu", "hamaker": 2e-20}}"#,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("hamaker"), "{e}");
    }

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
        let p = DemParams {
            hamaker: -1.0,
            ..DemParams::default()
        };
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains("`hamaker`"), "{msg}");
    }
}
