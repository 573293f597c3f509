//! `gtab predict`: the G-TAB model from the command line.
//!
//! * `gtab predict` with no case: the paper's Re_lambda = 64, D = 20 d_p conditions over a
//!   sweep of Ad, as a table (or a JSON array with `--json`).
//! * `gtab predict --input CASE.toml [--coefficients FILE.toml] [--json]`, or the same from
//!   flags (each flag overrides the file, or the paper's conditions when there is no file).
//! * `gtab predict --cells CELLS.csv --output OUT.csv`: one prediction per row, in parallel.

use crate::model::case_file::{CaseFile, TurbulenceTable};
use crate::model::groups::surface_energy;
use crate::model::{
    Aggregate, Case, Coefficients, ModelError, ModelOptions, Particle, Prediction,
    paper_turbulence, predict, try_predict, try_predict_batch,
};
use anyhow::{Context, Result, bail};
use serde_json::{Value, json};
use std::path::PathBuf;

/// Arguments of `gtab predict`. The turbulence flags form one specification: `--u-rms` with
/// `--eta`, `--k` with `--epsilon`, or `--re-lambda` with `--eta`; flags of two forms are a
/// usage error (exit 2), as two forms in a case file or a cells CSV are.
#[derive(clap::Args, Debug, Default)]
#[command(group(
    clap::ArgGroup::new("k_epsilon")
        .args(["k", "epsilon"])
        .multiple(true)
        .conflicts_with_all(["u_rms", "eta", "re_lambda"])
))]
#[command(group(
    clap::ArgGroup::new("u_rms_eta")
        .args(["u_rms"])
        .conflicts_with_all(["re_lambda"])
))]
pub struct Args {
    /// Case file (TOML: `[particle]`, `[aggregate]`, `[fluid]`, `[turbulence]`, optional `[coefficients]`).
    #[arg(long, value_name = "CASE.toml")]
    pub input: Option<PathBuf>,
    /// Coefficient file (TOML, e.g. written by `gtab calibrate`); overrides `[coefficients]`.
    #[arg(long, value_name = "FILE.toml")]
    pub coefficients: Option<PathBuf>,
    /// Print one JSON object (an array for the default sweep).
    #[arg(long)]
    pub json: bool,
    /// Batch mode: a CSV of cells (`-`: stdin), one row per cell, columns named as the flags
    /// below with `_` (e.g. u_rms, eta or k, epsilon; any column overrides the base case); an
    /// `id` or `cell` column is copied to the output under its own name.
    #[arg(long, value_name = "CELLS.csv", requires = "output")]
    pub cells: Option<PathBuf>,
    /// Batch mode: where to write the predictions (CSV; `-`: stdout, the summary then goes to
    /// stderr).
    #[arg(
        long = "out",
        alias = "output",
        value_name = "OUT.csv",
        requires = "cells"
    )]
    pub output: Option<PathBuf>,
    /// Worker threads for batch mode (0 = all cores; at most 4 x the cores).
    #[arg(long, default_value_t = 0, value_parser = crate::util::threads::parse_threads)]
    pub threads: usize,
    /// Particle diameter d_p (m).
    #[arg(long, allow_negative_numbers = true)]
    pub particle_diameter: Option<f64>,
    /// Particle density rho_p (kg/m^3).
    #[arg(long, allow_negative_numbers = true)]
    pub particle_density: Option<f64>,
    /// Hamaker constant A (J).
    #[arg(long, allow_negative_numbers = true)]
    pub hamaker: Option<f64>,
    /// Restitution coefficient e.
    #[arg(long, allow_negative_numbers = true)]
    pub restitution: Option<f64>,
    /// Young's modulus (Pa), for the Tabor number.
    #[arg(long, allow_negative_numbers = true)]
    pub youngs_modulus: Option<f64>,
    /// Aggregate diameter D (m).
    #[arg(long, allow_negative_numbers = true)]
    pub aggregate_diameter: Option<f64>,
    /// Solid fraction phi of the aggregate.
    #[arg(long, allow_negative_numbers = true)]
    pub solid_fraction: Option<f64>,
    /// Maximum solid fraction phi_c.
    #[arg(long, allow_negative_numbers = true)]
    pub max_solid_fraction: Option<f64>,
    /// Number of particles N_p.
    #[arg(long, allow_negative_numbers = true)]
    pub particles: Option<f64>,
    /// Fluid density rho (kg/m^3).
    #[arg(long, allow_negative_numbers = true)]
    pub fluid_density: Option<f64>,
    /// Fluid kinematic viscosity nu (m^2/s).
    #[arg(long, alias = "nu", allow_negative_numbers = true)]
    pub kinematic_viscosity: Option<f64>,
    /// u_rms (m/s), with --eta.
    #[arg(long, allow_negative_numbers = true)]
    pub u_rms: Option<f64>,
    /// Kolmogorov length eta (m), with --u-rms or --re-lambda.
    #[arg(long, allow_negative_numbers = true)]
    pub eta: Option<f64>,
    /// RANS k (m^2/s^2), with --epsilon.
    #[arg(long, allow_negative_numbers = true)]
    pub k: Option<f64>,
    /// RANS epsilon (m^2/s^3), with --k.
    #[arg(long, allow_negative_numbers = true)]
    pub epsilon: Option<f64>,
    /// Re_lambda, with --eta.
    #[arg(long, allow_negative_numbers = true)]
    pub re_lambda: Option<f64>,
}

