//! The Gu, Ozel & Sundaresan (2016) modified van der Waals force (2.14)-(2.16), the paper's
//! cohesion model: the work of separation does not depend on the artificial spring stiffness.

use super::hamaker::{check_hamaker, hamaker_force, hamaker_work};
use super::{CohesionLaw, SetScales};
use crate::dns::dem::params::{DemError, DemParams};

/// The Gu, Ozel & Sundaresan (2016) model for one particle size, its constants solved.
///
/// With theta = (k/k_r)^(1/2) and A^s = theta A, (2.14) reads
///
/// * F = F(A^s, s_min) = theta F(A, s_min)   for s <= s_min^s (overlap included),
/// * F = F(A, s - s_0)                        for s_min^s < s < s_max,
/// * F = 0                                    beyond s_max.
///
/// The equations solved (once, by bisection) for the offset s_0 and the shifted saturation
/// distance s_min^s are, reading the garbled extraction of (2.15)-(2.16) with Gu et al. (2016):
///
/// * force continuity at s_min^s (2.15): theta F(A, s_min) = F(A, s_min^s - s_0), so
///   s* = s_min^s - s_0 is the gap where the unmodified force has fallen to theta F(A, s_min);
/// * equal work from contact to the cut-off (2.16):
///   F(A, s_min) s_min + int_{s_min}^{s_max} F(A, s) ds
///   = theta F(A, s_min) s_min^s + int_{s_min^s}^{s_max} F(A, s - s_0) ds,
///   where the lower limit of the right-hand integral is s_min^s (the extracted text shows
///   s_min, which would integrate the shifted curve where (2.14) does not use it).
///
/// The integrals are the exact differences of [`super::hamaker_potential`]. Why this makes the
/// work of separation from equilibrium contact independent of k: at equilibrium the soft spring
/// holds the overlap theta F_c / k and stores (theta F_c)^2/(2k) = F_c^2 / (2 k_r), the energy
/// the real stiff contact stores, and outside contact both laws do the same work.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuModel {
    /// The real Hamaker constant A, J.
    pub hamaker: f64,
    /// Equal-size diameter d the constants were solved for, m.
    pub diameter: f64,
    /// theta = (k/k_r)^(1/2).
    pub theta: f64,
    /// s_min, m.
    pub s_min: f64,
    /// s_max / d.
    pub s_max_over_dp: f64,
    /// s_max, m.
    pub s_max: f64,
    /// The offset s_0, m.
    pub s_offset: f64,
    /// The shifted saturation distance s_min^s, m.
    pub s_min_shifted: f64,
    /// The saturated attraction F(A^s, s_min) = theta F(A, s_min), N.
    pub saturated_force: f64,
}

impl GuModel {
    /// Solves (2.15)-(2.16) for A (J), diameter d (m), soft and real stiffness k, k_r (N/m), s_min
    /// (m) and s_max = `s_max_over_dp` d. k > k_r is refused (the model softens, it does not
    /// stiffen).
    pub fn solve(
        a: f64,
        d: f64,
        k: f64,
        k_r: f64,
        s_min: f64,
        s_max_over_dp: f64,
    ) -> Result<Self, DemError> {
        let s_max = s_max_over_dp * d;
        if !(k > 0.0 && k <= k_r * (1.0 + 1e-12)) {
            return Err(DemError::InvalidParameter {
                name: "stiffness",
                value: k,
                allowed: "0 < k <= k_r for the Gu et al. cohesion model",
            });
        }
        if s_max.partial_cmp(&s_min) != Some(std::cmp::Ordering::Greater) {
            return Err(DemError::InvalidParameter {
                name: "s_max_over_dp",
                value: s_max_over_dp,
                allowed: "s_max > s_min",
            });
        }
        let theta = (k / k_r).sqrt().min(1.0);
        let f_c = hamaker_force(a, d, s_min);
        let target = theta * f_c;
        let invalid = |v| DemError::InvalidParameter {
            name: "stiffness_ratio",
            value: v,
            allowed: "k/k_r large enough that (k/k_r)^(1/2) F(A, s_min) exceeds F(A, s_max) and the work equation has a root",
        };
        if target <= hamaker_force(a, d, s_max) {
            return Err(invalid(k_r / k));
        }
        // s*: F(A, s*) = theta F(A, s_min), F decreasing in s.
        let s_star = bisect(s_min, s_max, |s| hamaker_force(a, d, s) - target);
        // The unmodified work from contact to the cut-off, the left side of (2.16).
        let w_orig = hamaker_force(a, d, s_min) * s_min + hamaker_work(a, d, s_min, s_max);
        // W_mod(s_0) = theta F_c (s_0 + s*) + int_{s*}^{s_max - s_0} F(A, u) du, increasing in s_0
        // while theta F_c > F(A, s_max - s_0).
        let w_mod = |s0: f64| target * (s0 + s_star) + hamaker_work(a, d, s_star, s_max - s0);
        let hi = s_max - s_star;
        if w_mod(0.0) > w_orig * (1.0 + 1e-14) || w_mod(hi) < w_orig {
            return Err(invalid(k_r / k));
        }
        let s0 = if w_mod(0.0) >= w_orig {
            0.0
        } else {
            bisect(0.0, hi, |s0| w_orig - w_mod(s0))
        };
        Ok(GuModel {
            hamaker: a,
            diameter: d,
            theta,
            s_min,
            s_max_over_dp,
            s_max,
            s_offset: s0,
            s_min_shifted: s0 + s_star,
            saturated_force: target,
        })
    }

