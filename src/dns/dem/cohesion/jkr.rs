//! JKR adhesive elastic contact in the form of Chen, Li & Marshall (2019) and Marshall (2009),
//! the comparison model of the paper's appendix A.
//!
//! For a pair of reduced radius R and effective modulus E (1/E = 2 (1 - nu^2)/E_s for equal
//! materials), with surface energy gamma:
//!
//! * the pull-off force F_C = 3 pi gamma R, the equilibrium contact radius
//!   a_0 = (9 pi gamma R^2 / E)^(1/3) and the critical overlap delta_C = a_0^2 / (2 6^(1/3) R);
//! * the overlap fixes the contact radius a through
//!   delta / delta_C = 6^(1/3) [2 (a/a_0)^2 - (4/3) (a/a_0)^(1/2)];
//! * the elastic-adhesive normal force (repulsive positive) is
//!   F_ne = 4 F_C [(a/a_0)^3 - (a/a_0)^(3/2)];
//! * a contact forms when the surfaces touch (delta = 0) and breaks when stretched to
//!   delta = -delta_C (necking), so approach and separation follow different paths.
//!
//! Choices made here (documented, not the paper's): the normal damping is (2.9) with the
//! local contact stiffness k_N = (4/3) E a in place of k, and the Coulomb limit of friction is
//! mu_f |F_ne + 2 F_C| (Thornton's sliding criterion, as in Marshall 2009). The model does not
//! use the soft spring k: its stiffness is the real one, so the time step follows from k_N(a_0).
//!
//! Parameters ([`DemParams`]): `surface_energy` gamma (default A / (24 pi delta^2) of `hamaker`,
//! delta = 0.165 nm, the paper's relation of section 2.1), `youngs_modulus` E_s and
//! `poisson_ratio` nu of the particle material (defaults [`DEFAULT_YOUNGS_MODULUS`] and
//! [`DEFAULT_POISSON_RATIO`], a silica glass).

use super::{CohesionLaw, Normal, NormalContact, SetScales, check_range};
use crate::dns::dem::params::{DemError, DemParams};
use crate::model::groups::{SURFACE_ENERGY_DISTANCE, surface_energy};

/// Default Young's modulus E_s of the particle material, Pa: 70 GPa, a silica glass.
pub const DEFAULT_YOUNGS_MODULUS: f64 = 7e10;

/// Default Poisson ratio of the particle material: 0.25, a silica glass.
pub const DEFAULT_POISSON_RATIO: f64 = 0.25;

/// The surface energy gamma (J/m^2) the JKR law uses with parameters `p`: `surface_energy`, else
/// A / (24 pi delta^2) of `hamaker` (section 2.1).
pub fn jkr_surface_energy(p: &DemParams) -> f64 {
    p.surface_energy
        .unwrap_or_else(|| surface_energy(p.hamaker, SURFACE_ENERGY_DISTANCE))
}

/// A solved JKR model for one pair type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JkrModel {
    /// Reduced radius R = r_i r_j / (r_i + r_j), m.
    pub reduced_radius: f64,
    /// Effective modulus E, Pa.
    pub effective_modulus: f64,
    /// Surface energy gamma, J/m^2.
    pub surface_energy: f64,
    /// Pull-off force F_C = 3 pi gamma R, N.
    pub pull_off_force: f64,
    /// Equilibrium contact radius a_0, m.
    pub contact_radius_0: f64,
    /// Critical overlap delta_C, m.
    pub critical_overlap: f64,
}

impl JkrModel {
    /// The model for equal spheres of diameter `d` (m) of a material with Young's modulus
    /// `young` (Pa) and Poisson ratio `poisson`, with surface energy `gamma` (J/m^2).
    pub fn new(gamma: f64, young: f64, poisson: f64, d: f64) -> Self {
        let r = d / 4.0;
        let e = young / (2.0 * (1.0 - poisson * poisson));
        let a0 = (9.0 * std::f64::consts::PI * gamma * r * r / e).cbrt();
        JkrModel {
            reduced_radius: r,
            effective_modulus: e,
            surface_energy: gamma,
            pull_off_force: 3.0 * std::f64::consts::PI * gamma * r,
            contact_radius_0: a0,
            critical_overlap: a0 * a0 / (2.0 * 6f64.cbrt() * r),
        }
    }

    /// The surface gap at which a stretched contact breaks (delta_C), m.
    #[inline(always)]
    pub fn necking_gap(&self) -> f64 {
        self.critical_overlap
    }

