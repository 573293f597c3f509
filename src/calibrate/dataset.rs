//! The calibration dataset: one CSV row per DNS case.
//!
//! Required columns (SI units): `particle_diameter` (m), `particle_density` (kg/m^3), `hamaker` (J),
//! `aggregate_diameter` (m), `fluid_density` (kg/m^3), `kinematic_viscosity` (m^2/s), `u_rms` (m/s),
//! `eta` (m), `t_br` (s; `0` for instantaneous breakup, `inf` for no breakup).
//!
//! Optional columns (empty cell = unknown): `restitution`, `solid_fraction`, `max_solid_fraction`,
//! `breakup_rate` (dN_c/dt, 1/s), `granular_temperature` (m^2/s^2), `re_lambda`, `end_time` (s observed after release; a
//! no-breakup row with it is censored, t_br > end_time), `label`.
//! Columns may come in any order; unknown columns are ignored (so a file can carry notes),
//! a missing required column, a column given twice or a bad cell is an error naming the file, the
//! line and the column.
//!
//! A delayed t_br (0 < t_br < inf) must be at most [`MAX_TBR_OVER_TAU_F`] Kolmogorov times
//! tau_f = eta^2/nu of its row (no DNS runs longer: the paper's run 1000 tau_f), and at most the
//! row's `end_time` when it has one (a run cannot see breakup after it stopped).

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One DNS case: inputs of the G-TAB model and the measured outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DataRow {
    /// Primary particle diameter d_p (m).
    pub particle_diameter: f64,
    /// Particle material density rho_p (kg/m^3).
    pub particle_density: f64,
    /// Hamaker constant A (J).
    pub hamaker: f64,
    /// Aggregate diameter D (m).
    pub aggregate_diameter: f64,
    /// Fluid density rho (kg/m^3).
    pub fluid_density: f64,
    /// Fluid kinematic viscosity nu (m^2/s).
    pub kinematic_viscosity: f64,
    /// Root-mean-square fluid velocity u_rms (m/s).
    pub u_rms: f64,
    /// Kolmogorov length eta (m).
    pub eta: f64,
    /// Time to breakup t_br (s): 0 = instantaneous, +inf = no breakup.
    pub t_br: f64,
    /// Coefficient of restitution e.
    pub restitution: Option<f64>,
    /// Solid volume fraction phi inside the aggregate.
    pub solid_fraction: Option<f64>,
    /// Maximum (random close) packing fraction phi_c.
    pub max_solid_fraction: Option<f64>,
    /// Measured breakup rate |dN_c/dt| (1/s).
    pub breakup_rate: Option<f64>,
    /// Measured granular temperature Theta inside the aggregate (m^2/s^2).
    pub granular_temperature: Option<f64>,
    /// Taylor-microscale Reynolds number of the run.
    pub re_lambda: Option<f64>,
    /// How long the run was observed after release (s). A no-breakup row (t_br = inf) with an
    /// end time is censored: it says t_br > end_time, not t_br = inf, which is what a DNS run
    /// shorter than the paper's 1000 tau_f can show (the loss treats it so, see `loss`).
    pub end_time: Option<f64>,
    /// Free-form case label.
    pub label: Option<String>,
}

/// The outcome class of a row's t_br.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// t_br = 0.
    Instantaneous,
    /// 0 < t_br < inf.
    Delayed,
    /// t_br = inf.
    None,
}

impl DataRow {
    /// The outcome class of this row.
    pub fn outcome(&self) -> Outcome {
        if self.t_br == 0.0 {
            Outcome::Instantaneous
        } else if self.t_br.is_infinite() {
            Outcome::None
        } else {
            Outcome::Delayed
        }
    }
}

/// Errors reading or writing a dataset.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The CSV itself is malformed (unbalanced quotes, wrong number of fields).
    #[error("{path}: line {line}: malformed CSV: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// The parser's message.
        message: String,
    },
    /// A required column is missing from the header.
    #[error("{path}: the header has no column `{column}` (required columns: {required})")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The missing column.
        column: String,
        /// All required columns.
        required: String,
    },
    /// A cell does not hold an allowed value.
    #[error("{path}: line {line}, column `{column}`: value `{value}` {reason}")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line number (the header is line 1).
        line: u64,
        /// Column name.
        column: String,
        /// The cell text.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// The file has a header but no data row.
    #[error("{path}: no data rows")]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// The required columns, in the order [`write_csv`] writes them.
pub const REQUIRED_COLUMNS: [&str; 9] = [
    "particle_diameter",
    "particle_density",
    "hamaker",
    "aggregate_diameter",
    "fluid_density",
    "kinematic_viscosity",
    "u_rms",
    "eta",
    "t_br",
];

