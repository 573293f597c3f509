//! `gtab bench coupled`: the wall time per tau_f of a two-way coupled deagglomeration run, held,
//! released before breakup and after breakup, with the split fluid / coupling / particles.
//!
//! It needs no saved field: the flow starts from the spin-up's synthetic field (a random
//! solenoidal field with a k^4 exp(-2 (k/k_p)^2) model spectrum peaked at mode 2, its energy
//! the forcing's stationary estimate for the preset's Re_lambda), forced at that Re_lambda while
//! the built-in packed aggregate is held for `--hold-tau-f`. The aggregate is then released with
//! the cohesion of `--ad` (Ad = 0: no cohesion, so that it breaks) and the first `--tau-f` tau_f
//! are timed ("before"); the run goes on until N_c (the alpha < 0.75 clump of section 3.2, or
//! the largest cluster on grids too coarse for it, as `gtab simulate` chooses) has fallen below
//! N_c0 / 2, then the next `--tau-f` tau_f are timed ("after"). tau_f is the
//! Kolmogorov time (nu/epsilon)^(1/2) of the step's flow, so the phases are counted in the
//! paper's unit even while the flow adjusts.
//!
//! A third phase ("dispersed", `--dispersed-tau-f`, 0 = none) times the state a paper-length
//! run spends its last few hundred tau_f in, every particle shed and the fragments spread over
//! the whole mesh: after the "after" phase the particles are moved onto a jittered lattice that
//! fills the box (spacing L / ceil(N^(1/3)), about 22 d_p for 5484 particles in the 128^3 box,
//! so no two touch), given the velocity of the fluid face beside them, alpha is rebuilt from
//! them, a quarter of `--dispersed-tau-f` runs untimed to settle, then `--dispersed-tau-f` is
//! timed.
//!
//! `projected_seconds_1000_tau_f` = t_half s_before + (1000 - t_half) s_after, with t_half the
//! tau_f the aggregate took to lose half its particles (capped at 1000): the cost of a
//! paper-length run that breaks like this one.
//!
//! Every phase also reports the CPU seconds the process got over it and the host's steal share
//! of the machine's CPU time (`cpu_seconds`, `host_steal_fraction`; [`crate::util::host`]), and
//! `after_over_before_cpu` is the ratio on CPU time: on a shared virtual machine a phase that
//! lost a tenth of the machine to other guests is slower by that much whatever the code did.

use crate::dns::coupling::filter::FilterKernel;
use crate::dns::coupling::step::{CoupledStepReport, CoupledStepper};
use crate::dns::coupling::{FluidSampling, MeanMode};
use crate::dns::dem::Cohesion;
use crate::dns::fluid::{FlowStats, FluidSolver, Grid};
use crate::dns::run::case::{Case, Preset};
use crate::dns::run::diagnostics::{measure, resolve_measure};
use crate::dns::run::setup::{
    coupling_params, fluid_params, initial_state, particle_params, release_hamaker,
};
use crate::util::host::{HostInterval, HostSample};
use crate::util::progress::NoProgress;
use anyhow::Context;
use serde::Serialize;
use std::time::Instant;

