//! The team sub-stepper ([`DemSolver::advance_team`]): the pool's threads step the particles
//! together ([`crate::dns::dem::team`]), pair forces into a pair array split over the team, then
//! gathered per particle in the serial order; the per-particle Heun updates are those of
//! [`super::heun`], so both steppers give the same bits.

use super::*;

impl DemSolver {
    /// [`Self::advance`] by a team of `threads` ([`super::team`]): the same sub-steps and bits
    /// as the serial loop. The team stops whenever the neighbour list must be rebuilt; the
    /// rebuild runs here, alone, and the team goes on from where it stopped.
    pub(super) fn advance_team(
        &mut self,
        particles: &mut ParticleSet,
        dt_outer: f64,
        ext: &dyn ExternalForce,
        threads: usize,
        report: &mut SubstepReport,
    ) -> Result<(), DemError> {
        let n = particles.len();
        let mut at = Progress {
            t: 0.0,
            substeps: 0,
            dt_min: f64::INFINITY,
            dt_max: 0.0,
            resume: Resume::Start,
            v2: None,
            group: Group::default(),
            prev: None,
        };
        let bound_fixed = self.fixed_bound(ext);
        let advection = self.params.advection_fraction * self.d_min;
        let mut scratch = vec![0.0; ext.team_scratch_len()];
        let mut slots1 = vec![Slot::CLEAR; threads];
        let mut slots2 = vec![Slot::CLEAR; threads];
        self.ext_t.resize(n, [0.0; 3]);
        // `advance` made the list current before calling; after that it is rebuilt whenever
        // the team stops for it.
        loop {
            self.pair_out.resize(self.list.pairs.len(), [0.0; 6]);
            let exit = {
                let pp: *mut ParticleSet = particles;
                // SAFETY: `pp` comes from the exclusive borrow `particles`, which outlives the
                // team; the state vectors are shared as SharedSlices, the rest read through
                // `ParticlesPtr` (see its docs).
                let (pos, vel, omega, held, mass): (_, _, _, &[bool], &[f64]) = unsafe {
                    (
                        SharedSlice::new(&mut (*pp).pos),
                        SharedSlice::new(&mut (*pp).vel),
                        SharedSlice::new(&mut (*pp).omega),
                        &(*pp).held,
                        &(*pp).mass,
                    )
                };
                let ctx = TeamCtx {
                    particles: ParticlesPtr(pp),
                    pos,
                    vel,
                    omega,
                    held,
                    mass,
                    x0: SharedSlice::new(&mut self.x0),
                    v0: SharedSlice::new(&mut self.v0),
                    w0: SharedSlice::new(&mut self.w0),
                    f0: SharedSlice::new(&mut self.f0),
                    t0: SharedSlice::new(&mut self.t0),
                    ext0: SharedSlice::new(&mut self.ext0),
                    force: SharedSlice::new(&mut self.force),
                    torque: SharedSlice::new(&mut self.torque),
                    ext_f: SharedSlice::new(&mut self.ext_f),
                    ext_t: SharedSlice::new(&mut self.ext_t),
                    ext_impulse: SharedSlice::new(&mut self.ext_impulse),
                    relax_dv: SharedSlice::new(&mut self.relax_dv),
                    relaxes: ext.relaxes(),
                    ext_held: SharedSlice::new(&mut self.ext_held),
                    every: self.external_force_every,
                    pair_out: SharedSlice::new(&mut self.pair_out),
                    bonded: SharedSlice::new(&mut self.bonded),
                    scratch: SharedSlice::new(&mut scratch),
                    slots1: SharedSlice::new(&mut slots1),
                    slots2: SharedSlice::new(&mut slots2),
                    list: &self.list,
                    law: self.law,
                    domain: self.domain,
                    mono: self.mono_geometry,
                    mono_kernel: self.mono_kernel,
                    inv_mass: &self.inv_mass,
                    inv_inertia: &self.inv_inertia,
                    ext,
                    bound_fixed,
                    advection,
                    dt_outer,
                    torques_written: LeaderCell(std::cell::Cell::new(true)),
                };
                team::run(threads, |team| ctx.member(team, at))?
            };
            match exit {
                TeamExit::Done(p) => {
                    at = p;
                    break;
                }
                TeamExit::Rebuild(p) => {
                    at = p;
                    self.rebuild(particles);
                }
            }
        }
        report.substeps = at.substeps;
        report.dt_min = at.dt_min;
        report.dt_max = at.dt_max;
        Ok(())
    }
}

