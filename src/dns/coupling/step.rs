//! One coupled time step: the multiscale algorithm of section 2.5 and figure 2.
//!
//! For each fluid step dt (from the CFL number and dt <= `particle_cfl` dx / max|v_p|):
//! 1. the fluid fields at t^n are frozen: u on the faces, div(tau) of (2.2) (for the resolved-stress
//!    force of (2.19)), alpha, and (two-way) the mass ratio Lambda and the local momentum balance
//!    of [`super::balance`];
//! 2. the particles are sub-stepped by `DemSolver::advance` (RK2, dt_p from the collision time,
//!    0.1 tau_p and 0.1 d_p/|v_p|) until in sync, with the fluid force evaluated at every RK stage;
//!    the DEM returns each particle's impulse J_i, accumulated with the RK weights that changed its
//!    velocity; held particles get the exact impulse of [`super::force::FluidForce::held_impulse`];
//! 3. F_inter = -(1/rho) sum_i G J_i / dt (2.18) and alpha^{n+1} (2.17) from the new positions are
//!    projected to the mesh, so the fluid loses exactly what the particles gained;
//! 4. the fluid advances with (alpha^{n+1}, F_inter); its forcing (2.3) removes <F_inter>.
//!
//! The neighbour list is the DEM's own (skin-based, rebuilt when a particle has moved half the
//! skin); [`CoupledStepper::reset_particles`] drops it so a restart continues identically.

use super::balance::LocalBalance;
use super::drag::DragLaw;
use super::faces::{FaceLambda, FaceSource};
use super::filter::FilterKernel;
use super::force::{
    FacePoint, FluidForce, FluidSampling, MeanMode, OneWayDragAlpha, ParticleForcing,
};
use super::projection::{ProjectedField, Projector};
use super::region::{Region, reach_for};
use crate::dns::dem::{DemParams, DemSolver, ParticleSet};
use crate::dns::fluid::grid::cell_of;
use crate::dns::fluid::{
    CouplingSource, FlowSpeeds, FluidSolver, FluidState, InterphaseScheme, StepReport,
};
use rayon::prelude::*;
use std::time::Instant;

/// Errors of a coupled run.
#[derive(Debug, thiserror::Error)]
pub enum CouplingError {
    /// The case file (its error, from the run's case module).
    #[error(transparent)]
    Case(Box<dyn std::error::Error + Send + Sync>),
    /// The fluid solver.
    #[error("fluid: {0}")]
    Fluid(#[from] crate::dns::fluid::FluidError),
    /// The particle solver.
    #[error("particles: {0}")]
    Dem(#[from] crate::dns::dem::DemError),
    /// A file.
    #[error("{path}: {msg}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        msg: String,
    },
    /// A failure of the run (non-finite values...).
    #[error("run failed: {0}")]
    Failure(String),
}

impl CouplingError {
    /// True for a failure of an accepted run (exit code 1), false for bad input (exit code 2).
    pub fn is_run_failure(&self) -> bool {
        match self {
            CouplingError::Fluid(e) => e.is_run_failure(),
            CouplingError::Dem(e) => e.is_run_failure(),
            CouplingError::Failure(_) => true,
            _ => false,
        }
    }
}

/// Wall time of one step, by part (s).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTimes {
    /// Fluid step and div(tau).
    pub fluid: f64,
    /// Frozen fields, projection to the mesh (all of the coupling, the two parts below
    /// included).
    pub coupling: f64,
    /// The part of `coupling` that built the frozen face data (velocity, Lambda, div(tau))
    /// over the particles' neighbourhoods and the local balance.
    pub frozen_faces: f64,
    /// The part of `coupling` that projected alpha and F_inter to the mesh (deposit, filter).
    pub projection: f64,
    /// DEM sub-steps (including the fluid force at each RK stage).
    pub particles: f64,
}

