//! The particle sub-stepper: second-order Runge-Kutta (Heun) for (2.4)-(2.6), sub-steps bounded
//! by the collision, response and advection times (section 2.5), reaching a given outer step
//! (the fluid step) exactly.
//!
//! Forces are computed per pair of a half neighbour list into a pair array (in parallel), then
//! gathered per particle in the fixed order of the list's per-particle index: the result does
//! not depend on the number of threads.
//!
//! One sub-step of length dt from state S0 = (x0, v0, w0):
//! 1. forces F0 at S0; S1 = (x0 + dt v0, v0 + dt F0/m, w0 + dt T0/I);
//! 2. forces F1 at S1 (the particle set holds S1 while the external force is evaluated);
//!    x = x0 + dt/2 (v0 + v1), v = v0 + dt/2 (F0 + F1)/m, w = w0 + dt/2 (T0 + T1)/I.
//!
//! The external impulse of each particle over an advance is the sum of dt/2 (F0_ext + F1_ext),
//! exactly the weights that updated the velocity, so the coupling can take from the fluid
//! exactly what the particles gained.

use super::batch::{BLOCK, MonoKernel, PairBlock};
use super::cohesion::{GuModel, HamakerModel};
use super::contact::{CohesionLaw, PairGeometry, PairLaw, PairOutput};
use super::jkr::JkrModel;
use super::neighbour::{Domain, GapFraction, PairList};
use super::params::{Cohesion, DemError, DemParams};
use super::particles::ParticleSet;
use rayon::prelude::*;

/// Forces on the particles from outside the DEM (drag and fluid stress from the coupling).
pub trait ExternalForce: Sync {
    /// Writes the external force (N) on every particle into `out` (zeroed before the call) for
    /// the state the particle set holds now (an RK stage state).
    fn forces(&self, particles: &ParticleSet, out: &mut [[f64; 3]]);

    /// An external torque (N m, e.g. the fluid torque (A1)) into `out` (zeroed); return false
    /// (the default) when there is none.
    fn torques(&self, _particles: &ParticleSet, _out: &mut [[f64; 3]]) -> bool {
        false
    }

    /// The particle response time tau_p (s), if the force has one: dt_p <= fraction * tau_p.
    fn response_time(&self) -> Option<f64> {
        None
    }
}

/// No external force.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoExternalForce;

impl ExternalForce for NoExternalForce {
    fn forces(&self, _particles: &ParticleSet, _out: &mut [[f64; 3]]) {}
}

/// What one [`DemSolver::advance`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SubstepReport {
    /// Number of sub-steps.
    pub substeps: u64,
    /// Smallest and largest sub-step, s.
    pub dt_min: f64,
    /// See `dt_min`.
    pub dt_max: f64,
    /// Neighbour-list builds during the advance.
    pub neighbour_builds: u64,
    /// Listed pairs at the end (half list, with skin).
    pub listed_pairs: usize,
    /// Pairs interacting (contact or cohesion range) at the end.
    pub interacting_pairs: usize,
    /// Largest overlap at the end over the smallest diameter.
    pub max_overlap_over_dp: f64,
}

/// Pair chunk length for the parallel force loop (fixed, so the split never depends on the
/// thread count; it only affects scheduling, never the arithmetic).
const PAIR_CHUNK: usize = 2048;
/// Below this many listed pairs the forces are computed on the calling thread even when more
/// threads are available: the rayon dispatch of every sub-step and the pair array plus gather of
/// the parallel path cost more than they spread up to ~10^4 particles (idle machine, BENCHMARKS.md:
/// the 5484-particle aggregate, ~31 000 pairs, ran 5.8e6 particle sub-steps/s serially and 4.7e6
/// on two threads; 43 872 particles gained 1.13x from the second thread). Both paths give the
/// same result bit for bit.
pub const PARALLEL_MIN_PAIRS: usize = 65536;
const PARTICLE_CHUNK: usize = 1024;