/// What a team member found in its particles after a stage update (combined over the team
/// after the barrier that follows).
#[derive(Clone, Copy, Debug)]
struct Slot {
    /// First particle with a non-finite external force (usize::MAX: none).
    bad_ext: usize,
    /// First particle with a non-finite state (usize::MAX: none).
    bad_state: usize,
    /// Some particle moved more than half the skin.
    moved: bool,
    /// Largest |v|^2 of the free particles.
    v2: f64,
}

impl Slot {
    const CLEAR: Slot = Slot {
        bad_ext: usize::MAX,
        bad_state: usize::MAX,
        moved: false,
        v2: 0.0,
    };

    fn combine(slots: &[Slot]) -> Slot {
        slots.iter().fold(Slot::CLEAR, |a, b| Slot {
            bad_ext: a.bad_ext.min(b.bad_ext),
            bad_state: a.bad_state.min(b.bad_state),
            moved: a.moved | b.moved,
            v2: a.v2.max(b.v2),
        })
    }
}

/// Where a team (re)starts an advance.
#[derive(Clone, Copy, Debug)]
enum Resume {
    /// A new sub-step at the time reached.
    Start,
    /// Stage 2 of the sub-step of length `dt` begun at the time reached (the stage-1 buffers
    /// and the S1 state are in place); `last`: it ends the advance.
    Stage2 { dt: f64, last: bool },
}

/// Where an advance stands: time reached within it and sub-step counts.
#[derive(Clone, Copy, Debug)]
struct Progress {
    t: f64,
    substeps: u64,
    dt_min: f64,
    dt_max: f64,
    resume: Resume,
    /// The largest |v|^2 of the free particles now, if known.
    v2: Option<f64>,
    /// The multi-rate group the sub-step is in.
    group: Group,
    /// The last sub-step's (sub-steps left, length), for [`substep_length`].
    prev: Option<(f64, f64)>,
}

/// Why a team stopped.
enum TeamExit {
    /// The advance is complete.
    Done(Progress),
    /// The neighbour list must be rebuilt (by the caller, alone) before going on.
    Rebuild(Progress),
}

/// A raw pointer to the caller's particle set, shared by the team: members read it through
/// short-lived shared references in read phases and write their own particles' state through
/// [`SharedSlice`]s in write phases, the phases separated by barriers.
struct ParticlesPtr(*const ParticleSet);
// SAFETY: see the type's docs; the pointee outlives the team (borrowed by `advance_team`).
unsafe impl Sync for ParticlesPtr {}
unsafe impl Send for ParticlesPtr {}

