//! `gtab turbulence`: spins up forced homogeneous isotropic turbulence (paper section 2.2) and
//! saves the stationary field for reuse by the coupled runs.

use crate::cli::progress::Bar;
use crate::dns::fluid::spinup::{self, HistoryRow};
use crate::dns::fluid::{
    CflMeasure, FluidError, FluidParams, FluidSolver, FluidState, ForcingTarget, Grid, Preset,
    SpinUpOptions,
};
use crate::util::progress::Progress;
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `gtab turbulence` (boxed, so the CLI's command enum stays small).
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    /// The options.
    pub opts: Box<Options>,
}

/// The options of `gtab turbulence`.
#[derive(clap::Args, Debug)]
pub struct Options {
    /// A paper case: re30 (32^3), re43 (64^3) or re64 (128^3), L = 8 mm, nu = 1.5e-5 m^2/s;
    /// explicit options override its values.
    #[arg(long)]
    pub preset: Option<String>,
    /// Cells per direction N (4 to 1024).
    #[arg(long)]
    pub grid: Option<usize>,
    /// Box side L (m).
    #[arg(long = "box")]
    pub box_l: Option<f64>,
    /// Kinematic viscosity nu (m^2/s).
    #[arg(long = "kinematic-viscosity", alias = "nu")]
    pub nu: Option<f64>,
    /// Target Taylor-microscale Reynolds number.
    #[arg(long = "re-lambda")]
    pub re_lambda: Option<f64>,
    /// Target dissipation rate (m^2/s^3) instead of a Re_lambda target.
    #[arg(long, conflicts_with = "re_lambda")]
    pub epsilon: Option<f64>,
    /// Simulated time (s); default 10 estimated eddy-turnover times k/epsilon.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Seed of the initial random field.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where to save the final field (a fluid checkpoint).
    #[arg(long, alias = "output")]
    pub out: PathBuf,
    /// Peak of the initial k^4 exp(-2 (k/k_p)^2) spectrum, in units of 2 pi / L.
    #[arg(long, default_value_t = 3.0)]
    pub peak_mode: f64,
    /// Convective CFL number.
    #[arg(long)]
    pub cfl: Option<f64>,
    /// How the CFL number measures the flow speed: pointwise (the largest cell speed) or
    /// component-maxima (max|u| + max|v| + max|w|).
    #[arg(long, value_enum, default_value_t = CflMeasureArg::Pointwise)]
    pub cfl_measure: CflMeasureArg,
    /// Continue from OUT.partial, the checkpoint an interrupted run left.
    #[arg(long)]
    pub resume: bool,
    /// Wall seconds between checkpoints to OUT.partial.
    #[arg(long, default_value_t = 60.0)]
    pub checkpoint_interval: f64,
    /// Write the per-step history (time, tke, epsilon, re_lambda, q_t, ...) as CSV.
    #[arg(long)]
    pub history: Option<PathBuf>,
    /// Write the final energy spectrum (k, E) as CSV.
    #[arg(long)]
    pub spectrum: Option<PathBuf>,
    /// Draw the final energy spectrum in Kolmogorov units (k eta, E/(eps nu^5)^(1/4)) with the
    /// (k eta)^(-5/3) line as a PNG, and as an SVG beside it.
    #[arg(long)]
    pub spectrum_png: Option<PathBuf>,
    /// Worker threads (0 = all cores; at most 4 x the cores).
    #[arg(long, default_value_t = 0, value_parser = crate::util::threads::parse_threads)]
    pub threads: usize,
    /// Print a JSON summary on stdout (no progress bar).
    #[arg(long)]
    pub json: bool,
}

fn fluid_err(e: FluidError) -> anyhow::Error {
    if e.is_run_failure() {
        anyhow::Error::new(crate::util::RunFailure(e.to_string()))
    } else {
        anyhow::Error::new(e)
    }
}

/// Runs `gtab turbulence`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let args = *args.opts;
    crate::util::threads::with_threads(args.threads, || run_inner(args))
}

