//! The local momentum balance of the two-way drag inside one fluid step.
//!
//! Within a fluid step the fluid velocity is frozen while the particles are sub-stepped, but in
//! a dense region the fluid cannot be: with Lambda = rho_p (1 - alpha) / (rho alpha) up to ~1000,
//! the fluid's share of the particles' momentum change is Lambda times larger than its own. The
//! fluid velocity a particle sees is therefore advanced with the particles by local momentum
//! conservation of the two phases at each face point k:
//!
//! ```text
//! u_k(t) = u_k(t^n) - Lambda_k (vbar_k(t) - vbar_k(t^n))
//! ```
//!
//! with vbar_k the mass-weighted mean velocity of the particles in the trilinear stencil of k
//! (their weights frozen at the step's start positions, their velocities those of the current RK
//! stage). The drag on particle i is then (2.20) with that velocity interpolated to it,
//! f_i = gamma_i (u_i(t) - v_i): the mean motion of a dense region relaxes towards the mixture
//! velocity (u + Lambda vbar)/(1 + Lambda) at the coupled rate (1 + Lambda) gamma / m, so the
//! exchange is stable, while the motion of one particle *relative* to its neighbours relaxes at
//! the single-particle rate gamma / m, as in (2.20). (A drag written as gamma (1 + Lambda)
//! (u_mix - v_i) with a frozen u_mix has the same mean mode but also damps every relative motion
//! (1 + Lambda) times too fast, which on a coarse mesh makes an aggregate move as a rigid body and
//! its breakup independent of cohesion.) In dilute regions Lambda -> 0 and the correction vanishes.
//!
//! The same drag splits exactly into the mean mode and the relative motion:
//!
//! ```text
//! f_i = gamma_i sum_k w_ik (1 + Lambda_k) (umix_k - vbar_k)  +  gamma_i (vbar_i - v_i),
//! umix_k = (u_k(t^n) + Lambda_k vbar_k(t^n)) / (1 + Lambda_k),   vbar_i = sum_k w_ik vbar_k
//! ```
//!
//! (umix_k is the point's mixture velocity, constant through the step). The first term is the
//! stiff one; [`PointValue`] gives each of the point values the force needs in either form.

use super::transfer::{Staggering, Stencil};
use crate::dns::dem::ParticleSet;
use rayon::prelude::*;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// Which mass ratio Lambda a balance point's fluid responds with inside a fluid step
/// (`[coupling] balance_lambda`): the within-step response r_k = Lambda_k (vbar_k(t) -
/// vbar_k(t^n)) of the module docs, the mixture velocity and the mean mode's rate (1 + Lambda_k)
/// gbar_k. Where the mean mode relaxes within a step (a packed aggregate's outer layer on the
/// 128^3 grid: (1 + Lambda) gamma dt / m ~ 5), a particle takes about m (u - v) / (1 + Lambda) of
/// impulse per fluid step, so Lambda sets the load the step can carry. The fluid itself always
/// receives minus the particles' impulse through the filter, whatever this reads, so the coupled
/// momentum is conserved either way; the paper's scheme has no such balance (its code's
/// successor, NGA2, holds the fluid frozen over a step).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BalanceLambda {
    /// rho_p (1 - alpha) / (rho alpha) from the filtered alpha on the face (default): the
    /// particle mass the filtered fields give the point, the ratio the fluid's own update sees.
    #[default]
    Filtered,
    /// (sum_i w_ik m_i) / (rho alpha_k dx^3): the particle mass of the point's trilinear
    /// stencil entries over the fluid mass of a cell at the face's filtered alpha, the mass
    /// whose momentum the point's response moves (momentum conserved point by point within
    /// the step). At a packed aggregate's surface about four times the filtered ratio.
    StencilMass,
}