/// What the members of a particle team share during one run of [`DemSolver::advance_team`].
struct TeamCtx<'a> {
    particles: ParticlesPtr,
    pos: SharedSlice<'a, [f64; 3]>,
    vel: SharedSlice<'a, [f64; 3]>,
    omega: SharedSlice<'a, [f64; 3]>,
    held: &'a [bool],
    /// The particles' masses (never written during a run).
    mass: &'a [f64],
    x0: SharedSlice<'a, [f64; 3]>,
    v0: SharedSlice<'a, [f64; 3]>,
    w0: SharedSlice<'a, [f64; 3]>,
    f0: SharedSlice<'a, [f64; 3]>,
    t0: SharedSlice<'a, [f64; 3]>,
    ext0: SharedSlice<'a, [f64; 3]>,
    force: SharedSlice<'a, [f64; 3]>,
    torque: SharedSlice<'a, [f64; 3]>,
    ext_f: SharedSlice<'a, [f64; 3]>,
    ext_t: SharedSlice<'a, [f64; 3]>,
    ext_impulse: SharedSlice<'a, [f64; 3]>,
    /// The external force's relaxation increments ([`ExternalForce::relax`]).
    relax_dv: SharedSlice<'a, [f64; 3]>,
    /// Whether the external force relaxes after each sub-step (group).
    relaxes: bool,
    /// The external force kept for a group of sub-steps, and the group's size
    /// ([`DemSolver::set_external_force_every`]).
    ext_held: SharedSlice<'a, [f64; 3]>,
    every: u32,
    pair_out: SharedSlice<'a, PairOutput>,
    bonded: SharedSlice<'a, bool>,
    scratch: SharedSlice<'a, f64>,
    slots1: SharedSlice<'a, Slot>,
    slots2: SharedSlice<'a, Slot>,
    list: &'a PairList,
    law: PairLaw,
    domain: Domain,
    mono: Option<PairGeometry>,
    mono_kernel: Option<MonoKernel>,
    inv_mass: &'a [f64],
    inv_inertia: &'a [f64],
    ext: &'a dyn ExternalForce,
    /// The step bound without the advection limit, and what the advection limit needs.
    bound_fixed: f64,
    advection: f64,
    dt_outer: f64,
    /// Whether the external torques hold values from the leader's last call (only the leader
    /// reads or writes it).
    torques_written: LeaderCell,
}

/// A flag only the team's leader uses.
struct LeaderCell(std::cell::Cell<bool>);
// SAFETY: only the leader (one thread) ever reaches it.
unsafe impl Sync for LeaderCell {}

impl LeaderCell {
    fn get(&self) -> bool {
        self.0.get()
    }
    fn set(&self, v: bool) {
        self.0.set(v)
    }
}