/// The DEM stepper: holds the resolved force law and scratch (neighbour list, force buffers),
/// and borrows the caller's [`ParticleSet`].
#[derive(Debug)]
pub struct DemSolver {
    params: DemParams,
    law: PairLaw,
    mono_geometry: Option<PairGeometry>,
    mono_kernel: Option<MonoKernel>,
    block: Box<PairBlock>,
    acc: Vec<[f64; 6]>,
    restored_history: Option<Vec<[u32; 2]>>,
    domain: Domain,
    range: GapFraction,
    skin: f64,
    tau_col: f64,
    d_min: f64,
    list: PairList,
    pair_out: Vec<PairOutput>,
    bonded: Vec<bool>,
    force: Vec<[f64; 3]>,
    torque: Vec<[f64; 3]>,
    ext_f: Vec<[f64; 3]>,
    ext_t: Vec<[f64; 3]>,
    x0: Vec<[f64; 3]>,
    v0: Vec<[f64; 3]>,
    w0: Vec<[f64; 3]>,
    f0: Vec<[f64; 3]>,
    t0: Vec<[f64; 3]>,
    ext0: Vec<[f64; 3]>,
    ext_impulse: Vec<[f64; 3]>,
    inv_mass: Vec<f64>,
    inv_inertia: Vec<f64>,
    total_substeps: u64,
    parallel_min_pairs: usize,
}

impl DemSolver {
    /// A solver for `particles` (only their sizes and masses are read) in a periodic cube of side
    /// `domain` (m) or open space (None). Validates the parameters and solves the cohesion
    /// model's constants (Gu: s_0 and s_min^s) once.
    pub fn new(
        params: DemParams,
        particles: &ParticleSet,
        domain: Option<f64>,
    ) -> Result<Self, DemError> {
        params.validate()?;
        particles.validate()?;
        if let Some(l) = domain
            && !(l.is_finite() && l > 0.0)
        {
            return Err(DemError::InvalidParameter {
                name: "domain",
                value: l,
                allowed: "a periodic side L > 0 m, or open space",
            });
        }
        if particles.is_empty() {
            return Err(DemError::InvalidParticles("no particles".into()));
        }
        let d_min = particles
            .diameter
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let d_max = particles.diameter.iter().cloned().fold(0.0, f64::max);
        let m_min = particles.mass.iter().cloned().fold(f64::INFINITY, f64::min);
        let monodisperse = d_max <= d_min * (1.0 + 1e-12);
        let k = params.spring_stiffness(m_min);
        let ln_e = params.restitution.ln();
        let damping_factor = -2.0 * ln_e / (std::f64::consts::PI.powi(2) + ln_e * ln_e).sqrt();
        let need_mono = |what: &str| {
            if monodisperse {
                Ok(())
            } else {
                Err(DemError::InvalidParticles(format!(
                    "the {what} cohesion model is solved for one particle size; this set has diameters from {d_min:e} to {d_max:e} m"
                )))
            }
        };
        let cohesion = match params.cohesion {
            Cohesion::None => CohesionLaw::None,
            Cohesion::Hamaker { hamaker } => CohesionLaw::Hamaker(HamakerModel {
                hamaker,
                s_min: params.s_min,
            }),
            Cohesion::Gu { hamaker } => {
                need_mono("Gu et al.")?;
                CohesionLaw::Gu(GuModel::solve(
                    hamaker,
                    d_min,
                    k,
                    params.real_stiffness,
                    params.s_min,
                    params.s_max_over_dp * d_min,
                )?)
            }
            Cohesion::Jkr {
                surface_energy,
                young_modulus,
                poisson_ratio,
            } => {
                need_mono("JKR")?;
                CohesionLaw::Jkr(JkrModel::new(
                    surface_energy,
                    young_modulus,
                    poisson_ratio,
                    d_min,
                ))
            }
        };
        let law = PairLaw {
            stiffness: k,
            damping_factor,
            mono_damping: if monodisperse && particles.mass.iter().all(|&m| m == m_min) {
                damping_factor * (k * 0.5 * m_min).sqrt()
            } else {
                -1.0
            },
            friction: params.friction,
            slip_regularization: params.slip_regularization,
            s_max_over_dp: params.s_max_over_dp,
            cohesion,
            mono: None,
        }
        .with_mono(monodisperse.then_some(d_min));
        // Collision time of the lightest pair; JKR uses its real contact stiffness.
        let k_col = match cohesion {
            CohesionLaw::Jkr(j) => j.equilibrium_stiffness().max(k),
            _ => k,
        };
        let tau_col = params.collision_duration(k_col, m_min / 2.0);
        let range = GapFraction(law.range_gap_fraction(d_max));
        let skin = params.skin_over_dp * d_min;
        Ok(DemSolver {
            params,
            law,
            mono_geometry: law.mono_geometry(d_min, m_min),
            mono_kernel: MonoKernel::new(&law, d_min, m_min),
            block: Box::default(),
            acc: Vec::new(),
            restored_history: None,
            domain: Domain::from_side(domain),
            range,
            skin,
            tau_col,
            d_min,
            list: PairList::default(),
            pair_out: Vec::new(),
            bonded: Vec::new(),
            force: Vec::new(),
            torque: Vec::new(),
            ext_f: Vec::new(),
            ext_t: Vec::new(),
            x0: Vec::new(),
            v0: Vec::new(),
            w0: Vec::new(),
            f0: Vec::new(),
            t0: Vec::new(),
            ext0: Vec::new(),
            ext_impulse: Vec::new(),
            inv_mass: Vec::new(),
            inv_inertia: Vec::new(),
            total_substeps: 0,
            parallel_min_pairs: PARALLEL_MIN_PAIRS,
        })
    }