impl BalanceLambda {
    /// Lambda of a point whose filtered ratio is `filtered` and whose stencil entries carry
    /// `mass` (kg), for fluid density `rho`, particle density `rho_p` and cell volume `cell`.
    #[inline]
    pub fn of(self, filtered: f64, mass: f64, rho: f64, rho_p: f64, cell: f64) -> f64 {
        match self {
            BalanceLambda::Filtered => filtered,
            BalanceLambda::StencilMass => {
                // the face's filtered alpha from its ratio: alpha = rho_p / (rho_p + rho Lambda)
                let alpha = rho_p / (rho_p + rho * filtered);
                mass / (rho * alpha * cell)
            }
        }
    }
}

/// No compact point yet for this mesh index.
const UNSET: u32 = u32::MAX;

/// No cached slip factor at this point (a NaN pattern, never the bits of a sub-step).
const NO_STEP: u64 = u64::MAX;

/// Which value of each balance point a force evaluation needs (from the particles' current
/// velocities; vbar_k = sum w m v / sum w m over the point's stencil entries).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointValue {
    /// The fluid's velocity change Lambda_k (vbar_k(t) - vbar_k(t^n)) (the explicit drag).
    Response,
    /// The local mean particle velocity vbar_k(t) (the relative drag).
    MeanVelocity,
    /// The mean mode's slip over a sub-step `dt`, q_k (umix_k - vbar_k(t)) with q_k =
    /// (1 - exp(-gbar_k (1 + Lambda_k) dt)) / gbar_k and gbar_k the point's mass-weighted drag
    /// rate gamma / m of the step's start ([`LocalBalance::set_rates`]): a particle of drag rate
    /// g relaxes by g sum_k w_ik q_k (umix_k - vbar_k), the exact exponential where g = gbar.
    MeanSlip {
        /// The sub-step, s.
        dt: f64,
    },
}

/// The frozen part of the balance for one fluid step: for each velocity component, the compact
/// list of face points that some particle's stencil touches, with their particle mass, Lambda and
/// step-start mean particle velocity, and each particle's stencil into that list.
#[derive(Debug, Default)]
pub struct LocalBalance {
    /// Per component: each particle's eight compact point indices.
    idx: [Vec<[u32; 8]>; 3],
    /// Per component: each particle's eight trilinear weights.
    w: [Vec<[f64; 8]>; 3],
    /// Per component and compact point: sum of w m (kg).
    mass: [Vec<f64>; 3],
    /// Per component and compact point: Lambda on the face.
    lambda: [Vec<f64>; 3],
    /// Per component and compact point: vbar at the step's start (m/s).
    vbar0: [Vec<f64>; 3],
    /// Per component and compact point: the mixture velocity (u + Lambda vbar0) / (1 + Lambda)
    /// of the step's start (m/s).
    umix: [Vec<f64>; 3],
    /// Per component and compact point: the mass-weighted drag rate gamma / m of the step's
    /// start (1/s; [`LocalBalance::set_rates`]).
    rate: [Vec<f64>; 3],
    /// Per component and compact point: the sub-step (its bits) whose mean-mode factor q_k
    /// ([`PointValue::MeanSlip`]) `slip_factor` holds, [`NO_STEP`] for none. Consecutive
    /// sub-steps of a fluid step often have the same bits, and the factor's exp_m1 is most of
    /// a point's cost; atomics so that the team's members, each on its own points between two
    /// barriers, update it through a shared reference.
    slip_step: [Vec<AtomicU64>; 3],
    /// See `slip_step`: the factor's bits.
    slip_factor: [Vec<AtomicU64>; 3],
    /// Per component: mesh index -> compact index (UNSET elsewhere); reset after each build.
    map: [Vec<u32>; 3],
    /// Per component: the mesh index of each compact point (to reset `map`).
    cells: [Vec<usize>; 3],
    /// First global point of each component (points numbered component by component) and the
    /// total: `offset[3]` points in all.
    offset: [usize; 4],
    /// For global point g, `contrib[contrib_start[g]..contrib_start[g + 1]]` are the (particle,
    /// corner) stencil entries that touch it, in particle order: its momentum is summed over
    /// them in that fixed order, so any split of the points over threads gives the same bits.
    contrib_start: Vec<u32>,
    /// See `contrib_start`: particle index and trilinear weight.
    contrib: Vec<(u32, f64)>,
    /// Reused buffers of [`LocalBalance::with_fluid_response`] (point momenta, per-particle
    /// response): it runs at every RK stage, and fresh buffers of this size would be mapped and
    /// zeroed by the allocator each time.
    scratch: Mutex<(Vec<f64>, Vec<[f64; 3]>)>,
}