/// The optional columns, in the order [`write_csv`] writes them.
pub const OPTIONAL_COLUMNS: [&str; 8] = [
    "restitution",
    "solid_fraction",
    "max_solid_fraction",
    "breakup_rate",
    "granular_temperature",
    "re_lambda",
    "end_time",
    "label",
];

/// The largest delayed t_br accepted, in Kolmogorov times tau_f = eta^2/nu of the row: 100 times
/// the paper's longest runs (1000 tau_f), so that only a mistyped value (1e10 s) is refused.
pub const MAX_TBR_OVER_TAU_F: f64 = 1e5;

/// Allowed range of a numeric column.
#[derive(Clone, Copy)]
enum Range {
    /// Finite and > 0.
    Positive,
    /// 0 <= x, +inf allowed (t_br).
    TimeToBreakup,
    /// Finite and >= 0.
    NonNegative,
    /// 0 < x < 1.
    Fraction,
    /// 0 <= x <= 1.
    Restitution,
}

fn range_of(column: &str) -> Range {
    match column {
        "t_br" => Range::TimeToBreakup,
        "breakup_rate" | "granular_temperature" => Range::NonNegative,
        "solid_fraction" | "max_solid_fraction" => Range::Fraction,
        "restitution" => Range::Restitution,
        _ => Range::Positive,
    }
}

fn parse_cell(text: &str, range: Range) -> Result<f64, String> {
    let t = text.trim();
    let lower = t.to_ascii_lowercase();
    let v = match lower.as_str() {
        "inf" | "+inf" | "infinity" | "+infinity" => f64::INFINITY,
        _ => t
            .parse::<f64>()
            .map_err(|_| "is not a number".to_string())?,
    };
    let ok = match range {
        Range::Positive => v.is_finite() && v > 0.0,
        Range::TimeToBreakup => !v.is_nan() && v >= 0.0,
        Range::NonNegative => v.is_finite() && v >= 0.0,
        Range::Fraction => v.is_finite() && v > 0.0 && v < 1.0,
        Range::Restitution => v.is_finite() && (0.0..=1.0).contains(&v),
    };
    if ok {
        Ok(v)
    } else {
        Err(match range {
            Range::Positive => "is out of range: must be finite and > 0".into(),
            Range::TimeToBreakup => {
                "is out of range: must be >= 0 s (0 = instantaneous, inf = no breakup)".into()
            }
            Range::NonNegative => "is out of range: must be finite and >= 0".into(),
            Range::Fraction => "is out of range: must be in (0, 1)".into(),
            Range::Restitution => "is out of range: must be in [0, 1]".into(),
        })
    }
}

