//! Campaign definitions: a set of DNS cases given as a product over axes
//! (e.g. Re_lambda x Ad x D/d_p) or as an explicit list, expanded into one case file per case.
//!
//! A campaign file (TOML):
//! ```toml
//! name = "default"
//! runner = "simulate"        # "simulate" (default): `gtab simulate CASE --out DIR` per case
//!                            # "model": the G-TAB model itself makes the result (synthetic data)
//! # command = ["{gtab}", "simulate", "{case}", "--out", "{dir}"]   # optional override
//! [base]                     # copied into every case file
//! [base.run]
//! end_time_over_tau_f = 200
//! [product]                  # dotted key -> values; the cases are the Cartesian product
//! "turbulence.preset" = ["re30", "re64"]
//! "aggregate.ad" = [0.3, 3.0]
//! [[cases]]                  # and/or an explicit list, each a table of dotted keys
//! "turbulence.preset" = "re43"
//! "aggregate.ad" = 1.2
//! ```
//! The keys below `base`, `product` and `cases` are the case file's own (they are not
//! interpreted here, so the campaign follows whatever schema the runner reads). Product axes are
//! expanded in the alphabetical order of their keys, the last key varying fastest; the product's
//! cases come before the listed ones. Each case gets a stable directory name
//! `NNNN_<slug of its values>`.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How each case of a campaign is run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Runner {
    /// `gtab simulate CASE.toml --out DIR`: the coupled DNS.
    #[default]
    Simulate,
    /// `gtab sweep --model-case CASE.toml --out DIR`: the G-TAB model evaluated at the case with
    /// the case's `[coefficients]` and optional `[noise]`, written as a result.json in the
    /// format of `gtab simulate` (synthetic data for tests and for trying the calibrator).
    Model,
}

/// A campaign as read from its TOML file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Campaign {
    /// Campaign name (used for the Slurm job name).
    pub name: String,
    /// What runs each case.
    #[serde(default)]
    pub runner: Runner,
    /// Optional command template overriding the runner's: `{gtab}` is the current executable,
    /// `{case}` the case file and `{dir}` the case's output folder.
    #[serde(default)]
    pub command: Option<Vec<String>>,
    /// Append `--restart` when resuming a case that was started but has no result.json
    /// (only meaningful for runners that checkpoint, like `gtab simulate`).
    #[serde(default)]
    pub restart_flag: bool,
    /// Free-form description.
    #[serde(default)]
    pub description: String,
    /// `gtab collect` also writes `appendix_a.csv`: one row per run with the columns of the
    /// appendix-A study (`cohesion`, `stiffness`, `restitution`, `coupling`, `fluid_torque`,
    /// `ad`, `realisation`, `outcome`, `t_br_over_tau_f`, `breakup_rate_tau_p`, `end_tau_f`,
    /// then `re_lambda`, `d_p_over_eta`, `u_rms`, `eta`, `tau_f`, `wall_seconds`, ...), the
    /// input of `gtab sensitivity` (false).
    #[serde(default)]
    pub appendix_a: bool,
    /// Table copied into every case file.
    #[serde(default)]
    pub base: toml::Table,
    /// Axes of the product: dotted key -> values.
    #[serde(default)]
    pub product: BTreeMap<String, Vec<toml::Value>>,
    /// Explicit cases: each a table of dotted key -> value.
    #[serde(default)]
    pub cases: Vec<BTreeMap<String, toml::Value>>,
}

/// One expanded case: its directory name and the full content of its case file.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseSpec {
    /// Position in the campaign (0-based); also the Slurm array index.
    pub index: usize,
    /// Directory name, `NNNN_<slug>`.
    pub name: String,
    /// The case file's content.
    pub table: toml::Table,
}