/// Arguments of `gtab bench coupled`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Cells per side: 32, 64 or 128, the paper's presets (Re_lambda 30, 43, 64).
    #[arg(long, default_value_t = 128)]
    pub grid: usize,
    /// Particles of the built-in aggregate: 682 (D = 10 d_p) or 5484 (D = 20 d_p).
    #[arg(long, default_value_t = 5484)]
    pub particles: usize,
    /// tau_f timed in each released phase (before and after breakup).
    #[arg(long = "tau-f", default_value_t = 2.0)]
    pub tau_f: f64,
    /// tau_f the aggregate is held (and timed) before release.
    #[arg(long = "hold-tau-f", default_value_t = 1.0)]
    pub hold_tau_f: f64,
    /// Give up waiting for N_c < N_c0 / 2 after this many tau_f from release (then no "after").
    #[arg(long = "max-tau-f", default_value_t = 400.0)]
    pub max_tau_f: f64,
    /// Worker threads (0 = all cores; at most 4 x the cores).
    #[arg(long, default_value_t = 0, value_parser = crate::util::threads::parse_threads)]
    pub threads: usize,
    /// Adhesion number Ad of the Gu et al. cohesion (0 = no cohesion).
    #[arg(long, default_value_t = 0.0)]
    pub ad: f64,
    /// Simulation spring stiffness k (N/m; default k_r / 700 = 10 N/m, the paper's).
    #[arg(long)]
    pub stiffness: Option<f64>,
    /// How the two-way drag's mean mode is integrated (`[coupling] mean_mode`): "exponential"
    /// (its exact exponential after each sub-step, so the collisions set the sub-step) or
    /// "explicit" (the simulate default, in the Heun stages at the coupled rate).
    #[arg(long = "mean-mode", default_value = "exponential", value_parser = parse_mean_mode)]
    pub mean_mode: MeanMode,
    /// DEM sub-steps per evaluation of the fluid force (`[coupling] fluid_force_every`, the
    /// multi-rate step for stiff contacts; 1 = every RK stage).
    #[arg(long = "fluid-force-every", default_value_t = 1)]
    pub fluid_force_every: u32,
    /// Neighbour-list skin over d_p (`[particle] skin_over_dp`, default 0.3; the bits do not
    /// depend on it).
    #[arg(long = "skin-over-dp")]
    pub skin_over_dp: Option<f64>,
    /// Shape of the projection's filter kernel (`[coupling] filter_kernel`): "implicit_diffusion"
    /// (the simulate default) or "gaussian" (the default before 2026-12-24).
    #[arg(long = "filter-kernel", default_value = "implicit_diffusion", value_parser = parse_filter_kernel)]
    pub filter_kernel: FilterKernel,
    /// Where a particle's force reads the frozen fluid within a fluid step (`[coupling]
    /// fluid_sampling`): "step_start" (once, at the step's start, held over the sub-steps) or
    /// "every_stage" (the simulate default, at every RK stage of every sub-step).
    #[arg(long = "fluid-sampling", default_value = "step_start", value_parser = parse_fluid_sampling)]
    pub fluid_sampling: FluidSampling,
    /// tau_f timed in the dispersed phase (the particles spread over the whole box; module
    /// docs); 0 = no dispersed phase.
    #[arg(long = "dispersed-tau-f", default_value_t = 2.0)]
    pub dispersed_tau_f: f64,
    /// Seed of the synthetic field (and of the dispersed lattice's jitter).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// The timing of one phase.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct PhaseTiming {
    /// tau_f simulated in the phase.
    pub tau_f: f64,
    /// Fluid steps.
    pub steps: u64,
    /// Wall seconds in all.
    pub seconds: f64,
    /// Wall seconds of the fluid step.
    pub fluid_seconds: f64,
    /// Wall seconds of the coupling (frozen fields, projection, diagnostics).
    pub coupling_seconds: f64,
    /// Of `coupling_seconds`: building the frozen face data over the particles'
    /// neighbourhoods (and the local balance).
    pub frozen_face_seconds: f64,
    /// Of `coupling_seconds`: projecting alpha and F_inter to the mesh (deposit and filter).
    pub projection_seconds: f64,
    /// Wall seconds of the particle sub-steps.
    pub particle_seconds: f64,
    /// Particle sub-steps.
    pub substeps: u64,
    /// Fluid steps whose size the particles' bound (`particle_cfl` dx / max|v_p|) set rather
    /// than the flow's CFL and viscous bounds: the rest follow the turbulence alone.
    pub particle_limited_steps: u64,
    /// Neighbour-list builds of the DEM (each sub-step after a particle moved half the skin).
    pub neighbour_builds: u64,
    /// CPU seconds the process got from the phase's first step to its last and the host's
    /// steal share of the machine's CPU time over the same span ([`crate::util::host`]; keys
    /// `cpu_seconds`, `host_steal_fraction`): a phase's wall time measures the code only where
    /// the steal is small.
    #[serde(flatten)]
    pub host: HostInterval,
    /// The counters before the phase's first step.
    #[serde(skip)]
    host_start: Option<HostSample>,
}