/// One component's share of [`LocalBalance`], borrowed for its build.
struct ComponentPoints<'a> {
    map: &'a mut Vec<u32>,
    cells: &'a mut Vec<usize>,
    mass: &'a mut Vec<f64>,
    vbar0: &'a mut Vec<f64>,
    umix: &'a mut Vec<f64>,
    lambda: &'a mut Vec<f64>,
    idx: &'a mut Vec<[u32; 8]>,
    w: &'a mut Vec<[f64; 8]>,
}

impl ComponentPoints<'_> {
    /// The compact points of component `c` (staggering `stag`) that the particles' stencils
    /// touch, in the order the particles first touch them, with their mass, step-start mean
    /// velocity, Lambda and mixture velocity.
    #[allow(clippy::too_many_arguments)]
    fn build(
        &mut self,
        c: usize,
        stag: Staggering,
        n: usize,
        dx: f64,
        particles: &ParticleSet,
        lambda: &impl Fn(usize, usize, f64) -> f64,
        u: &impl Fn(usize, usize) -> f64,
    ) {
        let np = particles.len();
        let map = &mut *self.map;
        if map.len() != n * n * n {
            *map = vec![UNSET; n * n * n];
        }
        for &k in self.cells.iter() {
            map[k] = UNSET;
        }
        self.cells.clear();
        self.mass.clear();
        self.vbar0.clear();
        self.umix.clear();
        self.lambda.clear();
        self.idx.resize(np, [0; 8]);
        self.w.resize(np, [0.0; 8]);
        for i in 0..np {
            let s = Stencil::new(n, dx, stag, particles.pos[i]);
            let m = particles.mass[i];
            let v = particles.vel[i][c];
            for corner in 0..8 {
                let k = s.idx[corner];
                if map[k] == UNSET {
                    map[k] = self.cells.len() as u32;
                    self.cells.push(k);
                    self.mass.push(0.0);
                    self.vbar0.push(0.0);
                    self.lambda.push(0.0);
                }
                let p = map[k] as usize;
                self.idx[i][corner] = p as u32;
                self.w[i][corner] = s.w[corner];
                self.mass[p] += s.w[corner] * m;
                self.vbar0[p] += s.w[corner] * m * v;
            }
        }
        for (mom, &m) in self.vbar0.iter_mut().zip(self.mass.iter()) {
            *mom = if m > 0.0 { *mom / m } else { 0.0 };
        }
        // Lambda once the point's stencil mass is known
        for ((l, &k), &m) in self
            .lambda
            .iter_mut()
            .zip(self.cells.iter())
            .zip(self.mass.iter())
        {
            *l = lambda(c, k, m);
        }
        let (cells, lam, vb) = (&*self.cells, &*self.lambda, &*self.vbar0);
        self.umix.extend(
            cells
                .iter()
                .zip(lam.iter().zip(vb))
                .map(|(&k, (&l, &v))| (u(c, k) + l * v) / (1.0 + l)),
        );
    }
}