    /// Sets the number of listed pairs below which forces are computed serially
    /// ([`PARALLEL_MIN_PAIRS`] by default; 0 always uses the thread pool, as tests of thread
    /// independence on small sets do).
    pub fn set_parallel_min_pairs(&mut self, pairs: usize) {
        self.parallel_min_pairs = pairs;
    }

    /// The parameters.
    pub fn params(&self) -> &DemParams {
        &self.params
    }

    /// The resolved pair law (stiffness, damping, cohesion constants).
    pub fn law(&self) -> &PairLaw {
        &self.law
    }

    /// The collision time tau_col of the lightest pair, s.
    pub fn collision_time(&self) -> f64 {
        self.tau_col
    }

    /// The domain.
    pub fn domain(&self) -> Domain {
        self.domain
    }

    /// The neighbour list (for diagnostics and tests).
    pub fn pair_list(&self) -> &PairList {
        &self.list
    }

    /// Sub-steps taken since the solver was made.
    pub fn total_substeps(&self) -> u64 {
        self.total_substeps
    }

    /// Per particle, the time integral of the external force over the last [`Self::advance`]
    /// (N s), accumulated with the RK weights that updated the velocity (held particles too).
    pub fn ext_impulse(&self) -> &[[f64; 3]] {
        &self.ext_impulse
    }

    /// The total (pair + external) force of the last force evaluation, N.
    pub fn last_forces(&self) -> &[[f64; 3]] {
        &self.force
    }

    /// The JKR contact history: the pairs whose contact is formed (bonded), as sorted (i < j)
    /// particle index pairs. A JKR contact forms at touch and holds until the necking gap, so
    /// two particles at the same gap attract or not depending on their past: a checkpoint must
    /// carry this set ([`Self::set_bonded_pairs`] restores it). Empty for the other cohesion
    /// laws, which have no history.
    pub fn bonded_pairs(&self) -> Vec<[u32; 2]> {
        match &self.restored_history {
            Some(h) => h.clone(),
            None => self.listed_bonds(),
        }
    }

    /// The bonded pairs of the current pair list, sorted, i < j.
    fn listed_bonds(&self) -> Vec<[u32; 2]> {
        let mut out: Vec<[u32; 2]> = self
            .list
            .pairs
            .iter()
            .zip(&self.bonded)
            .filter(|(_, b)| **b)
            .map(|(p, _)| [p[0].min(p[1]), p[0].max(p[1])])
            .collect();
        out.sort_unstable();
        out
    }

