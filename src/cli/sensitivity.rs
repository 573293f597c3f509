//! `gtab sensitivity`: total-effect Sobol indices (paper appendix A, figure 12).
//!
//! * `gtab sensitivity DATA.csv [--qoi t_br|rate] [--json] [--plot DIR]`: the indices of the
//!   spring stiffness, restitution, coupling and fluid torque on t_br (through (A3)) and the
//!   breakup rate, per cohesion law and Ad, from the appendix-A dataset (see
//!   [`crate::calibrate::sensitivity::data`]).
//! * `gtab sensitivity --model --input CASE.toml --ranges RANGES.toml [--coefficients FILE.toml]
//!   [--samples N] [--seed S] [--qoi t_br|rate|regime] [--json] [--plot DIR]`: the G-TAB model's
//!   indices over the inputs of RANGES.toml (see [`crate::calibrate::sensitivity::model`]).

use super::stdio::{input_name, is_stdio, read_text};
use crate::calibrate::sensitivity::{
    GroupResult, JansenIndices, ModelRanges, ModelSensitivity, Qoi, Scale, analyse,
    model_sensitivity, parse_sensitivity_csv, read_sensitivity_csv,
};
use crate::model::Coefficients;
use crate::model::case_file::CaseFile;
use crate::plot::sensitivity::{dataset_figure, model_figure, render_bars};
use anyhow::{Context, Result, bail};
use serde_json::{Map, Value, json};
use std::path::{Path, PathBuf};

/// The QoI of `--qoi`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum QoiArg {
    /// t_br/tau_f through the bounded transform (A3).
    #[value(name = "t_br")]
    TBr,
    /// The breakup rate dN_c/dt tau_p.
    Rate,
    /// The model's regime as 0, 1, 2 (with --model only).
    Regime,
}

/// Arguments of `gtab sensitivity`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The appendix-A dataset (CSV: cohesion, stiffness, restitution, coupling, fluid_torque,
    /// ad, realisation, outcome, t_br_over_tau_f, breakup_rate_tau_p, end_tau_f, ...); `-`
    /// reads standard input.
    #[arg(
        value_name = "DATA.csv",
        required_unless_present = "model",
        conflicts_with = "model"
    )]
    pub data: Option<PathBuf>,
    /// One QoI (default: t_br and rate; with --model also regime).
    #[arg(long, value_enum)]
    pub qoi: Option<QoiArg>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also draw the bar chart (figure 12) into this folder, PNG and SVG.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// The G-TAB model's indices over the ranges of --ranges around the case of --input.
    #[arg(long, requires_all = ["input", "ranges"])]
    pub model: bool,
    /// The case file (as `gtab predict --input`); `-` reads standard input (as may
    /// `--ranges` or `--coefficients`, one of them at a time).
    #[arg(long, value_name = "CASE.toml", requires = "model")]
    pub input: Option<PathBuf>,
    /// The ranges file (TOML: a table `[NAME]` with min, max and scale per input that varies).
    #[arg(long, value_name = "RANGES.toml", requires = "model")]
    pub ranges: Option<PathBuf>,
    /// Coefficient file; overrides the case's `[coefficients]`.
    #[arg(long, value_name = "FILE.toml", requires = "model")]
    pub coefficients: Option<PathBuf>,
    /// N base samples (N (d + 2) predictions; default: the ranges file's, else 4096).
    #[arg(long, requires = "model")]
    pub samples: Option<usize>,
    /// Seed of the sampling (default: the ranges file's, else 1).
    #[arg(long, requires = "model")]
    pub seed: Option<u64>,
}

fn qois(arg: Option<QoiArg>, model: bool) -> Result<Vec<Qoi>> {
    Ok(match arg {
        Some(QoiArg::TBr) => vec![Qoi::TBr],
        Some(QoiArg::Rate) => vec![Qoi::Rate],
        Some(QoiArg::Regime) if model => vec![Qoi::Regime],
        Some(QoiArg::Regime) => {
            bail!("--qoi regime needs --model: the dataset has no regime (allowed: t_br, rate)")
        }
        None if model => vec![Qoi::TBr, Qoi::Rate, Qoi::Regime],
        None => vec![Qoi::TBr, Qoi::Rate],
    })
}