/// What one coupled step did.
#[derive(Debug, Clone, Copy)]
pub struct CoupledStepReport {
    /// The fluid step's report (tke and epsilon at the start of the step).
    pub fluid: StepReport,
    /// Particle sub-steps taken.
    pub substeps: u64,
    /// Whether the particles' bound `particle_cfl` dx / max|v_p| set dt (not the flow's).
    pub particle_limited: bool,
    /// Neighbour-list builds of the sub-steps.
    pub neighbour_builds: u64,
    /// Total impulse the particles received from the fluid (N s).
    pub particle_impulse: [f64; 3],
    /// Wall time split.
    pub times: StepTimes,
}

/// The choices that act inside a coupled step (a case's `[coupling]` table and
/// `protocol.hold_exchange`; the run's set-up builds them from the case).
#[derive(Debug, Clone, PartialEq)]
pub struct CouplingParams {
    /// Two-way coupling (alpha and F_inter in the fluid) or one-way.
    pub two_way: bool,
    /// Filter width delta_f (FWHM) of (2.17)-(2.18), m.
    pub filter_width: f64,
    /// Shape of the filter kernel.
    pub filter_kernel: FilterKernel,
    /// How F_inter enters the fluid's step.
    pub interphase_scheme: InterphaseScheme,
    /// Drag law F(alpha, Re_p) of (2.20).
    pub drag: DragLaw,
    /// The alpha a one-way run's drag law reads ([`OneWayDragAlpha`]).
    pub one_way_drag_alpha: OneWayDragAlpha,
    /// The resolved-stress force rho V_p div(tau) of (2.19).
    pub resolved_stress: bool,
    /// The fluid torque (A1) on the particles.
    pub fluid_torque: bool,
    /// Fluid step bound dt <= `particle_cfl` dx / max|v_p| (section 2.5).
    pub particle_cfl: f64,
    /// Sub-step bound dt_p max_i gamma_i (1 + Lambda_i) / m_i <= this of the two-way drag
    /// (with the exponential mean mode: dt_p max_i gamma_i / m_i <= this).
    pub coupled_rate_step: f64,
    /// How the two-way drag's mean mode is integrated ([`MeanMode`]).
    pub mean_mode: MeanMode,
    /// DEM sub-steps per evaluation of the fluid force (a multi-rate step for stiff contacts,
    /// [`DemSolver::set_external_force_every`]; 1 = every RK stage).
    pub fluid_force_every: u32,
    /// Where along its path in a fluid step a particle's force reads the frozen fluid
    /// ([`FluidSampling`]).
    pub fluid_sampling: FluidSampling,
    /// Held particles exchange momentum with the fluid (true) or only displace it (false).
    pub hold_exchange: bool,
    /// The mass ratio of the within-step balance (`[coupling] balance_lambda`,
    /// [`super::balance::BalanceLambda`]).
    pub balance_lambda: super::balance::BalanceLambda,
    /// How far ahead the frozen face data are built around each free particle, in multiples
    /// of the distance its start speed carries it in the step ([`super::region`]; default
    /// [`super::region::REACH_FACTOR`]). A cost, not a value: faces outside are computed when
    /// read.
    pub region_reach_factor: f64,
    /// Cells of the frozen region per particle above which a step that reads each particle's
    /// faces once (step-start sampling, no fluid torque, or held particles) builds no region
    /// and reads every face from the fluid state (default [`ON_READ_CELLS_PER_PARTICLE`]; 0:
    /// never a region, `usize::MAX`: always). A cost, not a value.
    pub region_max_cells_per_particle: usize,
}

/// Scratch for coupled steps: the fluid and particle solvers, the projector and buffers.
pub struct CoupledStepper {
    /// The coupling choices (immutable).
    pub params: CouplingParams,
    /// The fluid solver.
    pub fluid: FluidSolver,
    dem: Option<DemSolver>,
    dem_params: Option<DemParams>,
    projector: Projector,
    n: usize,
    dx: f64,
    div_tau: [Vec<f64>; 3],
    faces: [Vec<FacePoint>; 3],
    balance: LocalBalance,
    /// Each particle's drag rate gamma / m at the step's start (1/s).
    rates: Vec<f64>,
    /// Each particle's fluid data at the step's start (what [`FluidSampling::StepStart`] holds).
    sampled: Vec<ParticleForcing>,
    f_inter: [ProjectedField; 3],
    /// alpha^{n+1} for the fluid (two-way), or the particles' alpha of the step's start for a
    /// one-way drag law that reads it ([`OneWayDragAlpha::Filtered`]).
    alpha_new: ProjectedField,
    impulse: Vec<[f64; 3]>,
    volume: Vec<f64>,
    /// The cells whose face data `faces` holds (see [`super::region`]).
    region: Region,
    /// The k-planes outside which alpha (old and new) is 1 and F_inter 0, this step.
    porous_planes: Option<Vec<bool>>,
    /// Velocity maxima the last fluid step measured, with the step count and time of the state
    /// it left: the next CFL bound without a pass over the field when the state is that one.
    last_max: Option<(u64, f64, FlowSpeeds)>,
}

