//! `gtab plot <kind> ...`: the figures, PNG and SVG (see [`crate::plot::figures`]).
//!
//! * `gtab plot breakup-time DATA.csv [--coefficients FIT.toml] --out STEM` (figure 10)
//! * `gtab plot parity DATA.csv [--coefficients FIT.toml] --out STEM`
//! * `gtab plot regime-map DATA.csv [--coefficients FIT.toml] --out STEM` (figure 8)
//! * `gtab plot breakup-rate DATA.csv [--coefficients FIT.toml] --out STEM` (figure 9)
//! * `gtab plot dataset DATA.csv... [--coefficients FIT.toml] --out DIR` (the four above; every
//!   dataset figure takes several DATA files and draws their rows together)
//! * `gtab plot history RUN/timeseries.csv... --out STEM` (figure 6: STEM_n_c, STEM_r_g)
//! * `gtab plot spectrum SPECTRUM.csv [--kinematic-viscosity NU] --out STEM` (Kolmogorov units)
//!
//! STEM is a path without extension: STEM.png and STEM.svg are written.

use crate::model::Coefficients;
use crate::plot::chart::{render, render_panels};
use crate::plot::figures;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// A dataset figure's inputs.
#[derive(clap::Args, Debug, Clone)]
pub struct DataArgs {
    /// The dataset CSV (`-`: standard input); the rows of several are drawn together.
    #[arg(required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// Coefficients for the model curves (default: the paper's).
    #[arg(long, value_name = "FIT.toml")]
    pub coefficients: Option<PathBuf>,
    /// Output path without extension (a folder for `dataset`).
    #[arg(long, alias = "output")]
    pub out: PathBuf,
    /// Where the data came from, for the titles: dns, synthetic, or auto (DNS when a row has
    /// an `end_time`, which only coupled runs write; else no claim).
    #[arg(long, value_enum, default_value_t = SourceArg::Auto)]
    pub source: SourceArg,
}

/// `--source` of the dataset figures.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceArg {
    /// From the rows.
    Auto,
    /// Euler-Lagrange DNS.
    Dns,
    /// The model with scatter (a `runner = "model"` campaign).
    Synthetic,
}

/// Which figure.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum Kind {
    /// t_br/tau_f against Ad_eta with the fitted curves and regime lines (figure 10).
    BreakupTime(DataArgs),
    /// Predicted against measured t_br/tau_f.
    Parity(DataArgs),
    /// gamma/eta against rho_p u_rms^2 with the Ad_eta,crit line (figure 8).
    RegimeMap(DataArgs),
    /// dN_c/dt tau_p against Re_D (1 - Ad_eta/Ad_eta,crit) with (4.15) (figure 9).
    BreakupRate(DataArgs),
    /// All four dataset figures into the folder --out.
    Dataset(DataArgs),
    /// The energy spectrum of `gtab turbulence --spectrum` (columns k, E) in Kolmogorov units,
    /// k eta against E/(eps nu^5)^(1/4), with eps = 2 nu sum k^2 E dk from the spectrum itself.
    Spectrum {
        /// The spectrum CSV (k in rad/m, E in m^3/s^2; shells k = m 2 pi / L).
        file: PathBuf,
        /// Kinematic viscosity nu (m^2/s).
        #[arg(long = "kinematic-viscosity", alias = "nu", default_value_t = 1.5e-5)]
        nu: f64,
        /// Largest resolved wavenumber pi/dx (rad/m); default: the last shell.
        #[arg(long)]
        k_max: Option<f64>,
        /// Title; default "Energy spectrum, DNS".
        #[arg(long)]
        title: Option<String>,
        /// Output path without extension: STEM.png and STEM.svg.
        #[arg(long, alias = "output")]
        out: PathBuf,
    },
    /// N_c(t) and R_g(t) from `gtab simulate` timeseries.csv files (figure 6).
    History {
        /// timeseries.csv files (one curve each, labelled by the adhesion number in the run
        /// folder's name and its result.json; at most 8 runs a panel).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Output path prefix: PREFIX_n_c.{png,svg} and PREFIX_r_g.{png,svg}.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Arguments of `gtab plot`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The figure to make.
    #[command(subcommand)]
    pub kind: Kind,
}

type Loaded = (
    Vec<crate::calibrate::dataset::DataRow>,
    Coefficients,
    figures::FigureContext,
);