impl PhaseTiming {
    /// Adds one fluid step (`rep`, of length `dt`, `diag` s of diagnostics after it), `before`
    /// the host's counters read before the step; returns them read after it (the next step's
    /// `before`, so that the counters are read once per step).
    fn add(
        &mut self,
        rep: &CoupledStepReport,
        tau_f: f64,
        dt: f64,
        diag: f64,
        before: HostSample,
    ) -> HostSample {
        let t = rep.times;
        let end = HostSample::now();
        self.host = self.host_start.get_or_insert(before).until(&end);
        self.tau_f += dt / tau_f;
        self.steps += 1;
        self.fluid_seconds += t.fluid;
        self.coupling_seconds += t.coupling + diag;
        self.frozen_face_seconds += t.frozen_faces;
        self.projection_seconds += t.projection;
        self.particle_seconds += t.particles;
        self.seconds += t.fluid + t.coupling + t.particles + diag;
        self.substeps += rep.substeps;
        self.particle_limited_steps += u64::from(rep.particle_limited);
        self.neighbour_builds += rep.neighbour_builds;
        end
    }

    /// Wall seconds per tau_f (NaN for an empty phase).
    pub fn seconds_per_tau_f(&self) -> f64 {
        if self.tau_f > 0.0 {
            self.seconds / self.tau_f
        } else {
            f64::NAN
        }
    }

    /// Wall seconds per fluid step (NaN for an empty phase): the cost without the number of
    /// steps per tau_f, which the flow's own CFL bound sets (see `particle_limited_steps`).
    pub fn seconds_per_fluid_step(&self) -> f64 {
        if self.steps > 0 {
            self.seconds / self.steps as f64
        } else {
            f64::NAN
        }
    }

    /// CPU seconds per tau_f (NaN for an empty phase or unknown CPU time): the cost the host's
    /// steal does not inflate (the threads' spinning while they wait is in it).
    pub fn cpu_seconds_per_tau_f(&self) -> f64 {
        match self.host.cpu_seconds {
            Some(c) if self.tau_f > 0.0 => c / self.tau_f,
            _ => f64::NAN,
        }
    }

    /// Particle sub-steps per fluid step.
    pub fn substeps_per_fluid_step(&self) -> f64 {
        self.substeps as f64 / self.steps.max(1) as f64
    }
}

/// The case the bench runs.
fn bench_case(args: &Args) -> anyhow::Result<Case> {
    let preset = match args.grid {
        32 => Preset::Re30,
        64 => Preset::Re43,
        128 => Preset::Re64,
        g => anyhow::bail!("gtab bench coupled: --grid {g}: allowed 32, 64 or 128 (the presets)"),
    };
    let (builtin, d_over_dp) = match args.particles {
        682 => ("d10_n682", 10.0),
        5484 => ("d20_n5484", 20.0),
        n => anyhow::bail!(
            "gtab bench coupled: --particles {n}: allowed 682 or 5484 (the built-in aggregates)"
        ),
    };
    for (name, v, ok) in [
        ("--tau-f", args.tau_f, args.tau_f > 0.0),
        ("--hold-tau-f", args.hold_tau_f, args.hold_tau_f >= 0.0),
        ("--max-tau-f", args.max_tau_f, args.max_tau_f > args.tau_f),
        ("--ad", args.ad, args.ad >= 0.0),
        (
            "--dispersed-tau-f",
            args.dispersed_tau_f,
            args.dispersed_tau_f >= 0.0,
        ),
    ] {
        anyhow::ensure!(
            v.is_finite() && ok,
            "gtab bench coupled: {name} {v}: must be finite, --tau-f > 0, --hold-tau-f >= 0, \
             --max-tau-f > --tau-f, --ad >= 0, --dispersed-tau-f >= 0"
        );
    }
    let mut case = Case {
        preset: Some(preset),
        ..Case::default()
    };
    case.turbulence.seed = args.seed;
    case.coupling.mean_mode = args.mean_mode;
    case.coupling.filter_kernel = args.filter_kernel;
    case.coupling.fluid_force_every = args.fluid_force_every;
    case.coupling.fluid_sampling = args.fluid_sampling;
    case.aggregate.diameter_over_dp = d_over_dp;
    case.aggregate.builtin = Some(builtin.into());
    if args.ad > 0.0 {
        case.particle.adhesion_number = Some(args.ad);
    } else {
        case.particle.cohesion = Cohesion::None;
    }
    if let Some(s) = args.skin_over_dp {
        case.particle.skin_over_dp = s;
    }
    if let Some(k) = args.stiffness {
        anyhow::ensure!(
            k.is_finite() && k > 0.0 && k <= case.particle.real_stiffness,
            "gtab bench coupled: --stiffness {k}: allowed 0 < k <= k_r = {} N/m",
            case.particle.real_stiffness
        );
        case.particle.stiffness_ratio = case.particle.real_stiffness / k;
    }
    case.validate().context("gtab bench coupled")?;
    Ok(case)
}

