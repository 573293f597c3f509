//! Synthetic "DNS" results made by the G-TAB model itself with known coefficients and optional
//! noise: the round-trip tests of the calibrator, and the `runner = "model"` campaigns that
//! exercise the sweep, resume and Slurm machinery in seconds instead of DNS hours.
//!
//! A model case file (what `gtab sweep --model-case CASE.toml --out DIR` reads):
//! ```toml
//! label = "re64_ad_eta1.2"          # optional
//! [particle]                        # d_p, rho_p, e; cohesion as hamaker (J), adhesion_number or ad_eta
//! diameter = 2e-5
//! density = 2650.0
//! ad_eta = 1.2
//! [aggregate]
//! diameter_over_dp = 20.0           # or diameter (m); solid_fraction optional (0.6)
//! [fluid]                           # defaults: air, rho = 1.2, nu = 1.5e-5
//! [turbulence]
//! re_lambda = 64                    # a paper condition (30, 43, 64), or u_rms and eta
//! [coefficients]                    # the truth (defaults: the paper's)
//! [noise]
//! relative = 0.05                   # lognormal scatter of t_br, rate and Theta
//! seed = 7
//! ```
//! Its result.json has the keys of `gtab simulate`'s (see [`super::sweep::read_result`]) plus
//! `"synthetic": true`.

use super::dataset::DataRow;
use crate::model::{Aggregate, Case, Coefficients, Fluid, Particle, Turbulence, predict};
use rand::{RngExt, SeedableRng};
use serde::Deserialize;
use std::path::Path;

/// The `[particle]` table of a model case.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynParticle {
    /// d_p (m), default 20 um.
    #[serde(default = "d_dp")]
    pub diameter: f64,
    /// rho_p (kg/m^3), default 2650.
    #[serde(default = "d_rho_p")]
    pub density: f64,
    /// e, default 0.9.
    #[serde(default = "d_e")]
    pub restitution: f64,
    /// Hamaker constant A (J).
    pub hamaker: Option<f64>,
    /// Adhesion number Ad = 2 gamma/(rho_p u_rms^2 d_p) (sets A); the DNS case's key. The
    /// earlier `ad` is read with a deprecation message.
    #[serde(alias = "ad")]
    pub adhesion_number: Option<f64>,
    /// Turbulent adhesion number Ad_eta = gamma/(rho_p u_rms^2 eta) (sets A).
    pub ad_eta: Option<f64>,
}

/// The `[aggregate]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynAggregate {
    /// D (m).
    pub diameter: Option<f64>,
    /// D/d_p; the DNS case's key. The earlier `d_over_dp` is read with a deprecation message.
    #[serde(alias = "d_over_dp")]
    pub diameter_over_dp: Option<f64>,
    /// phi.
    pub solid_fraction: Option<f64>,
}

/// The `[turbulence]` table.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SynTurbulence {
    /// One of the paper's conditions (30, 43, 64).
    pub re_lambda: Option<f64>,
    /// u_rms (m/s), with eta.
    pub u_rms: Option<f64>,
    /// eta (m), with u_rms.
    pub eta: Option<f64>,
}

/// The `[noise]` table.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SynNoise {
    /// Standard deviation of ln(value) for t_br, the rate and Theta.
    #[serde(default)]
    pub relative: f64,
    /// Random seed.
    #[serde(default)]
    pub seed: u64,
}

/// A model case file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SyntheticCase {
    /// Label copied into result.json.
    #[serde(default)]
    pub label: Option<String>,
    /// Particles.
    pub particle: SynParticle,
    /// Aggregate.
    pub aggregate: SynAggregate,
    /// Fluid (default air).
    #[serde(default)]
    pub fluid: Option<Fluid>,
    /// Turbulence.
    #[serde(default)]
    pub turbulence: SynTurbulence,
    /// The true coefficients.
    #[serde(default)]
    pub coefficients: Coefficients,
    /// Noise.
    #[serde(default)]
    pub noise: SynNoise,
    /// FNV-1a hash of the case file's text, mixed into the noise seed so that the cases of one
    /// campaign (same `noise.seed`) get independent scatter.
    #[serde(skip)]
    pub content_hash: u64,
}

fn d_dp() -> f64 {
    20e-6
}
fn d_rho_p() -> f64 {
    2650.0
}
fn d_e() -> f64 {
    0.9
}

/// The surface-energy distance delta of gamma = A/(24 pi delta^2) (section 2.1).
const DELTA: f64 = crate::model::groups::SURFACE_ENERGY_DISTANCE;

/// The earlier spellings of a model case's keys found in `text` (the DNS case's names replace
/// them), one deprecation message each.
pub fn deprecated_keys(text: &str) -> Vec<String> {
    let Ok(t) = toml::from_str::<toml::Table>(text) else {
        return Vec::new();
    };
    [
        ("particle", "ad", "adhesion_number"),
        ("aggregate", "d_over_dp", "diameter_over_dp"),
    ]
    .iter()
    .filter(|(tab, old, _)| t.get(*tab).and_then(|v| v.get(*old)).is_some())
    .map(|(tab, old, new)| {
        format!("the key `{tab}.{old}` is deprecated: write `{tab}.{new}`; `{tab}.{old}` is still read in this release")
    })
    .collect()
}

