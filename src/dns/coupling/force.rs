//! The fluid force on each particle, f_inter of (2.19)-(2.20), as the DEM's [`ExternalForce`]:
//! drag from the fluid velocity interpolated to the particle plus the resolved-stress force
//! rho V_p div(tau)[x_p].
//!
//! ## Stability of the two-way exchange (a choice of this crate)
//! Inside a packed aggregate the particle mass per unit volume is up to ~1000 times the fluid's,
//! so with the fluid velocity frozen over a fluid step, the fluid would receive an impulse up to
//! Lambda = rho_s / (rho alpha) times what it can absorb, and the explicit exchange is unstable
//! (the fluid-side drag rate Lambda F alpha / tau_p reaches 1e5-1e7 1/s against fluid steps of
//! 1e-5-1e-4 s). The paper does not say how NGA handles this. Here, in two-way coupling, the drag
//! is written with the local *mixture* velocity, the exact rewriting of the two-phase relaxation
//! problem dv/dt = (gamma/m)(u - v), du/dt = -Lambda (gamma/m)(u - v):
//!
//! ```text
//! f_drag,i = gamma_i (1 + Lambda) (u_mix - v_i),  u_mix = (u + Lambda vbar) / (1 + Lambda)
//! gamma_i  = m_i F(alpha, Re_p) alpha / tau_p        (2.20)
//! ```
//!
//! with Lambda = rho_p (1 - alpha) / (rho alpha) from the filtered alpha (on the faces) and vbar the
//! local mass-weighted particle velocity (trilinear, unfiltered). For a uniform region this is
//! identical to (2.20) with the fluid velocity evolving as it should; the particle then relaxes at
//! the coupled rate and the fluid, receiving minus the same impulse, ends at u_mix instead of
//! overshooting. In dilute regions Lambda -> 0 and it is (2.20) as written. One-way coupling uses
//! (2.20) with the frozen u and alpha = 1. Re_p uses the actual slip alpha |u - v| d_p / nu.
//! Held particles cannot move, so their impulse over the step is integrated exactly with the fluid
//! relaxing towards rest: J = gamma u (1 - exp(-r dt)) / r, r = Lambda gamma / m.

use super::drag::DragLaw;
use super::transfer::{Staggering, Stencil};
use crate::dns::dem::{ExternalForce, ParticleSet};
use rayon::prelude::*;

/// Three face fields (u, v, w staggering).
pub type FaceFields<'a> = [&'a [f64]; 3];

/// Frozen fluid fields over one fluid step, and the drag law; implements [`ExternalForce`].
#[derive(Debug, Clone, Copy)]
pub struct FluidForce<'a> {
    /// Cells per side.
    pub n: usize,
    /// Cell size, m.
    pub dx: f64,
    /// Fluid velocity on the u, v, w faces, m/s.
    pub u: [&'a [f64]; 3],
    /// Mixture velocity and Lambda on the faces (two-way); None = one-way.
    pub mixture: Option<(FaceFields<'a>, FaceFields<'a>)>,
    /// Cell-centred alpha for the drag law (two-way); None = 1.
    pub alpha: Option<&'a [f64]>,
    /// div(tau) on the faces (m/s^2); None = no resolved-stress force.
    pub div_tau: Option<[&'a [f64]; 3]>,
    /// F(alpha, Re_p).
    pub law: DragLaw,
    /// Fluid density, kg/m^3.
    pub rho: f64,
    /// Kinematic viscosity, m^2/s.
    pub nu: f64,
    /// Response-time hint for the DEM step bound, s.
    pub response: Option<f64>,
}

/// What [`FluidForce::particle`] returns for one particle.
#[derive(Debug, Clone, Copy)]
pub struct ParticleForcing {
    /// Drag coefficient gamma = m F alpha / tau_p, kg/s.
    pub gamma: f64,
    /// Lambda at the particle per component (0 one-way).
    pub lambda: [f64; 3],
    /// Fluid velocity at the particle.
    pub u: [f64; 3],
    /// The velocity the drag pulls towards (u_mix two-way, u one-way).
    pub target: [f64; 3],
    /// rho V_p div(tau), N.
    pub stress_force: [f64; 3],
}

impl FluidForce<'_> {
    /// The interpolated quantities for a particle at `x` with velocity `v`, mass `m`, diameter `d`.
    pub fn particle(&self, x: [f64; 3], v: [f64; 3], m: f64, d: f64) -> ParticleForcing {
        let mut u = [0.0; 3];
        let mut target = [0.0; 3];
        let mut lambda = [0.0; 3];
        let mut stress_force = [0.0; 3];
        let vol = std::f64::consts::PI * d * d * d / 6.0;
        for (c, stag) in Staggering::FACES.into_iter().enumerate() {
            let s = Stencil::new(self.n, self.dx, stag, x);
            u[c] = s.interpolate(self.u[c]);
            if let Some((um, lam)) = self.mixture {
                target[c] = s.interpolate(um[c]);
                lambda[c] = s.interpolate(lam[c]);
            } else {
                target[c] = u[c];
            }
            if let Some(dt) = self.div_tau {
                stress_force[c] = self.rho * vol * s.interpolate(dt[c]);
            }
        }
        let alpha = match self.alpha {
            Some(a) => Stencil::new(self.n, self.dx, Staggering::Cell, x)
                .interpolate(a)
                .clamp(1e-3, 1.0),
            None => 1.0,
        };
        let slip = ((u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2) + (u[2] - v[2]).powi(2)).sqrt();
        let re_p = alpha * slip * d / self.nu;
        let rho_p = m / vol;
        let tau_p = rho_p * d * d / (18.0 * self.rho * self.nu);
        let gamma = m * self.law.coefficient(alpha, re_p) * alpha / tau_p;
        ParticleForcing {
            gamma,
            lambda,
            u,
            target,
            stress_force,
        }
    }

    /// The force on a free particle (N).
    pub fn force(&self, x: [f64; 3], v: [f64; 3], m: f64, d: f64) -> [f64; 3] {
        let p = self.particle(x, v, m, d);
        let mut f = [0.0; 3];
        for c in 0..3 {
            f[c] = p.gamma * (1.0 + p.lambda[c]) * (p.target[c] - v[c]) + p.stress_force[c];
        }
        f
    }

    /// The impulse (N s) over `dt` on a particle held at rest (see the module docs).
    pub fn held_impulse(&self, x: [f64; 3], m: f64, d: f64, dt: f64) -> [f64; 3] {
        let p = self.particle(x, [0.0; 3], m, d);
        std::array::from_fn(|c| {
            let r = p.lambda[c] * p.gamma / m;
            let w = if r * dt > 1e-9 {
                (1.0 - (-r * dt).exp()) / r
            } else {
                dt
            };
            p.gamma * p.u[c] * w + p.stress_force[c] * dt
        })
    }
}

