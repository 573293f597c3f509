//! The particle sub-stepper: second-order Runge-Kutta (Heun) for (2.4)-(2.6), sub-steps bounded
//! by the collision, response and advection times (section 2.5), reaching a given outer step
//! (the fluid step) exactly.
//!
//! Forces are computed per pair of a half neighbour list. On one thread (or below
//! [`PARALLEL_MIN_PAIRS`] listed pairs) each pair's force is added to its two particles at once;
//! on more, a team of the pool's threads ([`super::team`]) steps the particles together: pair
//! forces into a pair array split over the team, then gathered per particle in the fixed order of
//! the list's per-particle index, which is the order of the serial sums. Both give the same bits,
//! so the result does not depend on the number of threads.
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
use super::cohesion::{CohesionModel, SetScales};
use super::contact::{PairGeometry, PairLaw, PairOutput};
use super::neighbour::{Domain, GapFraction, PairList};
use super::params::{DemError, DemParams};
use super::particles::ParticleSet;
use super::team::{self, SharedSlice, Team};

mod heun;
mod serial;
mod team_step;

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

    /// A bound on the sub-step itself (s) that the force's own stiffness sets, if any (e.g.
    /// the coupled drag of a dense region): dt_p <= this, as given.
    fn substep_bound(&self) -> Option<f64> {
        None
    }

    /// The exact relaxation of a stiff linear part of the force that [`Self::forces`] leaves
    /// out (the coupled drag's mean mode, [`crate::dns::coupling::balance`]), applied after
    /// each sub-step (a Lie splitting): the velocity increments over `dt` from the current
    /// state into `dv` (zeroed), whose impulse m dv the fluid receives back. False (the
    /// default): there is none, and `dv` is not touched.
    fn relax(&self, _particles: &ParticleSet, _dt: f64, _dv: &mut [[f64; 3]]) -> bool {
        false
    }

    /// Whether [`Self::relax`] acts (asked once per advance).
    fn relaxes(&self) -> bool {
        false
    }

    /// The team form of [`Self::relax`]: every member calls it for the same state and, when
    /// all have returned (the caller meets them at a barrier), `dv` holds every particle's
    /// increment, bit for bit what `relax` gives. The default lets the leader do it all.
    fn relax_team(
        &self,
        particles: &ParticleSet,
        dt: f64,
        dv: &SharedSlice<[f64; 3]>,
        _scratch: &SharedSlice<f64>,
        team: &Team,
    ) {
        if team.is_leader() {
            // SAFETY: the leader alone writes all of `dv` (read after the caller's barrier).
            let out = unsafe { dv.part_mut(0..dv.len()) };
            out.fill([0.0; 3]);
            self.relax(particles, dt, out);
        }
    }

    /// Length of the shared scratch (f64 values) that [`Self::forces_team`] uses.
    fn team_scratch_len(&self) -> usize {
        0
    }

    /// The team form of [`Self::forces`] (see [`super::team`]): every member of `team` calls
    /// it for the same stage state, and when all have returned (the caller then meets them at
    /// a barrier) every entry of `out` holds its particle's force, bit for bit what `forces`
    /// gives. `out` is not zeroed first. An implementation may meet the team at
    /// `team.barrier()` inside (every member the same number of times) and use `scratch`.
    /// The default lets the leader do all of it with `forces`.
    fn forces_team(
        &self,
        particles: &ParticleSet,
        out: &SharedSlice<[f64; 3]>,
        _scratch: &SharedSlice<f64>,
        team: &Team,
    ) {
        if team.is_leader() {
            // SAFETY: only the leader touches `out` until the caller's barrier.
            let o = unsafe { out.part_mut(0..out.len()) };
            o.fill([0.0; 3]);
            self.forces(particles, o);
        }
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

/// Below this many listed pairs an advance runs on the calling thread alone even when the pool
/// has more threads; from it on, a team of all the pool's threads steps the particles together
/// ([`super::team`]). The team's pair array and per-particle gather cost more than a second
/// core saves on small sets (BENCHMARKS.md, "Why the particle phase did not scale"). Both
/// paths give the same result bit for bit.
pub const PARALLEL_MIN_PAIRS: usize = 8192;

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
    /// Velocity increments of the external force's exact relaxation ([`ExternalForce::relax`]).
    relax_dv: Vec<[f64; 3]>,
    /// The external force held over a group of sub-steps (see [`Self::set_external_force_every`]).
    ext_held: Vec<[f64; 3]>,
    /// Sub-steps per evaluation of the external force (1: every RK stage).
    external_force_every: u32,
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
        let cohesion = CohesionModel::resolve(
            &params,
            &SetScales {
                d_min,
                d_max,
                monodisperse,
                stiffness: k,
            },
        )?;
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
            cohesion,
            mono: None,
        }
        .with_mono(monodisperse.then_some(d_min));
        // Collision time of the lightest pair; JKR uses its real contact stiffness.
        let k_col = cohesion.collision_stiffness(k);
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
            relax_dv: Vec::new(),
            ext_held: Vec::new(),
            external_force_every: 1,
            inv_mass: Vec::new(),
            inv_inertia: Vec::new(),
            total_substeps: 0,
            parallel_min_pairs: PARALLEL_MIN_PAIRS,
        })
    }

    /// Sets the number of listed pairs below which an advance runs on the calling thread alone
    /// ([`PARALLEL_MIN_PAIRS`] by default; 0 always uses the thread team when the pool has more
    /// than one thread, as tests of thread independence on small sets do).
    pub fn set_parallel_min_pairs(&mut self, pairs: usize) {
        self.parallel_min_pairs = pairs;
    }

    /// A multi-rate step for stiff contacts: the external force (the fluid's) is evaluated at
    /// the first stage of every `every`-th sub-step and held over that group of sub-steps, whose
    /// contact forces are evaluated at every stage as always; its relaxation
    /// ([`ExternalForce::relax`]) still acts after every sub-step. 1 (the default) evaluates the
    /// force at every RK stage. For k above the k = 10 N/m that the coupled runs were
    /// made with, about sqrt(k / 10 N/m) keeps the fluid force's own rate where it was.
    pub fn set_external_force_every(&mut self, every: u32) {
        self.external_force_every = every.max(1);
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
        if !self.law.cohesion.has_history() {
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

    /// The largest sub-step allowed now: min(tau_col / collision_steps, fraction tau_p, the
    /// force's own sub-step bound, fraction d_min / max|v|) over free particles.
    pub fn step_bound(&self, particles: &ParticleSet, ext: &dyn ExternalForce) -> f64 {
        let mut v2 = 0.0f64;
        for (v, &h) in particles.vel.iter().zip(&particles.held) {
            if !h {
                v2 = v2.max(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            }
        }
        bound_from(
            self.fixed_bound(ext),
            self.params.advection_fraction * self.d_min,
            v2,
        )
    }

    /// The sub-step bound without the advection limit.
    fn fixed_bound(&self, ext: &dyn ExternalForce) -> f64 {
        let mut dt = self.tau_col / self.params.collision_steps;
        if let Some(tp) = ext.response_time()
            && tp > 0.0
        {
            dt = dt.min(self.params.response_time_fraction * tp);
        }
        if let Some(b) = ext.substep_bound()
            && b > 0.0
        {
            dt = dt.min(b);
        }
        dt
    }

    /// Advances `particles` by exactly `dt_outer` seconds in sub-steps no longer than
    /// [`Self::step_bound`] (re-evaluated every sub-step; to round-off where a sub-step repeats
    /// the previous one's length), with the external force `ext` evaluated at every RK stage.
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
        let threads = rayon::current_num_threads();
        let mut teamed = false;
        if threads > 1 && dt_outer > 0.0 {
            // The first force evaluation would rebuild now: doing it first tells the list's size.
            if self.list.needs_rebuild(&particles.pos, self.domain) {
                self.rebuild(particles);
            }
            if self.list.pairs.len() >= self.parallel_min_pairs {
                self.advance_team(particles, dt_outer, ext, threads, &mut report)?;
                teamed = true;
            }
        }
        let mut t = 0.0;
        let mut group = Group::default();
        let mut prev = None;
        while !teamed && dt_outer > 0.0 && t < dt_outer {
            let remaining = dt_outer - t;
            let bound = self.step_bound(particles, ext);
            let (dt, n_left) = substep_length(remaining, bound, prev);
            prev = Some((n_left, dt));
            let held = group.holds(self.external_force_every);
            self.substep(particles, dt, ext, held, report.substeps, t)?;
            report.substeps += 1;
            report.dt_min = report.dt_min.min(dt);
            report.dt_max = report.dt_max.max(dt);
            // the relaxation acts at every sub-step: once per group, its kicks would come at
            // intervals of order tau_col and excite the contacts (unstable on the 128^3 case
            // at k = 7000 N/m with groups of 13 and 26, stable with 4)
            self.relax(particles, ext, dt, report.substeps, t + dt)?;
            group.count(self.external_force_every, n_left <= 1.0);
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
            &mut self.relax_dv,
            &mut self.ext_held,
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

    /// Rebuilds the neighbour list, carrying the JKR contact history over.
    fn rebuild(&mut self, particles: &ParticleSet) {
        let keeps_history = self.law.cohesion.has_history();
        let history = match self.restored_history.take() {
            Some(h) => h,
            None if keeps_history => self.listed_bonds(),
            None => Vec::new(),
        };
        self.list
            .build(particles, self.domain, &self.range, self.skin);
        self.bonded.clear();
        self.bonded.resize(self.list.pairs.len(), false);
        if keeps_history {
            for (p, b) in self.list.pairs.iter().zip(self.bonded.iter_mut()) {
                *b = history
                    .binary_search(&[p[0].min(p[1]), p[0].max(p[1])])
                    .is_ok();
            }
        }
    }
}

/// The pair force of the list's pairs at one stage state.
struct PairKernel<'a> {
    law: PairLaw,
    domain: Domain,
    mono: Option<PairGeometry>,
    pos: &'a [[f64; 3]],
    vel: &'a [[f64; 3]],
    omega: &'a [[f64; 3]],
    diameter: &'a [f64],
    mass: &'a [f64],
}

impl<'a> PairKernel<'a> {
    fn new(law: PairLaw, domain: Domain, mono: Option<PairGeometry>, ps: &'a ParticleSet) -> Self {
        PairKernel {
            law,
            domain,
            mono,
            pos: &ps.pos,
            vel: &ps.vel,
            omega: &ps.omega,
            diameter: &ps.diameter,
            mass: &ps.mass,
        }
    }

    /// The scalar kernel (any sizes, JKR).
    #[inline(always)]
    fn scalar(&self, pair: &[u32; 2], bonded: &mut bool) -> PairOutput {
        let (i, j) = (pair[0] as usize, pair[1] as usize);
        let dx = self.domain.separation(self.pos[i], self.pos[j]);
        let g = match &self.mono {
            Some(g) => *g,
            None => self.law.geometry(
                0.5 * self.diameter[i],
                0.5 * self.diameter[j],
                self.mass[i],
                self.mass[j],
            ),
        };
        let (vel, omega) = (self.vel, self.omega);
        self.law
            .kernel(dx, vel[i], vel[j], omega[i], omega[j], &g, bonded)
    }

    /// The block kernel (equal spheres, no JKR) over up to [`BLOCK`] pairs into `blk.out`: bit
    /// for bit the scalar one.
    #[inline(always)]
    fn block(&self, blk: &mut PairBlock, mk: &MonoKernel, pairs: &[[u32; 2]]) {
        let (pos, vel, omega) = (self.pos, self.vel, self.omega);
        for (l, p) in pairs.iter().enumerate() {
            let (i, j) = (p[0] as usize, p[1] as usize);
            let dx = self.domain.separation(pos[i], pos[j]);
            blk.set(l, dx, vel[i], vel[j], omega[i], omega[j]);
        }
        blk.clear_from(pairs.len());
        mk.compute(blk);
    }
}

/// Particle `p`'s force and torque: the external force and torque plus its pairs' outputs in
/// the order of the list's per-particle index, which is the pair order of the serial scatter,
/// so both give the same bits.
#[inline]
fn gather_particle(
    list: &PairList,
    pair_out: &[PairOutput],
    p: usize,
    ext_f: [f64; 3],
    ext_t: [f64; 3],
    radius: f64,
) -> ([f64; 3], [f64; 3]) {
    let mut fs = ext_f;
    let mut g = [0.0; 3];
    for &e in &list.entries[list.start[p] as usize..list.start[p + 1] as usize] {
        let o = &pair_out[(e >> 1) as usize];
        // +1 for the pair's first particle, -1 for its second: branch-free, and exact, so the
        // sum equals the serial one's adds and subtracts bit for bit.
        let sign = 1.0 - 2.0 * (e & 1) as f64;
        fs[0] += sign * o[0];
        fs[1] += sign * o[1];
        fs[2] += sign * o[2];
        g[0] += o[3];
        g[1] += o[4];
        g[2] += o[5];
    }
    let mut ts = ext_t;
    ts[0] += radius * g[0];
    ts[1] += radius * g[1];
    ts[2] += radius * g[2];
    (fs, ts)
}

/// The next sub-step of an advance with `remaining` seconds left under the step bound `bound`,
/// and the sub-steps left counting it, (dt, n): the remaining time in n = ceil(remaining /
/// bound) equal parts, the last one ending the advance exactly. When the count fell by one
/// since the previous sub-step `prev` = (n, dt) (an unchanged bound), the new part equals the
/// previous one in exact arithmetic, and it is taken with the previous one's bits: a run of
/// equal sub-steps then has one length, so what depends on dt alone (the mean mode's factor,
/// [`crate::dns::coupling::balance`]) is computed once for it.
pub(super) fn substep_length(remaining: f64, bound: f64, prev: Option<(f64, f64)>) -> (f64, f64) {
    let n_left = (remaining / bound).ceil().max(1.0);
    let dt = match prev {
        _ if n_left <= 1.0 => remaining,
        Some((n, dt)) if n == n_left + 1.0 => dt,
        _ => remaining / n_left,
    };
    (dt, n_left)
}

/// The sub-step bound min(`fixed`, `advection` / |v|max) from the largest |v|^2 (see
/// [`DemSolver::step_bound`]).
fn bound_from(fixed: f64, advection: f64, v2: f64) -> f64 {
    if v2 > 0.0 {
        fixed.min(advection / v2.sqrt())
    } else {
        fixed
    }
}

/// Where a sub-step stands in its group of the multi-rate step
/// ([`DemSolver::set_external_force_every`]): the sub-steps done in the current group.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Group(u32);

impl Group {
    /// Whether the coming sub-step uses the held external force (all but a group's first
    /// stage, when the force is held over more than one sub-step); None: no holding.
    fn holds(&self, every: u32) -> Option<bool> {
        (every > 1).then_some(self.0 > 0)
    }

    /// Counts a finished sub-step; the next one starts a new group when this one filled the
    /// group or ended the advance.
    fn count(&mut self, every: u32, last: bool) {
        self.0 += 1;
        if self.0 >= every || last {
            self.0 = 0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::substep_length;

    /// Under an unchanged bound an advance is cut into equal sub-steps of one length (the same
    /// bits, which remaining / n alone does not give), ends exactly, and a changed bound cuts
    /// the rest afresh.
    #[test]
    fn equal_sub_steps_keep_one_length_and_end_the_advance_exactly() {
        for (dt_outer, parts) in [(1.7e-6, 14.0), (3.1e-6, 5.0), (2.3e-6, 9.0), (1e-6, 1.0)] {
            let bound = dt_outer / parts * (1.0 + 1e-9);
            let (mut t, mut prev, mut steps) = (0.0, None, Vec::new());
            loop {
                let (dt, n) = substep_length(dt_outer - t, bound, prev);
                prev = Some((n, dt));
                steps.push(dt);
                if n <= 1.0 {
                    break;
                }
                t += dt;
            }
            assert_eq!(steps.len() as f64, parts);
            let first = steps[0];
            assert_eq!(first, dt_outer / parts);
            // all but the last have the first one's bits; the last closes the advance
            assert!(
                steps[..steps.len() - 1].iter().all(|&d| d == first),
                "{steps:?}"
            );
            assert!((t + steps[steps.len() - 1] - dt_outer).abs() <= 1e-15 * dt_outer);
            assert!(((steps[steps.len() - 1] - first) / first).abs() < 1e-12);
        }
        // a tighter bound: the remaining time cut afresh into more parts
        let (dt, n) = substep_length(1e-6, 1.5e-7, Some((4.0, 2.5e-7)));
        assert_eq!((dt, n), (1e-6 / 7.0, 7.0));
        // the count fell by one: the previous length, not remaining / n
        let prev = 1.7e-6 / 14.0;
        let remaining = 1.7e-6 - prev;
        let (dt, n) = substep_length(remaining, prev * (1.0 + 1e-9), Some((14.0, prev)));
        assert_eq!((dt, n), (prev, 13.0));
    }
}
