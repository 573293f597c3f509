//! The per-particle updates of one Heun (RK2) sub-step of (2.4)-(2.6), shared by the serial
//! and the team stepper (the same arithmetic in the same order, so the same bits):
//!
//! ```text
//! stage 1: x1 = x0 + dt v0,              v1 = v0 + dt F0/m,           w1 = w0 + dt T0/I
//! stage 2: x = x0 + dt/2 (v0 + v1),      v = v0 + dt/2 (F0 + F1)/m,   w = w0 + dt/2 (T0 + T1)/I
//! impulse: J += dt/2 (F0_ext + F1_ext)
//! relaxation (when the external force has one): v += dv, J += m dv
//! ```

/// A particle's state S0 at the start of the sub-step, its stage-1 force and torque and its
/// inverse mass and moment of inertia.
pub(super) struct Start<'a> {
    pub x0: &'a [f64; 3],
    pub v0: &'a [f64; 3],
    pub w0: &'a [f64; 3],
    pub f0: &'a [f64; 3],
    pub t0: &'a [f64; 3],
    pub inv_mass: f64,
    pub inv_inertia: f64,
}

/// Stage 1, the Euler predictor: S1 = (x0 + dt v0, v0 + dt F0/m, w0 + dt T0/I) into (x, v, w).
#[inline(always)]
pub(super) fn predict(s: &Start, dt: f64, x: &mut [f64; 3], v: &mut [f64; 3], w: &mut [f64; 3]) {
    for k in 0..3 {
        x[k] = s.x0[k] + dt * s.v0[k];
        v[k] = s.v0[k] + dt * s.f0[k] * s.inv_mass;
        w[k] = s.w0[k] + dt * s.t0[k] * s.inv_inertia;
    }
}

/// Stage 2, the trapezoidal corrector with h = dt/2 from S1 in (x, v, w) and the stage-2 force
/// and torque (f1, t1); returns the sum of the new components (non-finite if any is).
#[inline(always)]
pub(super) fn correct(
    s: &Start,
    f1: &[f64; 3],
    t1: &[f64; 3],
    h: f64,
    x: &mut [f64; 3],
    v: &mut [f64; 3],
    w: &mut [f64; 3],
) -> f64 {
    let mut sum = 0.0;
    for k in 0..3 {
        x[k] = s.x0[k] + h * (s.v0[k] + v[k]);
        v[k] = s.v0[k] + h * (s.f0[k] + f1[k]) * s.inv_mass;
        w[k] = s.w0[k] + h * (s.t0[k] + t1[k]) * s.inv_inertia;
        sum += x[k] + v[k] + w[k];
    }
    sum
}

/// The external impulse of the sub-step with the weights that updated the velocity:
/// J += h (F0_ext + F1_ext), h = dt/2.
#[inline(always)]
pub(super) fn add_impulse(imp: &mut [f64; 3], e0: &[f64; 3], e1: &[f64; 3], h: f64) {
    for k in 0..3 {
        imp[k] += h * (e0[k] + e1[k]);
    }
}

/// The external force's exact relaxation after the corrector: v += dv and J += m dv.
#[inline(always)]
pub(super) fn relax(v: &mut [f64; 3], imp: &mut [f64; 3], dv: &[f64; 3], mass: f64) {
    for k in 0..3 {
        v[k] += dv[k];
        imp[k] += mass * dv[k];
    }
}
