//! The appendix-A dataset: one CSV row per DNS run of the modelling-parameter study.
//!
//! Required columns (any order; further columns such as `re_lambda`, `d_p_over_eta`, `u_rms`,
//! `eta`, `tau_f`, `wall_seconds` are ignored):
//!
//! | column | meaning |
//! |---|---|
//! | `cohesion` | `gu`, `hamaker` or `jkr` |
//! | `stiffness` | spring stiffness k (N/m); may be empty for `jkr` (independent of k) |
//! | `restitution` | normal restitution e, in (0, 1] |
//! | `coupling` | `two_way` or `one_way` |
//! | `fluid_torque` | `0` or `1` |
//! | `ad` | nominal adhesion number (0.3 or 3 in the paper) |
//! | `realisation` | which realisation of the turbulence (a label) |
//! | `outcome` | the run's outcome (a label, not used) |
//! | `t_br_over_tau_f` | t_br/tau_f, `inf` when there is no breakup |
//! | `breakup_rate_tau_p` | dN_c/dt tau_p (0 without breakup) |
//! | `end_tau_f` | how long the run went, in tau_f |
//!
//! A bad cell is an error naming the file, the line, the column, the value and what is allowed.

use super::SensitivityError;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The required columns.
pub const REQUIRED_COLUMNS: [&str; 11] = [
    "cohesion",
    "stiffness",
    "restitution",
    "coupling",
    "fluid_torque",
    "ad",
    "realisation",
    "outcome",
    "t_br_over_tau_f",
    "breakup_rate_tau_p",
    "end_tau_f",
];

/// The inputs of the study, by their column names (the order of every result).
pub const INPUT_COLUMNS: [&str; 4] = ["stiffness", "restitution", "coupling", "fluid_torque"];

/// The van der Waals cohesion law of a run (paper section 2.3 and appendix A).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Cohesion {
    /// The modified model of Gu, Ozel & Sundaresan (2016).
    Gu,
    /// Hamaker (1937), (2.13).
    Hamaker,
    /// JKR contact theory.
    Jkr,
}

impl Cohesion {
    /// `gu`, `hamaker` or `jkr`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Cohesion::Gu => "gu",
            Cohesion::Hamaker => "hamaker",
            Cohesion::Jkr => "jkr",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        match s.to_ascii_lowercase().as_str() {
            "gu" => Some(Cohesion::Gu),
            "hamaker" => Some(Cohesion::Hamaker),
            "jkr" => Some(Cohesion::Jkr),
            _ => None,
        }
    }
}

/// Momentum coupling between the phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Coupling {
    /// The particles' drag acts back on the fluid.
    TwoWay,
    /// The fluid is not modified by the particles.
    OneWay,
}

impl Coupling {
    /// `two_way` or `one_way`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Coupling::TwoWay => "two_way",
            Coupling::OneWay => "one_way",
        }
    }
}

/// One run of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensitivityRow {
    /// The cohesion law.
    pub cohesion: Cohesion,
    /// Spring stiffness k (N/m); `None` for a law independent of it (JKR).
    pub stiffness: Option<f64>,
    /// Normal restitution coefficient e.
    pub restitution: f64,
    /// Two-way or one-way coupling.
    pub coupling: Coupling,
    /// Whether the fluid torque (A1) acts on the particles.
    pub fluid_torque: bool,
    /// The nominal adhesion number Ad.
    pub ad: f64,
    /// The realisation label.
    pub realisation: String,
    /// The outcome label.
    pub outcome: String,
    /// t_br/tau_f (`inf` without breakup).
    pub t_br_over_tau_f: f64,
    /// dN_c/dt tau_p.
    pub breakup_rate_tau_p: f64,
    /// Length of the run in tau_f.
    pub end_tau_f: f64,
    /// The row's line in its file (the header is line 1).
    pub line: u64,
}

