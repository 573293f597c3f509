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

use super::transfer::{Staggering, Stencil};
use crate::dns::dem::ParticleSet;
use std::sync::Mutex;

/// No compact point yet for this mesh index.
const UNSET: u32 = u32::MAX;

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
    /// Per component: mesh index -> compact index (UNSET elsewhere); reset after each build.
    map: [Vec<u32>; 3],
    /// Per component: the mesh index of each compact point (to reset `map`).
    cells: [Vec<usize>; 3],
    /// Reused buffers of [`LocalBalance::with_fluid_response`] (point momenta, per-particle
    /// response): it runs at every RK stage, and fresh buffers of this size would be mapped and
    /// zeroed by the allocator each time.
    scratch: Mutex<(Vec<f64>, Vec<[f64; 3]>)>,
}

impl LocalBalance {
    /// Builds the balance for the particles' current state on an `n`^3 mesh of spacing `dx`;
    /// `lambda(c, k)` gives Lambda on face k of component c.
    pub fn build(
        &mut self,
        n: usize,
        dx: f64,
        particles: &ParticleSet,
        lambda: impl Fn(usize, usize) -> f64,
    ) {
        let np = particles.len();
        for (c, stag) in Staggering::FACES.into_iter().enumerate() {
            let map = &mut self.map[c];
            if map.len() != n * n * n {
                *map = vec![UNSET; n * n * n];
            }
            for &k in &self.cells[c] {
                map[k] = UNSET;
            }
            self.cells[c].clear();
            self.mass[c].clear();
            self.vbar0[c].clear();
            self.lambda[c].clear();
            self.idx[c].resize(np, [0; 8]);
            self.w[c].resize(np, [0.0; 8]);
            for i in 0..np {
                let s = Stencil::new(n, dx, stag, particles.pos[i]);
                let m = particles.mass[i];
                let v = particles.vel[i][c];
                for corner in 0..8 {
                    let k = s.idx[corner];
                    if map[k] == UNSET {
                        map[k] = self.cells[c].len() as u32;
                        self.cells[c].push(k);
                        self.mass[c].push(0.0);
                        self.vbar0[c].push(0.0);
                        self.lambda[c].push(lambda(c, k));
                    }
                    let p = map[k] as usize;
                    self.idx[c][i][corner] = p as u32;
                    self.w[c][i][corner] = s.w[corner];
                    self.mass[c][p] += s.w[corner] * m;
                    self.vbar0[c][p] += s.w[corner] * m * v;
                }
            }
            for (mom, &m) in self.vbar0[c].iter_mut().zip(&self.mass[c]) {
                *mom = if m > 0.0 { *mom / m } else { 0.0 };
            }
        }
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
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let (mom, out) = &mut *guard;
        self.response_into(particles, mom, out);
        f(out)
    }

    fn response_into(&self, particles: &ParticleSet, mom: &mut Vec<f64>, out: &mut Vec<[f64; 3]>) {
        let np = particles.len();
        out.clear();
        out.resize(np, [0.0; 3]);
        for c in 0..3 {
            mom.clear();
            mom.resize(self.mass[c].len(), 0.0);
            for i in 0..np {
                let q = particles.mass[i] * particles.vel[i][c];
                let (idx, w) = (&self.idx[c][i], &self.w[c][i]);
                for corner in 0..8 {
                    mom[idx[corner] as usize] += w[corner] * q;
                }
            }
            // the change of the local mean, times Lambda, at each compact point
            for (p, x) in mom.iter_mut().enumerate() {
                let m = self.mass[c][p];
                *x = if m > 0.0 {
                    self.lambda[c][p] * (*x / m - self.vbar0[c][p])
                } else {
                    0.0
                };
            }
            for (i, o) in out.iter_mut().enumerate() {
                let (idx, w) = (&self.idx[c][i], &self.w[c][i]);
                let mut s = 0.0;
                for corner in 0..8 {
                    s += w[corner] * mom[idx[corner] as usize];
                }
                o[c] = s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        b.build(n, dx, &p, |_, _| 50.0);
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
}
