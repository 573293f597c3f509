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