impl SyntheticCase {
    /// Parses a model case file; errors name the file and the key.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut c: SyntheticCase =
            toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        for w in deprecated_keys(&text) {
            eprintln!("warning: model case {}: {w}", path.display());
        }
        c.content_hash = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        });
        Ok(c)
    }

    /// The validated G-TAB case.
    pub fn case(&self) -> Result<Case, String> {
        let fluid = self.fluid.unwrap_or_default();
        let t = &self.turbulence;
        let turb = match (t.re_lambda, t.u_rms, t.eta) {
            (Some(re), None, None) => crate::model::paper_turbulence(re).ok_or_else(|| {
                format!("turbulence.re_lambda = {re}: must be one of the paper's 30, 43, 64 (or give u_rms and eta)")
            })?,
            (None, Some(u), Some(eta)) => Turbulence::from_urms_eta(u, eta, fluid.kinematic_viscosity)
                .map_err(|e| e.to_string())?,
            _ => return Err("turbulence: give re_lambda alone, or u_rms and eta".into()),
        };
        let p = &self.particle;
        let gamma_unit = 24.0 * std::f64::consts::PI * DELTA * DELTA;
        let hamaker = match (p.hamaker, p.adhesion_number, p.ad_eta) {
            (Some(a), None, None) => a,
            (None, Some(ad), None) => {
                ad * p.density * turb.u_rms.powi(2) * p.diameter / 2.0 * gamma_unit
            }
            (None, None, Some(ad_eta)) => {
                ad_eta * p.density * turb.u_rms.powi(2) * turb.eta * gamma_unit
            }
            _ => {
                return Err(
                    "particle: give exactly one of hamaker, adhesion_number, ad_eta".into(),
                );
            }
        };
        let d = match (self.aggregate.diameter, self.aggregate.diameter_over_dp) {
            (Some(d), None) => d,
            (None, Some(r)) => r * p.diameter,
            _ => return Err("aggregate: give exactly one of diameter, diameter_over_dp".into()),
        };
        Case::new(
            Particle {
                diameter: p.diameter,
                density: p.density,
                hamaker,
                restitution: p.restitution,
                youngs_modulus: None,
            },
            Aggregate {
                diameter: d,
                solid_fraction: Some(self.aggregate.solid_fraction.unwrap_or(0.6)),
                max_solid_fraction: None,
                particles: None,
            },
            fluid,
            turb,
        )
        .map_err(|e| e.to_string())
    }

    /// The result.json of this case (the model's prediction with the noise applied).
    pub fn result_json(&self) -> Result<serde_json::Value, String> {
        let case = self.case()?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.noise.seed ^ self.content_hash);
        let mut factor = || {
            let s = self.noise.relative;
            if s > 0.0 {
                // Box-Muller.
                let u1: f64 = 1.0 - rng.random::<f64>();
                let u2: f64 = rng.random::<f64>();
                (s * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()).exp()
            } else {
                1.0
            }
        };
        let (row, extra) = model_row(&case, &self.coefficients, &mut factor);
        let p = &row;
        let outcome = match p.outcome() {
            super::dataset::Outcome::Instantaneous => "instantaneous",
            super::dataset::Outcome::Delayed => "delayed",
            super::dataset::Outcome::None => "none",
        };
        Ok(serde_json::json!({
            "outcome": outcome,
            "t_br": if p.t_br.is_finite() { Some(p.t_br) } else { None },
            "t_br_over_tau_f": if p.t_br.is_finite() { Some(p.t_br / extra.tau_f) } else { None },
            "breakup_rate": p.breakup_rate,
            "breakup_rate_tau_p": p.breakup_rate.map(|r| r * extra.tau_p),
            "re_lambda": p.re_lambda,
            "u_rms": p.u_rms,
            "eta": p.eta,
            "tau_f": extra.tau_f,
            "tau_p": extra.tau_p,
            "ad": extra.ad,
            "ad_eta": extra.ad_eta,
            "re_d": extra.re_d,
            "n_p": case.particles(),
            "hamaker": p.hamaker,
            "wall_seconds": 0.0,
            "particle_diameter": p.particle_diameter,
            "particle_density": p.particle_density,
            "aggregate_diameter": p.aggregate_diameter,
            "fluid_density": p.fluid_density,
            "kinematic_viscosity": p.kinematic_viscosity,
            "restitution": p.restitution,
            "solid_fraction": p.solid_fraction,
            "granular_temperature": p.granular_temperature,
            "label": self.label,
            "synthetic": true,
        }))
    }
}

/// Groups reported alongside a model row.
#[derive(Debug, Clone, Copy)]
pub struct RowGroups {
    /// tau_f (s).
    pub tau_f: f64,
    /// tau_p (s).
    pub tau_p: f64,
    /// Ad.
    pub ad: f64,
    /// Ad_eta.
    pub ad_eta: f64,
    /// Re_D.
    pub re_d: f64,
}

