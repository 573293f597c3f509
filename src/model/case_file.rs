//! The case file of `gtab predict` (TOML), shared with host codes that want the same format.
//!
//! ```toml
//! [particle]
//! diameter = 20e-6      # m
//! density = 2650.0      # kg/m^3
//! hamaker = 8e-19       # J
//! restitution = 0.9     # optional
//! [aggregate]
//! diameter = 400e-6     # m
//! solid_fraction = 0.6  # optional
//! max_solid_fraction = 0.64  # optional
//! particles = 5484      # optional
//! [fluid]               # optional: air
//! density = 1.2
//! kinematic_viscosity = 1.5e-5
//! [turbulence]          # one of: u_rms + eta, k + epsilon, re_lambda + eta
//! u_rms = 2.4
//! eta = 25e-6
//! [coefficients]        # optional: the paper's
//! c_k = 2e-4
//! ```
//! Unknown keys are errors.

use super::coefficients::Coefficients;
use super::error::ModelError;
use super::inputs::{Aggregate, Case, Fluid, ModelOptions, Particle, Turbulence};
use serde::Deserialize;

/// The `[turbulence]` table: exactly one of the three pairs.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbulenceTable {
    /// u_rms (m/s).
    pub u_rms: Option<f64>,
    /// eta (m).
    pub eta: Option<f64>,
    /// k (m^2/s^2).
    pub k: Option<f64>,
    /// epsilon (m^2/s^3).
    pub epsilon: Option<f64>,
    /// Re_lambda.
    pub re_lambda: Option<f64>,
}

impl TurbulenceTable {
    /// Resolves the pair that is given.
    pub fn resolve(&self, nu: f64) -> Result<Turbulence, ModelError> {
        match (self.u_rms, self.eta, self.k, self.epsilon, self.re_lambda) {
            (Some(u), Some(eta), None, None, None) => Turbulence::from_urms_eta(u, eta, nu),
            (None, None, Some(k), Some(eps), None) => Turbulence::from_k_epsilon(k, eps, nu),
            (None, Some(eta), None, None, Some(re)) => Turbulence::from_re_lambda_eta(re, eta, nu),
            _ => {
                let given: Vec<&str> = [
                    ("u_rms", self.u_rms),
                    ("eta", self.eta),
                    ("k", self.k),
                    ("epsilon", self.epsilon),
                    ("re_lambda", self.re_lambda),
                ]
                .iter()
                .filter(|(_, v)| v.is_some())
                .map(|(n, _)| *n)
                .collect();
                Err(ModelError::Parse(format!(
                    "turbulence needs exactly one of: u_rms and eta; k and epsilon; re_lambda \
                     and eta (given: {})",
                    if given.is_empty() {
                        "none".to_string()
                    } else {
                        given.join(", ")
                    }
                )))
            }
        }
    }
}

/// A whole case file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// `[particle]`.
    pub particle: Particle,
    /// `[aggregate]`.
    pub aggregate: Aggregate,
    /// `[fluid]` (default: air).
    #[serde(default)]
    pub fluid: Fluid,
    /// `[turbulence]`.
    pub turbulence: TurbulenceTable,
    /// `[coefficients]` (default: the paper's).
    #[serde(default)]
    pub coefficients: Option<Coefficients>,
    /// `[options]`: closure options (default: [`ModelOptions::default`]).
    #[serde(default)]
    pub options: Option<ModelOptions>,
    /// The file's name and text, kept by [`CaseFile::from_toml_str`] so that an error of a value
    /// gives its line and column.
    #[serde(skip)]
    pub source: Option<std::sync::Arc<(String, String)>>,
}

impl CaseFile {
    /// Parses TOML text; `name` (the file's path) prefixes every error.
    pub fn from_toml_str(text: &str, name: &str) -> Result<Self, ModelError> {
        let mut f: CaseFile = toml::from_str(text)
            .map_err(|e| ModelError::Parse(format!("{name}: {}", e.to_string().trim_end())))?;
        f.source = Some(std::sync::Arc::new((name.to_string(), text.to_string())));
        Ok(f)
    }

    /// `e` at the line and column of its field's value in the file, when the file has it.
    pub fn locate_error(&self, e: ModelError) -> ModelError {
        let (Some(src), Some(field)) = (&self.source, e.field()) else {
            return e;
        };
        if matches!(e, ModelError::At { .. }) {
            return e;
        }
        match super::ranges::locate(&src.1, field) {
            Some((line, column)) => ModelError::At {
                file: src.0.clone(),
                line,
                column,
                inner: Box::new(e),
            },
            None => e,
        }
    }

    /// Reads a case file.
    pub fn load(path: &std::path::Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ModelError::Parse(format!("{}: {e}", path.display())))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The validated case and its coefficients (validated too); an error of a value written in
    /// the file gives the file, line and column.
    pub fn resolve(&self) -> Result<(Case, Coefficients), ModelError> {
        self.resolve_unlocated().map_err(|e| self.locate_error(e))
    }

    /// [`CaseFile::resolve`] without the location (for callers that changed values after
    /// reading the file, and locate the errors of the file's own values themselves).
    pub fn resolve_unlocated(&self) -> Result<(Case, Coefficients), ModelError> {
        let t = self.turbulence.resolve(self.fluid.kinematic_viscosity)?;
        let case = Case::with_options(
            self.particle,
            self.aggregate,
            self.fluid,
            t,
            self.options.unwrap_or_default(),
        )?;
        let c = self.coefficients.unwrap_or_default();
        c.validate()?;
        Ok((case, c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "[particle]\ndiameter = 20e-6\ndensity = 2650.0\nhamaker = 8e-19\n\
        [aggregate]\ndiameter = 400e-6\n[turbulence]\nk = 8.6\nepsilon = 8640.0\n";

    #[test]
    fn parses_and_rejects_unknown_keys_and_ambiguous_turbulence() {
        let f = CaseFile::from_toml_str(GOOD, "good.toml").unwrap();
        let (case, c) = f.resolve().unwrap();
        assert!((case.turbulence().u_rms - (2.0 * 8.6f64 / 3.0).sqrt()).abs() < 1e-14);
        assert_eq!(c, Coefficients::default());
        let e = CaseFile::from_toml_str(&GOOD.replace("hamaker", "hamakr"), "x.toml").unwrap_err();
        assert!(
            e.to_string().contains("x.toml") && e.to_string().contains("hamakr"),
            "{e}"
        );
        let both = format!("{GOOD}u_rms = 1.0\n");
        let e = CaseFile::from_toml_str(&both, "b.toml")
            .unwrap()
            .resolve()
            .unwrap_err();
        assert!(e.to_string().contains("exactly one"), "{e}");
        let bad = GOOD.replace("density = 2650.0", "density = -3.0");
        let e = CaseFile::from_toml_str(&bad, "c.toml")
            .unwrap()
            .resolve()
            .unwrap_err();
        assert_eq!(e.field(), Some("particle.density"));
        assert!(e.to_string().starts_with("c.toml:3:11: "), "{e}");
        assert!(e.to_string().contains("[1, 1e5] kg/m^3"), "{e}");
        let e = CaseFile::from_toml_str(&format!("{GOOD}[coefficients]\nc_kk = 1\n"), "d.toml")
            .unwrap_err();
        assert!(e.to_string().contains("c_kk"), "{e}");
    }
}