/// Errors in a campaign file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CampaignError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The TOML does not parse or has unknown or mistyped keys.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message (names the key and line).
        message: String,
    },
    /// A semantic problem (empty axis, conflicting keys, no cases).
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl Campaign {
    /// Parses a campaign; `path` only names the source in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, CampaignError> {
        let c: Campaign = toml::from_str(text).map_err(|e| CampaignError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let invalid = |message: String| CampaignError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        for (k, v) in &c.product {
            if v.is_empty() {
                return Err(invalid(format!("product axis `{k}` has no values")));
            }
            check_key(k).map_err(&invalid)?;
        }
        for (i, case) in c.cases.iter().enumerate() {
            for k in case.keys() {
                check_key(k).map_err(|m| invalid(format!("cases[{i}]: {m}")))?;
            }
        }
        if c.product.is_empty() && c.cases.is_empty() {
            return Err(invalid(
                "the campaign has no cases: give a [product] table and/or [[cases]]".into(),
            ));
        }
        if let Some(cmd) = &c.command
            && cmd.is_empty()
        {
            return Err(invalid("`command` is empty".into()));
        }
        // Expanding once checks that the dotted keys do not collide with `base`.
        c.expand_checked().map_err(invalid)?;
        Ok(c)
    }

    /// Reads a campaign file.
    pub fn load(path: &Path) -> Result<Self, CampaignError> {
        let text = std::fs::read_to_string(path).map_err(|source| CampaignError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// The command template of each case (see [`Campaign::command`]).
    pub fn command_template(&self) -> Vec<String> {
        if let Some(c) = &self.command {
            return c.clone();
        }
        let v: &[&str] = match self.runner {
            Runner::Simulate => &["{gtab}", "simulate", "{case}", "--out", "{dir}"],
            Runner::Model => &[
                "{gtab}",
                "sweep",
                "--model-case",
                "{case}",
                "--out",
                "{dir}",
            ],
        };
        v.iter().map(|s| s.to_string()).collect()
    }

    /// The campaign's cases, in a fixed order.
    pub fn expand(&self) -> Vec<CaseSpec> {
        self.expand_checked()
            .expect("campaign was validated when it was read")
    }

    fn expand_checked(&self) -> Result<Vec<CaseSpec>, String> {
        let mut assignments: Vec<Vec<(String, toml::Value)>> = Vec::new();
        if !self.product.is_empty() {
            let axes: Vec<(&String, &Vec<toml::Value>)> = self.product.iter().collect();
            let total: usize = axes.iter().map(|(_, v)| v.len()).product();
            for mut n in 0..total {
                let mut a = vec![(String::new(), toml::Value::Boolean(false)); axes.len()];
                for (slot, (k, vals)) in a.iter_mut().zip(&axes).rev() {
                    *slot = ((*k).clone(), vals[n % vals.len()].clone());
                    n /= vals.len();
                }
                assignments.push(a);
            }
        }
        for case in &self.cases {
            assignments.push(case.iter().map(|(k, v)| (k.clone(), v.clone())).collect());
        }
        let mut out = Vec::with_capacity(assignments.len());
        for (index, a) in assignments.into_iter().enumerate() {
            let mut table = self.base.clone();
            let mut slug = Vec::new();
            for (k, v) in &a {
                set_dotted(&mut table, k, v.clone())
                    .map_err(|m| format!("case {index}: key `{k}`: {m}"))?;
                let leaf = k.rsplit('.').next().unwrap_or(k);
                slug.push(format!("{leaf}{}", value_slug(v)));
            }
            let mut slug = sanitize(&slug.join("_"));
            slug.truncate(80);
            let name = if slug.is_empty() {
                format!("{index:04}")
            } else {
                format!("{index:04}_{slug}")
            };
            out.push(CaseSpec { index, name, table });
        }
        Ok(out)
    }
}

fn check_key(k: &str) -> Result<(), String> {
    if k.is_empty() || k.split('.').any(str::is_empty) {
        Err(format!("key `{k}` is not a valid dotted key"))
    } else {
        Ok(())
    }
}

fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let leaf = parts.pop().unwrap_or(key);
    let mut t = table;
    for p in parts {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => return Err(format!("`{p}` is not a table in [base]")),
        };
    }
    t.insert(leaf.to_string(), value);
    Ok(())
}

fn value_slug(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
name = "t"
runner = "model"
[base.fluid]
density = 1.2
[product]
"turbulence.re_lambda" = [30, 64]
"particle.ad" = [0.3, 1.0, 3.0]
[[cases]]
"turbulence.re_lambda" = 43
"particle.ad" = 9.0
"#;

    #[test]
    fn product_and_list_expand_in_a_fixed_order() {
        let c = Campaign::from_toml_str(TEXT, Path::new("c.toml")).unwrap();
        let cases = c.expand();
        assert_eq!(cases.len(), 7);
        // Axes alphabetical: particle.ad, then turbulence.re_lambda (fastest).
        assert_eq!(cases[0].name, "0000_ad0.3_re_lambda30");
        assert_eq!(cases[1].name, "0001_ad0.3_re_lambda64");
        assert_eq!(cases[5].name, "0005_ad3_re_lambda64");
        assert_eq!(cases[6].name, "0006_ad9_re_lambda43");
        let t = &cases[1].table;
        assert_eq!(t["fluid"]["density"].as_float(), Some(1.2));
        assert_eq!(t["turbulence"]["re_lambda"].as_integer(), Some(64));
        assert_eq!(t["particle"]["ad"].as_float(), Some(0.3));
        assert_eq!(c.command_template()[1], "sweep");
    }

    #[test]
    fn bad_campaigns_are_rejected_with_the_key() {
        let e = Campaign::from_toml_str("name = \"x\"\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no cases"), "{e}");
        let e = Campaign::from_toml_str(
            "name = \"x\"\n[product]\n\"a.b\" = []\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("product axis `a.b` has no values"), "{e}");
        let e = Campaign::from_toml_str(
            "name = \"x\"\nfoo = 1\n[product]\n\"a.b\" = [1]\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("foo"), "{e}");
        let e = Campaign::from_toml_str(
            "name = \"x\"\n[base]\na = 1\n[product]\n\"a.b\" = [1]\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("`a` is not a table"), "{e}");
    }
}