fn run_inner(args: Options) -> anyhow::Result<()> {
    let preset = args
        .preset
        .as_deref()
        .map(Preset::parse)
        .transpose()
        .map_err(anyhow::Error::new)?;
    let n = args
        .grid
        .or(preset.map(|p| p.grid_n()))
        .context("--grid N (or --preset) is required")?;
    let l = args
        .box_l
        .or(preset.map(|_| Preset::BOX))
        .context("--box L (or --preset) is required")?;
    let nu = args.nu.or(preset.map(|_| Preset::NU)).unwrap_or(Preset::NU);
    let target = match (
        args.epsilon,
        args.re_lambda.or(preset.map(|p| p.re_lambda())),
    ) {
        (Some(e), _) => ForcingTarget::Dissipation(e),
        (None, Some(r)) => ForcingTarget::ReLambda(r),
        (None, None) => anyhow::bail!("--re-lambda TARGET (or --epsilon, or --preset) is required"),
    };
    let grid = Grid::new(n, l)?;
    let mut params = FluidParams {
        nu,
        ..FluidParams::default()
    };
    params.forcing.target = target;
    if let Some(c) = args.cfl {
        params.cfl = c;
    }
    params.cfl_measure = match args.cfl_measure {
        CflMeasureArg::Pointwise => CflMeasure::Pointwise,
        CflMeasureArg::ComponentMaxima => CflMeasure::ComponentMaxima,
    };
    params.validate()?;
    if args.checkpoint_interval.is_nan() || args.checkpoint_interval <= 0.0 {
        anyhow::bail!(
            "--checkpoint-interval {} must be > 0 (s)",
            args.checkpoint_interval
        );
    }
    let mut solver = FluidSolver::new(&grid, &params)?;
    let (k0, eps0) = spinup::stationary_estimate(&grid, &params);
    let duration = args.duration.unwrap_or(10.0 * k0 / eps0);
    if !(duration.is_finite() && duration > 0.0) {
        anyhow::bail!("--duration {duration} must be > 0 (s)");
    }
    let partial = partial_path(&args.out);
    let mut state = if args.resume && partial.exists() {
        let s = FluidState::load(&partial)?;
        if s.grid != grid {
            anyhow::bail!(
                "{}: grid {}^3 of {} m does not match the requested {}^3 of {} m",
                partial.display(),
                s.grid.n,
                s.grid.l,
                n,
                l
            );
        }
        s
    } else {
        spinup::initial_state(&mut solver, args.seed, args.peak_mode)
    };
    let opts = SpinUpOptions {
        end_time: duration,
        checkpoint: Some(partial.clone()),
        checkpoint_interval: args.checkpoint_interval,
        ..SpinUpOptions::default()
    };
    let mut bar = Bar::new(args.json, "s simulated");
    bar.phase("spin-up", (duration - state.time).max(0.0), "s simulated");
    let rep = spinup::spin_up(&mut solver, &mut state, &opts, &mut bar).map_err(fluid_err)?;
    state.save(&args.out)?;
    let _ = std::fs::remove_file(&partial);

    let fin = solver.statistics(&state);
    let window_from = 0.5 * duration;
    let (re_w, k_w, eps_w) =
        rep.window_mean(window_from)
            .unwrap_or((fin.re_lambda, fin.tke, fin.epsilon));
    let w = crate::dns::fluid::FlowStats::from_k_epsilon(&grid, nu, k_w, eps_w);
    let div_max = rep
        .history
        .iter()
        .map(|r| r.divergence_max)
        .fold(0.0f64, f64::max);
    if let Some(p) = &args.history {
        write_history(p, &rep.history)?;
    }
    let spec = solver.spectrum(&state);
    if let Some(p) = &args.spectrum {
        write_spectrum(p, &spec)?;
    }
    if let Some(p) = &args.spectrum_png {
        let title = format!("Energy spectrum, DNS {n}^{{3}}, Re_{{λ}} = {re_w:.1}");
        spectrum_png(p, &spec, w.epsilon, nu, grid.k_max(), &title)
            .with_context(|| format!("drawing {}", p.display()))?;
    }
    let summary = serde_json::json!({
        "re_lambda": re_w,
        "u_rms": w.u_rms,
        "epsilon": w.epsilon,
        "eta": w.eta,
        "lambda": w.lambda,
        "tau_f": w.tau_f,
        "k_max_eta": w.k_max_eta,
        "tke": w.tke,
        "integral_length": fin.integral_length,
        "divergence_max": div_max,
        "steps": state.step,
        "steps_this_run": rep.steps,
        "wall_seconds": rep.wall_seconds,
        "simulated_time": state.time,
        "window_from": window_from,
        "grid": n,
        "box": l,
        "nu": nu,
        "target": match target {
            ForcingTarget::ReLambda(r) => serde_json::json!({"re_lambda": r}),
            ForcingTarget::Dissipation(e) => serde_json::json!({"epsilon": e}),
            ForcingTarget::None => serde_json::json!(null),
        },
        "final": fin,
        "out": args.out.display().to_string(),
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{} steps to t = {:.4e} s in {:.1} s: Re_lambda {:.2} (mean over t >= {:.3e} s), u_rms {:.4} m/s, epsilon {:.4e} m^2/s^3, eta {:.3e} m, k_max eta {:.3}, max div {:.2e} 1/s; saved {}",
            state.step,
            state.time,
            rep.wall_seconds,
            re_w,
            window_from,
            w.u_rms,
            w.epsilon,
            w.eta,
            w.k_max_eta,
            div_max,
            args.out.display()
        );
    }
    Ok(())
}