    /// a / a_0 for overlap `delta` (m) on the stable branch (a/a_0 >= 6^(-2/3)).
    pub fn contact_radius_ratio(&self, delta: f64) -> f64 {
        // y = (a/a_0)^(1/2) solves 2 y^4 - (4/3) y = c, c = delta / (6^(1/3) delta_C).
        let c = delta / (6f64.cbrt() * self.critical_overlap);
        let y_min = (1.0f64 / 6.0).cbrt();
        let c_min = 2.0 * y_min.powi(4) - 4.0 / 3.0 * y_min;
        if c <= c_min {
            return y_min * y_min;
        }
        // Newton from the right of the root: f is convex and increasing there.
        let mut y = (c.max(0.0) / 2.0).powf(0.25) + 1.0;
        for _ in 0..100 {
            let f = 2.0 * y.powi(4) - 4.0 / 3.0 * y - c;
            let fp = 8.0 * y.powi(3) - 4.0 / 3.0;
            let dy = f / fp;
            y -= dy;
            if y < y_min {
                y = y_min;
                break;
            }
            if dy.abs() <= 1e-15 * y {
                break;
            }
        }
        y * y
    }

    /// The elastic-adhesive force F_ne (N, repulsive positive) and the contact stiffness
    /// k_N = (4/3) E a (N/m) at overlap `delta` (m).
    #[inline]
    pub fn elastic(&self, delta: f64) -> (f64, f64) {
        let x = self.contact_radius_ratio(delta);
        let x15 = x * x.sqrt();
        let f = 4.0 * self.pull_off_force * (x * x * x - x15);
        let k_n = 4.0 / 3.0 * self.effective_modulus * self.contact_radius_0 * x;
        (f, k_n)
    }

    /// The contact stiffness at the equilibrium contact radius a_0, N/m (sets the time step).
    pub fn equilibrium_stiffness(&self) -> f64 {
        4.0 / 3.0 * self.effective_modulus * self.contact_radius_0
    }

    /// The elastic energy E(delta) with dE/d delta = F_ne (J, up to a constant), exact: with
    /// y = (a/a_0)^(1/2), delta = 6^(1/3) delta_C (2 y^4 - (4/3) y) and F_ne = 4 F_C (y^6 - y^3),
    /// so E = 4 F_C 6^(1/3) delta_C (0.8 y^10 - (4/3) y^7 + y^4 / 3).
    pub fn elastic_energy(&self, delta: f64) -> f64 {
        let y = self.contact_radius_ratio(delta).sqrt();
        let (y2, y3) = (y * y, y * y * y);
        let y4 = y2 * y2;
        4.0 * self.pull_off_force
            * 6f64.cbrt()
            * self.critical_overlap
            * y4
            * (0.8 * y4 * y2 - 4.0 / 3.0 * y3 + 1.0 / 3.0)
    }

    /// The elastic work needed to separate a contact from its equilibrium (F_ne = 0) to
    /// necking (delta = -delta_C): the integral of F_ne over the overlap, by Simpson quadrature (J).
    pub fn separation_work(&self) -> f64 {
        // delta at equilibrium: a = a_0 -> delta_0 = 6^(1/3) delta_C (2 - 4/3).
        let d0 = 6f64.cbrt() * self.critical_overlap * (2.0 - 4.0 / 3.0);
        let d1 = -self.critical_overlap;
        let n = 20_000;
        let h = (d0 - d1) / n as f64;
        let mut w = 0.0;
        for i in 0..n {
            let a = d1 + i as f64 * h;
            w += h / 6.0
                * (self.elastic(a).0 + 4.0 * self.elastic(a + 0.5 * h).0 + self.elastic(a + h).0);
        }
        -w
    }
}

impl CohesionLaw for JkrModel {
    const BATCHED: bool = false;
    const HISTORY: bool = true;

    fn validate(p: &DemParams) -> Result<(), DemError> {
        match p.surface_energy {
            Some(gamma) => check_range(
                "surface_energy",
                gamma,
                0.0,
                10.0,
                "0 < gamma <= 10 J/m^2",
            )?,
            None => super::hamaker::check_hamaker(p.hamaker)?,
        }
        check_range(
            "youngs_modulus",
            p.youngs_modulus,
            1e3,
            1e13,
            "1e3 < E_s <= 1e13 Pa",
        )?;
        if !(0.0..0.5).contains(&p.poisson_ratio) {
            return Err(DemError::InvalidParameter {
                name: "poisson_ratio",
                value: p.poisson_ratio,
                allowed: "0 <= nu < 0.5",
            });
        }
        Ok(())
    }

