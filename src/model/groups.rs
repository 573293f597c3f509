//! Dimensionless groups, time scales and physical constants of section 2.1 and section 4: the
//! one home of each formula that the model, the DNS and the calibration share.

use super::inputs::Case;
use serde::Serialize;
use std::f64::consts::PI;

/// The minimum separation delta of gamma = A/(24 pi delta^2): 0.165 nm (section 2.1; Marshall &
/// Li 2014). The default of the model's `options.surface_energy_distance`, and the value the DNS
/// uses between the Hamaker constant, the surface energy and the adhesion number.
pub const SURFACE_ENERGY_DISTANCE: f64 = 0.165e-9;

/// Surface energy gamma = A/(24 pi delta^2) (J/m^2) (section 2.1; Marshall & Li 2014).
#[inline]
pub fn surface_energy(hamaker: f64, delta: f64) -> f64 {
    hamaker / (24.0 * PI * delta * delta)
}

/// The Hamaker constant A = 24 pi delta^2 gamma (J) of surface energy `gamma` (J/m^2): the
/// inverse of [`surface_energy`].
#[inline]
pub fn hamaker_from_surface_energy(gamma: f64, delta: f64) -> f64 {
    gamma * (24.0 * PI * delta * delta)
}

/// The Hamaker constant A = 12 pi delta^2 Ad rho_p u_rms^2 d_p (J) giving adhesion number `ad`:
/// the inverse of [`adhesion_number`] of [`surface_energy`].
#[inline]
pub fn hamaker_from_adhesion(ad: f64, rho_p: f64, u_rms: f64, d_p: f64, delta: f64) -> f64 {
    ad * rho_p * u_rms * u_rms * d_p * 12.0 * PI * (delta * delta)
}

/// Adhesion number Ad = 2 gamma/(rho_p u_rms^2 d_p) (section 2.1).
#[inline]
pub fn adhesion_number(gamma: f64, rho_p: f64, u_rms: f64, d_p: f64) -> f64 {
    2.0 * gamma / (rho_p * u_rms * u_rms * d_p)
}

/// Turbulent adhesion number Ad_eta = gamma/(rho_p u_rms^2 eta) (figure 8, section 3.4).
///
/// The paper also writes Ad_eta = Ad (d_p/eta), which drops a factor 1/2 against its own
/// definitions of Ad and Ad_eta,crit; we use the definition in terms of gamma, which is the one
/// the regime map (figure 8) is drawn in, so that Ad_eta = Ad d_p/(2 eta).
#[inline]
pub fn adhesion_number_eta(gamma: f64, rho_p: f64, u_rms: f64, eta: f64) -> f64 {
    gamma / (rho_p * u_rms * u_rms * eta)
}

/// Particle response time tau_p = rho_p d_p^2/(18 rho nu) (section 2.4).
#[inline]
pub fn particle_response_time(rho_p: f64, d_p: f64, rho: f64, nu: f64) -> f64 {
    rho_p * d_p * d_p / (18.0 * rho * nu)
}

/// Taylor-microscale Reynolds number Re_lambda = u_rms lambda/nu with
/// lambda = sqrt(15 nu/epsilon) u_rms (section 2.1).
#[inline]
pub fn taylor_reynolds(u_rms: f64, epsilon: f64, nu: f64) -> f64 {
    u_rms * taylor_microscale(u_rms, epsilon, nu) / nu
}

/// Taylor microscale lambda = sqrt(15 nu/epsilon) u_rms (m).
#[inline]
pub fn taylor_microscale(u_rms: f64, epsilon: f64, nu: f64) -> f64 {
    (15.0 * nu / epsilon).sqrt() * u_rms
}

/// Tabor parameter lambda_T = (2 d_p gamma^2/(E_s^2 delta^3))^(1/3) (2.7). E_s is taken as the
/// Young's modulus the user gives (the paper calls it "the elastic modulus of particles").
#[inline]
pub fn tabor_number(d_p: f64, gamma: f64, youngs_modulus: f64, delta: f64) -> f64 {
    (2.0 * d_p * gamma * gamma / (youngs_modulus * youngs_modulus * delta.powi(3))).cbrt()
}

/// The groups and time scales of a case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Groups {
    /// gamma (J/m^2).
    pub gamma: f64,
    /// Ad.
    pub ad: f64,
    /// Ad_eta.
    pub ad_eta: f64,
    /// Aggregate Reynolds number Re_D = u_rms D/nu (section 3.4).
    pub re_d: f64,
    /// Re_lambda.
    pub re_lambda: f64,
    /// Taylor microscale lambda (m).
    pub lambda: f64,
    /// tau_p (s).
    pub tau_p: f64,
    /// Kolmogorov time tau_f = (nu/epsilon)^(1/2) (s) (section 2.5).
    pub tau_f: f64,
    /// d_p/eta.
    pub dp_over_eta: f64,
    /// D/eta.
    pub d_over_eta: f64,
    /// Tabor number (2.7), when a Young's modulus is given.
    pub tabor: Option<f64>,
}

impl Groups {
    /// Evaluates every group of `case`.
    pub fn new(case: &Case) -> Self {
        let p = case.particle();
        let t = case.turbulence();
        let nu = case.fluid().kinematic_viscosity;
        let delta = case.options().surface_energy_distance;
        let gamma = surface_energy(p.hamaker, delta);
        let d = case.aggregate_diameter();
        Groups {
            gamma,
            ad: adhesion_number(gamma, p.density, t.u_rms, p.diameter),
            ad_eta: adhesion_number_eta(gamma, p.density, t.u_rms, t.eta),
            re_d: t.u_rms * d / nu,
            re_lambda: taylor_reynolds(t.u_rms, t.epsilon, nu),
            lambda: taylor_microscale(t.u_rms, t.epsilon, nu),
            tau_p: particle_response_time(p.density, p.diameter, case.fluid().density, nu),
            tau_f: (nu / t.epsilon).sqrt(),
            dp_over_eta: p.diameter / t.eta,
            d_over_eta: d / t.eta,
            tabor: p
                .youngs_modulus
                .map(|e| tabor_number(p.diameter, gamma, e, delta)),
        }
    }
}
