//! Total-effect indices of the G-TAB model's predictions over its coefficients, the
//! turbulence and the material inputs, each drawn uniformly or log-uniformly in a range around
//! a case file (Monte Carlo, [`super::jansen`]).
//!
//! The ranges file (TOML) has one table per input that varies; the others keep the case's value:
//!
//! ```toml
//! samples = 4096         # optional: N base samples (N (d + 2) predictions)
//! seed = 1               # optional
//! [c_f]
//! min = 0.4
//! max = 1.6
//! scale = "log"          # or "linear" (the default)
//! [u_rms]                # m/s
//! min = 1.5
//! max = 3.5
//! ```
//!
//! Inputs: `c_f`, `c_k`, `c_d`, `c_b` (the coefficients), `hamaker` (A, J), `u_rms` (m/s),
//! `eta` (m), `particle_diameter` (d_p, m), `particle_density` (rho_p, kg/m^3),
//! `aggregate_diameter` (D, m), `solid_fraction` (phi). Unknown keys are errors.

use super::jansen::{JansenIndices, SaltelliDesign, jansen_total_indices};
use super::{Qoi, SensitivityError, transformed_breakup_time};
use crate::model::case_file::{CaseFile, TurbulenceTable};
use crate::model::{Coefficients, Regime, predict};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// An input of the model that a ranges file can vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ModelInput {
    /// C_F of (4.2).
    CF,
    /// C_k of (4.3).
    CK,
    /// C_d of (4.4).
    CD,
    /// C_b of (4.7).
    CB,
    /// Hamaker constant A (J).
    Hamaker,
    /// u_rms (m/s).
    URms,
    /// Kolmogorov length eta (m).
    Eta,
    /// Particle diameter d_p (m).
    ParticleDiameter,
    /// Particle density rho_p (kg/m^3).
    ParticleDensity,
    /// Aggregate diameter D (m).
    AggregateDiameter,
    /// Solid fraction phi of the aggregate.
    SolidFraction,
}

impl ModelInput {
    /// Every input, in the order of the results.
    pub const ALL: [ModelInput; 11] = [
        ModelInput::CF,
        ModelInput::CK,
        ModelInput::CD,
        ModelInput::CB,
        ModelInput::Hamaker,
        ModelInput::URms,
        ModelInput::Eta,
        ModelInput::ParticleDiameter,
        ModelInput::ParticleDensity,
        ModelInput::AggregateDiameter,
        ModelInput::SolidFraction,
    ];

    /// The key in the ranges file (and in the JSON).
    pub fn name(&self) -> &'static str {
        match self {
            ModelInput::CF => "c_f",
            ModelInput::CK => "c_k",
            ModelInput::CD => "c_d",
            ModelInput::CB => "c_b",
            ModelInput::Hamaker => "hamaker",
            ModelInput::URms => "u_rms",
            ModelInput::Eta => "eta",
            ModelInput::ParticleDiameter => "particle_diameter",
            ModelInput::ParticleDensity => "particle_density",
            ModelInput::AggregateDiameter => "aggregate_diameter",
            ModelInput::SolidFraction => "solid_fraction",
        }
    }

    /// The paper's symbol, for tables and figures.
    pub fn symbol(&self) -> &'static str {
        match self {
            ModelInput::CF => "C_F",
            ModelInput::CK => "C_k",
            ModelInput::CD => "C_d",
            ModelInput::CB => "C_b",
            ModelInput::Hamaker => "A",
            ModelInput::URms => "u_rms",
            ModelInput::Eta => "eta",
            ModelInput::ParticleDiameter => "d_p",
            ModelInput::ParticleDensity => "rho_p",
            ModelInput::AggregateDiameter => "D",
            ModelInput::SolidFraction => "phi",
        }
    }

    /// The input of a ranges-file key.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|i| i.name() == name)
    }
}

/// How an input is drawn in its range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Uniform in [min, max].
    #[default]
    Linear,
    /// Uniform in [ln min, ln max] (min > 0): for inputs known to a factor rather than a margin.
    Log,
}