impl ExternalForce for FluidForce<'_> {
    fn forces(&self, particles: &ParticleSet, out: &mut [[f64; 3]]) {
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            *o = self.force(
                particles.pos[i],
                particles.vel[i],
                particles.mass[i],
                particles.diameter[i],
            );
        });
    }

    fn response_time(&self) -> Option<f64> {
        self.response
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn uniform_one_way_flow_gives_stokes_drag_and_no_stress() {
        let n = 4;
        let ux = vec![0.3; n * n * n];
        let z = vec![0.0; n * n * n];
        let f = FluidForce {
            n,
            dx: 1e-3,
            u: [&ux, &z, &z],
            mixture: None,
            alpha: None,
            div_tau: None,
            law: DragLaw::Stokes,
            rho: 1.2,
            nu: 1.5e-5,
            response: None,
        };
        let d: f64 = 20e-6;
        let m = 2650.0 * std::f64::consts::PI * d.powi(3) / 6.0;
        let fx = f.force([1e-3, 2e-3, 5e-4], [0.1, 0.0, 0.0], m, d);
        assert_relative_eq!(
            fx[0],
            3.0 * std::f64::consts::PI * 1.2 * 1.5e-5 * d * 0.2,
            max_relative = 1e-12
        );
        assert_eq!(fx[1], 0.0);
    }

    #[test]
    fn mixture_drag_equals_plain_drag_when_particles_share_the_local_mean() {
        // u_mix - v = (u - v)/(1 + Lambda) when vbar = v: the force is gamma (u - v).
        let n = 4;
        let c = n * n * n;
        let (u0, v0, lam) = (0.5, 0.1, 300.0);
        let ux = vec![u0; c];
        let um = vec![(u0 + lam * v0) / (1.0 + lam); c];
        let l = vec![lam; c];
        let z = vec![0.0; c];
        let a = vec![0.6; c];
        let base = FluidForce {
            n,
            dx: 1e-4,
            u: [&ux, &z, &z],
            mixture: None,
            alpha: Some(&a),
            div_tau: None,
            law: DragLaw::Tenneti,
            rho: 1.2,
            nu: 1.5e-5,
            response: None,
        };
        let mix = FluidForce {
            mixture: Some(([&um, &z, &z], [&l, &l, &l])),
            ..base
        };
        let d = 20e-6;
        let m = 1e-11;
        let x = [1.3e-4, 2.2e-4, 0.7e-4];
        let f1 = base.force(x, [v0, 0.0, 0.0], m, d);
        let f2 = mix.force(x, [v0, 0.0, 0.0], m, d);
        assert_relative_eq!(f1[0], f2[0], max_relative = 1e-12);
        // held: the impulse saturates at gamma u / r = m u / Lambda for long steps
        let p = mix.particle(x, [0.0; 3], m, d);
        let j = mix.held_impulse(x, m, d, 1.0);
        assert_relative_eq!(
            j[0],
            p.gamma * u0 / (lam * p.gamma / m),
            max_relative = 1e-9
        );
    }
}
