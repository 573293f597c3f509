//! The fluid force on each particle, f_inter of (2.19)-(2.20), as the DEM's [`ExternalForce`]:
//! drag from the fluid velocity interpolated to the particle plus the resolved-stress force
//! `rho V_p div(tau)[x_p]`.
//!
//! ## Stability of the two-way exchange (a choice of this crate)
//! Inside a packed aggregate the particle mass per unit volume is up to ~1000 times the fluid's,
//! so with the fluid velocity frozen over a fluid step, the fluid would receive an impulse up to
//! Lambda = rho_s / (rho alpha) times what it can absorb, and the explicit exchange is unstable
//! (the fluid-side drag rate Lambda F alpha / tau_p reaches 1e5-1e7 1/s against fluid steps of
//! 1e-5-1e-4 s). The paper does not say how NGA handles this. Here, in two-way coupling, the
//! fluid velocity a particle sees is advanced within the step by the local momentum balance of
//! the two phases ([`super::balance`]):
//!
//! ```text
//! f_drag,i = gamma_i (u_i - r_i - v_i),   r_i = sum_k w_ik Lambda_k (vbar_k(t) - vbar_k(t^n))
//! gamma_i  = m_i F(alpha, Re_p) alpha / tau_p        (2.20)
//! ```
//!
//! with Lambda = rho_p (1 - alpha) / (rho alpha) from the filtered alpha (on the faces; or the
//! particle mass of the point's stencil over a cell's fluid mass, `[coupling] balance_lambda`,
//! [`super::balance::BalanceLambda`]) and vbar
//! the local mass-weighted particle velocity (trilinear, unfiltered) of the current RK stage. The
//! mean motion of a dense region then relaxes to the mixture velocity (u + Lambda vbar)/(1 +
//! Lambda) at the coupled rate, so the fluid, receiving minus the same impulse, does not
//! overshoot; the motion of a particle relative to its neighbours keeps the single-particle rate
//! of (2.20). In dilute regions Lambda -> 0 and it is (2.20) as written. One-way coupling uses
//! (2.20) with the frozen u and alpha = 1, or the particles' filtered alpha with
//! [`OneWayDragAlpha::Filtered`]. Re_p uses the actual slip alpha |u - v| d_p / nu.
//! Held particles cannot move, so their impulse over the step is integrated exactly with the fluid
//! relaxing towards rest: J = gamma u (1 - exp(-r dt)) / r, r = Lambda gamma / m.
//!
//! ## The mean mode, explicit or exponential (`[coupling] mean_mode`)
//! The drag above is the sum of a mean mode, gamma_i sum_k w_ik (1 + Lambda_k) (umix_k - vbar_k),
//! relaxing at the coupled rate (1 + Lambda) gamma / m, and the relative motion
//! gamma_i (vbar_i - v_i) at the particle rate ([`super::balance`]). `explicit` (the default) integrates
//! both in the DEM's Heun stages, so the sub-step must resolve the coupled rate
//! (`coupling.coupled_rate_step`), about 3x below tau_col/20 in a packed aggregate at 128^3.
//! `exponential` keeps only the relative motion (and the stress force) in the stages and
//! relaxes the mean mode after each sub-step by its exact exponential,
//!
//! ```text
//! dv_i = g_i sum_k w_ik q_k (umix_k - vbar_k),   q_k = (1 - exp(-gbar_k (1 + Lambda_k) dt_p)) / gbar_k
//! ```
//!
//! per component, with g_i = gamma_i / m_i the particle's drag rate now, gbar_k the point's
//! mass-weighted rate of the step's start and vbar_k of the state after the corrector. For small
//! dt_p it is dt_p times the mean-mode force above; where the particles of a point share its rate
//! it is the exact exponential of the mean mode, however large (1 + Lambda) gbar dt_p, so it
//! neither overshoots nor limits the sub-step. It is a Lie splitting, of first order in dt_p,
//! with the contact forces. The fluid receives minus m_i dv_i, so the coupled momentum is conserved to
//! round-off as before; the sub-step bound then takes the particle rate gamma / m, and the
//! collisions (tau_col / 20) set the sub-step. One-way coupling has no balance and stays as it is.
//!
//! ## Where the frozen field is read (`[coupling] fluid_sampling`)
//! `every_stage` (the default) interpolates the fluid data at the particle's position at every
//! RK stage of every sub-step; `step_start` interpolates them once, where the particle is at the
//! step's start (the evaluation that sets the sub-step bound), and holds them over the step's
//! sub-steps, the force's dependence on the particle's own velocity staying live
//! ([`FluidSampling`]). Holding the field in space over a step is an error of the same order as
//! holding it in time, which every mode does: over a step the fluid at a point changes by
//! dt du/dt ~ dt |u| |grad u|, and the field along a particle's path by dt |v| |grad u|, with
//! |v| ~ |u| for particles that follow the flow.
//!
//! ## Cost (one evaluation per particle per RK stage, or per fluid step with `step_start`)
//! The frozen face fields are interleaved into one [`FacePoint`] per face (u, Lambda, div(tau)),
//! built only in the blocks the particles can reach ([`super::region`]; NaN elsewhere), so one
//! trilinear gather fetches all three; the six one-dimensional stencils
//! (offset 0 and 1/2 along each axis) are computed once per particle and combined into the three
//! face stencils and the cell stencil of alpha. Large sets are split over the DEM's thread team
//! (`forces_team`: the balance's point momenta first, then each member's particles); every
//! particle's force depends on that particle and the point momenta only, each summed in a fixed
//! order, so the result does not depend on the number of threads.

use super::balance::{LocalBalance, PointValue};
use super::drag::DragLaw;
use super::faces::FaceSource;
use super::transfer::{Axis, Stencil};
use crate::dns::dem::team::{SharedSlice, Team};
use crate::dns::dem::{ExternalForce, ParticleSet};