/// A case-file choice by its case-file name (the enum's serde name), for `--mean-mode` and
/// `--filter-kernel`.
fn parse_named<T: serde::de::DeserializeOwned>(s: &str, allowed: &str) -> Result<T, String> {
    use serde::de::IntoDeserializer;
    let de: serde::de::value::StrDeserializer<serde::de::value::Error> = s.into_deserializer();
    T::deserialize(de).map_err(|_| format!("{s:?}: allowed {allowed}"))
}

fn parse_mean_mode(s: &str) -> Result<MeanMode, String> {
    parse_named(s, "\"explicit\" or \"exponential\"")
}

fn parse_filter_kernel(s: &str) -> Result<FilterKernel, String> {
    parse_named(s, "\"implicit_diffusion\" or \"gaussian\"")
}

fn parse_fluid_sampling(s: &str) -> Result<FluidSampling, String> {
    parse_named(s, "\"every_stage\" or \"step_start\"")
}

/// What the bench measured.
#[derive(Debug, Clone, Serialize)]
pub struct CoupledBench {
    /// Cells per side.
    pub grid: usize,
    /// Particles.
    pub particles: usize,
    /// Worker threads.
    pub threads: usize,
    /// Adhesion number.
    pub ad: f64,
    /// Simulation stiffness k, N/m.
    pub stiffness: f64,
    /// The mean mode's integration ("explicit" or "exponential").
    pub mean_mode: MeanMode,
    /// The projection's filter kernel.
    pub filter_kernel: FilterKernel,
    /// DEM sub-steps per fluid-force evaluation.
    pub fluid_force_every: u32,
    /// Where a particle's force reads the frozen fluid within a fluid step.
    pub fluid_sampling: FluidSampling,
    /// Held phase.
    pub held: PhaseTiming,
    /// The first tau_f after release.
    pub before: PhaseTiming,
    /// tau_f after N_c fell below N_c0/2 (empty if it did not within --max-tau-f).
    pub after: PhaseTiming,
    /// The particles spread over the whole box (empty with `--dispersed-tau-f 0`).
    pub dispersed: PhaseTiming,
    /// tau_f from release to N_c < N_c0/2 (NaN if not reached).
    pub tau_f_to_half: f64,
    /// N_c at release and at the end.
    pub n_c: (usize, usize),
    /// The process's CPU seconds and the host's steal over the whole bench.
    pub host: HostInterval,
}

