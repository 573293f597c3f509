//! The unmodified Hamaker van der Waals force between spheres (2.13), saturated at s_min and cut
//! off at s_max, with its exact potential.

use super::{CohesionLaw, SetScales, check_range};
use crate::dns::dem::params::{DemError, DemParams};

/// The Hamaker force (2.13) between equal spheres of diameter `d` at surface gap `s > 0`:
/// the model's [`crate::model::closures::hamaker_force`], the one formula the whole crate uses.
pub use crate::model::closures::hamaker_force;

/// The Hamaker interaction energy of equal spheres, U(s) = -A/6 [d^2/(2 s (2d+s)) +
/// d^2/(2 (d+s)^2) + ln(s(2d+s)/(d+s)^2)] (J, negative), whose derivative dU/ds is (2.13).
/// Used for the exact work integrals of (2.16).
pub fn hamaker_potential(a: f64, d: f64, s: f64) -> f64 {
    let sd = d + s;
    let q = s * (2.0 * d + s);
    -a / 6.0 * (d * d / (2.0 * q) + d * d / (2.0 * sd * sd) + (q / (sd * sd)).ln())
}

/// The work of the Hamaker force from gap `s1` to `s2`, integral F ds = U(s2) - U(s1), J.
pub fn hamaker_work(a: f64, d: f64, s1: f64, s2: f64) -> f64 {
    hamaker_potential(a, d, s2) - hamaker_potential(a, d, s1)
}

/// Checks a Hamaker constant (the field `hamaker` of [`DemParams`]): 0 < A <= 1e-15 J.
pub fn check_hamaker(a: f64) -> Result<(), DemError> {
    check_range(
        "hamaker",
        a,
        0.0,
        1e-15,
        "0 < A <= 1e-15 J (the paper uses 0.4e-20 to 300e-20 J)",
    )
}

/// The unmodified Hamaker law of (2.13): saturated at F(A, s_min) for s <= s_min (contact
/// included) and zero beyond s_max = `s_max_over_dp` d_eq.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HamakerModel {
    /// Hamaker constant A, J.
    pub hamaker: f64,
    /// Saturation distance s_min, m.
    pub s_min: f64,
    /// The cut-off s_max as a fraction of the equal-size diameter.
    pub s_max_over_dp: f64,
}

impl HamakerModel {
    /// Work of the attraction from contact (s = 0) to the cut-off, for diameter `d`:
    /// F(A, s_min) s_min + integral_{s_min}^{s_max} F(A, s) ds (the left side of (2.16)).
    pub fn work_contact_to_cutoff(&self, d: f64) -> f64 {
        self.work(d, 0.0)
    }
}

impl CohesionLaw for HamakerModel {
    const BATCHED: bool = true;

    fn validate(p: &DemParams) -> Result<(), DemError> {
        check_hamaker(p.hamaker)
    }

    fn resolve(p: &DemParams, _set: &SetScales) -> Result<Self, DemError> {
        Ok(HamakerModel {
            hamaker: p.hamaker,
            s_min: p.s_min,
            s_max_over_dp: p.s_max_over_dp,
        })
    }

    fn bond_gap_over_dp(p: &DemParams) -> f64 {
        p.s_max_over_dp
    }

    #[inline(always)]
    fn range_gap(&self, d_eq: f64) -> f64 {
        self.s_max_over_dp * d_eq
    }

    /// (2.13) at max(s, s_min), zero from s_max on; the argument is in range either way, so the
    /// block kernel evaluates it without a branch.
    #[inline(always)]
    fn force(&self, d_eq: f64, s: f64) -> f64 {
        let f = hamaker_force(self.hamaker, d_eq, s.max(self.s_min));
        if s >= self.s_max_over_dp * d_eq { 0.0 } else { f }
    }

    fn work(&self, d_eq: f64, s: f64) -> f64 {
        let s_max = self.s_max_over_dp * d_eq;
        if s >= s_max {
            0.0
        } else if s < self.s_min {
            hamaker_force(self.hamaker, d_eq, self.s_min) * (self.s_min - s)
                + hamaker_work(self.hamaker, d_eq, self.s_min, s_max)
        } else {
            hamaker_work(self.hamaker, d_eq, s, s_max)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const D: f64 = 20e-6;
    const A: f64 = 1e-20;

    #[test]
    fn force_matches_the_written_form_of_2_13() {
        for &s in &[1e-9, 1e-8, 1e-7, 1e-6, 5e-6] {
            let written = A / 6.0 * D * D * (D + s) / (s * s * (2.0 * D + s).powi(2))
                * (s * (2.0 * D + s) / (D + s).powi(2) - 1.0).powi(2);
            let f = hamaker_force(A, D, s);
            assert!(
                (f - written).abs() <= 1e-10 * written,
                "s={s}: {f} vs {written}"
            );
        }
        // Near contact: A d / (24 s^2) (= A R_eff / (6 s^2), R_eff = d/4).
        let s = 1e-9;
        assert!((hamaker_force(A, D, s) / (A * D / (24.0 * s * s)) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn potential_derivative_is_the_force() {
        for &s in &[2e-9, 3e-8, 4e-7, 2e-6, 5e-6] {
            let h = s * 1e-5;
            let du = (hamaker_potential(A, D, s + h) - hamaker_potential(A, D, s - h)) / (2.0 * h);
            let f = hamaker_force(A, D, s);
            assert!((du / f - 1.0).abs() < 1e-6, "s={s}: {du} vs {f}");
        }
    }
}