impl LocalBalance {
    /// Builds the balance for the particles' current state on an `n`^3 mesh of spacing `dx`;
    /// `lambda(c, k, m)` gives Lambda on face k of component c whose stencil entries carry the
    /// particle mass m ([`BalanceLambda::of`]), `u(c, k)` the frozen fluid velocity there (for
    /// the mixture velocity of the mean mode).
    pub fn build(
        &mut self,
        n: usize,
        dx: f64,
        particles: &ParticleSet,
        lambda: impl Fn(usize, usize, f64) -> f64 + Sync,
        u: impl Fn(usize, usize) -> f64 + Sync,
    ) {
        // New points: no cached slip factor until the rates are set.
        for step in &mut self.slip_step {
            step.clear();
        }
        // The three components are independent (own maps and point lists): built in parallel,
        // each in particle order, so the bits do not depend on the threads.
        let mut parts: Vec<ComponentPoints> = self
            .map
            .iter_mut()
            .zip(&mut self.cells)
            .zip(&mut self.mass)
            .zip(&mut self.vbar0)
            .zip(&mut self.umix)
            .zip(&mut self.lambda)
            .zip(&mut self.idx)
            .zip(&mut self.w)
            .map(
                |(((((((map, cells), mass), vbar0), umix), lambda), idx), w)| ComponentPoints {
                    map,
                    cells,
                    mass,
                    vbar0,
                    umix,
                    lambda,
                    idx,
                    w,
                },
            )
            .collect();
        parts
            .par_iter_mut()
            .zip(Staggering::FACES)
            .enumerate()
            .for_each(|(c, (part, stag))| {
                part.build(c, stag, n, dx, particles, &lambda, &u);
            });
        // The contributions of each point, in particle order (a counting sort). Every particle
        // puts eight entries into each component, so component c's entries start at 8 c N_p
        // and the three sorts run on their own threads with the bits of one serial sort.
        for c in 0..3 {
            self.offset[c + 1] = self.offset[c] + self.mass[c].len();
        }
        let total = self.offset[3];
        let per = 8 * self.idx[0].len();
        self.contrib_start.clear();
        self.contrib_start.resize(total + 1, 0);
        self.contrib.clear();
        self.contrib.resize(3 * per, (0, 0.0));
        self.contrib_start[total] = (3 * per) as u32;
        let (s0, rest) = self.contrib_start[..total].split_at_mut(self.offset[1]);
        let (s1, s2) = rest.split_at_mut(self.offset[2] - self.offset[1]);
        let (idx, w) = (&self.idx, &self.w);
        [s0, s1, s2]
            .into_par_iter()
            .zip(self.contrib.par_chunks_mut(per.max(1)))
            .enumerate()
            .for_each(|(c, (starts, entries))| {
                let base = c * per;
                for stencil in &idx[c] {
                    for &p in stencil {
                        starts[p as usize] += 1;
                    }
                }
                let mut run = base as u32;
                for s in starts.iter_mut() {
                    let count = *s;
                    *s = run;
                    run += count;
                }
                let mut fill: Vec<u32> = starts.to_vec();
                for (i, (stencil, wi)) in idx[c].iter().zip(&w[c]).enumerate() {
                    for (&p, &wk) in stencil.iter().zip(wi) {
                        let f = &mut fill[p as usize];
                        entries[*f as usize - base] = (i as u32, wk);
                        *f += 1;
                    }
                }
            });
    }

    /// Number of compact points of all three components (the length of the momentum buffer of
    /// [`Self::moments_into`]).
    pub fn points(&self) -> usize {
        self.offset[3]
    }

    /// For the global points `first..first + out.len()`: Lambda_k (vbar_k(t) - vbar_k(t^n)) at
    /// the particles' current velocities, vbar_k summed over the point's stencil entries in
    /// particle order (the same bits however the points are split).
    pub fn moments_into(&self, particles: &ParticleSet, first: usize, out: &mut [f64]) {
        self.values_into(particles, PointValue::Response, first, out)
    }