/// Runs the bench (no output files).
pub fn measure_coupled(args: &Args) -> anyhow::Result<CoupledBench> {
    let case = bench_case(args)?;
    let host0 = HostSample::now();
    crate::util::threads::with_threads(args.threads, || {
        let grid = Grid::new(case.grid(), case.box_length())?;
        let solver = FluidSolver::new(&grid, &fluid_params(&case))?;
        let mut stepper = CoupledStepper::new(coupling_params(&case), solver);
        let mut st = initial_state(&case, &mut stepper, &mut NoProgress)?;
        let nu = case.fluid.kinematic_viscosity;
        let stats_of = |rep: &CoupledStepReport| {
            FlowStats::from_k_epsilon(&grid, nu, rep.fluid.tke, rep.fluid.epsilon)
        };
        // tau_f of the forcing's stationary state, one unit for every phase: the synthetic
        // field's own epsilon is far from it while the spectrum fills in.
        let (_, eps0) =
            crate::dns::fluid::spinup::stationary_estimate(&grid, stepper.fluid.params());
        let tau_f = (nu / eps0).sqrt();
        let n_c = |st: &crate::dns::run::CoupledState, which| {
            measure(&case, &st.fluid, &st.fluid.alpha, &st.particles, which)
                .members
                .len()
        };
        let mut held = PhaseTiming::default();
        let mut u_rms = f64::NAN;
        // the counters read after the last timed step, the next one's start
        let mut clock: Option<HostSample> = None;
        while held.tau_f < args.hold_tau_f {
            let (t0, h0) = (st.fluid.time, clock.take().unwrap_or_else(HostSample::now));
            let rep = stepper.step(&mut st.fluid, &mut st.particles, false)?;
            u_rms = stats_of(&rep).u_rms;
            clock = Some(held.add(&rep, tau_f, st.fluid.time - t0, 0.0, h0));
        }
        clock = None;
        if !u_rms.is_finite() {
            // no held step: one to measure the flow
            let rep = stepper.step(&mut st.fluid, &mut st.particles, false)?;
            u_rms = stats_of(&rep).u_rms;
        }
        let hamaker = release_hamaker(&case, u_rms);
        stepper.set_particle_params(particle_params(&case, hamaker)?);
        st.particles.held.iter_mut().for_each(|h| *h = false);
        // The measure `gtab simulate` would use for this case.
        let which = resolve_measure(&case, &st.fluid, &st.fluid.alpha, &st.particles);
        let n0 = n_c(&st, which);
        let mut before = PhaseTiming::default();
        let mut after = PhaseTiming::default();
        let mut since_release = 0.0;
        let mut since_check = 0.0;
        let mut tau_f_to_half = f64::NAN;
        let mut last = n0;
        while since_release < args.max_tau_f {
            let (t0, h0) = (st.fluid.time, clock.take().unwrap_or_else(HostSample::now));
            let rep = stepper.step(&mut st.fluid, &mut st.particles, true)?;
            let s = stats_of(&rep);
            anyhow::ensure!(
                s.tke.is_finite() && s.epsilon.is_finite(),
                "gtab bench coupled: non-finite flow at step {}",
                st.fluid.step
            );
            let dtau = (st.fluid.time - t0) / tau_f;
            since_release += dtau;
            since_check += dtau;
            // N_c every 0.25 tau_f (the diagnostic's cost is part of the coupling share)
            let mut diag = 0.0;
            if since_check >= 0.25 {
                let t = Instant::now();
                last = n_c(&st, which);
                diag = t.elapsed().as_secs_f64();
                since_check = 0.0;
                if tau_f_to_half.is_nan() && 2 * last < n0 {
                    tau_f_to_half = since_release;
                }
            }
            if before.tau_f < args.tau_f {
                clock = Some(before.add(&rep, tau_f, st.fluid.time - t0, diag, h0));
            } else if tau_f_to_half.is_finite() {
                clock = Some(after.add(&rep, tau_f, st.fluid.time - t0, diag, h0));
                if after.tau_f >= args.tau_f {
                    break;
                }
            }
        }
        let mut dispersed = PhaseTiming::default();
        if args.dispersed_tau_f > 0.0 {
            disperse(&mut st.particles, &st.fluid, args.seed);
            stepper.reset_particles();
            let mut a = vec![1.0; grid.cells()];
            stepper.volume_fraction(&st.particles, &mut a);
            st.fluid.alpha = a;
            stepper.fluid.forget_cached_means();
            let mut settle = 0.0;
            while settle < 0.25 * args.dispersed_tau_f {
                let t0 = st.fluid.time;
                stepper.step(&mut st.fluid, &mut st.particles, true)?;
                settle += (st.fluid.time - t0) / tau_f;
            }
            clock = None;
            while dispersed.tau_f < args.dispersed_tau_f {
                let (t0, h0) = (st.fluid.time, clock.take().unwrap_or_else(HostSample::now));
                let rep = stepper.step(&mut st.fluid, &mut st.particles, true)?;
                anyhow::ensure!(
                    stats_of(&rep).tke.is_finite(),
                    "gtab bench coupled: non-finite flow at step {} (dispersed phase)",
                    st.fluid.step
                );
                clock = Some(dispersed.add(&rep, tau_f, st.fluid.time - t0, 0.0, h0));
            }
        }
        Ok(CoupledBench {
            grid: grid.n,
            particles: st.particles.len(),
            threads: rayon::current_num_threads(),
            ad: args.ad,
            stiffness: case.particle.real_stiffness / case.particle.stiffness_ratio,
            mean_mode: case.coupling.mean_mode,
            filter_kernel: case.coupling.filter_kernel,
            fluid_force_every: case.coupling.fluid_force_every,
            fluid_sampling: case.coupling.fluid_sampling,
            held,
            before,
            after,
            dispersed,
            tau_f_to_half,
            n_c: (n0, last),
            host: host0.until(&HostSample::now()),
        })
    })
}

