//! The serial sub-step: each pair's force added to its two particles as it is made, then the
//! per-particle Heun updates of [`super::heun`].

use super::*;

impl DemSolver {
    /// One Heun sub-step of length `dt` on the calling thread (the stages of the module docs),
    /// the external impulse accumulated with the weights that update the velocity.
    /// `held`: None evaluates the external force at both stages; Some(false) at stage 1 only,
    /// keeping it for the group (both stages use it); Some(true) uses the kept one at both
    /// ([`DemSolver::set_external_force_every`]).
    pub(super) fn substep(
        &mut self,
        particles: &mut ParticleSet,
        dt: f64,
        ext: &dyn ExternalForce,
        held: Option<bool>,
        substep: u64,
        time: f64,
    ) -> Result<(), DemError> {
        self.x0.copy_from_slice(&particles.pos);
        self.v0.copy_from_slice(&particles.vel);
        self.w0.copy_from_slice(&particles.omega);
        // Stage 1 at S0; keep its forces (buffer swap, no copy).
        self.evaluate(particles, ext, held == Some(true), substep, time)?;
        if held == Some(false) {
            self.ext_held.copy_from_slice(&self.ext_f);
        }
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
                let s0 = heun::Start {
                    x0,
                    v0,
                    w0,
                    f0,
                    t0,
                    inv_mass: im,
                    inv_inertia: ii,
                };
                heun::predict(&s0, dt, x, v, w);
            }
        }
        // Stage 2 at S1.
        self.evaluate(particles, ext, held.is_some(), substep, time + dt)?;
        let h = 0.5 * dt;
        for ((imp, e0), e1) in self.ext_impulse.iter_mut().zip(&self.ext0).zip(&self.ext_f) {
            heun::add_impulse(imp, e0, e1, h);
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
                let s0 = heun::Start {
                    x0,
                    v0,
                    w0,
                    f0,
                    t0,
                    inv_mass: im,
                    inv_inertia: ii,
                };
                let sum = heun::correct(&s0, f1, t1, h, x, v, w);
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

    /// The external force's relaxation over `dt` (one sub-step, or a group of them) on the
    /// calling thread ([`heun::relax`]); nothing when the force has none.
    pub(super) fn relax(
        &mut self,
        particles: &mut ParticleSet,
        ext: &dyn ExternalForce,
        dt: f64,
        substep: u64,
        time: f64,
    ) -> Result<(), DemError> {
        if !ext.relaxes() {
            return Ok(());
        }
        self.relax_dv.fill([0.0; 3]);
        ext.relax(particles, dt, &mut self.relax_dv);
        let it = particles
            .vel
            .iter_mut()
            .zip(&particles.held)
            .zip(self.ext_impulse.iter_mut().zip(&self.relax_dv))
            .zip(&particles.mass);
        let mut bad = None;
        for (i, (((v, &held), (imp, dv)), &m)) in it.enumerate() {
            if !held {
                heun::relax(v, imp, dv, m);
                if bad.is_none() && !v.iter().all(|c| c.is_finite()) {
                    bad = Some(i);
                }
            }
        }
        if let Some(i) = bad {
            return Err(DemError::NonFinite {
                quantity: "velocity after the external force's relaxation",
                particle: i,
                substep,
                time,
            });
        }
        Ok(())
    }

    /// Forces and torques on every particle for the state `particles` holds now.
    fn evaluate(
        &mut self,
        particles: &ParticleSet,
        ext: &dyn ExternalForce,
        held: bool,
        substep: u64,
        time: f64,
    ) -> Result<(), DemError> {
        if self.list.needs_rebuild(&particles.pos, self.domain) {
            self.rebuild(particles);
        }
        // External forces and torques at this stage state (they start the per-particle sums),
        // or the force kept for the group.
        if held {
            self.ext_f.copy_from_slice(&self.ext_held);
        } else {
            for e in &mut self.ext_f {
                *e = [0.0; 3];
            }
            ext.forces(particles, &mut self.ext_f);
        }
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
        let pk = PairKernel::new(self.law, self.domain, self.mono_geometry, particles);
        let diameter = &particles.diameter[..];
        let ext_f = &self.ext_f;
        let ext_t = &self.ext_t;
        // Each pair's force is added to its two particles as soon as it is made (no pair array,
        // no gather). Every particle's sum still runs over its pairs in list order, starting
        // from the external force, exactly as the team's gather sums it ([`gather_particle`]):
        // the result is bit for bit the team's.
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
        if let Some(mk) = &self.mono_kernel {
            let blk = &mut self.block;
            for pc in self.list.pairs.chunks(BLOCK) {
                pk.block(blk, mk, pc);
                for (l, p) in pc.iter().enumerate() {
                    add(p, &blk.output(l));
                }
            }
        } else {
            let history = pk.law.cohesion.has_history();
            let mut unused = false;
            for (k, p) in self.list.pairs.iter().enumerate() {
                let b = if history {
                    &mut self.bonded[k]
                } else {
                    &mut unused
                };
                add(p, &pk.scalar(p, b));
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
        Ok(())
    }
}