    /// [`Self::moments_into`] for any [`PointValue`].
    pub fn values_into(
        &self,
        particles: &ParticleSet,
        kind: PointValue,
        first: usize,
        out: &mut [f64],
    ) {
        let mut c = 0;
        for (k, o) in out.iter_mut().enumerate() {
            let g = first + k;
            while g >= self.offset[c + 1] {
                c += 1;
            }
            let mut mom = 0.0;
            let entries =
                &self.contrib[self.contrib_start[g] as usize..self.contrib_start[g + 1] as usize];
            for &(i, w) in entries {
                let i = i as usize;
                mom += w * (particles.mass[i] * particles.vel[i][c]);
            }
            *o = mom;
        }
        // the momenta into values, component by component
        let end = first + out.len();
        for c in 0..3 {
            let (a, b) = (first.max(self.offset[c]), end.min(self.offset[c + 1]));
            if a < b {
                self.values_of(kind, c, a - self.offset[c], &mut out[a - first..b - first]);
            }
        }
    }

    /// The [`PointValue`] `kind` at the compact points `p0..` of component `c` from their summed
    /// momenta sum w m v in `values`, in place: one loop per kind (the divisions of the
    /// velocity kinds vectorise), each value the arithmetic of one point alone.
    fn values_of(&self, kind: PointValue, c: usize, p0: usize, values: &mut [f64]) {
        let r = p0..p0 + values.len();
        let mass = &self.mass[c][r.clone()];
        match kind {
            PointValue::Response => {
                let (lam, vb) = (&self.lambda[c][r.clone()], &self.vbar0[c][r]);
                for (((x, &m), &l), &v0) in values.iter_mut().zip(mass).zip(lam).zip(vb) {
                    *x = if m > 0.0 { l * (*x / m - v0) } else { 0.0 };
                }
            }
            PointValue::MeanVelocity => {
                for (x, &m) in values.iter_mut().zip(mass) {
                    *x = if m > 0.0 { *x / m } else { 0.0 };
                }
            }
            PointValue::MeanSlip { dt } => {
                for (k, (x, &m)) in values.iter_mut().zip(mass).enumerate() {
                    *x = if m > 0.0 {
                        self.slip_factor_at(c, p0 + k, dt) * (self.umix[c][p0 + k] - *x / m)
                    } else {
                        0.0
                    };
                }
            }
        }
    }

    /// q_k of [`PointValue::MeanSlip`] at compact point `p` of component `c` for the sub-step
    /// `dt`, from the point's cache when it holds this sub-step's.
    #[inline]
    fn slip_factor_at(&self, c: usize, p: usize, dt: f64) -> f64 {
        let key = dt.to_bits();
        let cache = self.slip_step[c].get(p).zip(self.slip_factor[c].get(p));
        if let Some((step, factor)) = cache
            && step.load(Relaxed) == key
        {
            return f64::from_bits(factor.load(Relaxed));
        }
        let (g, l) = (self.rate[c][p], 1.0 + self.lambda[c][p]);
        let q = if g > 0.0 {
            -(-g * l * dt).exp_m1() / g
        } else {
            l * dt
        };
        if let Some((step, factor)) = cache {
            factor.store(q.to_bits(), Relaxed);
            step.store(key, Relaxed);
        }
        q
    }

    /// The fluid's velocity change at particle `i` from the point values `moments` of
    /// [`Self::moments_into`] (all points).
    #[inline]
    pub fn response_of(&self, i: usize, moments: &[f64]) -> [f64; 3] {
        std::array::from_fn(|c| {
            let (idx, w) = (&self.idx[c][i], &self.w[c][i]);
            let base = &moments[self.offset[c]..self.offset[c + 1]];
            let mut s = 0.0;
            for corner in 0..8 {
                s += w[corner] * base[idx[corner] as usize];
            }
            s
        })
    }

