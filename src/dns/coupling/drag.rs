//! The drag law of (2.20): `f_drag / m_p = F(alpha, Re_p) / tau_p * alpha * (u[x_p] - v_p)`.
//!
//! `F` is the dimensionless drag of Tenneti, Garg & Subramaniam (2011, Int. J. Multiphase Flow
//! 37, 1072), fitted to particle-resolved simulations of random fixed arrays of spheres, in terms
//! of the solid volume fraction `phi = 1 - alpha` and the mean-slip Reynolds number
//! `Re_m = alpha |u - v| d_p / nu` (the paper's Re_p of (2.20), which carries the same alpha factor):
//!
//! ```text
//! F = F_isol(Re)/alpha^3 + F_phi(phi) + F_phi,Re(phi, Re)
//! F_isol    = 1 + 0.15 Re^0.687                                  (Schiller & Naumann)
//! F_phi     = 5.81 phi / alpha^3 + 0.48 phi^(1/3) / alpha^4
//! F_phi,Re  = phi^3 Re (0.95 + 0.61 phi^3 / alpha^2)
//! ```
//!
//! Normalisation: Tenneti et al. divide the mean drag force on one sphere by the Stokes drag of
//! the superficial slip, `3 pi mu d_p alpha |W|` (W = mean slip). Since `m_p / tau_p = 3 pi mu d_p`
//! with `tau_p = rho_p d_p^2 / (18 rho nu)`, (2.20) is exactly `f_drag = 3 pi mu d_p alpha F (u - v)`,
//! so their F is used as it stands; at `alpha -> 1` it is Schiller-Naumann and at `Re -> 0` and
//! `alpha -> 1` Stokes drag (F = 1). The same expression is NGA2's `lpt_class` correction
//! (written there with the factor alpha folded in).

use serde::{Deserialize, Serialize};

/// Which dimensionless drag F(alpha, Re_p) of (2.20) to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DragLaw {
    /// Tenneti, Garg & Subramaniam (2011), the paper's choice (default).
    #[default]
    Tenneti,
    /// The same fit as NGA2 (`lpt_class`, the open successor of the paper's code) writes it:
    /// `F = 1 + 0.15 Re^0.687 / alpha^3 + F_phi + F_phi,Re`, the isolated-sphere 1 not divided
    /// by alpha^3 ([`tenneti_nga2`]): 17 % less drag at phi = 0.6, 18 % at phi = 0.16.
    TennetiNga2,
    /// Schiller & Naumann (1933), the isolated-sphere limit, F = 1 + 0.15 Re^0.687.
    SchillerNaumann,
    /// Stokes drag, F = 1.
    Stokes,
}

impl DragLaw {
    /// The dimensionless drag F for fluid volume fraction `alpha` (0 < alpha <= 1) and particle
    /// Reynolds number `re_p = alpha |u - v| d_p / nu` (>= 0).
    pub fn coefficient(self, alpha: f64, re_p: f64) -> f64 {
        match self {
            DragLaw::Tenneti => tenneti(alpha, re_p),
            DragLaw::TennetiNga2 => tenneti_nga2(alpha, re_p),
            DragLaw::SchillerNaumann => 1.0 + 0.15 * re_p.powf(0.687),
            DragLaw::Stokes => 1.0,
        }
    }
}

/// Tenneti, Garg & Subramaniam (2011) dimensionless drag (see the module docs). `alpha` is the
/// fluid volume fraction, `re_p` the mean-slip Reynolds number `alpha |W| d_p / nu`.
pub fn tenneti(alpha: f64, re_p: f64) -> f64 {
    let phi = (1.0 - alpha).max(0.0);
    let a3 = alpha * alpha * alpha;
    // (the powers are skipped where their argument is 0: the same value, without the libm call)
    let f_isol = 1.0
        + if re_p > 0.0 {
            0.15 * re_p.powf(0.687)
        } else {
            0.0
        };
    let f_phi = if phi > 0.0 {
        5.81 * phi / a3 + 0.48 * phi.cbrt() / (a3 * alpha)
    } else {
        0.0
    };
    let phi3 = phi * phi * phi;
    let f_phi_re = phi3 * re_p * (0.95 + 0.61 * phi3 / (alpha * alpha));
    f_isol / a3 + f_phi + f_phi_re
}

/// The Tenneti fit as NGA2 evaluates it: `1 + 0.15 Re^0.687 / alpha^3 + F_phi + F_phi,Re`
/// (the Schiller-Naumann 1 is not divided by alpha^3, unlike Tenneti et al.'s F_isol / alpha^3).
/// Equal to [`tenneti`] at alpha = 1; lower by (1/alpha^3 - 1) in dense regions.
pub fn tenneti_nga2(alpha: f64, re_p: f64) -> f64 {
    let a3 = alpha * alpha * alpha;
    tenneti(alpha, re_p) - (1.0 / a3 - 1.0)
}

/// The particle response time `tau_p = rho_p d_p^2 / (18 rho nu)` of (2.20), s: the model's
/// [`crate::model::groups::particle_response_time`].
pub use crate::model::groups::particle_response_time as response_time;