/// The dataset row the model predicts for `case` with coefficients `c`; t_br, the breakup rate
/// and Theta are multiplied by successive values of `factor` (noise; `|| 1.0` for none).
pub fn model_row(
    case: &Case,
    c: &Coefficients,
    factor: &mut dyn FnMut() -> f64,
) -> (DataRow, RowGroups) {
    let pr = predict(case, c);
    let g = pr.groups;
    let t_br = match pr.t_br {
        Some(t) => t * factor(),
        None => f64::INFINITY,
    };
    let rate = (pr.breakup_rate > 0.0).then(|| pr.breakup_rate * factor());
    let theta = pr.closures.granular_temperature * factor();
    let p = case.particle();
    let row = DataRow {
        particle_diameter: p.diameter,
        particle_density: p.density,
        hamaker: p.hamaker,
        aggregate_diameter: case.aggregate_diameter(),
        fluid_density: case.fluid().density,
        kinematic_viscosity: case.fluid().kinematic_viscosity,
        u_rms: case.turbulence().u_rms,
        eta: case.turbulence().eta,
        t_br,
        restitution: Some(p.restitution),
        solid_fraction: Some(case.solid_fraction()),
        max_solid_fraction: Some(case.max_solid_fraction()),
        breakup_rate: rate,
        granular_temperature: Some(theta),
        re_lambda: Some(g.re_lambda),
        end_time: None,
        label: None,
    };
    (
        row,
        RowGroups {
            tau_f: g.tau_f,
            tau_p: g.tau_p,
            ad: g.ad,
            ad_eta: g.ad_eta,
            re_d: g.re_d,
        },
    )
}

/// A synthetic dataset over the paper's conditions: Re_lambda in {30, 43, 64}, D/d_p in
/// `d_over_dp`, Ad_eta in `ad_eta`, made by the model with coefficients `truth` and lognormal
/// noise of relative size `noise` (seeded).
pub fn paper_grid(
    truth: &Coefficients,
    ad_eta: &[f64],
    d_over_dp: &[f64],
    noise: f64,
    seed: u64,
) -> Vec<DataRow> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut factor = move || {
        if noise > 0.0 {
            let u1: f64 = 1.0 - rng.random::<f64>();
            let u2: f64 = rng.random::<f64>();
            (noise * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()).exp()
        } else {
            1.0
        }
    };
    let mut rows = Vec::new();
    for re in [30.0, 43.0, 64.0] {
        for &dd in d_over_dp {
            for &a in ad_eta {
                let case = SyntheticCase {
                    label: None,
                    particle: SynParticle {
                        diameter: 20e-6,
                        density: 2650.0,
                        restitution: 0.9,
                        hamaker: None,
                        adhesion_number: None,
                        ad_eta: Some(a),
                    },
                    aggregate: SynAggregate {
                        diameter: None,
                        diameter_over_dp: Some(dd),
                        solid_fraction: None,
                    },
                    fluid: None,
                    turbulence: SynTurbulence {
                        re_lambda: Some(re),
                        ..Default::default()
                    },
                    coefficients: *truth,
                    noise: SynNoise::default(),
                    content_hash: 0,
                }
                .case()
                .expect("the paper's conditions are valid");
                let (mut row, _) = model_row(&case, truth, &mut factor);
                row.label = Some(format!("re{re}_d{dd}_ad_eta{a}"));
                rows.push(row);
            }
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_earlier_model_case_keys_are_read_with_messages() {
        let old =
            "[particle]\nad = 1.5\n[aggregate]\nd_over_dp = 20\n[turbulence]\nre_lambda = 64\n";
        let new = "[particle]\nadhesion_number = 1.5\n[aggregate]\ndiameter_over_dp = 20\n\
                   [turbulence]\nre_lambda = 64\n";
        let a: SyntheticCase = toml::from_str(old).unwrap();
        let b: SyntheticCase = toml::from_str(new).unwrap();
        assert_eq!(a.case().unwrap(), b.case().unwrap());
        assert_eq!(b.aggregate.diameter_over_dp, Some(20.0));
        let w = deprecated_keys(old);
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(
            w[0].contains("particle.adhesion_number")
                && w[1].contains("aggregate.diameter_over_dp")
        );
        assert!(deprecated_keys(new).is_empty());
    }

    #[test]
    fn ad_eta_input_gives_that_ad_eta() {
        let rows = paper_grid(&Coefficients::default(), &[0.3, 1.2, 2.5], &[10.0], 0.0, 1);
        assert_eq!(rows.len(), 9);
        for r in &rows {
            let case = super::super::loss::row_case(r).unwrap();
            let g = crate::model::Groups::new(&case);
            let want: f64 = r
                .label
                .as_ref()
                .unwrap()
                .rsplit("ad_eta")
                .next()
                .unwrap()
                .parse()
                .unwrap();
            assert!((g.ad_eta / want - 1.0).abs() < 1e-12);
        }
        assert_eq!(rows[0].t_br, 0.0);
        assert!(rows[2].t_br.is_infinite());
    }
}
