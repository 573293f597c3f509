//! The G-TAB coefficients (paper section 4) in one serde type, read and written as TOML, and the
//! named sets (presets) a file or a case can start from.

use super::error::ModelError;
use serde::{Deserialize, Serialize};

/// Model coefficients. Defaults are the paper's: C_F = 0.8, C_k = 2e-4, C_d = 0.3, C_b = 1
/// (figure 10), C_Theta = 0.2 (4.6), the rate constant 28 (4.15), Ad_eta,crit = 1.8 (figure 8)
/// and the instantaneous-breakup threshold Ad_eta = 0.5 (section 4); that set is also the preset
/// `"paper"` ([`Coefficients::preset`]).
///
/// A calibrated set written by `gtab calibrate` loads directly: other tables (such as the
/// uncertainties a fit adds under `[fit]`) are ignored, but an unknown key among the
/// coefficients (a misspelt `c_kk`) is an error, as a silently ignored coefficient would be.
/// A `preset = "NAME"` key starts from that named set; the other keys given replace its values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CoefficientsSpec")]
pub struct Coefficients {
    /// C_F of (4.2): turbulent forcing.
    pub c_f: f64,
    /// C_k of (4.3): cohesive restoring force.
    pub c_k: f64,
    /// C_d of (4.4): frictional damping by the solids viscosity.
    pub c_d: f64,
    /// C_b of (4.7): critical distortion, y = x/(C_b eta).
    pub c_b: f64,
    /// C_Theta of (4.6): granular temperature.
    pub c_theta: f64,
    /// The constant 28 of the breakup rate (4.15).
    pub rate_constant: f64,
    /// Ad_eta,crit (figure 8, 4.15): no breakup above it.
    pub ad_eta_crit: f64,
    /// Ad_eta at or below which breakup is instantaneous, t_br = 0 (section 4).
    pub ad_eta_instant: f64,
}

/// The coefficients as a file or a case writes them: an optional preset and any coefficient,
/// each replacing the preset's value (the paper's set without a preset).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CoefficientsSpec {
    preset: Option<String>,
    c_f: Option<f64>,
    c_k: Option<f64>,
    c_d: Option<f64>,
    c_b: Option<f64>,
    c_theta: Option<f64>,
    rate_constant: Option<f64>,
    ad_eta_crit: Option<f64>,
    ad_eta_instant: Option<f64>,
}

impl TryFrom<CoefficientsSpec> for Coefficients {
    type Error = ModelError;

    fn try_from(s: CoefficientsSpec) -> Result<Self, ModelError> {
        let base = match &s.preset {
            Some(name) => Coefficients::preset(name)?,
            None => Coefficients::default(),
        };
        Ok(Coefficients {
            c_f: s.c_f.unwrap_or(base.c_f),
            c_k: s.c_k.unwrap_or(base.c_k),
            c_d: s.c_d.unwrap_or(base.c_d),
            c_b: s.c_b.unwrap_or(base.c_b),
            c_theta: s.c_theta.unwrap_or(base.c_theta),
            rate_constant: s.rate_constant.unwrap_or(base.rate_constant),
            ad_eta_crit: s.ad_eta_crit.unwrap_or(base.ad_eta_crit),
            ad_eta_instant: s.ad_eta_instant.unwrap_or(base.ad_eta_instant),
        })
    }
}

impl Default for Coefficients {
    fn default() -> Self {
        Coefficients {
            c_f: 0.8,
            c_k: 2e-4,
            c_d: 0.3,
            c_b: 1.0,
            c_theta: 0.2,
            rate_constant: 28.0,
            ad_eta_crit: 1.8,
            ad_eta_instant: 0.5,
        }
    }
}

