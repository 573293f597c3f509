//! One time step of the gas phase: the fluid solver that holds scratch only and borrows the
//! caller's [`FluidState`].
//!
//! # Time scheme
//! Explicit second-order Adams-Bashforth (AB2, variable step) for convection, viscous stress,
//! interphase force and forcing, followed by one exact projection per step:
//!
//! ```text
//! R^n  = C(q^n, u^n) + V(u^n) + Q_t (q^n - <q^n>)                              (2.2), (2.3)
//! q*   = q^n + dt [ (1 + w/2) R^n - (w/2) R^{n-1} ] + dt (F_inter - <F_inter>)
//!        w = dt / dt_prev (Euler on step 1)
//! lap p = (rho/dt) [ div q* + (alpha^{n+1} - alpha^n)/dt ]                   (2.1)
//! q^{n+1} = q* - (dt/rho) grad p,   u^{n+1} = q^{n+1} / alpha^{n+1}_face
//! ```
//!
//! with q = alpha u on the faces. F_inter is the particles' impulse over this very step divided
//! by dt, so it enters once, outside the AB2 history ([`InterphaseScheme`]). Q_t is the controller's choice from the budget of the previous
//! step ([`super::forcing`], "When"). The predictor (everything up to the Poisson right-hand
//! side) is one fused pass over memory (`predictor`), and so are the projection and
//! its checks (`projection`); the step is bound by memory traffic at 128^3. Why explicit: on the paper's grids
//! the explicit viscous limit dt < dx^2/(12 nu) is about seven times the convective CFL step,
//! so the implicit viscous treatment of the paper's Crank-Nicolson scheme buys nothing, while
//! one projection per step keeps the cost at one forward and one inverse FFT. For periodic
//! boxes the projection commutes with the time integration, so q^{n+1} is the AB2 solution of
//! the projected equations: second order in time (measured by the Taylor-Green test). AB2 is
//! weakly unstable for purely convective modes (growth (w dt)^4/4 per step); at the default
//! CFL 0.5 the viscous damping of the resolved scales outweighs it.
//!
//! The CFL number measures the flow speed cell by cell ([`CflMeasure::Pointwise`]: per cell
//! the sum over directions of the larger face speed, |lambda dt| <= cfl for the local
//! central-difference eigenvalue everywhere), not as max|u| + max|v| + max|w| of maxima taken at
//! different places, the earlier default, which gives a 1.5-1.6x shorter step in forced
//! HIT. Frozen-coefficient check at the fastest cell, CFL 0.5 (Re_lambda 64, 128^3): the AB2
//! growth (0.5 sin theta)^4/4 of a mode with wavenumber theta/dx along every axis stays below
//! its viscous decay 6 (1 - cos theta) nu dt/dx^2 for all theta (a mode along one axis sees
//! one component, whose max |u_d| dt/dx is 0.25 there, and is damped too). Measured: the same epsilon,
//! k and Re_lambda over two eddy turnovers and the same spectrum to its last shell within the
//! snapshot's noise (VALIDATION, coupled runs).
//!
//! The mean of (alpha^{n+1} - alpha^n)/dt cannot be balanced by a divergence in a periodic
//! box; it is removed from the Poisson right-hand side and reported as `alpha_mean_rate`
//! (it is zero when the particle volume is conserved).

use super::forcing::{self, Budget};
use super::grid::{Grid, Wrap};
use super::momentum::{self, MomentumInput, NSUM, S_U2, S_VISC, S_WORK};
use super::params::{CflMeasure, FluidParams};
use super::predictor::{self, Ab2};
use super::pressure::{self, Poisson};
use super::projection::{self, Porous};
use super::reduce;
use super::state::FluidState;
use super::stats::{self, FlowStats};
use super::stress::StressKernel;
use super::{Fft3, FluidError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::time::Instant;

/// How F_inter enters the fluid's time step.
///
/// The coupling hands the fluid F_inter = -(1/rho) sum_i G J_i / dt (2.18), with J_i the
/// impulse particle i received over [t^n, t^n + dt]: a step average, already integrated with
/// the fluid's response inside the step ([`crate::dns::coupling`]'s local balance). Extrapolating
/// it with AB2 as if it were a value at t^n gives the fluid (1 + w/2) J^n - (w/2) J^{n-1}, which
/// breaks the step's momentum balance and, in a dense region where each step's impulse removes
/// nearly all the slip, leaves a period-2 mode of the slip with amplification -1 per step
/// (undamped: the roots of z^2 + z/2 - 1/2 are 1/2 and -1), so interior particles keep a slip
/// the drag should have removed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterphaseScheme {
    /// q* gains dt (F_inter^n - <F_inter^n>) exactly, outside the AB2 history: the fluid loses
    /// in each step what the particles gained in it (default).
    #[default]
    StepImpulse,
    /// F_inter inside the AB2 right-hand side, extrapolated with convection (the earlier
    /// scheme; kept to measure what it did).
    Ab2,
}

/// What the coupling passes to the fluid step (2.1)-(2.2).
#[derive(Debug, Clone, Copy, Default)]
pub struct CouplingSource<'a> {
    /// How F_inter is integrated in time ([`InterphaseScheme`]).
    pub scheme: InterphaseScheme,
    /// Cell-centred alpha at t + dt; None = unchanged.
    pub alpha_new: Option<&'a [f64]>,
    /// F_inter of (2.18) on the u/v/w faces (m/s^2); None = zero.
    pub f_inter: Option<[&'a [f64]; 3]>,
    /// Optional, one flag per k-plane (n of them): outside the flagged planes the state's
    /// alpha and `alpha_new` are exactly 1 and F_inter is exactly 0. With it the step reads and
    /// writes those fields only on the flagged planes (the particles' planes, a few of the
    /// grid's); without it, everywhere. The caller guarantees it (the coupling knows the box
    /// its projector wrote); builds with debug assertions check it.
    pub porous_planes: Option<&'a [bool]>,
}

impl CouplingSource<'_> {
    /// Single-phase flow: alpha unchanged, no interphase force.
    pub fn none() -> Self {
        CouplingSource::default()
    }
}