    /// Sets each point's mass-weighted drag rate gbar_k = sum w gamma / sum w m from the
    /// particles' rates `rate` = gamma / m (1/s) of the step's start (for
    /// [`PointValue::MeanSlip`]; summed in particle order).
    pub fn set_rates(&mut self, particles: &ParticleSet, rate: &[f64]) {
        // Each component on its own thread, in particle order within it; the cached slip
        // factors belong to the old rates.
        let (idx, w, mass) = (&self.idx, &self.w, &self.mass);
        self.rate
            .par_iter_mut()
            .zip(self.slip_step.par_iter_mut())
            .zip(self.slip_factor.par_iter_mut())
            .enumerate()
            .for_each(|(c, ((g, step), factor))| {
                let points = mass[c].len();
                step.clear();
                step.resize_with(points, || AtomicU64::new(NO_STEP));
                factor.resize_with(points, || AtomicU64::new(0));
                g.clear();
                g.resize(mass[c].len(), 0.0);
                for (i, (idx, w)) in idx[c].iter().zip(&w[c]).enumerate() {
                    let q = particles.mass[i] * rate[i];
                    for corner in 0..8 {
                        g[idx[corner] as usize] += w[corner] * q;
                    }
                }
                for (g, &m) in g.iter_mut().zip(&mass[c]) {
                    *g = if m > 0.0 { *g / m } else { 0.0 };
                }
            });
    }

    /// Number of particles the balance was built for.
    pub fn len(&self) -> usize {
        self.idx[0].len()
    }

    /// Whether it was built for no particle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Calls `f` with the change of the fluid velocity at each particle since the step's start,
    /// sum_k w_ik Lambda_k (vbar_k(t) - vbar_k(t^n)), for the particles' current velocities
    /// (summed in particle order, so the result does not depend on the number of threads),
    /// computed into the balance's own reused buffers.
    pub fn with_fluid_response<R>(
        &self,
        particles: &ParticleSet,
        f: impl FnOnce(&[[f64; 3]]) -> R,
    ) -> R {
        self.with_values(particles, PointValue::Response, f)
    }

    /// [`Self::with_fluid_response`] for any [`PointValue`]: `f` gets sum_k w_ik value_k at
    /// each particle.
    pub fn with_values<R>(
        &self,
        particles: &ParticleSet,
        kind: PointValue,
        f: impl FnOnce(&[[f64; 3]]) -> R,
    ) -> R {
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let (mom, out) = &mut *guard;
        self.response_into(particles, kind, mom, out);
        f(out)
    }