/// The case fields a flag or a CSV column can set, by name.
const FIELDS: [&str; 16] = [
    "particle_diameter",
    "particle_density",
    "hamaker",
    "restitution",
    "youngs_modulus",
    "aggregate_diameter",
    "solid_fraction",
    "max_solid_fraction",
    "particles",
    "fluid_density",
    "kinematic_viscosity",
    "u_rms",
    "eta",
    "k",
    "epsilon",
    "re_lambda",
];

/// The case-file key of each of [`FIELDS`].
fn key_of(field: &str) -> &'static str {
    match field {
        "particle_diameter" => "particle.diameter",
        "particle_density" => "particle.density",
        "hamaker" => "particle.hamaker",
        "restitution" => "particle.restitution",
        "youngs_modulus" => "particle.youngs_modulus",
        "aggregate_diameter" => "aggregate.diameter",
        "solid_fraction" => "aggregate.solid_fraction",
        "max_solid_fraction" => "aggregate.max_solid_fraction",
        "particles" => "aggregate.particles",
        "fluid_density" => "fluid.density",
        "kinematic_viscosity" => "fluid.kinematic_viscosity",
        "u_rms" => "turbulence.u_rms",
        "eta" => "turbulence.eta",
        "k" => "turbulence.k",
        "epsilon" => "turbulence.epsilon",
        "re_lambda" => "turbulence.re_lambda",
        _ => "",
    }
}

/// The turbulence forms (u_rms + eta, k + epsilon, re_lambda + eta) a turbulence field can
/// belong to, as bits; 0b111 for the other fields.
fn forms_of(field: &str) -> u8 {
    match field {
        "u_rms" => 0b001,
        "k" | "epsilon" => 0b010,
        "re_lambda" => 0b100,
        "eta" => 0b101,
        _ => 0b111,
    }
}

/// Refuses turbulence fields of two forms among `fields` (`what` names where they come from).
fn one_turbulence_form<'a>(
    fields: impl IntoIterator<Item = &'a str> + Clone,
    what: &str,
) -> Result<()> {
    let forms = fields
        .clone()
        .into_iter()
        .fold(0b111, |f, n| f & forms_of(n));
    if forms == 0 {
        let given: Vec<&str> = fields
            .into_iter()
            .filter(|n| forms_of(n) != 0b111)
            .collect();
        bail!(
            "{what}: turbulence given in two forms ({}): give one of u_rms and eta; k and \
             epsilon; re_lambda and eta",
            given.join(", ")
        );
    }
    Ok(())
}