    /// Work of the modified attraction from contact (s = 0) to s_max: the right side of (2.16).
    pub fn work_contact_to_cutoff(&self) -> f64 {
        self.work(self.diameter, 0.0)
    }
}

impl CohesionLaw for GuModel {
    const BATCHED: bool = true;

    fn validate(p: &DemParams) -> Result<(), DemError> {
        check_hamaker(p.hamaker)
    }

    fn resolve(p: &DemParams, set: &SetScales) -> Result<Self, DemError> {
        set.require_equal_spheres("Gu et al.")?;
        GuModel::solve(
            p.hamaker,
            set.d_min,
            set.stiffness,
            p.real_stiffness,
            p.s_min,
            p.s_max_over_dp,
        )
    }

    fn bond_gap_over_dp(p: &DemParams) -> f64 {
        p.s_max_over_dp
    }

    #[inline(always)]
    fn range_gap(&self, d_eq: f64) -> f64 {
        self.s_max_over_dp * d_eq
    }

    /// (2.14) for the diameter the constants were solved for (`d_eq` is that one), as selects:
    /// the Hamaker branch is evaluated on a safe argument where it is not used.
    #[inline(always)]
    fn force(&self, _d_eq: f64, s: f64) -> f64 {
        let s_safe = self.s_min_shifted - self.s_offset;
        let arg = if s > self.s_min_shifted {
            s - self.s_offset
        } else {
            s_safe
        };
        let h = hamaker_force(self.hamaker, self.diameter, arg);
        let f = if s <= self.s_min_shifted {
            self.saturated_force
        } else {
            h
        };
        if s >= self.s_max { 0.0 } else { f }
    }

    fn work(&self, _d_eq: f64, s: f64) -> f64 {
        let (a, d, s0) = (self.hamaker, self.diameter, self.s_offset);
        if s >= self.s_max {
            0.0
        } else if s <= self.s_min_shifted {
            self.saturated_force * (self.s_min_shifted - s)
                + hamaker_work(a, d, self.s_min_shifted - s0, self.s_max - s0)
        } else {
            hamaker_work(a, d, s - s0, self.s_max - s0)
        }
    }
}

/// Bisection for the root of a function that is positive at `lo` and negative at `hi`
/// (or the reverse), to the last representable bit.
fn bisect(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let f_lo = f(lo);
    if f_lo == 0.0 {
        return lo;
    }
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let fm = f(mid);
        if fm == 0.0 {
            return mid;
        }
        if (fm > 0.0) == (f_lo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::super::HamakerModel;
    use super::*;

    const D: f64 = 20e-6;
    const A: f64 = 1e-20;

    fn hamaker() -> HamakerModel {
        HamakerModel {
            hamaker: A,
            s_min: 1e-9,
            s_max_over_dp: 0.25,
        }
    }

    #[test]
    fn gu_reduces_to_hamaker_when_k_is_real() {
        let g = GuModel::solve(A, D, 7000.0, 7000.0, 1e-9, 0.25).unwrap();
        assert!(g.s_offset.abs() < 1e-15);
        assert!((g.s_min_shifted - 1e-9).abs() < 1e-15);
        let h = hamaker();
        for &s in &[-1e-9, 0.0, 5e-10, 2e-9, 1e-7, 4e-6] {
            assert!((g.force(D, s) - h.force(D, s)).abs() <= 1e-9 * h.force(D, s));
        }
    }

    #[test]
    fn gu_constants_satisfy_2_15_and_2_16() {
        for &k in &[10.0, 100.0, 1000.0] {
            let g = GuModel::solve(A, D, k, 7000.0, 1e-9, 0.25).unwrap();
            let theta = (k / 7000.0_f64).sqrt();
            // (2.15): continuity at s_min^s.
            let left = theta * hamaker_force(A, D, 1e-9);
            let right = hamaker_force(A, D, g.s_min_shifted - g.s_offset);
            assert!((left / right - 1.0).abs() < 1e-9);
            // (2.16): equal work from contact to cut-off, by direct quadrature of g.force.
            let w_orig = hamaker().work_contact_to_cutoff(D);
            let w_quad = quad(|s| g.force(D, s), 0.0, D / 4.0);
            assert!(
                (w_quad / w_orig - 1.0).abs() < 1e-4,
                "k={k}: {w_quad} vs {w_orig}"
            );
            assert!((g.work_contact_to_cutoff() / w_orig - 1.0).abs() < 1e-12);
            assert!(g.s_offset > 0.0 && g.s_min_shifted > 1e-9);
        }
    }

    /// Composite Simpson's rule on a geometric grid (the force spans decades).
    fn quad(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        // Split at 1e-12 m: uniform below, geometric above.
        let mut total = 0.0;
        let lo = 1e-12;
        let n = 2000;
        let h = (lo - a) / n as f64;
        for i in 0..n {
            let x0 = a + i as f64 * h;
            total += h / 6.0 * (f(x0) + 4.0 * f(x0 + 0.5 * h) + f(x0 + h));
        }
        let m = 200_000;
        let r = (b / lo).powf(1.0 / m as f64);
        let mut x0 = lo;
        for _ in 0..m {
            let x1 = x0 * r;
            total += (x1 - x0) / 6.0 * (f(x0) + 4.0 * f(0.5 * (x0 + x1)) + f(x1));
            x0 = x1;
        }
        total
    }
}
