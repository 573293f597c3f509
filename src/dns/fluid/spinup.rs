//! Spin-up of forced homogeneous isotropic turbulence to a statistically stationary state,
//! with progress, atomic checkpoints and resume.

use super::params::ForcingTarget;
use super::{
    CouplingSource, FlowSpeeds, FluidError, FluidParams, FluidSolver, FluidState, Grid,
    InitialSpectrum, random_solenoidal,
};
use crate::util::progress::Progress;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::Instant;

/// The paper's three cases (table 1): L = 400 d_p = 8 mm, nu = 1.5e-5 m^2/s.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// 32^3, Re_lambda = 30 (d_p/eta = 0.19).
    Re30,
    /// 64^3, Re_lambda = 43 (d_p/eta = 0.42).
    Re43,
    /// 128^3, Re_lambda = 64 (d_p/eta = 0.80).
    Re64,
}

impl Preset {
    /// Box side (m).
    pub const BOX: f64 = 8e-3;
    /// Kinematic viscosity (m^2/s).
    pub const NU: f64 = 1.5e-5;

    /// Parses `re30`, `re43`, `re64`.
    pub fn parse(s: &str) -> Result<Self, FluidError> {
        match s {
            "re30" => Ok(Preset::Re30),
            "re43" => Ok(Preset::Re43),
            "re64" => Ok(Preset::Re64),
            _ => Err(FluidError::Invalid {
                name: format!("preset '{s}'"),
                value: f64::NAN,
                allowed: "re30, re43 or re64".into(),
            }),
        }
    }

    /// Cells per direction.
    pub fn grid_n(self) -> usize {
        match self {
            Preset::Re30 => 32,
            Preset::Re43 => 64,
            Preset::Re64 => 128,
        }
    }

    /// Target Re_lambda.
    pub fn re_lambda(self) -> f64 {
        match self {
            Preset::Re30 => 30.0,
            Preset::Re43 => 43.0,
            Preset::Re64 => 64.0,
        }
    }

    /// The paper's d_p/eta (table 1), for comparison.
    pub fn paper_dp_over_eta(self) -> f64 {
        match self {
            Preset::Re30 => 0.19,
            Preset::Re43 => 0.42,
            Preset::Re64 => 0.80,
        }
    }
}

/// A first estimate of the stationary (k, epsilon) of linearly forced turbulence in a box of
/// side L at the target: with epsilon = u_rms^3 / l0, l0 = `initial_length_fraction` L and
/// Re_lambda = u_rms^2 sqrt(15/(nu eps)), u_rms = Re_lambda^2 nu / (15 l0).
pub fn stationary_estimate(grid: &Grid, params: &FluidParams) -> (f64, f64) {
    let l0 = params.forcing.initial_length_fraction * grid.l;
    let nu = params.nu;
    let u = match params.forcing.target {
        ForcingTarget::ReLambda(re) => re * re * nu / (15.0 * l0),
        ForcingTarget::Dissipation(eps) => (eps * l0).cbrt(),
        ForcingTarget::None => 20.0 * nu / l0 * 15.0,
    };
    (1.5 * u * u, u * u * u / l0)
}

/// The initial state of a spin-up: a random solenoidal field (seed `seed`) with the estimated
/// stationary energy, and the controller primed with the estimated dissipation.
pub fn initial_state(solver: &mut FluidSolver, seed: u64, peak_mode: f64) -> FluidState {
    let grid = *solver.grid();
    let (k0, eps0) = stationary_estimate(&grid, solver.params());
    let mut s = random_solenoidal(&grid, &InitialSpectrum { tke: k0, peak_mode }, seed, solver);
    s.forcing.epsilon_filtered = eps0;
    s
}

/// Options of [`spin_up`].
#[derive(Debug, Clone)]
pub struct SpinUpOptions {
    /// Run until `state.time` reaches this (s) (absolute, so a resumed run stops at the same time).
    pub end_time: f64,
    /// Where to write checkpoints during the run (atomically); None = none.
    pub checkpoint: Option<PathBuf>,
    /// Wall-clock seconds between checkpoints.
    pub checkpoint_interval: f64,
    /// Stop after this many steps of this call (None = no limit).
    pub max_steps: Option<u64>,
    /// Extra time-step bound passed to [`FluidSolver::stable_dt`].
    pub extra_dt_bound: Option<f64>,
}

impl Default for SpinUpOptions {
    fn default() -> Self {
        SpinUpOptions {
            end_time: 0.0,
            checkpoint: None,
            checkpoint_interval: 60.0,
            max_steps: None,
            extra_dt_bound: None,
        }
    }
}