/// The running checkpoint of a spin-up into `out`: OUT.partial, removed at the end.
fn partial_path(out: &std::path::Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// The energy spectrum as CSV (columns k, E).
fn write_spectrum(p: &std::path::Path, spec: &[(f64, f64)]) -> anyhow::Result<()> {
    let mut wtr = csv::Writer::from_path(p).with_context(|| format!("{}", p.display()))?;
    wtr.write_record(["k", "E"])?;
    for (k, e) in spec {
        wtr.write_record([format!("{k:e}"), format!("{e:e}")])?;
    }
    wtr.flush()?;
    Ok(())
}

fn write_history(p: &std::path::Path, h: &[HistoryRow]) -> anyhow::Result<()> {
    let mut wtr = csv::Writer::from_path(p).with_context(|| format!("{}", p.display()))?;
    for r in h {
        wtr.serialize(r)?;
    }
    wtr.flush()?;
    Ok(())
}

/// Draws E(k) on log axes with the Kolmogorov reference 1.5 eps^(2/3) k^(-5/3).
/// The energy spectrum in Kolmogorov units, k eta against E / (eps nu^5)^(1/4), with the
/// inertial-range line 1.5 (k eta)^(-5/3) and k_max eta (rad/m); `path` (PNG) and the SVG
/// beside it. `eps` in m^2/s^3, `nu` in m^2/s, the spectrum as (k in rad/m, E in m^3/s^2).
pub fn spectrum_png(
    path: &std::path::Path,
    spec: &[(f64, f64)],
    eps: f64,
    nu: f64,
    k_max: f64,
    title: &str,
) -> anyhow::Result<()> {
    use crate::plot::chart::{Chart, Curve, Dash, render};
    // Shells up to k_max = pi/dx (the corner shells beyond are incomplete).
    let eta = (nu * nu * nu / eps).powf(0.25);
    let e_unit = (eps * nu.powi(5)).powf(0.25);
    let pts: Vec<(f64, f64)> = spec
        .iter()
        .copied()
        .filter(|(k, e)| *e > 0.0 && *k <= k_max * (1.0 + 1e-12))
        .map(|(k, e)| (k * eta, e / e_unit))
        .collect();
    anyhow::ensure!(
        pts.len() >= 2,
        "the spectrum has fewer than 2 non-empty shells"
    );
    let mut chart = Chart::new(title, "k η", "E(k) / (ε ν^{5})^{1/4}");
    chart.x_log = true;
    chart.y_log = true;
    let (x0, x1) = (pts[0].0 / 1.2, pts[pts.len() - 1].0 * 1.2);
    let emax = pts.iter().map(|p| p.1).fold(0.0, f64::max);
    let emin = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    chart.x_range = Some((x0, x1));
    chart.y_range = Some((emin * 0.5, emax * 3.0));
    chart.curves.push(Curve {
        label: "E(k), DNS".into(),
        color: 2,
        points: pts.clone(),
        ..Curve::default()
    });
    chart.curves.push(Curve {
        label: "1.5 (k η)^{−5/3}".into(),
        dash: Dash::Dashed,
        color: 0,
        points: (0..=20)
            .map(|i| {
                let x = x0 * (x1 / x0).powf(i as f64 / 20.0);
                (x, 1.5 * x.powf(-5.0 / 3.0))
            })
            .collect(),
        ..Curve::default()
    });
    let kmax_eta = k_max * eta;
    chart.curves.push(Curve {
        label: format!("k_{{max}} η = {kmax_eta:.2}"),
        dash: Dash::Dotted,
        color: usize::MAX,
        points: vec![(kmax_eta, emin * 0.5), (kmax_eta, emax * 3.0)],
        ..Curve::default()
    });
    render(&chart, &path.with_extension(""))
        .map(|_| ())
        .map_err(anyhow::Error::new)
}

/// `--cfl-measure` values ([`CflMeasure`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CflMeasureArg {
    /// The largest cell speed (default).
    Pointwise,
    /// max|u| + max|v| + max|w|.
    ComponentMaxima,
}
