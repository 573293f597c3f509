//! The controller of the linear forcing coefficient Q_t of the modified linear forcing (2.3),
//! `F_t = Q_t (alpha u - <alpha u>) - <F_inter>`.
//!
//! It works from the kinetic-energy budget, as NGA2's HIT forcing does. With k = <|u|^2>/2,
//! every step measures the rate at which all non-forcing terms change k,
//! P_other = <u . (C + V + F_inter - <F_inter>)> (convection, the exact discrete viscous
//! dissipation, the interphase work), and the forcing work per unit Q_t,
//! `W = <u . (alpha u - <alpha u>)>`. Then
//!
//! * target Re_lambda: Q_t = (-G (k - k_target)/tau - P_other) / W, so that the budget becomes
//!   dk/dt = -G (k - k_target)/tau: a first-order relaxation, which cannot oscillate (no
//!   inertia in the loop). k_target = (3/2) Re_lambda sqrt(nu eps_f / 15) follows from
//!   Re_lambda = u_rms^2 sqrt(15/(nu eps)) and u_rms^2 = 2k/3, with eps_f a running mean of the
//!   measured dissipation (time constant `epsilon_filter_eddy_times` k/eps_f). The outer loop
//!   k_target(eps_f) has gain d ln k_target / d ln eps = 1/2 against d ln eps / d ln k = 3/2
//!   of the cascade, a loop gain 3/4 < 1: it converges monotonically as well. tau =
//!   `relaxation_eddy_times` k_target/eps_f.
//! * target epsilon: Q_t = eps_target / W (the forcing injects the target power; the flow
//!   settles where the dissipation equals it).
//! * none: Q_t = 0.
//!
//! When: the budget of t^n is measured by the fused predictor pass of step n (it is a by-product
//! of the convection and viscous kernel), so the Q_t chosen from it drives step n+1; the first
//! step of a run from rest uses Q_t = 0, a restart the Q_t stored in the checkpoint. Lagging the
//! coefficient by one step (dt ~ tau_f/40 on the paper's grids) changes the relaxation by a
//! fraction dt/tau ~ 1e-2 of a loop that is first order and needs no phase margin; it lets
//! the forcing, the AB2 update and the Poisson right-hand side ride in the same pass over
//! memory as the kernel. The forcing power reported for a step is that of the Q_t applied in it.

use super::params::{ForcingParams, ForcingTarget};
use super::state::ForcingState;

/// Budget terms measured at the start of a step (all per unit mass, averaged over the box).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Budget {
    /// Kinetic energy k (m^2/s^2).
    pub k: f64,
    /// Dissipation rate (m^2/s^3), the exact discrete viscous work with the sign flipped.
    pub epsilon: f64,
    /// Rate of change of k by all non-forcing terms (m^2/s^3).
    pub power_other: f64,
    /// Work of the forcing per unit Q_t, <u . (alpha u - <alpha u>)> (m^2/s^2).
    pub forcing_work: f64,
}

/// Updates the controller state for a step of length `dt` and returns Q_t (1/s).
pub(crate) fn update(
    p: &ForcingParams,
    nu: f64,
    st: &mut ForcingState,
    b: &Budget,
    dt: f64,
) -> f64 {
    let w = b.forcing_work;
    let q = match p.target {
        ForcingTarget::None => 0.0,
        ForcingTarget::Dissipation(eps) => {
            st.k_target = 0.0;
            if w > f64::MIN_POSITIVE { eps / w } else { 0.0 }
        }
        ForcingTarget::ReLambda(re) => {
            if st.epsilon_filtered <= 0.0 {
                st.epsilon_filtered = b.epsilon.max(f64::MIN_POSITIVE);
            } else if b.k > 0.0 {
                let tau_f = p.epsilon_filter_eddy_times * b.k / st.epsilon_filtered;
                let a = (dt / tau_f).min(1.0);
                st.epsilon_filtered += a * (b.epsilon - st.epsilon_filtered);
            }
            let eps_f = st.epsilon_filtered;
            let k_t = 1.5 * re * (nu * eps_f / 15.0).sqrt();
            st.k_target = k_t;
            let tau = p.relaxation_eddy_times * k_t / eps_f;
            if w > f64::MIN_POSITIVE && tau > 0.0 {
                (-p.gain * (b.k - k_t) / tau - b.power_other) / w
            } else {
                0.0
            }
        }
    };
    st.q_t = q;
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model of the budget: dk/dt = 2 Q k - eps(k), eps = k^{3/2}/l. The controller must make k
    /// relax to the Re_lambda target without overshoot.
    #[test]
    fn relaxation_is_monotone_on_a_model_cascade() {
        let p = ForcingParams {
            target: ForcingTarget::ReLambda(50.0),
            ..ForcingParams::default()
        };
        let nu = 1.5e-5;
        let l = 2e-3;
        for k0 in [0.2, 5.0] {
            let mut k: f64 = k0;
            let mut st = ForcingState::default();
            let dt = 1e-5;
            let re = |k: f64| {
                let eps = k.powf(1.5) / l;
                (2.0 * k / 3.0) * (15.0 / (nu * eps)).sqrt()
            };
            let mut prev_err = (re(k) - 50.0).abs();
            let mut signs = 0;
            let mut last_sign = (re(k) - 50.0).signum();
            for _ in 0..400_000 {
                let eps = k.powf(1.5) / l;
                let b = Budget {
                    k,
                    epsilon: eps,
                    power_other: -eps,
                    forcing_work: 2.0 * k,
                };
                let q = update(&p, nu, &mut st, &b, dt);
                k += dt * (2.0 * q * k - eps);
                let s = (re(k) - 50.0).signum();
                if s != last_sign && (re(k) - 50.0).abs() > 0.005 {
                    signs += 1;
                    last_sign = s;
                }
                prev_err = (re(k) - 50.0).abs();
            }
            assert!(prev_err < 0.05, "k0 {k0}: Re_lambda error {prev_err}");
            assert_eq!(signs, 0, "k0 {k0}: the error changed sign");
        }
    }

    #[test]
    fn dissipation_target_injects_the_target_power() {
        let p = ForcingParams {
            target: ForcingTarget::Dissipation(7.0),
            ..ForcingParams::default()
        };
        let mut st = ForcingState::default();
        let b = Budget {
            k: 0.3,
            epsilon: 1.0,
            power_other: -1.0,
            forcing_work: 0.6,
        };
        let q = update(&p, 1.5e-5, &mut st, &b, 1e-4);
        assert!((q * b.forcing_work - 7.0).abs() < 1e-12);
    }
}