/// A case under construction: the file (or the paper's conditions) with overrides applied.
#[derive(Clone)]
struct Draft {
    file: CaseFile,
    /// The case-file keys that flags or columns set (their errors are not the file's).
    overridden: Vec<&'static str>,
}

impl Draft {
    /// The paper's Re_lambda = 64, D = 20 d_p aggregate with A = 8e-19 J (a delayed case).
    fn paper() -> Self {
        let t = paper_turbulence(64.0).expect("preset");
        Draft {
            file: CaseFile {
                particle: Particle {
                    diameter: 20e-6,
                    density: 2650.0,
                    hamaker: 8e-19,
                    restitution: 0.9,
                    youngs_modulus: None,
                },
                aggregate: Aggregate {
                    diameter: 400e-6,
                    solid_fraction: Some(0.6),
                    max_solid_fraction: None,
                    particles: Some(5484.0),
                },
                fluid: Default::default(),
                turbulence: TurbulenceTable {
                    u_rms: Some(t.u_rms),
                    eta: Some(t.eta),
                    ..Default::default()
                },
                coefficients: None,
                options: None,
                source: None,
            },
            overridden: Vec::new(),
        }
    }

    fn set(&mut self, name: &str, v: f64) {
        let key = key_of(name);
        if !self.overridden.contains(&key) {
            self.overridden.push(key);
        }
        let f = &mut self.file;
        let turb = &mut f.turbulence;
        match name {
            "particle_diameter" => f.particle.diameter = v,
            "particle_density" => f.particle.density = v,
            "hamaker" => f.particle.hamaker = v,
            "restitution" => f.particle.restitution = v,
            "youngs_modulus" => f.particle.youngs_modulus = Some(v),
            "aggregate_diameter" => f.aggregate.diameter = v,
            "solid_fraction" => f.aggregate.solid_fraction = Some(v),
            "max_solid_fraction" => f.aggregate.max_solid_fraction = Some(v),
            "particles" => {
                f.aggregate.particles = Some(v);
            }
            "fluid_density" => f.fluid.density = v,
            "kinematic_viscosity" => f.fluid.kinematic_viscosity = v,
            // A turbulence value replaces the other forms of turbulence input.
            "u_rms" => {
                *turb = TurbulenceTable {
                    u_rms: Some(v),
                    eta: turb.eta,
                    ..Default::default()
                }
            }
            "eta" => {
                turb.eta = Some(v);
                turb.k = None;
                turb.epsilon = None;
            }
            "k" => {
                *turb = TurbulenceTable {
                    k: Some(v),
                    epsilon: turb.epsilon,
                    ..Default::default()
                }
            }
            "epsilon" => {
                *turb = TurbulenceTable {
                    k: turb.k,
                    epsilon: Some(v),
                    ..Default::default()
                }
            }
            "re_lambda" => {
                *turb = TurbulenceTable {
                    re_lambda: Some(v),
                    eta: turb.eta,
                    ..Default::default()
                }
            }
            _ => unreachable!("unknown field {name}"),
        }
    }

    /// The case; an error of a value from the file gives its line and column.
    fn resolve(&self) -> Result<(Case, Coefficients), ModelError> {
        self.file.resolve_unlocated().map_err(|e| match e.field() {
            Some(f) if self.overridden.contains(&f) => e,
            _ => self.file.locate_error(e),
        })
    }
}

fn flag_values(a: &Args) -> Vec<(&'static str, f64)> {
    let v = [
        a.particle_diameter,
        a.particle_density,
        a.hamaker,
        a.restitution,
        a.youngs_modulus,
        a.aggregate_diameter,
        a.solid_fraction,
        a.max_solid_fraction,
        a.particles,
        a.fluid_density,
        a.kinematic_viscosity,
        a.u_rms,
        a.eta,
        a.k,
        a.epsilon,
        a.re_lambda,
    ];
    FIELDS
        .iter()
        .zip(v)
        .filter_map(|(n, v)| v.map(|v| (*n, v)))
        .collect()
}

