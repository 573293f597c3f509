//! Van der Waals cohesion between spheres (paper section 2.3.2): the Hamaker force (2.13) and
//! the Gu, Ozel & Sundaresan (2016) modification (2.14)-(2.16).
//!
//! All forces are attraction magnitudes (N) as functions of the surface gap s (m); the pair
//! force on particle i is `+F n_ij` (towards j).
//!
//! For unequal spheres the solver passes the equal-size diameter with the same reduced radius,
//! d = 4 r_i r_j / (r_i + r_j): exact for the paper's equal particles, and the right near-contact
//! limit F = A R_eff / (6 s^2) for unequal ones.

use super::params::DemError;

/// The Hamaker force (2.13) between equal spheres of diameter `d` at surface gap `s > 0`:
/// F = A/6 d^2 (d+s) / (s^2 (2d+s)^2) [s(2d+s)/(d+s)^2 - 1]^2, which simplifies exactly
/// (the bracket is -d^2/(d+s)^2) to F = A d^6 / (6 s^2 (2d+s)^2 (d+s)^3).
#[inline(always)]
pub fn hamaker_force(a: f64, d: f64, s: f64) -> f64 {
    let s2d = 2.0 * d + s;
    let sd = d + s;
    let d3 = d * d * d;
    a * d3 * d3 / (6.0 * s * s * s2d * s2d * sd * sd * sd)
}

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

/// The unmodified Hamaker law of (2.13): saturated at F(A, s_min) for s <= s_min (contact
/// included) and zero beyond s_max.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HamakerModel {
    /// Hamaker constant A, J.
    pub hamaker: f64,
    /// Saturation distance s_min, m.
    pub s_min: f64,
}

impl HamakerModel {
    /// The attraction at gap `s` for equal-size diameter `d` and cut-off `s_max`.
    #[inline(always)]
    pub fn force(&self, d: f64, s: f64, s_max: f64) -> f64 {
        if s >= s_max {
            0.0
        } else {
            hamaker_force(self.hamaker, d, s.max(self.s_min))
        }
    }

    /// Work of the attraction from contact (s = 0) to the cut-off s_max:
    /// F(A, s_min) s_min + integral_{s_min}^{s_max} F(A, s) ds (the left side of (2.16)).
    pub fn work_contact_to_cutoff(&self, d: f64, s_max: f64) -> f64 {
        hamaker_force(self.hamaker, d, self.s_min) * self.s_min
            + hamaker_work(self.hamaker, d, self.s_min, s_max)
    }
}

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
/// The integrals are the exact differences of [`hamaker_potential`]. Why this makes the work of
/// separation from equilibrium contact independent of k: at equilibrium the soft spring holds
/// the overlap theta F_c / k and stores (theta F_c)^2/(2k) = F_c^2 / (2 k_r), the energy the real
/// stiff contact stores, and outside contact both laws do the same work.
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
    /// Solves (2.15)-(2.16) for A (J), diameter d (m), soft and real stiffness k, k_r (N/m), s_min and
    /// s_max (m). k > k_r is refused (the model softens, it does not stiffen).
    pub fn solve(
        a: f64,
        d: f64,
        k: f64,
        k_r: f64,
        s_min: f64,
        s_max: f64,
    ) -> Result<Self, DemError> {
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
                value: s_max / d,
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
        let w_orig = HamakerModel { hamaker: a, s_min }.work_contact_to_cutoff(d, s_max);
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
            s_max,
            s_offset: s0,
            s_min_shifted: s0 + s_star,
            saturated_force: target,
        })
    }

    /// The attraction (2.14) at gap `s` (m), N.
    #[inline(always)]
    pub fn force(&self, s: f64) -> f64 {
        if s >= self.s_max {
            0.0
        } else if s <= self.s_min_shifted {
            self.saturated_force
        } else {
            hamaker_force(self.hamaker, self.diameter, s - self.s_offset)
        }
    }

    /// Work of the modified attraction from contact (s = 0) to s_max: the right side of (2.16).
    pub fn work_contact_to_cutoff(&self) -> f64 {
        self.saturated_force * self.s_min_shifted
            + hamaker_work(
                self.hamaker,
                self.diameter,
                self.s_min_shifted - self.s_offset,
                self.s_max - self.s_offset,
            )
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

    #[test]
    fn gu_reduces_to_hamaker_when_k_is_real() {
        let g = GuModel::solve(A, D, 7000.0, 7000.0, 1e-9, D / 4.0).unwrap();
        assert!(g.s_offset.abs() < 1e-15);
        assert!((g.s_min_shifted - 1e-9).abs() < 1e-15);
        let h = HamakerModel {
            hamaker: A,
            s_min: 1e-9,
        };
        for &s in &[-1e-9, 0.0, 5e-10, 2e-9, 1e-7, 4e-6] {
            assert!((g.force(s) - h.force(D, s, D / 4.0)).abs() <= 1e-9 * h.force(D, s, D / 4.0));
        }
    }

    #[test]
    fn gu_constants_satisfy_2_15_and_2_16() {
        for &k in &[10.0, 100.0, 1000.0] {
            let g = GuModel::solve(A, D, k, 7000.0, 1e-9, D / 4.0).unwrap();
            let theta = (k / 7000.0_f64).sqrt();
            // (2.15): continuity at s_min^s.
            let left = theta * hamaker_force(A, D, 1e-9);
            let right = hamaker_force(A, D, g.s_min_shifted - g.s_offset);
            assert!((left / right - 1.0).abs() < 1e-9);
            // (2.16): equal work from contact to cut-off, by direct quadrature of g.force.
            let w_orig = HamakerModel {
                hamaker: A,
                s_min: 1e-9,
            }
            .work_contact_to_cutoff(D, D / 4.0);
            let w_quad = quad(|s| g.force(s), 0.0, D / 4.0);
            assert!(
                (w_quad / w_orig - 1.0).abs() < 1e-4,
                "k={k}: {w_quad} vs {w_orig}"
            );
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