impl std::fmt::Debug for CoupledStepper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CoupledStepper")
            .field("n", &self.n)
            .finish()
    }
}

fn zeros3(c: usize) -> [Vec<f64>; 3] {
    [vec![0.0; c], vec![0.0; c], vec![0.0; c]]
}

impl CoupledStepper {
    /// A stepper with the coupling choices `params` on the grid of the fluid solver `fluid`.
    pub fn new(params: CouplingParams, fluid: FluidSolver) -> Self {
        let grid = *fluid.grid();
        let n = grid.n;
        let dx = grid.dx();
        let c = grid.cells();
        CoupledStepper {
            projector: Projector::with_kernel(n, dx, params.filter_width, params.filter_kernel),
            params,
            fluid,
            dem: None,
            dem_params: None,
            n,
            dx,
            div_tau: zeros3(c),
            faces: [Vec::new(), Vec::new(), Vec::new()],
            balance: LocalBalance::default(),
            rates: Vec::new(),
            sampled: Vec::new(),
            f_inter: std::array::from_fn(|_| ProjectedField::new(c, 0.0)),
            alpha_new: ProjectedField::new(c, 1.0),
            impulse: Vec::new(),
            volume: Vec::new(),
            last_max: None,
            region: Region::empty(n),
            porous_planes: None,
        }
    }

    /// Cells of the last step's frozen face region.
    pub fn region_cells(&self) -> usize {
        self.region.cell_count()
    }

    /// Sets the DEM parameters used once particles are free (at release).
    pub fn set_particle_params(&mut self, params: DemParams) {
        self.dem_params = Some(params);
        self.dem = None;
    }

    /// Drops the DEM solver's scratch (neighbour list); it is rebuilt on the next step. Done at
    /// every checkpoint so a restarted run continues exactly as the uninterrupted one.
    pub fn reset_particles(&mut self) {
        self.dem = None;
    }

    /// F_inter (2.18) of the last step on the u, v, w faces (m/s^2); zero in one-way coupling.
    pub fn interphase_source(&self) -> [&[f64]; 3] {
        [
            self.f_inter[0].as_slice(),
            self.f_inter[1].as_slice(),
            self.f_inter[2].as_slice(),
        ]
    }

    /// Each particle's impulse from the fluid over the last step (N s).
    pub fn impulses(&self) -> &[[f64; 3]] {
        &self.impulse
    }

    /// The projector (alpha and F_inter to the mesh).
    pub fn projector(&mut self) -> &mut Projector {
        &mut self.projector
    }

    /// alpha (2.17) of `particles` into `out`.
    pub fn volume_fraction(&mut self, particles: &ParticleSet, out: &mut [f64]) {
        self.set_volumes(particles);
        self.projector
            .volume_fraction(&particles.pos, &self.volume, out);
    }

    /// alpha (2.17) of `particles` into a field the projector filled before (only the box of
    /// the particle data is rewritten).
    pub fn volume_fraction_into(&mut self, particles: &ParticleSet, out: &mut ProjectedField) {
        self.set_volumes(particles);
        self.projector
            .volume_fraction_into(&particles.pos, &self.volume, out);
    }

    fn set_volumes(&mut self, particles: &ParticleSet) {
        self.volume.clear();
        self.volume.extend(
            particles
                .diameter
                .iter()
                .map(|d| std::f64::consts::PI * d * d * d / 6.0),
        );
    }