/// Runs `gtab predict`.
pub fn run(args: Args) -> Result<()> {
    let flags = flag_values(&args);
    let mut draft = match &args.input {
        Some(path) => Draft {
            file: CaseFile::load(path)?,
            overridden: Vec::new(),
        },
        None => Draft::paper(),
    };
    for (n, v) in &flags {
        draft.set(n, *v);
    }
    let coeff_override = match &args.coefficients {
        Some(p) => Some(Coefficients::load(p)?),
        None => None,
    };
    if let (Some(cells), Some(output)) = (&args.cells, &args.output) {
        return run_cells(&draft, coeff_override, cells, output, &args);
    }
    if args.input.is_none() && flags.is_empty() {
        return sweep_table(coeff_override.unwrap_or_default(), args.json);
    }
    let source = args
        .input
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "command-line flags".into());
    let (case, c) = draft.resolve().map_err(|e| match e {
        ModelError::At { .. } => anyhow::Error::new(e),
        e => anyhow::anyhow!("invalid case ({source}): {e}"),
    })?;
    let c = coeff_override.unwrap_or(c);
    let p = try_predict(&case, &c).map_err(|e| anyhow::anyhow!("invalid case ({source}): {e}"))?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&prediction_json(&case, &c, &p))?
        );
    } else {
        print_human(&case, &c, &p);
    }
    Ok(())
}

fn num(v: Option<f64>) -> Value {
    match v {
        Some(x) if x.is_finite() => json!(x),
        _ => Value::Null,
    }
}

/// The JSON object of one prediction (the keys the README lists, and more).
pub fn prediction_json(case: &Case, c: &Coefficients, p: &Prediction) -> Value {
    json!({
        "regime": p.regime.as_str(),
        "t_br": num(p.t_br),
        "t_br_over_tau_f": num(p.t_br_over_tau_f),
        "breakup_rate": p.breakup_rate,
        "breakup_rate_tau_p": p.breakup_rate * p.groups.tau_p,
        "full_fragmentation_time": num(p.full_fragmentation_time),
        "criterion_agrees": p.criterion_agrees,
        "ad": p.groups.ad,
        "ad_eta": p.groups.ad_eta,
        "re_d": p.groups.re_d,
        "re_lambda": p.groups.re_lambda,
        "gamma": p.groups.gamma,
        "bond": p.closures.bond,
        "tabor": num(p.groups.tabor),
        "granular_temperature": p.closures.granular_temperature,
        "solids_viscosity": p.closures.solids_viscosity,
        "solids_pressure": p.closures.solids_pressure,
        "tau_p": p.groups.tau_p,
        "tau_f": p.groups.tau_f,
        "u_rms": case.turbulence().u_rms,
        "eta": case.turbulence().eta,
        "epsilon": case.turbulence().epsilon,
        "solid_fraction": case.solid_fraction(),
        "particles": case.particles(),
        "damping": p.response.damping,
        "damping_time": p.response.damping_time,
        "omega_sq": p.response.omega_sq,
        "ad_c": num(Some(p.response.ad_c)),
        "max_y": num(Some(p.response.max_y)),
        "model_t_br": num(p.response.t_br),
        "coefficients": c,
    })
}

fn fmt_opt(v: Option<f64>) -> String {
    match v {
        Some(x) => format!("{x:.4e}"),
        None => "inf".into(),
    }
}