/// Wall time of each phase of one step (s).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Face alpha, mass flux and div u (only where alpha varies), and the means the
    /// predictor needs (`<q>`, `<F_inter>`).
    pub setup: f64,
    /// The fused predictor (`predictor`): convection + viscous stress kernel,
    /// forcing, AB2 update and the divergence of q* (the Poisson right-hand side).
    pub momentum: f64,
    /// Budget sums and the forcing controller.
    pub update: f64,
    /// The d alpha/dt part of the Poisson right-hand side (only with a moving alpha).
    pub poisson_rhs: f64,
    /// FFT Poisson solve (forward, divide, inverse).
    pub fft: f64,
    /// The fused projection (`projection`): pressure-gradient correction,
    /// u = q / alpha, constraint residual, NaN check and velocity maxima.
    pub projection: f64,
}

impl PhaseTimes {
    /// Sum of all phases.
    pub fn total(&self) -> f64 {
        self.setup + self.momentum + self.update + self.poisson_rhs + self.fft + self.projection
    }
}

/// What one step measured (budget terms at the start of the step, checks at its end).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    /// Step length (s).
    pub dt: f64,
    /// Time after the step (s).
    pub time: f64,
    /// Steps after this one.
    pub step: u64,
    /// Kinetic energy at the start of the step (m^2/s^2).
    pub tke: f64,
    /// Dissipation at the start of the step (m^2/s^3).
    pub epsilon: f64,
    /// Forcing coefficient Q_t used (1/s).
    pub q_t: f64,
    /// Kinetic-energy target of the controller (m^2/s^2; 0 without a Re_lambda target).
    pub k_target: f64,
    /// Power of the forcing `Q_t <u.(q - <q>)>` (m^2/s^3).
    pub forcing_power: f64,
    /// Rate of change of k by all other terms (m^2/s^3).
    pub other_power: f64,
    /// max |div(alpha u)^{n+1} + (alpha^{n+1} - alpha^n)/dt - <d alpha/dt>| (1/s).
    pub divergence_max: f64,
    /// <(alpha^{n+1} - alpha^n)/dt> that the projection cannot balance (1/s).
    pub alpha_mean_rate: f64,
    /// max |alpha u|, |alpha v|, |alpha w| after the step (m/s; the velocity when alpha = 1).
    pub max_velocity: [f64; 3],
    /// max |u|, |v|, |w| after the step (m/s): with `max_cell_speed`, what
    /// [`FluidSolver::stable_dt_from_speeds`] needs for the next step.
    #[serde(default)]
    pub max_fluid_velocity: [f64; 3],
    /// max over cells of the cell speed of u after the step (m/s; [`CflMeasure::Pointwise`]).
    #[serde(default)]
    pub max_cell_speed: f64,
    /// Wall time per phase.
    pub times: PhaseTimes,
}

/// The flow speeds that the CFL bound reads (m/s).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FlowSpeeds {
    /// max |u|, |v|, |w| over the faces.
    pub component_max: [f64; 3],
    /// max over cells of the sum over d of the larger |u_d| of the cell's two d-faces.
    pub cell_max: f64,
}

impl StepReport {
    /// The speeds of the state the step left, for [`FluidSolver::stable_dt_from_speeds`].
    pub fn speeds(&self) -> FlowSpeeds {
        FlowSpeeds {
            component_max: self.max_fluid_velocity,
            cell_max: self.max_cell_speed,
        }
    }
}

/// The fluid stepper: FFT plans and buffers, no physical state.
pub struct FluidSolver {
    grid: Grid,
    params: FluidParams,
    wrap: Wrap,
    poisson: Poisson,
    rhs: [Vec<f64>; 3],
    q: [Vec<f64>; 3],
    /// q* of the predictor, swapped into the state.
    next: [Vec<f64>; 3],
    /// The predictor's z-flux carries, one per slab.
    carries: Vec<momentum::ZCarry>,
    /// `<q>`, `<u>` and sum u.q of the state the last step left, from the projection pass.
    means: Option<(MeansKey, Means)>,
    /// Planes where the last hinted step wrote d alpha/dt into `rhs[1]` (elsewhere it is zero);
    /// None: unknown (after a step without `porous_planes`).
    da_planes: Option<Vec<bool>>,
    cell: Vec<f64>,
    sums: Vec<[f64; NSUM]>,
    stats_fft: Mutex<Option<Fft3>>,
}

impl std::fmt::Debug for FluidSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FluidSolver")
            .field("grid", &self.grid)
            .field("params", &self.params)
            .finish()
    }
}

fn zeros3(c: usize) -> [Vec<f64>; 3] {
    [vec![0.0; c], vec![0.0; c], vec![0.0; c]]
}

fn split3(a: &mut [Vec<f64>; 3]) -> [&mut [f64]; 3] {
    let [x, y, z] = a;
    [x.as_mut_slice(), y.as_mut_slice(), z.as_mut_slice()]
}

impl FluidSolver {
    /// Plans a solver for `grid` (validated) with `params` (validated).
    pub fn new(grid: &Grid, params: &FluidParams) -> Result<Self, FluidError> {
        let grid = Grid::new(grid.n, grid.l)?;
        params.validate()?;
        let c = grid.cells();
        Ok(FluidSolver {
            grid,
            params: *params,
            wrap: Wrap::new(grid.n),
            poisson: Poisson::new(grid.n, grid.dx()),
            rhs: zeros3(c),
            q: zeros3(c),
            next: zeros3(c),
            carries: Vec::new(),
            means: None,
            da_planes: None,
            cell: vec![0.0; c],
            sums: vec![[0.0; NSUM]; grid.n],
            stats_fft: Mutex::new(None),
        })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The parameters.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }

    /// Drops what the last step measured for the next one (means, face alpha, mass flux, div u;
    /// see `MeansKey`): needed only by a caller that writes into the velocity or alpha arrays
    /// of a state between two steps.
    pub fn forget_cached_means(&mut self) {
        self.means = None;
    }

    /// Replaces the parameters (e.g. a new forcing target between runs).
    pub fn set_params(&mut self, params: &FluidParams) -> Result<(), FluidError> {
        params.validate()?;
        self.params = *params;
        Ok(())
    }