/// Three face fields (u, v, w staggering).
pub type FaceFields<'a> = [&'a [f64]; 3];

/// How the two-way drag's mean mode is integrated (`[coupling] mean_mode`, module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeanMode {
    /// In the DEM's Heun stages with the rest of the drag (sub-step bound by the coupled rate).
    #[default]
    Explicit,
    /// Its exact exponential after each sub-step; the stages keep the relative motion.
    Exponential,
}

/// Which fluid volume fraction a one-way run's drag law F(alpha, Re_p) of (2.20) reads
/// (`[coupling] one_way_drag_alpha`; two-way runs always read the fluid's filtered alpha).
///
/// The paper says only that with one-way coupling "the local flow remains unmodified in the
/// presence of particles": alpha = 1 and F_inter = 0 in the fluid's equations. Whether its drag
/// law still saw the particles' volume fraction it does not say. NGA2, its code's successor,
/// computes the filtered volume fraction and interpolates it into the Tenneti correlation
/// whatever the fluid does with it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OneWayDragAlpha {
    /// alpha = 1 in the drag: Tenneti's F reduces to its dilute limit (Schiller-Naumann).
    #[default]
    Unity,
    /// The particles' filtered alpha (2.17), projected at the start of each fluid step and
    /// kept from the fluid: a packed aggregate's particles feel the dense-suspension drag.
    Filtered,
}

/// Where along a particle's path within one fluid step the fluid data its force reads are
/// sampled (`[coupling] fluid_sampling`): the fluid velocity, Lambda and div(tau) at the
/// particle, alpha and the drag coefficient gamma = m F(alpha, Re_p) alpha / tau_p of (2.20).
///
/// The fluid itself is frozen over the step either way (the step's splitting); what differs is
/// whether the particle reads that frozen field where it is at each DEM stage or where it was
/// at the step's start. A particle moves at most `particle_cfl` cells in a step, a free one in
/// the 128^3 baseline typically 0.07 of a cell and one in a packed aggregate 1e-4, so the two
/// differ by the field's change over that distance, the same first order in the fluid step as
/// the frozen field. The force's dependence on the particle's own velocity stays live at every
/// stage (gamma (u - r - v) with the balance's response r, or gamma (vbar - v) and the mean
/// mode's relaxation), so the sub-step's stability and the exchange's momentum balance are those
/// of `every_stage`. The fluid torque (A1), when on, still reads the rotation rate at each stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FluidSampling {
    /// Interpolated at the particle's position at every RK stage of every DEM sub-step: about
    /// 27 evaluations per particle per fluid step on the baseline (13.6 sub-steps).
    #[default]
    EveryStage,
    /// Interpolated once, at the step's start position and velocity (the evaluation that sets
    /// the sub-step bound), and held over the step's sub-steps.
    StepStart,
}

/// The frozen fluid data at one face storage point, for the velocity component of that face.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C)]
pub struct FacePoint {
    /// Fluid velocity component, m/s.
    pub u: f64,
    /// Mass ratio Lambda = rho_p (1 - alpha) / (rho alpha) on the face (0 one-way).
    pub lambda: f64,
    /// Resolved-stress divergence div(tau) component, m/s^2 (0 without that force).
    pub div_tau: f64,
}

impl FacePoint {
    /// Interleaves the frozen face fields: the fluid velocity `u`, optionally Lambda (two-way;
    /// otherwise 0) and div(tau) (otherwise 0), into `out` (resized to the field length).
    pub fn interleave(
        u: FaceFields<'_>,
        lambda: Option<FaceFields<'_>>,
        div_tau: Option<FaceFields<'_>>,
        out: &mut [Vec<FacePoint>; 3],
    ) {
        for c in 0..3 {
            let o = &mut out[c];
            o.clear();
            o.extend(u[c].iter().map(|&u| FacePoint {
                u,
                lambda: 0.0,
                div_tau: 0.0,
            }));
            if let Some(lam) = lambda {
                for (p, &l) in o.iter_mut().zip(lam[c]) {
                    p.lambda = l;
                }
            }
            if let Some(dt) = div_tau {
                for (p, &g) in o.iter_mut().zip(dt[c]) {
                    p.div_tau = g;
                }
            }
        }
    }
}

/// Frozen fluid fields over one fluid step, and the drag law; implements [`ExternalForce`].
#[derive(Debug, Clone, Copy)]
pub struct FluidForce<'a> {
    /// Cells per side.
    pub n: usize,
    /// Cell size, m.
    pub dx: f64,
    /// The interleaved frozen data on the u, v, w faces ([`FacePoint::interleave`]); a face
    /// whose `u` is NaN is not held (outside the step's region); an empty slice holds none
    /// (every face is read from `source`, which must then be given).
    pub faces: [&'a [FacePoint]; 3],
    /// Where a face that `faces` does not hold is read from (None: it stays NaN, and so does
    /// the force).
    pub source: Option<&'a FaceSource<'a>>,
    /// Cell-centred alpha for the drag law (two-way); None = 1.
    pub alpha: Option<&'a [f64]>,
    /// F(alpha, Re_p).
    pub law: DragLaw,
    /// Fluid density, kg/m^3.
    pub rho: f64,
    /// Kinematic viscosity, m^2/s.
    pub nu: f64,
    /// Response-time hint for the DEM step bound (the smallest tau_p), s.
    pub response: Option<f64>,
    /// Sub-step bound of the coupled drag, coupled_rate_step / max gamma (1 + Lambda) / m, s.
    pub substep_bound: Option<f64>,
    /// The local momentum balance of the two-way drag (None = the fluid velocity stays frozen).
    pub balance: Option<&'a LocalBalance>,
    /// Apply the fluid torque (A1), M_f = -pi mu d_p^3 (omega_p - omega), omega = curl(u)/2
    /// of the frozen face velocities at the particle (appendix A; off in the paper's runs).
    pub fluid_torque: bool,
    /// How the mean mode of the two-way drag is integrated (with a balance only).
    pub mean_mode: MeanMode,
    /// Each particle's fluid data sampled at the step's start ([`FluidSampling::StepStart`]),
    /// read instead of interpolating at every stage; None: interpolated at every stage.
    pub sampled: Option<&'a [ParticleForcing]>,
}