/// Runs `gtab sensitivity`.
pub fn run(args: Args) -> Result<()> {
    if args.model {
        return run_model(&args);
    }
    let Some(data) = &args.data else {
        bail!("give DATA.csv, or --model with --input and --ranges");
    };
    let rows = if is_stdio(data) {
        parse_sensitivity_csv(&read_text(data)?, Path::new("<stdin>"))?
    } else {
        read_sensitivity_csv(data)?
    };
    let results = analyse(&rows, &qois(args.qoi, false)?)?;
    let plots = match &args.plot {
        Some(dir) => {
            let (png, svg) = render_bars(&dataset_figure(&results), &dir.join("sensitivity"))?;
            vec![png, svg]
        }
        None => vec![],
    };
    if args.json {
        let groups: Vec<Value> = results.iter().map(group_json).collect();
        let out = json!({
            "data": input_name(data),
            "rows": rows.len(),
            "groups": groups,
            "plots": plots.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_table(&data.display().to_string(), rows.len(), &results);
        for p in &plots {
            println!("{}", p.display());
        }
    }
    Ok(())
}

fn num(v: Option<f64>) -> Value {
    v.filter(|x| x.is_finite())
        .map_or(Value::Null, |x| json!(x))
}

fn group_json(r: &GroupResult) -> Value {
    let mut total = Map::new();
    let mut levels = Map::new();
    for i in &r.inputs {
        total.insert(i.name.into(), json!(i.total));
        levels.insert(i.name.into(), json!(i.levels));
    }
    let single: Vec<&str> = r
        .inputs
        .iter()
        .filter(|i| i.single_level)
        .map(|i| i.name)
        .collect();
    json!({
        "cohesion": r.cohesion.as_str(),
        "ad": r.ad,
        "qoi": r.qoi.as_str(),
        "estimator": r.estimator.as_str(),
        "total_index": total,
        "single_level": single,
        "levels": levels,
        "rows": r.rows,
        "design_points": r.design_points,
        "grid_points": r.grid_points,
        "mean": r.mean,
        "variance": r.variance,
        "zero_variance": r.zero_variance,
        "replicate_variance": num(r.replicate_variance),
        "t_br_mean": num(r.t_br_mean),
        "residual_rms": r.residual_rms,
        "interaction_terms": r.interaction_terms,
        "notes": r.notes,
    })
}

fn print_table(data: &str, rows: usize, results: &[GroupResult]) {
    println!(
        "Total-effect Sobol indices S_T (A2) of {data} ({rows} runs), per cohesion law and Ad"
    );
    println!(
        "{:<8} {:>5} {:<6} {:<15} {:>7} {:>11} {:>11} {:>11} {:>12} {:>10}",
        "cohesion",
        "Ad",
        "QoI",
        "estimator",
        "points",
        "stiffness",
        "restitution",
        "coupling",
        "fluid_torque",
        "Var(QoI)"
    );
    let mut flagged = false;
    for r in results {
        let cells: Vec<String> = r
            .inputs
            .iter()
            .map(|i| {
                flagged |= i.single_level;
                if i.single_level {
                    "-".to_string()
                } else {
                    format!("{:.4}", i.total)
                }
            })
            .collect();
        println!(
            "{:<8} {:>5} {:<6} {:<15} {:>7} {:>11} {:>11} {:>11} {:>12} {:>10.3e}",
            r.cohesion.as_str(),
            r.ad,
            r.qoi.as_str(),
            r.estimator.as_str(),
            format!("{}/{}", r.design_points, r.grid_points),
            cells[0],
            cells[1],
            cells[2],
            cells[3],
            r.variance
        );
        for n in &r.notes {
            println!("    note: {n}");
        }
    }
    println!(
        "points: distinct design points / full factorial of the observed levels; realisations of a point are averaged."
    );
    println!(
        "t_br is t_br/tau_f through (A3) (0 instantaneous, 1 no breakup); rate is dN_c/dt tau_p."
    );
    if flagged {
        println!("-: the input takes one level in the group (index 0).");
    }
}

fn run_model(args: &Args) -> Result<()> {
    let (Some(input), Some(ranges_path)) = (&args.input, &args.ranges) else {
        bail!("--model needs --input CASE.toml and --ranges RANGES.toml");
    };
    super::stdio::one_stdin(&[
        ("--input", Some(input.as_path())),
        ("--ranges", Some(ranges_path.as_path())),
        ("--coefficients", args.coefficients.as_deref()),
    ])?;
    let base = if is_stdio(input) {
        CaseFile::from_toml_str(&read_text(input)?, "<stdin>")?
    } else {
        CaseFile::load(input)?
    };
    base.resolve()
        .with_context(|| format!("invalid case ({})", input.display()))?;
    let c = match &args.coefficients {
        Some(p) if is_stdio(p) => Coefficients::from_toml_str(&read_text(p)?)?,
        Some(p) => Coefficients::load(p)?,
        None => base.coefficients.unwrap_or_default(),
    };
    let ranges = if is_stdio(ranges_path) {
        ModelRanges::from_toml_str(&read_text(ranges_path)?, "<stdin>")?
    } else {
        ModelRanges::load(ranges_path)?
    };
    let samples = args.samples.or(ranges.samples).unwrap_or(4096);
    if samples < 2 {
        bail!("--samples {samples}: must be at least 2");
    }
    let seed = args.seed.or(ranges.seed).unwrap_or(1);
    let qois = qois(args.qoi, true)?;
    let m = model_sensitivity(&base, &c, &ranges, samples, seed, &qois)
        .with_context(|| format!("{} around {}", ranges_path.display(), input.display()))?;
    let plots = match &args.plot {
        Some(dir) => {
            let (png, svg) = render_bars(&model_figure(&m), &dir.join("model_sensitivity"))?;
            vec![png, svg]
        }
        None => vec![],
    };
    if args.json {
        let mut out = model_json(&m);
        out["case"] = json!(input.display().to_string());
        out["ranges"] = json!(ranges_path.display().to_string());
        out["plots"] = json!(
            plots
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
        );
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_model_table(
            &m,
            &input.display().to_string(),
            &ranges_path.display().to_string(),
        );
        for p in &plots {
            println!("{}", p.display());
        }
    }
    Ok(())
}

fn scale_str(s: Scale) -> &'static str {
    match s {
        Scale::Linear => "linear",
        Scale::Log => "log",
    }
}

fn model_json(m: &ModelSensitivity) -> Value {
    let inputs: Vec<Value> = m
        .inputs
        .iter()
        .map(|(i, r)| {
            json!({"name": i.name(), "min": r.min, "max": r.max, "scale": scale_str(r.scale),
                   "fixed": r.is_degenerate()})
        })
        .collect();
    let qoi = |r: &JansenIndices| {
        let mut total = Map::new();
        let mut se = Map::new();
        for (k, (i, _)) in m.inputs.iter().enumerate() {
            total.insert(i.name().into(), json!(r.total[k]));
            se.insert(i.name().into(), json!(r.standard_error[k]));
        }
        json!({"total_index": total, "standard_error": se, "mean": r.mean,
               "variance": r.variance, "zero_variance": r.zero_variance})
    };
    let mut qois = Map::new();
    for (q, r) in &m.results {
        qois.insert(q.as_str().into(), qoi(r));
    }
    json!({
        "estimator": "monte_carlo_jansen",
        "samples": m.samples,
        "seed": m.seed,
        "evaluations": m.evaluations,
        "inputs": inputs,
        "qois": qois,
        "t_br_mean": num(m.t_br_mean),
        "regimes": {"instantaneous": m.regimes[0], "delayed": m.regimes[1], "none": m.regimes[2]},
    })
}

fn print_model_table(m: &ModelSensitivity, case: &str, ranges: &str) {
    println!(
        "Total-effect Sobol indices S_T of the G-TAB model around {case} over the ranges of {ranges}"
    );
    println!(
        "Jansen (1999) Monte Carlo: N = {} base samples, {} predictions, seed {}; +- one standard error",
        m.samples, m.evaluations, m.seed
    );
    print!("{:<20} {:>11} {:>11} {:<7}", "input", "min", "max", "scale");
    for (q, _) in &m.results {
        print!(" {:>17}", q.as_str());
    }
    println!();
    for (k, (i, r)) in m.inputs.iter().enumerate() {
        print!(
            "{:<20} {:>11.4e} {:>11.4e} {:<7}",
            i.name(),
            r.min,
            r.max,
            scale_str(r.scale)
        );
        for (_, res) in &m.results {
            if r.is_degenerate() {
                print!(" {:>17}", "- (fixed)");
            } else {
                print!(
                    " {:>17}",
                    format!("{:.4} +- {:.4}", res.total[k], res.standard_error[k])
                );
            }
        }
        println!();
    }
    print!("{:<52}", "Var(QoI)");
    for (_, res) in &m.results {
        print!(" {:>17}", format!("{:.4e}", res.variance));
    }
    println!();
    println!(
        "regimes over A and B: {} instantaneous, {} delayed, {} none; t_br is t_br/tau_f through (A3){}",
        m.regimes[0],
        m.regimes[1],
        m.regimes[2],
        m.t_br_mean
            .map(|t| format!(" with mean finite t_br/tau_f = {t:.4}"))
            .unwrap_or_default()
    );
}