impl CoupledBench {
    /// t_half s_before + (1000 - t_half) s_after (module docs); NaN without an "after" phase.
    pub fn projected_seconds_1000_tau_f(&self) -> f64 {
        let t = self.tau_f_to_half.min(1000.0);
        t * self.before.seconds_per_tau_f() + (1000.0 - t) * self.after.seconds_per_tau_f()
    }

    /// The same with the dispersed phase's cost after t_half: the bound for a run whose
    /// fragments spread over the whole mesh soon after it lost half its particles.
    pub fn projected_seconds_1000_tau_f_dispersed(&self) -> f64 {
        let t = self.tau_f_to_half.min(1000.0);
        t * self.before.seconds_per_tau_f() + (1000.0 - t) * self.dispersed.seconds_per_tau_f()
    }
}

/// Moves the particles onto a jittered lattice filling the periodic box (spacing h = L /
/// ceil(N^(1/3)), each site shifted by up to 0.2 h per axis from a seeded generator, so that
/// the gap between two particles is at least 0.6 h - d_p), frees them, and gives each the
/// velocity of the fluid faces of its cell (angular velocity zero).
fn disperse(
    set: &mut crate::dns::dem::ParticleSet,
    fluid: &crate::dns::fluid::FluidState,
    seed: u64,
) {
    use rand::{RngExt, SeedableRng};
    let np = set.len();
    let side = (1..).find(|m: &usize| m * m * m >= np).unwrap_or(1);
    let (l, n) = (fluid.grid.l, fluid.grid.n);
    let h = l / side as f64;
    let dx = fluid.grid.dx();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_d15b);
    for p in 0..np {
        let site = [p % side, (p / side) % side, p / (side * side)];
        let x: [f64; 3] = std::array::from_fn(|d| {
            let jitter: f64 = rng.random_range(-0.2..0.2);
            ((site[d] as f64 + 0.5 + jitter) * h).rem_euclid(l)
        });
        let c = crate::dns::fluid::grid::cell_of(x, n, dx);
        set.pos[p] = x;
        set.vel[p] = [fluid.u[c], fluid.v[c], fluid.w[c]];
        set.omega[p] = [0.0; 3];
        set.held[p] = false;
    }
}