/// The weighted sums of u, Lambda and div(tau) over a stencil, each face read by `read`.
#[inline(always)]
fn stencil_sum(st: &Stencil, read: impl Fn(usize) -> FacePoint) -> [f64; 3] {
    let mut acc = [0.0; 3];
    for (&i, &w) in st.idx.iter().zip(&st.w) {
        let p = read(i);
        acc[0] += w * p.u;
        acc[1] += w * p.lambda;
        acc[2] += w * p.div_tau;
    }
    acc
}

/// The weighted sum of the velocities over a stencil, each read by `read`.
#[inline(always)]
fn stencil_sum_u(st: &Stencil, read: impl Fn(usize) -> f64) -> f64 {
    st.idx.iter().zip(&st.w).map(|(&i, &w)| w * read(i)).sum()
}

/// The force on a free particle (N) of velocity `v` from its fluid data `p`, with `response`
/// the fluid's velocity change at the particle since the step's start (module docs).
#[inline(always)]
fn force_from(p: &ParticleForcing, v: [f64; 3], response: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|c| p.gamma * (p.u[c] - response[c] - v[c]) + p.stress_force[c])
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
    /// rho V_p div(tau), N.
    pub stress_force: [f64; 3],
}

impl FluidForce<'_> {
    /// The data of face `i` of component `c`: the frozen copy, or the source's where the
    /// region does not hold it.
    #[inline]
    fn face_point(&self, face: &[FacePoint], c: usize, i: usize) -> FacePoint {
        let p = face[i];
        if p.u.is_nan() {
            self.missing_face(p, c, i)
        } else {
            p
        }
    }

    /// A face outside the region: from the source, out of the hot loop (it is rare).
    #[cold]
    #[inline(never)]
    fn missing_face(&self, p: FacePoint, c: usize, i: usize) -> FacePoint {
        self.source.map_or(p, |s| s.point(c, i))
    }

    /// The interpolated quantities for a particle at `x` with velocity `v`, mass `m`, diameter `d`.
    #[inline]
    pub fn particle(&self, x: [f64; 3], v: [f64; 3], m: f64, d: f64) -> ParticleForcing {
        let n = self.n;
        // one-dimensional stencils: storage offset 0 (a face along its own axis) and 1/2
        let s: [f64; 3] = std::array::from_fn(|k| x[k] / self.dx);
        let on: [Axis; 3] = std::array::from_fn(|k| Axis::new(s[k], n));
        let half: [Axis; 3] = std::array::from_fn(|k| Axis::new(s[k] - 0.5, n));
        let mut u = [0.0; 3];
        let mut lambda = [0.0; 3];
        let mut div_tau = [0.0; 3];
        for c in 0..3 {
            let pick = |k: usize| if k == c { on[k] } else { half[k] };
            let st = Stencil::from_axes(n, pick(0), pick(1), pick(2));
            let face = self.faces[c];
            // branch-free over the frozen copy; a face outside the region is NaN, which makes
            // the sum NaN (whatever its weight): then the same sum with the missing faces read
            // from the source
            let acc = match self.source {
                Some(src) if face.is_empty() => stencil_sum(&st, |i| src.point(c, i)),
                _ => {
                    let acc = stencil_sum(&st, |i| face[i]);
                    if acc.iter().any(|a| a.is_nan()) && self.source.is_some() {
                        stencil_sum(&st, |i| self.face_point(face, c, i))
                    } else {
                        acc
                    }
                }
            };
            u[c] = acc[0];
            lambda[c] = acc[1];
            div_tau[c] = acc[2];
        }
        let alpha = match self.alpha {
            Some(a) => Stencil::from_axes(n, half[0], half[1], half[2])
                .interpolate(a)
                .clamp(1e-3, 1.0),
            None => 1.0,
        };
        let vol = std::f64::consts::PI * d * d * d / 6.0;
        let slip = ((u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2) + (u[2] - v[2]).powi(2)).sqrt();
        let re_p = alpha * slip * d / self.nu;
        let rho_p = m / vol;
        let tau_p = super::drag::response_time(rho_p, d, self.rho, self.nu);
        let gamma = m * self.law.coefficient(alpha, re_p) * alpha / tau_p;
        let sv = self.rho * vol;
        ParticleForcing {
            gamma,
            lambda,
            u,
            stress_force: [sv * div_tau[0], sv * div_tau[1], sv * div_tau[2]],
        }
    }

    /// The force on a free particle (N), with `response` the fluid's velocity change at the
    /// particle since the step's start ([`LocalBalance::with_fluid_response`]; zero one-way).
    #[inline]
    pub fn force(&self, x: [f64; 3], v: [f64; 3], m: f64, d: f64, response: [f64; 3]) -> [f64; 3] {
        force_from(&self.particle(x, v, m, d), v, response)
    }

    /// The fluid data of particle `i` of `particles`: [`Self::particle`] at its position now,
    /// or what was sampled at the step's start ([`Self::sampled`]).
    #[inline]
    fn particle_at(&self, particles: &ParticleSet, i: usize) -> ParticleForcing {
        if let Some(s) = self.sampled {
            return s[i];
        }
        let (x, v) = (particles.pos[i], particles.vel[i]);
        self.particle(x, v, particles.mass[i], particles.diameter[i])
    }

    /// Whether the exponential mean mode acts on `particles` (two-way, with its balance).
    fn exponential_for(&self, particles: &ParticleSet) -> Option<&LocalBalance> {
        match self.balance {
            Some(b) if self.mean_mode == MeanMode::Exponential && b.len() == particles.len() => {
                Some(b)
            }
            _ => None,
        }
    }

    /// The relative-motion part of the force (N) with the exponential mean mode,
    /// gamma (vbar - v) plus the stress force, for particles `first..` into `out`; `vbar(i)` is
    /// the local mean particle velocity at particle i.
    fn relative_from(
        &self,
        particles: &ParticleSet,
        vbar: impl Fn(usize) -> [f64; 3],
        first: usize,
        out: &mut [[f64; 3]],
    ) {
        for (k, o) in out.iter_mut().enumerate() {
            let i = first + k;
            let (p, v, vb) = (self.particle_at(particles, i), particles.vel[i], vbar(i));
            *o = std::array::from_fn(|c| p.gamma * (vb[c] - v[c]) + p.stress_force[c]);
        }
    }

    /// The mean mode's relaxation (velocity increments, module docs) of the free particles
    /// `first..` into `out`; `slip(i)` is particle i's interpolated [`PointValue::MeanSlip`].
    fn relax_from(
        &self,
        particles: &ParticleSet,
        slip: impl Fn(usize) -> [f64; 3],
        first: usize,
        out: &mut [[f64; 3]],
    ) {
        for (k, o) in out.iter_mut().enumerate() {
            let i = first + k;
            if !particles.held[i] {
                let (g, s) = (
                    self.particle_at(particles, i).gamma / particles.mass[i],
                    slip(i),
                );
                *o = std::array::from_fn(|c| g * s[c]);
            }
        }
    }

    /// The team's point values of `kind`: each member its share of the points into `scratch`,
    /// then a barrier; the caller interpolates them with [`LocalBalance::response_of`].
    fn team_values<'s>(
        &self,
        b: &LocalBalance,
        particles: &ParticleSet,
        kind: PointValue,
        scratch: &'s SharedSlice<f64>,
        team: &Team,
    ) -> &'s [f64] {
        let points = team.range(b.points());
        // SAFETY: own range of the point values; all are read after the barrier.
        b.values_into(particles, kind, points.start, unsafe {
            scratch.part_mut(points)
        });
        team.barrier();
        // SAFETY: every member's range is written (barrier above), and nothing writes them
        // again before the caller's next barrier.
        unsafe { scratch.all() }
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

    /// The fluid rotation rate omega = curl(u)/2 at `x` (1/s): each velocity gradient as the
    /// central difference over one cell of the trilinear interpolant of the frozen face
    /// velocities, at x +- dx/2 along the derivative's axis (second order, the mesh's own scale).
    pub fn rotation_rate(&self, x: [f64; 3]) -> [f64; 3] {
        let n = self.n;
        let gather = |c: usize, y: [f64; 3]| -> f64 {
            let ax: [Axis; 3] = std::array::from_fn(|k| {
                let s = y[k] / self.dx;
                Axis::new(if k == c { s } else { s - 0.5 }, n)
            });
            let st = Stencil::from_axes(n, ax[0], ax[1], ax[2]);
            let face = self.faces[c];
            // as in `particle`: branch-free, redone only when a face outside the region made
            // the sum NaN
            if let Some(src) = self.source.filter(|_| face.is_empty()) {
                return stencil_sum_u(&st, |i| src.point(c, i).u);
            }
            let v = stencil_sum_u(&st, |i| face[i].u);
            if v.is_nan() && self.source.is_some() {
                stencil_sum_u(&st, |i| self.face_point(face, c, i).u)
            } else {
                v
            }
        };
        let grad = |c: usize, j: usize| -> f64 {
            let (mut a, mut b) = (x, x);
            a[j] += 0.5 * self.dx;
            b[j] -= 0.5 * self.dx;
            (gather(c, a) - gather(c, b)) / self.dx
        };
        [
            0.5 * (grad(2, 1) - grad(1, 2)),
            0.5 * (grad(0, 2) - grad(2, 0)),
            0.5 * (grad(1, 0) - grad(0, 1)),
        ]
    }

    /// The fluid torque (A1) on a particle at `x` spinning at `omega_p`, of diameter `d` (N m).
    pub fn torque(&self, x: [f64; 3], omega_p: [f64; 3], d: f64) -> [f64; 3] {
        let w = self.rotation_rate(x);
        let c = -std::f64::consts::PI * self.rho * self.nu * d * d * d;
        std::array::from_fn(|k| c * (omega_p[k] - w[k]))
    }

    fn forces_from(
        &self,
        particles: &ParticleSet,
        response: &[[f64; 3]],
        first: usize,
        out: &mut [[f64; 3]],
    ) {
        for (k, o) in out.iter_mut().enumerate() {
            let i = first + k;
            *o = force_from(
                &self.particle_at(particles, i),
                particles.vel[i],
                response.get(i).copied().unwrap_or([0.0; 3]),
            );
        }
    }
}