fn load(a: &DataArgs) -> anyhow::Result<Loaded> {
    let rows =
        super::calibrate::read_datasets(&a.data, ("--coefficients", a.coefficients.as_deref()))?;
    let (c, sigma) = match &a.coefficients {
        Some(p) if super::stdio::is_stdio(p) => {
            let text = super::stdio::read_text(p)?;
            let c = Coefficients::from_toml_str(&text).context("--coefficients <stdin>")?;
            (c, figures::Sigma::from_toml(&text))
        }
        Some(p) => {
            let c =
                Coefficients::load(p).with_context(|| format!("--coefficients {}", p.display()))?;
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("--coefficients {}", p.display()))?;
            (c, figures::Sigma::from_toml(&text))
        }
        None => (Coefficients::default(), figures::Sigma::default()),
    };
    let source = match a.source {
        SourceArg::Auto => figures::DataSource::from_rows(&rows),
        SourceArg::Dns => figures::DataSource::Dns,
        SourceArg::Synthetic => figures::DataSource::Synthetic,
    };
    Ok((rows, c, figures::FigureContext { source, sigma }))
}

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let name = stem
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    stem.with_file_name(format!("{name}{suffix}"))
}

/// Makes the figure; returns the files written.
pub fn make(kind: &Kind) -> anyhow::Result<Vec<PathBuf>> {
    let one = |chart: crate::plot::chart::Chart, out: &Path| -> anyhow::Result<Vec<PathBuf>> {
        let (png, svg) = render(&chart, out)?;
        Ok(vec![png, svg])
    };
    match kind {
        Kind::BreakupTime(a) => {
            let (rows, c, ctx) = load(a)?;
            one(figures::breakup_time(&rows, &c, &ctx), &a.out)
        }
        Kind::Parity(a) => {
            let (rows, c, ctx) = load(a)?;
            one(figures::parity(&rows, &c, &ctx), &a.out)
        }
        Kind::RegimeMap(a) => {
            let (rows, c, ctx) = load(a)?;
            one(figures::regime_map(&rows, &c, &ctx), &a.out)
        }
        Kind::BreakupRate(a) => {
            let (rows, c, ctx) = load(a)?;
            one(figures::breakup_rate(&rows, &c, &ctx), &a.out)
        }
        Kind::Dataset(a) => {
            let (rows, c, ctx) = load(a)?;
            let (files, skipped) = figures::dataset_figures(&rows, &c, &ctx, &a.out)?;
            for s in skipped {
                eprintln!("skipped {s}");
            }
            Ok(files)
        }
        Kind::Spectrum {
            file,
            nu,
            k_max,
            title,
            out,
        } => {
            let spec = read_spectrum(file)?;
            anyhow::ensure!(
                nu.is_finite() && *nu > 0.0,
                "--kinematic-viscosity {nu}: needs a finite value > 0"
            );
            let dk = spec[0].0;
            let eps: f64 = spec.iter().map(|(k, e)| 2.0 * nu * k * k * e * dk).sum();
            anyhow::ensure!(eps > 0.0, "{}: the spectrum has no energy", file.display());
            let k_max = k_max.unwrap_or(spec[spec.len() - 1].0);
            let title = title
                .clone()
                .unwrap_or_else(|| "Energy spectrum, DNS".into());
            let png = out.with_extension("png");
            crate::cli::turbulence::spectrum_png(&png, &spec, eps, *nu, k_max, &title)?;
            Ok(vec![png, out.with_extension("svg")])
        }
        Kind::History { files, out } => {
            let runs = files
                .iter()
                .map(|f| figures::read_history(f))
                .collect::<Result<Vec<_>, _>>()?;
            let (a, b) = figures::history(&runs);
            let mut v = Vec::new();
            for (charts, suffix) in [(a, "_n_c"), (b, "_r_g")] {
                let (png, svg) = render_panels(&charts, &with_suffix(out, suffix))?;
                v.extend([png, svg]);
            }
            Ok(v)
        }
    }
}

/// The (k, E) rows of a spectrum CSV with a header naming `k` and `E`.
fn read_spectrum(path: &Path) -> anyhow::Result<Vec<(f64, f64)>> {
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| path.display().to_string())?;
    let h = rd.headers()?.clone();
    let col = |n: &str| {
        h.iter()
            .position(|x| x == n)
            .with_context(|| format!("{}: the header has no column `{n}`", path.display()))
    };
    let (ik, ie) = (col("k")?, col("E")?);
    let mut v = Vec::new();
    for r in rd.records() {
        let r = r.with_context(|| path.display().to_string())?;
        let line = r.position().map_or(0, |p| p.line());
        let get = |i: usize, n: &str| -> anyhow::Result<f64> {
            let c = r.get(i).unwrap_or("");
            c.parse::<f64>().map_err(|_| {
                anyhow::anyhow!(
                    "{}: line {line}, column `{n}`: value `{c}` is not a number",
                    path.display()
                )
            })
        };
        v.push((get(ik, "k")?, get(ie, "E")?));
    }
    anyhow::ensure!(
        v.len() >= 2 && v[0].0 > 0.0,
        "{}: needs at least 2 shells with k > 0",
        path.display()
    );
    Ok(v)
}

/// Runs `gtab plot`.
pub fn run(args: Args) -> anyhow::Result<()> {
    for f in make(&args.kind)? {
        println!("{}", f.display());
    }
    Ok(())
}