/// Runs `gtab bench coupled`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let b = measure_coupled(&args)?;
    let released = [b.before, b.after];
    let sum = |f: fn(&PhaseTiming) -> f64| released.iter().map(f).sum::<f64>();
    let steps: u64 = released.iter().map(|p| p.steps).sum();
    let substeps: u64 = released.iter().map(|p| p.substeps).sum();
    let finite = |x: f64| x.is_finite().then_some(x);
    if args.json {
        let j = serde_json::json!({
            "grid": b.grid,
            "particles": b.particles,
            "threads": b.threads,
            "ad": b.ad,
            "stiffness": b.stiffness,
            "mean_mode": b.mean_mode,
            "filter_kernel": b.filter_kernel,
            "fluid_sampling": b.fluid_sampling,
            "seconds_per_tau_f_held": finite(b.held.seconds_per_tau_f()),
            "seconds_per_tau_f_before": finite(b.before.seconds_per_tau_f()),
            "seconds_per_tau_f_after": finite(b.after.seconds_per_tau_f()),
            "seconds_per_tau_f_dispersed": finite(b.dispersed.seconds_per_tau_f()),
            "dispersed_over_before": finite(
                b.dispersed.seconds_per_tau_f() / b.before.seconds_per_tau_f()
            ),
            "seconds_per_fluid_step_dispersed": finite(b.dispersed.seconds_per_fluid_step()),
            "projected_seconds_1000_tau_f_dispersed": finite(
                b.projected_seconds_1000_tau_f_dispersed()
            ),
            "after_over_before": finite(b.after.seconds_per_tau_f() / b.before.seconds_per_tau_f()),
            "after_over_before_cpu": finite(
                b.after.cpu_seconds_per_tau_f() / b.before.cpu_seconds_per_tau_f()
            ),
            "seconds_per_fluid_step_before": finite(b.before.seconds_per_fluid_step()),
            "seconds_per_fluid_step_after": finite(b.after.seconds_per_fluid_step()),
            "after_over_before_per_fluid_step": finite(
                b.after.seconds_per_fluid_step() / b.before.seconds_per_fluid_step()
            ),
            "particle_limited_steps": b.held.particle_limited_steps
                + b.before.particle_limited_steps
                + b.after.particle_limited_steps,
            "projected_seconds_1000_tau_f": finite(b.projected_seconds_1000_tau_f()),
            "tau_f_to_half": finite(b.tau_f_to_half),
            "n_c_release": b.n_c.0,
            "n_c_end": b.n_c.1,
            "fluid_seconds": sum(|p| p.fluid_seconds),
            "coupling_seconds": sum(|p| p.coupling_seconds),
            "particle_seconds": sum(|p| p.particle_seconds),
            "substeps_per_fluid_step": substeps as f64 / steps.max(1) as f64,
            "cpu_seconds": b.host.cpu_seconds,
            "host_steal_fraction": b.host.steal_fraction,
            "phases": {
                "held": b.held,
                "before": b.before,
                "after": b.after,
                "dispersed": b.dispersed,
            },
        });
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        println!(
            "{}^3, {} particles, {} threads, Ad = {}, k = {} N/m",
            b.grid, b.particles, b.threads, b.ad, b.stiffness
        );
        let phases = [
            ("held", b.held),
            ("before", b.before),
            ("after", b.after),
            ("dispersed", b.dispersed),
        ];
        for (name, p) in phases.into_iter().filter(|(_, p)| p.steps > 0) {
            println!(
                "  {name:9}: {:.3} s/tau_f over {:.2} tau_f ({} steps, {} set by the particles; fluid {:.1} s, coupling {:.1} s, particles {:.1} s; {:.1} sub-steps/step; {})",
                p.seconds_per_tau_f(),
                p.tau_f,
                p.steps,
                p.particle_limited_steps,
                p.fluid_seconds,
                p.coupling_seconds,
                p.particle_seconds,
                p.substeps_per_fluid_step(),
                p.host.describe()
            );
        }
        println!(
            "  N_c {} -> {} ({:.1} tau_f to half); projected 1000 tau_f: {:.0} s",
            b.n_c.0,
            b.n_c.1,
            b.tau_f_to_half,
            b.projected_seconds_1000_tau_f()
        );
        println!("  {} over the bench", b.host.describe());
    }
    Ok(())
}