    /// The frozen face data of the step ([`FacePoint`]): u, div(tau) (zero without the
    /// resolved-stress force) and, two-way, Lambda, with the local momentum balance built from
    /// the particles; one-way Lambda = 0 and no balance.
    /// Over a step of `dt`; `released`: the particles move (else all are held). Returns what
    /// a face outside the region is computed with ([`face_source`]).
    fn frozen_faces(
        &mut self,
        fluid: &FluidState,
        particles: &ParticleSet,
        dt: f64,
        released: bool,
    ) -> FrozenWith {
        let n = self.n;
        let c = n * n * n;
        let two_way = self.params.two_way;
        let stress = self.params.resolved_stress;
        let rho = self.fluid.params().rho;
        let total_mass: f64 = particles.mass.iter().sum();
        let total_vol: f64 = particles
            .diameter
            .iter()
            .map(|d| std::f64::consts::PI * d * d * d / 6.0)
            .sum();
        let rho_p = if total_vol > 0.0 {
            total_mass / total_vol
        } else {
            0.0
        };
        let uvw = [&fluid.u, &fluid.v, &fluid.w];
        let lam = FaceLambda {
            n,
            alpha: &fluid.alpha,
            rho_p,
            rho,
        };
        let (mode, cell) = (self.params.balance_lambda, self.dx.powi(3));
        let lambda =
            |d: usize, idx: usize, mass: f64| mode.of(lam.at(d, idx), mass, rho, rho_p, cell);
        // one-way coupling never reads the balance
        if two_way {
            self.balance
                .build(n, self.dx, particles, lambda, |d, idx| uvw[d][idx]);
        }
        // Only where the particles can reach during this step (`region`); elsewhere NaN. Fluid
        // data sampled at the step's start are read at the start positions only (the torque's
        // rotation rate, when on, at every stage).
        let dx = self.dx;
        let start_only =
            self.params.fluid_sampling == FluidSampling::StepStart && !self.params.fluid_torque;
        let reach_factor = if start_only {
            0.0
        } else {
            self.params.region_reach_factor
        };
        let mut region = Region::around(n, dx, &particles.pos, |i| {
            let v = particles.vel[i];
            reach_for(
                (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
                dt,
                dx,
                !released || particles.held[i],
                reach_factor,
            )
        });
        // Read once per particle (step-start sampling, no torque), a face of the region costs
        // as much as one read from the fluid state: build the region only while it holds
        // fewer faces (3 per cell) than the particles' stencils read (8 per component each),
        // as for a packed aggregate; a dispersed set reads its faces from the fluid state.
        let read_once = start_only || !released;
        let from_state = read_once
            && region.cell_count()
                > particles
                    .len()
                    .saturating_mul(self.params.region_max_cells_per_particle);
        if from_state {
            region = Region::empty(n);
        }
        let mut alpha_varies = false;
        if stress {
            // the flag the faces outside the region are computed with too ([`face_source`]);
            // the particles' own cells first, where alpha differs from 1 if anywhere
            let cells = particles.pos.iter().map(|x| cell_of(*x, n, dx));
            alpha_varies = FluidSolver::alpha_varies(fluid, cells.chain(region.cells()));
            let kernel = self.fluid.stress_kernel(fluid, alpha_varies);
            let [a, b, e] = &mut self.div_tau;
            self.fluid
                .stress_divergence_with(&kernel, 1, |k| region.plane_cells(k), [a, b, e]);
        }
        let nan = FacePoint {
            u: f64::NAN,
            lambda: f64::NAN,
            div_tau: f64::NAN,
        };
        // Each component plane by plane in parallel: each element is written once, so the
        // bits do not depend on the threads.
        let (old, div_tau) = (&self.region, &self.div_tau);
        let plane = n * n;
        for (d, face) in self.faces.iter_mut().enumerate() {
            face.resize(c, nan);
            face.par_chunks_mut(plane)
                .enumerate()
                .for_each(|(k, face)| {
                    let first = k * plane;
                    for idx in old.plane_cells_without(k, Some(&region)) {
                        face[idx - first] = nan;
                    }
                    for idx in region.plane_cells(k) {
                        face[idx - first] = FacePoint {
                            u: uvw[d][idx],
                            lambda: if two_way { lam.at(d, idx) } else { 0.0 },
                            div_tau: if stress { div_tau[d][idx] } else { 0.0 },
                        };
                    }
                });
        }
        self.region = region;
        FrozenWith {
            rho_p,
            alpha_varies,
            from_state,
        }
    }

    /// Advances `fluid` and `particles` by one fluid step; `released` selects whether the
    /// particles move (DEM sub-steps) or are held (exact held impulse, no sub-steps).
    pub fn step(
        &mut self,
        fluid: &mut FluidState,
        particles: &mut ParticleSet,
        released: bool,
    ) -> Result<CoupledStepReport, CouplingError> {
        let two_way = self.params.two_way;
        let mut times = StepTimes::default();

        let t1 = Instant::now();
        let vmax = particles
            .vel
            .iter()
            .zip(&particles.held)
            .filter(|(_, h)| !**h)
            .map(|(v, _)| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
            .fold(0.0f64, f64::max);
        let bound = (vmax > 0.0).then(|| self.params.particle_cfl * self.dx / vmax);
        let dt = match self.last_max {
            Some((step, time, m)) if step == fluid.step && time == fluid.time => {
                self.fluid.stable_dt_from_speeds(m, bound)
            }
            _ => self.fluid.stable_dt(fluid, bound),
        };
        // the bound is taken as it is when it is the smallest (a tie counts as the particles')
        let particle_limited = bound == Some(dt);
        let tf = Instant::now();
        let frozen = self.frozen_faces(fluid, particles, dt, released);
        times.frozen_faces = tf.elapsed().as_secs_f64();
        let one_way_alpha = !two_way && self.params.one_way_drag_alpha == OneWayDragAlpha::Filtered;
        if one_way_alpha {
            let mut a = std::mem::replace(&mut self.alpha_new, ProjectedField::new(0, 1.0));
            self.volume_fraction_into(particles, &mut a);
            self.alpha_new = a;
        }
        let np = particles.len();
        // the DEM's step hints: the smallest tau_p (it takes a fraction of it), and the coupled
        // drag rate gamma (1 + Lambda) / m resolved at rate dt_p <= coupling.coupled_rate_step
        let source = face_source(&self.params, &self.fluid, frozen, fluid);
        let mut force = FluidForce {
            n: self.n,
            dx: self.dx,
            // no frozen copy: every face from the source
            faces: if frozen.from_state {
                [&[], &[], &[]]
            } else {
                [&self.faces[0], &self.faces[1], &self.faces[2]]
            },
            source: Some(&source),
            alpha: if two_way {
                Some(&fluid.alpha[..])
            } else {
                one_way_alpha.then_some(self.alpha_new.as_slice())
            },
            law: self.params.drag,
            rho: self.fluid.params().rho,
            nu: self.fluid.params().nu,
            response: None,
            substep_bound: None,
            balance: None,
            fluid_torque: self.params.fluid_torque,
            mean_mode: self.params.mean_mode,
            sampled: None,
        };
        let (rate_max, tau_min) =
            substep_hints(&force, particles, &mut self.rates, &mut self.sampled);
        if self.params.fluid_sampling == FluidSampling::StepStart {
            force.sampled = Some(&self.sampled);
        }
        if two_way {
            if self.params.mean_mode == MeanMode::Exponential {
                // the points' mean drag rates of the step's start, for the mean mode's exponential
                self.balance.set_rates(particles, &self.rates);
            }
            force.balance = Some(&self.balance);
        }
        force.response = tau_min.is_finite().then_some(tau_min);
        force.substep_bound = (rate_max > 0.0).then(|| self.params.coupled_rate_step / rate_max);
        times.coupling += t1.elapsed().as_secs_f64();

        let t2 = Instant::now();
        self.impulse.resize(np, [0.0; 3]);
        let mut substeps = 0;
        let mut neighbour_builds = 0;
        if released {
            if self.dem.is_none() {
                let params = self.dem_params.clone().ok_or_else(|| {
                    CouplingError::Failure("particle parameters not set before release".into())
                })?;
                let mut dem = DemSolver::new(params, particles, Some(fluid.grid.l))?;
                dem.set_external_force_every(self.params.fluid_force_every);
                self.dem = Some(dem);
            }
            let dem = self.dem.as_mut().expect("made above");
            let rep = dem.advance(particles, dt, &force)?;
            substeps = rep.substeps;
            neighbour_builds = rep.neighbour_builds;
            self.impulse.copy_from_slice(dem.ext_impulse());
        } else if self.params.hold_exchange {
            for i in 0..np {
                self.impulse[i] = force.held_impulse(
                    particles.pos[i],
                    particles.mass[i],
                    particles.diameter[i],
                    dt,
                );
            }
        } else {
            // held particles that only displace the fluid (alpha), exchanging no momentum
            self.impulse.fill([0.0; 3]);
        }
        times.particles += t2.elapsed().as_secs_f64();

        let t3 = Instant::now();
        let (total, src_alpha, src_f) = self.project_to_mesh(fluid, particles, dt, released)?;
        times.projection = t3.elapsed().as_secs_f64();
        times.coupling += times.projection;

        let t4 = Instant::now();
        let src = CouplingSource {
            scheme: self.params.interphase_scheme,
            porous_planes: if src_alpha {
                self.porous_planes.as_deref()
            } else {
                None
            },
            alpha_new: src_alpha.then_some(self.alpha_new.as_slice()),
            f_inter: src_f.then(|| {
                [
                    self.f_inter[0].as_slice(),
                    self.f_inter[1].as_slice(),
                    self.f_inter[2].as_slice(),
                ]
            }),
        };
        let rep = self.fluid.step(fluid, &src, dt)?;
        self.last_max = Some((fluid.step, fluid.time, rep.speeds()));
        times.fluid += t4.elapsed().as_secs_f64();
        Ok(CoupledStepReport {
            fluid: rep,
            substeps,
            particle_limited,
            neighbour_builds,
            particle_impulse: total,
            times,
        })
    }

    /// F_inter = -(1/rho) sum_i G J_i / dt (2.18) from the step's impulses and, after release,
    /// alpha^{n+1} (2.17) from the new positions, with the k-planes where either can differ
    /// from 0 and 1; returns the total impulse and whether alpha^{n+1} and F_inter go to the
    /// fluid.
    fn project_to_mesh(
        &mut self,
        fluid: &FluidState,
        particles: &ParticleSet,
        dt: f64,
        released: bool,
    ) -> Result<([f64; 3], bool, bool), CouplingError> {
        let two_way = self.params.two_way;
        let mut total = [0.0; 3];
        for j in &self.impulse {
            for d in 0..3 {
                total[d] += j[d];
            }
        }
        if !total.iter().all(|x| x.is_finite()) {
            return Err(CouplingError::Failure(format!(
                "non-finite fluid-particle impulse at t = {:e} s (step {})",
                fluid.time, fluid.step
            )));
        }
        let src_alpha;
        let src_f;
        if two_way {
            let fav: Vec<[f64; 3]> = self
                .impulse
                .iter()
                .map(|j| [j[0] / dt, j[1] / dt, j[2] / dt])
                .collect();
            let rho = self.fluid.params().rho;
            self.projector
                .interphase_source_into(&particles.pos, &fav, rho, &mut self.f_inter);
            src_f = true;
            if released {
                // The planes of the state's alpha (the last projection's box) and of the new one.
                let old_planes = self.alpha_new.written_planes().map(<[bool]>::to_vec);
                let mut a = std::mem::replace(&mut self.alpha_new, ProjectedField::new(0, 1.0));
                self.volume_fraction_into(particles, &mut a);
                // Only the box the projector wrote can hold anything but alpha = 1 (the fluid
                // step checks the whole field for (0, 1] again).
                if let Some(i) = a.find_bad(|x| x > 0.0) {
                    let x = a.as_slice()[i];
                    return Err(CouplingError::Failure(format!(
                        "fluid volume fraction {x} <= 0 in cell {i} at t = {:e} s: particles overlap too much for the mesh",
                        fluid.time
                    )));
                }
                // Where alpha or F_inter can differ from 1 and 0 (every box known), for the
                // fluid step to skip the rest of the grid.
                self.porous_planes = match (old_planes, a.written_planes()) {
                    (Some(old), Some(new)) => {
                        let mut h: Vec<bool> = old.iter().zip(new).map(|(a, b)| *a || *b).collect();
                        for f in &self.f_inter {
                            match f.written_planes() {
                                Some(p) => h.iter_mut().zip(p).for_each(|(h, p)| *h |= *p),
                                None => h.iter_mut().for_each(|h| *h = true),
                            }
                        }
                        Some(h)
                    }
                    _ => None,
                };
                self.alpha_new = a;
                src_alpha = true;
            } else {
                src_alpha = false;
            }
        } else {
            src_f = false;
            src_alpha = false;
        }
        Ok((total, src_alpha, src_f))
    }
}

/// What the frozen faces of a step were computed with, for the faces outside its region.
#[derive(Debug, Clone, Copy)]
struct FrozenWith {
    /// The particles' material density of Lambda (kg/m^3).
    rho_p: f64,
    /// Whether the fluid's alpha differs from 1 anywhere (the stress kernel's flag).
    alpha_varies: bool,
    /// No region was built: every face is read from the fluid state.
    from_state: bool,
}

/// Cells of the frozen region per particle above which a step that reads each particle's
/// faces once builds no region and reads them from the fluid state ([`CoupledStepper`]'s
/// `frozen_faces`): the 8 faces per component of a particle's trilinear stencil against the 3
/// faces of a region cell, so the region pays only where particles share cells. A cost, not a
/// value (a face has one value whichever path computes it).
pub const ON_READ_CELLS_PER_PARTICLE: usize = 8;

/// What a particle's stencil reads on a face outside the step's frozen region: the values
/// [`CoupledStepper::frozen_faces`] stores, from the fluid state of the step's start.
fn face_source<'a>(
    params: &CouplingParams,
    solver: &'a FluidSolver,
    frozen: FrozenWith,
    fluid: &'a FluidState,
) -> FaceSource<'a> {
    FaceSource {
        uvw: [&fluid.u, &fluid.v, &fluid.w],
        lambda: params.two_way.then_some(FaceLambda {
            n: fluid.grid.n,
            alpha: &fluid.alpha,
            rho_p: frozen.rho_p,
            rho: solver.params().rho,
        }),
        stress: params
            .resolved_stress
            .then(|| solver.stress_kernel(fluid, frozen.alpha_varies)),
    }
}