/// One row of the spin-up history (values at the start of each step).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HistoryRow {
    /// Time (s).
    pub time: f64,
    /// Step index.
    pub step: u64,
    /// Kinetic energy (m^2/s^2).
    pub tke: f64,
    /// Dissipation (m^2/s^3).
    pub epsilon: f64,
    /// Re_lambda from tke and epsilon.
    pub re_lambda: f64,
    /// Forcing coefficient (1/s).
    pub q_t: f64,
    /// Controller's kinetic-energy target (m^2/s^2).
    pub k_target: f64,
    /// Forcing power (m^2/s^3).
    pub forcing_power: f64,
    /// Constraint residual after the step (1/s).
    pub divergence_max: f64,
    /// Time step (s).
    pub dt: f64,
}

/// What a spin-up did.
#[derive(Debug, Clone, Default)]
pub struct SpinUpReport {
    /// Every step.
    pub history: Vec<HistoryRow>,
    /// Steps taken in this call.
    pub steps: u64,
    /// Wall time of this call (s).
    pub wall_seconds: f64,
    /// Checkpoints written.
    pub checkpoints: u64,
}

impl SpinUpReport {
    /// Means of (re_lambda, tke, epsilon) over the rows with time >= `from_time`.
    pub fn window_mean(&self, from_time: f64) -> Option<(f64, f64, f64)> {
        let rows: Vec<_> = self
            .history
            .iter()
            .filter(|r| r.time >= from_time)
            .collect();
        if rows.is_empty() {
            return None;
        }
        let n = rows.len() as f64;
        Some((
            rows.iter().map(|r| r.re_lambda).sum::<f64>() / n,
            rows.iter().map(|r| r.tke).sum::<f64>() / n,
            rows.iter().map(|r| r.epsilon).sum::<f64>() / n,
        ))
    }
}

/// Advances `state` with the stable time step until `opts.end_time`, reporting progress in
/// simulated seconds and writing checkpoints every `opts.checkpoint_interval` wall seconds
/// and at the end. The last step is shortened to land on `end_time`.
pub fn spin_up(
    solver: &mut FluidSolver,
    state: &mut FluidState,
    opts: &SpinUpOptions,
    progress: &mut dyn Progress,
) -> Result<SpinUpReport, FluidError> {
    let start = Instant::now();
    let mut last_ck = Instant::now();
    let mut rep = SpinUpReport::default();
    let t0 = state.time;
    progress.set_total((opts.end_time - t0).max(0.0));
    let nu = solver.params().nu;
    // Velocity maxima of the last step: the next CFL bound without a pass over the field.
    let mut last_max: Option<FlowSpeeds> = None;
    while state.time < opts.end_time * (1.0 - 1e-12) {
        if let Some(m) = opts.max_steps
            && rep.steps >= m
        {
            break;
        }
        let mut dt = match last_max {
            Some(m) => solver.stable_dt_from_speeds(m, opts.extra_dt_bound),
            None => solver.stable_dt(state, opts.extra_dt_bound),
        };
        let left = opts.end_time - state.time;
        if dt >= left {
            dt = left;
        } else if dt > 0.5 * left {
            // Two nearly equal steps rather than one long and one tiny.
            dt = 0.5 * left;
        }
        let t = state.time;
        let r = solver.step(state, &CouplingSource::none(), dt)?;
        last_max = Some(r.speeds());
        let re = (2.0 * r.tke / 3.0) * (15.0 / (nu * r.epsilon)).sqrt();
        rep.history.push(HistoryRow {
            time: t,
            step: r.step - 1,
            tke: r.tke,
            epsilon: r.epsilon,
            re_lambda: re,
            q_t: r.q_t,
            k_target: r.k_target,
            forcing_power: r.forcing_power,
            divergence_max: r.divergence_max,
            dt,
        });
        rep.steps += 1;
        if rep.steps % 10 == 0 {
            progress.update(
                state.time - t0,
                &format!("step {} Re_lambda {re:.1}", state.step),
            );
        }
        if let Some(p) = &opts.checkpoint
            && last_ck.elapsed().as_secs_f64() >= opts.checkpoint_interval
        {
            state.save(p)?;
            rep.checkpoints += 1;
            last_ck = Instant::now();
        }
    }
    if let Some(p) = &opts.checkpoint {
        state.save(p)?;
        rep.checkpoints += 1;
    }
    progress.finish();
    rep.wall_seconds = start.elapsed().as_secs_f64();
    Ok(rep)
}