    fn check_state(&self, state: &FluidState) -> Result<(), FluidError> {
        if state.grid != self.grid {
            return Err(FluidError::Shape(format!(
                "state grid {}^3 of side {} m, solver grid {}^3 of side {} m",
                state.grid.n, state.grid.l, self.grid.n, self.grid.l
            )));
        }
        let c = self.grid.cells();
        for (name, len) in [
            ("u", state.u.len()),
            ("v", state.v.len()),
            ("w", state.w.len()),
            ("p", state.p.len()),
            ("alpha", state.alpha.len()),
            ("rhs_prev[0]", state.rhs_prev[0].len()),
            ("rhs_prev[1]", state.rhs_prev[1].len()),
            ("rhs_prev[2]", state.rhs_prev[2].len()),
        ] {
            if len != c {
                return Err(FluidError::Shape(format!(
                    "field {name} has {len} values, the grid needs {c}"
                )));
            }
        }
        Ok(())
    }

    /// Advances `state` by `dt` (s) with the coupling source `src` (see the module docs): one
    /// call per phase, in the order of CaNS's `main.f90` loop (rk, fillps, solver, correc,
    /// updatep), each phase's discrete formula in its doc.
    pub fn step(
        &mut self,
        state: &mut FluidState,
        src: &CouplingSource,
        dt: f64,
    ) -> Result<StepReport, FluidError> {
        self.check_source(state, src, dt)?;
        let var = src.alpha_new.is_some() || !all_one(&state.alpha);
        let mut times = PhaseTimes::default();
        let clock = Instant::now();
        let start = self.start_of_step(state, src, var);
        times.setup = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let q_t = state.forcing.q_t;
        self.predict(state, src, dt, var, &start);
        times.momentum = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let budget = self.control_forcing(state, &start, dt);
        times.update = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let cached_sum = start.cached.as_ref().and_then(|m| m.alpha_sum);
        let (alpha_mean_rate, alpha_sum) = self.fill_poisson_rhs(state, src, dt, cached_sum);
        times.poisson_rhs = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        self.solve_pressure(state);
        times.fft = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let checked = self.correct(state, src, dt, var, alpha_mean_rate);
        let next_means = next_means(&checked, self.grid.cells() as f64, var, alpha_sum);
        times.projection = clock.elapsed().as_secs_f64();
        self.update_state(state, dt, var, next_means);
        if !checked.divergence_max.is_finite()
            || !budget.k.is_finite()
            || !state.forcing.q_t.is_finite()
        {
            return Err(FluidError::Diverged(locate_non_finite(state)));
        }
        Ok(StepReport {
            dt,
            time: state.time,
            step: state.step,
            tke: budget.k,
            epsilon: budget.epsilon,
            q_t,
            k_target: state.forcing.k_target,
            forcing_power: q_t * budget.forcing_work,
            other_power: budget.power_other,
            divergence_max: checked.divergence_max,
            alpha_mean_rate,
            max_velocity: checked.max_flux,
            max_fluid_velocity: checked.max_velocity,
            max_cell_speed: checked.max_cell_speed,
            times,
        })
    }