    fn resolve(p: &DemParams, set: &SetScales) -> Result<Self, DemError> {
        set.require_equal_spheres("JKR")?;
        Ok(JkrModel::new(
            jkr_surface_energy(p),
            p.youngs_modulus,
            p.poisson_ratio,
            set.d_min,
        ))
    }

    #[inline(always)]
    fn range_gap(&self, _d_eq: f64) -> f64 {
        self.necking_gap()
    }

    /// The attraction of a bonded contact, -F_ne at overlap -s, up to necking.
    fn force(&self, _d_eq: f64, s: f64) -> f64 {
        if s >= self.necking_gap() {
            0.0
        } else {
            -self.elastic(-s).0
        }
    }

    /// The work to stretch a bonded contact from gap `s` to necking, E(-s) - E(-delta_C).
    fn work(&self, _d_eq: f64, s: f64) -> f64 {
        if s >= self.necking_gap() {
            0.0
        } else {
            self.elastic_energy(-self.necking_gap()) - self.elastic_energy(-s)
        }
    }

    /// A contact forms at touch and persists until the necking gap; the damping is (2.9) with
    /// the local contact stiffness k_N.
    #[inline(always)]
    fn normal(&self, s: f64, vn: f64, c: &NormalContact, bonded: &mut bool) -> Option<Normal> {
        let overlap = -s;
        if !*bonded {
            if overlap < 0.0 {
                return None;
            }
            *bonded = true;
        }
        if overlap <= -self.necking_gap() {
            *bonded = false;
            return None;
        }
        let (f_el, k_n) = self.elastic(overlap);
        let f = f_el + c.damping_factor * (k_n * c.reduced_mass).sqrt() * vn;
        Some(Normal {
            force: -f,
            load: f_el + 2.0 * self.pull_off_force,
            in_contact: true,
        })
    }

    fn collision_stiffness(&self, k: f64) -> f64 {
        self.equilibrium_stiffness().max(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> JkrModel {
        JkrModel::new(4.87e-3, 7e10, 0.25, 20e-6)
    }

    #[test]
    fn equilibrium_and_pull_off_points() {
        let m = model();
        // delta = delta_0 (a = a_0): F_ne = 0.
        let d0 = 6f64.cbrt() * m.critical_overlap * (2.0 / 3.0);
        assert!((m.contact_radius_ratio(d0) - 1.0).abs() < 1e-10);
        assert!(m.elastic(d0).0.abs() < 1e-12 * m.pull_off_force);
        // delta = -delta_C: necking at a/a_0 = 6^(-2/3).
        let x = m.contact_radius_ratio(-m.critical_overlap);
        assert!((x - 6f64.powf(-2.0 / 3.0)).abs() < 1e-6);
        // delta = 0: 2 y^4 = (4/3) y, so y^3 = 2/3 and a/a_0 = (2/3)^(2/3).
        let x0 = m.contact_radius_ratio(0.0);
        assert!((x0 - (2.0f64 / 3.0).powf(2.0 / 3.0)).abs() < 1e-12);
        // The most tensile force on the stable branch is the pull-off force -F_C at x = (1/2)^(2/3).
        let xs = 0.5f64.powf(2.0 / 3.0);
        let f = 4.0 * m.pull_off_force * (xs.powi(3) - xs.powf(1.5));
        assert!((f + m.pull_off_force).abs() < 1e-12 * m.pull_off_force);
        assert!(m.separation_work() > 0.0);
        // The exact work from equilibrium to necking is the quadrature's (to its accuracy: the
        // force has a square-root singularity in delta at necking).
        let exact = m.work(0.0, -d0);
        let quad = m.separation_work();
        assert!((exact / quad - 1.0).abs() < 1e-7, "{exact} vs {quad}");
    }

    #[test]
    fn overlap_relation_round_trips() {
        let m = model();
        for &x in &[0.4f64, 0.7, 1.0, 1.5, 3.0] {
            let delta = 6f64.cbrt() * m.critical_overlap * (2.0 * x * x - 4.0 / 3.0 * x.sqrt());
            assert!((m.contact_radius_ratio(delta) - x).abs() < 1e-10, "x={x}");
        }
    }
}