impl TeamCtx<'_> {
    fn read_particles(&self) -> &ParticleSet {
        // SAFETY: called only in read phases (see `ParticlesPtr`).
        unsafe { &*self.particles.0 }
    }

    /// One member's whole run: sub-steps from `at` until the advance ends, a rebuild is
    /// needed or a non-finite value stops it (every member sees the same and leaves together).
    fn member(&self, team: &Team, at: Progress) -> Result<TeamExit, DemError> {
        let n = self.held.len();
        // The member's block of the pair kernel, made once per team run (not per stage).
        let mut blk = Box::<PairBlock>::default();
        let mine = team.range(n);
        let mut at = at;
        loop {
            let (dt, last) = match at.resume {
                Resume::Stage2 { dt, last } => (dt, last),
                Resume::Start => {
                    let (dt, n_left, moved) = self.stage1(team, &mine, &mut blk, &at)?;
                    let last = n_left <= 1.0;
                    at.prev = Some((n_left, dt));
                    if moved {
                        return Ok(TeamExit::Rebuild(Progress {
                            resume: Resume::Stage2 { dt, last },
                            v2: None,
                            ..at
                        }));
                    }
                    (dt, last)
                }
            };
            let s = self.stage2(team, &mine, &mut blk, dt, &at)?;
            at.substeps += 1;
            at.dt_min = at.dt_min.min(dt);
            at.dt_max = at.dt_max.max(dt);
            at.resume = Resume::Start;
            at.v2 = Some(s.v2);
            at.group.count(self.every, last);
            if self.relaxes {
                self.relax(team, &mine, dt);
                // the velocities changed: the next bound takes the team's |v|^2 afresh
                at.v2 = None;
            }
            if last {
                return Ok(TeamExit::Done(at));
            }
            at.t += dt;
            if s.moved {
                return Ok(TeamExit::Rebuild(at));
            }
        }
    }

    /// Stage 1 of a new sub-step: its length from the step bound (the team's largest |v|^2),
    /// S0 saved, forces at S0 into f0, t0, ext0 and the predictor S1 ([`heun::predict`]) of the
    /// member's particles. Returns dt, the sub-steps left counting this one ([`substep_length`];
    /// 1: it ends the advance), and whether a particle moved too far for the neighbour list.
    fn stage1(
        &self,
        team: &Team,
        mine: &std::ops::Range<usize>,
        blk: &mut PairBlock,
        at: &Progress,
    ) -> Result<(f64, f64, bool), DemError> {
        // The bound from the team's largest |v|^2 (a max: the same bits whatever
        // the split), carried from the last sub-step's end when there was one.
        let v2 = match at.v2 {
            Some(v2) => v2,
            None => self.team_v2(team, mine),
        };
        let bound = bound_from(self.bound_fixed, self.advection, v2);
        let (dt, n_left) = substep_length(self.dt_outer - at.t, bound, at.prev);
        // Stage 1 at S0; its outputs go to f0, t0, ext0.
        // SAFETY: own range.
        unsafe {
            self.x0
                .part_mut(mine.clone())
                .copy_from_slice(&self.pos.all()[mine.clone()]);
            self.v0
                .part_mut(mine.clone())
                .copy_from_slice(&self.vel.all()[mine.clone()]);
            self.w0
                .part_mut(mine.clone())
                .copy_from_slice(&self.omega.all()[mine.clone()]);
        }
        let held = at.group.holds(self.every);
        let bad_ext = self.evaluate(team, mine, blk, held, &self.f0, &self.t0, &self.ext0);
        let mut slot = Slot {
            bad_ext,
            ..Slot::CLEAR
        };
        // SAFETY: own range of the state and of the stage buffers.
        unsafe {
            let x = self.pos.part_mut(mine.clone());
            let v = self.vel.part_mut(mine.clone());
            let w = self.omega.part_mut(mine.clone());
            let (x0, v0, w0) = (self.x0.all(), self.v0.all(), self.w0.all());
            let (f0, t0) = (self.f0.all(), self.t0.all());
            for (k, p) in mine.clone().enumerate() {
                if self.held[p] {
                    continue;
                }
                let s0 = heun::Start {
                    x0: &x0[p],
                    v0: &v0[p],
                    w0: &w0[p],
                    f0: &f0[p],
                    t0: &t0[p],
                    inv_mass: self.inv_mass[p],
                    inv_inertia: self.inv_inertia[p],
                };
                heun::predict(&s0, dt, &mut x[k], &mut v[k], &mut w[k]);
            }
            slot.moved = self.list.moved_too_far(x, mine.start);
            self.slots1.part_mut(team.index()..team.index() + 1)[0] = slot;
        }
        team.barrier();
        let s = Slot::combine(unsafe { self.slots1.all() });
        if s.bad_ext != usize::MAX {
            return Err(DemError::NonFinite {
                quantity: "external force",
                particle: s.bad_ext,
                substep: at.substeps,
                time: at.t,
            });
        }
        Ok((dt, n_left, s.moved))
    }

    /// Stage 2: forces at S1 into force, torque, ext_f, the impulse and the corrector
    /// ([`heun::correct`]) of the member's particles; returns what the team found (combined).
    fn stage2(
        &self,
        team: &Team,
        mine: &std::ops::Range<usize>,
        blk: &mut PairBlock,
        dt: f64,
        at: &Progress,
    ) -> Result<Slot, DemError> {
        // Stage 2 at S1; outputs to force, torque, ext_f; then the step's end state.
        // the group's kept force (if any) at stage 2
        let held = at.group.holds(self.every).map(|_| true);
        let bad_ext = self.evaluate(
            team,
            mine,
            blk,
            held,
            &self.force,
            &self.torque,
            &self.ext_f,
        );
        let mut slot = Slot {
            bad_ext,
            ..Slot::CLEAR
        };
        let h = 0.5 * dt;
        // SAFETY: own range of the state, the impulse and the stage buffers.
        unsafe {
            let imp = self.ext_impulse.part_mut(mine.clone());
            let (e0, e1) = (self.ext0.all(), self.ext_f.all());
            for (k, p) in mine.clone().enumerate() {
                heun::add_impulse(&mut imp[k], &e0[p], &e1[p], h);
            }
            let x = self.pos.part_mut(mine.clone());
            let v = self.vel.part_mut(mine.clone());
            let w = self.omega.part_mut(mine.clone());
            let (x0, v0, w0) = (self.x0.all(), self.v0.all(), self.w0.all());
            let (f0, t0) = (self.f0.all(), self.t0.all());
            let (f1, t1) = (self.force.all(), self.torque.all());
            for (k, p) in mine.clone().enumerate() {
                if self.held[p] {
                    continue;
                }
                let s0 = heun::Start {
                    x0: &x0[p],
                    v0: &v0[p],
                    w0: &w0[p],
                    f0: &f0[p],
                    t0: &t0[p],
                    inv_mass: self.inv_mass[p],
                    inv_inertia: self.inv_inertia[p],
                };
                let sum = heun::correct(&s0, &f1[p], &t1[p], h, &mut x[k], &mut v[k], &mut w[k]);
                if !sum.is_finite() && slot.bad_state == usize::MAX {
                    slot.bad_state = p;
                }
                let vk = v[k];
                slot.v2 = slot.v2.max(vk[0] * vk[0] + vk[1] * vk[1] + vk[2] * vk[2]);
            }
            slot.moved = self.list.moved_too_far(x, mine.start);
            self.slots2.part_mut(team.index()..team.index() + 1)[0] = slot;
        }
        team.barrier();
        let s = Slot::combine(unsafe { self.slots2.all() });
        if s.bad_ext != usize::MAX {
            return Err(DemError::NonFinite {
                quantity: "external force",
                particle: s.bad_ext,
                substep: at.substeps,
                time: at.t + dt,
            });
        }
        if s.bad_state != usize::MAX {
            return Err(DemError::NonFinite {
                quantity: "position, velocity or angular velocity",
                particle: s.bad_state,
                substep: at.substeps,
                time: at.t + dt,
            });
        }
        Ok(s)
    }

    /// The external force's relaxation after the corrector ([`heun::relax`]): its increments
    /// split over the team, a barrier (all reads of the velocities done), then each member's
    /// particles.
    fn relax(&self, team: &Team, mine: &std::ops::Range<usize>, dt: f64) {
        let ps = self.read_particles();
        self.ext
            .relax_team(ps, dt, &self.relax_dv, &self.scratch, team);
        team.barrier();
        // SAFETY: own range of the velocities and impulses; the increments are all written
        // (barrier above) and every read of the velocities is done.
        unsafe {
            let dv = self.relax_dv.all();
            let v = self.vel.part_mut(mine.clone());
            let imp = self.ext_impulse.part_mut(mine.clone());
            for (k, p) in mine.clone().enumerate() {
                if !self.held[p] {
                    heun::relax(&mut v[k], &mut imp[k], &dv[p], self.mass[p]);
                }
            }
        }
    }

    /// The largest |v|^2 of the free particles over the team (every member gets it).
    fn team_v2(&self, team: &Team, mine: &std::ops::Range<usize>) -> f64 {
        // SAFETY: a read phase of the velocities; own slot, read by all after the barrier and
        // not written again before the next barrier.
        unsafe {
            let v = self.vel.all();
            let mut m = 0.0f64;
            for p in mine.clone() {
                if !self.held[p] {
                    let x = v[p];
                    m = m.max(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
                }
            }
            self.slots2.part_mut(team.index()..team.index() + 1)[0] = Slot {
                v2: m,
                ..Slot::CLEAR
            };
        }
        team.barrier();
        let v2 = Slot::combine(unsafe { self.slots2.all() }).v2;
        team.barrier();
        v2
    }

    /// Forces and torques of the stage state into (`f_out`, `t_out`) for this member's
    /// particles, the external force into `e_out`; returns the first of its particles with a
    /// non-finite external force (usize::MAX: none). Ends after a barrier that follows all
    /// reads of the state, so the caller may then write its own particles.
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        team: &Team,
        mine: &std::ops::Range<usize>,
        blk: &mut PairBlock,
        held: Option<bool>,
        f_out: &SharedSlice<[f64; 3]>,
        t_out: &SharedSlice<[f64; 3]>,
        e_out: &SharedSlice<[f64; 3]>,
    ) -> usize {
        let ps = self.read_particles();
        if held == Some(true) {
            // SAFETY: own range of the stage's external force; the kept force is written only
            // at a group's first stage, never while it is read.
            unsafe {
                e_out
                    .part_mut(mine.clone())
                    .copy_from_slice(&self.ext_held.all()[mine.clone()]);
            }
        } else {
            self.ext.forces_team(ps, e_out, &self.scratch, team);
        }
        if team.is_leader() {
            // SAFETY: only the leader writes the external torques (read after the barrier).
            let t = unsafe { self.ext_t.part_mut(0..self.ext_t.len()) };
            // Zero when the last call wrote torques (the team starts with zeros). Without a
            // torque they stay zero, which the gather adds exactly as the serial path starts
            // its sum from zero.
            if self.torques_written.get() {
                t.fill([0.0; 3]);
            }
            self.torques_written.set(self.ext.torques(ps, t));
        }
        let pk = PairKernel::new(self.law, self.domain, self.mono, ps);
        let pairs = &self.list.pairs;
        match &self.mono_kernel {
            Some(mk) => {
                let blocks = team.range(pairs.len().div_ceil(BLOCK));
                let r =
                    (blocks.start * BLOCK).min(pairs.len())..(blocks.end * BLOCK).min(pairs.len());
                // SAFETY: own range of the pair outputs.
                let out = unsafe { self.pair_out.part_mut(r.clone()) };
                for (pc, oc) in pairs[r].chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
                    pk.block(blk, mk, pc);
                    for (l, o) in oc.iter_mut().enumerate() {
                        *o = blk.output(l);
                    }
                }
            }
            None => {
                let r = team.range(pairs.len());
                let history = self.law.cohesion.has_history();
                // SAFETY: own range of the pair outputs and contact states.
                let out = unsafe { self.pair_out.part_mut(r.clone()) };
                let mut unused = false;
                let bonded = if history {
                    Some(unsafe { self.bonded.part_mut(r.clone()) })
                } else {
                    None
                };
                match bonded {
                    Some(b) => {
                        for ((p, o), bk) in pairs[r].iter().zip(out).zip(b) {
                            *o = pk.scalar(p, bk);
                        }
                    }
                    None => {
                        for (p, o) in pairs[r].iter().zip(out) {
                            *o = pk.scalar(p, &mut unused);
                        }
                    }
                }
            }
        }
        team.barrier();
        let mut bad = usize::MAX;
        // SAFETY: all pair outputs and external forces are written (barrier above); own range
        // of the stage outputs.
        unsafe {
            let (po, ef, et) = (self.pair_out.all(), e_out.all(), self.ext_t.all());
            let f = f_out.part_mut(mine.clone());
            let t = t_out.part_mut(mine.clone());
            for (k, p) in mine.clone().enumerate() {
                if bad == usize::MAX && !ef[p].iter().all(|c| c.is_finite()) {
                    bad = p;
                }
                (f[k], t[k]) =
                    gather_particle(self.list, po, p, ef[p], et[p], 0.5 * ps.diameter[p]);
            }
            if held == Some(false) {
                // a group's first stage: keep the force for the group
                self.ext_held
                    .part_mut(mine.clone())
                    .copy_from_slice(&ef[mine.clone()]);
            }
        }
        bad
    }
}