fn print_human(case: &Case, c: &Coefficients, p: &Prediction) {
    let g = &p.groups;
    println!("G-TAB prediction (Yao & Capecelatro 2021, section 4)");
    println!("  regime                 {}", p.regime.as_str());
    println!("  t_br                   {} s", fmt_opt(p.t_br));
    println!("  t_br/tau_f             {}", fmt_opt(p.t_br_over_tau_f));
    println!("  breakup rate dN_c/dt   {:.4e} 1/s", p.breakup_rate);
    println!(
        "  full fragmentation at  {} s",
        fmt_opt(p.full_fragmentation_time)
    );
    println!("  Ad, Ad_eta             {:.4}, {:.4}", g.ad, g.ad_eta);
    println!("  Re_D, Re_lambda        {:.3}, {:.3}", g.re_d, g.re_lambda);
    println!(
        "  tau_p, tau_f           {:.4e} s, {:.4e} s",
        g.tau_p, g.tau_f
    );
    println!(
        "  Theta, mu_p, Bo        {:.4e} m^2/s^2, {:.4e} Pa s, {:.4}",
        p.closures.granular_temperature, p.closures.solids_viscosity, p.closures.bond
    );
    println!(
        "  oscillator             {:?}-damped, Ad_c = {:.4}, max y = {:.4}, (4.13) agrees: {}",
        p.response.damping, p.response.ad_c, p.response.max_y, p.criterion_agrees
    );
    println!(
        "  case                   d_p = {:e} m, D = {:e} m, phi = {}, N_p = {}",
        case.particle().diameter,
        case.aggregate_diameter(),
        case.solid_fraction(),
        case.particles()
    );
    println!(
        "  coefficients           C_F = {}, C_k = {:e}, C_d = {}, C_b = {}, C_Theta = {}",
        c.c_f, c.c_k, c.c_d, c.c_b, c.c_theta
    );
}

/// The adhesion numbers of the default sweep (the paper's Ad range, table 1, figure 6).
const SWEEP_AD: [f64; 14] = [
    0.0, 0.3, 0.6, 1.2, 1.5, 1.8, 2.4, 3.0, 3.6, 4.2, 4.4, 4.6, 6.0, 9.0,
];