/// The range of one input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputRange {
    /// Lower end (SI).
    pub min: f64,
    /// Upper end (SI); equal to `min` holds the input fixed (flagged, index 0).
    pub max: f64,
    /// Linear or log.
    #[serde(default)]
    pub scale: Scale,
}

impl InputRange {
    /// The value at u in [0, 1).
    pub fn at(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Linear => self.min + u * (self.max - self.min),
            Scale::Log => (self.min.ln() + u * (self.max.ln() - self.min.ln())).exp(),
        }
    }

    /// The range has one value.
    pub fn is_degenerate(&self) -> bool {
        self.min == self.max
    }
}

/// A ranges file: the inputs that vary, and optional sampling settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRanges {
    /// The inputs that vary, in the order of [`ModelInput::ALL`].
    pub inputs: Vec<(ModelInput, InputRange)>,
    /// N base samples, if the file sets it.
    pub samples: Option<usize>,
    /// The seed, if the file sets it.
    pub seed: Option<u64>,
}

impl ModelRanges {
    /// Parses TOML text; `name` (the file's path) prefixes every error.
    pub fn from_toml_str(text: &str, name: &str) -> Result<Self, SensitivityError> {
        let err = |message: String| SensitivityError::Ranges {
            path: name.to_string(),
            message,
        };
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| err(e.to_string()))?;
        let allowed = || {
            let mut v: Vec<&str> = ModelInput::ALL.iter().map(|i| i.name()).collect();
            v.extend(["samples", "seed"]);
            v.join(", ")
        };
        let mut inputs = Vec::new();
        let (mut samples, mut seed) = (None, None);
        for (key, value) in &table {
            match key.as_str() {
                "samples" => {
                    samples = Some(value.as_integer().filter(|&n| n >= 2).ok_or_else(|| {
                        err(format!("key `samples` = {value}: must be an integer >= 2"))
                    })? as usize)
                }
                "seed" => {
                    seed = Some(value.as_integer().filter(|&n| n >= 0).ok_or_else(|| {
                        err(format!("key `seed` = {value}: must be an integer >= 0"))
                    })? as u64)
                }
                _ => {
                    let input = ModelInput::from_name(key).ok_or_else(|| {
                        err(format!("unknown key `{key}` (allowed: {})", allowed()))
                    })?;
                    let r: InputRange = value
                        .clone()
                        .try_into()
                        .map_err(|e: toml::de::Error| err(format!("[{key}]: {}", e.message())))?;
                    check_range(key, &r).map_err(err)?;
                    inputs.push((input, r));
                }
            }
        }
        if inputs.is_empty() {
            return Err(err(format!(
                "no input varies: give at least one table [NAME] with min and max (NAME one of: {})",
                ModelInput::ALL.map(|i| i.name()).join(", ")
            )));
        }
        inputs.sort_by_key(|(i, _)| *i);
        Ok(ModelRanges {
            inputs,
            samples,
            seed,
        })
    }

    /// Reads a ranges file.
    pub fn load(path: &Path) -> Result<Self, SensitivityError> {
        let text = std::fs::read_to_string(path).map_err(|source| SensitivityError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }
}

fn check_range(key: &str, r: &InputRange) -> Result<(), String> {
    if !(r.min.is_finite() && r.max.is_finite()) || r.min > r.max {
        return Err(format!(
            "[{key}]: min = {:e}, max = {:e}: must be finite with min <= max",
            r.min, r.max
        ));
    }
    if r.scale == Scale::Log && r.min <= 0.0 {
        return Err(format!(
            "[{key}]: min = {:e} with scale = \"log\": must be > 0",
            r.min
        ));
    }
    Ok(())
}

/// The indices of the model's QoIs.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSensitivity {
    /// The inputs that vary and their ranges.
    pub inputs: Vec<(ModelInput, InputRange)>,
    /// N.
    pub samples: usize,
    /// The seed.
    pub seed: u64,
    /// Predictions made, N (d + 2).
    pub evaluations: usize,
    /// The indices per QoI (in the order asked), inputs in the order of `inputs`.
    pub results: Vec<(Qoi, JansenIndices)>,
    /// t̄ of (A3), the mean finite t_br/tau_f over all predictions (`None`: no breakup).
    pub t_br_mean: Option<f64>,
    /// Regimes over the 2N points of A and B: instantaneous, delayed, none.
    pub regimes: [usize; 3],
}

