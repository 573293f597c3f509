//! Closures of the G-TAB damping: granular temperature (4.6), solids pressure, Bond number and
//! solids viscosity (4.5).

use super::coefficients::Coefficients;
use super::inputs::Case;
use serde::Serialize;
use std::f64::consts::PI;

/// Hamaker van der Waals force between two equal spheres of diameter `d_p` at surface
/// separation `s` (2.13), in N.
///
/// (2.13) simplifies exactly to A d_p^6 / (6 s^2 (2 d_p + s)^2 (d_p + s)^3), the form used here
/// (no cancellation inside the bracket), which tends to A d_p/(24 s^2) as s -> 0.
#[inline(always)]
pub fn hamaker_force(hamaker: f64, d_p: f64, s: f64) -> f64 {
    let s2d = 2.0 * d_p + s;
    let sd = d_p + s;
    let d3 = d_p * d_p * d_p;
    hamaker * d3 * d3 / (6.0 * s * s * s2d * s2d * sd * sd * sd)
}

/// Granular temperature inside the aggregate (4.6): Theta = C_Theta Re_D^-1 (Gamma d_p)^2 with
/// the shear rate Gamma = u_rms/D (m^2/s^2).
#[inline]
pub fn granular_temperature(c_theta: f64, re_d: f64, u_rms: f64, d: f64, d_p: f64) -> f64 {
    let g = u_rms / d * d_p;
    c_theta / re_d * g * g
}

/// Radial distribution at contact g0 = (1 - phi/phi_c)^-1 (section 4).
/// g0^x, by square roots for the paper's beta - 1 = 0.75 and the other quarter powers that
/// are common choices (0.25, 0.5, 1), by `powf` otherwise.
#[inline]
fn g0_power(g0: f64, x: f64) -> f64 {
    if x == 0.75 {
        let r = g0.sqrt();
        (g0 * r).sqrt()
    } else if x == 0.5 {
        g0.sqrt()
    } else if x == 0.25 {
        g0.sqrt().sqrt()
    } else if x == 1.0 {
        g0
    } else {
        g0.powf(x)
    }
}

#[inline]
pub fn radial_distribution(phi: f64, phi_c: f64) -> f64 {
    1.0 / (1.0 - phi / phi_c)
}

/// The closure values of a case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Closures {
    /// Theta of (4.6) (m^2/s^2).
    pub granular_temperature: f64,
    /// g0.
    pub radial_distribution: f64,
    /// Solids pressure p_s = n0 g0 m_p Theta, n0 = (1 + e)(pi/3) n_c^2 d_p^3 (Pa).
    pub solids_pressure: f64,
    /// F_vdw: the Hamaker force (2.13) at the saturation distance s_min (N).
    pub vdw_force: f64,
    /// Bond number Bo = F_vdw/(p_s d_p^2).
    pub bond: f64,
    /// Solids viscosity mu_p of (4.5) (Pa s).
    pub solids_viscosity: f64,
}

impl Closures {
    /// Evaluates the closures of `case`.
    pub fn new(case: &Case, c: &Coefficients) -> Self {
        let p = case.particle();
        let o = case.options();
        let d_p = p.diameter;
        let d = case.aggregate_diameter();
        let u = case.turbulence().u_rms;
        let nu = case.fluid().kinematic_viscosity;
        let v_p = PI / 6.0 * d_p * d_p * d_p;
        let m_p = p.density * v_p;
        // (4.6) with Re_D = u_rms D/nu substituted, Theta = C_Theta nu u_rms d_p^2/D^3: the same
        // value as [`granular_temperature`] with one division instead of three in the chain
        // that every prediction waits on.
        let theta = c.c_theta * nu * u * d_p * d_p / (d * d * d);
        let phi_c = case.max_solid_fraction();
        let g0 = radial_distribution(case.solid_fraction(), phi_c);
        // n_c: number density at random close packing; n0 = (1+e)(pi/3) n_c^2 d_p^3.
        let n_c = phi_c / v_p;
        let n0 = (1.0 + p.restitution) * (PI / 3.0) * n_c * n_c * d_p * d_p * d_p;
        let p_s = n0 * g0 * m_p * theta;
        let f_vdw = hamaker_force(p.hamaker, d_p, o.saturation_distance);
        let bond = f_vdw / (p_s * d_p * d_p);
        let mu_p = m_p / (d_p * d_p)
            * theta.sqrt()
            * g0_power(g0, o.viscosity_exponent - 1.0)
            * (1.0 + o.bond_factor * bond);
        Closures {
            granular_temperature: theta,
            radial_distribution: g0,
            solids_pressure: p_s,
            vdw_force: f_vdw,
            bond,
            solids_viscosity: mu_p,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (2.13) exactly as the paper writes it, as the reference for the simplified form.
    fn hamaker_force_as_written(a: f64, d: f64, s: f64) -> f64 {
        let br = s * (2.0 * d + s) / ((d + s) * (d + s)) - 1.0;
        a / 6.0 * d * d * (d + s) / (s * s * (2.0 * d + s).powi(2)) * br * br
    }

    #[test]
    fn hamaker_force_matches_the_papers_form_and_its_limit() {
        let d = 20e-6;
        for s in [1e-9, 1e-8, 1e-7, 1e-6, 5e-6] {
            let f = hamaker_force(1e-20, d, s);
            let r = hamaker_force_as_written(1e-20, d, s);
            assert!((f / r - 1.0).abs() < 1e-6, "s = {s}: {f} vs {r}");
        }
        let near = hamaker_force(1e-20, d, 1e-12);
        assert!((near / (1e-20 * d / (24.0 * 1e-24)) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn granular_temperature_in_the_closures_is_4_6() {
        // Closures::new writes (4.6) with Re_D substituted; it must equal the form with Re_D.
        use crate::model::{Coefficients, Groups, Turbulence, paper_case};
        for (a, u) in [(1e-20, 0.3), (8e-19, 2.44), (5e-18, 7.0)] {
            let case = paper_case(
                20.0,
                a,
                Turbulence::from_urms_eta(u, 25e-6, 1.5e-5).unwrap(),
            )
            .unwrap();
            let c = Coefficients::default();
            let g = Groups::new(&case);
            let theta = granular_temperature(
                c.c_theta,
                g.re_d,
                u,
                case.aggregate_diameter(),
                case.particle().diameter,
            );
            let cl = Closures::new(&case, &c);
            assert!((cl.granular_temperature / theta - 1.0).abs() < 1e-14);
        }
    }
}