/// Reads a dataset from CSV text; `path` only names the source in errors.
pub fn parse_csv(text: &str, path: &Path) -> Result<Vec<DataRow>, DatasetError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let csv_err = |e: csv::Error| DatasetError::Csv {
        path: path.to_path_buf(),
        line: e.position().map(|p| p.line()).unwrap_or(0),
        message: e.to_string(),
    };
    let headers = reader.headers().map_err(csv_err)?.clone();
    for (j, h) in headers.iter().enumerate() {
        if let Some(first) = headers.iter().take(j).position(|x| x == h) {
            return Err(DatasetError::BadValue {
                path: path.to_path_buf(),
                line: 1,
                column: crate::model::error::clip(h, 200).into_owned(),
                value: h.chars().take(200).collect(),
                reason: format!(
                    "appears twice in the header (columns {} and {}): which one holds the data?",
                    first + 1,
                    j + 1
                ),
            });
        }
    }
    let col = |name: &str| headers.iter().position(|h| h == name);
    let mut required = [0usize; 9];
    for (slot, name) in required.iter_mut().zip(REQUIRED_COLUMNS) {
        *slot = col(name).ok_or_else(|| DatasetError::MissingColumn {
            path: path.to_path_buf(),
            column: name.to_string(),
            required: REQUIRED_COLUMNS.join(", "),
        })?;
    }
    let optional: Vec<Option<usize>> = OPTIONAL_COLUMNS.iter().map(|n| col(n)).collect();
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(csv_err)?;
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        let bad = |column: &str, value: &str, reason: String| DatasetError::BadValue {
            path: path.to_path_buf(),
            line,
            column: column.to_string(),
            value: crate::model::error::clip(value, 200).into_owned(),
            reason,
        };
        let mut req = [0.0f64; 9];
        for ((v, &idx), name) in req.iter_mut().zip(&required).zip(REQUIRED_COLUMNS) {
            let cell = record.get(idx).unwrap_or("");
            if cell.is_empty() {
                return Err(bad(name, cell, "is empty: the column is required".into()));
            }
            *v = parse_cell(cell, range_of(name)).map_err(|r| bad(name, cell, r))?;
        }
        let mut opt = [None; 7];
        for (k, name) in OPTIONAL_COLUMNS[..7].iter().enumerate() {
            if let Some(idx) = optional[k] {
                let cell = record.get(idx).unwrap_or("");
                if !cell.is_empty() {
                    opt[k] =
                        Some(parse_cell(cell, range_of(name)).map_err(|r| bad(name, cell, r))?);
                }
            }
        }
        if let (Some(phi), Some(phi_c)) = (opt[1], opt[2])
            && phi >= phi_c
        {
            return Err(bad(
                "solid_fraction",
                &phi.to_string(),
                format!("is out of range: must be below max_solid_fraction = {phi_c}"),
            ));
        }
        let (t_br, eta, nu) = (req[8], req[7], req[5]);
        let tau_f = eta * eta / nu;
        if t_br > 0.0 && t_br.is_finite() && t_br > MAX_TBR_OVER_TAU_F * tau_f {
            return Err(bad(
                "t_br",
                &t_br.to_string(),
                format!(
                    "is out of range: {:.3e} tau_f with tau_f = eta^2/nu = {tau_f:.3e} s; a \
                     delayed t_br is at most {MAX_TBR_OVER_TAU_F:e} tau_f (0 = instantaneous, \
                     inf = no breakup)",
                    t_br / tau_f
                ),
            ));
        }
        if let Some(end) = opt[6]
            && t_br.is_finite()
            && t_br > end
        {
            return Err(bad(
                "t_br",
                &t_br.to_string(),
                format!(
                    "is after the row's end_time = {end:e} s: a run cannot see breakup after it \
                     stopped (inf = no breakup seen)"
                ),
            ));
        }
        let label = optional[7]
            .and_then(|idx| record.get(idx))
            .filter(|s| !s.is_empty())
            .map(str::to_string);
        rows.push(DataRow {
            particle_diameter: req[0],
            particle_density: req[1],
            hamaker: req[2],
            aggregate_diameter: req[3],
            fluid_density: req[4],
            kinematic_viscosity: req[5],
            u_rms: req[6],
            eta: req[7],
            t_br: req[8],
            restitution: opt[0],
            solid_fraction: opt[1],
            max_solid_fraction: opt[2],
            breakup_rate: opt[3],
            granular_temperature: opt[4],
            re_lambda: opt[5],
            end_time: opt[6],
            label,
        });
    }
    if rows.is_empty() {
        return Err(DatasetError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(rows)
}

/// Reads a dataset CSV file.
pub fn read_csv(path: &Path) -> Result<Vec<DataRow>, DatasetError> {
    let text = std::fs::read_to_string(path).map_err(|source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_csv(&text, path)
}

fn fmt_f64(v: f64) -> String {
    if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        // Shortest representation that round-trips exactly.
        format!("{v:e}")
    }
}

/// Renders a dataset as CSV text (all columns, empty cells for unknown optional values).
pub fn to_csv_string(rows: &[DataRow]) -> String {
    let mut out = String::new();
    let header: Vec<&str> = REQUIRED_COLUMNS
        .iter()
        .chain(OPTIONAL_COLUMNS.iter())
        .copied()
        .collect();
    out.push_str(&header.join(","));
    out.push('\n');
    for r in rows {
        let req = [
            r.particle_diameter,
            r.particle_density,
            r.hamaker,
            r.aggregate_diameter,
            r.fluid_density,
            r.kinematic_viscosity,
            r.u_rms,
            r.eta,
            r.t_br,
        ];
        let mut cells: Vec<String> = req.iter().map(|&v| fmt_f64(v)).collect();
        for v in [
            r.restitution,
            r.solid_fraction,
            r.max_solid_fraction,
            r.breakup_rate,
            r.granular_temperature,
            r.re_lambda,
            r.end_time,
        ] {
            cells.push(v.map(fmt_f64).unwrap_or_default());
        }
        let label = r.label.clone().unwrap_or_default();
        if label.contains([',', '"', '\n']) {
            cells.push(format!("\"{}\"", label.replace('"', "\"\"")));
        } else {
            cells.push(label);
        }
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// Writes a dataset CSV file atomically.
pub fn write_csv(path: &Path, rows: &[DataRow]) -> Result<(), DatasetError> {
    crate::util::atomic::write_atomic(path, to_csv_string(rows).as_bytes()).map_err(|source| {
        DatasetError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "particle_diameter,particle_density,hamaker,aggregate_diameter,fluid_density,kinematic_viscosity,u_rms,eta,t_br";

    fn row(t_br: f64) -> DataRow {
        DataRow {
            particle_diameter: 2e-5,
            particle_density: 2650.0,
            hamaker: 1e-20,
            aggregate_diameter: 4e-4,
            fluid_density: 1.2,
            kinematic_viscosity: 1.5e-5,
            u_rms: 0.3,
            eta: 2.5e-5,
            t_br,
            restitution: Some(0.9),
            solid_fraction: None,
            max_solid_fraction: Some(0.64),
            breakup_rate: Some(12.5),
            granular_temperature: None,
            re_lambda: Some(64.0),
            end_time: None,
            label: Some("re64, \"Ad\" 0.3".into()),
        }
    }

    #[test]
    fn round_trip_keeps_every_value_including_inf_and_zero() {
        let rows = vec![row(0.0), row(3.25e-3), row(f64::INFINITY)];
        let text = to_csv_string(&rows);
        let back = parse_csv(&text, Path::new("x.csv")).unwrap();
        assert_eq!(back, rows);
        assert_eq!(back[0].outcome(), Outcome::Instantaneous);
        assert_eq!(back[1].outcome(), Outcome::Delayed);
        assert_eq!(back[2].outcome(), Outcome::None);
    }

    #[test]
    fn hand_made_file_with_reordered_and_extra_columns() {
        let text = "note,t_br,eta,u_rms,kinematic_viscosity,fluid_density,aggregate_diameter,hamaker,particle_density,particle_diameter\n\
                    hello,Infinity,2e-5,0.4,1.5e-5,1.2,2e-4,1e-19,2650,2e-5\n";
        let rows = parse_csv(text, Path::new("h.csv")).unwrap();
        assert_eq!(rows.len(), 1);
        assert!(rows[0].t_br.is_infinite());
        assert_eq!(rows[0].hamaker, 1e-19);
        assert_eq!(rows[0].restitution, None);
    }

    #[test]
    fn outliers_late_breakup_and_duplicate_columns_are_refused_with_the_line() {
        // tau_f = eta^2/nu = 4.2e-5 s here: 1e10 s and 1e100 s are typing errors.
        for t in ["1e10", "1e100"] {
            let text = format!(
                "{HEADER}\n2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,2.5e-5,1e-3\n\
                 2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,2.5e-5,{t}\n"
            );
            let e = parse_csv(&text, Path::new("d.csv"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("line 3, column `t_br`") && e.contains("tau_f"),
                "{e}"
            );
        }
        let text =
            format!("{HEADER},end_time\n2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,2.5e-5,2e-3,1e-3\n");
        let e = parse_csv(&text, Path::new("d.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 2, column `t_br`") && e.contains("end_time"),
            "{e}"
        );
        let text = format!("{HEADER},u_rms\n2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,2.5e-5,1e-3,0.4\n");
        let e = parse_csv(&text, Path::new("d.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`u_rms`") && e.contains("twice"), "{e}");
    }

    #[test]
    fn bad_cell_names_line_column_and_value() {
        let text = format!(
            "{HEADER}\n2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,2.5e-5,1e-3\n2e-5,2650,-1e-20,4e-4,1.2,1.5e-5,0.3,2.5e-5,1e-3\n"
        );
        let err = parse_csv(&text, Path::new("d.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "d.csv: line 3, column `hamaker`: value `-1e-20` is out of range: must be finite and > 0"
        );
        let text = format!("{HEADER}\n2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,abc,1e-3\n");
        let err = parse_csv(&text, Path::new("d.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "d.csv: line 2, column `eta`: value `abc` is not a number"
        );
        let text = format!("{HEADER}\n2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,2e-5,-1\n");
        let err = parse_csv(&text, Path::new("d.csv"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2, column `t_br`: value `-1`"), "{err}");
        let text = format!("{HEADER}\n2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,,1\n");
        let err = parse_csv(&text, Path::new("d.csv"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("column `eta`: value `` is empty"), "{err}");
        let text =
            format!("{HEADER},solid_fraction\n2e-5,2650,1e-20,4e-4,1.2,1.5e-5,0.3,2e-5,1,1.2\n");
        let err = parse_csv(&text, Path::new("d.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("column `solid_fraction`: value `1.2` is out of range: must be in (0, 1)"),
            "{err}"
        );
    }

    #[test]
    fn missing_column_and_empty_file_are_errors() {
        let err = parse_csv("particle_diameter,t_br\n1,1\n", Path::new("m.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("m.csv: the header has no column `particle_density`"),
            "{err}"
        );
        let err = parse_csv(&format!("{HEADER}\n"), Path::new("e.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(err, "e.csv: no data rows");
        let err = parse_csv(&format!("{HEADER}\n1,2,3\n"), Path::new("s.csv"))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("s.csv: line 2: malformed CSV"), "{err}");
    }
}