impl Coefficients {
    /// The names [`Coefficients::preset`] knows, the default first.
    pub const PRESETS: [&'static str; 1] = ["paper"];

    /// A named set: `"paper"`, the paper's (the default, see the type's docs).
    pub fn preset(name: &str) -> Result<Self, ModelError> {
        match name {
            "paper" => Ok(Coefficients::default()),
            _ => Err(ModelError::Parse(format!(
                "coefficients.preset = \"{name}\" is not a preset (allowed: {})",
                Coefficients::PRESETS.join(", ")
            ))),
        }
    }

    /// Checks every coefficient: all finite and > 0 (C_d >= 0), and
    /// `0 <= ad_eta_instant < ad_eta_crit`.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (key, v) in [
            ("coefficients.c_f", self.c_f),
            ("coefficients.c_k", self.c_k),
            ("coefficients.c_d", self.c_d),
            ("coefficients.c_b", self.c_b),
            ("coefficients.c_theta", self.c_theta),
            ("coefficients.rate_constant", self.rate_constant),
            ("coefficients.ad_eta_crit", self.ad_eta_crit),
            ("coefficients.ad_eta_instant", self.ad_eta_instant),
        ] {
            super::ranges::check(key, v)?;
        }
        if self.ad_eta_instant >= self.ad_eta_crit {
            return Err(ModelError::Inconsistent {
                field: "coefficients.ad_eta_instant",
                value: self.ad_eta_instant,
                reason: format!(
                    "must be below coefficients.ad_eta_crit = {}",
                    self.ad_eta_crit
                ),
            });
        }
        Ok(())
    }

    /// Parses TOML with the keys at the top level or in a `[coefficients]` table; missing keys
    /// take the paper's defaults. The result is validated.
    pub fn from_toml_str(text: &str) -> Result<Self, ModelError> {
        let mut value: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ModelError::Parse(e.to_string()))?;
        let table = match value.remove("coefficients") {
            Some(toml::Value::Table(t)) => t,
            Some(_) => return Err(ModelError::Parse("`coefficients` must be a table".into())),
            // At the top level the other tables (`[fit]`) are not coefficients.
            None => value.into_iter().filter(|(_, v)| !v.is_table()).collect(),
        };
        let c: Coefficients = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ModelError::Parse(e.to_string().trim().to_string()))?;
        c.validate()?;
        Ok(c)
    }

    /// Reads a coefficient file (see [`Coefficients::from_toml_str`]); errors name the file.
    pub fn load(path: &std::path::Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ModelError::Parse(format!("{}: {e}", path.display())))?;
        Self::from_toml_str(&text)
            .map_err(|e| ModelError::Parse(format!("{}: {e}", path.display())))
    }

    /// The TOML text of this set, under a `[coefficients]` table.
    pub fn to_toml_string(&self) -> String {
        #[derive(Serialize)]
        struct W<'a> {
            coefficients: &'a Coefficients,
        }
        toml::to_string(&W { coefficients: self }).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_round_trip_and_partial_files() {
        let c = Coefficients {
            c_k: 3.5e-4,
            ..Default::default()
        };
        let back = Coefficients::from_toml_str(&c.to_toml_string()).unwrap();
        assert_eq!(back, c);
        let partial = Coefficients::from_toml_str("c_d = 0.5\n").unwrap();
        assert_eq!(partial.c_d, 0.5);
        assert_eq!(partial.c_f, 0.8);
        let fit = "[coefficients]\nc_f = 0.7\n[fit]\nloss = 0.1\n";
        assert_eq!(Coefficients::from_toml_str(fit).unwrap().c_f, 0.7);
        let top = "c_f = 0.7\n[fit]\nloss = 0.1\n";
        assert_eq!(Coefficients::from_toml_str(top).unwrap().c_f, 0.7);
    }

    #[test]
    fn a_preset_is_the_start_and_given_keys_replace_its_values() {
        for name in Coefficients::PRESETS {
            let p = Coefficients::preset(name).unwrap();
            p.validate().unwrap();
            let text = format!("[coefficients]\npreset = \"{name}\"\n");
            assert_eq!(Coefficients::from_toml_str(&text).unwrap(), p);
            let text = format!("preset = \"{name}\"\nc_d = 0.77\n");
            let c = Coefficients::from_toml_str(&text).unwrap();
            assert_eq!(c.c_d, 0.77);
            assert_eq!((c.c_f, c.c_k, c.ad_eta_crit), (p.c_f, p.c_k, p.ad_eta_crit));
        }
        assert_eq!(
            Coefficients::preset("paper").unwrap(),
            Coefficients::default()
        );
        let e = Coefficients::from_toml_str("preset = \"papr\"\n").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("papr") && msg.contains("allowed: paper"),
            "{msg}"
        );
    }

    #[test]
    fn unknown_coefficient_keys_are_refused() {
        for text in ["c_kk = 1\n", "[coefficients]\nc_kk = 1\n"] {
            let e = Coefficients::from_toml_str(text).unwrap_err().to_string();
            assert!(e.contains("c_kk") && e.contains("c_k"), "{e}");
        }
        let e = Coefficients::from_toml_str("c_f = 1e300\n").unwrap_err();
        assert_eq!(e.field(), Some("coefficients.c_f"));
        assert!(e.to_string().contains("1e6"), "{e}");
    }

    #[test]
    fn bad_coefficients_are_named() {
        let e = Coefficients::from_toml_str("c_k = -1.0").unwrap_err();
        assert_eq!(e.field(), Some("coefficients.c_k"));
        let e = Coefficients::from_toml_str("ad_eta_instant = 2.0").unwrap_err();
        assert_eq!(e.field(), Some("coefficients.ad_eta_instant"));
        assert!(matches!(
            Coefficients::from_toml_str("c_k = \"x\""),
            Err(ModelError::Parse(_))
        ));
    }
}