    /// The inputs of a step: the state's shape, dt > 0, alpha^{n+1} in (0, 1] and the shapes
    /// of F_inter and the porous planes.
    fn check_source(
        &self,
        state: &FluidState,
        src: &CouplingSource,
        dt: f64,
    ) -> Result<(), FluidError> {
        self.check_state(state)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(FluidError::invalid("dt", dt, "a finite time step > 0 (s)"));
        }
        let c = self.grid.cells();
        if let Some(a) = src.alpha_new {
            if a.len() != c {
                return Err(FluidError::Shape(format!(
                    "alpha_new has {} values, the grid needs {c}",
                    a.len()
                )));
            }
            // A branch-free pass first (it vectorises); the search only on failure. Outside the
            // porous planes alpha is 1.
            let pl = self.grid.n * self.grid.n;
            let in_range = a.par_chunks(pl).enumerate().all(|(k, c)| {
                src.porous_planes.is_some_and(|h| !h[k])
                    || c.iter().fold(true, |t, x| t & (*x > 0.0) & (*x <= 1.0))
            });
            if !in_range
                && let Some((s, &x)) = a
                    .iter()
                    .enumerate()
                    .find(|(_, x)| !(**x > 0.0 && **x <= 1.0))
            {
                return Err(FluidError::invalid_at("alpha_new", s, x, "(0, 1]"));
            }
        }
        if let Some(f) = &src.f_inter {
            for (d, comp) in f.iter().enumerate() {
                if comp.len() != c {
                    return Err(FluidError::Shape(format!(
                        "f_inter[{d}] has {} values, the grid needs {c}",
                        comp.len()
                    )));
                }
            }
        }
        if let Some(h) = src.porous_planes {
            if h.len() != self.grid.n {
                return Err(FluidError::Shape(format!(
                    "porous_planes has {} flags, the grid has {} planes",
                    h.len(),
                    self.grid.n
                )));
            }
            #[cfg(debug_assertions)]
            check_porous_planes(self.grid.n, h, src.alpha_new, &state.alpha, src.f_inter);
        }
        Ok(())
    }

    /// Start of the step (set-up of rk): the mass flux q^n = alpha_face^n u^n and div u^n where
    /// alpha varies, and the means the fused predictor needs before it starts, <q^n> (the
    /// forcing), <u^n>, sum u^n.q^n, <F_inter> and <u^n (F_inter - <F_inter>)>: all from the
    /// last projection pass when it left this state.
    fn start_of_step(&mut self, state: &FluidState, src: &CouplingSource, var: bool) -> StepStart {
        let n = self.grid.n;
        let dx = self.grid.dx();
        let pl = n * n;
        let nc = self.grid.cells() as f64;
        let key = MeansKey::of(state, var);
        let cached = match self.means.take() {
            Some((k, m)) if k == key => Some(m),
            _ => None,
        };
        if var && !cached.as_ref().is_some_and(|m| m.porous_fields) {
            momentum::mass_flux(
                n,
                &self.wrap,
                &state.alpha,
                [&state.u, &state.v, &state.w],
                split3(&mut self.q),
            );
            momentum::divergence(
                n,
                dx,
                &self.wrap,
                [&state.u, &state.v, &state.w],
                &mut self.cell,
            );
        }
        let (q_mean, u_mean, uq_sum) = match &cached {
            Some(m) => (m.q_mean, m.u_mean, m.uq),
            None => {
                let mut qm = [0.0; 3];
                let mut um = [0.0; 3];
                let mut uq = 0.0;
                for d in 0..3 {
                    let uu = state.velocity(d);
                    if var {
                        let [su, sq, suq] = reduce::grid_sums3(uu, &self.q[d], pl);
                        um[d] = su / nc;
                        qm[d] = sq / nc;
                        uq += suq;
                    } else {
                        // q = u; sum u.q = sum |u|^2 comes with the kernel's sums.
                        um[d] = reduce::grid_sum(uu, pl) / nc;
                        qm[d] = um[d];
                    }
                }
                (qm, um, var.then_some(uq))
            }
        };
        let mut f_mean = [0.0; 3];
        let mut inter_power = 0.0;
        // Planes where F_inter is zero (outside the particles' reach): their sums are 0 and the
        // predictor need not read them.
        let mut f_zero = vec![[false; 3]; n];
        if let Some(f) = &src.f_inter {
            for d in 0..3 {
                let uu = state.velocity(d);
                let per: Vec<([f64; 3], bool)> = f[d]
                    .par_chunks(pl)
                    .zip(uu.par_chunks(pl))
                    .enumerate()
                    .map(|(k, (fp, up))| {
                        if src.porous_planes.is_some_and(|h| !h[k]) {
                            return ([0.0; 3], true);
                        }
                        // the sums and the zero test in one pass over the plane
                        match reduce::lane_sums3_and_zero(fp, up) {
                            (_, true) => ([0.0; 3], true),
                            (sums, false) => (sums, false),
                        }
                    })
                    .collect();
                for (z, p) in f_zero.iter_mut().zip(&per) {
                    z[d] = p.1;
                }
                let sums: Vec<[f64; 3]> = per.iter().map(|p| p.0).collect();
                let [a, _, b] = reduce::in_plane_order(&sums);
                f_mean[d] = a / nc;
                // <u (F - <F>)> = <u F> - <u> <F>
                inter_power += b / nc - u_mean[d] * f_mean[d];
            }
        }
        StepStart {
            cached,
            q_mean,
            u_mean,
            uq_sum,
            f_mean,
            inter_power,
            f_zero,
        }
    }

    /// rk: the fused AB2 predictor ([`predictor::predict`]) with C + V at t^n and the forcing
    /// of the Q_t the controller chose at the end of the last step,
    /// `R^n = C(q^n, u^n) + V(u^n) + Q_t (q^n - <q^n>)`,
    /// `q* = q^n + dt [(1 + w/2) R^n - (w/2) R^{n-1}] + dt (F_inter - <F_inter>)`, w = dt/dt_prev
    /// (Euler on the first step), and the Poisson right-hand side `(rho/dt) div q*` into rhs[0];
    /// q* replaces the state's velocity.
    fn predict(
        &mut self,
        state: &mut FluidState,
        src: &CouplingSource,
        dt: f64,
        var: bool,
        start: &StepStart,
    ) {
        let n = self.grid.n;
        let dx = self.grid.dx();
        let (nu, rho) = (self.params.nu, self.params.rho);
        let (q_mean, f_mean, f_zero) = (start.q_mean, start.f_mean, &start.f_zero);
        let q_t = state.forcing.q_t;
        let (ca, cb) = if state.dt_prev > 0.0 {
            let w = dt / state.dt_prev;
            (1.0 + 0.5 * w, 0.5 * w)
        } else {
            (1.0, 0.0)
        };
        let scale = rho / dt;
        {
            let uvw: [&[f64]; 3] = [&state.u, &state.v, &state.w];
            let q: [&[f64]; 3] = if var {
                [&self.q[0], &self.q[1], &self.q[2]]
            } else {
                uvw
            };
            let inp = MomentumInput {
                n,
                dx,
                nu,
                wrap: &self.wrap,
                q,
                u: uvw,
                divu: if var { Some(&self.cell) } else { None },
                convection: true,
            };
            let ab = Ab2 {
                dt,
                ca,
                cb,
                q_t,
                q_mean,
                f_inter: src.f_inter,
                f_mean,
                f_zero,
                f_in_history: src.scheme == InterphaseScheme::Ab2,
            };
            let [r0, r1, r2] = &mut state.rhs_prev;
            let [n0, n1, n2] = &mut self.next;
            predictor::predict(
                &inp,
                &ab,
                [r0, r1, r2],
                [n0, n1, n2],
                scale,
                &mut self.rhs[0],
                &mut self.sums,
                &mut self.carries,
            );
        }
        std::mem::swap(&mut state.u, &mut self.next[0]);
        std::mem::swap(&mut state.v, &mut self.next[1]);
        std::mem::swap(&mut state.w, &mut self.next[2]);
    }

    /// The budget at t^n from the predictor's sums, `k = <|u|^2>/2`, `epsilon = -<u.V(u)>`,
    /// the forcing work `<u.(q - <q>)>` and the other power, and the controller (2.3) whose
    /// Q_t drives the next step ([`forcing::update`]).
    fn control_forcing(&self, state: &mut FluidState, start: &StepStart, dt: f64) -> Budget {
        let nc = self.grid.cells() as f64;
        let (u_mean, q_mean) = (start.u_mean, start.q_mean);
        let mut tot = [0.0; NSUM];
        for s in &self.sums {
            for (t, x) in tot.iter_mut().zip(s) {
                *t += x;
            }
        }
        let k = 0.5 * tot[S_U2] / nc;
        let uq = start.uq_sum.unwrap_or(tot[S_U2]) / nc;
        let forcing_work = uq - (0..3).map(|d| u_mean[d] * q_mean[d]).sum::<f64>();
        let budget = Budget {
            k,
            epsilon: -tot[S_VISC] / nc,
            power_other: tot[S_WORK] / nc + start.inter_power,
            forcing_work,
        };
        forcing::update(
            &self.params.forcing,
            self.params.nu,
            &mut state.forcing,
            &budget,
            dt,
        );
        budget
    }

    /// fillps: the d alpha/dt part of the Poisson right-hand side,
    /// `rhs[0] += (rho/dt) (alpha^{n+1} - alpha^n)/dt`, the rate itself kept in rhs[1] for the
    /// residual check (which subtracts its mean <d alpha/dt>, returned with sum alpha^{n+1}).
    fn fill_poisson_rhs(
        &mut self,
        state: &FluidState,
        src: &CouplingSource,
        dt: f64,
        cached_alpha_sum: Option<f64>,
    ) -> (f64, Option<f64>) {
        let pl = self.grid.n * self.grid.n;
        let nc = self.grid.cells() as f64;
        let scale = self.params.rho / dt;
        let mut alpha_mean_rate = 0.0;
        let mut alpha_sum = cached_alpha_sum;
        if let Some(an) = src.alpha_new {
            let hint = src.porous_planes;
            let s_new = alpha_grid_sum(an, pl, hint);
            let s_old = alpha_sum.unwrap_or_else(|| alpha_grid_sum(&state.alpha, pl, hint));
            alpha_sum = Some(s_new);
            alpha_mean_rate = (s_new - s_old) / nc / dt;
            let inv_dt = 1.0 / dt;
            let [r0, r1, _] = &mut self.rhs;
            match hint {
                // The rate is stored without its mean: the Poisson solver drops the mean of its
                // right-hand side itself (a uniform shift), and the residual check takes the
                // mean rate off as an offset.
                None => {
                    r0.par_iter_mut()
                        .zip(r1.par_iter_mut())
                        .zip(an.par_iter().zip(state.alpha.par_iter()))
                        .for_each(|((d, da), (a1, a0))| {
                            *da = (a1 - a0) * inv_dt;
                            *d += scale * *da;
                        });
                    self.da_planes = None;
                }
                Some(h) => {
                    // Only on the porous planes: elsewhere alpha^{n+1} - alpha^n is exactly 0,
                    // so the result is the same bits as the whole-grid pass (which a restarted
                    // run takes on its first step). Planes that held a rate last step are
                    // zeroed.
                    let last = self.da_planes.take();
                    r0.par_chunks_mut(pl)
                        .zip(r1.par_chunks_mut(pl))
                        .zip(an.par_chunks(pl).zip(state.alpha.par_chunks(pl)))
                        .enumerate()
                        .for_each(|(k, ((d, da), (a1, a0)))| {
                            if h[k] {
                                for (((d, da), a1), a0) in
                                    d.iter_mut().zip(da.iter_mut()).zip(a1).zip(a0)
                                {
                                    *da = (a1 - a0) * inv_dt;
                                    *d += scale * *da;
                                }
                            } else if last.as_ref().is_none_or(|l| l[k]) {
                                da.fill(0.0);
                            }
                        });
                    self.da_planes = Some(h.to_vec());
                }
            }
        }
        (alpha_mean_rate, alpha_sum)
    }

    /// solver: the FFT Poisson solve `lap p = rhs` (forward transform, division by the
    /// discrete Laplacian's eigenvalues, inverse transform; the mean dropped).
    fn solve_pressure(&mut self, state: &mut FluidState) {
        self.poisson.solve(&self.rhs[0], &mut state.p);
    }

    /// correc: alpha^{n+1} into the state (and its face values), then the fused projection
    /// `q^{n+1} = q* - (dt/rho) grad p`, `u^{n+1} = q^{n+1} / alpha_face^{n+1}` with its checks
    /// (constraint residual `div q^{n+1} + (alpha^{n+1} - alpha^n)/dt - <d alpha/dt>`,
    /// non-finite values, velocity maxima) in one pass ([`projection::project_and_check`]).
    fn correct(
        &mut self,
        state: &mut FluidState,
        src: &CouplingSource,
        dt: f64,
        var: bool,
        alpha_mean_rate: f64,
    ) -> projection::Checked {
        let n = self.grid.n;
        let dx = self.grid.dx();
        let pl = n * n;
        let rho = self.params.rho;
        if let Some(an) = src.alpha_new {
            match src.porous_planes {
                None => state.alpha.copy_from_slice(an),
                Some(h) => {
                    // Elsewhere both are 1.
                    state
                        .alpha
                        .par_chunks_mut(pl)
                        .zip(an.par_chunks(pl))
                        .enumerate()
                        .for_each(|(k, (a, b))| {
                            if h[k] {
                                a.copy_from_slice(b);
                            }
                        });
                }
            }
        }
        {
            // The face alpha of alpha^{n+1} is made as the pass needs it.
            let porous = if var {
                let [q0, q1, q2] = &mut self.q;
                Some(Porous {
                    alpha: &state.alpha,
                    q_out: [q0, q1, q2],
                    divu_out: &mut self.cell,
                })
            } else {
                None
            };
            // The stored rate lacks the mean rate (see step 5).
            let da: Option<(&[f64], f64)> = src
                .alpha_new
                .map(|_| (self.rhs[1].as_slice(), alpha_mean_rate));
            projection::project_and_check(
                n,
                dx,
                dt / rho,
                &self.wrap,
                &state.p,
                [&mut state.u, &mut state.v, &mut state.w],
                porous,
                da,
            )
        }
    }

    /// updatep: the state's clock (t += dt, step += 1, dt_prev = dt) and the means of the state
    /// as the step leaves it, kept for the next step.
    fn update_state(&mut self, state: &mut FluidState, dt: f64, var: bool, next_means: Means) {
        state.time += dt;
        state.step += 1;
        // Keyed to the state as this step leaves it. Where alpha varies after the step, so
        // does the next step's (alpha = 1 everywhere would need the particles to leave).
        self.means = Some((MeansKey::of(state, var), next_means));
        state.dt_prev = dt;
    }

    /// The largest stable time step: min(cfl dx / U, viscous_cfl dx^2 / (12 nu), `extra_bound`)
    /// (s), with U the advective speed that the `cfl_measure` of the parameters defines.
    /// `extra_bound` is any caller bound, e.g. dx / max|v_p| for the particles.
    pub fn stable_dt(&self, state: &FluidState, extra_bound: Option<f64>) -> f64 {
        self.stable_dt_from_speeds(self.speeds(state), extra_bound)
    }

    /// The flow speeds of `state` that the CFL bound reads (a pass over the velocity).
    pub fn speeds(&self, state: &FluidState) -> FlowSpeeds {
        let m = |a: &[f64]| {
            a.par_iter()
                .fold(|| 0.0f64, |m, x| m.max(x.abs()))
                .reduce(|| 0.0, f64::max)
        };
        FlowSpeeds {
            component_max: [m(&state.u), m(&state.v), m(&state.w)],
            cell_max: projection::max_cell_speed(
                self.grid.n,
                &self.wrap,
                [&state.u, &state.v, &state.w],
            ),
        }
    }

    /// [`FluidSolver::stable_dt`] from speeds already measured, e.g. [`StepReport::speeds`] of
    /// the last step, which saves a pass over the field; the same value as `stable_dt` of the
    /// state that step left.
    pub fn stable_dt_from_speeds(&self, speeds: FlowSpeeds, extra_bound: Option<f64>) -> f64 {
        let vsum = match self.params.cfl_measure {
            CflMeasure::Pointwise => speeds.cell_max,
            CflMeasure::ComponentMaxima => {
                let m = speeds.component_max;
                m[0] + m[1] + m[2]
            }
        };
        let dx = self.grid.dx();
        let mut dt = self.params.viscous_cfl * dx * dx / (12.0 * self.params.nu);
        if vsum > 0.0 {
            dt = dt.min(self.params.cfl * dx / vsum);
        }
        if let Some(b) = extra_bound
            && b > 0.0
        {
            dt = dt.min(b);
        }
        dt
    }

    /// div(tau) of (2.2) on the u/v/w faces (m/s^2), with
    /// tau = -p/rho I + nu (grad u + grad u^T - 2/3 (div u) I) and the pressure of the last projection; the coupling needs it for
    /// the undisturbed-flow force of (2.19).
    pub fn stress_divergence(&self, state: &FluidState, out: [&mut [f64]; 3]) {
        let n = self.grid.n;
        let dx = self.grid.dx();
        let c = self.grid.cells();
        let var = !all_one(&state.alpha);
        let divu = if var {
            let mut d = vec![0.0; c];
            momentum::divergence(n, dx, &self.wrap, [&state.u, &state.v, &state.w], &mut d);
            Some(d)
        } else {
            None
        };
        let uvw: [&[f64]; 3] = [&state.u, &state.v, &state.w];
        let inp = MomentumInput {
            n,
            dx,
            nu: self.params.nu,
            wrap: &self.wrap,
            q: uvw,
            u: uvw,
            divu: divu.as_deref(),
            convection: false,
        };
        let mut sums = vec![[0.0; NSUM]; n];
        let [a, b, e] = out;
        momentum::momentum_rhs(&inp, [&mut *a, &mut *b, &mut *e], &mut sums);
        pressure::subtract_gradient(
            n,
            dx,
            1.0 / self.params.rho,
            &self.wrap,
            &state.p,
            [a, b, e],
        );
    }

    /// [`FluidSolver::stress_divergence`] on the three faces of each cell that `cells_of`
    /// lists (the lower x, y and z faces, which share the cell's index); `out` elsewhere is left
    /// as it is. The mesh is cut into slabs of `slab_planes` z-planes, done in parallel:
    /// `cells_of(s)` gives the cells of slab s (z-planes s slab_planes .. (s + 1) slab_planes).
    /// Bit for bit the values of the whole-grid pass: the same sums in the same order, evaluated
    /// face by face, whatever the threads. For the coupling, which needs div(tau) only where the
    /// particles are.
    pub fn stress_divergence_at<I: Iterator<Item = usize>>(
        &self,
        state: &FluidState,
        slab_planes: usize,
        cells_of: impl Fn(usize) -> I + Sync,
        out: [&mut [f64]; 3],
    ) {
        let n = self.grid.n;
        let var = Self::alpha_varies(
            state,
            (0..n.div_ceil(slab_planes.max(1))).flat_map(&cells_of),
        );
        self.stress_divergence_with(&self.stress_kernel(state, var), slab_planes, cells_of, out);
    }

    /// [`Self::stress_divergence_at`] with the kernel given (its state and alpha flag).
    pub fn stress_divergence_with<I: Iterator<Item = usize>>(
        &self,
        kernel: &StressKernel,
        slab_planes: usize,
        cells_of: impl Fn(usize) -> I + Sync,
        out: [&mut [f64]; 3],
    ) {
        let slab = self.grid.n * self.grid.n * slab_planes.max(1);
        let [ox, oy, oz] = out;
        ox.par_chunks_mut(slab)
            .zip(oy.par_chunks_mut(slab))
            .zip(oz.par_chunks_mut(slab))
            .enumerate()
            .for_each(|(s, ((ox, oy), oz))| {
                let first = s * slab;
                for c in cells_of(s) {
                    let v = kernel.cell(c);
                    ox[c - first] = v[0];
                    oy[c - first] = v[1];
                    oz[c - first] = v[2];
                }
            });
    }

    /// The single-face kernel of [`Self::stress_divergence_at`] on `state`; `alpha_varies`:
    /// whether its alpha differs from 1 anywhere ([`Self::alpha_varies`]).
    pub fn stress_kernel<'a>(
        &'a self,
        state: &'a FluidState,
        alpha_varies: bool,
    ) -> StressKernel<'a> {
        StressKernel::new(
            state,
            &self.wrap,
            self.grid.dx(),
            self.params.nu,
            self.params.rho,
            alpha_varies,
        )
    }

    /// Whether the alpha of `state` differs from 1 anywhere, looking first at the cells
    /// `probe` lists (where the particles are, typically: then the whole grid is not read).
    pub fn alpha_varies(state: &FluidState, mut probe: impl Iterator<Item = usize>) -> bool {
        probe.any(|c| state.alpha[c] != 1.0) || !all_one(&state.alpha)
    }

    /// Statistics of `state` (see [`super::stats`]), the integral length from the spectrum.
    pub fn statistics(&self, state: &FluidState) -> FlowStats {
        let var = !all_one(&state.alpha);
        let uvw: [&[f64]; 3] = [&state.u, &state.v, &state.w];
        let qstore;
        let q: [&[f64]; 3] = if var {
            let mut qs = zeros3(self.grid.cells());
            momentum::mass_flux(self.grid.n, &self.wrap, &state.alpha, uvw, split3(&mut qs));
            qstore = qs;
            [&qstore[0], &qstore[1], &qstore[2]]
        } else {
            uvw
        };
        let nc = self.grid.cells() as f64;
        let (su2, sg, sd, dmax) = stats::gradient_sums(&self.grid, &self.wrap, uvw, q);
        let nu = self.params.nu;
        let tke = 0.5 * su2 / nc;
        let eps = nu * (sg + sd / 3.0) / nc;
        let mut s = FlowStats::from_k_epsilon(&self.grid, nu, tke, eps);
        s.divergence_max = dmax;
        let mut guard = self.stats_fft.lock().unwrap_or_else(|e| e.into_inner());
        let fft = guard.get_or_insert_with(|| Fft3::new(self.grid.n));
        let spec = stats::energy_spectrum(fft, &self.grid, uvw);
        s.integral_length = stats::integral_length(&spec, s.u_rms);
        s
    }

    /// The 3-D energy spectrum E(k) of the fluid velocity: (k in rad/m, E in m^3/s^2) for the
    /// shells k = m 2 pi/L, m = 1, 2, ...; sum E dk = k minus the mean-flow energy.
    pub fn spectrum(&mut self, state: &FluidState) -> Vec<(f64, f64)> {
        stats::energy_spectrum(
            self.poisson.fft_mut(),
            &self.grid,
            [&state.u, &state.v, &state.w],
        )
    }

    /// Makes the face field (u, v, w) of `state` discretely solenoidal for alpha = 1 (used on
    /// initial fields): subtracts the gradient part with one FFT solve.
    pub fn project_solenoidal(&mut self, state: &mut FluidState) {
        let n = self.grid.n;
        let dx = self.grid.dx();
        momentum::divergence(
            n,
            dx,
            &self.wrap,
            [&state.u, &state.v, &state.w],
            &mut self.cell,
        );
        let mut phi = std::mem::take(&mut self.rhs[0]);
        self.poisson.solve(&self.cell, &mut phi);
        let [a, b, e] = [&mut state.u, &mut state.v, &mut state.w];
        pressure::subtract_gradient(n, dx, 1.0, &self.wrap, &phi, [a, b, e]);
        self.rhs[0] = phi;
    }
}