fn sweep_table(c: Coefficients, json_out: bool) -> Result<()> {
    let base = Draft::paper();
    let t = paper_turbulence(64.0).expect("preset");
    let delta = ModelOptions::default().surface_energy_distance;
    let mut rows = Vec::new();
    for ad in SWEEP_AD {
        // Ad = 2 gamma/(rho_p u^2 d_p) and gamma = A/(24 pi delta^2).
        let gamma = ad * 2650.0 * t.u_rms * t.u_rms * 20e-6 / 2.0;
        let hamaker = gamma * 24.0 * std::f64::consts::PI * delta * delta;
        debug_assert!((surface_energy(hamaker, delta) - gamma).abs() <= 1e-12 * gamma.max(1.0));
        let mut d = base.clone();
        d.set("hamaker", hamaker);
        let (case, _) = d.resolve()?;
        rows.push((ad, hamaker, case, try_predict(&case, &c)?));
    }
    if json_out {
        let v: Vec<Value> = rows
            .iter()
            .map(|(ad, a, case, p)| {
                let mut o = prediction_json(case, &c, p);
                o["hamaker"] = json!(a);
                o["ad_input"] = json!(ad);
                o
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let g = rows[0].3.groups;
    println!(
        "G-TAB over Ad: Re_lambda = {:.1}, D = 20 d_p, d_p = 20 um, d_p/eta = {:.2}, u_rms = {:.3} m/s, tau_f = {:.3e} s, tau_p = {:.3e} s",
        g.re_lambda, g.dp_over_eta, t.u_rms, g.tau_f, g.tau_p
    );
    println!(
        "{:>6} {:>11} {:>8} {:>14} {:>12} {:>11} {:>14} {:>9}",
        "Ad", "A (J)", "Ad_eta", "regime", "t_br (s)", "t_br/tau_f", "dNc/dt tau_p", "damping"
    );
    for (ad, a, _, p) in &rows {
        println!(
            "{:>6.2} {:>11.3e} {:>8.3} {:>14} {:>12} {:>11} {:>14.2} {:>9}",
            ad,
            a,
            p.groups.ad_eta,
            p.regime.as_str(),
            fmt_opt(p.t_br),
            p.t_br_over_tau_f
                .map(|x| format!("{x:.2}"))
                .unwrap_or_else(|| "inf".into()),
            p.breakup_rate * p.groups.tau_p,
            format!("{:?}", p.response.damping).to_lowercase(),
        );
    }
    Ok(())
}

fn run_cells(
    base: &Draft,
    coeff_override: Option<Coefficients>,
    cells: &PathBuf,
    output: &PathBuf,
    args: &Args,
) -> Result<()> {
    let from_stdin = cells.as_os_str() == "-";
    let name = if from_stdin {
        "<stdin>".to_string()
    } else {
        cells.display().to_string()
    };
    let source: Box<dyn std::io::Read> = if from_stdin {
        Box::new(std::io::stdin().lock())
    } else {
        Box::new(std::fs::File::open(cells).with_context(|| format!("{name}: cannot open"))?)
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(source);
    let raw_headers = rdr
        .headers()
        .with_context(|| format!("{name}: no header row"))?
        .clone();
    let headers: Vec<String> = raw_headers.iter().map(|h| h.to_ascii_lowercase()).collect();
    for (j, h) in headers.iter().enumerate() {
        if headers[..j].contains(h) {
            bail!(
                "{name}: column `{}` appears twice in the header (columns {} and {})",
                crate::model::error::clip(h, 200),
                headers[..j].iter().position(|x| x == h).unwrap_or(0) + 1,
                j + 1
            );
        }
    }
    let id_col = headers.iter().position(|h| h == "id" || h == "cell");
    // The id column keeps its name (as written) in the output; `cell` numbers rows otherwise.
    let id_name = id_col.map_or("cell", |j| raw_headers.get(j).unwrap_or("cell"));
    let mut cols = Vec::new();
    for (j, h) in headers.iter().enumerate() {
        if let Some(f) = FIELDS.iter().find(|f| **f == h.as_str()) {
            cols.push((j, *f));
        } else if Some(j) != id_col && !args.json {
            eprintln!(
                "warning: {name}: column `{}` is not a case field; ignored",
                crate::model::error::clip(h, 200)
            );
        }
    }
    if cols.is_empty() {
        bail!(
            "{name}: no column names a case field; expected some of: {}",
            FIELDS.join(", ")
        );
    }
    one_turbulence_form(cols.iter().map(|(_, f)| *f), &name)?;
    let flag_fields: Vec<&str> = flag_values(args).iter().map(|(n, _)| *n).collect();
    if flag_fields.iter().any(|f| forms_of(f) != 0b111) {
        one_turbulence_form(
            cols.iter()
                .map(|(_, f)| *f)
                .chain(flag_fields.iter().copied()),
            &format!("{name} and the flags"),
        )?;
    }
    let base_coeffs = base.file.coefficients.unwrap_or_default();
    let c = coeff_override.unwrap_or(base_coeffs);
    let mut ids = Vec::new();
    let mut cases = Vec::new();
    let mut lines = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        // Line numbers: the header is line 1.
        let line = rec
            .as_ref()
            .ok()
            .and_then(|r| r.position().map(|p| p.line()))
            .unwrap_or(i as u64 + 2);
        let rec = rec.with_context(|| format!("{name}: row {}", i + 1))?;
        let mut d = base.clone();
        for &(j, field) in &cols {
            let raw = rec.get(j).unwrap_or("");
            let v: f64 = raw.parse().map_err(|_| {
                anyhow::anyhow!(
                    "{name}: line {line}, row {}, column `{field}`: `{}` is not a number",
                    i + 1,
                    crate::model::error::clip(raw, 200)
                )
            })?;
            d.set(field, v);
        }
        let (case, _) = d
            .resolve()
            .map_err(|e| anyhow::anyhow!("{name}: line {line}, row {}: {e}", i + 1))?;
        ids.push(
            id_col
                .and_then(|j| rec.get(j).map(str::to_string))
                .unwrap_or_else(|| i.to_string()),
        );
        cases.push(case);
        lines.push(line);
    }
    if cases.is_empty() {
        bail!("{name}: no rows");
    }
    let mut out = vec![predict(&cases[0], &c); cases.len()];
    let start = std::time::Instant::now();
    crate::util::threads::with_threads(args.threads, || try_predict_batch(&cases, &c, &mut out))
        .map_err(|(i, e)| anyhow::anyhow!("{name}: line {}, row {}: {e}", lines[i], i + 1))?;
    let seconds = start.elapsed().as_secs_f64();
    let to_stdout = write_predictions(output, id_name, &ids, &out)?;
    let counts = |r: crate::model::Regime| out.iter().filter(|p| p.regime == r).count();
    // With the predictions on stdout, the summary goes to stderr.
    let say = |line: String| {
        if to_stdout {
            eprintln!("{line}");
        } else {
            println!("{line}");
        }
    };
    if args.json {
        say(format!(
            "{}",
            json!({
                "cells": out.len(),
                "output": output.display().to_string(),
                "instantaneous": counts(crate::model::Regime::Instantaneous),
                "delayed": counts(crate::model::Regime::Delayed),
                "none": counts(crate::model::Regime::None),
                "seconds": seconds,
            })
        ));
    } else {
        say(format!(
            "{} cells -> {} ({} instantaneous, {} delayed, {} none) in {:.3} s",
            out.len(),
            output.display(),
            counts(crate::model::Regime::Instantaneous),
            counts(crate::model::Regime::Delayed),
            counts(crate::model::Regime::None),
            seconds
        ));
    }
    Ok(())
}

/// The predictions as CSV into `output` ("-": stdout), one row per cell under its id;
/// returns whether they went to stdout.
fn write_predictions(
    output: &PathBuf,
    id_name: &str,
    ids: &[String],
    out: &[Prediction],
) -> Result<bool> {
    let to_stdout = output.as_os_str() == "-";
    let oname = if to_stdout {
        "<stdout>".to_string()
    } else {
        output.display().to_string()
    };
    let sink: Box<dyn std::io::Write> = if to_stdout {
        Box::new(std::io::stdout().lock())
    } else {
        Box::new(std::fs::File::create(output).with_context(|| format!("{oname}: cannot write"))?)
    };
    let mut w = csv::Writer::from_writer(sink);
    w.write_record([
        id_name,
        "regime",
        "t_br",
        "t_br_over_tau_f",
        "breakup_rate",
        "ad",
        "ad_eta",
        "re_d",
        "re_lambda",
        "bond",
        "granular_temperature",
        "solids_viscosity",
        "tau_p",
        "tau_f",
    ])
    .with_context(|| format!("{oname}: cannot write"))?;
    for (id, p) in ids.iter().zip(out) {
        let g = &p.groups;
        w.write_record([
            id.clone(),
            p.regime.as_str().to_string(),
            fmt_csv(p.t_br),
            fmt_csv(p.t_br_over_tau_f),
            format!("{:e}", p.breakup_rate),
            format!("{:e}", g.ad),
            format!("{:e}", g.ad_eta),
            format!("{:e}", g.re_d),
            format!("{:e}", g.re_lambda),
            format!("{:e}", p.closures.bond),
            format!("{:e}", p.closures.granular_temperature),
            format!("{:e}", p.closures.solids_viscosity),
            format!("{:e}", g.tau_p),
            format!("{:e}", g.tau_f),
        ])
        .with_context(|| format!("{oname}: cannot write"))?;
    }
    w.flush()
        .with_context(|| format!("{oname}: cannot write"))?;
    Ok(to_stdout)
}

fn fmt_csv(v: Option<f64>) -> String {
    match v {
        Some(x) => format!("{x:e}"),
        None => "inf".into(),
    }
}