impl SensitivityRow {
    /// The row's value of input `i` of [`INPUT_COLUMNS`] as a number (coupling: two_way 0,
    /// one_way 1; no stiffness: -1), to sort and compare levels.
    pub fn input_key(&self, i: usize) -> f64 {
        match i {
            0 => self.stiffness.unwrap_or(-1.0),
            1 => self.restitution,
            2 => match self.coupling {
                Coupling::TwoWay => 0.0,
                Coupling::OneWay => 1.0,
            },
            _ => f64::from(u8::from(self.fluid_torque)),
        }
    }

    /// The row's value of input `i` of [`INPUT_COLUMNS`] as it is written in the file.
    pub fn input_label(&self, i: usize) -> String {
        match i {
            0 => self
                .stiffness
                .map_or_else(|| "none".to_string(), |k| k.to_string()),
            1 => self.restitution.to_string(),
            2 => self.coupling.as_str().to_string(),
            _ => u8::from(self.fluid_torque).to_string(),
        }
    }
}

/// Reads the dataset from CSV text; `path` names the source in errors.
pub fn parse_sensitivity_csv(
    text: &str,
    path: &Path,
) -> Result<Vec<SensitivityRow>, SensitivityError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let p = || path.to_path_buf();
    let csv_err = |e: csv::Error| SensitivityError::Csv {
        path: p(),
        line: e.position().map(|q| q.line()).unwrap_or(0),
        message: e.to_string(),
    };
    let headers = reader.headers().map_err(csv_err)?.clone();
    let mut col = [0usize; REQUIRED_COLUMNS.len()];
    for (slot, name) in col.iter_mut().zip(REQUIRED_COLUMNS) {
        *slot = headers.iter().position(|h| h == name).ok_or_else(|| {
            SensitivityError::MissingColumn {
                path: p(),
                column: name.into(),
                required: REQUIRED_COLUMNS.join(", "),
            }
        })?;
    }
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(csv_err)?;
        let line = record.position().map(|q| q.line()).unwrap_or(0);
        let cell = |k: usize| record.get(col[k]).unwrap_or("");
        let bad = |k: usize, reason: &str| SensitivityError::BadValue {
            path: p(),
            line,
            column: REQUIRED_COLUMNS[k].into(),
            value: cell(k).into(),
            reason: reason.into(),
        };
        let number = |k: usize, ok: fn(f64) -> bool, allowed: &str| -> Result<f64, _> {
            let t = cell(k);
            let v = match t.to_ascii_lowercase().as_str() {
                "inf" | "+inf" | "infinity" | "+infinity" => f64::INFINITY,
                _ => t
                    .parse::<f64>()
                    .map_err(|_| bad(k, &format!("is not a number ({allowed})")))?,
            };
            if ok(v) {
                Ok(v)
            } else {
                Err(bad(k, &format!("is out of range: {allowed}")))
            }
        };
        let cohesion = Cohesion::parse(cell(0))
            .ok_or_else(|| bad(0, "is not a cohesion law (allowed: gu, hamaker, jkr)"))?;
        let stiffness = if cell(1).is_empty() {
            if cohesion != Cohesion::Jkr {
                return Err(bad(
                    1,
                    "is empty: the stiffness (N/m) is required for cohesion gu and hamaker",
                ));
            }
            None
        } else {
            Some(number(
                1,
                |v| v.is_finite() && v > 0.0,
                "must be finite and > 0 N/m",
            )?)
        };
        let restitution = number(
            2,
            |v| v.is_finite() && v > 0.0 && v <= 1.0,
            "must be in (0, 1]",
        )?;
        let coupling = match cell(3).to_ascii_lowercase().as_str() {
            "two_way" => Coupling::TwoWay,
            "one_way" => Coupling::OneWay,
            _ => return Err(bad(3, "is not a coupling (allowed: two_way, one_way)")),
        };
        let fluid_torque = match cell(4) {
            "0" => false,
            "1" => true,
            _ => return Err(bad(4, "is not allowed (allowed: 0 for off, 1 for on)")),
        };
        let ad = number(5, |v| v.is_finite() && v > 0.0, "must be finite and > 0")?;
        if cell(6).is_empty() {
            return Err(bad(6, "is empty: the realisation needs a label"));
        }
        let t_br = number(
            8,
            |v| !v.is_nan() && v >= 0.0,
            "must be >= 0 (0 = instantaneous, inf = no breakup)",
        )?;
        let rate = number(
            9,
            |v| v.is_finite() && v >= 0.0,
            "must be finite and >= 0 (0 without breakup)",
        )?;
        let end = number(10, |v| v.is_finite() && v > 0.0, "must be finite and > 0")?;
        rows.push(SensitivityRow {
            cohesion,
            stiffness,
            restitution,
            coupling,
            fluid_torque,
            ad,
            realisation: cell(6).into(),
            outcome: cell(7).into(),
            t_br_over_tau_f: t_br,
            breakup_rate_tau_p: rate,
            end_tau_f: end,
            line,
        });
    }
    if rows.is_empty() {
        return Err(SensitivityError::Empty { path: p() });
    }
    Ok(rows)
}