    /// Restores the JKR contact history saved by [`Self::bonded_pairs`] (pairs in any order and
    /// orientation; duplicates are ignored). It replaces the current history and is applied at
    /// the next force evaluation, which rebuilds the neighbour list: pairs farther apart than
    /// the necking gap then are dropped (their contact would break at once). With the same
    /// particle state and parameters, a solver made afresh and given the history continues bit
    /// for bit like the one that saved it. Ignored (nothing to restore) for the other laws.
    pub fn set_bonded_pairs(&mut self, pairs: &[[u32; 2]]) {
        if !matches!(self.law.cohesion, CohesionLaw::Jkr(_)) {
            return;
        }
        let mut h: Vec<[u32; 2]> = pairs
            .iter()
            .map(|p| [p[0].min(p[1]), p[0].max(p[1])])
            .filter(|p| p[0] != p[1])
            .collect();
        h.sort_unstable();
        h.dedup();
        self.restored_history = Some(h);
        self.list.invalidate();
    }

    /// The largest sub-step allowed now: min(tau_col / collision_steps, fraction tau_p,
    /// fraction d_min / max|v|) over free particles.
    pub fn step_bound(&self, particles: &ParticleSet, ext: &dyn ExternalForce) -> f64 {
        let mut dt = self.tau_col / self.params.collision_steps;
        if let Some(tp) = ext.response_time()
            && tp > 0.0
        {
            dt = dt.min(self.params.response_time_fraction * tp);
        }
        let mut v2 = 0.0f64;
        for (v, &h) in particles.vel.iter().zip(&particles.held) {
            if !h {
                v2 = v2.max(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            }
        }
        if v2 > 0.0 {
            dt = dt.min(self.params.advection_fraction * self.d_min / v2.sqrt());
        }
        dt
    }

    /// Advances `particles` by exactly `dt_outer` seconds in sub-steps no longer than
    /// [`Self::step_bound`] (re-evaluated every sub-step), with the external force `ext`
    /// evaluated at every RK stage.
    pub fn advance(
        &mut self,
        particles: &mut ParticleSet,
        dt_outer: f64,
        ext: &dyn ExternalForce,
    ) -> Result<SubstepReport, DemError> {
        if !(dt_outer.is_finite() && dt_outer >= 0.0) {
            return Err(DemError::InvalidParameter {
                name: "dt_outer",
                value: dt_outer,
                allowed: "a finite step >= 0 s",
            });
        }
        let n = particles.len();
        if particles.diameter.len() != n || particles.vel.len() != n || particles.held.len() != n {
            particles.validate()?;
        }
        self.resize(n);
        self.inv_mass.clear();
        self.inv_mass.extend(particles.mass.iter().map(|m| 1.0 / m));
        self.inv_inertia.clear();
        self.inv_inertia
            .extend(particles.inertia.iter().map(|m| 1.0 / m));
        for e in &mut self.ext_impulse {
            *e = [0.0; 3];
        }
        let builds0 = self.list.builds;
        let mut report = SubstepReport {
            dt_min: f64::INFINITY,
            ..SubstepReport::default()
        };
        let mut t = 0.0;
        while dt_outer > 0.0 && t < dt_outer {
            let remaining = dt_outer - t;
            let bound = self.step_bound(particles, ext);
            let n_left = (remaining / bound).ceil().max(1.0);
            let dt = if n_left <= 1.0 {
                remaining
            } else {
                remaining / n_left
            };
            self.substep(particles, dt, ext, report.substeps, t)?;
            report.substeps += 1;
            report.dt_min = report.dt_min.min(dt);
            report.dt_max = report.dt_max.max(dt);
            if n_left <= 1.0 {
                break;
            }
            t += dt;
        }
        if report.substeps == 0 {
            report.dt_min = 0.0;
        }
        self.total_substeps += report.substeps;
        report.neighbour_builds = self.list.builds - builds0;
        report.listed_pairs = self.list.pairs.len();
        let (count, overlap) = self.contact_summary(particles);
        report.interacting_pairs = count;
        report.max_overlap_over_dp = overlap / self.d_min;
        Ok(report)
    }

    fn resize(&mut self, n: usize) {
        for v in [
            &mut self.force,
            &mut self.torque,
            &mut self.ext_f,
            &mut self.ext_t,
            &mut self.x0,
            &mut self.v0,
            &mut self.w0,
            &mut self.f0,
            &mut self.t0,
            &mut self.ext0,
            &mut self.ext_impulse,
        ] {
            v.resize(n, [0.0; 3]);
        }
    }

    /// Number of interacting pairs and the largest overlap (m) for the current positions.
    pub fn contact_summary(&self, particles: &ParticleSet) -> (usize, f64) {
        let mut count = 0;
        let mut overlap = 0.0f64;
        for p in &self.list.pairs {
            let (i, j) = (p[0] as usize, p[1] as usize);
            let dx = self.domain.separation(particles.pos[i], particles.pos[j]);
            let r = (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt();
            let sum_r = 0.5 * (particles.diameter[i] + particles.diameter[j]);
            let d_eq = 2.0 * particles.diameter[i] * particles.diameter[j]
                / (particles.diameter[i] + particles.diameter[j]);
            if r < sum_r + self.law.range_gap(d_eq) {
                count += 1;
            }
            overlap = overlap.max(sum_r - r);
        }
        (count, overlap)
    }

    fn substep(
        &mut self,
        particles: &mut ParticleSet,
        dt: f64,
        ext: &dyn ExternalForce,
        substep: u64,
        time: f64,
    ) -> Result<(), DemError> {
        self.x0.copy_from_slice(&particles.pos);
        self.v0.copy_from_slice(&particles.vel);
        self.w0.copy_from_slice(&particles.omega);
        // Stage 1 at S0; keep its forces (buffer swap, no copy).
        self.evaluate(particles, ext, substep, time)?;
        std::mem::swap(&mut self.force, &mut self.f0);
        std::mem::swap(&mut self.torque, &mut self.t0);
        std::mem::swap(&mut self.ext_f, &mut self.ext0);
        {
            let it = particles
                .pos
                .iter_mut()
                .zip(particles.vel.iter_mut())
                .zip(particles.omega.iter_mut())
                .zip(&particles.held)
                .zip(self.x0.iter().zip(&self.v0).zip(&self.w0))
                .zip(self.f0.iter().zip(&self.t0))
                .zip(self.inv_mass.iter().zip(&self.inv_inertia));
            for ((((((x, v), w), &held), ((x0, v0), w0)), (f0, t0)), (&im, &ii)) in it {
                if held {
                    continue;
                }
                for k in 0..3 {
                    x[k] = x0[k] + dt * v0[k];
                    v[k] = v0[k] + dt * f0[k] * im;
                    w[k] = w0[k] + dt * t0[k] * ii;
                }
            }
        }
        // Stage 2 at S1.
        self.evaluate(particles, ext, substep, time + dt)?;
        let h = 0.5 * dt;
        for ((imp, e0), e1) in self.ext_impulse.iter_mut().zip(&self.ext0).zip(&self.ext_f) {
            for k in 0..3 {
                imp[k] += h * (e0[k] + e1[k]);
            }
        }
        let mut bad = usize::MAX;
        {
            let it = particles
                .pos
                .iter_mut()
                .zip(particles.vel.iter_mut())
                .zip(particles.omega.iter_mut())
                .zip(&particles.held)
                .zip(self.x0.iter().zip(&self.v0).zip(&self.w0))
                .zip(
                    self.f0
                        .iter()
                        .zip(&self.t0)
                        .zip(self.force.iter().zip(&self.torque)),
                )
                .zip(self.inv_mass.iter().zip(&self.inv_inertia))
                .enumerate();
            for (i, ((((((x, v), w), &held), ((x0, v0), w0)), ((f0, t0), (f1, t1))), (&im, &ii))) in
                it
            {
                if held {
                    continue;
                }
                let mut sum = 0.0;
                for k in 0..3 {
                    x[k] = x0[k] + h * (v0[k] + v[k]);
                    v[k] = v0[k] + h * (f0[k] + f1[k]) * im;
                    w[k] = w0[k] + h * (t0[k] + t1[k]) * ii;
                    sum += x[k] + v[k] + w[k];
                }
                // A NaN or infinity anywhere makes the sum non-finite.
                if !sum.is_finite() && bad == usize::MAX {
                    bad = i;
                }
            }
        }
        if bad != usize::MAX {
            return Err(DemError::NonFinite {
                quantity: "position, velocity or angular velocity",
                particle: bad,
                substep,
                time: time + dt,
            });
        }
        Ok(())
    }

    /// Forces and torques on every particle for the state `particles` holds now.
    fn evaluate(
        &mut self,
        particles: &ParticleSet,
        ext: &dyn ExternalForce,
        substep: u64,
        time: f64,
    ) -> Result<(), DemError> {
        if self.list.needs_rebuild(&particles.pos, self.domain) {
            self.rebuild(particles);
        }
        // External forces and torques at this stage state (they start the per-particle sums).
        for e in &mut self.ext_f {
            *e = [0.0; 3];
        }
        ext.forces(particles, &mut self.ext_f);
        for e in &mut self.ext_t {
            *e = [0.0; 3];
        }
        let has_torque = ext.torques(particles, &mut self.ext_t);
        for (i, e) in self.ext_f.iter().enumerate() {
            if !e.iter().all(|c| c.is_finite()) {
                return Err(DemError::NonFinite {
                    quantity: "external force",
                    particle: i,
                    substep,
                    time,
                });
            }
        }
        let law = self.law;
        let domain = self.domain;
        let mono = self.mono_geometry;
        let pos = &particles.pos[..];
        let vel = &particles.vel[..];
        let omega = &particles.omega[..];
        let diameter = &particles.diameter[..];
        let mass = &particles.mass[..];
        // The scalar kernel (any sizes, JKR).
        let kernel = |pair: &[u32; 2], bonded: &mut bool| -> PairOutput {
            let (i, j) = (pair[0] as usize, pair[1] as usize);
            let dx = domain.separation(pos[i], pos[j]);
            let g = match &mono {
                Some(g) => *g,
                None => law.geometry(0.5 * diameter[i], 0.5 * diameter[j], mass[i], mass[j]),
            };
            law.kernel(dx, vel[i], vel[j], omega[i], omega[j], &g, bonded)
        };
        // The block kernel (equal spheres, no JKR): bit for bit the scalar one.
        let block_kernel = self.mono_kernel;
        let load = |blk: &mut PairBlock, mk: &MonoKernel, pc: &[[u32; 2]]| {
            for (l, p) in pc.iter().enumerate() {
                let (i, j) = (p[0] as usize, p[1] as usize);
                let dx = domain.separation(pos[i], pos[j]);
                blk.set(l, dx, vel[i], vel[j], omega[i], omega[j]);
            }
            blk.clear_from(pc.len());
            mk.compute(blk);
        };
        let ext_f = &self.ext_f;
        let ext_t = &self.ext_t;
        if rayon::current_num_threads() == 1 || self.list.pairs.len() < self.parallel_min_pairs {
            // Serial: each pair's force is added to its two particles as soon as it is made
            // (no pair array, no gather). Every particle's sum still runs over its pairs in list
            // order, starting from the external force, exactly as the parallel gather sums it:
            // the result is bit for bit the parallel one.
            // Per particle [force, sum of torque arms g] in one line of memory.
            self.acc.resize(self.force.len(), [0.0; 6]);
            let acc = &mut self.acc[..];
            for (a, f) in acc.iter_mut().zip(ext_f) {
                *a = [f[0], f[1], f[2], 0.0, 0.0, 0.0];
            }
            let mut add = |p: &[u32; 2], o: &PairOutput| {
                let (i, j) = (p[0] as usize, p[1] as usize);
                let ai = &mut acc[i];
                ai[0] += o[0];
                ai[1] += o[1];
                ai[2] += o[2];
                ai[3] += o[3];
                ai[4] += o[4];
                ai[5] += o[5];
                let aj = &mut acc[j];
                aj[0] -= o[0];
                aj[1] -= o[1];
                aj[2] -= o[2];
                aj[3] += o[3];
                aj[4] += o[4];
                aj[5] += o[5];
            };
            if let Some(mk) = &block_kernel {
                let blk = &mut self.block;
                for pc in self.list.pairs.chunks(BLOCK) {
                    load(blk, mk, pc);
                    for (l, p) in pc.iter().enumerate() {
                        add(p, &blk.output(l));
                    }
                }
            } else {
                let jkr = matches!(law.cohesion, CohesionLaw::Jkr(_));
                let mut unused = false;
                for (k, p) in self.list.pairs.iter().enumerate() {
                    let b = if jkr {
                        &mut self.bonded[k]
                    } else {
                        &mut unused
                    };
                    add(p, &kernel(p, b));
                }
            }
            for (p, ((f, t), a)) in self
                .force
                .iter_mut()
                .zip(self.torque.iter_mut())
                .zip(&self.acc)
                .enumerate()
            {
                *f = [a[0], a[1], a[2]];
                let mut ts = if has_torque { ext_t[p] } else { [0.0; 3] };
                let r = 0.5 * diameter[p];
                ts[0] += r * a[3];
                ts[1] += r * a[4];
                ts[2] += r * a[5];
                *t = ts;
            }
            return Ok(());
        }
        let np = self.list.pairs.len();
        self.pair_out.resize(np, [0.0; 6]);
        if let Some(mk) = &block_kernel {
            self.list
                .pairs
                .par_chunks(PAIR_CHUNK)
                .zip(self.pair_out.par_chunks_mut(PAIR_CHUNK))
                .for_each(|(pc, oc)| {
                    let mut blk = Box::<PairBlock>::default();
                    for (bp, bo) in pc.chunks(BLOCK).zip(oc.chunks_mut(BLOCK)) {
                        load(&mut blk, mk, bp);
                        for (l, o) in bo.iter_mut().enumerate() {
                            *o = blk.output(l);
                        }
                    }
                });
        } else {
            self.list
                .pairs
                .par_chunks(PAIR_CHUNK)
                .zip(self.pair_out.par_chunks_mut(PAIR_CHUNK))
                .zip(self.bonded.par_chunks_mut(PAIR_CHUNK))
                .for_each(|((pc, oc), bc)| {
                    for ((p, o), b) in pc.iter().zip(oc.iter_mut()).zip(bc.iter_mut()) {
                        *o = kernel(p, b);
                    }
                });
        }
        // Gather in the fixed order of the per-particle index.
        let pair_out = &self.pair_out;
        let start = &self.list.start;
        let entries = &self.list.entries;
        let gather = |p: usize, f: &mut [f64; 3], t: &mut [f64; 3]| {
            let mut fs = ext_f[p];
            let mut ts = if has_torque { ext_t[p] } else { [0.0; 3] };
            let mut g = [0.0; 3];
            for &e in &entries[start[p] as usize..start[p + 1] as usize] {
                let o = &pair_out[(e >> 1) as usize];
                // +1 for the pair's first particle, -1 for its second (branch-free; exact, so
                // the sum equals the serial one's adds and subtracts bit for bit).
                let sign = 1.0 - 2.0 * (e & 1) as f64;
                fs[0] += sign * o[0];
                fs[1] += sign * o[1];
                fs[2] += sign * o[2];
                g[0] += o[3];
                g[1] += o[4];
                g[2] += o[5];
            }
            let r = 0.5 * diameter[p];
            ts[0] += r * g[0];
            ts[1] += r * g[1];
            ts[2] += r * g[2];
            *f = fs;
            *t = ts;
        };
        self.force
            .par_chunks_mut(PARTICLE_CHUNK)
            .zip(self.torque.par_chunks_mut(PARTICLE_CHUNK))
            .enumerate()
            .for_each(|(c, (fc, tc))| {
                for (k, (f, t)) in fc.iter_mut().zip(tc.iter_mut()).enumerate() {
                    gather(c * PARTICLE_CHUNK + k, f, t);
                }
            });
        Ok(())
    }

    /// Rebuilds the neighbour list, carrying the JKR contact history over.
    fn rebuild(&mut self, particles: &ParticleSet) {
        let jkr = matches!(self.law.cohesion, CohesionLaw::Jkr(_));
        let history = match self.restored_history.take() {
            Some(h) => h,
            None if jkr => self.listed_bonds(),
            None => Vec::new(),
        };
        self.list
            .build(particles, self.domain, &self.range, self.skin);
        self.bonded.clear();
        self.bonded.resize(self.list.pairs.len(), false);
        if jkr {
            for (p, b) in self.list.pairs.iter().zip(self.bonded.iter_mut()) {
                *b = history
                    .binary_search(&[p[0].min(p[1]), p[0].max(p[1])])
                    .is_ok();
            }
        }
    }
}