/// The means at t^n that a step's predictor and budget need ([`FluidSolver::step`]).
struct StepStart {
    /// The means the last projection pass left for this state, if it left this state.
    cached: Option<Means>,
    /// <q^n> per component (m/s).
    q_mean: [f64; 3],
    /// <u^n> per component (m/s).
    u_mean: [f64; 3],
    /// sum u^n.q^n where alpha varies (else it comes with the kernel's sums).
    uq_sum: Option<f64>,
    /// <F_inter> per component (m/s^2).
    f_mean: [f64; 3],
    /// <u (F_inter - <F_inter>)> (m^2/s^3).
    inter_power: f64,
    /// Per plane and component: F_inter is zero there (the predictor skips it).
    f_zero: Vec<[bool; 3]>,
}

/// The means of the next step from the projection pass's plane sums, if it steps this state
/// with the same alpha (`nc` cells).
fn next_means(checked: &projection::Checked, nc: f64, var: bool, alpha_sum: Option<f64>) -> Means {
    let tot = reduce::in_plane_order(&checked.plane_sums);
    let mut qm = [0.0; 3];
    let mut um = [0.0; 3];
    let mut uq = 0.0;
    for d in 0..3 {
        um[d] = tot[3 * d] / nc;
        qm[d] = tot[3 * d + 1] / nc;
        uq += tot[3 * d + 2];
    }
    Means {
        q_mean: qm,
        u_mean: um,
        uq: var.then_some(uq),
        alpha_sum,
        porous_fields: var,
    }
}