/// Reads the dataset file.
pub fn read_sensitivity_csv(path: &Path) -> Result<Vec<SensitivityRow>, SensitivityError> {
    let text = std::fs::read_to_string(path).map_err(|source| SensitivityError::Io {
        path: PathBuf::from(path),
        source,
    })?;
    parse_sensitivity_csv(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "cohesion,stiffness,restitution,coupling,fluid_torque,ad,realisation,outcome,t_br_over_tau_f,breakup_rate_tau_p,end_tau_f,re_lambda";

    #[test]
    fn reads_rows_with_inf_empty_jkr_stiffness_and_extra_columns() {
        let text = format!(
            "{HEAD}\ngu,100,0.9,two_way,0,3,1,delayed,12.5,0.8,100,64\n\
             jkr,,0.9,one_way,1,0.3,2,none,inf,0,100,64\n"
        );
        let rows = parse_sensitivity_csv(&text, Path::new("a.csv")).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].stiffness, Some(100.0));
        assert_eq!(rows[1].stiffness, None);
        assert!(rows[1].t_br_over_tau_f.is_infinite());
        assert_eq!(
            (rows[1].coupling, rows[1].fluid_torque),
            (Coupling::OneWay, true)
        );
        assert_eq!(rows[1].line, 3);
        assert_eq!(rows[1].input_label(0), "none");
    }

    #[test]
    fn bad_cells_name_file_line_column_and_value() {
        let e = |row: &str| {
            parse_sensitivity_csv(&format!("{HEAD}\n{row}\n"), Path::new("a.csv"))
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            e("gu,100,0.9,twoway,0,3,1,x,1,1,100,64"),
            "a.csv: line 2, column `coupling`: value `twoway` is not a coupling (allowed: two_way, one_way)"
        );
        assert!(
            e("gu,,0.9,two_way,0,3,1,x,1,1,100,64")
                .contains("column `stiffness`: value `` is empty")
        );
        assert!(e("dmt,1,0.9,two_way,0,3,1,x,1,1,100,64").contains("allowed: gu, hamaker, jkr"));
        assert!(
            e("gu,1,0.9,two_way,2,3,1,x,1,1,100,64").contains("column `fluid_torque`: value `2`")
        );
        assert!(e("gu,1,1.5,two_way,0,3,1,x,1,1,100,64").contains("must be in (0, 1]"));
        assert!(
            e("gu,1,0.9,two_way,0,3,1,x,-1,1,100,64").contains("`t_br_over_tau_f`: value `-1`")
        );
        assert!(e("gu,1,0.9,two_way,0,3,1,x,1,inf,100,64").contains("`breakup_rate_tau_p`"));
        let e = parse_sensitivity_csv("cohesion,stiffness\ngu,1\n", Path::new("m.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("m.csv: line 1 (header): no column `restitution`"),
            "{e}"
        );
        let e = parse_sensitivity_csv(&format!("{HEAD}\n"), Path::new("e.csv")).unwrap_err();
        assert_eq!(e.to_string(), "e.csv: no data rows");
    }
}