    /// The form for a caller outside the team: each particle's momentum is scattered to its
    /// stencil points in particle order, which adds into every point in the order of its
    /// contribution list, so the point values are those of [`Self::moments_into`] bit for bit
    /// (a scatter reads each particle once, cheaper than the per-point gather a team needs).
    fn response_into(
        &self,
        particles: &ParticleSet,
        kind: PointValue,
        mom: &mut Vec<f64>,
        out: &mut Vec<[f64; 3]>,
    ) {
        mom.clear();
        mom.resize(self.points(), 0.0);
        // The components are independent: each scatters in particle order on its own thread,
        // then each particle gathers on its own, so the bits do not depend on the threads.
        let (m0, rest) = mom.split_at_mut(self.offset[1]);
        let (m1, m2) = rest.split_at_mut(self.offset[2] - self.offset[1]);
        [m0, m1, m2]
            .into_par_iter()
            .enumerate()
            .for_each(|(c, base)| {
                for (i, (idx, w)) in self.idx[c].iter().zip(&self.w[c]).enumerate() {
                    let q = particles.mass[i] * particles.vel[i][c];
                    for corner in 0..8 {
                        base[idx[corner] as usize] += w[corner] * q;
                    }
                }
                self.values_of(kind, c, 0, base);
            });
        let mom = &*mom;
        (0..particles.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| self.response_of(i, mom))
            .collect_into_vec(out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The stencil-mass ratio is the point's particle mass over the fluid mass of a cell at the
    /// face's filtered alpha (recovered from the filtered ratio), and the build gives every
    /// point that ratio of its own stencil mass; the filtered mode keeps the closure's value.
    #[test]
    fn the_stencil_mass_ratio_is_the_points_particle_mass_over_its_fluid_mass() {
        let (rho, rho_p, cell) = (1.2, 2650.0, 1e-12);
        let alpha = 0.8;
        let filtered = rho_p * (1.0 - alpha) / (rho * alpha);
        let m = 3e-12;
        let l = BalanceLambda::StencilMass.of(filtered, m, rho, rho_p, cell);
        assert_relative_eq!(l, m / (rho * alpha * cell), max_relative = 1e-14);
        assert_eq!(
            BalanceLambda::Filtered.of(filtered, m, rho, rho_p, cell),
            filtered
        );
        // built: each point's Lambda from the mass its stencil entries carry
        let (n, dx) = (8usize, 1e-4);
        let pos = vec![[2.3e-4, 3.6e-4, 4.1e-4], [2.4e-4, 3.5e-4, 4.4e-4]];
        let p = ParticleSet::equal_spheres(pos, 20e-6, rho_p).unwrap();
        let mut b = LocalBalance::default();
        let mode = BalanceLambda::StencilMass;
        b.build(
            n,
            dx,
            &p,
            |_, _, mass| mode.of(filtered, mass, rho, rho_p, dx.powi(3)),
            |_, _| 0.0,
        );
        for c in 0..3 {
            assert!(!b.mass[c].is_empty());
            for (&l, &m) in b.lambda[c].iter().zip(&b.mass[c]) {
                assert_relative_eq!(l, m / (rho * alpha * dx.powi(3)), max_relative = 1e-14);
            }
        }
    }

    fn set(pos: &[[f64; 3]], vel: &[[f64; 3]]) -> ParticleSet {
        let mut s = ParticleSet::default();
        for (x, v) in pos.iter().zip(vel) {
            s.push_sphere(*x, 20e-6, 2650.0);
            *s.vel.last_mut().unwrap() = *v;
        }
        s
    }

    #[test]
    fn response_follows_the_local_mean_not_the_deviations() {
        let (n, dx) = (8, 1e-4);
        let x = [3.3e-4, 3.6e-4, 4.1e-4];
        let far = [6.1e-4, 1.2e-4, 0.4e-4];
        let mut p = set(&[x, x, far], &[[0.1, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0; 3]]);
        let mut b = LocalBalance::default();
        b.build(n, dx, &p, |_, _, _| 50.0, |_, _| 0.0);
        let response = |p: &ParticleSet| b.with_fluid_response(p, |r| r.to_vec());
        let r = response(&p);
        assert!(r.iter().flatten().all(|x| x.abs() < 1e-13), "{r:?}");
        // equal and opposite deviations of two equal particles at one point: the mean is
        // unchanged, so the fluid does not respond
        p.vel[0][0] += 0.05;
        p.vel[1][0] -= 0.05;
        let r = response(&p);
        assert!(r.iter().flatten().all(|x| x.abs() < 1e-13), "{r:?}");
        // a common acceleration: the fluid loses Lambda times the mean gain; the far particle's
        // neighbourhood is untouched
        p.vel[0][0] = 0.15;
        p.vel[1][0] = 0.35;
        let r = response(&p);
        for ri in &r[..2] {
            assert!((ri[0] - 50.0 * 0.05).abs() < 1e-12, "{ri:?}");
            assert_eq!(ri[1], 0.0);
        }
        assert_eq!(r[2], [0.0; 3]);
    }

    /// The mean mode's factor is cached per point for the last sub-step: a repeated sub-step
    /// reads it, another sub-step or new rates recompute it, each with the bits a balance
    /// evaluating it afresh gives.
    #[test]
    fn cached_slip_factors_equal_fresh_ones_and_follow_the_sub_step_and_the_rates() {
        let (n, dx) = (8, 1e-4);
        let pos = [
            [3.3e-4, 3.6e-4, 4.1e-4],
            [3.4e-4, 3.5e-4, 4.0e-4],
            [6.1e-4, 1.2e-4, 0.4e-4],
        ];
        let vel = [[0.1, 0.02, 0.0], [0.3, -0.01, 0.05], [0.0, 0.2, -0.1]];
        let p = set(&pos, &vel);
        let mut q = p.clone();
        q.vel[1][0] += 0.05;
        let lam = |c: usize, k: usize, _: f64| 40.0 + (c + k % 5) as f64;
        let u = |c: usize, k: usize| 0.01 * (k % 3) as f64 - 0.02 * c as f64;
        let fresh = |rates: &[f64], dt: f64| {
            let mut b = LocalBalance::default();
            b.build(n, dx, &p, lam, u);
            b.set_rates(&p, rates);
            b.with_values(&q, PointValue::MeanSlip { dt }, |r| r.to_vec())
        };
        let slip = |b: &LocalBalance, dt: f64| {
            b.with_values(&q, PointValue::MeanSlip { dt }, |r| r.to_vec())
        };
        let (r1, r2) = ([150.0, 90.0, 300.0], [20.0, 45.0, 70.0]);
        let (dt1, dt2) = (3e-7, 2.9e-7);
        let mut b = LocalBalance::default();
        b.build(n, dx, &p, lam, u);
        b.set_rates(&p, &r1);
        let first = slip(&b, dt1);
        assert_eq!(first, fresh(&r1, dt1));
        assert_eq!(slip(&b, dt1), first, "read from the cache");
        assert_eq!(slip(&b, dt2), fresh(&r1, dt2), "another sub-step");
        assert_ne!(slip(&b, dt2), first);
        b.set_rates(&p, &r2);
        assert_eq!(slip(&b, dt2), fresh(&r2, dt2), "new rates");
        // rebuilt without rates: nothing cached is read
        b.build(n, dx, &p, lam, u);
        b.set_rates(&p, &r1);
        assert_eq!(slip(&b, dt2), fresh(&r1, dt2));
    }

    /// A scattered set of a few thousand particles: the balance built and evaluated on one and
    /// on two threads gives the same bits, and its point values agree with the team's gather
    /// ([`LocalBalance::values_into`]) bit for bit.
    #[test]
    fn points_and_responses_do_not_depend_on_the_threads() {
        let (n, dx) = (16, 1e-4);
        let l = n as f64 * dx;
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let np = 3000;
        let pos: Vec<[f64; 3]> = (0..np)
            .map(|_| [next() * l, next() * l, next() * l])
            .collect();
        let vel: Vec<[f64; 3]> = (0..np)
            .map(|_| [next() - 0.5, next() - 0.5, next() - 0.5])
            .collect();
        let p = set(&pos, &vel);
        // the values at velocities other than the build's step-start ones, as in a sub-step
        let mut q = p.clone();
        for v in &mut q.vel {
            v[0] += 0.01 * v[1];
        }
        let rate: Vec<f64> = (0..np).map(|_| 100.0 + 50.0 * next()).collect();
        let build = || {
            let mut b = LocalBalance::default();
            b.build(
                n,
                dx,
                &p,
                |c, k, _| 10.0 + (c + k % 7) as f64,
                |c, k| 0.01 * (k % 5) as f64 - 0.002 * c as f64,
            );
            b.set_rates(&p, &rate);
            b
        };
        let kinds = [
            PointValue::Response,
            PointValue::MeanVelocity,
            PointValue::MeanSlip { dt: 3e-7 },
        ];
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let b = build();
                let per: Vec<Vec<[f64; 3]>> = kinds
                    .iter()
                    .map(|&k| b.with_values(&q, k, |r| r.to_vec()))
                    .collect();
                let mut gathered = vec![0.0; b.points()];
                b.values_into(&q, kinds[2], 0, &mut gathered);
                (per, gathered, b.points())
            })
        };
        let (one, two) = (run(1), run(2));
        assert!(one.2 > 3 * np, "the points of a scattered set: {}", one.2);
        assert_eq!(one, two);
        // the team's per-point gather gives the scatter's point values: interpolated back, the
        // same relaxation
        let b = build();
        let via_gather: Vec<[f64; 3]> = (0..np).map(|i| b.response_of(i, &one.1)).collect();
        assert_eq!(via_gather, one.0[2]);
        // and the values do follow the velocities
        assert_ne!(one.0[1], b.with_values(&p, kinds[1], |r| r.to_vec()));
    }
}