/// What the projection pass of a step measured for the next one.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Means {
    /// <q> per component (m/s).
    q_mean: [f64; 3],
    /// <u> per component (m/s).
    u_mean: [f64; 3],
    /// sum u.q over the faces, where alpha varies.
    uq: Option<f64>,
    /// sum alpha over the cells, if it was computed.
    alpha_sum: Option<f64>,
    /// The solver's q = alpha_face u and div u hold those of the state.
    porous_fields: bool,
}

/// Which state a cached [`Means`] belongs to: its step count, time, the addresses of its
/// velocity arrays (a step swaps them for new ones, so a state that was stepped by anyone
/// else, or replaced, does not match) and whether alpha varied. A caller that writes into
/// the velocity or alpha arrays between steps must call [`FluidSolver::forget_cached_means`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct MeansKey {
    step: u64,
    time: u64,
    ptr: [usize; 3],
    var: bool,
}

impl MeansKey {
    fn of(state: &FluidState, var: bool) -> Self {
        MeansKey {
            step: state.step,
            time: state.time.to_bits(),
            ptr: [
                state.u.as_ptr() as usize,
                state.v.as_ptr() as usize,
                state.w.as_ptr() as usize,
            ],
            var,
        }
    }
}

/// Sum of alpha over the grid, bit for bit [`reduce::grid_sum`]: planes outside `porous` (all
/// ones) are not read, their lane sums are exactly their number of cells.
fn alpha_grid_sum(a: &[f64], pl: usize, porous: Option<&[bool]>) -> f64 {
    match porous {
        None => reduce::grid_sum(a, pl),
        Some(h) => {
            let v: Vec<[f64; 1]> = a
                .par_chunks(pl)
                .enumerate()
                .map(|(k, x)| [if h[k] { reduce::lane_sum(x) } else { pl as f64 }])
                .collect();
            reduce::in_plane_order(&v)[0]
        }
    }
}