impl ExternalForce for FluidForce<'_> {
    /// On the calling thread; large sets are split over the threads by [`Self::forces_team`]
    /// (the DEM's team, [`crate::dns::dem::team`]).
    fn forces(&self, particles: &ParticleSet, out: &mut [[f64; 3]]) {
        if let Some(b) = self.exponential_for(particles) {
            return b.with_values(particles, PointValue::MeanVelocity, |vbar| {
                self.relative_from(particles, |i| vbar[i], 0, out)
            });
        }
        match self.balance {
            Some(b) if b.len() == particles.len() => {
                b.with_fluid_response(particles, |r| self.forces_from(particles, r, 0, out))
            }
            _ => self.forces_from(particles, &[], 0, out),
        }
    }

    fn torques(&self, particles: &ParticleSet, out: &mut [[f64; 3]]) -> bool {
        if !self.fluid_torque {
            return false;
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.torque(particles.pos[i], particles.omega[i], particles.diameter[i]);
        }
        true
    }

    fn response_time(&self) -> Option<f64> {
        self.response
    }

    fn relaxes(&self) -> bool {
        self.mean_mode == MeanMode::Exponential && self.balance.is_some()
    }

    fn relax(&self, particles: &ParticleSet, dt: f64, dv: &mut [[f64; 3]]) -> bool {
        let Some(b) = self.exponential_for(particles) else {
            return false;
        };
        b.with_values(particles, PointValue::MeanSlip { dt }, |slip| {
            self.relax_from(particles, |i| slip[i], 0, dv)
        });
        true
    }

    /// The point slips split over the team, a barrier, then each member's particles: the same
    /// bits as [`Self::relax`].
    fn relax_team(
        &self,
        particles: &ParticleSet,
        dt: f64,
        dv: &SharedSlice<[f64; 3]>,
        scratch: &SharedSlice<f64>,
        team: &Team,
    ) {
        let mine = team.range(particles.len());
        // SAFETY: own range of the increments.
        let o = unsafe { dv.part_mut(mine.clone()) };
        o.fill([0.0; 3]);
        let Some(b) = self.exponential_for(particles) else {
            return;
        };
        let values = self.team_values(b, particles, PointValue::MeanSlip { dt }, scratch, team);
        self.relax_from(particles, |i| b.response_of(i, values), mine.start, o);
    }

    fn substep_bound(&self) -> Option<f64> {
        self.substep_bound
    }

    fn team_scratch_len(&self) -> usize {
        self.balance.map_or(0, |b| b.points())
    }

    /// The balance's point momenta split over the team, a barrier, then each member's
    /// particles: the same bits as [`Self::forces`].
    fn forces_team(
        &self,
        particles: &ParticleSet,
        out: &SharedSlice<[f64; 3]>,
        scratch: &SharedSlice<f64>,
        team: &Team,
    ) {
        let mine = team.range(particles.len());
        if let Some(b) = self.exponential_for(particles) {
            let values = self.team_values(b, particles, PointValue::MeanVelocity, scratch, team);
            // SAFETY: own range of the forces.
            let o = unsafe { out.part_mut(mine.clone()) };
            self.relative_from(particles, |i| b.response_of(i, values), mine.start, o);
            return;
        }
        match self.balance {
            Some(b) if b.len() == particles.len() => {
                let points = team.range(b.points());
                // SAFETY: own range of the point momenta; all are read after the barrier.
                b.moments_into(particles, points.start, unsafe { scratch.part_mut(points) });
                team.barrier();
                let moments = unsafe { scratch.all() };
                // SAFETY: own range of the forces.
                let o = unsafe { out.part_mut(mine.clone()) };
                for (k, f) in o.iter_mut().enumerate() {
                    let i = mine.start + k;
                    *f = force_from(
                        &self.particle_at(particles, i),
                        particles.vel[i],
                        b.response_of(i, moments),
                    );
                }
            }
            _ => {
                // SAFETY: own range of the forces.
                let o = unsafe { out.part_mut(mine.clone()) };
                self.forces_from(particles, &[], mine.start, o);
            }
        }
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
        let mut faces: [Vec<FacePoint>; 3] = Default::default();
        FacePoint::interleave([&ux, &z, &z], None, None, &mut faces);
        let f = FluidForce {
            n,
            dx: 1e-3,
            faces: [&faces[0], &faces[1], &faces[2]],
            source: None,
            alpha: None,
            law: DragLaw::Stokes,
            rho: 1.2,
            nu: 1.5e-5,
            response: None,
            substep_bound: None,
            balance: None,
            fluid_torque: false,
            sampled: None,
            mean_mode: MeanMode::Explicit,
        };
        let d: f64 = 20e-6;
        let m = 2650.0 * std::f64::consts::PI * d.powi(3) / 6.0;
        let fx = f.force([1e-3, 2e-3, 5e-4], [0.1, 0.0, 0.0], m, d, [0.0; 3]);
        assert_relative_eq!(
            fx[0],
            3.0 * std::f64::consts::PI * 1.2 * 1.5e-5 * d * 0.2,
            max_relative = 1e-12
        );
        assert_eq!(fx[1], 0.0);
    }

    #[test]
    fn interleaved_gather_equals_field_by_field_interpolation() {
        // the naive reference: one Stencil::new per field and staggering
        use crate::dns::coupling::transfer::{Staggering, interpolate};
        let n = 5;
        let c = n * n * n;
        let dx = 1e-4;
        let mut seed = 11u64;
        let mut rnd = |a: f64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            a * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        };
        let fields: Vec<Vec<f64>> = (0..12)
            .map(|_| (0..c).map(|_| rnd(1.0)).collect())
            .collect();
        let lam: Vec<Vec<f64>> = (0..3)
            .map(|_| (0..c).map(|_| 50.0 + rnd(40.0)).collect())
            .collect();
        let alpha: Vec<f64> = (0..c).map(|_| 0.8 + rnd(0.3)).collect();
        let f3 = |k: usize| [&fields[k][..], &fields[k + 1][..], &fields[k + 2][..]];
        let mut faces: [Vec<FacePoint>; 3] = Default::default();
        FacePoint::interleave(
            f3(0),
            Some([&lam[0][..], &lam[1][..], &lam[2][..]]),
            Some(f3(6)),
            &mut faces,
        );
        let force = FluidForce {
            n,
            dx,
            faces: [&faces[0], &faces[1], &faces[2]],
            source: None,
            alpha: Some(&alpha),
            law: DragLaw::Tenneti,
            rho: 1.2,
            nu: 1.5e-5,
            response: None,
            substep_bound: None,
            balance: None,
            fluid_torque: false,
            sampled: None,
            mean_mode: MeanMode::Explicit,
        };
        let (d, m) = (20e-6, 1.1e-11);
        let vol = std::f64::consts::PI * d * d * d / 6.0;
        for _ in 0..200 {
            let x = [rnd(3e-3), rnd(3e-3), rnd(3e-3)];
            let v = [rnd(0.5), rnd(0.5), rnd(0.5)];
            let p = force.particle(x, v, m, d);
            for (k, stag) in Staggering::FACES.into_iter().enumerate() {
                let e = |f: &[f64]| interpolate(f, n, dx, stag, x);
                assert_relative_eq!(p.u[k], e(&fields[k]), epsilon = 1e-14);
                assert_relative_eq!(p.lambda[k], e(&lam[k]), max_relative = 1e-14);
                assert_relative_eq!(
                    p.stress_force[k],
                    1.2 * vol * e(&fields[6 + k]),
                    max_relative = 1e-12,
                    epsilon = 1e-30
                );
            }
            let a = interpolate(&alpha, n, dx, Staggering::Cell, x).clamp(1e-3, 1.0);
            let w: Vec<f64> = (0..3).map(|k| p.u[k] - v[k]).collect();
            let re = a * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt() * d / 1.5e-5;
            let tau_p = (m / vol) * d * d / (18.0 * 1.2 * 1.5e-5);
            let gamma = m * DragLaw::Tenneti.coefficient(a, re) * a / tau_p;
            assert_relative_eq!(p.gamma, gamma, max_relative = 1e-12);
        }
    }

    /// Faces of a uniform region on an `n`^3 mesh: u = (u0, 0, 0), Lambda = `lam`, alpha = 0.6.
    fn uniform_dense_region(n: usize, u0: f64, lam: f64) -> ([Vec<FacePoint>; 3], Vec<f64>) {
        let c = n * n * n;
        let (ux, l, z) = (vec![u0; c], vec![lam; c], vec![0.0; c]);
        let mut faces: [Vec<FacePoint>; 3] = Default::default();
        FacePoint::interleave([&ux, &z, &z], Some([&l, &l, &l]), None, &mut faces);
        (faces, vec![0.6; c])
    }

    /// Two equal particles at one point x of an `n`^3 mesh of spacing 1e-4 m, at 0.1 and 0.3 m/s
    /// along x, with their balance in a region of uniform Lambda `lam` and stream `u0` along x.
    fn pair_at_one_point(n: usize, u0: f64, lam: f64) -> ([f64; 3], ParticleSet, LocalBalance) {
        let mut p = ParticleSet::default();
        let x = [1.3e-4, 2.2e-4, 0.7e-4];
        p.push_sphere(x, 20e-6, 2650.0);
        p.push_sphere(x, 20e-6, 2650.0);
        p.vel[0][0] = 0.1;
        p.vel[1][0] = 0.3;
        let mut balance = LocalBalance::default();
        let u = |c: usize, _| if c == 0 { u0 } else { 0.0 };
        balance.build(n, 1e-4, &p, |_, _, _| lam, u);
        (x, p, balance)
    }

    #[test]
    fn dense_region_mean_relaxes_at_the_coupled_rate_and_deviations_at_the_particle_rate() {
        // Two particles at one point in a uniform dense region (Lambda = 300): integrated with
        // small explicit steps, their mean relaxes to u_mix = (u + Lambda vbar)/(1 + Lambda) at
        // (1 + Lambda) gamma/m, their difference decays at gamma/m only, as in (2.20).
        let (n, u0, lam) = (4, 0.5, 300.0);
        let (faces, a) = uniform_dense_region(n, u0, lam);
        let (x, mut p, balance) = pair_at_one_point(n, u0, lam);
        let force = FluidForce {
            n,
            dx: 1e-4,
            faces: [&faces[0], &faces[1], &faces[2]],
            source: None,
            alpha: Some(&a),
            law: DragLaw::Stokes,
            rho: 1.2,
            nu: 1.5e-5,
            response: None,
            substep_bound: None,
            balance: Some(&balance),
            fluid_torque: false,
            sampled: None,
            mean_mode: MeanMode::Explicit,
        };
        let m = p.mass[0];
        let rate = force.particle(x, [0.0; 3], m, 20e-6).gamma / m;
        let (mean0, diff0) = (0.2, -0.2);
        let u_mix = (u0 + lam * mean0) / (1.0 + lam);
        let t_end = 5.0 / ((1.0 + lam) * rate);
        let steps = 20000;
        let dt = t_end / steps as f64;
        let mut f = vec![[0.0; 3]; 2];
        for _ in 0..steps {
            force.forces(&p, &mut f);
            for (v, fi) in p.vel.iter_mut().zip(&f) {
                v[0] += dt * fi[0] / m;
            }
        }
        let mean = 0.5 * (p.vel[0][0] + p.vel[1][0]);
        let diff = p.vel[0][0] - p.vel[1][0];
        let want_mean = u_mix + (mean0 - u_mix) * (-5.0f64).exp();
        assert_relative_eq!(mean, want_mean, max_relative = 1e-4);
        assert_relative_eq!(diff, diff0 * (-rate * t_end).exp(), max_relative = 1e-4);
        // without the balance the fluid velocity would stay frozen and keep pulling the pair
        // towards u: the net force would be far from the (nearly) balanced one
        let mut frozen_f = vec![[0.0; 3]; 2];
        FluidForce {
            balance: None,
            ..force
        }
        .forces(&p, &mut frozen_f);
        force.forces(&p, &mut f);
        let net = |g: &[[f64; 3]]| g[0][0] + g[1][0];
        assert!(net(&f).abs() < 0.02 * net(&frozen_f), "{f:?} {frozen_f:?}");
    }

    #[test]
    fn exponential_mean_mode_relaxes_a_dense_region_exactly_and_keeps_its_deviations() {
        // The pair of the test above with the exponential mean mode: the stages see only the
        // relative drag (equal and opposite: no net force, the pair's difference relaxing at
        // gamma/m), and each relaxation moves the mean exactly by exp(-(1 + Lambda) gamma dt/m)
        // towards u_mix, however long the step, and leaves the difference alone.
        let (n, u0, lam) = (4, 0.5, 300.0);
        let (faces, a) = uniform_dense_region(n, u0, lam);
        let (x, mut p, mut balance) = pair_at_one_point(n, u0, lam);
        let mut force = FluidForce {
            n,
            dx: 1e-4,
            faces: [&faces[0], &faces[1], &faces[2]],
            source: None,
            alpha: Some(&a),
            law: DragLaw::Stokes,
            rho: 1.2,
            nu: 1.5e-5,
            response: None,
            substep_bound: None,
            balance: None,
            fluid_torque: false,
            sampled: None,
            mean_mode: MeanMode::Exponential,
        };
        let rates: Vec<f64> = (0..2)
            .map(|i| force.particle(p.pos[i], p.vel[i], p.mass[i], 20e-6).gamma / p.mass[i])
            .collect();
        balance.set_rates(&p, &rates);
        force.balance = Some(&balance);
        assert!(force.relaxes());
        let m = p.mass[0];
        let rate = force.particle(x, [0.0; 3], m, 20e-6).gamma / m;
        let mut f = vec![[0.0; 3]; 2];
        force.forces(&p, &mut f);
        assert!((f[0][0] + f[1][0]).abs() < 1e-12 * f[0][0].abs(), "{f:?}");
        assert_relative_eq!(f[0][0], rate * m * 0.1, max_relative = 1e-12);
        let u_mix = (u0 + lam * 0.2) / (1.0 + lam);
        // three relaxations of 2/((1 + Lambda) rate) each: exp(-6) in all
        let dt = 2.0 / ((1.0 + lam) * rate);
        let mut dv = vec![[0.0; 3]; 2];
        for step in 1..=3 {
            dv.iter_mut().for_each(|d| *d = [0.0; 3]);
            assert!(force.relax(&p, dt, &mut dv));
            for (v, d) in p.vel.iter_mut().zip(&dv) {
                v[0] += d[0];
                assert_eq!((d[1], d[2]), (0.0, 0.0));
            }
            let mean = 0.5 * (p.vel[0][0] + p.vel[1][0]);
            let want = u_mix + (0.2 - u_mix) * (-2.0 * step as f64).exp();
            assert_relative_eq!(mean, want, max_relative = 1e-12);
            assert_relative_eq!(p.vel[1][0] - p.vel[0][0], 0.2, max_relative = 1e-12);
        }
        // explicit mode: no relaxation
        let explicit = FluidForce {
            sampled: None,
            mean_mode: MeanMode::Explicit,
            ..force
        };
        assert!(!explicit.relaxes());
        assert!(!explicit.relax(&p, dt, &mut dv));
    }

    #[test]
    fn fluid_torque_follows_a1_with_the_shear_flows_rotation() {
        // u = U sin(2 pi y / L) on the x faces: omega_z = -(U pi / L) cos(2 pi y / L); the
        // one-cell central difference of the trilinear interpolant is second order, so on 32
        // cells it is within (pi/32)^2/6 of the exact value.
        let (n, l, u0) = (32usize, 1e-3, 0.7);
        let dx = l / n as f64;
        let k = 2.0 * std::f64::consts::PI / l;
        let mut ux = vec![0.0; n * n * n];
        for kk in 0..n {
            for j in 0..n {
                for i in 0..n {
                    // the x face of cell (i, j, k) sits at y = (j + 1/2) dx
                    ux[i + n * (j + n * kk)] = u0 * (k * (j as f64 + 0.5) * dx).sin();
                }
            }
        }
        let z = vec![0.0; n * n * n];
        let mut faces: [Vec<FacePoint>; 3] = Default::default();
        FacePoint::interleave([&ux, &z, &z], None, None, &mut faces);
        let f = FluidForce {
            n,
            dx,
            faces: [&faces[0], &faces[1], &faces[2]],
            source: None,
            alpha: None,
            law: DragLaw::Stokes,
            rho: 1.2,
            nu: 1.5e-5,
            response: None,
            substep_bound: None,
            balance: None,
            fluid_torque: true,
            sampled: None,
            mean_mode: MeanMode::Explicit,
        };
        let d = 20e-6;
        for y in [0.1 * l, 0.37 * l, 0.8 * l] {
            let x = [0.3 * l, y, 0.6 * l];
            let w = f.rotation_rate(x);
            let exact = -0.5 * u0 * k * (k * y).cos();
            assert!(
                (w[2] - exact).abs() < 0.01 * u0 * k,
                "y {y}: {} vs {exact}",
                w[2]
            );
            assert!(w[0].abs() < 1e-9 && w[1].abs() < 1e-9);
            let omega_p = [0.0, 0.0, 3.0 * exact];
            let t = f.torque(x, omega_p, d);
            let mu = 1.2 * 1.5e-5;
            assert_relative_eq!(
                t[2],
                -std::f64::consts::PI * mu * d.powi(3) * (omega_p[2] - w[2]),
                max_relative = 1e-12
            );
        }
        // the switch: off gives no torque
        let mut p = ParticleSet::default();
        p.push_sphere([0.5 * l; 3], d, 2650.0);
        let mut out = vec![[0.0; 3]; 1];
        assert!(f.torques(&p, &mut out) && out[0][2] != 0.0);
        let off = FluidForce {
            fluid_torque: false,
            ..f
        };
        assert!(!off.torques(&p, &mut out));
    }

    #[test]
    fn held_impulse_saturates_at_the_fluid_momentum() {
        let (n, u0, lam) = (4, 0.5, 300.0);
        let (faces, a) = uniform_dense_region(n, u0, lam);
        let mix = FluidForce {
            n,
            dx: 1e-4,
            faces: [&faces[0], &faces[1], &faces[2]],
            source: None,
            alpha: Some(&a),
            law: DragLaw::Tenneti,
            rho: 1.2,
            nu: 1.5e-5,
            response: None,
            substep_bound: None,
            balance: None,
            fluid_torque: false,
            sampled: None,
            mean_mode: MeanMode::Explicit,
        };
        let (d, m) = (20e-6, 1e-11);
        let x = [1.3e-4, 2.2e-4, 0.7e-4];
        // held: the impulse saturates at gamma u / r = m u / Lambda for long steps
        let p = mix.particle(x, [0.0; 3], m, d);
        let j = mix.held_impulse(x, m, d, 1.0);
        assert_relative_eq!(
            j[0],
            p.gamma * u0 / (lam * p.gamma / m),
            max_relative = 1e-9
        );
    }

    /// The team form, split over 1, 2 and 3 threads, equals the serial force bit for bit, with
    /// the local balance (point momenta split over the team) and without it.
    #[test]
    fn team_forces_equal_the_serial_forces() {
        use crate::dns::dem::team::{self, SharedSlice};
        let (n, dx) = (8, 1e-4);
        let c = n * n * n;
        let field = |s: u64| -> Vec<f64> {
            (0..c)
                .map(|i| ((i as u64 * 2654435761 + s * 97) % 1000) as f64 * 1e-3 - 0.5)
                .collect()
        };
        let (ux, uy, uz) = (field(1), field(2), field(3));
        let lam: Vec<f64> = field(4).iter().map(|x| 200.0 * (x + 0.6)).collect();
        let tau = field(5);
        let mut faces: [Vec<FacePoint>; 3] = Default::default();
        FacePoint::interleave(
            [&ux, &uy, &uz],
            Some([&lam, &lam, &lam]),
            Some([&tau, &tau, &tau]),
            &mut faces,
        );
        let alpha: Vec<f64> = field(6).iter().map(|x| 0.7 + 0.2 * x).collect();
        let mut p = ParticleSet::default();
        for k in 0..300u64 {
            let r = |m: u64| ((k * 7919 + m * 104729) % 10007) as f64 / 10007.0;
            p.push_sphere([r(1) * 8e-4, r(2) * 8e-4, r(3) * 8e-4], 20e-6, 2650.0);
            p.vel[k as usize] = [r(4) - 0.5, r(5) - 0.5, r(6) - 0.5];
        }
        let mut balance = LocalBalance::default();
        balance.build(n, dx, &p, |_, k, _| lam[k], |c, k| [&ux, &uy, &uz][c][k]);
        let rates: Vec<f64> = (0..p.len()).map(|i| 1e3 * (1.0 + (i % 7) as f64)).collect();
        balance.set_rates(&p, &rates);
        let modes = [
            (true, MeanMode::Explicit),
            (true, MeanMode::Exponential),
            (false, MeanMode::Explicit),
        ];
        // the data sampled at other positions (as at a step's start), for the step-start runs
        let mut moved = p.clone();
        for x in moved.pos.iter_mut() {
            x.iter_mut()
                .for_each(|q| *q = (*q + 3.7e-5).rem_euclid(8e-4));
        }
        let mut start = Vec::new();
        for (with_balance, mean_mode, sampled) in modes
            .into_iter()
            .flat_map(|(b, m)| [(b, m, false), (b, m, true)])
        {
            let mut force = FluidForce {
                n,
                dx,
                faces: [&faces[0], &faces[1], &faces[2]],
                source: None,
                alpha: Some(&alpha),
                law: DragLaw::Tenneti,
                rho: 1.2,
                nu: 1.5e-5,
                response: None,
                substep_bound: None,
                balance: with_balance.then_some(&balance),
                fluid_torque: false,
                mean_mode,
                sampled: None,
            };
            if sampled {
                start = (0..p.len())
                    .map(|i| force.particle(moved.pos[i], moved.vel[i], p.mass[i], p.diameter[i]))
                    .collect();
            }
            let mut live = vec![[0.0; 3]; p.len()];
            force.forces(&p, &mut live);
            force.sampled = sampled.then_some(&start[..]);
            let mut serial = vec![[0.0; 3]; p.len()];
            force.forces(&p, &mut serial);
            assert!(serial.iter().flatten().all(|x| x.is_finite() && *x != 0.0));
            if sampled {
                // the sampled data replace the interpolation at the particles' own positions:
                // the same as the live force of the moved set at the current velocities
                assert_ne!(serial, live, "balance {with_balance}, {mean_mode:?}");
                let mut expect = vec![[0.0; 3]; p.len()];
                force.sampled = None;
                if !with_balance {
                    force.forces(&moved, &mut expect);
                    assert_eq!(serial, expect, "without a balance");
                }
                force.sampled = Some(&start[..]);
            }
            for threads in 1..=3 {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let mut out = vec![[f64::NAN; 3]; p.len()];
                let mut scratch = vec![0.0; force.team_scratch_len()];
                pool.install(|| {
                    let (o, s) = (SharedSlice::new(&mut out), SharedSlice::new(&mut scratch));
                    team::run(threads, |t| force.forces_team(&p, &o, &s, t));
                });
                assert_eq!(
                    out, serial,
                    "{threads} threads, balance {with_balance}, sampled {sampled}"
                );
                if force.relaxes() {
                    let mut dv = vec![[0.0; 3]; p.len()];
                    assert!(force.relax(&p, 3e-7, &mut dv));
                    assert!(dv.iter().flatten().all(|x| x.is_finite() && *x != 0.0));
                    let mut out = vec![[f64::NAN; 3]; p.len()];
                    pool.install(|| {
                        let (o, s) = (SharedSlice::new(&mut out), SharedSlice::new(&mut scratch));
                        team::run(threads, |t| force.relax_team(&p, 3e-7, &o, &s, t));
                    });
                    assert_eq!(out, dv, "relaxation, {threads} threads");
                }
            }
        }
    }
}