/// Draws the inputs of `ranges` around the case `base` (coefficients `c`), predicts, and
/// computes the total-effect index of each input on each QoI of `qois`. t_br is t_br/tau_f
/// through (A3) (the oscillator never reaching y = 1 counts as no breakup), the rate is
/// dN_c/dt tau_p, the regime 0, 1, 2.
pub fn model_sensitivity(
    base: &CaseFile,
    c: &Coefficients,
    ranges: &ModelRanges,
    samples: usize,
    seed: u64,
    qois: &[Qoi],
) -> Result<ModelSensitivity, SensitivityError> {
    let (case0, _) = base
        .resolve()
        .map_err(|e| SensitivityError::Design(format!("the base case: {e}")))?;
    c.validate()
        .map_err(|e| SensitivityError::Design(format!("the base coefficients: {e}")))?;
    let t0 = *case0.turbulence();
    let mut file = base.clone();
    // One form of turbulence input, so that u_rms and eta can vary alone.
    file.turbulence = TurbulenceTable {
        u_rms: Some(t0.u_rms),
        eta: Some(t0.eta),
        ..Default::default()
    };
    let d = ranges.inputs.len();
    let design = SaltelliDesign::new(d, samples, seed)?;
    let mut u = vec![0.0; d];
    let n = design.len();
    let (mut s, mut rate, mut regime) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let mut regimes = [0usize; 3];
    for k in 0..n {
        design.point(k, &mut u);
        let mut f = file.clone();
        let mut ck = *c;
        for ((input, r), &uk) in ranges.inputs.iter().zip(&u) {
            let v = r.at(uk);
            match input {
                ModelInput::CF => ck.c_f = v,
                ModelInput::CK => ck.c_k = v,
                ModelInput::CD => ck.c_d = v,
                ModelInput::CB => ck.c_b = v,
                ModelInput::Hamaker => f.particle.hamaker = v,
                ModelInput::URms => f.turbulence.u_rms = Some(v),
                ModelInput::Eta => f.turbulence.eta = Some(v),
                ModelInput::ParticleDiameter => f.particle.diameter = v,
                ModelInput::ParticleDensity => f.particle.density = v,
                ModelInput::AggregateDiameter => f.aggregate.diameter = v,
                ModelInput::SolidFraction => f.aggregate.solid_fraction = Some(v),
            }
        }
        f.coefficients = Some(ck);
        let (case, ck) = f.resolve().map_err(|e| SensitivityError::Sample {
            sample: k,
            values: ranges
                .inputs
                .iter()
                .zip(&u)
                .map(|((i, r), &uk)| format!("{} = {:e}", i.name(), r.at(uk)))
                .collect::<Vec<_>>()
                .join(", "),
            message: e.to_string(),
        })?;
        let p = predict(&case, &ck);
        s.push(p.t_br_over_tau_f.unwrap_or(f64::INFINITY));
        rate.push(p.breakup_rate * p.groups.tau_p);
        let code = match p.regime {
            Regime::Instantaneous => 0,
            Regime::Delayed => 1,
            Regime::None => 2,
        };
        if k < 2 * samples {
            regimes[code] += 1;
        }
        regime.push(code as f64);
    }
    let (t_hat, t_br_mean) = transformed_breakup_time(&s);
    let mut results = Vec::new();
    for &q in qois {
        let y = match q {
            Qoi::TBr => &t_hat,
            Qoi::Rate => &rate,
            Qoi::Regime => &regime,
        };
        results.push((q, jansen_total_indices(&design, y)?));
    }
    Ok(ModelSensitivity {
        inputs: ranges.inputs.clone(),
        samples,
        seed,
        evaluations: n,
        results,
        t_br_mean,
        regimes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const CASE: &str = "[particle]\ndiameter = 20e-6\ndensity = 2650.0\nhamaker = 8e-19\n\
        [aggregate]\ndiameter = 400e-6\nsolid_fraction = 0.6\n[turbulence]\nu_rms = 2.4\neta = 25e-6\n";

    #[test]
    fn ranges_file_parses_and_names_bad_keys() {
        let r = ModelRanges::from_toml_str(
            "seed = 3\n[u_rms]\nmin = 1.0\nmax = 3.0\n[c_f]\nmin = 0.4\nmax = 1.6\nscale = \"log\"\n",
            "r.toml",
        )
        .unwrap();
        assert_eq!(r.inputs[0].0, ModelInput::CF);
        assert_eq!(r.inputs[0].1.scale, Scale::Log);
        assert!((r.inputs[0].1.at(0.5) - 0.8).abs() < 1e-12);
        assert_eq!(r.seed, Some(3));
        let e = |t: &str| {
            ModelRanges::from_toml_str(t, "r.toml")
                .unwrap_err()
                .to_string()
        };
        let m = e("[c_x]\nmin = 1.0\nmax = 2.0\n");
        assert!(
            m.starts_with("r.toml: unknown key `c_x` (allowed: c_f,"),
            "{m}"
        );
        let m = e("[c_f]\nmin = 1.0\nmaxi = 2.0\n");
        assert!(m.starts_with("r.toml: [c_f]: unknown field `maxi`"), "{m}");
        let m = e("[c_f]\nmin = 0.0\nmax = 2.0\nscale = \"log\"\n");
        assert!(
            m.contains("[c_f]: min = 0e0 with scale = \"log\": must be > 0"),
            "{m}"
        );
        assert!(e("[c_f]\nmin = 2.0\nmax = 1.0\n").contains("min <= max"));
        assert!(e("[c_f]\nmin = 1.0\nmax = 2.0\nscale = \"cubic\"\n").contains("[c_f]"));
        assert!(e("samples = 4\n").contains("no input varies"));
    }

    #[test]
    fn the_regime_does_not_depend_on_the_oscillator_coefficients() {
        // The regime is decided by Ad_eta against the thresholds, never by C_F, C_k, C_d, C_b:
        // their total indices on it must vanish exactly (A and AB_i give the same regime).
        let base = CaseFile::from_toml_str(CASE, "case.toml").unwrap();
        let ranges = ModelRanges::from_toml_str(
            "[c_f]\nmin = 0.4\nmax = 1.6\nscale = \"log\"\n[c_k]\nmin = 1e-4\nmax = 4e-4\n\
             [c_d]\nmin = 0.1\nmax = 0.5\n[c_b]\nmin = 1.0\nmax = 1.0\n\
             [hamaker]\nmin = 1e-19\nmax = 2e-18\nscale = \"log\"\n[u_rms]\nmin = 1.5\nmax = 3.5\n",
            "r.toml",
        )
        .unwrap();
        let qois = [Qoi::TBr, Qoi::Rate, Qoi::Regime];
        let r = model_sensitivity(&base, &Coefficients::default(), &ranges, 512, 1, &qois).unwrap();
        assert_eq!(r.evaluations, 512 * 8);
        let (t, rate, regime) = (&r.results[0].1, &r.results[1].1, &r.results[2].1);
        for i in 0..4 {
            assert_eq!(regime.total[i], 0.0, "{:?}", r.inputs[i].0);
        }
        // C_b held fixed: index 0 on every QoI.
        assert_eq!((t.total[3], rate.total[3]), (0.0, 0.0));
        // The cohesion and the turbulence decide the regime.
        assert!(
            regime.total[4] > 0.1 && regime.total[5] > 0.1,
            "{:?}",
            regime.total
        );
        assert!(t.total[0] > 0.0 && t.total[4] > 0.0);
        assert!(r.regimes.iter().sum::<usize>() == 1024 && r.regimes[1] > 0);
    }

    #[test]
    fn an_invalid_sample_names_its_values() {
        let base = CaseFile::from_toml_str(CASE, "case.toml").unwrap();
        let ranges =
            ModelRanges::from_toml_str("[solid_fraction]\nmin = 0.5\nmax = 0.7\n", "r.toml")
                .unwrap();
        let e = model_sensitivity(
            &base,
            &Coefficients::default(),
            &ranges,
            64,
            1,
            &[Qoi::Rate],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("solid_fraction = ") && e.contains("narrow the ranges"),
            "{e}"
        );
    }
}