/// The DEM's step hints from the fluid force at the start of the step: the largest coupled
/// drag rate gamma (1 + Lambda) / m (gamma / m with the exponential mean mode) and the smallest
/// Stokes response time rho_p d^2/(18 rho nu); each particle's drag rate gamma / m into `rates`.
fn substep_hints(
    force: &FluidForce,
    particles: &ParticleSet,
    rates: &mut Vec<f64>,
    sampled: &mut Vec<ParticleForcing>,
) -> (f64, f64) {
    let np = particles.len();
    let mut rate_max = 0.0f64;
    let mut tau_min = f64::INFINITY;
    rates.clear();
    // one evaluation per particle, independent of the others: in parallel, in particle order
    (0..np)
        .into_par_iter()
        .map(|i| {
            force.particle(
                particles.pos[i],
                particles.vel[i],
                particles.mass[i],
                particles.diameter[i],
            )
        })
        .collect_into_vec(sampled);
    for (i, p) in sampled.iter().enumerate() {
        rates.push(p.gamma / particles.mass[i]);
        // the exponential mean mode leaves only the relative motion, at the particle rate
        let lmax = match force.mean_mode {
            MeanMode::Explicit => p.lambda.iter().copied().fold(0.0, f64::max),
            MeanMode::Exponential => 0.0,
        };
        rate_max = rate_max.max(p.gamma * (1.0 + lmax) / particles.mass[i]);
        let d = particles.diameter[i];
        let rho_p = particles.mass[i] / (std::f64::consts::PI * d * d * d / 6.0);
        tau_min = tau_min.min(super::drag::response_time(rho_p, d, force.rho, force.nu));
    }
    (rate_max, tau_min)
}