/// Drag force (N) on one particle from (2.20): `m_p F(alpha, Re_p)/tau_p alpha (u - v)`.
#[allow(clippy::too_many_arguments)]
pub fn drag_force(
    law: DragLaw,
    m_p: f64,
    tau_p: f64,
    d_p: f64,
    nu: f64,
    alpha: f64,
    u: [f64; 3],
    v: [f64; 3],
) -> [f64; 3] {
    let w = [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
    let slip = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let re_p = alpha * slip * d_p / nu;
    let c = m_p * law.coefficient(alpha, re_p) / tau_p * alpha;
    [c * w[0], c * w[1], c * w[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn dilute_limit_is_schiller_naumann_and_stokes() {
        for re in [0.0, 0.1, 1.0, 10.0, 100.0] {
            let sn = 1.0 + 0.15 * f64::powf(re, 0.687);
            assert_relative_eq!(tenneti(1.0, re), sn, max_relative = 1e-14);
            // Tends to it continuously: the leading correction is 0.48 phi^(1/3).
            let phi: f64 = 1e-9;
            let near = tenneti(1.0 - phi, re);
            assert!((near - sn).abs() < 0.48 * phi.cbrt() * 1.01 + 1e-6);
        }
        assert_relative_eq!(tenneti(1.0, 0.0), 1.0, max_relative = 1e-15);
    }

    #[test]
    fn values_at_dense_fractions_match_hand_evaluation() {
        // phi = 0.1, Re = 0: 1/0.729 + 5.81*0.1/0.729 + 0.48*0.1^(1/3)/0.6561
        let expect = 1.0 / 0.729 + 0.581 / 0.729 + 0.48 * 0.1f64.cbrt() / 0.6561;
        assert_relative_eq!(tenneti(0.9, 0.0), expect, max_relative = 1e-12);
        assert_relative_eq!(expect, 2.5083, max_relative = 1e-4);
        // phi = 0.4, Re = 100 (Tenneti et al. 2011, the densest, fastest of their fits):
        let (phi, re) = (0.4f64, 100.0f64);
        let a = 0.6f64;
        let e = (1.0 + 0.15 * re.powf(0.687)) / a.powi(3)
            + 5.81 * phi / a.powi(3)
            + 0.48 * phi.cbrt() / a.powi(4)
            + phi.powi(3) * re * (0.95 + 0.61 * phi.powi(3) / (a * a));
        assert_relative_eq!(tenneti(a, re), e, max_relative = 1e-12);
        assert_relative_eq!(e, 41.32, max_relative = 2e-3);
    }

    #[test]
    fn nga2_reading_differs_by_the_isolated_term_only() {
        // phi = 0.6, Re = 0: Tenneti 1/0.064 + 5.81*0.6/0.064 + 0.48*0.6^(1/3)/0.0256 = 85.91;
        // NGA2's reading has 1 in place of 1/0.064 = 15.625: 71.28.
        assert_relative_eq!(tenneti(0.4, 0.0), 85.908, max_relative = 1e-4);
        assert_relative_eq!(tenneti_nga2(0.4, 0.0), 71.283, max_relative = 1e-4);
        for (a, re) in [(1.0, 0.0), (1.0, 30.0), (0.8, 5.0), (0.45, 50.0)] {
            let a3: f64 = a * a * a;
            let direct = 1.0
                + 0.15 * f64::powf(re, 0.687) / a3
                + 5.81 * (1.0 - a) / a3
                + 0.48 * (1.0 - a).cbrt() / (a3 * a)
                + (1.0 - a).powi(3) * re * (0.95 + 0.61 * (1.0 - a).powi(3) / (a * a));
            assert_relative_eq!(tenneti_nga2(a, re), direct, max_relative = 1e-12);
        }
    }

    #[test]
    fn drag_grows_with_solid_fraction_and_reynolds_number() {
        let mut last = 0.0;
        for k in 0..10 {
            let f = tenneti(1.0 - 0.05 * k as f64, 10.0);
            assert!(f > last);
            last = f;
        }
        assert!(tenneti(0.7, 50.0) > tenneti(0.7, 5.0));
    }

    #[test]
    fn stokes_force_is_3_pi_mu_d_slip() {
        let (rho_p, d_p, rho, nu) = (2650.0, 20e-6, 1.2, 1.5e-5);
        let tau_p = response_time(rho_p, d_p, rho, nu);
        let m_p = rho_p * std::f64::consts::PI * d_p.powi(3) / 6.0;
        let f = drag_force(
            DragLaw::Stokes,
            m_p,
            tau_p,
            d_p,
            nu,
            1.0,
            [0.01, 0.0, 0.0],
            [0.0; 3],
        );
        let stokes = 3.0 * std::f64::consts::PI * rho * nu * d_p * 0.01;
        assert_relative_eq!(f[0], stokes, max_relative = 1e-12);
        assert_relative_eq!(tau_p, 3.2716e-3, max_relative = 1e-4);
    }
}