/// Debug builds: the caller's porous planes do hold every alpha != 1 and F_inter != 0.
#[cfg(debug_assertions)]
fn check_porous_planes(
    n: usize,
    h: &[bool],
    alpha_new: Option<&[f64]>,
    alpha: &[f64],
    f: Option<[&[f64]; 3]>,
) {
    let pl = n * n;
    for k in (0..n).filter(|&k| !h[k]) {
        let r = k * pl..(k + 1) * pl;
        assert!(
            alpha_new.is_none_or(|a| a[r.clone()].iter().all(|&x| x == 1.0))
                && alpha[r.clone()].iter().all(|&x| x == 1.0),
            "porous_planes: plane {k} is not flagged but alpha != 1 there"
        );
        if let Some(f) = f {
            assert!(
                f.iter().all(|c| c[r.clone()].iter().all(|&x| x == 0.0)),
                "porous_planes: plane {k} is not flagged but F_inter != 0 there"
            );
        }
    }
}

/// True if every value is exactly 1 (in blocks without early exit inside, so it vectorises).
fn all_one(a: &[f64]) -> bool {
    a.chunks(4096)
        .all(|c| c.iter().fold(true, |t, x| t & (*x == 1.0)))
}

/// A message naming the first non-finite value of the state.
fn locate_non_finite(state: &FluidState) -> String {
    let g = &state.grid;
    for (name, a) in [
        ("u", &state.u),
        ("v", &state.v),
        ("w", &state.w),
        ("p", &state.p),
    ] {
        if let Some(s) = a.iter().position(|x| !x.is_finite()) {
            let (i, j, k) = (s % g.n, (s / g.n) % g.n, s / (g.n * g.n));
            return format!(
                "non-finite {name} = {} at cell ({i}, {j}, {k}) after step {} (t = {:e} s, dt = {:e} s): lower the CFL number or the time step",
                a[s], state.step, state.time, state.dt_prev
            );
        }
    }
    format!(
        "non-finite statistics after step {} (t = {:e} s)",
        state.step, state.time
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The face-by-face div(tau) equals the whole-grid pass bit for bit, with alpha = 1 and
    /// with a varying alpha (the grad(div u) part).
    #[test]
    fn stress_divergence_at_cells_equals_whole_grid() {
        let n = 10;
        let grid = Grid::new(n, 1e-3).unwrap();
        let solver = FluidSolver::new(&grid, &FluidParams::default()).unwrap();
        let mut state = FluidState::at_rest(grid);
        let c = grid.cells();
        let noise = |s: usize, m: usize| ((s * 7919 + m * 104729) % 1000) as f64 / 1000.0 - 0.5;
        for s in 0..c {
            state.u[s] = noise(s, 1);
            state.v[s] = noise(s, 2);
            state.w[s] = noise(s, 3);
            state.p[s] = noise(s, 4);
        }
        for var in [false, true] {
            if var {
                for s in 0..c {
                    state.alpha[s] = 0.9 + 0.1 * noise(s, 5);
                }
            }
            let mut full = zeros3(c);
            {
                let [a, b, e] = &mut full;
                solver.stress_divergence(&state, [a, b, e]);
            }
            let cells: Vec<usize> = (0..c).filter(|s| s % 7 == 0 || s % 11 == 3).collect();
            let mut part = zeros3(c);
            {
                // slabs of 3 planes (the last one partial), each listing its own cells
                let [a, b, e] = &mut part;
                let slab = |s: usize| {
                    let range = s * 3 * n * n..(s + 1) * 3 * n * n;
                    cells.iter().copied().filter(move |c| range.contains(c))
                };
                solver.stress_divergence_at(&state, 3, slab, [a, b, e]);
            }
            for d in 0..3 {
                for &s in &cells {
                    assert_eq!(part[d][s].to_bits(), full[d][s].to_bits(), "d {d} cell {s}");
                }
                assert!(full[d].iter().any(|x| *x != 0.0));
            }
        }
    }

    /// The CFL bound of each measure against its definition, and the step's speeds against
    /// the separate pass over the state it left (the same bits, so a restarted run, whose first
    /// step measures the state, takes the same steps).
    #[test]
    fn cfl_measures_follow_their_definitions() {
        let n = 12;
        let grid = Grid::new(n, 1e-3).unwrap();
        let dx = grid.dx();
        let mut state = super::super::init::taylor_green(&grid, 0.7, true);
        // A jet along x in one cell row: the pointwise speed sees it where v and w are too.
        let pl = n * n;
        for i in 0..n {
            state.u[i + 3 * n + 5 * pl] += 2.0;
        }
        for measure in [CflMeasure::Pointwise, CflMeasure::ComponentMaxima] {
            let params = FluidParams {
                cfl_measure: measure,
                ..FluidParams::default()
            };
            let mut solver = FluidSolver::new(&grid, &params).unwrap();
            let sp = solver.speeds(&state);
            let m = |a: &[f64]| a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert_eq!(sp.component_max, [m(&state.u), m(&state.v), m(&state.w)]);
            let id = |i: usize, j: usize, k: usize| i % n + n * (j % n + n * (k % n));
            let mut cell = 0.0f64;
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let (u, v, w) = (&state.u, &state.v, &state.w);
                        cell = cell.max(
                            u[id(i, j, k)].abs().max(u[id(i + 1, j, k)].abs())
                                + v[id(i, j, k)].abs().max(v[id(i, j + 1, k)].abs())
                                + w[id(i, j, k)].abs().max(w[id(i, j, k + 1)].abs()),
                        );
                    }
                }
            }
            assert_eq!(sp.cell_max, cell);
            let c = sp.component_max;
            assert!(cell <= c[0] + c[1] + c[2]);
            let speed = match measure {
                CflMeasure::Pointwise => cell,
                CflMeasure::ComponentMaxima => c[0] + c[1] + c[2],
            };
            let dt = solver.stable_dt(&state, None);
            assert_eq!(dt, params.cfl * dx / speed);
            assert_eq!(solver.stable_dt(&state, Some(0.5 * dt)), 0.5 * dt);
            let mut s = state.clone();
            let r = solver.step(&mut s, &CouplingSource::none(), dt).unwrap();
            assert_eq!(r.speeds(), solver.speeds(&s));
            assert_eq!(
                solver.stable_dt_from_speeds(r.speeds(), None),
                solver.stable_dt(&s, None)
            );
        }
    }
}
